use super::{poly_mesh, tri_mesh};
use crate::io::*;
use crate::mesh::PolyMesh;

fn err(bytes: &[u8], format: MeshFormat) -> MeshIoError {
    match read_mesh_bytes(bytes, format) {
        Ok(m) => panic!("expected an error, got a mesh with {} vertices", m.positions.len()),
        Err(e) => e,
    }
}

fn msg(e: &MeshIoError) -> String {
    e.to_string()
}

// ---------- OBJ ----------

#[test]
fn obj_reads_all_face_forms_relative_indices_and_ignores_the_rest() {
    let src = b"# c\r\nmtllib a.mtl\r\no thing\r\ng grp\r\ns 1\r\nusemtl m\r\nv 0 0 0\r\nv 1 0 0 # trailing\r\nv 1 1 0\r\nv 0 1 0\r\nvt 0 0\r\nvn 0 0 1\r\nf 1 2/1 3//1 4/1/1\r\nf -4 -3 -2\r\nl 1 2\r\n\r\n";
    let m = read_mesh_bytes(src, MeshFormat::Obj).unwrap();
    assert_eq!(m.positions.len(), 4);
    assert_eq!(m.faces.get(0), &[0, 1, 2, 3]);
    assert_eq!(m.faces.get(1), &[0, 1, 2]);
    assert!(m.colors.is_none());
}

#[test]
fn obj_reads_vertex_colours() {
    let m = read_mesh_bytes(b"v 0 0 0 1 0 0.5\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n", MeshFormat::Obj).unwrap();
    assert_eq!(m.colors.unwrap(), vec![[255, 0, 128], [0, 255, 0], [0, 0, 255]]);
}

#[test]
fn obj_forward_references_are_allowed() {
    let m = read_mesh_bytes(b"f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n", MeshFormat::Obj).unwrap();
    assert_eq!(m.faces.len(), 1);
}

#[test]
fn obj_errors_name_line_and_value() {
    let e = err(b"v 0 0 0\nv 1 0 zz\n", MeshFormat::Obj);
    assert!(matches!(&e, MeshIoError::BadNumber { at: Place::Line(2), token } if token == "zz"), "{e:?}");
    assert_eq!(msg(&e), "line 2: \"zz\" is not a number");

    let e = err(b"v 0 0 0\nv 1 0 0\nf 1 2\n", MeshFormat::Obj);
    assert!(matches!(e, MeshIoError::TooFewCorners { at: Place::Line(3), count: 2 }), "{e:?}");

    let e = err(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", MeshFormat::Obj);
    assert!(matches!(e, MeshIoError::ZeroIndex { at: Place::Line(4) }), "{e:?}");

    let mut src = String::new();
    for _ in 0..512 {
        src.push_str("v 0 0 0\n");
    }
    for _ in 0..4 {
        src.push_str("# pad\n");
    }
    src.push_str("f 1 2 900\n");
    let e = err(src.as_bytes(), MeshFormat::Obj);
    assert!(matches!(e, MeshIoError::IndexOutOfRange { at: Place::Line(517), index: 900, vertex_count: 512 }), "{e:?}");

    let e = err(b"v 0 0 0\nv 0 0 0\nv 0 0 0\nf -1 -2 -4\n", MeshFormat::Obj);
    assert!(matches!(e, MeshIoError::IndexOutOfRange { at: Place::Line(4), index: -4, vertex_count: 3 }), "{e:?}");

    let e = err(b"v 0 0 0\nf 1 x 2\n", MeshFormat::Obj);
    assert!(matches!(&e, MeshIoError::BadNumber { at: Place::Line(2), token } if token == "x"), "{e:?}");
    let e = err(b"v 0 0\n", MeshFormat::Obj);
    assert!(matches!(e, MeshIoError::Syntax { at: Place::Line(1), .. }), "{e:?}");
}

#[test]
fn read_mesh_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("fran.obj");
    let mut src = String::new();
    for _ in 0..512 {
        src.push_str("v 0 0 0\n");
    }
    src.push_str("# a\n# b\n# c\n# d\nf 1 2 900\n");
    std::fs::write(&p, src).unwrap();
    let e = read_mesh(&p).unwrap_err();
    assert_eq!(msg(&e), format!("{} line 517: face index 900 is out of range (file has 512 vertices)", p.display()));
    assert!(matches!(e.inner(), MeshIoError::IndexOutOfRange { .. }));

    let q = dir.path().join("empty.obj");
    std::fs::write(&q, b"").unwrap();
    let e = read_mesh(&q).unwrap_err();
    assert_eq!(msg(&e), format!("{}: file is empty", q.display()));

    let e = read_mesh(&dir.path().join("missing.ply")).unwrap_err();
    assert!(matches!(&e, MeshIoError::Io { op: "read", .. }), "{e:?}");
    assert!(msg(&e).starts_with("cannot read ") && msg(&e).contains("missing.ply"), "{e}");

    let r = dir.path().join("what.xyz");
    std::fs::write(&r, b"hello").unwrap();
    assert!(matches!(read_mesh(&r).unwrap_err().inner(), MeshIoError::UnknownFormat));
}

