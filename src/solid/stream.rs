//! Streamed boundaries of single-layer solids, generated band by band and checked as they pass.
//!
//! Owns [`StreamSolid`] (the boundary of an object `[axis, r]` or scene `[r, R]` solid on a
//! quad or triangle listing with fanned caps, produced a band of rows at a time),
//! [`BandFaces`] (one band's faces) and [`StreamCheck`] (validity in one pass over the faces, in
//! memory independent of the row count).
//!
//! [`StreamSolid`] produces the vertices, faces, tags and order that [`super::assemble`] and
//! [`crate::mesh::PolyMesh::compact`] give for the same solid, so a streamed file is, byte for
//! byte, the file the in-memory path writes (`tests/stream.rs` compares them). Nothing here
//! holds a whole mesh: a band needs its rows' radii, and the closing faces need the first and
//! last rows and the two end columns.
//!
//! **The check.** [`StreamCheck`] does not trust the generator: it takes the faces as they are
//! written and keeps, for every vertex, its *link*, the `(predecessor, successor)` pairs of the
//! faces' corners there. A polygon mesh without degenerate faces is a closed, oriented,
//! edge- and vertex-manifold surface exactly when every vertex's link is one closed cycle in
//! which each neighbour comes once as a predecessor and once as a successor. A vertex's corners
//! all arrive within two consecutive bands, except on the grid's border rows and columns, whose
//! links wait for the caps and walls at the end (memory: the border, `O(rows + cols)`). The
//! same pass counts vertices, edges and faces (Euler), components (two-row labelling, as in
//! image connected-component labelling), the signed volume and area (the polygons fanned from
//! their first vertex, as [`super::validity::analyze`] measures them) and zero-area faces.
//! Self-intersection is not tested, as the in-memory gate does not test it for these kinds (the
//! construction rules it out: docs/DESIGN.md, "Embedding").

use super::validity::{Condition, MeshReport};
use crate::geometry::CylFrame;
use crate::grid::{CellIdx, Closure, GridSpec, Sampling};
use crate::mesh::FaceTag;
use crate::topology::{MeshKind, Topology};
use std::collections::HashMap;

/// Which single-layer solid is streamed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StreamMode {
    /// `[axis, r]`: the wedge to the axis (object on the turntable).
    Object,
    /// `[r, R]`: between the measured surface and the cut-off cylinder of radius `R`.
    Scene {
        /// The cut-off radius.
        cutoff: f64,
    },
}

/// What the streamed path cannot build (the in-memory path builds it).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StreamError {
    /// The listing is not band-local.
    #[error("mesh kind '{kind}' is not streamed (its faces span the whole listing): use quad, tri or tri-alt, or the in-memory path")]
    Kind {
        /// The kind asked for.
        kind: &'static str,
    },
    /// A watermarked listing (hexagon slots) is not band-local either.
    #[error("a watermarked listing is not streamed")]
    Watermark,
    /// Scene mode needs a finite positive cut-off.
    #[error("the scene cut-off radius must be finite and positive, got {value}")]
    Cutoff {
        /// Value given.
        value: f64,
    },
    /// The frame was built for another grid.
    #[error("internal error: the frame has {frame_rows} rows for a grid of {rows}")]
    Frame {
        /// Rows of the frame.
        frame_rows: usize,
        /// Rows of the grid.
        rows: usize,
    },
}

/// One band's faces: polygons over global vertex ids, with their tags.
#[derive(Clone, Debug, Default)]
pub struct BandFaces {
    /// Corner ids, face after face.
    pub indices: Vec<u32>,
    /// Sides of each face (3 or 4).
    pub sides: Vec<u8>,
    /// Tag of each face ([`FaceTag::Sheet`], [`FaceTag::Cap`] or [`FaceTag::Wall`]).
    pub tags: Vec<FaceTag>,
}

impl BandFaces {
    /// Empties the buffer, keeping its capacity.
    pub fn clear(&mut self) {
        self.indices.clear();
        self.sides.clear();
        self.tags.clear();
    }
    /// Appends a face.
    #[inline]
    pub fn push(&mut self, f: &[u32], tag: FaceTag) {
        self.indices.extend_from_slice(f);
        self.sides.push(f.len() as u8);
        self.tags.push(tag);
    }
    /// Number of faces.
    pub fn len(&self) -> usize {
        self.sides.len()
    }
    /// True when there is no face.
    pub fn is_empty(&self) -> bool {
        self.sides.is_empty()
    }
    /// The faces in order, with their tags.
    pub fn iter(&self) -> impl Iterator<Item = (&[u32], FaceTag)> + '_ {
        let mut at = 0usize;
        self.sides.iter().zip(&self.tags).map(move |(&s, &t)| {
            let f = &self.indices[at..at + s as usize];
            at += s as usize;
            (f, t)
        })
    }
}

/// The streamed boundary of a single-layer solid.
#[derive(Clone, Debug)]
pub struct StreamSolid {
    topo: Topology,
    frame: CylFrame,
    mode: StreamMode,
}

