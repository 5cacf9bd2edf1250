//! 3MF: the package a reconstructed solid becomes, read back by hand (zip + line scan, not
//! the module's reader), by the module's reader, and the reader's refusals.

use crate::io::threemf::*;
use crate::io::*;
use crate::mesh::{FaceTag, PolyMesh};
use crate::pipeline::{reconstruct, ReconstructOptions};
use crate::topology::MeshKind;
use std::collections::HashMap;
use std::io::{Cursor, Read, Write};

/// The demo scan (a lobed vase with voids, spikes and RGB) reconstructed in `kind`: its
/// triangulated mesh and the report's triangle count and triangulated volume.
fn demo_solid(kind: MeshKind) -> (PolyMesh, usize, f64) {
    let opts = ReconstructOptions { kind, ..ReconstructOptions::default() };
    let rec = reconstruct(&crate::synth::demo_scan(), &opts).unwrap();
    let s = rec.summary();
    (rec.mesh.triangulated(), s.triangles, s.triangulated_volume)
}

fn package(parts: &[&PolyMesh], unit: Unit) -> Vec<u8> {
    let mut out = Vec::new();
    write_3mf_to(&mut out, parts, &ThreeMfOptions { unit }).unwrap();
    out
}

/// Every entry of a zip, decompressed, by name.
fn entries(bytes: &[u8]) -> HashMap<String, String> {
    let mut z = zip::ZipArchive::new(Cursor::new(bytes)).unwrap();
    (0..z.len())
        .map(|i| {
            let mut f = z.by_index(i).unwrap();
            assert_eq!(f.compression(), zip::CompressionMethod::Deflated, "{}", f.name());
            let mut s = String::new();
            f.read_to_string(&mut s).unwrap();
            (f.name().to_string(), s)
        })
        .collect()
}

fn attr<'a>(line: &'a str, key: &str) -> Option<&'a str> {
    let start = line.find(&format!(" {key}=\""))? + key.len() + 3;
    Some(&line[start..start + line[start..].find('"')?])
}

/// What the model part holds, scanned line by line: per object its vertices, triangles
/// (`v1 v2 v3`, `p1 p2 p3`), `pid` and colour group; the build's object ids; the unit.
/// One object as scanned: vertices, triangles with their corner properties, `pid`.
type ScannedObject = (Vec<[f64; 3]>, Vec<([u32; 3], Option<[u32; 3]>)>, Option<u32>);

#[derive(Default, Debug)]
struct Scanned {
    unit: String,
    objects: Vec<ScannedObject>,
    groups: HashMap<u32, Vec<String>>,
    items: Vec<u32>,
}

fn scan_model(text: &str) -> Scanned {
    let mut s = Scanned::default();
    let mut group = None;
    for line in text.lines().map(str::trim) {
        if line.starts_with("<model ") {
            s.unit = attr(line, "unit").unwrap().to_string();
        } else if line.starts_with("<m:colorgroup ") {
            group = attr(line, "id").map(|v| v.parse::<u32>().unwrap());
            s.groups.insert(group.unwrap(), Vec::new());
        } else if line.starts_with("<m:color ") {
            s.groups.get_mut(&group.unwrap()).unwrap().push(attr(line, "color").unwrap().to_string());
        } else if line.starts_with("<object ") {
            assert_eq!(attr(line, "type"), Some("model"));
            s.objects.push((Vec::new(), Vec::new(), attr(line, "pid").map(|v| v.parse().unwrap())));
        } else if line.starts_with("<vertex ") {
            let p = ["x", "y", "z"].map(|k| attr(line, k).unwrap().parse::<f64>().unwrap());
            s.objects.last_mut().unwrap().0.push(p);
        } else if line.starts_with("<triangle ") {
            let v = ["v1", "v2", "v3"].map(|k| attr(line, k).unwrap().parse::<u32>().unwrap());
            let p = attr(line, "p1").map(|_| ["p1", "p2", "p3"].map(|k| attr(line, k).unwrap().parse::<u32>().unwrap()));
            s.objects.last_mut().unwrap().1.push((v, p));
        } else if line.starts_with("<item ") {
            s.items.push(attr(line, "objectid").unwrap().parse().unwrap());
        }
    }
    s
}

