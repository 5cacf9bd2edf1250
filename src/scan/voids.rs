//! Void handling: trimming all-void border rows (and sector border columns) and filling the
//! remaining voids by a chosen policy, recording every filled sample in the status mask.
//!
//! Object-mode wedges all share the axis, so a solid needs every cell present: voids are
//! given radii rather than dropped.

use super::inpaint::{inpaint, InpaintError, InpaintOptions};
use super::lattice::Lattice;
use super::{ClosureSpec, SampleStatus, Scan, ScanError};
use crate::grid::{Closure, Sampling};
use serde::Serialize;
use std::str::FromStr;

/// What to do with void samples that remain after trimming.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VoidPolicy {
    /// Blend linear interpolations along the row (wrapping the seam on a full turn) and along
    /// the column, each weighted by the inverse square of its gap. Exact for radii linear in
    /// `i` or in `j`; a second pass covers voids whose row and column are both empty.
    Interpolate,
    /// Thin-plate inpainting in physical spacing with the seam wrapped (see
    /// [`super::inpaint`]): smooth, exact for radii cubic in arc length and height away from the
    /// borders (at zero tension), bounded by the surrounding radii. Parsed from `inpaint` or
    /// `inpaint:KEY=VALUE,...` with the keys of [`InpaintOptions::set`].
    Inpaint(InpaintOptions),
    /// Give every void this radius (> 0).
    Constant(f64),
    /// Refuse scans that still have voids after trimming.
    Error,
}

/// Inpainting with its default options: on holes punched into measured regions of real scans it
/// errs less than `Interpolate` on every pattern (`docs/OPERATORS.md ("Inpainting of voids")`).
impl Default for VoidPolicy {
    fn default() -> Self {
        VoidPolicy::Inpaint(InpaintOptions::default())
    }
}

impl FromStr for VoidPolicy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let s = s.trim();
        if s.eq_ignore_ascii_case("interpolate") {
            return Ok(VoidPolicy::Interpolate);
        }
        if s.eq_ignore_ascii_case("error") {
            return Ok(VoidPolicy::Error);
        }
        if s.eq_ignore_ascii_case("inpaint") {
            return Ok(VoidPolicy::Inpaint(InpaintOptions::default()));
        }
        if let Some(rest) = s.strip_prefix("inpaint:") {
            let mut o = InpaintOptions::default();
            for kv in rest.split(',').filter(|kv| !kv.trim().is_empty()) {
                let (k, v) = kv.split_once('=').ok_or_else(|| format!("inpaint option '{kv}' is not KEY=VALUE"))?;
                o.set(k, v)?;
            }
            o.validate().map_err(|e| e.to_string())?;
            return Ok(VoidPolicy::Inpaint(o));
        }
        if let Some(v) = s.strip_prefix("constant:").or_else(|| s.strip_prefix("constant=")) {
            return match v.trim().parse::<f64>() {
                Ok(r) if r.is_finite() && r > 0.0 => Ok(VoidPolicy::Constant(r)),
                _ => Err(format!("constant void radius must be a positive number, got '{v}'")),
            };
        }
        Err(format!("unknown void policy '{s}' (expected inpaint, inpaint:KEY=VALUE,..., interpolate, constant:RADIUS or error)"))
    }
}

/// Errors of the void stage (user input).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VoidError {
    /// The policy is `error` and a void remains.
    #[error("sample (row {i}, column {j}) is void and the void policy is 'error' ({count} voids in all)")]
    VoidPresent {
        /// Row of the first void.
        i: usize,
        /// Column of the first void.
        j: usize,
        /// Voids in all.
        count: usize,
    },
    /// Trimming left too little.
    #[error(transparent)]
    Scan(#[from] ScanError),
    /// The inpaint policy's options are out of range.
    #[error(transparent)]
    Inpaint(#[from] InpaintError),
}

/// What the void stage did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct VoidStats {
    /// Void samples in the input.
    pub voids_in: usize,
    /// Voids given a radius.
    pub filled: usize,
    /// All-void rows removed at the bottom (low `i`).
    pub trimmed_bottom: usize,
    /// All-void rows removed at the top.
    pub trimmed_top: usize,
    /// All-void columns removed at the start of a sector.
    pub trimmed_left: usize,
    /// All-void columns removed at the end of a sector.
    pub trimmed_right: usize,
}

