//! The knowledge study's outputs: the results table, the error cube of every level, the
//! crossover per layer, the plot of CEE against shape error, and the report.
//!
//! **Crossover.** Per layer, over the estimates at the shape levels (the attitude and range
//! levels keep the true shape), each estimate is either won by CbC (its CEE below the best
//! shape-blind method's on the same image) or not. The crossover of a shape error is the
//! threshold that best separates the two: the one of all thresholds between measured values
//! for which "CbC is better below it" (Hausdorff; above it for IoU) is true of the most
//! estimates; ties go to the smallest Hausdorff (the largest IoU), the cautious side. The
//! report states it with the share of estimates the rule gets right.

use std::path::{Path, PathBuf};

use base64::Engine;
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Serialize;

use super::KnowledgeRow;
use crate::atomic_write;
use crate::csv::{CsvTable, num, opt_text, plain, text};
use crate::error::{AnalysisError, Result};
use crate::figure::png_and_svg;
use crate::study::cube::spec::Coord;
use crate::study::plots::method_colour;
use crate::study::spec::{RenderPlan, StudySpec};
use crate::study::table::{Row, write_results};
use crate::study::view::View;

/// The levels in the order they first appear (every model lists them in the same order).
pub fn level_order(rows: &[KnowledgeRow]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for r in rows {
        if !out.contains(&r.level) {
            out.push(r.level.clone());
        }
    }
    out
}

/// The results table's columns.
fn table() -> CsvTable<'static, KnowledgeRow> {
    CsvTable::new()
        .column("model", |r: &KnowledgeRow| plain(&r.model))
        .column("layer", |r| plain(r.coords[0]))
        .column("row", |r| plain(r.coords[1]))
        .column("column", |r| plain(r.coords[2]))
        .column("name", |r| text(&r.name))
        .column("view", |r| plain(r.view))
        .column("level", |r| plain(&r.level))
        .column("assumed", |r| text(&r.assumed))
        .column("assumed_faces", |r| plain(r.assumed_faces))
        .column("attitude_error_deg", |r| plain(r.attitude_error_deg))
        .column("range_scale", |r| plain(r.range_scale))
        .column("iou", |r| num(Some(r.iou)))
        .column("hausdorff", |r| num(Some(r.hausdorff)))
        .column("u", |r| num(r.u))
        .column("v", |r| num(r.v))
        .column("cee_px", |r| num(r.cee_px))
        .column("cee_rel", |r| num(r.cee_rel))
        .column("blind_method", |r| opt_text(r.blind_method.as_deref()))
        .column("blind_cee_px", |r| num(r.blind_cee_px))
        .column("refusal", |r| opt_text(r.refusal.as_deref()))
        .column("refusal_message", |r| {
            opt_text(r.refusal_message.as_deref())
        })
}

/// One model's cell of a level's error cube.
#[derive(Clone, Debug, Serialize)]
pub struct LevelCell {
    /// The model's cube coordinates.
    pub coords: Coord,
    /// Its stem.
    pub model: String,
    /// The assumed model.
    pub assumed: String,
    /// Volume IoU of the assumed shape.
    pub iou: f64,
    /// Hausdorff distance of the assumed shape, radii.
    pub hausdorff: f64,
    /// Mean CbC CEE over the views it estimated, pixels.
    pub mean_cee_px: Option<f64>,
    /// Mean CEE of the best shape-blind method over the same views.
    pub mean_blind_cee_px: Option<f64>,
    /// Views estimated.
    pub views: usize,
    /// Views refused.
    pub refused: usize,
}

/// The error cube of one level.
#[derive(Clone, Debug, Serialize)]
pub struct LevelCube {
    /// The level.
    pub level: String,
    /// One cell per model.
    pub cells: Vec<LevelCell>,
}

