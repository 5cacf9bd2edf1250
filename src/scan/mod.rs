//! The scan matrix: radii `r[i][j]`, a per-sample status mask beside them, optional colour,
//! and the metadata that places samples in `(r, θ, z)`.
//!
//! Row `i` is a height step, column `j` an angle step. The mask is part of the data: every
//! later stage (void filling now, spike replacement and Booleans later) records what it did to
//! a sample there, so any sample stays addressable and explainable by `(i, j)`.

pub mod inpaint;
pub mod lattice;
pub mod resample;
pub mod rows;
pub mod voids;

use crate::grid::{Closure, GridError, GridSpec, Sampling};
use serde::{Deserialize, Serialize};

/// What is known about one sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
#[serde(rename_all = "snake_case")]
pub enum SampleStatus {
    /// A measured radius.
    Valid = 0,
    /// No usable measurement (NaN, non-finite, `r <= 0`, beyond the sensor range or cut-off).
    Void = 1,
    /// A void given a radius by the fill policy.
    Filled = 2,
    /// A measurement replaced by an operator (spike removal; reserved for matrix operators).
    Replaced = 3,
}

impl SampleStatus {
    /// Every status, by code.
    pub const ALL: [SampleStatus; 4] = [SampleStatus::Valid, SampleStatus::Void, SampleStatus::Filled, SampleStatus::Replaced];
    /// The code stored in a status file (`NAME.status.npy`, uint8): 0 valid, 1 void,
    /// 2 filled, 3 replaced.
    pub fn code(self) -> u8 {
        self as u8
    }
    /// The status of a code, if it is one.
    pub fn from_code(code: u8) -> Option<SampleStatus> {
        SampleStatus::ALL.get(code as usize).copied()
    }
    /// Name used by reports.
    pub fn name(self) -> &'static str {
        match self {
            SampleStatus::Valid => "valid",
            SampleStatus::Void => "void",
            SampleStatus::Filled => "filled",
            SampleStatus::Replaced => "replaced",
        }
    }
}

/// Where the scanner sat. Recorded in [`ScanMeta::mode`] by scanners and sidecars; the
/// reconstruction itself takes it from its options.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Object on the turntable, sensor outside: each cell is the wedge from the axis to the surface.
    #[default]
    Object,
    /// Sensor on the axis looking out: each cell lies between the surface and the cut-off cylinder.
    Scene,
}

impl Mode {
    /// Name used by the CLI and reports.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Object => "object",
            Mode::Scene => "scene",
        }
    }
}

/// How the closure of the columns is decided.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClosureSpec {
    /// Full turn when `cols × θ-step ≈ 360°` (see [`ScanMeta::full_turn_tolerance`]), else sector.
    #[default]
    Auto,
    /// Force a full turn; the angle step becomes exactly `360° / cols`.
    Full,
    /// Force a sector of `(cols-1)` steps.
    Sector,
}

/// Placement of the samples in cylindrical coordinates, and sensor facts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScanMeta {
    /// Angle step in degrees (> 0). Default: `360 / cols`, i.e. a full turn.
    pub theta_step_deg: Option<f64>,
    /// Angle of column 0 in degrees. Default 0.
    pub theta0_deg: f64,
    /// Height step between rows, in `units` (> 0). Default 1.
    pub z_step: f64,
    /// Height of row 0. Default 0.
    pub z0: f64,
    /// Full turn or sector. Default auto-detect.
    pub closure: ClosureSpec,
    /// Sequential or interlaced sampling. Default sequential.
    pub sampling: Sampling,
    /// Length unit of radii and heights (reported, never converted). Default "mm".
    pub units: String,
    /// Cut-off cylinder radius for scene mode; default 1.25 × the largest valid radius.
    pub cutoff: Option<f64>,
    /// Sensor range: radii above it are voids. Default 1e9 units, far beyond any scanner,
    /// which keeps volume sums finite.
    pub max_range: f64,
    /// Full-turn detection tolerance as a fraction of one angle step. Default 0.05.
    pub full_turn_tolerance: f64,
    /// Radii below this fraction of the scan's largest valid radius are voids: no scanner
    /// resolves them, and keeping them would leave faces that f64 cannot tell from the axis
    /// (found by fuzzing: 1e-315 next to 5e4 gave a solid whose volume sign is noise).
    /// Default 1e-9.
    pub min_range_ratio: f64,
    /// How the scan was taken, when the file or sidecar says (a virtual scan records it).
    /// `reconstruct` uses `ReconstructOptions::mode`; the CLI takes this one when `--mode`
    /// is not given. Default `None` (not recorded).
    pub mode: Option<Mode>,
    /// The usable range of lengths and angles (not a sidecar key: a property of the
    /// arithmetic, not of the scanner).
    #[serde(skip)]
    pub limits: Limits,
}

