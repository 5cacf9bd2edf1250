//! The graded condition beyond edges and vertices (issue 13: hardening): self-intersections
//! (exact), zero-area faces, and meshes without faces.

use orgmesh::io::scan_file::{read_scan, MetaPatch};
use orgmesh::io::{read_mesh_bytes, write_mesh_to, MeshFormat, WriteOptions};
use orgmesh::mesh::{FaceTag, PolyList, PolyMesh};
use orgmesh::solid::validity::{analyze, analyze_with, AnalyzeOptions, Condition};
use orgmesh::*;
use std::path::Path;

fn mesh(positions: Vec<[f64; 3]>, faces: &[Vec<u32>]) -> PolyMesh {
    let mut list = PolyList::new();
    for f in faces {
        list.push(f);
    }
    PolyMesh { positions, colors: None, tags: vec![FaceTag::Unknown; faces.len()], faces: list }
}

/// Vertices and outward quads of an axis-aligned cube (faces reversed when `inward`).
fn cube(origin: [f64; 3], size: f64, inward: bool, first: u32) -> (Vec<[f64; 3]>, Vec<Vec<u32>>) {
    let v = (0..8).map(|k| [origin[0] + size * (k & 1) as f64, origin[1] + size * ((k >> 1) & 1) as f64, origin[2] + size * ((k >> 2) & 1) as f64]).collect();
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let faces = quads
        .iter()
        .map(|q| {
            let mut f: Vec<u32> = q.iter().map(|&k| k + first).collect();
            if inward {
                f.reverse();
            }
            f
        })
        .collect();
    (v, faces)
}

/// Several cubes `(origin, size, inward)` in one mesh.
fn cubes(parts: &[([f64; 3], f64, bool)]) -> PolyMesh {
    let (mut pos, mut faces) = (Vec::new(), Vec::new());
    for &(o, s, inward) in parts {
        let (v, f) = cube(o, s, inward, pos.len() as u32);
        pos.extend(v);
        faces.extend(f);
    }
    mesh(pos, &faces)
}

/// The same mesh fanned into triangles, in another face order (the test must not depend on
/// polygon structure or order).
fn fanned_reversed(m: &PolyMesh) -> PolyMesh {
    let mut faces = Vec::new();
    for f in m.faces.iter() {
        for k in 1..f.len() - 1 {
            faces.push(vec![f[0], f[k], f[k + 1]]);
        }
    }
    faces.reverse();
    mesh(m.positions.clone(), &faces)
}

#[test]
fn one_cube_is_a_solid_with_no_intersection() {
    let r = analyze(&cubes(&[([0.0; 3], 1.0, false)]));
    assert_eq!((r.condition, r.self_intersections), (Condition::Solid, Some(0)));
    assert!((r.volume - 1.0).abs() < 1e-12);
}

#[test]
fn overlapping_cubes_are_not_a_solid() {
    // Two unit cubes offset by half an edge: the union is 1.5, the volume counts 2.
    let m = cubes(&[([0.0; 3], 1.0, false), ([0.5, 0.0, 0.0], 1.0, false)]);
    for m in [m.clone(), fanned_reversed(&m)] {
        let r = analyze(&m);
        assert_eq!(r.condition, Condition::Outward, "{r:?}");
        assert!((r.volume - 2.0).abs() < 1e-12);
        assert!(r.self_intersections.unwrap() > 0);
        assert!(!r.is_solid());
        assert!(r.first_self_intersection.is_some());
    }
    // The case: offset along two axes (union 1.875 = 2 − 0.5·0.5·0.5).
    let r = analyze(&cubes(&[([0.0; 3], 1.0, false), ([0.5, 0.5, 0.5], 1.0, false)]));
    assert_eq!(r.condition, Condition::Outward);
    // Skipping the test says "not checked", never "none", and cannot see the defect.
    let off = analyze_with(&m, &AnalyzeOptions { self_intersection: false, ..Default::default() });
    assert_eq!((off.self_intersections, off.first_self_intersection), (None, None));
}

#[test]
fn a_vertex_pushed_through_the_opposite_face_intersects() {
    let mut m = cubes(&[([0.0; 3], 1.0, false)]);
    m.positions[7] = [0.4, 0.3, -0.5]; // (1,1,1) pushed down through the bottom face
    let r = analyze(&fanned_reversed(&m));
    assert!(r.self_intersections.unwrap() > 0, "{r:?}");
    assert!(!r.is_solid());
}

