//! Comparing two models.
//!
//! Two scans on one grid (same shape and placement) differ sample by sample along the same
//! rays: the radial difference `r_B − r_A` is exact and needs no search, which the organized
//! form makes free. Anything else (scans on other grids, meshes) is compared by closest-point
//! distances: from every vertex of one model to the nearest point of the other's triangles,
//! through parry3d's BVH, in both directions. The larger of the two maxima is the Hausdorff
//! distance of the vertex sets to the surfaces (the surface-to-surface Hausdorff distance can
//! exceed it inside faces by up to the faces' size).

use crate::mesh::PolyMesh;
use crate::scan::{SampleStatus, Scan, ScanError};
use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::TriMesh;
use rayon::prelude::*;
use serde::Serialize;

/// Errors of a comparison.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompareError {
    /// The scans have different shapes: no per-sample difference exists.
    #[error("the scans are {a_rows}×{a_cols} and {b_rows}×{b_cols} samples: a per-sample difference needs one grid (compare them by closest points instead)")]
    Shape {
        /// Rows of A.
        a_rows: usize,
        /// Columns of A.
        a_cols: usize,
        /// Rows of B.
        b_rows: usize,
        /// Columns of B.
        b_cols: usize,
    },
    /// The scans have one shape but place their samples differently.
    #[error("the scans place their samples differently ({what}: {a} and {b}): a per-sample difference needs one grid (compare them by closest points instead)")]
    Placement {
        /// The placement value that differs.
        what: &'static str,
        /// A's value.
        a: f64,
        /// B's value.
        b: f64,
    },
    /// A scan's placement is unusable.
    #[error(transparent)]
    Scan(#[from] ScanError),
    /// No sample is measured in both scans.
    #[error("no sample is usable in both scans (every one is void in A or B)")]
    NothingCompared,
    /// A mesh without triangles.
    #[error("model {which} has no faces to measure distances to")]
    EmptyMesh {
        /// "A" or "B".
        which: &'static str,
    },
    /// The BVH could not be built (an internal error for a mesh that passed the readers).
    #[error("model {which}: the closest-point structure could not be built: {message}")]
    Bvh {
        /// "A" or "B".
        which: &'static str,
        /// parry3d's message.
        message: String,
    },
}

/// Options of a comparison.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompareOptions {
    /// Two placements are one grid when their angle steps, first angles, height steps and
    /// first heights agree to this fraction of the step (the same files read twice agree
    /// exactly; a sidecar rounded to 12 digits agrees to 1e-12). Default 1e-9.
    pub grid_tolerance: f64,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions { grid_tolerance: 1e-9 }
    }
}

/// Summary figures of a set of differences or distances.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Stats {
    /// Values counted.
    pub count: usize,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Mean.
    pub mean: f64,
    /// Root mean square.
    pub rms: f64,
    /// Largest magnitude.
    pub max_abs: f64,
}

impl Stats {
    /// The figures of the finite values of `v` (zeros when there are none).
    pub fn of(v: &[f64]) -> Stats {
        let (mut n, mut min, mut max, mut sum, mut sq) = (0usize, f64::INFINITY, f64::NEG_INFINITY, 0.0, 0.0);
        for &x in v.iter().filter(|x| x.is_finite()) {
            n += 1;
            min = min.min(x);
            max = max.max(x);
            sum += x;
            sq += x * x;
        }
        if n == 0 {
            return Stats::default();
        }
        Stats { count: n, min, max, mean: sum / n as f64, rms: (sq / n as f64).sqrt(), max_abs: min.abs().max(max.abs()) }
    }
}

/// A per-sample comparison of two scans on one grid.
#[derive(Clone, Debug, PartialEq)]
pub struct GridComparison {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// `r_B − r_A` per sample (row-major), NaN where either sample is void.
    pub diff: Vec<f64>,
    /// Figures over the samples compared.
    pub stats: Stats,
    /// `(row, column)` of the largest `|r_B − r_A|` (the first such sample), if any differs.
    pub at: Option<(usize, usize)>,
    /// Samples whose radii differ at all.
    pub nonzero: usize,
    /// Samples left out because they are void in A or B.
    pub excluded: usize,
}

/// Whether `a` and `b` are on one grid (shape and placement), as [`compare_on_grid`] needs.
pub fn same_grid(a: &Scan, b: &Scan, opts: &CompareOptions) -> Result<(), CompareError> {
    if a.rows() != b.rows() || a.cols() != b.cols() {
        return Err(CompareError::Shape { a_rows: a.rows(), a_cols: a.cols(), b_rows: b.rows(), b_cols: b.cols() });
    }
    let (pa, pb) = (a.placement()?, b.placement()?);
    let tol_t = opts.grid_tolerance * pa.theta_step_deg;
    let tol_z = opts.grid_tolerance * pa.z_step;
    let checks = [
        ("angle step (degrees)", pa.theta_step_deg, pb.theta_step_deg, tol_t),
        ("angle of column 0 (degrees)", pa.theta0_deg, pb.theta0_deg, tol_t),
        ("height step", pa.z_step, pb.z_step, tol_z),
        ("height of row 0", pa.z0, pb.z0, tol_z),
    ];
    for (what, x, y, tol) in checks {
        if (x - y).abs() > tol {
            return Err(CompareError::Placement { what, a: x, b: y });
        }
    }
    if pa.grid != pb.grid {
        return Err(CompareError::Placement { what: "closure or sampling (0 full/sequential, 1 sector/interlaced)", a: f64::from(u8::from(pa.grid.closure() != crate::grid::Closure::FullTurn)), b: f64::from(u8::from(pb.grid.closure() != crate::grid::Closure::FullTurn)) });
    }
    Ok(())
}

