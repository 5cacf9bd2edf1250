//! Operators taken from other models (the paper's "recursive operators", Fig. 11) and fusion
//! of two scans of one object. This module owns donor windows, patches (a window of another
//! scan's matrix as this grid sees it), grafting a patch through a blend mask, bilinear
//! resampling of one scan onto another's grid, and fusion by blending with convolved weights.
//!
//! **Grafting** works in matrix space. The mask is a [`ModifySpec`] whose `R × C` must equal
//! the patch's size (after resampling: [`patch_size`] tells it); mask element `(a, b)` and patch
//! element `(a, b)` act on target sample `(I + a − ⌊R/2⌋, J + b − ⌊C/2⌋)` (`(I, J)` the target,
//! a position taken to its nearest sample), wrapped across the seam of a full turn, cut at
//! sector ends and the first and last rows. With the mask weight `w` and its amount `a ∈ (0, 1]`
//! the radius becomes `r' = (1 − a·w)·r + a·w·(p + offset)`: where `a·w = 1` (a flat top's core
//! at `a = 1`) it is the patch exactly and takes the patch's status, elsewhere it keeps its own
//! status. Void target samples and elements where the patch has no value are left alone.
//!
//! **Fusion** evaluates `b` at every sample of `a` (bilinear in `(θ, z)`, exact on coinciding
//! samples) and blends where both have data: `r = r_a + t·(r_b − r_a)` with `t = w_b / (w_a + w_b)`
//! and `w_s = confidence_s · q(status_s) · f_s`, `f_s` the scan's coverage convolved with a
//! Gaussian and remapped to reach 0 where its coverage ends, so the blend has no seam there.
//! Where only one scan has data the result is that scan's sample unchanged.

use super::modify::{Amount, ModifySpec, Profile, Target};
use super::{Lattice, OpError};
use crate::scan::{Num, SampleStatus, Scan};
use serde::Serialize;
use std::fmt;
use std::str::FromStr;

/// A donor's window of samples, half-open like a numpy slice `r[I0:I1, J0:J1]`: rows
/// `I0 ≤ i < I1`, columns `J0 ≤ j < J1`. On a full-turn donor `J0 > J1` wraps across the seam
/// (`250:10` on 256 columns is columns 250..=255 then 0..=9).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    /// First row.
    pub i0: usize,
    /// One past the last row.
    pub i1: usize,
    /// First column.
    pub j0: usize,
    /// One past the last column (below `j0` when wrapping).
    pub j1: usize,
}

impl Window {
    /// Rows of the window.
    pub fn rows(&self) -> usize {
        self.i1.saturating_sub(self.i0)
    }

    /// Columns of the window on a grid of `cols` columns.
    pub fn cols(&self, cols: usize) -> usize {
        if self.j0 < self.j1 {
            self.j1 - self.j0
        } else {
            cols.saturating_sub(self.j0) + self.j1
        }
    }

    /// Whether column `j` lies in the window.
    pub fn has_col(&self, j: usize) -> bool {
        if self.j0 < self.j1 {
            (self.j0..self.j1).contains(&j)
        } else {
            j >= self.j0 || j < self.j1
        }
    }

    /// Checks the window against a donor grid; gives its rows and columns.
    pub fn check(&self, donor: &Lattice) -> Result<(usize, usize), OpError> {
        let bad = |reason: String| OpError::Spec { spec: self.to_string(), reason };
        let (rows, cols) = (donor.rows, donor.cols);
        if !(self.i0 < self.i1 && self.i1 <= rows) {
            return Err(bad(format!("rows {}..{} are not a non-empty range within the donor's {rows} rows", self.i0, self.i1)));
        }
        if self.j0 >= cols || self.j1 > cols || self.j0 == self.j1 {
            return Err(bad(format!("columns {}..{} are not a non-empty range within the donor's {cols} columns", self.j0, self.j1)));
        }
        if self.j0 > self.j1 && !donor.full_turn {
            return Err(bad(format!("columns {}..{} wrap across a seam, but the donor is a sector", self.j0, self.j1)));
        }
        Ok((self.rows(), self.cols(cols)))
    }
}

impl fmt::Display for Window {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{},{}:{}", self.i0, self.i1, self.j0, self.j1)
    }
}

