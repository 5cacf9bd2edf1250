//! Located shape modification, grafts and fusion (ops::modify, ops::graft): exact values under
//! the operator, bit-identical samples outside it, seam equivalence, sector clipping, grafted
//! radii equal to the patch, joins without a step, fusion identities, and the face listing
//! untouched by every operator.

mod common;
use orgmesh::ops::graft::{fuse, graft, patch, patch_size, resample_onto, FuseOptions, GraftOptions, Offset, PatchSampling, Window};
use orgmesh::ops::modify::{modify, support, Amount, ModifySpec, Profile, Target};
use orgmesh::ops::{Lattice, OpError};
use orgmesh::scan::voids::fill_voids;
use orgmesh::scan::ClosureSpec;
use orgmesh::synth;
use orgmesh::*;

/// A lobed vase, full turn (`sector: None`) or a sector of the given span.
fn vase(rows: usize, cols: usize, sector: Option<f64>) -> Scan {
    synth::sample(rows, cols, 0.0, 60.0, sector, |t, z| synth::vase_radius(20.0, 4.0, 60.0, 0.15, 3.0, t, z) + 0.3 * (2.0 * t).sin())
}

fn spec(s: &str) -> ModifySpec {
    s.parse().unwrap()
}

/// Columns rotated by `k`: sample `(i, j)` moves to `(i, (j + k) mod cols)`.
fn rotate(scan: &Scan, k: usize) -> Scan {
    let (rows, cols) = (scan.rows(), scan.cols());
    let r = scan.radii();
    Scan::from_fn(rows, cols, scan.meta.clone(), |i, j| r[i * cols + (j + cols - k % cols) % cols]).unwrap()
}

fn bits(s: &Scan) -> Vec<u64> {
    s.radii().iter().map(|r| r.to_bits()).collect()
}

#[test]
fn only_samples_under_the_operator_change() {
    let scan = vase(40, 64, None);
    for (s, at) in [("sine:9x11:+0.2", (20, 30)), ("sine:16x16:+0.2", (20, 30)), ("gauss:7x5:-0.1", (0, 63)), ("flat:12x7:+3mm", (39, 0))] {
        let sp = spec(s);
        let out = modify(&scan, &sp, Target::Sample { i: at.0, j: at.1 }).unwrap();
        let sup = support(&scan, &sp, Target::Sample { i: at.0, j: at.1 }).unwrap();
        let inside: std::collections::HashSet<(usize, usize)> = sup.iter().map(|s| (s.i, s.j)).collect();
        assert_eq!(inside.len(), sup.len(), "{s}: a sample listed twice");
        let mut changed = 0;
        for i in 0..40 {
            for j in 0..64 {
                let same = out.r(i, j).to_bits() == scan.r(i, j).to_bits();
                if !inside.contains(&(i, j)) {
                    assert!(same, "{s}: ({i}, {j}) outside the support changed");
                } else if !same {
                    changed += 1;
                }
            }
        }
        // Rows are cut at the first and last rows; columns wrap, so the full width is there.
        let rows_in = (0..sp.rows as isize).filter(|a| (0..40).contains(&(at.0 as isize + a - sp.rows as isize / 2))).count();
        assert_eq!(sup.len(), rows_in * sp.cols, "{s}");
        assert_eq!(changed, sup.iter().filter(|s| s.weight != 0.0).count(), "{s}");
        assert_eq!(out.status(), scan.status());
    }
}

#[test]
fn twenty_percent_enlargement_at_a_sample_is_exact() {
    let scan = vase(50, 72, None);
    for (s, rows, cols) in [("sine:9x13:+0.2", 9usize, 13usize), ("sine:16x16:+20%", 16, 16)] {
        let sp = spec(s);
        let (ti, tj) = (25usize, 40usize);
        let out = modify(&scan, &sp, Target::Sample { i: ti, j: tj }).unwrap();
        let w = sp.weights();
        let mut peak = 0.0f64;
        for a in 0..rows {
            for b in 0..cols {
                let (i, j) = (ti + a - rows / 2, tj + b - cols / 2);
                let want = scan.r(i, j) * (1.0 + 0.2 * w[a * cols + b]);
                assert_eq!(out.r(i, j), want, "{s} ({i}, {j})");
                peak = peak.max(out.r(i, j) / scan.r(i, j) - 1.0);
            }
        }
        // The target is the anchor: for odd sizes it takes the full 20 %.
        if rows % 2 == 1 {
            assert!((out.r(ti, tj) / scan.r(ti, tj) - 1.2).abs() < 1e-15);
        }
        assert!(peak <= 0.2 + 1e-15 && peak > 0.19, "{s}: peak {peak}");
    }
}

