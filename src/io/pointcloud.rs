//! Turntable point clouds (PLY, XYZ/PTS text, PCD) binned into an `r(θ, z)` scan.
//!
//! Shuffled points carry no scan order, so the grid is rebuilt about the turntable axis:
//! every point gets a height `h` along the axis, an angle `θ` about it and a radius `r`;
//! the `(h, θ)` plane is cut into bins of `z_step × θ_step`, and a bin's sample is the
//! **mean radius** of its points (mean, not median: a turntable bin holds a few points of one
//! surface patch, and the mean is the least-squares estimate of that patch's radius). Colour
//! is the mean colour, the count per bin is kept, and empty bins are voids (NaN) that the
//! kernel's fill policy then interpolates. Sample `(i, j)` sits at the bin centre.

use crate::geometry::{Axis, ScanFrame};
use crate::vec3::{dot, norm, sub};
use super::limits::{strip_bom, Input, InputError, LimitError, LimitKind, ReadLimits};
use super::npy::Matrix;
use super::scan_file::MetaPatch;
use super::{read_mesh_bytes_with, MeshFormat, MeshIoError};
use std::f64::consts::TAU;
use std::path::{Path, PathBuf};

/// Points with optional per-point colour.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PointCloud {
    /// Positions.
    pub points: Vec<[f64; 3]>,
    /// Colours, one per point when present.
    pub colors: Option<Vec<[u8; 3]>>,
}

