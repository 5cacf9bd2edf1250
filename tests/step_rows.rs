//! Operator steps band-wise (`ops::rows::StepRows`, issue 8): the radii served a band at a time
//! are bit for bit those of `ops::run_steps` on the whole scan, for every step kind, on full
//! turns and sectors, sequential and interlaced, whatever the band size; the noise estimate of
//! a noise-scaled bilateral is selected exactly from streaming passes; the errors are the
//! in-memory ones; reads stay within the band and its halo, from any number of threads.

use orgmesh::ops::kernels::{self, Kernel, RangeSigma, Size, UserKernel};
use orgmesh::ops::rows::{row_halo, StepRows, StepRowsError, StepRowsOptions};
use orgmesh::ops::spikes::{DenoiseOptions, SpikeOptions};
use orgmesh::ops::{run_steps, OpError, Step};
use orgmesh::scan::rows::{RowError, RowSource, SliceRows};
use orgmesh::scan::ClosureSpec;
use orgmesh::{Sampling, Scan, ScanMeta};
use proptest::prelude::*;
use std::f64::consts::PI;
use std::sync::atomic::{AtomicUsize, Ordering};

mod common;
use common::Rng;

/// A lumpy surface with noise (σ 0.05), 1.5 % spikes of ±2..5, a step of 1 across the rows,
/// and spike clusters that test the cluster rule across band edges: a vertical pair, a
/// vertical triple (spikes, at the default largest cluster 3) and a vertical run of 5 (a ridge,
/// kept), each a few rows long so a band's cut falls inside it.
fn surface(rows: usize, cols: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng(seed);
    let mut r: Vec<f64> = (0..rows * cols)
        .map(|k| {
            let (i, j) = ((k / cols) as f64, (k % cols) as f64);
            let base = 50.0 + 3.0 * (2.0 * PI * j / cols as f64).sin() + 0.04 * i + if j >= cols as f64 / 2.0 { 1.0 } else { 0.0 };
            let mut v = base + 0.05 * rng.normal();
            if rng.uniform() < 0.015 {
                v += (2.0 + 3.0 * rng.uniform()) * if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
            }
            v
        })
        .collect();
    for (len, col) in [(2usize, cols / 5), (3, 2 * cols / 5), (5, 3 * cols / 4)] {
        let top = rows / 2;
        for i in top.saturating_sub(len / 2)..(top + len - len / 2).min(rows) {
            r[i * cols + col] += 4.0;
        }
    }
    r
}

#[derive(Clone, Copy, Debug)]
struct Grid {
    full: bool,
    interlaced: bool,
}

const GRIDS: [Grid; 4] = [Grid { full: true, interlaced: false }, Grid { full: true, interlaced: true }, Grid { full: false, interlaced: false }, Grid { full: false, interlaced: true }];

fn meta(g: Grid) -> ScanMeta {
    let sampling = if g.interlaced { Sampling::Interlaced } else { Sampling::Sequential };
    if g.full {
        ScanMeta { closure: ClosureSpec::Full, sampling, z_step: 0.5, z0: -3.0, ..ScanMeta::default() }
    } else {
        ScanMeta { closure: ClosureSpec::Sector, theta_step_deg: Some(4.0), theta0_deg: 30.0, sampling, z_step: 0.5, z0: 2.0, ..ScanMeta::default() }
    }
}

fn in_memory(radii: &[f64], rows: usize, cols: usize, meta: &ScanMeta, steps: &[Step]) -> Result<Vec<f64>, OpError> {
    let scan = Scan::new(rows, cols, radii.to_vec(), meta.clone()).map_err(OpError::from)?;
    Ok(run_steps(&scan, steps)?.0.radii().to_vec())
}

/// Every row of `src`, read `band` rows at a time from the first.
fn read_all(src: &dyn RowSource, band: usize) -> Result<Vec<f64>, RowError> {
    let (rows, cols) = src.shape();
    let mut out = vec![0.0; rows * cols];
    for (b, chunk) in out.chunks_mut(band * cols).enumerate() {
        src.read_rows(b * band, chunk)?;
    }
    Ok(out)
}

