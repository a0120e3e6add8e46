//! The study's figures, each as PNG and SVG in `OUT/plots/` (the contact sheet as PNG):
//!
//! - `error_cube_<method>`: the error cube of each view and the mean, as 3-D scatters over
//!   (column, layer, row), colour and marker size by CEE on a scale from 0 to the method's
//!   largest CEE over all views (as the paper plots them); refusals as black crosses;
//! - `final_cube`: the best paper method per model in 3-D, and `final_cube_layers`: its nine
//!   layer slices (row × column grids, empty where the cube has no model);
//! - `cee_by_layer`: per method, box plots of the CEE of every view of the models of each layer
//!   (box: quartiles; line: median; whiskers: min and max);
//! - `selection`: per selection method (`auto`, `auto-all`), the mean CEE per layer and over
//!   all images of both selection rules, the oracle and every fixed candidate (log scale);
//! - `contact_sheet.png`: renders of up to 15 models (the bases first) in every view, with each
//!   method's estimate (coloured dots) and the truth (white cross);
//! - a sweep's `sweep_<parameter>`: per layer, each method's median CEE (as a percentage of the
//!   apparent radius, log scale) against the swept value, the band from the 10th to the 90th
//!   percentile over models, views and azimuths, and the usability threshold dashed.
//!
//! Text is set in DejaVu Sans, embedded in the binary, so figures look the same everywhere.

use std::path::{Path, PathBuf};

use image::{Rgb, RgbImage};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::cube::RecordKind;
use super::error_cubes::{CubeCell, ErrorCube, FinalCell};
use super::results::StudyResults;
use super::selection::SelectionEvaluation;
use super::sweep_results::{SummaryRow, SweepResults};
use super::table::Row;
use super::view::View;
use crate::contact_sheet::{self, SheetLayout, SheetTile};
use crate::error::{AnalysisError, Result};
use crate::image_io::{Image, read_image};
use crate::overlay::{cross, dot};

/// The colour of the `k`-th method of a study (a colour-blind-safe palette, Okabe–Ito).
pub fn method_colour(k: usize) -> RGBColor {
    const PALETTE: [RGBColor; 7] = [
        RGBColor(0, 114, 178),   // blue
        RGBColor(230, 159, 0),   // orange
        RGBColor(0, 158, 115),   // green
        RGBColor(204, 121, 167), // purple
        RGBColor(213, 94, 0),    // vermilion
        RGBColor(86, 180, 233),  // sky blue
        RGBColor(120, 120, 120), // grey
    ];
    PALETTE[k % PALETTE.len()]
}

