//! Interval solids: per-ray Booleans on one grid, their boundaries' validity and the volume
//! identities (docs/RESTORATION.md). The random-pairs test also writes every result it
//! judged to `target/interval-pairs/` (triangulated PLY, vertices unwelded, with
//! `manifest.json`), which `verify/check_intervals.py` hands to manifold3d and its own edge,
//! orientation and vertex checks.

use orgmesh::geometry::CylFrame;
use orgmesh::scan::Placement;
use orgmesh::solid::{IntervalSolid, SolidOptions};
use orgmesh::{analyze, Closure, GridSpec, MeshKind, PolyMesh, Sampling, Topology};

fn placement(rows: usize, cols: usize, closure: Closure, sampling: Sampling, step: f64) -> Placement {
    let grid = GridSpec::new(rows, cols, closure, sampling).unwrap();
    let theta_step_deg = if closure == Closure::FullTurn { 360.0 / cols as f64 } else { step };
    Placement { grid, theta_step_deg, theta0_deg: 17.0, z_step: 1.5, z0: -2.0 }
}

fn build(s: &IntervalSolid, topo: &Topology, frame: &CylFrame) -> PolyMesh {
    try_build(s, topo, frame).unwrap_or_else(|e| panic!("{e} on {:?} {s:?}", topo.kind()))
}

fn try_build(s: &IntervalSolid, topo: &Topology, frame: &CylFrame) -> Result<PolyMesh, orgmesh::solid::AssemblyError> {
    s.assemble(topo, frame, None, &SolidOptions::default())
}

/// Volume of the assembled boundary, 0 for the empty solid; panics unless it is a valid solid.
fn solid_volume(s: &IntervalSolid, topo: &Topology, frame: &CylFrame, what: &str) -> f64 {
    let m = build(s, topo, frame);
    if s.is_empty() {
        assert_eq!(m.faces.len(), 0, "{what}: an empty solid has no faces");
        return 0.0;
    }
    let r = analyze(&m);
    assert!(r.is_solid(), "{what}: {:?} boundary {} non-manifold {} misoriented {} pinched {} degenerate {} self-intersections {:?} volume {}", r.condition, r.boundary_edges, r.non_manifold_edges, r.misoriented_edges, r.pinched_vertices, r.degenerate_faces, r.self_intersections, r.volume);
    r.volume
}

/// Polygonal frustum volume of a full-turn surface of revolution on `n` columns.
fn revolution_volume(r: &[f64], n: usize, dz: f64) -> f64 {
    let area = |x: f64| 0.5 * n as f64 * x * x * (2.0 * std::f64::consts::PI / n as f64).sin();
    r.windows(2).map(|w| dz / 3.0 * (area(w[0]) + area(w[1]) + (area(w[0]) * area(w[1])).sqrt())).sum()
}

#[test]
fn fragment_of_nested_surfaces_of_revolution_is_the_exact_frusta_difference() {
    let (rows, cols) = (7, 36);
    let p = placement(rows, cols, Closure::FullTurn, Sampling::Sequential, 0.0);
    let frame = CylFrame::new(&p);
    let topo = Topology::new(p.grid, MeshKind::Quad).unwrap();
    let ra: Vec<f64> = (0..rows).map(|i| 10.0 + 0.3 * i as f64).collect();
    let rb: Vec<f64> = (0..rows).map(|i| 12.0 + 0.3 * (i as f64 - 3.0).powi(2)).collect();
    let grid_of = |r: &[f64]| -> Vec<f64> { (0..rows * cols).map(|k| r[k / cols]).collect() };
    let a = IntervalSolid::object(p.grid, &grid_of(&ra)).unwrap();
    let b = IntervalSolid::object(p.grid, &grid_of(&rb)).unwrap();
    let frag = b.difference(&a).unwrap();
    assert_eq!(frag.layers().len(), 1);
    let exact = revolution_volume(&rb, cols, p.z_step) - revolution_volume(&ra, cols, p.z_step);
    let m = build(&frag, &topo, &frame);
    let r = analyze(&m);
    assert!(r.is_solid());
    assert!((r.volume - exact).abs() <= 1e-9 * exact, "fragment {} vs frusta {exact}", r.volume);
    let t = analyze(&m.triangulated());
    assert!((t.volume - exact).abs() <= 1e-9 * exact, "triangulated {} vs frusta {exact}", t.volume);
    assert_eq!(r.components, 1);
    assert_eq!(r.genus, Some(1), "a full-turn band is a torus");
}

