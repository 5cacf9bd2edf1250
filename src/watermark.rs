//! Topology watermarks: a short bit string carried by the pattern of face shapes alone.
//!
//! Each hexagon slot of the `hex` listing holds one bit — a hexagon (0) or three rhombi
//! around the slot's centre sample (1) — so no vertex moves, and smoothing, noise or a local
//! enlargement of the radii cannot touch the mark. The bits are frames
//! `SYNC(16) · LEN(8) · PAYLOAD(8·LEN) · CRC-16/CCITT(LEN · PAYLOAD)` repeated over the slots
//! in canonical order (by each slot's sorted ring of vertex ids, which a polygon file keeps:
//! our writers keep vertex order, and dropping unused vertices keeps it too). A reader finds
//! every frame by its sync word and CRC and takes the payload most frames agree on, so a
//! second sheet (scene mode), a seam or border slots cannot confuse it.

use crate::mesh::PolyMesh;

/// Frame sync word.
const SYNC: u16 = 0xB5E3;
/// Longest payload in bytes.
pub const MAX_PAYLOAD: usize = 32;

/// Watermark errors (user input, or a file without a mark).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WatermarkError {
    /// The payload is empty or too long.
    #[error("a watermark holds 1 to {max} bytes, got {len}")]
    Length {
        /// Bytes given.
        len: usize,
        /// Largest payload.
        max: usize,
    },
    /// The hex string is not hex.
    #[error("watermark '{text}' is not an even number of hexadecimal digits")]
    NotHex {
        /// The text given.
        text: String,
    },
    /// Too few slots for one frame.
    #[error("the grid has {slots} hexagon slots but one watermark frame needs {bits}")]
    TooSmall {
        /// Slots available.
        slots: usize,
        /// Frame length in bits.
        bits: usize,
    },
    /// No valid frame in the mesh.
    #[error("no watermark found: {slots} hexagon slots read, no frame with a valid sync word and checksum")]
    NotFound {
        /// Slots read.
        slots: usize,
    },
}

/// Parses a hex string such as `"0123456789abcdef"` into bytes.
pub fn parse_hex(text: &str) -> Result<Vec<u8>, WatermarkError> {
    let t = text.trim().trim_start_matches("0x");
    if t.is_empty() || t.len() % 2 != 0 || !t.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(WatermarkError::NotHex { text: text.to_string() });
    }
    let bytes: Vec<u8> = (0..t.len()).step_by(2).map(|k| u8::from_str_radix(&t[k..k + 2], 16).unwrap_or(0)).collect();
    if bytes.len() > MAX_PAYLOAD {
        return Err(WatermarkError::Length { len: bytes.len(), max: MAX_PAYLOAD });
    }
    Ok(bytes)
}

/// Lower-case hex of bytes.
pub fn to_hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn crc16(data: &[u8]) -> u16 {
    let mut crc = 0xFFFFu16;
    for &b in data {
        crc ^= (b as u16) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 { (crc << 1) ^ 0x1021 } else { crc << 1 };
        }
    }
    crc
}

fn push_bits(out: &mut Vec<bool>, value: u64, n: u32) {
    for k in (0..n).rev() {
        out.push((value >> k) & 1 == 1);
    }
}

/// The bits of one frame for `payload`.
pub fn frame_bits(payload: &[u8]) -> Result<Vec<bool>, WatermarkError> {
    if payload.is_empty() || payload.len() > MAX_PAYLOAD {
        return Err(WatermarkError::Length { len: payload.len(), max: MAX_PAYLOAD });
    }
    let mut body = vec![payload.len() as u8];
    body.extend_from_slice(payload);
    let mut bits = Vec::with_capacity(16 + 8 * body.len() + 16);
    push_bits(&mut bits, SYNC as u64, 16);
    for &b in &body {
        push_bits(&mut bits, b as u64, 8);
    }
    push_bits(&mut bits, crc16(&body) as u64, 16);
    Ok(bits)
}

/// Canonical slot order: slots sorted by their sorted ring of vertex ids.
pub fn canonical_order(rings: &[[u32; 6]]) -> Vec<usize> {
    let keys: Vec<[u32; 6]> = rings
        .iter()
        .map(|r| {
            let mut k = *r;
            k.sort_unstable();
            k
        })
        .collect();
    let mut order: Vec<usize> = (0..rings.len()).collect();
    order.sort_by(|&a, &b| keys[a].cmp(&keys[b]));
    order
}