/// Panics at the first sample whose bits differ, naming it.
fn assert_bits(label: &str, cols: usize, want: &[f64], got: &[f64]) {
    assert_eq!(want.len(), got.len(), "{label}");
    if let Some(k) = (0..want.len()).find(|&k| want[k].to_bits() != got[k].to_bits()) {
        panic!("{label}: sample ({}, {}) is {} band-wise, {} in memory", k / cols, k % cols, got[k], want[k]);
    }
}

fn step(s: &str) -> Step {
    s.parse().unwrap_or_else(|e| panic!("{s}: {e}"))
}

/// Every step kind, and compositions: (label, steps).
fn pipelines(rows: usize) -> Vec<(String, Vec<Step>)> {
    let sharpen = UserKernel::new(3, 5, vec![0.0, -0.5, -1.0, -0.5, 0.0, -0.5, 2.0, 6.0, 2.0, -0.5, 0.0, -0.5, -1.0, -0.5, 0.0]).unwrap();
    let smear = UserKernel::new(5, 3, (0..15).map(|k| 1.0 + k as f64).collect()).unwrap();
    let wide_spikes = SpikeOptions { window: 7, max_cluster: 2, k: 4.0, ..SpikeOptions::default() };
    let mid = rows / 2;
    let mut out: Vec<(String, Vec<Step>)> = [
        "mean:3",
        "mean:5",
        "median:3",
        "median:5",
        "median:2mm",
        "gauss:1",
        "gauss:0.8mm",
        "bilateral:1.5,0.2",
        "bilateral:1,0.2,flat",
        "bilateral:0.5,0.3",
        "bilateral:1.5",
        "bilateral:1,2sigma,flat,steps=3",
        "spikes",
        "denoise",
    ]
    .iter()
    .map(|s| (s.to_string(), vec![step(s)]))
    .collect();
    out.push(("user 3×5 sharpening".into(), vec![Step::Kernel(Kernel::User(sharpen))]));
    out.push(("user 5×3".into(), vec![Step::Kernel(Kernel::User(smear))]));
    out.push(("spikes window 7, cluster 2, k 4".into(), vec![Step::Spikes(wide_spikes)]));
    out.push(("denoise without spikes".into(), vec![Step::Denoise(DenoiseOptions { spikes: None, ..DenoiseOptions::default() })]));
    out.push(("median:3 + gauss:1".into(), vec![step("median:3"), step("gauss:1")]));
    out.push(("spikes + bilateral:1.5".into(), vec![step("spikes"), step("bilateral:1.5")]));
    out.push(("gauss:1 + denoise".into(), vec![step("gauss:1"), step("denoise")]));
    let at_seam = format!("sine:5x7:+0.1@{mid},1");
    out.push((at_seam.clone(), vec![step(&at_seam)]));
    out.push(("gauss:6x4:0.5mm@pos:60,5".into(), vec![step("gauss:6x4:0.5mm@pos:60,5")]));
    let composed = format!("median:3 + cos:4x4:-0.05@{},{} + mean:3", mid + 1, 10);
    out.push((composed, vec![step("median:3"), step(&format!("cos:4x4:-0.05@{},10", mid + 1)), step("mean:3")]));
    out
}

