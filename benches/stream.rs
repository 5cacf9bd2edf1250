//! The streamed path by grid size (cargo bench --bench stream): face generation (topology),
//! assembly in memory, the validity check (streamed vs `analyze`), and each streamed writer.
//! Whole commands side by side with peers are in `benches/compare`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use orgmesh::geometry::CylFrame;
use orgmesh::io::stream::{write_streamed, StreamOptions};
use orgmesh::io::MeshFormat;
use orgmesh::scan::rows::SliceRows;
use orgmesh::solid::stream::{BandFaces, StreamMode, StreamSolid};
use orgmesh::{analyze_with, reconstruct, synth, AnalyzeOptions, MeshKind, ReconstructOptions, Topology};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("stream");
    g.sample_size(10);
    for (rows, cols) in [(256usize, 512usize), (512, 1024), (1024, 2048)] {
        let scan = synth::sample(rows, cols, 0.0, 200.0, None, |t, z| synth::vase_radius(60.0, 20.0, 200.0, 0.1, 5.0, t, z));
        let size = format!("{rows}x{cols}");
        g.throughput(Throughput::Elements((rows * cols) as u64));
        let placement = scan.placement().unwrap();
        let topo = Topology::new(placement.grid, MeshKind::Quad).unwrap();
        let solid = StreamSolid::new(&topo, CylFrame::new(&placement), StreamMode::Object).unwrap();
        g.bench_with_input(BenchmarkId::new("topology", &size), &solid, |b, s| {
            b.iter(|| {
                let mut f = BandFaces::default();
                s.outer_faces(0..rows - 1, &mut f);
                f.len()
            })
        });
        let opts = ReconstructOptions::default();
        g.bench_with_input(BenchmarkId::new("assemble-in-memory", &size), &scan, |b, s| b.iter(|| reconstruct(s, &opts).unwrap()));
        let rec = reconstruct(&scan, &opts).unwrap();
        let gate = AnalyzeOptions { self_intersection: false, ..AnalyzeOptions::default() };
        g.bench_with_input(BenchmarkId::new("analyze", &size), &rec.mesh, |b, m| b.iter(|| analyze_with(m, &gate)));
        let radii = SliceRows::new(scan.radii(), cols);
        for format in [MeshFormat::Stl, MeshFormat::Ply, MeshFormat::Obj] {
            let sopts = StreamOptions { format, ..StreamOptions::default() };
            g.bench_with_input(BenchmarkId::new(format!("streamed-{}", format.name().to_lowercase()), &size), &solid, |b, s| {
                b.iter(|| {
                    let mut sink = std::io::sink();
                    write_streamed(s, &radii, None, &sopts, &mut sink, &|_| {}).unwrap().bytes
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