impl FromStr for Window {
    type Err = OpError;
    /// `I0:I1,J0:J1`.
    fn from_str(s: &str) -> Result<Self, OpError> {
        let bad = |reason: String| OpError::Spec { spec: s.to_string(), reason };
        let (rows, cols) = s.split_once(',').ok_or_else(|| bad("a window is I0:I1,J0:J1".into()))?;
        let range = |t: &str| -> Result<(usize, usize), OpError> {
            let (a, b) = t.split_once(':').ok_or_else(|| bad(format!("'{t}' is not START:END")))?;
            let n = |x: &str| x.trim().parse::<usize>().map_err(|_| bad(format!("'{}' is not an index", x.trim())));
            Ok((n(a)?, n(b)?))
        };
        let ((i0, i1), (j0, j1)) = (range(rows)?, range(cols)?);
        Ok(Window { i0, i1, j0, j1 })
    }
}

/// How a donor window becomes a patch on the target's grid.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PatchSampling {
    /// Evaluate the donor bilinearly in `(θ, z)` at the target's steps and at each target
    /// sample's true offset (interlaced rows included): the feature keeps its physical size.
    /// Where the steps agree and samples coincide, patch values are donor samples exactly.
    /// Only samples inside the window are read. Default: a graft should not rescale the feature.
    #[default]
    Physical,
    /// Copy the window sample for sample: a donor sampled twice as finely grafts at twice
    /// the size. Interlaced rows keep whatever shift their donor rows had.
    Index,
}

/// The radial offset added to the patch before blending.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Offset {
    /// None: the donor's radii as they are.
    None,
    /// The mean of `r_target − patch` over the mask's border ring (its first and last rows and
    /// columns, where both have data), so the patch meets the target without a step. Default:
    /// two scans rarely share an axis distance, and a mismatch would show as a ridge.
    #[default]
    Auto,
    /// This many units.
    Value(f64),
}

/// Options of [`patch`] and [`graft`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GraftOptions {
    /// How the window is sampled. Default [`PatchSampling::Physical`].
    pub sampling: PatchSampling,
    /// Radial offset of the patch. Default [`Offset::Auto`].
    pub offset: Offset,
    /// Fraction of a step within which two steps count as equal and a position as a sample.
    /// Default 1e-9: positions computed from placements carry rounding near 1e-13 of a step, and
    /// no scanner resolves a billionth of one.
    pub grid_tolerance: f64,
}

impl Default for GraftOptions {
    fn default() -> Self {
        GraftOptions { sampling: PatchSampling::Physical, offset: Offset::Auto, grid_tolerance: 1e-9 }
    }
}

fn check_tolerance(tol: f64) -> Result<(), OpError> {
    if tol.is_finite() && (0.0..0.5).contains(&tol) {
        Ok(())
    } else {
        Err(OpError::Parameter { name: "grid tolerance", value: tol, range: "[0, 0.5) steps".into() })
    }
}

/// A window of the donor as the target's grid sees it. Elements without a value (donor voids,
/// or positions the donor's window does not cover) are [`SampleStatus::Void`] with NaN radii.
#[derive(Clone, Debug, PartialEq)]
pub struct Patch {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// Row-major radii.
    pub radii: Vec<f64>,
    /// Row-major statuses (the donor's; an interpolated value takes its least confident corner's).
    pub status: Vec<SampleStatus>,
    /// Colour, when the donor has it.
    pub rgb: Option<Vec<[u8; 3]>>,
    /// Whether the donor was resampled (its steps differ from the target's).
    pub resampled: bool,
}

/// One value read from another grid.
#[derive(Clone, Copy, Debug)]
struct Value {
    r: f64,
    status: SampleStatus,
    rgb: Option<[u8; 3]>,
    /// Read off one sample, not interpolated.
    node: bool,
}

/// Confidence order of statuses with data: measured, then replaced by an operator, then filled.
fn rank(s: SampleStatus) -> u8 {
    match s {
        SampleStatus::Valid => 3,
        SampleStatus::Replaced => 2,
        SampleStatus::Filled => 1,
        SampleStatus::Void => 0,
    }
}

fn mix(a: Value, b: Value, t: f64) -> Value {
    let rgb = match (a.rgb, b.rgb) {
        (Some(x), Some(y)) => Some(std::array::from_fn(|k| ((1.0 - t) * x[k] as f64 + t * y[k] as f64).round() as u8)),
        (x, y) => x.or(y),
    };
    let status = if rank(a.status) <= rank(b.status) { a.status } else { b.status };
    Value { r: (1.0 - t) * a.r + t * b.r, status, rgb, node: false }
}

fn snap(x: f64, tol: f64) -> f64 {
    let n = x.round();
    if (x - n).abs() <= tol {
        n
    } else {
        x
    }
}

