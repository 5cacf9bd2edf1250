//! Property test: random scans — any size from 3×3, up to 90% voids, zeros, NaN, spikes,
//! sectors, interlacing, both modes, every kind and cap style, any θ0 (720.5°, −1000° and
//! random), height step and origin, scene cut-off (default, factor or radius) and void policy
//! (interpolate or a constant) — always give a closed, oriented, vertex-manifold solid with
//! positive volume whose sample vertices sit where an independent placement oracle puts them,
//! or (only when no usable sample is left) the all-void error.

use orgmesh::scan::{ClosureSpec, ScanError, ScanMeta};
use orgmesh::solid::validity::{analyze, Condition};
use orgmesh::*;
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

#[derive(Debug, Clone)]
struct Case {
    rows: usize,
    cols: usize,
    samples: Vec<f64>,
    sector: Option<f64>,
    interlaced: bool,
    mode: Mode,
    kind: MeshKind,
    cap: CapStyle,
    place: Place,
}

/// Where the grid sits and how voids and the cut-off are chosen.
#[derive(Debug, Clone)]
struct Place {
    theta0: f64,
    z0: f64,
    z_step: f64,
    cutoff: Cutoff,
    voids: VoidPolicy,
}

/// Scene-mode cut-off choice.
#[derive(Debug, Clone, Copy)]
enum Cutoff {
    /// 1.25 × the largest radius.
    Default,
    /// `ReconstructOptions::cutoff_factor`.
    Factor(f64),
    /// `ScanMeta::cutoff` at this fraction of the largest valid radius (samples beyond it become voids).
    Radius(f64),
}

fn place() -> impl Strategy<Value = Place> {
    (
        prop_oneof![2 => Just(0.0), 1 => Just(720.5), 1 => Just(-1e3), 3 => -1e3f64..1e3],
        prop_oneof![Just(0.0), -1e3f64..1e3],
        prop_oneof![Just(0.7), (-2.0f64..2.0).prop_map(|e| 10f64.powf(e))],
        prop_oneof![Just(Cutoff::Default), (1.01f64..3.0).prop_map(Cutoff::Factor), (0.3f64..1.5).prop_map(Cutoff::Radius)],
        prop_oneof![2 => Just(VoidPolicy::Interpolate), 2 => Just(VoidPolicy::default()), 1 => (0.5f64..60.0).prop_map(VoidPolicy::Constant)],
    )
        .prop_map(|(theta0, z0, z_step, cutoff, voids)| Place { theta0, z0, z_step, cutoff, voids })
}

fn sample_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        40 => 1.0f64..50.0,
        4 => Just(f64::NAN),
        2 => Just(0.0),
        1 => Just(-3.0),
        1 => Just(f64::INFINITY),
        1 => 1e-9f64..1e-6,
        2 => 200.0f64..5000.0,
    ]
}

fn case() -> impl Strategy<Value = Case> {
    (3usize..24, 3usize..32, 0.0f64..0.9, any::<u64>()).prop_flat_map(|(rows, cols, void_frac, _)| {
        (
            Just(rows),
            Just(cols),
            proptest::collection::vec((sample_value(), 0.0f64..1.0), rows * cols)
                .prop_map(move |v| v.into_iter().map(|(r, u)| if u < void_frac { f64::NAN } else { r }).collect::<Vec<_>>()),
            prop_oneof![Just(None), (5.0f64..350.0).prop_map(Some)],
            any::<bool>(),
            prop_oneof![Just(Mode::Object), Just(Mode::Scene)],
            prop_oneof![Just(MeshKind::Quad), Just(MeshKind::Tri), Just(MeshKind::TriAlt), Just(MeshKind::Hex), Just(MeshKind::Trapezoid), Just(MeshKind::Rhombus), Just(MeshKind::Mixed)],
            prop_oneof![Just(CapStyle::Polygon), Just(CapStyle::Fan)],
            place(),
        )
            .prop_map(|(rows, cols, mut samples, sector, interlaced, mode, kind, cap, place)| {
                // Grids must be valid: cells under 180° (1.5 steps when interlaced), so an
                // interlaced full turn needs 4 columns.
                let cols = if interlaced && sector.is_none() && cols < 4 {
                    samples.extend(samples[..rows].to_vec());
                    4
                } else {
                    cols
                };
                // Hexagon-family faces span two steps.
                let max_step = if matches!(kind, MeshKind::Hex | MeshKind::Trapezoid | MeshKind::Rhombus | MeshKind::Mixed) { 85.0 } else if interlaced { 110.0 } else { 170.0 };
                let cols = if kind != MeshKind::Quad && kind != MeshKind::Tri && kind != MeshKind::TriAlt && sector.is_none() && cols < 5 {
                    samples.extend(samples[..rows * (5 - cols)].to_vec());
                    5
                } else {
                    cols
                };
                let sector = sector.map(|s: f64| s.min(max_step * (cols - 1) as f64));
                Case {
                rows,
                cols,
                samples,
                sector,
                interlaced,
                mode,
                kind,
                cap,
                place,
            }})
    })
}

