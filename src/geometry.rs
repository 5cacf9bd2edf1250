//! Geometry follows: mapping `(r, θ, z)` samples to points.
//!
//! Owns [`CylFrame`], the angle of every column (per row, for interlaced sampling) and the
//! height of every row. Row `i` lies at one height, so every row is planar; `θ` grows
//! counter-clockwise seen from +z, which makes the grid's cell order face radially outward.

use crate::grid::Sampling;
use crate::scan::Placement;

/// Angles and heights of a placed grid, with cosines and sines precomputed once.
#[derive(Clone, Debug)]
pub struct CylFrame {
    cols: usize,
    /// `(cos θ, sin θ)` for even rows, then for odd rows.
    trig: [Vec<(f64, f64)>; 2],
    z: Vec<f64>,
}

impl CylFrame {
    /// The frame of a placement.
    pub fn new(p: &Placement) -> Self {
        let g = &p.grid;
        let step = p.theta_step_deg.to_radians();
        let t0 = p.theta0_deg.to_radians();
        let shift = match g.sampling() {
            Sampling::Sequential => 0.0,
            Sampling::Interlaced => 0.5,
        };
        let row_trig = |s: f64| -> Vec<(f64, f64)> {
            (0..g.cols())
                .map(|j| {
                    let t = t0 + (j as f64 + s) * step;
                    (t.cos(), t.sin())
                })
                .collect()
        };
        let z = (0..g.rows()).map(|i| p.z0 + i as f64 * p.z_step).collect();
        CylFrame { cols: g.cols(), trig: [row_trig(0.0), row_trig(shift)], z }
    }
    /// Height of row `i`.
    #[inline]
    pub fn z(&self, i: usize) -> f64 {
        self.z[i]
    }
    /// The point at radius `r` on the ray of sample `(i, j)`.
    #[inline]
    pub fn point(&self, i: usize, j: usize, r: f64) -> [f64; 3] {
        let (c, s) = self.trig[i % 2][j];
        [r * c, r * s, self.z[i]]
    }
    /// The axis point of row `i`.
    #[inline]
    pub fn axis_point(&self, i: usize) -> [f64; 3] {
        [0.0, 0.0, self.z[i]]
    }
    /// Points of a whole row-major radius grid.
    pub fn points(&self, radii: &[f64]) -> Vec<[f64; 3]> {
        use rayon::prelude::*;
        let cols = self.cols;
        radii.par_iter().enumerate().map(|(k, &r)| self.point(k / cols, k % cols, r)).collect()
    }
}
