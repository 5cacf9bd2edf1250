//! Cyberware "echo" range images (`.cyb`, or extension-less files that start with
//! `Cyberware Digitizer Data`).
//!
//! **Layout.** A portable ASCII header of `KEY=VALUE` lines that ends with the line `DATA=`,
//! then `NLG × NLT` big-endian `int16`, one longitude (angle) column of `NLT` latitudes
//! (heights) after another. Radius in µm = `value << RSHIFT`; `-32768` marks a void.
//! `LTINCR` is the height step in µm, `LGINCR` the angle step in µrad; `LTMIN..=LTMAX`,
//! `LGMIN..=LGMAX` is the data window (inclusive).
//!
//! **Orientation.** Latitude 0 is the bottom (on `fran_cut` the chin is at low latitudes,
//! the crown at high ones, and VTK's reader also puts `y = lt · LTINCR` upward), so scan row
//! `i` is latitude `i` unchanged and z grows upward. Cyberware's longitude turns clockwise
//! seen from above unless the header says `THETA_RIGHTHAND` (VTK places longitude θ at
//! `x = r sin θ, z = −r cos θ` with `y` up, which is clockwise), while orgmesh's θ turns
//! counter-clockwise about +z; so columns are reversed (`j = last − lg`) to keep the object
//! un-mirrored, and `theta0` is set so every sample keeps its true angle.
//!
//! **Other keys.** `SPACE` must be `CYLINDRICAL` (or absent); `INSIDE_OUT` (an inner
//! surface) is refused. `COLOR` only says a separate colour file exists, so its value is
//! recorded in [`CyberwareHeader::color`] and no colour is loaded. `FILLED` is recorded
//! (Cyberware's own fill flag; the samples are taken as they are). `RMIN`/`RMAX`, `SCALE`,
//! `RPROP`, `NAME`, `DATE` and unknown keys are recorded or ignored, never used.
//!
//! **Binary header.** Older files start with a raw C structure (data offset 114, 122 or 128
//! in bytes 4..8) whose field packing depended on the writing machine; no published byte
//! layout exists, so it is refused with [`CyberwareError::BinaryHeader`].

use super::limits::{Input, InputError, LimitError, ReadLimits};
use super::npy::Matrix;
use super::scan_file::MetaPatch;
use std::path::{Path, PathBuf};

/// The first line of every portable Cyberware file.
pub const MAGIC: &[u8] = b"Cyberware Digitizer Data";
/// The line that ends the header.
const DATA_LINE: &[u8] = b"DATA=";
/// Cyberware's own readers look for the header end in the first 4096 bytes.
const MAX_HEADER: usize = 4096;
/// The void marker.
pub const VOID: i16 = i16::MIN;

/// Reading options.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CyberwareOptions {
    /// Crop to the header's window `LTMIN..=LTMAX × LGMIN..=LGMAX` (a sector). Default false:
    /// the whole `NLT × NLG` image, a full turn.
    pub window: bool,
}

/// The header values that matter (all as written in the file).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CyberwareHeader {
    /// Latitudes (heights), rows.
    pub nlt: usize,
    /// Longitudes (angles), columns.
    pub nlg: usize,
    /// Height step, µm.
    pub ltincr: i64,
    /// Angle step, µrad.
    pub lgincr: i64,
    /// Radius shift.
    pub rshift: u32,
    /// Window, inclusive (defaults: the whole image).
    pub ltmin: usize,
    pub ltmax: usize,
    pub lgmin: usize,
    pub lgmax: usize,
    /// `RMIN`, `RMAX` in µm when given (informational).
    pub rmin: Option<i64>,
    pub rmax: Option<i64>,
    /// `COLOR=` value when present (a separate colour file exists; not loaded).
    pub color: Option<String>,
    /// `FILLED=` present and not 0.
    pub filled: bool,
    /// `THETA_RIGHTHAND` present: longitude turns counter-clockwise, columns are not reversed.
    pub theta_righthand: bool,
    /// `NAME=` value.
    pub name: Option<String>,
    /// Byte offset of the data.
    pub data_offset: usize,
}

