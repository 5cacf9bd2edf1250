//! What a command says and where: the global `--quiet` and `--json` flags.
//!
//! Standard output carries the result (a line saying what was written, or with `--json` one
//! JSON object: the command's report); standard error carries progress, notes, warnings and
//! errors. `--quiet` drops the progress bars, the notes and the result line (warnings and
//! errors stay: they are about the user's files); `--json` replaces the result line with the
//! object and an error with `{"error": MESSAGE, "exit_code": N}` on standard output (the
//! message also goes to standard error), so a script reads one object either way. When a
//! command writes a file to standard output (`-o -`, `--report -`), the result line or object
//! goes to standard error instead, so the pipe carries only the file.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::OnceLock;

#[derive(Clone, Copy, Debug, Default)]
struct Settings {
    quiet: bool,
    json: bool,
}

static SETTINGS: OnceLock<Settings> = OnceLock::new();

/// Standard output carries a file of the run.
static STDOUT_IS_DATA: AtomicBool = AtomicBool::new(false);

/// Says that standard output carries a file: the result and error objects go to standard
/// error from now on.
pub fn stdout_is_data() {
    STDOUT_IS_DATA.store(true, Ordering::Relaxed);
}

fn data_on_stdout() -> bool {
    STDOUT_IS_DATA.load(Ordering::Relaxed)
}

fn settings() -> Settings {
    SETTINGS.get().copied().unwrap_or_default()
}

/// Sets the flags once, at start-up.
pub fn init(quiet: bool, json: bool) {
    let _ = SETTINGS.set(Settings { quiet, json });
}

/// True under `--quiet` or `--json` (no progress bars).
pub fn silent() -> bool {
    let s = settings();
    s.quiet || s.json
}

/// True under `--json`.
pub fn json() -> bool {
    settings().json
}

/// A note on standard error (what an importer or operator did), dropped by `--quiet`/`--json`.
pub fn note(line: &str) {
    if !silent() {
        eprintln!("{line}");
    }
}

/// A warning on standard error, always.
pub fn warn(line: &str) {
    eprintln!("warning: {line}");
}

/// The result: `line` on standard output, or `value` as JSON under `--json`, or nothing under
/// `--quiet`.
pub fn done(line: &str, value: &serde_json::Value) {
    let s = settings();
    let text = if s.json { serde_json::to_string_pretty(value).unwrap_or_else(|_| "{}".into()) } else if !s.quiet { line.to_string() } else { return };
    if data_on_stdout() {
        eprintln!("{text}");
    } else {
        println!("{text}");
    }
}

/// An error: always on standard error; under `--json` also as an object on standard output.
pub fn error(message: &str, code: u8) {
    eprintln!("error: {message}");
    if json() && !data_on_stdout() {
        println!("{}", serde_json::json!({ "error": message, "exit_code": code }));
    }
}
