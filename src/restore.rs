//! Restoration parts: the fragment a restored shape adds to a broken original, scanned on one
//! axis, as a printable solid split into its connected parts.
//!
//! Both scans are reconstructed as usual (voids filled, each checked as a solid); the restored
//! scan is resampled onto the original's grid when their steps differ; the fragment is
//! `(A ∪ B) − dilate(A, clearance)` per ray, with intervals thinner than `min_thickness`
//! closed. Taking `A ∪ B` (not `B`) keeps every empty interval on the original's surface, so
//! the fragment never dips into the original where the two surfaces cross between samples
//! (docs/RESTORATION.md).

use crate::geometry::CylFrame;
use crate::grid::{Closure, Sampling};
use crate::mesh::{PolyList, PolyMesh};
use crate::pipeline::{reconstruct, ReconstructError, ReconstructOptions, Reconstruction};
use crate::scan::{Placement, Scan};
use crate::solid::validity::{analyze, MeshReport};
use crate::solid::{AssemblyError, IntervalError, IntervalSolid, SolidOptions};
use crate::topology::Topology;
use serde::Serialize;

/// Options of a fragment. Defaults: no clearance (tilt factor cap 4), no minimum thickness,
/// the reconstruction defaults (object mode, quads, inpainted voids) for both scans.
#[derive(Clone, Debug, PartialEq)]
pub struct FragmentOptions {
    /// Gap left between the fragment and the original where they touch, measured along the
    /// original's surface normal (scan units; the fragment shrinks by it there). It is applied
    /// radially as `clearance / cos(tilt)` per sample, the tilt being the angle between the
    /// surface normal and the radial direction, capped at [`Self::max_tilt_factor`]. Default 0.
    pub clearance: f64,
    /// Largest radial stretch of the clearance on steep surfaces (`1/cos(tilt)` is capped
    /// here, so near-tangent flanks get `max_tilt_factor × clearance` radially). Default 4
    /// (tilts up to 75.5° get the full normal gap).
    pub max_tilt_factor: f64,
    /// Intervals of the fragment thinner than this are closed (no sheet a printer cannot
    /// make). Default 0: only where the restored surface lies on or inside the original.
    pub min_thickness: f64,
    /// How both scans are reconstructed (mode, kind, voids, caps).
    pub reconstruct: ReconstructOptions,
}

impl Default for FragmentOptions {
    fn default() -> Self {
        FragmentOptions { clearance: 0.0, max_tilt_factor: 4.0, min_thickness: 0.0, reconstruct: ReconstructOptions::default() }
    }
}

/// Per sample, `1 / cos` of the angle between the measured sheet's normal (central
/// differences, seam wrapped, one-sided at borders) and the radial direction, capped.
fn tilt_factors(p: &Placement, r: &[f64], cap: f64) -> Vec<f64> {
    use crate::vec3::{cross, dot, norm, sub};
    let frame = CylFrame::new(p);
    let (rows, cols) = (p.grid.rows(), p.grid.cols());
    let full = p.grid.closure() == Closure::FullTurn;
    let at = |i: usize, j: usize| frame.point(i, j, r[i * cols + j]);
    let mut out = Vec::with_capacity(rows * cols);
    for i in 0..rows {
        for j in 0..cols {
            let (jm, jp) = if full { ((j + cols - 1) % cols, (j + 1) % cols) } else { (j.saturating_sub(1), (j + 1).min(cols - 1)) };
            let (im, ip) = (i.saturating_sub(1), (i + 1).min(rows - 1));
            let n = cross(sub(at(i, jp), at(i, jm)), sub(at(ip, j), at(im, j)));
            let q = at(i, j);
            let radial = [q[0], q[1], 0.0];
            let (ln, lr) = (norm(n), norm(radial));
            let c = if ln > 0.0 && lr > 0.0 { dot(n, radial).abs() / (ln * lr) } else { 1.0 };
            out.push((1.0 / c.max(1.0 / cap)).min(cap));
        }
    }
    out
}

