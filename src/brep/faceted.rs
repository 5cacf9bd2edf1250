//! The faceted B-rep of a polygon solid: planar faces bounded by line edges, shared between
//! neighbours, as truck topology (for STEP).
//!
//! CAD readers pay per face (OCCT reads ~1,500 planar faces a second), so faces are made as
//! few as the geometry allows: a planar mesh polygon stays one face, non-planar ones (sheet
//! quads off a surface of revolution) are split into the triangles of the library's own
//! triangulation (so the B-rep's volume is the reported volume), and edge-adjacent planar
//! pieces that lie in one plane are merged into one face (a cap, a sector wall, a flat patch
//! of the sheet), with holes as inner loops. A merged face whose boundary would pass twice
//! through one vertex is left as its pieces, since a loop through a pinch is not simple.

use crate::io::step::BrepSolid;
use crate::mesh::PolyMesh;
use std::collections::{HashMap, HashSet};
use truck_modeling::{Curve, Line, Plane, Point3, Surface, Vector3};
use truck_topology::compress::{CompressedEdge, CompressedEdgeIndex, CompressedFace, CompressedShell, CompressedSolid};
use truck_topology::shell::ShellCondition;

/// How the faceted B-rep is made.
#[derive(Clone, Copy, Debug)]
pub struct FacetedOptions {
    /// The most faces the B-rep may have. Default 20,000: OCCT (FreeCAD, cadquery) reads
    /// planar faces at ~1,500 a second here (20,162 faces: FreeCAD 12.3 s, cadquery 13.1 s), so that is a read of ~13 s; a larger solid
    /// belongs in the smooth B-rep. `usize::MAX` turns the budget off.
    pub max_faces: usize,
    /// A polygon is planar, and two pieces are coplanar, when every corner lies within this
    /// distance of the plane, relative to the solid's bounding-box diagonal. Default 1e-10:
    /// far above the rounding of a planar quad's corners (~1e-15), far below OCCT's vertex
    /// tolerance (1e-7 mm on a metre-sized part).
    pub planar_tolerance: f64,
}

impl Default for FacetedOptions {
    fn default() -> Self {
        FacetedOptions { max_faces: 20_000, planar_tolerance: 1e-10 }
    }
}

/// A faceted B-rep and what went into it.
#[derive(Clone, Debug)]
pub struct FacetedBrep {
    /// One solid per connected part of the mesh.
    pub solids: Vec<BrepSolid>,
    /// B-rep faces in all.
    pub faces: usize,
    /// B-rep edges in all.
    pub edges: usize,
    /// B-rep vertices in all.
    pub vertices: usize,
    /// Mesh polygons that were not planar and were split into triangles.
    pub split_polygons: usize,
    /// B-rep faces made of more than one planar piece.
    pub merged_faces: usize,
    /// Merged faces given up because their boundary pinched (left as their pieces).
    pub pinched_regions: usize,
    /// Signed volume enclosed by the faces (divergence theorem on the loops).
    pub volume: f64,
}

impl FacetedBrep {
    /// The figures a report gives for a STEP file of a solid in `unit`: the volume in the
    /// file's length unit (see [`crate::io::step::file_unit`]).
    pub fn figures(&self, unit: crate::io::Unit) -> StepFigures {
        let scale = crate::io::step::file_scale(unit);
        StepFigures {
            kind: "faceted",
            solids: self.solids.len(),
            faces: self.faces,
            edges: self.edges,
            vertices: self.vertices,
            split_polygons: self.split_polygons,
            merged_faces: self.merged_faces,
            pinched_regions: self.pinched_regions,
            volume: self.volume * scale.powi(3),
            unit: crate::io::step::file_unit(unit).symbol(),
        }
    }
}

