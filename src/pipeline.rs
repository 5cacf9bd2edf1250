//! The reconstruction pipeline: scan → voids filled → topology → geometry → solid → check.
//!
//! This is the one call the CLI makes; each stage stays usable on its own.

use crate::geometry::CylFrame;
use crate::grid::Closure;
use crate::mesh::PolyMesh;
use crate::scan::voids::{fill_voids, VoidError, VoidPolicy, VoidStats};
use crate::scan::{Limits, Placement, SampleStatus, Scan, ScanError};
use crate::solid::elements::{elements, ElementError, ElementMesh, ElementOptions, SurfaceGroup};
use crate::solid::validity::{analyze_with, AnalyzeOptions, MeshReport};
use crate::solid::{AssemblyError, CapStyle, Inner, IntervalError, IntervalSolid, Intervals, Mode, SolidOptions};
use crate::topology::{MeshKind, Topology, TopologyError};
use serde::Serialize;

/// Options of a reconstruction. `Default` gives object mode, quads, interpolated voids and
/// fanned caps (triangles to the axis point).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReconstructOptions {
    /// What a ray that saw nothing means. Default [`Misses::Fill`]: a void like any other.
    pub misses: Misses,
    /// What a dropout (a void that is not a miss) becomes. Default [`Dropouts::Fill`].
    pub dropouts: Dropouts,
    /// Object or scene mode.
    pub mode: Mode,
    /// Sheet face kind.
    pub kind: MeshKind,
    /// Void policy.
    pub voids: VoidPolicy,
    /// Cap and wall faceting.
    pub cap: CapStyle,
    /// Scene-mode cut-off factor applied to the largest radius when the scan gives no cut-off.
    /// Default 1.25.
    pub cutoff_factor: Option<f64>,
    /// Embed this payload as a topology watermark (needs `kind` = `hex`).
    pub watermark: Option<Vec<u8>>,
    /// Region choice for `kind` = `mixed`.
    pub regions: Option<Regions>,
    /// Warn when more than this share of the reconstructed grid was void-filled. Default
    /// `None` = 0.25: beyond a quarter the solid is largely invented (a virtual scan of the
    /// horse is 60 % filled and its solid 2.1× the mesh's volume).
    pub void_fill_warning: Option<f64>,
    /// Hollow the solid to a shell of this thickness behind the measured surface: object
    /// mode keeps `[max(r − T, 0), r]` (clamped at the axis), scene mode a relief
    /// `[r, r + T]` (the cut-off is then not used). Default `None`: the full solid.
    pub shell: Option<f64>,
}

/// What a ray that saw nothing (a miss: the virtual scanner's, or a real scanner's "no
/// return" where the user says so) means, as against a dropout (unknown).
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Misses {
    /// A miss is a void like a dropout, filled by the void policy.
    #[default]
    Fill,
    /// A miss is an empty ray: the solid holds nothing along it (object mode: radius 0, the
    /// solid closes on the axis there; scene mode: the cut-off radius). The mask marks the
    /// misses, one flag per sample of the scan as given (before trimming); `None`: every void
    /// is a miss. Other voids are filled by the void policy.
    Empty(Option<Vec<bool>>),
}

/// What a dropout becomes: a void that is not a miss (with [`Misses::Fill`], every void). A
/// dropout is unknown, so the value to give it depends on what the solid is for: the void
/// policy's guess for one model, or whatever leaves an operation unconstrained in a merge.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Dropouts {
    /// Filled by the void policy, like any void.
    #[default]
    Fill,
    /// A full ray: object mode only, the radius `reach`, which should lie beyond everything the
    /// other operands of an intersection hold along that ray, so that the dropout does not
    /// carve.
    Full {
        /// The radius given to every dropout (model units, finite and > 0).
        reach: f64,
    },
    /// An empty ray, as a miss made empty: the dropout adds nothing to a union, and removes
    /// nothing as a subtrahend.
    Empty,
}