#[test]
fn disjoint_cubes_are_a_solid_of_two_components() {
    let r = analyze(&cubes(&[([0.0; 3], 1.0, false), ([3.0, 0.0, 0.0], 1.0, false)]));
    assert_eq!((r.condition, r.components, r.self_intersections), (Condition::Solid, 2, Some(0)));
    assert!((r.volume - 2.0).abs() < 1e-12);
}

#[test]
fn a_cube_with_an_inward_cube_inside_is_a_hollow_solid() {
    let r = analyze(&cubes(&[([0.0; 3], 3.0, false), ([1.0; 3], 1.0, true)]));
    assert_eq!((r.condition, r.components, r.self_intersections, r.misnested_shells), (Condition::Solid, 2, Some(0), Some(0)));
    assert!((r.volume - 26.0).abs() < 1e-12);
    assert_eq!(r.genus, Some(0));
}

#[test]
fn nested_shells_must_alternate_orientation() {
    // Two outward cubes, one inside the other: the volume adds the inner one (28, not 26).
    let r = analyze(&cubes(&[([0.0; 3], 3.0, false), ([1.0; 3], 1.0, false)]));
    assert_eq!((r.condition, r.self_intersections, r.misnested_shells), (Condition::Outward, Some(0), Some(1)));
    assert!((r.volume - 28.0).abs() < 1e-12);
    // An outward cube in the cavity of a hollow cube is a solid of three shells.
    let r = analyze(&cubes(&[([0.0; 3], 5.0, false), ([1.0; 3], 3.0, true), ([2.0; 3], 1.0, false)]));
    assert_eq!((r.condition, r.components, r.misnested_shells), (Condition::Solid, 3, Some(0)));
    assert!((r.volume - (125.0 - 27.0 + 1.0)).abs() < 1e-12);
    // An inward cube outside everything.
    let r = analyze(&cubes(&[([0.0; 3], 3.0, false), ([5.0, 0.0, 0.0], 1.0, true)]));
    assert_eq!((r.condition, r.misnested_shells), (Condition::Outward, Some(1)));
    // Not checked without the intersection test.
    let off = AnalyzeOptions { self_intersection: false, ..Default::default() };
    let r = analyze_with(&cubes(&[([0.0; 3], 3.0, false), ([1.0; 3], 1.0, false)]), &off);
    assert_eq!(r.misnested_shells, None);
}

#[test]
fn touching_cubes_are_not_a_solid() {
    // Each intersection found is between a face of the first cube (0..6) and the second.
    let between = |r: &orgmesh::MeshReport| matches!(r.first_self_intersection, Some((f, g)) if f < 6 && g >= 6);
    // A face region of one lies on a face of the other (coplanar contact, opposite normals).
    let r = analyze(&cubes(&[([0.0; 3], 1.0, false), ([1.0, 0.5, 0.0], 1.0, false)]));
    assert!(r.self_intersections.unwrap() > 0 && between(&r), "{r:?}");
    assert_eq!(r.condition, Condition::Outward);
    // A whole face in common, each cube with its own vertices there.
    let r = analyze(&cubes(&[([0.0; 3], 1.0, false), ([1.0, 0.0, 0.0], 1.0, false)]));
    assert!(r.self_intersections.unwrap() > 0 && between(&r));
    // A corner of a smaller box on the middle of a face of the other.
    let mut m = cubes(&[([0.0; 3], 1.0, false), ([1.1, 0.25, 0.25], 0.5, false)]);
    m.positions[8] = [1.0, 0.5, 0.5];
    let r = analyze(&m);
    assert!(r.self_intersections.unwrap() > 0 && between(&r), "{r:?}");
    // Moved off by a hair, it is a solid of two components.
    m.positions[8][0] = 1.0 + 1e-12;
    let r = analyze(&m);
    assert_eq!((r.condition, r.components, r.self_intersections), (Condition::Solid, 2, Some(0)));
}

#[test]
fn cubes_meeting_at_an_edge_through_shared_positions_do_not_intersect() {
    // Split edges (scene mode's pinch splitting): positions repeat, faces meet only there.
    let r = analyze(&cubes(&[([0.0; 3], 1.0, false), ([1.0, 1.0, 0.0], 1.0, false)]));
    assert_eq!((r.condition, r.self_intersections), (Condition::Solid, Some(0)));
    let r = analyze(&cubes(&[([0.0; 3], 1.0, false), ([1.0, 1.0, 1.0], 1.0, false)]));
    assert_eq!((r.condition, r.self_intersections), (Condition::Solid, Some(0)));
}

