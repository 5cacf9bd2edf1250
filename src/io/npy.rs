//! NumPy `.npy` scan matrices, plus the [`Matrix`] and [`MatrixError`] types shared with
//! the text reader.
//!
//! Only what scans need is supported: 2-D float matrices (`f4`/`f8`, either byte order,
//! C or Fortran order) and `(rows, cols, 3)` uint8 colour images. Sizes are checked
//! against the file and against [`ReadLimits::max_samples`] before allocating, and a file
//! is read no further than its header says the data reaches.

use super::atomic::write_atomic;
use super::limits::{Input, InputError, LimitError, LimitKind, ReadLimits};
use std::io::Write;
use std::path::{Path, PathBuf};

/// A dense row-major matrix: element `(i, j)` is `data[i * cols + j]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Matrix {
    pub rows: usize,
    pub cols: usize,
    pub data: Vec<f64>,
}

impl Matrix {
    /// Element `(i, j)`.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.cols + j]
    }
}

/// Errors of the matrix readers (NPY and text) and of [`write_npy`].
///
/// Content variants name the place; [`MatrixError::InFile`] adds the file name, so the
/// message reads e.g. `scan.txt line 7: has 511 values, expected 512 as on line 2`.
#[derive(Debug, thiserror::Error)]
pub enum MatrixError {
    /// The operating system failed to read or write the file.
    #[error("cannot {op} {}: {error}", .path.display())]
    Io { path: PathBuf, op: &'static str, error: std::io::Error },
    /// Writing to a stream failed (the path is attached by the path-level functions).
    #[error("writing the matrix failed: {0}")]
    Write(std::io::Error),
    /// A content error, with the file it was found in.
    #[error("{}{}{}", .path.display(), if .error.has_place() { " " } else { ": " }, .error)]
    InFile { path: PathBuf, error: Box<MatrixError> },
    /// Not an NPY file.
    #[error("header: does not start with the NPY magic \\x93NUMPY")]
    BadMagic,
    /// An NPY format version we do not know.
    #[error("header: unsupported NPY version {major}.{minor} (expected 1.0, 2.0 or 3.0)")]
    UnsupportedVersion { major: u8, minor: u8 },
    /// The NPY header dictionary is malformed.
    #[error("header: {reason}")]
    BadHeader { reason: String },
    /// The element type is not one we read.
    #[error("header: wrong dtype {dtype}, expected {expected}")]
    WrongDtype { dtype: String, expected: &'static str },
    /// The array does not have the expected dimensions.
    #[error("header: shape {shape} is not {expected}")]
    BadShape { shape: String, expected: &'static str },
    /// A matrix with no elements.
    #[error("header: empty matrix {rows}×{cols}")]
    EmptyMatrix { rows: usize, cols: usize },
    /// The shape is too large to exist (overflow).
    #[error("header: shape {shape} is too large to address")]
    TooLarge { shape: String },
    /// The data is shorter than the shape requires.
    #[error("data: truncated, the shape needs {expected} bytes of data but only {present} are present")]
    Truncated { expected: u64, present: u64 },
    /// Text: a row with a different number of values than the first row.
    #[error("line {line}: has {count} values, expected {expected} as on line {first_line}")]
    Ragged { line: usize, count: usize, expected: usize, first_line: usize },
    /// Text: a field that is not a number.
    #[error("line {line} field {field}: {token:?} is not a number")]
    BadNumber { line: usize, field: usize, token: String },
    /// Text: nothing between two commas.
    #[error("line {line} field {field}: empty field (two commas with no value between)")]
    EmptyField { line: usize, field: usize },
    /// Text: the file holds no data rows.
    #[error("no data rows (file is empty or has only comments)")]
    NoData,
    /// Text: bytes that are not UTF-8.
    #[error("line {line}: invalid UTF-8 at byte {byte}")]
    InvalidUtf8 { line: usize, byte: usize },
    /// The in-memory matrix is inconsistent.
    #[error("matrix cannot be written: {reason}")]
    InvalidMatrix { reason: String },
    /// Text: a control character (binary data, e.g. `/dev/zero`).
    #[error("line {line}: byte {byte} is the control character 0x{value:02x}: binary data, not a text matrix")]
    Binary { line: usize, byte: usize, value: u8 },
    /// A declared or counted size above a [`ReadLimits`] limit.
    #[error(transparent)]
    Limit(#[from] LimitError),
}

impl From<std::io::Error> for MatrixError {
    fn from(e: std::io::Error) -> Self {
        MatrixError::Write(e)
    }
}

impl MatrixError {
    fn has_place(&self) -> bool {
        !matches!(self, MatrixError::Io { .. } | MatrixError::Write(_) | MatrixError::InFile { .. } | MatrixError::NoData | MatrixError::InvalidMatrix { .. } | MatrixError::Limit(_))
    }

    /// Attaches `path` (stream errors become [`MatrixError::Io`]).
    pub fn in_file(self, path: &Path, op: &'static str) -> MatrixError {
        match self {
            MatrixError::Write(error) => MatrixError::Io { path: path.to_path_buf(), op, error },
            e @ (MatrixError::Io { .. } | MatrixError::InFile { .. }) => e,
            e => MatrixError::InFile { path: path.to_path_buf(), error: Box::new(e) },
        }
    }

    /// An input failure of `path` as a matrix error.
    pub(crate) fn from_input(e: InputError, path: &Path) -> MatrixError {
        match e {
            InputError::Io(error) => MatrixError::Io { path: path.to_path_buf(), op: "read", error },
            InputError::Limit(l) => MatrixError::Limit(l).in_file(path, "read"),
        }
    }

    /// The content error without the file wrapper.
    pub fn inner(&self) -> &MatrixError {
        match self {
            MatrixError::InFile { error, .. } => error.inner(),
            e => e,
        }
    }
}

fn bad(reason: impl Into<String>) -> MatrixError {
    MatrixError::BadHeader { reason: reason.into() }
}

/// A Python literal as found in NPY headers.
#[derive(Debug, Clone, PartialEq)]
enum Value {
    Str(String),
    Bool(bool),
    Int(u64),
    None,
    Tuple(Vec<Value>),
}

/// Tiny parser for the header's Python dict literal (spaces, trailing commas, either quote).
struct Lit<'a> {
    s: &'a [u8],
    i: usize,
}

impl Lit<'_> {
    fn ws(&mut self) {
        while self.i < self.s.len() && self.s[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }
    fn eat(&mut self, c: u8) -> bool {
        self.ws();
        if self.s.get(self.i) == Some(&c) {
            self.i += 1;
            true
        } else {
            false
        }
    }
    fn value(&mut self, depth: usize) -> Result<Value, MatrixError> {
        if depth > 16 {
            return Err(bad("header dictionary is nested too deeply"));
        }
        self.ws();
        match self.s.get(self.i) {
            Some(&q @ (b'\'' | b'"')) => {
                let start = self.i + 1;
                let end = self.s[start..].iter().position(|&b| b == q).ok_or_else(|| bad("unterminated string in header"))? + start;
                self.i = end + 1;
                Ok(Value::Str(String::from_utf8_lossy(&self.s[start..end]).into_owned()))
            }
            Some(&open @ (b'(' | b'[')) => {
                let close = if open == b'(' { b')' } else { b']' };
                self.i += 1;
                let mut items = Vec::new();
                loop {
                    if self.eat(close) {
                        return Ok(Value::Tuple(items));
                    }
                    items.push(self.value(depth + 1)?);
                    if !self.eat(b',') {
                        if self.eat(close) {
                            return Ok(Value::Tuple(items));
                        }
                        return Err(bad("malformed tuple in header"));
                    }
                }
            }
            Some(b'{') => Err(bad("nested dictionary in header")),
            Some(_) => {
                let start = self.i;
                while self.i < self.s.len() && (self.s[self.i].is_ascii_alphanumeric() || self.s[self.i] == b'_') {
                    self.i += 1;
                }
                let word = std::str::from_utf8(&self.s[start..self.i]).unwrap_or("");
                match word {
                    "True" => Ok(Value::Bool(true)),
                    "False" => Ok(Value::Bool(false)),
                    "None" => Ok(Value::None),
                    w => {
                        let digits = w.strip_suffix('L').unwrap_or(w); // Python 2 longs
                        digits.parse::<u64>().map(Value::Int).map_err(|_| bad(format!("unexpected token {:?} in header", if w.is_empty() { "?" } else { w })))
                    }
                }
            }
            None => Err(bad("header dictionary ends early")),
        }
    }
    fn dict(&mut self) -> Result<Vec<(String, Value)>, MatrixError> {
        if !self.eat(b'{') {
            return Err(bad("header is not a dictionary"));
        }
        let mut out = Vec::new();
        loop {
            if self.eat(b'}') {
                return Ok(out);
            }
            let Value::Str(k) = self.value(0)? else {
                return Err(bad("header dictionary key is not a string"));
            };
            if !self.eat(b':') {
                return Err(bad(format!("missing ':' after key {k:?}")));
            }
            let v = self.value(0)?;
            out.push((k, v));
            if !self.eat(b',') {
                if self.eat(b'}') {
                    return Ok(out);
                }
                return Err(bad("expected ',' or '}' in header dictionary"));
            }
        }
    }
}

fn show_value(v: &Value) -> String {
    match v {
        Value::Str(s) => format!("'{s}'"),
        Value::Bool(b) => if *b { "True" } else { "False" }.into(),
        Value::Int(i) => i.to_string(),
        Value::None => "None".into(),
        Value::Tuple(t) => {
            let inner: Vec<String> = t.iter().map(show_value).collect();
            if inner.len() == 1 {
                format!("({},)", inner[0])
            } else {
                format!("({})", inner.join(", "))
            }
        }
    }
}

/// Parsed NPY header: dtype text, Fortran flag, shape, and the data bytes.
struct Npy<'a> {
    descr: String,
    fortran: bool,
    shape: Vec<u64>,
    data: &'a [u8],
}

/// Longest header accepted: the most a version 1.0 header can hold (its length is a `u16`).
/// Versions 2 and 3 allow 4 GiB for structured dtypes with many fields, which no scan needs;
/// numpy itself refuses headers over 10000 bytes by default.
const MAX_HEADER_BYTES: usize = u16::MAX as usize;

fn parse_npy(bytes: &[u8]) -> Result<Npy<'_>, MatrixError> {
    if bytes.len() < 8 || &bytes[..6] != b"\x93NUMPY" {
        return Err(MatrixError::BadMagic);
    }
    let (major, minor) = (bytes[6], bytes[7]);
    let (hlen, start) = match major {
        1 if bytes.len() >= 10 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12),
        1..=3 => return Err(MatrixError::Truncated { expected: 12, present: bytes.len() as u64 }),
        _ => return Err(MatrixError::UnsupportedVersion { major, minor }),
    };
    if hlen > MAX_HEADER_BYTES {
        return Err(bad(format!("header length {hlen} is more than {MAX_HEADER_BYTES} bytes (a scan's header needs about a hundred)")));
    }
    if hlen > bytes.len() - start {
        return Err(bad(format!("header length {hlen} runs past the end of the {}-byte file", bytes.len())));
    }
    let header = &bytes[start..start + hlen];
    let dict = Lit { s: header, i: 0 }.dict()?;
    let get = |k: &str| dict.iter().find(|(key, _)| key == k).map(|(_, v)| v);
    let descr = match get("descr") {
        Some(Value::Str(s)) => s.clone(),
        Some(other) => return Err(MatrixError::WrongDtype { dtype: show_value(other), expected: "a plain numeric dtype" }),
        None => return Err(bad("no 'descr' key")),
    };
    let fortran = match get("fortran_order") {
        Some(Value::Bool(b)) => *b,
        Some(other) => return Err(bad(format!("'fortran_order' is {}, expected True or False", show_value(other)))),
        None => return Err(bad("no 'fortran_order' key")),
    };
    let shape = match get("shape") {
        Some(Value::Tuple(t)) => t
            .iter()
            .map(|v| match v {
                Value::Int(i) => Ok(*i),
                other => Err(bad(format!("shape entry {} is not an integer", show_value(other)))),
            })
            .collect::<Result<Vec<u64>, _>>()?,
        Some(other) => return Err(bad(format!("'shape' is {}, expected a tuple", show_value(other)))),
        None => return Err(bad("no 'shape' key")),
    };
    Ok(Npy { descr, fortran, shape, data: &bytes[start + hlen..] })
}

