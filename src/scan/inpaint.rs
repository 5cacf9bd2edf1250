//! Inpainting of voids: the thin-plate (biharmonic) fill of the void stage, in the scan's
//! physical spacing, with the seam wrapped on full turns.
//!
//! **Energy.** Radii are a function `r(s, z)` on the lattice, with `s = r̄·θ` the arc length
//! at a radius `r̄` (the median of the measured radii around the void) and `z` the height.
//! The voids take the values that minimise the discrete thin-plate energy
//! `Σ r_ss² + 2 r_sz² + r_zz²` (second differences in physical units, natural boundary at the
//! first and last rows and at sector ends), plus `tension / Δz²` times the membrane energy
//! `Σ r_s² + r_z²`. Measured samples are fixed. Away from borders this is the biharmonic
//! equation, exact for radii cubic in `(s, z)` when `tension` is 0; the membrane term makes the
//! fill flatter beyond `Δz/√tension` (a spline in tension).
//!
//! **Anisotropy.** With `anisotropy_limit > 1` the column-to-row spacing ratio is taken from
//! the data around the void instead of from `r̄·Δθ/Δz`: the ratio that makes the mean square
//! second differences along the row and along the column equal, limited to within that factor
//! of the physical ratio. A surface smoother along one direction (hair strands, a column-wise
//! resampled region) is then filled mostly along it.
//!
//! **Interlaced rows.** The sample "above" a sample of an interlaced scan is the mean of the
//! two samples of the next row half a step either side (exact for linear radii), and the mixed
//! derivative uses those four half-step diagonal neighbours; coarse levels (below) are taken
//! from rows of one parity and are sequential.
//!
//! **Solver.** Unknowns are the voids of one component (voids within two samples of each other,
//! across the seam, are coupled by the energy and solved together), so the cost grows with the
//! hole, not the grid. The normal system is symmetric positive definite; it is solved by
//! conjugate gradients preconditioned by symmetric Gauss–Seidel, to `tolerance` (relative
//! residual) or `max_iterations`. A component of more than `coarse_above` unknowns starts from
//! the solution of the same problem on its window subsampled by two (recursively), which removes
//! the slow, smooth part of the error that conjugate gradients alone would need many iterations
//! for; so a huge void (the top of a head, most of the grid) fills in bounded time and memory:
//! at most `max_iterations` sweeps per level over its own unknowns. A component whose
//! iterations stop early keeps its best iterate and is counted in [`InpaintStats::unconverged`].
//!
//! **Bounds.** A fill never leaves the range of the scan's measured radii, and within a
//! component never leaves the ring's range widened in the logarithm by `overshoot` (so it
//! stays positive): the limit on the ringing of a smooth fill across a depth discontinuity.

use super::lattice::Lattice;
use super::SampleStatus;
use rayon::prelude::*;
use serde::Serialize;

/// Options of the thin-plate inpainting. The defaults were chosen by the hole-punching
/// comparison on real scans (`docs/OPERATORS.md ("Inpainting of voids")`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct InpaintOptions {
    /// Weight of the membrane energy relative to the thin-plate energy at the scale of one row
    /// step (`>= 0`): the fill is biharmonic below `Δz/√tension` and flattens beyond. Default
    /// 1e-4 (100 rows): no measurable effect on holes of up to 12 samples radius, and it keeps
    /// the normal system definite and long extrapolations level.
    pub tension: f64,
    /// How far (a factor, `>= 1`) the spacing ratio taken from the data may differ from the
    /// physical one; 1 keeps the physical spacing. Default 1: adapting it (4) helped on the
    /// hair's column-resampled regions but cost more on skin and the bunny.
    pub anisotropy_limit: f64,
    /// Width in samples (`>= 2`) of the ring of measured samples around a void that gives its
    /// radius `r̄`, anisotropy and bounds. Default 4.
    pub band: usize,
    /// Allowed excursion beyond the ring's range, as a fraction of the ring's range in
    /// `ln r` (`>= 0`, may be infinite: only the scan's range then bounds). Default 0.5.
    pub overshoot: f64,
    /// Relative residual at which the iterations stop (`> 0`). Default 1e-9.
    pub tolerance: f64,
    /// Most iterations per component and level (`>= 1`). Default 2000.
    pub max_iterations: usize,
    /// Components with more unknowns start from a coarse solve (`>= 16`). Default 2048: such a
    /// component converges within `max_iterations` unaided.
    pub coarse_above: usize,
    /// Most iterations on a component started from a coarse solve (`>= 1`): they remove the
    /// short-wavelength error of the interpolated start, which is what conjugate gradients
    /// removes first. Default 100: on the largest voids of the real scans the residual then
    /// is ~1e-5 and the fill differs from a 2000-iteration one by well under the data's noise.
    pub coarse_iterations: usize,
    /// Weight of the measured samples within `smoothing_band` of a void relative to the
    /// thin-plate energy, divided by the ring's noise-to-curvature ratio (see `noise_ratio`):
    /// a noise-free ring is interpolated, a noisy one smoothed before its slopes are carried into
    /// the hole (the ring itself keeps its measured values). `> 0`; infinite: never smooth.
    /// Default 10 (with `noise_trim` 0.1): the hair's RMS 1.519 mm below interpolate's 1.542;
    /// 20 leaves it at 1.549, 50 (the default with untrimmed `G`) at 1.569.
    pub smoothing: f64,
    /// Noise-to-curvature ratio `q` (see `noise_ratio`) that a clean surface rough at the sample
    /// scale already shows (`>= 0`, finite): only the excess is noise, so the ring smoothing
    /// weight is `smoothing / (q − clean_ratio)`, infinite (no smoothing) at or below it.
    /// Default 4, the ratio at which the mean square second difference grows fourfold from
    /// step 1 to 2 (`G = 4`, a self-affine surface of Hurst exponent 1, the roughest whose
    /// slopes still carry information between samples): clean facetted or creased surfaces grow
    /// 8-fold (`q = 8/7`), the bunny's rings 5–10-fold, noise-dominated hair 1.3–2.3-fold
    /// (`q` 10–40). 0 gives the weight `smoothing / q` of the first version.
    pub clean_ratio: f64,
    /// Fraction of the largest squared second differences dropped, per step and direction,
    /// before `G` is taken (`0 <= noise_trim < 1`): a depth step crossing the ring (silhouette,
    /// ear rim) puts a few huge second differences at both steps, which alone give `G` ≈ 2 and
    /// read as noise; trimmed, the ring keeps the `G` of its smooth part, while for Gaussian noise
    /// or curvature both steps lose the same share of their mean and `G` is unchanged. Default
    /// 0.1, about the share of a ring's centres that one step line touches; measured 0.05 leaves
    /// the bunny's 40 × r=3 holes to skimage, 0.2 raises the hair's RMS.
    pub noise_trim: f64,
    /// Width in samples of the smoothed ring (`<= band`). Default 2.
    pub smoothing_band: usize,
    /// Tension added per unit of the ring's noise-to-curvature ratio (`>= 0`). Default 0:
    /// measured, it lowered the hair's RMS less than `smoothing` for more loss on skin.
    pub rough_tension: f64,
}