fn volume(p: &[[f64; 3]], tris: impl Iterator<Item = [u32; 3]>) -> f64 {
    let mut v = 0.0;
    for t in tris {
        let [a, b, c] = t.map(|i| p[i as usize]);
        v += a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0]);
    }
    v / 6.0
}

#[test]
fn a_reconstructed_solid_becomes_a_3mf_package_with_its_volume_and_colours() {
    for kind in [MeshKind::Quad, MeshKind::Hex] {
        let (mesh, triangles, tri_volume) = demo_solid(kind);
        assert!(mesh.colors.is_some(), "the demo scan has RGB");
        let mut bytes = Vec::new();
        write_mesh_to(&mut bytes, &mesh, MeshFormat::ThreeMf, &WriteOptions::default()).unwrap();
        assert_eq!(MeshFormat::sniff(&bytes), Some(MeshFormat::ThreeMf));
        let e = entries(&bytes);
        let mut names: Vec<_> = e.keys().cloned().collect();
        names.sort();
        assert_eq!(names, ["3D/3dmodel.model", "[Content_Types].xml", "_rels/.rels"]);
        let types = &e["[Content_Types].xml"];
        assert!(types.contains("<Default Extension=\"model\" ContentType=\"application/vnd.ms-package.3dmanufacturing-3dmodel+xml\"/>"), "{types}");
        assert!(types.contains("<Default Extension=\"rels\" ContentType=\"application/vnd.openxmlformats-package.relationships+xml\"/>"), "{types}");
        let rels = &e["_rels/.rels"];
        assert!(rels.contains("Target=\"/3D/3dmodel.model\"") && rels.contains("Type=\"http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel\""), "{rels}");
        let model = &e["3D/3dmodel.model"];
        assert!(model.contains(&format!("xmlns=\"{CORE_NS}\"")) && model.contains(&format!("xmlns:m=\"{MATERIAL_NS}\"")));
        let s = scan_model(model);
        assert_eq!(s.unit, "millimeter");
        assert_eq!((s.objects.len(), s.items.clone()), (1, vec![1]));
        let (verts, tris, pid) = &s.objects[0];
        // Counts: the triangulated mesh's, and the report's triangles.
        assert_eq!(verts.len(), mesh.positions.len());
        assert_eq!(tris.len(), triangles);
        // Every coordinate reads back to the same double; every triangle is the triangulation's.
        for (k, (p, q)) in verts.iter().zip(&mesh.positions).enumerate() {
            assert_eq!(p.map(f64::to_bits), q.map(f64::to_bits), "vertex {k}");
        }
        for (k, ((v, _), f)) in tris.iter().zip(mesh.faces.iter()).enumerate() {
            assert_eq!(&v[..], f, "triangle {k}");
        }
        let got = volume(verts, tris.iter().map(|t| t.0));
        assert!(((got - tri_volume) / tri_volume).abs() <= 1e-9, "{kind:?}: volume {got} vs report {tri_volume}");
        // Colours: one group, each corner's property is its vertex's RGB.
        let group = &s.groups[&pid.expect("object pid")];
        let rgb = mesh.colors.as_ref().unwrap();
        for (v, p) in tris {
            let p = p.expect("triangle colours");
            for k in 0..3 {
                let c = rgb[v[k] as usize];
                assert_eq!(group[p[k] as usize], format!("#{:02X}{:02X}{:02X}", c[0], c[1], c[2]));
            }
        }
        let distinct: std::collections::HashSet<_> = rgb.iter().collect();
        assert_eq!(group.len(), distinct.len(), "colours are written once each");
    }
}

