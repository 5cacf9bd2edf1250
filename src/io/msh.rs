//! Gmsh MSH 4.1 ASCII: the volume elements (prisms, hexahedra) with their boundary faces as
//! physical surfaces, or a boundary mesh alone (triangles, quads) for BEM. Streamed.
//!
//! Layout: one volume entity (physical group `solid`, tag 1) holding every node and the
//! volume elements, one surface entity per boundary group (physical surface of the group's
//! name) holding its triangles and quads, outward. Node order is Gmsh's own (prism: (0,1,2)
//! counter-clockwise seen from (3,4,5); hexahedron: base counter-clockwise seen from the
//! top), which [`crate::solid::elements`] uses, so every Jacobian is positive in Gmsh.

use crate::solid::bem::BoundaryMesh;
use crate::solid::elements::{ElementKind, ElementMesh, SurfaceGroup};
use std::io::{Result, Write};

/// Items between two progress ticks.
pub const TICK: u64 = 1 << 16;

/// Gmsh element type codes.
fn gmsh_type(kind: ElementKind) -> u8 {
    match kind {
        ElementKind::Wedge => 6,
        ElementKind::Hexahedron => 5,
    }
}

fn face_type(corners: usize) -> u8 {
    if corners == 3 {
        2
    } else {
        3
    }
}

fn bbox(points: impl Iterator<Item = [f64; 3]>) -> [f64; 6] {
    let mut b = [f64::INFINITY, f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for p in points {
        for k in 0..3 {
            b[k] = b[k].min(p[k]);
            b[k + 3] = b[k + 3].max(p[k]);
        }
    }
    b
}

fn fmt_box(b: &[f64; 6]) -> String {
    b.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(" ")
}

/// Work units [`write_msh`] reports through its tick callback (nodes + elements + faces).
pub fn work(m: &ElementMesh) -> u64 {
    (m.positions.len() + m.len() + m.surfaces.iter().map(|s| s.faces.len()).sum::<usize>()) as u64
}

/// Counts items and calls `tick` every [`TICK`] of them (and once at the end).
pub(crate) struct Ticker<'a> {
    tick: &'a mut dyn FnMut(u64),
    pending: u64,
}

impl<'a> Ticker<'a> {
    pub(crate) fn new(tick: &'a mut dyn FnMut(u64)) -> Self {
        Ticker { tick, pending: 0 }
    }
    #[inline]
    pub(crate) fn one(&mut self) {
        self.pending += 1;
        if self.pending == TICK {
            (self.tick)(self.pending);
            self.pending = 0;
        }
    }
    pub(crate) fn flush(&mut self) {
        if self.pending > 0 {
            (self.tick)(self.pending);
            self.pending = 0;
        }
    }
}

fn header(w: &mut dyn Write, names: &[(u8, usize, &str)]) -> Result<()> {
    writeln!(w, "$MeshFormat\n4.1 0 8\n$EndMeshFormat")?;
    writeln!(w, "$PhysicalNames\n{}", names.len())?;
    for (dim, tag, name) in names {
        writeln!(w, "{dim} {tag} \"{name}\"")?;
    }
    writeln!(w, "$EndPhysicalNames")
}

fn nodes(w: &mut dyn Write, positions: &[[f64; 3]], dim: u8, tag: usize, t: &mut Ticker<'_>) -> Result<()> {
    let n = positions.len();
    writeln!(w, "$Nodes\n1 {n} 1 {n}\n{dim} {tag} 0 {n}")?;
    for k in 1..=n {
        writeln!(w, "{k}")?;
    }
    for p in positions {
        writeln!(w, "{} {} {}", p[0], p[1], p[2])?;
        t.one();
    }
    writeln!(w, "$EndNodes")
}

fn element_line(w: &mut dyn Write, tag: usize, nodes: &[u32]) -> Result<()> {
    write!(w, "{tag}")?;
    for &v in nodes {
        write!(w, " {}", v + 1)?;
    }
    writeln!(w)
}

