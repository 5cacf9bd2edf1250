//! Streamed writing of a [`StreamSolid`]: binary STL, binary PLY and OBJ, at the speed of the
//! output, checked on the faces as they are written.
//!
//! Owns [`write_streamed`]. Bands of rows are generated and formatted in parallel (rayon), a
//! window at a time, while the previous window is checked ([`StreamCheck`]) and written: no
//! triangulated or compacted copy of the mesh exists, and memory depends on the band size,
//! not on the row count. The bytes are those the in-memory writers give for the same solid
//! (`tests/stream.rs`): the same vertex order, faces, triangulation, normals and headers.
//!
//! PLY and OBJ list vertices before faces, so they take two passes over the rows (vertices,
//! then faces); STL takes one. The closing faces (caps, walls) come last, as in memory.

use super::float32::{Float32Options, Float32Report};
use super::MeshFormat;
use crate::mesh::FaceTag;
use crate::scan::rows::{RowError, RowSource};
use crate::solid::stream::{BandFaces, BandGeometry, Positions, StreamCheck, StreamCheckOptions, StreamMode, StreamSolid};
use crate::solid::validity::MeshReport;
use rayon::prelude::*;
use std::collections::HashMap;
use std::io::Write;
use std::ops::Range;

/// Options of [`write_streamed`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StreamOptions {
    /// STL (binary), PLY (binary) or OBJ.
    pub format: MeshFormat,
    /// PLY and OBJ: write the polygons (quads) rather than their triangulation. Default
    /// `false`, as the in-memory path (triangles read everywhere).
    pub polygons: bool,
    /// Cells per band: the unit of parallel work and of memory (a band of 32,768 cells holds
    /// ~4 MB of STL). Default 32,768.
    pub band_cells: usize,
    /// Bands formatted in parallel per window. Default 8.
    pub window: usize,
    /// The validity check's tolerances.
    pub check: StreamCheckOptions,
    /// STL: what float32 must keep (as [`super::float32::place_for_stl`]).
    pub float32: Float32Options,
}

impl Default for StreamOptions {
    fn default() -> Self {
        StreamOptions {
            format: MeshFormat::Stl,
            polygons: false,
            band_cells: 32_768,
            window: 8,
            check: StreamCheckOptions::default(),
            float32: Float32Options::default(),
        }
    }
}

/// What a streamed write did.
#[derive(Clone, Debug)]
pub struct StreamOutcome {
    /// The check of the polygons written (or triangulated: its figures are the polygons'),
    /// with [`MeshReport::faces_by_sides`] filled from the listing.
    pub report: MeshReport,
    /// Faces written: triangles for STL (and PLY/OBJ unless polygons), else polygons.
    pub faces_written: usize,
    /// Bytes written.
    pub bytes: u64,
    /// STL: the float32 image of the triangles.
    pub float32: Option<Float32Report>,
}

