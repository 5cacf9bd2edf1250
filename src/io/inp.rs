//! Abaqus / CalculiX input (`.inp`): nodes, the volume elements as C3D6 (wedges) and C3D8
//! (hexahedra), the element set `SOLID`, and per boundary group an element-based `*SURFACE`
//! (faces `S1`..`S6` in Abaqus' numbering) with its node set. Streamed.
//!
//! Abaqus' node order for C3D6 and C3D8 is the isoparametric one of
//! [`crate::solid::elements`] (C3D6: face 1 = 1-2-3, face 2 = 4-6-5, faces 3-5 = 1-4-5-2,
//! 2-5-6-3, 3-6-4-1; C3D8: face 1 = 1-2-3-4, face 2 = 5-8-7-6, faces 3-6 = 1-5-6-2, 2-6-7-3,
//! 3-7-8-4, 4-8-5-1), so local face `f` of [`crate::solid::elements::ElementKind::faces`] is
//! `S{f+1}` and every element has positive volume.

use super::msh::Ticker;
use crate::solid::elements::{ElementKind, ElementMesh};
use std::io::{Result, Write};

/// Ids per data line (Abaqus allows at most 16 entries on a data line).
const PER_LINE: usize = 16;

fn abaqus_type(kind: ElementKind) -> &'static str {
    match kind {
        ElementKind::Wedge => "C3D6",
        ElementKind::Hexahedron => "C3D8",
    }
}

fn id_lines(w: &mut dyn Write, ids: impl Iterator<Item = usize>) -> Result<()> {
    let mut on_line = 0;
    for id in ids {
        if on_line > 0 {
            write!(w, ", ")?;
        }
        write!(w, "{id}")?;
        on_line += 1;
        if on_line == PER_LINE {
            writeln!(w)?;
            on_line = 0;
        }
    }
    if on_line > 0 {
        writeln!(w)?;
    }
    Ok(())
}

/// Work units [`write_inp`] reports through its tick callback (nodes + elements + faces).
pub fn work(m: &ElementMesh) -> u64 {
    super::msh::work(m)
}

/// Writes the element mesh as an Abaqus input file. Set and surface names are the group
/// names in upper case (`MEASURED`, `CUTOFF`, `TOP`, ...); `SOLID` holds every element.
pub fn write_inp(w: &mut dyn Write, m: &ElementMesh, tick: &mut dyn FnMut(u64)) -> Result<()> {
    let mut t = Ticker::new(tick);
    writeln!(w, "*HEADING\norgmesh volume elements ({} wedges, {} hexahedra)", m.counts().0, m.counts().1)?;
    writeln!(w, "*NODE")?;
    for (k, p) in m.positions.iter().enumerate() {
        writeln!(w, "{}, {}, {}, {}", k + 1, p[0], p[1], p[2])?;
        t.one();
    }
    // One *ELEMENT block per kind (readers such as meshio keep one block per type); the
    // blocks are in kind order already (wedges are layer 0 only), so ids stay global indices.
    let mut id = 0;
    let mut last = None;
    for b in m.blocks.iter().filter(|b| !b.is_empty()) {
        if last != Some(b.kind) {
            writeln!(w, "*ELEMENT, TYPE={}", abaqus_type(b.kind))?;
            last = Some(b.kind);
        }
        for e in b.connectivity.chunks_exact(b.kind.nodes()) {
            id += 1;
            write!(w, "{id}")?;
            for &v in e {
                write!(w, ", {}", v + 1)?;
            }
            writeln!(w)?;
            t.one();
        }
    }
    writeln!(w, "*ELSET, ELSET=SOLID, GENERATE\n1, {}, 1", m.len().max(1))?;
    for s in &m.surfaces {
        let name = s.group.name().to_ascii_uppercase();
        let mut by_face: Vec<Vec<usize>> = vec![Vec::new(); 6];
        let mut nodes = Vec::new();
        for &f in &s.faces {
            by_face[f.face as usize].push(f.element as usize + 1);
            nodes.extend(m.face_nodes(f));
            t.one();
        }
        for (k, ids) in by_face.iter().enumerate().filter(|(_, ids)| !ids.is_empty()) {
            writeln!(w, "*ELSET, ELSET={name}_S{}", k + 1)?;
            id_lines(w, ids.iter().copied())?;
        }
        writeln!(w, "*SURFACE, TYPE=ELEMENT, NAME={name}")?;
        for (k, _) in by_face.iter().enumerate().filter(|(_, ids)| !ids.is_empty()) {
            writeln!(w, "{name}_S{}, S{}", k + 1, k + 1)?;
        }
        nodes.sort_unstable();
        nodes.dedup();
        writeln!(w, "*NSET, NSET={name}")?;
        id_lines(w, nodes.iter().map(|&v| v as usize + 1))?;
    }
    t.flush();
    Ok(())
}
