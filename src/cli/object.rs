//! `orgmesh object`: the built-in ground-truth solids (the objects the multi-axis figures are
//! measured on), written as meshes to scan with `orgmesh scan`, to print as calibration
//! targets, or to compare a real scanner's output against.

use crate::cli::boolean::{measures, mesh_output, write_result};
use crate::CliResult;
use orgmesh::io::atomic::Batch;
use orgmesh::io::outputs::OutputSet;
use orgmesh::{analyze_with, AnalyzeOptions, PolyMesh};
use std::path::PathBuf;

/// The objects, in millimetres.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ObjectName {
    /// A torus about z: ring radius 10, tube radius 3 (a through-hole).
    Torus,
    /// A (2, 3) torus knot (trefoil) about z: torus 10 / 4, tube radius 1.6 (overhangs
    /// everywhere, a through-hole).
    Knot,
    /// A mug standing on z = 0: radius 40, height 95, wall 4, a D handle (ring 30, grip 6)
    /// along +x (an open cavity and a through-hole).
    Mug,
    /// A mushroom: stem radius 3 to height 8 under a cap of radius 7 and thickness 2 (an
    /// overhang no scan about z sees under).
    Mushroom,
}

#[derive(clap::Args)]
pub struct ObjectArgs {
    /// Which object.
    #[arg(value_enum)]
    name: ObjectName,
    /// Output mesh (.stl, .obj, .ply, .off, .3mf); triangles.
    #[arg(short, long)]
    output: PathBuf,
    /// Write ASCII instead of binary (STL, PLY).
    #[arg(long)]
    ascii: bool,
}

impl ObjectName {
    /// The name on the command line.
    fn name(self) -> &'static str {
        match self {
            ObjectName::Torus => "torus",
            ObjectName::Knot => "knot",
            ObjectName::Mug => "mug",
            ObjectName::Mushroom => "mushroom",
        }
    }
}

/// The object's mesh (as the tests and docs/MULTI-AXIS.md build it).
pub fn object(name: ObjectName) -> CliResult<PolyMesh> {
    Ok(match name {
        ObjectName::Torus => orgmesh::synth::torus([0.0; 3], 10.0, 3.0, 96, 32),
        ObjectName::Knot => orgmesh::synth::torus_knot(2, 3, 10.0, 4.0, 1.6, 240, 20),
        ObjectName::Mug => orgmesh::synth::mug(40.0, 95.0, 4.0, 30.0, 6.0, 96).map_err(|e| format!("building the mug: {e}"))?,
        ObjectName::Mushroom => orgmesh::synth::mushroom(3.0, 8.0, 7.0, 2.0, 96),
    })
}

pub fn run(a: &ObjectArgs) -> CliResult<()> {
    let format = mesh_output(&a.output, "an object")?;
    let mut files = OutputSet::new();
    files.output("-o", &a.output);
    files.check().map_err(|e| e.to_string())?;
    let mesh = object(a.name)?;
    let report = analyze_with(&mesh, &AnalyzeOptions { self_intersection: true, ..Default::default() });
    let mut warnings = Vec::new();
    let mut batch = Batch::new();
    write_result(&mut batch, &mesh, format, &a.output, a.ascii, &mut warnings)?;
    for w in &warnings {
        crate::cli::console::warn(w);
    }
    batch.commit().map_err(|e| e.to_string())?;
    let mut summary = serde_json::json!({ "object": a.name.name(), "output": a.output.display().to_string() });
    if let Some(o) = summary.as_object_mut() {
        o.extend(measures(&report, report.volume));
    }
    let line = format!("{} → {} ({} triangles, volume {:.6}, {})", a.name.name(), a.output.display(), report.faces, report.volume, report.condition.name());
    crate::cli::console::done(&line, &summary);
    Ok(())
}
