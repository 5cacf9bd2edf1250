//! Boundary meshes for BEM: the solid's closed, outward boundary as triangles or quads with
//! every face in one named group ([`SurfaceGroup`]: measured sheet, cut-off, caps, walls), and
//! an area-equalising decimation to a target face count.
//!
//! The decimation re-grids instead of collapsing edges: it picks a coarser `R' × C'` grid
//! whose rows sit at equal steps of the mean profile's arc length and whose columns sit at
//! equal steps of the mean cross-section's arc length, resamples both radial sheets onto it
//! (bilinear in row and angle) and assembles the boundary of that grid's cells. The result
//! keeps the organized, watertight topology (every edge used twice, once each way) by
//! construction, and its faces have nearly equal area where the profile is smooth.

use super::elements::SurfaceGroup;
use super::Inner;
use crate::grid::Closure;
use crate::mesh::{FaceTag, PolyMesh};
use crate::scan::Placement;

/// A closed boundary mesh whose faces carry boundary-condition groups.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BoundaryMesh {
    /// Vertex positions (each one used by some face).
    pub positions: Vec<[f64; 3]>,
    /// Face corners, concatenated; face `k` is `corners[offsets[k]..offsets[k+1]]`,
    /// counter-clockwise seen from outside.
    pub corners: Vec<u32>,
    /// Face offsets into `corners` (`faces + 1` entries, starting at 0).
    pub offsets: Vec<u32>,
    /// One group per face.
    pub groups: Vec<SurfaceGroup>,
}

impl BoundaryMesh {
    /// Number of faces.
    pub fn len(&self) -> usize {
        self.groups.len()
    }
    /// True when there is no face.
    pub fn is_empty(&self) -> bool {
        self.groups.is_empty()
    }
    /// Face `k`'s vertex ids.
    pub fn face(&self, k: usize) -> &[u32] {
        &self.corners[self.offsets[k] as usize..self.offsets[k + 1] as usize]
    }
    /// Faces per group, in the order groups first appear.
    pub fn group_counts(&self) -> Vec<(SurfaceGroup, usize)> {
        let mut out: Vec<(SurfaceGroup, usize)> = Vec::new();
        for &g in &self.groups {
            match out.iter_mut().find(|(h, _)| *h == g) {
                Some((_, n)) => *n += 1,
                None => out.push((g, 1)),
            }
        }
        out
    }
    /// Signed volume enclosed, quads split along their first diagonal (positive when outward).
    pub fn volume(&self) -> f64 {
        let mut v = 0.0;
        for k in 0..self.len() {
            let f = self.face(k);
            let p0 = self.positions[f[0] as usize];
            for w in f[1..].windows(2) {
                let (a, b) = (self.positions[w[0] as usize], self.positions[w[1] as usize]);
                v += (p0[0] * (a[1] * b[2] - a[2] * b[1]) - p0[1] * (a[0] * b[2] - a[2] * b[0]) + p0[2] * (a[0] * b[1] - a[1] * b[0])) / 6.0;
            }
        }
        v
    }
    /// Area of face `k` (sum of its fan triangles from the first vertex).
    pub fn face_area(&self, k: usize) -> f64 {
        let f = self.face(k);
        let p0 = self.positions[f[0] as usize];
        f[1..].windows(2).map(|w| tri_area(p0, self.positions[w[0] as usize], self.positions[w[1] as usize])).sum()
    }
    /// The same mesh with every face of more than three corners fanned into triangles from its
    /// first vertex (the convention of the reported volume).
    pub fn triangulated(&self) -> BoundaryMesh {
        let mut out = BoundaryMesh { positions: self.positions.clone(), offsets: vec![0], ..Default::default() };
        for k in 0..self.len() {
            let f = self.face(k);
            for w in f[1..].windows(2) {
                out.push(&[f[0], w[0], w[1]], self.groups[k]);
            }
        }
        out
    }
    fn push(&mut self, f: &[u32], g: SurfaceGroup) {
        self.corners.extend_from_slice(f);
        self.offsets.push(self.corners.len() as u32);
        self.groups.push(g);
    }
}

