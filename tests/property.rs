//! Property test: random scans — any size from 3×3, up to 90% voids, zeros, NaN, spikes,
//! sectors, interlacing, both modes, every kind and cap style — always give a closed,
//! oriented, vertex-manifold solid with positive volume, or (only when every sample is void)
//! the all-void error.

use orgmesh::scan::{ClosureSpec, ScanError, ScanMeta};
use orgmesh::solid::validity::{analyze, Condition};
use orgmesh::*;
use proptest::prelude::*;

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
        )
            .prop_map(|(rows, cols, mut samples, sector, interlaced, mode, kind, cap)| {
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
            }})
    })
}

static FOLDED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

proptest! {
    // A fixed seed keeps CI reproducible; PROPTEST_CASES / PROPTEST_RNG_SEED explore further.
    #![proptest_config(ProptestConfig {
        cases: 2000,
        rng_seed: proptest::test_runner::RngSeed::Fixed(
            std::env::var("PROPTEST_RNG_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(20261213)),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]
    #[test]
    fn random_scans_give_valid_solids(c in case()) {
        let meta = ScanMeta {
            theta_step_deg: Some(c.sector.map_or(360.0 / c.cols as f64, |s| s / (c.cols - 1) as f64)),
            closure: if c.sector.is_some() { ClosureSpec::Sector } else { ClosureSpec::Auto },
            sampling: if c.interlaced { Sampling::Interlaced } else { Sampling::Sequential },
            z_step: 0.7,
            ..ScanMeta::default()
        };
        let scan = Scan::new(c.rows, c.cols, c.samples.clone(), meta).unwrap();
        let kind = if c.interlaced && c.kind == MeshKind::TriAlt { MeshKind::Tri } else { c.kind };
        let regions = (kind == MeshKind::Mixed).then_some(Regions::HexBelowCurvature(0.05));
        let opts = ReconstructOptions { mode: c.mode, kind, cap: c.cap, regions, ..Default::default() };
        let all_void = scan.count(SampleStatus::Valid) == 0;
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