#[test]
fn the_3mf_triangles_are_the_stl_triangles() {
    let (mesh, _, _) = demo_solid(MeshKind::Hex);
    let mut stl = Vec::new();
    write_mesh_to(&mut stl, &mesh, MeshFormat::Stl, &WriteOptions::default()).unwrap();
    let stl = read_mesh_bytes(&stl, MeshFormat::Stl).unwrap();
    let three = read_mesh_bytes(&package(&[&mesh], Unit::Millimeter), MeshFormat::ThreeMf).unwrap();
    assert_eq!(stl.faces.len(), three.faces.len());
    for (k, (a, b)) in stl.faces.iter().zip(three.faces.iter()).enumerate() {
        let pa = [0, 1, 2].map(|c| stl.positions[a[c] as usize]);
        let pb = [0, 1, 2].map(|c| three.positions[b[c] as usize].map(|x| x as f32 as f64));
        assert_eq!(pa, pb, "triangle {k}");
    }
}

#[test]
fn the_reader_returns_what_the_writer_wrote() {
    let (mesh, _, _) = demo_solid(MeshKind::Quad);
    let bytes = package(&[&mesh], Unit::Inch);
    let m = read_3mf_bytes(&bytes, &ReadLimits::default()).unwrap();
    assert_eq!((m.unit, m.parts.len()), (Unit::Inch, 1));
    let r = &m.parts[0];
    assert_eq!(r.positions.iter().map(|p| p.map(f64::to_bits)).collect::<Vec<_>>(), mesh.positions.iter().map(|p| p.map(f64::to_bits)).collect::<Vec<_>>());
    assert_eq!(r.faces, mesh.faces);
    assert_eq!(r.colors, mesh.colors);
    assert!(r.tags.iter().all(|&t| t == FaceTag::Unknown) && r.tags.len() == r.faces.len());
    assert!(scan_model(&entries(&bytes)["3D/3dmodel.model"]).unit == "inch");
    // Through a file: sniffed from the content, whatever the name; written atomically.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("part.3mf");
    write_mesh(&p, &mesh, MeshFormat::ThreeMf, &WriteOptions::default()).unwrap();
    assert_eq!(read_mesh(&p).unwrap().faces, mesh.faces);
    let q = dir.path().join("misnamed.stl");
    std::fs::copy(&p, &q).unwrap();
    assert_eq!(read_mesh(&q).unwrap().faces.len(), mesh.faces.len());
    // The same meshes give the same bytes (the entries carry the zip epoch as their time).
    assert_eq!(std::fs::read(&p).unwrap(), package(&[&mesh], Unit::Millimeter));
}

