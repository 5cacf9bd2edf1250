//! Seeing the result: shaded renders with polygon wireframes, range pictures and deviation
//! maps, all on the CPU and written as PNG.
//!
//! Owns the camera ([`camera`]: named and `AZ,EL` views, a framing that fits the bounding
//! box), the z-buffer rasteriser ([`raster`]; why it is not a crate is said there), the range
//! picture and colour maps ([`picture`]), model comparison ([`compare`]: exact per-sample
//! radial differences on one grid, closest-point distances through parry3d's BVH otherwise)
//! and [`Image`], the RGB picture they all produce. A render shades the triangles of
//! [`PolyMesh::triangulated`] (hexagons fan around their centres as the STL does) with a head
//! light, and draws the wireframe from the polygons themselves, so a hexagon shows six edges,
//! not its fan.

pub mod camera;
pub mod compare;
pub mod font;
pub mod picture;
pub mod raster;

pub use camera::{Bounds, Camera, Projection, View};

use crate::mesh::{FaceTag, PolyMesh};
use camera::{cross, normalize};
use rayon::prelude::*;
use std::io::Write;

/// Errors of rendering and of the pictures, all caused by what the user asked for except
/// [`RenderError::Encode`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    /// A view that is neither a name nor `AZ,EL` degrees.
    #[error("unknown view {text:?}: use front, back, left, right, top, bottom or AZ,EL in degrees (elevation in -90..=90), several separated by commas")]
    BadView {
        /// The text given.
        text: String,
    },
    /// A picture size that is not `WxH` with both sides at least 1 and within the caps.
    #[error("picture size {text:?} is not usable: give WxH with 1 ≤ W, H ≤ {max_side} and W·H ≤ {max_pixels} pixels")]
    BadSize {
        /// The size as given (or `WxH` computed).
        text: String,
        /// Largest side.
        max_side: u32,
        /// Largest pixel count.
        max_pixels: u64,
    },
    /// A numeric option outside its range.
    #[error("{name} must be {expected}, got {value}")]
    BadOption {
        /// The option.
        name: &'static str,
        /// Value given.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// A colour map name that is not known.
    #[error("unknown colour map {text:?}: use gray, viridis or diverging")]
    BadColormap {
        /// The text given.
        text: String,
    },
    /// Nothing to draw.
    #[error("the model has no faces with finite vertices to draw")]
    Empty,
    /// Per-vertex colours of another length than the vertices.
    #[error("{colors} colours were given for {vertices} vertices")]
    ColorCount {
        /// Colours given.
        colors: usize,
        /// Vertices of the mesh.
        vertices: usize,
    },
    /// The PNG encoder failed (an internal error or a failing stream).
    #[error("writing the PNG failed: {message}")]
    Encode {
        /// The encoder's message.
        message: String,
    },
}

/// The largest pictures made: every buffer is allocated before any work, so a size that does
/// not fit memory is refused up front instead of aborting the process.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageLimits {
    /// Longest side in pixels. Default 16384 (PNG viewers and browsers handle it).
    pub max_side: u32,
    /// Most pixels of one picture, supersampling included. Default 2^26 (67 M: 4096 × 4096
    /// at 2 × 2 supersampling; the visibility buffer is 8 bytes a pixel, 512 MiB there).
    pub max_pixels: u64,
}

impl Default for ImageLimits {
    fn default() -> Self {
        ImageLimits { max_side: 16384, max_pixels: 1 << 26 }
    }
}

impl ImageLimits {
    /// Checks a `w × h` picture, naming `text` (the size as the user wrote it) on refusal.
    pub fn check(&self, w: u64, h: u64, text: &str) -> Result<(), RenderError> {
        if w == 0 || h == 0 || w > u64::from(self.max_side) || h > u64::from(self.max_side) || w.saturating_mul(h) > self.max_pixels {
            return Err(RenderError::BadSize { text: text.to_string(), max_side: self.max_side, max_pixels: self.max_pixels });
        }
        Ok(())
    }
    /// Parses `WxH` (also `W×H`, `W,H`) and checks it.
    pub fn parse_size(&self, text: &str) -> Result<(u32, u32), RenderError> {
        let bad = || RenderError::BadSize { text: text.to_string(), max_side: self.max_side, max_pixels: self.max_pixels };
        let t = text.trim().to_ascii_lowercase().replace(['×', ','], "x");
        let (a, b) = t.split_once('x').ok_or_else(bad)?;
        let (w, h): (u64, u64) = (a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?);
        self.check(w, h, text)?;
        Ok((w as u32, h as u32))
    }
}

