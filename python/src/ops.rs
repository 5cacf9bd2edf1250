//! The functions beside `reconstruct`: scan readers (`read_scan`, `import_cloud`), the
//! virtual scanner (`scan_mesh`), the matrix operators (`filter`, `modify`, `fill_voids`) and
//! `fragment`. Each takes and returns numpy arrays plus the metadata dict of `meta.rs`.

use crate::convert::{matrix, rgb_array, status_matrix, to_json_object};
use crate::meta::{meta_dict, patch_from_kwargs, scan_from_arrays};
use crate::{mesh_io_err, mode_of, os_err, user_err, Mesh};
use numpy::{PyArray2, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use orgmesh::io::import::{ImportOptions, InputFormat};
use orgmesh::io::pointcloud::BinOptions;
use orgmesh::io::scan_file::{read_scan_with, MetaPatch, ScanFileError};
use orgmesh::io::ReadLimits;
use orgmesh::ops::kernels::{Kernel, UserKernel};
use orgmesh::ops::modify::{ModifySpec, Target};
use orgmesh::ops::{changes, run_step, Step};
use orgmesh::{analyze, Axis, NoiseOptions, Scan, ScanOptions, VoidPolicy};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::path::{Path, PathBuf};

/// A scan-file error: OS failures as `OSError`, the rest as `OrgmeshError`.
fn scan_file_err(e: ScanFileError) -> PyErr {
    use orgmesh::io::import::ImportError;
    use orgmesh::io::MatrixError;
    let io = match &e {
        ScanFileError::Matrix(MatrixError::Io { error, .. }) | ScanFileError::SidecarIo { source: error, .. } | ScanFileError::Import(ImportError::Io { error, .. }) => Some(error),
        _ => None,
    };
    match io {
        Some(error) => os_err(e.to_string(), error),
        None => user_err(e),
    }
}

fn limits(max_bytes: Option<u64>, max_samples: Option<u64>) -> ReadLimits {
    let d = ReadLimits::default();
    ReadLimits { max_bytes: max_bytes.unwrap_or(d.max_bytes), max_samples: max_samples.unwrap_or(d.max_samples), ..d }
}

/// `(radii, meta, status)`: rows×cols float64 radii, the metadata dict, rows×cols uint8 codes.
type ScanTuple<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyDict>, Bound<'py, PyArray2<u8>>);
/// `(radii, status, log)` of an operator.
type OpResult<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<u8>>, Py<PyAny>);

/// `(radii, meta, status)` of a scan; `meta` holds `rgb` too, so `reconstruct(radii,
/// mask=status, **meta)` rebuilds the scan.
fn scan_tuple<'py>(py: Python<'py>, scan: &Scan) -> PyResult<ScanTuple<'py>> {
    let radii = matrix(py, scan.rows(), scan.cols(), scan.radii().to_vec())?;
    let meta = meta_dict(py, &scan.meta)?;
    meta.set_item("rgb", rgb_array(py, scan)?)?;
    Ok((radii, meta, status_matrix(py, scan)?))
}

fn input_format(name: &str) -> PyResult<InputFormat> {
    Ok(match name.trim().to_ascii_lowercase().as_str() {
        "npy" => InputFormat::Npy,
        "text" | "txt" => InputFormat::Text,
        "cyberware" => InputFormat::Cyberware,
        "ply" => InputFormat::Ply,
        "xyz" | "pts" => InputFormat::Xyz,
        "pcd" => InputFormat::Pcd,
        "png" => InputFormat::Png,
        "tiff" | "tif" => InputFormat::Tiff,
        other => return Err(user_err(format!("format {other:?} is not one of npy, text, cyberware, ply, xyz, pcd, png, tiff"))),
    })
}