/// Errors of [`write_streamed`].
#[derive(Debug, thiserror::Error)]
pub enum StreamWriteError {
    /// The rows could not be read or hold unusable radii.
    #[error(transparent)]
    Rows(#[from] RowError),
    /// Writing failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// A format this path does not write.
    #[error("{format} is not streamed (STL, PLY and OBJ are)")]
    Format {
        /// The format.
        format: &'static str,
    },
    /// Colours that do not match the grid.
    #[error("internal error: {len} colours for {samples} samples")]
    Colors {
        /// Colours given.
        len: usize,
        /// Samples.
        samples: usize,
    },
    /// STL: float32 does not hold this solid (the in-memory path re-centres it).
    #[error("STL's float32 coordinates do not hold this solid in place ({} vertices merge, {} overflow, volume change {:.1e})", .0.merged, .0.non_finite, .0.volume_change())]
    NotFloat32(Float32Report),
    /// More faces than a binary STL can count.
    #[error("{0} triangles exceed the binary STL limit of 2^32 - 1")]
    TooManyTriangles(usize),
}

/// One band, computed in parallel: its faces, where their corners are, and their bytes.
struct Band {
    rows: std::ops::RangeInclusive<usize>,
    sheet_base: u32,
    faces: BandFaces,
    measured: Vec<[f64; 3]>,
    other: Vec<[f64; 3]>,
    bytes: Vec<u8>,
    /// STL: signed volume of the triangles in doubles and in their float32 image.
    volume: f64,
    volume_f32: f64,
    /// STL: vertices of the rows this band proves that float32 merges or overflows.
    merged: usize,
    non_finite: usize,
    /// `(row, r(row, 0), r(row, last))` for the sector walls.
    ends: Vec<(usize, f64, f64)>,
    /// Radii of the first or last row when the band holds it.
    first_row: Option<Vec<f64>>,
    last_row: Option<Vec<f64>>,
}

/// Writes `solid` with radii from `radii` (and per-sample `colors`, PLY and OBJ) to `w` in
/// `opts.format`, checking the faces as they pass; `progress` gets the cells done.
pub fn write_streamed(
    solid: &StreamSolid,
    radii: &dyn RowSource,
    colors: Option<&[[u8; 3]]>,
    opts: &StreamOptions,
    w: &mut (dyn Write + Send),
    progress: &(dyn Fn(u64) + Sync),
) -> Result<StreamOutcome, StreamWriteError> {
    let g = *solid.grid();
    let (rows, cols) = (g.rows(), g.cols());
    if radii.shape() != (rows, cols) {
        return Err(RowError::Range { first: 0, len: radii.shape().0 * radii.shape().1, rows, cols }.into());
    }
    if let Some(c) = colors {
        if c.len() != g.samples() {
            return Err(StreamWriteError::Colors { len: c.len(), samples: g.samples() });
        }
    }
    let colors = colors.filter(|_| opts.format != MeshFormat::Stl);
    let fmt = match opts.format {
        f @ (MeshFormat::Stl | MeshFormat::Ply | MeshFormat::Obj) => f,
        f => return Err(StreamWriteError::Format { format: f.name() }),
    };
    let triangles = fmt == MeshFormat::Stl || !opts.polygons;
    let faces_written = if triangles { solid.triangle_count() } else { solid.polygon_count() };
    if fmt == MeshFormat::Stl && faces_written > u32::MAX as usize {
        return Err(StreamWriteError::TooManyTriangles(faces_written));
    }
    let mut out = Counting { w, bytes: 0 };
    let axis_rows = solid.axis_rows();
    let axis: Vec<[f64; 3]> = axis_rows.iter().map(|&i| solid.frame().axis_point(i)).collect();

    // Headers and the vertex pass.
    match fmt {
        MeshFormat::Stl => {
            out.write_all(&[0u8; 80])?;
            out.write_all(&(faces_written as u32).to_le_bytes())?;
        }
        MeshFormat::Ply => {
            let v = solid.vertex_count();
            let mut h = format!("ply\nformat binary_little_endian 1.0\ncomment orgmesh\nelement vertex {v}\nproperty double x\nproperty double y\nproperty double z\n");
            if colors.is_some() {
                h.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
            }
            let index_ty = if v > i32::MAX as usize { "uint" } else { "int" };
            h.push_str(&format!("element face {faces_written}\nproperty list uchar {index_ty} vertex_indices\nend_header\n"));
            out.write_all(h.as_bytes())?;
        }
        _ => out.write_all(b"# orgmesh\n")?,
    }
    if fmt != MeshFormat::Stl {
        vertex_pass(solid, radii, colors, &axis_rows, fmt, opts, &mut out)?;
    }

    // Face passes: the measured-side (object) or cut-off (scene) sheet, the scene's inner
    // sheet, then the closing faces.
    let mut check = StreamCheck::new(solid, opts.check);
    let cc = g.cell_rows();
    let per = (opts.band_cells / g.cell_cols().max(1)).max(1);
    let bands: Vec<Range<usize>> = (0..cc).step_by(per).map(|a| a..(a + per).min(cc)).collect();
    let scene = matches!(solid.mode(), StreamMode::Scene { .. });
    let n = g.samples() as u32;
    let mut f32_acc = Float32Report { non_finite: 0, merged: 0, volume: 0.0, volume_f32: 0.0 };
    let mut border = BorderRadii::default();
    let sheets: Vec<(bool, u32)> = if scene { vec![(false, n), (true, 0)] } else { vec![(false, 0)] };
    for (si, &(inner, base)) in sheets.iter().enumerate() {
        let make = |cells: &Range<usize>| -> Result<Band, StreamWriteError> {
            let band = make_band(solid, radii, cells.clone(), inner, base, fmt, triangles, si == 0, &axis)?;
            progress(((cells.end - cells.start) * g.cell_cols()) as u64);
            Ok(band)
        };
        let consume_check = |check: &mut StreamCheck, b: &Band| {
            let geo = geometry(solid, b, &axis);
            check.band(b.sheet_base, &b.faces, &geo, b.rows.clone());
        };
        let mut prev: Option<Vec<Band>> = None;
        let mut at = 0usize;
        loop {
            let next = &bands[at.min(bands.len())..(at + opts.window.max(1)).min(bands.len())];
            let (computed, consumed) = rayon::join(
                || next.par_iter().map(make).collect::<Result<Vec<Band>, StreamWriteError>>(),
                || -> Result<(), StreamWriteError> {
                    let Some(p) = &prev else { return Ok(()) };
                    let (_, written) = rayon::join(
                        || {
                            for b in p {
                                consume_check(&mut check, b);
                            }
                        },
                        || -> std::io::Result<()> {
                            for b in p {
                                out.write_all(&b.bytes)?;
                            }
                            Ok(())
                        },
                    );
                    written?;
                    Ok(())
                },
            );
            consumed?;
            if let Some(p) = prev.take() {
                for b in p {
                    f32_acc.volume += b.volume;
                    f32_acc.volume_f32 += b.volume_f32;
                    f32_acc.merged += b.merged;
                    f32_acc.non_finite += b.non_finite;
                    border.take(b);
                }
            }
            if next.is_empty() {
                break;
            }
            prev = Some(computed?);
            at += next.len();
        }
    }

    // The closing faces.
    let mut closing = BandFaces::default();
    solid.closing_faces(&mut closing);
    let pos = border.positions(solid, &axis);
    check.closing(&closing, &pos);
    let mut bytes = Vec::new();
    let mut vol = (0.0, 0.0);
    format_faces(&closing, &pos, fmt, triangles, &mut bytes, &mut vol);
    f32_acc.volume += vol.0;
    f32_acc.volume_f32 += vol.1;
    out.write_all(&bytes)?;
    out.flush()?;

    let mut report = check.finish();
    report.faces_by_sides = solid.faces_by_sides();
    let float32 = (fmt == MeshFormat::Stl).then_some(f32_acc);
    if let Some(f) = float32 {
        let z_ok = (1..rows).all(|i| (solid.frame().z(i) as f32) > (solid.frame().z(i - 1) as f32));
        let f = Float32Report { merged: f.merged + if z_ok { 0 } else { 1 }, ..f };
        if !f.faithful(&opts.float32) {
            return Err(StreamWriteError::NotFloat32(f));
        }
    }
    Ok(StreamOutcome { report, faces_written, bytes: out.bytes, float32 })
}

/// A writer that counts what passes.
struct Counting<'a> {
    w: &'a mut (dyn Write + Send),
    bytes: u64,
}

