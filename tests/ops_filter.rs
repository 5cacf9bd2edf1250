//! Matrix filter kernels and spike removal (issue 12, items 1–2): the acceptance figures on a
//! synthetic truth, edges, the seam, voids, interlaced rows, lengths against samples, sector
//! ends, and the face listing left alone. The measured figures are printed (`--nocapture`).

use orgmesh::ops::kernels::{apply, noise_sigma, Kernel, UserKernel};
use orgmesh::ops::spikes::{denoise, remove_spikes, DenoiseOptions, SpikeOptions, SpikeStats};
use orgmesh::ops::OpError;
use orgmesh::scan::ClosureSpec;
use orgmesh::{reconstruct, MeshKind, ReconstructOptions, SampleStatus, Sampling, Scan, ScanMeta};
use std::f64::consts::PI;

mod common;
use common::Rng;

const ROWS: usize = 256;
const COLS: usize = 512;
const NOISE: f64 = 0.05;
const SPIKE: f64 = 5.0;
const SPIKE_FRACTION: f64 = 0.01;
/// A small real feature: a step of 6 noise σ, which an edge-preserving smoothing should keep.
const SMALL_STEP: f64 = 0.3;

fn full_meta(z_step: f64) -> ScanMeta {
    ScanMeta { closure: ClosureSpec::Full, z_step, ..ScanMeta::default() }
}

/// A smooth shape: lobed in θ, waved along z, sloped at both ends of the rows.
fn smooth_truth() -> Scan {
    let z_step = 100.0 / (ROWS - 1) as f64;
    Scan::from_fn(ROWS, COLS, full_meta(z_step), |i, j| {
        let (t, z) = (2.0 * PI * j as f64 / COLS as f64, i as f64 * z_step);
        40.0 + 3.0 * (3.0 * t).cos() + 4.0 * (2.0 * PI * z / 120.0 + 0.3).sin()
    })
    .unwrap()
}

/// A radial step of `h` mm at j = 256 (and back at the seam): 40 mm for j < 256, 40 + h beyond.
fn step_truth_of(h: f64) -> Scan {
    Scan::from_fn(ROWS, COLS, full_meta(0.4), |_, j| if j < COLS / 2 { 40.0 } else { 40.0 + h }).unwrap()
}

fn step_truth() -> Scan {
    step_truth_of(5.0)
}

fn with_radii(scan: &Scan, radii: Vec<f64>) -> Scan {
    Scan::new(scan.rows(), scan.cols(), radii, scan.meta.clone()).unwrap()
}

fn noisy(truth: &Scan, seed: u64) -> Scan {
    let mut rng = Rng(seed);
    with_radii(truth, truth.radii().iter().map(|r| r + NOISE * rng.normal()).collect())
}

/// The noisy scan with `SPIKE_FRACTION` of its samples (distinct, uniformly drawn) moved by
/// ±`SPIKE`; returns the spike positions.
fn spiked(noisy: &Scan, seed: u64) -> (Scan, Vec<usize>) {
    let n = noisy.radii().len();
    let mut rng = Rng(seed);
    let mut idx: Vec<usize> = (0..n).collect();
    let count = (SPIKE_FRACTION * n as f64).round() as usize;
    for a in 0..count {
        let b = a + (rng.next() % (n - a) as u64) as usize;
        idx.swap(a, b);
    }
    idx.truncate(count);
    let mut radii = noisy.radii().to_vec();
    for &k in &idx {
        radii[k] += if rng.next() & 1 == 0 { SPIKE } else { -SPIKE };
    }
    (with_radii(noisy, radii), idx)
}

fn errors(out: &Scan, truth: &Scan) -> (f64, f64) {
    let d: Vec<f64> = out.radii().iter().zip(truth.radii()).map(|(a, b)| a - b).collect();
    let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
    (rms, d.iter().fold(0.0f64, |m, x| m.max(x.abs())))
}

/// The row-averaged profile of `out − truth` and of `out` across the step at `j = 256`, by
/// signed distance in cells from the step (the step lies between cells −1 and 0).
fn step_profile(out: &Scan, truth: &Scan, from: isize, to: isize) -> Vec<(isize, f64, f64)> {
    (from..to)
        .map(|d| {
            let j = (COLS as isize / 2 + d).rem_euclid(COLS as isize) as usize;
            let (mut e, mut v) = (0.0, 0.0);
            for i in 0..ROWS {
                e += out.r(i, j) - truth.r(i, j);
                v += out.r(i, j);
            }
            (d, e / ROWS as f64, v / ROWS as f64)
        })
        .collect()
}

