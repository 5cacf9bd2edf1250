//! File I/O: mesh formats (STL, OBJ, PLY, OFF, 3MF), STEP solids, scan matrices (NPY, text) and scanner
//! inputs (Cyberware, point clouds, depth images; see [`import`]).
//!
//! Byte-level readers (`read_mesh_bytes`, `read_npy_bytes`, `parse_text_matrix`) know no
//! path, so their errors name only the place inside the data (line, element item, header);
//! the path-level functions wrap them with the file name so that every message reads as
//! one sentence such as `fran.obj line 17: face index 900 is out of range (file has 512
//! vertices)`. All writers stream into a temporary file that is renamed into place only on
//! success (see [`atomic`]), so a failed write never leaves a partial file behind.
//!
//! Every reader takes [`ReadLimits`] (the functions without `_with` use the defaults):
//! declared sizes are checked before allocating, inputs are read through a byte cap, and a
//! UTF-8 byte order mark at the start of a text file is skipped (see [`limits`]).

pub mod atomic;
pub mod cyberware;
pub mod depth;
pub mod fem;
pub mod float32;
pub mod import;
pub mod inp;
pub mod limits;
pub mod msh;
pub mod npy;
pub mod obj;
pub mod off;
pub mod outputs;
pub mod pcd;
pub mod ply;
pub mod pointcloud;
pub mod scan_file;
pub mod step;
pub mod stream;
pub mod stl;
pub mod text;
pub mod threemf;
pub mod vtu;

pub use limits::{parse_count, LimitError, LimitKind, ReadLimits};
pub use npy::{read_npy, read_npy_bytes, read_npy_rgb, read_npy_with, write_npy, Matrix, MatrixError};
pub use text::{parse_text_matrix, read_text_matrix, read_text_matrix_with};
pub use threemf::{ThreeMfOptions, Unit};

use limits::{strip_bom, Input, InputError};

use crate::mesh::PolyMesh;
use std::fmt;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// A mesh file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    Stl,
    Obj,
    Ply,
    Off,
    /// 3MF: a zip package of XML, triangles only (see [`threemf`]).
    ThreeMf,
}

impl MeshFormat {
    /// The format named by the file extension (case-insensitive `.stl .obj .ply .off .3mf`).
    pub fn from_extension(path: &Path) -> Option<MeshFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "stl" => Some(MeshFormat::Stl),
            "obj" => Some(MeshFormat::Obj),
            "ply" => Some(MeshFormat::Ply),
            "off" => Some(MeshFormat::Off),
            "3mf" => Some(MeshFormat::ThreeMf),
            _ => None,
        }
    }

    /// Guesses the format from the content. Content beats extension because files are
    /// often misnamed. The binary STL size rule (84 + 50·n bytes) is tried before the
    /// `solid` keyword since many binary STL headers start with "solid".
    pub fn sniff(bytes: &[u8]) -> Option<MeshFormat> {
        Self::sniff_prefix(bytes, Some(bytes.len() as u64))
    }

    /// [`MeshFormat::sniff`] on the first bytes of a file of `total` bytes (`None`: a stream
    /// of unknown length, where the binary STL size rule cannot be applied). A UTF-8 byte
    /// order mark before a text format's first keyword is skipped.
    pub fn sniff_prefix(head: &[u8], total: Option<u64>) -> Option<MeshFormat> {
        if total.is_some_and(|t| stl::is_binary_size_of(head, t)) {
            return Some(MeshFormat::Stl);
        }
        // A zip's first local file header: of the mesh formats, only 3MF is a zip.
        if head.starts_with(b"PK\x03\x04") {
            return Some(MeshFormat::ThreeMf);
        }
        let bytes = strip_bom(head);
        if bytes.starts_with(b"ply\n") || bytes.starts_with(b"ply\r\n") {
            return Some(MeshFormat::Ply);
        }
        let head = &bytes[..bytes.len().min(limits::HEAD_BYTES)];
        // First token that is not inside a `#` comment.
        let mut first_token: Option<&[u8]> = None;
        for line in head.split(|&b| b == b'\n') {
            let line = line.split(|&b| b == b'#').next().unwrap_or(&[]);
            if let Some(tok) = line.split(|b| b.is_ascii_whitespace()).find(|t| !t.is_empty()) {
                first_token = Some(tok);
                break;
            }
        }
        if let Some(tok) = first_token {
            if off::is_off_keyword(tok) {
                return Some(MeshFormat::Off);
            }
        }
        if stl::looks_ascii(bytes) {
            let probe = &bytes[..bytes.len().min(4096)];
            if contains(probe, b"facet") || contains(probe, b"endsolid") {
                return Some(MeshFormat::Stl);
            }
        }
        for line in head.split(|&b| b == b'\n') {
            let line = line.trim_ascii_start();
            if line.starts_with(b"v ") || line.starts_with(b"v\t") || line.starts_with(b"f ") || line.starts_with(b"f\t") {
                return Some(MeshFormat::Obj);
            }
        }
        None
    }

    /// Human-readable name, e.g. for messages.
    pub fn name(self) -> &'static str {
        match self {
            MeshFormat::Stl => "STL",
            MeshFormat::Obj => "OBJ",
            MeshFormat::Ply => "PLY",
            MeshFormat::Off => "OFF",
            MeshFormat::ThreeMf => "3MF",
        }
    }

    /// Whether the format stores triangles only (STL, 3MF): polygon meshes are written
    /// triangulated ([`PolyMesh::triangulated`]), the same triangles in both.
    pub fn triangles_only(self) -> bool {
        matches!(self, MeshFormat::Stl | MeshFormat::ThreeMf)
    }
}

