//! The streamed path: the same bytes as the in-memory path for every streamed configuration,
//! the same figures as `analyze`, and a check that fails broken meshes.

use orgmesh::io::stream::{reconstruct_streamed, StreamOptions};
use orgmesh::io::{write_mesh_to, Encoding, MeshFormat, WriteOptions};
use orgmesh::solid::stream::{BandCheck, BandFaces, BandGeometry, StreamCheck, StreamCheckOptions, StreamMode, StreamSolid};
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
    // Valid listings: every band's links decided by the grid.
    let (bands, by_grid) = rec.outcome.bands;
    assert!(bands > 0 && by_grid == bands, "{by_grid} of {bands} bands decided by the grid");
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

/// A small object solid, its measured points and its axis points.
fn small_object(rows: usize, cols: usize) -> (StreamSolid, Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let s = scan(rows, cols, None, false, false);
    let placement = s.placement().unwrap();
    let topo = orgmesh::Topology::new(placement.grid, MeshKind::Quad).unwrap();
    let frame = orgmesh::geometry::CylFrame::new(&placement);
    let solid = StreamSolid::new(&topo, frame.clone(), StreamMode::Object).unwrap();
    let measured: Vec<[f64; 3]> = (0..rows * cols).map(|k| frame.point(k / cols, k % cols, s.radii()[k])).collect();
    let axis: Vec<[f64; 3]> = solid.axis_rows().iter().map(|&i| frame.axis_point(i)).collect();
    (solid, measured, axis)
}

