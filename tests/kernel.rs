//! Kernel invariants: exact polyhedral volumes, Euler characteristics, face counts,
//! topology independence from radii, volume identities, element volumes.

use orgmesh::geometry::CylFrame;
use orgmesh::solid::validity::{analyze, Condition};
use orgmesh::solid::{assemble, CapStyle, Inner, Intervals, SolidOptions};
use orgmesh::synth;
use orgmesh::*;

const KINDS: [MeshKind; 3] = [MeshKind::Quad, MeshKind::Tri, MeshKind::TriAlt];
const ALL_KINDS: [MeshKind; 6] = [MeshKind::Quad, MeshKind::Tri, MeshKind::TriAlt, MeshKind::Hex, MeshKind::Trapezoid, MeshKind::Rhombus];
const CAPS: [CapStyle; 2] = [CapStyle::Polygon, CapStyle::Fan];

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn profile(z: f64) -> f64 {
    20.0 + 6.0 * (z / 9.0).sin() + 0.05 * z
}

fn opts(mode: Mode, kind: MeshKind, cap: CapStyle) -> ReconstructOptions {
    ReconstructOptions { mode, kind, cap, ..Default::default() }
}

#[test]
fn revolution_volumes_are_exact_polyhedral_frusta() {
    let (rows, cols, z0, z1) = (37, 48, -5.0, 70.0);
    for sector in [None, Some(100.0), Some(250.0)] {
        let scan = synth::sample(rows, cols, z0, z1, sector, |_, z| profile(z));
        let exact_obj = synth::revolution_volume(rows, cols, z0, z1, sector, profile);
        // Every kind whose triangles are lattice triangles is exact: quads and triangles by
        // their polygons, rhombi (two lattice triangles each), hexagons once fanned around their
        // centres. Trapezoids skip the centre sample, so they are another polyhedron.
        for kind in ALL_KINDS.into_iter().filter(|&k| k != MeshKind::Trapezoid) {
            // Measured volume of the exact representation.
            let exact_of = |rec: &Reconstruction| if kind == MeshKind::Hex { rec.triangulated.volume } else { rec.report.volume };
            for cap in CAPS {
                let rec = reconstruct(&scan, &opts(Mode::Object, kind, cap)).unwrap();
                assert!(rel(exact_of(&rec), exact_obj) < 1e-9, "object {sector:?} {kind:?} {cap:?}: {} vs {exact_obj}", rec.report.volume);
                assert_eq!(rec.report.condition, Condition::Solid);
                assert_eq!(rec.report.euler, 2);
                // Scene mode: the cut-off prism minus the object.
                let mut s2 = scan.clone();
                s2.meta.cutoff = Some(40.0);
                let rec = reconstruct(&s2, &opts(Mode::Scene, kind, cap)).unwrap();
                let prism = synth::revolution_volume(rows, cols, z0, z1, sector, |_| 40.0);
                assert!(rel(exact_of(&rec), prism - exact_obj) < 1e-9, "scene {sector:?} {kind:?} {cap:?}");
                assert_eq!(rec.report.condition, Condition::Solid);
                let want_euler = if sector.is_none() { 0 } else { 2 };
                assert_eq!(rec.report.euler, want_euler, "scene {sector:?}");
                assert_eq!(rec.report.genus, Some(if sector.is_none() { 1 } else { 0 }));
            }
        }
    }
}

#[test]
fn object_plus_scene_equals_cutoff_prism_for_any_surface() {
    let scan = synth::sample(25, 31, 0.0, 50.0, None, |t, z| synth::vase_radius(15.0, 5.0, 50.0, 0.2, 3.0, t, z));
    let mut s2 = scan.clone();
    s2.meta.cutoff = Some(30.0);
    let prism_scan = synth::sample(25, 31, 0.0, 50.0, None, |_, _| 30.0);
    for kind in KINDS {
        let o = reconstruct(&scan, &opts(Mode::Object, kind, CapStyle::Polygon)).unwrap().report.volume;
        let s = reconstruct(&s2, &opts(Mode::Scene, kind, CapStyle::Fan)).unwrap().report.volume;
        let p = reconstruct(&prism_scan, &opts(Mode::Object, kind, CapStyle::Fan)).unwrap().report.volume;
        assert!(rel(o + s, p) < 1e-12, "{kind:?}: {o} + {s} != {p}");
    }
}

