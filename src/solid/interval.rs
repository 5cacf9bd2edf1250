//! Interval solids: per-sample sets of radial intervals on one grid, their per-ray Booleans,
//! and the closed, oriented, manifold boundary of their union.
//!
//! A solid is an ordered list of [`Layer`]s. Layer `k` holds, per sample, an interval
//! `[lo, hi]` with `0 ≤ lo ≤ hi` and `hi_k ≤ lo_{k+1}`: object mode is one layer `[0, r]`
//! (0 is the axis), scene mode `[r, R]`, a shell `[r − T, r]`. A layer may have zero thickness
//! (`lo = hi`) at some samples: that is where a region ends. Booleans are per-ray interval
//! operations written with clamps, so every result layer is a continuous function of the
//! inputs and keeps the grid's connectivity; no mesh is intersected and nothing depends on a
//! tolerance.
//!
//! The boundary ([`IntervalSolid::assemble`]) is the union of the layers' volume elements,
//! one per sheet face and layer. Vertices are identified by sample and radius, so an element
//! whose interval closes at some of its corners becomes a wedge that ends in a knife edge
//! there (no sliver wall, no zero-length edge), elements of touching layers share their
//! common sheet (which then cancels), and where regions meet only along an edge or at a
//! vertex the boundary is split into separate manifold sheets that share positions, never a
//! pinched vertex or an edge with four faces. docs/RESTORATION.md states the rules and what
//! they mean for volumes.

use super::validity::Dsu;
use super::{assemble, AssemblyError, Inner, Intervals, SolidOptions};
use crate::geometry::CylFrame;
use crate::grid::{GridSpec, Sampling};
use crate::mesh::{FaceTag, PolyList, PolyMesh};
use crate::topology::{BoundaryLine, Topology};
use crate::vec3::{cross, dot, norm, sub};

/// One layer of an interval solid: per sample (row-major), the interval `[lo, hi]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl Layer {
    /// Inner radii (0 is the axis).
    pub fn lo(&self) -> &[f64] {
        &self.lo
    }
    /// Outer radii.
    pub fn hi(&self) -> &[f64] {
        &self.hi
    }
    /// True when the layer has zero thickness everywhere (it holds no volume).
    pub fn is_void(&self) -> bool {
        self.lo.iter().zip(&self.hi).all(|(l, h)| l == h)
    }
}

/// A solid given by radial intervals per sample of one grid.
#[derive(Clone, Debug, PartialEq)]
pub struct IntervalSolid {
    grid: GridSpec,
    layers: Vec<Layer>,
}

/// Errors of interval solids. `GridMismatch`, `BadInterval`, `Overlap` and `BadThickness`
/// come from user input (two scans that do not share a grid, a hand-made layer); `Shape` is a
/// caller's bug.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntervalError {
    /// The two solids do not lie on one grid.
    #[error("the two solids lie on different grids ({a_rows}×{a_cols}, {a_kind} vs {b_rows}×{b_cols}, {b_kind}): resample one onto the other's grid first")]
    GridMismatch {
        /// Rows of the first.
        a_rows: usize,
        /// Columns of the first.
        a_cols: usize,
        /// Closure and sampling of the first.
        a_kind: String,
        /// Rows of the second.
        b_rows: usize,
        /// Columns of the second.
        b_cols: usize,
        /// Closure and sampling of the second.
        b_kind: String,
    },
    /// An array does not match the grid.
    #[error("{what} has {len} values for a grid of {samples} samples")]
    Shape {
        /// Which array.
        what: &'static str,
        /// Its length.
        len: usize,
        /// Grid samples.
        samples: usize,
    },
    /// An interval is reversed, negative or not finite.
    #[error("layer {layer}, sample (row {i}, column {j}): the radial interval [{lo}, {hi}] must be finite with 0 ≤ lo ≤ hi")]
    BadInterval {
        /// Layer.
        layer: usize,
        /// Row.
        i: usize,
        /// Column.
        j: usize,
        /// Inner radius.
        lo: f64,
        /// Outer radius.
        hi: f64,
    },
    /// A layer starts below the end of the layer under it.
    #[error("layer {layer}, sample (row {i}, column {j}): it starts at radius {lo}, inside the layer under it (which ends at {below_hi}); layers must be ordered and disjoint")]
    Overlap {
        /// Layer.
        layer: usize,
        /// Row.
        i: usize,
        /// Column.
        j: usize,
        /// Its inner radius.
        lo: f64,
        /// The outer radius of the layer under it.
        below_hi: f64,
    },
    /// A thickness or offset is not usable.
    #[error("{what} must be finite and non-negative (got {value})")]
    BadThickness {
        /// Which parameter.
        what: &'static str,
        /// Its value.
        value: f64,
    },
}

fn grid_kind(g: &GridSpec) -> String {
    format!("{:?} {:?}", g.closure(), g.sampling()).to_lowercase()
}

#[inline]
fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    x.max(lo).min(hi)
}

