//! Operator steps run band-wise: the radii after a pipeline of [`Step`]s, served a band of rows
//! at a time from a [`RowSource`], bit for bit what [`super::run_steps`] gives on the whole scan
//! in memory. This module owns [`StepRows`] (the adapter), the row support of every step
//! ([`row_halo`]) and the streaming pre-passes that give steps their global statistics.
//!
//! **Bands.** To serve rows `first..first+n`, [`StepRows`] reads rows `first-H..first+n+H` of the
//! source (clamped to the grid; on interlaced grids the band starts on an even row, so every row
//! keeps its half-step shift), builds that small scan, runs the operators of `ops` on it (the
//! same functions, so the same supports and summation orders) and returns the inner rows. `H`
//! is the sum of the steps' halos: a step whose output at a row depends on the rows within `h`
//! of it, run on rows that are exact within `e` of the band's cut edges, is exact within `e - h`
//! of them; `H` rows make the inner rows exact after the last step. Clamping and cutting at a
//! band's cut edge therefore only ever touch halo rows. Where a support is clipped by the
//! grid's own row count (a half-width beyond `rows - 1`), `H >= rows - 1` and the band is the
//! whole scan, clipped alike.
//!
//! **Halos** ([`row_halo`]): mean and median, the half side `round((s - 1) / 2)`; Gaussian,
//! `ceil(3σ)` rows ([`kernels::GAUSS_TRUNCATION`]); bilateral, the same, and at least 3 with the
//! tangent plane (its slopes difference rows up to 3 away; the `steps` refine the estimate at one
//! sample from the same taps, so they do not widen the support); user matrices, half their rows;
//! lengths convert by `Δz` (the row step is one length everywhere); each clipped to
//! [`kernels::MAX_HALF_WIDTH`]. Spikes: `w + m + max(w, 3)` with `w` the half window and `m` the
//! largest cluster — a candidate is judged from its window and its robust slopes (3 rows); a
//! sample's verdict depends on its cluster, which is decided within `m` rows (a cluster of at
//! most `m` samples lies within `m - 1` rows, and the ring round it within `m`; a larger one
//! has `m + 1` connected members within `m` rows, enough to keep it); a replacement is the
//! median of the window's non-spikes. Denoise: its two parts. Located modifications: 0 (each
//! sample under the operator is scaled or displaced from its own radius).
//!
//! **Global statistics.** A bilateral kernel whose range sigma is a multiple of the noise
//! ([`RangeSigma::Noise`]) uses [`kernels::noise_sigma`] of the scan it runs on, a median over
//! every sample's second difference. It is computed exactly from the source when the adapter is
//! built, by selection over streaming passes (the bit patterns of non-negative floats sort as
//! the floats do: each pass counts the next 16 bits of the values under the prefix found so far,
//! until the values left are few enough to collect), through the steps before it; the kernel
//! then runs with that range sigma in the scan's units. No step is refused: every one is
//! band-local once that statistic is known. Voids are: the source must have none (as the
//! streamed reconstruction requires), so every band holds the very statuses of the whole scan.

use super::kernels::{self, Kernel, RangeSigma, Size, GAUSS_TRUNCATION, MAX_HALF_WIDTH};
use super::modify::{Amount, ModifySpec, Target};
use super::spikes::{self, SpikeOptions};
use super::{Lattice, OpError, Step};
use crate::scan::rows::{RowError, RowSource};
use crate::scan::{Num, SampleStatus, Scan, ScanMeta};
use rayon::prelude::*;
use std::ops::Range;

/// Rows each side of a band that the tangent-plane slopes read ([`kernels::tangent_slopes`]:
/// differences up to 3 rows away).
const SLOPE_ROWS: usize = 3;

/// Bits of the values counted per selection pass: 2^16 counters (512 KiB) per query.
const SELECT_BITS: u32 = 16;

