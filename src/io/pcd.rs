//! Point Cloud Library `.pcd` files: `DATA ascii`, `DATA binary` and `DATA binary_compressed`
//! (LZF, fields stored one after another). Fields `x y z` are required; `rgb`/`rgba` (packed into a float or an
//! unsigned 32-bit word, as PCL writes them) give colour. Points with a non-finite
//! coordinate (PCL's "invalid" marker in organized clouds) are skipped.

use super::limits::{LimitKind, ReadLimits};
use super::pointcloud::{PointCloud, PointCloudError};

#[derive(Clone, Copy, Debug, PartialEq)]
enum Ty {
    F,
    I,
    U,
}

struct Field {
    name: String,
    size: usize,
    ty: Ty,
    count: usize,
}

fn syntax(line: usize, message: impl Into<String>) -> PointCloudError {
    PointCloudError::Syntax { line, message: message.into() }
}

/// True when the first non-comment line is a PCD header keyword.
pub fn sniff(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(4096)];
    for line in head.split(|&b| b == b'\n') {
        let line = line.trim_ascii();
        if line.is_empty() || line.starts_with(b"#") {
            continue;
        }
        return line.starts_with(b"VERSION") || line.starts_with(b"FIELDS");
    }
    false
}

/// Parses a PCD file; the declared point count is checked against `limits.max_vertices`
/// before anything is allocated.
pub fn read_pcd_bytes(bytes: &[u8], limits: &ReadLimits) -> Result<PointCloud, PointCloudError> {
    let mut fields: Vec<Field> = Vec::new();
    let mut sizes: Option<Vec<usize>> = None;
    let mut types: Option<Vec<Ty>> = None;
    let mut counts: Option<Vec<usize>> = None;
    let mut points: Option<usize> = None;
    let (mut width, mut height) = (None, None);
    let mut pos = 0usize;
    let mut line_no = 0usize;
    let data_kind = loop {
        if pos >= bytes.len() {
            return Err(syntax(line_no.max(1), "header ends without a DATA line"));
        }
        let end = bytes[pos..].iter().position(|&b| b == b'\n').map_or(bytes.len(), |k| pos + k);
        let line = String::from_utf8_lossy(&bytes[pos..end]).into_owned();
        pos = (end + 1).min(bytes.len());
        line_no += 1;
        let line = line.split('#').next().unwrap_or("").trim().to_string();
        if line.is_empty() {
            continue;
        }
        let mut t = line.split_ascii_whitespace();
        let key = t.next().unwrap_or("");
        let rest: Vec<&str> = t.collect();
        let nums = |what: &str| -> Result<Vec<usize>, PointCloudError> {
            rest.iter().map(|s| s.parse::<usize>().map_err(|_| syntax(line_no, format!("{what} value {s:?} is not a non-negative integer")))).collect()
        };
        match key {
            "VERSION" | "VIEWPOINT" => {}
            "FIELDS" => fields = rest.iter().map(|n| Field { name: n.to_string(), size: 4, ty: Ty::F, count: 1 }).collect(),
            "SIZE" => sizes = Some(nums("SIZE")?),
            "COUNT" => counts = Some(nums("COUNT")?),
            "TYPE" => {
                types = Some(
                    rest.iter()
                        .map(|s| match *s {
                            "F" => Ok(Ty::F),
                            "I" => Ok(Ty::I),
                            "U" => Ok(Ty::U),
                            o => Err(syntax(line_no, format!("TYPE {o:?} is not F, I or U"))),
                        })
                        .collect::<Result<_, _>>()?,
                )
            }
            "WIDTH" => width = nums("WIDTH")?.first().copied(),
            "HEIGHT" => height = nums("HEIGHT")?.first().copied(),
            "POINTS" => points = nums("POINTS")?.first().copied(),
            "DATA" => break (line_no, rest.first().copied().unwrap_or("").to_string()),
            other => return Err(syntax(line_no, format!("unknown header keyword {other:?}"))),
        }
    };
    let (data_line, kind) = data_kind;
    if fields.is_empty() {
        return Err(syntax(data_line, "no FIELDS line before DATA"));
    }
    let n = fields.len();
    for (what, len) in [("SIZE", sizes.as_ref().map(Vec::len)), ("TYPE", types.as_ref().map(Vec::len)), ("COUNT", counts.as_ref().map(Vec::len))] {
        if let Some(len) = len {
            if len != n {
                return Err(syntax(data_line, format!("{what} has {len} entries but FIELDS has {n}")));
            }
        }
    }
    for (k, f) in fields.iter_mut().enumerate() {
        if let Some(s) = &sizes {
            f.size = s[k];
        }
        if let Some(t) = &types {
            f.ty = t[k];
        }
        if let Some(c) = &counts {
            f.count = c[k];
        }
        let ok = match f.ty {
            Ty::F => matches!(f.size, 4 | 8),
            _ => matches!(f.size, 1 | 2 | 4 | 8),
        };
        if !ok || f.count == 0 {
            return Err(syntax(data_line, format!("field {:?} has SIZE {} TYPE {:?} COUNT {}, which is not a PCD scalar", f.name, f.size, f.ty, f.count)));
        }
    }
    let npoints = match (points, width, height) {
        (Some(p), _, _) => p,
        (None, Some(w), Some(h)) => w.saturating_mul(h),
        _ => return Err(syntax(data_line, "neither POINTS nor WIDTH and HEIGHT are given")),
    };
    let check_limit = || limits.check(LimitKind::Vertices, || "header: POINTS declares".into(), npoints as u64);
    // Offsets of the scalars we need, in scalar units (ascii) and bytes (binary).
    let mut idx = [None; 3];
    let mut rgb = None;
    let (mut scalar, mut byte) = (0usize, 0usize);
    for f in &fields {
        match f.name.as_str() {
            "x" => idx[0] = Some((scalar, byte, f.size, f.ty)),
            "y" => idx[1] = Some((scalar, byte, f.size, f.ty)),
            "z" => idx[2] = Some((scalar, byte, f.size, f.ty)),
            "rgb" | "rgba" => rgb = Some((scalar, byte, f.size, f.ty)),
            _ => {}
        }
        // COUNT comes from the file: a huge one must not wrap the record size.
        let too_big = || syntax(data_line, format!("field {:?} has COUNT {}, the point record size overflows", f.name, f.count));
        scalar = scalar.checked_add(f.count).ok_or_else(too_big)?;
        byte = f.size.checked_mul(f.count).and_then(|b| b.checked_add(byte)).ok_or_else(too_big)?;
    }
    let (per_point_scalars, per_point_bytes) = (scalar, byte);
    let need = |k: usize, name: &'static str| idx[k].ok_or(PointCloudError::MissingField { name });
    let xyz = [need(0, "x")?, need(1, "y")?, need(2, "z")?];
    if let Some((_, _, size, _)) = rgb {
        if size != 4 {
            return Err(syntax(data_line, format!("rgb field has SIZE {size}, expected 4 (packed 0x00RRGGBB)")));
        }
    }
    let mut data = &bytes[pos..];
    let mut kind = kind;
    let inflated;
    if kind == "binary_compressed" {
        check_limit()?;
        let widths: Vec<usize> = fields.iter().map(|f| f.size * f.count).collect();
        inflated = inflate(data, npoints, &widths, per_point_bytes).map_err(|m| syntax(data_line, m))?;
        data = &inflated;
        kind = "binary".to_string();
    }
    let unpack = |bits: u32| [(bits >> 16) as u8, (bits >> 8) as u8, bits as u8];
    let mut cloud = PointCloud { points: Vec::new(), colors: rgb.map(|_| Vec::new()) };
    match kind.as_str() {
        "ascii" => {
            // At least two bytes (a digit and a separator) per scalar.
            if npoints.saturating_mul(per_point_scalars) > data.len() {
                return Err(PointCloudError::AbsurdCount { points: npoints, remaining: data.len() });
            }
            check_limit()?;
            cloud.points.reserve(npoints);
            let mut lines = data.split(|&b| b == b'\n').enumerate().filter(|(_, l)| !l.trim_ascii().is_empty());
            for p in 0..npoints {
                let Some((k, l)) = lines.next() else {
                    return Err(PointCloudError::Truncated { point: p, points: npoints });
                };
                let ln = data_line + 1 + k;
                let toks: Vec<&[u8]> = l.split(|b| b.is_ascii_whitespace()).filter(|t| !t.is_empty()).collect();
                if toks.len() != per_point_scalars {
                    return Err(PointCloudError::Ragged { line: ln, count: toks.len(), expected: per_point_scalars });
                }
                let num = |i: usize| -> Result<f64, PointCloudError> {
                    let s = String::from_utf8_lossy(toks[i]);
                    s.parse::<f64>().map_err(|_| PointCloudError::BadNumber { line: ln, token: s.into_owned() })
                };
                let q = [num(xyz[0].0)?, num(xyz[1].0)?, num(xyz[2].0)?];
                if !q.iter().all(|v| v.is_finite()) {
                    continue;
                }
                cloud.points.push(q);
                if let (Some(c), Some((s, _, _, ty))) = (cloud.colors.as_mut(), rgb) {
                    let v = num(s)?;
                    let bits = if ty == Ty::F { (v as f32).to_bits() } else { v as u32 };
                    c.push(unpack(bits));
                }
            }
        }
        "binary" => {
            let need = npoints.checked_mul(per_point_bytes).filter(|&b| b <= data.len());
            let Some(_) = need else {
                return Err(PointCloudError::AbsurdCount { points: npoints, remaining: data.len() });
            };
            check_limit()?;
            cloud.points.reserve(npoints);
            let read = |rec: &[u8], (_, off, size, ty): (usize, usize, usize, Ty)| -> f64 {
                let b = &rec[off..off + size];
                match (ty, size) {
                    (Ty::F, 4) => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                    (Ty::F, _) => f64::from_le_bytes(b.try_into().unwrap_or([0; 8])),
                    (Ty::I, 1) => b[0] as i8 as f64,
                    (Ty::I, 2) => i16::from_le_bytes([b[0], b[1]]) as f64,
                    (Ty::I, 4) => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                    (Ty::I, _) => i64::from_le_bytes(b.try_into().unwrap_or([0; 8])) as f64,
                    (_, 1) => b[0] as f64,
                    (_, 2) => u16::from_le_bytes([b[0], b[1]]) as f64,
                    (_, 4) => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                    _ => u64::from_le_bytes(b.try_into().unwrap_or([0; 8])) as f64,
                }
            };
            for rec in data.chunks_exact(per_point_bytes.max(1)).take(npoints) {
                let q = [read(rec, xyz[0]), read(rec, xyz[1]), read(rec, xyz[2])];
                if !q.iter().all(|v| v.is_finite()) {
                    continue;
                }
                cloud.points.push(q);
                if let (Some(c), Some((_, off, _, _))) = (cloud.colors.as_mut(), rgb) {
                    c.push(unpack(u32::from_le_bytes([rec[off], rec[off + 1], rec[off + 2], rec[off + 3]])));
                }
            }
        }
        other => return Err(syntax(data_line, format!("DATA {other:?} is not ascii, binary or binary_compressed"))),
    }
    if cloud.points.is_empty() {
        return Err(PointCloudError::NoPoints);
    }
    Ok(cloud)
}