impl Write for Counting<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.w.write(buf)?;
        self.bytes += n as u64;
        Ok(n)
    }
    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        self.w.write_all(buf)?;
        self.bytes += buf.len() as u64;
        Ok(())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}

fn geometry<'a>(solid: &StreamSolid, b: &'a Band, axis: &'a [[f64; 3]]) -> BandGeometry<'a> {
    BandGeometry {
        first: *b.rows.start(),
        cols: solid.grid().cols(),
        samples: solid.grid().samples(),
        measured: &b.measured,
        other: &b.other,
        axis,
        object: solid.mode() == StreamMode::Object,
    }
}

/// The radii the closing faces need, gathered from the bands as they pass.
#[derive(Default)]
struct BorderRadii {
    first: Option<Vec<f64>>,
    last: Option<Vec<f64>>,
    ends: Vec<(usize, f64, f64)>,
}

impl BorderRadii {
    fn take(&mut self, b: Band) {
        if b.first_row.is_some() {
            self.first = b.first_row;
        }
        if b.last_row.is_some() {
            self.last = b.last_row;
        }
        self.ends.extend(b.ends);
    }
    /// Positions of every vertex a closing face uses.
    fn positions(&self, solid: &StreamSolid, axis: &[[f64; 3]]) -> HashMap<u32, [f64; 3]> {
        let g = solid.grid();
        let (rows, cols, n) = (g.rows(), g.cols(), g.samples() as u32);
        let mut m = HashMap::new();
        let mut put = |i: usize, j: usize, r: f64| {
            let v = (i * cols + j) as u32;
            m.insert(v, solid.point(i, j, r));
            if let Some(c) = solid.cutoff() {
                m.insert(n + v, solid.point(i, j, c));
            }
        };
        for (i, row) in [(0, &self.first), (rows - 1, &self.last)] {
            if let Some(row) = row {
                for (j, &r) in row.iter().enumerate() {
                    put(i, j, r);
                }
            }
        }
        for &(i, a, b) in &self.ends {
            put(i, 0, a);
            put(i, cols - 1, b);
        }
        if solid.mode() == StreamMode::Object {
            for (k, p) in axis.iter().enumerate() {
                m.insert(n + k as u32, *p);
            }
        }
        m
    }
}