/// Viridis colour map at `t` in [0, 1] (piecewise-linear through nine of its samples).
pub fn viridis(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as f64;
    let mix = |a: u8, b: u8| (a as f64 + f * (b as f64 - a as f64)).round() as u8;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

use crate::figure::png_and_svg;

type DrawResult<DB> =
    std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// One 3-D scatter of cube cells, coloured and sized by `value(cell) / max`.
fn cube_scatter<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    cells: &[(&CubeCell, Option<RGBColor>, f64)],
) -> DrawResult<DB> {
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(8)
        .build_cartesian_3d(0.5..9.5, 0.5..9.5, 0.5..9.5)?;
    chart.with_projection(|mut p| {
        p.pitch = 0.45;
        p.yaw = 0.6;
        p.scale = 0.85;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .light_grid_style(RGBColor(225, 225, 225))
        .max_light_lines(1)
        .label_style(("sans-serif", 12))
        .x_labels(9)
        .y_labels(9)
        .z_labels(9)
        .x_formatter(&|x| format!("{x:.0}"))
        .y_formatter(&|x| format!("{x:.0}"))
        .z_formatter(&|x| format!("{x:.0}"))
        .draw()?;
    // Far points first, so near ones are drawn over them.
    let mut order: Vec<&(&CubeCell, Option<RGBColor>, f64)> = cells.iter().collect();
    order.sort_by(|a, b| {
        let key = |c: &CubeCell| c.coords[2] as i32 - c.coords[1] as i32;
        key(a.0).cmp(&key(b.0))
    });
    for (cell, colour, size) in order {
        let [l, r, c] = cell.coords;
        let p = (c as f64, l as f64, r as f64);
        match colour {
            Some(col) => {
                chart.draw_series(std::iter::once(Circle::new(p, *size as i32, col.filled())))?;
            }
            None => {
                chart.draw_series(std::iter::once(Cross::new(p, 4, BLACK.stroke_width(2))))?;
            }
        }
    }
    Ok(())
}

/// A horizontal colour bar from 0 to `max` (pixels).
fn colour_bar<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, max: f64) -> DrawResult<DB> {
    let mut chart = ChartBuilder::on(area)
        .margin_left(60)
        .margin_right(60)
        .margin_top(4)
        .x_label_area_size(28)
        .build_cartesian_2d(0.0..max.max(1e-9), 0.0..1.0)?;
    chart
        .configure_mesh()
        .disable_y_axis()
        .disable_mesh()
        .x_desc("CEE (px)")
        .label_style(("sans-serif", 13))
        .draw()?;
    let n = 100;
    chart.draw_series((0..n).map(|k| {
        let (a, b) = (max * k as f64 / n as f64, max * (k + 1) as f64 / n as f64);
        Rectangle::new([(a, 0.0), (b, 1.0)], viridis(k as f64 / n as f64).filled())
    }))?;
    Ok(())
}

fn error_cube_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    label: &str,
    cubes: &[&ErrorCube],
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let max = cubes
        .iter()
        .filter_map(|c| c.max_cee())
        .fold(0.0f64, f64::max);
    let (title, rest) = root.split_vertically(40);
    title.titled(
        &format!("{label}: CEE per model (scale 0 – {max:.2} px)"),
        ("sans-serif", 24),
    )?;
    let (panels, bar) = rest.split_vertically(rest.dim_in_pixel().1 as i32 - 60);
    let cols = 2usize;
    let rows = cubes.len().div_ceil(cols);
    let areas = panels.split_evenly((rows, cols));
    for (cube, area) in cubes.iter().zip(&areas) {
        let cells: Vec<(&CubeCell, Option<RGBColor>, f64)> = cube
            .cells
            .iter()
            .map(|c| match c.cee_px {
                Some(e) => {
                    let t = if max > 0.0 { e / max } else { 0.0 };
                    (c, Some(viridis(t)), 3.0 + 9.0 * t)
                }
                None => (c, None, 0.0),
            })
            .collect();
        let name = match cube.view {
            Some(v) => format!("view {v}"),
            None => "mean over views".to_string(),
        };
        cube_scatter(area, &format!("{name} (axes: column, layer, row)"), &cells)?;
    }
    colour_bar(&bar, max)
}

fn final_cube_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    cells: &[FinalCell],
    cube_cells: &[CubeCell],
    methods: &[String],
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (main, legend) = root.split_horizontally(root.dim_in_pixel().0 as i32 - 170);
    let coloured: Vec<(&CubeCell, Option<RGBColor>, f64)> = cells
        .iter()
        .zip(cube_cells)
        .map(|(f, c)| {
            let colour = f
                .best
                .as_ref()
                .and_then(|b| methods.iter().position(|m| m == b))
                .map(method_colour);
            (c, colour, 7.0)
        })
        .collect();
    cube_scatter(&main, title, &coloured)?;
    method_legend(&legend, methods)
}

fn method_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    methods: &[String],
) -> DrawResult<DB> {
    for (k, m) in methods.iter().enumerate() {
        let y = 60 + 28 * k as i32;
        area.draw(&Circle::new((16, y), 8, method_colour(k).filled()))?;
        area.draw(&Text::new(m.clone(), (32, y - 9), ("sans-serif", 18)))?;
    }
    let y = 60 + 28 * methods.len() as i32;
    area.draw(&Cross::new((16, y), 6, BLACK.stroke_width(2)))?;
    area.draw(&Text::new("none", (32, y - 9), ("sans-serif", 18)))?;
    Ok(())
}

