//! Neighbourhood kernels on the radius matrix: mean, Gaussian, median, bilateral and user
//! matrices, each a pure `Scan → Scan` that moves radii and nothing else (statuses, colour and
//! metadata are carried over; voids keep their radius).
//!
//! How the support meets the grid, decided once for every kernel here:
//! - **Seam**: on a full turn the support wraps (`j = cols-1` is next to `j = 0`), so a feature
//!   across the seam is filtered exactly as elsewhere; the column half-width never exceeds
//!   `(cols-1)/2`, so no sample is counted twice.
//! - **Sector ends, first and last rows: clamp.** A tap beyond the grid reads the nearest edge
//!   sample (the index is clamped, as image filters clamp to the edge). Cutting the support
//!   instead biases an edge sample on a slope by the one-sided mean offset (≈1.2 σ × slope for a
//!   Gaussian); clamping halves that bias, and keeps user kernels with negative weights whole.
//! - **Voids** are left out of the support and the weights renormalised over what remains.
//! - **Interlaced rows** sit at their own angles: every weight is a function of the physical
//!   offset `dcol` (half steps to the shifted rows), and a window is the set of samples whose
//!   centres lie within it (`2h` samples of a shifted row against `2h+1` of the sample's own).
//!   A user matrix, defined on the regular lattice, reads a shifted row at the matrix's own
//!   angle by linear interpolation of its two samples there (half the weight on each).
//! - **Lengths** (`gauss:0.8mm`) convert at every sample, by its own radius: `r·Δθ` across and
//!   `Δz` along the axis, so a kernel in millimetres keeps its physical size where the radius
//!   varies. A length must be given in the scan's own units (`ScanMeta::units`; never converted).

use super::{Lattice, OpError};
use crate::scan::{Num, SampleStatus, Scan};
use rayon::prelude::*;
use std::fmt;
use std::str::FromStr;

/// Largest kernel half-width in samples, in either direction. A wider window is no longer a
/// local operator, and its cost per sample grows with the square: 1001² taps on a 6 M-sample
/// scan would run for hours. Sizes given in samples above it are refused; sizes given as
/// lengths are clipped to it (near the axis `r·Δθ → 0` and a length spans ever more columns).
pub const MAX_HALF_WIDTH: usize = 500;

/// Gaussian supports end at this many standard deviations (weights there are `e^-4.5 ≈ 1.1 %`
/// of the peak; the renormalisation absorbs the rest).
pub const GAUSS_TRUNCATION: f64 = 3.0;

/// Default range sigma of a bilateral kernel as a multiple of the scan's estimated ranging
/// noise ([`noise_sigma`]): 2.5. Measured (docs/OPERATORS.md ("Filters and spikes"), 0.05 mm noise, two steps): 2
/// leaves 0.240 of the noise against 0.221, 3 removes a little more (0.213) but blurs a step
/// of 6 noise σ over 2.1 cells instead of 1.0; a 5 mm step stays sharp at any of them.
pub const BILATERAL_NOISE_FACTOR: f64 = 2.5;

/// Default number of bilateral steps: 2. The first weighs neighbours against the sample's own
/// noisy radius, which pulls the result towards it (by `σ²/(σ² + σ_r²)` of its noise); the
/// second weighs them against the first estimate. Measured: 0.295 → 0.221 of the noise at
/// 2.5 σ; a third step gains under 0.01 at the cost of another pass.
pub const BILATERAL_STEPS: usize = 2;

/// Most bilateral steps: by then the estimate has settled (each step costs a full pass).
pub const MAX_BILATERAL_STEPS: usize = 8;

/// A kernel size: in samples, or as a length in the scan's units.
#[derive(Clone, Debug, PartialEq)]
pub enum Size {
    /// Samples (angle steps across, rows along the axis).
    Samples(f64),
    /// A length, converted at each sample by `r·Δθ` and `Δz`.
    Length {
        /// The length.
        value: f64,
        /// Its unit as written (`mm`); must equal the scan's `units`.
        units: String,
    },
}

impl Size {
    /// The size in (angle steps, rows) at a sample of radius `r`.
    fn steps(&self, lat: &Lattice, r: f64) -> (f64, f64) {
        match self {
            Size::Samples(n) => (*n, *n),
            Size::Length { value, .. } => (value / lat.arc(r), value / lat.z_step),
        }
    }
}

impl fmt::Display for Size {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Size::Samples(n) => write!(f, "{}", Num(*n)),
            Size::Length { value, units } => write!(f, "{}{units}", Num(*value)),
        }
    }
}

/// The range sigma of a bilateral kernel.
#[derive(Clone, Debug, PartialEq)]
pub enum RangeSigma {
    /// In the scan's units.
    Units(f64),
    /// This multiple of the scan's estimated ranging noise ([`noise_sigma`]); a noise-free
    /// scan (estimate 0) is left unchanged (a zero range sigma admits only equal radii).
    Noise(f64),
}