/// 10–90 % rise of a row-averaged step profile, in cells (linear interpolation between cells).
fn rise(profile: &[(isize, f64, f64)], lo: f64, hi: f64) -> f64 {
    let cross = |level: f64| {
        let t = lo + level * (hi - lo);
        profile.windows(2).find(|w| w[0].2 < t && w[1].2 >= t).map(|w| w[0].0 as f64 + (t - w[0].2) / (w[1].2 - w[0].2)).unwrap()
    };
    cross(0.9) - cross(0.1)
}

/// Everything the acceptance asks of a pipeline, measured.
#[derive(Debug)]
struct Figures {
    detected: Option<f64>,
    false_noise_only: Option<f64>,
    rms_ratio: f64,
    max_err: f64,
    step_move: f64,
    step_rise: f64,
    seam_rise: f64,
    small_rise: f64,
}

struct Bench {
    truth: Scan,
    noise_only: Scan,
    spiky: Scan,
    spikes: Vec<usize>,
    noise_rms: f64,
    step_noisy: Scan,
    small_noisy: Scan,
}

impl Bench {
    fn new() -> Bench {
        let truth = smooth_truth();
        let noise_only = noisy(&truth, 1);
        let (spiky, spikes) = spiked(&noise_only, 2);
        let noise_rms = errors(&noise_only, &truth).0;
        let (step_noisy, _) = spiked(&noisy(&step_truth(), 3), 4);
        let small_noisy = noisy(&step_truth_of(SMALL_STEP), 5);
        Bench { truth, noise_only, spiky, spikes, noise_rms, step_noisy, small_noisy }
    }

    fn measure(&self, run: impl Fn(&Scan) -> (Scan, Option<SpikeStats>)) -> Figures {
        let (out, stats) = run(&self.spiky);
        let detected = stats.map(|_| self.spikes.iter().filter(|&&k| out.status()[k] == SampleStatus::Replaced).count() as f64 / self.spikes.len() as f64);
        let false_noise_only = stats.map(|_| {
            let (clean, _) = run(&self.noise_only);
            clean.count(SampleStatus::Replaced) as f64 / clean.radii().len() as f64
        });
        let (rms, max_err) = errors(&out, &self.truth);
        let (step, _) = run(&self.step_noisy);
        let p = step_profile(&step, &step_truth(), -12, 12);
        // Samples more than 2 cells from the step: cells ≤ −3 or ≥ 2, centres ≥ 2.5 cells away.
        let step_move = p.iter().filter(|(d, _, _)| *d <= -3 || *d >= 2).fold(0.0f64, |m, (_, e, _)| m.max(e.abs()));
        // At the seam the radius falls from 45 to 40: mirror it into a rising profile.
        let seam: Vec<(isize, f64, f64)> = step_profile(&step, &step_truth(), 244, 268).into_iter().map(|(d, e, v)| (d, e, 85.0 - v)).collect();
        let (small, _) = run(&self.small_noisy);
        let small_rise = rise(&step_profile(&small, &step_truth_of(SMALL_STEP), -12, 12), 40.0, 40.0 + SMALL_STEP);
        Figures { detected, false_noise_only, rms_ratio: rms / self.noise_rms, max_err, step_move, step_rise: rise(&p, 40.0, 45.0), seam_rise: rise(&seam, 40.0, 45.0), small_rise }
    }
}

fn pipeline(spikes: Option<SpikeOptions>, smoothing: &str) -> impl Fn(&Scan) -> (Scan, Option<SpikeStats>) {
    let opts = DenoiseOptions { spikes: spikes.clone(), smoothing: Some(smoothing.parse().unwrap()) };
    move |s: &Scan| {
        let (out, st) = denoise(s, &opts).unwrap();
        (out, opts.spikes.as_ref().map(|_| st))
    }
}

fn print(name: &str, f: &Figures) {
    let pct = |x: Option<f64>| x.map_or("—".to_string(), |v| format!("{:.2} %", 100.0 * v));
    eprintln!(
        "| {name:<42} | {:>8} | {:>8} | {:.3} | {:.3} | {:.3} | {:.2} / {:.2} | {:.2} |",
        pct(f.detected),
        pct(f.false_noise_only),
        f.rms_ratio,
        f.max_err,
        f.step_move,
        f.step_rise,
        f.seam_rise,
        f.small_rise
    );
}