#[test]
fn every_step_kind_is_bit_identical_on_every_grid_and_band_size() {
    let (rows, cols) = (36, 40);
    let radii = surface(rows, cols, 8);
    let mut checked = 0;
    for g in GRIDS {
        let meta = meta(g);
        let src = SliceRows::new(&radii, cols);
        for (label, steps) in pipelines(rows) {
            let want = in_memory(&radii, rows, cols, &meta, &steps).unwrap_or_else(|e| panic!("{label} on {g:?}: {e}"));
            let sr = StepRows::new(&src, &meta, &steps).unwrap_or_else(|e| panic!("{label} on {g:?}: {e}"));
            let changed = want.iter().zip(&radii).filter(|(a, b)| a.to_bits() != b.to_bits()).count();
            assert!(changed > 0, "{label} on {g:?} changed nothing: a vacuous comparison");
            for band in [1, 3, 8, rows] {
                let got = read_all(&sr, band).unwrap();
                assert_bits(&format!("{label} on {g:?}, bands of {band} (halo {})", sr.halo()), cols, &want, &got);
                checked += 1;
            }
        }
    }
    println!("{checked} pipelines × grids × band sizes bit-identical");
}

#[test]
fn halos_per_step() {
    let z = 0.5;
    let h = |s: &str| row_halo(&step(s), z);
    assert_eq!((h("mean:3"), h("median:5"), h("median:2mm"), h("mean:1")), (1, 2, 2, 0));
    // Gaussians: ceil(3σ) rows; 0.8 mm at Δz 0.5 is σ = 1.6 rows.
    assert_eq!((h("gauss:1"), h("gauss:0.8mm"), h("gauss:0.3")), (3, 5, 1));
    // Bilateral: its Gaussian, at least 3 with the tangent plane; steps do not widen it.
    assert_eq!((h("bilateral:1.5"), h("bilateral:0.5,0.2"), h("bilateral:0.5,0.2,flat"), h("bilateral:1.5,0.2,steps=8")), (5, 3, 2, 5));
    // Spikes: half window 2 + cluster 3 + max(2, 3); denoise adds the bilateral's 5.
    assert_eq!((h("spikes"), h("denoise")), (8, 13));
    let wide = SpikeOptions { window: 9, max_cluster: 1, ..SpikeOptions::default() };
    assert_eq!(row_halo(&Step::Spikes(wide), z), 4 + 1 + 4);
    assert_eq!(row_halo(&Step::Kernel(Kernel::User(UserKernel::new(5, 3, vec![1.0; 15]).unwrap())), z), 2);
    assert_eq!(h("sine:41x41:+0.2@3,4"), 0);
    // A length far beyond the grid is clipped to the widest kernel.
    assert_eq!(h("gauss:1e9mm"), kernels::MAX_HALF_WIDTH);
    let src_r = surface(20, 16, 1);
    let src = SliceRows::new(&src_r, 16);
    let sr = StepRows::new(&src, &meta(GRIDS[0]), &[step("median:3"), step("denoise"), step("gauss:1")]).unwrap();
    assert_eq!(sr.halo(), 1 + 13 + 3);
}

#[test]
fn noise_is_selected_exactly_by_streaming_passes() {
    // Odd and even counts of second differences (full turn: rows × cols; sector: rows × (cols - 2)),
    // and quantised radii (many equal values: ties at the median).
    let shapes = [(35, 41, false), (36, 40, false), (17, 23, true)];
    for g in GRIDS {
        for &(rows, cols, quantised) in &shapes {
            let mut radii = surface(rows, cols, rows as u64);
            if quantised {
                radii.iter_mut().for_each(|r| *r = (*r * 20.0).round() / 20.0);
            }
            let meta = meta(g);
            let want = kernels::noise_sigma(&Scan::new(rows, cols, radii.clone(), meta.clone()).unwrap()).unwrap().unwrap();
            let src = SliceRows::new(&radii, cols);
            for collect in [0, 1, 7, 1 << 20] {
                let opts = StepRowsOptions { pass_samples: 3 * cols, select_collect: collect };
                let sr = StepRows::with_options(&src, &meta, &[], &opts).unwrap();
                let got = sr.noise_sigma(&opts).unwrap().unwrap();
                assert_eq!(got.to_bits(), want.to_bits(), "{g:?} {rows}×{cols} collect {collect}: {got} against {want}");
            }
            // After a step, through it: the range sigma resolved is 2.5 × the noise of the
            // filtered scan, in the scan's units.
            let mid = in_memory(&radii, rows, cols, &meta, &[step("median:3")]).unwrap();
            let noise = kernels::noise_sigma(&Scan::new(rows, cols, mid, meta.clone()).unwrap()).unwrap().unwrap();
            let opts = StepRowsOptions { pass_samples: 2 * cols, select_collect: 0 };
            let sr = StepRows::with_options(&src, &meta, &[step("median:3"), step("bilateral:1.5")], &opts).unwrap();
            let Step::Kernel(Kernel::Bilateral { range: RangeSigma::Units(r), .. }) = sr.steps()[1] else { panic!("{:?}", sr.steps()) };
            assert_eq!(r.to_bits(), (kernels::BILATERAL_NOISE_FACTOR * noise).to_bits());
            // 1 pass checking the source, 4 of 16 bits each selecting (nothing collected).
            assert_eq!(sr.passes(), 5);
        }
    }
}

