//! STL (binary and ASCII). STL stores f32 triangle soup; we weld bit-identical f32
//! positions on reading so the result is an indexed mesh.
//!
//! Binary writing uses `stl_io::write_stl`. Reading is done here rather than with
//! `stl_io::read_stl` because that reader treats any file starting with "solid " as ASCII
//! (many binary headers do), does not check the binary size rule, and its ASCII errors
//! carry no line numbers. Welding matches `stl_io`'s `as_indexed_triangles` (which does
//! dedup by f32 bit pattern), so `-0.0` and `0.0` stay distinct vertices.

use super::limits::{LimitKind, ReadLimits};
use super::{lines, tokens, Encoding, MeshIoError, Place};
use crate::mesh::{FaceTag, PolyList, PolyMesh};
use std::collections::HashMap;
use std::io::Write;

/// True when `bytes` has exactly the size a binary STL with its declared count must have.
pub fn is_binary_size(bytes: &[u8]) -> bool {
    is_binary_size_of(bytes, bytes.len() as u64)
}

/// True when a file of `total` bytes that starts with `head` has exactly the size its
/// declared triangle count needs.
pub fn is_binary_size_of(head: &[u8], total: u64) -> bool {
    head.len() >= 84 && binary_len(head) == total
}

/// The size `84 + 50·n` a binary STL whose header declares `n` triangles must have
/// (`head` holds at least 84 bytes).
pub(crate) fn binary_len(head: &[u8]) -> u64 {
    84 + 50 * declared_count(head)
}

fn declared_count(bytes: &[u8]) -> u64 {
    u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64
}

/// True when the file starts with the `solid` keyword and its head is text (no control
/// bytes), i.e. it should be parsed as ASCII STL.
pub fn looks_ascii(bytes: &[u8]) -> bool {
    let t = bytes.trim_ascii_start();
    let kw = t.len() >= 5 && t[..5].eq_ignore_ascii_case(b"solid") && t.get(5).is_none_or(|b| b.is_ascii_whitespace());
    kw && bytes[..bytes.len().min(512)].iter().all(|&b| b >= 0x20 || b"\t\n\r\x0b\x0c".contains(&b))
}

/// The unit normal of a stored (float32) triangle, zero when degenerate: the cross product of
/// its edges in float32, normalized, when its squared length is well inside float32's range
/// (every real face); otherwise computed from the double corners `exact`, with the edges and
/// the cross product scaled by their largest component, so nothing overflows or underflows
/// (a corner float32 cannot hold still gets its face's normal). It is the normal of the
/// triangle the file holds, and the streamed writer computes it the same way.
#[inline]
pub(crate) fn normal(p: [[f32; 3]; 3], exact: [[f64; 3]; 3]) -> [f32; 3] {
    let (u, v) = ([p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]], [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]]);
    let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    let len2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
    if (1e-30..=1e30).contains(&len2) {
        let inv = 1.0 / len2.sqrt();
        return [n[0] * inv, n[1] * inv, n[2] * inv];
    }
    normal_scaled(exact)
}

#[cold]
fn normal_scaled(p: [[f64; 3]; 3]) -> [f32; 3] {
    let edge = |a: [f64; 3], b: [f64; 3]| {
        let e = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let m = e.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if m > 0.0 && m.is_finite() { e.map(|x| x / m) } else { e }
    };
    let (u, v) = (edge(p[0], p[1]), edge(p[0], p[2]));
    let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    let m = n.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let n = if m > 0.0 && m.is_finite() { n.map(|x| x / m) } else { n };
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if len > 0.0 && len.is_finite() {
        [(n[0] / len) as f32, (n[1] / len) as f32, (n[2] / len) as f32]
    } else {
        [0.0; 3]
    }
}

fn corners(mesh: &PolyMesh, face: &[u32]) -> [[f64; 3]; 3] {
    [mesh.positions[face[0] as usize], mesh.positions[face[1] as usize], mesh.positions[face[2] as usize]]
}

