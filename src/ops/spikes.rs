//! Isolated range spikes: found, replaced from their neighbourhood and recorded in the status
//! mask as [`SampleStatus::Replaced`]; and the default denoise pipeline (spikes, then an
//! edge-preserving smoothing).
//!
//! The paper's observation (Doi & Sato, Fig. 8): "each noise is standing alone and isolated",
//! the surrounding points unaffected. A spike is therefore a sample that (1) lies farther from
//! the median of its neighbours than `k` robust standard deviations of those neighbours
//! (`1.4826 × MAD`, the standard deviation for Gaussian noise) and farther than an absolute
//! floor, and (2) stands alone: its cluster (the 8-connected candidates deviating the same
//! way) is small, and no sample of it has a neighbour outside it nearer its own radius than
//! the surface. The second test keeps thin ridges (long clusters) and the corners of raised
//! patches (small clusters touching the patch's other samples); a step's samples are not even
//! candidates, the median sides with them. Each spike is replaced by the median of its
//! neighbours that are not spikes.
//!
//! The neighbourhood is the window's distinct samples other than the sample itself: it wraps
//! across the seam of a full turn and is cut (not clamped) at sector ends and the first and
//! last rows, since a clamped edge sample would vote for itself; voids are left out. On
//! interlaced grids it is the samples whose centres lie within the window (each row's angles).
//! Every neighbour enters moved onto the sample along the sample's tangent plane (slopes by
//! the limiter of `kernels`, from medians of three so a spike nearby cannot tilt it): on a
//! surface seen obliquely the raw radii of a 5×5 window spread by the slope, which would
//! inflate the MAD and hide spikes (a 10 σ spike was found 5 % of the time that way, 90 %
//! along the plane).

use super::kernels::{self, median, tangent_slopes, Grid, Kernel, RangeSigma, Size};
use super::{Lattice, OpError};
use crate::scan::{SampleStatus, Scan};
use rayon::prelude::*;
use serde::Serialize;

/// Scale from the median absolute deviation to the standard deviation of Gaussian noise.
const MAD_TO_SIGMA: f64 = 1.4826;

/// How spikes are detected. Defaults measured on the synthetic truth of docs/OPERATORS.md ("Filters and spikes")
/// (256×512, σ = 0.05, 1 % spikes of ±5).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SpikeOptions {
    /// A sample deviating from its neighbours' median by more than `k × 1.4826 × MAD` of
    /// those neighbours is a candidate. Default 6, measured on the 256×512 truth (σ = 0.05):
    /// every ±5 mm spike found, 90 % of ±0.5 mm (10 σ) ones, 0.018 % of pure-noise samples
    /// flagged; 4 finds 98 % of the 10 σ ones but flags 0.18 % of the noise (the MAD of 24
    /// neighbours is itself uncertain by ~15 %), 8 flags 0.003 % but finds only 72 %.
    pub k: f64,
    /// Absolute floor of the threshold, in the scan's units: a deviation below it is never a
    /// spike, so flat or quantised regions (MAD ≈ 0) do not flag their last digit. Default
    /// 0.02 (20 µm in mm scans: below the ranging noise of turntable laser scanners, above
    /// f64 and 16-bit range quantisation of such scans).
    pub floor: f64,
    /// Side of the (odd) neighbourhood window in samples. Default 5: 24 neighbours make a
    /// median and MAD that two adjacent spikes barely move; 3 (8 neighbours) flags 0.29 % of
    /// pure noise and misses spikes in pairs, 7 finds fewer small spikes (82 % of 10 σ ones:
    /// the window spans more of the surface's curvature) at twice the cost.
    pub window: usize,
    /// Largest cluster of candidates (8-connected, deviating the same way, touching no sample
    /// at their level) taken for spikes. Default 3: at 1 % density 8 % of the spikes touch
    /// another, and the 256×512 truth holds a triple (missed with 2, leaving a 5 mm error);
    /// a one-sample ridge (one long cluster) or a raised 2×2 bump (4) stays a feature. An
    /// isolated real feature of 1–3 samples cannot be told from spikes and is replaced.
    pub max_cluster: usize,
    /// Fewest present neighbours for a sample to be judged. Default 3, the smallest count
    /// whose median one outlier cannot drag outside the range of the others.
    pub min_neighbours: usize,
}

impl Default for SpikeOptions {
    fn default() -> Self {
        SpikeOptions { k: 6.0, floor: 0.02, window: 5, max_cluster: 3, min_neighbours: 3 }
    }
}

