//! PLY (ascii, binary little and big endian). Positions are written as `double` so that
//! volumes computed from a re-read mesh are bit-identical to the original.
//!
//! The reader follows the header exactly: any scalar types in any order, unknown
//! elements and properties (lists included) are skipped item by item. Counts are checked
//! against the bytes that remain before anything is allocated, so a hostile header
//! cannot make us reserve gigabytes; the vertex and face counts are checked against
//! [`ReadLimits`] as well.
//!
//! Faces come from a `face` element (polygons) and from a `tristrips` element (the form of
//! several classic test meshes, e.g. the Igea head): each item is a list of vertex indices
//! where `-1` restarts the strip; triangle `k` of a strip is `(s[k], s[k+1], s[k+2])` for
//! even `k` and `(s[k+1], s[k], s[k+2])` for odd `k`, so every triangle keeps the strip's
//! orientation. Triangles with a repeated index (the zero-area joints strips use to turn)
//! are dropped; they still count for the alternation.

use super::limits::{LimitKind, ReadLimits};
use super::{unit_to_u8, Encoding, MeshIoError, Place};
use crate::mesh::{FaceTag, PolyList, PolyMesh};
use std::io::Write;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
    fn is_float(self) -> bool {
        matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Clone, Debug)]
enum Prop {
    Scalar { ty: Scalar, name: String },
    List { count: Scalar, item: Scalar, name: String },
}

impl Prop {
    fn name(&self) -> &str {
        match self {
            Prop::Scalar { name, .. } | Prop::List { name, .. } => name,
        }
    }
    /// Fewest bytes (binary) this property can occupy in one item.
    fn min_bytes(&self) -> usize {
        match self {
            Prop::Scalar { ty, .. } => ty.size(),
            Prop::List { count, .. } => count.size(),
        }
    }
}

#[derive(Debug)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Prop>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Ascii,
    Le,
    Be,
}

/// Writes PLY with `double` positions, optional `uchar` colours and a face list whose
/// count type is `uchar` unless some face has more than 255 corners (then `uint`).
pub fn write_ply(w: &mut dyn Write, mesh: &PolyMesh, encoding: Encoding) -> Result<(), MeshIoError> {
    let big_faces = mesh.faces.iter().any(|f| f.len() > 255);
    let index_ty = if mesh.positions.len() > i32::MAX as usize { "uint" } else { "int" };
    let fmt = match encoding {
        Encoding::Ascii => "ascii",
        Encoding::Binary => "binary_little_endian",
    };
    writeln!(w, "ply\nformat {fmt} 1.0\ncomment orgmesh")?;
    writeln!(w, "element vertex {}", mesh.positions.len())?;
    writeln!(w, "property double x\nproperty double y\nproperty double z")?;
    if mesh.colors.is_some() {
        writeln!(w, "property uchar red\nproperty uchar green\nproperty uchar blue")?;
    }
    writeln!(w, "element face {}", mesh.faces.len())?;
    writeln!(w, "property list {} {index_ty} vertex_indices", if big_faces { "uint" } else { "uchar" })?;
    writeln!(w, "end_header")?;
    match encoding {
        Encoding::Ascii => {
            for (i, p) in mesh.positions.iter().enumerate() {
                write!(w, "{} {} {}", p[0], p[1], p[2])?;
                if let Some(c) = &mesh.colors {
                    write!(w, " {} {} {}", c[i][0], c[i][1], c[i][2])?;
                }
                w.write_all(b"\n")?;
            }
            for f in mesh.faces.iter() {
                write!(w, "{}", f.len())?;
                for &i in f {
                    write!(w, " {i}")?;
                }
                w.write_all(b"\n")?;
            }
        }
        Encoding::Binary => {
            for (i, p) in mesh.positions.iter().enumerate() {
                for x in p {
                    w.write_all(&x.to_le_bytes())?;
                }
                if let Some(c) = &mesh.colors {
                    w.write_all(&c[i])?;
                }
            }
            for f in mesh.faces.iter() {
                if big_faces {
                    w.write_all(&(f.len() as u32).to_le_bytes())?;
                } else {
                    w.write_all(&[f.len() as u8])?;
                }
                for &i in f {
                    w.write_all(&i.to_le_bytes())?;
                }
            }
        }
    }
    Ok(())
}

fn syntax(line: usize, message: String) -> MeshIoError {
    MeshIoError::Syntax { at: Place::Line(line), message }
}

