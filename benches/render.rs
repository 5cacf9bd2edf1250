//! Render throughput (cargo bench --bench render): a 6 M-sample model (a 2000 × 3000 lobed vase,
//! reconstructed once: 6 M vertices, 12 M triangles) rendered at 1024 × 1024, at the default
//! 2 × 2 supersampling and at 1, shaded and with the wireframe. Sized for a 2-core machine:
//! run it with `-- --warm-up-time 1 --measurement-time 3 --sample-size 10`.

use criterion::{criterion_group, criterion_main, Criterion};
use orgmesh::render::{render, RenderOptions, View};
use orgmesh::{reconstruct, synth, ReconstructOptions};

fn bench(c: &mut Criterion) {
    let (rows, cols) = (2000usize, 3000usize);
    let scan = synth::sample(rows, cols, 0.0, 200.0, None, |t, z| synth::vase_radius(50.0, 15.0, 200.0, 0.08, 5.0, t, z));
    let t0 = std::time::Instant::now();
    let rec = reconstruct(&scan, &ReconstructOptions::default()).expect("the vase reconstructs");
    eprintln!("reconstructed {rows}x{cols} in {:.1} s: {} vertices, {} faces", t0.elapsed().as_secs_f64(), rec.mesh.positions.len(), rec.mesh.faces.len());
    drop(scan);
    let mut g = c.benchmark_group("render 6M samples at 1024x1024");
    for (name, supersample, wireframe) in [("shaded, 2x2 supersampling", 2, false), ("shaded, 1 sample", 1, false), ("wireframe, 2x2 supersampling", 2, true)] {
        let opts = RenderOptions { width: 1024, height: 1024, supersample, wireframe, ..RenderOptions::default() };
        g.bench_function(name, |b| b.iter(|| render(&rec.mesh, &View::Angles { azimuth_deg: 30.0, elevation_deg: 20.0 }, &opts).expect("renders")));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
