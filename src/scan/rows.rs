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
            let c = Classified::of(r, meta.max_range);
            progress(rr.len() as u64);
            Ok((c.hi, c.lo, c.bad, c.first.map(|k| rr.start * cols + k)))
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

/// What one run of radii holds, as [`crate::Scan::new`] classifies samples: the largest and
/// smallest usable radius (finite, `> 0`, within the sensor range), the count of the others
/// and the offset of the first of them.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Classified {
    hi: f64,
    lo: f64,
    bad: usize,
    first: Option<usize>,
}

impl Classified {
    #[inline(never)]
    fn of(r: &[f64], max_range: f64) -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked above); the function is otherwise safe.
                return unsafe { Self::of_avx2(r, max_range) };
            }
        }
        Self::of_generic(r, max_range)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn of_avx2(r: &[f64], max_range: f64) -> Self {
        Self::of_generic(r, max_range)
    }

    #[inline(always)]
    fn of_generic(r: &[f64], max_range: f64) -> Self {
        // `x > 0 & x <= limit` is false for NaN and, the limit being finite (or NaN: nothing
        // usable, as before), for infinities: the finiteness test comes free. Non-short-circuit `&` and selects keep the loop
        // branch-free in lanes of eight, so it vectorizes.
        let limit = if max_range == f64::INFINITY { f64::MAX } else { max_range };
        let usable = |x: f64| (x > 0.0) & (x <= limit);
        let (mut hi, mut lo, mut bad) = ([0.0f64; 8], [f64::INFINITY; 8], [0u64; 8]);
        let mut chunks = r.chunks_exact(8);
        for c in &mut chunks {
            for k in 0..8 {
                let x = c[k];
                let ok = usable(x);
                bad[k] += u64::from(!ok);
                hi[k] = if ok & (x > hi[k]) { x } else { hi[k] };
                lo[k] = if ok & (x < lo[k]) { x } else { lo[k] };
            }
        }
        for (k, &x) in chunks.remainder().iter().enumerate() {
            let ok = usable(x);
            bad[k] += u64::from(!ok);
            hi[k] = if ok & (x > hi[k]) { x } else { hi[k] };
            lo[k] = if ok & (x < lo[k]) { x } else { lo[k] };
        }
        let bad = bad.iter().sum::<u64>() as usize;
        // The first void by a second look, only when there is one.
        let first = if bad > 0 { r.iter().position(|&x| !usable(x)) } else { None };
        Classified { hi: hi.iter().fold(0.0f64, |m, &x| m.max(x)), lo: lo.iter().fold(f64::INFINITY, |m, &x| m.min(x)), bad, first }
    }
}

/// A [`RowSource`] that classifies each row the first time it is read (as [`scan_rows`] does,
/// less the range floor, which needs the largest radius first): the streamed reconstruction
/// reads every row anyway, so the pre-pass's own read of the whole source is saved. What it
/// found is known only once every row was read ([`ScreenedRows::found`]); the first read that
/// meets a void fails ([`RowError::Sample`]), so the passes stop there. A writer that uses it
/// must be one whose output is discarded when a void turns up (a staged file).
pub struct ScreenedRows<'a> {
    inner: &'a dyn RowSource,
    max_range: f64,
    /// One flag per row: classified already.
    seen: Vec<std::sync::atomic::AtomicBool>,
    /// `(r_max, r_min, voids, first void)` over the rows classified.
    found: std::sync::Mutex<(f64, f64, usize, Option<usize>)>,
}

impl<'a> ScreenedRows<'a> {
    /// Screens `inner` against `meta`'s sensor range.
    pub fn new(inner: &'a dyn RowSource, meta: &crate::ScanMeta) -> Self {
        let rows = inner.shape().0;
        ScreenedRows {
            inner,
            max_range: meta.max_range,
            seen: (0..rows).map(|_| std::sync::atomic::AtomicBool::new(false)).collect(),
            found: std::sync::Mutex::new((0.0, f64::INFINITY, 0, None)),
        }
    }
    /// Rows not read yet (what [`ScreenedRows::found`] does not cover).
    pub fn unread(&self) -> usize {
        self.seen.iter().filter(|s| !s.load(std::sync::atomic::Ordering::Relaxed)).count()
    }
    /// What the rows held, once every row was read (`None` before).
    pub fn found(&self) -> Option<Screened> {
        if self.unread() > 0 {
            return None;
        }
        let cols = self.inner.shape().1.max(1);
        let f = *self.found.lock().unwrap_or_else(|e| e.into_inner());
        Some(Screened { r_max: f.0, r_min: f.1, voids: f.2, first_void: f.3.map(|k| (k / cols, k % cols)) })
    }
}

/// What [`ScreenedRows`] found: the pre-pass's figures less the range floor, which the
/// caller applies with `r_min` (radii below a fraction of `r_max` are voids too).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Screened {
    /// Largest usable radius (0 when none).
    pub r_max: f64,
    /// Smallest usable radius (infinite when none).
    pub r_min: f64,
    /// Samples not finite, ≤ 0 or beyond the sensor range.
    pub voids: usize,
    /// The first of them (row, column).
    pub first_void: Option<(usize, usize)>,
}

