//! STEP output for every command that writes a model (`-o NAME.step` / `.stp`).

use crate::CliResult;
use clap::ValueEnum;
use orgmesh::brep::{faceted_solid, FacetedOptions};
use orgmesh::io::atomic::Batch;
use orgmesh::io::step::{file_scale, write_step_solids, StepMeta};
use orgmesh::io::Unit;
use orgmesh::PolyMesh;
use std::path::Path;

/// Which B-rep a STEP file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum StepKind {
    /// The polygons as planar faces (coplanar neighbours merged, non-planar quads split into
    /// two triangles): exact, up to the face budget.
    Faceted,
    /// B-spline surfaces fitted to the sheet with planar caps: small files for any scan size.
    Smooth,
}

#[derive(clap::Args, Clone, Debug)]
pub struct StepArgs {
    /// The B-rep of a .step/.stp output: faceted (default) or smooth.
    #[arg(long = "step", value_enum, default_value = "faceted")]
    pub kind: StepKind,
    /// Most faces a faceted STEP may have (CAD systems read ~1,500 planar faces a second).
    #[arg(long = "step-faces", value_name = "N", default_value_t = FacetedOptions::default().max_faces)]
    pub step_faces: usize,
}

/// True when `path` names a STEP file.
pub fn is_step(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("step") || e.eq_ignore_ascii_case("stp"))
}

/// The unit a STEP file is written in, refused before any work when the scan's unit has no
/// name there.
pub fn unit(path: &Path, units: &str) -> CliResult<Unit> {
    let names: Vec<&str> = Unit::ALL.iter().map(|u| u.symbol()).collect();
    Unit::from_units(units).map_err(|_| format!("{}: units {units:?} have no STEP length unit (the scan's units must be one of {})", path.display(), names.join(", ")))
}

/// The header time stamp: now in UTC, or `SOURCE_DATE_EPOCH` when set (reproducible builds'
/// convention), so that a rerun can give the same bytes.
fn time_stamp() -> String {
    let t = std::env::var("SOURCE_DATE_EPOCH")
        .ok()
        .and_then(|s| s.trim().parse::<i64>().ok())
        .and_then(|s| chrono::DateTime::from_timestamp(s, 0))
        .unwrap_or_else(chrono::Utc::now);
    t.format("%Y-%m-%dT%H:%M:%S").to_string()
}

/// Builds the B-rep of `mesh` (a closed outward solid), stages it as a STEP file in `batch`
/// and returns the report entry.
pub fn write(batch: &mut Batch, path: &Path, mesh: &PolyMesh, args: &StepArgs, unit: Unit, name: &str) -> CliResult<serde_json::Value> {
    if args.kind == StepKind::Smooth {
        return Err(format!("{}: --step smooth needs a reconstruction's sheet; it is written by `reconstruct`", path.display()));
    }
    let opts = FacetedOptions { max_faces: args.step_faces, ..FacetedOptions::default() };
    let brep = faceted_solid(mesh, &opts).map_err(|e| format!("{}: {e}", path.display()))?;
    let meta = StepMeta {
        name: name.to_string(),
        description: "orgmesh faceted solid".into(),
        file_name: path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
        time_stamp: time_stamp(),
        unit,
        ..StepMeta::default()
    };
    batch.write(path, |w| write_step_solids(w, &brep.solids, &meta)).map_err(|e: std::io::Error| format!("{}: {e}", path.display()))?;
    let mut entry = serde_json::to_value(brep.figures(file_scale(unit))).map_err(|e| e.to_string())?;
    entry["unit"] = serde_json::json!(if file_scale(unit) == 1.0 { unit.symbol() } else { "mm" });
    Ok(entry)
}
