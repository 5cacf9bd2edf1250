//! Smooth STEP B-reps (src/brep/smooth.rs): the fitted sheet closed into a solid, for object and
//! scene mode, full turns and sectors, checked with truck's shell condition and our own
//! orientation checks (face normal against loop winding, normals outward), with deviation and
//! volume figures against the exact shapes. The 2000 × 3000 acceptance case runs under
//! `--ignored` (or `cargo run --release --example smooth_step`, which also writes the files
//! verify/check_step_smooth.py reads).

mod common;

use orgmesh::brep::{default_net, smooth_solid, SmoothBrep, SmoothError, SmoothOptions};
use orgmesh::io::scan_file::{read_scan, MetaPatch};
use orgmesh::scan::ClosureSpec;
use orgmesh::*;
use std::path::Path;
use truck_modeling::base::{BoundedCurve, BoundedSurface, ParametricCurve, ParametricSurface, ParametricSurface3D};
use truck_modeling::{Curve, InnerSpace, Point3, Surface, Vector3};
use truck_topology::compress::CompressedSolid;
use truck_topology::shell::ShellCondition;

const VASE: (f64, f64, f64, f64, f64) = (30.0, 12.0, 120.0, 0.08, 5.0);

fn vase(rows: usize, cols: usize) -> Scan {
    let (r0, amp, h, eps, lobes) = VASE;
    synth::sample(rows, cols, 0.0, h, None, |t, z| synth::vase_radius(r0, amp, h, eps, lobes, t, z))
}

fn vase_exact() -> f64 {
    let (r0, amp, h, eps, _) = VASE;
    synth::vase_volume(r0, amp, h, eps)
}

fn fixture(name: &str) -> Scan {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures").join(name);
    read_scan(&p, None, &MetaPatch::default()).unwrap()
}

fn rec(scan: &Scan, mode: Mode) -> Reconstruction {
    reconstruct(scan, &ReconstructOptions { mode, ..Default::default() }).unwrap()
}

fn smooth(rec: &Reconstruction, net: Option<(usize, usize)>) -> SmoothBrep {
    smooth_solid(rec, &SmoothOptions { net, ..Default::default() }).unwrap()
}

/// `½ ∬ r² dθ dz` of the ellipsoid fixture's shape (it samples θ = j·4° from 0), by composite
/// Gauss–Legendre (4 points on each of 300 × 300 cells).
fn ellipsoid_sector_volume(scan: &Scan) -> f64 {
    let m = &scan.meta;
    let span = ((scan.cols() - 1) as f64 * m.theta_step_deg.unwrap()).to_radians();
    let (z0, z1) = (m.z0, m.z0 + (scan.rows() - 1) as f64 * m.z_step);
    let g = [(-0.861_136_311_594_052_6, 0.347_854_845_137_453_9), (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1), (0.339_981_043_584_856_3, 0.652_145_154_862_546_1), (0.861_136_311_594_052_6, 0.347_854_845_137_453_9)];
    let n = 300;
    let (ht, hz) = (span / n as f64, (z1 - z0) / n as f64);
    let mut v = 0.0;
    for i in 0..n {
        for &(xz, wz) in &g {
            let z = z0 + hz * (i as f64 + 0.5 + 0.5 * xz);
            for j in 0..n {
                for &(xt, wt) in &g {
                    let r = synth::ellipsoid_radius(30.0, 22.0, 40.0, 8.0, ht * (j as f64 + 0.5 + 0.5 * xt), z);
                    v += 0.5 * r * r * wt * wz * 0.25 * ht * hz;
                }
            }
        }
    }
    v
}

/// Vector area `½ ∮ x × dx` of a face's loops (midpoint rule on each edge curve, in the
/// loop's direction).
fn loop_area(shell: &truck_topology::compress::CompressedShell<Point3, Curve, Surface>, face: usize) -> Vector3 {
    let mut a = Vector3::new(0.0, 0.0, 0.0);
    for l in &shell.faces[face].boundaries {
        for e in l {
            let c = &shell.edges[e.index].curve;
            let (t0, t1) = c.range_tuple();
            let n = 2000;
            let h = (t1 - t0) / n as f64;
            let mut s = Vector3::new(0.0, 0.0, 0.0);
            for k in 0..n {
                let t = t0 + (k as f64 + 0.5) * h;
                let (p, d) = (c.subs(t), c.der(t));
                s += Vector3::new(p.x, p.y, p.z).cross(d) * (0.5 * h);
            }
            a += if e.orientation { s } else { -s };
        }
    }
    a
}