/// Reads a scan file as `orgmesh reconstruct` does: an NPY or text matrix, a Cyberware file,
/// a point cloud or a depth image, with its sidecar `NAME.json` (or `meta`) and the colour and
/// status files that names. Returns `(radii, meta, status)`: rows×cols float64 radii (voids as
/// given, usually NaN), the metadata dict (the keywords of `reconstruct`, and `rgb`), and the
/// rows×cols uint8 status codes.
#[pyfunction]
#[pyo3(signature = (path, *, meta = None, format = None, max_bytes = None, max_samples = None))]
fn read_scan<'py>(
    py: Python<'py>,
    path: PathBuf,
    meta: Option<PathBuf>,
    format: Option<&str>,
    max_bytes: Option<u64>,
    max_samples: Option<u64>,
) -> PyResult<ScanTuple<'py>> {
    let opts = ImportOptions { format: format.map(input_format).transpose()?, limits: limits(max_bytes, max_samples), ..ImportOptions::default() };
    let (scan, _) = py.detach(|| read_scan_with(&path, meta.as_deref(), &MetaPatch::default(), &opts)).map_err(scan_file_err)?;
    scan_tuple(py, &scan)
}

/// An axis from `(px, py, pz, dx, dy, dz)` or a direction `(dx, dy, dz)` through `default`.
fn axis_of(v: &[f64], default_point: [f64; 3]) -> PyResult<Axis> {
    if v.iter().any(|x| !x.is_finite()) {
        return Err(user_err(format!("axis {v:?} has a value that is not finite")));
    }
    match v.len() {
        3 => Ok(Axis { point: default_point, direction: [v[0], v[1], v[2]] }),
        6 => Ok(Axis { point: [v[0], v[1], v[2]], direction: [v[3], v[4], v[5]] }),
        n => Err(user_err(format!("axis has {n} numbers; give (px, py, pz, dx, dy, dz) or a direction (dx, dy, dz)"))),
    }
}

/// Imports a scanner file (point cloud PLY/XYZ/PTS/PCD, Cyberware, PNG/TIFF depth image) into
/// a scan, as `orgmesh import` does: clouds are binned about `axis` (fitted by least squares
/// when `axis_fit`), at `theta_step`/`z_step` or steps aiming at `points_per_bin` points per
/// bin. Returns `(radii, meta, status, info)`; `info` holds the format, the points read, the
/// points per bin (`counts`, rows×cols uint32 as float64) and the axis fit.
#[pyfunction]
#[pyo3(signature = (path, *, axis = None, axis_fit = false, points_per_bin = None, theta_step = None, z_step = None, format = None, window = false,
    depth_scale = None, depth_offset = None, meta = None, max_bytes = None, max_samples = None))]
#[allow(clippy::too_many_arguments)]
fn import_cloud<'py>(
    py: Python<'py>,
    path: PathBuf,
    axis: Option<Vec<f64>>,
    axis_fit: bool,
    points_per_bin: Option<f64>,
    theta_step: Option<f64>,
    z_step: Option<f64>,
    format: Option<&str>,
    window: bool,
    depth_scale: Option<f64>,
    depth_offset: Option<f64>,
    meta: Option<PathBuf>,
    max_bytes: Option<u64>,
    max_samples: Option<u64>,
) -> PyResult<Bound<'py, PyTuple>> {
    let mut bin = BinOptions::default();
    if let Some(a) = axis {
        bin.axis = axis_of(&a, bin.axis.point)?;
    }
    if let Some(p) = points_per_bin {
        bin.points_per_bin = p;
    }
    let depth = (depth_scale.is_some() || depth_offset.is_some())
        .then(|| orgmesh::io::depth::DepthOptions { scale: depth_scale.unwrap_or(1.0), offset: depth_offset.unwrap_or(0.0) });
    let opts = ImportOptions {
        format: format.map(input_format).transpose()?,
        cyberware: orgmesh::io::cyberware::CyberwareOptions { window },
        bin,
        axis_fit,
        depth,
        limits: limits(max_bytes, max_samples),
    };
    let overrides = MetaPatch { theta_step_deg: theta_step, z_step, ..MetaPatch::default() };
    let (scan, imported) = py.detach(|| read_scan_with(&path, meta.as_deref(), &overrides, &opts)).map_err(scan_file_err)?;
    let (radii, meta, status) = scan_tuple(py, &scan)?;
    let info = PyDict::new(py);
    if let Some(imp) = &imported {
        info.set_item("format", format!("{:?}", imp.format).to_ascii_lowercase())?;
        info.set_item("points", imp.points)?;
        let counts = imp.counts.as_ref().map(|c| matrix(py, scan.rows(), scan.cols(), c.iter().map(|&n| f64::from(n)).collect())).transpose()?;
        info.set_item("counts", counts)?;
        let fit = imp.axis_fit.as_ref().map(|f| {
            let d = PyDict::new(py);
            d.set_item("point", f.axis.point.to_vec())?;
            d.set_item("direction", f.axis.direction.to_vec())?;
            d.set_item("rms", f.rms)?;
            d.set_item("slices", f.slices)?;
            Ok::<_, PyErr>(d)
        });
        info.set_item("axis_fit", fit.transpose()?)?;
    } else {
        info.set_item("format", "matrix")?;
    }
    PyTuple::new(py, [radii.into_any(), meta.into_any(), status.into_any(), info.into_any()])
}