impl SpikeOptions {
    /// Checks the options.
    pub fn validate(&self) -> Result<(), OpError> {
        if !(self.k.is_finite() && self.k > 0.0) {
            return Err(OpError::Parameter { name: "spike k", value: self.k, range: "positive numbers".into() });
        }
        if !(self.floor.is_finite() && self.floor >= 0.0) {
            return Err(OpError::Parameter { name: "spike floor", value: self.floor, range: "non-negative lengths in the scan's units".into() });
        }
        let max = 2 * kernels::MAX_HALF_WIDTH + 1;
        if self.window < 3 || self.window % 2 == 0 || self.window > max {
            return Err(OpError::Parameter { name: "spike window", value: self.window as f64, range: format!("odd sides 3 ..= {max}") });
        }
        let neighbours = self.window * self.window - 1;
        if self.min_neighbours == 0 || self.min_neighbours > neighbours {
            return Err(OpError::Parameter { name: "spike min_neighbours", value: self.min_neighbours as f64, range: format!("1 ..= {neighbours}") });
        }
        Ok(())
    }
}

/// What spike removal did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct SpikeStats {
    /// Spikes found and replaced (now [`SampleStatus::Replaced`]).
    pub detected: usize,
    /// Of those, above the surface (radius larger than the neighbours').
    pub raised: usize,
    /// Of those, below it.
    pub lowered: usize,
    /// Valid samples judged (enough present neighbours).
    pub examined: usize,
    /// Valid samples with too few present neighbours to judge.
    pub unjudged: usize,
    /// Candidates left alone as parts of clusters larger than [`SpikeOptions::max_cluster`].
    pub kept: usize,
    /// Largest deviation of a spike from its neighbours' median, in the scan's units.
    pub largest: f64,
}

/// Finds isolated spikes among the valid samples and replaces each by the median of its
/// neighbours that are not spikes. Filled and already replaced samples serve as neighbours
/// but are not judged (they are not measurements).
pub fn remove_spikes(scan: &Scan, opts: &SpikeOptions) -> Result<(Scan, SpikeStats), OpError> {
    opts.validate()?;
    let lat = Lattice::of(scan)?;
    let (radii, status) = (scan.radii(), scan.status());
    let grid = Grid::new(scan, lat);
    let h = (opts.window / 2).min(if lat.full_turn { (lat.cols - 1) / 2 } else { lat.cols - 1 });
    let hy = (opts.window / 2) as isize;
    // Calls f(k, v) for every present distinct neighbour k of (i, j) within `half` steps,
    // with v its radius moved onto (i, j) along the tangent plane of slopes g.
    let within = |half: (usize, isize), i: usize, j: usize, g: (f64, f64), f: &mut dyn FnMut(usize, f64)| {
        for di in -half.1..=half.1 {
            let Some(i2) = grid.row_cut(i, di) else { continue };
            let s = lat.shift(i2) - lat.shift(i);
            let rise = g.1 * di as f64;
            for dj in lat.col_offsets(i, i2, half.0 as f64) {
                let Some(j2) = grid.col_cut(j, dj) else { continue };
                let k = lat.index(i2, j2);
                if (i2, j2) != (i, j) && status[k] != SampleStatus::Void {
                    f(k, radii[k] - g.0 * (dj as f64 + s) - rise);
                }
            }
        }
    };
    let neighbours = |i: usize, j: usize, g: (f64, f64), f: &mut dyn FnMut(usize, f64)| within((h, hy), i, j, g, f);
    let slopes = |k: usize| tangent_slopes(&grid, k / lat.cols, k % lat.cols, true);
    // Pass 1: candidates judged against all neighbours. Per row: (index, deviation, threshold,
    // slopes) of candidates, examined and unjudged counts.
    type Candidate = (usize, f64, f64, (f64, f64));
    let found: Vec<(Vec<Candidate>, usize, usize)> = (0..lat.rows)
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new()),
            |(vals, devs): &mut (Vec<f64>, Vec<f64>), i| {
                let (mut spikes, mut examined, mut unjudged) = (Vec::new(), 0, 0);
                for j in 0..lat.cols {
                    let k = lat.index(i, j);
                    if status[k] != SampleStatus::Valid {
                        continue;
                    }
                    vals.clear();
                    let g = slopes(k);
                    neighbours(i, j, g, &mut |_, v| vals.push(v));
                    if vals.len() < opts.min_neighbours {
                        unjudged += 1;
                        continue;
                    }
                    examined += 1;
                    let rc = radii[k];
                    devs.clear();
                    devs.extend_from_slice(vals);
                    let m = median(devs);
                    let dev = rc - m;
                    // Cheap rejection first: most samples are within the floor of the median.
                    if dev.abs() <= opts.floor {
                        continue;
                    }
                    devs.clear();
                    devs.extend(vals.iter().map(|v| (v - m).abs()));
                    let thr = (opts.k * MAD_TO_SIGMA * median(devs)).max(opts.floor);
                    if dev.abs() > thr {
                        spikes.push((k, dev, thr, g));
                    }
                }
                (spikes, examined, unjudged)
            },
        )
        .collect();
    let mut stats = SpikeStats::default();
    // Sign of each candidate's deviation (0: not a candidate), its deviation and threshold.
    let mut sign = vec![0i8; radii.len()];
    let mut judged = std::collections::HashMap::new();
    for (cands, examined, unjudged) in &found {
        stats.examined += examined;
        stats.unjudged += unjudged;
        for &(k, dev, thr, g) in cands {
            sign[k] = if dev > 0.0 { 1 } else { -1 };
            judged.insert(k, (dev, thr, g));
        }
    }
    // The 8-neighbours of sample k (across the seam, at each row's angles; cut at the ends).
    let ring = |k: usize, g: (f64, f64), f: &mut dyn FnMut(usize, f64)| within((1, 1), k / lat.cols, k % lat.cols, g, f);
    // Clusters: 8-connected candidates of one sign.
    let mut is_spike = vec![false; radii.len()];
    let mut seen = vec![false; radii.len()];
    let mut spikes = Vec::new();
    let (mut cluster, mut stack) = (Vec::new(), Vec::new());
    for (cands, _, _) in &found {
        for &(k0, _, _, _) in cands {
            if seen[k0] {
                continue;
            }
            seen[k0] = true;
            cluster.clear();
            stack.push(k0);
            while let Some(k) = stack.pop() {
                cluster.push(k);
                ring(k, (0.0, 0.0), &mut |n, _| {
                    if !seen[n] && sign[n] == sign[k0] {
                        seen[n] = true;
                        stack.push(n);
                    }
                });
            }
            // Standing alone: no neighbour outside the cluster nearer a member's radius than
            // the surface (the member's neighbourhood median), along the member's plane.
            let alone = cluster.len() <= opts.max_cluster
                && cluster.iter().all(|&k| {
                    let (dev, _, g) = judged[&k];
                    let (rk, surface) = (radii[k], radii[k] - dev);
                    let mut level = false;
                    ring(k, g, &mut |n, v| level |= !cluster.contains(&n) && (v - rk).abs() < (v - surface).abs());
                    !level
                });
            if alone {
                spikes.extend_from_slice(&cluster);
            } else {
                stats.kept += cluster.len();
            }
        }
    }
    spikes.sort_unstable();
    for &k in &spikes {
        is_spike[k] = true;
        let dev = judged[&k].0;
        stats.detected += 1;
        if dev > 0.0 {
            stats.raised += 1;
        } else {
            stats.lowered += 1;
        }
        stats.largest = stats.largest.max(dev.abs());
    }
    // Pass 2: each spike from its neighbours that are not spikes (all of them if every one is).
    let replacement: Vec<f64> = spikes
        .par_iter()
        .map_init(Vec::new, |vals: &mut Vec<f64>, &k| {
            let (i, j) = (k / lat.cols, k % lat.cols);
            let g = judged[&k].2;
            vals.clear();
            neighbours(i, j, g, &mut |n, v| {
                if !is_spike[n] {
                    vals.push(v);
                }
            });
            if vals.is_empty() {
                neighbours(i, j, g, &mut |_, v| vals.push(v));
            }
            median(vals)
        })
        .collect();
    let mut out = scan.clone();
    let (r_out, s_out) = out.samples_mut();
    for (&k, &r) in spikes.iter().zip(&replacement) {
        r_out[k] = r;
        s_out[k] = SampleStatus::Replaced;
    }
    Ok((out, stats))
}

