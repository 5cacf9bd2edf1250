//! Scan metadata from Python keywords and back, and scans from numpy arrays.
//!
//! The keywords are the sidecar's fields under short names (`theta_step` for
//! `theta_step_deg`, `theta0` for `theta0_deg`): `read_scan` returns them in a dict that
//! `reconstruct(radii, **meta)` and the operators take back unchanged, so a scan read here is
//! the scan the CLI reads from the same file.

use crate::user_err;
use numpy::{PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use orgmesh::io::scan_file::MetaPatch;
use orgmesh::scan::ClosureSpec;
use orgmesh::{SampleStatus, Sampling, Scan, ScanMeta};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The metadata keywords every scan-taking function accepts.
pub const META_KEYS: [&str; 11] = ["theta_step", "z_step", "theta0", "z0", "closure", "sampling", "units", "cutoff", "max_range", "full_turn_tolerance", "mode"];

/// Metadata keywords as given (None: the default underneath).
pub struct MetaArgs<'a> {
    pub theta_step: Option<f64>,
    pub z_step: Option<f64>,
    pub theta0: Option<f64>,
    pub z0: Option<f64>,
    pub closure: Option<&'a str>,
    pub sampling: Option<&'a str>,
    pub units: Option<String>,
    pub cutoff: Option<f64>,
    pub max_range: Option<f64>,
    pub full_turn_tolerance: Option<f64>,
}

impl MetaArgs<'_> {
    /// The patch these keywords make (names checked).
    pub fn patch(&self) -> PyResult<MetaPatch> {
        let closure = self
            .closure
            .map(|c| match c.trim().to_ascii_lowercase().as_str() {
                "auto" => Ok(ClosureSpec::Auto),
                "full" => Ok(ClosureSpec::Full),
                "sector" => Ok(ClosureSpec::Sector),
                other => Err(user_err(format!("closure {other:?} is not auto, full or sector"))),
            })
            .transpose()?;
        let sampling = self
            .sampling
            .map(|s| match s.trim().to_ascii_lowercase().as_str() {
                "sequential" => Ok(Sampling::Sequential),
                "interlaced" => Ok(Sampling::Interlaced),
                other => Err(user_err(format!("sampling {other:?} is neither sequential nor interlaced"))),
            })
            .transpose()?;
        Ok(MetaPatch {
            theta_step_deg: self.theta_step,
            theta0_deg: self.theta0,
            z_step: self.z_step,
            z0: self.z0,
            closure,
            sampling,
            units: self.units.clone(),
            cutoff: self.cutoff,
            max_range: self.max_range,
            full_turn_tolerance: self.full_turn_tolerance,
            ..MetaPatch::default()
        })
    }
}

/// Metadata keywords from a `**meta` dict; unknown keys are refused (a typo must not be
/// silently ignored). `mode` is returned apart: it is an option of the operation.
pub fn patch_from_kwargs(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<(MetaPatch, Option<String>)> {
    let Some(kw) = kwargs else { return Ok((MetaPatch::default(), None)) };
    for k in kw.keys() {
        let k: String = k.extract()?;
        if !META_KEYS.contains(&k.as_str()) {
            return Err(user_err(format!("unknown scan metadata keyword {k:?} (known: {})", META_KEYS.join(", "))));
        }
    }
    fn get<'py, T: FromPyObjectOwned<'py>>(kw: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<T>> {
        match kw.get_item(key)? {
            Some(v) if !v.is_none() => Ok(Some(v.extract().map_err(Into::into)?)),
            _ => Ok(None),
        }
    }
    let closure: Option<String> = get(kw, "closure")?;
    let sampling: Option<String> = get(kw, "sampling")?;
    let args = MetaArgs {
        theta_step: get(kw, "theta_step")?,
        z_step: get(kw, "z_step")?,
        theta0: get(kw, "theta0")?,
        z0: get(kw, "z0")?,
        closure: closure.as_deref(),
        sampling: sampling.as_deref(),
        units: get(kw, "units")?,
        cutoff: get(kw, "cutoff")?,
        max_range: get(kw, "max_range")?,
        full_turn_tolerance: get(kw, "full_turn_tolerance")?,
    };
    Ok((args.patch()?, get(kw, "mode")?))
}

/// A scan's metadata as the keywords above (plus `mode`, None when not recorded).
pub fn meta_dict<'py>(py: Python<'py>, m: &ScanMeta) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("theta_step", m.theta_step_deg)?;
    d.set_item("z_step", m.z_step)?;
    d.set_item("theta0", m.theta0_deg)?;
    d.set_item("z0", m.z0)?;
    let name = |v: serde_json::Value| v.as_str().unwrap_or_default().to_string();
    d.set_item("closure", name(serde_json::json!(m.closure)))?;
    d.set_item("sampling", name(serde_json::json!(m.sampling)))?;
    d.set_item("units", &m.units)?;
    d.set_item("cutoff", m.cutoff)?;
    d.set_item("max_range", m.max_range)?;
    d.set_item("full_turn_tolerance", m.full_turn_tolerance)?;
    d.set_item("mode", m.mode.map(|m| m.name()))?;
    Ok(d)
}

