//! Faceted STEP: the B-rep of a reconstruction keeps its volume exactly, merges what is
//! coplanar, splits what is not, stays within its face budget, and is written with a header
//! CAD readers accept. With `ORGMESH_STEP_DIR` set, every file is also written there with its
//! report (`NAME.step.report.json`) for `verify/check_step.py` (raw orientation, FreeCAD,
//! cadquery).

mod common;

use orgmesh::brep::{faceted_solid, FacetedError, FacetedOptions};
use orgmesh::io::step::{file_scale, write_step_solids, StepMeta};
use orgmesh::io::Unit;
use orgmesh::{reconstruct, synth, MeshKind, Mode, ReconstructOptions, Scan};
use std::path::PathBuf;

fn dump(name: &str, scan: &Scan, opts: &ReconstructOptions) -> (orgmesh::Reconstruction, orgmesh::brep::FacetedBrep, Vec<u8>) {
    let rec = reconstruct(scan, opts).unwrap();
    let brep = faceted_solid(&rec.mesh, &FacetedOptions::default()).unwrap();
    let meta = StepMeta { name: name.into(), file_name: format!("{name}.step"), time_stamp: "2026-12-16T00:00:00".into(), ..StepMeta::default() };
    let mut bytes = Vec::new();
    write_step_solids(&mut bytes, &brep.solids, &meta).unwrap();
    if let Some(dir) = std::env::var_os("ORGMESH_STEP_DIR").map(PathBuf::from) {
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(format!("{name}.step")), &bytes).unwrap();
        let report = serde_json::json!({ "step": brep.figures(Unit::Millimeter), "volume": rec.report.volume });
        std::fs::write(dir.join(format!("{name}.step.report.json")), report.to_string()).unwrap();
    }
    (rec, brep, bytes)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn profile(z: f64) -> f64 {
    20.0 + 6.0 * (z / 15.0).sin()
}

#[test]
fn revolution_60x96_is_one_planar_face_per_quad_and_exact() {
    let scan = synth::sample(60, 96, 0.0, 90.0, None, |_, z| profile(z));
    let (rec, b, bytes) = dump("revolution-60x96-object", &scan, &ReconstructOptions::default());
    // Surface-of-revolution quads are planar: 59 × 96 sheet faces and the two caps merged
    // from their fans.
    assert_eq!((b.faces, b.split_polygons, b.merged_faces, b.solids.len()), (59 * 96 + 2, 0, 2, 1));
    let exact = synth::revolution_volume(60, 96, 0.0, 90.0, None, profile);
    assert!(rel(b.volume, exact) < 1e-12, "{} vs frusta {exact}", b.volume);
    assert!(rel(b.volume, rec.report.volume) < 1e-12);
    let text = String::from_utf8(bytes).unwrap();
    assert!(text.contains("FILE_SCHEMA(('AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }'));"));
    assert_eq!(text.matches("= ADVANCED_FACE(").count(), b.faces);
    assert!(!text.contains("FACE_SURFACE"));
    assert_eq!(text.matches("= MANIFOLD_SOLID_BREP(").count(), 1);
    assert!(text.contains("SI_UNIT(.MILLI.,.METRE.)"));
}

#[test]
fn sector_walls_are_one_face_each() {
    let scan = synth::sample(40, 25, 0.0, 60.0, Some(120.0), |_, z| profile(z));
    let (rec, b, _) = dump("revolution-sector-object", &scan, &ReconstructOptions::default());
    assert_eq!((b.faces, b.split_polygons, b.merged_faces), (39 * 24 + 4, 0, 4));
    let exact = synth::revolution_volume(40, 25, 0.0, 60.0, Some(120.0), profile);
    assert!(rel(b.volume, exact) < 1e-12 && rel(b.volume, rec.report.volume) < 1e-12);
}

#[test]
fn scene_mode_splits_its_curved_sheet_and_keeps_the_volume() {
    let scan = synth::sample(30, 48, -8.0, 8.0, None, |t, z| synth::ellipsoid_radius(14.0, 10.0, 12.0, 1.5, t, z));
    let opts = ReconstructOptions { mode: Mode::Scene, ..ReconstructOptions::default() };
    let (rec, b, _) = dump("ellipsoid-scene", &scan, &opts);
    // The measured sheet is curved both ways: every quad splits but those of the band that
    // straddles z = 0 (mirror-symmetric, so planar); the cut-off cylinder's quads are planar and each
    // column of them lies in one plane (48 faces), each annular cap is one face with a hole.
    assert_eq!(b.split_polygons, 28 * 48);
    assert_eq!(b.faces, 2 * 28 * 48 + 48 + 48 + 2);
    assert_eq!(b.merged_faces, 48 + 2);
    assert!(rel(b.volume, rec.triangulated.volume) < 1e-12, "{} vs {}", b.volume, rec.triangulated.volume);
}