/// Parses the header; returns format, elements and the offset where data starts.
fn parse_header(bytes: &[u8]) -> Result<(Format, Vec<Element>, usize), MeshIoError> {
    let first_end = bytes.iter().position(|&b| b == b'\n').unwrap_or(bytes.len());
    let first = &bytes[..first_end];
    if first.strip_suffix(b"\r").unwrap_or(first) != b"ply" {
        let shown: String = String::from_utf8_lossy(&first[..first.len().min(40)]).into_owned();
        return Err(MeshIoError::BadMagic { expected: "'ply'", found: shown });
    }
    let mut pos = first_end + 1;
    let mut ln = 1;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        ln += 1;
        if pos >= bytes.len() {
            return Err(syntax(ln, "header ends without 'end_header' (file is truncated)".into()));
        }
        let end = bytes[pos..].iter().position(|&b| b == b'\n').map_or(bytes.len(), |k| pos + k);
        let raw = &bytes[pos..end];
        pos = (end + 1).min(bytes.len());
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        let line = std::str::from_utf8(raw).map_err(|_| syntax(ln, "header line is not text".into()))?;
        let t: Vec<&str> = line.split_ascii_whitespace().collect();
        let Some(&kw) = t.first() else { continue };
        match kw {
            "comment" | "obj_info" => {}
            "end_header" => break,
            "format" => {
                if t.len() < 2 {
                    return Err(syntax(ln, "'format' line needs a format name".into()));
                }
                format = Some(match t[1] {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Le,
                    "binary_big_endian" => Format::Be,
                    other => return Err(MeshIoError::Unsupported { at: Place::Line(ln), what: format!("format {other:?}") }),
                });
            }
            "element" => {
                if t.len() != 3 {
                    return Err(syntax(ln, format!("expected 'element <name> <count>', found {line:?}")));
                }
                let count = t[2].parse::<u64>().map_err(|_| syntax(ln, format!("element count {:?} is not a non-negative integer", t[2])))?;
                elements.push(Element { name: t[1].to_string(), count, props: Vec::new() });
            }
            "property" => {
                let Some(el) = elements.last_mut() else {
                    return Err(syntax(ln, "'property' before any 'element'".into()));
                };
                let bad_type = |s: &str| syntax(ln, format!("unknown property type {s:?}"));
                let prop = if t.get(1) == Some(&"list") {
                    if t.len() != 5 {
                        return Err(syntax(ln, format!("expected 'property list <count type> <item type> <name>', found {line:?}")));
                    }
                    let count = Scalar::parse(t[2]).ok_or_else(|| bad_type(t[2]))?;
                    let item = Scalar::parse(t[3]).ok_or_else(|| bad_type(t[3]))?;
                    if count.is_float() {
                        return Err(syntax(ln, format!("list count type {:?} must be an integer type", t[2])));
                    }
                    Prop::List { count, item, name: t[4].to_string() }
                } else {
                    if t.len() != 3 {
                        return Err(syntax(ln, format!("expected 'property <type> <name>', found {line:?}")));
                    }
                    Prop::Scalar { ty: Scalar::parse(t[1]).ok_or_else(|| bad_type(t[1]))?, name: t[2].to_string() }
                };
                el.props.push(prop);
            }
            _ => return Err(syntax(ln, format!("unexpected header line {line:?}"))),
        }
    }
    let format = format.ok_or_else(|| MeshIoError::Syntax { at: Place::Header, message: "no 'format' line".into() })?;
    Ok((format, elements, pos))
}

/// Sequential reader over the data section, binary or ascii.
struct Data<'a> {
    bytes: &'a [u8],
    pos: usize,
    format: Format,
    line: usize,
}

enum ReadErr {
    Eof,
    Bad(String),
}

