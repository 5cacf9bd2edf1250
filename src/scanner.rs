//! The virtual cylindrical scanner: ray-casts a triangle mesh about an axis into a [`Scan`].
//!
//! Uses: scans with ground truth for tests, and "organizing" an existing mesh into matrix
//! form so that the matrix operators apply to it. Rays are cast in the axis frame
//! ([`ScanFrame`]) along exactly the radial lines that [`CylFrame`] later places the samples
//! on, so vertex `(i, j)` of a reconstruction lies on the ray that measured it; map it back
//! to the mesh's coordinates with [`ScanFrame::to_world`].
//!
//! Ray casting uses parry3d-f64's `TriMesh` BVH for candidates (f64 throughout, so that
//! ground-truth comparisons are not limited by f32 rounding) and a crack-free triangle test
//! of our own. Rows are cast in parallel;
//! every sample depends only on its own ray and its own random draws, so the output is the
//! same, bit for bit, for any thread count.

use crate::vec3::{cross, dot, norm, sub};
use crate::geometry::{Axis, CylFrame, ScanFrame};
use crate::grid::{Closure, GridSpec, Sampling};
use crate::mesh::{FaceTag, PolyMesh};
use crate::scan::{ClosureSpec, Placement, Scan, ScanError, ScanMeta};
use crate::solid::Mode;
use parry3d_f64::math::Vector;
use parry3d_f64::query::{PointQuery, Ray};
use parry3d_f64::shape::TriMesh;
use rayon::prelude::*;

impl Axis {
    /// The axis with `direction` through the area-weighted centroid of the mesh's surface
    /// (robust to uneven vertex density, defined for open meshes too). Falls back to the
    /// vertex mean when the surface has no area.
    pub fn through_centroid(mesh: &PolyMesh, direction: [f64; 3]) -> Axis {
        let (mut c, mut a_sum) = ([0.0; 3], 0.0);
        for f in triangles(mesh) {
            let [a, b, d] = f.map(|v| mesh.positions[v as usize]);
            let a2 = norm(cross(sub(b, a), sub(d, a)));
            for k in 0..3 {
                c[k] += a2 * (a[k] + b[k] + d[k]) / 3.0;
            }
            a_sum += a2;
        }
        let point = if a_sum > 0.0 && a_sum.is_finite() {
            c.map(|x| x / a_sum)
        } else {
            let n = mesh.positions.len().max(1) as f64;
            let s = mesh.positions.iter().fold([0.0; 3], |s, p| [s[0] + p[0], s[1] + p[1], s[2] + p[2]]);
            s.map(|x| x / n)
        };
        Axis { point, direction }
    }
}

/// Simulated sensor defects. `Default` is a perfect sensor. Applied in this order to the
/// samples that hit: blur, ranging noise, spikes; then dropouts to any sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseOptions {
    /// Standard deviation of Gaussian ranging noise added to `r`, in scan units. Default 0.
    pub sigma: f64,
    /// Probability that a sample is an isolated spike. Default 0.
    pub spike_prob: f64,
    /// A spike multiplies `r` by `1 ± spike_scale` (sign drawn evenly); a result `<= 0` is a
    /// void. Default 0.5.
    pub spike_scale: f64,
    /// Probability that a sample is lost (NaN). Default 0.
    pub dropout_prob: f64,
    /// Stripe-laser blur: each column is smoothed along `z` by a moving mean over this many
    /// rows (rows `i - (n-1)/2 ..= i + n/2`, hits only; misses stay void). 0 or 1: none.
    pub blur_rows: usize,
    /// Seed of the random draws. Default 0.
    pub seed: u64,
}

impl Default for NoiseOptions {
    fn default() -> Self {
        NoiseOptions { sigma: 0.0, spike_prob: 0.0, spike_scale: 0.5, dropout_prob: 0.0, blur_rows: 0, seed: 0 }
    }
}

/// Options of a virtual scan. `Default` needs only `rows`, `cols` and the axis changed.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanOptions {
    /// The turntable axis. Default: `z` through the origin.
    pub axis: Axis,
    /// Rows (height steps, >= 2). Default 256.
    pub rows: usize,
    /// Columns (a full turn of `360°/cols` steps, >= 4). Default 512.
    pub cols: usize,
    /// Heights `(a, b)`, `a < b`, in the axis frame. Default: the mesh's extent along the axis.
    /// Rows sit half a step in from each end: `z_i = a + (i + ½)·(b − a)/rows`, so a closed
    /// object's caps lie inside it.
    pub z_range: Option<(f64, f64)>,
    /// Angle of column 0 in degrees. Default 0.
    pub theta0_deg: f64,
    /// Object: from outside toward the axis, first hit. Scene: from the axis outward, first hit.
    pub mode: Mode,
    /// Sensor defects. Default: none.
    pub noise: NoiseOptions,
    /// Unit name written to the metadata (never converted). Default "mm".
    pub units: String,
}

