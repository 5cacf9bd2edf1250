//! Topology first: face listings over grid vertex ids, from the grid description alone.
//!
//! Owns [`MeshKind`] and [`Topology`]. A face listing is a pure function of
//! `(rows, cols, closure, sampling, kind)`; no radius is ever read here, so noise moves
//! vertices but never changes connectivity, and two scans on one grid get bit-identical lists.
//! Faces are generated into a sink (a closure), so the same generator can fill an in-memory
//! mesh, feed a streaming writer or just count.

use crate::grid::{CellIdx, Closure, GridSpec, Sampling, VertexId};
use crate::mesh::PolyList;
use serde::{Deserialize, Serialize};

/// Errors of the topology stage (a kind asked of a grid it does not fit: user input).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TopologyError {
    /// The region map does not match the grid, or `mixed` was asked without one.
    #[error("the region map has {len} labels for a grid of {samples} samples (mesh kind 'mixed' needs one label per sample)")]
    RegionShape {
        /// Labels given.
        len: usize,
        /// Samples of the grid.
        samples: usize,
    },
    /// A watermark cannot be embedded.
    #[error(transparent)]
    Watermark(#[from] crate::watermark::WatermarkError),
    /// The kind needs sequential sampling.
    #[error("mesh kind '{kind}' needs sequential sampling: on interlaced rows its long diagonals can fold the surface (use 'tri' or 'quad')")]
    KindNeedsSequential {
        /// The kind asked for.
        kind: &'static str,
    },
}

/// The face shapes of the sheet.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MeshKind {
    /// One quadrilateral per cell.
    #[default]
    Quad,
    /// Two triangles per cell, always split along the `(i,j)–(i+1,j+1)` diagonal (on
    /// interlaced rows, the short diagonal: the full triangular lattice).
    Tri,
    /// Two triangles per cell, the diagonal alternating in a checkerboard on `i + j`
    /// (on a full turn with an odd column count the two seam cells share a parity).
    TriAlt,
    /// Hexagons: the six `tri` triangles around every third sample merged into one face
    /// (Doi & Sato's Fig. 3 on interlaced rows; a brick layout on sequential rows). The centre
    /// sample is not a vertex of its hexagon; triangulated output fans the hexagon around it.
    /// Triangles remain where no whole hexagon fits (border rows, a seam whose column count is
    /// not a multiple of 3).
    Hex,
    /// Each hexagon as two trapezoids split along the row through its centre.
    Trapezoid,
    /// Each hexagon as three rhombi sharing its centre sample (two `tri` triangles each).
    Rhombus,
    /// Per-region choice from a recorded per-sample map (0 = quad, 1 = hexagon): hexagons
    /// around centres labelled 1, quads on cells labelled 0 whose two lattice triangles are
    /// free, and lattice triangles as the transition faces between them.
    Mixed,
}

impl MeshKind {
    /// Name used by the CLI and reports.
    pub fn name(self) -> &'static str {
        match self {
            MeshKind::Quad => "quad",
            MeshKind::Tri => "tri",
            MeshKind::TriAlt => "tri-alt",
            MeshKind::Hex => "hex",
            MeshKind::Trapezoid => "trapezoid",
            MeshKind::Rhombus => "rhombus",
            MeshKind::Mixed => "mixed",
        }
    }
    /// True for the kinds built by merging the triangular lattice around centre samples.
    pub fn is_hex_family(self) -> bool {
        matches!(self, MeshKind::Hex | MeshKind::Trapezoid | MeshKind::Rhombus | MeshKind::Mixed)
    }
    /// Widest angular extent of one face, in angle steps: 1 for quads and triangles (1.5 on
    /// interlaced rows, whose cells are skewed), 2 for the hexagon family. Faces must span
    /// less than 180° to stay inside a convex wedge.
    pub fn span_steps(self, sampling: Sampling) -> f64 {
        match (self.is_hex_family(), sampling) {
            (true, _) => 2.0,
            (false, Sampling::Sequential) => 1.0,
            (false, Sampling::Interlaced) => 1.5,
        }
    }
}