impl Default for InpaintOptions {
    fn default() -> Self {
        InpaintOptions { tension: 1e-4, anisotropy_limit: 1.0, band: 4, overshoot: 0.5, tolerance: 1e-9, max_iterations: 2000, coarse_above: 2048, coarse_iterations: 100, smoothing: 10.0, clean_ratio: 4.0, noise_trim: 0.1, smoothing_band: 2, rough_tension: 0.0 }
    }
}

/// An option outside its range (user input).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InpaintError {
    /// The named option has a value outside `expected`.
    #[error("inpaint option {name} = {value} is out of range (expected {expected})")]
    Option {
        /// Option name as `FromStr` spells it.
        name: &'static str,
        /// Value given.
        value: f64,
        /// The accepted range.
        expected: &'static str,
    },
}

impl InpaintOptions {
    /// Checks every option's range.
    pub fn validate(&self) -> Result<(), InpaintError> {
        let bad = |name, value, expected| Err(InpaintError::Option { name, value, expected });
        if !(self.tension.is_finite() && self.tension >= 0.0) {
            return bad("tension", self.tension, "finite, >= 0");
        }
        if !(self.anisotropy_limit.is_finite() && self.anisotropy_limit >= 1.0) {
            return bad("anisotropy", self.anisotropy_limit, "finite, >= 1");
        }
        if self.band < 2 {
            return bad("band", self.band as f64, ">= 2");
        }
        if self.band > 64 {
            return bad("band", self.band as f64, "<= 64");
        }
        if self.overshoot.is_nan() || self.overshoot < 0.0 {
            return bad("overshoot", self.overshoot, ">= 0 (inf allowed)");
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return bad("tolerance", self.tolerance, "finite, > 0");
        }
        if self.max_iterations == 0 {
            return bad("iterations", 0.0, ">= 1");
        }
        if self.coarse_above < 16 {
            return bad("coarse", self.coarse_above as f64, ">= 16");
        }
        if !(self.rough_tension.is_finite() && self.rough_tension >= 0.0) {
            return bad("rough_tension", self.rough_tension, "finite, >= 0");
        }
        if self.smoothing.is_nan() || self.smoothing <= 0.0 {
            return bad("smoothing", self.smoothing, "> 0 (inf allowed)");
        }
        if !(self.clean_ratio.is_finite() && self.clean_ratio >= 0.0) {
            return bad("clean_ratio", self.clean_ratio, "finite, >= 0");
        }
        if !(self.noise_trim >= 0.0 && self.noise_trim < 1.0) {
            return bad("noise_trim", self.noise_trim, ">= 0, < 1");
        }
        if self.smoothing_band > self.band {
            return bad("smoothing_band", self.smoothing_band as f64, "<= band");
        }
        if self.coarse_iterations == 0 {
            return bad("coarse_iterations", 0.0, ">= 1");
        }
        Ok(())
    }

    /// Sets one option from its `FromStr` name (`tension`, `anisotropy`, `band`, `overshoot`,
    /// `tolerance`, `iterations`, `coarse`, `coarse_iterations`, `smoothing`, `clean_ratio`,
    /// `noise_trim`, `smoothing_band`, `rough_tension`) and text value.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        let f = || value.trim().parse::<f64>().map_err(|_| format!("inpaint option {key}: '{value}' is not a number"));
        let n = || value.trim().parse::<usize>().map_err(|_| format!("inpaint option {key}: '{value}' is not a whole number"));
        match key.trim() {
            "tension" => self.tension = f()?,
            "anisotropy" => self.anisotropy_limit = f()?,
            "band" => self.band = n()?,
            "overshoot" => self.overshoot = f()?,
            "tolerance" => self.tolerance = f()?,
            "iterations" => self.max_iterations = n()?,
            "coarse" => self.coarse_above = n()?,
            "coarse_iterations" => self.coarse_iterations = n()?,
            "smoothing" => self.smoothing = f()?,
            "clean_ratio" => self.clean_ratio = f()?,
            "noise_trim" => self.noise_trim = f()?,
            "smoothing_band" => self.smoothing_band = n()?,
            "rough_tension" => self.rough_tension = f()?,
            other => return Err(format!("unknown inpaint option '{other}' (expected tension, anisotropy, band, overshoot, tolerance, iterations, coarse, coarse_iterations, smoothing, clean_ratio, noise_trim, smoothing_band or rough_tension)")),
        }
        Ok(())
    }
}

/// What the inpainting did (top level; coarse levels only counted in `coarse_solves`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct InpaintStats {
    /// Void components solved.
    pub components: usize,
    /// Voids filled.
    pub unknowns: usize,
    /// Largest component.
    pub largest: usize,
    /// Iterations, summed over components.
    pub iterations: usize,
    /// Components that stopped at `max_iterations` (or broke down) before `tolerance`.
    pub unconverged: usize,
    /// Largest final relative residual.
    pub worst_residual: f64,
    /// Coarse solves done to start large components, at every level.
    pub coarse_solves: usize,
    /// Fills moved by the bounds.
    pub clamped: usize,
}

impl InpaintStats {
    fn add(&mut self, o: &InpaintStats) {
        self.components += o.components;
        self.unknowns += o.unknowns;
        self.largest = self.largest.max(o.largest);
        self.iterations += o.iterations;
        self.unconverged += o.unconverged;
        self.worst_residual = self.worst_residual.max(o.worst_residual);
        self.coarse_solves += o.coarse_solves;
        self.clamped += o.clamped;
    }
}

/// Fills every void of `radii`/`status` (a scan with `lattice`'s shape) and marks it
/// [`SampleStatus::Filled`]. Needs at least one sample that is not void.
pub fn inpaint(radii: &mut [f64], status: &mut [SampleStatus], lattice: &Lattice, opts: &InpaintOptions) -> Result<InpaintStats, InpaintError> {
    opts.validate()?;
    let known: Vec<bool> = status.iter().map(|&s| s != SampleStatus::Void).collect();
    let (gmin, gmax) = radii.iter().zip(&known).filter(|(_, &k)| k).fold((f64::INFINITY, 0.0f64), |(a, b), (&r, _)| (a.min(r), b.max(r)));
    if known.iter().all(|&k| k) || gmin.partial_cmp(&gmax).is_none_or(|o| o == std::cmp::Ordering::Greater) {
        return Ok(InpaintStats::default());
    }
    let level = Level {
        rows: lattice.rows,
        cols: lattice.cols,
        periodic: lattice.full_turn,
        interlaced: lattice.interlaced,
        dtheta: lattice.theta_step,
        hz: lattice.z_step,
        values: radii.to_vec(),
        known,
    };
    let (values, stats) = solve_level(&level, opts, (gmin, gmax));
    for k in 0..radii.len() {
        if !level.known[k] && values[k].is_finite() {
            radii[k] = values[k];
            status[k] = SampleStatus::Filled;
        }
    }
    Ok(stats)
}

