//! General Booleans between closed meshes: the one adapter to the general Boolean library
//! (`boolmesh`, pure Rust, MPL-2.0, after Manifold's algorithm); nothing else imports it.
//!
//! Solids that share no axis — scans taken about different axes, fragments, any closed mesh a
//! user brings — meet here. Same-axis operands keep the exact per-ray interval path
//! ([`super::interval`]). Both operands must be valid solids (graded by
//! [`super::validity::analyze_with`]) and so must the result: a failed Boolean is an error
//! naming the operand or the step, never a silent empty or partial mesh. An empty result (two
//! disjoint solids intersected, a solid less itself) is a value: [`BooleanResult::is_empty`].

use super::validity::{analyze_with, AnalyzeOptions, Condition, MeshReport};
use crate::mesh::{PolyList, PolyMesh};

/// The operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BooleanOp {
    /// Everything in either operand.
    Union,
    /// What both operands hold.
    Intersection,
    /// The first operand less the second.
    Difference,
}

impl BooleanOp {
    /// The name reports and the CLI use.
    pub fn name(self) -> &'static str {
        match self {
            BooleanOp::Union => "union",
            BooleanOp::Intersection => "intersect",
            BooleanOp::Difference => "subtract",
        }
    }
}

impl std::str::FromStr for BooleanOp {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "union" | "add" => Ok(BooleanOp::Union),
            "intersect" | "intersection" => Ok(BooleanOp::Intersection),
            "subtract" | "difference" => Ok(BooleanOp::Difference),
            _ => Err(format!("unknown Boolean operation {s:?} (union, intersect or subtract)")),
        }
    }
}

/// Which operand.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Operand {
    /// The first (`A`).
    First,
    /// The second (`B`).
    Second,
    /// Input `k` (0-based) of a merge of several solids.
    Input(usize),
}

impl std::fmt::Display for Operand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Operand::First => f.write_str("the first operand"),
            Operand::Second => f.write_str("the second operand"),
            Operand::Input(k) => write!(f, "input {}", k + 1),
        }
    }
}

/// How operands and results are checked.
#[derive(Clone, Debug)]
pub struct BooleanOptions {
    /// The grade each operand must reach. Default [`Condition::Solid`]: the library assumes
    /// closed, manifold, self-intersection-free inputs, and gives garbage for others.
    pub require: Condition,
    /// The checks' options (the self-intersection test included by default).
    pub analyze: AnalyzeOptions,
    /// Distance by which vertices at one position but of different index (parts of a solid
    /// that touch at a vertex or along an edge, kept apart by index as the interval assembly
    /// and Manifold write them) are pulled apart, each into its own faces, before the library
    /// call — the library welds equal positions, and the touching parts would then share an
    /// edge of four faces. Relative to the operand's bounding-box diagonal. Default 1e-5:
    /// far above the library's precision (~1e-15 relative) and above float32's (6e-8
    /// relative: STL and FreeCAD's mesh kernel store float32; at 1e-7 STL refused merges and
    /// FreeCAD split or dropped vertices of a knot merge), far below any scan's resolution
    /// (2 µm on a 200 mm part); a volume changes by about this times its touching edges'
    /// length squared.
    pub separate: f64,
    /// How far the second operand is first moved, relative to its bounding-box diagonal, when
    /// the library's result fails the check and the call is repeated (see [`run_checked`]; 0:
    /// never); the later tries move it about 100× and 1000× further ([`NUDGES`]). Default
    /// 1e-8, so at most ~1e-5: below any scan's resolution (2 µm on a 200 mm part), and a
    /// volume changes by at most about this times its area × diagonal. Measured: folds a few
    /// 1e-9 wide go at 1e-8; two scans about parallel axes, whose rows lie in the same planes,
    /// need 1e-6; a knot merged from refined poses needed the third or fourth try.
    pub nudge: f64,
}

impl Default for BooleanOptions {
    fn default() -> Self {
        BooleanOptions { require: Condition::Solid, analyze: AnalyzeOptions::default(), separate: 1e-5, nudge: 1e-8 }
    }
}