// ---------- STL ----------

#[test]
fn stl_errors() {
    assert!(matches!(err(b"", MeshFormat::Stl), MeshIoError::Empty));
    let mut out = Vec::new();
    write_mesh_to(&mut out, &tri_mesh(), MeshFormat::Stl, &WriteOptions::default()).unwrap();
    let e = err(&out[..out.len() - 7], MeshFormat::Stl);
    let n = tri_mesh().faces.len() as u64;
    assert!(matches!(e, MeshIoError::StlSize { triangles, expected, actual } if triangles == n && expected == 84 + 50 * n && actual == out.len() - 7), "{e:?}");
    assert!(msg(&e).starts_with("header: declares"), "{e}");
    assert!(matches!(err(&out[..50], MeshFormat::Stl), MeshIoError::Truncated { at: Place::Header }));

    let e = err(b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 nope\n", MeshFormat::Stl);
    assert!(matches!(&e, MeshIoError::BadNumber { at: Place::Line(6), token } if token == "nope"), "{e:?}");
    let e = err(b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n", MeshFormat::Stl);
    assert!(matches!(e, MeshIoError::Syntax { at: Place::Line(6), .. }), "{e:?}");
    let e = err(b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\n", MeshFormat::Stl);
    assert!(matches!(e, MeshIoError::Syntax { at: Place::Line(6), .. }), "{e:?}");
    let e = err(b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n", MeshFormat::Stl);
    assert!(msg(&e).contains("endsolid"), "{e}");
}

#[test]
fn stl_write_rejects_polygons_and_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("quad.stl");
    let m = poly_mesh(false); // face 0 is a quad
    let e = write_mesh(&p, &m, MeshFormat::Stl, &WriteOptions::default()).unwrap_err();
    assert!(matches!(e.inner(), MeshIoError::NotTriangle { face: 0, sides: 4 }), "{e:?}");
    assert_eq!(msg(&e), format!("{} face 0: has 4 sides, but STL stores only triangles (triangulate first)", p.display()));
    assert!(!p.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "temporary file left behind");

    // An existing file is not changed either.
    std::fs::write(&p, b"old").unwrap();
    assert!(write_mesh(&p, &m, MeshFormat::Stl, &WriteOptions { encoding: Encoding::Ascii, ..WriteOptions::default() }).is_err());
    assert_eq!(std::fs::read(&p).unwrap(), b"old");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);

    // Later faces are found too.
    let mut t = tri_mesh();
    t.faces.push(&[0, 1, 2, 3, 4]);
    let k = t.faces.len() - 1;
    assert!(matches!(write_mesh_to(&mut Vec::new(), &t, MeshFormat::Stl, &WriteOptions::default()), Err(MeshIoError::NotTriangle { face, sides: 5 }) if face == k));
}

#[test]
fn writers_reject_inconsistent_meshes() {
    let mut m = poly_mesh(true);
    m.colors.as_mut().unwrap().pop();
    assert!(matches!(write_mesh_to(&mut Vec::new(), &m, MeshFormat::Ply, &WriteOptions::default()), Err(MeshIoError::InvalidMesh { .. })));
    let mut m = PolyMesh { positions: vec![[0.0; 3]; 3], ..Default::default() };
    m.faces.push(&[0, 1, 3]);
    let e = write_mesh_to(&mut Vec::new(), &m, MeshFormat::Obj, &WriteOptions::default()).unwrap_err();
    assert!(msg(&e).contains("face 0 uses vertex 3"), "{e}");
}

#[test]
fn write_to_missing_directory_is_io_error_with_path() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("no/such/dir/m.obj");
    let e = write_mesh(&p, &poly_mesh(false), MeshFormat::Obj, &WriteOptions::default()).unwrap_err();
    assert!(matches!(&e, MeshIoError::Io { op: "write", path, .. } if path == &p), "{e:?}");
}

// ---------- PLY ----------

const PLY_HEAD: &str = "ply\nformat ascii 1.0\ncomment hi\nobj_info x\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";

#[test]
fn ply_errors() {
    let e = err(b"plyx\nformat ascii 1.0\n", MeshFormat::Ply);
    assert!(matches!(&e, MeshIoError::BadMagic { found, .. } if found == "plyx"), "{e:?}");
    assert_eq!(msg(&e), "line 1: expected 'ply', found \"plyx\"");

    let e = err(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty flot x\nend_header\n", MeshFormat::Ply);
    assert!(matches!(e, MeshIoError::Syntax { at: Place::Line(4), .. }), "{e:?}");
    assert!(msg(&e).starts_with("line 4: unknown property type \"flot\""), "{e}");
    let e = err(b"ply\nformat ascii 1.0\nbogus line\nend_header\n", MeshFormat::Ply);
    assert!(matches!(e, MeshIoError::Syntax { at: Place::Line(3), .. }), "{e:?}");
    let e = err(b"ply\nformat ascii 1.0\nelement vertex 3\n", MeshFormat::Ply);
    assert!(msg(&e).contains("end_header"), "{e}");
    let e = err(b"ply\nformat binary_middle_endian 1.0\nend_header\n", MeshFormat::Ply);
    assert!(matches!(e, MeshIoError::Unsupported { at: Place::Line(2), .. }), "{e:?}");

    // Truncated data: ascii and binary name the element item.
    let e = err(format!("{PLY_HEAD}0 0 0\n1 0 0\n0 1").as_bytes(), MeshFormat::Ply);
    assert!(matches!(&e, MeshIoError::Truncated { at: Place::Item { element, index: 2 } } if element == "vertex"), "{e:?}");
    let mut out = Vec::new();
    write_mesh_to(&mut out, &poly_mesh(true), MeshFormat::Ply, &WriteOptions::default()).unwrap();
    let e = err(&out[..out.len() - 3], MeshFormat::Ply);
    assert!(matches!(&e, MeshIoError::Truncated { at: Place::Item { element, index: 4 } } if element == "face"), "{e:?}");
    assert_eq!(msg(&e), "face 4: data ends early (file is truncated)");

    // Absurd counts rejected before allocating.
    let e = err(b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000000\nproperty double x\nproperty double y\nproperty double z\nend_header\n\0\0\0\0", MeshFormat::Ply);
    assert!(matches!(&e, MeshIoError::AbsurdCount { element, count: 4000000000000, remaining: 4, .. } if element == "vertex"), "{e:?}");
    let e = err(b"ply\nformat ascii 1.0\nelement vertex 18446744073709551615\nproperty double x\nproperty double y\nproperty double z\nend_header\n1 2 3\n", MeshFormat::Ply);
    assert!(matches!(e, MeshIoError::AbsurdCount { .. }), "{e:?}");

    let e = err(format!("{PLY_HEAD}0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n").as_bytes(), MeshFormat::Ply);
    assert!(matches!(e, MeshIoError::IndexOutOfRange { at: Place::Line(15), index: 3, vertex_count: 3 }), "{e:?}");
    let e = err(format!("{PLY_HEAD}0 0 0\n1 0 0\n0 1 0\n2 0 1\n").as_bytes(), MeshFormat::Ply);
    assert!(matches!(e, MeshIoError::TooFewCorners { count: 2, .. }), "{e:?}");
    let e = err(format!("{PLY_HEAD}0 0 0\n1 0 x\n0 1 0\n3 0 1 2\n").as_bytes(), MeshFormat::Ply);
    assert!(matches!(&e, MeshIoError::BadNumber { at: Place::Line(13), token } if token == "x"), "{e:?}");
    let e = err(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n", MeshFormat::Ply);
    assert!(msg(&e).contains("'z'"), "{e}");

    // Binary face index out of range names the face item.
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    b.extend(std::iter::repeat_n(0u8, 72));
    for f in [[0i32, 1, 2], [0, 1, 5]] {
        b.push(3);
        for i in f {
            b.extend_from_slice(&i.to_le_bytes());
        }
    }
    let e = err(&b, MeshFormat::Ply);
    assert!(matches!(&e, MeshIoError::IndexOutOfRange { at: Place::Item { element, index: 1 }, index: 5, vertex_count: 3 } if element == "face"), "{e:?}");
    assert_eq!(msg(&e), "face 1: face index 5 is out of range (file has 3 vertices)");
}

#[test]
fn ply_reads_types_orders_big_endian_and_skips_unknowns() {
    // Big endian, mixed types, an unknown element with a list, extra vertex properties,
    // float colours, `vertex_index` name and an extra face property.
    let mut b: Vec<u8> = b"ply\r\nformat binary_big_endian 1.0\r\ncomment c\r\nelement material 1\r\nproperty list ushort float junk\r\nproperty int8 k\r\nelement vertex 3\r\nproperty uint16 id\r\nproperty float64 z\r\nproperty float32 x\r\nproperty list uint8 int16 neighbours\r\nproperty double y\r\nproperty float red\r\nproperty float green\r\nproperty float blue\r\nelement face 1\r\nproperty uchar flags\r\nproperty list int uint vertex_index\r\nproperty list uchar double uv\r\nend_header\r\n".to_vec();
    b.extend_from_slice(&2u16.to_be_bytes());
    b.extend_from_slice(&1.5f32.to_be_bytes());
    b.extend_from_slice(&2.5f32.to_be_bytes());
    b.push(7);
    let verts = [[0.1f64, 0.25f64, 7.0f64], [1.0, 0.0, 0.0], [0.0, 1.0, 0.3]];
    for (i, v) in verts.iter().enumerate() {
        b.extend_from_slice(&(i as u16).to_be_bytes());
        b.extend_from_slice(&v[2].to_be_bytes());
        b.extend_from_slice(&(v[0] as f32).to_be_bytes());
        b.push(2);
        b.extend_from_slice(&1i16.to_be_bytes());
        b.extend_from_slice(&2i16.to_be_bytes());
        b.extend_from_slice(&v[1].to_be_bytes());
        for c in [1.0f32, 0.0, 0.5] {
            b.extend_from_slice(&c.to_be_bytes());
        }
    }
    b.push(9);
    b.extend_from_slice(&3i32.to_be_bytes());
    for i in [2u32, 1, 0] {
        b.extend_from_slice(&i.to_be_bytes());
    }
    b.push(1);
    b.extend_from_slice(&0.5f64.to_be_bytes());
    let m = read_mesh_bytes(&b, MeshFormat::Ply).unwrap();
    assert_eq!(m.positions.len(), 3);
    assert_eq!(m.positions[0], [0.1f32 as f64, 0.25, 7.0]);
    assert_eq!(m.positions[2], [0.0, 1.0, 0.3]);
    assert_eq!(m.faces.get(0), &[2, 1, 0]);
    assert_eq!(m.colors.unwrap()[1], [255, 0, 128]);

    // Ascii with an unknown element after the faces and uchar colours.
    let src = "ply\nformat ascii 1.0\nelement vertex 3\nproperty uchar red\nproperty float x\nproperty float y\nproperty float z\nproperty uchar green\nproperty uchar blue\nelement face 1\nproperty list uchar int vertex_indices\nelement edge 2\nproperty int a\nproperty list uchar int b\nend_header\n10 0 0 0 20 30\n11 1 0 0 21 31\n12 0 1 0 22 32\n3 0 1 2\n1 2 0 1\n3 1 7\n";
    let m = read_mesh_bytes(src.as_bytes(), MeshFormat::Ply).unwrap();
    assert_eq!(m.colors.unwrap()[2], [12, 22, 32]);
    assert_eq!(m.faces.len(), 1);
    // A vertex-only file (point cloud) reads with no faces.
    let m = read_mesh_bytes(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n", MeshFormat::Ply).unwrap();
    assert_eq!((m.positions.len(), m.faces.len()), (1, 0));
}

// ---------- OFF ----------

#[test]
fn off_reads_variants() {
    let m = read_mesh_bytes(b"# comment\nOFF 4 2 0\n0 0 0\n1 0 0 # c\n\n1 1 0\n0 1 0\n3 0 1 2 255 0 0\n3 0 2 3\n", MeshFormat::Off).unwrap();
    assert_eq!((m.positions.len(), m.faces.len()), (4, 2));
    assert!(m.colors.is_none());
    let m = read_mesh_bytes(b"COFF\n3 1 0\n0 0 0 1 0 0 1\n1 0 0 0 1 0 1\n0 1 0 0.5 0.5 0.5 1\n3 0 1 2\n", MeshFormat::Off).unwrap();
    assert_eq!(m.colors.unwrap(), vec![[1, 0, 0], [0, 1, 0], [128, 128, 128]]);
    let m = read_mesh_bytes(b"NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n", MeshFormat::Off).unwrap();
    assert_eq!(m.positions[1], [1.0, 0.0, 0.0]);
    let m = read_mesh_bytes(b"CNOFF\n3 1\n0 0 0 0 0 1 10 20 30\n1 0 0 0 0 1 10 20 30\n0 1 0 0 0 1 10 20 30\n3 0 1 2\n", MeshFormat::Off).unwrap();
    assert_eq!(m.colors.unwrap()[0], [10, 20, 30]);
    let m = read_mesh_bytes(b"3 1 0\r\n0 0 0\r\n1 0 0\r\n0 1 0\r\n3 0 1 2\r\n", MeshFormat::Off).unwrap();
    assert_eq!(m.faces.len(), 1);
}

#[test]
fn off_errors() {
    let e = err(b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", MeshFormat::Off);
    assert!(matches!(e, MeshIoError::IndexOutOfRange { at: Place::Line(6), index: 3, vertex_count: 3 }), "{e:?}");
    assert_eq!(msg(&e), "line 6: face index 3 is out of range (file has 3 vertices)");
    let e = err(b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", MeshFormat::Off);
    assert!(matches!(e, MeshIoError::TooFewCorners { at: Place::Line(6), count: 2 }), "{e:?}");
    let e = err(b"OFF\n3 1 0\n0 0 0\n1 q 0\n0 1 0\n3 0 1 2\n", MeshFormat::Off);
    assert!(matches!(&e, MeshIoError::BadNumber { at: Place::Line(4), token } if token == "q"), "{e:?}");
    let e = err(b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n", MeshFormat::Off);
    assert!(matches!(e, MeshIoError::Syntax { at: Place::Line(6), .. }), "{e:?}");
    let e = err(b"OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n# padding so the size check passes\n", MeshFormat::Off);
    assert!(matches!(&e, MeshIoError::Truncated { at: Place::Item { element, index: 1 } } if element == "face"), "{e:?}");
    let e = err(b"OFF\n99999999999 1 0\n0 0 0\n", MeshFormat::Off);
    assert!(matches!(&e, MeshIoError::AbsurdCount { element, count: 99999999999, .. } if element == "vertex"), "{e:?}");
    let e = err(b"OFF\n1 99999999999 0\n0 0 0\n", MeshFormat::Off);
    assert!(matches!(&e, MeshIoError::AbsurdCount { element, .. } if element == "face"), "{e:?}");
    let e = err(b"OFX\n1 1 0\n", MeshFormat::Off);
    assert!(matches!(e, MeshIoError::BadMagic { .. }), "{e:?}");
    let e = err(b"OFF\n-1 1 0\n", MeshFormat::Off);
    assert!(matches!(e, MeshIoError::Syntax { at: Place::Line(2), .. }), "{e:?}");
    let e = err(b"4OFF\n1 0 0\n0 0 0 1\n", MeshFormat::Off);
    assert!(matches!(e, MeshIoError::Unsupported { .. }), "{e:?}");
    let e = err(b"COFF\n1 0 0\n0 0 0\n", MeshFormat::Off);
    assert!(msg(&e).contains("colour"), "{e}");
}
