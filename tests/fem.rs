//! FEM volume meshes and BEM boundary meshes: element counts, positive volumes (Jacobians at
//! every corner), totals equal to the solid's volume with bilinear sheet quads, boundary
//! groups, closed outward boundary meshes and the decimation's counts and area spread.
//! Every file is also written to `target/fem-out/` (or `ORGMESH_FEM_DIR`) with a sidecar
//! `FILE.fem.json` for `verify/check_fem.py` (meshio, gmsh, VTK, Abaqus' convention).

mod common;

use orgmesh::io::fem::{write_boundary, write_elements, FemFormat};
use orgmesh::io::scan_file::{read_scan, MetaPatch};
use orgmesh::mesh::FaceTag;
use orgmesh::solid::bem::{boundary_of, decimate, BoundaryMesh, DecimateOptions};
use orgmesh::solid::elements::{ElementMesh, SurfaceGroup};
use orgmesh::{reconstruct, Mode, ReconstructOptions, Reconstruction, Scan};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

const VOL_TOL: f64 = 1e-9;

fn fixture(name: &str) -> Scan {
    read_scan(Path::new(&format!("fixtures/{name}.npy")), None, &MetaPatch::default()).unwrap()
}

/// The cases: (name, scan, mode).
fn cases() -> Vec<(&'static str, Scan, Mode)> {
    let mut scene = fixture("revolution");
    scene.meta.cutoff = Some(20.0);
    vec![
        ("revolution-object", fixture("revolution"), Mode::Object),
        ("revolution-scene", scene, Mode::Scene),
        ("sector-object", fixture("ellipsoid-sector"), Mode::Object),
        ("sector-scene", fixture("relief-sector-voids"), Mode::Scene),
        ("interlaced-object", fixture("vase-interlaced"), Mode::Object),
    ]
}

fn det(u: [f64; 3], v: [f64; 3], w: [f64; 3]) -> f64 {
    u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) + u[2] * (v[0] * w[1] - v[1] * w[0])
}

/// Cone volume from the origin of triangle (a, b, c).
fn cone(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    det(a, b, c) / 6.0
}

/// The solid's volume with each sheet quad taken as its bilinear patch (whose cone volume is
/// the mean of its two diagonal splits) instead of its first-diagonal split, computed from
/// the boundary mesh alone.
fn bilinear_volume(rec: &Reconstruction) -> f64 {
    let m = &rec.mesh;
    let mut v = rec.report.volume;
    for (k, f) in m.faces.iter().enumerate() {
        if f.len() == 4 && m.tags[k] == FaceTag::Sheet {
            let p = |i: usize| m.positions[f[i] as usize];
            let first = cone(p(0), p(1), p(2)) + cone(p(0), p(2), p(3));
            let other = cone(p(0), p(1), p(3)) + cone(p(1), p(2), p(3));
            v += (other - first) / 2.0;
        }
    }
    v
}

fn group_counts(el: &ElementMesh) -> BTreeMap<String, usize> {
    el.surfaces.iter().map(|s| (s.group.name().to_string(), s.faces.len())).collect()
}

fn dump(name: &str, format: FemFormat, write: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>, sidecar: serde_json::Value) {
    let dir = match std::env::var_os("ORGMESH_FEM_DIR") {
        Some(d) => std::path::PathBuf::from(d),
        None => Path::new(env!("CARGO_TARGET_TMPDIR")).parent().expect("target/tmp has a parent").join("fem-out"),
    };
    let dir = dir.as_path();
    std::fs::create_dir_all(dir).unwrap();
    let ext = match format {
        FemFormat::Msh => "msh",
        FemFormat::Inp => "inp",
        FemFormat::Vtu => "vtu",
    };
    let path = dir.join(format!("{name}.{ext}"));
    let mut w = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    write(&mut w).unwrap();
    drop(w);
    std::fs::write(dir.join(format!("{name}.{ext}.fem.json")), serde_json::to_string_pretty(&sidecar).unwrap()).unwrap();
}

