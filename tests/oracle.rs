//! Placement oracle: every vertex `(i, j)` of a reconstruction, computed here from the scan's
//! numbers alone — radius, θ0, the angle step, the interlace offset and `z0 + i·dz` — and
//! never through `CylFrame`, the code under test. Sequential and interlaced rows, full turns
//! and sectors, θ0 far from 0 (720.5°, −1000°), object and scene mode, the volume elements,
//! and the command line (`--theta0 --z0 --z-step --sampling` through an OBJ file).

// `run_in` reaps its child with wait4(2), which clippy cannot see.
#[allow(clippy::zombie_processes)]
mod common;
use common::*;

use orgmesh::geometry::ScanFrame;
use orgmesh::scan::{ClosureSpec, ScanMeta};
use orgmesh::*;

/// Where sample `(i, j)` of radius `r` must be: angle `θ0 + (j + s_i)·step` with the
/// interlace offset `s_i = 1/2` on odd rows of an interlaced grid (0 otherwise), height
/// `z0 + i·dz`. θ0 is reduced modulo 360° first (exactly: `rem_euclid` of a double is exact),
/// so 720.5° is 0.5° and −1000° is 80°.
fn oracle(i: usize, j: usize, r: f64, f: &Frame) -> [f64; 3] {
    let s = if f.interlaced && i % 2 == 1 { 0.5 } else { 0.0 };
    let deg = f.theta0_deg.rem_euclid(360.0) + (j as f64 + s) * f.step_deg;
    let t = deg.to_radians();
    [r * t.cos(), r * t.sin(), f.z0 + i as f64 * f.dz]
}

/// The placement numbers the oracle reads.
struct Frame {
    theta0_deg: f64,
    step_deg: f64,
    interlaced: bool,
    z0: f64,
    dz: f64,
}

/// Distinct radii per sample, so that a transposed or shifted index shows.
fn radius(i: usize, j: usize) -> f64 {
    20.0 + 0.75 * i as f64 + 0.125 * j as f64 + 0.5 * ((i * 7 + j * 3) % 5) as f64
}

/// Absolute tolerance for a point of size `scale`: the oracle and the library take the cosine
/// of angles that differ by rounding (θ0 reduced here, not there), about 1e-13 rad at 1000°.
fn close(a: [f64; 3], b: [f64; 3], scale: f64) -> bool {
    (0..3).all(|k| (a[k] - b[k]).abs() <= 1e-10 * scale.max(1.0))
}

#[derive(Clone, Copy, Debug)]
struct Layout {
    rows: usize,
    cols: usize,
    /// `None`: a full turn (step 360/cols); `Some(step)`: a sector of that step.
    sector_step: Option<f64>,
    interlaced: bool,
    theta0: f64,
    z0: f64,
    dz: f64,
}

impl Layout {
    fn step(&self) -> f64 {
        self.sector_step.unwrap_or(360.0 / self.cols as f64)
    }
    fn meta(&self) -> ScanMeta {
        ScanMeta {
            theta_step_deg: Some(self.step()),
            theta0_deg: self.theta0,
            z_step: self.dz,
            z0: self.z0,
            closure: if self.sector_step.is_some() { ClosureSpec::Sector } else { ClosureSpec::Full },
            sampling: if self.interlaced { Sampling::Interlaced } else { Sampling::Sequential },
            ..ScanMeta::default()
        }
    }
    fn scan(&self) -> Scan {
        Scan::from_fn(self.rows, self.cols, self.meta(), radius).unwrap()
    }
    fn expect(&self, i: usize, j: usize, r: f64) -> [f64; 3] {
        oracle(i, j, r, &Frame { theta0_deg: self.theta0, step_deg: self.step(), interlaced: self.interlaced, z0: self.z0, dz: self.dz })
    }
}

fn layouts() -> Vec<Layout> {
    let mut v = Vec::new();
    for interlaced in [false, true] {
        for (sector_step, theta0, z0, dz) in [
            (None, 17.25, -12.5, 0.37),
            (None, 720.5, 3.0, 2.5),
            (None, -1000.0, 0.0, 1.0),
            (Some(7.5), 359.9, 100.0, 0.05),
            (Some(20.0), -1000.0, -7.0, 3.0),
            (Some(11.0), 720.5, 0.25, 0.8),
        ] {
            v.push(Layout { rows: 7, cols: 12, sector_step, interlaced, theta0, z0, dz });
        }
    }
    v
}