#[test]
fn enlargement_at_a_position_matches_the_sample_and_centres_between_samples() {
    let scan = vase(50, 72, None);
    let lat = Lattice::of(&scan).unwrap();
    let sp = spec("sine:9x13:+0.2");
    let (ti, tj) = (25usize, 40usize);
    let at_sample = modify(&scan, &sp, Target::Sample { i: ti, j: tj }).unwrap();
    let at_pos = modify(&scan, &sp, Target::Position { theta_deg: lat.theta_deg(ti, tj) + 360.0, z: lat.z(ti) }).unwrap();
    let w = sp.weights();
    for (k, (&a, &b)) in at_sample.radii().iter().zip(at_pos.radii()).enumerate() {
        assert!((a - b).abs() <= 1e-12 * a, "sample {k}: {a} vs {b}");
    }
    for a in 0..9 {
        for b in 0..13 {
            let (i, j) = (ti + a - 4, tj + b - 6);
            let want = scan.r(i, j) * (1.0 + 0.2 * w[a * 13 + b]);
            assert!((at_pos.r(i, j) - want).abs() <= 1e-12 * want);
        }
    }
    // Half a step round and half a row up: the rectangle's edges now fall on samples, where
    // the profile is zero, so 8 × 12 samples carry the operator, symmetric about the position.
    let mid = Target::Position { theta_deg: lat.theta_deg(ti, tj) + 0.5 * lat.theta_step_deg, z: lat.z(ti) + 0.5 * lat.z_step };
    let sup = support(&scan, &sp, mid).unwrap();
    assert_eq!(sup.len(), 8 * 12);
    let weight = |i: usize, j: usize| sup.iter().find(|s| (s.i, s.j) == (i, j)).unwrap().weight;
    assert!((weight(ti, tj) - weight(ti + 1, tj + 1)).abs() < 1e-12);
    assert!((weight(ti - 3, tj - 5) - weight(ti + 4, tj + 6)).abs() < 1e-12);
}

#[test]
fn additive_millimetres() {
    let scan = vase(30, 48, None);
    let sp = spec("cos:7x9:-1.5mm");
    assert_eq!(sp.amount, Amount::Additive(-1.5));
    let out = modify(&scan, &sp, Target::Sample { i: 15, j: 3 }).unwrap();
    for s in support(&scan, &sp, Target::Sample { i: 15, j: 3 }).unwrap() {
        assert_eq!(out.r(s.i, s.j), scan.r(s.i, s.j) + -1.5 * s.weight);
    }
    assert_eq!(out.r(15, 3), scan.r(15, 3) - 1.5);
}

#[test]
fn profile_shapes() {
    let profiles = [Profile::SinePositive, Profile::SineNegative, Profile::Gauss { sigma: 1.0 / 3.0 }, Profile::Gauss { sigma: 5.0 }, Profile::RaisedCosine, Profile::FlatTop { edge: 0.25 }, Profile::FlatTop { edge: 1.0 }];
    for profile in profiles {
        let (rows, cols) = (15usize, 21usize);
        let sp = ModifySpec { profile, rows, cols, amount: Amount::Relative(0.1) };
        let w = sp.weights();
        let at = |a: usize, b: usize| w[a * cols + b];
        let sign = if profile == Profile::SineNegative { -1.0 } else { 1.0 };
        for a in 0..rows {
            for b in 0..cols {
                // Symmetric in both directions, bit for bit.
                assert_eq!(at(a, b), at(rows - 1 - a, b), "{profile}");
                assert_eq!(at(a, b), at(a, cols - 1 - b), "{profile}");
                assert!(sign * at(a, b) >= 0.0 && sign * at(a, b) <= 1.0, "{profile}");
            }
        }
        // Peak 1 (or -1) at the centre, falling towards the border along both axes.
        assert_eq!(at(7, 10), sign, "{profile}");
        for a in 0..7 {
            assert!(sign * at(a, 10) <= sign * at(a + 1, 10), "{profile}");
        }
        for b in 0..10 {
            assert!(sign * at(7, b) <= sign * at(7, b + 1), "{profile}");
        }
        // Zero on the rectangle's edge, half a step beyond the border elements.
        for t in [-1.0, -0.5, 0.0, 0.3, 1.0] {
            assert_eq!(profile.eval(1.0, t), 0.0, "{profile}");
            assert_eq!(profile.eval(t, -1.0), 0.0, "{profile}");
        }
        assert!(at(0, 10).abs() < 0.3 && at(7, 0).abs() < 0.3, "{profile}: border {} {}", at(0, 10), at(7, 0));
    }
    // The elliptic ones vanish on the inscribed ellipse (the matrix corners are outside it).
    for p in [Profile::Gauss { sigma: 0.3 }, Profile::RaisedCosine] {
        assert_eq!(p.eval(0.8, 0.6), 0.0);
        assert_eq!(p.eval(0.95, 0.95), 0.0);
        assert!(p.eval(0.79, 0.6) > 0.0);
    }
    // The separable ones reach the corners.
    assert!(Profile::SinePositive.eval(0.95, 0.95) > 0.0);
    // Flat top: a core of exactly 1 over 1 − E of each half-size.
    let flat = ModifySpec { profile: Profile::FlatTop { edge: 0.25 }, rows: 41, cols: 41, amount: Amount::Relative(1.0) };
    let core = flat.weights().iter().filter(|&&w| w == 1.0).count();
    // |u| = |2a − 40|/41 <= 0.75 for a in 5..=35: 31 × 31.
    assert_eq!(core, 31 * 31);
}