/// One bit per slot (in the given slot order, e.g. the listing's centre order): the frame
/// repeated over the slots in canonical order.
pub fn slot_bits(rings: &[[u32; 6]], payload: &[u8]) -> Result<Vec<bool>, WatermarkError> {
    let frame = frame_bits(payload)?;
    if rings.len() < frame.len() {
        return Err(WatermarkError::TooSmall { slots: rings.len(), bits: frame.len() });
    }
    let mut bits = vec![false; rings.len()];
    for (pos, &slot) in canonical_order(rings).iter().enumerate() {
        bits[slot] = frame[pos % frame.len()];
    }
    Ok(bits)
}

/// What a reader found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Found {
    /// The payload most frames carry.
    pub payload: Vec<u8>,
    /// Hexagon slots read.
    pub slots: usize,
    /// Frames that carried this payload.
    pub frames: usize,
    /// Frames with a valid checksum in all.
    pub valid_frames: usize,
}

/// Reads the watermark from a polygon mesh (as read back from OBJ, PLY or OFF): hexagons are
/// 0-slots; a vertex that starts exactly three quads and has no other face is the centre of a
/// 1-slot (three rhombi).
pub fn read(mesh: &PolyMesh) -> Result<Found, WatermarkError> {
    let nv = mesh.positions.len();
    let mut faces_at = vec![0u32; nv];
    let mut quads_started = vec![0u32; nv];
    for f in mesh.faces.iter() {
        for &v in f {
            if let Some(c) = faces_at.get_mut(v as usize) {
                *c += 1;
            }
        }
        if f.len() == 4 {
            if let Some(c) = quads_started.get_mut(f[0] as usize) {
                *c += 1;
            }
        }
    }
    let mut rings: Vec<[u32; 6]> = Vec::new();
    let mut bits: Vec<bool> = Vec::new();
    let mut rhombi: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for f in mesh.faces.iter() {
        if f.len() == 6 {
            rings.push([f[0], f[1], f[2], f[3], f[4], f[5]]);
            bits.push(false);
        } else if f.len() == 4 && (f[0] as usize) < nv && quads_started[f[0] as usize] == 3 && faces_at[f[0] as usize] == 3 {
            rhombi[f[0] as usize].extend_from_slice(&f[1..]);
        }
    }
    for r in rhombi.iter_mut().filter(|r| r.len() == 9) {
        r.sort_unstable();
        r.dedup();
        if r.len() == 6 {
            rings.push([r[0], r[1], r[2], r[3], r[4], r[5]]);
            bits.push(true);
        }
    }
    let order = canonical_order(&rings);
    let stream: Vec<bool> = order.iter().map(|&k| bits[k]).collect();
    let byte_at = |p: usize| -> Option<u8> {
        (p + 8 <= stream.len()).then(|| stream[p..p + 8].iter().fold(0u8, |a, &b| (a << 1) | b as u8))
    };
    let mut votes: std::collections::BTreeMap<Vec<u8>, usize> = Default::default();
    let mut valid = 0;
    for p in 0..stream.len().saturating_sub(16) {
        let sync = stream[p..p + 16].iter().fold(0u16, |a, &b| (a << 1) | b as u16);
        if sync != SYNC {
            continue;
        }
        let Some(len) = byte_at(p + 16) else { continue };
        let len = len as usize;
        if len == 0 || len > MAX_PAYLOAD {
            continue;
        }
        let body: Option<Vec<u8>> = (0..=len).map(|k| byte_at(p + 16 + 8 * k)).collect();
        let (Some(body), Some(hi), Some(lo)) = (body, byte_at(p + 24 + 8 * len), byte_at(p + 32 + 8 * len)) else { continue };
        if crc16(&body) == ((hi as u16) << 8 | lo as u16) {
            valid += 1;
            *votes.entry(body[1..].to_vec()).or_insert(0) += 1;
        }
    }
    let best = votes.into_iter().max_by_key(|(_, n)| *n);
    match best {
        Some((payload, frames)) => Ok(Found { payload, slots: rings.len(), frames, valid_frames: valid }),
        None => Err(WatermarkError::NotFound { slots: rings.len() }),
    }
}
