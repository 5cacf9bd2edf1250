//! The streamed path: the same bytes as the in-memory path for every streamed configuration,
//! the same figures as `analyze`, and a check that fails broken meshes.

use orgmesh::io::stream::{reconstruct_streamed, StreamOptions};
use orgmesh::io::{write_mesh_to, Encoding, MeshFormat, WriteOptions};
use orgmesh::solid::stream::{BandFaces, BandGeometry, StreamCheck, StreamCheckOptions, StreamMode, StreamSolid};
use orgmesh::{reconstruct, synth, Condition, MeshKind, Mode, ReconstructOptions, Sampling, Scan};

fn scan(rows: usize, cols: usize, sector: Option<f64>, interlaced: bool, rgb: bool) -> Scan {
    let mut s = synth::sample(rows, cols, -3.0, 17.0, sector, |t, z| 20.0 + 4.0 * (0.3 * z).sin() + 2.5 * (3.0 * t).cos() + 0.7 * (11.0 * t + z).sin());
    if interlaced {
        s.meta.sampling = Sampling::Interlaced;
    }
    if rgb {
        let c = (0..rows * cols).map(|k| [(k % 251) as u8, (k * 7 % 253) as u8, (k * 13 % 255) as u8]).collect();
        s = s.with_rgb(rows, cols, c).unwrap();
    }
    s
}

fn in_memory(scan: &Scan, opts: &ReconstructOptions, format: MeshFormat, polygons: bool) -> (Vec<u8>, orgmesh::pipeline::Summary) {
    let rec = reconstruct(scan, opts).unwrap();
    let mesh = if polygons && !format.triangles_only() { rec.mesh.compacted() } else { rec.mesh.triangulated() };
    let mut buf = Vec::new();
    write_mesh_to(&mut buf, &mesh, format, &WriteOptions { encoding: Encoding::Binary, ..Default::default() }).unwrap();
    (buf, rec.summary())
}

fn streamed(scan: &Scan, opts: &ReconstructOptions, format: MeshFormat, polygons: bool, band_cells: usize) -> (Vec<u8>, orgmesh::pipeline::Summary) {
    let mut buf = Vec::new();
    let sopts = StreamOptions { format, polygons, band_cells, window: 3, ..Default::default() };
    let rec = reconstruct_streamed(scan, opts, &sopts, &mut buf, &|_| {}).unwrap();
    assert_eq!(rec.outcome.bytes as usize, buf.len());
    (buf, rec.summary())
}

#[test]
fn streamed_files_are_the_in_memory_files_byte_for_byte() {
    let mut cases = 0;
    for (sector, interlaced) in [(None, false), (Some(250.0), false), (None, true), (Some(120.0), true)] {
        for mode in [Mode::Object, Mode::Scene] {
            for kind in [MeshKind::Quad, MeshKind::Tri, MeshKind::TriAlt] {
                if interlaced && kind == MeshKind::TriAlt {
                    continue;
                }
                let s = scan(13, 17, sector, interlaced, mode == Mode::Scene);
                let opts = ReconstructOptions { mode, kind, ..Default::default() };
                for (format, polygons) in [(MeshFormat::Stl, false), (MeshFormat::Ply, false), (MeshFormat::Ply, true), (MeshFormat::Obj, false), (MeshFormat::Obj, true)] {
                    let (want, a) = in_memory(&s, &opts, format, polygons);
                    // Bands of one row, of a few rows, and one band for everything.
                    for band in [1, 40, 1 << 20] {
                        let (got, b) = streamed(&s, &opts, format, polygons, band);
                        let what = format!("{sector:?} interlaced={interlaced} {mode:?} {kind:?} {format:?} polygons={polygons} band={band}");
                        assert!(got == want, "{what}: {} bytes streamed, {} in memory", got.len(), want.len());
                        assert_eq!(a.condition, b.condition, "{what}");
                        assert_eq!((a.vertices, a.faces, a.triangles, a.euler, a.genus, a.components), (b.vertices, b.faces, b.triangles, b.euler, b.genus, b.components), "{what}");
                        assert_eq!(a.faces_by_sides, b.faces_by_sides, "{what}");
                        assert!(((a.volume - b.volume) / a.volume).abs() < 1e-12, "{what}: volume {} vs {}", a.volume, b.volume);
                        assert!(((a.area - b.area) / a.area).abs() < 1e-12, "{what}: area {} vs {}", a.area, b.area);
                        assert!(((a.triangulated_volume - b.triangulated_volume) / a.volume).abs() < 1e-12, "{what}");
                        cases += 1;
                    }
                }
            }
        }
    }
    assert_eq!(cases, 4 * 2 * 3 * 5 * 3 - 2 * 2 * 5 * 3);
}