#[test]
fn a_feature_across_the_seam_is_modified_as_one_away_from_it() {
    for sampling in [Sampling::Sequential, Sampling::Interlaced] {
        let mut scan = vase(30, 60, None);
        scan.meta.sampling = sampling;
        let lat = Lattice::of(&scan).unwrap();
        for (s, (ti, tj)) in [("sine:7x15:+0.2", (12usize, 2usize)), ("flat:10x20:-0.1", (20, 59)), ("gauss:5x60:+0.3", (3, 0))] {
            let sp = spec(s);
            let at_seam = modify(&scan, &sp, Target::Sample { i: ti, j: tj }).unwrap();
            for k in [1usize, 17, 30] {
                let rotated = rotate(&scan, k);
                let moved = modify(&rotated, &sp, Target::Sample { i: ti, j: (tj + k) % 60 }).unwrap();
                assert_eq!(bits(&rotate(&moved, 60 - k)), bits(&at_seam), "{sampling:?} {s} k = {k}");
                // By position: the rotated angle, to rounding.
                let pos = Target::Position { theta_deg: lat.theta_deg(ti, tj) + k as f64 * lat.theta_step_deg, z: lat.z(ti) };
                let by_pos = rotate(&modify(&rotated, &sp, pos).unwrap(), 60 - k);
                let at_pos = modify(&scan, &sp, Target::Position { theta_deg: lat.theta_deg(ti, tj), z: lat.z(ti) }).unwrap();
                for (a, b) in by_pos.radii().iter().zip(at_pos.radii()) {
                    assert!((a - b).abs() <= 1e-12 * a, "{sampling:?} {s} k = {k}: {a} vs {b}");
                }
            }
        }
    }
}

#[test]
fn interlaced_rows_take_the_profile_at_their_true_offsets() {
    let mut scan = vase(20, 40, None);
    scan.meta.sampling = Sampling::Interlaced;
    let sp = spec("sine:5x5:+0.2");
    let sup = support(&scan, &sp, Target::Sample { i: 10, j: 20 }).unwrap();
    // Even rows: 5 samples at v = 0, ±0.4, ±0.8; odd rows, half a step further round: 4 at
    // v = ±0.2, ±0.6 (the next ones would sit on the edge, v = ±1).
    for s in &sup {
        let y = s.j as f64 + if s.i % 2 == 1 { 0.5 } else { 0.0 } - 20.0;
        assert!((s.v - 2.0 * y / 5.0).abs() < 1e-15);
        assert!(s.v.abs() < 1.0);
    }
    let odd: Vec<usize> = sup.iter().filter(|s| s.i == 11).map(|s| s.j).collect();
    assert_eq!(odd, vec![18, 19, 20, 21]);
    let even: Vec<usize> = sup.iter().filter(|s| s.i == 10).map(|s| s.j).collect();
    assert_eq!(even, vec![18, 19, 20, 21, 22]);
    assert_eq!(sup.len(), 3 * 5 + 2 * 4);
}

#[test]
fn sector_ends_cut_the_operator() {
    let scan = vase(20, 40, Some(200.0));
    let sp = spec("sine:5x11:+0.2");
    let out = modify(&scan, &sp, Target::Sample { i: 10, j: 1 }).unwrap();
    let sup = support(&scan, &sp, Target::Sample { i: 10, j: 1 }).unwrap();
    assert_eq!(sup.len(), 5 * 7, "columns 0..=6 only");
    assert!(sup.iter().all(|s| s.j <= 6));
    for i in 0..20 {
        for j in 7..40 {
            assert_eq!(out.r(i, j).to_bits(), scan.r(i, j).to_bits());
        }
    }
    // An operator wider than the sector is cut at both ends, not refused.
    assert_eq!(support(&scan, &spec("sine:1x101:+0.1"), Target::Sample { i: 0, j: 20 }).unwrap().len(), 40);
    // A position half a step before the sector's start is its first column; further is off.
    let lat = Lattice::of(&scan).unwrap();
    assert!(modify(&scan, &sp, Target::Position { theta_deg: -0.4 * lat.theta_step_deg, z: 30.0 }).is_ok());
    assert!(matches!(modify(&scan, &sp, Target::Position { theta_deg: 250.0, z: 30.0 }), Err(OpError::Target { .. })));
}

#[test]
fn void_samples_and_colour_are_untouched() {
    let base = vase(20, 30, None);
    let mut r = base.radii().to_vec();
    r[10 * 30 + 15] = f64::NAN;
    let scan = Scan::new(20, 30, r, base.meta.clone()).unwrap().with_rgb(20, 30, vec![[10, 20, 30]; 600]).unwrap();
    let out = modify(&scan, &spec("sine:7x7:+0.2"), Target::Sample { i: 10, j: 15 }).unwrap();
    assert!(out.r(10, 15).is_nan());
    assert_eq!(out.status()[10 * 30 + 15], SampleStatus::Void);
    assert!(out.r(10, 16) > scan.r(10, 16));
    assert_eq!(out.rgb(), scan.rgb());
    assert_eq!(out.meta, scan.meta);
}

/// A donor: the vase's profile plus 5 mm and a raised-cosine bump of `h` mm over a disc of
/// radius `rad` steps around `(ci, cj)`; zero beyond it.
fn donor(rows: usize, cols: usize, ci: f64, cj: f64, rad: f64, h: f64) -> Scan {
    let base = vase(rows, cols, None);
    let r = base.radii();
    Scan::from_fn(rows, cols, base.meta.clone(), |i, j| {
        let d = ((i as f64 - ci).powi(2) + (j as f64 - cj).powi(2)).sqrt() / rad;
        let bump = if d < 1.0 { h * 0.5 * (1.0 + (std::f64::consts::PI * d).cos()) } else { 0.0 };
        r[i * cols + j] + 5.0 + bump
    })
    .unwrap()
}

