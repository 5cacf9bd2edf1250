//! The organized mesh family (issue: hexagonal, rhombic, trapezoidal meshing): closed face-count
//! formulas, validity in every mode and closure, and volume relations between kinds.

use orgmesh::scan::ClosureSpec;
use orgmesh::solid::validity::{analyze, Condition};
use orgmesh::*;

const FAMILY: [MeshKind; 3] = [MeshKind::Hex, MeshKind::Trapezoid, MeshKind::Rhombus];

fn scan(rows: usize, cols: usize, sector: Option<f64>, sampling: Sampling) -> Scan {
    let mut s = synth::sample(rows, cols, 0.0, 30.0, sector, |t, z| synth::vase_radius(12.0, 3.0, 30.0, 0.1, 3.0, t, z));
    s.meta.sampling = sampling;
    s
}

fn rec(s: &Scan, kind: MeshKind, mode: Mode) -> Reconstruction {
    reconstruct(s, &ReconstructOptions { kind, mode, cap: CapStyle::Fan, ..Default::default() }).unwrap()
}

/// Integers in `[a, b]` congruent to `r` mod 3.
fn count_mod3(a: i64, b: i64, r: i64) -> i64 {
    if b < a {
        return 0;
    }
    let f = |x: i64| (x - r).div_euclid(3);
    f(b) - f(a - 1)
}

/// Hexagon centres by the closed formula: interior samples of lattice colour 0.
/// Full turn with `cols % 3 == 0`: `(rows − 2)·cols/3`. Sector: per interior row `i`, the
/// columns `1..=cols−2` congruent to `−i` (sequential) or `⌊i/2⌋ + i` (interlaced) mod 3.
fn centres_formula(rows: usize, cols: usize, sector: bool, sampling: Sampling) -> usize {
    if !sector {
        assert_eq!(cols % 3, 0);
        return (rows - 2) * cols / 3;
    }
    (1..rows as i64 - 1)
        .map(|i| {
            let r = match sampling {
                Sampling::Sequential => (-i).rem_euclid(3),
                Sampling::Interlaced => (i / 2 + i).rem_euclid(3),
            };
            count_mod3(1, cols as i64 - 2, r)
        })
        .sum::<i64>() as usize
}

#[test]
fn family_face_counts_follow_closed_formulas() {
    for sampling in [Sampling::Sequential, Sampling::Interlaced] {
        for (rows, cols, sector) in [(9usize, 12usize, None), (10, 21, None), (8, 11, Some(60.0)), (11, 14, Some(150.0)), (3, 9, None)] {
            let s = scan(rows, cols, sector, sampling);
            let grid = s.placement().unwrap().grid;
            let h = centres_formula(rows, cols, sector.is_some(), sampling);
            let cells = (rows - 1) * if sector.is_some() { cols - 1 } else { cols };
            let tris = 2 * cells - 6 * h;
            for (kind, per) in [(MeshKind::Hex, 1), (MeshKind::Trapezoid, 2), (MeshKind::Rhombus, 3)] {
                let topo = Topology::new(grid, kind).unwrap();
                assert_eq!(topo.hex_centres().len(), h, "{sampling:?} {rows}x{cols} {sector:?}");
                assert_eq!(topo.face_count(), tris + per * h);
                let faces = topo.faces();
                assert_eq!(faces.len(), tris + per * h);
                let sides = |n: usize| faces.iter().filter(|f| f.len() == n).count();
                let (want6, want4) = match kind {
                    MeshKind::Hex => (h, 0),
                    _ => (0, per * h),
                };
                assert_eq!((sides(6), sides(4), sides(3)), (want6, want4, tris), "{kind:?}");
            }
        }
    }
}

