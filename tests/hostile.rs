//! Hostile and careless command lines (issue: hardening): each case pins the exit code, the
//! message, the files left behind and the peak memory. The catalogue in docs/RELIABILITY.md
//! is generated from these cases (`ORGMESH_CATALOGUE=DIR cargo test --release --test hostile`).

mod common;
use common::*;

#[test]
fn unknown_output_format_is_refused_before_reading() {
    let d = tmpdir("hostile-unknown-format");
    std::fs::write(d.join("s.txt"), "1 1 1 1\n1 1 1 1\n").unwrap();
    Case::new("unknown-output-format", &d, &["reconstruct", "s.txt", "-o", "x.xyz"], 1)
        .says(&["x.xyz", "unknown output format"])
        .leaves_none(&["x.xyz"])
        .check();
}
