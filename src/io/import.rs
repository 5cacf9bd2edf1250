//! Scanner inputs other than matrices: recognising the format and turning the file into a
//! matrix with placement metadata (Cyberware, point clouds, depth images).
//!
//! The format is recognised from the content first (Cyberware magic, `ply`, PCD header
//! keywords, PNG/TIFF signatures, NPY magic), then from the extension (`.cyb`, `.ply`,
//! `.pcd`, `.xyz`, `.pts`, `.png`, `.tif`/`.tiff`, `.npy`); anything else is a text matrix.
//! XYZ/PTS text is known by extension only: content-wise it is a 3- to 7-column matrix.

use super::cyberware::{self, CyberwareError, CyberwareOptions};
use super::depth::{self, DepthError, DepthOptions, ImageFormat};
use super::limits::{Input, InputError, ReadLimits};
use super::npy::Matrix;
use super::pcd;
use super::pointcloud::{self, AxisFit, BinOptions, CloudFormat, PointCloudError};
use super::scan_file::MetaPatch;
use std::path::Path;

/// Input formats of `read_scan` / `orgmesh import`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputFormat {
    Npy,
    Text,
    Cyberware,
    Ply,
    Xyz,
    Pcd,
    Png,
    Tiff,
}

impl InputFormat {
    /// From the content's first bytes.
    pub fn sniff(bytes: &[u8]) -> Option<InputFormat> {
        if bytes.starts_with(b"\x93NUMPY") {
            Some(InputFormat::Npy)
        } else if cyberware::sniff(bytes) {
            Some(InputFormat::Cyberware)
        } else if bytes.starts_with(b"ply\n") || bytes.starts_with(b"ply\r\n") {
            Some(InputFormat::Ply)
        } else if depth::is_png(bytes) {
            Some(InputFormat::Png)
        } else if depth::is_tiff(bytes) {
            Some(InputFormat::Tiff)
        } else if pcd::sniff(bytes) {
            Some(InputFormat::Pcd)
        } else {
            None
        }
    }
    /// From the extension (case-insensitive).
    pub fn from_extension(path: &Path) -> Option<InputFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "npy" => InputFormat::Npy,
            "cyb" => InputFormat::Cyberware,
            "ply" => InputFormat::Ply,
            "xyz" | "pts" => InputFormat::Xyz,
            "pcd" => InputFormat::Pcd,
            "png" => InputFormat::Png,
            "tif" | "tiff" => InputFormat::Tiff,
            "txt" | "csv" | "dat" => InputFormat::Text,
            _ => return None,
        })
    }
    /// Content first, then extension, then text.
    pub fn detect(path: &Path, bytes: &[u8]) -> InputFormat {
        Self::sniff(bytes).or_else(|| Self::from_extension(path)).unwrap_or(InputFormat::Text)
    }
    /// Point-cloud formats.
    pub fn is_cloud(self) -> bool {
        matches!(self, InputFormat::Ply | InputFormat::Xyz | InputFormat::Pcd)
    }
}

/// Options of the non-matrix readers.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImportOptions {
    /// Force a format instead of recognising it.
    pub format: Option<InputFormat>,
    /// Cyberware options.
    pub cyberware: CyberwareOptions,
    /// Point-cloud binning.
    pub bin: BinOptions,
    /// Fit the axis (starting from `bin.axis`) before binning. Default false.
    pub axis_fit: bool,
    /// Depth-image scale and offset; `None` takes the sidecar's `depth_scale`/`depth_offset`,
    /// else [`DepthOptions::default`].
    pub depth: Option<DepthOptions>,
    /// Resource limits of every reader (and of the binned grid: `max_samples`).
    pub limits: ReadLimits,
}

/// A file turned into a matrix with what the file says about its placement.
#[derive(Clone, Debug)]
pub struct Imported {
    /// Format read.
    pub format: InputFormat,
    /// Radii (NaN = void).
    pub matrix: Matrix,
    /// Placement from the file (steps, origin, units).
    pub meta: MetaPatch,
    /// Per-sample colour.
    pub rgb: Option<Vec<[u8; 3]>>,
    /// Point clouds: points per bin.
    pub counts: Option<Vec<u32>>,
    /// Point clouds: the axis fit, when asked for.
    pub axis_fit: Option<AxisFit>,
    /// Point clouds: points read.
    pub points: Option<usize>,
}