#[test]
fn volume_elements_are_positive_conforming_and_fill_the_solid() {
    for (name, scan, mode) in cases() {
        let rec = reconstruct(&scan, &ReconstructOptions { mode, ..Default::default() }).unwrap();
        let g = rec.placement.grid;
        let cells = g.cells();
        let want_volume = bilinear_volume(&rec);
        for layers in [1, 3] {
            let el = rec.elements_with(layers).unwrap();
            let (wedges, hexahedra) = el.counts();
            let want = if mode == Mode::Object { (cells, cells * (layers - 1)) } else { (0, cells * layers) };
            assert_eq!((wedges, hexahedra), want, "{name} K={layers}");
            let vols = el.volumes();
            let min = vols.iter().copied().fold(f64::INFINITY, f64::min);
            assert!(min > 0.0, "{name} K={layers}: min element volume {min}");
            assert!(el.min_corner_jacobian() > 0.0, "{name} K={layers}: corner Jacobian {}", el.min_corner_jacobian());
            let total: f64 = vols.iter().sum();
            assert!((total - want_volume).abs() <= VOL_TOL * want_volume, "{name} K={layers}: {total} vs {want_volume}");
            // Groups: the measured sheet and the other side once per cell, caps per column and
            // layer, walls per row and layer.
            let mut want_groups = BTreeMap::new();
            want_groups.insert("measured".to_string(), cells);
            if mode == Mode::Scene {
                want_groups.insert("cutoff".to_string(), cells);
            }
            want_groups.insert("bottom".to_string(), g.cell_cols() * layers);
            want_groups.insert("top".to_string(), g.cell_cols() * layers);
            if g.closure() == orgmesh::grid::Closure::Sector {
                want_groups.insert("wall_start".to_string(), g.cell_rows() * layers);
                want_groups.insert("wall_end".to_string(), g.cell_rows() * layers);
            }
            assert_eq!(group_counts(&el), want_groups, "{name} K={layers}");
            // The groups cover the boundary: every face no other element shares, once.
            let mut seen: HashMap<Vec<u32>, usize> = HashMap::new();
            for (kind, e) in el.iter() {
                for f in kind.faces() {
                    let mut key: Vec<u32> = f.iter().map(|&l| e[l]).collect();
                    key.sort_unstable();
                    key.dedup();
                    *seen.entry(key).or_insert(0) += 1;
                }
            }
            let exterior: usize = seen.values().filter(|&&c| c == 1).count();
            assert!(seen.values().all(|&c| c <= 2), "{name} K={layers}: a face shared by more than two elements");
            assert_eq!(exterior, want_groups.values().sum::<usize>(), "{name} K={layers}: boundary faces vs groups");
            for s in &el.surfaces {
                for &f in &s.faces {
                    let mut key = el.face_nodes(f);
                    key.sort_unstable();
                    key.dedup();
                    assert_eq!(seen.get(&key), Some(&1), "{name} K={layers}: {:?} face {f:?} is not on the boundary", s.group);
                }
            }
            let side = serde_json::json!({ "kind": "elements", "case": name, "layers": layers, "wedges": wedges, "hexahedra": hexahedra,
                "volume": want_volume, "polygon_volume": rec.report.volume, "min_element_volume": min, "groups": want_groups });
            for f in [FemFormat::Msh, FemFormat::Inp, FemFormat::Vtu] {
                dump(&format!("{name}-K{layers}"), f, |w| write_elements(w, f, &el, &mut |_| {}), side.clone());
            }
        }
    }
}

/// Every directed edge once and its reverse once; returns the edge count.
fn assert_closed(m: &BoundaryMesh, what: &str) {
    let mut edges = HashMap::new();
    for k in 0..m.len() {
        let f = m.face(k);
        for i in 0..f.len() {
            *edges.entry((f[i], f[(i + 1) % f.len()])).or_insert(0usize) += 1;
        }
    }
    for (&(a, b), &c) in &edges {
        assert_eq!(c, 1, "{what}: edge {a}->{b} used {c} times");
        assert_eq!(edges.get(&(b, a)), Some(&1), "{what}: edge {a}->{b} has no opposite");
    }
}

fn groups_of(m: &BoundaryMesh) -> BTreeMap<String, usize> {
    m.group_counts().into_iter().map(|(g, n)| (g.name().to_string(), n)).collect()
}

#[test]
fn boundary_meshes_are_closed_outward_and_grouped() {
    for (name, scan, mode) in cases() {
        let rec = reconstruct(&scan, &ReconstructOptions { mode, ..Default::default() }).unwrap();
        let other = rec.other_sheet();
        for (label, mesh) in [("tri", rec.mesh.triangulated()), ("quad", rec.mesh.clone())] {
            let m = boundary_of(&mesh, &rec.placement, other);
            assert_closed(&m, name);
            let v = m.volume();
            let want = if label == "tri" { rec.triangulated.volume } else { rec.report.volume };
            assert!((v - want).abs() <= VOL_TOL * want, "{name} {label}: {v} vs {want}");
            let groups = groups_of(&m);
            assert!(groups.contains_key("measured") && groups.contains_key("top") && groups.contains_key("bottom"), "{name}: {groups:?}");
            assert_eq!(groups.contains_key("cutoff"), mode == Mode::Scene, "{name}: {groups:?}");
            let side = serde_json::json!({ "kind": "boundary", "case": name, "faces": m.len(), "volume": v, "groups": groups });
            for f in [FemFormat::Msh, FemFormat::Vtu] {
                dump(&format!("{name}-bem-{label}"), f, |w| write_boundary(w, f, &m, &mut |_| {}), side.clone());
            }
        }
    }
}