fn shape_text(shape: &[u64]) -> String {
    show_value(&Value::Tuple(shape.iter().map(|&i| Value::Int(i)).collect()))
}

/// Byte order marker: `<` little, `>` big, `=`/none native, `|` not applicable.
fn little_endian(marker: Option<char>) -> bool {
    match marker {
        Some('<') => true,
        Some('>') => false,
        _ => cfg!(target_endian = "little"),
    }
}

/// Checks that the shape's data fits in the file and that its samples (elements over
/// `channels`) are within the limit; returns the element count.
fn check_size(npy: &Npy, itemsize: u64, channels: u64, limits: &ReadLimits) -> Result<usize, MatrixError> {
    let n = npy.shape.iter().try_fold(1u64, |a, &d| a.checked_mul(d));
    let bytes = n.and_then(|n| n.checked_mul(itemsize)).filter(|&b| b <= isize::MAX as u64);
    let Some(bytes) = bytes else {
        return Err(MatrixError::TooLarge { shape: shape_text(&npy.shape) });
    };
    if bytes > npy.data.len() as u64 {
        return Err(MatrixError::Truncated { expected: bytes, present: npy.data.len() as u64 });
    }
    let n = n.unwrap_or(0);
    limits.check(LimitKind::Samples, || format!("header: shape {} has", shape_text(&npy.shape)), n / channels)?;
    Ok(n as usize)
}