/// A neighbourhood kernel. Build one from a spec with [`str::parse`] (syntax in
/// docs/OPERATORS.md ("Filters and spikes")) or directly; [`apply`] checks the parameters either way.
#[derive(Clone, Debug, PartialEq)]
pub enum Kernel {
    /// Unweighted mean over a window; the size is its side (odd, in samples) or a length.
    Mean(Size),
    /// Median over a window; the size is its side (odd, in samples) or a length.
    Median(Size),
    /// Gaussian of the given standard deviation, truncated at [`GAUSS_TRUNCATION`] σ.
    Gauss(Size),
    /// Edge-preserving: a Gaussian in position times a Gaussian in radius difference, taken
    /// `steps` times (each later step weighs the neighbours against the previous estimate of
    /// the sample instead of its noisy radius: steps of the robust M-smoother). With
    /// `tangent` (the default) the difference is taken from the sample's tangent plane and
    /// each neighbour enters as its value moved onto the sample along that plane: a slope
    /// steeper than the noise (a surface seen obliquely) is then smoothed like a flat region,
    /// where the classic filter (`tangent: false`, spec `,flat`) would see every neighbour
    /// as an edge and hardly smooth at all. The plane's slopes are one-sided differences
    /// combined by a minmod limiter (the smaller of the two when they agree in sign, else
    /// zero), so next to a step the slope is the flat side's and the step stays an edge.
    Bilateral {
        /// Spatial standard deviation.
        sigma: Size,
        /// Standard deviation of the radius difference.
        range: RangeSigma,
        /// Differences from the tangent plane (true) or from the sample's radius (false).
        tangent: bool,
        /// Steps, 1 ..= [`MAX_BILATERAL_STEPS`] (1 is the classic filter).
        steps: usize,
    },
    /// A user matrix.
    User(UserKernel),
}

/// A user kernel: an odd-sized matrix of weights, row `a` at `a - rows/2` rows from the sample,
/// column `b` at `b - cols/2` angle steps. The weights are normalised to sum 1, so the kernel
/// is a weighted mean; with negative weights (sharpening) it is applied only where the weights
/// of the samples present (not void) sum to at least [`UserKernel::min_support`], since a
/// renormalised sum near zero would amplify instead of average.
#[derive(Clone, Debug, PartialEq)]
pub struct UserKernel {
    rows: usize,
    cols: usize,
    weights: Vec<f64>,
    /// Smallest fraction of the kernel's weight that must fall on present samples for a sample
    /// to be filtered (else it keeps its radius). Default 0.5 when a weight is negative (half
    /// the kernel must be there to stay a local average), 0 otherwise (a non-negative kernel
    /// renormalised over any support is a convex combination, always safe).
    pub min_support: f64,
}

impl UserKernel {
    /// A kernel of `rows × cols` row-major weights: odd sizes up to `2·MAX_HALF_WIDTH + 1`,
    /// finite weights, a sum that is not zero (nor negligible against the weights' magnitudes).
    pub fn new(rows: usize, cols: usize, weights: Vec<f64>) -> Result<UserKernel, OpError> {
        for (name, n) in [("user kernel rows", rows), ("user kernel columns", cols)] {
            if n % 2 == 0 || n > 2 * MAX_HALF_WIDTH + 1 {
                return Err(OpError::Parameter { name, value: n as f64, range: format!("odd sizes 1 ..= {}", 2 * MAX_HALF_WIDTH + 1) });
            }
        }
        if weights.len() != rows * cols {
            return Err(OpError::Spec { spec: format!("{rows}×{cols} user kernel"), reason: format!("{} weights given, {} expected", weights.len(), rows * cols) });
        }
        if let Some(&w) = weights.iter().find(|w| !w.is_finite()) {
            return Err(OpError::Parameter { name: "user kernel weight", value: w, range: "finite numbers".into() });
        }
        let sum: f64 = weights.iter().sum();
        let mag: f64 = weights.iter().map(|w| w.abs()).sum();
        // A sum lost in the rounding of its terms is zero for every purpose here.
        if sum == 0.0 || sum.abs() <= mag * f64::EPSILON * weights.len() as f64 {
            return Err(OpError::Parameter { name: "user kernel weight sum", value: sum, range: "a sum that is not zero".into() });
        }
        let negative = weights.iter().any(|&w| w / sum < 0.0);
        let weights = weights.into_iter().map(|w| w / sum).collect();
        Ok(UserKernel { rows, cols, weights, min_support: if negative { 0.5 } else { 0.0 } })
    }
    /// Matrix rows.
    pub fn rows(&self) -> usize {
        self.rows
    }
    /// Matrix columns.
    pub fn cols(&self) -> usize {
        self.cols
    }
    /// The normalised weights (sum 1), row-major.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }
}

impl fmt::Display for Kernel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Kernel::Mean(s) => write!(f, "mean:{s}"),
            Kernel::Median(s) => write!(f, "median:{s}"),
            Kernel::Gauss(s) => write!(f, "gauss:{s}"),
            Kernel::Bilateral { sigma, range, tangent, steps } => {
                match range {
                    RangeSigma::Units(r) => write!(f, "bilateral:{sigma},{}", Num(*r))?,
                    RangeSigma::Noise(k) => write!(f, "bilateral:{sigma},{}sigma", Num(*k))?,
                }
                if !tangent {
                    write!(f, ",flat")?;
                }
                if *steps != BILATERAL_STEPS {
                    write!(f, ",steps={steps}")?;
                }
                Ok(())
            }
            Kernel::User(u) => write!(f, "user kernel {}×{}", u.rows, u.cols),
        }
    }
}

/// Splits `0.8mm` into `(0.8, "mm")` (an empty unit for samples).
fn number_and_unit(spec: &str, text: &str) -> Result<(f64, String), OpError> {
    let text = text.trim();
    let cut = text.trim_end_matches(|c: char| c.is_alphabetic()).len();
    let (num, unit) = text.split_at(cut);
    let value = num.trim().parse::<f64>().map_err(|_| OpError::Spec { spec: spec.into(), reason: format!("'{text}' is not a number (optionally followed by a unit such as mm)") })?;
    Ok((value, unit.to_string()))
}

fn size(spec: &str, text: &str, name: &'static str, window: bool) -> Result<Size, OpError> {
    let (value, unit) = number_and_unit(spec, text)?;
    let size = if unit.is_empty() { Size::Samples(value) } else { Size::Length { value, units: unit } };
    check_size(&size, name, window)?;
    Ok(size)
}