impl StreamSolid {
    /// The boundary of `mode`'s solid on `topo`'s grid, placed by `frame`.
    pub fn new(topo: &Topology, frame: CylFrame, mode: StreamMode) -> Result<Self, StreamError> {
        if !matches!(topo.kind(), MeshKind::Quad | MeshKind::Tri | MeshKind::TriAlt) {
            return Err(StreamError::Kind { kind: topo.kind().name() });
        }
        if topo.is_watermarked() {
            return Err(StreamError::Watermark);
        }
        if let StreamMode::Scene { cutoff } = mode {
            if !(cutoff.is_finite() && cutoff > 0.0) {
                return Err(StreamError::Cutoff { value: cutoff });
            }
        }
        if frame.rows() != topo.grid().rows() {
            return Err(StreamError::Frame { frame_rows: frame.rows(), rows: topo.grid().rows() });
        }
        Ok(StreamSolid { topo: topo.clone(), frame, mode })
    }
    /// The grid.
    pub fn grid(&self) -> &GridSpec {
        self.topo.grid()
    }
    /// The listing.
    pub fn topology(&self) -> &Topology {
        &self.topo
    }
    /// The frame.
    pub fn frame(&self) -> &CylFrame {
        &self.frame
    }
    /// The mode.
    pub fn mode(&self) -> StreamMode {
        self.mode
    }
    fn samples(&self) -> usize {
        self.grid().samples()
    }
    fn sector(&self) -> bool {
        self.grid().closure() == Closure::Sector
    }
    /// Vertices of the boundary: the measured sheet's samples (ids `0..samples`), then the
    /// axis points the faces use (object: rows 0 and `rows − 1` on a full turn, every row on
    /// a sector) or the cut-off sheet (scene, ids `samples..2·samples`).
    pub fn vertex_count(&self) -> usize {
        let (n, rows) = (self.samples(), self.grid().rows());
        match self.mode {
            StreamMode::Object if self.sector() => n + rows,
            StreamMode::Object => n + 2,
            StreamMode::Scene { .. } => 2 * n,
        }
    }
    /// Id of row `i`'s axis point (object mode; only rows the faces use).
    #[inline]
    fn axis_id(&self, i: usize) -> u32 {
        let n = self.samples();
        if self.sector() {
            (n + i) as u32
        } else if i == 0 {
            n as u32
        } else {
            (n + 1) as u32
        }
    }
    /// The rows whose axis points are vertices, in id order.
    pub fn axis_rows(&self) -> Vec<usize> {
        let rows = self.grid().rows();
        match self.mode {
            StreamMode::Scene { .. } => Vec::new(),
            StreamMode::Object if self.sector() => (0..rows).collect(),
            StreamMode::Object => vec![0, rows - 1],
        }
    }
    fn sheet_faces_per_cell(&self) -> usize {
        if self.topo.kind() == MeshKind::Quad {
            1
        } else {
            2
        }
    }
    /// Polygons of the boundary.
    pub fn polygon_count(&self) -> usize {
        let sheets = if matches!(self.mode, StreamMode::Scene { .. }) { 2 } else { 1 };
        sheets * self.grid().cells() * self.sheet_faces_per_cell() + self.closing_count()
    }
    fn closing_count(&self) -> usize {
        let g = self.grid();
        2 * g.cell_cols() + if self.sector() { 2 * (g.rows() - 1) } else { 0 }
    }
    /// Triangles of the triangulated boundary.
    pub fn triangle_count(&self) -> usize {
        let g = self.grid();
        let sheets = if matches!(self.mode, StreamMode::Scene { .. }) { 2 } else { 1 };
        let sheet = sheets * g.cells() * 2;
        // Caps: triangles (object) or quads (scene); walls: quads.
        let caps = 2 * g.cell_cols() * if sheets == 2 { 2 } else { 1 };
        let walls = if self.sector() { 2 * (g.rows() - 1) * 2 } else { 0 };
        sheet + caps + walls
    }
    /// Polygon count by side count, as [`MeshReport::faces_by_sides`] lists it.
    pub fn faces_by_sides(&self) -> Vec<(usize, usize)> {
        let g = self.grid();
        let sheets = if matches!(self.mode, StreamMode::Scene { .. }) { 2 } else { 1 };
        let mut h = std::collections::BTreeMap::new();
        let sheet_sides = if self.topo.kind() == MeshKind::Quad { 4 } else { 3 };
        *h.entry(sheet_sides).or_insert(0) += sheets * g.cells() * self.sheet_faces_per_cell();
        *h.entry(if sheets == 2 { 4 } else { 3 }).or_insert(0) += 2 * g.cell_cols();
        if self.sector() {
            *h.entry(4).or_insert(0) += 2 * (g.rows() - 1);
        }
        h.into_iter().filter(|&(_, c)| c > 0).collect()
    }

