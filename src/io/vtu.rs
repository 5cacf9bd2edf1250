//! VTK XML unstructured grids (`.vtu`): the volume elements (wedges, hexahedra) and boundary
//! meshes (triangles, quads, polygons), read by ParaView, meshio and most FEM
//! pre-processors. ASCII, streamed.
//!
//! VTK changed the linear wedge between 9.6 and 9.7 (merge request 12988: parametric
//! coordinates, shape functions and face winding now follow the isoparametric order of Gmsh
//! and Abaqus). The file format records nothing about it: VTK 9.7.2 reads the same
//! connectivity under any `version` attribute (measured 0.1 to 2.4) without conversion, and
//! its writer still writes `version="0.1"`/`"1.0"` files. So no `VTK_WEDGE` connectivity is
//! positive in both 9.6 and 9.7, and meshio (which keeps VTK's documented, pre-9.7 order and
//! permutes wedges into Gmsh prisms) agrees with 9.6 only. [`VtuWedges`] picks what a wedge
//! becomes; the default writes each wedge as a hexahedron with its axis edge collapsed,
//! whose order did not change and which VTK 9.6, VTK 9.7 and meshio all read with positive
//! volume (the same solid: the collapsed hexahedron's trilinear map covers the wedge).

use crate::solid::bem::BoundaryMesh;
use crate::solid::elements::{ElementKind, ElementMesh};
use std::io::Write;

/// How `.vtu` stores wedges (the hexahedra are the same in every VTK version).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VtuWedges {
    /// `VTK_HEXAHEDRON` with the two axis nodes repeated (`o0 a b o0 o1 d c o1`): positive in
    /// VTK 9.6, VTK 9.7 and meshio, at the cost of a degenerate (zero-length) edge pair. The
    /// default, because it is the only choice every reader measures the same.
    #[default]
    CollapsedHexahedron,
    /// `VTK_WEDGE` in the isoparametric order (VTK ≥ 9.7, Gmsh): positive in VTK 9.7,
    /// negative in VTK ≤ 9.6 and after meshio's conversion to Gmsh.
    Wedge97,
    /// `VTK_WEDGE` in VTK's documented pre-9.7 order (the base triangle mirrored): positive in
    /// VTK ≤ 9.6 and through meshio, negative in VTK 9.7.
    Wedge96,
}

/// The cell of one element as `.vtu` stores it: (VTK type, nodes).
fn vtk_cell(kind: ElementKind, e: &[u32], wedges: VtuWedges, out: &mut Vec<u32>) -> u8 {
    out.clear();
    match (kind, wedges) {
        (ElementKind::Hexahedron, _) => {
            out.extend_from_slice(e);
            12
        }
        (ElementKind::Wedge, VtuWedges::CollapsedHexahedron) => {
            // Base quad (0, 1, 2, 0) and top (3, 4, 5, 3): the hexahedron's edge 3-0 / 7-4 collapses.
            out.extend_from_slice(&[e[0], e[1], e[2], e[0], e[3], e[4], e[5], e[3]]);
            12
        }
        (ElementKind::Wedge, VtuWedges::Wedge97) => {
            out.extend_from_slice(e);
            13
        }
        (ElementKind::Wedge, VtuWedges::Wedge96) => {
            out.extend_from_slice(&[e[0], e[2], e[1], e[3], e[5], e[4]]);
            13
        }
    }
}