#[test]
fn smooth_shapes_converge_to_analytic_volume() {
    // Off-axis ellipsoid containing the axis: a=30, b=22, c=40, cx=8.
    let (a, b, c, cx): (f64, f64, f64, f64) = (30.0, 22.0, 40.0, 8.0);
    let zmax = 0.9 * c * (1.0 - cx * cx / (a * a)).sqrt();
    let exact = synth::ellipsoid_slab_volume(a, b, c, -zmax, zmax);
    let mut errs = Vec::new();
    for n in [16usize, 32, 64] {
        let scan = synth::sample(n + 1, 2 * n, -zmax, zmax, None, |t, z| synth::ellipsoid_radius(a, b, c, cx, t, z));
        let v = reconstruct(&scan, &ReconstructOptions::default()).unwrap().report.volume;
        errs.push(rel(v, exact));
    }
    assert!(errs[0] > errs[1] && errs[1] > errs[2] && errs[2] < 2e-3, "ellipsoid errors {errs:?}");
    assert!(errs[0] / errs[1] > 3.0 && errs[1] / errs[2] > 3.0, "second-order convergence expected: {errs:?}");
    // Lobed vase.
    let (r0, amp, h, eps) = (20.0, 6.0, 60.0, 0.15);
    let exact = synth::vase_volume(r0, amp, h, eps);
    let mut errs = Vec::new();
    for n in [16usize, 32, 64] {
        let scan = synth::sample(n + 1, 4 * n, 0.0, h, None, |t, z| synth::vase_radius(r0, amp, h, eps, 5.0, t, z));
        let v = reconstruct(&scan, &ReconstructOptions::default()).unwrap().report.volume;
        errs.push(rel(v, exact));
    }
    assert!(errs[0] > errs[1] && errs[1] > errs[2] && errs[2] < 2e-3, "vase errors {errs:?}");
}

#[test]
fn face_counts_follow_closed_formulas() {
    for (rows, cols, sector) in [(5usize, 7usize, None), (6, 8, Some(90.0)), (2, 3, None), (2, 2, Some(30.0))] {
        let scan = synth::sample(rows, cols, 0.0, 10.0, sector, |_, _| 5.0);
        let cells = (rows - 1) * if sector.is_some() { cols - 1 } else { cols };
        for kind in KINDS {
            let sheet = if kind == MeshKind::Quad { cells } else { 2 * cells };
            let topo = Topology::new(reconstruct(&scan, &opts(Mode::Object, kind, CapStyle::Fan)).unwrap().placement.grid, kind).unwrap();
            assert_eq!(topo.face_count(), sheet);
            assert_eq!(topo.faces().len(), sheet);
            let cap_edges = if sector.is_some() { cols - 1 } else { cols };
            let walls = if sector.is_some() { 2 * (rows - 1) } else { 0 };
            // Fan caps: one face per boundary edge.
            let fan = reconstruct(&scan, &opts(Mode::Object, kind, CapStyle::Fan)).unwrap();
            assert_eq!(fan.report.faces, sheet + 2 * cap_edges + walls);
            let scene_fan = reconstruct(&scan, &opts(Mode::Scene, kind, CapStyle::Fan)).unwrap();
            assert_eq!(scene_fan.report.faces, 2 * sheet + 2 * cap_edges + walls);
            // Polygon caps: one face per cap and wall (a full-turn scene annulus stays quads).
            let poly = reconstruct(&scan, &opts(Mode::Object, kind, CapStyle::Polygon)).unwrap();
            let merged = if sector.is_some() { 4 } else { 2 };
            assert_eq!(poly.report.faces, sheet + merged);
            let scene_poly = reconstruct(&scan, &opts(Mode::Scene, kind, CapStyle::Polygon)).unwrap();
            let scene_closing = if sector.is_some() { 4 } else { 2 * cols };
            assert_eq!(scene_poly.report.faces, 2 * sheet + scene_closing);
            // Vertices: samples, plus axis points (fan caps or sector walls) or cut-off points.
            let axis = if sector.is_some() { rows } else { 2 };
            assert_eq!(fan.report.vertices, rows * cols + axis);
            assert_eq!(poly.report.vertices, rows * cols + if sector.is_some() { rows } else { 0 });
            assert_eq!(scene_fan.report.vertices, 2 * rows * cols);
        }
    }
}

