//! `orgmesh merge`: scans taken about several axes (each placed in world coordinates by its
//! pose) and closed meshes, folded into one solid by a general Boolean.

use crate::cli::boolean::{measures, mesh_output, summary, write_result, OpArg};
use crate::cli::render::is_mesh_file;
use crate::{choose_mode, scan_unreadable, unreadable, CliResult, LimitArgs, MeshArg, MissesArg, ModeArg};
use orgmesh::io::atomic::Batch;
use orgmesh::io::import::ImportOptions;
use orgmesh::io::outputs::OutputSet;
use orgmesh::io::scan_file::{frame_of, misses_path, read_frame, read_misses, read_scan_with, sidecar_of, MetaPatch, FRAME_KEY, REPORT_KEY};
use orgmesh::io::{read_mesh_with, MeshFormat};
use orgmesh::register::{refine, seen_parts, RegisterOptions, Surface, ViewFit};
use orgmesh::solid::general::{merge, BooleanOptions};
use orgmesh::{reconstruct, AnalyzeOptions, Dropouts, Misses, Mode, PolyMesh, ReconstructOptions, Scan, ScanFrame, VoidPolicy};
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
    /// What the scans' dropouts (voids that are not misses: unknown) become. `neutral`
    /// (default): whatever leaves the operation unconstrained there (in an intersection of
    /// object-mode scans a full ray, beyond every input; in a union or a subtrahend an empty
    /// ray; the first operand of a subtraction, and scene-mode scans in an intersection, are
    /// filled). `fill`: filled by --voids, a guess.
    #[arg(long, value_enum, default_value = "neutral")]
    dropouts: DropoutsArg,
    /// Void policy for the voids that are filled (as `reconstruct --voids`).
    #[arg(long, default_value = "inpaint")]
    voids: String,
    /// Refine the scans' poses before the merge by robust point-to-plane ICP on the surfaces
    /// they share (for poses known only roughly, e.g. a turntable re-mounted by hand). The
    /// reference scan and every mesh input stay where they are; the others move. The report
    /// gives each correction and residual. The scans' own topology never changes.
    #[arg(long)]
    refine: bool,
    /// With --refine: the input (1-based, a scan) whose pose is trusted. Default: the first scan.
    #[arg(long, value_name = "K", requires = "refine")]
    reference: Option<usize>,
    /// With --refine: the farthest apart two surfaces may start and still pair, in model
    /// units. Default: 10 % of the inputs' diagonal.
    #[arg(long, value_name = "D", requires = "refine")]
    max_distance: Option<f64>,
    /// With --refine: write each scan's refined pose to DIR/NAME.frame.json (NAME the scan
    /// file's stem), a frame file --frame and `reconstruct --world` read.
    #[arg(long, value_name = "DIR", requires = "refine")]
    frames_out: Option<PathBuf>,
    /// Write ASCII instead of binary (STL, PLY).
    #[arg(long)]
    ascii: bool,
    /// Keep the result's connected parts that no scan saw (no hit sample lies nearest to
    /// them). By default they are removed, with a warning: rays that do not constrain (neutral
    /// dropouts; the wedge between an axis and its first hit) can leave such pieces where no
    /// scan looked. A part some scan saw is always kept.
    #[arg(long)]
    keep_unseen: bool,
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

/// `merge --dropouts`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DropoutsArg {
    /// Unconstrained for the operation: they neither carve nor add.
    Neutral,
    /// Filled by --voids.
    Fill,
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
    dropouts: Option<serde_json::Value>,
    fit: Option<ViewFit>,
}

/// A scan input as read: its pose (given), what its misses are, its mode.
struct ScanInput {
    scan: Scan,
    frame: Option<(PathBuf, ScanFrame)>,
    misses: Misses,
    mode: Mode,
}

/// Where `--frames-out DIR` puts a scan's refined pose: `DIR/NAME.frame.json`.
fn frames_out_path(dir: &Path, scan: &Path) -> PathBuf {
    let stem = scan.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scan".into());
    dir.join(format!("{stem}.frame.json"))
}