#[test]
fn the_histogram_path_of_the_selection_gives_the_same_radii() {
    let (rows, cols) = (30, 24);
    let radii = surface(rows, cols, 77);
    for g in GRIDS {
        let meta = meta(g);
        let steps = [step("denoise"), step("bilateral:1,3sigma,flat")];
        let want = in_memory(&radii, rows, cols, &meta, &steps).unwrap();
        let src = SliceRows::new(&radii, cols);
        for opts in [StepRowsOptions { pass_samples: cols, select_collect: 0 }, StepRowsOptions { pass_samples: 5 * cols, select_collect: 100 }, StepRowsOptions::default()] {
            let sr = StepRows::with_options(&src, &meta, &steps, &opts).unwrap();
            assert_bits(&format!("{g:?} {opts:?}"), cols, &want, &read_all(&sr, 4).unwrap());
        }
    }
}

#[test]
fn a_noise_free_scan_leaves_a_noise_scaled_bilateral_out() {
    let (rows, cols) = (12, 16);
    let radii = vec![40.0; rows * cols];
    let meta = meta(GRIDS[1]);
    let src = SliceRows::new(&radii, cols);
    let steps = [step("bilateral:1.5"), step("median:3")];
    let sr = StepRows::new(&src, &meta, &steps).unwrap();
    assert_eq!(sr.steps(), &[step("median:3")][..]);
    assert_bits("constant", cols, &in_memory(&radii, rows, cols, &meta, &steps).unwrap(), &read_all(&sr, 5).unwrap());
}

#[test]
fn errors_are_those_of_the_in_memory_steps() {
    let (rows, cols) = (20, 16);
    let radii = surface(rows, cols, 3);
    let meta = meta(GRIDS[0]);
    let src = SliceRows::new(&radii, cols);
    let cases: Vec<Vec<Step>> = vec![
        // Units other than the scan's.
        vec![step("median:3"), step("gauss:0.8in")],
        // A window side built directly, not odd.
        vec![Step::Kernel(Kernel::Median(Size::Samples(4.0)))],
        vec![Step::Spikes(SpikeOptions { window: 4, ..SpikeOptions::default() })],
        // A target off the grid, by sample and by position.
        vec![step("sine:3x3:+0.1@20,0")],
        vec![step("sine:3x3:+0.1@pos:10,100")],
        // An operator wider than the turn.
        vec![step("sine:3x17:+0.1@5,5")],
        // An amount that takes a radius through the axis, after a step.
        vec![step("mean:3"), step("sine:5x5:-60mm@10,3")],
    ];
    for steps in cases {
        let want = in_memory(&radii, rows, cols, &meta, &steps).unwrap_err();
        let got = StepRows::new(&src, &meta, &steps).unwrap_err();
        assert_eq!(got, StepRowsError::Op(want), "{steps:?}");
    }
    // Voids: refused with the first named.
    let mut holed = radii.clone();
    holed[7 * cols + 3] = f64::NAN;
    holed[9 * cols] = -1.0;
    let src = SliceRows::new(&holed, cols);
    assert_eq!(StepRows::new(&src, &meta, &[step("median:3")]).unwrap_err(), StepRowsError::Voids { count: 2, first: (7, 3) });
    // A placement the scan cannot have.
    let bad = ScanMeta { z_step: -1.0, ..meta.clone() };
    let src = SliceRows::new(&radii, cols);
    assert!(matches!(StepRows::new(&src, &bad, &[step("median:3")]), Err(StepRowsError::Op(OpError::Scan(_)))));
    // Rows asked beyond the grid.
    let sr = StepRows::new(&src, &meta, &[step("median:3")]).unwrap();
    assert!(matches!(sr.read_rows(rows - 1, &mut vec![0.0; 2 * cols]), Err(RowError::Range { .. })));
    assert!(matches!(sr.read_rows(0, &mut vec![0.0; cols + 1]), Err(RowError::Range { .. })));
}