/// The error cube of every level: per model, the mean over views.
pub fn level_cubes(rows: &[KnowledgeRow], levels: &[String]) -> Vec<LevelCube> {
    levels
        .iter()
        .map(|level| {
            let mut models: Vec<&str> = Vec::new();
            for r in rows.iter().filter(|r| &r.level == level) {
                if !models.contains(&r.model.as_str()) {
                    models.push(&r.model);
                }
            }
            let cells = models
                .iter()
                .map(|m| {
                    let of: Vec<&KnowledgeRow> = rows
                        .iter()
                        .filter(|r| &r.level == level && r.model == *m)
                        .collect();
                    let done: Vec<&&KnowledgeRow> =
                        of.iter().filter(|r| r.cee_px.is_some()).collect();
                    let mean = |f: &dyn Fn(&KnowledgeRow) -> Option<f64>| {
                        let v: Vec<f64> = done.iter().filter_map(|r| f(r)).collect();
                        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
                    };
                    LevelCell {
                        coords: of[0].coords,
                        model: m.to_string(),
                        assumed: of[0].assumed.clone(),
                        iou: of[0].iou,
                        hausdorff: of[0].hausdorff,
                        mean_cee_px: mean(&|r| r.cee_px),
                        mean_blind_cee_px: mean(&|r| r.blind_cee_px),
                        views: done.len(),
                        refused: of.len() - done.len(),
                    }
                })
                .collect();
            LevelCube {
                level: level.clone(),
                cells,
            }
        })
        .collect()
}

/// The shape error where CbC stops being the better choice, in one layer.
#[derive(Clone, Debug, Serialize)]
pub struct Crossover {
    /// The layer.
    pub layer: u8,
    /// Estimates at the shape levels.
    pub estimates: usize,
    /// Of which CbC won.
    pub cbc_better: usize,
    /// CbC is better below this Hausdorff distance (radii).
    pub hausdorff: f64,
    /// Estimates the Hausdorff rule gets right.
    pub hausdorff_agree: usize,
    /// CbC is better above this IoU.
    pub iou: f64,
    /// Estimates the IoU rule gets right.
    pub iou_agree: usize,
    /// The largest Hausdorff distance at which CbC still won an estimate.
    pub largest_won_hausdorff: Option<f64>,
}

