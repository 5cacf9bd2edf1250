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