impl Default for ScanOptions {
    fn default() -> Self {
        ScanOptions {
            axis: Axis::default(),
            rows: 256,
            cols: 512,
            z_range: None,
            theta0_deg: 0.0,
            mode: Mode::Object,
            noise: NoiseOptions::default(),
            units: "mm".into(),
        }
    }
}

/// Errors of the virtual scanner (all caused by its inputs).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScannerError {
    /// The mesh has no triangle.
    #[error("the mesh to scan has no faces")]
    EmptyMesh,
    /// A vertex coordinate is NaN or infinite.
    #[error("vertex {index} of the mesh to scan is not finite ({point:?})")]
    NonFiniteVertex {
        /// Vertex index.
        index: usize,
        /// Its position.
        point: [f64; 3],
    },
    /// The axis direction is zero or not finite, or its point is not finite.
    #[error("the scan axis through {point:?} along {direction:?} is not a line (direction zero or not finite)")]
    BadAxis {
        /// Axis point.
        point: [f64; 3],
        /// Axis direction.
        direction: [f64; 3],
    },
    /// `scan` was called with another axis than the scanner was built for.
    #[error("the scan options name the axis {given:?}, but this scanner was built for {built:?}")]
    AxisMismatch {
        /// Axis of the options.
        given: Axis,
        /// Axis of the scanner.
        built: Axis,
    },
    /// Too few rows or columns for a reconstructable full-turn grid.
    #[error("a virtual scan needs at least 2 rows and 4 columns, got {rows}×{cols}")]
    TooSmall {
        /// Rows asked for.
        rows: usize,
        /// Columns asked for.
        cols: usize,
    },
    /// The height range is empty, reversed or not finite.
    #[error("the scan height range ({a}, {b}) must be finite with a < b")]
    BadZRange {
        /// Lower end.
        a: f64,
        /// Upper end.
        b: f64,
    },
    /// A face names a vertex that does not exist.
    #[error("a face of the mesh to scan uses vertex {index}, but the mesh has {vertices} vertices")]
    BadIndex {
        /// Index used.
        index: u32,
        /// Vertex count.
        vertices: usize,
    },
    /// All of the mesh lies on the axis: no radius to measure.
    #[error("every vertex of the mesh lies on the scan axis")]
    OnAxis,
    /// A noise parameter is out of range.
    #[error("noise {name} = {value} is out of range ({range})")]
    BadNoise {
        /// Parameter.
        name: &'static str,
        /// Value given.
        value: f64,
        /// Allowed range.
        range: &'static str,
    },
    /// parry refused the triangle mesh.
    #[error("the mesh to scan cannot be indexed for ray casting: {0}")]
    Index(String),
    /// The metadata of the result is inconsistent (cannot happen for checked options).
    #[error(transparent)]
    Scan(#[from] ScanError),
}

/// Counts of what a scan measured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct ScanStats {
    /// Rays that hit the mesh.
    pub hits: usize,
    /// Rays that missed (voids before noise).
    pub misses: usize,
    /// Samples turned into spikes.
    pub spikes: usize,
    /// Samples dropped.
    pub dropouts: usize,
}

/// A virtual scan: the scan, the frame it is measured in, and its noise-free radii.
#[derive(Clone, Debug)]
pub struct VirtualScan {
    /// The range scan (full turn; sample `(i, j)` placed on the ray that measured it).
    pub scan: Scan,
    /// Axis frame: reconstructions of `scan` are in it; [`ScanFrame::to_world`] maps back.
    pub frame: ScanFrame,
    /// The exact first-hit radii before any noise (NaN where the ray missed), row-major.
    pub clean: Vec<f64>,
    /// Counts.
    pub stats: ScanStats,
}

/// A mesh indexed for ray casting about one axis. Build once, scan many times.
pub struct Scanner {
    axis: Axis,
    frame: ScanFrame,
    tri: TriMesh,
    z_extent: (f64, f64),
    r_max: f64,
}

