//! Void filling by value: every policy, on fields whose filled radii are known in closed form —
//! linear fields with holes inside, across a full turn's seam, at the borders — plus the
//! inverse-square blend of the row and column estimates, the second pass, trimming, the
//! `constant` and `error` policies, and `--voids constant:R` on the command line.

// `run_in` reaps its child with wait4(2), which clippy cannot see.
#[allow(clippy::zombie_processes)]
mod common;
use common::*;

use orgmesh::scan::voids::{fill_voids, VoidError, VoidPolicy};
use orgmesh::scan::{ClosureSpec, ScanError, ScanMeta};
use orgmesh::*;

/// Tolerance on a filled radius of about 30: the fills are a few flops of doubles.
const EPS: f64 = 1e-12;

fn sector(step: f64) -> ScanMeta {
    ScanMeta { theta_step_deg: Some(step), closure: ClosureSpec::Sector, z_step: 0.5, ..ScanMeta::default() }
}

fn full() -> ScanMeta {
    ScanMeta { closure: ClosureSpec::Full, z_step: 0.5, ..ScanMeta::default() }
}

/// A scan of `f(i, j)` with NaN at `holes`.
fn holed(rows: usize, cols: usize, meta: ScanMeta, f: impl Fn(usize, usize) -> f64, holes: &[(usize, usize)]) -> Scan {
    Scan::from_fn(rows, cols, meta, |i, j| if holes.contains(&(i, j)) { f64::NAN } else { f(i, j) }).unwrap()
}

/// The interpolate policy's blend of a row estimate `a` with gap `ga` and a column estimate `b`
/// with gap `gb`: weights `1/ga²` and `1/gb²` (a gap is the distance between the two known
/// samples bracketing the hole, or twice the distance to the one known sample on a border).
fn blend(a: f64, ga: f64, b: f64, gb: f64) -> f64 {
    (a / (ga * ga) + b / (gb * gb)) / (1.0 / (ga * ga) + 1.0 / (gb * gb))
}

/// Fills with `policy`, then checks: no void left, holes `Filled` with the expected radius,
/// every other sample `Valid` with its radius untouched, and the counts.
fn check_fill(scan: &Scan, policy: VoidPolicy, expect: &[((usize, usize), f64)], what: &str) -> Scan {
    let (out, stats) = fill_voids(scan, policy).unwrap();
    assert_eq!((out.rows(), out.cols()), (scan.rows(), scan.cols()), "{what}: nothing to trim");
    assert_eq!(stats.voids_in, expect.len(), "{what}");
    assert_eq!(stats.filled, expect.len(), "{what}");
    assert_eq!(out.count(SampleStatus::Void), 0, "{what}");
    for i in 0..scan.rows() {
        for j in 0..scan.cols() {
            let k = i * scan.cols() + j;
            match expect.iter().find(|(p, _)| *p == (i, j)) {
                Some(&(_, want)) => {
                    assert_eq!(out.status()[k], SampleStatus::Filled, "{what} ({i},{j})");
                    let got = out.r(i, j);
                    assert!((got - want).abs() <= EPS * want.abs(), "{what} ({i},{j}): filled {got}, expected {want} (off by {:e})", got - want);
                }
                None => {
                    assert_eq!(out.status()[k], SampleStatus::Valid, "{what} ({i},{j})");
                    assert_eq!(out.r(i, j), scan.r(i, j), "{what} ({i},{j}) was measured");
                }
            }
        }
    }
    out
}

fn linear(i: usize, j: usize) -> f64 {
    30.0 + 0.5 * i as f64 + 0.25 * j as f64
}