/// Checks a size: a window side in samples is an odd integer, a sigma in samples positive;
/// lengths positive; samples within [`MAX_HALF_WIDTH`].
fn check_size(size: &Size, name: &'static str, window: bool) -> Result<(), OpError> {
    let max = 2 * MAX_HALF_WIDTH + 1;
    match *size {
        Size::Samples(n) if window => {
            if !(n >= 1.0 && n <= max as f64 && n.fract() == 0.0 && n % 2.0 == 1.0) {
                return Err(OpError::Parameter { name, value: n, range: format!("odd window sides 1 ..= {max} samples") });
            }
        }
        Size::Samples(s) => {
            let most = MAX_HALF_WIDTH as f64 / GAUSS_TRUNCATION;
            if !(s > 0.0 && s <= most) {
                return Err(OpError::Parameter { name, value: s, range: format!("(0, {}] samples", Num(most)) });
            }
        }
        Size::Length { value, .. } => {
            if !(value.is_finite() && value > 0.0) {
                return Err(OpError::Parameter { name, value, range: "positive lengths".into() });
            }
        }
    }
    Ok(())
}

impl Kernel {
    /// Checks the parameters (the parser does; a kernel built directly is checked by [`apply`]).
    pub fn validate(&self) -> Result<(), OpError> {
        match self {
            Kernel::Mean(s) => check_size(s, "mean window", true),
            Kernel::Median(s) => check_size(s, "median window", true),
            Kernel::Gauss(s) => check_size(s, "gauss sigma", false),
            Kernel::Bilateral { sigma, range, steps, .. } => {
                check_size(sigma, "bilateral sigma", false)?;
                if !(1..=MAX_BILATERAL_STEPS).contains(steps) {
                    return Err(OpError::Parameter { name: "bilateral steps", value: *steps as f64, range: format!("1 ..= {MAX_BILATERAL_STEPS}") });
                }
                match *range {
                    RangeSigma::Units(r) if !(r.is_finite() && r > 0.0) => Err(OpError::Parameter { name: "bilateral range sigma", value: r, range: "positive lengths in the scan's units".into() }),
                    RangeSigma::Noise(k) if !(k.is_finite() && k > 0.0) => Err(OpError::Parameter { name: "bilateral range factor", value: k, range: "positive multiples of the noise".into() }),
                    _ => Ok(()),
                }
            }
            Kernel::User(u) => {
                if u.min_support.is_finite() && (0.0..=1.0).contains(&u.min_support) {
                    Ok(())
                } else {
                    Err(OpError::Parameter { name: "user kernel min_support", value: u.min_support, range: "[0, 1]".into() })
                }
            }
        }
    }

    fn sizes(&self) -> Vec<&Size> {
        match self {
            Kernel::Mean(s) | Kernel::Median(s) | Kernel::Gauss(s) | Kernel::Bilateral { sigma: s, .. } => vec![s],
            Kernel::User(_) => vec![],
        }
    }
}

impl FromStr for Kernel {
    type Err = OpError;
    /// `mean:N`, `median:N` (odd window side in samples) or `mean:L`/`median:L` with a length
    /// (`median:2mm`: the odd window nearest to 2 mm at each sample); `gauss:S` / `gauss:Smm`;
    /// `bilateral:S[mm]` (range sigma [`BILATERAL_NOISE_FACTOR`] × the estimated noise),
    /// `bilateral:S[mm],R` (R in the scan's units) or `bilateral:S[mm],Ksigma` (K × the noise),
    /// each optionally followed by `,flat` (differences from the radius, no tangent plane) and
    /// `,steps=N` (default [`BILATERAL_STEPS`]); `bilateral:S,R,flat,steps=1` is the classic.
    fn from_str(spec: &str) -> Result<Kernel, OpError> {
        let s = spec.trim();
        let bad = |reason: String| OpError::Spec { spec: spec.into(), reason };
        let (name, arg) = s.split_once(':').ok_or_else(|| bad("expected NAME:SIZE (mean:5, median:5, gauss:1.5, gauss:0.8mm, bilateral:1.5,0.2)".into()))?;
        match name.trim().to_ascii_lowercase().as_str() {
            "mean" => Ok(Kernel::Mean(size(spec, arg, "mean window", true)?)),
            "median" => Ok(Kernel::Median(size(spec, arg, "median window", true)?)),
            "gauss" | "gaussian" => Ok(Kernel::Gauss(size(spec, arg, "gauss sigma", false)?)),
            "bilateral" => {
                let mut parts = arg.split(',').map(str::trim);
                let sigma = size(spec, parts.next().unwrap_or(""), "bilateral sigma", false)?;
                let (mut tangent, mut steps, mut rest) = (true, BILATERAL_STEPS, Vec::new());
                for p in parts {
                    if p.eq_ignore_ascii_case("flat") {
                        tangent = false;
                    } else if let Some(n) = p.strip_prefix("steps=") {
                        steps = n.trim().parse().map_err(|_| bad(format!("steps '{n}' is not a whole number")))?;
                    } else if !tangent || steps != BILATERAL_STEPS {
                        return Err(bad("expected bilateral:SIGMA[,RANGE][,flat][,steps=N]".into()));
                    } else {
                        rest.push(p);
                    }
                }
                let range = match rest[..] {
                    [] => RangeSigma::Noise(BILATERAL_NOISE_FACTOR),
                    [r] => {
                        let (v, unit) = number_and_unit(spec, r)?;
                        match unit.to_ascii_lowercase().as_str() {
                            "" => RangeSigma::Units(v),
                            "sigma" | "σ" => RangeSigma::Noise(v),
                            u => return Err(bad(format!("range sigma '{r}': a number in the scan's units, or Ksigma (K × the estimated noise), not '{u}'"))),
                        }
                    }
                    _ => return Err(bad("expected bilateral:SIGMA[,RANGE][,flat][,steps=N]".into())),
                };
                let k = Kernel::Bilateral { sigma, range, tangent, steps };
                k.validate()?;
                Ok(k)
            }
            "kernel" | "user" => Err(bad("user kernels are matrices read from a file (text or NPY); build them with UserKernel::new".into())),
            other => Err(bad(format!("unknown kernel '{other}' (expected mean, median, gauss or bilateral)"))),
        }
    }
}