/// Trims all-void border rows (and border columns of a sector, keeping two of each; an even
/// number of bottom rows on interlaced scans, so every row keeps its shift), then fills voids
/// by `policy`.
/// The result has no void sample; its metadata is adjusted (`z0`, `theta0`, closure fixed).
pub fn fill_voids(scan: &Scan, policy: VoidPolicy) -> Result<(Scan, VoidStats), VoidError> {
    let placement = scan.placement()?;
    let voids_in = scan.count(SampleStatus::Void);
    if voids_in == scan.rows() * scan.cols() {
        return Err(ScanError::AllVoid { samples: voids_in }.into());
    }
    let (rows, cols) = (scan.rows(), scan.cols());
    let void = |i: usize, j: usize| scan.status()[i * cols + j] == SampleStatus::Void;
    let row_empty = |i: usize| (0..cols).all(|j| void(i, j));
    let col_empty = |j: usize| (0..rows).all(|i| void(i, j));
    // Trim, but keep at least two rows (and two sector columns) so that any scan with one
    // valid sample still forms cells; the kept void rows are filled like any void.
    let (bottom, top) = trim_counts(rows, row_empty);
    // Interlaced rows alternate their half-step shift by row parity; trimming an odd number
    // at the bottom would move every kept row by half a step. Keep one more void row instead.
    let bottom = if placement.grid.sampling() == Sampling::Interlaced { bottom - bottom % 2 } else { bottom };
    let (left, right) = if placement.grid.closure() == Closure::Sector { trim_counts(cols, col_empty) } else { (0, 0) };
    let (nr, nc) = (rows - bottom - top, cols - left - right);
    let mut out = scan.cropped(bottom, top, left, right);
    out.meta.z0 += bottom as f64 * placement.z_step;
    if placement.grid.closure() == Closure::Sector {
        out.meta.theta0_deg += left as f64 * placement.theta_step_deg;
        out.meta.theta_step_deg = Some(placement.theta_step_deg);
        out.meta.closure = ClosureSpec::Sector;
    } else {
        out.meta.theta_step_deg = Some(placement.theta_step_deg);
        out.meta.closure = ClosureSpec::Full;
    }
    // The trimmed grid must still be a grid.
    out.placement()?;
    let remaining = out.count(SampleStatus::Void);
    let full_turn = placement.grid.closure() == Closure::FullTurn;
    match policy {
        VoidPolicy::Error if remaining > 0 => {
            let k = out.status().iter().position(|&s| s == SampleStatus::Void).unwrap_or(0);
            return Err(VoidError::VoidPresent { i: k / nc, j: k % nc, count: remaining });
        }
        VoidPolicy::Error => {}
        VoidPolicy::Constant(r) => {
            let (radii, status) = out.samples_mut();
            for (x, s) in radii.iter_mut().zip(status.iter_mut()) {
                if *s == SampleStatus::Void {
                    *x = r;
                    *s = SampleStatus::Filled;
                }
            }
        }
        VoidPolicy::Interpolate => {
            let (radii, status) = out.samples_mut();
            interpolate(radii, status, nr, nc, full_turn);
        }
        VoidPolicy::Inpaint(o) => {
            let lattice = Lattice::of(&out)?;
            let (radii, status) = out.samples_mut();
            inpaint(radii, status, &lattice, &o)?;
        }
    }
    let stats = VoidStats {
        voids_in,
        filled: remaining - out.count(SampleStatus::Void),
        trimmed_bottom: bottom,
        trimmed_top: top,
        trimmed_left: left,
        trimmed_right: right,
    };
    Ok((out, stats))
}

