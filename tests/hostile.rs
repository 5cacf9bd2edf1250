//! Hostile and careless command lines (issue: hardening): each case pins the exit code, the
//! message, the files left behind and the peak memory. The catalogue in docs/RELIABILITY.md
//! is generated from these cases (`ORGMESH_CATALOGUE=DIR cargo test --release --test hostile*`
//! then `python3 verify/catalogue.py DIR`).

mod common;
use common::*;
use std::path::Path;

/// A small full-turn scan (3 rows × 8 columns) as text.
const SMALL: &str = "10 10 10 10 10 10 10 10\n10 11 12 13 14 15 16 17\n10 10 10 10 10 10 10 10\n";

fn small(d: &Path) {
    std::fs::write(d.join("s.txt"), SMALL).unwrap();
}

fn report(d: &Path, name: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(d.join(name)).unwrap()).unwrap()
}

/// `orgmesh check FILE --json` of a written mesh.
fn checked(d: &Path, file: &str) -> serde_json::Value {
    let o = run_in(d, &["check".into(), file.into(), "--json".into()], std::time::Duration::from_secs(20));
    assert_eq!(o.code, Some(0), "{file} is not a valid solid: {}{}", o.stdout, o.stderr);
    serde_json::from_str(&o.stdout).unwrap()
}

#[test]
fn unknown_output_format_is_refused_before_reading() {
    let d = tmpdir("hostile-unknown-format");
    small(&d);
    Case::new("unknown-output-format", &d, &["reconstruct", "s.txt", "-o", "x.xyz"], 1).says(&["x.xyz", "unknown output format"]).leaves_none(&["x.xyz"]).check();
}

