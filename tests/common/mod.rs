//! Shared harness for command-line cases: runs `orgmesh` with a time limit, measures the
//! child's peak resident memory, and checks the exit code, the
//! message and the files left behind. With `ORGMESH_CATALOGUE=DIR` every case also writes
//! `DIR/NAME.json` (command, exit code, first message line, peak memory, seconds), which
//! `verify/catalogue.py` turns into the table of docs/RELIABILITY.md.
//! The real scans are found through [`real`] (tests/common/real.rs), one rule for every test.
#![allow(dead_code)]

use std::ffi::OsString;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod real;
// Each test binary uses its own few of these.
#[allow(unused_imports)]
pub use real::{duck, fran_dump, note, real, real_data};

/// Peak memory every hostile case must stay under (docs/RELIABILITY.md), in MB.
pub const HOSTILE_PEAK_MB: f64 = 256.0;

/// A fresh, empty scratch folder for one test.
pub fn tmpdir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The bytes of an NPY v1 file.
pub fn npy(descr: &str, shape: &str, payload: &[u8]) -> Vec<u8> {
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    out.extend(payload);
    out
}

/// Little-endian f64 bytes.
pub fn f8(values: &[f64]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// What one run of the binary did.
#[derive(Debug)]
pub struct Outcome {
    /// Exit code (`None`: killed by a signal or by the time limit).
    pub code: Option<i32>,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
    /// Peak resident memory of the child, MB.
    pub peak_mb: f64,
    /// Wall time, seconds.
    pub seconds: f64,
    /// Whether the time limit killed it.
    pub timed_out: bool,
}

/// Runs `orgmesh ARGS` in `cwd` (stdin from `/dev/null`), killing it after `limit`.
// The child is reaped by `wait4` (for its resource usage), not by `Child::wait`.
#[allow(clippy::zombie_processes)]
pub fn run_in(cwd: &Path, args: &[OsString], limit: Duration) -> Outcome {
    let t0 = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_orgmesh"))
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("orgmesh runs");
    let pid = child.id() as libc::pid_t;
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let t_out = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = out.read_to_end(&mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = err.read_to_end(&mut s);
        s
    });
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let killed = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let hwm_kb = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let watchdog = {
        let (done, killed, hwm_kb) = (done.clone(), killed.clone(), hwm_kb.clone());
        std::thread::spawn(move || {
            let t = Instant::now();
            while !done.load(std::sync::atomic::Ordering::SeqCst) {
                // The high-water mark of the orgmesh process itself: `ru_maxrss` also counts
                // the spawning test process's pages (Linux keeps the pre-exec peak).
                if let Some(kb) = vm_hwm_kb(pid) {
                    hwm_kb.fetch_max(kb, std::sync::atomic::Ordering::SeqCst);
                }
                if t.elapsed() > limit {
                    killed.store(true, std::sync::atomic::Ordering::SeqCst);
                    // SAFETY: plain kill(2) of our own, not yet reaped, child.
                    unsafe { libc::kill(pid, libc::SIGKILL) };
                    return;
                }
                std::thread::sleep(Duration::from_millis(2));
            }
        })
    };
    let mut status: libc::c_int = 0;
    // SAFETY: zeroed rusage is a valid value; wait4 fills it for our child.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    done.store(true, std::sync::atomic::Ordering::SeqCst);
    let _ = watchdog.join();
    assert_eq!(r, pid, "wait4 failed");
    let code = if libc::WIFEXITED(status) { Some(libc::WEXITSTATUS(status)) } else { None };
    Outcome {
        code,
        stdout: String::from_utf8_lossy(&t_out.join().unwrap()).into_owned(),
        stderr: String::from_utf8_lossy(&t_err.join().unwrap()).into_owned(),
        // Sampled every 2 ms; a run too short to be sampled once it was loaded (the binary
        // alone is ~4.5 MB) falls back to the bound wait4 gives, which includes the test
        // process's own pages.
        peak_mb: match hwm_kb.load(std::sync::atomic::Ordering::SeqCst) {
            kb if kb >= 2048 => kb as f64 / 1024.0,
            _ => usage.ru_maxrss as f64 / 1024.0,
        },
        seconds: t0.elapsed().as_secs_f64(),
        timed_out: killed.load(std::sync::atomic::Ordering::SeqCst),
    }
}

/// `VmHWM` of `pid` once it runs the orgmesh binary (before the exec it is the parent's).
fn vm_hwm_kb(pid: libc::pid_t) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let name = s.lines().find_map(|l| l.strip_prefix("Name:"))?.trim();
    if name != "orgmesh" {
        return None;
    }
    s.lines().find_map(|l| l.strip_prefix("VmHWM:"))?.trim().trim_end_matches("kB").trim().parse().ok()
}

