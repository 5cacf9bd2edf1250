//! General Booleans (`solid::general`): volumes against exact figures, the inclusion–exclusion
//! identity on scan solids about different axes, and the degenerate cases a CSG library
//! stumbles on (identical, touching, coplanar, disjoint, nested operands, empty results).

use orgmesh::solid::general::{boolean, BooleanError, BooleanOp, BooleanOptions, Operand};
use orgmesh::{analyze, reconstruct, synth, Condition, FaceTag, PolyList, PolyMesh, ReconstructOptions};

/// The box `lo..hi`, outward triangles.
fn cuboid(lo: [f64; 3], hi: [f64; 3]) -> PolyMesh {
    let p = |k: usize| [if k & 1 == 0 { lo[0] } else { hi[0] }, if k & 2 == 0 { lo[1] } else { hi[1] }, if k & 4 == 0 { lo[2] } else { hi[2] }];
    let positions: Vec<[f64; 3]> = (0..8).map(p).collect();
    // Quads counter-clockwise seen from outside.
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let mut faces = PolyList::new();
    for q in quads {
        faces.push(&[q[0], q[1], q[2]]);
        faces.push(&[q[0], q[2], q[3]]);
    }
    let m = PolyMesh { positions, colors: None, faces, tags: vec![FaceTag::Sheet; 12] };
    assert_eq!(analyze(&m).condition, Condition::Solid);
    m
}

fn run(a: &PolyMesh, b: &PolyMesh, op: BooleanOp) -> orgmesh::solid::general::BooleanResult {
    boolean(a, b, op, &BooleanOptions::default()).unwrap_or_else(|e| panic!("{op:?}: {e}"))
}

fn close(got: f64, want: f64, rel: f64, what: &str) {
    assert!((got - want).abs() <= rel * want.abs().max(1.0), "{what}: {got} vs {want}");
}

#[test]
fn cuboids_overlapping_with_coplanar_faces() {
    // [0,2]³ and [1,3]×[0,2]×[0,2]: four faces of one lie in the planes of the other's.
    let a = cuboid([0.0; 3], [2.0; 3]);
    let b = cuboid([1.0, 0.0, 0.0], [3.0, 2.0, 2.0]);
    for (op, want) in [(BooleanOp::Union, 12.0), (BooleanOp::Intersection, 4.0), (BooleanOp::Difference, 4.0)] {
        let r = run(&a, &b, op);
        assert_eq!(r.report.condition, Condition::Solid, "{op:?}");
        assert_eq!(r.report.components, 1, "{op:?}");
        close(r.volume(), want, 1e-12, &format!("{op:?}"));
    }
}

#[test]
fn identical_operands() {
    let a = cuboid([0.0; 3], [1.0, 2.0, 3.0]);
    for (op, want) in [(BooleanOp::Union, 6.0), (BooleanOp::Intersection, 6.0), (BooleanOp::Difference, 0.0)] {
        let r = run(&a, &a.clone(), op);
        close(r.volume(), want, 1e-12, &format!("{op:?}"));
        assert_eq!(r.is_empty(), want == 0.0, "{op:?}");
        if !r.is_empty() {
            assert_eq!(r.report.condition, Condition::Solid, "{op:?}");
        }
    }
}