impl Dropouts {
    /// The value that leaves operand `k` of a left fold by `op` unconstrained where its scan
    /// does not know: full rays (to `reach`) in an intersection of object-mode solids, empty
    /// rays in a union and in every subtrahend, and the fill for the minuend (whose unknown
    /// rays the result depends on directly) and for scene-mode solids in an intersection
    /// (their element already runs to the cut-off).
    pub fn neutral(op: crate::solid::general::BooleanOp, k: usize, mode: Mode, reach: f64) -> Dropouts {
        use crate::solid::general::BooleanOp;
        match (op, mode) {
            (BooleanOp::Intersection, Mode::Object) => Dropouts::Full { reach },
            (BooleanOp::Intersection, Mode::Scene) => Dropouts::Fill,
            (BooleanOp::Union, _) => Dropouts::Empty,
            (BooleanOp::Difference, _) if k == 0 => Dropouts::Fill,
            (BooleanOp::Difference, _) => Dropouts::Empty,
        }
    }
    /// The name used in reports: fill, full or empty.
    pub fn name(self) -> &'static str {
        match self {
            Dropouts::Fill => "fill",
            Dropouts::Full { .. } => "full",
            Dropouts::Empty => "empty",
        }
    }
}

/// Something a user needs to know about a reconstruction that succeeded.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Warning {
    /// More than `threshold` of the samples were void-filled.
    VoidsFilled {
        /// Samples filled.
        filled: usize,
        /// Samples of the reconstructed grid.
        samples: usize,
        /// The threshold.
        threshold: f64,
    },
    /// Scene mode: valid samples at or beyond the cut-off cylinder became voids.
    BeyondCutoff {
        /// Samples affected.
        samples: usize,
        /// The cut-off radius.
        cutoff: f64,
    },
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Warning::VoidsFilled { filled, samples, threshold } => write!(
                f,
                "{filled} of {samples} samples ({:.1} %) were void-filled, more than {:.0} %: much of this solid is invented by the fill, not measured",
                100.0 * filled as f64 / samples.max(1) as f64,
                100.0 * threshold
            ),
            Warning::BeyondCutoff { samples, cutoff } => {
                write!(f, "{samples} samples lie at or beyond the cut-off radius {} and were treated as voids", crate::scan::Num(cutoff))
            }
        }
    }
}

/// How `mixed` meshing chooses hexagon and quad regions.
#[derive(Clone, Debug, PartialEq)]
pub enum Regions {
    /// A recorded map, one label per sample of the reconstructed grid (0 quad, 1 hexagon).
    Map(Vec<u8>),
    /// Hexagons where the surface bends less than this (1/length; see
    /// [`crate::geometry::curvature_regions`]), quads elsewhere.
    HexBelowCurvature(f64),
}