/// Errors of [`import`]; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error(transparent)]
    Cyberware(#[from] CyberwareError),
    #[error(transparent)]
    PointCloud(#[from] PointCloudError),
    #[error(transparent)]
    Depth(#[from] DepthError),
    /// The file cannot be read.
    #[error("cannot read {}: {error}", .path.display())]
    Io { path: std::path::PathBuf, error: std::io::Error },
}

/// Reads a Cyberware, point-cloud or depth-image file (matrices are `read_scan`'s).
/// `sidecar_depth` is the sidecar's depth scale/offset, used when `opts.depth` is `None`.
pub fn import(path: &Path, format: InputFormat, opts: &ImportOptions, sidecar_depth: Option<DepthOptions>) -> Result<Imported, ImportError> {
    let input = Input::open(path, &opts.limits).map_err(|e| match e {
        InputError::Io(error) => ImportError::Io { path: path.into(), error },
        InputError::Limit(l) => DepthError::InFile { path: path.into(), error: Box::new(l.into()) }.into(),
    })?;
    import_input(input, path, format, opts, sidecar_depth)
}

/// [`import`] on an opened input: each format reads no more of it than it needs.
pub(crate) fn import_input(input: Input, path: &Path, format: InputFormat, opts: &ImportOptions, sidecar_depth: Option<DepthOptions>) -> Result<Imported, ImportError> {
    let limits = &opts.limits;
    let base = |matrix, meta| Imported { format, matrix, meta, rgb: None, counts: None, axis_fit: None, points: None };
    match format {
        InputFormat::Cyberware => {
            let c = cyberware::read_cyberware_input(input, path, &opts.cyberware, limits)?;
            Ok(base(c.matrix, c.meta))
        }
        InputFormat::Ply | InputFormat::Xyz | InputFormat::Pcd => {
            let cloud = pointcloud::read_cloud_input(Ok(input), path, cloud_format(format), limits)?;
            bin_cloud(cloud, format, opts).map_err(|e| e.in_file(path).into())
        }
        InputFormat::Png | InputFormat::Tiff => {
            let d = opts.depth.or(sidecar_depth).unwrap_or_default();
            Ok(base(depth::read_depth_input(input, path, image_format(format), &d, limits)?, MetaPatch::default()))
        }
        InputFormat::Npy | InputFormat::Text => {
            let m = if format == InputFormat::Npy { super::npy::read_npy_input(input, path, limits) } else { super::text::read_text_input(input, path, limits) };
            let m = m.map_err(|e| DepthError::Decode { format: "matrix", message: e.to_string() })?;
            Ok(base(m, MetaPatch::default()))
        }
    }
}

fn cloud_format(format: InputFormat) -> CloudFormat {
    match format {
        InputFormat::Ply => CloudFormat::Ply,
        InputFormat::Pcd => CloudFormat::Pcd,
        _ => CloudFormat::Xyz,
    }
}

fn image_format(format: InputFormat) -> ImageFormat {
    if format == InputFormat::Png { ImageFormat::Png } else { ImageFormat::Tiff }
}

/// Fits the axis when asked, then bins (the grid is held to `opts.limits.max_samples`).
fn bin_cloud(cloud: pointcloud::PointCloud, format: InputFormat, opts: &ImportOptions) -> Result<Imported, PointCloudError> {
    let mut bin = opts.bin;
    bin.max_samples = opts.limits.max_samples.min(usize::MAX as u64) as usize;
    let fit = if opts.axis_fit {
        // One slice per ~4 mean spacings is plenty; 16 keeps each fit well fed.
        let f = pointcloud::fit_axis(&cloud, &bin.axis, 16)?;
        bin.axis = f.axis;
        Some(f)
    } else {
        None
    };
    let b = pointcloud::bin_points(&cloud, &bin)?;
    Ok(Imported { format, matrix: b.matrix, meta: b.meta, rgb: b.rgb, counts: Some(b.counts), axis_fit: fit, points: Some(cloud.points.len()) })
}

/// [`import`] on bytes (no file name in the errors).
pub fn import_bytes(bytes: &[u8], format: InputFormat, opts: &ImportOptions, sidecar_depth: Option<DepthOptions>) -> Result<Imported, ImportError> {
    let limits = &opts.limits;
    let base = |matrix, meta| Imported { format, matrix, meta, rgb: None, counts: None, axis_fit: None, points: None };
    match format {
        InputFormat::Cyberware => {
            let c = cyberware::read_cyberware_bytes_with(bytes, &opts.cyberware, limits)?;
            Ok(base(c.matrix, c.meta))
        }
        InputFormat::Ply | InputFormat::Xyz | InputFormat::Pcd => {
            let cloud = pointcloud::read_cloud_bytes_with(bytes, cloud_format(format), limits)?;
            Ok(bin_cloud(cloud, format, opts)?)
        }
        InputFormat::Png | InputFormat::Tiff => {
            let d = opts.depth.or(sidecar_depth).unwrap_or_default();
            Ok(base(depth::read_depth_bytes_with(bytes, image_format(format), &d, limits)?, MetaPatch::default()))
        }
        InputFormat::Npy | InputFormat::Text => {
            // Not reached through read_scan; parse for completeness.
            let m = if format == InputFormat::Npy { super::npy::read_npy_bytes_with(bytes, limits) } else { super::text::parse_text_bytes_with(bytes, limits) };
            let m = m.map_err(|e| DepthError::Decode { format: "matrix", message: e.to_string() })?;
            Ok(base(m, MetaPatch::default()))
        }
    }
}
