//! Resampling that keeps the organized structure: every k-th angle step and m-th row, by
//! picking samples or averaging k × m blocks (Doi & Sato rendered their 600-million-sample
//! scans at 1/10 × 1/10). The result is again a scan on a regular grid, with its placement
//! adjusted so each new sample sits where its value was measured (or at its block's centre).
//!
//! **Factors that do not divide the grid.** Along the rows, and along the columns of a sector,
//! the last block may be partial (`p < f` of its `f` samples exist):
//! - `Pick` keeps its first sample, which lies on the coarse grid like every other pick
//!   (so `n` samples give `⌊(n − 1) / f⌋ + 1`).
//! - `Average` keeps the samples of the partial block that lie symmetrically about the block's
//!   grid position (its centre as if it were whole, `a·f + (f − 1)/2`): the `2p − f` samples
//!   from index `a·f + f − p` to the end. Their mean then belongs exactly where the sample is
//!   placed (for a linear field it is the value there). A partial block with `p ≤ f/2` does
//!   not reach its centre and is dropped. Whole blocks are averaged as they are.
//!
//! A full turn cannot have a partial block: the seam would be a shorter step than the others,
//! so the angle factor must divide the column count (the error names factors that do).
//! Interlaced rows keep their half-step shift only with angle factor 1; averaging them over
//! rows would mix the two offsets and is refused, picking every `m`-th row keeps the
//! alternation for odd `m` and gives sequential rows for even `m`.

use super::{ClosureSpec, SampleStatus, Scan, ScanError};
use crate::grid::{Closure, Sampling};
use serde::Serialize;
use std::str::FromStr;

/// How a new sample gets its value.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ResampleMode {
    /// Mean of the valid samples of each `k × m` block, placed at the block centre; a block
    /// with none is void. Default: it also lowers ranging noise by `√(k·m)`.
    #[default]
    Average,
    /// Sample `(i·m, j·k)` as it is, with its status.
    Pick,
}

impl FromStr for ResampleMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "average" => Ok(ResampleMode::Average),
            "pick" => Ok(ResampleMode::Pick),
            _ => Err(format!("unknown resample mode '{s}' (expected average or pick)")),
        }
    }
}

/// Keep every `theta`-th column and `z`-th row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Resample {
    /// Angle factor `k ≥ 1`.
    pub theta: usize,
    /// Height factor `m ≥ 1`.
    pub z: usize,
    /// Pick or average.
    pub mode: ResampleMode,
}

/// Why a scan cannot be resampled so (user input).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ResampleError {
    /// A factor is zero.
    #[error("resampling factors must be at least 1, got {theta} × {z}")]
    ZeroFactor {
        /// Angle factor.
        theta: usize,
        /// Height factor.
        z: usize,
    },
    /// A full turn must keep whole steps across the seam.
    #[error("a full turn of {cols} columns cannot be resampled by 1/{k} in angle: {cols} is not a multiple of {k}, and the seam would get a shorter step{}", divisors_hint(*.cols, *.k))]
    SeamMismatch {
        /// Columns.
        cols: usize,
        /// Angle factor.
        k: usize,
    },
    /// Interlaced rows constrain the factors.
    #[error("interlaced rows can only be resampled with angle factor 1 (got {k}) and, when averaging, height factor 1 (got {m}): the half-step shift would not survive")]
    Interlaced {
        /// Angle factor.
        k: usize,
        /// Height factor.
        m: usize,
    },
    /// The result is too small or the scan is unusable.
    #[error(transparent)]
    Scan(#[from] ScanError),
}

/// ` (factors near K that divide it: a, b)`, for the seam error.
fn divisors_hint(cols: usize, k: usize) -> String {
    let below = (2..k).rev().find(|d| cols % d == 0);
    let above = (k + 1..=cols).find(|d| cols % d == 0);
    let list: Vec<String> = below.into_iter().chain(above).map(|d| d.to_string()).collect();
    if list.is_empty() {
        String::new()
    } else {
        format!(" (factors near {k} that divide {cols}: {})", list.join(", "))
    }
}

/// Source index ranges `[start, end)` of the new samples along one axis of `n` samples for
/// factor `f` (see the module doc for partial blocks; `wrap`: a full turn, `f` divides `n`).
fn blocks(n: usize, f: usize, mode: ResampleMode, wrap: bool) -> Vec<(usize, usize)> {
    let count = if wrap { n / f } else { n.div_ceil(f) };
    (0..count)
        .filter_map(|a| {
            let start = a * f;
            let p = (n - start).min(f);
            match mode {
                ResampleMode::Pick => Some((start, start + 1)),
                ResampleMode::Average if p == f => Some((start, start + f)),
                // 2p − f samples symmetric about start + (f − 1)/2; none when p ≤ f/2.
                ResampleMode::Average => (2 * p > f).then_some((start + f - p, n)),
            }
        })
        .collect()
}

