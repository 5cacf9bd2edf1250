//! The grid description: shape, closure and sampling of a cylindrical scan.
//!
//! Owns the typed indices ([`CellIdx`], [`VertexId`]) and [`GridSpec`], the only input the
//! topology stage may look at. Nothing here knows a radius.

use serde::{Deserialize, Serialize};

/// Whether the columns close into a full turn (column `C-1` joins column `0` across the seam)
/// or span an open sector of `(C-1)` angle steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Closure {
    /// `C` columns cover 360°; cells wrap across the seam.
    FullTurn,
    /// `C` columns cover `(C-1)` steps; the two end columns carry side walls.
    Sector,
}

/// How sample angles relate across rows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sampling {
    /// Every row samples the same angles.
    #[default]
    Sequential,
    /// Odd rows are shifted by half an angle step (half-interlaced, like NTSC fields).
    Interlaced,
}

/// A grid cell: the patch between rows `i, i+1` and columns `j, j+1` (mod `C` on a full turn).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct CellIdx {
    /// Lower row.
    pub i: u32,
    /// Left column.
    pub j: u32,
}

/// A grid sample addressed as a vertex: `i * cols + j`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VertexId(pub u32);

/// Errors in the grid description itself (always caused by user input).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    /// Too few rows to form a cell.
    #[error("the scan has {rows} row(s); at least 2 are needed to form cells")]
    TooFewRows {
        /// Rows given.
        rows: usize,
    },
    /// Too few columns for the closure.
    #[error("the scan has {cols} column(s); a {closure} needs at least {min}")]
    TooFewCols {
        /// Columns given.
        cols: usize,
        /// Minimum for this closure.
        min: usize,
        /// Closure name.
        closure: &'static str,
    },
    /// The grid has more samples than 32-bit vertex ids can address.
    #[error("the scan has {rows}×{cols} samples, more than the {max} that 32-bit vertex ids address")]
    TooLarge {
        /// Rows given.
        rows: usize,
        /// Columns given.
        cols: usize,
        /// Largest sample count supported.
        max: u64,
    },
}

/// Shape, closure and sampling of a scan grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub struct GridSpec {
    rows: usize,
    cols: usize,
    closure: Closure,
    sampling: Sampling,
}

impl GridSpec {
    /// Largest sample count: the solid uses up to two vertices per sample plus axis points,
    /// all addressed by `u32`.
    pub const MAX_SAMPLES: u64 = (u32::MAX as u64 - 4) / 2 - 1;

    /// Validates a grid: at least 2 rows, at least 3 columns for a full turn (4 when
    /// interlaced) so every cell spans less than 180° and its wedge stays convex, or 2 for a
    /// sector.
    pub fn new(rows: usize, cols: usize, closure: Closure, sampling: Sampling) -> Result<Self, GridError> {
        if rows < 2 {
            return Err(GridError::TooFewRows { rows });
        }
        // A cell must span less than 180° so that its wedge is convex; an interlaced cell is
        // skewed by half a step and spans 1.5 steps, so a full turn needs 4 columns then.
        let (min, name) = match (closure, sampling) {
            (Closure::FullTurn, Sampling::Sequential) => (3, "full turn"),
            (Closure::FullTurn, Sampling::Interlaced) => (4, "full turn with interlaced rows"),
            (Closure::Sector, _) => (2, "sector"),
        };
        if cols < min {
            return Err(GridError::TooFewCols { cols, min, closure: name });
        }
        if (rows as u64).saturating_mul(cols as u64) + rows as u64 > Self::MAX_SAMPLES {
            return Err(GridError::TooLarge { rows, cols, max: Self::MAX_SAMPLES });
        }
        Ok(GridSpec { rows, cols, closure, sampling })
    }
    /// Sample rows (height steps).
    pub fn rows(&self) -> usize {
        self.rows
    }
    /// Sample columns (angle steps).
    pub fn cols(&self) -> usize {
        self.cols
    }
    /// Full turn or sector.
    pub fn closure(&self) -> Closure {
        self.closure
    }
    /// Sequential or interlaced.
    pub fn sampling(&self) -> Sampling {
        self.sampling
    }
    /// Number of samples (= sheet vertices).
    pub fn samples(&self) -> usize {
        self.rows * self.cols
    }
    /// Cell rows: `rows - 1`.
    pub fn cell_rows(&self) -> usize {
        self.rows - 1
    }
    /// Cell columns: `cols` on a full turn (the seam cell wraps), `cols - 1` on a sector.
    pub fn cell_cols(&self) -> usize {
        match self.closure {
            Closure::FullTurn => self.cols,
            Closure::Sector => self.cols - 1,
        }
    }
    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.cell_rows() * self.cell_cols()
    }
    /// Vertex id of sample `(i, j)`.
    #[inline]
    pub fn vertex(&self, i: usize, j: usize) -> VertexId {
        VertexId((i * self.cols + j) as u32)
    }
    /// `(i, j)` of a sheet vertex.
    #[inline]
    pub fn sample_of(&self, v: VertexId) -> (usize, usize) {
        let v = v.0 as usize;
        (v / self.cols, v % self.cols)
    }
    /// The four corners of a cell, counter-clockwise seen from outside (radially outward):
    /// `(i,j), (i,j+1), (i+1,j+1), (i+1,j)`, with `j+1` wrapping on a full turn.
    #[inline]
    pub fn cell_corners(&self, c: CellIdx) -> [VertexId; 4] {
        let (i, j) = (c.i as usize, c.j as usize);
        // No division: `j < cols` (the wrap is the full turn's last cell).
        let j1 = if j + 1 >= self.cols { 0 } else { j + 1 };
        [self.vertex(i, j), self.vertex(i, j1), self.vertex(i + 1, j1), self.vertex(i + 1, j)]
    }
    /// All cells, row-major.
    pub fn cell_iter(&self) -> impl Iterator<Item = CellIdx> + '_ {
        let cc = self.cell_cols();
        (0..self.cell_rows()).flat_map(move |i| (0..cc).map(move |j| CellIdx { i: i as u32, j: j as u32 }))
    }
}