/// Errors of a fragment.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FragmentError {
    /// A scan could not be reconstructed.
    #[error("{which}: {source}")]
    Scan {
        /// "original" or "restored".
        which: &'static str,
        /// Why.
        source: ReconstructError,
    },
    /// The scans' lengths are in different units.
    #[error("the original is in {a} and the restored scan in {b}: convert one first")]
    Units {
        /// Original's units.
        a: String,
        /// Restored's units.
        b: String,
    },
    /// The restored scan covers none of the original's grid.
    #[error("the restored scan covers no sample of the original's grid (original heights {a_z0}..{a_z1}, restored {b_z0}..{b_z1}): they cannot be on one axis")]
    NoOverlap {
        /// Original's first height.
        a_z0: f64,
        /// Original's last height.
        a_z1: f64,
        /// Restored's first height.
        b_z0: f64,
        /// Restored's last height.
        b_z1: f64,
    },
    /// A parameter is unusable.
    #[error(transparent)]
    Interval(#[from] IntervalError),
    /// The fragment's boundary could not be assembled.
    #[error(transparent)]
    Assembly(#[from] AssemblyError),
    /// The assembled fragment is not a valid solid (a bug: please report it with the inputs).
    #[error("internal error: the fragment's boundary is not a valid solid ({condition:?}: {non_manifold} non-manifold edges, {pinched} pinched vertices, {intersections} intersecting face pairs)")]
    Invalid {
        /// Grade reached.
        condition: crate::solid::validity::Condition,
        /// Non-manifold edges.
        non_manifold: usize,
        /// Pinched vertices.
        pinched: usize,
        /// Intersecting face pairs.
        intersections: usize,
    },
}

/// One connected part of a fragment.
#[derive(Clone, Debug)]
pub struct Part {
    /// Its boundary.
    pub mesh: PolyMesh,
    /// Its validity and measures.
    pub report: MeshReport,
    /// Bounding box `[min, max]` (scan frame).
    pub bbox: [[f64; 3]; 2],
    /// Smallest and largest radial thickness over the samples where it has material (its
    /// knife edges, where it closes, are 0 and not counted).
    pub thickness: [f64; 2],
    /// Samples where it has material.
    pub samples: usize,
}

/// Summary figures of a part, for reports.
#[derive(Clone, Debug, Serialize)]
pub struct PartSummary {
    /// Signed volume.
    pub volume: f64,
    /// Area.
    pub area: f64,
    /// Bounding box minimum.
    pub bbox_min: [f64; 3],
    /// Bounding box maximum.
    pub bbox_max: [f64; 3],
    /// Smallest radial thickness where it has material.
    pub thickness_min: f64,
    /// Largest radial thickness.
    pub thickness_max: f64,
    /// Samples where it has material.
    pub samples: usize,
    /// Vertices.
    pub vertices: usize,
    /// Faces.
    pub faces: usize,
    /// Validity grade.
    pub condition: crate::solid::validity::Condition,
}

/// A fragment: the solid, its parts, and what was done to get it.
#[derive(Clone, Debug)]
pub struct Fragment {
    /// The original's reconstruction (its grid is the fragment's).
    pub original: Reconstruction,
    /// The fragment as intervals on the original's grid.
    pub solid: IntervalSolid,
    /// Its boundary (all parts).
    pub mesh: PolyMesh,
    /// Validity and measures of `mesh`.
    pub report: MeshReport,
    /// Connected parts, largest volume first.
    pub parts: Vec<Part>,
    /// Area of the fragment's faces that lie on the original's surface (offset by the
    /// clearance): the surface it is glued to.
    pub contact_area: f64,
    /// Whether the restored scan was resampled onto the original's grid.
    pub resampled: bool,
    /// Samples of the original's grid outside the restored scan's (taken as unrestored).
    pub uncovered: usize,
}

fn same_lattice(a: &Placement, b: &Placement) -> bool {
    a.grid == b.grid && a.theta_step_deg == b.theta_step_deg && (a.theta0_deg - b.theta0_deg).rem_euclid(360.0) == 0.0 && a.z_step == b.z_step && a.z0 == b.z0
}

/// The restored solid's radii at the original's samples: bilinear in the restored grid's
/// (angle, height) lattice, seam wrapped on a full turn; `None` outside its coverage.
fn resample_onto(b: &Reconstruction, radii: &[f64], a: &Placement) -> Vec<Option<f64>> {
    let pb = &b.placement;
    let (rows, cols) = (pb.grid.rows(), pb.grid.cols());
    let full = pb.grid.closure() == Closure::FullTurn;
    let shift = |i: usize| if pb.grid.sampling() == Sampling::Interlaced && i % 2 == 1 { 0.5 } else { 0.0 };
    let a_shift = |i: usize| if a.grid.sampling() == Sampling::Interlaced && i % 2 == 1 { 0.5 } else { 0.0 };
    // Radius of row i of the restored grid at angle theta (degrees), if covered.
    let at_row = |i: usize, theta: f64| -> Option<f64> {
        let u = (theta - pb.theta0_deg) / pb.theta_step_deg - shift(i);
        let (j0, t) = if full {
            let u = u.rem_euclid(cols as f64);
            let j0 = (u.floor() as usize).min(cols - 1);
            (j0, u - j0 as f64)
        } else {
            let u = u.rem_euclid(360.0 / pb.theta_step_deg);
            if !(0.0..=(cols - 1) as f64).contains(&u) {
                return None;
            }
            let j0 = (u.floor() as usize).min(cols - 2);
            (j0, u - j0 as f64)
        };
        let j1 = if full { (j0 + 1) % cols } else { j0 + 1 };
        Some((1.0 - t) * radii[i * cols + j0] + t * radii[i * cols + j1])
    };
    let mut out = Vec::with_capacity(a.grid.samples());
    for i in 0..a.grid.rows() {
        let z = a.z0 + i as f64 * a.z_step;
        let v = (z - pb.z0) / pb.z_step;
        let covered = v >= -1e-9 * rows as f64 && v <= (rows - 1) as f64 * (1.0 + 1e-12) + 1e-9;
        for j in 0..a.grid.cols() {
            if !covered {
                out.push(None);
                continue;
            }
            let theta = a.theta0_deg + (j as f64 + a_shift(i)) * a.theta_step_deg;
            let v = v.clamp(0.0, (rows - 1) as f64);
            let i0 = (v.floor() as usize).min(rows - 2);
            let s = v - i0 as f64;
            out.push(match (at_row(i0, theta), at_row(i0 + 1, theta)) {
                (Some(r0), Some(r1)) => Some((1.0 - s) * r0 + s * r1),
                _ => None,
            });
        }
    }
    out
}

/// The fragment `restored − original` (see the module docs).
pub fn fragment(original: &Scan, restored: &Scan, opts: &FragmentOptions) -> Result<Fragment, FragmentError> {
    if original.meta.units != restored.meta.units {
        return Err(FragmentError::Units { a: original.meta.units.clone(), b: restored.meta.units.clone() });
    }
    for (what, v) in [("clearance", opts.clearance), ("minimum thickness", opts.min_thickness)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(IntervalError::BadThickness { what, value: v }.into());
        }
    }
    if !(opts.max_tilt_factor.is_finite() && opts.max_tilt_factor >= 1.0) {
        return Err(IntervalError::BadThickness { what: "tilt factor cap minus one", value: opts.max_tilt_factor - 1.0 }.into());
    }
    let ra = reconstruct(original, &opts.reconstruct).map_err(|source| FragmentError::Scan { which: "original", source })?;
    // Scene solids end at the cut-off cylinder: both must end at the original's, or the
    // fragment would hold the band between two cut-offs.
    let mut restored = restored.clone();
    if let Some(c) = ra.cutoff {
        restored.meta.cutoff = Some(c);
    }
    let rb = reconstruct(&restored, &opts.reconstruct).map_err(|source| FragmentError::Scan { which: "restored", source })?;
    let a = ra.solid().clone();
    let pa = ra.placement;
    let (b, resampled, uncovered) = if same_lattice(&pa, &rb.placement) {
        (rb.solid().clone(), false, 0)
    } else {
        // Resample the restored solid's sheets; where it has no data the original stands.
        let layer = &rb.solid().layers()[0];
        let hi = resample_onto(&rb, layer.hi(), &pa);
        let lo = resample_onto(&rb, layer.lo(), &pa);
        let uncovered = hi.iter().filter(|x| x.is_none()).count();
        if uncovered == hi.len() {
            let z1 = |p: &Placement| p.z0 + (p.grid.rows() - 1) as f64 * p.z_step;
            return Err(FragmentError::NoOverlap { a_z0: pa.z0, a_z1: z1(&pa), b_z0: rb.placement.z0, b_z1: z1(&rb.placement) });
        }
        let al = &a.layers()[0];
        let hi: Vec<f64> = hi.iter().enumerate().map(|(k, x)| x.unwrap_or(al.hi()[k])).collect();
        let lo: Vec<f64> = lo.iter().enumerate().map(|(k, x)| x.unwrap_or(al.lo()[k])).collect();
        let lo: Vec<f64> = lo.iter().zip(&hi).map(|(&l, &h)| l.min(h)).collect();
        (IntervalSolid::band(pa.grid, &lo, &hi)?, true, uncovered)
    };
    let restored_union = a.union(&b)?;
    // The measured sheet of a one-layer solid: the outer one in object mode, the inner one in
    // scene mode. It is where the fragment meets the original.
    let scene = ra.mode == crate::solid::Mode::Scene;
    let measured = |s: &IntervalSolid| -> Vec<f64> {
        let l = &s.layers()[0];
        if scene { l.lo().to_vec() } else { l.hi().to_vec() }
    };
    let carved = if opts.clearance > 0.0 {
        let d: Vec<f64> = tilt_factors(&pa, &measured(&a), opts.max_tilt_factor).iter().map(|f| f * opts.clearance).collect();
        a.dilated_by(&d)?
    } else {
        a.clone()
    };
    let solid = restored_union.difference(&carved)?.trimmed(opts.min_thickness)?;
    let frame = CylFrame::new(&pa);
    let topo: &Topology = &ra.topology;
    let colors = fragment_colors(&ra, &rb, resampled);
    let mesh = solid.assemble(topo, &frame, colors.as_deref(), &SolidOptions { cap: opts.reconstruct.cap })?;
    let report = analyze(&mesh);
    if !solid.is_empty() && !report.is_solid() {
        return Err(FragmentError::Invalid {
            condition: report.condition,
            non_manifold: report.non_manifold_edges,
            pinched: report.pinched_vertices,
            intersections: report.self_intersections.unwrap_or(0),
        });
    }
    // The contact surface: faces whose corners all lie on the carved original's measured sheet.
    let cols = pa.grid.cols();
    let contact: std::collections::HashSet<[u64; 3]> = measured(&carved).iter().enumerate().map(|(k, &r)| frame.point(k / cols, k % cols, r).map(f64::to_bits)).collect();
    let contact_area: f64 = mesh
        .faces
        .iter()
        .filter(|f| f.iter().all(|&v| contact.contains(&mesh.positions[v as usize].map(f64::to_bits))))
        .map(|f| polygon_area(&mesh.positions, f))
        .sum();
    let parts = split_parts(&mesh, &solid, &frame);
    Ok(Fragment { original: ra, solid, mesh, report, parts, contact_area, resampled, uncovered })
}

