//! Reading scans from files: NPY or text matrices, Cyberware files, point clouds and depth
//! images (see [`super::import`]), a JSON sidecar `NAME.json` beside the file (or an explicit
//! one), optional RGB, and overrides that win over both. What the file itself says about
//! placement (Cyberware header, binning) is the bottom layer, under the sidecar.

use super::depth::DepthOptions;
use super::import::{import_input, ImportError, ImportOptions, Imported, InputFormat};
use super::limits::{strip_bom, Input, InputError, ReadLimits};
use super::npy::{read_npy_input, read_npy_labels_with, read_npy_rgb_with};
use super::text::read_text_input;
use super::MatrixError;
use crate::geometry::{Axis, ScanFrame};
use crate::grid::{Closure, Sampling};
use crate::scan::{ClosureSpec, Mode, Placement, SampleStatus, Scan, ScanError, ScanMeta};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A partial [`ScanMeta`]: what a sidecar file or the command line says. Fields left `None`
/// keep the value underneath (and are left out by [`MetaPatch::to_json`]). In a sidecar, unknown keys are
/// errors (a typo must not be silently ignored).
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MetaPatch {
    /// "object" or "scene": how the scan was taken.
    pub mode: Option<Mode>,
    /// Angle step in degrees.
    pub theta_step_deg: Option<f64>,
    /// Angle of column 0 in degrees.
    pub theta0_deg: Option<f64>,
    /// Height step.
    pub z_step: Option<f64>,
    /// Height of row 0.
    pub z0: Option<f64>,
    /// "auto", "full" or "sector".
    pub closure: Option<ClosureSpec>,
    /// "sequential" or "interlaced".
    pub sampling: Option<Sampling>,
    /// Length unit.
    pub units: Option<String>,
    /// Scene cut-off radius.
    pub cutoff: Option<f64>,
    /// Sensor range.
    pub max_range: Option<f64>,
    /// Full-turn tolerance (fraction of a step).
    pub full_turn_tolerance: Option<f64>,
    /// Colour matrix (NPY, rows × cols × 3, uint8); relative to the sidecar's folder.
    pub rgb: Option<PathBuf>,
    /// Status mask (NPY, rows × cols, integer codes of [`crate::scan::SampleStatus`]: 0 valid,
    /// 1 void, 2 filled, 3 replaced); relative to the sidecar's folder. Written by the
    /// commands that fill or replace samples, so the record of what was measured survives.
    pub status: Option<PathBuf>,
    /// Depth images only: radius per pixel unit (`r = depth_offset + depth_scale · v`).
    pub depth_scale: Option<f64>,
    /// Depth images only: radius of pixel value 0 (which itself is a void).
    pub depth_offset: Option<f64>,
}

impl MetaPatch {
    /// Writes the fields this patch sets onto `meta`.
    pub fn apply(&self, meta: &mut ScanMeta) {
        if self.theta_step_deg.is_some() {
            meta.theta_step_deg = self.theta_step_deg;
        }
        macro_rules! set {
            ($($f:ident),*) => { $( if let Some(v) = &self.$f { meta.$f = v.clone(); } )* };
        }
        set!(theta0_deg, z_step, z0, closure, sampling, units, max_range, full_turn_tolerance);
        if self.cutoff.is_some() {
            meta.cutoff = self.cutoff;
        }
        if self.mode.is_some() {
            meta.mode = self.mode;
        }
    }

    /// Everything `meta` and `placement` say about a scan, as a sidecar: the resolved angle
    /// step and closure (so reading it back cannot detect another one), the mode when
    /// recorded, and every other field of [`ScanMeta`] that a sidecar holds. `rgb`, `status` and
    /// the depth fields are the writer's to add.
    pub fn describing(meta: &ScanMeta, placement: &Placement) -> MetaPatch {
        MetaPatch {
            mode: meta.mode,
            theta_step_deg: Some(placement.theta_step_deg),
            theta0_deg: Some(placement.theta0_deg),
            z_step: Some(placement.z_step),
            z0: Some(placement.z0),
            closure: Some(match placement.grid.closure() {
                Closure::FullTurn => ClosureSpec::Full,
                Closure::Sector => ClosureSpec::Sector,
            }),
            sampling: Some(placement.grid.sampling()),
            units: Some(meta.units.clone()),
            cutoff: meta.cutoff,
            max_range: Some(meta.max_range),
            full_turn_tolerance: Some(meta.full_turn_tolerance),
            rgb: None,
            status: None,
            depth_scale: None,
            depth_offset: None,
        }
    }