#[test]
fn holes_inside_a_linear_field_fill_exactly() {
    // A single hole, a row run, a column run and a 2×2 block, all away from the borders.
    let holes = [(3, 4), (5, 2), (5, 3), (5, 4), (5, 5), (1, 8), (2, 8), (3, 8), (6, 6), (6, 7), (7, 6), (7, 7)];
    let scan = holed(9, 10, sector(10.0), linear, &holes);
    let expect: Vec<_> = holes.iter().map(|&(i, j)| ((i, j), linear(i, j))).collect();
    check_fill(&scan, VoidPolicy::Interpolate, &expect, "sector, linear in i and j");
    // A full turn: linear in i, constant along the row.
    let f = |i: usize, _: usize| 30.0 + 0.5 * i as f64;
    let scan = holed(9, 10, full(), f, &holes);
    let expect: Vec<_> = holes.iter().map(|&(i, j)| ((i, j), f(i, j))).collect();
    check_fill(&scan, VoidPolicy::Interpolate, &expect, "full turn, linear in i");
}

/// Where the row and the column disagree, the closer one weighs more: `1/gap²`. On a row run
/// of three holes the row gap is 4 and the column gap 2, so the column counts four times as much.
#[test]
fn row_and_column_estimates_blend_by_inverse_square_gaps() {
    // Quadratic along the row, linear along the column: the column estimate is exact, the
    // row's linear interpolation is not.
    let f = |i: usize, j: usize| 30.0 + 0.5 * i as f64 + 0.1 * (j * j) as f64;
    let holes = [(4, 3), (4, 4), (4, 5)];
    let scan = holed(9, 10, sector(10.0), f, &holes);
    let row = |j: usize| f(4, 2) + (f(4, 6) - f(4, 2)) * (j - 2) as f64 / 4.0;
    let expect: Vec<_> = holes.iter().map(|&(i, j)| ((i, j), blend(row(j), 4.0, f(i, j), 2.0))).collect();
    // The numbers, worked by hand: (4,4) row 34.0, column 33.6 → (34 + 4·33.6)/5 = 33.68.
    assert!((expect[1].1 - 33.68).abs() < 1e-12, "{}", expect[1].1);
    check_fill(&scan, VoidPolicy::Interpolate, &expect, "row run");
    // The transpose: a column run of three in a field quadratic along the column.
    let g = |i: usize, j: usize| 30.0 + 0.1 * (i * i) as f64 + 0.25 * j as f64;
    let holes = [(2, 7), (3, 7), (4, 7)];
    let scan = holed(9, 10, sector(10.0), g, &holes);
    let col = |i: usize| g(1, 7) + (g(5, 7) - g(1, 7)) * (i - 1) as f64 / 4.0;
    let expect: Vec<_> = holes.iter().map(|&(i, j)| ((i, j), blend(g(i, j), 2.0, col(i), 4.0))).collect();
    // (3,7): row 32.65 (exact), column 33.05 → (4·32.65 + 33.05)/5 = 32.73.
    assert!((expect[1].1 - 32.73).abs() < 1e-12, "{}", expect[1].1);
    check_fill(&scan, VoidPolicy::Interpolate, &expect, "column run");
}

/// A full turn's rows are periodic: a hole at column 0 or `C-1` is interpolated from both
/// sides of the seam. The field is linear in the angle measured from the far side, so it is
/// linear across the seam and the fill is exact; without the wrap it is not.
#[test]
fn full_turn_rows_wrap_the_seam() {
    let c = 12;
    let f = move |i: usize, j: usize| 30.0 + 0.5 * i as f64 + 0.3 * ((j + c / 2) % c) as f64;
    // Whole seam columns void: no column estimate, the row alone decides.
    for cols_void in [vec![0], vec![c - 1], vec![c - 1, 0], vec![c - 2, c - 1, 0, 1]] {
        let holes: Vec<_> = (0..6).flat_map(|i| cols_void.iter().map(move |&j| (i, j))).collect();
        let scan = holed(6, c, full(), f, &holes);
        let expect: Vec<_> = holes.iter().map(|&(i, j)| ((i, j), f(i, j))).collect();
        check_fill(&scan, VoidPolicy::Interpolate, &expect, &format!("void seam columns {cols_void:?}"));
    }
    // Single holes beside the seam, with their columns known too.
    let holes = [(3, 0), (2, c - 1), (4, 1)];
    let scan = holed(6, c, full(), f, &holes);
    let expect: Vec<_> = holes.iter().map(|&(i, j)| ((i, j), f(i, j))).collect();
    check_fill(&scan, VoidPolicy::Interpolate, &expect, "holes at the seam");
}