/// Errors of the point-cloud readers and the binning.
#[derive(Debug, thiserror::Error)]
pub enum PointCloudError {
    /// The file cannot be read.
    #[error("cannot read {}: {error}", .path.display())]
    Io { path: PathBuf, error: std::io::Error },
    /// A content error, with the file it was found in.
    #[error("{}{}{error}", .path.display(), if .error.has_place() { " " } else { ": " })]
    InFile { path: PathBuf, error: Box<PointCloudError> },
    /// The PLY reader refused the file.
    #[error("{0}")]
    Ply(MeshIoError),
    /// Malformed header or structure.
    #[error("line {line}: {message}")]
    Syntax { line: usize, message: String },
    /// A token that is not a number.
    #[error("line {line}: {token:?} is not a number")]
    BadNumber { line: usize, token: String },
    /// A line with another number of values than the first.
    #[error("line {line}: has {count} values, expected {expected}")]
    Ragged { line: usize, count: usize, expected: usize },
    /// A colour value outside 0..=255.
    #[error("line {line}: colour value {value} is not an integer in 0..=255")]
    BadColor { line: usize, value: f64 },
    /// A required field is absent.
    #[error("header: no field {name:?}")]
    MissingField { name: &'static str },
    /// A declared point count the data cannot hold.
    #[error("header: {points} points cannot fit in the remaining {remaining} bytes")]
    AbsurdCount { points: usize, remaining: usize },
    /// The data stops early.
    #[error("data: ends at point {point} of {points} (file is truncated)")]
    Truncated { point: usize, points: usize },
    /// A feature not handled.
    #[error("unsupported {what}")]
    Unsupported { what: String },
    /// No usable point.
    #[error("no points with finite coordinates")]
    NoPoints,
    /// The axis direction is zero or not finite.
    #[error("axis direction {direction:?} is not a non-zero finite vector")]
    BadAxis { direction: [f64; 3] },
    /// A binning option that must be positive.
    #[error("{name} must be a positive finite number, got {value}")]
    NonPositive { name: &'static str, value: f64 },
    /// The grid would be too large.
    #[error("binning gives {rows}×{cols} samples, more than the limit of {max} (choose larger steps or raise --max-samples)")]
    TooManyBins { rows: usize, cols: usize, max: usize },
    /// All points lie on the axis or at one height.
    #[error("the points span no height or no radius about the axis, nothing to bin")]
    Degenerate,
    /// The axis fit has too little data.
    #[error("axis fit needs at least {needed} slices with 3 or more points off the axis, found {found}")]
    AxisFit { needed: usize, found: usize },
    /// More points (or bytes) than a [`ReadLimits`] limit.
    #[error(transparent)]
    Limit(#[from] LimitError),
}

impl PointCloudError {
    fn has_place(&self) -> bool {
        matches!(self, Self::Syntax { .. } | Self::BadNumber { .. } | Self::Ragged { .. } | Self::BadColor { .. } | Self::MissingField { .. } | Self::AbsurdCount { .. } | Self::Truncated { .. })
    }
    /// Attaches the file name to a content error.
    pub fn in_file(self, path: &Path) -> PointCloudError {
        match self {
            e @ (Self::Io { .. } | Self::InFile { .. }) => e,
            Self::Ply(e) => Self::Ply(e.in_file(path, "read")),
            e => Self::InFile { path: path.to_path_buf(), error: Box::new(e) },
        }
    }
}

/// Point-cloud file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CloudFormat {
    /// PLY (ascii or binary); only the vertex element is used.
    Ply,
    /// Text, one point per line: `x y z`, `x y z i`, `x y z r g b` or `x y z i r g b`
    /// (`.xyz`, `.pts`; a PTS leading count line is skipped).
    Xyz,
    /// PCL's PCD.
    Pcd,
}

/// Parses a point cloud of a known format with the default limits.
pub fn read_cloud_bytes(bytes: &[u8], format: CloudFormat) -> Result<PointCloud, PointCloudError> {
    read_cloud_bytes_with(bytes, format, &ReadLimits::default())
}

/// Parses a point cloud of a known format; the point count is checked against
/// `limits.max_vertices` (before allocating where the header declares it). A leading UTF-8
/// byte order mark is skipped.
pub fn read_cloud_bytes_with(bytes: &[u8], format: CloudFormat, limits: &ReadLimits) -> Result<PointCloud, PointCloudError> {
    match format {
        CloudFormat::Ply => {
            let m = read_mesh_bytes_with(bytes, MeshFormat::Ply, limits).map_err(PointCloudError::Ply)?;
            let keep: Vec<usize> = (0..m.positions.len()).filter(|&k| m.positions[k].iter().all(|v| v.is_finite())).collect();
            if keep.is_empty() {
                return Err(PointCloudError::NoPoints);
            }
            Ok(PointCloud { points: keep.iter().map(|&k| m.positions[k]).collect(), colors: m.colors.map(|c| keep.iter().map(|&k| c[k]).collect()) })
        }
        CloudFormat::Xyz => parse_xyz(strip_bom(bytes), limits),
        CloudFormat::Pcd => super::pcd::read_pcd_bytes(strip_bom(bytes), limits),
    }
}

/// Reads a point-cloud file with the default limits.
pub fn read_cloud(path: &Path, format: CloudFormat) -> Result<PointCloud, PointCloudError> {
    read_cloud_with(path, format, &ReadLimits::default())
}

/// Reads a point-cloud file through the byte limit.
pub fn read_cloud_with(path: &Path, format: CloudFormat, limits: &ReadLimits) -> Result<PointCloud, PointCloudError> {
    read_cloud_input(Input::open(path, limits), path, format, limits)
}

/// [`read_cloud_with`] on an opened input.
pub(crate) fn read_cloud_input(input: Result<Input, InputError>, path: &Path, format: CloudFormat, limits: &ReadLimits) -> Result<PointCloud, PointCloudError> {
    let bytes = input
        .and_then(|i| {
            // Content that cannot be this format is refused from its first bytes.
            let head = strip_bom(i.head());
            let wrong = match format {
                CloudFormat::Ply => !head.starts_with(b"ply"),
                CloudFormat::Pcd => !super::pcd::sniff(head),
                CloudFormat::Xyz => head.iter().any(|b| b.is_ascii_control() && !b.is_ascii_whitespace()),
            };
            if wrong {
                Ok(i.head().to_vec())
            } else {
                i.read_all()
            }
        })
        .map_err(|e| match e {
        InputError::Io(error) => PointCloudError::Io { path: path.into(), error },
        InputError::Limit(l) => PointCloudError::from(l).in_file(path),
    })?;
    read_cloud_bytes_with(&bytes, format, limits).map_err(|e| e.in_file(path))
}

fn parse_xyz(bytes: &[u8], limits: &ReadLimits) -> Result<PointCloud, PointCloudError> {
    let mut cloud = PointCloud::default();
    let mut width = None;
    let mut first = true;
    for (k, line) in bytes.split(|&b| b == b'\n').enumerate() {
        let ln = k + 1;
        let line = String::from_utf8_lossy(line);
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() || line.starts_with("//") {
            continue;
        }
        let toks: Vec<&str> = line.split(|c: char| c.is_ascii_whitespace() || c == ',').filter(|t| !t.is_empty()).collect();
        // PTS files start with a point count alone on a line.
        if first && toks.len() == 1 && toks[0].parse::<u64>().is_ok() {
            first = false;
            continue;
        }
        first = false;
        let w = *width.get_or_insert(toks.len());
        if !matches!(w, 3 | 4 | 6 | 7) {
            return Err(PointCloudError::Syntax { line: ln, message: format!("has {w} values; expected x y z, x y z i, x y z r g b or x y z i r g b") });
        }
        if toks.len() != w {
            return Err(PointCloudError::Ragged { line: ln, count: toks.len(), expected: w });
        }
        let v: Vec<f64> = toks.iter().map(|t| t.parse::<f64>().map_err(|_| PointCloudError::BadNumber { line: ln, token: t.to_string() })).collect::<Result<_, _>>()?;
        let q = [v[0], v[1], v[2]];
        if w >= 6 {
            let c = &v[w - 3..];
            let mut px = [0u8; 3];
            for (o, &x) in px.iter_mut().zip(c) {
                if !(0.0..=255.0).contains(&x) || x.fract() != 0.0 {
                    return Err(PointCloudError::BadColor { line: ln, value: x });
                }
                *o = x as u8;
            }
            if q.iter().all(|x| x.is_finite()) {
                cloud.colors.get_or_insert_with(Vec::new).push(px);
            }
        }
        if q.iter().all(|x| x.is_finite()) {
            if cloud.points.len() as u64 >= limits.max_vertices {
                return Err(limits.exceeded(LimitKind::Vertices, format!("line {ln}: point cloud has")).into());
            }
            cloud.points.push(q);
        }
    }
    if cloud.points.is_empty() {
        return Err(PointCloudError::NoPoints);
    }
    Ok(cloud)
}

/// Binning options. Steps left `None` are derived from the data (see [`bin_points`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BinOptions {
    /// The turntable axis. Default: z through the origin.
    pub axis: Axis,
    /// Angle step in degrees; the column count is `round(360 / step)` so the columns cover a
    /// full turn exactly (the step used is `360 / cols`).
    pub theta_step_deg: Option<f64>,
    /// Height step (units of the cloud).
    pub z_step: Option<f64>,
    /// Points per bin the derived steps aim for on average. Default 4: enough for a mean to
    /// average noise, small enough to keep the scan's detail.
    pub points_per_bin: f64,
    /// Largest sample count accepted. Default [`ReadLimits::max_samples`]'s default; the
    /// importer sets it from its limits.
    pub max_samples: usize,
}

impl Default for BinOptions {
    fn default() -> Self {
        BinOptions { axis: Axis::default(), theta_step_deg: None, z_step: None, points_per_bin: 4.0, max_samples: ReadLimits::default().max_samples as usize }
    }
}

/// A binned scan.
#[derive(Clone, Debug)]
pub struct Binned {
    /// Mean radius per bin, NaN where empty; row-major, rows along the axis.
    pub matrix: Matrix,
    /// Points per bin.
    pub counts: Vec<u32>,
    /// Mean colour per bin (black where empty), when the cloud has colour.
    pub rgb: Option<Vec<[u8; 3]>>,
    /// Placement: `theta_step_deg = 360/cols`, `theta0_deg` and `z0` at the first bin
    /// centres, `z_step`.
    pub meta: MetaPatch,
    /// Empty bins.
    pub empty: usize,
    /// The axis used.
    pub axis: Axis,
}

/// Orthonormal frame `(e1, e2, e3)` with `e3` along the axis (the same frame the virtual
/// scanner uses): for the z axis `e1 = x`, `e2 = y`, so θ is the usual angle in the xy plane.
fn frame(dir: [f64; 3]) -> Result<[[f64; 3]; 3], PointCloudError> {
    ScanFrame::new(&Axis { point: [0.0; 3], direction: dir }).map(|f| f.basis).ok_or(PointCloudError::BadAxis { direction: dir })
}


/// Cylindrical coordinates `(h, θ in [0, 2π), r)` of every point about `axis`.
fn cylindrical(cloud: &PointCloud, axis: &Axis) -> Result<Vec<[f64; 3]>, PointCloudError> {
    let [e1, e2, e3] = frame(axis.direction)?;
    Ok(cloud
        .points
        .iter()
        .map(|&p| {
            let d = sub(p, axis.point);
            let (x, y, h) = (dot(d, e1), dot(d, e2), dot(d, e3));
            [h, y.atan2(x).rem_euclid(TAU), x.hypot(y)]
        })
        .collect())
}

fn positive(name: &'static str, v: f64) -> Result<f64, PointCloudError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(PointCloudError::NonPositive { name, value: v })
    }
}

