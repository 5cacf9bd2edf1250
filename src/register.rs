//! Pose refinement: scans whose axis poses are approximate (a turntable re-mounted by hand)
//! brought into register by robust point-to-plane ICP on the surfaces they share.
//!
//! This module owns the observed surfaces and the pose arithmetic; it sits with geometry (it
//! maps samples to points and moves frames) and never touches a scan's radii or its topology:
//! only the rigid [`ScanFrame`] of each view changes. Each view's *observed surface* is made
//! of the samples that hit (no void, no filled or replaced sample) and of the grid cells whose
//! four corners hit, so an inpainted guess or a miss never pulls a pose.
//!
//! Free views are first placed one at a time against the views already placed (the fixed
//! ones first), then refined jointly, each in turn against all the others as they stand
//! (Gauss–Seidel). In a step, each of a view's sample points (a deterministic subsample) is paired with the
//! closest point of the nearest other observed surface (parry's BVH), a pair counts only when
//! its offset runs along that surface's normal (so a point beyond the edge of what the other
//! view saw is not pulled onto that edge), and the 6-parameter linearised motion is solved with
//! Tukey biweights on the point-to-plane residuals, scaled by their median absolute deviation:
//! spikes and the parts only one view sees fall out. Directions the data cannot fix (a body
//! of revolution turned about its own axis) are left alone and counted, not guessed.

use crate::geometry::{CylFrame, ScanFrame};
use crate::mesh::PolyMesh;
use crate::scan::{SampleStatus, Scan, ScanError};
use crate::vec3::{cross, dot, norm, sub};
use nalgebra::{Matrix6, Vector6};
use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQueryWithLocation;
use parry3d_f64::shape::TriMesh;
use rayon::prelude::*;

