//! Row access to a radius matrix that need not be in memory.
//!
//! Owns [`RowSource`]: what the streamed reconstruction reads, a band of rows at a time, so a
//! scan larger than memory (a memory-mapped NPY, `crate::io::npy::NpyRows`) and an in-memory
//! scan ([`SliceRows`]) go through one path; and [`scan_rows`], the pre-pass that classifies every
//! sample of a source as [`crate::Scan::new`] would.

use rayon::prelude::*;
use std::ops::Range;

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

/// What the pre-pass over a row source found.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RowsScan {
    /// Largest usable radius.
    pub r_max: f64,
    /// Samples [`crate::Scan::new`] would mark void (not finite, ≤ 0, beyond the sensor
    /// range, or below the range floor).
    pub voids: usize,
    /// The first of them (row, column).
    pub first_void: Option<(usize, usize)>,
}

/// Classifies every sample of `source` as [`crate::Scan::new`] does, a band of rows at a time
/// in parallel.
pub fn scan_rows(source: &dyn RowSource, meta: &crate::ScanMeta) -> Result<RowsScan, RowError> {
    scan_rows_with(source, meta, &|_| {})
}

/// [`scan_rows`], telling `progress` the rows done.
pub fn scan_rows_with(source: &dyn RowSource, meta: &crate::ScanMeta, progress: &(dyn Fn(u64) + Sync)) -> Result<RowsScan, RowError> {
    let (rows, cols) = source.shape();
    let per = (1usize << 16).div_ceil(cols.max(1)).max(1);
    let chunks: Vec<Range<usize>> = (0..rows).step_by(per).map(|a| a..(a + per).min(rows)).collect();
    let in_range = |r: f64| r.is_finite() && r > 0.0 && r <= meta.max_range;
    // (r_max, r_min over usable radii, out-of-range count, first out-of-range sample)
    let parts: Vec<(f64, f64, usize, Option<usize>)> = chunks
        .par_iter()
        .map_init(Vec::new, |r, rr| -> Result<_, RowError> {
            r.clear();
            r.resize(rr.len() * cols, 0.0);
            source.read_rows(rr.start, r)?;
            // Branch-free in lanes of eight (it vectorizes); the first void by a second look
            // only when there is one.
            let (mut hi, mut lo, mut bad) = ([0.0f64; 8], [f64::INFINITY; 8], [0usize; 8]);
            let mut chunks = r.chunks_exact(8);
            for c in &mut chunks {
                for k in 0..8 {
                    let x = c[k];
                    let ok = in_range(x);
                    bad[k] += usize::from(!ok);
                    hi[k] = if ok && x > hi[k] { x } else { hi[k] };
                    lo[k] = if ok && x < lo[k] { x } else { lo[k] };
                }
            }
            for (k, &x) in chunks.remainder().iter().enumerate() {
                let ok = in_range(x);
                bad[k] += usize::from(!ok);
                hi[k] = if ok && x > hi[k] { x } else { hi[k] };
                lo[k] = if ok && x < lo[k] { x } else { lo[k] };
            }
            let bad: usize = bad.iter().sum();
            let first = if bad > 0 { r.iter().position(|&x| !in_range(x)).map(|k| rr.start * cols + k) } else { None };
            progress(rr.len() as u64);
            Ok((hi.iter().fold(0.0f64, |m, &x| m.max(x)), lo.iter().fold(f64::INFINITY, |m, &x| m.min(x)), bad, first))
        })
        .collect::<Result<_, _>>()?;
    let r_max = parts.iter().fold(0.0f64, |m, p| m.max(p.0));
    let r_min = parts.iter().fold(f64::INFINITY, |m, p| m.min(p.1));
    let mut voids: usize = parts.iter().map(|p| p.2).sum();
    let mut first = parts.iter().find_map(|p| p.3);
    // Radii below the range floor are voids too (rare: a second pass finds them).
    let floor = meta.min_range_ratio * r_max;
    if r_min < floor {
        let below: Vec<(usize, Option<usize>)> = chunks
            .par_iter()
            .map(|rr| -> Result<_, RowError> {
                let mut r = vec![0.0; rr.len() * cols];
                source.read_rows(rr.start, &mut r)?;
                let hits = r.iter().enumerate().filter(|(_, &x)| in_range(x) && x < floor);
                let n = hits.clone().count();
                Ok((n, hits.map(|(k, _)| rr.start * cols + k).next()))
            })
            .collect::<Result<_, _>>()?;
        voids += below.iter().map(|b| b.0).sum::<usize>();
        first = match (first, below.iter().find_map(|b| b.1)) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
    }
    Ok(RowsScan { r_max, voids, first_void: first.map(|k| (k / cols, k % cols)) })
}