#[test]
fn seams_whose_column_count_is_not_a_multiple_of_three_still_close() {
    for sampling in [Sampling::Sequential, Sampling::Interlaced] {
        for cols in [10usize, 11, 13, 14, 64] {
            let s = scan(12, cols, None, sampling);
            for kind in FAMILY {
                for mode in [Mode::Object, Mode::Scene] {
                    let r = rec(&s, kind, mode);
                    assert_eq!(r.report.condition, Condition::Solid);
                    let h = r.topology.hex_centres().len();
                    // Each of the 10 interior rows holds ⌊C/3⌋ or ⌈C/3⌉ colour-0 samples and
                    // loses at most one of them to a conflict across the seam.
                    assert!(h <= 10 * cols.div_ceil(3) && h + 10 >= 10 * (cols / 3), "{cols}: {h}");
                }
            }
        }
    }
}

#[test]
fn every_kind_mode_closure_and_sampling_is_a_valid_solid() {
    for sampling in [Sampling::Sequential, Sampling::Interlaced] {
        for sector in [None, Some(120.0), Some(300.0)] {
            for kind in FAMILY {
                for mode in [Mode::Object, Mode::Scene] {
                    for cap in [CapStyle::Polygon, CapStyle::Fan] {
                        let s = scan(14, 31, sector, sampling);
                        let r = reconstruct(&s, &ReconstructOptions { kind, mode, cap, ..Default::default() }).unwrap();
                        assert_eq!(r.report.condition, Condition::Solid);
                        let poly = analyze(&r.mesh.compacted());
                        assert_eq!((poly.condition, poly.unused_vertices), (Condition::Solid, 0));
                        let tri = analyze(&r.mesh.triangulated());
                        assert_eq!(tri.condition, Condition::Solid);
                        assert!((tri.volume - r.triangulated.volume).abs() < 1e-9 * tri.volume);
                        let euler = if sector.is_none() && mode == Mode::Scene { 0 } else { 2 };
                        assert_eq!((r.report.euler, tri.euler), (euler, euler));
                    }
                }
            }
        }
    }
}

#[test]
fn lattice_kinds_share_one_volume() {
    // Rhombi are two lattice triangles each and hexagons fan around their centre into the
    // same six, so rhombus polygons, triangulated hexagons and `tri` are one polyhedron.
    for sampling in [Sampling::Sequential, Sampling::Interlaced] {
        let s = scan(20, 45, None, sampling);
        let tri = rec(&s, MeshKind::Tri, Mode::Object).report.volume;
        let rh = rec(&s, MeshKind::Rhombus, Mode::Object).report.volume;
        let hex = rec(&s, MeshKind::Hex, Mode::Object).triangulated.volume;
        assert!((rh - tri).abs() < 1e-12 * tri && (hex - tri).abs() < 1e-12 * tri, "{tri} {rh} {hex}");
    }
}

#[test]
fn hexagons_use_far_fewer_faces_than_quads() {
    let s = synth::sample(129, 255, 0.0, 60.0, None, |t, z| synth::vase_radius(20.0, 6.0, 60.0, 0.15, 5.0, t, z));
    let quad = rec(&s, MeshKind::Quad, Mode::Object).report.faces;
    let hex = rec(&s, MeshKind::Hex, Mode::Object).report.faces;
    assert!((hex as f64) <= 0.7 * quad as f64, "hex {hex} vs quad {quad}");
}

#[test]
fn interlaced_scans_refuse_tri_alt_and_too_coarse_hexagons() {
    let s = scan(6, 12, None, Sampling::Interlaced);
    assert!(matches!(
        reconstruct(&s, &ReconstructOptions { kind: MeshKind::TriAlt, ..Default::default() }),
        Err(ReconstructError::Topology(_))
    ));
    let mut coarse = scan(6, 4, None, Sampling::Sequential);
    coarse.meta.closure = ClosureSpec::Full;
    assert!(matches!(
        reconstruct(&coarse, &ReconstructOptions { kind: MeshKind::Hex, ..Default::default() }),
        Err(ReconstructError::Scan(orgmesh::scan::ScanError::WideCell { .. }))
    ));
}

mod resampling {
    use orgmesh::scan::resample::{resample, Resample, ResampleError, ResampleMode};
    use orgmesh::*;

    fn profile(z: f64) -> f64 {
        15.0 + 4.0 * (z / 7.0).sin()
    }

