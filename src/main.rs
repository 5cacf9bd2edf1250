//! The `orgmesh` command line. It uses only the library's public API.

use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use orgmesh::io::depth::{auto_scale, write_npy_rgb, write_png16, write_text, DepthOptions};
use orgmesh::io::import::{ImportOptions, Imported, InputFormat};
use orgmesh::io::pointcloud::BinOptions;
use orgmesh::io::cyberware::CyberwareOptions;
use orgmesh::io::scan_file::{read_scan_with, MetaPatch};
use orgmesh::io::atomic::write_atomic;
use orgmesh::io::{read_mesh, write_mesh, write_npy, Encoding, Matrix, MeshFormat, WriteOptions};
use orgmesh::scan::resample::{resample, Resample, ResampleMode};
use orgmesh::scan::ClosureSpec;
use orgmesh::{reconstruct, scan_mesh, synth, Axis, CapStyle, NoiseOptions, ScanOptions, MeshKind, Mode, ReconstructOptions, Sampling, Scan, VoidPolicy};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(name = "orgmesh", version, about = "Topology-first watertight solids from cylindrical range scans")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Reconstruct the built-in demo scan (a lobed vase with a dropout, spikes and colour).
    Demo {
        /// Output mesh (.stl, .obj, .ply or .off).
        #[arg(short, long, default_value = "orgmesh-demo.ply")]
        output: PathBuf,
        /// Also write the report JSON here.
        #[arg(long)]
        report: Option<PathBuf>,
    },
    /// Reconstruct a scan (NPY or text matrix, Cyberware file, point cloud or depth image)
    /// into a watertight solid.
    Reconstruct(Box<ReconstructArgs>),
    /// Virtually scan a mesh (STL, OBJ, PLY, OFF) about an axis into a range matrix: writes
    /// SCAN.npy, its metadata sidecar SCAN.json (read back by `reconstruct`) and the axis frame
    /// SCAN.frame.json (reconstructions are in that frame; world = origin + x·e1 + y·e2 + z·e3).
    Scan(Box<ScanArgs>),
    /// Convert a scanner file (Cyberware, PLY/XYZ/PTS/PCD point cloud, PNG/TIFF depth image,
    /// or a matrix) into a scan matrix SCAN.{npy,txt,png} with its SCAN.json sidecar (and
    /// SCAN.rgb.npy when there is colour, SCAN.counts.npy for point clouds).
    Import(Box<ImportArgs>),
    /// Topology watermarks.
    #[command(subcommand)]
    Watermark(WatermarkCommand),
    /// Check a mesh file (STL, OBJ, PLY, OFF) as a solid. Exit code 0: valid solid,
    /// 3: not a valid solid, 2: the file cannot be read.
    Check {
        /// Mesh file.
        file: PathBuf,
        /// Print the full report as JSON.
        #[arg(long)]
        json: bool,
        /// Faces thinner than this fraction of the bounding-box diagonal count as zero-area
        /// (default: 4 f64 ulps, about 8.9e-16; try 1e-6 for coordinates rounded to six
        /// decimals).
        #[arg(long, value_name = "FRACTION")]
        zero_area_tolerance: Option<f64>,
    },
}

#[derive(Subcommand)]
enum WatermarkCommand {
    /// Read the watermark of a polygon file (OBJ, PLY, OFF) written with --watermark; prints
    /// the payload as hex.
    Read {
        /// Mesh file.
        file: PathBuf,
    },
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
#[derive(Clone, Copy, ValueEnum)]
enum CapArg {
    Polygon,
    Fan,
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
    /// Point clouds: turntable axis as PX,PY,PZ,DX,DY,DZ (default 0,0,0,0,0,1: z through the origin).
    #[arg(long, value_delimiter = ',', num_args = 6, allow_negative_numbers = true)]
    axis: Option<Vec<f64>>,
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
    fn options(&self) -> CliResult<ImportOptions> {
        let mut bin = BinOptions::default();
        if let Some(a) = &self.axis {
            bin.axis = Axis { point: [a[0], a[1], a[2]], direction: [a[3], a[4], a[5]] };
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
        })
    }
}