#[test]
fn grafted_radii_equal_the_patch_in_the_full_weight_core() {
    let target = vase(60, 90, None);
    let d = donor(60, 90, 20.0, 30.0, 7.0, 6.0);
    let window: Window = "10:31,20:41".parse().unwrap();
    let mask = spec("flat:21x21:1");
    let opts = GraftOptions { offset: Offset::None, ..GraftOptions::default() };
    let at = Target::Sample { i: 30, j: 45 };
    assert_eq!(patch_size(&target, &d, &window, &opts).unwrap(), (21, 21));
    let p = patch(&target, &d, &window, at, &opts).unwrap();
    assert!(!p.resampled);
    for a in 0..21 {
        for b in 0..21 {
            assert_eq!(p.radii[a * 21 + b], d.r(10 + a, 20 + b), "patch ({a}, {b})");
        }
    }
    let out = graft(&target, &d, &window, &mask, at, &opts).unwrap();
    let w = mask.weights();
    let mut core = 0;
    for a in 0..21 {
        for b in 0..21 {
            let (i, j) = (30 + a - 10, 45 + b - 10);
            let want = (1.0 - w[a * 21 + b]) * target.r(i, j) + w[a * 21 + b] * p.radii[a * 21 + b];
            assert!((out.r(i, j) - want).abs() <= 1e-12 * want);
            if w[a * 21 + b] == 1.0 {
                core += 1;
                assert!((out.r(i, j) - d.r(10 + a, 20 + b)).abs() <= 1e-9, "core ({a}, {b})");
            }
        }
    }
    assert_eq!(core, 15 * 15);
    // Outside the mask: bit-identical.
    for i in 0..60 {
        for j in 0..90 {
            if !(20..=40).contains(&i) || !(35..=55).contains(&j) {
                assert_eq!(out.r(i, j).to_bits(), target.r(i, j).to_bits());
            }
        }
    }
    // Half the amount: half the way.
    let half = graft(&target, &d, &window, &spec("flat:21x21:0.5"), at, &opts).unwrap();
    assert!((half.r(30, 45) - 0.5 * (target.r(30, 45) + d.r(20, 30))).abs() < 1e-12);
}

#[test]
fn auto_offset_joins_the_patch_without_a_step() {
    // The donor's window sits at the target's rows, 5 mm further out, with a 6 mm bump
    // inside: the automatic offset takes the 5 mm away and the graft adds the bump alone.
    let target = synth::sample(60, 90, 0.0, 60.0, None, |_, z| 20.0 + 4.0 * (z / 19.0).sin());
    let base = target.clone();
    let d = {
        let r = base.radii();
        Scan::from_fn(60, 90, base.meta.clone(), |i, j| {
            let dd = ((i as f64 - 30.0).powi(2) + (j as f64 - 20.0).powi(2)).sqrt() / 4.0;
            r[i * 90 + j] + 5.0 + if dd < 1.0 { 6.0 * 0.5 * (1.0 + (std::f64::consts::PI * dd).cos()) } else { 0.0 }
        })
        .unwrap()
    };
    let window: Window = "20:41,10:31".parse().unwrap();
    let mask = spec("flat=0.5:21x21:1");
    let at = Target::Sample { i: 30, j: 60 };
    let jump = |s: &Scan| {
        // Largest change between neighbours beyond the target's own, over the mask and its
        // surroundings outside the bump (4 steps around the anchor, inside the core).
        let off_bump = |i: usize, j: usize| ((i as f64 - 30.0).powi(2) + (j as f64 - 60.0).powi(2)).sqrt() > 4.0;
        let mut m = 0.0f64;
        for i in 18..=42 {
            for j in 48..=72 {
                for (di, dj) in [(0usize, 1usize), (1, 0)] {
                    if off_bump(i, j) && off_bump(i + di, j + dj) {
                        let (a, b) = ((s.r(i, j) - s.r(i + di, j + dj)).abs(), (target.r(i, j) - target.r(i + di, j + dj)).abs());
                        m = m.max(a - b);
                    }
                }
            }
        }
        m
    };
    let auto = graft(&target, &d, &window, &mask, at, &GraftOptions::default()).unwrap();
    let none = graft(&target, &d, &window, &mask, at, &GraftOptions { offset: Offset::None, ..GraftOptions::default() }).unwrap();
    // On the ring the patch meets the target: r' = r there, to rounding.
    for a in 0..21 {
        for b in [0, 20] {
            for (i, j) in [(20 + a, 50 + b), (20 + b, 50 + a)] {
                assert!((auto.r(i, j) - target.r(i, j)).abs() < 1e-12, "ring ({i}, {j})");
            }
        }
    }
    // The bump arrives whole at the centre; the 5 mm offset does not.
    assert!((auto.r(30, 60) - (target.r(30, 60) + 6.0)).abs() < 1e-12);
    let (ja, jn) = (jump(&auto), jump(&none));
    assert!(ja < 1e-12 && jn > 1.0, "neighbour jumps beyond the target's own: auto {ja}, none {jn}");
    // An explicit value does the same when it is the right one.
    let value = graft(&target, &d, &window, &mask, at, &GraftOptions { offset: Offset::Value(-5.0), ..GraftOptions::default() }).unwrap();
    for (a, b) in value.radii().iter().zip(auto.radii()) {
        assert!((a - b).abs() < 1e-12);
    }
}

