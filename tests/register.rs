//! Pose refinement on virtual-scanner data: views of closed objects taken about several
//! axes, all but the first pose perturbed by 2° and 2 mm, brought back by `register::refine`
//! (figures in docs/MULTI-AXIS.md).

use orgmesh::register::{refine, rotation_between_deg, RegisterError, RegisterOptions, Surface};
use orgmesh::{analyze_with, AnalyzeOptions, Axis, Condition, NoiseOptions, PolyMesh, ScanFrame, ScanOptions, Scanner};

/// A rigid motion of a frame: the rotation by `deg` about unit `axis` through `center`, then
/// `shift`.
fn moved(f: &ScanFrame, axis: [f64; 3], deg: f64, center: [f64; 3], shift: [f64; 3]) -> ScanFrame {
    let (s, c) = deg.to_radians().sin_cos();
    let k = unit(axis);
    let rot = |v: [f64; 3]| {
        let kxv = [k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2], k[0] * v[1] - k[1] * v[0]];
        let kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
        [0, 1, 2].map(|i| v[i] * c + kxv[i] * s + k[i] * kv * (1.0 - c))
    };
    let o = rot([0, 1, 2].map(|i| f.origin[i] - center[i]));
    ScanFrame { origin: [0, 1, 2].map(|i| o[i] + center[i] + shift[i]), basis: f.basis.map(rot) }
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|x| x / n)
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

/// Scans `truth` about each axis, perturbs every pose but the first by `deg` about a
/// direction of its own and `mm` along another (about the object's centre), refines, and
/// returns the largest rotation (°) and origin (mm) errors left, with the registration.
fn recover(truth: &PolyMesh, axes: &[Axis], noise: NoiseOptions, deg: f64, mm: f64) -> (f64, f64, orgmesh::register::Registration) {
    let mut views = Vec::new();
    let mut truths = Vec::new();
    for (k, &a) in axes.iter().enumerate() {
        let noise = NoiseOptions { seed: noise.seed + k as u64, ..noise };
        let v = Scanner::new(truth, &a).unwrap().scan(&ScanOptions { axis: a, rows: 96, cols: 192, noise, ..ScanOptions::default() }).unwrap();
        truths.push(v.frame);
        views.push(Surface::of_scan(&v.scan, v.frame, None).unwrap());
    }
    let center = Axis::through_centroid(truth, [0.0, 0.0, 1.0]).point;
    let dirs = [[0.3, 0.9, -0.2], [-0.7, 0.2, 0.6], [0.5, -0.5, 0.7], [0.1, 0.2, -0.9]];
    let shifts = [[1.0, -1.0, 1.0], [-1.0, 0.5, 1.2], [0.2, 1.0, -0.4], [-0.8, -0.3, -0.5]];
    for k in 1..views.len() {
        views[k].frame = moved(&truths[k], dirs[k - 1], deg, center, unit(shifts[k - 1]).map(|x| mm * x));
    }
    let mut fixed = vec![false; views.len()];
    fixed[0] = true;
    let t0 = std::time::Instant::now();
    let r = refine(&views, &fixed, &RegisterOptions::default()).unwrap();
    let (mut da, mut dt) = (0.0f64, 0.0f64);
    for (f, t) in r.frames.iter().zip(&truths) {
        da = da.max(rotation_between_deg(f, t));
        dt = dt.max(distance(f.origin, t.origin));
    }
    println!(
        "{} views, perturbed {deg}° {mm} mm: left {da:.4}° {dt:.4} mm; {} iterations, converged {}, {:.2} s; rms after {:?}",
        views.len(),
        r.iterations,
        r.converged,
        t0.elapsed().as_secs_f64(),
        r.fits.iter().map(|f| f.rms_after).collect::<Vec<_>>()
    );
    (da, dt, r)
}

fn knot() -> PolyMesh {
    orgmesh::synth::torus_knot(2, 3, 10.0, 4.0, 1.6, 240, 20)
}

fn knot_axes() -> Vec<Axis> {
    vec![
        Axis { point: [0.3, -0.2, 0.1], direction: [0.0, 0.0, 1.0] },
        Axis { point: [0.1, 0.4, -0.3], direction: [1.0, 0.0, 0.0] },
        Axis { point: [-0.2, 0.1, 0.2], direction: [0.0, 1.0, 0.0] },
    ]
}

#[test]
fn the_test_objects_are_closed_genus_one_solids() {
    let opts = AnalyzeOptions { self_intersection: true, ..Default::default() };
    for (name, m) in [("knot", knot()), ("mug", orgmesh::synth::mug(40.0, 95.0, 4.0, 30.0, 6.0, 96).unwrap())] {
        let r = analyze_with(&m, &opts);
        println!("{name}: {} triangles, volume {:.3}, genus {:?}", r.faces, r.volume, r.genus);
        assert_eq!((r.condition, r.components, r.genus), (Condition::Solid, 1, Some(1)), "{name}");
    }
}

#[test]
fn a_knot_s_poses_perturbed_by_2_degrees_and_2_mm_come_back_within_a_tenth() {
    let (da, dt, r) = recover(&knot(), &knot_axes(), NoiseOptions::default(), 2.0, 2.0);
    assert!(r.converged);
    assert!(da < 0.1 && dt < 0.1, "{da}° {dt} mm");
    assert!(r.fits.iter().all(|f| f.unconstrained == 0 && f.rms_after < 0.02));
}