#[derive(clap::Args)]
struct ImportArgs {
    /// Input file.
    input: PathBuf,
    #[command(flatten)]
    input_args: InputArgs,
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
    /// (PLY, XYZ/PTS, PCD) or 16-bit PNG/TIFF depth image.
    scan: PathBuf,
    #[command(flatten)]
    input_args: InputArgs,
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
    /// Object on the turntable, or sensor on the axis (scene).
    #[arg(long, value_enum, default_value = "object")]
    mode: ModeArg,
    /// Scene-mode cut-off cylinder radius (default 1.25 × the largest radius).
    #[arg(long, allow_negative_numbers = true)]
    cutoff: Option<f64>,
    /// Sensor range: larger radii are voids.
    #[arg(long, allow_negative_numbers = true)]
    max_range: Option<f64>,
    /// Face kind of the surface sheet.
    #[arg(long = "mesh", value_enum, default_value = "quad")]
    mesh: MeshArg,
    /// Void policy: interpolate, constant:RADIUS or error.
    #[arg(long, default_value = "interpolate")]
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
    #[arg(long, value_name = "CURVATURE")]
    hex_below: Option<f64>,
    /// With --mesh mixed: save the region map used, so the listing can be rebuilt.
    #[arg(long, value_name = "FILE.npy")]
    save_regions: Option<PathBuf>,
    /// Embed this hex string (up to 64 digits) as a topology watermark: with --mesh hex each
    /// hexagon slot becomes a hexagon (0) or three rhombi (1); no vertex moves.
    #[arg(long, value_name = "HEX")]
    watermark: Option<String>,
    /// Resample first, keeping every K-th angle step and M-th row ("K,M", e.g. "10,10").
    #[arg(long, value_name = "K,M")]
    resample: Option<String>,
    /// How resampling gets values: average (k×m block means, default) or pick.
    #[arg(long, default_value = "average")]
    resample_mode: String,
    /// Write ASCII instead of binary (STL, PLY).
    #[arg(long)]
    ascii: bool,
    /// Output mesh (.stl, .obj, .ply or .off).
    #[arg(short, long)]
    output: PathBuf,
    /// Write the report JSON here.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Also write the volume elements (wedges or hexahedra) as a .vtu file.
    #[arg(long)]
    elements: Option<PathBuf>,
}

#[derive(clap::Args)]
struct ScanArgs {
    /// Mesh to scan (.stl, .obj, .ply, .off); meant to be closed.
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
}

type CliResult<T> = Result<T, String>;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Demo { output, report } => run_demo(&output, report.as_deref()),
        Command::Reconstruct(args) => run_reconstruct(&args),
        Command::Scan(args) => run_scan(&args),
        Command::Import(args) => run_import(&args),
        Command::Check { file, json, zero_area_tolerance } => return run_check(&file, json, zero_area_tolerance),
        Command::Watermark(WatermarkCommand::Read { file }) => run_watermark_read(&file),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

fn progress(stages: u64) -> ProgressBar {
    let pb = ProgressBar::with_draw_target(Some(stages), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}") {
        pb.set_style(style);
    }
    pb
}

fn output_format(path: &Path) -> CliResult<MeshFormat> {
    MeshFormat::from_extension(path)
        .ok_or_else(|| format!("{}: unknown output format (use .stl, .obj, .ply or .off)", path.display()))
}

struct Job<'a> {
    scan: Scan,
    opts: ReconstructOptions,
    output: &'a Path,
    encoding: Encoding,
    report: Option<&'a Path>,
    elements: Option<&'a Path>,
    save_regions: Option<&'a Path>,
    source: String,
}

fn run_demo(output: &Path, report: Option<&Path>) -> CliResult<()> {
    output_format(output)?;
    let opts = ReconstructOptions::default();
    run_job(Job { scan: synth::demo_scan(), opts, output, encoding: Encoding::Binary, report, elements: None, save_regions: None, source: "built-in demo scan".into() })
}

