//! Range images: 16-bit (or 8-bit) grayscale PNG and TIFF read as `r = offset + scale · v`,
//! and writers of scans as PNG16 (with the scale in a sidecar), NPY or text.
//!
//! Pixel value 0 is a void (the usual "no return" value of range cameras). Image row 0 is
//! the top of the picture while scan row 0 is the bottom (z grows with the row), so image
//! rows are read bottom-up and written top-down: the picture shows the object upright.
//!
//! The image dimensions are checked against [`ReadLimits::max_samples`] as soon as the
//! header is decoded, before any pixel buffer exists: a few hundred kilobytes of PNG can
//! declare gigabytes of pixels.

use super::atomic::write_atomic;
use super::limits::{Input, InputError, LimitError, ReadLimits};
use super::npy::{write_npy, Matrix, MatrixError};
use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};

/// How pixel values become radii.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthOptions {
    /// Radius per pixel unit. Default 1.
    pub scale: f64,
    /// Radius of pixel value 0 (which itself is a void). Default 0.
    pub offset: f64,
}

impl Default for DepthOptions {
    fn default() -> Self {
        DepthOptions { scale: 1.0, offset: 0.0 }
    }
}

/// Image formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    Png,
    Tiff,
}

/// Errors of the depth-image reader and the scan writers.
#[derive(Debug, thiserror::Error)]
pub enum DepthError {
    /// The file cannot be read.
    #[error("cannot read {}: {error}", .path.display())]
    Io { path: PathBuf, error: std::io::Error },
    /// A content error, with the file it was found in.
    #[error("{}: {error}", .path.display())]
    InFile { path: PathBuf, error: Box<DepthError> },
    /// The decoder refused the image.
    #[error("{format} decoding failed: {message}")]
    Decode { format: &'static str, message: String },
    /// Not a grayscale image.
    #[error("{format} image is {kind}, expected 8- or 16-bit grayscale")]
    NotGray { format: &'static str, kind: String },
    /// A zero-sized image.
    #[error("image is {width}×{height}, at least 1×1 is needed")]
    Empty { width: u32, height: u32 },
    /// Scale or offset unusable.
    #[error("depth {name} must be {expected}, got {value}")]
    BadOption { name: &'static str, expected: &'static str, value: f64 },
    /// Writing a matrix failed.
    #[error(transparent)]
    Matrix(#[from] MatrixError),
    /// Writing an image failed.
    #[error("cannot write {}: {message}", .path.display())]
    Write { path: PathBuf, message: String },
    /// The image encoder failed (a stream without a path).
    #[error("PNG encoding failed: {message}")]
    Encode { message: String },
    /// The operating system failed while writing.
    #[error("writing failed: {0}")]
    Os(#[from] std::io::Error),
    /// Nothing to write.
    #[error("every sample is void, a range image needs at least one radius")]
    AllVoid,
    /// The image is larger than a [`ReadLimits`] limit.
    #[error(transparent)]
    Limit(#[from] LimitError),
}

fn check(opts: &DepthOptions) -> Result<(), DepthError> {
    if !(opts.scale.is_finite() && opts.scale > 0.0) {
        return Err(DepthError::BadOption { name: "scale", expected: "a positive finite number", value: opts.scale });
    }
    if !opts.offset.is_finite() {
        return Err(DepthError::BadOption { name: "offset", expected: "finite", value: opts.offset });
    }
    Ok(())
}

/// True for the PNG signature.
pub fn is_png(bytes: &[u8]) -> bool {
    bytes.starts_with(b"\x89PNG\r\n\x1a\n")
}

/// True for a TIFF byte-order mark with magic 42 (or BigTIFF's 43).
pub fn is_tiff(bytes: &[u8]) -> bool {
    matches!(bytes.get(..4), Some(b"II*\0" | b"MM\0*" | b"II+\0" | b"MM\0+"))
}

/// Decodes a range image into radii (rows bottom-up, NaN for value 0), default limits.
pub fn read_depth_bytes(bytes: &[u8], format: ImageFormat, opts: &DepthOptions) -> Result<Matrix, DepthError> {
    read_depth_bytes_with(bytes, format, opts, &ReadLimits::default())
}

/// [`read_depth_bytes`] with explicit limits.
pub fn read_depth_bytes_with(bytes: &[u8], format: ImageFormat, opts: &DepthOptions, limits: &ReadLimits) -> Result<Matrix, DepthError> {
    check(opts)?;
    let (w, h, values) = match format {
        ImageFormat::Png => decode_png(bytes, limits)?,
        ImageFormat::Tiff => decode_tiff(bytes, limits)?,
    };
    if w == 0 || h == 0 {
        return Err(DepthError::Empty { width: w as u32, height: h as u32 });
    }
    let mut data = Vec::with_capacity(w * h);
    for i in 0..h {
        let row = &values[(h - 1 - i) * w..(h - i) * w];
        data.extend(row.iter().map(|&v| if v == 0 { f64::NAN } else { opts.offset + opts.scale * v as f64 }));
    }
    Ok(Matrix { rows: h, cols: w, data })
}

/// Reads a range image file with the default limits.
pub fn read_depth(path: &Path, format: ImageFormat, opts: &DepthOptions) -> Result<Matrix, DepthError> {
    read_depth_with(path, format, opts, &ReadLimits::default())
}

/// Reads a range image file. A file without the format's signature is refused from its
/// first bytes.
pub fn read_depth_with(path: &Path, format: ImageFormat, opts: &DepthOptions, limits: &ReadLimits) -> Result<Matrix, DepthError> {
    let in_file = |e: DepthError| DepthError::InFile { path: path.into(), error: Box::new(e) };
    let fail = |e: InputError| match e {
        InputError::Io(error) => DepthError::Io { path: path.into(), error },
        InputError::Limit(l) => in_file(l.into()),
    };
    let input = Input::open(path, limits).map_err(fail)?;
    read_depth_input(input, path, format, opts, limits)
}

/// [`read_depth_with`] on an opened input.
pub(crate) fn read_depth_input(input: Input, path: &Path, format: ImageFormat, opts: &DepthOptions, limits: &ReadLimits) -> Result<Matrix, DepthError> {
    let in_file = |e: DepthError| DepthError::InFile { path: path.into(), error: Box::new(e) };
    let fail = |e: InputError| match e {
        InputError::Io(error) => DepthError::Io { path: path.into(), error },
        InputError::Limit(l) => in_file(l.into()),
    };
    let signed = match format {
        ImageFormat::Png => is_png(input.head()),
        ImageFormat::Tiff => is_tiff(input.head()),
    };
    // Without the signature the decoder fails on the first bytes alone.
    let bytes = if signed { input.read_all().map_err(fail)? } else { input.head().to_vec() };
    read_depth_bytes_with(&bytes, format, opts, limits).map_err(in_file)
}

fn decode_png(bytes: &[u8], limits: &ReadLimits) -> Result<(usize, usize, Vec<u16>), DepthError> {
    let err = |e: png::DecodingError| DepthError::Decode { format: "PNG", message: e.to_string() };
    let mut dec = png::Decoder::new(Cursor::new(bytes));
    dec.set_transformations(png::Transformations::IDENTITY);
    let mut reader = dec.read_info().map_err(err)?;
    let info = reader.info();
    let (w, h, ct, depth) = (info.width as usize, info.height as usize, info.color_type, info.bit_depth);
    if ct != png::ColorType::Grayscale || !matches!(depth, png::BitDepth::Eight | png::BitDepth::Sixteen) {
        return Err(DepthError::NotGray { format: "PNG", kind: format!("{ct:?} at {} bits", depth as u8) });
    }
    limits.check_grid("PNG image", w as u64, h as u64)?;
    let size = reader.output_buffer_size().ok_or(DepthError::Decode { format: "PNG", message: "image too large".into() })?;
    let mut buf = vec![0u8; size];
    reader.next_frame(&mut buf).map_err(err)?;
    let values = if depth == png::BitDepth::Sixteen {
        buf.chunks_exact(2).take(w * h).map(|c| u16::from_be_bytes([c[0], c[1]])).collect()
    } else {
        buf.iter().take(w * h).map(|&b| b as u16).collect()
    };
    Ok((w, h, values))
}

fn decode_tiff(bytes: &[u8], limits: &ReadLimits) -> Result<(usize, usize, Vec<u16>), DepthError> {
    use tiff::decoder::{Decoder, DecodingResult, Limits};
    let err = |e: tiff::TiffError| DepthError::Decode { format: "TIFF", message: e.to_string() };
    // The decoder's own buffer cap must not be below what our sample limit allows (2 bytes
    // a sample at 16 bits).
    let mut tl = Limits::default();
    tl.decoding_buffer_size = tl.decoding_buffer_size.max(limits.max_samples.saturating_mul(2).min(usize::MAX as u64) as usize);
    let mut dec = Decoder::new(Cursor::new(bytes)).map_err(err)?.with_limits(tl);
    let (w, h) = dec.dimensions().map_err(err)?;
    limits.check_grid("TIFF image", w as u64, h as u64)?;
    let ct = dec.colortype().map_err(err)?;
    if !matches!(ct, tiff::ColorType::Gray(8 | 16)) {
        return Err(DepthError::NotGray { format: "TIFF", kind: format!("{ct:?}") });
    }
    let (w, h) = (w as usize, h as usize);
    let values: Vec<u16> = match dec.read_image().map_err(err)? {
        DecodingResult::U16(v) => v,
        DecodingResult::U8(v) => v.into_iter().map(u16::from).collect(),
        _ => return Err(DepthError::NotGray { format: "TIFF", kind: format!("{ct:?}") }),
    };
    if values.len() < w.saturating_mul(h) {
        return Err(DepthError::Decode { format: "TIFF", message: format!("{} samples for a {w}×{h} image", values.len()) });
    }
    Ok((w, h, values))
}

/// The scale and offset that map `[r_min, r_max]` of the valid radii onto pixel values
/// `1..=65535`, keeping 0 for voids. Quantisation error is at most `scale / 2`.
pub fn auto_scale(m: &Matrix) -> Result<DepthOptions, DepthError> {
    let valid = || m.data.iter().copied().filter(|r| r.is_finite() && *r > 0.0);
    let lo = valid().fold(f64::INFINITY, f64::min);
    let hi = valid().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() {
        return Err(DepthError::AllVoid);
    }
    // A constant scan still needs a positive scale; use its radius spread over the range.
    let scale = if hi > lo { (hi - lo) / 65534.0 } else { lo / 65534.0 };
    Ok(DepthOptions { scale, offset: lo - scale })
}

/// Writes `m` as a 16-bit grayscale PNG with `v = round((r − offset) / scale)` clamped to
/// `1..=65535` for valid radii and 0 for voids (NaN, non-finite or `r ≤ 0`).
pub fn write_png16(path: &Path, m: &Matrix, opts: &DepthOptions) -> Result<(), DepthError> {
    write_atomic(path, |w| write_png16_to(w, m, opts)).map_err(|e| match e {
        DepthError::Encode { message } => DepthError::Write { path: path.into(), message },
        DepthError::Os(error) => DepthError::Write { path: path.into(), message: error.to_string() },
        e => e,
    })
}

/// [`write_png16`] to a stream.
pub fn write_png16_to(out: &mut dyn Write, m: &Matrix, opts: &DepthOptions) -> Result<(), DepthError> {
    check(opts)?;
    let enc_err = |message: String| DepthError::Encode { message };
    let mut px = Vec::with_capacity(2 * m.rows * m.cols);
    for i in (0..m.rows).rev() {
        for j in 0..m.cols {
            let r = m.get(i, j);
            let v = if r.is_finite() && r > 0.0 { ((r - opts.offset) / opts.scale).round().clamp(1.0, 65535.0) as u16 } else { 0 };
            px.extend(v.to_be_bytes());
        }
    }
    let (w, h) = (u32::try_from(m.cols).map_err(|_| enc_err("too many columns for PNG".into()))?, u32::try_from(m.rows).map_err(|_| enc_err("too many rows for PNG".into()))?);
    let mut enc = png::Encoder::new(out, w, h);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Sixteen);
    let mut wr = enc.write_header().map_err(|e| enc_err(e.to_string()))?;
    wr.write_image_data(&px).map_err(|e| enc_err(e.to_string()))?;
    wr.finish().map_err(|e| enc_err(e.to_string()))
}

/// Writes a text matrix: one row per line, values separated by one space, `nan` for NaN and
/// Rust's shortest round-trip form (`{}`) otherwise, so reading it back gives the same bits.
pub fn write_text(path: &Path, m: &Matrix) -> Result<(), MatrixError> {
    write_atomic(path, |w| write_text_to(w, m)).map_err(|e| e.in_file(path, "write"))
}

/// [`write_text`] to a stream.
pub fn write_text_to(w: &mut dyn Write, m: &Matrix) -> Result<(), MatrixError> {
    let mut line = String::new();
    for i in 0..m.rows {
        line.clear();
        for j in 0..m.cols {
            if j > 0 {
                line.push(' ');
            }
            let r = m.get(i, j);
            if r.is_nan() {
                line.push_str("nan");
            } else {
                line.push_str(&format!("{r}"));
            }
        }
        line.push('\n');
        w.write_all(line.as_bytes())?;
    }
    Ok(())
}

/// Writes a `(rows, cols, 3)` uint8 NPY colour image (the layout `read_npy_rgb` reads).
pub fn write_npy_rgb(path: &Path, rows: usize, cols: usize, rgb: &[[u8; 3]]) -> Result<(), MatrixError> {
    write_atomic(path, |w| write_npy_rgb_to(w, rows, cols, rgb)).map_err(|e| e.in_file(path, "write"))
}

/// [`write_npy_rgb`] to a stream.
pub fn write_npy_rgb_to(w: &mut dyn Write, rows: usize, cols: usize, rgb: &[[u8; 3]]) -> Result<(), MatrixError> {
    if rgb.len() != rows * cols {
        return Err(MatrixError::InvalidMatrix { reason: format!("{} colours for {rows}×{cols}", rgb.len()) });
    }
    super::npy::write_header(w, "|u1", &format!("({rows}, {cols}, 3)"))?;
    let flat: Vec<u8> = rgb.iter().flatten().copied().collect();
    w.write_all(&flat)?;
    Ok(())
}

/// Writes `m` as NPY (re-exported here so the scan writers sit together).
pub fn write_npy_matrix(path: &Path, m: &Matrix) -> Result<(), MatrixError> {
    write_npy(path, m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("orgmesh-depth-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    #[test]
    fn png16_round_trip_within_half_a_step_and_upright() {
        let m = Matrix { rows: 3, cols: 4, data: vec![10.0, 11.0, f64::NAN, 12.5, 20.0, 21.0, 22.0, 23.0, 30.0, 31.0, 32.0, 40.0] };
        let o = auto_scale(&m).unwrap();
        let p = tmp("a.png");
        write_png16(&p, &m, &o).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert!(is_png(&bytes));
        let back = read_depth_bytes(&bytes, ImageFormat::Png, &o).unwrap();
        assert_eq!((back.rows, back.cols), (3, 4));
        for (a, b) in m.data.iter().zip(&back.data) {
            assert!(a.is_nan() && b.is_nan() || (a - b).abs() <= o.scale / 2.0 + 1e-12, "{a} {b}");
        }
        // Top image row is the last scan row.
        let raw = decode_png(&bytes, &ReadLimits::default()).unwrap().2;
        assert_eq!(raw[0], ((30.0 - o.offset) / o.scale).round() as u16);
    }

    #[test]
    fn text_writer_round_trips_bits() {
        let m = Matrix { rows: 2, cols: 2, data: vec![0.1 + 0.2, f64::NAN, 1e-300, 116.648] };
        let p = tmp("t.txt");
        write_text(&p, &m).unwrap();
        let back = crate::io::read_text_matrix(&p).unwrap();
        for (a, b) in m.data.iter().zip(&back.data) {
            assert!(a.is_nan() && b.is_nan() || a.to_bits() == b.to_bits());
        }
    }

    #[test]
    fn malformed_images_give_errors() {
        let o = DepthOptions::default();
        let e = read_depth_bytes(b"\x89PNG\r\n\x1a\nxxxx", ImageFormat::Png, &o).unwrap_err();
        assert!(e.to_string().starts_with("PNG decoding failed"), "{e}");
        let e = read_depth_bytes(b"II*\0\x08\0\0\0\0\0", ImageFormat::Tiff, &o).unwrap_err();
        assert!(e.to_string().starts_with("TIFF decoding failed"), "{e}");
        let e = read_depth_bytes(b"", ImageFormat::Png, &DepthOptions { scale: 0.0, offset: 0.0 }).unwrap_err();
        assert!(e.to_string().contains("depth scale"), "{e}");
        // An RGB PNG is refused by name.
        let mut b = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut b, 1, 1);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc.write_header().unwrap();
            w.write_image_data(&[1, 2, 3]).unwrap();
        }
        let e = read_depth_bytes(&b, ImageFormat::Png, &o).unwrap_err();
        assert!(e.to_string().contains("Rgb"), "{e}");
    }

    #[test]
    fn tiff16_reads_with_scale_and_offset() {
        // Minimal little-endian uncompressed 2×1 16-bit grayscale TIFF.
        let mut t = b"II*\0".to_vec();
        t.extend(8u32.to_le_bytes());
        let entries: [(u16, u16, u32, u32); 8] = [(256, 3, 1, 2), (257, 3, 1, 1), (258, 3, 1, 16), (259, 3, 1, 1), (262, 3, 1, 1), (273, 4, 1, 0), (278, 3, 1, 1), (279, 4, 1, 4)];
        let data_off = 8 + 2 + 12 * entries.len() as u32 + 4;
        t.extend((entries.len() as u16).to_le_bytes());
        for (tag, ty, n, v) in entries {
            t.extend(tag.to_le_bytes());
            t.extend(ty.to_le_bytes());
            t.extend(n.to_le_bytes());
            let v = if tag == 273 { data_off } else { v };
            if ty == 3 {
                t.extend((v as u16).to_le_bytes());
                t.extend([0, 0]);
            } else {
                t.extend(v.to_le_bytes());
            }
        }
        t.extend(0u32.to_le_bytes());
        t.extend(0u16.to_le_bytes());
        t.extend(1000u16.to_le_bytes());
        assert!(is_tiff(&t));
        let m = read_depth_bytes(&t, ImageFormat::Tiff, &DepthOptions { scale: 0.01, offset: 5.0 }).unwrap();
        assert!(m.data[0].is_nan());
        assert!((m.data[1] - 15.0).abs() < 1e-12);
    }
}