/// Dense spikes in vertical runs of 1..6 rows on a surface rising steeply along the axis (its
/// slope tilts every neighbour), every threshold and largest cluster: the cases where a band
/// one row short of the halo gives other radii (found so, for each of the halo's three terms).
#[test]
fn spike_clusters_and_slopes_across_band_edges() {
    let (rows, cols) = (40, 32);
    let meta = ScanMeta { closure: ClosureSpec::Full, z_step: 0.5, ..ScanMeta::default() };
    let mut spikes = 0;
    for seed in 0..60u64 {
        let mut rng = Rng(seed);
        let density = 0.02 + 0.1 * rng.uniform();
        let slope = 0.5 * rng.uniform();
        let mut r: Vec<f64> = (0..rows * cols).map(|k| 50.0 + slope * (k / cols) as f64 + 0.15 * (rng.uniform() - 0.5)).collect();
        for _ in 0..((rows * cols) as f64 * density) as usize {
            let (i, j, len) = ((rng.next() % rows as u64) as usize, (rng.next() % cols as u64) as usize, 1 + (rng.next() % 6) as usize);
            let amp = (0.2 + 3.0 * rng.uniform()) * if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
            for i in i..(i + len).min(rows) {
                r[i * cols + j] += amp;
            }
        }
        for max_cluster in 1..=4 {
            let window = [3, 5, 7][(rng.next() % 3) as usize];
            let opts = SpikeOptions { max_cluster, window, k: 3.0 + 3.0 * rng.uniform(), ..SpikeOptions::default() };
            let steps = [Step::Spikes(opts)];
            let (out, reports) = run_steps(&Scan::new(rows, cols, r.clone(), meta.clone()).unwrap(), &steps).unwrap();
            spikes += reports[0].spikes.map_or(0, |s| s.detected);
            let src = SliceRows::new(&r, cols);
            let sr = StepRows::new(&src, &meta, &steps).unwrap();
            assert_bits(&format!("seed {seed}, {steps:?}"), cols, out.radii(), &read_all(&sr, 1).unwrap());
        }
    }
    println!("{spikes} spikes replaced band-wise as in memory");
}

/// Counts the rows each read asks for.
struct Counting<'a> {
    inner: SliceRows<'a>,
    most: AtomicUsize,
    calls: AtomicUsize,
}

impl RowSource for Counting<'_> {
    fn shape(&self) -> (usize, usize) {
        self.inner.shape()
    }
    fn read_rows(&self, first: usize, out: &mut [f64]) -> Result<(), RowError> {
        self.most.fetch_max(out.len() / self.shape().1, Ordering::Relaxed);
        self.calls.fetch_add(1, Ordering::Relaxed);
        self.inner.read_rows(first, out)
    }
}

