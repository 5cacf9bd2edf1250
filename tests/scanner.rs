//! Virtual scanner: analytic ground truth, frame round trip, determinism, seeded noise, and the
//! bunny acceptance (watertight reconstruction within the sampling bound of the original).

mod common;
use orgmesh::geometry::CylFrame;
use orgmesh::io::read_mesh;
use orgmesh::*;
use std::f64::consts::PI;
use std::time::Instant;

/// A closed `n`-gon frustum about `z`: radius (to the corners) `r0` at `z0`, `r1` at `z1`,
/// corner `k` at angle `2πk/n`; quads on the sides, n-gon caps, outward.
fn frustum(n: usize, r0: f64, r1: f64, z0: f64, z1: f64) -> PolyMesh {
    let mut m = PolyMesh::default();
    for (r, z) in [(r0, z0), (r1, z1)] {
        for k in 0..n {
            let a = 2.0 * PI * k as f64 / n as f64;
            m.positions.push([r * a.cos(), r * a.sin(), z]);
        }
    }
    let n32 = n as u32;
    for k in 0..n32 {
        let k1 = (k + 1) % n32;
        m.faces.push(&[k, k1, n32 + k1, n32 + k]);
    }
    m.faces.push(&(0..n32).rev().collect::<Vec<_>>());
    m.faces.push(&(n32..2 * n32).collect::<Vec<_>>());
    m.tags = vec![FaceTag::Unknown; m.faces.len()];
    m
}

/// Exact distance from the `z` axis of the frustum's side at angle `theta` and height `z`.
fn frustum_r(n: usize, r0: f64, r1: f64, z0: f64, z1: f64, theta: f64, z: f64) -> f64 {
    let r = r0 + (r1 - r0) * (z - z0) / (z1 - z0);
    let half = PI / n as f64;
    let sector = 2.0 * half;
    let local = theta.rem_euclid(sector) - half; // angle from the facet's normal
    r * half.cos() / local.cos()
}

/// A rigid motion: rotation about a unit axis by `angle`, then translation.
fn rigid(p: [f64; 3], axis: [f64; 3], angle: f64, t: [f64; 3]) -> [f64; 3] {
    let (s, c) = angle.sin_cos();
    let k = axis;
    let d = k[0] * p[0] + k[1] * p[1] + k[2] * p[2];
    let x = [k[1] * p[2] - k[2] * p[1], k[2] * p[0] - k[0] * p[2], k[0] * p[1] - k[1] * p[0]];
    [0, 1, 2].map(|i| p[i] * c + x[i] * s + k[i] * d * (1.0 - c) + t[i])
}

fn opts(rows: usize, cols: usize) -> ScanOptions {
    ScanOptions { rows, cols, ..Default::default() }
}

#[test]
fn object_and_scene_radii_match_the_analytic_ray_intersection() {
    let (n, r0, r1, z0, z1) = (7, 30.0, 20.0, -10.0, 50.0);
    let mesh = frustum(n, r0, r1, z0, z1);
    for mode in [Mode::Object, Mode::Scene] {
        let o = ScanOptions { mode, theta0_deg: 3.0, ..opts(40, 96) };
        let v = scan_mesh(&mesh, &o).unwrap();
        let m = &v.scan.meta;
        assert_eq!(m.theta_step_deg, Some(360.0 / 96.0));
        assert!((m.z_step - 60.0 / 40.0).abs() < 1e-12 && (m.z0 - (z0 + 0.75)).abs() < 1e-12, "half a step in: {m:?}");
        assert_eq!(v.stats.hits, 40 * 96);
        let p = v.scan.placement().unwrap();
        let mut worst = 0.0f64;
        for i in 0..40 {
            for j in 0..96 {
                let theta = (p.theta0_deg + j as f64 * p.theta_step_deg).to_radians();
                let want = frustum_r(n, r0, r1, z0, z1, theta, p.z0 + i as f64 * p.z_step);
                worst = worst.max((v.scan.r(i, j) - want).abs());
            }
        }
        assert!(worst < 1e-9, "{mode:?}: worst radius error {worst}");
    }
}

