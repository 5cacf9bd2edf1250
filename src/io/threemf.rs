//! 3MF, the slicers' format: an OPC zip package holding `[Content_Types].xml`, `_rels/.rels`
//! and the model part `3D/3dmodel.model`, whose `<model>` lists one `<object type="model">`
//! mesh per part and a `<build>` with one `<item>` per object (3MF Core Specification 1.2).
//!
//! Owns the writer (one part or several, e.g. the connected parts of a fragmented solid, as
//! separate objects of one file), the model's length [`Unit`] and a reader for `check` and
//! `scan`. 3MF holds triangles only: callers triangulate with [`PolyMesh::triangulated`], as
//! for STL, so the two files hold the same triangles. Coordinates are decimal text in Rust's
//! shortest round-trip f64 form, so the file holds the doubles exactly (the float32 rounding
//! that STL's guard checks does not happen in the file; a reader that keeps float32, as lib3mf
//! and most slicers do, rounds on reading). Per-vertex RGB goes into a colour group of the 3MF
//! Materials and Properties Extension (`<m:colorgroup>`, triangles' `p1 p2 p3`), which
//! consumers without colour support ignore. The package is the same bytes for the same
//! meshes: the zip entries carry the zip epoch (1980-01-01) as their time.
//!
//! Reading takes the part the package's StartPart relationship names, applies build item and
//! component transforms, and returns the build's objects as one mesh. The decompressed model
//! part is read through [`ReadLimits::max_bytes`], so a zip bomb is cut off there; vertex and
//! face counts are checked as they grow, and zip64 entry counts beyond [`MAX_ZIP_ENTRIES`] are
//! refused before the zip reader reserves memory for them.

use super::limits::{LimitError, LimitKind, ReadLimits};
use super::{validate_mesh, MeshIoError, Place};
use crate::mesh::{FaceTag, PolyMesh};
use std::collections::HashMap;
use std::fmt;
use std::io::{BufWriter, Cursor, Read, Seek, Write};
use std::path::Path;

/// XML namespace of the 3MF core specification (model, objects, build).
pub const CORE_NS: &str = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02";
/// XML namespace of the 3MF Materials and Properties Extension (colour groups).
pub const MATERIAL_NS: &str = "http://schemas.microsoft.com/3dmanufacturing/material/2015/02";
/// The part name of the model (core specification 2.2's recommended `/3D/3dmodel.model`).
pub const MODEL_PART: &str = "3D/3dmodel.model";
/// Content type of the model part (core specification, Appendix C.1).
pub const MODEL_CONTENT_TYPE: &str = "application/vnd.ms-package.3dmanufacturing-3dmodel+xml";
/// Content type of OPC relationship parts.
pub const RELS_CONTENT_TYPE: &str = "application/vnd.openxmlformats-package.relationships+xml";
/// Relationship type of the package's StartPart: the model part (core specification, C.2).
pub const START_PART_REL: &str = "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel";

/// The most zip entries the reader accepts a zip64 directory to declare: 65535, the most a
/// plain zip directory can count. A 3MF package has a handful of parts; a larger declared
/// count is a hostile header, refused before the zip reader reserves room for every entry.
pub const MAX_ZIP_ENTRIES: u64 = 65_535;

/// Deepest nesting of `<components>` the reader follows: real files nest one or two levels,
/// and a cycle (which the specification forbids) would otherwise recurse without end.
const MAX_COMPONENT_DEPTH: usize = 64;

/// A 3MF model unit (core specification `ST_Unit`): what one coordinate unit is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Unit {
    Micron,
    /// The 3MF default and orgmesh's default scan unit (`mm`).
    #[default]
    Millimeter,
    Centimeter,
    Inch,
    Foot,
    Meter,
}

impl Unit {
    /// Every unit, smallest first.
    pub const ALL: [Unit; 6] = [Unit::Micron, Unit::Millimeter, Unit::Centimeter, Unit::Inch, Unit::Foot, Unit::Meter];

    /// The `unit` attribute value, as the specification spells it (`millimeter`, …).
    pub fn name(self) -> &'static str {
        match self {
            Unit::Micron => "micron",
            Unit::Millimeter => "millimeter",
            Unit::Centimeter => "centimeter",
            Unit::Inch => "inch",
            Unit::Foot => "foot",
            Unit::Meter => "meter",
        }
    }

    /// The unit as orgmesh scans name it (`Scan` metadata `units`, default `mm`).
    pub fn symbol(self) -> &'static str {
        match self {
            Unit::Micron => "um",
            Unit::Millimeter => "mm",
            Unit::Centimeter => "cm",
            Unit::Inch => "in",
            Unit::Foot => "ft",
            Unit::Meter => "m",
        }
    }

    /// The unit a scan's `units` text names: the symbol (`um`/`µm`, `mm`, `cm`, `in`, `ft`,
    /// `m`), the 3MF name, or the British or plural spelling, in any case.
    pub fn from_units(units: &str) -> Result<Unit, UnitError> {
        let u = units.trim().to_lowercase();
        let unit = match u.as_str() {
            "um" | "µm" | "μm" | "micron" | "microns" | "micrometer" | "micrometre" | "micrometers" | "micrometres" => Unit::Micron,
            "mm" | "millimeter" | "millimetre" | "millimeters" | "millimetres" => Unit::Millimeter,
            "cm" | "centimeter" | "centimetre" | "centimeters" | "centimetres" => Unit::Centimeter,
            "in" | "inch" | "inches" => Unit::Inch,
            "ft" | "foot" | "feet" => Unit::Foot,
            "m" | "meter" | "metre" | "meters" | "metres" => Unit::Meter,
            _ => return Err(UnitError { units: units.to_string() }),
        };
        Ok(unit)
    }

    /// The unit of a 3MF `unit` attribute value (exact specification spelling).
    pub fn from_attribute(value: &str) -> Option<Unit> {
        Unit::ALL.into_iter().find(|u| u.name() == value)
    }
}