/// `DATA binary_compressed`: `u32` compressed size, `u32` uncompressed size, then LZF data that
/// inflates to the fields one after another (all x, then all y, …); returns the records
/// interleaved as in `DATA binary`.
fn inflate(data: &[u8], npoints: usize, widths: &[usize], per_point: usize) -> Result<Vec<u8>, String> {
    if data.len() < 8 {
        return Err("binary_compressed data lacks its two size words".into());
    }
    let csize = u32::from_le_bytes([data[0], data[1], data[2], data[3]]) as usize;
    let usize_ = u32::from_le_bytes([data[4], data[5], data[6], data[7]]) as usize;
    let want = npoints.checked_mul(per_point).ok_or("binary_compressed point count overflows")?;
    if usize_ != want {
        return Err(format!("binary_compressed holds {usize_} bytes uncompressed, but {npoints} points of {per_point} bytes need {want}"));
    }
    if csize > data.len() - 8 {
        return Err(format!("binary_compressed data is truncated: {csize} compressed bytes announced, {} present", data.len() - 8));
    }
    // One LZF back-reference (3 bytes) yields at most 264 bytes: anything more is corrupt, and
    // checking first keeps a forged size from allocating.
    if usize_ > csize.saturating_mul(88).saturating_add(8) {
        return Err(format!("binary_compressed claims {usize_} bytes from {csize}, more than LZF can expand"));
    }
    let soa = lzf_decompress(&data[8..8 + csize], usize_)?;
    let mut aos = vec![0u8; want];
    let mut block = 0;
    let mut off = 0;
    for &w in widths {
        for p in 0..npoints {
            aos[p * per_point + off..p * per_point + off + w].copy_from_slice(&soa[block + p * w..block + p * w + w]);
        }
        block += npoints * w;
        off += w;
    }
    Ok(aos)
}