#[test]
fn hexagons_and_sectors_of_every_kind_stay_closed() {
    let scan = synth::sample(21, 17, 0.0, 30.0, Some(90.0), |t, z| 15.0 + 2.0 * (3.0 * t).cos() + z / 10.0);
    for kind in [MeshKind::Quad, MeshKind::Tri, MeshKind::Hex, MeshKind::Rhombus, MeshKind::Trapezoid] {
        for mode in [Mode::Object, Mode::Scene] {
            let opts = ReconstructOptions { mode, kind, ..ReconstructOptions::default() };
            let (rec, b, _) = dump(&format!("lobed-sector-{}-{}", if mode == Mode::Object { "object" } else { "scene" }, kind.name()), &scan, &opts);
            assert!(rel(b.volume, rec.triangulated.volume) < 1e-11, "{kind:?} {mode:?}: {} vs {}", b.volume, rec.triangulated.volume);
            assert_eq!(b.solids.len(), 1);
        }
    }
}

#[test]
fn fran_is_over_the_face_budget_and_says_what_to_do() {
    let path = common::real("cyberware-fran/fran_cut");
    let scan = orgmesh::io::scan_file::read_scan_with(&path, None, &Default::default(), &Default::default()).unwrap().0;
    let rec = reconstruct(&scan, &ReconstructOptions::default()).unwrap();
    let e = faceted_solid(&rec.mesh, &FacetedOptions::default()).unwrap_err();
    let FacetedError::TooManyFaces { faces, budget } = e else { panic!("{e}") };
    assert_eq!(budget, 20_000);
    assert!(faces > 100_000, "{faces}");
    assert!(e.to_string().contains("--step smooth"), "{e}");
}

#[test]
fn inch_scans_are_written_in_millimetres() {
    let scan = synth::sample(6, 8, 0.0, 2.0, None, |_, _| 1.0);
    let rec = reconstruct(&scan, &ReconstructOptions::default()).unwrap();
    let b = faceted_solid(&rec.mesh, &FacetedOptions::default()).unwrap();
    let mut bytes = Vec::new();
    write_step_solids(&mut bytes, &b.solids, &StepMeta { unit: Unit::Inch, ..StepMeta::default() }).unwrap();
    let text = String::from_utf8(bytes).unwrap();
    assert!(text.contains("SI_UNIT(.MILLI.,.METRE.)"));
    assert_eq!(file_scale(Unit::Inch), 25.4);
    // A unit-radius octagon prism, 2 in tall: a vertex at x = 25.4 mm.
    assert!(text.contains("CARTESIAN_POINT('', (25.4, 0.0, 0.0))") || text.contains("(25.4, "), "{}", &text[..2000.min(text.len())]);
    let f = b.figures(Unit::Inch);
    assert!((f.volume - b.volume * 25.4f64.powi(3)).abs() < 1e-9);
    assert_eq!(f.unit, "mm");
}

// ---- the command line ----

use common::{tmpdir, Case};

fn small_scan(dir: &std::path::Path, name: &str, sidecar: &str) {
    std::fs::write(dir.join(format!("{name}.txt")), "10 11 12 11 10 11 12 11\n10 10 10 10 10 10 10 10\n9 9 9 9 9 9 9 9\n").unwrap();
    std::fs::write(dir.join(format!("{name}.json")), sidecar).unwrap();
}

#[test]
fn reconstruct_writes_step_by_extension_with_its_figures() {
    let d = tmpdir("step-cli");
    let fixture = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/revolution.npy");
    Case::new("step_reconstruct", &d, &["reconstruct", fixture, "-o", "r.step", "--report", "r.json"], 0).leaves(&["r.step", "r.json"]).check();
    let rep: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("r.json")).unwrap()).unwrap();
    let step = &rep["step"];
    assert_eq!(step["kind"], "faceted");
    assert_eq!(step["faces"], 32 * 64 + 2);
    assert!(rel(step["volume"].as_f64().unwrap(), rep["triangulated_volume"].as_f64().unwrap()) < 1e-12);
    let text = std::fs::read_to_string(d.join("r.step")).unwrap();
    assert!(text.starts_with("ISO-10303-21;\nHEADER;\n") && text.ends_with("ENDSEC;\nEND-ISO-10303-21;\n"));
    assert!(text.contains("#7 = PRODUCT('r','r',"));
    // `.stp` is STEP too, and SOURCE_DATE_EPOCH fixes the time stamp: two runs, same bytes.
    for name in ["a.stp", "b.stp"] {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_orgmesh")).current_dir(&d).env("SOURCE_DATE_EPOCH", "1781049600").args(["reconstruct", fixture, "-o", name]).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (a, b) = (std::fs::read_to_string(d.join("a.stp")).unwrap(), std::fs::read_to_string(d.join("b.stp")).unwrap());
    assert!(a.contains("'2026-06-10T00:00:00'"));
    assert_eq!(a.replace("'a.stp'", "''").replace("PRODUCT('a','a'", "PRODUCT('b','b'"), b.replace("'b.stp'", "''"));
}

