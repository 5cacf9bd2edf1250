//! The `orgmesh` command line. It uses only the library's public API.

use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use orgmesh::io::depth::{auto_scale, write_npy_rgb_to, write_png16_to, write_text_to, DepthOptions};
use orgmesh::io::import::{ImportOptions, Imported, InputFormat};
use orgmesh::io::pointcloud::BinOptions;
use orgmesh::io::cyberware::CyberwareOptions;
use orgmesh::io::scan_file::{read_meta, read_scan_with, sidecar_of, sidecar_path, MetaPatch, FRAME_KEY, REPORT_KEY};
use orgmesh::io::atomic::Batch;
use orgmesh::io::fem::FemFormat;
use orgmesh::io::outputs::OutputSet;
use orgmesh::io::npy::{write_npy_to, write_npy_u8_to};
use orgmesh::ops::graft::{fuse, graft, patch_size, FuseOptions, GraftOptions, Offset, PatchSampling, Window};
use orgmesh::ops::kernels::{Kernel, UserKernel};
use orgmesh::ops::modify::{modify, ModifySpec, Target};
use orgmesh::ops::spikes::{DenoiseOptions, SpikeOptions};
use orgmesh::ops::{changes, run_step, OpError, Step};
use orgmesh::scan::voids::fill_voids;
use orgmesh::io::{parse_count, read_matrix_with, read_mesh_with, write_mesh_to, Encoding, Matrix, MatrixError, MeshFormat, MeshIoError, ReadLimits, WriteOptions};
use orgmesh::scan::resample::{resample, Resample, ResampleMode};
use orgmesh::scan::ClosureSpec;
use orgmesh::{reconstruct, scan_mesh, synth, Axis, CapStyle, NoiseOptions, ScanOptions, MeshKind, Mode, ReconstructOptions, SampleStatus, Sampling, Scan, VoidPolicy};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

mod cli {
    pub mod boolean;
    pub mod compare;
    pub mod console;
    pub mod fragment;
    pub mod merge;
    pub mod object;
    pub mod picture;
    pub mod render;
    pub mod step;
}

const EXIT_CODES: &str = "Exit codes (every command): 0 success; 1 an input or option error (nothing is written); \
2 an input file cannot be read (missing, unreadable, malformed, not in the format it claims); 3 not a valid solid \
(`check`). `-` names standard output for `-o` (with --output-format) and --report of reconstruct and demo, and \
standard input for an NPY scan.";

#[derive(Parser)]
#[command(name = "orgmesh", version, about = "Topology-first watertight solids from cylindrical range scans", after_help = EXIT_CODES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// No progress bars, notes or result line (warnings and errors are still said).
    #[arg(long, short = 'q', global = true)]
    quiet: bool,
    /// Print the result as one JSON object on standard output (the command's report), and an
    /// error as {"error": MESSAGE, "exit_code": N}.
    #[arg(long, global = true)]
    json: bool,
    /// Flush every output to disk before it is renamed into place, so it survives a power
    /// loss (outputs are always written to a temporary and renamed, so no reader sees a
    /// partial file; the flush costs about 1 s per GB).
    #[arg(long, global = true)]
    sync: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Reconstruct the built-in demo scan (a lobed vase with a dropout, spikes and colour).
    #[command(after_help = "Example:\n  orgmesh demo -o vase.ply --report vase.json")]
    Demo {
        /// Output mesh (.stl, .obj, .ply, .off or .3mf), or the BEM boundary mesh (.msh, .vtu);
        /// `-` writes it to standard output in the `--output-format` given.
        #[arg(short, long, default_value = "orgmesh-demo.ply")]
        output: PathBuf,
        /// The model's format, needed for `-o -` (else taken from the extension).
        #[arg(long, value_enum)]
        output_format: Option<ModelFormatArg>,
        /// Also write the report JSON here (`-`: to standard output).
        #[arg(long)]
        report: Option<PathBuf>,
    },
    /// Reconstruct a scan (NPY or text matrix, Cyberware file, point cloud or depth image)
    /// into a watertight solid.
    #[command(after_help = "Example:\n  orgmesh reconstruct fran_cut -o fran.stl --report fran.json\n  orgmesh reconstruct room.npy --mode scene -o room.step\n  orgmesh reconstruct vase.npy -o vase.msh --elements vase.inp --layers 3")]
    Reconstruct(Box<ReconstructArgs>),
    /// Virtually scan a mesh (STL, OBJ, PLY, OFF, 3MF) about an axis into a range matrix: writes
    /// SCAN.npy, its metadata sidecar SCAN.json (read back by `reconstruct`) and the axis frame
    /// SCAN.frame.json (reconstructions are in that frame; world = origin + x·e1 + y·e2 + z·e3).
    #[command(after_help = "Example:\n  orgmesh scan bunny.ply --rows 256 --cols 512 -o bunny.npy")]
    Scan(Box<ScanArgs>),
    /// Convert a scanner file (Cyberware, PLY/XYZ/PTS/PCD point cloud, PNG/TIFF depth image,
    /// or a matrix) into a scan matrix SCAN.{npy,txt,png} with its SCAN.json sidecar (and
    /// SCAN.rgb.npy when there is colour, SCAN.counts.npy for point clouds).
    #[command(after_help = "Example:\n  orgmesh import duck_pointcloud.ply --axis-fit -o duck.npy")]
    Import(Box<ImportArgs>),
    /// Clean a scan with matrix operators (spike removal, median, Gaussian, bilateral, user
    /// kernels; default: the denoise pipeline) and optionally inpaint its voids; writes the scan
    /// back with its sidecar and status mask (NAME.status.npy: which samples were replaced or
    /// filled). The face listing of any reconstruction is unchanged.
    #[command(after_help = "Example:\n  orgmesh filter fran_cut -o fran-clean.npy")]
    Filter(Box<FilterArgs>),
    /// Edit a scan's shape with an operator matrix centred at a sample or position (e.g.
    /// lengthen a nose by 20 %), or graft a window of another scan there with a feathered mask.
    #[command(after_help = "Example:\n  orgmesh modify fran-clean.npy --at-pos 187,172.8 --op sine:64x40:+0.2 -o nose.npy")]
    Modify(Box<ModifyArgs>),
    /// Fuse two scans of one object on compatible grids into one, weighted by each sample's
    /// status and each scan's confidence, feathered where a scan's coverage ends.
    #[command(after_help = "Example:\n  orgmesh fuse left.npy right.npy -o both.npy")]
    Fuse(Box<FuseArgs>),
    /// The printable fragment a restored shape adds to a broken original scanned on the same
    /// axis: restored − original per ray, with a clearance for the fit, a minimum thickness,
    /// and each connected part on its own with --split.
    #[command(after_help = "Example:\n  orgmesh fragment --original fran-clean.npy --restored nose.npy --clearance 0.1 -o nose-part.3mf")]
    Fragment(Box<cli::fragment::FragmentArgs>),
    /// Union, intersection or difference of two closed meshes (solids about different axes,
    /// fragments, any closed mesh): both checked as solids first, the result checked after;
    /// a failure is an error, an empty result a file with no faces.
    #[command(after_help = "Example:\n  orgmesh boolean scan-x.stl scan-z.stl --op intersect -o both.stl --report both.json")]
    Boolean(Box<cli::boolean::BooleanArgs>),
    /// Merge scans taken about several axes (each placed in world coordinates by its pose,
    /// SCAN.frame.json or --frame) and closed meshes into one solid: by default what all of
    /// them hold (the intersection), every input and the result checked as solids.
    #[command(after_help = "Example:
  orgmesh merge mug-z.npy mug-x.npy mug-y.npy -o mug.stl --report mug.json")]
    Merge(Box<cli::merge::MergeArgs>),
    /// Write a built-in ground-truth solid (torus, knot, mug, mushroom; millimetres) as a
    /// mesh: to scan with `orgmesh scan` about several axes and merge, to print as a target,
    /// or to compare a scanner's output against.
    #[command(after_help = "Example:\n  orgmesh object mug -o mug.ply\n  orgmesh scan mug.ply --axis 0,0.3,47,1,0,0 -o mug-x.npy")]
    Object(Box<cli::object::ObjectArgs>),
    /// Render a model or scan to PNG: shaded, perspective or orthographic, with polygon
    /// wireframes, per-vertex colour or status colours; several views make a contact sheet.
    Render(Box<cli::render::RenderArgs>),
    /// The range matrix of a scan as a PNG picture, voids and replaced samples marked, with a
    /// legend of the radius range.
    Picture(Box<cli::picture::PictureArgs>),
    /// Compare two models or scans: exact per-sample radial differences on one grid, else
    /// closest-point distances both ways (Hausdorff); figures, a report, deviation pictures.
    Compare(Box<cli::compare::CompareArgs>),
    /// Topology watermarks.
    #[command(subcommand)]
    Watermark(WatermarkCommand),
    /// Print a shell completion script to standard output.
    #[command(after_help = "Example:\n  orgmesh completions bash > ~/.local/share/bash-completion/completions/orgmesh\n  orgmesh completions zsh > ~/.zfunc/_orgmesh\n  orgmesh completions fish > ~/.config/fish/completions/orgmesh.fish")]
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Print the manual page (roff) to standard output.
    #[command(after_help = "Example:\n  orgmesh man > orgmesh.1 && man ./orgmesh.1")]
    Man,
    /// Check a mesh file (STL, OBJ, PLY, OFF, 3MF) as a solid. Exit code 0: valid solid,
    /// 3: not a valid solid, 2: the file cannot be read.
    #[command(after_help = "Example:\n  orgmesh check part.stl --json")]
    Check {
        /// Mesh file.
        file: PathBuf,
        #[command(flatten)]
        limits: LimitArgs,
        /// Faces thinner than this fraction of the bounding-box diagonal count as zero-area
        /// (default: 4 f64 ulps, about 8.9e-16; try 1e-6 for coordinates rounded to six
        /// decimals).
        #[arg(long, value_name = "FRACTION")]
        zero_area_tolerance: Option<f64>,
    },
}

#[derive(Subcommand)]
enum WatermarkCommand {
    #[command(after_help = "Example:\n  orgmesh watermark read marked.ply")]
    /// Read the watermark of a polygon file (OBJ, PLY, OFF) written with --watermark; prints
    /// the payload as hex.
    Read {
        /// Mesh file.
        file: PathBuf,
        #[command(flatten)]
        limits: LimitArgs,
    },
}

/// How much of an input the readers may take: a file above a limit is refused before it can
/// cost memory. Counts take a binary suffix K, M or G (600M = 600 × 2^20).
#[derive(clap::Args)]
struct LimitArgs {
    /// Most bytes read from one input file (default 512M).
    #[arg(long, value_name = "N", value_parser = parse_count)]
    max_bytes: Option<u64>,
    /// Most samples (rows × cols) of a scan (default 4M = 2048×2048; reconstruction needs
    /// about 230 bytes per sample).
    #[arg(long, value_name = "N", value_parser = parse_count)]
    max_samples: Option<u64>,
    /// Most vertices of a mesh, or points of a point cloud (default 16M).
    #[arg(long, value_name = "N", value_parser = parse_count)]
    max_vertices: Option<u64>,
    /// Most faces of a mesh (default 16M).
    #[arg(long, value_name = "N", value_parser = parse_count)]
    max_faces: Option<u64>,
}

impl LimitArgs {
    fn limits(&self) -> ReadLimits {
        let d = ReadLimits::default();
        ReadLimits {
            max_bytes: self.max_bytes.unwrap_or(d.max_bytes),
            max_samples: self.max_samples.unwrap_or(d.max_samples),
            max_vertices: self.max_vertices.unwrap_or(d.max_vertices),
            max_faces: self.max_faces.unwrap_or(d.max_faces),
        }
    }
}

/// An axis given as `PX,PY,PZ,DX,DY,DZ` (point and direction) or `DX,DY,DZ` (direction
/// only: the caller's default point).
fn parse_axis(text: &str) -> CliResult<(Option<[f64; 3]>, [f64; 3])> {
    let v = numbers("--axis", text, &[3, 6])?;
    Ok(match v.len() {
        3 => (None, [v[0], v[1], v[2]]),
        _ => (Some([v[0], v[1], v[2]]), [v[3], v[4], v[5]]),
    })
}

#[derive(Clone, Copy, ValueEnum)]
enum ModeArg {
    Object,
    Scene,
}
#[derive(Clone, Copy, ValueEnum)]
enum MeshArg {
    Quad,
    Tri,
    TriAlt,
    Hex,
    Trapezoid,
    Rhombus,
    Mixed,
}

impl MeshArg {
    fn kind(self) -> MeshKind {
        match self {
            MeshArg::Quad => MeshKind::Quad,
            MeshArg::Tri => MeshKind::Tri,
            MeshArg::TriAlt => MeshKind::TriAlt,
            MeshArg::Hex => MeshKind::Hex,
            MeshArg::Trapezoid => MeshKind::Trapezoid,
            MeshArg::Rhombus => MeshKind::Rhombus,
            MeshArg::Mixed => MeshKind::Mixed,
        }
    }
}
#[derive(Clone, Copy, ValueEnum)]
enum CapArg {
    Polygon,
    Fan,
}
/// `--misses`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum MissesArg {
    /// A miss is a void like any other, filled by --voids.
    Fill,
    /// A miss is an empty ray: the solid holds nothing along it.
    Empty,
}
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum StreamArg {
    /// Streamed when it applies.
    Auto,
    /// Streamed, or an error naming why not.
    Always,
    /// In memory.
    Never,
}
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum FacesArg {
    Triangles,
    Polygons,
}
#[derive(Clone, Copy, ValueEnum)]
enum ClosureArg {
    Auto,
    Full,
    Sector,
}
#[derive(Clone, Copy, ValueEnum)]
enum SamplingArg {
    Sequential,
    Interlaced,
}

#[derive(Clone, Copy, ValueEnum)]
enum FormatArg {
    Npy,
    Text,
    Cyberware,
    Ply,
    Xyz,
    Pcd,
    Png,
    Tiff,
}