/// LZF decompression (liblzf's format, as PCL writes it): a control byte below 32 is a run of
/// `ctrl + 1` literal bytes; otherwise `ctrl >> 5` (7 meaning "add the next byte") plus 2 bytes
/// are copied from `((ctrl & 31) << 8 | next) + 1` bytes back.
fn lzf_decompress(input: &[u8], out_len: usize) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(out_len);
    let mut i = 0;
    let corrupt = |at: usize| format!("binary_compressed data is corrupt at byte {at}");
    while i < input.len() {
        let ctrl = input[i] as usize;
        i += 1;
        if ctrl < 32 {
            let n = ctrl + 1;
            if i + n > input.len() || out.len() + n > out_len {
                return Err(corrupt(i));
            }
            out.extend_from_slice(&input[i..i + n]);
            i += n;
        } else {
            let mut n = ctrl >> 5;
            if n == 7 {
                n += *input.get(i).ok_or_else(|| corrupt(i))? as usize;
                i += 1;
            }
            let back = ((ctrl & 31) << 8 | *input.get(i).ok_or_else(|| corrupt(i))? as usize) + 1;
            i += 1;
            n += 2;
            if back > out.len() || out.len() + n > out_len {
                return Err(corrupt(i));
            }
            let start = out.len() - back;
            for k in 0..n {
                out.push(out[start + k]);
            }
        }
    }
    if out.len() != out_len {
        return Err(format!("binary_compressed data inflates to {} bytes, expected {out_len}", out.len()));
    }
    Ok(out)
}