/// The exact per-sample radial difference `r_B − r_A` of two scans on one grid; samples void
/// in either scan are left out (NaN) and counted. Filled and replaced samples are compared:
/// their radii are what a reconstruction uses.
pub fn compare_on_grid(a: &Scan, b: &Scan, opts: &CompareOptions) -> Result<GridComparison, CompareError> {
    same_grid(a, b, opts)?;
    let (sa, sb) = (a.status(), b.status());
    let diff: Vec<f64> = (0..a.radii().len())
        .map(|k| if sa[k] == SampleStatus::Void || sb[k] == SampleStatus::Void { f64::NAN } else { b.radii()[k] - a.radii()[k] })
        .collect();
    let stats = Stats::of(&diff);
    if stats.count == 0 {
        return Err(CompareError::NothingCompared);
    }
    let excluded = diff.iter().filter(|x| x.is_nan()).count();
    let nonzero = diff.iter().filter(|&&x| x.is_finite() && x != 0.0).count();
    let at = (stats.max_abs > 0.0).then(|| diff.iter().position(|&x| x.abs() == stats.max_abs)).flatten().map(|k| (k / a.cols(), k % a.cols()));
    Ok(GridComparison { rows: a.rows(), cols: a.cols(), diff, stats, at, nonzero, excluded })
}

/// Closest-point distances from one model's vertices to the other's surface.
#[derive(Clone, Debug, PartialEq)]
pub struct Direction {
    /// Per vertex of the source model: distance to the nearest point of the target's
    /// triangles; NaN for vertices no face uses.
    pub distances: Vec<f64>,
    /// The nearest points (the vertex itself where the distance is NaN).
    pub closest: Vec<[f64; 3]>,
    /// Figures over the vertices used.
    pub stats: Stats,
    /// The vertex farthest from the target, if any.
    pub at_vertex: Option<usize>,
}

/// A closest-point comparison, both directions.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshComparison {
    /// From A's vertices to B's surface.
    pub a_to_b: Direction,
    /// From B's vertices to A's surface.
    pub b_to_a: Direction,
    /// The larger of the two maxima (the vertex-sampled Hausdorff distance).
    pub hausdorff: f64,
}

fn bvh(m: &PolyMesh, which: &'static str) -> Result<TriMesh, CompareError> {
    let t = m.triangulated();
    let idx: Vec<[u32; 3]> = t.faces.iter().filter(|f| f.len() == 3).map(|f| [f[0], f[1], f[2]]).collect();
    if idx.is_empty() {
        return Err(CompareError::EmptyMesh { which });
    }
    let verts = m.positions.iter().map(|p| Vector::new(p[0], p[1], p[2])).collect();
    TriMesh::new(verts, idx).map_err(|e| CompareError::Bvh { which, message: e.to_string() })
}

fn direction(src: &PolyMesh, target: &TriMesh) -> Direction {
    let mut used = vec![false; src.positions.len()];
    for f in src.faces.iter() {
        for &v in f {
            if let Some(u) = used.get_mut(v as usize) {
                *u = true;
            }
        }
    }
    let (distances, closest): (Vec<f64>, Vec<[f64; 3]>) = src
        .positions
        .par_iter()
        .zip(used.par_iter())
        .map(|(p, &u)| {
            if !u || !p.iter().all(|x| x.is_finite()) {
                return (f64::NAN, *p);
            }
            let q = Vector::new(p[0], p[1], p[2]);
            let c = target.project_local_point(q, false).point;
            ((c - q).length(), [c.x, c.y, c.z])
        })
        .unzip();
    let stats = Stats::of(&distances);
    let at_vertex = (stats.count > 0).then(|| distances.iter().position(|&d| d == stats.max)).flatten();
    Direction { distances, closest, stats, at_vertex }
}

/// Closest-point distances between two meshes in both directions (polygons are measured as
/// their triangulation, [`PolyMesh::triangulated`]).
pub fn compare_meshes(a: &PolyMesh, b: &PolyMesh) -> Result<MeshComparison, CompareError> {
    let (ta, tb) = (bvh(a, "A")?, bvh(b, "B")?);
    let a_to_b = direction(a, &tb);
    let b_to_a = direction(b, &ta);
    let hausdorff = a_to_b.stats.max.max(b_to_a.stats.max);
    Ok(MeshComparison { a_to_b, b_to_a, hausdorff })
}
