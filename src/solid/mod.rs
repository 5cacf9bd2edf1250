//! Solid assembly: the boundary of the union of a grid's volume elements, and its validity.
//!
//! Every cell is the set of points whose radius lies in a per-sample interval
//! `[inner, outer]` over the cell: object mode is `[axis, r]` (a pentahedron, the wedge to the
//! axis), scene mode is `[r, R]` (a hexahedron between the measured surface and the cut-off
//! cylinder). Faces shared by two cells cancel, so the boundary is the outer sheet, the inner
//! sheet reversed (absent when the inner side is the axis), and closing faces stitched along
//! the sheet's boundary: caps in the first and last row planes and, on a sector, side walls in
//! the first and last column half-planes. Because every closing face is generated from a
//! boundary half-edge of the sheet, the result is closed and consistently oriented for any
//! face listing whose boundary runs along the grid's border.
//!
//! Later stages (Booleans, restoration parts, shells) are other intervals on the same grid.

pub mod bem;
pub mod elements;
pub mod general;
pub mod interval;
pub mod stream;
pub mod validity;

pub use interval::{IntervalError, IntervalSolid, Layer};

use crate::geometry::CylFrame;
use crate::grid::Sampling;
use crate::mesh::{FaceTag, PolyList, PolyMesh};
use crate::topology::{BoundaryEdge, BoundaryLine, Topology};
use serde::{Deserialize, Serialize};

/// Where the scanner sat (a fact of the acquisition, so it lives with the scan data).
pub use crate::scan::Mode;

/// How row-plane caps and column-plane walls are faceted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CapStyle {
    /// One planar polygon per cap or wall where it is a simple polygon (a full-turn object cap
    /// is a single n-gon; a full-turn scene cap, an annulus, stays one quad per column).
    /// Best for STEP and for tools that read n-gons faithfully; on request only, because
    /// common readers mishandle them (trimesh fans a concave cap from its first vertex and
    /// cannot read a binary PLY whose faces mix sizes; FreeCAD drops OBJ faces with > 4 sides).
    Polygon,
    /// One face per boundary edge: fans of triangles to the axis point, one quad per band.
    /// The default: every common reader loads it correctly (STL, BEM, slicers included).
    #[default]
    Fan,
}

/// Options of the assembly.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SolidOptions {
    /// Cap and wall faceting. Default [`CapStyle::Fan`].
    pub cap: CapStyle,
}

/// The inner side of the per-sample intervals.
#[derive(Clone, Copy, Debug)]
pub enum Inner<'a> {
    /// The turntable axis (object mode): every inner corner collapses to the row's axis point.
    Axis,
    /// Row-major inner radii, one per sample.
    Radii(&'a [f64]),
}

/// Per-sample radial intervals `[inner, outer]` of a solid on a grid.
#[derive(Clone, Copy, Debug)]
pub struct Intervals<'a> {
    /// Inner side.
    pub inner: Inner<'a>,
    /// Row-major outer radii.
    pub outer: &'a [f64],
}

/// Errors of the assembly. They mean the caller built inconsistent intervals (the pipeline
/// validates user input before this stage), so they are internal errors.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AssemblyError {
    /// An interval array does not match the grid.
    #[error("internal error: {what} has {len} values for a grid of {samples} samples")]
    Shape {
        /// Which array.
        what: &'static str,
        /// Its length.
        len: usize,
        /// Grid samples.
        samples: usize,
    },
    /// An interval is empty, reversed or not finite.
    #[error("internal error: sample (row {i}, column {j}) has an empty radial interval [{inner}, {outer}]")]
    EmptyInterval {
        /// Row.
        i: usize,
        /// Column.
        j: usize,
        /// Inner radius (0 for the axis).
        inner: f64,
        /// Outer radius.
        outer: f64,
    },
    /// A solid that meets the axis at some samples in a way this assembly does not resolve:
    /// several layers with the lowest one closing on the axis (an object minus a shell that
    /// reaches the axis, united with more) whose boundary, assembled, is not a solid (flat
    /// fins in a column half-plane that overlap without cancelling), or a hexagon-family listing
    /// whose inner sheet reaches the axis at some samples only. Not supported.
    #[error("the solid meets the axis at sample (row {i}, column {j}) in a way orgmesh cannot bound yet (several layers closing on the axis, or a hexagon-family mesh whose inner side reaches the axis in places): keep shells thinner than the smallest radius, or use quad or tri meshing")]
    AxisContact {
        /// Row.
        i: usize,
        /// Column.
        j: usize,
    },
    /// The boundary of an interval solid could not be made manifold (a bug: please report it
    /// with the input).
    #[error("internal error: {what} (face {face})")]
    Internal {
        /// What went wrong.
        what: &'static str,
        /// The face concerned.
        face: usize,
    },
}

