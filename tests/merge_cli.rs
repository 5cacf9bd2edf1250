//! `orgmesh merge`, `reconstruct --world` and `--misses` end to end: scans of a torus about
//! two axes placed by their frames and intersected; the pose and miss-mask refusals.

mod common;

use common::{tmpdir, Case};
use orgmesh::io::{read_mesh_with, write_mesh, MeshFormat, ReadLimits, WriteOptions};
use orgmesh::{analyze, Condition};
use std::path::Path;

fn report(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// A torus (ring 10, tube 3) as OFF, and its scans about two horizontal axes crossing the hole
/// at different heights.
fn setup(d: &Path) -> f64 {
    let torus = orgmesh::synth::torus([0.0; 3], 10.0, 3.0, 64, 24);
    write_mesh(&d.join("torus.off"), &torus, MeshFormat::Off, &WriteOptions::default()).unwrap();
    for (name, axis) in [("sx.npy", "0.1,-0.1,1,1,0,0"), ("sy.npy", "-0.1,0.1,-1,0,1,0")] {
        Case::new(&format!("merge-setup-{name}"), d, &["scan", "torus.off", "--axis", axis, "--rows", "40", "--cols", "80", "-o", name], 0)
            .leaves(&[name, &name.replace(".npy", ".frame.json"), &name.replace(".npy", ".misses.npy")])
            .check();
    }
    analyze(&torus).volume
}

#[test]
fn two_scans_of_a_torus_merge_into_a_ring() {
    let d = tmpdir("merge-cli");
    let truth = setup(&d);
    Case::new("merge-two-axes", &d, &["merge", "sx.npy", "sy.npy", "-o", "m.ply", "--report", "m.json"], 0).leaves(&["m.ply", "m.json"]).check();
    let j = report(&d.join("m.json"));
    assert_eq!((j["condition"].as_str(), j["closed"].as_bool(), j["components"].as_u64()), (Some("solid"), Some(true), Some(1)));
    let v = j["volume"].as_f64().unwrap();
    let inputs = j["inputs"].as_array().unwrap();
    assert_eq!(inputs.len(), 2);
    for i in inputs {
        assert_eq!(i["kind"], "scan");
        assert!(i["misses_empty"].as_u64().unwrap() > 0, "{i}");
        assert!(i["frame"]["file"].as_str().unwrap().ends_with(".frame.json"));
        // Each scan's solid holds the object (up to its sampling); the merge holds less.
        assert!(i["volume"].as_f64().unwrap() > v);
    }
    let m = read_mesh_with(&d.join("m.ply"), &ReadLimits::default()).unwrap();
    let r = analyze(&m);
    assert_eq!(r.condition, Condition::Solid);
    assert!((r.volume - v).abs() < 1e-9 * v);
    let best = inputs.iter().map(|i| (i["volume"].as_f64().unwrap() - truth).abs()).fold(f64::INFINITY, f64::min);
    assert!((v - truth).abs() < best, "merged {v} vs truth {truth}, best single off by {best}");
    // Misses filled instead: every input and so the merge hold more.
    Case::new("merge-misses-filled", &d, &["merge", "sx.npy", "sy.npy", "--misses", "fill", "-o", "f.ply", "--report", "f.json"], 0).leaves(&["f.ply"]).check();
    assert!(report(&d.join("f.json"))["volume"].as_f64().unwrap() > v);
    // A merged mesh is an input like any other: the merge with itself is itself.
    Case::new("merge-mesh-input", &d, &["merge", "m.ply", "m.ply", "-o", "mm.ply", "--report", "mm.json"], 0).leaves(&["mm.ply"]).check();
    assert!((report(&d.join("mm.json"))["volume"].as_f64().unwrap() - v).abs() < 1e-6 * v);
}

#[test]
fn reconstructions_in_world_coordinates_and_misses_as_empty_rays() {
    let d = tmpdir("merge-cli-world");
    setup(&d);
    Case::new("reconstruct-world", &d, &["reconstruct", "sx.npy", "--world", "-o", "w.ply", "--report", "w.json"], 0).leaves(&["w.ply"]).check();
    Case::new("reconstruct-local", &d, &["reconstruct", "sx.npy", "-o", "l.ply", "--report", "l.json"], 0).leaves(&["l.ply"]).check();
    let (w, l) = (report(&d.join("w.json")), report(&d.join("l.json")));
    assert!((w["volume"].as_f64().unwrap() - l["volume"].as_f64().unwrap()).abs() < 1e-9 * l["volume"].as_f64().unwrap());
    assert_eq!(w["world"]["e3"], serde_json::json!([1.0, 0.0, 0.0]));
    // The world model is the local one mapped by the frame, vertex by vertex.
    let wm = read_mesh_with(&d.join("w.ply"), &ReadLimits::default()).unwrap();
    let lm = read_mesh_with(&d.join("l.ply"), &ReadLimits::default()).unwrap();
    let f = orgmesh::io::scan_file::read_frame(&d.join("sx.frame.json"), &ReadLimits::default()).unwrap();
    assert_eq!(wm.positions.len(), lm.positions.len());
    for (p, q) in lm.positions.iter().zip(&wm.positions) {
        let g = f.to_world(*p);
        assert!((0..3).all(|k| (g[k] - q[k]).abs() < 1e-12), "{p:?} → {g:?} vs {q:?}");
    }
    // The axis of this scan is world x: the local model's z span is the world model's x span.
    let span = |m: &orgmesh::PolyMesh, k: usize| m.positions.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max) - m.positions.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
    assert!((span(&lm, 2) - span(&wm, 0)).abs() < 1e-9);
    // Misses as empty rays: the torus's hole is carved about a diameter.
    Case::new("reconstruct-misses-empty", &d, &["reconstruct", "sx.npy", "--misses", "empty", "-o", "e.ply", "--report", "e.json"], 0)
        .says(&["misses from sx.misses.npy"])
        .leaves(&["e.ply"])
        .check();
    let e = report(&d.join("e.json"));
    assert!(e["misses_empty"].as_u64().unwrap() > 0);
    assert!(e["volume"].as_f64().unwrap() < 0.9 * l["volume"].as_f64().unwrap());
    assert_eq!(e["condition"], "solid");
}