/// The faces and positions of a small object solid, fed to the check in bands of `per` cell
/// rows, with `fault` applied to the faces of the band holding cell row 4 first.
fn check_with(per: usize, fault: impl Fn(&mut BandFaces)) -> orgmesh::MeshReport {
    let (rows, cols) = (9, 12);
    let (solid, measured, axis) = small_object(rows, cols);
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

/// [`check_with`] through [`BandCheck::new`] (as the writer checks bands, in parallel) and
/// [`StreamCheck::band_checked`]: the report, and which bands the grid decided.
fn check_bands(per: usize, fault: impl Fn(&mut BandFaces)) -> (orgmesh::MeshReport, Vec<bool>) {
    let (rows, cols) = (9, 12);
    let (solid, measured, axis) = small_object(rows, cols);
    let mut check = StreamCheck::new(&solid, StreamCheckOptions::default());
    let mut by_grid = Vec::new();
    let mut a = 0;
    while a < rows - 1 {
        let b = (a + per).min(rows - 1);
        let mut f = BandFaces::default();
        solid.outer_faces(a..b, &mut f);
        if (a..b).contains(&4) {
            fault(&mut f);
        }
        // The band's own rows, as the writer holds them.
        let geo = BandGeometry { first: a, cols, samples: rows * cols, measured: &measured[a * cols..(b + 1) * cols], other: &[], axis: &axis, object: true };
        let band = BandCheck::new(&solid, 0, &f, &geo, a..=b, false);
        by_grid.push(band.decided_by_grid());
        check.band_checked(band);
        a = b;
    }
    let geo = BandGeometry { first: 0, cols, samples: rows * cols, measured: &measured, other: &[], axis: &axis, object: true };
    let mut closing = BandFaces::default();
    solid.closing_faces(&mut closing);
    check.closing(&closing, &geo);
    assert_eq!(check.bands(), (by_grid.len(), by_grid.iter().filter(|&&g| g).count()));
    (check.finish(), by_grid)
}

#[test]
fn bands_are_decided_by_the_grid_and_a_fault_has_its_links_walked() {
    type Fault = Box<dyn Fn(&mut BandFaces)>;
    let faults: [(&str, Fault); 5] = [
        ("none", Box::new(|_| {})),
        ("dropped", Box::new(|f| *f = rebuilt(f, |k, face| (k != 5).then(|| face.to_vec())))),
        ("flipped", Box::new(|f| *f = rebuilt(f, |k, face| Some(if k == 5 { face.iter().rev().copied().collect() } else { face.to_vec() })))),
        ("duplicated vertex", Box::new(|f| *f = rebuilt(f, |k, face| Some(if k == 5 { std::iter::once(9 * 12 + 2).chain(face[1..].iter().copied()).collect() } else { face.to_vec() })))),
        ("twice", Box::new(|f| {
            let mut g = f.clone();
            let (face, tag) = f.iter().nth(5).map(|(a, t)| (a.to_vec(), t)).unwrap();
            g.push(&face, tag);
            *f = g;
        })),
    ];
    for per in [1, 3, 8] {
        for (name, fault) in &faults {
            let (r, by_grid) = check_bands(per, fault);
            let want = check_with(per, fault);
            let what = format!("{name}, bands of {per}");
            // The same verdict and counts as the check fed band by band in one thread.
            assert_eq!((r.condition, r.boundary_edges, r.misoriented_edges, r.non_manifold_edges, r.euler, r.components), (want.condition, want.boundary_edges, want.misoriented_edges, want.non_manifold_edges, want.euler, want.components), "{what}");
            assert_eq!((r.vertices, r.edges, r.faces), (want.vertices, want.edges, want.faces), "{what}");
            assert!((r.volume - want.volume).abs() <= 1e-9 * want.volume.abs(), "{what}");
            // Only the band holding the fault has its links walked.
            for (k, &g) in by_grid.iter().enumerate() {
                let faulty = *name != "none" && (k * per..(k + 1) * per).contains(&4);
                assert_eq!(g, !faulty, "{what}: band {k}");
            }
        }
    }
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

mod common;

fn npy_file(dir: &std::path::Path, name: &str, descr: &str, rows: usize, cols: usize, values: &[f64]) -> std::path::PathBuf {
    let payload: Vec<u8> = match descr {
        "<f8" => values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        ">f8" => values.iter().flat_map(|v| v.to_be_bytes()).collect(),
        "<f4" => values.iter().flat_map(|v| (*v as f32).to_le_bytes()).collect(),
        _ => values.iter().flat_map(|v| (*v as f32).to_be_bytes()).collect(),
    };
    let p = dir.join(name);
    std::fs::write(&p, common::npy(descr, &format!("({rows}, {cols})"), &payload)).unwrap();
    p
}

#[test]
fn scans_read_by_rows_give_the_in_memory_files() {
    use orgmesh::io::npy::NpyRows;
    use orgmesh::io::stream::reconstruct_rows;
    let dir = common::tmpdir("stream-rows");
    let s = scan(11, 14, None, false, false);
    for descr in ["<f8", ">f8", "<f4", ">f4"] {
        // The in-memory reference reads the same numbers (float32 files round them).
        let values: Vec<f64> = if descr.ends_with("f4") { s.radii().iter().map(|&r| r as f32 as f64).collect() } else { s.radii().to_vec() };
        let path = npy_file(&dir, &format!("s{}.npy", &descr[1..]), descr, 11, 14, &values);
        let reference = Scan::new(11, 14, values.clone(), s.meta.clone()).unwrap();
        let rows = NpyRows::open(&path).unwrap();
        for mode in [Mode::Object, Mode::Scene] {
            let opts = ReconstructOptions { mode, ..Default::default() };
            for format in [MeshFormat::Stl, MeshFormat::Ply, MeshFormat::Obj] {
                let (want, a) = in_memory(&reference, &opts, format, false);
                // Classified by a pre-pass, or as the passes read the rows (band halos read twice).
                for screen_as_read in [false, true] {
                    let mut got = Vec::new();
                    let sopts = StreamOptions { format, band_cells: 30, window: 2, screen_as_read, ..Default::default() };
                    let rec = reconstruct_rows(&rows, &s.meta, &opts, &sopts, &mut got, &|_| {}).unwrap();
                    assert!(got == want, "{descr} {mode:?} {format:?} screen_as_read={screen_as_read}");
                    let b = rec.summary();
                    assert_eq!((a.vertices, a.faces, a.euler, a.genus, a.condition), (b.vertices, b.faces, b.euler, b.genus, b.condition));
                    assert_eq!(a.cutoff, b.cutoff);
                }
            }
        }
    }
}

#[test]
fn rows_with_voids_or_in_fortran_order_are_refused_by_the_rows_path() {
    use orgmesh::io::npy::NpyRows;
    use orgmesh::io::stream::{reconstruct_rows, RowsError};
    let dir = common::tmpdir("stream-rows-refusals");
    let s = scan(6, 8, None, false, false);
    let mut v = s.radii().to_vec();
    v[2 * 8 + 5] = f64::NAN;
    v[4 * 8 + 1] = -1.0;
    let path = npy_file(&dir, "voids.npy", "<f8", 6, 8, &v);
    let rows = NpyRows::open(&path).unwrap();
    // A pre-pass refuses them before anything is written; classified as read, the same
    // refusal comes after the passes (with bands of one row, halos read twice).
    for screen_as_read in [false, true] {
        let sopts = StreamOptions { screen_as_read, band_cells: 8, ..Default::default() };
        let mut out = Vec::new();
        let err = reconstruct_rows(&rows, &s.meta, &ReconstructOptions::default(), &sopts, &mut out, &|_| {}).unwrap_err();
        match err {
            RowsError::Voids { count, first, beyond_cutoff: false } => assert_eq!((count, first), (2, (2, 5))),
            other => panic!("{other}"),
        }
        assert_eq!(out.is_empty(), !screen_as_read);
    }
    // Below the range floor (a fraction of the largest radius): voids only the largest radius
    // reveals; and, in scene mode with a cut-off given, a sample beyond it.
    let mut low = s.radii().to_vec();
    low[3 * 8 + 3] = 1e-12;
    let low_path = npy_file(&dir, "floor.npy", "<f8", 6, 8, &low);
    let r_max = s.radii().iter().fold(0.0f64, |m, &r| m.max(r));
    let mut scene_meta = s.meta.clone();
    scene_meta.cutoff = Some(r_max * 0.99);
    let scene = ReconstructOptions { mode: Mode::Scene, ..Default::default() };
    for screen_as_read in [false, true] {
        let sopts = StreamOptions { screen_as_read, ..Default::default() };
        let low_rows = NpyRows::open(&low_path).unwrap();
        match reconstruct_rows(&low_rows, &s.meta, &ReconstructOptions::default(), &sopts, &mut Vec::new(), &|_| {}).unwrap_err() {
            RowsError::Voids { count, first, beyond_cutoff: false } => assert_eq!((count, first), (1, (3, 3))),
            other => panic!("{other}"),
        }
        let clean = orgmesh::scan::rows::SliceRows::new(s.radii(), 8);
        match reconstruct_rows(&clean, &scene_meta, &scene, &sopts, &mut Vec::new(), &|_| {}).unwrap_err() {
            RowsError::Voids { beyond_cutoff: true, .. } => {}
            other => panic!("{other}"),
        }
    }
    let mut bytes = std::fs::read(&path).unwrap();
    let at = bytes.windows(5).position(|w| w == b"False").unwrap();
    bytes[at..at + 5].copy_from_slice(b"True ");
    std::fs::write(dir.join("fortran.npy"), &bytes).unwrap();
    let e = NpyRows::open(&dir.join("fortran.npy")).unwrap_err();
    assert!(e.to_string().contains("Fortran"), "{e}");
    let short = &std::fs::read(&path).unwrap()[..200];
    std::fs::write(dir.join("short.npy"), short).unwrap();
    assert!(NpyRows::open(&dir.join("short.npy")).is_err());
}

#[test]
fn the_cli_streams_by_default_and_says_so() {
    let dir = common::tmpdir("stream-cli");
    let s = scan(9, 12, None, false, false);
    npy_file(&dir, "s.npy", "<f8", 9, 12, s.radii());
    let bin = env!("CARGO_BIN_EXE_orgmesh");
    let run = |args: &[&str]| {
        let o = std::process::Command::new(bin).args(args).current_dir(&dir).output().unwrap();
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    };
    run(&["reconstruct", "s.npy", "-o", "a.stl", "--report", "a.json", "-q"]);
    run(&["reconstruct", "s.npy", "-o", "b.stl", "--report", "b.json", "--stream=never", "-q"]);
    assert_eq!(std::fs::read(dir.join("a.stl")).unwrap(), std::fs::read(dir.join("b.stl")).unwrap());
    let a: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("a.json")).unwrap()).unwrap();
    let b: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("b.json")).unwrap()).unwrap();
    assert_eq!(a["streamed"], true);
    assert!(b.get("streamed").is_none());
    assert_eq!(a["condition"], "solid");
    // A void: the rows path hands over to the in-memory path, which fills it.
    let mut v = s.radii().to_vec();
    v[40] = f64::NAN;
    npy_file(&dir, "v.npy", "<f8", 9, 12, &v);
    run(&["reconstruct", "v.npy", "-o", "v.ply", "--report", "vr.json", "-q"]);
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("vr.json")).unwrap()).unwrap();
    assert_eq!(r["voids_filled"], 1);
    assert_eq!(r["streamed"], true, "the mesh is still streamed, from the filled scan in memory");
    // Operators: band-wise from the rows (byte-identical to the in-memory steps) where the
    // scan is beyond the in-memory sample limit or --stream insists; in memory (with each
    // step's counts) otherwise.
    let read = |name: &str| -> serde_json::Value { serde_json::from_slice(&std::fs::read(dir.join(name)).unwrap()).unwrap() };
    run(&["reconstruct", "s.npy", "-o", "m1.ply", "--filter", "median:3", "--filter", "gauss:1", "--report", "m1.json", "--stream", "-q"]);
    run(&["reconstruct", "s.npy", "-o", "m2.ply", "--filter", "median:3", "--filter", "gauss:1", "--report", "m2.json", "--stream=never", "-q"]);
    run(&["reconstruct", "s.npy", "-o", "m3.ply", "--filter", "median:3", "--filter", "gauss:1", "--report", "m3.json", "-q"]);
    run(&["reconstruct", "s.npy", "-o", "m4.ply", "--filter", "median:3", "--filter", "gauss:1", "--report", "m4.json", "--max-samples", "50", "-q"]);
    for f in ["m1.ply", "m3.ply", "m4.ply"] {
        assert!(std::fs::read(dir.join(f)).unwrap() == std::fs::read(dir.join("m2.ply")).unwrap(), "{f}");
    }
    let (m1, m3, m4) = (read("m1.json"), read("m3.json"), read("m4.json"));
    assert_eq!(m1["operators"][0]["streamed"], true);
    assert_eq!(m1["operators"][1]["halo_rows"], 4, "median:3 (1 row) + gauss:1 (3 rows)");
    assert_eq!(m4["operators"][0]["streamed"], true, "beyond --max-samples: band-wise");
    assert!(m3["operators"][0]["changed"].as_u64().is_some(), "in memory: {m3}");
    assert_eq!(m1["volume"], read("m2.json")["volume"]);
    // --stream insists: a kind that is not band-local is an error naming why.
    let o = std::process::Command::new(bin).args(["reconstruct", "s.npy", "-o", "h.ply", "--mesh", "hex", "--stream"]).current_dir(&dir).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not band-local"), "{}", String::from_utf8_lossy(&o.stderr));
}

/// What only the in-memory path builds is refused by name, never written as something else:
/// misses as empty rays, dropouts given a value.
#[test]
fn empty_rays_and_dropout_values_are_refused_by_the_stream() {
    let s = scan(12, 32, None, false, false);
    let sopts = StreamOptions { format: MeshFormat::Ply, ..StreamOptions::default() };
    for (opts, says) in [
        (ReconstructOptions { misses: orgmesh::Misses::Empty(None), ..ReconstructOptions::default() }, "misses as empty rays"),
        (ReconstructOptions { dropouts: orgmesh::Dropouts::Full { reach: 100.0 }, ..ReconstructOptions::default() }, "dropouts given a value"),
        (ReconstructOptions { dropouts: orgmesh::Dropouts::Empty, ..ReconstructOptions::default() }, "dropouts given a value"),
    ] {
        let mut buf = Vec::new();
        match reconstruct_streamed(&s, &opts, &sopts, &mut buf, &|_| {}) {
            Err(orgmesh::io::stream::StreamedError::NotStreamable(why)) => assert!(why.contains(says), "{why}"),
            other => panic!("{:?}", other.map(|r| r.mode)),
        }
        assert!(buf.is_empty());
    }
}