/// How [`StepRows`] makes its pre-passes. The results never depend on these, only the cost.
#[derive(Clone, Debug, PartialEq)]
pub struct StepRowsOptions {
    /// Samples of each band a pre-pass reads at a time (rounded up to whole rows), without its
    /// halo. Default 262 144 (2 MiB of radii): large enough that a halo of a few rows adds
    /// little to a row of 3 000 columns (88 rows), small enough that a band per worker stays
    /// a few MiB.
    pub pass_samples: usize,
    /// Values the noise selection collects and selects among directly once the values under
    /// its prefix are this few (else it counts the next bits in another pass). Default
    /// 1 048 576 (8 MiB): a 6 M-sample scan then needs two passes, a 600 M one three.
    pub select_collect: usize,
}

impl Default for StepRowsOptions {
    fn default() -> Self {
        StepRowsOptions { pass_samples: 1 << 18, select_collect: 1 << 20 }
    }
}

/// Why a [`StepRows`] cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepRowsError {
    /// A step (or the scan's placement) is refused exactly as [`super::run_steps`] refuses it.
    #[error(transparent)]
    Op(#[from] OpError),
    /// The source could not be read.
    #[error(transparent)]
    Rows(#[from] RowError),
    /// The source has voids: in memory the steps would leave them out of every support, and
    /// the streamed path has no statuses to carry them.
    #[error("{count} samples have no usable radius (the first at row {}, column {}): operators run band-wise on scans without voids only (fill them first, e.g. orgmesh filter --inpaint)", .first.0, .first.1)]
    Voids {
        /// Samples affected.
        count: usize,
        /// The first (row, column).
        first: (usize, usize),
    },
}

/// A step as run on a band.
#[derive(Clone, Debug)]
enum Stage {
    Kernel(Kernel),
    Spikes(SpikeOptions),
    Modify(Located),
}

/// A located modification with its rectangle's middle on the whole grid.
#[derive(Clone, Debug)]
struct Located {
    spec: ModifySpec,
    /// Middle, as fractional (row, column) of the whole grid ([`Target`]'s convention).
    ci: f64,
    cj: f64,
}

/// The radii of `source` after `steps`, as a [`RowSource`] computed a band of rows at a time
/// (module doc). Stateless per call: [`RowSource::read_rows`] may run from many workers at once,
/// each holding only its band (the requested rows and [`StepRows::halo`] rows each side).
pub struct StepRows<'a> {
    source: &'a dyn RowSource,
    /// The whole grid.
    lat: Lattice,
    /// The metadata each band is built with.
    band_meta: ScanMeta,
    stages: Vec<Stage>,
    /// The steps as the bands run them.
    resolved: Vec<Step>,
    halo: usize,
    passes: usize,
}

impl std::fmt::Debug for StepRows<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StepRows").field("shape", &self.source.shape()).field("steps", &self.resolved).field("halo", &self.halo).finish()
    }
}

