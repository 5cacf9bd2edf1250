//! Smooth STEP of test scans, measured: fit, B-rep, write, deviation and volume figures, and a
//! `NAME.expect.json` beside each `NAME.step` for `verify/check_step_smooth.py`.
//!
//! ```text
//! cargo run --release --example smooth_step -- OUT_DIR [CASE ...]
//! ```
//! Cases: `vase` (2000 × 3000 synthetic vase, object mode, 200 × 400 net: the acceptance
//! case), `vase-small` (200 × 300, default net), `interlaced` (400 × 600, interlaced rows,
//! 60 × 120 net), `vase-scene` (400 × 600, scene mode, 60 × 120 net),
//! `sector` and `sector-scene` (fixtures/ellipsoid-sector), `fran` (fixtures/real fran_cut,
//! default net). Without cases: all of them. `--net RxC` and `--tolerance MM` override the
//! cases' nets and set a tolerance.
//!
//! The STEP text is written with truck-stepio directly through a stand-in for
//! `orgmesh::io::step::write_step` (a proper header, `ADVANCED_FACE` for `FACE_SURFACE`).

use orgmesh::brep::{smooth_solid, SmoothOptions};
use orgmesh::io::scan_file::{read_scan, MetaPatch};
use orgmesh::{reconstruct, synth, Mode, ReconstructOptions, Scan};
use std::path::{Path, PathBuf};
use std::time::Instant;
use truck_modeling::{Curve, Point3, Surface};
use truck_topology::compress::CompressedSolid;

/// Writes `solid` as AP214 STEP (stand-in for the library's writer).
fn write_step(path: &Path, solid: &CompressedSolid<Point3, Curve, Surface>, name: &str) -> std::io::Result<u64> {
    let meta = orgmesh::io::step::StepMeta { name: name.into(), file_name: format!("{name}.step"), ..Default::default() };
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    orgmesh::io::step::write_step(&mut w, solid, &meta)?;
    drop(w);
    Ok(std::fs::metadata(path)?.len())
}

const VASE: (f64, f64, f64, f64, f64) = (30.0, 12.0, 120.0, 0.08, 5.0);

fn vase(rows: usize, cols: usize) -> Scan {
    let (r0, amp, h, eps, lobes) = VASE;
    synth::sample(rows, cols, 0.0, h, None, |t, z| synth::vase_radius(r0, amp, h, eps, lobes, t, z))
}

/// The vase sampled with interlaced rows (odd rows half a step further on).
fn vase_interlaced(rows: usize, cols: usize) -> Scan {
    let (r0, amp, h, eps, lobes) = VASE;
    let (step, dz) = (360.0 / cols as f64, h / (rows - 1) as f64);
    let meta = orgmesh::ScanMeta { theta_step_deg: Some(step), z_step: dz, sampling: orgmesh::Sampling::Interlaced, ..Default::default() };
    Scan::from_fn(rows, cols, meta, |i, j| {
        let t = ((j as f64 + if i % 2 == 1 { 0.5 } else { 0.0 }) * step).to_radians();
        synth::vase_radius(r0, amp, h, eps, lobes, t, i as f64 * dz)
    })
    .expect("interlaced vase")
}

