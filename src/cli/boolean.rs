//! `orgmesh boolean`: union, intersection or difference of two closed meshes.

use crate::{float32_placement, float32_readers, output_format, unreadable, CliResult, LimitArgs};
use orgmesh::io::atomic::Batch;
use orgmesh::io::outputs::OutputSet;
use orgmesh::io::scan_file::REPORT_KEY;
use orgmesh::io::threemf::{write_3mf_to, ThreeMfOptions};
use orgmesh::io::{read_mesh_with, write_mesh_to, Encoding, MeshFormat, MeshIoError, Unit, WriteOptions};
use orgmesh::solid::general::{boolean, BooleanOp, BooleanOptions};
use orgmesh::{AnalyzeOptions, Condition, MeshReport};
use std::path::PathBuf;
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
    fn op(self) -> BooleanOp {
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

fn summary(r: &MeshReport) -> serde_json::Value {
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

pub fn run(a: &BooleanArgs) -> CliResult<()> {
    let t0 = Instant::now();
    let format = output_format(&a.output)?;
    if !matches!(format, MeshFormat::Stl | MeshFormat::Obj | MeshFormat::Ply | MeshFormat::Off | MeshFormat::ThreeMf) {
        return Err(format!("{}: a Boolean result is written as a mesh (.stl, .obj, .ply, .off, .3mf)", a.output.display()).into());
    }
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
    let mut tri = res.mesh.clone();
    let mut offset = None;
    let wopts = WriteOptions { encoding: if a.ascii { Encoding::Ascii } else { Encoding::Binary }, unit: Unit::default() };
    let mut batch = Batch::new();
    match format {
        MeshFormat::ThreeMf => {
            float32_readers(&tri, &a.output, &mut warnings);
            batch.write(&a.output, |w| write_3mf_to(w, &[&tri], &ThreeMfOptions { unit: Unit::default() })).map_err(|e: MeshIoError| e.in_file(&a.output, "write").to_string())?;
        }
        _ => {
            if format == MeshFormat::Stl && !res.is_empty() {
                offset = float32_placement(&mut tri, &a.output, "mm", &mut warnings)?;
            }
            batch.write(&a.output, |mut w| write_mesh_to(&mut w, &tri, format, &wopts)).map_err(|e: MeshIoError| e.in_file(&a.output, "write").to_string())?;
        }
    }
    for w in &warnings {
        crate::cli::console::warn(w);
    }
    let report = serde_json::json!({
        REPORT_KEY: 1,
        "op": op.name(),
        "a": a.a.display().to_string(),
        "b": a.b.display().to_string(),
        "output": a.output.display().to_string(),
        "empty": res.is_empty(),
        "result": summary(&res.report),
        "operands": [summary(&res.operands[0]), summary(&res.operands[1])],
        "stl_offset": offset,
        "warnings": warnings,
        "seconds": t0.elapsed().as_secs_f64(),
    });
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