/// The lengths and angles a scan may use, in the scan's units and degrees.
///
/// Outside them the f64 sums that measure and check a solid lose their meaning: volumes are
/// products of three coordinates, so lengths near 1e±100 overflow or vanish, rows closer than
/// a few thousand ulps of their height merge, and columns closer than 1e-6° are one ray to
/// every scanner (the paper's 33,333 columns per turn are 0.011° apart). A scan that needs
/// more is refused with the value and this range named, never turned into a flat or inside-out
/// "solid". The defaults cover every unit a user picks (1e-9 mm is a millionth of a micron;
/// 1e12 mm is a million kilometres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Smallest usable length (radius, step, cut-off). Default 1e-9.
    pub min_length: f64,
    /// Largest usable length or height magnitude. Default 1e12.
    pub max_length: f64,
    /// Smallest angle step in degrees. Default 1e-6.
    pub min_theta_step_deg: f64,
    /// Smallest height step as a fraction of the largest row height magnitude, so consecutive
    /// rows stay distinct in f64 with room to spare (2⁻⁴⁰ ≈ 9.1e-13, about 4096 ulps).
    pub min_relative_z_step: f64,
    /// Largest full-turn tolerance (fraction of a step): beyond half a step "a full turn" would
    /// accept a missing or an extra column. Default 0.5.
    pub max_full_turn_tolerance: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { min_length: 1e-9, max_length: 1e12, min_theta_step_deg: 1e-6, min_relative_z_step: 2f64.powi(-40), max_full_turn_tolerance: 0.5 }
    }
}

impl Limits {
    /// Checks that `value` lies in `[min, max]`, naming both on failure.
    pub fn check(name: &'static str, value: f64, min: f64, max: f64, units: &str) -> Result<(), ScanError> {
        if value.is_finite() && value >= min && value <= max {
            Ok(())
        } else {
            Err(ScanError::OutOfRange { name, value, min, max, units: units.to_string() })
        }
    }
    /// Checks a length against `[min_length, max_length]`.
    pub fn length(&self, name: &'static str, value: f64, units: &str) -> Result<(), ScanError> {
        Self::check(name, value, self.min_length, self.max_length, units)
    }
}

impl Default for ScanMeta {
    fn default() -> Self {
        ScanMeta {
            theta_step_deg: None,
            theta0_deg: 0.0,
            z_step: 1.0,
            z0: 0.0,
            closure: ClosureSpec::Auto,
            sampling: Sampling::Sequential,
            units: "mm".into(),
            cutoff: None,
            max_range: 1e9,
            full_turn_tolerance: 0.05,
            min_range_ratio: 1e-9,
            mode: None,
            limits: Limits::default(),
        }
    }
}