#[test]
fn object_mode_sees_the_outside_and_scene_mode_the_inside() {
    // Two nested frusta (a thick tube as two closed surfaces): rays from outside hit the outer
    // one, rays from the axis the inner one.
    let (outer, inner) = (frustum(9, 40.0, 40.0, 0.0, 10.0), frustum(9, 25.0, 25.0, -1.0, 11.0));
    let mut m = outer.clone();
    let off = m.positions.len() as u32;
    m.positions.extend(&inner.positions);
    for f in inner.faces.iter() {
        m.faces.push(&f.iter().map(|v| v + off).collect::<Vec<_>>());
    }
    m.tags = vec![FaceTag::Unknown; m.faces.len()];
    let o = ScanOptions { z_range: Some((0.0, 10.0)), ..opts(8, 36) };
    let obj = scan_mesh(&m, &o).unwrap();
    let scn = scan_mesh(&m, &ScanOptions { mode: Mode::Scene, ..o.clone() }).unwrap();
    // Every fourth column passes exactly through a corner edge: no ray slips through a crack.
    assert_eq!((obj.stats.hits, scn.stats.hits), (8 * 36, 8 * 36));
    let p = obj.scan.placement().unwrap();
    for i in 0..8 {
        for j in 0..36 {
            let th = (j as f64 * p.theta_step_deg).to_radians();
            let z = p.z0 + i as f64 * p.z_step;
            assert!((obj.scan.r(i, j) - frustum_r(9, 40.0, 40.0, 0.0, 10.0, th, z)).abs() < 1e-9);
            assert!((scn.scan.r(i, j) - frustum_r(9, 25.0, 25.0, -1.0, 11.0, th, z)).abs() < 1e-9);
        }
    }
    // Rows above the object miss: voids, and the stats say so.
    let high = scan_mesh(&m, &ScanOptions { z_range: Some((20.0, 30.0)), ..o }).unwrap();
    assert_eq!(high.stats.hits, 0);
    assert!(high.scan.radii().iter().all(|r| r.is_nan()));
    assert_eq!(high.scan.count(SampleStatus::Void), 8 * 36);
}

#[test]
fn tilted_axis_reconstruction_lies_on_the_original_in_world_coordinates() {
    let (n, r0, r1, z0, z1) = (11, 12.0, 9.0, 0.0, 30.0);
    let (k, ang, t) = ([0.6, 0.0, 0.8], 0.7, [5.0, -3.0, 100.0]);
    let mut mesh = frustum(n, r0, r1, z0, z1);
    for p in &mut mesh.positions {
        *p = rigid(*p, k, ang, t);
    }
    let axis = Axis { point: rigid([0.0; 3], k, ang, t), direction: rigid([0.0, 0.0, 1.0], k, ang, [0.0; 3]) };
    let scanner = Scanner::new(&mesh, &axis).unwrap();
    let (lo, hi) = scanner.z_extent();
    assert!((lo - z0).abs() < 1e-9 && (hi - z1).abs() < 1e-9, "extent along the axis {lo}..{hi}");
    let v = scanner.scan(&ScanOptions { axis, ..opts(30, 64) }).unwrap();
    // θ = 0 of the scan frame, seen in the frustum's own frame.
    let e1 = v.frame.basis[0];
    let back = rigid(e1, k, -ang, [0.0; 3]);
    let alpha = back[1].atan2(back[0]);
    let p = v.scan.placement().unwrap();
    for i in 0..30 {
        for j in 0..64 {
            let th = alpha + (j as f64 * p.theta_step_deg).to_radians();
            let want = frustum_r(n, r0, r1, z0, z1, th, p.z0 + i as f64 * p.z_step);
            assert!((v.scan.r(i, j) - want).abs() < 1e-9, "({i},{j}): {} vs {want}", v.scan.r(i, j));
        }
    }
    let rec = reconstruct(&v.scan, &ReconstructOptions::default()).unwrap();
    assert!(rec.report.is_solid());
    let worst = (0..30 * 64).map(|k| scanner.distance_to_surface(v.frame.to_world(rec.mesh.positions[k]))).fold(0.0, f64::max);
    assert!(worst < 1e-9, "a reconstructed vertex is {worst} off the original surface");
    // The reconstruction's frame is the scan's: vertex (i, j) is on the ray of (i, j).
    let cyl = CylFrame::new(&rec.placement);
    assert_eq!(rec.mesh.positions[5 * 64 + 7], cyl.point(5, 7, v.scan.r(5, 7)));
}