/// One command-line case and what it must do.
pub struct Case<'a> {
    /// Unique name (the catalogue row).
    pub name: &'a str,
    /// Working folder; relative paths in `args` are resolved there.
    pub dir: &'a Path,
    /// Arguments after `orgmesh`.
    pub args: Vec<OsString>,
    /// Expected exit code.
    pub code: i32,
    /// Substrings the standard error must contain (case-sensitive).
    pub stderr_has: Vec<&'a str>,
    /// Files (relative to `dir`) that must not exist afterwards.
    pub absent: Vec<&'a str>,
    /// Files (relative to `dir`) that must exist afterwards.
    pub present: Vec<&'a str>,
    /// Peak memory limit, MB.
    pub peak_mb: f64,
    /// Time limit.
    pub limit: Duration,
}

impl<'a> Case<'a> {
    /// A case expecting exit code `code` with the hostile-input memory limit and a 20 s limit.
    pub fn new(name: &'a str, dir: &'a Path, args: &[&str], code: i32) -> Self {
        Case {
            name,
            dir,
            args: args.iter().map(OsString::from).collect(),
            code,
            stderr_has: Vec::new(),
            absent: Vec::new(),
            present: Vec::new(),
            peak_mb: HOSTILE_PEAK_MB,
            limit: Duration::from_secs(20),
        }
    }
    /// Standard error must contain each of these.
    pub fn says(mut self, parts: &[&'a str]) -> Self {
        self.stderr_has.extend_from_slice(parts);
        self
    }
    /// These files must not exist afterwards.
    pub fn leaves_none(mut self, files: &[&'a str]) -> Self {
        self.absent.extend_from_slice(files);
        self
    }
    /// These files must exist afterwards.
    pub fn leaves(mut self, files: &[&'a str]) -> Self {
        self.present.extend_from_slice(files);
        self
    }
    /// Another memory limit (a genuinely big input).
    pub fn peak(mut self, mb: f64) -> Self {
        self.peak_mb = mb;
        self
    }

    /// Runs the case, asserts everything it promises, records it, and returns the outcome.
    pub fn check(self) -> Outcome {
        let o = run_in(self.dir, &self.args, self.limit);
        let cmd = format!("orgmesh {}", self.args.iter().map(|a| a.to_string_lossy().into_owned()).collect::<Vec<_>>().join(" "));
        record(self.name, &cmd, &o);
        let ctx = format!("case {}: `{cmd}`\nstdout: {}\nstderr: {}", self.name, o.stdout, o.stderr);
        assert!(!o.timed_out, "{ctx}\ntimed out after {:?}", self.limit);
        assert_eq!(o.code, Some(self.code), "{ctx}");
        for part in &self.stderr_has {
            assert!(o.stderr.contains(part), "{ctx}\nstderr lacks {part:?}");
        }
        if self.code != 0 {
            assert!(!o.stderr.contains("panicked") && !o.stderr.contains("RUST_BACKTRACE"), "{ctx}\npanic");
            assert!(!o.stderr.contains("internal error"), "{ctx}\nan input error reported as internal");
        }
        for f in &self.absent {
            assert!(!self.dir.join(f).exists(), "{ctx}\n{f} was left behind");
        }
        for f in &self.present {
            assert!(self.dir.join(f).exists(), "{ctx}\n{f} is missing");
        }
        assert!(o.peak_mb <= self.peak_mb, "{ctx}\npeak memory {:.1} MB > {:.0} MB", o.peak_mb, self.peak_mb);
        o
    }
}

/// Writes the catalogue record of a case when `ORGMESH_CATALOGUE` names a folder.
fn record(name: &str, cmd: &str, o: &Outcome) {
    let Some(dir) = std::env::var_os("ORGMESH_CATALOGUE") else { return };
    let dir = PathBuf::from(dir);
    let _ = std::fs::create_dir_all(&dir);
    let message = o
        .stderr
        .lines()
        .find(|l| l.starts_with("error:") || l.starts_with("warning:"))
        .or_else(|| o.stderr.lines().next())
        .or_else(|| o.stdout.lines().next())
        .unwrap_or("")
        .to_string();
    let v = serde_json::json!({
        "name": name, "command": cmd, "code": o.code, "message": message,
        "peak_mb": (o.peak_mb * 10.0).round() / 10.0, "seconds": (o.seconds * 1000.0).round() / 1000.0,
    });
    let _ = std::fs::write(dir.join(format!("{name}.json")), serde_json::to_string_pretty(&v).unwrap_or_default());
}

/// SplitMix64: a seeded, dependency-free generator for reproducible noise.
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    pub fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn normal(&mut self) -> f64 {
        let u = 1.0 - self.uniform();
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * self.uniform()).cos()
    }
}