/// A rectangular grid (the scan, or a coarse copy of a component's window).
struct Level {
    rows: usize,
    cols: usize,
    /// Columns wrap (`cols - 1` next to 0).
    periodic: bool,
    /// Odd rows sit half a step further round.
    interlaced: bool,
    /// Angle step in radians.
    dtheta: f64,
    /// Row step.
    hz: f64,
    values: Vec<f64>,
    known: Vec<bool>,
}

/// A component's window: rows `i0..i0+rows`, columns `j0..j0+cols` taken modulo the level's
/// columns; `periodic` when the window is the whole turn.
struct Window {
    i0: usize,
    rows: usize,
    j0: usize,
    cols: usize,
    periodic: bool,
    interlaced: bool,
    /// Level row parity of window row 0 (interlacing shift of window rows).
    parity: usize,
}

/// Meaning of a window cell.
#[derive(Clone, Copy, PartialEq)]
enum Cell {
    /// A measured (or, on coarse levels, given) value.
    Known,
    /// Outside the grid, or a void of another component.
    Absent,
    /// Unknown number `n` of this component.
    Unknown(usize),
}

struct Local {
    win: Window,
    cells: Vec<Cell>,
    values: Vec<f64>,
    /// Level index of each unknown.
    unknowns: Vec<usize>,
    /// (window row, window col) of each unknown.
    pos: Vec<(usize, usize)>,
}

impl Local {
    fn idx(&self, wi: isize, wj: isize) -> Option<usize> {
        let w = &self.win;
        if wi < 0 || wi >= w.rows as isize {
            return None;
        }
        let wj = if w.periodic {
            wj.rem_euclid(w.cols as isize)
        } else if wj < 0 || wj >= w.cols as isize {
            return None;
        } else {
            wj
        };
        Some(wi as usize * w.cols + wj as usize)
    }
    fn shift(&self, wi: usize) -> f64 {
        if self.win.interlaced && (wi + self.win.parity) % 2 == 1 {
            0.5
        } else {
            0.0
        }
    }
    /// Column offsets `(dj, dj + 1)` of the two samples of window row `i2` half a step either
    /// side of a sample of row `i` (interlaced rows).
    fn half_pair(&self, i: usize, i2: usize) -> isize {
        if self.shift(i) < self.shift(i2) {
            -1
        } else {
            0
        }
    }
}

/// Fills the unknowns of `level`; returns the values (known ones unchanged; NaN where a
/// component had nothing to go by) and the statistics.
fn solve_level(level: &Level, opts: &InpaintOptions, bounds: (f64, f64)) -> (Vec<f64>, InpaintStats) {
    let comps = components(level);
    let results: Vec<(Vec<(usize, f64)>, InpaintStats)> = comps.par_iter().map(|c| solve_component(level, c, opts, bounds)).collect();
    let mut values = level.values.clone();
    for (k, known) in level.known.iter().enumerate() {
        if !known {
            values[k] = f64::NAN;
        }
    }
    let mut stats = InpaintStats::default();
    for (fills, s) in &results {
        for &(k, v) in fills {
            values[k] = v;
        }
        stats.add(s);
    }
    (values, stats)
}

/// Voids grouped so that no energy term couples two groups: voids within Chebyshev distance 2
/// of each other (across the seam on a periodic level) are in one group.
fn components(level: &Level) -> Vec<Vec<usize>> {
    let (rows, cols) = (level.rows, level.cols);
    let mut label = vec![usize::MAX; rows * cols];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..rows * cols {
        if level.known[start] || label[start] != usize::MAX {
            continue;
        }
        let id = out.len();
        let mut comp = vec![start];
        label[start] = id;
        stack.push(start);
        while let Some(k) = stack.pop() {
            let (i, j) = (k / cols, k % cols);
            for di in -2isize..=2 {
                let ii = i as isize + di;
                if ii < 0 || ii >= rows as isize {
                    continue;
                }
                for dj in -2isize..=2 {
                    let jj = j as isize + dj;
                    let jj = if level.periodic {
                        jj.rem_euclid(cols as isize)
                    } else if jj < 0 || jj >= cols as isize {
                        continue;
                    } else {
                        jj
                    };
                    let n = ii as usize * cols + jj as usize;
                    if !level.known[n] && label[n] == usize::MAX {
                        label[n] = id;
                        comp.push(n);
                        stack.push(n);
                    }
                }
            }
        }
        comp.sort_unstable();
        out.push(comp);
    }
    out
}

/// The window of a component: its bounding box plus `margin` samples, a linear range of
/// columns unless the component leaves no gap wide enough round a periodic level.
fn window(level: &Level, comp: &[usize], margin: usize) -> Window {
    let cols = level.cols;
    let (mut imin, mut imax) = (usize::MAX, 0);
    let mut used = vec![false; cols];
    for &k in comp {
        imin = imin.min(k / cols);
        imax = imax.max(k / cols);
        used[k % cols] = true;
    }
    let i0 = imin.saturating_sub(margin);
    let i1 = (imax + margin).min(level.rows - 1);
    let (j0, ncols, periodic) = if level.periodic {
        // The longest circular run of unused columns.
        let (mut best_len, mut best_end) = (0, 0);
        let mut run = 0;
        for t in 0..2 * cols {
            if used[t % cols] {
                run = 0;
            } else {
                run += 1;
                if run > best_len && run <= cols {
                    best_len = run;
                    best_end = t % cols;
                }
            }
        }
        if best_len > 2 * margin + 2 {
            // Columns from just after the gap round to just before it, plus the margins.
            let first = (best_end + 1) % cols;
            let span = cols - best_len;
            ((first + cols - margin) % cols, span + 2 * margin, false)
        } else {
            (0, cols, true)
        }
    } else {
        let jmin = used.iter().position(|&u| u).unwrap_or(0);
        let jmax = used.iter().rposition(|&u| u).unwrap_or(0);
        let j0 = jmin.saturating_sub(margin);
        (j0, (jmax + margin).min(cols - 1) + 1 - j0, false)
    };
    Window { i0, rows: i1 + 1 - i0, j0, cols: ncols, periodic, interlaced: level.interlaced, parity: i0 % 2 }
}

