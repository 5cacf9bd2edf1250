//! Resource limits of every reader, so that a small hostile file (a PNG declaring
//! 16384×16384, a PLY header claiming a billion faces) or an endless stream (`/dev/zero`, a
//! FIFO) is refused in milliseconds instead of exhausting memory.
//!
//! Declared sizes (NPY shape, PNG/TIFF dimensions, Cyberware `NLT × NLG`, PLY/OFF element
//! counts, PCD `POINTS`, binary STL triangle count) are checked against [`ReadLimits`] before
//! anything is allocated; what no header declares (text matrices, OBJ, XYZ, tristrips) is
//! counted while reading. Inputs are read through a byte cap: a regular file larger than
//! [`ReadLimits::max_bytes`] is refused from its size alone, a stream one byte past it.

use std::fmt;
use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

/// One binary mebi (2^20), for the defaults below.
const MI: u64 = 1 << 20;

/// How much of each input the readers may take. Every limit is an upper bound on what one
/// file may make a reader hold; raising one is always safe, it only costs memory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReadLimits {
    /// Most bytes read from one input file (`--max-bytes`). Default 512 MiB: a binary STL of
    /// a scan at the sample limit (8 M triangles, 420 MB) still reads, and an endless stream
    /// is cut off there.
    pub max_bytes: u64,
    /// Most samples (rows × cols) of a scan, decoded or binned (`--max-samples`). Default
    /// 4 Mi = 2048 × 2048 (fran is 512 × 512). Reconstruction costs about 230 bytes of memory
    /// per sample (0.95 GB peak and a 420 MB binary STL at the limit, measured), so a small
    /// hostile image cannot turn into a multi-gigabyte run; large scanners raise it.
    pub max_samples: u64,
    /// Most vertices of a mesh or points of a point cloud (`--max-vertices`). Default 16 Mi,
    /// four times what a scan at the sample limit reconstructs to.
    pub max_vertices: u64,
    /// Most faces of a mesh, tristrips decoded (`--max-faces`). Default 16 Mi, twice the
    /// triangles of a scan at the sample limit (`check` needs about 145 bytes per face).
    pub max_faces: u64,
}

impl Default for ReadLimits {
    fn default() -> Self {
        ReadLimits { max_bytes: 512 * MI, max_samples: 4 * MI, max_vertices: 16 * MI, max_faces: 16 * MI }
    }
}

/// Which limit was exceeded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LimitKind {
    Bytes,
    Samples,
    Vertices,
    Faces,
}

impl LimitKind {
    /// The unit counted, plural (`bytes`, `samples`, …).
    pub fn unit(self) -> &'static str {
        match self {
            LimitKind::Bytes => "bytes",
            LimitKind::Samples => "samples",
            LimitKind::Vertices => "vertices",
            LimitKind::Faces => "faces",
        }
    }
    /// The command-line flag that raises this limit.
    pub fn flag(self) -> &'static str {
        match self {
            LimitKind::Bytes => "--max-bytes",
            LimitKind::Samples => "--max-samples",
            LimitKind::Vertices => "--max-vertices",
            LimitKind::Faces => "--max-faces",
        }
    }
}

/// A declared or counted size above its limit (an input error: the file is refused).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct LimitError {
    /// The limit exceeded.
    pub kind: LimitKind,
    /// What has the size, e.g. `image 16384×16384` or `header declares`.
    pub what: String,
    /// The size, or `None` when counting stopped at the limit (streams, text).
    pub value: Option<u64>,
    /// The limit.
    pub max: u64,
}

impl fmt::Display for LimitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let unit = self.kind.unit();
        match self.value {
            Some(v) => write!(f, "{} {v} {unit}, more than the limit of {} (raise it with {})", self.what, self.max, self.kind.flag()),
            None => write!(f, "{} more than {} {unit}, the limit (raise it with {})", self.what, self.max, self.kind.flag()),
        }
    }
}

impl ReadLimits {
    /// The limit of `kind`.
    pub fn get(&self, kind: LimitKind) -> u64 {
        match kind {
            LimitKind::Bytes => self.max_bytes,
            LimitKind::Samples => self.max_samples,
            LimitKind::Vertices => self.max_vertices,
            LimitKind::Faces => self.max_faces,
        }
    }
    /// `Ok` when `value ≤` the limit of `kind`; else the error naming `what` (e.g. `image
    /// 16384×16384 has`), the value and the limit.
    pub fn check(&self, kind: LimitKind, what: impl FnOnce() -> String, value: u64) -> Result<(), LimitError> {
        let max = self.get(kind);
        if value > max {
            return Err(LimitError { kind, what: what(), value: Some(value), max });
        }
        Ok(())
    }
    /// [`ReadLimits::check`] of a `rows × cols` grid against `max_samples` (the product
    /// saturates, so absurd dimensions are refused rather than wrapped).
    pub fn check_grid(&self, what: &str, rows: u64, cols: u64) -> Result<(), LimitError> {
        self.check(LimitKind::Samples, || format!("{what} {rows}×{cols} has"), rows.saturating_mul(cols))
    }
    /// The error for a count that went past the limit of `kind` while reading.
    pub fn exceeded(&self, kind: LimitKind, what: impl Into<String>) -> LimitError {
        LimitError { kind, what: what.into(), value: None, max: self.get(kind) }
    }
}