impl IntervalSolid {
    /// The empty solid on a grid (a value, not an error).
    pub fn empty(grid: GridSpec) -> Self {
        IntervalSolid { grid, layers: Vec::new() }
    }
    /// The object-mode solid `[0, r]` (the wedges to the axis).
    pub fn object(grid: GridSpec, r: &[f64]) -> Result<Self, IntervalError> {
        Self::band(grid, &vec![0.0; r.len()], r)
    }
    /// The solid cylinder `[0, radius]` over the grid (scene mode's cut-off cylinder).
    pub fn cylinder(grid: GridSpec, radius: f64) -> Result<Self, IntervalError> {
        let n = grid.samples();
        Self::band(grid, &vec![0.0; n], &vec![radius; n])
    }
    /// The scene-mode solid: the cut-off cylinder minus the object solid of `r`, `[r, R]`.
    pub fn scene(grid: GridSpec, r: &[f64], cutoff: f64) -> Result<Self, IntervalError> {
        Self::cylinder(grid, cutoff)?.difference(&Self::object(grid, r)?)
    }
    /// One layer `[lo, hi]`.
    pub fn band(grid: GridSpec, lo: &[f64], hi: &[f64]) -> Result<Self, IntervalError> {
        Self::from_layers(grid, vec![(lo.to_vec(), hi.to_vec())])
    }
    /// Layers given as `(lo, hi)` arrays, bottom to top; layers of zero thickness everywhere
    /// are dropped.
    pub fn from_layers(grid: GridSpec, layers: Vec<(Vec<f64>, Vec<f64>)>) -> Result<Self, IntervalError> {
        let n = grid.samples();
        let cols = grid.cols();
        let mut out: Vec<Layer> = Vec::with_capacity(layers.len());
        for (k, (lo, hi)) in layers.into_iter().enumerate() {
            for (what, a) in [("inner radii", &lo), ("outer radii", &hi)] {
                if a.len() != n {
                    return Err(IntervalError::Shape { what, len: a.len(), samples: n });
                }
            }
            for s in 0..n {
                let (l, h) = (lo[s], hi[s]);
                if !(l.is_finite() && h.is_finite() && l >= 0.0 && l <= h) {
                    return Err(IntervalError::BadInterval { layer: k, i: s / cols, j: s % cols, lo: l, hi: h });
                }
                if let Some(below) = out.last() {
                    if l < below.hi[s] {
                        return Err(IntervalError::Overlap { layer: k, i: s / cols, j: s % cols, lo: l, below_hi: below.hi[s] });
                    }
                }
            }
            let layer = Layer { lo: lo.iter().map(|&x| x + 0.0).collect(), hi: hi.iter().map(|&x| x + 0.0).collect() };
            if !layer.is_void() {
                out.push(layer);
            }
        }
        Ok(IntervalSolid { grid, layers: out })
    }
    /// The grid.
    pub fn grid(&self) -> &GridSpec {
        &self.grid
    }
    /// The layers, bottom to top (none of them void).
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }
    /// True when the solid holds no volume.
    pub fn is_empty(&self) -> bool {
        self.layers.is_empty()
    }
    /// The largest radius of the solid (0 when empty).
    pub fn max_radius(&self) -> f64 {
        self.layers.last().map_or(0.0, |l| l.hi.iter().fold(0.0, |m, &x| m.max(x)))
    }

    fn same_grid(&self, o: &Self) -> Result<(), IntervalError> {
        if self.grid == o.grid {
            return Ok(());
        }
        let (a, b) = (&self.grid, &o.grid);
        Err(IntervalError::GridMismatch {
            a_rows: a.rows(),
            a_cols: a.cols(),
            a_kind: grid_kind(a),
            b_rows: b.rows(),
            b_cols: b.cols(),
            b_kind: grid_kind(b),
        })
    }

    fn from_raw(grid: GridSpec, layers: Vec<Layer>) -> Self {
        IntervalSolid { grid, layers: layers.into_iter().filter(|l| !l.is_void()).collect() }
    }

    /// `self − o`: per ray, the parts of `self`'s intervals outside `o`'s. A layer `[l, h]`
    /// minus `[bl, bh]` leaves `[l, clamp(bl)]` and `[clamp(bh), h]` (clamped into `[l, h]`),
    /// so where nothing is left the empty interval sits on the subtracted surface and the
    /// layer ends in a knife edge there.
    pub fn difference(&self, o: &Self) -> Result<Self, IntervalError> {
        self.same_grid(o)?;
        let mut cur = self.layers.clone();
        for b in &o.layers {
            let mut next = Vec::with_capacity(2 * cur.len());
            for a in &cur {
                let n = a.lo.len();
                let (mut l1, mut h1, mut l2, mut h2) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
                for s in 0..n {
                    let (l, h) = (a.lo[s], a.hi[s]);
                    l1.push(l);
                    h1.push(clamp(b.lo[s], l, h));
                    l2.push(clamp(b.hi[s], l, h));
                    h2.push(h);
                }
                next.push(Layer { lo: l1, hi: h1 });
                next.push(Layer { lo: l2, hi: h2 });
            }
            cur = next.into_iter().filter(|l| !l.is_void()).collect();
        }
        Ok(Self::from_raw(self.grid, cur))
    }

    /// `self ∩ o`: per ray, the common parts (`[clamp(bl), clamp(bh)]` of each layer `[l, h]`).
    pub fn intersection(&self, o: &Self) -> Result<Self, IntervalError> {
        self.same_grid(o)?;
        let mut out = Vec::new();
        for a in &self.layers {
            for b in &o.layers {
                let (lo, hi) = a.lo.iter().zip(&a.hi).zip(b.lo.iter().zip(&b.hi)).map(|((&l, &h), (&bl, &bh))| (clamp(bl, l, h), clamp(bh, l, h))).unzip();
                out.push(Layer { lo, hi });
            }
        }
        Ok(Self::from_raw(self.grid, out))
    }

    /// `self ∪ o`: per ray, the union. Computed as `C − ((C − self) ∩ (C − o))` with `C` a
    /// cylinder enclosing both, so that merged intervals stay one layer.
    pub fn union(&self, o: &Self) -> Result<Self, IntervalError> {
        self.same_grid(o)?;
        let r = 2.0 * self.max_radius().max(o.max_radius()) + 1.0;
        let c = Self::cylinder(self.grid, r)?;
        // The complements reach `r` everywhere, so nothing of `C` is left above the result.
        c.difference(&c.difference(self)?.intersection(&c.difference(o)?)?)
    }

    /// Every interval grown by `d` on both sides (inner sides clamped at the axis), merged
    /// where they overlap: the radial dilation a printing clearance subtracts.
    pub fn dilated(&self, d: f64) -> Result<Self, IntervalError> {
        self.dilated_by(&vec![d; self.grid.samples()])
    }

    /// As [`Self::dilated`] with a distance per sample (a clearance measured along the
    /// surface normal needs more radial distance where the surface is inclined).
    pub fn dilated_by(&self, d: &[f64]) -> Result<Self, IntervalError> {
        let n = self.grid.samples();
        if d.len() != n {
            return Err(IntervalError::Shape { what: "dilation distances", len: d.len(), samples: n });
        }
        if let Some(&bad) = d.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
            return Err(IntervalError::BadThickness { what: "dilation", value: bad });
        }
        let mut out = Self::empty(self.grid);
        for a in &self.layers {
            let lo: Vec<f64> = a.lo.iter().zip(d).map(|(&l, &d)| if l == 0.0 { 0.0 } else { (l - d).max(0.0) }).collect();
            let hi: Vec<f64> = a.hi.iter().zip(d).map(|(&h, &d)| h + d).collect();
            out = out.union(&Self::from_raw(self.grid, vec![Layer { lo, hi }]))?;
        }
        Ok(out)
    }

    /// The shell of thickness `t` under each layer's outer surface, `[max(hi − t, lo), hi]`
    /// (an object's hollow print: clamped at the axis).
    pub fn shell_outer(&self, t: f64) -> Result<Self, IntervalError> {
        self.shell(t, true)
    }
    /// The shell of thickness `t` over each layer's inner surface, `[lo, min(lo + t, hi)]`
    /// (a scene-mode relief's backing, when the layer reaches far enough).
    pub fn shell_inner(&self, t: f64) -> Result<Self, IntervalError> {
        self.shell(t, false)
    }
    fn shell(&self, t: f64, outer: bool) -> Result<Self, IntervalError> {
        if !(t.is_finite() && t > 0.0) {
            return Err(IntervalError::BadThickness { what: "shell thickness", value: t });
        }
        let layers = self
            .layers
            .iter()
            .map(|a| {
                let (lo, hi) = a
                    .lo
                    .iter()
                    .zip(&a.hi)
                    .map(|(&l, &h)| if outer { ((h - t).max(l), h) } else { (l, (l + t).min(h)) })
                    .unzip();
                Layer { lo, hi }
            })
            .collect();
        Ok(Self::from_raw(self.grid, layers))
    }

    /// Closes every interval thinner than `min` (it becomes a knife edge on its inner side),
    /// so a printed part has no sheet thinner than the printer can make. `min = 0` changes
    /// nothing.
    pub fn trimmed(&self, min: f64) -> Result<Self, IntervalError> {
        if !(min.is_finite() && min >= 0.0) {
            return Err(IntervalError::BadThickness { what: "minimum thickness", value: min });
        }
        let layers = self
            .layers
            .iter()
            .map(|a| {
                let hi = a.lo.iter().zip(&a.hi).map(|(&l, &h)| if h - l < min { l } else { h }).collect();
                Layer { lo: a.lo.clone(), hi }
            })
            .collect();
        Ok(Self::from_raw(self.grid, layers))
    }

    /// Per sample, the total radial length of the intervals.
    pub fn thickness(&self) -> Vec<f64> {
        let mut t = vec![0.0; self.grid.samples()];
        for l in &self.layers {
            for (s, (a, b)) in l.lo.iter().zip(&l.hi).enumerate() {
                t[s] += b - a;
            }
        }
        t
    }

    /// The closed, outward-oriented, edge- and vertex-manifold boundary of the solid, or an
    /// empty mesh for the empty solid.
    ///
    /// A single layer that is open everywhere (`lo < hi`, and `lo` all axis or all positive)
    /// goes through the kernel's [`assemble`], so object and scene scans keep its vertex
    /// numbering, cap styles and figures. Anything else is assembled here with fan caps
    /// (`opts.cap` is honoured only on that kernel path).
    pub fn assemble(&self, topo: &Topology, frame: &CylFrame, colors: Option<&[[u8; 3]]>, opts: &SolidOptions) -> Result<PolyMesh, AssemblyError> {
        let n = self.grid.samples();
        if *topo.grid() != self.grid {
            return Err(AssemblyError::Shape { what: "topology grid samples", len: topo.grid().samples(), samples: n });
        }
        if let Some(c) = colors {
            if c.len() != n {
                return Err(AssemblyError::Shape { what: "colours", len: c.len(), samples: n });
            }
        }
        if self.layers.is_empty() {
            return Ok(PolyMesh { positions: Vec::new(), colors: colors.map(|_| Vec::new()), faces: PolyList::new(), tags: Vec::new() });
        }
        if let [l] = self.layers.as_slice() {
            let open = l.lo.iter().zip(&l.hi).all(|(a, b)| a < b);
            let axis = l.lo.iter().all(|&a| a == 0.0);
            let positive = l.lo.iter().all(|&a| a > 0.0);
            if open && (axis || positive) {
                let inner = if axis { Inner::Axis } else { Inner::Radii(&l.lo) };
                return assemble(topo, frame, &Intervals { inner, outer: &l.hi }, colors, opts);
            }
        }
        general_assembly(topo, frame, &self.layers, colors)
    }
}