/// A Boolean that cannot be done, or whose result is not a solid.
#[derive(Debug, thiserror::Error)]
pub enum BooleanError {
    /// An operand is not a valid solid (a user-input error: repair it first).
    #[error("{which} is not a valid solid ({}; {} boundary edges, {} non-manifold edges, {} misoriented edges, {} pinched vertices, self-intersections {}): a Boolean needs closed, outward-oriented, manifold solids", .report.condition.name(), .report.boundary_edges, .report.non_manifold_edges, .report.misoriented_edges, .report.pinched_vertices, .report.self_intersections.map_or("not tested".to_string(), |n| n.to_string()))]
    NotSolid {
        /// Which operand.
        which: Operand,
        /// Its check.
        report: Box<MeshReport>,
    },
    /// The library refused or failed (its message).
    #[error("the {op} failed in the Boolean library: {message}")]
    Library {
        /// The operation.
        op: &'static str,
        /// What the library said.
        message: String,
    },
    /// The library returned a mesh that is not a valid solid (an internal error: report it
    /// with the inputs).
    #[error("the {op} result is not a valid solid ({}; {} boundary edges, {} non-manifold edges, {} pinched vertices, self-intersections {})", .report.condition.name(), .report.boundary_edges, .report.non_manifold_edges, .report.pinched_vertices, .report.self_intersections.map_or("not tested".to_string(), |n| n.to_string()))]
    Invalid {
        /// The operation.
        op: &'static str,
        /// The result's check.
        report: Box<MeshReport>,
    },
}

/// A Boolean's result: a triangle mesh and its check.
#[derive(Clone, Debug)]
pub struct BooleanResult {
    /// The result (triangles, outward; empty when nothing is left).
    pub mesh: PolyMesh,
    /// Its check ([`Condition::Empty`] when nothing is left).
    pub report: MeshReport,
    /// The operands' checks.
    pub operands: [MeshReport; 2],
    /// Library calls repeated with the second operand nudged ([`BooleanOptions::nudge`]).
    pub nudges: usize,
}

/// A result's volume: 0 when nothing is left (its report then grades it empty).
fn volume_of(mesh: &PolyMesh, report: &MeshReport) -> f64 {
    if mesh.faces.is_empty() {
        0.0
    } else {
        report.volume
    }
}

impl BooleanResult {
    /// Nothing is left (a value, not an error).
    pub fn is_empty(&self) -> bool {
        self.mesh.faces.is_empty()
    }
    /// The result's volume (0 when empty).
    pub fn volume(&self) -> f64 {
        volume_of(&self.mesh, &self.report)
    }
}

/// `a op b`, both checked first, the result checked after.
pub fn boolean(a: &PolyMesh, b: &PolyMesh, op: BooleanOp, opts: &BooleanOptions) -> Result<BooleanResult, BooleanError> {
    let check = |m: &PolyMesh, which: Operand| -> Result<MeshReport, BooleanError> {
        let r = analyze_with(m, &opts.analyze);
        if r.condition < opts.require || r.condition == Condition::Empty {
            return Err(BooleanError::NotSolid { which, report: Box::new(r) });
        }
        Ok(r)
    };
    let (ra, rb) = (check(a, Operand::First)?, check(b, Operand::Second)?);
    let (mesh, report, nudges) = run_checked(a, b, op, opts, &opts.analyze)?;
    Ok(BooleanResult { mesh, report, operands: [ra, rb], nudges })
}

/// Offsets of the second operand, as multiples of [`BooleanOptions::nudge`], tried in turn
/// when the library's result fails the check: none, then generic directions at about 1, 100,
/// 100 and 1000 times the nudge.
const NUDGES: [[f64; 3]; 5] = [[0.0; 3], [0.267, 0.535, 0.802], [-63.2, 31.1, -70.9], [41.1, -85.4, 31.8], [-512.0, -731.0, 452.0]];