/// Parses a count for a limit flag: a non-negative integer, optionally with a binary suffix
/// `K`, `M` or `G` (× 2^10, 2^20, 2^30; `Ki`/`Mi`/`Gi` and a trailing `B` are accepted too),
/// e.g. `600M`, `2Gi`, `1048576`.
pub fn parse_count(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let t = t.strip_suffix(['B', 'b']).unwrap_or(t);
    let t = t.strip_suffix(['i', 'I']).unwrap_or(t);
    let (digits, shift) = match t.char_indices().last() {
        Some((k, 'k' | 'K')) => (&t[..k], 10),
        Some((k, 'm' | 'M')) => (&t[..k], 20),
        Some((k, 'g' | 'G')) => (&t[..k], 30),
        _ => (t, 0),
    };
    let n: u64 = digits.trim().parse().map_err(|_| format!("'{text}' is not a count (an integer, optionally with K, M or G)"))?;
    n.checked_mul(1u64 << shift).ok_or_else(|| format!("'{text}' is too large"))
}

/// How many bytes of a file are read first to recognise its format.
pub(crate) const HEAD_BYTES: usize = 64 * 1024;

/// A reader failure: the operating system's, or a limit.
#[derive(Debug)]
pub(crate) enum InputError {
    Io(std::io::Error),
    Limit(LimitError),
}

impl From<std::io::Error> for InputError {
    fn from(e: std::io::Error) -> Self {
        // A limit hit inside a capped stream travels as an io::Error; unwrap it again.
        match e.get_ref().and_then(|inner| inner.downcast_ref::<LimitError>()) {
            Some(l) => InputError::Limit(l.clone()),
            None => InputError::Io(e),
        }
    }
}

impl From<LimitError> for InputError {
    fn from(e: LimitError) -> Self {
        InputError::Limit(e)
    }
}

/// A reader over a capped source that fails (with a [`LimitError`] inside the `io::Error`)
/// as soon as more than `max` bytes have come through.
pub(crate) struct Capped<R> {
    inner: R,
    left: u64,
    max: u64,
}

impl<R: Read> Capped<R> {
    pub(crate) fn new(inner: R, max: u64) -> Self {
        Capped { inner, left: max, max }
    }
}

impl<R: Read> Read for Capped<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        // Ask for one byte more than may come, to see whether the input goes on.
        let want = (buf.len() as u64).min(self.left.saturating_add(1)) as usize;
        let n = self.inner.read(&mut buf[..want])?;
        if n as u64 > self.left {
            let e = LimitError { kind: LimitKind::Bytes, what: "input has".into(), value: None, max: self.max };
            return Err(std::io::Error::other(e));
        }
        self.left -= n as u64;
        Ok(n)
    }
}

/// An opened input file: the first bytes (for format recognition) and the rest, read
/// through the byte cap. Reading head and rest from one handle matters for FIFOs, whose
/// bytes can be read only once.
pub(crate) struct Input {
    head: Vec<u8>,
    rest: Capped<Box<dyn Read>>,
    /// The size of a regular file (`None` for streams).
    size: Option<u64>,
    done: bool,
}

impl Input {
    /// Opens `path`, refuses a regular file larger than `max_bytes`, reads the head.
    pub(crate) fn open(path: &Path, limits: &ReadLimits) -> Result<Input, InputError> {
        let file = File::open(path)?;
        let meta = file.metadata()?;
        let size = meta.is_file().then_some(meta.len());
        if let Some(s) = size {
            limits.check(LimitKind::Bytes, || "file has".into(), s)?;
        }
        let mut input = Input { head: Vec::new(), rest: Capped::new(Box::new(file), limits.max_bytes), size, done: false };
        input.fill(HEAD_BYTES as u64)?;
        Ok(input)
    }

    /// Standard input as a stream (through the byte cap), its head read.
    pub(crate) fn stdin(limits: &ReadLimits) -> Result<Input, InputError> {
        let mut input = Input { head: Vec::new(), rest: Capped::new(Box::new(std::io::stdin()), limits.max_bytes), size: None, done: false };
        input.fill(HEAD_BYTES as u64)?;
        Ok(input)
    }

    /// The bytes read so far (at least the head, unless the file is shorter).
    pub(crate) fn head(&self) -> &[u8] {
        &self.head
    }