/// An 8-bit RGB picture, row 0 at the top.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major pixels.
    pub pixels: Vec<[u8; 3]>,
}

impl Image {
    /// A picture filled with `color`.
    pub fn new(width: u32, height: u32, color: [u8; 3]) -> Image {
        Image { width, height, pixels: vec![color; width as usize * height as usize] }
    }
    /// Pixel `(x, y)`.
    pub fn get(&self, x: u32, y: u32) -> [u8; 3] {
        self.pixels[y as usize * self.width as usize + x as usize]
    }
    /// Sets pixel `(x, y)` when it lies inside the picture.
    pub fn put(&mut self, x: i64, y: i64, color: [u8; 3]) {
        if x >= 0 && y >= 0 && x < i64::from(self.width) && y < i64::from(self.height) {
            self.pixels[y as usize * self.width as usize + x as usize] = color;
        }
    }
    /// Fills the rectangle `[x, x+w) × [y, y+h)` (clipped).
    pub fn fill_rect(&mut self, x: i64, y: i64, w: u32, h: u32, color: [u8; 3]) {
        for yy in y..y + i64::from(h) {
            for xx in x..x + i64::from(w) {
                self.put(xx, yy, color);
            }
        }
    }
    /// Copies `other` with its top-left corner at `(x, y)` (clipped).
    pub fn blit(&mut self, other: &Image, x: i64, y: i64) {
        for yy in 0..other.height {
            for xx in 0..other.width {
                self.put(x + i64::from(xx), y + i64::from(yy), other.get(xx, yy));
            }
        }
    }
    /// Writes the picture as an 8-bit RGB PNG.
    pub fn write_png(&self, out: &mut dyn Write) -> Result<(), RenderError> {
        let enc_err = |e: png::EncodingError| RenderError::Encode { message: e.to_string() };
        let mut enc = png::Encoder::new(out, self.width, self.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(enc_err)?;
        let bytes: Vec<u8> = self.pixels.iter().flatten().copied().collect();
        w.write_image_data(&bytes).map_err(enc_err)?;
        w.finish().map_err(enc_err)
    }
}

/// Head-light shading: `base · (ambient + diffuse · n·l) + 255 · specular · (n·l)^shininess`,
/// the light at the eye (so `n·l` is also Blinn–Phong's `n·h`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// Light on faces turned away from it. Default 0.15: silhouettes stay readable.
    pub ambient: f64,
    /// Lambert weight. Default 0.8.
    pub diffuse: f64,
    /// Highlight weight. Default 0.2: a soft gloss that shows curvature.
    pub specular: f64,
    /// Highlight exponent. Default 40.
    pub shininess: f64,
}

impl Default for Light {
    fn default() -> Self {
        Light { ambient: 0.15, diffuse: 0.8, specular: 0.2, shininess: 40.0 }
    }
}

/// Options of a render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Picture width. Default 512.
    pub width: u32,
    /// Picture height. Default 512.
    pub height: u32,
    /// Projection. Default perspective with a 30° angle of view (a mild perspective).
    pub projection: Projection,
    /// Free border on each side, a fraction of the picture. Default 0.05.
    pub margin: f64,
    /// Magnification about the box centre after framing (2 shows the middle half). Default 1.
    pub zoom: f64,
    /// Samples per pixel along each axis (box filtered down): 2 smooths silhouettes and
    /// lines at 4× the raster work. Default 2; 1 to 4.
    pub supersample: u32,
    /// Background colour. Default a neutral light grey (236, 236, 236).
    pub background: [u8; 3],
    /// Surface colour when no per-vertex colour is used. Default a light blue-grey
    /// (190, 196, 206), which shows the shading in both its light and dark ends.
    pub surface: [u8; 3],
    /// Use the mesh's per-vertex colours when it has them. Default false.
    pub vertex_colors: bool,
    /// Draw the polygon edges. Default false.
    pub wireframe: bool,
    /// Edge colour. Default near black (30, 30, 36).
    pub edge_color: [u8; 3],
    /// An edge is hidden when it lies farther than this many pixel footprints behind the
    /// visible surface. Default 3: edges on the surface differ from it only by the facets'
    /// slope within a pixel; hidden ones are a model's thickness away.
    pub edge_depth_tolerance_px: f64,
    /// Interpolated normals are used where they are within this cosine of the face normal,
    /// the face normal elsewhere (a crease). Default 0.5 (60°).
    pub crease_cos: f64,
    /// Lighting.
    pub light: Light,
    /// Frame this box instead of the model's own (several models side by side, at one
    /// scale). Default `None`: the model's bounding box.
    pub frame: Option<Bounds>,
    /// Size caps.
    pub limits: ImageLimits,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 512,
            height: 512,
            projection: Projection::Perspective { fov_deg: 30.0 },
            margin: 0.05,
            zoom: 1.0,
            supersample: 2,
            background: [236, 236, 236],
            surface: [190, 196, 206],
            vertex_colors: false,
            wireframe: false,
            edge_color: [30, 30, 36],
            edge_depth_tolerance_px: 3.0,
            crease_cos: 0.5,
            light: Light::default(),
            frame: None,
            limits: ImageLimits::default(),
        }
    }
}