/// A prism over a star-shaped (concave) polygon, caps as one n-gon each or as fans to a
/// centre; `tag` marks the caps.
fn star_prism(n: usize, fan: bool, tag: FaceTag) -> PolyMesh {
    let mut pos = Vec::new();
    for z in [0.0, 1.0] {
        for k in 0..n {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            let r = if k % 2 == 0 { 1.0 } else { 0.3 };
            pos.push([r * t.cos(), r * t.sin(), z]);
        }
    }
    let (b, t) = (0u32, n as u32);
    let mut faces: Vec<Vec<u32>> = Vec::new();
    let mut tags = Vec::new();
    for k in 0..n as u32 {
        let k1 = (k + 1) % n as u32;
        faces.push(vec![b + k, b + k1, t + k1, t + k]);
        tags.push(FaceTag::Sheet);
    }
    if fan {
        pos.push([0.0, 0.0, 0.0]);
        pos.push([0.0, 0.0, 1.0]);
        let (cb, ct) = (2 * n as u32, 2 * n as u32 + 1);
        for k in 0..n as u32 {
            let k1 = (k + 1) % n as u32;
            faces.push(vec![cb, b + k1, b + k]);
            faces.push(vec![ct, t + k, t + k1]);
            tags.extend([tag, tag]);
        }
    } else {
        faces.push((0..n as u32).rev().map(|k| b + k).collect());
        faces.push((0..n as u32).map(|k| t + k).collect());
        tags.extend([tag, tag]);
    }
    let mut m = mesh(pos, &faces);
    m.tags = tags;
    m
}

#[test]
fn fan_and_concave_polygon_caps_are_no_intersection() {
    for tag in [FaceTag::Cap, FaceTag::Unknown] {
        for fan in [true, false] {
            let m = star_prism(16, fan, tag);
            let r = analyze(&m);
            assert_eq!((r.condition, r.self_intersections), (Condition::Solid, Some(0)), "fan {fan} {tag:?}");
            // Written as triangles: faces read from a file (unknown) are fanned unless the fan
            // folds, then triangulated like caps.
            assert_eq!(analyze(&m.triangulated()).self_intersections, Some(0), "fan {fan} {tag:?}");
        }
    }
}

#[test]
fn zero_area_faces_are_degenerate() {
    // A cube whose edge p→q (top face) is matched by a side face through the edge's
    // midpoint m, closed by the collinear triangle (q, p, m).
    let (mut pos, mut faces) = cube([0.0; 3], 1.0, false, 0);
    // Top face (4,5,7,6) has the half-edge 4→5; the side y=0 (0,1,5,4) has 5→4.
    pos.push([0.5, 0.0, 1.0]); // 8: midpoint of 4–5
    faces[2] = vec![0, 1, 5, 8, 4];
    faces.push(vec![5, 4, 8]);
    let m = mesh(pos.clone(), &faces);
    let r = analyze(&m);
    assert_eq!((r.condition, r.zero_area_faces, r.degenerate_faces), (Condition::Irregular, 1, 1), "{r:?}");
    assert!((r.volume - 1.0).abs() < 1e-12);
    // Thinner than the tolerance (4 ulps of the diagonal): still zero; a tolerance of 0
    // leaves only exact collinearity; a tolerance for text-rounded files catches more.
    pos[8][2] = f64::from_bits(1f64.to_bits() + 1);
    let thin = mesh(pos.clone(), &faces);
    assert_eq!(analyze(&thin).zero_area_faces, 1);
    let exact = AnalyzeOptions { zero_area_tolerance: 0.0, ..Default::default() };
    assert_eq!(analyze_with(&thin, &exact).zero_area_faces, 0);
    assert_eq!(analyze_with(&m, &exact).zero_area_faces, 1);
    pos[8][2] = 1.0 + 1e-8;
    let rounded = mesh(pos.clone(), &faces);
    assert_eq!(analyze(&rounded).zero_area_faces, 0);
    let text = AnalyzeOptions { zero_area_tolerance: 1e-6, ..Default::default() };
    assert_eq!(analyze_with(&rounded, &text).zero_area_faces, 1);
    // Two corners at one position (distinct indices) also have zero area.
    let mut pos2 = pos.clone();
    pos2[8] = pos2[4];
    assert_eq!(analyze(&mesh(pos2, &faces)).zero_area_faces, 1);
}

