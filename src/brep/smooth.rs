//! The smooth B-rep of a reconstruction: its measured sheet fitted by a cubic B-spline surface
//! over `(θ, z)` ([`super::bspline`]), closed into a solid by planar faces (and, in scene mode,
//! the cut-off cylinder as an exact rational surface), as truck topology with shared edges and
//! vertices, ready for [`crate::io::step`].
//!
//! Layout, with `a` the first column's angle:
//! - full turn: the sheet is periodic in `θ` and cut at the knot nearest `a + π` into two
//!   faces (truck refuses a face whose loop runs along a seam edge twice), joined by two seam
//!   edges; object mode closes it with two planar caps bounded by the bottom and top rows'
//!   iso-curves; scene mode adds the cylinder (also two faces) and two annular caps with the
//!   sheet's iso-curves as inner loops;
//! - sector: one clamped sheet face whose end control columns are the end samples' points, so
//!   its boundary iso-curves at `θ0` and `θ1` lie in the wall half-planes; object mode adds the
//!   two caps and two walls through the axis segment, scene mode the cylinder, caps and walls
//!   between the sheet and the cylinder.
//!
//! Every boundary edge is exactly an iso-curve of the faces it bounds (the end rows and
//! columns of clamped control nets), loops wind counter-clockwise about the outward normal and
//! every face has the same sense as its surface: the scene-mode sheet, whose outward side faces
//! the axis, is written with `u` and `v` swapped instead of as a reversed face.

use super::bspline::{deviation, enclosed_volume, fit_sheet, Deviation, Patch, Samples, Sheet, SingularFit, MAX_DEGREE};
use crate::geometry::CylFrame;
use crate::grid::{Closure, Sampling};
use crate::pipeline::Reconstruction;
use crate::solid::{Inner, Mode};
use truck_modeling::{BSplineCurve, BSplineSurface, Curve, KnotVec, Line, NurbsCurve, NurbsSurface, Plane, Point3, Surface, Vector4};
use truck_topology::compress::{CompressedEdge, CompressedEdgeIndex, CompressedFace, CompressedShell, CompressedSolid};
use truck_topology::shell::ShellCondition;

/// How the sheet is fitted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmoothOptions {
    /// Control net `(rows, cols)`: rows along the axis, columns around it (on a full turn the
    /// period's distinct columns; each half-turn face carries `cols / 2 + degree` of them).
    /// Default `None`: [`default_net`] of the scan's size.
    pub net: Option<(usize, usize)>,
    /// Largest radial deviation allowed between the surface and the samples. The net grows by
    /// half in both directions until the fit holds it, up to `max_net`. Default `None`: the
    /// net is fitted once and its deviation reported.
    pub tolerance: Option<f64>,
    /// The finest net tolerance refinement may reach (each also capped by the samples).
    /// Default `(400, 800)`: four times the 200 × 400 net whose STEP is ~8 MB and which OCCT
    /// reads in ~1 s; beyond it a smooth file stops being small (~100 bytes per control point).
    pub max_net: (usize, usize),
    /// Polynomial degree in both directions, 1 to 5. Default 3: cubic, curvature-continuous,
    /// what CAD systems expect of a free-form surface.
    pub degree: usize,
    /// Smoothing weights tried, in order, when the plain least-squares normal equations are
    /// numerically singular (a net close to the sample count: measured on fran_cut's rows at a
    /// net of as many rows as samples). Default `[1e-10, 1e-8, 1e-6]`: relative to the normal
    /// matrix's largest entry, far below what changes a well-posed fit, enough to make a
    /// near-interpolating one definite.
    pub fallback_smoothing: [f64; 3],
}

impl Default for SmoothOptions {
    fn default() -> Self {
        SmoothOptions { net: None, tolerance: None, max_net: (400, 800), degree: 3, fallback_smoothing: [1e-10, 1e-8, 1e-6] }
    }
}