impl RenderOptions {
    fn check(&self) -> Result<(), RenderError> {
        let bad = |name, value: f64, expected| Err(RenderError::BadOption { name, value, expected });
        if !(1..=4).contains(&self.supersample) {
            return bad("supersampling", f64::from(self.supersample), "1, 2, 3 or 4");
        }
        let (w, h) = (u64::from(self.width), u64::from(self.height));
        self.limits.check(w, h, &format!("{}x{}", self.width, self.height))?;
        let s = u64::from(self.supersample);
        self.limits.check(w * s, h * s, &format!("{}x{} at {s}x{s} supersampling", self.width, self.height))?;
        if let Projection::Perspective { fov_deg } = self.projection {
            if !(fov_deg > 0.0 && fov_deg < 170.0) {
                return bad("the angle of view", fov_deg, "in (0, 170) degrees");
            }
        }
        if !(self.zoom.is_finite() && self.zoom > 0.0 && self.zoom <= 1e6) {
            return bad("the zoom", self.zoom, "a number in (0, 1e6]");
        }
        if !(0.0..0.45).contains(&self.margin) {
            return bad("the margin", self.margin, "in [0, 0.45)");
        }
        if !(self.edge_depth_tolerance_px.is_finite() && self.edge_depth_tolerance_px >= 0.0) {
            return bad("the edge depth tolerance", self.edge_depth_tolerance_px, "a finite number ≥ 0 (pixels)");
        }
        Ok(())
    }
}

/// What a render measured.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct RenderStats {
    /// Triangles rasterised.
    pub triangles: usize,
    /// Area the model covers, in output pixels (fractional with supersampling).
    pub covered_pixels: f64,
    /// Distinct polygon edges of the wireframe (0 without one).
    pub edges: usize,
    /// Of those, the edges with at least one visible pixel.
    pub edges_drawn: usize,
}

/// A finished render.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// The picture.
    pub image: Image,
    /// The camera used, in output pixels.
    pub camera: Camera,
    /// Figures.
    pub stats: RenderStats,
}

/// Renders `mesh` from `view`: per-vertex colours when `opts.vertex_colors` and the mesh has
/// them, else the surface colour.
pub fn render(mesh: &PolyMesh, view: &View, opts: &RenderOptions) -> Result<Rendered, RenderError> {
    let colors = if opts.vertex_colors { mesh.colors.as_deref() } else { None };
    render_impl(mesh, colors, view, opts)
}

