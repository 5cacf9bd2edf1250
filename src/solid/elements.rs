//! The volume elements themselves, for FEM: per grid cell one wedge (object mode, the cell's
//! pentahedron to the axis) or hexahedron (scene mode, between the measured sheet and the
//! cut-off cylinder), optionally subdivided radially into `K` layers, with the boundary faces
//! grouped (measured sheet, cut-off, caps, sector walls) for loads and boundary conditions.
//!
//! Element faces are the cells' bilinear patches; their union is the solid that
//! [`super::assemble`] bounds. Node order is the isoparametric one shared by Gmsh (prism,
//! hexahedron), Abaqus/CalculiX (C3D6, C3D8) and VTK ≥ 9.7 (wedge, hexahedron): a wedge's
//! first triangle (0,1,2) is counter-clockwise seen from its second (3,4,5), a hexahedron's
//! base (0,1,2,3) counter-clockwise seen from its top (4..7); every element in this order has
//! positive Jacobian. (VTK ≤ 9.6 reads wedges in the mirrored order; see `io::vtu`.)

use super::{Inner, Intervals};
use crate::geometry::CylFrame;
use crate::grid::{Closure, GridSpec};
use crate::topology::Topology;

/// The kind of one element, with the VTK cell type code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ElementKind {
    /// Pentahedron: two triangles in row planes, three quads (VTK_WEDGE = 13, Gmsh prism 6,
    /// Abaqus C3D6).
    Wedge,
    /// Hexahedron (VTK_HEXAHEDRON = 12, Gmsh 5, Abaqus C3D8).
    Hexahedron,
}

/// Wedge faces, each counter-clockwise seen from outside: bottom, top, then the sides
/// (0,1), (1,2), (2,0). Index `f` is Abaqus face `S{f+1}`.
const WEDGE_FACES: [&[usize]; 5] = [&[0, 2, 1], &[3, 4, 5], &[0, 1, 4, 3], &[1, 2, 5, 4], &[2, 0, 3, 5]];
/// Hexahedron faces, each counter-clockwise seen from outside: bottom, top, then the sides
/// (0,1), (1,2), (2,3), (3,0). Index `f` is Abaqus face `S{f+1}`.
const HEX_FACES: [&[usize]; 6] = [&[0, 3, 2, 1], &[4, 5, 6, 7], &[0, 1, 5, 4], &[1, 2, 6, 5], &[2, 3, 7, 6], &[3, 0, 4, 7]];

impl ElementKind {
    /// VTK cell type id.
    pub fn vtk_type(self) -> u8 {
        match self {
            ElementKind::Wedge => 13,
            ElementKind::Hexahedron => 12,
        }
    }
    /// Nodes per element.
    pub fn nodes(self) -> usize {
        match self {
            ElementKind::Wedge => 6,
            ElementKind::Hexahedron => 8,
        }
    }
    /// The element's faces as local node indices, each counter-clockwise seen from outside
    /// (outward normal). Face `f` is Abaqus' `S{f+1}` for C3D6 / C3D8.
    pub fn faces(self) -> &'static [&'static [usize]] {
        match self {
            ElementKind::Wedge => &WEDGE_FACES,
            ElementKind::Hexahedron => &HEX_FACES,
        }
    }
}

/// Elements of one kind and one radial layer.
#[derive(Clone, Debug, PartialEq)]
pub struct ElementBlock {
    /// Element kind.
    pub kind: ElementKind,
    /// Radial layer, 0 = innermost (next to the axis or the inner sheet).
    pub layer: usize,
    /// Node ids, `kind.nodes()` per element, in the module's (positive) node order.
    pub connectivity: Vec<u32>,
}

impl ElementBlock {
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.connectivity.len() / self.kind.nodes()
    }
    /// True when the block holds no element.
    pub fn is_empty(&self) -> bool {
        self.connectivity.is_empty()
    }
}