/// A sector's rows do not wrap: a hole in an end column takes its row neighbour (gap twice
/// the distance) and blends it with the column.
#[test]
fn sector_rows_do_not_wrap() {
    let c = 12;
    let f = move |i: usize, j: usize| 30.0 + 0.5 * i as f64 + 0.3 * ((j + c / 2) % c) as f64;
    let holes = [(3, 0), (2, c - 1)];
    let scan = holed(6, c, sector(15.0), f, &holes);
    let expect = [((3, 0), blend(f(3, 1), 2.0, f(3, 0), 2.0)), ((2, c - 1), blend(f(2, c - 2), 2.0, f(2, c - 1), 2.0))];
    check_fill(&scan, VoidPolicy::Interpolate, &expect, "sector end columns");
}

/// Border holes have a neighbour on one side only: the estimate is that neighbour's value,
/// with gap twice the distance. Exact when the field is constant across the border.
#[test]
fn border_holes_take_the_nearest_sample_across_the_border() {
    // Bottom and top rows, field linear along them and constant in i: exact.
    let f = |_: usize, j: usize| 30.0 + 0.25 * j as f64;
    let holes = [(0, 3), (0, 4), (7, 1), (7, 6), (7, 7)];
    let scan = holed(8, 10, sector(10.0), f, &holes);
    let expect: Vec<_> = holes.iter().map(|&(i, j)| ((i, j), f(i, j))).collect();
    check_fill(&scan, VoidPolicy::Interpolate, &expect, "bottom and top rows");
    // First and last columns of a sector (not the corners), field constant along the row: exact.
    let g = |i: usize, _: usize| 30.0 + 0.5 * i as f64;
    let holes = [(2, 0), (3, 0), (5, 9), (6, 9)];
    let scan = holed(8, 10, sector(10.0), g, &holes);
    let expect: Vec<_> = holes.iter().map(|&(i, j)| ((i, j), g(i, j))).collect();
    check_fill(&scan, VoidPolicy::Interpolate, &expect, "end columns");
    // Linear in both: the border estimate is the nearest value, blended.
    let holes = [(0, 6), (0, 0), (0, 1), (0, 2), (7, 9), (0, 8), (0, 9), (6, 5), (7, 5)];
    let scan = holed(8, 10, sector(10.0), linear, &holes);
    let expect = [
        // Row exact (gap 2), column the sample above (gap 2): 31.5 and 32.0 → 31.75.
        ((0, 6), blend(linear(0, 6), 2.0, linear(1, 6), 2.0)),
        // A run from the corner: its only row neighbour is (0,3), at distance 3 − j (gap twice that).
        ((0, 0), blend(linear(0, 3), 6.0, linear(1, 0), 2.0)),
        ((0, 1), blend(linear(0, 3), 4.0, linear(1, 1), 2.0)),
        ((0, 2), blend(linear(0, 3), 2.0, linear(1, 2), 2.0)),
        // The top right corner: row neighbour (7,8), column neighbour (6,9).
        ((7, 9), blend(linear(7, 8), 2.0, linear(6, 9), 2.0)),
        // Runs to the end of the row and to the top of the column: the last known sample
        // before them, at gap twice the distance.
        ((0, 8), blend(linear(0, 7), 2.0, linear(1, 8), 2.0)),
        ((0, 9), blend(linear(0, 7), 4.0, linear(1, 9), 2.0)),
        ((6, 5), blend(linear(6, 5), 2.0, linear(5, 5), 2.0)),
        ((7, 5), blend(linear(7, 5), 2.0, linear(5, 5), 4.0)),
    ];
    assert!((expect[0].1 - 31.75).abs() < 1e-12);
    check_fill(&scan, VoidPolicy::Interpolate, &expect, "borders of a linear field");
}