/// Errors of pose refinement.
#[derive(Debug, thiserror::Error)]
pub enum RegisterError {
    /// Fewer than two views, or no view held fixed.
    #[error("pose refinement needs at least two views with one held fixed (views {views}, fixed {fixed})")]
    Views { views: usize, fixed: usize },
    /// `fixed` does not have one flag per view.
    #[error("{flags} fixed flags for {views} views")]
    Flags { flags: usize, views: usize },
    /// A view has too few hit samples or cells to pair.
    #[error("view {view}: {points} points and {triangles} triangles observed; at least 3 cells that hit are needed")]
    TooSmall { view: usize, points: usize, triangles: usize },
    /// A free view found too few pairs on the other surfaces: they do not overlap within the
    /// search distance.
    #[error("view {view}: {pairs} point pairs within {max_distance} of the other views (at least {min_pairs} needed): the surfaces do not overlap, or the poses are further off than --max-distance")]
    NoOverlap { view: usize, pairs: usize, min_pairs: usize, max_distance: f64 },
    /// An option is out of range.
    #[error("{what} must be {need} (got {value})")]
    BadOption { what: &'static str, need: &'static str, value: f64 },
    /// The scan's geometry could not be placed.
    #[error(transparent)]
    Scan(#[from] ScanError),
    /// A mesh given as a surface could not be indexed.
    #[error("surface of view {view}: {message}")]
    Index { view: usize, message: String },
}

/// Options of [`refine`].
#[derive(Clone, Debug, PartialEq)]
pub struct RegisterOptions {
    /// Source points per view, a deterministic subsample of its hits. Default 6000.
    pub max_points: usize,
    /// Iterations of each view's placing fit, and joint passes (each moves every free view
    /// once). Default 60.
    pub max_iterations: usize,
    /// Farthest a pair may be apart at the start, in model units. `None` (default): 10 % of
    /// the diagonal of all the views' points; poses further off than this do not pair.
    pub max_distance: Option<f64>,
    /// Smallest search distance as the fit tightens, in model units. `None` (default): 0.2 %
    /// of the diagonal, about a sample spacing on a few-hundred-column scan.
    pub min_distance: Option<f64>,
    /// Tukey biweight cut-off in robust standard deviations (1.4826·MAD). Default 4.685.
    pub tukey: f64,
    /// A pair counts when `|offset · normal| ≥ alignment · |offset|`. Default 0.9.
    pub alignment: f64,
    /// Fewest pairs a free view needs. Default 50.
    pub min_pairs: usize,
    /// Convergence: every view's last step turned less than this (degrees). Default 1e-4
    /// (a third of an arc-second; pairs that change between steps keep the fit jittering
    /// about that much).
    pub tolerance_deg: f64,
    /// Convergence: and moved less than this (model units). `None` (default): 1e-6 of the
    /// diagonal.
    pub tolerance: Option<f64>,
    /// A motion direction is left alone when its eigenvalue is below this fraction of the
    /// largest (rotations scaled by the view's radius of gyration). Default 1e-6: only what the
    /// data cannot fix at all (a cylinder slid along its axis). Weak directions are fitted and
    /// reported ([`ViewFit::conditioning`]): measured, the knot's and the mug's weakest are
    /// 0.5–15 % of the strongest (the mug's handle alone fixes its turn), a faceted torus
    /// turned about its own axis 0.1 %.
    pub degenerate: f64,
}

impl Default for RegisterOptions {
    fn default() -> Self {
        RegisterOptions {
            max_points: 6000,
            max_iterations: 60,
            max_distance: None,
            min_distance: None,
            tukey: 4.685,
            alignment: 0.9,
            min_pairs: 50,
            tolerance_deg: 1e-4,
            tolerance: None,
            degenerate: 1e-6,
        }
    }
}

/// A view's observed surface in its own local frame, and its pose.
#[derive(Clone, Debug)]
pub struct Surface {
    /// The pose: local → world.
    pub frame: ScanFrame,
    /// Points (local), every hit sample.
    pub points: Vec<[f64; 3]>,
    /// Observed triangles over `points`.
    pub triangles: Vec<[u32; 3]>,
}

impl Surface {
    /// The observed surface of a scan placed by `frame`: samples that are
    /// [`SampleStatus::Valid`] with a finite positive radius, and not marked in `misses` (one
    /// flag per sample, as [`crate::Misses::Empty`] takes it); cells whose corners all count.
    pub fn of_scan(scan: &Scan, frame: ScanFrame, misses: Option<&[bool]>) -> Result<Surface, ScanError> {
        let placement = scan.placement()?;
        let cyl = CylFrame::new(&placement);
        let grid = placement.grid;
        let (radii, status) = (scan.radii(), scan.status());
        let hit = |k: usize| status[k] == SampleStatus::Valid && radii[k].is_finite() && radii[k] > 0.0 && !misses.is_some_and(|m| m.get(k).copied().unwrap_or(false));
        let cols = scan.cols();
        let mut index = vec![u32::MAX; radii.len()];
        let mut points = Vec::new();
        for k in 0..radii.len() {
            if hit(k) {
                index[k] = points.len() as u32;
                points.push(cyl.point(k / cols, k % cols, radii[k]));
            }
        }
        let mut triangles = Vec::new();
        for c in grid.cell_iter() {
            let v = grid.cell_corners(c).map(|v| index[v.0 as usize]);
            if v.iter().all(|&x| x != u32::MAX) {
                triangles.push([v[0], v[1], v[2]]);
                triangles.push([v[0], v[2], v[3]]);
            }
        }
        Ok(Surface { frame, points, triangles })
    }
    /// A mesh's surface as it stands, in world coordinates (identity frame): every triangle
    /// (polygons fan from their first vertex).
    pub fn of_mesh(mesh: &PolyMesh) -> Surface {
        Surface { frame: ScanFrame::IDENTITY, points: mesh.positions.clone(), triangles: fan(mesh).0 }
    }
}

/// The mesh's polygons fanned from their first vertex, with the face of each triangle.
fn fan(mesh: &PolyMesh) -> (Vec<[u32; 3]>, Vec<usize>) {
    let (mut tris, mut face_of) = (Vec::new(), Vec::new());
    for (k, f) in mesh.faces.iter().enumerate() {
        for i in 1..f.len().saturating_sub(1) {
            tris.push([f[0], f[i], f[i + 1]]);
            face_of.push(k);
        }
    }
    (tris, face_of)
}

/// What refinement did to one view.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ViewFit {
    /// Held fixed.
    pub fixed: bool,
    /// Angle of the rotation applied to the pose, degrees.
    pub rotation_deg: f64,
    /// Displacement of the frame's origin (world).
    pub translation: [f64; 3],
    /// RMS point-to-plane residual of its pairs before refinement (model units; for a fixed
    /// view, against the other views as they were given).
    pub rms_before: f64,
    /// The same after.
    pub rms_after: f64,
    /// Pairs found with the refined poses.
    pub pairs: usize,
    /// Of those, pairs with a non-zero Tukey weight.
    pub inliers: usize,
    /// Motion directions the data could not fix, left alone (0 for a well-shaped overlap).
    pub unconstrained: usize,
    /// The weakest fitted direction's eigenvalue over the strongest, in the last step (`None`
    /// for a fixed view): near 0, the pose along that direction rests on little (a body
    /// nearly of revolution turned about its axis).
    pub conditioning: Option<f64>,
}