/// The best threshold `t` on `x` for "better iff x < t" over `(x, better)`; ties to the
/// smallest `t`. Returns `(t, agreeing)`.
fn best_split(points: &[(f64, bool)]) -> (f64, usize) {
    let mut xs: Vec<f64> = points.iter().map(|p| p.0).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let mut candidates = vec![xs[0] - 1e-9_f64.max(xs[0].abs() * 1e-9)];
    candidates.extend(xs.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    candidates.push(xs[xs.len() - 1] + 1e-9_f64.max(xs[xs.len() - 1].abs() * 1e-9));
    let mut best = (candidates[0], 0);
    for &t in &candidates {
        let agree = points.iter().filter(|&&(x, b)| (x < t) == b).count();
        if agree > best.1 {
            best = (t, agree);
        }
    }
    best
}

/// The crossover of every layer with shape-level estimates.
pub fn crossovers(rows: &[KnowledgeRow]) -> Vec<Crossover> {
    let mut layers: Vec<u8> = rows.iter().map(|r| r.coords[0]).collect();
    layers.sort();
    layers.dedup();
    layers
        .into_iter()
        .filter_map(|layer| {
            let shape: Vec<&KnowledgeRow> = rows
                .iter()
                .filter(|r| {
                    r.coords[0] == layer
                        && r.attitude_error_deg == 0.0
                        && r.range_scale == 1.0
                        && r.blind_cee_px.is_some()
                })
                .collect();
            if shape.is_empty() {
                return None;
            }
            let h: Vec<(f64, bool)> = shape
                .iter()
                .map(|r| (r.hausdorff, r.cbc_better()))
                .collect();
            // IoU: better iff IoU > t, i.e. −IoU < −t.
            let i: Vec<(f64, bool)> = shape.iter().map(|r| (-r.iou, r.cbc_better())).collect();
            let (th, ah) = best_split(&h);
            let (ti, ai) = best_split(&i);
            Some(Crossover {
                layer,
                estimates: shape.len(),
                cbc_better: shape.iter().filter(|r| r.cbc_better()).count(),
                hausdorff: th.max(0.0),
                hausdorff_agree: ah,
                iou: (-ti).min(1.0),
                iou_agree: ai,
                largest_won_hausdorff: shape
                    .iter()
                    .filter(|r| r.cbc_better())
                    .map(|r| r.hausdorff)
                    .max_by(f64::total_cmp),
            })
        })
        .collect()
}

/// The sentence the report gives for one layer's crossover.
pub fn sentence(c: &Crossover) -> String {
    let layer = format!(
        "Layer {} ({} estimates at the shape levels, CbC better in {})",
        c.layer, c.estimates, c.cbc_better
    );
    if c.cbc_better == 0 {
        return format!(
            "{layer}: CbC is never the better choice once the shape is not exact: the best shape-blind method wins at every shape error measured."
        );
    }
    if c.cbc_better == c.estimates {
        return format!(
            "{layer}: CbC stays the better choice at every shape error measured (up to a Hausdorff distance of {:.3} radii, IoU down to the lowest level's).",
            c.largest_won_hausdorff.unwrap_or(0.0)
        );
    }
    format!(
        "{layer}: CbC stops being the better choice at a Hausdorff distance of about {:.3} radii (IoU about {:.3}); the rule \"CbC below it\" holds for {} of {} estimates ({} of {} by IoU).",
        c.hausdorff, c.iou, c.hausdorff_agree, c.estimates, c.iou_agree, c.estimates
    )
}

type DrawResult<DB> =
    std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// CEE against one shape error (`x` of a row) in one layer: CbC's estimates as dots, the best
/// shape-blind method's on the same images as crosses, the crossover as a vertical line.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    rows: &[&KnowledgeRow],
    x: &dyn Fn(&KnowledgeRow) -> f64,
    crossover: Option<f64>,
) -> DrawResult<DB> {
    let xs: Vec<f64> = rows.iter().map(|r| x(r)).collect();
    let (mut x0, mut x1) = (
        xs.iter().copied().fold(f64::INFINITY, f64::min),
        xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    if x1.partial_cmp(&x0) != Some(std::cmp::Ordering::Greater) {
        (x0, x1) = (x0 - 0.05, x0 + 0.05);
    }
    let pad = 0.05 * (x1 - x0);
    let cees: Vec<f64> = rows
        .iter()
        .flat_map(|r| [r.cee_px, r.blind_cee_px])
        .flatten()
        .filter(|&c| c > 0.0)
        .collect();
    let lo = cees.iter().copied().fold(f64::INFINITY, f64::min).max(1e-4) / 2.0;
    let hi = cees.iter().copied().fold(0.0, f64::max).max(lo * 10.0) * 2.0;
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((x0 - pad)..(x1 + pad), (lo..hi).log_scale())?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc("CEE, px")
        .label_style(("sans-serif", 13))
        .draw()?;
    let cbc = method_colour(0);
    let blind = method_colour(4);
    chart
        .draw_series(
            rows.iter()
                .filter_map(|r| r.cee_px.map(|c| (x(r), c.max(lo))))
                .map(|p| Circle::new(p, 4, cbc.filled())),
        )?
        .label("CbC")
        .legend(move |(a, b)| Circle::new((a, b), 4, cbc.filled()));
    chart
        .draw_series(
            rows.iter()
                .filter_map(|r| r.blind_cee_px.map(|c| (x(r), c.max(lo))))
                .map(|p| Cross::new(p, 4, blind.stroke_width(2))),
        )?
        .label("best shape-blind")
        .legend(move |(a, b)| Cross::new((a, b), 4, blind.stroke_width(2)));
    if let Some(t) = crossover {
        chart.draw_series(LineSeries::new([(t, lo), (t, hi)], BLACK.stroke_width(1)))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()?;
    Ok(())
}

/// The figure: one row of panels per layer, CEE against IoU and against Hausdorff.
fn figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rows: &[KnowledgeRow],
    crossovers: &[Crossover],
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let panels = root.split_evenly((crossovers.len().max(1), 2));
    for (k, c) in crossovers.iter().enumerate() {
        let of: Vec<&KnowledgeRow> = rows
            .iter()
            .filter(|r| {
                r.coords[0] == c.layer && r.attitude_error_deg == 0.0 && r.range_scale == 1.0
            })
            .collect();
        let split = c.cbc_better > 0 && c.cbc_better < c.estimates;
        panel(
            &panels[2 * k],
            &format!("layer {}: CEE against volume IoU", c.layer),
            "volume IoU with the true shape",
            &of,
            &|r| r.iou,
            split.then_some(c.iou),
        )?;
        panel(
            &panels[2 * k + 1],
            &format!("layer {}: CEE against Hausdorff distance", c.layer),
            "Hausdorff distance to the true shape, radii",
            &of,
            &|r| r.hausdorff,
            split.then_some(c.hausdorff),
        )?;
    }
    Ok(())
}

/// Writes the figure as PNG and SVG in `dir`; returns the files.
fn write_figure(
    dir: &Path,
    rows: &[KnowledgeRow],
    crossovers: &[Crossover],
) -> Result<Vec<PathBuf>> {
    crate::figure::register();
    std::fs::create_dir_all(dir).map_err(|e| AnalysisError::io(dir, e))?;
    let size = (1200u32, 380 * crossovers.len().max(1) as u32);
    Ok(png_and_svg!(
        dir,
        "knowledge_cee_vs_shape_error",
        size,
        |root| { figure(&root, rows, crossovers) }
    ))
}

fn px(x: Option<f64>) -> String {
    x.map_or("—".into(), |v| format!("{v:.3}"))
}

/// Writes every output of the knowledge study in `out`.
#[allow(clippy::too_many_arguments)]
pub fn write(
    out: &Path,
    spec: &StudySpec,
    plan: &RenderPlan,
    views: &[View],
    rows: &[KnowledgeRow],
    blind: &[Row],
    levels: &[String],
    failures: &[(String, String)],
    quick: bool,
) -> Result<()> {
    atomic_write::text(&out.join("results.csv"), &table().render(rows))?;
    atomic_write::json(&out.join("results.json"), &rows)?;
    let blind_dir = out.join("shape-blind");
    std::fs::create_dir_all(&blind_dir).map_err(|e| AnalysisError::io(&blind_dir, e))?;
    write_results(&blind_dir, blind)?;
    let cubes = level_cubes(rows, levels);
    atomic_write::json(&out.join("error_cubes.json"), &cubes)?;
    let cube_table = CsvTable::new()
        .column("level", |c: &(&str, &LevelCell)| plain(c.0))
        .column("model", |c| plain(&c.1.model))
        .column("layer", |c| plain(c.1.coords[0]))
        .column("row", |c| plain(c.1.coords[1]))
        .column("column", |c| plain(c.1.coords[2]))
        .column("assumed", |c| text(&c.1.assumed))
        .column("iou", |c| num(Some(c.1.iou)))
        .column("hausdorff", |c| num(Some(c.1.hausdorff)))
        .column("mean_cee_px", |c| num(c.1.mean_cee_px))
        .column("mean_blind_cee_px", |c| num(c.1.mean_blind_cee_px))
        .column("views", |c| plain(c.1.views))
        .column("refused", |c| plain(c.1.refused));
    let flat: Vec<(&str, &LevelCell)> = cubes
        .iter()
        .flat_map(|c| c.cells.iter().map(move |cell| (c.level.as_str(), cell)))
        .collect();
    atomic_write::text(&out.join("error_cubes.csv"), &cube_table.render(&flat))?;
    let cross = crossovers(rows);
    atomic_write::json(&out.join("crossover.json"), &cross)?;
    let figures = if rows.is_empty() {
        Vec::new()
    } else {
        write_figure(&out.join("plots"), rows, &cross)?
    };

    // The report.
    let mut md = String::new();
    let mut html = String::new();
    let title = format!("Shape knowledge: {}", spec.study.name);
    md.push_str(&format!("# {title}\n\n"));
    let intro = format!(
        "{} CbC with each assumed model against the best of the shape-blind methods ({}) on the same images: {} models × {} view(s), {}×{} pixels, {} samples per pixel{}.",
        spec.study.description,
        spec.methods.run.join(", "),
        cubes.first().map_or(0, |c| c.cells.len()),
        views.len(),
        plan.resolution,
        plan.resolution,
        plan.spp,
        if quick {
            " (a --quick run: not the study's figures)"
        } else {
            ""
        }
    );
    md.push_str(&format!(
        "{intro}\n\n## Where CbC stops being the better choice\n\n"
    ));
    let sentences: Vec<String> = cross.iter().map(sentence).collect();
    for s in &sentences {
        md.push_str(&format!("- {s}\n"));
    }
    md.push_str("\n![CEE against shape error](plots/knowledge_cee_vs_shape_error.png)\n\n");
    md.push_str("## Per level\n\n| level | models | median IoU | median Hausdorff, radii | median CbC CEE, px | median best shape-blind CEE, px | CbC better | refused |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n");
    let median = |mut v: Vec<f64>| crate::stats::median(&mut v);
    let mut level_lines = Vec::new();
    for level in levels {
        let of: Vec<&KnowledgeRow> = rows.iter().filter(|r| &r.level == level).collect();
        let models = {
            let mut m: Vec<&str> = of.iter().map(|r| r.model.as_str()).collect();
            m.dedup();
            m.len()
        };
        let line = [
            level.clone(),
            models.to_string(),
            format!(
                "{:.4}",
                median(of.iter().map(|r| r.iou).collect()).unwrap_or(f64::NAN)
            ),
            format!(
                "{:.4}",
                median(of.iter().map(|r| r.hausdorff).collect()).unwrap_or(f64::NAN)
            ),
            px(median(of.iter().filter_map(|r| r.cee_px).collect())),
            px(median(of.iter().filter_map(|r| r.blind_cee_px).collect())),
            format!(
                "{} of {}",
                of.iter().filter(|r| r.cbc_better()).count(),
                of.len()
            ),
            of.iter()
                .filter(|r| r.refusal.is_some())
                .count()
                .to_string(),
        ];
        md.push_str(&format!("| {} |\n", line.join(" | ")));
        level_lines.push(line);
    }
    md.push_str("\nShape error (IoU after aligning the centres of mass, on a line grid; symmetric Hausdorff distance over the vertices and area-sampled surface points; `analysis/src/study/knowledge/shape_error.rs`) is of the assumed shape only: the attitude and range levels keep the true shape (IoU 1, Hausdorff 0) and are left out of the crossover.\n");
    if !failures.is_empty() {
        md.push_str("\n## Failures\n\n");
        for (name, e) in failures {
            md.push_str(&format!("- {name}: {e}\n"));
        }
    }
    md.push_str("\nTables: `results.csv` (every estimate), `error_cubes.csv` (per level and model, means over views), `crossover.json`, `shape-blind/results.csv`.\n");
    atomic_write::text(&out.join("report.md"), &md)?;

    let esc = |t: &str| {
        t.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    };
    html.push_str(&format!(
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>{0}</title><style>body{{font-family:sans-serif;max-width:1250px;margin:auto}}table{{border-collapse:collapse}}td,th{{border:1px solid #999;padding:2px 6px}}</style></head><body><h1>{0}</h1><p>{1}</p><h2>Where CbC stops being the better choice</h2><ul>",
        esc(&title),
        esc(&intro)
    ));
    for s in &sentences {
        html.push_str(&format!("<li>{}</li>", esc(s)));
    }
    html.push_str("</ul>");
    if let Some(png) = figures.first() {
        let bytes = std::fs::read(png).map_err(|e| AnalysisError::io(png, e))?;
        html.push_str(&format!(
            "<img alt=\"CEE against shape error\" style=\"max-width:100%\" src=\"data:image/png;base64,{}\">",
            base64::engine::general_purpose::STANDARD.encode(bytes)
        ));
    }
    html.push_str("<h2>Per level</h2><table><tr><th>level</th><th>models</th><th>median IoU</th><th>median Hausdorff, radii</th><th>median CbC CEE, px</th><th>median best shape-blind CEE, px</th><th>CbC better</th><th>refused</th></tr>");
    for line in &level_lines {
        html.push_str("<tr>");
        for cell in line {
            html.push_str(&format!("<td>{}</td>", esc(cell)));
        }
        html.push_str("</tr>");
    }
    html.push_str("</table>");
    for (name, e) in failures {
        html.push_str(&format!("<p>failed: {}: {}</p>", esc(name), esc(e)));
    }
    html.push_str("</body></html>\n");
    atomic_write::text(&out.join("report.html"), &html)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_split_separates_wins_from_losses() {
        let points = [(0.0, true), (0.05, true), (0.1, false), (0.3, false)];
        let (t, agree) = best_split(&points);
        assert!((t - 0.075).abs() < 1e-12 && agree == 4, "{t} {agree}");
        // All wins: the threshold lies above every value.
        let (t, agree) = best_split(&[(0.0, true), (0.2, true)]);
        assert!(t > 0.2 && agree == 2);
    }
}