/// Solves one component; returns `(level index, value)` of its fills.
fn solve_component(level: &Level, comp: &[usize], opts: &InpaintOptions, (gmin, gmax): (f64, f64)) -> (Vec<(usize, f64)>, InpaintStats) {
    let band = opts.band;
    let win = window(level, comp, band);
    let lcols = level.cols;
    let mut cells = vec![Cell::Absent; win.rows * win.cols];
    let mut values = vec![f64::NAN; win.rows * win.cols];
    let mut level_of = vec![usize::MAX; win.rows * win.cols];
    for wi in 0..win.rows {
        for wj in 0..win.cols {
            let k = (win.i0 + wi) * lcols + (win.j0 + wj) % lcols;
            let w = wi * win.cols + wj;
            level_of[w] = k;
            if level.known[k] {
                cells[w] = Cell::Known;
                values[w] = level.values[k];
            }
        }
    }
    let mut unknowns = Vec::with_capacity(comp.len());
    let mut pos = Vec::with_capacity(comp.len());
    for &k in comp {
        let (i, j) = (k / lcols, k % lcols);
        let wi = i - win.i0;
        let wj = (j + lcols - win.j0) % lcols;
        cells[wi * win.cols + wj] = Cell::Unknown(unknowns.len());
        unknowns.push(k);
        pos.push((wi, wj));
    }
    let mut loc = Local { win, cells, values, unknowns, pos };
    let n = loc.unknowns.len();
    let mut stats = InpaintStats { components: 1, unknowns: n, largest: n, ..Default::default() };

    // The ring: measured samples within `band` of the component.
    let mut ring = vec![false; loc.cells.len()];
    let b = band as isize;
    for &(wi, wj) in &loc.pos {
        for di in -b..=b {
            for dj in -b..=b {
                if let Some(w) = loc.idx(wi as isize + di, wj as isize + dj) {
                    if loc.cells[w] == Cell::Known {
                        ring[w] = true;
                    }
                }
            }
        }
    }
    let mut ring_r: Vec<f64> = (0..loc.cells.len()).filter(|&w| ring[w]).map(|w| loc.values[w]).collect();
    if ring_r.is_empty() {
        // Nothing measured near (only possible on a coarse level): no estimate.
        return (Vec::new(), stats);
    }
    ring_r.sort_by(f64::total_cmp);
    let r_bar = ring_r[ring_r.len() / 2];
    let (lo, hi) = (ring_r[0], ring_r[ring_r.len() - 1]);
    let rho_phys = (r_bar * level.dtheta / level.hz).max(f64::MIN_POSITIVE);
    let rho = aspect(&loc, &ring, rho_phys, opts.anisotropy_limit);
    let noise = noise_ratio(level, &loc, &ring, opts.noise_trim);

    // Initial guess: a coarse solve for large components, else the ring median.
    let mut x = vec![r_bar; n];
    let mut max_it = opts.max_iterations;
    if n > opts.coarse_above && loc.win.rows >= 8 && loc.win.cols >= 8 {
        if let Some((guess, cs)) = coarse_guess(level, &loc, opts, (gmin, gmax)) {
            for (xi, g) in x.iter_mut().zip(guess) {
                if g.is_finite() {
                    *xi = g;
                }
            }
            stats.coarse_solves += 1 + cs.coarse_solves;
            max_it = max_it.min(opts.coarse_iterations);
        }
    }
    // Smoothing: the measured samples next to the void become unknowns tied to their data.
    let mut data = Vec::new();
    let mu = opts.smoothing / (noise - opts.clean_ratio).max(0.0);
    if mu.is_finite() && opts.smoothing_band > 0 {
        let sb = opts.smoothing_band as isize;
        for u in 0..n {
            let (wi, wj) = loc.pos[u];
            for di in -sb..=sb {
                for dj in -sb..=sb {
                    if let Some(w) = loc.idx(wi as isize + di, wj as isize + dj) {
                        if loc.cells[w] == Cell::Known {
                            loc.cells[w] = Cell::Unknown(loc.unknowns.len());
                            loc.unknowns.push(usize::MAX);
                            loc.pos.push((w / loc.win.cols, w % loc.win.cols));
                            data.push(loc.values[w]);
                            x.push(loc.values[w]);
                        }
                    }
                }
            }
        }
    }
    // Energy terms touching an unknown, assembled into the normal equations.
    let tau = opts.tension + if opts.rough_tension > 0.0 { (opts.rough_tension * noise).min(1e6) } else { 0.0 };
    let (mut a, mut rhs) = assemble(&loc, rho, tau);
    for (t, &d) in data.iter().enumerate() {
        a.val[a.diag[n + t]] += mu;
        rhs[n + t] += mu * d;
    }
    let (iters, residual) = pcg(&a, &rhs, &mut x, opts.tolerance, max_it);
    stats.iterations = iters;
    stats.worst_residual = residual;
    if residual.is_nan() || residual > opts.tolerance {
        stats.unconverged = 1;
    }
    // Bounds: the ring's range widened in ln r, within the scan's range.
    let lr = (hi / lo).ln();
    let (blo, bhi) = if opts.overshoot.is_finite() { ((lo.ln() - opts.overshoot * lr).exp(), (hi.ln() + opts.overshoot * lr).exp()) } else { (gmin, gmax) };
    let (blo, bhi) = (blo.max(gmin), bhi.min(gmax));
    // `exp(ln r)` can land an ulp beyond the scan's range on a constant ring: never let the
    // bounds cross (f64::clamp would panic on user data).
    let blo = blo.min(bhi);
    let mut fills = Vec::with_capacity(n);
    for (u, &k) in loc.unknowns[..n].iter().enumerate() {
        let v = if x[u].is_finite() { x[u] } else { r_bar };
        let c = v.max(blo).min(bhi);
        if c != v {
            stats.clamped += 1;
        }
        fills.push((k, c));
    }
    (fills, stats)
}

