//! Prints the face counts and volume errors of every mesh kind on a smooth test shape (the
//! lobed vase, analytic volume), for docs/MESH-KINDS.md:
//! `cargo run --release --example kind_table`.

use orgmesh::*;

fn main() {
    let (r0, amp, h, eps) = (20.0, 6.0, 60.0, 0.15);
    let exact = synth::vase_volume(r0, amp, h, eps);
    println!("| sampling | grid | kind | sheet faces | faces vs quad | volume error (polygons) | volume error (triangulated) |");
    println!("|---|---|---|---|---|---|---|");
    for sampling in [Sampling::Sequential, Sampling::Interlaced] {
        for (rows, cols) in [(65usize, 129usize), (129, 255)] {
            let mut s = synth::sample(rows, cols, 0.0, h, None, |t, z| synth::vase_radius(r0, amp, h, eps, 5.0, t, z));
            if sampling == Sampling::Interlaced {
                // Re-sample with odd rows half a step further on.
                let step = 360.0 / cols as f64;
                let dz = h / (rows - 1) as f64;
                s = Scan::from_fn(rows, cols, ScanMeta { sampling, z_step: dz, ..s.meta.clone() }, |i, j| {
                    let t = ((j as f64 + if i % 2 == 1 { 0.5 } else { 0.0 }) * step).to_radians();
                    synth::vase_radius(r0, amp, h, eps, 5.0, t, i as f64 * dz)
                })
                .unwrap();
            }
            let mut quad_faces = 0;
            for kind in [MeshKind::Quad, MeshKind::Tri, MeshKind::TriAlt, MeshKind::Hex, MeshKind::Trapezoid, MeshKind::Rhombus] {
                let opts = ReconstructOptions { kind, ..Default::default() };
                let rec = match reconstruct(&s, &opts) {
                    Ok(r) => r,
                    Err(e) => {
                        println!("| {sampling:?} | {rows}×{cols} | {} | — | — | {e} | |", kind.name());
                        continue;
                    }
                };
                let sheet = rec.topology.face_count();
                if kind == MeshKind::Quad {
                    quad_faces = sheet;
                }
                println!(
                    "| {:?} | {rows}×{cols} | {} | {sheet} | {:+.1} % | {:+.3e} | {:+.3e} |",
                    sampling,
                    kind.name(),
                    100.0 * (sheet as f64 / quad_faces as f64 - 1.0),
                    rec.report.volume / exact - 1.0,
                    rec.triangulated.volume / exact - 1.0
                );
            }
        }
    }
}
