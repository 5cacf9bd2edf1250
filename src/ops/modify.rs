//! Located shape modification (Doi & Sato, Figs. 9 and 10): an operator matrix of `R × C`
//! weights centred at a target scales the radii under it (`r·(1 + a·w)`, the paper's "20 % of
//! the radial distance around the top of the nose is expanded") or displaces them
//! (`r + a·w`, in the scan's units). This module owns the operator profiles, the spec syntax
//! `PROFILE:RxC:AMOUNT[mm]`, the targets and the support of an operator on a grid.
//!
//! **Geometry of the support.** An operator is a rectangle `R` rows (height steps) by `C`
//! columns (angle steps) on the grid, centred at the target, with normalized coordinates
//! `u = 2·Δrow / R` along the axis and `v = 2·Δcol / C` round it, so the rectangle's edges are
//! `|u| = 1` and `|v| = 1`, half a step beyond its outermost samples. Its samples are those
//! strictly inside; every profile is zero on the edge, so the change joins the untouched surface
//! without a step. A sample outside the support is not written at all (bit-identical).
//!
//! - At sample `(I, J)` the sample is matrix element `(⌊R/2⌋, ⌊C/2⌋)`, as for an image kernel's
//!   anchor: odd sizes centre on it, even sizes put the rectangle's middle half a step before it
//!   on each axis, and the operator covers exactly `R × C` samples of a sequential grid.
//! - At a position `(θ, z)` the rectangle's middle is the position itself (the operator is a
//!   function of `(θ, z)`, so it need not fall on a sample).
//! - On a full turn the support wraps across the seam; `C` must not exceed the column count
//!   (a wider operator would meet itself). At sector ends and the first and last rows it is cut.
//! - Interlaced grids: each sample's weight is the profile at its true offset, so the odd
//!   rows, half an angle step further round, take the profile between the matrix columns.
//!
//! The face listing depends on the grid only: this operator moves vertices along their radial
//! lines, keeps every status (void samples are untouched: they have no radius to scale) and
//! carries colour and metadata unchanged.

use super::{Lattice, OpError};
use crate::scan::{Num, SampleStatus, Scan};
use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

/// Weight distribution of an operator over its rectangle, in the normalized coordinates
/// `u` (along the axis) and `v` (round it) of the module doc, `|u|, |v| < 1` inside. Every
/// profile is zero on and beyond the rectangle's edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Profile {
    /// `sine` (or `sine+`): the paper's positive operator (Fig. 10, left), a half sine period
    /// in each direction: `w = cos(πu/2)·cos(πv/2)`, peak 1 at the centre, separable, so its
    /// level lines are rounded rectangles.
    SinePositive,
    /// `sine-`: the paper's negative operator (Fig. 10, right), `w = −cos(πu/2)·cos(πv/2)`.
    /// A positive amount dents the surface (the same as `sine` with the amount negated; both
    /// are kept because the paper names both).
    SineNegative,
    /// `gauss` or `gauss=S`: an elliptic Gaussian of `ρ = √(u² + v²)` shifted to reach zero
    /// on the inscribed ellipse `ρ = 1`: `w = (e^(−ρ²/2S²) − e^(−1/2S²)) / (1 − e^(−1/2S²))`,
    /// zero for `ρ ≥ 1`. `S` is σ as a fraction of the half-size, default 1/3 (the usual 3σ
    /// truncation; the shift removes the 1.1 % step a truncated Gaussian would leave).
    Gauss {
        /// σ as a fraction of the half-size (`> 0`).
        sigma: f64,
    },
    /// `cos` (or `raised-cos`): an elliptic raised cosine, `w = (1 + cos πρ)/2` for `ρ < 1`:
    /// zero with zero slope on the ellipse, the smoothest join of the built-in profiles.
    RaisedCosine,
    /// `flat` or `flat=E`: a flat top with a soft edge (a separable Tukey window),
    /// `w = t(|u|)·t(|v|)` with `t(s) = 1` for `s ≤ 1 − E` and `t(s) = (1 + cos(π(s − 1 + E)/E))/2`
    /// beyond: full weight over a rectangular core, a raised-cosine feather over the outer
    /// fraction `E` of each half-size (default 0.25; `E = 1` is a Hann window). A graft's blend
    /// mask is usually this.
    FlatTop {
        /// Feathered fraction of each half-size, `(0, 1]`.
        edge: f64,
    },
}