    /// The size of a regular file; `None` for a stream.
    pub(crate) fn size(&self) -> Option<u64> {
        self.size
    }

    /// Reads on until at least `n` bytes are held or the input ends.
    pub(crate) fn fill(&mut self, n: u64) -> Result<(), InputError> {
        if self.done || self.head.len() as u64 >= n {
            return Ok(());
        }
        let want = n - self.head.len() as u64;
        let got = (&mut self.rest).take(want).read_to_end(&mut self.head)? as u64;
        if got < want {
            self.done = true;
        }
        Ok(())
    }

    /// The whole input (through the byte cap).
    pub(crate) fn read_all(mut self) -> Result<Vec<u8>, InputError> {
        if let Some(s) = self.size {
            self.head.reserve_exact((s as usize).saturating_sub(self.head.len()));
        }
        if !self.done {
            self.rest.read_to_end(&mut self.head)?;
        }
        Ok(self.head)
    }

    /// At most `n` bytes of the input: for formats whose header says how long they are, so
    /// that a stream is not read past what the data can need.
    pub(crate) fn read_at_most(mut self, n: u64) -> Result<Vec<u8>, InputError> {
        self.fill(n)?;
        let mut b = self.head;
        b.truncate(n.min(usize::MAX as u64) as usize);
        Ok(b)
    }

    /// A buffered reader over the whole input (head first), for streaming parsers.
    pub(crate) fn into_reader(self) -> impl BufRead {
        let rest: Box<dyn Read> = if self.done { Box::new(std::io::empty()) } else { Box::new(self.rest) };
        BufReader::with_capacity(HEAD_BYTES, std::io::Cursor::new(self.head).chain(rest))
    }
}

/// The UTF-8 byte order mark some editors put at the start of text files.
pub(crate) const BOM: &[u8] = b"\xEF\xBB\xBF";

/// `bytes` without a leading UTF-8 byte order mark.
pub(crate) fn strip_bom(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix(BOM).unwrap_or(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_with_suffixes() {
        assert_eq!(parse_count("1048576"), Ok(1 << 20));
        assert_eq!(parse_count("600M"), Ok(600 << 20));
        assert_eq!(parse_count("2Gi"), Ok(2 << 30));
        assert_eq!(parse_count("512MiB"), Ok(512 << 20));
        assert_eq!(parse_count("16k"), Ok(16 << 10));
        assert!(parse_count("-1").is_err() && parse_count("x").is_err() && parse_count("").is_err());
        assert!(parse_count("99999999999999G").unwrap_err().contains("too large"));
    }

    #[test]
    fn messages_name_value_limit_and_flag() {
        let l = ReadLimits::default();
        let e = l.check_grid("image", 16384, 16384).unwrap_err();
        assert_eq!(e.to_string(), "image 16384×16384 has 268435456 samples, more than the limit of 4194304 (raise it with --max-samples)");
        assert!(l.check_grid("image", 2048, 2048).is_ok());
        assert!(l.check_grid("image", u64::MAX, 3).is_err());
        let e = l.exceeded(LimitKind::Faces, "tristrips give");
        assert_eq!(e.to_string(), "tristrips give more than 16777216 faces, the limit (raise it with --max-faces)");
    }

    #[test]
    fn capped_reader_stops_one_byte_past_the_limit() {
        let mut out = Vec::new();
        let e = Capped::new(std::io::repeat(0), 1000).read_to_end(&mut out).unwrap_err();
        assert!(out.len() <= 1000);
        assert!(matches!(InputError::from(e), InputError::Limit(LimitError { kind: LimitKind::Bytes, max: 1000, .. })));
        let mut out = Vec::new();
        Capped::new(&[1u8; 1000][..], 1000).read_to_end(&mut out).unwrap();
        assert_eq!(out.len(), 1000);
    }

    #[test]
    fn inputs_read_head_then_rest_once() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.bin");
        let data: Vec<u8> = (0..200_000u32).map(|i| i as u8).collect();
        std::fs::write(&p, &data).unwrap();
        let i = Input::open(&p, &ReadLimits::default()).unwrap();
        assert_eq!(i.head().len(), HEAD_BYTES);
        assert_eq!(i.size(), Some(200_000));
        assert_eq!(i.read_all().unwrap(), data);
        let mut r = Vec::new();
        Input::open(&p, &ReadLimits::default()).unwrap().into_reader().read_to_end(&mut r).unwrap();
        assert_eq!(r, data);
        assert_eq!(Input::open(&p, &ReadLimits::default()).unwrap().read_at_most(10).unwrap(), &data[..10]);
        let small = ReadLimits { max_bytes: 1000, ..ReadLimits::default() };
        assert!(matches!(Input::open(&p, &small), Err(InputError::Limit(LimitError { value: Some(200_000), .. }))));
        assert!(matches!(Input::open(dir.path(), &small), Err(InputError::Io(_))));
    }
}
