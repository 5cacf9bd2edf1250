//! Tests of the I/O layer; kept under src/io so they travel with the module.

mod errors;
mod fuzz;
mod limits;
mod matrix;
mod roundtrip;
mod threemf;

use crate::mesh::{FaceTag, PolyList, PolyMesh};

/// A mesh exercising awkward floats and mixed polygon sizes: a quad, a pentagon, a
/// 300-gon and triangles.
pub(super) fn poly_mesh(with_colors: bool) -> PolyMesh {
    let mut positions = vec![
        [0.0, 0.0, 0.0],
        [0.1 + 0.2, -0.0, 1e-7],
        [std::f64::consts::PI * 1000.0, 2.5, -3.75],
        [1.0 / 3.0, 2.0 / 3.0, 123456.789012345],
        [-1e-300, 1e300, 5.0],
    ];
    let base = positions.len() as u32;
    for k in 0..300 {
        let a = k as f64 * std::f64::consts::TAU / 300.0;
        positions.push([a.cos() * 17.3, a.sin() * 17.3, 0.5 + k as f64 * 1e-3]);
    }
    let mut faces = PolyList::new();
    faces.push(&[0, 1, 2, 3]);
    faces.push(&[0, 1, 2, 3, 4]);
    faces.push(&(base..base + 300).collect::<Vec<_>>());
    faces.push(&[4, 3, 2]);
    faces.push(&[base, base + 1, 0]);
    let n = positions.len();
    let colors = with_colors.then(|| (0..n).map(|i| [(i * 7 % 256) as u8, (i * 13 % 256) as u8, (255 - i % 256) as u8]).collect());
    let nf = faces.len();
    PolyMesh { positions, colors, faces, tags: vec![FaceTag::Sheet; nf] }
}

/// A triangle mesh (fan of the 300-gon plus a few triangles) for STL.
pub(super) fn tri_mesh() -> PolyMesh {
    let m = poly_mesh(false);
    let mut faces = PolyList::new();
    for f in m.faces.iter() {
        for k in 1..f.len() - 1 {
            faces.push(&[f[0], f[k], f[k + 1]]);
        }
    }
    let nf = faces.len();
    PolyMesh { positions: m.positions, colors: None, faces, tags: vec![FaceTag::Cap; nf] }
}

pub(super) fn assert_same_mesh(a: &PolyMesh, b: &PolyMesh) {
    assert_eq!(a.positions.len(), b.positions.len(), "vertex count");
    for (i, (p, q)) in a.positions.iter().zip(&b.positions).enumerate() {
        assert_eq!(p.map(f64::to_bits), q.map(f64::to_bits), "vertex {i}: {p:?} vs {q:?}");
    }
    assert_eq!(a.faces, b.faces);
    assert_eq!(a.colors, b.colors);
    assert_eq!(b.tags.len(), b.faces.len());
    assert!(b.tags.iter().all(|&t| t == FaceTag::Unknown));
}