/// Default σ of [`Profile::Gauss`] as a fraction of the half-size: 1/3, the usual 3σ truncation.
pub const GAUSS_SIGMA: f64 = 1.0 / 3.0;
/// Above this `k = 1/(2S²)` the Gaussian's shift `e^(−k)` is negligible (below 1e-304) and
/// `e^k` would overflow: the plain Gaussian is used.
const GAUSS_PLAIN_K: f64 = 700.0;
/// Default feathered fraction of [`Profile::FlatTop`]: 0.25, a core of three quarters of each
/// half-size, wide enough for a feature and a feather several samples wide on usual sizes.
pub const FLAT_EDGE: f64 = 0.25;

impl Profile {
    /// The weight at normalized coordinates `(u, v)`; 0 on and outside the rectangle.
    pub fn eval(&self, u: f64, v: f64) -> f64 {
        let (u, v) = (u.abs(), v.abs());
        if !(u < 1.0 && v < 1.0) {
            return 0.0;
        }
        let lobe = |s: f64| (0.5 * PI * s).cos();
        match *self {
            Profile::SinePositive => lobe(u) * lobe(v),
            Profile::SineNegative => -(lobe(u) * lobe(v)),
            Profile::Gauss { sigma } => {
                let rho2 = u * u + v * v;
                if rho2 >= 1.0 {
                    return 0.0;
                }
                let k = 0.5 / (sigma * sigma);
                if k > GAUSS_PLAIN_K {
                    // The shift e^(−k) is below 1e-304 of the peak: the plain Gaussian.
                    (-k * rho2).exp()
                } else {
                    // The formula divided through by e^(−k): exactly 1 at the centre and free
                    // of cancellation for wide σ.
                    (k * (1.0 - rho2)).exp_m1() / k.exp_m1()
                }
            }
            Profile::RaisedCosine => {
                let rho = (u * u + v * v).sqrt();
                if rho >= 1.0 {
                    0.0
                } else {
                    0.5 * (1.0 + (PI * rho).cos())
                }
            }
            Profile::FlatTop { edge } => {
                let t = |s: f64| if s <= 1.0 - edge { 1.0 } else { 0.5 * (1.0 + (PI * (s - (1.0 - edge)) / edge).cos()) };
                t(u) * t(v)
            }
        }
    }

    /// The least and the largest weight the profile takes (`[-1, 0]` for [`Profile::SineNegative`],
    /// `[0, 1]` for the others), which bound what an amount can do to a radius.
    pub fn range(&self) -> (f64, f64) {
        match self {
            Profile::SineNegative => (-1.0, 0.0),
            _ => (0.0, 1.0),
        }
    }

    fn check(&self, spec: &str) -> Result<(), OpError> {
        match *self {
            Profile::Gauss { sigma } if !(sigma.is_finite() && sigma > 0.0) => Err(OpError::Parameter { name: "gauss sigma", value: sigma, range: "(0, ∞) as a fraction of the half-size".into() }),
            Profile::FlatTop { edge } if !(edge > 0.0 && edge <= 1.0) => {
                Err(OpError::Parameter { name: "flat-top edge", value: edge, range: format!("(0, 1] as a fraction of the half-size (in '{spec}')") })
            }
            _ => Ok(()),
        }
    }
}

impl fmt::Display for Profile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Profile::SinePositive => write!(f, "sine"),
            Profile::SineNegative => write!(f, "sine-"),
            Profile::Gauss { sigma } if sigma == GAUSS_SIGMA => write!(f, "gauss"),
            Profile::Gauss { sigma } => write!(f, "gauss={sigma}"),
            Profile::RaisedCosine => write!(f, "cos"),
            Profile::FlatTop { edge } if edge == FLAT_EDGE => write!(f, "flat"),
            Profile::FlatTop { edge } => write!(f, "flat={edge}"),
        }
    }
}