impl Scanner {
    /// Indexes the mesh (triangulated; polygons fan from their first vertex) in the axis frame.
    pub fn new(mesh: &PolyMesh, axis: &Axis) -> Result<Scanner, ScannerError> {
        let frame = ScanFrame::new(axis).ok_or(ScannerError::BadAxis { point: axis.point, direction: axis.direction })?;
        if let Some((index, &point)) = mesh.positions.iter().enumerate().find(|(_, p)| p.iter().any(|x| !x.is_finite())) {
            return Err(ScannerError::NonFiniteVertex { index, point });
        }
        if let Some(index) = mesh.faces.max_index().filter(|&v| v as usize >= mesh.positions.len()) {
            return Err(ScannerError::BadIndex { index, vertices: mesh.positions.len() });
        }
        let indices = triangles(mesh);
        if indices.is_empty() {
            return Err(ScannerError::EmptyMesh);
        }
        let local: Vec<[f64; 3]> = mesh.positions.iter().map(|&p| frame.to_local(p)).collect();
        // Extent of the referenced vertices only: stray unused vertices must not move the range.
        let (mut z_lo, mut z_hi, mut r_max) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
        for &v in indices.iter().flatten() {
            let p = local[v as usize];
            z_lo = z_lo.min(p[2]);
            z_hi = z_hi.max(p[2]);
            r_max = r_max.max(p[0].hypot(p[1]));
        }
        if r_max <= 0.0 {
            return Err(ScannerError::OnAxis);
        }
        let verts = local.iter().map(|p| Vector::new(p[0], p[1], p[2])).collect();
        let tri = TriMesh::new(verts, indices).map_err(|e| ScannerError::Index(e.to_string()))?;
        Ok(Scanner { axis: *axis, frame, tri, z_extent: (z_lo, z_hi), r_max })
    }
    /// The axis frame.
    pub fn frame(&self) -> &ScanFrame {
        &self.frame
    }
    /// The mesh's extent `(min, max)` along the axis, in the axis frame.
    pub fn z_extent(&self) -> (f64, f64) {
        self.z_extent
    }
    /// The largest distance of a mesh vertex from the axis.
    pub fn max_radius(&self) -> f64 {
        self.r_max
    }
    /// Distance from a world point to the nearest point of the mesh's surface (for
    /// Hausdorff measures of reconstructions against the original).
    pub fn distance_to_surface(&self, world: [f64; 3]) -> f64 {
        let p = self.frame.to_local(world);
        let q = Vector::new(p[0], p[1], p[2]);
        (self.tri.project_local_point(q, false).point - q).length()
    }
    /// First-hit distance from `origin` along unit `dir` within `max_t`, if any: parry's BVH
    /// finds the candidates, [`ray_triangle`] tests them (parry's own triangle test can let a
    /// ray through an edge shared by two triangles slip between both).
    fn first_hit(&self, origin: [f64; 3], dir: [f64; 3], max_t: f64) -> Option<f64> {
        let ray = Ray::new(Vector::new(origin[0], origin[1], origin[2]), Vector::new(dir[0], dir[1], dir[2]));
        let (v, ix) = (self.tri.vertices(), self.tri.indices());
        let at = |k: u32| {
            let p = v[k as usize];
            [p.x, p.y, p.z]
        };
        self.tri
            .bvh()
            .cast_ray(&ray, max_t, |prim, best| {
                let [a, b, c] = ix[prim as usize].map(at);
                ray_triangle(origin, dir, a, b, c).filter(|&t| t <= best)
            })
            .map(|(_, t)| t)
    }