impl fmt::Display for Unit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A scan's `units` that no 3MF unit matches (a user-input error: the model would be read at
/// a wrong scale, so nothing is written).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("units {units:?} have no 3MF unit (3MF knows micron, millimeter, centimeter, inch, foot and meter: give the scan's units as um, mm, cm, in, ft or m)")]
pub struct UnitError {
    /// The units as given.
    pub units: String,
}

/// Options of the 3MF writer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ThreeMfOptions {
    /// The model's `unit` attribute. Coordinates are written as they are, never converted,
    /// so this must be the unit they are in. Default [`Unit::Millimeter`]: the 3MF default
    /// and the default of scans.
    pub unit: Unit,
}

/// Writes `parts` as one 3MF package into a seekable stream (a file): each part becomes one
/// `<object type="model">` and one build `<item>`, in order (object ids 1, 2, …). Every face
/// must be a triangle with three distinct corners, every coordinate finite, and every part
/// at least 4 triangles (3MF's minimum for a model object); this is checked before anything
/// is written. Parts are not checked to be solids: that is the caller's (the reconstruction's
/// report, `orgmesh check`).
pub fn write_3mf<W: Write + Seek>(w: &mut W, parts: &[&PolyMesh], opts: &ThreeMfOptions) -> Result<(), MeshIoError> {
    for (k, part) in parts.iter().enumerate() {
        check_part(part).map_err(|reason| MeshIoError::InvalidMesh { reason: if parts.len() > 1 { format!("part {}: {reason}", k + 1) } else { reason } })?;
    }
    if parts.is_empty() {
        return Err(MeshIoError::InvalidMesh { reason: "a 3MF model needs at least one part".into() });
    }
    let mut zip = zip::ZipWriter::new(w);
    // Deflate at flate2's default level 6: fran_cut's 28 MB model part becomes a 5.1 MB
    // package in about a second (level 1 would be 18 % larger).
    let deflated = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    zip.start_file("[Content_Types].xml", deflated).map_err(zip_write_error)?;
    write!(
        zip,
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Types xmlns=\"http://schemas.openxmlformats.org/package/2006/content-types\">\n <Default Extension=\"rels\" ContentType=\"{RELS_CONTENT_TYPE}\"/>\n <Default Extension=\"model\" ContentType=\"{MODEL_CONTENT_TYPE}\"/>\n</Types>\n"
    )?;
    zip.start_file("_rels/.rels", deflated).map_err(zip_write_error)?;
    write!(
        zip,
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Relationships xmlns=\"http://schemas.openxmlformats.org/package/2006/relationships\">\n <Relationship Target=\"/{MODEL_PART}\" Id=\"rel0\" Type=\"{START_PART_REL}\"/>\n</Relationships>\n"
    )?;
    // ZIP64 only when the model part could pass 4 GiB (core specification 1.1: plain zip when
    // the data fits). No element line is longer than 128 bytes.
    let elements: usize = parts.iter().map(|p| p.positions.len() * 2 + p.faces.len()).sum();
    let large = (elements as u64).saturating_mul(128).saturating_add(1 << 16) > u32::MAX as u64;
    zip.start_file(MODEL_PART, deflated.large_file(large)).map_err(zip_write_error)?;
    {
        let mut bw = BufWriter::with_capacity(1 << 16, &mut zip);
        write_model(&mut bw, parts, opts)?;
        bw.flush()?;
    }
    zip.finish().map_err(zip_write_error)?;
    Ok(())
}

/// [`write_3mf`] into any stream (a pipe, the staged file of an atomic write): the package is
/// assembled in memory (it is compressed, about a fifth of the model's text) and then written.
pub fn write_3mf_to(w: &mut dyn Write, parts: &[&PolyMesh], opts: &ThreeMfOptions) -> Result<(), MeshIoError> {
    let mut buf = Cursor::new(Vec::new());
    write_3mf(&mut buf, parts, opts)?;
    w.write_all(buf.get_ref())?;
    Ok(())
}

/// [`write_3mf`] into `path` atomically: on error no file at `path` is created or changed.
pub fn write_3mf_file(path: &Path, parts: &[&PolyMesh], opts: &ThreeMfOptions) -> Result<(), MeshIoError> {
    super::atomic::write_atomic(path, |w| write_3mf_to(w, parts, opts)).map_err(|e| e.in_file(path, "write"))
}

fn zip_write_error(e: zip::result::ZipError) -> MeshIoError {
    match e {
        zip::result::ZipError::Io(e) => MeshIoError::Write(e),
        e => MeshIoError::Write(std::io::Error::other(e)),
    }
}

