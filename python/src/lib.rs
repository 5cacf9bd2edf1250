//! `orgmesh._orgmesh`: the Python extension module (pyo3) over the orgmesh library.
//!
//! Owns the translation between numpy arrays and the library's types, the Python classes
//! [`Mesh`] and [`Solid`], and the error mapping. No reconstruction logic lives here: every
//! figure comes from the library, as the CLI's do. Heavy calls run with the GIL released
//! (`Python::detach`); vertex arrays are handed to numpy without a copy (the Rust `Vec`
//! becomes the array's buffer); face arrays are built once per access group (they are
//! regrouped by polygon size, which needs a pass anyway).

mod convert;
mod meta;
mod ops;
mod save;

use convert::{faces_by_size, mesh_arrays, to_json_object};
use meta::{scan_from_arrays, MetaArgs};
use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use orgmesh::io::ReadLimits;
use orgmesh::mesh::FaceTag;
use orgmesh::solid::validity::MeshReport;
use orgmesh::{analyze, CapStyle, MeshKind, Mode, PolyList, PolyMesh, ReconstructError, ReconstructOptions, Reconstruction, Regions, VoidPolicy};
use pyo3::exceptions::{PyFileNotFoundError, PyImportError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::OnceLock;

pyo3::create_exception!(
    orgmesh,
    OrgmeshError,
    PyValueError,
    "An input orgmesh refuses (a scan, an option, a file): the message is the library's sentence, naming the value."
);

/// A user-input error carrying the library's sentence.
pub(crate) fn user_err(e: impl std::fmt::Display) -> PyErr {
    OrgmeshError::new_err(e.to_string())
}

/// An operating-system error (a file that cannot be opened or written), with the library's
/// sentence: `FileNotFoundError` when the file is missing, else `OSError`.
pub(crate) fn os_err(message: String, error: &std::io::Error) -> PyErr {
    match error.kind() {
        std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
        _ => PyOSError::new_err(message),
    }
}

/// A mesh-file error: OS failures as `OSError`, content errors as [`OrgmeshError`].
pub(crate) fn mesh_io_err(e: orgmesh::io::MeshIoError) -> PyErr {
    match &e {
        orgmesh::io::MeshIoError::Io { error, .. } => os_err(e.to_string(), error),
        _ => user_err(e),
    }
}

/// A reconstruction error: the assembly's internal failures as `RuntimeError` (they are bugs
/// to report), everything the input causes as [`OrgmeshError`].
fn reconstruct_err(e: ReconstructError) -> PyErr {
    match e {
        ReconstructError::Assembly(_) | ReconstructError::Invalid(_) => PyRuntimeError::new_err(e.to_string()),
        e => user_err(e),
    }
}

/// The mesh kind named `name` (the CLI's `--mesh` values; `_` may stand for `-`).
fn mesh_kind(name: &str) -> PyResult<MeshKind> {
    Ok(match name.trim().to_ascii_lowercase().replace('_', "-").as_str() {
        "quad" => MeshKind::Quad,
        "tri" => MeshKind::Tri,
        "tri-alt" => MeshKind::TriAlt,
        "hex" => MeshKind::Hex,
        "trapezoid" => MeshKind::Trapezoid,
        "rhombus" => MeshKind::Rhombus,
        "mixed" => MeshKind::Mixed,
        _ => return Err(user_err(format!("kind {name:?} is not a mesh kind (quad, tri, tri-alt, hex, trapezoid, rhombus or mixed)"))),
    })
}

/// `"object"` or `"scene"`.
pub(crate) fn mode_of(name: &str) -> PyResult<Mode> {
    match name.trim().to_ascii_lowercase().as_str() {
        "object" => Ok(Mode::Object),
        "scene" => Ok(Mode::Scene),
        _ => Err(user_err(format!("mode {name:?} is neither \"object\" nor \"scene\""))),
    }
}

/// A polygon mesh whose vertex positions live in a numpy array.
///
/// `vertices` (n×3 float64, read-only: the measures below belong to these positions) is the
/// buffer the library produced, handed over without a copy; `faces` groups the polygons by
/// corner count; `volume`, `area`, `condition` and `report` are the library's validity
/// analysis of this mesh. Returned by `read_mesh`, `Solid.triangulated` and the operators;
/// `Solid` extends it.
#[pyclass(subclass, module = "orgmesh", frozen)]
pub struct Mesh {
    vertices: Py<PyArray2<f64>>,
    colors: Option<Py<PyArray2<u8>>>,
    faces: PolyList,
    tags: Vec<FaceTag>,
    report: MeshReport,
    /// Where the vertex buffer was when Rust owned it (the no-copy check compares it with
    /// numpy's data pointer).
    buffer_address: usize,
    grouped: OnceLock<Py<PyDict>>,
}

impl Mesh {
    /// Moves `mesh`'s positions and colours into numpy arrays (no copy) and keeps its faces.
    pub(crate) fn from_poly(py: Python<'_>, mut mesh: PolyMesh, report: MeshReport) -> PyResult<Mesh> {
        let positions = std::mem::take(&mut mesh.positions);
        let buffer_address = positions.as_ptr() as usize;
        let (vertices, colors) = mesh_arrays(py, positions, mesh.colors.take())?;
        Ok(Mesh { vertices, colors, faces: mesh.faces, tags: mesh.tags, report, buffer_address, grouped: OnceLock::new() })
    }

    /// The mesh as the library's type: positions and colours copied out of numpy (writers
    /// need an owned `PolyMesh`; the copy costs far less than the write).
    pub(crate) fn to_poly(&self, py: Python<'_>) -> PyResult<PolyMesh> {
        let v = self.vertices.bind(py).readonly();
        let flat = v.as_slice().map_err(|e| PyRuntimeError::new_err(format!("vertex array: {e}")))?;
        let positions = flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let colors = match &self.colors {
            Some(c) => {
                let c = c.bind(py).readonly();
                let flat = c.as_slice().map_err(|e| PyRuntimeError::new_err(format!("colour array: {e}")))?;
                Some(flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
            }
            None => None,
        };
        Ok(PolyMesh { positions, colors, faces: self.faces.clone(), tags: self.tags.clone() })
    }
}

#[pymethods]
impl Mesh {
    /// Vertex positions, n×3 float64 (read-only; copy it to edit: `m.vertices.copy()`).
    #[getter]
    fn vertices(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.vertices.clone_ref(py)
    }

    /// Per-vertex colour, n×3 uint8, or None.
    #[getter]
    fn colors(&self, py: Python<'_>) -> Option<Py<PyArray2<u8>>> {
        self.colors.as_ref().map(|c| c.clone_ref(py))
    }

    /// Faces by corner count: `{3: (k×3 int64), 4: (m×4 int64), …}`, each array in the
    /// mesh's face order, counter-clockwise seen from outside. Built on first access.
    #[getter]
    fn faces(&self, py: Python<'_>) -> PyResult<Py<PyDict>> {
        if let Some(d) = self.grouped.get() {
            return Ok(d.clone_ref(py));
        }
        let d = faces_by_size(py, &self.faces)?;
        Ok(self.grouped.get_or_init(|| d).clone_ref(py))
    }

    /// Face corner counts in face order (int64), so `faces` can be put back in the file's order.
    #[getter]
    fn face_sizes<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<i64>> {
        let sizes: Vec<i64> = self.faces.iter().map(|f| f.len() as i64).collect();
        numpy::PyArray1::from_vec(py, sizes)
    }

    /// Number of faces (polygons).
    #[getter]
    fn face_count(&self) -> usize {
        self.faces.len()
    }

    /// Signed volume (positive for an outward-oriented closed solid).
    #[getter]
    fn volume(&self) -> f64 {
        self.report.volume
    }

    /// Surface area.
    #[getter]
    fn area(&self) -> f64 {
        self.report.area
    }

    /// The graded validity: "solid" for a closed, oriented, manifold mesh with positive volume,
    /// else the first grade it fails ("empty", "irregular", "vertex_manifold", "outward", …).
    #[getter]
    fn condition(&self) -> &'static str {
        self.report.condition.name()
    }

    /// The library's validity analysis as a dict (the keys of `orgmesh check --json`, less
    /// the file name); a `Solid` gives the reconstruction report instead.
    #[getter]
    fn report(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let mut v = serde_json::to_value(&self.report).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        v["closed"] = serde_json::json!(self.report.closed());
        v["oriented"] = serde_json::json!(self.report.oriented());
        v["manifold"] = serde_json::json!(self.report.manifold());
        v["solid"] = serde_json::json!(self.report.is_solid());
        to_json_object(py, &v)
    }

    /// Address of the vertex buffer when Rust allocated it; equal to
    /// `vertices.__array_interface__["data"][0]` because the array was not copied.
    #[getter]
    fn _buffer_address(&self) -> usize {
        self.buffer_address
    }

    /// Writes the mesh; the format is the extension's, as the CLI picks it: `.stl`, `.obj`,
    /// `.ply`, `.off`, `.3mf`, or `.step`/`.stp` (a faceted B-rep). `faces`: "triangles"
    /// (default; every reader loads them) or "polygons" (OBJ, PLY, OFF keep the polygons as
    /// they are). `ascii`: text STL/PLY. Returns what was written: `{"path", "format",
    /// "faces", "warnings", …}`; the file is written atomically (all or nothing).
    #[pyo3(signature = (path, *, faces = "triangles", ascii = false, units = "mm", step_faces = None))]
    fn save(&self, py: Python<'_>, path: std::path::PathBuf, faces: &str, ascii: bool, units: &str, step_faces: Option<usize>) -> PyResult<Py<PyAny>> {
        let polygons = save::faces_arg(faces)?;
        let mesh = self.to_poly(py)?;
        let job = save::SaveJob { path: &path, polygons, ascii, units, step_faces };
        let info = py.detach(|| save::save_mesh(&job, &mesh, None))?;
        to_json_object(py, &info)
    }

    /// This mesh as triangles (the library's triangulation, the one STL and 3MF receive).
    fn triangulated(&self, py: Python<'_>) -> PyResult<Mesh> {
        let mesh = self.to_poly(py)?;
        let (tri, report) = py.detach(|| {
            let t = mesh.triangulated();
            let r = analyze(&t);
            (t, r)
        });
        Mesh::from_poly(py, tri, report)
    }

    /// A `trimesh.Trimesh` of the triangulated mesh (needs `pip install trimesh`; imported
    /// on call). Vertices are shared with this mesh where trimesh keeps them as given.
    fn to_trimesh(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let trimesh = py
            .import("trimesh")
            .map_err(|e| PyImportError::new_err(format!("to_trimesh() needs the trimesh package (pip install trimesh): {e}")))?;
        let tri = self.triangulated(py)?;
        let faces = faces_by_size(py, &tri.faces)?;
        let kwargs = PyDict::new(py);
        kwargs.set_item("vertices", tri.vertices.bind(py))?;
        kwargs.set_item("faces", faces.bind(py).get_item(3)?.unwrap_or_else(|| numpy::PyArray2::<i64>::zeros(py, [0, 3], false).into_any()))?;
        kwargs.set_item("process", false)?;
        if let Some(c) = &tri.colors {
            kwargs.set_item("vertex_colors", c.bind(py))?;
        }
        Ok(trimesh.getattr("Trimesh")?.call((), Some(&kwargs))?.unbind())
    }

    /// An `open3d.geometry.TriangleMesh` of the triangulated mesh (needs `pip install open3d`;
    /// imported on call). Open3D copies the arrays into its own vectors.
    fn to_open3d(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let o3d = py
            .import("open3d")
            .map_err(|e| PyImportError::new_err(format!("to_open3d() needs the open3d package (pip install open3d): {e}")))?;
        let tri = self.triangulated(py)?;
        let np = py.import("numpy")?;
        let utility = o3d.getattr("utility")?;
        let faces = faces_by_size(py, &tri.faces)?;
        let triangles = faces.bind(py).get_item(3)?.unwrap_or_else(|| numpy::PyArray2::<i64>::zeros(py, [0, 3], false).into_any());
        let triangles = np.call_method1("ascontiguousarray", (triangles, "int32"))?;
        let vertices = utility.getattr("Vector3dVector")?.call1((tri.vertices.bind(py),))?;
        let tris = utility.getattr("Vector3iVector")?.call1((triangles,))?;
        let m = o3d.getattr("geometry")?.getattr("TriangleMesh")?.call1((vertices, tris))?;
        if let Some(c) = &tri.colors {
            let c = c.bind(py).call_method1("__truediv__", (255.0,))?;
            m.setattr("vertex_colors", utility.getattr("Vector3dVector")?.call1((c,))?)?;
        }
        Ok(m.unbind())
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let n = self.vertices.bind(py).shape()[0];
        format!("<orgmesh.Mesh {n} vertices, {} faces, volume {}, {}>", self.faces.len(), self.report.volume, self.report.condition.name())
    }
}

/// A reconstructed solid: a `Mesh` (the organized polygons: `vertices`, `faces`, `volume`,
/// `area`, `condition`) with the reconstruction's report and the scan as reconstructed
/// (`radii`, `status`: voids filled, border rows trimmed).
#[pyclass(extends = Mesh, module = "orgmesh", frozen)]
pub struct Solid {
    /// The reconstruction; its mesh's positions were moved into the base `Mesh`'s array when
    /// every vertex is a polygon corner (quads, triangles, rhombi), else (hexagon centres,
    /// which only the triangulation uses) kept here.
    rec: Reconstruction,
    /// `rec.mesh.positions` was moved out (and is the base's array).
    moved: bool,
    summary: serde_json::Value,
}

impl Solid {
    /// The library's full boundary mesh (positions restored from the array when they were
    /// moved out), for the writers that need the reconstruction (triangles, STEP, BEM).
    fn full_mesh(&self, base: &Mesh, py: Python<'_>) -> PyResult<PolyMesh> {
        if self.moved {
            base.to_poly(py)
        } else {
            Ok(self.rec.mesh.clone())
        }
    }
}

#[pymethods]
impl Solid {
    /// The reconstruction report: the keys of the CLI's `--report` JSON that describe the
    /// solid (rows, cols, mode, kind, closure, vertices, faces, faces_by_sides, volume, area,
    /// condition, closed, genus, voids_filled, warnings, …), plus `units`; the CLI adds the
    /// file names, `output_faces` and `seconds`.
    #[getter]
    fn report(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        to_json_object(py, &self.summary)
    }

    /// The warnings of the reconstruction, as sentences.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.rec.warnings.iter().map(|w| w.to_string()).collect()
    }

    /// The radii as reconstructed (rows×cols float64: voids filled, all-void border rows and
    /// sector columns trimmed).
    #[getter]
    fn radii<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        convert::matrix(py, self.rec.scan.rows(), self.rec.scan.cols(), self.rec.scan.radii().to_vec())
    }

    /// The status of each sample of `radii` (uint8 codes: 0 valid, 1 void, 2 filled, 3 replaced).
    #[getter]
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u8>>> {
        convert::status_matrix(py, &self.rec.scan)
    }

    /// Volume of the triangulated form (what STL and 3MF hold); equals `volume` unless
    /// hexagons are fanned around their centre samples there.
    #[getter]
    fn triangulated_volume(&self) -> f64 {
        self.rec.triangulated.volume
    }

    /// The solid as triangles (STL's and 3MF's form), hexagons fanned around their centres.
    fn triangulated(slf: PyRef<'_, Self>, py: Python<'_>) -> PyResult<Mesh> {
        let mesh = slf.full_mesh(slf.as_super(), py)?;
        let (tri, report) = py.detach(|| {
            let t = mesh.triangulated();
            let r = analyze(&t);
            (t, r)
        });
        Mesh::from_poly(py, tri, report)
    }

    /// Writes the solid; the format is the extension's, as `orgmesh reconstruct -o` picks it:
    /// `.stl .obj .ply .off .3mf`, `.step`/`.stp` (faceted B-rep, at most `step_faces` faces),
    /// or the BEM boundary mesh `.msh`/`.vtu` (decimated to about `bem_elements` faces of
    /// nearly equal area when given). `faces`: "triangles" (default) or "polygons" (OBJ, PLY,
    /// OFF; and quads in a boundary mesh). `ascii`: text STL/PLY. STL stores float32: a solid
    /// it cannot hold is re-centred along the axis (`stl_offset` in the result) or refused,
    /// as the CLI does. 3MF and STEP record the scan's unit. Returns `{"path", "format",
    /// "faces", "warnings", …}`; the file is written atomically.
    #[pyo3(signature = (path, *, faces = "triangles", ascii = false, step_faces = None, bem_elements = None))]
    fn save(slf: PyRef<'_, Self>, py: Python<'_>, path: std::path::PathBuf, faces: &str, ascii: bool, step_faces: Option<usize>, bem_elements: Option<usize>) -> PyResult<Py<PyAny>> {
        let polygons = save::faces_arg(faces)?;
        let base: &Mesh = slf.as_super();
        let units = slf.rec.scan.meta.units.clone();
        let job = save::SaveJob { path: &path, polygons, ascii, units: &units, step_faces };
        let info = if let Some(format) = save::bem_format(&path) {
            // The BEM writers read the reconstruction's mesh, which may lack its positions here.
            let mesh = slf.full_mesh(base, py)?;
            let rec = &slf.rec;
            py.detach(|| save::save_bem(&job, rec, &mesh, format, bem_elements))?
        } else {
            if bem_elements.is_some() {
                return Err(user_err(format!("bem_elements decimates a boundary mesh: give a .msh or .vtu path (not {})", path.display())));
            }
            // Polygon files get the compacted polygons (the base); triangle outputs the full mesh,
            // whose hexagon centres the fans need.
            let full = slf.full_mesh(base, py)?;
            let poly = if slf.moved { None } else { Some(base.to_poly(py)?) };
            py.detach(|| save::save_mesh(&job, poly.as_ref().unwrap_or(&full), Some(&full)))?
        };
        to_json_object(py, &info)
    }

    fn __repr__(slf: PyRef<'_, Self>, py: Python<'_>) -> String {
        let s = &slf.summary;
        let n = slf.as_super().vertices.bind(py).shape()[0];
        format!(
            "<orgmesh.Solid {}×{} {} {} scan: {n} vertices, {} faces, volume {}, {}>",
            s["rows"], s["cols"], s["kind"].as_str().unwrap_or(""), s["mode"].as_str().unwrap_or(""), slf.as_super().faces.len(), slf.rec.report.volume, slf.rec.report.condition.name()
        )
    }
}