    /// Scans the mesh. `opts.axis` must be the axis the scanner was built for.
    pub fn scan(&self, opts: &ScanOptions) -> Result<VirtualScan, ScannerError> {
        if opts.axis != self.axis {
            return Err(ScannerError::AxisMismatch { given: opts.axis, built: self.axis });
        }
        let (rows, cols) = (opts.rows, opts.cols);
        if rows < 2 || cols < 4 {
            return Err(ScannerError::TooSmall { rows, cols });
        }
        check_noise(&opts.noise)?;
        let (a, b) = opts.z_range.unwrap_or(self.z_extent);
        if !(a.is_finite() && b.is_finite() && a < b) {
            return Err(ScannerError::BadZRange { a, b });
        }
        if !opts.theta0_deg.is_finite() {
            return Err(ScanError::NonFinite { name: "theta0", value: opts.theta0_deg }.into());
        }
        let z_step = (b - a) / rows as f64;
        let meta = ScanMeta {
            theta_step_deg: Some(360.0 / cols as f64),
            theta0_deg: opts.theta0_deg,
            z_step,
            z0: a + 0.5 * z_step,
            closure: ClosureSpec::Full,
            units: opts.units.clone(),
            mode: Some(opts.mode),
            ..ScanMeta::default()
        };
        // The very placement the reconstruction will use, so rays and vertices coincide.
        let grid = GridSpec::new(rows, cols, Closure::FullTurn, Sampling::Sequential).map_err(ScanError::from)?;
        let placement = Placement { grid, theta_step_deg: 360.0 / cols as f64, theta0_deg: meta.theta0_deg, z_step, z0: meta.z0 };
        let cyl = CylFrame::new(&placement);
        // Object-mode rays start on a cylinder safely outside the mesh.
        let r_out = self.r_max * 1.01 + f64::EPSILON * self.r_max.max(1.0);
        let mut clean = vec![f64::NAN; rows * cols];
        clean.par_chunks_mut(cols).enumerate().for_each(|(i, row)| {
            for (j, r) in row.iter_mut().enumerate() {
                let [c, s, z] = cyl.point(i, j, 1.0);
                *r = match opts.mode {
                    Mode::Object => self.first_hit([r_out * c, r_out * s, z], [-c, -s, 0.0], r_out).map(|t| r_out - t),
                    Mode::Scene => self.first_hit([0.0, 0.0, z], [c, s, 0.0], r_out),
                }
                .unwrap_or(f64::NAN);
            }
        });
        let hits = clean.iter().filter(|r| r.is_finite() && **r > 0.0).count();
        let (radii, spikes, dropouts) = apply_noise(&clean, rows, cols, &opts.noise);
        let stats = ScanStats { hits, misses: rows * cols - hits, spikes, dropouts };
        let scan = Scan::new(rows, cols, radii, meta)?;
        Ok(VirtualScan { scan, frame: self.frame, clean, stats })
    }
}

/// Scans `mesh` with `opts` (builds a [`Scanner`] for `opts.axis`, then scans).
pub fn scan_mesh(mesh: &PolyMesh, opts: &ScanOptions) -> Result<VirtualScan, ScannerError> {
    Scanner::new(mesh, &opts.axis)?.scan(opts)
}

fn check_noise(n: &NoiseOptions) -> Result<(), ScannerError> {
    let bad = |name, value, range| Err(ScannerError::BadNoise { name, value, range });
    if !(n.sigma.is_finite() && n.sigma >= 0.0) {
        return bad("sigma", n.sigma, "finite, >= 0");
    }
    for (name, p) in [("spike probability", n.spike_prob), ("dropout probability", n.dropout_prob)] {
        if !(0.0..=1.0).contains(&p) {
            return bad(name, p, "0 to 1");
        }
    }
    if !(n.spike_scale.is_finite() && n.spike_scale >= 0.0) {
        return bad("spike scale", n.spike_scale, "finite, >= 0");
    }
    Ok(())
}

/// Barycentric slack of [`ray_triangle`]: rounding of the barycentrics is ~1e-16 relative, so
/// 1e-9 closes every crack along shared edges and vertices with wide margin, while widening a
/// silhouette by at most 1e-9 of a triangle's size.
const BARY_TOL: f64 = 1e-9;

