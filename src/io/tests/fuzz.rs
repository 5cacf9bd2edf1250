//! Readers must never panic: arbitrary bytes and mutated valid files give Ok or Err.

use super::{poly_mesh, tri_mesh};
use crate::io::npy::{read_npy_bytes, read_npy_rgb_bytes, write_npy_to};
use crate::io::text::parse_text_bytes;
use crate::io::*;
use proptest::prelude::*;

fn all_readers(b: &[u8]) {
    for f in [MeshFormat::Stl, MeshFormat::Obj, MeshFormat::Ply, MeshFormat::Off, MeshFormat::ThreeMf] {
        let _ = read_mesh_bytes(b, f);
    }
    let _ = MeshFormat::sniff(b);
    let _ = read_npy_bytes(b);
    let _ = read_npy_rgb_bytes(b);
    let _ = parse_text_bytes(b);
    for window in [false, true] {
        let _ = crate::io::cyberware::read_cyberware_bytes(b, &crate::io::cyberware::CyberwareOptions { window });
    }
    use crate::io::pointcloud::{bin_points, read_cloud_bytes, BinOptions, CloudFormat};
    for f in [CloudFormat::Ply, CloudFormat::Xyz, CloudFormat::Pcd] {
        if let Ok(c) = read_cloud_bytes(b, f) {
            let _ = bin_points(&c, &BinOptions { max_samples: 1 << 16, ..BinOptions::default() });
        }
    }
    use crate::io::depth::{read_depth_bytes, DepthOptions, ImageFormat};
    for f in [ImageFormat::Png, ImageFormat::Tiff] {
        let _ = read_depth_bytes(b, f, &DepthOptions::default());
    }
    let _ = crate::io::import::InputFormat::sniff(b);
}

fn valid_files() -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let small = {
        let mut m = poly_mesh(true);
        m.positions.truncate(5);
        m.colors.as_mut().unwrap().truncate(5);
        let mut f = crate::mesh::PolyList::new();
        f.push(&[0, 1, 2, 3]);
        f.push(&[0, 1, 2, 3, 4]);
        m.faces = f;
        m
    };
    for (format, enc) in [(MeshFormat::Obj, Encoding::Ascii), (MeshFormat::Off, Encoding::Ascii), (MeshFormat::Ply, Encoding::Ascii), (MeshFormat::Ply, Encoding::Binary)] {
        let mut b = Vec::new();
        write_mesh_to(&mut b, &small, format, &WriteOptions { encoding: enc, ..WriteOptions::default() }).unwrap();
        out.push(b);
    }
    let mut tri = tri_mesh();
    tri.positions.truncate(5);
    let mut f = crate::mesh::PolyList::new();
    f.push(&[0, 1, 2]);
    f.push(&[2, 3, 4]);
    tri.faces = f;
    for enc in [Encoding::Binary, Encoding::Ascii] {
        let mut b = Vec::new();
        write_mesh_to(&mut b, &tri, MeshFormat::Stl, &WriteOptions { encoding: enc, ..WriteOptions::default() }).unwrap();
        out.push(b);
    }
    // A 3MF tetrahedron with colours, stored (not deflated) so that mutations reach its XML.
    out.push(stored_3mf());
    let mut b = Vec::new();
    write_npy_to(&mut b, &Matrix { rows: 2, cols: 2, data: vec![1.0, 2.0, 3.0, 4.0] }).unwrap();
    out.push(b);
    out.push(b"# c\n1, 2, nan\n4 5 6\n".to_vec());
    // Scanner inputs: a 3×4 Cyberware file, an ascii PCD, a PTS file.
    let mut cyb = b"Cyberware Digitizer Data\nSPACE=CYLINDRICAL\nNLG=4\nLGINCR=12272\nNLT=3\nLTINCR=800\nRSHIFT=3\nLTMIN=1\nLTMAX=2\nLGMIN=0\nLGMAX=2\nDATA=\n".to_vec();
    for k in 0..12i16 {
        cyb.extend((100 + k).to_be_bytes());
    }
    out.push(cyb);
    out.push(b"VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n1 0 0 255\n0 1 1 65280\n-1 0 2 16711680\n".to_vec());
    out.push(b"3\n1 0 0 5 1 2 3\n0 1 1 5 4 5 6\n-1 0 2 5 7 8 9\n".to_vec());
    out
}