/// Why a part cannot be a 3MF model object, if it cannot.
fn check_part(mesh: &PolyMesh) -> Result<(), String> {
    validate_mesh(mesh).map_err(|e| match e {
        MeshIoError::InvalidMesh { reason } => reason,
        e => e.to_string(),
    })?;
    // The specification's integer bound: arrays hold fewer than 2^31 entries.
    const MAX: usize = 1 << 31;
    if mesh.positions.len() >= MAX || mesh.faces.len() >= MAX {
        return Err(format!("{} vertices and {} triangles: 3MF holds fewer than 2^31 of each", mesh.positions.len(), mesh.faces.len()));
    }
    if mesh.faces.len() < 4 {
        return Err(format!("it has {} triangles; a 3MF model object needs at least 4", mesh.faces.len()));
    }
    for (k, f) in mesh.faces.iter().enumerate() {
        if f.len() != 3 {
            return Err(format!("face {k} has {} sides, but 3MF stores only triangles (triangulate first)", f.len()));
        }
        if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
            return Err(format!("triangle {k} repeats a vertex ({} {} {}); 3MF needs three distinct corners", f[0], f[1], f[2]));
        }
    }
    if let Some((k, p)) = mesh.positions.iter().enumerate().find(|(_, p)| p.iter().any(|x| !x.is_finite())) {
        return Err(format!("vertex {k} is at {p:?}; 3MF coordinates must be finite numbers"));
    }
    Ok(())
}

/// A coordinate as an `ST_Number`: the shortest decimal that parses back to the same double,
/// positional for ordinary magnitudes and in exponent form outside `1e-5 ..< 1e16` (where
/// positional text would run to hundreds of digits); both forms match the schema's pattern.
struct Number(f64);

impl fmt::Display for Number {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || (1e-5..1e16).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

/// The model part's XML.
fn write_model(w: &mut dyn Write, parts: &[&PolyMesh], opts: &ThreeMfOptions) -> Result<(), MeshIoError> {
    let colored = parts.iter().any(|p| p.colors.is_some());
    write!(w, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<model unit=\"{}\" xml:lang=\"en-US\" xmlns=\"{CORE_NS}\"", opts.unit)?;
    if colored {
        write!(w, " xmlns:m=\"{MATERIAL_NS}\"")?;
    }
    writeln!(w, ">\n <metadata name=\"Application\">orgmesh {}</metadata>\n <resources>", env!("CARGO_PKG_VERSION"))?;
    // Object k has id k + 1; its colour group (written first: resources are defined before
    // they are referenced) id n + k + 1. Colours are deduplicated; each vertex refers to its
    // colour by index.
    let n = parts.len();
    let mut color_index: Vec<Option<Vec<u32>>> = Vec::with_capacity(n);
    for (k, part) in parts.iter().enumerate() {
        let Some(colors) = &part.colors else {
            color_index.push(None);
            continue;
        };
        writeln!(w, "  <m:colorgroup id=\"{}\">", n + k + 1)?;
        let mut seen: HashMap<[u8; 3], u32> = HashMap::new();
        let mut index = Vec::with_capacity(colors.len());
        for c in colors {
            let next = seen.len() as u32;
            let i = *seen.entry(*c).or_insert_with(|| next);
            if i == next {
                writeln!(w, "   <m:color color=\"#{:02X}{:02X}{:02X}\"/>", c[0], c[1], c[2])?;
            }
            index.push(i);
        }
        writeln!(w, "  </m:colorgroup>")?;
        color_index.push(Some(index));
    }
    for (k, part) in parts.iter().enumerate() {
        write!(w, "  <object id=\"{}\" type=\"model\"", k + 1)?;
        if let Some(index) = &color_index[k] {
            // Objects with triangle properties must name a default (core specification 4).
            write!(w, " pid=\"{}\" pindex=\"{}\"", n + k + 1, index.first().copied().unwrap_or(0))?;
        }
        writeln!(w, ">\n   <mesh>\n    <vertices>")?;
        for p in &part.positions {
            writeln!(w, "     <vertex x=\"{}\" y=\"{}\" z=\"{}\"/>", Number(p[0]), Number(p[1]), Number(p[2]))?;
        }
        writeln!(w, "    </vertices>\n    <triangles>")?;
        for f in part.faces.iter() {
            match &color_index[k] {
                Some(c) => writeln!(
                    w,
                    "     <triangle v1=\"{}\" v2=\"{}\" v3=\"{}\" p1=\"{}\" p2=\"{}\" p3=\"{}\"/>",
                    f[0], f[1], f[2], c[f[0] as usize], c[f[1] as usize], c[f[2] as usize]
                )?,
                None => writeln!(w, "     <triangle v1=\"{}\" v2=\"{}\" v3=\"{}\"/>", f[0], f[1], f[2])?,
            }
        }
        writeln!(w, "    </triangles>\n   </mesh>\n  </object>")?;
    }
    writeln!(w, " </resources>\n <build>")?;
    for k in 0..n {
        writeln!(w, "  <item objectid=\"{}\"/>", k + 1)?;
    }
    writeln!(w, " </build>\n</model>")?;
    Ok(())
}

// ------------------------------------------------------------------------------ reading

/// What a 3MF package holds, as read.
#[derive(Clone, Debug)]
pub struct ThreeMfModel {
    /// The model's unit (`millimeter` when the attribute is absent).
    pub unit: Unit,
    /// One mesh per build item, in build order, with the item's and its components'
    /// transforms applied. Colours when every used vertex has exactly one colour.
    pub parts: Vec<PolyMesh>,
}

impl ThreeMfModel {
    /// All parts as one mesh (vertices and triangles concatenated in build order).
    pub fn merged(self) -> PolyMesh {
        if self.parts.len() == 1 {
            return self.parts.into_iter().next().unwrap_or_default();
        }
        let mut out = PolyMesh::default();
        let colored = self.parts.iter().all(|p| p.colors.is_some());
        let mut colors = Vec::new();
        for p in self.parts {
            let base = out.positions.len() as u32;
            out.positions.extend_from_slice(&p.positions);
            if let (true, Some(c)) = (colored, &p.colors) {
                colors.extend_from_slice(c);
            }
            for f in p.faces.iter() {
                out.faces.push(&[f[0] + base, f[1] + base, f[2] + base]);
            }
        }
        out.tags = vec![FaceTag::Unknown; out.faces.len()];
        out.colors = colored.then_some(colors);
        out
    }
}

/// Reads a 3MF package from memory as one mesh (see [`read_3mf_bytes`]).
pub fn read_3mf_mesh(bytes: &[u8], limits: &ReadLimits) -> Result<PolyMesh, MeshIoError> {
    Ok(read_3mf_bytes(bytes, limits)?.merged())
}

/// Reads a 3MF package from memory: the model part the StartPart relationship of
/// `_rels/.rels` names, its objects' meshes, colour groups and base materials (as colours),
/// components, and the build. Required extensions other than materials are refused (the
/// specification forbids processing a document whose required extensions are unknown), as
/// are DTDs. Errors name the part and line.
pub fn read_3mf_bytes(bytes: &[u8], limits: &ReadLimits) -> Result<ThreeMfModel, MeshIoError> {
    if bytes.is_empty() {
        return Err(MeshIoError::Empty);
    }
    check_zip64_entries(bytes)?;
    let archive = |message: String| MeshIoError::Syntax { at: Place::Archive, message };
    let mut zip = zip::ZipArchive::new(Cursor::new(bytes)).map_err(|e| archive(format!("is not a readable zip archive ({e})")))?;
    let rels = read_part(&mut zip, "_rels/.rels", limits)?.ok_or_else(|| archive("has no _rels/.rels part, so it is not a 3MF (OPC) package".into()))?;
    let target = start_part(&rels)?;
    let model = read_part(&mut zip, &target, limits)?.ok_or_else(|| archive(format!("has no part {target}, which _rels/.rels names as the 3D model")))?;
    parse_model(&model, &target, limits)
}

/// Refuses a zip64 end-of-directory record that declares more than [`MAX_ZIP_ENTRIES`]
/// entries, for every end-of-directory record in the file's tail (the zip reader tries each).
fn check_zip64_entries(b: &[u8]) -> Result<(), MeshIoError> {
    let u32_at = |o: usize| b.get(o..o + 4).map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]));
    let u64_at = |o: usize| b.get(o..o + 8).map(|s| u64::from_le_bytes([s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7]]));
    // The end record (22 bytes) and its comment (up to 65535 bytes) end the file.
    let tail = b.len().saturating_sub(22 + 65_535);
    for eocd in (tail..b.len().saturating_sub(3)).rev().filter(|&o| u32_at(o) == Some(0x0605_4b50)) {
        let Some(locator) = eocd.checked_sub(20) else { continue };
        if u32_at(locator) != Some(0x0706_4b50) {
            continue;
        }
        let Some(record) = u64_at(locator + 8).and_then(|o| usize::try_from(o).ok()) else { continue };
        if u32_at(record) != Some(0x0606_4b50) {
            continue;
        }
        let declared = u64_at(record + 24).unwrap_or(0).max(u64_at(record + 32).unwrap_or(0));
        if declared > MAX_ZIP_ENTRIES {
            return Err(MeshIoError::Syntax {
                at: Place::Archive,
                message: format!("zip64 directory declares {declared} entries, more than the {MAX_ZIP_ENTRIES} a 3MF package can need"),
            });
        }
    }
    Ok(())
}

