//! What to write for FEM and BEM, picked by file extension: `.msh` (Gmsh 4.1), `.inp`
//! (Abaqus, volume elements only) and `.vtu` (VTK XML), for volume elements and for boundary
//! meshes. The CLI's `-o` (boundary) and `--elements` (volume) go through here.

use crate::solid::bem::BoundaryMesh;
use crate::solid::elements::ElementMesh;
use std::io::{Error, ErrorKind, Result, Write};
use std::path::Path;

/// A FEM / BEM exchange format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FemFormat {
    /// Gmsh MSH 4.1 ASCII ([`super::msh`]).
    Msh,
    /// Abaqus input ([`super::inp`]); volume elements only.
    Inp,
    /// VTK XML unstructured grid ([`super::vtu`]).
    Vtu,
}

impl FemFormat {
    /// The format named by the extension (case-insensitive `.msh .inp .vtu`).
    pub fn from_extension(path: &Path) -> Option<FemFormat> {
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "msh" => Some(FemFormat::Msh),
            "inp" => Some(FemFormat::Inp),
            "vtu" => Some(FemFormat::Vtu),
            _ => None,
        }
    }
    /// True when the format can hold a boundary mesh alone (`.msh`, `.vtu`).
    pub fn holds_boundary(self) -> bool {
        self != FemFormat::Inp
    }
}

/// Progress units of [`write_elements`] (for a progress bar's length).
pub fn element_work(format: FemFormat, m: &ElementMesh) -> u64 {
    match format {
        FemFormat::Msh | FemFormat::Inp => super::msh::work(m),
        FemFormat::Vtu => m.len() as u64,
    }
}

/// Progress units of [`write_boundary`].
pub fn boundary_work(format: FemFormat, m: &BoundaryMesh) -> u64 {
    match format {
        FemFormat::Msh => (m.positions.len() + m.len()) as u64,
        _ => m.len() as u64,
    }
}

/// Writes volume elements in `format`; `tick` receives progress (see [`element_work`]).
pub fn write_elements(w: &mut dyn Write, format: FemFormat, m: &ElementMesh, tick: &mut dyn FnMut(u64)) -> Result<()> {
    match format {
        FemFormat::Msh => super::msh::write_msh(w, m, tick),
        FemFormat::Inp => super::inp::write_inp(w, m, tick),
        FemFormat::Vtu => super::vtu::write_vtu_with(w, m, super::vtu::VtuWedges::default(), tick),
    }
}

/// Writes a boundary mesh in `format` (`.msh` or `.vtu`); `tick` receives progress (see
/// [`boundary_work`]).
pub fn write_boundary(w: &mut dyn Write, format: FemFormat, m: &BoundaryMesh, tick: &mut dyn FnMut(u64)) -> Result<()> {
    match format {
        FemFormat::Msh => super::msh::write_boundary_msh(w, m, tick),
        FemFormat::Vtu => super::vtu::write_boundary_vtu(w, m, tick),
        FemFormat::Inp => Err(Error::new(ErrorKind::InvalidInput, "an .inp file holds volume elements: write the boundary mesh as .msh or .vtu")),
    }
}