static FOLDED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

proptest! {
    // A fixed seed keeps CI reproducible; PROPTEST_CASES / PROPTEST_RNG_SEED explore further.
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(2000),
        rng_seed: proptest::test_runner::RngSeed::Fixed(
            std::env::var("PROPTEST_RNG_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(20261213)),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]
    #[test]
    fn random_scans_give_valid_solids(c in case()) {
        let step = c.sector.map_or(360.0 / c.cols as f64, |s| s / (c.cols - 1) as f64);
        let meta = ScanMeta {
            theta_step_deg: Some(step),
            theta0_deg: c.place.theta0,
            z0: c.place.z0,
            closure: if c.sector.is_some() { ClosureSpec::Sector } else { ClosureSpec::Auto },
            sampling: if c.interlaced { Sampling::Interlaced } else { Sampling::Sequential },
            z_step: c.place.z_step,
            ..ScanMeta::default()
        };
        let mut scan = Scan::new(c.rows, c.cols, c.samples.clone(), meta).unwrap();
        let max_valid = (0..c.rows * c.cols).filter(|&k| scan.status()[k] == SampleStatus::Valid).map(|k| scan.radii()[k]).fold(0.0, f64::max);
        let mut cutoff_factor = None;
        match c.place.cutoff {
            Cutoff::Default => {}
            Cutoff::Factor(f) => cutoff_factor = Some(f),
            Cutoff::Radius(f) => scan.meta.cutoff = (max_valid > 0.0).then_some(f * max_valid),
        }
        let kind = if c.interlaced && c.kind == MeshKind::TriAlt { MeshKind::Tri } else { c.kind };
        let regions = (kind == MeshKind::Mixed).then_some(Regions::HexBelowCurvature(0.05));
        let opts = ReconstructOptions { mode: c.mode, kind, cap: c.cap, regions, voids: c.place.voids, cutoff_factor, ..Default::default() };
        // Scene mode: samples at or beyond the cut-off are voids too.
        let r_cut = (c.mode == Mode::Scene).then(|| scan.meta.cutoff.unwrap_or(max_valid * cutoff_factor.unwrap_or(1.25)));
        let usable = |k: usize| scan.status()[k] == SampleStatus::Valid && r_cut.is_none_or(|r| scan.radii()[k] < r);
        let all_void = !(0..c.rows * c.cols).any(usable);
        match reconstruct(&scan, &opts) {
            Ok(rec) => {
                prop_assert!(!all_void);
                // Re-analyze independently of the pipeline's own check.
                let r = analyze(&rec.mesh);
                prop_assert_eq!(r.condition, Condition::Solid);
                prop_assert!(r.volume > 0.0 && r.volume.is_finite());
                prop_assert_eq!(r.components, 1);
                let full = rec.placement.grid.closure() == Closure::FullTurn;
                let want = if full && c.mode == Mode::Scene { 0 } else { 2 };
                prop_assert_eq!(r.euler, want);
                prop_assert_eq!(rec.scan.count(SampleStatus::Void), 0);
                check_placement(&c, &scan, &rec, step)?;
                // Triangulated output stays a valid solid, with the same volume unless hexagons
                // fan around their centres there (then it is the reported triangulated volume).
                let t = analyze(&rec.mesh.triangulated());
                prop_assert_eq!(t.condition, Condition::Solid);
                let want = if rec.mesh.has_centred_faces() { rec.triangulated.volume } else { r.volume };
                prop_assert!((t.volume - want).abs() <= 1e-9 * want.abs());
                // Polygon files hold the compacted mesh: same solid, no unused vertex.
                let c = analyze(&rec.mesh.compacted());
                prop_assert_eq!((c.condition, c.unused_vertices), (Condition::Solid, 0));
            }
            Err(ReconstructError::Scan(ScanError::AllVoid { .. })) => prop_assert!(all_void),
            // An interlaced sector reaches half a step past its last column: at 360° or more
            // its end wall would pass through its first (found by the self-intersection test).
            Err(ReconstructError::Scan(ScanError::Overlap { span_deg, .. })) => {
                prop_assert!(c.interlaced && c.sector.is_some() && span_deg >= 360.0, "{span_deg}");
            }
            // A constant fill must lie inside the scene cut-off.
            Err(ReconstructError::ConstantBeyondCutoff { radius, cutoff }) => {
                prop_assert!(c.mode == Mode::Scene && matches!(c.place.voids, VoidPolicy::Constant(r) if r == radius) && Some(cutoff) == r_cut && radius >= cutoff);
            }
            // Only kinds whose faces skip samples may fold, and only on wild radii.
            Err(ReconstructError::Folded { .. }) => {
                prop_assert!(matches!(kind, MeshKind::Hex | MeshKind::Trapezoid | MeshKind::Mixed));
                let n = FOLDED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if std::env::var_os("ORGMESH_COUNT_FOLDS").is_some() { eprintln!("folded #{}", n + 1); }
            }
            Err(e) => prop_assert!(false, "unexpected error: {e}"),
        }
    }
}

/// The placement oracle: sample vertex `(i, j)` of the trimmed grid is input sample
/// `(i + bottom, j + left)` at angle `θ0 + (j + left + s_i)·step` (`s_i = 1/2` on odd input
/// rows when interlaced — trimming keeps row parity or the frame would shift) and height
/// `z0 + (i + bottom)·dz`, at its measured radius, or the constant for a filled sample.
/// Computed from the inputs, not through the library's frame. Checked on the volume elements'
/// nodes (sample `k` is node `k`) and, but for trapezoids (whose skipped centre samples are
/// compacted away), on the boundary mesh's vertices (sample `k` is vertex `k`).
fn check_placement(c: &Case, scan: &Scan, rec: &Reconstruction, step: f64) -> Result<(), TestCaseError> {
    let (b, l) = (rec.voids.trimmed_bottom, rec.voids.trimmed_left);
    let (rows, cols) = (rec.scan.rows(), rec.scan.cols());
    let nodes = rec.elements().positions;
    let mut meshes: Vec<&[[f64; 3]]> = vec![&nodes];
    if rec.topology.kind() != MeshKind::Trapezoid {
        meshes.push(&rec.mesh.positions);
    }
    for i in 0..rows {
        for j in 0..cols {
            let k = i * cols + j;
            let (ii, jj) = (i + b, j + l);
            let r = match rec.scan.status()[k] {
                SampleStatus::Filled => match c.place.voids {
                    VoidPolicy::Constant(r) => r,
                    _ => rec.scan.radii()[k],
                },
                _ => scan.r(ii, jj),
            };
            prop_assert_eq!(rec.scan.radii()[k], r, "radius of ({}, {})", i, j);
            let shift = if c.interlaced && ii % 2 == 1 { 0.5 } else { 0.0 };
            let t = (c.place.theta0.rem_euclid(360.0) + (jj as f64 + shift) * step).to_radians();
            let want = [r * t.cos(), r * t.sin(), c.place.z0 + ii as f64 * c.place.z_step];
            let scale = r.max(c.place.z0.abs()).max(1.0);
            for pos in &meshes {
                let ok = (0..3).all(|d| (pos[k][d] - want[d]).abs() <= 1e-9 * scale);
                prop_assert!(ok, "vertex ({}, {}) at {:?}, oracle {:?}", i, j, pos[k], want);
            }
        }
    }
    Ok(())
}
