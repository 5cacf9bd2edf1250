//! Topology first: face listings over grid vertex ids, from the grid description alone.
//!
//! Owns [`MeshKind`] and [`Topology`]. A face listing is a pure function of
//! `(rows, cols, closure, sampling, kind)`; no radius is ever read here, so noise moves
//! vertices but never changes connectivity, and two scans on one grid get bit-identical lists.
//! Faces are generated into a sink (a closure), so the same generator can fill an in-memory
//! mesh, feed a streaming writer or just count.

use crate::grid::{CellIdx, Closure, GridSpec, Sampling, VertexId};
use crate::mesh::PolyList;
use serde::{Deserialize, Serialize};

/// Errors of the topology stage (a kind asked of a grid it does not fit: user input).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TopologyError {
    /// The kind needs sequential sampling.
    #[error("mesh kind '{kind}' needs sequential sampling: on interlaced rows its long diagonals can fold the surface (use 'tri' or 'quad')")]
    KindNeedsSequential {
        /// The kind asked for.
        kind: &'static str,
    },
}

/// The face shapes of the sheet.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MeshKind {
    /// One quadrilateral per cell.
    #[default]
    Quad,
    /// Two triangles per cell, always split along the `(i,j)–(i+1,j+1)` diagonal (on
    /// interlaced rows, the short diagonal: the full triangular lattice).
    Tri,
    /// Two triangles per cell, the diagonal alternating in a checkerboard on `i + j`
    /// (on a full turn with an odd column count the two seam cells share a parity).
    TriAlt,
}

impl MeshKind {
    /// Name used by the CLI and reports.
    pub fn name(self) -> &'static str {
        match self {
            MeshKind::Quad => "quad",
            MeshKind::Tri => "tri",
            MeshKind::TriAlt => "tri-alt",
        }
    }
}

/// Which line of the grid a boundary edge of the sheet lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BoundaryLine {
    /// Along row `i` (bottom row 0 or top row `rows-1`): closed by a cap.
    Row(u32),
    /// Along column `j` (first or last column of a sector): closed by a side wall.
    Col(u32),
}

/// A boundary half-edge of the sheet, in the direction of the one sheet face that uses it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BoundaryEdge {
    /// Origin.
    pub from: VertexId,
    /// Destination.
    pub to: VertexId,
    /// The grid line it lies on.
    pub line: BoundaryLine,
}

/// A face listing generator for one grid and one mesh kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Topology {
    grid: GridSpec,
    kind: MeshKind,
}

impl Topology {
    /// The listing of `kind` on `grid`.
    ///
    /// On interlaced rows a cell is a parallelogram skewed by half a step: one diagonal spans
    /// half a step, the other one and a half, and only the short one keeps every edge inside
    /// its own angular band (so the sheet stays a radial graph for any radii). `quad` and `tri`
    /// therefore use the short diagonal there, and `tri-alt`, which needs the long one in every
    /// other cell, is refused.
    pub fn new(grid: GridSpec, kind: MeshKind) -> Result<Self, TopologyError> {
        if grid.sampling() == Sampling::Interlaced && kind == MeshKind::TriAlt {
            return Err(TopologyError::KindNeedsSequential { kind: kind.name() });
        }
        Ok(Topology { grid, kind })
    }
    /// The grid.
    pub fn grid(&self) -> &GridSpec {
        &self.grid
    }
    /// The kind.
    pub fn kind(&self) -> MeshKind {
        self.kind
    }
    /// Number of sheet faces: `cells` quads or `2 * cells` triangles, where
    /// `cells = (rows-1) * cols` on a full turn and `(rows-1) * (cols-1)` on a sector.
    pub fn face_count(&self) -> usize {
        match self.kind {
            MeshKind::Quad => self.grid.cells(),
            MeshKind::Tri | MeshKind::TriAlt => 2 * self.grid.cells(),
        }
    }
    /// Emits the faces of one cell, counter-clockwise seen from outside. A quad's first
    /// vertex starts its fan-triangulation diagonal, which fixes the volume convention.
    #[inline]
    pub fn cell_faces(&self, c: CellIdx, mut sink: impl FnMut(&[u32])) {
        let [a, b, cc, d] = self.grid.cell_corners(c).map(|v| v.0);
        // Interlaced even rows: row i+1 is shifted forward, so b–d is the short diagonal.
        let short_bd = self.grid.sampling() == Sampling::Interlaced && c.i % 2 == 0;
        let alt_bd = self.kind == MeshKind::TriAlt && (c.i + c.j) % 2 == 1;
        match self.kind {
            MeshKind::Quad if short_bd => sink(&[b, cc, d, a]),
            MeshKind::Quad => sink(&[a, b, cc, d]),
            MeshKind::Tri | MeshKind::TriAlt if short_bd || alt_bd => {
                sink(&[a, b, d]);
                sink(&[b, cc, d]);
            }
            MeshKind::Tri | MeshKind::TriAlt => {
                sink(&[a, b, cc]);
                sink(&[a, cc, d]);
            }
        }
    }
    /// Emits every sheet face, cell by cell in row-major order.
    pub fn for_each_face(&self, mut sink: impl FnMut(CellIdx, &[u32])) {
        for c in self.grid.cell_iter() {
            self.cell_faces(c, |f| sink(c, f));
        }
    }
    /// The whole listing.
    pub fn faces(&self) -> PolyList {
        let sides = if self.kind == MeshKind::Quad { 4 } else { 3 };
        let mut out = PolyList::with_capacity(self.face_count(), sides);
        self.for_each_face(|_, f| out.push(f));
        out
    }
    /// Boundary half-edges of the sheet, each in the direction its face uses: the bottom row
    /// left to right, the top row right to left, and on a sector the first column downward and
    /// the last column upward. Every kind here shares the quad grid's boundary.
    pub fn boundary(&self) -> Vec<BoundaryEdge> {
        let g = &self.grid;
        let (r, cc) = (g.rows(), g.cell_cols());
        let mut out = Vec::with_capacity(2 * cc + 2 * r);
        for j in 0..cc {
            let [a, b, _, _] = g.cell_corners(CellIdx { i: 0, j: j as u32 });
            out.push(BoundaryEdge { from: a, to: b, line: BoundaryLine::Row(0) });
        }
        for j in 0..cc {
            let [_, _, c, d] = g.cell_corners(CellIdx { i: (r - 2) as u32, j: j as u32 });
            out.push(BoundaryEdge { from: c, to: d, line: BoundaryLine::Row((r - 1) as u32) });
        }
        if g.closure() == Closure::Sector {
            let last = g.cols() - 1;
            for i in 0..r - 1 {
                out.push(BoundaryEdge { from: g.vertex(i + 1, 0), to: g.vertex(i, 0), line: BoundaryLine::Col(0) });
                out.push(BoundaryEdge {
                    from: g.vertex(i, last),
                    to: g.vertex(i + 1, last),
                    line: BoundaryLine::Col(last as u32),
                });
            }
        }
        out
    }
}
