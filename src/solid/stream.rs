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
//! **The check.** [`BandCheck`] and [`StreamCheck`] do not trust the generator: they take the
//! faces as they are written. A polygon mesh without degenerate faces is a closed, oriented,
//! edge- and vertex-manifold surface exactly when every vertex's *link* (the `(predecessor,
//! successor)` pairs of the faces' corners there) is one closed cycle in which each neighbour
//! comes once as a predecessor and once as a successor. Each band is checked on its own, in
//! parallel ([`BandCheck`]): the links of its inner rows are decided there, by the grid when
//! every cell holds exactly a decomposition of its quad (ids derived here from `(i, j)`; then
//! every inner link is one cycle by construction) and by walking every link otherwise, which
//! locates and counts any fault. [`StreamCheck`] merges the bands in order: it decides the rows
//! two bands share and keeps the border (first and last rows, a sector's end columns, axis
//! points) for the caps and walls, in memory independent of the row count. The same pass counts
//! vertices, edges and faces (Euler), components (labels united across bands), the signed volume
//! and area (the polygons fanned from their first vertex, as [`super::validity::analyze`]
//! measures them) and zero-area faces. Self-intersection is not tested, as the in-memory gate does
//! not test it for these kinds (the construction rules it out: docs/DESIGN.md, "Embedding").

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
    /// Room for the faces of `cells` more cells (two triangles, or one quad, each).
    pub fn reserve_cells(&mut self, cells: usize) {
        self.indices.reserve(6 * cells);
        self.sides.reserve(2 * cells);
        self.tags.reserve(2 * cells);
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
        self.sheet_faces(cells, base, false, out);
    }
    /// Appends the inner sheet's faces on cell rows `cells` (scene mode only: the measured
    /// surface, facing the axis), each face reversed keeping its first vertex (so a quad's fan
    /// diagonal, and the volume convention, is the same on both sheets).
    pub fn inner_faces(&self, cells: std::ops::Range<usize>, out: &mut BandFaces) {
        if self.mode == StreamMode::Object {
            return;
        }
        self.sheet_faces(cells, 0, true, out);
    }
    /// The faces of cell rows `cells` as [`Topology::cell_faces_of`] lists them, ids plus
    /// `base`, each `reversed` keeping its first vertex. A band-local kind's cell faces depend
    /// only on the row and the column's parity, and inside a row (no wrap) on the cell's first
    /// corner by fixed offsets: those cells are written from the row's two templates in one
    /// flat loop, the cell that closes a full turn one by one.
    fn sheet_faces(&self, cells: std::ops::Range<usize>, base: u32, reversed: bool, out: &mut BandFaces) {
        let g = *self.grid();
        let (cols, cc) = (g.cols(), g.cell_cols());
        out.reserve_cells(cells.len() * cc);
        let mut buf = [0u32; 4];
        let mut emit = |f: &[u32], out: &mut BandFaces| {
            let s = f.len();
            buf[0] = base + f[0];
            for k in 1..s {
                buf[k] = base + if reversed { f[s - k] } else { f[k] };
            }
            out.push(&buf[..s], FaceTag::Sheet);
        };
        // Cells whose corners do not wrap (`j + 1 < cols`).
        let inside = cc.min(cols.saturating_sub(1));
        for i in cells {
            // Per parity: the faces' ids less the cell's first corner, and their sides.
            let mut tmpl = [([0u32; 8], [0u8; 2], 0usize, 0usize); 2];
            for (p, t) in tmpl.iter_mut().enumerate().take(inside) {
                let first = g.vertex(i, p).0;
                let mut probe = BandFaces::default();
                self.topo.cell_faces_of(CellIdx { i: i as u32, j: p as u32 }, |f| emit(f, &mut probe));
                for (k, &v) in probe.indices.iter().enumerate() {
                    t.0[k] = v - base - first;
                }
                t.1[..probe.sides.len()].copy_from_slice(&probe.sides);
                t.2 = probe.sides.len();
                t.3 = probe.indices.len();
            }
            let (ids_per, faces_per) = (tmpl[0].3, tmpl[0].2);
            let side = tmpl[0].1[0];
            let uniform = tmpl[0].1[..faces_per].iter().all(|&x| x == side);
            if inside >= 2 && uniform && tmpl[1].3 == ids_per && tmpl[1].2 == faces_per && tmpl[1].1 == tmpl[0].1 {
                let row = base + g.vertex(i, 0).0;
                let n = inside * ids_per;
                out.indices.reserve(n);
                let at = out.indices.len();
                // Written into the spare capacity: no zero fill of ids about to be set.
                let spare = &mut out.indices.spare_capacity_mut()[..n];
                for (j, cell) in spare.chunks_exact_mut(ids_per).enumerate() {
                    let t = &tmpl[j & 1].0;
                    let v = row + j as u32;
                    for k in 0..ids_per {
                        cell[k] = std::mem::MaybeUninit::new(t[k] + v);
                    }
                }
                // SAFETY: the `n` spare ids after `at` were all written just above.
                unsafe { out.indices.set_len(at + n) };
                out.sides.resize(out.sides.len() + inside * faces_per, side);
                out.tags.resize(out.tags.len() + inside * faces_per, FaceTag::Sheet);
            } else {
                for j in 0..inside {
                    self.topo.cell_faces_of(CellIdx { i: i as u32, j: j as u32 }, |f| emit(f, out));
                }
            }
            for j in inside..cc {
                self.topo.cell_faces_of(CellIdx { i: i as u32, j: j as u32 }, |f| emit(f, out));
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
        let (mut lo, mut hi) = (self.lo, self.hi);
        for q in p {
            for d in 0..3 {
                lo[d] = lo[d].min(q[d]);
                hi[d] = hi[d].max(q[d]);
            }
        }
        self.lo = lo;
        self.hi = hi;
        self.core(p, true);
    }

    /// [`FaceMeasures::of`] for a band decided by the grid, from its cells' patterns
    /// (`cells`: indices into [`cell_patterns`], `cell_cols` per cell row) instead of its face
    /// list: the same faces in the same order, with the same arithmetic per face and the sums
    /// taken in the same order, so the figures are bit-identical. The corners come as rows of
    /// coordinates (A, B of the lower row, C, D of the upper), so each run of cells of one
    /// pattern is a straight loop over columns that the compiler vectorizes.
    pub(crate) fn of_grid(cells: &[u8], cell_cols: usize, pts: &[[f64; 3]], cols: usize, owned: usize, moment: bool) -> Self {
        let mut m = FaceMeasures::default();
        m.bound(pts, owned);
        if cell_cols == 0 || cols == 0 {
            return m;
        }
        let patterns = cell_patterns();
        // The rows and run outputs are kept per thread between bands: wide rows would
        // otherwise be fresh allocations (mapped and faulted in) for every band.
        let mut sc = GRID_SCRATCH.with(|s| std::mem::take(&mut *s.borrow_mut()));
        let mut thin63 = f64::INFINITY;
        let (mut v6, mut area, mut mom) = (0.0f64, 0.0f64, 0.0f64);
        let cell_rows = cells.len() / cell_cols;
        // Runs are taken a block of columns at a time, so that the scratch (and the resident
        // set) does not grow with the row's width, and stays in cache.
        const BLOCK: usize = 1024;
        for ci in 0..cell_rows {
            let (lower, upper) = (&pts[ci * cols..(ci + 1) * cols], &pts[(ci + 1) * cols..(ci + 2) * cols]);
            let row = &cells[ci * cell_cols..(ci + 1) * cell_cols];
            let mut j0 = 0usize;
            while j0 < cell_cols {
                let k = row[j0];
                let j1 = j0 + row[j0..].iter().take(BLOCK).take_while(|&&x| x == k).count();
                let c = &patterns[k as usize];
                let n = j1 - j0;
                sc.block(0, lower, j0, n);
                sc.block(1, upper, j0, n);
                let GridScratch { rows, out } = &mut sc;
                let q = |t: usize| corner(rows, c.corners[t], 0, n);
                if c.len == 4 {
                    out.resize(5 * n, 0.0);
                    quad_run(q(0), q(1), q(2), q(3), out, moment);
                    let (tv, rest) = out.split_at(n);
                    let (ta, rest) = rest.split_at(n);
                    let (tm, rest) = rest.split_at(n);
                    let (vx2, l2) = rest.split_at(n);
                    for t in 0..n {
                        v6 += tv[t];
                        area += ta[t];
                        if moment {
                            mom += tm[t];
                        }
                        m.sheet_face(4, vx2[t], l2[t], &mut thin63);
                    }
                } else {
                    out.resize(10 * n, 0.0);
                    let (first, second) = out.split_at_mut(5 * n);
                    tri_run(q(0), q(1), q(2), first, moment);
                    tri_run(q(3), q(4), q(5), second, moment);
                    let o = &out[..];
                    for t in 0..n {
                        for h in [0, 5 * n] {
                            v6 += o[h + t];
                            area += o[h + n + t];
                            if moment {
                                mom += o[h + 2 * n + t];
                            }
                            m.sheet_face(3, o[h + 3 * n + t], o[h + 4 * n + t], &mut thin63);
                        }
                    }
                }
                j0 = j1;
            }
        }
        GRID_SCRATCH.with(|s| *s.borrow_mut() = sc);
        m.volume6 += v6;
        m.area += area;
        m.moment += mom;
        m
    }

    /// The bounding box and non-finite count of `pts` (the first `owned` counted as non-finite,
    /// so that a row two bands share counts once).
    fn bound(&mut self, pts: &[[f64; 3]], owned: usize) {
        // The common case first: every coordinate finite, the box in lanes ([`finite_box`]).
        if let Some((lo, hi)) = finite_box(pts.as_flattened()) {
            for k in 0..12 {
                let d = k % 3;
                self.lo[d] = self.lo[d].min(lo[k]);
                self.hi[d] = self.hi[d].max(hi[k]);
            }
            return;
        }
        let (mut lo, mut hi) = (self.lo, self.hi);
        for (k, q) in pts.iter().enumerate() {
            if q.iter().all(|x| x.is_finite()) {
                for d in 0..3 {
                    lo[d] = lo[d].min(q[d]);
                    hi[d] = hi[d].max(q[d]);
                }
            } else if k < owned {
                self.non_finite += 1;
            }
        }
        self.lo = lo;
        self.hi = hi;
    }

    /// Counts a face of `corners` corners measured inline by [`FaceMeasures::of_grid`]
    /// (`vx2`: its squared doubled vector area, `l2`: its longest edge squared); `thin63` is
    /// the bar a face must pass to be among the thinnest kept.
    #[inline]
    fn sheet_face(&mut self, corners: usize, vx2: f64, l2: f64, thin63: &mut f64) {
        self.faces += 1;
        self.corners += corners;
        if !(vx2.is_finite() && l2.is_finite()) {
            self.degenerate += 1;
        } else if self.thin.len() < 64 || vx2 < *thin63 * l2 {
            self.thin_candidate(vx2, l2);
            *thin63 = if self.thin.len() >= 64 { self.thin[63] } else { f64::INFINITY };
        }
    }

    /// Volume, area, rounding moment (when `moment`) and thinness of a face.
    #[inline]
    fn core(&mut self, p: &[[f64; 3]], moment: bool) {
        let n = p.len();
        let mut longest2 = 0.0f64;
        let mut prev = p[n - 1];
        for q in p {
            let e = sub(*q, prev);
            longest2 = longest2.max(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
            prev = *q;
        }
        let mut reach = [0.0f64; 3];
        if moment {
            for q in p {
                for d in 0..3 {
                    reach[d] = reach[d].max(q[d].abs());
                }
            }
        }
        let a = p[0];
        let mut vx = [0.0f64; 3];
        let (mut v6, mut area2, mut moment2) = (0.0, 0.0, 0.0);
        for k in 1..n - 1 {
            // a·((b − a) × (c − a)) = a·(b × c): the tetrahedron to the origin, from the cross
            // product the area needs anyway.
            let cr = cross(sub(p[k], a), sub(p[k + 1], a));
            v6 += a[0] * cr[0] + a[1] * cr[1] + a[2] * cr[2];
            area2 += norm(cr);
            if moment {
                moment2 += reach[0] * cr[0].abs() + reach[1] * cr[1].abs() + reach[2] * cr[2].abs();
            }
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
        self.thin_candidate(vx2, longest2);
    }

    /// Keeps a face of squared thinness `vx2 / longest2` if it is among the 64 thinnest.
    #[inline]
    fn thin_candidate(&mut self, vx2: f64, longest2: f64) {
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

/// Finished vertices: how many, their edges (each counted at its lower end) and their links'
/// defects.
#[derive(Clone, Copy, Debug, Default)]
struct Tally {
    used: usize,
    edges: usize,
    defects: LinkDefects,
    pinched: usize,
}

impl Tally {
    #[inline]
    fn count(&mut self, d: LinkDefects) {
        self.used += 1;
        self.edges += d.edges_up;
        self.defects.boundary += d.boundary;
        self.defects.non_manifold += d.non_manifold;
        self.defects.misoriented += d.misoriented;
        self.pinched += d.pinched as usize;
    }
    fn merge(&mut self, o: &Tally) {
        self.used += o.used;
        self.edges += o.edges;
        self.defects.boundary += o.defects.boundary;
        self.defects.non_manifold += o.defects.non_manifold;
        self.defects.misoriented += o.defects.misoriented;
        self.pinched += o.pinched;
    }
}

/// Union-find over component labels.
#[derive(Clone, Debug, Default)]
struct Labels(Vec<u32>);

impl Labels {
    fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let p = self.0[self.0[x as usize] as usize];
            self.0[x as usize] = p;
            x = p;
        }
        x
    }
    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.0[ra.max(rb) as usize] = ra.min(rb);
        }
    }
    fn fresh(&mut self) -> u32 {
        let l = self.0.len() as u32;
        self.0.push(l);
        l
    }
    fn len(&self) -> usize {
        self.0.len()
    }
    fn roots(&self) -> usize {
        (0..self.0.len()).filter(|&x| self.0[x] as usize == x).count()
    }
    /// The label of a vertex met with label `a` and label `b` (either may be none).
    #[inline]
    fn meet(&mut self, a: u32, b: u32) -> u32 {
        match (a, b) {
            (u32::MAX, l) | (l, u32::MAX) => l,
            (a, b) => {
                self.union(a, b);
                a
            }
        }
    }
}

/// What the check needs of the grid: where a vertex is, and which wait for the closing faces.
#[derive(Clone, Copy, Debug)]
struct CheckGrid {
    rows: usize,
    cols: usize,
    cell_cols: usize,
    vertices: usize,
    sector: bool,
}

impl CheckGrid {
    fn of(solid: &StreamSolid) -> Self {
        let g = solid.grid();
        CheckGrid { rows: g.rows(), cols: g.cols(), cell_cols: g.cell_cols(), vertices: solid.vertex_count(), sector: g.closure() == Closure::Sector }
    }
    /// A vertex whose link waits for the closing faces: on the first or last row, or on a
    /// sector's end column.
    #[inline]
    fn border(&self, i: usize, j: usize) -> bool {
        i == 0 || i + 1 == self.rows || (self.sector && (j == 0 || j + 1 == self.cols))
    }
}

/// Adds `link` to `store`'s link of `v` (uniting their labels).
fn put_link(store: &mut HashMap<u32, Link>, labels: &mut Labels, v: u32, link: Link) {
    match store.entry(v) {
        std::collections::hash_map::Entry::Occupied(mut e) => {
            let l = e.get_mut();
            l.corners.extend_from_slice(&link.corners);
            l.label = labels.meet(l.label, link.label);
        }
        std::collections::hash_map::Entry::Vacant(e) => {
            e.insert(link);
        }
    }
}

/// A cell's faces as positions in its corner cycle `[A, B, C, D]` (`A = (i, j)`, `B = (i, j+1)`,
/// `C = (i+1, j+1)`, `D = (i+1, j)`): one quad (4 entries) or two triangles (6), turning the
/// cycle's way or against it, and the diagonal the triangles share.
#[derive(Clone, Copy, Debug)]
struct CellPattern {
    corners: [u8; 6],
    len: u8,
    /// Against the cycle (`A, D, C, B`).
    reversed: bool,
    /// 0: none (a quad); 1: A–C; 2: B–D.
    diagonal: u8,
}

/// Every way a cell's faces can decompose its quad: a quad in any rotation, or two triangles
/// on either diagonal in either order and any rotations, each turning either way (8 + 72).
fn cell_patterns() -> &'static [CellPattern] {
    static PATTERNS: std::sync::OnceLock<Vec<CellPattern>> = std::sync::OnceLock::new();
    PATTERNS.get_or_init(|| {
        let mut out = Vec::new();
        for reversed in [false, true] {
            let cyc: [u8; 4] = if reversed { [0, 3, 2, 1] } else { [0, 1, 2, 3] };
            for r in 0..4 {
                let mut c = [0u8; 6];
                for k in 0..4 {
                    c[k] = cyc[(k + r) % 4];
                }
                out.push(CellPattern { corners: c, len: 4, reversed, diagonal: 0 });
            }
            // Diagonal cyc[0]–cyc[2] (A–C either way) or cyc[1]–cyc[3] (B–D).
            for (d, tris) in [(1u8, [[0usize, 1, 2], [0, 2, 3]]), (2, [[1, 2, 3], [1, 3, 0]])] {
                for order in [[0usize, 1], [1, 0]] {
                    for r1 in 0..3 {
                        for r2 in 0..3 {
                            let (t1, t2) = (tris[order[0]], tris[order[1]]);
                            let mut c = [0u8; 6];
                            for k in 0..3 {
                                c[k] = cyc[t1[(k + r1) % 3]];
                                c[3 + k] = cyc[t2[(k + r2) % 3]];
                            }
                            out.push(CellPattern { corners: c, len: 6, reversed, diagonal: d });
                        }
                    }
                }
            }
        }
        out
    })
}