fn run_reconstruct(a: &ReconstructArgs) -> CliResult<()> {
    output_format(&a.output)?;
    if let Some(e) = &a.elements {
        if e.extension().and_then(|x| x.to_str()).map(|x| x.eq_ignore_ascii_case("vtu")) != Some(true) {
            return Err(format!("{}: element meshes are written as .vtu", e.display()));
        }
    }
    let voids: VoidPolicy = a.voids.parse().map_err(|e| format!("--voids: {e}"))?;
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
    let (mut scan, imported) = read_scan_with(&a.scan, a.meta.as_deref(), &overrides, &a.input_args.options()?).map_err(|e| e.to_string())?;
    if let Some(imp) = &imported {
        eprintln!("{}", import_note(&a.scan, imp));
    }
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
    let opts = ReconstructOptions {
        mode: match a.mode {
            ModeArg::Object => Mode::Object,
            ModeArg::Scene => Mode::Scene,
        },
        kind: match a.mesh {
            MeshArg::Quad => MeshKind::Quad,
            MeshArg::Tri => MeshKind::Tri,
            MeshArg::TriAlt => MeshKind::TriAlt,
            MeshArg::Hex => MeshKind::Hex,
            MeshArg::Trapezoid => MeshKind::Trapezoid,
            MeshArg::Rhombus => MeshKind::Rhombus,
            MeshArg::Mixed => MeshKind::Mixed,
        },
        voids,
        cap,
        watermark: a.watermark.as_deref().map(orgmesh::watermark::parse_hex).transpose().map_err(|e| format!("--watermark: {e}"))?,
        regions: match (&a.regions, a.hex_below) {
            (Some(_), Some(_)) => return Err("give either --regions or --hex-below, not both".into()),
            (Some(path), None) => {
                let m = orgmesh::io::read_npy(path).map_err(|e| e.to_string())?;
                Some(orgmesh::Regions::Map(m.data.iter().map(|&x| u8::from(x >= 0.5)).collect()))
            }
            (None, Some(t)) => Some(orgmesh::Regions::HexBelowCurvature(t)),
            (None, None) => None,
        },
        ..Default::default()
    };
    let encoding = if a.ascii { Encoding::Ascii } else { Encoding::Binary };
    run_job(Job {
        scan,
        opts,
        output: &a.output,
        encoding,
        report: a.report.as_deref(),
        elements: a.elements.as_deref(),
        save_regions: a.save_regions.as_deref(),
        source: a.scan.display().to_string(),
    })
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

fn run_import(a: &ImportArgs) -> CliResult<()> {
    let out = &a.output;
    let ext = out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).unwrap_or_default();
    if !matches!(ext.as_str(), "npy" | "txt" | "png") {
        return Err(format!("{}: unknown scan output format (use .npy, .txt or .png)", out.display()));
    }
    let overrides = MetaPatch { theta_step_deg: a.theta_step, z_step: a.z_step, ..MetaPatch::default() };
    let (scan, imported) = read_scan_with(&a.input, a.meta.as_deref(), &overrides, &a.input_args.options()?).map_err(|e| e.to_string())?;
    let placement = scan.placement().map_err(|e| format!("{}: {e}", a.input.display()))?;
    // Voids are written as NaN whatever the reader stored.
    let data = scan.radii().iter().zip(scan.status()).map(|(&r, s)| if *s == orgmesh::SampleStatus::Void { f64::NAN } else { r }).collect();
    let m = Matrix { rows: scan.rows(), cols: scan.cols(), data };
    let meta = &scan.meta;
    let mut side = MetaPatch {
        theta_step_deg: Some(placement.theta_step_deg),
        theta0_deg: Some(meta.theta0_deg),
        z_step: Some(meta.z_step),
        z0: Some(meta.z0),
        units: Some(meta.units.clone()),
        ..MetaPatch::default()
    };
    let sidecar = out.with_extension("json");
    let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("scan").to_string();
    match ext.as_str() {
        "npy" => write_npy(out, &m).map_err(|e| e.to_string())?,
        "txt" => write_text(out, &m).map_err(|e| e.to_string())?,
        _ => {
            let d = auto_scale(&m).map_err(|e| format!("{}: {e}", out.display()))?;
            write_png16(out, &m, &d).map_err(|e| e.to_string())?;
            side.depth_scale = Some(d.scale);
            side.depth_offset = Some(d.offset);
        }
    }
    if let Some(rgb) = scan.rgb() {
        let name = format!("{stem}.rgb.npy");
        write_npy_rgb(&out.with_file_name(&name), m.rows, m.cols, rgb).map_err(|e| e.to_string())?;
        side.rgb = Some(PathBuf::from(name));
    }
    if let Some(counts) = imported.as_ref().and_then(|i| i.counts.as_ref()) {
        let c = Matrix { rows: m.rows, cols: m.cols, data: counts.iter().map(|&c| c as f64).collect() };
        write_npy(&out.with_file_name(format!("{stem}.counts.npy")), &c).map_err(|e| e.to_string())?;
    }
    let mut v = serde_json::to_value(&side).map_err(|e| e.to_string())?;
    if let Some(o) = v.as_object_mut() {
        o.retain(|_, x| !x.is_null());
    }
    let text = serde_json::to_string_pretty(&v).map_err(|e| e.to_string())? + "\n";
    write_atomic::<std::io::Error, _>(&sidecar, |w| w.write_all(text.as_bytes())).map_err(|e| format!("{}: {e}", sidecar.display()))?;
    if let Some(imp) = &imported {
        eprintln!("{}", import_note(&a.input, imp));
    }
    println!("{} → {} ({}×{}, {} void) + {}", a.input.display(), out.display(), m.rows, m.cols, m.data.iter().filter(|v| v.is_nan()).count(), sidecar.display());
    Ok(())
}