fn fixture(rel: &str) -> Scan {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    read_scan(&p, None, &MetaPatch::default()).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// `½ ∬ r² dθ dz` of the ellipsoid fixture's shape over its sector (composite Gauss, 4
/// points on each of 400 × 400 cells: converged to ~1e-12).
fn ellipsoid_sector_volume(scan: &Scan) -> f64 {
    let (a, b, c, cx) = (30.0, 22.0, 40.0, 8.0);
    let m = &scan.meta;
    let step = m.theta_step_deg.unwrap_or(4.0);
    let span = ((scan.cols() - 1) as f64 * step).to_radians();
    let (z0, z1) = (m.z0, m.z0 + (scan.rows() - 1) as f64 * m.z_step);
    let g = [(-0.861_136_311_594_052_6, 0.347_854_845_137_453_9), (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1), (0.339_981_043_584_856_3, 0.652_145_154_862_546_1), (0.861_136_311_594_052_6, 0.347_854_845_137_453_9)];
    let n = 400;
    let (ht, hz) = (span / n as f64, (z1 - z0) / n as f64);
    let mut v = 0.0;
    for i in 0..n {
        for &(xz, wz) in &g {
            let z = z0 + hz * (i as f64 + 0.5 + 0.5 * xz);
            for j in 0..n {
                for &(xt, wt) in &g {
                    // The fixture samples the shape at θ = j·step from 0 (its θ0 only places it).
                    let t = ht * (j as f64 + 0.5 + 0.5 * xt);
                    let r = synth::ellipsoid_radius(a, b, c, cx, t, z);
                    v += 0.5 * r * r * wt * wz * 0.25 * ht * hz;
                }
            }
        }
    }
    v
}

/// The exact volume of a case's smooth shape, given its reconstruction (the cut-off).
type Exact = Box<dyn Fn(&orgmesh::Reconstruction) -> f64>;

struct Case {
    name: &'static str,
    scan: Scan,
    mode: Mode,
    net: Option<(usize, usize)>,
    /// The exact volume of the smooth shape, when known (`None`: the polygon solid's is shown).
    exact: Option<Exact>,
}

fn case(name: &str) -> Case {
    let (r0, amp, h, eps, _) = VASE;
    let vase_exact = move |_: &orgmesh::Reconstruction| synth::vase_volume(r0, amp, h, eps);
    let scene_exact = move |rec: &orgmesh::Reconstruction| {
        let r = rec.cutoff.unwrap_or(0.0);
        std::f64::consts::PI * r * r * h - synth::vase_volume(r0, amp, h, eps)
    };
    match name {
        "vase" => Case { name: "vase", scan: vase(2000, 3000), mode: Mode::Object, net: Some((200, 400)), exact: Some(Box::new(vase_exact)) },
        "vase-small" => Case { name: "vase-small", scan: vase(200, 300), mode: Mode::Object, net: None, exact: Some(Box::new(vase_exact)) },
        "interlaced" => Case { name: "interlaced", scan: vase_interlaced(400, 600), mode: Mode::Object, net: Some((60, 120)), exact: Some(Box::new(vase_exact)) },
        "vase-scene" => Case { name: "vase-scene", scan: vase(400, 600), mode: Mode::Scene, net: Some((60, 120)), exact: Some(Box::new(scene_exact)) },
        "sector" | "sector-scene" => {
            let scan = fixture("fixtures/ellipsoid-sector.npy");
            let v = ellipsoid_sector_volume(&scan);
            let (mode, exact): (Mode, Exact) = if name == "sector" {
                (Mode::Object, Box::new(move |_: &orgmesh::Reconstruction| v))
            } else {
                let span = ((scan.cols() - 1) as f64 * scan.meta.theta_step_deg.unwrap_or(4.0)).to_radians();
                let hz = (scan.rows() - 1) as f64 * scan.meta.z_step;
                (Mode::Scene, Box::new(move |rec: &orgmesh::Reconstruction| 0.5 * rec.cutoff.unwrap_or(0.0).powi(2) * span * hz - v))
            };
            Case { name: if name == "sector" { "sector" } else { "sector-scene" }, scan, mode, net: None, exact: Some(exact) }
        }
        "fran" => Case { name: "fran", scan: fixture("fixtures/real/cyberware-fran/fran_cut"), mode: Mode::Object, net: None, exact: None },
        other => panic!("unknown case {other} (vase, vase-small, interlaced, vase-scene, sector, sector-scene, fran)"),
    }
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    // `--net RxC` and `--tolerance MM` apply to every case named.
    let mut net_arg = None;
    let mut tolerance = None;
    while let Some(k) = args.iter().position(|a| a == "--net" || a == "--tolerance") {
        let v = args.get(k + 1).cloned().expect("a value after --net / --tolerance");
        if args[k] == "--net" {
            let (r, c) = v.split_once('x').expect("--net RxC");
            net_arg = Some((r.parse().expect("net rows"), c.parse().expect("net cols")));
        } else {
            tolerance = Some(v.parse::<f64>().expect("tolerance"));
        }
        args.drain(k..k + 2);
    }
    let out = PathBuf::from(args.first().cloned().unwrap_or_else(|| "target/smooth_step".into()));
    std::fs::create_dir_all(&out).expect("output folder");
    let names: Vec<String> = if args.len() > 1 { args[1..].to_vec() } else { ["vase", "vase-small", "interlaced", "vase-scene", "sector", "sector-scene", "fran"].map(String::from).to_vec() };
    for name in &names {
        let mut c = case(name);
        if net_arg.is_some() {
            c.net = net_arg;
        }
        let t = Instant::now();
        let rec = reconstruct(&c.scan, &ReconstructOptions { mode: c.mode, ..Default::default() }).expect("reconstruct");
        let t_rec = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let brep = match smooth_solid(&rec, &SmoothOptions { net: c.net, tolerance, ..Default::default() }) {
            Ok(b) => b,
            Err(e) => {
                println!("{:12} {e}", c.name);
                continue;
            }
        };
        let t_fit = t.elapsed().as_secs_f64();
        let path = out.join(format!("{}.step", c.name));
        let t = Instant::now();
        let bytes = write_step(&path, &brep.solid, c.name).expect("write step");
        let t_write = t.elapsed().as_secs_f64();
        let f = &brep.fit;
        let exact = c.exact.as_ref().map(|e| e(&rec));
        let shell = &brep.solid.boundaries[0];
        let expect = serde_json::json!({
            "name": c.name, "solids": 1, "faces": shell.faces.len(), "edges": shell.edges.len(), "vertices": shell.vertices.len(),
            "volume": f.volume, "exact_volume": exact, "polygon_volume": rec.report.volume,
            "scan": [c.scan.rows(), c.scan.cols()], "mode": rec.mode.name(), "net": [f.net.0, f.net.1], "control_points": f.control_points,
            "max_dev": f.max_dev, "rms_dev": f.rms_dev, "smoothing": f.smoothing, "refinements": f.refinements, "grid": [rec.placement.grid.rows(), rec.placement.grid.cols()], "max_at": [f.max_at.0, f.max_at.1], "cutoff": rec.cutoff,
            "bytes": bytes, "seconds": {"reconstruct": t_rec, "smooth_solid": t_fit, "write": t_write},
        });
        std::fs::write(out.join(format!("{}.expect.json", c.name)), serde_json::to_string_pretty(&expect).expect("json")).expect("write expect");
        let rel = |v: f64| exact.map(|e| format!("{:+.3e}", v / e - 1.0)).unwrap_or_else(|| "n/a".into());
        println!(
            "{:12} scan {}x{} net {}x{} ({} ctrl pts, smoothing {:e}): max dev {:.3e} rms {:.3e} | volume {:.6} (vs exact {}; polygon solid {:+.3e}) | {:.2} MB | fit+brep {:.3} s, write {:.3} s",
            c.name, c.scan.rows(), c.scan.cols(), f.net.0, f.net.1, f.control_points, f.smoothing, f.max_dev, f.rms_dev, f.volume, rel(f.volume), f.volume / rec.report.volume - 1.0, bytes as f64 / 1e6, t_fit, t_write
        );
    }
}