/// How many cells from column `j` (up to `end`, none closing a full turn) are exactly
/// pattern `c`: faces from id offset `at` and face offset `fk`, whose quad corners in column
/// `j` are `base + j` (A, B, C, D). A straight comparison, no early exit within a block.
#[inline]
fn run_length(c: &CellPattern, ids: &[u32], sides: &[u8], at: usize, fk: usize, base: [u32; 4], j: usize, end: usize) -> usize {
    let len = c.len as usize;
    let per = len / 3;
    let want_sides: [u8; 2] = if len == 4 { [4, 4] } else { [3, 3] };
    let mut expect = [0u32; 6];
    for t in 0..len {
        expect[t] = base[c.corners[t] as usize] + j as u32;
    }
    let cells = (end - j).min((ids.len().saturating_sub(at)) / len).min((sides.len().saturating_sub(fk)) / per);
    const BLOCK: usize = 64;
    // The ids of a block's cells, relative to its first: one flat compare per block (it
    // vectorizes; a loop over `len` per cell does not).
    let mut block = [0u32; 6 * BLOCK];
    for (q, cell) in block.chunks_exact_mut(len).enumerate() {
        for t in 0..len {
            cell[t] = expect[t] + q as u32;
        }
    }
    let mut n = 0;
    while n < cells {
        let m = BLOCK.min(cells - n);
        let f = &ids[at + n * len..at + (n + m) * len];
        let sd = &sides[fk + n * per..fk + (n + m) * per];
        let d = n as u32;
        let mut bad = 0u32;
        for (&x, &e) in f.iter().zip(&block[..m * len]) {
            bad |= x ^ (e + d);
        }
        for &x in sd {
            bad |= u32::from(x != want_sides[0]);
        }
        if bad != 0 {
            // The block holds a mismatch: count its matching cells one by one.
            let ok = f.chunks_exact(len).zip(sd.chunks_exact(per)).enumerate().take_while(|(q, (cell, sdq))| {
                let d = (n + q) as u32;
                sdq.iter().all(|&x| x == want_sides[0]) && (0..len).all(|t| cell[t] == expect[t] + d)
            });
            return n + ok.count();
        }
        n += m;
    }
    n
}

