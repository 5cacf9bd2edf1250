//! `orgmesh render`: a shaded picture of any model or scan, and the model loader that
//! `render` and `compare` share.

use crate::{choose_mode, scan_unreadable, unreadable, CliResult, LimitArgs, MeshArg, ModeArg};
use clap::ValueEnum;
use orgmesh::io::atomic::write_atomic;
use orgmesh::io::import::ImportOptions;
use orgmesh::io::outputs::OutputSet;
use orgmesh::io::scan_file::{read_scan_with, sidecar_of, MetaPatch};
use orgmesh::io::{read_mesh_with, MeshFormat};
use orgmesh::render::picture::StatusColors;
use orgmesh::render::{contact_sheet, model_bounds, render, render_with_colors, Image, Projection, RenderError, RenderOptions, SheetOptions, View};
use orgmesh::{reconstruct, MeshKind, PolyMesh, ReconstructOptions, Reconstruction, Scan};
use std::path::{Path, PathBuf};

/// Most views in one contact sheet.
pub const MAX_VIEWS: usize = 12;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ProjectionArg {
    Perspective,
    Orthographic,
}

/// The options every picture of a model shares (`render`, `compare -o`).
#[derive(clap::Args, Clone, Debug)]
pub struct ViewArgs {
    /// Views: front, back, left, right, top, bottom or AZ,EL degrees (azimuth about +z from +x,
    /// the scan's θ; elevation above the xy plane); several, comma-separated, make a contact
    /// sheet (front,left,back or front,30,20).
    #[arg(long, default_value = "front", allow_hyphen_values = true)]
    pub view: String,
    /// Size of each view in pixels, WxH.
    #[arg(long, default_value = "512x512")]
    pub size: String,
    /// Projection.
    #[arg(long, value_enum, default_value = "perspective")]
    pub projection: ProjectionArg,
    /// Perspective angle of view in degrees (sets how far away the eye is).
    #[arg(long, default_value_t = 30.0)]
    pub fov: f64,
    /// Magnify about the model's centre (2 shows the middle half).
    #[arg(long, default_value_t = 1.0)]
    pub zoom: f64,
    /// Samples per pixel along each axis (1–4; 2 smooths edges).
    #[arg(long, default_value_t = 2)]
    pub supersample: u32,
}

impl ViewArgs {
    /// The views and the render options they give.
    pub fn options(&self) -> CliResult<(Vec<View>, RenderOptions)> {
        let views = View::parse_list(&self.view).map_err(|e| format!("--view: {e}"))?;
        if views.len() > MAX_VIEWS {
            return Err(format!("--view: {} views given, at most {MAX_VIEWS} fit one contact sheet", views.len()).into());
        }
        let mut o = RenderOptions::default();
        let (w, h) = o.limits.parse_size(&self.size).map_err(|e| format!("--size: {e}"))?;
        o.limits.check(u64::from(w) * views.len() as u64, u64::from(h), &format!("{} views of {w}x{h}", views.len())).map_err(|e| format!("--size: {e}"))?;
        o.width = w;
        o.height = h;
        o.projection = match self.projection {
            ProjectionArg::Perspective => Projection::Perspective { fov_deg: self.fov },
            ProjectionArg::Orthographic => Projection::Orthographic,
        };
        o.zoom = self.zoom;
        o.supersample = self.supersample;
        Ok((views, o))
    }
}

#[derive(clap::Args)]
pub struct RenderArgs {
    /// Models (.stl, .obj, .ply, .off, .3mf) or scans (anything `reconstruct` reads; each is
    /// reconstructed with the default options, or --mesh and --mode). Several are drawn side by
    /// side, labelled by file name and framed at one scale (e.g. before and after an edit).
    #[arg(required = true, num_args = 1..)]
    inputs: Vec<PathBuf>,
    /// Output picture (.png).
    #[arg(short, long)]
    output: PathBuf,
    #[command(flatten)]
    view: ViewArgs,
    /// Draw the polygon edges (quads, hexagons as hexagons), not their triangles.
    #[arg(long)]
    wireframe: bool,
    /// Use per-vertex colours (a scan's RGB, a coloured PLY/OBJ/OFF) when there are any.
    #[arg(long)]
    color: bool,
    /// Scans: colour void-filled samples orange and operator-replaced ones magenta (the
    /// status mask).
    #[arg(long)]
    status: bool,
    /// Scans: face kind of the reconstruction rendered.
    #[arg(long = "mesh", value_enum, default_value = "quad")]
    mesh: MeshArg,
    /// Scans: object or scene mode (default: as the scan's metadata records, else object).
    #[arg(long, value_enum)]
    mode: Option<ModeArg>,
    #[command(flatten)]
    limits: LimitArgs,
}