impl Data<'_> {
    fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }
    fn read(&mut self, ty: Scalar) -> Result<f64, ReadErr> {
        match self.format {
            Format::Ascii => {
                while self.pos < self.bytes.len() && self.bytes[self.pos].is_ascii_whitespace() {
                    if self.bytes[self.pos] == b'\n' {
                        self.line += 1;
                    }
                    self.pos += 1;
                }
                let start = self.pos;
                while self.pos < self.bytes.len() && !self.bytes[self.pos].is_ascii_whitespace() {
                    self.pos += 1;
                }
                if start == self.pos {
                    return Err(ReadErr::Eof);
                }
                let tok = &self.bytes[start..self.pos];
                let v = std::str::from_utf8(tok).ok().and_then(|s| s.parse::<f64>().ok());
                match v {
                    Some(v) if ty.is_float() || (v.is_finite() && v.fract() == 0.0) => Ok(v),
                    _ => Err(ReadErr::Bad(String::from_utf8_lossy(tok).into_owned())),
                }
            }
            Format::Le | Format::Be => {
                let n = ty.size();
                if self.remaining() < n {
                    return Err(ReadErr::Eof);
                }
                let mut b = [0u8; 8];
                b[..n].copy_from_slice(&self.bytes[self.pos..self.pos + n]);
                self.pos += n;
                if self.format == Format::Be {
                    b[..n].reverse();
                }
                Ok(match ty {
                    Scalar::I8 => b[0] as i8 as f64,
                    Scalar::U8 => b[0] as f64,
                    Scalar::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
                    Scalar::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
                    Scalar::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                    Scalar::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                    Scalar::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                    Scalar::F64 => f64::from_le_bytes(b),
                })
            }
        }
    }
    /// Reads one value, turning failures into errors that name element item and place.
    fn value(&mut self, ty: Scalar, el: &str, idx: usize) -> Result<f64, MeshIoError> {
        self.read(ty).map_err(|e| match e {
            ReadErr::Eof => MeshIoError::Truncated { at: Place::item(el, idx) },
            ReadErr::Bad(token) => MeshIoError::BadNumber { at: Place::Line(self.line), token },
        })
    }
    /// Reads a list count and checks that a binary file can still hold its items.
    fn list_len(&mut self, count: Scalar, item: Scalar, el: &str, idx: usize) -> Result<u64, MeshIoError> {
        let n = self.value(count, el, idx)?;
        if n < 0.0 {
            return Err(MeshIoError::Syntax { at: self.place(el, idx), message: format!("list length {n} is negative") });
        }
        let n = n as u64;
        if self.format != Format::Ascii && n.saturating_mul(item.size() as u64) > self.remaining() as u64 {
            return Err(MeshIoError::Truncated { at: Place::item(el, idx) });
        }
        Ok(n)
    }
    fn skip(&mut self, prop: &Prop, el: &str, idx: usize) -> Result<(), MeshIoError> {
        match prop {
            Prop::Scalar { ty, .. } => {
                self.value(*ty, el, idx)?;
            }
            Prop::List { count, item, .. } => {
                let n = self.list_len(*count, *item, el, idx)?;
                if self.format == Format::Ascii {
                    for _ in 0..n {
                        self.value(*item, el, idx)?;
                    }
                } else {
                    self.pos += n as usize * item.size();
                }
            }
        }
        Ok(())
    }
    fn place(&self, el: &str, idx: usize) -> Place {
        match self.format {
            Format::Ascii => Place::Line(self.line),
            _ => Place::item(el, idx),
        }
    }
}

/// Appends the triangles of one strip (no `-1` inside): triangle `k` is `(s[k], s[k+1],
/// s[k+2])`, its two first corners swapped for odd `k`; triangles with a repeated corner
/// are skipped.
fn strip_triangles(s: &[u32], faces: &mut PolyList, limits: &ReadLimits) -> Result<(), MeshIoError> {
    for (k, w) in s.windows(3).enumerate() {
        let t = if k % 2 == 0 { [w[0], w[1], w[2]] } else { [w[1], w[0], w[2]] };
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            continue;
        }
        if faces.len() as u64 >= limits.max_faces {
            return Err(limits.exceeded(LimitKind::Faces, "faces and tristrips give").into());
        }
        faces.push(&t);
    }
    Ok(())
}

fn colour_byte(v: f64, ty: Scalar) -> u8 {
    if ty.is_float() {
        unit_to_u8(v)
    } else {
        v.clamp(0.0, 255.0) as u8
    }
}

/// The vertex and face counts a PLY header declares, when the whole header is in `head`
/// (so that a file can be refused before the rest of it is read).
pub(crate) fn declared_counts(head: &[u8]) -> Option<(u64, u64)> {
    let (_, elements, _) = parse_header(head).ok()?;
    let count = |name: &str| elements.iter().find(|e| e.name == name).map_or(0, |e| e.count);
    Some((count("vertex"), count("face")))
}

