//! STEP (ISO 10303-21, AP214 `automotive_design`) output of B-rep solids built with truck
//! (see [`crate::brep`]).
//!
//! The entities come from truck-stepio's writer, streamed (no whole-file string) through a
//! line filter that fixes what it gets wrong for CAD readers: a proper header (`FILE_NAME`
//! with an ISO 8601 time stamp and orgmesh as originating system, `FILE_SCHEMA` naming
//! `AUTOMOTIVE_DESIGN` instead of `ISO-10303-042`), `ADVANCED_FACE` instead of
//! `FACE_SURFACE` (AP214/AP242 advanced B-reps are made of advanced faces; the attributes
//! are the same), the product's name, and the length unit of the scan.
//!
//! Lengths are written in the scan's unit when it is an SI unit (µm, mm, cm, m); inch and foot
//! scans are written in millimetres (the solid is scaled by 25.4 or 304.8), since a
//! conversion-based unit needs entities truck's fixed preamble has no room for and every CAD
//! reader takes SI prefixes.

use super::Unit;
use std::fmt::Write as _;
use std::io::Write;
use truck_modeling::{Curve, Point3, Surface};
use truck_stepio::out::StepModels;
use truck_topology::compress::CompressedSolid;

/// A solid as truck-stepio writes it: points, curves and surfaces of truck-modeling.
pub type BrepSolid = CompressedSolid<Point3, Curve, Surface>;

/// What the header and product entities say about a file.
#[derive(Clone, Debug)]
pub struct StepMeta {
    /// Product name (CAD systems show it as the part's name). Default `orgmesh solid`.
    pub name: String,
    /// `FILE_DESCRIPTION` text. Default: empty.
    pub description: String,
    /// The file name written in `FILE_NAME` (the name only, not the folder). Default: empty.
    pub file_name: String,
    /// ISO 8601 time stamp (`2026-12-16T19:40:00`). Default: empty, so that output is
    /// reproducible unless the caller asks for the time ([`current_time_stamp`]).
    pub time_stamp: String,
    /// Author names. Default: none.
    pub authors: Vec<String>,
    /// Organisation names. Default: none.
    pub organizations: Vec<String>,
    /// The length unit of the solid's coordinates. Default millimetre.
    pub unit: Unit,
}

impl Default for StepMeta {
    fn default() -> Self {
        StepMeta {
            name: "orgmesh solid".into(),
            description: String::new(),
            file_name: String::new(),
            time_stamp: String::new(),
            authors: Vec::new(),
            organizations: Vec::new(),
            unit: Unit::Millimeter,
        }
    }
}

/// The `SI_UNIT` prefix and scale to it of a scan unit: `(prefix, factor)` where the written
/// coordinates are `factor × x` in `prefix`-metres.
fn si_unit(unit: Unit) -> (&'static str, f64) {
    match unit {
        Unit::Micron => (".MICRO.", 1.0),
        Unit::Millimeter => (".MILLI.", 1.0),
        Unit::Centimeter => (".CENTI.", 1.0),
        Unit::Meter => ("$", 1.0),
        Unit::Inch => (".MILLI.", 25.4),
        Unit::Foot => (".MILLI.", 304.8),
    }
}

/// The factor from a solid's coordinates in `unit` to the STEP file's (1 for SI units, 25.4
/// for inch and 304.8 for foot, which are written in millimetres).
pub fn file_scale(unit: Unit) -> f64 {
    si_unit(unit).1
}

/// The length unit a STEP file of a solid in `unit` is written in: the same for SI units,
/// millimetres for inch and foot.
pub fn file_unit(unit: Unit) -> Unit {
    if si_unit(unit).1 == 1.0 { unit } else { Unit::Millimeter }
}

/// A scan unit STEP cannot name.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("units {0:?} have no STEP length unit (the scan's units must be one of {list})", list = Unit::ALL.iter().map(|u| u.symbol()).collect::<Vec<_>>().join(", "))]
pub struct NoStepUnit(pub String);

/// The unit of a STEP file for a scan whose `units` text is this.
pub fn step_unit(units: &str) -> Result<Unit, NoStepUnit> {
    Unit::from_units(units).map_err(|_| NoStepUnit(units.to_string()))
}

/// A `FILE_NAME` time stamp for now in UTC, or for `SOURCE_DATE_EPOCH` when that is set
/// (the reproducible-builds convention), so that a rerun can give the same bytes.
pub fn current_time_stamp() -> String {
    let t = std::env::var("SOURCE_DATE_EPOCH")
        .ok()
        .and_then(|s| s.trim().parse::<i64>().ok())
        .and_then(|s| chrono::DateTime::from_timestamp(s, 0))
        .unwrap_or_else(chrono::Utc::now);
    t.format("%Y-%m-%dT%H:%M:%S").to_string()
}

/// A STEP string literal: apostrophes and backslashes doubled, other non-printable or
/// non-ASCII characters as `\X2\…\X0\` UTF-16 code units (ISO 10303-21 §7.3.3).
pub fn step_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('\'');
    let mut wide = String::new();
    let flush = |out: &mut String, wide: &mut String| {
        if !wide.is_empty() {
            out.push_str("\\X2\\");
            out.push_str(wide);
            out.push_str("\\X0\\");
            wide.clear();
        }
    };
    for c in s.chars() {
        if (' '..='~').contains(&c) {
            flush(&mut out, &mut wide);
            match c {
                '\'' => out.push_str("''"),
                '\\' => out.push_str("\\\\"),
                _ => out.push(c),
            }
        } else {
            let mut buf = [0u16; 2];
            for u in c.encode_utf16(&mut buf) {
                let _ = write!(wide, "{u:04X}");
            }
        }
    }
    flush(&mut out, &mut wide);
    out.push('\'');
    out
}