/// Errors in a scan as given by the user.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScanError {
    /// The radii do not fill `rows × cols`.
    #[error("the scan has {len} radii but {rows}×{cols} = {} were expected", rows * cols)]
    ShapeMismatch {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
        /// Radii given.
        len: usize,
    },
    /// The colour matrix does not match the radii.
    #[error("the colour matrix is {rows}×{cols} but the radii are {scan_rows}×{scan_cols}")]
    ColorShape {
        /// Colour rows.
        rows: usize,
        /// Colour columns.
        cols: usize,
        /// Radius rows.
        scan_rows: usize,
        /// Radius columns.
        scan_cols: usize,
    },
    /// A step or tolerance is not a positive finite number.
    #[error("{name} must be a positive finite number, got {}", Num(*value))]
    NonPositive {
        /// Field name.
        name: &'static str,
        /// Value given.
        value: f64,
    },
    /// A placement value is not finite.
    #[error("{name} must be finite, got {}", Num(*value))]
    NonFinite {
        /// Field name.
        name: &'static str,
        /// Value given.
        value: f64,
    },
    /// The columns cover more than a full turn.
    #[error("{cols} columns at {step_deg}° span {span_deg}°, more than a full turn (a full turn needs cols × step ≈ 360°)")]
    Overlap {
        /// Columns.
        cols: usize,
        /// Angle step.
        step_deg: f64,
        /// Span `(cols-1) × step`.
        span_deg: f64,
    },
    /// A cell would span 180° or more, so its wedge is not convex.
    #[error("an angle step of {step_deg}° makes cells span {cell_span_deg}°; cells must span less than 180°")]
    WideCell {
        /// Angle step.
        step_deg: f64,
        /// Angular span of one cell (1.5 steps when interlaced).
        cell_span_deg: f64,
    },
    /// A length, height or angle is outside the usable range (see [`Limits`]).
    #[error("{name} {} is outside the usable range {} ..= {} {units}", Num(*value), Num(*min), Num(*max))]
    OutOfRange {
        /// What the value is.
        name: &'static str,
        /// Value given or derived.
        value: f64,
        /// Smallest usable value.
        min: f64,
        /// Largest usable value.
        max: f64,
        /// Unit of the range ("°" for angles).
        units: String,
    },
    /// `closure: full` was asked for with an angle step that does not make a full turn.
    #[error("a full turn was asked for, but {cols} columns at the given {step_deg}° span {span_deg}° (a full turn of {cols} columns needs {full_step_deg}°): drop the angle step or the full-turn closure")]
    ClosureConflict {
        /// Columns.
        cols: usize,
        /// Angle step given.
        step_deg: f64,
        /// `cols × step`.
        span_deg: f64,
        /// `360 / cols`.
        full_step_deg: f64,
    },
    /// Every sample is void.
    #[error("every one of the {samples} samples is void (NaN, non-finite, r <= 0 or beyond the sensor range)")]
    AllVoid {
        /// Sample count.
        samples: usize,
    },
    /// A status mask of another shape.
    #[error("the status mask has {len} entries; the scan is {rows}×{cols}")]
    StatusShape {
        /// Entries given.
        len: usize,
        /// Scan rows.
        rows: usize,
        /// Scan columns.
        cols: usize,
    },
    /// A status mask that calls an unusable radius measured.
    #[error("sample (row {i}, column {j}) is {status} in the status mask but its radius {} is unusable", Num(*radius))]
    StatusConflict {
        /// Row.
        i: usize,
        /// Column.
        j: usize,
        /// The status given.
        status: &'static str,
        /// The radius.
        radius: f64,
    },
    /// The grid is unusable.
    #[error(transparent)]
    Grid(#[from] GridError),
}

/// A number as a user reads it: plain for everyday magnitudes, scientific beyond them (so
/// 1e300 is not printed as 301 digits).
#[derive(Clone, Copy, Debug)]
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if self.0 == 0.0 || !self.0.is_finite() || (1e-4..1e9).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

/// A range scan: radii with their status mask, optional colour and metadata.
#[derive(Clone, Debug)]
pub struct Scan {
    rows: usize,
    cols: usize,
    radii: Vec<f64>,
    status: Vec<SampleStatus>,
    rgb: Option<Vec<[u8; 3]>>,
    /// Placement metadata.
    pub meta: ScanMeta,
}

