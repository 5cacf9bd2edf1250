//! Polygon meshes as the solid assembler produces them and the writers consume them.
//!
//! Owns the flat polygon list ([`PolyList`]), the per-face role tag ([`FaceTag`]) and
//! [`PolyMesh`], the in-memory sink for generated faces. Polygons stay polygons here;
//! [`PolyMesh::triangulated`] is the single place where they become triangles.

use crate::vec3::{cross, dot, sub};
/// Where a face of an assembled solid came from. Writers ignore it; triangulation uses it
/// to tell curved (non-planar) sheet faces from planar closing faces.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FaceTag {
    /// A face of the measured or offset surface sheet, or any other face that need not be
    /// planar (side walls of an interlaced sector).
    Sheet,
    /// A planar face in a row plane (top or bottom cap, fan triangle, annulus piece).
    Cap,
    /// A planar face in a column half-plane (sector side wall).
    Wall,
    /// A sheet polygon (a hexagon) enclosing the sample vertex it carries: triangulation fans
    /// it around that vertex (its measured centre) instead of from its first vertex.
    Centred(u32),
    /// A face read from a file: nothing is known about it.
    Unknown,
}

/// A flat list of polygons over vertex indices: `indices[offsets[k]..offsets[k+1]]` is face `k`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PolyList {
    offsets: Vec<usize>,
    indices: Vec<u32>,
}

impl Default for PolyList {
    fn default() -> Self {
        Self::new()
    }
}

impl PolyList {
    /// An empty list.
    pub fn new() -> Self {
        PolyList { offsets: vec![0], indices: Vec::new() }
    }
    /// An empty list with room for `faces` faces of about `avg_sides` vertices.
    pub fn with_capacity(faces: usize, avg_sides: usize) -> Self {
        let mut offsets = Vec::with_capacity(faces + 1);
        offsets.push(0);
        PolyList { offsets, indices: Vec::with_capacity(faces * avg_sides) }
    }
    /// Appends one face.
    pub fn push(&mut self, face: &[u32]) {
        self.indices.extend_from_slice(face);
        self.offsets.push(self.indices.len());
    }
    /// Number of faces.
    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }
    /// True when there are no faces.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Face `k`.
    pub fn get(&self, k: usize) -> &[u32] {
        &self.indices[self.offsets[k]..self.offsets[k + 1]]
    }
    /// All faces in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = &[u32]> + '_ {
        self.offsets.windows(2).map(move |w| &self.indices[w[0]..w[1]])
    }
    /// Total number of face corners.
    pub fn corner_count(&self) -> usize {
        self.indices.len()
    }
    /// The largest vertex index used, if any.
    pub fn max_index(&self) -> Option<u32> {
        self.indices.iter().copied().max()
    }
    /// Rewrites every index through `map`.
    pub fn remap(&mut self, map: &[u32]) {
        for v in &mut self.indices {
            *v = map[*v as usize];
        }
    }
}

/// A polygon mesh with optional per-vertex colour and per-face tags.
#[derive(Clone, Debug, Default)]
pub struct PolyMesh {
    /// Vertex positions.
    pub positions: Vec<[f64; 3]>,
    /// Optional per-vertex RGB (same length as `positions`).
    pub colors: Option<Vec<[u8; 3]>>,
    /// Faces, counter-clockwise seen from outside (outward normal by the right-hand rule).
    pub faces: PolyList,
    /// One tag per face.
    pub tags: Vec<FaceTag>,
}


impl PolyMesh {
    /// Number of faces with each side count, sorted by side count.
    pub fn faces_by_sides(&self) -> Vec<(usize, usize)> {
        let mut h = std::collections::BTreeMap::new();
        for f in self.faces.iter() {
            *h.entry(f.len()).or_insert(0usize) += 1;
        }
        h.into_iter().collect()
    }

    /// The same solid as triangles, for STL and other triangle-only consumers.
    ///
    /// Sheet faces fan from their first vertex: that fixes the diagonal of non-planar quads
    /// and is the convention of the reported volume. Hexagons tagged with their centre sample
    /// fan around it. Planar cap and wall quads take whichever diagonal lies inside the quad,
    /// and planar n-gons are ear clipped, so no triangle folds over; their volume is the same
    /// either way. Faces read from a file fan from their first vertex unless that fan folds (a
    /// concave n-gon), then are triangulated like caps.
    pub fn triangulated(&self) -> PolyMesh {
        let mut faces = PolyList::with_capacity(self.faces.corner_count().saturating_sub(2 * self.faces.len()), 3);
        let mut tags = Vec::new();
        let mut scratch = (earcut::Earcut::new(), Vec::new());
        for (k, &tag) in self.tags.iter().enumerate().take(self.faces.len()) {
            self.face_triangles(k, false, &mut scratch, |t| {
                faces.push(&t);
                tags.push(tag);
            });
        }
        // Same vertices, same indices: callers index `positions` with the triangles.
        PolyMesh { positions: self.positions.clone(), colors: self.colors.clone(), faces, tags }
    }

