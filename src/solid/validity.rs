//! The graded validity condition of a polygon mesh as a solid, and its measures.
//!
//! Grades follow truck's `ShellCondition` (irregular < regular < oriented < closed) and go
//! two steps further, because edge checks alone miss the traps of real meshes: a closed,
//! oriented mesh can still pinch at a vertex (two fans meeting at one point), and an
//! inside-out mesh is closed and oriented with negative volume.

use crate::vec3::{cross, dot, norm, sub};
use crate::mesh::PolyMesh;
use serde::Serialize;

/// How far a mesh is from a valid solid; each grade implies all lower ones.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Condition {
    /// An edge is used by more than two faces, or a face repeats a vertex or has < 3.
    Irregular,
    /// Every edge is used by at most two faces.
    Regular,
    /// Regular, and every edge used by two faces is traversed in opposite directions.
    Oriented,
    /// Oriented, and every edge is used by exactly two faces (no boundary).
    Closed,
    /// Closed, and the faces around every vertex form a single fan (no pinched vertex).
    VertexManifold,
    /// Vertex-manifold with positive signed volume: a valid, outward-oriented solid.
    Solid,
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
    /// Faces with fewer than 3 vertices or a repeated vertex.
    pub degenerate_faces: usize,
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
    /// A valid solid: vertex-manifold with positive volume.
    pub fn is_solid(&self) -> bool {
        self.condition == Condition::Solid
    }
}

struct Dsu(Vec<u32>);
impl Dsu {
    fn new(n: usize) -> Self {
        Dsu((0..n as u32).collect())
    }
    fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let p = self.0[self.0[x as usize] as usize];
            self.0[x as usize] = p;
            x = p;
        }
        x
    }
    fn union(&mut self, a: u32, b: u32) {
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

/// Analyzes a polygon mesh. Deterministic; `O(corners · log corners)`.
pub fn analyze(mesh: &PolyMesh) -> MeshReport {
    use rayon::prelude::*;
    let nv = mesh.positions.len();
    let faces = &mesh.faces;
    let nf = faces.len();
    let corners = faces.corner_count();
    // Half-edge h is the corner h's outgoing edge; face_of/start give its face and position.
    let mut start = Vec::with_capacity(nf + 1);
    let mut degenerate = 0usize;
    let mut triangles = 0usize;
    let mut acc = 0usize;
    for f in faces.iter() {
        start.push(acc);
        acc += f.len();
        triangles += f.len().saturating_sub(2);
        let mut s = f.to_vec();
        s.sort_unstable();
        s.dedup();
        if f.len() < 3 || s.len() != f.len() || f.iter().any(|&v| v as usize >= nv) {
            degenerate += 1;
        }
    }
    start.push(acc);
    let mut used = vec![false; nv];
    // (undirected edge key, half-edge index); half-edge h leaves corner h.
    let mut keys: Vec<(u64, u32)> = Vec::with_capacity(corners);
    let mut origin = vec![0u32; corners];
    let mut prev_in_face = vec![0u32; corners];
    for (fi, f) in faces.iter().enumerate() {
        let s = start[fi];
        let n = f.len();
        for m in 0..n {
            let (a, b) = (f[m], f[(m + 1) % n]);
            if (a as usize) < nv {
                used[a as usize] = true;
            }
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
    let mut condition = if degenerate > 0 || nonman > 0 {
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
    let (volume, area) = if degenerate == 0 { volume_and_area(mesh) } else { (f64::NAN, f64::NAN) };
    if condition == Condition::Closed && pinched == 0 {
        condition = Condition::VertexManifold;
        if volume > 0.0 {
            condition = Condition::Solid;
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
        boundary_edges: boundary,
        non_manifold_edges: nonman,
        misoriented_edges: misor,
        pinched_vertices: pinched,
        components,
        euler,
        genus,
        volume,
        area,
    }
}