    /// Appends the faces of the measured-side sheet on cell rows `cells` (the outer sheet in
    /// object mode, facing out; in scene mode the cut-off sheet, ids `samples + v`).
    pub fn outer_faces(&self, cells: std::ops::Range<usize>, out: &mut BandFaces) {
        let base = match self.mode {
            StreamMode::Object => 0,
            StreamMode::Scene { .. } => self.samples() as u32,
        };
        let g = *self.grid();
        let mut buf = [0u32; 4];
        for i in cells {
            for j in 0..g.cell_cols() {
                self.topo.cell_faces_of(CellIdx { i: i as u32, j: j as u32 }, |f| {
                    for (k, &v) in f.iter().enumerate() {
                        buf[k] = base + v;
                    }
                    out.push(&buf[..f.len()], FaceTag::Sheet);
                });
            }
        }
    }
    /// Appends the inner sheet's faces on cell rows `cells` (scene mode only: the measured
    /// surface, facing the axis), each face reversed keeping its first vertex (so a quad's fan
    /// diagonal, and the volume convention, is the same on both sheets).
    pub fn inner_faces(&self, cells: std::ops::Range<usize>, out: &mut BandFaces) {
        if self.mode == StreamMode::Object {
            return;
        }
        let g = *self.grid();
        let mut buf = [0u32; 4];
        for i in cells {
            for j in 0..g.cell_cols() {
                self.topo.cell_faces_of(CellIdx { i: i as u32, j: j as u32 }, |f| {
                    let s = f.len();
                    buf[0] = f[0];
                    for k in 1..s {
                        buf[k] = f[s - k];
                    }
                    out.push(&buf[..s], FaceTag::Sheet);
                });
            }
        }
    }
    /// Appends the closing faces in the in-memory order: the bottom cap, the top cap, then on a
    /// sector the first column's wall and the last column's.
    pub fn closing_faces(&self, out: &mut BandFaces) {
        let g = *self.grid();
        let (rows, cols, cc) = (g.rows(), g.cols(), g.cell_cols());
        let n = self.samples() as u32;
        let scene = matches!(self.mode, StreamMode::Scene { .. });
        let v = |i: usize, j: usize| (i * cols + j) as u32;
        // Outer (measured in object mode, cut-off in scene mode) and inner side of a sample.
        let outer = |x: u32| if scene { n + x } else { x };
        let inner = |x: u32, i: usize| if scene { x } else { self.axis_id(i) };
        let face = |a: u32, ia: usize, b: u32, ib: usize, tag: FaceTag, out: &mut BandFaces| {
            let (xa, xb) = (inner(a, ia), inner(b, ib));
            if xa == xb {
                out.push(&[outer(b), outer(a), xa], tag);
            } else {
                out.push(&[outer(b), outer(a), xa, xb], tag);
            }
        };
        let top = rows - 1;
        for j in 0..cc {
            face(v(0, j), 0, v(0, (j + 1) % cols), 0, FaceTag::Cap, out);
        }
        // The top row's edges run right to left: chained from column 0 on a full turn
        // (0, cc−1, …, 1), from the last cell on a sector.
        let order: Vec<usize> = if self.sector() { (0..cc).rev().collect() } else { std::iter::once(0).chain((1..cc).rev()).collect() };
        for j in order {
            face(v(top, (j + 1) % cols), top, v(top, j), top, FaceTag::Cap, out);
        }
        if self.sector() {
            let wall = if g.sampling() == Sampling::Sequential { FaceTag::Wall } else { FaceTag::Sheet };
            let last = cols - 1;
            for i in (0..rows - 1).rev() {
                face(v(i + 1, 0), i + 1, v(i, 0), i, wall, out);
            }
            for i in 0..rows - 1 {
                face(v(i, last), i, v(i + 1, last), i + 1, wall, out);
            }
        }
    }

    /// The position of sample `(i, j)` at radius `r`.
    #[inline]
    pub fn point(&self, i: usize, j: usize, r: f64) -> [f64; 3] {
        self.frame.point(i, j, r)
    }
    /// The second-sheet radius of every sample in scene mode (the cut-off), else `None`.
    pub fn cutoff(&self) -> Option<f64> {
        match self.mode {
            StreamMode::Scene { cutoff } => Some(cutoff),
            StreamMode::Object => None,
        }
    }
}

/// Where a band's face corners are: positions of vertex rows `first..first + rows` of both
/// sheets, and the axis points.
pub struct BandGeometry<'a> {
    /// First vertex row held.
    pub first: usize,
    /// Columns.
    pub cols: usize,
    /// Samples of the grid (the id offset of the second sheet in scene mode).
    pub samples: usize,
    /// Measured-sheet positions of the rows held, row-major.
    pub measured: &'a [[f64; 3]],
    /// Scene: cut-off-sheet positions of the same rows; object: empty.
    pub other: &'a [[f64; 3]],
    /// Object: the axis points by vertex id offset (`id − samples`); scene: empty.
    pub axis: &'a [[f64; 3]],
    /// Object mode (ids ≥ samples are axis points).
    pub object: bool,
}

/// Where vertices are, by id: a band's rows ([`BandGeometry`]) or any set of vertices (a map,
/// for the closing faces).
pub trait Positions {
    /// The position of vertex `id`, or `None` when not held.
    fn get(&self, id: u32) -> Option<[f64; 3]>;
}

impl Positions for HashMap<u32, [f64; 3]> {
    #[inline]
    fn get(&self, id: u32) -> Option<[f64; 3]> {
        HashMap::get(self, &id).copied()
    }
}

impl Positions for BandGeometry<'_> {
    /// The position of vertex `id`, or `None` when the band does not hold it.
    #[inline]
    fn get(&self, id: u32) -> Option<[f64; 3]> {
        let id = id as usize;
        let lo = self.first * self.cols;
        if id < self.samples {
            return self.measured.get(id.checked_sub(lo)?).copied();
        }
        let k = id - self.samples;
        if self.object {
            self.axis.get(k).copied()
        } else {
            self.other.get(k.checked_sub(lo)?).copied()
        }
    }
}