#[test]
fn meshes_without_faces_are_empty() {
    let r = analyze(&PolyMesh::default());
    assert_eq!((r.condition, r.faces, r.self_intersections), (Condition::Empty, 0, Some(0)));
    let cloud = mesh(vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], &[]);
    let r = analyze(&cloud);
    assert_eq!((r.condition, r.unused_vertices), (Condition::Empty, 3));
    assert!(!r.closed() && !r.manifold() && !r.is_solid());
}

#[test]
fn non_finite_corners_are_degenerate_not_a_panic() {
    let mut m = cubes(&[([0.0; 3], 1.0, false)]);
    m.positions[3] = [f64::NAN, 0.0, f64::INFINITY];
    let r = analyze(&m);
    assert_eq!((r.condition, r.non_finite_vertices, r.degenerate_faces), (Condition::Irregular, 1, 3));
    // Out of the exact predicates' range: not checked rather than guessed.
    let mut big = cubes(&[([0.0; 3], 1.0, false)]);
    big.positions.iter_mut().for_each(|p| p[0] *= 1e60);
    assert_eq!(analyze(&big).self_intersections, None);
}

#[test]
fn fixture_reconstructions_never_intersect_themselves() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "npy") {
            continue;
        }
        let scan = read_scan(&path, None, &MetaPatch::default()).unwrap();
        for kind in [MeshKind::Quad, MeshKind::Tri, MeshKind::TriAlt, MeshKind::Hex, MeshKind::Trapezoid, MeshKind::Rhombus, MeshKind::Mixed] {
            if kind == MeshKind::TriAlt && scan.meta.sampling == Sampling::Interlaced {
                continue;
            }
            for mode in [Mode::Object, Mode::Scene] {
                for cap in [CapStyle::Polygon, CapStyle::Fan] {
                    let regions = (kind == MeshKind::Mixed).then_some(Regions::HexBelowCurvature(0.05));
                    let rec = match reconstruct(&scan, &ReconstructOptions { kind, mode, cap, regions, ..Default::default() }) {
                        Ok(r) => r,
                        Err(ReconstructError::Folded { .. }) => continue,
                        Err(e) => panic!("{}: {kind:?} {mode:?}: {e}", path.display()),
                    };
                    let what = format!("{} {kind:?} {mode:?} {cap:?}", path.display());
                    for m in [rec.mesh.clone(), rec.mesh.triangulated(), rec.mesh.compacted()] {
                        let r = analyze(&m);
                        assert_eq!((r.condition, r.self_intersections), (Condition::Solid, Some(0)), "{what}: {:?}", r.first_self_intersection);
                    }
                    // As stored: float32 STL and PLY, text OBJ and OFF, read back.
                    for (format, m) in [(MeshFormat::Stl, rec.mesh.triangulated()), (MeshFormat::Ply, rec.mesh.compacted()), (MeshFormat::Obj, rec.mesh.compacted()), (MeshFormat::Off, rec.mesh.compacted())] {
                        let mut bytes = Vec::new();
                        write_mesh_to(&mut bytes, &m, format, &WriteOptions::default()).unwrap();
                        let r = analyze(&read_mesh_bytes(&bytes, format).unwrap());
                        assert_eq!((r.condition, r.self_intersections), (Condition::Solid, Some(0)), "{what} {format:?}: {:?}", r.first_self_intersection);
                    }
                    n += 1;
                }
            }
        }
    }
    assert!(n >= 6 * 6 * 4, "only {n} reconstructions");
}

// ---- Tests written for the mutants `verify/mutants solid/validity` left alive
// (docs/RELIABILITY.md, "Counts (2026-12-16)").

#[test]
fn condition_names_are_the_serialized_grades() {
    let all = [Condition::Empty, Condition::Irregular, Condition::Regular, Condition::Oriented, Condition::Closed, Condition::VertexManifold, Condition::Outward, Condition::Solid];
    let mut seen = std::collections::HashSet::new();
    for c in all {
        let serialized = serde_json::to_string(&c).unwrap();
        assert_eq!(format!("\"{}\"", c.name()), serialized, "{c:?}");
        assert!(!c.name().is_empty() && seen.insert(c.name()), "{c:?}: names are distinct and not empty");
    }
    assert_eq!(Condition::VertexManifold.name(), "vertex_manifold");
}