/// The default control net of a `rows × cols` scan: a tenth of the samples each way (at least
/// 8 × 16), then scaled down evenly to at most 80,000 control points. A tenth keeps the fit
/// of a smooth surface well below scanner noise while the file stays ~100 times smaller
/// than the samples; 80,000 points make a STEP file of ~8 MB.
pub fn default_net(rows: usize, cols: usize) -> (usize, usize) {
    let (mut r, mut c) = (rows.div_ceil(10).max(8).min(rows), cols.div_ceil(10).max(16).min(cols));
    let budget = 80_000.0;
    if (r * c) as f64 > budget {
        let k = (budget / (r * c) as f64).sqrt();
        r = ((r as f64 * k).floor() as usize).max(8);
        c = ((c as f64 * k).floor() as usize).max(16);
    }
    (r, c)
}

/// How well the surface fits, and what it encloses.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Fit {
    /// The control net `(rows, cols)` used.
    pub net: (usize, usize),
    /// Largest radial deviation of the surface from the samples (along each sample's ray).
    pub max_dev: f64,
    /// Root mean square radial deviation.
    pub rms_dev: f64,
    /// Sample `(row, column)` of the largest deviation.
    pub max_at: (usize, usize),
    /// Volume of the B-rep solid (exact quadrature of the fitted surfaces).
    pub volume: f64,
    /// Nets fitted before this one (tolerance refinement).
    pub refinements: usize,
    /// Control points of the sheet's faces as written (the seam columns count twice).
    pub control_points: usize,
    /// Relative weight of the first-difference smoothing the fit needed (0: plain least
    /// squares; see [`SmoothOptions::fallback_smoothing`]).
    pub smoothing: f64,
}

/// The smooth B-rep and its fit.
#[derive(Clone, Debug)]
pub struct SmoothBrep {
    /// The solid: one closed shell, checked with truck's shell condition.
    pub solid: CompressedSolid<Point3, Curve, Surface>,
    /// Fit figures.
    pub fit: Fit,
}

/// Why a smooth B-rep was not made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SmoothError {
    /// The solid is not one sheet against the axis or the cut-off cylinder.
    #[error("smooth STEP needs a solid bounded by one measured sheet (object or scene mode); {what} is not supported: use faceted STEP")]
    Unsupported {
        /// What the solid is.
        what: &'static str,
    },
    /// Interlaced sectors have ragged ends (odd rows reach half a step further).
    #[error("smooth STEP of an interlaced sector is not supported (its odd rows end half a step past the wall): use faceted STEP")]
    InterlacedSector,
    /// The degree is outside 1..=5.
    #[error("B-spline degree {degree} is not supported (1 to {max})")]
    BadDegree {
        /// Degree asked for.
        degree: usize,
        /// Highest supported.
        max: usize,
    },
    /// The net does not fit the scan.
    #[error("control net {rows}x{cols} is outside {min_rows}x{min_cols} .. {max_rows}x{max_cols} for this scan (the net may not exceed the samples, and needs enough points for the degree)")]
    BadNet {
        /// Rows asked for.
        rows: usize,
        /// Columns asked for.
        cols: usize,
        /// Fewest rows.
        min_rows: usize,
        /// Fewest columns.
        min_cols: usize,
        /// Most rows (the scan's).
        max_rows: usize,
        /// Most columns (the scan's).
        max_cols: usize,
    },
    /// The tolerance is not a positive length.
    #[error("the smooth-fit tolerance must be a positive length, got {value}")]
    BadTolerance {
        /// Value given.
        value: f64,
    },
    /// Refinement reached the largest net without meeting the tolerance.
    #[error("the smooth fit deviates up to {max_dev:e} from the samples at the largest net {rows}x{cols} (tolerance {tolerance:e}): raise --max-net, loosen the tolerance, or smooth the scan first (noise and spikes cannot be fitted by a smooth surface)")]
    ToleranceNotMet {
        /// Tolerance asked for.
        tolerance: f64,
        /// Deviation reached.
        max_dev: f64,
        /// Rows of the last net.
        rows: usize,
        /// Columns of the last net.
        cols: usize,
    },
    /// The fitted surface reaches the axis or turns back in angle, so it bounds no solid.
    #[error("the fitted surface is not star-shaped about the axis near sample (row {i}, column {j}) (radius {min_radius:e}, angular speed {min_angular_speed:e}): radii near zero or jumps the net cannot follow; use faceted STEP or a finer net")]
    NotStarShaped {
        /// Row of the sample nearest the axis or to turning back.
        i: usize,
        /// Its column.
        j: usize,
        /// Smallest surface radius on a sample ray.
        min_radius: f64,
        /// Smallest `dθ/du` at the samples.
        min_angular_speed: f64,
    },
    /// The least-squares system failed (an internal error).
    #[error(transparent)]
    Singular(#[from] SingularFit),
    /// truck refused the B-rep (an internal error: please report it with the input).
    #[error("internal error: truck refused the smooth B-rep: {0}")]
    Topology(String),
}