/// How scanner files are read (ignored for matrices).
#[derive(clap::Args)]
struct InputArgs {
    /// Input format (default: recognised from the content, then the extension).
    #[arg(long, value_enum)]
    format: Option<FormatArg>,
    /// Cyberware: crop to the header's LTMIN..LTMAX × LGMIN..LGMAX window (a sector).
    #[arg(long)]
    window: bool,
    /// Point clouds: turntable axis as PX,PY,PZ,DX,DY,DZ, or DX,DY,DZ through the origin
    /// (default 0,0,0,0,0,1: z through the origin).
    #[arg(long, allow_hyphen_values = true)]
    axis: Option<String>,
    /// Point clouds: fit the axis by least squares (starting from --axis) and report the residual.
    #[arg(long)]
    axis_fit: bool,
    /// Point clouds: points per bin that the default steps aim for (default 4).
    #[arg(long)]
    points_per_bin: Option<f64>,
    /// Depth images: radius per pixel unit (default: the sidecar's depth_scale, else 1).
    #[arg(long, allow_negative_numbers = true)]
    depth_scale: Option<f64>,
    /// Depth images: radius of pixel value 0 (default: the sidecar's depth_offset, else 0).
    #[arg(long, allow_negative_numbers = true)]
    depth_offset: Option<f64>,
}

impl InputArgs {
    fn options(&self, limits: &LimitArgs) -> CliResult<ImportOptions> {
        let mut bin = BinOptions::default();
        if let Some(text) = &self.axis {
            let (point, direction) = parse_axis(text)?;
            bin.axis = Axis { point: point.unwrap_or(bin.axis.point), direction };
        }
        if let Some(p) = self.points_per_bin {
            bin.points_per_bin = p;
        }
        let depth = (self.depth_scale.is_some() || self.depth_offset.is_some())
            .then(|| DepthOptions { scale: self.depth_scale.unwrap_or(1.0), offset: self.depth_offset.unwrap_or(0.0) });
        Ok(ImportOptions {
            format: self.format.map(|f| match f {
                FormatArg::Npy => InputFormat::Npy,
                FormatArg::Text => InputFormat::Text,
                FormatArg::Cyberware => InputFormat::Cyberware,
                FormatArg::Ply => InputFormat::Ply,
                FormatArg::Xyz => InputFormat::Xyz,
                FormatArg::Pcd => InputFormat::Pcd,
                FormatArg::Png => InputFormat::Png,
                FormatArg::Tiff => InputFormat::Tiff,
            }),
            cyberware: CyberwareOptions { window: self.window },
            bin,
            axis_fit: self.axis_fit,
            depth,
            limits: limits.limits(),
        })
    }
}

#[derive(clap::Args)]
struct ImportArgs {
    /// Input file.
    input: PathBuf,
    #[command(flatten)]
    input_args: InputArgs,
    #[command(flatten)]
    limits: LimitArgs,
    /// Metadata JSON applied on top of what the file says (default: NAME.json beside it).
    #[arg(long)]
    meta: Option<PathBuf>,
    /// Angle step in degrees (point clouds: the bin step; default from the data).
    #[arg(long, allow_negative_numbers = true)]
    theta_step: Option<f64>,
    /// Height step (point clouds: the bin step; default from the data).
    #[arg(long, allow_negative_numbers = true)]
    z_step: Option<f64>,
    /// Output scan: .npy, .txt or .png (16-bit, scale in the sidecar).
    #[arg(short, long)]
    output: PathBuf,
}

#[derive(clap::Args)]
struct ReconstructArgs {
    /// Scan: NPY (f32/f64, 2-D) or text matrix (`nan` = void), Cyberware file, point cloud
    /// (PLY, XYZ/PTS, PCD) or 16-bit PNG/TIFF depth image; `-` reads an NPY scan from standard
    /// input (NPY only: it says its own shape; metadata by --meta or the flags).
    scan: PathBuf,
    #[command(flatten)]
    input_args: InputArgs,
    #[command(flatten)]
    limits: LimitArgs,
    /// Metadata JSON (default: NAME.json beside the scan, if present).
    #[arg(long)]
    meta: Option<PathBuf>,
    /// Angle step in degrees (default 360/cols: a full turn).
    #[arg(long, allow_negative_numbers = true)]
    theta_step: Option<f64>,
    /// Angle of column 0 in degrees.
    #[arg(long, allow_negative_numbers = true)]
    theta0: Option<f64>,
    /// Height step between rows (default 1).
    #[arg(long, allow_negative_numbers = true)]
    z_step: Option<f64>,
    /// Height of row 0.
    #[arg(long, allow_negative_numbers = true)]
    z0: Option<f64>,
    /// Full turn or sector (auto: full turn when cols × step ≈ 360°).
    #[arg(long, value_enum)]
    closure: Option<ClosureArg>,
    /// Sequential, or interlaced (odd rows shifted by half a step).
    #[arg(long, value_enum)]
    sampling: Option<SamplingArg>,
    /// Object on the turntable, or sensor on the axis (scene). Default: the mode recorded in
    /// the sidecar (`orgmesh scan` records it), else object.
    #[arg(long, value_enum)]
    mode: Option<ModeArg>,
    /// Scene-mode cut-off cylinder radius (default 1.25 × the largest radius).
    #[arg(long, allow_negative_numbers = true)]
    cutoff: Option<f64>,
    /// Sensor range: larger radii are voids.
    #[arg(long, allow_negative_numbers = true)]
    max_range: Option<f64>,
    /// Face kind of the surface sheet.
    #[arg(long = "mesh", value_enum, default_value = "quad")]
    mesh: MeshArg,
    /// Void policy: inpaint (thin-plate fill in physical spacing, seam wrapped; options as
    /// inpaint:KEY=VALUE,..., docs/OPERATORS.md), interpolate (row/column blend), constant:RADIUS
    /// or error.
    #[arg(long, default_value = "inpaint")]
    voids: String,
    /// Cap faceting: fan (default: triangles to the axis point, read correctly everywhere) or
    /// polygon (one planar n-gon per cap or wall, for tools that keep n-gons).
    #[arg(long, value_enum)]
    cap: Option<CapArg>,
    /// Colour matrix NPY (rows × cols × 3, uint8).
    #[arg(long)]
    rgb: Option<PathBuf>,
    /// With --mesh mixed: a recorded region map (NPY, one label per sample of the
    /// reconstructed grid: 0 quad, 1 hexagon), e.g. one saved by --save-regions.
    #[arg(long, value_name = "FILE.npy")]
    regions: Option<PathBuf>,
    /// With --mesh mixed: hexagons where the surface bends less than this (1/length), quads
    /// elsewhere.
    #[arg(long, value_name = "CURVATURE", allow_negative_numbers = true)]
    hex_below: Option<f64>,
    /// With --mesh mixed: save the region map used, so the listing can be rebuilt.
    #[arg(long, value_name = "FILE.npy")]
    save_regions: Option<PathBuf>,
    /// Embed this hex string (up to 64 digits) as a topology watermark: with --mesh hex each
    /// hexagon slot becomes a hexagon (0) or three rhombi (1); no vertex moves.
    #[arg(long, value_name = "HEX")]
    watermark: Option<String>,
    /// Matrix operators on the scan before anything else, in order (as `orgmesh filter --op`):
    /// denoise, spikes[:K], mean:N, median:N, gauss:SIGMA[mm], bilateral:SIGMA[mm][,RANGE],
    /// kernel:FILE.
    #[arg(long = "filter", value_name = "SPEC")]
    filters: Vec<String>,
    /// Located modifications after the filters, in order: PROFILE:RxC:AMOUNT@I,J or
    /// PROFILE:RxC:AMOUNT@pos:THETA,Z (as `orgmesh modify --op SPEC --at I,J / --at-pos THETA,Z`).
    #[arg(long = "modify", value_name = "SPEC@TARGET", allow_hyphen_values = true)]
    modifications: Vec<String>,
    /// Resample (after the operators), keeping every K-th angle step and M-th row ("K,M", e.g. "10,10").
    #[arg(long, value_name = "K,M", allow_hyphen_values = true)]
    resample: Option<String>,
    /// How resampling gets values: average (k×m block means, default) or pick.
    #[arg(long, default_value = "average")]
    resample_mode: String,
    /// Write ASCII instead of binary (STL, PLY).
    #[arg(long)]
    ascii: bool,
    /// Faces of OBJ/PLY/OFF files: triangles (default: every common reader loads them —
    /// trimesh, Open3D, meshio, VTK, MeshLab, FreeCAD) or polygons (the organized quads,
    /// hexagons and rhombi as they are, for tools that keep polygons; a watermark needs them).
    #[arg(long, value_enum)]
    faces: Option<FacesArg>,
    /// Build and write the solid band by band (the default whenever it applies: binary STL,
    /// binary PLY or OBJ, quad/tri/tri-alt meshing, no shell, no polygon caps, no --elements):
    /// the same file, checked as it is written, without the mesh in memory. `--stream`
    /// insists (an error says why it cannot), `--stream=never` builds the mesh in memory.
    #[arg(long, value_enum, default_value = "auto", num_args = 0..=1, default_missing_value = "always")]
    stream: StreamArg,
    /// What a ray that saw nothing means: `fill` (a void like a dropout, filled by --voids) or
    /// `empty` (the solid holds nothing along it: object mode closes on the axis there, scene
    /// mode at the cut-off). The misses are read from SCAN.misses.npy beside the scan (which
    /// `orgmesh scan` writes; its other voids are dropouts, filled); without one, every void
    /// is a miss.
    #[arg(long, value_enum, default_value = "fill")]
    misses: MissesArg,
    /// Write the model in world coordinates: placed by the scan's pose (SCAN.frame.json beside
    /// it, as `orgmesh scan` writes, or --frame). Mesh outputs only.
    #[arg(long)]
    world: bool,
    /// The pose for --world: an axis-frame JSON (`origin` and `e3`, the axis direction; `e1`,
    /// the direction of θ = 0, optional).
    #[arg(long, value_name = "FRAME.json", requires = "world")]
    frame: Option<PathBuf>,
    /// Output model: a mesh (.stl, .obj, .ply, .off, .3mf), a STEP solid (.step, .stp) or the
    /// BEM boundary mesh (.msh, .vtu); `-` writes it to standard output in the `--output-format` given.
    #[arg(short, long)]
    output: PathBuf,
    /// The model's format, needed for `-o -` (else taken from the extension; `--format` is
    /// the input's).
    #[arg(long, value_enum)]
    output_format: Option<ModelFormatArg>,
    #[command(flatten)]
    step: cli::step::StepArgs,
    /// Write the report JSON here (`-`: to standard output, with the model in a file).
    #[arg(long)]
    report: Option<PathBuf>,
    /// Also write the volume elements (wedges or hexahedra) as .vtu, .msh (Gmsh 4.1) or .inp
    /// (Abaqus C3D6/C3D8), with the boundary groups (measured, cutoff, top, bottom, walls).
    #[arg(long)]
    elements: Option<PathBuf>,
    /// Radial element layers for --elements (object mode: wedges at the axis, hexahedra outside).
    #[arg(long, default_value_t = 1, value_name = "K")]
    layers: usize,
    /// For a boundary mesh output (-o X.msh / X.vtu): re-grid to about N faces of nearly equal
    /// area (BEM decimation); default: the full-resolution boundary.
    #[arg(long, value_name = "N")]
    bem_elements: Option<usize>,
    /// Hollow the solid to a shell this thick behind the measured surface, for hollow prints
    /// (object mode: inward, clamped at the axis; scene mode: a relief with this backing,
    /// the cut-off is then not used).
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    shell: Option<f64>,
}

#[derive(clap::Args)]
struct ScanArgs {
    /// Mesh to scan (.stl, .obj, .ply, .off, .3mf); meant to be closed.
    mesh: PathBuf,
    /// Axis as PX,PY,PZ,DX,DY,DZ (point and direction), or DX,DY,DZ through the mesh's
    /// area-weighted surface centroid. Default: +z through that centroid.
    #[arg(long, allow_hyphen_values = true)]
    axis: Option<String>,
    /// Rows (height steps), at least 2.
    #[arg(long)]
    rows: usize,
    /// Columns (a full turn of 360/cols degree steps), at least 4.
    #[arg(long)]
    cols: usize,
    /// Object: from outside toward the axis; scene: from the axis outward. First hit either way.
    #[arg(long, value_enum, default_value = "object")]
    mode: ModeArg,
    /// Heights A,B along the axis (default: the mesh's extent); rows sit half a step inside.
    #[arg(long, allow_hyphen_values = true)]
    z_range: Option<String>,
    /// Angle of column 0 in degrees.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    theta0: f64,
    /// Gaussian ranging noise: standard deviation in mesh units.
    #[arg(long, default_value_t = 0.0)]
    noise: f64,
    /// Probability of an isolated spike per sample.
    #[arg(long, default_value_t = 0.0)]
    spikes: f64,
    /// A spike multiplies r by 1 ± this.
    #[arg(long, default_value_t = 0.5)]
    spike_scale: f64,
    /// Probability of a dropout (void) per sample.
    #[arg(long, default_value_t = 0.0)]
    dropouts: f64,
    /// Stripe-laser blur: moving mean along z over this many rows (0 or 1: none).
    #[arg(long, default_value_t = 0)]
    blur: usize,
    /// Seed of the noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Unit name recorded in the sidecar.
    #[arg(long, default_value = "mm")]
    units: String,
    /// Multiply the mesh's coordinates by this before scanning (e.g. 1000 with `--units mm` for
    /// a mesh in metres); the axis point is given in the scaled coordinates.
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Output scan (.npy); the sidecars go beside it.
    #[arg(short, long)]
    output: PathBuf,
    #[command(flatten)]
    limits: LimitArgs,
}

/// A command's failure: the sentence said and the exit code it ends with (see [`EXIT_CODES`]).
#[derive(Debug)]
pub struct CliError {
    /// 1 an input or option error, 2 an input file cannot be read.
    pub code: u8,
    /// The sentence, naming the offending file or flag.
    pub message: String,
}

impl From<String> for CliError {
    /// An input or option error (exit code 1).
    fn from(message: String) -> CliError {
        CliError { code: 1, message }
    }
}

impl From<&str> for CliError {
    /// An input or option error (exit code 1).
    fn from(message: &str) -> CliError {
        CliError { code: 1, message: message.into() }
    }
}

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl CliError {
    /// The same failure with `prefix` (a flag, a file) before its sentence; the code stays.
    fn prefixed(self, prefix: &str) -> CliError {
        CliError { code: self.code, message: format!("{prefix}: {}", self.message) }
    }
}