/// Errors of a reconstruction.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReconstructError {
    /// The scan or its metadata is unusable.
    #[error(transparent)]
    Scan(#[from] ScanError),
    /// The void stage refused the scan.
    #[error(transparent)]
    Voids(#[from] VoidError),
    /// The mesh kind does not fit the grid.
    #[error(transparent)]
    Topology(#[from] TopologyError),
    /// The assembly failed (an internal error).
    #[error(transparent)]
    Assembly(#[from] AssemblyError),
    /// The interval solid could not be formed (a shell thickness that is not usable).
    #[error(transparent)]
    Interval(#[from] IntervalError),
    /// The `mixed` curvature threshold is not a finite number ≥ 0.
    #[error("the mixed-meshing curvature threshold must be a finite number ≥ 0 (1/length), got {value}")]
    BadThreshold {
        /// Value given.
        value: f64,
    },
    /// Scene mode with a constant void radius at or beyond the cut-off: the filled samples would
    /// have empty intervals `[r, R]`.
    #[error("the constant void radius {radius} is not below the scene cut-off radius {cutoff}: filled samples need a radius inside the cut-off (use a smaller constant, a larger --cutoff, or --voids interpolate)")]
    ConstantBeyondCutoff {
        /// The constant given.
        radius: f64,
        /// The cut-off radius used.
        cutoff: f64,
    },
    /// The miss mask does not have one flag per sample of the scan.
    #[error("the miss mask has {len} flags for a scan of {samples} samples")]
    MissMask {
        /// Flags given.
        len: usize,
        /// Samples of the scan.
        samples: usize,
    },
    /// A scene relief (`shell` in scene mode) with misses as empty rays: a relief has no
    /// cut-off to close them at.
    #[error("a scene-mode relief (--shell) has no cut-off to close empty rays at: use --misses fill")]
    MissesInRelief,
    /// [`Dropouts::Full`] in scene mode (whose element already reaches the cut-off), or with a
    /// reach that is not finite and positive.
    #[error("full dropouts need object mode and a finite positive reach (mode {mode}, reach {reach})")]
    FullDropouts {
        /// The mode asked for.
        mode: &'static str,
        /// The reach given.
        reach: f64,
    },
    /// Every ray that remains is empty (a miss, or a dropout made empty): there is no solid.
    #[error("every ray of the scan is empty (misses, or dropouts made empty): there is no solid to build")]
    NothingHit,
    /// `mixed` meshing without a region choice.
    #[error("mesh kind 'mixed' needs a region choice: a recorded map (--regions FILE.npy) or a rule (--hex-below CURVATURE)")]
    NoRegions,
    /// A watermark was asked for with another kind than `hex`.
    #[error("a topology watermark lives in the hexagon slots: use --mesh hex (got {kind})")]
    WatermarkKind {
        /// Kind asked for.
        kind: &'static str,
    },
    /// Faces of a kind that skips samples fold over on this scan.
    #[error("the {kind} faces fold over on this scan (signed volume {volume} in their fan convention, {intersecting} pairs of faces intersect): radii jump by orders of magnitude within single faces; use --mesh quad, tri or rhombus, or remove the spikes first")]
    Folded {
        /// Kind name.
        kind: &'static str,
        /// Signed volume found.
        volume: f64,
        /// Pairs of faces that intersect (0 when the fold shows as a non-positive volume).
        intersecting: usize,
    },
    /// The assembled mesh is not a valid solid (an internal error: it should never happen).
    #[error("internal error: the assembled mesh is not a valid solid ({:?}: {} boundary, {} non-manifold, {} misoriented edges, {} pinched vertices, {} degenerate faces, volume {}); please report it with the input", .0.condition, .0.boundary_edges, .0.non_manifold_edges, .0.misoriented_edges, .0.pinched_vertices, .0.degenerate_faces, .0.volume)]
    Invalid(Box<MeshReport>),
}

/// A finished reconstruction.
#[derive(Clone, Debug)]
pub struct Reconstruction {
    /// The scan as reconstructed: trimmed, voids filled, status mask updated.
    pub scan: Scan,
    /// Where its samples sit.
    pub placement: Placement,
    /// The face listing of the sheet.
    pub topology: Topology,
    /// The boundary of the solid (polygons). Vertex `k < rows·cols` is sample `k`, but for
    /// `trapezoid`, whose faces skip their centre samples and which drops them; hexagon
    /// centres are kept (unused by faces) for triangulation — write [`PolyMesh::compacted`]
    /// to polygon files. [`Reconstruction::elements`] always numbers node `k` as sample `k`.
    pub mesh: PolyMesh,
    /// Validity and measures of `mesh`.
    pub report: MeshReport,
    /// What the void stage did.
    pub voids: VoidStats,
    /// Mode used.
    pub mode: Mode,
    /// Scene-mode cut-off radius used.
    pub cutoff: Option<f64>,
    /// Scene mode: valid samples at or beyond the cut-off, treated as voids.
    pub beyond_cutoff: usize,
    /// Measures of [`PolyMesh::triangulated`] (they differ from the polygons' only when
    /// hexagons fan around their centres).
    pub triangulated: Triangulated,
    /// The region map `mixed` meshing used (the record that rebuilds its listing).
    pub regions: Option<Vec<u8>>,
    /// What the user should know (also in [`Summary::warnings`]).
    pub warnings: Vec<Warning>,
    /// Samples made empty rays ([`Misses::Empty`]; `None` with [`Misses::Fill`]).
    pub misses_empty: Option<usize>,
    /// Dropouts given the [`Dropouts`] value (`None` with [`Dropouts::Fill`]).
    pub dropouts_set: Option<usize>,
    solid: IntervalSolid,
}

impl Reconstruction {
    /// The volume elements (wedges or hexahedra), one per cell.
    pub fn elements(&self) -> ElementMesh {
        // One layer always fits: the grid's own limits bound the node count.
        self.elements_with(1).expect("one layer of elements fits the grid's node limit")
    }
    /// The volume elements in `layers` radial layers, with the boundary groups named for
    /// this reconstruction's mode (object: measured outside; scene: measured inside, the
    /// cut-off cylinder outside; an object-mode shell: its back inside).
    pub fn elements_with(&self, layers: usize) -> Result<ElementMesh, ElementError> {
        let frame = CylFrame::new(&self.placement);
        let iv = self.intervals();
        let opts = match self.mode {
            Mode::Object => ElementOptions { layers, ..ElementOptions::default() },
            Mode::Scene => ElementOptions { layers, outer: self.other_sheet(), inner: SurfaceGroup::Measured },
        };
        elements(&self.topology, &frame, &iv, &opts)
    }
    /// The boundary group of the radial sheet opposite the measured one: the cut-off cylinder
    /// in scene mode (every outer radius at the cut-off), else the back of a shell or relief.
    pub fn other_sheet(&self) -> SurfaceGroup {
        let iv = self.intervals();
        match (self.mode, self.cutoff) {
            (Mode::Scene, Some(c)) if iv.outer.iter().all(|&r| r == c) => SurfaceGroup::Cutoff,
            _ => SurfaceGroup::Back,
        }
    }
    /// The per-sample radial intervals of the solid: `[axis, outer]` when its inner side is
    /// the axis everywhere (object mode), `[inner, outer]` otherwise (scene mode, shells).
    pub fn intervals(&self) -> Intervals<'_> {
        let l = &self.solid.layers()[0];
        let inner = if l.lo().iter().all(|&x| x == 0.0) { Inner::Axis } else { Inner::Radii(l.lo()) };
        Intervals { inner, outer: l.hi() }
    }
    /// The solid as per-sample intervals (one layer), for Booleans with other scans.
    pub fn solid(&self) -> &IntervalSolid {
        &self.solid
    }
    /// Summary figures for reports.
    pub fn summary(&self) -> Summary {
        let p = Parts::of(&self.scan, &self.placement, &self.topology, self.mode, self.cutoff, self.beyond_cutoff, &self.voids, &self.warnings);
        Summary { misses_empty: self.misses_empty, dropouts_set: self.dropouts_set, ..p.summary(&self.report, &self.triangulated) }
    }
}

/// What a summary is made of, for the in-memory and the streamed reconstructions alike.
pub struct Parts<'a> {
    /// Samples marked filled.
    pub filled: usize,
    /// Samples marked replaced.
    pub replaced: usize,
    /// Where the samples sit.
    pub placement: &'a Placement,
    /// The listing.
    pub topology: &'a Topology,
    /// Object or scene.
    pub mode: Mode,
    /// Scene-mode cut-off radius.
    pub cutoff: Option<f64>,
    /// Samples beyond the cut-off, treated as voids.
    pub beyond_cutoff: usize,
    /// What the void stage did.
    pub voids: &'a VoidStats,
    /// Warnings.
    pub warnings: &'a [Warning],
}

impl<'a> Parts<'a> {
    /// The parts of an in-memory scan's reconstruction.
    #[allow(clippy::too_many_arguments)]
    pub fn of(scan: &Scan, placement: &'a Placement, topology: &'a Topology, mode: Mode, cutoff: Option<f64>, beyond_cutoff: usize, voids: &'a VoidStats, warnings: &'a [Warning]) -> Self {
        Parts { filled: scan.count(SampleStatus::Filled), replaced: scan.count(SampleStatus::Replaced), placement, topology, mode, cutoff, beyond_cutoff, voids, warnings }
    }
    /// The summary of a reconstruction whose boundary `r` reports (`t`: its triangulation).
    pub fn summary(&self, r: &MeshReport, t: &Triangulated) -> Summary {
        Summary {
            rows: self.placement.grid.rows(),
            cols: self.placement.grid.cols(),
            mode: self.mode.name(),
            kind: self.topology.kind().name(),
            closure: match self.placement.grid.closure() {
                Closure::FullTurn => "full",
                Closure::Sector => "sector",
            },
            sampling: match self.placement.grid.sampling() {
                crate::grid::Sampling::Sequential => "sequential",
                crate::grid::Sampling::Interlaced => "interlaced",
            },
            theta_step_deg: self.placement.theta_step_deg,
            z_step: self.placement.z_step,
            cutoff: self.cutoff,
            beyond_cutoff: self.beyond_cutoff,
            misses_empty: None,
            dropouts_set: None,
            vertices: r.vertices,
            faces: r.faces,
            triangles: t.triangles,
            triangulated_volume: t.volume,
            triangulated_area: t.area,
            faces_by_sides: r.faces_by_sides.iter().map(|&(s, c)| (s.to_string(), c)).collect(),
            volume: r.volume,
            area: r.area,
            condition: r.condition,
            self_intersections: r.self_intersections,
            closed: r.closed(),
            oriented: r.oriented(),
            manifold: r.manifold(),
            euler: r.euler,
            genus: r.genus,
            components: r.components,
            voids_in: self.voids.voids_in,
            voids_filled: self.voids.filled,
            filled: self.filled,
            replaced: self.replaced,
            trimmed_rows: self.voids.trimmed_bottom + self.voids.trimmed_top,
            trimmed_cols: self.voids.trimmed_left + self.voids.trimmed_right,
            warnings: self.warnings.iter().map(|w| w.to_string()).collect(),
        }
    }
}

/// Measures of the triangulated (STL) form of a solid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Triangulated {
    /// Triangle count.
    pub triangles: usize,
    /// Signed volume.
    pub volume: f64,
    /// Area.
    pub area: f64,
}

/// The figures a report JSON carries.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Rows reconstructed (after trimming).
    pub rows: usize,
    /// Columns reconstructed.
    pub cols: usize,
    /// "object" or "scene".
    pub mode: &'static str,
    /// Mesh kind name.
    pub kind: &'static str,
    /// "full" or "sector".
    pub closure: &'static str,
    /// "sequential" or "interlaced".
    pub sampling: &'static str,
    /// Angle step used.
    pub theta_step_deg: f64,
    /// Height step used.
    pub z_step: f64,
    /// Scene cut-off radius.
    pub cutoff: Option<f64>,
    /// Valid samples at or beyond the cut-off (scene mode), treated as voids.
    pub beyond_cutoff: usize,
    /// Misses made empty rays ([`Misses::Empty`]; absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub misses_empty: Option<usize>,
    /// Dropouts given a value instead of a fill ([`Dropouts`]; absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dropouts_set: Option<usize>,
    /// Vertices of the boundary mesh.
    pub vertices: usize,
    /// Faces (polygons).
    pub faces: usize,
    /// Triangles of the triangulated (STL) mesh.
    pub triangles: usize,
    /// Volume of the triangulated (STL) mesh; equals `volume` unless hexagons fan around
    /// their centre samples there.
    pub triangulated_volume: f64,
    /// Area of the triangulated (STL) mesh.
    pub triangulated_area: f64,
    /// Polygon size → count.
    pub faces_by_sides: std::collections::BTreeMap<String, usize>,
    /// Signed volume.
    pub volume: f64,
    /// Area.
    pub area: f64,
    /// Validity grade.
    pub condition: crate::solid::validity::Condition,
    /// Pairs of intersecting faces; `None` ("not checked") for the kinds whose construction
    /// rules intersections out (the gate skips the test there: docs/DESIGN.md, "Validity").
    pub self_intersections: Option<usize>,
    /// Closed.
    pub closed: bool,
    /// Oriented.
    pub oriented: bool,
    /// Edge- and vertex-manifold.
    pub manifold: bool,
    /// Euler characteristic.
    pub euler: i64,
    /// Genus.
    pub genus: Option<i64>,
    /// Components.
    pub components: usize,
    /// Voids in the input.
    pub voids_in: usize,
    /// Voids filled.
    pub voids_filled: usize,
    /// Samples of the reconstructed scan marked filled: this run's fills and those recorded
    /// in the input's status mask (an earlier `filter --inpaint`).
    pub filled: usize,
    /// Samples of the reconstructed scan marked replaced by an operator (spike removal).
    pub replaced: usize,
    /// All-void rows trimmed.
    pub trimmed_rows: usize,
    /// Warnings, as sentences.
    pub warnings: Vec<String>,
    /// All-void sector columns trimmed.
    pub trimmed_cols: usize,
}