fn layer_slices<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    cells: &[FinalCell],
    methods: &[String],
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (head, rest) = root.split_vertically(40);
    head.titled(title, ("sans-serif", 24))?;
    let (grid, legend) = rest.split_horizontally(rest.dim_in_pixel().0 as i32 - 170);
    for (k, area) in grid.split_evenly((3, 3)).iter().enumerate() {
        let layer = k as u8 + 1;
        let mut chart = ChartBuilder::on(area)
            .caption(format!("layer {layer}"), ("sans-serif", 16))
            .margin(6)
            .x_label_area_size(34)
            .y_label_area_size(40)
            .build_cartesian_2d(0.5..9.5, 9.5..0.5)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(9)
            .y_labels(9)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|x| format!("{x:.0}"))
            .x_desc("column")
            .y_desc("row")
            .label_style(("sans-serif", 11))
            .draw()?;
        for f in cells.iter().filter(|f| f.coords[0] == layer) {
            let (r, c) = (f.coords[1] as f64, f.coords[2] as f64);
            let style = match f
                .best
                .as_ref()
                .and_then(|b| methods.iter().position(|m| m == b))
            {
                Some(i) => method_colour(i).filled(),
                None => BLACK.mix(0.3).filled(),
            };
            chart.draw_series(std::iter::once(Rectangle::new(
                [(c - 0.45, r - 0.45), (c + 0.45, r + 0.45)],
                style,
            )))?;
        }
    }
    method_legend(&legend, methods)
}

fn box_plots<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rows: &[Row],
    methods: &[String],
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (head, rest) = root.split_vertically(40);
    head.titled(
        "CEE by layer (all views; box: quartiles, line: median, whiskers: min–max)",
        ("sans-serif", 22),
    )?;
    let cols = methods.len().clamp(1, 3);
    let nrows = methods.len().div_ceil(cols);
    for (k, (method, area)) in methods
        .iter()
        .zip(rest.split_evenly((nrows, cols)))
        .enumerate()
    {
        let mut per_layer: Vec<(u8, Vec<f64>)> = Vec::new();
        for layer in 1..=9u8 {
            let v: Vec<f64> = rows
                .iter()
                .filter(|r| &r.method == method && r.coords[0] == layer)
                .filter_map(|r| r.cee_px)
                .collect();
            if !v.is_empty() {
                per_layer.push((layer, v));
            }
        }
        let ymax = per_layer
            .iter()
            .flat_map(|(_, v)| v.iter().copied())
            .fold(0.0f64, f64::max)
            .max(1e-3)
            * 1.05;
        let mut chart = ChartBuilder::on(&area)
            .caption(method.as_str(), ("sans-serif", 18))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(0.5..9.5, 0.0..ymax)?;
        chart
            .configure_mesh()
            .x_labels(9)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .x_desc("layer")
            .y_desc("CEE (px)")
            .label_style(("sans-serif", 12))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let colour = method_colour(k);
        for (layer, mut v) in per_layer {
            v.sort_by(f64::total_cmp);
            let q = |p: f64| {
                let x = p * (v.len() - 1) as f64;
                let (i, f) = (x.floor() as usize, x - x.floor());
                v[i] + f * (v[(i + 1).min(v.len() - 1)] - v[i])
            };
            let x = layer as f64;
            let (lo, q1, q2, q3, hi) = (v[0], q(0.25), q(0.5), q(0.75), v[v.len() - 1]);
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.3, q1), (x + 0.3, q3)],
                colour.mix(0.35).filled(),
            )))?;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.3, q1), (x + 0.3, q3)],
                colour.stroke_width(1),
            )))?;
            chart.draw_series([
                PathElement::new(vec![(x - 0.3, q2), (x + 0.3, q2)], colour.stroke_width(2)),
                PathElement::new(vec![(x, q3), (x, hi)], colour.stroke_width(1)),
                PathElement::new(vec![(x, lo), (x, q1)], colour.stroke_width(1)),
                PathElement::new(vec![(x - 0.12, hi), (x + 0.12, hi)], colour.stroke_width(1)),
                PathElement::new(vec![(x - 0.12, lo), (x + 0.12, lo)], colour.stroke_width(1)),
            ])?;
        }
    }
    Ok(())
}