#[test]
fn poses_and_masks_are_checked() {
    let d = tmpdir("merge-cli-refusals");
    setup(&d);
    std::fs::copy(d.join("sy.npy"), d.join("bare.npy")).unwrap();
    std::fs::copy(d.join("sy.json"), d.join("bare.json")).unwrap();
    Case::new("merge-scan-without-pose", &d, &["merge", "sx.npy", "bare.npy", "-o", "m.ply"], 1).says(&["bare.npy: no pose", "bare.frame.json"]).leaves_none(&["m.ply"]).check();
    Case::new("merge-frame-count", &d, &["merge", "sx.npy", "sy.npy", "--frame", "sx.frame.json", "-o", "m.ply"], 1).says(&["--frame given 1 times for 2 scan inputs"]).leaves_none(&["m.ply"]).check();
    std::fs::write(d.join("bad.frame.json"), r#"{"origin": [0, 0, 0], "e1": [1, 0, 0], "e2": [0, 0, 1], "e3": [0, 1, 0]}"#).unwrap();
    Case::new("merge-left-handed-frame", &d, &["merge", "sx.npy", "sy.npy", "--frame", "sx.frame.json", "--frame", "bad.frame.json", "-o", "m.ply"], 1)
        .says(&["bad.frame.json: not an axis frame", "left-handed"])
        .leaves_none(&["m.ply"])
        .check();
    Case::new("merge-step-output", &d, &["merge", "sx.npy", "sy.npy", "-o", "m.step"], 1).says(&["written as a mesh"]).leaves_none(&["m.step"]).check();
    Case::new("reconstruct-world-without-pose", &d, &["reconstruct", "bare.npy", "--world", "-o", "w.ply"], 1).says(&["has no pose"]).leaves_none(&["w.ply"]).check();
    Case::new("reconstruct-world-step", &d, &["reconstruct", "sx.npy", "--world", "-o", "w.step"], 1).says(&["--world places a mesh output"]).leaves_none(&["w.step"]).check();
    Case::new("reconstruct-world-stream", &d, &["reconstruct", "sx.npy", "--world", "--stream", "-o", "w.ply"], 1).says(&["written from memory"]).leaves_none(&["w.ply"]).check();
    std::fs::copy(d.join("sx.misses.npy"), d.join("bare.misses.npy")).unwrap();
    Case::new("reconstruct-misses-mask-of-another-shape", &d, &["reconstruct", "bare.npy", "--misses", "empty", "--resample", "2,1", "-o", "e.ply"], 1).says(&["does not combine with --resample"]).leaves_none(&["e.ply"]).check();
    // One scan alone needs no pose.
    Case::new("merge-single-scan", &d, &["merge", "bare.npy", "-o", "one.ply", "--report", "one.json"], 0).leaves(&["one.ply"]).check();
    assert_eq!(report(&d.join("one.json"))["components"], 1);
}

/// A frame file moved by the rotation of `deg` about unit `k` through the origin, then `shift`.
fn perturbed(frame: &serde_json::Value, k: [f64; 3], deg: f64, shift: [f64; 3]) -> serde_json::Value {
    let (s, c) = deg.to_radians().sin_cos();
    let n = (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt();
    let k = k.map(|x| x / n);
    let v3 = |key: &str| -> [f64; 3] { std::array::from_fn(|i| frame[key][i].as_f64().unwrap()) };
    let rot = |v: [f64; 3]| -> [f64; 3] {
        let kxv = [k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2], k[0] * v[1] - k[1] * v[0]];
        let kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
        std::array::from_fn(|i| v[i] * c + kxv[i] * s + k[i] * kv * (1.0 - c))
    };
    let o = rot(v3("origin"));
    serde_json::json!({ "origin": [o[0] + shift[0], o[1] + shift[1], o[2] + shift[2]], "e1": rot(v3("e1")), "e2": rot(v3("e2")), "e3": rot(v3("e3")) })
}

/// Poses off by 2° and 2 mm (a turntable re-mounted by hand) ruin a merge; `--refine` brings
/// them back within 0.05° and 0.05 mm on this coarse 64 × 128 sampling, writes them
/// with `--frames-out`, and the merge matches the one from the exact poses.
#[test]
fn rough_poses_are_refined_before_the_merge() {
    let d = tmpdir("merge-cli-refine");
    let o = Case::new("object-knot", &d, &["object", "knot", "-o", "knot.ply"], 0).leaves(&["knot.ply"]).check();
    assert!(o.stdout.contains("9600 triangles") && o.stdout.contains("solid"), "{}", o.stdout);
    let axes = [("k1.npy", "0.3,-0.2,0,0,0,1"), ("k2.npy", "0,0.4,1.3,1,0,0"), ("k3.npy", "-0.2,0,-1.1,0,1,0")];
    for (k, (name, axis)) in axes.iter().enumerate() {
        let seed = (k + 1).to_string();
        Case::new(&format!("refine-setup-{name}"), &d, &["scan", "knot.ply", "--axis", axis, "--rows", "64", "--cols", "128", "--dropouts", "0.02", "--seed", &seed, "-o", name], 0).leaves(&[name]).check();
    }
    let frame = |name: &str| report(&d.join(name));
    let rough = [
        ("k2.rough.json", perturbed(&frame("k2.frame.json"), [0.3, 0.9, -0.2], 2.0, [1.155, -1.155, 1.155])),
        ("k3.rough.json", perturbed(&frame("k3.frame.json"), [-0.7, 0.2, 0.6], -2.0, [-1.2, 0.6, 1.44])),
    ];
    for (name, v) in &rough {
        std::fs::write(d.join(name), v.to_string()).unwrap();
    }
    let given = ["--frame", "k1.frame.json", "--frame", "k2.rough.json", "--frame", "k3.rough.json"];
    let args = |extra: &[&'static str]| -> Vec<&'static str> { [&["merge", "k1.npy", "k2.npy", "k3.npy"][..], &given[..], extra].concat() };
    Case::new("merge-exact-poses", &d, &["merge", "k1.npy", "k2.npy", "k3.npy", "-o", "exact.ply", "--report", "exact.json"], 0).leaves(&["exact.ply"]).check();
    Case::new("merge-rough-poses", &d, &args(&["-o", "rough.ply", "--report", "rough.json"]), 0).leaves(&["rough.ply"]).check();
    Case::new("merge-refined-poses", &d, &args(&["--refine", "--frames-out", "refined", "-o", "refined.ply", "--report", "refined.json"]), 0)
        .leaves(&["refined.ply", "refined/k1.frame.json", "refined/k2.frame.json", "refined/k3.frame.json"])
        .check();
    let (exact, rough, refined) = (report(&d.join("exact.json")), report(&d.join("rough.json")), report(&d.join("refined.json")));
    let v = |j: &serde_json::Value| j["volume"].as_f64().unwrap();
    println!("volumes: exact poses {}, rough {}, refined {}", v(&exact), v(&rough), v(&refined));
    assert!((v(&rough) - v(&exact)).abs() > 0.2 * v(&exact), "rough poses should ruin the merge");
    assert!((v(&refined) - v(&exact)).abs() < 1e-3 * v(&exact));
    assert_eq!(refined["refinement"]["converged"], true);
    assert_eq!(refined["refinement"]["reference"], "k1.npy");
    for (k, i) in refined["inputs"].as_array().unwrap().iter().enumerate() {
        let fit = &i["refinement"];
        assert_eq!(fit["fixed"], k == 0, "{fit}");
        assert!(fit["rms_after"].as_f64().unwrap() < 0.05, "{fit}");
        if k > 0 {
            assert!((fit["rotation_deg"].as_f64().unwrap() - 2.0).abs() < 0.05, "{fit}");
        }
        // Dropouts do not carve: full rays, counted.
        assert_eq!(i["dropouts"]["as"], "full");
        assert!(i["dropouts"]["count"].as_u64().unwrap() > 0);
        // The written pose is the true one (the scanner's frame) to 0.05° and 0.05 mm.
        let name = format!("k{}", k + 1);
        let (t, r) = (frame(&format!("{name}.frame.json")), report(&d.join(format!("refined/{name}.frame.json"))));
        let dot = |a: &serde_json::Value, b: &serde_json::Value| (0..3).map(|i| a[i].as_f64().unwrap() * b[i].as_f64().unwrap()).sum::<f64>();
        let tr = dot(&t["e1"], &r["e1"]) + dot(&t["e2"], &r["e2"]) + dot(&t["e3"], &r["e3"]);
        let angle = ((tr - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees();
        let shift = (0..3).map(|i| (t["origin"][i].as_f64().unwrap() - r["origin"][i].as_f64().unwrap()).powi(2)).sum::<f64>().sqrt();
        assert!(angle < 0.05 && shift < 0.05, "{name}: {angle}° {shift} mm");
    }
    // A refined frame is a frame file like any other.
    Case::new("merge-refined-frames-reused", &d, &["merge", "k1.npy", "k2.npy", "k3.npy", "--frame", "refined/k1.frame.json", "--frame", "refined/k2.frame.json", "--frame", "refined/k3.frame.json", "-o", "again.ply", "--report", "again.json"], 0)
        .leaves(&["again.ply"])
        .check();
    // The decimals of the frame file, and so the nudges the Booleans take, may differ a little.
    assert!((v(&report(&d.join("again.json"))) - v(&refined)).abs() < 1e-4 * v(&refined));
    // Dropouts filled instead: a guess, counted as nothing set.
    Case::new("merge-dropouts-filled", &d, &["merge", "k1.npy", "k2.npy", "k3.npy", "--dropouts", "fill", "-o", "f.ply", "--report", "f.json"], 0).leaves(&["f.ply"]).check();
    assert_eq!(report(&d.join("f.json"))["inputs"][0]["dropouts"]["as"], "fill");
    // Refusals.
    Case::new("merge-refine-reference-not-a-scan", &d, &args(&["--refine", "--reference", "7", "-o", "x.ply"]), 1).says(&["--reference 7: not a scan input"]).leaves_none(&["x.ply"]).check();
    Case::new("merge-refine-one-scan", &d, &["merge", "k1.npy", "--refine", "-o", "x.ply"], 1).says(&["--refine", "at least two views"]).leaves_none(&["x.ply"]).check();
    std::fs::write(d.join("far.json"), perturbed(&frame("k2.frame.json"), [0.0, 0.0, 1.0], 0.0, [500.0, 0.0, 0.0]).to_string()).unwrap();
    Case::new("merge-refine-no-overlap", &d, &["merge", "k1.npy", "k2.npy", "--frame", "k1.frame.json", "--frame", "far.json", "--refine", "-o", "x.ply"], 1).says(&["view 1", "do not overlap"]).leaves_none(&["x.ply"]).check();
    Case::new("merge-frames-out-needs-refine", &d, &["merge", "k1.npy", "k2.npy", "--frames-out", "o", "-o", "x.ply"], 1).says(&["--refine"]).leaves_none(&["x.ply"]).check();
}

/// Neutral dropouts leave pieces where no scan constrains (a raised ray through the wedge
/// between another scan's axis and its first hit): the merge removes the parts no hit sample
/// is nearest to, says so, and keeps them with --keep-unseen.
#[test]
fn parts_no_scan_saw_are_removed() {
    let d = tmpdir("merge-cli-unseen");
    Case::new("object-mug", &d, &["object", "mug", "-o", "mug.ply"], 0).leaves(&["mug.ply"]).check();
    let axes = ["0,0.3,47,1,0,0", "0.2,0,-150,0,1,0", "0,0.4,-140,1,0,0"];
    for (k, axis) in axes.iter().enumerate() {
        let (name, seed) = (format!("m{}.npy", k + 1), (k + 1).to_string());
        Case::new(&format!("unseen-setup-{name}"), &d, &["scan", "mug.ply", "--axis", axis, "--rows", "96", "--cols", "384", "--dropouts", "0.01", "--seed", &seed, "-o", &name], 0).leaves(&[&name]).check();
    }
    let o = Case::new("merge-unseen-removed", &d, &["merge", "m1.npy", "m2.npy", "m3.npy", "-o", "m.ply", "--report", "m.json"], 0).says(&["where no scan saw anything", "--keep-unseen"]).leaves(&["m.ply"]).check();
    assert!(o.stderr.contains("removed"), "{}", o.stderr);
    let j = report(&d.join("m.json"));
    assert_eq!((j["components"].as_u64(), j["genus"].as_i64()), (Some(1), Some(1)), "{j}");
    let removed = &j["unseen_removed"][0];
    assert!(removed["parts"].as_u64().unwrap() >= 1 && removed["volume"].as_f64().unwrap() > 0.0, "{removed}");
    let m = read_mesh_with(&d.join("m.ply"), &ReadLimits::default()).unwrap();
    assert_eq!(analyze(&m).condition, Condition::Solid);
    Case::new("merge-unseen-kept", &d, &["merge", "m1.npy", "m2.npy", "m3.npy", "--keep-unseen", "-o", "k.ply", "--report", "k.json"], 0).leaves(&["k.ply"]).check();
    let k = report(&d.join("k.json"));
    assert!(k["components"].as_u64().unwrap() > 1, "{k}");
    let (v, vk) = (j["volume"].as_f64().unwrap(), k["volume"].as_f64().unwrap());
    assert!((vk - v - removed["volume"].as_f64().unwrap()).abs() < 1e-6 * v, "{vk} vs {v} + removed");
}
