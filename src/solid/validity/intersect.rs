//! Self-intersection of a triangulated surface: a bounding-volume hierarchy over
//! Morton-sorted triangles for the broad phase, exact orientation predicates (Shewchuk's
//! adaptive `orient2d`/`orient3d`, the `robust` crate) for the narrow phase.
//!
//! Triangles are closed point sets. Two triangles intersect when they share a point that is
//! not a vertex or edge they share: a crossing, a coplanar overlap, or a touch (a vertex on
//! another face, a face region lying on another). Sharing is by **position**: corners with
//! equal coordinates count as one vertex, so two faces meeting at a split vertex or along a
//! split edge (scene mode's boundary splits pinches that way, and unwelded files repeat
//! positions) meet at a shared element, not in an intersection.
//!
//! Triangles sharing an edge `ab` (third corners `c`, `d`) intersect beyond it exactly when
//! `d` lies in the plane of `abc` on the same side of `ab` as `c`. Triangles sharing a vertex
//! `a` intersect beyond it, when coplanar, exactly when their angular sectors at `a` overlap
//! beyond the apex; otherwise exactly when the edge opposite `a` in one meets the other. Two
//! triangles sharing nothing intersect exactly when an edge of one meets the other (their
//! common points lie on the line where the planes meet, and an end of that overlap lies on an
//! edge), or, when coplanar, when edges cross or one lies inside the other. Every decision is a
//! sign of an exact predicate, so the answer is exact for the stored coordinates as long as the
//! predicates' products neither overflow nor underflow ([`EXACT_RANGE`]).
//!
//! The hierarchy is a Morton-order (linear) BVH: triangles sorted by the Morton code of their
//! centroids, each node a contiguous run split where the codes first differ, boxes in f32
//! rounded outward. It costs about 86 bytes per triangle at its peak (measured on a
//! 1 M-triangle scan, sorts included), freed when the test ends; parry's `Bvh` keeps a
//! 128-byte wide node (two 64-byte f64 nodes) per triangle, and its parallel self-traversal
//! returns every overlapping pair, millions on a scan, as one vector. Floating-point filters
//! with rounding bounds come first and only ever answer "apart": most pairs are neighbours on
//! a smooth sheet, which they settle; only near-coplanar pairs reach the adaptive exact stages.

use robust::{orient2d, orient3d, Coord, Coord3D};

type P = [f64; 3];
type Q = [f64; 2];

/// Triangles per leaf of the hierarchy: small enough that most leaf pairs whose boxes overlap
/// hold overlapping triangles, large enough that the tree stays a small fraction of the mesh.
const LEAF_SIZE: usize = 8;

/// Levels of the traversal that fork into parallel tasks (up to `3^depth` tasks).
const PARALLEL_DEPTH: u32 = 8;

/// Coordinate magnitudes (other than zero) for which the predicates stay exact: their
/// products of up to three coordinate differences and the error terms of those products stay
/// inside f64's normal range. Outside it the test is not run (reported as not checked).
pub const EXACT_RANGE: (f64, f64) = (1e-50, 1e50);

/// True when every coordinate of every used finite position is zero or has a magnitude in
/// [`EXACT_RANGE`] (faces with non-finite corners are degenerate and not tested).
pub fn in_exact_range(positions: &[P], used: &[bool]) -> bool {
    positions.iter().zip(used).filter(|(p, &u)| u && p.iter().all(|c| c.is_finite())).all(|(p, _)| {
        p.iter().all(|c| {
            let a = c.abs();
            a == 0.0 || (EXACT_RANGE.0..=EXACT_RANGE.1).contains(&a)
        })
    })
}

/// For each vertex, the smallest index of a vertex at the same position (`-0.0` equals `0.0`).
pub fn canonical_ids(positions: &[P]) -> Vec<u32> {
    use rayon::prelude::*;
    let key = |p: &P| p.map(|c| if c == 0.0 { 0u64 } else { c.to_bits() });
    let mut keyed: Vec<([u64; 3], u32)> = positions.par_iter().enumerate().map(|(i, p)| (key(p), i as u32)).collect();
    keyed.par_sort_unstable();
    let mut canon = vec![0u32; positions.len()];
    let mut g = 0;
    while g < keyed.len() {
        let mut e = g + 1;
        while e < keyed.len() && keyed[e].0 == keyed[g].0 {
            e += 1;
        }
        for &(_, v) in &keyed[g..e] {
            canon[v as usize] = keyed[g].1;
        }
        g = e;
    }
    canon
}

