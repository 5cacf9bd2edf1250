//! The graded validity condition of a polygon mesh as a solid, and its measures.
//!
//! Grades follow truck's `ShellCondition` (irregular < regular < oriented < closed) and go
//! further, because edge checks alone miss the traps of real meshes: a closed, oriented mesh
//! can still pinch at a vertex (two fans meeting at one point), an inside-out mesh is closed
//! and oriented with negative volume, and a mesh whose faces pass through each other (two
//! overlapping cubes) passes every edge and vertex check with the wrong volume (2 for a union
//! of 1.875). The ladder stops at the first check a mesh fails:
//!
//! `empty < irregular < regular < oriented < closed < vertex_manifold < outward < solid`.
//!
//! **Self-intersection** ([`MeshReport::self_intersections`]) is the last rung: an outward,
//! vertex-manifold mesh is a solid only if no two faces meet away from the vertices and edges
//! they share (crossing, coplanar overlap or touching: see `intersect`). It is exact (Shewchuk's
//! orientation predicates on the stored coordinates) and costs a hierarchy over the triangles,
//! three to four times a whole reconstruction, so it can be skipped
//! ([`AnalyzeOptions::self_intersection`]); the report then says `None` ("not checked"), never
//! zero, and the grade does not depend on it. Faces are tested as the triangles orgmesh writes
//! for them (`PolyMesh::face_triangles`): sheet faces by their fan from the first vertex (the
//! volume's convention), planar caps and walls by a checked, Delaunay-flipped triangulation
//! (a concave n-gon's fan would overlap itself), centred hexagons as the polygon (first-vertex
//! fan), faces read from a file by their fan unless it folds, then like caps.
//!
//! **Shells.** Components are separate shells. Without intersections a mesh bounds a solid
//! exactly when its winding number is 0 or 1 everywhere, so each shell must face outward where
//! the others wind 0 around it and inward where they wind 1 ([`MeshReport::misnested_shells`],
//! counted by exact ray crossings with the self-intersection test). Two disjoint cubes are a
//! solid with two components; a cube inside a larger one with its faces turned inward is a
//! hollow solid (its volume is the difference); two nested outward cubes are not (the volume
//! adds the inner one).
//!
//! **Degenerate faces** have fewer than 3 vertices, a repeated vertex, an index out of range,
//! a corner with a non-finite coordinate, or zero area: thinner than
//! [`AnalyzeOptions::zero_area_tolerance`] times the bounding-box diagonal, or exactly
//! collinear corners (exact predicates, so caught at any tolerance). They make a mesh
//! irregular.

mod intersect;

use crate::mesh::PolyMesh;
use crate::vec3::{cross, dot, norm, sub};
use serde::Serialize;

pub use intersect::EXACT_RANGE;

/// How far a mesh is from a valid solid; each grade implies all lower ones.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Condition {
    /// No faces at all: an empty mesh or a point cloud.
    Empty,
    /// An edge is used by more than two faces, or a face is degenerate (see the module docs).
    Irregular,
    /// Every edge is used by at most two faces.
    Regular,
    /// Regular, and every edge used by two faces is traversed in opposite directions.
    Oriented,
    /// Oriented, and every edge is used by exactly two faces (no boundary).
    Closed,
    /// Closed, and the faces around every vertex form a single fan (no pinched vertex).
    VertexManifold,
    /// Vertex-manifold with positive signed volume (outward-oriented), but faces intersect
    /// each other or a shell is oriented against its nesting: the volume counts some region
    /// twice or with the wrong sign, so it is not the solid's.
    Outward,
    /// Outward, free of self-intersections and with every shell oriented for its nesting: a
    /// valid, outward-oriented solid. When the self-intersection test was skipped,
    /// [`MeshReport::self_intersections`] and [`MeshReport::misnested_shells`] are `None`.
    Solid,
}