/// Virtually scans a closed mesh (a `Mesh` or a mesh file) about an axis into a range matrix,
/// as `orgmesh scan` does: `rows`×`cols` first-hit radii (object: from outside toward the
/// axis; scene: from the axis outward), with optional sensor defects. `axis`: (px, py, pz, dx,
/// dy, dz), or a direction (dx, dy, dz) through the surface's area-weighted centroid (default
/// +z). Returns `(radii, meta, info)`: `info` has the axis frame (`origin`, `e1`, `e2`, `e3`:
/// world = origin + x·e1 + y·e2 + z·e3), the noise-free radii `clean` and the hit counts.
#[pyfunction]
#[pyo3(signature = (mesh, rows, cols, *, axis = None, mode = "object", z_range = None, theta0 = 0.0, noise = 0.0, spikes = 0.0, spike_scale = 0.5,
    dropouts = 0.0, blur = 0, seed = 0, units = String::from("mm")))]
#[allow(clippy::too_many_arguments)]
fn scan_mesh<'py>(
    py: Python<'py>,
    mesh: &Bound<'py, PyAny>,
    rows: usize,
    cols: usize,
    axis: Option<Vec<f64>>,
    mode: &str,
    z_range: Option<(f64, f64)>,
    theta0: f64,
    noise: f64,
    spikes: f64,
    spike_scale: f64,
    dropouts: f64,
    blur: usize,
    seed: u64,
    units: String,
) -> PyResult<Bound<'py, PyTuple>> {
    let poly = match mesh.cast::<Mesh>() {
        Ok(m) => m.get().to_poly(py)?,
        Err(_) => {
            let path: PathBuf = mesh.extract()?;
            py.detach(|| orgmesh::io::read_mesh(&path)).map_err(mesh_io_err)?
        }
    };
    let mode = mode_of(mode)?;
    let v = py.detach(|| -> PyResult<_> {
        let axis = match axis {
            None => Axis::through_centroid(&poly, [0.0, 0.0, 1.0]),
            Some(a) if a.len() == 3 => Axis::through_centroid(&poly, [a[0], a[1], a[2]]),
            Some(a) => axis_of(&a, [0.0; 3])?,
        };
        let opts = ScanOptions {
            axis,
            rows,
            cols,
            z_range,
            theta0_deg: theta0,
            mode,
            noise: NoiseOptions { sigma: noise, spike_prob: spikes, spike_scale, dropout_prob: dropouts, blur_rows: blur, seed },
            units,
        };
        orgmesh::scan_mesh(&poly, &opts).map_err(user_err)
    })?;
    if v.stats.hits == 0 {
        return Err(user_err(format!("no ray hit the mesh ({} rays): check axis, z_range and the mesh's units", v.stats.misses)));
    }
    let (radii, meta, _) = scan_tuple(py, &v.scan)?;
    let info = PyDict::new(py);
    info.set_item("origin", v.frame.origin.to_vec())?;
    for (k, e) in ["e1", "e2", "e3"].iter().zip(v.frame.basis) {
        info.set_item(*k, e.to_vec())?;
    }
    info.set_item("clean", matrix(py, v.scan.rows(), v.scan.cols(), v.clean)?)?;
    info.set_item("stats", to_json_object(py, &serde_json::to_value(v.stats).unwrap_or_default())?)?;
    PyTuple::new(py, [radii.into_any(), meta.into_any(), info.into_any()])
}

