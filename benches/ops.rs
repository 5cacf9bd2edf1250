//! Matrix operator throughput (cargo bench --bench ops) on a 6 M-sample scan (2048×3072, a
//! lobed shape with 0.05 mm noise and 1 % spikes of ±5 mm): a 5×5 median, spike removal, the
//! default smoothing and the default denoise (the two together). Sized for a 2-core machine:
//! run it with `-- --warm-up-time 1 --measurement-time 3 --sample-size 10`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use orgmesh::ops::kernels::{apply, Kernel};
use orgmesh::ops::spikes::{denoise, remove_spikes, DenoiseOptions, SpikeOptions};
use orgmesh::scan::ClosureSpec;
use orgmesh::{Scan, ScanMeta};
use std::f64::consts::PI;

/// SplitMix64, for reproducible noise without a dependency.
fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

fn scan(rows: usize, cols: usize) -> Scan {
    let mut s = 7u64;
    let z_step = 200.0 / (rows - 1) as f64;
    let meta = ScanMeta { closure: ClosureSpec::Full, z_step, ..ScanMeta::default() };
    let radii = (0..rows * cols)
        .map(|k| {
            let (t, z) = (2.0 * PI * (k % cols) as f64 / cols as f64, (k / cols) as f64 * z_step);
            let noise = 0.05 * (-2.0 * (1.0 - splitmix(&mut s)).ln()).sqrt() * (2.0 * PI * splitmix(&mut s)).cos();
            let spike = if splitmix(&mut s) < 0.01 { if splitmix(&mut s) < 0.5 { 5.0 } else { -5.0 } } else { 0.0 };
            60.0 + 6.0 * (3.0 * t).cos() + 8.0 * (2.0 * PI * z / 240.0).sin() + noise + spike
        })
        .collect();
    Scan::new(rows, cols, radii, meta).expect("a well-formed synthetic scan")
}

fn bench(c: &mut Criterion) {
    let (rows, cols) = (2048usize, 3072usize);
    let scan = scan(rows, cols);
    let mut g = c.benchmark_group("2048x3072");
    g.sample_size(10);
    g.throughput(Throughput::Elements((rows * cols) as u64));
    let median: Kernel = "median:5".parse().expect("a valid spec");
    g.bench_function("median-5x5", |b| b.iter(|| apply(&scan, &median).unwrap()));
    g.bench_function("spikes", |b| b.iter(|| remove_spikes(&scan, &SpikeOptions::default()).unwrap()));
    let d = DenoiseOptions::default();
    let smoothing = d.smoothing.clone().expect("the default denoise smooths");
    g.bench_function("default-smoothing", |b| b.iter(|| apply(&scan, &smoothing).unwrap()));
    g.bench_function("default-denoise", |b| b.iter(|| denoise(&scan, &d).unwrap()));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
