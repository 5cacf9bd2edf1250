//! Resampling that keeps the organized structure: every k-th angle step and m-th row, by
//! picking samples or averaging k × m blocks (Doi & Sato rendered their 600-million-sample
//! scans at 1/10 × 1/10). The result is again a scan on a regular grid, with its placement
//! adjusted so each new sample sits where its value was measured (or at its block's centre).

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
    #[error("a full turn of {cols} columns cannot be resampled by 1/{k} in angle: {cols} is not a multiple of {k}")]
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
    // Source index ranges of each new row / column.
    let blocks = |n: usize, f: usize, wrap_whole: bool| -> Vec<(usize, usize)> {
        match r.mode {
            ResampleMode::Pick => (0..if wrap_whole { n / f } else { (n - 1) / f + 1 }).map(|a| (a * f, a * f + 1)).collect(),
            ResampleMode::Average => (0..n / f).map(|a| (a * f, a * f + f)).collect(),
        }
    };
    let rb = blocks(rows, m, false);
    let cb = blocks(cols, k, full);
    let (nr, nc) = (rb.len(), cb.len());
    let mut radii = Vec::with_capacity(nr * nc);
    let mut status = Vec::with_capacity(nr * nc);
    let mut rgb = scan.rgb().map(|_| Vec::with_capacity(nr * nc));
    for &(i0, i1) in &rb {
        for &(j0, j1) in &cb {
            let (mut sum, mut n, mut csum, mut cn) = (0.0, 0usize, [0u64; 3], 0u64);
            for i in i0..i1 {
                for j in j0..j1 {
                    let q = i * cols + j;
                    let valid = scan.status()[q] != SampleStatus::Void;
                    if valid {
                        sum += scan.radii()[q];
                        n += 1;
                    }
                    if let Some(c) = scan.rgb() {
                        if valid || n == 0 {
                            for (s, &v) in csum.iter_mut().zip(&c[q]) {
                                *s += v as u64;
                            }
                            cn += 1;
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
                let cn = cn.max(1);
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
