//! Wavefront OBJ (geometry only). Polygons stay polygons; positions are written with
//! Rust's shortest round-trip f64 formatting, so OBJ round trips are exact.

use super::limits::{LimitKind, ReadLimits};
use super::{lines, parse_f64, parse_i64, tokens, unit_to_u8, MeshIoError, Place};
use crate::mesh::{FaceTag, PolyList, PolyMesh};
use std::io::Write;

/// Writes `# orgmesh`, `v x y z [r g b]` (colours as 0..1 with 6 decimals) and 1-based
/// `f a b c …` lines.
pub fn write_obj(w: &mut dyn Write, mesh: &PolyMesh) -> Result<(), MeshIoError> {
    writeln!(w, "# orgmesh")?;
    for (i, p) in mesh.positions.iter().enumerate() {
        match &mesh.colors {
            Some(c) => {
                let c = c[i];
                writeln!(w, "v {} {} {} {:.6} {:.6} {:.6}", p[0], p[1], p[2], c[0] as f64 / 255.0, c[1] as f64 / 255.0, c[2] as f64 / 255.0)?
            }
            None => writeln!(w, "v {} {} {}", p[0], p[1], p[2])?,
        }
    }
    for f in mesh.faces.iter() {
        w.write_all(b"f")?;
        for &i in f {
            write!(w, " {}", i as u64 + 1)?;
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}

/// Reads `v` (3, 4 or 6+ numbers: `x y z`, `x y z w` or `x y z r g b`) and `f` lines (`a`, `a/b`,
/// `a//c`, `a/b/c`, negative = relative); everything else (vt, vn, g, o, s, usemtl,
/// mtllib, l, comments) is ignored. Vertices without colour in a file where others have
/// colour get white.
///
/// Positive indices may refer to vertices defined later in the file, so their range is
/// checked once the whole file is read; the error names the first offending line.
/// Vertex and face counts are checked against `limits` as they grow (OBJ declares none).
pub fn read_obj_bytes(bytes: &[u8], limits: &ReadLimits) -> Result<PolyMesh, MeshIoError> {
    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut colors: Vec<[u8; 3]> = Vec::new();
    let mut any_color = false;
    let mut faces = PolyList::new();
    let mut face = Vec::new();
    // (line, largest index) of faces with positive indices beyond the vertices seen so far.
    let mut forward: Vec<(usize, i64)> = Vec::new();
    for (ln, line) in lines(bytes) {
        let line = line.split(|&b| b == b'#').next().unwrap_or(&[]);
        let mut t = tokens(line);
        let Some(kw) = t.next() else { continue };
        match kw {
            b"v" => {
                let vals: Vec<&[u8]> = t.collect();
                if vals.len() < 3 {
                    return Err(MeshIoError::Syntax { at: Place::Line(ln), message: format!("vertex has {} coordinates, expected 3 (or 6 with colour)", vals.len()) });
                }
                let mut p = [0.0; 3];
                for c in 0..3 {
                    p[c] = parse_f64(vals[c], || Place::Line(ln))?;
                }
                if positions.len() as u64 >= limits.max_vertices {
                    return Err(limits.exceeded(LimitKind::Vertices, format!("line {ln}: OBJ has")).into());
                }
                positions.push(p);
                if vals.len() >= 6 {
                    let mut c = [0u8; 3];
                    for k in 0..3 {
                        c[k] = unit_to_u8(parse_f64(vals[3 + k], || Place::Line(ln))?);
                    }
                    any_color = true;
                    colors.push(c);
                } else {
                    if vals.len() == 4 {
                        parse_f64(vals[3], || Place::Line(ln))?;
                    }
                    colors.push([255; 3]);
                }
            }
            b"f" => {
                face.clear();
                let n = positions.len() as i64;
                let mut max_forward = None;
                for tok in t {
                    let idx_tok = tok.split(|&b| b == b'/').next().unwrap_or(&[]);
                    let raw = parse_i64(idx_tok, || Place::Line(ln))?;
                    let resolved = match raw {
                        0 => return Err(MeshIoError::ZeroIndex { at: Place::Line(ln) }),
                        r if r < 0 => {
                            let z = n + r;
                            if z < 0 {
                                return Err(MeshIoError::IndexOutOfRange { at: Place::Line(ln), index: raw, vertex_count: positions.len() });
                            }
                            z
                        }
                        r => {
                            if r > n && max_forward.is_none_or(|m| r > m) {
                                max_forward = Some(r);
                            }
                            r - 1
                        }
                    };
                    if resolved > u32::MAX as i64 {
                        return Err(MeshIoError::IndexOutOfRange { at: Place::Line(ln), index: raw, vertex_count: positions.len() });
                    }
                    face.push(resolved as u32);
                }
                if face.len() < 3 {
                    return Err(MeshIoError::TooFewCorners { at: Place::Line(ln), count: face.len() as i64 });
                }
                if let Some(r) = max_forward {
                    forward.push((ln, r));
                }
                if faces.len() as u64 >= limits.max_faces {
                    return Err(limits.exceeded(LimitKind::Faces, format!("line {ln}: OBJ has")).into());
                }
                faces.push(&face);
            }
            _ => {}
        }
    }
    let n = positions.len();
    if let Some(&(ln, index)) = forward.iter().find(|&&(_, r)| r as usize > n) {
        return Err(MeshIoError::IndexOutOfRange { at: Place::Line(ln), index, vertex_count: n });
    }
    super::check_vertex_count(n, || Place::Line(1))?;
    let nf = faces.len();
    Ok(PolyMesh { positions, colors: any_color.then_some(colors), faces, tags: vec![FaceTag::Unknown; nf] })
}
