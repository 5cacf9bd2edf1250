//! The grid as neighbourhood operators (filters, inpainting, located modifications) see it: which sample lies `di` rows and `dj` columns from another,
//! across the seam of a full turn and the half-step shift of interlaced rows, and how many
//! samples a physical length spans at a given radius.

use super::{Scan, ScanError};
use crate::grid::{Closure, Sampling};

/// Shape, closure, interlacing and spacing of a scan's samples (from [`Scan::placement`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lattice {
    /// Rows (height steps).
    pub rows: usize,
    /// Columns (angle steps).
    pub cols: usize,
    /// Columns close over the seam (`j = cols - 1` is next to `j = 0`).
    pub full_turn: bool,
    /// Odd rows sit half an angle step further round.
    pub interlaced: bool,
    /// Angle step in radians.
    pub theta_step: f64,
    /// Angle step in degrees.
    pub theta_step_deg: f64,
    /// Angle of column 0 of an even row, degrees in `[0, 360)`.
    pub theta0_deg: f64,
    /// Height step, in the scan's units.
    pub z_step: f64,
    /// Height of row 0.
    pub z0: f64,
}

impl Lattice {
    /// The lattice of a scan (its placement must be valid).
    pub fn of(scan: &Scan) -> Result<Lattice, ScanError> {
        let p = scan.placement()?;
        Ok(Lattice {
            rows: p.grid.rows(),
            cols: p.grid.cols(),
            full_turn: p.grid.closure() == Closure::FullTurn,
            interlaced: p.grid.sampling() == Sampling::Interlaced,
            theta_step: p.theta_step_deg.to_radians(),
            theta_step_deg: p.theta_step_deg,
            theta0_deg: p.theta0_deg.rem_euclid(360.0),
            z_step: p.z_step,
            z0: p.z0,
        })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.rows * self.cols
    }

    /// True for a lattice without samples (never produced by [`Lattice::of`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Row-major index of sample `(i, j)`.
    pub fn index(&self, i: usize, j: usize) -> usize {
        i * self.cols + j
    }

    /// Column shift of row `i` in angle steps: 0, or ½ on odd rows of an interlaced scan.
    pub fn shift(&self, i: usize) -> f64 {
        if self.interlaced && i % 2 == 1 {
            0.5
        } else {
            0.0
        }
    }

    /// Row `i + di`, or `None` beyond the first or last row.
    pub fn row(&self, i: usize, di: isize) -> Option<usize> {
        let r = i as isize + di;
        (r >= 0 && (r as usize) < self.rows).then_some(r as usize)
    }

    /// Column `j + dj`: wrapped across the seam on a full turn, `None` beyond a sector end.
    pub fn col(&self, j: usize, dj: isize) -> Option<usize> {
        let c = j as isize + dj;
        if self.full_turn {
            Some(c.rem_euclid(self.cols as isize) as usize)
        } else {
            (c >= 0 && (c as usize) < self.cols).then_some(c as usize)
        }
    }

    /// Angular offset, in angle steps, of sample `(i2, j + dj)` seen from `(i, j)`: `dj` plus
    /// the difference of the rows' interlacing shifts.
    pub fn dcol(&self, i: usize, i2: usize, dj: isize) -> f64 {
        dj as f64 + self.shift(i2) - self.shift(i)
    }

    /// The column offsets `dj` of row `i2` whose samples lie within `half` angle steps of a
    /// sample of row `i` (`|dcol| <= half`), nearest first on each side: `-h..=h` on rows with
    /// the same shift, and the half-step-shifted set on interlaced neighbours.
    pub fn col_offsets(&self, i: usize, i2: usize, half: f64) -> std::ops::RangeInclusive<isize> {
        let s = self.shift(i2) - self.shift(i);
        // dj + s in [-half, half]
        let lo = (-half - s).ceil() as isize;
        let hi = (half - s).floor() as isize;
        lo..=hi
    }

    /// Angle of sample `(i, j)` in degrees (not reduced).
    pub fn theta_deg(&self, i: usize, j: usize) -> f64 {
        self.theta0_deg + (j as f64 + self.shift(i)) * self.theta_step_deg
    }

    /// Height of row `i`.
    pub fn z(&self, i: usize) -> f64 {
        self.z0 + i as f64 * self.z_step
    }