#[inline]
fn c3(p: P) -> Coord3D<f64> {
    Coord3D { x: p[0], y: p[1], z: p[2] }
}
#[inline]
fn c2(p: Q) -> Coord<f64> {
    Coord { x: p[0], y: p[1] }
}
#[inline]
fn sgn(x: f64) -> i32 {
    (x > 0.0) as i32 - (x < 0.0) as i32
}
/// Exact sign of the orientation of `d` against the plane `abc`.
#[inline]
fn o3(a: P, b: P, c: P, d: P) -> i32 {
    sgn(orient3d(c3(a), c3(b), c3(c), c3(d)))
}
/// Exact sign of the orientation of `c` against the line `ab`.
#[inline]
fn o2(a: Q, b: Q, c: Q) -> i32 {
    sgn(orient2d(c2(a), c2(b), c2(c)))
}
#[inline]
fn proj(p: P, axis: usize) -> Q {
    match axis {
        0 => [p[1], p[2]],
        1 => [p[2], p[0]],
        _ => [p[0], p[1]],
    }
}

/// The coordinate axis to drop so that triangle `abc` projects without degenerating (the one
/// whose exact projected area is largest in magnitude), or `None` when its corners are
/// exactly collinear. Dropping it maps the triangle's plane one-to-one, so exact orientation
/// signs of coplanar points in the projection are their signs in the plane (all flipped alike).
pub fn projection_axis(a: P, b: P, c: P) -> Option<usize> {
    let mut best = None;
    let mut mag = 0.0;
    for axis in 0..3 {
        let v = orient2d(c2(proj(a, axis)), c2(proj(b, axis)), c2(proj(c, axis))).abs();
        if v > mag {
            mag = v;
            best = Some(axis);
        }
    }
    best
}

/// Relative bound on the rounding of `m·(x − o)` computed in f64 against
/// `Σ |m_k|·|x_k − o_k|` (differences, three products, two sums: about 5 units in the last
/// place; doubled for margin). The floating-point filters below only ever answer "certainly
/// apart"; anything closer goes to the exact predicates.
const FILTER_ULPS: f64 = 8.0 * f64::EPSILON;

