use super::{assert_same_mesh, poly_mesh, tri_mesh};
use crate::io::*;
use crate::mesh::PolyMesh;

fn bytes_of(mesh: &PolyMesh, format: MeshFormat, encoding: Encoding) -> Vec<u8> {
    let mut out = Vec::new();
    write_mesh_to(&mut out, mesh, format, &WriteOptions { encoding, ..WriteOptions::default() }).unwrap();
    out
}

#[test]
fn polygon_formats_round_trip_exactly() {
    for colors in [false, true] {
        let m = poly_mesh(colors);
        for (format, enc) in [
            (MeshFormat::Obj, Encoding::Ascii),
            (MeshFormat::Off, Encoding::Ascii),
            (MeshFormat::Ply, Encoding::Ascii),
            (MeshFormat::Ply, Encoding::Binary),
        ] {
            let b = bytes_of(&m, format, enc);
            assert_eq!(MeshFormat::sniff(&b), Some(format), "{format:?} {enc:?}");
            let r = read_mesh_bytes(&b, format).unwrap_or_else(|e| panic!("{format:?} {enc:?}: {e}"));
            assert_same_mesh(&m, &r);
        }
    }
}

#[test]
fn ply_uses_uint_counts_only_for_big_faces() {
    let b = bytes_of(&poly_mesh(false), MeshFormat::Ply, Encoding::Ascii);
    let s = String::from_utf8_lossy(&b);
    assert!(s.contains("property list uint int vertex_indices"));
    assert!(s.contains("property double x") && s.contains("comment orgmesh"));
    let b = bytes_of(&tri_mesh(), MeshFormat::Ply, Encoding::Binary);
    assert!(String::from_utf8_lossy(&b).contains("property list uchar int vertex_indices"));
    assert_same_mesh(&tri_mesh(), &read_mesh_bytes(&b, MeshFormat::Ply).unwrap());
}

#[test]
fn off_with_colors_is_coff() {
    let b = bytes_of(&poly_mesh(true), MeshFormat::Off, Encoding::Ascii);
    assert!(b.starts_with(b"COFF\n"));
    let line3 = String::from_utf8_lossy(&b).lines().nth(2).unwrap().to_string();
    assert!(line3.ends_with(" 255"), "{line3}");
}

#[test]
fn obj_header_and_colours() {
    let b = bytes_of(&poly_mesh(true), MeshFormat::Obj, Encoding::Ascii);
    let s = String::from_utf8(b).unwrap();
    assert!(s.starts_with("# orgmesh\n"));
    assert!(s.contains("v 0 0 0 0.000000 0.000000 1.000000\n"), "{}", &s[..200]);
}

fn stl_soup(m: &PolyMesh) -> Vec<[[u32; 3]; 3]> {
    m.faces.iter().map(|f| [0, 1, 2].map(|k| m.positions[f[k] as usize].map(|x| (x as f32).to_bits()))).collect()
}

#[test]
fn stl_round_trips_in_f32_both_encodings() {
    let m = tri_mesh();
    for enc in [Encoding::Binary, Encoding::Ascii] {
        let b = bytes_of(&m, MeshFormat::Stl, enc);
        assert_eq!(MeshFormat::sniff(&b), Some(MeshFormat::Stl));
        let r = read_mesh_bytes(&b, MeshFormat::Stl).unwrap();
        assert_eq!(stl_soup(&m), stl_soup(&r), "{enc:?}");
        // Welded: every position is distinct in f32 here, so counts match.
        assert_eq!(r.positions.len(), m.positions.len());
        assert!(r.colors.is_none());
        assert!(r.tags.iter().all(|&t| t == crate::mesh::FaceTag::Unknown));
    }
    let a = bytes_of(&m, MeshFormat::Stl, Encoding::Ascii);
    let s = String::from_utf8(a).unwrap();
    assert!(s.starts_with("solid orgmesh\n") && s.trim_end().ends_with("endsolid orgmesh"));
}

#[test]
fn stl_normals_are_unit_or_zero() {
    let mut m = tri_mesh();
    m.faces.push(&[0, 0, 1]); // degenerate
    let b = bytes_of(&m, MeshFormat::Stl, Encoding::Binary);
    let f = |o: usize| f32::from_le_bytes(b[o..o + 4].try_into().unwrap());
    for t in 0..m.faces.len() {
        let o = 84 + 50 * t;
        let n = [f(o), f(o + 4), f(o + 8)];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if t == m.faces.len() - 1 {
            assert_eq!(n, [0.0; 3]);
        } else {
            assert!((len - 1.0).abs() < 1e-5, "triangle {t}: {n:?}");
        }
    }
    // First triangle (0,1,2): check direction against an f64 cross product.
    let p = &m.positions;
    let u: Vec<f64> = (0..3).map(|k| p[1][k] - p[0][k]).collect();
    let v: Vec<f64> = (0..3).map(|k| p[2][k] - p[0][k]).collect();
    let c = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    let l = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    let want = c.map(|x| (x / l) as f32);
    for (k, got) in [f(84), f(88), f(92)].into_iter().enumerate() {
        assert!((got - want[k]).abs() < 1e-6, "{got} vs {}", want[k]);
    }
}