/// A decoded Cyberware file.
#[derive(Clone, Debug)]
pub struct CyberwareScan {
    /// The header.
    pub header: CyberwareHeader,
    /// Radii in mm (NaN = void), rows = latitudes, columns = longitudes (see the module doc
    /// for the column order).
    pub matrix: Matrix,
    /// Placement from the header: steps, `theta0`, `z0`, units "mm".
    pub meta: MetaPatch,
    /// Void samples.
    pub voids: usize,
}

/// Errors of the Cyberware reader; content variants name the header line or data place.
#[derive(Debug, thiserror::Error)]
pub enum CyberwareError {
    /// The file cannot be read.
    #[error("cannot read {}: {error}", .path.display())]
    Io { path: PathBuf, error: std::io::Error },
    /// A content error, with the file it was found in.
    #[error("{}{}{error}", .path.display(), if matches!(**.error, CyberwareError::Limit(_)) { ": " } else { " " })]
    InFile { path: PathBuf, error: Box<CyberwareError> },
    /// The first line is not the magic.
    #[error("line 1: does not start with \"Cyberware Digitizer Data\" (not a Cyberware file)")]
    NotCyberware,
    /// The old binary header.
    #[error("header: the old binary Cyberware header (data offset {offset}) is not supported, its layout depends on the machine that wrote it; convert the file to the portable ASCII header")]
    BinaryHeader { offset: u32 },
    /// No `DATA=` line in the first 4096 bytes.
    #[error("header: no line \"DATA=\" in the first {MAX_HEADER} bytes (header unterminated or file truncated)")]
    NoDataLine,
    /// A header line that is not `KEY=VALUE`.
    #[error("header line {line}: {text:?} is not KEY=VALUE")]
    BadLine { line: usize, text: String },
    /// A mandatory key is absent.
    #[error("header: mandatory key {key} is missing")]
    MissingKey { key: &'static str },
    /// A value that is not what the key needs.
    #[error("header line {line}: {key}={value:?} is not {expected}")]
    BadValue { line: usize, key: &'static str, value: String, expected: &'static str },
    /// `SPACE` other than `CYLINDRICAL`.
    #[error("header line {line}: SPACE={value} is not supported (only CYLINDRICAL)")]
    UnsupportedSpace { line: usize, value: String },
    /// `INSIDE_OUT` set.
    #[error("header line {line}: INSIDE_OUT scans (an inner surface) are not supported")]
    InsideOut { line: usize },
    /// A window limit outside the image or min > max.
    #[error("header: window {axis}MIN={min}..{axis}MAX={max} does not lie in 0..{n}")]
    BadWindow { axis: &'static str, min: i64, max: i64, n: usize },
    /// Less data than `NLG × NLT × 2` bytes.
    #[error("data: truncated, NLG×NLT = {samples} samples need {expected} bytes after the header but only {present} are present")]
    Truncated { samples: usize, expected: usize, present: usize },
    /// More samples than [`ReadLimits::max_samples`] (or a file larger than `max_bytes`).
    #[error(transparent)]
    Limit(#[from] LimitError),
}

impl CyberwareError {
    /// Attaches the file name to a content error.
    pub fn in_file(self, path: &Path) -> CyberwareError {
        match self {
            e @ (CyberwareError::Io { .. } | CyberwareError::InFile { .. }) => e,
            e => CyberwareError::InFile { path: path.to_path_buf(), error: Box::new(e) },
        }
    }
}

/// True when `bytes` start like a Cyberware file (portable header, or the binary header's
/// offset word).
pub fn sniff(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC) || binary_offset(bytes).is_some()
}

/// The data offset of an old binary header: bytes 4..8, big-endian, one of 114/122/128
/// (the struct sizes Cyberware's own `cyread` accepts).
fn binary_offset(bytes: &[u8]) -> Option<u32> {
    let w: [u8; 4] = bytes.get(4..8)?.try_into().ok()?;
    let off = u32::from_be_bytes(w);
    ([114, 122, 128].contains(&off) && bytes.len() >= off as usize).then_some(off)
}

/// Reads a Cyberware file with the default limits.
pub fn read_cyberware(path: &Path, opts: &CyberwareOptions) -> Result<CyberwareScan, CyberwareError> {
    read_cyberware_with(path, opts, &ReadLimits::default())
}

/// Reads a Cyberware file: the header first (its sample count is checked against the limit
/// before the data is read), then no more data than `NLG × NLT × 2` bytes.
pub fn read_cyberware_with(path: &Path, opts: &CyberwareOptions, limits: &ReadLimits) -> Result<CyberwareScan, CyberwareError> {
    let fail = |e: InputError| match e {
        InputError::Io(error) => CyberwareError::Io { path: path.into(), error },
        InputError::Limit(l) => CyberwareError::from(l).in_file(path),
    };
    let input = Input::open(path, limits).map_err(fail)?;
    read_cyberware_input(input, path, opts, limits)
}

/// [`read_cyberware_with`] on an opened input.
pub(crate) fn read_cyberware_input(input: Input, path: &Path, opts: &CyberwareOptions, limits: &ReadLimits) -> Result<CyberwareScan, CyberwareError> {
    let fail = |e: InputError| match e {
        InputError::Io(error) => CyberwareError::Io { path: path.into(), error },
        InputError::Limit(l) => CyberwareError::from(l).in_file(path),
    };
    let bytes = match input.head().starts_with(MAGIC).then(|| parse_header(input.head())) {
        Some(Ok(h)) => {
            let end = h.data_offset as u64 + 2 * (h.nlt * h.nlg) as u64;
            if input.size().is_none_or(|size| size >= end) {
                let (rows, cols) = window(&h, opts);
                limits.check_grid(grid_name(opts), rows as u64, cols as u64).map_err(|e| CyberwareError::from(e).in_file(path))?;
            }
            input.read_at_most(end).map_err(fail)?
        }
        // Not Cyberware or a bad header: the first bytes are enough to say so.
        _ => input.head().to_vec(),
    };
    read_cyberware_bytes_with(&bytes, opts, limits).map_err(|e| e.in_file(path))
}

/// Parses an in-memory Cyberware file with the default limits.
pub fn read_cyberware_bytes(bytes: &[u8], opts: &CyberwareOptions) -> Result<CyberwareScan, CyberwareError> {
    read_cyberware_bytes_with(bytes, opts, &ReadLimits::default())
}

/// Parses an in-memory Cyberware file.
pub fn read_cyberware_bytes_with(bytes: &[u8], opts: &CyberwareOptions, limits: &ReadLimits) -> Result<CyberwareScan, CyberwareError> {
    if !bytes.starts_with(MAGIC) {
        return Err(match binary_offset(bytes) {
            Some(offset) => CyberwareError::BinaryHeader { offset },
            None => CyberwareError::NotCyberware,
        });
    }
    let header = parse_header(bytes)?;
    decode(bytes, header, opts, limits)
}

/// How limit errors name the grid read.
fn grid_name(opts: &CyberwareOptions) -> &'static str {
    if opts.window { "header: LTMIN..LTMAX × LGMIN..LGMAX window" } else { "header: NLT×NLG" }
}

/// The `(rows, cols)` read: the window, or the whole image.
fn window(h: &CyberwareHeader, opts: &CyberwareOptions) -> (usize, usize) {
    if opts.window {
        (h.ltmax - h.ltmin + 1, h.lgmax - h.lgmin + 1)
    } else {
        (h.nlt, h.nlg)
    }
}

fn parse_header(bytes: &[u8]) -> Result<CyberwareHeader, CyberwareError> {
    let head = &bytes[..bytes.len().min(MAX_HEADER)];
    let mut h = CyberwareHeader::default();
    let (mut nlt, mut nlg, mut ltincr, mut lgincr, mut rshift) = (None, None, None, None, None);
    let mut window: [Option<(usize, i64)>; 4] = [None; 4];
    let mut pos = 0usize;
    let mut line_no = 0usize;
    loop {
        let Some(nl) = head[pos..].iter().position(|&b| b == b'\n') else {
            return Err(CyberwareError::NoDataLine);
        };
        let raw = &head[pos..pos + nl];
        pos += nl + 1;
        line_no += 1;
        let line = raw.strip_suffix(b"\r").unwrap_or(raw);
        if line_no == 1 {
            continue; // the magic, checked by the caller
        }
        if line == DATA_LINE {
            break;
        }
        let text = String::from_utf8_lossy(line).into_owned();
        let Some((key, value)) = text.split_once('=') else {
            return Err(CyberwareError::BadLine { line: line_no, text });
        };
        let (key, value) = (key.trim(), value.trim());
        let int = |k: &'static str| -> Result<i64, CyberwareError> {
            value.parse::<i64>().map_err(|_| CyberwareError::BadValue { line: line_no, key: k, value: value.into(), expected: "an integer" })
        };
        match key {
            "NLT" => nlt = Some((line_no, int("NLT")?)),
            "NLG" => nlg = Some((line_no, int("NLG")?)),
            "LTINCR" => ltincr = Some((line_no, int("LTINCR")?)),
            "LGINCR" => lgincr = Some((line_no, int("LGINCR")?)),
            "RSHIFT" => rshift = Some((line_no, int("RSHIFT")?)),
            "LTMIN" => window[0] = Some((line_no, int("LTMIN")?)),
            "LTMAX" => window[1] = Some((line_no, int("LTMAX")?)),
            "LGMIN" => window[2] = Some((line_no, int("LGMIN")?)),
            "LGMAX" => window[3] = Some((line_no, int("LGMAX")?)),
            "RMIN" => h.rmin = Some(int("RMIN")?),
            "RMAX" => h.rmax = Some(int("RMAX")?),
            "SPACE" if value != "CYLINDRICAL" => return Err(CyberwareError::UnsupportedSpace { line: line_no, value: value.into() }),
            "INSIDE_OUT" if value != "0" => return Err(CyberwareError::InsideOut { line: line_no }),
            "COLOR" => h.color = Some(value.into()),
            "FILLED" => h.filled = value != "0",
            "THETA_RIGHTHAND" => h.theta_righthand = value != "0",
            "NAME" => h.name = Some(value.into()),
            _ => {}
        }
    }
    h.data_offset = pos;
    // 16-bit counts in Cyberware's own header structure.
    let size = |v: Option<(usize, i64)>, key: &'static str| -> Result<usize, CyberwareError> {
        let (line, n) = v.ok_or(CyberwareError::MissingKey { key })?;
        if !(1..=i16::MAX as i64).contains(&n) {
            return Err(CyberwareError::BadValue { line, key, value: n.to_string(), expected: "a count in 1..=32767" });
        }
        Ok(n as usize)
    };
    h.nlt = size(nlt, "NLT")?;
    h.nlg = size(nlg, "NLG")?;
    let positive = |v: Option<(usize, i64)>, key: &'static str| -> Result<i64, CyberwareError> {
        let (line, n) = v.ok_or(CyberwareError::MissingKey { key })?;
        if n <= 0 {
            return Err(CyberwareError::BadValue { line, key, value: n.to_string(), expected: "a positive step" });
        }
        Ok(n)
    };
    h.ltincr = positive(ltincr, "LTINCR")?;
    h.lgincr = positive(lgincr, "LGINCR")?;
    let (line, s) = rshift.ok_or(CyberwareError::MissingKey { key: "RSHIFT" })?;
    // A shift past 16 would move an int16 beyond the 32-bit µm radius Cyberware uses.
    if !(0..=16).contains(&s) {
        return Err(CyberwareError::BadValue { line, key: "RSHIFT", value: s.to_string(), expected: "a shift in 0..=16" });
    }
    h.rshift = s as u32;
    let lim = |v: Option<(usize, i64)>, default: usize| v.map_or(default as i64, |(_, x)| x);
    let (ltmin, ltmax) = (lim(window[0], 0), lim(window[1], h.nlt - 1));
    let (lgmin, lgmax) = (lim(window[2], 0), lim(window[3], h.nlg - 1));
    for (axis, min, max, n) in [("LT", ltmin, ltmax, h.nlt), ("LG", lgmin, lgmax, h.nlg)] {
        if min < 0 || max < min || max >= n as i64 {
            return Err(CyberwareError::BadWindow { axis, min, max, n });
        }
    }
    (h.ltmin, h.ltmax, h.lgmin, h.lgmax) = (ltmin as usize, ltmax as usize, lgmin as usize, lgmax as usize);
    Ok(h)
}

