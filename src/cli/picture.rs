//! `orgmesh picture`: the range matrix of a scan as a picture with a legend.

use crate::cli::render::{check_png, read_scan, write_png};
use crate::{CliResult, LimitArgs};
use orgmesh::io::outputs::OutputSet;
use orgmesh::render::picture::{range_picture, Colormap, PictureOptions};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct PictureArgs {
    /// Scan (anything `reconstruct` reads), shown as read: voids, filled and replaced samples
    /// (from its status mask) are marked.
    scan: PathBuf,
    /// Output picture (.png).
    #[arg(short, long)]
    output: PathBuf,
    /// Colour map of the radii: gray, viridis or diverging.
    #[arg(long, default_value = "viridis")]
    colormap: String,
    /// Pixels per sample (default: the smallest whole number making the longer side ≥ 512).
    #[arg(long, value_name = "N")]
    scale: Option<u32>,
    /// Leave filled samples unmarked (show their filled radii).
    #[arg(long)]
    no_filled_marks: bool,
    /// No legend strip.
    #[arg(long)]
    no_legend: bool,
    #[command(flatten)]
    limits: LimitArgs,
}

pub fn run(a: &PictureArgs) -> CliResult<()> {
    check_png(&a.output, "-o")?;
    let mut files = OutputSet::new();
    files.input("the input scan", &a.scan).output("-o", &a.output);
    files.check().map_err(|e| e.to_string())?;
    let colormap = Colormap::parse(&a.colormap).map_err(|e| format!("--colormap: {e}"))?;
    if a.scale == Some(0) {
        return Err("--scale: pixels per sample must be at least 1".into());
    }
    let opts = PictureOptions { colormap, scale: a.scale.unwrap_or(0), mark_filled: !a.no_filled_marks, legend: !a.no_legend, ..PictureOptions::default() };
    let scan = read_scan(&a.scan, &a.limits)?;
    let img = range_picture(&scan, &opts).map_err(|e| format!("{}: {e}", a.scan.display()))?;
    write_png(&a.output, &img)?;
    let line = format!("pictured {} ({}x{} samples) to {} ({}x{})", a.scan.display(), scan.rows(), scan.cols(), a.output.display(), img.width, img.height);
    let v = serde_json::json!({ "scan": a.scan.display().to_string(), "rows": scan.rows(), "cols": scan.cols(), "output": a.output.display().to_string(), "width": img.width, "height": img.height });
    crate::cli::console::done(&line, &v);
    Ok(())
}