impl<'a> StepRows<'a> {
    /// The radii of `source` (placed by `meta`) after `steps`, with default options.
    pub fn new(source: &'a dyn RowSource, meta: &ScanMeta, steps: &[Step]) -> Result<StepRows<'a>, StepRowsError> {
        StepRows::with_options(source, meta, steps, &StepRowsOptions::default())
    }

    /// As [`StepRows::new`], with explicit pre-pass options. Reads the whole source once (its
    /// largest radius and voids, as [`crate::scan::rows::scan_rows`]), plus the passes of each
    /// noise-scaled bilateral step and the rows under each located modification. Every error
    /// [`super::run_steps`] would give on the whole scan is given here, for the same step.
    pub fn with_options(source: &'a dyn RowSource, meta: &ScanMeta, steps: &[Step], opts: &StepRowsOptions) -> Result<StepRows<'a>, StepRowsError> {
        let (rows, cols) = source.shape();
        let found = crate::scan::rows::scan_rows(source, meta)?;
        if found.voids > 0 {
            return Err(StepRowsError::Voids { count: found.voids, first: found.first_void.unwrap_or((0, 0)) });
        }
        crate::scan::placement_for(rows, cols, meta, found.r_max).map_err(OpError::from)?;
        // Two rows of the largest radius have the whole scan's placement but for the row count
        // (a smaller height range only relaxes its checks): the steps' parameters are checked on
        // it, by the very code that checks them in memory.
        let proxy = Scan::new(2, cols, vec![found.r_max; 2 * cols], meta.clone()).map_err(OpError::from)?;
        let mut lat = Lattice::of(&proxy).map_err(OpError::from)?;
        lat.rows = rows;
        let mut band_meta = meta.clone();
        // The whole scan's placement is checked above; a band's largest radius may lie below
        // the length limit where the whole scan's does not.
        band_meta.limits.min_length = 0.0;
        let mut out = StepRows { source, lat, band_meta, stages: Vec::new(), resolved: Vec::new(), halo: 0, passes: 1 };
        for step in steps {
            // Parameters first, by run_step itself (a located modification's by its own checks).
            if !matches!(step, Step::Modify(..)) {
                super::run_step(&proxy, step)?;
            }
            match step {
                Step::Modify(spec, at) => out.push_modify(spec, *at, opts)?,
                Step::Denoise(d) => {
                    if let Some(s) = &d.spikes {
                        out.push(Stage::Spikes(s.clone()), Step::Spikes(s.clone()));
                    }
                    if let Some(k) = &d.smoothing {
                        out.push_kernel(k, opts)?;
                    }
                }
                Step::Spikes(s) => out.push(Stage::Spikes(s.clone()), step.clone()),
                Step::Kernel(k) => out.push_kernel(k, opts)?,
            }
        }
        Ok(out)
    }

    /// Rows read each side of a band: the sum of the steps' [`row_halo`]s.
    pub fn halo(&self) -> usize {
        self.halo
    }

    /// The steps as the bands run them: denoise as its spike and smoothing steps, a
    /// noise-scaled bilateral with its range sigma in the scan's units (left out where that
    /// sigma is zero: the identity).
    pub fn steps(&self) -> &[Step] {
        &self.resolved
    }

    /// Whole passes over the source the constructor made (the first checks the radii).
    pub fn passes(&self) -> usize {
        self.passes
    }

    /// [`kernels::noise_sigma`] of the radii this adapter serves, exactly, by streaming passes
    /// over the source (two or three for most scans: [`StepRowsOptions::select_collect`]).
    pub fn noise_sigma(&self, opts: &StepRowsOptions) -> Result<Option<f64>, RowError> {
        self.noise(opts).map(|(sigma, _)| sigma)
    }

    /// [`StepRows::noise_sigma`] and the passes it made.
    fn noise(&self, opts: &StepRowsOptions) -> Result<(Option<f64>, usize), RowError> {
        let (rows, cols) = (self.lat.rows, self.lat.cols);
        let lat = self.lat;
        let per = opts.pass_samples.div_ceil(cols).max(1);
        let chunks: Vec<Range<usize>> = (0..rows).step_by(per).map(|a| a..(a + per).min(rows)).collect();
        // Every second difference of kernels::noise_sigma goes to each query.
        let pass = |queries: &[Query]| -> Result<Vec<Gather>, RowError> {
            let fresh = || queries.iter().map(Query::fresh).collect::<Vec<Gather>>();
            chunks
                .par_iter()
                .try_fold(fresh, |mut acc, rr| -> Result<Vec<Gather>, RowError> {
                    let (scan, off) = self.band(rr.start, rr.len())?;
                    let (radii, status) = (scan.radii(), scan.status());
                    let at = |i: usize, c: usize| {
                        let k = i * cols + c;
                        (status[k] != SampleStatus::Void).then(|| radii[k])
                    };
                    for i in off..off + rr.len() {
                        for j in 0..cols {
                            let d = (|| {
                                let (l, r) = (lat.col(j, -1)?, lat.col(j, 1)?);
                                Some((at(i, j)? - 0.5 * (at(i, l)? + at(i, r)?)).abs())
                            })();
                            if let Some(d) = d {
                                for (q, g) in queries.iter().zip(acc.iter_mut()) {
                                    q.take(d.to_bits(), g);
                                }
                            }
                        }
                    }
                    Ok(acc)
                })
                .try_reduce(fresh, |mut a, b| {
                    for (x, y) in a.iter_mut().zip(b) {
                        x.merge(y);
                    }
                    Ok(a)
                })
        };
        // The first pass: every value, collected if there cannot be many.
        let all = Query { prefix: 0, bits: 0, collect: rows.saturating_mul(cols) <= opts.select_collect };
        let first = pass(std::slice::from_ref(&all))?;
        let mut passes = 1;
        let n = first[0].count();
        if n == 0 {
            return Ok((None, passes));
        }
        // The median's order statistics: n/2, and n/2 - 1 below it for an even count.
        let ranks: Vec<u64> = if n % 2 == 1 { vec![n / 2] } else { vec![n / 2 - 1, n / 2] };
        let mut stats: Vec<OrderStat> = ranks.iter().map(|&rank| OrderStat { query: all.clone(), rank, key: None }).collect();
        let changed = || RowError::Io("the source's radii changed between the passes of the noise estimate".into());
        for t in &mut stats {
            if !t.resolve(&first[0], opts.select_collect) {
                return Err(changed());
            }
        }
        loop {
            let mut queries: Vec<Query> = Vec::new();
            for t in stats.iter().filter(|t| t.key.is_none()) {
                if !queries.contains(&t.query) {
                    queries.push(t.query.clone());
                }
            }
            if queries.is_empty() {
                break;
            }
            let found = pass(&queries)?;
            passes += 1;
            for t in stats.iter_mut().filter(|t| t.key.is_none()) {
                let q = queries.iter().position(|q| *q == t.query);
                if !q.is_some_and(|q| t.resolve(&found[q], opts.select_collect)) {
                    return Err(changed());
                }
            }
        }
        let value = |t: &OrderStat| t.key.map_or(f64::NAN, f64::from_bits);
        let median = match &stats[..] {
            [lower, upper] => 0.5 * (value(lower) + value(upper)),
            [mid, ..] => value(mid),
            [] => return Ok((None, passes)),
        };
        // As kernels::noise_sigma writes it.
        Ok((Some(1.4826 * median / 1.5f64.sqrt()), passes))
    }

    fn push(&mut self, stage: Stage, step: Step) {
        self.halo = self.halo.saturating_add(row_halo(&step, self.lat.z_step));
        self.stages.push(stage);
        self.resolved.push(step);
    }

    /// A kernel, with a noise-scaled range sigma resolved over the steps so far.
    fn push_kernel(&mut self, k: &Kernel, opts: &StepRowsOptions) -> Result<(), StepRowsError> {
        let Kernel::Bilateral { sigma, range: RangeSigma::Noise(factor), tangent, steps } = k else {
            self.push(Stage::Kernel(k.clone()), Step::Kernel(k.clone()));
            return Ok(());
        };
        // kernels::apply: `k * noise_sigma(scan)?.unwrap_or(0.0)`.
        let (noise, passes) = self.noise(opts)?;
        self.passes += passes;
        let sr = factor * noise.unwrap_or(0.0);
        if sr == 0.0 {
            // A zero range sigma admits only equal radii: the kernel is the identity.
            return Ok(());
        }
        // An infinite sigma and f64::MAX both give the weight exponent's factor 1/(2σ²) = 0.
        let sr = if sr.is_finite() { sr } else { f64::MAX };
        let k = Kernel::Bilateral { sigma: sigma.clone(), range: RangeSigma::Units(sr), tangent: *tangent, steps: *steps };
        self.push(Stage::Kernel(k.clone()), Step::Kernel(k));
        Ok(())
    }

    /// A located modification: checked as `modify::modify` checks it (the amount against the
    /// radii under the operator after the steps so far).
    fn push_modify(&mut self, spec: &ModifySpec, at: Target, opts: &StepRowsOptions) -> Result<(), StepRowsError> {
        spec.check()?;
        let lat = self.lat;
        if lat.full_turn && spec.cols > lat.cols {
            return Err(OpError::Parameter {
                name: "operator columns",
                value: spec.cols as f64,
                range: format!("1..={} (a wider operator would overlap itself across the seam of this full turn)", lat.cols),
            }
            .into());
        }
        let (ci, cj) = at.centre(&lat, spec.rows, spec.cols)?;
        let loc = Located { spec: *spec, ci, cj };
        if let Some(support) = loc.rows(&lat) {
            let per = opts.pass_samples.div_ceil(lat.cols).max(1);
            for a in support.clone().step_by(per) {
                let rr = a..(a + per).min(support.end);
                let (scan, off) = self.band(rr.start, rr.len())?;
                let b0 = rr.start - off;
                let (radii, status) = (scan.radii(), scan.status());
                loc.each(&lat, rr, &mut |i, j, w| {
                    let k = (i - b0) * lat.cols + j;
                    if status[k] != SampleStatus::Void && w != 0.0 {
                        loc.moved(radii[k], (i, j), w, &self.band_meta)?;
                    }
                    Ok(())
                })?;
            }
        }
        self.push(Stage::Modify(loc), Step::Modify(*spec, at));
        Ok(())
    }

    /// Rows `first..first+n` after the steps, with the band they were computed on: the band
    /// scan and the position of row `first` in it.
    fn band(&self, first: usize, n: usize) -> Result<(Scan, usize), RowError> {
        let (rows, cols) = (self.lat.rows, self.lat.cols);
        let mut b0 = first.saturating_sub(self.halo);
        let mut b1 = first.saturating_add(n).saturating_add(self.halo).min(rows);
        // A scan has two rows at least; more real rows never change the inner ones.
        if b1 - b0 < 2 {
            b1 = (b0 + 2).min(rows);
            b0 = b0.min(b1.saturating_sub(2));
        }
        // Interlaced rows: the band's row 0 must be an even row of the scan.
        if self.lat.interlaced && b0 % 2 == 1 {
            b0 -= 1;
        }
        let mut vals = vec![0.0; (b1 - b0) * cols];
        self.source.read_rows(b0, &mut vals)?;
        let failed = |e: OpError| RowError::Io(format!("operator steps on rows {b0}..{b1}: {e}"));
        let mut scan = Scan::new(b1 - b0, cols, vals, self.band_meta.clone()).map_err(|e| failed(e.into()))?;
        if let Some(k) = scan.status().iter().position(|&s| s == SampleStatus::Void) {
            let (i, j) = (b0 + k / cols, k % cols);
            return Err(RowError::Sample { i, j, value: scan.radii()[k], why: "no usable radius (the source had no voids when the steps were set up)" });
        }
        for stage in &self.stages {
            scan = match stage {
                Stage::Kernel(k) => kernels::apply(&scan, k).map_err(failed)?,
                Stage::Spikes(o) => spikes::remove_spikes(&scan, o).map_err(failed)?.0,
                Stage::Modify(loc) => {
                    let lat = self.lat;
                    let meta = &self.band_meta;
                    let (radii, status) = scan.samples_mut();
                    loc.each(&lat, b0..b1, &mut |i, j, w| {
                        let k = (i - b0) * cols + j;
                        if status[k] != SampleStatus::Void && w != 0.0 {
                            radii[k] = loc.moved(radii[k], (i, j), w, meta)?;
                        }
                        Ok(())
                    })
                    .map_err(failed)?;
                    scan
                }
            };
        }
        Ok((scan, first - b0))
    }
}

impl RowSource for StepRows<'_> {
    fn shape(&self) -> (usize, usize) {
        self.source.shape()
    }
    fn read_rows(&self, first: usize, out: &mut [f64]) -> Result<(), RowError> {
        let (rows, cols) = (self.lat.rows, self.lat.cols);
        let n = out.len() / cols;
        if out.len() % cols != 0 || first.checked_add(n).is_none_or(|end| end > rows) {
            return Err(RowError::Range { first, len: out.len(), rows, cols });
        }
        if n == 0 {
            return Ok(());
        }
        if self.stages.is_empty() {
            return self.source.read_rows(first, out);
        }
        let (scan, off) = self.band(first, n)?;
        out.copy_from_slice(&scan.radii()[off * cols..(off + n) * cols]);
        Ok(())
    }
}

/// Rows each side of a row that `step`'s output there depends on, on a grid of row step
/// `z_step` (module doc; a length converts by `z_step`): what [`StepRows`] adds to its halo for
/// the step. A noise-scaled bilateral counts as its kernel (its identity case, a noise-free
/// scan, needs none).
pub fn row_halo(step: &Step, z_step: f64) -> usize {
    match step {
        Step::Denoise(d) => d.spikes.as_ref().map_or(0, spikes_halo).saturating_add(d.smoothing.as_ref().map_or(0, |k| kernel_halo(k, z_step))),
        Step::Spikes(o) => spikes_halo(o),
        Step::Kernel(k) => kernel_halo(k, z_step),
        Step::Modify(..) => 0,
    }
}

/// Row half-width of a kernel (`kernels::Grid::window_half` and `gauss_half` along the rows,
/// before their clip to the row count).
fn kernel_halo(k: &Kernel, z_step: f64) -> usize {
    let rows = |s: &Size| match s {
        Size::Samples(n) => *n,
        Size::Length { value, .. } => value / z_step,
    };
    let clip = |h: f64| if h.is_finite() { h.clamp(0.0, MAX_HALF_WIDTH as f64) as usize } else { MAX_HALF_WIDTH };
    let window = |s: &Size| clip(((rows(s) - 1.0) / 2.0).round());
    let gauss = |s: &Size| clip((GAUSS_TRUNCATION * rows(s)).ceil());
    match k {
        Kernel::Mean(s) | Kernel::Median(s) => window(s),
        Kernel::Gauss(s) => gauss(s),
        Kernel::Bilateral { sigma, tangent, .. } => {
            let h = gauss(sigma);
            if *tangent {
                h.max(SLOPE_ROWS)
            } else {
                h
            }
        }
        Kernel::User(u) => u.rows() / 2,
    }
}

/// Rows of spike removal: the window, the clusters' reach and the candidates' support.
fn spikes_halo(o: &SpikeOptions) -> usize {
    let w = o.window / 2;
    w.saturating_add(o.max_cluster).saturating_add(w.max(SLOPE_ROWS))
}

impl Located {
    /// The rows the rectangle may touch (`modify::support`'s row range), `None` when none.
    fn rows(&self, lat: &Lattice) -> Option<Range<usize>> {
        let hr = self.spec.rows as f64 / 2.0;
        let last_row = lat.rows as f64 - 1.0;
        let (lo, hi) = ((self.ci - hr).floor().max(0.0), (self.ci + hr).ceil().min(last_row));
        (lo <= hi).then(|| lo as usize..hi as usize + 1)
    }

