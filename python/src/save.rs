//! `save()`: every writer of the library, picked by the extension as `orgmesh reconstruct -o`
//! picks it, with the CLI's guards (STL's float32 placement, the unit 3MF and STEP record).

use crate::{mesh_io_err, os_err, user_err};
use orgmesh::io::fem::FemFormat;
use orgmesh::io::{Encoding, MeshFormat, Unit, WriteOptions};
use orgmesh::{Mode, PolyMesh, Reconstruction};
use pyo3::prelude::*;
use serde_json::{json, Value};
use std::path::Path;

/// What `save` was asked for.
pub struct SaveJob<'a> {
    pub path: &'a Path,
    /// Polygons (else triangles) in OBJ/PLY/OFF, quads in a boundary mesh.
    pub polygons: bool,
    pub ascii: bool,
    /// The unit 3MF and STEP record.
    pub units: &'a str,
    /// Most faces of a faceted STEP (default: the library's budget).
    pub step_faces: Option<usize>,
}

/// `faces="triangles"|"polygons"` as a flag.
pub fn faces_arg(faces: &str) -> PyResult<bool> {
    match faces.trim().to_ascii_lowercase().as_str() {
        "triangles" => Ok(false),
        "polygons" => Ok(true),
        other => Err(user_err(format!("faces {other:?} is neither \"triangles\" nor \"polygons\""))),
    }
}

/// The boundary-mesh format of a path (`.msh`, `.vtu`), if it names one.
pub fn bem_format(path: &Path) -> Option<FemFormat> {
    FemFormat::from_extension(path).filter(|f| f.holds_boundary())
}

fn is_step(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("step") || e.eq_ignore_ascii_case("stp"))
}

fn write_err(path: &Path, e: std::io::Error) -> PyErr {
    os_err(format!("{}: {e}", path.display()), &e)
}

/// Writes `poly` (the polygons) or the triangulation of `full` (default `poly`: the mesh whose
/// hexagon centres the fans need) to `job.path`.
pub fn save_mesh(job: &SaveJob<'_>, poly: &PolyMesh, full: Option<&PolyMesh>) -> PyResult<Value> {
    let path = job.path;
    let full = full.unwrap_or(poly);
    let mut warnings: Vec<String> = Vec::new();
    if is_step(path) {
        use orgmesh::brep::{faceted_solid, FacetedOptions};
        use orgmesh::io::step::{current_time_stamp, step_unit, write_step_solids, StepMeta};
        let unit = step_unit(job.units).map_err(|e| user_err(format!("{}: {e}", path.display())))?;
        let d = FacetedOptions::default();
        let opts = FacetedOptions { max_faces: job.step_faces.unwrap_or(d.max_faces), ..d };
        let brep = faceted_solid(poly, &opts).map_err(|e| user_err(format!("{}: {e}", path.display())))?;
        let meta = StepMeta {
            name: path.file_stem().map_or("orgmesh solid".into(), |s| s.to_string_lossy().into_owned()),
            description: "orgmesh faceted solid".into(),
            file_name: path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
            time_stamp: current_time_stamp(),
            unit,
            ..StepMeta::default()
        };
        orgmesh::io::atomic::write_atomic(path, |w| write_step_solids(w, &brep.solids, &meta)).map_err(|e| write_err(path, e))?;
        let step = serde_json::to_value(brep.figures(unit)).unwrap_or_default();
        return Ok(json!({ "path": path.display().to_string(), "format": "STEP", "faces": "polygons", "warnings": warnings, "step": step }));
    }
    let format = MeshFormat::from_extension(path)
        .ok_or_else(|| user_err(format!("{}: unknown output format (use .stl, .obj, .ply, .off, .3mf, .step, .stp, .msh or .vtu)", path.display())))?;
    let mut unit = Unit::default();
    let mut stl_offset = None;
    let polygons = job.polygons && !format.triangles_only();
    let owned;
    let mesh = match format {
        MeshFormat::Stl => {
            let mut tri = full.triangulated();
            stl_offset = float32_placement(&mut tri, path, job.units, &mut warnings)?;
            owned = tri;
            &owned
        }
        MeshFormat::ThreeMf => {
            unit = Unit::from_units(job.units).map_err(|e| user_err(format!("{}: {e}", path.display())))?;
            owned = full.triangulated();
            float32_readers(&owned, path, &mut warnings);
            &owned
        }
        _ if polygons => poly,
        _ => {
            owned = full.triangulated();
            &owned
        }
    };
    if job.polygons && format.triangles_only() {
        warnings.push(format!("{}: {} holds triangles only; faces=\"polygons\" applies to OBJ, PLY and OFF", path.display(), format.name()));
    }
    let encoding = if job.ascii { Encoding::Ascii } else { Encoding::Binary };
    orgmesh::io::write_mesh(path, mesh, format, &WriteOptions { encoding, unit }).map_err(mesh_io_err)?;
    let mut info = json!({ "path": path.display().to_string(), "format": format.name(), "faces": if polygons { "polygons" } else { "triangles" },
        "written_faces": mesh.faces.len(), "warnings": warnings });
    if let Some(off) = stl_offset {
        info["stl_offset"] = json!(off);
    }
    Ok(info)
}