#[test]
fn scene_mode_is_the_cylinder_minus_the_object() {
    let p = placement(4, 8, Closure::FullTurn, Sampling::Sequential, 0.0);
    let r: Vec<f64> = (0..32).map(|k| 3.0 + (k % 5) as f64 * 0.25).collect();
    let s = IntervalSolid::scene(p.grid, &r, 6.0).unwrap();
    assert_eq!(s.layers().len(), 1);
    assert_eq!(s.layers()[0].lo(), &r[..]);
    assert!(s.layers()[0].hi().iter().all(|&h| h == 6.0));
}

#[test]
fn empty_results_are_values() {
    let p = placement(3, 6, Closure::FullTurn, Sampling::Sequential, 0.0);
    let a = IntervalSolid::object(p.grid, &[2.0; 18]).unwrap();
    let b = IntervalSolid::object(p.grid, &[3.0; 18]).unwrap();
    let d = a.difference(&b).unwrap();
    assert!(d.is_empty());
    let frame = CylFrame::new(&p);
    let topo = Topology::new(p.grid, MeshKind::Quad).unwrap();
    assert_eq!(build(&d, &topo, &frame).faces.len(), 0);
    let other = GridSpec::new(3, 7, Closure::FullTurn, Sampling::Sequential).unwrap();
    let c = IntervalSolid::object(other, &[2.0; 21]).unwrap();
    let e = a.union(&c).unwrap_err().to_string();
    assert!(e.contains("different grids") && e.contains("3×6") && e.contains("3×7"), "{e}");
}

#[test]
fn knife_edge_contact_along_a_row_splits_into_two_manifold_parts() {
    // The restored surface is tangent to the original along the whole of row 3.
    let (rows, cols) = (7, 24);
    let p = placement(rows, cols, Closure::FullTurn, Sampling::Sequential, 0.0);
    let frame = CylFrame::new(&p);
    for kind in [MeshKind::Quad, MeshKind::Tri, MeshKind::TriAlt] {
        let topo = Topology::new(p.grid, kind).unwrap();
        let a = IntervalSolid::object(p.grid, &vec![10.0; rows * cols]).unwrap();
        let rb: Vec<f64> = (0..rows * cols).map(|k| 10.0 + 0.4 * ((k / cols) as f64 - 3.0).powi(2)).collect();
        let b = IntervalSolid::object(p.grid, &rb).unwrap();
        let frag = a.union(&b).unwrap().difference(&a).unwrap();
        let m = build(&frag, &topo, &frame);
        let r = analyze(&m);
        assert!(r.is_solid(), "{kind:?}: {:?} non-manifold {} pinched {}", r.condition, r.non_manifold_edges, r.pinched_vertices);
        assert_eq!(r.components, 2, "{kind:?}: the parts below and above the tangent row");
        assert_eq!(r.degenerate_faces, 0);
        let va = solid_volume(&a, &topo, &frame, "a");
        let vb = solid_volume(&b, &topo, &frame, "b");
        assert!((r.volume - (vb - va)).abs() <= 1e-9 * vb, "{kind:?}: {} vs {}", r.volume, vb - va);
    }
}

#[test]
fn three_islands_are_three_components() {
    let (rows, cols) = (12, 36);
    let p = placement(rows, cols, Closure::FullTurn, Sampling::Sequential, 0.0);
    let frame = CylFrame::new(&p);
    let topo = Topology::new(p.grid, MeshKind::Quad).unwrap();
    let a = IntervalSolid::object(p.grid, &vec![20.0; rows * cols]).unwrap();
    let bump = |i: usize, j: usize, ci: usize, cj: usize| {
        let d2 = (i as f64 - ci as f64).powi(2) + (j as f64 - cj as f64).powi(2);
        (2.0 - d2).max(0.0)
    };
    let rb: Vec<f64> = (0..rows * cols).map(|k| 20.0 + bump(k / cols, k % cols, 3, 4) + bump(k / cols, k % cols, 8, 15) + bump(k / cols, k % cols, 5, 28)).collect();
    let b = IntervalSolid::object(p.grid, &rb).unwrap();
    let frag = b.difference(&a).unwrap();
    let r = analyze(&build(&frag, &topo, &frame));
    assert!(r.is_solid(), "{:?}", r.condition);
    assert_eq!(r.components, 3);
}