/// The decompressed bytes of part `name` (OPC part names compare case-insensitively),
/// through the byte limit; `None` when the package has no such part.
fn read_part(zip: &mut zip::ZipArchive<Cursor<&[u8]>>, name: &str, limits: &ReadLimits) -> Result<Option<Vec<u8>>, MeshIoError> {
    let Some(index) = zip.index_for_name(name).or_else(|| (0..zip.len()).find(|&i| zip.name_for_index(i).is_some_and(|n| n.eq_ignore_ascii_case(name)))) else {
        return Ok(None);
    };
    let archive = |message: String| MeshIoError::Syntax { at: Place::Archive, message };
    let mut file = zip.by_index(index).map_err(|e| archive(format!("part {name} cannot be read ({e})")))?;
    let what = || format!("3MF part {name} declares");
    limits.check(LimitKind::Bytes, what, file.size()).map_err(MeshIoError::Limit)?;
    let mut out = Vec::new();
    let cap = limits.max_bytes.saturating_add(1);
    (&mut file).take(cap).read_to_end(&mut out).map_err(|e| archive(format!("part {name} cannot be decompressed ({e})")))?;
    if out.len() as u64 > limits.max_bytes {
        return Err(MeshIoError::Limit(LimitError { kind: LimitKind::Bytes, what: format!("3MF part {name} decompresses to"), value: None, max: limits.max_bytes }));
    }
    Ok(Some(out))
}

/// The model part named by the StartPart relationship (leading `/` removed).
fn start_part(rels: &[u8]) -> Result<String, MeshIoError> {
    let mut xml = Xml::new(rels, "_rels/.rels");
    let mut attrs = Vec::new();
    while let Some(ev) = xml.next(&mut attrs)? {
        if let Event::Start { name, .. } = ev {
            if local(name) == b"Relationship" && attr(&attrs, b"Type") == Some(START_PART_REL.as_bytes()) {
                let target = attr(&attrs, b"Target").ok_or_else(|| xml.error("the 3D model relationship has no Target".into()))?;
                let target = String::from_utf8_lossy(target);
                return Ok(target.trim().trim_start_matches('/').to_string());
            }
        }
    }
    Err(MeshIoError::Syntax { at: Place::Archive, message: "_rels/.rels names no 3D model part (no StartPart relationship)".into() })
}

