//! `orgmesh boolean`: union, intersection or difference of two closed meshes.

use crate::{float32_placement, float32_readers, output_format, unreadable, CliResult, LimitArgs};
use orgmesh::io::atomic::Batch;
use orgmesh::io::outputs::OutputSet;
use orgmesh::io::scan_file::REPORT_KEY;
use orgmesh::io::threemf::{write_3mf_to, ThreeMfOptions};
use orgmesh::io::{read_mesh_with, write_mesh_to, Encoding, MeshFormat, MeshIoError, Unit, WriteOptions};
use orgmesh::solid::general::{boolean, BooleanOp, BooleanOptions};
use orgmesh::{AnalyzeOptions, Condition, MeshReport, PolyMesh};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `--op`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OpArg {
    /// Everything in either.
    Union,
    /// What both hold.
    Intersect,
    /// A less B.
    Subtract,
}

impl OpArg {
    pub(crate) fn op(self) -> BooleanOp {
        match self {
            OpArg::Union => BooleanOp::Union,
            OpArg::Intersect => BooleanOp::Intersection,
            OpArg::Subtract => BooleanOp::Difference,
        }
    }
}

#[derive(clap::Args)]
pub struct BooleanArgs {
    /// First solid (STL, OBJ, PLY, OFF, 3MF): a reconstruction, a fragment, any closed mesh.
    a: PathBuf,
    /// Second solid.
    b: PathBuf,
    /// The operation.
    #[arg(long, value_enum)]
    op: OpArg,
    /// Output mesh (.stl, .obj, .ply, .off, .3mf); triangles.
    #[arg(short, long)]
    output: PathBuf,
    /// Write ASCII instead of binary (STL, PLY).
    #[arg(long)]
    ascii: bool,
    /// Skip the exact self-intersection test of the operands and the result (faster on large
    /// meshes; the operands must then be trusted not to self-intersect).
    #[arg(long)]
    no_self_intersection_test: bool,
    #[command(flatten)]
    limits: LimitArgs,
    /// Write the report JSON here (each operand's and the result's volume and check, and
    /// the volume identity where it applies).
    #[arg(long)]
    report: Option<PathBuf>,
}

pub(crate) fn summary(r: &MeshReport) -> serde_json::Value {
    serde_json::json!({
        "condition": r.condition,
        "volume": if r.condition == Condition::Empty { 0.0 } else { r.volume },
        "area": r.area,
        "vertices": r.vertices,
        "triangles": r.triangles,
        "components": r.components,
        "genus": r.genus,
        "self_intersections": r.self_intersections,
    })
}

/// The mesh format of a triangle-mesh output (a Boolean's, a merge's, an object's; `what`
/// names it in the refusal). STEP and FEM formats are refused: such a result has no sheets
/// or grid to build them from.
pub(crate) fn mesh_output(path: &Path, what: &str) -> CliResult<MeshFormat> {
    let refuse = || format!("{}: {what} is written as a mesh (.stl, .obj, .ply, .off, .3mf)", path.display());
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if matches!(ext.as_deref(), Some("step" | "stp" | "msh" | "vtu" | "inp")) {
        return Err(refuse().into());
    }
    let format = output_format(path)?;
    if !matches!(format, MeshFormat::Stl | MeshFormat::Obj | MeshFormat::Ply | MeshFormat::Off | MeshFormat::ThreeMf) {
        return Err(refuse().into());
    }
    Ok(format)
}

/// Stages a result's triangles in `format`; returns the STL offset when one was applied.
pub(crate) fn write_result(batch: &mut Batch, mesh: &PolyMesh, format: MeshFormat, output: &Path, ascii: bool, warnings: &mut Vec<String>) -> CliResult<Option<[f64; 3]>> {
    let mut offset = None;
    let wopts = WriteOptions { encoding: if ascii { Encoding::Ascii } else { Encoding::Binary }, unit: Unit::default() };
    match format {
        MeshFormat::ThreeMf => {
            float32_readers(mesh, output, warnings);
            batch.write(output, |w| write_3mf_to(w, &[mesh], &ThreeMfOptions { unit: Unit::default() })).map_err(|e: MeshIoError| e.in_file(output, "write").to_string())?;
        }
        // STL's float32 may need the model moved near the origin: only STL pays for a copy.
        MeshFormat::Stl if !mesh.faces.is_empty() => {
            let mut tri = mesh.clone();
            offset = float32_placement(&mut tri, output, "mm", warnings)?;
            batch.write(output, |mut w| write_mesh_to(&mut w, &tri, format, &wopts)).map_err(|e: MeshIoError| e.in_file(output, "write").to_string())?;
        }
        _ => {
            batch.write(output, |mut w| write_mesh_to(&mut w, mesh, format, &wopts)).map_err(|e: MeshIoError| e.in_file(output, "write").to_string())?;
        }
    }
    Ok(offset)
}