impl Condition {
    /// The grade as `check` and the reports name it (snake case, as serialized).
    pub fn name(self) -> &'static str {
        match self {
            Condition::Empty => "empty",
            Condition::Irregular => "irregular",
            Condition::Regular => "regular",
            Condition::Oriented => "oriented",
            Condition::Closed => "closed",
            Condition::VertexManifold => "vertex_manifold",
            Condition::Outward => "outward",
            Condition::Solid => "solid",
        }
    }
}

/// What [`analyze_with`] checks beyond the edge and vertex structure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalyzeOptions {
    /// Test every pair of faces for intersection (exact). Default `true`. Skipping it leaves
    /// [`MeshReport::self_intersections`] at `None`.
    pub self_intersection: bool,
    /// A face is zero-area when twice its vector area is at most this times the bounding-box
    /// diagonal `L` (of the used vertices) times its longest edge: for a triangle, when its
    /// smallest height is at most `tolerance · L`. Default [`ZERO_AREA_TOLERANCE`].
    pub zero_area_tolerance: f64,
}

/// The default [`AnalyzeOptions::zero_area_tolerance`]: four units in the last place, so a
/// face is zero-area when it is thinner than f64 can resolve at the mesh's size (a triangle
/// computed as collinear comes out about one unit thick). Not more, because real faces get
/// that thin: the range floor keeps radii down to 1e-9 of the largest
/// (`ScanMeta::min_range_ratio`), and the property test's caps hold triangles 1.4e-14·L thin
/// (a 2e-7 ring with one 0.69 spike, ear-clipped) that are sound. Coordinates rounded in text
/// (six decimals) leave collinear corners ~1e-6·L apart: pass a larger tolerance for those.
pub const ZERO_AREA_TOLERANCE: f64 = 4.0 * f64::EPSILON;

impl Default for AnalyzeOptions {
    fn default() -> Self {
        AnalyzeOptions { self_intersection: true, zero_area_tolerance: ZERO_AREA_TOLERANCE }
    }
}

/// The measures and defects of a mesh.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeshReport {
    /// The grade reached.
    pub condition: Condition,
    /// Vertices used by at least one face.
    pub vertices: usize,
    /// Vertices no face uses.
    pub unused_vertices: usize,
    /// Distinct undirected edges.
    pub edges: usize,
    /// Faces.
    pub faces: usize,
    /// Histogram of polygon sizes, `(sides, count)` sorted by sides.
    pub faces_by_sides: Vec<(usize, usize)>,
    /// Triangles after fan triangulation: `Σ (sides − 2)`.
    pub triangles: usize,
    /// Degenerate faces: fewer than 3 vertices, a repeated vertex, an index out of range, a
    /// non-finite corner, or zero area (see the module docs).
    pub degenerate_faces: usize,
    /// Of the degenerate faces, those with valid distinct finite corners but zero area.
    pub zero_area_faces: usize,
    /// Used vertices with a NaN or infinite coordinate.
    pub non_finite_vertices: usize,
    /// Edges used by one face.
    pub boundary_edges: usize,
    /// Edges used by more than two faces.
    pub non_manifold_edges: usize,
    /// Edges used by two faces in the same direction.
    pub misoriented_edges: usize,
    /// Vertices where more than one fan meets (only counted on regular, oriented meshes).
    pub pinched_vertices: usize,
    /// Connected components (through shared vertices).
    pub components: usize,
    /// Euler characteristic `V − E + F` over used vertices.
    pub euler: i64,
    /// Total genus `(2·components − χ) / 2` of a closed oriented mesh.
    pub genus: Option<i64>,
    /// Signed volume by the divergence theorem, fan-triangulating each polygon from its first
    /// vertex (exact for planar polygons; the convention every common tool uses otherwise).
    pub volume: f64,
    /// Pairs of faces that intersect away from the vertices and edges they share; `None` when
    /// not checked (skipped by [`AnalyzeOptions::self_intersection`], or coordinates outside
    /// [`EXACT_RANGE`], where the exact predicates could overflow).
    pub self_intersections: Option<usize>,
    /// The first intersecting pair of face indices (lowest first), when there is one.
    pub first_self_intersection: Option<(usize, usize)>,
    /// Shells (components) oriented against their nesting: an outward shell inside another
    /// outward one, or an inward one not inside any (see the module docs). `None` when not
    /// checked: with the self-intersection test (it needs no intersection and a closed,
    /// oriented mesh; a single shell is always fine), or when no probe ray was clean.
    pub misnested_shells: Option<usize>,
    /// Surface area of the same triangulation (n-gons with ≥ 5 sides, always planar caps
    /// here, by their vector area).
    pub area: f64,
}