#[test]
fn face_listing_does_not_depend_on_radii() {
    let a = synth::sample(9, 12, 0.0, 8.0, None, |t, z| 3.0 + t.sin() + z);
    let b = synth::sample(9, 12, 0.0, 8.0, None, |t, z| 50.0 + 40.0 * (7.0 * t + z).cos());
    for kind in ALL_KINDS {
        for mode in [Mode::Object, Mode::Scene] {
            for cap in CAPS {
                let ra = reconstruct(&a, &opts(mode, kind, cap)).unwrap();
                let rb = reconstruct(&b, &opts(mode, kind, cap)).unwrap();
                assert_eq!(ra.mesh.faces, rb.mesh.faces, "{kind:?} {mode:?} {cap:?}");
                assert_eq!(ra.topology.faces(), rb.topology.faces());
            }
        }
    }
}

#[test]
fn boundary_matches_edges_used_once() {
    for sector in [None, Some(120.0)] {
        let scan = synth::sample(6, 7, 0.0, 5.0, sector, |_, _| 1.0);
        let grid = scan.placement().unwrap().grid;
        for kind in ALL_KINDS {
            let topo = Topology::new(grid, kind).unwrap();
            let mut count = std::collections::HashMap::new();
            for f in topo.faces().iter() {
                for k in 0..f.len() {
                    *count.entry((f[k], f[(k + 1) % f.len()])).or_insert(0) += 1;
                }
            }
            let mut once: Vec<(u32, u32)> = count.keys().copied().filter(|&(a, b)| !count.contains_key(&(b, a))).collect();
            let mut structural: Vec<(u32, u32)> = topo.boundary().iter().map(|e| (e.from.0, e.to.0)).collect();
            once.sort();
            structural.sort();
            assert_eq!(once, structural, "{kind:?} {sector:?}");
        }
    }
}

#[test]
fn measured_samples_keep_their_vertex_ids() {
    let scan = synth::sample(5, 6, 0.0, 4.0, Some(60.0), |t, z| 2.0 + t + z);
    for mode in [Mode::Object, Mode::Scene] {
        let rec = reconstruct(&scan, &opts(mode, MeshKind::Quad, CapStyle::Polygon)).unwrap();
        let frame = CylFrame::new(&rec.placement);
        for i in 0..5 {
            for j in 0..6 {
                assert_eq!(rec.mesh.positions[i * 6 + j], frame.point(i, j, scan.r(i, j)));
            }
        }
    }
}

#[test]
fn element_volumes_sum_to_solid_volume() {
    let scan = synth::sample(11, 13, 0.0, 20.0, Some(200.0), |t, z| 8.0 + 2.0 * (3.0 * t).sin() + 0.1 * z);
    for mode in [Mode::Object, Mode::Scene] {
        let mut s = scan.clone();
        s.meta.cutoff = Some(15.0);
        let rec = reconstruct(&s, &opts(mode, MeshKind::Quad, CapStyle::Fan)).unwrap();
        let el = rec.elements();
        assert_eq!(el.len(), 10 * 12);
        let mut total = 0.0;
        for k in 0..el.len() {
            let v = element_volume(&el.positions, el.element(k));
            assert!(v > 0.0, "element {k} has volume {v}");
            total += v;
        }
        assert!(rel(total, rec.report.volume) < 1e-12, "{mode:?}: {total} vs {}", rec.report.volume);
    }
}

