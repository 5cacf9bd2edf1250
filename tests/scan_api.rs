//! The scan data model's own rules, through the public API: number formatting in messages,
//! colour and status shapes, status codes. (Integration tests, so that the mutation test of
//! `src/scan/mod.rs` builds only the library and these binaries: `verify/mutants`.)

use orgmesh::scan::{Num, SampleStatus, Scan, ScanError, ScanMeta};

#[test]
fn numbers_read_plainly_in_everyday_magnitudes_and_scientific_beyond() {
    let s = |x: f64| Num(x).to_string();
    assert_eq!((s(0.0), s(1.5), s(-250.0), s(1e-4)), ("0".into(), "1.5".into(), "-250".into(), "0.0001".into()));
    assert_eq!((s(1e9), s(1e38), s(-1e300), s(5e-324), s(1e-5)), ("1e9".into(), "1e38".into(), "-1e300".into(), "5e-324".into(), "1e-5".into()));
    assert_eq!((s(f64::NAN), s(f64::INFINITY)), ("NaN".into(), "inf".into()));
}

#[test]
fn colour_must_match_the_radii_in_both_dimensions() {
    let scan = || Scan::new(2, 3, vec![1.0; 6], ScanMeta::default()).unwrap();
    assert!(scan().with_rgb(2, 3, vec![[0; 3]; 6]).is_ok());
    for (r, c, n) in [(3, 3, 6), (2, 2, 6), (3, 2, 6), (2, 3, 5)] {
        assert!(matches!(scan().with_rgb(r, c, vec![[0; 3]; n]), Err(ScanError::ColorShape { .. })), "{r}×{c} with {n}");
    }
}

#[test]
fn status_codes_round_trip_and_unknown_codes_are_none() {
    for s in SampleStatus::ALL {
        assert_eq!(SampleStatus::from_code(s.code()), Some(s));
    }
    assert_eq!((SampleStatus::Valid.code(), SampleStatus::Void.code(), SampleStatus::Filled.code(), SampleStatus::Replaced.code()), (0, 1, 2, 3));
    assert_eq!(SampleStatus::from_code(4), None);
    let names: Vec<_> = SampleStatus::ALL.iter().map(|s| s.name()).collect();
    assert_eq!(names, ["valid", "void", "filled", "replaced"]);
}

#[test]
fn a_recorded_status_mask_is_restored_but_cannot_call_an_unusable_radius_measured() {
    let scan = || Scan::new(1, 4, vec![1.0, f64::NAN, 2.0, 3.0], ScanMeta::default()).unwrap();
    use SampleStatus::*;
    let s = scan().with_status(vec![Replaced, Void, Filled, Void]).unwrap();
    assert_eq!(s.status(), &[Replaced, Void, Filled, Void]);
    assert_eq!((s.count(Void), s.count(Replaced), s.count(Filled)), (2, 1, 1));
    let e = scan().with_status(vec![Valid, Filled, Valid, Valid]).unwrap_err();
    assert!(matches!(e, ScanError::StatusConflict { i: 0, j: 1, status: "filled", radius } if radius.is_nan()), "{e}");
    assert!(scan().with_status(vec![Valid, Void, Valid, Valid]).is_ok());
    assert!(matches!(scan().with_status(vec![Valid; 3]), Err(ScanError::StatusShape { len: 3, rows: 1, cols: 4 })));
}

fn meta(f: impl FnOnce(&mut ScanMeta)) -> ScanMeta {
    let mut m = ScanMeta::default();
    f(&mut m);
    m
}

fn placement_error(rows: usize, cols: usize, r: f64, m: ScanMeta) -> Option<ScanError> {
    Scan::new(rows, cols, vec![r; rows * cols], m).unwrap().placement().err()
}

#[test]
fn colour_of_the_wrong_row_count_is_refused_even_when_its_length_fits_that_shape() {
    let scan = || Scan::new(2, 3, vec![1.0; 6], ScanMeta::default()).unwrap();
    for (r, c) in [(3, 3), (2, 2), (1, 6)] {
        assert!(matches!(scan().with_rgb(r, c, vec![[0; 3]; r * c]), Err(ScanError::ColorShape { .. })), "{r}×{c}");
    }
}

#[test]
fn the_last_row_must_lie_in_the_usable_range_too() {
    let last_row = |z0: f64, rows: usize, z_step: f64| {
        let e = placement_error(rows, 8, 5.0, meta(|m| (m.z0, m.z_step) = (z0, z_step)));
        matches!(e, Some(ScanError::OutOfRange { name: "height of the last row", .. }))
    };
    // z0 + (rows − 1)·Δz: 9.99e11 + 2e9 and 0.5 + 2·6e11 pass 1e12; 9.99e11 + 1e8 does not.
    assert!(last_row(9.99e11, 3, 1e9));
    assert!(last_row(0.5, 3, 6e11));
    assert!(last_row(-0.5, 3, 6e11) && !last_row(9.99e11, 2, 1e8));
    assert!(placement_error(3, 8, 5.0, meta(|m| (m.z0, m.z_step) = (9.99e11, 1e8))).is_none());
}