#[test]
fn report_predicates_follow_the_grade() {
    let solid = analyze(&cubes(&[([0.0; 3], 1.0, false)]));
    assert!(solid.closed() && solid.oriented() && solid.manifold() && solid.is_solid());
    // An open box: oriented, not closed, not manifold.
    let (v, f) = cube([0.0; 3], 1.0, false, 0);
    let open = analyze(&mesh(v.clone(), &f[..5]));
    assert_eq!(open.condition, Condition::Oriented);
    assert!(open.oriented() && !open.closed() && !open.manifold());
    // One face turned: neither oriented nor closed.
    let mut turned = f.clone();
    turned[0].reverse();
    let bad = analyze(&mesh(v, &turned));
    assert!(!bad.oriented() && !bad.closed() && !bad.manifold(), "{:?}", bad.condition);
    // Two cubes sharing one corner index: closed and oriented, pinched, so not manifold.
    let (va, fa) = cube([0.0; 3], 1.0, false, 0);
    let (vb, fb) = cube([1.0; 3], 1.0, false, 8);
    let mut pos = va;
    pos.extend(vb);
    let faces: Vec<Vec<u32>> = fa.into_iter().chain(fb.into_iter().map(|f| f.into_iter().map(|k| if k == 8 { 7 } else { k }).collect())).collect();
    let pinched = analyze(&mesh(pos, &faces));
    assert!(pinched.closed() && pinched.oriented() && !pinched.manifold(), "{:?}", pinched.condition);
    assert_eq!(pinched.pinched_vertices, 1);
}

#[test]
fn volume_is_exact_far_from_the_origin_and_under_cancellation() {
    // An irregular tetrahedron a billion units out: about the bounding-box centre its fan
    // terms are small; about the origin (or any wrong centre) they are 1e27 and lose it.
    let o = [1e9, -2e9, 3e9];
    let c = [[0.0, 0.0, 0.0], [1.3, 0.2, 0.1], [0.4, 1.7, 0.3], [0.2, 0.5, 1.9]];
    let pos: Vec<[f64; 3]> = c.iter().map(|q| [o[0] + q[0], o[1] + q[1], o[2] + q[2]]).collect();
    let e = |k: usize| [pos[k][0] - pos[0][0], pos[k][1] - pos[0][1], pos[k][2] - pos[0][2]];
    let (a, b, d) = (e(1), e(2), e(3));
    let exact = (a[0] * (b[1] * d[2] - b[2] * d[1]) - a[1] * (b[0] * d[2] - b[2] * d[0]) + a[2] * (b[0] * d[1] - b[1] * d[0])) / 6.0;
    let tet = mesh(pos, &[vec![0, 2, 1], vec![0, 1, 3], vec![1, 2, 3], vec![0, 3, 2]]);
    let r = analyze(&tet);
    assert!(exact > 0.0 && (r.volume - exact).abs() <= 1e-9 * exact, "far tetrahedron: {} vs {exact}", r.volume);
    // A unit cube, then a 2^26 cube and the same cube inside out: the unit cube's terms are
    // added first and the huge exact terms (±2^75) swamp them; only the compensated sum
    // (Neumaier) gives 1 back.
    let h = (1u64 << 25) as f64;
    let m = cubes(&[([0.0; 3], 1.0, false), ([-h, -h, -h], 2.0 * h, false), ([-h, -h, -h], 2.0 * h, true)]);
    let (vol, _) = orgmesh::solid::validity::volume_and_area(&m);
    assert_eq!(vol, 1.0, "compensated sum under cancellation");
}