#[test]
fn touching_disjoint_and_nested_operands() {
    let a = cuboid([0.0; 3], [1.0; 3]);
    // Sharing the face x = 1.
    let touching = cuboid([1.0, 0.0, 0.0], [2.0, 1.0, 1.0]);
    let u = run(&a, &touching, BooleanOp::Union);
    close(u.volume(), 2.0, 1e-12, "touching union");
    assert_eq!((u.report.condition, u.report.components), (Condition::Solid, 1));
    let i = run(&a, &touching, BooleanOp::Intersection);
    assert!(i.is_empty(), "touching intersection: {} triangles", i.mesh.faces.len());
    close(run(&a, &touching, BooleanOp::Difference).volume(), 1.0, 1e-12, "touching difference");

    // Far apart: a union of two parts; nothing in common (a value, not an error).
    let far = cuboid([5.0; 3], [6.0, 7.0, 8.0]);
    let u = run(&a, &far, BooleanOp::Union);
    close(u.volume(), 7.0, 1e-12, "disjoint union");
    assert_eq!((u.report.condition, u.report.components), (Condition::Solid, 2));
    let i = run(&a, &far, BooleanOp::Intersection);
    assert!(i.is_empty());
    assert_eq!(i.volume(), 0.0);
    close(run(&far, &a, BooleanOp::Difference).volume(), 6.0, 1e-12, "disjoint difference");

    // One inside the other: the difference is a shell with a cavity.
    let big = cuboid([0.0; 3], [4.0; 3]);
    let small = cuboid([1.0; 3], [2.0; 3]);
    close(run(&big, &small, BooleanOp::Union).volume(), 64.0, 1e-12, "nested union");
    close(run(&big, &small, BooleanOp::Intersection).volume(), 1.0, 1e-12, "nested intersection");
    let d = run(&big, &small, BooleanOp::Difference);
    close(d.volume(), 63.0, 1e-12, "nested difference");
    assert_eq!((d.report.condition, d.report.components), (Condition::Solid, 2));
    assert!(run(&small, &big, BooleanOp::Difference).is_empty());
}

#[test]
fn an_operand_that_is_not_a_solid_is_refused_by_name() {
    let a = cuboid([0.0; 3], [1.0; 3]);
    let mut open = a.clone();
    let mut faces = PolyList::new();
    for f in a.faces.iter().skip(1) {
        faces.push(f);
    }
    open.faces = faces;
    open.tags.pop();
    match boolean(&a, &open, BooleanOp::Union, &BooleanOptions::default()) {
        Err(BooleanError::NotSolid { which: Operand::Second, report }) => assert_eq!(report.boundary_edges, 3),
        other => panic!("{:?}", other.map(|r| r.volume())),
    }
    // Inside out.
    let mut flipped = a.clone();
    let mut faces = PolyList::new();
    for f in a.faces.iter() {
        faces.push(&[f[0], f[2], f[1]]);
    }
    flipped.faces = faces;
    let e = boolean(&flipped, &a, BooleanOp::Intersection, &BooleanOptions::default()).unwrap_err();
    assert!(matches!(e, BooleanError::NotSolid { which: Operand::First, .. }), "{e}");
    assert!(e.to_string().contains("the first operand"), "{e}");
}

/// A reconstructed scan solid about the z axis, turned so that its axis is `axis` (0: x, 1: y,
/// 2: z), its centre moved to `centre`.
fn scan_solid(axis: usize, centre: [f64; 3], rows: usize, cols: usize) -> PolyMesh {
    let s = synth::sample(rows, cols, -10.0, 10.0, None, |t, z| 8.0 + 1.5 * (0.4 * z).cos() + 0.8 * (3.0 * t).sin());
    let rec = reconstruct(&s, &ReconstructOptions::default()).unwrap();
    let mut m = rec.mesh.triangulated();
    for p in &mut m.positions {
        // Even permutations of the axes keep the orientation.
        let q = match axis {
            0 => [p[2], p[0], p[1]],
            1 => [p[1], p[2], p[0]],
            _ => *p,
        };
        *p = [q[0] + centre[0], q[1] + centre[1], q[2] + centre[2]];
    }
    m
}

#[test]
fn scan_solids_about_different_axes_keep_inclusion_exclusion() {
    let a = scan_solid(2, [0.0; 3], 41, 64);
    let b = scan_solid(0, [1.0, 0.5, -0.25], 37, 72);
    let (va, vb) = (analyze(&a).volume, analyze(&b).volume);
    let u = run(&a, &b, BooleanOp::Union);
    let i = run(&a, &b, BooleanOp::Intersection);
    let d = run(&a, &b, BooleanOp::Difference);
    for (name, r) in [("union", &u), ("intersection", &i), ("difference", &d)] {
        assert_eq!(r.report.condition, Condition::Solid, "{name}");
        assert_eq!(r.report.self_intersections, Some(0), "{name}");
    }
    assert!(i.volume() > 0.1 * va.min(vb) && u.volume() < va + vb);
    close(u.volume() + i.volume(), va + vb, 1e-6, "vol(A ∪ B) + vol(A ∩ B) = vol(A) + vol(B)");
    close(d.volume() + i.volume(), va, 1e-6, "vol(A − B) + vol(A ∩ B) = vol(A)");
}