/// Kinds whose faces skip samples (hexagons as polygons, trapezoids): their faces span two
/// angular steps and can fold over, or through the other sheet, when radii jump by orders of
/// magnitude inside one face (found by the property test: a 5-column full-turn scene scan
/// with radii 1 and 200, whose outer hexagons' fans cut to radius 77 of a 250 cut-off).
fn skips_samples(kind: MeshKind) -> bool {
    matches!(kind, MeshKind::Hex | MeshKind::Trapezoid | MeshKind::Mixed)
}

/// What the gate checks: everything, except self-intersection on kinds whose faces stay inside
/// their cells' angular wedges, where the construction rules it out (docs/DESIGN.md,
/// "Embedding") and the test would cost more than the rest of `analyze` (docs/DESIGN.md,
/// "Validity"); their reports say it was not checked, and `orgmesh check` or
/// [`crate::solid::validity::analyze`] run it on any output.
fn gate_analysis(kind: MeshKind) -> AnalyzeOptions {
    AnalyzeOptions { self_intersection: skips_samples(kind), ..AnalyzeOptions::default() }
}

/// Every representation written must be a valid solid. Faces that skip a sample (hexagons
/// as polygons, trapezoids) can fold over when radii jump by orders of magnitude inside one
/// face: that is a property of the input for that kind, reported as such; any other defect
/// is an internal error.
fn gate(r: &MeshReport, kind: MeshKind) -> Result<(), ReconstructError> {
    if r.is_solid() {
        return Ok(());
    }
    use crate::solid::validity::Condition;
    if skips_samples(kind) && matches!(r.condition, Condition::VertexManifold | Condition::Outward) {
        return Err(ReconstructError::Folded { kind: kind.name(), volume: r.volume, intersecting: r.self_intersections.unwrap_or(0) });
    }
    Err(ReconstructError::Invalid(Box::new(r.clone())))
}