#[inline]
fn add(a: P, b: P) -> P {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
#[inline]
fn unit(a: P) -> P {
    let n = norm(a);
    [a[0] / n, a[1] / n, a[2] / n]
}
#[inline]
fn norm(a: P) -> f64 {
    dot(a, a).sqrt()
}
#[inline]
fn dot(a: P, b: P) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
fn sub(a: P, b: P) -> P {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
fn cross(a: P, b: P) -> P {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// `m·(x − o)` when its sign is certain in f64, else 0.0.
#[inline]
fn certain_side(m: P, o: P, x: P) -> f64 {
    let d = sub(x, o);
    let v = dot(m, d);
    let err = FILTER_ULPS * (m[0].abs() * d[0].abs() + m[1].abs() * d[1].abs() + m[2].abs() * d[2].abs());
    if v.abs() > err {
        v
    } else {
        0.0
    }
}

/// Certainly apart: the plane through `o` with normal `m` (any float vector: the plane need not
/// be exact, only the sides) has every point of `a` strictly on one side and every point of
/// `b` strictly on the other. With `o` a shared vertex left out of both lists, the two convex
/// hulls of `o` and each list then meet only at `o`.
fn separated_by(m: P, o: P, a: &[P], b: &[P]) -> bool {
    let side = |pts: &[P]| -> i32 {
        let mut s = 0;
        for &x in pts {
            let v = certain_side(m, o, x);
            let t = if v > 0.0 { 1 } else if v < 0.0 { -1 } else { return 0 };
            if s != 0 && t != s {
                return 0;
            }
            s = t;
        }
        s
    };
    let (sa, sb) = (side(a), side(b));
    sa != 0 && sb != 0 && sa != sb
}

/// Closed 2-D segments `pq` and `rs` share a point (neither degenerates to a point).
fn seg_seg(p: Q, q: Q, r: Q, s: Q) -> bool {
    let on = |a: Q, b: Q, c: Q| a[0].min(b[0]) <= c[0] && c[0] <= a[0].max(b[0]) && a[1].min(b[1]) <= c[1] && c[1] <= a[1].max(b[1]);
    let (d1, d2, d3, d4) = (o2(p, q, r), o2(p, q, s), o2(r, s, p), o2(r, s, q));
    if d1 * d2 < 0 && d3 * d4 < 0 {
        return true;
    }
    (d1 == 0 && on(p, q, r)) || (d2 == 0 && on(p, q, s)) || (d3 == 0 && on(r, s, p)) || (d4 == 0 && on(r, s, q))
}

/// `p` lies in the closed, non-degenerate 2-D triangle `t`.
fn point_in_tri(p: Q, t: [Q; 3]) -> bool {
    let s = o2(t[0], t[1], t[2]);
    (0..3).all(|k| o2(t[k], t[(k + 1) % 3], p) * s >= 0)
}

/// Closed segment `pq` meets closed triangle `t`, all in one plane (2-D).
fn seg_tri_2d(p: Q, q: Q, t: [Q; 3]) -> bool {
    point_in_tri(p, t) || (0..3).any(|k| seg_seg(p, q, t[k], t[(k + 1) % 3]))
}

/// Closed coplanar triangles `a` and `b` (2-D) share a point.
fn tri_tri_2d(a: [Q; 3], b: [Q; 3]) -> bool {
    (0..3).any(|i| (0..3).any(|j| seg_seg(a[i], a[(i + 1) % 3], b[j], b[(j + 1) % 3]))) || point_in_tri(a[0], b) || point_in_tri(b[0], a)
}

/// Closed segment `pq` meets closed triangle `t`, given the signs `sp`, `sq` of `p` and `q`
/// against `t`'s plane.
fn seg_tri(p: P, q: P, sp: i32, sq: i32, t: [P; 3]) -> bool {
    if sp == 0 && sq == 0 {
        let Some(ax) = projection_axis(t[0], t[1], t[2]) else { return false };
        return seg_tri_2d(proj(p, ax), proj(q, ax), t.map(|x| proj(x, ax)));
    }
    if sp * sq > 0 {
        return false;
    }
    // The segment meets the plane in one point; the line hits the triangle when it passes on
    // the same side of (or through) all three edge lines.
    let s = [o3(p, q, t[0], t[1]), o3(p, q, t[1], t[2]), o3(p, q, t[2], t[0])];
    !(s.contains(&1) && s.contains(&-1))
}

/// Closed non-degenerate triangles `a` and `b` that share no vertex share a point.
pub fn tri_tri(a: [P; 3], b: [P; 3]) -> bool {
    // Filter: a plane between the centroids, normal to the line joining them.
    let (ga, gb) = (add(add(a[0], a[1]), a[2]), add(add(b[0], b[1]), b[2]));
    let m = sub(ga, gb);
    let mid = [(ga[0] + gb[0]) / 6.0, (ga[1] + gb[1]) / 6.0, (ga[2] + gb[2]) / 6.0];
    if separated_by(m, mid, &a, &b) {
        return false;
    }
    let d = b.map(|x| o3(a[0], a[1], a[2], x));
    if d.iter().all(|&s| s > 0) || d.iter().all(|&s| s < 0) {
        return false;
    }
    let e = a.map(|x| o3(b[0], b[1], b[2], x));
    if e.iter().all(|&s| s > 0) || e.iter().all(|&s| s < 0) {
        return false;
    }
    if d == [0, 0, 0] {
        let Some(ax) = projection_axis(a[0], a[1], a[2]) else { return false };
        return tri_tri_2d(a.map(|x| proj(x, ax)), b.map(|x| proj(x, ax)));
    }
    (0..3).any(|i| {
        let j = (i + 1) % 3;
        seg_tri(a[i], a[j], e[i], e[j], b) || seg_tri(b[i], b[j], d[i], d[j], a)
    })
}

/// Non-degenerate triangles with corner ids `ca`, `cb` (equal ids: one shared corner, and only
/// equal ids are shared) and positions `pa`, `pb` share a point other than their shared
/// corners and edge.
pub fn triangles_meet(ca: [u32; 3], pa: [P; 3], cb: [u32; 3], pb: [P; 3]) -> bool {
    // match_in_b[i]: the corner of b at a's corner i's position.
    let mut match_in_b = [usize::MAX; 3];
    let mut shared = 0;
    for (i, &a) in ca.iter().enumerate() {
        if let Some(j) = cb.iter().position(|&b| b == a) {
            match_in_b[i] = j;
            shared += 1;
        }
    }
    match shared {
        0 => tri_tri(pa, pb),
        1 => {
            let i = (0..3).find(|&i| match_in_b[i] != usize::MAX).unwrap_or(0);
            let j = match_in_b[i];
            vertex_adjacent(pa[i], pa[(i + 1) % 3], pa[(i + 2) % 3], pb[(j + 1) % 3], pb[(j + 2) % 3])
        }
        2 => {
            let k = (0..3).find(|&i| match_in_b[i] == usize::MAX).unwrap_or(0);
            let m = (0..3).find(|&j| !match_in_b.contains(&j)).unwrap_or(0);
            edge_adjacent(pa[(k + 1) % 3], pa[(k + 2) % 3], pa[k], pb[m])
        }
        // The same triangle twice (either orientation) overlaps itself everywhere.
        _ => true,
    }
}

/// Triangles `abc` and `abd` sharing edge `ab` meet beyond it.
pub fn edge_adjacent(a: P, b: P, c: P, d: P) -> bool {
    // Filter: coplanar on the same side needs the normals `(b−a)×(c−a)` and `(b−a)×(d−a)` to
    // agree; certainly opposite (a flat or open fold) means apart. The bound covers the
    // rounding of both cross products and the dot product (about 40 units in the last place
    // of `|b−a|²|c−a||d−a|`), with margin.
    let (ab, ac, ad) = (sub(b, a), sub(c, a), sub(d, a));
    let bound = 16.0 * FILTER_ULPS * dot(ab, ab) * norm(ac) * norm(ad);
    if dot(cross(ab, ac), cross(ab, ad)) < -bound {
        return false;
    }
    if o3(a, b, c, d) != 0 {
        return false;
    }
    let Some(ax) = projection_axis(a, b, c) else { return false };
    let (a, b) = (proj(a, ax), proj(b, ax));
    o2(a, b, proj(c, ax)) == o2(a, b, proj(d, ax))
}

/// Triangles `abc` and `ade` sharing only vertex `a` meet beyond it.
pub fn vertex_adjacent(a: P, b: P, c: P, d: P, e: P) -> bool {
    // Filter: a plane through `a` whose normal is the difference of the two corners' bisectors
    // (separates neighbouring sectors of a fan, flat or not).
    let m = sub(add(unit(sub(b, a)), unit(sub(c, a))), add(unit(sub(d, a)), unit(sub(e, a))));
    if m.iter().all(|x| x.is_finite()) && separated_by(m, a, &[b, c], &[d, e]) {
        return false;
    }
    let (sd, se) = (o3(a, b, c, d), o3(a, b, c, e));
    if sd * se > 0 {
        return false;
    }
    if sd == 0 && se == 0 {
        // Coplanar: they overlap beyond `a` exactly when their sectors at `a` do, that is
        // when a side ray of one lies in the other's closed sector.
        let Some(ax) = projection_axis(a, b, c) else { return false };
        let [a, b, c, d, e] = [a, b, c, d, e].map(|x| proj(x, ax));
        let in_sector = |x: Q, u: Q, v: Q| {
            let s = o2(a, u, v);
            o2(a, u, x) * s >= 0 && o2(a, x, v) * s >= 0
        };
        return in_sector(d, b, c) || in_sector(e, b, c) || in_sector(b, d, e) || in_sector(c, d, e);
    }
    let (sb, sc) = (o3(a, d, e, b), o3(a, d, e, c));
    if sb * sc > 0 {
        return false;
    }
    seg_tri(b, c, sb, sc, [a, d, e]) || seg_tri(d, e, sd, se, [a, b, c])
}

/// Triangles ready for the test: corners index `positions`, `canon` maps a vertex to the
/// representative of its position, `face` names the polygon each triangle came from.
pub struct Surface<'a> {
    pub positions: &'a [P],
    pub canon: &'a [u32],
    pub tris: Vec<[u32; 3]>,
    pub face: Vec<u32>,
}

/// Intersecting pairs found.
pub struct Found {
    /// Distinct pairs of faces `(f, g)`, `f ≤ g` (`f = g`: a face folds onto itself).
    pub face_pairs: Vec<(u32, u32)>,
    /// Shells whose orientation does not fit their nesting (see [`Shells`]); `None` when not
    /// checked (no shells given, faces intersect, or every probe ray was degenerate).
    pub misnested: Option<usize>,
}

/// The closed shells (connected components) of the surface, for the nesting check: without
/// intersections, a mesh bounds a solid exactly when its winding number is 0 or 1 everywhere,
/// so a shell must face outward (positive volume) where the other shells wind 0 around it and
/// inward where they wind 1 (a cavity). Two nested outward cubes are not a solid (the volume
/// adds the inner one instead of removing it).
pub struct Shells<'a> {
    /// Shell of each face.
    pub of_face: &'a [u32],
    /// Sign of each shell's signed volume.
    pub volume_sign: Vec<i32>,
}

/// Probe directions for the winding number (generic, so a ray through an edge or vertex is
/// unlikely; a degenerate ray is detected exactly and the next one tried).
const PROBES: [P; 3] = [[1.0, 0.000_377_964_473, 0.000_301_511_345], [0.000_267_261_242, 1.0, 0.000_229_415_734], [0.000_208_514_414, 0.000_192_450_09, 1.0]];

/// Representative triangles tried per shell before its nesting is left unchecked.
const PROBE_TRIANGLES: usize = 4;

/// A box in f32, rounded outward from the f64 box it stands for (so it still contains it).
#[derive(Clone, Copy)]
struct Bx {
    lo: [f32; 3],
    hi: [f32; 3],
}

fn f32_down(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) <= x {
        f
    } else if f > 0.0 {
        f32::from_bits(f.to_bits() - 1)
    } else if f == 0.0 {
        -f32::from_bits(1)
    } else {
        f32::from_bits(f.to_bits() + 1)
    }
}

