//! Renders, pictures and comparisons judged by their pixels and figures: a sphere seen
//! head-on against the analytic disc, hexagon edges counted on a hex-kind wireframe, a scan
//! compared with itself after one sample moved, closest points against a brute-force search
//! (and, with `ORGMESH_COMPARE_DIR` set, dumped for verify/check_compare.py and trimesh), and
//! the CLI's refusals.

use orgmesh::io::{write_npy, Matrix};
use orgmesh::mesh::{FaceTag, PolyList, PolyMesh};
use orgmesh::render::compare::{compare_meshes, compare_on_grid, CompareOptions};
use orgmesh::render::picture::{range_picture, PictureOptions, StatusColors};
use orgmesh::render::{render, Image, Projection, RenderOptions, View};
use orgmesh::{reconstruct, synth, MeshKind, ReconstructOptions, Scan};
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A UV sphere of radius `r` about the origin: `rows` latitude bands (triangles at the poles,
/// quads between), `cols` longitudes, outward faces.
fn uv_sphere(r: f64, rows: usize, cols: usize) -> PolyMesh {
    let mut positions = vec![[0.0, 0.0, -r]];
    for i in 1..rows {
        let phi = std::f64::consts::PI * (i as f64 / rows as f64) - std::f64::consts::FRAC_PI_2;
        for j in 0..cols {
            let t = 2.0 * std::f64::consts::PI * j as f64 / cols as f64;
            positions.push([r * phi.cos() * t.cos(), r * phi.cos() * t.sin(), r * phi.sin()]);
        }
    }
    positions.push([0.0, 0.0, r]);
    let top = (positions.len() - 1) as u32;
    let v = |i: usize, j: usize| (1 + (i - 1) * cols + j % cols) as u32;
    let mut faces = PolyList::new();
    for j in 0..cols {
        faces.push(&[0, v(1, j + 1), v(1, j)]);
        faces.push(&[top, v(rows - 1, j), v(rows - 1, j + 1)]);
    }
    for i in 1..rows - 1 {
        for j in 0..cols {
            faces.push(&[v(i, j), v(i, j + 1), v(i + 1, j + 1), v(i + 1, j)]);
        }
    }
    let tags = vec![FaceTag::Unknown; faces.len()];
    PolyMesh { positions, colors: None, faces, tags }
}

fn luminance(c: [u8; 3]) -> u32 {
    u32::from(c[0]) + u32::from(c[1]) + u32::from(c[2])
}

/// The disc a sphere of radius `r` at the origin projects to, centred on the picture: its
/// radius in pixels.
fn disc_radius(cam: &orgmesh::render::Camera, r: f64) -> f64 {
    match cam.projection {
        Projection::Perspective { .. } => {
            let d = cam.eye.iter().map(|x| x * x).sum::<f64>().sqrt();
            cam.scale * r / (d * d - r * r).sqrt()
        }
        Projection::Orthographic => cam.scale * r,
    }
}

fn check_sphere(projection: Projection, supersample: u32) -> (f64, f64) {
    let r = 10.0;
    let mesh = uv_sphere(r, 256, 512);
    let opts = RenderOptions { width: 400, height: 400, projection, supersample, ..RenderOptions::default() };
    let out = render(&mesh, &View::Front, &opts).unwrap();
    let img = &out.image;
    let rho = disc_radius(&out.camera, r);
    let disc = std::f64::consts::PI * rho * rho;
    let counted = img.pixels.iter().filter(|&&c| c != opts.background).count() as f64;
    let area_err = (out.stats.covered_pixels - disc).abs() / disc;
    assert!(area_err < 0.01, "{projection:?}: silhouette {} px² against the disc's {disc} ({area_err:.2e})", out.stats.covered_pixels);
    if supersample == 1 {
        assert_eq!(counted, out.stats.covered_pixels, "every covered pixel differs from the background");
    }
    // Background untouched beyond the disc (one pixel of antialiasing allowed).
    let (cx, cy) = (f64::from(img.width) / 2.0, f64::from(img.height) / 2.0);
    let dist = |x: u32, y: u32| ((f64::from(x) + 0.5 - cx).powi(2) + (f64::from(y) + 0.5 - cy).powi(2)).sqrt();
    for y in 0..img.height {
        for x in 0..img.width {
            if dist(x, y) > rho + 1.5 {
                assert_eq!(img.get(x, y), opts.background, "{projection:?}: pixel ({x}, {y}) outside the disc was drawn");
            }
        }
    }
    // The brightest pixels are at the centre (the head light meets the normal there).
    let max = img.pixels.iter().map(|&c| luminance(c)).max().unwrap();
    let centre_max = (0..2).flat_map(|dy| (0..2).map(move |dx| (img.width / 2 - 1 + dx, img.height / 2 - 1 + dy))).map(|(x, y)| luminance(img.get(x, y))).max().unwrap();
    assert_eq!(centre_max, max, "{projection:?}: the centre is not the brightest");
    let far = (0..img.height).flat_map(|y| (0..img.width).map(move |x| (x, y))).filter(|&(x, y)| luminance(img.get(x, y)) == max).map(|(x, y)| dist(x, y)).fold(0.0f64, f64::max);
    assert!(far < 0.06 * rho, "{projection:?}: a pixel as bright as the centre lies {far} px from it (disc radius {rho})");
    (area_err, far / rho)
}

#[test]
fn a_sphere_seen_head_on_fills_its_analytic_disc_brightest_at_the_centre() {
    for (p, s) in [(Projection::Perspective { fov_deg: 30.0 }, 1), (Projection::Perspective { fov_deg: 30.0 }, 2), (Projection::Orthographic, 1), (Projection::Orthographic, 2)] {
        let (err, far) = check_sphere(p, s);
        eprintln!("sphere {p:?} supersample {s}: silhouette area error {err:.3e}, brightest pixels within {far:.3} disc radii of the centre");
    }
}

/// A cylinder of radius 20 reconstructed with hexagons.
fn hex_cylinder() -> orgmesh::Reconstruction {
    let scan = synth::sample(9, 24, 0.0, 40.0, None, |_, _| 20.0);
    reconstruct(&scan, &ReconstructOptions { kind: MeshKind::Hex, ..ReconstructOptions::default() }).unwrap()
}

fn edge_near(img: &Image, x: f64, y: f64, edge: [u8; 3]) -> bool {
    let (px, py) = (x.floor() as i64, y.floor() as i64);
    (-1..=1).any(|dy| (-1..=1).any(|dx| {
        let (qx, qy) = (px + dx, py + dy);
        qx >= 0 && qy >= 0 && qx < i64::from(img.width) && qy < i64::from(img.height) && img.get(qx as u32, qy as u32) == edge
    }))
}

#[test]
fn a_hex_wireframe_draws_six_edges_per_hexagon_and_no_fan_diagonals() {
    let rec = hex_cylinder();
    let mesh = &rec.mesh;
    let opts = RenderOptions { width: 512, height: 512, supersample: 1, wireframe: true, ..RenderOptions::default() };
    let out = render(mesh, &View::Front, &opts).unwrap();
    // The distinct polygon edges, counted here independently, and the triangulation's.
    let pairs = |m: &PolyMesh| -> HashSet<(u32, u32)> { m.faces.iter().flat_map(|f| (0..f.len()).map(move |k| (f[k].min(f[(k + 1) % f.len()]), f[k].max(f[(k + 1) % f.len()])))).collect() };
    let polygon_edges = pairs(mesh);
    let triangle_edges = pairs(&mesh.triangulated());
    assert_eq!(out.stats.edges, polygon_edges.len());
    assert!(triangle_edges.len() > polygon_edges.len() + 100, "the hexagons' fans add edges: {} vs {}", triangle_edges.len(), polygon_edges.len());
    let cam = out.camera;
    let to_eye = cam.forward.map(|x| -x);
    let (mut hexagons, mut sides, mut diagonals_clear) = (0, 0, 0);
    for (k, f) in mesh.faces.iter().enumerate() {
        let FaceTag::Centred(c) = mesh.tags[k] else { continue };
        assert_eq!(f.len(), 6);
        let p: Vec<[f64; 3]> = f.iter().map(|&v| mesh.positions[v as usize]).collect();
        let centre = mesh.positions[c as usize];
        // Facing the camera squarely and away from the picture's border.
        let n = [centre[0], centre[1], 0.0];
        let nn = (n[0] * n[0] + n[1] * n[1]).sqrt();
        if (n[0] * to_eye[0] + n[1] * to_eye[1]) / nn < 0.95 {
            continue;
        }
        hexagons += 1;
        let s: Vec<[f64; 3]> = p.iter().map(|&q| cam.project(q)).collect();
        for j in 0..6 {
            let (a, b) = (s[j], s[(j + 1) % 6]);
            if edge_near(&out.image, 0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), opts.edge_color) {
                sides += 1;
            }
        }
        // The fan's spokes (centre to each corner), half-way, and the centre itself: no edge.
        let sc = cam.project(centre);
        let clear = (0..6).all(|j| !edge_near(&out.image, 0.5 * (sc[0] + s[j][0]), 0.5 * (sc[1] + s[j][1]), opts.edge_color)) && !edge_near(&out.image, sc[0], sc[1], opts.edge_color);
        diagonals_clear += usize::from(clear);
    }
    eprintln!("hex wireframe: {hexagons} hexagons facing the camera, {sides} of their {} sides drawn, {diagonals_clear} with no spoke drawn; {} polygon edges ({} drawn) against {} triangle edges", 6 * hexagons, out.stats.edges, out.stats.edges_drawn, triangle_edges.len());
    assert!(hexagons >= 6, "too few hexagons face the camera: {hexagons}");
    assert_eq!(sides, 6 * hexagons, "every side of every facing hexagon is drawn");
    assert_eq!(diagonals_clear, hexagons, "no fan diagonal is drawn");
    assert!(out.stats.edges_drawn < out.stats.edges, "hidden edges (the back of the cylinder) are not drawn");
}