/// An XML event of the minimal scanner: start tags (with `empty` for `<a/>`) and end tags.
/// Text, comments and processing instructions are skipped.
enum Event<'a> {
    Start { name: &'a [u8], empty: bool },
    End { name: &'a [u8] },
}

/// A forward-only scanner over well-formed XML's tags, enough for 3MF's attribute-only
/// markup; it tracks lines for messages and refuses DTDs (3MF forbids them: entity
/// expansion is a denial-of-service vector).
struct Xml<'a> {
    b: &'a [u8],
    pos: usize,
    line: usize,
    part: &'a str,
}

fn local(name: &[u8]) -> &[u8] {
    name.iter().rposition(|&c| c == b':').map_or(name, |k| &name[k + 1..])
}

fn prefix(name: &[u8]) -> &[u8] {
    name.iter().rposition(|&c| c == b':').map_or(&[], |k| &name[..k])
}

fn attr<'a>(attrs: &[(&'a [u8], &'a [u8])], name: &[u8]) -> Option<&'a [u8]> {
    attrs.iter().find(|(n, _)| *n == name).map(|(_, v)| *v)
}

impl<'a> Xml<'a> {
    fn new(b: &'a [u8], part: &'a str) -> Self {
        Xml { b, pos: 0, line: 1, part }
    }

    fn place(&self) -> Place {
        Place::Part { part: self.part.to_string(), line: self.line }
    }

    fn error(&self, message: String) -> MeshIoError {
        MeshIoError::Syntax { at: self.place(), message }
    }

    /// Moves to `to`, counting lines.
    fn advance(&mut self, to: usize) {
        self.line += self.b[self.pos..to].iter().filter(|&&c| c == b'\n').count();
        self.pos = to;
    }

    fn find(&self, from: usize, needle: &[u8]) -> Option<usize> {
        self.b.get(from..)?.windows(needle.len()).position(|w| w == needle).map(|k| from + k)
    }

    /// The next tag; its attributes go into `attrs` (raw values, entities not expanded: the
    /// numbers, indices and colours 3MF stores need none).
    fn next(&mut self, attrs: &mut Vec<(&'a [u8], &'a [u8])>) -> Result<Option<Event<'a>>, MeshIoError> {
        attrs.clear();
        loop {
            let Some(lt) = self.b[self.pos..].iter().position(|&c| c == b'<').map(|k| self.pos + k) else {
                self.advance(self.b.len());
                return Ok(None);
            };
            self.advance(lt);
            let rest = &self.b[lt..];
            let skip_to = |s: &Self, end: &[u8], what: &str| s.find(lt, end).map(|k| k + end.len()).ok_or_else(|| s.error(format!("{what} is not closed (file is truncated)")));
            if rest.starts_with(b"<!--") {
                let to = skip_to(self, b"-->", "comment")?;
                self.advance(to);
            } else if rest.starts_with(b"<?") {
                let to = skip_to(self, b"?>", "processing instruction")?;
                self.advance(to);
            } else if rest.starts_with(b"<![CDATA[") {
                let to = skip_to(self, b"]]>", "CDATA section")?;
                self.advance(to);
            } else if rest.starts_with(b"<!") {
                return Err(MeshIoError::Unsupported { at: self.place(), what: "DTD (3MF forbids document type declarations)".into() });
            } else if rest.starts_with(b"</") {
                let gt = skip_to(self, b">", "end tag")?;
                let name = self.b[lt + 2..gt - 1].trim_ascii();
                self.advance(gt);
                return Ok(Some(Event::End { name }));
            } else {
                return self.start_tag(lt, attrs).map(Some);
            }
        }
    }

    fn start_tag(&mut self, lt: usize, attrs: &mut Vec<(&'a [u8], &'a [u8])>) -> Result<Event<'a>, MeshIoError> {
        let b = self.b;
        let is_name = |c: u8| !(c.is_ascii_whitespace() || c == b'/' || c == b'>' || c == b'=' || c == b'<');
        let mut i = lt + 1;
        while i < b.len() && is_name(b[i]) {
            i += 1;
        }
        let name = &b[lt + 1..i];
        if name.is_empty() {
            return Err(self.error("'<' is not followed by an element name".into()));
        }
        loop {
            while i < b.len() && b[i].is_ascii_whitespace() {
                if b[i] == b'\n' {
                    self.line += 1;
                }
                i += 1;
            }
            match b.get(i) {
                None => return Err(self.error(format!("tag <{}> is not closed (file is truncated)", String::from_utf8_lossy(name)))),
                Some(b'>') => {
                    self.pos = i + 1;
                    return Ok(Event::Start { name, empty: false });
                }
                Some(b'/') if b.get(i + 1) == Some(&b'>') => {
                    self.pos = i + 2;
                    return Ok(Event::Start { name, empty: true });
                }
                Some(_) => {}
            }
            let start = i;
            while i < b.len() && is_name(b[i]) {
                i += 1;
            }
            let key = &b[start..i];
            while i < b.len() && b[i].is_ascii_whitespace() {
                i += 1;
            }
            let quote = match (key.is_empty(), b.get(i), b.get(i + 1)) {
                (false, Some(b'='), _) => {
                    i += 1;
                    while i < b.len() && b[i].is_ascii_whitespace() {
                        i += 1;
                    }
                    match b.get(i) {
                        Some(&q @ (b'"' | b'\'')) => q,
                        _ => return Err(self.error(format!("attribute {} of <{}> has no quoted value", String::from_utf8_lossy(key), String::from_utf8_lossy(name)))),
                    }
                }
                _ => return Err(self.error(format!("malformed attribute in <{}>", String::from_utf8_lossy(name)))),
            };
            let Some(end) = b[i + 1..].iter().position(|&c| c == quote).map(|k| i + 1 + k) else {
                return Err(self.error(format!("attribute {} of <{}> is not closed (file is truncated)", String::from_utf8_lossy(key), String::from_utf8_lossy(name))));
            };
            let value = &b[i + 1..end];
            self.line += value.iter().filter(|&&c| c == b'\n').count();
            attrs.push((key, value));
            i = end + 1;
        }
    }
}