/// One corner of a face at a vertex: the previous and the next vertex of the face.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Corner {
    prev: u32,
    next: u32,
}

/// Corners a live vertex holds inline; more (a vertex no valid listing here makes) go to the
/// general store.
const SLOT_CORNERS: usize = 8;

/// The corners met so far at a vertex of the live rows.
#[derive(Clone, Copy, Debug, Default)]
struct Slot {
    n: u8,
    /// Corners beyond the inline ones went to the general store.
    spilled: bool,
    label: u32,
    c: [Corner; SLOT_CORNERS],
}

/// The corners met at a vertex outside the live rows (border rows and columns, axis points,
/// anything unexpected).
#[derive(Clone, Debug, Default)]
struct Link {
    corners: Vec<Corner>,
    label: u32,
}

/// What a finished vertex's link says.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct LinkDefects {
    /// Distinct neighbours with a higher id (edges counted once).
    edges_up: usize,
    boundary: usize,
    non_manifold: usize,
    misoriented: usize,
    pinched: bool,
}

/// The common case, cheaply: predecessors distinct, successors distinct, and one cycle
/// through every corner. Then every neighbour comes once each way and the vertex is manifold.
#[inline]
fn single_cycle(corners: &[Corner]) -> bool {
    let k = corners.len();
    if k == 0 || k > 16 {
        return false;
    }
    for a in 0..k {
        for b in a + 1..k {
            if corners[a].prev == corners[b].prev || corners[a].next == corners[b].next {
                return false;
            }
        }
    }
    // Walk the fan from corner 0: it must come back to corner 0 after exactly k corners.
    let mut cur = 0usize;
    for step in 1..=k {
        let next = corners[cur].next;
        match corners.iter().position(|c| c.prev == next) {
            Some(0) => return step == k,
            Some(i) => cur = i,
            None => return false,
        }
    }
    false
}

fn link_defects(v: u32, corners: &[Corner], scratch: &mut Vec<(u32, u8, u8)>) -> LinkDefects {
    if single_cycle(corners) {
        let up = corners.iter().filter(|c| c.prev > v).count();
        return LinkDefects { edges_up: up, ..LinkDefects::default() };
    }
    if corners.len() > 16 {
        return link_defects_wide(v, corners);
    }
    // Per neighbour: times it comes as a successor and as a predecessor.
    scratch.clear();
    for c in corners {
        for (w, succ) in [(c.next, true), (c.prev, false)] {
            match scratch.iter_mut().find(|e| e.0 == w) {
                Some(e) if succ => e.1 = e.1.saturating_add(1),
                Some(e) => e.2 = e.2.saturating_add(1),
                None => scratch.push((w, succ as u8, (!succ) as u8)),
            }
        }
    }
    let (mut d, perm) = classify(v, scratch.iter().map(|&(w, s, p)| (w, s as u32, p as u32)));
    // Each neighbour once each way but not one cycle: several fans meet here.
    d.pinched = perm && !corners.is_empty();
    d
}

/// The edges to `v`'s neighbours, from how often each neighbour `w` comes as a successor `s`
/// and as a predecessor `p`: once each way is a manifold, oriented edge; once only a boundary;
/// twice one way misoriented; more non-manifold (each edge counted at its lower end). Also
/// whether every neighbour came once each way (the link is a permutation).
fn classify(v: u32, counts: impl Iterator<Item = (u32, u32, u32)>) -> (LinkDefects, bool) {
    let mut d = LinkDefects::default();
    let mut perm = true;
    for (w, s, p) in counts {
        if w > v {
            d.edges_up += 1;
            match (s + p, s, p) {
                (1, _, _) => d.boundary += 1,
                (2, 1, 1) => {}
                (2, _, _) => d.misoriented += 1,
                _ => d.non_manifold += 1,
            }
        }
        perm &= s == 1 && p == 1;
    }
    (d, perm)
}

/// [`link_defects`] for a vertex of high degree (an axis point at the centre of a cap fan).
fn link_defects_wide(v: u32, corners: &[Corner]) -> LinkDefects {
    let mut count: HashMap<u32, (u32, u32)> = HashMap::with_capacity(2 * corners.len());
    for c in corners {
        count.entry(c.next).or_default().0 += 1;
        count.entry(c.prev).or_default().1 += 1;
    }
    let (mut d, perm) = classify(v, count.iter().map(|(&w, &(s, p))| (w, s, p)));
    if perm {
        let next: HashMap<u32, u32> = corners.iter().map(|c| (c.prev, c.next)).collect();
        let mut cur = corners[0].next;
        let mut steps = 1;
        while cur != corners[0].prev && steps <= corners.len() {
            cur = next[&cur];
            steps += 1;
        }
        d.pinched = steps != corners.len();
    }
    d
}

/// Options of [`StreamCheck`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StreamCheckOptions {
    /// As [`super::validity::AnalyzeOptions::zero_area_tolerance`]: a face is zero-area when
    /// twice its vector area is at most this times the bounding-box diagonal times its longest
    /// edge. Default [`super::validity::ZERO_AREA_TOLERANCE`].
    pub zero_area_tolerance: f64,
}

impl Default for StreamCheckOptions {
    fn default() -> Self {
        StreamCheckOptions { zero_area_tolerance: super::validity::ZERO_AREA_TOLERANCE }
    }
}