fn vase(rows: usize, cols: usize) -> Scan {
    synth::sample(rows, cols, 0.0, 60.0, None, |t, z| synth::vase_radius(20.0, 6.0, 60.0, 0.1, 5.0, t, z))
}

fn with_moved(scan: &Scan, k: usize, d: f64) -> Scan {
    let mut r = scan.radii().to_vec();
    r[k] += d;
    Scan::new(scan.rows(), scan.cols(), r, scan.meta.clone()).unwrap()
}

#[test]
fn a_scan_against_itself_with_one_sample_moved_differs_there_only() {
    let a = vase(64, 128);
    let (i, j, d) = (20, 37, 0.75);
    let b = with_moved(&a, i * 128 + j, d);
    let c = compare_on_grid(&a, &b, &CompareOptions::default()).unwrap();
    let exact = b.radii()[i * 128 + j] - a.radii()[i * 128 + j];
    assert!((exact - d).abs() < 1e-12);
    assert_eq!(c.stats.max, exact);
    assert_eq!(c.stats.max_abs, exact);
    assert_eq!(c.at, Some((i, j)));
    assert_eq!(c.nonzero, 1);
    assert_eq!(c.excluded, 0);
    assert!(c.diff.iter().enumerate().all(|(k, &x)| if k == i * 128 + j { x == exact } else { x == 0.0 }));
    assert_eq!(c.stats.min, 0.0);
    assert!((c.stats.mean - exact / (64.0 * 128.0)).abs() < 1e-15);
    // Another grid is refused with the difference named.
    let other = vase(64, 120);
    assert!(compare_on_grid(&a, &other, &CompareOptions::default()).unwrap_err().to_string().contains("64×128 and 64×120"));
}