/// Bilinear evaluation of a scan at `(θ, z)`, reading only non-void samples (of a window, if given):
/// a position needs every corner with a positive weight, so voids grow by less than a step.
struct Sampler<'a> {
    scan: &'a Scan,
    lat: Lattice,
    tol: f64,
    window: Option<Window>,
}

impl Sampler<'_> {
    fn node(&self, i: usize, j: usize) -> Option<Value> {
        if self.window.is_some_and(|w| !w.has_col(j)) {
            return None;
        }
        let k = self.lat.index(i, j);
        let status = self.scan.status()[k];
        (status != SampleStatus::Void).then(|| Value { r: self.scan.radii()[k], status, rgb: self.scan.rgb().map(|c| c[k]), node: true })
    }

    fn row(&self, i: usize, theta_deg: f64) -> Option<Value> {
        if self.window.is_some_and(|w| !(w.i0..w.i1).contains(&i)) {
            return None;
        }
        let l = &self.lat;
        let cols = l.cols as f64;
        let turn = 360.0 / l.theta_step_deg;
        let mut fj = (theta_deg - l.theta0_deg).rem_euclid(360.0) / l.theta_step_deg - l.shift(i);
        if l.full_turn {
            fj = snap(fj.rem_euclid(cols), self.tol);
            if fj >= cols {
                fj -= cols;
            }
        } else {
            if fj - (cols - 1.0) / 2.0 > turn / 2.0 {
                fj -= turn;
            }
            fj = snap(fj, self.tol);
            if !(fj >= 0.0 && fj <= cols - 1.0) {
                return None;
            }
        }
        let j0 = fj.floor();
        let s = fj - j0;
        let c0 = self.node(i, j0 as usize)?;
        if s == 0.0 {
            return Some(c0);
        }
        let j1 = (j0 as usize + 1) % l.cols;
        Some(mix(c0, self.node(i, j1)?, s))
    }

    fn at(&self, theta_deg: f64, z: f64) -> Option<Value> {
        let l = &self.lat;
        let fi = snap((z - l.z0) / l.z_step, self.tol);
        if !(fi >= 0.0 && fi <= l.rows as f64 - 1.0) {
            return None;
        }
        let i0 = fi.floor();
        let t = fi - i0;
        let v0 = self.row(i0 as usize, theta_deg)?;
        if t == 0.0 {
            return Some(v0);
        }
        Some(mix(v0, self.row(i0 as usize + 1, theta_deg)?, t))
    }
}

fn same_step(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b
}

/// `a` (named `a_name`) and `b` (`b_name`) must share units: none is converted.
fn same_units(a: &Scan, b: &Scan, a_name: &str, b_name: &str) -> Result<(), OpError> {
    if a.meta.units == b.meta.units {
        Ok(())
    } else {
        Err(OpError::Incompatible { reason: format!("{b_name} is in '{}' and {a_name} in '{}' (no unit is converted)", b.meta.units, a.meta.units) })
    }
}

/// The size `(rows, cols)` of the patch [`patch`] makes of `window`: the window's own size, or
/// with physical sampling at other steps, the whole target steps its extent spans plus one.
/// A patch larger than the target grid cannot be placed on it and is refused.
pub fn patch_size(target: &Scan, donor: &Scan, window: &Window, opts: &GraftOptions) -> Result<(usize, usize), OpError> {
    check_tolerance(opts.grid_tolerance)?;
    let (lt, ld) = (Lattice::of(target)?, Lattice::of(donor)?);
    let (nr, nc) = window.check(&ld)?;
    let tol = opts.grid_tolerance;
    let resample = opts.sampling == PatchSampling::Physical && !(same_step(ld.z_step, lt.z_step, tol) && same_step(ld.theta_step_deg, lt.theta_step_deg, tol));
    let (rows, cols) = if resample {
        let count = |n: usize, d: f64, t: f64| {
            let x = (n - 1) as f64 * d / t;
            snap(x, tol * x.max(1.0)).floor() + 1.0
        };
        (count(nr, ld.z_step, lt.z_step), count(nc, ld.theta_step_deg, lt.theta_step_deg))
    } else {
        (nr as f64, nc as f64)
    };
    for (name, n, max) in [("patch rows", rows, lt.rows), ("patch columns", cols, lt.cols)] {
        if n > max as f64 {
            return Err(OpError::Parameter { name, value: n, range: format!("1..={max} (a patch larger than the target grid cannot be placed on it)") });
        }
    }
    Ok((rows as usize, cols as usize))
}

