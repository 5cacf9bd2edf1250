//! Geomview OFF / COFF (ascii). One vertex or face per line, as virtually all writers do;
//! line-based parsing is what lets us tolerate optional trailing colour values.

use super::limits::{LimitKind, ReadLimits};
use super::{lines, parse_f64, parse_i64, tokens, unit_to_u8, MeshIoError, Place};
use crate::mesh::{FaceTag, PolyList, PolyMesh};
use std::io::Write;

/// Header keyword flags.
#[derive(Default, Clone, Copy)]
struct Kind {
    color: bool,
    normal: bool,
    texture: bool,
}

/// OFF keyword with its optional prefixes (`ST`, `C`, `N`; `4` and `n` are recognised
/// only to be refused with a clear error).
fn keyword(tok: &[u8]) -> Option<(Kind, bool)> {
    let prefix = tok.strip_suffix(b"OFF")?;
    let mut k = Kind::default();
    let mut rest = prefix;
    if let Some(r) = rest.strip_prefix(b"ST") {
        k.texture = true;
        rest = r;
    }
    let mut unsupported = false;
    for &c in rest {
        match c {
            b'C' => k.color = true,
            b'N' => k.normal = true,
            b'4' | b'n' => unsupported = true,
            _ => return None,
        }
    }
    Some((k, unsupported))
}

/// True for `OFF`, `COFF`, `NOFF`, `CNOFF`, `STOFF`, … (used by format sniffing).
pub fn is_off_keyword(tok: &[u8]) -> bool {
    keyword(tok).is_some()
}

