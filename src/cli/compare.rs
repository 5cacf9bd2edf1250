//! `orgmesh compare`: how far two models or scans are apart, as figures, a report, a
//! deviation render and (on one grid) a deviation matrix picture.

use crate::cli::render::{check_png, is_mesh_file, load, read_scan, render_views, write_png, Model, ViewArgs};
use crate::{CliResult, LimitArgs};
use clap::ValueEnum;
use orgmesh::io::atomic::write_atomic;
use orgmesh::io::outputs::OutputSet;
use orgmesh::io::scan_file::REPORT_KEY;
use orgmesh::render::compare::{compare_meshes, compare_on_grid, same_grid, CompareOptions, Stats};
use orgmesh::render::picture::{format_number, legend_strip, matrix_image, stack, Colormap, Legend, PictureOptions, StatusColors};
use orgmesh::{MeshKind, PolyMesh};
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Per-sample differences when both are scans on one grid, closest points otherwise.
    Auto,
    /// Per-sample radial differences (refused unless both are scans on one grid).
    Grid,
    /// Closest-point distances both ways (scans are reconstructed first).
    Closest,
}

#[derive(clap::Args)]
pub struct CompareArgs {
    /// Model or scan A (the reference).
    a: PathBuf,
    /// Model or scan B (compared with A; on one grid the difference is r_B − r_A).
    b: PathBuf,
    /// How to compare.
    #[arg(long, value_enum, default_value = "auto")]
    method: Method,
    /// Deviation render (.png): B coloured by r_B − r_A on one grid, A by its distance to B
    /// otherwise, with a colour bar.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// On one grid: the deviation matrix as a picture (.png), voids marked.
    #[arg(long, value_name = "M.png")]
    matrix: Option<PathBuf>,
    /// Write the figures as JSON here.
    #[arg(long)]
    report: Option<PathBuf>,
    #[command(flatten)]
    view: ViewArgs,
    #[command(flatten)]
    limits: LimitArgs,
}

fn stats_json(s: &Stats) -> serde_json::Value {
    serde_json::json!({ "count": s.count, "min": s.min, "max": s.max, "mean": s.mean, "rms": s.rms, "max_abs": s.max_abs })
}

/// A deviation render: `mesh` coloured by per-vertex `values` (NaN: grey) through `map` over
/// `[lo, hi]`, with the legend under it.
fn deviation_render(mesh: &PolyMesh, values: &[f64], map: Colormap, lo: f64, hi: f64, legend: &Legend, view: &ViewArgs) -> CliResult<orgmesh::render::Image> {
    let (views, opts) = view.options()?;
    let span = if hi > lo { hi - lo } else { 1.0 };
    let grey = StatusColors::default().valid;
    let colors: Vec<[u8; 3]> = values.iter().map(|&v| if v.is_finite() { map.map((v - lo) / span) } else { grey }).collect();
    let img = render_views(mesh, Some(&colors), &views, &opts).map_err(|e| e.to_string())?;
    let strip = legend_strip(img.width, legend, map, [255; 3], [20; 3]);
    Ok(stack(&img, &strip, [255; 3]))
}