/// Vertex identities of the general assembly: per sample and sheet (`2k` = lo of layer `k`,
/// `2k + 1` = its hi), an id shared by equal consecutive radii and, at radius 0, by the row's
/// axis point.
struct Keys {
    sheets: usize,
    /// Per vertex: an axis point (radius 0), shared by every sample of its row.
    is_axis: Vec<bool>,
    /// Per vertex: its sample, or the row of an axis point.
    sample: Vec<u32>,
    ids: Vec<u32>,
    positions: Vec<[f64; 3]>,
    colors: Option<Vec<[u8; 3]>>,
}

impl Keys {
    #[inline]
    fn id(&self, v: u32, sheet: usize) -> u32 {
        self.ids[v as usize * self.sheets + sheet]
    }
}

fn keys(grid: &GridSpec, frame: &CylFrame, layers: &[Layer], colors: Option<&[[u8; 3]]>) -> Keys {
    let (rows, cols) = (grid.rows(), grid.cols());
    let sheets = 2 * layers.len();
    let n = rows * cols;
    let mut ids = vec![0u32; n * sheets];
    let mut positions = Vec::with_capacity(n * 2);
    let mut out_colors = colors.map(|_| Vec::with_capacity(n * 2));
    let mut axis = vec![u32::MAX; rows];
    let mut sample = Vec::with_capacity(n * 2);
    for v in 0..n {
        let (i, j) = (v / cols, v % cols);
        let mut prev = f64::NAN;
        let mut prev_id = 0u32;
        for s in 0..sheets {
            let l = &layers[s / 2];
            let x = if s % 2 == 0 { l.lo[v] } else { l.hi[v] };
            let id = if x == prev {
                prev_id
            } else if x == 0.0 {
                if axis[i] == u32::MAX {
                    axis[i] = positions.len() as u32;
                    positions.push(frame.axis_point(i));
                    sample.push(i as u32);
                    if let (Some(oc), Some(c)) = (out_colors.as_mut(), colors) {
                        oc.push(super::mean_color(&c[i * cols..(i + 1) * cols]));
                    }
                }
                axis[i]
            } else {
                positions.push(frame.point(i, j, x));
                sample.push(v as u32);
                if let (Some(oc), Some(c)) = (out_colors.as_mut(), colors) {
                    oc.push(c[v]);
                }
                (positions.len() - 1) as u32
            };
            ids[v * sheets + s] = id;
            prev = x;
            prev_id = id;
        }
    }
    let mut is_axis = vec![false; positions.len()];
    for &a in axis.iter().filter(|&&a| a != u32::MAX) {
        is_axis[a as usize] = true;
    }
    Keys { sheets, is_axis, sample, ids, positions, colors: out_colors }
}

