//! numpy ⇄ library conversions: vertex and colour buffers handed over without a copy, faces
//! grouped by corner count, matrices, status masks, and JSON values as Python objects.

use numpy::ndarray::Array2;
use numpy::PyArray2;
use orgmesh::{PolyList, PolyMesh, Scan};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::BTreeMap;

/// `Vec<[T; N]>` as `Vec<T>` of `N` times the length, reusing the allocation (no copy).
fn flatten<T: Copy, const N: usize>(v: Vec<[T; N]>) -> Vec<T> {
    let mut v = std::mem::ManuallyDrop::new(v);
    let (ptr, len, cap) = (v.as_mut_ptr(), v.len(), v.capacity());
    // SAFETY: `[T; N]` has `T`'s alignment and `N` times its size, so an allocation of `cap`
    // arrays is exactly the layout of `cap * N` elements that the new `Vec` will free; the
    // first `len * N` elements are initialised; `v` is not dropped (ManuallyDrop).
    unsafe { Vec::from_raw_parts(ptr.cast::<T>(), len * N, cap * N) }
}

/// An n×3 numpy array owning `flat`'s buffer, made read-only (the measures computed from the
/// data must stay true of it).
fn rows3<'py, T: numpy::Element>(py: Python<'py>, flat: Vec<T>) -> PyResult<Bound<'py, PyArray2<T>>> {
    let n = flat.len() / 3;
    let arr = Array2::from_shape_vec((n, 3), flat).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let a = PyArray2::from_owned_array(py, arr);
    let kw = PyDict::new(py);
    kw.set_item("write", false)?;
    a.call_method("setflags", (), Some(&kw))?;
    Ok(a)
}

/// Vertex positions (n×3 float64) and optional colours (n×3 uint8) as numpy arrays.
pub type MeshArrays = (Py<PyArray2<f64>>, Option<Py<PyArray2<u8>>>);

/// Positions and colours as numpy arrays that own the library's buffers.
pub fn mesh_arrays(py: Python<'_>, positions: Vec<[f64; 3]>, colors: Option<Vec<[u8; 3]>>) -> PyResult<MeshArrays> {
    let v = rows3(py, flatten(positions))?.unbind();
    let c = colors.map(|c| rows3(py, flatten(c)).map(Bound::unbind)).transpose()?;
    Ok((v, c))
}

/// `{corners: (k × corners) int64}`, each group in face order.
pub fn faces_by_size(py: Python<'_>, faces: &PolyList) -> PyResult<Py<PyDict>> {
    let groups = py.detach(|| {
        let mut g: BTreeMap<usize, Vec<i64>> = BTreeMap::new();
        for f in faces.iter() {
            g.entry(f.len()).or_default().extend(f.iter().map(|&v| i64::from(v)));
        }
        g
    });
    let d = PyDict::new(py);
    for (n, flat) in groups {
        let k = flat.len() / n;
        let arr = Array2::from_shape_vec((k, n), flat).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        d.set_item(n, PyArray2::from_owned_array(py, arr))?;
    }
    Ok(d.unbind())
}

/// True when every vertex is a corner of some face (no hexagon centres to drop).
pub fn all_vertices_used(mesh: &PolyMesh) -> bool {
    let mut used = vec![false; mesh.positions.len()];
    for f in mesh.faces.iter() {
        for &v in f {
            used[v as usize] = true;
        }
    }
    used.iter().all(|&u| u)
}

/// A rows×cols float64 array owning `data`.
pub fn matrix<'py>(py: Python<'py>, rows: usize, cols: usize, data: Vec<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let arr = Array2::from_shape_vec((rows, cols), data).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(PyArray2::from_owned_array(py, arr))
}

/// The status codes of a scan's samples as a rows×cols uint8 array.
pub fn status_matrix<'py>(py: Python<'py>, scan: &Scan) -> PyResult<Bound<'py, PyArray2<u8>>> {
    let codes: Vec<u8> = scan.status().iter().map(|s| s.code()).collect();
    let arr = Array2::from_shape_vec((scan.rows(), scan.cols()), codes).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(PyArray2::from_owned_array(py, arr))
}

/// The colour of a scan as a rows×cols×3 uint8 array, if it has one.
pub fn rgb_array<'py>(py: Python<'py>, scan: &Scan) -> PyResult<Option<Bound<'py, numpy::PyArray3<u8>>>> {
    let Some(rgb) = scan.rgb() else { return Ok(None) };
    let flat: Vec<u8> = rgb.iter().flatten().copied().collect();
    let arr = numpy::ndarray::Array3::from_shape_vec((scan.rows(), scan.cols(), 3), flat).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(Some(numpy::PyArray3::from_owned_array(py, arr)))
}

/// A JSON value as the Python object `json.loads` makes of it (dicts, lists, floats, None).
pub fn to_json_object(py: Python<'_>, v: &serde_json::Value) -> PyResult<Py<PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}
