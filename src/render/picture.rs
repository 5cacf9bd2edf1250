//! Matrix pictures: the range matrix (or any per-sample value, such as a deviation) as
//! colours, with marked samples and a legend of the value range drawn in the built-in font.
//!
//! Row 0 (the lowest height) is at the bottom and column 0 (the first angle) at the left, so
//! the picture is the scan unrolled as seen from outside.

use super::font::{draw_text, text_height, text_width};
use super::{Image, ImageLimits, RenderError};
use crate::scan::{SampleStatus, Scan};

/// A colour map from `[0, 1]` to RGB.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Colormap {
    /// Black to white.
    Gray,
    /// Matplotlib's viridis (perceptually uniform, readable in grey and by most colour-blind
    /// readers), piecewise linear through nine of its colours.
    #[default]
    Viridis,
    /// Blue through light grey to red, for signed values centred on 0 (a cool-warm map).
    Diverging,
}

const VIRIDIS: [[u8; 3]; 9] = [[68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141], [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37]];
const DIVERGING: [[u8; 3]; 5] = [[59, 76, 192], [141, 176, 254], [221, 221, 221], [244, 154, 123], [180, 4, 38]];

impl Colormap {
    /// The map named `gray`/`grey`, `viridis` or `diverging`.
    pub fn parse(text: &str) -> Result<Colormap, RenderError> {
        match text.trim().to_ascii_lowercase().as_str() {
            "gray" | "grey" => Ok(Colormap::Gray),
            "viridis" => Ok(Colormap::Viridis),
            "diverging" => Ok(Colormap::Diverging),
            _ => Err(RenderError::BadColormap { text: text.to_string() }),
        }
    }
    /// The colour of `t` (clamped to `[0, 1]`; NaN maps to 0).
    pub fn map(self, t: f64) -> [u8; 3] {
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let table: &[[u8; 3]] = match self {
            Colormap::Gray => {
                let v = (255.0 * t).round() as u8;
                return [v, v, v];
            }
            Colormap::Viridis => &VIRIDIS,
            Colormap::Diverging => &DIVERGING,
        };
        let x = t * (table.len() - 1) as f64;
        let k = (x.floor() as usize).min(table.len() - 2);
        let f = x - k as f64;
        [0, 1, 2].map(|c| (f64::from(table[k][c]) * (1.0 - f) + f64::from(table[k + 1][c]) * f).round() as u8)
    }
}

/// Colours that mark samples by status, shared by pictures and `--status` renders.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StatusColors {
    /// Measured samples in a render (pictures use the colour map). Default light grey.
    pub valid: [u8; 3],
    /// Void samples. Default crimson (220, 20, 60).
    pub void: [u8; 3],
    /// Void-filled samples. Default orange (255, 140, 0).
    pub filled: [u8; 3],
    /// Samples replaced by an operator. Default magenta (230, 0, 230).
    pub replaced: [u8; 3],
}

impl Default for StatusColors {
    fn default() -> Self {
        StatusColors { valid: [200, 200, 204], void: [220, 20, 60], filled: [255, 140, 0], replaced: [230, 0, 230] }
    }
}

impl StatusColors {
    /// The colour of a status.
    pub fn of(&self, s: SampleStatus) -> [u8; 3] {
        match s {
            SampleStatus::Valid => self.valid,
            SampleStatus::Void => self.void,
            SampleStatus::Filled => self.filled,
            SampleStatus::Replaced => self.replaced,
        }
    }
}

/// Options of a matrix picture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PictureOptions {
    /// Colour map of the values. Default viridis.
    pub colormap: Colormap,
    /// Pixels per sample along each axis; 0 picks the smallest whole number that makes the
    /// longer side at least 512 pixels (small scans stay readable). Default 0.
    pub scale: u32,
    /// Mark colours of void, filled and replaced samples.
    pub marks: StatusColors,
    /// Mark filled samples too (their radii are invented by the fill). Default true.
    pub mark_filled: bool,
    /// Draw the legend strip under the matrix. Default true.
    pub legend: bool,
    /// Background of the legend. Default white.
    pub background: [u8; 3],
    /// Text colour. Default near black (20, 20, 20).
    pub text: [u8; 3],
    /// Size caps (a 2000 × 3000 scan at scale 1 is 6 M pixels).
    pub limits: ImageLimits,
}

impl Default for PictureOptions {
    fn default() -> Self {
        PictureOptions { colormap: Colormap::Viridis, scale: 0, marks: StatusColors::default(), mark_filled: true, legend: true, background: [255; 3], text: [20; 3], limits: ImageLimits::default() }
    }
}

/// What a legend says.
#[derive(Clone, Debug, PartialEq)]
pub struct Legend {
    /// The quantity, e.g. `radius` or `deviation B - A`.
    pub title: String,
    /// Unit of the values, e.g. `mm`.
    pub units: String,
    /// Value at the left end of the colour bar.
    pub lo: f64,
    /// Value at the right end.
    pub hi: f64,
    /// Marked samples: colour and text (e.g. `void 123`).
    pub swatches: Vec<([u8; 3], String)>,
}