    /// The triangles of face `k` as [`Self::triangulated`] writes them, or, with
    /// `polygon_convention`, as the polygon itself is read (a centred hexagon fans from its
    /// first vertex, as polygon files store it and the reported volume counts it); `analyze`
    /// tests faces this way.
    pub(crate) fn face_triangles(&self, k: usize, polygon_convention: bool, scratch: &mut (earcut::Earcut<f64>, Vec<u32>), mut emit: impl FnMut([u32; 3])) {
        let f = self.faces.get(k);
        let tag = self.tags.get(k).copied().unwrap_or(FaceTag::Unknown);
        let p = |v: u32| self.positions[v as usize];
        let planar = matches!(tag, FaceTag::Cap | FaceTag::Wall);
        let fan = |emit: &mut dyn FnMut([u32; 3])| {
            for j in 1..f.len().saturating_sub(1) {
                emit([f[0], f[j], f[j + 1]]);
            }
        };
        if let (FaceTag::Centred(c), false) = (tag, polygon_convention) {
            for j in 0..f.len() {
                emit([c, f[j], f[(j + 1) % f.len()]]);
            }
            return;
        }
        match f.len() {
            0..=2 => {}
            3 => emit([f[0], f[1], f[2]]),
            4 if planar => {
                let a1 = cross(sub(p(f[1]), p(f[0])), sub(p(f[2]), p(f[0])));
                let a2 = cross(sub(p(f[2]), p(f[0])), sub(p(f[3]), p(f[0])));
                if dot(a1, a2) >= 0.0 {
                    emit([f[0], f[1], f[2]]);
                    emit([f[0], f[2], f[3]]);
                } else {
                    emit([f[1], f[2], f[3]]);
                    emit([f[1], f[3], f[0]]);
                }
            }
            n if (n >= 5 && planar) || (tag == FaceTag::Unknown && self.first_fan_folds(f)) => {
                if !self.ear_clip(f, &mut scratch.0, &mut scratch.1, &mut emit) {
                    fan(&mut emit);
                }
            }
            _ => fan(&mut emit),
        }
    }

    /// The coordinate axis along which polygon `f` projects best (its Newell normal's largest
    /// component), and its corners projected along it.
    fn projected(&self, f: &[u32]) -> Vec<[f64; 2]> {
        let p = |v: u32| self.positions[v as usize];
        let n = f.len();
        let mut nn = [0.0; 3];
        for k in 0..n {
            let (a, b) = (p(f[k]), p(f[(k + 1) % n]));
            nn[0] += (a[1] - b[1]) * (a[2] + b[2]);
            nn[1] += (a[2] - b[2]) * (a[0] + b[0]);
            nn[2] += (a[0] - b[0]) * (a[1] + b[1]);
        }
        let ax = (0..3).max_by(|&x, &y| nn[x].abs().total_cmp(&nn[y].abs())).unwrap_or(2);
        let (u, w) = ((ax + 1) % 3, (ax + 2) % 3);
        f.iter().map(|&v| [p(v)[u], p(v)[w]]).collect()
    }