    /// The sidecar JSON text (pretty, unset fields left out, newline at the end).
    pub fn to_json(&self) -> String {
        let mut v = serde_json::to_value(self).unwrap_or_default();
        if let Some(o) = v.as_object_mut() {
            o.retain(|_, x| !x.is_null());
        }
        serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
    }
}

/// The key that marks a JSON file as an orgmesh report (`--report`), so that a report given
/// as scan metadata is recognised instead of failing on its first unknown key.
pub const REPORT_KEY: &str = "orgmesh_report";
/// The key that marks an axis-frame file (`SCAN.frame.json` of `orgmesh scan`).
pub const FRAME_KEY: &str = "orgmesh_frame";

/// What an orgmesh JSON file that is not metadata is, by its marker key.
fn not_metadata_kind(text: &str) -> Option<&'static str> {
    let v: serde_json::Value = serde_json::from_str(text).ok()?;
    let o = v.as_object()?;
    if o.contains_key(REPORT_KEY) {
        Some("an orgmesh report")
    } else if o.contains_key(FRAME_KEY) {
        Some("an orgmesh axis-frame file")
    } else {
        None
    }
}

/// Errors reading a scan file (all caused by the input).
#[derive(Debug, thiserror::Error)]
pub enum ScanFileError {
    /// The matrix file is malformed.
    #[error(transparent)]
    Matrix(#[from] MatrixError),
    /// The sidecar cannot be read.
    #[error("{path}: cannot read the metadata file: {source}")]
    SidecarIo {
        /// Sidecar path.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The sidecar is not valid metadata JSON.
    #[error("{path} line {line}, column {column}: {message}")]
    Sidecar {
        /// Sidecar path.
        path: PathBuf,
        /// Line (1-based).
        line: usize,
        /// Column (1-based).
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// The metadata file is one of orgmesh's other JSON files (a report, an axis frame).
    #[error("{path}: this is {kind}, not scan metadata (a sidecar holds keys such as theta_step_deg and z_step)")]
    NotMetadata {
        /// The file given as metadata.
        path: PathBuf,
        /// What it is instead.
        kind: &'static str,
    },
    /// A Cyberware file, point cloud or depth image is malformed.
    #[error(transparent)]
    Import(#[from] ImportError),
    /// The status file holds something other than status codes.
    #[error("{path}: not a status mask: {reason}")]
    Status {
        /// Status file path.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Standard input (`-`) holds something other than NPY, the one scan format that says
    /// its own shape and type (a text matrix, a point cloud or an image needs its name or
    /// flags to be told apart reliably).
    #[error("-: a scan on standard input must be NPY (found {found}); give the file's name instead")]
    StdinFormat {
        /// What the head looks like.
        found: String,
    },
    /// The axis-frame file (a scan's pose) is not a usable frame.
    #[error("{path}: not an axis frame: {reason}")]
    Frame {
        /// Frame file path.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The matrix and metadata do not form a scan.
    #[error("{path}: {source}")]
    Scan {
        /// Scan path.
        path: PathBuf,
        /// Cause.
        source: ScanError,
    },
}

/// Where the sidecar of a scan file goes: `NAME.json` beside it (present or not). `None`
/// when that is the scan itself (a scan named `NAME.json`).
pub fn sidecar_path(scan_path: &Path) -> Option<PathBuf> {
    let p = scan_path.with_extension("json");
    (p != scan_path).then_some(p)
}

/// The sidecar that belongs to a scan file: `NAME.json` beside it, if present.
pub fn sidecar_of(scan_path: &Path) -> Option<PathBuf> {
    sidecar_path(scan_path).filter(|p| p.is_file())
}

/// Where the axis frame (pose) of a scan file goes: `NAME.frame.json` beside it.
pub fn frame_path(scan_path: &Path) -> PathBuf {
    scan_path.with_extension("frame.json")
}

/// The axis frame that belongs to a scan file: `NAME.frame.json` beside it, if present.
pub fn frame_of(scan_path: &Path) -> Option<PathBuf> {
    Some(frame_path(scan_path)).filter(|p| p.is_file())
}

/// Where the miss mask of a scan file goes: `NAME.misses.npy` beside it (uint8, 1 where the
/// ray saw nothing — an empty ray — and 0 elsewhere; a void marked 0 is a dropout).
pub fn misses_path(scan_path: &Path) -> PathBuf {
    scan_path.with_extension("misses.npy")
}

/// Reads a miss mask for a scan of `rows × cols` samples (any non-zero value is a miss).
pub fn read_misses(path: &Path, limits: &ReadLimits, rows: usize, cols: usize) -> Result<Vec<bool>, ScanFileError> {
    let m = read_npy_labels_with(path, limits)?;
    if (m.rows, m.cols) != (rows, cols) {
        return Err(ScanFileError::Status { path: path.into(), reason: format!("the miss mask is {}×{}, the scan {rows}×{cols}", m.rows, m.cols) });
    }
    Ok(m.data.iter().map(|&x| x != 0.0).collect())
}

/// Largest departure from orthonormality accepted in a frame file's basis (its numbers are
/// printed decimals); the basis is re-orthonormalized after the check.
pub const FRAME_TOLERANCE: f64 = 1e-6;

/// Reads a scan's pose: the rigid map from its axis frame (where reconstructions are placed)
/// to world coordinates. The file is `SCAN.frame.json` as `orgmesh scan` writes it
/// (`origin`, `e1`, `e2`, `e3`), or a hand-written pose: `origin` (or `axis_point`) and
/// `e3` (or `axis_direction`, any length), with `e1` (the direction of θ = 0, projected onto
/// the plane normal to the axis) optional — without it `e1` is chosen as [`ScanFrame::new`]
/// does. A basis must be right-handed and orthonormal to [`FRAME_TOLERANCE`].
pub fn read_frame(path: &Path, limits: &ReadLimits) -> Result<ScanFrame, ScanFileError> {
    let bad = |reason: String| ScanFileError::Frame { path: path.into(), reason };
    let io = |source: std::io::Error| ScanFileError::SidecarIo { path: path.into(), source };
    let input = Input::open(path, limits).map_err(|e| match e {
        InputError::Io(source) => io(source),
        InputError::Limit(l) => io(std::io::Error::other(l)),
    })?;
    let bytes = input.read_all().map_err(|e| match e {
        InputError::Io(source) => io(source),
        InputError::Limit(l) => io(std::io::Error::other(l)),
    })?;
    let text = std::str::from_utf8(strip_bom(&bytes)).map_err(|e| bad(e.to_string()))?;
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| bad(format!("line {}, column {}: {e}", e.line(), e.column())))?;
    let o = v.as_object().ok_or_else(|| bad("expected a JSON object".into()))?;
    if o.contains_key(REPORT_KEY) {
        return Err(bad("this is an orgmesh report".into()));
    }
    let vec3 = |keys: &[&str]| -> Result<Option<[f64; 3]>, ScanFileError> {
        let Some((key, x)) = keys.iter().find_map(|k| o.get(*k).map(|x| (*k, x))) else { return Ok(None) };
        let a = x.as_array().filter(|a| a.len() == 3).ok_or_else(|| bad(format!("{key} must be three numbers")))?;
        let mut out = [0.0; 3];
        for (k, y) in a.iter().enumerate() {
            out[k] = y.as_f64().filter(|f| f.is_finite()).ok_or_else(|| bad(format!("{key} must be three finite numbers")))?;
        }
        Ok(Some(out))
    };
    let origin = vec3(&["origin", "axis_point"])?.ok_or_else(|| bad("no origin (or axis_point)".into()))?;
    let e3 = vec3(&["e3", "axis_direction"])?.ok_or_else(|| bad("no e3 (or axis_direction): the axis direction".into()))?;
    let (e1, e2) = (vec3(&["e1"])?, vec3(&["e2"])?);
    let axis = ScanFrame::new(&Axis { point: origin, direction: e3 }).ok_or_else(|| bad(format!("axis direction {e3:?} is zero")))?;
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let unit = |a: [f64; 3]| {
        let n = dot(a, a).sqrt();
        a.map(|x| x / n)
    };
    let cross = |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let basis = match (e1, e2) {
        (None, None) => axis.basis,
        (None, Some(_)) => return Err(bad("e2 without e1".into())),
        (Some(e1), given_e2) => {
            let e3u = axis.basis[2];
            if let Some(e2) = given_e2 {
                let pairs = [(e1, e1, 1.0), (e2, e2, 1.0), (e3, e3, 1.0), (e1, e2, 0.0), (e1, e3, 0.0), (e2, e3, 0.0)];
                let worst = pairs.iter().map(|&(a, b, want)| (dot(a, b) - want).abs()).fold(0.0, f64::max);
                if worst > FRAME_TOLERANCE {
                    return Err(bad(format!("e1, e2, e3 are not orthonormal (off by {worst:.2e}; tolerance {FRAME_TOLERANCE:e})")));
                }
                if dot(cross(e1, e2), e3) < 0.0 {
                    return Err(bad("e1, e2, e3 are left-handed (a mirror, not a pose)".into()));
                }
            }
            let p = [0, 1, 2].map(|k| e1[k] - e3u[k] * dot(e1, e3u));
            let n = dot(p, p).sqrt();
            if n.is_nan() || n <= 1e3 * f64::EPSILON * dot(e1, e1).sqrt() {
                return Err(bad("e1 is parallel to the axis".into()));
            }
            let e1u = unit(p);
            [e1u, cross(e3u, e1u), e3u]
        }
    };
    Ok(ScanFrame { origin, basis })
}

/// Reads a metadata patch from a JSON file with the default limits.
pub fn read_meta(path: &Path) -> Result<MetaPatch, ScanFileError> {
    read_meta_with(path, &ReadLimits::default())
}

/// Reads a metadata patch from a JSON file (a leading UTF-8 byte order mark is skipped),
/// through the byte limit.
pub fn read_meta_with(path: &Path, limits: &ReadLimits) -> Result<MetaPatch, ScanFileError> {
    let io = |source: std::io::Error| ScanFileError::SidecarIo { path: path.into(), source };
    let fail = |e: InputError| match e {
        InputError::Io(source) => io(source),
        InputError::Limit(l) => io(std::io::Error::other(l)),
    };
    let input = Input::open(path, limits).map_err(fail)?;
    // JSON metadata starts with `{`: other first bytes (`/dev/zero`, a binary file) are
    // refused from the head alone, the rest is read through the byte limit.
    let head = strip_bom(input.head());
    let json_like = head.iter().find(|b| !b.is_ascii_whitespace()).is_none_or(|&b| b == b'{');
    let bytes = if json_like { input.read_all().map_err(fail)? } else { input.head().to_vec() };
    let text = std::str::from_utf8(strip_bom(&bytes)).map_err(|e| io(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))?;
    let mut patch: MetaPatch = serde_json::from_str(text).map_err(|e| match not_metadata_kind(text) {
        Some(kind) => ScanFileError::NotMetadata { path: path.into(), kind },
        None => ScanFileError::Sidecar {
            path: path.into(),
            line: e.line(),
            column: e.column(),
            message: e.to_string().split(" at line ").next().unwrap_or_default().to_string(),
        },
    })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    for file in [&mut patch.rgb, &mut patch.status].into_iter().flatten() {
        if file.is_relative() {
            *file = dir.join(&*file);
        }
    }
    Ok(patch)
}

/// Reads a scan: the matrix (NPY by content, else text), then metadata from the explicit
/// `meta` file or the sidecar, then `overrides` on top.
pub fn read_scan(path: &Path, meta: Option<&Path>, overrides: &MetaPatch) -> Result<Scan, ScanFileError> {
    read_scan_with(path, meta, overrides, &ImportOptions::default()).map(|(s, _)| s)
}

/// [`read_scan`] for every input format (recognised as [`InputFormat::detect`] says unless
/// `opts.format` forces one). Point clouds take their bin steps from `overrides`'
/// `theta_step_deg`/`z_step` (the sidecar's when the flags are absent), so those are not
/// applied a second time. Also returns what the importer found (None for matrices). The path
/// `-` reads an NPY scan from standard input (no sidecar: metadata comes from `meta`).
pub fn read_scan_with(path: &Path, meta: Option<&Path>, overrides: &MetaPatch, opts: &ImportOptions) -> Result<(Scan, Option<Imported>), ScanFileError> {
    let limits = &opts.limits;
    let stdin = path.as_os_str() == "-";
    let mut patch = match meta.map(Path::to_path_buf).or_else(|| if stdin { None } else { sidecar_of(path) }) {
        Some(p) => read_meta_with(&p, limits)?,
        None => MetaPatch::default(),
    };
    // One open: the head that tells the format is also the start of the data (a FIFO can be
    // read only once).
    let input = if stdin { Input::stdin(limits) } else { Input::open(path, limits) }.map_err(|e| MatrixError::from_input(e, path))?;
    let format = opts.format.unwrap_or_else(|| InputFormat::detect(path, input.head()));
    if stdin && InputFormat::sniff(input.head()) != Some(InputFormat::Npy) {
        let found = if input.head().is_empty() { "nothing".to_string() } else { format!("{:?}", format).to_lowercase() };
        return Err(ScanFileError::StdinFormat { found });
    }
    if overrides.rgb.is_some() {
        patch.rgb = overrides.rgb.clone();
    }
    let mut overrides = overrides.clone();
    let (m, imported) = match format {
        InputFormat::Npy => (read_npy_input(input, path, limits)?, None),
        InputFormat::Text => (read_text_input(input, path, limits)?, None),
        _ => {
            let mut o = *opts;
            if format.is_cloud() {
                o.bin.theta_step_deg = overrides.theta_step_deg.take().or(patch.theta_step_deg.take()).or(o.bin.theta_step_deg);
                o.bin.z_step = overrides.z_step.take().or(patch.z_step.take()).or(o.bin.z_step);
            }
            let side_depth = (patch.depth_scale.is_some() || patch.depth_offset.is_some())
                .then(|| DepthOptions { scale: patch.depth_scale.unwrap_or(1.0), offset: patch.depth_offset.unwrap_or(0.0) });
            let imp = import_input(input, path, format, &o, side_depth)?;
            (imp.matrix.clone(), Some(imp))
        }
    };
    let mut scan_meta = ScanMeta::default();
    if let Some(imp) = &imported {
        imp.meta.apply(&mut scan_meta);
    }
    patch.apply(&mut scan_meta);
    overrides.apply(&mut scan_meta);
    let scan_err = |source| ScanFileError::Scan { path: path.into(), source };
    let mut scan = Scan::new(m.rows, m.cols, m.data, scan_meta).map_err(scan_err)?;
    if let Some(rgb) = &patch.rgb {
        let (r, c, px) = read_npy_rgb_with(rgb, limits)?;
        scan = scan.with_rgb(r, c, px).map_err(scan_err)?;
    } else if let Some(px) = imported.as_ref().and_then(|i| i.rgb.clone()) {
        scan = scan.with_rgb(m.rows, m.cols, px).map_err(scan_err)?;
    }
    if let Some(sp) = &patch.status {
        let status = read_status_with(sp, m.rows, m.cols, limits)?;
        scan = scan.with_status(status).map_err(|source| ScanFileError::Scan { path: sp.clone(), source })?;
    }
    Ok((scan, imported))
}

/// Reads a status file (`NAME.status.npy`: a rows × cols integer NPY of status codes) for a
/// scan of the given shape.
pub fn read_status_with(path: &Path, rows: usize, cols: usize, limits: &ReadLimits) -> Result<Vec<SampleStatus>, ScanFileError> {
    let m = read_npy_labels_with(path, limits)?;
    let bad = |reason: String| ScanFileError::Status { path: path.into(), reason };
    if (m.rows, m.cols) != (rows, cols) {
        return Err(bad(format!("it is {}×{}, the scan {rows}×{cols}", m.rows, m.cols)));
    }
    m.data
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            let code = (v.fract() == 0.0 && (0.0..=255.0).contains(&v)).then_some(v as u8);
            code.and_then(SampleStatus::from_code)
                .ok_or_else(|| bad(format!("value {v} at (row {}, column {}) is not a status code (0 valid, 1 void, 2 filled, 3 replaced)", k / cols, k % cols)))
        })
        .collect()
}
