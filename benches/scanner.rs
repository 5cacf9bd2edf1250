//! Virtual scanner throughput (cargo bench --bench scanner). Sized for a 2-core machine:
//! bunny (69k triangles) at 512×1024, horse (97k) and horse subdivided 1→4 (388k) at 1000×2000.
//! The meshes are found by the tests' rule (tests/common/real.rs): the bunny is vendored in
//! fixtures/real/meshes; the horse (a Cyberware sample with no licence recorded) is not, and is
//! read from ../shared/data/meshes when there, else skipped with a note.

#[path = "../tests/common/real.rs"]
mod real;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use orgmesh::io::read_mesh;
use orgmesh::{Axis, FaceTag, PolyMesh, ScanOptions, Scanner};
use std::collections::HashMap;

fn load(p: &std::path::Path) -> PolyMesh {
    read_mesh(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Each triangle into four through its edge midpoints (shared midpoints kept shared).
fn subdivide(m: &PolyMesh) -> PolyMesh {
    let tri = PolyMesh { tags: vec![FaceTag::Unknown; m.faces.len()], ..m.clone() }.triangulated();
    let mut out = PolyMesh { positions: tri.positions.clone(), ..Default::default() };
    let mut mids: HashMap<(u32, u32), u32> = HashMap::new();
    let mut mid = |a: u32, b: u32, pos: &mut Vec<[f64; 3]>| {
        *mids.entry((a.min(b), a.max(b))).or_insert_with(|| {
            let (p, q) = (pos[a as usize], pos[b as usize]);
            pos.push([0, 1, 2].map(|k| 0.5 * (p[k] + q[k])));
            (pos.len() - 1) as u32
        })
    };
    for f in tri.faces.iter() {
        let (a, b, c) = (f[0], f[1], f[2]);
        let (ab, bc, ca) = (mid(a, b, &mut out.positions), mid(b, c, &mut out.positions), mid(c, a, &mut out.positions));
        for t in [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]] {
            out.faces.push(&t);
        }
    }
    out.tags = vec![FaceTag::Unknown; out.faces.len()];
    out
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("scanner");
    g.sample_size(10);
    let mut cases = Vec::new();
    cases.push(("bunny-69k", load(&real::real("meshes/bunny.ply")), [0.0, 1.0, 0.0], 512, 1024));
    if let Some(p) = real::real_data("meshes/horse.ply") {
        let h = load(&p);
        let h4 = subdivide(&h);
        cases.push(("horse-97k", h, [0.0, 0.0, 1.0], 1000, 2000));
        cases.push(("horse-388k", h4, [0.0, 0.0, 1.0], 1000, 2000));
    } else {
        real::note("skipped: horse-97k, horse-388k: horse.ply is not in this repository (Cyberware sample, no licence recorded; put it in ../shared/data/meshes/)");
    }
    for (name, mesh, dir, rows, cols) in &cases {
        let axis = Axis::through_centroid(mesh, *dir);
        g.throughput(Throughput::Elements(mesh.faces.len() as u64));
        g.bench_function(format!("index-{name}"), |b| b.iter(|| Scanner::new(mesh, &axis).unwrap()));
        let s = Scanner::new(mesh, &axis).unwrap();
        let o = ScanOptions { axis, rows: *rows, cols: *cols, ..Default::default() };
        g.throughput(Throughput::Elements((rows * cols) as u64));
        g.bench_function(format!("scan-{name}-{rows}x{cols}"), |b| b.iter(|| s.scan(&o).unwrap()));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