/// Which line of the grid a boundary edge of the sheet lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BoundaryLine {
    /// Along row `i` (bottom row 0 or top row `rows-1`): closed by a cap.
    Row(u32),
    /// Along column `j` (first or last column of a sector): closed by a side wall.
    Col(u32),
}

/// A boundary half-edge of the sheet, in the direction of the one sheet face that uses it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BoundaryEdge {
    /// Origin.
    pub from: VertexId,
    /// Destination.
    pub to: VertexId,
    /// The grid line it lies on.
    pub line: BoundaryLine,
}

/// A hexagon centre with its ring (counter-clockwise from the right-hand neighbour in its
/// row) and the six lattice triangles it replaces.
struct HexCentre {
    centre: u32,
    ring: [u32; 6],
    triangles: [u32; 6],
}

/// A face listing generator for one grid and one mesh kind, optionally with a recorded
/// per-slot choice (a watermark) that the listing replays.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Topology {
    grid: GridSpec,
    kind: MeshKind,
    /// For `hex`: per hexagon centre (row-major order), true = three rhombi instead of the
    /// hexagon.
    rhombus_slots: Option<std::sync::Arc<[bool]>>,
    /// For `mixed`: per sample, 0 = quad region, 1 = hexagon region.
    regions: Option<std::sync::Arc<[u8]>>,
}

impl Topology {
    /// The listing of `kind` on `grid`.
    ///
    /// On interlaced rows a cell is a parallelogram skewed by half a step: one diagonal spans
    /// half a step, the other one and a half, and only the short one keeps every edge inside
    /// its own angular band (so the sheet stays a radial graph for any radii). `quad` and `tri`
    /// therefore use the short diagonal there, and `tri-alt`, which needs the long one in every
    /// other cell, is refused.
    pub fn new(grid: GridSpec, kind: MeshKind) -> Result<Self, TopologyError> {
        if grid.sampling() == Sampling::Interlaced && kind == MeshKind::TriAlt {
            return Err(TopologyError::KindNeedsSequential { kind: kind.name() });
        }
        if kind == MeshKind::Mixed {
            return Err(TopologyError::RegionShape { len: 0, samples: grid.samples() });
        }
        Ok(Topology { grid, kind, rhombus_slots: None, regions: None })
    }

    /// The `mixed` listing for a recorded region map (one label per sample, row-major:
    /// 0 = quad, 1 = hexagon). The map is the whole choice: the same map on the same grid
    /// gives the same listing, whatever the radii.
    pub fn mixed(grid: GridSpec, regions: &[u8]) -> Result<Self, TopologyError> {
        if regions.len() != grid.samples() {
            return Err(TopologyError::RegionShape { len: regions.len(), samples: grid.samples() });
        }
        Ok(Topology { grid, kind: MeshKind::Mixed, rhombus_slots: None, regions: Some(regions.into()) })
    }