/// Volume of a VTK wedge or hexahedron by its faces, outer sheet quad split from its first
/// corner as the solid does.
fn element_volume(p: &[[f64; 3]], e: &[u32]) -> f64 {
    let faces: Vec<Vec<u32>> = if e.len() == 6 {
        // wedge: (0,1,2) = (axis, a, b) counter-clockwise from +z, (3,4,5) = (axis, d, c) above.
        vec![
            vec![e[0], e[2], e[1]],
            vec![e[3], e[4], e[5]],
            vec![e[0], e[1], e[4], e[3]],
            vec![e[1], e[2], e[5], e[4]],
            vec![e[2], e[0], e[3], e[5]],
        ]
    } else {
        // hexahedron: base (0,1,2,3) normal toward (4..7).
        vec![
            vec![e[0], e[3], e[2], e[1]],
            vec![e[4], e[5], e[6], e[7]],
            vec![e[0], e[1], e[5], e[4]],
            vec![e[1], e[2], e[6], e[5]],
            vec![e[2], e[3], e[7], e[6]],
            vec![e[0], e[4], e[7], e[3]],
        ]
    };
    let mut mesh = PolyMesh { positions: p.to_vec(), ..Default::default() };
    for f in &faces {
        mesh.faces.push(f);
        mesh.tags.push(FaceTag::Unknown);
    }
    orgmesh::solid::validity::volume_and_area(&mesh).0
}

#[test]
fn analyzer_agrees_with_truck_on_edges() {
    use truck_meshalgo::analyzers::Topology as _;
    use truck_polymesh::{Faces, PolygonMesh, Point3, StandardAttributes, StandardVertex};
    let scan = synth::demo_scan();
    for mode in [Mode::Object, Mode::Scene] {
        let rec = reconstruct(&scan, &opts(mode, MeshKind::TriAlt, CapStyle::Polygon)).unwrap();
        let faces: Vec<Vec<StandardVertex>> =
            rec.mesh.faces.iter().map(|f| f.iter().map(|&v| StandardVertex { pos: v as usize, uv: None, nor: None }).collect()).collect();
        let attrs = StandardAttributes {
            positions: rec.mesh.positions.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect(),
            ..Default::default()
        };
        let pm = PolygonMesh::new(attrs, Faces::from_iter(faces));
        assert_eq!(pm.shell_condition(), truck_meshalgo::analyzers::ShellCondition::Closed);
        // Break it: flip one face → not oriented for both analyzers.
        let mut bad = rec.mesh.clone();
        let mut list = PolyList::new();
        for (k, f) in bad.faces.iter().enumerate() {
            let mut f = f.to_vec();
            if k == 3 {
                f.reverse();
            }
            list.push(&f);
        }
        bad.faces = list;
        assert_eq!(analyze(&bad).condition, Condition::Regular);
    }
}