/// The bytes of an NPY file up to the end of its data: the header is read first and a
/// declared sample count above the limit is refused before the data is read (from a
/// stream too). Anything the header parser would refuse is returned as read so far, for
/// the byte-level reader to report.
fn read_npy_file(mut input: Input, path: &Path, limits: &ReadLimits, channels: u64) -> Result<Vec<u8>, MatrixError> {
    let fail = |e: InputError| MatrixError::from_input(e, path);
    let span = {
        let b = input.head();
        match (b.get(..6), b.get(6)) {
            (Some(b"\x93NUMPY"), Some(1)) if b.len() >= 10 => Some(10 + u16::from_le_bytes([b[8], b[9]]) as u64),
            (Some(b"\x93NUMPY"), Some(2 | 3)) if b.len() >= 12 => Some(12 + (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as u64).min(MAX_HEADER_BYTES as u64 + 1)),
            _ => None,
        }
    };
    let Some(data_start) = span else { return Ok(input.head().to_vec()) };
    input.fill(data_start).map_err(fail)?;
    let Ok(npy) = parse_npy(input.head()) else { return Ok(input.head().to_vec()) };
    let code = npy.descr.trim_start_matches(['<', '>', '=', '|']);
    let itemsize = match code {
        "f8" | "i8" | "u8" => 8,
        "f4" | "i4" | "u4" => 4,
        "i2" | "u2" => 2,
        "u1" | "i1" | "b1" => 1,
        _ => return Ok(input.head().to_vec()),
    };
    let Some(n) = npy.shape.iter().try_fold(1u64, |a, &d| a.checked_mul(d)) else { return Ok(input.head().to_vec()) };
    let end = n.checked_mul(itemsize).and_then(|b| b.checked_add(data_start));
    let Some(end) = end else { return Ok(input.head().to_vec()) };
    // A regular file too short for its shape is reported as truncated (it is small anyway).
    if input.size().is_none_or(|size| size >= end) {
        limits.check(LimitKind::Samples, || format!("header: shape {} has", shape_text(&npy.shape)), n / channels).map_err(|e| MatrixError::from(e).in_file(path, "read"))?;
    }
    input.read_at_most(end).map_err(fail)
}

