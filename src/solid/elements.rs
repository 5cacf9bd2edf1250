//! The volume elements themselves: one wedge (object mode) or hexahedron (scene mode) per
//! grid cell, as an unstructured grid for FEM. Element faces are the cell's bilinear patches;
//! their union is the solid that [`super::assemble`] bounds.

use super::{Inner, Intervals};
use crate::geometry::CylFrame;
use crate::grid::GridSpec;
use crate::topology::Topology;

/// The kind of one element, with the VTK cell type code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ElementKind {
    /// Pentahedron: two triangles in row planes, three quads (VTK_WEDGE = 13).
    Wedge,
    /// Hexahedron (VTK_HEXAHEDRON = 12).
    Hexahedron,
}

impl ElementKind {
    /// VTK cell type id.
    pub fn vtk_type(self) -> u8 {
        match self {
            ElementKind::Wedge => 13,
            ElementKind::Hexahedron => 12,
        }
    }
    /// Nodes per element.
    pub fn nodes(self) -> usize {
        match self {
            ElementKind::Wedge => 6,
            ElementKind::Hexahedron => 8,
        }
    }
}

/// An element mesh: all elements share one kind.
#[derive(Clone, Debug)]
pub struct ElementMesh {
    /// Node positions: the samples (`0..samples`), then axis points or cut-off points.
    pub positions: Vec<[f64; 3]>,
    /// Element kind.
    pub kind: ElementKind,
    /// Node ids, `kind.nodes()` per element, in VTK order (positive Jacobian).
    pub connectivity: Vec<u32>,
}

impl ElementMesh {
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.connectivity.len() / self.kind.nodes()
    }
    /// True when there is no element.
    pub fn is_empty(&self) -> bool {
        self.connectivity.is_empty()
    }
    /// Element `k`'s node ids.
    pub fn element(&self, k: usize) -> &[u32] {
        let n = self.kind.nodes();
        &self.connectivity[k * n..(k + 1) * n]
    }
}

/// Builds one element per cell of `grid` for the given intervals (checked by the caller
/// through [`super::assemble`] or the pipeline).
pub fn elements(topo: &Topology, frame: &CylFrame, iv: &Intervals<'_>) -> ElementMesh {
    let g: &GridSpec = topo.grid();
    let n = g.samples() as u32;
    let cols = g.cols() as u32;
    let mut positions;
    let mut conn = Vec::new();
    let kind;
    match iv.inner {
        Inner::Axis => {
            kind = ElementKind::Wedge;
            positions = frame.points(iv.outer);
            positions.extend((0..g.rows()).map(|i| frame.axis_point(i)));
            conn.reserve(6 * g.cells());
            for c in g.cell_iter() {
                let [a, b, cc, d] = g.cell_corners(c).map(|v| v.0);
                let (o0, o1) = (n + a / cols, n + d / cols);
                // VTK wedge: triangle (0,1,2) then (3,4,5) above it, (0,1,2) counter-clockwise
                // seen from +z. (VTK's class docs say the base normal points away from the top;
                // vtkMeshQuality gives negative volumes for that order, so the verifier checks
                // this one with VTK itself.)
                conn.extend([o0, a, b, o1, d, cc]);
            }
        }
        Inner::Radii(inner) => {
            kind = ElementKind::Hexahedron;
            positions = frame.points(inner);
            positions.extend(frame.points(iv.outer));
            conn.reserve(8 * g.cells());
            for c in g.cell_iter() {
                let [a, b, cc, d] = g.cell_corners(c).map(|v| v.0);
                // Bottom quad (row i): inner a, outer a, outer b, inner b (counter-clockwise
                // from above), then the same at row i+1.
                conn.extend([a, n + a, n + b, b, d, n + d, n + cc, cc]);
            }
        }
    }
    ElementMesh { positions, kind, connectivity: conn }
}