/// Reconstructs a watertight solid from a radius matrix.
#[pyfunction]
#[pyo3(signature = (radii, *, theta_step = None, z_step = None, mode = None, kind = "quad", voids = "inpaint", rgb = None, mask = None,
    theta0 = None, z0 = None, closure = None, sampling = None, units = None, cutoff = None, max_range = None, full_turn_tolerance = None,
    cap = "fan", shell = None, hex_below = None, regions = None, watermark = None))]
#[allow(clippy::too_many_arguments)]
fn reconstruct(
    py: Python<'_>,
    radii: PyReadonlyArray2<'_, f64>,
    theta_step: Option<f64>,
    z_step: Option<f64>,
    mode: Option<&str>,
    kind: &str,
    voids: &str,
    rgb: Option<PyReadonlyArray3<'_, u8>>,
    mask: Option<PyReadonlyArray2<'_, u8>>,
    theta0: Option<f64>,
    z0: Option<f64>,
    closure: Option<&str>,
    sampling: Option<&str>,
    units: Option<String>,
    cutoff: Option<f64>,
    max_range: Option<f64>,
    full_turn_tolerance: Option<f64>,
    cap: &str,
    shell: Option<f64>,
    hex_below: Option<f64>,
    regions: Option<PyReadonlyArray2<'_, u8>>,
    watermark: Option<&str>,
) -> PyResult<Py<Solid>> {
    let meta = MetaArgs { theta_step, z_step, theta0, z0, closure, sampling, units, cutoff, max_range, full_turn_tolerance }.patch()?;
    let voids: VoidPolicy = voids.parse().map_err(|e| user_err(format!("voids: {e}")))?;
    let cap = match cap.trim().to_ascii_lowercase().as_str() {
        "fan" => CapStyle::Fan,
        "polygon" => CapStyle::Polygon,
        other => return Err(user_err(format!("cap {other:?} is neither \"fan\" nor \"polygon\""))),
    };
    let kind = mesh_kind(kind)?;
    let regions = match (regions, hex_below) {
        (Some(_), Some(_)) => return Err(user_err("give either regions or hex_below, not both")),
        (Some(map), None) => Some(Regions::Map(map.as_array().iter().map(|&x| u8::from(x != 0)).collect())),
        (None, Some(t)) => Some(Regions::HexBelowCurvature(t)),
        (None, None) => None,
    };
    let watermark = watermark.map(orgmesh::watermark::parse_hex).transpose().map_err(|e| user_err(format!("watermark: {e}")))?;
    let scan_mode = mode.map(mode_of).transpose()?;
    let input = scan_from_arrays(&radii, rgb.as_ref(), mask.as_ref())?;
    let opts = ReconstructOptions { mode: scan_mode.unwrap_or_default(), kind, voids, cap, shell, watermark, regions, ..ReconstructOptions::default() };
    let (mut rec, summary) = py.detach(move || -> PyResult<(Reconstruction, serde_json::Value)> {
        let scan = input.into_scan(&meta)?;
        let rec = orgmesh::reconstruct(&scan, &opts).map_err(reconstruct_err)?;
        let mut summary = serde_json::to_value(rec.summary()).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        summary["units"] = serde_json::json!(rec.scan.meta.units);
        Ok((rec, summary))
    })?;
    // Polygon outputs hold the mesh without unused vertices (hexagon centres): when there are
    // none the reconstruction's own buffer becomes the array, else the compacted copy does.
    let all_used = convert::all_vertices_used(&rec.mesh);
    let (poly, moved) = if all_used {
        // Nothing of the mesh is read from `rec` again (`full_mesh` rebuilds it from the base).
        let m = std::mem::take(&mut rec.mesh);
        (m, true)
    } else {
        (py.detach(|| rec.mesh.compacted()), false)
    };
    let base = Mesh::from_poly(py, poly, rec.report.clone())?;
    Py::new(py, PyClassInitializer::from(base).add_subclass(Solid { rec, moved, summary }))
}