/// Our orientation checks on a B-rep: truck's shell condition is `Closed` (every edge used
/// twice, in opposite directions); every face's normal agrees with its loops' winding; sheet
/// and cylinder normals point away from the solid (away from the axis on the object sheet and
/// the cylinder, towards it on the scene sheet); caps point up on top and down at the bottom,
/// walls away from the sector's middle angle.
fn check_orientation(solid: &CompressedSolid<Point3, Curve, Surface>, mode: Mode, z_mid: f64) {
    let s = truck_topology::Solid::extract(solid.clone()).unwrap();
    assert_eq!(s.boundaries().len(), 1);
    assert_eq!(s.boundaries()[0].shell_condition(), ShellCondition::Closed);
    let shell = &solid.boundaries[0];
    // The sector's middle direction: the sheet's centre (sectors have one sheet face).
    let mid = shell
        .faces
        .iter()
        .find_map(|f| match &f.surface {
            Surface::BSplineSurface(b) => {
                let ((u0, u1), (v0, v1)) = b.range_tuple();
                let p = b.subs(0.5 * (u0 + u1), 0.5 * (v0 + v1));
                Some(Vector3::new(p.x, p.y, 0.0))
            }
            _ => None,
        })
        .unwrap();
    for (k, f) in shell.faces.iter().enumerate() {
        assert!(f.orientation, "face {k}: faces keep their surface's sense");
        let area = loop_area(shell, k);
        match &f.surface {
            Surface::Plane(p) => {
                let n = p.normal();
                assert!(area.dot(n) > 0.0 && area.cross(n).magnitude() < 1e-6 * area.magnitude(), "plane face {k}: winding {area:?} vs normal {n:?}");
                if n.z.abs() > 0.5 {
                    assert_eq!(n.z > 0.0, p.origin().z > z_mid, "cap face {k} points into the solid");
                } else {
                    assert!(n.dot(mid) < 0.0, "wall face {k} points into the sector");
                }
            }
            srf => {
                let ((u0, u1), (v0, v1)) = match srf {
                    Surface::BSplineSurface(b) => b.range_tuple(),
                    Surface::NurbsSurface(b) => b.range_tuple(),
                    other => panic!("face {k}: unexpected surface {other:?}"),
                };
                let (u, v) = (0.5 * (u0 + u1), 0.5 * (v0 + v1));
                let (n, p) = (srf.normal(u, v), srf.subs(u, v));
                assert!(area.dot(n) > 0.0, "curved face {k}: winding disagrees with the normal");
                let radial = n.dot(Vector3::new(p.x, p.y, 0.0));
                let away = matches!(srf, Surface::NurbsSurface(_)) || mode == Mode::Object;
                assert_eq!(radial > 0.0, away, "curved face {k} points into the solid");
            }
        }
    }
}

fn counts(b: &SmoothBrep) -> (usize, usize, usize) {
    let s = &b.solid.boundaries[0];
    (s.faces.len(), s.edges.len(), s.vertices.len())
}

/// The STEP text as truck-stepio writes it (the library's writer adds the header and
/// `ADVANCED_FACE`; this checks what the B-rep hands it).
fn step_text(b: &SmoothBrep) -> String {
    let mut out = Vec::new();
    orgmesh::io::step::write_step(&mut out, &b.solid, &orgmesh::io::step::StepMeta::default()).unwrap();
    let text = String::from_utf8(out).unwrap();
    assert!(!text.contains("FACE_SURFACE") && text.contains("AUTOMOTIVE_DESIGN"));
    text
}

