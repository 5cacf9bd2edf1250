//! The user's files (issue 13): no output replaces an input or another output, every output
//! is checked before any work, the outputs of a run are written as one unit (all or none), a
//! report can never be taken for a sidecar, and a sidecar says everything `scan`/`import`
//! know (the mode included). Each case pins the exit code, the message and the files left.

mod common;
use common::*;
use std::path::Path;
use std::time::Duration;

/// A 4×16 full-turn scan `s.npy` (radii 10 + a ripple) in `d`.
fn scan_npy(d: &Path, name: &str) {
    let r: Vec<f64> = (0..4 * 16).map(|k| 10.0 + (k % 16) as f64 * 0.1).collect();
    std::fs::write(d.join(name), npy("<f8", "(4, 16)", &f8(&r))).unwrap();
}

/// A coloured XYZ point cloud on a cylinder of radius 10 about the z axis.
fn cloud_xyz(d: &Path, name: &str) {
    let mut s = String::new();
    for i in 0..12 {
        for j in 0..48 {
            let t = j as f64 / 48.0 * std::f64::consts::TAU;
            s.push_str(&format!("{} {} {} {} 100 50\n", 10.0 * t.cos(), 10.0 * t.sin(), i as f64, j * 5));
        }
    }
    std::fs::write(d.join(name), s).unwrap();
}

/// The same cloud as an ASCII PLY point cloud (no faces).
fn cloud_ply(d: &Path, name: &str) {
    let mut s = String::from("ply\nformat ascii 1.0\nelement vertex 576\nproperty float x\nproperty float y\nproperty float z\nend_header\n");
    for i in 0..12 {
        for j in 0..48 {
            let t = j as f64 / 48.0 * std::f64::consts::TAU;
            s.push_str(&format!("{} {} {}\n", 10.0 * t.cos(), 10.0 * t.sin(), i as f64));
        }
    }
    std::fs::write(d.join(name), s).unwrap();
}

/// Runs a setup command that must succeed.
fn setup(d: &Path, args: &[&str]) {
    let o = run_in(d, &args.iter().map(std::ffi::OsString::from).collect::<Vec<_>>(), Duration::from_secs(60));
    assert_eq!(o.code, Some(0), "setup {args:?}: {}", o.stderr);
}

/// Temporary files of ours left in `d`.
fn temps(d: &Path) -> Vec<String> {
    std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).filter(|n| n.starts_with(".orgmesh")).collect()
}

fn bytes(d: &Path, f: &str) -> Vec<u8> {
    std::fs::read(d.join(f)).unwrap()
}

fn read_only(p: &Path) {
    let mut perm = std::fs::metadata(p).unwrap().permissions();
    perm.set_readonly(true);
    std::fs::set_permissions(p, perm).unwrap();
}

// ---- reconstruct: outputs equal to inputs or to each other ----