#[test]
fn zero_area_scale_follows_the_mesh_and_its_longest_edge() {
    // A tetrahedron whose base (0, 1, 2) is a sliver 1e-3 high on a 1000-long edge, listed so
    // that its longest edge is the closing one (2 → 0).
    let d = 1e-3;
    let pos = vec![[0.0, 0.0, 0.0], [500.0, d, 0.0], [1000.0, 0.0, 0.0], [500.0, 500.0, 1000.0]];
    let faces = vec![vec![0, 2, 1], vec![0, 1, 3], vec![1, 2, 3], vec![2, 0, 3]];
    let m = mesh(pos, &faces);
    // Twice its area (1.0) against tolerance × diagonal (1500) × longest edge (1000).
    let opts = |t: f64| AnalyzeOptions { zero_area_tolerance: t, ..AnalyzeOptions::default() };
    assert_eq!(analyze_with(&m, &opts(1e-6)).zero_area_faces, 1, "1.0 ≤ 1e-6 × 1500 × 1000");
    assert_eq!(analyze_with(&m, &opts(1e-7)).zero_area_faces, 0, "1.0 > 1e-7 × 1500 × 1000");
    assert_eq!(analyze_with(&m, &opts(8e-7)).zero_area_faces, 1, "the closing edge is the longest: 1.0 ≤ 8e-7 × 1500 × 1000, not × 500");
    // A flat mesh (all x equal) still has a scale: its diagonal in y and z.
    let flat = mesh(vec![[0.0, 0.0, 0.0], [0.0, 500.0, d], [0.0, 1000.0, 0.0]], &[vec![0, 1, 2], vec![0, 2, 1]]);
    assert_eq!(analyze_with(&flat, &opts(1e-6)).zero_area_faces, 2);
}

#[test]
fn a_face_indexing_one_past_the_last_vertex_is_degenerate_not_a_panic() {
    let (v, mut f) = cube([0.0; 3], 1.0, false, 0);
    f[0][1] = 8; // one past the last vertex
    let r = analyze(&mesh(v, &f));
    assert!(r.degenerate_faces >= 1 && r.volume.is_nan(), "{} degenerate, volume {}", r.degenerate_faces, r.volume);
    assert!(!r.is_solid());
}

#[test]
fn a_closed_shell_of_zero_volume_is_not_outward() {
    // One triangle both ways: closed and vertex-manifold, signed volume exactly 0.
    let m = mesh(vec![[0.0, 0.0, 0.0], [1.0, 0.1, 0.0], [0.2, 1.0, 0.3]], &[vec![0, 1, 2], vec![0, 2, 1]]);
    let r = analyze(&m);
    assert_eq!(r.volume, 0.0);
    assert_eq!(r.condition, Condition::VertexManifold);
}

#[test]
fn genus_is_given_for_closed_meshes_only() {
    // A tube (a cube without two opposite faces): Euler 0, even, but open: no genus.
    let (v, f) = cube([0.0; 3], 1.0, false, 0);
    let tube: Vec<Vec<u32>> = f.into_iter().skip(2).collect();
    let r = analyze(&mesh(v, &tube));
    assert_eq!(r.euler, 0);
    assert!(r.condition < Condition::Closed);
    assert_eq!(r.genus, None);
}

#[test]
fn nesting_is_judged_for_closed_meshes_only() {
    // An open box inside a cube: not closed, so its orientation against the nesting is not
    // judged (it would be misnested if it were closed).
    let (mut pos, mut faces) = cube([0.0; 3], 10.0, false, 0);
    let (v, f) = cube([4.0; 3], 1.0, false, 8);
    pos.extend(v);
    faces.extend(f.into_iter().take(5));
    let r = analyze(&mesh(pos, &faces));
    assert_eq!(r.components, 2);
    assert!(r.condition < Condition::Closed);
    assert_eq!(r.misnested_shells, Some(0));
}

#[test]
fn three_disjoint_tori_have_genus_three() {
    // Three full-turn bands on one grid: three tori, side by side radially.
    use orgmesh::geometry::CylFrame;
    use orgmesh::scan::Placement;
    use orgmesh::solid::{IntervalSolid, SolidOptions};
    let grid = GridSpec::new(4, 12, Closure::FullTurn, Sampling::Sequential).unwrap();
    let p = Placement { grid, theta_step_deg: 30.0, theta0_deg: 0.0, z_step: 1.0, z0: 0.0 };
    let n = grid.samples();
    let layers = (0..3).map(|k| (vec![1.0 + 2.0 * k as f64; n], vec![2.0 + 2.0 * k as f64; n])).collect();
    let s = IntervalSolid::from_layers(grid, layers).unwrap();
    let m = s.assemble(&Topology::new(grid, MeshKind::Quad).unwrap(), &CylFrame::new(&p), None, &SolidOptions::default()).unwrap();
    let r = analyze(&m);
    assert!(r.is_solid(), "{:?}", r.condition);
    assert_eq!((r.components, r.euler, r.genus), (3, 0, Some(3)));
}