/// Writes `OFF` (or `COFF` with `x y z r g b 255` vertices), `V F 0`, `n i0 i1 …` faces.
pub fn write_off(w: &mut dyn Write, mesh: &PolyMesh) -> Result<(), MeshIoError> {
    writeln!(w, "{}", if mesh.colors.is_some() { "COFF" } else { "OFF" })?;
    writeln!(w, "{} {} 0", mesh.positions.len(), mesh.faces.len())?;
    for (i, p) in mesh.positions.iter().enumerate() {
        match &mesh.colors {
            Some(c) => writeln!(w, "{} {} {} {} {} {} 255", p[0], p[1], p[2], c[i][0], c[i][1], c[i][2])?,
            None => writeln!(w, "{} {} {}", p[0], p[1], p[2])?,
        }
    }
    for f in mesh.faces.iter() {
        write!(w, "{}", f.len())?;
        for &i in f {
            write!(w, " {i}")?;
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}

/// Reads OFF/COFF/NOFF/CNOFF (also header-less files that start with the counts).
/// `#` comments and blank lines are skipped; values after a face's indices (face
/// colours) and after a vertex's coordinates in plain OFF are ignored.
pub fn read_off_bytes(bytes: &[u8], limits: &ReadLimits) -> Result<PolyMesh, MeshIoError> {
    if bytes.is_empty() {
        return Err(MeshIoError::Empty);
    }
    let mut data = lines(bytes).map(|(n, l)| (n, l.split(|&b| b == b'#').next().unwrap_or(&[]))).filter(|(_, l)| tokens(l).next().is_some());
    let Some((ln, first)) = data.next() else {
        return Err(MeshIoError::Syntax { at: Place::Line(1), message: "no OFF header or counts (file has only comments or blanks)".into() });
    };
    let mut toks: Vec<&[u8]> = tokens(first).collect();
    let mut kind = Kind::default();
    let mut counts_line = ln;
    if let Some((k, unsupported)) = keyword(toks[0]) {
        if unsupported {
            return Err(MeshIoError::Unsupported { at: Place::Line(ln), what: format!("OFF variant {:?} (only 3-D OFF, COFF, NOFF)", String::from_utf8_lossy(toks[0])) });
        }
        kind = k;
        toks.remove(0);
        if toks.first().is_some_and(|t| t.eq_ignore_ascii_case(b"BINARY")) {
            return Err(MeshIoError::Unsupported { at: Place::Line(ln), what: "binary OFF".into() });
        }
        if toks.is_empty() {
            let Some((ln, l)) = data.next() else {
                return Err(MeshIoError::Truncated { at: Place::Line(ln + 1) });
            };
            counts_line = ln;
            toks = tokens(l).collect();
        }
    } else if parse_i64(toks[0], || Place::Line(ln)).is_err() {
        return Err(MeshIoError::BadMagic { expected: "'OFF' (or COFF, NOFF)", found: String::from_utf8_lossy(&first[..first.len().min(40)]).into_owned() });
    }
    if toks.len() < 2 {
        return Err(MeshIoError::Syntax { at: Place::Line(counts_line), message: "expected counts 'vertices faces edges'".into() });
    }
    let count = |t: &[u8]| -> Result<u64, MeshIoError> {
        let v = parse_i64(t, || Place::Line(counts_line))?;
        u64::try_from(v).map_err(|_| MeshIoError::Syntax { at: Place::Line(counts_line), message: format!("count {v} is negative") })
    };
    let (nv, nf) = (count(toks[0])?, count(toks[1])?);
    // The shortest vertex line is "0 0 0" (5 bytes), the shortest face "3 0 1 2" (7).
    let line_end = bytes.split(|&b| b == b'\n').take(counts_line).map(|l| l.len() + 1).sum::<usize>();
    let remaining = bytes.len().saturating_sub(line_end);
    let vbytes = nv.checked_mul(5).filter(|&b| b <= remaining as u64);
    let Some(vbytes) = vbytes else {
        return Err(MeshIoError::AbsurdCount { element: "vertex".into(), count: nv, remaining, max: remaining as u64 / 5 });
    };
    let left = remaining - vbytes as usize;
    if nf.checked_mul(7).is_none_or(|b| b > left as u64) {
        return Err(MeshIoError::AbsurdCount { element: "face".into(), count: nf, remaining: left, max: left as u64 / 7 });
    }
    limits.check(LimitKind::Vertices, || format!("line {counts_line}: header declares"), nv)?;
    limits.check(LimitKind::Faces, || format!("line {counts_line}: header declares"), nf)?;
    let (nv, nf) = (nv as usize, nf as usize);
    super::check_vertex_count(nv, || Place::Line(counts_line))?;

    let mut positions = Vec::with_capacity(nv);
    let mut colors: Vec<[u8; 3]> = Vec::with_capacity(if kind.color { nv } else { 0 });
    let colour_at = 3 + if kind.normal { 3 } else { 0 } + if kind.texture { 2 } else { 0 };
    for i in 0..nv {
        let Some((ln, l)) = data.next() else {
            return Err(MeshIoError::Truncated { at: Place::item("vertex", i) });
        };
        let t: Vec<&[u8]> = tokens(l).collect();
        if t.len() < 3 {
            return Err(MeshIoError::Syntax { at: Place::Line(ln), message: format!("vertex has {} coordinates, expected 3", t.len()) });
        }
        let mut p = [0.0; 3];
        for c in 0..3 {
            p[c] = parse_f64(t[c], || Place::Line(ln))?;
        }
        positions.push(p);
        if kind.color {
            let Some(ct) = t.get(colour_at..colour_at + 3) else {
                return Err(MeshIoError::Syntax { at: Place::Line(ln), message: "vertex has no 'r g b' colour, which COFF requires".into() });
            };
            let ints: Option<Vec<i64>> = ct.iter().map(|x| std::str::from_utf8(x).ok()?.parse::<i64>().ok()).collect();
            let c = match ints {
                Some(v) => [v[0], v[1], v[2]].map(|x| x.clamp(0, 255) as u8),
                None => {
                    let mut c = [0u8; 3];
                    for k in 0..3 {
                        c[k] = unit_to_u8(parse_f64(ct[k], || Place::Line(ln))?);
                    }
                    c
                }
            };
            colors.push(c);
        }
    }
    let mut faces = PolyList::with_capacity(nf, 3);
    let mut face = Vec::new();
    for i in 0..nf {
        let Some((ln, l)) = data.next() else {
            return Err(MeshIoError::Truncated { at: Place::item("face", i) });
        };
        let mut t = tokens(l);
        let n = parse_i64(t.next().unwrap_or(&[]), || Place::Line(ln))?;
        if n < 3 {
            return Err(MeshIoError::TooFewCorners { at: Place::Line(ln), count: n });
        }
        face.clear();
        for k in 0..n {
            let Some(tok) = t.next() else {
                return Err(MeshIoError::Syntax { at: Place::Line(ln), message: format!("face declares {n} vertices but lists only {k}") });
            };
            let idx = parse_i64(tok, || Place::Line(ln))?;
            if idx < 0 || idx as u64 >= nv as u64 {
                return Err(MeshIoError::IndexOutOfRange { at: Place::Line(ln), index: idx, vertex_count: nv });
            }
            face.push(idx as u32);
        }
        faces.push(&face);
    }
    Ok(PolyMesh { positions, colors: kind.color.then_some(colors), faces, tags: vec![FaceTag::Unknown; nf] })
}