#[test]
fn reconstruct_outputs_never_replace_inputs() {
    let d = tmpdir("files-inputs");
    scan_npy(&d, "s.npy");
    let scan = bytes(&d, "s.npy");
    Case::new("report-is-the-input-scan", &d, &["reconstruct", "s.npy", "-o", "out.ply", "--report", "s.npy"], 1)
        .says(&["--report s.npy is the same file as the input scan s.npy"])
        .leaves_none(&["out.ply"])
        .check();
    Case::new("save-regions-is-the-input-scan", &d, &["reconstruct", "s.npy", "--mesh", "mixed", "--hex-below", "0.1", "-o", "out.ply", "--save-regions", "./s.npy"], 1)
        .says(&["--save-regions ./s.npy is the same file as the input scan s.npy"])
        .leaves_none(&["out.ply"])
        .check();
    std::fs::write(d.join("map.npy"), npy("<f8", "(4, 16)", &f8(&[0.0; 64]))).unwrap();
    let map = bytes(&d, "map.npy");
    Case::new("save-regions-is-regions", &d, &["reconstruct", "s.npy", "--mesh", "mixed", "--regions", "map.npy", "-o", "out.ply", "--save-regions", "map.npy"], 1)
        .says(&["--save-regions map.npy is the same file as --regions map.npy"])
        .leaves_none(&["out.ply"])
        .check();
    std::fs::write(d.join("m.json"), "{\"z_step\": 2}\n").unwrap();
    Case::new("report-is-meta", &d, &["reconstruct", "s.npy", "--meta", "m.json", "-o", "out.ply", "--report", "m.json"], 1)
        .says(&["--report m.json is the same file as --meta m.json"])
        .leaves_none(&["out.ply"])
        .check();
    Case::new("report-is-rgb", &d, &["reconstruct", "s.npy", "--rgb", "map.npy", "-o", "out.ply", "--report", "map.npy"], 1)
        .says(&["--report map.npy is the same file as --rgb map.npy"])
        .leaves_none(&["out.ply"])
        .check();
    std::fs::hard_link(d.join("s.npy"), d.join("hard.json")).unwrap();
    Case::new("report-is-a-hard-link-to-the-scan", &d, &["reconstruct", "s.npy", "-o", "out.ply", "--report", "hard.json"], 1)
        .says(&["--report hard.json is the same file as the input scan s.npy"])
        .leaves_none(&["out.ply"])
        .check();
    std::os::unix::fs::symlink("s.npy", d.join("soft.vtu")).unwrap();
    Case::new("elements-is-a-symlink-to-the-scan", &d, &["reconstruct", "s.npy", "-o", "out.ply", "--elements", "soft.vtu"], 1)
        .says(&["--elements soft.vtu is the same file as the input scan s.npy"])
        .leaves_none(&["out.ply"])
        .check();
    assert_eq!(bytes(&d, "s.npy"), scan, "the scan was changed");
    assert_eq!(bytes(&d, "map.npy"), map, "the region map was changed");
    assert!(temps(&d).is_empty(), "{:?}", temps(&d));
}

#[test]
fn output_equal_to_the_input_point_cloud_is_refused() {
    let d = tmpdir("files-cloud-output");
    cloud_ply(&d, "c.ply");
    let before = bytes(&d, "c.ply");
    Case::new("output-is-the-input-cloud", &d, &["reconstruct", "c.ply", "-o", "c.ply"], 1)
        .says(&["-o c.ply is the same file as the input scan c.ply"])
        .check();
    assert_eq!(bytes(&d, "c.ply"), before);
}

#[test]
fn outputs_must_differ_from_each_other() {
    let d = tmpdir("files-outputs");
    scan_npy(&d, "s.npy");
    Case::new("report-is-the-mesh", &d, &["reconstruct", "s.npy", "-o", "out.ply", "--report", "out.ply"], 1)
        .says(&["-o out.ply and --report out.ply are the same file"])
        .leaves_none(&["out.ply"])
        .check();
    Case::new("report-and-elements-differ-by-dot-slash", &d, &["reconstruct", "s.npy", "-o", "out.ply", "--elements", "e.vtu", "--report", "./e.vtu"], 1)
        .says(&["--report ./e.vtu and --elements e.vtu are the same file"])
        .leaves_none(&["out.ply", "e.vtu"])
        .check();
    std::fs::create_dir(d.join("sub")).unwrap();
    Case::new("report-and-mesh-through-a-folder-and-back", &d, &["reconstruct", "s.npy", "-o", "out.ply", "--report", "sub/../out.ply"], 1)
        .says(&["are the same file"])
        .leaves_none(&["out.ply"])
        .check();
    Case::new("demo-report-is-the-mesh", &d, &["demo", "-o", "d.ply", "--report", "./d.ply"], 1)
        .says(&["-o d.ply and --report ./d.ply are the same file"])
        .leaves_none(&["d.ply"])
        .check();
}