/// A named group of boundary faces (a Gmsh physical surface, an Abaqus surface).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SurfaceGroup {
    /// The measured sheet (outer in object mode, inner in scene mode).
    Measured,
    /// The cut-off cylinder (scene mode).
    Cutoff,
    /// The back of a shell (object mode with `--shell`): the inner sheet.
    Back,
    /// The cap in the lower-z row plane.
    Bottom,
    /// The cap in the higher-z row plane.
    Top,
    /// Sector wall at the first column.
    WallStart,
    /// Sector wall at the last column.
    WallEnd,
}

impl SurfaceGroup {
    /// Every group, in code order.
    pub const ALL: [SurfaceGroup; 7] =
        [SurfaceGroup::Measured, SurfaceGroup::Cutoff, SurfaceGroup::Back, SurfaceGroup::Bottom, SurfaceGroup::Top, SurfaceGroup::WallStart, SurfaceGroup::WallEnd];
    /// A stable number per group (its index in [`SurfaceGroup::ALL`]): `.vtu` cell data, and
    /// `code + 1` is the Gmsh physical surface tag.
    pub fn code(self) -> usize {
        SurfaceGroup::ALL.iter().position(|&g| g == self).unwrap_or(0)
    }
    /// The group's name in files (`measured`, `cutoff`, `back`, `bottom`, `top`,
    /// `wall_start`, `wall_end`).
    pub fn name(self) -> &'static str {
        match self {
            SurfaceGroup::Measured => "measured",
            SurfaceGroup::Cutoff => "cutoff",
            SurfaceGroup::Back => "back",
            SurfaceGroup::Bottom => "bottom",
            SurfaceGroup::Top => "top",
            SurfaceGroup::WallStart => "wall_start",
            SurfaceGroup::WallEnd => "wall_end",
        }
    }
}

/// One boundary face: element `element` (global index over all blocks) and its local face
/// `face` (an index into [`ElementKind::faces`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ElementFace {
    /// Global element index.
    pub element: u32,
    /// Local face index.
    pub face: u8,
}

/// The faces of one boundary group.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceSet {
    /// Which group.
    pub group: SurfaceGroup,
    /// Its faces, outward by [`ElementKind::faces`].
    pub faces: Vec<ElementFace>,
}

/// An element mesh: blocks of one kind each (object mode with `K` layers: wedges, then `K-1`
/// hexahedron layers), the nodes they share, and the grouped boundary faces.
#[derive(Clone, Debug, PartialEq)]
pub struct ElementMesh {
    /// Node positions: the samples (`0..samples`, node `k` is sample `k`), then axis points
    /// (object mode) or the other sheet's points, then the intermediate layers' nodes.
    pub positions: Vec<[f64; 3]>,
    /// Element blocks, innermost layer first; global element indices run through them in order.
    pub blocks: Vec<ElementBlock>,
    /// Boundary face groups; together they cover the solid's boundary once.
    pub surfaces: Vec<SurfaceSet>,
}