/// The result's measures at the top level of a report, as every orgmesh report has them.
pub(crate) fn measures(r: &MeshReport, volume: f64) -> serde_json::Map<String, serde_json::Value> {
    let v = serde_json::json!({
        "volume": volume,
        "area": r.area,
        "vertices": r.vertices,
        "triangles": r.triangles,
        "faces": r.faces,
        "condition": r.condition,
        "closed": r.closed(),
        "oriented": r.oriented(),
        "manifold": r.manifold(),
        "euler": r.euler,
        "genus": r.genus,
        "components": r.components,
        "output_faces": "triangles",
    });
    match v {
        serde_json::Value::Object(m) => m,
        _ => unreachable!("a JSON object literal"),
    }
}

pub fn run(a: &BooleanArgs) -> CliResult<()> {
    let t0 = Instant::now();
    let format = mesh_output(&a.output, "a Boolean result")?;
    let mut files = OutputSet::new();
    files.input("the first solid", &a.a);
    files.input("the second solid", &a.b);
    files.output("-o", &a.output);
    if let Some(r) = &a.report {
        files.output("--report", r);
    }
    files.check().map_err(|e| e.to_string())?;
    let limits = a.limits.limits();
    let ma = read_mesh_with(&a.a, &limits).map_err(unreadable)?;
    let mb = read_mesh_with(&a.b, &limits).map_err(unreadable)?;
    let pb = crate::spinner("checking the operands, the Boolean, checking the result");
    let opts = BooleanOptions { analyze: AnalyzeOptions { self_intersection: !a.no_self_intersection_test, ..Default::default() }, ..Default::default() };
    let op = a.op.op();
    let res = boolean(&ma, &mb, op, &opts);
    pb.finish_and_clear();
    let res = res.map_err(|e| format!("{} {} {}: {e}", a.a.display(), op.name(), a.b.display()))?;
    let mut warnings = Vec::new();
    if res.is_empty() {
        warnings.push(format!("{}: the {} is empty; the file holds no faces", a.output.display(), op.name()));
    }
    let mut batch = Batch::new();
    let offset = write_result(&mut batch, &res.mesh, format, &a.output, a.ascii, &mut warnings)?;
    for w in &warnings {
        crate::cli::console::warn(w);
    }
    let mut report = serde_json::json!({
        REPORT_KEY: 1,
        "op": op.name(),
        "a": a.a.display().to_string(),
        "b": a.b.display().to_string(),
        "output": a.output.display().to_string(),
        "empty": res.is_empty(),
    });
    if let Some(o) = report.as_object_mut() {
        o.extend(measures(&res.report, res.volume()));
        o.insert("result".into(), summary(&res.report));
        o.insert("operands".into(), serde_json::json!([summary(&res.operands[0]), summary(&res.operands[1])]));
        o.insert("nudges".into(), serde_json::json!(res.nudges));
        o.insert("stl_offset".into(), serde_json::json!(offset));
        o.insert("warnings".into(), serde_json::json!(warnings));
        o.insert("seconds".into(), serde_json::json!(t0.elapsed().as_secs_f64()));
    }
    if let Some(path) = &a.report {
        let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
        batch.write(path, |w| std::io::Write::write_all(w, text.as_bytes())).map_err(|e: std::io::Error| format!("{}: {e}", path.display()))?;
    }
    batch.commit().map_err(|e| e.to_string())?;
    let line = format!(
        "{} {} {} → {} ({} triangles, volume {:.6}, {}) in {:.3} s",
        a.a.display(),
        op.name(),
        a.b.display(),
        a.output.display(),
        res.mesh.faces.len(),
        res.volume(),
        res.report.condition.name(),
        t0.elapsed().as_secs_f64()
    );
    crate::cli::console::done(&line, &report);
    Ok(())
}
