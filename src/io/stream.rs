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

use super::float32::Float32Options;
use super::MeshFormat;
use crate::mesh::FaceTag;
use crate::scan::rows::{RowError, RowSource};
use crate::solid::stream::{BandCheck, BandFaces, BandGeometry, Positions, StreamCheck, StreamCheckOptions, StreamMode, StreamSolid};
use crate::solid::validity::MeshReport;
use rayon::prelude::*;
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
    /// Cells per band, at most (the unit of parallel work). Default `usize::MAX`: bands are
    /// sized by [`StreamOptions::band_bytes`].
    pub band_cells: usize,
    /// Memory per band, at most (estimated: radii, points, faces and output bytes), but never
    /// less than one row of cells. Default 4 MiB, about what one row of cells of the paper's
    /// 33,333-column scans takes, so that a band holds about the same memory whatever the
    /// column count and the peak memory does not depend on the grid's shape.
    pub band_bytes: usize,
    /// Cell rows per band, at least (the halo of band-wise operators, `ops::rows::StepRows`,
    /// is read again by every band: bands of many times the halo keep that small). Default 1.
    pub min_rows: usize,
    /// Bands formatted in parallel per window, while the window before is checked and written.
    /// Default 2 (one per core here; more only holds more memory).
    pub window: usize,
    /// The validity check's tolerances.
    pub check: StreamCheckOptions,
    /// STL: what float32 must keep (as [`super::float32::place_for_stl`]).
    pub float32: Float32Options,
    /// [`reconstruct_rows`]: classify the radii (voids, largest radius) as the passes read
    /// them ([`crate::scan::rows::ScreenedRows`]) rather than in a pre-pass of their own,
    /// which saves one read of the whole scan. A void is then found after bytes were
    /// written, so only for writers whose output is discarded on error (a staged file), and
    /// only where nothing is placed by the largest radius before the passes (object mode, or
    /// scene mode with its cut-off given; otherwise the pre-pass runs). Default `false`.
    pub screen_as_read: bool,
}