/// Vertex numbering of an assembled solid before unused axis points are dropped: the measured
/// sheet always holds ids `0..samples` (vertex `k` is sample `k`), the other side follows.
#[derive(Clone, Copy, Debug)]
struct Layout {
    cols: u32,
    outer_base: u32,
    inner_base: u32,
    axis: bool,
}

impl Layout {
    #[inline]
    fn outer(&self, v: u32) -> u32 {
        self.outer_base + v
    }
    #[inline]
    fn inner(&self, v: u32) -> u32 {
        if self.axis {
            self.inner_base + v / self.cols
        } else {
            self.inner_base + v
        }
    }
}

/// Assembles the closed, outward-oriented boundary of the union of a grid's cells.
///
/// `colors`, if given, colours each sample's vertices; axis points get their row's mean.
pub fn assemble(
    topo: &Topology,
    frame: &CylFrame,
    iv: &Intervals<'_>,
    colors: Option<&[[u8; 3]]>,
    opts: &SolidOptions,
) -> Result<PolyMesh, AssemblyError> {
    let g = topo.grid();
    let n = g.samples();
    let (rows, cols) = (g.rows(), g.cols());
    check_intervals(iv, n, cols)?;
    let axis = matches!(iv.inner, Inner::Axis);
    let layout = if axis {
        Layout { cols: cols as u32, outer_base: 0, inner_base: n as u32, axis }
    } else {
        Layout { cols: cols as u32, outer_base: n as u32, inner_base: 0, axis }
    };

    // Positions: measured sheet first, then the other side.
    let mut positions = Vec::with_capacity(if axis { n + rows } else { 2 * n });
    match iv.inner {
        Inner::Axis => {
            positions.extend(frame.points(iv.outer));
            positions.extend((0..rows).map(|i| frame.axis_point(i)));
        }
        Inner::Radii(inner) => {
            positions.extend(frame.points(inner));
            positions.extend(frame.points(iv.outer));
        }
    }
    let colors = colors.map(|c| {
        let mut out = Vec::with_capacity(positions.len());
        out.extend_from_slice(c);
        if axis {
            out.extend((0..rows).map(|i| mean_color(&c[i * cols..(i + 1) * cols])));
        } else {
            out.extend_from_slice(c);
        }
        out
    });

    let boundary = topo.boundary();
    let mut faces = PolyList::with_capacity(topo.face_count() * if axis { 1 } else { 2 } + boundary.len(), 4);
    let mut tags = Vec::with_capacity(faces.len());
    let mut buf: Vec<u32> = Vec::with_capacity(8);

    topo.for_each_face(|f, centre| {
        buf.clear();
        buf.extend(f.iter().map(|&v| layout.outer(v)));
        faces.push(&buf);
        tags.push(centre.map_or(FaceTag::Sheet, |c| FaceTag::Centred(layout.outer(c))));
    });
    if !axis {
        // The inner sheet faces inward: reverse each face, keeping its first vertex so that a
        // quad's fan diagonal (and hence the volume convention) is the same on both sheets.
        topo.for_each_face(|f, centre| {
            buf.clear();
            buf.push(layout.inner(f[0]));
            buf.extend(f[1..].iter().rev().map(|&v| layout.inner(v)));
            faces.push(&buf);
            tags.push(centre.map_or(FaceTag::Sheet, |c| FaceTag::Centred(layout.inner(c))));
        });
    }
    for (line, group) in group_by_line(&boundary) {
        // Rows lie at one height, so caps are planar; a sector's end columns lie in one
        // half-plane only when every row samples the same angles.
        let planar = match line {
            BoundaryLine::Row(_) => true,
            BoundaryLine::Col(_) => g.sampling() == Sampling::Sequential,
        };
        let tag = match line {
            BoundaryLine::Row(_) => FaceTag::Cap,
            BoundaryLine::Col(_) if planar => FaceTag::Wall,
            BoundaryLine::Col(_) => FaceTag::Sheet,
        };
        let path = chain(&group);
        let merged = opts.cap == CapStyle::Polygon && planar && (!path.closed || axis);
        if merged {
            buf.clear();
            // Outer side against the sheet direction, then the inner side along it.
            buf.extend(path.edges.iter().rev().map(|e| layout.outer(e.to.0)));
            if !path.closed {
                let a1 = path.edges[0].from.0;
                buf.push(layout.outer(a1));
                buf.push(layout.inner(a1));
                buf.extend(path.edges.iter().map(|e| layout.inner(e.to.0)));
            }
            dedup_cyclic(&mut buf);
            faces.push(&buf);
            tags.push(tag);
        } else {
            for e in &path.edges {
                let (a, b) = (e.from.0, e.to.0);
                buf.clear();
                buf.extend([layout.outer(b), layout.outer(a), layout.inner(a), layout.inner(b)]);
                dedup_cyclic(&mut buf);
                faces.push(&buf);
                tags.push(tag);
            }
        }
    }
    let mut mesh = PolyMesh { positions, colors, faces, tags };
    // Axis points that no face uses go; hexagon centres stay for triangulation.
    mesh.compact(true);
    Ok(mesh)
}