/// A hole whose row and column are both empty has no estimate in the first pass; the second
/// pass fills it from the first pass's fills (exact on a linear field).
#[test]
fn second_pass_fills_holes_with_empty_row_and_column() {
    let (rows, cols) = (7, 8);
    let holes: Vec<_> = (0..cols).map(|j| (3, j)).chain((0..rows).filter(|&i| i != 3).map(|i| (i, 4))).collect();
    let scan = holed(rows, cols, sector(10.0), linear, &holes);
    let expect: Vec<_> = holes.iter().map(|&(i, j)| ((i, j), linear(i, j))).collect();
    check_fill(&scan, VoidPolicy::Interpolate, &expect, "empty row 3 and column 4");
}

/// A full-turn row with a single known sample: that sample is the neighbour on both sides, and
/// the nearer way round the turn sets the gap (twice that distance), so a hole just across
/// the seam from it weighs the row as much as one just before it.
#[test]
fn a_lone_sample_on_a_full_turn_row_is_as_near_as_the_shorter_way_round() {
    let c = 8;
    // Row 2 holds only (2, 0); every column is known above and below.
    let holes: Vec<_> = (1..c).map(|j| (2, j)).collect();
    let scan = holed(6, c, full(), linear, &holes);
    let expect: Vec<_> = holes.iter().map(|&(i, j)| ((i, j), blend(linear(2, 0), 2.0 * j.min(c - j) as f64, linear(i, j), 2.0))).collect();
    // (2,3): row 31 at gap 6, column 31.75 at gap 2 → (31 + 9·31.75)/10 = 31.675.
    assert!((expect[2].1 - 31.675).abs() < 1e-12, "{}", expect[2].1);
    check_fill(&scan, VoidPolicy::Interpolate, &expect, "lone sample in row 2");
}

/// A map of column indices (mirror, rotation).
type ColumnMap = Box<dyn Fn(usize) -> usize>;

/// The fill has no preferred direction: mirroring the columns (and, on a full turn, rotating
/// them) before filling gives the mirrored (rotated) fill.
#[test]
fn the_fill_commutes_with_mirroring_and_rotating_columns() {
    let (rows, cols) = (7usize, 10usize);
    let f = |i: usize, j: usize| 25.0 + 0.3 * i as f64 + 2.0 * (j as f64 * 0.7).sin() + 0.05 * (i * j) as f64;
    // A pattern with runs, a lone sample per row, border holes and a hole at the seam.
    let void = |i: usize, j: usize| (i * 7 + j * 3) % 5 == 0 || (i == 3 && j != 6) || (j == 0 && i % 2 == 1) || (i == 0 && j < 3);
    for meta in [full(), sector(12.0)] {
        let is_full = meta.closure == ClosureSpec::Full;
        let maps: Vec<(&str, ColumnMap)> = if is_full {
            vec![("mirror", Box::new(move |j| (cols - j) % cols)), ("rotate 3", Box::new(move |j| (j + 3) % cols)), ("mirror about 4.5", Box::new(move |j| cols - 1 - j))]
        } else {
            vec![("mirror", Box::new(move |j| cols - 1 - j))]
        };
        let base = Scan::from_fn(rows, cols, meta.clone(), |i, j| if void(i, j) { f64::NAN } else { f(i, j) }).unwrap();
        let (a, _) = fill_voids(&base, VoidPolicy::Interpolate).unwrap();
        for (what, m) in &maps {
            // Sample (i, j) of the mapped scan is sample (i, m(j)) of the base.
            let mapped = Scan::from_fn(rows, cols, meta.clone(), |i, j| base.radii()[i * cols + m(j)]).unwrap();
            let (b, _) = fill_voids(&mapped, VoidPolicy::Interpolate).unwrap();
            assert_eq!((a.rows(), a.cols()), (b.rows(), b.cols()));
            for i in 0..rows {
                for j in 0..cols {
                    let (x, y) = (b.r(i, j), a.r(i, m(j)));
                    assert!((x - y).abs() <= 1e-12 * y, "full {is_full}, {what}: ({i},{j}) filled {x}, the base at ({i},{}) {y}", m(j));
                }
            }
        }
    }
}