// ---- reconstruct: the report and the sidecar cannot be confused ----

#[test]
fn a_report_is_never_taken_for_a_sidecar() {
    let d = tmpdir("files-report-sidecar");
    scan_npy(&d, "s.npy");
    Case::new("report-at-the-sidecar-name", &d, &["reconstruct", "s.npy", "-o", "out.ply", "--report", "s.json"], 1)
        .says(&["--report s.json: that is the sidecar name of s.npy", "read it as the scan's metadata"])
        .leaves_none(&["out.ply", "s.json"])
        .check();
    std::fs::write(d.join("s.json"), "{\"z_step\": 2}\n").unwrap();
    Case::new("report-is-the-existing-sidecar", &d, &["reconstruct", "s.npy", "-o", "out.ply", "--report", "s.json"], 1)
        .says(&["--report s.json is the same file as the scan's sidecar s.json"])
        .leaves_none(&["out.ply"])
        .check();
    assert_eq!(std::fs::read_to_string(d.join("s.json")).unwrap(), "{\"z_step\": 2}\n");
    // A report elsewhere is marked, and recognised when given as metadata.
    Case::new("report-beside-is-fine", &d, &["reconstruct", "s.npy", "-o", "out.ply", "--report", "r.json"], 0).leaves(&["out.ply", "r.json"]).check();
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("r.json")).unwrap()).unwrap();
    assert_eq!(r["orgmesh_report"], 1);
    Case::new("report-given-as-meta", &d, &["reconstruct", "s.npy", "--meta", "r.json", "-o", "x.ply"], 2)
        .says(&["r.json: this is an orgmesh report, not scan metadata"])
        .leaves_none(&["x.ply"])
        .check();
    std::fs::copy(d.join("r.json"), d.join("t.json")).unwrap();
    scan_npy(&d, "t.npy");
    Case::new("report-lying-as-sidecar", &d, &["reconstruct", "t.npy", "-o", "x.ply"], 2)
        .says(&["t.json: this is an orgmesh report, not scan metadata"])
        .leaves_none(&["x.ply"])
        .check();
}

// ---- every output is checked before any work ----