fn general_assembly(topo: &Topology, frame: &CylFrame, layers: &[Layer], colors: Option<&[[u8; 3]]>) -> Result<PolyMesh, AssemblyError> {
    let g = topo.grid();
    // Faces of the hexagon family span three rows: where one dips to the axis at its top
    // and bottom corners, its diagonal runs along the axis through the middle row's axis
    // point, which other faces use. Not resolved either.
    if topo.kind().is_hex_family() {
        let l = &layers[0];
        if l.lo.contains(&0.0) && l.lo.iter().any(|&x| x > 0.0) {
            let v = l.lo.iter().position(|&x| x == 0.0).unwrap_or(0);
            return Err(AssemblyError::AxisContact { i: v / g.cols(), j: v % g.cols() });
        }
    }
    // Every ray starts at its row's axis point, so an interval that closes there lies on
    // every ray at once. With other layers around, their sheets meet it along rays
    // ([`insert_ray_points`] joins them there), and can still leave flat fins in a column
    // half-plane (coplanar faces of opposite sides with different diagonals, which overlap
    // without cancelling): such a result is checked, and refused if it is not a solid.
    let axis_closing = if layers.len() > 1 { (0..g.samples()).find(|&v| layers[0].hi[v] == 0.0) } else { None };
    if let Some(v) = axis_closing {
        let refused = AssemblyError::AxisContact { i: v / g.cols(), j: v % g.cols() };
        let mesh = general_faces(topo, frame, layers, colors).map_err(|_| refused.clone())?;
        return if super::validity::analyze(&mesh).is_solid() { Ok(mesh) } else { Err(refused) };
    }
    general_faces(topo, frame, layers, colors)
}