/// The ring's noise-to-curvature ratio `q = 6σ²/c` under the model "smooth surface plus white
/// noise": mean square second differences at steps 1 (`A = c + 6σ²`) and 2 (`B = 16c + 6σ²`),
/// so `q = (16 − G)/(G − 1)` with the growth `G = B/A` (16 for a smooth surface, 1 for noise).
/// Both steps are taken over the same centres (ring samples whose five samples along a
/// direction are all measured, read from the level so the window's edge cuts none; vertically
/// rows of one parity on interlaced scans), so `G` compares like with like; each step and
/// direction drops its largest `trim` fraction first (see `InpaintOptions::noise_trim`). 0 for a ring with
/// no second differences, infinite for one whose second differences do not grow.
fn noise_ratio(level: &Level, loc: &Local, ring: &[bool], trim: f64) -> f64 {
    let (rows, cols) = (level.rows as isize, level.cols as isize);
    let at = |i: isize, j: isize| -> Option<f64> {
        if i < 0 || i >= rows {
            return None;
        }
        let j = if level.periodic {
            j.rem_euclid(cols)
        } else if j < 0 || j >= cols {
            return None;
        } else {
            j
        };
        let k = (i * cols + j) as usize;
        level.known[k].then(|| level.values[k])
    };
    let vstep = if level.interlaced { 2 } else { 1 };
    let (mut sa, mut sb) = ([Vec::new(), Vec::new()], [Vec::new(), Vec::new()]);
    for (c, _) in ring.iter().enumerate().filter(|(_, &r)| r) {
        let (wi, wj) = (c / loc.win.cols, c % loc.win.cols);
        let (i, j) = ((loc.win.i0 + wi) as isize, ((loc.win.j0 + wj) % level.cols) as isize);
        let v = loc.values[c];
        for (d, (di, dj)) in [(0, 1), (vstep, 0)].into_iter().enumerate() {
            if let (Some(p1), Some(q1), Some(p2), Some(q2)) = (at(i - di, j - dj), at(i + di, j + dj), at(i - 2 * di, j - 2 * dj), at(i + 2 * di, j + 2 * dj)) {
                sa[d].push((p1 - 2.0 * v + q1).powi(2));
                sb[d].push((p2 - 2.0 * v + q2).powi(2));
            }
        }
    }
    let [mut ar, mut ac] = sa;
    let [mut br, mut bc] = sb;
    let (a, b) = (trimmed_sum(&mut ar, trim) + trimmed_sum(&mut ac, trim), trimmed_sum(&mut br, trim) + trimmed_sum(&mut bc, trim));
    let noise6 = ((16.0 * a - b) / 15.0).max(0.0);
    let curv = ((b - a) / 15.0).max(0.0);
    if noise6 == 0.0 {
        0.0
    } else if curv == 0.0 {
        f64::INFINITY
    } else {
        noise6 / curv
    }
}

/// Sum of `v` without its largest `trim` fraction, rescaled to the full count (0 when empty).
fn trimmed_sum(v: &mut [f64], trim: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let keep = ((v.len() as f64 * (1.0 - trim)).ceil() as usize).clamp(1, v.len());
    v[..keep].iter().sum::<f64>() * v.len() as f64 / keep as f64
}

/// The column-to-row spacing ratio: the physical one, or the one that equalises the ring's
/// mean square second differences along rows and columns, within `limit` of it.
fn aspect(loc: &Local, ring: &[bool], rho_phys: f64, limit: f64) -> f64 {
    if limit <= 1.0 {
        return rho_phys;
    }
    let known = |w: Option<usize>| w.filter(|&w| loc.cells[w] == Cell::Known);
    let (mut ss, mut ns, mut sz, mut nz) = (0.0, 0usize, 0.0, 0usize);
    for wi in 0..loc.win.rows {
        for wj in 0..loc.win.cols {
            let c = wi * loc.win.cols + wj;
            if !ring[c] {
                continue;
            }
            let (i, j) = (wi as isize, wj as isize);
            let v = loc.values[c];
            if let (Some(a), Some(b)) = (known(loc.idx(i, j - 1)), known(loc.idx(i, j + 1))) {
                ss += (loc.values[a] - 2.0 * v + loc.values[b]).powi(2);
                ns += 1;
            }
            if let Some(d) = vertical(loc, wi, wj) {
                let ok = d.iter().all(|&(w, _)| loc.cells[w] == Cell::Known);
                if ok {
                    let s: f64 = d.iter().map(|&(w, c)| c * loc.values[w]).sum();
                    sz += (s - 2.0 * v).powi(2);
                    nz += 1;
                }
            }
        }
    }
    if ns == 0 || nz == 0 {
        return rho_phys;
    }
    let (ms, mz) = (ss / ns as f64, sz / nz as f64);
    let rho = (ms / mz).powf(0.25);
    if rho.is_finite() && rho > 0.0 {
        rho.max(rho_phys / limit).min(rho_phys * limit)
    } else if ms > 0.0 {
        // The columns are exactly linear: as anisotropic as allowed.
        rho_phys * limit
    } else if mz > 0.0 {
        rho_phys / limit
    } else {
        rho_phys
    }
}

/// The samples (with weights) of the rows above and below a window cell at its angle: the
/// cells themselves on sequential rows, half-step pairs averaged on interlaced ones. `None`
/// at the first or last row.
fn vertical(loc: &Local, wi: usize, wj: usize) -> Option<Vec<(usize, f64)>> {
    if wi == 0 || wi + 1 >= loc.win.rows {
        return None;
    }
    let j = wj as isize;
    let mut out = Vec::with_capacity(4);
    for i2 in [wi - 1, wi + 1] {
        if loc.win.interlaced {
            let d = loc.half_pair(wi, i2);
            out.push((loc.idx(i2 as isize, j + d)?, 0.5));
            out.push((loc.idx(i2 as isize, j + d + 1)?, 0.5));
        } else {
            out.push((loc.idx(i2 as isize, j)?, 1.0));
        }
    }
    Some(out)
}

/// Compressed sparse rows of a symmetric matrix, with the diagonal position of each row.
struct Csr {
    ptr: Vec<usize>,
    col: Vec<usize>,
    val: Vec<f64>,
    diag: Vec<usize>,
}

impl Csr {
    fn mul(&self, x: &[f64], y: &mut [f64]) {
        for (r, yr) in y.iter_mut().enumerate() {
            *yr = (self.ptr[r]..self.ptr[r + 1]).map(|k| self.val[k] * x[self.col[k]]).sum();
        }
    }
    /// `z = M⁻¹ r` for the symmetric Gauss–Seidel preconditioner `M = (D+L) D⁻¹ (D+U)`.
    fn sgs(&self, r: &[f64], z: &mut [f64]) {
        let n = r.len();
        for i in 0..n {
            let mut s = r[i];
            for k in self.ptr[i]..self.diag[i] {
                s -= self.val[k] * z[self.col[k]];
            }
            z[i] = s / self.val[self.diag[i]];
        }
        for i in (0..n).rev() {
            let mut s = 0.0;
            for k in self.diag[i] + 1..self.ptr[i + 1] {
                s += self.val[k] * z[self.col[k]];
            }
            z[i] -= s / self.val[self.diag[i]];
        }
    }
}

