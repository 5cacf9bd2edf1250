//! The command line as users script it: malformed inputs, determinism, the real scan.

mod common;
use common::{f8, fran_dump, npy, tmpdir};
use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_orgmesh"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

/// The real scan as text: the probe's dump of the vendored fran_cut (tests/common/real.rs).
fn fran() -> PathBuf {
    fran_dump()
}

#[test]
fn malformed_inputs_give_one_clear_error_and_no_output() {
    let d = tmpdir("malformed");
    let good_row = "10 10 10 10\n";
    let cases: Vec<(&str, Vec<u8>, Vec<&str>, &str)> = vec![
        ("ragged.txt", format!("{good_row}{good_row}10 10 10\n").into_bytes(), vec![], "line 3"),
        ("text.txt", format!("{good_row}10 ten 10 10\n{good_row}").into_bytes(), vec![], "ten"),
        ("empty.txt", Vec::new(), vec![], "empty.txt"),
        ("comments-only.txt", b"# nothing here\n\n".to_vec(), vec![], "comments-only.txt"),
        ("zero-rows.npy", npy("<f8", "(0, 5)", &[]), vec![], "zero-rows.npy"),
        ("all-void.txt", b"nan nan nan\nnan nan nan\nnan -1 0\n".to_vec(), vec![], "void"),
        ("truncated.npy", npy("<f8", "(4, 4)", &f8(&[1.0; 10])), vec![], "truncated.npy"),
        ("int16.npy", npy("<i2", "(2, 3)", &[0u8; 12]), vec![], "<i2"),
        ("absurd.npy", npy("<f8", "(4000000000, 4000000000)", &f8(&[1.0; 4])), vec![], "absurd.npy"),
        ("three-d.npy", npy("<f8", "(2, 2, 2)", &f8(&[1.0; 8])), vec![], "three-d.npy"),
        ("not-npy.npy", b"\x93NUMPX garbage".to_vec(), vec![], "not-npy.npy"),
        ("zstep.txt", format!("{good_row}{good_row}").into_bytes(), vec!["--z-step", "0"], "z step"),
        ("tstep.txt", format!("{good_row}{good_row}").into_bytes(), vec!["--theta-step", "-2"], "theta step"),
        ("overlap.txt", format!("{good_row}{good_row}").into_bytes(), vec!["--theta-step", "150"], "full turn"),
        ("one-row.txt", good_row.as_bytes().to_vec(), vec![], "row"),
        ("voids-error.txt", b"1 2 3\n1 nan 3\n1 2 3\n".to_vec(), vec!["--voids", "error"], "row 1, column 1"),
        ("badmeta.txt", format!("{good_row}{good_row}").into_bytes(), vec!["--meta", "BADMETA"], "badmeta.json"),
    ];
    std::fs::write(d.join("badmeta.json"), "{\"theta_step_deg\": 10,\n \"zstep\": 3}\n").unwrap();
    for (name, bytes, extra, needle) in cases {
        let input = d.join(name);
        std::fs::write(&input, bytes).unwrap();
        let out = d.join(format!("{name}.stl"));
        let report = d.join(format!("{name}.json.report"));
        let mut args = vec!["reconstruct".to_string(), input.display().to_string(), "-o".into(), out.display().to_string()];
        args.extend(["--report".to_string(), report.display().to_string()]);
        for e in &extra {
            args.push(if *e == "BADMETA" { d.join("badmeta.json").display().to_string() } else { e.to_string() });
        }
        let o = bin().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        // Exit code 2: the file cannot be read as what it claims to be; 1: it was read, and with
        // its metadata and the flags it is not a scan that reconstructs.
        let want = if matches!(name, "all-void.txt" | "zstep.txt" | "tstep.txt" | "overlap.txt" | "one-row.txt" | "voids-error.txt") { 1 } else { 2 };
        assert_eq!(o.status.code(), Some(want), "{name}: stderr {err}");
        assert_eq!(err.trim().lines().count(), 1, "{name}: one line expected, got {err}");
        assert!(err.starts_with("error: "), "{name}: {err}");
        assert!(err.contains(needle), "{name}: '{needle}' not in: {err}");
        assert!(!out.exists() && !report.exists(), "{name}: output left behind");
        let leftovers: Vec<_> = std::fs::read_dir(&d).unwrap().filter_map(|e| e.ok()).filter(|e| e.file_name().to_string_lossy().contains(".tmp")).collect();
        assert!(leftovers.is_empty(), "{name}: temporary files left: {leftovers:?}");
    }
}

