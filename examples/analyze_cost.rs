//! Cost of `analyze` with and without the self-intersection test on the reconstruction
//! bench's 512×1024 vase (both modes, both cap styles; quad, and hex, whose gate runs the
//! test), against the reconstruction itself (best of 3):
//! `cargo run --release --example analyze_cost [rows cols]`.

use orgmesh::{analyze_with, reconstruct, synth, AnalyzeOptions, CapStyle, MeshKind, Mode, ReconstructOptions};
use std::time::Instant;

fn best<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..runs {
        let t = Instant::now();
        let v = f();
        best = best.min(t.elapsed().as_secs_f64());
        out = Some(v);
    }
    (best, out.expect("at least one run"))
}

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let (rows, cols) = (args.first().copied().unwrap_or(512), args.get(1).copied().unwrap_or(1024));
    let scan = synth::sample(rows, cols, 0.0, 200.0, None, |t, z| synth::vase_radius(60.0, 20.0, 200.0, 0.1, 5.0, t, z));
    for (kind, mode, cap) in [
        (MeshKind::Quad, Mode::Object, CapStyle::Fan),
        (MeshKind::Quad, Mode::Object, CapStyle::Polygon),
        (MeshKind::Quad, Mode::Scene, CapStyle::Fan),
        (MeshKind::Hex, Mode::Object, CapStyle::Fan),
    ] {
        {
            let opts = ReconstructOptions { mode, cap, kind, ..Default::default() };
            let (t_rec, rec) = best(3, || reconstruct(&scan, &opts).expect("reconstructs"));
            let off = AnalyzeOptions { self_intersection: false, ..Default::default() };
            let (t_off, _) = best(3, || analyze_with(&rec.mesh, &off));
            let (t_on, r) = best(3, || analyze_with(&rec.mesh, &AnalyzeOptions::default()));
            println!(
                "{rows}x{cols} {} {} {:?}: {} faces, {} triangles; reconstruct {:.3} s, analyze {:.3} s, with self-intersection {:.3} s (+{:.3} s), found {:?}, {:?}",
                kind.name(),
                mode.name(),
                cap,
                r.faces,
                r.triangles,
                t_rec,
                t_off,
                t_on,
                t_on - t_off,
                r.self_intersections,
                r.condition
            );
        }
    }
}