#[allow(clippy::too_many_arguments)]
fn make_band(
    solid: &StreamSolid,
    radii: &dyn RowSource,
    cells: Range<usize>,
    inner: bool,
    base: u32,
    fmt: MeshFormat,
    triangles: bool,
    first_sheet: bool,
    axis: &[[f64; 3]],
) -> Result<Band, StreamWriteError> {
    let g = solid.grid();
    let (rows, cols) = (g.rows(), g.cols());
    let vrows = cells.start..=cells.end;
    let (a, b) = (cells.start, cells.end);
    let mut r = vec![0.0; (b - a + 1) * cols];
    radii.read_rows(a, &mut r)?;
    let measured: Vec<[f64; 3]> = (0..r.len()).map(|k| solid.point(a + k / cols, k % cols, r[k])).collect();
    let other: Vec<[f64; 3]> = match solid.cutoff() {
        Some(c) => (0..r.len()).map(|k| solid.point(a + k / cols, k % cols, c)).collect(),
        None => Vec::new(),
    };
    let mut faces = BandFaces::default();
    if inner {
        solid.inner_faces(cells.clone(), &mut faces);
    } else {
        solid.outer_faces(cells.clone(), &mut faces);
    }
    let mut band = Band {
        rows: vrows,
        sheet_base: base,
        faces,
        measured,
        other,
        bytes: Vec::new(),
        volume: 0.0,
        volume_f32: 0.0,
        merged: 0,
        non_finite: 0,
        ends: Vec::new(),
        first_row: None,
        last_row: None,
    };
    {
        let geo = geometry(solid, &band, axis);
        let mut bytes = Vec::with_capacity(band.faces.len() * if fmt == MeshFormat::Stl { 100 } else { 34 });
        let mut vol = (0.0, 0.0);
        format_faces(&band.faces, &geo, fmt, triangles, &mut bytes, &mut vol);
        band.bytes = bytes;
        band.volume = vol.0;
        band.volume_f32 = vol.1;
    }
    if first_sheet {
        if fmt == MeshFormat::Stl {
            // Each vertex row is proved once: the band's rows but its last, which the next
            // band starts with (the last band proves its last too).
            let hi = if b + 1 == rows { b + 1 } else { b };
            for i in a..hi {
                let (m, nf) = float32_row(solid, &r[(i - a) * cols..(i - a + 1) * cols], i);
                band.merged += m;
                band.non_finite += nf;
            }
        }
        if g.closure() == crate::grid::Closure::Sector {
            let hi = if b + 1 == rows { b + 1 } else { b };
            band.ends = (a..hi).map(|i| (i, r[(i - a) * cols], r[(i - a) * cols + cols - 1])).collect();
        }
        if a == 0 {
            band.first_row = Some(r[..cols].to_vec());
        }
        if b + 1 == rows {
            band.last_row = Some(r[(b - a) * cols..].to_vec());
        }
    }
    Ok(band)
}