/// The library call and the check of its result. The library is not exact where the operands
/// nearly coincide (a scan's row plane through another's faces): it can leave faces folded
/// over a few 1e-9 wide. When the result fails the check, the call is repeated with the
/// second operand moved by [`BooleanOptions::nudge`] × the bounding-box diagonal in a generic
/// direction, then further in others ([`NUDGES`], four moves at most); the result says how
/// many moves it took.
fn run_checked(a: &PolyMesh, b: &PolyMesh, op: BooleanOp, opts: &BooleanOptions, check: &AnalyzeOptions) -> Result<(PolyMesh, MeshReport, usize), BooleanError> {
    let mut last = None;
    let mut best = None;
    for (k, dir) in NUDGES.iter().enumerate() {
        if k > 0 && (opts.nudge.is_nan() || opts.nudge <= 0.0) {
            break;
        }
        let mut moved;
        let b = if k == 0 {
            b
        } else {
            moved = b.clone();
            let d = diagonal(&moved) * opts.nudge;
            for p in &mut moved.positions {
                *p = [p[0] + d * dir[0], p[1] + d * dir[1], p[2] + d * dir[2]];
            }
            &moved
        };
        let mesh = run(a, b, op, opts.separate)?;
        if mesh.faces.is_empty() {
            let report = analyze_with(&mesh, check);
            return Ok((mesh, report, k));
        }
        // The operands' bar, and never below a closed, manifold, outward mesh.
        let passes = |r: &MeshReport| r.condition >= opts.require.max(Condition::Outward) || (!check.self_intersection && r.condition >= Condition::Outward);
        // The library's slivers flipped away (each flip checked: see [`flip_slivers`]); else
        // the result as the library left it.
        let mut flipped = mesh.clone();
        let candidate = if flip_slivers(&mut flipped, &AnalyzeOptions::default()) == 0 {
            let report = analyze_with(&mesh, check);
            passes(&report).then_some((mesh, report))
        } else {
            let report = analyze_with(&flipped, check);
            if passes(&report) {
                Some((flipped, report))
            } else {
                let report = analyze_with(&mesh, check);
                if passes(&report) {
                    Some((mesh, report))
                } else {
                    last = Some(report);
                    None
                }
            }
        };
        if let Some((mut m, mut r)) = candidate {
            // A result with slivers left (flips skipped) passes, but the next nudge may give one
            // without: the best so far is kept, the first without slivers returned.
            let mut left = slivers(&m);
            if left > 0 {
                // Clusters of tiny triangles (bunched intersection points) have no flip that
                // helps: their shortest edges are welded, and the result kept if it passes.
                let mut welded = m.clone();
                collapse_degenerate(&mut welded, &AnalyzeOptions::default(), TINY_AREA);
                flip_slivers(&mut welded, &AnalyzeOptions::default());
                let welded = welded.compacted();
                let wr = analyze_with(&welded, check);
                let wl = slivers(&welded);
                if passes(&wr) && wl < left {
                    (m, r, left) = (welded, wr, wl);
                }
            }
            if left == 0 {
                return Ok((m, r, k));
            }
            if best.as_ref().is_none_or(|b: &(PolyMesh, MeshReport, usize, usize)| left < b.3) {
                best = Some((m, r, k, left));
            }
            continue;
        }
    }
    if let Some((m, r, k, _)) = best {
        return Ok((m, r, k));
    }
    Err(BooleanError::Invalid { op: op.name(), report: Box::new(last.expect("one try at least")) })
}

fn diagonal(m: &PolyMesh) -> f64 {
    let used = vec![true; m.positions.len()];
    super::validity::used_diagonal(&m.positions, &used)
}

/// A merge's result: the fold of the inputs by one operation, and the checks.
#[derive(Clone, Debug)]
pub struct MergeResult {
    /// The result (triangles, outward; empty when nothing is left).
    pub mesh: PolyMesh,
    /// Its check ([`Condition::Empty`] when nothing is left).
    pub report: MeshReport,
    /// Each input's check, in order.
    pub inputs: Vec<MeshReport>,
    /// The volume after each step, in the order of [`MergeResult::order`] (it stops early
    /// when an intersection or difference is empty).
    pub steps: Vec<f64>,
    /// The inputs (0-based) in the order they were folded: given order, except that an input
    /// whose step failed even nudged was tried again after the others.
    pub order: Vec<usize>,
    /// Library calls repeated with a nudged operand ([`BooleanOptions::nudge`]).
    pub nudges: usize,
}