#[test]
fn over_budget_and_unitless_step_is_refused_before_writing() {
    let d = tmpdir("step-refusals");
    let fixture = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/revolution.npy");
    Case::new("step_over_face_budget", &d, &["reconstruct", fixture, "-o", "r.step", "--step-faces", "100", "--report", "r.json"], 1)
        .says(&["2050 faces, over the budget of 100", "--step smooth", "--step-faces 2050"])
        .leaves_none(&["r.step", "r.json"])
        .check();
    small_scan(&d, "pixels", r#"{"units": "px"}"#);
    Case::new("step_unknown_unit", &d, &["reconstruct", "pixels.txt", "-o", "p.step"], 1).says(&["p.step: units \"px\" have no STEP length unit"]).leaves_none(&["p.step"]).check();
    small_scan(&d, "inches", r#"{"units": "in"}"#);
    Case::new("step_inch_scan", &d, &["reconstruct", "inches.txt", "-o", "i.step"], 0).leaves(&["i.step"]).check();
    assert!(std::fs::read_to_string(d.join("i.step")).unwrap().contains("SI_UNIT(.MILLI.,.METRE.)"));
}

#[test]
fn fragment_writes_one_step_solid_per_part() {
    let d = tmpdir("step-fragment");
    let f = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/revolution.npy");
    Case::new("step_fragment_modify", &d, &["modify", f, "--at", "16,32", "--op", "sine:8x12:+0.2", "-o", "bump.npy"], 0).leaves(&["bump.npy"]).check();
    Case::new("step_fragment", &d, &["fragment", "--original", f, "--restored", "bump.npy", "-o", "part.step", "--report", "part.json"], 0).leaves(&["part.step", "part.json"]).check();
    let rep: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("part.json")).unwrap()).unwrap();
    assert_eq!(rep["step"]["solids"], 1);
    assert!(rel(rep["step"]["volume"].as_f64().unwrap(), rep["triangulated_volume"].as_f64().unwrap()) < 1e-12);
    Case::new("fragment_refuses_fem_outputs", &d, &["fragment", "--original", f, "--restored", "bump.npy", "-o", "part.msh"], 1)
        .says(&["FEM and BEM meshes are written by `reconstruct`"])
        .leaves_none(&["part.msh"])
        .check();
}

#[test]
fn smooth_step_from_the_command_line() {
    let d = tmpdir("step-smooth-cli");
    let f = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/ellipsoid-sector.npy");
    Case::new("step_smooth", &d, &["reconstruct", f, "-o", "s.step", "--step", "smooth", "--net", "15x28", "--report", "s.json"], 0).leaves(&["s.step", "s.json"]).check();
    let rep: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("s.json")).unwrap()).unwrap();
    let s = &rep["step"];
    assert_eq!((s["kind"].as_str(), s["net"][0].as_u64(), s["net"][1].as_u64(), s["faces"].as_u64()), (Some("smooth"), Some(15), Some(28), Some(5)));
    // Sheet, two caps, two sector walls; the fit is close (measured 2.2e-3 mm on this 30×55 scan).
    assert!(s["max_dev"].as_f64().unwrap() < 5e-3, "{s}");
    assert!(rel(s["volume"].as_f64().unwrap(), rep["volume"].as_f64().unwrap()) < 1e-2);
    let text = std::fs::read_to_string(d.join("s.step")).unwrap();
    assert!(text.contains("B_SPLINE_SURFACE_WITH_KNOTS") && !text.contains("FACE_SURFACE"));
    // A coarse fit of a scan with depth jumps is said; --tolerance bounds it.
    let fran = common::real("cyberware-fran/fran_cut");
    let fran = fran.to_str().unwrap();
    Case::new("step_smooth_coarse_warns", &d, &["reconstruct", fran, "-o", "f.step", "--step", "smooth"], 0).says(&["warning: f.step: the smooth surface deviates up to", "give --tolerance MM"]).leaves(&["f.step"]).check();
    Case::new("step_smooth_flags_without_smooth", &d, &["reconstruct", f, "-o", "x.step", "--net", "10x20"], 1).says(&["add --step smooth"]).leaves_none(&["x.step"]).check();
    Case::new("step_smooth_bad_net", &d, &["reconstruct", f, "-o", "x.step", "--step", "smooth", "--net", "10"], 1).says(&["--net 10: expected ROWSxCOLS"]).leaves_none(&["x.step"]).check();
    Case::new("step_smooth_not_step_output", &d, &["reconstruct", f, "-o", "x.stl", "--step", "smooth"], 1).says(&["x.stl is not .step or .stp"]).leaves_none(&["x.stl"]).check();
    Case::new("step_smooth_bad_tolerance", &d, &["reconstruct", f, "-o", "x.step", "--step", "smooth", "--tolerance", "-1"], 1).says(&["--tolerance -1: expected a length > 0"]).leaves_none(&["x.step"]).check();
}
