//! Matrix operators of the organized model: pure functions `Scan → Scan` on the radius
//! matrix and its status mask, like image operators. The face listing depends on the grid
//! alone, so no operator here can change it: noise removal and shape editing move vertices
//! along their radial lines and nothing else.
//!
//! Every operator reads the grid through one [`Lattice`] (`scan::lattice`): the support wraps across the seam
//! on a full turn, ends at sector ends and at the first and last rows, knows the half-step
//! shift of interlaced rows, and converts between samples and physical lengths (`r·Δθ`
//! across, `Δz` along the axis).
//!
//! - [`kernels`]: mean, Gaussian, median, bilateral and user kernels;
//! - [`spikes`]: isolated range spikes found and replaced, and the default denoise pipeline;
//! - [`modify`]: located shape modification by an operator matrix centred at a target;
//! - [`graft`]: operators taken from other models (grafts) and fusion of two scans.
//!
//! Filling voids (inpainting) is a void policy of the scan stage, [`crate::scan::voids`]:
//! reconstruction needs it before any operator runs.

pub mod graft;
pub mod kernels;
pub mod modify;
pub mod rows;
pub mod spikes;

pub use crate::scan::lattice::Lattice;

use crate::scan::{Num, Scan, ScanError};

/// Errors of the operator stage. Every variant except [`OpError::Internal`] is caused by
/// the user's input (a spec, a target, a second scan) and names the offending value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OpError {
    /// An operator spec that does not parse (`median:5`, `gauss:0.8mm`, `sine:16x16:+0.2`).
    #[error("operator '{spec}': {reason}")]
    Spec {
        /// The spec as given.
        spec: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A numeric parameter outside its usable range.
    #[error("{name} = {} is outside {range}", Num(*value))]
    Parameter {
        /// Which parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The range it must lie in, in words.
        range: String,
    },
    /// A target (`--at I,J` or `--at-pos θ,z`) that is not on the grid.
    #[error("target {what} is not on the {rows}×{cols} grid")]
    Target {
        /// The target as given.
        what: String,
        /// Grid rows.
        rows: usize,
        /// Grid columns.
        cols: usize,
    },
    /// Two scans that cannot be combined (graft, fusion), and why.
    #[error("scans cannot be combined: {reason}")]
    Incompatible {
        /// Why.
        reason: String,
    },
    /// A kernel sized as a length in other units than the scan's (units are never converted).
    #[error("operator '{spec}' is sized in '{units}' but the scan's lengths are in '{scan_units}' (units are never converted)")]
    Units {
        /// The operator, as a spec.
        spec: String,
        /// The unit the size was given in.
        units: String,
        /// The scan's unit (`ScanMeta::units`).
        scan_units: String,
    },
    /// The scan's placement is unusable.
    #[error(transparent)]
    Scan(#[from] ScanError),
    /// A bug: an invariant of this module failed.
    #[error("internal error in {0}")]
    Internal(&'static str),
}

/// One step of an operator pipeline, as `filter --op`, `reconstruct --filter` and
/// `reconstruct --modify` spell it. Steps compose left to right; none changes the grid.
#[derive(Clone, Debug, PartialEq)]
pub enum Step {
    /// The denoise pipeline (`denoise`: spikes, then the edge-preserving smoothing).
    Denoise(spikes::DenoiseOptions),
    /// Spike removal alone (`spikes`, or `spikes:K` with K MAD multiples).
    Spikes(spikes::SpikeOptions),
    /// A kernel on the matrix (`median:5`, `gauss:0.8mm`, `bilateral:1.5`, ...; see
    /// [`kernels::Kernel`]).
    Kernel(kernels::Kernel),
    /// A located modification, `PROFILE:RxC:AMOUNT@I,J` or `PROFILE:RxC:AMOUNT@pos:THETA,Z`
    /// (see [`modify::ModifySpec`]).
    Modify(modify::ModifySpec, modify::Target),
}

impl std::str::FromStr for Step {
    type Err = OpError;
    fn from_str(s: &str) -> Result<Step, OpError> {
        let t = s.trim();
        if let Some((spec, at)) = t.split_once('@') {
            let spec: modify::ModifySpec = spec.parse()?;
            let target = match at.trim().strip_prefix("pos:") {
                Some(pos) => modify::Target::position_from_str(pos)?,
                None => modify::Target::sample_from_str(at)?,
            };
            return Ok(Step::Modify(spec, target));
        }
        if t.eq_ignore_ascii_case("denoise") {
            return Ok(Step::Denoise(spikes::DenoiseOptions::default()));
        }
        if t.eq_ignore_ascii_case("spikes") {
            return Ok(Step::Spikes(spikes::SpikeOptions::default()));
        }
        if let Some(k) = t.strip_prefix("spikes:") {
            let k: f64 = k.trim().parse().map_err(|_| OpError::Spec { spec: s.into(), reason: format!("'{k}' is not a number of MAD multiples") })?;
            let opts = spikes::SpikeOptions { k, ..spikes::SpikeOptions::default() };
            opts.validate()?;
            return Ok(Step::Spikes(opts));
        }
        Ok(Step::Kernel(t.parse()?))
    }
}

/// What one step did to the scan.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct StepReport {
    /// Samples whose radius changed.
    pub changed: usize,
    /// Largest change of a radius, in the scan's units.
    pub max_change: f64,
    /// Spike statistics, for the steps that remove spikes.
    pub spikes: Option<spikes::SpikeStats>,
}

/// Runs one step.
pub fn run_step(scan: &Scan, step: &Step) -> Result<(Scan, StepReport), OpError> {
    let (out, spikes) = match step {
        Step::Denoise(o) => spikes::denoise(scan, o).map(|(s, st)| (s, Some(st)))?,
        Step::Spikes(o) => spikes::remove_spikes(scan, o).map(|(s, st)| (s, Some(st)))?,
        Step::Kernel(k) => (kernels::apply(scan, k)?, None),
        Step::Modify(spec, at) => (modify::modify(scan, spec, *at)?, None),
    };
    let (changed, max_change) = changes(scan, &out);
    Ok((out, StepReport { changed, max_change, spikes }))
}

/// Runs steps in order, with a report per step.
pub fn run_steps(scan: &Scan, steps: &[Step]) -> Result<(Scan, Vec<StepReport>), OpError> {
    let mut cur = scan.clone();
    let mut reports = Vec::with_capacity(steps.len());
    for step in steps {
        let (next, r) = run_step(&cur, step)?;
        cur = next;
        reports.push(r);
    }
    Ok((cur, reports))
}

/// Samples whose radius differs between two scans of one grid, and the largest difference.
pub fn changes(before: &Scan, after: &Scan) -> (usize, f64) {
    let mut n = 0;
    let mut max = 0.0f64;
    for (a, b) in before.radii().iter().zip(after.radii()) {
        if a.to_bits() != b.to_bits() {
            n += 1;
            let d = (a - b).abs();
            if d.is_finite() {
                max = max.max(d);
            }
        }
    }
    (n, max)
}