impl Scan {
    /// Builds a scan from row-major radii. Samples that are NaN, non-finite, `<= 0`, beyond
    /// `meta.max_range` or below `meta.min_range_ratio` × the largest valid radius are marked
    /// [`SampleStatus::Void`]; their stored radius is kept as given.
    pub fn new(rows: usize, cols: usize, radii: Vec<f64>, meta: ScanMeta) -> Result<Self, ScanError> {
        if radii.len() != rows.saturating_mul(cols) {
            return Err(ScanError::ShapeMismatch { rows, cols, len: radii.len() });
        }
        let in_range = |r: f64| r.is_finite() && r > 0.0 && r <= meta.max_range;
        let r_max = radii.iter().copied().filter(|&r| in_range(r)).fold(0.0f64, f64::max);
        let floor = meta.min_range_ratio * r_max;
        let status = radii
            .iter()
            .map(|&r| if in_range(r) && r >= floor { SampleStatus::Valid } else { SampleStatus::Void })
            .collect();
        Ok(Scan { rows, cols, radii, status, rgb: None, meta })
    }
    /// Builds a scan by evaluating `f(i, j)`.
    pub fn from_fn(rows: usize, cols: usize, meta: ScanMeta, f: impl Fn(usize, usize) -> f64) -> Result<Self, ScanError> {
        let radii = (0..rows * cols).map(|k| f(k / cols.max(1), k % cols.max(1))).collect();
        Scan::new(rows, cols, radii, meta)
    }
    /// Attaches per-sample colour (row-major, same shape).
    pub fn with_rgb(mut self, rows: usize, cols: usize, rgb: Vec<[u8; 3]>) -> Result<Self, ScanError> {
        if rows != self.rows || cols != self.cols || rgb.len() != rows * cols {
            return Err(ScanError::ColorShape { rows, cols, scan_rows: self.rows, scan_cols: self.cols });
        }
        self.rgb = Some(rgb);
        Ok(self)
    }
    /// Restores a recorded status mask (row-major, same shape), e.g. from a status file
    /// written with the scan: which samples an operator replaced or a fill policy filled.
    /// A sample may be declared void whatever its radius; a sample whose radius is unusable
    /// (what [`Scan::new`] marks void) cannot be declared measured, filled or replaced.
    pub fn with_status(mut self, status: Vec<SampleStatus>) -> Result<Self, ScanError> {
        if status.len() != self.status.len() {
            return Err(ScanError::StatusShape { len: status.len(), rows: self.rows, cols: self.cols });
        }
        for (k, (&s, &now)) in status.iter().zip(&self.status).enumerate() {
            if now == SampleStatus::Void && s != SampleStatus::Void {
                let (i, j) = (k / self.cols, k % self.cols);
                return Err(ScanError::StatusConflict { i, j, status: s.name(), radius: self.radii[k] });
            }
        }
        self.status = status;
        Ok(self)
    }
    /// Rows.
    pub fn rows(&self) -> usize {
        self.rows
    }
    /// Columns.
    pub fn cols(&self) -> usize {
        self.cols
    }
    /// Row-major radii (void samples keep whatever value they were given).
    pub fn radii(&self) -> &[f64] {
        &self.radii
    }
    /// Row-major status mask.
    pub fn status(&self) -> &[SampleStatus] {
        &self.status
    }
    /// Optional row-major colour.
    pub fn rgb(&self) -> Option<&[[u8; 3]]> {
        self.rgb.as_deref()
    }
    /// Radius of sample `(i, j)`.
    pub fn r(&self, i: usize, j: usize) -> f64 {
        self.radii[i * self.cols + j]
    }
    /// The largest radius of a sample that is not void (0 when every sample is).
    pub fn max_radius(&self) -> f64 {
        self.radii.iter().zip(&self.status).filter(|(_, &s)| s != SampleStatus::Void).map(|(&r, _)| r).fold(0.0f64, f64::max)
    }
    /// Number of samples with the given status.
    pub fn count(&self, s: SampleStatus) -> usize {
        self.status.iter().filter(|&&x| x == s).count()
    }
    /// Marks a sample void (used by stages that learn a sample is unusable, e.g. beyond the
    /// scene cut-off).
    pub fn mark_void(&mut self, k: usize) {
        self.status[k] = SampleStatus::Void;
    }
    /// Replaces the status mask (same length), for stages that carry statuses over.
    pub(crate) fn set_status(&mut self, status: Vec<SampleStatus>) {
        debug_assert_eq!(status.len(), self.status.len());
        self.status = status;
    }
    /// Radii and mask together, for stages that fill or replace samples.
    pub(crate) fn samples_mut(&mut self) -> (&mut [f64], &mut [SampleStatus]) {
        (&mut self.radii, &mut self.status)
    }
    /// The sub-scan without `b` rows at the bottom, `t` at the top, `l` columns at the start
    /// and `r` at the end (metadata copied unchanged).
    pub(crate) fn cropped(&self, b: usize, t: usize, l: usize, r: usize) -> Scan {
        let (rows, cols) = (self.rows, self.cols);
        fn crop<T: Copy>(src: &[T], rows: usize, cols: usize, (b, t, l, r): (usize, usize, usize, usize)) -> Vec<T> {
            (b..rows - t).flat_map(|i| src[i * cols + l..i * cols + cols - r].iter().copied()).collect()
        }
        let k = (b, t, l, r);
        Scan {
            rows: rows - b - t,
            cols: cols - l - r,
            radii: crop(&self.radii, rows, cols, k),
            status: crop(&self.status, rows, cols, k),
            rgb: self.rgb.as_ref().map(|c| crop(c, rows, cols, k)),
            meta: self.meta.clone(),
        }
    }

    /// Resolves the placement: checks the metadata and decides the closure.
    pub fn placement(&self) -> Result<Placement, ScanError> {
        placement_for(self.rows, self.cols, &self.meta, self.max_radius())
    }
}