fn check_intervals(iv: &Intervals<'_>, n: usize, cols: usize) -> Result<(), AssemblyError> {
    if iv.outer.len() != n {
        return Err(AssemblyError::Shape { what: "outer radii", len: iv.outer.len(), samples: n });
    }
    if let Inner::Radii(inner) = iv.inner {
        if inner.len() != n {
            return Err(AssemblyError::Shape { what: "inner radii", len: inner.len(), samples: n });
        }
    }
    for k in 0..n {
        let outer = iv.outer[k];
        let inner = match iv.inner {
            Inner::Axis => 0.0,
            Inner::Radii(r) => r[k],
        };
        let ok = inner.is_finite() && outer.is_finite() && inner < outer && (inner > 0.0 || matches!(iv.inner, Inner::Axis));
        if !ok {
            return Err(AssemblyError::EmptyInterval { i: k / cols, j: k % cols, inner, outer });
        }
    }
    Ok(())
}

pub(crate) fn mean_color(c: &[[u8; 3]]) -> [u8; 3] {
    let mut s = [0u64; 3];
    for p in c {
        for k in 0..3 {
            s[k] += p[k] as u64;
        }
    }
    let n = c.len().max(1) as u64;
    s.map(|x| ((x + n / 2) / n) as u8)
}

/// Boundary edges grouped by grid line, in order of first appearance.
fn group_by_line(edges: &[BoundaryEdge]) -> Vec<(BoundaryLine, Vec<BoundaryEdge>)> {
    let mut groups: Vec<(BoundaryLine, Vec<BoundaryEdge>)> = Vec::new();
    for e in edges {
        match groups.iter_mut().find(|(l, _)| *l == e.line) {
            Some((_, g)) => g.push(*e),
            None => groups.push((e.line, vec![*e])),
        }
    }
    groups
}

struct Path {
    edges: Vec<BoundaryEdge>,
    closed: bool,
}

/// Orders the edges of one grid line head to tail. A line's edges form one path or one cycle.
fn chain(group: &[BoundaryEdge]) -> Path {
    use std::collections::HashMap;
    let by_from: HashMap<u32, usize> = group.iter().enumerate().map(|(k, e)| (e.from.0, k)).collect();
    let tos: std::collections::HashSet<u32> = group.iter().map(|e| e.to.0).collect();
    let start = group.iter().position(|e| !tos.contains(&e.from.0));
    let closed = start.is_none();
    let mut k = start.unwrap_or(0);
    let mut edges = Vec::with_capacity(group.len());
    for _ in 0..group.len() {
        edges.push(group[k]);
        match by_from.get(&group[k].to.0) {
            Some(&next) => k = next,
            None => break,
        }
    }
    debug_assert_eq!(edges.len(), group.len(), "a boundary line must be one path or one cycle");
    Path { edges, closed }
}

/// Removes consecutive repeats, including between the last and the first vertex.
fn dedup_cyclic(v: &mut Vec<u32>) {
    v.dedup();
    while v.len() > 1 && v.first() == v.last() {
        v.pop();
    }
}