/// The scan as kernels read it: placement, radii and mask, with clamped and wrapped addressing.
pub(crate) struct Grid<'a> {
    pub(crate) lat: Lattice,
    radii: &'a [f64],
    status: &'a [SampleStatus],
    /// Largest usable column half-width: `(cols-1)/2` on a full turn (no sample twice).
    max_hx: usize,
    /// Largest usable row half-width.
    max_hy: usize,
}

impl<'a> Grid<'a> {
    pub(crate) fn new(scan: &'a Scan, lat: Lattice) -> Grid<'a> {
        let max_hx = if lat.full_turn { (lat.cols - 1) / 2 } else { lat.cols - 1 }.min(MAX_HALF_WIDTH);
        let max_hy = (lat.rows - 1).min(MAX_HALF_WIDTH);
        Grid { lat, radii: scan.radii(), status: scan.status(), max_hx, max_hy }
    }
    /// Row `i + di`, clamped to the grid.
    #[inline]
    fn row_clamped(&self, i: usize, di: isize) -> usize {
        (i as isize + di).clamp(0, self.lat.rows as isize - 1) as usize
    }
    /// Column `j + dj`: wrapped on a full turn, clamped at sector ends.
    #[inline]
    fn col(&self, j: usize, dj: isize) -> usize {
        let c = j as isize + dj;
        let n = self.lat.cols as isize;
        if (0..n).contains(&c) {
            c as usize
        } else if self.lat.full_turn {
            c.rem_euclid(n) as usize
        } else {
            c.clamp(0, n - 1) as usize
        }
    }
    /// Row `i + di`, `None` beyond the first or last row ([`Lattice::row`]).
    #[inline]
    pub(crate) fn row_cut(&self, i: usize, di: isize) -> Option<usize> {
        let r = i as isize + di;
        (0..self.lat.rows as isize).contains(&r).then_some(r as usize)
    }
    /// Column `j + dj`, wrapped on a full turn, `None` beyond a sector end ([`Lattice::col`],
    /// without its division where no wrap is needed).
    #[inline]
    pub(crate) fn col_cut(&self, j: usize, dj: isize) -> Option<usize> {
        let c = j as isize + dj;
        let n = self.lat.cols as isize;
        if (0..n).contains(&c) {
            Some(c as usize)
        } else if self.lat.full_turn {
            Some(c.rem_euclid(n) as usize)
        } else {
            None
        }
    }
    /// Radius of sample `k`, `None` for a void.
    #[inline]
    pub(crate) fn get(&self, k: usize) -> Option<f64> {
        (self.status[k] != SampleStatus::Void).then(|| self.radii[k])
    }
    /// Half-widths in (columns, rows) of a window of side `side` steps, clipped.
    fn window_half(&self, (sx, sy): (f64, f64)) -> (usize, usize) {
        let h = |s: f64, max: usize| if s.is_finite() { ((s - 1.0) / 2.0).round().clamp(0.0, max as f64) as usize } else { max };
        (h(sx, self.max_hx), h(sy, self.max_hy))
    }
    /// Half-widths of a Gaussian support of sigmas `(sx, sy)` steps, clipped.
    fn gauss_half(&self, (sx, sy): (f64, f64)) -> (usize, usize) {
        let h = |s: f64, max: usize| if s.is_finite() { (GAUSS_TRUNCATION * s).ceil().clamp(0.0, max as f64) as usize } else { max };
        (h(sx, self.max_hx), h(sy, self.max_hy))
    }
}

/// Applies a kernel to every non-void sample. Statuses, colour and metadata are carried over.
pub fn apply(scan: &Scan, kernel: &Kernel) -> Result<Scan, OpError> {
    kernel.validate()?;
    let lat = Lattice::of(scan)?;
    for s in kernel.sizes() {
        if let Size::Length { units, .. } = s {
            if *units != scan.meta.units {
                return Err(OpError::Units { spec: kernel.to_string(), units: units.clone(), scan_units: scan.meta.units.clone() });
            }
        }
    }
    let grid = Grid::new(scan, lat);
    let mut out = scan.clone();
    let (radii, _) = out.samples_mut();
    let cols = lat.cols;
    match kernel {
        Kernel::Median(size) => radii.par_chunks_mut(cols).enumerate().for_each_init(Vec::new, |buf, (i, row)| {
            for (j, r) in row.iter_mut().enumerate() {
                if let Some(rc) = grid.get(lat.index(i, j)) {
                    let (hx, hy) = grid.window_half(size.steps(&lat, rc));
                    buf.clear();
                    gather_box(&grid, i, j, hx, hy, buf);
                    *r = median(buf);
                }
            }
        }),
        Kernel::Mean(size) => radii.par_chunks_mut(cols).enumerate().for_each(|(i, row)| {
            for (j, r) in row.iter_mut().enumerate() {
                if let Some(rc) = grid.get(lat.index(i, j)) {
                    let (hx, hy) = grid.window_half(size.steps(&lat, rc));
                    let (mut sum, mut n) = (0.0, 0usize);
                    for_box(&grid, i, j, hx, hy, |_, _, v| {
                        sum += v;
                        n += 1;
                    });
                    *r = sum / n as f64;
                }
            }
        }),
        Kernel::Gauss(sigma) => gaussian(&grid, radii, sigma, None),
        Kernel::Bilateral { sigma, range, tangent, steps } => {
            let sr = match *range {
                RangeSigma::Units(r) => r,
                RangeSigma::Noise(k) => k * noise_sigma(scan)?.unwrap_or(0.0),
            };
            gaussian(&grid, radii, sigma, Some(Range { sigma: sr, tangent: *tangent, steps: *steps }))
        }
        Kernel::User(u) => user(&grid, radii, u),
    }
    Ok(out)
}

/// Calls `f(dcol, di, radius)` for every present sample of the window of half-widths
/// `(hx, hy)` around `(i, j)`: rows clamped, columns wrapped or clamped, each row's samples
/// whose centres lie within `hx` angle steps.
#[inline]
fn for_box(g: &Grid, i: usize, j: usize, hx: usize, hy: usize, mut f: impl FnMut(f64, isize, f64)) {
    let cols = g.lat.cols;
    for di in -(hy as isize)..=hy as isize {
        let i2 = g.row_clamped(i, di);
        let s = g.lat.shift(i2) - g.lat.shift(i);
        let base = i2 * cols;
        for dj in g.lat.col_offsets(i, i2, hx as f64) {
            if let Some(v) = g.get(base + g.col(j, dj)) {
                f(dj as f64 + s, di, v);
            }
        }
    }
}

fn gather_box(g: &Grid, i: usize, j: usize, hx: usize, hy: usize, buf: &mut Vec<f64>) {
    for_box(g, i, j, hx, hy, |_, _, v| buf.push(v));
}

/// Median of a non-empty buffer (the mean of the two middle values of an even count), by
/// selection, reordering the buffer.
pub(crate) fn median(buf: &mut [f64]) -> f64 {
    let n = buf.len();
    let (lo, mid, _) = buf.select_nth_unstable_by(n / 2, f64::total_cmp);
    let upper = *mid;
    if n % 2 == 1 {
        upper
    } else {
        let lower = lo.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lower + upper)
    }
}