/// A model as read: a mesh file, or a scan and its reconstruction.
pub enum Model {
    /// A mesh file's polygons.
    Mesh(PolyMesh),
    /// A scan as read and its reconstruction.
    Scan(Box<(Scan, Reconstruction)>),
}

impl Model {
    /// The polygons to draw or measure.
    pub fn mesh(&self) -> &PolyMesh {
        match self {
            Model::Mesh(m) => m,
            Model::Scan(s) => &s.1.mesh,
        }
    }
}

/// Whether `path` is a mesh file (by content, then extension): STL, OBJ, OFF and 3MF always;
/// PLY only when its header declares faces (a PLY without faces is a point cloud, a scan).
pub fn is_mesh_file(path: &Path) -> bool {
    let mut head = vec![0u8; 4096];
    let n = std::fs::File::open(path).and_then(|mut f| std::io::Read::read(&mut f, &mut head)).unwrap_or(0);
    head.truncate(n);
    let size = std::fs::metadata(path).ok().map(|m| m.len());
    let format = MeshFormat::sniff_prefix(&head, size).or_else(|| MeshFormat::from_extension(path));
    match format {
        Some(MeshFormat::Ply) => {
            let text = String::from_utf8_lossy(&head);
            text.lines().take_while(|l| l.trim() != "end_header").any(|l| {
                let t: Vec<&str> = l.split_whitespace().collect();
                t.len() == 3 && t[0] == "element" && t[1] == "face" && t[2].parse::<u64>().is_ok_and(|c| c > 0)
            })
        }
        Some(_) => true,
        None => false,
    }
}

/// Reads a scan as is (voids kept, status mask from its sidecar).
pub fn read_scan(path: &Path, limits: &LimitArgs) -> CliResult<Scan> {
    let opts = ImportOptions { limits: limits.limits(), ..ImportOptions::default() };
    read_scan_with(path, None, &MetaPatch::default(), &opts).map(|(s, _)| s).map_err(scan_unreadable)
}

/// Reads a model: a mesh file as its polygons, a scan reconstructed (default options but
/// `kind` and the mode).
pub fn load(path: &Path, limits: &LimitArgs, kind: MeshKind, mode: Option<ModeArg>, warnings: &mut Vec<String>) -> CliResult<Model> {
    if is_mesh_file(path) {
        return read_mesh_with(path, &limits.limits()).map(Model::Mesh).map_err(unreadable);
    }
    let scan = read_scan(path, limits)?;
    let mode = choose_mode(mode, scan.meta.mode, sidecar_of(path).as_deref(), warnings);
    let rec = reconstruct(&scan, &ReconstructOptions { mode, kind, ..ReconstructOptions::default() }).map_err(|e| format!("{}: {e}", path.display()))?;
    warnings.extend(rec.warnings.iter().map(|w| format!("{}: {w}", path.display())));
    Ok(Model::Scan(Box::new((scan, rec))))
}

/// Per-vertex colours of a reconstruction's status mask: vertex `k` below `rows·cols` is
/// sample `k` (every kind but trapezoid, whose faces drop their centre samples).
pub fn status_colors(rec: &Reconstruction, marks: &StatusColors) -> CliResult<Vec<[u8; 3]>> {
    if rec.topology.kind() == MeshKind::Trapezoid {
        return Err("--status: trapezoid meshes drop their centre samples, so their vertices are not the samples; use another --mesh".into());
    }
    let st = rec.scan.status();
    Ok((0..rec.mesh.positions.len()).map(|k| st.get(k).map_or(marks.valid, |&s| marks.of(s))).collect())
}

/// The panels of `views` of `mesh` (coloured by `colors` when given), each labelled
/// `prefix` and the view's name (the name alone without a prefix).
pub fn view_panels(mesh: &PolyMesh, colors: Option<&[[u8; 3]]>, views: &[View], opts: &RenderOptions, prefix: &str) -> Result<Vec<(String, Image)>, RenderError> {
    let mut panels = Vec::with_capacity(views.len());
    for v in views {
        let r = match colors {
            Some(c) => render_with_colors(mesh, c, v, opts)?,
            None => render(mesh, v, opts)?,
        };
        let label = match (prefix.is_empty(), views.len()) {
            (true, _) => v.label(),
            (false, 1) => prefix.to_string(),
            (false, _) => format!("{prefix} {}", v.label()),
        };
        panels.push((label, r.image));
    }
    Ok(panels)
}