impl FromStr for Profile {
    type Err = OpError;
    /// `sine`, `sine+`, `sine-`, `gauss[=S]`, `cos`, `raised-cos`, `flat[=E]`.
    fn from_str(s: &str) -> Result<Self, OpError> {
        let s = s.trim();
        let (name, param) = match s.split_once('=') {
            Some((n, p)) => (n.trim(), Some(p.trim())),
            None => (s, None),
        };
        let bad = |reason: String| OpError::Spec { spec: s.to_string(), reason };
        let number = |p: &str| p.parse::<f64>().map_err(|_| bad(format!("profile parameter '{p}' is not a number")));
        let profile = match (name, param) {
            ("sine" | "sine+", None) => Profile::SinePositive,
            ("sine-", None) => Profile::SineNegative,
            ("gauss", None) => Profile::Gauss { sigma: GAUSS_SIGMA },
            ("gauss", Some(p)) => Profile::Gauss { sigma: number(p)? },
            ("cos" | "raised-cos", None) => Profile::RaisedCosine,
            ("flat", None) => Profile::FlatTop { edge: FLAT_EDGE },
            ("flat", Some(p)) => Profile::FlatTop { edge: number(p)? },
            ("sine" | "sine+" | "sine-" | "cos" | "raised-cos", Some(_)) => return Err(bad(format!("profile '{name}' takes no parameter"))),
            _ => return Err(bad(format!("unknown profile '{name}' (expected sine, sine-, gauss[=S], cos, flat[=E])"))),
        };
        profile.check(s)?;
        Ok(profile)
    }
}

/// What an operator's weight `w` does to a radius `r`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Amount {
    /// `r·(1 + a·w)`: `0.2` (or `+20%`) enlarges the radial distance by 20 % at full weight.
    Relative(f64),
    /// `r + a·w`, in the scan's units (`0.5mm`).
    Additive(f64),
}

impl Amount {
    /// The number `a`.
    pub fn value(&self) -> f64 {
        match *self {
            Amount::Relative(a) | Amount::Additive(a) => a,
        }
    }
}

impl fmt::Display for Amount {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Amount::Relative(a) => write!(f, "{a:+}"),
            Amount::Additive(a) => write!(f, "{a:+}mm"),
        }
    }
}

impl FromStr for Amount {
    type Err = OpError;
    /// `+0.2`, `-0.1`, `20%` (relative), `1.5mm` (additive, the scan's units whatever they are).
    fn from_str(s: &str) -> Result<Self, OpError> {
        let s = s.trim();
        let bad = || OpError::Spec { spec: s.to_string(), reason: format!("amount '{s}' is not a number, a percentage or a length in mm") };
        let (text, make, scale): (&str, fn(f64) -> Amount, f64) = if let Some(t) = s.strip_suffix("mm") {
            (t, Amount::Additive, 1.0)
        } else if let Some(t) = s.strip_suffix('%') {
            (t, Amount::Relative, 0.01)
        } else {
            (s, Amount::Relative, 1.0)
        };
        let a = text.trim().parse::<f64>().map_err(|_| bad())? * scale;
        if !a.is_finite() {
            return Err(OpError::Parameter { name: "amount", value: a, range: "finite numbers".into() });
        }
        Ok(make(a))
    }
}

/// An operator: profile, size and amount (`sine:16x16:+0.2`, `flat=0.3:41x31:1`, `gauss:9x9:-0.5mm`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModifySpec {
    /// Weight distribution.
    pub profile: Profile,
    /// Rows (height steps) of the operator matrix, `≥ 1`.
    pub rows: usize,
    /// Columns (angle steps), `≥ 1`; at most the column count on a full turn.
    pub cols: usize,
    /// What the weights do to the radii.
    pub amount: Amount,
}

impl ModifySpec {
    /// The `rows × cols` operator matrix, row-major: element `(a, b)` is the profile at
    /// `u = (2a + 1 − R)/R`, `v = (2b + 1 − C)/C`, the centres of the rectangle's cells, so the
    /// matrix is symmetric and its middle is the rectangle's centre (an element for odd sizes,
    /// between the two middle elements for even ones). Applied at sample `(I, J)`, element
    /// `(a, b)` weighs sample `(I + a − ⌊R/2⌋, J + b − ⌊C/2⌋)` of a sequential grid. Allocates
    /// `rows·cols` values.
    pub fn weights(&self) -> Vec<f64> {
        let (rh, ch) = ((self.rows as f64 - 1.0) / 2.0, (self.cols as f64 - 1.0) / 2.0);
        (0..self.rows).flat_map(|a| (0..self.cols).map(move |b| self.weight_at(a as f64 - rh, b as f64 - ch))).collect()
    }

