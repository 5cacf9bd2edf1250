//! VTK XML unstructured grids (`.vtu`) for the volume elements (wedges, hexahedra), read by
//! ParaView, meshio and most FEM pre-processors. ASCII, streamed.

use crate::solid::elements::ElementMesh;
use std::io::Write;

/// Writes an element mesh as an ASCII `.vtu` document.
pub fn write_vtu(w: &mut dyn Write, m: &ElementMesh) -> std::io::Result<()> {
    let n = m.kind.nodes();
    writeln!(w, r#"<?xml version="1.0"?>"#)?;
    writeln!(w, r#"<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#)?;
    writeln!(w, "<UnstructuredGrid>")?;
    writeln!(w, r#"<Piece NumberOfPoints="{}" NumberOfCells="{}">"#, m.positions.len(), m.len())?;
    writeln!(w, r#"<Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">"#)?;
    for p in &m.positions {
        writeln!(w, "{} {} {}", p[0], p[1], p[2])?;
    }
    writeln!(w, "</DataArray></Points>")?;
    writeln!(w, r#"<Cells><DataArray type="Int64" Name="connectivity" format="ascii">"#)?;
    for e in m.connectivity.chunks_exact(n) {
        let line: Vec<String> = e.iter().map(|v| v.to_string()).collect();
        writeln!(w, "{}", line.join(" "))?;
    }
    writeln!(w, "</DataArray>")?;
    writeln!(w, r#"<DataArray type="Int64" Name="offsets" format="ascii">"#)?;
    for k in 1..=m.len() {
        writeln!(w, "{}", k * n)?;
    }
    writeln!(w, "</DataArray>")?;
    writeln!(w, r#"<DataArray type="UInt8" Name="types" format="ascii">"#)?;
    let t = m.kind.vtk_type();
    for _ in 0..m.len() {
        writeln!(w, "{t}")?;
    }
    writeln!(w, "</DataArray></Cells>")?;
    writeln!(w, "</Piece></UnstructuredGrid></VTKFile>")?;
    Ok(())
}