    /// Arc length of one angle step at radius `r`.
    pub fn arc(&self, r: f64) -> f64 {
        r * self.theta_step
    }

    /// The sample nearest to angle `theta_deg` (any turn) and height `z`; `None` when the
    /// position lies more than half a step outside the grid (below the first row, above the
    /// last, or outside a sector).
    pub fn nearest(&self, theta_deg: f64, z: f64) -> Option<(usize, usize)> {
        if !theta_deg.is_finite() || !z.is_finite() {
            return None;
        }
        let fi = (z - self.z0) / self.z_step;
        if fi < -0.5 || fi > self.rows as f64 - 0.5 {
            return None;
        }
        let i = (fi.round() as usize).min(self.rows - 1);
        let rel = (theta_deg - self.theta0_deg).rem_euclid(360.0) / self.theta_step_deg - self.shift(i);
        let fj = if self.full_turn {
            rel.rem_euclid(self.cols as f64)
        } else {
            // A sector: the half step before column 0 counts as column 0.
            let span = 360.0 / self.theta_step_deg;
            if rel > span - 0.5 {
                rel - span
            } else {
                rel
            }
        };
        if !self.full_turn && (fj < -0.5 || fj > self.cols as f64 - 0.5) {
            return None;
        }
        let j = (fj.round() as isize).rem_euclid(self.cols as isize) as usize;
        Some((i, j))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scan::{ClosureSpec, ScanMeta};

    fn lattice(rows: usize, cols: usize, step: f64, closure: ClosureSpec, sampling: Sampling) -> Lattice {
        let meta = ScanMeta { theta_step_deg: Some(step), closure, sampling, z_step: 0.5, z0: 10.0, ..ScanMeta::default() };
        Lattice::of(&Scan::new(rows, cols, vec![1.0; rows * cols], meta).unwrap()).unwrap()
    }

    #[test]
    fn columns_wrap_on_a_full_turn_and_end_on_a_sector() {
        let full = lattice(4, 8, 45.0, ClosureSpec::Full, Sampling::Sequential);
        assert_eq!((full.col(0, -1), full.col(7, 1), full.col(3, 18)), (Some(7), Some(0), Some(5)));
        let sector = lattice(4, 8, 10.0, ClosureSpec::Sector, Sampling::Sequential);
        assert_eq!((sector.col(0, -1), sector.col(7, 1), sector.col(3, 4)), (None, None, Some(7)));
        assert_eq!((full.row(0, -1), full.row(3, 1), full.row(1, 2)), (None, None, Some(3)));
    }

    #[test]
    fn interlaced_neighbours_sit_half_a_step_apart() {
        let l = lattice(4, 8, 45.0, ClosureSpec::Full, Sampling::Interlaced);
        assert_eq!(l.dcol(0, 1, 0), 0.5);
        assert_eq!(l.dcol(1, 0, 0), -0.5);
        assert_eq!(l.col_offsets(0, 1, 1.0), -1..=0);
        assert_eq!(l.col_offsets(1, 0, 1.0), 0..=1);
        assert_eq!(l.col_offsets(0, 2, 1.0), -1..=1);
        assert_eq!(l.theta_deg(1, 2), 112.5);
    }

    #[test]
    fn nearest_sample_of_a_position() {
        let l = lattice(4, 8, 45.0, ClosureSpec::Full, Sampling::Sequential);
        assert_eq!(l.nearest(90.0 + 360.0, 11.0), Some((2, 2)));
        assert_eq!(l.nearest(-10.0, 10.0), Some((0, 0)));
        assert_eq!(l.nearest(350.0, 10.0), Some((0, 0)));
        assert_eq!(l.nearest(0.0, 9.7), None);
        assert_eq!(l.nearest(0.0, 11.76), None);
        let s = lattice(4, 8, 10.0, ClosureSpec::Sector, Sampling::Sequential);
        assert_eq!(s.nearest(-4.0, 10.0), Some((0, 0)));
        assert_eq!(s.nearest(-6.0, 10.0), None);
        assert_eq!(s.nearest(74.0, 10.0), Some((0, 7)));
        assert_eq!(s.nearest(76.0, 10.0), None);
    }
}