#[test]
fn default_denoise_meets_the_acceptance_figures_and_beats_the_baseline() {
    let b = Bench::new();
    eprintln!("noise-only RMS {:.4} mm over {} samples, {} spikes of ±{SPIKE} mm", b.noise_rms, b.truth.radii().len(), b.spikes.len());
    eprintln!("| pipeline | spikes found | false (noise only) | RMS / noise RMS | max err mm | step move mm | 10–90 % rise step / seam | rise of a 0.3 mm step |");
    let baseline = b.measure(|s| (apply(&apply(s, &"median:5".parse().unwrap()).unwrap(), &"gauss:1.5".parse().unwrap()).unwrap(), None));
    print("median:5 then gauss:1.5 (baseline)", &baseline);
    let sp = Some(SpikeOptions::default());
    let mut candidates: Vec<(String, Option<SpikeOptions>, &str)> = Vec::new();
    let kernels = [
        "gauss:1.5",
        "median:3",
        "median:5",
        "bilateral:1.5,3sigma,flat,steps=1",
        "bilateral:1.5,6sigma,flat,steps=1",
        "bilateral:1.5,2.5sigma,steps=1",
        "bilateral:1.5,4sigma,steps=1",
        "bilateral:1,2.5sigma",
        "bilateral:1.5,2sigma",
        "bilateral:1.5,3sigma",
        "bilateral:1.5,4sigma",
        "bilateral:1.75,2.5sigma",
        "bilateral:2,3sigma",
        "bilateral:1.5,2.5sigma,steps=3",
    ];
    for k in kernels {
        candidates.push((format!("spikes then {k}"), sp.clone(), k));
    }
    candidates.push(("spikes 3×3 then bilateral:1.5,2.5sigma".into(), Some(SpikeOptions { window: 3, ..SpikeOptions::default() }), "bilateral:1.5,2.5sigma"));
    for (name, s, k) in candidates {
        print(&name, &b.measure(pipeline(s, k)));
    }
    let d = DenoiseOptions::default();
    let f = b.measure(|s| {
        let (out, st) = denoise(s, &d).unwrap();
        (out, Some(st))
    });
    print("default: spikes then bilateral:1.5,2.5sigma", &f);
    assert!(f.detected.unwrap() >= 0.99, "{f:?}");
    assert!(f.false_noise_only.unwrap() < 0.001, "{f:?}");
    assert!(f.rms_ratio <= 0.3 && f.rms_ratio <= baseline.rms_ratio, "{f:?} vs {baseline:?}");
    assert!(f.max_err < 0.2 && f.max_err <= baseline.max_err, "{f:?} vs {baseline:?}");
    assert!(f.step_move < 0.02, "{f:?}");
    assert!(f.step_rise <= 2.0 && f.seam_rise <= 2.0, "{f:?}");
    // The range sigma's reason: a step of 6 noise σ stays within about one cell too.
    assert!(f.small_rise <= 1.5, "{f:?}");
    // The baseline blurs the step: the reason the default is not it.
    assert!(baseline.step_rise > 2.0 || baseline.step_move >= 0.02, "{baseline:?}");
}

/// Spikes of `amplitude` on the noisy truth (same positions as the bench's).
fn spiked_by(noisy: &Scan, seed: u64, amplitude: f64) -> (Scan, Vec<usize>) {
    let (s, idx) = spiked(noisy, seed);
    let scale = amplitude / SPIKE;
    (with_radii(noisy, noisy.radii().iter().zip(s.radii()).map(|(n, x)| n + scale * (x - n)).collect()), idx)
}