/// One operator: a spec string as `orgmesh filter --op` takes it (denoise, spikes[:K],
/// mean:N, median:N, gauss:SIGMA[mm], bilateral:SIGMA[mm][,RANGE], kernel:FILE) or a 2-D
/// float array of odd sides (a user kernel's weights).
fn step_of(op: &Bound<'_, PyAny>) -> PyResult<(String, Step)> {
    if let Ok(spec) = op.extract::<String>() {
        if let Some(file) = spec.trim().strip_prefix("kernel:") {
            let path = Path::new(file);
            let m = orgmesh::io::read_matrix_with(path, &ReadLimits::default()).map_err(user_err)?;
            let k = UserKernel::new(m.rows, m.cols, m.data).map_err(|e| user_err(format!("{}: {e}", path.display())))?;
            return Ok((spec, Step::Kernel(Kernel::User(k))));
        }
        let step = spec.parse::<Step>().map_err(user_err)?;
        return Ok((spec, step));
    }
    let w: PyReadonlyArray2<'_, f64> = op.extract().map_err(|_| user_err("an operator is a spec string (e.g. \"median:5\") or a 2-D float64 weight array"))?;
    let (r, c) = (w.shape()[0], w.shape()[1]);
    let k = UserKernel::new(r, c, w.as_array().iter().copied().collect()).map_err(user_err)?;
    Ok((format!("kernel {r}×{c}"), Step::Kernel(Kernel::User(k))))
}

/// Runs matrix operators on a scan, in order (default: the denoise pipeline), then fills its
/// voids by `inpaint` (a void policy: "inpaint", "interpolate", "constant:R") when given — as
/// `orgmesh filter` does. The face listing of any reconstruction is unchanged. Returns
/// `(radii, status, steps)`: `steps` is one dict per operator (`step`, `changed`,
/// `max_change`, `spikes`) and, with `inpaint`, a last one for the fill.
#[pyfunction]
#[pyo3(signature = (radii, ops = None, *, inpaint = None, rgb = None, mask = None, **meta))]
fn filter<'py>(
    py: Python<'py>,
    radii: PyReadonlyArray2<'py, f64>,
    ops: Option<Vec<Bound<'py, PyAny>>>,
    inpaint: Option<&str>,
    rgb: Option<PyReadonlyArray3<'py, u8>>,
    mask: Option<PyReadonlyArray2<'py, u8>>,
    meta: Option<&Bound<'py, PyDict>>,
) -> PyResult<OpResult<'py>> {
    let (patch, _) = patch_from_kwargs(meta)?;
    let steps: Vec<(String, Step)> = match ops {
        None => vec![("denoise".into(), "denoise".parse::<Step>().map_err(user_err)?)],
        Some(list) => list.iter().map(step_of).collect::<PyResult<_>>()?,
    };
    let policy = inpaint.map(|p| p.parse::<VoidPolicy>().map_err(|e| user_err(format!("inpaint: {e}")))).transpose()?;
    let input = scan_from_arrays(&radii, rgb.as_ref(), mask.as_ref())?;
    let (scan, log) = py.detach(move || -> PyResult<_> {
        let mut scan = input.into_scan(&patch)?;
        let mut log = Vec::new();
        for (name, step) in &steps {
            let (next, r) = run_step(&scan, step).map_err(|e| user_err(format!("{name}: {e}")))?;
            let mut v = serde_json::to_value(r).unwrap_or_default();
            v["step"] = serde_json::json!(name);
            log.push(v);
            scan = next;
        }
        if let Some(p) = policy {
            let (filled, stats) = orgmesh::scan::voids::fill_voids(&scan, p).map_err(|e| user_err(format!("inpaint: {e}")))?;
            let mut v = serde_json::to_value(stats).unwrap_or_default();
            v["step"] = serde_json::json!("inpaint");
            log.push(v);
            scan = filled;
        }
        Ok((scan, serde_json::Value::Array(log)))
    })?;
    Ok((matrix(py, scan.rows(), scan.cols(), scan.radii().to_vec())?, status_matrix(py, &scan)?, to_json_object(py, &log)?))
}