/// A triangle as read: corners, property group (`pid`) and corner properties (`p1 p2 p3`).
struct Triangle {
    v: [u32; 3],
    pid: Option<u32>,
    p: [Option<u32>; 3],
}

/// One object resource as read.
#[derive(Default)]
struct Object {
    positions: Vec<[f64; 3]>,
    triangles: Vec<Triangle>,
    /// `(objectid, transform, line)` of each component.
    components: Vec<(u32, Option<Affine>, usize)>,
    pid: Option<u32>,
    pindex: Option<u32>,
}

/// A 3MF transform, `m00 m01 m02 m10 m11 m12 m20 m21 m22 m30 m31 m32`, applied to row
/// vectors: `x' = x·m00 + y·m10 + z·m20 + m30`, and so on.
type Affine = [f64; 12];

fn apply(m: &Affine, p: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|c| p[0] * m[c] + p[1] * m[3 + c] + p[2] * m[6 + c] + m[9 + c])
}

/// `a` then `b`.
fn compose(a: &Affine, b: &Affine) -> Affine {
    let mut m = [0.0; 12];
    for r in 0..4 {
        for c in 0..3 {
            let mut s = if r == 3 { b[9 + c] } else { 0.0 };
            for k in 0..3 {
                s += a[3 * r + k] * b[3 * k + c];
            }
            m[3 * r + c] = s;
        }
    }
    m
}

fn determinant(m: &Affine) -> f64 {
    m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) + m[2] * (m[3] * m[7] - m[4] * m[6])
}

/// The meshes of the build, assembled part by part from the resources read.
struct Builder<'l> {
    objects: &'l HashMap<u32, Object>,
    /// Property groups (colour groups, base materials) as colours, by id.
    groups: &'l HashMap<u32, Vec<[u8; 3]>>,
    /// The model part's name, for messages.
    part: &'l str,
    parts: Vec<PolyMesh>,
    /// Per vertex of the current part: its colour, if any property gave one.
    colors: Vec<Option<[u8; 3]>>,
    /// A vertex got two different colours: the part carries none.
    conflict: bool,
    /// Vertices and faces of the build so far, against the limits.
    vertices: u64,
    faces: u64,
    limits: &'l ReadLimits,
}