/// The closest point of triangle `abc` to `p` (Ericson, Real-Time Collision Detection 5.1.5).
fn closest_on_triangle(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let sub = |u: [f64; 3], v: [f64; 3]| [u[0] - v[0], u[1] - v[1], u[2] - v[2]];
    let dot = |u: [f64; 3], v: [f64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    let at = |u: [f64; 3], v: [f64; 3], t: f64| [u[0] + t * v[0], u[1] + t * v[1], u[2] + t * v[2]];
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let (d3, d4) = (dot(ab, bp), dot(ac, bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return at(a, ab, d1 / (d1 - d3));
    }
    let cp = sub(p, c);
    let (d5, d6) = (dot(ab, cp), dot(ac, cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return at(a, ac, d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return at(b, sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    [a[0] + ab[0] * v + ac[0] * w, a[1] + ab[1] * v + ac[1] * w, a[2] + ab[2] * v + ac[2] * w]
}

fn brute_distance(p: [f64; 3], m: &PolyMesh) -> f64 {
    m.faces
        .iter()
        .map(|f| {
            let q = closest_on_triangle(p, m.positions[f[0] as usize], m.positions[f[1] as usize], m.positions[f[2] as usize]);
            ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

fn triangles_json(m: &PolyMesh) -> serde_json::Value {
    let t = m.triangulated();
    serde_json::json!({ "vertices": m.positions, "triangles": t.faces.iter().map(|f| f.to_vec()).collect::<Vec<_>>() })
}

#[test]
fn closest_points_agree_with_a_brute_force_search_both_ways() {
    // Two reconstructions of one vase on different grids, the second 0.3 larger and shifted.
    let a = reconstruct(&vase(20, 36), &ReconstructOptions::default()).unwrap().mesh;
    let sb = synth::sample(17, 40, 2.0, 58.0, None, |t, z| 0.3 + synth::vase_radius(20.0, 6.0, 60.0, 0.1, 5.0, t + 0.05, z));
    let b = reconstruct(&sb, &ReconstructOptions::default()).unwrap().mesh;
    let c = compare_meshes(&a, &b).unwrap();
    let (ta, tb) = (a.triangulated(), b.triangulated());
    let mut worst = 0.0f64;
    for (src, tgt, dir) in [(&a, &tb, &c.a_to_b), (&b, &ta, &c.b_to_a)] {
        for (k, p) in src.positions.iter().enumerate() {
            let d = dir.distances[k];
            if d.is_nan() {
                continue;
            }
            let e = brute_distance(*p, tgt);
            worst = worst.max((d - e).abs());
            let q = dir.closest[k];
            let dq = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt();
            assert!((dq - d).abs() < 1e-9);
        }
    }
    eprintln!("closest points: worst |parry − brute force| = {worst:.2e}; A→B max {} RMS {}, B→A max {} RMS {}, Hausdorff {}", c.a_to_b.stats.max, c.a_to_b.stats.rms, c.b_to_a.stats.max, c.b_to_a.stats.rms, c.hausdorff);
    assert!(worst < 1e-9, "parry's closest points differ from the brute-force search by {worst}");
    assert_eq!(c.hausdorff, c.a_to_b.stats.max.max(c.b_to_a.stats.max));
    let self_c = compare_meshes(&a, &a).unwrap();
    assert!(self_c.hausdorff < 1e-9, "a mesh is 0 from itself: {}", self_c.hausdorff);
    if let Some(dir) = std::env::var_os("ORGMESH_COMPARE_DIR").map(PathBuf::from) {
        std::fs::create_dir_all(&dir).unwrap();
        let v = serde_json::json!({
            "a": triangles_json(&a),
            "b": triangles_json(&b),
            "a_to_b": { "distances": c.a_to_b.distances.iter().map(|d| if d.is_finite() { serde_json::json!(d) } else { serde_json::Value::Null }).collect::<Vec<_>>(), "closest": c.a_to_b.closest },
            "b_to_a": { "distances": c.b_to_a.distances.iter().map(|d| if d.is_finite() { serde_json::json!(d) } else { serde_json::Value::Null }).collect::<Vec<_>>(), "closest": c.b_to_a.closest },
            "hausdorff": c.hausdorff,
        });
        std::fs::write(dir.join("vase-pair.json"), serde_json::to_string(&v).unwrap()).unwrap();
    }
}

#[test]
fn a_range_picture_marks_voids_and_carries_a_legend() {
    let mut r = vase(40, 80).radii().to_vec();
    r[5 * 80 + 7] = f64::NAN;
    let meta = vase(40, 80).meta.clone();
    let scan = Scan::new(40, 80, r, meta).unwrap();
    let opts = PictureOptions::default();
    let img = range_picture(&scan, &opts).unwrap();
    // 80 columns at 7 pixels (the smallest scale reaching 512), legend below.
    assert_eq!(img.width, 560);
    assert!(img.height > 280);
    // Row 5 is the sixth from the bottom of the matrix.
    let (x, y) = (7 * 7 + 3, (40 - 1 - 5) * 7 + 3);
    assert_eq!(img.get(x, y), StatusColors::default().void);
    assert_ne!(img.get(x + 7, y), StatusColors::default().void);
}

fn orgmesh(args: &[&str], cwd: &Path) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_orgmesh")).args(args).current_dir(cwd).output().unwrap();
    (o.status.success(), String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

fn write_scan(path: &Path, s: &Scan) {
    write_npy(path, &Matrix { rows: s.rows(), cols: s.cols(), data: s.radii().to_vec() }).unwrap();
}

#[test]
fn the_cli_renders_pictures_compares_and_refuses_bad_sizes_and_views() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let a = vase(32, 64);
    write_scan(&d.join("a.npy"), &a);
    write_scan(&d.join("b.npy"), &with_moved(&a, 10 * 64 + 5, -0.5));
    let (ok, out, err) = orgmesh(&["render", "a.npy", "-o", "a.png", "--view", "front,30,20,top", "--size", "200x150", "--wireframe"], d);
    assert!(ok, "{out}{err}");
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(d.join("a.png")).unwrap()));
    let info = dec.read_info().unwrap();
    assert_eq!((info.info().width, info.info().height), (3 * 200 + 2 * 4, 150));
    let (ok, out, err) = orgmesh(&["picture", "a.npy", "-o", "p.png", "--colormap", "gray"], d);
    assert!(ok, "{out}{err}");
    let (ok, out, err) = orgmesh(&["compare", "a.npy", "b.npy", "--report", "r.json", "-o", "dev.png", "--matrix", "m.png", "--size", "160x160"], d);
    assert!(ok, "{out}{err}");
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("r.json")).unwrap()).unwrap();
    assert_eq!(r["method"], "grid");
    assert_eq!(r["nonzero"], 1);
    assert_eq!(r["at"]["row"], 10);
    assert_eq!(r["at"]["column"], 5);
    assert_eq!(r["difference"]["max_abs"].as_f64().unwrap(), (a.radii()[10 * 64 + 5] - 0.5 - a.radii()[10 * 64 + 5]).abs());
    assert!(d.join("dev.png").is_file() && d.join("m.png").is_file());
    let (ok, out, err) = orgmesh(&["compare", "a.npy", "b.npy", "--method", "closest", "--report", "c.json"], d);
    assert!(ok, "{out}{err}");
    let c: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("c.json")).unwrap()).unwrap();
    assert_eq!(c["method"], "closest_point");
    assert!(c["hausdorff"].as_f64().unwrap() > 0.0 && c["hausdorff"].as_f64().unwrap() <= 0.5 + 1e-9);
    for (args, says) in [
        (vec!["render", "a.npy", "-o", "x.png", "--size", "0x0"], "picture size \"0x0\""),
        (vec!["render", "a.npy", "-o", "x.png", "--size", "100000x100000"], "16384"),
        (vec!["render", "a.npy", "-o", "x.png", "--size", "big"], "WxH"),
        (vec!["render", "a.npy", "-o", "x.png", "--view", "sideways"], "unknown view \"sideways\""),
        (vec!["render", "a.npy", "-o", "x.png", "--view", "10,95"], "elevation"),
        (vec!["render", "a.npy", "-o", "x.png", "--zoom", "0"], "zoom"),
        (vec!["render", "a.npy", "-o", "x.jpg"], "PNG"),
        (vec!["picture", "a.npy", "-o", "x.png", "--colormap", "jet"], "unknown colour map"),
        (vec!["compare", "a.npy", "b.npy", "--matrix", "x.png", "--method", "closest"], "--matrix"),
    ] {
        let (ok, out, err) = orgmesh(&args, d);
        assert!(!ok, "{args:?} succeeded: {out}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!d.join("x.png").exists() && !d.join("x.jpg").exists(), "{args:?} left a file");
    }
}