/// The sheet's samples, in the reconstruction's axis frame.
struct SheetData {
    rows: usize,
    cols: usize,
    radii: Vec<f64>,
    xy: Vec<[f64; 2]>,
    z: Vec<f64>,
    theta_even: Vec<f64>,
    theta_odd: Vec<f64>,
    interlaced: bool,
    full: bool,
    /// Scene mode: the cut-off radius.
    cutoff: Option<f64>,
    frame: CylFrame,
}

impl SheetData {
    fn of(rec: &Reconstruction) -> Result<SheetData, SmoothError> {
        if rec.solid().layers().len() != 1 {
            return Err(SmoothError::Unsupported { what: "a solid of several layers" });
        }
        let p = &rec.placement;
        let g = p.grid;
        let iv = rec.intervals();
        let (radii, cutoff) = match (rec.mode, iv.inner, rec.cutoff) {
            (Mode::Object, Inner::Axis, _) => (iv.outer.to_vec(), None),
            (Mode::Scene, Inner::Radii(lo), Some(r)) if iv.outer.iter().all(|&h| h == r) => (lo.to_vec(), Some(r)),
            _ => return Err(SmoothError::Unsupported { what: "a hollow shell (two measured sheets)" }),
        };
        let (rows, cols) = (g.rows(), g.cols());
        let interlaced = g.sampling() == Sampling::Interlaced;
        let full = g.closure() == Closure::FullTurn;
        if interlaced && !full {
            return Err(SmoothError::InterlacedSector);
        }
        let frame = CylFrame::new(p);
        let xy = (0..rows * cols)
            .map(|k| {
                let q = frame.point(k / cols, k % cols, radii[k]);
                [q[0], q[1]]
            })
            .collect();
        // Unreduced angles, so the parameter grows monotonically across 360°.
        let t0 = p.theta0_deg;
        let theta = |s: f64| -> Vec<f64> { (0..cols).map(|j| (t0 + (j as f64 + s) * p.theta_step_deg).to_radians()).collect() };
        let theta_even = theta(0.0);
        let theta_odd = if interlaced { theta(0.5) } else { theta_even.clone() };
        let z = (0..rows).map(|i| frame.z(i)).collect();
        Ok(SheetData { rows, cols, radii, xy, z, theta_even, theta_odd, interlaced, full, cutoff, frame })
    }
    fn samples(&self) -> Samples<'_> {
        Samples {
            rows: self.rows,
            cols: self.cols,
            radii: &self.radii,
            xy: &self.xy,
            z: &self.z,
            theta_even: &self.theta_even,
            theta_odd: if self.interlaced { &self.theta_odd } else { &self.theta_even },
            period_start: self.full.then_some(self.theta_even[0]),
        }
    }
    /// Fewest and most net rows and columns.
    fn net_bounds(&self, degree: usize) -> ((usize, usize), (usize, usize)) {
        let min_cols = if self.full { (2 * degree + 2).max(4) } else { degree + 2 };
        ((degree + 1, min_cols), (self.rows, self.cols))
    }
}