impl MergeResult {
    /// Nothing is left (a value, not an error).
    pub fn is_empty(&self) -> bool {
        self.mesh.faces.is_empty()
    }
    /// The result's volume (0 when empty).
    pub fn volume(&self) -> f64 {
        volume_of(&self.mesh, &self.report)
    }
}

/// Folds `inputs` by `op` from the left: `((1 op 2) op 3) …` — for a difference, the first
/// less all others; for an intersection, what every input holds (object-mode scans about
/// different axes each contain the object, so this is the multi-axis merge). Every input is
/// checked first (errors name it as [`Operand::Input`]); intermediate results are checked as
/// closed, oriented, manifold meshes (without the self-intersection test), the final one with
/// `opts` in full. One input is returned as it is, checked. An input whose step fails is
/// retried after the others (the inputs after the first commute); [`MergeResult::order`]
/// says the order used.
pub fn merge(inputs: &[PolyMesh], op: BooleanOp, opts: &BooleanOptions) -> Result<MergeResult, BooleanError> {
    let mut reports = Vec::with_capacity(inputs.len());
    for (k, m) in inputs.iter().enumerate() {
        let r = analyze_with(m, &opts.analyze);
        if r.condition < opts.require || r.condition == Condition::Empty {
            return Err(BooleanError::NotSolid { which: Operand::Input(k), report: Box::new(r) });
        }
        reports.push(r);
    }
    let Some(first) = inputs.first() else {
        return Ok(MergeResult { mesh: PolyMesh::default(), report: analyze_with(&PolyMesh::default(), &opts.analyze), inputs: reports, steps: Vec::new(), order: Vec::new(), nudges: 0 });
    };
    let mut acc = first.triangulated();
    let mut steps = vec![reports[0].volume];
    let mut order = vec![0];
    let mut nudges = 0;
    let mut report = None;
    // Inputs after the first commute (an intersection or union in any order; a difference
    // takes the later inputs away in any order), so an input whose step fails even nudged is
    // tried again after the others: the library's failures are local coincidences, and the
    // accumulated solid is another one later. The merge fails when every input left has
    // failed since the last step that went through.
    let mut queue: std::collections::VecDeque<usize> = (1..inputs.len()).collect();
    let mut failed = 0;
    while let Some(k) = queue.pop_front() {
        // Every step is checked in full (a fold over a folded face goes wrong from there on).
        let (mesh, r, n) = match run_checked(&acc, &inputs[k], op, opts, &opts.analyze) {
            Ok(x) => x,
            Err(e @ BooleanError::Invalid { .. }) => {
                queue.push_back(k);
                failed += 1;
                if failed >= queue.len() {
                    return Err(e);
                }
                continue;
            }
            Err(e) => return Err(e),
        };
        failed = 0;
        acc = mesh;
        nudges += n;
        order.push(k);
        steps.push(if acc.faces.is_empty() { 0.0 } else { r.volume });
        report = Some(r);
        if acc.faces.is_empty() && op != BooleanOp::Union {
            break;
        }
    }
    let report = match report {
        Some(r) => r,
        None => analyze_with(&acc, &opts.analyze),
    };
    Ok(MergeResult { mesh: acc, report, inputs: reports, steps, order, nudges })
}

