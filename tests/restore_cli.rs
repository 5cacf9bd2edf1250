//! `orgmesh fragment` and `reconstruct --shell` end to end: the parts written, their measures
//! against exact volumes, the knife-edge and island cases, and the refusals.

mod common;

use common::{tmpdir, Case};
use orgmesh::io::{read_mesh_with, ReadLimits};
use orgmesh::{analyze, PolyMesh};
use std::path::Path;

/// Writes a text scan (rows × cols radii from `r(i, j)`) with its sidecar.
fn write_scan(d: &Path, name: &str, rows: usize, cols: usize, sidecar: &str, r: impl Fn(usize, usize) -> f64) {
    let mut text = String::new();
    for i in 0..rows {
        let row: Vec<String> = (0..cols).map(|j| format!("{}", r(i, j))).collect();
        text.push_str(&row.join(" "));
        text.push('\n');
    }
    std::fs::write(d.join(format!("{name}.txt")), text).unwrap();
    std::fs::write(d.join(format!("{name}.json")), sidecar).unwrap();
}

fn mesh(p: &Path) -> PolyMesh {
    read_mesh_with(p, &ReadLimits::default()).unwrap()
}

fn report(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// Polygonal frustum volume of a full-turn surface of revolution on `n` columns.
fn revolution_volume(r: &[f64], n: usize, dz: f64) -> f64 {
    let area = |x: f64| 0.5 * n as f64 * x * x * (2.0 * std::f64::consts::PI / n as f64).sin();
    r.windows(2).map(|w| dz / 3.0 * (area(w[0]) + area(w[1]) + (area(w[0]) * area(w[1])).sqrt())).sum()
}

const SIDE: &str = r#"{"z_step": 1.5, "units": "mm"}"#;

fn bump(i: usize, j: usize, ci: usize, cj: usize) -> f64 {
    let d2 = (i as f64 - ci as f64).powi(2) + (j as f64 - cj as f64).powi(2);
    (2.5 - d2).max(0.0)
}

#[test]
fn fragment_of_nested_revolutions_matches_the_frusta_in_every_format() {
    let d = tmpdir("fragment-frusta");
    let (rows, cols) = (8, 48);
    let ra: Vec<f64> = (0..rows).map(|i| 10.0 + 0.25 * i as f64).collect();
    let rb: Vec<f64> = (0..rows).map(|i| 12.5 + 0.2 * (i as f64 - 4.0).powi(2)).collect();
    write_scan(&d, "a", rows, cols, SIDE, |i, _| ra[i]);
    write_scan(&d, "b", rows, cols, SIDE, |i, _| rb[i]);
    let exact = revolution_volume(&rb, cols, 1.5) - revolution_volume(&ra, cols, 1.5);
    for (ext, tol) in [("stl", 1e-5), ("ply", 1e-9), ("obj", 1e-9)] {
        let out = format!("f.{ext}");
        let rep = format!("f.{ext}.json");
        Case::new("fragment-frusta", &d, &["fragment", "--original", "a.txt", "--restored", "b.txt", "-o", &out, "--report", &rep], 0).leaves(&[&out, &rep]).check();
        let r = report(&d.join(&rep));
        let v = r["volume"].as_f64().unwrap();
        assert!((v - exact).abs() <= 1e-9 * exact, "reported {v} vs frusta {exact}");
        let m = analyze(&mesh(&d.join(&out)));
        assert!(m.is_solid(), "{ext}: {:?}", m.condition);
        assert!((m.volume - exact).abs() <= tol * exact, "{ext}: file {} vs frusta {exact}", m.volume);
        assert_eq!(r["parts"].as_array().unwrap().len(), 1);
        assert_eq!(r["genus"], 1, "a full-turn band is a torus");
    }
}

#[test]
fn three_islands_are_written_as_three_parts() {
    let d = tmpdir("fragment-islands");
    let (rows, cols) = (14, 40);
    write_scan(&d, "a", rows, cols, SIDE, |_, _| 20.0);
    write_scan(&d, "b", rows, cols, SIDE, |i, j| 20.0 + bump(i, j, 3, 5) + 0.5 * bump(i, j, 9, 17) + bump(i, j, 6, 31));
    Case::new("fragment-islands-split", &d, &["fragment", "--original", "a.txt", "--restored", "b.txt", "-o", "part.ply", "--split", "--report", "r.json"], 0)
        .leaves(&["part-1.ply", "part-2.ply", "part-3.ply", "r.json"])
        .leaves_none(&["part.ply", "part-4.ply"])
        .check();
    let r = report(&d.join("r.json"));
    let parts = r["parts"].as_array().unwrap();
    assert_eq!(parts.len(), 3);
    let mut sum = 0.0;
    for (k, p) in parts.iter().enumerate() {
        let m = analyze(&mesh(&d.join(format!("part-{}.ply", k + 1))));
        assert!(m.is_solid() && m.components == 1, "part {}: {:?}", k + 1, m.condition);
        let v = p["volume"].as_f64().unwrap();
        assert!((m.volume - v).abs() <= 1e-9 * v, "part {}: file {} vs report {v}", k + 1, m.volume);
        assert!(p["thickness_max"].as_f64().unwrap() > 0.5 && p["thickness_min"].as_f64().unwrap() > 0.0);
        assert_eq!(p["file"], format!("part-{}.ply", k + 1));
        sum += v;
    }
    // Largest first, and together the whole fragment.
    assert!(parts[0]["volume"].as_f64() >= parts[1]["volume"].as_f64() && parts[1]["volume"].as_f64() >= parts[2]["volume"].as_f64());
    let total = r["volume"].as_f64().unwrap();
    assert!((sum - total).abs() <= 1e-9 * total);
    // One 3MF with an object per part, in millimetres.
    Case::new("fragment-islands-3mf", &d, &["fragment", "--original", "a.txt", "--restored", "b.txt", "-o", "parts.3mf"], 0).leaves(&["parts.3mf"]).check();
    let model = orgmesh::io::threemf::read_3mf_bytes(&std::fs::read(d.join("parts.3mf")).unwrap(), &ReadLimits::default()).unwrap();
    assert_eq!(model.unit, orgmesh::io::Unit::Millimeter);
    assert_eq!(model.parts.len(), 3);
    for (k, part) in model.parts.iter().enumerate() {
        let m = analyze(part);
        let v = parts[k]["volume"].as_f64().unwrap();
        assert!(m.is_solid() && (m.volume - v).abs() <= 1e-9 * v, "3MF object {}: {:?} {} vs {v}", k + 1, m.condition, m.volume);
    }
}

/// A `(rows, cols, 3)` uint8 NPY colour image, as the library writes one.
fn write_rgb(path: &Path, rows: usize, cols: usize, c: impl Fn(usize, usize) -> [u8; 3]) {
    let rgb: Vec<[u8; 3]> = (0..rows * cols).map(|k| c(k / cols, k % cols)).collect();
    orgmesh::io::depth::write_npy_rgb(path, rows, cols, &rgb).unwrap();
}

#[test]
fn a_fragment_takes_the_restored_scans_colour() {
    let d = tmpdir("fragment-colour");
    let (rows, cols) = (14, 40);
    let side = |rgb: &str| format!(r#"{{"z_step": 1.5, "units": "mm", "rgb": "{rgb}"}}"#);
    let paint = |_: usize, j: usize| [(6 * j) as u8, 200, 40];
    write_scan(&d, "a", rows, cols, &side("a.rgb.npy"), |_, _| 20.0);
    write_rgb(&d.join("a.rgb.npy"), rows, cols, |_, _| [90, 90, 90]);
    write_scan(&d, "b", rows, cols, &side("b.rgb.npy"), |i, j| 20.0 + bump(i, j, 3, 5) + bump(i, j, 9, 25));
    write_rgb(&d.join("b.rgb.npy"), rows, cols, paint);
    Case::new("fragment-colour-3mf", &d, &["fragment", "--original", "a.txt", "--restored", "b.txt", "-o", "parts.3mf", "--report", "r.json"], 0).leaves(&["parts.3mf"]).check();
    assert_eq!(report(&d.join("r.json"))["colored"], true);
    let model = orgmesh::io::threemf::read_3mf_bytes(&std::fs::read(d.join("parts.3mf")).unwrap(), &ReadLimits::default()).unwrap();
    assert_eq!(model.parts.len(), 2);
    // Every vertex carries the restored scan's colour of its sample (or the axis row's mean).
    let frame_col = |p: [f64; 3]| {
        let t = p[1].atan2(p[0]).rem_euclid(std::f64::consts::TAU);
        ((t / std::f64::consts::TAU * cols as f64).round() as usize) % cols
    };
    for part in &model.parts {
        let c = part.colors.as_ref().expect("a coloured 3MF object");
        for (p, c) in part.positions.iter().zip(c) {
            if p[0].hypot(p[1]) > 1.0 {
                assert_eq!(*c, paint(0, frame_col(*p)), "vertex at {p:?}");
            }
        }
    }
    // PLY keeps it too; STL has no colour.
    Case::new("fragment-colour-ply", &d, &["fragment", "--original", "a.txt", "--restored", "b.txt", "-o", "part.ply"], 0).leaves(&["part.ply"]).check();
    assert!(mesh(&d.join("part.ply")).colors.is_some());
    // An uncoloured restored scan takes the original's colour.
    write_scan(&d, "c", rows, cols, SIDE, |i, j| 20.0 + bump(i, j, 3, 5));
    Case::new("fragment-colour-original", &d, &["fragment", "--original", "a.txt", "--restored", "c.txt", "-o", "c.ply"], 0).leaves(&["c.ply"]).check();
    let m = mesh(&d.join("c.ply"));
    assert!(m.colors.as_ref().is_some_and(|c| c.iter().all(|&c| c == [90, 90, 90])));
}

#[test]
fn a_restored_surface_tangent_along_a_row_gives_two_manifold_parts() {
    let d = tmpdir("fragment-knife");
    let (rows, cols) = (9, 36);
    write_scan(&d, "a", rows, cols, SIDE, |_, _| 15.0);
    // Tangent to the original along the whole of row 4.
    write_scan(&d, "b", rows, cols, SIDE, |i, _| 15.0 + 0.3 * (i as f64 - 4.0).powi(2));
    // In one file the two parts share the knife row's positions: the run says so, because
    // readers that weld by position (every STL reader) see one non-manifold solid there.
    Case::new("fragment-knife-edge", &d, &["fragment", "--original", "a.txt", "--restored", "b.txt", "-o", "k.ply", "--report", "k.json"], 0).says(&["touch", "--split"]).check();
    let r = report(&d.join("k.json"));
    assert_eq!(r["components"], 2);
    assert_eq!(r["condition"], "solid");
    // Unwelded (PLY keeps vertex indices) the file is two solids meeting along the row.
    let m = analyze(&mesh(&d.join("k.ply")));
    assert!(m.is_solid(), "{:?}: {} non-manifold, {} pinched", m.condition, m.non_manifold_edges, m.pinched_vertices);
    assert_eq!(m.components, 2);
    assert_eq!(m.degenerate_faces, 0, "no sliver faces at the knife edge");
    Case::new("fragment-knife-edge-split", &d, &["fragment", "--original", "a.txt", "--restored", "b.txt", "-o", "k.obj", "--split"], 0).leaves(&["k-1.obj", "k-2.obj"]).leaves_none(&["k-3.obj"]).check();
    for k in 1..=2 {
        let p = analyze(&mesh(&d.join(format!("k-{k}.obj"))));
        assert!(p.is_solid() && p.components == 1);
    }
}

#[test]
fn clearance_takes_about_its_contact_area_times_the_gap() {
    let d = tmpdir("fragment-clearance");
    let (rows, cols) = (30, 90);
    write_scan(&d, "a", rows, cols, SIDE, |i, j| 30.0 + 2.0 * ((j as f64) * 0.07).sin() + 0.05 * i as f64);
    write_scan(&d, "b", rows, cols, SIDE, |i, j| {
        let base = 30.0 + 2.0 * ((j as f64) * 0.07).sin() + 0.05 * i as f64;
        let d2 = ((i as f64 - 15.0) / 8.0).powi(2) + ((j as f64 - 45.0) / 20.0).powi(2);
        base + 6.0 * (1.0 - d2).max(0.0).powi(2)
    });
    Case::new("fragment-no-clearance", &d, &["fragment", "--original", "a.txt", "--restored", "b.txt", "-o", "f0.ply", "--report", "f0.json"], 0).check();
    Case::new("fragment-clearance", &d, &["fragment", "--original", "a.txt", "--restored", "b.txt", "-o", "f1.ply", "--clearance", "0.1", "--report", "f1.json"], 0).check();
    let (r0, r1) = (report(&d.join("f0.json")), report(&d.join("f1.json")));
    let drop = r0["volume"].as_f64().unwrap() - r1["volume"].as_f64().unwrap();
    let expect = r0["contact_area"].as_f64().unwrap() * 0.1;
    assert!(drop > 0.75 * expect && drop < 1.05 * expect, "volume drop {drop} vs contact area × 0.1 = {expect}");
    assert!(analyze(&mesh(&d.join("f1.ply"))).is_solid());
}

#[test]
fn fragment_refuses_what_it_cannot_make() {
    let d = tmpdir("fragment-refusals");
    write_scan(&d, "a", 6, 20, SIDE, |_, _| 10.0);
    write_scan(&d, "lower", 6, 20, SIDE, |_, _| 9.0);
    write_scan(&d, "inch", 6, 20, r#"{"z_step": 1.5, "units": "inch"}"#, |_, _| 11.0);
    Case::new("fragment-adds-nothing", &d, &["fragment", "--original", "a.txt", "--restored", "lower.txt", "-o", "n.stl"], 1).says(&["adds nothing"]).leaves_none(&["n.stl"]).check();
    Case::new("fragment-units-differ", &d, &["fragment", "--original", "a.txt", "--restored", "inch.txt", "-o", "u.stl"], 1).says(&["mm", "inch"]).leaves_none(&["u.stl"]).check();
    Case::new("fragment-output-is-input", &d, &["fragment", "--original", "a.txt", "--restored", "inch.txt", "-o", "a.txt"], 1).says(&["a.txt"]).check();
    Case::new("fragment-negative-clearance", &d, &["fragment", "--original", "a.txt", "--restored", "lower.txt", "-o", "c.stl", "--clearance", "-1"], 1).says(&["clearance"]).leaves_none(&["c.stl"]).check();
    Case::new("fragment-unknown-format", &d, &["fragment", "--original", "a.txt", "--restored", "lower.txt", "-o", "x.xyz"], 1).says(&["x.xyz"]).check();
}

#[test]
fn a_restored_scan_on_a_finer_grid_is_resampled_onto_the_original() {
    let d = tmpdir("fragment-resample");
    let (rows, cols) = (10, 36);
    let side_fine = r#"{"z_step": 0.75, "units": "mm"}"#;
    write_scan(&d, "a", rows, cols, SIDE, |_, _| 20.0);
    // The same bump sampled twice as finely in both directions.
    let b = |i: f64, j: f64| 20.0 + 3.0 * (1.0 - ((i - 4.5) / 3.0).powi(2) - ((j - 18.0) / 6.0).powi(2)).max(0.0);
    write_scan(&d, "coarse", rows, cols, SIDE, |i, j| b(i as f64, j as f64));
    write_scan(&d, "fine", 2 * rows - 1, 2 * cols, side_fine, |i, j| b(i as f64 / 2.0, j as f64 / 2.0));
    Case::new("fragment-same-grid", &d, &["fragment", "--original", "a.txt", "--restored", "coarse.txt", "-o", "c.ply", "--report", "c.json"], 0).check();
    Case::new("fragment-resampled", &d, &["fragment", "--original", "a.txt", "--restored", "fine.txt", "-o", "f.ply", "--report", "f.json"], 0).says(&["resampled"]).check();
    let (vc, vf) = (report(&d.join("c.json"))["volume"].as_f64().unwrap(), report(&d.join("f.json"))["volume"].as_f64().unwrap());
    assert!((vc - vf).abs() <= 0.02 * vc, "same bump, same grid after resampling: {vc} vs {vf}");
    assert_eq!(report(&d.join("f.json"))["resampled"], true);
}

#[test]
fn reconstruct_shell_is_the_solid_minus_its_core() {
    let d = tmpdir("reconstruct-shell");
    let (rows, cols) = (8, 40);
    let r: Vec<f64> = (0..rows).map(|i| 8.0 + 0.5 * i as f64).collect();
    write_scan(&d, "s", rows, cols, SIDE, |i, _| r[i]);
    Case::new("reconstruct-shell", &d, &["reconstruct", "s.txt", "--shell", "2", "-o", "shell.stl", "--report", "shell.json"], 0).check();
    let core: Vec<f64> = r.iter().map(|x| x - 2.0).collect();
    let exact = revolution_volume(&r, cols, 1.5) - revolution_volume(&core, cols, 1.5);
    let v = report(&d.join("shell.json"))["volume"].as_f64().unwrap();
    assert!((v - exact).abs() <= 1e-9 * exact, "shell {v} vs {exact}");
    let m = analyze(&mesh(&d.join("shell.stl")));
    assert!(m.is_solid());
    assert!((m.volume - exact).abs() <= 1e-5 * exact);
    Case::new("reconstruct-shell-zero", &d, &["reconstruct", "s.txt", "--shell", "0", "-o", "z.stl"], 1).says(&["shell thickness"]).leaves_none(&["z.stl"]).check();
}

#[test]
fn a_scene_fragment_is_the_same_band_as_its_object_twin() {
    // Scene mode: material lies beyond the measured surface, so a restoration moves the
    // surface toward the axis. Both scans end at the original's cut-off cylinder.
    let d = tmpdir("fragment-scene");
    let (rows, cols) = (12, 40);
    write_scan(&d, "flat", rows, cols, SIDE, |_, _| 20.0);
    write_scan(&d, "dent", rows, cols, SIDE, |i, j| 20.0 - 2.0 * bump(i, j, 6, 20));
    Case::new("fragment-scene", &d, &["fragment", "--mode", "scene", "--original", "flat.txt", "--restored", "dent.txt", "-o", "s.ply", "--report", "s.json"], 0).check();
    Case::new("fragment-object-twin", &d, &["fragment", "--original", "dent.txt", "--restored", "flat.txt", "-o", "o.ply", "--report", "o.json"], 0).check();
    let (vs, vo) = (report(&d.join("s.json"))["volume"].as_f64().unwrap(), report(&d.join("o.json"))["volume"].as_f64().unwrap());
    assert!(vs > 0.0 && (vs - vo).abs() <= 1e-9 * vo, "scene fragment {vs} vs object twin {vo}");
    // The scene fragment touches the original on its measured (inner) sheet, at radius 20:
    // not on the cut-off cylinder.
    let contact = report(&d.join("s.json"))["contact_area"].as_f64().unwrap();
    assert!(contact > 0.0, "scene contact area {contact}");
    assert!(analyze(&mesh(&d.join("s.ply"))).is_solid());
}