/// Fits the reconstruction's measured sheet and builds the closed smooth B-rep.
pub fn smooth_solid(rec: &Reconstruction, opts: &SmoothOptions) -> Result<SmoothBrep, SmoothError> {
    let data = SheetData::of(rec)?;
    let (sheet, mut fit) = fit_data(&data, opts)?;
    let solid = build(&data, &sheet, &mut fit)?;
    Ok(SmoothBrep { solid, fit })
}

/// Fits the sheet (refining the net to the tolerance), checks it bounds a solid, and measures it.
fn fit_data(data: &SheetData, opts: &SmoothOptions) -> Result<(Sheet, Fit), SmoothError> {
    let p = opts.degree;
    if !(1..=MAX_DEGREE).contains(&p) {
        return Err(SmoothError::BadDegree { degree: p, max: MAX_DEGREE });
    }
    if let Some(t) = opts.tolerance {
        if !(t.is_finite() && t > 0.0) {
            return Err(SmoothError::BadTolerance { value: t });
        }
    }
    let ((min_r, min_c), (max_r, max_c)) = data.net_bounds(p);
    let bad = |(rows, cols): (usize, usize)| SmoothError::BadNet { rows, cols, min_rows: min_r, min_cols: min_c, max_rows: max_r, max_cols: max_c };
    if data.rows < min_r || data.cols < min_c {
        return Err(bad((data.rows, data.cols)));
    }
    let mut net = opts.net.unwrap_or_else(|| default_net(data.rows, data.cols));
    if net.0 < min_r || net.1 < min_c || net.0 > max_r || net.1 > max_c {
        return Err(bad(net));
    }
    let cap = (opts.max_net.0.clamp(net.0, max_r), opts.max_net.1.clamp(net.1, max_c));
    let samples = data.samples();
    let mut refinements = 0;
    let (sheet, dev, smoothing) = loop {
        // Plain least squares; where its normal equations are numerically singular (a net
        // close to the samples), the smallest smoothing that makes them definite.
        let (sheet, smoothing) = match fit_sheet(&samples, p, net.0, net.1, 0.0) {
            Ok(s) => (s, 0.0),
            Err(e) => opts.fallback_smoothing.iter().find_map(|&w| fit_sheet(&samples, p, net.0, net.1, w).ok().map(|s| (s, w))).ok_or(e)?,
        };
        let dev = deviation(&sheet, &samples);
        match opts.tolerance {
            Some(t) if dev.max > t => {
                if net == cap {
                    return Err(SmoothError::ToleranceNotMet { tolerance: t, max_dev: dev.max, rows: net.0, cols: net.1 });
                }
                let grow = |n: usize, c: usize| (n + n.div_ceil(2)).min(c);
                net = (grow(net.0, cap.0), grow(net.1, cap.1));
                refinements += 1;
            }
            _ => break (sheet, dev, smoothing),
        }
    };
    star_shaped(&dev)?;
    let inner = enclosed_volume(&sheet);
    let volume = match data.cutoff {
        None => inner,
        Some(r) => {
            let (a, b) = sheet.u.domain();
            0.5 * r * r * (b - a) * (data.z[data.rows - 1] - data.z[0]) - inner
        }
    };
    let fit = Fit { net, max_dev: dev.max, rms_dev: dev.rms, max_at: dev.at, volume, refinements, control_points: 0, smoothing };
    Ok((sheet, fit))
}

fn star_shaped(d: &Deviation) -> Result<(), SmoothError> {
    if d.min_radius > 0.0 && d.min_angular_speed > 0.0 {
        Ok(())
    } else {
        Err(SmoothError::NotStarShaped { i: d.least_star_at.0, j: d.least_star_at.1, min_radius: d.min_radius, min_angular_speed: d.min_angular_speed })
    }
}

fn pt(c: [f64; 3]) -> Point3 {
    Point3::new(c[0], c[1], c[2])
}

