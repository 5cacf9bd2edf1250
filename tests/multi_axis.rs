//! Multi-axis merges against ground truth: a closed torus (a through-hole no single
//! cylindrical scan can see) scanned by the virtual scanner about several axes, each scan's
//! solid placed in world coordinates by its frame, the solids intersected. Misses are empty
//! rays (they carve); the figures are in docs/MULTI-AXIS.md.

use orgmesh::solid::general::{merge, BooleanOp, BooleanOptions};
use orgmesh::{analyze, reconstruct, scan_mesh, Axis, Condition, Misses, PolyMesh, ReconstructOptions, ScanOptions, Scanner};

/// Four horizontal axes, each crossing the hole at its own height: an object-mode solid holds
/// its own axis wherever a ray hit, so axes that cross inside the hole would all keep the
/// crossing point, a spike in the middle of the ring.
fn axes() -> Vec<Axis> {
    let d: [[f64; 3]; 4] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, -1.0, 0.0]];
    let p: [[f64; 3]; 4] = [[0.13, -0.11, 1.2], [-0.09, 0.12, -1.2], [0.05, 0.08, 0.6], [-0.12, -0.04, -0.6]];
    d.iter().zip(p).map(|(&direction, point)| Axis { point, direction }).collect()
}

/// The scan's solid in world coordinates, misses empty or filled.
fn solid(truth: &PolyMesh, axis: Axis, empty: bool) -> PolyMesh {
    let v = scan_mesh(truth, &ScanOptions { axis, rows: 72, cols: 144, ..ScanOptions::default() }).unwrap();
    let mask: Vec<bool> = v.clean.iter().map(|r| !(r.is_finite() && *r > 0.0)).collect();
    let misses = if empty { Misses::Empty(Some(mask)) } else { Misses::Fill };
    let rec = reconstruct(&v.scan, &ReconstructOptions { misses, ..ReconstructOptions::default() }).unwrap();
    let mut m = rec.mesh.triangulated();
    for p in &mut m.positions {
        *p = v.frame.to_world(*p);
    }
    m
}

/// Symmetric Hausdorff distance over vertices: each mesh's vertices to the other's surface.
fn hausdorff(a: &PolyMesh, b: &PolyMesh) -> f64 {
    let axis = Axis::default();
    let (sa, sb) = (Scanner::new(a, &axis).unwrap(), Scanner::new(b, &axis).unwrap());
    let one = |s: &Scanner, m: &PolyMesh| m.positions.iter().map(|&p| s.distance_to_surface(p)).fold(0.0, f64::max);
    one(&sb, a).max(one(&sa, b))
}

#[test]
fn a_torus_merged_from_four_axes_beats_its_best_scan() {
    let truth = orgmesh::synth::torus([0.0; 3], 10.0, 3.0, 96, 32);
    let tv = analyze(&truth).volume;
    for empty in [true, false] {
        let solids: Vec<PolyMesh> = axes().into_iter().map(|a| solid(&truth, a, empty)).collect();
        let errors: Vec<f64> = solids.iter().map(|m| {
            let r = analyze(m);
            assert_eq!(r.condition, Condition::Solid);
            (r.volume - tv).abs() / tv
        }).collect();
        let best = errors.iter().copied().fold(f64::INFINITY, f64::min);
        let r = merge(&solids, BooleanOp::Intersection, &BooleanOptions::default()).unwrap();
        assert_eq!(r.report.condition, Condition::Solid, "misses empty: {empty}");
        let err = (r.volume() - tv).abs() / tv;
        let h_best = solids.iter().map(|m| hausdorff(m, &truth)).fold(f64::INFINITY, f64::min);
        let h = hausdorff(&r.mesh, &truth);
        println!("misses empty {empty}: single-scan volume errors {errors:?}, merged {err:.4} ({:.2}× better), Hausdorff best single {h_best:.3}, merged {h:.3}, genus {:?}, nudges {}", best / err, r.report.genus, r.nudges);
        // Every solid contains the object up to its sampling, so the merge only shrinks.
        assert!(r.steps.windows(2).all(|w| w[1] <= w[0] + 1e-9), "{:?}", r.steps);
        if empty {
            // The hole is carved: the merge is a ring, 3× closer in volume, and closer to the surface.
            assert_eq!((r.report.components, r.report.genus), (1, Some(1)));
            assert!(err * 3.0 <= best, "merged {err} vs best single {best}");
            assert!(h < h_best, "Hausdorff merged {h} vs best single {h_best}");
        } else {
            // Filled misses invent material in every scan: the merge keeps more of it.
            assert!(err > 0.05, "filled misses: merged volume error {err}");
        }
    }
}

#[test]
fn a_single_scan_merges_to_its_own_solid_with_misses_carved() {
    let truth = orgmesh::synth::torus([0.0; 3], 10.0, 3.0, 64, 24);
    let a = axes()[0];
    let filled = solid(&truth, a, false);
    let carved = solid(&truth, a, true);
    let r = merge(std::slice::from_ref(&carved), BooleanOp::Intersection, &BooleanOptions::default()).unwrap();
    assert_eq!(r.mesh.faces.len(), carved.faces.len());
    assert!((r.volume() - analyze(&carved).volume).abs() < 1e-9);
    // Carving the misses takes away what the fill invented (about a diameter, the hole's
    // rays miss).
    assert!(analyze(&carved).volume < analyze(&filled).volume * 0.9);
}