fn noisy(seed: u64) -> ScanOptions {
    let noise = NoiseOptions { sigma: 0.2, spike_prob: 0.01, spike_scale: 0.5, dropout_prob: 0.02, blur_rows: 3, seed };
    ScanOptions { noise, ..opts(120, 200) }
}

fn bits(v: &VirtualScan) -> Vec<u64> {
    v.scan.radii().iter().map(|r| r.to_bits()).collect()
}

#[test]
fn same_bytes_for_any_thread_count() {
    let mesh = frustum(13, 30.0, 10.0, 0.0, 40.0);
    let scanner = Scanner::new(&mesh, &Axis::default()).unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| bits(&scanner.scan(&noisy(7)).unwrap()))
    };
    let one = run(1);
    for t in [2, 3, 8] {
        assert!(one == run(t), "{t} threads differ from 1");
    }
}

#[test]
fn noise_is_seeded_and_has_the_asked_statistics() {
    let mesh = frustum(13, 30.0, 30.0, 0.0, 40.0);
    let s = Scanner::new(&mesh, &Axis::default()).unwrap();
    let (a, b, c) = (s.scan(&noisy(1)).unwrap(), s.scan(&noisy(1)).unwrap(), s.scan(&noisy(2)).unwrap());
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&c));
    let n = a.clean.len() as f64;
    let (sp, dr) = (a.stats.spikes as f64 / n, a.stats.dropouts as f64 / n);
    assert!((sp - 0.01).abs() < 0.004 && (dr - 0.02).abs() < 0.005, "spikes {sp}, dropouts {dr}");
    assert_eq!(a.scan.count(SampleStatus::Void), a.stats.dropouts);
    // A prism is z-invariant, so the blur changes nothing and noise = r − clean, less spikes:
    // its mean is ≈ 0 and its deviation ≈ σ (24,000 samples: ±2 % is > 4 standard errors).
    let d: Vec<f64> = a.scan.radii().iter().zip(&a.clean).map(|(r, c)| r - c).filter(|x| x.is_finite() && x.abs() < 5.0).collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt();
    assert!(mean.abs() < 0.01 && (sd / 0.2 - 1.0).abs() < 0.03, "mean {mean}, sd {sd}");
    let spikes = a.scan.radii().iter().zip(&a.clean).filter(|(r, c)| (*r - *c).abs() >= 5.0).count();
    assert!(spikes.abs_diff(a.stats.spikes) <= a.stats.spikes / 50 + 2, "{spikes} vs {}", a.stats.spikes);
    let bad = ScanOptions { noise: NoiseOptions { dropout_prob: 1.5, ..Default::default() }, ..opts(8, 8) };
    assert!(matches!(s.scan(&bad), Err(ScannerError::BadNoise { .. })));
}

#[test]
fn blur_is_a_moving_mean_along_z() {
    // On a frustum r is linear in z, so a centred 3-row mean keeps interior rows and moves
    // only the two end rows (their window is cut short).
    let mesh = frustum(10, 30.0, 10.0, 0.0, 40.0);
    let o = ScanOptions { noise: NoiseOptions { blur_rows: 3, ..Default::default() }, ..opts(20, 40) };
    let v = scan_mesh(&mesh, &o).unwrap();
    for i in 0..20 {
        for j in 0..40 {
            let (r, c) = (v.scan.r(i, j), v.clean[i * 40 + j]);
            if i == 0 || i == 19 {
                assert!((r - c).abs() > 1e-3);
                let want = (c + v.clean[if i == 0 { 40 + j } else { 18 * 40 + j }]) / 2.0;
                assert!((r - want).abs() < 1e-9);
            } else {
                assert!((r - c).abs() < 1e-9, "({i},{j})");
            }
        }
    }
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let mesh = frustum(5, 1.0, 1.0, 0.0, 1.0);
    let e = |o: ScanOptions| scan_mesh(&mesh, &o).unwrap_err().to_string();
    assert!(e(opts(1, 8)).contains("1×8"));
    assert!(e(ScanOptions { z_range: Some((2.0, 1.0)), ..opts(4, 8) }).contains("(2, 1)"));
    assert!(e(ScanOptions { axis: Axis { point: [0.0; 3], direction: [0.0; 3] }, ..opts(4, 8) }).contains("not a line"));
    let mut nan = mesh.clone();
    nan.positions[3][1] = f64::NAN;
    assert!(scan_mesh(&nan, &opts(4, 8)).unwrap_err().to_string().contains("vertex 3"));
    let mut bad = PolyMesh::default();
    bad.positions.push([1.0, 0.0, 0.0]);
    bad.faces.push(&[0, 1, 2]);
    assert!(scan_mesh(&bad, &opts(4, 8)).unwrap_err().to_string().contains("vertex 2"));
    assert!(matches!(scan_mesh(&PolyMesh::default(), &opts(4, 8)), Err(ScannerError::EmptyMesh)));
}