/// Normal equations `A x = b` of the energy (thin plate + `tension` × membrane) with row step
/// 1 and column step `rho`, over the terms that touch an unknown of `loc`.
fn assemble(loc: &Local, rho: f64, tension: f64) -> (Csr, Vec<f64>) {
    let n = loc.unknowns.len();
    // Unknowns coupled by a term lie within two samples of each other: 5×5 slots per row.
    let mut slots = vec![0.0; n * 25];
    let mut rhs = vec![0.0; n];
    let wcols = loc.win.cols as isize;
    let slot = |a: usize, b: usize| -> usize {
        let (pa, pb) = (loc.pos[a], loc.pos[b]);
        let di = pb.0 as isize - pa.0 as isize;
        let mut dj = pb.1 as isize - pa.1 as isize;
        if loc.win.periodic {
            dj = (dj + wcols / 2).rem_euclid(wcols) - wcols / 2;
        }
        ((di + 2) * 5 + dj + 2) as usize
    };
    let mut add = |term: &[(Option<usize>, f64)], weight: f64| {
        let mut known = 0.0;
        let mut us: [(usize, f64); 6] = [(0, 0.0); 6];
        let mut nu = 0;
        for &(w, c) in term {
            let Some(w) = w else { return };
            match loc.cells[w] {
                Cell::Known => known += c * loc.values[w],
                Cell::Absent => return,
                Cell::Unknown(u) => {
                    us[nu] = (u, c);
                    nu += 1;
                }
            }
        }
        for &(ua, ca) in &us[..nu] {
            rhs[ua] -= weight * ca * known;
            for &(ub, cb) in &us[..nu] {
                slots[ua * 25 + slot(ua, ub)] += weight * ca * cb;
            }
        }
    };
    let (s2, m) = (1.0 / (rho * rho), 1.0 / rho);
    // Centres: every cell within one sample of an unknown (each term spans one sample round
    // its centre, or the 2×2 cell at its corner).
    let mut seen = vec![false; loc.cells.len()];
    for &(wi, wj) in &loc.pos {
        for di in -1isize..=1 {
            for dj in -1isize..=1 {
                let ci = wi as isize + di;
                let Some(c) = loc.idx(ci, wj as isize + dj) else { continue };
                if seen[c] {
                    continue;
                }
                seen[c] = true;
                let cj = (c % loc.win.cols) as isize;
                let at = |i: isize, j: isize| loc.idx(i, j);
                let cc = Some(c);
                add(&[(at(ci, cj - 1), s2), (cc, -2.0 * s2), (at(ci, cj + 1), s2)], 1.0);
                let row = ci as usize;
                if let Some(v) = vertical(loc, row, cj as usize) {
                    let mut t: Vec<(Option<usize>, f64)> = v.into_iter().map(|(w, c)| (Some(w), c)).collect();
                    t.push((cc, -2.0));
                    add(&t, 1.0);
                }
                if loc.win.interlaced {
                    if row >= 1 && row + 1 < loc.win.rows {
                        let (up, dn) = (loc.half_pair(row, row + 1), loc.half_pair(row, row - 1));
                        let h = 0.5 * m;
                        add(&[(at(ci + 1, cj + up + 1), h), (at(ci + 1, cj + up), -h), (at(ci - 1, cj + dn + 1), -h), (at(ci - 1, cj + dn), h)], 2.0);
                    }
                } else {
                    add(&[(cc, m), (at(ci, cj + 1), -m), (at(ci + 1, cj), -m), (at(ci + 1, cj + 1), m)], 2.0);
                }
                if tension > 0.0 {
                    add(&[(cc, -m), (at(ci, cj + 1), m)], tension);
                    if loc.win.interlaced {
                        if row + 1 < loc.win.rows {
                            let up = loc.half_pair(row, row + 1);
                            add(&[(cc, -1.0), (at(ci + 1, cj + up), 0.5), (at(ci + 1, cj + up + 1), 0.5)], tension);
                        }
                    } else {
                        add(&[(cc, -1.0), (at(ci + 1, cj), 1.0)], tension);
                    }
                }
            }
        }
    }
    // Slots to rows (columns sorted; on a turn of fewer than five columns two slots can name
    // one column, and are merged).
    let mut ptr = Vec::with_capacity(n + 1);
    let mut col = Vec::with_capacity(n * 13);
    let mut val = Vec::with_capacity(n * 13);
    let mut diag = vec![usize::MAX; n];
    let mut row: Vec<(usize, f64)> = Vec::with_capacity(25);
    ptr.push(0);
    for a in 0..n {
        row.clear();
        let (wi, wj) = loc.pos[a];
        for (s, &v) in slots[a * 25..(a + 1) * 25].iter().enumerate() {
            if v == 0.0 {
                continue;
            }
            let (di, dj) = (s as isize / 5 - 2, s as isize % 5 - 2);
            if let Some(Cell::Unknown(b)) = loc.idx(wi as isize + di, wj as isize + dj).map(|w| loc.cells[w]) {
                row.push((b, v));
            }
        }
        row.sort_unstable_by_key(|e| e.0);
        for &(b, v) in &row {
            if col.len() > ptr[a] && col.last() == Some(&b) {
                *val.last_mut().expect("a merged entry follows its first") += v;
                continue;
            }
            if b == a {
                diag[a] = col.len();
            }
            col.push(b);
            val.push(v);
        }
        ptr.push(col.len());
    }
    (Csr { ptr, col, val, diag }, rhs)
}

/// Preconditioned conjugate gradients from `x`; returns (iterations, final relative residual).
fn pcg(a: &Csr, b: &[f64], x: &mut [f64], tol: f64, max_it: usize) -> (usize, f64) {
    let n = b.len();
    if n == 0 {
        return (0, 0.0);
    }
    // A row without a diagonal has no term: it keeps its guess.
    if a.diag.iter().any(|&d| d == usize::MAX || a.val[d].is_nan() || a.val[d] <= 0.0) {
        return (0, f64::INFINITY);
    }
    let bnorm = b.iter().map(|v| v * v).sum::<f64>().sqrt();
    let scale = if bnorm > 0.0 { bnorm } else { 1.0 };
    let mut r = vec![0.0; n];
    a.mul(x, &mut r);
    for (ri, bi) in r.iter_mut().zip(b) {
        *ri = bi - *ri;
    }
    let mut z = vec![0.0; n];
    a.sgs(&r, &mut z);
    let mut p = z.clone();
    let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
    let mut q = vec![0.0; n];
    let mut res = r.iter().map(|v| v * v).sum::<f64>().sqrt() / scale;
    let mut it = 0;
    while it < max_it && res > tol {
        a.mul(&p, &mut q);
        let pq: f64 = p.iter().zip(&q).map(|(a, b)| a * b).sum();
        if !(pq > 0.0 && pq.is_finite()) {
            break;
        }
        let alpha = rz / pq;
        for k in 0..n {
            x[k] += alpha * p[k];
            r[k] -= alpha * q[k];
        }
        a.sgs(&r, &mut z);
        let rz_new: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        let beta = rz_new / rz;
        rz = rz_new;
        for k in 0..n {
            p[k] = z[k] + beta * p[k];
        }
        res = r.iter().map(|v| v * v).sum::<f64>().sqrt() / scale;
        it += 1;
    }
    (it, res)
}