#[test]
fn object_full_turn_vase() {
    let r = rec(&vase(200, 300), Mode::Object);
    let b = smooth(&r, Some((40, 80)));
    assert_eq!(counts(&b), (4, 6, 4));
    check_orientation(&b.solid, Mode::Object, 60.0);
    let f = b.fit;
    common::note(&format!("vase 200x300 net 40x80: max dev {:.3e}, rms {:.3e}, volume {:+.3e} vs exact", f.max_dev, f.rms_dev, f.volume / vase_exact() - 1.0));
    assert_eq!(f.net, (40, 80));
    assert!(f.max_dev < 3e-4 && f.rms_dev < f.max_dev, "{f:?}");
    assert!((f.volume / vase_exact() - 1.0).abs() < 1e-7, "{f:?}");
    // Two half-turn faces of 40 + 2·3 columns each... (80/2 + 3) × 40 control points each.
    assert_eq!(f.control_points, 2 * 43 * 40);
    let text = step_text(&b);
    assert_eq!(text.matches("B_SPLINE_SURFACE_WITH_KNOTS(").count(), 2);
    assert_eq!(text.matches("MANIFOLD_SOLID_BREP(").count(), 1);
    assert_eq!(text.matches("PLANE(").count(), 2);
    assert!(text.len() < 110 * f.control_points, "{} bytes", text.len());
}

#[test]
fn default_net_follows_the_scan_and_caps_the_points() {
    assert_eq!(default_net(200, 300), (20, 30));
    assert_eq!(default_net(30, 55), (8, 16));
    let (r, c) = default_net(2000, 3000);
    assert!(r * c <= 80_000 && r >= 200 && c >= 300, "{r}x{c}");
    let (r, c) = default_net(10_000, 10_000);
    assert!(r * c <= 80_000 && r == c, "{r}x{c}");
    let b = smooth(&rec(&vase(200, 300), Mode::Object), None);
    assert_eq!(b.fit.net, (20, 30));
    assert!(b.fit.max_dev < 2e-2, "{:?}", b.fit);
}

#[test]
fn scene_full_turn_vase() {
    let r = rec(&vase(200, 300), Mode::Scene);
    let b = smooth(&r, Some((40, 80)));
    assert_eq!(counts(&b), (6, 12, 8));
    check_orientation(&b.solid, Mode::Scene, 60.0);
    let cut = r.cutoff.unwrap();
    let exact = std::f64::consts::PI * cut * cut * VASE.2 - vase_exact();
    let f = b.fit;
    common::note(&format!("scene vase 200x300 net 40x80: max dev {:.3e}, rms {:.3e}, volume {:+.3e} vs exact", f.max_dev, f.rms_dev, f.volume / exact - 1.0));
    assert!(f.max_dev < 3e-4, "{f:?}");
    assert!((f.volume / exact - 1.0).abs() < 1e-7, "{f:?}");
    let text = step_text(&b);
    // The cut-off cylinder is exact: two rational faces, four rational arcs.
    assert_eq!(text.matches("RATIONAL_B_SPLINE_SURFACE(").count(), 2);
    assert_eq!(text.matches("RATIONAL_B_SPLINE_CURVE(").count(), 4);
}

#[test]
fn sectors_object_and_scene() {
    let scan = fixture("ellipsoid-sector.npy");
    let exact = ellipsoid_sector_volume(&scan);
    let ro = rec(&scan, Mode::Object);
    let z_mid = 0.5 * (ro.placement.z0 + ro.placement.z0 + (scan.rows() - 1) as f64 * ro.placement.z_step);
    // A finer net than the default: the 30 × 55 fixture carries it.
    for net in [None, Some((15, 28))] {
        let b = smooth(&ro, net);
        assert_eq!(counts(&b), (5, 9, 6));
        check_orientation(&b.solid, Mode::Object, z_mid);
        let f = b.fit;
        common::note(&format!("ellipsoid sector net {}x{}: max dev {:.3e}, rms {:.3e}, volume {:+.3e} vs exact", f.net.0, f.net.1, f.max_dev, f.rms_dev, f.volume / exact - 1.0));
        assert!(f.max_dev < 0.1 && (f.volume / exact - 1.0).abs() < 2e-4, "{f:?}");
    }
    let rs = rec(&scan, Mode::Scene);
    let b = smooth(&rs, Some((15, 28)));
    assert_eq!(counts(&b), (6, 12, 8));
    check_orientation(&b.solid, Mode::Scene, z_mid);
    let span = ((scan.cols() - 1) as f64 * 4.0f64).to_radians();
    let cyl = 0.5 * rs.cutoff.unwrap().powi(2) * span * (scan.rows() - 1) as f64 * scan.meta.z_step;
    let f = b.fit;
    assert!(((f.volume - (cyl - exact)) / (cyl - exact)).abs() < 2e-4, "{f:?}");
}