/// STL stores float32: the library's placement rule (re-centred along the axis when that
/// restores the solid, the offset returned and announced; refused otherwise), as the CLI's.
fn float32_placement(tri: &mut PolyMesh, path: &Path, units: &str, warnings: &mut Vec<String>) -> PyResult<Option<[f64; 3]>> {
    let placed = orgmesh::io::float32::place_for_stl(tri, &Default::default()).map_err(|e| user_err(format!("{}: {e}", path.display())))?;
    Ok(placed.map(|s| {
        warnings.push(format!("{}: {}", path.display(), s.warning(units)));
        s.offset
    }))
}

/// 3MF holds the doubles exactly, but float32 readers may not: announced, as the CLI does.
fn float32_readers(tri: &PolyMesh, path: &Path, warnings: &mut Vec<String>) {
    if let Some(w) = orgmesh::io::float32::float32_reader_warning(tri, &Default::default()) {
        warnings.push(format!("{}: {w}", path.display()));
    }
}

/// Writes the BEM boundary mesh of a reconstruction (`mesh`: its full boundary), full or
/// decimated to about `target` faces of nearly equal area — the CLI's `-o X.msh/X.vtu`.
pub fn save_bem(job: &SaveJob<'_>, rec: &Reconstruction, mesh: &PolyMesh, format: FemFormat, target: Option<usize>) -> PyResult<Value> {
    use orgmesh::solid::bem::{boundary_of, decimate, DecimateOptions};
    let path = job.path;
    let other = rec.other_sheet();
    let (m, info) = match target {
        Some(target) => {
            let iv = rec.intervals();
            let d = decimate(&rec.placement, iv.outer, iv.inner, rec.mode == Mode::Object, other, &DecimateOptions { target, quads: job.polygons })
                .map_err(|e| user_err(format!("bem_elements: {e}")))?;
            let info = json!({ "target": target, "faces": d.mesh.len(), "grid": [d.grid.0, d.grid.1], "area_max_over_min": d.area_ratio, "area_cv": d.area_cv });
            (d.mesh, info)
        }
        None => {
            let quads_fit = job.polygons && mesh.faces.iter().all(|f| f.len() <= 4) && !mesh.has_centred_faces();
            let m = if quads_fit { boundary_of(mesh, &rec.placement, other) } else { boundary_of(&mesh.triangulated(), &rec.placement, other) };
            let faces = m.len();
            (m, json!({ "faces": faces }))
        }
    };
    orgmesh::io::atomic::write_atomic(path, |w| orgmesh::io::fem::write_boundary(w, format, &m, &mut |_| {})).map_err(|e| write_err(path, e))?;
    Ok(json!({ "path": path.display().to_string(), "format": if format == FemFormat::Msh { "MSH" } else { "VTU" }, "faces": if job.polygons { "polygons" } else { "triangles" }, "warnings": Vec::<String>::new(), "boundary_mesh": info }))
}