/// The geometric half of the check, per face and order-free, so bands measure their own
/// faces in parallel and the sums are merged: signed volume and area (fanned from the first
/// corner, the polygons' convention), the float32 rounding moment, the bounding box, the
/// thinnest faces, and faces that cannot be measured (a repeated corner, a corner not held or
/// not finite).
#[derive(Clone, Debug)]
pub struct FaceMeasures {
    faces: usize,
    corners: usize,
    degenerate: usize,
    non_finite: usize,
    /// Six times the signed volume.
    volume6: f64,
    area: f64,
    /// `Σ_faces Σ_axis max|x_axis|·|A_axis|`.
    moment: f64,
    /// Bounding box of the measured corners (empty: `lo > hi`).
    lo: [f64; 3],
    hi: [f64; 3],
    /// The thinnest faces' `(2A / longest edge)²`, decided against the bounding box at the end.
    thin: Vec<f64>,
}

impl Default for FaceMeasures {
    fn default() -> Self {
        FaceMeasures { faces: 0, corners: 0, degenerate: 0, non_finite: 0, volume6: 0.0, area: 0.0, moment: 0.0, lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3], thin: Vec::new() }
    }
}

impl FaceMeasures {
    /// Measures `faces`, whose corners `pos` holds; ids at or beyond `vertices` are defects.
    pub fn of<P: Positions>(faces: &BandFaces, pos: &P, vertices: usize) -> Self {
        let mut m = FaceMeasures::default();
        for (f, _) in faces.iter() {
            m.add(f, pos, vertices);
        }
        m
    }
    fn add<P: Positions>(&mut self, f: &[u32], pos: &P, vertices: usize) {
        self.faces += 1;
        self.corners += f.len();
        let n = f.len();
        let mut p = [[0.0f64; 3]; 4];
        let mut ok = (3..=4).contains(&n);
        for k in 0..n.min(4) {
            match pos.get(f[k]).filter(|_| (f[k] as usize) < vertices) {
                Some(q) if q.iter().all(|x| x.is_finite()) => p[k] = q,
                Some(_) => {
                    self.non_finite += 1;
                    ok = false;
                }
                None => ok = false,
            }
        }
        for a in 0..n {
            for b in a + 1..n {
                ok &= f[a] != f[b];
            }
        }
        if ok {
            self.measure(&p[..n]);
        } else {
            self.degenerate += 1;
        }
    }
    /// Adds another band's measures.
    pub fn merge(&mut self, o: &FaceMeasures) {
        self.faces += o.faces;
        self.corners += o.corners;
        self.degenerate += o.degenerate;
        self.non_finite += o.non_finite;
        self.volume6 += o.volume6;
        self.area += o.area;
        self.moment += o.moment;
        for d in 0..3 {
            self.lo[d] = self.lo[d].min(o.lo[d]);
            self.hi[d] = self.hi[d].max(o.hi[d]);
        }
        self.thin.extend_from_slice(&o.thin);
        self.thin.sort_by(f64::total_cmp);
        self.thin.truncate(64);
    }
    fn keep_thinnest(&mut self) {
        if self.thin.len() >= 256 {
            self.thin.sort_by(f64::total_cmp);
            self.thin.truncate(64);
        }
    }
    /// Volume, area, rounding moment, bounding box and thinness of a face with valid corners.
    #[inline]
    fn measure(&mut self, p: &[[f64; 3]]) {
        let n = p.len();
        let (mut lo, mut hi) = (self.lo, self.hi);
        let mut reach = [0.0f64; 3];
        let mut longest2 = 0.0f64;
        let mut prev = p[n - 1];
        for q in p {
            let e = sub(*q, prev);
            longest2 = longest2.max(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
            for d in 0..3 {
                reach[d] = reach[d].max(q[d].abs());
                lo[d] = lo[d].min(q[d]);
                hi[d] = hi[d].max(q[d]);
            }
            prev = *q;
        }
        self.lo = lo;
        self.hi = hi;
        let a = p[0];
        let mut vx = [0.0f64; 3];
        let (mut v6, mut area2, mut moment2) = (0.0, 0.0, 0.0);
        for k in 1..n - 1 {
            // a·((b − a) × (c − a)) = a·(b × c): the tetrahedron to the origin, from the cross
            // product the area needs anyway.
            let cr = cross(sub(p[k], a), sub(p[k + 1], a));
            v6 += a[0] * cr[0] + a[1] * cr[1] + a[2] * cr[2];
            area2 += norm(cr);
            moment2 += reach[0] * cr[0].abs() + reach[1] * cr[1].abs() + reach[2] * cr[2].abs();
            vx = [vx[0] + cr[0], vx[1] + cr[1], vx[2] + cr[2]];
        }
        self.volume6 += v6;
        self.area += 0.5 * area2;
        self.moment += 0.5 * moment2;
        // Thinness (2A / longest edge), squared: only the thinnest faces are kept, compared
        // without a division first.
        let vx2 = vx[0] * vx[0] + vx[1] * vx[1] + vx[2] * vx[2];
        if !(vx2.is_finite() && longest2.is_finite()) {
            self.degenerate += 1;
            return;
        }
        // `thin[..64]` is sorted once there are 64, so `thin[63]` is the 64th thinnest.
        if self.thin.len() < 64 {
            self.thin.push(vx2 / longest2.max(f64::MIN_POSITIVE));
            if self.thin.len() == 64 {
                self.thin.sort_by(f64::total_cmp);
            }
        } else if vx2 < self.thin[63] * longest2 {
            self.thin.push(vx2 / longest2.max(f64::MIN_POSITIVE));
            self.keep_thinnest();
        }
    }

    /// `Σ_faces Σ_axis max|x_axis|·|A_axis|`: times the relative rounding of a float format,
    /// a first-order bound on the volume change storing the vertices in it causes.
    pub fn rounding_moment(&self) -> f64 {
        self.moment
    }
}

/// The streaming validity check (see the module docs). Feed it every face once: the sheets in
/// bands of ascending vertex rows ([`StreamCheck::band`]), then the closing faces
/// ([`StreamCheck::closing`]), then [`StreamCheck::finish`].
///
/// It uses the grid only to know when a vertex can get no more corners: the rows below a band's
/// last row, once the band is fed, except the border (first and last rows, a sector's end
/// columns, axis points), which waits for the closing faces. A face fed out of that order
/// leaves a vertex finished with a partial link, which is a defect, never trusted.
pub struct StreamCheck {
    rows: usize,
    cols: usize,
    vertices: usize,
    sector: bool,
    opts: StreamCheckOptions,
    /// Live rows `win_lo..win_lo + win_rows` of the sheet whose ids start at `sheet_base`.
    win: Vec<Slot>,
    win_lo: usize,
    win_rows: usize,
    sheet_base: u32,
    /// Links that wait for the closing faces, and any corner outside the live rows.
    border: HashMap<u32, Link>,
    /// Union-find over component labels; compacted when it outgrows the live vertices.
    labels: Vec<u32>,
    finished_components: usize,
    measures: FaceMeasures,
    used: usize,
    edges: usize,
    defects: LinkDefects,
    pinched: usize,
    scratch: Vec<(u32, u8, u8)>,
}

impl StreamCheck {
    /// A check for `solid`'s boundary.
    pub fn new(solid: &StreamSolid, opts: StreamCheckOptions) -> Self {
        let g = solid.grid();
        StreamCheck {
            rows: g.rows(),
            cols: g.cols(),
            vertices: solid.vertex_count(),
            sector: g.closure() == Closure::Sector,
            opts,
            win: Vec::new(),
            win_lo: 0,
            win_rows: 0,
            sheet_base: 0,
            border: HashMap::new(),
            labels: Vec::new(),
            finished_components: 0,
            measures: FaceMeasures::default(),
            used: 0,
            edges: 0,
            defects: LinkDefects::default(),
            pinched: 0,
            scratch: Vec::new(),
        }
    }