#[test]
fn spike_detection_defaults_by_measurement() {
    let b = Bench::new();
    let n = b.truth.radii().len() as f64;
    let second_noise = noisy(&b.truth, 7);
    eprintln!("| k | window | found ±5 mm | found ±0.5 mm | found ±0.3 mm | false (spiky scan) | false (noise only, 2 scans) |");
    for (k, window) in [(4.0, 5), (5.0, 5), (6.0, 5), (8.0, 5), (6.0, 3), (6.0, 7)] {
        let o = SpikeOptions { k, window, ..SpikeOptions::default() };
        let (out, stats) = remove_spikes(&b.spiky, &o).unwrap();
        let found = b.spikes.iter().filter(|&&kk| out.status()[kk] == SampleStatus::Replaced).count();
        let small = |amp: f64| {
            let (s, idx) = spiked_by(&b.noise_only, 2, amp);
            let (o2, _) = remove_spikes(&s, &o).unwrap();
            100.0 * idx.iter().filter(|&&kk| o2.status()[kk] == SampleStatus::Replaced).count() as f64 / idx.len() as f64
        };
        let (clean, clean_stats) = remove_spikes(&b.noise_only, &o).unwrap();
        let (_, clean2) = remove_spikes(&second_noise, &o).unwrap();
        let false_clean = (clean_stats.detected + clean2.detected) as f64 / (2.0 * n);
        eprintln!(
            "| {k} | {window} | {:.2} % | {:.2} % | {:.2} % | {:.3} % | {:.4} % |",
            100.0 * found as f64 / b.spikes.len() as f64,
            small(0.5),
            small(0.3),
            100.0 * (stats.detected - found) as f64 / n,
            100.0 * false_clean
        );
        assert_eq!(stats.detected, out.count(SampleStatus::Replaced));
        assert_eq!(clean_stats.detected, clean.count(SampleStatus::Replaced));
        assert_eq!(stats.raised + stats.lowered, stats.detected);
        if o == SpikeOptions::default() {
            assert!(found as f64 >= 0.99 * b.spikes.len() as f64 && false_clean < 0.001);
            assert_eq!(stats.examined, b.truth.radii().len());
            // Replaced spikes lie within a few noise σ of the truth.
            let worst = b.spikes.iter().filter(|&&kk| out.status()[kk] == SampleStatus::Replaced).map(|&kk| (out.radii()[kk] - b.truth.radii()[kk]).abs()).fold(0.0, f64::max);
            eprintln!("worst replaced spike: {worst:.4} mm from the truth");
            assert!(worst < 4.0 * NOISE);
        }
    }
}

#[test]
fn features_are_not_spikes() {
    // A raised 6×6 patch, a one-sample ridge along z and a step: no sample of them is a spike,
    // on a noise-free scan and on a noisy one.
    let truth = Scan::from_fn(64, 128, full_meta(0.5), |i, j| {
        let patch = (20..26).contains(&i) && (30..36).contains(&j);
        let ridge = j == 70 && (10..50).contains(&i);
        40.0 + if patch || ridge { 2.0 } else { 0.0 } + if j >= 100 { 3.0 } else { 0.0 }
    })
    .unwrap();
    for scan in [truth.clone(), noisy(&truth, 9)] {
        let (_, stats) = remove_spikes(&scan, &SpikeOptions::default()).unwrap();
        assert_eq!(stats.detected, 0, "{stats:?}");
    }
    // One sample raised alone is a spike, even at a sector corner (the cut support).
    let mut r = truth.radii().to_vec();
    r[0] += 2.0;
    r[truth.cols() * 40 + 90] -= 2.0;
    let meta = ScanMeta { closure: ClosureSpec::Sector, theta_step_deg: Some(1.0), ..truth.meta.clone() };
    let sector = Scan::new(truth.rows(), truth.cols(), r, meta).unwrap();
    let (out, stats) = remove_spikes(&sector, &SpikeOptions::default()).unwrap();
    assert_eq!((stats.detected, stats.raised, stats.lowered), (2, 1, 1));
    assert_eq!((out.status()[0], out.radii()[0]), (SampleStatus::Replaced, 40.0));
}

fn rotate(scan: &Scan, k: usize) -> Scan {
    let c = scan.cols();
    with_radii(scan, (0..scan.radii().len()).map(|n| scan.radii()[(n / c) * c + (n % c + c - k) % c]).collect())
}

fn rotated_back(scan: &Scan, k: usize) -> Vec<f64> {
    rotate(scan, scan.cols() - k).radii().to_vec()
}