/// What a STEP file holds, for reports (`volume` in the file's unit).
#[derive(Clone, Debug, serde::Serialize)]
pub struct StepFigures {
    /// `faceted`.
    pub kind: &'static str,
    /// `MANIFOLD_SOLID_BREP`s.
    pub solids: usize,
    /// Faces, edges and vertices in all.
    pub faces: usize,
    pub edges: usize,
    pub vertices: usize,
    /// Mesh polygons split into triangles (not planar).
    pub split_polygons: usize,
    /// Faces merged from several coplanar pieces.
    pub merged_faces: usize,
    /// Merges given up at a pinch.
    pub pinched_regions: usize,
    /// Enclosed volume in the file's length unit.
    pub volume: f64,
    /// The file's length unit (`mm` for inch and foot solids).
    pub unit: &'static str,
}

/// Why a faceted B-rep was not made.
#[derive(Debug, thiserror::Error)]
pub enum FacetedError {
    /// More faces than the budget (a user choice: the budget or the smooth B-rep).
    #[error("a faceted B-rep of this solid has {faces} faces, over the budget of {budget}: CAD systems read such files slowly (~1,500 faces a second); write the smooth B-rep instead (`--step smooth`) or raise the budget (`--step-faces {faces}`)")]
    TooManyFaces { faces: usize, budget: usize },
    /// The mesh is not a closed, consistently oriented edge-manifold surface.
    #[error("the mesh is not a closed oriented solid: edge {a}-{b} {why}")]
    NotClosed { a: u32, b: u32, why: &'static str },
    /// A polygon has no area (its corners are collinear or coincide).
    #[error("face {face} has no area")]
    Degenerate { face: usize },
    /// A part of the mesh encloses a void; STEP needs it as a `BREP_WITH_VOIDS`, which is not
    /// written yet.
    #[error("part {part} of the mesh has negative volume {volume} (an inner void or an inside-out part); solids with voids are not written as STEP")]
    Void { part: usize, volume: f64 },
    /// truck refused the B-rep (an internal error).
    #[error("internal error: truck refused the faceted B-rep: {0}")]
    Internal(String),
}

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}

/// Newell's normal of a polygon (twice its area vector).
fn newell(p: &[V3]) -> V3 {
    let mut n = [0.0; 3];
    for k in 0..p.len() {
        let (a, b) = (p[k], p[(k + 1) % p.len()]);
        n[0] += (a[1] - b[1]) * (a[2] + b[2]);
        n[1] += (a[2] - b[2]) * (a[0] + b[0]);
        n[2] += (a[0] - b[0]) * (a[1] + b[1]);
    }
    n
}

/// A planar piece: one mesh polygon or one triangle of a split polygon.
struct Piece {
    verts: Vec<u32>,
    /// Unit normal.
    normal: V3,
    /// Area vector (Newell / 2), for the face normal of a merged region.
    area: V3,
}