fn decode(bytes: &[u8], h: CyberwareHeader, opts: &CyberwareOptions, limits: &ReadLimits) -> Result<CyberwareScan, CyberwareError> {
    let samples = h.nlt * h.nlg; // both <= 32767: no overflow
    let present = bytes.len() - h.data_offset;
    if present < 2 * samples {
        return Err(CyberwareError::Truncated { samples, expected: 2 * samples, present });
    }
    let (rows, cols) = window(&h, opts);
    limits.check_grid(grid_name(opts), rows as u64, cols as u64)?;
    let data = &bytes[h.data_offset..];
    let (lt0, lt1, lg0, lg1) = if opts.window { (h.ltmin, h.ltmax, h.lgmin, h.lgmax) } else { (0, h.nlt - 1, 0, h.nlg - 1) };
    let mut out = Vec::with_capacity(rows * cols);
    let mut voids = 0;
    for lt in lt0..=lt1 {
        for j in 0..cols {
            let lg = if h.theta_righthand { lg0 + j } else { lg1 - j };
            let k = 2 * (lg * h.nlt + lt);
            let v = i16::from_be_bytes([data[k], data[k + 1]]);
            if v == VOID {
                voids += 1;
                out.push(f64::NAN);
            } else {
                // µm integer / 1000: the nearest f64 to the decimal mm value.
                out.push(((v as i64) << h.rshift) as f64 / 1000.0);
            }
        }
    }
    let step_deg = (h.lgincr as f64 * 1e-6).to_degrees();
    // Column j's counter-clockwise angle: +lg·step right-handed, −lg·step otherwise.
    let theta0 = if h.theta_righthand { lg0 as f64 * step_deg } else { (-(lg1 as f64) * step_deg).rem_euclid(360.0) };
    let z_step = h.ltincr as f64 / 1000.0;
    let meta = MetaPatch {
        theta_step_deg: Some(step_deg),
        theta0_deg: Some(theta0),
        z_step: Some(z_step),
        z0: Some(lt0 as f64 * z_step),
        units: Some("mm".into()),
        ..MetaPatch::default()
    };
    Ok(CyberwareScan { header: h, matrix: Matrix { rows, cols, data: out }, meta, voids })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small portable file: `nlt × nlg`, value `f(lt, lg)`.
    pub(crate) fn synth(nlt: usize, nlg: usize, extra: &str, f: impl Fn(usize, usize) -> i16) -> Vec<u8> {
        let mut b = format!("Cyberware Digitizer Data\nNAME=test\nSPACE=CYLINDRICAL\nNLG={nlg}\nLGINCR=12272\nNLT={nlt}\nLTINCR=800\nRSHIFT=3\nLGSHIFT=0\n{extra}DATA=\n").into_bytes();
        for lg in 0..nlg {
            for lt in 0..nlt {
                b.extend(f(lt, lg).to_be_bytes());
            }
        }
        b
    }

    #[test]
    fn decodes_longitude_major_big_endian_with_shift_void_and_reversed_columns() {
        let b = synth(3, 4, "", |lt, lg| if (lt, lg) == (1, 2) { VOID } else { (100 * lt + lg + 1) as i16 });
        let s = read_cyberware_bytes(&b, &CyberwareOptions::default()).unwrap();
        assert_eq!((s.matrix.rows, s.matrix.cols, s.voids), (3, 4, 1));
        // Row = latitude; column j = longitude 3 − j.
        assert_eq!(s.matrix.get(2, 0), ((200 + 3 + 1) << 3) as f64 / 1000.0);
        assert_eq!(s.matrix.get(0, 3), 8.0 / 1000.0);
        assert!(s.matrix.get(1, 1).is_nan());
        assert_eq!(s.meta.z_step, Some(0.8));
        let step = 0.012272f64.to_degrees();
        assert!((s.meta.theta_step_deg.unwrap() - step).abs() < 1e-12);
        assert!((s.meta.theta0_deg.unwrap() - (-3.0 * step).rem_euclid(360.0)).abs() < 1e-9);
    }

    #[test]
    fn righthand_keeps_column_order_and_window_crops() {
        let b = synth(5, 6, "THETA_RIGHTHAND=1\nLTMIN=1\nLTMAX=3\nLGMIN=2\nLGMAX=4\nCOLOR=SGI\nFILLED=1\n", |lt, lg| (10 * lt + lg + 1) as i16);
        let s = read_cyberware_bytes(&b, &CyberwareOptions { window: true }).unwrap();
        assert_eq!((s.matrix.rows, s.matrix.cols), (3, 3));
        assert_eq!(s.matrix.get(0, 0), ((10 + 2 + 1) << 3) as f64 / 1000.0);
        assert_eq!(s.header.color.as_deref(), Some("SGI"));
        assert!(s.header.filled);
        assert!((s.meta.z0.unwrap() - 0.8).abs() < 1e-12);
        let full = read_cyberware_bytes(&b, &CyberwareOptions { window: false }).unwrap();
        assert_eq!((full.matrix.rows, full.matrix.cols), (5, 6));
    }

    #[test]
    fn malformed_headers_name_the_place() {
        let o = CyberwareOptions { window: true };
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (b"Cyberware Digitizer Data\nNLT=2\n".to_vec(), "no line \"DATA=\""),
            (synth(2, 4, "SPACE=CARTESIAN\n", |_, _| 1), "line 10: SPACE=CARTESIAN is not supported"),
            (synth(2, 4, "INSIDE_OUT=1\n", |_, _| 1), "INSIDE_OUT"),
            (synth(2, 4, "JUNK\n", |_, _| 1), "line 10: \"JUNK\" is not KEY=VALUE"),
            (synth(2, 4, "", |_, _| 1).replace_first(b"NLT=2", b"NLT=99999"), "NLT=\"99999\" is not a count"),
            (synth(2, 4, "", |_, _| 1).replace_first(b"NLT=2", b"NLT=zz"), "NLT=\"zz\" is not an integer"),
            (synth(2, 4, "", |_, _| 1).replace_first(b"RSHIFT=3", b"RSHIFT=40"), "RSHIFT"),
            (synth(2, 4, "", |_, _| 1).replace_first(b"LTINCR=800", b"XTINCR=800"), "mandatory key LTINCR"),
            (synth(2, 4, "LGMIN=3\nLGMAX=9\n", |_, _| 1), "window LGMIN=3..LGMAX=9"),
            (synth(2, 4, "", |_, _| 1)[..100].to_vec(), "truncated"),
            (synth(200, 300, "", |_, _| 1)[..5000].to_vec(), "need 120000 bytes"),
            (b"not a scan".to_vec(), "not a Cyberware file"),
            ([&b"\0\0\0\0\0\0\0\x7a"[..], &[0u8; 200]].concat(), "binary Cyberware header (data offset 122)"),
        ];
        for (bytes, needle) in cases {
            let e = read_cyberware_bytes(&bytes, &o).unwrap_err().in_file(Path::new("x.cyb")).to_string();
            assert!(e.starts_with("x.cyb "), "{e}");
            assert!(e.contains(needle), "{needle:?} not in {e:?}");
            assert_eq!(e.lines().count(), 1);
        }
    }

    trait ReplaceFirst {
        fn replace_first(self, a: &[u8], b: &[u8]) -> Vec<u8>;
    }
    impl ReplaceFirst for Vec<u8> {
        fn replace_first(self, a: &[u8], b: &[u8]) -> Vec<u8> {
            let k = self.windows(a.len()).position(|w| w == a).unwrap();
            [&self[..k], b, &self[k + a.len()..]].concat()
        }
    }
}