fn head(w: &mut dyn Write, points: &[[f64; 3]], cells: usize) -> std::io::Result<()> {
    writeln!(w, r#"<?xml version="1.0"?>"#)?;
    writeln!(w, r#"<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#)?;
    writeln!(w, "<UnstructuredGrid>")?;
    writeln!(w, r#"<Piece NumberOfPoints="{}" NumberOfCells="{}">"#, points.len(), cells)?;
    writeln!(w, r#"<Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">"#)?;
    for p in points {
        writeln!(w, "{} {} {}", p[0], p[1], p[2])?;
    }
    writeln!(w, "</DataArray></Points>")
}

fn cells_section(w: &mut dyn Write, cells: &mut dyn Iterator<Item = (u8, Vec<u32>)>, data: &[(&str, Vec<i32>)], tick: &mut dyn FnMut(u64)) -> std::io::Result<()> {
    let mut offsets = Vec::new();
    let mut types = Vec::new();
    let mut t = super::msh::Ticker::new(tick);
    writeln!(w, r#"<Cells><DataArray type="Int64" Name="connectivity" format="ascii">"#)?;
    let mut at = 0u64;
    for (ty, nodes) in cells {
        let line: Vec<String> = nodes.iter().map(|v| v.to_string()).collect();
        writeln!(w, "{}", line.join(" "))?;
        at += nodes.len() as u64;
        offsets.push(at);
        types.push(ty);
        t.one();
    }
    writeln!(w, "</DataArray>")?;
    writeln!(w, r#"<DataArray type="Int64" Name="offsets" format="ascii">"#)?;
    for o in &offsets {
        writeln!(w, "{o}")?;
    }
    writeln!(w, "</DataArray>")?;
    writeln!(w, r#"<DataArray type="UInt8" Name="types" format="ascii">"#)?;
    for ty in &types {
        writeln!(w, "{ty}")?;
    }
    writeln!(w, "</DataArray></Cells>")?;
    if !data.is_empty() {
        writeln!(w, "<CellData>")?;
        for (name, values) in data {
            writeln!(w, r#"<DataArray type="Int32" Name="{name}" format="ascii">"#)?;
            for v in values {
                writeln!(w, "{v}")?;
            }
            writeln!(w, "</DataArray>")?;
        }
        writeln!(w, "</CellData>")?;
    }
    writeln!(w, "</Piece></UnstructuredGrid></VTKFile>")?;
    t.flush();
    Ok(())
}

/// Writes an element mesh as an ASCII `.vtu` document with the default wedge storage
/// ([`VtuWedges::CollapsedHexahedron`]) and no progress report.
pub fn write_vtu(w: &mut dyn Write, m: &ElementMesh) -> std::io::Result<()> {
    write_vtu_with(w, m, VtuWedges::default(), &mut |_| {})
}

/// Writes an element mesh as an ASCII `.vtu` document, wedges stored as `wedges` says, with
/// the cell data `layer` (radial layer, 0 innermost). `tick` receives progress in elements.
pub fn write_vtu_with(w: &mut dyn Write, m: &ElementMesh, wedges: VtuWedges, tick: &mut dyn FnMut(u64)) -> std::io::Result<()> {
    head(w, &m.positions, m.len())?;
    let mut buf = Vec::with_capacity(8);
    let mut cells = m.blocks.iter().flat_map(|b| b.connectivity.chunks_exact(b.kind.nodes()).map(move |e| (b.kind, e))).map(|(kind, e)| {
        let ty = vtk_cell(kind, e, wedges, &mut buf);
        (ty, buf.clone())
    });
    let layers: Vec<i32> = m.blocks.iter().flat_map(|b| std::iter::repeat_n(b.layer as i32, b.len())).collect();
    cells_section(w, &mut cells, &[("layer", layers)], tick)
}

/// Writes a boundary mesh as an ASCII `.vtu` of triangles (5), quads (9) and polygons (7),
/// outward, with the cell data `group` ([`crate::solid::elements::SurfaceGroup::code`]).
/// `tick` receives progress in faces.
pub fn write_boundary_vtu(w: &mut dyn Write, m: &BoundaryMesh, tick: &mut dyn FnMut(u64)) -> std::io::Result<()> {
    head(w, &m.positions, m.len())?;
    let mut cells = (0..m.len()).map(|k| {
        let f = m.face(k);
        let ty = match f.len() {
            3 => 5,
            4 => 9,
            _ => 7,
        };
        (ty, f.to_vec())
    });
    let groups: Vec<i32> = m.groups.iter().map(|g| g.code() as i32).collect();
    cells_section(w, &mut cells, &[("group", groups)], tick)
}
