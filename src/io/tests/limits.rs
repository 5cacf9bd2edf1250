//! Every reader against [`ReadLimits`] (declared sizes refused before allocating, counted
//! sizes refused while reading), the byte cap on files and streams, and the UTF-8 byte
//! order mark in every text format.

use crate::io::cyberware::{read_cyberware_bytes_with, CyberwareOptions};
use crate::io::depth::{read_depth_bytes_with, DepthOptions, ImageFormat};
use crate::io::npy::{read_npy_bytes_with, read_npy_rgb_bytes_with};
use crate::io::pointcloud::{read_cloud_bytes_with, CloudFormat, PointCloudError};
use crate::io::scan_file::read_meta;
use crate::io::text::parse_text_bytes_with;
use crate::io::*;

fn lim(f: impl FnOnce(&mut ReadLimits)) -> ReadLimits {
    let mut l = ReadLimits::default();
    f(&mut l);
    l
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

/// A PNG that declares `w × h` 16-bit grayscale pixels but carries only one row of data
/// (what a hostile file looks like to the decoder before it reads the data).
pub(super) fn png_declaring(w: u32, h: u32) -> Vec<u8> {
    let chunk = |out: &mut Vec<u8>, kind: &[u8], data: &[u8]| {
        out.extend((data.len() as u32).to_be_bytes());
        let body = [kind, data].concat();
        out.extend(&body);
        out.extend(crc32(&body).to_be_bytes());
    };
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend(w.to_be_bytes());
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([16, 0, 0, 0, 0]);
    chunk(&mut out, b"IHDR", &ihdr);
    // zlib stored block of one filter byte and a zero row start (incomplete image).
    chunk(&mut out, b"IDAT", &[0x78, 0x01, 0x01, 0x01, 0x00, 0xFE, 0xFF, 0x00]);
    chunk(&mut out, b"IEND", &[]);
    out
}

/// A little-endian uncompressed 16-bit grayscale TIFF header declaring `w × h` (one strip
/// of 4 bytes).
fn tiff_declaring(w: u32, h: u32) -> Vec<u8> {
    let mut t = b"II*\0".to_vec();
    t.extend(8u32.to_le_bytes());
    let entries: [(u16, u16, u32); 8] = [(256, 4, w), (257, 4, h), (258, 3, 16), (259, 3, 1), (262, 3, 1), (273, 4, 0), (278, 4, h), (279, 4, 4)];
    let data_off = 8 + 2 + 12 * entries.len() as u32 + 4;
    t.extend((entries.len() as u16).to_le_bytes());
    for (tag, ty, v) in entries {
        t.extend(tag.to_le_bytes());
        t.extend(ty.to_le_bytes());
        t.extend(1u32.to_le_bytes());
        let v = if tag == 273 { data_off } else { v };
        if ty == 3 {
            t.extend((v as u16).to_le_bytes());
            t.extend([0, 0]);
        } else {
            t.extend(v.to_le_bytes());
        }
    }
    t.extend(0u32.to_le_bytes());
    t.extend([0, 1, 0, 2]);
    t
}

fn npy(shape: &str, descr: &str, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    crate::io::npy::write_header(&mut out, descr, shape).unwrap();
    out.extend(payload);
    out
}

#[test]
fn images_are_refused_from_their_declared_size() {
    let o = DepthOptions::default();
    let e = read_depth_bytes_with(&png_declaring(16384, 16384), ImageFormat::Png, &o, &ReadLimits::default()).unwrap_err();
    assert_eq!(e.to_string(), "PNG image 16384×16384 has 268435456 samples, more than the limit of 4194304 (raise it with --max-samples)");
    let e = read_depth_bytes_with(&png_declaring(4096, 2048), ImageFormat::Png, &o, &ReadLimits::default()).unwrap_err();
    assert!(e.to_string().contains("4096×2048 has 8388608 samples"), "{e}");
    // Within the limit the same file gets as far as its (missing) data.
    let e = read_depth_bytes_with(&png_declaring(4096, 2048), ImageFormat::Png, &o, &lim(|l| l.max_samples = 1 << 24)).unwrap_err();
    assert!(e.to_string().starts_with("PNG decoding failed"), "{e}");
    let e = read_depth_bytes_with(&tiff_declaring(20000, 30000), ImageFormat::Tiff, &o, &ReadLimits::default()).unwrap_err();
    assert!(e.to_string().starts_with("TIFF image 20000×30000 has 600000000 samples, more than the limit"), "{e}");
    let m = read_depth_bytes_with(&tiff_declaring(2, 1), ImageFormat::Tiff, &o, &lim(|l| l.max_samples = 2)).unwrap();
    assert_eq!((m.rows, m.cols), (1, 2));
    assert!(read_depth_bytes_with(&tiff_declaring(2, 1), ImageFormat::Tiff, &o, &lim(|l| l.max_samples = 1)).is_err());
}

#[test]
fn npy_shapes_above_the_sample_limit_are_refused() {
    let data = vec![0u8; 8 * 20 * 30];
    let l = lim(|l| l.max_samples = 599);
    let e = read_npy_bytes_with(&npy("(20, 30)", "<f8", &data), &l).unwrap_err();
    assert_eq!(e.to_string(), "header: shape (20, 30) has 600 samples, more than the limit of 599 (raise it with --max-samples)");
    assert!(read_npy_bytes_with(&npy("(20, 30)", "<f8", &data), &lim(|l| l.max_samples = 600)).is_ok());
    // A lying header stays a truncation, whatever the limit.
    let e = read_npy_bytes_with(&npy("(2000, 3000)", "<f8", &data), &l).unwrap_err();
    assert!(matches!(e, MatrixError::Truncated { .. }), "{e:?}");
    // A version 2 header may claim 4 GiB of header: refused from the length word.
    let mut v2 = b"\x93NUMPY\x02\x00".to_vec();
    v2.extend(u32::MAX.to_le_bytes());
    v2.extend(b"{'descr': '<f8'");
    let e = read_npy_bytes_with(&v2, &ReadLimits::default()).unwrap_err();
    assert_eq!(e.to_string(), "header: header length 4294967295 is more than 65535 bytes (a scan's header needs about a hundred)");
    // Colour images count pixels, not bytes.
    let rgb = vec![0u8; 20 * 30 * 3];
    assert!(read_npy_rgb_bytes_with(&npy("(20, 30, 3)", "|u1", &rgb), &lim(|l| l.max_samples = 600)).is_ok());
    assert!(matches!(read_npy_rgb_bytes_with(&npy("(20, 30, 3)", "|u1", &rgb), &l).unwrap_err(), MatrixError::Limit(_)));
}

#[test]
fn npy_files_are_refused_before_their_data_is_read() {
    let dir = tempfile::tempdir().unwrap();
    // 30000 × 30000 f8 is 7.2 GB; the sparse file costs nothing on disk.
    let p = dir.path().join("big.npy");
    let f = std::fs::File::create(&p).unwrap();
    let head = npy("(30000, 30000)", "<f8", &[]);
    std::io::Write::write_all(&mut &f, &head).unwrap();
    f.set_len(head.len() as u64 + 8 * 30000 * 30000).unwrap();
    let e = read_npy_with(&p, &lim(|l| l.max_bytes = u64::MAX)).unwrap_err();
    assert!(e.to_string().ends_with("big.npy: header: shape (30000, 30000) has 900000000 samples, more than the limit of 4194304 (raise it with --max-samples)"), "{e}");
    // With the default byte cap the size alone refuses it.
    let e = read_npy(&p).unwrap_err();
    assert!(e.to_string().contains(&format!("file has {} bytes, more than the limit of 536870912 (raise it with --max-bytes)", head.len() as u64 + 7_200_000_000)), "{e}");
    // Trailing bytes after the data are not read (nor needed).
    let q = dir.path().join("small.npy");
    std::fs::write(&q, [npy("(2, 2)", "<f8", &[1.0f64, 2.0, 3.0, 4.0].iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<u8>>()), vec![7; 100]].concat()).unwrap();
    assert_eq!(read_npy(&q).unwrap().data, vec![1.0, 2.0, 3.0, 4.0]);
}

#[test]
fn cyberware_grid_is_checked_against_the_limit() {
    let mut b = b"Cyberware Digitizer Data\nNAME=t\nNLG=4\nLGINCR=12272\nNLT=3\nLTINCR=800\nRSHIFT=3\nLTMIN=0\nLTMAX=1\nLGMIN=0\nLGMAX=1\nDATA=\n".to_vec();
    b.extend([0u8, 8].repeat(12));
    let whole = CyberwareOptions { window: false };
    let e = read_cyberware_bytes_with(&b, &whole, &lim(|l| l.max_samples = 11)).unwrap_err();
    assert_eq!(e.to_string(), "header: NLT×NLG 3×4 has 12 samples, more than the limit of 11 (raise it with --max-samples)");
    assert!(read_cyberware_bytes_with(&b, &whole, &lim(|l| l.max_samples = 12)).is_ok());
    // The window is what is read, so it is what counts.
    assert!(read_cyberware_bytes_with(&b, &CyberwareOptions { window: true }, &lim(|l| l.max_samples = 4)).is_ok());
}

#[test]
fn mesh_counts_are_limited_in_every_format() {
    let few = |v: u64, f: u64| lim(|l| (l.max_vertices, l.max_faces) = (v, f));
    let off = b"OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 3\n";
    let e = read_mesh_bytes_with(off, MeshFormat::Off, &few(3, 9)).unwrap_err();
    assert_eq!(e.to_string(), "line 2: header declares 4 vertices, more than the limit of 3 (raise it with --max-vertices)");
    let e = read_mesh_bytes_with(off, MeshFormat::Off, &few(9, 1)).unwrap_err();
    assert!(e.to_string().contains("2 faces, more than the limit of 1"), "{e}");
    assert!(read_mesh_bytes_with(off, MeshFormat::Off, &few(4, 2)).is_ok());

    let obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n";
    let e = read_mesh_bytes_with(obj, MeshFormat::Obj, &few(3, 9)).unwrap_err();
    assert_eq!(e.to_string(), "line 4: OBJ has more than 3 vertices, the limit (raise it with --max-vertices)");
    let e = read_mesh_bytes_with(obj, MeshFormat::Obj, &few(9, 1)).unwrap_err();
    assert!(e.to_string().starts_with("line 6: OBJ has more than 1 faces"), "{e}");
    assert!(read_mesh_bytes_with(obj, MeshFormat::Obj, &few(4, 2)).is_ok());

    let ply = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n";
    let e = read_mesh_bytes_with(ply, MeshFormat::Ply, &few(9, 1)).unwrap_err();
    assert_eq!(e.to_string(), "header declares 2 faces, more than the limit of 1 (raise it with --max-faces)");

    let mut stl = vec![0u8; 80];
    stl.extend(2u32.to_le_bytes());
    stl.extend(vec![0u8; 100]);
    let e = read_mesh_bytes_with(&stl, MeshFormat::Stl, &few(9, 1)).unwrap_err();
    assert_eq!(e.to_string(), "binary STL header declares 2 faces, more than the limit of 1 (raise it with --max-faces)");
    let facet = "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n";
    let ascii = format!("solid x\n{facet}{facet}endsolid x\n");
    let e = read_mesh_bytes_with(ascii.as_bytes(), MeshFormat::Stl, &few(9, 1)).unwrap_err();
    assert_eq!(e.to_string(), "STL has more than 1 faces, the limit (raise it with --max-faces)");
    let e = read_mesh_bytes_with(ascii.as_bytes(), MeshFormat::Stl, &few(2, 9)).unwrap_err();
    assert!(e.to_string().starts_with("STL has more than 2 vertices"), "{e}");
}

#[test]
fn point_counts_are_limited() {
    let l = lim(|l| l.max_vertices = 2);
    let e = read_cloud_bytes_with(b"1 2 3\n4 5 6\n7 8 9\n", CloudFormat::Xyz, &l).unwrap_err();
    assert_eq!(e.to_string(), "line 3: point cloud has more than 2 vertices, the limit (raise it with --max-vertices)");
    let h = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n1 2 3\n4 5 6\n7 8 9\n";
    let e = read_cloud_bytes_with(h.as_bytes(), CloudFormat::Pcd, &l).unwrap_err();
    assert!(matches!(e, PointCloudError::Limit(_)), "{e:?}");
    assert!(read_cloud_bytes_with(h.as_bytes(), CloudFormat::Pcd, &lim(|l| l.max_vertices = 3)).is_ok());
    // A COUNT so large the record size overflows is an error, not a wrap-around.
    let big = h.replace("COUNT 1 1 1", "COUNT 1 1 4611686018427387904").replace("TYPE F F F", "TYPE F F U").replace("SIZE 4 4 4", "SIZE 4 4 8");
    let e = read_cloud_bytes_with(big.as_bytes(), CloudFormat::Pcd, &ReadLimits::default()).unwrap_err();
    assert!(e.to_string().contains("record size overflows"), "{e}");
}

#[test]
fn text_matrices_stop_at_the_sample_limit() {
    let l = lim(|l| l.max_samples = 5);
    let e = parse_text_bytes_with(b"1 2\n3 4\n5 6\n", &l).unwrap_err();
    assert_eq!(e.to_string(), "text matrix has more than 5 samples, the limit (raise it with --max-samples)");
    assert_eq!(parse_text_bytes_with(b"1 2 3\n4 5 6\n", &lim(|l| l.max_samples = 6)).unwrap().rows, 2);
}

#[test]
fn files_above_the_byte_limit_and_streams_that_never_end() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("huge.stl");
    std::fs::File::create(&p).unwrap().set_len(10 << 30).unwrap();
    let e = read_mesh(&p).unwrap_err();
    assert!(e.to_string().ends_with("huge.stl: file has 10737418240 bytes, more than the limit of 536870912 (raise it with --max-bytes)"), "{e}");
    let t = dir.path().join("huge.txt");
    std::fs::File::create(&t).unwrap().set_len(10 << 30).unwrap();
    assert!(matches!(read_text_matrix(&t).unwrap_err().inner(), MatrixError::Limit(LimitError { kind: LimitKind::Bytes, .. })));
    if std::path::Path::new("/dev/zero").exists() {
        let t0 = std::time::Instant::now();
        let e = read_mesh(std::path::Path::new("/dev/zero")).unwrap_err();
        assert_eq!(e.to_string(), "/dev/zero: format is not recognised from content or extension (expected STL, OBJ, PLY, OFF or 3MF)");
        let e = read_text_matrix(std::path::Path::new("/dev/zero")).unwrap_err();
        assert_eq!(e.to_string(), "/dev/zero line 1: byte 1 is the control character 0x00: binary data, not a text matrix");
        let e = read_meta(std::path::Path::new("/dev/zero")).unwrap_err();
        assert!(e.to_string().starts_with("/dev/zero line 1, column 1:"), "{e}");
        assert!(t0.elapsed().as_secs_f64() < 1.0);
    }
}