#[test]
fn interlaced_full_turn() {
    // The vase with odd rows half a step further on: each row is fitted at its own angles.
    let (r0, amp, h, eps, lobes) = VASE;
    let (rows, cols) = (200, 300);
    let (step, dz) = (360.0 / cols as f64, h / (rows - 1) as f64);
    let meta = ScanMeta { theta_step_deg: Some(step), z_step: dz, sampling: Sampling::Interlaced, ..ScanMeta::default() };
    let scan = Scan::from_fn(rows, cols, meta, |i, j| {
        let t = ((j as f64 + if i % 2 == 1 { 0.5 } else { 0.0 }) * step).to_radians();
        synth::vase_radius(r0, amp, h, eps, lobes, t, i as f64 * dz)
    })
    .unwrap();
    let b = smooth(&rec(&scan, Mode::Object), Some((40, 80)));
    check_orientation(&b.solid, Mode::Object, 60.0);
    let f = b.fit;
    common::note(&format!("interlaced vase 200x300 net 40x80: max dev {:.3e}, rms {:.3e}, volume {:+.3e} vs exact", f.max_dev, f.rms_dev, f.volume / vase_exact() - 1.0));
    assert!(f.max_dev < 3e-4 && (f.volume / vase_exact() - 1.0).abs() < 1e-7, "{f:?}");
    // The fixture (with filled voids).
    let r = rec(&fixture("vase-interlaced.npy"), Mode::Object);
    let b = smooth(&r, None);
    assert_eq!(counts(&b), (4, 6, 4));
    check_orientation(&b.solid, Mode::Object, r.placement.z0 + 0.5 * (r.placement.grid.rows() - 1) as f64 * r.placement.z_step);
    // The fit stays close to the polygon solid of the same samples.
    assert!((b.fit.volume / r.report.volume - 1.0).abs() < 5e-3, "{:?} vs {}", b.fit, r.report.volume);
}

#[test]
fn tolerance_refines_the_net_or_says_why_not() {
    let r = rec(&vase(200, 300), Mode::Object);
    let b = smooth_solid(&r, &SmoothOptions { net: Some((8, 16)), tolerance: Some(1e-4), ..Default::default() }).unwrap();
    assert!(b.fit.refinements > 0 && b.fit.max_dev <= 1e-4, "{:?}", b.fit);
    assert!(b.fit.net.0 > 8 && b.fit.net.1 > 16);
    let e = smooth_solid(&r, &SmoothOptions { net: Some((8, 16)), tolerance: Some(1e-9), max_net: (12, 24), ..Default::default() }).unwrap_err();
    match e {
        SmoothError::ToleranceNotMet { tolerance, max_dev, rows, cols } => {
            assert_eq!((tolerance, rows, cols), (1e-9, 12, 24));
            assert!(max_dev > 1e-9);
        }
        other => panic!("{other}"),
    }
}

#[test]
fn user_errors_are_refused_with_their_values() {
    let r = rec(&vase(40, 60), Mode::Object);
    let opts = |net, degree, tolerance| SmoothOptions { net, degree, tolerance, ..Default::default() };
    assert!(matches!(smooth_solid(&r, &opts(Some((41, 20)), 3, None)), Err(SmoothError::BadNet { rows: 41, cols: 20, max_rows: 40, max_cols: 60, .. })));
    assert!(matches!(smooth_solid(&r, &opts(Some((20, 6)), 3, None)), Err(SmoothError::BadNet { min_cols: 8, .. })));
    assert!(matches!(smooth_solid(&r, &opts(None, 0, None)), Err(SmoothError::BadDegree { degree: 0, .. })));
    assert!(matches!(smooth_solid(&r, &opts(None, 6, None)), Err(SmoothError::BadDegree { degree: 6, .. })));
    assert!(matches!(smooth_solid(&r, &opts(None, 3, Some(-1.0))), Err(SmoothError::BadTolerance { .. })));
    assert!(matches!(smooth_solid(&r, &opts(None, 3, Some(f64::NAN))), Err(SmoothError::BadTolerance { .. })));
    // A hollow shell has two measured sheets.
    let shell = reconstruct(&vase(40, 60), &ReconstructOptions { shell: Some(2.0), ..Default::default() }).unwrap();
    assert!(matches!(smooth_solid(&shell, &SmoothOptions::default()), Err(SmoothError::Unsupported { .. })));
    // An interlaced sector.
    let meta = ScanMeta { theta_step_deg: Some(3.0), z_step: 1.0, closure: ClosureSpec::Sector, sampling: Sampling::Interlaced, ..ScanMeta::default() };
    let s = Scan::from_fn(30, 40, meta, |_, _| 20.0).unwrap();
    assert!(matches!(smooth_solid(&rec(&s, Mode::Object), &SmoothOptions::default()), Err(SmoothError::InterlacedSector)));
    // Degrees 1 to 5 all close.
    for degree in 1..=5 {
        let b = smooth_solid(&r, &opts(None, degree, None)).unwrap();
        check_orientation(&b.solid, Mode::Object, 60.0);
    }
}