/// Edits a scan's shape with an operator matrix centred at a sample, as `orgmesh modify`
/// does: `op` is PROFILE:RxC:AMOUNT (profiles sine, -sine, gauss, cos, flat; AMOUNT a fraction
/// of the radius such as +0.2, or a length with `mm`), centred at `at=(row, column)` or
/// `at_pos=(theta_degrees, z)`. Returns `(radii, status, changed)`: `changed` is
/// `{"changed": samples, "max_change": length}`.
#[pyfunction]
#[pyo3(signature = (radii, op, *, at = None, at_pos = None, rgb = None, mask = None, **meta))]
#[allow(clippy::too_many_arguments)]
fn modify<'py>(
    py: Python<'py>,
    radii: PyReadonlyArray2<'py, f64>,
    op: &str,
    at: Option<(usize, usize)>,
    at_pos: Option<(f64, f64)>,
    rgb: Option<PyReadonlyArray3<'py, u8>>,
    mask: Option<PyReadonlyArray2<'py, u8>>,
    meta: Option<&Bound<'py, PyDict>>,
) -> PyResult<OpResult<'py>> {
    let (patch, _) = patch_from_kwargs(meta)?;
    let spec: ModifySpec = op.parse().map_err(|e| user_err(format!("op: {e}")))?;
    let target = match (at, at_pos) {
        (Some((i, j)), None) => Target::Sample { i, j },
        (None, Some((theta_deg, z))) => Target::Position { theta_deg, z },
        _ => return Err(user_err("give the operator's centre as at=(row, column) or at_pos=(theta, z), one of them")),
    };
    let input = scan_from_arrays(&radii, rgb.as_ref(), mask.as_ref())?;
    let (scan, changed) = py.detach(move || -> PyResult<_> {
        let scan = input.into_scan(&patch)?;
        let out = orgmesh::ops::modify::modify(&scan, &spec, target).map_err(user_err)?;
        let (n, max) = changes(&scan, &out);
        Ok((out, serde_json::json!({ "changed": n, "max_change": max })))
    })?;
    Ok((matrix(py, scan.rows(), scan.cols(), scan.radii().to_vec())?, status_matrix(py, &scan)?, to_json_object(py, &changed)?))
}

/// The printable fragment a restored shape adds to a broken original scanned on the same
/// axis (`orgmesh fragment`): restored − original per ray, `clearance` left for the fit,
/// intervals thinner than `min_thickness` closed. `original_meta`/`restored_meta` are the
/// scans' metadata dicts (as `read_scan` returns them; `rgb` is ignored). Returns
/// `(mesh, parts, report)`: the whole fragment as a `Mesh`, one `Mesh` per connected part
/// (largest volume first), and the report (volume, area, contact_area, resampled,
/// uncovered_samples, parts' summaries).
#[pyfunction]
#[pyo3(signature = (original, restored, *, clearance = 0.0, min_thickness = 0.0, max_tilt_factor = 4.0, mode = "object", original_mask = None,
    restored_mask = None, original_meta = None, restored_meta = None))]