/// The outcome of [`refine`].
#[derive(Clone, Debug)]
pub struct Registration {
    /// The refined poses, one per view (fixed views unchanged).
    pub frames: Vec<ScanFrame>,
    /// One per view.
    pub fits: Vec<ViewFit>,
    /// Iterations run: the longest placing fit plus the joint passes.
    pub iterations: usize,
    /// Whether the last joint pass's steps were all within the tolerances.
    pub converged: bool,
}

/// One indexed surface: the BVH and the triangles' unit normals (local).
struct Indexed {
    tri: TriMesh,
    normals: Vec<[f64; 3]>,
}

/// A pair: world point, world closest point, world unit normal.
type Pair = ([f64; 3], [f64; 3], [f64; 3]);

/// A local vector in world coordinates: `Σ v_k e_k` over the frame's basis.
fn rotate(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| m[0][i] * v[0] + m[1][i] * v[1] + m[2][i] * v[2])
}

/// Rodrigues: the rotation by `|w|` about `w`, applied to `v`.
fn rodrigues(w: [f64; 3], v: [f64; 3]) -> [f64; 3] {
    let th = norm(w);
    if th == 0.0 {
        return v;
    }
    let k = w.map(|x| x / th);
    let (s, c) = th.sin_cos();
    let kxv = cross(k, v);
    let kv = dot(k, v);
    [0, 1, 2].map(|i| v[i] * c + kxv[i] * s + k[i] * kv * (1.0 - c))
}