/// Renders `mesh` with the given per-vertex colours (a status mask, a deviation map).
pub fn render_with_colors(mesh: &PolyMesh, colors: &[[u8; 3]], view: &View, opts: &RenderOptions) -> Result<Rendered, RenderError> {
    if colors.len() != mesh.positions.len() {
        return Err(RenderError::ColorCount { colors: colors.len(), vertices: mesh.positions.len() });
    }
    render_impl(mesh, Some(colors), view, opts)
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The distinct polygon edges of `mesh` as sorted vertex pairs.
pub fn polygon_edges(mesh: &PolyMesh) -> Vec<[u32; 2]> {
    let mut e: Vec<u64> = Vec::with_capacity(mesh.faces.corner_count());
    for f in mesh.faces.iter() {
        for k in 0..f.len() {
            let (a, b) = (f[k], f[(k + 1) % f.len()]);
            if a != b {
                e.push((u64::from(a.min(b)) << 32) | u64::from(a.max(b)));
            }
        }
    }
    e.par_sort_unstable();
    e.dedup();
    e.into_iter().map(|k| [(k >> 32) as u32, k as u32]).collect()
}

/// The bounding box of the vertices faces use (finite ones), `None` when there are none.
pub fn model_bounds(mesh: &PolyMesh) -> Option<Bounds> {
    let mut used = vec![false; mesh.positions.len()];
    for f in mesh.faces.iter() {
        for &v in f {
            if let Some(u) = used.get_mut(v as usize) {
                *u = true;
            }
        }
    }
    let pts: Vec<[f64; 3]> = mesh.positions.iter().zip(&used).filter(|(_, &u)| u).map(|(p, _)| *p).collect();
    Bounds::of(&pts)
}

impl Bounds {
    /// The box holding both.
    pub fn union(&self, other: &Bounds) -> Bounds {
        Bounds { min: [0, 1, 2].map(|k| self.min[k].min(other.min[k])), max: [0, 1, 2].map(|k| self.max[k].max(other.max[k])) }
    }
}

fn render_impl(mesh: &PolyMesh, colors: Option<&[[u8; 3]]>, view: &View, opts: &RenderOptions) -> Result<Rendered, RenderError> {
    opts.check()?;
    let nv = mesh.positions.len();
    if mesh.faces.max_index().is_some_and(|m| m as usize >= nv) {
        return Err(RenderError::Empty);
    }
    let tri = mesh.triangulated();
    let tris: Vec<[u32; 3]> = tri.faces.iter().filter(|f| f.len() == 3).map(|f| [f[0], f[1], f[2]]).collect();
    // Curved faces share smooth normals; planar caps and walls keep their own.
    let smooth: Vec<bool> = tri.faces.iter().zip(tri.tags.iter()).filter(|(f, _)| f.len() == 3).map(|(_, t)| !matches!(t, FaceTag::Cap | FaceTag::Wall)).collect();
    if tris.is_empty() {
        return Err(RenderError::Empty);
    }
    let bounds = match opts.frame {
        Some(b) => b,
        None => model_bounds(mesh).ok_or(RenderError::Empty)?,
    };
    let s = opts.supersample;
    let (w, h) = ((opts.width * s) as usize, (opts.height * s) as usize);
    let cam = Camera::framing(&bounds, view, opts.projection, w as u32, h as u32, opts.margin, opts.zoom);
    let perspective = matches!(cam.projection, Projection::Perspective { .. });
    let screen: Vec<[f64; 3]> = mesh.positions.par_iter().map(|&p| cam.project(p)).collect();
    let vis = raster::visibility(&screen, &tris, w, h, perspective);

    // Area-weighted vertex normals of the curved faces.
    let mut vn = vec![[0.0f64; 3]; nv];
    for (t, &sm) in tris.iter().zip(&smooth) {
        if !sm {
            continue;
        }
        let p = |k: usize| mesh.positions[t[k] as usize];
        let n = cross(sub(p(1), p(0)), sub(p(2), p(0)));
        if n.iter().all(|x| x.is_finite()) {
            for &v in t {
                let a = &mut vn[v as usize];
                a[0] += n[0];
                a[1] += n[1];
                a[2] += n[2];
            }
        }
    }
    vn.par_iter_mut().for_each(|n| *n = normalize(*n));

    let to_eye = cam.forward.map(|x| -x);
    let surface = opts.surface.map(f64::from);
    let light = opts.light;
    let mut color = vec![opts.background; w * h];
    color.par_chunks_mut(w).enumerate().for_each(|(py, row)| {
        for (px, out) in row.iter_mut().enumerate() {
            let key = vis[py * w + px];
            if key == raster::EMPTY {
                continue;
            }
            let id = (key & 0xFFFF_FFFF) as usize;
            let t = tris[id];
            let sv = [screen[t[0] as usize], screen[t[1] as usize], screen[t[2] as usize]];
            let l = raster::weights(sv, px as f64 + 0.5, py as f64 + 0.5).unwrap_or([1.0 / 3.0; 3]);
            // Perspective-correct weights for attributes.
            let b = if perspective {
                let q = [l[0] / sv[0][2], l[1] / sv[1][2], l[2] / sv[2][2]];
                let sum = q[0] + q[1] + q[2];
                q.map(|x| x / sum)
            } else {
                l
            };
            let p = |k: usize| mesh.positions[t[k] as usize];
            let mut nf = normalize(cross(sub(p(1), p(0)), sub(p(2), p(0))));
            let back = dot(nf, to_eye) < 0.0;
            if back {
                nf = nf.map(|x| -x);
            }
            let mut n = nf;
            if smooth[id] {
                let mut ns = normalize([0, 1, 2].map(|c| b[0] * vn[t[0] as usize][c] + b[1] * vn[t[1] as usize][c] + b[2] * vn[t[2] as usize][c]));
                if back {
                    ns = ns.map(|x| -x);
                }
                if dot(ns, nf) >= opts.crease_cos {
                    n = ns;
                }
            }
            let nl = dot(n, to_eye).max(0.0);
            let base = match colors {
                Some(c) => [0, 1, 2].map(|k| b[0] * f64::from(c[t[0] as usize][k]) + b[1] * f64::from(c[t[1] as usize][k]) + b[2] * f64::from(c[t[2] as usize][k])),
                None => surface,
            };
            let spec = 255.0 * light.specular * nl.powf(light.shininess);
            *out = base.map(|c| (c * (light.ambient + light.diffuse * nl) + spec).round().clamp(0.0, 255.0) as u8);
        }
    });
    let covered = vis.iter().filter(|&&k| k != raster::EMPTY).count();
    let (mut edges, mut edges_drawn) = (0, 0);
    if opts.wireframe {
        let e = polygon_edges(mesh);
        let (mask, drawn) = raster::edge_mask(&screen, &e, &vis, &cam, (w, h), s as usize, opts.edge_depth_tolerance_px);
        for (c, &m) in color.iter_mut().zip(&mask) {
            if m != 0 {
                *c = opts.edge_color;
            }
        }
        edges = e.len();
        edges_drawn = drawn;
    }
    let image = downsample(&color, w, h, s as usize);
    let mut out_cam = cam;
    out_cam.width = opts.width;
    out_cam.height = opts.height;
    out_cam.scale = cam.scale / f64::from(s);
    let stats = RenderStats { triangles: tris.len(), covered_pixels: covered as f64 / f64::from(s * s), edges, edges_drawn };
    Ok(Rendered { image, camera: out_cam, stats })
}

/// Box-filters an `s`-times supersampled buffer down to the output picture.
fn downsample(color: &[[u8; 3]], w: usize, h: usize, s: usize) -> Image {
    let (ow, oh) = (w / s, h / s);
    let pixels: Vec<[u8; 3]> = (0..ow * oh)
        .into_par_iter()
        .map(|k| {
            let (x, y) = (k % ow, k / ow);
            let mut acc = [0u32; 3];
            for dy in 0..s {
                for dx in 0..s {
                    let c = color[(y * s + dy) * w + x * s + dx];
                    for i in 0..3 {
                        acc[i] += u32::from(c[i]);
                    }
                }
            }
            let n = (s * s) as u32;
            acc.map(|a| ((a + n / 2) / n) as u8)
        })
        .collect();
    Image { width: ow as u32, height: oh as u32, pixels }
}

/// Options of a contact sheet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SheetOptions {
    /// Gap between panels in pixels. Default 4.
    pub gap: u32,
    /// Label text scale (the font is 5 × 7 pixels at 1). Default 2.
    pub label_scale: u32,
    /// Label colour. Default dark grey (60, 60, 60).
    pub label_color: [u8; 3],
    /// Gap colour. Default white.
    pub gap_color: [u8; 3],
}

impl Default for SheetOptions {
    fn default() -> Self {
        SheetOptions { gap: 4, label_scale: 2, label_color: [60, 60, 60], gap_color: [255, 255, 255] }
    }
}

/// Panels side by side, each labelled at its top left (an empty label draws nothing).
pub fn contact_sheet(panels: &[(String, Image)], opts: &SheetOptions) -> Image {
    let w: u32 = panels.iter().map(|(_, i)| i.width).sum::<u32>() + opts.gap * panels.len().saturating_sub(1) as u32;
    let h = panels.iter().map(|(_, i)| i.height).max().unwrap_or(0);
    let mut sheet = Image::new(w, h, opts.gap_color);
    let mut x = 0i64;
    for (label, img) in panels {
        sheet.blit(img, x, 0);
        let m = i64::from(3 * opts.label_scale);
        font::draw_text(&mut sheet, x + m, m, label, opts.label_scale, opts.label_color);
        x += i64::from(img.width + opts.gap);
    }
    sheet
}