/// The shell under construction: vertices, edges and faces by index.
#[derive(Default)]
struct Builder {
    vertices: Vec<Point3>,
    edges: Vec<CompressedEdge<Curve>>,
    faces: Vec<CompressedFace<Surface>>,
}

impl Builder {
    fn vertex(&mut self, p: [f64; 3]) -> usize {
        self.vertices.push(pt(p));
        self.vertices.len() - 1
    }
    fn edge(&mut self, from: usize, to: usize, curve: Curve) -> usize {
        self.edges.push(CompressedEdge { vertices: (from, to), curve });
        self.edges.len() - 1
    }
    fn line(&mut self, from: usize, to: usize) -> usize {
        let (a, b) = (self.vertices[from], self.vertices[to]);
        self.edge(from, to, Curve::Line(Line(a, b)))
    }
    /// A face with the sense of its surface; loops as `(edge, forward)`, counter-clockwise
    /// about the outward normal (inner loops clockwise).
    fn face(&mut self, surface: Surface, loops: &[&[(usize, bool)]]) {
        let boundaries = loops.iter().map(|l| l.iter().map(|&(index, orientation)| CompressedEdgeIndex { index, orientation }).collect()).collect();
        self.faces.push(CompressedFace { boundaries, orientation: true, surface });
    }
}

/// Reverses a loop (the same edges walked the other way).
fn reversed(l: &[(usize, bool)]) -> Vec<(usize, bool)> {
    l.iter().rev().map(|&(e, f)| (e, !f)).collect()
}

/// A sheet piece as a truck surface; `swap` exchanges `u` and `v` (flipping its normal).
fn sheet_surface(pc: &Patch, swap: bool) -> Surface {
    let (uk, vk) = (KnotVec::from(pc.u_knots.clone()), KnotVec::from(pc.v_knots.clone()));
    let grid: Vec<Vec<Point3>> = pc.ctrl.iter().map(|c| c.iter().map(|&p| pt(p)).collect()).collect();
    if swap {
        let nv = grid[0].len();
        let t: Vec<Vec<Point3>> = (0..nv).map(|l| grid.iter().map(|c| c[l]).collect()).collect();
        Surface::BSplineSurface(BSplineSurface::new((vk, uk), t))
    } else {
        Surface::BSplineSurface(BSplineSurface::new((uk, vk), grid))
    }
}

/// The iso-curve `v = start` (`end = false`) or `v = end` of a piece: its first or last
/// control row over the `u` knots.
fn iso_row(pc: &Patch, end: bool) -> Curve {
    let l = if end { pc.ctrl[0].len() - 1 } else { 0 };
    Curve::BSplineCurve(BSplineCurve::new(KnotVec::from(pc.u_knots.clone()), pc.ctrl.iter().map(|c| pt(c[l])).collect()))
}

/// The iso-curve `u = start` or `u = end` of a piece: its first or last control column.
fn iso_col(pc: &Patch, end: bool) -> Curve {
    let c = if end { &pc.ctrl[pc.ctrl.len() - 1] } else { &pc.ctrl[0] };
    Curve::BSplineCurve(BSplineCurve::new(KnotVec::from(pc.v_knots.clone()), c.iter().map(|&p| pt(p)).collect()))
}

/// The cut-off cylinder between angles `a < b` (radians) as an exact rational surface:
/// quadratic arcs of at most 90° (Piegl & Tiller A7.1), linear in `z`. The arc's ends are the
/// given points (as the frame placed them), so vertices match bit for bit.
struct Arc {
    knots: Vec<f64>,
    /// `(x, y, weight)`.
    ctrl: Vec<[f64; 3]>,
}