#[test]
fn several_parts_become_several_objects_and_items() {
    let (a, _, va) = demo_solid(MeshKind::Quad);
    let (mut b, _, vb) = demo_solid(MeshKind::Hex);
    b.colors = None;
    for p in &mut b.positions {
        p[0] += 200.0;
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("parts.3mf");
    write_3mf_file(&path, &[&a, &b], &ThreeMfOptions::default()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let s = scan_model(&entries(&bytes)["3D/3dmodel.model"]);
    assert_eq!(s.items, [1, 2]);
    assert_eq!(s.objects.len(), 2);
    assert_eq!(s.groups.len(), 1, "only the coloured part has a colour group");
    assert!(s.objects[0].2.is_some() && s.objects[1].2.is_none());
    for ((verts, tris, _), want) in s.objects.iter().zip([va, vb]) {
        let got = volume(verts, tris.iter().map(|t| t.0));
        assert!(((got - want) / want).abs() <= 1e-9, "{got} vs {want}");
    }
    let m = read_3mf_bytes(&bytes, &ReadLimits::default()).unwrap();
    assert_eq!(m.parts.len(), 2);
    assert_eq!((m.parts[0].faces.clone(), m.parts[1].faces.clone()), (a.faces.clone(), b.faces.clone()));
    assert!(m.parts[0].colors.is_some() && m.parts[1].colors.is_none());
    let merged = m.merged();
    assert_eq!(merged.positions.len(), a.positions.len() + b.positions.len());
    assert_eq!(merged.faces.len(), a.faces.len() + b.faces.len());
    assert!(merged.colors.is_none(), "one part has no colour");
}

#[test]
fn units_are_named_as_3mf_names_them() {
    for (text, unit) in [("mm", Unit::Millimeter), ("MM", Unit::Millimeter), ("millimetre", Unit::Millimeter), ("um", Unit::Micron), ("µm", Unit::Micron), ("cm", Unit::Centimeter), ("in", Unit::Inch), ("inch", Unit::Inch), ("ft", Unit::Foot), ("feet", Unit::Foot), ("m", Unit::Meter), ("metre", Unit::Meter)] {
        assert_eq!(Unit::from_units(text), Ok(unit), "{text}");
    }
    for u in Unit::ALL {
        assert_eq!(Unit::from_units(u.symbol()), Ok(u));
        assert_eq!(Unit::from_attribute(u.name()), Some(u));
    }
    let e = Unit::from_units("px").unwrap_err();
    assert_eq!(e.units, "px");
    assert!(e.to_string().contains("\"px\"") && e.to_string().contains("um, mm, cm, in, ft or m"), "{e}");
    assert_eq!(Unit::default(), Unit::Millimeter);
}

/// A tetrahedron, the smallest model object 3MF allows (4 triangles).
fn tetra() -> PolyMesh {
    let mut m = PolyMesh { positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], ..Default::default() };
    for f in [[0u32, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]] {
        m.faces.push(&f);
    }
    m.tags = vec![FaceTag::Cap; 4];
    m
}

#[test]
fn coordinates_are_shortest_round_trip_decimals() {
    let mut m = tetra();
    let awkward = [0.1 + 0.2, -0.0, 1e-7, std::f64::consts::PI * 1000.0, 123456.789012345, 1e300, -1e-300, 5e-324, 1e16, 1e16 - 2.0, 1e-5, 9.99e-6];
    for (k, &x) in awkward.iter().enumerate() {
        m.positions.push([x, -x, k as f64]);
    }
    let model = entries(&package(&[&m], Unit::Millimeter))["3D/3dmodel.model"].clone();
    let s = scan_model(&model);
    for (p, q) in s.objects[0].0.iter().zip(&m.positions) {
        assert_eq!(p.map(f64::to_bits), q.map(f64::to_bits), "{p:?} vs {q:?}");
    }
    // ST_Number: [+-]digits[.digits][(e|E)[+-]digits]; no inf, NaN or 300-digit strings.
    for line in model.lines().filter(|l| l.trim_start().starts_with("<vertex ")) {
        for k in ["x", "y", "z"] {
            let v = attr(line, k).unwrap();
            let body = v.strip_prefix('-').unwrap_or(v);
            let (mantissa, exp) = body.split_once('e').unwrap_or((body, "0"));
            let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, "0"));
            let digits = |t: &str| !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit());
            assert!(digits(int) && digits(frac) && digits(exp.strip_prefix('-').unwrap_or(exp)), "{v}");
            assert!(v.len() <= 24, "{v}");
        }
    }
}

#[test]
fn the_writer_refuses_what_3mf_cannot_hold_and_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.3mf");
    let mut quad = tetra();
    quad.faces.push(&[0, 1, 2, 3]);
    let mut nan = tetra();
    nan.positions[1][2] = f64::NAN;
    let mut repeated = tetra();
    repeated.faces.push(&[0, 0, 1]);
    let mut small = tetra();
    small.faces = crate::mesh::PolyList::new();
    small.faces.push(&[0, 1, 2]);
    let mut out_of_range = tetra();
    out_of_range.faces.push(&[0, 1, 9]);
    for (mesh, needle) in [(&quad, "face 4 has 4 sides, but 3MF stores only triangles"), (&nan, "vertex 1"), (&repeated, "triangle 4 repeats a vertex"), (&small, "needs at least 4"), (&out_of_range, "uses vertex 9")] {
        let e = write_3mf_file(&path, &[mesh], &ThreeMfOptions::default()).unwrap_err();
        assert!(matches!(e.inner(), MeshIoError::InvalidMesh { .. }), "{e:?}");
        assert!(e.to_string().contains(needle), "{needle:?} not in {e}");
        assert!(!path.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "temporary left behind");
    }
    let e = write_3mf_file(&path, &[&tetra(), &quad], &ThreeMfOptions::default()).unwrap_err();
    assert!(e.to_string().contains("part 2: face 4"), "{e}");
    assert!(write_3mf_file(&path, &[], &ThreeMfOptions::default()).unwrap_err().to_string().contains("at least one part"));
    assert!(!path.exists());
}