    /// The weight at `x` rows and `y` columns from the rectangle's middle.
    fn weight_at(&self, x: f64, y: f64) -> f64 {
        self.profile.eval(2.0 * x / self.rows as f64, 2.0 * y / self.cols as f64)
    }

    /// Checks the parameters: sizes `≥ 1`, the profile's own parameter, a finite amount, and a
    /// relative amount that keeps every factor `1 + a·w` positive over the profile's range
    /// (a radius cannot be scaled through the axis; an out-of-range amount is refused rather
    /// than clamped, since a clamped edit would not be the one asked for).
    pub fn check(&self) -> Result<(), OpError> {
        let spec = self.to_string();
        self.profile.check(&spec)?;
        if self.rows == 0 {
            return Err(OpError::Parameter { name: "operator rows", value: 0.0, range: "1 or more".into() });
        }
        if self.cols == 0 {
            return Err(OpError::Parameter { name: "operator columns", value: 0.0, range: "1 or more".into() });
        }
        let a = self.amount.value();
        if !a.is_finite() {
            return Err(OpError::Parameter { name: "amount", value: a, range: "finite numbers".into() });
        }
        if let Amount::Relative(a) = self.amount {
            let (lo, hi) = self.profile.range();
            if 1.0 + (a * lo).min(a * hi) <= 0.0 {
                let range = if lo < 0.0 { "(-∞, 1) for a negative profile" } else { "(-1, ∞) for a non-negative profile" };
                return Err(OpError::Parameter { name: "relative amount", value: a, range: format!("{range}: the factor 1 + a·w must stay positive") });
            }
        }
        Ok(())
    }
}

impl fmt::Display for ModifySpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}x{}:{}", self.profile, self.rows, self.cols, self.amount)
    }
}

impl FromStr for ModifySpec {
    type Err = OpError;
    /// `PROFILE:RxC:AMOUNT` (see [`Profile`] and [`Amount`]).
    fn from_str(s: &str) -> Result<Self, OpError> {
        let bad = |reason: String| OpError::Spec { spec: s.to_string(), reason };
        let parts: Vec<&str> = s.trim().split(':').collect();
        let [profile, size, amount] = parts[..] else {
            return Err(bad(format!("expected PROFILE:RxC:AMOUNT (e.g. sine:16x16:+0.2), got {} part(s)", parts.len())));
        };
        let profile: Profile = profile.parse().map_err(|e| match e {
            OpError::Spec { reason, .. } => bad(reason),
            other => other,
        })?;
        let (r, c) = size.trim().split_once(['x', 'X', '×']).ok_or_else(|| bad(format!("size '{size}' is not ROWSxCOLS")))?;
        let dim = |t: &str| t.trim().parse::<usize>().map_err(|_| bad(format!("size '{size}': '{t}' is not a whole number")));
        let (rows, cols) = (dim(r)?, dim(c)?);
        let amount: Amount = amount.parse().map_err(|e| match e {
            OpError::Spec { reason, .. } => bad(reason),
            other => other,
        })?;
        let spec = ModifySpec { profile, rows, cols, amount };
        spec.check()?;
        Ok(spec)
    }
}

/// Where an operator is centred.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    /// Sample `(i, j)`: row `i`, column `j` (`--at I,J`).
    Sample {
        /// Row.
        i: usize,
        /// Column.
        j: usize,
    },
    /// Angle in degrees (any turn) and height in the scan's units (`--at-pos THETA,Z`).
    Position {
        /// Angle, degrees.
        theta_deg: f64,
        /// Height.
        z: f64,
    },
}

impl Target {
    /// Parses `I,J` (the CLI's `--at`).
    pub fn sample_from_str(s: &str) -> Result<Target, OpError> {
        let bad = |reason: &str| OpError::Spec { spec: s.to_string(), reason: reason.to_string() };
        let (i, j) = s.split_once(',').ok_or_else(|| bad("a sample target is ROW,COLUMN"))?;
        let n = |t: &str| t.trim().parse::<usize>().map_err(|_| bad(&format!("'{}' is not a row or column index", t.trim())));
        Ok(Target::Sample { i: n(i)?, j: n(j)? })
    }