fn f32_up(x: f64) -> f32 {
    -f32_down(-x)
}

impl Bx {
    fn of(c: &[P; 3]) -> Bx {
        let lo = std::array::from_fn(|k| f32_down(c[0][k].min(c[1][k]).min(c[2][k])));
        let hi = std::array::from_fn(|k| f32_up(c[0][k].max(c[1][k]).max(c[2][k])));
        Bx { lo, hi }
    }
    fn union(&self, o: &Bx) -> Bx {
        Bx { lo: std::array::from_fn(|k| self.lo[k].min(o.lo[k])), hi: std::array::from_fn(|k| self.hi[k].max(o.hi[k])) }
    }
    #[inline]
    fn overlaps(&self, o: &Bx) -> bool {
        (0..3).all(|k| self.lo[k] <= o.hi[k] && o.lo[k] <= self.hi[k])
    }
}

struct Node {
    bx: Bx,
    /// Children, or `u32::MAX` for a leaf.
    kids: [u32; 2],
    /// The node's triangles `first..first + len` (in Morton order).
    first: u32,
    len: u32,
}

struct Tree<'s, 'a> {
    s: &'s Surface<'a>,
    boxes: Vec<Bx>,
    nodes: Vec<Node>,
}

impl Surface<'_> {
    #[inline]
    fn corners(&self, t: u32) -> [P; 3] {
        self.tris[t as usize].map(|v| self.positions[v as usize])
    }

    /// Triangles `s` and `t` (non-degenerate) share a point other than shared elements.
    fn intersect(&self, s: u32, t: u32) -> bool {
        // Corners are canonical already (see `find`): equal indices mean equal positions.
        triangles_meet(self.tris[s as usize], self.corners(s), self.tris[t as usize], self.corners(t))
    }

    /// Every intersecting pair of faces. Deterministic (sorted), whatever the thread count.
    pub fn find(mut self, shells: Option<&Shells>) -> Found {
        use rayon::prelude::*;
        let n = self.tris.len();
        if n < 2 {
            return Found { face_pairs: Vec::new(), misnested: shells.map(|_| 0) };
        }
        // Morton order of centroids within their bounding box.
        let cent: Vec<P> = (0..n as u32)
            .into_par_iter()
            .map(|t| {
                let c = self.corners(t);
                [(c[0][0] + c[1][0] + c[2][0]) / 3.0, (c[0][1] + c[1][1] + c[2][1]) / 3.0, (c[0][2] + c[1][2] + c[2][2]) / 3.0]
            })
            .collect();
        let mut lo = cent[0];
        let mut hi = cent[0];
        for c in &cent {
            for k in 0..3 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
        const BITS: u32 = 21;
        let cells = ((1u64 << BITS) - 1) as f64;
        let morton = |c: &P| -> u64 {
            let q: [u64; 3] = std::array::from_fn(|k| {
                let w = hi[k] - lo[k];
                if w > 0.0 {
                    ((c[k] - lo[k]) / w * cells).clamp(0.0, cells) as u64
                } else {
                    0
                }
            });
            let mut code = 0u64;
            for bit in (0..BITS as u64).rev() {
                for (k, qk) in q.iter().enumerate() {
                    code |= ((qk >> bit) & 1) << (3 * bit + 2 - k as u64);
                }
            }
            code
        };
        let mut keyed: Vec<(u64, u32)> = cent.par_iter().enumerate().map(|(t, c)| (morton(c), t as u32)).collect();
        drop(cent);
        keyed.par_sort_unstable();
        // Renumber corners to their position's representative: same positions, and sharing
        // is then a comparison of indices.
        self.tris = keyed.par_iter().map(|&(_, t)| self.tris[t as usize].map(|v| self.canon[v as usize])).collect();
        self.face = keyed.par_iter().map(|&(_, t)| self.face[t as usize]).collect();
        let codes: Vec<u64> = keyed.into_iter().map(|(c, _)| c).collect();
        let boxes: Vec<Bx> = (0..n as u32).into_par_iter().map(|t| Bx::of(&self.corners(t))).collect();
        let mut tree = Tree { s: &self, boxes, nodes: Vec::with_capacity(2 * n.div_ceil(LEAF_SIZE)) };
        tree.build(&codes, 0, n as u32);
        drop(codes);
        let mut face_pairs = tree.self_pairs(0, 0);
        face_pairs.sort_unstable();
        face_pairs.dedup();
        let misnested = match shells {
            Some(sh) if face_pairs.is_empty() => tree.misnested(sh),
            _ => None,
        };
        Found { face_pairs, misnested }
    }
}

