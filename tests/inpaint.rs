//! The inpainting acceptance: holes punched into measured regions of real scans (the
//! Cyberware head `fran_cut`, its face and hair, and the virtual bunny scan), filled by the
//! void stage, compared with the removed data.
//!
//! Writes every masked matrix, its truth, hole mask and both fills as NPY under
//! `target/inpaint-cmp/` with `manifest.json`, for `verify/inpaint_compare.py` (which adds
//! scikit-image's `inpaint_biharmonic` on the same holes and writes the table of
//! `docs/OPERATORS.md ("Inpainting of voids")`). Both scans are vendored (fixtures/real/); a
//! missing one fails the test.

mod common;
use orgmesh::io::scan_file::{read_scan, MetaPatch};
use orgmesh::io::{read_mesh, write_npy, Matrix};
use orgmesh::scan::inpaint::InpaintOptions;
use orgmesh::scan::voids::{fill_voids, VoidPolicy};
use orgmesh::scanner::splitmix64;
use orgmesh::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn out_dir() -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).parent().expect("target/tmp has a parent").join("inpaint-cmp");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A hole: centre row, centre column, radius in samples (cells with `di² + dj² <= r²`).
type Hole = (usize, usize, usize);

/// Rectangle of candidate centres; `cols` may start below 0 (taken modulo the columns).
struct Region {
    rows: (usize, usize),
    cols: (isize, isize),
}

struct Picker<'a> {
    scan: &'a Scan,
    /// Samples already in or next to a hole.
    taken: Vec<bool>,
    draw: u64,
    seed: u64,
}

impl<'a> Picker<'a> {
    fn new(scan: &'a Scan, seed: u64) -> Self {
        Picker { scan, taken: vec![false; scan.rows() * scan.cols()], draw: 0, seed }
    }
    fn disc(&self, i: usize, j: usize, r: usize) -> Option<Vec<usize>> {
        let (rows, cols) = (self.scan.rows() as isize, self.scan.cols() as isize);
        let r = r as isize;
        let mut out = Vec::new();
        for di in -r..=r {
            for dj in -r..=r {
                if di * di + dj * dj > r * r {
                    continue;
                }
                let ii = i as isize + di;
                if ii < 0 || ii >= rows {
                    return None;
                }
                out.push(ii as usize * cols as usize + (j as isize + dj).rem_euclid(cols) as usize);
            }
        }
        Some(out)
    }
    /// Up to `n` holes of radius `r` centred in `reg` whose disc of radius `r + 3` is measured
    /// and clear of earlier holes, and (with `near`) lie at a sample `near` accepts.
    fn pick(&mut self, n: usize, r: usize, reg: &Region, near: &dyn Fn(usize, usize) -> bool) -> Vec<Hole> {
        let mut out = Vec::new();
        let cols = self.scan.cols() as isize;
        for _ in 0..200_000 {
            if out.len() == n {
                break;
            }
            let a = splitmix64(self.seed, self.draw);
            let b = splitmix64(self.seed, self.draw + 1);
            self.draw += 2;
            let i = reg.rows.0 + (a % (reg.rows.1 - reg.rows.0 + 1) as u64) as usize;
            let j = (reg.cols.0 + (b % (reg.cols.1 - reg.cols.0 + 1) as u64) as isize).rem_euclid(cols) as usize;
            let Some(margin) = self.disc(i, j, r + 3) else { continue };
            if margin.iter().any(|&k| self.taken[k] || self.scan.status()[k] != SampleStatus::Valid) || !near(i, j) {
                continue;
            }
            for k in margin {
                self.taken[k] = true;
            }
            out.push((i, j, r));
        }
        assert_eq!(out.len(), n, "only {} of {n} holes of radius {r} found", out.len());
        out
    }
}

/// A depth discontinuity next to `(i, j)`: a step to a measured neighbour larger than
/// `frac` of the radius.
fn jump(scan: &Scan, frac: f64) -> impl Fn(usize, usize) -> bool + '_ {
    move |i, j| {
        let (rows, cols) = (scan.rows(), scan.cols());
        let ok = |i: usize, j: usize| scan.status()[i * cols + j] == SampleStatus::Valid;
        (i.saturating_sub(1)..=(i + 1).min(rows - 2)).any(|a| {
            (0..3).any(|d| {
                let b = (j + cols + d - 1) % cols;
                let b2 = (b + 1) % cols;
                let r = scan.r(a, b);
                (ok(a, b2) && (scan.r(a, b2) - r).abs() > frac * r) || (ok(a + 1, b) && (scan.r(a + 1, b) - r).abs() > frac * r)
            })
        })
    }
}

struct Pattern {
    name: &'static str,
    holes: Vec<Hole>,
}