/// The general assembly's boundary (see [`general_assembly`]).
fn general_faces(topo: &Topology, frame: &CylFrame, layers: &[Layer], colors: Option<&[[u8; 3]]>) -> Result<PolyMesh, AssemblyError> {
    let g = topo.grid();
    let keys = keys(g, frame, layers, colors);
    let nl = layers.len();
    let mut faces = PolyList::with_capacity(topo.face_count() * 2, 4);
    let mut tags: Vec<FaceTag> = Vec::with_capacity(topo.face_count() * 2);
    let mut buf: Vec<u32> = Vec::with_capacity(8);
    let mut material = vec![false; nl];
    let is_axis = &keys.is_axis;
    // A polygon whose corners meet at an axis point (two samples of a row at radius 0) is
    // pinched there: it is written as the loops on either side, and loops on the axis alone
    // (no area) go.
    let push = |buf: &mut Vec<u32>, tag: FaceTag, faces: &mut PolyList, tags: &mut Vec<FaceTag>| {
        super::dedup_cyclic(buf);
        let mut stack = vec![std::mem::take(buf)];
        while let Some(mut f) = stack.pop() {
            let repeat = (0..f.len()).find_map(|a| (a + 1..f.len()).find(|&b| f[b] == f[a]).map(|b| (a, b)));
            if let Some((a, b)) = repeat {
                let inner: Vec<u32> = f[a..b].to_vec();
                f.drain(a..b);
                stack.push(inner);
                stack.push(f);
                continue;
            }
            if distinct_at_least_3(&f) && !f.iter().all(|&v| is_axis[v as usize]) {
                faces.push(&f);
                tags.push(tag);
            }
        }
    };
    let mut cell: Vec<(Vec<u32>, FaceTag)> = Vec::new();
    let mut tris: Vec<([u32; 3], bool)> = Vec::new();
    topo.for_each_face(|f, centre| {
        for (k, m) in material.iter_mut().enumerate() {
            *m = f.iter().any(|&v| keys.id(v, 2 * k) != keys.id(v, 2 * k + 1));
        }
        let same = |v_sheet_a: usize, v_sheet_b: usize| f.iter().all(|&v| keys.id(v, v_sheet_a) == keys.id(v, v_sheet_b));
        cell.clear();
        for k in 0..nl {
            if !material[k] {
                continue;
            }
            let above = (k + 1..nl).find(|&q| material[q]);
            if !above.is_some_and(|q| same(2 * k + 1, 2 * q)) {
                let face: Vec<u32> = f.iter().map(|&v| keys.id(v, 2 * k + 1)).collect();
                cell.push((face, centre.map_or(FaceTag::Sheet, |c| FaceTag::Centred(keys.id(c, 2 * k + 1)))));
            }
            let below = (0..k).rev().find(|&q| material[q]);
            if !below.is_some_and(|q| same(2 * q + 1, 2 * k)) {
                // Reversed, keeping the first vertex: the same fan diagonals as the top.
                let mut face = vec![keys.id(f[0], 2 * k)];
                face.extend(f[1..].iter().rev().map(|&v| keys.id(v, 2 * k)));
                cell.push((face, centre.map_or(FaceTag::Sheet, |c| FaceTag::Centred(keys.id(c, 2 * k)))));
            }
        }
        // Where two sheets share a corner of this cell (an interval closing, or two layers
        // touching), their fans can hold the same triangle twice, once each way (a wedge that
        // is flat over part of the cell): such cells are written as fan triangles (the
        // polygons' own volume convention) with those pairs removed.
        // (A hexagon's centre counts: its triangulated fans would share it.)
        let shared = f.iter().chain(centre.as_ref()).any(|&v| (0..keys.sheets - 1).any(|s| keys.id(v, s) == keys.id(v, s + 1)));
        if !shared {
            for (face, tag) in cell.drain(..) {
                buf.clear();
                buf.extend_from_slice(&face);
                push(&mut buf, tag, &mut faces, &mut tags);
            }
            return;
        }
        tris.clear();
        for (face, _) in &cell {
            buf.clear();
            buf.extend_from_slice(face);
            super::dedup_cyclic(&mut buf);
            for j in 1..buf.len().saturating_sub(1) {
                let t = [buf[0], buf[j], buf[j + 1]];
                if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] && !t.iter().all(|&v| keys.is_axis[v as usize]) {
                    tris.push((t, true));
                }
            }
        }
        let canon = |t: [u32; 3]| -> [u32; 3] {
            let m = (0..3).min_by_key(|&x| t[x]).unwrap_or(0);
            [t[m], t[(m + 1) % 3], t[(m + 2) % 3]]
        };
        for x in 0..tris.len() {
            if !tris[x].1 {
                continue;
            }
            let [a, b, c] = canon(tris[x].0);
            if let Some(y) = (x + 1..tris.len()).find(|&y| tris[y].1 && canon(tris[y].0) == [a, c, b]) {
                tris[x].1 = false;
                tris[y].1 = false;
            }
        }
        for &(t, keep) in &tris {
            if keep {
                faces.push(&t);
                tags.push(FaceTag::Sheet);
            }
        }
    });
    for e in topo.boundary() {
        let tag = match e.line {
            BoundaryLine::Row(_) => FaceTag::Cap,
            BoundaryLine::Col(_) if g.sampling() == Sampling::Sequential => FaceTag::Wall,
            BoundaryLine::Col(_) => FaceTag::Sheet,
        };
        let (a, b) = (e.from.0, e.to.0);
        for k in 0..nl {
            buf.clear();
            buf.extend([keys.id(b, 2 * k + 1), keys.id(a, 2 * k + 1), keys.id(a, 2 * k), keys.id(b, 2 * k)]);
            push(&mut buf, tag, &mut faces, &mut tags);
        }
    }
    let (faces, tags) = cancel_axis_pairs(faces, tags, &keys.is_axis);
    let (faces, tags) = insert_ray_points(faces, tags, &keys, g.cols() as u32);
    // The cuts can leave the same triangle taken both ways (a flat fin of two faces whose
    // polygons differed before): those cancel too.
    let (faces, tags) = cancel_axis_pairs(faces, tags, &keys.is_axis);
    let mut mesh = PolyMesh { positions: keys.positions, colors: keys.colors, faces, tags };
    split_nonmanifold(&mut mesh)?;
    mesh.compact(true);
    Ok(mesh)
}