fn tri_area(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let x = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    0.5 * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt()
}

/// The boundary of an assembled solid (a [`PolyMesh`] from [`super::assemble`], polygons or
/// triangulated, before compaction: vertex `k < samples` is measured sample `k`) with each face
/// grouped: sheet faces on the measured samples → `Measured`, on the other sheet → `other`
/// (cut-off or back), caps by their height, walls (tagged, or sheet faces that join both
/// sides on an interlaced sector) by their angle. Hexagon centres and faces' unused vertices
/// are dropped. `other` is ignored when the inner side is the axis.
pub fn boundary_of(mesh: &PolyMesh, placement: &Placement, other: SurfaceGroup) -> BoundaryMesh {
    let g = &placement.grid;
    let n = g.samples() as u32;
    let (z_first, z_last) = (placement.z0, placement.z0 + (g.rows() - 1) as f64 * placement.z_step);
    let first_cap = if z_last > z_first { SurfaceGroup::Bottom } else { SurfaceGroup::Top };
    let last_cap = if first_cap == SurfaceGroup::Bottom { SurfaceGroup::Top } else { SurfaceGroup::Bottom };
    let t0 = placement.theta0_deg.to_radians();
    let t1 = (placement.theta0_deg + (g.cols() - 1) as f64 * placement.theta_step_deg).to_radians();
    let centroid = |f: &[u32]| {
        let mut c = [0.0; 3];
        for &v in f {
            let p = mesh.positions[v as usize];
            for (ck, pk) in c.iter_mut().zip(p) {
                *ck += pk / f.len() as f64;
            }
        }
        c
    };
    let wall = |f: &[u32]| {
        let c = centroid(f);
        let t = c[1].atan2(c[0]);
        let dist = |a: f64| (t - a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
        if dist(t0).abs() <= dist(t1).abs() {
            SurfaceGroup::WallStart
        } else {
            SurfaceGroup::WallEnd
        }
    };
    let mut out = BoundaryMesh { offsets: vec![0], ..Default::default() };
    let mut map = vec![u32::MAX; mesh.positions.len()];
    let mut buf = Vec::new();
    for (k, f) in mesh.faces.iter().enumerate() {
        let tag = mesh.tags.get(k).copied().unwrap_or(FaceTag::Unknown);
        let group = match tag {
            FaceTag::Cap => {
                let z = centroid(f)[2];
                if (z - z_first).abs() <= (z - z_last).abs() {
                    first_cap
                } else {
                    last_cap
                }
            }
            FaceTag::Wall => wall(f),
            _ if f.iter().all(|&v| v < n) => SurfaceGroup::Measured,
            _ if f.iter().all(|&v| v >= n) => other,
            _ => wall(f),
        };
        buf.clear();
        for &v in f {
            if map[v as usize] == u32::MAX {
                map[v as usize] = out.positions.len() as u32;
                out.positions.push(mesh.positions[v as usize]);
            }
            buf.push(map[v as usize]);
        }
        out.push(&buf, group);
    }
    out
}

/// Options of the area-equalising decimation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DecimateOptions {
    /// Wanted face count (triangles when `quads` is false). The grid is chosen so that the
    /// count comes close; the achieved count is reported, not forced.
    pub target: usize,
    /// Keep the sheet's cells as quads (else two triangles each). Default false: most BEM
    /// codes take triangles.
    pub quads: bool,
}

/// Why a decimation cannot be made (user input).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecimateError {
    /// The target is too small for a closed grid of this kind.
    #[error("a boundary mesh of this solid needs at least {min} faces; {target} were asked for")]
    TooFew {
        /// Target asked for.
        target: usize,
        /// Smallest possible count.
        min: usize,
    },
}

/// What a decimation produced.
#[derive(Clone, Debug, PartialEq)]
pub struct Decimated {
    /// The boundary mesh.
    pub mesh: BoundaryMesh,
    /// Rows and columns of the coarse grid.
    pub grid: (usize, usize),
    /// Areas of the measured sheet's faces: max / min.
    pub area_ratio: f64,
    /// Areas of the measured sheet's faces: coefficient of variation (std / mean).
    pub area_cv: f64,
}