/// A dtype string split into its byte-order marker and its type code (`'<f8'` → `('<', "f8")`).
fn split_descr(d: &str) -> (Option<char>, &str) {
    match d.chars().next() {
        Some(c @ ('<' | '>' | '=' | '|')) => (Some(c), &d[1..]),
        _ => (None, d),
    }
}

/// Parses a 2-D float NPY file (`f4` or `f8`, any byte order; Fortran order is
/// transposed to row-major). Trailing bytes after the data are ignored, as numpy does.
pub fn read_npy_bytes(bytes: &[u8]) -> Result<Matrix, MatrixError> {
    read_npy_bytes_with(bytes, &ReadLimits::default())
}

/// [`read_npy_bytes`] with explicit limits.
pub fn read_npy_bytes_with(bytes: &[u8], limits: &ReadLimits) -> Result<Matrix, MatrixError> {
    let npy = parse_npy(bytes)?;
    let d = npy.descr.as_str();
    let (marker, code) = split_descr(d);
    let itemsize = match code {
        "f4" => 4,
        "f8" => 8,
        _ => return Err(MatrixError::WrongDtype { dtype: format!("'{d}'"), expected: "'<f4', '>f4', '<f8' or '>f8'" }),
    };
    if npy.shape.len() != 2 {
        return Err(MatrixError::BadShape { shape: shape_text(&npy.shape), expected: "2-D (rows, cols)" });
    }
    let (rows, cols) = (npy.shape[0], npy.shape[1]);
    if rows == 0 || cols == 0 {
        return Err(MatrixError::EmptyMatrix { rows: rows as usize, cols: cols as usize });
    }
    let n = check_size(&npy, itemsize, 1, limits)?;
    let (rows, cols) = (rows as usize, cols as usize);
    let le = little_endian(marker);
    let raw = &npy.data[..n * itemsize as usize];
    let mut data: Vec<f64> = if itemsize == 8 {
        raw.chunks_exact(8)
            .map(|c| {
                let b: [u8; 8] = c.try_into().unwrap();
                if le { f64::from_le_bytes(b) } else { f64::from_be_bytes(b) }
            })
            .collect()
    } else {
        raw.chunks_exact(4)
            .map(|c| {
                let b: [u8; 4] = c.try_into().unwrap();
                (if le { f32::from_le_bytes(b) } else { f32::from_be_bytes(b) }) as f64
            })
            .collect()
    };
    if npy.fortran {
        data = transpose_from_fortran(&data, rows, cols);
    }
    Ok(Matrix { rows, cols, data })
}