/// Slopes of the tangent plane at `(i, j)`: radius per angle step and per row, by the
/// monotonised-central limiter of TVD schemes — the central difference `(r[+2] - r[-2]) / 4`
/// where it agrees in sign with, and is smaller than, twice each one-sided difference
/// `(r[+3] - r[+1]) / 2` and `(r[-1] - r[-3]) / 2`, else the smallest of them, or zero where
/// they disagree in sign. In smooth regions that is the central difference (unbiased, the
/// least noisy); within three samples of a step one side is flat and the slope is zero, so
/// the step stays an edge. The one-sided differences leave the sample itself out (its noise
/// would bias the choice). Each difference is combined over the three neighbouring rows (or
/// columns): by their mean, or with `robust` by their median, which one spike in the stencil
/// cannot move (for spike detection, before the spikes are gone). Terms beyond the grid or
/// with a void are left out; without a central difference (the first and last two rows,
/// sector ends) the one-sided ones are the estimates. Rows an even number apart share their
/// interlacing shift, so every difference is a pure slope.
pub(crate) fn tangent_slopes(g: &Grid, i: usize, j: usize, robust: bool) -> (f64, f64) {
    let lat = &g.lat;
    let at = |i2: usize, j2: usize| g.get(lat.index(i2, j2));
    let combine = |t: [Option<f64>; 3]| match t {
        [Some(a), Some(b), Some(c)] if robust => Some(a.min(b).max(a.max(b).min(c))),
        [Some(a), Some(b), Some(c)] => Some((a + b + c) / 3.0),
        _ => {
            let (mut sum, mut n) = (0.0, 0usize);
            for x in t.into_iter().flatten() {
                sum += x;
                n += 1;
            }
            (n > 0).then(|| sum / n as f64)
        }
    };
    // Difference r(a) - r(b) over `span` steps along θ, combined over rows i-1..=i+1.
    let theta = |a: isize, b: isize, span: f64| {
        let (ja, jb) = (g.col_cut(j, a), g.col_cut(j, b));
        combine([-1, 0, 1].map(|di| {
            let i2 = g.row_cut(i, di)?;
            Some((at(i2, ja?)? - at(i2, jb?)?) / span)
        }))
    };
    let z = |a: isize, b: isize, span: f64| {
        let (ia, ib) = (g.row_cut(i, a), g.row_cut(i, b));
        combine([-1, 0, 1].map(|dj| {
            let j2 = g.col_cut(j, dj)?;
            Some((at(ia?, j2)? - at(ib?, j2)?) / span)
        }))
    };
    (limited(theta(2, -2, 4.0), theta(-1, -3, 2.0), theta(3, 1, 2.0)), limited(z(2, -2, 4.0), z(-1, -3, 2.0), z(3, 1, 2.0)))
}

/// The monotonised-central slope from a central and two one-sided estimates (any missing):
/// the smallest in magnitude of `central, 2·left, 2·right` when all agree in sign, else zero;
/// without a central estimate, the same of `left, right`.
fn limited(central: Option<f64>, left: Option<f64>, right: Option<f64>) -> f64 {
    let candidates = match central {
        Some(c) => [Some(c), left.map(|l| 2.0 * l), right.map(|r| 2.0 * r)],
        None => [left, right, None],
    };
    let mut best: Option<f64> = None;
    for x in candidates.into_iter().flatten() {
        match best {
            Some(b) if b * x <= 0.0 => return 0.0,
            Some(b) if b.abs() <= x.abs() => {}
            _ => best = Some(x),
        }
    }
    best.unwrap_or(0.0)
}