#[test]
fn every_sheet_vertex_sits_where_the_oracle_puts_it() {
    for l in layouts() {
        let scan = l.scan();
        for mode in [Mode::Object, Mode::Scene] {
            for kind in [MeshKind::Quad, MeshKind::Tri] {
                let opts = ReconstructOptions { mode, kind, ..Default::default() };
                let rec = reconstruct(&scan, &opts).unwrap();
                assert_eq!((rec.placement.grid.rows(), rec.placement.grid.cols()), (l.rows, l.cols), "{l:?}");
                let pos = &rec.mesh.positions;
                for i in 0..l.rows {
                    for j in 0..l.cols {
                        let want = l.expect(i, j, radius(i, j));
                        let got = pos[i * l.cols + j];
                        assert!(close(got, want, 30.0 + l.z0.abs()), "{l:?} {mode:?} {kind:?} sample ({i},{j}): {got:?} != oracle {want:?}");
                    }
                }
                match mode {
                    // Scene mode: the cut-off sheet follows, one vertex per sample on the same rays.
                    Mode::Scene => {
                        let r_cut = rec.cutoff.unwrap();
                        let max_r = (0..l.rows).flat_map(|i| (0..l.cols).map(move |j| radius(i, j))).fold(0.0, f64::max);
                        assert!((r_cut - 1.25 * max_r).abs() < 1e-12 * r_cut, "default cut-off {r_cut} != 1.25 × {max_r}");
                        let n = l.rows * l.cols;
                        assert_eq!(pos.len(), 2 * n);
                        for i in 0..l.rows {
                            for j in 0..l.cols {
                                let want = l.expect(i, j, r_cut);
                                assert!(close(pos[n + i * l.cols + j], want, 40.0 + l.z0.abs()), "{l:?} cut-off ({i},{j})");
                            }
                        }
                    }
                    // Object mode: the rest are axis points (0, 0, z0 + i·dz), in row order: both
                    // cap rows on a full turn (fan caps), every row on a sector (side walls).
                    Mode::Object => {
                        let axis = &pos[l.rows * l.cols..];
                        let rows: Vec<usize> = if l.sector_step.is_some() { (0..l.rows).collect() } else { vec![0, l.rows - 1] };
                        assert_eq!(axis.len(), rows.len(), "{l:?}: axis points");
                        for (p, &i) in axis.iter().zip(&rows) {
                            assert_eq!(*p, [0.0, 0.0, l.z0 + i as f64 * l.dz], "{l:?} axis point of row {i}");
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn element_nodes_sit_where_the_oracle_puts_them() {
    for l in layouts() {
        let mut scan = l.scan();
        scan.meta.cutoff = Some(40.0);
        for mode in [Mode::Object, Mode::Scene] {
            let rec = reconstruct(&scan, &ReconstructOptions { mode, ..Default::default() }).unwrap();
            let el = rec.elements();
            let n = l.rows * l.cols;
            for i in 0..l.rows {
                for j in 0..l.cols {
                    let k = i * l.cols + j;
                    assert!(close(el.positions[k], l.expect(i, j, radius(i, j)), 50.0 + l.z0.abs()), "{l:?} {mode:?} node ({i},{j})");
                    match mode {
                        Mode::Object => {}
                        Mode::Scene => assert!(close(el.positions[n + k], l.expect(i, j, 40.0), 50.0 + l.z0.abs()), "{l:?} cut-off node ({i},{j})"),
                    }
                }
            }
            if mode == Mode::Object {
                for i in 0..l.rows {
                    assert_eq!(el.positions[n + i], [0.0, 0.0, l.z0 + i as f64 * l.dz], "{l:?} axis node {i}");
                }
            }
            let cells = (l.rows - 1) * if l.sector_step.is_some() { l.cols - 1 } else { l.cols };
            assert_eq!(el.len(), cells);
        }
    }
}

/// The odd rows of an interlaced grid sit exactly half a step after the even rows, and θ0
/// moves every vertex: two direct consequences, so a zero shift or an ignored θ0 cannot hide
/// behind a tolerance.
#[test]
fn interlace_offset_and_theta0_move_vertices_by_their_angle() {
    let base = Layout { rows: 4, cols: 16, sector_step: None, interlaced: true, theta0: 0.0, z0: 0.0, dz: 1.0 };
    let ring = |l: &Layout| reconstruct(&Scan::from_fn(l.rows, l.cols, l.meta(), |_, _| 10.0).unwrap(), &ReconstructOptions::default()).unwrap().mesh.positions;
    let p = ring(&base);
    let angle = |q: [f64; 3]| q[1].atan2(q[0]).to_degrees().rem_euclid(360.0);
    for j in 0..16 {
        assert!((angle(p[j]) - (j as f64 * 22.5).rem_euclid(360.0)).abs() < 1e-9, "even row, column {j}");
        assert!((angle(p[16 + j]) - ((j as f64 + 0.5) * 22.5)).abs() < 1e-9, "odd row, column {j}: {}", angle(p[16 + j]));
    }
    let turned = ring(&Layout { theta0: 720.5 + 10.0, ..base });
    for (j, &q) in turned.iter().take(16).enumerate() {
        let want = (j as f64 * 22.5 + 10.5).rem_euclid(360.0);
        assert!((angle(q) - want).abs() < 1e-9, "θ0 = 730.5°, column {j}: {} != {want}", angle(q));
    }
}

/// The same oracle through the command line: an NPY scan with `--theta0 --z0 --z-step
/// --sampling interlaced`, written as OBJ (vertices in sample order, shortest round-trip
/// decimals), read back here.
#[test]
fn cli_obj_vertices_match_the_oracle() {
    let d = tmpdir("oracle-cli");
    let (rows, cols) = (5usize, 8usize);
    let radii: Vec<f64> = (0..rows * cols).map(|k| radius(k / cols, k % cols)).collect();
    std::fs::write(d.join("s.npy"), npy("<f8", &format!("({rows}, {cols})"), &f8(&radii))).unwrap();
    for (name, sampling, theta0, z0, dz) in [("oracle-cli-interlaced", "interlaced", "-1000", "2.5", "0.75"), ("oracle-cli-sequential", "sequential", "720.5", "-4", "1.5")] {
        Case::new(name, &d, &["reconstruct", "s.npy", "--theta0", theta0, "--z0", z0, "--z-step", dz, "--sampling", sampling, "-o", "s.obj"], 0).leaves(&["s.obj"]).check();
        let text = std::fs::read_to_string(d.join("s.obj")).unwrap();
        let v: Vec<[f64; 3]> = text
            .lines()
            .filter_map(|l| l.strip_prefix("v "))
            .map(|l| {
                let x: Vec<f64> = l.split_whitespace().take(3).map(|t| t.parse().unwrap()).collect();
                [x[0], x[1], x[2]]
            })
            .collect();
        assert_eq!(v.len(), rows * cols + 2, "{name}: samples, then the axis points of the two cap rows");
        let (t0, z0, dz): (f64, f64, f64) = (theta0.parse().unwrap(), z0.parse().unwrap(), dz.parse().unwrap());
        for i in 0..rows {
            for j in 0..cols {
                let frame = Frame { theta0_deg: t0, step_deg: 360.0 / cols as f64, interlaced: sampling == "interlaced", z0, dz };
                let want = oracle(i, j, radius(i, j), &frame);
                assert!(close(v[i * cols + j], want, 30.0), "{name} ({i},{j}): {:?} != {want:?}", v[i * cols + j]);
            }
        }
    }
}

/// A tilted axis: the world point of sample `(i, j)` is `origin + x·e1 + y·e2 + z·e3`, with the
/// frame built here from its definition (e3 along the axis, e1 the projection of world +x, or
/// of +y when the axis is within about 25° of x, e2 = e3 × e1).
#[test]
fn scan_frame_matches_its_definition() {
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross = |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    for (point, direction) in [
        ([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ([1.0, -2.0, 3.0], [0.0, 0.0, 5.0]),
        ([4.0, 5.0, -6.0], [0.3, -0.4, 0.866]),
        ([0.0, 1.0, 0.0], [1.0, 0.1, 0.0]),
        ([-3.0, 0.0, 2.0], [-0.95, 0.2, 0.1]),
        ([2.0, 2.0, 2.0], [0.0, 1.0, 0.0]),
    ] {
        let f = ScanFrame::new(&Axis { point, direction }).unwrap();
        let e3 = direction.map(|x| x / norm(direction));
        let seed = if e3[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        let p = [0, 1, 2].map(|k| seed[k] - dot(seed, e3) * e3[k]);
        let e1 = p.map(|x| x / norm(p));
        let e2 = cross(e3, e1);
        for (got, want) in f.basis.iter().zip([e1, e2, e3]) {
            assert!(close(*got, want, 1e-3), "{direction:?}: basis {:?} != {want:?}", f.basis);
        }
        assert_eq!(f.origin, point);
        let q = [7.0, -3.0, 11.0];
        let local = f.to_local(q);
        let d = [q[0] - point[0], q[1] - point[1], q[2] - point[2]];
        assert!(close(local, [dot(d, e1), dot(d, e2), dot(d, e3)], 20.0), "{direction:?}: to_local");
        let w = f.to_world([2.0, -5.0, 0.5]);
        let want = [0, 1, 2].map(|k| point[k] + 2.0 * e1[k] - 5.0 * e2[k] + 0.5 * e3[k]);
        assert!(close(w, want, 20.0), "{direction:?}: to_world {w:?} != {want:?}");
    }
    for bad in [[0.0; 3], [f64::NAN, 0.0, 1.0], [f64::INFINITY, 0.0, 0.0]] {
        assert!(ScanFrame::new(&Axis { point: [0.0; 3], direction: bad }).is_none(), "{bad:?}");
    }
    assert!(ScanFrame::new(&Axis { point: [f64::NAN, 0.0, 0.0], direction: [0.0, 0.0, 1.0] }).is_none());
}

/// `curvature_regions` by value: label 1 (hexagons) where `max(|Δ²_θ r| / (r Δθ)², |Δ²_z r| / Δz²)`
/// is below the threshold, the row difference wrapping the seam on a full turn and absent on a
/// sector's end columns, the column difference absent on the first and last rows.
#[test]
fn curvature_regions_follow_the_second_differences() {
    use orgmesh::geometry::curvature_regions;
    let (rows, cols, dz) = (6usize, 12usize, 0.5);
    let place = |sector: bool, f: &dyn Fn(usize, usize) -> f64| {
        let meta = ScanMeta {
            theta_step_deg: Some(30.0),
            closure: if sector { ClosureSpec::Sector } else { ClosureSpec::Full },
            z_step: dz,
            ..ScanMeta::default()
        };
        let s = Scan::from_fn(rows, cols, meta, f).unwrap();
        (s.radii().to_vec(), s.placement().unwrap())
    };
    let dth = 30f64.to_radians();
    // Quadratic in i with exact quarters: Δ²_z r = 0.5, so kz = 0.5 / 0.25 = 2 exactly inside.
    let (r, p) = place(false, &|i, _| 20.0 + 0.25 * (i * i) as f64);
    for (threshold, inner) in [(2.5, 1u8), (2.0, 0), (1.5, 0)] {
        let m = curvature_regions(&r, &p, threshold);
        for i in 0..rows {
            for j in 0..cols {
                let want = if i == 0 || i == rows - 1 { 1 } else { inner };
                assert_eq!(m[i * cols + j], want, "quadratic in i, threshold {threshold}, ({i},{j})");
            }
        }
    }
    // One bump of +1 at (3, c): its row neighbours see |Δ²_θ r| = 1 at r = 20, itself 2 at 21
    // and 8 along z; its column neighbours 1/dz² = 4 along z.
    let kt_side = 1.0 / (20.0 * dth).powi(2);
    let kt_top = 2.0 / (21.0 * dth).powi(2);
    assert!(kt_side < kt_top && kt_top < 1.0);
    for (sector, c) in [(false, 5usize), (false, 0), (false, cols - 1), (true, 0), (true, cols - 1), (true, 1)] {
        let side = |i: usize, j: usize| i == 3 && j != c && (j == (c + 1) % cols || (j + 1) % cols == c);
        let end = |j: usize| sector && (j == 0 || j == cols - 1);
        // A point bump: 8 along z at the bump (the row's 2/(21Δθ)² is smaller), 4 above and
        // below it, kt_side beside it.
        let (r, p) = place(sector, &|i, j| if (i, j) == (3, c) { 21.0 } else { 20.0 });
        let point_k = |i: usize, j: usize| match () {
            _ if (i, j) == (3, c) => 8.0,
            _ if (i == 2 || i == 4) && j == c => 4.0,
            _ if side(i, j) && !end(j) => kt_side,
            _ => 0.0,
        };
        // A column bump: flat along z, kt_top on the column, kt_side beside it.
        let (rc, pc) = place(sector, &|_, j| if j == c { 21.0 } else { 20.0 });
        let col_k = |_: usize, j: usize| match () {
            _ if end(j) => 0.0,
            _ if j == c => kt_top,
            _ if j == (c + 1) % cols || (j + 1) % cols == c => kt_side,
            _ => 0.0,
        };
        for (threshold, what) in [(0.5 * (kt_side + kt_top), "between the row values"), (0.5 * kt_side, "below both"), (1.1 * kt_top, "above the row values"), (5.0, "between 4 and 8"), (10.0, "above all")] {
            for (radii, pl, k, field) in [(&r, &p, &point_k as &dyn Fn(usize, usize) -> f64, "point"), (&rc, &pc, &col_k, "column")] {
                let m = curvature_regions(radii, pl, threshold);
                for i in 0..rows {
                    for j in 0..cols {
                        let k = k(i, j);
                        assert_eq!(m[i * cols + j], u8::from(k < threshold), "{field} bump at column {c}, sector {sector}, threshold {what}: ({i},{j}) k = {k}");
                    }
                }
            }
        }
    }
}

/// `CylFrame` accessors used by the assembly: heights by row and the axis points.
#[test]
fn cyl_frame_heights_are_z0_plus_i_dz() {
    use orgmesh::geometry::CylFrame;
    let l = Layout { rows: 5, cols: 6, sector_step: None, interlaced: true, theta0: -1000.0, z0: -3.5, dz: 0.25 };
    let p = l.scan().placement().unwrap();
    let f = CylFrame::new(&p);
    for i in 0..5 {
        assert_eq!(f.z(i), -3.5 + i as f64 * 0.25);
        assert_eq!(f.axis_point(i), [0.0, 0.0, -3.5 + i as f64 * 0.25]);
        for j in 0..6 {
            assert!(close(f.point(i, j, radius(i, j)), l.expect(i, j, radius(i, j)), 30.0));
        }
    }
    let radii: Vec<f64> = (0..30).map(|k| radius(k / 6, k % 6)).collect();
    let pts = f.points(&radii);
    assert_eq!(pts.len(), 30);
    for (k, q) in pts.iter().enumerate() {
        assert!(close(*q, l.expect(k / 6, k % 6, radii[k]), 30.0), "point {k}");
    }
}

/// The grid's index arithmetic, checked against the row-major layout and the documented
/// corner order `(i,j), (i,j+1), (i+1,j+1), (i+1,j)` with the seam wrap on a full turn.
#[test]
fn grid_indices_follow_the_row_major_layout() {
    for (closure, cell_cols) in [(Closure::FullTurn, 7usize), (Closure::Sector, 6)] {
        for sampling in [Sampling::Sequential, Sampling::Interlaced] {
            let g = GridSpec::new(4, 7, closure, sampling).unwrap();
            assert_eq!((g.rows(), g.cols(), g.closure(), g.sampling()), (4, 7, closure, sampling));
            assert_eq!((g.samples(), g.cell_rows(), g.cell_cols(), g.cells()), (28, 3, cell_cols, 3 * cell_cols));
            for i in 0..4 {
                for j in 0..7 {
                    assert_eq!(g.vertex(i, j), VertexId((i * 7 + j) as u32));
                    assert_eq!(g.sample_of(VertexId((i * 7 + j) as u32)), (i, j));
                }
            }
            let cells: Vec<CellIdx> = g.cell_iter().collect();
            let want: Vec<CellIdx> = (0..3).flat_map(|i| (0..cell_cols).map(move |j| CellIdx { i, j: j as u32 })).collect();
            assert_eq!(cells, want);
            for c in cells {
                let (i, j) = (c.i as usize, c.j as usize);
                let j1 = if j + 1 == 7 { 0 } else { j + 1 };
                let v = |i: usize, j: usize| VertexId((i * 7 + j) as u32);
                assert_eq!(g.cell_corners(c), [v(i, j), v(i, j1), v(i + 1, j1), v(i + 1, j)], "{closure:?} cell ({i},{j})");
            }
        }
    }
    // Sizes: rows × cols + rows samples must fit the u32 budget of two vertices per sample
    // plus axis points: (u32::MAX − 4) / 2 − 1.
    let max = (u32::MAX as u64 - 4) / 2 - 1;
    assert_eq!(GridSpec::MAX_SAMPLES, max);
    let cols = ((max - 2) / 2) as usize;
    assert!(GridSpec::new(2, cols, Closure::Sector, Sampling::Sequential).is_ok());
    assert!(matches!(GridSpec::new(2, cols + 1, Closure::Sector, Sampling::Sequential), Err(orgmesh::grid::GridError::TooLarge { rows: 2, .. })));
    for (rows, cols, closure, sampling, ok) in [
        (1, 5, Closure::FullTurn, Sampling::Sequential, false),
        (2, 3, Closure::FullTurn, Sampling::Sequential, true),
        (2, 2, Closure::FullTurn, Sampling::Sequential, false),
        (2, 4, Closure::FullTurn, Sampling::Interlaced, true),
        (2, 3, Closure::FullTurn, Sampling::Interlaced, false),
        (2, 2, Closure::Sector, Sampling::Interlaced, true),
        (2, 1, Closure::Sector, Sampling::Sequential, false),
    ] {
        assert_eq!(GridSpec::new(rows, cols, closure, sampling).is_ok(), ok, "{rows}×{cols} {closure:?} {sampling:?}");
    }
}

/// Placement resolution: the closure from `cols × step ≈ 360°` within the tolerance (a
/// fraction of one step, inclusive), the full-turn step exactly `360/cols`, and every bad
/// value refused with its own error.
#[test]
fn placement_resolves_the_closure_and_refuses_bad_metadata() {
    use orgmesh::scan::ScanError;
    let at = |cols: usize, meta: ScanMeta| Scan::from_fn(3, cols, meta, |_, _| 10.0).unwrap().placement();
    let m = |step: f64| ScanMeta { theta_step_deg: Some(step), ..ScanMeta::default() };
    // 12 columns: a full turn is 30°; the default tolerance is 5 % of a step.
    let p = at(12, ScanMeta::default()).unwrap();
    assert_eq!((p.grid.closure(), p.theta_step_deg), (Closure::FullTurn, 30.0));
    let p = at(12, m(30.1)).unwrap();
    assert_eq!((p.grid.closure(), p.theta_step_deg), (Closure::FullTurn, 30.0), "within tolerance: snapped to 360/cols");
    assert_eq!(at(12, m(29.0)).unwrap().grid.closure(), Closure::Sector);
    assert_eq!(at(12, m(29.0)).unwrap().theta_step_deg, 29.0);
    // Exactly at the tolerance (inclusive): |4 × 96 − 360| = 24 = 0.25 × 96.
    let tol = |t: f64| at(4, ScanMeta { theta_step_deg: Some(96.0), full_turn_tolerance: t, ..ScanMeta::default() }).unwrap();
    assert_eq!((tol(0.25).grid.closure(), tol(0.25).theta_step_deg), (Closure::FullTurn, 90.0));
    assert_eq!((tol(0.24).grid.closure(), tol(0.24).theta_step_deg), (Closure::Sector, 96.0));
    // Forced closures.
    let p = at(12, ScanMeta { closure: ClosureSpec::Full, ..ScanMeta::default() }).unwrap();
    assert_eq!((p.grid.closure(), p.theta_step_deg), (Closure::FullTurn, 30.0));
    // A forced full turn that contradicts the given step is an error naming both.
    assert!(matches!(at(12, ScanMeta { closure: ClosureSpec::Full, theta_step_deg: Some(10.0), ..ScanMeta::default() }), Err(ScanError::ClosureConflict { cols: 12, .. })));
    let p = at(12, ScanMeta { closure: ClosureSpec::Sector, ..ScanMeta::default() }).unwrap();
    assert_eq!((p.grid.closure(), p.theta_step_deg), (Closure::Sector, 30.0));
    // The metadata is carried into the placement (theta0 reduced modulo 360° exactly).
    let p = at(12, ScanMeta { theta0_deg: -1000.0, z0: 4.5, z_step: 0.25, sampling: Sampling::Interlaced, ..ScanMeta::default() }).unwrap();
    assert_eq!((p.theta0_deg, p.z0, p.z_step, p.grid.sampling(), p.grid.rows(), p.grid.cols()), (-280.0, 4.5, 0.25, Sampling::Interlaced, 3, 12));
    // A sector spanning 360° or more overlaps; one spanning just under is fine.
    assert!(matches!(at(5, ScanMeta { closure: ClosureSpec::Sector, theta_step_deg: Some(90.0), ..ScanMeta::default() }), Err(ScanError::Overlap { cols: 5, .. })));
    assert!(at(5, ScanMeta { closure: ClosureSpec::Sector, theta_step_deg: Some(89.9), ..ScanMeta::default() }).is_ok());
    // Cells must span under 180°: a sector step of 179.9° is one, 180° is not; interlaced
    // cells span 1.5 steps, so 119.9° is the most there.
    let sector = |step: f64, sampling: Sampling| at(2, ScanMeta { closure: ClosureSpec::Sector, theta_step_deg: Some(step), sampling, ..ScanMeta::default() });
    assert!(sector(179.9, Sampling::Sequential).is_ok());
    assert!(matches!(sector(180.0, Sampling::Sequential), Err(ScanError::WideCell { .. })));
    assert!(sector(119.9, Sampling::Interlaced).is_ok());
    assert!(matches!(sector(120.0, Sampling::Interlaced), Err(ScanError::WideCell { cell_span_deg, .. }) if cell_span_deg == 180.0));
    // Bad numbers, each named.
    let named = |r: Result<orgmesh::scan::Placement, ScanError>| match r {
        Err(ScanError::NonPositive { name, .. }) | Err(ScanError::NonFinite { name, .. }) => name,
        other => panic!("expected a named error, got {other:?}"),
    };
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert_eq!(named(at(12, m(bad))), "theta step");
        assert_eq!(named(at(12, ScanMeta { z_step: bad, ..ScanMeta::default() })), "z step");
        assert_eq!(named(at(12, ScanMeta { full_turn_tolerance: bad, ..ScanMeta::default() })), "full-turn tolerance");
        assert_eq!(named(at(12, ScanMeta { cutoff: Some(bad), ..ScanMeta::default() })), "cut-off radius");
    }
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(named(at(12, ScanMeta { theta0_deg: bad, ..ScanMeta::default() })), "theta0");
        assert_eq!(named(at(12, ScanMeta { z0: bad, ..ScanMeta::default() })), "z0");
    }
    // Positive but outside the usable range (orgmesh::scan::Limits): refused with the range.
    assert!(matches!(at(12, ScanMeta { cutoff: Some(1e-300), ..ScanMeta::default() }), Err(ScanError::OutOfRange { name: "cut-off radius", .. })));
    assert!(at(12, ScanMeta { cutoff: Some(1e-9), ..ScanMeta::default() }).is_ok());
}

/// The assembly's interval check: every interval must be finite, non-empty and (but for the
/// axis) strictly positive, and the arrays must match the grid; the error names the sample.
#[test]
fn assembly_checks_every_interval_and_names_the_sample() {
    use orgmesh::geometry::CylFrame;
    use orgmesh::solid::{assemble, AssemblyError, Inner, Intervals, SolidOptions};
    let scan = Scan::from_fn(3, 4, ScanMeta::default(), |_, _| 10.0).unwrap();
    let p = scan.placement().unwrap();
    let topo = Topology::new(p.grid, MeshKind::Quad).unwrap();
    let frame = CylFrame::new(&p);
    let run = |inner: Option<&[f64]>, outer: &[f64]| {
        let iv = Intervals { inner: inner.map_or(Inner::Axis, Inner::Radii), outer };
        assemble(&topo, &frame, &iv, None, &SolidOptions::default())
    };
    let ok = vec![10.0; 12];
    let half = vec![5.0; 12];
    assert!(run(None, &ok).is_ok());
    assert!(run(Some(&half), &ok).is_ok());
    assert!(run(None, &[1e-300; 12]).is_ok(), "any positive outer radius over the axis");
    assert_eq!(run(None, &ok[..11]).unwrap_err(), AssemblyError::Shape { what: "outer radii", len: 11, samples: 12 });
    assert_eq!(run(Some(&half[..11]), &ok).unwrap_err(), AssemblyError::Shape { what: "inner radii", len: 11, samples: 12 });
    let with = |v: &[f64], k: usize, x: f64| {
        let mut v = v.to_vec();
        v[k] = x;
        v
    };
    // Sample 7 is row 1, column 3.
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        match run(None, &with(&ok, 7, bad)) {
            Err(AssemblyError::EmptyInterval { i: 1, j: 3, inner, outer }) => assert_eq!((inner, outer.to_bits()), (0.0, bad.to_bits())),
            other => panic!("axis, outer {bad}: {other:?}"),
        }
    }
    for (inner, outer) in [(0.0, 10.0), (-1.0, 10.0), (10.0, 10.0), (11.0, 10.0), (f64::NAN, 10.0), (5.0, f64::INFINITY), (5.0, f64::NAN)] {
        let e = run(Some(&with(&half, 7, inner)), &with(&ok, 7, outer));
        assert!(matches!(e, Err(AssemblyError::EmptyInterval { i: 1, j: 3, .. })), "[{inner}, {outer}]: {e:?}");
    }
    assert!(run(Some(&with(&half, 7, 9.999)), &ok).is_ok());
}

/// Colours follow their samples; an axis point takes its row's mean colour, rounded to nearest.
#[test]
fn colours_follow_samples_and_axis_points_take_the_row_mean() {
    let (rows, cols) = (3usize, 4usize);
    // Row means: channel 0 is (1+2+2+2)/4 = 1.75 → 2 (floor would be 1), channel 1 is
    // (10+10+10+11)/4 = 10.25 → 10, channel 2 is 100 + 10 i, one value per row.
    let rgb: Vec<[u8; 3]> = (0..rows * cols).map(|k| [if k % cols == 0 { 1 } else { 2 }, if k % cols == 3 { 11 } else { 10 }, 100 + 10 * (k / cols) as u8]).collect();
    for mode in [Mode::Object, Mode::Scene] {
        for sector in [false, true] {
            let meta = ScanMeta { closure: if sector { ClosureSpec::Sector } else { ClosureSpec::Full }, theta_step_deg: Some(if sector { 30.0 } else { 90.0 }), ..ScanMeta::default() };
            let scan = Scan::from_fn(rows, cols, meta, |_, _| 10.0).unwrap().with_rgb(rows, cols, rgb.clone()).unwrap();
            let rec = reconstruct(&scan, &ReconstructOptions { mode, ..Default::default() }).unwrap();
            let c = rec.mesh.colors.as_ref().expect("colours kept");
            assert_eq!(c.len(), rec.mesh.positions.len());
            assert_eq!(&c[..rows * cols], &rgb[..], "{mode:?} sector {sector}: sample colours");
            match mode {
                Mode::Object => {
                    // Axis points kept: both cap rows on a full turn, every row on a sector.
                    let kept: Vec<usize> = if sector { (0..rows).collect() } else { vec![0, rows - 1] };
                    let want: Vec<[u8; 3]> = kept.iter().map(|&i| [2, 10, 100 + 10 * i as u8]).collect();
                    assert_eq!(&c[rows * cols..], &want[..], "{mode:?} sector {sector}: axis colours");
                }
                Mode::Scene => assert_eq!(&c[rows * cols..], &rgb[..], "cut-off sheet colours"),
            }
        }
    }
    assert!(Scan::from_fn(rows, cols, ScanMeta::default(), |_, _| 10.0).unwrap().with_rgb(rows, cols + 1, rgb.clone()).is_err());
    assert!(Scan::from_fn(rows, cols, ScanMeta::default(), |_, _| 10.0).unwrap().with_rgb(rows, cols, rgb[1..].to_vec()).is_err());
    assert_eq!((Mode::Object.name(), Mode::Scene.name()), ("object", "scene"));
}

/// Face tags: caps in row planes are `Cap`; a sector's end-column faces are `Wall` (planar)
/// on sequential rows and `Sheet` (not planar: the rows' angles alternate) on interlaced ones.
#[test]
fn end_column_faces_are_walls_only_when_planar() {
    for sampling in [Sampling::Sequential, Sampling::Interlaced] {
        for cap in [CapStyle::Fan, CapStyle::Polygon] {
            for mode in [Mode::Object, Mode::Scene] {
                let meta = ScanMeta { closure: ClosureSpec::Sector, theta_step_deg: Some(10.0), sampling, cutoff: Some(40.0), ..ScanMeta::default() };
                let (rows, cols) = (5usize, 7usize);
                let scan = Scan::from_fn(rows, cols, meta, radius).unwrap();
                let rec = reconstruct(&scan, &ReconstructOptions { mode, cap, kind: MeshKind::Quad, ..Default::default() }).unwrap();
                let count = |t: FaceTag| rec.mesh.tags.iter().filter(|&&x| x == t).count();
                let sheets = (rows - 1) * (cols - 1) * if mode == Mode::Scene { 2 } else { 1 };
                // Polygon caps merge a planar line into one face; fan caps give one per edge.
                let per_wall = if cap == CapStyle::Polygon && sampling == Sampling::Sequential { 1 } else { rows - 1 };
                let per_cap = if cap == CapStyle::Polygon { 1 } else { cols - 1 };
                let (walls, extra_sheets) = match sampling {
                    Sampling::Sequential => (2 * per_wall, 0),
                    Sampling::Interlaced => (0, 2 * (rows - 1)),
                };
                let what = format!("{sampling:?} {cap:?} {mode:?}");
                assert_eq!(count(FaceTag::Wall), walls, "{what}: walls");
                assert_eq!(count(FaceTag::Sheet), sheets + extra_sheets, "{what}: sheet faces");
                assert_eq!(count(FaceTag::Cap), 2 * per_cap, "{what}: caps");
            }
        }
    }
}

/// Element connectivity by its definition: per cell `(i, j)` with corners
/// `a=(i,j), b=(i,j+1), c=(i+1,j+1), d=(i+1,j)`, a wedge `[axis_i, a, b, axis_{i+1}, d, c]`
/// (object mode) or a hexahedron `[a, a', b', b, d, d', c', c]` with `'` the cut-off node
/// (scene mode), and each element's volume positive (VTK node order).
#[test]
fn element_connectivity_follows_the_vtk_order() {
    use orgmesh::solid::elements::ElementKind;
    assert_eq!((ElementKind::Wedge.vtk_type(), ElementKind::Wedge.nodes()), (13, 6));
    assert_eq!((ElementKind::Hexahedron.vtk_type(), ElementKind::Hexahedron.nodes()), (12, 8));
    let none = orgmesh::solid::elements::ElementMesh { positions: Vec::new(), blocks: Vec::new(), surfaces: Vec::new() };
    assert_eq!((none.is_empty(), none.len()), (true, 0));
    let tet = |p: [[f64; 3]; 4]| {
        let u = [0, 1, 2].map(|k| p[1][k] - p[0][k]);
        let v = [0, 1, 2].map(|k| p[2][k] - p[0][k]);
        let w = [0, 1, 2].map(|k| p[3][k] - p[0][k]);
        (u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) + u[2] * (v[0] * w[1] - v[1] * w[0])) / 6.0
    };
    for l in layouts() {
        let mut scan = l.scan();
        scan.meta.cutoff = Some(40.0);
        let (rows, cols) = (l.rows, l.cols);
        let n = rows * cols;
        let v = |i: usize, j: usize| (i * cols + j % cols) as u32;
        let cell_cols = if l.sector_step.is_some() { cols - 1 } else { cols };
        for mode in [Mode::Object, Mode::Scene] {
            let el = reconstruct(&scan, &ReconstructOptions { mode, ..Default::default() }).unwrap().elements();
            assert_eq!((el.len(), el.is_empty()), ((rows - 1) * cell_cols, false));
            assert_eq!(el.blocks.len(), 1);
            assert_eq!(el.blocks[0].connectivity.len(), el.len() * el.blocks[0].kind.nodes());
            assert_eq!(el.positions.len(), if mode == Mode::Object { n + rows } else { 2 * n });
            for i in 0..rows - 1 {
                for j in 0..cell_cols {
                    let k = i * cell_cols + j;
                    let (a, b, c, d) = (v(i, j), v(i, j + 1), v(i + 1, j + 1), v(i + 1, j));
                    let (want, kind): (Vec<u32>, _) = match mode {
                        Mode::Object => (vec![(n + i) as u32, a, b, (n + i + 1) as u32, d, c], ElementKind::Wedge),
                        Mode::Scene => {
                            let o = |x: u32| x + n as u32;
                            (vec![a, o(a), o(b), b, d, o(d), o(c), c], ElementKind::Hexahedron)
                        }
                    };
                    assert_eq!(el.get(k).0, kind);
                    assert_eq!(el.element(k), &want[..], "{l:?} {mode:?} cell ({i},{j})");
                    // Positive volume: the first three nodes and the one above the first.
                    let p = |x: u32| el.positions[x as usize];
                    let e = el.element(k);
                    let up = if mode == Mode::Object { 3 } else { 4 };
                    let vol = tet([p(e[0]), p(e[1]), p(e[2]), p(e[up])]);
                    assert!(vol > 0.0, "{l:?} {mode:?} cell ({i},{j}): base tetrahedron volume {vol}");
                }
            }
        }
    }
}

/// The quad and triangle listings by their definition, cell by cell in row-major order, with
/// corners `a=(i,j), b=(i,j+1), c=(i+1,j+1), d=(i+1,j)`: `quad` is `[a,b,c,d]`, `tri` splits
/// along `a–c`; on interlaced rows the even rows (whose upper neighbour is shifted forward)
/// use the short diagonal `b–d` instead (`quad` then starts at `b`); `tri-alt` splits along
/// `b–d` where `i + j` is odd.
#[test]
fn quad_and_triangle_listings_follow_their_definition() {
    for closure in [Closure::FullTurn, Closure::Sector] {
        for sampling in [Sampling::Sequential, Sampling::Interlaced] {
            let g = GridSpec::new(5, 7, closure, sampling).unwrap();
            for kind in [MeshKind::Quad, MeshKind::Tri, MeshKind::TriAlt] {
                if kind == MeshKind::TriAlt && sampling == Sampling::Interlaced {
                    assert!(Topology::new(g, kind).is_err());
                    continue;
                }
                let t = Topology::new(g, kind).unwrap();
                let mut want: Vec<Vec<u32>> = Vec::new();
                for i in 0..4usize {
                    for j in 0..g.cell_cols() {
                        let v = |i: usize, j: usize| (i * 7 + j % 7) as u32;
                        let (a, b, c, d) = (v(i, j), v(i, j + 1), v(i + 1, j + 1), v(i + 1, j));
                        let short_bd = sampling == Sampling::Interlaced && i % 2 == 0;
                        let bd = short_bd || (kind == MeshKind::TriAlt && (i + j) % 2 == 1);
                        match kind {
                            MeshKind::Quad if short_bd => want.push(vec![b, c, d, a]),
                            MeshKind::Quad => want.push(vec![a, b, c, d]),
                            _ if bd => want.extend([vec![a, b, d], vec![b, c, d]]),
                            _ => want.extend([vec![a, b, c], vec![a, c, d]]),
                        }
                    }
                }
                let got: Vec<Vec<u32>> = t.faces().iter().map(|f| f.to_vec()).collect();
                assert_eq!(got, want, "{closure:?} {sampling:?} {kind:?}");
                assert_eq!(t.face_count(), want.len());
            }
        }
    }
}

/// Names, the watermark flag and face counts of every kind: `face_count` is the number of
/// faces the listing emits, for the hexagon family, `mixed` and watermarked listings too.
#[test]
fn every_kind_counts_the_faces_it_emits() {
    let names = [
        (MeshKind::Quad, "quad"),
        (MeshKind::Tri, "tri"),
        (MeshKind::TriAlt, "tri-alt"),
        (MeshKind::Hex, "hex"),
        (MeshKind::Trapezoid, "trapezoid"),
        (MeshKind::Rhombus, "rhombus"),
        (MeshKind::Mixed, "mixed"),
    ];
    for (k, name) in names {
        assert_eq!(k.name(), name);
        assert_eq!(serde_json::to_value(k).unwrap(), serde_json::json!(name), "the serde name is the CLI name");
    }
    for closure in [Closure::FullTurn, Closure::Sector] {
        for sampling in [Sampling::Sequential, Sampling::Interlaced] {
            let g = GridSpec::new(9, 12, closure, sampling).unwrap();
            let mut listings: Vec<(String, Topology)> = Vec::new();
            for (k, _) in names {
                if k == MeshKind::Mixed || (k == MeshKind::TriAlt && sampling == Sampling::Interlaced) {
                    continue;
                }
                listings.push((k.name().into(), Topology::new(g, k).unwrap()));
            }
            // A map with both labels in blocks, and one with a single hexagon region.
            let map: Vec<u8> = (0..g.samples()).map(|s| u8::from((s / 12) % 4 < 2 && (s % 12) < 8)).collect();
            listings.push(("mixed".into(), Topology::mixed(g, &map).unwrap()));
            listings.push(("mixed, all hexagons".into(), Topology::mixed(g, &vec![1; g.samples()]).unwrap()));
            // A watermark needs room: 48 bits of framed payload in as many hexagon slots.
            listings.push(("watermarked".into(), Topology::watermarked(GridSpec::new(30, 30, closure, sampling).unwrap(), &[0xA5]).unwrap()));
            for (what, t) in &listings {
                let mut n = 0;
                t.for_each_face(|_, _| n += 1);
                assert_eq!(t.face_count(), n, "{closure:?} {sampling:?} {what}");
                assert_eq!(t.faces().len(), n, "{closure:?} {sampling:?} {what}");
                assert_eq!(t.is_watermarked(), what == "watermarked", "{what}");
            }
        }
    }
}

/// The sheet's boundary by its definition: the bottom row left to right on `Row(0)`, the top
/// row right to left on `Row(rows-1)`, and on a sector the first column downward on `Col(0)`
/// and the last column upward on `Col(cols-1)`; the same for every kind.
#[test]
fn boundary_edges_run_along_the_grid_border() {
    use orgmesh::topology::{BoundaryEdge, BoundaryLine};
    let (rows, cols) = (5usize, 7usize);
    let v = |i: usize, j: usize| VertexId((i * cols + j % cols) as u32);
    for closure in [Closure::FullTurn, Closure::Sector] {
        for sampling in [Sampling::Sequential, Sampling::Interlaced] {
            let g = GridSpec::new(rows, cols, closure, sampling).unwrap();
            let cc = g.cell_cols();
            let mut want: Vec<BoundaryEdge> = (0..cc).map(|j| BoundaryEdge { from: v(0, j), to: v(0, j + 1), line: BoundaryLine::Row(0) }).collect();
            want.extend((0..cc).map(|j| BoundaryEdge { from: v(rows - 1, j + 1), to: v(rows - 1, j), line: BoundaryLine::Row(rows as u32 - 1) }));
            if closure == Closure::Sector {
                for i in 0..rows - 1 {
                    want.push(BoundaryEdge { from: v(i + 1, 0), to: v(i, 0), line: BoundaryLine::Col(0) });
                    want.push(BoundaryEdge { from: v(i, cols - 1), to: v(i + 1, cols - 1), line: BoundaryLine::Col(cols as u32 - 1) });
                }
            }
            for kind in [MeshKind::Quad, MeshKind::Tri, MeshKind::Hex, MeshKind::Rhombus] {
                let t = Topology::new(g, kind).unwrap();
                assert_eq!(t.boundary(), want, "{closure:?} {sampling:?} {kind:?}");
            }
        }
    }
}
