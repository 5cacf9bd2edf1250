//! `orgmesh boolean` end to end: results against exact volumes in every output format, an
//! empty result written as a file with no faces, and the refusals (an operand that is not a
//! solid, an unreadable operand, an output that is an input, a format that cannot hold it).

mod common;

use common::{tmpdir, Case};
use orgmesh::io::{read_mesh_with, ReadLimits};
use orgmesh::{analyze, Condition};
use std::path::Path;

/// An OFF cuboid `lo..hi` (outward triangles); `drop` leaves its first triangle out.
fn cuboid(d: &Path, name: &str, lo: [f64; 3], hi: [f64; 3], drop: bool) {
    let p = |k: usize| [if k & 1 == 0 { lo[0] } else { hi[0] }, if k & 2 == 0 { lo[1] } else { hi[1] }, if k & 4 == 0 { lo[2] } else { hi[2] }];
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let mut tris: Vec<[usize; 3]> = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
    if drop {
        tris.remove(0);
    }
    let mut t = format!("OFF\n8 {} 0\n", tris.len());
    for k in 0..8 {
        let q = p(k);
        t.push_str(&format!("{} {} {}\n", q[0], q[1], q[2]));
    }
    for f in &tris {
        t.push_str(&format!("3 {} {} {}\n", f[0], f[1], f[2]));
    }
    std::fs::write(d.join(name), t).unwrap();
}

fn report(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn booleans_of_cuboids_end_to_end() {
    let d = tmpdir("boolean-cli");
    cuboid(&d, "a.off", [0.0; 3], [2.0; 3], false);
    cuboid(&d, "b.off", [1.0, 0.5, 0.5], [3.0, 1.5, 2.5], false);
    // a ∩ b = [1,2] × [0.5,1.5] × [0.5,2]: 1.5; a ∪ b = 8 + 4 − 1.5; a − b = 8 − 1.5.
    for (op, want) in [("union", 10.5), ("intersect", 1.5), ("subtract", 6.5)] {
        for ext in ["stl", "ply", "obj", "off", "3mf"] {
            let (out, rep) = (format!("{op}.{ext}"), format!("{op}.{ext}.json"));
            let name = format!("boolean-{op}-{ext}");
            Case::new(&name, &d, &["boolean", "a.off", "b.off", "--op", op, "-o", &out, "--report", &rep], 0).leaves(&[&out, &rep]).check();
            let m = read_mesh_with(&d.join(&out), &ReadLimits::default()).unwrap();
            let r = analyze(&m);
            assert_eq!(r.condition, Condition::Solid, "{op} {ext}");
            assert!((r.volume - want).abs() < 1e-6, "{op} {ext}: {}", r.volume);
            let j = report(&d.join(&rep));
            assert_eq!(j["op"], op);
            assert!((j["volume"].as_f64().unwrap() - want).abs() < 1e-9, "{op} {ext}: {}", j["volume"]);
            assert_eq!((j["closed"].as_bool(), j["components"].as_u64()), (Some(true), Some(1)));
            assert_eq!(j["operands"][0]["volume"], 8.0);
        }
    }
}

#[test]
fn an_empty_result_is_a_file_with_no_faces() {
    let d = tmpdir("boolean-cli-empty");
    cuboid(&d, "a.off", [0.0; 3], [1.0; 3], false);
    cuboid(&d, "far.off", [5.0; 3], [6.0; 3], false);
    Case::new("boolean-empty-intersection", &d, &["boolean", "a.off", "far.off", "--op", "intersect", "-o", "e.ply", "--report", "e.json"], 0)
        .says(&["the intersect is empty"])
        .leaves(&["e.ply", "e.json"])
        .check();
    let j = report(&d.join("e.json"));
    assert_eq!((j["empty"].as_bool(), j["volume"].as_f64()), (Some(true), Some(0.0)));
    let m = read_mesh_with(&d.join("e.ply"), &ReadLimits::default()).unwrap();
    assert!(m.faces.is_empty());
    Case::new("boolean-solid-less-itself", &d, &["boolean", "a.off", "a.off", "--op", "subtract", "-o", "e.stl"], 0).says(&["empty"]).leaves(&["e.stl"]).check();
}

#[test]
fn booleans_refuse_what_is_not_a_solid() {
    let d = tmpdir("boolean-cli-refusals");
    cuboid(&d, "a.off", [0.0; 3], [1.0; 3], false);
    cuboid(&d, "open.off", [0.5; 3], [2.0; 3], true);
    Case::new("boolean-open-operand", &d, &["boolean", "a.off", "open.off", "--op", "union", "-o", "u.stl"], 1)
        .says(&["the second operand is not a valid solid", "3 boundary edges"])
        .leaves_none(&["u.stl"])
        .check();
    Case::new("boolean-missing-operand", &d, &["boolean", "none.off", "a.off", "--op", "union", "-o", "u.stl"], 2).says(&["none.off"]).leaves_none(&["u.stl"]).check();
    Case::new("boolean-output-is-input", &d, &["boolean", "a.off", "open.off", "--op", "union", "-o", "a.off"], 1).says(&["a.off"]).check();
    Case::new("boolean-step-output", &d, &["boolean", "a.off", "a.off", "--op", "union", "-o", "u.step"], 1).says(&["written as a mesh"]).leaves_none(&["u.step"]).check();
    Case::new("boolean-unknown-op", &d, &["boolean", "a.off", "a.off", "--op", "xor", "-o", "u.stl"], 1).leaves_none(&["u.stl"]).check();
}