#[test]
fn the_seam_is_filtered_like_any_other_column() {
    // A spike cluster and a bump straddling j = 0.
    let b = Bench::new();
    let mut r = b.spiky.radii().to_vec();
    for i in 100..110 {
        for dj in -4isize..4 {
            r[i * COLS + dj.rem_euclid(COLS as isize) as usize] += 1.5;
        }
    }
    r[50 * COLS] += SPIKE;
    r[50 * COLS + COLS - 1] -= SPIKE;
    let scan = with_radii(&b.spiky, r);
    let specs = ["mean:5", "median:5", "gauss:1.5", "gauss:0.8mm", "median:2mm", "bilateral:1.5,3sigma", "bilateral:0.6mm,0.2"];
    for k in [1, 37, 256, 511] {
        let rot = rotate(&scan, k);
        for spec in specs {
            let kern: Kernel = spec.parse().unwrap();
            let a = apply(&scan, &kern).unwrap();
            let back = rotated_back(&apply(&rot, &kern).unwrap(), k);
            assert!(a.radii().iter().zip(&back).all(|(x, y)| x.to_bits() == y.to_bits()), "{spec} k={k}");
        }
        let user = Kernel::User(UserKernel::new(3, 5, vec![1.0, 2.0, 3.0, 2.0, 1.0, 0.0, 1.0, 5.0, 1.0, 0.0, -1.0, 2.0, 3.0, 2.0, -1.0]).unwrap());
        assert_eq!(apply(&scan, &user).unwrap().radii(), &rotated_back(&apply(&rot, &user).unwrap(), k)[..], "user k={k}");
        let (a, sa) = denoise(&scan, &DenoiseOptions::default()).unwrap();
        let (c, sc) = denoise(&rot, &DenoiseOptions::default()).unwrap();
        assert_eq!(sa, sc);
        assert_eq!(a.radii(), &rotated_back(&c, k)[..], "denoise k={k}");
        let status_back: Vec<SampleStatus> = (0..a.radii().len()).map(|n| c.status()[(n / COLS) * COLS + (n % COLS + k) % COLS]).collect();
        assert_eq!(a.status(), &status_back[..]);
    }
}

fn all_kernels() -> Vec<Kernel> {
    let mut v: Vec<Kernel> = ["mean:5", "median:5", "median:4mm", "gauss:1.5", "gauss:0.8mm", "bilateral:1.5,3sigma", "bilateral:1.5,0.5"].iter().map(|s| s.parse().unwrap()).collect();
    v.push(Kernel::User(UserKernel::new(3, 3, vec![1.0, 2.0, 1.0, 2.0, 4.0, 2.0, 1.0, 2.0, 1.0]).unwrap()));
    v.push(Kernel::User(UserKernel::new(3, 3, vec![0.0, -1.0, 0.0, -1.0, 6.0, -1.0, 0.0, -1.0, 0.0]).unwrap()));
    v
}

#[test]
fn voids_stay_voids_and_take_no_part() {
    let truth = smooth_truth();
    let base = noisy(&truth, 5);
    let mut rng = Rng(6);
    let voids: Vec<bool> = (0..base.radii().len()).map(|_| rng.uniform() < 0.03).collect();
    let garbage = |g: f64| with_radii(&base, base.radii().iter().zip(&voids).map(|(&r, &v)| if v { g } else { r }).collect());
    let (a, b) = (garbage(f64::NAN), garbage(-7.0));
    assert_eq!(a.count(SampleStatus::Void), voids.iter().filter(|&&v| v).count());
    let constant = with_radii(&a, a.radii().iter().map(|r| if r.is_nan() { f64::NAN } else { 40.0 }).collect());
    for k in all_kernels() {
        let (oa, ob) = (apply(&a, &k).unwrap(), apply(&b, &k).unwrap());
        for (n, &void) in voids.iter().enumerate() {
            if void {
                assert!(oa.radii()[n].is_nan() && ob.radii()[n] == -7.0 && oa.status()[n] == SampleStatus::Void, "{k}");
            } else {
                assert_eq!(oa.radii()[n].to_bits(), ob.radii()[n].to_bits(), "{k} at {n}");
            }
        }
        // Renormalised over what is present: a constant stays constant.
        let oc = apply(&constant, &k).unwrap();
        assert!(oc.radii().iter().zip(&voids).all(|(&r, &v)| v || (r - 40.0).abs() < 1e-12), "{k}");
    }
    let (oa, _) = denoise(&a, &DenoiseOptions::default()).unwrap();
    let (ob, _) = denoise(&b, &DenoiseOptions::default()).unwrap();
    assert_eq!(oa.status(), ob.status());
    assert!(oa.radii().iter().zip(ob.radii()).zip(&voids).all(|((x, y), &v)| if v { x.is_nan() && *y == -7.0 } else { x == y }));
}