/// Per-sample colours of the fragment on the original's grid: the restored scan's (the
/// fragment's outside is the restored surface), resampled bilinearly when its grid differs,
/// with the original's colour where the restored scan has none there; the original's when
/// only it has colour; `None` when neither has.
fn fragment_colors(ra: &Reconstruction, rb: &Reconstruction, resampled: bool) -> Option<Vec<[u8; 3]>> {
    let (ca, cb) = (ra.scan.rgb(), rb.scan.rgb());
    let n = ra.placement.grid.samples();
    let Some(cb) = cb else { return ca.map(<[[u8; 3]]>::to_vec) };
    if !resampled {
        return Some(cb.to_vec());
    }
    // One channel at a time through the radii's resampling (the same lattice and coverage).
    let channels: Vec<Vec<Option<f64>>> = (0..3).map(|c| resample_onto(rb, &cb.iter().map(|p| p[c] as f64).collect::<Vec<_>>(), &ra.placement)).collect();
    Some(
        (0..n)
            .map(|k| match (channels[0][k], channels[1][k], channels[2][k]) {
                (Some(r), Some(g), Some(b)) => [r, g, b].map(|x| x.round().clamp(0.0, 255.0) as u8),
                _ => ca.map_or([128; 3], |c| c[k]),
            })
            .collect(),
    )
}

