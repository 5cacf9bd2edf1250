//! Multi-axis merges against ground truth: a closed torus (a through-hole no single
//! cylindrical scan can see) scanned by the virtual scanner about several axes, each scan's
//! solid placed in world coordinates by its frame, the solids intersected. Misses are empty
//! rays (they carve); the figures are in docs/MULTI-AXIS.md.

use orgmesh::solid::general::{merge, BooleanOp, BooleanOptions};
use orgmesh::{analyze, reconstruct, scan_mesh, Axis, Condition, Dropouts, Misses, Mode, NoiseOptions, PolyMesh, ReconstructOptions, ScanOptions, Scanner};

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
    scan_solid(truth, axis, 72, 144, empty, 0.0, Dropouts::Fill)
}

/// The solid of a `rows × cols` scan about `axis` in world coordinates: misses empty or
/// filled, a share `dropout` of the samples dropped (seeded by the axis) and given `dropouts`.
fn scan_solid(truth: &PolyMesh, axis: Axis, rows: usize, cols: usize, empty: bool, dropout: f64, dropouts: Dropouts) -> PolyMesh {
    let seed = (axis.point[0] * 1e3).abs() as u64 + (axis.point[2] * 1e3).abs() as u64;
    let noise = NoiseOptions { dropout_prob: dropout, seed, ..NoiseOptions::default() };
    let v = scan_mesh(truth, &ScanOptions { axis, rows, cols, noise, ..ScanOptions::default() }).unwrap();
    let mask: Vec<bool> = v.clean.iter().map(|r| !(r.is_finite() && *r > 0.0)).collect();
    let misses = if empty { Misses::Empty(Some(mask)) } else { Misses::Fill };
    let rec = reconstruct(&v.scan, &ReconstructOptions { misses, dropouts, ..ReconstructOptions::default() }).unwrap();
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

/// What a merge of `truth`'s scans about `axes` achieves against the best single scan
/// (misses empty in both): relative volume errors (signed), Hausdorff distances, the
/// merge's check.
fn assess(name: &str, truth: &PolyMesh, axes: &[Axis], rows: usize, cols: usize) {
    let tv = analyze(truth).volume;
    let solids: Vec<PolyMesh> = axes.iter().map(|&a| scan_solid(truth, a, rows, cols, true, 0.0, Dropouts::Fill)).collect();
    let errors: Vec<f64> = solids.iter().map(|m| (analyze(m).volume - tv) / tv).collect();
    let best = errors.iter().map(|e| e.abs()).fold(f64::INFINITY, f64::min);
    let h_best = solids.iter().map(|m| hausdorff(m, truth)).fold(f64::INFINITY, f64::min);
    let r = merge(&solids, BooleanOp::Intersection, &BooleanOptions::default()).unwrap();
    let err = (r.volume() - tv) / tv;
    let h = hausdorff(&r.mesh, truth);
    println!(
        "{name}: {} axes, {rows}×{cols}: single-scan volume errors {:?}, merged {err:+.4} ({:.1}× better), Hausdorff best single {h_best:.3}, merged {h:.3}; {} component(s), genus {:?}, order {:?}, nudges {}",
        axes.len(),
        errors.iter().map(|e| format!("{e:+.3}")).collect::<Vec<_>>(),
        best / err.abs(),
        r.report.components,
        r.report.genus,
        r.order,
        r.nudges
    );
    assert_eq!(r.report.condition, Condition::Solid, "{name}");
    assert_eq!(r.report.components, 1, "{name}");
    assert!(err.abs() * 3.0 <= best, "{name}: merged {err} vs best single {best}");
    assert!(h < h_best, "{name}: Hausdorff merged {h} vs best single {h_best}");
}

fn ax(point: [f64; 3], direction: [f64; 3]) -> Axis {
    Axis { point, direction }
}

/// A trefoil tube: four skew axes (the knot's own axis, x, y and a diagonal, at distinct
/// heights so that no two cross); three (without the diagonal) give 7.9×.
#[test]
fn a_knot_merged_from_four_axes_beats_its_best_scan() {
    let knot = orgmesh::synth::torus_knot(2, 3, 10.0, 4.0, 1.6, 240, 20);
    let axes = [ax([0.3, -0.2, 0.0], [0.0, 0.0, 1.0]), ax([0.0, 0.4, 1.3], [1.0, 0.0, 0.0]), ax([-0.2, 0.0, -1.1], [0.0, 1.0, 0.0]), ax([0.1, 0.0, 0.5], [1.0, 1.0, 0.0])];
    assess("knot", &knot, &axes, 96, 192);
}

/// A mug: its cavity is seen only by rays that come in through the rim, so two of the three
/// axes pass far below the mug (rays from above reach the floor through the opening, nearly
/// parallel), and one runs through the handle's hole (rays along y pass through it).
#[test]
fn a_mug_merged_from_three_axes_beats_its_best_scan() {
    let mug = orgmesh::synth::mug(40.0, 95.0, 4.0, 30.0, 6.0, 96).unwrap();
    let axes = [ax([0.0, 0.3, 47.0], [1.0, 0.0, 0.0]), ax([0.2, 0.0, -150.0], [0.0, 1.0, 0.0]), ax([0.0, 0.4, -140.0], [1.0, 0.0, 0.0])];
    assess("mug", &mug, &axes, 96, 384);
}

/// Dropouts are unknown: as full rays they do not carve the intersection. Each neutral solid
/// holds its clean solid (the same rays, dropouts raised to the reach), so the neutral merge
/// holds the clean merge; the other scans cut the raised rays back. A fill guesses instead.
#[test]
fn dropouts_are_neutral_in_an_intersection() {
    let truth = orgmesh::synth::torus([0.0; 3], 10.0, 3.0, 96, 32);
    let merged = |p: f64, how: &dyn Fn(usize) -> Dropouts| {
        let solids: Vec<PolyMesh> = axes().into_iter().enumerate().map(|(k, a)| scan_solid(&truth, a, 72, 144, true, p, how(k))).collect();
        merge(&solids, BooleanOp::Intersection, &BooleanOptions::default()).unwrap()
    };
    let clean = merged(0.0, &|_| Dropouts::Fill);
    // The reach: beyond the torus seen from any of the axes (its extent is 13 from the centre).
    let neutral = merged(0.05, &|k| Dropouts::neutral(BooleanOp::Intersection, k, Mode::Object, 40.0));
    let filled = merged(0.05, &|_| Dropouts::Fill);
    let tv = analyze(&truth).volume;
    let rel = |v: f64| (v - clean.volume()) / clean.volume();
    println!(
        "5 % dropouts: clean merge {:.3} (truth {tv:.3}); neutral {:.3} ({:+.2e} of the clean merge); filled {:.3} ({:+.2e})",
        clean.volume(),
        neutral.volume(),
        rel(neutral.volume()),
        filled.volume(),
        rel(filled.volume())
    );
    assert_eq!(neutral.report.condition, Condition::Solid);
    assert!(neutral.volume() >= clean.volume() * (1.0 - 1e-9));
    // The raised rays are cut back by the other scans: the merge stays near the clean one.
    assert!(rel(neutral.volume()) < 0.02);
}

/// The Cyberware horse (`../shared/data/meshes/horse.ply`; no licence recorded, so not
/// vendored: skipped when absent), in millimetres, its faces reversed (the file is inside out):
/// legs and belly are overhangs no single axis sees under. Three skew axes: up, along the body
/// and across it.
#[test]
fn the_horse_merged_from_three_axes_beats_its_best_scan() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/meshes/horse.ply");
    if !path.is_file() {
        eprintln!("skipped: {} is not here (not vendored: no licence recorded)", path.display());
        return;
    }
    let mut horse = orgmesh::io::read_mesh_with(&path, &orgmesh::io::ReadLimits::default()).unwrap();
    for p in &mut horse.positions {
        *p = p.map(|x| x * 1000.0);
    }
    let mut faces = orgmesh::PolyList::new();
    for f in horse.faces.iter() {
        let mut g = f.to_vec();
        g.reverse();
        faces.push(&g);
    }
    horse.faces = faces;
    assert!(analyze(&horse).volume > 0.0);
    let axes = [ax([0.3, -0.2, 0.0], [0.0, 0.0, 1.0]), ax([0.2, 0.0, -10.3], [0.0, 1.0, 0.0]), ax([0.0, 0.4, 10.5], [1.0, 0.0, 0.0])];
    assess("horse", &horse, &axes, 96, 192);
}