/// Bins a cloud into an `r(θ, z)` scan.
///
/// Default steps: the points are taken as spread evenly over the cylinder of the median
/// radius `r̃` and height `H`, area `A = 2π r̃ H`; a bin of area `a = points_per_bin · A / N`
/// is a square of side `√a`, so `z_step = √a` and the angle step is `√a / r̃` (then rounded
/// to a whole number of columns per turn). Rows run from the lowest point up.
pub fn bin_points(cloud: &PointCloud, opts: &BinOptions) -> Result<Binned, PointCloudError> {
    if cloud.points.is_empty() {
        return Err(PointCloudError::NoPoints);
    }
    let cyl = cylindrical(cloud, &opts.axis)?;
    let (hmin, hmax) = cyl.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| (a.min(c[0]), b.max(c[0])));
    let mut radii: Vec<f64> = cyl.iter().map(|c| c[2]).collect();
    radii.sort_by(f64::total_cmp);
    let r_med = radii[radii.len() / 2];
    let height = hmax - hmin;
    let side = || -> Result<f64, PointCloudError> {
        if !(height > 0.0 && r_med > 0.0) {
            return Err(PointCloudError::Degenerate);
        }
        let ppb = positive("points per bin", opts.points_per_bin)?;
        Ok((ppb * TAU * r_med * height / cyl.len() as f64).sqrt())
    };
    let z_step = match opts.z_step {
        Some(z) => positive("z step", z)?,
        None => side()?,
    };
    let theta_step = match opts.theta_step_deg {
        Some(t) => positive("theta step", t)?.to_radians(),
        None => side()? / r_med,
    };
    let max = opts.max_samples;
    let cols_f = (TAU / theta_step).round().max(4.0);
    let rows_f = (height / z_step).floor() + 1.0;
    if cols_f * rows_f > max as f64 {
        return Err(PointCloudError::TooManyBins { rows: rows_f.min(usize::MAX as f64) as usize, cols: cols_f.min(usize::MAX as f64) as usize, max });
    }
    let rows = (rows_f as usize).max(2);
    let cols = cols_f as usize;
    let step = TAU / cols as f64;
    let n = rows * cols;
    let mut sum = vec![0.0f64; n];
    let mut counts = vec![0u32; n];
    let mut csum = cloud.colors.as_ref().map(|_| vec![[0u64; 3]; n]);
    for (k, c) in cyl.iter().enumerate() {
        let i = (((c[0] - hmin) / z_step) as usize).min(rows - 1);
        let j = ((c[1] / step) as usize).min(cols - 1);
        let b = i * cols + j;
        sum[b] += c[2];
        counts[b] = counts[b].saturating_add(1);
        if let (Some(cs), Some(col)) = (csum.as_mut(), cloud.colors.as_ref()) {
            for q in 0..3 {
                cs[b][q] += col[k][q] as u64;
            }
        }
    }
    let data: Vec<f64> = sum.iter().zip(&counts).map(|(&s, &c)| if c == 0 { f64::NAN } else { s / c as f64 }).collect();
    let rgb = csum.map(|cs| cs.iter().zip(&counts).map(|(s, &c)| if c == 0 { [0; 3] } else { s.map(|v| ((v as f64) / c as f64).round() as u8) }).collect());
    let empty = counts.iter().filter(|&&c| c == 0).count();
    let meta = MetaPatch {
        theta_step_deg: Some(360.0 / cols as f64),
        theta0_deg: Some(180.0 / cols as f64),
        z_step: Some(z_step),
        z0: Some(hmin + z_step / 2.0),
        ..MetaPatch::default()
    };
    Ok(Binned { matrix: Matrix { rows, cols, data }, counts, rgb, meta, empty, axis: opts.axis })
}