impl ElementMesh {
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.blocks.iter().map(ElementBlock::len).sum()
    }
    /// True when there is no element.
    pub fn is_empty(&self) -> bool {
        self.blocks.iter().all(ElementBlock::is_empty)
    }
    /// Element `k`'s kind and node ids (global index over the blocks). Panics when out of range.
    pub fn get(&self, mut k: usize) -> (ElementKind, &[u32]) {
        for b in &self.blocks {
            if k < b.len() {
                let n = b.kind.nodes();
                return (b.kind, &b.connectivity[k * n..(k + 1) * n]);
            }
            k -= b.len();
        }
        panic!("element index out of range")
    }
    /// Element `k`'s node ids.
    pub fn element(&self, k: usize) -> &[u32] {
        self.get(k).1
    }
    /// Every element with its kind, in global order.
    pub fn iter(&self) -> impl Iterator<Item = (ElementKind, &[u32])> + '_ {
        self.blocks.iter().flat_map(|b| b.connectivity.chunks_exact(b.kind.nodes()).map(move |e| (b.kind, e)))
    }
    /// Elements per kind: `(wedges, hexahedra)`.
    pub fn counts(&self) -> (usize, usize) {
        let count = |kind| self.blocks.iter().filter(|b| b.kind == kind).map(ElementBlock::len).sum();
        (count(ElementKind::Wedge), count(ElementKind::Hexahedron))
    }
    /// The node ids of a boundary face, counter-clockwise seen from outside.
    pub fn face_nodes(&self, f: ElementFace) -> Vec<u32> {
        let (kind, e) = self.get(f.element as usize);
        kind.faces()[f.face as usize].iter().map(|&l| e[l]).collect()
    }
    /// Exact volume of every element (the trilinear / isoparametric integral, which is the
    /// volume bounded by its bilinear faces), in global order.
    pub fn volumes(&self) -> Vec<f64> {
        self.iter().map(|(kind, e)| element_volume(kind, &self.node_points(e))).collect()
    }
    /// The smallest corner Jacobian determinant over all elements (positive: no element is
    /// inverted or degenerate at a corner in the isoparametric order of Gmsh and Abaqus).
    pub fn min_corner_jacobian(&self) -> f64 {
        self.iter().flat_map(|(kind, e)| corner_jacobians(kind, &self.node_points(e))).fold(f64::INFINITY, f64::min)
    }
    fn node_points(&self, e: &[u32]) -> Vec<[f64; 3]> {
        e.iter().map(|&v| self.positions[v as usize]).collect()
    }
}

/// Volume of one element from its node positions (module order): the sum over its outward
/// faces of the cone to the centroid, a bilinear quad's cone being the mean of its two
/// diagonal splits (exact for the bilinear patch).
pub fn element_volume(kind: ElementKind, p: &[[f64; 3]]) -> f64 {
    let n = p.len() as f64;
    let c = [0, 1, 2].map(|k| p.iter().map(|q| q[k]).sum::<f64>() / n);
    let mut v = 0.0;
    for f in kind.faces() {
        v += match f.len() {
            3 => tet(c, p[f[0]], p[f[1]], p[f[2]]),
            _ => {
                let (a, b, cc, d) = (p[f[0]], p[f[1]], p[f[2]], p[f[3]]);
                (tet(c, a, b, cc) + tet(c, a, cc, d) + tet(c, a, b, d) + tet(c, b, cc, d)) / 2.0
            }
        };
    }
    v
}

/// Jacobian determinants of the isoparametric map at the element's corners (module order).
pub fn corner_jacobians(kind: ElementKind, p: &[[f64; 3]]) -> Vec<f64> {
    let d = |a: usize, b: usize| [0, 1, 2].map(|k| p[b][k] - p[a][k]);
    match kind {
        // At a corner of the triangle (ξ, η) and ζ = ±1 the derivatives are edge vectors.
        ElementKind::Wedge => {
            let corner = [(0, 1, 2, 3), (1, 2, 0, 4), (2, 0, 1, 5), (3, 5, 4, 0), (4, 3, 5, 1), (5, 4, 3, 2)];
            corner.iter().map(|&(o, a, b, up)| det(d(o, a), d(o, b), d(o, up))).collect()
        }
        // Trilinear: at each corner the three edges toward its neighbours, right-handed.
        ElementKind::Hexahedron => {
            let corner = [(0, 1, 3, 4), (1, 2, 0, 5), (2, 3, 1, 6), (3, 0, 2, 7), (4, 7, 5, 0), (5, 4, 6, 1), (6, 5, 7, 2), (7, 6, 4, 3)];
            corner.iter().map(|&(o, a, b, up)| det(d(o, a), d(o, b), d(o, up))).collect()
        }
    }
}

fn det(u: [f64; 3], v: [f64; 3], w: [f64; 3]) -> f64 {
    u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) + u[2] * (v[0] * w[1] - v[1] * w[0])
}

fn tet(a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]) -> f64 {
    let s = |x: [f64; 3]| [x[0] - a[0], x[1] - a[1], x[2] - a[2]];
    det(s(b), s(c), s(d)) / 6.0
}