/// A package with the given model text (and the usual relationships unless `rels` is given).
fn handmade(model: &str, rels: Option<&str>) -> Vec<u8> {
    let mut z = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let o = zip::write::SimpleFileOptions::default();
    z.start_file("_rels/.rels", o).unwrap();
    let default = format!("<?xml version=\"1.0\"?><Relationships xmlns=\"http://schemas.openxmlformats.org/package/2006/relationships\"><Relationship Target=\"/3D/3dmodel.model\" Id=\"r\" Type=\"{START_PART_REL}\"/></Relationships>");
    z.write_all(rels.unwrap_or(&default).as_bytes()).unwrap();
    z.start_file("3D/3DModel.model", o).unwrap();
    z.write_all(model.as_bytes()).unwrap();
    z.finish().unwrap().into_inner()
}

const TETRA_OBJECT: &str = r#"<object id="1" type="model" pid="5" pindex="0"><mesh><vertices>
<vertex x="0" y="0" z="0"/><vertex x="1" y="0" z="0"/><vertex x="0" y="1" z="0"/><vertex x="0" y="0" z="1"/>
</vertices><triangles>
<triangle v1="0" v2="2" v3="1"/><triangle v1="0" v2="1" v3="3" p1="1"/><triangle v1="1" v2="2" v3="3" p1="0" p2="0" p3="1"/><triangle v1="0" v2="3" v3="2"/>
</triangles></mesh></object>"#;

fn model_with(build: &str, extra: &str) -> String {
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<!-- a comment -->\n<model unit=\"centimeter\" xmlns=\"{CORE_NS}\" xmlns:mat=\"{MATERIAL_NS}\" xmlns:v=\"urn:vendor\" v:thing='x'>\n<metadata name=\"Title\">t &amp; <![CDATA[<not a tag>]]></metadata>\n<resources>\n<mat:colorgroup id=\"5\"><mat:color color=\"#FF0000\"/><mat:color color=\"#00ff00cc\"/></mat:colorgroup>\n{TETRA_OBJECT}\n{extra}</resources>\n<build>{build}</build>\n</model>\n"
    )
}