/// The donor's `window` as a patch on the target's grid, anchored so that its element
/// `(⌊R/2⌋, ⌊C/2⌋)` falls on the target sample `at` (see [`PatchSampling`]).
pub fn patch(target: &Scan, donor: &Scan, window: &Window, at: Target, opts: &GraftOptions) -> Result<Patch, OpError> {
    same_units(target, donor, "the target", "the donor")?;
    let (rows, cols) = patch_size(target, donor, window, opts)?;
    let (lt, ld) = (Lattice::of(target)?, Lattice::of(donor)?);
    let (ti, _) = at.sample(&lt)?;
    let nc = window.cols(ld.cols);
    let tol = opts.grid_tolerance;
    let resampled = opts.sampling == PatchSampling::Physical && !(same_step(ld.z_step, lt.z_step, tol) && same_step(ld.theta_step_deg, lt.theta_step_deg, tol));
    let sampler = Sampler { scan: donor, lat: ld, tol, window: Some(*window) };
    let values: Vec<Option<Value>> = match opts.sampling {
        PatchSampling::Index => (0..rows).flat_map(|a| (0..cols).map(move |b| (a, b))).map(|(a, b)| sampler.node(window.i0 + a, (window.j0 + b) % ld.cols)).collect(),
        PatchSampling::Physical => {
            // The donor position of the anchor element: the window's middle, moved as the
            // anchor sits from the patch's middle (half a target step for even sizes).
            let before = |n: usize| (n / 2) as f64 - (n as f64 - 1.0) / 2.0;
            let z_mid = (ld.z(window.i0) + ld.z(window.i1 - 1)) / 2.0;
            let theta_mid = ld.theta0_deg + (window.j0 as f64 + (nc as f64 - 1.0) / 2.0) * ld.theta_step_deg;
            let (z_anchor, theta_anchor) = (z_mid + before(rows) * lt.z_step, theta_mid + before(cols) * lt.theta_step_deg);
            let shift = |row: i64| if lt.interlaced && row.rem_euclid(2) == 1 { 0.5 } else { 0.0 };
            let mut out = Vec::with_capacity(rows * cols);
            for a in 0..rows {
                let d = a as i64 - (rows / 2) as i64;
                let ds = shift(ti as i64 + d) - shift(ti as i64);
                for b in 0..cols {
                    let e = b as f64 - (cols / 2) as f64 + ds;
                    out.push(sampler.at(theta_anchor + e * lt.theta_step_deg, z_anchor + d as f64 * lt.z_step));
                }
            }
            out
        }
    };
    Ok(Patch {
        rows,
        cols,
        radii: values.iter().map(|v| v.map_or(f64::NAN, |v| v.r)).collect(),
        status: values.iter().map(|v| v.map_or(SampleStatus::Void, |v| v.status)).collect(),
        rgb: donor.rgb().map(|_| values.iter().map(|v| v.and_then(|v| v.rgb).unwrap_or([0; 3])).collect()),
        resampled,
    })
}

/// Target sample of matrix element `(a, b)` of an `rows × cols` operator anchored at `(ti, tj)`.
fn element_sample(lat: &Lattice, (ti, tj): (usize, usize), (rows, cols): (usize, usize), a: usize, b: usize) -> Option<(usize, usize)> {
    let i = lat.row(ti, a as isize - (rows / 2) as isize)?;
    let j = lat.col(tj, b as isize - (cols / 2) as isize)?;
    Some((i, j))
}