/// The bunny mesh (vendored, fixtures/real/meshes/bunny.ply); missing or unreadable fails.
fn bunny() -> PolyMesh {
    let p = common::real("meshes/bunny.ply");
    read_mesh(&p).unwrap_or_else(|e| panic!("{} exists but does not read: {e}", p.display()))
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Acceptance: bunny at 512×1024, object mode, default reconstruction. The one-sided Hausdorff
/// distance from the measured sheet (faces whose four corners were all measured, i.e. the
/// surface visible from outside; not the caps, not interpolated voids) to the bunny.
///
/// Bound: every corner lies on the bunny (to rounding), and a point of a triangle is no
/// farther from its nearest corner than the triangle's longest edge, so `d(p) <= min_corner
/// |p − c| + max_corner d(c)`, checked point by point, and globally `H <= max longest edge`
/// of the measured triangles (the cell diagonal or a side, whichever is longer).
#[test]
fn bunny_reconstruction_is_watertight_and_within_the_sampling_bound() {
    let mesh = bunny();
    // VTK's bunny stands on +y; scan about the vertical line through its surface centroid.
    let axis = Axis::through_centroid(&mesh, [0.0, 1.0, 0.0]);
    let t = Instant::now();
    let scanner = Scanner::new(&mesh, &axis).unwrap();
    let t_index = t.elapsed().as_secs_f64();
    let (rows, cols) = (512, 1024);
    let t = Instant::now();
    let v = scanner.scan(&ScanOptions { axis, rows, cols, units: "m".into(), ..Default::default() }).unwrap();
    let t_scan = t.elapsed().as_secs_f64();
    let rec = reconstruct(&v.scan, &ReconstructOptions::default()).unwrap();
    assert!(rec.report.is_solid(), "{:?}", rec.report);
    assert!(rec.report.closed() && rec.report.manifold() && rec.report.euler == 2);

    let status = rec.scan.status();
    let n = rec.scan.rows() * rec.scan.cols();
    let world: Vec<[f64; 3]> = rec.mesh.positions[..n].iter().map(|&p| v.frame.to_world(p)).collect();
    let measured = |f: &[u32]| f.iter().all(|&k| (k as usize) < n && status[k as usize] == SampleStatus::Valid);
    let mut tris = Vec::new();
    for (f, tag) in rec.mesh.faces.iter().zip(&rec.mesh.tags) {
        if *tag == FaceTag::Sheet && measured(f) {
            for k in 1..f.len() - 1 {
                tris.push([f[0], f[k], f[k + 1]].map(|x| x as usize));
            }
        }
    }
    assert!(tris.len() > rows * cols, "measured sheet too small: {} triangles", tris.len());
    use rayon::prelude::*;
    let corner_max = (0..n).into_par_iter().filter(|&k| status[k] == SampleStatus::Valid).map(|k| scanner.distance_to_surface(world[k])).reduce(|| 0.0, f64::max);
    assert!(corner_max < 1e-9, "a measured vertex is {corner_max} off the bunny");
    // (distance, per-point bound, longest edge) per triangle centroid and edge midpoint.
    let sc = &scanner;
    let per: Vec<(f64, f64, f64)> = tris
        .par_iter()
        .flat_map_iter(|t| {
            let [a, b, c] = t.map(|k| world[k]);
            let longest = dist(a, b).max(dist(b, c)).max(dist(c, a));
            let mid = |p: [f64; 3], q: [f64; 3], w: f64| [0, 1, 2].map(|i| p[i] * w + q[i] * (1.0 - w));
            let g = [0, 1, 2].map(|i| (a[i] + b[i] + c[i]) / 3.0);
            [g, mid(a, b, 0.5), mid(a, c, 0.5)].into_iter().map(move |p| {
                let near = dist(p, a).min(dist(p, b)).min(dist(p, c));
                (sc.distance_to_surface(p), near + corner_max + 1e-12, longest)
            })
        })
        .collect();
    let hmax = per.iter().map(|x| x.0).fold(0.0, f64::max);
    let hmean = per.iter().map(|x| x.0).sum::<f64>() / per.len() as f64;
    let bound = per.iter().map(|x| x.2).fold(0.0, f64::max);
    let mut longest: Vec<f64> = per.iter().map(|x| x.2).collect();
    longest.sort_by(f64::total_cmp);
    let median_edge = longest[longest.len() / 2];
    let mut ds: Vec<f64> = per.iter().map(|x| x.0).collect();
    ds.sort_by(f64::total_cmp);
    let (p99, p999) = (ds[ds.len() * 99 / 100], ds[ds.len() * 999 / 1000]);
    let over = per.iter().filter(|x| x.0 > x.1).count();
    assert_eq!(over, 0, "{over} points farther from the bunny than from their nearest corner");
    assert!(hmax <= bound, "Hausdorff {hmax} > bound {bound}");
    println!(
        "bunny {rows}x{cols}: index {t_index:.3} s, scan {t_scan:.3} s ({} hits, {} voids filled); solid {:?}, volume {:.6e} m³; \
         measured sheet {} triangles, {} points; one-sided Hausdorff max {hmax:.3e} m, mean {hmean:.3e} m, p99 {p99:.3e} m, p99.9 {p999:.3e} m; \
         bound (max longest edge) {bound:.3e} m, median longest edge {median_edge:.3e} m; corners off the mesh ≤ {corner_max:.1e} m",
        v.stats.hits,
        rec.voids.filled,
        rec.report.condition,
        rec.report.volume,
        tris.len(),
        per.len()
    );
}

#[test]
fn cli_scan_writes_npy_and_sidecars_that_reconstruct_reads() {
    let d = std::env::temp_dir().join(format!("orgmesh-scanner-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let mesh_path = d.join("frustum.stl");
    let mesh = frustum(8, 30.0, 20.0, 0.0, 40.0);
    orgmesh::io::write_mesh(&mesh_path, &mesh.triangulated(), orgmesh::io::MeshFormat::Stl, &Default::default()).unwrap();
    let bin = env!("CARGO_BIN_EXE_orgmesh");
    let scan = d.join("s.npy");
    let args = ["--axis", "0,0,0,0,0,1", "--rows", "20", "--cols", "64", "--noise", "0.1", "--dropouts", "0.05", "--seed", "3"];
    let out = std::process::Command::new(bin).arg("scan").arg(&mesh_path).args(args).arg("-o").arg(&scan).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(d.join("s.json").is_file() && d.join("s.frame.json").is_file());
    let read = orgmesh::io::scan_file::read_scan(&scan, None, &Default::default()).unwrap();
    let noise = NoiseOptions { sigma: 0.1, dropout_prob: 0.05, seed: 3, ..Default::default() };
    // The STL holds f32 coordinates: scan what the CLI read.
    let lib = scan_mesh(&read_mesh(&mesh_path).unwrap(), &ScanOptions { noise, ..opts(20, 64) }).unwrap();
    assert_eq!(read.meta, lib.scan.meta);
    let same = read.radii().iter().zip(lib.scan.radii()).all(|(a, b)| a.to_bits() == b.to_bits());
    assert!(same, "the NPY differs from the library's scan");
    let stl = d.join("r.stl");
    let out = std::process::Command::new(bin).arg("reconstruct").arg(&scan).arg("-o").arg(&stl).output().unwrap();
    assert!(out.status.success() && stl.is_file(), "{}", String::from_utf8_lossy(&out.stderr));
    let bad = std::process::Command::new(bin).arg("scan").arg(&mesh_path).args(["--rows", "4", "--cols", "8", "-o"]).arg(d.join("s.txt")).output().unwrap();
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains(".npy"));
    let _ = std::fs::remove_dir_all(&d);
}