/// The writer's tetrahedron package with its entries re-stored uncompressed, so byte
/// mutations hit the XML and the zip structure rather than only the deflate stream.
fn stored_3mf() -> Vec<u8> {
    use std::io::{Read, Write};
    let mut m = crate::mesh::PolyMesh { positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], ..Default::default() };
    for f in [[0u32, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]] {
        m.faces.push(&f);
    }
    m.colors = Some(vec![[255, 0, 0], [0, 255, 0], [0, 0, 255], [9, 9, 9]]);
    let mut packed = Vec::new();
    write_mesh_to(&mut packed, &m, MeshFormat::ThreeMf, &WriteOptions::default()).unwrap();
    let mut src = zip::ZipArchive::new(std::io::Cursor::new(packed)).unwrap();
    let mut dst = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for i in 0..src.len() {
        let mut f = src.by_index(i).unwrap();
        let mut data = Vec::new();
        f.read_to_end(&mut data).unwrap();
        dst.start_file(f.name().to_string(), zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored)).unwrap();
        dst.write_all(&data).unwrap();
    }
    dst.finish().unwrap().into_inner()
}

#[derive(Debug, Clone)]
enum Mutation {
    Set(usize, u8),
    Insert(usize, u8),
    Remove(usize),
    Truncate(usize),
    Digit(usize, u8),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Set(i, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Insert(i, b)),
        any::<usize>().prop_map(Mutation::Remove),
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), b'0'..=b'9').prop_map(|(i, b)| Mutation::Digit(i, b)),
    ]
}

fn apply(b: &mut Vec<u8>, m: &Mutation) {
    if b.is_empty() {
        return;
    }
    match *m {
        Mutation::Set(i, v) => {
            let n = b.len();
            b[i % n] = v
        }
        Mutation::Insert(i, v) => b.insert(i % (b.len() + 1), v),
        Mutation::Remove(i) => {
            let n = b.len();
            b.remove(i % n);
        }
        Mutation::Truncate(i) => b.truncate(i % (b.len() + 1)),
        // Inserting digits next to digits turns counts into absurd counts.
        Mutation::Digit(i, v) => {
            let n = b.len();
            if let Some(p) = (0..n).map(|k| (i + k) % n).find(|&k| b[k].is_ascii_digit()) {
                b.insert(p, v);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(b in proptest::collection::vec(any::<u8>(), 0..512)) {
        all_readers(&b);
    }

    #[test]
    fn arbitrary_bytes_with_magic_never_panic(which in 0usize..10, tail in proptest::collection::vec(any::<u8>(), 0..256)) {
        let heads: [&[u8]; 10] = [b"PK\x03\x04\x14\x00\x00\x00\x00\x00", b"Cyberware Digitizer Data\nNLT=2\nNLG=4\nLTINCR=1\nLGINCR=1\nRSHIFT=0\nDATA=\n", b"VERSION 0.7\nFIELDS x y z\nPOINTS 2\nDATA binary\n", b"\x89PNG\r\n\x1a\n", b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n", b"OFF\n", b"solid x\n", b"\x93NUMPY\x01\x00", b"v 1 2 3\nf ", b"ply\nformat ascii 1.0\n"];
        let mut b = heads[which].to_vec();
        b.extend_from_slice(&tail);
        all_readers(&b);
    }

    #[test]
    fn mutated_valid_files_never_panic(which in 0usize..12, muts in proptest::collection::vec(mutation(), 1..6)) {
        let files = valid_files();
        let mut b = files[which % files.len()].clone();
        for m in &muts {
            apply(&mut b, m);
        }
        all_readers(&b);
    }
}