/// How many all-empty lines to drop at the low and high end of `n` lines, keeping two.
fn trim_counts(n: usize, empty: impl Fn(usize) -> bool) -> (usize, usize) {
    let low = (0..n).take_while(|&k| empty(k)).count();
    let high = (0..n).rev().take_while(|&k| empty(k)).count();
    if low + high + 2 <= n {
        return (low, high);
    }
    // Only lines [n-high-?..] hold data: keep the data plus a neighbour.
    let first = low.min(n - 2);
    (first, n - first - 2)
}

/// Linear estimate at each position of a 1-D line from its known samples, with the gap length
/// used as the estimate's uncertainty. `None` where the line has no known sample.
fn line_estimates(values: &[f64], known: &[bool], periodic: bool, out: &mut [Option<(f64, f64)>]) {
    let n = values.len();
    let known_idx: Vec<usize> = (0..n).filter(|&k| known[k]).collect();
    if known_idx.is_empty() {
        out.iter_mut().for_each(|o| *o = None);
        return;
    }
    // For every position find the nearest known sample before and after it.
    let mut prev: Vec<Option<usize>> = vec![None; n];
    let mut next: Vec<Option<usize>> = vec![None; n];
    let mut last = if periodic { known_idx.last().copied() } else { None };
    for k in 0..n {
        if known[k] {
            last = Some(k);
        }
        prev[k] = last;
    }
    let mut last = if periodic { known_idx.first().copied() } else { None };
    for k in (0..n).rev() {
        if known[k] {
            last = Some(k);
        }
        next[k] = last;
    }
    for k in 0..n {
        if known[k] {
            out[k] = Some((values[k], 1.0));
            continue;
        }
        let dist = |from: usize, to: usize| -> f64 {
            if periodic {
                ((to + n - from) % n) as f64
            } else {
                (to as f64 - from as f64).abs()
            }
        };
        out[k] = match (prev[k], next[k]) {
            (Some(p), Some(q)) if p != q => {
                let (dp, dq) = (dist(p, k), dist(k, q));
                let t = dp / (dp + dq);
                Some((values[p] * (1.0 - t) + values[q] * t, dp + dq))
            }
            // One known sample on a periodic line is the neighbour on both sides: the nearer
            // way round counts, so the fill does not depend on the direction of the turn.
            (Some(p), Some(q)) => Some((values[p], 2.0 * dist(p, k).min(dist(k, q)).max(1.0))),
            (Some(p), None) => Some((values[p], 2.0 * dist(p, k).max(1.0))),
            (None, Some(q)) => Some((values[q], 2.0 * dist(k, q).max(1.0))),
            (None, None) => None,
        };
    }
}

fn interpolate(radii: &mut [f64], status: &mut [SampleStatus], rows: usize, cols: usize, full_turn: bool) {
    for _pass in 0..2 {
        let known: Vec<bool> = status.iter().map(|&s| s != SampleStatus::Void).collect();
        if known.iter().all(|&k| k) {
            return;
        }
        let mut row_est = vec![None; rows * cols];
        for i in 0..rows {
            let s = i * cols..(i + 1) * cols;
            line_estimates(&radii[s.clone()], &known[s.clone()], full_turn, &mut row_est[s]);
        }
        let mut col_est = vec![None; rows * cols];
        let mut vals = vec![0.0; rows];
        let mut kn = vec![false; rows];
        let mut est = vec![None; rows];
        for j in 0..cols {
            for i in 0..rows {
                vals[i] = radii[i * cols + j];
                kn[i] = known[i * cols + j];
            }
            line_estimates(&vals, &kn, false, &mut est);
            for i in 0..rows {
                col_est[i * cols + j] = est[i];
            }
        }
        for k in 0..rows * cols {
            if known[k] {
                continue;
            }
            let v = match (row_est[k], col_est[k]) {
                (Some((a, ga)), Some((b, gb))) => {
                    let (wa, wb) = (1.0 / (ga * ga), 1.0 / (gb * gb));
                    Some((a * wa + b * wb) / (wa + wb))
                }
                (Some((a, _)), None) => Some(a),
                (None, Some((b, _))) => Some(b),
                (None, None) => None,
            };
            if let Some(v) = v {
                radii[k] = v;
                status[k] = SampleStatus::Filled;
            }
        }
    }
}