    /// Calls `f(i, j, weight)` for the samples of `modify::support` in rows `rows`, in its order.
    fn each(&self, lat: &Lattice, rows: Range<usize>, f: &mut dyn FnMut(usize, usize, f64) -> Result<(), OpError>) -> Result<(), OpError> {
        let Some(all) = self.rows(lat) else { return Ok(()) };
        let (hr, hc) = (self.spec.rows as f64 / 2.0, self.spec.cols as f64 / 2.0);
        for i in all.start.max(rows.start)..all.end.min(rows.end) {
            let x = i as f64 - self.ci;
            if x.abs() >= hr {
                continue;
            }
            let s = lat.shift(i);
            let (mut j_lo, mut j_hi) = ((self.cj - s - hc).floor(), (self.cj - s + hc).ceil());
            if !lat.full_turn {
                (j_lo, j_hi) = (j_lo.max(0.0), j_hi.min(lat.cols as f64 - 1.0));
            }
            if j_lo > j_hi {
                continue;
            }
            for jj in j_lo as i64..=j_hi as i64 {
                let y = jj as f64 + s - self.cj;
                if y.abs() >= hc {
                    continue;
                }
                let j = jj.rem_euclid(lat.cols as i64) as usize;
                // ModifySpec::weight_at.
                let w = self.spec.profile.eval(2.0 * x / self.spec.rows as f64, 2.0 * y / self.spec.cols as f64);
                f(i, j, w)?;
            }
        }
        Ok(())
    }