/// The selection figure: one panel per evaluation, grouped bars of each contender's mean CEE
/// per group of images.
fn selection_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    evaluations: &[SelectionEvaluation],
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (head, rest) = root.split_vertically(40);
    head.titled(
        "Method selection from the image (leave-one-base-out): mean CEE per layer",
        ("sans-serif", 22),
    )?;
    for (eval, area) in evaluations
        .iter()
        .zip(rest.split_evenly((evaluations.len().max(1), 1)))
    {
        let names: Vec<&str> = eval.groups[0]
            .scores
            .iter()
            .map(|s| s.name.as_str())
            .collect();
        let values = eval
            .groups
            .iter()
            .flat_map(|g| g.scores.iter().filter_map(|s| s.mean_px));
        let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
        // Head room above the bars for the legend (log scale).
        let (lo, hi) = ((lo.max(1e-3) / 1.5).min(0.1), (hi * 40.0).max(1.0));
        let groups = eval.groups.len();
        let mut chart = ChartBuilder::on(&area)
            .caption(
                format!(
                    "{} (candidates: {})",
                    eval.method,
                    eval.candidates.join(", ")
                ),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..groups as f64, (lo..hi).log_scale())?;
        let labels: Vec<String> = eval.groups.iter().map(|g| g.group.clone()).collect();
        chart
            .configure_mesh()
            .x_labels(2 * groups + 1)
            .x_label_formatter(&|x| {
                // Ticks every half group; the labels at the groups' centres.
                let k = (x - 0.5).round();
                if (x - 0.5 - k).abs() < 1e-6 && k >= 0.0 {
                    labels.get(k as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .disable_x_mesh()
            .y_desc("mean CEE (px)")
            .label_style(("sans-serif", 12))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let width = 0.8 / names.len() as f64;
        // The two rules in black and grey, the oracle in light grey, each candidate in its
        // palette colour.
        let colour_of = |k: usize| match k {
            0 => BLACK,
            1 => RGBColor(100, 100, 100),
            2 => RGBColor(185, 185, 185),
            k => method_colour(k - 3),
        };
        for (k, name) in names.iter().enumerate() {
            let colour = colour_of(k);
            let bars = eval.groups.iter().enumerate().filter_map(|(g, group)| {
                let mean = group.scores.get(k)?.mean_px?;
                let x0 = g as f64 + 0.1 + k as f64 * width;
                Some(Rectangle::new(
                    [(x0, lo), (x0 + 0.9 * width, mean.max(lo))],
                    colour.filled(),
                ))
            });
            chart
                .draw_series(bars)?
                .label(name.to_string())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled())
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperMiddle)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()?;
    }
    Ok(())
}

/// The models on the contact sheet: the bases first, then the others, at most 15.
fn sheet_models(rows: &[Row]) -> Vec<(String, String)> {
    let mut models: Vec<(bool, [u8; 3], String, String)> = Vec::new();
    for r in rows {
        if !models.iter().any(|m| m.2 == r.model) {
            models.push((
                r.kind != RecordKind::Base,
                r.coords,
                r.model.clone(),
                r.name.clone(),
            ));
        }
    }
    models.sort();
    models
        .into_iter()
        .take(15)
        .map(|(_, _, m, n)| (m, n))
        .collect()
}

/// Writes the contact sheet of renders with every method's estimate and the truth.
fn contact_sheet(
    path: &Path,
    rows: &[Row],
    methods: &[String],
    views: &[View],
    renders: &Path,
) -> Result<()> {
    let tile = 256u32;
    let cells: Vec<Vec<SheetTile>> = sheet_models(rows)
        .iter()
        .map(|(model, name)| {
            views
                .iter()
                .map(|view| {
                    let label = format!("{model} {name} · {view}");
                    let render = renders.join(format!("{model}_{view}.png"));
                    let pixels = read_image(&render).ok().map(|img| {
                        let on_model = |r: &&Row| &r.model == model && r.view == *view;
                        sheet_tile(&img, tile, rows.iter().filter(on_model), methods)
                    });
                    (label, pixels)
                })
                .collect()
        })
        .collect();
    contact_sheet::write(path, &SheetLayout::light(tile, 1), &cells)
}

/// One render on the contact sheet: box-averaged to `tile` pixels, stretched from its darkest
/// to its brightest pixel, with each method's estimate (a dot in its colour) and the truth (a
/// white cross).
fn sheet_tile<'a>(
    img: &Image,
    tile: u32,
    rows: impl Iterator<Item = &'a Row> + Clone,
    methods: &[String],
) -> RgbImage {
    let scale = tile as f64 / img.width.max(img.height) as f64;
    let (lo, hi) = img.min_max();
    let gain = if hi > lo { 255.0 / (hi - lo) } else { 0.0 };
    let mut t = RgbImage::new(tile, tile);
    for (x, y, p) in t.enumerate_pixels_mut() {
        // Box-average the source pixels under the tile pixel.
        let (u0, v0) = (x as f64 / scale, y as f64 / scale);
        let (u1, v1) = ((x + 1) as f64 / scale, (y + 1) as f64 / scale);
        let (mut s, mut n) = (0.0f32, 0u32);
        for v in (v0 as usize)..(v1.ceil() as usize).min(img.height) {
            for u in (u0 as usize)..(u1.ceil() as usize).min(img.width) {
                s += img.get(u, v);
                n += 1;
            }
        }
        let g = if n > 0 {
            ((s / n as f32 - lo) * gain).clamp(0.0, 255.0) as u8
        } else {
            0
        };
        *p = Rgb([g, g, g]);
    }
    for r in rows.clone() {
        if let (Some(u), Some(v)) = (r.u, r.v) {
            let k = methods.iter().position(|m| m == &r.method).unwrap_or(0);
            let RGBColor(a, b, c) = method_colour(k);
            dot(&mut t, u * scale, v * scale, 2.5, Rgb([a, b, c]));
        }
    }
    if let Some(r) = rows.clone().next() {
        cross(
            &mut t,
            r.com_u * scale,
            r.com_v * scale,
            6.0,
            Rgb([255, 255, 255]),
        );
    }
    t
}

/// Writes every figure of a study into `OUT/plots/`; returns the files written.
pub fn write_all(out: &Path, results: &StudyResults, renders: &Path) -> Result<Vec<PathBuf>> {
    crate::figure::register();
    let dir = out.join("plots");
    std::fs::create_dir_all(&dir).map_err(|e| AnalysisError::io(&dir, e))?;
    let mut files = Vec::new();
    for method in results.methods {
        let cubes: Vec<&ErrorCube> = results
            .cubes
            .iter()
            .filter(|c| &c.method == method)
            .collect();
        let panels = cubes.len().div_ceil(2) as u32;
        files.extend(png_and_svg!(
            dir,
            format!("error_cube_{method}"),
            (1200, 560 * panels + 100),
            |root| error_cube_figure(&root, method, &cubes)
        ));
    }
    let paper: Vec<String> = results
        .methods
        .iter()
        .filter(|m| super::estimates::is_paper_form(m))
        .cloned()
        .collect();
    // The selection methods choose among the others and do not compete in the final cube.
    let competing: Vec<String> = results
        .methods
        .iter()
        .filter(|m| !crate::methods::is_selection(m))
        .cloned()
        .collect();
    if let Some(mean) = results.cubes.iter().find(|c| c.view.is_none()) {
        let cube_cells = &mean.cells;
        files.extend(png_and_svg!(dir, "final_cube", (900, 700), |root| {
            final_cube_figure(
                &root,
                "Final cube: best paper method per model (mean CEE over views)",
                results.final_paper,
                cube_cells,
                &paper,
            )
        }));
        files.extend(png_and_svg!(dir, "final_cube_all", (900, 700), |root| {
            final_cube_figure(
                &root,
                "Final cube: best of all methods per model",
                results.final_all,
                cube_cells,
                &competing,
            )
        }));
        files.extend(png_and_svg!(
            dir,
            "final_cube_layers",
            (1170, 1040),
            |root| {
                layer_slices(
                    &root,
                    "Final cube by layer: best paper method per model",
                    results.final_paper,
                    &paper,
                )
            }
        ));
    }
    let nrows = results.methods.len().div_ceil(3) as u32;
    files.extend(png_and_svg!(
        dir,
        "cee_by_layer",
        (1200, 340 * nrows + 50),
        |root| { box_plots(&root, results.rows, results.methods) }
    ));
    if !results.selection.is_empty() {
        let panels = results.selection.len() as u32;
        files.extend(png_and_svg!(
            dir,
            "selection",
            (1400, 420 * panels + 50),
            |root| { selection_figure(&root, results.selection) }
        ));
    }
    let sheet = dir.join("contact_sheet.png");
    contact_sheet(
        &sheet,
        results.rows,
        results.methods,
        results.views,
        renders,
    )?;
    files.push(sheet);
    Ok(files)
}

/// One panel of the sweep figure: the methods' CEE against the swept value in one layer.
fn sweep_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    res: &SweepResults,
    layer: Option<u8>,
    y: (f64, f64),
) -> DrawResult<DB> {
    let p = res.sweep.parameter;
    let mut values: Vec<(f64, &str)> = Vec::new();
    for pt in res.points {
        if !values.iter().any(|(_, l)| *l == pt.label) {
            values.push((pt.value, &pt.label));
        }
    }
    let (x0, x1) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (v, _)| {
            (a.min(*v), b.max(*v))
        });
    let pad = ((x1 - x0) * 0.04).max(if p.categorical() { 0.4 } else { 0.5 });
    let caption = match layer {
        Some(l) => format!("layer {l}"),
        None => "all layers".into(),
    };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d((x0 - pad)..(x1 + pad), (y.0..y.1).log_scale())?;
    let labels: Vec<(f64, String)> = values.iter().map(|(v, l)| (*v, l.to_string())).collect();
    let categorical = p.categorical();
    let fmt = move |x: &f64| -> String {
        if categorical {
            labels
                .iter()
                .find(|(v, _)| (v - x).abs() < 1e-9)
                .map(|(_, l)| l.clone())
                .unwrap_or_default()
        } else {
            format!("{x}")
        }
    };
    chart
        .configure_mesh()
        .x_labels(if categorical { values.len() * 2 + 1 } else { 8 })
        .x_label_formatter(&fmt)
        .y_label_formatter(&|v| format!("{v}"))
        .x_desc(p.label())
        .y_desc("CEE (% of the apparent radius)")
        .label_style(("sans-serif", 12))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    let clamp = |x: f64| (100.0 * x).clamp(y.0, y.1);
    for (k, m) in res.methods.iter().enumerate() {
        let mut line: Vec<&SummaryRow> = res
            .summary
            .iter()
            .filter(|s| &s.method == m && s.layer == layer)
            .collect();
        // Along the axis, whatever order the spec lists the values in (the first value is the
        // one `sweep_shift.csv` measures from).
        line.sort_by(|a, b| a.value.total_cmp(&b.value));
        let colour = method_colour(k);
        let band: Vec<(f64, f64)> = line
            .iter()
            .filter_map(|s| Some((s.value, clamp(s.p90_rel.or(s.max_rel)?))))
            .chain(
                line.iter()
                    .rev()
                    .filter_map(|s| Some((s.value, clamp(s.p10_rel?)))),
            )
            .collect();
        if band.len() >= 3 {
            chart.draw_series(std::iter::once(Polygon::new(band, colour.mix(0.12))))?;
        }
        let median: Vec<(f64, f64)> = line
            .iter()
            .filter_map(|s| Some((s.value, clamp(s.median_rel?))))
            .collect();
        chart
            .draw_series(LineSeries::new(median.clone(), colour.stroke_width(2)))?
            .label(m.as_str())
            .legend(move |(x, yy)| {
                PathElement::new(vec![(x, yy), (x + 18, yy)], colour.stroke_width(3))
            });
        chart.draw_series(
            median
                .iter()
                .map(|&(x, yy)| Circle::new((x, yy), 3, colour.filled())),
        )?;
    }
    let t = 100.0 * res.sweep.usable_rel;
    chart.draw_series(DashedLineSeries::new(
        vec![(x0 - pad, t), (x1 + pad, t)],
        6,
        4,
        BLACK.stroke_width(1),
    ))?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(200, 200, 200))
        .label_font(("sans-serif", 12))
        .draw()?;
    Ok(())
}