/// Removes pairs of faces that are the same polygon taken both ways. Samples of a row at
/// radius 0 share the row's axis point, so faces of different cells can coincide there (an
/// inner sheet that dips to the axis on both sides of one column makes a void fin of zero
/// width): the two sides of such a fin are one solid.
fn cancel_axis_pairs(faces: PolyList, tags: Vec<FaceTag>, is_axis: &[bool]) -> (PolyList, Vec<FaceTag>) {
    use std::collections::HashMap;
    let canon = |f: &[u32]| -> Vec<u32> {
        let m = (0..f.len()).min_by_key(|&x| f[x]).unwrap_or(0);
        (0..f.len()).map(|k| f[(m + k) % f.len()]).collect()
    };
    let mut seen: HashMap<Vec<u32>, Vec<(usize, bool)>> = HashMap::new();
    for (k, f) in faces.iter().enumerate() {
        if !f.iter().any(|&v| is_axis[v as usize]) {
            continue;
        }
        let fwd = canon(f);
        let rev: Vec<u32> = canon(&f.iter().rev().copied().collect::<Vec<_>>());
        let (key, sign) = if fwd <= rev { (fwd, true) } else { (rev, false) };
        seen.entry(key).or_default().push((k, sign));
    }
    let mut drop = vec![false; faces.len()];
    for list in seen.values() {
        let (mut pos, mut neg): (Vec<usize>, Vec<usize>) = (Vec::new(), Vec::new());
        for &(k, s) in list {
            if s { pos.push(k) } else { neg.push(k) }
        }
        for (a, b) in pos.iter().zip(&neg) {
            drop[*a] = true;
            drop[*b] = true;
        }
    }
    if !drop.iter().any(|&d| d) {
        return (faces, tags);
    }
    let mut out = PolyList::with_capacity(faces.len(), 4);
    let mut out_tags = Vec::with_capacity(tags.len());
    for (k, f) in faces.iter().enumerate() {
        if !drop[k] {
            out.push(f);
            out_tags.push(tags[k]);
        }
    }
    (out, out_tags)
}

/// An edge from a row's axis point to a vertex of that row runs along the vertex's ray, so
/// it passes through the sample's vertices of smaller radius (other sheets' corners). Where a
/// sheet closes on the axis beside another that does not, a face of one then has its corner
/// inside an edge of the other (they touch along the ray with no vertex shared). Every such
/// edge gets those vertices inserted: the face is written as its own fan (its volume
/// convention) with the triangle on that edge cut there, the same surface, so the sheets then
/// share the segment and the pinch split separates them. A fan triangle lying on one ray (no
/// area: a wall `(axis, lo, hi)` where a layer closes on the axis at one end of a cap edge, or
/// a cap whose corner lies on the straight edge between two others, which its fan would cut
/// off as a sliver) goes; the faces beside it carry its edges.
fn insert_ray_points(faces: PolyList, tags: Vec<FaceTag>, keys: &Keys, cols: u32) -> (PolyList, Vec<FaceTag>) {
    // The vertices strictly inside the segment axis–w (radius order, outward), if w is a
    // sample vertex in the axis point's row.
    let inside = |axis: u32, w: u32, out: &mut Vec<u32>| {
        out.clear();
        if keys.is_axis[w as usize] {
            return;
        }
        let v = keys.sample[w as usize];
        if v / cols != keys.sample[axis as usize] {
            return;
        }
        for s in 0..keys.sheets {
            let id = keys.id(v, s);
            if id == w {
                break;
            }
            if !keys.is_axis[id as usize] && out.last() != Some(&id) {
                out.push(id);
            }
        }
    };
    // The points to insert into the directed edge (a, b), in order from a to b.
    let mut pts = Vec::new();
    let between = |a: u32, b: u32, pts: &mut Vec<u32>| -> bool {
        match (keys.is_axis[a as usize], keys.is_axis[b as usize]) {
            (true, false) => inside(a, b, pts),
            (false, true) => {
                inside(b, a, pts);
                pts.reverse();
            }
            _ => pts.clear(),
        }
        !pts.is_empty()
    };
    // Corners all on one ray: vertices of one sample, and axis points of its row.
    let on_one_ray = |t: &[u32; 3]| {
        let mut sample = None;
        let mut rows = [u32::MAX; 3];
        for (k, &v) in t.iter().enumerate() {
            if keys.is_axis[v as usize] {
                rows[k] = keys.sample[v as usize];
            } else {
                match sample {
                    None => sample = Some(keys.sample[v as usize]),
                    Some(s) if s != keys.sample[v as usize] => return false,
                    _ => {}
                }
            }
        }
        match sample {
            Some(s) => rows.iter().all(|&r| r == u32::MAX || r == s / cols),
            None => true,
        }
    };
    // A face needs it where an edge holds such vertices, or where its own fan has a triangle
    // on one ray (a planar cap whose corner lies on the straight edge between two others).
    let needs: Vec<bool> = faces
        .iter()
        .map(|f| {
            let n = f.len();
            (0..n).any(|c| between(f[c], f[(c + 1) % n], &mut pts)) || (n > 3 && f.iter().any(|&v| keys.is_axis[v as usize]) && (1..n - 1).any(|j| on_one_ray(&[f[0], f[j], f[j + 1]])))
        })
        .collect();
    if !needs.contains(&true) {
        return (faces, tags);
    }
    let mut out = PolyList::with_capacity(faces.len(), 4);
    let mut out_tags = Vec::with_capacity(tags.len());
    for (k, f) in faces.iter().enumerate() {
        if !needs[k] {
            out.push(f);
            out_tags.push(tags[k]);
            continue;
        }
        // Its fan, each triangle cut at the points inside its edges along rays, recursively
        // (a triangle with two such edges is cut at one, then its piece at the other); a
        // triangle lying on one ray (a straight angle of a planar cap or wall) has no area and
        // goes, its edges being those of the cut piece beside it.
        let mut stack: Vec<[u32; 3]> = (1..f.len() - 1).map(|j| [f[0], f[j], f[j + 1]]).rev().collect();
        while let Some(t) = stack.pop() {
            if on_one_ray(&t) {
                continue;
            }
            match (0..3).find(|&e| between(t[e], t[(e + 1) % 3], &mut pts)) {
                Some(e) => {
                    let (a, b, c) = (t[e], t[(e + 1) % 3], t[(e + 2) % 3]);
                    let mut prev = a;
                    let mut pieces = Vec::with_capacity(pts.len() + 1);
                    for &m in pts.iter().chain(std::iter::once(&b)) {
                        pieces.push([prev, m, c]);
                        prev = m;
                    }
                    stack.extend(pieces.into_iter().rev());
                }
                None => {
                    out.push(&t);
                    out_tags.push(FaceTag::Sheet);
                }
            }
        }
    }
    (out, out_tags)
}