/// Float32 image of one row (with its axis point, or the cut-off sheet's row): vertices that
/// merge with another, and coordinates that overflow. Rows at distinct float32 heights cannot
/// merge with each other (checked once by the caller), so rows are independent. Two samples
/// of a row at angles `Δ ≥ step` apart and radii ≥ `r_min` are at least `r_min·sin(step)`
/// apart (capped at `r_min` beyond 90°), and float32 moves each coordinate by at most half an
/// ulp of the largest: when the bound clears that by a margin, nothing merges; else the row's
/// float32 points are compared exactly.
fn float32_row(solid: &StreamSolid, r: &[f64], i: usize) -> (usize, usize) {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for &x in r {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    let cut = solid.cutoff();
    let top = cut.unwrap_or(hi).max(hi);
    let z = solid.frame().z(i);
    if !((top as f32).is_finite() && (z as f32).is_finite()) {
        return (0, r.len());
    }
    let p0 = solid.point(i, 0, 1.0);
    let p1 = solid.point(i, 1 % r.len(), 1.0);
    let (dot, crs) = (p0[0] * p1[0] + p0[1] * p1[1], (p0[0] * p1[1] - p0[1] * p1[0]).abs());
    let sep = if dot < 0.0 { 1.0 } else { crs };
    let ulp = top * f32::EPSILON as f64;
    let gap_ok = cut.is_none_or(|c| c - hi > 4.0 * ulp);
    if lo * sep > 4.0 * ulp && lo > 4.0 * ulp && gap_ok {
        return (0, 0);
    }
    // Exact: sort the row's float32 points and count distinct doubles sharing one.
    let mut pts: Vec<([u32; 2], [u64; 2])> = Vec::with_capacity(2 * r.len() + 1);
    let key = |p: [f64; 3]| {
        let q = [p[0] as f32, p[1] as f32].map(|x| if x == 0.0 { 0 } else { x.to_bits() });
        (q, [p[0].to_bits(), p[1].to_bits()])
    };
    for (j, &x) in r.iter().enumerate() {
        pts.push(key(solid.point(i, j, x)));
        if let Some(c) = cut {
            pts.push(key(solid.point(i, j, c)));
        }
    }
    if cut.is_none() {
        pts.push(key(solid.frame().axis_point(i)));
    }
    pts.sort_unstable();
    let merged = pts.windows(2).filter(|w| w[0].0 == w[1].0 && w[0].1 != w[1].1).count();
    (merged, 0)
}

#[inline]
fn det(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])
}