fn run_job(job: Job<'_>) -> CliResult<()> {
    let t0 = Instant::now();
    let format = output_format(job.output)?;
    let pb = progress(3);
    pb.set_message("assembling the solid");
    let rec = reconstruct(&job.scan, &job.opts).map_err(|e| format!("{}: {e}", job.source))?;
    pb.inc(1);
    if rec.beyond_cutoff > 0 {
        pb.suspend(|| {
            eprintln!(
                "warning: {} samples lie at or beyond the cut-off radius {} and were treated as voids",
                rec.beyond_cutoff,
                rec.cutoff.unwrap_or_default()
            )
        });
    }
    pb.set_message("writing the mesh");
    let wopts = WriteOptions { encoding: job.encoding };
    if format == MeshFormat::Stl {
        write_mesh(job.output, &rec.mesh.triangulated(), format, &wopts).map_err(|e| e.to_string())?;
    } else {
        write_mesh(job.output, &rec.mesh.compacted(), format, &wopts).map_err(|e| e.to_string())?;
    }
    pb.inc(1);
    if let Some(path) = job.elements {
        pb.set_message("writing the elements");
        let el = rec.elements();
        write_atomic::<std::io::Error, _>(path, |w| orgmesh::io::vtu::write_vtu(w, &el)).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if let Some(path) = job.save_regions {
        let map = rec.regions.as_ref().ok_or("--save-regions needs --mesh mixed")?;
        let (rows, cols) = (rec.placement.grid.rows(), rec.placement.grid.cols());
        write_npy(path, &Matrix { rows, cols, data: map.iter().map(|&x| x as f64).collect() }).map_err(|e| e.to_string())?;
    }
    pb.inc(1);
    pb.finish_and_clear();
    let mut summary = serde_json::to_value(rec.summary()).map_err(|e| e.to_string())?;
    summary["seconds"] = serde_json::json!(t0.elapsed().as_secs_f64());
    summary["input"] = serde_json::json!(job.source);
    summary["output"] = serde_json::json!(job.output.display().to_string());
    summary["units"] = serde_json::json!(rec.scan.meta.units);
    if let Some(path) = job.report {
        let text = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
        write_atomic::<std::io::Error, _>(path, |w| w.write_all(text.as_bytes())).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    let s = rec.summary();
    println!(
        "{}: {}×{} {} {} scan → {} ({} vertices, {} faces, volume {:.6} {}³, {:?}, {} voids filled) in {:.3} s",
        job.source,
        s.rows,
        s.cols,
        s.closure,
        s.mode,
        job.output.display(),
        s.vertices,
        s.faces,
        s.volume,
        rec.scan.meta.units,
        s.condition,
        s.voids_filled,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

fn numbers(flag: &str, text: &str, counts: &[usize]) -> CliResult<Vec<f64>> {
    let v: Vec<f64> = text
        .split(',')
        .map(|x| x.trim().parse::<f64>().map_err(|_| format!("{flag}: '{x}' is not a number")))
        .collect::<Result<_, _>>()?;
    if !counts.contains(&v.len()) || v.iter().any(|x| !x.is_finite()) {
        return Err(format!("{flag}: expected {} finite comma-separated numbers, got '{text}'", counts.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(" or ")));
    }
    Ok(v)
}

fn run_scan(a: &ScanArgs) -> CliResult<()> {
    let t0 = Instant::now();
    if a.output.extension().and_then(|x| x.to_str()).map(|x| x.eq_ignore_ascii_case("npy")) != Some(true) {
        return Err(format!("{}: scans are written as .npy", a.output.display()));
    }
    let mut mesh = read_mesh(&a.mesh).map_err(|e| e.to_string())?;
    if !(a.scale.is_finite() && a.scale > 0.0) {
        return Err(format!("--scale must be a positive finite number, got {}", a.scale));
    }
    if a.scale != 1.0 {
        for p in &mut mesh.positions {
            *p = p.map(|x| x * a.scale);
        }
    }
    let axis = match a.axis.as_deref().map(|t| numbers("--axis", t, &[3, 6])).transpose()? {
        None => Axis::through_centroid(&mesh, [0.0, 0.0, 1.0]),
        Some(v) if v.len() == 3 => Axis::through_centroid(&mesh, [v[0], v[1], v[2]]),
        Some(v) => Axis { point: [v[0], v[1], v[2]], direction: [v[3], v[4], v[5]] },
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
    let m = &v.scan.meta;
    let sidecar = serde_json::json!({
        "theta_step_deg": m.theta_step_deg, "theta0_deg": m.theta0_deg, "z_step": m.z_step, "z0": m.z0,
        "closure": "full", "units": m.units,
    });
    let frame = serde_json::json!({
        "mesh": a.mesh.display().to_string(), "scale": a.scale, "axis_point": axis.point, "axis_direction": axis.direction,
        "origin": v.frame.origin, "e1": v.frame.basis[0], "e2": v.frame.basis[1], "e3": v.frame.basis[2],
        "mode": opts.mode.name(), "noise": { "sigma": a.noise, "spike_prob": a.spikes, "spike_scale": a.spike_scale,
        "dropout_prob": a.dropouts, "blur_rows": a.blur, "seed": a.seed }, "stats": v.stats,
    });
    let matrix = Matrix { rows: v.scan.rows(), cols: v.scan.cols(), data: v.scan.radii().to_vec() };
    write_npy(&a.output, &matrix).map_err(|e| e.to_string())?;
    for (path, value) in [(a.output.with_extension("json"), sidecar), (a.output.with_extension("frame.json"), frame)] {
        let text = serde_json::to_string_pretty(&value).map_err(|e| e.to_string())?;
        write_atomic::<std::io::Error, _>(&path, |w| w.write_all(text.as_bytes())).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    println!(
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
    Ok(())
}

fn run_watermark_read(file: &Path) -> CliResult<()> {
    let mesh = read_mesh(file).map_err(|e| e.to_string())?;
    let found = orgmesh::watermark::read(&mesh).map_err(|e| format!("{}: {e}", file.display()))?;
    println!("{}", orgmesh::watermark::to_hex(&found.payload));
    eprintln!(
        "{}: {} hexagon slots, {} of {} valid frames carry this payload",
        file.display(),
        found.slots,
        found.frames,
        found.valid_frames
    );
    Ok(())
}

fn run_check(file: &Path, json: bool, zero_area_tolerance: Option<f64>) -> ExitCode {
    let mut opts = orgmesh::AnalyzeOptions::default();
    if let Some(t) = zero_area_tolerance {
        if !(t.is_finite() && t >= 0.0) {
            eprintln!("error: --zero-area-tolerance {t}: expected a finite fraction ≥ 0 of the bounding-box diagonal");
            return ExitCode::from(2);
        }
        opts.zero_area_tolerance = t;
    }
    let mesh = match read_mesh(file) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: {e}");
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