#[test]
fn rows_exactly_two_to_the_minus_forty_of_their_height_apart_are_still_distinct() {
    // |z| ≤ 2^39 and Δz = 0.5 = 2^39 · 2^-40: exactly the smallest step allowed.
    let z0 = -(2f64.powi(39));
    assert!(placement_error(2, 8, 5.0, meta(|m| (m.z0, m.z_step) = (z0, 0.5))).is_none());
    let e = placement_error(2, 8, 5.0, meta(|m| (m.z0, m.z_step) = (z0, 0.25))).unwrap();
    assert!(matches!(e, ScanError::OutOfRange { name: "z step", value, min, .. } if value == 0.25 && min == 0.5), "{e}");
}

#[test]
fn the_largest_radius_must_lie_in_the_usable_range() {
    // Above, the sensor range (itself at most 1e12) voids it first; below 1e-9 is refused.
    let e = placement_error(2, 8, 1e-10, ScanMeta::default());
    assert!(matches!(e, Some(ScanError::OutOfRange { name: "largest radius", value, .. }) if value == 1e-10), "{e:?}");
    assert!(placement_error(2, 8, 1e-8, ScanMeta::default()).is_none());
}

#[test]
fn a_closure_conflict_names_the_span_and_the_full_turn_step() {
    let e = placement_error(2, 10, 5.0, meta(|m| (m.theta_step_deg, m.closure) = (Some(30.0), orgmesh::scan::ClosureSpec::Full))).unwrap();
    assert!(matches!(e, ScanError::ClosureConflict { cols: 10, step_deg, span_deg, full_step_deg } if step_deg == 30.0 && span_deg == 300.0 && full_step_deg == 36.0), "{e}");
}

#[test]
fn interlaced_sectors_reach_half_a_step_past_their_last_column() {
    // 10 columns of 37.9°: 9 steps = 341.1° fit, but the odd rows reach 9.5 steps = 360.05°.
    let m = |sampling| meta(|m| (m.theta_step_deg, m.sampling) = (Some(37.9), sampling));
    assert!(placement_error(4, 10, 5.0, m(orgmesh::Sampling::Sequential)).is_none());
    let e = placement_error(4, 10, 5.0, m(orgmesh::Sampling::Interlaced)).unwrap();
    assert!(matches!(e, ScanError::Overlap { cols: 10, span_deg, .. } if (span_deg - 9.5 * 37.9).abs() < 1e-9), "{e}");
}

#[test]
fn resampling_by_picking_carries_the_recorded_statuses() {
    use SampleStatus::*;
    let status: Vec<SampleStatus> = (0..16).map(|k| [Valid, Replaced, Filled, Valid][k % 4]).collect();
    let scan = Scan::new(4, 4, vec![3.0; 16], ScanMeta::default()).unwrap().with_status(status).unwrap();
    let r = orgmesh::scan::resample::Resample { theta: 1, z: 2, mode: orgmesh::scan::resample::ResampleMode::Pick };
    let out = orgmesh::scan::resample::resample(&scan, &r).unwrap();
    assert_eq!(out.status(), &[Valid, Replaced, Filled, Valid, Valid, Replaced, Filled, Valid]);
}

mod resampling {
    use orgmesh::scan::resample::{resample, Resample, ResampleError, ResampleMode};
    use orgmesh::scan::{ClosureSpec, SampleStatus, Scan, ScanMeta};

    fn sector() -> ScanMeta {
        ScanMeta { theta_step_deg: Some(10.0), closure: ClosureSpec::Sector, ..ScanMeta::default() }
    }

    #[test]
    fn modes_parse_by_name_only() {
        assert_eq!("average".parse::<ResampleMode>(), Ok(ResampleMode::Average));
        assert_eq!("pick".parse::<ResampleMode>(), Ok(ResampleMode::Pick));
        let e = "mean".parse::<ResampleMode>().unwrap_err();
        assert!(e.contains("'mean'") && e.contains("average or pick"), "{e}");
    }

    #[test]
    fn a_seam_mismatch_suggests_the_nearest_factors_that_divide_the_columns() {
        let err = |cols: usize, k: usize| {
            let scan = Scan::new(2, cols, vec![1.0; 2 * cols], ScanMeta::default()).unwrap();
            let e = resample(&scan, &Resample { theta: k, z: 1, mode: ResampleMode::Pick }).unwrap_err();
            assert_eq!(e, ResampleError::SeamMismatch { cols, k });
            e.to_string()
        };
        assert!(err(12, 5).ends_with(" (factors near 5 that divide 12: 4, 6)"), "{}", err(12, 5));
        assert!(err(14, 3).ends_with(" (factors near 3 that divide 14: 2, 7)"), "{}", err(14, 3));
        assert!(err(9, 2).ends_with(" (factors near 2 that divide 9: 3)"), "{}", err(9, 2));
    }