/// The stages before assembly, shared by [`reconstruct`] and the streamed path
/// (`orgmesh::io::stream::reconstruct_streamed`): scene cut-off, voids, placement, listing.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The scan as reconstructed: trimmed, voids filled, status mask updated.
    pub scan: Scan,
    /// What the void stage did.
    pub voids: VoidStats,
    /// Where its samples sit.
    pub placement: Placement,
    /// The face listing.
    pub topology: Topology,
    /// The region map of `mixed` meshing.
    pub regions: Option<Vec<u8>>,
    /// Scene-mode cut-off radius.
    pub cutoff: Option<f64>,
    /// Scene mode: valid samples at or beyond the cut-off, treated as voids.
    pub beyond_cutoff: usize,
    /// Warnings so far.
    pub warnings: Vec<Warning>,
}

impl Prepared {
    pub(crate) fn parts<'a>(&'a self, mode: Mode) -> Parts<'a> {
        Parts::of(&self.scan, &self.placement, &self.topology, mode, self.cutoff, self.beyond_cutoff, &self.voids, &self.warnings)
    }
}

/// Runs the stages before assembly (see [`Prepared`]).
pub fn prepare(scan: &Scan, opts: &ReconstructOptions) -> Result<Prepared, ReconstructError> {
    // Scene mode marks samples beyond the cut-off as voids: on a copy (the void stage copies
    // the scan anyway, trimmed).
    let mut owned = None;
    if let VoidPolicy::Constant(r) = opts.voids {
        let (m, lim) = (&scan.meta, &scan.meta.limits);
        Limits::check("constant void radius", r, lim.min_length, lim.max_length.min(m.max_range), &m.units)?;
    }
    let mut cutoff = None;
    let mut beyond_cutoff = 0;
    if opts.mode == Mode::Scene {
        let given = scan.meta.cutoff;
        let max_r = scan.max_radius();
        let factor = opts.cutoff_factor.unwrap_or(1.25);
        if !(factor.is_finite() && factor > 1.0) {
            return Err(ScanError::NonPositive { name: "cut-off factor minus one", value: factor - 1.0 }.into());
        }
        let r_cut = given.unwrap_or(max_r * factor);
        // Samples at or beyond the cut-off cylinder have no hexahedron: they are voids.
        let mut s = scan.clone();
        for k in 0..s.radii().len() {
            if s.status()[k] != SampleStatus::Void && s.radii()[k] >= r_cut {
                s.mark_void(k);
                beyond_cutoff += 1;
            }
        }
        owned = Some(s);
        cutoff = Some(r_cut);
    }
    let (scan, voids) = fill_voids(owned.as_ref().unwrap_or(scan), opts.voids).map_err(|e| match e {
        VoidError::Scan(s) => ReconstructError::Scan(s),
        other => ReconstructError::Voids(other),
    })?;
    if let (Some(r_cut), VoidPolicy::Constant(radius)) = (cutoff, opts.voids) {
        if voids.filled > 0 && radius >= r_cut {
            return Err(ReconstructError::ConstantBeyondCutoff { radius, cutoff: r_cut });
        }
    }
    let placement = scan.placement()?;
    let span = opts.kind.span_steps(placement.grid.sampling()) * placement.theta_step_deg;
    if span >= 180.0 {
        return Err(ScanError::WideCell { step_deg: placement.theta_step_deg, cell_span_deg: span }.into());
    }
    let mut regions = None;
    let topology = match (&opts.watermark, opts.kind) {
        (Some(payload), MeshKind::Hex) => Topology::watermarked(placement.grid, payload)?,
        (Some(_), _) => return Err(ReconstructError::WatermarkKind { kind: opts.kind.name() }),
        (None, MeshKind::Mixed) => {
            let map = match &opts.regions {
                Some(Regions::Map(m)) => m.clone(),
                Some(Regions::HexBelowCurvature(t)) if t.is_finite() && *t >= 0.0 => crate::geometry::curvature_regions(scan.radii(), &placement, *t),
                Some(Regions::HexBelowCurvature(t)) => return Err(ReconstructError::BadThreshold { value: *t }),
                None => return Err(ReconstructError::NoRegions),
            };
            let t = Topology::mixed(placement.grid, &map)?;
            regions = Some(map);
            t
        }
        (None, kind) => Topology::new(placement.grid, kind)?,
    };
    let mut warnings = Vec::new();
    if let (Some(c), true) = (cutoff, beyond_cutoff > 0) {
        warnings.push(Warning::BeyondCutoff { samples: beyond_cutoff, cutoff: c });
    }
    let threshold = opts.void_fill_warning.unwrap_or(0.25);
    let samples = scan.rows() * scan.cols();
    if voids.filled as f64 > threshold * samples as f64 {
        warnings.push(Warning::VoidsFilled { filled: voids.filled, samples, threshold });
    }
    Ok(Prepared { scan, voids, placement, topology, regions, cutoff, beyond_cutoff, warnings })
}