/// The component's window subsampled by two (rows of the window's first row parity, every
/// other column), solved as a level of its own and interpolated back at the unknowns.
fn coarse_guess(level: &Level, loc: &Local, opts: &InpaintOptions, bounds: (f64, f64)) -> Option<(Vec<f64>, InpaintStats)> {
    let w = &loc.win;
    let crows = w.rows.div_ceil(2);
    let ccols = w.cols.div_ceil(2);
    let periodic = w.periodic && w.cols % 2 == 0;
    let mut values = vec![f64::NAN; crows * ccols];
    let mut known = vec![false; crows * ccols];
    let mut any = false;
    for ci in 0..crows {
        for cj in 0..ccols {
            let c = (2 * ci) * w.cols + 2 * cj;
            if loc.cells[c] == Cell::Known {
                values[ci * ccols + cj] = loc.values[c];
                known[ci * ccols + cj] = true;
                any = true;
            }
        }
    }
    if !any || known.iter().all(|&k| k) {
        return None;
    }
    let coarse = Level { rows: crows, cols: ccols, periodic, interlaced: false, dtheta: 2.0 * level.dtheta, hz: 2.0 * level.hz, values, known };
    let (cv, stats) = solve_level(&coarse, opts, bounds);
    // Bilinear at each unknown; coarse column J sits at window column 2J + shift(row 0).
    let s0 = loc.shift(0);
    let at = |ci: usize, cj: isize| -> f64 {
        let cj = if periodic { cj.rem_euclid(ccols as isize) as usize } else { cj.clamp(0, ccols as isize - 1) as usize };
        cv[ci * ccols + cj]
    };
    let guess = loc
        .pos
        .iter()
        .map(|&(wi, wj)| {
            let fi = wi as f64 / 2.0;
            let fj = (wj as f64 + loc.shift(wi) - s0) / 2.0;
            let (i0, j0) = (fi.floor() as usize, fj.floor() as isize);
            let (ti, tj) = (fi - i0 as f64, fj - j0 as f64);
            let i1 = (i0 + 1).min(crows - 1);
            (1.0 - ti) * ((1.0 - tj) * at(i0, j0) + tj * at(i0, j0 + 1)) + ti * ((1.0 - tj) * at(i1, j0) + tj * at(i1, j0 + 1))
        })
        .collect();
    Some((guess, stats))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Sampling;
    use crate::scan::{ClosureSpec, Scan, ScanMeta};

    fn scan(rows: usize, cols: usize, step: f64, closure: ClosureSpec, sampling: Sampling, f: impl Fn(f64, f64) -> f64) -> Scan {
        let meta = ScanMeta { theta_step_deg: Some(step), closure, sampling, z_step: 0.8, ..ScanMeta::default() };
        let shift = |i: usize| if sampling == Sampling::Interlaced && i % 2 == 1 { 0.5 } else { 0.0 };
        Scan::from_fn(rows, cols, meta, |i, j| f(i as f64, j as f64 + shift(i))).unwrap()
    }

    /// Punches `holes` (row, col, radius) and inpaints; returns (filled radii, truth, hole cells, stats).
    fn punch(s: &Scan, holes: &[(usize, usize, usize)], o: &InpaintOptions) -> (Vec<f64>, Vec<usize>, InpaintStats) {
        let l = Lattice::of(s).unwrap();
        let mut r = s.radii().to_vec();
        let mut st = s.status().to_vec();
        let mut cells = Vec::new();
        for &(ci, cj, rad) in holes {
            let rad = rad as isize;
            for di in -rad..=rad {
                for dj in -rad..=rad {
                    if di * di + dj * dj <= rad * rad {
                        let k = l.index((ci as isize + di) as usize, l.col(cj, dj).unwrap());
                        st[k] = SampleStatus::Void;
                        r[k] = f64::NAN;
                        cells.push(k);
                    }
                }
            }
        }
        let stats = inpaint(&mut r, &mut st, &l, o).unwrap();
        assert!(st.iter().all(|&x| x != SampleStatus::Void));
        for &k in &cells {
            assert_eq!(st[k], SampleStatus::Filled);
        }
        (r, cells, stats)
    }

    fn max_err(r: &[f64], s: &Scan, cells: &[usize]) -> f64 {
        cells.iter().map(|&k| (r[k] - s.radii()[k]).abs()).fold(0.0, f64::max)
    }

    #[test]
    fn pure_thin_plate_is_exact_for_radii_cubic_in_arc_length_and_height() {
        // r̄ of the ring is not the field's radius at every sample, but a cubic in (j, i) is a
        // cubic in (s, z) for any spacing: exact whatever r̄ is.
        let o = InpaintOptions { tension: 0.0, smoothing: f64::INFINITY, anisotropy_limit: 1.0, tolerance: 1e-13, ..Default::default() };
        let cubic = |i: f64, j: f64| 50.0 + 0.3 * i - 0.2 * j + 0.01 * i * j + 0.002 * j * j - 0.0004 * i * i * j + 1e-4 * j * j * j;
        for (closure, step) in [(ClosureSpec::Sector, 0.5), (ClosureSpec::Full, 360.0 / 64.0)] {
            let s = scan(40, 64, step, closure, Sampling::Sequential, cubic);
            let (r, cells, st) = punch(&s, &[(20, 30, 8), (8, 50, 3)], &o);
            assert_eq!((st.components, st.unconverged), (2, 0));
            let e = max_err(&r, &s, &cells);
            assert!(e < 1e-7, "{closure:?}: {e}");
        }
    }

    #[test]
    fn defaults_are_exact_for_linear_radii_on_sequential_and_interlaced_rows_and_across_the_seam() {
        let lin = |i: f64, j: f64| 80.0 + 0.5 * i - 0.25 * j;
        let o = InpaintOptions { tolerance: 1e-13, ..Default::default() };
        for sampling in [Sampling::Sequential, Sampling::Interlaced] {
            let s = scan(40, 64, 0.5, ClosureSpec::Sector, sampling, lin);
            let (r, cells, _) = punch(&s, &[(20, 30, 10), (4, 6, 3)], &o);
            assert!(max_err(&r, &s, &cells) < 1e-7, "{sampling:?}");
        }
        // Periodic in j: a hole across the seam of a full turn, radii varying round the turn.
        let per = |i: f64, j: f64| 80.0 + 0.5 * i + 3.0 * (j * std::f64::consts::PI / 32.0).cos();
        let s = scan(40, 64, 360.0 / 64.0, ClosureSpec::Full, Sampling::Sequential, per);
        let (r, cells, _) = punch(&s, &[(20, 0, 6)], &o);
        let e = max_err(&r, &s, &cells);
        assert!(e < 0.02, "seam {e}");
        // The same hole away from the seam errs the same (the seam is no border).
        let (r2, cells2, _) = punch(&s, &[(20, 32, 6)], &o);
        let e2 = max_err(&r2, &s, &cells2);
        assert!((e - e2).abs() < 1e-6, "seam {e} vs middle {e2}");
    }

    #[test]
    fn a_clean_creased_ring_is_not_smoothed_and_a_noisy_one_is() {
        // Creases (slope jumps every 5 columns and 7 rows, as a facetted mesh scanned): second
        // differences grow 8-fold from step 1 to 2 (`q` = 8/7 < `clean_ratio`), so the default
        // fill is the pure interpolation's, bit for bit.
        let tri = |x: f64, p: f64| (x / p - (x / p).round()).abs() * p;
        let crease = |i: f64, j: f64| 80.0 + 0.8 * tri(j, 5.0) + 0.6 * tri(i, 7.0);
        let s = scan(40, 64, 0.5, ClosureSpec::Sector, Sampling::Sequential, crease);
        let holes = [(20, 30, 6)];
        let (r, cells, _) = punch(&s, &holes, &InpaintOptions::default());
        let (r_inf, _, _) = punch(&s, &holes, &InpaintOptions { smoothing: f64::INFINITY, ..Default::default() });
        assert!(cells.iter().all(|&k| r[k] == r_inf[k]));
        // White noise on a plane (splitmix64, ±0.5): second differences do not grow, so the ring
        // is smoothed (the fill differs from the interpolation's; not measurably nearer the
        // plane for one hole of radius 6 and a smoothed ring 2 wide).
        let noisy = |i: f64, j: f64| 80.0 + 0.1 * i + (crate::scanner::splitmix64(7, (i * 64.0 + j) as u64) as f64 / u64::MAX as f64 - 0.5);
        let s = scan(40, 64, 0.5, ClosureSpec::Sector, Sampling::Sequential, noisy);
        let (r, cells, _) = punch(&s, &holes, &InpaintOptions::default());
        let (r_inf, _, _) = punch(&s, &holes, &InpaintOptions { smoothing: f64::INFINITY, ..Default::default() });
        let diff = cells.iter().map(|&k| (r[k] - r_inf[k]).abs()).fold(0.0, f64::max);
        assert!(diff > 1e-3, "{diff}");
    }

    #[test]
    fn fills_stay_within_the_bounds_at_a_depth_step() {
        // A 40 mm step along a row (an ear rim in front of the head): the fill may not ring
        // beyond the ring's range widened by `overshoot` in ln r, nor the scan's range.
        let step = |_: f64, j: f64| if j < 30.0 { 60.0 } else { 100.0 };
        let s = scan(40, 64, 0.5, ClosureSpec::Sector, Sampling::Sequential, step);
        for overshoot in [0.0, 0.5, f64::INFINITY] {
            let o = InpaintOptions { overshoot, smoothing: f64::INFINITY, ..Default::default() };
            let (r, cells, _) = punch(&s, &[(20, 30, 8)], &o);
            let (lo, hi) = cells.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &k| (a.min(r[k]), b.max(r[k])));
            let (blo, bhi) = if overshoot.is_finite() { (60.0 * (60.0f64 / 100.0).powf(overshoot), 100.0 * (100.0f64 / 60.0).powf(overshoot)) } else { (60.0, 100.0) };
            assert!(lo >= blo.max(60.0) - 1e-9 && hi <= bhi.min(100.0) + 1e-9, "overshoot {overshoot}: fills {lo}..{hi}");
        }
    }

    #[test]
    fn a_grid_that_is_almost_all_void_fills_in_bounded_time() {
        // One measured row of 1024 × 400: one component of ~409k unknowns.
        let meta = ScanMeta { theta_step_deg: Some(360.0 / 1024.0), closure: ClosureSpec::Full, z_step: 0.5, ..ScanMeta::default() };
        let s = Scan::from_fn(400, 1024, meta, |i, j| if i == 200 { 50.0 + (j as f64 * 0.05).sin() } else { f64::NAN }).unwrap();
        let l = Lattice::of(&s).unwrap();
        let (mut r, mut st) = (s.radii().to_vec(), s.status().to_vec());
        let t = std::time::Instant::now();
        let stats = inpaint(&mut r, &mut st, &l, &InpaintOptions::default()).unwrap();
        let secs = t.elapsed().as_secs_f64();
        assert_eq!((stats.components, stats.unknowns), (1, 399 * 1024));
        assert!(stats.coarse_solves >= 1);
        assert!(r.iter().all(|&x| (49.0..=51.0).contains(&x)), "fills leave the measured range");
        assert!(secs < 60.0, "{secs} s");
    }

    #[test]
    fn options_out_of_range_are_refused_by_name() {
        let d = InpaintOptions::default();
        assert_eq!(d.validate(), Ok(()));
        for (o, name) in [
            (InpaintOptions { tension: -1.0, ..d }, "tension"),
            (InpaintOptions { anisotropy_limit: 0.5, ..d }, "anisotropy"),
            (InpaintOptions { band: 1, ..d }, "band"),
            (InpaintOptions { overshoot: f64::NAN, ..d }, "overshoot"),
            (InpaintOptions { tolerance: 0.0, ..d }, "tolerance"),
            (InpaintOptions { max_iterations: 0, ..d }, "iterations"),
            (InpaintOptions { coarse_above: 3, ..d }, "coarse"),
            (InpaintOptions { smoothing: 0.0, ..d }, "smoothing"),
            (InpaintOptions { smoothing_band: 9, ..d }, "smoothing_band"),
            (InpaintOptions { clean_ratio: f64::INFINITY, ..d }, "clean_ratio"),
            (InpaintOptions { noise_trim: 1.0, ..d }, "noise_trim"),
        ] {
            assert!(matches!(o.validate(), Err(InpaintError::Option { name: n, .. }) if n == name), "{name}");
        }
        let mut o = d;
        assert!(o.set("tension", "0.5").is_ok() && o.tension == 0.5);
        assert!(o.set("nope", "1").unwrap_err().contains("unknown inpaint option"));
        assert!(o.set("band", "x").unwrap_err().contains("not a whole number"));
    }
}