/// Grafts the donor's `window` onto `target` at `at` through the blend `mask` (see the module
/// doc): `r' = (1 − a·w)·r + a·w·(p + offset)`. The mask's profile must be non-negative, its
/// amount a relative fraction in `(0, 1]` and its size the patch's ([`patch_size`]).
pub fn graft(target: &Scan, donor: &Scan, window: &Window, mask: &ModifySpec, at: Target, opts: &GraftOptions) -> Result<Scan, OpError> {
    mask.check()?;
    if mask.profile == Profile::SineNegative {
        return Err(OpError::Spec { spec: mask.to_string(), reason: "a blend mask needs non-negative weights (sine-, a dent, is no blend)".into() });
    }
    let a = match mask.amount {
        Amount::Relative(a) if a > 0.0 && a <= 1.0 => a,
        Amount::Relative(a) => return Err(OpError::Parameter { name: "blend amount", value: a, range: "(0, 1] (the fraction of the patch at full weight)".into() }),
        Amount::Additive(_) => return Err(OpError::Spec { spec: mask.to_string(), reason: "a blend mask's amount is a fraction in (0, 1], not a length".into() }),
    };
    if let Offset::Value(v) = opts.offset {
        if !v.is_finite() {
            return Err(OpError::Parameter { name: "radial offset", value: v, range: "finite numbers".into() });
        }
    }
    let p = patch(target, donor, window, at, opts)?;
    if (mask.rows, mask.cols) != (p.rows, p.cols) {
        let (name, value, want) = if mask.rows != p.rows { ("mask rows", mask.rows, p.rows) } else { ("mask columns", mask.cols, p.cols) };
        return Err(OpError::Parameter { name, value: value as f64, range: format!("exactly {want}: the mask must match the {}×{} patch", p.rows, p.cols) });
    }
    let lt = Lattice::of(target)?;
    let anchor = at.sample(&lt)?;
    let size = (p.rows, p.cols);
    let elements: Vec<(usize, usize, usize)> =
        (0..p.rows).flat_map(|a| (0..p.cols).map(move |b| (a, b))).filter_map(|(a, b)| element_sample(&lt, anchor, size, a, b).map(|(i, j)| (a * p.cols + b, i, j))).collect();
    let has = |e: usize, i: usize, j: usize| p.status[e] != SampleStatus::Void && target.status()[lt.index(i, j)] != SampleStatus::Void;
    let offset = match opts.offset {
        Offset::None => 0.0,
        Offset::Value(v) => v,
        Offset::Auto => {
            let ring: Vec<f64> = elements
                .iter()
                .filter(|&&(e, i, j)| {
                    let (a, b) = (e / p.cols, e % p.cols);
                    (a == 0 || a + 1 == p.rows || b == 0 || b + 1 == p.cols) && has(e, i, j)
                })
                .map(|&(e, i, j)| target.r(i, j) - p.radii[e])
                .collect();
            if ring.is_empty() {
                return Err(OpError::Incompatible { reason: "automatic radial offset: no sample of the mask's border ring has data in both the target and the patch".into() });
            }
            ring.iter().sum::<f64>() / ring.len() as f64
        }
    };
    let weights = mask.weights();
    let max_range = target.meta.max_range;
    let mut out = target.clone();
    let mut rgb = target.rgb().map(<[[u8; 3]]>::to_vec);
    let (radii, status) = out.samples_mut();
    for &(e, i, j) in &elements {
        let aw = a * weights[e];
        if aw == 0.0 || !has(e, i, j) {
            continue;
        }
        let k = lt.index(i, j);
        let donor_r = p.radii[e] + offset;
        let new = if aw == 1.0 { donor_r } else { (1.0 - aw) * radii[k] + aw * donor_r };
        if !(new > 0.0 && new <= max_range) {
            return Err(OpError::Parameter {
                name: "radial offset",
                value: offset,
                range: format!("values that keep sample ({i}, {j}) in (0, {}] {}: the blend gives {}", Num(max_range), target.meta.units, Num(new)),
            });
        }
        radii[k] = new;
        if aw == 1.0 {
            status[k] = p.status[e];
        }
        if let (Some(c), Some(pc)) = (rgb.as_mut(), p.rgb.as_ref()) {
            c[k] = std::array::from_fn(|q| ((1.0 - aw) * c[k][q] as f64 + aw * pc[e][q] as f64).round() as u8);
        }
    }
    if let Some(c) = rgb {
        out = out.with_rgb(target.rows(), target.cols(), c)?;
    }
    out.placement()?;
    Ok(out)
}

/// `src` evaluated at every sample of `onto`'s grid (bilinear in `(θ, z)`, exact where samples
/// coincide within `grid_tolerance` steps): a scan with `onto`'s shape and placement, `src`'s
/// statuses (void where `src` has no data or does not reach) and colour.
pub fn resample_onto(src: &Scan, onto: &Scan, grid_tolerance: f64) -> Result<Scan, OpError> {
    check_tolerance(grid_tolerance)?;
    same_units(onto, src, "the grid", "the scan to resample")?;
    let lo = Lattice::of(onto)?;
    let values = sample_onto(src, &lo, grid_tolerance)?;
    let radii = values.iter().map(|v| v.map_or(f64::NAN, |v| v.r)).collect();
    let mut out = Scan::new(lo.rows, lo.cols, radii, onto.meta.clone())?;
    out.set_status(values.iter().map(|v| v.map_or(SampleStatus::Void, |v| v.status)).collect());
    if src.rgb().is_some() {
        out = out.with_rgb(lo.rows, lo.cols, values.iter().map(|v| v.and_then(|v| v.rgb).unwrap_or([0; 3])).collect())?;
    }
    out.placement()?;
    Ok(out)
}