/// The range part of a bilateral kernel, resolved.
struct Range {
    sigma: f64,
    tangent: bool,
    steps: usize,
}

/// Rows `i - hy ..= i + hy` of the scan around output row `i` (clamped at the first and last
/// rows), each padded by `pad` columns on both sides (wrapped across the seam, clamped at
/// sector ends), voids as value 0 with mask 0: the taps of a row of samples become
/// contiguous slices, with no per-tap wrapping, clamping or status test.
#[derive(Default)]
struct Band {
    pad: usize,
    width: usize,
    vals: Vec<f64>,
    mask: Vec<f64>,
    /// The scan column each padded position reads.
    col: Vec<usize>,
}

impl Band {
    fn fill(&mut self, g: &Grid, i: usize, hy: usize, pad: usize) {
        let cols = g.lat.cols;
        if self.pad != pad || self.col.is_empty() {
            self.pad = pad;
            self.width = cols + 2 * pad;
            self.col.clear();
            self.col.extend((0..self.width).map(|p| g.col(0, p as isize - pad as isize)));
        }
        self.vals.clear();
        self.mask.clear();
        for di in -(hy as isize)..=hy as isize {
            let base = g.row_clamped(i, di) * cols;
            for &c in &self.col {
                let v = g.get(base + c);
                self.vals.push(v.unwrap_or(0.0));
                self.mask.push(if v.is_some() { 1.0 } else { 0.0 });
            }
        }
    }
    /// Values and mask of band row `a` from padded position `from`, `len` long.
    #[inline]
    fn row(&self, a: usize, from: usize, len: usize) -> (&[f64], &[f64]) {
        let at = a * self.width + from;
        (&self.vals[at..at + len], &self.mask[at..at + len])
    }
}

/// `e^(-x)` for `x >= 0`, to 1e-8 relative (0 beyond 708, where it would turn subnormal):
/// `x = k·ln 2 + r` with `|r| <= ln 2 / 2` (Cody–Waite), `e^(-r)` by its Taylor polynomial of
/// degree 7, and `2^(-k)` put into the exponent bits. A weight needs no more digits: the
/// filtered radius moves by the relative weight error times the spread of the taps. Inlined and free of
/// branches (so a loop of them vectorises), it is several times faster than the library
/// call, which the bilateral makes for every tap of every step.
#[inline]
pub(crate) fn exp_neg(x: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    // Round to nearest by the 1.5·2^52 shift (exact for |y| < 2^51; `round` is a library
    // call on baseline x86-64): the low bits of `t` then hold k.
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    let big = x.is_nan() || x > 708.0;
    let xc = if big { 708.0 } else { x };
    let t = xc * std::f64::consts::LOG2_E + SHIFT;
    let k = t - SHIFT;
    let r = k * LN2_HI - xc + k * LN2_LO;
    // Σ r^n / n!, n = 0..=7, by Horner.
    let mut p = 1.0 / 5_040.0;
    for c in [1.0 / 720.0, 1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0] {
        p = p * r + c;
    }
    // 2^-k: k (0 ..= 1022) sits in the low mantissa bits of t.
    let scale = f64::from_bits((1023u64.wrapping_sub(t.to_bits() & 0x7ff)) << 52);
    if big {
        0.0
    } else {
        p * scale
    }
}