/// A band's corners on its first or last vertex row, for the merge with its neighbour's.
#[derive(Clone, Debug)]
enum RowPart {
    /// Collected corners, by column (the general path).
    Slots(Vec<Slot>),
    /// The row's cells, decided by the grid: cell row `cell_row`'s patterns (indices into
    /// [`cell_patterns`]), all turning the same way (`reversed`); `up_edges` counts the
    /// diagonals that leave the cell row's lower vertices upwards, as inside vertices count
    /// them; every corner in component `label`.
    Cells { cell_row: usize, patterns: Vec<u8>, reversed: bool, up_edges: usize, label: u32 },
}

impl RowPart {
    fn relabel(&mut self, mut f: impl FnMut(u32) -> u32) {
        match self {
            RowPart::Slots(s) => s.iter_mut().for_each(|x| x.label = f(x.label)),
            RowPart::Cells { label, .. } => *label = f(*label),
        }
    }
    /// The label the part gives column `j`'s vertex (none: `u32::MAX`).
    fn label_at(&self, j: usize) -> u32 {
        match self {
            RowPart::Slots(s) => s.get(j).map_or(u32::MAX, |x| x.label),
            RowPart::Cells { label, .. } => *label,
        }
    }
    fn labels(&self) -> Vec<u32> {
        match self {
            RowPart::Slots(s) => s.iter().map(|x| x.label).filter(|&l| l != u32::MAX).collect(),
            RowPart::Cells { label, .. } => vec![*label],
        }
    }
    /// Appends the corners this part gives vertex `(i, j)` of the sheet at `base`; returns
    /// its label and whether some corners wait in the store (an overflowing slot).
    fn corners_at(&self, g: &CheckGrid, base: u32, i: usize, j: usize, out: &mut Vec<Corner>) -> (u32, bool) {
        match self {
            RowPart::Slots(s) => match s.get(j) {
                Some(x) => {
                    out.extend_from_slice(&x.c[..x.n as usize]);
                    (x.label, x.spilled)
                }
                None => (u32::MAX, false),
            },
            RowPart::Cells { cell_row, patterns, label, .. } => {
                let (ci, cols, cc) = (*cell_row, g.cols, g.cell_cols);
                // The vertex is corner A of cell j and B of cell j−1 (the cells' lower row), or
                // D of cell j and C of cell j−1 (their upper row).
                let (q_here, q_left) = if ci == i { (0u8, 1u8) } else { (3, 2) };
                let left = if j > 0 { Some(j - 1) } else if g.sector { None } else { Some(cc - 1) };
                for (jj, q) in [(Some(j).filter(|&j| j < cc), q_here), (left, q_left)] {
                    let Some(jj) = jj else { continue };
                    let Some(&k) = patterns.get(jj) else { continue };
                    let c = &cell_patterns()[k as usize];
                    let j1 = if jj + 1 == cols { 0 } else { jj + 1 };
                    let p = [(ci * cols + jj) as u32, (ci * cols + j1) as u32, ((ci + 1) * cols + j1) as u32, ((ci + 1) * cols + jj) as u32].map(|x| base + x);
                    let n = if c.len == 4 { 4 } else { 3 };
                    for t in 0..c.len as usize {
                        if c.corners[t] == q {
                            let (f, k) = (t / n * n, t % n);
                            out.push(Corner { prev: p[c.corners[f + (k + n - 1) % n] as usize], next: p[c.corners[f + (k + 1) % n] as usize] });
                        }
                    }
                }
                (*label, false)
            }
        }
    }
}