/// One picture of panels: a single one as it is, several as a labelled contact sheet.
pub fn sheet(mut panels: Vec<(String, Image)>) -> Image {
    if panels.len() == 1 {
        return panels.remove(0).1;
    }
    contact_sheet(&panels, &SheetOptions::default())
}

/// [`view_panels`] of one model as one picture.
pub fn render_views(mesh: &PolyMesh, colors: Option<&[[u8; 3]]>, views: &[View], opts: &RenderOptions) -> Result<Image, RenderError> {
    Ok(sheet(view_panels(mesh, colors, views, opts, "")?))
}

/// Writes a PNG atomically.
pub fn write_png(path: &Path, img: &Image) -> CliResult<()> {
    write_atomic(path, |w| img.write_png(w).map_err(|e| std::io::Error::other(e.to_string()))).map_err(|e: std::io::Error| format!("{}: {e}", path.display()).into())
}

/// Refuses an output that is not a .png before any work.
pub fn check_png(path: &Path, flag: &str) -> CliResult<()> {
    if !path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("png")) {
        return Err(format!("{flag} {}: pictures are written as PNG; name the file NAME.png", path.display()).into());
    }
    Ok(())
}

pub fn run(a: &RenderArgs) -> CliResult<()> {
    let t0 = std::time::Instant::now();
    check_png(&a.output, "-o")?;
    let mut files = OutputSet::new();
    for p in &a.inputs {
        files.input("the input", p);
    }
    files.output("-o", &a.output);
    files.check().map_err(|e| e.to_string())?;
    let (views, mut opts) = a.view.options()?;
    let panels_n = views.len() * a.inputs.len();
    if panels_n > MAX_VIEWS {
        return Err(format!("{} models × {} views make {panels_n} panels; at most {MAX_VIEWS} fit one contact sheet", a.inputs.len(), views.len()).into());
    }
    opts.limits.check(u64::from(opts.width) * panels_n as u64, u64::from(opts.height), &format!("{panels_n} panels of {}x{}", opts.width, opts.height)).map_err(|e| format!("--size: {e}"))?;
    opts.wireframe = a.wireframe;
    let mut warnings = Vec::new();
    let mut models = Vec::with_capacity(a.inputs.len());
    for p in &a.inputs {
        models.push(load(p, &a.limits, a.mesh.kind(), a.mode, &mut warnings)?);
    }
    if models.len() > 1 {
        opts.frame = models.iter().filter_map(|m| model_bounds(m.mesh())).reduce(|x, y| x.union(&y));
    }
    let mut panels = Vec::new();
    let (mut nv, mut nf) = (0, 0);
    for (p, model) in a.inputs.iter().zip(&models) {
        let colors = match (model, a.status) {
            (Model::Scan(s), true) => Some(status_colors(&s.1, &StatusColors::default())?),
            (Model::Mesh(_), true) => return Err(format!("--status: {} is a mesh file; the status mask belongs to scans (render the scan itself)", p.display()).into()),
            _ => None,
        };
        let mut o = opts;
        if a.color {
            if model.mesh().colors.is_some() && colors.is_none() {
                o.vertex_colors = true;
            } else if colors.is_none() {
                warnings.push(format!("--color: {} has no per-vertex colours; drawn in the surface colour", p.display()));
            } else {
                warnings.push("--color: --status colours win".into());
            }
        }
        let prefix = if a.inputs.len() > 1 { p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default() } else { String::new() };
        panels.extend(view_panels(model.mesh(), colors.as_deref(), &views, &o, &prefix).map_err(|e| format!("{}: {e}", p.display()))?);
        nv += model.mesh().positions.len();
        nf += model.mesh().faces.len();
    }
    let img = sheet(panels);
    write_png(&a.output, &img)?;
    for w in &warnings {
        crate::cli::console::warn(w);
    }
    let names: Vec<String> = a.inputs.iter().map(|p| p.display().to_string()).collect();
    let line = format!("rendered {} ({nv} vertices, {nf} faces) to {} ({}x{}, {panels_n} panel{}) in {:.2} s", names.join(", "), a.output.display(), img.width, img.height, if panels_n == 1 { "" } else { "s" }, t0.elapsed().as_secs_f64());
    let v = serde_json::json!({ "inputs": names, "output": a.output.display().to_string(), "vertices": nv, "faces": nf, "width": img.width, "height": img.height, "panels": panels_n, "seconds": t0.elapsed().as_secs_f64() });
    crate::cli::console::done(&line, &v);
    Ok(())
}