fn parse_model(b: &[u8], part: &str, limits: &ReadLimits) -> Result<ThreeMfModel, MeshIoError> {
    let mut xml = Xml::new(b, part);
    let mut attrs = Vec::new();
    let mut ns: HashMap<Vec<u8>, Vec<u8>> = HashMap::new();
    let mut unit = Unit::Millimeter;
    let mut seen_model = false;
    let mut objects: HashMap<u32, Object> = HashMap::new();
    let mut groups: HashMap<u32, Vec<[u8; 3]>> = HashMap::new();
    let mut object: Option<(u32, Object)> = None;
    let mut group: Option<(u32, Vec<[u8; 3]>)> = None;
    let mut items: Vec<(u32, Option<Affine>, usize)> = Vec::new();
    let (mut vertices_read, mut triangles_read) = (0u64, 0u64);
    while let Some(ev) = xml.next(&mut attrs)? {
        let (name, empty) = match ev {
            Event::End { name } => {
                if local(name) == b"object" {
                    if let Some((id, o)) = object.take() {
                        objects.insert(id, o);
                    }
                } else if local(name) == b"colorgroup" || local(name) == b"basematerials" {
                    if let Some((id, g)) = group.take() {
                        groups.insert(id, g);
                    }
                }
                continue;
            }
            Event::Start { name, empty } => (name, empty),
        };
        // Namespace declarations are taken document-wide (3MF producers declare them on
        // <model>); a prefix declared twice keeps its last meaning.
        for (k, v) in attrs.iter() {
            if *k == b"xmlns" {
                ns.insert(Vec::new(), v.to_vec());
            } else if let Some(p) = k.strip_prefix(b"xmlns:") {
                ns.insert(p.to_vec(), v.to_vec());
            }
        }
        let space = ns.get(prefix(name)).map(Vec::as_slice).unwrap_or(&[]);
        let (core, material) = (space == CORE_NS.as_bytes(), space == MATERIAL_NS.as_bytes());
        let ln = xml.line;
        let at = || Place::Part { part: part.to_string(), line: ln };
        let num = |key: &[u8]| -> Result<Option<f64>, MeshIoError> {
            match attr(&attrs, key) {
                None => Ok(None),
                Some(v) => parse_number(v).map(Some).ok_or_else(|| MeshIoError::BadNumber { at: at(), token: String::from_utf8_lossy(v).into_owned() }),
            }
        };
        let index = |key: &[u8]| -> Result<Option<u32>, MeshIoError> {
            match attr(&attrs, key) {
                None => Ok(None),
                Some(v) => std::str::from_utf8(v.trim_ascii()).ok().and_then(|s| s.parse::<u32>().ok()).map(Some).ok_or_else(|| MeshIoError::BadNumber { at: at(), token: String::from_utf8_lossy(v).into_owned() }),
            }
        };
        let required = |key: &[u8], v: Option<u32>| v.ok_or_else(|| MeshIoError::Syntax { at: at(), message: format!("<{}> has no {} attribute", String::from_utf8_lossy(local(name)), String::from_utf8_lossy(key)) });
        if !seen_model {
            if !(core && local(name) == b"model") {
                return Err(MeshIoError::Syntax { at: at(), message: format!("the root element is <{}>, expected <model> in the 3MF core namespace {CORE_NS}", String::from_utf8_lossy(name)) });
            }
            seen_model = true;
            if let Some(u) = attr(&attrs, b"unit") {
                let text = String::from_utf8_lossy(u.trim_ascii()).into_owned();
                unit = Unit::from_attribute(&text).ok_or_else(|| MeshIoError::Unsupported { at: at(), what: format!("unit {text:?} (3MF units are micron, millimeter, centimeter, inch, foot, meter)") })?;
            }
            if let Some(req) = attr(&attrs, b"requiredextensions") {
                for p in req.split(|c| c.is_ascii_whitespace()).filter(|p| !p.is_empty()) {
                    let space = ns.get(p).map(Vec::as_slice).unwrap_or(p);
                    if space != MATERIAL_NS.as_bytes() {
                        return Err(MeshIoError::Unsupported { at: at(), what: format!("required extension {}", String::from_utf8_lossy(space)) });
                    }
                }
            }
            continue;
        }
        match (core, material, local(name)) {
            (true, _, b"object") => {
                let id = required(b"id", index(b"id")?)?;
                if objects.contains_key(&id) || object.is_some() {
                    return Err(MeshIoError::Syntax { at: at(), message: format!("object {id} is defined twice or inside another object") });
                }
                let o = Object { pid: index(b"pid")?, pindex: index(b"pindex")?, ..Object::default() };
                if empty {
                    objects.insert(id, o);
                } else {
                    object = Some((id, o));
                }
            }
            (true, _, b"vertex") => {
                let Some((_, o)) = object.as_mut() else { continue };
                let p = [num(b"x")?, num(b"y")?, num(b"z")?];
                let [Some(x), Some(y), Some(z)] = p else {
                    return Err(MeshIoError::Syntax { at: at(), message: "<vertex> needs x, y and z".into() });
                };
                vertices_read += 1;
                if vertices_read > limits.max_vertices {
                    return Err(limits.exceeded(LimitKind::Vertices, "3MF model has").into());
                }
                o.positions.push([x, y, z]);
            }
            (true, _, b"triangle") => {
                let Some((_, o)) = object.as_mut() else { continue };
                let v = [required(b"v1", index(b"v1")?)?, required(b"v2", index(b"v2")?)?, required(b"v3", index(b"v3")?)?];
                if let Some(&bad) = v.iter().find(|&&i| i as usize >= o.positions.len()) {
                    // Vertices precede triangles (the schema's sequence), so every index is known here.
                    return Err(MeshIoError::IndexOutOfRange { at: at(), index: bad as i64, vertex_count: o.positions.len() });
                }
                triangles_read += 1;
                if triangles_read > limits.max_faces {
                    return Err(limits.exceeded(LimitKind::Faces, "3MF model has").into());
                }
                o.triangles.push(Triangle { v, pid: index(b"pid")?, p: [index(b"p1")?, index(b"p2")?, index(b"p3")?] });
            }
            (true, _, b"component") => {
                let Some((_, o)) = object.as_mut() else { continue };
                let id = required(b"objectid", index(b"objectid")?)?;
                o.components.push((id, transform(&attrs, at)?, ln));
            }
            (true, _, b"basematerials") | (_, true, b"colorgroup") => {
                let id = required(b"id", index(b"id")?)?;
                if empty {
                    groups.insert(id, Vec::new());
                } else {
                    group = Some((id, Vec::new()));
                }
            }
            (true, _, b"base") | (_, true, b"color") => {
                let Some((_, g)) = group.as_mut() else { continue };
                let key: &[u8] = if local(name) == b"base" { b"displaycolor" } else { b"color" };
                let v = attr(&attrs, key).unwrap_or_default();
                g.push(parse_color(v).ok_or_else(|| MeshIoError::BadNumber { at: at(), token: String::from_utf8_lossy(v).into_owned() })?);
            }
            (true, _, b"item") => {
                let id = required(b"objectid", index(b"objectid")?)?;
                items.push((id, transform(&attrs, at)?, ln));
            }
            _ => {}
        }
    }
    if !seen_model {
        return Err(MeshIoError::Syntax { at: xml.place(), message: "no <model> element".into() });
    }
    if object.is_some() {
        return Err(MeshIoError::Syntax { at: xml.place(), message: "an <object> is not closed (file is truncated)".into() });
    }
    if items.is_empty() {
        return Err(MeshIoError::Syntax { at: xml.place(), message: "the <build> has no <item>: nothing to make".into() });
    }
    let mut out = Builder { objects: &objects, groups: &groups, part, parts: Vec::with_capacity(items.len()), colors: Vec::new(), conflict: false, vertices: 0, faces: 0, limits };
    for (id, m, line) in &items {
        out.colors.clear();
        out.conflict = false;
        out.parts.push(PolyMesh::default());
        out.emit(*id, m.as_ref(), 0, *line)?;
        let colors = std::mem::take(&mut out.colors);
        let conflict = out.conflict;
        let mesh = out.parts.last_mut().ok_or_else(|| MeshIoError::InvalidMesh { reason: "no part".into() })?;
        let mut used = vec![false; mesh.positions.len()];
        for f in mesh.faces.iter() {
            for &v in f {
                used[v as usize] = true;
            }
        }
        let all = colors.iter().zip(&used).all(|(c, &u)| c.is_some() || !u);
        if !conflict && all && colors.iter().any(Option::is_some) {
            mesh.colors = Some(colors.iter().map(|c| c.unwrap_or([255; 3])).collect());
        }
        mesh.tags = vec![FaceTag::Unknown; mesh.faces.len()];
    }
    Ok(ThreeMfModel { unit, parts: out.parts })
}

