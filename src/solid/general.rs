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
}

impl std::fmt::Display for Operand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Operand::First => "the first operand",
            Operand::Second => "the second operand",
        })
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
}

impl Default for BooleanOptions {
    fn default() -> Self {
        BooleanOptions { require: Condition::Solid, analyze: AnalyzeOptions::default() }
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
}

impl BooleanResult {
    /// Nothing is left (a value, not an error).
    pub fn is_empty(&self) -> bool {
        self.mesh.faces.is_empty()
    }
    /// The result's volume (0 when empty).
    pub fn volume(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            self.report.volume
        }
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
    let mesh = run(a, b, op)?;
    let report = analyze_with(&mesh, &opts.analyze);
    // The operands' bar, and never below a closed, manifold, outward mesh.
    if !mesh.faces.is_empty() && report.condition < opts.require.max(Condition::Outward) {
        return Err(BooleanError::Invalid { op: op.name(), report: Box::new(report) });
    }
    Ok(BooleanResult { mesh, report, operands: [ra, rb] })
}

/// The library call on the triangulated operands (no checks).
fn run(a: &PolyMesh, b: &PolyMesh, op: BooleanOp) -> Result<PolyMesh, BooleanError> {
    use boolmesh::prelude::{compute_boolean, Manifold, OpType};
    let fail = |message: String| BooleanError::Library { op: op.name(), message };
    let load = |m: &PolyMesh, which: Operand| -> Result<Manifold, BooleanError> {
        let t = m.triangulated();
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
    Ok(PolyMesh { positions, colors: None, faces, tags: vec![crate::mesh::FaceTag::Sheet; n] })
}