#[test]
fn grafts_wrap_across_both_seams() {
    let target = vase(40, 60, None);
    let d = donor(40, 60, 20.0, 1.0, 5.0, 4.0);
    // The donor window 10:31,52:11 wraps its seam; the target anchor at column 1 wraps the target's.
    let window: Window = "10:31,52:11".parse().unwrap();
    let mask = spec("flat:21x19:1");
    let opts = GraftOptions { offset: Offset::None, ..GraftOptions::default() };
    let out = graft(&target, &d, &window, &mask, Target::Sample { i: 20, j: 1 }, &opts).unwrap();
    let w = mask.weights();
    for a in 0..21 {
        for b in 0..19 {
            let (i, j) = (10 + a, (1 + 60 + b - 9) % 60);
            if w[a * 19 + b] == 1.0 {
                assert!((out.r(i, j) - d.r(10 + a, (52 + b) % 60)).abs() <= 1e-9);
            }
        }
    }
    // The same graft away from both seams, rotated back: bit-identical.
    let k = 25;
    let window_k = Window { i0: 10, i1: 31, j0: (52 + k) % 60, j1: 11 + k };
    let moved = graft(&rotate(&target, k), &rotate(&d, k), &window_k, &mask, Target::Sample { i: 20, j: 1 + k }, &opts).unwrap();
    assert_eq!(bits(&rotate(&moved, 60 - k)), bits(&out));
    // A sector donor cannot wrap.
    let sector = vase(40, 60, Some(180.0));
    assert!(matches!(graft(&target, &sector, &window, &mask, Target::Sample { i: 20, j: 1 }, &opts), Err(OpError::Spec { .. })));
}

#[test]
fn physical_grafts_resample_a_finer_donor_exactly_for_a_bilinear_field() {
    // A field linear in θ and z, sampled on a sector at steps 2° × 1 (target) and 1° × 0.5
    // (donor): bilinear resampling reproduces it exactly.
    let field = |t: f64, z: f64| 30.0 + 0.05 * t.to_degrees() + 0.1 * z;
    let target = synth::sample(41, 61, 0.0, 40.0, Some(120.0), field);
    let d = synth::sample(81, 121, 0.0, 40.0, Some(120.0), |t, z| field(t, z) + 2.0);
    let window: Window = "20:61,30:91".parse().unwrap(); // 41 × 61 donor samples: 20 × 30 steps
    let opts = GraftOptions { offset: Offset::None, ..GraftOptions::default() };
    assert_eq!(patch_size(&target, &d, &window, &opts).unwrap(), (21, 31));
    let at = Target::Sample { i: 20, j: 30 };
    let p = patch(&target, &d, &window, at, &opts).unwrap();
    assert!(p.resampled);
    let lt = Lattice::of(&target).unwrap();
    let mut worst = 0.0f64;
    for a in 0..21 {
        for b in 0..31 {
            // Element (a, b) reads the donor where target sample (10 + a, 15 + b) sits, moved
            // from the anchor (20, 30) to the window's middle (donor row 40, column 60 = 20, 30).
            let want = field(lt.theta_deg(10 + a, 15 + b).to_radians(), lt.z(10 + a)) + 2.0;
            worst = worst.max((p.radii[a * 31 + b] - want).abs());
        }
    }
    assert!(worst < 1e-9, "resampled patch error {worst}");
    let out = graft(&target, &d, &window, &spec("flat:21x31:1"), at, &opts).unwrap();
    assert!((out.r(20, 30) - (target.r(20, 30) + 2.0)).abs() < 1e-9);
    // Index sampling copies the window as it is (twice the size): its size is the window's.
    let index = GraftOptions { sampling: PatchSampling::Index, ..opts };
    assert_eq!(patch_size(&target, &d, &window, &index).unwrap(), (41, 61));
    let small: Window = "20:41,30:61".parse().unwrap();
    let p = patch(&target, &d, &small, at, &index).unwrap();
    assert!(!p.resampled && p.radii.iter().enumerate().all(|(e, &r)| r == d.r(20 + e / 31, 30 + e % 31)));
}

#[test]
fn fusing_a_scan_with_itself_gives_itself() {
    let base = vase(30, 48, None);
    let mut r = base.radii().to_vec();
    for k in [100, 101, 102, 500, 1000] {
        r[k] = f64::NAN;
    }
    let holed = Scan::new(30, 48, r, base.meta.clone()).unwrap();
    let (filled, _) = fill_voids(&holed, VoidPolicy::Interpolate).unwrap();
    for scan in [base, holed, filled] {
        let (out, stats) = fuse(&scan, &scan, &FuseOptions::default()).unwrap();
        assert_eq!(bits(&out), bits(&scan));
        assert_eq!(out.status(), scan.status());
        assert_eq!((stats.interpolated, stats.resampled, stats.max_difference), (0, false, Some(0.0)));
        assert_eq!(stats.void, scan.count(SampleStatus::Void));
    }
}