    /// The `hex` listing carrying `payload` as a topology watermark (see [`crate::watermark`]):
    /// each hexagon slot becomes a hexagon (bit 0) or three rhombi (bit 1).
    pub fn watermarked(grid: GridSpec, payload: &[u8]) -> Result<Self, TopologyError> {
        let plain = Topology::new(grid, MeshKind::Hex)?;
        let tris = plain.lattice_triangles();
        let rings: Vec<[u32; 6]> = plain.hex_centres_of(&tris).iter().map(|c| c.ring).collect();
        let bits = crate::watermark::slot_bits(&rings, payload)?;
        Ok(Topology { rhombus_slots: Some(bits.into()), ..plain })
    }
    /// The grid.
    pub fn grid(&self) -> &GridSpec {
        &self.grid
    }
    /// The kind.
    pub fn kind(&self) -> MeshKind {
        self.kind
    }
    /// True when the listing carries a watermark.
    pub fn is_watermarked(&self) -> bool {
        self.rhombus_slots.is_some()
    }
    /// Number of sheet faces: `cells` quads or `2 * cells` triangles, where
    /// `cells = (rows-1) * cols` on a full turn and `(rows-1) * (cols-1)` on a sector.
    ///
    /// For the hexagon family the count follows from the centres chosen (see
    /// [`Topology::hex_centres`]): `2·cells − 6h` triangles plus `h` hexagons, `2h` trapezoids
    /// or `3h` rhombi for `h` centres.
    pub fn face_count(&self) -> usize {
        match self.kind {
            MeshKind::Quad => self.grid.cells(),
            MeshKind::Tri | MeshKind::TriAlt => 2 * self.grid.cells(),
            MeshKind::Mixed => {
                let mut n = 0;
                self.for_each_face(|_, _| n += 1);
                n
            }
            _ if self.rhombus_slots.is_some() => {
                let bits = self.rhombus_slots.as_deref().unwrap_or(&[]);
                let ones = bits.iter().filter(|&&b| b).count();
                2 * self.grid.cells() - 6 * bits.len() + (bits.len() - ones) + 3 * ones
            }
            k => {
                let h = self.hex_centres().len();
                let per = match k {
                    MeshKind::Hex => 1,
                    MeshKind::Trapezoid => 2,
                    _ => 3,
                };
                2 * self.grid.cells() - 6 * h + per * h
            }
        }
    }
    /// Emits the faces of one cell, counter-clockwise seen from outside. A quad's first
    /// vertex starts its fan-triangulation diagonal, which fixes the volume convention.
    #[inline]
    fn cell_faces(&self, c: CellIdx, mut sink: impl FnMut(&[u32])) {
        let [a, b, cc, d] = self.grid.cell_corners(c).map(|v| v.0);
        // Interlaced even rows: row i+1 is shifted forward, so b–d is the short diagonal.
        let short_bd = self.grid.sampling() == Sampling::Interlaced && c.i % 2 == 0;
        let alt_bd = self.kind == MeshKind::TriAlt && (c.i + c.j) % 2 == 1;
        match self.kind {
            MeshKind::Quad if short_bd => sink(&[b, cc, d, a]),
            MeshKind::Quad => sink(&[a, b, cc, d]),
            // The hexagon family's lattice is the `tri` listing.
            MeshKind::Tri | MeshKind::TriAlt | MeshKind::Hex | MeshKind::Trapezoid | MeshKind::Rhombus | MeshKind::Mixed if short_bd || alt_bd => {
                sink(&[a, b, d]);
                sink(&[b, cc, d]);
            }
            MeshKind::Tri | MeshKind::TriAlt | MeshKind::Hex | MeshKind::Trapezoid | MeshKind::Rhombus | MeshKind::Mixed => {
                sink(&[a, b, cc]);
                sink(&[a, cc, d]);
            }
        }
    }
    /// Emits the faces of one cell of a band-local kind (`quad`, `tri`, `tri-alt`: every face
    /// lies in its cell), as [`Topology::for_each_face`] lists them; the streamed assembly
    /// generates a band of cells at a time with it. Hexagon-family kinds are not band-local.
    #[inline]
    pub fn cell_faces_of(&self, c: CellIdx, sink: impl FnMut(&[u32])) {
        debug_assert!(!self.kind.is_hex_family());
        self.cell_faces(c, sink)
    }
    /// Emits every sheet face with, for hexagons, the centre sample they enclose (which a
    /// triangulation fans around). Quads and triangles come cell by cell in row-major order;
    /// the hexagon family in the order of the lattice triangles they replace.
    pub fn for_each_face(&self, mut sink: impl FnMut(&[u32], Option<u32>)) {
        if !self.kind.is_hex_family() {
            for c in self.grid.cell_iter() {
                self.cell_faces(c, |f| sink(f, None));
            }
            return;
        }
        let tris = self.lattice_triangles();
        let centres = self.hex_centres_of(&tris);
        // Which centre (if any) took each lattice triangle.
        let mut owner = vec![u32::MAX; tris.len()];
        for (k, c) in centres.iter().enumerate() {
            for &t in &c.triangles {
                owner[t as usize] = k as u32;
            }
        }
        let mut emitted = vec![false; centres.len()];
        let mut skip_next = false;
        for (t, tri) in tris.iter().enumerate() {
            if std::mem::take(&mut skip_next) {
                continue;
            }
            let k = owner[t];
            if k == u32::MAX {
                // Mixed: a cell of the quad region whose two triangles are free is one quad,
                // listed from the lattice diagonal's first vertex (the volume convention).
                if let Some(reg) = &self.regions {
                    if t % 2 == 0 && owner[t + 1] == u32::MAX && reg[tri[0] as usize] == 0 {
                        let u = tris[t + 1];
                        let quad = if tri[2] == u[1] { [tri[0], tri[1], tri[2], u[2]] } else { [u[0], u[1], u[2], tri[0]] };
                        sink(&quad, None);
                        skip_next = true;
                        continue;
                    }
                }
                sink(tri, None);
                continue;
            }
            if std::mem::replace(&mut emitted[k as usize], true) {
                continue;
            }
            let c = &centres[k as usize];
            let [v0, v1, v2, v3, v4, v5] = c.ring;
            let g = c.centre;
            let kind = match &self.rhombus_slots {
                Some(bits) if bits[k as usize] => MeshKind::Rhombus,
                _ if self.kind == MeshKind::Mixed => MeshKind::Hex,
                _ => self.kind,
            };
            match kind {
                MeshKind::Hex => sink(&c.ring, Some(g)),
                MeshKind::Trapezoid => {
                    sink(&[v0, v1, v2, v3], None);
                    sink(&[v3, v4, v5, v0], None);
                }
                _ => {
                    sink(&[g, v0, v1, v2], None);
                    sink(&[g, v2, v3, v4], None);
                    sink(&[g, v4, v5, v0], None);
                }
            }
        }
    }