fn contains(hay: &[u8], needle: &[u8]) -> bool {
    hay.windows(needle.len()).any(|w| w.eq_ignore_ascii_case(needle))
}

/// Binary or ASCII flavour, for the formats that have both (STL, PLY).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Encoding {
    #[default]
    Binary,
    Ascii,
}

/// Options for the mesh writers.
#[derive(Clone, Copy, Debug, Default)]
pub struct WriteOptions {
    /// Used by STL and PLY; OBJ and OFF are always text, 3MF zipped XML. Default binary.
    pub encoding: Encoding,
    /// The length unit the coordinates are in, recorded by 3MF (its model `unit`); the other
    /// formats carry no unit. Default millimetre, the default of scans and of 3MF.
    pub unit: Unit,
}

/// Where in a file an error was found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Place {
    /// A 1-based line of a text file (or of a PLY header).
    Line(usize),
    /// A 0-based item of a named element, e.g. `vertex 12` or `triangle 3` (binary data).
    Item { element: String, index: usize },
    /// The file header (PLY header as a whole, binary STL header).
    Header,
    /// A 1-based line of a named part of a package (a 3MF model part, `_rels/.rels`).
    Part { part: String, line: usize },
    /// The zip archive of a package as a whole (its directory, its list of parts).
    Archive,
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Place::Line(n) => write!(f, "line {n}"),
            Place::Item { element, index } => write!(f, "{element} {index}"),
            Place::Header => write!(f, "header"),
            Place::Part { part, line } => write!(f, "{part} line {line}"),
            Place::Archive => write!(f, "zip archive"),
        }
    }
}

impl Place {
    pub(crate) fn item(element: &str, index: usize) -> Place {
        Place::Item { element: element.to_string(), index }
    }
}