#[test]
fn huge_theta0_is_reduced_exactly_not_turned_inside_out() {
    let d = tmpdir("hostile-theta0");
    small(&d);
    Case::new("theta0-zero", &d, &["reconstruct", "s.txt", "-o", "zero.stl", "--report", "zero.json"], 0).check();
    let v0 = report(&d, "zero.json")["volume"].as_f64().unwrap();
    // The sidecar case of the issue: theta0_deg 1e308 made an inside-out STL reported as Solid.
    std::fs::write(d.join("t.txt"), SMALL).unwrap();
    std::fs::write(d.join("t.json"), r#"{"theta0_deg": 1e308}"#).unwrap();
    Case::new("theta0-1e308-sidecar", &d, &["reconstruct", "t.txt", "-o", "big.stl", "--report", "big.json"], 0).leaves(&["big.stl"]).check();
    for (name, flag) in [("theta0-1e17-flag", "1e17"), ("theta0-1e20-flag", "1e20"), ("theta0-minus-1e300-flag", "-1e300")] {
        let out = format!("{name}.stl");
        let rep = format!("{name}.json");
        Case::new(name, &d, &["reconstruct", "s.txt", "--theta0", flag, "-o", &out, "--report", &rep], 0).check();
        let v = report(&d, &rep)["volume"].as_f64().unwrap();
        assert!(((v - v0) / v0).abs() < 1e-12, "{name}: volume {v} vs {v0}");
        let c = checked(&d, &out);
        assert!(c["volume"].as_f64().unwrap() > 0.0);
    }
    let v = report(&d, "big.json")["volume"].as_f64().unwrap();
    assert!(((v - v0) / v0).abs() < 1e-12, "1e308: volume {v} vs {v0}");
    assert!(checked(&d, "big.stl")["volume"].as_f64().unwrap() > 0.0);
    // Reduction is exact: theta0 = 1e17 places columns exactly as its residue does.
    let residue = 1e17f64 % 360.0;
    Case::new("theta0-residue", &d, &["reconstruct", "s.txt", "--theta0", &residue.to_string(), "-o", "res.stl"], 0).check();
    assert_eq!(std::fs::read(d.join("res.stl")).unwrap(), std::fs::read(d.join("theta0-1e17-flag.stl")).unwrap());
    Case::new("theta0-nan", &d, &["reconstruct", "s.txt", "--theta0", "nan", "-o", "nan.stl"], 1).says(&["theta0 must be finite"]).leaves_none(&["nan.stl"]).check();
    Case::new("theta0-inf", &d, &["reconstruct", "s.txt", "--theta0", "inf", "-o", "inf.stl"], 1).says(&["theta0 must be finite"]).leaves_none(&["inf.stl"]).check();
}

#[test]
fn lengths_outside_the_usable_range_are_user_errors_naming_the_range() {
    let d = tmpdir("hostile-ranges");
    small(&d);
    let cases: &[(&str, &[&str], &[&str])] = &[
        ("z-step-1e38-stl", &["--z-step", "1e38"], &["z step 1e38 is outside the usable range 1e-9 ..= 1e12 mm"]),
        ("z-step-1e308", &["--z-step", "1e308"], &["z step 1e308 is outside the usable range"]),
        ("z-step-1e-300", &["--z-step", "1e-300"], &["z step 1e-300 is outside the usable range"]),
        ("z0-1e300", &["--z0", "1e300"], &["z0 1e300 is outside the usable range"]),
        ("z-step-too-fine-for-height", &["--z0", "1e11", "--z-step", "0.001"], &["z step 0.001 is outside the usable range", "need a larger step"]),
        ("cutoff-1e300", &["--mode", "scene", "--cutoff", "1e300"], &["cut-off radius 1e300 is outside the usable range"]),
        ("cutoff-negative", &["--mode", "scene", "--cutoff", "-5"], &["cut-off radius must be a positive finite number, got -5"]),
        ("voids-constant-1e300", &["--voids", "constant:1e300"], &["constant void radius 1e300 is outside the usable range 1e-9 ..= 1e9 mm"]),
        ("voids-constant-1e-300", &["--voids", "constant:1e-300"], &["constant void radius 1e-300 is outside the usable range"]),
        ("max-range-1e300", &["--max-range", "1e300"], &["sensor range 1e300 is outside the usable range"]),
        ("theta-step-1e-300", &["--closure", "sector", "--theta-step", "1e-300"], &["theta step 1e-300 is outside the usable range 1e-6 ..= 360 °"]),
        ("closure-full-theta-step-1", &["--closure", "full", "--theta-step", "1"], &["a full turn was asked for", "8 columns at the given 1° span 8°", "needs 45°"]),
    ];
    for (name, flags, says) in cases {
        let mut args = vec!["reconstruct", "s.txt", "-o", "x.stl", "--report", "x.json"];
        args.extend_from_slice(flags);
        Case::new(name, &d, &args, 1).says(says).leaves_none(&["x.stl", "x.json"]).check();
    }
    // A sidecar with an absurd full-turn tolerance would call any column count a full turn.
    std::fs::write(d.join("t.txt"), SMALL).unwrap();
    std::fs::write(d.join("t.json"), r#"{"full_turn_tolerance": 1e300}"#).unwrap();
    Case::new("full-turn-tolerance-1e300", &d, &["reconstruct", "t.txt", "-o", "t.stl"], 1).says(&["full-turn tolerance 1e300 is outside the usable range"]).leaves_none(&["t.stl"]).check();
    // The same 64-column conflict as the issue's, from the sidecar.
    let row = vec!["10"; 64].join(" ");
    std::fs::write(d.join("w.txt"), format!("{row}\n{row}\n")).unwrap();
    std::fs::write(d.join("w.json"), r#"{"closure": "full", "theta_step_deg": 1}"#).unwrap();
    Case::new("closure-full-theta-step-1-sidecar", &d, &["reconstruct", "w.txt", "-o", "w.stl"], 1).says(&["64 columns at the given 1° span 64°", "needs 5.625°"]).leaves_none(&["w.stl"]).check();
}

#[test]
fn radii_no_arithmetic_can_measure_are_refused() {
    let d = tmpdir("hostile-radii");
    for (name, value) in [("radii-1e-300", "1e-300"), ("radii-subnormal", "5e-324"), ("radii-1e-12", "1e-12")] {
        let row = [value; 8].join(" ");
        let file = format!("{name}.txt");
        std::fs::write(d.join(&file), format!("{row}\n{row}\n{row}\n")).unwrap();
        Case::new(name, &d, &["reconstruct", &file, "-o", "x.stl"], 1).says(&["largest radius", "is outside the usable range 1e-9 ..= 1e12 mm"]).leaves_none(&["x.stl"]).check();
    }
    // Subnormals beside measured radii are voids (below the resolution floor), then filled.
    std::fs::write(d.join("mixed.txt"), "10 10 10 10\n10 5e-324 1e-300 10\n10 10 10 10\n").unwrap();
    Case::new("radii-subnormal-beside-measured", &d, &["reconstruct", "mixed.txt", "-o", "m.stl", "--report", "m.json"], 0).leaves(&["m.stl"]).check();
    assert_eq!(report(&d, "m.json")["voids_filled"], 2);
    checked(&d, "m.stl");
}

#[test]
fn float32_stl_is_checked_against_the_solid_it_reports() {
    let d = tmpdir("hostile-float32");
    small(&d);
    // Rows 0.1 apart at 1e7 merge in float32: the STL is re-centred along the axis, and says so.
    let o = Case::new("z0-1e7-stl-recentred", &d, &["reconstruct", "s.txt", "--z0", "1e7", "--z-step", "0.1", "-o", "far.stl", "--report", "far.json"], 0)
        .says(&["warning: far.stl: STL stores float32", "stored z = z − 10000000", "stl_offset"])
        .leaves(&["far.stl", "far.json"])
        .check();
    assert!(o.stdout.contains("Solid"));
    let r = report(&d, "far.json");
    assert_eq!(r["stl_offset"], serde_json::json!([0.0, 0.0, 1e7]));
    let c = checked(&d, "far.stl");
    let (v, v32) = (r["volume"].as_f64().unwrap(), c["volume"].as_f64().unwrap());
    assert!(((v32 - v) / v).abs() < 1e-5, "STL volume {v32} vs report {v}");
    // The same scan as ASCII STL (also float32) and as PLY (doubles: no shift needed).
    Case::new("z0-1e7-ascii-stl-recentred", &d, &["reconstruct", "s.txt", "--z0", "1e7", "--z-step", "0.1", "--ascii", "-o", "far-ascii.stl"], 0).says(&["STL stores float32"]).check();
    let o = Case::new("z0-1e7-ply-exact", &d, &["reconstruct", "s.txt", "--z0", "1e7", "--z-step", "0.1", "-o", "far.ply", "--report", "farply.json"], 0).check();
    assert!(!o.stderr.contains("warning"), "{}", o.stderr);
    assert!(report(&d, "farply.json").get("stl_offset").is_none());
    // A hexahedron 1 thick at radius 1e9: float32 cannot hold it anywhere; refused, nothing left.
    let row = ["1e9"; 8].join(" ");
    std::fs::write(d.join("thin.txt"), format!("{row}\n{row}\n{row}\n")).unwrap();
    Case::new("scene-thin-shell-at-1e9-stl", &d, &["reconstruct", "thin.txt", "--mode", "scene", "--cutoff", "1000000001", "-o", "thin.stl", "--report", "thin-report.json"], 1)
        .says(&["thin.stl: STL stores float32 coordinates, which cannot hold this solid", "write .ply"])
        .leaves_none(&["thin.stl", "thin-report.json"])
        .check();
    Case::new("scene-thin-shell-at-1e9-ply", &d, &["reconstruct", "thin.txt", "--mode", "scene", "--cutoff", "1000000001", "-o", "thin.ply"], 0).leaves(&["thin.ply"]).check();
}

#[test]
fn flags_that_do_not_apply_are_warned_and_reported() {
    let d = tmpdir("hostile-flags");
    small(&d);
    let cases: &[(&str, &[&str], &str)] = &[
        ("cutoff-in-object-mode", &["--cutoff", "30", "-o", "a.stl"], "--cutoff applies to scene mode only"),
        ("window-on-text", &["--window", "-o", "a.ply"], "--window applies to Cyberware files only"),
        ("axis-fit-on-text", &["--axis-fit", "-o", "a.ply"], "--axis-fit applies to point clouds only"),
        ("axis-on-text", &["--axis", "0,0,0,0,0,1", "-o", "a.ply"], "--axis applies to point clouds only"),
        ("depth-scale-on-text", &["--depth-scale", "2", "-o", "a.ply"], "--depth-scale applies to depth images only"),
        ("hex-below-without-mixed", &["--hex-below", "0.1", "-o", "a.ply"], "--hex-below applies to --mesh mixed only"),
        ("ascii-on-obj", &["--ascii", "-o", "a.obj"], "--ascii applies to STL and PLY"),
    ];
    for (name, flags, says) in cases {
        let mut args = vec!["reconstruct", "s.txt", "--report", "r.json"];
        args.extend_from_slice(flags);
        Case::new(name, &d, &args, 0).says(&["warning: ", says]).leaves(&["r.json"]).check();
        let w = report(&d, "r.json")["warnings"].clone();
        assert!(w.as_array().unwrap().iter().any(|x| x.as_str().unwrap().contains(says)), "{name}: report warnings {w}");
    }
    // A watermark into STL is fanned away.
    let row = vec!["10"; 60].join(" ");
    std::fs::write(d.join("big.txt"), format!("{row}\n").repeat(30)).unwrap();
    Case::new("watermark-into-stl", &d, &["reconstruct", "big.txt", "--mesh", "hex", "--watermark", "ab", "-o", "wm.stl"], 0).says(&["warning: wm.stl: STL keeps triangles only", "cannot be read back"]).check();
    // RGB into STL: the colour is not written.
    let rgb = npy("|u1", "(3, 8, 3)", &[200u8; 72]);
    std::fs::write(d.join("c.rgb.npy"), rgb).unwrap();
    Case::new("rgb-into-stl", &d, &["reconstruct", "s.txt", "--rgb", "c.rgb.npy", "-o", "c.stl"], 0).says(&["warning: c.stl: STL has no colour"]).check();
    // --save-regions without mixed meshing is refused before anything is written.
    Case::new("save-regions-without-mixed", &d, &["reconstruct", "s.txt", "--save-regions", "m.npy", "-o", "b.stl"], 1).says(&["--save-regions needs --mesh mixed"]).leaves_none(&["b.stl", "m.npy"]).check();
}

#[test]
fn flags_overriding_the_sidecar_name_both_values() {
    let d = tmpdir("hostile-overrides");
    small(&d);
    std::fs::write(d.join("s.json"), r#"{"theta_step_deg": 45, "closure": "full", "z_step": 2}"#).unwrap();
    Case::new("flag-overrides-sidecar", &d, &["reconstruct", "s.txt", "--closure", "sector", "--theta-step", "40", "--z-step", "2", "-o", "a.ply"], 0)
        .says(&["warning: --theta-step 40 overrides theta_step_deg 45 of s.json", "warning: --closure sector overrides closure full of s.json"])
        .check();
}

#[test]
fn a_mostly_void_filled_scan_is_warned() {
    let d = tmpdir("hostile-void-share");
    // 4 rows × 8 columns, 12 of 32 void in the middle rows (37.5 %).
    std::fs::write(d.join("v.txt"), "10 10 10 10 10 10 10 10\n10 nan nan nan nan nan nan 10\n10 nan nan nan nan nan nan 10\n10 10 10 10 10 10 10 10\n").unwrap();
    Case::new("void-filled-share", &d, &["reconstruct", "v.txt", "-o", "v.ply", "--report", "v-report.json"], 0).says(&["warning: v.txt: 12 of 32 samples (37.5 %) were void-filled, more than 25 %"]).check();
    assert_eq!(report(&d, "v-report.json")["warnings"].as_array().unwrap().len(), 1);
    small(&d);
    let o = Case::new("no-voids-no-warning", &d, &["reconstruct", "s.txt", "-o", "s.ply"], 0).check();
    assert!(!o.stderr.contains("warning"), "{}", o.stderr);
}

#[test]
fn an_off_axis_point_cloud_suggests_the_axis_fit() {
    let d = tmpdir("hostile-off-axis");
    // A cylinder of radius 10 about (60, 0): seen from the z axis it covers ~19° of the turn.
    let mut text = String::new();
    for k in 0..4000 {
        let t = k as f64 * 0.618_034 * std::f64::consts::TAU;
        let z = (k % 40) as f64;
        text.push_str(&format!("{} {} {}\n", 60.0 + 10.0 * t.cos(), 10.0 * t.sin(), z));
    }
    std::fs::write(d.join("c.xyz"), text).unwrap();
    Case::new("off-axis-cloud", &d, &["import", "c.xyz", "-o", "c.npy"], 0).says(&["bins", "are empty", "--axis-fit"]).leaves(&["c.npy"]).check();
    Case::new("off-axis-cloud-reconstruct", &d, &["reconstruct", "c.xyz", "-o", "c.ply"], 0).says(&["are empty", "--axis-fit"]).check();
}

#[test]
fn integer_region_maps_are_accepted_and_odd_labels_announced() {
    let d = tmpdir("hostile-regions");
    let row = vec!["10"; 60].join(" ");
    std::fs::write(d.join("s.txt"), format!("{row}\n").repeat(30)).unwrap();
    let labels: Vec<i64> = (0..30 * 60).map(|k| if k % 60 < 30 { 0 } else if k % 7 == 0 { 2 } else { 1 }).collect();
    let bytes: Vec<u8> = labels.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(d.join("i8.npy"), npy("<i8", "(30, 60)", &bytes)).unwrap();
    Case::new("regions-int64-odd-labels", &d, &["reconstruct", "s.txt", "--mesh", "mixed", "--regions", "i8.npy", "-o", "a.ply", "--save-regions", "saved.npy"], 0)
        .says(&["warning: i8.npy:", "labels other than 0 (quad) and 1 (hexagon): 2", "taken as a hexagon"])
        .leaves(&["a.ply", "saved.npy"])
        .check();
    let bools: Vec<u8> = labels.iter().map(|&v| u8::from(v != 0)).collect();
    std::fs::write(d.join("b1.npy"), npy("|b1", "(30, 60)", &bools)).unwrap();
    let o = Case::new("regions-bool", &d, &["reconstruct", "s.txt", "--mesh", "mixed", "--regions", "b1.npy", "-o", "b.ply"], 0).check();
    assert!(!o.stderr.contains("warning"), "{}", o.stderr);
    // The same listing from the int64, bool and saved (float) maps.
    Case::new("regions-saved-float", &d, &["reconstruct", "s.txt", "--mesh", "mixed", "--regions", "saved.npy", "-o", "c.ply"], 0).check();
    assert_eq!(std::fs::read(d.join("a.ply")).unwrap(), std::fs::read(d.join("b.ply")).unwrap());
    assert_eq!(std::fs::read(d.join("a.ply")).unwrap(), std::fs::read(d.join("c.ply")).unwrap());
    let mut nan = f8(&vec![1.0; 30 * 60]);
    nan[8 * 61..8 * 62].copy_from_slice(&f64::NAN.to_le_bytes());
    std::fs::write(d.join("nan.npy"), npy("<f8", "(30, 60)", &nan)).unwrap();
    Case::new("regions-nan-label", &d, &["reconstruct", "s.txt", "--mesh", "mixed", "--regions", "nan.npy", "-o", "n.ply"], 1)
        .says(&["nan.npy: region label at (row 1, column 1) is NaN"])
        .leaves_none(&["n.ply"])
        .check();
}

#[test]
fn virtual_scans_that_cannot_be_reconstructed_are_refused() {
    let d = tmpdir("hostile-scan");
    small(&d);
    Case::new("scan-make-mesh", &d, &["reconstruct", "s.txt", "-o", "m.stl"], 0).check();
    Case::new("scan-scale-1e300", &d, &["scan", "m.stl", "--rows", "3", "--cols", "8", "--scale", "1e300", "-o", "a.npy"], 1)
        .says(&["no ray hit the mesh", "--scale"])
        .leaves_none(&["a.npy", "a.json", "a.frame.json"])
        .check();
    Case::new("scan-z-range-missing-the-mesh", &d, &["scan", "m.stl", "--rows", "3", "--cols", "8", "--z-range", "100,200", "-o", "a.npy"], 1)
        .says(&["no ray hit the mesh", "--z-range"])
        .leaves_none(&["a.npy"])
        .check();
    Case::new("scan-z-range-1e300", &d, &["scan", "m.stl", "--rows", "3", "--cols", "8", "--z-range", "0,1e300", "-o", "a.npy"], 1).leaves_none(&["a.npy"]).check();
    Case::new("scan-noise-nan", &d, &["scan", "m.stl", "--rows", "3", "--cols", "8", "--noise", "nan", "-o", "a.npy"], 1).says(&["noise sigma"]).leaves_none(&["a.npy"]).check();
    Case::new("scan-one-row", &d, &["scan", "m.stl", "--rows", "1", "--cols", "8", "-o", "a.npy"], 1).says(&["at least 2 rows"]).leaves_none(&["a.npy"]).check();
    Case::new("scan-theta0-1e300", &d, &["scan", "m.stl", "--rows", "3", "--cols", "8", "--theta0", "1e300", "-o", "a.npy"], 0).leaves(&["a.npy"]).check();
    Case::new("scan-theta0-1e300-reconstruct", &d, &["reconstruct", "a.npy", "-o", "a.ply"], 0).leaves(&["a.ply"]).check();
}

#[test]
fn meshing_flags_with_unusable_values_are_refused() {
    let d = tmpdir("hostile-mesh-flags");
    small(&d);
    for (name, flags, says) in [
        ("hex-below-nan", &["--mesh", "mixed", "--hex-below", "nan"][..], "--hex-below: the curvature threshold must be a finite number ≥ 0"),
        ("hex-below-negative", &["--mesh", "mixed", "--hex-below", "-1"][..], "got -1"),
        ("resample-negative", &["--resample", "-1,2"][..], "--resample: expected K,M with positive integers, got '-1,2'"),
        ("resample-zero", &["--resample", "0,1"][..], "resampling factors must be at least 1"),
        ("watermark-not-hex", &["--mesh", "hex", "--watermark", "zz"][..], "not an even number of hexadecimal digits"),
        ("watermark-on-quads", &["--watermark", "ab"][..], "use --mesh hex"),
        ("voids-constant-nan", &["--voids", "constant:nan"][..], "constant void radius must be a positive number"),
        ("voids-unknown-policy", &["--voids", "guess"][..], "unknown void policy 'guess'"),
        ("resample-mode-unknown", &["--resample", "2,1", "--resample-mode", "foo"][..], "unknown resample mode 'foo'"),
        ("tri-alt-interlaced", &["--sampling", "interlaced", "--mesh", "tri-alt"][..], "needs sequential sampling"),
        ("sector-wider-than-a-turn", &["--closure", "sector", "--theta-step", "179"][..], "more than a full turn"),
        ("mixed-without-regions", &["--mesh", "mixed"][..], "needs a region choice"),
    ] {
        let mut args = vec!["reconstruct", "s.txt", "-o", "x.ply"];
        args.extend_from_slice(flags);
        Case::new(name, &d, &args, 1).says(&[says]).leaves_none(&["x.ply"]).check();
    }
}

#[test]
fn default_files_hold_triangles_and_polygons_come_on_request() {
    let d = tmpdir("hostile-faces");
    let row = vec!["10"; 60].join(" ");
    std::fs::write(d.join("s.txt"), format!("{row}\n").repeat(30)).unwrap();
    // Default: triangles in every format (common readers refuse or misread mixed polygons).
    Case::new("default-ply-triangles", &d, &["reconstruct", "s.txt", "-o", "t.ply", "--report", "t-report.json"], 0).check();
    let r = report(&d, "t-report.json");
    assert_eq!(r["output_faces"], "triangles");
    let c = checked(&d, "t.ply");
    assert_eq!(c["faces"], r["triangles"]);
    assert_eq!(c["faces_by_sides"], serde_json::json!([[3, r["triangles"].as_u64().unwrap()]]));
    // On request: the organized quads.
    Case::new("faces-polygons-ply", &d, &["reconstruct", "s.txt", "--faces", "polygons", "-o", "p.ply", "--report", "p-report.json"], 0).check();
    let r = report(&d, "p-report.json");
    assert_eq!(r["output_faces"], "polygons");
    assert_eq!(checked(&d, "p.ply")["faces"], r["faces"]);
    // A watermark asks for the polygons it lives in, and reads back.
    Case::new("watermark-obj-polygons", &d, &["reconstruct", "s.txt", "--mesh", "hex", "--watermark", "c0ffee", "-o", "w.obj"], 0).check();
    let o = Case::new("watermark-read-back", &d, &["watermark", "read", "w.obj"], 0).check();
    assert_eq!(o.stdout.trim(), "c0ffee");
    Case::new("watermark-faces-triangles", &d, &["reconstruct", "s.txt", "--mesh", "hex", "--watermark", "c0ffee", "--faces", "triangles", "-o", "wt.obj"], 0)
        .says(&["warning: wt.obj: --faces triangles fans the watermark's hexagons"])
        .check();
    Case::new("watermark-read-triangles", &d, &["watermark", "read", "wt.obj"], 1).says(&["no watermark found"]).check();
    Case::new("faces-polygons-into-stl", &d, &["reconstruct", "s.txt", "--faces", "polygons", "-o", "p.stl"], 0).says(&["STL holds triangles only"]).check();
    Case::new("cap-polygon-in-triangle-file", &d, &["reconstruct", "s.txt", "--cap", "polygon", "-o", "cp.obj"], 0).says(&["add --faces polygons"]).check();
}