#[test]
fn bad_output_places_are_refused_before_work() {
    let d = tmpdir("files-places");
    scan_npy(&d, "s.npy");
    std::fs::create_dir(d.join("rdir")).unwrap();
    Case::new("report-into-a-missing-folder", &d, &["reconstruct", "s.npy", "-o", "out.ply", "--report", "nodir/r.json"], 1)
        .says(&["--report nodir/r.json: the folder nodir does not exist"])
        .leaves_none(&["out.ply"])
        .check();
    Case::new("report-is-a-folder", &d, &["reconstruct", "s.npy", "-o", "out.ply", "--report", "rdir"], 1)
        .says(&["--report rdir is a folder"])
        .leaves_none(&["out.ply"])
        .check();
    Case::new("elements-under-a-file", &d, &["reconstruct", "s.npy", "-o", "out.ply", "--elements", "s.npy/e.vtu"], 1)
        .says(&["--elements s.npy/e.vtu: s.npy is not a folder"])
        .leaves_none(&["out.ply"])
        .check();
    Case::new("output-in-an-unwritable-folder", &d, &["reconstruct", "s.npy", "-o", "/proc/orgmesh-out.ply"], 1)
        .says(&["-o /proc/orgmesh-out.ply: cannot create files in /proc"])
        .leaves_none(&["/proc/orgmesh-out.ply"])
        .check();
    Case::new("report-is-a-device", &d, &["reconstruct", "s.npy", "-o", "out.ply", "--report", "/dev/null"], 1)
        .says(&["--report /dev/null exists and is not a regular file"])
        .leaves_none(&["out.ply"])
        .check();
    std::fs::write(d.join("ro.ply"), b"keep").unwrap();
    read_only(&d.join("ro.ply"));
    Case::new("output-onto-a-read-only-file", &d, &["reconstruct", "s.npy", "-o", "ro.ply"], 1).says(&["-o ro.ply is read-only"]).check();
    assert_eq!(bytes(&d, "ro.ply"), b"keep");
    Case::new("report-onto-a-read-only-file", &d, &["reconstruct", "s.npy", "-o", "out.ply", "--report", "ro.ply"], 1)
        .says(&["--report ro.ply is read-only"])
        .leaves_none(&["out.ply"])
        .check();
    Case::new("save-regions-without-mixed", &d, &["reconstruct", "s.npy", "-o", "out.ply", "--save-regions", "m.npy"], 1)
        .says(&["--save-regions needs --mesh mixed"])
        .leaves_none(&["out.ply", "m.npy"])
        .check();
    Case::new("demo-report-into-a-missing-folder", &d, &["demo", "-o", "d.ply", "--report", "no/d.json"], 1)
        .says(&["the folder no does not exist"])
        .leaves_none(&["d.ply"])
        .check();
    // A failure in the computation after the checks leaves nothing either.
    std::fs::write(d.join("v.npy"), npy("<f8", "(4, 16)", &f8(&[[10.0; 15].as_slice(), &[f64::NAN], &[10.0; 48]].concat()))).unwrap();
    Case::new("void-error-leaves-no-outputs", &d, &["reconstruct", "v.npy", "--voids", "error", "-o", "out.ply", "--report", "r.json", "--elements", "e.vtu"], 1)
        .leaves_none(&["out.ply", "r.json", "e.vtu"])
        .check();
    assert!(temps(&d).is_empty(), "{:?}", temps(&d));
    // All outputs at once, nothing else left.
    Case::new("all-outputs-written-together", &d, &["reconstruct", "s.npy", "--mesh", "mixed", "--hex-below", "0.1", "-o", "out.ply", "--report", "r.json", "--elements", "e.vtu", "--save-regions", "m.npy"], 0)
        .leaves(&["out.ply", "r.json", "e.vtu", "m.npy"])
        .check();
    assert!(temps(&d).is_empty(), "{:?}", temps(&d));
}

// ---- the mode travels in the sidecar ----

#[test]
fn a_scene_scan_reconstructs_as_a_scene() {
    let d = tmpdir("files-mode");
    setup(&d, &["demo", "-o", "d.ply"]);
    setup(&d, &["scan", "d.ply", "--rows", "12", "--cols", "32", "--mode", "scene", "-o", "s.npy"]);
    let side: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("s.json")).unwrap()).unwrap();
    for key in ["mode", "theta_step_deg", "theta0_deg", "z_step", "z0", "closure", "sampling", "units", "max_range", "full_turn_tolerance"] {
        assert!(!side[key].is_null(), "the sidecar lacks {key}: {side}");
    }
    assert_eq!(side["mode"], "scene");
    let frame: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("s.frame.json")).unwrap()).unwrap();
    assert_eq!(frame["orgmesh_frame"], 1);
    let o = Case::new("scene-scan-reconstructs-as-scene", &d, &["reconstruct", "s.npy", "-o", "s.ply"], 0).leaves(&["s.ply"]).check();
    assert!(o.stdout.contains("full scene scan"), "{}", o.stdout);
    let o = Case::new("mode-flag-against-the-sidecar", &d, &["reconstruct", "s.npy", "--mode", "object", "-o", "o.ply"], 0)
        .says(&["warning: --mode object overrides mode scene recorded in s.json"])
        .leaves(&["o.ply"])
        .check();
    assert!(o.stdout.contains("full object scan"), "{}", o.stdout);
    let o = Case::new("mode-flag-agreeing-with-the-sidecar", &d, &["reconstruct", "s.npy", "--mode", "scene", "-o", "o.ply"], 0).check();
    assert!(!o.stderr.contains("warning: --mode"), "{}", o.stderr);
    Case::new("frame-given-as-meta", &d, &["reconstruct", "s.npy", "--meta", "s.frame.json", "-o", "f.ply"], 2)
        .says(&["s.frame.json: this is an orgmesh axis-frame file, not scan metadata"])
        .leaves_none(&["f.ply"])
        .check();
    // import passes the mode on.
    Case::new("import-keeps-the-mode", &d, &["import", "s.npy", "-o", "t.txt"], 0).leaves(&["t.txt", "t.json"]).check();
    assert!(std::fs::read_to_string(d.join("t.json")).unwrap().contains("\"mode\": \"scene\""));
}