/// Moves every vertex that shares its position with another vertex by `relative` × the
/// bounding-box diagonal toward the mean of its neighbours, so that parts which touch at a
/// vertex or an edge (separate by index) stay separate once positions are welded. Returns
/// how many vertices moved.
pub fn pull_apart(m: &mut PolyMesh, relative: f64) -> usize {
    use std::collections::HashMap;
    let mut at: HashMap<[u64; 3], u32> = HashMap::with_capacity(m.positions.len());
    let mut shared = vec![false; m.positions.len()];
    for (k, p) in m.positions.iter().enumerate() {
        if let Some(&o) = at.get(&p.map(|x| (x + 0.0).to_bits())) {
            shared[k] = true;
            shared[o as usize] = true;
        } else {
            at.insert(p.map(|x| (x + 0.0).to_bits()), k as u32);
        }
    }
    if !shared.contains(&true) || relative.is_nan() || relative <= 0.0 {
        return 0;
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in &m.positions {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let diag = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt();
    let delta = relative * diag;
    // The mean of each shared vertex's face neighbours (its own side of the contact).
    let mut sum = vec![[0.0f64; 4]; m.positions.len()];
    for f in m.faces.iter() {
        for (c, &v) in f.iter().enumerate() {
            if shared[v as usize] {
                for &w in [f[(c + 1) % f.len()], f[(c + f.len() - 1) % f.len()]].iter() {
                    let q = m.positions[w as usize];
                    let s = &mut sum[v as usize];
                    s[0] += q[0];
                    s[1] += q[1];
                    s[2] += q[2];
                    s[3] += 1.0;
                }
            }
        }
    }
    let mut moved = 0;
    for (k, s) in sum.iter().enumerate() {
        if !shared[k] || s[3] == 0.0 {
            continue;
        }
        let p = m.positions[k];
        let d = [s[0] / s[3] - p[0], s[1] / s[3] - p[1], s[2] / s[3] - p[2]];
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if n > 0.0 {
            m.positions[k] = [0, 1, 2].map(|i| p[i] + delta * d[i] / n);
            moved += 1;
        }
    }
    moved
}

/// Edges of the library's results shorter than this, relative to the bounding-box diagonal,
/// are collapsed: the library computes one intersection point more than once, a few 1e-12
/// apart, and the triangles between the copies fold over; and FreeCAD drops facets with an
/// edge below its absolute 1e-5 (a 30 mm knot merge lost 4 at 1e-8). It stays below
/// [`BooleanOptions::separate`], so touching parts are not welded back.
const SHORT_EDGE: f64 = 1e-6;

/// Triangles of the library's results thinner than this (height over the longest edge),
/// relative to the bounding-box diagonal, are flipped away with their neighbour: the surface
/// moves by at most that much, and external checkers count such faces as zero-area.
const SLIVER: f64 = 1e-8;

/// Triangles of area below this × the diagonal², relative, count as slivers too: tiny, not
/// thin (all edges ~1e-6 of the diagonal: the library's intersection points bunched), they
/// are what the external checkers' zero-area bar (verify/check_mesh.py, 1e-12) counts.
const TINY_AREA: f64 = 1e-12;

/// The longest edge [`collapse_degenerate`] welds in a tiny triangle, relative to the
/// diagonal (0.2 µm on a 200 mm part).
const TINY_EDGE: f64 = 1e-5;

/// Whether a triangle is a sliver: thinner than `thin` (absolute, as
/// [`super::validity::zero_area`]) or of area at most `tiny` (absolute).
fn is_sliver(positions: &[[f64; 3]], t: &[u32], thin: f64, tiny: f64) -> bool {
    super::validity::zero_area(positions, t, thin) || triangle_area(positions, t) <= tiny
}

/// The area of triangle `t` (its first three corners).
fn triangle_area(positions: &[[f64; 3]], t: &[u32]) -> f64 {
    use crate::vec3::{cross, norm, sub};
    let p = |k: usize| positions[t[k] as usize];
    0.5 * norm(cross(sub(p(1), p(0)), sub(p(2), p(0))))
}

/// Welds what the library left split at one position: the ends of a zero-length edge, and
/// the apexes of a flat fin (two zero-area triangles across one edge whose opposite corners
/// coincide), dropping the triangles that collapse. The surface is unchanged and the pairing
/// of the remaining edges stays closed. With `tiny` > 0, also the shortest edge of every
/// triangle of area at most `tiny` × diagonal² when it is shorter than `TINY_EDGE` × the
/// diagonal (a cluster of the library's bunched intersection points: the surface moves by at
/// most that edge). Returns how many triangles were dropped.
fn collapse_degenerate(m: &mut PolyMesh, opts: &AnalyzeOptions, tiny: f64) -> usize {
    use super::validity::{used_diagonal, zero_area};
    use std::collections::HashMap;
    let mut dsu = super::validity::Dsu::new(m.positions.len());
    let mut drop = vec![false; m.faces.len()];
    let mut any = false;
    let used = vec![true; m.positions.len()];
    let diag = used_diagonal(&m.positions, &used);
    let tol = opts.zero_area_tolerance * diag;
    let short = SHORT_EDGE * diag;
    if tiny > 0.0 {
        use crate::vec3::{norm, sub};
        let (area, edge) = (tiny * diag * diag, TINY_EDGE * diag);
        for f in m.faces.iter().filter(|f| f.len() == 3) {
            let p = |k: usize| m.positions[f[k] as usize];
            if triangle_area(&m.positions, f) > area {
                continue;
            }
            let c = (0..3).min_by(|&x, &y| norm(sub(p((x + 1) % 3), p(x))).total_cmp(&norm(sub(p((y + 1) % 3), p(y))))).unwrap_or(0);
            if norm(sub(p((c + 1) % 3), p(c))) <= edge {
                dsu.union(f[c], f[(c + 1) % 3]);
                any = true;
            }
        }
    }
    for f in m.faces.iter() {
        for c in 0..f.len() {
            let (a, b) = (f[c], f[(c + 1) % f.len()]);
            let (p, q) = (m.positions[a as usize], m.positions[b as usize]);
            let d2 = (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f64>();
            if a != b && d2 <= short * short {
                dsu.union(a, b);
                any = true;
            }
        }
    }
    let flat: Vec<usize> = (0..m.faces.len()).filter(|&k| zero_area(&m.positions, m.faces.get(k), tol)).collect();
    if !flat.is_empty() {
        let mut edge: HashMap<(u32, u32), usize> = HashMap::with_capacity(flat.len() * 3);
        for &k in &flat {
            let f = m.faces.get(k);
            for c in 0..3 {
                edge.insert((f[c], f[(c + 1) % 3]), k);
            }
        }
        for &k in &flat {
            if drop[k] {
                continue;
            }
            let f = m.faces.get(k);
            for c in 0..3 {
                let (a, b, apex) = (f[c], f[(c + 1) % 3], f[(c + 2) % 3]);
                let Some(&n) = edge.get(&(b, a)) else { continue };
                if n == k || drop[n] {
                    continue;
                }
                let g = m.faces.get(n);
                let Some(other) = g.iter().copied().find(|&v| v != a && v != b) else { continue };
                let (p, q) = (m.positions[other as usize], m.positions[apex as usize]);
            if other != apex && (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f64>() <= short * short {
                    dsu.union(apex, other);
                    drop[k] = true;
                    drop[n] = true;
                    any = true;
                    break;
                }
            }
        }
    }
    if !any {
        return 0;
    }
    let mut kept: Vec<[u32; 3]> = Vec::with_capacity(m.faces.len());
    let mut dropped = 0;
    for (k, f) in m.faces.iter().enumerate() {
        let t = [f[0], f[1], f[2]].map(|v| dsu.find(v));
        if drop[k] || t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            dropped += 1;
        } else {
            kept.push(t);
        }
    }
    // A weld can leave a triangle and its reverse (a fin of no volume): both go.
    let key = |t: &[u32; 3]| {
        let mut s = *t;
        s.sort_unstable();
        s
    };
    let mut seen: std::collections::HashMap<[u32; 3], Vec<usize>> = std::collections::HashMap::new();
    for (k, t) in kept.iter().enumerate() {
        seen.entry(key(t)).or_default().push(k);
    }
    let mut gone = vec![false; kept.len()];
    for ks in seen.values().filter(|ks| ks.len() == 2) {
        gone[ks[0]] = true;
        gone[ks[1]] = true;
    }
    let mut faces = PolyList::new();
    for (k, t) in kept.iter().enumerate() {
        if gone[k] {
            dropped += 1;
        } else {
            faces.push(t);
        }
    }
    m.tags.truncate(faces.len());
    m.faces = faces;
    dropped
}

/// Slivers left (what [`flip_slivers`] flips: thinner than [`SLIVER`] or smaller than
/// [`TINY_AREA`]).
fn slivers(m: &PolyMesh) -> usize {
    let used = vec![true; m.positions.len()];
    let d = super::validity::used_diagonal(&m.positions, &used);
    m.faces.iter().filter(|f| f.len() == 3 && is_sliver(&m.positions, f, SLIVER * d, TINY_AREA * d * d)).count()
}

/// Replaces the mesh's faces by these triangles (same count and order: the tags stay).
fn set_triangles(m: &mut PolyMesh, tris: &[[u32; 3]]) {
    let mut faces = PolyList::new();
    for t in tris {
        faces.push(t);
    }
    m.faces = faces;
}

/// Flips away the library's slivers (a corner on or next to the opposite edge: thinner than
/// [`SLIVER`] or the zero-area tolerance of `opts`; or tiny, below [`TINY_AREA`]): each is
/// merged with its neighbour across its longest edge and the pair re-split along the other
/// diagonal, which leaves the surface (and the volume) as it was, up to the sliver's own
/// height, and the pairing of edges closed. A flip is skipped where the exact test shows its
/// new pair meeting each other or a face near it (a knot merge: 0 self-intersections from the
/// library, 4 after unchecked flips). Returns how many were flipped.
fn flip_slivers(m: &mut PolyMesh, opts: &AnalyzeOptions) -> usize {
    use super::validity::used_diagonal;
    use std::collections::HashMap;
    let mut flipped = 0;
    for _pass in 0..4 {
        let used = vec![true; m.positions.len()];
        let d = used_diagonal(&m.positions, &used);
        let (tol, tiny) = (opts.zero_area_tolerance.max(SLIVER) * d, TINY_AREA * d * d);
        let mut tris: Vec<[u32; 3]> = m.faces.iter().map(|f| [f[0], f[1], f[2]]).collect();
        let slivers: Vec<usize> = (0..tris.len()).filter(|&k| is_sliver(&m.positions, &tris[k], tol, tiny)).collect();
        if slivers.is_empty() {
            break;
        }
        let mut edge: HashMap<(u32, u32), usize> = HashMap::with_capacity(tris.len() * 3);
        for (k, t) in tris.iter().enumerate() {
            for c in 0..3 {
                edge.insert((t[c], t[(c + 1) % 3]), k);
            }
        }
        let mut touched = vec![false; tris.len()];
        // Each flip is checked with the exact test: a flip can fold a face over a neighbour a
        // few 1e-9 away, or fold its new pair over each other where the quad is not convex.
        let exact = super::validity::exact_range(&m.positions);
        let bbox = |t: &[u32; 3]| {
            let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            for &v in t {
                let p = m.positions[v as usize];
                for i in 0..3 {
                    lo[i] = lo[i].min(p[i]);
                    hi[i] = hi[i].max(p[i]);
                }
            }
            (lo, hi)
        };
        let mut boxes: Vec<([f64; 3], [f64; 3])> = tris.iter().map(bbox).collect();
        let len2 = |a: u32, b: u32| {
            let (p, q) = (m.positions[a as usize], m.positions[b as usize]);
            (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f64>()
        };
        let mut any = false;
        for k in slivers {
            let t = tris[k];
            // The longest edge (a, b) and the corner c on it.
            let c0 = (0..3).max_by(|&x, &y| len2(t[x], t[(x + 1) % 3]).total_cmp(&len2(t[y], t[(y + 1) % 3]))).unwrap_or(0);
            let (a, b, c) = (t[c0], t[(c0 + 1) % 3], t[(c0 + 2) % 3]);
            let Some(&n) = edge.get(&(b, a)) else { continue };
            if touched[k] || touched[n] || n == k {
                continue;
            }
            let u = tris[n];
            let Some(d) = u.iter().copied().find(|&v| v != a && v != b) else { continue };
            if d == c || edge.contains_key(&(c, d)) || edge.contains_key(&(d, c)) {
                continue;
            }
            let (t1, t2) = ([c, a, d], [d, b, c]);
            if exact {
                let (b1, b2) = (bbox(&t1), bbox(&t2));
                let lo: [f64; 3] = std::array::from_fn(|i| b1.0[i].min(b2.0[i]));
                let hi: [f64; 3] = std::array::from_fn(|i| b1.1[i].max(b2.1[i]));
                let folds = super::validity::triangles_intersect(&m.positions, t1, t2) || {
                    use rayon::prelude::*;
                    let (tris, positions) = (&tris, &m.positions);
                    boxes.par_iter().enumerate().any(|(x, bx)| {
                        x != k && x != n && (0..3).all(|i| bx.0[i] <= hi[i] && bx.1[i] >= lo[i]) && {
                            let u = tris[x];
                            let proper = u[0] != u[1] && u[1] != u[2] && u[0] != u[2];
                            proper && (super::validity::triangles_intersect(positions, t1, u) || super::validity::triangles_intersect(positions, t2, u))
                        }
                    })
                };
                if folds {
                    continue;
                }
                boxes[k] = b1;
                boxes[n] = b2;
            }
            flipped += 1;
            tris[k] = t1;
            tris[n] = t2;
            touched[k] = true;
            touched[n] = true;
            any = true;
        }
        if !any {
            break;
        }
        set_triangles(m, &tris);
    }
    flipped
}

/// The library call on the triangulated operands (no checks).
fn run(a: &PolyMesh, b: &PolyMesh, op: BooleanOp, separate: f64) -> Result<PolyMesh, BooleanError> {
    use boolmesh::prelude::{compute_boolean, Manifold, OpType};
    let fail = |message: String| BooleanError::Library { op: op.name(), message };
    let load = |m: &PolyMesh, which: Operand| -> Result<Manifold, BooleanError> {
        let mut t = m.triangulated();
        pull_apart(&mut t, separate);
        let pos: Vec<f64> = t.positions.iter().flatten().copied().collect();
        let idx: Vec<usize> = t.faces.iter().flatten().map(|&v| v as usize).collect();
        Manifold::new(&pos, &idx).map_err(|e| fail(format!("{which}: {e}")))
    };
    let (ma, mb) = (load(a, Operand::First)?, load(b, Operand::Second)?);
    let kind = match op {
        BooleanOp::Union => OpType::Add,
        BooleanOp::Intersection => OpType::Intersect,
        BooleanOp::Difference => OpType::Subtract,
    };
    // The library asserts on what it does not expect: a panic there is its failure, reported,
    // not ours.
    let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| compute_boolean(&ma, &mb, kind)))
        .map_err(|p| fail(p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_else(|| "it panicked".into())))?;
    let out = match out {
        Ok(m) => m,
        // The library builds its result as a mesh and refuses an empty one with these words
        // (its own tests read them as an empty result); the operands were not empty, so
        // nothing is left: a value (tests/general_boolean.rs pins the words).
        Err(e) if e == "empty pos matrix" || e == "empty idx matrix" => return Ok(PolyMesh::default()),
        Err(e) => return Err(fail(e)),
    };
    let positions: Vec<[f64; 3]> = out.ps.iter().map(|p| [p.x, p.y, p.z]).collect();
    let mut faces = PolyList::new();
    for h in out.hs.chunks_exact(3) {
        faces.push(&[h[0].tail as u32, h[1].tail as u32, h[2].tail as u32]);
    }
    let n = faces.len();
    let mut mesh = PolyMesh { positions, colors: None, faces, tags: vec![crate::mesh::FaceTag::Sheet; n] };
    collapse_degenerate(&mut mesh, &AnalyzeOptions::default(), 0.0);
    Ok(mesh.compacted())
}
