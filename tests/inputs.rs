//! Real scanner inputs through the CLI: the Cyberware head `fran_cut`, the FabScan duck
//! point cloud (GPL-2, not vendored: `ORGMESH_DUCK`, skipped by name without it), depth images
//! and malformed files of each format.

mod common;
use common::{duck, fran_dump, real};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_orgmesh")).args(args).output().unwrap()
}

fn tmpdir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("inputs-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ok(o: &Output) {
    assert!(o.status.success(), "stdout {}\nstderr {}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
}

fn report(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Reconstructs `input` (object mode) to PLY, checks the report and `orgmesh check`.
fn solid(input: &Path, extra: &[&str], d: &Path, name: &str) -> serde_json::Value {
    let out = d.join(format!("{name}.ply"));
    let rep = d.join(format!("{name}.json"));
    let mut args = vec!["reconstruct", input.to_str().unwrap(), "--mode", "object", "-o", out.to_str().unwrap(), "--report", rep.to_str().unwrap()];
    args.extend(extra);
    ok(&run(&args));
    let r = report(&rep);
    assert_eq!(r["condition"], "solid", "{r}");
    assert_eq!(r["components"], 1, "{r}");
    assert_eq!(r["euler"], 2, "{r}");
    let c = run(&["check", out.to_str().unwrap(), "--json"]);
    ok(&c);
    let cr: serde_json::Value = serde_json::from_slice(&c.stdout).unwrap();
    assert_eq!(cr["solid"], true);
    r
}

fn text_rows(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path).unwrap().lines().filter(|l| !l.starts_with('#') && !l.trim().is_empty()).map(|l| l.split_whitespace().map(String::from).collect()).collect()
}

#[test]
fn fran_cut_decodes_to_the_probe_dump_and_reconstructs() {
    let d = tmpdir("fran");
    let fran = real("cyberware-fran/fran_cut");
    // Decoded radii written as shortest round-trip text; the probe dump has `%.3f` (µm / 1000),
    // derived by the test harness's own decoder and checked against the probe's bytes.
    let txt = d.join("fran.txt");
    ok(&run(&["import", fran.to_str().unwrap(), "-o", txt.to_str().unwrap()]));
    let ours = text_rows(&txt);
    let dump = text_rows(&fran_dump());
    assert_eq!((ours.len(), ours[0].len()), (512, 512));
    assert_eq!((dump.len(), dump[0].len()), (512, 512));
    let mut valid = 0;
    for i in 0..512 {
        for j in 0..512 {
            // The dump's column is the longitude lg; ours reverse it (j = 511 − lg) so θ turns
            // counter-clockwise as orgmesh's does.
            let (a, b) = (&ours[i][j], &dump[i][511 - j]);
            if b == "nan" {
                assert_eq!(a, "nan", "void mask differs at ({i},{j})");
                continue;
            }
            valid += 1;
            let x: f64 = a.parse().unwrap();
            let y: f64 = b.parse().unwrap();
            // Exact where valid: the same f64 (both are the nearest double to µm/1000), and
            // so the same text when formatted like the dump.
            assert_eq!(x.to_bits(), y.to_bits(), "({i},{j}): {a} vs {b}");
            assert_eq!(format!("{x:.3}"), *b);
        }
    }
    assert_eq!(512 * 512 - valid, 146_980, "voids");
    let side = report(&d.join("fran.json"));
    assert!((side["z_step"].as_f64().unwrap() - 0.8).abs() < 1e-12, "{side}");
    assert_eq!(side["units"], "mm");

    let r = solid(&fran, &[], &d, "fran-object");
    assert_eq!(r["closure"], "full");
    assert_eq!(r["voids_in"], 146_980);
    assert_eq!(r["rows"], 314, "all-void rows trimmed: {r}");
    let v = r["volume"].as_f64().unwrap();
    // A head and neck: a few litres.
    assert!((3e6..1.2e7).contains(&v), "volume {v} mm³");

    // The window is the face: LT 119..=314 × LG 180..=314, a sector with no voids.
    let w = solid(&fran, &["--window"], &d, "fran-window");
    assert_eq!((w["rows"].as_u64(), w["cols"].as_u64()), (Some(196), Some(135)), "{w}");
    assert_eq!(w["closure"], "sector");
    assert_eq!(w["voids_in"], 0);
    assert!(w["volume"].as_f64().unwrap() < v);
}

#[test]
fn duck_point_cloud_bins_into_a_solid() {
    let Some(duck) = duck("duck_point_cloud_bins_into_a_solid") else { return };
    let d = tmpdir("duck");
    let r = solid(&duck, &[], &d, "duck-cloud");
    assert_eq!(r["closure"], "full");
    let (rows, cols) = (r["rows"].as_u64().unwrap(), r["cols"].as_u64().unwrap());
    // About 4 points per bin by default.
    let per_bin = 52_782.0 / (rows * cols) as f64;
    assert!((3.0..5.0).contains(&per_bin), "{per_bin} points per bin");
    let v = r["volume"].as_f64().unwrap();
    assert!((1e5..4e5).contains(&v), "volume {v} mm³");

    // import writes the matrix, sidecar, colour and counts; reconstructing that gives the
    // same solid.
    let npy = d.join("duck.npy");
    ok(&run(&["import", duck.to_str().unwrap(), "-o", npy.to_str().unwrap()]));
    let side = report(&d.join("duck.json"));
    assert_eq!(side["rgb"], "duck.rgb.npy", "{side}");
    assert!(d.join("duck.counts.npy").is_file() && d.join("duck.rgb.npy").is_file());
    let again = solid(&npy, &[], &d, "duck-from-npy");
    assert!((again["volume"].as_f64().unwrap() - v).abs() <= 1e-9 * v);

    // Explicit steps, and the axis fit reports its residual.
    let s = solid(&duck, &["--theta-step", "3", "--z-step", "2"], &d, "duck-steps");
    assert_eq!(s["cols"], 120);
    let out = d.join("duck-fit.stl");
    let o = run(&["reconstruct", duck.to_str().unwrap(), "--axis-fit", "-o", out.to_str().unwrap()]);
    ok(&o);
    assert!(String::from_utf8_lossy(&o.stderr).contains("RMS radial residual"));
}

#[test]
fn depth_png_round_trip_reconstructs() {
    let d = tmpdir("depth");
    let fran = real("cyberware-fran/fran_cut");
    let png = d.join("fran.png");
    ok(&run(&["import", fran.to_str().unwrap(), "--window", "-o", png.to_str().unwrap()]));
    let side = report(&d.join("fran.json"));
    assert!(side["depth_scale"].as_f64().unwrap() > 0.0, "{side}");
    let a = solid(&png, &[], &d, "from-png");
    let b = solid(&fran, &["--window"], &d, "from-cyb");
    let (va, vb) = (a["volume"].as_f64().unwrap(), b["volume"].as_f64().unwrap());
    // 16-bit quantisation of a ~150 mm range: relative volume error far below 1e-3.
    assert!((va - vb).abs() < 1e-3 * vb, "{va} vs {vb}");
}

#[test]
fn malformed_scanner_files_give_one_line_errors() {
    let d = tmpdir("malformed");
    let good = std::fs::read(real("cyberware-fran/fran_cut")).unwrap();
    let space = String::from_utf8_lossy(&good[..255]).replace("SPACE=CYLINDRICAL", "SPACE=CARTESIAN  ");
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("trunc.cyb", good[..100_000].to_vec(), "truncated"),
        ("space.cyb", [space.as_bytes(), &good[255..]].concat(), "SPACE=CARTESIAN"),
        ("absurd.cyb", String::from_utf8_lossy(&good[..255]).replace("NLT=512", "NLT=99999").into_bytes(), "NLT"),
        ("bad.pcd", b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n1 2 3\n".to_vec(), "SIZE has 2 entries"),
        ("bad.xyz", b"1 2 3\n4 5\n".to_vec(), "line 2"),
        ("empty.ply", b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n".to_vec(), "truncated"),
        ("bad.png", b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR".to_vec(), "PNG"),
    ];
    for (name, bytes, needle) in cases {
        let input = d.join(name);
        std::fs::write(&input, bytes).unwrap();
        let out = d.join(format!("{name}.stl"));
        let o = run(&["reconstruct", input.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: a malformed scanner file is unreadable");
        assert_eq!(err.trim().lines().count(), 1, "{name}: {err}");
        assert!(err.starts_with("error: ") && err.contains(name) && err.contains(needle), "{name}: {needle:?} not in {err}");
        assert!(!out.exists());
    }
}