#[test]
fn two_complementary_half_void_scans_fill_each_other() {
    let full = vase(40, 60, None);
    let half = |keep_lower: bool| {
        let r: Vec<f64> = full.radii().iter().enumerate().map(|(k, &r)| if (k / 60 < 20) == keep_lower { r } else { f64::NAN }).collect();
        Scan::new(40, 60, r, full.meta.clone()).unwrap()
    };
    let (a, b) = (half(true), half(false));
    let (out, stats) = fuse(&a, &b, &FuseOptions::default()).unwrap();
    assert_eq!(bits(&out), bits(&full));
    // Colour follows the radii: each half keeps its own scan's.
    let (red, blue) = (a.clone().with_rgb(40, 60, vec![[200, 0, 0]; 2400]).unwrap(), b.clone().with_rgb(40, 60, vec![[0, 0, 200]; 2400]).unwrap());
    let (coloured, _) = fuse(&red, &blue, &FuseOptions::default()).unwrap();
    let rgb = coloured.rgb().unwrap();
    assert!((0..2400).all(|k| rgb[k] == if k / 60 < 20 { [200, 0, 0] } else { [0, 0, 200] }));
    assert_eq!(out.count(SampleStatus::Valid), 40 * 60);
    assert_eq!((stats.from_a, stats.from_b, stats.blended, stats.void, stats.both), (1200, 1200, 0, 0, 0));
    // The reconstruction of the fused scan is the full one's.
    let o = ReconstructOptions::default();
    assert_eq!(reconstruct(&out, &o).unwrap().report.volume, reconstruct(&full, &o).unwrap().report.volume);
}

#[test]
fn fusion_blends_without_a_seam_where_one_coverage_ends() {
    // b is a 1 mm larger copy over rows 10..30 only: inside it, equal confidence gives half
    // a millimetre; the feather spreads the change over rows, where a hard mask jumps.
    let a = vase(40, 60, None);
    let b = {
        let r: Vec<f64> = a.radii().iter().enumerate().map(|(k, &r)| if (10..30).contains(&(k / 60)) { r + 1.0 } else { f64::NAN }).collect();
        Scan::new(40, 60, r, a.meta.clone()).unwrap()
    };
    let step = |opts: &FuseOptions| {
        let (out, stats) = fuse(&a, &b, opts).unwrap();
        let d = |i: usize| out.r(i, 7) - a.r(i, 7);
        let worst = (0..39).map(|i| (d(i + 1) - d(i)).abs()).fold(0.0, f64::max);
        (d(20), worst, stats)
    };
    let (mid, worst, stats) = step(&FuseOptions::default());
    assert!((mid - 0.5).abs() < 1e-12, "middle {mid}");
    assert!(worst < 0.2, "largest row-to-row change {worst}");
    assert_eq!(stats.both, 20 * 60);
    assert!((stats.max_difference.unwrap() - 1.0).abs() < 1e-12);
    let (_, hard, _) = step(&FuseOptions { feather_sigma: 0.0, ..FuseOptions::default() });
    assert!((hard - 0.5).abs() < 1e-12, "hard mask jump {hard}");
    // Confidence and status weights tilt the blend.
    let (out, _) = fuse(&a, &b, &FuseOptions { confidence_b: 3.0, ..FuseOptions::default() }).unwrap();
    assert!((out.r(20, 7) - a.r(20, 7) - 0.75).abs() < 1e-12);
}

#[test]
fn fusion_resamples_a_finer_scan_onto_the_grid() {
    let field = |t: f64, z: f64| 30.0 + 0.05 * t.to_degrees() + 0.1 * z;
    let a = synth::sample(21, 31, 0.0, 40.0, Some(120.0), field);
    // b: twice as fine, covering the upper half only.
    let fine = synth::sample(41, 61, 0.0, 40.0, Some(120.0), field);
    let r: Vec<f64> = fine.radii().iter().enumerate().map(|(k, &r)| if k / 61 >= 20 { r } else { f64::NAN }).collect();
    let b = Scan::new(41, 61, r, fine.meta.clone()).unwrap();
    let mut a_holed = a.radii().to_vec();
    a_holed[15 * 31 + 10] = f64::NAN;
    let a_holed = Scan::new(21, 31, a_holed, a.meta.clone()).unwrap();
    let (out, stats) = fuse(&a_holed, &b, &FuseOptions::default()).unwrap();
    assert!(stats.resampled);
    assert_eq!(stats.interpolated, 0, "every sample of a is a sample of b");
    let worst = out.radii().iter().zip(a.radii()).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-9, "{worst}");
    assert_eq!(out.count(SampleStatus::Void), 0);
    // Shift b by a quarter step: every value is interpolated, and still the field.
    let mut shifted = b.clone();
    shifted.meta.theta0_deg += 0.5;
    let shifted = Scan::from_fn(41, 61, shifted.meta.clone(), |i, j| if i >= 20 { field((0.5 + 2.0 * j as f64).to_radians(), i as f64) } else { f64::NAN }).unwrap();
    let (out, stats) = fuse(&a, &shifted, &FuseOptions::default()).unwrap();
    assert!(stats.interpolated > 0);
    let worst = out.radii().iter().zip(a.radii()).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-9, "{worst}");
    // resample_onto: the same evaluation as a scan.
    let on_a = resample_onto(&b, &a, 1e-9).unwrap();
    assert_eq!((on_a.rows(), on_a.cols()), (21, 31));
    assert_eq!(on_a.count(SampleStatus::Void), 10 * 31);
}