#[test]
fn the_reader_applies_transforms_components_and_properties() {
    // A plain item; a mirrored, shifted item (its triangles are reversed so the volume stays
    // positive); a component object scaled by 2 inside a shifted item.
    let extra = r#"<object id="2"><components><component objectid="1" transform="2 0 0 0 2 0 0 0 2 0 0 0"/></components></object>"#;
    let build = r#"<item objectid="1"/><item objectid="1" transform="-1 0 0 0 1 0 0 0 1 10 0 0"/><item objectid="2" transform="1 0 0 0 1 0 0 0 1 0 0 5"/>"#;
    let m = read_3mf_bytes(&handmade(&model_with(build, extra), None), &ReadLimits::default()).unwrap();
    assert_eq!(m.unit, Unit::Centimeter);
    assert_eq!(m.parts.len(), 3);
    let vol = |p: &PolyMesh| volume(&p.positions, p.faces.iter().map(|f| [f[0], f[1], f[2]]));
    assert_eq!(vol(&m.parts[0]), 1.0 / 6.0);
    assert_eq!(vol(&m.parts[1]), 1.0 / 6.0, "a mirroring transform keeps the volume positive");
    assert_eq!(m.parts[1].positions[1], [9.0, 0.0, 0.0]);
    assert_eq!(vol(&m.parts[2]), 8.0 / 6.0);
    assert_eq!(m.parts[2].positions[3], [0.0, 0.0, 7.0]);
    // Colours: the object's default is index 0 (red); triangle 1 sets p1 = 1 (green), which
    // p2 and p3 take too, so vertex 0 is red in triangle 0 and green in triangle 1: a
    // conflict, so the part has no colours. Made consistent, vertex 3 alone is green.
    assert!(m.parts[0].colors.is_none());
    let consistent = model_with(r#"<item objectid="1"/>"#, "").replace(r#" p1="1"/>"#, r#" p1="0" p2="0" p3="1"/>"#).replace(r#"v3="2"/>
</triangles>"#, r#"v3="2" p1="0" p2="1" p3="0"/>
</triangles>"#);
    let m = read_3mf_bytes(&handmade(&consistent, None), &ReadLimits::default()).unwrap();
    assert_eq!(m.parts[0].colors.as_deref(), Some(&[[255, 0, 0], [255, 0, 0], [255, 0, 0], [0, 255, 0]][..]));
}

#[test]
fn the_reader_refuses_malformed_packages_with_their_place() {
    let limits = ReadLimits::default();
    let err = |bytes: &[u8]| read_3mf_bytes(bytes, &limits).unwrap_err().to_string();
    let item = r#"<item objectid="1"/>"#;
    let cases: Vec<(Vec<u8>, &str)> = vec![
        (b"PK\x03\x04 not really a zip".to_vec(), "zip archive: is not a readable zip archive"),
        (handmade(&model_with(item, ""), Some("<Relationships/>")), "names no 3D model part"),
        (handmade(&model_with(item, ""), Some(&format!("<Relationships><Relationship Target=\"/3D/other.model\" Type=\"{START_PART_REL}\"/></Relationships>"))), "has no part 3D/other.model"),
        (handmade(&model_with("", ""), None), "has no <item>"),
        (handmade(&model_with(r#"<item objectid="7"/>"#, ""), None), "refers to object 7"),
        (handmade(&model_with(item, "").replace(r#"v3="3" p1="1""#, r#"v3="4" p1="1""#), None), "3D/3dmodel.model line 10: face index 4 is out of range (file has 4 vertices)"),
        (handmade(&model_with(item, "").replace(r#"x="1""#, r#"x="inf""#), None), "line 8: \"inf\" is not a number"),
        (handmade(&model_with(item, "").replace("<model ", "<!DOCTYPE model [<!ENTITY a \"b\">]>\n<model "), None), "unsupported DTD"),
        (handmade(&model_with(item, "").replace("<model ", "<model requiredextensions=\"v\" "), None), "unsupported required extension urn:vendor"),
        (handmade(&model_with(item, "").replace("centimeter", "furlong"), None), "unsupported unit \"furlong\""),
        (handmade(&model_with(item, "").replace(CORE_NS, "urn:other"), None), "expected <model> in the 3MF core namespace"),
        (handmade(&model_with(item, "")[..300], None), "is not closed (file is truncated)"),
        (handmade(&model_with(r#"<item objectid="2"/>"#, r#"<object id="2"><components><component objectid="2"/></components></object>"#), None), "nest deeper than 64"),
        (handmade(&model_with(r#"<item objectid="1" transform="1 0 0"/>"#, ""), None), "is not 12 numbers"),
    ];
    for (bytes, needle) in cases {
        let e = err(&bytes);
        assert!(e.contains(needle), "{needle:?} not in {e:?}");
    }
    // Through a file, the message names it.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("broken.3mf");
    std::fs::write(&p, handmade(&model_with(r#"<item objectid="7"/>"#, ""), None)).unwrap();
    let e = read_mesh(&p).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{} 3D/3dmodel.model line", p.display())), "{e}");
}

#[test]
fn a_zip_bomb_is_cut_off_at_the_byte_limit() {
    // 8 MiB of blanks inside the model part deflate to a few kilobytes.
    let mut model = model_with(r#"<item objectid="1"/>"#, "");
    model.insert_str(model.find("<resources>").unwrap(), &" ".repeat(8 << 20));
    let mut z = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let o = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    z.start_file("_rels/.rels", o).unwrap();
    z.write_all(format!("<Relationships><Relationship Target=\"/3D/3dmodel.model\" Type=\"{START_PART_REL}\"/></Relationships>").as_bytes()).unwrap();
    z.start_file("3D/3dmodel.model", o).unwrap();
    z.write_all(model.as_bytes()).unwrap();
    let bytes = z.finish().unwrap().into_inner();
    assert!(bytes.len() < 64 << 10, "{} bytes", bytes.len());
    let small = ReadLimits { max_bytes: 1 << 20, ..ReadLimits::default() };
    let e = read_3mf_bytes(&bytes, &small).unwrap_err();
    assert!(matches!(e, MeshIoError::Limit(LimitError { kind: LimitKind::Bytes, max: 1048576, .. })), "{e:?}");
    assert!(e.to_string().contains("3MF part 3D/3dmodel.model"), "{e}");
    // A declared size that lies (small) is still cut off by the count of what comes out.
    assert!(read_3mf_bytes(&bytes, &ReadLimits::default()).is_ok());
    // Vertex and face limits.
    let few = ReadLimits { max_vertices: 3, ..ReadLimits::default() };
    assert!(matches!(read_3mf_bytes(&bytes, &few), Err(MeshIoError::Limit(LimitError { kind: LimitKind::Vertices, .. }))));
    let few = ReadLimits { max_faces: 3, ..ReadLimits::default() };
    assert!(matches!(read_3mf_bytes(&bytes, &few), Err(MeshIoError::Limit(LimitError { kind: LimitKind::Faces, .. }))));
    // Components that multiply one object past the limit while the build is assembled.
    let mut fan = String::from(r#"<object id="2"><components>"#);
    fan.push_str(&r#"<component objectid="1"/>"#.repeat(10));
    fan.push_str("</components></object>");
    let b = handmade(&model_with(r#"<item objectid="2"/>"#, &fan), None);
    let few = ReadLimits { max_vertices: 39, ..ReadLimits::default() };
    let e = read_3mf_bytes(&b, &few).unwrap_err();
    assert!(e.to_string().contains("3MF build has more than 39 vertices"), "{e}");
    assert_eq!(read_3mf_bytes(&b, &ReadLimits::default()).unwrap().parts[0].faces.len(), 40);
}

#[test]
fn a_zip64_directory_declaring_absurd_entries_is_refused_before_reading() {
    // End records only: zip64 record (56 bytes), locator (20), end of directory (22).
    let mut b = vec![0u8; 16];
    let record = b.len() as u64;
    b.extend(0x0606_4b50u32.to_le_bytes());
    b.extend(44u64.to_le_bytes());
    b.extend([45, 0, 45, 0]);
    b.extend([0u8; 8]);
    b.extend(u64::MAX.to_le_bytes());
    b.extend(u64::MAX.to_le_bytes());
    b.extend(0u64.to_le_bytes());
    b.extend(0u64.to_le_bytes());
    b.extend(0x0706_4b50u32.to_le_bytes());
    b.extend(0u32.to_le_bytes());
    b.extend(record.to_le_bytes());
    b.extend(1u32.to_le_bytes());
    b.extend(0x0605_4b50u32.to_le_bytes());
    b.extend([0xFF; 16]);
    b.extend([0, 0]);
    let e = read_3mf_bytes(&b, &ReadLimits::default()).unwrap_err().to_string();
    assert!(e.contains("zip64 directory declares 18446744073709551615 entries"), "{e}");
}