/// The arrays of a scan, copied out of numpy (the library's scan owns its samples), so that
/// the scan itself can be built with the GIL released.
pub struct ScanInput {
    rows: usize,
    cols: usize,
    radii: Vec<f64>,
    rgb: Option<Vec<[u8; 3]>>,
    status: Option<Vec<SampleStatus>>,
}

/// Reads `radii` (rows×cols float64), `rgb` (rows×cols×3 uint8) and `mask` (rows×cols uint8
/// status codes: 0 valid, 1 void, 2 filled, 3 replaced); shapes and codes are checked.
pub fn scan_from_arrays(radii: &PyReadonlyArray2<'_, f64>, rgb: Option<&PyReadonlyArray3<'_, u8>>, mask: Option<&PyReadonlyArray2<'_, u8>>) -> PyResult<ScanInput> {
    let [rows, cols] = [radii.shape()[0], radii.shape()[1]];
    let data: Vec<f64> = match radii.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => radii.as_array().iter().copied().collect(),
    };
    let rgb = match rgb {
        Some(c) => {
            let s = c.shape();
            if s[2] != 3 {
                return Err(user_err(format!("rgb must be rows×cols×3 uint8, got shape {s:?}")));
            }
            if (s[0], s[1]) != (rows, cols) {
                return Err(user_err(format!("the colour matrix is {}×{} but the radii are {rows}×{cols}", s[0], s[1])));
            }
            let flat: Vec<u8> = c.as_array().iter().copied().collect();
            Some(flat.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect())
        }
        None => None,
    };
    let status = match mask {
        Some(m) => {
            let s = m.shape();
            if (s[0], s[1]) != (rows, cols) {
                return Err(user_err(format!("the status mask is {}×{}; the scan is {rows}×{cols}", s[0], s[1])));
            }
            let codes = m.as_array();
            let mut out = Vec::with_capacity(rows * cols);
            for ((i, j), &c) in codes.indexed_iter() {
                out.push(SampleStatus::from_code(c).ok_or_else(|| user_err(format!("mask value {c} at (row {i}, column {j}) is not a status code (0 valid, 1 void, 2 filled, 3 replaced)")))?);
            }
            Some(out)
        }
        None => None,
    };
    Ok(ScanInput { rows, cols, radii: data, rgb, status })
}

impl ScanInput {
    /// The scan, with `patch` over the default metadata (as `read_scan` layers a sidecar).
    pub fn into_scan(self, patch: &MetaPatch) -> PyResult<Scan> {
        let mut meta = ScanMeta::default();
        patch.apply(&mut meta);
        let mut scan = Scan::new(self.rows, self.cols, self.radii, meta).map_err(user_err)?;
        if let Some(rgb) = self.rgb {
            scan = scan.with_rgb(self.rows, self.cols, rgb).map_err(user_err)?;
        }
        if let Some(status) = self.status {
            scan = scan.with_status(status).map_err(user_err)?;
        }
        Ok(scan)
    }
}
