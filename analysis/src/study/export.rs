//! The error cubes and final cubes as CSV tables (the JSON forms are written by `run`):
//! `error_cubes.csv` (long form: one line per method × view × model) and `final_cube.csv`
//! (one line per model: the best paper method, the best of all methods, every mean).

use std::path::Path;

use super::error_cubes::{CubeCell, ErrorCube, FinalCell};
use super::sweep_results::{ShiftRow, SummaryRow, SweepResults, SweepRow, Usability, layer_name};
use super::table::{Row, result_value};
use crate::atomic_write;
use crate::csv::{CsvTable, num, opt_text, plain, text};
use crate::error::Result;

/// Writes `error_cubes.csv` and `final_cube.csv` into `dir`.
pub fn write_cube_tables(
    dir: &Path,
    cubes: &[ErrorCube],
    final_paper: &[FinalCell],
    final_all: &[FinalCell],
    methods: &[String],
) -> Result<()> {
    let cells: Vec<(&ErrorCube, &CubeCell)> = cubes
        .iter()
        .flat_map(|cube| cube.cells.iter().map(move |c| (cube, c)))
        .collect();
    let error_cubes = CsvTable::new()
        .column("method", |(cube, _): &(&ErrorCube, &CubeCell)| {
            plain(&cube.method)
        })
        .column("view", |(cube, _)| plain(cube.view_name()))
        .column("layer", |(_, c)| plain(c.coords[0]))
        .column("row", |(_, c)| plain(c.coords[1]))
        .column("column", |(_, c)| plain(c.coords[2]))
        .column("model", |(_, c)| plain(&c.model))
        .column("name", |(_, c)| text(&c.name))
        .column("cee_px", |(_, c)| num(c.cee_px))
        .column("cee_rel", |(_, c)| num(c.cee_rel))
        .column("refusal", |(_, c)| {
            plain(c.refusal.as_deref().unwrap_or(""))
        });
    atomic_write::text(&dir.join("error_cubes.csv"), &error_cubes.render(&cells))?;

    let pairs: Vec<(&FinalCell, &FinalCell)> = final_paper.iter().zip(final_all).collect();
    let best = |s: &Option<String>| plain(s.as_deref().unwrap_or(""));
    let mut final_cube = CsvTable::new()
        .column("layer", |(p, _): &(&FinalCell, &FinalCell)| {
            plain(p.coords[0])
        })
        .column("row", |(p, _)| plain(p.coords[1]))
        .column("column", |(p, _)| plain(p.coords[2]))
        .column("model", |(p, _)| plain(&p.model))
        .column("name", |(p, _)| text(&p.name))
        .column("best_paper", move |(p, _)| best(&p.best))
        .column("best_paper_cee_px", |(p, _)| num(p.best_cee_px))
        .column("second_paper", move |(p, _)| best(&p.second))
        .column("margin_paper_px", |(p, _)| num(p.margin_px))
        .column("best_all", move |(_, a)| best(&a.best))
        .column("best_all_cee_px", |(_, a)| num(a.best_cee_px))
        .column("second_all", move |(_, a)| best(&a.second))
        .column("margin_all_px", |(_, a)| num(a.margin_px));
    for m in methods {
        final_cube = final_cube.column(format!("mean_{m}_px"), move |(_, a)| {
            num(a.means.get(m).copied().flatten())
        });
    }
    atomic_write::text(&dir.join("final_cube.csv"), &final_cube.render(&pairs))
}

/// Writes `results.csv/json`, `timings.csv`, `sweep_summary.csv`, `sweep_shift.csv` and
/// `usable.csv` into `out`.
pub(crate) fn write_sweep_tables(out: &Path, res: &SweepResults) -> Result<()> {
    let point = || {
        CsvTable::new()
            .column("parameter", |r: &SweepRow| plain(&r.parameter))
            .column("value", |r| plain(r.value))
            .column("value_label", |r| text(&r.value_label))
            .column("azimuth_deg", |r| plain(r.azimuth_deg))
    };
    let results = point().columns_of(Row::csv_table(), |r: &SweepRow| &r.row);
    atomic_write::text(&out.join("results.csv"), &results.render(res.rows))?;
    let timings = CsvTable::new()
        .column("parameter", |r: &SweepRow| plain(&r.parameter))
        .column("value_label", |r| text(&r.value_label))
        .column("azimuth_deg", |r| plain(r.azimuth_deg))
        .columns_of(Row::timings_table(), |r: &SweepRow| &r.row);
    atomic_write::text(&out.join("timings.csv"), &timings.render(res.rows))?;
    let values: Vec<serde_json::Value> = res.rows.iter().map(result_value).collect();
    atomic_write::json(&out.join("results.json"), &values)?;

    let parameter = res.sweep.parameter.key();
    let summary = CsvTable::new()
        .column("parameter", move |_: &SummaryRow| plain(parameter))
        .column("value", |s| plain(s.value))
        .column("value_label", |s| text(&s.value_label))
        .column("method", |s| plain(&s.method))
        .column("layer", |s| plain(layer_name(s.layer)))
        .column("images", |s| plain(s.images))
        .column("estimates", |s| plain(s.estimates))
        .column("median_cee_px", |s| num(s.median_px))
        .column("median_cee_rel", |s| num(s.median_rel))
        .column("p10_cee_rel", |s| num(s.p10_rel))
        .column("p90_cee_rel", |s| num(s.p90_rel))
        .column("max_cee_rel", |s| num(s.max_rel))
        .column("usable", |s| plain(s.usable));
    atomic_write::text(&out.join("sweep_summary.csv"), &summary.render(res.summary))?;
    let shift = CsvTable::new()
        .column("parameter", move |_: &ShiftRow| plain(parameter))
        .column("value", |s| plain(s.value))
        .column("value_label", |s| text(&s.value_label))
        .column("method", |s| plain(&s.method))
        .column("images", |s| plain(s.images))
        .column("refusals_changed", |s| plain(s.refusals_changed))
        .column("median_cee_change_px", |s| num(s.median_cee_change_px))
        .column("max_cee_change_px", |s| num(s.max_cee_change_px))
        .column("median_move_px", |s| num(s.median_move_px))
        .column("max_move_px", |s| num(s.max_move_px));
    atomic_write::text(&out.join("sweep_shift.csv"), &shift.render(res.shifts))?;
    let usable_rel = res.sweep.usable_rel;
    let usable = CsvTable::new()
        .column("parameter", move |_: &Usability| plain(parameter))
        .column("method", |u| plain(&u.method))
        .column("layer", |u| plain(layer_name(u.layer)))
        .column("usable_rel", move |_| plain(usable_rel))
        .column("last_usable", |u| opt_text(u.last_usable.as_deref()))
        .column("first_unusable", |u| opt_text(u.first_unusable.as_deref()))
        .column("usable_at", |u| text(&u.usable_at.join(" ")));
    atomic_write::text(&out.join("usable.csv"), &usable.render(res.usable))
}