/// The placement of a `rows × cols` scan with metadata `m` whose largest usable radius is
/// `r_max` (0 when none): what [`Scan::placement`] computes, for scans not held in memory.
pub fn placement_for(rows: usize, cols: usize, m: &ScanMeta, r_max: f64) -> Result<Placement, ScanError> {
    {
        let lim = &m.limits;
        let u = m.units.as_str();
        let step_given = m.theta_step_deg.unwrap_or(360.0 / cols.max(1) as f64);
        positive("theta step", step_given)?;
        positive("z step", m.z_step)?;
        positive("full-turn tolerance", m.full_turn_tolerance)?;
        finite("theta0", m.theta0_deg)?;
        finite("z0", m.z0)?;
        Limits::check("theta step", step_given, lim.min_theta_step_deg, 360.0, "°")?;
        Limits::check("full-turn tolerance", m.full_turn_tolerance, f64::MIN_POSITIVE, lim.max_full_turn_tolerance, "steps")?;
        lim.length("z step", m.z_step, u)?;
        Limits::check("z0", m.z0, -lim.max_length, lim.max_length, u)?;
        let z_top = m.z0 + rows.saturating_sub(1) as f64 * m.z_step;
        Limits::check("height of the last row", z_top, -lim.max_length, lim.max_length, u)?;
        let z_mag = m.z0.abs().max(z_top.abs());
        if m.z_step < z_mag * lim.min_relative_z_step {
            return Err(ScanError::OutOfRange { name: "z step", value: m.z_step, min: z_mag * lim.min_relative_z_step, max: lim.max_length, units: format!("{u} (rows at heights up to {z_mag:e} need a larger step to stay distinct)") });
        }
        lim.length("sensor range", m.max_range, u)?;
        if let Some(c) = m.cutoff {
            positive("cut-off radius", c)?;
            lim.length("cut-off radius", c, u)?;
        }
        if r_max > 0.0 {
            lim.length("largest radius", r_max, u)?;
        }
        let turn_error = (cols as f64 * step_given - 360.0).abs();
        let full_turn = turn_error <= m.full_turn_tolerance * step_given;
        let closure = match m.closure {
            ClosureSpec::Full if m.theta_step_deg.is_some() && !full_turn => {
                return Err(ScanError::ClosureConflict { cols, step_deg: step_given, span_deg: cols as f64 * step_given, full_step_deg: 360.0 / cols.max(1) as f64 });
            }
            ClosureSpec::Full => Closure::FullTurn,
            ClosureSpec::Sector => Closure::Sector,
            ClosureSpec::Auto if full_turn => Closure::FullTurn,
            ClosureSpec::Auto => Closure::Sector,
        };
        let theta_step_deg = match closure {
            Closure::FullTurn => 360.0 / cols.max(1) as f64,
            Closure::Sector => {
                // Interlaced odd rows sit half a step further on, so they reach half a step
                // past the last column: past 360° the end wall passes through the first one.
                let half = if m.sampling == Sampling::Interlaced { 0.5 } else { 0.0 };
                let span = (cols.saturating_sub(1) as f64 + half) * step_given;
                if span >= 360.0 {
                    return Err(ScanError::Overlap { cols, step_deg: step_given, span_deg: span });
                }
                let cell_span = step_given * if m.sampling == Sampling::Interlaced { 1.5 } else { 1.0 };
                if cell_span >= 180.0 {
                    return Err(ScanError::WideCell { step_deg: step_given, cell_span_deg: cell_span });
                }
                step_given
            }
        };
        let grid = GridSpec::new(rows, cols, closure, m.sampling)?;
        // Angles are periodic: reduce exactly (fmod is exact in IEEE arithmetic), so a huge
        // theta0 places columns where its residue does instead of losing every digit.
        let theta0_deg = m.theta0_deg % 360.0;
        Ok(Placement { grid, theta_step_deg, theta0_deg, z_step: m.z_step, z0: m.z0 })
    }
}

fn positive(name: &'static str, value: f64) -> Result<(), ScanError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ScanError::NonPositive { name, value })
    }
}

fn finite(name: &'static str, value: f64) -> Result<(), ScanError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ScanError::NonFinite { name, value })
    }
}

/// Resolved placement of a scan's samples: the grid plus the angle and height of every sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Placement {
    /// The grid description.
    pub grid: GridSpec,
    /// Angle step actually used (exactly `360 / cols` on a full turn).
    pub theta_step_deg: f64,
    /// Angle of column 0.
    pub theta0_deg: f64,
    /// Height step.
    pub z_step: f64,
    /// Height of row 0.
    pub z0: f64,
}