#[test]
fn trimming_drops_void_border_rows_and_sector_columns_and_moves_the_origin() {
    let meta = ScanMeta { theta0_deg: 5.0, z0: -2.0, ..sector(10.0) };
    // Rows 0, 1 and 8; columns 0, 1 and 9 all void; one interior hole.
    let void_line = |i: usize, j: usize| i <= 1 || i == 8 || j <= 1 || j == 9 || (i, j) == (4, 4);
    let scan = Scan::from_fn(9, 10, meta, |i, j| if void_line(i, j) { f64::NAN } else { linear(i, j) }).unwrap();
    let (out, st) = fill_voids(&scan, VoidPolicy::Interpolate).unwrap();
    assert_eq!((st.trimmed_bottom, st.trimmed_top, st.trimmed_left, st.trimmed_right), (2, 1, 2, 1));
    assert_eq!((out.rows(), out.cols()), (6, 7));
    assert_eq!(st.voids_in, 9 * 10 - 6 * 7 + 1);
    assert_eq!(st.filled, 1);
    assert_eq!(out.meta.z0, -2.0 + 2.0 * 0.5);
    assert_eq!(out.meta.theta0_deg, 5.0 + 2.0 * 10.0);
    let p = out.placement().unwrap();
    assert_eq!((p.theta_step_deg, p.grid.closure()), (10.0, Closure::Sector));
    for i in 0..6 {
        for j in 0..7 {
            assert_eq!(out.r(i, j), linear(i + 2, j + 2), "({i},{j}) is input ({},{})", i + 2, j + 2);
        }
    }
    // A full turn keeps its columns (a void column is filled across the seam), trims rows.
    let scan = Scan::from_fn(6, 10, ScanMeta { z0: 1.0, ..full() }, |i, j| if i == 5 || j == 0 { f64::NAN } else { 30.0 }).unwrap();
    let (out, st) = fill_voids(&scan, VoidPolicy::Interpolate).unwrap();
    assert_eq!((st.trimmed_bottom, st.trimmed_top, st.trimmed_left, st.trimmed_right), (0, 1, 0, 0));
    assert_eq!((out.rows(), out.cols(), st.filled), (5, 10, 5));
    assert_eq!((out.meta.z0, out.placement().unwrap().grid.closure()), (1.0, Closure::FullTurn));
    // At least two rows stay: data in one row keeps it and a neighbour, filled from it.
    for (data_row, first_kept) in [(0usize, 0usize), (2, 2), (5, 4)] {
        let scan = Scan::from_fn(6, 10, full(), |i, j| if i == data_row { 30.0 + j as f64 } else { f64::NAN }).unwrap();
        let (out, st) = fill_voids(&scan, VoidPolicy::Interpolate).unwrap();
        assert_eq!(out.rows(), 2, "data in row {data_row}");
        assert_eq!((st.trimmed_bottom, st.trimmed_top), (first_kept, 4 - first_kept), "data in row {data_row}");
        assert_eq!(out.meta.z0, first_kept as f64 * 0.5);
        for j in 0..10 {
            assert_eq!((out.r(0, j), out.r(1, j)), (30.0 + j as f64, 30.0 + j as f64), "data in row {data_row}, column {j}");
        }
    }
}

