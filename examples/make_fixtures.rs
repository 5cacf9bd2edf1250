//! Regenerates the scan fixtures in `fixtures/` (deterministic): `cargo run --release --example make_fixtures`.
//!
//! Each fixture is an NPY matrix with a JSON sidecar; together they cover full turns and
//! sectors, voids (scattered, a dropout band, void border rows), zeros, NaN, spikes and colour.

use orgmesh::io::depth::write_npy_rgb;
use orgmesh::io::{write_npy, Matrix};
use orgmesh::synth;
use std::path::Path;

/// A small deterministic generator (64-bit LCG), so fixtures never depend on a crate's RNG.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn save(dir: &Path, name: &str, rows: usize, cols: usize, data: Vec<f64>, meta: serde_json::Value) {
    write_npy(&dir.join(format!("{name}.npy")), &Matrix { rows, cols, data }).expect("write npy");
    std::fs::write(dir.join(format!("{name}.json")), serde_json::to_string_pretty(&meta).unwrap() + "\n").expect("write json");
}

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    std::fs::create_dir_all(dir.join("rgb")).unwrap();
    let mut rng = Lcg(20261213);

    // Surface of revolution: the exact-volume oracle (planar quads).
    let (rows, cols) = (33, 64);
    let s = synth::sample(rows, cols, 0.0, 48.0, None, |_, z| 12.0 + 4.0 * (z / 8.0).sin());
    save(&dir, "revolution", rows, cols, s.radii().to_vec(), serde_json::json!({"theta_step_deg": 360.0 / 64.0, "z_step": 1.5}));

    // Lobed vase with a dropout band, scattered voids, spikes, an all-void top row, colour.
    let (rows, cols) = (48, 96);
    let s = synth::sample(rows, cols, 0.0, 70.5, None, |t, z| synth::vase_radius(20.0, 8.0, 70.5, 0.1, 5.0, t, z));
    let mut r = s.radii().to_vec();
    for i in 0..rows {
        for j in 0..cols {
            let k = i * cols + j;
            let u = rng.next();
            if i == rows - 1 || ((20..26).contains(&i) && (30..50).contains(&j)) || u < 0.05 {
                r[k] = f64::NAN;
            } else if u > 0.995 {
                r[k] *= 1.6;
            }
        }
    }
    save(&dir, "vase-voids", rows, cols, r, serde_json::json!({"theta_step_deg": 3.75, "z_step": 1.5, "rgb": "rgb/vase-voids.npy"}));
    let rgb: Vec<[u8; 3]> = (0..rows * cols).map(|k| [(40 + 4 * (k / cols)) as u8, (2 * (k % cols)) as u8, 200u8]).collect();
    write_npy_rgb(&dir.join("rgb/vase-voids.npy"), rows, cols, &rgb).expect("write rgb");

    // Off-axis ellipsoid (smooth r(θ, z)), 60 % of a turn missing its ends: a 216° sector.
    let (rows, cols) = (30, 55);
    let (a, b, c, cx) = (30.0, 22.0, 40.0, 8.0);
    let zmax = 0.9 * c * (1.0f64 - cx * cx / (a * a)).sqrt();
    let s = synth::sample(rows, cols, -zmax, zmax, Some(216.0), |t, z| synth::ellipsoid_radius(a, b, c, cx, t, z));
    save(
        &dir,
        "ellipsoid-sector",
        rows,
        cols,
        s.radii().to_vec(),
        serde_json::json!({"theta_step_deg": 4.0, "theta0_deg": -108.0, "z_step": 2.0 * zmax / 29.0, "z0": -zmax, "closure": "sector"}),
    );

    // Noise torture: random radii with zeros, negatives, NaN, infinities and huge spikes.
    let (rows, cols) = (17, 23);
    let r: Vec<f64> = (0..rows * cols)
        .map(|_| {
            let u = rng.next();
            match u {
                u if u < 0.15 => f64::NAN,
                u if u < 0.20 => 0.0,
                u if u < 0.22 => -1.0,
                u if u < 0.24 => f64::INFINITY,
                u if u < 0.27 => 500.0 * rng.next() + 100.0,
                _ => 5.0 + 10.0 * rng.next(),
            }
        })
        .collect();
    save(&dir, "spiky-zeros", rows, cols, r, serde_json::json!({"z_step": 0.8}));

    // A relief sector with 60 % voids: a shallow 40° patch, like a coin or tablet face.
    let (rows, cols) = (25, 31);
    let r: Vec<f64> = (0..rows * cols)
        .map(|k| {
            let (i, j) = (k / cols, k % cols);
            if rng.next() < 0.6 {
                f64::NAN
            } else {
                50.0 + 1.5 * ((i as f64) / 3.0).sin() * ((j as f64) / 4.0).cos()
            }
        })
        .collect();
    save(&dir, "relief-sector-voids", rows, cols, r, serde_json::json!({"theta_step_deg": 40.0 / 30.0, "z_step": 1.0, "closure": "sector"}));
    // Half-interlaced rows (odd rows half a step further on), an odd column count that is a
    // multiple of 3, and a few voids: the hexagon family's home grid.
    let (rows, cols) = (40, 99);
    let step = 360.0 / cols as f64;
    let r: Vec<f64> = (0..rows * cols)
        .map(|k| {
            let (i, j) = (k / cols, k % cols);
            let shift = if i % 2 == 1 { 0.5 } else { 0.0 };
            let theta = ((j as f64 + shift) * step).to_radians();
            if rng.next() < 0.03 {
                f64::NAN
            } else {
                synth::vase_radius(18.0, 6.0, 58.5, 0.12, 4.0, theta, i as f64 * 1.5)
            }
        })
        .collect();
    save(&dir, "vase-interlaced", rows, cols, r, serde_json::json!({"theta_step_deg": step, "z_step": 1.5, "sampling": "interlaced"}));
    println!("fixtures written to {}", dir.display());
}