    #[test]
    fn picking_gives_the_coarse_grid_exactly() {
        // 61 rows × 120 columns picked at 1/4 × 1/3 is the 21 × 30 grid itself.
        let fine = synth::sample(61, 120, 0.0, 60.0, None, |_, z| profile(z));
        let coarse = resample(&fine, &Resample { theta: 4, z: 3, mode: ResampleMode::Pick }).unwrap();
        assert_eq!((coarse.rows(), coarse.cols()), (21, 30));
        let direct = synth::sample(21, 30, 0.0, 60.0, None, |_, z| profile(z));
        assert_eq!(coarse.radii(), direct.radii());
        let v = reconstruct(&coarse, &ReconstructOptions::default()).unwrap().report.volume;
        let exact = synth::revolution_volume(21, 30, 0.0, 60.0, None, profile);
        assert!((v - exact).abs() < 1e-9 * exact);
    }

    #[test]
    fn averaging_places_samples_at_block_centres() {
        // A radius linear in i and j averages to its value at the block centre.
        let meta = ScanMeta { theta_step_deg: Some(2.0), z_step: 0.5, closure: orgmesh::scan::ClosureSpec::Sector, ..ScanMeta::default() };
        let s = Scan::from_fn(40, 31, meta, |i, j| 10.0 + 0.1 * i as f64 + 0.05 * j as f64).unwrap();
        let a = resample(&s, &Resample { theta: 3, z: 4, mode: ResampleMode::Average }).unwrap();
        assert_eq!((a.rows(), a.cols()), (10, 10));
        let p = a.placement().unwrap();
        assert!((p.theta_step_deg - 6.0).abs() < 1e-12 && (p.theta0_deg - 2.0).abs() < 1e-12);
        assert!((p.z_step - 2.0).abs() < 1e-12 && (p.z0 - 0.75).abs() < 1e-12);
        for i in 0..10 {
            for j in 0..10 {
                let want = 10.0 + 0.1 * (4.0 * i as f64 + 1.5) + 0.05 * (3.0 * j as f64 + 1.0);
                assert!((a.r(i, j) - want).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn averaging_skips_voids_and_keeps_all_void_blocks_void() {
        let meta = ScanMeta { theta_step_deg: Some(10.0), ..ScanMeta::default() };
        let mut r = vec![5.0; 8 * 36];
        r[0] = f64::NAN; // one void in block (0, 0)
        for q in [2, 3, 38, 39] {
            r[q] = f64::NAN; // block (0, 1) entirely void
        }
        let s = Scan::new(8, 36, r, meta).unwrap();
        let a = resample(&s, &Resample { theta: 2, z: 2, mode: ResampleMode::Average }).unwrap();
        assert_eq!(a.status()[0], SampleStatus::Valid);
        assert_eq!(a.status()[1], SampleStatus::Void);
        assert_eq!(a.count(SampleStatus::Void), 1);
    }

    #[test]
    fn seams_and_interlacing_constrain_the_factors() {
        let s = synth::sample(10, 30, 0.0, 9.0, None, |_, _| 3.0);
        assert!(matches!(resample(&s, &Resample { theta: 4, z: 1, mode: ResampleMode::Pick }), Err(ResampleError::SeamMismatch { cols: 30, k: 4 })));
        assert!(matches!(resample(&s, &Resample { theta: 0, z: 1, mode: ResampleMode::Pick }), Err(ResampleError::ZeroFactor { .. })));
        let mut il = s.clone();
        il.meta.sampling = Sampling::Interlaced;
        assert!(matches!(resample(&il, &Resample { theta: 2, z: 1, mode: ResampleMode::Pick }), Err(ResampleError::Interlaced { .. })));
        assert!(matches!(resample(&il, &Resample { theta: 1, z: 3, mode: ResampleMode::Average }), Err(ResampleError::Interlaced { .. })));
        let odd = resample(&il, &Resample { theta: 1, z: 3, mode: ResampleMode::Pick }).unwrap();
        assert_eq!(odd.meta.sampling, Sampling::Interlaced);
        let even = resample(&il, &Resample { theta: 1, z: 2, mode: ResampleMode::Pick }).unwrap();
        assert_eq!(even.meta.sampling, Sampling::Sequential);
        // The paper's 1/10 × 1/10 on the real head scan.
        let fran = Scan::new(512, 510, vec![100.0; 512 * 510], ScanMeta { z_step: 0.8, ..ScanMeta::default() }).unwrap();
        let t = resample(&fran, &Resample { theta: 10, z: 10, mode: ResampleMode::Average }).unwrap();
        assert_eq!((t.rows(), t.cols()), (51, 51));
    }
}

mod mixed {
    use orgmesh::solid::validity::{analyze, Condition};
    use orgmesh::*;

    fn lcg(seed: &mut u64) -> u64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        *seed >> 33
    }

    #[test]
    fn any_region_map_closes_with_transition_triangles() {
        let mut seed = 7u64;
        for sampling in [Sampling::Sequential, Sampling::Interlaced] {
            for sector in [None, Some(200.0)] {
                for round in 0..6 {
                    let (rows, cols) = (9 + round, 14 + 3 * round);
                    let mut s = synth::sample(rows, cols, 0.0, 20.0, sector, |t, z| synth::vase_radius(10.0, 2.0, 20.0, 0.1, 3.0, t, z));
                    s.meta.sampling = sampling;
                    let map: Vec<u8> = (0..rows * cols).map(|_| (lcg(&mut seed) % 2) as u8).collect();
                    for mode in [Mode::Object, Mode::Scene] {
                        let opts = ReconstructOptions { kind: MeshKind::Mixed, mode, regions: Some(Regions::Map(map.clone())), ..Default::default() };
                        let r = reconstruct(&s, &opts).unwrap();
                        assert_eq!(r.report.condition, Condition::Solid);
                        assert_eq!(analyze(&r.mesh.triangulated()).condition, Condition::Solid);
                        let sides = &r.report.faces_by_sides;
                        assert!(sides.iter().any(|&(n, _)| n == 3) && sides.iter().any(|&(n, _)| n == 4), "{sides:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_recorded_choice_rebuilds_the_listing_without_the_radii() {
        let a = synth::sample(30, 60, 0.0, 40.0, None, |t, z| synth::vase_radius(15.0, 5.0, 40.0, 0.2, 4.0, t, z));
        let b = synth::sample(30, 60, 0.0, 40.0, None, |t, z| 30.0 + 10.0 * (3.0 * t).sin() * (z / 9.0).cos());
        let rule = ReconstructOptions { kind: MeshKind::Mixed, regions: Some(Regions::HexBelowCurvature(0.05)), ..Default::default() };
        let ra = reconstruct(&a, &rule).unwrap();
        let map = ra.regions.clone().unwrap();
        assert!(map.contains(&0) && map.contains(&1), "the rule should pick both regions here");
        // The same map on another scan of the same grid gives the same listing.
        let replay = ReconstructOptions { kind: MeshKind::Mixed, regions: Some(Regions::Map(map.clone())), ..Default::default() };
        let rb = reconstruct(&b, &replay).unwrap();
        assert_eq!(ra.mesh.faces, rb.mesh.faces);
        assert_eq!(ra.topology.faces(), Topology::mixed(ra.placement.grid, &map).unwrap().faces());
        // All-quad and all-hexagon maps are the plain kinds.
        let grid = ra.placement.grid;
        assert_eq!(Topology::mixed(grid, &vec![1; 1800]).unwrap().faces(), Topology::new(grid, MeshKind::Hex).unwrap().faces());
        let quads = Topology::mixed(grid, &vec![0; 1800]).unwrap().faces();
        assert!(quads.iter().all(|f| f.len() == 4) && quads.len() == grid.cells());
        assert!(Topology::mixed(grid, &[0; 5]).is_err());
        assert!(matches!(reconstruct(&a, &ReconstructOptions { kind: MeshKind::Mixed, ..Default::default() }), Err(ReconstructError::NoRegions)));
    }
}