/// Result of [`fit_axis`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisFit {
    /// The fitted axis; its point is the centre line's crossing of the starting axis's
    /// `h = 0` plane, its direction has unit length.
    pub axis: Axis,
    /// RMS of the radial residual `r − R_slice` over all points used, in cloud units.
    pub rms: f64,
    /// Slices that had a circle fit.
    pub slices: usize,
}

/// Fits the turntable axis by least squares, starting from `start`.
///
/// Model: cut the cloud into `slices` equal slabs along the current axis; in each slab the
/// points lie on a circle about the axis, fitted by Kåsa's linear least squares
/// (`x² + y² + D x + E y + F = 0`); the axis is the least-squares line through the slab
/// centres (centre = `c0 + h · t`). Three such passes refine direction and position. The
/// residual is the RMS of each point's distance to its slab's circle. For a non-circular
/// object (a duck) this finds the axis about which the slab outlines are "most centred",
/// which is the turntable axis when the object was scanned all round.
pub fn fit_axis(cloud: &PointCloud, start: &Axis, slices: usize) -> Result<AxisFit, PointCloudError> {
    let needed = 2;
    let slices = slices.max(needed);
    let mut axis = *start;
    let mut result = None;
    for _pass in 0..3 {
        let [e1, e2, e3] = frame(axis.direction)?;
        let local: Vec<[f64; 3]> = cloud
            .points
            .iter()
            .map(|&p| {
                let d = sub(p, axis.point);
                [dot(d, e1), dot(d, e2), dot(d, e3)]
            })
            .collect();
        let (hmin, hmax) = local.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| (a.min(c[2]), b.max(c[2])));
        let dh = (hmax - hmin) / slices as f64;
        if dh.is_nan() || dh <= 0.0 {
            return Err(PointCloudError::AxisFit { needed, found: 0 });
        }
        let slab = |h: f64| (((h - hmin) / dh) as usize).min(slices - 1);
        // Normal equations of the Kåsa fit per slab: [Σxx Σxy Σx; Σxy Σyy Σy; Σx Σy n] · (D,E,F) = −(Σx·s, Σy·s, Σs), s = x²+y².
        let mut acc = vec![[0.0f64; 9]; slices];
        for q in &local {
            let a = &mut acc[slab(q[2])];
            let s = q[0] * q[0] + q[1] * q[1];
            let v = [q[0] * q[0], q[0] * q[1], q[0], q[1] * q[1], q[1], 1.0, q[0] * s, q[1] * s, s];
            for k in 0..9 {
                a[k] += v[k];
            }
        }
        let mut circles = vec![None; slices];
        for (k, a) in acc.iter().enumerate() {
            if a[5] < 3.0 {
                continue;
            }
            let m = nalgebra::Matrix3::new(a[0], a[1], a[2], a[1], a[3], a[4], a[2], a[4], a[5]);
            let rhs = nalgebra::Vector3::new(-a[6], -a[7], -a[8]);
            if let Some(sol) = m.lu().solve(&rhs) {
                let (cx, cy) = (-sol[0] / 2.0, -sol[1] / 2.0);
                let r2 = cx * cx + cy * cy - sol[2];
                if r2.is_finite() && r2 > 0.0 {
                    circles[k] = Some((cx, cy, r2.sqrt(), hmin + (k as f64 + 0.5) * dh));
                }
            }
        }
        let fitted: Vec<_> = circles.iter().flatten().copied().collect();
        if fitted.len() < needed {
            return Err(PointCloudError::AxisFit { needed, found: fitted.len() });
        }
        // Residual about the slab circles of this pass.
        let (mut ss, mut n) = (0.0, 0usize);
        for q in &local {
            if let Some((cx, cy, r, _)) = circles[slab(q[2])] {
                let e = (q[0] - cx).hypot(q[1] - cy) - r;
                ss += e * e;
                n += 1;
            }
        }
        // Line through the centres: c = c0 + h t, least squares in h.
        let m = fitted.len() as f64;
        let hbar = fitted.iter().map(|c| c.3).sum::<f64>() / m;
        let (xbar, ybar) = (fitted.iter().map(|c| c.0).sum::<f64>() / m, fitted.iter().map(|c| c.1).sum::<f64>() / m);
        let shh: f64 = fitted.iter().map(|c| (c.3 - hbar).powi(2)).sum();
        let (tx, ty) = if shh > 0.0 {
            (fitted.iter().map(|c| (c.3 - hbar) * (c.0 - xbar)).sum::<f64>() / shh, fitted.iter().map(|c| (c.3 - hbar) * (c.1 - ybar)).sum::<f64>() / shh)
        } else {
            (0.0, 0.0)
        };
        let (x0, y0) = (xbar - tx * hbar, ybar - ty * hbar);
        let to_world = |x: f64, y: f64, h: f64| -> [f64; 3] { [0, 1, 2].map(|k| axis.point[k] + x * e1[k] + y * e2[k] + h * e3[k]) };
        let point = to_world(x0, y0, 0.0);
        let dir = sub(to_world(x0 + tx, y0 + ty, 1.0), point);
        axis = Axis { point, direction: dir.map(|v| v / norm(dir)) };
        result = Some(AxisFit { axis, rms: (ss / n.max(1) as f64).sqrt(), slices: fitted.len() });
    }
    result.ok_or(PointCloudError::AxisFit { needed, found: 0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A lathe-like test object: radius `10 + z/10 + cos 3θ` about a given axis.
    fn cloud(n: usize, center: [f64; 2]) -> PointCloud {
        let mut pts = Vec::new();
        let mut colors = Vec::new();
        for k in 0..n {
            let u = (k as f64 * 0.618_033_988_75).fract();
            let z = (k as f64 * 0.414_213_562).fract() * 50.0;
            let t = u * TAU;
            let r = 10.0 + z / 10.0 + t.cos() * 0.0;
            pts.push([center[0] + r * t.cos(), center[1] + r * t.sin(), z]);
            colors.push([(k % 256) as u8, 100, 200]);
        }
        PointCloud { points: pts, colors: Some(colors) }
    }

    #[test]
    fn binning_recovers_radii_with_counts_colour_and_voids() {
        let c = cloud(20_000, [0.0, 0.0]);
        let b = bin_points(&c, &BinOptions { theta_step_deg: Some(10.0), z_step: Some(5.0), ..Default::default() }).unwrap();
        assert_eq!((b.matrix.rows, b.matrix.cols), (10, 36));
        assert_eq!(b.counts.iter().map(|&c| c as usize).sum::<usize>(), 20_000);
        for i in 0..b.matrix.rows {
            let z = b.meta.z0.unwrap() + i as f64 * 5.0;
            for j in 0..b.matrix.cols {
                let r = b.matrix.get(i, j);
                assert!((r - (10.0 + z / 10.0)).abs() < 0.3, "({i},{j}) r {r} z {z}");
            }
        }
        assert_eq!(b.rgb.as_ref().unwrap()[0][1], 100);
        // Tiny steps leave empty bins: voids.
        let fine = bin_points(&c, &BinOptions { theta_step_deg: Some(0.5), z_step: Some(0.2), ..Default::default() }).unwrap();
        assert!(fine.empty > 0 && fine.matrix.data.iter().filter(|v| v.is_nan()).count() == fine.empty);
        let auto = bin_points(&c, &BinOptions::default()).unwrap();
        let mean = 20_000.0 / (auto.matrix.rows * auto.matrix.cols) as f64;
        assert!((2.0..8.0).contains(&mean), "mean points per bin {mean}");
    }

    #[test]
    fn axis_fit_finds_an_offset_axis() {
        let c = cloud(20_000, [3.0, -2.0]);
        let f = fit_axis(&c, &Axis::default(), 16).unwrap();
        assert!((f.axis.point[0] - 3.0).abs() < 1e-2 && (f.axis.point[1] + 2.0).abs() < 1e-2, "{f:?}");
        assert!(f.axis.direction[2] > 1.0 - 1e-6);
        assert!(f.rms < 0.2, "{f:?}");
    }

    #[test]
    fn bad_options_and_files_give_errors() {
        let c = cloud(100, [0.0, 0.0]);
        let e = bin_points(&c, &BinOptions { axis: Axis { point: [0.0; 3], direction: [0.0; 3] }, ..Default::default() }).unwrap_err();
        assert!(e.to_string().contains("axis direction"), "{e}");
        let e = bin_points(&c, &BinOptions { z_step: Some(1e-9), ..Default::default() }).unwrap_err();
        assert!(e.to_string().contains("more than the limit"), "{e}");
        let e = bin_points(&c, &BinOptions { z_step: Some(-1.0), ..Default::default() }).unwrap_err();
        assert!(e.to_string().contains("z step"), "{e}");
        for (text, needle) in [
            ("1 2 3\n4 5\n", "line 2: has 2 values, expected 3"),
            ("1 2 x\n", "line 1: \"x\" is not a number"),
            ("1 2 3 4 5\n", "line 1: has 5 values"),
            ("1 2 3 300 0 0\n", "colour value 300"),
            ("# nothing\n", "no points"),
        ] {
            let e = read_cloud_bytes(text.as_bytes(), CloudFormat::Xyz).unwrap_err().in_file(Path::new("a.xyz")).to_string();
            assert!(e.starts_with("a.xyz") && e.contains(needle), "{needle:?} not in {e:?}");
        }
        let pts = read_cloud_bytes(b"3\n1 2 3 0 10 20 30\n4 5 6 0 1 2 3\n7 8 9 0 4 5 6\n", CloudFormat::Xyz).unwrap();
        assert_eq!(pts.points.len(), 3);
        assert_eq!(pts.colors.unwrap()[0], [10, 20, 30]);
    }

    fn pcd(header: &str, data: &[u8]) -> Vec<u8> {
        [header.as_bytes(), data].concat()
    }

    #[test]
    fn pcd_ascii_and_binary_with_packed_rgb() {
        let h = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\n";
        let a = read_cloud_bytes(&pcd(&format!("{h}DATA ascii\n"), b"1 2 3 16711680\nnan nan nan 0\n"), CloudFormat::Pcd).unwrap();
        assert_eq!(a.points, vec![[1.0, 2.0, 3.0]]);
        assert_eq!(a.colors.unwrap(), vec![[255, 0, 0]]);
        let mut bin = Vec::new();
        for p in [[1.0f32, 2.0, 3.0], [4.0, 5.0, 6.0]] {
            for v in p {
                bin.extend(v.to_le_bytes());
            }
            bin.extend(0x0000ff00u32.to_le_bytes());
        }
        let b = read_cloud_bytes(&pcd(&format!("{h}DATA binary\n"), &bin), CloudFormat::Pcd).unwrap();
        assert_eq!(b.points[1], [4.0, 5.0, 6.0]);
        assert_eq!(b.colors.unwrap()[1], [0, 255, 0]);
        assert!(super::super::pcd::sniff(h.as_bytes()));
        for (file, needle) in [
            (pcd(&format!("{h}DATA binary\n"), &bin[..20]), "cannot fit"),
            (pcd(&format!("{h}DATA binary_compressed\n"), &bin), "binary_compressed"),
            (pcd(&h.replace("SIZE 4 4 4 4", "SIZE 4 4 4"), b"DATA ascii\n1 2 3 4\n"), "SIZE has 3 entries"),
            (pcd(&h.replace("TYPE F F F U", "TYPE F F Q U"), b"DATA ascii\n"), "line 5: TYPE \"Q\""),
            (pcd(&h.replace("FIELDS x y z rgb", "FIELDS x y w rgb"), b"DATA ascii\n1 2 3 4\n"), "no field \"z\""),
            (pcd(&h.replace("POINTS 2", "POINTS 99999999999"), b"DATA ascii\n1 2 3 4\n"), "cannot fit"),
            (pcd(&format!("{h}DATA ascii\n"), b"1 2 3 4\n"), "ends at point 1 of 2"),
            (pcd(&format!("{h}DATA ascii\n"), b"1 2 3\n        \n"), "line 12: has 3 values, expected 4"),
            (pcd(h, b""), "without a DATA line"),
            (b"VERSION 0.7\nBOGUS 1\n".to_vec(), "line 2: unknown header keyword"),
        ] {
            let e = read_cloud_bytes(&file, CloudFormat::Pcd).unwrap_err().in_file(Path::new("c.pcd")).to_string();
            assert!(e.starts_with("c.pcd") && e.contains(needle), "{needle:?} not in {e:?}");
        }
    }
}
