//! `orgmesh merge`: scans taken about several axes (each placed in world coordinates by its
//! pose) and closed meshes, folded into one solid by a general Boolean.

use crate::cli::boolean::{measures, mesh_output, summary, write_result, OpArg};
use crate::cli::render::is_mesh_file;
use crate::{choose_mode, scan_unreadable, unreadable, CliResult, LimitArgs, MeshArg, MissesArg, ModeArg};
use orgmesh::io::atomic::Batch;
use orgmesh::io::import::ImportOptions;
use orgmesh::io::outputs::OutputSet;
use orgmesh::io::scan_file::{frame_of, misses_path, read_frame, read_misses, read_scan_with, sidecar_of, MetaPatch, REPORT_KEY};
use orgmesh::io::{read_mesh_with, MeshFormat};
use orgmesh::solid::general::{merge, BooleanOptions};
use orgmesh::{reconstruct, AnalyzeOptions, Misses, PolyMesh, ReconstructOptions, ScanFrame, VoidPolicy};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args)]
pub struct MergeArgs {
    /// Scans (any scan input `reconstruct` reads; each placed by its pose SCAN.frame.json,
    /// or by --frame) and closed meshes (STL, OBJ, OFF, 3MF, PLY with faces; taken as they are,
    /// in world coordinates).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// The operation folded over the inputs from the left (subtract: the first less all the
    /// others). Default intersect: each object-mode scan's solid contains the object, so what
    /// all of them hold is the tightest solid they prove.
    #[arg(long, value_enum, default_value = "intersect")]
    op: OpArg,
    /// Poses of the scans, one per scan input in order (overrides the SCAN.frame.json files):
    /// an axis-frame JSON with `origin` and `e3` (the axis direction), `e1` (θ = 0) optional.
    #[arg(long, value_name = "FRAME.json")]
    frame: Vec<PathBuf>,
    /// Output mesh (.stl, .obj, .ply, .off, .3mf); triangles.
    #[arg(short, long)]
    output: PathBuf,
    /// Object on the turntable or sensor on the axis, for every scan (default: as each scan's
    /// metadata records, else object).
    #[arg(long, value_enum)]
    mode: Option<ModeArg>,
    /// Face kind of the scans' sheets (the result is triangles either way).
    #[arg(long = "mesh", value_enum, default_value = "quad")]
    mesh: MeshArg,
    /// What a scan's rays that saw nothing mean: `empty` (they carve: the solid holds nothing
    /// along them) or `fill` (voids like dropouts). Default: empty where the scan has a miss
    /// mask (SCAN.misses.npy, as `orgmesh scan` writes), fill otherwise; `empty` without a
    /// mask takes every void of that scan as a miss.
    #[arg(long, value_enum)]
    misses: Option<MissesArg>,
    /// Void policy for the scans' remaining voids (dropouts; as `reconstruct --voids`).
    #[arg(long, default_value = "inpaint")]
    voids: String,
    /// Write ASCII instead of binary (STL, PLY).
    #[arg(long)]
    ascii: bool,
    /// Skip the exact self-intersection test of the inputs and the result.
    #[arg(long)]
    no_self_intersection_test: bool,
    #[command(flatten)]
    limits: LimitArgs,
    /// Write the report JSON here (each input's pose, volume and check; the volume after each
    /// step; the result's measures).
    #[arg(long)]
    report: Option<PathBuf>,
}

/// The input read as a mesh when it is one (by content, as `render` and `compare` tell them
/// apart: a PLY is a mesh when its header declares faces, else a point cloud, i.e. a scan).
fn as_model(path: &Path, limits: &orgmesh::io::ReadLimits) -> CliResult<Option<PolyMesh>> {
    if !is_mesh_file(path) {
        return Ok(None);
    }
    Ok(Some(read_mesh_with(path, limits).map_err(unreadable)?))
}

/// What the report says of one input, placed in world coordinates (its mesh is kept apart).
struct Placed {
    kind: &'static str,
    frame: Option<(PathBuf, ScanFrame)>,
    mode: Option<&'static str>,
    misses_empty: Option<usize>,
}