/// One band's part of the check, made on its own so that bands are checked in parallel;
/// [`StreamCheck::band_checked`] merges them in order. The band's vertex rows but its first
/// and last get every corner from its faces, so their links are decided here; the first and
/// last rows' partial links, and those of vertices that wait for the closing faces (a sector's
/// end columns) or lie outside the band's rows (a defect), go to the merge.
///
/// Two ways to decide the links. **By the grid**, when every cell holds exactly a
/// decomposition of its quad `[A, B, C, D]`, whose ids the check derives from `(i, j)` itself
/// (one quad, or two triangles sharing a diagonal), all turning the same way: then every grid
/// edge inside the band is met once each way and every vertex inside is surrounded by the fans
/// of its four cells, so its link is one cycle, and its up-edges are its grid neighbours above
/// it and the diagonals that leave it upwards. **By the links** otherwise: every corner is
/// collected and every link walked, so a fault is located and counted (dropped, flipped or
/// repeated faces, foreign ids).
#[derive(Clone, Debug)]
pub struct BandCheck {
    sheet_base: u32,
    first_row: usize,
    last_row: usize,
    measures: FaceMeasures,
    tally: Tally,
    finished_components: usize,
    /// Corners of the first and last vertex rows, labelled `0..labels`.
    first: RowPart,
    last: RowPart,
    others: Vec<(u32, Link)>,
    labels: u32,
    by_grid: bool,
    /// The band's cell patterns when decided by the grid (indices into [`cell_patterns`],
    /// row-major), until measured.
    cells: Vec<u8>,
}

impl BandCheck {
    /// Checks one band of one sheet: its faces, whose sample corners lie on vertex rows `rows`
    /// of the sheet whose ids start at `sheet_base` (0; `samples` for the scene's cut-off
    /// sheet), and measures them ([`FaceMeasures`]) where `pos` places them; the rounding
    /// moment only when `moment`.
    pub fn new(solid: &StreamSolid, sheet_base: u32, faces: &BandFaces, pos: &BandGeometry, rows: std::ops::RangeInclusive<usize>, moment: bool) -> BandCheck {
        let g = CheckGrid::of(solid);
        let mut c = Self::with_grid(&g, sheet_base, faces, rows);
        let (a, b, cols) = (c.first_row, c.last_row, g.cols);
        let held = (b + 1 - a) * cols;
        let sheet = if sheet_base == 0 { pos.measured } else { pos.other };
        c.measures = if c.by_grid && pos.first == a && sheet.len() >= held && (sheet_base == 0 || sheet_base as usize == pos.samples) {
            let owned = if b + 1 == g.rows { held } else { held - cols };
            FaceMeasures::of_grid(&std::mem::take(&mut c.cells), g.cell_cols, &sheet[..held], cols, owned, moment)
        } else {
            FaceMeasures::of(faces, pos, g.vertices)
        };
        c
    }

    fn with_grid(g: &CheckGrid, sheet_base: u32, faces: &BandFaces, rows: std::ops::RangeInclusive<usize>) -> BandCheck {
        let (a, b) = (*rows.start(), (*rows.end()).max(*rows.start()));
        let mut out = BandCheck {
            sheet_base,
            first_row: a,
            last_row: b,
            measures: FaceMeasures::default(),
            tally: Tally::default(),
            finished_components: 0,
            first: RowPart::Slots(Vec::new()),
            last: RowPart::Slots(Vec::new()),
            others: Vec::new(),
            labels: 0,
            by_grid: false,
            cells: Vec::new(),
        };
        if !out.by_grid(g, faces) {
            out.by_links(g, faces);
        }
        out
    }

    /// True when the band's links were decided by the grid (every cell a decomposition of its
    /// quad), false when each was walked.
    pub fn decided_by_grid(&self) -> bool {
        self.by_grid
    }

    /// The fast path (see the type's docs); false, leaving `self` as it was, at the first cell
    /// that is not a decomposition of its quad.
    fn by_grid(&mut self, g: &CheckGrid, faces: &BandFaces) -> bool {
        let (a, b, cols, cc) = (self.first_row, self.last_row, g.cols, g.cell_cols);
        let base = self.sheet_base as usize;
        // Distinct ids around every vertex (a full turn of 3 columns at least), ids in range.
        if a >= b || b >= g.rows || cols < 3 || cc == 0 || base + (b + 1) * cols > g.vertices || faces.is_empty() {
            return false;
        }
        let patterns = cell_patterns();
        let mut cells = Vec::with_capacity((b - a) * cc);
        let mut ends: HashMap<u32, Link> = HashMap::new();
        let (ids, sides) = (&faces.indices[..], &faces.sides[..]);
        let (mut at, mut fk) = (0usize, 0usize);
        // The patterns the last cells matched (tri-alt alternates two), and the band's turn.
        let mut memo = [usize::MAX; 2];
        let mut reversed: Option<bool> = None;
        let (mut edges, mut first_edges) = (0usize, 0usize);
        // Whether the cell's faces `f` (`len` ids) are pattern `k` of quad `p`.
        let fits = |k: usize, f: &[u32], len: usize, p: &[u32; 4], reversed: Option<bool>| {
            let c = &patterns[k];
            c.len as usize == len && reversed.is_none_or(|r| r == c.reversed) && (0..len).all(|t| f[t] == p[c.corners[t] as usize])
        };
        for i in a..b {
            let (r0, r1) = ((base + i * cols) as u32, (base + (i + 1) * cols) as u32);
            // Inside a row (not a sector's end cells, not the cell that closes a full turn),
            // cells of the pattern the last cell matched are checked a run at a time.
            let run_end = cc.min(cols - 1) - usize::from(g.sector);
            let mut j = 0;
            while j < cc {
                if j > 0 && j < run_end && memo[0] != usize::MAX {
                    let c = &patterns[memo[0]];
                    let n = run_length(c, ids, sides, at, fk, [r0, r0 + 1, r1 + 1, r1], j, run_end);
                    if n > 0 {
                        cells.extend(std::iter::repeat_n(memo[0] as u8, n));
                        let len = c.len as usize;
                        // A diagonal up-edge per cell (all inside a row, so none is at a
                        // sector's end columns).
                        let up = if c.diagonal != 0 { n } else { 0 };
                        if i == a {
                            first_edges += up;
                        } else {
                            edges += up;
                        }
                        at += n * len;
                        fk += n * (len / 3);
                        j += n;
                        continue;
                    }
                }
                let j1 = if j + 1 == cols { 0 } else { j + 1 };
                let p = [r0 + j as u32, r0 + j1 as u32, r1 + j1 as u32, r1 + j as u32];
                let len = match sides.get(fk) {
                    Some(4) => 4,
                    Some(3) if sides.get(fk + 1) == Some(&3) => 6,
                    _ => return false,
                };
                let Some(f) = ids.get(at..at + len) else { return false };
                let k = if memo[0] != usize::MAX && fits(memo[0], f, len, &p, reversed) {
                    memo[0]
                } else if memo[1] != usize::MAX && fits(memo[1], f, len, &p, reversed) {
                    memo.swap(0, 1);
                    memo[0]
                } else {
                    match (0..patterns.len()).find(|&k| fits(k, f, len, &p, reversed)) {
                        Some(k) => {
                            memo = [k, memo[0]];
                            k
                        }
                        None => return false,
                    }
                };
                let c = &patterns[k];
                reversed = Some(c.reversed);
                cells.push(k as u8);
                // Up-edges of the row's lower vertices that this cell's diagonal leaves from:
                // A–C from A (unless A is a sector's first column), B–D from B (unless B is
                // its last).
                let up = match c.diagonal {
                    1 => !(g.sector && j == 0),
                    2 => !(g.sector && j + 1 == cc),
                    _ => false,
                };
                if i == a {
                    first_edges += usize::from(up);
                } else {
                    edges += usize::from(up);
                }
                // Corners at a sector's end columns on the inside rows wait for the walls.
                if g.sector && (j == 0 || j + 1 == cc) {
                    let n = if len == 4 { 4 } else { 3 };
                    for (t, face) in f.chunks_exact(n).enumerate() {
                        for k in 0..n {
                            let q = c.corners[t * n + k];
                            let row = i + usize::from(q >= 2);
                            let col = if q == 0 || q == 3 { j } else { j1 };
                            if row > a && row < b && (col == 0 || col + 1 == cols) {
                                let corner = Corner { prev: face[(k + n - 1) % n], next: face[(k + 1) % n] };
                                ends.entry(face[k]).or_insert_with(|| Link { corners: Vec::new(), label: 0 }).corners.push(corner);
                            }
                        }
                    }
                }
                at += len;
                fk += len / 3;
                j += 1;
            }
        }
        if fk != sides.len() {
            return false;
        }
        let first = cells[..cc].to_vec();
        let last = cells[(b - a - 1) * cc..].to_vec();
        // Inside vertices: one cycle each; up-edges: the row above, the grid neighbours of
        // higher id along the row (on a full turn, column 0 has two and the last none), and the
        // diagonals counted above.
        let inside_rows = b - a - 1;
        let inside_cols = if g.sector { cols - 2 } else { cols };
        let reversed = reversed.unwrap_or(false);
        self.tally.used = inside_rows * inside_cols;
        self.tally.edges = 2 * inside_rows * inside_cols + edges;
        self.first = RowPart::Cells { cell_row: a, patterns: first, reversed, up_edges: first_edges, label: 0 };
        self.last = RowPart::Cells { cell_row: b - 1, patterns: last, reversed, up_edges: 0, label: 0 };
        self.others = ends.into_iter().collect();
        self.labels = 1;
        self.by_grid = true;
        self.cells = cells;
        true
    }