fn polygon_area(p: &[[f64; 3]], f: &[u32]) -> f64 {
    use crate::vec3::{cross, norm, sub};
    let a = p[f[0] as usize];
    let mut n = [0.0; 3];
    for k in 1..f.len().saturating_sub(1) {
        let t = cross(sub(p[f[k] as usize], a), sub(p[f[k + 1] as usize], a));
        for m in 0..3 {
            n[m] += t[m];
        }
    }
    0.5 * norm(n)
}

/// Connected parts (faces joined through shared vertices), largest volume first, with the
/// thickness range of the samples whose outer vertex each holds.
fn split_parts(mesh: &PolyMesh, solid: &IntervalSolid, frame: &CylFrame) -> Vec<Part> {
    let mut dsu = crate::solid::validity::Dsu::new(mesh.positions.len());
    for f in mesh.faces.iter() {
        for w in f.windows(2) {
            dsu.union(w[0], w[1]);
        }
    }
    let mut part_of_root = std::collections::HashMap::new();
    let mut faces_of: Vec<Vec<usize>> = Vec::new();
    for (k, f) in mesh.faces.iter().enumerate() {
        let r = dsu.find(f[0]);
        let id = *part_of_root.entry(r).or_insert_with(|| {
            faces_of.push(Vec::new());
            faces_of.len() - 1
        });
        faces_of[id].push(k);
    }
    // Which part holds each sample's outer vertex (by position: vertices are placed by the
    // frame, so equal radii give equal bits).
    let mut part_at: std::collections::HashMap<[u64; 3], usize> = std::collections::HashMap::new();
    for (id, faces) in faces_of.iter().enumerate() {
        for &k in faces {
            for &v in mesh.faces.get(k) {
                part_at.entry(mesh.positions[v as usize].map(f64::to_bits)).or_insert(id);
            }
        }
    }
    let cols = solid.grid().cols();
    let thick = solid.thickness();
    let mut range = vec![[f64::INFINITY, 0.0f64]; faces_of.len()];
    let mut samples = vec![0usize; faces_of.len()];
    for l in solid.layers() {
        for (k, (&lo, &hi)) in l.lo().iter().zip(l.hi()).enumerate() {
            if hi > lo {
                if let Some(&id) = part_at.get(&frame.point(k / cols, k % cols, hi).map(f64::to_bits)) {
                    range[id][0] = range[id][0].min(thick[k]);
                    range[id][1] = range[id][1].max(thick[k]);
                    samples[id] += 1;
                }
            }
        }
    }
    let mut parts: Vec<Part> = faces_of
        .iter()
        .enumerate()
        .map(|(id, faces)| {
            let mut sub = PolyMesh { positions: mesh.positions.clone(), colors: mesh.colors.clone(), faces: PolyList::with_capacity(faces.len(), 4), tags: Vec::with_capacity(faces.len()) };
            for &k in faces {
                sub.faces.push(mesh.faces.get(k));
                sub.tags.push(mesh.tags[k]);
            }
            sub.compact(true);
            let report = analyze(&sub);
            let mut bbox = [[f64::INFINITY; 3], [f64::NEG_INFINITY; 3]];
            for p in &sub.positions {
                for m in 0..3 {
                    bbox[0][m] = bbox[0][m].min(p[m]);
                    bbox[1][m] = bbox[1][m].max(p[m]);
                }
            }
            let t = if samples[id] > 0 { range[id] } else { [0.0, 0.0] };
            Part { mesh: sub, report, bbox, thickness: t, samples: samples[id] }
        })
        .collect();
    parts.sort_by(|a, b| b.report.volume.total_cmp(&a.report.volume));
    parts
}

impl Part {
    /// Report figures.
    pub fn summary(&self) -> PartSummary {
        PartSummary {
            volume: self.report.volume,
            area: self.report.area,
            bbox_min: self.bbox[0],
            bbox_max: self.bbox[1],
            thickness_min: self.thickness[0],
            thickness_max: self.thickness[1],
            samples: self.samples,
            vertices: self.report.vertices,
            faces: self.report.faces,
            condition: self.report.condition,
        }
    }
}