    #[test]
    fn partial_end_blocks_average_the_samples_symmetric_about_their_centre() {
        // Row i has radius 10 + i. Factor 3 over 8 rows: blocks 0..3, 3..6 and the partial
        // block of rows 6, 7, whose centre 7 keeps 2·2 − 3 = 1 sample: row 7.
        let rows_of = |n: usize, f: usize| {
            let scan = Scan::from_fn(n, 4, sector(), |i, _| 10.0 + i as f64).unwrap();
            let out = resample(&scan, &Resample { theta: 1, z: f, mode: ResampleMode::Average }).unwrap();
            (0..out.rows()).map(|i| out.r(i, 0)).collect::<Vec<_>>()
        };
        assert_eq!(rows_of(8, 3), [11.0, 14.0, 17.0]);
        // A partial block of at most half a factor is dropped: 7 rows by 2, 7 rows by 3.
        assert_eq!(rows_of(7, 2), [10.5, 12.5, 14.5]);
        assert_eq!(rows_of(7, 3), [11.0, 14.0]);
        assert_eq!(rows_of(6, 3), [11.0, 14.0]);
        // 8 rows by 5: the partial block of rows 5, 6, 7 keeps 2·3 − 5 = 1 sample about its centre 7.
        assert_eq!(rows_of(8, 5), [12.0, 17.0]);
        // Columns of a sector follow the same rule.
        let scan = Scan::from_fn(2, 5, sector(), |_, j| 10.0 + j as f64).unwrap();
        let out = resample(&scan, &Resample { theta: 2, z: 1, mode: ResampleMode::Average }).unwrap();
        assert_eq!((0..out.cols()).map(|j| out.r(0, j)).collect::<Vec<_>>(), [10.5, 12.5]);
    }

    #[test]
    fn block_means_skip_voids_and_an_all_void_block_is_void_with_the_mean_colour_of_all() {
        let radii = vec![2.0, f64::NAN, f64::NAN, f64::NAN, 4.0, 7.0, f64::NAN, f64::NAN];
        let rgb: Vec<[u8; 3]> = vec![[10, 20, 30], [90, 90, 90], [1, 2, 3], [4, 5, 6], [20, 40, 61], [21, 41, 60], [100, 0, 0], [0, 0, 101]];
        let scan = Scan::new(2, 4, radii, sector()).unwrap().with_rgb(2, 4, rgb).unwrap();
        let out = resample(&scan, &Resample { theta: 2, z: 1, mode: ResampleMode::Average }).unwrap();
        assert_eq!((out.rows(), out.cols()), (2, 2));
        assert_eq!((out.r(0, 0), out.r(1, 0)), (2.0, 5.5));
        assert!(out.r(0, 1).is_nan() && out.r(1, 1).is_nan());
        use SampleStatus::*;
        assert_eq!(out.status(), &[Valid, Void, Valid, Void]);
        // Valid samples' colour where there are any (rounded to nearest), else all samples'.
        assert_eq!(out.rgb().unwrap(), &[[10, 20, 30], [3, 4, 5], [21, 41, 61], [50, 0, 51]]);
    }

    #[test]
    fn interlaced_rows_resample_only_by_picking_rows_or_not_at_all() {
        let meta = ScanMeta { sampling: orgmesh::Sampling::Interlaced, ..ScanMeta::default() };
        let scan = Scan::new(4, 8, vec![3.0; 32], meta).unwrap();
        let run = |k, m, mode| resample(&scan, &Resample { theta: k, z: m, mode });
        assert!(run(1, 1, ResampleMode::Average).is_ok());
        assert!(run(1, 2, ResampleMode::Pick).is_ok());
        assert_eq!(run(1, 2, ResampleMode::Average).unwrap_err(), ResampleError::Interlaced { k: 1, m: 2 });
        assert_eq!(run(2, 1, ResampleMode::Pick).unwrap_err(), ResampleError::Interlaced { k: 2, m: 1 });
    }

    #[test]
    fn picking_keeps_the_picked_samples_colour() {
        let rgb: Vec<[u8; 3]> = (0..8u8).map(|k| [k, 10 * k, 200 - k]).collect();
        let scan = Scan::new(2, 4, vec![3.0; 8], sector()).unwrap().with_rgb(2, 4, rgb).unwrap();
        let out = resample(&scan, &Resample { theta: 2, z: 1, mode: ResampleMode::Pick }).unwrap();
        assert_eq!(out.rgb().unwrap(), &[[0, 0, 200], [2, 20, 198], [4, 40, 196], [6, 60, 194]]);
    }
}