/// Interlaced rows alternate their shift by parity, so only an even number of bottom rows may
/// go: one all-void bottom row is kept and filled from the row above; two go. Either way every
/// measured sample keeps its angle (found by the property test's placement oracle).
#[test]
fn interlaced_trimming_keeps_row_parity() {
    let meta = ScanMeta { sampling: Sampling::Interlaced, ..full() };
    for void_rows in [1usize, 2, 3] {
        let scan = Scan::from_fn(7, 8, meta.clone(), |i, j| if i < void_rows { f64::NAN } else { linear(i, j) }).unwrap();
        let (out, st) = fill_voids(&scan, VoidPolicy::Interpolate).unwrap();
        let b = void_rows - void_rows % 2;
        assert_eq!((st.trimmed_bottom, out.rows(), st.filled), (b, 7 - b, 8 * (void_rows % 2)), "{void_rows} void rows");
        assert_eq!(out.meta.z0, b as f64 * 0.5);
        if void_rows % 2 == 1 {
            for j in 0..8 {
                assert_eq!((out.status()[j], out.r(0, j)), (SampleStatus::Filled, linear(void_rows, j)), "kept row, column {j}");
            }
        }
        let rec = reconstruct(&scan, &ReconstructOptions { kind: MeshKind::Tri, ..Default::default() }).unwrap();
        for i in void_rows..7 {
            for j in 0..8 {
                let p = rec.mesh.positions[(i - b) * 8 + j];
                let shift = if i % 2 == 1 { 0.5 } else { 0.0 };
                let t = ((j as f64 + shift) * 45.0).to_radians();
                let r = linear(i, j);
                let want = [r * t.cos(), r * t.sin(), i as f64 * 0.5];
                assert!((0..3).all(|k| (p[k] - want[k]).abs() < 1e-12 * r), "{void_rows} void rows: input ({i},{j}) at {p:?}, expected {want:?}");
            }
        }
    }
}

#[test]
fn constant_policy_gives_every_remaining_void_its_radius() {
    let holes = [(0, 0), (0, 5), (3, 4), (3, 11), (5, 0), (5, 11), (2, 6), (2, 7)];
    for (meta, what) in [(full(), "full turn"), (sector(10.0), "sector")] {
        let scan = holed(6, 12, meta, linear, &holes);
        let expect: Vec<_> = holes.iter().map(|&p| (p, 7.25)).collect();
        check_fill(&scan, VoidPolicy::Constant(7.25), &expect, what);
    }
    // Trimmed rows are gone, not filled.
    let scan = Scan::from_fn(5, 8, full(), |i, j| if i == 0 || (i, j) == (2, 3) { f64::NAN } else { linear(i, j) }).unwrap();
    let (out, st) = fill_voids(&scan, VoidPolicy::Constant(9.0)).unwrap();
    assert_eq!((out.rows(), st.trimmed_bottom, st.filled, st.voids_in), (4, 1, 1, 9));
    assert_eq!((out.r(1, 3), out.status()[8 + 3]), (9.0, SampleStatus::Filled));
    // Through the pipeline: the filled sample's vertex lies at the constant radius on its ray.
    let scan = holed(6, 12, full(), linear, &holes);
    let rec = reconstruct(&scan, &ReconstructOptions { voids: VoidPolicy::Constant(7.25), ..Default::default() }).unwrap();
    assert_eq!((rec.voids.filled, rec.scan.count(SampleStatus::Filled)), (holes.len(), holes.len()));
    for &(i, j) in &holes {
        let p = rec.mesh.positions[i * 12 + j];
        let t = (j as f64 * 30.0).to_radians();
        let want = [7.25 * t.cos(), 7.25 * t.sin(), i as f64 * 0.5];
        assert!((0..3).all(|k| (p[k] - want[k]).abs() < 1e-12), "({i},{j}): {p:?} != {want:?}");
    }
}

#[test]
fn error_policy_names_the_first_void_after_trimming() {
    let scan = Scan::from_fn(6, 8, full(), |i, j| if i == 0 || (i, j) == (3, 5) || (i, j) == (4, 7) { f64::NAN } else { 30.0 }).unwrap();
    match fill_voids(&scan, VoidPolicy::Error) {
        Err(VoidError::VoidPresent { i, j, count }) => assert_eq!((i, j, count), (2, 5, 2), "indices are of the trimmed grid"),
        other => panic!("expected VoidPresent, got {other:?}"),
    }
    // Only trimmable voids: fine, and nothing filled.
    let scan = Scan::from_fn(6, 8, full(), |i, _| if i == 0 { f64::NAN } else { 30.0 }).unwrap();
    let (out, st) = fill_voids(&scan, VoidPolicy::Error).unwrap();
    assert_eq!((out.rows(), st.filled, st.voids_in, out.count(SampleStatus::Filled)), (5, 0, 8, 0));
    // Every sample void is its own error, whatever the policy.
    let scan = Scan::from_fn(3, 4, full(), |_, _| f64::NAN).unwrap();
    for policy in [VoidPolicy::Interpolate, VoidPolicy::Constant(1.0), VoidPolicy::Error] {
        assert_eq!(fill_voids(&scan, policy).unwrap_err(), VoidError::Scan(ScanError::AllVoid { samples: 12 }));
    }
}