#[test]
fn ranging_noise_and_spikes_do_not_pull_the_poses() {
    // 0.02 mm ranging noise, 2 % spikes of ±30 %, 2 % dropouts.
    let noise = NoiseOptions { sigma: 0.02, spike_prob: 0.02, spike_scale: 0.3, dropout_prob: 0.02, seed: 7, ..NoiseOptions::default() };
    let (da, dt, r) = recover(&knot(), &knot_axes(), noise, 2.0, 2.0);
    assert!(da < 0.1 && dt < 0.1, "{da}° {dt} mm");
    // The spikes are outliers: some pairs carry no weight.
    assert!(r.fits.iter().skip(1).all(|f| f.inliers < f.pairs));
}

#[test]
fn a_mug_s_poses_come_back() {
    let mug = orgmesh::synth::mug(40.0, 95.0, 4.0, 30.0, 6.0, 96).unwrap();
    let axes = [
        Axis { point: [0.0, 0.0, 47.5], direction: [0.0, 0.0, 1.0] },
        Axis { point: [20.0, 0.0, 60.0], direction: [1.0, 0.0, 0.0] },
        Axis { point: [20.0, 0.0, 60.0], direction: [0.0, 1.0, 0.0] },
    ];
    let (da, dt, _) = recover(&mug, &axes, NoiseOptions::default(), 2.0, 2.0);
    assert!(da < 0.1 && dt < 0.1, "{da}° {dt} mm");
}

#[test]
fn what_the_data_cannot_fix_is_left_alone_and_what_it_barely_fixes_is_reported() {
    // A cylinder's side slides along its axis without leaving itself: that direction is left
    // alone (the 1 mm slide stays) and counted.
    let cyl = orgmesh::synth::revolved(&[(0.0, 0.0), (10.0, 0.0), (10.0, 30.0), (0.0, 30.0)], 64);
    let a = Axis { point: [0.0, 0.0, 15.0], direction: [0.0, 0.0, 1.0] };
    let v = Scanner::new(&cyl, &a).unwrap().scan(&ScanOptions { axis: a, rows: 40, cols: 128, ..ScanOptions::default() }).unwrap();
    let s = Surface::of_scan(&v.scan, v.frame, None).unwrap();
    let mut slid = s.clone();
    slid.frame.origin[2] += 1.0;
    slid.frame.origin[0] += 0.3;
    let r = refine(&[s, slid], &[true, false], &RegisterOptions::default()).unwrap();
    assert!(r.fits[1].unconstrained >= 1, "{:?}", r.fits[1]);
    assert!((r.frames[1].origin[2] - v.frame.origin[2] - 1.0).abs() < 1e-6, "{:?}", r.frames[1]);
    assert!((r.frames[1].origin[0] - v.frame.origin[0]).abs() < 1e-3, "{:?}", r.frames[1]);
    // A faceted torus turned about its own axis: fixed only by its facets, and said so.
    let torus = orgmesh::synth::torus([0.0; 3], 10.0, 3.0, 96, 32);
    let views: Vec<Surface> = [Axis { point: [0.1, 0.0, 0.5], direction: [1.0, 0.0, 0.0] }, Axis { point: [0.0, 0.2, -0.5], direction: [0.0, 1.0, 0.0] }]
        .iter()
        .map(|&ax| {
            let v = Scanner::new(&torus, &ax).unwrap().scan(&ScanOptions { axis: ax, rows: 64, cols: 128, ..ScanOptions::default() }).unwrap();
            Surface::of_scan(&v.scan, v.frame, None).unwrap()
        })
        .collect();
    let r = refine(&views, &[true, false], &RegisterOptions::default()).unwrap();
    let weak = r.fits[1].conditioning.unwrap();
    let (_, _, knot) = recover(&knot(), &knot_axes(), NoiseOptions::default(), 0.5, 0.5);
    let strong = knot.fits.iter().filter_map(|f| f.conditioning).fold(f64::INFINITY, f64::min);
    println!("conditioning: torus {weak:e}, knot {strong:e}");
    assert!(weak < 0.01 && strong > 0.01, "torus {weak}, knot {strong}");
}

#[test]
fn views_that_do_not_overlap_are_an_error_naming_the_view() {
    let k = knot();
    let a = knot_axes()[0];
    let v = Scanner::new(&k, &a).unwrap().scan(&ScanOptions { axis: a, rows: 32, cols: 64, ..ScanOptions::default() }).unwrap();
    let s = Surface::of_scan(&v.scan, v.frame, None).unwrap();
    let mut far = s.clone();
    far.frame.origin[0] += 1000.0;
    match refine(&[s.clone(), far], &[true, false], &RegisterOptions::default()) {
        Err(RegisterError::NoOverlap { view: 1, .. }) => {}
        other => panic!("{other:?}"),
    }
    assert!(matches!(refine(&[s.clone(), s.clone()], &[false, false], &RegisterOptions::default()), Err(RegisterError::Views { fixed: 0, .. })));
    assert!(matches!(refine(&[s.clone(), s], &[true], &RegisterOptions::default()), Err(RegisterError::Flags { .. })));
}