/// The sweep figure: a title and one panel per layer (and all layers).
fn sweep_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    res: &SweepResults,
    panels: &[Option<u8>],
    y: (f64, f64),
    title: &str,
    cols: usize,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (head, rest) = root.split_vertically(40);
    head.titled(title, ("sans-serif", 16))?;
    let nrows = panels.len().div_ceil(cols);
    for (layer, area) in panels.iter().zip(rest.split_evenly((nrows, cols))) {
        sweep_panel(&area, res, *layer, y)?;
    }
    Ok(())
}

/// Writes the sweep figure (`plots/sweep_<parameter>.png/svg`) into `out`.
pub fn write_sweep(out: &Path, res: &SweepResults) -> Result<Vec<PathBuf>> {
    crate::figure::register();
    let dir = out.join("plots");
    std::fs::create_dir_all(&dir).map_err(|e| AnalysisError::io(&dir, e))?;
    let mut panels: Vec<Option<u8>> = res.layers.iter().map(|&l| Some(l)).collect();
    if panels.len() > 1 {
        panels.push(None);
    }
    let vals = res
        .summary
        .iter()
        .flat_map(|s| [s.p10_rel, s.median_rel, s.p90_rel])
        .flatten()
        .filter(|x| *x > 0.0)
        .map(|x| 100.0 * x);
    let (lo, hi) = vals.fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
    let t = 100.0 * res.sweep.usable_rel;
    let y = if lo.is_finite() {
        ((lo.min(t) / 2.0).max(1e-4), hi.max(t) * 2.0)
    } else {
        (t / 10.0, t * 10.0)
    };
    let cols = panels.len().clamp(1, 2);
    let nrows = panels.len().div_ceil(cols);
    let p = res.sweep.parameter;
    let title = format!(
        "{}: CEE against {} (line: median; band: 10–90 % over models, views{}; dashed: {} %)",
        res.spec.study.name,
        p.key(),
        if p == super::sweep_spec::Parameter::PhaseDeg {
            ", azimuths"
        } else {
            ""
        },
        t
    );
    let files = png_and_svg!(
        dir,
        format!("sweep_{}", p.key()),
        (560 * cols as u32 + 40, 400 * nrows as u32 + 50),
        |root| sweep_figure(&root, res, &panels, y, &title, cols)
    );
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_clamps() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(2.0), viridis(1.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
    }
}