    /// The triangular lattice under the hexagon family: the `tri` listing (fixed diagonal on
    /// sequential rows, short diagonal on interlaced rows; every interior sample has six).
    fn lattice_triangles(&self) -> Vec<[u32; 3]> {
        let lattice = Topology { grid: self.grid, kind: MeshKind::Tri, rhombus_slots: None, regions: None };
        let mut tris = Vec::with_capacity(2 * self.grid.cells());
        for c in self.grid.cell_iter() {
            lattice.cell_faces(c, |f| tris.push([f[0], f[1], f[2]]));
        }
        tris
    }

    /// The samples chosen as hexagon centres, in row-major order.
    ///
    /// A sample is a centre when its lattice colour is 0 (a proper 3-colouring of the
    /// triangular lattice, so no two are neighbours), all six of its lattice triangles exist
    /// (it is not on the border), and none of them is taken by an earlier centre (which only
    /// happens across the seam of a full turn whose column count is not a multiple of 3).
    pub fn hex_centres(&self) -> Vec<u32> {
        self.hex_centres_of(&self.lattice_triangles()).into_iter().map(|c| c.centre).collect()
    }

    fn hex_centres_of(&self, tris: &[[u32; 3]]) -> Vec<HexCentre> {
        let g = &self.grid;
        let n = g.samples();
        let mut count = vec![0u8; n];
        let mut inc = vec![[u32::MAX; 6]; n];
        for (t, tri) in tris.iter().enumerate() {
            for &v in tri {
                let c = &mut count[v as usize];
                if (*c as usize) < 6 {
                    inc[v as usize][*c as usize] = t as u32;
                }
                *c = c.saturating_add(1);
            }
        }
        let mut taken = vec![false; tris.len()];
        let mut out = Vec::new();
        for v in 0..n as u32 {
            if count[v as usize] != 6 || self.lattice_colour(v) != 0 {
                continue;
            }
            if self.regions.as_ref().is_some_and(|r| r[v as usize] != 1) {
                continue;
            }
            let ts = inc[v as usize];
            if ts.iter().any(|&t| taken[t as usize]) {
                continue;
            }
            // The ring: each triangle (v, x, y) counter-clockwise gives the ring edge x → y.
            let mut next = [(u32::MAX, u32::MAX); 6];
            for (k, &t) in ts.iter().enumerate() {
                let tri = tris[t as usize];
                let p = tri.iter().position(|&x| x == v).unwrap_or(0);
                next[k] = (tri[(p + 1) % 3], tri[(p + 2) % 3]);
            }
            let (i, j) = g.sample_of(VertexId(v));
            let right = g.vertex(i, (j + 1) % g.cols()).0;
            let mut ring = [0u32; 6];
            let mut cur = right;
            let mut ok = true;
            for slot in ring.iter_mut() {
                *slot = cur;
                match next.iter().find(|(x, _)| *x == cur) {
                    Some(&(_, y)) => cur = y,
                    None => {
                        ok = false;
                        break;
                    }
                }
            }
            if !ok || cur != right {
                continue;
            }
            for &t in &ts {
                taken[t as usize] = true;
            }
            out.push(HexCentre { centre: v, ring, triangles: ts });
        }
        out
    }