impl Default for StreamOptions {
    fn default() -> Self {
        StreamOptions {
            format: MeshFormat::Stl,
            polygons: false,
            band_cells: usize::MAX,
            band_bytes: 4 << 20,
            min_rows: 1,
            window: 2,
            check: StreamCheckOptions::default(),
            float32: Float32Options::default(),
            screen_as_read: false,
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
    /// STL: what float32 keeps of the triangles.
    pub float32: Option<Float32Image>,
    /// Bands checked, and how many of them were decided by the grid ([`BandCheck`]; the
    /// others had every link walked).
    pub bands: (usize, usize),
}

/// What storing the vertices in float32 (STL) keeps: vertices that merge, coordinates that
/// overflow, and a bound on the relative volume change. Rounding moves each coordinate `x` by
/// at most `2⁻²⁴·|x|`, and moving a face's corners by `d` changes the volume it bounds by
/// `∫ d·n dA`, at most `Σ_axis max|d_axis|·|A_axis|` (`A` its area vector): summed over the
/// faces ([`crate::solid::validity::MeshReport`]'s own pass computes it), doubled for the
/// second order, over `|V|`. On the 2000×3000 vase it is 6e-8, against a tolerance of 1e-5;
/// the in-memory path, which computes the change exactly, takes over when the bound does
/// not clear it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Float32Image {
    /// Vertices that share a float32 position with a vertex at another double position.
    pub merged: usize,
    /// Vertices with a coordinate beyond float32's range.
    pub non_finite: usize,
    /// Upper bound of `|V32 − V| / |V|`.
    pub volume_change_bound: f64,
}

impl Float32Image {
    /// Nothing merged or infinite, and the volume kept within `opts.volume_tolerance`.
    pub fn faithful(&self, opts: &Float32Options) -> bool {
        self.merged == 0 && self.non_finite == 0 && self.volume_change_bound <= opts.volume_tolerance
    }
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
    /// STL: float32 may not hold this solid in place (the in-memory path checks exactly and
    /// re-centres it).
    #[error("STL's float32 coordinates may not hold this solid in place ({} vertices merge, {} overflow, volume change up to {:.1e})", .0.merged, .0.non_finite, .0.volume_change_bound)]
    NotFloat32(Float32Image),
    /// More faces than a binary STL can count.
    #[error("{0} triangles exceed the binary STL limit of 2^32 - 1")]
    TooManyTriangles(usize),
}

/// One band, computed in parallel: its bytes, and what the float32 proof and the closing
/// faces need of its radii.
struct Band {
    /// The buffers it was computed in; `bytes` holds the formatted faces.
    scratch: Scratch,
    /// STL: vertices of the rows this band proves that float32 merges or overflows.
    merged: usize,
    non_finite: usize,
    /// `(row, r(row, 0), r(row, last))` for the sector walls.
    ends: Vec<(usize, f64, f64)>,
    /// Radii of the first or last row when the band holds it.
    first_row: Option<Vec<f64>>,
    last_row: Option<Vec<f64>>,
}

/// The buffers a band is computed in, reused from band to band: a fresh allocation of this
/// size costs its page faults every time.
#[derive(Default)]
struct Scratch {
    r: Vec<f64>,
    measured: Vec<[f64; 3]>,
    other: Vec<[f64; 3]>,
    faces: BandFaces,
    bytes: Vec<u8>,
}

/// Scratch buffers between bands, taken in turn (first in, first out) from a fixed set of two
/// windows' worth: whether the workers overlap or not, every run uses them all, so the memory
/// a run holds does not depend on its schedule.
type Pool = std::sync::Mutex<std::collections::VecDeque<Scratch>>;

fn recycle(pool: &Pool, s: Scratch) {
    pool.lock().unwrap_or_else(|e| e.into_inner()).push_back(s);
}

/// Cell rows per band: as many as [`StreamOptions::band_cells`] and
/// [`StreamOptions::band_bytes`] allow, one at least.
fn band_rows(solid: &StreamSolid, fmt: MeshFormat, triangles: bool, opts: &StreamOptions) -> usize {
    let g = solid.grid();
    let (cols, cc) = (g.cols(), g.cell_cols().max(1));
    let scene = solid.cutoff().is_some();
    // Per sample held: its radius and point(s); per cell: its faces and their bytes.
    let per_sample = 8 + if scene { 48 } else { 24 };
    let quads = solid.topology().kind() == crate::MeshKind::Quad;
    let faces = if quads { 18 } else { 28 };
    let out = match fmt {
        MeshFormat::Stl => 100,
        MeshFormat::Ply if triangles => 26,
        MeshFormat::Ply => 17,
        _ => 50,
    };
    let per_cell = faces + out;
    // k cell rows hold (k + 1)·cols samples and k·cc cells.
    let by_bytes = opts.band_bytes.saturating_sub(cols * per_sample) / (cols * per_sample + cc * per_cell).max(1);
    by_bytes.min(opts.band_cells / cc).max(opts.min_rows).clamp(1, g.cell_rows().max(1))
}

/// Rows of work a streamed write of a `rows`-row grid does, as its `progress` counts them: the
/// pre-pass over a row source (`pre_pass`), PLY's and OBJ's vertex pass, and the face pass,
/// once per sheet (two in scene mode).
pub fn progress_rows(rows: usize, format: MeshFormat, scene: bool, pre_pass: bool) -> u64 {
    let sheets = if scene { 2 } else { 1 };
    let vertex = if format == MeshFormat::Stl { 0 } else { rows * sheets };
    (usize::from(pre_pass) * rows + vertex + rows.saturating_sub(1) * sheets) as u64
}

/// Writes `solid` with radii from `radii` (and per-sample `colors`, PLY and OBJ) to `w` in
/// `opts.format`, checking the faces as they pass; `progress` gets the rows done (see
/// [`progress_rows`]).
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
        vertex_pass(solid, radii, colors, &axis_rows, fmt, opts, &mut out, progress)?;
    }

    // Face passes: the measured-side (object) or cut-off (scene) sheet, the scene's inner
    // sheet, then the closing faces.
    let mut check = StreamCheck::new(solid, opts.check);
    let cc = g.cell_rows();
    let per = band_rows(solid, fmt, triangles, opts);
    let bands: Vec<Range<usize>> = (0..cc).step_by(per).map(|a| a..(a + per).min(cc)).collect();
    let scene = matches!(solid.mode(), StreamMode::Scene { .. });
    let n = g.samples() as u32;
    let mut f32_acc = Float32Image { merged: 0, non_finite: 0, volume_change_bound: 0.0 };

    let mut border = BorderRadii::default();
    let pool: Pool = std::sync::Mutex::new((0..2 * opts.window.max(1)).map(|_| Scratch::default()).collect());
    let sheets: Vec<(bool, u32)> = if scene { vec![(false, n), (true, 0)] } else { vec![(false, 0)] };
    for (si, &(inner, base)) in sheets.iter().enumerate() {
        let make = |cells: &Range<usize>| -> Result<(Band, BandCheck), StreamWriteError> {
            let band = make_band(solid, radii, cells.clone(), inner, base, fmt, triangles, si == 0, &axis, &pool)?;
            progress((cells.end - cells.start) as u64);
            Ok(band)
        };
        let mut prev: Option<(Vec<Band>, Vec<BandCheck>)> = None;
        let mut at = 0usize;
        loop {
            let next = &bands[at.min(bands.len())..(at + opts.window.max(1)).min(bands.len())];
            let (computed, consumed) = rayon::join(
                || next.par_iter().map(make).collect::<Result<Vec<(Band, BandCheck)>, StreamWriteError>>(),
                || -> Result<(), StreamWriteError> {
                    let Some((p, checks)) = prev.take() else { return Ok(()) };
                    let (_, written) = rayon::join(
                        || {
                            for c in checks {
                                check.band_checked(c);
                            }
                        },
                        || -> std::io::Result<()> {
                            for b in &p {
                                out.write_all(&b.scratch.bytes)?;
                            }
                            Ok(())
                        },
                    );
                    written?;
                    for mut b in p {
                        f32_acc.merged += b.merged;
                        f32_acc.non_finite += b.non_finite;
                        border.take(&mut b);
                        recycle(&pool, b.scratch);
                    }
                    Ok(())
                },
            );
            consumed?;
            if next.is_empty() {
                break;
            }
            prev = Some(computed?.into_iter().unzip());
            at += next.len();
        }
    }

    // The closing faces, in the memory the bands held.
    drop(pool);
    let mut closing = BandFaces::default();
    solid.closing_faces(&mut closing);
    let pos = border.positions(solid, &axis);
    check.closing(&closing, &pos);
    let mut bytes = Vec::new();
    format_faces(&closing, &pos, fmt, triangles, &mut bytes);
    out.write_all(&bytes)?;
    out.flush()?;

    let check_f32_bound = 2.0 * 2f64.powi(-24) * check.rounding_moment();
    let bands_checked = check.bands();
    let mut report = check.finish();
    report.faces_by_sides = solid.faces_by_sides();
    let float32 = (fmt == MeshFormat::Stl).then(|| {
        // Rows at one float32 height would merge wherever their samples' x, y do.
        let z_ok = (1..rows).all(|i| (solid.frame().z(i) as f32) > (solid.frame().z(i - 1) as f32));
        let change = check_f32_bound / report.volume.abs();
        Float32Image { merged: f32_acc.merged + usize::from(!z_ok), volume_change_bound: if change.is_nan() { f64::INFINITY } else { change }, ..f32_acc }
    });
    if let Some(f) = float32 {
        if !f.faithful(&opts.float32) {
            return Err(StreamWriteError::NotFloat32(f));
        }
    }
    Ok(StreamOutcome { report, faces_written, bytes: out.bytes, float32, bands: bands_checked })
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