/// The angle (degrees) of the rotation between two orthonormal bases.
pub fn rotation_between_deg(a: &ScanFrame, b: &ScanFrame) -> f64 {
    // trace(Bᵀ A) = Σ_k e_k(a) · e_k(b) = 1 + 2 cos θ.
    let tr: f64 = (0..3).map(|k| dot(a.basis[k], b.basis[k])).sum();
    ((tr - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Refines the poses of the free views (`fixed[k] == false`) so that every view's observed
/// surface lies on the others'. At least one view must be fixed: it sets the world frame.
pub fn refine(views: &[Surface], fixed: &[bool], opts: &RegisterOptions) -> Result<Registration, RegisterError> {
    let nfixed = fixed.iter().filter(|&&f| f).count();
    if fixed.len() != views.len() {
        return Err(RegisterError::Flags { flags: fixed.len(), views: views.len() });
    }
    if views.len() < 2 || nfixed == 0 {
        return Err(RegisterError::Views { views: views.len(), fixed: nfixed });
    }
    for (what, need, v, ok) in [
        ("tukey", "finite and > 0", opts.tukey, opts.tukey.is_finite() && opts.tukey > 0.0),
        ("alignment", "in [0, 1]", opts.alignment, (0.0..=1.0).contains(&opts.alignment)),
        ("tolerance_deg", "finite and >= 0", opts.tolerance_deg, opts.tolerance_deg.is_finite() && opts.tolerance_deg >= 0.0),
        ("degenerate", "in [0, 1)", opts.degenerate, (0.0..1.0).contains(&opts.degenerate)),
    ] {
        if !ok {
            return Err(RegisterError::BadOption { what, need, value: v });
        }
    }
    let mut indexed = Vec::with_capacity(views.len());
    for (view, s) in views.iter().enumerate() {
        if s.points.len() < 3 || s.triangles.len() < 3 {
            return Err(RegisterError::TooSmall { view, points: s.points.len(), triangles: s.triangles.len() });
        }
        let verts = s.points.iter().map(|p| Vector::new(p[0], p[1], p[2])).collect();
        let tri = TriMesh::new(verts, s.triangles.clone()).map_err(|e| RegisterError::Index { view, message: e.to_string() })?;
        let normals = s
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|k| s.points[k as usize]);
                let n = cross(sub(b, a), sub(c, a));
                let l = norm(n);
                if l > 0.0 { n.map(|x| x / l) } else { [0.0; 3] }
            })
            .collect();
        indexed.push(Indexed { tri, normals });
    }
    // The scale: the diagonal of every view's points, in world coordinates as given.
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for s in views {
        for &p in &s.points {
            let w = s.frame.to_world(p);
            for k in 0..3 {
                lo[k] = lo[k].min(w[k]);
                hi[k] = hi[k].max(w[k]);
            }
        }
    }
    let diag = norm(sub(hi, lo));
    let positive = |what: &'static str, v: Option<f64>, default: f64| -> Result<f64, RegisterError> {
        match v {
            None => Ok(default),
            Some(x) if x.is_finite() && x > 0.0 => Ok(x),
            Some(x) => Err(RegisterError::BadOption { what, need: "finite and > 0", value: x }),
        }
    };
    let max_distance = positive("max_distance", opts.max_distance, 0.1 * diag)?;
    let min_distance = positive("min_distance", opts.min_distance, 2e-3 * diag)?.min(max_distance);
    let tolerance = positive("tolerance", opts.tolerance, 1e-6 * diag)?;
    // Source points: a deterministic, evenly spread subsample of each view's hits.
    let sources: Vec<Vec<[f64; 3]>> = views
        .iter()
        .map(|s| {
            let n = s.points.len();
            let m = opts.max_points.max(1).min(n);
            (0..m).map(|k| s.points[k * n / m]).collect()
        })
        .collect();
    let mut frames: Vec<ScanFrame> = views.iter().map(|s| s.frame).collect();
    let mut gates = vec![max_distance; views.len()];
    // Pairs of view `v` with the others as `frames` stand.
    let pairs_of = |v: usize, frames: &[ScanFrame], targets: &[bool], gate: f64| -> Vec<Pair> {
        let f = frames[v];
        sources[v]
            .par_iter()
            .filter_map(|&p| {
                let w = f.to_world(p);
                let mut best: Option<(f64, Pair)> = None;
                for (t, ix) in indexed.iter().enumerate() {
                    if t == v || !targets[t] {
                        continue;
                    }
                    let ft = &frames[t];
                    let q = ft.to_local(w);
                    let lim = best.map_or(gate, |b| b.0);
                    let Some((proj, (tid, _))) = ix.tri.project_local_point_and_get_location_with_max_dist(Vector::new(q[0], q[1], q[2]), false, lim) else {
                        continue;
                    };
                    let c = [proj.point.x, proj.point.y, proj.point.z];
                    let d = norm(sub(c, q));
                    let n = ix.normals[tid as usize];
                    if n == [0.0; 3] || d > lim {
                        continue;
                    }
                    if d > 0.0 && dot(sub(c, q), n).abs() < opts.alignment * d {
                        continue;
                    }
                    best = Some((d, (w, ft.to_world(c), rotate(&ft.basis, n))));
                }
                best.map(|b| b.1)
            })
            .collect()
    };
    let floor = 1e-12 * diag;
    // Robust scale and Tukey weights of a view's pairs.
    let weigh = |pairs: &[Pair]| -> (Vec<f64>, f64) {
        let e: Vec<f64> = pairs.iter().map(|(w, c, n)| dot(sub(*w, *c), *n)).collect();
        let mut a: Vec<f64> = e.iter().map(|x| x.abs()).collect();
        a.sort_by(f64::total_cmp);
        let sigma = (1.4826 * a.get(a.len() / 2).copied().unwrap_or(0.0)).max(floor);
        let cut = opts.tukey * sigma;
        let w = e.iter().map(|x| if x.abs() < cut { (1.0 - (x / cut).powi(2)).powi(2) } else { 0.0 }).collect();
        (w, sigma)
    };
    let rms = |pairs: &[Pair], w: &[f64]| -> f64 {
        let (mut s, mut n) = (0.0, 0usize);
        for ((p, c, nn), &wk) in pairs.iter().zip(w) {
            if wk > 0.0 {
                s += dot(sub(*p, *c), *nn).powi(2);
                n += 1;
            }
        }
        if n == 0 { f64::NAN } else { (s / n as f64).sqrt() }
    };
    let all = vec![true; views.len()];
    let rms_before: Vec<f64> = (0..views.len())
        .map(|v| {
            let pairs = pairs_of(v, &frames, &all, max_distance);
            rms(&pairs, &weigh(&pairs).0)
        })
        .collect();
    // One Gauss–Newton step of view `v` against the `targets`: its pose moves; returns whether
    // the step was within the tolerances.
    let mut unconstrained = vec![0usize; views.len()];
    let mut conditioning = vec![None; views.len()];
    let mut step = |v: usize, frames: &mut [ScanFrame], targets: &[bool], gates: &mut [f64]| -> Result<bool, RegisterError> {
        let pairs = pairs_of(v, frames, targets, gates[v]);
        if pairs.len() < opts.min_pairs {
            return Err(RegisterError::NoOverlap { view: v, pairs: pairs.len(), min_pairs: opts.min_pairs, max_distance: gates[v] });
        }
        let (w, sigma) = weigh(&pairs);
        // Linearised about the centroid of the view's points (world), rotations scaled by
        // the radius of gyration so the six unknowns are commensurate.
        let np = pairs.len() as f64;
        let mut cen = [0.0; 3];
        for (p, _, _) in &pairs {
            for k in 0..3 {
                cen[k] += p[k] / np;
            }
        }
        let gyr = (pairs.iter().map(|(p, _, _)| dot(sub(*p, cen), sub(*p, cen))).sum::<f64>() / np).sqrt().max(floor);
        let mut a = Matrix6::<f64>::zeros();
        let mut b = Vector6::<f64>::zeros();
        for ((p, c, n), &wk) in pairs.iter().zip(&w) {
            if wk == 0.0 {
                continue;
            }
            let rx = cross(sub(*p, cen), *n).map(|x| x / gyr);
            let j = Vector6::new(rx[0], rx[1], rx[2], n[0], n[1], n[2]);
            let e = dot(sub(*p, *c), *n);
            a += wk * j * j.transpose();
            b -= wk * e * j;
        }
        let eig = nalgebra::SymmetricEigen::new(a);
        let top = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
        let mut x = Vector6::<f64>::zeros();
        let (mut dropped, mut weakest) = (0, f64::INFINITY);
        for k in 0..6 {
            let l = eig.eigenvalues[k];
            if top > 0.0 && l > opts.degenerate * top {
                let u = eig.eigenvectors.column(k);
                x += u * (u.dot(&b) / l);
                weakest = weakest.min(l);
            } else {
                dropped += 1;
            }
        }
        unconstrained[v] = dropped;
        conditioning[v] = Some(if top > 0.0 { weakest / top } else { 0.0 });
        let omega = [x[0] / gyr, x[1] / gyr, x[2] / gyr];
        let t = [x[3], x[4], x[5]];
        let f = &mut frames[v];
        let o = rodrigues(omega, sub(f.origin, cen));
        f.origin = [0, 1, 2].map(|k| o[k] + cen[k] + t[k]);
        f.basis = f.basis.map(|e| rodrigues(omega, e));
        orthonormalize(f);
        gates[v] = (3.0 * opts.tukey * sigma).clamp(min_distance, max_distance);
        Ok(norm(omega).to_degrees() <= opts.tolerance_deg && norm(t) <= tolerance)
    };
    // Placing: free views join the fixed ones one at a time, the one with the most pairs on
    // what is placed first, each fitted to the placed views alone. Fitting every free view to
    // every other from the start lets two misplaced views lock onto each other.
    let mut placed = fixed.to_vec();
    let mut iterations = 0;
    while let Some(v) = (0..views.len()).filter(|&v| !placed[v]).max_by_key(|&v| pairs_of(v, &frames, &placed, max_distance).len()) {
        let mut done = false;
        let mut k = 0;
        while !done && k < opts.max_iterations {
            done = step(v, &mut frames, &placed, &mut gates)?;
            k += 1;
        }
        iterations = iterations.max(k);
        placed[v] = true;
    }
    // Joint: every free view against all the others, until no view moves.
    let mut converged = false;
    let mut joint = 0;
    while joint < opts.max_iterations && !converged {
        joint += 1;
        converged = true;
        for v in (0..views.len()).filter(|&v| !fixed[v]) {
            converged &= step(v, &mut frames, &all, &mut gates)?;
        }
    }
    iterations += joint;
    let fits = (0..views.len())
        .map(|v| {
            let pairs = pairs_of(v, &frames, &all, gates[v]);
            let (w, _) = weigh(&pairs);
            let inliers = w.iter().filter(|&&x| x > 0.0).count();
            let (g, f) = (&views[v].frame, &frames[v]);
            ViewFit {
                fixed: fixed[v],
                rotation_deg: rotation_between_deg(g, f),
                translation: sub(f.origin, g.origin),
                rms_before: rms_before[v],
                rms_after: rms(&pairs, &w),
                pairs: pairs.len(),
                inliers,
                unconstrained: unconstrained[v],
                conditioning: conditioning[v],
            }
        })
        .collect();
    Ok(Registration { frames, fits, iterations, converged })
}