/// Resamples a scan; see [`ResampleMode`] for how values and positions are chosen.
pub fn resample(scan: &Scan, r: &Resample) -> Result<Scan, ResampleError> {
    let (k, m) = (r.theta, r.z);
    if k == 0 || m == 0 {
        return Err(ResampleError::ZeroFactor { theta: k, z: m });
    }
    let p = scan.placement()?;
    let (rows, cols) = (scan.rows(), scan.cols());
    let full = p.grid.closure() == Closure::FullTurn;
    let interlaced = p.grid.sampling() == Sampling::Interlaced;
    if interlaced && (k > 1 || (m > 1 && r.mode == ResampleMode::Average)) {
        return Err(ResampleError::Interlaced { k, m });
    }
    if full && cols % k != 0 {
        return Err(ResampleError::SeamMismatch { cols, k });
    }
    let rb = blocks(rows, m, r.mode, false);
    let cb = blocks(cols, k, r.mode, full);
    let (nr, nc) = (rb.len(), cb.len());
    let mut radii = Vec::with_capacity(nr * nc);
    let mut status = Vec::with_capacity(nr * nc);
    let mut rgb = scan.rgb().map(|_| Vec::with_capacity(nr * nc));
    for &(i0, i1) in &rb {
        for &(j0, j1) in &cb {
            // Colour: the mean over the valid samples, or over all of them when none is valid.
            let (mut sum, mut n, mut cvalid, mut call) = (0.0, 0usize, [0u64; 3], [0u64; 3]);
            let mut total = 0u64;
            for i in i0..i1 {
                for j in j0..j1 {
                    let q = i * cols + j;
                    let valid = scan.status()[q] != SampleStatus::Void;
                    if valid {
                        sum += scan.radii()[q];
                        n += 1;
                    }
                    total += 1;
                    if let Some(c) = scan.rgb() {
                        for k in 0..3 {
                            call[k] += c[q][k] as u64;
                            if valid {
                                cvalid[k] += c[q][k] as u64;
                            }
                        }
                    }
                }
            }
            let src = i0 * cols + j0;
            match r.mode {
                ResampleMode::Pick => {
                    radii.push(scan.radii()[src]);
                    status.push(scan.status()[src]);
                }
                ResampleMode::Average if n > 0 => {
                    radii.push(sum / n as f64);
                    status.push(SampleStatus::Valid);
                }
                ResampleMode::Average => {
                    radii.push(f64::NAN);
                    status.push(SampleStatus::Void);
                }
            }
            if let Some(out) = rgb.as_mut() {
                let (csum, cn) = if n > 0 { (cvalid, n as u64) } else { (call, total.max(1)) };
                out.push(csum.map(|s| ((s + cn / 2) / cn) as u8));
            }
        }
    }
    let mut meta = scan.meta.clone();
    let centre = |f: usize| if r.mode == ResampleMode::Average { (f as f64 - 1.0) / 2.0 } else { 0.0 };
    meta.theta_step_deg = Some(p.theta_step_deg * k as f64);
    meta.theta0_deg = p.theta0_deg + centre(k) * p.theta_step_deg;
    meta.z_step = p.z_step * m as f64;
    meta.z0 = p.z0 + centre(m) * p.z_step;
    meta.closure = if full { ClosureSpec::Full } else { ClosureSpec::Sector };
    // Picking every m-th interlaced row keeps the alternation only for odd m.
    if interlaced && m % 2 == 0 {
        meta.sampling = Sampling::Sequential;
    }
    let mut out = Scan::new(nr, nc, radii, meta)?;
    out.set_status(status);
    if let Some(c) = rgb {
        out = out.with_rgb(nr, nc, c)?;
    }
    out.placement()?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scan::ScanMeta;

    /// A sector scan with the linear field `10 + 0.1 i + 0.05 j` (step 2°, dz 0.5, z0 1).
    fn linear(rows: usize, cols: usize) -> Scan {
        let meta = ScanMeta { theta_step_deg: Some(2.0), z_step: 0.5, z0: 1.0, closure: ClosureSpec::Sector, ..ScanMeta::default() };
        Scan::from_fn(rows, cols, meta, |i, j| 10.0 + 0.1 * i as f64 + 0.05 * j as f64).unwrap()
    }

    fn avg(theta: usize, z: usize) -> Resample {
        Resample { theta, z, mode: ResampleMode::Average }
    }

    #[test]
    fn block_ranges_for_partial_last_blocks() {
        use ResampleMode::*;
        assert_eq!(blocks(11, 4, Average, false), vec![(0, 4), (4, 8), (9, 11)]);
        assert_eq!(blocks(10, 4, Average, false), vec![(0, 4), (4, 8)]); // p = 2 = f/2: dropped
        assert_eq!(blocks(13, 5, Average, false), vec![(0, 5), (5, 10), (12, 13)]);
        assert_eq!(blocks(10, 3, Average, false), vec![(0, 3), (3, 6), (6, 9)]);
        assert_eq!(blocks(12, 3, Average, false), vec![(0, 3), (3, 6), (6, 9), (9, 12)]);
        assert_eq!(blocks(10, 4, Pick, false), vec![(0, 1), (4, 5), (8, 9)]);
        assert_eq!(blocks(12, 4, Pick, true), vec![(0, 1), (4, 5), (8, 9)]);
        assert_eq!(blocks(3, 5, Average, false), vec![(2, 3)]);
    }

    #[test]
    fn partial_average_blocks_sit_on_the_grid_with_exact_linear_values() {
        // 11 rows by 4: blocks centred at rows 1.5, 5.5 and (partial, rows 9 and 10) 9.5;
        // 32 columns by 3: centres 1, 4, …, 28 and (partial, column 31 alone) 31.
        let a = resample(&linear(11, 32), &avg(3, 4)).unwrap();
        assert_eq!((a.rows(), a.cols()), (3, 11));
        let p = a.placement().unwrap();
        assert_eq!((p.z_step, p.z0, p.theta_step_deg, p.theta0_deg), (2.0, 1.75, 6.0, 2.0));
        for i in 0..3 {
            for j in 0..11 {
                let want = 10.0 + 0.1 * (4.0 * i as f64 + 1.5) + 0.05 * (3.0 * j as f64 + 1.0);
                assert!((a.r(i, j) - want).abs() < 1e-12, "({i}, {j}): {} vs {want}", a.r(i, j));
            }
        }
        // The same field picked: every sample is an original one at (4i, 3j), the partial
        // blocks included (rows 0, 4, 8; columns 0, 3, …, 30).
        let k = resample(&linear(11, 32), &Resample { theta: 3, z: 4, mode: ResampleMode::Pick }).unwrap();
        assert_eq!((k.rows(), k.cols()), (3, 11));
        assert_eq!(k.r(2, 10), 10.0 + 0.1 * 8.0 + 0.05 * 30.0);
        assert_eq!(k.placement().unwrap().z0, 1.0);
    }

    #[test]
    fn partial_block_voids_and_colour() {
        let mut s = linear(11, 4);
        let mut r = s.radii().to_vec();
        r[9 * 4] = f64::NAN; // the partial row block (rows 9, 10) keeps row 10 in column 0
        r[9 * 4 + 1] = f64::NAN;
        r[10 * 4 + 1] = f64::NAN; // and has nothing in column 1
        s = Scan::new(11, 4, r, s.meta.clone()).unwrap();
        let rgb: Vec<[u8; 3]> = (0..44).map(|q| if q == 9 * 4 { [200, 0, 0] } else { [10, 20, 30] }).collect();
        s = s.with_rgb(11, 4, rgb).unwrap();
        let a = resample(&s, &avg(1, 4)).unwrap();
        assert_eq!(a.r(2, 0), 10.0 + 0.1 * 10.0);
        assert_eq!(a.status()[2 * 4 + 1], SampleStatus::Void);
        // A void's colour does not leak into a block with valid samples.
        assert_eq!(a.rgb().unwrap()[2 * 4], [10, 20, 30]);
    }

    #[test]
    fn full_turns_need_a_dividing_angle_factor_and_interlacing_rules_hold() {
        let meta = ScanMeta { z_step: 1.0, ..ScanMeta::default() };
        let s = Scan::from_fn(10, 30, meta, |_, _| 5.0).unwrap();
        let e = resample(&s, &avg(4, 3)).unwrap_err();
        assert_eq!(e, ResampleError::SeamMismatch { cols: 30, k: 4 });
        assert!(e.to_string().ends_with("30 is not a multiple of 4, and the seam would get a shorter step (factors near 4 that divide 30: 3, 5)"), "{e}");
        // Rows may be partial on a full turn: 10 rows by 3 average to 3 rows (the lone 10th
        // row cannot reach its block centre), picked to 4.
        assert_eq!(resample(&s, &avg(5, 3)).unwrap().rows(), 3);
        assert_eq!(resample(&s, &Resample { theta: 5, z: 3, mode: ResampleMode::Pick }).unwrap().rows(), 4);
        let mut il = s.clone();
        il.meta.sampling = Sampling::Interlaced;
        let odd = resample(&il, &Resample { theta: 1, z: 3, mode: ResampleMode::Pick }).unwrap();
        assert_eq!((odd.rows(), odd.meta.sampling), (4, Sampling::Interlaced));
        let even = resample(&il, &Resample { theta: 1, z: 4, mode: ResampleMode::Pick }).unwrap();
        assert_eq!((even.rows(), even.meta.sampling), (3, Sampling::Sequential));
        assert!(matches!(resample(&il, &avg(1, 3)), Err(ResampleError::Interlaced { .. })));
    }
}