impl Tree<'_, '_> {
    /// Shells whose orientation contradicts their nesting, or `None` when some shell could
    /// not be probed.
    fn misnested(&self, sh: &Shells) -> Option<usize> {
        let count = sh.volume_sign.len();
        if count < 2 {
            return Some(0);
        }
        let root = &self.nodes[0].bx;
        let span = (0..3).map(|k| (root.hi[k] as f64).abs().max((root.lo[k] as f64).abs())).fold(0.0, f64::max) * 4.0 + 1.0;
        // A few triangles of each shell, in index order.
        let mut probes: Vec<Vec<u32>> = vec![Vec::new(); count];
        for t in 0..self.s.tris.len() as u32 {
            let shell = sh.of_face[self.s.face[t as usize] as usize] as usize;
            if probes[shell].len() < PROBE_TRIANGLES {
                probes[shell].push(t);
            }
        }
        let mut bad = 0;
        for (shell, tris) in probes.iter().enumerate() {
            let w = tris.iter().find_map(|&t| {
                let c = self.s.corners(t);
                let p = [(c[0][0] + c[1][0] + c[2][0]) / 3.0, (c[0][1] + c[1][1] + c[2][1]) / 3.0, (c[0][2] + c[1][2] + c[2][2]) / 3.0];
                PROBES.iter().find_map(|d| self.winding(p, [p[0] + span * d[0], p[1] + span * d[1], p[2] + span * d[2]], shell as u32, sh.of_face))
            })?;
            let s = sh.volume_sign[shell];
            if !((w == 0 && s > 0) || (w == 1 && s < 0)) {
                bad += 1;
            }
        }
        Some(bad)
    }