pub fn run(a: &MergeArgs) -> CliResult<()> {
    let t0 = Instant::now();
    let format: MeshFormat = mesh_output(&a.output)?;
    let mut files = OutputSet::new();
    for (k, p) in a.inputs.iter().enumerate() {
        files.input(format!("input {}", k + 1), p);
    }
    for p in &a.frame {
        files.input("--frame", p);
    }
    files.output("-o", &a.output);
    if let Some(r) = &a.report {
        files.output("--report", r);
    }
    files.check().map_err(|e| e.to_string())?;
    let limits = a.limits.limits();
    let voids: VoidPolicy = a.voids.parse().map_err(|e| format!("--voids: {e}"))?;
    let iopts = ImportOptions { limits, ..ImportOptions::default() };
    let mut warnings = Vec::new();
    let pb = crate::progress(a.inputs.len() as u64 + 1);
    // Models are read first, so that the scans' count is known before --frame is matched.
    let models: Vec<Option<PolyMesh>> = a.inputs.iter().map(|p| as_model(p, &limits)).collect::<CliResult<_>>()?;
    let scans = models.iter().filter(|m| m.is_none()).count();
    if !a.frame.is_empty() && a.frame.len() != scans {
        return Err(format!("--frame given {} times for {} scan inputs: give one pose per scan, in order", a.frame.len(), scans).into());
    }
    let mut given = a.frame.iter();
    let mut placed = Vec::with_capacity(a.inputs.len());
    let mut meshes = Vec::with_capacity(a.inputs.len());
    for (path, model) in a.inputs.iter().zip(models) {
        pb.set_message(format!("reading {}", path.display()));
        if let Some(mesh) = model {
            meshes.push(mesh);
            placed.push(Placed { kind: "mesh", frame: None, mode: None, misses_empty: None });
            pb.inc(1);
            continue;
        }
        let frame_file = given.next().cloned().or_else(|| frame_of(path));
        let frame = match frame_file {
            Some(f) => Some((f.clone(), read_frame(&f, &limits).map_err(|e| e.to_string())?)),
            None if a.inputs.len() > 1 => {
                return Err(format!(
                    "{}: no pose: a merge places each scan by its axis frame ({} beside it, as `orgmesh scan` writes, or --frame FILE)",
                    path.display(),
                    orgmesh::io::scan_file::frame_path(path).display()
                )
                .into())
            }
            None => None,
        };
        let (scan, _) = read_scan_with(path, None, &MetaPatch::default(), &iopts).map_err(scan_unreadable)?;
        let mode = choose_mode(a.mode, scan.meta.mode, sidecar_of(path).as_deref(), &mut warnings);
        let mask_file = misses_path(path);
        let misses = match (a.misses, mask_file.is_file()) {
            (Some(MissesArg::Fill), _) | (None, false) => Misses::Fill,
            (_, true) => Misses::Empty(Some(read_misses(&mask_file, &limits, scan.rows(), scan.cols()).map_err(scan_unreadable)?)),
            (Some(MissesArg::Empty), false) => Misses::Empty(None),
        };
        let opts = ReconstructOptions { mode, kind: a.mesh.kind(), voids, misses, ..ReconstructOptions::default() };
        pb.set_message(format!("reconstructing {}", path.display()));
        let rec = reconstruct(&scan, &opts).map_err(|e| format!("{}: {e}", path.display()))?;
        warnings.extend(rec.warnings.iter().map(|w| format!("{}: {w}", path.display())));
        let mut mesh = rec.mesh.triangulated();
        if let Some((_, f)) = &frame {
            for p in &mut mesh.positions {
                *p = f.to_world(*p);
            }
        }
        meshes.push(mesh);
        placed.push(Placed { kind: "scan", frame, mode: Some(mode.name()), misses_empty: rec.misses_empty });
        pb.inc(1);
    }
    pb.set_message("the Booleans and the checks");
    let opts = BooleanOptions { analyze: AnalyzeOptions { self_intersection: !a.no_self_intersection_test, ..Default::default() }, ..Default::default() };
    let op = a.op.op();
    let res = merge(&meshes, op, &opts);
    pb.finish_and_clear();
    let names = a.inputs.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ");
    let res = res.map_err(|e| format!("{} of {names}: {e}", op.name()))?;
    if res.is_empty() {
        warnings.push(format!("{}: the {} is empty; the file holds no faces", a.output.display(), op.name()));
    }
    let mut batch = Batch::new();
    let offset = write_result(&mut batch, &res.mesh, format, &a.output, a.ascii, &mut warnings)?;
    for w in &warnings {
        crate::cli::console::warn(w);
    }
    let inputs: Vec<serde_json::Value> = a
        .inputs
        .iter()
        .zip(&placed)
        .zip(&res.inputs)
        .map(|((path, p), r)| {
            let mut v = summary(r);
            if let Some(o) = v.as_object_mut() {
                o.insert("path".into(), serde_json::json!(path.display().to_string()));
                o.insert("kind".into(), serde_json::json!(p.kind));
                o.insert("mode".into(), serde_json::json!(p.mode));
                o.insert("misses_empty".into(), serde_json::json!(p.misses_empty));
                o.insert(
                    "frame".into(),
                    match &p.frame {
                        Some((file, f)) => serde_json::json!({ "file": file.display().to_string(), "origin": f.origin, "e1": f.basis[0], "e2": f.basis[1], "e3": f.basis[2] }),
                        None => serde_json::Value::Null,
                    },
                );
            }
            v
        })
        .collect();
    let mut report = serde_json::json!({
        REPORT_KEY: 1,
        "op": op.name(),
        "inputs": inputs,
        "output": a.output.display().to_string(),
        "empty": res.is_empty(),
    });
    if let Some(o) = report.as_object_mut() {
        o.extend(measures(&res.report, res.volume()));
        o.insert("steps".into(), serde_json::json!(res.steps));
        o.insert("nudges".into(), serde_json::json!(res.nudges));
        o.insert("result".into(), summary(&res.report));
        o.insert("stl_offset".into(), serde_json::json!(offset));
        o.insert("warnings".into(), serde_json::json!(warnings));
        o.insert("seconds".into(), serde_json::json!(t0.elapsed().as_secs_f64()));
    }
    if let Some(path) = &a.report {
        let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())? + "\n";
        batch.write(path, |w| std::io::Write::write_all(w, text.as_bytes())).map_err(|e: std::io::Error| format!("{}: {e}", path.display()))?;
    }
    batch.commit().map_err(|e| e.to_string())?;
    let line = format!(
        "{} of {} inputs → {} ({} triangles, volume {:.6}, {}) in {:.3} s",
        op.name(),
        a.inputs.len(),
        a.output.display(),
        res.mesh.faces.len(),
        res.volume(),
        res.report.condition.name(),
        t0.elapsed().as_secs_f64()
    );
    crate::cli::console::done(&line, &report);
    Ok(())
}
