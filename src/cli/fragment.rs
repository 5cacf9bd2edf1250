//! `orgmesh fragment`: the printable part a restored shape adds to a broken original.

use crate::{choose_mode, float32_placement, float32_readers, output_format, progress, scan_inputs, scan_unreadable, CliResult, LimitArgs, MeshArg, ModeArg};
use orgmesh::io::atomic::Batch;
use orgmesh::io::import::ImportOptions;
use orgmesh::io::outputs::OutputSet;
use orgmesh::io::scan_file::{read_scan_with, sidecar_of, MetaPatch, REPORT_KEY};
use orgmesh::io::threemf::{write_3mf_to, ThreeMfOptions};
use orgmesh::io::{write_mesh_to, Encoding, MeshFormat, MeshIoError, Unit, WriteOptions};
use orgmesh::restore::{fragment, FragmentOptions};
use orgmesh::{ReconstructOptions, VoidPolicy};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args)]
pub struct FragmentArgs {
    /// Scan of the broken artefact (any scan input `reconstruct` reads).
    #[arg(long)]
    original: PathBuf,
    /// Scan of the restored shape on the same axis (the original edited with `modify`, a
    /// graft, or a scan of a cast); resampled onto the original's grid when the steps differ.
    #[arg(long)]
    restored: PathBuf,
    /// Gap left where the fragment touches the original, for a printing fit, along the
    /// original's surface normal (scan units; the fragment shrinks by it there; applied
    /// radially as clearance / cos(tilt), at most 4 × clearance on near-tangent flanks).
    /// Default 0.
    #[arg(long, value_name = "MM", default_value_t = 0.0, allow_negative_numbers = true)]
    clearance: f64,
    /// Close the fragment wherever it is thinner than this (scan units), so no sheet is
    /// thinner than the printer can make. Default 0.
    #[arg(long, value_name = "MM", default_value_t = 0.0, allow_negative_numbers = true)]
    min_thickness: f64,
    /// Write each connected part to its own file: OUT-1.EXT, OUT-2.EXT, … (largest first).
    #[arg(long)]
    split: bool,
    /// Object on the turntable or sensor on the axis (default: as the original's metadata
    /// records, else object).
    #[arg(long, value_enum)]
    mode: Option<ModeArg>,
    /// Face kind of the sheets.
    #[arg(long = "mesh", value_enum, default_value = "quad")]
    mesh: MeshArg,
    /// Void policy for both scans (as `reconstruct --voids`).
    #[arg(long, default_value = "inpaint")]
    voids: String,
    /// Write ASCII instead of binary (STL, PLY).
    #[arg(long)]
    ascii: bool,
    #[command(flatten)]
    limits: LimitArgs,
    /// Output mesh (.stl, .3mf, .obj, .ply, .off) or STEP solid (.step, .stp, faceted). A 3MF
    /// holds one object per part, a STEP file one solid per part.
    #[arg(short, long)]
    output: PathBuf,
    #[command(flatten)]
    step: crate::cli::step::StepArgs,
    /// Write the report JSON here (each part's volume, area, bounding box and thickness).
    #[arg(long)]
    report: Option<PathBuf>,
}

/// `OUT-k.EXT` for part `k` (1-based).
fn part_path(out: &Path, k: usize) -> PathBuf {
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let name = match out.extension() {
        Some(e) => format!("{stem}-{k}.{}", e.to_string_lossy()),
        None => format!("{stem}-{k}"),
    };
    out.with_file_name(name)
}