/// Re-grids the solid's radial intervals (`iv` on `placement`'s grid) into a coarser grid whose
/// cells have nearly equal area, and assembles its closed boundary (see the module docs).
/// `measured_outer`: the measured sheet is the outer one (object mode); `other` names the
/// other radial sheet's group.
pub fn decimate(
    placement: &Placement,
    outer: &[f64],
    inner: Inner<'_>,
    measured_outer: bool,
    other: SurfaceGroup,
    opts: &DecimateOptions,
) -> Result<Decimated, DecimateError> {
    let g = &placement.grid;
    let (rows, cols) = (g.rows(), g.cols());
    let full = g.closure() == Closure::FullTurn;
    let axis = matches!(inner, Inner::Axis);
    let step = placement.theta_step_deg.to_radians();
    let t0 = placement.theta0_deg.to_radians();
    let shift = |i: usize| if g.sampling() == crate::grid::Sampling::Interlaced && i % 2 == 1 { 0.5 } else { 0.0 };
    let measured: &[f64] = if measured_outer {
        outer
    } else {
        match inner {
            Inner::Radii(r) => r,
            Inner::Axis => outer,
        }
    };
    let pt = |i: usize, j: usize, r: f64| {
        let t = t0 + (j as f64 + shift(i)) * step;
        [r * t.cos(), r * t.sin(), placement.z0 + i as f64 * placement.z_step]
    };
    let dist = |a: [f64; 3], b: [f64; 3]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    // Mean profile arc length per row step and mean cross-section arc length per column step.
    let row_len: Vec<f64> = (0..rows - 1)
        .map(|i| (0..cols).map(|j| dist(pt(i, j, measured[i * cols + j]), pt(i + 1, j, measured[(i + 1) * cols + j]))).sum::<f64>() / cols as f64)
        .collect();
    let col_steps = if full { cols } else { cols - 1 };
    let col_len: Vec<f64> = (0..col_steps)
        .map(|j| {
            let j1 = (j + 1) % cols;
            (0..rows).map(|i| dist(pt(i, j, measured[i * cols + j]), pt(i, j1, measured[i * cols + j1]))).sum::<f64>() / rows as f64
        })
        .collect();
    let (s_rows, s_cols): (f64, f64) = (row_len.iter().sum(), col_len.iter().sum());
    // Faces per sheet cell and fixed faces per column (caps) and per row (walls).
    let per_cell = if opts.quads { 1 } else { 2 } * if axis { 1 } else { 2 };
    let min_cols = if full { 3 } else { 2 };
    let cap_faces = |cc: usize| if axis { 2 * cc } else { 2 * cc * if opts.quads { 1 } else { 2 } };
    let wall_faces = |rc: usize| if full { 0 } else { 2 * rc * if axis || opts.quads { 1 } else { 2 } };
    let count = |r: usize, c: usize| {
        let cc = if full { c } else { c - 1 };
        per_cell * (r - 1) * cc + cap_faces(cc) + wall_faces(r - 1)
    };
    let min = count(2, min_cols);
    if opts.target < min {
        return Err(DecimateError::TooFew { target: opts.target, min });
    }
    // Square cells: (R'-1) / C'_cells = s_rows / s_cols, sheet cells ≈ target / per_cell.
    let cells = opts.target as f64 / per_cell as f64;
    let ratio = if s_cols > 0.0 { s_rows / s_cols } else { 1.0 };
    let mut best = (2, min_cols);
    let mut best_err = f64::INFINITY;
    let r0 = (cells * ratio).sqrt().round().max(1.0) as usize;
    for rc in r0.saturating_sub(3).max(1)..=r0 + 3 {
        let cc = ((opts.target as f64 - wall_faces(rc) as f64) / (per_cell * rc + if axis { 2 } else { 2 * if opts.quads { 1 } else { 2 } }) as f64).round().max(1.0) as usize;
        for c in cc.saturating_sub(1)..=cc + 1 {
            let c = if full { c } else { c + 1 };
            if c < min_cols {
                continue;
            }
            let err = (count(rc + 1, c) as f64 - opts.target as f64).abs();
            if err < best_err {
                best_err = err;
                best = (rc + 1, c);
            }
        }
    }
    let (nr, nc) = best;
    // Fractional source rows / columns at equal arc-length steps.
    let place = |lens: &[f64], total: f64, k: usize, of: usize| -> f64 {
        let target = total * k as f64 / of as f64;
        let mut acc = 0.0;
        for (i, &l) in lens.iter().enumerate() {
            if acc + l >= target && l > 0.0 {
                return i as f64 + (target - acc) / l;
            }
            acc += l;
        }
        lens.len() as f64
    };
    // Rows and columns at equal steps of sheet area, not of arc length: every row band then
    // holds the same area, split into the same number of columns, so a wide band's cells are
    // shorter instead of larger (exactly equal cells when r(θ, z) separates as f(z)·g(θ)).
    let cell_area = |i: usize, j: usize| {
        let j1 = (j + 1) % cols;
        let (a, b, c, d) = (pt(i, j, measured[i * cols + j]), pt(i, j1, measured[i * cols + j1]), pt(i + 1, j1, measured[(i + 1) * cols + j1]), pt(i + 1, j, measured[(i + 1) * cols + j]));
        let cross = |u: [f64; 3], v: [f64; 3]| [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
        let sub = |u: [f64; 3], v: [f64; 3]| [u[0] - v[0], u[1] - v[1], u[2] - v[2]];
        let n = cross(sub(c, a), sub(d, b));
        0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
    };
    let row_area: Vec<f64> = (0..rows - 1).map(|i| (0..col_steps).map(|j| cell_area(i, j)).sum()).collect();
    let col_area: Vec<f64> = (0..col_steps).map(|j| (0..rows - 1).map(|i| cell_area(i, j)).sum()).collect();
    let (a_rows, a_cols): (f64, f64) = (row_area.iter().sum(), col_area.iter().sum());
    // A flat sheet (all area zero) falls back to arc length.
    let (rw, rt, cw, ct) = if a_rows > 0.0 { (&row_area, a_rows, &col_area, a_cols) } else { (&row_len, s_rows, &col_len, s_cols) };
    let ru: Vec<f64> = (0..nr).map(|k| place(rw, rt, k, nr - 1)).collect();
    let cu: Vec<f64> = (0..nc).map(|k| place(cw, ct, k, if full { nc } else { nc - 1 })).collect();
    // Bilinear resampling of a radius grid at fractional (row u, column v), v in the even
    // rows' column frame (odd interlaced rows are offset by half a step).
    let sample = |r: &[f64], u: f64, v: f64| -> f64 {
        let i = (u.floor() as usize).min(rows - 2);
        let fu = u - i as f64;
        let along = |ii: usize| {
            let vv = v - shift(ii);
            let (j, fv) = if full {
                let w = vv.rem_euclid(cols as f64);
                let j = (w.floor() as usize) % cols;
                (j, w - j as f64)
            } else {
                let w = vv.clamp(0.0, (cols - 1) as f64);
                let j = (w.floor() as usize).min(cols - 2);
                (j, w - j as f64)
            };
            let j1 = (j + 1) % cols;
            r[ii * cols + j] * (1.0 - fv) + r[ii * cols + j1] * fv
        };
        along(i) * (1.0 - fu) + along(i + 1) * fu
    };
    let z_of = |u: f64| placement.z0 + u * placement.z_step;
    let th_of = |v: f64| t0 + v * step;
    let point = |u: f64, v: f64, r: f64| {
        let t = th_of(v);
        [r * t.cos(), r * t.sin(), z_of(u)]
    };
    let mut m = BoundaryMesh { offsets: vec![0], ..Default::default() };
    let nsamp = (nr * nc) as u32;
    // Outer sheet nodes 0..nsamp, inner sheet nodes (or axis points) after.
    for &u in &ru {
        for &v in &cu {
            m.positions.push(point(u, v, sample(outer, u, v)));
        }
    }
    match inner {
        Inner::Axis => m.positions.extend(ru.iter().map(|&u| [0.0, 0.0, z_of(u)])),
        Inner::Radii(r) => {
            for &u in &ru {
                for &v in &cu {
                    m.positions.push(point(u, v, sample(r, u, v)));
                }
            }
        }
    }
    let climbs = placement.z_step > 0.0;
    let (outer_group, inner_group) = if measured_outer { (SurfaceGroup::Measured, other) } else { (other, SurfaceGroup::Measured) };
    let ov = |i: usize, j: usize| (i * nc + j % nc) as u32;
    let iv = |i: usize, j: usize| if axis { nsamp + i as u32 } else { nsamp + (i * nc + j % nc) as u32 };
    let cell_cols = if full { nc } else { nc - 1 };
    let quad = |m: &mut BoundaryMesh, q: [u32; 4], g: SurfaceGroup| {
        if opts.quads {
            m.push(&q, g);
        } else {
            m.push(&[q[0], q[1], q[2]], g);
            m.push(&[q[0], q[2], q[3]], g);
        }
    };
    for i in 0..nr - 1 {
        for j in 0..cell_cols {
            // Outer sheet counter-clockwise seen from outside when rows climb.
            let q = [ov(i, j), ov(i, j + 1), ov(i + 1, j + 1), ov(i + 1, j)];
            quad(&mut m, if climbs { q } else { [q[0], q[3], q[2], q[1]] }, outer_group);
            if !axis {
                let q = [iv(i, j), iv(i + 1, j), iv(i + 1, j + 1), iv(i, j + 1)];
                quad(&mut m, if climbs { q } else { [q[0], q[3], q[2], q[1]] }, inner_group);
            }
        }
    }
    // Caps: row 0 seen from below, the last row from above (when rows climb).
    let (cap0, cap1) = if climbs { (SurfaceGroup::Bottom, SurfaceGroup::Top) } else { (SurfaceGroup::Top, SurfaceGroup::Bottom) };
    for (i, g, down) in [(0, cap0, climbs), (nr - 1, cap1, !climbs)] {
        for j in 0..cell_cols {
            let (a, b) = (ov(i, j), ov(i, j + 1));
            if axis {
                let o = iv(i, 0);
                m.push(&if down { [o, b, a] } else { [o, a, b] }, g);
            } else {
                let (ai, bi) = (iv(i, j), iv(i, j + 1));
                quad(&mut m, if down { [ai, bi, b, a] } else { [ai, a, b, bi] }, g);
            }
        }
    }
    if !full {
        for i in 0..nr - 1 {
            for (j, g, start) in [(0, SurfaceGroup::WallStart, true), (nc - 1, SurfaceGroup::WallEnd, false)] {
                let (a, d) = (ov(i, j), ov(i + 1, j));
                let seen = start == climbs;
                if axis {
                    let (o0, o1) = (iv(i, 0), iv(i + 1, 0));
                    m.push(&if seen { [a, d, o1, o0] } else { [a, o0, o1, d] }, g);
                } else {
                    let (ai, di) = (iv(i, j), iv(i + 1, j));
                    quad(&mut m, if seen { [a, d, di, ai] } else { [a, ai, di, d] }, g);
                }
            }
        }
    }
    let areas: Vec<f64> = (0..m.len()).filter(|&k| m.groups[k] == SurfaceGroup::Measured).map(|k| m.face_area(k)).collect();
    let (lo, hi) = areas.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &a| (lo.min(a), hi.max(a)));
    let mean = areas.iter().sum::<f64>() / areas.len().max(1) as f64;
    let var = areas.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / areas.len().max(1) as f64;
    Ok(Decimated { mesh: m, grid: (nr, nc), area_ratio: hi / lo, area_cv: var.sqrt() / mean })
}