/// The hole patterns of a scan: several radii in the smooth region, one big hole there, many
/// small ones everywhere measured, holes in the rough region (hair, ears), holes at depth
/// discontinuities and holes across the seam.
fn patterns(scan: &Scan, smooth: Region, rough: Region, all: Region, seam_rows: (usize, usize), jump_frac: f64) -> Vec<Pattern> {
    let any = |_: usize, _: usize| true;
    let mut p = Picker::new(scan, 11);
    let radii = [3, 6, 9, 12].iter().flat_map(|&r| p.pick(3, r, &smooth, &any)).collect();
    let mut p = Picker::new(scan, 12);
    let big = p.pick(1, 12, &smooth, &any);
    let mut p = Picker::new(scan, 13);
    let small = p.pick(40, 3, &all, &any);
    let mut p = Picker::new(scan, 14);
    let rough_holes = [3, 6, 9].iter().flat_map(|&r| p.pick(2, r, &rough, &any)).collect();
    let mut p = Picker::new(scan, 15);
    let near = jump(scan, jump_frac);
    let disc = [3, 6].iter().flat_map(|&r| p.pick(4, r, &all, &near)).collect();
    let mut p = Picker::new(scan, 16);
    let seam = [(2, 4), (2, 8), (1, 12)]
        .iter()
        .flat_map(|&(n, r)| {
            let reg = Region { rows: seam_rows, cols: (-(r as isize) + 1, r as isize - 1) };
            p.pick(n, r, &reg, &any)
        })
        .collect();
    vec![
        Pattern { name: "radii 3-12", holes: radii },
        Pattern { name: "one r=12", holes: big },
        Pattern { name: "40 × r=3", holes: small },
        Pattern { name: "rough r=3-9", holes: rough_holes },
        Pattern { name: "discontinuity", holes: disc },
        Pattern { name: "seam r=4-12", holes: seam },
    ]
}

#[derive(Clone, Copy, Debug)]
struct Err3 {
    mean: f64,
    rms: f64,
    max: f64,
}

fn errors(fill: &[f64], truth: &[f64], holes: &[usize]) -> Err3 {
    let e: Vec<f64> = holes.iter().map(|&k| (fill[k] - truth[k]).abs()).collect();
    let n = e.len() as f64;
    Err3 { mean: e.iter().sum::<f64>() / n, rms: (e.iter().map(|x| x * x).sum::<f64>() / n).sqrt(), max: e.iter().fold(0.0, |a: f64, &b| a.max(b)) }
}

/// Fills `scan` by `policy` and returns the radii on the original grid (NaN where trimmed).
fn fill(scan: &Scan, policy: VoidPolicy) -> (Vec<f64>, f64) {
    let t = Instant::now();
    let (out, st) = fill_voids(scan, policy).unwrap();
    let secs = t.elapsed().as_secs_f64();
    let (rows, cols) = (scan.rows(), scan.cols());
    let mut full = vec![f64::NAN; rows * cols];
    for i in 0..out.rows() {
        for j in 0..out.cols() {
            full[(i + st.trimmed_bottom) * cols + j + st.trimmed_left] = out.r(i, j);
        }
    }
    (full, secs)
}

fn npy(dir: &Path, name: &str, rows: usize, cols: usize, data: Vec<f64>) {
    write_npy(&dir.join(name), &Matrix { rows, cols, data }).unwrap();
}