#[test]
fn unknown_output_format_is_refused_before_work() {
    let d = tmpdir("fmt");
    std::fs::write(d.join("s.txt"), "1 1 1\n1 1 1\n").unwrap();
    let o = run(&["reconstruct", d.join("s.txt").to_str().unwrap(), "-o", d.join("s.xyz").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown output format"));
}

#[test]
fn output_is_byte_identical_across_runs_and_thread_counts() {
    let d = tmpdir("determinism");
    for ext in ["stl", "ply", "obj", "off"] {
        let mut first: Option<Vec<u8>> = None;
        for threads in ["1", "2", "2"] {
            let out = d.join(format!("fran-{threads}.{ext}"));
            let o = bin()
                .env("RAYON_NUM_THREADS", threads)
                .args(["reconstruct", fran().to_str().unwrap(), "--z-step", "0.8", "--mode", "scene", "--mesh", "tri-alt", "-o", out.to_str().unwrap()])
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let bytes = std::fs::read(&out).unwrap();
            match &first {
                None => first = Some(bytes),
                Some(f) => assert!(f == &bytes, "{ext} differs with {threads} threads"),
            }
        }
    }
}

#[test]
fn fran_reconstructs_to_one_watertight_solid() {
    let d = tmpdir("fran");
    for mode in ["object", "scene"] {
        let out = d.join(format!("fran-{mode}.ply"));
        let report = d.join(format!("fran-{mode}.json"));
        let o = run(&[
            "reconstruct",
            fran().to_str().unwrap(),
            "--z-step",
            "0.8",
            "--mode",
            mode,
            "-o",
            out.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
            "--elements",
            d.join(format!("fran-{mode}.vtu")).to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        assert_eq!(r["closed"], true);
        assert_eq!(r["oriented"], true);
        assert_eq!(r["manifold"], true);
        assert_eq!(r["components"], 1);
        assert_eq!(r["closure"], "full");
        assert!(r["volume"].as_f64().unwrap() > 0.0);
        assert_eq!(r["voids_in"], 146_980, "{r}");
        assert!(r["voids_filled"].as_u64().unwrap() > 40_000, "{r}");
        assert_eq!(r["euler"], if mode == "object" { 2 } else { 0 });
        for key in ["rows", "cols", "vertices", "faces", "faces_by_sides", "area", "seconds"] {
            assert!(!r[key].is_null(), "report lacks {key}");
        }
        // The exported file checks as a solid with the same volume.
        let c = run(&["check", out.to_str().unwrap(), "--json"]);
        assert!(c.status.success(), "{}", String::from_utf8_lossy(&c.stdout));
        let cr: serde_json::Value = serde_json::from_slice(&c.stdout).unwrap();
        let (v1, v2) = (cr["volume"].as_f64().unwrap(), r["volume"].as_f64().unwrap());
        assert!((v1 - v2).abs() <= 1e-9 * v2, "{v1} vs {v2}");
    }
}

#[test]
fn check_rejects_broken_meshes_with_exit_3() {
    let d = tmpdir("check");
    // Inside-out tetrahedron.
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 2 3 4\nf 3 1 4\n";
    std::fs::write(d.join("tet.obj"), obj).unwrap();
    let o = run(&["check", d.join("tet.obj").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stdout));
    let good = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n";
    std::fs::write(d.join("good.obj"), good).unwrap();
    let o = run(&["check", d.join("good.obj").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stdout));
    let o = run(&["check", d.join("missing.obj").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn demo_runs_without_files() {
    let d = tmpdir("demo");
    let out = d.join("demo.stl");
    let o = run(&["demo", "-o", out.to_str().unwrap(), "--report", d.join("demo.json").to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let c = run(&["check", out.to_str().unwrap()]);
    assert!(c.status.success(), "{}", String::from_utf8_lossy(&c.stdout));
}
