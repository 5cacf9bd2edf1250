//! Topology watermarks: a 64-bit mark in a 256×512 scan survives export to OBJ and PLY and any
//! change of the radii (noise, smoothing, a local enlargement), because it lives in the face
//! shapes only.

use orgmesh::io::{write_npy, Matrix};
use orgmesh::*;
use std::path::{Path, PathBuf};
use std::process::Command;

const MARK: &str = "c0ffee0123456789";

fn dir() -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("watermark");
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn base() -> Vec<f64> {
    let s = synth::sample(256, 512, 0.0, 200.0, None, |t, z| synth::vase_radius(50.0, 15.0, 200.0, 0.1, 5.0, t, z));
    s.radii().to_vec()
}

/// Noise (deterministic), a 3×3 mean smoothing pass, and a +20 % local enlargement.
fn perturbed(r: &[f64]) -> Vec<Vec<f64>> {
    let (rows, cols) = (256, 512);
    let noisy: Vec<f64> = r.iter().enumerate().map(|(k, &x)| x + 0.3 * (((k * 2654435761) % 1000) as f64 / 1000.0 - 0.5)).collect();
    let smooth: Vec<f64> = (0..rows * cols)
        .map(|k| {
            let (i, j) = (k / cols, k % cols);
            let mut s = 0.0;
            let mut n = 0.0;
            for di in -1i64..=1 {
                for dj in -1i64..=1 {
                    let ii = i as i64 + di;
                    if ii < 0 || ii >= rows as i64 {
                        continue;
                    }
                    let jj = (j as i64 + dj).rem_euclid(cols as i64) as usize;
                    s += r[ii as usize * cols + jj];
                    n += 1.0;
                }
            }
            s / n
        })
        .collect();
    let enlarged: Vec<f64> = r
        .iter()
        .enumerate()
        .map(|(k, &x)| {
            let (i, j) = ((k / cols) as f64, (k % cols) as f64);
            let w = (-((i - 128.0).powi(2) + (j - 100.0).powi(2)) / 200.0).exp();
            x * (1.0 + 0.2 * w)
        })
        .collect();
    vec![noisy, smooth, enlarged]
}

fn run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_orgmesh")).args(args).output().unwrap()
}

#[test]
fn a_64_bit_mark_survives_export_and_radius_changes() {
    let d = dir();
    let mut variants = vec![base()];
    variants.extend(perturbed(&variants[0]));
    let mut listings = Vec::new();
    for (n, radii) in variants.iter().enumerate() {
        let scan = d.join(format!("s{n}.npy"));
        write_npy(&scan, &Matrix { rows: 256, cols: 512, data: radii.clone() }).unwrap();
        for (mode, ext) in [("object", "obj"), ("object", "ply"), ("scene", "ply")] {
            let out = d.join(format!("s{n}-{mode}.{ext}"));
            let o = run(&["reconstruct", scan.to_str().unwrap(), "--z-step", "0.8", "--mode", mode, "--mesh", "hex", "--watermark", MARK, "-o", out.to_str().unwrap()]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let r = run(&["watermark", "read", out.to_str().unwrap()]);
            assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
            assert_eq!(String::from_utf8_lossy(&r.stdout).trim(), MARK, "variant {n} {mode} {ext}");
            let c = run(&["check", out.to_str().unwrap()]);
            assert!(c.status.success(), "{}", String::from_utf8_lossy(&c.stdout));
            if mode == "object" && ext == "obj" {
                let mesh = orgmesh::io::read_mesh(&out).unwrap();
                listings.push(mesh.faces);
            }
        }
    }
    // The listing (and so the mark) is the same for every set of radii.
    assert!(listings.windows(2).all(|w| w[0] == w[1]));
}

#[test]
fn the_mark_is_in_the_listing_and_needs_hexagons() {
    let grid = GridSpec::new(256, 512, Closure::FullTurn, Sampling::Sequential).unwrap();
    let payload = orgmesh::watermark::parse_hex(MARK).unwrap();
    let t = Topology::watermarked(grid, &payload).unwrap();
    let plain = Topology::new(grid, MeshKind::Hex).unwrap();
    assert!(t.is_watermarked() && t.face_count() == t.faces().len() && t.faces() != plain.faces());
    // Reading the listing alone gives the mark back.
    let mut mesh = PolyMesh { positions: vec![[0.0; 3]; 256 * 512], ..Default::default() };
    for f in t.faces().iter() {
        mesh.faces.push(f);
        mesh.tags.push(FaceTag::Unknown);
    }
    let found = orgmesh::watermark::read(&mesh).unwrap();
    assert_eq!(found.payload, payload);
    assert!(found.frames > 100, "{found:?}");
    // Other kinds refuse a mark; too small a grid says so; an unmarked file has none.
    let scan = synth::sample(20, 30, 0.0, 10.0, None, |_, _| 5.0);
    let e = reconstruct(&scan, &ReconstructOptions { kind: MeshKind::Quad, watermark: Some(payload.clone()), ..Default::default() });
    assert!(matches!(e, Err(ReconstructError::WatermarkKind { .. })));
    let small = GridSpec::new(6, 9, Closure::FullTurn, Sampling::Sequential).unwrap();
    assert!(Topology::watermarked(small, &payload).is_err());
    let mut unmarked = PolyMesh { positions: vec![[0.0; 3]; 256 * 512], ..Default::default() };
    for f in plain.faces().iter() {
        unmarked.faces.push(f);
        unmarked.tags.push(FaceTag::Unknown);
    }
    assert!(orgmesh::watermark::read(&unmarked).is_err());
    assert!(orgmesh::watermark::parse_hex("xyz").is_err() && orgmesh::watermark::parse_hex("").is_err());
}