    /// A proper 3-colouring of the lattice: `(i + j) mod 3` on sequential rows (neighbours
    /// differ by (0,±1), (±1,0), ±(1,1)); on interlaced rows the same in axial coordinates
    /// `(j − ⌊i/2⌋ − i) mod 3`.
    fn lattice_colour(&self, v: u32) -> u32 {
        let (i, j) = self.grid.sample_of(VertexId(v));
        let c = match self.grid.sampling() {
            Sampling::Sequential => (i + j) as i64,
            Sampling::Interlaced => j as i64 - (i / 2) as i64 - i as i64,
        };
        c.rem_euclid(3) as u32
    }

    /// The whole listing.
    pub fn faces(&self) -> PolyList {
        let sides = if self.kind == MeshKind::Quad { 4 } else { 3 };
        let mut out = PolyList::with_capacity(2 * self.grid.cells(), sides);
        self.for_each_face(|f, _| out.push(f));
        out
    }
    /// Boundary half-edges of the sheet, each in the direction its face uses: the bottom row
    /// left to right, the top row right to left, and on a sector the first column downward and
    /// the last column upward. Every kind here shares the quad grid's boundary.
    pub fn boundary(&self) -> Vec<BoundaryEdge> {
        let g = &self.grid;
        let (r, cc) = (g.rows(), g.cell_cols());
        let mut out = Vec::with_capacity(2 * cc + 2 * r);
        for j in 0..cc {
            let [a, b, _, _] = g.cell_corners(CellIdx { i: 0, j: j as u32 });
            out.push(BoundaryEdge { from: a, to: b, line: BoundaryLine::Row(0) });
        }
        for j in 0..cc {
            let [_, _, c, d] = g.cell_corners(CellIdx { i: (r - 2) as u32, j: j as u32 });
            out.push(BoundaryEdge { from: c, to: d, line: BoundaryLine::Row((r - 1) as u32) });
        }
        if g.closure() == Closure::Sector {
            let last = g.cols() - 1;
            for i in 0..r - 1 {
                out.push(BoundaryEdge { from: g.vertex(i + 1, 0), to: g.vertex(i, 0), line: BoundaryLine::Col(0) });
                out.push(BoundaryEdge {
                    from: g.vertex(i, last),
                    to: g.vertex(i + 1, last),
                    line: BoundaryLine::Col(last as u32),
                });
            }
        }
        out
    }
}