/// An input file that cannot be read: missing, unreadable, malformed, not the format it claims
/// (exit code 2).
pub fn unreadable(message: impl std::fmt::Display) -> CliError {
    CliError { code: 2, message: message.to_string() }
}

/// A scan input that failed: unreadable (code 2) unless the file was read and what it says,
/// with its metadata and the flags, is not a scan (a zero step, too few rows: code 1).
pub fn scan_unreadable(e: orgmesh::io::scan_file::ScanFileError) -> CliError {
    match e {
        orgmesh::io::scan_file::ScanFileError::Scan { .. } => CliError::from(e.to_string()),
        e => unreadable(e),
    }
}

type CliResult<T> = Result<T, CliError>;

/// The scan an operator command reads: the file, its metadata and limits.
#[derive(clap::Args)]
struct ScanInput {
    /// Scan: NPY/text matrix (with its NAME.json sidecar and status file), Cyberware file,
    /// point cloud or depth image; `-` reads an NPY scan from standard input (NPY only: it says
    /// its own shape; metadata by --meta).
    scan: PathBuf,
    #[command(flatten)]
    limits: LimitArgs,
    /// Metadata JSON (default: NAME.json beside the scan, if present).
    #[arg(long)]
    meta: Option<PathBuf>,
}

impl ScanInput {
    fn read(&self, input_args: Option<&InputArgs>) -> CliResult<Scan> {
        let opts = match input_args {
            Some(a) => a.options(&self.limits)?,
            None => ImportOptions { limits: self.limits.limits(), ..ImportOptions::default() },
        };
        let (scan, imported) = read_scan_with(&self.scan, self.meta.as_deref(), &MetaPatch::default(), &opts).map_err(scan_unreadable)?;
        if let Some(imp) = &imported {
            cli::console::note(&import_note(&self.scan, imp));
        }
        Ok(scan)
    }
}

#[derive(clap::Args)]
struct FilterArgs {
    #[command(flatten)]
    input: ScanInput,
    #[command(flatten)]
    input_args: InputArgs,
    /// Operators, in order: mean:N, median:N, gauss:SIGMA[mm], bilateral:SIGMA[mm][,RANGE],
    /// kernel:FILE (a text or NPY weight matrix of odd sides), spikes[:K], denoise, or none.
    /// Sizes are in samples, or in the scan's units with a trailing `mm`. Default: denoise
    /// (spikes, then the edge-preserving smoothing; docs/OPERATORS.md).
    #[arg(long = "op", value_name = "SPEC")]
    ops: Vec<String>,
    /// Remove spikes first: samples more than K robust deviations (1.4826 × MAD) from their
    /// 5×5 neighbours' median, standing alone (default K: 6). Without --op, sets the K of the
    /// default denoise.
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    spikes: Option<f64>,
    /// Then fill the voids by this policy (inpaint, interpolate or constant:RADIUS); all-void
    /// border rows (and sector border columns) are trimmed.
    #[arg(long, value_name = "POLICY")]
    inpaint: Option<String>,
    /// Output scan (.npy, .txt or .png), written with its sidecar and status mask.
    #[arg(short, long)]
    output: PathBuf,
    /// Write a report JSON (what each step did) here.
    #[arg(long)]
    report: Option<PathBuf>,
}

#[derive(clap::Args)]
struct ModifyArgs {
    #[command(flatten)]
    input: ScanInput,
    /// Centre of the operator: sample ROW,COLUMN.
    #[arg(long, value_name = "I,J", conflicts_with = "at_pos")]
    at: Option<String>,
    /// Centre of the operator: angle in degrees and height in the scan's units.
    #[arg(long, value_name = "THETA,Z", allow_hyphen_values = true)]
    at_pos: Option<String>,
    /// The operator PROFILE:RxC:AMOUNT (profiles: sine, -sine, gauss, cos, flat; AMOUNT a
    /// fraction of the radius, e.g. +0.2, or a length with `mm`, e.g. -1.5mm). With --from:
    /// the blend mask of the graft (AMOUNT in (0, 1]).
    #[arg(long, value_name = "SPEC", allow_hyphen_values = true)]
    op: String,
    /// Graft: take the patch from this scan (its sidecar and status file beside it).
    #[arg(long, value_name = "SCAN", requires = "window")]
    from: Option<PathBuf>,
    /// Graft: the donor's window I0:I1,J0:J1.
    #[arg(long, value_name = "I0:I1,J0:J1", requires = "from")]
    window: Option<String>,
    /// Graft: radial offset of the patch: auto (meet the target without a step), none, or a
    /// length.
    #[arg(long, default_value = "auto", allow_hyphen_values = true)]
    offset: String,
    /// Graft: physical (the donor evaluated at this grid's steps, default) or index (sample
    /// for sample).
    #[arg(long, value_enum, default_value = "physical")]
    patch_sampling: PatchSamplingArg,
    /// Output scan (.npy, .txt or .png), written with its sidecar and status mask.
    #[arg(short, long)]
    output: PathBuf,
    /// Write a report JSON here.
    #[arg(long)]
    report: Option<PathBuf>,
}

#[derive(Clone, Copy, ValueEnum)]
enum PatchSamplingArg {
    Physical,
    Index,
}

#[derive(clap::Args)]
struct FuseArgs {
    /// The first scan: its grid is the result's.
    a: PathBuf,
    /// The second scan of the same object (resampled onto the first's grid if the steps
    /// differ).
    b: PathBuf,
    #[command(flatten)]
    limits: LimitArgs,
    /// Confidence in the first scan (> 0).
    #[arg(long, default_value_t = 1.0)]
    confidence_a: f64,
    /// Confidence in the second scan (> 0).
    #[arg(long, default_value_t = 1.0)]
    confidence_b: f64,
    /// σ in samples of the Gaussian that feathers each scan's coverage (0: none).
    #[arg(long, default_value_t = 2.0)]
    feather: f64,
    /// Output scan (.npy, .txt or .png), written with its sidecar and status mask.
    #[arg(short, long)]
    output: PathBuf,
    /// Write a report JSON here.
    #[arg(long)]
    report: Option<PathBuf>,
}

/// Parses an operator spec of `filter --op` / `reconstruct --filter`; `kernel:FILE` reads the
/// weight matrix (NPY by content, else text).
fn parse_step(spec: &str, limits: &ReadLimits) -> CliResult<Step> {
    if let Some(file) = spec.trim().strip_prefix("kernel:") {
        let path = Path::new(file);
        let m = read_matrix_with(path, limits).map_err(unreadable)?;
        let k = UserKernel::new(m.rows, m.cols, m.data).map_err(|e| format!("{}: {e}", path.display()))?;
        return Ok(Step::Kernel(Kernel::User(k)));
    }
    spec.parse().map_err(|e: OpError| e.to_string().into())
}

/// The steps of `filter`: --spikes, then the --op list (default: denoise).
fn filter_steps(a: &FilterArgs) -> CliResult<Vec<(String, Step)>> {
    let limits = a.input.limits.limits();
    let spike_opts = |k: f64| -> CliResult<SpikeOptions> {
        let o = SpikeOptions { k, ..SpikeOptions::default() };
        o.validate().map_err(|e| format!("--spikes: {e}"))?;
        Ok(o)
    };
    let mut steps = Vec::new();
    if a.ops.is_empty() {
        let mut d = DenoiseOptions::default();
        if let Some(k) = a.spikes {
            d.spikes = Some(spike_opts(k)?);
        }
        steps.push(("denoise".to_string(), Step::Denoise(d)));
        return Ok(steps);
    }
    if let Some(k) = a.spikes {
        steps.push((format!("spikes:{k}"), Step::Spikes(spike_opts(k)?)));
    }
    for spec in &a.ops {
        if spec.trim().eq_ignore_ascii_case("none") {
            continue;
        }
        steps.push((spec.clone(), parse_step(spec, &limits).map_err(|e| e.prefixed("--op"))?));
    }
    Ok(steps)
}

/// Runs named steps, printing what each did; the report entries.
fn run_named_steps(scan: Scan, steps: &[(String, Step)], source: &Path) -> CliResult<(Scan, Vec<serde_json::Value>)> {
    let mut cur = scan;
    let mut log = Vec::new();
    for (name, step) in steps {
        let t0 = Instant::now();
        let (next, r) = run_step(&cur, step).map_err(|e| format!("{}: {name}: {e}", source.display()))?;
        let secs = t0.elapsed().as_secs_f64();
        let spikes = r.spikes.map(|s| format!(", {} spikes replaced", s.detected)).unwrap_or_default();
        cli::console::note(&format!("{name}: {} samples changed (largest change {:.4}){spikes} in {secs:.2} s", r.changed, r.max_change));
        let mut v = serde_json::to_value(r).map_err(|e| e.to_string())?;
        v["step"] = serde_json::json!(name);
        v["seconds"] = serde_json::json!(secs);
        log.push(v);
        cur = next;
    }
    Ok((cur, log))
}

/// Completes an operator command's report (the sample counts by status), writes it to
/// `--report` and says the result (`line`, or the report under `--json`).
fn finish_op(path: Option<&Path>, mut v: serde_json::Value, scan: &Scan, line: &str) -> CliResult<()> {
    for s in SampleStatus::ALL {
        v["samples"][s.name()] = serde_json::json!(scan.count(s));
    }
    v[REPORT_KEY] = serde_json::json!(1);
    if let Some(path) = path {
        let text = serde_json::to_string_pretty(&v).map_err(|e| e.to_string())? + "\n";
        orgmesh::io::atomic::write_atomic(path, |w| w.write_all(text.as_bytes())).map_err(|e: std::io::Error| format!("{}: {e}", path.display()))?;
    }
    cli::console::done(line, &v);
    Ok(())
}

fn op_files(input: &ScanInput, extra_inputs: &[(&str, &Path)], out: &ScanOut, report: Option<&Path>) -> CliResult<OutputSet> {
    let mut files = OutputSet::new();
    scan_inputs(&mut files, &input.scan, input.meta.as_deref(), None);
    for (what, p) in extra_inputs {
        files.input(*what, p);
    }
    out.register(&mut files);
    if let Some(r) = report {
        files.output("--report", r);
    }
    files.check().map_err(|e| e.to_string())?;
    Ok(files)
}

fn run_filter(a: &FilterArgs) -> CliResult<()> {
    let out = ScanOut::new(&a.output)?;
    let steps = filter_steps(a)?;
    let policy = a.inpaint.as_deref().map(|p| p.parse::<VoidPolicy>().map_err(|e| format!("--inpaint: {e}"))).transpose()?;
    let files = op_files(&a.input, &[], &out, a.report.as_deref())?;
    let scan = a.input.read(Some(&a.input_args))?;
    let (mut scan, log) = run_named_steps(scan, &steps, &a.input.scan)?;
    let mut voids = None;
    if let Some(p) = policy {
        let (filled, stats) = fill_voids(&scan, p).map_err(|e| format!("{}: --inpaint: {e}", a.input.scan.display()))?;
        cli::console::note(&format!("--inpaint: {} voids filled", stats.filled));
        scan = filled;
        voids = Some(stats);
    }
    let line = out.write(files, &scan, None, &a.input.scan)?;
    let v = serde_json::json!({ "input": a.input.scan.display().to_string(), "output": a.output.display().to_string(), "steps": log, "voids": voids });
    finish_op(a.report.as_deref(), v, &scan, &format!("{} → {line}", a.input.scan.display()))
}

fn run_modify(a: &ModifyArgs) -> CliResult<()> {
    let out = ScanOut::new(&a.output)?;
    let at = match (&a.at, &a.at_pos) {
        (Some(s), None) => Target::sample_from_str(s).map_err(|e| format!("--at: {e}"))?,
        (None, Some(p)) => Target::position_from_str(p).map_err(|e| format!("--at-pos: {e}"))?,
        _ => return Err("give the operator's centre with --at I,J or --at-pos THETA,Z".into()),
    };
    let spec: ModifySpec = a.op.parse().map_err(|e: OpError| format!("--op: {e}"))?;
    let extra: Vec<(&str, &Path)> = a.from.iter().map(|p| ("--from", p.as_path())).collect();
    let files = op_files(&a.input, &extra, &out, a.report.as_deref())?;
    let scan = a.input.read(None)?;
    let t0 = Instant::now();
    let result = match (&a.from, &a.window) {
        (Some(from), Some(w)) => {
            let window: Window = w.parse().map_err(|e: OpError| format!("--window: {e}"))?;
            let offset = match a.offset.trim() {
                "auto" => Offset::Auto,
                "none" => Offset::None,
                v => Offset::Value(v.trim_end_matches("mm").parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| format!("--offset: expected auto, none or a length, got '{v}'"))?),
            };
            let sampling = match a.patch_sampling {
                PatchSamplingArg::Physical => PatchSampling::Physical,
                PatchSamplingArg::Index => PatchSampling::Index,
            };
            let opts = ImportOptions { limits: a.input.limits.limits(), ..ImportOptions::default() };
            let (donor, _) = read_scan_with(from, None, &MetaPatch::default(), &opts).map_err(scan_unreadable)?;
            let opts = GraftOptions { sampling, offset, ..GraftOptions::default() };
            let (pr, pc) = patch_size(&scan, &donor, &window, &opts).map_err(|e| format!("{} ← {}: {e}", a.input.scan.display(), from.display()))?;
            if (spec.rows, spec.cols) != (pr, pc) {
                return Err(format!("--op {}: the blend mask must be the patch's size: the window {w} is {pr}×{pc} samples on this grid, so give {}:{pr}x{pc}:{}", a.op, a.op.split(':').next().unwrap_or("flat"), a.op.rsplit(':').next().unwrap_or("1")).into());
            }
            graft(&scan, &donor, &window, &spec, at, &opts).map_err(|e| format!("{} ← {}: {e}", a.input.scan.display(), from.display()))?
        }
        _ => modify(&scan, &spec, at).map_err(|e| format!("{}: {e}", a.input.scan.display()))?,
    };
    let (changed, max_change) = changes(&scan, &result);
    cli::console::note(&format!("{}: {changed} samples changed (largest change {max_change:.4}) in {:.2} s", a.op, t0.elapsed().as_secs_f64()));
    let line = out.write(files, &result, None, &a.input.scan)?;
    let v = serde_json::json!({ "input": a.input.scan.display().to_string(), "output": a.output.display().to_string(), "op": a.op, "from": a.from.as_ref().map(|p| p.display().to_string()), "changed": changed, "max_change": max_change });
    finish_op(a.report.as_deref(), v, &result, &format!("{} → {line}", a.input.scan.display()))
}