    /// Parses `THETA_DEG,Z` (the CLI's `--at-pos`).
    pub fn position_from_str(s: &str) -> Result<Target, OpError> {
        let bad = |reason: &str| OpError::Spec { spec: s.to_string(), reason: reason.to_string() };
        let (t, z) = s.split_once(',').ok_or_else(|| bad("a position target is THETA_DEG,Z"))?;
        let n = |x: &str| match x.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(bad(&format!("'{}' is not a finite number", x.trim()))),
        };
        Ok(Target::Position { theta_deg: n(t)?, z: n(z)? })
    }

    /// The sample the target names, or nearest to it; [`OpError::Target`] off the grid.
    pub fn sample(&self, lat: &Lattice) -> Result<(usize, usize), OpError> {
        let off = || OpError::Target { what: self.to_string(), rows: lat.rows, cols: lat.cols };
        match *self {
            Target::Sample { i, j } if i < lat.rows && j < lat.cols => Ok((i, j)),
            Target::Sample { .. } => Err(off()),
            Target::Position { theta_deg, z } => lat.nearest(theta_deg, z).ok_or_else(off),
        }
    }

    /// The rectangle's middle for an `rows × cols` operator, as fractional `(row, column)`
    /// coordinates in which sample `(i, j)` sits at `(i, j + shift(i))`.
    pub(crate) fn centre(&self, lat: &Lattice, rows: usize, cols: usize) -> Result<(f64, f64), OpError> {
        let (i, j) = self.sample(lat)?;
        match *self {
            Target::Sample { .. } => {
                // Element (⌊R/2⌋, ⌊C/2⌋) on the sample: the middle is ⌊R/2⌋ − (R−1)/2 steps before it.
                let before = |n: usize| (n / 2) as f64 - (n as f64 - 1.0) / 2.0;
                Ok((i as f64 - before(rows), j as f64 + lat.shift(i) - before(cols)))
            }
            Target::Position { theta_deg, z } => {
                let ci = (z - lat.z0) / lat.z_step;
                let rel = (theta_deg - lat.theta0_deg).rem_euclid(360.0) / lat.theta_step_deg;
                // On a sector, the representative of the angle nearer to the sector's middle.
                let turn = 360.0 / lat.theta_step_deg;
                let cj = if !lat.full_turn && rel - (lat.cols as f64 - 1.0) / 2.0 > turn / 2.0 { rel - turn } else { rel };
                Ok((ci, cj))
            }
        }
    }
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Target::Sample { i, j } => write!(f, "sample ({i}, {j})"),
            Target::Position { theta_deg, z } => write!(f, "position θ = {}°, z = {}", Num(theta_deg), Num(z)),
        }
    }
}

/// One sample under an operator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupportSample {
    /// Row.
    pub i: usize,
    /// Column.
    pub j: usize,
    /// Normalized coordinate along the axis, `(-1, 1)`.
    pub u: f64,
    /// Normalized coordinate round the axis, `(-1, 1)`.
    pub v: f64,
    /// The profile's weight there.
    pub weight: f64,
}

/// The samples under `spec`'s rectangle centred at `at`, with their weights (void samples
/// included: the caller decides what to do with them), row by row.
pub fn support(scan: &Scan, spec: &ModifySpec, at: Target) -> Result<Vec<SupportSample>, OpError> {
    spec.check()?;
    let lat = Lattice::of(scan)?;
    if lat.full_turn && spec.cols > lat.cols {
        return Err(OpError::Parameter {
            name: "operator columns",
            value: spec.cols as f64,
            range: format!("1..={} (a wider operator would overlap itself across the seam of this full turn)", lat.cols),
        });
    }
    let (ci, cj) = at.centre(&lat, spec.rows, spec.cols)?;
    let (hr, hc) = (spec.rows as f64 / 2.0, spec.cols as f64 / 2.0);
    let last_row = lat.rows as f64 - 1.0;
    let (i_lo, i_hi) = ((ci - hr).floor().max(0.0), (ci + hr).ceil().min(last_row));
    let mut out = Vec::new();
    if i_lo > i_hi {
        return Ok(out);
    }
    for i in i_lo as usize..=i_hi as usize {
        let x = i as f64 - ci;
        if x.abs() >= hr {
            continue;
        }
        let s = lat.shift(i);
        let (mut j_lo, mut j_hi) = ((cj - s - hc).floor(), (cj - s + hc).ceil());
        if !lat.full_turn {
            (j_lo, j_hi) = (j_lo.max(0.0), j_hi.min(lat.cols as f64 - 1.0));
        }
        if j_lo > j_hi {
            continue;
        }
        for jj in j_lo as i64..=j_hi as i64 {
            let y = jj as f64 + s - cj;
            if y.abs() >= hc {
                continue;
            }
            let j = jj.rem_euclid(lat.cols as i64) as usize;
            let weight = spec.weight_at(x, y);
            out.push(SupportSample { i, j, u: 2.0 * x / spec.rows as f64, v: 2.0 * y / spec.cols as f64, weight });
        }
    }
    Ok(out)
}