/// Gaussian (`range = None`) or bilateral filtering into `out`. The support is the ellipse of
/// [`GAUSS_TRUNCATION`] standard deviations (within the clipped half-widths): the corners of
/// the bounding box carry weights below `e^-9` and would cost half the taps.
fn gaussian(g: &Grid, out: &mut [f64], sigma: &Size, range: Option<Range>) {
    let lat = g.lat;
    // A zero range sigma (`Ksigma` on a noise-free scan) admits only neighbours equal to the
    // sample: the filter is the identity.
    if range.as_ref().is_some_and(|r| r.sigma == 0.0) {
        return;
    }
    // Rows are a constant distance apart in every unit, so the row weights are one table.
    let sy = sigma.steps(&lat, 1.0).1;
    let (_, hy) = g.gauss_half((0.0, sy));
    let gy: Vec<f64> = (-(hy as isize)..=hy as isize).map(|d| (-(d * d) as f64 / (2.0 * sy * sy)).exp()).collect();
    let inv_range = range.as_ref().map(|r| 1.0 / (2.0 * r.sigma * r.sigma));
    let tangent = range.as_ref().is_some_and(|r| r.tangent);
    let steps = range.as_ref().map_or(1, |r| r.steps);
    /// Column weights for one column sigma: half-width, per-row elliptical half-widths,
    /// weights by offset on same-shift rows (`g0`, from `-h`) and shifted rows (`gs`, from
    /// `lo_s`).
    #[derive(Default)]
    struct Columns {
        sx: f64,
        h: usize,
        half: Vec<f64>,
        g0: Vec<f64>,
        gs: Vec<f64>,
        lo_s: isize,
    }
    let columns = |c: &mut Columns, sx: f64, s_odd: f64| {
        c.sx = sx;
        c.h = g.gauss_half((sx, 0.0)).0;
        let h = c.h as isize;
        let w = |d: f64| (-d * d / (2.0 * sx * sx)).exp();
        c.half.clear();
        c.half.extend((-(hy as isize)..=hy as isize).map(|di| {
            let q = GAUSS_TRUNCATION * GAUSS_TRUNCATION - (di as f64 / sy).powi(2);
            if q < 0.0 {
                -1.0
            } else {
                (sx * q.sqrt()).min(c.h as f64)
            }
        }));
        c.g0.clear();
        c.g0.extend((-h..=h).map(|d| w(d as f64)));
        c.lo_s = (-(c.h as f64) - s_odd).ceil() as isize;
        c.gs.clear();
        c.gs.extend((c.lo_s..=c.lo_s + 2 * h + 1).map(|d| w(d as f64 + s_odd)));
    };
    out.par_chunks_mut(lat.cols).enumerate().for_each_init(
        || (Columns::default(), Band::default(), (Vec::new(), Vec::new(), Vec::new())),
        |(cw, band, taps), (i, row)| {
            let s_odd = if lat.interlaced { lat.shift(i ^ 1) - lat.shift(i) } else { 0.0 };
            // The band's padding: the widest column support of the row.
            let pad = (0..lat.cols).filter_map(|j| g.get(lat.index(i, j))).map(|rc| g.gauss_half((sigma.steps(&lat, rc).0, 0.0)).0).max().unwrap_or(0);
            band.fill(g, i, hy, pad);
            cw.sx = f64::NAN;
            for (j, r) in row.iter_mut().enumerate() {
                let Some(rc) = g.get(lat.index(i, j)) else { continue };
                let sx = sigma.steps(&lat, rc).0;
                if sx.to_bits() != cw.sx.to_bits() {
                    columns(cw, sx, s_odd);
                }
                let (gt, gz) = if tangent { tangent_slopes(g, i, j, false) } else { (0.0, 0.0) };
                let (mut sw, mut swr) = (0.0, 0.0);
                taps.0.clear();
                taps.1.clear();
                for (a, di) in (-(hy as isize)..=hy as isize).enumerate() {
                    let half = cw.half[a];
                    if half < 0.0 {
                        continue;
                    }
                    let i2 = g.row_clamped(i, di);
                    let s = lat.shift(i2) - lat.shift(i);
                    let offs = lat.col_offsets(i, i2, half);
                    let (lo, hi) = (*offs.start(), *offs.end());
                    if hi < lo {
                        continue;
                    }
                    let (tab, t0) = if s != 0.0 { (&cw.gs[(lo - cw.lo_s) as usize..], lo) } else { (&cw.g0[(lo + cw.h as isize) as usize..], lo) };
                    let from = (j as isize + pad as isize + lo) as usize;
                    let len = (hi - lo + 1) as usize;
                    let (vals, mask) = band.row(a, from, len);
                    let wy = gy[a];
                    if inv_range.is_none() {
                        for ((&v, &m), &wx) in vals.iter().zip(mask).zip(tab) {
                            let w = wy * wx * m;
                            sw += w;
                            swr += w * v;
                        }
                        continue;
                    }
                    // The plane's rise to row i2 (where a clamped tap really is).
                    let rise_z = gz * (i2 as f64 - i as f64);
                    for (t, ((&v, &m), &wx)) in vals.iter().zip(mask).zip(tab).enumerate() {
                        if m == 0.0 {
                            continue;
                        }
                        let dj = t0 + t as isize;
                        let v = if tangent {
                            // The neighbour moved onto the sample along the plane, from where
                            // it really is (a clamped tap sits at the sector end).
                            let dx = if lat.full_turn { dj as f64 } else { band.col[from + t] as f64 - j as f64 } + s;
                            v - (gt * dx + rise_z)
                        } else {
                            v
                        };
                        taps.0.push(wy * wx);
                        taps.1.push(v);
                    }
                }
                let Some(inv) = inv_range else {
                    // The sample itself is a tap of weight 1, so sw >= 1.
                    *r = swr / sw;
                    continue;
                };
                let (ws, vs, w) = (&taps.0, &taps.1, &mut taps.2);
                let mut weighted = |reference: f64| {
                    // Weights first, in a loop of independent terms (it vectorises), then the
                    // sums in order.
                    w.clear();
                    w.extend(ws.iter().zip(vs).map(|(&s, &v)| s * exp_neg((v - reference) * (v - reference) * inv)));
                    let (mut sw, mut swr) = (0.0, 0.0);
                    for (&w, &v) in w.iter().zip(vs) {
                        sw += w;
                        swr += w * v;
                    }
                    // On the first step the sample itself is a tap of weight 1, so sw > 0;
                    // a later reference far from every tap (range weights underflowing)
                    // keeps the estimate it has.
                    (sw > 0.0).then(|| swr / sw)
                };
                let mut est = rc;
                for _ in 0..steps {
                    est = weighted(est).unwrap_or(est);
                }
                *r = est;
            }
        },
    );
}

/// A user matrix into `out`.
fn user(g: &Grid, out: &mut [f64], u: &UserKernel) {
    let lat = g.lat;
    let (hy, hx) = ((u.rows / 2) as isize, (u.cols / 2) as isize);
    out.par_chunks_mut(lat.cols).enumerate().for_each(|(i, row)| {
        for (j, r) in row.iter_mut().enumerate() {
            if g.get(lat.index(i, j)).is_none() {
                continue;
            }
            let (mut sw, mut swr) = (0.0, 0.0);
            let mut tap = |k: usize, w: f64| {
                if let Some(v) = g.get(k) {
                    sw += w;
                    swr += w * v;
                }
            };
            for a in 0..u.rows {
                let i2 = g.row_clamped(i, a as isize - hy);
                let s = lat.shift(i2) - lat.shift(i);
                let base = i2 * lat.cols;
                for b in 0..u.cols {
                    let w = u.weights[a * u.cols + b];
                    let dt = b as isize - hx;
                    if s == 0.0 {
                        tap(base + g.col(j, dt), w);
                    } else {
                        // The matrix's angle lies halfway between two samples of this row.
                        let d0 = (dt as f64 - s - 0.5) as isize;
                        tap(base + g.col(j, d0), 0.5 * w);
                        tap(base + g.col(j, d0 + 1), 0.5 * w);
                    }
                }
            }
            if sw > 0.0 && sw >= u.min_support {
                *r = swr / sw;
            }
        }
    });
}