#[test]
fn decimation_reaches_the_target_with_even_areas() {
    let mut report = Vec::new();
    for (name, scan, mode) in cases() {
        let rec = reconstruct(&scan, &ReconstructOptions { mode, ..Default::default() }).unwrap();
        let iv = rec.intervals();
        for (target, quads) in [(500, false), (2000, false), (1000, true)] {
            let d = decimate(&rec.placement, iv.outer, iv.inner, mode == Mode::Object, rec.other_sheet(), &DecimateOptions { target, quads }).unwrap();
            let m = &d.mesh;
            assert_closed(m, name);
            let v = m.volume();
            assert!(v > 0.0, "{name}: decimated volume {v}");
            let rel = (v - rec.report.volume).abs() / rec.report.volume;
            let off = (m.len() as f64 - target as f64).abs() / target as f64;
            report.push(format!("{name} target {target} {}: {} faces ({:+.1} %), grid {}x{}, measured area max/min {:.2}, CV {:.3}, volume {:+.2e} rel",
                if quads { "quads" } else { "tris" }, m.len(), 100.0 * (m.len() as f64 / target as f64 - 1.0), d.grid.0, d.grid.1, d.area_ratio, d.area_cv, (v - rec.report.volume) / rec.report.volume));
            assert!(off < 0.1, "{name}: {} faces for a target of {target}", m.len());
            // Rows and columns at equal area steps (measured CV 0.002–0.12, max/min ≤ 2.2).
            assert!(d.area_cv < 0.15 && d.area_ratio < 2.5, "{name}: area CV {} max/min {}", d.area_cv, d.area_ratio);
            assert!(rel < 0.05, "{name}: decimated volume off by {rel}");
            assert!(groups_of(m).contains_key("measured"));
            let side = serde_json::json!({ "kind": "boundary", "case": name, "faces": m.len(), "volume": v, "groups": groups_of(m) });
            if target == 2000 || quads {
                for f in [FemFormat::Msh, FemFormat::Vtu] {
                    dump(&format!("{name}-bem-dec{target}{}", if quads { "q" } else { "" }), f, |w| write_boundary(w, f, m, &mut |_| {}), side.clone());
                }
            }
        }
    }
    for line in &report {
        eprintln!("{line}");
    }
    assert!(decimate(&fixture_rec().placement, fixture_rec().intervals().outer, fixture_rec().intervals().inner, true, SurfaceGroup::Back, &DecimateOptions { target: 3, quads: false }).is_err());
}

fn fixture_rec() -> Reconstruction {
    reconstruct(&fixture("revolution"), &ReconstructOptions::default()).unwrap()
}

// ---- the command line ----

#[test]
fn reconstruct_writes_elements_and_boundary_meshes_by_extension() {
    use common::{tmpdir, Case};
    let d = tmpdir("fem-cli");
    let f = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/revolution.npy");
    Case::new("fem_elements_inp_layers", &d, &["reconstruct", f, "-o", "b.msh", "--elements", "e.inp", "--layers", "3", "--report", "r.json"], 0).leaves(&["b.msh", "e.inp", "r.json"]).check();
    let rep: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("r.json")).unwrap()).unwrap();
    assert_eq!((rep["elements"]["wedges"].as_u64(), rep["elements"]["hexahedra"].as_u64()), (Some(2048), Some(4096)));
    let inp = std::fs::read_to_string(d.join("e.inp")).unwrap();
    assert!(inp.contains("TYPE=C3D6") && inp.contains("TYPE=C3D8"));
    assert!(std::fs::read_to_string(d.join("b.msh")).unwrap().starts_with("$MeshFormat\n4.1 0 8\n"));
    Case::new("fem_bem_decimated_vtu", &d, &["reconstruct", f, "-o", "b.vtu", "--bem-elements", "500", "--report", "rb.json"], 0).leaves(&["b.vtu"]).check();
    let rep: serde_json::Value = serde_json::from_slice(&std::fs::read(d.join("rb.json")).unwrap()).unwrap();
    let faces = rep["boundary_mesh"]["faces"].as_u64().unwrap();
    assert!((450..=550).contains(&faces), "{faces}");
    Case::new("fem_zero_layers", &d, &["reconstruct", f, "-o", "x.stl", "--elements", "x.msh", "--layers", "0"], 1).says(&["--layers must be at least 1"]).leaves_none(&["x.stl", "x.msh"]).check();
    Case::new("fem_bem_elements_without_boundary_output", &d, &["reconstruct", f, "-o", "x.stl", "--bem-elements", "500"], 1).says(&["--bem-elements decimates a boundary mesh"]).leaves_none(&["x.stl"]).check();
    Case::new("fem_elements_unknown_format", &d, &["reconstruct", f, "-o", "x.stl", "--elements", "x.unv"], 1).says(&["element meshes are written as .vtu, .msh or .inp"]).leaves_none(&["x.stl", "x.unv"]).check();
}