    /// The general path: every corner collected, every inside link walked.
    fn by_links(&mut self, g: &CheckGrid, faces: &BandFaces) {
        let (a, b, cols) = (self.first_row, self.last_row, g.cols);
        let mut c = Collector::new(g, self.sheet_base, a, b + 1 - a);
        for (f, _) in faces.iter() {
            c.add_face(f);
        }
        let mut scratch = Vec::new();
        for i in a + 1..b {
            for j in 0..cols {
                let s = (i - a) * cols + j;
                let slot = c.slots[s];
                let n = slot.n as usize;
                if n == 0 && !slot.spilled {
                    continue;
                }
                let v = self.sheet_base + (i * cols + j) as u32;
                if g.border(i, j) {
                    let link = Link { corners: slot.c[..n].to_vec(), label: slot.label };
                    put_link(&mut c.extra, &mut c.labels, v, link);
                } else if slot.spilled {
                    let mut link = c.extra.remove(&v).unwrap_or_default();
                    link.corners.extend_from_slice(&slot.c[..n]);
                    self.tally.count(link_defects(v, &link.corners, &mut scratch));
                } else {
                    self.tally.count(link_defects(v, &slot.c[..n], &mut scratch));
                }
            }
        }
        let rows_held = b + 1 - a;
        let mut first = c.slots[..cols].to_vec();
        let mut last = c.slots[(rows_held - 1) * cols..rows_held * cols].to_vec();
        self.others = c.extra.drain().collect();
        // Labels the merge needs, renumbered; the other components are finished.
        let mut map: HashMap<u32, u32> = HashMap::new();
        let labels = &mut c.labels;
        let mut remap = |l: u32| -> u32 {
            if l == u32::MAX {
                return l;
            }
            let r = labels.find(l);
            let next = map.len() as u32;
            *map.entry(r).or_insert(next)
        };
        for s in first.iter_mut().chain(last.iter_mut()) {
            s.label = remap(s.label);
        }
        for (_, l) in self.others.iter_mut() {
            l.label = remap(l.label);
        }
        self.labels = map.len() as u32;
        self.finished_components = c.labels.roots() - map.len();
        self.first = RowPart::Slots(first);
        self.last = RowPart::Slots(last);
    }
}

/// The corners of one band's faces, by vertex: inline slots for the band's rows, a store for
/// the rest (overflowing slots, vertices outside the rows).
struct Collector<'g> {
    g: &'g CheckGrid,
    base: u32,
    first: usize,
    rows: usize,
    slots: Vec<Slot>,
    extra: HashMap<u32, Link>,
    labels: Labels,
}

impl<'g> Collector<'g> {
    fn new(g: &'g CheckGrid, base: u32, first: usize, rows: usize) -> Self {
        let empty = Slot { n: 0, spilled: false, label: u32::MAX, c: [Corner::default(); SLOT_CORNERS] };
        Collector { g, base, first, rows, slots: vec![empty; rows * g.cols], extra: HashMap::new(), labels: Labels::default() }
    }

    #[inline]
    fn slot_of(&self, v: u32) -> Option<usize> {
        let k = (v as usize).checked_sub(self.base as usize)?;
        let k = k.checked_sub(self.first * self.g.cols)?;
        (k < self.rows * self.g.cols && (v as usize) < self.g.vertices).then_some(k)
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
                Some(s) if (self.slots[s].n as usize) < SLOT_CORNERS && !self.slots[s].spilled => {
                    let slot = &mut self.slots[s];
                    slot.c[slot.n as usize] = c;
                    slot.n += 1;
                    if k < 4 {
                        labels[k] = slot.label;
                        where_[k] = s;
                    }
                }
                Some(s) => {
                    // More corners than any listing here gives: keep them all, in the store.
                    let slot = self.slots[s];
                    let link = self.extra.entry(v).or_insert_with(|| Link { corners: Vec::new(), label: slot.label });
                    link.corners.extend_from_slice(&slot.c[..slot.n as usize]);
                    link.corners.push(c);
                    self.slots[s].n = 0;
                    self.slots[s].spilled = true;
                    if k < 4 {
                        labels[k] = link.label;
                    }
                }
                None => {
                    let link = self.extra.entry(v).or_insert_with(|| Link { corners: Vec::new(), label: u32::MAX });
                    link.corners.push(c);
                    if k < 4 {
                        labels[k] = link.label;
                    }
                }
            }
        }
        // Components: a face's corners are one component. A corner without a label takes the
        // face's; different labels are united.
        let m = n.min(4);
        let first = labels[..m].iter().copied().find(|&l| l != u32::MAX).unwrap_or_else(|| self.labels.fresh());
        for k in 0..m {
            if labels[k] == u32::MAX {
                if where_[k] != usize::MAX {
                    self.slots[where_[k]].label = first;
                } else if let Some(x) = self.extra.get_mut(&f[k]) {
                    x.label = first;
                }
            } else if labels[k] != first {
                self.labels.union(first, labels[k]);
            }
        }
    }
}

/// The last row of the band merged last: its links wait for the next band's first row.
struct PendingRow {
    base: u32,
    row: usize,
    part: RowPart,
}

/// The streaming validity check (see the module docs). Feed it every face once: the sheets in
/// bands of ascending vertex rows ([`StreamCheck::band`], or [`BandCheck::new`] in parallel and
/// [`StreamCheck::band_checked`] in order), then the closing faces ([`StreamCheck::closing`]),
/// then [`StreamCheck::finish`].
///
/// It uses the grid only to know when a vertex can get no more corners: a band's inside rows
/// once the band is fed, its last row once the next band is, except the border (first and last
/// rows, a sector's end columns, axis points), which waits for the closing faces. A face fed
/// out of that order leaves a vertex finished with a partial link, which is a defect, never
/// trusted.
pub struct StreamCheck {
    grid: CheckGrid,
    opts: StreamCheckOptions,
    pending: Option<PendingRow>,
    /// Links that wait for the closing faces, and any corner outside a band's rows.
    border: HashMap<u32, Link>,
    /// Union-find over component labels; compacted when it outgrows the live vertices.
    labels: Labels,
    finished_components: usize,
    measures: FaceMeasures,
    tally: Tally,
    scratch: Vec<(u32, u8, u8)>,
    corners: Vec<Corner>,
    /// The sheets' first and last rows, as the bands gave them, until the caps come.
    border_rows: Vec<(u32, usize, Option<RowPart>, Option<RowPart>)>,
    /// Bands merged, and those decided by the grid.
    bands: (usize, usize),
}