fn run_fuse(a: &FuseArgs) -> CliResult<()> {
    let out = ScanOut::new(&a.output)?;
    let mut files = OutputSet::new();
    scan_inputs(&mut files, &a.a, None, None);
    scan_inputs(&mut files, &a.b, None, None);
    out.register(&mut files);
    if let Some(r) = &a.report {
        files.output("--report", r);
    }
    files.check().map_err(|e| e.to_string())?;
    let opts = ImportOptions { limits: a.limits.limits(), ..ImportOptions::default() };
    let read = |p: &Path| read_scan_with(p, None, &MetaPatch::default(), &opts).map(|(s, _)| s).map_err(scan_unreadable);
    let (sa, sb) = (read(&a.a)?, read(&a.b)?);
    let fo = FuseOptions { confidence_a: a.confidence_a, confidence_b: a.confidence_b, feather_sigma: a.feather, ..FuseOptions::default() };
    let (fused, stats) = fuse(&sa, &sb, &fo).map_err(|e| format!("{} + {}: {e}", a.a.display(), a.b.display()))?;
    let line = out.write(files, &fused, None, &a.a)?;
    let v = serde_json::json!({ "a": a.a.display().to_string(), "b": a.b.display().to_string(), "output": a.output.display().to_string(), "fusion": stats });
    finish_op(a.report.as_deref(), v, &fused, &format!("{} + {} → {line}", a.a.display(), a.b.display()))
}

/// One glibc heap arena for the whole process, and a fixed mmap threshold. glibc gives each
/// thread its own arena, and each arena keeps what it freed: the streamed writer's worker
/// threads allocate band buffers in turn, so with an arena per thread the resident set grew
/// with the band shape (55, 84 and 135 MB streaming 2000×3000, 6000×10000 and 18000×33333
/// samples to PLY). glibc also raises its mmap threshold after each large free, after which
/// band-sized buffers come from the heap and fragment it over a long run (26 MB at 6000×33333
/// against 21 at 1500×33333); fixed at 256 KiB they are mapped and unmapped whole (21 MB at
/// every size measured).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn one_heap_arena() {
    extern "C" {
        fn mallopt(param: i32, value: i32) -> i32;
    }
    const M_ARENA_MAX: i32 = -8;
    const M_MMAP_THRESHOLD: i32 = -3;
    // SAFETY: mallopt only sets an allocator tunable; it is called before any thread starts.
    unsafe {
        mallopt(M_ARENA_MAX, 1);
        // A fixed threshold (which also stops glibc raising it after each large free): buffers
        // of 256 KiB and more are mapped and unmapped whole, so a long streamed run's band
        // buffers never fragment the heap into a resident set that grows with the row count.
        mallopt(M_MMAP_THRESHOLD, 256 << 10);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn one_heap_arena() {}

fn main() -> ExitCode {
    one_heap_arena();
    // clap's own exit code for a usage error is 2; here that code means an unreadable input
    // file, so an unknown flag or a bad value ends with 1 (help and --version with 0).
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 1 } else { 0 });
        }
    };
    cli::console::init(cli.quiet, cli.json);
    orgmesh::io::atomic::set_sync(cli.sync);
    let result = match cli.command {
        Command::Demo { output, output_format, report } => run_demo(&output, output_format, report.as_deref()),
        Command::Reconstruct(args) => run_reconstruct(&args),
        Command::Scan(args) => run_scan(&args),
        Command::Import(args) => run_import(&args),
        Command::Filter(args) => run_filter(&args),
        Command::Modify(args) => run_modify(&args),
        Command::Fuse(args) => run_fuse(&args),
        Command::Fragment(args) => cli::fragment::run(&args),
        Command::Boolean(args) => cli::boolean::run(&args),
        Command::Merge(args) => cli::merge::run(&args),
        Command::Object(args) => cli::object::run(&args),
        Command::Render(args) => cli::render::run(&args),
        Command::Picture(args) => cli::picture::run(&args),
        Command::Compare(args) => cli::compare::run(&args),
        Command::Check { file, limits, zero_area_tolerance } => return run_check(&file, cli.json, &limits.limits(), zero_area_tolerance),
        Command::Watermark(WatermarkCommand::Read { file, limits }) => run_watermark_read(&file, &limits.limits()),
        Command::Completions { shell } => {
            clap_complete::generate(shell, &mut <Cli as clap::CommandFactory>::command(), "orgmesh", &mut std::io::stdout());
            Ok(())
        }
        Command::Man => clap_mangen::Man::new(<Cli as clap::CommandFactory>::command()).render(&mut std::io::stdout()).map_err(|e| format!("writing the manual page: {e}").into()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            cli::console::error(&e.message, e.code);
            ExitCode::from(e.code)
        }
    }
}

fn progress(stages: u64) -> ProgressBar {
    let target = if cli::console::silent() { ProgressDrawTarget::hidden() } else { ProgressDrawTarget::stderr() };
    let pb = ProgressBar::with_draw_target(Some(stages), target);
    if let Ok(style) = ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}") {
        pb.set_style(style);
    }
    pb
}

/// A spinner for work of unknown length (ticks by itself).
fn spinner(msg: &'static str) -> ProgressBar {
    let target = if cli::console::silent() { ProgressDrawTarget::hidden() } else { ProgressDrawTarget::stderr() };
    let pb = ProgressBar::with_draw_target(None, target);
    if let Ok(style) = ProgressStyle::with_template("{spinner} {elapsed} {msg}") {
        pb.set_style(style);
    }
    pb.set_message(msg);
    pb.enable_steady_tick(std::time::Duration::from_millis(200));
    pb
}

fn output_format(path: &Path) -> CliResult<MeshFormat> {
    MeshFormat::from_extension(path)
        .ok_or_else(|| format!("{}: unknown output format (use .stl, .obj, .ply, .off, .3mf, .step, .stp, .msh or .vtu)", path.display()).into())
}

/// What a model output is written as.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ModelFormat {
    Mesh(MeshFormat),
    Step,
    /// The BEM boundary mesh (`.msh`, `.vtu`).
    Bem(FemFormat),
}

/// `--output-format`: what `-o -` is written as (standard output has no extension to tell it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum ModelFormatArg {
    Stl,
    Obj,
    Ply,
    Off,
    #[value(name = "3mf")]
    ThreeMf,
    Step,
}

impl ModelFormatArg {
    fn model(self) -> ModelFormat {
        match self {
            ModelFormatArg::Stl => ModelFormat::Mesh(MeshFormat::Stl),
            ModelFormatArg::Obj => ModelFormat::Mesh(MeshFormat::Obj),
            ModelFormatArg::Ply => ModelFormat::Mesh(MeshFormat::Ply),
            ModelFormatArg::Off => ModelFormat::Mesh(MeshFormat::Off),
            ModelFormatArg::ThreeMf => ModelFormat::Mesh(MeshFormat::ThreeMf),
            ModelFormatArg::Step => ModelFormat::Step,
        }
    }
}

/// The model format of `-o path`: `--output-format` when given (it must agree with a file's
/// extension), else the extension; `-o -` needs `--output-format`.
fn model_format_of(path: &Path, format: Option<ModelFormatArg>) -> CliResult<ModelFormat> {
    match format {
        Some(f) if orgmesh::io::outputs::is_stdout(path) => Ok(f.model()),
        Some(f) => {
            let by_name = model_format(path)?;
            if by_name != f.model() {
                let name = clap::ValueEnum::to_possible_value(&f).map_or_else(String::new, |v| v.get_name().to_string());
                return Err(format!("--output-format {name} disagrees with -o {} (give one, or make them agree)", path.display()).into());
            }
            Ok(by_name)
        }
        None if orgmesh::io::outputs::is_stdout(path) => {
            Err("-o - writes the model to standard output, which has no extension to tell the format: give --output-format stl|obj|ply|off|3mf|step".into())
        }
        None => model_format(path),
    }
}

fn model_format(path: &Path) -> CliResult<ModelFormat> {
    if cli::step::is_step(path) {
        return Ok(ModelFormat::Step);
    }
    if let Some(f) = bem_format(path) {
        return Ok(ModelFormat::Bem(f));
    }
    output_format(path).map(ModelFormat::Mesh)
}

struct Job<'a> {
    scan: Scan,
    opts: ReconstructOptions,
    output: &'a Path,
    /// `--output-format` (needed for `-o -`).
    format: Option<ModelFormatArg>,
    encoding: Encoding,
    report: Option<&'a Path>,
    elements: Option<&'a Path>,
    /// Radial layers of the elements.
    layers: usize,
    /// BEM boundary decimation target (faces).
    bem_elements: Option<usize>,
    save_regions: Option<&'a Path>,
    step: cli::step::StepArgs,
    source: String,
    /// Write the organized polygons (else triangles) to OBJ/PLY/OFF.
    polygons: bool,
    /// Warnings found before the reconstruction (flags that do not apply, the input's).
    warnings: Vec<String>,
    /// What each --filter / --modify step did (report entries).
    operators: Vec<serde_json::Value>,
    /// Streamed path choice.
    stream: StreamArg,
    /// `--world`: the pose (and the file it came from) to place the model by.
    world: Option<(PathBuf, orgmesh::ScanFrame)>,
}

fn run_demo(output: &Path, format: Option<ModelFormatArg>, report: Option<&Path>) -> CliResult<()> {
    model_format_of(output, format)?;
    let mut files = OutputSet::new();
    files.output_or_stdout("-o", output);
    if let Some(r) = report {
        files.output_or_stdout("--report", r);
    }
    files.check().map_err(|e| e.to_string())?;
    let opts = ReconstructOptions::default();
    run_job(Job { scan: synth::demo_scan(), opts, output, format, encoding: Encoding::Binary, report, elements: None, layers: 1, bem_elements: None, save_regions: None, step: cli::step::StepArgs::faceted(), source: "built-in demo scan".into(), polygons: false, warnings: Vec::new(), operators: Vec::new(), stream: StreamArg::Auto, world: None })
}

fn run_reconstruct(a: &ReconstructArgs) -> CliResult<()> {
    let model = model_format_of(&a.output, a.output_format)?;
    a.step.smooth_options()?;
    if model != ModelFormat::Step && (a.step.kind == cli::step::StepKind::Smooth || a.step.step_faces != orgmesh::brep::FacetedOptions::default().max_faces) {
        return Err(format!("--step and --step-faces shape a STEP output; {} is not .step or .stp", a.output.display()).into());
    }
    if let Some(e) = &a.elements {
        if FemFormat::from_extension(e).is_none() {
            return Err(format!("{}: element meshes are written as .vtu, .msh or .inp", e.display()).into());
        }
    }
    if a.layers == 0 {
        return Err("--layers must be at least 1".into());
    }
    if a.bem_elements.is_some() && bem_format(&a.output).is_none() {
        return Err(format!("--bem-elements decimates a boundary mesh: give -o X.msh or X.vtu (not {})", a.output.display()).into());
    }
    let voids: VoidPolicy = a.voids.parse().map_err(|e| format!("--voids: {e}"))?;
    let mut steps = Vec::new();
    for spec in &a.filters {
        steps.push((spec.clone(), parse_step(spec, &a.limits.limits()).map_err(|e| e.prefixed("--filter"))?));
    }
    for spec in &a.modifications {
        match spec.parse::<Step>() {
            Ok(step @ Step::Modify(..)) => steps.push((spec.clone(), step)),
            Ok(_) => return Err(format!("--modify: '{spec}' is not a located modification (PROFILE:RxC:AMOUNT@I,J or PROFILE:RxC:AMOUNT@pos:THETA,Z); filters go in --filter").into()),
            Err(e) => return Err(format!("--modify: {e}").into()),
        }
    }
    if a.save_regions.is_some() && !matches!(a.mesh, MeshArg::Mixed) {
        return Err("--save-regions needs --mesh mixed: it records the region map of mixed meshing, and other kinds have none".into());
    }
    check_reconstruct_files(a)?;
    let overrides = MetaPatch {
        theta_step_deg: a.theta_step,
        theta0_deg: a.theta0,
        z_step: a.z_step,
        z0: a.z0,
        closure: a.closure.map(|c| match c {
            ClosureArg::Auto => ClosureSpec::Auto,
            ClosureArg::Full => ClosureSpec::Full,
            ClosureArg::Sector => ClosureSpec::Sector,
        }),
        sampling: a.sampling.map(|s| match s {
            SamplingArg::Sequential => Sampling::Sequential,
            SamplingArg::Interlaced => Sampling::Interlaced,
        }),
        cutoff: a.cutoff,
        max_range: a.max_range,
        rgb: a.rgb.clone(),
        ..MetaPatch::default()
    };
    let limits = a.limits.limits();
    if run_rows(a, &overrides, &steps)? {
        return Ok(());
    }
    let (scan, imported) = read_scan_with(&a.scan, a.meta.as_deref(), &overrides, &a.input_args.options(&a.limits)?).map_err(scan_unreadable)?;
    if let Some(imp) = &imported {
        cli::console::note(&import_note(&a.scan, imp));
    }
    let mut warnings = Vec::new();
    let mode = choose_mode(a.mode, scan.meta.mode, a.meta.clone().or_else(|| sidecar_of(&a.scan)).as_deref(), &mut warnings);
    warnings.extend(flag_warnings(a, mode, imported.as_ref().map(|i| i.format), scan.rgb().is_some()));
    warnings.extend(override_warnings(&a.scan, a.meta.as_deref(), &overrides));
    warnings.extend(imported.as_ref().and_then(|i| empty_bins_warning(&a.scan, i, a.input_args.axis_fit)));
    // The operators act on the scan as read (targets `@I,J` name its samples), before resampling.
    let (mut scan, operators) = run_named_steps(scan, &steps, &a.scan)?;
    if let Some(spec) = &a.resample {
        let bad = || format!("--resample: expected K,M with positive integers, got '{spec}'");
        let (k, m) = spec.split_once(',').ok_or_else(bad)?;
        let (k, m): (usize, usize) = (k.trim().parse().map_err(|_| bad())?, m.trim().parse().map_err(|_| bad())?);
        let mode: ResampleMode = a.resample_mode.parse().map_err(|e| format!("--resample-mode: {e}"))?;
        scan = resample(&scan, &Resample { theta: k, z: m, mode }).map_err(|e| format!("{}: {e}", a.scan.display()))?;
    }
    let cap = match a.cap {
        Some(CapArg::Polygon) => CapStyle::Polygon,
        Some(CapArg::Fan) | None => CapStyle::Fan,
    };
    let regions = match (&a.regions, a.hex_below) {
        (Some(_), Some(_)) => return Err("give either --regions or --hex-below, not both".into()),
        (Some(path), None) => Some(orgmesh::Regions::Map(region_labels(path, &limits, &mut warnings)?)),
        (None, Some(t)) if t.is_finite() && t >= 0.0 => Some(orgmesh::Regions::HexBelowCurvature(t)),
        (None, Some(t)) => return Err(format!("--hex-below: the curvature threshold must be a finite number ≥ 0 (1/length), got {t}").into()),
        (None, None) => None,
    };
    let misses = match a.misses {
        MissesArg::Fill => orgmesh::Misses::Fill,
        MissesArg::Empty => {
            if a.resample.is_some() {
                return Err("--misses empty reads the miss mask on the scan's own grid: it does not combine with --resample".into());
            }
            let file = orgmesh::io::scan_file::misses_path(&a.scan);
            if file.is_file() {
                cli::console::note(&format!("misses from {} (the other voids are dropouts, filled by --voids)", file.display()));
                orgmesh::Misses::Empty(Some(orgmesh::io::scan_file::read_misses(&file, &limits, scan.rows(), scan.cols()).map_err(scan_unreadable)?))
            } else {
                orgmesh::Misses::Empty(None)
            }
        }
    };
    let world = if a.world {
        match model {
            ModelFormat::Mesh(_) if a.elements.is_none() => {}
            _ => return Err(format!("--world places a mesh output (.stl, .obj, .ply, .off, .3mf); {} and element meshes are written in the scan's axis frame", a.output.display()).into()),
        }
        let file = a.frame.clone().or_else(|| orgmesh::io::scan_file::frame_of(&a.scan)).ok_or_else(|| {
            format!("--world: {} has no pose ({} beside it, as `orgmesh scan` writes, or --frame FILE)", a.scan.display(), orgmesh::io::scan_file::frame_path(&a.scan).display())
        })?;
        let f = orgmesh::io::scan_file::read_frame(&file, &limits).map_err(|e| e.to_string())?;
        Some((file, f))
    } else {
        None
    };
    let opts = ReconstructOptions {
        mode,
        kind: a.mesh.kind(),
        shell: a.shell,
        voids,
        cap,
        watermark: a.watermark.as_deref().map(orgmesh::watermark::parse_hex).transpose().map_err(|e| format!("--watermark: {e}"))?,
        regions,
        misses,
        ..Default::default()
    };
    let encoding = if a.ascii { Encoding::Ascii } else { Encoding::Binary };
    run_job(Job {
        scan,
        opts,
        output: &a.output,
        format: a.output_format,
        encoding,
        report: a.report.as_deref(),
        elements: a.elements.as_deref(),
        layers: a.layers,
        bem_elements: a.bem_elements,
        save_regions: a.save_regions.as_deref(),
        step: a.step.clone(),
        source: a.scan.display().to_string(),
        // A watermark lives in the polygons: asking for one asks for them.
        polygons: match a.faces {
            Some(f) => f == FacesArg::Polygons,
            None => a.watermark.is_some(),
        },
        warnings,
        operators,
        stream: a.stream,
        world,
    })
}