// ---- scan: its three files ----

#[test]
fn scan_outputs_are_one_unit() {
    let d = tmpdir("files-scan");
    setup(&d, &["demo", "-o", "d.ply"]);
    std::fs::create_dir(d.join("s.json")).unwrap();
    Case::new("scan-sidecar-is-a-folder", &d, &["scan", "d.ply", "--rows", "8", "--cols", "16", "-o", "s.npy"], 1)
        .says(&["the sidecar s.json is a folder"])
        .leaves_none(&["s.npy", "s.frame.json"])
        .check();
    std::fs::copy(d.join("d.ply"), d.join("m.npy")).unwrap();
    Case::new("scan-output-is-the-input-mesh", &d, &["scan", "m.npy", "--rows", "8", "--cols", "16", "-o", "m.npy"], 1)
        .says(&["-o m.npy is the same file as the input mesh m.npy"])
        .leaves_none(&["m.json", "m.frame.json"])
        .check();
    std::fs::write(d.join("p.json"), "{\"name\": \"my project\"}\n").unwrap();
    Case::new("scan-foreign-json-at-the-sidecar-name", &d, &["scan", "d.ply", "--rows", "8", "--cols", "16", "-o", "p.npy"], 1)
        .says(&["p.json exists and is not a scan sidecar, so the sidecar of p.npy is not written over it", "unknown field"])
        .leaves_none(&["p.npy", "p.frame.json"])
        .check();
    assert_eq!(std::fs::read_to_string(d.join("p.json")).unwrap(), "{\"name\": \"my project\"}\n");
    setup(&d, &["scan", "d.ply", "--rows", "8", "--cols", "16", "-o", "q.npy"]);
    Case::new("scan-again-announces-replaced-files", &d, &["scan", "d.ply", "--rows", "8", "--cols", "20", "-o", "q.npy"], 0)
        .says(&["warning: replacing q.json", "warning: replacing q.frame.json"])
        .check();
    assert!(temps(&d).is_empty(), "{:?}", temps(&d));
}

// ---- import: the sidecar is part of the output set ----