impl MeshReport {
    /// Closed (and so oriented and regular).
    pub fn closed(&self) -> bool {
        self.condition >= Condition::Closed
    }
    /// Consistently oriented.
    pub fn oriented(&self) -> bool {
        self.condition >= Condition::Oriented
    }
    /// Closed, edge- and vertex-manifold.
    pub fn manifold(&self) -> bool {
        self.condition >= Condition::VertexManifold
    }
    /// A valid solid: vertex-manifold with positive volume and no self-intersection found.
    pub fn is_solid(&self) -> bool {
        self.condition == Condition::Solid
    }
}
/// Union-find over `u32` ids (the smaller root wins, so results do not depend on order).
pub(crate) struct Dsu(Vec<u32>);
impl Dsu {
    pub(crate) fn new(n: usize) -> Self {
        Dsu((0..n as u32).collect())
    }
    pub(crate) fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let p = self.0[self.0[x as usize] as usize];
            self.0[x as usize] = p;
            x = p;
        }
        x
    }
    pub(crate) fn union(&mut self, a: u32, b: u32) {
        let (a, b) = (self.find(a), self.find(b));
        if a != b {
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            self.0[hi as usize] = lo;
        }
    }
}


/// Signed volume and area of a mesh (see [`MeshReport::volume`]), summed in face order.
pub fn volume_and_area(mesh: &PolyMesh) -> (f64, f64) {
    // Shift to the bounding-box centre so large coordinates do not cancel, and add the terms
    // with Neumaier's compensation so a thin solid's sign is not lost in rounding.
    let c = bbox_center(&mesh.positions);
    let p = |v: u32| sub(mesh.positions[v as usize], c);
    let (mut vol, mut comp, mut area) = (0.0f64, 0.0f64, 0.0f64);
    for f in mesh.faces.iter() {
        if f.len() < 3 {
            continue;
        }
        let a = p(f[0]);
        let mut newell = [0.0; 3];
        let mut fan_area = 0.0;
        for k in 1..f.len() - 1 {
            let (b, d) = (p(f[k]), p(f[k + 1]));
            let term = dot(a, cross(b, d));
            let t = vol + term;
            comp += if vol.abs() >= term.abs() { (vol - t) + term } else { (term - t) + vol };
            vol = t;
            let t = cross(sub(b, a), sub(d, a));
            fan_area += 0.5 * norm(t);
            for m in 0..3 {
                newell[m] += 0.5 * t[m];
            }
        }
        area += if f.len() >= 5 { norm(newell) } else { fan_area };
    }
    ((vol + comp) / 6.0, area)
}

fn bbox_center(p: &[[f64; 3]]) -> [f64; 3] {
    if p.is_empty() {
        return [0.0; 3];
    }
    let mut lo = p[0];
    let mut hi = p[0];
    for q in p {
        for k in 0..3 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])]
}

/// Analyzes a polygon mesh with the default options (self-intersection tested).
pub fn analyze(mesh: &PolyMesh) -> MeshReport {
    analyze_with(mesh, &AnalyzeOptions::default())
}