fn distinct_at_least_3(f: &[u32]) -> bool {
    if f.len() < 3 {
        return false;
    }
    let a = f[0];
    let Some(&b) = f.iter().find(|&&x| x != a) else { return false };
    f.iter().any(|&x| x != a && x != b)
}

/// Makes a closed, oriented polygon mesh edge- and vertex-manifold by giving separate copies
/// of a vertex to the separate sheets that meet there.
///
/// Around an edge used by more than two faces the faces are sorted by angle about the edge;
/// consecutive faces alternate in direction, and each face is paired with its neighbour on
/// its material side (the regions meeting along the edge become separate sheets). Where that
/// still leaves the two pairs on the same copies of both ends (the material is connected
/// around both ends: a sheet that touches itself along the edge), the edge is paired the other
/// way, across the touching voids. Then every vertex gets one copy per fan of corners joined
/// through paired edges.
fn split_nonmanifold(mesh: &mut PolyMesh) -> Result<(), AssemblyError> {
    let nf = mesh.faces.len();
    let mut corner_base = Vec::with_capacity(nf + 1);
    let mut total = 0u32;
    for f in mesh.faces.iter() {
        corner_base.push(total);
        total += f.len() as u32;
    }
    corner_base.push(total);
    // Half-edges keyed by their undirected edge.
    let mut half: Vec<(u64, u32, u32)> = Vec::with_capacity(total as usize);
    for (fi, f) in mesh.faces.iter().enumerate() {
        for c in 0..f.len() {
            let (u, w) = (f[c], f[(c + 1) % f.len()]);
            half.push((((u.min(w) as u64) << 32) | u.max(w) as u64, fi as u32, c as u32));
        }
    }
    half.sort_unstable();
    let groups: Vec<(usize, usize)> = {
        let mut g = Vec::new();
        let mut s = 0;
        while s < half.len() {
            let mut e = s + 1;
            while e < half.len() && half[e].0 == half[s].0 {
                e += 1;
            }
            g.push((s, e));
            s = e;
        }
        g
    };
    // Groups of more than two faces, each with its faces in angular order: (face, corner,
    // whether the face runs the edge from its lower to its higher vertex id).
    type Around = Vec<(u32, u32, bool)>;
    let mut multi: Vec<Around> = Vec::new();
    for &(s, e) in &groups {
        if e - s <= 2 {
            continue;
        }
        let key = half[s].0;
        let (u, w) = ((key >> 32) as u32, key as u32);
        let (pu, pw) = (mesh.positions[u as usize], mesh.positions[w as usize]);
        let d = sub(pw, pu);
        let dl = norm(d);
        let e1 = perpendicular(d);
        let e2 = cross(d, e1);
        let mut around = Vec::with_capacity(e - s);
        for &(_, fi, c) in &half[s..e] {
            let f = mesh.faces.get(fi as usize);
            let forward = f[c as usize] == u;
            // The first corner after the edge that is off the edge's line.
            let mut angle = None;
            for step in 2..f.len() + 2 {
                let p = sub(mesh.positions[f[(c as usize + step) % f.len()] as usize], pu);
                let along = dot(p, d) / (dl * dl);
                let q = sub(p, [d[0] * along, d[1] * along, d[2] * along]);
                if norm(q) > 1e-12 * (dl + norm(p)) {
                    angle = Some(dot(q, e2).atan2(dot(q, e1) * dl));
                    break;
                }
            }
            let Some(a) = angle else {
                return Err(AssemblyError::Internal { what: "a face on a non-manifold edge lies along it", face: fi as usize });
            };
            around.push((a, fi, c, forward));
        }
        around.sort_by(|x, y| x.0.total_cmp(&y.0));
        multi.push(around.into_iter().map(|(_, f, c, fw)| (f, c, fw)).collect());
    }
    // Per multi group, the ways to pair its faces into sheets that do not cross (each pair a
    // backward and a forward face): across the material first, across the voids second.
    let mut options: Vec<Vec<Vec<(usize, usize)>>> = Vec::with_capacity(multi.len());
    for around in &multi {
        let dirs: Vec<bool> = around.iter().map(|a| a.2).collect();
        if dirs.iter().filter(|&&d| d).count() * 2 != dirs.len() {
            return Err(AssemblyError::Internal { what: "the faces around a non-manifold edge do not alternate in direction", face: around[0].0 as usize });
        }
        let mut all = Vec::new();
        let idx: Vec<usize> = (0..dirs.len()).collect();
        matchings(&idx, &dirs, &mut Vec::new(), &mut all);
        let k = dirs.len();
        let material: Vec<(usize, usize)> = (0..k).filter(|&x| !dirs[x]).map(|x| (x, (x + 1) % k)).collect();
        let void: Vec<(usize, usize)> = (0..k).filter(|&x| !dirs[x]).map(|x| (x, (x + k - 1) % k)).collect();
        let norm_m = |m: &[(usize, usize)]| {
            let mut v: Vec<(usize, usize)> = m.to_vec();
            v.sort_unstable();
            v
        };
        let valid = |m: &[(usize, usize)]| m.iter().all(|&(a, b)| !dirs[a] && dirs[b]);
        let mut ordered: Vec<Vec<(usize, usize)>> = Vec::new();
        for m in [material, void] {
            if valid(&m) {
                ordered.push(norm_m(&m));
            }
        }
        for m in all {
            let m = norm_m(&m);
            if !ordered.contains(&m) {
                ordered.push(m);
            }
        }
        if ordered.is_empty() {
            return Err(AssemblyError::Internal { what: "the faces around a non-manifold edge cannot be paired", face: around[0].0 as usize });
        }
        options.push(ordered);
    }
    let corner = |fi: u32, c: u32| -> u32 {
        let len = corner_base[fi as usize + 1] - corner_base[fi as usize];
        corner_base[fi as usize] + c % len
    };
    let mut sel = vec![0usize; multi.len()];
    let rounds = 24;
    let mut round = 0;
    let mut dsu = loop {
        let mut dsu = Dsu::new(total as usize);
        let join = |dsu: &mut Dsu, a: (u32, u32, bool), b: (u32, u32, bool)| {
            // a and b use the edge in opposite directions; join their corners at both ends.
            dsu.union(corner(a.0, a.1), corner(b.0, b.1 + 1));
            dsu.union(corner(a.0, a.1 + 1), corner(b.0, b.1));
        };
        for &(s, e) in &groups {
            if e - s == 2 {
                let (a, b) = (half[s], half[s + 1]);
                join(&mut dsu, (a.1, a.2, true), (b.1, b.2, true));
            }
        }
        for (m, around) in multi.iter().enumerate() {
            for &(x, y) in &options[m][sel[m]] {
                join(&mut dsu, around[x], around[y]);
            }
        }
        // An edge is resolved when its pairs differ in the copy of one of its ends; an
        // unresolved one tries its next pairing in the next round.
        let mut changed = false;
        for (m, around) in multi.iter().enumerate() {
            let mut seen: Vec<(u32, u32)> = Vec::new();
            for &(x, _) in &options[m][sel[m]] {
                let a = around[x];
                let ends = (dsu.find(corner(a.0, a.1)), dsu.find(corner(a.0, a.1 + 1)));
                if seen.contains(&ends) {
                    sel[m] = (sel[m] + 1) % options[m].len();
                    changed = true;
                    break;
                }
                seen.push(ends);
            }
        }
        round += 1;
        if !changed || round == rounds {
            break dsu;
        }
    };
    // A new vertex per corner class.
    let mut class_vertex: std::collections::HashMap<u32, u32> = std::collections::HashMap::new();
    let mut positions = Vec::with_capacity(mesh.positions.len());
    let mut colors = mesh.colors.as_ref().map(|_| Vec::with_capacity(mesh.positions.len()));
    let mut first_copy = vec![u32::MAX; mesh.positions.len()];
    let mut new_faces = PolyList::with_capacity(nf, 4);
    let mut buf = Vec::new();
    for (fi, f) in mesh.faces.iter().enumerate() {
        buf.clear();
        for (c, &v) in f.iter().enumerate() {
            let root = dsu.find(corner_base[fi] + c as u32);
            let id = *class_vertex.entry(root).or_insert_with(|| {
                positions.push(mesh.positions[v as usize]);
                if let (Some(nc), Some(oc)) = (colors.as_mut(), mesh.colors.as_ref()) {
                    nc.push(oc[v as usize]);
                }
                (positions.len() - 1) as u32
            });
            if first_copy[v as usize] == u32::MAX {
                first_copy[v as usize] = id;
            }
            buf.push(id);
        }
        new_faces.push(&buf);
    }
    // Centres of centred faces are not corners: each keeps one copy.
    for t in mesh.tags.iter_mut() {
        if let FaceTag::Centred(c) = *t {
            if first_copy[c as usize] == u32::MAX {
                positions.push(mesh.positions[c as usize]);
                if let (Some(nc), Some(oc)) = (colors.as_mut(), mesh.colors.as_ref()) {
                    nc.push(oc[c as usize]);
                }
                first_copy[c as usize] = (positions.len() - 1) as u32;
            }
            *t = FaceTag::Centred(first_copy[c as usize]);
        }
    }
    mesh.positions = positions;
    mesh.colors = colors;
    mesh.faces = new_faces;
    Ok(())
}

