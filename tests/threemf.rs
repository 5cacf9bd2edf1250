//! 3MF through the command line: the commands that write a model write it by extension, the
//! scan's units become the model unit, `check` and `scan` read it back.

mod common;
use common::tmpdir;
use orgmesh::io::threemf::read_3mf_bytes;
use orgmesh::io::{ReadLimits, Unit};
use std::path::Path;
use std::process::{Command, Output};

fn run(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_orgmesh")).current_dir(dir).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn report(dir: &Path, name: &str) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join(name)).unwrap()).unwrap()
}

/// A small full-turn text scan (8 columns, 3 rows) with an optional sidecar.
fn small_scan(dir: &Path, name: &str, sidecar: Option<&str>) {
    std::fs::write(dir.join(format!("{name}.txt")), "10 11 12 11 10 11 12 11\n10 10 10 10 10 10 10 10\n9 9 9 9 9 9 9 9\n").unwrap();
    if let Some(s) = sidecar {
        std::fs::write(dir.join(format!("{name}.json")), s).unwrap();
    }
}

#[test]
fn demo_writes_a_3mf_that_check_and_scan_read() {
    let d = tmpdir("threemf-demo");
    let o = run(&d, &["demo", "-o", "d.3mf", "--report", "d.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = report(&d, "d.json");
    assert_eq!(r["output_faces"], "triangles");
    let m = read_3mf_bytes(&std::fs::read(d.join("d.3mf")).unwrap(), &ReadLimits::default()).unwrap();
    assert_eq!((m.unit, m.parts.len()), (Unit::Millimeter, 1));
    let part = &m.parts[0];
    assert_eq!(part.faces.len() as u64, r["triangles"].as_u64().unwrap());
    assert!(part.colors.is_some(), "the demo scan's RGB is in the file");
    let o = run(&d, &["check", "d.3mf", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let c: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(c["solid"], true);
    let (got, want) = (c["volume"].as_f64().unwrap(), r["triangulated_volume"].as_f64().unwrap());
    assert!(((got - want) / want).abs() <= 1e-12, "check volume {got} vs report {want}");
    let o = run(&d, &["scan", "d.3mf", "--rows", "8", "--cols", "16", "-o", "v.npy"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The same run twice gives the same bytes.
    let first = std::fs::read(d.join("d.3mf")).unwrap();
    assert!(run(&d, &["demo", "-o", "d.3mf"]).status.success());
    assert_eq!(first, std::fs::read(d.join("d.3mf")).unwrap());
}

#[test]
fn the_scan_units_are_the_model_unit_and_unknown_units_are_refused() {
    let d = tmpdir("threemf-units");
    small_scan(&d, "inches", Some(r#"{"units": "in"}"#));
    let o = run(&d, &["reconstruct", "inches.txt", "-o", "inches.3mf", "--report", "inches.report.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = read_3mf_bytes(&std::fs::read(d.join("inches.3mf")).unwrap(), &ReadLimits::default()).unwrap();
    assert_eq!(m.unit, Unit::Inch);
    assert_eq!(report(&d, "inches.report.json")["units"], "in");
    small_scan(&d, "pixels", Some(r#"{"units": "px"}"#));
    let o = run(&d, &["reconstruct", "pixels.txt", "-o", "pixels.3mf", "--report", "pixels.report.json"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.starts_with("error: pixels.3mf: units \"px\" have no 3MF unit"), "{e}");
    assert!(!d.join("pixels.3mf").exists() && !d.join("pixels.report.json").exists(), "output left behind");
    // Other formats carry no unit: the same scan writes a PLY.
    assert!(run(&d, &["reconstruct", "pixels.txt", "-o", "pixels.ply"]).status.success());
}

#[test]
fn flags_that_3mf_cannot_honour_are_said() {
    let d = tmpdir("threemf-flags");
    small_scan(&d, "s", None);
    let o = run(&d, &["reconstruct", "s.txt", "--faces", "polygons", "--ascii", "-o", "s.3mf", "--report", "s.report.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("s.3mf: 3MF holds triangles only; --faces polygons applies to OBJ, PLY and OFF"), "{e}");
    assert!(e.contains("--ascii applies to STL and PLY; s.3mf is 3MF"), "{e}");
    assert_eq!(report(&d, "s.report.json")["output_faces"], "triangles");
    // Rows 0.1 apart at 1e7: exact in the file, but float32 readers merge them; said, and
    // written unshifted (no stl_offset).
    let o = run(&d, &["reconstruct", "s.txt", "--z0", "1e7", "--z-step", "0.1", "-o", "far.3mf", "--report", "far.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("far.3mf: 3MF holds these coordinates exactly, but readers that keep float32"), "{}", stderr(&o));
    assert!(report(&d, "far.json").get("stl_offset").is_none());
    let m = read_3mf_bytes(&std::fs::read(d.join("far.3mf")).unwrap(), &ReadLimits::default()).unwrap();
    let zs: std::collections::BTreeSet<u64> = m.parts[0].positions.iter().map(|p| p[2].to_bits()).collect();
    assert!(zs.contains(&1e7f64.to_bits()) && zs.contains(&(1e7 + 0.1f64).to_bits()), "{zs:?}");
}