#[test]
fn void_policies_parse_from_their_names() {
    for (s, want) in [
        ("interpolate", VoidPolicy::Interpolate),
        (" Interpolate ", VoidPolicy::Interpolate),
        ("ERROR", VoidPolicy::Error),
        ("constant:2.5", VoidPolicy::Constant(2.5)),
        ("constant=1e3", VoidPolicy::Constant(1000.0)),
        ("constant: 4", VoidPolicy::Constant(4.0)),
    ] {
        assert_eq!(s.parse::<VoidPolicy>(), Ok(want), "{s:?}");
    }
    for s in ["", "constant", "constant:0", "constant:-1", "constant:nan", "constant:inf", "constant:x", "fill"] {
        assert!(s.parse::<VoidPolicy>().is_err(), "{s:?}");
    }
}

/// `--voids constant:R` on the command line: the OBJ vertex of each hole lies at radius R, the
/// report counts the fills, and a measured sample keeps its radius.
#[test]
fn cli_constant_voids_put_holes_at_the_radius() {
    let d = tmpdir("voids-values-cli");
    let (rows, cols) = (4usize, 6usize);
    let holes = [(1usize, 0usize), (2, 5), (1, 3)];
    let radii: Vec<f64> = (0..rows * cols).map(|k| if holes.contains(&(k / cols, k % cols)) { f64::NAN } else { linear(k / cols, k % cols) }).collect();
    std::fs::write(d.join("h.npy"), npy("<f8", &format!("({rows}, {cols})"), &f8(&radii))).unwrap();
    Case::new("voids-constant-cli", &d, &["reconstruct", "h.npy", "--voids", "constant:12.5", "-o", "h.obj", "--report", "h-report.json"], 0)
        .leaves(&["h.obj", "h-report.json"])
        .check();
    let text = std::fs::read_to_string(d.join("h.obj")).unwrap();
    let v: Vec<Vec<f64>> = text.lines().filter_map(|l| l.strip_prefix("v ")).map(|l| l.split_whitespace().map(|t| t.parse().unwrap()).collect()).collect();
    for i in 0..rows {
        for j in 0..cols {
            let p = &v[i * cols + j];
            let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
            let want = if holes.contains(&(i, j)) { 12.5 } else { linear(i, j) };
            assert!((r - want).abs() < 1e-12 * want, "({i},{j}): radius {r}, expected {want}");
        }
    }
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("h-report.json")).unwrap()).unwrap();
    assert_eq!(report["voids_filled"].as_u64(), Some(3), "report: {report}");
    // A non-positive constant is a user error naming the value, and no file is left.
    // Scene mode: a constant at or beyond the cut-off would give the filled samples empty
    // intervals [r, R]; a user error naming both values (it was an internal error).
    Case::new("voids-constant-beyond-cutoff", &d, &["reconstruct", "h.npy", "--mode", "scene", "--cutoff", "34", "--voids", "constant:35", "-o", "c.obj"], 1)
        .says(&["constant void radius 35", "cut-off radius 34"])
        .leaves_none(&["c.obj"])
        .check();
    Case::new("voids-constant-inside-cutoff", &d, &["reconstruct", "h.npy", "--mode", "scene", "--cutoff", "40", "--voids", "constant:25", "-o", "c.obj"], 0).leaves(&["c.obj"]).check();
    Case::new("voids-constant-zero", &d, &["reconstruct", "h.npy", "--voids", "constant:0", "-o", "z.obj"], 1).says(&["constant", "'0'"]).leaves_none(&["z.obj"]).check();
}