/// Bounding-box diagonal of the used vertices with finite coordinates.
pub(crate) fn used_diagonal(positions: &[[f64; 3]], used: &[bool]) -> f64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for (p, _) in positions.iter().zip(used).filter(|(p, &u)| u && p.iter().all(|c| c.is_finite())) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if lo[0] > hi[0] {
        return 0.0;
    }
    norm(sub(hi, lo))
}

/// Whether face `f` (valid, distinct, finite corners) has zero area: thinner than `tol`
/// (twice its vector area at most `tol` times its longest edge), or all corners exactly
/// collinear.
pub(crate) fn zero_area(positions: &[[f64; 3]], f: &[u32], tol: f64) -> bool {
    let p = |v: u32| positions[v as usize];
    let a = p(f[0]);
    let mut n = [0.0; 3];
    let mut longest = 0.0f64;
    for k in 0..f.len() {
        longest = longest.max(norm(sub(p(f[(k + 1) % f.len()]), p(f[k]))));
    }
    for k in 1..f.len() - 1 {
        let t = cross(sub(p(f[k]), a), sub(p(f[k + 1]), a));
        for m in 0..3 {
            n[m] += t[m];
        }
    }
    // NaN (never here: corners are finite) would count as zero area too.
    if norm(n).partial_cmp(&(tol * longest)) != Some(std::cmp::Ordering::Greater) {
        return true;
    }
    // Exactly collinear corners have no area at any tolerance (rounding can leave a tiny
    // nonzero cross product).
    (2..f.len()).all(|k| intersect::projection_axis(a, p(f[1]), p(f[k])).is_none())
}

/// The triangles the self-intersection test sees for face `k`: those `PolyMesh::triangulated`
/// writes (fans for sheet faces, the volume's convention; checked triangulations for planar
/// caps and walls and for faces read from a file whose fan folds), except that a centred
/// hexagon is tested as the polygon (its fan from the first vertex). Exactly collinear
/// triangles are dropped (they carry no area; their face is degenerate or covered by its
/// other triangles).
fn test_triangles(mesh: &PolyMesh, k: usize, scratch: &mut (earcut::Earcut<f64>, Vec<u32>), out: &mut Vec<[u32; 3]>) {
    let p = |v: u32| mesh.positions[v as usize];
    mesh.face_triangles(k, true, scratch, |t| {
        if intersect::projection_axis(p(t[0]), p(t[1]), p(t[2])).is_some() {
            out.push(t);
        }
    });
}

/// The shell (connected component, dense ids) of every face, and the sign of each shell's
/// signed volume (fan terms about the bounding-box centre, as [`volume_and_area`]).
fn shells_of(mesh: &PolyMesh, vdsu: &mut Dsu) -> (Vec<u32>, Vec<i32>) {
    let mut dense = std::collections::HashMap::new();
    let of_face: Vec<u32> = mesh
        .faces
        .iter()
        .map(|f| {
            let root = f.first().map_or(0, |&v| vdsu.find(v));
            let next = dense.len() as u32;
            *dense.entry(root).or_insert(next)
        })
        .collect();
    let c = bbox_center(&mesh.positions);
    let p = |v: u32| sub(mesh.positions[v as usize], c);
    let mut vol = vec![0.0f64; dense.len()];
    for (f, &shell) in mesh.faces.iter().zip(&of_face) {
        for k in 1..f.len().saturating_sub(1) {
            vol[shell as usize] += dot(p(f[0]), cross(p(f[k]), p(f[k + 1])));
        }
    }
    (of_face, vol.iter().map(|&v| (v > 0.0) as i32 - (v < 0.0) as i32).collect())
}

/// Whether triangles `s` and `t` (indices into `positions`, each with three distinct corners)
/// share a point other than the corners they share by index: the exact test `analyze` uses
/// (positions are taken as given: call it where no two vertices share a position).
pub(crate) fn triangles_intersect(positions: &[[f64; 3]], s: [u32; 3], t: [u32; 3]) -> bool {
    intersect::triangles_meet(s, s.map(|v| positions[v as usize]), t, t.map(|v| positions[v as usize]))
}

