//! Where the tests find the real scans, one rule for every test, bench and `verify/run-matrix`:
//! `fixtures/real/REL` (vendored: fran_cut and the bunny, see fixtures/real/README.md), then
//! `$ORGMESH_SHARED/data/REL` (default `../shared`, relative to the crate). The GPL FabScanPi
//! duck is never vendored: [`duck`] reads it from `ORGMESH_DUCK` and skips by name without it.
//! Also derives the probe's text dump of fran_cut instead of vendoring its 1.4 MB.
//! Included by tests/common/mod.rs and, through `#[path]`, by src/io/tests/matrix.rs and
//! benches/scanner.rs, so it needs nothing but std.
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The crate root.
fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The shared data folder: `$ORGMESH_SHARED/data`, default `../shared/data` (relative paths
/// are taken from the crate root, as run-matrix takes them from the repository root).
fn shared_data() -> PathBuf {
    root().join(std::env::var_os("ORGMESH_SHARED").unwrap_or_else(|| "../shared".into())).join("data")
}

/// A line on the test binary's own stderr. Written past libtest's capture (which only takes
/// the `print!` macros), so a skip shows in `cargo test` output even when the test passes.
pub fn note(line: &str) {
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// `fixtures/real/REL` if it is there, else the shared data checkout's `REL`, else `None`.
/// `REL` is the path inside the data folder, e.g. `cyberware-fran/fran_cut`.
pub fn real_data(rel: &str) -> Option<PathBuf> {
    [root().join("fixtures/real").join(rel), shared_data().join(rel)].into_iter().find(|p| p.is_file())
}

/// [`real_data`] for data the repository vendors: a missing file fails the test loudly
/// (an incomplete checkout), never skips it.
pub fn real(rel: &str) -> PathBuf {
    real_data(rel).unwrap_or_else(|| panic!("fixtures/real/{rel} is missing: it is vendored in the repository (incomplete checkout?), and {} lacks it too", shared_data().join(rel).display()))
}

/// The FabScanPi duck point cloud (GPL-2, not in this repository): `ORGMESH_DUCK`, else the
/// shared checkout's `fabscanpi-duck/duck_pointcloud.ply` when that exists. Without either the
/// test `test` is skipped by name (`None`, after a `skipped:` line); a set `ORGMESH_DUCK` naming
/// no file, or a missing duck under `ORGMESH_REQUIRE_DATA=1`, fails instead.
pub fn duck(test: &str) -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("ORGMESH_DUCK") {
        let p = PathBuf::from(p);
        assert!(p.is_file(), "ORGMESH_DUCK={} is not a file", p.display());
        return Some(p);
    }
    let p = shared_data().join("fabscanpi-duck/duck_pointcloud.ply");
    if p.is_file() {
        return Some(p);
    }
    assert!(!std::env::var("ORGMESH_REQUIRE_DATA").is_ok_and(|v| v == "1"), "ORGMESH_REQUIRE_DATA=1 but the duck is missing (set ORGMESH_DUCK or provide {})", p.display());
    note(&format!("skipped: {test}: the GPL FabScanPi duck is not in this repository (set ORGMESH_DUCK=/path/to/duck_pointcloud.ply)"));
    None
}

/// Byte length and FNV-1a-64 of `cyberware-fran/fran_cut_r_mm.txt` in the shared data
/// (written by cyb_probe.py --dump, an independent decoder): [`fran_dump`] must reproduce it.
const PROBE_DUMP: (usize, u64) = (1_442_602, 0xb4eb_954b_8e92_f444);

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

/// The probe's text dump of fran_cut (`r[i][j]` in mm, `%.3f`, `i` = latitude step, `j` =
/// longitude step, voids `nan`), derived from the vendored raw file by the decoder below, not by
/// orgmesh's reader, and checked byte for byte against the probe's length and hash. Written
/// once per process under the target's tmp folder (atomically: tests run in parallel).
pub fn fran_dump() -> PathBuf {
    static DUMP: OnceLock<PathBuf> = OnceLock::new();
    DUMP.get_or_init(|| {
        let src = real("cyberware-fran/fran_cut");
        let bytes = std::fs::read(&src).unwrap_or_else(|e| panic!("{}: {e}", src.display()));
        let text = cyberware_dump(&bytes).unwrap_or_else(|e| panic!("{}: {e}", src.display()));
        assert_eq!((text.len(), fnv1a(text.as_bytes())), PROBE_DUMP, "the derived dump of {} differs from cyb_probe.py's", src.display());
        let dir = option_env!("CARGO_TARGET_TMPDIR").map_or_else(|| std::env::temp_dir().join("orgmesh-real"), PathBuf::from);
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("fran_cut_r_mm.txt");
        let part = dir.join(format!("fran_cut_r_mm.txt.{}", std::process::id()));
        std::fs::write(&part, text).unwrap();
        std::fs::rename(&part, &out).unwrap();
        out
    })
    .clone()
}

/// Cyberware "Digitizer Data" (cylindrical, int16 big-endian, longitude-major, `r_µm = v <<
/// RSHIFT`, `v = -32768` void) as the probe's text dump.
fn cyberware_dump(b: &[u8]) -> Result<String, String> {
    use std::fmt::Write as _;
    let end = b.windows(6).position(|w| w == b"DATA=\n").ok_or("no DATA= line")? + 6;
    let header = std::str::from_utf8(&b[..end]).map_err(|e| e.to_string())?;
    let key = |k: &str| -> Result<usize, String> {
        header.lines().find_map(|l| l.strip_prefix(k)?.strip_prefix('=')?.trim().parse().ok()).ok_or(format!("header lacks a numeric {k}"))
    };
    let (nlg, nlt, shift, ltincr, lgincr) = (key("NLG")?, key("NLT")?, key("RSHIFT")?, key("LTINCR")?, key("LGINCR")?);
    let data = &b[end..];
    if data.len() < 2 * nlg * nlt {
        return Err(format!("{} data bytes, NLG × NLT needs {}", data.len(), 2 * nlg * nlt));
    }
    let mut s = format!(
        "# r[i][j] mm; i = height step lt (0..{}, {:.3} mm apart), j = angle step lg (0..{}, {:.6} rad apart); void=nan\n",
        nlt - 1,
        ltincr as f64 / 1e3,
        nlg - 1,
        lgincr as f64 / 1e6
    );
    for lt in 0..nlt {
        for lg in 0..nlg {
            let k = 2 * (lg * nlt + lt);
            let v = i16::from_be_bytes([data[k], data[k + 1]]);
            if lg > 0 {
                s.push(' ');
            }
            if v == i16::MIN {
                s.push_str("nan");
            } else {
                write!(s, "{:.3}", f64::from(i32::from(v) << shift) / 1e3).unwrap();
            }
        }
        s.push('\n');
    }
    Ok(s)
}