impl RowSource for ScreenedRows<'_> {
    fn shape(&self) -> (usize, usize) {
        self.inner.shape()
    }
    fn read_rows(&self, first: usize, out: &mut [f64]) -> Result<(), RowError> {
        self.inner.read_rows(first, out)?;
        let cols = self.inner.shape().1.max(1);
        // Rows not classified before, in runs (a band's halo rows were read by its neighbour).
        let mut row = 0;
        let n = out.len() / cols;
        while row < n {
            let fresh = |k: usize| self.seen.get(first + k).is_some_and(|s| !s.swap(true, std::sync::atomic::Ordering::Relaxed));
            if !fresh(row) {
                row += 1;
                continue;
            }
            let start = row;
            row += 1;
            while row < n && fresh(row) {
                row += 1;
            }
            let c = Classified::of(&out[start * cols..row * cols], self.max_range);
            let mut f = self.found.lock().unwrap_or_else(|e| e.into_inner());
            f.0 = f.0.max(c.hi);
            f.1 = f.1.min(c.lo);
            f.2 += c.bad;
            if let Some(k) = c.first.map(|k| (first + start) * cols + k) {
                f.3 = Some(f.3.map_or(k, |x| x.min(k)));
                // The run is refused whatever follows: stop the passes here rather than build
                // the rest of a solid that is thrown away (a file of zeros, a scan with voids).
                let value = out[k - first * cols];
                return Err(RowError::Sample { i: k / cols, j: k % cols, value, why: "no usable radius (a void, or out of range)" });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_classifier_is_the_in_memory_rule_on_every_kind_of_value() {
        let max_range = 10.0;
        let special = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -0.0, 0.0, -1.0, f64::MIN_POSITIVE, 1.0, 10.0, 10.000001, f64::MAX];
        // Every value at every lane and in the remainder.
        let mut r: Vec<f64> = (0..37).map(|k| special[(k * 7) % special.len()]).collect();
        r.extend_from_slice(&special);
        let rule = |x: f64| x.is_finite() && x > 0.0 && x <= max_range;
        for limit in [max_range, f64::INFINITY, f64::NAN] {
            let rule = |x: f64| x.is_finite() && x > 0.0 && x <= limit;
            let c = Classified::of(&r, limit);
            assert_eq!(c.bad, r.iter().filter(|&&x| !rule(x)).count(), "limit {limit}");
            assert_eq!(c.first, r.iter().position(|&x| !rule(x)));
            assert_eq!(c.hi, r.iter().filter(|&&x| rule(x)).fold(0.0, |m: f64, &x| m.max(x)));
            assert_eq!(c.lo, r.iter().filter(|&&x| rule(x)).fold(f64::INFINITY, |m: f64, &x| m.min(x)));
        }
        assert_eq!(Classified::of(&r, max_range).hi, r.iter().filter(|&&x| rule(x)).fold(0.0, |m: f64, &x| m.max(x)));
    }

    #[test]
    fn rows_screened_as_read_find_what_the_pre_pass_finds() {
        let (rows, cols) = (9, 5);
        let mut v: Vec<f64> = (0..rows * cols).map(|k| 1.0 + (k % 7) as f64).collect();
        v[4 * cols + 2] = f64::NAN;
        v[7 * cols] = -3.0;
        let src = SliceRows::new(&v, cols);
        let meta = crate::ScanMeta::default();
        let pre = scan_rows(&src, &meta).unwrap();
        let s = ScreenedRows::new(&src, &meta);
        // Overlapping bands (halo rows read twice), out of order; unknown until all are read.
        // Rows 4 and 7 hold the voids: a read that classifies one of them fails, naming it.
        for (a, n, void) in [(6, 3, Some((7, 0))), (0, 3, None), (2, 3, Some((4, 2)))] {
            assert_eq!(s.found(), None);
            let mut buf = vec![0.0; n * cols];
            match (s.read_rows(a, &mut buf), void) {
                (Ok(()), None) => {}
                (Err(RowError::Sample { i, j, .. }), Some(at)) => assert_eq!((i, j), at),
                (r, want) => panic!("rows {a}..+{n}: {r:?}, want a void at {want:?}"),
            }
            assert!(buf.iter().zip(&v[a * cols..(a + n) * cols]).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
        assert_eq!(s.unread(), 1);
        s.read_rows(5, &mut vec![0.0; cols]).unwrap();
        let f = s.found().unwrap();
        assert_eq!((f.r_max, f.voids, f.first_void), (pre.r_max, pre.voids, pre.first_void));
        assert_eq!(f.r_min, 1.0);
        // Rows read again (a halo) are not classified again.
        s.read_rows(6, &mut vec![0.0; 2 * cols]).unwrap();
        assert_eq!(s.found().unwrap().voids, 2);
    }
}