#[test]
fn errors_name_the_bad_part() {
    let scan = vase(20, 40, None);
    let sp = spec("sine:5x5:+0.2");
    for at in [Target::Sample { i: 20, j: 0 }, Target::Sample { i: 0, j: 40 }, Target::Position { theta_deg: 10.0, z: 70.0 }, Target::Position { theta_deg: 10.0, z: -2.0 }] {
        assert!(matches!(modify(&scan, &sp, at), Err(OpError::Target { rows: 20, cols: 40, .. })), "{at}");
    }
    for (s, part) in [
        ("sine:16x16", "PROFILE:RxC:AMOUNT"),
        ("wave:3x3:+0.1", "unknown profile 'wave'"),
        ("sine:3y3:+0.1", "size '3y3'"),
        ("sine:3xa:+0.1", "'a' is not a whole number"),
        ("sine:3x3:big", "amount 'big'"),
        ("sine=2:3x3:+0.1", "takes no parameter"),
        ("gauss=x:3x3:+0.1", "'x' is not a number"),
    ] {
        match s.parse::<ModifySpec>() {
            Err(e @ OpError::Spec { .. }) => assert!(e.to_string().contains(part), "{s}: {e}"),
            other => panic!("{s}: {other:?}"),
        }
    }
    for (s, name) in [
        ("sine:0x3:+0.1", "operator rows"),
        ("sine:3x0:+0.1", "operator columns"),
        ("gauss=-1:3x3:+0.1", "gauss sigma"),
        ("flat=1.5:3x3:+0.1", "flat-top edge"),
        ("flat=0:3x3:+0.1", "flat-top edge"),
        ("sine:3x3:-1", "relative amount"),
        ("sine-:3x3:+1", "relative amount"),
        ("sine:3x3:inf", "amount"),
    ] {
        match s.parse::<ModifySpec>() {
            Err(OpError::Parameter { name: n, .. }) => assert_eq!(n, name, "{s}"),
            other => panic!("{s}: {other:?}"),
        }
    }
    // Wider than the full turn: refused; as wide as it: allowed.
    assert!(matches!(modify(&scan, &spec("sine:3x41:+0.1"), Target::Sample { i: 5, j: 5 }), Err(OpError::Parameter { name: "operator columns", .. })));
    assert_eq!(support(&scan, &spec("sine:3x40:+0.1"), Target::Sample { i: 5, j: 5 }).unwrap().len(), 120);
    // An additive amount that would push a radius through the axis names the sample.
    let e = modify(&scan, &spec("cos:3x3:-50mm"), Target::Sample { i: 5, j: 5 }).unwrap_err();
    assert!(matches!(e, OpError::Parameter { name: "amount", .. }) && e.to_string().contains("sample (5, 5)"), "{e}");
    for (s, ok) in [("3,4", true), ("3;4", false), ("-1,2", false), ("1,x", false)] {
        assert_eq!(Target::sample_from_str(s).is_ok(), ok, "{s}");
    }
    assert_eq!(Target::position_from_str("12.5,-3").unwrap(), Target::Position { theta_deg: 12.5, z: -3.0 });
    assert!(Target::position_from_str("nan,3").is_err());

    // Grafts.
    let d = vase(20, 40, None);
    let w: Window = "5:10,5:10".parse().unwrap();
    let at = Target::Sample { i: 10, j: 10 };
    let opts = GraftOptions::default();
    assert!(matches!(graft(&scan, &d, &w, &spec("flat:5x6:1"), at, &opts), Err(OpError::Parameter { name: "mask columns", .. })));
    assert!(matches!(graft(&scan, &d, &w, &spec("flat:5x5:1.5"), at, &opts), Err(OpError::Parameter { name: "blend amount", .. })));
    assert!(matches!(graft(&scan, &d, &w, &spec("flat:5x5:1mm"), at, &opts), Err(OpError::Spec { .. })));
    assert!(matches!(graft(&scan, &d, &w, &spec("sine-:5x5:0.5"), at, &opts), Err(OpError::Spec { .. })));
    for bad in ["5:5,1:3", "5:21,1:3", "1:3,40:2", "1:3,7:7"] {
        assert!(matches!(graft(&scan, &d, &bad.parse().unwrap(), &spec("flat:5x5:1"), at, &opts), Err(OpError::Spec { .. })), "{bad}");
    }
    let mut inches = d.clone();
    inches.meta.units = "in".into();
    assert!(matches!(graft(&scan, &inches, &w, &spec("flat:5x5:1"), at, &opts), Err(OpError::Incompatible { .. })));

    // Fusion of incompatible scans.
    let reason = |a: &Scan, b: &Scan| match fuse(a, b, &FuseOptions::default()) {
        Err(OpError::Incompatible { reason }) => reason,
        other => panic!("{other:?}"),
    };
    assert!(reason(&scan, &vase(20, 40, Some(180.0))).contains("full turn"));
    let mut il = scan.clone();
    il.meta.sampling = Sampling::Interlaced;
    assert!(reason(&scan, &il).contains("interlaced"));
    let mut high = scan.clone();
    high.meta.z0 = 100.0;
    assert!(reason(&scan, &high).contains("do not overlap"));
    assert!(reason(&scan, &inches).contains("'in'"));
    let mut scene = scan.clone();
    scene.meta.mode = Some(Mode::Scene);
    let mut object = scan.clone();
    object.meta.mode = Some(Mode::Object);
    assert!(reason(&object, &scene).contains("scene mode"));
    let (s1, mut s2) = (vase(20, 40, Some(90.0)), vase(20, 40, Some(90.0)));
    s2.meta.theta0_deg = 180.0;
    s2.meta.closure = ClosureSpec::Sector;
    assert!(reason(&s1, &s2).contains("sectors"));
    assert!(matches!(fuse(&scan, &scan, &FuseOptions { filled_weight: 0.0, ..FuseOptions::default() }), Err(OpError::Parameter { name: "filled weight", .. })));
}

