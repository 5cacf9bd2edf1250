//! `orgmesh check` on meshes that pass every edge and vertex test but are not solids, and on
//! files without faces (issue 13: hardening). Exit codes: 0 valid solid, 3 not, 2 unreadable.

mod common;
use common::*;
use std::path::Path;

/// OBJ text of axis-aligned boxes `(origin, size)`, outward quads, each with its own vertices.
fn boxes_obj(parts: &[([f64; 3], f64)]) -> String {
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let mut v = String::new();
    let mut f = String::new();
    for (n, (o, s)) in parts.iter().enumerate() {
        for k in 0..8 {
            v += &format!("v {} {} {}\n", o[0] + s * (k & 1) as f64, o[1] + s * ((k >> 1) & 1) as f64, o[2] + s * ((k >> 2) & 1) as f64);
        }
        for q in quads {
            let idx: Vec<String> = q.iter().map(|k| (k + 1 + 8 * n).to_string()).collect();
            f += &format!("f {}\n", idx.join(" "));
        }
    }
    v + &f
}

fn write(dir: &Path, name: &str, text: &str) {
    std::fs::write(dir.join(name), text).unwrap();
}

#[test]
fn overlapping_cubes_are_not_a_solid() {
    let d = tmpdir("hostile-check-overlap");
    // The case: volume 2, true volume 1.875.
    write(&d, "two.obj", &boxes_obj(&[([0.0; 3], 1.0), ([0.5, 0.5, 0.5], 1.0)]));
    let o = Case::new("check-overlapping-cubes", &d, &["check", "two.obj"], 3).says(&["not a solid (outward)", "self-intersections", "volume counts overlaps twice"]).check();
    assert!(o.stdout.contains("Outward") && o.stdout.contains("volume 2"), "{}", o.stdout);
    let o = Case::new("check-overlapping-cubes-json", &d, &["check", "two.obj", "--json"], 3).says(&["self-intersections"]).check();
    let r: serde_json::Value = serde_json::from_str(&o.stdout).unwrap();
    assert_eq!((r["condition"].as_str(), r["solid"].as_bool()), (Some("outward"), Some(false)));
    assert!(r["self_intersections"].as_u64().unwrap() > 0, "{r}");
    assert!(r["first_self_intersection"].is_array(), "{r}");
}

#[test]
fn a_vertex_pushed_through_the_opposite_face_is_not_a_solid() {
    let d = tmpdir("hostile-check-pushed");
    let text = boxes_obj(&[([0.0; 3], 1.0)]).replace("v 1 1 1\n", "v 0.4 0.3 -0.5\n");
    write(&d, "pushed.obj", &text);
    Case::new("check-vertex-pushed-through", &d, &["check", "pushed.obj"], 3).says(&["self-intersections"]).check();
}

#[test]
fn touching_cubes_are_not_a_solid() {
    let d = tmpdir("hostile-check-touching");
    write(&d, "touch.obj", &boxes_obj(&[([0.0; 3], 1.0), ([1.0, 0.5, 0.0], 1.0)]));
    Case::new("check-touching-cubes", &d, &["check", "touch.obj"], 3).says(&["self-intersections"]).check();
}

#[test]
fn disjoint_and_hollow_solids_are_solids() {
    let d = tmpdir("hostile-check-disjoint");
    write(&d, "apart.obj", &boxes_obj(&[([0.0; 3], 1.0), ([2.0, 0.0, 0.0], 1.0)]));
    let o = Case::new("check-disjoint-cubes", &d, &["check", "apart.obj"], 0).check();
    assert!(o.stdout.contains("2 component(s)") && o.stdout.contains("self-intersecting face pairs: 0"), "{}", o.stdout);
    // A cube with an inward cube inside: a hollow solid (volume 27 − 1).
    let mut hollow = boxes_obj(&[([0.0; 3], 3.0), ([1.0; 3], 1.0)]);
    let lines: Vec<String> = hollow
        .lines()
        .enumerate()
        .map(|(k, l)| if l.starts_with("f ") && k >= 16 + 6 { format!("f {}", l[2..].split(' ').rev().collect::<Vec<_>>().join(" ")) } else { l.to_string() })
        .collect();
    hollow = lines.join("\n") + "\n";
    write(&d, "hollow.obj", &hollow);
    let o = Case::new("check-hollow-cube", &d, &["check", "hollow.obj"], 0).check();
    assert!(o.stdout.contains("volume 26"), "{}", o.stdout);
    // The same inner cube facing outward: volume 28, not a solid.
    write(&d, "nested.obj", &boxes_obj(&[([0.0; 3], 3.0), ([1.0; 3], 1.0)]));
    Case::new("check-nested-outward-cubes", &d, &["check", "nested.obj"], 3).says(&["1 misnested shells"]).check();
}

#[test]
fn zero_area_faces_are_degenerate() {
    let d = tmpdir("hostile-check-zero-area");
    // A cube whose top edge 5–6 (1-based) is split at its midpoint 9 on the side face, closed
    // by the collinear triangle 6 5 9.
    let text = boxes_obj(&[([0.0; 3], 1.0)]).replace("f 1 2 6 5\n", "f 1 2 6 9 5\nf 6 5 9\n").replacen("f ", "v 0.5 0 1\nf ", 1);
    write(&d, "sliver.obj", &text);
    Case::new("check-zero-area-face", &d, &["check", "sliver.obj"], 3).says(&["not a solid (irregular)", "1 degenerate faces (1 zero-area"]).check();
    Case::new("check-bad-zero-area-tolerance", &d, &["check", "sliver.obj", "--zero-area-tolerance=-1"], 1).says(&["--zero-area-tolerance"]).check();
}

#[test]
fn files_without_faces_are_no_faces() {
    let d = tmpdir("hostile-check-no-faces");
    std::fs::write(d.join("empty.obj"), b"").unwrap();
    Case::new("check-empty-file", &d, &["check", "empty.obj"], 2).says(&["empty"]).check();
    write(&d, "comments.obj", "# nothing here\n");
    Case::new("check-obj-without-faces", &d, &["check", "comments.obj"], 3).says(&["no faces"]).check();
    write(&d, "none.stl", "solid none\nendsolid none\n");
    Case::new("check-stl-without-facets", &d, &["check", "none.stl"], 3).says(&["no faces"]).check();
    write(&d, "cloud.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n");
    let o = Case::new("check-vertices-only-ply", &d, &["check", "cloud.ply"], 3).says(&["no faces (an empty mesh or a point cloud: 3 vertices)"]).check();
    assert!(o.stdout.contains("Empty"), "{}", o.stdout);
}

#[test]
fn non_finite_vertices_are_degenerate() {
    let d = tmpdir("hostile-check-nan");
    let text = boxes_obj(&[([0.0; 3], 1.0)]).replacen("v 1 1 0\n", "v nan 1 inf\n", 1);
    write(&d, "nan.obj", &text);
    Case::new("check-non-finite-vertex", &d, &["check", "nan.obj"], 3).says(&["1 vertices not finite"]).check();
}