    /// Radius `r` of sample `(i, j)` under weight `w`, refused as `modify::modify` refuses it.
    fn moved(&self, r: f64, (i, j): (usize, usize), w: f64, meta: &ScanMeta) -> Result<f64, OpError> {
        let new = match self.spec.amount {
            Amount::Relative(a) => r * (1.0 + a * w),
            Amount::Additive(a) => r + a * w,
        };
        if !(new > 0.0 && new <= meta.max_range) {
            return Err(OpError::Parameter {
                name: "amount",
                value: self.spec.amount.value(),
                range: format!("values that keep sample ({i}, {j}) in (0, {}] {}: r = {}, w = {} gives {}", Num(meta.max_range), meta.units, Num(r), Num(w), Num(new)),
            });
        }
        Ok(new)
    }
}

/// Values whose top `bits` bits equal `prefix`'s, counted by their next [`SELECT_BITS`] bits or
/// collected.
#[derive(Clone, Debug, PartialEq)]
struct Query {
    prefix: u64,
    bits: u32,
    collect: bool,
}

/// What a pass gathered for a query.
enum Gather {
    Counts(Vec<u64>),
    Keys(Vec<u64>),
}

impl Query {
    fn fresh(&self) -> Gather {
        if self.collect {
            Gather::Keys(Vec::new())
        } else {
            Gather::Counts(vec![0; 1 << SELECT_BITS])
        }
    }
    #[inline]
    fn take(&self, key: u64, g: &mut Gather) {
        if self.bits > 0 && key >> (64 - self.bits) != self.prefix >> (64 - self.bits) {
            return;
        }
        match g {
            Gather::Keys(v) => v.push(key),
            Gather::Counts(c) => c[((key >> (64 - SELECT_BITS - self.bits)) & ((1 << SELECT_BITS) - 1)) as usize] += 1,
        }
    }
}

impl Gather {
    fn merge(&mut self, other: Gather) {
        match (self, other) {
            (Gather::Keys(a), Gather::Keys(b)) => a.extend(b),
            (Gather::Counts(a), Gather::Counts(b)) => a.iter_mut().zip(b).for_each(|(x, y)| *x += y),
            _ => unreachable!("one query gathers one way"),
        }
    }
    fn count(&self) -> u64 {
        match self {
            Gather::Keys(v) => v.len() as u64,
            Gather::Counts(c) => c.iter().sum(),
        }
    }
}

/// One order statistic being selected: its rank among the values under its query's prefix.
struct OrderStat {
    query: Query,
    rank: u64,
    key: Option<u64>,
}

impl OrderStat {
    /// Narrows the statistic by what a pass gathered for its query; false when the gathered
    /// values do not reach its rank (the source changed between passes).
    fn resolve(&mut self, g: &Gather, collect: usize) -> bool {
        match g {
            Gather::Keys(v) => {
                let mut v = v.clone();
                if self.rank as usize >= v.len() {
                    return false;
                }
                self.key = Some(*v.select_nth_unstable(self.rank as usize).1);
                true
            }
            Gather::Counts(c) => {
                let mut below = 0u64;
                // The rank lies below the count, so some bucket holds it.
                let Some((bucket, count)) = c.iter().enumerate().find_map(|(b, &n)| {
                    if self.rank < below + n {
                        Some((b as u64, n))
                    } else {
                        below += n;
                        None
                    }
                }) else {
                    return false;
                };
                self.rank -= below;
                let bits = self.query.bits + SELECT_BITS;
                let prefix = self.query.prefix | bucket << (64 - bits);
                if bits == 64 {
                    self.key = Some(prefix);
                } else {
                    self.query = Query { prefix, bits, collect: count <= collect as u64 };
                }
                true
            }
        }
    }
}