fn to_f32(p: [f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

/// Writes STL. Every face must be a triangle (the caller triangulates first); this is
/// checked before anything is written.
pub fn write_stl(w: &mut dyn Write, mesh: &PolyMesh, encoding: Encoding) -> Result<(), MeshIoError> {
    if let Some((face, f)) = mesh.faces.iter().enumerate().find(|(_, f)| f.len() != 3) {
        return Err(MeshIoError::NotTriangle { face, sides: f.len() });
    }
    match encoding {
        Encoding::Binary => {
            if mesh.faces.len() > u32::MAX as usize {
                return Err(MeshIoError::InvalidMesh {
                    reason: format!("{} triangles exceed the binary STL limit of 2^32 - 1", mesh.faces.len()),
                });
            }
            let tris = mesh.faces.iter().map(|f| {
                let exact = corners(mesh, f);
                let p = exact.map(to_f32);
                stl_io::Triangle { normal: stl_io::Normal::new(normal(p, exact)), vertices: p.map(stl_io::Vertex::new) }
            });
            let mut w = w;
            stl_io::write_stl(&mut w, tris)?;
        }
        Encoding::Ascii => {
            writeln!(w, "solid orgmesh")?;
            for f in mesh.faces.iter() {
                let p = corners(mesh, f);
                let n = normal(p.map(to_f32), p);
                // f32 Display is the shortest string that parses back to the same f32.
                writeln!(w, "  facet normal {} {} {}", n[0], n[1], n[2])?;
                writeln!(w, "    outer loop")?;
                for q in p {
                    let q = to_f32(q);
                    writeln!(w, "      vertex {} {} {}", q[0], q[1], q[2])?;
                }
                writeln!(w, "    endloop")?;
                writeln!(w, "  endfacet")?;
            }
            writeln!(w, "endsolid orgmesh")?;
        }
    }
    Ok(())
}

/// Collects triangles and welds bit-identical f32 positions.
struct Welder {
    map: HashMap<[u32; 3], u32>,
    positions: Vec<[f64; 3]>,
    faces: PolyList,
}

impl Welder {
    fn new(tris: usize) -> Self {
        Welder { map: HashMap::with_capacity(tris / 2 + 3), positions: Vec::with_capacity(tris / 2 + 3), faces: PolyList::with_capacity(tris, 3) }
    }
    fn push(&mut self, tri: [[f32; 3]; 3], limits: &ReadLimits) -> Result<(), MeshIoError> {
        if self.faces.len() as u64 >= limits.max_faces {
            return Err(limits.exceeded(LimitKind::Faces, "STL has").into());
        }
        let mut idx = [0u32; 3];
        for (k, v) in tri.iter().enumerate() {
            let key = v.map(f32::to_bits);
            let next = self.positions.len() as u32;
            idx[k] = *self.map.entry(key).or_insert_with(|| {
                self.positions.push([v[0] as f64, v[1] as f64, v[2] as f64]);
                next
            });
        }
        if self.positions.len() as u64 > limits.max_vertices {
            return Err(limits.exceeded(LimitKind::Vertices, "STL has").into());
        }
        self.faces.push(&idx);
        Ok(())
    }
    fn finish(self) -> PolyMesh {
        let n = self.faces.len();
        PolyMesh { positions: self.positions, colors: None, faces: self.faces, tags: vec![FaceTag::Unknown; n] }
    }
}

/// Reads binary or ASCII STL. Binary is chosen when the size matches 84 + 50·n (even if
/// the header starts with "solid"), ASCII when the file starts with `solid` and is text.
pub fn read_stl_bytes(bytes: &[u8], limits: &ReadLimits) -> Result<PolyMesh, MeshIoError> {
    if bytes.is_empty() {
        return Err(MeshIoError::Empty);
    }
    if is_binary_size(bytes) {
        return read_binary(bytes, limits);
    }
    if looks_ascii(bytes) {
        return read_ascii(bytes, limits);
    }
    if bytes.len() < 84 {
        return Err(MeshIoError::Truncated { at: Place::Header });
    }
    let n = declared_count(bytes);
    Err(MeshIoError::StlSize { triangles: n, expected: 84 + 50 * n, actual: bytes.len() })
}

/// Binary data of a size already checked against the count.
fn read_binary(bytes: &[u8], limits: &ReadLimits) -> Result<PolyMesh, MeshIoError> {
    limits.check(LimitKind::Faces, || "binary STL header declares".into(), declared_count(bytes))?;
    let n = declared_count(bytes) as usize;
    let mut weld = Welder::new(n);
    let f = |o: usize| f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    for t in 0..n {
        let base = 84 + 50 * t + 12;
        let mut tri = [[0f32; 3]; 3];
        for (k, v) in tri.iter_mut().enumerate() {
            for (c, x) in v.iter_mut().enumerate() {
                *x = f(base + 12 * k + 4 * c);
            }
        }
        weld.push(tri, limits)?;
    }
    Ok(weld.finish())
}

fn read_ascii(bytes: &[u8], limits: &ReadLimits) -> Result<PolyMesh, MeshIoError> {
    let last_line = bytes.iter().filter(|&&b| b == b'\n').count() + 1;
    let mut it = lines(bytes).map(|(n, l)| (n, tokens(l).collect::<Vec<_>>())).filter(|(_, t)| !t.is_empty());
    let is = |t: &[u8], w: &str| t.eq_ignore_ascii_case(w.as_bytes());
    let show = |t: &[&[u8]]| t.iter().map(|x| String::from_utf8_lossy(x)).collect::<Vec<_>>().join(" ");
    let mut weld = Welder::new(0);
    let mut in_solid = false;
    loop {
        let Some((ln, t)) = it.next() else {
            if in_solid {
                return Err(MeshIoError::Syntax { at: Place::Line(last_line), message: "file ends before 'endsolid' (file is truncated)".into() });
            }
            return Ok(weld.finish());
        };
        if !in_solid {
            if is(t[0], "solid") {
                in_solid = true;
                continue;
            }
            return Err(MeshIoError::Syntax { at: Place::Line(ln), message: format!("expected 'solid', found {:?}", show(&t)) });
        }
        if is(t[0], "endsolid") {
            in_solid = false;
            continue;
        }
        if !(t.len() >= 2 && is(t[0], "facet") && is(t[1], "normal")) {
            return Err(MeshIoError::Syntax { at: Place::Line(ln), message: format!("expected 'facet normal' or 'endsolid', found {:?}", show(&t)) });
        }
        let mut expect = |words: &[&str]| -> Result<(usize, Vec<&[u8]>), MeshIoError> {
            match it.next() {
                None => Err(MeshIoError::Syntax {
                    at: Place::Line(last_line),
                    message: format!("file ends where '{}' was expected (file is truncated)", words.join(" ")),
                }),
                Some((ln, t)) => {
                    if t.len() < words.len() || !words.iter().zip(&t).all(|(w, x)| is(x, w)) {
                        return Err(MeshIoError::Syntax { at: Place::Line(ln), message: format!("expected '{}', found {:?}", words.join(" "), show(&t)) });
                    }
                    Ok((ln, t))
                }
            }
        };
        expect(&["outer", "loop"])?;
        let mut tri = [[0f32; 3]; 3];
        for v in tri.iter_mut() {
            let (ln, t) = expect(&["vertex"])?;
            if t.len() != 4 {
                return Err(MeshIoError::Syntax { at: Place::Line(ln), message: format!("expected 'vertex x y z', found {:?}", show(&t)) });
            }
            for c in 0..3 {
                // Parse as f32 directly: going through f64 could double-round.
                let tok = t[c + 1];
                v[c] = std::str::from_utf8(tok).ok().and_then(|s| s.parse::<f32>().ok()).ok_or_else(|| MeshIoError::BadNumber {
                    at: Place::Line(ln),
                    token: String::from_utf8_lossy(tok).into_owned(),
                })?;
            }
        }
        expect(&["endloop"])?;
        expect(&["endfacet"])?;
        weld.push(tri, limits)?;
    }
}
