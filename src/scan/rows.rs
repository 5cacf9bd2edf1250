//! Row access to a radius matrix that need not be in memory.
//!
//! Owns [`RowSource`]: what the streamed reconstruction reads, a band of rows at a time, so a
//! scan larger than memory (a memory-mapped NPY, `crate::io::npy::NpyRows`) and an in-memory
//! scan ([`SliceRows`]) go through one path.

/// A radius matrix read by rows.
pub trait RowSource: Sync {
    /// Rows and columns.
    fn shape(&self) -> (usize, usize);
    /// Fills `out` (a whole number of rows) with the radii of rows `first..`, row-major.
    fn read_rows(&self, first: usize, out: &mut [f64]) -> Result<(), RowError>;
}

/// A row read failed, or a radius cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RowError {
    /// Rows asked beyond the matrix, or a buffer that is not whole rows (a caller's bug).
    #[error("internal error: rows {first}..+{len} values asked of a {rows}×{cols} matrix")]
    Range {
        /// First row asked.
        first: usize,
        /// Values asked.
        len: usize,
        /// Rows of the matrix.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// A sample has no usable radius (a void, or a value out of range): the streamed path
    /// does not fill voids.
    #[error("sample (row {i}, column {j}) has radius {value}: {why}")]
    Sample {
        /// Row.
        i: usize,
        /// Column.
        j: usize,
        /// The value read.
        value: f64,
        /// Why it cannot be used.
        why: &'static str,
    },
    /// The storage behind the rows failed.
    #[error("{0}")]
    Io(String),
}

/// An in-memory row-major matrix as a [`RowSource`].
#[derive(Clone, Copy, Debug)]
pub struct SliceRows<'a> {
    values: &'a [f64],
    cols: usize,
}

impl<'a> SliceRows<'a> {
    /// Rows of `cols` values each (`values.len()` must be a multiple of `cols`).
    pub fn new(values: &'a [f64], cols: usize) -> Self {
        SliceRows { values, cols: cols.max(1) }
    }
}

impl RowSource for SliceRows<'_> {
    fn shape(&self) -> (usize, usize) {
        (self.values.len() / self.cols, self.cols)
    }
    fn read_rows(&self, first: usize, out: &mut [f64]) -> Result<(), RowError> {
        let at = first * self.cols;
        let src = self.values.get(at..at + out.len()).filter(|_| out.len() % self.cols == 0);
        match src {
            Some(s) => {
                out.copy_from_slice(s);
                Ok(())
            }
            None => Err(RowError::Range { first, len: out.len(), rows: self.values.len() / self.cols, cols: self.cols }),
        }
    }
}