#[test]
fn stl_reader_welds_shared_vertices() {
    // Two triangles sharing an edge, as soup: 6 corners, 4 distinct.
    let mut m = PolyMesh { positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]], ..Default::default() };
    m.faces.push(&[0, 1, 2]);
    m.faces.push(&[2, 1, 3]);
    for enc in [Encoding::Binary, Encoding::Ascii] {
        let r = read_mesh_bytes(&bytes_of(&m, MeshFormat::Stl, enc), MeshFormat::Stl).unwrap();
        assert_eq!(r.positions, m.positions);
        assert_eq!(r.faces, m.faces);
    }
}

#[test]
fn binary_stl_whose_header_says_solid_is_read_as_binary() {
    let mut b = bytes_of(&tri_mesh(), MeshFormat::Stl, Encoding::Binary);
    b[..12].copy_from_slice(b"solid facet ");
    assert_eq!(MeshFormat::sniff(&b), Some(MeshFormat::Stl));
    assert_eq!(read_mesh_bytes(&b, MeshFormat::Stl).unwrap().faces.len(), tri_mesh().faces.len());
}

#[test]
fn empty_meshes_round_trip() {
    let m = PolyMesh::default();
    for (format, enc) in [(MeshFormat::Obj, Encoding::Ascii), (MeshFormat::Off, Encoding::Ascii), (MeshFormat::Ply, Encoding::Ascii), (MeshFormat::Ply, Encoding::Binary), (MeshFormat::Stl, Encoding::Binary), (MeshFormat::Stl, Encoding::Ascii)] {
        let r = read_mesh_bytes(&bytes_of(&m, format, enc), format).unwrap();
        assert!(r.positions.is_empty() && r.faces.is_empty(), "{format:?}");
    }
}

#[test]
fn files_round_trip_and_read_mesh_sniffs() {
    let dir = tempfile::tempdir().unwrap();
    let m = poly_mesh(true);
    for (format, ext) in [(MeshFormat::Obj, "obj"), (MeshFormat::Off, "off"), (MeshFormat::Ply, "ply")] {
        let p = dir.path().join(format!("m.{ext}"));
        write_mesh(&p, &m, format, &WriteOptions::default()).unwrap();
        assert_same_mesh(&m, &read_mesh(&p).unwrap());
        // Misnamed file: content wins over extension.
        let q = dir.path().join(format!("m_{ext}.stl"));
        std::fs::copy(&p, &q).unwrap();
        assert_same_mesh(&m, &read_mesh(&q).unwrap());
    }
    let p = dir.path().join("t.STL");
    write_mesh(&p, &tri_mesh(), MeshFormat::Stl, &WriteOptions::default()).unwrap();
    assert_eq!(read_mesh(&p).unwrap().faces.len(), tri_mesh().faces.len());
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        assert_eq!(std::fs::metadata(&p).unwrap().permissions().mode() & 0o777, 0o644);
    }
}

#[test]
fn format_helpers() {
    use std::path::Path;
    assert_eq!(MeshFormat::from_extension(Path::new("a/B.StL")), Some(MeshFormat::Stl));
    assert_eq!(MeshFormat::from_extension(Path::new("x.obj")), Some(MeshFormat::Obj));
    assert_eq!(MeshFormat::from_extension(Path::new("x.PLY")), Some(MeshFormat::Ply));
    assert_eq!(MeshFormat::from_extension(Path::new("x.off")), Some(MeshFormat::Off));
    assert_eq!(MeshFormat::from_extension(Path::new("x.txt")), None);
    assert_eq!(MeshFormat::from_extension(Path::new("off")), None);
    assert_eq!(MeshFormat::sniff(b"# c\nOFF\n0 0 0\n"), Some(MeshFormat::Off));
    assert_eq!(MeshFormat::sniff(b"COFF 1 0 0\n"), Some(MeshFormat::Off));
    assert_eq!(MeshFormat::sniff(b"# x\r\nv 1 2 3\r\n"), Some(MeshFormat::Obj));
    assert_eq!(MeshFormat::sniff(b"ply\r\nformat ascii 1.0\r\n"), Some(MeshFormat::Ply));
    assert_eq!(MeshFormat::sniff(b"solid x\n facet normal 0 0 0\n"), Some(MeshFormat::Stl));
    assert_eq!(MeshFormat::sniff(b"hello world"), None);
    assert_eq!(MeshFormat::Ply.name(), "PLY");
}