#[cfg(test)]
mod compressed_tests {
    use super::*;

    #[test]
    fn lzf_literals_and_overlapping_back_references() {
        // "a" then 9 more copied from 1 byte back (7 + extra 0, + 2).
        assert_eq!(lzf_decompress(&[0x00, b'a', 0xE0, 0x00, 0x00], 10).unwrap(), b"aaaaaaaaaa");
        // "abc" then "abcabc" from 3 back (len field 4 → 6 bytes).
        assert_eq!(lzf_decompress(&[0x02, b'a', b'b', b'c', 0x80, 0x02], 9).unwrap(), b"abcabcabc");
        assert!(lzf_decompress(&[0x00, b'a', 0x20, 0x05], 10).is_err());
        assert!(lzf_decompress(&[0x05, b'a'], 6).is_err());
    }

    #[test]
    fn binary_compressed_cloud_reads_like_binary() {
        // Two points, fields x y z (F4), stored field after field and LZF-coded as literals.
        let pts = [[1.0f32, 2.0, 3.0], [4.0, 5.0, 6.0]];
        let mut soa = Vec::new();
        for k in 0..3 {
            for p in &pts {
                soa.extend_from_slice(&p[k].to_le_bytes());
            }
        }
        let mut lzf = Vec::new();
        for chunk in soa.chunks(32) {
            lzf.push((chunk.len() - 1) as u8);
            lzf.extend_from_slice(chunk);
        }
        let mut file = b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA binary_compressed\n".to_vec();
        file.extend_from_slice(&(lzf.len() as u32).to_le_bytes());
        file.extend_from_slice(&(soa.len() as u32).to_le_bytes());
        file.extend_from_slice(&lzf);
        let cloud = read_pcd_bytes(&file, &ReadLimits::default()).unwrap();
        assert_eq!(cloud.points, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        // A forged uncompressed size is refused before allocating.
        let mut bad = file.clone();
        let at = bad.len() - lzf.len() - 4;
        bad[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(read_pcd_bytes(&bad, &ReadLimits::default()).is_err());
    }
}