/// The faces and positions of a small object solid, fed to the check in bands of `per` cell
/// rows, with `fault` applied to the faces of the band holding cell row 4 first.
fn check_with(per: usize, fault: impl Fn(&mut BandFaces)) -> orgmesh::MeshReport {
    let s = scan(9, 12, None, false, false);
    let placement = s.placement().unwrap();
    let topo = orgmesh::Topology::new(placement.grid, MeshKind::Quad).unwrap();
    let frame = orgmesh::geometry::CylFrame::new(&placement);
    let solid = StreamSolid::new(&topo, frame.clone(), StreamMode::Object).unwrap();
    let (rows, cols) = (9, 12);
    let measured: Vec<[f64; 3]> = (0..rows * cols).map(|k| frame.point(k / cols, k % cols, s.radii()[k])).collect();
    let axis: Vec<[f64; 3]> = solid.axis_rows().iter().map(|&i| frame.axis_point(i)).collect();
    let geo = BandGeometry { first: 0, cols, samples: rows * cols, measured: &measured, other: &[], axis: &axis, object: true };
    let mut check = StreamCheck::new(&solid, StreamCheckOptions::default());
    let mut a = 0;
    while a < rows - 1 {
        let b = (a + per).min(rows - 1);
        let mut f = BandFaces::default();
        solid.outer_faces(a..b, &mut f);
        if (a..b).contains(&4) {
            fault(&mut f);
        }
        check.band(0, &f, &geo, a..=b);
        a = b;
    }
    let mut closing = BandFaces::default();
    solid.closing_faces(&mut closing);
    check.closing(&closing, &geo);
    check.finish()
}

fn rebuilt(f: &BandFaces, edit: impl Fn(usize, &[u32]) -> Option<Vec<u32>>) -> BandFaces {
    let mut out = BandFaces::default();
    for (k, (face, tag)) in f.iter().enumerate() {
        if let Some(g) = edit(k, face) {
            out.push(&g, tag);
        }
    }
    out
}

#[test]
fn the_streamed_check_passes_the_solid_and_fails_injected_faults() {
    for per in [1, 3, 8] {
        let ok = check_with(per, |_| {});
        assert_eq!(ok.condition, Condition::Solid, "bands of {per}");
        assert_eq!((ok.euler, ok.genus, ok.components), (2, Some(0), 1));
        // A dropped face: two... four boundary edges.
        let dropped = check_with(per, |f| *f = rebuilt(f, |k, face| (k != 5).then(|| face.to_vec())));
        assert_eq!(dropped.condition, Condition::Oriented, "dropped face, bands of {per}");
        assert_eq!(dropped.boundary_edges, 4);
        // A flipped face: its four edges run the same way as their neighbours'.
        let flipped = check_with(per, |f| *f = rebuilt(f, |k, face| Some(if k == 5 { face.iter().rev().copied().collect() } else { face.to_vec() })));
        assert_eq!(flipped.condition, Condition::Regular, "flipped face, bands of {per}");
        assert_eq!(flipped.misoriented_edges, 4);
        // A duplicated vertex: one face uses a copy (the next id past the grid) of its first
        // corner, which the geometry does not hold: a degenerate face and open edges.
        let dup = check_with(per, |f| *f = rebuilt(f, |k, face| Some(if k == 5 { std::iter::once(9 * 12 + 2).chain(face[1..].iter().copied()).collect() } else { face.to_vec() })));
        assert!(dup.condition < Condition::Closed, "duplicated vertex, bands of {per}: {:?}", dup.condition);
        // A face listed twice: non-manifold edges.
        let twice = check_with(per, |f| {
            let mut g = f.clone();
            let (face, tag) = f.iter().nth(5).map(|(a, t)| (a.to_vec(), t)).unwrap();
            g.push(&face, tag);
            *f = g;
        });
        assert_eq!(twice.condition, Condition::Irregular, "face twice, bands of {per}");
    }
}

#[test]
fn a_pinched_vertex_is_found() {
    // Two tetrahedra sharing one vertex (id 0): closed, oriented, but pinched there.
    let s = scan(2, 3, None, false, false);
    let placement = s.placement().unwrap();
    let topo = orgmesh::Topology::new(placement.grid, MeshKind::Quad).unwrap();
    let solid = StreamSolid::new(&topo, orgmesh::geometry::CylFrame::new(&placement), StreamMode::Object).unwrap();
    let p: Vec<[f64; 3]> = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [0.0; 3]];
    let mut f = BandFaces::default();
    for t in [[0u32, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2], [0, 4, 5], [0, 6, 4], [4, 6, 5], [0, 5, 6]] {
        f.push(&t, orgmesh::FaceTag::Sheet);
    }
    let geo = BandGeometry { first: 0, cols: 3, samples: 6, measured: &p[..6], other: &[], axis: &p[6..], object: true };
    let mut check = StreamCheck::new(&solid, StreamCheckOptions::default());
    check.closing(&f, &geo);
    let r = check.finish();
    assert_eq!(r.condition, Condition::Closed, "{r:?}");
    assert_eq!(r.pinched_vertices, 1);
}