#[test]
fn a_byte_order_mark_is_skipped_in_every_text_format() {
    const BOM: &str = "\u{feff}";
    let obj = format!("{BOM}v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    let off = format!("{BOM}OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    let stl = format!("{BOM}solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n");
    let ply = format!("{BOM}ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    for (text, format) in [(&obj, MeshFormat::Obj), (&off, MeshFormat::Off), (&stl, MeshFormat::Stl), (&ply, MeshFormat::Ply)] {
        assert_eq!(MeshFormat::sniff(text.as_bytes()), Some(format), "{format:?}");
        let m = read_mesh_bytes(text.as_bytes(), format).unwrap_or_else(|e| panic!("{format:?}: {e}"));
        assert_eq!((m.positions.len(), m.faces.len()), (3, 1), "{format:?}");
    }
    let xyz = format!("{BOM}1 2 3\n4 5 6\n");
    assert_eq!(read_cloud_bytes_with(xyz.as_bytes(), CloudFormat::Xyz, &ReadLimits::default()).unwrap().points.len(), 2);
    let pcd = format!("{BOM}VERSION 0.7\nFIELDS x y z\nPOINTS 1\nDATA ascii\n1 2 3\n");
    assert_eq!(read_cloud_bytes_with(pcd.as_bytes(), CloudFormat::Pcd, &ReadLimits::default()).unwrap().points.len(), 1);
    let m = parse_text_bytes_with(format!("{BOM}# c\n1,2\n").as_bytes(), &ReadLimits::default()).unwrap();
    assert_eq!(m.data, vec![1.0, 2.0]);
    let dir = tempfile::tempdir().unwrap();
    let j = dir.path().join("s.json");
    std::fs::write(&j, format!("{BOM}{{\"z_step\": 0.5}}")).unwrap();
    assert_eq!(read_meta(&j).unwrap().z_step, Some(0.5));
    // A binary STL whose free-form header starts with the mark stays binary.
    let mut b = b"\xEF\xBB\xBFbinary".to_vec();
    b.resize(80, 0);
    b.extend(0u32.to_le_bytes());
    assert_eq!(MeshFormat::sniff(&b), Some(MeshFormat::Stl));
    assert_eq!(read_mesh_bytes(&b, MeshFormat::Stl).unwrap().faces.len(), 0);
}