/// Reads PLY; needs a `vertex` element with `x y z`, optionally `red green blue` and a
/// `face` element with a `vertex_indices` (or `vertex_index`) list.
pub fn read_ply_bytes(bytes: &[u8], limits: &ReadLimits) -> Result<PolyMesh, MeshIoError> {
    if bytes.is_empty() {
        return Err(MeshIoError::Empty);
    }
    let (format, elements, start) = parse_header(bytes)?;
    // Reject counts the data cannot hold before allocating anything.
    let mut remaining = bytes.len() - start;
    for el in &elements {
        let min: usize = match format {
            Format::Ascii => el.props.len(), // every property needs at least a 1-byte token
            _ => el.props.iter().map(Prop::min_bytes).sum(),
        };
        if min == 0 {
            continue;
        }
        let need = el.count.checked_mul(min as u64).filter(|&n| n <= remaining as u64);
        match need {
            Some(n) => remaining -= n as usize,
            None => {
                return Err(MeshIoError::AbsurdCount { element: el.name.clone(), count: el.count, remaining, max: (remaining / min) as u64 });
            }
        }
    }
    let vertex = elements.iter().find(|e| e.name == "vertex").ok_or_else(|| MeshIoError::Syntax { at: Place::Header, message: "no 'vertex' element".into() })?;
    limits.check(LimitKind::Vertices, || "header declares".into(), vertex.count)?;
    if let Some(el) = elements.iter().find(|e| e.name == "face") {
        limits.check(LimitKind::Faces, || "header declares".into(), el.count)?;
    }
    let nv = vertex.count as usize;
    super::check_vertex_count(nv, || Place::Header)?;
    let find = |names: &[&str]| -> Option<(usize, Scalar)> {
        vertex.props.iter().enumerate().find_map(|(k, p)| match p {
            Prop::Scalar { ty, name } if names.contains(&name.as_str()) => Some((k, *ty)),
            _ => None,
        })
    };
    let mut xyz = [0usize; 3];
    for (c, n) in ["x", "y", "z"].iter().enumerate() {
        xyz[c] = find(&[n]).ok_or_else(|| MeshIoError::Syntax { at: Place::Header, message: format!("vertex element has no scalar property '{n}'") })?.0;
    }
    let rgb = match (find(&["red", "diffuse_red"]), find(&["green", "diffuse_green"]), find(&["blue", "diffuse_blue"])) {
        (Some(r), Some(g), Some(b)) => Some([r, g, b]),
        _ => None,
    };

    let mut d = Data { bytes, pos: start, format, line: 1 + bytes[..start].iter().filter(|&&b| b == b'\n').count() };
    let mut positions = Vec::new();
    let mut colors: Vec<[u8; 3]> = Vec::new();
    let mut faces = PolyList::new();
    let mut face: Vec<u32> = Vec::new();
    let mut seen_vertex = false;
    let mut seen_face = false;
    let mut seen_strips = false;
    let mut strip: Vec<u32> = Vec::new();
    for el in &elements {
        let n = el.count as usize;
        if el.props.is_empty() {
            continue;
        }
        let is_vertex = el.name == "vertex" && !seen_vertex;
        let index_list = |el: &Element| -> Result<usize, MeshIoError> {
            let k = el.props.iter().position(|p| matches!(p.name(), "vertex_indices" | "vertex_index"));
            match k.map(|k| (k, &el.props[k])) {
                Some((k, Prop::List { .. })) => Ok(k),
                Some(_) => Err(MeshIoError::Syntax { at: Place::Header, message: format!("{} property 'vertex_indices' is not a list", el.name) }),
                None => Err(MeshIoError::Syntax { at: Place::Header, message: format!("{} element has no 'vertex_indices' list", el.name) }),
            }
        };
        let face_prop = if el.name == "face" && !seen_face { Some(index_list(el)?) } else { None };
        let strip_prop = if el.name == "tristrips" && !seen_strips { Some(index_list(el)?) } else { None };
        if is_vertex {
            seen_vertex = true;
            positions.reserve_exact(n);
            if rgb.is_some() {
                colors.reserve_exact(n);
            }
            let mut vals = vec![0.0f64; el.props.len()];
            for i in 0..n {
                for (k, p) in el.props.iter().enumerate() {
                    match p {
                        Prop::Scalar { ty, .. } => vals[k] = d.value(*ty, "vertex", i)?,
                        list => d.skip(list, "vertex", i)?,
                    }
                }
                positions.push([vals[xyz[0]], vals[xyz[1]], vals[xyz[2]]]);
                if let Some(rgb) = rgb {
                    colors.push(rgb.map(|(k, ty)| colour_byte(vals[k], ty)));
                }
            }
        } else if let Some(fk) = face_prop {
            seen_face = true;
            if faces.is_empty() {
                faces = PolyList::with_capacity(n, 3);
            }
            for i in 0..n {
                for (k, p) in el.props.iter().enumerate() {
                    match p {
                        Prop::List { count, item, .. } if k == fk => {
                            let len = d.list_len(*count, *item, "face", i)?;
                            if len < 3 {
                                return Err(MeshIoError::TooFewCorners { at: d.place("face", i), count: len as i64 });
                            }
                            face.clear();
                            for _ in 0..len {
                                let v = d.value(*item, "face", i)?;
                                if !(v >= 0.0 && v < nv as f64 && v.fract() == 0.0) {
                                    return Err(MeshIoError::IndexOutOfRange { at: d.place("face", i), index: v as i64, vertex_count: nv });
                                }
                                face.push(v as u32);
                            }
                            if faces.len() as u64 >= limits.max_faces {
                                return Err(limits.exceeded(LimitKind::Faces, "faces and tristrips give").into());
                            }
                            faces.push(&face);
                        }
                        other => d.skip(other, "face", i)?,
                    }
                }
            }
        } else if let Some(sk) = strip_prop {
            seen_strips = true;
            for i in 0..n {
                for (k, p) in el.props.iter().enumerate() {
                    match p {
                        Prop::List { count, item, .. } if k == sk => {
                            let len = d.list_len(*count, *item, "tristrips", i)?;
                            strip.clear();
                            for _ in 0..len {
                                let v = d.value(*item, "tristrips", i)?;
                                if v == -1.0 {
                                    strip_triangles(&strip, &mut faces, limits)?;
                                    strip.clear();
                                    continue;
                                }
                                if !(v >= 0.0 && v < nv as f64 && v.fract() == 0.0) {
                                    return Err(MeshIoError::IndexOutOfRange { at: d.place("tristrips", i), index: v as i64, vertex_count: nv });
                                }
                                strip.push(v as u32);
                            }
                            strip_triangles(&strip, &mut faces, limits)?;
                        }
                        other => d.skip(other, "tristrips", i)?,
                    }
                }
            }
        } else {
            for i in 0..n {
                for p in &el.props {
                    d.skip(p, &el.name, i)?;
                }
            }
        }
    }
    let nf = faces.len();
    Ok(PolyMesh { positions, colors: rgb.map(|_| colors), faces, tags: vec![FaceTag::Unknown; nf] })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solid::validity::{analyze, Condition};

    /// The unit cube's corners: bottom 0..3 counter-clockwise from above, top 4..7 above them.
    const CUBE: [[f64; 3]; 8] = [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.], [0., 0., 1.], [1., 0., 1.], [1., 1., 1.], [0., 1., 1.]];
    /// The four walls, then (after a restart) the top and the bottom.
    const STRIPS: [i32; 20] = [4, 0, 5, 1, 6, 2, 7, 3, 4, 0, -1, 4, 5, 7, 6, -1, 0, 3, 1, 2];

    fn ascii(strips: &[&[i32]]) -> Vec<u8> {
        let mut s = format!("ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\nelement tristrips {}\nproperty list int int vertex_indices\nend_header\n", strips.len());
        for p in CUBE {
            s += &format!("{} {} {}\n", p[0], p[1], p[2]);
        }
        for st in strips {
            s += &format!("{} {}\n", st.len(), st.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(" "));
        }
        s.into_bytes()
    }

    fn binary(strips: &[&[i32]], big_endian: bool) -> Vec<u8> {
        let fmt = if big_endian { "binary_big_endian" } else { "binary_little_endian" };
        let mut b = format!("ply\nformat {fmt} 1.0\nelement vertex 8\nproperty double x\nproperty double y\nproperty double z\nelement tristrips {}\nproperty list int int vertex_indices\nend_header\n", strips.len()).into_bytes();
        let put = |b: &mut Vec<u8>, x: &[u8]| if big_endian { b.extend(x.iter().rev()) } else { b.extend(x) };
        for p in CUBE {
            for x in p {
                put(&mut b, &x.to_le_bytes());
            }
        }
        for st in strips {
            put(&mut b, &(st.len() as i32).to_le_bytes());
            for i in st.iter() {
                put(&mut b, &i.to_le_bytes());
            }
        }
        b
    }

    fn assert_unit_cube(bytes: &[u8]) {
        let m = read_ply_bytes(bytes, &ReadLimits::default()).unwrap();
        assert_eq!(m.faces.len(), 12);
        assert!(m.faces.iter().all(|f| f.len() == 3));
        let r = analyze(&m);
        assert_eq!(r.condition, Condition::Solid, "{r:?}");
        assert!((r.volume - 1.0).abs() < 1e-12, "volume {} (inside-out if negative)", r.volume);
    }

    #[test]
    fn tristrips_with_restarts_give_an_oriented_closed_cube() {
        assert_unit_cube(&ascii(&[&STRIPS]));
        assert_unit_cube(&binary(&[&STRIPS], false));
        assert_unit_cube(&binary(&[&STRIPS], true));
        // One strip per item and no restart, and the caps joined by zero-area turns (the
        // repeated indices keep the alternation: 4 skipped triangles).
        let walls: &[i32] = &STRIPS[..10];
        let caps: &[i32] = &[4, 5, 7, 6, 6, 0, 0, 3, 1, 2];
        assert_unit_cube(&ascii(&[walls, caps]));
        assert_unit_cube(&binary(&[walls, caps], false));
    }

    #[test]
    fn tetrahedron_as_one_strip_alternates_winding() {
        let src = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement tristrips 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 -1\n6 0 1 2 3 0 1\n";
        let m = read_ply_bytes(src.as_bytes(), &ReadLimits::default()).unwrap();
        let tris: Vec<&[u32]> = m.faces.iter().collect();
        assert_eq!(tris, vec![&[0, 1, 2][..], &[2, 1, 3], &[2, 3, 0], &[0, 3, 1]]);
        let r = analyze(&m);
        assert_eq!(r.condition, Condition::Solid);
        assert!((r.volume - 1.0 / 6.0).abs() < 1e-12);
    }

    #[test]
    fn tristrips_errors_and_limits() {
        let bad = ascii(&[&[0, 1, 9]]);
        let e = read_ply_bytes(&bad, &ReadLimits::default()).unwrap_err();
        assert!(matches!(e, MeshIoError::IndexOutOfRange { index: 9, vertex_count: 8, .. }), "{e:?}");
        let e = read_ply_bytes(&ascii(&[&[0, 1, -2]]), &ReadLimits::default()).unwrap_err();
        assert!(matches!(e, MeshIoError::IndexOutOfRange { index: -2, .. }), "{e:?}");
        let b = binary(&[&STRIPS[..12]], false);
        let e = read_ply_bytes(&b[..b.len() - 4], &ReadLimits::default()).unwrap_err();
        assert!(matches!(e, MeshIoError::Truncated { .. }), "{e:?}");
        // Strips shorter than 3 give no triangles (not an error).
        assert_eq!(read_ply_bytes(&ascii(&[&[0, 1], &[-1], &[]]), &ReadLimits::default()).unwrap().faces.len(), 0);
        let few = ReadLimits { max_faces: 11, ..ReadLimits::default() };
        let e = read_ply_bytes(&ascii(&[&STRIPS]), &few).unwrap_err();
        assert_eq!(e.to_string(), "faces and tristrips give more than 11 faces, the limit (raise it with --max-faces)");
        let e = read_ply_bytes(&ascii(&[&STRIPS]), &ReadLimits { max_vertices: 7, ..ReadLimits::default() }).unwrap_err();
        assert_eq!(e.to_string(), "header declares 8 vertices, more than the limit of 7 (raise it with --max-vertices)");
    }

    #[test]
    fn faces_and_strips_together_and_bom() {
        let src = "\u{feff}ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nelement tristrips 1\nproperty list int int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 -1\n3 0 1 2\n4 2 1 3 0\n";
        let m = crate::io::read_mesh_bytes(src.as_bytes(), crate::io::MeshFormat::Ply).unwrap();
        assert_eq!(m.faces.len(), 3);
        assert_eq!(crate::io::MeshFormat::sniff(src.as_bytes()), Some(crate::io::MeshFormat::Ply));
    }
}