/// The radii the closing faces need, gathered from the bands as they pass.
#[derive(Default)]
struct BorderRadii {
    first: Option<Vec<f64>>,
    last: Option<Vec<f64>>,
    ends: Vec<(usize, f64, f64)>,
}

impl BorderRadii {
    fn take(&mut self, b: &mut Band) {
        if b.first_row.is_some() {
            self.first = b.first_row.take();
        }
        if b.last_row.is_some() {
            self.last = b.last_row.take();
        }
        self.ends.append(&mut b.ends);
    }
    /// Where every vertex a closing face uses is.
    fn positions<'a>(&'a self, solid: &'a StreamSolid, axis: &'a [[f64; 3]]) -> ClosingGeometry<'a> {
        let rows = solid.grid().rows();
        let mut ends = vec![None; rows];
        for &(i, a, b) in &self.ends {
            if let Some(e) = ends.get_mut(i) {
                *e = Some((a, b));
            }
        }
        ClosingGeometry { solid, radii: self, ends, axis }
    }
}

/// The positions of the closing faces' corners, computed when asked: the first and last rows
/// and a sector's end columns of both sheets, and the axis points.
struct ClosingGeometry<'a> {
    solid: &'a StreamSolid,
    radii: &'a BorderRadii,
    /// `(r(i, 0), r(i, last))` by row, where known.
    ends: Vec<Option<(f64, f64)>>,
    axis: &'a [[f64; 3]],
}