/// Column-major `src` (element (i,j) at `j*rows + i`) to row-major.
fn transpose_from_fortran<T: Copy>(src: &[T], rows: usize, cols: usize) -> Vec<T> {
    let mut out = Vec::with_capacity(src.len());
    for i in 0..rows {
        for j in 0..cols {
            out.push(src[j * rows + i]);
        }
    }
    out
}

/// Reads a 2-D float NPY file with the default limits.
pub fn read_npy(path: &Path) -> Result<Matrix, MatrixError> {
    read_npy_with(path, &ReadLimits::default())
}

/// Reads a 2-D float NPY file.
pub fn read_npy_with(path: &Path, limits: &ReadLimits) -> Result<Matrix, MatrixError> {
    let input = Input::open(path, limits).map_err(|e| MatrixError::from_input(e, path))?;
    read_npy_input(input, path, limits)
}

/// [`read_npy_with`] on an opened input.
pub(crate) fn read_npy_input(input: Input, path: &Path, limits: &ReadLimits) -> Result<Matrix, MatrixError> {
    let bytes = read_npy_file(input, path, limits, 1)?;
    read_npy_bytes_with(&bytes, limits).map_err(|e| e.in_file(path, "read"))
}

/// Parses a `(rows, cols, 3)` uint8 NPY colour image into row-major RGB triples.
pub fn read_npy_rgb_bytes(bytes: &[u8]) -> Result<(usize, usize, Vec<[u8; 3]>), MatrixError> {
    read_npy_rgb_bytes_with(bytes, &ReadLimits::default())
}