/// Möller–Trumbore ray/triangle intersection with [`BARY_TOL`] slack: the distance `t >= 0`
/// along unit `dir`, or `None` (also for rays in the triangle's plane, which its neighbours
/// catch).
fn ray_triangle(o: [f64; 3], dir: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> Option<f64> {
    let (e1, e2) = (sub(b, a), sub(c, a));
    let p = cross(dir, e2);
    let det = dot(e1, p);
    if det.abs() <= 1e-14 * norm(e1) * norm(e2) || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let s = sub(o, a);
    let u = dot(s, p) * inv;
    if !(-BARY_TOL..=1.0 + BARY_TOL).contains(&u) {
        return None;
    }
    let q = cross(s, e1);
    let v = dot(dir, q) * inv;
    if v < -BARY_TOL || u + v > 1.0 + BARY_TOL {
        return None;
    }
    let t = dot(e2, q) * inv;
    (t >= 0.0).then_some(t)
}

/// SplitMix64 (Steele, Lea & Flood 2014) used as a counter-based generator: draw `n` of a
/// seed is the `n`-th output of the SplitMix64 stream started at `seed`. Each sample owns
/// draws `8k .. 8k+8`, so results do not depend on evaluation order or thread count. Its
/// output is fixed by this code, not by a crate version.
pub fn splitmix64(seed: u64, n: u64) -> u64 {
    let mut z = seed.wrapping_add(n.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform in `(0, 1]` from the top 53 bits.
fn unit(x: u64) -> f64 {
    ((x >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Standard normal by Box–Muller from two uniforms. (`ln`, `cos` come from the platform's
/// libm, which may differ across platforms in the last bit.)
fn gauss(u1: f64, u2: f64) -> f64 {
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Blur, noise, spikes, dropouts (see [`NoiseOptions`]); returns radii, spikes, dropouts.
fn apply_noise(clean: &[f64], rows: usize, cols: usize, n: &NoiseOptions) -> (Vec<f64>, usize, usize) {
    let hit = |r: f64| r.is_finite() && r > 0.0;
    let mut r = clean.to_vec();
    if n.blur_rows > 1 {
        let (lo, hi) = ((n.blur_rows - 1) / 2, n.blur_rows / 2);
        r.par_chunks_mut(cols).enumerate().for_each(|(i, row)| {
            for (j, v) in row.iter_mut().enumerate() {
                if !hit(*v) {
                    continue;
                }
                let window = i.saturating_sub(lo)..=(i + hi).min(rows - 1);
                let (sum, count) = window.map(|ii| clean[ii * cols + j]).filter(|&x| hit(x)).fold((0.0, 0usize), |(s, c), x| (s + x, c + 1));
                *v = sum / count as f64;
            }
        });
    }
    let noisy = n.sigma > 0.0 || n.spike_prob > 0.0 || n.dropout_prob > 0.0;
    if !noisy {
        return (r, 0, 0);
    }
    let seed = n.seed;
    let flags: Vec<(bool, bool)> = r
        .par_iter_mut()
        .enumerate()
        .map(|(k, v)| {
            let d = |m: u64| splitmix64(seed, 8 * k as u64 + m);
            let mut spike = false;
            if hit(*v) {
                if n.sigma > 0.0 {
                    *v += n.sigma * gauss(unit(d(0)), unit(d(1)));
                }
                if unit(d(2)) <= n.spike_prob && n.spike_prob > 0.0 {
                    let sign = if d(3) & 1 == 0 { 1.0 } else { -1.0 };
                    *v *= 1.0 + sign * n.spike_scale;
                    spike = true;
                }
            }
            let drop = n.dropout_prob > 0.0 && unit(d(4)) <= n.dropout_prob;
            if drop {
                *v = f64::NAN;
            }
            (spike, drop)
        })
        .collect();
    let spikes = flags.iter().filter(|f| f.0).count();
    let dropouts = flags.iter().filter(|f| f.1).count();
    (r, spikes, dropouts)
}

/// The mesh's triangles as [`PolyMesh::triangulated`] makes them (faces without a tag count
/// as [`FaceTag::Unknown`] and fan from their first vertex); none when an index is out of range.
fn triangles(mesh: &PolyMesh) -> Vec<[u32; 3]> {
    if mesh.faces.max_index().is_some_and(|v| v as usize >= mesh.positions.len()) {
        return Vec::new();
    }
    let tagged;
    let m = if mesh.tags.len() == mesh.faces.len() {
        mesh
    } else {
        tagged = PolyMesh { tags: vec![FaceTag::Unknown; mesh.faces.len()], ..mesh.clone() };
        &tagged
    };
    m.triangulated().faces.iter().filter(|f| f.len() == 3).map(|f| [f[0], f[1], f[2]]).collect()
}


#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_round_trips_and_is_right_handed() {
        for d in [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [1.0, -2.0, 0.5]] {
            let f = ScanFrame::new(&Axis { point: [1.0, 2.0, 3.0], direction: d }).unwrap();
            let [e1, e2, e3] = f.basis;
            let c = cross(e1, e2);
            assert!((0..3).all(|k| (c[k] - e3[k]).abs() < 1e-12));
            let p = [0.3, -7.0, 2.5];
            let q = f.to_world(f.to_local(p));
            assert!((0..3).all(|k| (p[k] - q[k]).abs() < 1e-12));
        }
        assert!(ScanFrame::new(&Axis { point: [0.0; 3], direction: [0.0; 3] }).is_none());
    }

    #[test]
    fn uniforms_are_in_range_and_splitmix_is_stable() {
        // First output of SplitMix64 seeded with 0 (reference value of the published generator).
        assert_eq!(splitmix64(0, 0), 0xE220_A839_7B1D_CDAF);
        assert!(unit(0) > 0.0 && unit(u64::MAX) <= 1.0);
    }
}