#[allow(clippy::too_many_arguments)]
fn fragment<'py>(
    py: Python<'py>,
    original: PyReadonlyArray2<'py, f64>,
    restored: PyReadonlyArray2<'py, f64>,
    clearance: f64,
    min_thickness: f64,
    max_tilt_factor: f64,
    mode: &str,
    original_mask: Option<PyReadonlyArray2<'py, u8>>,
    restored_mask: Option<PyReadonlyArray2<'py, u8>>,
    original_meta: Option<Bound<'py, PyDict>>,
    restored_meta: Option<Bound<'py, PyDict>>,
) -> PyResult<(Mesh, Vec<Mesh>, Py<PyAny>)> {
    let strip = |d: Option<Bound<'py, PyDict>>| -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(d) = d else { return Ok(None) };
        let c = d.copy()?;
        if c.contains("rgb")? {
            c.del_item("rgb")?;
        }
        Ok(Some(c))
    };
    let (pa, _) = patch_from_kwargs(strip(original_meta)?.as_ref())?;
    let (pb, _) = patch_from_kwargs(strip(restored_meta)?.as_ref())?;
    let mode = mode_of(mode)?;
    let a = scan_from_arrays(&original, None, original_mask.as_ref())?;
    let b = scan_from_arrays(&restored, None, restored_mask.as_ref())?;
    let frag = py.detach(move || -> PyResult<_> {
        let (a, b) = (a.into_scan(&pa)?, b.into_scan(&pb)?);
        let reconstruct = orgmesh::ReconstructOptions { mode, ..orgmesh::ReconstructOptions::default() };
        let opts = orgmesh::restore::FragmentOptions { clearance, min_thickness, max_tilt_factor, reconstruct };
        orgmesh::restore::fragment(&a, &b, &opts).map_err(user_err)
    })?;
    let r = &frag.report;
    let parts: Vec<serde_json::Value> = frag.parts.iter().map(|p| serde_json::to_value(p.summary()).unwrap_or_default()).collect();
    let report = serde_json::json!({
        "units": frag.original.scan.meta.units, "mode": mode.name(), "clearance": clearance, "min_thickness": min_thickness,
        "resampled": frag.resampled, "uncovered_samples": frag.uncovered, "volume": r.volume, "area": r.area, "contact_area": frag.contact_area,
        "vertices": r.vertices, "faces": r.faces, "condition": r.condition, "closed": r.closed(), "oriented": r.oriented(), "manifold": r.manifold(),
        "components": r.components, "parts": parts,
    });
    let report = to_json_object(py, &report)?;
    let whole = Mesh::from_poly(py, frag.mesh, frag.report)?;
    let parts = frag.parts.into_iter().map(|p| Mesh::from_poly(py, p.mesh, p.report)).collect::<PyResult<Vec<_>>>()?;
    Ok((whole, parts, report))
}

/// Checks a mesh as a solid, as `orgmesh check --json` does (self-intersections included):
/// the report dict, with `solid` True for a valid solid.
#[pyfunction]
fn check(py: Python<'_>, mesh: PyRef<'_, Mesh>) -> PyResult<Py<PyAny>> {
    let poly = mesh.to_poly(py)?;
    let r = py.detach(|| analyze(&poly));
    let mut v = serde_json::to_value(&r).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    v["closed"] = serde_json::json!(r.closed());
    v["oriented"] = serde_json::json!(r.oriented());
    v["manifold"] = serde_json::json!(r.manifold());
    v["solid"] = serde_json::json!(r.is_solid());
    to_json_object(py, &v)
}

/// Adds this module's functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_scan, m)?)?;
    m.add_function(wrap_pyfunction!(import_cloud, m)?)?;
    m.add_function(wrap_pyfunction!(scan_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(filter, m)?)?;
    m.add_function(wrap_pyfunction!(modify, m)?)?;
    m.add_function(wrap_pyfunction!(fragment, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    Ok(())
}