/// [`read_npy_rgb_bytes`] with explicit limits (`max_samples` counts pixels).
pub fn read_npy_rgb_bytes_with(bytes: &[u8], limits: &ReadLimits) -> Result<(usize, usize, Vec<[u8; 3]>), MatrixError> {
    let npy = parse_npy(bytes)?;
    if !matches!(npy.descr.as_str(), "|u1" | "<u1" | ">u1" | "=u1" | "u1") {
        return Err(MatrixError::WrongDtype { dtype: format!("'{}'", npy.descr), expected: "'|u1' (uint8)" });
    }
    if npy.shape.len() != 3 || npy.shape[2] != 3 {
        return Err(MatrixError::BadShape { shape: shape_text(&npy.shape), expected: "(rows, cols, 3)" });
    }
    let (rows, cols) = (npy.shape[0], npy.shape[1]);
    if rows == 0 || cols == 0 {
        return Err(MatrixError::EmptyMatrix { rows: rows as usize, cols: cols as usize });
    }
    let n = check_size(&npy, 1, 3, limits)?;
    let (rows, cols) = (rows as usize, cols as usize);
    let raw = &npy.data[..n];
    let px = if npy.fortran {
        // (i, j, k) lives at i + j*rows + k*rows*cols.
        let plane = rows * cols;
        let mut out = Vec::with_capacity(plane);
        for i in 0..rows {
            for j in 0..cols {
                let o = i + j * rows;
                out.push([raw[o], raw[o + plane], raw[o + 2 * plane]]);
            }
        }
        out
    } else {
        raw.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
    };
    Ok((rows, cols, px))
}

/// Reads a `(rows, cols, 3)` uint8 NPY colour image (e.g. a scan's texture).
pub fn read_npy_rgb(path: &Path) -> Result<(usize, usize, Vec<[u8; 3]>), MatrixError> {
    read_npy_rgb_with(path, &ReadLimits::default())
}

/// [`read_npy_rgb`] with explicit limits.
pub fn read_npy_rgb_with(path: &Path, limits: &ReadLimits) -> Result<(usize, usize, Vec<[u8; 3]>), MatrixError> {
    let input = Input::open(path, limits).map_err(|e| MatrixError::from_input(e, path))?;
    let bytes = read_npy_file(input, path, limits, 3)?;
    read_npy_rgb_bytes_with(&bytes, limits).map_err(|e| e.in_file(path, "read"))
}

/// Writes `m` as NPY v1.0 (`'<f8'`, C order) to a stream. The header is padded with
/// spaces and a newline so the data starts on a 64-byte boundary, as numpy does.
pub fn write_npy_to(w: &mut dyn Write, m: &Matrix) -> Result<(), MatrixError> {
    if m.data.len() != m.rows.saturating_mul(m.cols) {
        return Err(MatrixError::InvalidMatrix { reason: format!("it has {} values for shape {}×{}", m.data.len(), m.rows, m.cols) });
    }
    if m.rows == 0 || m.cols == 0 {
        return Err(MatrixError::InvalidMatrix { reason: format!("empty matrix {}×{}", m.rows, m.cols) });
    }
    write_header(w, "<f8", &format!("({}, {})", m.rows, m.cols))?;
    let mut buf = Vec::with_capacity(8 * 1024);
    for chunk in m.data.chunks(1024) {
        buf.clear();
        for x in chunk {
            buf.extend_from_slice(&x.to_le_bytes());
        }
        w.write_all(&buf)?;
    }
    Ok(())
}

/// Writes a `(rows, cols)` uint8 NPY matrix (status masks, label maps) to a stream.
pub fn write_npy_u8_to(w: &mut dyn Write, rows: usize, cols: usize, data: &[u8]) -> Result<(), MatrixError> {
    if data.len() != rows.saturating_mul(cols) || rows == 0 || cols == 0 {
        return Err(MatrixError::InvalidMatrix { reason: format!("{} values for shape {rows}×{cols}", data.len()) });
    }
    write_header(w, "|u1", &format!("({rows}, {cols})"))?;
    w.write_all(data)?;
    Ok(())
}

/// Writes `m` as NPY atomically (no file is left on error).
pub fn write_npy(path: &Path, m: &Matrix) -> Result<(), MatrixError> {
    write_atomic(path, |w| write_npy_to(w, m)).map_err(|e| e.in_file(path, "write"))
}