#[test]
fn import_output_set() {
    let d = tmpdir("files-import");
    cloud_xyz(&d, "c.xyz");
    scan_npy(&d, "s.npy");
    Case::new("import-output-is-the-input", &d, &["import", "s.npy", "-o", "s.npy"], 1)
        .says(&["-o s.npy is the same file as the input scan s.npy"])
        .leaves_none(&["s.json"])
        .check();
    std::fs::write(d.join("s.json"), "{\"z_step\": 2}\n").unwrap();
    Case::new("import-sidecar-is-the-input-sidecar", &d, &["import", "s.npy", "-o", "s.txt"], 1)
        .says(&["the sidecar s.json is the same file as the scan's sidecar s.json"])
        .leaves_none(&["s.txt"])
        .check();
    Case::new("import-sidecar-is-meta", &d, &["import", "c.xyz", "--meta", "s.json", "-o", "s.png"], 1)
        .says(&["the sidecar s.json is the same file as --meta s.json"])
        .leaves_none(&["s.png"])
        .check();
    std::fs::write(d.join("m.json"), "{\"z_step\": 3}\n").unwrap();
    Case::new("import-sidecar-is-the-input-sidecar-under-meta", &d, &["import", "s.npy", "--meta", "m.json", "-o", "s.txt"], 1)
        .says(&["the sidecar s.json is the same file as the scan's sidecar s.json"])
        .leaves_none(&["s.txt"])
        .check();
    assert_eq!(std::fs::read_to_string(d.join("s.json")).unwrap(), "{\"z_step\": 2}\n");
    // The colour output would replace the colour file the input's metadata names.
    std::fs::write(d.join("col.json"), "{\"rgb\": \"w.rgb.npy\"}\n").unwrap();
    let rgb: Vec<u8> = (0..64).flat_map(|k| [k as u8, 0, 0]).collect();
    std::fs::write(d.join("w.rgb.npy"), npy("|u1", "(4, 16, 3)", &rgb)).unwrap();
    Case::new("import-colour-output-is-the-input-colour", &d, &["import", "s.npy", "--meta", "col.json", "-o", "w.npy"], 1)
        .says(&["the colour file w.rgb.npy is the same file as the colour file named in col.json"])
        .leaves_none(&["w.npy", "w.json"])
        .check();
    assert_eq!(bytes(&d, "w.rgb.npy"), npy("|u1", "(4, 16, 3)", &rgb));
    Case::new("import-into-a-missing-folder", &d, &["import", "c.xyz", "-o", "nodir/k.npy"], 1).says(&["the folder nodir does not exist"]).check();
    std::fs::create_dir(d.join("f.json")).unwrap();
    Case::new("import-sidecar-is-a-folder", &d, &["import", "c.xyz", "-o", "f.npy"], 1)
        .says(&["the sidecar f.json is a folder"])
        .leaves_none(&["f.npy", "f.rgb.npy", "f.counts.npy"])
        .check();
    std::fs::create_dir(d.join("g.rgb.npy")).unwrap();
    Case::new("import-colour-file-is-a-folder", &d, &["import", "c.xyz", "-o", "g.npy"], 1)
        .says(&["the colour file g.rgb.npy is a folder"])
        .leaves_none(&["g.npy", "g.json", "g.counts.npy"])
        .check();
    std::fs::write(d.join("h.json"), "{\"name\": \"my project\"}\n").unwrap();
    Case::new("import-foreign-json-at-the-sidecar-name", &d, &["import", "c.xyz", "-o", "h.png"], 1)
        .says(&["h.json exists and is not a scan sidecar, so the sidecar of h.png is not written over it", "unknown field"])
        .leaves_none(&["h.png", "h.rgb.npy", "h.counts.npy"])
        .check();
    Case::new("import-writes-the-output-set", &d, &["import", "c.xyz", "-o", "k.png"], 0).leaves(&["k.png", "k.json", "k.rgb.npy", "k.counts.npy"]).check();
    let side: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("k.json")).unwrap()).unwrap();
    for key in ["theta_step_deg", "theta0_deg", "z_step", "z0", "closure", "sampling", "units", "depth_scale", "depth_offset", "rgb"] {
        assert!(!side[key].is_null(), "the sidecar lacks {key}: {side}");
    }
    Case::new("import-again-announces-replaced-files", &d, &["import", "c.xyz", "-o", "k.png"], 0)
        .says(&["warning: replacing k.json", "warning: replacing k.rgb.npy", "warning: replacing k.counts.npy"])
        .check();
    Case::new("import-reads-back", &d, &["reconstruct", "k.png", "-o", "k.ply"], 0).leaves(&["k.ply"]).check();
    std::fs::copy(d.join("k.counts.npy"), d.join("t.counts.npy")).unwrap();
    scan_npy(&d, "u.npy");
    Case::new("import-stale-counts-announced", &d, &["import", "u.npy", "-o", "t.npy"], 0)
        .says(&["warning: t.counts.npy is left from an earlier run"])
        .leaves(&["t.npy", "t.json"])
        .check();
    assert!(temps(&d).is_empty(), "{:?}", temps(&d));
}