fn sample_onto(src: &Scan, onto: &Lattice, tol: f64) -> Result<Vec<Option<Value>>, OpError> {
    let sampler = Sampler { scan: src, lat: Lattice::of(src)?, tol, window: None };
    Ok((0..onto.rows).flat_map(|i| (0..onto.cols).map(move |j| (i, j))).map(|(i, j)| sampler.at(onto.theta_deg(i, j), onto.z(i))).collect())
}

/// Options of [`fuse`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FuseOptions {
    /// Confidence in scan `a`, `> 0`. Default 1.
    pub confidence_a: f64,
    /// Confidence in scan `b`, `> 0`. Default 1 (two scans of one scanner count alike).
    pub confidence_b: f64,
    /// Weight of a [`SampleStatus::Replaced`] sample, `(0, 1]`. Default 0.5: an estimate from
    /// measured neighbours, weaker than a measurement.
    pub replaced_weight: f64,
    /// Weight of a [`SampleStatus::Filled`] sample, `(0, 1]`. Default 0.25: a hole fill is the
    /// weakest estimate, so a measurement of the other scan wins four to one.
    pub filled_weight: f64,
    /// σ, in samples of `a`'s grid, of the Gaussian that convolves each scan's coverage into its
    /// feather, `≥ 0` (0: no feather). Default 2: the blend ramps over about four samples where
    /// a coverage ends, enough to hide the seam, little enough to keep detail.
    pub feather_sigma: f64,
    /// Fraction of a step within which positions count as samples. Default 1e-9 (see
    /// [`GraftOptions::grid_tolerance`]).
    pub grid_tolerance: f64,
}

impl Default for FuseOptions {
    fn default() -> Self {
        FuseOptions { confidence_a: 1.0, confidence_b: 1.0, replaced_weight: 0.5, filled_weight: 0.25, feather_sigma: 2.0, grid_tolerance: 1e-9 }
    }
}

/// The Gaussian's reach in σ: beyond 3σ its taps are below 1.2 % of the centre's.
const TRUNCATE_SIGMAS: f64 = 3.0;

impl FuseOptions {
    fn check(&self) -> Result<(), OpError> {
        for (name, v) in [("confidence of a", self.confidence_a), ("confidence of b", self.confidence_b)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(OpError::Parameter { name, value: v, range: "(0, ∞)".into() });
            }
        }
        for (name, v) in [("replaced weight", self.replaced_weight), ("filled weight", self.filled_weight)] {
            if !(v > 0.0 && v <= 1.0) {
                return Err(OpError::Parameter { name, value: v, range: "(0, 1]".into() });
            }
        }
        if !(self.feather_sigma.is_finite() && self.feather_sigma >= 0.0) {
            return Err(OpError::Parameter { name: "feather sigma", value: self.feather_sigma, range: "[0, ∞) samples".into() });
        }
        check_tolerance(self.grid_tolerance)
    }

    fn quality(&self, s: SampleStatus) -> f64 {
        match s {
            SampleStatus::Valid => 1.0,
            SampleStatus::Replaced => self.replaced_weight,
            SampleStatus::Filled => self.filled_weight,
            SampleStatus::Void => 0.0,
        }
    }
}

/// What [`fuse`] did, sample by sample of `a`'s grid.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FuseStats {
    /// Samples of the result.
    pub samples: usize,
    /// Whether `b`'s steps differ from `a`'s (then `b` was resampled).
    pub resampled: bool,
    /// Samples where `b`'s value was interpolated rather than read off one of its samples.
    pub interpolated: usize,
    /// Samples taken from `a` alone (`b` void there, outside, or feathered to zero weight).
    pub from_a: usize,
    /// Samples taken from `b` alone.
    pub from_b: usize,
    /// Samples blended from both.
    pub blended: usize,
    /// Samples where neither has data.
    pub void: usize,
    /// Samples where both have data.
    pub both: usize,
    /// Largest `|r_a − r_b|` where both have data (how far the scans disagree).
    pub max_difference: Option<f64>,
    /// Mean `|r_a − r_b|` where both have data.
    pub mean_difference: Option<f64>,
}