#[test]
fn regions_touching_at_one_vertex_are_separate_sheets() {
    // Thickness only at two diagonal neighbours: their wedges meet at the shared corners.
    let (rows, cols) = (6, 8);
    let p = placement(rows, cols, Closure::Sector, Sampling::Sequential, 10.0);
    let frame = CylFrame::new(&p);
    let topo = Topology::new(p.grid, MeshKind::Quad).unwrap();
    let mut hi = vec![5.0; rows * cols];
    hi[cols + 1] = 6.0;
    hi[3 * cols + 3] = 6.0;
    let s = IntervalSolid::band(p.grid, &vec![5.0; rows * cols], &hi).unwrap();
    let r = analyze(&build(&s, &topo, &frame));
    assert!(r.is_solid(), "{:?} non-manifold {} pinched {}", r.condition, r.non_manifold_edges, r.pinched_vertices);
    assert_eq!(r.components, 2);
}

#[test]
fn a_layer_pinched_along_one_edge_keeps_one_part() {
    // Zero thickness on the two ends of one edge only: the material goes round both ends,
    // so the top and bottom sheets touch along that edge and are split there.
    let (rows, cols) = (6, 8);
    let p = placement(rows, cols, Closure::Sector, Sampling::Sequential, 10.0);
    let frame = CylFrame::new(&p);
    let topo = Topology::new(p.grid, MeshKind::Quad).unwrap();
    let lo = vec![5.0; rows * cols];
    let mut hi = vec![6.0; rows * cols];
    hi[2 * cols + 3] = 5.0;
    hi[3 * cols + 3] = 5.0;
    let s = IntervalSolid::band(p.grid, &lo, &hi).unwrap();
    let r = analyze(&build(&s, &topo, &frame));
    assert!(r.is_solid(), "{:?} non-manifold {} pinched {}", r.condition, r.non_manifold_edges, r.pinched_vertices);
    assert_eq!(r.components, 1);
}

#[test]
fn shells_are_the_solid_minus_its_radial_erosion() {
    let (rows, cols) = (6, 20);
    let p = placement(rows, cols, Closure::FullTurn, Sampling::Sequential, 0.0);
    let frame = CylFrame::new(&p);
    let topo = Topology::new(p.grid, MeshKind::Quad).unwrap();
    // Radii from 0.5 to 6: a 2-thick shell reaches the axis on the thin rows.
    let r: Vec<f64> = (0..rows * cols).map(|k| 0.5 + 1.1 * (k / cols) as f64 + 0.2 * ((k % cols) as f64).sin()).collect();
    let a = IntervalSolid::object(p.grid, &r).unwrap();
    let sh = a.shell_outer(2.0).unwrap();
    let core: Vec<f64> = r.iter().map(|&x| x - 2.0).collect();
    let v_shell = solid_volume(&sh, &topo, &frame, "shell");
    let va = solid_volume(&a, &topo, &frame, "solid");
    let hollow = a.difference(&sh).unwrap();
    let v_core = solid_volume(&hollow, &topo, &frame, "core");
    assert!((v_shell + v_core - va).abs() <= 1e-9 * va, "{v_shell} + {v_core} vs {va}");
    assert!(core.iter().any(|&x| x <= 0.0) && core.iter().any(|&x| x > 0.0));
}

#[test]
fn an_object_minus_a_shell_reaching_the_axis_keeps_its_core_and_rind() {
    // A − B with B a shell inside A whose inner side reaches the axis on the low rows: the
    // result's lowest layer (the core) closes on the axis there, under the outer rind.
    let (rows, cols) = (6, 20);
    let p = placement(rows, cols, Closure::FullTurn, Sampling::Sequential, 0.0);
    let frame = CylFrame::new(&p);
    let topo = Topology::new(p.grid, MeshKind::Quad).unwrap();
    let rb: Vec<f64> = (0..rows * cols).map(|k| 1.0 + 0.9 * (k / cols) as f64 + 0.2 * ((k % cols) as f64).sin()).collect();
    let ra: Vec<f64> = rb.iter().map(|&x| x + 1.5).collect();
    let a = IntervalSolid::object(p.grid, &ra).unwrap();
    let b = IntervalSolid::object(p.grid, &rb).unwrap().shell_outer(2.0).unwrap();
    let d = a.difference(&b).unwrap();
    assert_eq!(d.layers().len(), 2);
    assert!(d.layers()[0].hi().iter().any(|&x| x == 0.0) && d.layers()[0].hi().iter().any(|&x| x > 0.0), "the core closes on the axis in places");
    let va = solid_volume(&a, &topo, &frame, "a");
    let vd = solid_volume(&d, &topo, &frame, "a − b");
    let vi = solid_volume(&a.intersection(&b).unwrap(), &topo, &frame, "a ∩ b");
    assert!((vd + vi - va).abs() <= 1e-9 * va, "{vd} + {vi} vs {va}");
    let m = build(&d, &topo, &frame);
    assert_eq!(analyze(&m).components, 2, "core and rind");
}

