//! STEP output for every command that writes a model (`-o NAME.step` / `.stp`).

use crate::CliResult;
use clap::ValueEnum;
use orgmesh::brep::{faceted_solid, smooth_solid, FacetedOptions, SmoothOptions};
use orgmesh::io::atomic::Batch;
use orgmesh::io::step::{current_time_stamp, file_scale, file_unit, step_unit, write_step, write_step_solids, StepMeta};
use orgmesh::io::Unit;
use orgmesh::{PolyMesh, Reconstruction};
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
    /// Control net of a smooth STEP, ROWSxCOLS (default: a tenth of the samples each way, at
    /// most 80,000 control points).
    #[arg(long, value_name = "RxC")]
    pub net: Option<String>,
    /// Largest radial deviation (scan units) a smooth STEP may have from the samples: the net
    /// is refined until it holds, up to --max-net.
    #[arg(long, value_name = "MM", allow_negative_numbers = true)]
    pub tolerance: Option<f64>,
    /// Finest net tolerance refinement may reach, ROWSxCOLS (default 400x800).
    #[arg(long, value_name = "RxC")]
    pub max_net: Option<String>,
}

impl StepArgs {
    /// The defaults: faceted, the default budget.
    pub fn faceted() -> StepArgs {
        StepArgs { kind: StepKind::Faceted, step_faces: FacetedOptions::default().max_faces, net: None, tolerance: None, max_net: None }
    }

    /// The smooth-fit options these flags ask for (checked before any work).
    pub fn smooth_options(&self) -> CliResult<SmoothOptions> {
        let mut o = SmoothOptions::default();
        let net = |flag: &str, v: &str| -> CliResult<(usize, usize)> {
            let (r, c) = v.split_once(['x', 'X', '×']).ok_or_else(|| format!("{flag} {v}: expected ROWSxCOLS, e.g. 200x400"))?;
            let n = |t: &str| t.trim().parse::<usize>().map_err(|_| format!("{flag} {v}: expected ROWSxCOLS with whole numbers, e.g. 200x400"));
            Ok((n(r)?, n(c)?))
        };
        if let Some(v) = &self.net {
            o.net = Some(net("--net", v)?);
        }
        if let Some(v) = &self.max_net {
            o.max_net = net("--max-net", v)?;
        }
        if let Some(t) = self.tolerance {
            if !(t.is_finite() && t > 0.0) {
                return Err(format!("--tolerance {t}: expected a length > 0").into());
            }
            o.tolerance = Some(t);
        }
        if self.kind != StepKind::Smooth && (self.net.is_some() || self.max_net.is_some() || self.tolerance.is_some()) {
            return Err("--net, --max-net and --tolerance shape a smooth STEP: add --step smooth".into());
        }
        Ok(o)
    }
}

/// What a STEP file is built from.
pub enum StepSource<'a> {
    /// A reconstruction: faceted from its polygons, or smooth from its sheet.
    Reconstruction(&'a Reconstruction),
    /// Polygons only (a fragment): faceted.
    Mesh(&'a PolyMesh),
}

/// True when `path` names a STEP file.
pub fn is_step(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("step") || e.eq_ignore_ascii_case("stp"))
}

/// The unit a STEP file is written in, refused before any work when the scan's unit has no
/// name there.
pub fn unit(path: &Path, units: &str) -> CliResult<Unit> {
    step_unit(units).map_err(|e| format!("{}: {e}", path.display()).into())
}

/// Builds the B-rep (faceted or smooth, as `args` say), stages it as a STEP file in `batch`
/// and returns the report entry.
pub fn write(batch: &mut Batch, path: &Path, source: StepSource<'_>, args: &StepArgs, unit: Unit, name: &str, warnings: &mut Vec<String>) -> CliResult<serde_json::Value> {
    let scale = file_scale(unit);
    let mut meta = StepMeta {
        name: name.to_string(),
        file_name: path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
        time_stamp: current_time_stamp(),
        unit,
        ..StepMeta::default()
    };
    let entry = match (args.kind, source) {
        (StepKind::Smooth, StepSource::Reconstruction(rec)) => {
            let opts = args.smooth_options()?;
            let b = smooth_solid(rec, &opts).map_err(|e| format!("{}: {e}", path.display()))?;
            meta.description = format!("orgmesh smooth solid: B-spline sheet fitted on a {}x{} net, max radial deviation {:.3e}", b.fit.net.0, b.fit.net.1, b.fit.max_dev);
            batch.write(path, |w| write_step(w, &b.solid, &meta)).map_err(|e: std::io::Error| format!("{}: {e}", path.display()))?;
            let faces: usize = b.solid.boundaries.iter().map(|s| s.faces.len()).sum();
            // A fit that misses the samples by more than 1 % of the part's size is said: the
            // default net is coarse for scans with depth jumps (ears, rims).
            let diag = bbox_diagonal(&rec.mesh);
            if opts.tolerance.is_none() && b.fit.max_dev > 0.01 * diag {
                warnings.push(format!(
                    "{}: the smooth surface deviates up to {:.3} {u} from the samples (RMS {:.3} {u}, at row {}, column {}) on a {}x{} net; give --tolerance MM (or a finer --net) to bound it",
                    path.display(), b.fit.max_dev, b.fit.rms_dev, b.fit.max_at.0, b.fit.max_at.1, b.fit.net.0, b.fit.net.1, u = rec.scan.meta.units
                ));
            }
            let mut v = serde_json::to_value(b.fit).map_err(|e| e.to_string())?;
            v["kind"] = serde_json::json!("smooth");
            v["solids"] = serde_json::json!(1);
            v["faces"] = serde_json::json!(faces);
            // Lengths in the file's unit.
            v["volume"] = serde_json::json!(b.fit.volume * scale.powi(3));
            v["max_dev"] = serde_json::json!(b.fit.max_dev * scale);
            v["rms_dev"] = serde_json::json!(b.fit.rms_dev * scale);
            v["unit"] = serde_json::json!(file_unit(unit).symbol());
            v
        }
        (StepKind::Smooth, StepSource::Mesh(_)) => {
            return Err(format!("{}: --step smooth fits a reconstruction's sheet; this output has only polygons (write it faceted)", path.display()).into());
        }
        (StepKind::Faceted, source) => {
            let mesh = match source {
                StepSource::Reconstruction(rec) => &rec.mesh,
                StepSource::Mesh(m) => m,
            };
            args.smooth_options()?;
            let opts = FacetedOptions { max_faces: args.step_faces, ..FacetedOptions::default() };
            let brep = faceted_solid(mesh, &opts).map_err(|e| format!("{}: {e}", path.display()))?;
            meta.description = "orgmesh faceted solid".into();
            batch.write(path, |w| write_step_solids(w, &brep.solids, &meta)).map_err(|e: std::io::Error| format!("{}: {e}", path.display()))?;
            serde_json::to_value(brep.figures(unit)).map_err(|e| e.to_string())?
        }
    };
    Ok(entry)
}

fn bbox_diagonal(m: &PolyMesh) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in &m.positions {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt()
}