#[test]
fn reads_stay_within_the_band_and_its_halo_from_many_threads() {
    let (rows, cols) = (200, 32);
    let radii = surface(rows, cols, 5);
    for g in GRIDS {
        let meta = meta(g);
        let steps = [step("spikes"), step("bilateral:1.5"), step("median:3")];
        let want = in_memory(&radii, rows, cols, &meta, &steps).unwrap();
        let src = Counting { inner: SliceRows::new(&radii, cols), most: AtomicUsize::new(0), calls: AtomicUsize::new(0) };
        let opts = StepRowsOptions { pass_samples: 10 * cols, ..StepRowsOptions::default() };
        let sr = StepRows::with_options(&src, &meta, &steps, &opts).unwrap();
        let h = sr.halo();
        assert_eq!(h, 8 + 5 + 1);
        src.most.store(0, Ordering::Relaxed);
        // Four threads reading interleaved bands of 6 rows at once.
        let band = 6;
        let mut got = vec![0.0; rows * cols];
        let parts: Vec<(usize, &mut [f64])> = got.chunks_mut(band * cols).enumerate().collect();
        let mut lanes: Vec<Vec<(usize, &mut [f64])>> = (0..4).map(|_| Vec::new()).collect();
        for (b, part) in parts {
            lanes[b % 4].push((b, part));
        }
        std::thread::scope(|s| {
            for lane in lanes {
                let sr = &sr;
                s.spawn(move || {
                    for (b, part) in lane {
                        sr.read_rows(b * band, part).unwrap();
                    }
                });
            }
        });
        assert_bits(&format!("{g:?}, 4 threads"), cols, &want, &got);
        // The band, its halo each side, and one more row to start on an even row.
        let most = src.most.load(Ordering::Relaxed);
        assert!(most <= band + 2 * h + 1, "{g:?}: a read of {most} rows for bands of {band} with halo {h}");
        assert!(most < rows, "{g:?}: a band read the whole scan");
    }
}

#[test]
#[ignore = "timing: cargo test --release --test step_rows -- --ignored --nocapture --test-threads=1"]
fn median_3_band_wise_against_in_memory_on_2000_by_3000() {
    use rayon::prelude::*;
    use std::time::Instant;
    let (rows, cols) = (2000, 3000);
    let radii = surface(rows, cols, 2026);
    let meta = ScanMeta { closure: ClosureSpec::Full, ..ScanMeta::default() };
    let steps = [step("median:3")];
    let scan = Scan::new(rows, cols, radii.clone(), meta.clone()).unwrap();
    let best = |f: &mut dyn FnMut() -> Vec<f64>| {
        let mut t = f64::INFINITY;
        let mut out = Vec::new();
        for _ in 0..3 {
            let t0 = Instant::now();
            out = f();
            t = t.min(t0.elapsed().as_secs_f64());
        }
        (t, out)
    };
    let (t_mem, want) = best(&mut || run_steps(&scan, &steps).unwrap().0.radii().to_vec());
    let src = SliceRows::new(&radii, cols);
    let t0 = Instant::now();
    let sr = StepRows::new(&src, &meta, &steps).unwrap();
    let t_new = t0.elapsed().as_secs_f64();
    for band_cells in [32_768usize, 1 << 18] {
        let per = (band_cells / cols).max(1);
        let (t_rows, got) = best(&mut || {
            let mut out = vec![0.0; rows * cols];
            out.par_chunks_mut(per * cols).enumerate().for_each(|(b, part)| sr.read_rows(b * per, part).unwrap());
            out
        });
        assert_bits("timing", cols, &want, &got);
        println!("median:3 on {rows}×{cols}: in memory (run_steps) {:.3} s; StepRows::new {:.3} s, all rows in parallel bands of {per} rows {:.3} s ({:.2}× in memory)", t_mem, t_new, t_rows, t_rows / t_mem);
    }
}