fn arc(a: f64, b: f64, radius: f64, start: [f64; 2], end: [f64; 2]) -> Arc {
    let segs = ((b - a) / std::f64::consts::FRAC_PI_2 - 1e-9).ceil().max(1.0) as usize;
    let d = (b - a) / segs as f64;
    let w = (0.5 * d).cos();
    let mut knots = vec![a; 3];
    let mut ctrl = vec![[start[0], start[1], 1.0]];
    for s in 0..segs {
        let t0 = a + s as f64 * d;
        let tm = t0 + 0.5 * d;
        let r = radius / w;
        ctrl.push([r * tm.cos(), r * tm.sin(), w]);
        if s + 1 == segs {
            ctrl.push([end[0], end[1], 1.0]);
            knots.extend([b; 3]);
        } else {
            let t1 = t0 + d;
            ctrl.push([radius * t1.cos(), radius * t1.sin(), 1.0]);
            knots.extend([t1; 2]);
        }
    }
    Arc { knots, ctrl }
}

fn hom(c: [f64; 3], z: f64) -> Vector4 {
    let w = c[2];
    Vector4::new(c[0] * w, c[1] * w, z * w, w)
}

fn cylinder_surface(arc: &Arc, z0: f64, z1: f64) -> Surface {
    let grid = arc.ctrl.iter().map(|&c| vec![hom(c, z0), hom(c, z1)]).collect();
    Surface::NurbsSurface(NurbsSurface::new(BSplineSurface::new((KnotVec::from(arc.knots.clone()), KnotVec::from(vec![z0, z0, z1, z1])), grid)))
}

fn arc_curve(arc: &Arc, z: f64) -> Curve {
    Curve::NurbsCurve(NurbsCurve::new(BSplineCurve::new(KnotVec::from(arc.knots.clone()), arc.ctrl.iter().map(|&c| hom(c, z)).collect())))
}

/// A plane through `o` whose normal is `e1 × e2`.
fn plane(o: [f64; 3], e1: [f64; 3], e2: [f64; 3]) -> Surface {
    let add = |e: [f64; 3]| Point3::new(o[0] + e[0], o[1] + e[1], o[2] + e[2]);
    Surface::Plane(Plane::new(pt(o), add(e1), add(e2)))
}

/// Corner edges and vertices of one sheet piece: bottom and top rows, start and end columns.
#[derive(Clone, Copy)]
struct Rim {
    bottom: usize,
    top: usize,
    start: usize,
    end: usize,
}

impl Rim {
    /// The piece's loop counter-clockwise about `S_u × S_v` (away from the axis).
    fn outward(&self) -> [(usize, bool); 4] {
        [(self.bottom, true), (self.end, true), (self.top, false), (self.start, false)]
    }
}