/// `--mode`, else the mode the scan's metadata records, else object. A flag that contradicts
/// the record wins, with a warning naming both (`meta`: where the record came from).
fn choose_mode(flag: Option<ModeArg>, recorded: Option<Mode>, meta: Option<&Path>, warnings: &mut Vec<String>) -> Mode {
    let Some(flag) = flag.map(|m| match m {
        ModeArg::Object => Mode::Object,
        ModeArg::Scene => Mode::Scene,
    }) else {
        return recorded.unwrap_or_default();
    };
    if let Some(rec) = recorded.filter(|&r| r != flag) {
        let whence = meta.map_or("the scan's metadata".to_string(), |p| p.display().to_string());
        warnings.push(format!("--mode {} overrides mode {} recorded in {whence}", flag.name(), rec.name()));
    }
    flag
}

/// Registers the files a scan reading reads: the scan, its metadata (`--meta`, else the
/// sidecar beside it), the colour file the metadata names, and `--rgb`. The sidecar beside
/// the scan counts as an input even under `--meta`: later runs without `--meta` read it.
fn scan_inputs(files: &mut OutputSet, scan: &Path, meta: Option<&Path>, rgb: Option<&Path>) {
    files.input("the input scan", scan);
    if let Some(side) = sidecar_of(scan) {
        files.input("the scan's sidecar", &side);
    }
    if let Some(m) = meta.map(Path::to_path_buf).or_else(|| sidecar_of(scan)) {
        if meta.is_some() {
            files.input("--meta", &m);
        }
        // A broken metadata file is reported when the scan is read.
        if let Ok(patch) = read_meta(&m) {
            for (what, named) in [("colour", patch.rgb), ("status", patch.status)] {
                if let Some(named) = named {
                    files.input(format!("the {what} file named in {}", m.display()), &named);
                }
            }
        }
    }
    if let Some(p) = rgb {
        files.input("--rgb", p);
    }
}

/// Checks every file `reconstruct` writes before any work (see `orgmesh::io::outputs`): no
/// output is an input, another output or the scan's sidecar name (a report there would be
/// read as the scan's metadata next time), and each can be written.
fn check_reconstruct_files(a: &ReconstructArgs) -> CliResult<()> {
    let mut files = OutputSet::new();
    scan_inputs(&mut files, &a.scan, a.meta.as_deref(), a.rgb.as_deref());
    if let Some(p) = &a.regions {
        files.input("--regions", p);
    }
    files.output_or_stdout("-o", &a.output);
    if let Some(p) = &a.report {
        files.output_or_stdout("--report", p);
    }
    for (flag, path) in [("--elements", &a.elements), ("--save-regions", &a.save_regions)] {
        if let Some(p) = path {
            files.output(flag, p);
        }
    }
    if let Some(side) = sidecar_path(&a.scan) {
        files.reserve(&side, format!("that is the sidecar name of {}, so the next run would read it as the scan's metadata", a.scan.display()));
    }
    files.check().map_err(|e| e.to_string().into())
}

/// Files beside a main output that this run replaces (a sidecar, colour, counts or frame
/// file): each one that exists is announced. An existing JSON sidecar (`json_sidecar`) that
/// is not scan metadata is refused instead: it is someone else's file under our name.
fn announce_companions(main: &Path, json_sidecar: &Path, others: &[&Path]) -> CliResult<()> {
    if json_sidecar.exists() {
        read_meta(json_sidecar).map_err(|e| {
            format!("{} exists and is not a scan sidecar, so the sidecar of {} is not written over it (move it away or give another -o): {e}", json_sidecar.display(), main.display())
        })?;
    }
    for p in std::iter::once(json_sidecar).chain(others.iter().copied()).filter(|p| p.exists()) {
        cli::console::warn(&format!("replacing {}, which belongs to an earlier {}", p.display(), main.display()));
    }
    Ok(())
}

/// One line saying what an importer did.
fn import_note(path: &Path, imp: &Imported) -> String {
    let m = &imp.matrix;
    let voids = m.data.iter().filter(|v| v.is_nan()).count();
    let mut s = format!("{}: {:?} → {}×{} samples, {} void", path.display(), imp.format, m.rows, m.cols, voids);
    if let Some(n) = imp.points {
        s.push_str(&format!(" (empty bins), binned from {n} points"));
    }
    if let Some(f) = &imp.axis_fit {
        let (p, d) = (f.axis.point, f.axis.direction);
        s.push_str(&format!(
            "; fitted axis through ({:.4}, {:.4}, {:.4}) along ({:.6}, {:.6}, {:.6}), RMS radial residual {:.4} over {} slices",
            p[0], p[1], p[2], d[0], d[1], d[2], f.rms, f.slices
        ));
    }
    s
}

/// Flags that do not apply to this input or output: said, not silently ignored.
fn flag_warnings(a: &ReconstructArgs, mode: Mode, input: Option<InputFormat>, has_rgb: bool) -> Vec<String> {
    let mut w = Vec::new();
    let out = MeshFormat::from_extension(&a.output);
    let input_name = input.map_or("a matrix (NPY or text)".to_string(), |f| format!("{f:?}"));
    let ia = &a.input_args;
    if ia.window && input != Some(InputFormat::Cyberware) {
        w.push(format!("--window applies to Cyberware files only; ignored for {input_name}"));
    }
    let cloud = matches!(input, Some(InputFormat::Ply | InputFormat::Xyz | InputFormat::Pcd));
    for (given, flag) in [(ia.axis.is_some(), "--axis"), (ia.axis_fit, "--axis-fit"), (ia.points_per_bin.is_some(), "--points-per-bin")] {
        if given && !cloud {
            w.push(format!("{flag} applies to point clouds only; ignored for {input_name}"));
        }
    }
    let depth = matches!(input, Some(InputFormat::Png | InputFormat::Tiff));
    for (given, flag) in [(ia.depth_scale.is_some(), "--depth-scale"), (ia.depth_offset.is_some(), "--depth-offset")] {
        if given && !depth {
            w.push(format!("{flag} applies to depth images only; ignored for {input_name}"));
        }
    }
    if a.cutoff.is_some() && mode == Mode::Object {
        w.push("--cutoff applies to scene mode only; ignored in object mode".into());
    }
    if !matches!(a.mesh, MeshArg::Mixed) {
        for (given, flag) in [(a.regions.is_some(), "--regions"), (a.hex_below.is_some(), "--hex-below")] {
            if given {
                w.push(format!("{flag} applies to --mesh mixed only; ignored"));
            }
        }
    }
    let name = a.output.display();
    let tri_only = out.is_some_and(MeshFormat::triangles_only);
    let fmt = out.map_or("", MeshFormat::name);
    if tri_only && a.watermark.is_some() {
        w.push(format!("{name}: {fmt} keeps triangles only, so the watermark's hexagons are fanned and cannot be read back from it (write .obj, .ply or .off)"));
    }
    if out == Some(MeshFormat::Stl) && has_rgb {
        w.push(format!("{name}: STL has no colour; the scan's RGB is not written (write .ply, .obj, .off or .3mf)"));
    }
    let triangles = tri_only || a.faces == Some(FacesArg::Triangles) || (a.faces.is_none() && a.watermark.is_none());
    if tri_only && a.faces == Some(FacesArg::Polygons) {
        w.push(format!("{name}: {fmt} holds triangles only; --faces polygons applies to OBJ, PLY and OFF"));
    }
    if !tri_only && a.watermark.is_some() && a.faces == Some(FacesArg::Triangles) {
        w.push(format!("{name}: --faces triangles fans the watermark's hexagons, so it cannot be read back from it (drop --faces triangles)"));
    }
    if !tri_only && triangles && matches!(a.cap, Some(CapArg::Polygon)) {
        w.push(format!("{name}: --cap polygon caps are split into triangles in a triangle file; add --faces polygons to keep them as n-gons"));
    }
    if a.ascii && matches!(out, Some(MeshFormat::Obj | MeshFormat::Off)) {
        w.push(format!("--ascii applies to STL and PLY; {name} is text anyway"));
    }
    if a.ascii && out == Some(MeshFormat::ThreeMf) {
        w.push(format!("--ascii applies to STL and PLY; {name} is 3MF, zipped XML text"));
    }
    w
}

/// A region map: 0 = quad, any other integer = hexagon (maps saved by numpy are often int64
/// or bool); labels other than 0 and 1 are accepted and announced, non-finite ones refused.
fn region_labels(path: &Path, limits: &ReadLimits, warnings: &mut Vec<String>) -> CliResult<Vec<u8>> {
    let m = orgmesh::io::npy::read_npy_labels_with(path, limits).map_err(unreadable)?;
    if let Some(k) = m.data.iter().position(|x| !x.is_finite()) {
        return Err(format!("{}: region label at (row {}, column {}) is {}; labels are 0 (quad) or 1 (hexagon)", path.display(), k / m.cols, k % m.cols, m.data[k]).into());
    }
    let others: std::collections::BTreeSet<String> = m.data.iter().filter(|&&x| x != 0.0 && x != 1.0).map(|x| x.to_string()).collect();
    if !others.is_empty() {
        let n = m.data.iter().filter(|&&x| x != 0.0 && x != 1.0).count();
        let shown: Vec<String> = others.iter().take(8).cloned().collect();
        warnings.push(format!(
            "{}: {n} samples have labels other than 0 (quad) and 1 (hexagon): {}{}; every non-zero label is taken as a hexagon",
            path.display(),
            shown.join(", "),
            if others.len() > 8 { ", …" } else { "" }
        ));
    }
    Ok(m.data.iter().map(|&x| u8::from(x != 0.0)).collect())
}

/// A flag that overrides a different value of the metadata file wins, and says so with both
/// values (a silent override is how a scan ends up reconstructed on the wrong grid).
fn override_warnings(scan: &Path, meta: Option<&Path>, flags: &MetaPatch) -> Vec<String> {
    use orgmesh::io::scan_file::{read_meta, sidecar_of};
    let Some(path) = meta.map(Path::to_path_buf).or_else(|| sidecar_of(scan)) else { return Vec::new() };
    // An unreadable sidecar is reported by the reader itself.
    let Ok(side) = read_meta(&path) else { return Vec::new() };
    let mut w = Vec::new();
    let mut num = |flag: &str, key: &str, f: Option<f64>, v: Option<f64>| {
        if let (Some(f), Some(v)) = (f, v) {
            if f != v {
                w.push(format!("{flag} {f} overrides {key} {v} of {}", path.display()));
            }
        }
    };
    num("--theta-step", "theta_step_deg", flags.theta_step_deg, side.theta_step_deg);
    num("--theta0", "theta0_deg", flags.theta0_deg, side.theta0_deg);
    num("--z-step", "z_step", flags.z_step, side.z_step);
    num("--z0", "z0", flags.z0, side.z0);
    num("--cutoff", "cutoff", flags.cutoff, side.cutoff);
    num("--max-range", "max_range", flags.max_range, side.max_range);
    let name = |v: serde_json::Value| v.as_str().unwrap_or_default().to_string();
    if let (Some(f), Some(v)) = (flags.closure, side.closure) {
        if f != v {
            w.push(format!("--closure {} overrides closure {} of {}", name(serde_json::json!(f)), name(serde_json::json!(v)), path.display()));
        }
    }
    if let (Some(f), Some(v)) = (flags.sampling, side.sampling) {
        if f != v {
            w.push(format!("--sampling {} overrides sampling {} of {}", name(serde_json::json!(f)), name(serde_json::json!(v)), path.display()));
        }
    }
    w
}