/// A number with four significant digits, plain or in scientific form beyond everyday
/// magnitudes, trailing zeros dropped.
pub fn format_number(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if !(1e-3..1e6).contains(&a) {
        return format!("{x:.3e}");
    }
    let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

const TEXT_SCALE: u32 = 2;

/// The legend strip, `width` pixels wide: the title, a colour bar from `lo` to `hi` with both
/// numbers under its ends, and the swatches.
pub fn legend_strip(width: u32, legend: &Legend, colormap: Colormap, background: [u8; 3], text: [u8; 3]) -> Image {
    let th = text_height(TEXT_SCALE);
    let pad = 8u32;
    let bar_h = 16u32;
    let rows_of_swatches = u32::from(!legend.swatches.is_empty());
    let h = pad + th + pad / 2 + bar_h + pad / 2 + th + rows_of_swatches * (pad + th) + pad;
    let mut img = Image::new(width, h, background);
    let mut y = i64::from(pad);
    draw_text(&mut img, i64::from(pad), y, &legend.title, TEXT_SCALE, text);
    y += i64::from(th + pad / 2);
    let bar_w = width.saturating_sub(2 * pad).max(1);
    for x in 0..bar_w {
        let c = colormap.map(f64::from(x) / f64::from(bar_w.saturating_sub(1).max(1)));
        img.fill_rect(i64::from(pad + x), y, 1, bar_h, c);
    }
    y += i64::from(bar_h + pad / 2);
    let unit = if legend.units.is_empty() { String::new() } else { format!(" {}", legend.units) };
    let lo = format!("{}{unit}", format_number(legend.lo));
    let hi = format!("{}{unit}", format_number(legend.hi));
    draw_text(&mut img, i64::from(pad), y, &lo, TEXT_SCALE, text);
    draw_text(&mut img, i64::from(width) - i64::from(pad) - i64::from(text_width(&hi, TEXT_SCALE)), y, &hi, TEXT_SCALE, text);
    y += i64::from(th + pad);
    let mut x = i64::from(pad);
    for (c, label) in &legend.swatches {
        img.fill_rect(x, y, th, th, *c);
        x += i64::from(th + 4);
        draw_text(&mut img, x, y, label, TEXT_SCALE, text);
        x += i64::from(text_width(label, TEXT_SCALE) + 3 * pad);
    }
    img
}

/// `top` over `bottom`, each centred, on `background`.
pub fn stack(top: &Image, bottom: &Image, background: [u8; 3]) -> Image {
    let w = top.width.max(bottom.width);
    let mut img = Image::new(w, top.height + bottom.height, background);
    img.blit(top, i64::from((w - top.width) / 2), 0);
    img.blit(bottom, i64::from((w - bottom.width) / 2), i64::from(top.height));
    img
}

/// The scale `opts` asks for on a `rows × cols` matrix (see [`PictureOptions::scale`]),
/// checked against the caps.
fn scale_for(rows: usize, cols: usize, opts: &PictureOptions) -> Result<u32, RenderError> {
    let long = rows.max(cols).max(1) as u64;
    let s = if opts.scale == 0 { 512u64.div_ceil(long).max(1) } else { u64::from(opts.scale) };
    let (w, h) = ((cols as u64).saturating_mul(s), (rows as u64).saturating_mul(s));
    opts.limits.check(w, h, &format!("{cols}x{rows} samples at {s} pixels a sample"))?;
    Ok(s as u32)
}

/// A `rows × cols` matrix picture: sample `k` (row-major) gets `color(k)`; row 0 at the
/// bottom.
pub fn matrix_image(rows: usize, cols: usize, opts: &PictureOptions, color: impl Fn(usize) -> [u8; 3] + Sync) -> Result<Image, RenderError> {
    use rayon::prelude::*;
    let s = scale_for(rows, cols, opts)? as usize;
    let (w, h) = (cols * s, rows * s);
    let pixels: Vec<[u8; 3]> = (0..w * h)
        .into_par_iter()
        .map(|p| {
            let (x, y) = (p % w, p / w);
            let (i, j) = (rows - 1 - y / s, x / s);
            color(i * cols + j)
        })
        .collect();
    Ok(Image { width: w as u32, height: h as u32, pixels })
}

/// The range picture of a scan: radii through the colour map over the measured range, void
/// samples (and replaced and, with `mark_filled`, filled ones) in their mark colours, and a
/// legend with the radius range and the count of each mark.
pub fn range_picture(scan: &Scan, opts: &PictureOptions) -> Result<Image, RenderError> {
    let (r, st) = (scan.radii(), scan.status());
    let marked = |s: SampleStatus| matches!(s, SampleStatus::Void | SampleStatus::Replaced) || (opts.mark_filled && s == SampleStatus::Filled);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (&x, &s) in r.iter().zip(st) {
        if s != SampleStatus::Void && x.is_finite() {
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    if lo > hi {
        (lo, hi) = (0.0, 0.0);
    }
    let span = if hi > lo { hi - lo } else { 1.0 };
    let img = matrix_image(scan.rows(), scan.cols(), opts, |k| if marked(st[k]) { opts.marks.of(st[k]) } else { opts.colormap.map((r[k] - lo) / span) })?;
    if !opts.legend {
        return Ok(img);
    }
    let mut swatches = Vec::new();
    for (s, name) in [(SampleStatus::Void, "void"), (SampleStatus::Filled, "filled"), (SampleStatus::Replaced, "replaced")] {
        if s == SampleStatus::Filled && !opts.mark_filled {
            continue;
        }
        swatches.push((opts.marks.of(s), format!("{name} {}", scan.count(s))));
    }
    let legend = Legend { title: format!("radius, {} x {} samples", scan.rows(), scan.cols()), units: scan.meta.units.clone(), lo, hi, swatches };
    let strip = legend_strip(img.width.max(480), &legend, opts.colormap, opts.background, opts.text);
    Ok(stack(&img, &strip, opts.background))
}