/// Errors of the mesh readers and writers.
///
/// Malformed input is reported by the content variants (each names a [`Place`]); failures
/// of the operating system are [`MeshIoError::Io`] (with the path) or
/// [`MeshIoError::Write`] (stream without a path). Path-level functions wrap content
/// errors in [`MeshIoError::InFile`] so the message names the file.
#[derive(Debug, thiserror::Error)]
pub enum MeshIoError {
    /// The operating system failed to read, create or rename a file.
    #[error("cannot {op} {}: {error}", .path.display())]
    Io { path: PathBuf, op: &'static str, error: std::io::Error },
    /// Writing to a caller-supplied stream failed.
    #[error("writing the mesh failed: {0}")]
    Write(std::io::Error),
    /// A content error, with the file it was found in.
    #[error("{}{}{}", .path.display(), sep(.error), .error)]
    InFile { path: PathBuf, error: Box<MeshIoError> },
    /// The file has no bytes at all.
    #[error("file is empty")]
    Empty,
    /// Neither the content nor the extension tells the format.
    #[error("format is not recognised from content or extension (expected STL, OBJ, PLY, OFF or 3MF)")]
    UnknownFormat,
    /// The first line is not the format's magic keyword.
    #[error("line 1: expected {expected}, found {found:?}")]
    BadMagic { expected: &'static str, found: String },
    /// Generic malformed structure.
    #[error("{at}: {message}")]
    Syntax { at: Place, message: String },
    /// A token that should be a number is not one.
    #[error("{at}: {token:?} is not a number")]
    BadNumber { at: Place, token: String },
    /// A face with fewer than 3 corners.
    #[error("{at}: face has {count} vertices, at least 3 are needed")]
    TooFewCorners { at: Place, count: i64 },
    /// A face refers to a vertex that does not exist.
    #[error("{at}: face index {index} is out of range (file has {vertex_count} vertices)")]
    IndexOutOfRange { at: Place, index: i64, vertex_count: usize },
    /// OBJ index 0 (OBJ counts from 1, negatives count back from the last vertex).
    #[error("{at}: face index 0 is invalid (OBJ indices start at 1)")]
    ZeroIndex { at: Place },
    /// The data stops before the header's counts are satisfied.
    #[error("{at}: data ends early (file is truncated)")]
    Truncated { at: Place },
    /// A declared element count that the remaining bytes cannot possibly hold; rejected
    /// before allocating so hostile headers cannot exhaust memory.
    #[error("header: {element} count {count} is impossible, the remaining {remaining} bytes can hold at most {max}")]
    AbsurdCount { element: String, count: u64, remaining: usize, max: u64 },
    /// Binary STL whose size disagrees with its triangle count.
    #[error("header: declares {triangles} triangles, which needs {expected} bytes, but the file has {actual} bytes")]
    StlSize { triangles: u64, expected: u64, actual: usize },
    /// STL can only hold triangles.
    #[error("face {face}: has {sides} sides, but STL stores only triangles (triangulate first)")]
    NotTriangle { face: usize, sides: usize },
    /// A feature of the file this reader does not handle.
    #[error("{at}: unsupported {what}")]
    Unsupported { at: Place, what: String },
    /// The in-memory mesh is inconsistent and would produce a broken file.
    #[error("mesh cannot be written: {reason}")]
    InvalidMesh { reason: String },
    /// A declared or counted size above a [`ReadLimits`] limit.
    #[error(transparent)]
    Limit(#[from] LimitError),
}

/// `InFile` joins the path to a placed message with a space (`a.obj line 3: …`) and to a
/// placeless one with a colon (`a.obj: file is empty`).
fn sep(e: &MeshIoError) -> &'static str {
    use MeshIoError::*;
    match e {
        Io { .. } | Write(_) | InFile { .. } | Empty | UnknownFormat | InvalidMesh { .. } | Limit(_) => ": ",
        _ => " ",
    }
}

impl From<std::io::Error> for MeshIoError {
    fn from(e: std::io::Error) -> Self {
        MeshIoError::Write(e)
    }
}

impl MeshIoError {
    /// Attaches `path`: stream errors become [`MeshIoError::Io`], content errors are wrapped
    /// in [`MeshIoError::InFile`]; errors that already name a path are kept.
    pub fn in_file(self, path: &Path, op: &'static str) -> MeshIoError {
        match self {
            MeshIoError::Write(error) => MeshIoError::Io { path: path.to_path_buf(), op, error },
            e @ (MeshIoError::Io { .. } | MeshIoError::InFile { .. }) => e,
            e => MeshIoError::InFile { path: path.to_path_buf(), error: Box::new(e) },
        }
    }

    /// The content error without the file wrapper (handy for matching in callers/tests).
    pub fn inner(&self) -> &MeshIoError {
        match self {
            MeshIoError::InFile { error, .. } => error.inner(),
            e => e,
        }
    }
}

/// Rejects meshes that would produce a file no reader accepts: colour count mismatch,
/// faces with < 3 corners, indices past the last vertex.
pub(crate) fn validate_mesh(mesh: &PolyMesh) -> Result<(), MeshIoError> {
    let n = mesh.positions.len();
    if let Some(c) = &mesh.colors {
        if c.len() != n {
            return Err(MeshIoError::InvalidMesh {
                reason: format!("it has {} colours for {} vertices", c.len(), n),
            });
        }
    }
    for (k, face) in mesh.faces.iter().enumerate() {
        if face.len() < 3 {
            return Err(MeshIoError::InvalidMesh {
                reason: format!("face {k} has {} vertices, at least 3 are needed", face.len()),
            });
        }
        if let Some(&bad) = face.iter().find(|&&i| i as usize >= n) {
            return Err(MeshIoError::InvalidMesh {
                reason: format!("face {k} uses vertex {bad} but the mesh has {n} vertices"),
            });
        }
    }
    Ok(())
}

/// Writes `mesh` to a buffered stream in `format` (internal: `w` is already buffered).
fn write_format(w: &mut dyn Write, mesh: &PolyMesh, format: MeshFormat, opts: &WriteOptions) -> Result<(), MeshIoError> {
    validate_mesh(mesh)?;
    match format {
        MeshFormat::Stl => stl::write_stl(w, mesh, opts.encoding),
        MeshFormat::Obj => obj::write_obj(w, mesh),
        MeshFormat::Ply => ply::write_ply(w, mesh, opts.encoding),
        MeshFormat::Off => off::write_off(w, mesh),
        MeshFormat::ThreeMf => threemf::write_3mf_to(w, &[mesh], &ThreeMfOptions { unit: opts.unit }),
    }
}

/// Writes `mesh` to `path` atomically: on error no file at `path` is created or changed.
pub fn write_mesh(path: &Path, mesh: &PolyMesh, format: MeshFormat, opts: &WriteOptions) -> Result<(), MeshIoError> {
    atomic::write_atomic(path, |w| write_format(w, mesh, format, opts)).map_err(|e| e.in_file(path, "write"))
}

/// Writes `mesh` to any stream (buffered internally, flushed at the end).
pub fn write_mesh_to<W: Write>(w: &mut W, mesh: &PolyMesh, format: MeshFormat, opts: &WriteOptions) -> Result<(), MeshIoError> {
    let mut bw = BufWriter::with_capacity(1 << 16, w);
    write_format(&mut bw, mesh, format, opts)?;
    bw.flush()?;
    Ok(())
}

/// Reads a 2-D matrix file (a user kernel, a weight map): NPY when its content starts with the
/// NPY magic, else a text matrix. One open, so a FIFO can be read; through the limits.
pub fn read_matrix_with(path: &Path, limits: &ReadLimits) -> Result<Matrix, MatrixError> {
    let input = Input::open(path, limits).map_err(|e| MatrixError::from_input(e, path))?;
    if import::InputFormat::sniff(input.head()) == Some(import::InputFormat::Npy) {
        npy::read_npy_input(input, path, limits)
    } else {
        text::read_text_input(input, path, limits)
    }
}

/// Reads a mesh file with the default [`ReadLimits`]; see [`read_mesh_with`].
pub fn read_mesh(path: &Path) -> Result<PolyMesh, MeshIoError> {
    read_mesh_with(path, &ReadLimits::default())
}

/// Reads a mesh file; the format is sniffed from the content first, the extension second.
/// A file no format recognises is refused from its first bytes (so `/dev/zero` costs
/// nothing), and a binary STL stream is not read past its declared length.
pub fn read_mesh_with(path: &Path, limits: &ReadLimits) -> Result<PolyMesh, MeshIoError> {
    let wrap = |e: MeshIoError| e.in_file(path, "read");
    let fail = |e: InputError| match e {
        InputError::Io(error) => MeshIoError::Io { path: path.to_path_buf(), op: "read", error },
        InputError::Limit(l) => wrap(MeshIoError::Limit(l)),
    };
    let mut input = Input::open(path, limits).map_err(fail)?;
    let head = input.head();
    if head.is_empty() {
        return Err(wrap(MeshIoError::Empty));
    }
    let mut format = MeshFormat::sniff_prefix(head, input.size()).or_else(|| MeshFormat::from_extension(path));
    if format.is_none() && input.size().is_none() && head.len() >= 84 && stl::binary_len(head) > head.len() as u64 && (stl::binary_len(head) - 84) / 50 <= limits.max_faces {
        // A stream that may still be a binary STL (of a count within the limit): its length
        // decides.
        input.fill(stl::binary_len(head).saturating_add(1)).map_err(fail)?;
        let total = input.head().len() as u64;
        format = MeshFormat::sniff_prefix(input.head(), Some(total));
    }
    let format = format.ok_or_else(|| wrap(MeshIoError::UnknownFormat))?;
    let head = input.head();
    // Counts the header declares are checked before the rest of the file is read.
    if format == MeshFormat::Ply {
        if let Some((v, f)) = ply::declared_counts(strip_bom(head)) {
            limits.check(LimitKind::Vertices, || "header declares".into(), v).map_err(|e| wrap(e.into()))?;
            limits.check(LimitKind::Faces, || "header declares".into(), f).map_err(|e| wrap(e.into()))?;
        }
    }
    let binary_stl = format == MeshFormat::Stl && head.len() >= 84 && !stl::looks_ascii(strip_bom(head));
    let faces_ok = |n: u64| limits.check(LimitKind::Faces, || "binary STL header declares".into(), (n - 84) / 50).map_err(|e| wrap(e.into()));
    let bytes = match input.size() {
        Some(size) if binary_stl && stl::is_binary_size_of(head, size) => {
            faces_ok(size)?;
            input.read_all()
        }
        None if binary_stl => {
            // A binary STL stream: read one byte past the declared size at most.
            let n = stl::binary_len(head);
            faces_ok(n)?;
            let bytes = input.read_at_most(n.saturating_add(1)).map_err(fail)?;
            if bytes.len() as u64 > n {
                let message = format!("declares {} triangles, which needs {n} bytes, but the stream goes on past that", (n - 84) / 50);
                return Err(wrap(MeshIoError::Syntax { at: Place::Header, message }));
            }
            Ok(bytes)
        }
        _ => input.read_all(),
    };
    let bytes = bytes.map_err(fail)?;
    read_mesh_bytes_with(&bytes, format, limits).map_err(wrap)
}

/// [`read_mesh_bytes_with`] with the default [`ReadLimits`].
pub fn read_mesh_bytes(bytes: &[u8], format: MeshFormat) -> Result<PolyMesh, MeshIoError> {
    read_mesh_bytes_with(bytes, format, &ReadLimits::default())
}

/// Parses an in-memory file of a known format. Faces get `FaceTag::Unknown`. A leading UTF-8
/// byte order mark is skipped (except in a binary STL, whose 80 header bytes are free-form,
/// and in 3MF, a zip). A 3MF's build items come back as one mesh, transforms applied.
pub fn read_mesh_bytes_with(bytes: &[u8], format: MeshFormat, limits: &ReadLimits) -> Result<PolyMesh, MeshIoError> {
    if bytes.is_empty() {
        return Err(MeshIoError::Empty);
    }
    let binary = (format == MeshFormat::Stl && stl::is_binary_size(bytes)) || format == MeshFormat::ThreeMf;
    let text = if binary { bytes } else { strip_bom(bytes) };
    match format {
        MeshFormat::Stl => stl::read_stl_bytes(text, limits),
        MeshFormat::Obj => obj::read_obj_bytes(text, limits),
        MeshFormat::Ply => ply::read_ply_bytes(text, limits),
        MeshFormat::Off => off::read_off_bytes(text, limits),
        MeshFormat::ThreeMf => threemf::read_3mf_mesh(text, limits),
    }
}

/// Shared by the text readers: splits into lines (1-based numbers), stripping `\r`.
pub(crate) fn lines(bytes: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    bytes.split(|&b| b == b'\n').enumerate().map(|(i, l)| (i + 1, l.strip_suffix(b"\r").unwrap_or(l)))
}

/// Parses an ASCII float token as f64, naming the token on failure.
pub(crate) fn parse_f64(tok: &[u8], at: impl FnOnce() -> Place) -> Result<f64, MeshIoError> {
    std::str::from_utf8(tok)
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .ok_or_else(|| MeshIoError::BadNumber { at: at(), token: String::from_utf8_lossy(tok).into_owned() })
}

/// Parses an ASCII integer token, naming the token on failure.
pub(crate) fn parse_i64(tok: &[u8], at: impl FnOnce() -> Place) -> Result<i64, MeshIoError> {
    std::str::from_utf8(tok)
        .ok()
        .and_then(|s| s.parse::<i64>().ok())
        .ok_or_else(|| MeshIoError::BadNumber { at: at(), token: String::from_utf8_lossy(tok).into_owned() })
}

/// Whitespace-separated tokens of one line.
pub(crate) fn tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|b| b.is_ascii_whitespace()).filter(|t| !t.is_empty())
}

/// Float colour component 0..1 to a byte (clamped, rounded).
pub(crate) fn unit_to_u8(v: f64) -> u8 {
    if v.is_nan() {
        0
    } else {
        (v.clamp(0.0, 1.0) * 255.0).round() as u8
    }
}

/// A vertex index that must fit `u32` (the mesh index type).
pub(crate) fn check_vertex_count(n: usize, at: impl FnOnce() -> Place) -> Result<(), MeshIoError> {
    if n > u32::MAX as usize {
        return Err(MeshIoError::Unsupported { at: at(), what: format!("vertex count {n} (more than 2^32 - 1)") });
    }
    Ok(())
}

#[cfg(test)]
mod tests;