/// The denoise pipeline: spike removal, then a smoothing kernel; either may be left out.
#[derive(Clone, Debug, PartialEq)]
pub struct DenoiseOptions {
    /// Spike removal first. Default [`SpikeOptions::default`].
    pub spikes: Option<SpikeOptions>,
    /// Smoothing after it. Default `bilateral:1.5,2.5sigma` (tangent plane, two steps): a
    /// spatial σ of 1.5 samples and a range σ of 2.5 × the estimated noise — of the candidates
    /// of docs/OPERATORS.md ("Filters and spikes"), the one that beats a 5×5 median then `gauss:1.5` on RMS and
    /// largest error while keeping a 5 mm step and a 6 σ step within about one cell.
    pub smoothing: Option<Kernel>,
}

impl Default for DenoiseOptions {
    fn default() -> Self {
        DenoiseOptions {
            spikes: Some(SpikeOptions::default()),
            smoothing: Some(Kernel::Bilateral { sigma: Size::Samples(1.5), range: RangeSigma::Noise(kernels::BILATERAL_NOISE_FACTOR), tangent: true, steps: kernels::BILATERAL_STEPS }),
        }
    }
}

/// Runs the denoise pipeline; the statistics are those of the spike stage (zero without it).
pub fn denoise(scan: &Scan, opts: &DenoiseOptions) -> Result<(Scan, SpikeStats), OpError> {
    let (despiked, stats) = match &opts.spikes {
        Some(o) => remove_spikes(scan, o)?,
        None => (scan.clone(), SpikeStats::default()),
    };
    let out = match &opts.smoothing {
        Some(k) => kernels::apply(&despiked, k)?,
        None => despiked,
    };
    Ok((out, stats))
}