impl Positions for ClosingGeometry<'_> {
    fn get(&self, id: u32) -> Option<[f64; 3]> {
        let g = self.solid.grid();
        let (rows, cols, n) = (g.rows(), g.cols(), g.samples());
        let id = id as usize;
        let (k, cut) = match (id.checked_sub(n), self.solid.cutoff()) {
            (None, _) => (id, None),
            (Some(k), None) => return self.axis.get(k).copied(),
            (Some(k), Some(c)) => (k, Some(c)),
        };
        let (i, j) = (k / cols, k % cols);
        if i >= rows {
            return None;
        }
        let r = match (i, j) {
            (0, _) => self.radii.first.as_ref()?.get(j).copied()?,
            (i, _) if i + 1 == rows => self.radii.last.as_ref()?.get(j).copied()?,
            (i, 0) => self.ends[i]?.0,
            (i, j) if j + 1 == cols => self.ends[i]?.1,
            _ => return None,
        };
        Some(self.solid.point(i, j, cut.unwrap_or(r)))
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
    pool: &Pool,
) -> Result<(Band, BandCheck), StreamWriteError> {
    let g = solid.grid();
    let (rows, cols) = (g.rows(), g.cols());
    let vrows = cells.start..=cells.end;
    let (a, b) = (cells.start, cells.end);
    let mut sc = pool.lock().unwrap_or_else(|e| e.into_inner()).pop_front().unwrap_or_default();
    let Scratch { r, measured, other, faces, bytes } = &mut sc;
    r.clear();
    r.resize((b - a + 1) * cols, 0.0);
    radii.read_rows(a, r)?;
    let frame = solid.frame();
    measured.clear();
    other.clear();
    for (k, row) in r.chunks_exact(cols).enumerate() {
        frame.extend_row(a + k, row, measured);
        if let Some(c) = solid.cutoff() {
            frame.extend_row_at(a + k, c, other);
        }
    }
    faces.clear();
    if inner {
        solid.inner_faces(cells.clone(), faces);
    } else {
        solid.outer_faces(cells.clone(), faces);
    }
    let geo = BandGeometry {
        first: a,
        cols,
        samples: g.samples(),
        measured,
        other,
        axis,
        object: solid.mode() == StreamMode::Object,
    };
    let check = BandCheck::new(solid, base, faces, &geo, vrows, fmt == MeshFormat::Stl);
    bytes.clear();
    bytes.reserve(faces.len() * if fmt == MeshFormat::Stl { 100 } else { 34 });
    let sheet = if base == 0 { &measured[..] } else { &other[..] };
    if check.decided_by_grid() && fmt == MeshFormat::Stl {
        // Every corner proved a vertex of the band's rows of this sheet.
        stl_sheet(faces, sheet, base + (a * cols) as u32, bytes);
    } else if check.decided_by_grid() && fmt == MeshFormat::Ply && triangles {
        ply_sheet_triangles(faces, bytes);
    } else {
        format_faces(faces, &geo, fmt, triangles, bytes);
    }
    let r = std::mem::take(r);
    let mut band = Band { scratch: sc, merged: 0, non_finite: 0, ends: Vec::new(), first_row: None, last_row: None };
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
    band.scratch.r = r;
    Ok((band, check))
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
fn f32_of(p: [f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

/// The triangles of a face as [`crate::mesh::PolyMesh::triangulated`] gives them, as corner
/// indices: sheet faces fanned from the first corner, planar cap and wall quads split along
/// the diagonal that lies inside. `q` holds the corners' positions.
#[inline]
fn triangle_corners(n: usize, tag: FaceTag, q: &[[f64; 3]; 4]) -> ([[usize; 3]; 2], usize) {
    match (n, tag) {
        (3, _) => ([[0, 1, 2], [0, 0, 0]], 1),
        (4, FaceTag::Cap | FaceTag::Wall) => {
            let s = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
            let c = |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
            let (a1, a2) = (c(s(q[1], q[0]), s(q[2], q[0])), c(s(q[2], q[0]), s(q[3], q[0])));
            if a1[0] * a2[0] + a1[1] * a2[1] + a1[2] * a2[2] >= 0.0 {
                ([[0, 1, 2], [0, 2, 3]], 2)
            } else {
                ([[1, 2, 3], [1, 3, 0]], 2)
            }
        }
        _ => ([[0, 1, 2], [0, 2, 3]], 2),
    }
}

/// Binary STL records of sheet faces (triangles, or quads fanned from their first corner)
/// whose corners are vertices `first_id..` of `pts`, as [`format_faces`] writes them.
fn stl_sheet(faces: &BandFaces, pts: &[[f64; 3]], first_id: u32, out: &mut Vec<u8>) {
    let tris: usize = faces.sides.iter().map(|&s| s as usize - 2).sum();
    append_records::<50>(out, tris, |slots| {
        let mut at = 0usize;
        for &s in &faces.sides {
            let n = s as usize;
            let f = &faces.indices[at..at + n];
            at += n;
            let p = |k: usize| pts[(f[k] - first_id) as usize];
            if n == 3 {
                let q = [p(0), p(1), p(2)];
                slots.put(stl_record(q.map(f32_of), q));
            } else {
                let q = [p(0), p(1), p(2), p(3)];
                let x = q.map(f32_of);
                slots.put(stl_record([x[0], x[1], x[2]], [q[0], q[1], q[2]]));
                slots.put(stl_record([x[0], x[2], x[3]], [q[0], q[2], q[3]]));
            }
        }
    });
}

/// Binary PLY triangle records of sheet faces (triangles, or quads fanned from their first
/// corner), as [`format_faces`] writes them.
fn ply_sheet_triangles(faces: &BandFaces, out: &mut Vec<u8>) {
    let tris: usize = faces.sides.iter().map(|&s| s as usize - 2).sum();
    let tri = |a: u32, b: u32, c: u32| {
        let mut rec = [3u8; 13];
        rec[1..5].copy_from_slice(&a.to_le_bytes());
        rec[5..9].copy_from_slice(&b.to_le_bytes());
        rec[9..13].copy_from_slice(&c.to_le_bytes());
        rec
    };
    append_records::<13>(out, tris, |slots| {
        // A band of one face size (the sheets of every band-local kind) in fixed chunks.
        let n = faces.sides.len();
        if tris == n && faces.indices.len() == 3 * n {
            for f in faces.indices.chunks_exact(3) {
                slots.put(tri(f[0], f[1], f[2]));
            }
            return;
        }
        if tris == 2 * n && faces.indices.len() == 4 * n {
            for f in faces.indices.chunks_exact(4) {
                slots.put(tri(f[0], f[1], f[2]));
                slots.put(tri(f[0], f[2], f[3]));
            }
            return;
        }
        let mut at = 0usize;
        for &s in &faces.sides {
            let f = &faces.indices[at..at + s as usize];
            at += s as usize;
            if let [a, b, c] = *f {
                slots.put(tri(a, b, c));
            } else if let [a, b, c, d] = *f {
                slots.put(tri(a, b, c));
                slots.put(tri(a, c, d));
            }
        }
    });
}

/// Appends at most `n` records of `N` bytes, which `fill` puts into the [`Slots`] it is
/// given, straight into `out`'s spare capacity: no zero fill of bytes about to be overwritten
/// (a reused buffer would otherwise be cleared and filled twice per band), no capacity check
/// per record.
fn append_records<const N: usize>(out: &mut Vec<u8>, n: usize, fill: impl FnOnce(&mut Slots<'_, N>)) {
    out.reserve(n * N);
    let len = out.len();
    let written = {
        let mut slots = Slots { it: out.spare_capacity_mut()[..n * N].chunks_exact_mut(N), written: 0 };
        fill(&mut slots);
        slots.written
    };
    // SAFETY: the first `written * N` spare bytes were initialised by `Slots::put`, within the
    // capacity reserved.
    unsafe { out.set_len(len + written * N) };
}

/// The record slots [`append_records`] hands out, in order.
struct Slots<'a, const N: usize> {
    it: std::slice::ChunksExactMut<'a, std::mem::MaybeUninit<u8>>,
    written: usize,
}

impl<const N: usize> Slots<'_, N> {
    #[inline(always)]
    fn put(&mut self, rec: [u8; N]) {
        if let Some(slot) = self.it.next() {
            slot.copy_from_slice(&rec.map(std::mem::MaybeUninit::new));
            self.written += 1;
        }
    }
}

/// One binary STL record: the normal of the float32 triangle `c` (`exact`: its corners before
/// rounding), the corners, a zero attribute count.
#[inline(always)]
fn stl_record(c: [[f32; 3]; 3], exact: [[f64; 3]; 3]) -> [u8; 50] {
    let nrm = super::stl::normal(c, exact);
    let vals = [nrm[0], nrm[1], nrm[2], c[0][0], c[0][1], c[0][2], c[1][0], c[1][1], c[1][2], c[2][0], c[2][1], c[2][2]];
    let mut rec = [0u8; 50];
    for k in 0..12 {
        rec[4 * k..4 * k + 4].copy_from_slice(&vals[k].to_le_bytes());
    }
    rec
}

/// Formats faces in `fmt`.
fn format_faces<P: Positions>(faces: &BandFaces, pos: &P, fmt: MeshFormat, triangles: bool, out: &mut Vec<u8>) {
    let mut q = [[0.0f64; 3]; 4];
    for (f, tag) in faces.iter() {
        let n = f.len().min(4);
        let planar = matches!(tag, FaceTag::Cap | FaceTag::Wall) && n == 4;
        if fmt == MeshFormat::Stl || (triangles && planar) {
            for k in 0..n {
                q[k] = pos.get(f[k]).unwrap_or([f64::NAN; 3]);
            }
        }
        let (tris, count) = triangle_corners(n, tag, &q);
        match fmt {
            MeshFormat::Stl => {
                let x = q.map(f32_of);
                for t in &tris[..count] {
                    out.extend_from_slice(&stl_record([x[t[0]], x[t[1]], x[t[2]]], [q[t[0]], q[t[1]], q[t[2]]]));
                }
            }
            MeshFormat::Ply => {
                if triangles {
                    for t in &tris[..count] {
                        let mut rec = [3u8; 13];
                        for (k, &c) in t.iter().enumerate() {
                            rec[1 + 4 * k..5 + 4 * k].copy_from_slice(&f[c].to_le_bytes());
                        }
                        out.extend_from_slice(&rec);
                    }
                } else {
                    out.push(f.len() as u8);
                    for &i in f {
                        out.extend_from_slice(&i.to_le_bytes());
                    }
                }
            }
            _ => {
                use std::io::Write as _;
                let mut put = |ids: &mut dyn Iterator<Item = u32>| {
                    out.push(b'f');
                    for i in ids {
                        let _ = write!(out, " {}", i as u64 + 1);
                    }
                    out.push(b'\n');
                };
                if triangles {
                    for t in &tris[..count] {
                        put(&mut t.iter().map(|&k| f[k]));
                    }
                } else {
                    put(&mut f.iter().copied());
                }
            }
        }
    }
}

/// PLY and OBJ: every vertex in id order (the measured sheet's rows, then the axis points or
/// the cut-off sheet's rows), in parallel bands of rows.
#[allow(clippy::too_many_arguments)]
fn vertex_pass(
    solid: &StreamSolid,
    radii: &dyn RowSource,
    colors: Option<&[[u8; 3]]>,
    axis_rows: &[usize],
    fmt: MeshFormat,
    opts: &StreamOptions,
    out: &mut Counting<'_>,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(), StreamWriteError> {
    let g = solid.grid();
    let (rows, cols) = (g.rows(), g.cols());
    // Radii, points and bytes of a sample.
    let per_sample = 8 + 24 + if fmt == MeshFormat::Ply { 27 } else { 64 };
    let per = (opts.band_cells / cols.max(1)).min(opts.band_bytes / (per_sample * cols).max(1)).max(opts.min_rows).max(1);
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
    // A window of chunks formatted in parallel while the one before is written; buffers
    // reused (radii, points, bytes).
    type Bufs = (Vec<f64>, Vec<[f64; 3]>, Vec<u8>);
    // As the face pass's pool: two windows' worth, taken in turn.
    let pool: std::sync::Mutex<std::collections::VecDeque<Bufs>> = std::sync::Mutex::new((0..2 * opts.window.max(1)).map(|_| Bufs::default()).collect());
    let frame = solid.frame();
    let make = |radius: Option<f64>, rr: &Range<usize>| -> Result<Bufs, StreamWriteError> {
        let (mut r, mut pts, mut buf) = pool.lock().unwrap_or_else(|e| e.into_inner()).pop_front().unwrap_or_default();
        r.clear();
        r.resize(rr.len() * cols, 0.0);
        if radius.is_none() {
            radii.read_rows(rr.start, &mut r)?;
        }
        buf.clear();
        buf.reserve(r.len() * if fmt == MeshFormat::Ply { 27 } else { 64 });
        for (row, xs) in r.chunks_exact(cols).enumerate() {
            let i = rr.start + row;
            pts.clear();
            match radius {
                Some(c) => frame.extend_row_at(i, c, &mut pts),
                None => frame.extend_row(i, xs, &mut pts),
            }
            match (fmt, colors) {
                // A vertex record is the point's three doubles, little-endian: on a
                // little-endian target, the points' bytes as they lie in memory.
                #[cfg(target_endian = "little")]
                (MeshFormat::Ply, None) => buf.extend_from_slice(bytemuck::cast_slice::<[f64; 3], u8>(&pts)),
                #[cfg(not(target_endian = "little"))]
                (MeshFormat::Ply, None) => append_records::<24>(&mut buf, pts.len(), |slots| {
                    for p in &pts {
                        let mut rec = [0u8; 24];
                        for d in 0..3 {
                            rec[8 * d..8 * d + 8].copy_from_slice(&p[d].to_le_bytes());
                        }
                        slots.put(rec);
                    }
                }),
                _ => {
                    for (j, p) in pts.iter().enumerate() {
                        put(&mut buf, *p, colors.map(|c| c[i * cols + j]));
                    }
                }
            }
        }
        Ok((r, pts, buf))
    };
    let windows: Vec<(Option<f64>, &[Range<usize>])> = sheets.iter().flat_map(|&radius| chunks.chunks(opts.window.max(1)).map(move |w| (radius, w))).collect();
    let mut prev: Option<Vec<Bufs>> = None;
    for k in 0..=windows.len() {
        let (computed, written) = rayon::join(
            || windows.get(k).map(|&(radius, w)| w.par_iter().map(|rr| make(radius, rr).inspect(|_| progress(rr.len() as u64))).collect::<Result<Vec<Bufs>, StreamWriteError>>()),
            || -> std::io::Result<()> {
                if let Some(p) = prev.take() {
                    for b in p {
                        out.write_all(&b.2)?;
                        pool.lock().unwrap_or_else(|e| e.into_inner()).push_back(b);
                    }
                }
                Ok(())
            },
        );
        written?;
        prev = computed.transpose()?;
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
    if opts.misses != crate::Misses::Fill {
        return Some("misses as empty rays are built in memory".into());
    }
    if opts.dropouts != crate::Dropouts::Fill {
        return Some("dropouts given a value (full or empty rays) are built in memory".into());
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

impl From<std::io::Error> for StreamedError {
    fn from(e: std::io::Error) -> Self {
        StreamedError::Write(StreamWriteError::Io(e))
    }
}

/// Reconstructs `scan` as [`crate::reconstruct`] does and writes the solid to `w` as it is
/// built: the same file, without the mesh in memory. The check runs on the faces written; a
/// result that is not a valid solid is an error (after the bytes went out: write to a staged
/// file to keep it from view).
pub fn reconstruct_streamed(
    scan: &crate::Scan,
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

pub use crate::scan::rows::{scan_rows, RowsScan};

/// A reconstruction of a scan read by rows, never held in memory ([`reconstruct_rows`]).
#[derive(Clone, Debug)]
pub struct RowsReconstruction {
    /// Where its samples sit.
    pub placement: crate::scan::Placement,
    /// The face listing.
    pub topology: crate::Topology,
    /// Object or scene.
    pub mode: crate::Mode,
    /// Scene-mode cut-off radius.
    pub cutoff: Option<f64>,
    /// What was written, and its check.
    pub outcome: StreamOutcome,
}

impl RowsReconstruction {
    /// The figures a report carries (no voids: a scan with voids is not streamed from rows).
    pub fn summary(&self) -> crate::pipeline::Summary {
        let r = &self.outcome.report;
        let t = crate::pipeline::Triangulated { triangles: r.triangles, volume: r.volume, area: r.area };
        let voids = crate::scan::voids::VoidStats::default();
        let parts = crate::pipeline::Parts { filled: 0, replaced: 0, placement: &self.placement, topology: &self.topology, mode: self.mode, cutoff: self.cutoff, beyond_cutoff: 0, voids: &voids, warnings: &[] };
        parts.summary(r, &t)
    }
}

/// Errors of [`reconstruct_rows`] beyond [`StreamedError`]'s.
#[derive(Debug, thiserror::Error)]
pub enum RowsError {
    /// As for an in-memory scan.
    #[error(transparent)]
    Streamed(#[from] StreamedError),
    /// The rows could not be read.
    #[error(transparent)]
    Rows(#[from] RowError),
    /// The scan has voids (or, in scene mode, samples at or beyond the cut-off), which only the
    /// in-memory path fills.
    #[error("{count} samples have no usable radius (the first at row {}, column {}){}: voids are filled in memory only (fill them first, e.g. orgmesh filter --inpaint, or read the scan in memory with --stream=never and --max-samples)", .first.0, .first.1, if *.beyond_cutoff { ", at or beyond the cut-off" } else { "" })]
    Voids {
        /// Samples affected.
        count: usize,
        /// The first (row, column).
        first: (usize, usize),
        /// They lie at or beyond the scene cut-off.
        beyond_cutoff: bool,
    },
}

impl From<std::io::Error> for RowsError {
    fn from(e: std::io::Error) -> Self {
        RowsError::Streamed(e.into())
    }
}

/// Reconstructs a scan read by rows from `source` (a file larger than memory: see
/// [`super::npy::NpyRows`]) with metadata `meta`, writing the solid to `w` as it is built.
/// Peak memory is a few bands' worth, whatever the row count. The scan must have no voids
/// (nothing here fills them) and the options must stream ([`not_streamable`]).
pub fn reconstruct_rows(
    source: &dyn RowSource,
    meta: &crate::ScanMeta,
    opts: &crate::ReconstructOptions,
    sopts: &StreamOptions,
    w: &mut (dyn Write + Send),
    progress: &(dyn Fn(u64) + Sync),
) -> Result<RowsReconstruction, RowsError> {
    if let Some(why) = not_streamable(opts, sopts.format, true) {
        return Err(StreamedError::NotStreamable(why).into());
    }
    let (rows, cols) = source.shape();
    let reject = |e: crate::scan::ScanError| -> RowsError { StreamedError::Reconstruct(crate::ReconstructError::Scan(e)).into() };
    // Classified as read (nothing is placed by the largest radius before the passes), or by a
    // pre-pass that also finds the largest radius first.
    let screen = (sopts.screen_as_read && (opts.mode == crate::Mode::Object || meta.cutoff.is_some())).then(|| crate::scan::rows::ScreenedRows::new(source, meta));
    let r_max = match screen {
        Some(_) => 0.0,
        None => {
            let found = crate::scan::rows::scan_rows_with(source, meta, progress)?;
            if let (Some(first), true) = (found.first_void, found.voids > 0) {
                return Err(RowsError::Voids { count: found.voids, first, beyond_cutoff: false });
            }
            found.r_max
        }
    };
    let placement = crate::scan::placement_for(rows, cols, meta, r_max).map_err(reject)?;
    let span = opts.kind.span_steps(placement.grid.sampling()) * placement.theta_step_deg;
    if span >= 180.0 {
        return Err(reject(crate::scan::ScanError::WideCell { step_deg: placement.theta_step_deg, cell_span_deg: span }));
    }
    let (mode, cutoff) = match opts.mode {
        crate::Mode::Object => (StreamMode::Object, None),
        crate::Mode::Scene => {
            let factor = opts.cutoff_factor.unwrap_or(1.25);
            if !(factor.is_finite() && factor > 1.0) {
                return Err(reject(crate::scan::ScanError::NonPositive { name: "cut-off factor minus one", value: factor - 1.0 }));
            }
            let c = meta.cutoff.unwrap_or(r_max * factor);
            if r_max >= c {
                // Some sample lies at or beyond the cut-off: in memory it becomes a void.
                return Err(RowsError::Voids { count: 1, first: (0, 0), beyond_cutoff: true });
            }
            (StreamMode::Scene { cutoff: c }, Some(c))
        }
    };
    let topology = crate::Topology::new(placement.grid, opts.kind).map_err(|e| StreamedError::Reconstruct(e.into()))?;
    let solid = StreamSolid::new(&topology, crate::geometry::CylFrame::new(&placement), mode).map_err(|e| StreamedError::NotStreamable(e.to_string()))?;
    let read: &dyn RowSource = match &screen {
        Some(s) => s,
        None => source,
    };
    let written = write_streamed(&solid, read, None, sopts, w, progress);
    // Screened as read: voids come first (whatever else failed with them follows from them),
    // then what the pre-pass would have refused before the passes.
    if let Some(s) = &screen {
        let found = match s.found() {
            Some(f) if f.voids == 0 && f.r_min >= meta.min_range_ratio * f.r_max => crate::scan::rows::RowsScan { r_max: f.r_max, voids: 0, first_void: None },
            // Voids (their exact count and the first, the range floor included), or rows the
            // passes did not read (a write that failed early): a pass of its own.
            _ => crate::scan::rows::scan_rows(source, meta)?,
        };
        if let (Some(first), true) = (found.first_void, found.voids > 0) {
            return Err(RowsError::Voids { count: found.voids, first, beyond_cutoff: false });
        }
        if cutoff.is_some_and(|c| found.r_max >= c) {
            return Err(RowsError::Voids { count: 1, first: (0, 0), beyond_cutoff: true });
        }
        crate::scan::placement_for(rows, cols, meta, found.r_max).map_err(reject)?;
    }
    let outcome = written.map_err(StreamedError::from)?;
    if !outcome.report.is_solid() {
        return Err(StreamedError::Reconstruct(crate::ReconstructError::Invalid(Box::new(outcome.report))).into());
    }
    Ok(RowsReconstruction { placement, topology, mode: opts.mode, cutoff, outcome })
}