/// Share of empty bins above which a point cloud was probably binned about the wrong axis.
const EMPTY_BIN_WARNING: f64 = 0.5;

/// A point cloud whose bins are mostly empty was probably binned about the wrong axis.
fn empty_bins_warning(path: &Path, imp: &Imported, fitted: bool) -> Option<String> {
    let counts = imp.counts.as_ref()?;
    let empty = counts.iter().filter(|&&c| c == 0).count();
    let share = empty as f64 / counts.len().max(1) as f64;
    (share > EMPTY_BIN_WARNING).then(|| {
        let hint = if fitted { "check the cloud and the bin steps" } else { "the cloud may not be centred on the turntable axis: try --axis-fit, or give --axis" };
        format!("{}: {empty} of {} bins ({:.0} %) are empty; {hint}", path.display(), counts.len(), 100.0 * share)
    })
}

fn run_import(a: &ImportArgs) -> CliResult<()> {
    let out = ScanOut::new(&a.output)?;
    let mut files = OutputSet::new();
    scan_inputs(&mut files, &a.input, a.meta.as_deref(), None);
    out.register(&mut files);
    files.check().map_err(|e| e.to_string())?;
    let overrides = MetaPatch { theta_step_deg: a.theta_step, z_step: a.z_step, ..MetaPatch::default() };
    let (scan, imported) = read_scan_with(&a.input, a.meta.as_deref(), &overrides, &a.input_args.options(&a.limits)?).map_err(scan_unreadable)?;
    let counts = imported.as_ref().and_then(|i| i.counts.as_deref());
    let line = out.write(files, &scan, counts, &a.input)?;
    if let Some(imp) = &imported {
        cli::console::note(&import_note(&a.input, imp));
        if let Some(w) = empty_bins_warning(&a.input, imp, a.input_args.axis_fit) {
            cli::console::warn(&w);
        }
    }
    let v = serde_json::json!({ "input": a.input.display().to_string(), "output": a.output.display().to_string(), "rows": scan.rows(), "cols": scan.cols(),
        "samples": SampleStatus::ALL.iter().map(|&s| (s.name().to_string(), serde_json::json!(scan.count(s)))).collect::<serde_json::Map<_, _>>() });
    cli::console::done(&format!("{} → {line}", a.input.display()), &v);
    Ok(())
}

/// The files a scan is written to by `import`, `filter`, `modify` and `fuse`: the matrix
/// (`.npy`, `.txt` or a 16-bit `.png`), its sidecar `NAME.json`, and the companions that
/// apply: colour `NAME.rgb.npy`, status mask `NAME.status.npy` (when samples were filled or
/// replaced, so the record of what was measured survives), bin counts `NAME.counts.npy`.
struct ScanOut {
    out: PathBuf,
    ext: String,
    sidecar: PathBuf,
    rgb: PathBuf,
    status: PathBuf,
    counts: PathBuf,
}

impl ScanOut {
    fn new(out: &Path) -> CliResult<ScanOut> {
        let ext = out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).unwrap_or_default();
        if !matches!(ext.as_str(), "npy" | "txt" | "png") {
            return Err(format!("{}: unknown scan output format (use .npy, .txt or .png)", out.display()).into());
        }
        let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("scan").to_string();
        let companion = |what: &str| out.with_file_name(format!("{stem}.{what}.npy"));
        Ok(ScanOut { out: out.into(), ext, sidecar: out.with_extension("json"), rgb: companion("rgb"), status: companion("status"), counts: companion("counts") })
    }

    /// Registers the matrix and the sidecar (the companions join when known).
    fn register(&self, files: &mut OutputSet) {
        files.output("-o", &self.out).output("the sidecar", &self.sidecar);
    }

    /// Writes every file of `scan` (all or none), returning a line that says what was written.
    fn write(&self, mut files: OutputSet, scan: &Scan, counts: Option<&[u32]>, source: &Path) -> CliResult<String> {
        let out = &self.out;
        let placement = scan.placement().map_err(|e| format!("{}: {e}", source.display()))?;
        // Voids are written as NaN whatever the reader stored.
        let data = scan.radii().iter().zip(scan.status()).map(|(&r, s)| if *s == SampleStatus::Void { f64::NAN } else { r }).collect();
        let m = Matrix { rows: scan.rows(), cols: scan.cols(), data };
        let recorded = scan.status().iter().any(|s| matches!(s, SampleStatus::Filled | SampleStatus::Replaced));
        let has = [(&self.rgb, scan.rgb().is_some(), "the colour file"), (&self.status, recorded, "the status file"), (&self.counts, counts.is_some(), "the counts file")];
        // What is written is known now; check the full set again before writing anything.
        for (p, on, what) in has {
            if on {
                files.output(what, p);
            }
        }
        files.check().map_err(|e| e.to_string())?;
        let companions: Vec<&Path> = files.outputs().filter(|p| *p != out.as_path() && *p != self.sidecar.as_path()).collect();
        announce_companions(out, &self.sidecar, &companions)?;
        for (stale, on, _) in has {
            if !on && stale.exists() {
                cli::console::warn(&format!("{} is left from an earlier run; it does not belong to the new {}", stale.display(), out.display()));
            }
        }
        let mut side = MetaPatch::describing(&scan.meta, &placement);
        let mut batch = Batch::new();
        match self.ext.as_str() {
            "npy" => batch.write(out, |w| write_npy_to(w, &m)).map_err(|e: MatrixError| e.in_file(out, "write").to_string())?,
            "txt" => batch.write(out, |w| write_text_to(w, &m)).map_err(|e: MatrixError| e.in_file(out, "write").to_string())?,
            _ => {
                let d = auto_scale(&m).map_err(|e| format!("{}: {e}", out.display()))?;
                batch.write(out, |w| write_png16_to(w, &m, &d)).map_err(|e| format!("{}: {e}", out.display()))?;
                side.depth_scale = Some(d.scale);
                side.depth_offset = Some(d.offset);
            }
        }
        let name = |p: &Path| p.file_name().map(PathBuf::from);
        if let Some(rgb) = scan.rgb() {
            batch.write(&self.rgb, |w| write_npy_rgb_to(w, m.rows, m.cols, rgb)).map_err(|e: MatrixError| e.in_file(&self.rgb, "write").to_string())?;
            side.rgb = name(&self.rgb);
        }
        if recorded {
            let codes: Vec<u8> = scan.status().iter().map(|s| s.code()).collect();
            batch.write(&self.status, |w| write_npy_u8_to(w, m.rows, m.cols, &codes)).map_err(|e: MatrixError| e.in_file(&self.status, "write").to_string())?;
            side.status = name(&self.status);
        }
        if let Some(counts) = counts {
            let c = Matrix { rows: m.rows, cols: m.cols, data: counts.iter().map(|&c| c as f64).collect() };
            batch.write(&self.counts, |w| write_npy_to(w, &c)).map_err(|e: MatrixError| e.in_file(&self.counts, "write").to_string())?;
        }
        let text = side.to_json();
        batch.write(&self.sidecar, |w| w.write_all(text.as_bytes())).map_err(|e: std::io::Error| format!("{}: {e}", self.sidecar.display()))?;
        batch.commit().map_err(|e| e.to_string())?;
        let n = |s| scan.count(s);
        let mut line = format!("{} ({}×{}, {} void", out.display(), m.rows, m.cols, n(SampleStatus::Void));
        for s in [SampleStatus::Filled, SampleStatus::Replaced] {
            if n(s) > 0 {
                line.push_str(&format!(", {} {}", n(s), s.name()));
            }
        }
        line.push_str(&format!(") + {}", self.sidecar.display()));
        Ok(line)
    }
}

/// The boundary-mesh format of `-o` (`.msh`, `.vtu`), if it names one.
fn bem_format(path: &Path) -> Option<FemFormat> {
    FemFormat::from_extension(path).filter(|f| f.holds_boundary())
}

/// Writes the BEM boundary mesh (`-o X.msh / X.vtu`): the full boundary (triangles, or the
/// organized quads with `--faces polygons` where every face has at most 4 corners) or its
/// area-equalising decimation. Returns a line for the summary.
fn write_bem(batch: &mut Batch, rec: &orgmesh::Reconstruction, job: &Job<'_>, format: FemFormat, pb: &ProgressBar) -> CliResult<serde_json::Value> {
    use orgmesh::solid::bem::{boundary_of, decimate, DecimateOptions};
    let other = rec.other_sheet();
    let (m, info) = match job.bem_elements {
        Some(target) => {
            let iv = rec.intervals();
            let d = decimate(&rec.placement, iv.outer, iv.inner, rec.mode == Mode::Object, other, &DecimateOptions { target, quads: job.polygons })
                .map_err(|e| format!("--bem-elements: {e}"))?;
            let info = serde_json::json!({ "target": target, "faces": d.mesh.len(), "grid": [d.grid.0, d.grid.1], "area_max_over_min": d.area_ratio, "area_cv": d.area_cv });
            (d.mesh, info)
        }
        None => {
            let quads_fit = job.polygons && rec.mesh.faces.iter().all(|f| f.len() <= 4) && !rec.mesh.has_centred_faces();
            let m = if quads_fit { boundary_of(&rec.mesh, &rec.placement, other) } else { boundary_of(&rec.mesh.triangulated(), &rec.placement, other) };
            let faces = m.len();
            (m, serde_json::json!({ "faces": faces }))
        }
    };
    pb.set_message("writing the boundary mesh");
    let work = orgmesh::io::fem::boundary_work(format, &m);
    let bar = progress(work);
    batch
        .write(job.output, |w| orgmesh::io::fem::write_boundary(w, format, &m, &mut |n| bar.inc(n)))
        .map_err(|e: std::io::Error| format!("{}: {e}", job.output.display()))?;
    bar.finish_and_clear();
    Ok(info)
}

fn run_job(job: Job<'_>) -> CliResult<()> {
    let t0 = Instant::now();
    let model = model_format_of(job.output, job.format)?;
    let bem = match model {
        ModelFormat::Bem(f) => Some(f),
        _ => None,
    };
    // 3MF and STEP record the unit; a scan unit they cannot name is refused before any work.
    let unit = match model {
        ModelFormat::Mesh(MeshFormat::ThreeMf) => orgmesh::io::Unit::from_units(&job.scan.meta.units).map_err(|e| format!("{}: {e}", job.output.display()))?,
        ModelFormat::Step => cli::step::unit(job.output, &job.scan.meta.units)?,
        _ => orgmesh::io::Unit::default(),
    };
    // The STEP B-rep is built from the polygons; the format below only picks their form.
    let format = match model {
        ModelFormat::Mesh(f) => f,
        ModelFormat::Step | ModelFormat::Bem(_) => MeshFormat::Obj,
    };
    if job.world.is_some() && job.stream == StreamArg::Always {
        return Err("--stream: a model placed in world coordinates (--world) is written from memory".into());
    }
    if let ModelFormat::Mesh(f) = model {
        if job.world.is_none() && run_streamed(&job, f, t0)? {
            return Ok(());
        }
    }
    let pb = progress(3);
    pb.set_message("assembling the solid");
    let mut rec = reconstruct(&job.scan, &job.opts).map_err(|e| format!("{}: {e}", job.source))?;
    if let Some((_, f)) = &job.world {
        for p in &mut rec.mesh.positions {
            *p = f.to_world(*p);
        }
    }
    pb.inc(1);
    let mut warnings = job.warnings.clone();
    warnings.extend(rec.warnings.iter().map(|w| format!("{}: {w}", job.source)));
    pb.set_message("writing the mesh");
    let wopts = WriteOptions { encoding: job.encoding, unit };
    // Every output is staged and renamed into place only when all are written.
    let mut batch = Batch::new();
    let mut stl_offset = None;
    let polygons = (job.polygons && !format.triangles_only()) || model == ModelFormat::Step;
    let mut bem_info = None;
    let mut step_entry = None;
    let mesh = if let Some(f) = bem {
        bem_info = Some(write_bem(&mut batch, &rec, &job, f, &pb)?);
        orgmesh::PolyMesh::default()
    } else if model == ModelFormat::Step {
        let name = job.output.file_stem().filter(|_| !orgmesh::io::outputs::is_stdout(job.output)).map_or("orgmesh solid".into(), |s| s.to_string_lossy().into_owned());
        pb.set_message(if job.step.kind == cli::step::StepKind::Smooth { "fitting the smooth B-rep" } else { "building the B-rep" });
        step_entry = Some(cli::step::write(&mut batch, job.output, cli::step::StepSource::Reconstruction(&rec), &job.step, unit, &name, &mut warnings)?);
        orgmesh::PolyMesh::default()
    } else if format == MeshFormat::Stl {
        let mut tri = rec.mesh.triangulated();
        stl_offset = float32_placement(&mut tri, job.output, &rec.scan.meta.units, &mut warnings)?;
        tri
    } else if format == MeshFormat::ThreeMf {
        let tri = rec.mesh.triangulated();
        float32_readers(&tri, job.output, &mut warnings);
        tri
    } else if polygons {
        rec.mesh.compacted()
    } else {
        rec.mesh.triangulated()
    };
    if matches!(model, ModelFormat::Mesh(_)) {
        batch.write(job.output, |mut w| write_mesh_to(&mut w, &mesh, format, &wopts)).map_err(|e: MeshIoError| e.in_file(job.output, "write").to_string())?;
    }
    pb.inc(1);
    let mut element_info = None;
    if let Some(path) = job.elements {
        pb.set_message("writing the elements");
        let ef = FemFormat::from_extension(path).ok_or_else(|| format!("{}: element meshes are written as .vtu, .msh or .inp", path.display()))?;
        let el = rec.elements_with(job.layers).map_err(|e| e.to_string())?;
        let bar = progress(orgmesh::io::fem::element_work(ef, &el));
        batch.write(path, |w| orgmesh::io::fem::write_elements(w, ef, &el, &mut |n| bar.inc(n))).map_err(|e: std::io::Error| format!("{}: {e}", path.display()))?;
        bar.finish_and_clear();
        let (wedges, hexahedra) = el.counts();
        let groups: serde_json::Map<String, serde_json::Value> = el.surfaces.iter().map(|s| (s.group.name().to_string(), serde_json::json!(s.faces.len()))).collect();
        element_info = Some(serde_json::json!({ "layers": job.layers, "wedges": wedges, "hexahedra": hexahedra, "nodes": el.positions.len(), "groups": groups }));
    }
    if let Some(path) = job.save_regions {
        let map = rec.regions.as_ref().ok_or("--save-regions needs --mesh mixed")?;
        let (rows, cols) = (rec.placement.grid.rows(), rec.placement.grid.cols());
        let m = Matrix { rows, cols, data: map.iter().map(|&x| x as f64).collect() };
        batch.write(path, |w| write_npy_to(w, &m)).map_err(|e: MatrixError| e.in_file(path, "write").to_string())?;
    }
    pb.inc(1);
    pb.finish_and_clear();
    let mut extra = serde_json::Map::new();
    if let Some(info) = bem_info {
        extra.insert("boundary_mesh".into(), info);
    }
    if let Some(info) = element_info {
        extra.insert("elements".into(), info);
    }
    if let Some(step) = step_entry {
        extra.insert("step".into(), step);
    }
    if let Some(off) = stl_offset {
        extra.insert("stl_offset".into(), serde_json::json!(off));
    }
    if let Some((file, f)) = &job.world {
        extra.insert("world".into(), serde_json::json!({ "frame": file.display().to_string(), "origin": f.origin, "e1": f.basis[0], "e2": f.basis[1], "e3": f.basis[2] }));
    }
    let end = RunEnd { source: &job.source, output: job.output, report: job.report, units: &rec.scan.meta.units, operators: &job.operators, polygons, streamed: false };
    end.finish(&rec.summary(), warnings, extra, batch, t0)
}