/// Writes a version 1.0 NPY header for C-order data of `descr` (e.g. `<f8`, `|u1`) and
/// `shape` (a Python tuple such as `(512, 512)`), padded to 64 bytes as numpy does.
pub(crate) fn write_header(w: &mut dyn Write, descr: &str, shape: &str) -> std::io::Result<()> {
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    w.write_all(b"\x93NUMPY\x01\x00")?;
    w.write_all(&(header.len() as u16).to_le_bytes())?;
    w.write_all(header.as_bytes())
}

/// A 2-D label map (`mixed` meshing regions): any integer or boolean dtype, or float; values
/// are returned as f64 for the caller to interpret.
pub fn read_npy_labels_bytes(bytes: &[u8]) -> Result<Matrix, MatrixError> {
    read_npy_labels_bytes_with(bytes, &ReadLimits::default())
}

/// [`read_npy_labels_bytes`] with explicit limits.
pub fn read_npy_labels_bytes_with(bytes: &[u8], limits: &ReadLimits) -> Result<Matrix, MatrixError> {
    let npy = parse_npy(bytes)?;
    let d = npy.descr.as_str();
    let (marker, code) = split_descr(d);
    if matches!(code, "f4" | "f8") {
        return read_npy_bytes_with(bytes, limits);
    }
    let (itemsize, signed) = match code {
        "b1" | "u1" => (1, false),
        "i1" => (1, true),
        "u2" => (2, false),
        "i2" => (2, true),
        "u4" => (4, false),
        "i4" => (4, true),
        "u8" => (8, false),
        "i8" => (8, true),
        _ => return Err(MatrixError::WrongDtype { dtype: format!("'{d}'"), expected: "an integer, boolean or float dtype" }),
    };
    if npy.shape.len() != 2 {
        return Err(MatrixError::BadShape { shape: shape_text(&npy.shape), expected: "2-D (rows, cols)" });
    }
    let (rows, cols) = (npy.shape[0] as usize, npy.shape[1] as usize);
    if rows == 0 || cols == 0 {
        return Err(MatrixError::EmptyMatrix { rows, cols });
    }
    let n = check_size(&npy, itemsize as u64, 1, limits)?;
    let le = little_endian(marker);
    let raw = &npy.data[..n * itemsize];
    let mut data: Vec<f64> = raw
        .chunks_exact(itemsize)
        .map(|c| {
            let mut b = [0u8; 8];
            if le {
                b[..itemsize].copy_from_slice(c);
            } else {
                for (k, &x) in c.iter().rev().enumerate() {
                    b[k] = x;
                }
            }
            let u = u64::from_le_bytes(b);
            if signed {
                let shift = 64 - 8 * itemsize as u32;
                (((u << shift) as i64) >> shift) as f64
            } else {
                u as f64
            }
        })
        .collect();
    if npy.fortran {
        data = transpose_from_fortran(&data, rows, cols);
    }
    Ok(Matrix { rows, cols, data })
}

/// Reads a 2-D label map (see [`read_npy_labels_bytes`]) through the limits.
pub fn read_npy_labels_with(path: &Path, limits: &ReadLimits) -> Result<Matrix, MatrixError> {
    let input = Input::open(path, limits).map_err(|e| MatrixError::from_input(e, path))?;
    let bytes = read_npy_file(input, path, limits, 1)?;
    read_npy_labels_bytes_with(&bytes, limits).map_err(|e| e.in_file(path, "read"))
}

/// A 2-D float NPY file read a band of rows at a time, for scans larger than memory: the
/// header is parsed on open, rows are fetched with positional reads (`pread`) as the streamed
/// reconstruction asks for them, so memory stays the band's, whatever the file's size. (A
/// memory map would do the same work, but its pages count against the process's resident set
/// as they are touched: 2.4 GB for a 600 M-sample float32 scan.)
#[derive(Debug)]
pub struct NpyRows {
    file: std::fs::File,
    offset: u64,
    rows: usize,
    cols: usize,
    itemsize: usize,
    little: bool,
}

