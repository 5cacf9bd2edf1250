//! The conventions users expect of the command line: exit codes (0 ok, 1 an input or option
//! error, 2 an input file that cannot be read, 3 not a valid solid), `-` for standard output,
//! `--json` / `--quiet`, completions and `--version`.

mod common;
use common::{tmpdir, Case};
use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_orgmesh"))
}

fn revolution() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/revolution.npy")
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().unwrap()
}

#[test]
fn exit_codes_tell_unreadable_files_from_option_errors() {
    let d = tmpdir("conventions-codes");
    std::fs::copy(revolution(), d.join("r.npy")).unwrap();
    std::fs::write(d.join("bad.obj"), "v 0 0 0\nv 1 0 0\nf 1 2 9\n").unwrap();
    Case::new("conventions-missing-scan", &d, &["reconstruct", "missing.npy", "-o", "m.stl"], 2).says(&["missing.npy"]).leaves_none(&["m.stl"]).check();
    Case::new("conventions-malformed-mesh", &d, &["scan", "bad.obj", "--rows", "8", "--cols", "8", "-o", "v.npy"], 2).says(&["bad.obj"]).leaves_none(&["v.npy"]).check();
    Case::new("conventions-malformed-mesh-render", &d, &["render", "bad.obj", "-o", "v.png"], 2).says(&["bad.obj"]).leaves_none(&["v.png"]).check();
    Case::new("conventions-bad-option", &d, &["reconstruct", "r.npy", "-o", "m.stl", "--no-such-flag"], 1).says(&["--no-such-flag"]).leaves_none(&["m.stl"]).check();
    Case::new("conventions-bad-value", &d, &["reconstruct", "r.npy", "-o", "m.stl", "--voids", "sideways"], 1).says(&["--voids"]).leaves_none(&["m.stl"]).check();
    Case::new("conventions-stdout-without-format", &d, &["reconstruct", "r.npy", "-o", "-"], 1).says(&["--output-format"]).check();
    Case::new("conventions-stdout-twice", &d, &["reconstruct", "r.npy", "-o", "-", "--output-format", "stl", "--report", "-"], 1).says(&["same file"]).check();
    Case::new("conventions-stdout-not-offered", &d, &["reconstruct", "r.npy", "-o", "m.msh", "--elements", "-"], 1).leaves_none(&["m.msh"]).check();
    Case::new("conventions-format-disagrees", &d, &["reconstruct", "r.npy", "-o", "m.ply", "--output-format", "stl"], 1).says(&["--output-format stl disagrees with -o m.ply"]).leaves_none(&["m.ply"]).check();
}

#[test]
fn stl_goes_to_standard_output_and_the_line_to_standard_error() {
    let d = tmpdir("conventions-stdout");
    let report = d.join("r.json");
    let o = run(&["reconstruct", revolution().to_str().unwrap(), "-o", "-", "--output-format", "stl", "--report", report.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let triangles = r["triangles"].as_u64().unwrap() as usize;
    assert_eq!(triangles, 4224);
    // Binary STL: 80-byte header, u32 count, 50 bytes a triangle, and nothing else.
    assert_eq!(o.stdout.len(), 84 + 50 * triangles);
    assert_eq!(u32::from_le_bytes(o.stdout[80..84].try_into().unwrap()) as usize, triangles);
    assert!(String::from_utf8_lossy(&o.stderr).contains("→ -"), "{}", String::from_utf8_lossy(&o.stderr));
    // --quiet: the pipe still carries the file, standard error is empty.
    let q = run(&["--quiet", "demo", "-o", "-", "--output-format", "obj"]);
    assert_eq!(q.status.code(), Some(0));
    assert!(q.stderr.is_empty(), "{}", String::from_utf8_lossy(&q.stderr));
    assert!(String::from_utf8_lossy(&q.stdout).lines().any(|l| l.starts_with("v ")));
}

#[test]
fn report_goes_to_standard_output() {
    let d = tmpdir("conventions-report");
    let model = d.join("m.ply");
    let o = run(&["reconstruct", revolution().to_str().unwrap(), "-o", model.to_str().unwrap(), "--report", "-"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is only the report");
    assert_eq!(r["condition"], "solid");
    assert_eq!(r["triangles"], 4224);
    assert!(model.is_file());
}

#[test]
fn an_npy_scan_is_read_from_standard_input() {
    use std::io::Write;
    use std::process::Stdio;
    let d = tmpdir("conventions-stdin");
    let meta = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/revolution.json");
    let (a, b) = (d.join("file.json"), d.join("stdin.json"));
    let o = run(&["reconstruct", revolution().to_str().unwrap(), "-o", d.join("file.ply").to_str().unwrap(), "--report", a.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    let piped = |args: &[&str], bytes: &[u8]| {
        let mut child = bin().args(args).stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
        child.stdin.take().unwrap().write_all(bytes).unwrap();
        child.wait_with_output().unwrap()
    };
    let npy = std::fs::read(revolution()).unwrap();
    let o = piped(&["reconstruct", "-", "--meta", meta.to_str().unwrap(), "-o", d.join("stdin.ply").to_str().unwrap(), "--report", b.to_str().unwrap()], &npy);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let report = |p: &PathBuf| -> serde_json::Value { serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap() };
    assert_eq!(report(&a)["volume"], report(&b)["volume"]);
    assert_eq!(std::fs::read(d.join("file.ply")).unwrap(), std::fs::read(d.join("stdin.ply")).unwrap());
    // Only NPY says its own shape: a text matrix on standard input is refused as unreadable.
    let o = piped(&["reconstruct", "-", "-o", d.join("t.ply").to_str().unwrap()], b"1 1 1\n1 1 1\n");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("standard input must be NPY"));
    assert!(!d.join("t.ply").exists());
    // filter reads it too and writes the scan beside -o.
    let o = piped(&["filter", "-", "--meta", meta.to_str().unwrap(), "--op", "median:3", "-o", d.join("f.npy").to_str().unwrap()], &npy);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(d.join("f.npy").is_file());
}

#[test]
fn json_and_quiet() {
    let d = tmpdir("conventions-json");
    let model = d.join("m.ply");
    let (scan, out) = (revolution(), model.to_str().unwrap().to_string());
    let j = run(&["--json", "reconstruct", scan.to_str().unwrap(), "-o", &out]);
    assert_eq!(j.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&j.stdout).unwrap();
    assert_eq!(v["triangles"], 4224);
    // An error under --json: one object on standard output with the code, the sentence on
    // standard error.
    let e = run(&["--json", "reconstruct", d.join("missing.npy").to_str().unwrap(), "-o", &out]);
    assert_eq!(e.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_slice(&e.stdout).unwrap();
    assert_eq!(v["exit_code"], 2);
    assert!(v["error"].as_str().unwrap().contains("missing.npy"));
    assert!(String::from_utf8_lossy(&e.stderr).contains("missing.npy"));
    let q = run(&["--quiet", "reconstruct", scan.to_str().unwrap(), "-o", &out]);
    assert_eq!(q.status.code(), Some(0));
    assert!(q.stdout.is_empty() && q.stderr.is_empty());
}

#[test]
fn completions_and_version() {
    let c = run(&["completions", "bash"]);
    assert_eq!(c.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&c.stdout).contains("orgmesh"));
    let v = run(&["--version"]);
    assert_eq!(v.status.code(), Some(0));
    assert_eq!(String::from_utf8_lossy(&v.stdout).trim(), format!("orgmesh {}", env!("CARGO_PKG_VERSION")));
}