/// The streamed path (`orgmesh::io::stream`): returns `false` when the job takes the
/// in-memory path instead (it does not apply, or STL's float32 needs the mesh re-centred).
fn run_streamed(job: &Job<'_>, format: MeshFormat, t0: Instant) -> CliResult<bool> {
    use orgmesh::io::stream::{not_streamable, reconstruct_streamed, StreamOptions, StreamWriteError, StreamedError};
    if job.stream == StreamArg::Never {
        return Ok(false);
    }
    let to_stdout = orgmesh::io::outputs::is_stdout(job.output);
    let why = not_streamable(&job.opts, format, job.encoding == Encoding::Binary)
        .or_else(|| job.elements.map(|_| "--elements are built from the mesh in memory".to_string()))
        .or_else(|| job.save_regions.map(|_| "--save-regions needs mixed meshing".to_string()))
        // STL to standard output: a float32 re-centring could not take back bytes sent.
        .or_else(|| (to_stdout && format == MeshFormat::Stl && job.stream == StreamArg::Auto).then(|| "STL to standard output".to_string()));
    if let Some(why) = why {
        if job.stream == StreamArg::Always {
            return Err(format!("--stream: {why}").into());
        }
        return Ok(false);
    }
    let pb = progress(orgmesh::io::stream::progress_rows(job.scan.rows(), format, job.opts.mode == Mode::Scene, false));
    pb.set_message("building and writing the solid");
    let sopts = StreamOptions { format, polygons: job.polygons, ..StreamOptions::default() };
    let tick = |n: u64| pb.inc(n);
    let mut batch = Batch::new();
    let result = if to_stdout {
        let mut out = std::io::BufWriter::with_capacity(1 << 20, std::io::stdout());
        let r = reconstruct_streamed(&job.scan, &job.opts, &sopts, &mut out, &tick);
        std::io::Write::flush(&mut out).map_err(|e| format!("standard output: {e}"))?;
        r
    } else {
        let mut res = None;
        let staged = batch.write_send(job.output, |w| -> Result<(), StreamedError> {
            res = Some(reconstruct_streamed(&job.scan, &job.opts, &sopts, w, &tick)?);
            Ok(())
        });
        match staged {
            Ok(()) => Ok(res.expect("the staged writer ran")),
            Err(e) => Err(e),
        }
    };
    pb.finish_and_clear();
    let rec = match result {
        Ok(r) => r,
        Err(StreamedError::Write(StreamWriteError::NotFloat32(_))) if !to_stdout => return Ok(false),
        Err(StreamedError::Reconstruct(e)) => return Err(format!("{}: {e}", job.source).into()),
        Err(e) => return Err(format!("{}: {e}", job.output.display()).into()),
    };
    let mut warnings = job.warnings.clone();
    warnings.extend(rec.prepared.warnings.iter().map(|w| format!("{}: {w}", job.source)));
    let end = RunEnd { source: &job.source, output: job.output, report: job.report, units: &rec.prepared.scan.meta.units, operators: &job.operators, polygons: job.polygons && !format.triangles_only(), streamed: true };
    end.finish(&rec.summary(), warnings, serde_json::Map::new(), batch, t0)?;
    Ok(true)
}

/// What a reconstruction run reports and commits once its model is written (in memory or
/// streamed): the warnings, the report (the summary, the run's own keys and `extra`), the
/// commit of the staged files, and the result line.
struct RunEnd<'a> {
    source: &'a str,
    output: &'a Path,
    report: Option<&'a Path>,
    units: &'a str,
    operators: &'a [serde_json::Value],
    polygons: bool,
    streamed: bool,
}

impl RunEnd<'_> {
    fn finish(&self, s: &orgmesh::pipeline::Summary, warnings: Vec<String>, extra: serde_json::Map<String, serde_json::Value>, mut batch: Batch, t0: Instant) -> CliResult<()> {
        for w in &warnings {
            cli::console::warn(w);
        }
        let mut summary = serde_json::to_value(s).map_err(|e| e.to_string())?;
        summary["warnings"] = serde_json::json!(warnings);
        if !self.operators.is_empty() {
            summary["operators"] = serde_json::json!(self.operators);
        }
        for (k, v) in extra {
            summary[k] = v;
        }
        // What the file holds: its faces are the polygons (`faces`, `volume`, ...) or their
        // triangulation (`triangles`, `triangulated_volume`, ...).
        summary["output_faces"] = serde_json::json!(if self.polygons { "polygons" } else { "triangles" });
        if self.streamed {
            summary["streamed"] = serde_json::json!(true);
        }
        summary["seconds"] = serde_json::json!(t0.elapsed().as_secs_f64());
        summary["input"] = serde_json::json!(self.source);
        summary["output"] = serde_json::json!(self.output.display().to_string());
        summary["units"] = serde_json::json!(self.units);
        summary[REPORT_KEY] = serde_json::json!(1);
        if let Some(path) = self.report {
            let mut text = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
            if orgmesh::io::outputs::is_stdout(path) {
                text.push('\n');
            }
            batch.write(path, |w| w.write_all(text.as_bytes())).map_err(|e: std::io::Error| format!("{}: {e}", path.display()))?;
        }
        if orgmesh::io::outputs::is_stdout(self.output) || self.report.is_some_and(orgmesh::io::outputs::is_stdout) {
            // Standard output carries a file: the result line goes to standard error.
            cli::console::stdout_is_data();
        }
        batch.commit().map_err(|e| e.to_string())?;
        let line = format!(
            "{}: {}×{} {} {} scan → {} ({} vertices, {} faces, volume {:.6} {}³, {:?}, {} voids filled) in {:.3} s",
            self.source,
            s.rows,
            s.cols,
            s.closure,
            s.mode,
            self.output.display(),
            s.vertices,
            s.faces,
            s.volume,
            self.units,
            s.condition,
            s.voids_filled,
            t0.elapsed().as_secs_f64()
        );
        cli::console::done(&line, &summary);
        Ok(())
    }
}

/// The streamed path for an NPY scan file read by rows, never held in memory (any size):
/// applies when nothing needs the whole scan (no --filter, --modify, --resample, colour or
/// status file) and the output streams. Returns `false` to read the scan in memory instead
/// (also when the scan has voids to fill, unless `--stream` insists).
fn run_rows(a: &ReconstructArgs, overrides: &MetaPatch, steps: &[(String, Step)]) -> CliResult<bool> {
    use orgmesh::io::stream::{not_streamable, reconstruct_rows, RowsError, StreamOptions, StreamWriteError, StreamedError};
    let t0 = Instant::now();
    if a.stream == StreamArg::Never || orgmesh::io::outputs::is_stdout(&a.scan) || a.world || a.misses == MissesArg::Empty {
        return Ok(false);
    }
    // Regular files only: a FIFO's first bytes are read once, by the in-memory reader.
    let regular = std::fs::metadata(&a.scan).is_ok_and(|m| m.is_file());
    let npy = regular && matches!(a.input_args.format, Some(FormatArg::Npy) | None) && std::fs::File::open(&a.scan).and_then(|mut f| {
        let mut magic = [0u8; 6];
        std::io::Read::read_exact(&mut f, &mut magic).map(|_| &magic == b"\x93NUMPY")
    }).unwrap_or(false);
    if !npy || a.resample.is_some() || a.rgb.is_some() || a.elements.is_some() || a.save_regions.is_some() || a.bem_elements.is_some() {
        return Ok(false);
    }
    let ModelFormat::Mesh(format) = model_format_of(&a.output, a.output_format)? else { return Ok(false) };
    let to_stdout = orgmesh::io::outputs::is_stdout(&a.output);
    if to_stdout && format == MeshFormat::Stl && a.stream == StreamArg::Auto {
        return Ok(false);
    }
    let limits = a.limits.limits();
    let side = a.meta.clone().or_else(|| sidecar_of(&a.scan));
    let patch = match &side {
        Some(p) => orgmesh::io::scan_file::read_meta_with(p, &limits).map_err(scan_unreadable)?,
        None => MetaPatch::default(),
    };
    if patch.rgb.is_some() || patch.status.is_some() {
        return Ok(false);
    }
    let mut meta = orgmesh::ScanMeta::default();
    patch.apply(&mut meta);
    overrides.apply(&mut meta);
    let mut warnings = Vec::new();
    let mode = choose_mode(a.mode, meta.mode, side.as_deref(), &mut warnings);
    warnings.extend(flag_warnings(a, mode, None, false));
    warnings.extend(override_warnings(&a.scan, a.meta.as_deref(), overrides));
    let opts = ReconstructOptions {
        mode,
        kind: a.mesh.kind(),
        shell: a.shell,
        voids: a.voids.parse().map_err(|e| format!("--voids: {e}"))?,
        cap: match a.cap {
            Some(CapArg::Polygon) => CapStyle::Polygon,
            _ => CapStyle::Fan,
        },
        watermark: a.watermark.as_deref().map(orgmesh::watermark::parse_hex).transpose().map_err(|e| format!("--watermark: {e}"))?,
        ..Default::default()
    };
    if matches!(a.mesh, MeshArg::Mixed) || not_streamable(&opts, format, !a.ascii).is_some() {
        return Ok(false);
    }
    let source = orgmesh::io::npy::NpyRows::open(&a.scan).map_err(|e| scan_unreadable(e.into()))?;
    let (rows, cols) = orgmesh::scan::rows::RowSource::shape(&source);
    // Operators run band-wise (their halo rows read again by each band, their statistics by
    // pre-passes): worth it where the scan is beyond what the in-memory path takes; there,
    // each step's report (samples changed) comes from the in-memory run.
    let beyond_memory = (rows as u64).saturating_mul(cols as u64) > limits.max_samples;
    if !steps.is_empty() && a.stream == StreamArg::Auto && !beyond_memory {
        return Ok(false);
    }
    let step_list: Vec<Step> = steps.iter().map(|(_, s)| s.clone()).collect();
    let filtered = if steps.is_empty() {
        None
    } else {
        let pb = spinner("operators: passes over the scan (largest radius, voids, statistics)");
        let f = orgmesh::ops::rows::StepRows::new(&source, &meta, &step_list);
        pb.finish_and_clear();
        Some(f.map_err(|e| format!("{}: {e}", a.scan.display()))?)
    };
    let rows_in: &dyn orgmesh::scan::rows::RowSource = match &filtered {
        Some(f) => f,
        None => &source,
    };
    let halo = filtered.as_ref().map_or(0, |f| f.halo());
    // A staged file is discarded on error, so a void found mid-way costs nothing there: the
    // radii are classified as the passes read them (standard output keeps the pre-pass, so
    // nothing is written before a void is refused).
    let screen_as_read = !to_stdout;
    let pre_pass = !screen_as_read || (mode == Mode::Scene && meta.cutoff.is_none());
    let pb = progress(orgmesh::io::stream::progress_rows(rows, format, mode == Mode::Scene, pre_pass));
    pb.set_message("building and writing the solid");
    let polygons = a.faces == Some(FacesArg::Polygons);
    let sopts = StreamOptions { format, polygons, min_rows: 4 * halo, screen_as_read, ..StreamOptions::default() };
    let tick = |n: u64| pb.inc(n);
    let mut batch = Batch::new();
    let result = if to_stdout {
        let mut out = std::io::BufWriter::with_capacity(1 << 20, std::io::stdout());
        let r = reconstruct_rows(rows_in, &meta, &opts, &sopts, &mut out, &tick);
        std::io::Write::flush(&mut out).map_err(|e| format!("standard output: {e}"))?;
        r
    } else {
        let mut res = None;
        let staged = batch.write_send(&a.output, |w| -> Result<(), RowsError> {
            res = Some(reconstruct_rows(rows_in, &meta, &opts, &sopts, w, &tick)?);
            Ok(())
        });
        staged.map(|()| res.expect("the staged writer ran"))
    };
    pb.finish_and_clear();
    let source_name = a.scan.display().to_string();
    let rec = match result {
        Ok(r) => r,
        // Voids to fill, or STL that float32 must re-centre: the in-memory path does both.
        Err(RowsError::Voids { .. }) | Err(RowsError::Streamed(StreamedError::Write(StreamWriteError::NotFloat32(_)))) if a.stream == StreamArg::Auto && !to_stdout => return Ok(false),
        Err(RowsError::Streamed(StreamedError::Reconstruct(e))) => return Err(format!("{source_name}: {e}").into()),
        Err(e @ (RowsError::Voids { .. } | RowsError::Rows(_))) => return Err(format!("{source_name}: {e}").into()),
        Err(e) => return Err(format!("{}: {e}", a.output.display()).into()),
    };
    // Streamed operators: no per-step counts (that would take another pass each).
    let operators: Vec<serde_json::Value> = steps.iter().map(|(name, _)| serde_json::json!({ "step": name, "streamed": true, "halo_rows": halo })).collect();
    let end = RunEnd { source: &source_name, output: &a.output, report: a.report.as_deref(), units: &meta.units, operators: &operators, polygons: polygons && !format.triangles_only(), streamed: true };
    end.finish(&rec.summary(), warnings, serde_json::Map::new(), batch, t0)?;
    Ok(true)
}