impl StreamCheck {
    /// A check for `solid`'s boundary.
    pub fn new(solid: &StreamSolid, opts: StreamCheckOptions) -> Self {
        StreamCheck {
            grid: CheckGrid::of(solid),
            opts,
            pending: None,
            border: HashMap::new(),
            labels: Labels::default(),
            finished_components: 0,
            measures: FaceMeasures::default(),
            tally: Tally::default(),
            scratch: Vec::new(),
            corners: Vec::new(),
            border_rows: Vec::new(),
            bands: (0, 0),
        }
    }

    /// Feeds one band of one sheet ([`BandCheck::new`] and [`StreamCheck::band_checked`] in
    /// one): its faces, whose sample corners lie on vertex rows `rows` of the sheet whose ids
    /// start at `sheet_base`, and where they are.
    pub fn band<P: Positions>(&mut self, sheet_base: u32, faces: &BandFaces, pos: &P, rows: std::ops::RangeInclusive<usize>) {
        let mut b = BandCheck::with_grid(&self.grid, sheet_base, faces, rows);
        b.measures = FaceMeasures::of(faces, pos, self.grid.vertices);
        self.band_checked(b);
    }

    /// Merges the next band's check: its first row completes the previous band's last row
    /// (same sheet, same row), whose links are then decided.
    pub fn band_checked(&mut self, b: BandCheck) {
        self.bands.0 += 1;
        self.bands.1 += usize::from(b.by_grid);
        self.measures.merge(&b.measures);
        self.tally.merge(&b.tally);
        self.finished_components += b.finished_components;
        let off = self.labels.len() as u32;
        for _ in 0..b.labels {
            self.labels.fresh();
        }
        let global = |l: u32| if l == u32::MAX { l } else { off + l };
        for (v, mut link) in b.others {
            link.label = global(link.label);
            put_link(&mut self.border, &mut self.labels, v, link);
        }
        let (mut first, mut last) = (b.first, b.last);
        first.relabel(global);
        last.relabel(global);
        match self.pending.take() {
            Some(p) if p.base == b.sheet_base && p.row == b.first_row => self.finish_row(p.base, p.row, Some(&p.part), Some(&first)),
            Some(p) => {
                self.finish_row(p.base, p.row, Some(&p.part), None);
                self.finish_row(b.sheet_base, b.first_row, None, Some(&first));
            }
            None => self.finish_row(b.sheet_base, b.first_row, None, Some(&first)),
        }
        self.pending = Some(PendingRow { base: b.sheet_base, row: b.last_row, part: last });
        self.maybe_compact_labels();
    }

    /// Decides the links of row `i` of the sheet at `base` from the corners the band below
    /// (`below`, its last row) and the band above (`above`, its first row) give it; border
    /// vertices move to the store.
    fn finish_row(&mut self, base: u32, i: usize, below: Option<&RowPart>, above: Option<&RowPart>) {
        let g = self.grid;
        let (cols, grid_border) = (g.cols, i == 0 || i + 1 == g.rows);
        // The first and last rows wait for the caps, as they came (a pattern per cell when
        // decided by the grid).
        if grid_border {
            if self.border_rows.iter().any(|r| r.0 == base && r.1 == i) {
                // The row came twice (bands fed out of order): this time into the store.
                for j in 0..cols {
                    self.finish_vertex(base, i, j, below, above);
                }
            } else {
                self.border_rows.push((base, i, below.cloned(), above.cloned()));
            }
            return;
        }
        // Both sides decided by the grid, turning the same way: the row is inside their union,
        // so its vertices are counted as a band's inside vertices are (and a sector's end
        // columns wait for the walls).
        if let (Some(RowPart::Cells { reversed: r0, label: l0, .. }), Some(RowPart::Cells { reversed: r1, up_edges, label: l1, .. })) = (below, above) {
            if r0 == r1 && !grid_border && cols >= 3 {
                self.labels.meet(*l0, *l1);
                let inside = if g.sector { cols - 2 } else { cols };
                self.tally.used += inside;
                self.tally.edges += 2 * inside + up_edges;
                if g.sector {
                    for j in [0, cols - 1] {
                        self.finish_vertex(base, i, j, below, above);
                    }
                }
                return;
            }
        }
        for j in 0..cols {
            self.finish_vertex(base, i, j, below, above);
        }
    }

    fn finish_vertex(&mut self, base: u32, i: usize, j: usize, below: Option<&RowPart>, above: Option<&RowPart>) {
        let g = self.grid;
        let mut corners = std::mem::take(&mut self.corners);
        corners.clear();
        let (mut label, mut spilled) = (u32::MAX, false);
        for part in [below, above].into_iter().flatten() {
            let (l, s) = part.corners_at(&g, base, i, j, &mut corners);
            label = self.labels.meet(label, l);
            spilled |= s;
        }
        if corners.is_empty() && !spilled {
            self.corners = corners;
            return;
        }
        let v = base + (i * g.cols + j) as u32;
        if g.border(i, j) {
            put_link(&mut self.border, &mut self.labels, v, Link { corners: corners.clone(), label });
        } else if spilled {
            let mut link = self.border.remove(&v).unwrap_or_default();
            link.corners.extend_from_slice(&corners);
            let d = link_defects(v, &link.corners, &mut self.scratch);
            self.tally.count(d);
        } else {
            let d = link_defects(v, &corners, &mut self.scratch);
            self.tally.count(d);
        }
        self.corners = corners;
    }

    fn finish_pending(&mut self) {
        if let Some(p) = self.pending.take() {
            self.finish_row(p.base, p.row, Some(&p.part), None);
        }
    }

    /// Feeds the closing faces (caps and walls), with a geometry that holds every vertex they
    /// use.
    pub fn closing<P: Positions>(&mut self, faces: &BandFaces, pos: &P) {
        self.finish_pending();
        let g = self.grid;
        let cols = g.cols;
        let held = std::mem::take(&mut self.border_rows);
        // A sector's end columns meet the walls too: they go to the store with the axis points.
        if g.sector {
            for (base, i, below, above) in &held {
                for j in [0, cols - 1] {
                    self.finish_vertex(*base, *i, j, below.as_ref(), above.as_ref());
                }
            }
        }
        // The other vertices of the held rows, densely: the caps' corners (two each in a valid
        // solid; more overflow to a map) and a label, first the bands'.
        let at_row = |v: u32| -> Option<(usize, usize)> {
            held.iter().enumerate().find_map(|(e, (base, i, _, _))| {
                let k = (v as usize).checked_sub(*base as usize + i * cols).filter(|&k| k < cols)?;
                (!(g.sector && (k == 0 || k + 1 == cols))).then_some((e, k))
            })
        };
        // The labels the two bands beside a held row gave a vertex meet (one component).
        let mut dense: Vec<Vec<([Corner; 2], u8, u32)>> = Vec::with_capacity(held.len());
        for (_, _, below, above) in &held {
            let part_label = |p: &Option<RowPart>, j: usize| p.as_ref().map_or(u32::MAX, |p| p.label_at(j));
            dense.push((0..cols).map(|j| ([Corner::default(); 2], 0u8, self.labels.meet(part_label(below, j), part_label(above, j)))).collect());
        }
        let mut overflow: HashMap<u32, Vec<Corner>> = HashMap::new();
        let m = FaceMeasures::of(faces, pos, self.grid.vertices);
        self.measures.merge(&m);
        for (f, _) in faces.iter() {
            let n = f.len();
            let mut label = u32::MAX;
            for k in 0..n {
                let c = Corner { prev: f[(k + n - 1) % n], next: f[(k + 1) % n] };
                let l = match at_row(f[k]) {
                    Some((e, j)) => {
                        let d = &mut dense[e][j];
                        if (d.1 as usize) < d.0.len() {
                            d.0[d.1 as usize] = c;
                            d.1 += 1;
                        } else {
                            overflow.entry(f[k]).or_default().push(c);
                        }
                        d.2
                    }
                    None => {
                        let link = self.border.entry(f[k]).or_insert_with(|| Link { corners: Vec::new(), label: u32::MAX });
                        link.corners.push(c);
                        link.label
                    }
                };
                label = self.labels.meet(label, l);
            }
            // Every corner of the face in one component.
            let label = if label == u32::MAX { self.labels.fresh() } else { label };
            for &v in f {
                match at_row(v) {
                    Some((e, j)) if dense[e][j].2 == u32::MAX => dense[e][j].2 = label,
                    Some(_) => {}
                    None => {
                        if let Some(x) = self.border.get_mut(&v) {
                            if x.label == u32::MAX {
                                x.label = label;
                            }
                        }
                    }
                }
            }
        }
        // Decide the held vertices: the bands' corners, the caps', and any in the store (an
        // overflowing slot, a row held twice).
        let mut corners = std::mem::take(&mut self.corners);
        for ((base, i, below, above), row) in held.iter().zip(&dense) {
            for (j, d) in row.iter().enumerate() {
                if g.sector && (j == 0 || j + 1 == cols) {
                    continue;
                }
                let v = base + (i * cols + j) as u32;
                corners.clear();
                for part in [below, above].into_iter().flatten() {
                    part.corners_at(&g, *base, *i, j, &mut corners);
                }
                corners.extend_from_slice(&d.0[..d.1 as usize]);
                if let Some(x) = overflow.remove(&v) {
                    corners.extend_from_slice(&x);
                }
                if let Some(link) = self.border.remove(&v) {
                    corners.extend_from_slice(&link.corners);
                    if link.label != u32::MAX && d.2 != u32::MAX {
                        self.labels.union(link.label, d.2);
                    }
                }
                if !corners.is_empty() {
                    let d = link_defects(v, &corners, &mut self.scratch);
                    self.tally.count(d);
                }
            }
        }
        self.corners = corners;
        // Corners met nowhere else (a face naming a vertex of no row): decided at the end.
        for (v, c) in overflow {
            let link = self.border.entry(v).or_insert_with(|| Link { corners: Vec::new(), label: u32::MAX });
            link.corners.extend_from_slice(&c);
        }
    }