impl NpyRows {
    /// Opens `path` and parses its header: `f4` or `f8` (either byte order), 2-D, C order.
    /// Fortran order is refused (its rows are not contiguous): read it in memory instead.
    pub fn open(path: &Path) -> Result<Self, MatrixError> {
        use std::io::Read;
        let fail = |error: std::io::Error| MatrixError::Io { path: path.to_path_buf(), op: "read", error };
        let mut file = std::fs::File::open(path).map_err(fail)?;
        let size = file.metadata().map_err(fail)?.len();
        let mut head = vec![0u8; (12 + MAX_HEADER_BYTES).min(size as usize)];
        file.read_exact(&mut head).map_err(fail)?;
        let in_file = |e: MatrixError| e.in_file(path, "read");
        let npy = parse_npy(&head).map_err(in_file)?;
        let (marker, code) = split_descr(&npy.descr);
        let itemsize = match code {
            "f4" => 4,
            "f8" => 8,
            _ => return Err(in_file(MatrixError::WrongDtype { dtype: format!("'{}'", npy.descr), expected: "'<f4', '>f4', '<f8' or '>f8'" })),
        };
        if npy.shape.len() != 2 {
            return Err(in_file(MatrixError::BadShape { shape: shape_text(&npy.shape), expected: "2-D (rows, cols)" }));
        }
        if npy.fortran {
            return Err(in_file(bad("Fortran (column-major) order: rows are not contiguous, so it is not streamed (read it in memory, or save it in C order)")));
        }
        let (rows, cols) = (npy.shape[0] as usize, npy.shape[1] as usize);
        if rows == 0 || cols == 0 {
            return Err(in_file(MatrixError::EmptyMatrix { rows, cols }));
        }
        let offset = (head.len() - npy.data.len()) as u64;
        let need = (rows as u64).checked_mul(cols as u64).and_then(|n| n.checked_mul(itemsize as u64)).and_then(|b| b.checked_add(offset));
        match need {
            Some(end) if end <= size => {}
            Some(end) => return Err(in_file(MatrixError::Truncated { expected: end - offset, present: size.saturating_sub(offset) })),
            None => return Err(in_file(MatrixError::TooLarge { shape: shape_text(&npy.shape) })),
        }
        Ok(NpyRows { file, offset, rows, cols, itemsize, little: little_endian(marker) })
    }
}

impl crate::scan::rows::RowSource for NpyRows {
    fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
    fn read_rows(&self, first: usize, out: &mut [f64]) -> Result<(), crate::scan::rows::RowError> {
        use crate::scan::rows::RowError;
        use std::os::unix::fs::FileExt;
        let n = out.len();
        if n % self.cols != 0 || first + n / self.cols > self.rows {
            return Err(RowError::Range { first, len: n, rows: self.rows, cols: self.cols });
        }
        // Through a small buffer on the stack, a piece at a time: no allocation per read.
        let mut raw = [0u8; 1 << 15];
        let per = raw.len() / self.itemsize;
        let mut at = self.offset + (first * self.cols * self.itemsize) as u64;
        for piece in out.chunks_mut(per) {
            let bytes = &mut raw[..piece.len() * self.itemsize];
            self.file.read_exact_at(bytes, at).map_err(|e| RowError::Io(format!("reading rows {first}..{}: {e}", first + n / self.cols)))?;
            at += bytes.len() as u64;
            match (self.itemsize, self.little) {
                (8, true) => bytes.chunks_exact(8).zip(piece.iter_mut()).for_each(|(c, o)| *o = f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))),
                (8, false) => bytes.chunks_exact(8).zip(piece.iter_mut()).for_each(|(c, o)| *o = f64::from_be_bytes(c.try_into().unwrap_or([0; 8]))),
                (_, true) => bytes.chunks_exact(4).zip(piece.iter_mut()).for_each(|(c, o)| *o = f32::from_le_bytes(c.try_into().unwrap_or([0; 4])) as f64),
                (_, false) => bytes.chunks_exact(4).zip(piece.iter_mut()).for_each(|(c, o)| *o = f32::from_be_bytes(c.try_into().unwrap_or([0; 4])) as f64),
            }
        }
        Ok(())
    }
}