#[test]
fn interlaced_rows_are_filtered_at_their_own_angles() {
    // r linear in the angle of each sample (odd rows half a step further) and in z: every
    // symmetric kernel keeps it in the interior; reading odd rows at the even rows' angles
    // would be off by half a step of slope.
    let (rows, cols, step) = (40, 90, 1.0);
    let make = |sampling| {
        let meta = ScanMeta { closure: ClosureSpec::Sector, theta_step_deg: Some(step), sampling, z_step: 0.5, ..ScanMeta::default() };
        Scan::from_fn(rows, cols, meta, |i, j| {
            let theta = (j as f64 + if i % 2 == 1 { 0.5 } else { 0.0 }) * step;
            30.0 + 0.2 * theta + 0.1 * i as f64
        })
        .unwrap()
    };
    let (inter, seq) = (make(Sampling::Interlaced), make(Sampling::Sequential));
    let interior = |i: usize, j: usize| (8..rows - 8).contains(&i) && (12..cols - 12).contains(&j);
    let kernels: Vec<Kernel> = ["mean:5", "mean:3", "median:5", "median:3", "gauss:1.5", "gauss:0.4mm", "bilateral:1.5,50"].iter().map(|s| s.parse().unwrap()).chain([Kernel::User(UserKernel::new(3, 5, vec![1.0, 2.0, 3.0, 2.0, 1.0, 2.0, 3.0, 4.0, 3.0, 2.0, 1.0, 2.0, 3.0, 2.0, 1.0]).unwrap())]).collect();
    for k in &kernels {
        let out = apply(&inter, k).unwrap();
        let worst = (0..rows * cols).filter(|&n| interior(n / cols, n % cols)).map(|n| (out.radii()[n] - inter.radii()[n]).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-9, "{k}: {worst}");
        // The same radii taken as a sequential grid are not a linear field: the kernels move them.
        let wrong = apply(&seq, k).unwrap();
        let moved = (0..rows * cols).filter(|&n| interior(n / cols, n % cols)).map(|n| (wrong.radii()[n] - seq.radii()[n]).abs()).fold(0.0, f64::max);
        if !matches!(k, Kernel::Median(_)) {
            assert!(moved > 1e-3, "{k}: {moved}");
        }
    }
    // Spikes on an interlaced grid are found and the field is not.
    let mut r = inter.radii().to_vec();
    r[21 * cols + 40] += 3.0;
    let (out, stats) = remove_spikes(&Scan::new(rows, cols, r, inter.meta.clone()).unwrap(), &SpikeOptions::default()).unwrap();
    assert_eq!(stats.detected, 1);
    assert!((out.radii()[21 * cols + 40] - inter.radii()[21 * cols + 40]).abs() < 1e-9);
}

#[test]
fn lengths_convert_by_the_local_arc_and_the_row_step() {
    // A cylinder whose arc step equals its row step: a length kernel is the sample kernel of
    // length / step. At twice the radius the same length spans half the columns. The radii
    // vary by 1e-6 only, so each sample's own arc is the cylinder's to 5e-8 and the kernels'
    // differences stay below 1e-12 while they move samples by ~1e-6.
    let (rows, cols, radius) = (48, 360, 20.0);
    let arc = radius * (360.0f64 / cols as f64).to_radians();
    let mut rng = Rng(11);
    let scan = Scan::new(rows, cols, (0..rows * cols).map(|_| radius + 1e-6 * rng.normal()).collect(), full_meta(arc)).unwrap();
    for (mm, samples) in [(format!("gauss:{}mm", 1.5 * arc), "gauss:1.5"), (format!("median:{}mm", 5.0 * arc), "median:5"), (format!("mean:{}mm", 3.0 * arc), "mean:3"), (format!("bilateral:{}mm,1e-5", 1.2 * arc), "bilateral:1.2,1e-5")] {
        let (a, b) = (apply(&scan, &mm.parse().unwrap()).unwrap(), apply(&scan, &samples.parse().unwrap()).unwrap());
        let worst = a.radii().iter().zip(b.radii()).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        let moved = a.radii().iter().zip(scan.radii()).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-12 && moved > 1e-7, "{mm} vs {samples}: {worst}, moved {moved}");
    }
    // Twice the radius (same z step): mean of 5·arc(R) mm is 3 columns × 5 rows there.
    let wide = with_radii(&scan, scan.radii().iter().map(|r| 2.0 * r).collect());
    let a = apply(&wide, &format!("mean:{}mm", 5.0 * arc).parse().unwrap()).unwrap();
    let b = apply(&wide, &Kernel::User(UserKernel::new(5, 3, vec![1.0; 15]).unwrap())).unwrap();
    let worst = a.radii().iter().zip(b.radii()).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-12, "{worst}");
    // Units must match the scan's.
    assert!(matches!(apply(&scan, &"gauss:1cm".parse().unwrap()), Err(OpError::Units { .. })));
}