/// STL stores float32: checks that the rounded mesh still is the solid (nothing merged or
/// infinite, volume kept), re-centres it along the axis when that restores it (the offset is
/// returned, announced and recorded in the report), and refuses otherwise.
fn float32_placement(tri: &mut orgmesh::PolyMesh, out: &Path, units: &str, warnings: &mut Vec<String>) -> CliResult<Option<[f64; 3]>> {
    let placed = orgmesh::io::float32::place_for_stl(tri, &Default::default()).map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(placed.map(|s| {
        warnings.push(format!("{}: {}", out.display(), s.warning(units)));
        s.offset
    }))
}

/// 3MF stores decimal text, so the file holds the doubles exactly and STL's float32 guard does
/// not apply to it; but lib3mf and most slicers read coordinates into float32, so a solid
/// that float32 cannot hold is announced (the file is still written, exact).
fn float32_readers(tri: &orgmesh::PolyMesh, out: &Path, warnings: &mut Vec<String>) {
    if let Some(w) = orgmesh::io::float32::float32_reader_warning(tri, &Default::default()) {
        warnings.push(format!("{}: {w}", out.display()));
    }
}

fn numbers(flag: &str, text: &str, counts: &[usize]) -> CliResult<Vec<f64>> {
    let v: Vec<f64> = text
        .split(',')
        .map(|x| x.trim().parse::<f64>().map_err(|_| format!("{flag}: '{x}' is not a number")))
        .collect::<Result<_, _>>()?;
    if !counts.contains(&v.len()) || v.iter().any(|x| !x.is_finite()) {
        return Err(format!("{flag}: expected {} finite comma-separated numbers, got '{text}'", counts.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(" or ")).into());
    }
    Ok(v)
}

fn run_scan(a: &ScanArgs) -> CliResult<()> {
    let t0 = Instant::now();
    if a.output.extension().and_then(|x| x.to_str()).map(|x| x.eq_ignore_ascii_case("npy")) != Some(true) {
        return Err(format!("{}: scans are written as .npy", a.output.display()).into());
    }
    let limits = a.limits.limits();
    limits.check_grid("--rows × --cols", a.rows as u64, a.cols as u64).map_err(|e| e.to_string())?;
    let (sidecar_file, frame_file) = (a.output.with_extension("json"), orgmesh::io::scan_file::frame_path(&a.output));
    let misses_file = orgmesh::io::scan_file::misses_path(&a.output);
    let mut files = OutputSet::new();
    files.input("the input mesh", &a.mesh);
    files.output("-o", &a.output).output("the sidecar", &sidecar_file).output("the frame file", &frame_file).output("the miss mask", &misses_file);
    files.check().map_err(|e| e.to_string())?;
    announce_companions(&a.output, &sidecar_file, &[&frame_file, &misses_file])?;
    let mut mesh = read_mesh_with(&a.mesh, &limits).map_err(unreadable)?;
    if !(a.scale.is_finite() && a.scale > 0.0) {
        return Err(format!("--scale must be a positive finite number, got {}", a.scale).into());
    }
    if a.scale != 1.0 {
        for p in &mut mesh.positions {
            *p = p.map(|x| x * a.scale);
        }
    }
    let axis = match a.axis.as_deref().map(parse_axis).transpose()? {
        None => Axis::through_centroid(&mesh, [0.0, 0.0, 1.0]),
        Some((None, d)) => Axis::through_centroid(&mesh, d),
        Some((Some(point), direction)) => Axis { point, direction },
    };
    let z_range = a.z_range.as_deref().map(|t| numbers("--z-range", t, &[2]).map(|v| (v[0], v[1]))).transpose()?;
    let opts = ScanOptions {
        axis,
        rows: a.rows,
        cols: a.cols,
        z_range,
        theta0_deg: a.theta0,
        mode: match a.mode {
            ModeArg::Object => Mode::Object,
            ModeArg::Scene => Mode::Scene,
        },
        noise: NoiseOptions { sigma: a.noise, spike_prob: a.spikes, spike_scale: a.spike_scale, dropout_prob: a.dropouts, blur_rows: a.blur, seed: a.seed },
        units: a.units.clone(),
    };
    let v = scan_mesh(&mesh, &opts).map_err(|e| format!("{}: {e}", a.mesh.display()))?;
    if v.stats.hits == 0 {
        return Err(format!(
            "{}: no ray hit the mesh ({} rays): check --axis, --z-range and --scale (the mesh spans {})",
            a.mesh.display(),
            v.stats.misses,
            extent(&mesh)
        ).into());
    }
    // The scan must be one `reconstruct` can place (heights and steps in the usable range).
    let placement = v.scan.placement().map_err(|e| format!("{}: {e}", a.mesh.display()))?;
    let sidecar = MetaPatch::describing(&v.scan.meta, &placement).to_json();
    let frame = serde_json::json!({
        FRAME_KEY: 1, "mesh": a.mesh.display().to_string(), "scale": a.scale, "axis_point": axis.point, "axis_direction": axis.direction,
        "origin": v.frame.origin, "e1": v.frame.basis[0], "e2": v.frame.basis[1], "e3": v.frame.basis[2],
        "mode": opts.mode.name(), "noise": { "sigma": a.noise, "spike_prob": a.spikes, "spike_scale": a.spike_scale,
        "dropout_prob": a.dropouts, "blur_rows": a.blur, "seed": a.seed }, "stats": v.stats,
    });
    let matrix = Matrix { rows: v.scan.rows(), cols: v.scan.cols(), data: v.scan.radii().to_vec() };
    let frame = serde_json::to_string_pretty(&frame).map_err(|e| e.to_string())? + "\n";
    let mut batch = Batch::new();
    batch.write(&a.output, |w| write_npy_to(w, &matrix)).map_err(|e: MatrixError| e.in_file(&a.output, "write").to_string())?;
    for (path, text) in [(&sidecar_file, &sidecar), (&frame_file, &frame)] {
        batch.write(path, |w| w.write_all(text.as_bytes())).map_err(|e: std::io::Error| format!("{}: {e}", path.display()))?;
    }
    // Which voids are misses (the ray saw nothing: empty) rather than dropouts (unknown), for
    // `reconstruct --misses empty` and `merge`.
    let misses: Vec<u8> = v.clean.iter().map(|r| u8::from(!(r.is_finite() && *r > 0.0))).collect();
    batch.write(&misses_file, |w| write_npy_u8_to(w, v.scan.rows(), v.scan.cols(), &misses)).map_err(|e: MatrixError| e.in_file(&misses_file, "write").to_string())?;
    batch.commit().map_err(|e| e.to_string())?;
    let line = format!(
        "{}: {}×{} {} scan → {} ({} hits, {} misses, {} spikes, {} dropouts) in {:.3} s",
        a.mesh.display(),
        a.rows,
        a.cols,
        opts.mode.name(),
        a.output.display(),
        v.stats.hits,
        v.stats.misses,
        v.stats.spikes,
        v.stats.dropouts,
        t0.elapsed().as_secs_f64()
    );
    let result = serde_json::json!({ "mesh": a.mesh.display().to_string(), "output": a.output.display().to_string(), "rows": a.rows, "cols": a.cols, "mode": opts.mode.name(), "stats": v.stats, "seconds": t0.elapsed().as_secs_f64() });
    cli::console::done(&line, &result);
    Ok(())
}

/// The bounding box of a mesh's positions, for messages.
fn extent(mesh: &orgmesh::PolyMesh) -> String {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in &mesh.positions {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let n = |x: f64| orgmesh::scan::Num(x).to_string();
    format!("x {}..{}, y {}..{}, z {}..{}", n(lo[0]), n(hi[0]), n(lo[1]), n(hi[1]), n(lo[2]), n(hi[2]))
}

fn run_watermark_read(file: &Path, limits: &ReadLimits) -> CliResult<()> {
    let mesh = read_mesh_with(file, limits).map_err(unreadable)?;
    let found = orgmesh::watermark::read(&mesh).map_err(|e| format!("{}: {e}", file.display()))?;
    let hex = orgmesh::watermark::to_hex(&found.payload);
    let v = serde_json::json!({ "file": file.display().to_string(), "payload": hex, "slots": found.slots, "frames": found.frames, "valid_frames": found.valid_frames });
    cli::console::done(&hex, &v);
    cli::console::note(&format!("{}: {} hexagon slots, {} of {} valid frames carry this payload", file.display(), found.slots, found.frames, found.valid_frames));
    Ok(())
}

fn run_check(file: &Path, json: bool, limits: &ReadLimits, zero_area_tolerance: Option<f64>) -> ExitCode {
    let mut opts = orgmesh::AnalyzeOptions::default();
    if let Some(t) = zero_area_tolerance {
        if !(t.is_finite() && t >= 0.0) {
            cli::console::error(&format!("--zero-area-tolerance {t}: expected a finite fraction ≥ 0 of the bounding-box diagonal"), 1);
            return ExitCode::from(1);
        }
        opts.zero_area_tolerance = t;
    }
    let mesh = match read_mesh_with(file, limits) {
        Ok(m) => m,
        Err(e) => {
            cli::console::error(&e.to_string(), 2);
            return ExitCode::from(2);
        }
    };
    let r = orgmesh::analyze_with(&mesh, &opts);
    let intersections = match (r.self_intersections, r.first_self_intersection) {
        (None, _) => "not checked".to_string(),
        (Some(n), Some((f, g))) => format!("{n} (first: faces {f} and {g})"),
        (Some(n), None) => n.to_string(),
    };
    if json {
        let mut v = serde_json::to_value(&r).unwrap_or_default();
        v["closed"] = serde_json::json!(r.closed());
        v["oriented"] = serde_json::json!(r.oriented());
        v["manifold"] = serde_json::json!(r.manifold());
        v["solid"] = serde_json::json!(r.is_solid());
        v["file"] = serde_json::json!(file.display().to_string());
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
    } else {
        println!(
            "{}: {:?} — {} vertices, {} edges, {} faces, euler {}, genus {}, {} component(s), volume {}, area {}; {} boundary, {} non-manifold, {} misoriented edges, {} pinched vertices, {} degenerate faces ({} zero-area), self-intersecting face pairs: {}, misnested shells: {}",
            file.display(),
            r.condition,
            r.vertices,
            r.edges,
            r.faces,
            r.euler,
            r.genus.map_or("n/a".to_string(), |g| g.to_string()),
            r.components,
            r.volume,
            r.area,
            r.boundary_edges,
            r.non_manifold_edges,
            r.misoriented_edges,
            r.pinched_vertices,
            r.degenerate_faces,
            r.zero_area_faces,
            intersections,
            r.misnested_shells.map_or("not checked".to_string(), |n| n.to_string())
        );
    }
    if r.is_solid() {
        return ExitCode::SUCCESS;
    }
    // Every defect found, not only the one that stopped the grade.
    let mut why = Vec::new();
    if r.condition == orgmesh::Condition::Empty {
        why.push(format!("no faces (an empty mesh or a point cloud: {} vertices)", mesh.positions.len()));
    }
    if r.degenerate_faces > 0 {
        why.push(format!("{} degenerate faces ({} zero-area, {} vertices not finite)", r.degenerate_faces, r.zero_area_faces, r.non_finite_vertices));
    }
    for (n, what) in [(r.non_manifold_edges, "non-manifold edges"), (r.misoriented_edges, "misoriented edges"), (r.boundary_edges, "boundary edges"), (r.pinched_vertices, "pinched vertices")] {
        if n > 0 {
            why.push(format!("{n} {what}"));
        }
    }
    if r.condition == orgmesh::Condition::VertexManifold {
        why.push(format!("volume {} is not positive (inside out?)", r.volume));
    }
    if r.self_intersections.unwrap_or(0) > 0 {
        why.push(format!("self-intersections: {intersections} pairs of faces intersect, so the volume counts overlaps twice"));
    }
    if let Some(n @ 1..) = r.misnested_shells {
        why.push(format!("{n} misnested shells (an outward shell inside another outward one, or an inward shell outside all): the volume counts them with the wrong sign"));
    }
    eprintln!("{}: not a solid ({}): {}", file.display(), r.condition.name(), why.join("; "));
    ExitCode::from(3)
}

#[cfg(test)]
mod cli_tests {
    /// clap checks its definitions only in debug builds of a parse: duplicate flag names
    /// between flattened groups (`--window` of Cyberware input and of a graft) pass silently
    /// in release and break parsing.
    #[test]
    fn the_command_line_definition_is_consistent() {
        use clap::CommandFactory;
        let cli = super::Cli::command();
        // What debug_assert checks too, but in every profile (the suite runs --release).
        fn walk(c: &clap::Command) {
            let mut seen = std::collections::BTreeSet::new();
            for a in c.get_arguments() {
                for name in a.get_long().into_iter().map(str::to_string).chain(a.get_short().map(|c| c.to_string())) {
                    assert!(seen.insert(name.clone()), "`{}`: flag --{name} is defined twice", c.get_name());
                }
            }
            c.get_subcommands().for_each(walk);
        }
        walk(&cli);
        cli.debug_assert();
    }
}