/// Whether the positions are within the exact predicates' range.
pub(crate) fn exact_range(positions: &[[f64; 3]]) -> bool {
    intersect::in_exact_range(positions, &vec![true; positions.len()])
}

/// Analyzes a polygon mesh. Deterministic; `O(corners · log corners)`.
pub fn analyze_with(mesh: &PolyMesh, opts: &AnalyzeOptions) -> MeshReport {
    use rayon::prelude::*;
    let nv = mesh.positions.len();
    let faces = &mesh.faces;
    let nf = faces.len();
    let corners = faces.corner_count();
    let finite: Vec<bool> = mesh.positions.iter().map(|p| p.iter().all(|c| c.is_finite())).collect();
    // Faces whose indices are unusable (then no volume) or whose corners are not distinct and
    // finite (then no geometry): both degenerate.
    let mut start = Vec::with_capacity(nf + 1);
    let mut bad_index = 0usize;
    let mut proper = vec![false; nf];
    let mut triangles = 0usize;
    let mut acc = 0usize;
    let mut used = vec![false; nv];
    for (fi, f) in faces.iter().enumerate() {
        start.push(acc);
        acc += f.len();
        triangles += f.len().saturating_sub(2);
        let in_range = f.iter().all(|&v| (v as usize) < nv);
        if !in_range {
            bad_index += 1;
        }
        for &v in f.iter().filter(|&&v| (v as usize) < nv) {
            used[v as usize] = true;
        }
        let mut s = f.to_vec();
        s.sort_unstable();
        s.dedup();
        proper[fi] = f.len() >= 3 && s.len() == f.len() && in_range && f.iter().all(|&v| finite[v as usize]);
    }
    start.push(acc);
    let non_finite_vertices = (0..nv).filter(|&v| used[v] && !finite[v]).count();
    let tol = opts.zero_area_tolerance * used_diagonal(&mesh.positions, &used);
    let zero: Vec<bool> = (0..nf).into_par_iter().map(|k| proper[k] && zero_area(&mesh.positions, faces.get(k), tol)).collect();
    let zero_area_faces = zero.iter().filter(|&&z| z).count();
    let degenerate = proper.iter().filter(|&&p| !p).count() + zero_area_faces;
    // (undirected edge key, half-edge index); half-edge h leaves corner h.
    let mut keys: Vec<(u64, u32)> = Vec::with_capacity(corners);
    let mut origin = vec![0u32; corners];
    let mut prev_in_face = vec![0u32; corners];
    for (fi, f) in faces.iter().enumerate() {
        let s = start[fi];
        let n = f.len();
        for m in 0..n {
            let (a, b) = (f[m], f[(m + 1) % n]);
            let h = s + m;
            origin[h] = a;
            prev_in_face[h] = (s + (m + n - 1) % n) as u32;
            let key = ((a.min(b) as u64) << 32) | a.max(b) as u64;
            keys.push((key, h as u32));
        }
    }
    keys.par_sort_unstable();
    let mut twin = vec![u32::MAX; corners];
    let (mut edges, mut boundary, mut nonman, mut misor) = (0usize, 0usize, 0usize, 0usize);
    let mut g = 0;
    while g < keys.len() {
        let mut e = g + 1;
        while e < keys.len() && keys[e].0 == keys[g].0 {
            e += 1;
        }
        edges += 1;
        match e - g {
            1 => boundary += 1,
            2 => {
                let (h1, h2) = (keys[g].1 as usize, keys[g + 1].1 as usize);
                if origin[h1] == origin[h2] {
                    misor += 1;
                } else {
                    twin[h1] = h2 as u32;
                    twin[h2] = h1 as u32;
                }
            }
            _ => nonman += 1,
        }
        g = e;
    }
    let vertices = used.iter().filter(|&&u| u).count();
    let euler = vertices as i64 - edges as i64 + nf as i64;
    let mut condition = if nf == 0 {
        Condition::Empty
    } else if degenerate > 0 || nonman > 0 {
        Condition::Irregular
    } else if misor > 0 {
        Condition::Regular
    } else if boundary > 0 {
        Condition::Oriented
    } else {
        Condition::Closed
    };
    // Fans around each vertex: corners joined when one's incoming edge is twin of the other's
    // outgoing edge.
    let mut pinched = 0usize;
    if condition >= Condition::Oriented {
        let mut dsu = Dsu::new(corners);
        for (h, &incoming) in prev_in_face.iter().enumerate() {
            let t = twin[incoming as usize];
            if t != u32::MAX {
                dsu.union(h as u32, t);
            }
        }
        let mut fans = vec![0u32; nv];
        for h in 0..corners {
            if dsu.find(h as u32) == h as u32 {
                fans[origin[h] as usize] += 1;
            }
        }
        pinched = fans.iter().filter(|&&k| k > 1).count();
    }
    let mut vdsu = Dsu::new(nv);
    for f in faces.iter() {
        for w in f.windows(2) {
            if (w[0] as usize) < nv && (w[1] as usize) < nv {
                vdsu.union(w[0], w[1]);
            }
        }
    }
    let components = (0..nv).filter(|&v| used[v] && vdsu.find(v as u32) == v as u32).count();
    let (volume, area) = if bad_index == 0 { volume_and_area(mesh) } else { (f64::NAN, f64::NAN) };
    let (self_intersections, first_self_intersection, misnested_shells) = if opts.self_intersection && intersect::in_exact_range(&mesh.positions, &used) {
        let canon = intersect::canonical_ids(&mesh.positions);
        let mut surface = intersect::Surface { positions: &mesh.positions, canon: &canon, tris: Vec::with_capacity(triangles), face: Vec::with_capacity(triangles) };
        let mut scratch = (earcut::Earcut::new(), Vec::new());
        for k in (0..nf).filter(|&k| proper[k]) {
            let before = surface.tris.len();
            test_triangles(mesh, k, &mut scratch, &mut surface.tris);
            surface.face.extend(std::iter::repeat_n(k as u32, surface.tris.len() - before));
        }
        // Shells for the nesting check: closed, oriented meshes of several components only.
        let shells = (condition == Condition::Closed && components > 1 && bad_index == 0).then(|| shells_of(mesh, &mut vdsu));
        let found = surface.find(shells.as_ref().map(|(of_face, volume_sign)| intersect::Shells { of_face, volume_sign: volume_sign.clone() }).as_ref());
        (Some(found.face_pairs.len()), found.face_pairs.first().map(|&(f, g)| (f as usize, g as usize)), if shells.is_some() { found.misnested } else { Some(0) })
    } else {
        (None, None, None)
    };
    if condition == Condition::Closed && pinched == 0 {
        condition = Condition::VertexManifold;
        if volume > 0.0 {
            condition = Condition::Outward;
            if self_intersections.unwrap_or(0) == 0 && misnested_shells.unwrap_or(0) == 0 {
                condition = Condition::Solid;
            }
        }
    }
    let genus = (condition >= Condition::Closed && (2 * components as i64 - euler) % 2 == 0)
        .then(|| (2 * components as i64 - euler) / 2);
    MeshReport {
        condition,
        vertices,
        unused_vertices: nv - vertices,
        edges,
        faces: nf,
        faces_by_sides: mesh.faces_by_sides(),
        triangles,
        degenerate_faces: degenerate,
        zero_area_faces,
        non_finite_vertices,
        boundary_edges: boundary,
        non_manifold_edges: nonman,
        misoriented_edges: misor,
        pinched_vertices: pinched,
        components,
        euler,
        genus,
        volume,
        self_intersections,
        first_self_intersection,
        misnested_shells,
        area,
    }
}