pub fn run(a: &CompareArgs) -> CliResult<()> {
    let mut files = OutputSet::new();
    files.input("A", &a.a).input("B", &a.b);
    for (flag, p) in [("-o", &a.output), ("--matrix", &a.matrix)] {
        if let Some(p) = p {
            check_png(p, flag)?;
            files.output(flag, p);
        }
    }
    if let Some(r) = &a.report {
        files.output("--report", r);
    }
    files.check().map_err(|e| e.to_string())?;
    if a.output.is_some() {
        a.view.options()?;
    }
    let mut warnings = Vec::new();
    let both_scans = !is_mesh_file(&a.a) && !is_mesh_file(&a.b);
    let grid = match (a.method, both_scans) {
        (Method::Closest, _) => None,
        (Method::Grid, false) => return Err("--method grid: per-sample differences need two scans; a mesh file is compared by closest points (--method closest)".into()),
        (m, true) => {
            let (sa, sb) = (read_scan(&a.a, &a.limits)?, read_scan(&a.b, &a.limits)?);
            match same_grid(&sa, &sb, &CompareOptions::default()) {
                Ok(()) => Some((sa, sb)),
                Err(e) if m == Method::Grid => return Err(format!("{} and {}: {e}", a.a.display(), a.b.display()).into()),
                Err(e) => {
                    warnings.push(format!("{e}; comparing by closest points"));
                    None
                }
            }
        }
        (_, false) => None,
    };
    let mut report;
    let line;
    if let Some((sa, sb)) = grid {
        {
            let c = compare_on_grid(&sa, &sb, &CompareOptions::default()).map_err(|e| format!("{} and {}: {e}", a.a.display(), a.b.display()))?;
            let units = sa.meta.units.clone();
            line = format!(
                "compared {} and {} on one {}x{} grid: r_B - r_A over {} samples ({} void in either left out): min {} max {} mean {} RMS {} {units}; {} samples differ{}",
                a.a.display(),
                a.b.display(),
                c.rows,
                c.cols,
                c.stats.count,
                c.excluded,
                format_number(c.stats.min),
                format_number(c.stats.max),
                format_number(c.stats.mean),
                format_number(c.stats.rms),
                c.nonzero,
                c.at.map_or(String::new(), |(i, j)| format!(", the largest at row {i}, column {j}"))
            );
            report = serde_json::json!({
                "method": "grid",
                "a": a.a.display().to_string(),
                "b": a.b.display().to_string(),
                "rows": c.rows,
                "cols": c.cols,
                "units": units,
                "difference": stats_json(&c.stats),
                "excluded": c.excluded,
                "nonzero": c.nonzero,
                "at": c.at.map(|(i, j)| serde_json::json!({ "row": i, "column": j })),
            });
            let m = c.stats.max_abs;
            let (lo, hi) = (-m, m);
            let legend = |title: &str| Legend { title: title.to_string(), units: units.clone(), lo, hi, swatches: vec![(StatusColors::default().void, format!("void {}", c.excluded))] };
            if let Some(p) = &a.matrix {
                let opts = PictureOptions { colormap: Colormap::Diverging, ..PictureOptions::default() };
                let span = if hi > lo { hi - lo } else { 1.0 };
                let img = matrix_image(c.rows, c.cols, &opts, |k| if c.diff[k].is_finite() { Colormap::Diverging.map((c.diff[k] - lo) / span) } else { opts.marks.void }).map_err(|e| format!("--matrix: {e}"))?;
                let strip = legend_strip(img.width.max(480), &legend("deviation r_B - r_A"), Colormap::Diverging, [255; 3], [20; 3]);
                write_png(p, &stack(&img, &strip, [255; 3]))?;
            }
            if let Some(p) = &a.output {
                let model = load(&a.b, &a.limits, MeshKind::Quad, None, &mut warnings)?;
                let Model::Scan(s) = &model else { return Err(format!("{}: expected a scan", a.b.display()).into()) };
                let rec = &s.1;
                // Vertex k < rows·cols of the reconstruction is sample k of the trimmed grid.
                let (tb, tl, rc) = (rec.voids.trimmed_bottom, rec.voids.trimmed_left, rec.scan.cols());
                let n = rec.scan.rows() * rc;
                let values: Vec<f64> = (0..rec.mesh.positions.len()).map(|k| if k < n { c.diff[(k / rc + tb) * c.cols + k % rc + tl] } else { f64::NAN }).collect();
                let img = deviation_render(&rec.mesh, &values, Colormap::Diverging, lo, hi, &legend("deviation r_B - r_A on B"), &a.view)?;
                write_png(p, &img)?;
            }
        }
    } else {
        if a.matrix.is_some() {
            return Err("--matrix: a deviation matrix needs two scans on one grid; closest-point comparisons have none (use -o for the deviation render)".into());
        }
        let ma = load(&a.a, &a.limits, MeshKind::Quad, None, &mut warnings)?;
        let mb = load(&a.b, &a.limits, MeshKind::Quad, None, &mut warnings)?;
        let c = compare_meshes(ma.mesh(), mb.mesh()).map_err(|e| format!("{} and {}: {e}", a.a.display(), a.b.display()))?;
        line = format!(
            "compared {} and {} by closest points: A to B max {} mean {} RMS {}; B to A max {} mean {} RMS {}; Hausdorff {}",
            a.a.display(),
            a.b.display(),
            format_number(c.a_to_b.stats.max),
            format_number(c.a_to_b.stats.mean),
            format_number(c.a_to_b.stats.rms),
            format_number(c.b_to_a.stats.max),
            format_number(c.b_to_a.stats.mean),
            format_number(c.b_to_a.stats.rms),
            format_number(c.hausdorff)
        );
        report = serde_json::json!({
            "method": "closest_point",
            "a": a.a.display().to_string(),
            "b": a.b.display().to_string(),
            "a_to_b": stats_json(&c.a_to_b.stats),
            "a_to_b_at_vertex": c.a_to_b.at_vertex,
            "b_to_a": stats_json(&c.b_to_a.stats),
            "b_to_a_at_vertex": c.b_to_a.at_vertex,
            "hausdorff": c.hausdorff,
        });
        if let Some(p) = &a.output {
            let legend = Legend { title: "distance from A to B".into(), units: String::new(), lo: 0.0, hi: c.a_to_b.stats.max, swatches: Vec::new() };
            let img = deviation_render(ma.mesh(), &c.a_to_b.distances, Colormap::Viridis, 0.0, c.a_to_b.stats.max, &legend, &a.view)?;
            write_png(p, &img)?;
        }
    }
    for w in &warnings {
        crate::cli::console::warn(w);
    }
    report[REPORT_KEY] = serde_json::json!(1);
    report["command"] = serde_json::json!("compare");
    if let Some(r) = &a.report {
        let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())? + "\n";
        write_atomic(r, |w| w.write_all(text.as_bytes())).map_err(|e: std::io::Error| format!("{}: {e}", r.display()))?;
    }
    crate::cli::console::done(&line, &report);
    Ok(())
}
