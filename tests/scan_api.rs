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