/// Every non-crossing pairing of the points `idx` (in cyclic order) that pairs a backward
/// point (`dirs` false) with a forward one.
fn matchings(idx: &[usize], dirs: &[bool], cur: &mut Vec<(usize, usize)>, out: &mut Vec<Vec<(usize, usize)>>) {
    if out.len() >= 64 {
        return;
    }
    let Some((&first, rest)) = idx.split_first() else {
        out.push(cur.clone());
        return;
    };
    for k in (0..rest.len()).step_by(2) {
        let other = rest[k];
        if dirs[first] == dirs[other] {
            continue;
        }
        let (b, f) = if dirs[first] { (other, first) } else { (first, other) };
        cur.push((b, f));
        // Points inside the pair must pair among themselves, then those outside.
        let inside = &rest[..k];
        let outside = &rest[k + 1..];
        let mut inner_sets = Vec::new();
        matchings(inside, dirs, &mut Vec::new(), &mut inner_sets);
        for inner in inner_sets {
            let mark = cur.len();
            cur.extend(inner);
            matchings(outside, dirs, cur, out);
            cur.truncate(mark);
        }
        cur.pop();
    }
}

/// A unit vector perpendicular to `d` (which is not zero).
fn perpendicular(d: [f64; 3]) -> [f64; 3] {
    let a = if d[0].abs() <= d[1].abs() && d[0].abs() <= d[2].abs() {
        [1.0, 0.0, 0.0]
    } else if d[1].abs() <= d[2].abs() {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let p = cross(d, a);
    let l = norm(p);
    [p[0] / l, p[1] / l, p[2] / l]
}