#[inline]
fn f32_of(p: [f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

/// The triangles of a face as [`crate::mesh::PolyMesh::triangulated`] gives them: sheet
/// faces fanned from the first vertex, planar cap and wall quads split along the diagonal that
/// lies inside.
#[inline]
fn triangles_of<P: Positions>(f: &[u32], tag: FaceTag, pos: &P, mut emit: impl FnMut([u32; 3])) {
    match (f.len(), tag) {
        (3, _) => emit([f[0], f[1], f[2]]),
        (4, FaceTag::Cap | FaceTag::Wall) => {
            let p = |v: u32| pos.get(v).unwrap_or([f64::NAN; 3]);
            let (p0, p1, p2, p3) = (p(f[0]), p(f[1]), p(f[2]), p(f[3]));
            let s = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
            let c = |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
            let (a1, a2) = (c(s(p1, p0), s(p2, p0)), c(s(p2, p0), s(p3, p0)));
            if a1[0] * a2[0] + a1[1] * a2[1] + a1[2] * a2[2] >= 0.0 {
                emit([f[0], f[1], f[2]]);
                emit([f[0], f[2], f[3]]);
            } else {
                emit([f[1], f[2], f[3]]);
                emit([f[1], f[3], f[0]]);
            }
        }
        _ => {
            for k in 1..f.len() - 1 {
                emit([f[0], f[k], f[k + 1]]);
            }
        }
    }
}

/// Formats faces in `fmt` (STL: also the double and float32 volumes into `vol`).
fn format_faces<P: Positions>(faces: &BandFaces, pos: &P, fmt: MeshFormat, triangles: bool, out: &mut Vec<u8>, vol: &mut (f64, f64)) {
    let p = |v: u32| pos.get(v).unwrap_or([f64::NAN; 3]);
    for (f, tag) in faces.iter() {
        match fmt {
            MeshFormat::Stl => triangles_of(f, tag, pos, |t| {
                let q = [p(t[0]), p(t[1]), p(t[2])];
                let n = super::stl::normal(q);
                let mut rec = [0u8; 50];
                for (k, x) in n.iter().chain(f32_of(q[0]).iter()).chain(f32_of(q[1]).iter()).chain(f32_of(q[2]).iter()).enumerate() {
                    rec[4 * k..4 * k + 4].copy_from_slice(&x.to_le_bytes());
                }
                out.extend_from_slice(&rec);
                vol.0 += det(q[0], q[1], q[2]) / 6.0;
                let r = q.map(|x| f32_of(x).map(f64::from));
                vol.1 += det(r[0], r[1], r[2]) / 6.0;
            }),
            MeshFormat::Ply => {
                let mut put = |ids: &[u32]| {
                    out.push(ids.len() as u8);
                    for &i in ids {
                        out.extend_from_slice(&i.to_le_bytes());
                    }
                };
                if triangles {
                    triangles_of(f, tag, pos, |t| put(&t));
                } else {
                    put(f);
                }
            }
            _ => {
                use std::io::Write as _;
                let mut put = |ids: &[u32]| {
                    out.push(b'f');
                    for &i in ids {
                        let _ = write!(out, " {}", i as u64 + 1);
                    }
                    out.push(b'\n');
                };
                if triangles {
                    triangles_of(f, tag, pos, |t| put(&t));
                } else {
                    put(f);
                }
            }
        }
    }
}

/// PLY and OBJ: every vertex in id order (the measured sheet's rows, then the axis points or
/// the cut-off sheet's rows), in parallel bands of rows.
fn vertex_pass(
    solid: &StreamSolid,
    radii: &dyn RowSource,
    colors: Option<&[[u8; 3]]>,
    axis_rows: &[usize],
    fmt: MeshFormat,
    opts: &StreamOptions,
    out: &mut Counting<'_>,
) -> Result<(), StreamWriteError> {
    let g = solid.grid();
    let (rows, cols) = (g.rows(), g.cols());
    let per = (opts.band_cells / cols.max(1)).max(1);
    let chunks: Vec<Range<usize>> = (0..rows).step_by(per).map(|a| a..(a + per).min(rows)).collect();
    let put = |buf: &mut Vec<u8>, p: [f64; 3], c: Option<[u8; 3]>| match fmt {
        MeshFormat::Ply => {
            for x in p {
                buf.extend_from_slice(&x.to_le_bytes());
            }
            if let Some(c) = c {
                buf.extend_from_slice(&c);
            }
        }
        _ => {
            use std::io::Write as _;
            let _ = match c {
                Some(c) => writeln!(buf, "v {} {} {} {:.6} {:.6} {:.6}", p[0], p[1], p[2], c[0] as f64 / 255.0, c[1] as f64 / 255.0, c[2] as f64 / 255.0),
                None => writeln!(buf, "v {} {} {}", p[0], p[1], p[2]),
            };
        }
    };
    // Two sheets in scene mode: the measured radii, then the cut-off.
    let sheets: &[Option<f64>] = match solid.cutoff() {
        Some(c) => &[None, Some(c)],
        None => &[None],
    };
    for &radius in sheets {
        for window in chunks.chunks(opts.window.max(1)) {
            let parts: Vec<Vec<u8>> = window
                .par_iter()
                .map(|rr| -> Result<Vec<u8>, StreamWriteError> {
                    let mut r = vec![0.0; rr.len() * cols];
                    if radius.is_none() {
                        radii.read_rows(rr.start, &mut r)?;
                    }
                    let mut buf = Vec::with_capacity(r.len() * if fmt == MeshFormat::Ply { 27 } else { 64 });
                    for (k, &x) in r.iter().enumerate() {
                        let (i, j) = (rr.start + k / cols, k % cols);
                        put(&mut buf, solid.point(i, j, radius.unwrap_or(x)), colors.map(|c| c[i * cols + j]));
                    }
                    Ok(buf)
                })
                .collect::<Result<_, _>>()?;
            for p in parts {
                out.write_all(&p)?;
            }
        }
    }
    let mut buf = Vec::new();
    for &i in axis_rows {
        let c = colors.map(|c| crate::solid::mean_color(&c[i * cols..(i + 1) * cols]));
        put(&mut buf, solid.frame().axis_point(i), c);
    }
    out.write_all(&buf)?;
    Ok(())
}

/// Why a reconstruction takes the in-memory path, or `None` when it streams: the streamed
/// path builds single-layer solids (no shell) of band-local listings (quad, tri, tri-alt)
/// with fanned caps, into STL, PLY or OBJ (binary STL and PLY).
pub fn not_streamable(opts: &crate::ReconstructOptions, format: MeshFormat, binary: bool) -> Option<String> {
    if !matches!(format, MeshFormat::Stl | MeshFormat::Ply | MeshFormat::Obj) {
        return Some(format!("{} output is built in memory", format.name()));
    }
    if !binary && format != MeshFormat::Obj {
        return Some("ASCII STL and PLY are written in memory".into());
    }
    if !matches!(opts.kind, crate::MeshKind::Quad | crate::MeshKind::Tri | crate::MeshKind::TriAlt) {
        return Some(format!("mesh kind '{}' is not band-local (its faces span the listing)", opts.kind.name()));
    }
    if opts.watermark.is_some() {
        return Some("a watermark lives in hexagon slots".into());
    }
    if opts.shell.is_some() {
        return Some("a shell is built in memory".into());
    }
    if opts.cap == crate::CapStyle::Polygon {
        return Some("polygon caps are built in memory".into());
    }
    None
}

/// A reconstruction written as it was built ([`reconstruct_streamed`]).
#[derive(Clone, Debug)]
pub struct StreamedReconstruction {
    /// The stages before assembly (the scan as reconstructed, its placement and listing).
    pub prepared: crate::pipeline::Prepared,
    /// Object or scene.
    pub mode: crate::Mode,
    /// What was written, and its check.
    pub outcome: StreamOutcome,
}

impl StreamedReconstruction {
    /// The figures a report carries, as [`crate::Reconstruction::summary`] gives them.
    pub fn summary(&self) -> crate::pipeline::Summary {
        let r = &self.outcome.report;
        let t = crate::pipeline::Triangulated { triangles: r.triangles, volume: r.volume, area: r.area };
        self.prepared.parts(self.mode).summary(r, &t)
    }
}

/// Errors of [`reconstruct_streamed`].
#[derive(Debug, thiserror::Error)]
pub enum StreamedError {
    /// The scan or options were refused before anything was written.
    #[error(transparent)]
    Reconstruct(#[from] crate::ReconstructError),
    /// The options need the in-memory path (see [`not_streamable`]).
    #[error("not streamed: {0}")]
    NotStreamable(String),
    /// Writing failed.
    #[error(transparent)]
    Write(#[from] StreamWriteError),
}

/// Reconstructs `scan` as [`crate::reconstruct`] does and writes the solid to `w` as it is
/// built: the same file, without the mesh in memory. The check runs on the faces written; a
/// result that is not a valid solid is an error (after the bytes went out: write to a staged
/// file to keep it from view).
pub fn reconstruct_streamed(
    scan: crate::Scan,
    opts: &crate::ReconstructOptions,
    sopts: &StreamOptions,
    w: &mut (dyn Write + Send),
    progress: &(dyn Fn(u64) + Sync),
) -> Result<StreamedReconstruction, StreamedError> {
    if let Some(why) = not_streamable(opts, sopts.format, true) {
        return Err(StreamedError::NotStreamable(why));
    }
    let prepared = crate::pipeline::prepare(scan, opts)?;
    let frame = crate::geometry::CylFrame::new(&prepared.placement);
    let mode = match (opts.mode, prepared.cutoff) {
        (crate::Mode::Scene, Some(c)) => StreamMode::Scene { cutoff: c },
        _ => StreamMode::Object,
    };
    let solid = StreamSolid::new(&prepared.topology, frame, mode).map_err(|e| StreamedError::NotStreamable(e.to_string()))?;
    let cols = prepared.scan.cols();
    let rows = crate::scan::rows::SliceRows::new(prepared.scan.radii(), cols);
    let outcome = write_streamed(&solid, &rows, prepared.scan.rgb(), sopts, w, progress)?;
    if !outcome.report.is_solid() {
        return Err(crate::ReconstructError::Invalid(Box::new(outcome.report)).into());
    }
    Ok(StreamedReconstruction { prepared, mode: opts.mode, outcome })
}