    /// Winding number about `p` of every shell but `skip`, counted along the segment `p → q`
    /// (`q` outside the surface's box): each crossing adds +1 where the segment leaves a
    /// face's back side. `None` when the segment touches a face's edge, vertex or plane
    /// (exactly), so the count would be ambiguous.
    fn winding(&self, p: P, q: P, skip: u32, of_face: &[u32]) -> Option<i64> {
        let lo: P = std::array::from_fn(|k| p[k].min(q[k]));
        let hi: P = std::array::from_fn(|k| p[k].max(q[k]));
        let hits = |b: &Bx| (0..3).all(|k| (b.lo[k] as f64) <= hi[k] && lo[k] <= b.hi[k] as f64);
        let mut w = 0i64;
        let mut stack = vec![0u32];
        while let Some(id) = stack.pop() {
            let node = &self.nodes[id as usize];
            if !hits(&node.bx) {
                continue;
            }
            if node.kids[0] != u32::MAX {
                stack.extend(node.kids);
                continue;
            }
            for t in node.first..node.first + node.len {
                if of_face[self.s.face[t as usize] as usize] == skip || !hits(&self.boxes[t as usize]) {
                    continue;
                }
                let [a, b, c] = self.s.corners(t);
                let (sp, sq) = (o3(a, b, c, p), o3(a, b, c, q));
                if sp * sq > 0 {
                    continue;
                }
                if sp == 0 || sq == 0 {
                    return None;
                }
                let e = [o3(p, q, a, b), o3(p, q, b, c), o3(p, q, c, a)];
                if e.contains(&1) && e.contains(&-1) {
                    continue;
                }
                if e.contains(&0) {
                    return None;
                }
                // robust's orient3d is positive when the point is below the plane, the side
                // opposite the right-hand normal: the back of the face.
                w += sp as i64;
            }
        }
        Some(w)
    }