impl Builder<'_> {
    /// Adds object `id` (its mesh, or its components recursively) to the current part under
    /// transform `m`.
    fn emit(&mut self, id: u32, m: Option<&Affine>, depth: usize, line: usize) -> Result<(), MeshIoError> {
        let at = || Place::Part { part: self.part.to_string(), line };
        let o = self.objects.get(&id).ok_or_else(|| MeshIoError::Syntax { at: at(), message: format!("refers to object {id}, which is not defined") })?;
        if depth > MAX_COMPONENT_DEPTH {
            return Err(MeshIoError::Syntax { at: at(), message: format!("components nest deeper than {MAX_COMPONENT_DEPTH} levels (a cycle?)") });
        }
        for (child, cm, cline) in &o.components {
            let composed = match (cm, m) {
                (Some(c), Some(p)) => Some(compose(c, p)),
                (Some(c), None) => Some(*c),
                (None, p) => p.copied(),
            };
            self.emit(*child, composed.as_ref(), depth + 1, *cline)?;
        }
        if o.triangles.is_empty() {
            return Ok(());
        }
        self.vertices += o.positions.len() as u64;
        self.faces += o.triangles.len() as u64;
        if self.vertices > self.limits.max_vertices {
            return Err(self.limits.exceeded(LimitKind::Vertices, "3MF build has").into());
        }
        if self.faces > self.limits.max_faces {
            return Err(self.limits.exceeded(LimitKind::Faces, "3MF build has").into());
        }
        let Some(mesh) = self.parts.last_mut() else { return Ok(()) };
        let base = mesh.positions.len();
        if base + o.positions.len() > u32::MAX as usize {
            return Err(MeshIoError::Unsupported { at: at(), what: "more than 2^32 - 1 vertices in one build item".into() });
        }
        match m {
            Some(m) => mesh.positions.extend(o.positions.iter().map(|&p| apply(m, p))),
            None => mesh.positions.extend_from_slice(&o.positions),
        }
        // A mirroring transform turns triangles inside out; the specification keeps volumes
        // positive, so their order is reversed.
        let flip = m.is_some_and(|m| determinant(m) < 0.0);
        self.colors.resize(base + o.positions.len(), None);
        for Triangle { v, pid, p } in &o.triangles {
            let v = v.map(|i| i + base as u32);
            let (a, b, c) = if flip { (v[0], v[2], v[1]) } else { (v[0], v[1], v[2]) };
            mesh.faces.push(&[a, b, c]);
            // Corner properties: the triangle's, else the object's default; p2 and p3 fall back
            // to p1 (core specification 4.1.4.1).
            let group = pid.or(o.pid).and_then(|g| self.groups.get(&g));
            let Some(group) = group else { continue };
            let p1 = p[0].or(o.pindex);
            let corner = [p1, p[1].or(p1), p[2].or(p1)];
            for (k, &vi) in v.iter().enumerate() {
                let Some(c) = corner[k].and_then(|i| group.get(i as usize)) else { continue };
                let slot = &mut self.colors[vi as usize];
                match slot {
                    Some(old) if old != c => self.conflict = true,
                    _ => *slot = Some(*c),
                }
            }
        }
        Ok(())
    }
}

/// The `transform` attribute, if any: 12 finite numbers.
fn transform(attrs: &[(&[u8], &[u8])], at: impl Fn() -> Place) -> Result<Option<Affine>, MeshIoError> {
    let Some(v) = attr(attrs, b"transform") else { return Ok(None) };
    let bad = || MeshIoError::Syntax { at: at(), message: format!("transform {:?} is not 12 numbers", String::from_utf8_lossy(v)) };
    let mut m = [0.0; 12];
    let mut n = 0;
    for tok in v.split(|c| c.is_ascii_whitespace()).filter(|t| !t.is_empty()) {
        if n == 12 {
            return Err(bad());
        }
        m[n] = parse_number(tok).ok_or_else(bad)?;
        n += 1;
    }
    if n != 12 {
        return Err(bad());
    }
    Ok(Some(m))
}

/// An `ST_Number`: a finite decimal (Rust's parser, which also takes `inf`/`nan`, is
/// narrowed to finite values).
fn parse_number(v: &[u8]) -> Option<f64> {
    std::str::from_utf8(v.trim_ascii()).ok()?.parse::<f64>().ok().filter(|x| x.is_finite())
}

/// An `ST_ColorValue`, `#RRGGBB` or `#RRGGBBAA` (alpha dropped).
fn parse_color(v: &[u8]) -> Option<[u8; 3]> {
    let v = v.trim_ascii().strip_prefix(b"#")?;
    if !(v.len() == 6 || v.len() == 8) {
        return None;
    }
    let hex = |k: usize| std::str::from_utf8(&v[k..k + 2]).ok().and_then(|s| u8::from_str_radix(s, 16).ok());
    Some([hex(0)?, hex(2)?, hex(4)?])
}
