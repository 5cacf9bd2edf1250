//! Geometry follows: mapping `(r, θ, z)` samples to points.
//!
//! Owns [`CylFrame`], the angle of every column (per row, for interlaced sampling) and the
//! height of every row. Row `i` lies at one height, so every row is planar; `θ` grows
//! counter-clockwise seen from +z, which makes the grid's cell order face radially outward.

use crate::grid::Sampling;
use crate::vec3::{cross, dot, norm, sub};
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
        let (step, t0) = (p.theta_step_deg, p.theta0_deg % 360.0);
        let shift = match g.sampling() {
            Sampling::Sequential => 0.0,
            Sampling::Interlaced => 0.5,
        };
        let row_trig = |s: f64| -> Vec<(f64, f64)> {
            (0..g.cols())
                .map(|j| {
                    // In degrees, reduced before the conversion, so every column's angle
                    // keeps full precision whatever theta0 was.
                    let t = ((t0 + (j as f64 + s) * step) % 360.0).to_radians();
                    (t.cos(), t.sin())
                })
                .collect()
        };
        let z = (0..g.rows()).map(|i| p.z0 + i as f64 * p.z_step).collect();
        CylFrame { cols: g.cols(), trig: [row_trig(0.0), row_trig(shift)], z }
    }
    /// Rows of the frame.
    pub fn rows(&self) -> usize {
        self.z.len()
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
    /// Appends the points of row `i` at radii `r` (one per column), as [`CylFrame::point`]
    /// places them.
    #[inline]
    pub fn extend_row(&self, i: usize, r: &[f64], out: &mut Vec<[f64; 3]>) {
        let z = self.z[i];
        out.extend(self.trig[i % 2].iter().zip(r).map(|(&(c, s), &r)| [r * c, r * s, z]));
    }
    /// Appends the points of row `i` at one radius `r` in every column.
    #[inline]
    pub fn extend_row_at(&self, i: usize, r: f64, out: &mut Vec<[f64; 3]>) {
        let z = self.z[i];
        out.extend(self.trig[i % 2].iter().map(|&(c, s)| [r * c, r * s, z]));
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

/// A line in space: a turntable axis (of a virtual scan, a point cloud's binning).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    /// A point on the axis; height `z = 0` of the scan is the plane through it.
    pub point: [f64; 3],
    /// Direction of growing `z` (any non-zero length).
    pub direction: [f64; 3],
}

impl Default for Axis {
    /// The `z` axis through the origin.
    fn default() -> Self {
        Axis { point: [0.0; 3], direction: [0.0, 0.0, 1.0] }
    }
}

/// The axis frame: origin on the axis, `e3` along it, `e1` the direction of `θ = 0`.
///
/// `e1` is the world `+x` axis projected onto the plane normal to the axis (world `+y` when
/// the axis is within about 25° of `x`), and `e2 = e3 × e1`, so `θ` grows counter-clockwise
/// seen from `+e3`, as [`CylFrame`] expects. For the `z` axis through the origin the frame is
/// the identity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScanFrame {
    /// Origin (the axis point).
    pub origin: [f64; 3],
    /// Unit vectors `e1, e2, e3` in world coordinates.
    pub basis: [[f64; 3]; 3],
}

impl ScanFrame {
    /// The world frame itself (a model already in world coordinates).
    pub const IDENTITY: ScanFrame = ScanFrame { origin: [0.0; 3], basis: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] };
    /// The frame of an axis, or `None` when its direction is zero or not finite.
    pub fn new(axis: &Axis) -> Option<ScanFrame> {
        let d = axis.direction;
        let n = norm(d);
        if !(n.is_finite() && n > 0.0) || axis.point.iter().any(|x| !x.is_finite()) {
            return None;
        }
        let e3 = d.map(|x| x / n);
        let seed = if e3[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        let p = sub(seed, e3.map(|x| x * dot(seed, e3)));
        let e1 = p.map(|x| x / norm(p));
        let e2 = cross(e3, e1);
        Some(ScanFrame { origin: axis.point, basis: [e1, e2, e3] })
    }
    /// World point → axis-frame coordinates `(x, y, z)` (`z` along the axis).
    pub fn to_local(&self, p: [f64; 3]) -> [f64; 3] {
        let q = sub(p, self.origin);
        self.basis.map(|e| dot(q, e))
    }
    /// Axis-frame point (as a reconstruction places it) → world coordinates.
    pub fn to_world(&self, p: [f64; 3]) -> [f64; 3] {
        let [e1, e2, e3] = self.basis;
        let o = self.origin;
        [0, 1, 2].map(|k| o[k] + p[0] * e1[k] + p[1] * e2[k] + p[2] * e3[k])
    }
}

/// A region map for `mixed` meshing from the surface's bending: 1 (hexagons) where the second
/// differences of the radius along the row and the column, in length units,
/// `max(|Δ²_θ r| / (r Δθ)², |Δ²_z r| / Δz²)`, are below `threshold` (1/length), else 0 (quads).
/// The radii only choose the listing here; the map is the record that replays it.
pub fn curvature_regions(radii: &[f64], p: &Placement, threshold: f64) -> Vec<u8> {
    let g = &p.grid;
    let (rows, cols) = (g.rows(), g.cols());
    let full = g.closure() == crate::grid::Closure::FullTurn;
    let dth = p.theta_step_deg.to_radians();
    let r = |i: usize, j: usize| radii[i * cols + j];
    (0..rows * cols)
        .map(|k| {
            let (i, j) = (k / cols, k % cols);
            let c = r(i, j);
            let (jl, jr) = if full { ((j + cols - 1) % cols, (j + 1) % cols) } else { (j.saturating_sub(1), (j + 1).min(cols - 1)) };
            let (iu, id) = (i.saturating_sub(1), (i + 1).min(rows - 1));
            let kt = if jl != j && jr != j { (r(i, jl) - 2.0 * c + r(i, jr)).abs() / (c * dth).powi(2) } else { 0.0 };
            let kz = if iu != i && id != i { (r(iu, j) - 2.0 * c + r(id, j)).abs() / p.z_step.powi(2) } else { 0.0 };
            u8::from(kt.max(kz) < threshold)
        })
        .collect()
}