    /// Builds the node over triangles `first..end`, split where their Morton codes first
    /// differ (each node is one cell of the Morton octree, so its box stays compact), or in
    /// the middle when the codes are equal.
    fn build(&mut self, codes: &[u64], first: u32, end: u32) -> u32 {
        let id = self.nodes.len() as u32;
        self.nodes.push(Node { bx: self.boxes[first as usize], kids: [u32::MAX; 2], first, len: end - first });
        let bx = if (end - first) as usize <= LEAF_SIZE {
            self.boxes[first as usize..end as usize].iter().fold(self.boxes[first as usize], |b, x| b.union(x))
        } else {
            let (a, b) = (codes[first as usize], codes[end as usize - 1]);
            let mid = if a == b {
                first + (end - first) / 2
            } else {
                let prefix = (a ^ b).leading_zeros();
                first + codes[first as usize..end as usize].partition_point(|&c| (c ^ a).leading_zeros() > prefix) as u32
            };
            let l = self.build(codes, first, mid);
            let r = self.build(codes, mid, end);
            self.nodes[id as usize].kids = [l, r];
            self.nodes[l as usize].bx.union(&self.nodes[r as usize].bx)
        };
        self.nodes[id as usize].bx = bx;
        id
    }

    #[inline]
    fn record(&self, s: u32, t: u32, out: &mut Vec<(u32, u32)>) {
        if self.boxes[s as usize].overlaps(&self.boxes[t as usize]) && self.s.intersect(s, t) {
            let (f, g) = (self.s.face[s as usize], self.s.face[t as usize]);
            out.push((f.min(g), f.max(g)));
        }
    }

    /// Intersecting pairs inside the subtree `id`.
    fn self_pairs(&self, id: u32, depth: u32) -> Vec<(u32, u32)> {
        let node = &self.nodes[id as usize];
        if node.kids[0] == u32::MAX {
            let mut out = Vec::new();
            for s in node.first..node.first + node.len {
                for t in s + 1..node.first + node.len {
                    self.record(s, t, &mut out);
                }
            }
            return out;
        }
        let [l, r] = node.kids;
        if depth < PARALLEL_DEPTH {
            let (mut a, (mut b, mut c)) = rayon::join(|| self.self_pairs(l, depth + 1), || rayon::join(|| self.self_pairs(r, depth + 1), || self.cross_pairs(l, r, depth + 1)));
            a.append(&mut b);
            a.append(&mut c);
            a
        } else {
            let mut out = self.self_pairs(l, depth + 1);
            out.extend(self.self_pairs(r, depth + 1));
            out.extend(self.cross_pairs(l, r, depth + 1));
            out
        }
    }