/// The frame a scan is placed by (the identity for a lone scan with no pose).
fn frame_or_identity(f: &Option<(PathBuf, ScanFrame)>) -> ScanFrame {
    f.as_ref().map_or(ScanFrame::IDENTITY, |x| x.1)
}

/// The miss flags of a scan (none with misses filled; every void with no mask).
fn miss_flags(s: &ScanInput) -> Option<std::borrow::Cow<'_, [bool]>> {
    match &s.misses {
        Misses::Fill => None,
        Misses::Empty(Some(m)) => Some(m.as_slice().into()),
        Misses::Empty(None) => Some(s.scan.status().iter().map(|&x| x == orgmesh::SampleStatus::Void).collect::<Vec<_>>().into()),
    }
}

pub fn run(a: &MergeArgs) -> CliResult<()> {
    let t0 = Instant::now();
    let format: MeshFormat = mesh_output(&a.output, "a merge")?;
    let mut files = OutputSet::new();
    for (k, p) in a.inputs.iter().enumerate() {
        files.input(format!("input {}", k + 1), p);
    }
    for p in &a.frame {
        files.input("--frame", p);
    }
    files.output("-o", &a.output);
    if let Some(dir) = &a.frames_out {
        std::fs::create_dir_all(dir).map_err(|e| format!("--frames-out {}: {e}", dir.display()))?;
        for p in &a.inputs {
            files.output("--frames-out", &frames_out_path(dir, p));
            if let Some(f) = frame_of(p) {
                files.input("the pose", &f);
            }
        }
    }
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
    // First pass: read every scan with its pose and miss mask.
    let mut inputs: Vec<Result<ScanInput, PolyMesh>> = Vec::with_capacity(a.inputs.len());
    for (path, model) in a.inputs.iter().zip(models) {
        pb.set_message(format!("reading {}", path.display()));
        if let Some(mesh) = model {
            inputs.push(Err(mesh));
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
        inputs.push(Ok(ScanInput { scan, frame, misses, mode }));
    }
    // The observed surfaces (hit samples) of the scans: for the refinement, the reach of
    // neutral dropouts and the test of which parts of the result some scan saw.
    let mut surfaces: Vec<Option<Surface>> = Vec::with_capacity(inputs.len());
    for (path, input) in a.inputs.iter().zip(&inputs) {
        surfaces.push(match input {
            Ok(s) => Some(Surface::of_scan(&s.scan, frame_or_identity(&s.frame), miss_flags(s).as_deref()).map_err(|e| format!("{}: {e}", path.display()))?),
            Err(mesh) if a.refine => Some(Surface::of_mesh(mesh)),
            Err(_) => None,
        });
    }
    let mut fits: Vec<Option<ViewFit>> = vec![None; inputs.len()];
    let mut refinement = serde_json::Value::Null;
    if a.refine {
        let scans: Vec<usize> = (0..inputs.len()).filter(|&k| inputs[k].is_ok()).collect();
        let reference = match a.reference {
            None => *scans.first().ok_or("--refine: no scan among the inputs")?,
            Some(k) if k >= 1 && k <= inputs.len() && inputs[k - 1].is_ok() => k - 1,
            Some(k) => return Err(format!("--reference {k}: not a scan input (inputs 1 to {}; scans are {:?})", inputs.len(), scans.iter().map(|k| k + 1).collect::<Vec<_>>()).into()),
        };
        let views: Vec<Surface> = surfaces.iter().map(|s| s.clone().expect("a surface per input with --refine")).collect();
        let fixed: Vec<bool> = (0..inputs.len()).map(|k| k == reference || inputs[k].is_err()).collect();
        pb.set_message("refining the poses");
        let r = refine(&views, &fixed, &RegisterOptions { max_distance: a.max_distance, ..RegisterOptions::default() }).map_err(|e| format!("--refine: {e} (view k is input k + 1)"))?;
        if !r.converged {
            warnings.push(format!("--refine: the poses were still moving after {} iterations (the report gives each residual)", r.iterations));
        }
        for (k, fit) in r.fits.iter().enumerate() {
            if fit.unconstrained > 0 {
                warnings.push(format!("--refine: {}: {} motion direction(s) not fixed by the overlap (a surface of revolution turned about its axis?); left as given", a.inputs[k].display(), fit.unconstrained));
            }
        }
        for (k, input) in inputs.iter_mut().enumerate() {
            if let Ok(s) = input {
                let given = s.frame.take().map(|f| f.0).unwrap_or_default();
                s.frame = Some((given, r.frames[k]));
                if let Some(v) = surfaces[k].as_mut() {
                    v.frame = r.frames[k];
                }
            }
            fits[k] = Some(r.fits[k].clone());
        }
        refinement = serde_json::json!({ "reference": a.inputs[reference].display().to_string(), "iterations": r.iterations, "converged": r.converged });
    }
    // The inputs' world box: scans' hits and axis ends, meshes' vertices. A full ray reaches
    // beyond it.
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let mut extend = |w: [f64; 3]| {
        for k in 0..3 {
            lo[k] = lo[k].min(w[k]);
            hi[k] = hi[k].max(w[k]);
        }
    };
    for (input, surface) in inputs.iter().zip(&surfaces) {
        match input {
            Err(mesh) => mesh.positions.iter().for_each(|&p| extend(p)),
            Ok(s) => {
                if let Some(v) = surface {
                    v.points.iter().for_each(|&p| extend(v.frame.to_world(p)));
                    if let Ok(pl) = s.scan.placement() {
                        let top = pl.z0 + pl.z_step * (s.scan.rows().saturating_sub(1)) as f64;
                        extend(v.frame.to_world([0.0, 0.0, pl.z0]));
                        extend(v.frame.to_world([0.0, 0.0, top]));
                    }
                }
            }
        }
    }
    let op = a.op.op();
    let mut placed = Vec::with_capacity(a.inputs.len());
    let mut meshes = Vec::with_capacity(a.inputs.len());
    for (k, (path, input)) in a.inputs.iter().zip(inputs).enumerate() {
        let s = match input {
            Err(mesh) => {
                meshes.push(mesh);
                placed.push(Placed { kind: "mesh", frame: None, mode: None, misses_empty: None, dropouts: None, fit: fits[k].take() });
                pb.inc(1);
                continue;
            }
            Ok(s) => s,
        };
        let frame = frame_or_identity(&s.frame);
        let dropouts = match a.dropouts {
            DropoutsArg::Fill => Dropouts::Fill,
            DropoutsArg::Neutral => {
                // Beyond the farthest corner of the box, seen from this scan's axis.
                let mut reach = 0.0f64;
                for c in 0..8 {
                    let corner = [0, 1, 2].map(|i| if c >> i & 1 == 0 { lo[i] } else { hi[i] });
                    let q = frame.to_local(corner);
                    reach = reach.max(q[0].hypot(q[1]));
                }
                Dropouts::neutral(op, k, s.mode, 1.05 * reach)
            }
        };
        let opts = ReconstructOptions { mode: s.mode, kind: a.mesh.kind(), voids, misses: s.misses, dropouts, ..ReconstructOptions::default() };
        pb.set_message(format!("reconstructing {}", path.display()));
        let rec = reconstruct(&s.scan, &opts).map_err(|e| format!("{}: {e}", path.display()))?;
        warnings.extend(rec.warnings.iter().map(|w| format!("{}: {w}", path.display())));
        let mut mesh = rec.mesh.triangulated();
        if s.frame.is_some() {
            for p in &mut mesh.positions {
                *p = frame.to_world(*p);
            }
        }
        meshes.push(mesh);
        let dropouts = serde_json::json!({
            "as": dropouts.name(),
            "count": rec.dropouts_set,
            "reach": match dropouts { Dropouts::Full { reach } => Some(reach), _ => None },
        });
        placed.push(Placed { kind: "scan", frame: s.frame, mode: Some(s.mode.name()), misses_empty: rec.misses_empty, dropouts: Some(dropouts), fit: fits[k].take() });
        pb.inc(1);
    }
    pb.set_message("the Booleans and the checks");
    let opts = BooleanOptions { analyze: AnalyzeOptions { self_intersection: !a.no_self_intersection_test, ..Default::default() }, ..Default::default() };
    let res = merge(&meshes, op, &opts);
    pb.finish_and_clear();
    let names = a.inputs.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ");
    let mut res = res.map_err(|e| format!("{} of {names}: {e}", op.name()))?;
    // Parts of the result no scan saw: removed unless --keep-unseen (meshes count as seen).
    let mut unseen = Vec::new();
    let scans_only = placed.iter().all(|p| p.kind == "scan");
    if res.report.components > 1 && !a.keep_unseen && scans_only {
        let parts = seen_parts(&res.mesh, surfaces.iter().flatten(), 20_000).map_err(|e| e.to_string())?;
        let n_unseen = parts.votes.iter().filter(|&&v| v == 0).count();
        if n_unseen > 0 {
            let mut kept = orgmesh::PolyList::new();
            let mut gone = orgmesh::PolyList::new();
            for (f, &p) in res.mesh.faces.iter().zip(&parts.of_face) {
                if parts.votes[p as usize] > 0 { kept.push(f) } else { gone.push(f) }
            }
            let part_of = |faces: orgmesh::PolyList| PolyMesh { positions: res.mesh.positions.clone(), colors: None, tags: vec![orgmesh::FaceTag::Sheet; faces.len()], faces }.compacted();
            let removed = part_of(gone);
            let r = orgmesh::analyze_with(&removed, &opts.analyze);
            unseen.push(serde_json::json!({ "parts": n_unseen, "triangles": r.faces, "volume": r.volume }));
            warnings.push(format!(
                "{n_unseen} part(s) of the {} ({} triangles, volume {:.6}) lie where no scan saw anything (no hit sample is nearest to them): removed (--keep-unseen keeps them)",
                op.name(),
                r.faces,
                r.volume
            ));
            res.mesh = part_of(kept);
            res.report = orgmesh::analyze_with(&res.mesh, &opts.analyze);
        }
    }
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
                o.insert("dropouts".into(), serde_json::json!(p.dropouts));
                if let Some(f) = &p.fit {
                    o.insert("refinement".into(), serde_json::json!(f));
                }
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
        o.insert("order".into(), serde_json::json!(res.order.iter().map(|k| k + 1).collect::<Vec<_>>()));
        o.insert("nudges".into(), serde_json::json!(res.nudges));
        o.insert("refinement".into(), refinement);
        o.insert("unseen_removed".into(), serde_json::json!(unseen));
        o.insert("result".into(), summary(&res.report));
        o.insert("stl_offset".into(), serde_json::json!(offset));
        o.insert("warnings".into(), serde_json::json!(warnings));
        o.insert("seconds".into(), serde_json::json!(t0.elapsed().as_secs_f64()));
    }
    if let Some(path) = &a.report {
        let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())? + "\n";
        batch.write(path, |w| std::io::Write::write_all(w, text.as_bytes())).map_err(|e: std::io::Error| format!("{}: {e}", path.display()))?;
    }
    if let Some(dir) = &a.frames_out {
        for (path, p) in a.inputs.iter().zip(&placed) {
            let (Some((given, f)), Some(fit)) = (&p.frame, &p.fit) else { continue };
            let out = frames_out_path(dir, path);
            let text = serde_json::to_string_pretty(&serde_json::json!({
                FRAME_KEY: 1, "origin": f.origin, "e1": f.basis[0], "e2": f.basis[1], "e3": f.basis[2],
                "refined_from": given.display().to_string(), "refinement": fit,
            }))
            .map_err(|e| e.to_string())?
                + "\n";
            batch.write(&out, |w| std::io::Write::write_all(w, text.as_bytes())).map_err(|e: std::io::Error| format!("{}: {e}", out.display()))?;
        }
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