/// Reads a mesh file (STL, OBJ, PLY, OFF, 3MF; the format from the content, then the
/// extension) and analyses it.
#[pyfunction]
#[pyo3(signature = (path, *, max_bytes = None, max_vertices = None, max_faces = None))]
fn read_mesh(py: Python<'_>, path: std::path::PathBuf, max_bytes: Option<u64>, max_vertices: Option<u64>, max_faces: Option<u64>) -> PyResult<Mesh> {
    let d = ReadLimits::default();
    let limits = ReadLimits { max_bytes: max_bytes.unwrap_or(d.max_bytes), max_vertices: max_vertices.unwrap_or(d.max_vertices), max_faces: max_faces.unwrap_or(d.max_faces), ..d };
    let (mesh, report) = py.detach(|| -> PyResult<_> {
        let m = orgmesh::io::read_mesh_with(&path, &limits).map_err(mesh_io_err)?;
        let r = analyze(&m);
        Ok((m, r))
    })?;
    Mesh::from_poly(py, mesh, report)
}

/// The module `orgmesh._orgmesh`.
#[pymodule]
fn _orgmesh(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("OrgmeshError", py.get_type::<OrgmeshError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Mesh>()?;
    m.add_class::<Solid>()?;
    m.add_function(wrap_pyfunction!(reconstruct, m)?)?;
    m.add_function(wrap_pyfunction!(read_mesh, m)?)?;
    ops::register(m)?;
    let codes = PyDict::new(py);
    for s in orgmesh::SampleStatus::ALL {
        codes.set_item(s.name(), s.code())?;
    }
    m.add("STATUS_CODES", codes)?;
    let kinds = PyList::new(py, ["quad", "tri", "tri-alt", "hex", "trapezoid", "rhombus", "mixed"])?;
    m.add("MESH_KINDS", kinds)?;
    Ok(())
}