    /// Intersecting pairs with one triangle in subtree `x` and the other in subtree `y`.
    fn cross_pairs(&self, x: u32, y: u32, depth: u32) -> Vec<(u32, u32)> {
        let (a, b) = (&self.nodes[x as usize], &self.nodes[y as usize]);
        if !a.bx.overlaps(&b.bx) {
            return Vec::new();
        }
        let (a_leaf, b_leaf) = (a.kids[0] == u32::MAX, b.kids[0] == u32::MAX);
        if a_leaf && b_leaf {
            let mut out = Vec::new();
            for s in a.first..a.first + a.len {
                if !self.boxes[s as usize].overlaps(&b.bx) {
                    continue;
                }
                for t in b.first..b.first + b.len {
                    self.record(s, t, &mut out);
                }
            }
            return out;
        }
        // Split the larger run (a leaf cannot split).
        let (split, keep, split_x) = if b_leaf || (!a_leaf && a.len >= b.len) { (a, y, true) } else { (b, x, false) };
        let [k0, k1] = split.kids;
        let go = |k: u32| if split_x { self.cross_pairs(k, keep, depth + 1) } else { self.cross_pairs(keep, k, depth + 1) };
        if depth < PARALLEL_DEPTH {
            let (mut p, mut q) = rayon::join(|| go(k0), || go(k1));
            p.append(&mut q);
            p
        } else {
            let mut p = go(k0);
            p.extend(go(k1));
            p
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_and_separate() {
        let a = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]];
        // Pierces a's interior.
        assert!(tri_tri(a, [[0.5, 0.5, -1.0], [0.5, 0.5, 1.0], [1.5, 1.5, 1.0]]));
        // Above it.
        assert!(!tri_tri(a, [[0.5, 0.5, 0.1], [0.5, 0.6, 1.0], [1.5, 1.5, 1.0]]));
        // Touches it at one vertex inside.
        assert!(tri_tri(a, [[0.5, 0.5, 0.0], [0.5, 0.6, 1.0], [1.5, 1.5, 1.0]]));
        // Passes the hypotenuse just outside.
        assert!(!tri_tri(a, [[1.1, 1.1, -1.0], [1.1, 1.1, 1.0], [3.0, 3.0, 0.0]]));
        // Coplanar overlap, coplanar apart, coplanar edge touch.
        assert!(tri_tri(a, [[0.5, 0.5, 0.0], [3.0, 0.5, 0.0], [0.5, 3.0, 0.0]]));
        assert!(!tri_tri(a, [[1.5, 1.5, 0.0], [3.0, 1.5, 0.0], [1.5, 3.0, 0.0]]));
        assert!(tri_tri(a, [[1.0, 1.0, 0.0], [3.0, 1.0, 0.0], [1.0, 3.0, 0.0]]));
        // One edge lies in the other's plane, crossing it.
        assert!(tri_tri(a, [[-1.0, 0.5, 0.0], [3.0, 0.5, 0.0], [1.0, 0.5, 1.0]]));
    }

    #[test]
    fn adjacent_pairs() {
        let (a, b) = ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]);
        // Coplanar, opposite sides of the shared edge: a flat quad's two halves.
        assert!(!edge_adjacent(a, b, [0.0, 1.0, 0.0], [1.0, -1.0, 0.0]));
        // Coplanar, same side: folded flat.
        assert!(edge_adjacent(a, b, [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]));
        // Dihedral: never beyond the edge.
        assert!(!edge_adjacent(a, b, [0.0, 1.0, 0.0], [0.5, 0.5, 0.01]));
        // A fan around a: neighbouring sectors, then overlapping sectors.
        let c = [0.0, 1.0, 0.0];
        assert!(!vertex_adjacent(a, b, c, [-1.0, 0.0, 0.0], [-1.0, -1.0, 0.0]));
        assert!(vertex_adjacent(a, b, c, [1.0, 1.0, 0.0], [2.0, 3.0, 0.0]));
        // Opposite rays through a (a bow tie) meet only at a.
        assert!(!vertex_adjacent(a, b, c, [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]));
        // Not coplanar: crossing the opposite edge, and folding away.
        assert!(vertex_adjacent(a, [2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [1.0, 1.0, -1.0], [1.0, 1.0, 1.0]));
        assert!(!vertex_adjacent(a, [2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [1.0, 1.0, 1.0], [-1.0, 1.0, 1.0]));
    }
}