/// Options of the element mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ElementOptions {
    /// Radial layers `K ≥ 1`. Default 1: one element per cell, as the solid is assembled.
    /// Object mode keeps wedges at the axis and adds `K-1` hexahedron layers outside them;
    /// intermediate nodes sit at `k/K` of each ray's radius (object mode) or at `k/K` from the
    /// inner to the outer radius, so the layers conform.
    pub layers: usize,
    /// The group of the radially outer sheet. Default [`SurfaceGroup::Measured`] (object mode).
    pub outer: SurfaceGroup,
    /// The group of the radially inner sheet when it is not the axis. Default
    /// [`SurfaceGroup::Back`] (an object-mode shell); scene mode uses `Measured` here and
    /// `Cutoff` as `outer` (see [`ElementOptions::scene`]).
    pub inner: SurfaceGroup,
}

impl Default for ElementOptions {
    fn default() -> Self {
        ElementOptions { layers: 1, outer: SurfaceGroup::Measured, inner: SurfaceGroup::Back }
    }
}

impl ElementOptions {
    /// Scene mode's groups: the measured sheet inside, the cut-off cylinder outside.
    pub fn scene(layers: usize) -> Self {
        ElementOptions { layers, outer: SurfaceGroup::Cutoff, inner: SurfaceGroup::Measured }
    }
}

/// Why an element mesh cannot be built (user input: the layer count).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ElementError {
    /// No layer asked for.
    #[error("--layers must be at least 1, got {0}")]
    NoLayers(usize),
    /// More nodes than 32-bit ids address.
    #[error("{layers} layers on {samples} samples need more than 2^32 - 1 nodes")]
    TooManyNodes {
        /// Layers asked for.
        layers: usize,
        /// Samples of the grid.
        samples: usize,
    },
}

/// Builds the element mesh of `grid`'s cells for the given intervals (checked by the caller
/// through [`super::assemble`] or the pipeline).
pub fn elements(topo: &Topology, frame: &CylFrame, iv: &Intervals<'_>, opts: &ElementOptions) -> Result<ElementMesh, ElementError> {
    let g: &GridSpec = topo.grid();
    let k_layers = opts.layers;
    if k_layers == 0 {
        return Err(ElementError::NoLayers(0));
    }
    let n = g.samples();
    let total = n as u64 * (k_layers as u64 + 1) + g.rows() as u64;
    if total > u32::MAX as u64 {
        return Err(ElementError::TooManyNodes { layers: k_layers, samples: n });
    }
    let cols = g.cols();
    let rows = g.rows();
    let n32 = n as u32;
    // `ring(k, v)`: the node of sample v at radial level k (0 = inner side, K = outer).
    let mut positions;
    let axis = matches!(iv.inner, Inner::Axis);
    match iv.inner {
        Inner::Axis => {
            positions = frame.points(iv.outer);
            positions.extend((0..rows).map(|i| frame.axis_point(i)));
            for k in 1..k_layers {
                let t = k as f64 / k_layers as f64;
                let r: Vec<f64> = iv.outer.iter().map(|&r| r * t).collect();
                positions.extend(frame.points(&r));
            }
        }
        Inner::Radii(inner) => {
            positions = frame.points(inner);
            positions.extend(frame.points(iv.outer));
            for k in 1..k_layers {
                let t = k as f64 / k_layers as f64;
                let r: Vec<f64> = inner.iter().zip(iv.outer).map(|(&a, &b)| a + (b - a) * t).collect();
                positions.extend(frame.points(&r));
            }
        }
    }
    let base_mid = if axis { n32 + rows as u32 } else { 2 * n32 };
    let ring = |k: usize, v: u32| -> u32 {
        if axis {
            match k {
                0 => n32 + v / cols as u32,
                k if k == k_layers => v,
                k => base_mid + (k as u32 - 1) * n32 + v,
            }
        } else {
            match k {
                0 => v,
                k if k == k_layers => n32 + v,
                k => base_mid + (k as u32 - 1) * n32 + v,
            }
        }
    };
    let cells = g.cells();
    let mut blocks = Vec::with_capacity(k_layers);
    for layer in 0..k_layers {
        let wedge = axis && layer == 0;
        let kind = if wedge { ElementKind::Wedge } else { ElementKind::Hexahedron };
        let mut conn = Vec::with_capacity(kind.nodes() * cells);
        for c in g.cell_iter() {
            let [a, b, cc, d] = g.cell_corners(c).map(|v| v.0);
            let (lo, hi) = (layer, layer + 1);
            if wedge {
                // Triangle (axis, a, b) counter-clockwise seen from +z, then the same at row i+1.
                conn.extend([ring(0, a), ring(hi, a), ring(hi, b), ring(0, d), ring(hi, d), ring(hi, cc)]);
            } else {
                // Base: inner a, outer a, outer b, inner b (counter-clockwise from +z), then row i+1.
                conn.extend([ring(lo, a), ring(hi, a), ring(hi, b), ring(lo, b), ring(lo, d), ring(hi, d), ring(hi, cc), ring(lo, cc)]);
            }
        }
        blocks.push(ElementBlock { kind, layer, connectivity: conn });
    }
    let surfaces = surface_sets(g, frame, axis, k_layers, opts);
    Ok(ElementMesh { positions, blocks, surfaces })
}