#[test]
fn sector_ends_and_first_last_rows_clamp() {
    let (rows, cols) = (16, 40);
    let meta = ScanMeta { closure: ClosureSpec::Sector, theta_step_deg: Some(2.0), ..ScanMeta::default() };
    let ramp = Scan::from_fn(rows, cols, meta.clone(), |i, j| 20.0 + 0.1 * j as f64 + 0.01 * i as f64).unwrap();
    let out = apply(&ramp, &"mean:3".parse().unwrap()).unwrap();
    // Column 0 reads {0, 0, 1}: (2 r0 + r1) / 3; the last column {c-2, c-1, c-1}; row 0 likewise.
    for i in 1..rows - 1 {
        assert!((out.r(i, 0) - (ramp.r(i, 0) + 0.1 / 3.0)).abs() < 1e-12);
        assert!((out.r(i, cols - 1) - (ramp.r(i, cols - 1) - 0.1 / 3.0)).abs() < 1e-12);
    }
    for j in 1..cols - 1 {
        assert!((out.r(0, j) - (ramp.r(0, j) + 0.01 / 3.0)).abs() < 1e-12);
    }
    // No wrap on a sector: a high last column leaves column 0 alone, unlike on a full turn.
    let edge = |meta: ScanMeta| Scan::from_fn(rows, cols, meta, |_, j| if j == cols - 1 { 30.0 } else { 20.0 }).unwrap();
    for k in all_kernels() {
        let s = apply(&edge(meta.clone()), &k).unwrap();
        assert!((0..rows).all(|i| (s.r(i, 0) - 20.0).abs() < 1e-12), "{k}");
    }
    let f = apply(&edge(ScanMeta { closure: ClosureSpec::Full, ..ScanMeta::default() }), &"gauss:1.5".parse().unwrap()).unwrap();
    assert!(f.r(5, 0) > 20.1);
}

#[test]
fn the_face_listing_is_untouched() {
    let truth = Scan::from_fn(24, 48, full_meta(1.0), |i, j| 30.0 + 2.0 * (j as f64 * 0.4).sin() + 0.1 * i as f64).unwrap();
    let (mut scan, _) = spiked(&noisy(&truth, 21), 22);
    scan = with_radii(&scan, scan.radii().iter().enumerate().map(|(n, &r)| if n % 97 == 5 { f64::NAN } else { r }).collect());
    let mut outs: Vec<(String, Scan)> = all_kernels().into_iter().map(|k| (k.to_string(), apply(&scan, &k).unwrap())).collect();
    outs.push(("spikes".into(), remove_spikes(&scan, &SpikeOptions::default()).unwrap().0));
    outs.push(("denoise".into(), denoise(&scan, &DenoiseOptions::default()).unwrap().0));
    for kind in [MeshKind::Quad, MeshKind::Tri, MeshKind::Hex] {
        let opts = ReconstructOptions { kind, ..Default::default() };
        let before = reconstruct(&scan, &opts).unwrap();
        for (name, out) in &outs {
            let after = reconstruct(out, &opts).unwrap();
            assert_eq!(before.mesh.faces, after.mesh.faces, "{name} {kind:?}");
            assert_eq!(before.topology.faces(), after.topology.faces(), "{name} {kind:?}");
            assert_ne!(before.mesh.positions, after.mesh.positions, "{name} moved nothing");
        }
    }
}

#[test]
fn colour_metadata_and_statuses_are_carried() {
    let truth = smooth_truth();
    let scan = noisy(&truth, 31).with_rgb(ROWS, COLS, (0..ROWS * COLS).map(|n| [(n % 251) as u8, 7, 9]).collect()).unwrap();
    for k in all_kernels() {
        let out = apply(&scan, &k).unwrap();
        assert_eq!((out.rgb(), &out.meta, out.status()), (scan.rgb(), &scan.meta, scan.status()));
    }
    let sigma = noise_sigma(&scan).unwrap().unwrap();
    eprintln!("estimated noise σ {sigma:.4} (true {NOISE})");
    assert!((sigma - NOISE).abs() < 0.1 * NOISE);
}