/// Runs the patterns on one scan; returns its manifest entry and the per-pattern errors.
fn compare(label: &str, scan: &Scan, pats: &[Pattern]) -> (serde_json::Value, Vec<(&'static str, usize, Err3, Err3)>) {
    let dir = out_dir();
    let (rows, cols) = (scan.rows(), scan.cols());
    let truth: Vec<f64> = scan.radii().iter().zip(scan.status()).map(|(&r, &s)| if s == SampleStatus::Void { f64::NAN } else { r }).collect();
    let p = scan.placement().unwrap();
    let mut entries = Vec::new();
    let mut rows_out = Vec::new();
    for (n, pat) in pats.iter().enumerate() {
        let mut hole = vec![false; rows * cols];
        let mut picker = Picker::new(scan, 0);
        for &(i, j, r) in &pat.holes {
            for k in picker.disc(i, j, r).unwrap() {
                hole[k] = true;
            }
        }
        picker.taken.clear();
        let idx: Vec<usize> = (0..rows * cols).filter(|&k| hole[k]).collect();
        let masked: Vec<f64> = truth.iter().zip(&hole).map(|(&r, &h)| if h { f64::NAN } else { r }).collect();
        let holed = Scan::new(rows, cols, masked.clone(), scan.meta.clone()).unwrap();
        assert_eq!(holed.count(SampleStatus::Void), scan.count(SampleStatus::Void) + idx.len());
        let (interp, t_i) = fill(&holed, VoidPolicy::Interpolate);
        let (ours, t_o) = fill(&holed, VoidPolicy::Inpaint(InpaintOptions::default()));
        let (ei, eo) = (errors(&interp, &truth, &idx), errors(&ours, &truth, &idx));
        let stem = format!("{label}-{n}");
        npy(&dir, &format!("{stem}-masked.npy"), rows, cols, masked);
        npy(&dir, &format!("{stem}-truth.npy"), rows, cols, truth.clone());
        npy(&dir, &format!("{stem}-holes.npy"), rows, cols, hole.iter().map(|&h| if h { 1.0 } else { 0.0 }).collect());
        npy(&dir, &format!("{stem}-interpolate.npy"), rows, cols, interp);
        npy(&dir, &format!("{stem}-inpaint.npy"), rows, cols, ours);
        let e = |x: Err3| serde_json::json!({"mean": x.mean, "rms": x.rms, "max": x.max});
        entries.push(serde_json::json!({
            "pattern": pat.name, "stem": stem, "holes": pat.holes.len(), "samples": idx.len(),
            "interpolate": e(ei), "inpaint": e(eo), "seconds": {"interpolate": t_i, "inpaint": t_o},
        }));
        rows_out.push((pat.name, idx.len(), ei, eo));
    }
    let m = serde_json::json!({
        "scan": label, "rows": rows, "cols": cols, "units": scan.meta.units, "z_step": p.z_step,
        "theta_step_deg": p.theta_step_deg, "full_turn": p.grid.closure() == Closure::FullTurn, "patterns": entries,
    });
    (m, rows_out)
}

fn fran() -> Scan {
    read_scan(&common::real("cyberware-fran/fran_cut"), None, &MetaPatch::default()).unwrap()
}

fn bunny() -> Scan {
    let mesh = read_mesh(&common::real("meshes/bunny.ply")).unwrap();
    // As the bunny acceptance in tests/scanner.rs: 512×1024 about the vertical centroid line.
    let axis = Axis::through_centroid(&mesh, [0.0, 1.0, 0.0]);
    scan_mesh(&mesh, &ScanOptions { axis, rows: 512, cols: 1024, units: "m".into(), ..Default::default() }).unwrap().scan
}

fn report(label: &str, units: &str, rows: &[(&str, usize, Err3, Err3)]) {
    println!("{label} ({units}): pattern | samples | interpolate mean / rms / max | inpaint mean / rms / max");
    for (name, n, a, b) in rows {
        println!("  {name:14} {n:5} | {:.4e} {:.4e} {:.4e} | {:.4e} {:.4e} {:.4e}", a.mean, a.rms, a.max, b.mean, b.rms, b.max);
    }
}

/// Inpaint beats interpolate on mean abs error, and is no worse on RMS, on every pattern of
/// both scans (at least four patterns each).
#[test]
fn inpaint_beats_interpolate_on_holes_punched_into_real_scans() {
    let mut manifest = Vec::new();
    let mut all = Vec::new();
    {
        let scan = fran();
        assert_eq!((scan.rows(), scan.cols()), (512, 512));
        // Face: the header's window (rows 119..=314, columns 197..=331 after the column
        // reversal) less a margin; hair: the crown all round; discontinuities below the hair
        // (ears, chin, nose) at steps of more than 5 % of the radius.
        let pats = patterns(
            &scan,
            Region { rows: (125, 308), cols: (203, 325) },
            Region { rows: (295, 345), cols: (0, 511) },
            Region { rows: (65, 345), cols: (0, 511) },
            (130, 300),
            0.05,
        );
        let (m, rows) = compare("fran", &scan, &pats);
        report("fran_cut", "mm", &rows);
        manifest.push(m);
        all.push(("fran", rows));
    }
    {
        let scan = bunny();
        let pats = patterns(
            &scan,
            Region { rows: (40, 330), cols: (100, 900) },
            Region { rows: (330, 500), cols: (250, 750) },
            Region { rows: (5, 505), cols: (0, 1023) },
            (60, 330),
            0.05,
        );
        let (m, rows) = compare("bunny", &scan, &pats);
        report("bunny", "m", &rows);
        manifest.push(m);
        all.push(("bunny", rows));
    }
    std::fs::write(out_dir().join("manifest.json"), serde_json::to_string_pretty(&manifest).unwrap()).unwrap();
    for (scan, rows) in &all {
        assert!(rows.len() >= 4);
        for (name, _, i, o) in rows {
            assert!(o.mean < i.mean, "{scan} {name}: inpaint mean {} >= interpolate {}", o.mean, i.mean);
            assert!(o.rms <= i.rms, "{scan} {name}: inpaint RMS {} > interpolate {}", o.rms, i.rms);
        }
    }
}