/// Reconstructs the solid of a scan.
pub fn reconstruct(scan: &Scan, opts: &ReconstructOptions) -> Result<Reconstruction, ReconstructError> {
    let given = scan;
    let Prepared { scan, voids, placement, topology, regions, cutoff, beyond_cutoff, mut warnings } = prepare(scan, opts)?;
    let frame = CylFrame::new(&placement);
    // Scene mode is the cut-off cylinder minus the object solid: one code path for both.
    let grid = placement.grid;
    // Misses as empty rays, and dropouts as the caller asks: the radius that closes or opens
    // the interval there.
    let mut carved = None;
    let mut dropouts_set = None;
    let mut radii = std::borrow::Cow::Borrowed(scan.radii());
    if let Misses::Empty(Some(m)) = &opts.misses {
        if m.len() != given.rows() * given.cols() {
            return Err(ReconstructError::MissMask { len: m.len(), samples: given.rows() * given.cols() });
        }
    }
    let empty_r = match opts.mode {
        Mode::Object => 0.0,
        Mode::Scene => cutoff.unwrap_or(0.0),
    };
    let dropout_r = match opts.dropouts {
        Dropouts::Fill => None,
        Dropouts::Empty => Some(empty_r),
        Dropouts::Full { reach } if opts.mode == Mode::Object && reach.is_finite() && reach > 0.0 => Some(reach),
        Dropouts::Full { reach } => return Err(ReconstructError::FullDropouts { mode: opts.mode.name(), reach }),
    };
    if matches!(opts.misses, Misses::Empty(_)) || dropout_r.is_some() {
        let (gc, cols) = (given.cols(), scan.cols());
        let r = radii.to_mut();
        let (mut n, mut d) = (0, 0);
        for (k, rk) in r.iter_mut().enumerate() {
            let g = (k / cols + voids.trimmed_bottom) * gc + k % cols + voids.trimmed_left;
            let void = given.status()[g] == SampleStatus::Void;
            let miss = match &opts.misses {
                Misses::Fill => false,
                Misses::Empty(Some(m)) => m[g],
                Misses::Empty(None) => void,
            };
            if miss {
                *rk = empty_r;
                n += 1;
            } else if let (true, Some(dr)) = (void, dropout_r) {
                *rk = dr;
                d += 1;
            }
        }
        if matches!(opts.misses, Misses::Empty(_)) {
            carved = Some(n);
        }
        if dropout_r.is_some() {
            dropouts_set = Some(d);
        }
        // The fill warning counts what was invented: misses are measured (as empty), and
        // dropouts given a value are not guessed.
        let threshold = opts.void_fill_warning.unwrap_or(0.25);
        warnings.retain(|w| !matches!(w, Warning::VoidsFilled { .. }));
        let filled = voids.filled.saturating_sub(n + d);
        let samples = scan.rows() * scan.cols();
        if filled as f64 > threshold * samples as f64 {
            warnings.push(Warning::VoidsFilled { filled, samples, threshold });
        }
    }
    let radii: &[f64] = &radii;
    let solid = match (opts.mode, cutoff, opts.shell) {
        (Mode::Object, _, None) => IntervalSolid::object(grid, radii)?,
        (Mode::Object, _, Some(t)) => IntervalSolid::object(grid, radii)?.shell_outer(t)?,
        (Mode::Scene, Some(r_cut), None) => IntervalSolid::scene(grid, radii, r_cut)?,
        (Mode::Scene, _, Some(t)) => {
            if !(t.is_finite() && t > 0.0) {
                return Err(IntervalError::BadThickness { what: "shell thickness", value: t }.into());
            }
            if carved.is_some() {
                return Err(ReconstructError::MissesInRelief);
            }
            IntervalSolid::band(grid, radii, &radii.iter().map(|&r| r + t).collect::<Vec<_>>())?
        }
        (Mode::Scene, None, None) => unreachable!("scene mode always has a cut-off"),
    };
    if (carved.is_some() || dropouts_set.is_some()) && solid.is_empty() {
        return Err(ReconstructError::NothingHit);
    }
    let mesh = solid.assemble(&topology, &frame, scan.rgb(), &SolidOptions { cap: opts.cap })?;
    let report = analyze_with(&mesh, &gate_analysis(opts.kind));
    gate(&report, opts.kind)?;
    // Hexagons fan around their centre samples when triangulated, which is another surface
    // than the polygons' fan convention: measure it too, and check it.
    let triangulated = if mesh.has_centred_faces() {
        let t = analyze_with(&mesh.triangulated(), &gate_analysis(opts.kind));
        gate(&t, opts.kind)?;
        Triangulated { triangles: t.faces, volume: t.volume, area: t.area }
    } else {
        Triangulated { triangles: report.triangles, volume: report.volume, area: report.area }
    };
    Ok(Reconstruction { scan, placement, topology, mesh, report, voids, mode: opts.mode, cutoff, beyond_cutoff, triangulated, regions, warnings, misses_empty: carved, dropouts_set, solid })
}