/// Builds the B-rep of a fitted sheet and checks it with truck.
fn build(data: &SheetData, sheet: &Sheet, fit: &mut Fit) -> Result<CompressedSolid<Point3, Curve, Surface>, SmoothError> {
    let (a, b) = sheet.u.domain();
    let (z0, z1) = (data.z[0], data.z[data.rows - 1]);
    let cuts = if data.full { vec![a, sheet.half_turn_cut(), b] } else { vec![a, b] };
    let pieces = sheet.pieces(&cuts);
    fit.control_points = pieces.iter().map(|pc| pc.ctrl.len() * pc.ctrl[0].len()).sum();
    let scene = data.cutoff;
    let mut bld = Builder::default();
    // Sheet corners: piece k starts at column-start vertices (bottom, top) of index k.
    let corner = |pc: &Patch, end_u: bool, end_v: bool| -> [f64; 3] {
        let c = if end_u { &pc.ctrl[pc.ctrl.len() - 1] } else { &pc.ctrl[0] };
        if end_v {
            c[c.len() - 1]
        } else {
            c[0]
        }
    };
    let np = pieces.len();
    let mut starts = Vec::new(); // (bottom vertex, top vertex) at each piece's start
    for pc in &pieces {
        starts.push((bld.vertex(corner(pc, false, false)), bld.vertex(corner(pc, false, true))));
    }
    let ends: Vec<(usize, usize)> = if data.full {
        (0..np).map(|k| starts[(k + 1) % np]).collect()
    } else {
        vec![(bld.vertex(corner(&pieces[0], true, false)), bld.vertex(corner(&pieces[0], true, true)))]
    };
    // Column edges: one per start (shared with the previous piece's end on a full turn).
    let mut start_cols = Vec::new();
    for (k, pc) in pieces.iter().enumerate() {
        start_cols.push(bld.edge(starts[k].0, starts[k].1, iso_col(pc, false)));
    }
    let end_cols: Vec<usize> = if data.full { (0..np).map(|k| start_cols[(k + 1) % np]).collect() } else { vec![bld.edge(ends[0].0, ends[0].1, iso_col(&pieces[0], true))] };
    let rims: Vec<Rim> = pieces
        .iter()
        .enumerate()
        .map(|(k, pc)| {
            let bottom = bld.edge(starts[k].0, ends[k].0, iso_row(pc, false));
            let top = bld.edge(starts[k].1, ends[k].1, iso_row(pc, true));
            Rim { bottom, top, start: start_cols[k], end: end_cols[k] }
        })
        .collect();
    // Sheet faces.
    for (pc, rim) in pieces.iter().zip(&rims) {
        match scene {
            None => bld.face(sheet_surface(pc, false), &[&rim.outward()]),
            Some(_) => bld.face(sheet_surface(pc, true), &[&reversed(&rim.outward())]),
        }
    }
    let (ez, up, down) = ([0.0, 0.0, 1.0], [0.0, 0.0, z1], [0.0, 0.0, z0]);
    let (ex, ey) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
    let (top_plane, bottom_plane) = (plane(up, ex, ey), plane(down, ey, ex));
    // Angle directions of the two walls (sectors), as the frame places the end columns.
    let dir = |j: usize| -> [f64; 3] {
        let q = data.frame.point(0, j, 1.0);
        [q[0], q[1], 0.0]
    };
    match (data.full, scene) {
        (true, None) => {
            // Caps: the rows' iso-curves, counter-clockwise seen from above on top.
            let top: Vec<_> = rims.iter().map(|r| (r.top, true)).collect();
            bld.face(top_plane, &[&top]);
            let bottom: Vec<_> = rims.iter().rev().map(|r| (r.bottom, false)).collect();
            bld.face(bottom_plane, &[&bottom]);
        }
        (false, None) => {
            let rim = rims[0];
            let (c00, c01) = starts[0];
            let (c10, c11) = ends[0];
            let ob = bld.vertex(down);
            let ot = bld.vertex(up);
            let axis = bld.line(ob, ot);
            let (rb0, rb1, rt0, rt1) = (bld.line(ob, c00), bld.line(ob, c10), bld.line(ot, c01), bld.line(ot, c11));
            bld.face(top_plane, &[&[(rt0, true), (rim.top, true), (rt1, false)]]);
            bld.face(bottom_plane, &[&[(rb1, true), (rim.bottom, false), (rb0, false)]]);
            let (d0, d1) = (dir(0), dir(data.cols - 1));
            // Wall at θ1: normal +e_θ = e_z × e_ρ; wall at θ0: normal e_ρ × e_z.
            bld.face(plane(down, ez, d1), &[&[(axis, true), (rt1, true), (rim.end, false), (rb1, false)]]);
            bld.face(plane(down, d0, ez), &[&[(axis, false), (rb0, true), (rim.start, true), (rt0, false)]]);
        }
        (full, Some(r)) => {
            // The cut-off cylinder: one rational face per sheet piece, over the same angles.
            let at = |j: usize| -> [f64; 2] {
                let q = data.frame.point(0, j, r);
                [q[0], q[1]]
            };
            let mut arcs = Vec::new();
            for k in 0..np {
                let (lo, hi) = (cuts[k], cuts[k + 1]);
                let start = if k == 0 { at(0) } else { [r * lo.cos(), r * lo.sin()] };
                let end = if k + 1 < np {
                    [r * hi.cos(), r * hi.sin()]
                } else if full {
                    at(0)
                } else {
                    at(data.cols - 1)
                };
                arcs.push(arc(lo, hi, r, start, end));
            }
            let wstart: Vec<(usize, usize)> = arcs.iter().map(|ar| (bld.vertex([ar.ctrl[0][0], ar.ctrl[0][1], z0]), bld.vertex([ar.ctrl[0][0], ar.ctrl[0][1], z1]))).collect();
            let wend: Vec<(usize, usize)> = if full {
                (0..np).map(|k| wstart[(k + 1) % np]).collect()
            } else {
                let e = arcs[0].ctrl[arcs[0].ctrl.len() - 1];
                vec![(bld.vertex([e[0], e[1], z0]), bld.vertex([e[0], e[1], z1]))]
            };
            let lstart: Vec<usize> = wstart.iter().map(|&(p, q)| bld.line(p, q)).collect();
            let lend: Vec<usize> = if full { (0..np).map(|k| lstart[(k + 1) % np]).collect() } else { vec![bld.line(wend[0].0, wend[0].1)] };
            let crims: Vec<Rim> = arcs
                .iter()
                .enumerate()
                .map(|(k, ar)| {
                    let bottom = bld.edge(wstart[k].0, wend[k].0, arc_curve(ar, z0));
                    let top = bld.edge(wstart[k].1, wend[k].1, arc_curve(ar, z1));
                    Rim { bottom, top, start: lstart[k], end: lend[k] }
                })
                .collect();
            for (ar, rim) in arcs.iter().zip(&crims) {
                bld.face(cylinder_surface(ar, z0, z1), &[&rim.outward()]);
            }
            if full {
                // Annular caps: the circle outside, the sheet's rows as the hole.
                let outer: Vec<_> = crims.iter().map(|r| (r.top, true)).collect();
                let hole: Vec<_> = rims.iter().rev().map(|r| (r.top, false)).collect();
                bld.face(top_plane, &[&outer, &hole]);
                let outer: Vec<_> = crims.iter().rev().map(|r| (r.bottom, false)).collect();
                let hole: Vec<_> = rims.iter().map(|r| (r.bottom, true)).collect();
                bld.face(bottom_plane, &[&outer, &hole]);
            } else {
                let (s, c) = (rims[0], crims[0]);
                let (rb0, rb1) = (bld.line(starts[0].0, wstart[0].0), bld.line(ends[0].0, wend[0].0));
                let (rt0, rt1) = (bld.line(starts[0].1, wstart[0].1), bld.line(ends[0].1, wend[0].1));
                bld.face(top_plane, &[&[(c.top, true), (rt1, false), (s.top, false), (rt0, true)]]);
                bld.face(bottom_plane, &[&[(c.bottom, false), (rb0, false), (s.bottom, true), (rb1, true)]]);
                let (d0, d1) = (dir(0), dir(data.cols - 1));
                bld.face(plane(down, ez, d1), &[&[(s.end, true), (rt1, true), (c.end, false), (rb1, false)]]);
                bld.face(plane(down, d0, ez), &[&[(rb0, true), (c.start, true), (rt0, false), (s.start, false)]]);
            }
        }
    }
    let solid = CompressedSolid { boundaries: vec![CompressedShell { vertices: bld.vertices, edges: bld.edges, faces: bld.faces }] };
    check(&solid)?;
    Ok(solid)
}

/// truck's own verdict: the compressed solid extracts (every loop closed and simple, the
/// shell closed) and its shell condition is `Closed`.
pub fn check(solid: &CompressedSolid<Point3, Curve, Surface>) -> Result<(), SmoothError> {
    let s = truck_topology::Solid::extract(solid.clone()).map_err(|e| SmoothError::Topology(e.to_string()))?;
    match s.boundaries().iter().map(|sh| sh.shell_condition()).find(|c| *c != ShellCondition::Closed) {
        None => Ok(()),
        Some(c) => Err(SmoothError::Topology(format!("shell condition {c:?}"))),
    }
}
