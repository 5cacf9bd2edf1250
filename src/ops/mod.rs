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
pub mod spikes;

pub use crate::scan::lattice::Lattice;

use crate::scan::{Num, ScanError};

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