#[test]
fn analyzer_catches_traps() {
    let cube_pts = |o: [f64; 3]| -> Vec<[f64; 3]> {
        (0..8).map(|k| [o[0] + (k & 1) as f64, o[1] + ((k >> 1) & 1) as f64, o[2] + ((k >> 2) & 1) as f64]).collect()
    };
    let cube_faces = |b: u32| -> Vec<[u32; 4]> {
        [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]].map(|f| f.map(|v| v + b)).to_vec()
    };
    let build = |pts: Vec<[f64; 3]>, faces: Vec<[u32; 4]>| {
        let mut m = PolyMesh { positions: pts, ..Default::default() };
        for f in faces {
            m.faces.push(&f);
            m.tags.push(FaceTag::Unknown);
        }
        m
    };
    let good = build(cube_pts([0.0; 3]), cube_faces(0));
    let r = analyze(&good);
    assert_eq!(r.condition, Condition::Solid);
    assert!(rel(r.volume, 1.0) < 1e-15 && rel(r.area, 6.0) < 1e-15 && r.euler == 2 && r.genus == Some(0));
    // Inside out: closed, manifold, negative volume.
    let inv = build(cube_pts([0.0; 3]), cube_faces(0).into_iter().map(|[a, b, c, d]| [a, d, c, b]).collect());
    assert_eq!(analyze(&inv).condition, Condition::VertexManifold);
    // Two cubes sharing one vertex (a pinch): closed, oriented, not vertex-manifold.
    let mut pts = cube_pts([0.0; 3]);
    pts.extend(cube_pts([1.0; 3]));
    let mut faces = cube_faces(0);
    let mut second = cube_faces(8);
    for f in &mut second {
        for v in f.iter_mut() {
            if *v == 8 {
                *v = 7; // corner (1,1,1) of the first cube
            }
        }
    }
    faces.extend(second);
    let pinched = analyze(&build(pts, faces));
    assert_eq!(pinched.condition, Condition::Closed);
    assert_eq!(pinched.pinched_vertices, 1);
    // Two cubes sharing an edge: the edge has four faces.
    let mut pts = cube_pts([0.0; 3]);
    pts.extend(cube_pts([1.0, 1.0, 0.0]));
    let mut faces = cube_faces(0);
    let map = |v: u32| match v {
        8 => 3,  // (1,1,0) of the second is (1,1,0) of the first
        12 => 7, // (1,1,1)
        v => v,
    };
    faces.extend(cube_faces(8).into_iter().map(|f| f.map(map)));
    assert_eq!(analyze(&build(pts, faces)).condition, Condition::Irregular);
    // Missing face: oriented but open.
    let open = build(cube_pts([0.0; 3]), cube_faces(0)[1..].to_vec());
    let r = analyze(&open);
    assert_eq!((r.condition, r.boundary_edges), (Condition::Oriented, 4));
}

#[test]
fn assembly_rejects_empty_intervals() {
    let scan = synth::sample(3, 4, 0.0, 2.0, None, |_, _| 1.0);
    let p = scan.placement().unwrap();
    let topo = Topology::new(p.grid, MeshKind::Quad).unwrap();
    let frame = CylFrame::new(&p);
    let outer = vec![1.0; 12];
    let mut inner = vec![0.5; 12];
    inner[5] = 1.0;
    let e = assemble(&topo, &frame, &Intervals { inner: Inner::Radii(&inner), outer: &outer }, None, &SolidOptions::default());
    assert!(matches!(e, Err(orgmesh::solid::AssemblyError::EmptyInterval { i: 1, j: 1, .. })));
}

#[test]
fn triangulation_keeps_volume_and_validity() {
    let scan = synth::demo_scan();
    for mode in [Mode::Object, Mode::Scene] {
        for sector in [false, true] {
            let mut s = scan.clone();
            if sector {
                s.meta.theta_step_deg = Some(1.0);
                s.meta.closure = orgmesh::scan::ClosureSpec::Sector;
            }
            let rec = reconstruct(&s, &opts(mode, MeshKind::Quad, CapStyle::Polygon)).unwrap();
            let tri = rec.mesh.triangulated();
            let r = analyze(&tri);
            assert_eq!(r.condition, Condition::Solid);
            assert!(tri.faces.iter().all(|f| f.len() == 3));
            assert_eq!(r.faces, rec.report.triangles);
            assert!(rel(r.volume, rec.report.volume) < 1e-12);
            assert!(rel(r.area, rec.report.area) < 1e-9, "{mode:?} sector={sector}: {} vs {}", r.area, rec.report.area);
        }
    }
}

#[test]
fn radii_below_resolution_are_voids_not_degenerate_faces() {
    // Found by fuzzing: denormal radii next to a 5e4 spike left a needle whose volume sign was
    // rounding noise. Such radii are voids below `min_range_ratio` of the largest one.
    let mut r = vec![6.4e-314; 17 * 23];
    r[2 * 23 + 12] = 48899.83;
    r[5 * 23 + 3] = 1e-300;
    r[9 * 23 + 20] = 3.0;
    let scan = Scan::new(17, 23, r, ScanMeta::default()).unwrap();
    assert_eq!(scan.count(SampleStatus::Valid), 2); // 48899.83 and 3.0
    for mode in [Mode::Object, Mode::Scene] {
        let rec = reconstruct(&scan, &ReconstructOptions { mode, ..Default::default() }).unwrap();
        assert_eq!(rec.report.condition, Condition::Solid);
    }
}
