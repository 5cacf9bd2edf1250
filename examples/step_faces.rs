//! Writes the faceted STEP of an off-axis ellipsoid scanned at ROWS×COLS (object mode): every
//! sheet quad is non-planar, so the B-rep has about 2·(ROWS−1)·COLS faces. Used to measure how
//! CAD readers' time grows with the face count (docs/EXCHANGE.md, the face budget):
//! `cargo run --release --example step_faces -- 71 144 /tmp/e.step`, then read it with
//! FreeCAD or cadquery (verify/check_step.py).
use orgmesh::brep::{faceted_solid, FacetedOptions};
use orgmesh::io::step::{write_step_solids, StepMeta};
use orgmesh::{reconstruct, synth, ReconstructOptions};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() != 3 {
        eprintln!("usage: step_faces ROWS COLS OUT.step");
        std::process::exit(2);
    }
    let (rows, cols): (usize, usize) = (args[0].parse().expect("ROWS"), args[1].parse().expect("COLS"));
    let scan = synth::sample(rows, cols, -10.0, 10.0, None, |t, z| synth::ellipsoid_radius(14.0, 10.0, 12.0, 1.5, t, z));
    let rec = reconstruct(&scan, &ReconstructOptions::default()).expect("reconstruct");
    let t = std::time::Instant::now();
    let b = faceted_solid(&rec.mesh, &FacetedOptions { max_faces: usize::MAX, ..FacetedOptions::default() }).expect("B-rep");
    let built = t.elapsed().as_secs_f64();
    let mut out = std::io::BufWriter::new(std::fs::File::create(&args[2]).expect("create"));
    write_step_solids(&mut out, &b.solids, &StepMeta::default()).expect("write");
    drop(out);
    let report = serde_json::json!({ "step": b.figures(orgmesh::io::Unit::Millimeter) });
    std::fs::write(format!("{}.report.json", args[2]), report.to_string()).expect("report");
    println!("{} faces, built in {built:.3} s, written in {:.3} s", b.faces, t.elapsed().as_secs_f64() - built);
}