/// The scan's ranging noise σ, estimated robustly from second differences along the rows:
/// `d = r[j] - (r[j-1] + r[j+1]) / 2` has variance `1.5 σ²` for independent noise on a surface
/// flat at the scale of a step, and `1.4826 × median |d|` estimates its standard deviation
/// however many spikes or edges (below half the triples) there are. `None` when no three
/// consecutive samples of a row are present.
pub fn noise_sigma(scan: &Scan) -> Result<Option<f64>, OpError> {
    let lat = Lattice::of(scan)?;
    let grid = Grid::new(scan, lat);
    let mut d: Vec<f64> = (0..lat.rows)
        .into_par_iter()
        .flat_map_iter(|i| {
            let g = &grid;
            (0..lat.cols).filter_map(move |j| {
                let (l, r) = (lat.col(j, -1)?, lat.col(j, 1)?);
                let at = |c| g.get(lat.index(i, c));
                Some((at(j)? - 0.5 * (at(l)? + at(r)?)).abs())
            })
        })
        .collect();
    if d.is_empty() {
        return Ok(None);
    }
    Ok(Some(1.4826 * median(&mut d) / 1.5f64.sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scan::ScanMeta;

    #[test]
    fn specs_parse_and_print_back() {
        for s in ["mean:5", "median:3", "median:2mm", "gauss:1.5", "gauss:0.8mm", "bilateral:1.5,0.2", "bilateral:0.6mm,3sigma", "bilateral:1,2sigma,flat", "bilateral:1,2sigma,flat,steps=1", "bilateral:1,0.1,steps=3"] {
            let k: Kernel = s.parse().unwrap();
            assert_eq!(k.to_string(), s);
            assert_eq!(k.to_string().parse::<Kernel>().unwrap(), k);
        }
        let b = |tangent, steps| Kernel::Bilateral { sigma: Size::Samples(1.5), range: RangeSigma::Noise(BILATERAL_NOISE_FACTOR), tangent, steps };
        assert_eq!("bilateral:1.5".parse::<Kernel>().unwrap(), b(true, BILATERAL_STEPS));
        assert_eq!("bilateral:1.5,flat".parse::<Kernel>().unwrap(), b(false, BILATERAL_STEPS));
        assert_eq!("bilateral:1.5,steps=1,flat".parse::<Kernel>().unwrap(), b(false, 1));
        assert_eq!("gauss:0.8mm".parse::<Kernel>().unwrap(), Kernel::Gauss(Size::Length { value: 0.8, units: "mm".into() }));
    }

    #[test]
    fn bad_specs_name_the_problem() {
        for s in ["median", "median:4", "median:2.5", "mean:0", "mean:-3", "gauss:0", "gauss:-1mm", "gauss:abc", "sobel:3", "bilateral:1.5,-1", "bilateral:1.5,0.2in", "bilateral:1.5,0.2,0.3", "bilateral:1.5,flat,0.2", "bilateral:1.5,0.2,steps=0", "bilateral:1.5,0.2,steps=9", "bilateral:1.5,steps=x", "median:2001", "gauss:1e9", "kernel:k.txt", "gauss:nanmm"] {
            let e = s.parse::<Kernel>().unwrap_err();
            assert!(matches!(e, OpError::Spec { .. } | OpError::Parameter { .. }), "{s}: {e:?}");
        }
    }

    #[test]
    fn user_kernels_need_odd_sizes_finite_weights_and_a_sum() {
        assert!(UserKernel::new(3, 3, vec![1.0; 9]).is_ok());
        assert!(matches!(UserKernel::new(2, 3, vec![1.0; 6]), Err(OpError::Parameter { .. })));
        assert!(matches!(UserKernel::new(3, 3, vec![1.0; 8]), Err(OpError::Spec { .. })));
        assert!(matches!(UserKernel::new(1, 3, vec![1.0, f64::NAN, 1.0]), Err(OpError::Parameter { .. })));
        assert!(matches!(UserKernel::new(1, 3, vec![1.0, -2.0, 1.0]), Err(OpError::Parameter { .. })));
        let sharpen = UserKernel::new(1, 3, vec![-1.0, 4.0, -1.0]).unwrap();
        assert_eq!((sharpen.weights(), sharpen.min_support), (&[-0.5, 2.0, -0.5][..], 0.5));
    }

    #[test]
    fn fast_exponential_matches_the_library() {
        let mut worst = 0.0f64;
        for n in 0..200_000 {
            let x = n as f64 * 0.0035;
            worst = worst.max((exp_neg(x) - (-x).exp()).abs() / (-x).exp());
        }
        assert!(worst < 1e-8, "{worst}");
        assert_eq!((exp_neg(0.0), exp_neg(709.0), exp_neg(f64::INFINITY)), (1.0, 0.0, 0.0));
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&mut [7.0]), 7.0);
    }

    #[test]
    fn lengths_in_other_units_than_the_scan_are_refused() {
        let scan = Scan::new(4, 8, vec![1.0; 32], ScanMeta { units: "in".into(), ..ScanMeta::default() }).unwrap();
        assert!(matches!(apply(&scan, &"gauss:0.8mm".parse().unwrap()), Err(OpError::Units { .. })));
        assert!(apply(&scan, &"gauss:0.8in".parse().unwrap()).is_ok());
    }
}