/// Builds the faceted B-rep of a closed, outward polygon mesh (as
/// [`crate::Reconstruction::mesh`]).
pub fn faceted_solid(mesh: &PolyMesh, opts: &FacetedOptions) -> Result<FacetedBrep, FacetedError> {
    let pos = &mesh.positions;
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in pos {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let tol = opts.planar_tolerance * norm(sub(hi, lo)).max(f64::MIN_POSITIVE);
    let at = |v: u32| pos[v as usize];
    let on_plane = |verts: &[u32], n: V3, o: V3| verts.iter().all(|&v| dot(sub(at(v), o), n).abs() <= tol);

    // Planar pieces.
    let mut pieces = Vec::with_capacity(mesh.faces.len());
    let mut split_polygons = 0;
    let mut scratch = (earcut::Earcut::new(), Vec::new());
    let mut corners = Vec::new();
    for (k, f) in mesh.faces.iter().enumerate() {
        corners.clear();
        corners.extend(f.iter().map(|&v| at(v)));
        let nv = newell(&corners);
        let len = norm(nv);
        if len == 0.0 {
            return Err(FacetedError::Degenerate { face: k });
        }
        let n = [nv[0] / len, nv[1] / len, nv[2] / len];
        if on_plane(f, n, corners[0]) {
            pieces.push(Piece { verts: f.to_vec(), normal: n, area: nv.map(|x| x / 2.0) });
            continue;
        }
        split_polygons += 1;
        let mut bad = false;
        mesh.face_triangles(k, false, &mut scratch, |t| {
            let tri = t.map(at);
            let nv = newell(&tri);
            let len = norm(nv);
            if len == 0.0 {
                bad = true;
                return;
            }
            pieces.push(Piece { verts: t.to_vec(), normal: nv.map(|x| x / len), area: nv.map(|x| x / 2.0) });
        });
        if bad {
            return Err(FacetedError::Degenerate { face: k });
        }
    }

    // Directed edges to pieces; a closed oriented surface has each edge once each way.
    let mut owner: HashMap<(u32, u32), u32> = HashMap::with_capacity(pieces.iter().map(|p| p.verts.len()).sum());
    for (k, p) in pieces.iter().enumerate() {
        for e in ring(&p.verts) {
            if owner.insert(e, k as u32).is_some() {
                return Err(FacetedError::NotClosed { a: e.0, b: e.1, why: "is used twice in the same direction" });
            }
        }
    }
    let twin = |e: (u32, u32)| owner.get(&(e.1, e.0)).copied();
    for e in owner.keys() {
        if twin(*e).is_none() {
            return Err(FacetedError::NotClosed { a: e.0, b: e.1, why: "has no opposite half (a hole in the surface)" });
        }
    }

    // Coplanar regions, grown from a seed against the seed's plane (no drift along a chain).
    const NONE: u32 = u32::MAX;
    let mut region = vec![NONE; pieces.len()];
    let mut regions: Vec<Vec<u32>> = Vec::new();
    for s in 0..pieces.len() {
        if region[s] != NONE {
            continue;
        }
        let r = regions.len() as u32;
        let (n, o) = (pieces[s].normal, at(pieces[s].verts[0]));
        region[s] = r;
        let mut members = vec![s as u32];
        let mut k = 0;
        while k < members.len() {
            let p = members[k] as usize;
            k += 1;
            for e in ring(&pieces[p].verts) {
                let t = twin(e).expect("checked above") as usize;
                if region[t] == NONE && dot(pieces[t].normal, n) > 0.0 && on_plane(&pieces[t].verts, n, o) {
                    region[t] = r;
                    members.push(t as u32);
                }
            }
        }
        regions.push(members);
    }

    // Boundary loops of each region; a region whose boundary pinches goes back to its pieces.
    let mut loops_of: Vec<Vec<Vec<u32>>> = Vec::with_capacity(regions.len());
    let mut members_of: Vec<Vec<u32>> = Vec::with_capacity(regions.len());
    let mut pinched_regions = 0;
    let mut merged_faces = 0;
    for members in regions {
        if members.len() == 1 {
            loops_of.push(vec![pieces[members[0] as usize].verts.clone()]);
            members_of.push(members);
            continue;
        }
        match region_loops(&members, &pieces, &region, &twin) {
            Some(loops) => {
                merged_faces += 1;
                loops_of.push(loops);
                members_of.push(members);
            }
            None => {
                pinched_regions += 1;
                for m in members {
                    loops_of.push(vec![pieces[m as usize].verts.clone()]);
                    members_of.push(vec![m]);
                }
            }
        }
    }
    // A piece split out of a pinched region now borders its old neighbours: region ids
    // below are by face, so recompute them.
    let faces = loops_of.len();
    if faces > opts.max_faces {
        return Err(FacetedError::TooManyFaces { faces, budget: opts.max_faces });
    }
    let mut face_of = vec![0u32; pieces.len()];
    for (f, members) in members_of.iter().enumerate() {
        for &m in members {
            face_of[m as usize] = f as u32;
        }
    }

    // Connected parts (faces joined by edges).
    let mut parent: Vec<u32> = (0..faces as u32).collect();
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    for (f, loops) in loops_of.iter().enumerate() {
        for l in loops {
            for e in ring(l) {
                let g = face_of[twin(e).expect("closed") as usize];
                let (a, b) = (find(&mut parent, f as u32), find(&mut parent, g));
                if a != b {
                    parent[a as usize] = b;
                }
            }
        }
    }
    let mut part_of_root: HashMap<u32, usize> = HashMap::new();
    let mut parts: Vec<Vec<usize>> = Vec::new();
    for f in 0..faces {
        let r = find(&mut parent, f as u32);
        let k = *part_of_root.entry(r).or_insert_with(|| {
            parts.push(Vec::new());
            parts.len() - 1
        });
        parts[k].push(f);
    }

    let mut solids = Vec::with_capacity(parts.len());
    let (mut n_edges, mut n_vertices, mut volume) = (0, 0, 0.0);
    for (k, part) in parts.iter().enumerate() {
        let mut vmap: HashMap<u32, usize> = HashMap::new();
        let mut emap: HashMap<(u32, u32), usize> = HashMap::new();
        let mut shell = CompressedShell { vertices: Vec::new(), edges: Vec::new(), faces: Vec::with_capacity(part.len()) };
        let mut part_volume = 0.0;
        for &f in part {
            let loops = &loops_of[f];
            let area = members_of[f].iter().fold([0.0; 3], |a, &m| {
                let b = pieces[m as usize].area;
                [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
            });
            let n = area.map(|x| x / norm(area));
            // Outer loop first: the one enclosing the most area along the normal.
            let areas: Vec<f64> = loops.iter().map(|l| dot(newell(&l.iter().map(|&v| at(v)).collect::<Vec<_>>()), n)).collect();
            let mut order: Vec<usize> = (0..loops.len()).collect();
            order.sort_by(|&a, &b| areas[b].total_cmp(&areas[a]));
            let mut boundaries = Vec::with_capacity(loops.len());
            for &li in &order {
                let l = &loops[li];
                let mut wire = Vec::with_capacity(l.len());
                for (a, b) in ring(l) {
                    for v in [a, b] {
                        vmap.entry(v).or_insert_with(|| {
                            let p = at(v);
                            shell.vertices.push(Point3::new(p[0], p[1], p[2]));
                            shell.vertices.len() - 1
                        });
                    }
                    let key = (a.min(b), a.max(b));
                    let index = *emap.entry(key).or_insert_with(|| {
                        let (p, q) = (at(key.0), at(key.1));
                        shell.edges.push(CompressedEdge {
                            vertices: (vmap[&key.0], vmap[&key.1]),
                            curve: Curve::Line(Line(Point3::new(p[0], p[1], p[2]), Point3::new(q[0], q[1], q[2]))),
                        });
                        shell.edges.len() - 1
                    });
                    wire.push(CompressedEdgeIndex { index, orientation: a < b });
                    let (p, q) = (at(a), at(b));
                    part_volume += dot(at(l[0]), cross(p, q)) / 6.0;
                }
                boundaries.push(wire);
            }
            // The plane through the outer loop's first corner, u along its first edge.
            let outer = &loops[order[0]];
            let o = at(outer[0]);
            let e = sub(at(outer[1]), o);
            let u0 = sub(e, n.map(|x| x * dot(e, n)));
            let u = u0.map(|x| x / norm(u0));
            let v = cross(n, u);
            let origin = Point3::new(o[0], o[1], o[2]);
            let plane = Plane::new(origin, origin + Vector3::new(u[0], u[1], u[2]), origin + Vector3::new(v[0], v[1], v[2]));
            shell.faces.push(CompressedFace { boundaries, orientation: true, surface: Surface::Plane(plane) });
        }
        if part_volume <= 0.0 {
            return Err(FacetedError::Void { part: k, volume: part_volume });
        }
        volume += part_volume;
        n_edges += shell.edges.len();
        n_vertices += shell.vertices.len();
        let checked = truck_topology::Shell::extract(shell.clone()).map_err(|e| FacetedError::Internal(format!("part {k}: {e:?}")))?;
        let condition = checked.shell_condition();
        if condition != ShellCondition::Closed {
            return Err(FacetedError::Internal(format!("part {k}: truck's shell condition is {condition:?}, not Closed")));
        }
        truck_topology::Solid::try_new(vec![checked]).map_err(|e| FacetedError::Internal(format!("part {k}: {e:?}")))?;
        solids.push(CompressedSolid { boundaries: vec![shell] });
    }
    Ok(FacetedBrep { solids, faces, edges: n_edges, vertices: n_vertices, split_polygons, merged_faces, pinched_regions, volume })
}

/// The directed edges of a polygon.
fn ring(v: &[u32]) -> impl Iterator<Item = (u32, u32)> + '_ {
    (0..v.len()).map(move |k| (v[k], v[(k + 1) % v.len()]))
}

/// The boundary loops of a region of pieces, or `None` when a vertex has two outgoing
/// boundary edges (a pinch).
fn region_loops(members: &[u32], pieces: &[Piece], region: &[u32], twin: &dyn Fn((u32, u32)) -> Option<u32>) -> Option<Vec<Vec<u32>>> {
    let r = region[members[0] as usize];
    let mut next: HashMap<u32, u32> = HashMap::new();
    for &m in members {
        for e in ring(&pieces[m as usize].verts) {
            let t = twin(e).expect("closed") as usize;
            if region[t] != r && next.insert(e.0, e.1).is_some() {
                return None;
            }
        }
    }
    let mut starts: Vec<u32> = next.keys().copied().collect();
    starts.sort_unstable();
    let mut used: HashSet<u32> = HashSet::with_capacity(next.len());
    let mut loops = Vec::new();
    for s in starts {
        if used.contains(&s) {
            continue;
        }
        let mut l = Vec::new();
        let mut v = s;
        loop {
            used.insert(v);
            l.push(v);
            v = *next.get(&v)?;
            if v == s {
                break;
            }
            if used.contains(&v) {
                return None;
            }
        }
        loops.push(l);
    }
    Some(loops)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{FaceTag, PolyList};

    fn cube() -> PolyMesh {
        let positions: Vec<V3> = (0..8).map(|k| [(k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64]).collect();
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let mut faces = PolyList::new();
        for q in quads {
            faces.push(&q);
        }
        PolyMesh { positions, colors: None, faces, tags: vec![FaceTag::Unknown; 6] }
    }

    #[test]
    fn cube_is_six_faces_and_unit_volume() {
        let b = faceted_solid(&cube(), &FacetedOptions::default()).unwrap();
        assert_eq!((b.faces, b.edges, b.vertices, b.solids.len()), (6, 12, 8, 1));
        assert!((b.volume - 1.0).abs() < 1e-15);
    }

    #[test]
    fn split_coplanar_triangles_merge_back() {
        let m = cube().triangulated();
        let b = faceted_solid(&m, &FacetedOptions::default()).unwrap();
        assert_eq!((b.faces, b.merged_faces, b.edges), (6, 6, 12));
    }

    #[test]
    fn budget_and_holes_are_refused() {
        let e = faceted_solid(&cube(), &FacetedOptions { max_faces: 5, ..Default::default() }).unwrap_err();
        assert!(matches!(e, FacetedError::TooManyFaces { faces: 6, budget: 5 }), "{e}");
        let mut m = cube();
        let mut faces = PolyList::new();
        for f in m.faces.iter().take(5) {
            faces.push(f);
        }
        m.faces = faces;
        assert!(matches!(faceted_solid(&m, &FacetedOptions::default()), Err(FacetedError::NotClosed { .. })));
    }
}