/// Normalized Gaussian convolution of `field` on `lat`'s grid (index space; columns wrap on a
/// full turn, rows and sector columns are cut and the kernel renormalized, so a grid's border is
/// no coverage end).
fn smooth(lat: &Lattice, field: &[f64], sigma: f64) -> Vec<f64> {
    if sigma == 0.0 {
        return field.to_vec();
    }
    let h = (TRUNCATE_SIGMAS * sigma).ceil() as isize;
    let taps: Vec<f64> = (-h..=h).map(|d| (-(d * d) as f64 / (2.0 * sigma * sigma)).exp()).collect();
    // Separable: along the rows' axis (heights), then round the columns.
    let along = blur_1d(lat, field, &taps, h, |i, j, d| lat.row(i, d).map(|i2| lat.index(i2, j)));
    blur_1d(lat, &along, &taps, h, |i, j, d| lat.col(j, d).map(|j2| lat.index(i, j2)))
}

/// One pass of [`smooth`]: `taps` at offsets `-h..=h`, `neighbour(i, j, d)` the index of the
/// sample `d` steps away along the pass's axis (`None` beyond the grid: its tap is dropped and
/// the rest renormalized).
fn blur_1d(lat: &Lattice, src: &[f64], taps: &[f64], h: isize, neighbour: impl Fn(usize, usize, isize) -> Option<usize>) -> Vec<f64> {
    let mut out = vec![0.0; src.len()];
    for i in 0..lat.rows {
        for j in 0..lat.cols {
            let (mut s, mut n) = (0.0, 0.0);
            for (t, d) in taps.iter().zip(-h..=h) {
                if let Some(k) = neighbour(i, j, d) {
                    s += t * src[k];
                    n += t;
                }
            }
            out[lat.index(i, j)] = s / n;
        }
    }
    out
}

/// The feather of a coverage mask: its convolution remapped from `[½, 1]` to `[0, 1]`, so it
/// is 1 deep inside the coverage and falls to about 0 on its last samples.
fn feather(lat: &Lattice, covered: &[bool], sigma: f64) -> Vec<f64> {
    let field: Vec<f64> = covered.iter().map(|&c| if c { 1.0 } else { 0.0 }).collect();
    smooth(lat, &field, sigma).into_iter().map(|g| (2.0 * g - 1.0).clamp(0.0, 1.0)).collect()
}

/// Checks that two scans describe one object on compatible grids: same units, closure,
/// sampling and (when both record it) mode, and overlapping height and angle ranges.
fn compatible(a: &Scan, b: &Scan, la: &Lattice, lb: &Lattice) -> Result<(), OpError> {
    let no = |reason: String| Err(OpError::Incompatible { reason });
    same_units(a, b, "scan a", "scan b")?;
    if la.full_turn != lb.full_turn {
        let name = |l: &Lattice| if l.full_turn { "a full turn" } else { "a sector" };
        return no(format!("scan a is {} and scan b {}", name(la), name(lb)));
    }
    if la.interlaced != lb.interlaced {
        let name = |l: &Lattice| if l.interlaced { "interlaced" } else { "sequential" };
        return no(format!("scan a is {} and scan b {}", name(la), name(lb)));
    }
    if let (Some(ma), Some(mb)) = (a.meta.mode, b.meta.mode) {
        if ma != mb {
            return no(format!("scan a was taken in {} mode and scan b in {} mode", ma.name(), mb.name()));
        }
    }
    let (za, zb) = ((la.z(0), la.z(la.rows - 1)), (lb.z(0), lb.z(lb.rows - 1)));
    if za.0.max(zb.0) > za.1.min(zb.1) {
        return no(format!("heights {}..{} and {}..{} do not overlap", Num(za.0), Num(za.1), Num(zb.0), Num(zb.1)));
    }
    if !la.full_turn {
        let span = |l: &Lattice| (l.cols as f64 - 1.0 + if l.interlaced { 0.5 } else { 0.0 }) * l.theta_step_deg;
        let d = (lb.theta0_deg - la.theta0_deg).rem_euclid(360.0);
        if d > span(la) && d + span(lb) < 360.0 {
            return no(format!("sectors from {}° over {}° and from {}° over {}° do not overlap", Num(la.theta0_deg), Num(span(la)), Num(lb.theta0_deg), Num(span(lb))));
        }
    }
    Ok(())
}

