//! The operator commands end to end: `filter`, `modify`, `fuse` and `reconstruct --filter /
//! --modify` write scans whose status mask survives the round trip, change only what they
//! say, never change the face listing, and refuse bad specs with the bad part named.

mod common;

use common::{tmpdir, Case};
use orgmesh::io::npy::read_npy;
use std::path::{Path, PathBuf};

/// A smooth full-turn head-like scan, 40 × 64, with two spikes and a void.
fn write_scan(d: &Path) -> PathBuf {
    let (rows, cols) = (40usize, 64usize);
    let mut text = String::new();
    for i in 0..rows {
        let row: Vec<String> = (0..cols)
            .map(|j| {
                let t = j as f64 / cols as f64 * std::f64::consts::TAU;
                let r = 50.0 + 4.0 * (2.0 * t).cos() + 3.0 * (i as f64 / 9.0).sin();
                match (i, j) {
                    (10, 20) => format!("{}", r + 6.0),
                    (25, 40) => format!("{}", r - 6.0),
                    (30, 5) => "nan".to_string(),
                    _ => format!("{r}"),
                }
            })
            .collect();
        text.push_str(&row.join(" "));
        text.push('\n');
    }
    let p = d.join("s.txt");
    std::fs::write(&p, text).unwrap();
    std::fs::write(d.join("s.json"), r#"{"z_step": 1.5}"#).unwrap();
    p
}

fn matrix(p: &Path) -> (usize, usize, Vec<f64>) {
    let m = read_npy(p).unwrap();
    (m.rows, m.cols, m.data)
}

fn report(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// The face lines of an OBJ file (the listing), in order.
fn obj_faces(p: &Path) -> Vec<String> {
    std::fs::read_to_string(p).unwrap().lines().filter(|l| l.starts_with("f ")).map(str::to_string).collect()
}

#[test]
fn filter_replaces_the_spikes_records_them_and_the_reconstruction_counts_them() {
    let d = tmpdir("ops-cli-filter");
    write_scan(&d);
    Case::new("filter-default-denoise", &d, &["filter", "s.txt", "-o", "f.npy", "--report", "f-report.json"], 0)
        .says(&["denoise:", "2 spikes replaced"])
        .leaves(&["f.npy", "f.json", "f.status.npy"])
        .check();
    let side = report(&d.join("f.json"));
    assert_eq!(side["status"], "f.status.npy");
    let rep = report(&d.join("f-report.json"));
    assert_eq!((rep["samples"]["replaced"].as_u64(), rep["samples"]["void"].as_u64()), (Some(2), Some(1)), "{rep}");
    assert_eq!(rep["steps"][0]["spikes"]["detected"], 2);
    // The status mask is read back with the scan: the reconstruction reports the replaced samples.
    Case::new("reconstruct-filtered-scan", &d, &["reconstruct", "f.npy", "-o", "f.obj", "--faces", "polygons", "--report", "r.json"], 0).check();
    let r = report(&d.join("r.json"));
    assert_eq!((r["replaced"].as_u64(), r["voids_filled"].as_u64(), r["condition"].as_str()), (Some(2), Some(1), Some("solid")), "{r}");
    // Noise moves points, never connectivity.
    Case::new("reconstruct-unfiltered-scan", &d, &["reconstruct", "s.txt", "-o", "s.obj", "--faces", "polygons"], 0).check();
    assert_eq!(obj_faces(&d.join("s.obj")), obj_faces(&d.join("f.obj")));
    // Inpainting later keeps the record and adds the fills.
    Case::new("filter-inpaint-only", &d, &["filter", "f.npy", "--op", "none", "--inpaint", "inpaint", "-o", "g.npy", "--report", "g-report.json"], 0)
        .says(&["--inpaint: 1 voids filled"])
        .check();
    let g = report(&d.join("g-report.json"));
    assert_eq!((g["samples"]["replaced"].as_u64(), g["samples"]["filled"].as_u64(), g["samples"]["void"].as_u64()), (Some(2), Some(1), Some(0)), "{g}");
    assert!(g["steps"].as_array().unwrap().is_empty(), "{g}");
}

#[test]
fn one_reconstruct_command_equals_filter_then_modify_then_reconstruct() {
    let d = tmpdir("ops-cli-pipeline");
    write_scan(&d);
    let op = "cos:9x13:+0.2";
    Case::new("filter-median", &d, &["filter", "s.txt", "--op", "median:3", "--op", "gauss:0.8mm", "-o", "a.npy"], 0).check();
    Case::new("modify-at-sample", &d, &["modify", "a.npy", "--at", "20,32", "--op", op, "-o", "b.npy", "--report", "b-report.json"], 0).check();
    Case::new("reconstruct-from-steps", &d, &["reconstruct", "b.npy", "-o", "b.ply", "--report", "b-rec.json"], 0).check();
    let mod_at = format!("{op}@20,32");
    Case::new(
        "reconstruct-filter-modify",
        &d,
        &["reconstruct", "s.txt", "--filter", "median:3", "--filter", "gauss:0.8mm", "--modify", &mod_at, "-o", "c.ply", "--report", "c.json"],
        0,
    )
    .check();
    assert_eq!(std::fs::read(d.join("b.ply")).unwrap(), std::fs::read(d.join("c.ply")).unwrap());
    let c = report(&d.join("c.json"));
    let steps: Vec<&str> = c["operators"].as_array().unwrap().iter().map(|s| s["step"].as_str().unwrap()).collect();
    assert_eq!(steps, ["median:3", "gauss:0.8mm", mod_at.as_str()]);
    // Only the operator's support changed: 9 rows × 13 columns round sample (20, 32).
    let ((rows, cols, a), (_, _, b)) = (matrix(&d.join("a.npy")), matrix(&d.join("b.npy")));
    for k in 0..rows * cols {
        let (i, j) = (k / cols, k % cols);
        let inside = i.abs_diff(20) <= 4 && j.abs_diff(32) <= 6;
        if !inside {
            assert_eq!(a[k].to_bits(), b[k].to_bits(), "({i}, {j}) outside the support changed");
        }
    }
    // The raised cosine is elliptic: the samples strictly inside its ellipse move.
    let inside = (-4i32..=4).flat_map(|di| (-6i32..=6).map(move |dj| (di, dj))).filter(|&(di, dj)| (2.0 * di as f64 / 9.0).powi(2) + (2.0 * dj as f64 / 13.0).powi(2) < 1.0).count();
    assert_eq!(report(&d.join("b-report.json"))["changed"].as_u64(), Some(inside as u64));
}

#[test]
fn a_user_kernel_file_of_equal_weights_is_the_mean() {
    let d = tmpdir("ops-cli-kernel");
    write_scan(&d);
    std::fs::write(d.join("k.txt"), "1 1 1\n1 1 1\n1 1 1\n").unwrap();
    Case::new("filter-user-kernel", &d, &["filter", "s.txt", "--op", "kernel:k.txt", "-o", "k.npy"], 0).check();
    Case::new("filter-mean", &d, &["filter", "s.txt", "--op", "mean:3", "-o", "m.npy"], 0).check();
    let ((_, _, k), (_, _, m)) = (matrix(&d.join("k.npy")), matrix(&d.join("m.npy")));
    assert!(k.iter().zip(&m).all(|(a, b)| (a - b).abs() <= 1e-12 * b.abs() || (a.is_nan() && b.is_nan())));
    std::fs::write(d.join("even.txt"), "1 1\n1 1\n").unwrap();
    Case::new("filter-user-kernel-even", &d, &["filter", "s.txt", "--op", "kernel:even.txt", "-o", "e.npy"], 1).says(&["even.txt"]).leaves_none(&["e.npy"]).check();
}

#[test]
fn a_graft_takes_the_patch_and_a_fusion_of_a_scan_with_itself_is_the_scan() {
    let d = tmpdir("ops-cli-graft");
    write_scan(&d);
    Case::new("filter-for-graft", &d, &["filter", "s.txt", "-o", "t.npy"], 0).check();
    Case::new(
        "modify-graft",
        &d,
        &["modify", "t.npy", "--at", "20,32", "--op", "flat=0.25:8x10:1", "--from", "s.txt", "--window", "16:24,27:37", "--offset", "none", "-o", "g.npy"],
        0,
    )
    .check();
    let ((_, cols, g), (_, _, t)) = (matrix(&d.join("g.npy")), matrix(&d.join("t.npy")));
    let s = orgmesh::io::text::read_text_matrix(&d.join("s.txt")).unwrap().data;
    // The flat top's full-weight core (the middle half of each side) is the donor's radii.
    for i in 18..22 {
        for j in 30..34 {
            let k = i * cols + j;
            assert!((g[k] - s[k]).abs() <= 1e-9, "({i}, {j}): {} vs donor {}", g[k], s[k]);
        }
    }
    assert_eq!(g[cols].to_bits(), t[cols].to_bits());
    Case::new("modify-graft-wrong-mask-size", &d, &["modify", "t.npy", "--at", "20,32", "--op", "flat:8x8:1", "--from", "s.txt", "--window", "16:24,27:37", "-o", "h.npy"], 1)
        .says(&["is 8×10 samples on this grid, so give flat:8x10:1"])
        .leaves_none(&["h.npy", "h.json"])
        .check();
    Case::new("fuse-with-itself", &d, &["fuse", "t.npy", "t.npy", "-o", "u.npy", "--report", "u-report.json"], 0).check();
    let (_, _, u) = matrix(&d.join("u.npy"));
    assert!(u.iter().zip(&t).all(|(a, b)| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())));
}

#[test]
fn bad_operator_specs_are_refused_with_the_bad_part_named_and_nothing_written() {
    let d = tmpdir("ops-cli-errors");
    write_scan(&d);
    let cases: [(&str, &[&str], &str); 7] = [
        ("filter-unknown-kernel", &["filter", "s.txt", "--op", "blur:3", "-o", "x.npy"], "--op"),
        ("filter-even-median", &["filter", "s.txt", "--op", "median:4", "-o", "x.npy"], "median window = 4"),
        ("filter-bad-spike-k", &["filter", "s.txt", "--spikes", "-1", "-o", "x.npy"], "--spikes"),
        ("modify-target-off-grid", &["modify", "s.txt", "--at", "40,3", "--op", "sine:5x5:+0.1", "-o", "x.npy"], "not on the 40×64 grid"),
        ("modify-no-target", &["modify", "s.txt", "--op", "sine:5x5:+0.1", "-o", "x.npy"], "--at I,J or --at-pos"),
        ("modify-collapsing-amount", &["modify", "s.txt", "--at", "3,3", "--op", "sine:5x5:-1.5", "-o", "x.npy"], "relative amount = -1.5 is outside (-1, ∞)"),
        ("reconstruct-modify-without-target", &["reconstruct", "s.txt", "--modify", "median:3", "-o", "x.ply"], "not a located modification"),
    ];
    for (name, args, says) in cases {
        Case::new(name, &d, args, 1).says(&[says]).leaves_none(&["x.npy", "x.json", "x.ply"]).check();
    }
}

/// Doi & Sato's Fig. 9 on a real head: the nose tip of `fran_cut` lengthened by 20 % of its
/// radial distance, placed by position; the solid must stay valid (external checkers:
/// verify/run-matrix reconstructs the same edit).
#[test]
fn the_nose_of_fran_is_enlarged_by_twenty_percent_at_a_position() {
    let fran = common::real("cyberware-fran/fran_cut");
    let d = tmpdir("ops-cli-nose");
    let f = fran.to_str().unwrap();
    Case::new("import-fran-for-nose", &d, &["import", f, "-o", "fran.npy"], 0).check();
    Case::new("modify-fran-nose", &d, &["modify", "fran.npy", "--at-pos", "187,172.8", "--op", "sine:64x40:+0.2", "-o", "nose.npy", "--report", "nose-report.json"], 0).check();
    let ((rows, cols, a), (_, _, b)) = (matrix(&d.join("fran.npy")), matrix(&d.join("nose.npy")));
    let (mut changed, mut outside) = (0, 0);
    let (mut max_ratio, mut at) = (0.0f64, (0, 0));
    for k in 0..rows * cols {
        let (i, j) = (k / cols, k % cols);
        if a[k].to_bits() != b[k].to_bits() {
            changed += 1;
            // The support: 64 rows round z = 172.8 (row 216), 40 columns round θ = 187° (column 265).
            if i.abs_diff(216) > 32 || j.abs_diff(265) > 20 {
                outside += 1;
            }
            if b[k] / a[k] > max_ratio {
                max_ratio = b[k] / a[k];
                at = (i, j);
            }
        }
    }
    assert_eq!(outside, 0);
    assert!(changed > 2000, "{changed}");
    assert!((max_ratio - 1.2).abs() < 2e-3 && at.0.abs_diff(216) <= 1 && at.1.abs_diff(265) <= 1, "peak ×{max_ratio} at {at:?}");
    Case::new("reconstruct-fran-nose", &d, &["reconstruct", "nose.npy", "-o", "nose.stl", "--report", "rec.json"], 0).peak(400.0).check();
    let r = report(&d.join("rec.json"));
    assert_eq!(r["condition"], "solid", "{r}");
}