    /// Bands merged so far, and how many of them were decided by the grid.
    pub fn bands(&self) -> (usize, usize) {
        self.bands
    }

    /// The rounding moment of the faces fed so far (see [`FaceMeasures::rounding_moment`]).
    pub fn rounding_moment(&self) -> f64 {
        self.measures.moment
    }

    /// Labels still referenced by the pending row or the store keep their components; a
    /// component neither references can grow no more and is counted. Runs when the label
    /// table outgrows them, so its size stays bounded by them.
    fn maybe_compact_labels(&mut self) {
        let live = (1 + self.border_rows.len()) * self.grid.cols + self.border.len();
        if self.labels.len() <= 4 * live + 1024 {
            return;
        }
        let mut map: HashMap<u32, u32> = HashMap::new();
        let mut refs: Vec<u32> = Vec::new();
        if let Some(p) = &self.pending {
            refs.extend(p.part.labels());
        }
        for (_, _, a, b) in &self.border_rows {
            refs.extend(a.iter().chain(b).flat_map(|p| p.labels()));
        }
        refs.extend(self.border.values().map(|l| l.label).filter(|&l| l != u32::MAX));
        for &l in &refs {
            let r = self.labels.find(l);
            let next = map.len() as u32;
            map.entry(r).or_insert(next);
        }
        self.finished_components += self.labels.roots() - map.len();
        let mut labels = std::mem::take(&mut self.labels);
        let mut remap = |l: u32| if l == u32::MAX { l } else { map[&labels.find(l)] };
        if let Some(p) = &mut self.pending {
            p.part.relabel(&mut remap);
        }
        for (_, _, a, b) in &mut self.border_rows {
            for p in a.iter_mut().chain(b.iter_mut()) {
                p.relabel(&mut remap);
            }
        }
        for l in self.border.values_mut() {
            l.label = remap(l.label);
        }
        self.labels = Labels((0..map.len() as u32).collect());
    }

    /// Finalizes every link and returns the report ([`MeshReport::faces_by_sides`] is left
    /// empty: the caller knows the listing's histogram).
    pub fn finish(mut self) -> MeshReport {
        self.finish_pending();
        for (base, i, below, above) in std::mem::take(&mut self.border_rows) {
            for j in 0..self.grid.cols {
                self.finish_vertex(base, i, j, below.as_ref(), above.as_ref());
            }
        }
        let border: Vec<(u32, Link)> = self.border.drain().collect();
        for (v, link) in &border {
            let d = link_defects(*v, &link.corners, &mut self.scratch);
            self.tally.count(d);
        }
        let components = self.finished_components + self.labels.roots();
        let m = &self.measures;
        let diag = if m.lo[0] <= m.hi[0] { norm(sub(m.hi, m.lo)) } else { 0.0 };
        let limit = self.opts.zero_area_tolerance * diag;
        let zero_area = m.thin.iter().filter(|&&h2| h2 <= limit * limit).count();
        let degenerate = m.degenerate + zero_area;
        let (faces, corners, non_finite, volume6, area) = (m.faces, m.corners, m.non_finite, m.volume6, m.area);
        let t = self.tally;
        let d = t.defects;
        let closed_ok = d.boundary == 0 && d.misoriented == 0 && d.non_manifold == 0;
        let euler = t.used as i64 - t.edges as i64 + faces as i64;
        let condition = if faces == 0 {
            Condition::Empty
        } else if d.non_manifold > 0 || degenerate > 0 || non_finite > 0 {
            Condition::Irregular
        } else if d.misoriented > 0 {
            Condition::Regular
        } else if d.boundary > 0 {
            Condition::Oriented
        } else if t.pinched > 0 {
            Condition::Closed
        } else if volume6.is_nan() || volume6 <= 0.0 {
            Condition::VertexManifold
        } else {
            Condition::Solid
        };
        let genus = (closed_ok && (2 * components as i64 - euler) % 2 == 0).then(|| (2 * components as i64 - euler) / 2);
        MeshReport {
            condition,
            vertices: t.used,
            unused_vertices: self.grid.vertices.saturating_sub(t.used),
            edges: t.edges,
            faces,
            faces_by_sides: Vec::new(),
            triangles: corners.saturating_sub(2 * faces),
            degenerate_faces: degenerate,
            zero_area_faces: zero_area,
            non_finite_vertices: non_finite,
            boundary_edges: d.boundary,
            non_manifold_edges: d.non_manifold,
            misoriented_edges: d.misoriented,
            pinched_vertices: if closed_ok { t.pinched } else { 0 },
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

/// A block of columns of two vertex rows of a band decided by the grid, as coordinate columns
/// (one column more than the block's cells), and a run's outputs.
#[derive(Default)]
struct GridScratch {
    /// `[lower, upper]` rows, `x, y, z` each.
    rows: [[Vec<f64>; 3]; 2],
    out: Vec<f64>,
}

thread_local! {
    static GRID_SCRATCH: std::cell::RefCell<GridScratch> = std::cell::RefCell::new(GridScratch::default());
}

/// Coordinates of `n` consecutive corners of one kind.
type Lane<'a> = [&'a [f64]; 3];

impl GridScratch {
    /// Loads columns `j0..=j0 + n` of a vertex row (the column past a full turn's last is its
    /// first) as `rows[at]`.
    fn block(&mut self, at: usize, row: &[[f64; 3]], j0: usize, n: usize) {
        let cols = row.len();
        let src = &row[j0..(j0 + n + 1).min(cols)];
        let [x, y, z] = &mut self.rows[at];
        // One pass over the points, three columns out (the resize only grows the scratch).
        for v in [&mut *x, &mut *y, &mut *z] {
            v.resize(n + 1, 0.0);
        }
        let (x, y, z) = (&mut x[..src.len()], &mut y[..src.len()], &mut z[..src.len()]);
        for (k, p) in src.iter().enumerate() {
            x[k] = p[0];
            y[k] = p[1];
            z[k] = p[2];
        }
        if src.len() == n {
            // The column past a full turn's last is its first.
            for (d, v) in self.rows[at].iter_mut().enumerate() {
                v[n] = row[0][d];
            }
        }
    }
}

/// Corner `q` (0: A, 1: B, 2: C, 3: D) of cells `j0..j0 + n` of the two rows.
fn corner(rows: &[[Vec<f64>; 3]; 2], q: u8, j0: usize, n: usize) -> Lane<'_> {
    let (r, off) = match q {
        0 => (0, 0),
        1 => (0, 1),
        2 => (1, 1),
        _ => (1, 0),
    };
    let at = j0 + off;
    [&rows[r][0][at..at + n], &rows[r][1][at..at + n], &rows[r][2][at..at + n]]
}

/// Per face of a run of quads `(a, b, c, d)` fanned from `a`, as [`FaceMeasures::of`]
/// computes them: `out` = `[a·(c1 + c2) terms | area | moment | |c1 + c2|² | longest edge²]`,
/// `n` each.
#[inline(never)]
fn quad_run(a: Lane, b: Lane, c: Lane, d: Lane, out: &mut [f64], moment: bool) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked above); the function is otherwise safe.
            unsafe { quad_run_avx2(a, b, c, d, out, moment) };
            return;
        }
    }
    quad_run_generic(a, b, c, d, out, moment)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn quad_run_avx2(a: Lane, b: Lane, c: Lane, d: Lane, out: &mut [f64], moment: bool) {
    quad_run_generic(a, b, c, d, out, moment)
}