/// Writes the volume elements and their grouped boundary faces as MSH 4.1 ASCII. `tick`
/// receives progress in units of [`work`].
pub fn write_msh(w: &mut dyn Write, m: &ElementMesh, tick: &mut dyn FnMut(u64)) -> Result<()> {
    let mut t = Ticker::new(tick);
    let groups: Vec<SurfaceGroup> = m.surfaces.iter().map(|s| s.group).collect();
    let mut names: Vec<(u8, usize, &str)> = vec![(3, 1, "solid")];
    names.extend(groups.iter().map(|g| (2u8, g.code() + 1, g.name())));
    header(w, &names)?;
    // Entities: the volume, then one surface per group with its bounding box.
    writeln!(w, "$Entities\n0 0 {} 1", groups.len())?;
    for s in &m.surfaces {
        let b = bbox(s.faces.iter().flat_map(|&f| m.face_nodes(f)).map(|v| m.positions[v as usize]));
        let tag = s.group.code() + 1;
        writeln!(w, "{tag} {} 1 {tag} 0", fmt_box(&b))?;
    }
    let b = bbox(m.positions.iter().copied());
    let bounding: Vec<String> = groups.iter().map(|g| (g.code() + 1).to_string()).collect();
    writeln!(w, "1 {} 1 1 {} {}", fmt_box(&b), groups.len(), bounding.join(" "))?;
    writeln!(w, "$EndEntities")?;
    nodes(w, &m.positions, 3, 1, &mut t)?;
    // Element blocks: volume blocks, then per group its triangles and its quads.
    let mut surface_blocks = Vec::new();
    for (k, s) in m.surfaces.iter().enumerate() {
        for corners in [3, 4] {
            let n = s.faces.iter().filter(|&&f| m.get(f.element as usize).0.faces()[f.face as usize].len() == corners).count();
            if n > 0 {
                surface_blocks.push((k, corners, n));
            }
        }
    }
    let volume_blocks: Vec<_> = m.blocks.iter().filter(|b| !b.is_empty()).collect();
    let faces: usize = surface_blocks.iter().map(|b| b.2).sum();
    let total = m.len() + faces;
    writeln!(w, "$Elements\n{} {total} 1 {total}", volume_blocks.len() + surface_blocks.len())?;
    let mut tag = 0;
    for b in volume_blocks {
        writeln!(w, "3 1 {} {}", gmsh_type(b.kind), b.len())?;
        for e in b.connectivity.chunks_exact(b.kind.nodes()) {
            tag += 1;
            element_line(w, tag, e)?;
            t.one();
        }
    }
    for (k, corners, n) in surface_blocks {
        writeln!(w, "2 {} {} {n}", m.surfaces[k].group.code() + 1, face_type(corners))?;
        for &f in &m.surfaces[k].faces {
            let nodes = m.face_nodes(f);
            if nodes.len() == corners {
                tag += 1;
                element_line(w, tag, &nodes)?;
                t.one();
            }
        }
    }
    writeln!(w, "$EndElements")?;
    t.flush();
    Ok(())
}

/// Writes a boundary mesh alone (2-D elements: triangles and quads, outward) as MSH 4.1
/// ASCII, one physical surface per group. `tick` receives progress in nodes + faces.
pub fn write_boundary_msh(w: &mut dyn Write, m: &BoundaryMesh, tick: &mut dyn FnMut(u64)) -> Result<()> {
    let mut t = Ticker::new(tick);
    let counts = m.group_counts();
    let groups: Vec<SurfaceGroup> = counts.iter().map(|c| c.0).collect();
    let names: Vec<(u8, usize, &str)> = groups.iter().map(|g| (2u8, g.code() + 1, g.name())).collect();
    header(w, &names)?;
    writeln!(w, "$Entities\n0 0 {} 0", groups.len())?;
    for g in &groups {
        let b = bbox((0..m.len()).filter(|&f| m.groups[f] == *g).flat_map(|f| m.face(f).iter().map(|&v| m.positions[v as usize])));
        let tag = g.code() + 1;
        writeln!(w, "{tag} {} 1 {tag} 0", fmt_box(&b))?;
    }
    writeln!(w, "$EndEntities")?;
    nodes(w, &m.positions, 2, groups.first().map_or(1, |g| g.code() + 1), &mut t)?;
    let mut blocks = Vec::new();
    for g in &groups {
        for corners in [3, 4] {
            let n = (0..m.len()).filter(|&f| m.groups[f] == *g && m.face(f).len() == corners).count();
            if n > 0 {
                blocks.push((g.code() + 1, *g, corners, n));
            }
        }
    }
    let others = (0..m.len()).filter(|&f| !matches!(m.face(f).len(), 3 | 4)).count();
    if others > 0 {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, format!("{others} boundary faces have more than 4 corners; .msh takes triangles and quads (use triangles)")));
    }
    writeln!(w, "$Elements\n{} {} 1 {}", blocks.len(), m.len(), m.len())?;
    let mut tag = 0;
    for (tag_of_group, g, corners, n) in blocks {
        writeln!(w, "2 {tag_of_group} {} {n}", face_type(corners))?;
        for f in (0..m.len()).filter(|&f| m.groups[f] == g && m.face(f).len() == corners) {
            tag += 1;
            element_line(w, tag, m.face(f))?;
            t.one();
        }
    }
    writeln!(w, "$EndElements")?;
    t.flush();
    Ok(())
}