    fn find(&mut self, mut x: u32) -> u32 {
        while self.labels[x as usize] != x {
            let p = self.labels[self.labels[x as usize] as usize];
            self.labels[x as usize] = p;
            x = p;
        }
        x
    }
    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.labels[ra.max(rb) as usize] = ra.min(rb);
        }
    }
    fn new_label(&mut self) -> u32 {
        let l = self.labels.len() as u32;
        self.labels.push(l);
        l
    }

    /// The live slot of vertex `v`, if it is on a live row of the current sheet.
    #[inline]
    fn slot_of(&self, v: u32) -> Option<usize> {
        let k = (v as usize).checked_sub(self.sheet_base as usize)?;
        let k = k.checked_sub(self.win_lo * self.cols)?;
        (k < self.win_rows * self.cols && (v as usize) < self.vertices).then_some(k)
    }

    fn add_face(&mut self, f: &[u32]) {
        let n = f.len();
        // Corners, and each corner's component label (u32::MAX: none yet).
        let mut labels = [u32::MAX; 4];
        let mut where_ = [usize::MAX; 4];
        for k in 0..n {
            let v = f[k];
            let c = Corner { prev: f[(k + n - 1) % n], next: f[(k + 1) % n] };
            match self.slot_of(v) {
                Some(s) if (self.win[s].n as usize) < SLOT_CORNERS && !self.win[s].spilled => {
                    let slot = &mut self.win[s];
                    slot.c[slot.n as usize] = c;
                    slot.n += 1;
                    if k < 4 {
                        labels[k] = slot.label;
                        where_[k] = s;
                    }
                }
                Some(s) => {
                    // More corners than any listing here gives: keep them all, in the store.
                    let slot = self.win[s];
                    let link = self.border.entry(v).or_insert_with(|| Link { corners: Vec::new(), label: slot.label });
                    link.corners.extend_from_slice(&slot.c[..slot.n as usize]);
                    link.corners.push(c);
                    self.win[s].n = 0;
                    self.win[s].spilled = true;
                    if k < 4 {
                        labels[k] = link.label;
                    }
                }
                None => {
                    let link = self.border.entry(v).or_insert_with(|| Link { corners: Vec::new(), label: u32::MAX });
                    link.corners.push(c);
                    if k < 4 {
                        labels[k] = link.label;
                    }
                }
            }
        }
        // Components: a face's corners are one component. A corner without a label takes the
        // face's (so a sweep over the grid makes few labels); different labels are united.
        let m = n.min(4);
        let first = labels[..m].iter().copied().find(|&l| l != u32::MAX).unwrap_or_else(|| self.new_label());
        for k in 0..m {
            if labels[k] == u32::MAX {
                if where_[k] != usize::MAX {
                    self.win[where_[k]].label = first;
                } else if let Some(x) = self.border.get_mut(&f[k]) {
                    x.label = first;
                }
            } else if labels[k] != first {
                self.union(first, labels[k]);
            }
        }
    }

    fn count_vertex(&mut self, v: u32, corners: &[Corner]) {
        let d = link_defects(v, corners, &mut self.scratch);
        self.count(d);
    }

    #[inline]
    fn count(&mut self, d: LinkDefects) {
        self.used += 1;
        self.edges += d.edges_up;
        self.defects.boundary += d.boundary;
        self.defects.non_manifold += d.non_manifold;
        self.defects.misoriented += d.misoriented;
        self.pinched += d.pinched as usize;
    }

    /// Finishes the live slots of rows `rows` (absolute rows of the current sheet): border
    /// vertices move to the store, the others are counted.
    fn finish_rows(&mut self, rows: std::ops::Range<usize>) {
        let cols = self.cols;
        for i in rows {
            let Some(r) = i.checked_sub(self.win_lo).filter(|&r| r < self.win_rows) else { continue };
            let border_row = i == 0 || i + 1 == self.rows;
            for j in 0..cols {
                let s = r * cols + j;
                let (n, spilled, label) = (self.win[s].n as usize, self.win[s].spilled, self.win[s].label);
                if n == 0 && !spilled {
                    continue;
                }
                self.win[s].n = 0;
                self.win[s].spilled = false;
                let v = self.sheet_base + (i * cols + j) as u32;
                if border_row || (self.sector && (j == 0 || j + 1 == cols)) {
                    let corners = self.win[s].c;
                    let link = self.border.entry(v).or_insert_with(|| Link { corners: Vec::new(), label });
                    link.corners.extend_from_slice(&corners[..n]);
                    if link.label == u32::MAX {
                        link.label = label;
                    } else if label != u32::MAX {
                        let a = link.label;
                        self.union(a, label);
                    }
                } else if spilled {
                    // Corners that overflowed the slot.
                    let mut link = self.border.remove(&v).unwrap_or_default();
                    link.corners.extend_from_slice(&self.win[s].c[..n]);
                    self.count_vertex(v, &link.corners);
                } else {
                    let d = link_defects(v, &self.win[s].c[..n], &mut self.scratch);
                    self.count(d);
                }
            }
        }
    }

    /// Moves the window to rows `lo..=hi` of the sheet at `base`, finishing what leaves it.
    fn shift_window(&mut self, base: u32, lo: usize, hi: usize) {
        if base != self.sheet_base {
            self.finish_rows(self.win_lo..self.win_lo + self.win_rows);
            self.sheet_base = base;
            self.win_rows = 0;
        }
        let old = self.win_lo..self.win_lo + self.win_rows;
        // Rows leaving: below lo or above hi.
        self.finish_rows(old.start..lo.min(old.end));
        self.finish_rows(old.start.max(hi + 1)..old.end);
        let keep = lo.max(old.start)..(hi + 1).min(old.end);
        let rows = hi + 1 - lo;
        let empty = Slot { n: 0, spilled: false, label: u32::MAX, c: [Corner::default(); SLOT_CORNERS] };
        // Kept rows move in place (towards the front when the window advances), the rest is
        // cleared.
        let cols = self.cols;
        if self.win.len() < rows * cols {
            self.win.resize(rows * cols, empty);
        }
        let kept: Vec<usize> = keep.collect();
        let forward = lo >= old.start;
        let order: Box<dyn Iterator<Item = &usize>> = if forward { Box::new(kept.iter()) } else { Box::new(kept.iter().rev()) };
        for &i in order {
            let (from, to) = ((i - old.start) * cols, (i - lo) * cols);
            self.win.copy_within(from..from + cols, to);
        }
        let (k0, k1) = match (kept.first(), kept.last()) {
            (Some(&a), Some(&b)) => ((a - lo) * cols, (b - lo + 1) * cols),
            _ => (0, 0),
        };
        for (k, s) in self.win[..rows * cols].iter_mut().enumerate() {
            if k < k0 || k >= k1 {
                s.n = 0;
                s.spilled = false;
                s.label = u32::MAX;
            }
        }
        self.win_lo = lo;
        self.win_rows = rows;
    }

    /// Feeds one band of one sheet: its faces, whose sample corners lie on vertex rows `rows`
    /// of the sheet whose ids start at `sheet_base` (0; `samples` for the scene's cut-off
    /// sheet), and where they are. Afterwards the rows below the band's last row get no more
    /// corners from this sheet, so their links are final (but for the border's).
    pub fn band<P: Positions>(&mut self, sheet_base: u32, faces: &BandFaces, pos: &P, rows: std::ops::RangeInclusive<usize>) {
        let m = FaceMeasures::of(faces, pos, self.vertices);
        self.band_measured(sheet_base, faces, &m, rows);
    }

    /// [`StreamCheck::band`] with the band's faces measured already (in parallel, by
    /// [`FaceMeasures::of`] on the same faces and positions).
    pub fn band_measured(&mut self, sheet_base: u32, faces: &BandFaces, measures: &FaceMeasures, rows: std::ops::RangeInclusive<usize>) {
        self.measures.merge(measures);
        let (lo, hi) = (*rows.start(), *rows.end());
        self.shift_window(sheet_base, lo, hi.max(lo));
        for (f, _) in faces.iter() {
            self.add_face(f);
        }
        self.finish_rows(lo..hi);
        self.maybe_compact_labels();
    }

    /// Feeds the closing faces (caps and walls), with a geometry that holds every vertex they
    /// use.
    pub fn closing<P: Positions>(&mut self, faces: &BandFaces, pos: &P) {
        self.finish_rows(self.win_lo..self.win_lo + self.win_rows);
        self.win_rows = 0;
        let m = FaceMeasures::of(faces, pos, self.vertices);
        self.measures.merge(&m);
        for (f, _) in faces.iter() {
            self.add_face(f);
        }
    }

    /// The rounding moment of the faces fed so far (see [`FaceMeasures::rounding_moment`]).
    pub fn rounding_moment(&self) -> f64 {
        self.measures.moment
    }

    /// Labels still referenced by live vertices keep their components; a component no live
    /// vertex belongs to can grow no more and is counted. Runs when the label table outgrows
    /// the live vertices, so its size stays bounded by them.
    fn maybe_compact_labels(&mut self) {
        let live = self.win_rows * self.cols + self.border.len();
        if self.labels.len() <= 4 * live + 1024 {
            return;
        }
        let mut map: HashMap<u32, u32> = HashMap::new();
        let mut refs: Vec<u32> = Vec::new();
        for s in 0..self.win.len().min(self.win_rows * self.cols) {
            if self.win[s].n > 0 && self.win[s].label != u32::MAX {
                refs.push(self.win[s].label);
            }
        }
        refs.extend(self.border.values().filter(|l| l.label != u32::MAX).map(|l| l.label));
        for &l in &refs {
            let r = self.find(l);
            let next = map.len() as u32;
            map.entry(r).or_insert(next);
        }
        let roots = (0..self.labels.len() as u32).filter(|&x| self.labels[x as usize] == x).count();
        self.finished_components += roots - map.len();
        let remap = |this: &mut Self, l: u32| -> u32 {
            let r = this.find(l);
            map[&r]
        };
        let mut new_win = std::mem::take(&mut self.win);
        for s in new_win.iter_mut().take(self.win_rows * self.cols) {
            if s.n > 0 && s.label != u32::MAX {
                s.label = remap(self, s.label);
            }
        }
        let mut border = std::mem::take(&mut self.border);
        for l in border.values_mut() {
            if l.label != u32::MAX {
                l.label = remap(self, l.label);
            }
        }
        self.win = new_win;
        self.border = border;
        self.labels = (0..map.len() as u32).collect();
    }

    /// Finalizes every link and returns the report ([`MeshReport::faces_by_sides`] is left
    /// empty: the caller knows the listing's histogram).
    pub fn finish(mut self) -> MeshReport {
        self.finish_rows(self.win_lo..self.win_lo + self.win_rows);
        self.win_rows = 0;
        let border: Vec<(u32, Link)> = self.border.drain().collect();
        for (v, link) in &border {
            self.count_vertex(*v, &link.corners);
        }
        let roots = (0..self.labels.len() as u32).filter(|&x| self.labels[x as usize] == x).count();
        let components = self.finished_components + roots;
        let m = &self.measures;
        let diag = if m.lo[0] <= m.hi[0] { norm(sub(m.hi, m.lo)) } else { 0.0 };
        let limit = self.opts.zero_area_tolerance * diag;
        let zero_area = m.thin.iter().filter(|&&h2| h2 <= limit * limit).count();
        let degenerate = m.degenerate + zero_area;
        let (faces, corners, non_finite, volume6, area) = (m.faces, m.corners, m.non_finite, m.volume6, m.area);
        let d = self.defects;
        let closed_ok = d.boundary == 0 && d.misoriented == 0 && d.non_manifold == 0;
        let euler = self.used as i64 - self.edges as i64 + faces as i64;
        let condition = if faces == 0 {
            Condition::Empty
        } else if d.non_manifold > 0 || degenerate > 0 || non_finite > 0 {
            Condition::Irregular
        } else if d.misoriented > 0 {
            Condition::Regular
        } else if d.boundary > 0 {
            Condition::Oriented
        } else if self.pinched > 0 {
            Condition::Closed
        } else if volume6.is_nan() || volume6 <= 0.0 {
            Condition::VertexManifold
        } else {
            Condition::Solid
        };
        let genus = (closed_ok && (2 * components as i64 - euler) % 2 == 0).then(|| (2 * components as i64 - euler) / 2);
        MeshReport {
            condition,
            vertices: self.used,
            unused_vertices: self.vertices.saturating_sub(self.used),
            edges: self.edges,
            faces,
            faces_by_sides: Vec::new(),
            triangles: corners.saturating_sub(2 * faces),
            degenerate_faces: degenerate,
            zero_area_faces: zero_area,
            non_finite_vertices: non_finite,
            boundary_edges: d.boundary,
            non_manifold_edges: d.non_manifold,
            misoriented_edges: d.misoriented,
            pinched_vertices: if closed_ok { self.pinched } else { 0 },
            components,
            euler,
            genus,
            volume: volume6 / 6.0,
            self_intersections: None,
            first_self_intersection: None,
            misnested_shells: None,
            area,
        }
    }
}

#[inline]
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
#[inline]
fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}