/// Lane-wise minimum and maximum of coordinates `flat` (points, flattened: lane `k` holds
/// axis `k % 3`), or `None` when one is not finite. One pass: an exponent test OR-reduced
/// beside comparison min/max in lanes of four points, which vectorizes (AVX2 when the CPU
/// has it).
#[inline(never)]
fn finite_box(flat: &[f64]) -> Option<([f64; 12], [f64; 12])> {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked above); the function is otherwise safe.
            return unsafe { finite_box_avx2(flat) };
        }
    }
    finite_box_generic(flat)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn finite_box_avx2(flat: &[f64]) -> Option<([f64; 12], [f64; 12])> {
    finite_box_generic(flat)
}

#[inline(always)]
fn finite_box_generic(flat: &[f64]) -> Option<([f64; 12], [f64; 12])> {
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    let (mut lo, mut hi, mut bad) = ([f64::INFINITY; 12], [f64::NEG_INFINITY; 12], [0u64; 12]);
    let mut chunks = flat.chunks_exact(12);
    for c in &mut chunks {
        for k in 0..12 {
            bad[k] |= u64::from(c[k].to_bits() & EXP == EXP);
            lo[k] = if c[k] < lo[k] { c[k] } else { lo[k] };
            hi[k] = if c[k] > hi[k] { c[k] } else { hi[k] };
        }
    }
    for (k, &x) in chunks.remainder().iter().enumerate() {
        bad[k] |= u64::from(x.to_bits() & EXP == EXP);
        lo[k] = lo[k].min(x);
        hi[k] = hi[k].max(x);
    }
    (bad.iter().fold(0, |a, &b| a | b) == 0).then_some((lo, hi))
}

/// A run's five output columns of `n` each (see [`quad_run`]).
#[inline(always)]
fn outputs(out: &mut [f64], n: usize) -> [&mut [f64]; 5] {
    let (tv, rest) = out.split_at_mut(n);
    let (ta, rest) = rest.split_at_mut(n);
    let (tm, rest) = rest.split_at_mut(n);
    let (tx, rest) = rest.split_at_mut(n);
    [tv, ta, tm, tx, &mut rest[..n]]
}

#[inline(always)]
fn quad_run_generic(a: Lane, b: Lane, c: Lane, d: Lane, out: &mut [f64], moment: bool) {
    let n = a[0].len();
    let [tv, ta, tm, tx, tl] = outputs(out, n);
    let (ax, ay, az) = (&a[0][..n], &a[1][..n], &a[2][..n]);
    let (bx, by, bz) = (&b[0][..n], &b[1][..n], &b[2][..n]);
    let (cx, cy, cz) = (&c[0][..n], &c[1][..n], &c[2][..n]);
    let (dx, dy, dz) = (&d[0][..n], &d[1][..n], &d[2][..n]);
    let tm = &mut tm[..n];
    for t in 0..n {
        let (pa, pb, pc, pd) = ([ax[t], ay[t], az[t]], [bx[t], by[t], bz[t]], [cx[t], cy[t], cz[t]], [dx[t], dy[t], dz[t]]);
        let (ab, bc, cd, da) = (sub(pb, pa), sub(pc, pb), sub(pd, pc), sub(pa, pd));
        let l2 = [ab, bc, cd, da].iter().fold(0.0f64, |m, e| m.max(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]));
        let (ac, ad) = (sub(pc, pa), sub(pd, pa));
        let (c1, c2) = (cross(ab, ac), cross(ac, ad));
        tv[t] = (pa[0] * c1[0] + pa[1] * c1[1] + pa[2] * c1[2]) + (pa[0] * c2[0] + pa[1] * c2[1] + pa[2] * c2[2]);
        ta[t] = 0.5 * (norm(c1) + norm(c2));
        if moment {
            let mut reach = [0.0f64; 3];
            for dd in 0..3 {
                reach[dd] = pa[dd].abs().max(pb[dd].abs()).max(pc[dd].abs()).max(pd[dd].abs());
            }
            let r = |cr: [f64; 3]| reach[0] * cr[0].abs() + reach[1] * cr[1].abs() + reach[2] * cr[2].abs();
            tm[t] = 0.5 * (r(c1) + r(c2));
        }
        let vx = [c1[0] + c2[0], c1[1] + c2[1], c1[2] + c2[2]];
        tx[t] = vx[0] * vx[0] + vx[1] * vx[1] + vx[2] * vx[2];
        tl[t] = l2;
    }
}

/// Per face of a run of triangles `(a, b, c)`, as [`FaceMeasures::of`] computes them:
/// `out` = `[a·cr | area | moment | |cr|² | longest edge²]`, `n` each.
#[inline(never)]
fn tri_run(a: Lane, b: Lane, c: Lane, out: &mut [f64], moment: bool) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked above); the function is otherwise safe.
            unsafe { tri_run_avx2(a, b, c, out, moment) };
            return;
        }
    }
    tri_run_generic(a, b, c, out, moment)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn tri_run_avx2(a: Lane, b: Lane, c: Lane, out: &mut [f64], moment: bool) {
    tri_run_generic(a, b, c, out, moment)
}

#[inline(always)]
fn tri_run_generic(a: Lane, b: Lane, c: Lane, out: &mut [f64], moment: bool) {
    let n = a[0].len();
    let [tv, ta, tm, tx, tl] = outputs(out, n);
    let (ax, ay, az) = (&a[0][..n], &a[1][..n], &a[2][..n]);
    let (bx, by, bz) = (&b[0][..n], &b[1][..n], &b[2][..n]);
    let (cx, cy, cz) = (&c[0][..n], &c[1][..n], &c[2][..n]);
    let tm = &mut tm[..n];
    for t in 0..n {
        let (pa, pb, pc) = ([ax[t], ay[t], az[t]], [bx[t], by[t], bz[t]], [cx[t], cy[t], cz[t]]);
        let (ab, ac, bc) = (sub(pb, pa), sub(pc, pa), sub(pc, pb));
        tl[t] = (ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2]).max(bc[0] * bc[0] + bc[1] * bc[1] + bc[2] * bc[2]).max(ac[0] * ac[0] + ac[1] * ac[1] + ac[2] * ac[2]);
        let cr = cross(ab, ac);
        tv[t] = pa[0] * cr[0] + pa[1] * cr[1] + pa[2] * cr[2];
        let vx2 = cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2];
        ta[t] = 0.5 * vx2.sqrt();
        if moment {
            let mut reach = [0.0f64; 3];
            for d in 0..3 {
                reach[d] = pa[d].abs().max(pb[d].abs()).max(pc[d].abs());
            }
            tm[t] = 0.5 * (reach[0] * cr[0].abs() + reach[1] * cr[1].abs() + reach[2] * cr[2].abs());
        }
        tx[t] = vx2;
    }
}