#[test]
fn the_face_listing_is_untouched() {
    let scan = vase(40, 64, None);
    let d = donor(40, 64, 20.0, 10.0, 6.0, 5.0);
    let modified = modify(&scan, &spec("sine:16x16:+0.2"), Target::Sample { i: 20, j: 1 }).unwrap();
    let grafted = graft(&scan, &d, &"10:31,0:21".parse().unwrap(), &spec("flat:21x21:1"), Target::Sample { i: 20, j: 60 }, &GraftOptions::default()).unwrap();
    let (fused, _) = fuse(&scan, &modified, &FuseOptions::default()).unwrap();
    for kind in [MeshKind::Quad, MeshKind::Tri, MeshKind::Hex] {
        for mode in [Mode::Object, Mode::Scene] {
            let o = ReconstructOptions { kind, mode, ..Default::default() };
            let before = reconstruct(&scan, &o).unwrap();
            for (name, s) in [("modify", &modified), ("graft", &grafted), ("fuse", &fused)] {
                let after = reconstruct(s, &o).unwrap();
                assert_eq!(after.mesh.faces, before.mesh.faces, "{name} {kind:?} {mode:?}");
                assert_eq!(after.topology.faces(), before.topology.faces(), "{name} {kind:?} {mode:?}");
                assert_eq!(after.report.condition, before.report.condition);
            }
            if mode == Mode::Object {
                assert!(reconstruct(&modified, &o).unwrap().report.volume > before.report.volume);
            }
        }
    }
}

#[test]
fn the_papers_nose_enlargement_on_a_real_head_scan() {
    // Fig. 9: "a 20 % of the radial distance from the axis around the top of the nose is
    // expanded". Fran (Cyberware, 512 × 512, 0.8 mm rows, voids as NaN): the nose tip is the
    // largest radius of the face rows; a 64 × 40 sine operator (51 mm tall, about 70 mm round).
    let path = common::fran_dump();
    let meta = orgmesh::io::scan_file::MetaPatch { z_step: Some(0.8), ..Default::default() };
    let scan = orgmesh::io::scan_file::read_scan(&path, None, &meta).unwrap();
    let (mut tip, mut at) = (0.0, (0, 0));
    for i in 150..400 {
        for j in 0..scan.cols() {
            if scan.status()[i * scan.cols() + j] == SampleStatus::Valid && scan.r(i, j) > tip {
                (tip, at) = (scan.r(i, j), (i, j));
            }
        }
    }
    let sp = spec("sine:64x40:+0.2");
    let target = Target::Sample { i: at.0, j: at.1 };
    let out = modify(&scan, &sp, target).unwrap();
    let sup = support(&scan, &sp, target).unwrap();
    let changed = out.radii().iter().zip(scan.radii()).filter(|(a, b)| a.to_bits() != b.to_bits()).count();
    let live = sup.iter().filter(|s| scan.status()[s.i * scan.cols() + s.j] != SampleStatus::Void).count();
    assert_eq!((sup.len(), changed), (64 * 40, live));
    // Even sizes: the tip is element (32, 20), half a step past the lobe's middle.
    assert_eq!(out.r(at.0, at.1), tip * (1.0 + 0.2 * sp.weights()[32 * 40 + 20]));
    let o = ReconstructOptions::default();
    let (before, after) = (reconstruct(&scan, &o).unwrap(), reconstruct(&out, &o).unwrap());
    assert_eq!(after.mesh.faces, before.mesh.faces);
    assert_eq!((before.report.condition, after.report.condition), (orgmesh::Condition::Solid, orgmesh::Condition::Solid));
    // Measured: the nose adds 0.49 % to the head's volume (6.764e6 → 6.797e6 mm³).
    let gain = after.report.volume / before.report.volume - 1.0;
    assert!((0.0045..0.0055).contains(&gain), "volume gain {gain}");
    // Fusing the scan with itself is the identity on real data too (voids stay void).
    let (fused, stats) = fuse(&scan, &scan, &FuseOptions::default()).unwrap();
    assert_eq!(bits(&fused)[..], bits(&scan)[..]);
    assert_eq!(stats.void, scan.count(SampleStatus::Void));
}