/// Fuses two scans of one object onto `a`'s grid (see the module doc). The result's status is
/// the most confident status that contributed (Valid over Replaced over Filled) and Void where
/// neither has data; colour is blended like the radii, or taken from whichever scan has it.
pub fn fuse(a: &Scan, b: &Scan, opts: &FuseOptions) -> Result<(Scan, FuseStats), OpError> {
    opts.check()?;
    let (la, lb) = (Lattice::of(a)?, Lattice::of(b)?);
    compatible(a, b, &la, &lb)?;
    let tol = opts.grid_tolerance;
    let vb = sample_onto(b, &la, tol)?;
    let va: Vec<Option<Value>> =
        (0..la.len()).map(|k| (a.status()[k] != SampleStatus::Void).then(|| Value { r: a.radii()[k], status: a.status()[k], rgb: a.rgb().map(|c| c[k]), node: true })).collect();
    let fa = feather(&la, &va.iter().map(Option::is_some).collect::<Vec<_>>(), opts.feather_sigma);
    let fb = feather(&la, &vb.iter().map(Option::is_some).collect::<Vec<_>>(), opts.feather_sigma);
    let mut stats = FuseStats {
        samples: la.len(),
        resampled: !(same_step(lb.z_step, la.z_step, tol) && same_step(lb.theta_step_deg, la.theta_step_deg, tol)),
        interpolated: vb.iter().flatten().filter(|v| !v.node).count(),
        from_a: 0,
        from_b: 0,
        blended: 0,
        void: 0,
        both: 0,
        max_difference: None,
        mean_difference: None,
    };
    let mut radii = a.radii().to_vec();
    let mut status = a.status().to_vec();
    let colour = a.rgb().is_some() || b.rgb().is_some();
    let mut rgb = vec![[0u8; 3]; la.len()];
    let (mut diff_sum, mut diff_max) = (0.0, 0.0f64);
    for k in 0..la.len() {
        let (t, x, y) = match (va[k], vb[k]) {
            (None, None) => {
                stats.void += 1;
                status[k] = SampleStatus::Void;
                rgb[k] = a.rgb().map_or([0; 3], |c| c[k]);
                continue;
            }
            (Some(x), None) => (0.0, x, x),
            (None, Some(y)) => (1.0, y, y),
            (Some(x), Some(y)) => {
                stats.both += 1;
                let d = (x.r - y.r).abs();
                diff_sum += d;
                diff_max = diff_max.max(d);
                let (mut wa, mut wb) = (opts.confidence_a * opts.quality(x.status) * fa[k], opts.confidence_b * opts.quality(y.status) * fb[k]);
                if wa + wb == 0.0 {
                    // Both feathered away (isolated samples of each): their plain weights.
                    (wa, wb) = (opts.confidence_a * opts.quality(x.status), opts.confidence_b * opts.quality(y.status));
                }
                (wb / (wa + wb), x, y)
            }
        };
        let v = if t == 0.0 {
            stats.from_a += 1;
            x
        } else if t == 1.0 {
            stats.from_b += 1;
            y
        } else {
            stats.blended += 1;
            let mut m = mix(x, y, t);
            m.r = x.r + t * (y.r - x.r);
            m.status = if rank(x.status) >= rank(y.status) { x.status } else { y.status };
            m
        };
        radii[k] = v.r;
        status[k] = v.status;
        rgb[k] = v.rgb.unwrap_or([0; 3]);
    }
    if stats.both > 0 {
        stats.max_difference = Some(diff_max);
        stats.mean_difference = Some(diff_sum / stats.both as f64);
    }
    let mut out = a.clone();
    {
        let (r, s) = out.samples_mut();
        r.copy_from_slice(&radii);
        s.copy_from_slice(&status);
    }
    if colour {
        out = out.with_rgb(la.rows, la.cols, rgb)?;
    }
    out.placement()?;
    Ok((out, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_parse_and_wrap() {
        let w: Window = "2:5,250:10".parse().unwrap();
        assert_eq!(w, Window { i0: 2, i1: 5, j0: 250, j1: 10 });
        assert_eq!((w.rows(), w.cols(256)), (3, 16));
        assert!(w.has_col(255) && w.has_col(0) && w.has_col(9) && !w.has_col(10) && !w.has_col(249));
        assert_eq!(w.to_string(), "2:5,250:10");
        for bad in ["2:5", "2-5,1:3", "a:5,1:3", "2:5,1"] {
            assert!(matches!(bad.parse::<Window>(), Err(OpError::Spec { .. })), "{bad}");
        }
    }

    #[test]
    fn snapping_and_status_order() {
        assert_eq!(snap(3.0000000001, 1e-9), 3.0);
        assert_eq!(snap(3.1, 1e-9), 3.1);
        let v = |status| Value { r: 1.0, status, rgb: None, node: true };
        assert_eq!(mix(v(SampleStatus::Valid), v(SampleStatus::Filled), 0.5).status, SampleStatus::Filled);
        assert_eq!(mix(v(SampleStatus::Replaced), v(SampleStatus::Valid), 0.5).status, SampleStatus::Replaced);
    }
}