fn string_list(items: &[String]) -> String {
    if items.is_empty() {
        return "('')".into();
    }
    format!("({})", items.iter().map(|s| step_string(s)).collect::<Vec<_>>().join(","))
}

/// Writes `solid` as a STEP file. The solid must be closed and outward (see
/// [`crate::brep`]); this function only writes.
pub fn write_step(w: &mut dyn Write, solid: &BrepSolid, meta: &StepMeta) -> std::io::Result<()> {
    write_step_solids(w, std::slice::from_ref(solid), meta)
}

/// Writes several solids (the separate parts of one shape) as one STEP product whose shape
/// representation holds one `MANIFOLD_SOLID_BREP` each.
pub fn write_step_solids(w: &mut dyn Write, solids: &[BrepSolid], meta: &StepMeta) -> std::io::Result<()> {
    if solids.is_empty() {
        return Err(std::io::Error::other("no solid to write"));
    }
    let (prefix, factor) = si_unit(meta.unit);
    let scaled: Vec<BrepSolid>;
    let solids = if factor != 1.0 {
        scaled = solids.iter().map(|s| scale(s, factor)).collect();
        &scaled[..]
    } else {
        solids
    };
    writeln!(w, "ISO-10303-21;")?;
    writeln!(w, "HEADER;")?;
    writeln!(w, "FILE_DESCRIPTION(({}),'2;1');", step_string(&meta.description))?;
    let system = format!("orgmesh {}", env!("CARGO_PKG_VERSION"));
    writeln!(
        w,
        "FILE_NAME({},{},{},{},{},{},'');",
        step_string(&meta.file_name),
        step_string(&meta.time_stamp),
        string_list(&meta.authors),
        string_list(&meta.organizations),
        step_string(&format!("{system} (truck-stepio 0.3)")),
        step_string(&system),
    )?;
    writeln!(w, "FILE_SCHEMA(('AUTOMOTIVE_DESIGN {{ 1 0 10303 214 1 1 1 1 }}'));")?;
    writeln!(w, "ENDSEC;")?;
    writeln!(w, "DATA;")?;
    let name = step_string(&meta.name);
    let mut filter = LineFilter {
        out: w,
        line: String::new(),
        error: None,
        product: format!("#7 = PRODUCT({name},{name},{}, (#8));", step_string(&meta.description)),
        unit: format!("#12 = ( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT({prefix},.METRE.) );"),
    };
    let model: StepModels<'_, Point3, Curve, Surface> = solids.iter().collect();
    let shown = write!(filter, "{model}");
    filter.finish_line();
    if let Some(e) = filter.error.take() {
        return Err(e);
    }
    shown.map_err(|_| std::io::Error::other("the STEP writer refused the solid (an empty solid has no shell)"))?;
    writeln!(w, "ENDSEC;")?;
    writeln!(w, "END-ISO-10303-21;")?;
    w.flush()
}

fn scale(solid: &BrepSolid, k: f64) -> BrepSolid {
    use truck_modeling::{Transformed, Matrix4};
    let m = Matrix4::from_scale(k);
    let mut s = solid.clone();
    for shell in &mut s.boundaries {
        for p in &mut shell.vertices {
            *p = Point3::new(p.x * k, p.y * k, p.z * k);
        }
        for e in &mut shell.edges {
            e.curve.transform_by(m);
        }
        for f in &mut shell.faces {
            f.surface.transform_by(m);
        }
    }
    s
}

/// Rewrites truck-stepio's output a line at a time on its way to the file.
struct LineFilter<'a> {
    out: &'a mut dyn Write,
    line: String,
    error: Option<std::io::Error>,
    product: String,
    unit: String,
}

impl LineFilter<'_> {
    fn finish_line(&mut self) {
        if self.line.is_empty() || self.error.is_some() {
            self.line.clear();
            return;
        }
        let line = std::mem::take(&mut self.line);
        let fixed: std::borrow::Cow<str> = if let Some(k) = line.find(" = FACE_SURFACE(") {
            format!("{} = ADVANCED_FACE({}", &line[..k], &line[k + " = FACE_SURFACE(".len()..]).into()
        } else if line.starts_with("#7 = PRODUCT(") {
            self.product.as_str().into()
        } else if line.starts_with("#12 = ( LENGTH_UNIT()") {
            self.unit.as_str().into()
        } else {
            line.as_str().into()
        };
        if let Err(e) = self.out.write_all(fixed.as_bytes()).and_then(|_| self.out.write_all(b"\n")) {
            self.error = Some(e);
        }
        self.line = line;
        self.line.clear();
    }
}

impl std::fmt::Write for LineFilter<'_> {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let mut rest = s;
        while let Some(k) = rest.find('\n') {
            self.line.push_str(&rest[..k]);
            self.finish_line();
            rest = &rest[k + 1..];
        }
        self.line.push_str(rest);
        if self.error.is_some() {
            return Err(std::fmt::Error);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strings_are_escaped() {
        assert_eq!(step_string("it's"), "'it''s'");
        assert_eq!(step_string("a\\b"), "'a\\\\b'");
        assert_eq!(step_string("µm"), "'\\X2\\00B5\\X0\\m'");
        assert_eq!(step_string(""), "''");
    }
}