/// Gram–Schmidt on the basis, keeping `e3` (the axis) first: rounding in many small
/// rotations must not let a pose drift from a rigid motion.
fn orthonormalize(f: &mut ScanFrame) {
    let [e1, _, e3] = f.basis;
    let n3 = norm(e3);
    let e3 = e3.map(|x| x / n3);
    let p = sub(e1, e3.map(|x| x * dot(e1, e3)));
    let e1 = p.map(|x| x / norm(p));
    f.basis = [e1, cross(e3, e1), e3];
}

/// The connected parts of a mesh and what the views saw of them: each observed point votes
/// for the part whose surface is nearest to it.
#[derive(Clone, Debug, PartialEq)]
pub struct SeenParts {
    /// The part of each face (0-based, in order of first face).
    pub of_face: Vec<u32>,
    /// Observed points nearest to each part.
    pub votes: Vec<usize>,
}

/// Which parts of `mesh` (world coordinates, polygons fanned) the views saw: every observed
/// point of every view (a deterministic subsample of at most `max_points` per view) votes for
/// the part of the nearest face. An object's surface is where the scans' hits lie, so a part
/// no point is nearest to holds no measurement: in a merge, what rays that do not constrain
/// (neutral dropouts, the wedge between an axis and the first hit) left where no scan looked.
pub fn seen_parts<'a>(mesh: &PolyMesh, views: impl IntoIterator<Item = &'a Surface>, max_points: usize) -> Result<SeenParts, RegisterError> {
    let mut dsu = crate::solid::validity::Dsu::new(mesh.positions.len());
    for f in mesh.faces.iter() {
        for w in f.windows(2) {
            dsu.union(w[0], w[1]);
        }
    }
    let (tris, face_of_tri) = fan(mesh);
    let mut id = std::collections::HashMap::new();
    let of_face: Vec<u32> = mesh
        .faces
        .iter()
        .map(|f| {
            let root = f.first().map_or(0, |&v| dsu.find(v));
            let n = id.len() as u32;
            *id.entry(root).or_insert(n)
        })
        .collect();
    let mut votes = vec![0usize; id.len()];
    if tris.is_empty() {
        return Ok(SeenParts { of_face, votes });
    }
    let verts = mesh.positions.iter().map(|p| Vector::new(p[0], p[1], p[2])).collect();
    let tri = TriMesh::new(verts, tris).map_err(|e| RegisterError::Index { view: 0, message: e.to_string() })?;
    for s in views {
        let n = s.points.len();
        let m = max_points.max(1).min(n);
        let nearest: Vec<u32> = (0..m)
            .into_par_iter()
            .map(|k| {
                let w = s.frame.to_world(s.points[k * n / m]);
                let (_, (t, _)) = tri.project_local_point_and_get_location(Vector::new(w[0], w[1], w[2]), false);
                of_face[face_of_tri[t as usize]]
            })
            .collect();
        for p in nearest {
            votes[p as usize] += 1;
        }
    }
    Ok(SeenParts { of_face, votes })
}