    /// Whether the fan of polygon `f` from its corner `apex` turns one way: every triangle's
    /// exact projected orientation (Shewchuk's `orient2d`) is nonzero and the same. Such a
    /// fan covers the polygon once when the polygon is simple (a disk of triangles that all
    /// turn like its boundary), so it does not fold.
    fn fan_turns_one_way(q: &[[f64; 2]], apex: usize) -> bool {
        let n = q.len();
        let sign = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
            let o = robust::orient2d(robust::Coord { x: a[0], y: a[1] }, robust::Coord { x: b[0], y: b[1] }, robust::Coord { x: c[0], y: c[1] });
            (o > 0.0) as i32 - (o < 0.0) as i32
        };
        let s = sign(q[apex], q[(apex + 1) % n], q[(apex + 2) % n]);
        s != 0 && (2..n - 1).all(|j| sign(q[apex], q[(apex + j) % n], q[(apex + j + 1) % n]) == s)
    }

    /// Whether the fan of polygon `f` from its first vertex (the volume's convention) folds
    /// over itself in projection (a concave n-gon, a dart-shaped quad).
    pub(crate) fn first_fan_folds(&self, f: &[u32]) -> bool {
        f.len() >= 4 && !Self::fan_turns_one_way(&self.projected(f), 0)
    }

    /// Triangulates the planar polygon `f`, projected along its Newell normal's dominant
    /// axis, into triangles that cover it once, wound like the polygon: earcut's triangles
    /// when they are `n − 2` triangles that all turn one way (exact orientation) and form a
    /// disk bounded by the polygon (each polygon edge once, each diagonal twice, in opposite
    /// directions); otherwise the fan from the first corner that turns one way (any
    /// star-shaped polygon, such as a cap around its axis point, has one). Returns `false`,
    /// emitting nothing, when neither exists (a polygon overlapping itself): callers fall
    /// back to the fan, whose signed area is the polygon's for any planar polygon.
    ///
    /// An area-sum check is not used: earcut's triangles of a sliver cap (radii 1e-7 and 40
    /// in one polygon) are right, but the polygon's own area cancels to 1e-7 relative.
    pub(crate) fn ear_clip(&self, f: &[u32], ear: &mut earcut::Earcut<f64>, tri_out: &mut Vec<u32>, mut emit: impl FnMut([u32; 3])) -> bool {
        let n = f.len();
        if n < 3 {
            return false;
        }
        let q = self.projected(f);
        ear.earcut(q.iter().copied(), &[] as &[u32], tri_out);
        // Local corner indices, wound like the polygon.
        let mut tris: Vec<[u32; 3]> = if let Some(flip) = Self::tiles(&q, tri_out) {
            tri_out.chunks_exact(3).map(|t| if flip { [t[0], t[2], t[1]] } else { [t[0], t[1], t[2]] }).collect()
        } else if let Some(apex) = (0..n).find(|&a| Self::fan_turns_one_way(&q, a)) {
            (1..n - 1).map(|j| [apex, (apex + j) % n, (apex + j + 1) % n].map(|k| k as u32)).collect()
        } else {
            return false;
        };
        Self::delaunay_flips(&q, &mut tris);
        for t in tris {
            emit(t.map(|k| f[k as usize]));
        }
        true
    }

    /// Lawson flips to the constrained Delaunay triangulation of polygon `q` (its edges kept):
    /// it maximizes the smallest angle, so earcut's needless slivers go (found by the property
    /// test: a ring of 2e-7 radius with a 0.69 spike ear-clipped to a triangle 4e-14 thick,
    /// which is zero-area at the mesh's scale, where a 1.5e-7 thick one exists). Exact
    /// `incircle` and `orient2d` decide, so it terminates and keeps the triangles valid.
    fn delaunay_flips(q: &[[f64; 2]], tris: &mut [[u32; 3]]) {
        use std::collections::HashMap;
        let c = |k: u32| robust::Coord { x: q[k as usize][0], y: q[k as usize][1] };
        let Some(first) = tris.first() else { return };
        // Work counter-clockwise in the projection.
        let ccw = robust::orient2d(c(first[0]), c(first[1]), c(first[2])) > 0.0;
        if !ccw {
            tris.iter_mut().for_each(|t| t.swap(1, 2));
        }
        let mut owner: HashMap<(u32, u32), usize> = HashMap::with_capacity(3 * tris.len());
        for (i, t) in tris.iter().enumerate() {
            for k in 0..3 {
                owner.insert((t[k], t[(k + 1) % 3]), i);
            }
        }
        let mut stack: Vec<(u32, u32)> = owner.keys().copied().filter(|&(a, b)| a < b && owner.contains_key(&(b, a))).collect();
        stack.sort_unstable();
        while let Some((a, b)) = stack.pop() {
            let (Some(&t1), Some(&t2)) = (owner.get(&(a, b)), owner.get(&(b, a))) else { continue };
            let third = |t: [u32; 3], x: u32, y: u32| t.iter().copied().find(|&v| v != x && v != y);
            let (Some(cv), Some(dv)) = (third(tris[t1], a, b), third(tris[t2], a, b)) else { continue };
            // t1 = (a, b, c) and t2 = (b, a, d), both counter-clockwise.
            let illegal = robust::incircle(c(a), c(b), c(cv), c(dv)) > 0.0;
            let convex = robust::orient2d(c(cv), c(a), c(dv)) > 0.0 && robust::orient2d(c(dv), c(b), c(cv)) > 0.0;
            if !(illegal && convex) {
                continue;
            }
            tris[t1] = [cv, a, dv];
            tris[t2] = [dv, b, cv];
            owner.remove(&(a, b));
            owner.remove(&(b, a));
            for (e, t) in [((cv, a), t1), ((a, dv), t1), ((dv, cv), t1), ((dv, b), t2), ((b, cv), t2), ((cv, dv), t2)] {
                owner.insert(e, t);
            }
            for (x, y) in [(a, dv), (dv, b), (b, cv), (cv, a)] {
                if owner.contains_key(&(y, x)) {
                    stack.push((x.min(y), x.max(y)));
                }
            }
        }
        if !ccw {
            tris.iter_mut().for_each(|t| t.swap(1, 2));
        }
    }

    /// Whether triangles `tri` (corner positions in `q`) cover polygon `q` once: `Some(flip)`
    /// (whether they wind against the polygon) or `None`.
    fn tiles(q: &[[f64; 2]], tri: &[u32]) -> Option<bool> {
        let n = q.len();
        if tri.len() != 3 * (n - 2) || tri.iter().any(|&v| v as usize >= n) {
            return None;
        }
        let sign = |t: &[u32]| {
            let c = |k: usize| robust::Coord { x: q[t[k] as usize][0], y: q[t[k] as usize][1] };
            let o = robust::orient2d(c(0), c(1), c(2));
            (o > 0.0) as i32 - (o < 0.0) as i32
        };
        let s = sign(&tri[..3]);
        if s == 0 || tri.chunks_exact(3).any(|t| sign(t) != s) {
            return None;
        }
        let mut edges: Vec<(u32, u32)> = tri.chunks_exact(3).flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])]).collect();
        edges.sort_unstable();
        if edges.windows(2).any(|w| w[0] == w[1]) {
            return None;
        }
        let n32 = n as u32;
        let (mut forward, mut backward) = (0usize, 0usize);
        for &(a, b) in &edges {
            if b == (a + 1) % n32 {
                forward += 1;
            } else if a == (b + 1) % n32 {
                backward += 1;
            } else if edges.binary_search(&(b, a)).is_err() {
                return None;
            }
        }
        match (forward, backward) {
            (f, 0) if f == n => Some(false),
            (0, b) if b == n => Some(true),
            _ => None,
        }
    }

    /// True when some face is fanned around a centre vertex in triangulated output, so the
    /// triangles differ from the polygons' fan convention.
    pub fn has_centred_faces(&self) -> bool {
        self.tags.iter().any(|t| matches!(t, FaceTag::Centred(_)))
    }

    /// The mesh without vertices that no face uses (for polygon files, where a hexagon's
    /// centre sample is not a vertex). Order is kept.
    pub fn compacted(&self) -> PolyMesh {
        let mut m = self.clone();
        m.compact(false);
        m
    }

    /// Drops unused vertices in place, keeping their order; `keep_centres` keeps the centres
    /// of centred faces (needed until the mesh is triangulated). Centres that are dropped turn
    /// their faces into plain sheet faces.
    pub fn compact(&mut self, keep_centres: bool) {
        let nv = self.positions.len();
        let mut used = vec![false; nv];
        for f in self.faces.iter() {
            for &v in f {
                used[v as usize] = true;
            }
        }
        if keep_centres {
            for t in &self.tags {
                if let FaceTag::Centred(c) = t {
                    used[*c as usize] = true;
                }
            }
        }
        if used.iter().all(|&u| u) {
            return;
        }
        let mut map = vec![u32::MAX; nv];
        let mut next = 0u32;
        for (k, &u) in used.iter().enumerate() {
            if u {
                map[k] = next;
                next += 1;
            }
        }
        self.faces.remap(&map);
        for t in &mut self.tags {
            if let FaceTag::Centred(c) = *t {
                *t = if used[c as usize] { FaceTag::Centred(map[c as usize]) } else { FaceTag::Sheet };
            }
        }
        let keep = |k: &usize| used[*k];
        self.positions = (0..nv).filter(keep).map(|k| self.positions[k]).collect();
        if let Some(c) = &self.colors {
            self.colors = Some((0..nv).filter(keep).map(|k| c[k]).collect());
        }
    }
}