/// The boundary groups. Local faces: 0 bottom (row i), 1 top (row i+1), 2 the side at column
/// j; the outer radial face is 3 for both kinds; the side at column j+1 is 4; a hexahedron's
/// inner radial face is 5.
fn surface_sets(g: &GridSpec, frame: &CylFrame, axis: bool, k_layers: usize, opts: &ElementOptions) -> Vec<SurfaceSet> {
    let cells = g.cells();
    let (cell_rows, cell_cols) = (g.cell_rows(), g.cell_cols());
    let global = |layer: usize, i: usize, j: usize| (layer * cells + i * cell_cols + j) as u32;
    let mut sets = Vec::new();
    let faces = |layer: usize, face: u8| -> Vec<ElementFace> {
        (0..cell_rows).flat_map(|i| (0..cell_cols).map(move |j| (i, j))).map(|(i, j)| ElementFace { element: global(layer, i, j), face }).collect()
    };
    sets.push(SurfaceSet { group: opts.outer, faces: faces(k_layers - 1, 3) });
    if !axis {
        sets.push(SurfaceSet { group: opts.inner, faces: faces(0, 5) });
    }
    // Row 0's cap faces the lower z when rows climb (z_step > 0).
    let climbs = frame.z(g.rows() - 1) > frame.z(0);
    let (first, last) = if climbs { (SurfaceGroup::Bottom, SurfaceGroup::Top) } else { (SurfaceGroup::Top, SurfaceGroup::Bottom) };
    let row_faces = |i: usize, face: u8| -> Vec<ElementFace> {
        (0..k_layers).flat_map(|l| (0..cell_cols).map(move |j| ElementFace { element: global(l, i, j), face })).collect()
    };
    let mut caps = [SurfaceSet { group: first, faces: row_faces(0, 0) }, SurfaceSet { group: last, faces: row_faces(cell_rows - 1, 1) }];
    caps.sort_by_key(|s| s.group != SurfaceGroup::Bottom);
    sets.extend(caps);
    if g.closure() == Closure::Sector {
        let col_faces = |j: usize, face: u8| -> Vec<ElementFace> {
            (0..k_layers).flat_map(|l| (0..cell_rows).map(move |i| ElementFace { element: global(l, i, j), face })).collect()
        };
        sets.push(SurfaceSet { group: SurfaceGroup::WallStart, faces: col_faces(0, 2) });
        sets.push(SurfaceSet { group: SurfaceGroup::WallEnd, faces: col_faces(cell_cols - 1, 4) });
    }
    sets
}