/// Deterministic generator (xorshift) so failures replay.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Radii that cross and touch often: a few levels, some smooth variation, rare spikes.
fn radii(rng: &mut Rng, n: usize) -> Vec<f64> {
    let style = rng.below(3);
    (0..n)
        .map(|k| {
            let base = 1.0 + rng.below(3) as f64 * 0.5;
            let v = match style {
                0 => base,
                1 => base + 0.3 * ((k as f64) * 0.7).sin(),
                _ => base + 0.2 * rng.unit(),
            };
            if rng.below(40) == 0 {
                v * 2.5
            } else {
                v
            }
        })
        .collect()
}

#[test]
fn random_pairs_give_valid_solids_and_exact_difference_identities() {
    let cases: usize = std::env::var("INTERVAL_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(1000);
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let kinds = [MeshKind::Quad, MeshKind::Tri, MeshKind::TriAlt, MeshKind::Rhombus, MeshKind::Hex, MeshKind::Trapezoid];
    let (mut done, mut multi_layer, mut components_max, mut union_defect_max, mut twist_defect_max) = (0, 0, 0, 0.0f64, 0.0f64);
    let (mut axis_contact, mut folded) = (0usize, 0usize);
    let dump = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).parent().expect("target/tmp has a parent").join("interval-pairs");
    let _ = std::fs::remove_dir_all(&dump);
    std::fs::create_dir_all(&dump).unwrap();
    let mut manifest = Vec::new();
    let mut tries = 0;
    while done < cases {
        tries += 1;
        assert!(tries < 20 * cases, "too many unusable grids");
        let closure = if rng.below(2) == 0 { Closure::FullTurn } else { Closure::Sector };
        let sampling = if rng.below(3) == 0 { Sampling::Interlaced } else { Sampling::Sequential };
        let rows = 2 + rng.below(5) as usize;
        let cols = 4 + rng.below(7) as usize;
        let kind = kinds[rng.below(kinds.len() as u64) as usize];
        let Ok(grid) = GridSpec::new(rows, cols, closure, sampling) else { continue };
        let Ok(topo) = Topology::new(grid, kind) else { continue };
        let step = if closure == Closure::FullTurn { 360.0 / cols as f64 } else { 5.0 + rng.below(20) as f64 };
        if kind.span_steps(sampling) * step >= 180.0 {
            continue;
        }
        let p = Placement { grid, theta_step_deg: step, theta0_deg: rng.below(360) as f64, z_step: 0.5 + rng.unit(), z0: rng.unit() - 0.5 };
        let frame = CylFrame::new(&p);
        let n = rows * cols;
        let make = |rng: &mut Rng| -> IntervalSolid {
            let r = radii(rng, n);
            match rng.below(3) {
                0 => IntervalSolid::object(grid, &r).unwrap(),
                1 => IntervalSolid::scene(grid, &r, 4.0 + rng.below(2) as f64).unwrap(),
                // Mostly shells thinner than the smallest radius; one in eight reaches the axis.
                _ => {
                    let t = if rng.below(8) == 0 { 0.3 + rng.unit() } else { 0.9 * rng.unit() };
                    IntervalSolid::object(grid, &r).unwrap().shell_outer(t).unwrap()
                }
            }
        };
        let a = make(&mut rng);
        let b = make(&mut rng);
        // Hexagons and trapezoids can fold on wild radii (the kernel refuses such scans):
        // only pairs whose inputs are valid solids count.
        let vol = |s: &IntervalSolid| {
            let m = try_build(s, &topo, &frame).ok()?;
            let r = analyze(&m);
            (r.is_solid() || s.is_empty()).then_some(if s.is_empty() { 0.0 } else { r.volume })
        };
        let (Some(va), Some(vb)) = (vol(&a), vol(&b)) else { continue };
        let what = format!("case {done}: {rows}×{cols} {closure:?} {sampling:?} {kind:?}");
        let d = a.difference(&b).unwrap();
        let i = a.intersection(&b).unwrap();
        let u = a.union(&b).unwrap();
        let dba = b.difference(&a).unwrap();
        // The same ray sets as a∩b, with the empty intervals on a's side: the placement under
        // which b−a and it add up to b exactly (docs/RESTORATION.md, "Volumes").
        let iba = b.intersection(&a).unwrap();
        multi_layer += usize::from(d.layers().len() > 1 || u.layers().len() > 1);
        let mut vols = Vec::new();
        for (name, s) in [("a−b", &d), ("a∩b", &i), ("a∪b", &u), ("b−a", &dba), ("b∩a", &iba)] {
            let m = match try_build(s, &topo, &frame) {
                Ok(m) => m,
                Err(orgmesh::solid::AssemblyError::AxisContact { .. }) => {
                    axis_contact += 1;
                    vols.push(f64::NAN);
                    continue;
                }
                Err(e) => panic!("{what}, {name}: {e} on {s:?}"),
            };
            if s.is_empty() {
                assert_eq!(m.faces.len(), 0);
                vols.push(0.0);
                continue;
            }
            let r = analyze(&m);
            if !r.is_solid() && matches!(kind, MeshKind::Hex | MeshKind::Trapezoid) && r.self_intersections.unwrap_or(0) > 0 && r.condition >= orgmesh::Condition::VertexManifold {
                // The kind's own folding (faces that skip samples), not the Boolean's.
                folded += 1;
                vols.push(f64::NAN);
                continue;
            }
            assert!(r.is_solid(), "{what}, {name}: {:?} boundary {} non-manifold {} misoriented {} pinched {} degenerate {} self-intersections {:?}\n{s:?}", r.condition, r.boundary_edges, r.non_manifold_edges, r.misoriented_edges, r.pinched_vertices, r.degenerate_faces, r.self_intersections);
            let _ = &s;
            components_max = components_max.max(r.components);
            vols.push(r.volume);
            let tri = m.triangulated();
            let t = analyze(&tri);
            let file = format!("pair{done:04}-{}.ply", ["a-b", "a^b", "avb", "b-a", "b^a"][vols.len() - 1]);
            let mut w = std::io::BufWriter::new(std::fs::File::create(dump.join(&file)).unwrap());
            orgmesh::io::write_mesh_to(&mut w, &tri, orgmesh::io::MeshFormat::Ply, &orgmesh::io::WriteOptions::default()).unwrap();
            manifest.push(serde_json::json!({ "file": file, "case": what, "op": name, "volume": t.volume, "components": r.components }));
        }
        let scale = va.max(vb);
        // An interlaced sector's end walls join rays half a step apart: they are ruled
        // (twisted) quads, and a quad split radially in two does not bound the same volume
        // as the whole one, so there the identities hold only to the twist (measured below).
        let twisted = closure == Closure::Sector && sampling == Sampling::Interlaced;
        if twisted {
            for (x, y, v) in [(0, 1, va), (3, 4, vb)] {
                if vols[x].is_finite() && vols[y].is_finite() {
                    twist_defect_max = twist_defect_max.max((vols[x] + vols[y] - v).abs() / scale);
                }
            }
        } else if vols[0].is_finite() && vols[1].is_finite() {
            assert!((vols[0] + vols[1] - va).abs() <= 1e-9 * scale, "{what}: vol(a−b) + vol(a∩b) = {} vs vol(a) {va}", vols[0] + vols[1]);
        }
        if !twisted && vols[3].is_finite() && vols[4].is_finite() {
            assert!((vols[3] + vols[4] - vb).abs() <= 1e-9 * scale, "{what}: vol(b−a) + vol(b∩a) = {} vs vol(b) {vb}\na = {a:?}\nb = {b:?}", vols[3] + vols[4]);
        }
        if vols[2].is_finite() && vols[1].is_finite() {
            union_defect_max = union_defect_max.max((vols[2] + vols[1] - va - vb).abs() / scale);
        }
        done += 1;
    }
    std::fs::write(dump.join("manifest.json"), serde_json::to_string(&manifest).unwrap()).unwrap();
    eprintln!("interval pairs: {done} valid pairs ({tries} drawn; results refused as closing on the axis: {axis_contact}, folded hexagon/trapezoid faces: {folded}), {multi_layer} with several layers, up to {components_max} components; union identity defect up to {union_defect_max:.3e} of the larger volume; difference identities on interlaced sectors off by up to {twist_defect_max:.3e}");
    // 8 of the 5,000 results at 1,000 pairs (21 before sheets got their ray points).
    assert!(axis_contact * 50 <= done, "axis contacts must stay rare: {axis_contact}");
    assert!(multi_layer > cases / 20, "the generator must produce multi-layer results");
    assert!(components_max >= 3, "the generator must produce results with several components");
}