/// Applies `spec` centred at `at`: every non-void sample of the support gets
/// `r·(1 + a·w)` or `r + a·w`; everything else is copied unchanged. An amount that would take
/// a sample to `r ≤ 0` or beyond the sensor range (`meta.max_range`, where a reader would call
/// it a void) is refused with the sample named.
pub fn modify(scan: &Scan, spec: &ModifySpec, at: Target) -> Result<Scan, OpError> {
    let support = support(scan, spec, at)?;
    let mut out = scan.clone();
    let (cols, max_range) = (scan.cols(), scan.meta.max_range);
    let (radii, status) = out.samples_mut();
    for s in support {
        let k = s.i * cols + s.j;
        if status[k] == SampleStatus::Void || s.weight == 0.0 {
            continue;
        }
        let r = radii[k];
        let new = match spec.amount {
            Amount::Relative(a) => r * (1.0 + a * s.weight),
            Amount::Additive(a) => r + a * s.weight,
        };
        if !(new > 0.0 && new <= max_range) {
            return Err(OpError::Parameter {
                name: "amount",
                value: spec.amount.value(),
                range: format!(
                    "values that keep sample ({}, {}) in (0, {}] {}: r = {}, w = {} gives {}",
                    s.i,
                    s.j,
                    Num(max_range),
                    scan.meta.units,
                    Num(r),
                    Num(s.weight),
                    Num(new)
                ),
            });
        }
        radii[k] = new;
    }
    out.placement()?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_and_print_back() {
        for s in ["sine:16x16:+0.2", "sine-:3x5:+0.1", "gauss:9x9:-0.5mm", "gauss=0.5:9x7:+1mm", "cos:4x4:+0.05", "flat:8x8:+1", "flat=0.4:8x6:+0.5"] {
            let spec: ModifySpec = s.parse().unwrap();
            assert_eq!(spec.to_string(), s);
        }
        let p: ModifySpec = "raised-cos:2X3:20%".parse().unwrap();
        assert_eq!(p, ModifySpec { profile: Profile::RaisedCosine, rows: 2, cols: 3, amount: Amount::Relative(0.2) });
    }

    #[test]
    fn gaussians_stay_finite_and_exact_at_the_centre_for_any_sigma() {
        for sigma in [1e-3, 0.02, 0.0267, 1.0 / 3.0, 5.0, 1e6] {
            let g = Profile::Gauss { sigma };
            assert_eq!(g.eval(0.0, 0.0), 1.0, "{sigma}");
            for rho in [0.1, 0.5, 0.9, 0.999] {
                let w = g.eval(rho, 0.0);
                assert!(w.is_finite() && (0.0..1.0).contains(&w), "{sigma} {rho}: {w}");
            }
        }
        // Wide σ tends to the parabola 1 − ρ².
        assert!((Profile::Gauss { sigma: 1e6 }.eval(0.5, 0.0) - 0.75).abs() < 1e-9);
    }

    #[test]
    fn even_sizes_anchor_at_the_upper_middle_element() {
        let spec = ModifySpec { profile: Profile::SinePositive, rows: 4, cols: 2, amount: Amount::Relative(0.1) };
        let w = spec.weights();
        assert_eq!(w.len(), 8);
        // Rows at u = -0.75, -0.25, 0.25, 0.75; columns at v = ±0.5.
        let lobe = |s: f64| (0.5 * PI * s).cos();
        assert_eq!(w[2 * 2 + 1], lobe(0.25) * lobe(0.5));
        assert_eq!(w[0], lobe(-0.75) * lobe(-0.5));
    }
}