#[test]
#[ignore = "timing: cargo test --release --test step_rows -- --ignored --nocapture --test-threads=1"]
fn denoise_band_wise_against_in_memory_on_2000_by_3000() {
    use rayon::prelude::*;
    use std::time::Instant;
    let (rows, cols) = (2000, 3000);
    let radii = surface(rows, cols, 2027);
    let meta = ScanMeta { closure: ClosureSpec::Full, ..ScanMeta::default() };
    let steps = [step("denoise")];
    let scan = Scan::new(rows, cols, radii.clone(), meta.clone()).unwrap();
    let t0 = Instant::now();
    let want = run_steps(&scan, &steps).unwrap().0.radii().to_vec();
    let t_mem = t0.elapsed().as_secs_f64();
    let src = SliceRows::new(&radii, cols);
    let t0 = Instant::now();
    let sr = StepRows::new(&src, &meta, &steps).unwrap();
    let t_new = t0.elapsed().as_secs_f64();
    let per = (1usize << 18).div_ceil(cols);
    let t0 = Instant::now();
    let mut got = vec![0.0; rows * cols];
    got.par_chunks_mut(per * cols).enumerate().for_each(|(b, part)| sr.read_rows(b * per, part).unwrap());
    let t_rows = t0.elapsed().as_secs_f64();
    assert_bits("timing", cols, &want, &got);
    println!(
        "denoise on {rows}×{cols}: in memory (run_steps) {t_mem:.2} s; StepRows::new {t_new:.2} s ({} passes, halo {}), all rows in parallel bands of {per} rows {t_rows:.2} s",
        sr.passes(),
        sr.halo()
    );
}

/// A random small case: shape, grid, surface seed, pipeline index, band size.
fn case() -> impl Strategy<Value = (usize, usize, usize, u64, usize, usize)> {
    (2usize..=14, 4usize..=14, 0usize..4, any::<u64>(), 0usize..12, 1usize..=15)
}

fn random_pipeline(k: usize, rows: usize, cols: usize) -> Vec<Step> {
    let s = |x: &str| step(x);
    match k {
        0 => vec![s("median:3")],
        1 => vec![s("mean:5")],
        2 => vec![s("gauss:0.8")],
        3 => vec![s("bilateral:1,0.2")],
        4 => vec![s("bilateral:1.5")],
        5 => vec![s("spikes")],
        6 => vec![s("denoise")],
        7 => vec![Step::Kernel(Kernel::User(UserKernel::new(3, 3, vec![0.0, -1.0, 0.0, -1.0, 8.0, -1.0, 0.0, -1.0, 0.0]).unwrap()))],
        8 => vec![s("median:3"), s("gauss:1")],
        9 => vec![s(&format!("sine:3x3:+0.1@{},{}", rows / 2, cols - 1)), s("mean:3")],
        10 => vec![s("spikes:4"), s("bilateral:0.7,2sigma,flat")],
        _ => vec![s("gauss:1mm"), s("median:1mm")],
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(96),
        rng_seed: proptest::test_runner::RngSeed::Fixed(
            std::env::var("PROPTEST_RNG_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(20260408)),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]
    #[test]
    fn random_small_scans_are_bit_identical_band_wise((rows, cols, grid, seed, k, band) in case()) {
        let g = GRIDS[grid];
        let meta = meta(g);
        let radii = surface(rows, cols, seed);
        let steps = random_pipeline(k, rows, cols);
        let src = SliceRows::new(&radii, cols);
        match in_memory(&radii, rows, cols, &meta, &steps) {
            Ok(want) => {
                let opts = StepRowsOptions { pass_samples: 2 * cols, select_collect: (seed % 3) as usize * 20 };
                let sr = StepRows::with_options(&src, &meta, &steps, &opts).unwrap();
                let got = read_all(&sr, band.min(rows)).unwrap();
                if let Some(k) = (0..want.len()).find(|&k| want[k].to_bits() != got[k].to_bits()) {
                    prop_assert!(false, "{g:?} {rows}×{cols} {steps:?} bands of {band}: sample ({}, {}) {} against {}", k / cols, k % cols, got[k], want[k]);
                }
            }
            Err(e) => prop_assert_eq!(StepRows::with_options(&src, &meta, &steps, &StepRowsOptions::default()).unwrap_err(), StepRowsError::Op(e)),
        }
    }
}