pub fn run(a: &FragmentArgs) -> CliResult<()> {
    let t0 = Instant::now();
    let step = crate::cli::step::is_step(&a.output);
    // A STEP B-rep is built from the fragment's polygons; the format only matters for meshes.
    let ext = a.output.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if matches!(ext.as_deref(), Some("msh" | "vtu" | "inp")) {
        return Err(format!("{}: a fragment is written as a mesh (.stl, .3mf, .obj, .ply, .off) or a STEP solid (.step, .stp); FEM and BEM meshes are written by `reconstruct`", a.output.display()).into());
    }
    let format = if step { MeshFormat::Obj } else { output_format(&a.output)? };
    if step && a.step.kind == crate::cli::step::StepKind::Smooth {
        return Err(format!("{}: a fragment is written as a faceted STEP solid (its sheets are cut by the Boolean, so no single B-spline patch spans them); drop --step smooth", a.output.display()).into());
    }
    let voids: VoidPolicy = a.voids.parse().map_err(|e| format!("--voids: {e}"))?;
    let opts = ImportOptions { limits: a.limits.limits(), ..ImportOptions::default() };
    let read = |p: &Path| read_scan_with(p, None, &MetaPatch::default(), &opts).map(|(s, _)| s).map_err(scan_unreadable);
    let (sa, sb) = (read(&a.original)?, read(&a.restored)?);
    let mut warnings = Vec::new();
    let mode = choose_mode(a.mode, sa.meta.mode, sidecar_of(&a.original).as_deref(), &mut warnings);
    if let (Some(ma), Some(mb)) = (sa.meta.mode, sb.meta.mode) {
        if ma != mb {
            return Err(format!("{} was scanned in {} mode and {} in {} mode: a fragment needs both scans of one kind", a.original.display(), ma.name(), a.restored.display(), mb.name()).into());
        }
    }
    let fo = FragmentOptions {
        clearance: a.clearance,
        min_thickness: a.min_thickness,
        reconstruct: ReconstructOptions { mode, kind: a.mesh.kind(), voids, ..ReconstructOptions::default() },
        ..FragmentOptions::default()
    };
    let pb = progress(2);
    pb.set_message("carving the fragment");
    let frag = fragment(&sa, &sb, &fo).map_err(|e| format!("{} − {}: {e}", a.restored.display(), a.original.display()))?;
    pb.inc(1);
    if frag.solid.is_empty() {
        pb.finish_and_clear();
        return Err(format!(
            "{} adds nothing to {}{}: the restored surface lies on or inside the original everywhere, so there is no fragment to write",
            a.restored.display(),
            a.original.display(),
            if a.min_thickness > 0.0 || a.clearance > 0.0 { " once the clearance and minimum thickness are applied" } else { "" }
        ).into());
    }
    // Outputs: one file, or one per part; checked before anything is written.
    let outputs: Vec<PathBuf> = if a.split { (1..=frag.parts.len()).map(|k| part_path(&a.output, k)).collect() } else { vec![a.output.clone()] };
    let mut files = OutputSet::new();
    scan_inputs(&mut files, &a.original, None, None);
    scan_inputs(&mut files, &a.restored, None, None);
    for (k, p) in outputs.iter().enumerate() {
        files.output(if a.split { format!("part {}", k + 1) } else { "-o".to_string() }, p);
    }
    if let Some(r) = &a.report {
        files.output("--report", r);
    }
    files.check().map_err(|e| e.to_string())?;
    // (A STEP file holds each part as its own solid, with its own vertices.)
    if !a.split && frag.parts.len() > 1 && !step {
        // Parts that meet along an edge or at a vertex are separate here (split vertices at
        // equal positions); readers that weld vertices by position see one non-manifold solid.
        let mut owner: std::collections::HashMap<[u64; 3], usize> = std::collections::HashMap::new();
        let mut touching = false;
        'parts: for (k, p) in frag.parts.iter().enumerate() {
            for q in &p.mesh.positions {
                if let Some(&o) = owner.get(&q.map(f64::to_bits)) {
                    if o != k {
                        touching = true;
                        break 'parts;
                    }
                }
                owner.insert(q.map(f64::to_bits), k);
            }
        }
        if touching {
            warnings.push(format!(
                "{}: the fragment's {} parts touch along edges or at vertices; in one file, readers that weld vertices by position (every STL reader, trimesh, FreeCAD, slicers) see them as one non-manifold solid: write them apart with --split",
                a.output.display(),
                frag.parts.len()
            ));
        }
    }
    if frag.resampled {
        warnings.push(format!("{} is on another grid than {}: resampled onto it (bilinear){}", a.restored.display(), a.original.display(), if frag.uncovered > 0 { format!("; {} samples it does not cover are taken as unrestored", frag.uncovered) } else { String::new() }));
    }
    pb.set_message("writing");
    let units = &frag.original.scan.meta.units;
    let unit = match format {
        _ if step => crate::cli::step::unit(&a.output, units)?,
        MeshFormat::ThreeMf => Unit::from_units(units).map_err(|e| format!("{}: {e}", a.output.display()))?,
        _ => Unit::default(),
    };
    let mut step_entries = Vec::new();
    let wopts = WriteOptions { encoding: if a.ascii { Encoding::Ascii } else { Encoding::Binary }, unit };
    let mut batch = Batch::new();
    let mut offsets = Vec::new();
    // Per file, what it holds: one part each with --split; else a 3MF holds the parts as
    // separate objects and the other formats the whole fragment as one mesh.
    let groups: Vec<Vec<&orgmesh::PolyMesh>> = if a.split {
        frag.parts.iter().map(|p| vec![&p.mesh]).collect()
    } else if format == MeshFormat::ThreeMf {
        vec![frag.parts.iter().map(|p| &p.mesh).collect()]
    } else {
        vec![vec![&frag.mesh]]
    };
    for (path, group) in outputs.iter().zip(&groups) {
        if step {
            let name = path.file_stem().map_or("orgmesh fragment".into(), |s| s.to_string_lossy().into_owned());
            step_entries.push(crate::cli::step::write(&mut batch, path, crate::cli::step::StepSource::Mesh(group[0]), &a.step, unit, &name, &mut warnings)?);
            continue;
        }
        let mut tris: Vec<orgmesh::PolyMesh> = group.iter().map(|m| m.triangulated()).collect();
        if format == MeshFormat::ThreeMf {
            for t in &tris {
                float32_readers(t, path, &mut warnings);
            }
            let refs: Vec<&orgmesh::PolyMesh> = tris.iter().collect();
            batch.write(path, |w| write_3mf_to(w, &refs, &ThreeMfOptions { unit })).map_err(|e: MeshIoError| e.in_file(path, "write").to_string())?;
            continue;
        }
        let tri = &mut tris[0];
        if format == MeshFormat::Stl {
            offsets.push(float32_placement(tri, path, units, &mut warnings)?);
        }
        batch.write(path, |mut w| write_mesh_to(&mut w, tri, format, &wopts)).map_err(|e: MeshIoError| e.in_file(path, "write").to_string())?;
    }
    pb.inc(1);
    pb.finish_and_clear();
    for w in &warnings {
        crate::cli::console::warn(w);
    }
    let r = &frag.report;
    let parts: Vec<serde_json::Value> = frag
        .parts
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let mut v = serde_json::to_value(p.summary()).unwrap_or_default();
            if a.split {
                v["file"] = serde_json::json!(outputs[k].display().to_string());
            }
            v
        })
        .collect();
    // Measures of the triangulated fragment (the files hold it); `fragment` already graded
    // its surface.
    let tri_all = frag.mesh.triangulated();
    let (tri_volume, _) = orgmesh::solid::validity::volume_and_area(&tri_all);
    let report = serde_json::json!({
        REPORT_KEY: 1,
        "original": a.original.display().to_string(),
        "restored": a.restored.display().to_string(),
        "output": if a.split { serde_json::json!(outputs.iter().map(|p| p.display().to_string()).collect::<Vec<_>>()) } else { serde_json::json!(a.output.display().to_string()) },
        "units": units,
        "mode": mode.name(),
        "kind": a.mesh.kind().name(),
        "clearance": a.clearance,
        "min_thickness": a.min_thickness,
        "resampled": frag.resampled,
        "colored": frag.mesh.colors.is_some(),
        "uncovered_samples": frag.uncovered,
        "volume": r.volume,
        "area": r.area,
        "triangles": tri_all.faces.len(),
        "triangulated_volume": tri_volume,
        "vertices": r.vertices,
        "faces": r.faces,
        "condition": r.condition,
        "closed": r.closed(),
        "oriented": r.oriented(),
        "manifold": r.manifold(),
        "euler": r.euler,
        "genus": r.genus,
        "components": r.components,
        "output_faces": if step { "step" } else { "triangles" },
        "step": match step_entries.len() {
            0 => serde_json::Value::Null,
            1 => step_entries[0].clone(),
            _ => serde_json::json!(step_entries),
        },
        "contact_area": frag.contact_area,
        "layers": frag.solid.layers().len(),
        "parts": parts,
        "stl_offsets": offsets,
        "warnings": warnings,
        "seconds": t0.elapsed().as_secs_f64(),
    });
    if let Some(path) = &a.report {
        let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
        batch.write(path, |w| std::io::Write::write_all(w, text.as_bytes())).map_err(|e: std::io::Error| format!("{}: {e}", path.display()))?;
    }
    batch.commit().map_err(|e| e.to_string())?;
    let line = format!(
        "{} − {} → {} ({} part{}, volume {:.6} {units}³, contact area {:.4} {units}², {:?}) in {:.3} s",
        a.restored.display(),
        a.original.display(),
        if a.split { format!("{} … {}", outputs[0].display(), outputs[outputs.len() - 1].display()) } else { a.output.display().to_string() },
        frag.parts.len(),
        if frag.parts.len() == 1 { "" } else { "s" },
        r.volume,
        frag.contact_area,
        r.condition,
        t0.elapsed().as_secs_f64()
    );
    crate::cli::console::done(&line, &report);
    Ok(())
}