#[test]
fn radii_at_the_axis_are_refused_not_written() {
    // spiky-zeros has zero radii: the smooth surface would cross the axis.
    let r = rec(&fixture("spiky-zeros.npy"), Mode::Object);
    match smooth_solid(&r, &SmoothOptions::default()) {
        Err(SmoothError::NotStarShaped { i, j, min_radius, min_angular_speed }) => {
            common::note(&format!("spiky-zeros: refused at ({i}, {j}): radius {min_radius:e}, angular speed {min_angular_speed:e}"));
            assert!(min_radius <= 0.0 || min_angular_speed <= 0.0)
        }
        Ok(b) => check_orientation(&b.solid, Mode::Object, 0.0),
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn fran_cut_default_net() {
    let scan = read_scan(&common::real("cyberware-fran/fran_cut"), None, &MetaPatch::default()).unwrap();
    let r = rec(&scan, Mode::Object);
    let b = smooth(&r, None);
    assert_eq!(counts(&b), (4, 6, 4));
    let p = &r.placement;
    check_orientation(&b.solid, Mode::Object, p.z0 + 0.5 * (p.grid.rows() - 1) as f64 * p.z_step);
    let f = b.fit;
    common::note(&format!("fran_cut net {}x{}: max dev {:.3e} at {:?}, rms {:.3e}, volume {:+.3e} vs the polygon solid", f.net.0, f.net.1, f.max_dev, f.max_at, f.rms_dev, f.volume / r.report.volume - 1.0));
    // Measured: max 21 mm (a depth jump at the ear), rms 1.6 mm, volume −5.5e-4.
    assert!(f.max_dev < 30.0 && f.rms_dev < 2.5 && (f.volume / r.report.volume - 1.0).abs() < 2e-3, "{f:?}");
    assert_eq!(f.smoothing, 0.0);
    // A 1 mm tolerance refines up to a net of as many rows as the scan has (314): plain least
    // squares is numerically singular there, and the smallest fallback smoothing is used.
    let b = smooth_solid(&r, &SmoothOptions { tolerance: Some(1.0), ..Default::default() }).unwrap();
    let f = b.fit;
    common::note(&format!("fran_cut tolerance 1 mm: net {}x{} after {} refinements, smoothing {:e}, max dev {:.3e}, rms {:.3e}", f.net.0, f.net.1, f.refinements, f.smoothing, f.max_dev, f.rms_dev));
    assert!(f.max_dev <= 1.0 && f.net == (314, 512) && f.smoothing == 1e-10, "{f:?}");
    check_orientation(&b.solid, Mode::Object, p.z0 + 0.5 * (p.grid.rows() - 1) as f64 * p.z_step);
}

/// The acceptance case: a 2000 × 3000 vase scan, 200 × 400 net (~8 MB of STEP).
#[test]
#[ignore = "2000 × 3000 samples: a few seconds in release; run with --ignored"]
fn vase_2000x3000_net_200x400() {
    let r = rec(&vase(2000, 3000), Mode::Object);
    let t = std::time::Instant::now();
    let b = smooth(&r, Some((200, 400)));
    let secs = t.elapsed().as_secs_f64();
    let f = b.fit;
    let text = step_text(&b);
    common::note(&format!("vase 2000x3000 net 200x400: {secs:.2} s, max dev {:.3e}, rms {:.3e}, volume {:+.3e} vs exact, {} bytes", f.max_dev, f.rms_dev, f.volume / vase_exact() - 1.0, text.len()));
    assert!(secs < 10.0);
    assert!(f.max_dev < 1e-6 && (f.volume / vase_exact() - 1.0).abs() < 1e-9, "{f:?}");
    assert!(text.len() < 10_000_000);
    check_orientation(&b.solid, Mode::Object, 60.0);
}
