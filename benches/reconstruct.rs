//! Reconstruction throughput on synthetic scans (cargo bench). Sized for a 2-core machine.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use orgmesh::io::{write_mesh_to, Encoding, MeshFormat, WriteOptions};
use orgmesh::{analyze, analyze_with, reconstruct, synth, AnalyzeOptions, CapStyle, Mode, ReconstructOptions};

fn bench(c: &mut Criterion) {
    let (rows, cols) = (512usize, 1024usize);
    let scan = synth::sample(rows, cols, 0.0, 200.0, None, |t, z| synth::vase_radius(60.0, 20.0, 200.0, 0.1, 5.0, t, z));
    let mut g = c.benchmark_group("512x1024");
    g.sample_size(10);
    g.throughput(Throughput::Elements((rows * cols) as u64));
    for mode in [Mode::Object, Mode::Scene] {
        let opts = ReconstructOptions { mode, cap: CapStyle::Fan, ..Default::default() };
        g.bench_function(format!("reconstruct-{}", mode.name()), |b| b.iter(|| reconstruct(&scan, &opts).unwrap()));
    }
    let rec = reconstruct(&scan, &ReconstructOptions { cap: CapStyle::Fan, ..Default::default() }).unwrap();
    // `analyze` runs the exact self-intersection test; the pipeline's gate skips it for quads.
    g.bench_function("analyze", |b| b.iter(|| analyze(&rec.mesh)));
    let gate = AnalyzeOptions { self_intersection: false, ..AnalyzeOptions::default() };
    g.bench_function("analyze-without-self-intersection", |b| b.iter(|| analyze_with(&rec.mesh, &gate)));
    let tri = rec.mesh.triangulated();
    g.bench_function("write-binary-stl", |b| {
        b.iter(|| {
            let mut buf = Vec::with_capacity(60 << 20);
            write_mesh_to(&mut buf, &tri, MeshFormat::Stl, &WriteOptions { encoding: Encoding::Binary, ..WriteOptions::default() }).unwrap();
            buf
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
