//! The error cubes and final cubes as CSV tables (the JSON forms are written by `run`):
//! `error_cubes.csv` (long form: one line per method × view × model) and `final_cube.csv`
//! (one line per model: the best paper method, the best of all methods, every mean).

use std::fmt::Write as _;
use std::path::Path;

use super::cubes::{ErrorCube, FinalCell};
use super::sweep_results::{SweepResults, layer_name};
use super::table::{CSV_HEADER, csv_field, num, result_value, write_json, write_text};
use crate::error::Result;

/// Writes `error_cubes.csv` and `final_cube.csv` into `dir`.
pub fn write_cube_tables(
    dir: &Path,
    cubes: &[ErrorCube],
    final_paper: &[FinalCell],
    final_all: &[FinalCell],
    methods: &[String],
) -> Result<()> {
    let mut csv = String::from("method,view,layer,row,column,model,name,cee_px,cee_rel,refusal\n");
    for cube in cubes {
        for c in &cube.cells {
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{},{},{},{}",
                cube.method,
                cube.view_name(),
                c.coords[0],
                c.coords[1],
                c.coords[2],
                c.model,
                csv_field(&c.name),
                num(c.cee_px),
                num(c.cee_rel),
                c.refusal.as_deref().unwrap_or("")
            );
        }
    }
    write_text(&dir.join("error_cubes.csv"), &csv)?;

    let mut csv = String::from(
        "layer,row,column,model,name,best_paper,best_paper_cee_px,second_paper,margin_paper_px,\
         best_all,best_all_cee_px,second_all,margin_all_px",
    );
    for m in methods {
        let _ = write!(csv, ",mean_{m}_px");
    }
    csv.push('\n');
    for (p, a) in final_paper.iter().zip(final_all) {
        let _ = write!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            p.coords[0],
            p.coords[1],
            p.coords[2],
            p.model,
            csv_field(&p.name),
            p.best.as_deref().unwrap_or(""),
            num(p.best_cee_px),
            p.second.as_deref().unwrap_or(""),
            num(p.margin_px),
            a.best.as_deref().unwrap_or(""),
            num(a.best_cee_px),
            a.second.as_deref().unwrap_or(""),
            num(a.margin_px),
        );
        for m in methods {
            let _ = write!(csv, ",{}", num(a.means.get(m).copied().flatten()));
        }
        csv.push('\n');
    }
    write_text(&dir.join("final_cube.csv"), &csv)
}

/// Writes `results.csv/json`, `timings.csv`, `sweep_summary.csv`, `sweep_shift.csv` and
/// `usable.csv` into `out`.
pub(crate) fn write_sweep_tables(out: &Path, res: &SweepResults) -> Result<()> {
    let mut csv = format!("parameter,value,value_label,azimuth_deg,{CSV_HEADER}\n");
    let mut timings = String::from("parameter,value_label,azimuth_deg,model,view,method,seconds\n");
    for r in res.rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{}",
            r.parameter,
            r.value,
            csv_field(&r.value_label),
            r.azimuth_deg,
            r.row.csv_line()
        );
        let _ = writeln!(
            timings,
            "{},{},{},{},{},{},{:.6}",
            r.parameter,
            csv_field(&r.value_label),
            r.azimuth_deg,
            r.row.model,
            r.row.view,
            r.row.method,
            r.row.seconds
        );
    }
    write_text(&out.join("results.csv"), &csv)?;
    write_text(&out.join("timings.csv"), &timings)?;
    let values: Vec<serde_json::Value> = res.rows.iter().map(result_value).collect();
    write_json(&out.join("results.json"), &values)?;

    let mut csv = String::from(
        "parameter,value,value_label,method,layer,images,estimates,median_cee_px,median_cee_rel,\
         p10_cee_rel,p90_cee_rel,max_cee_rel,usable\n",
    );
    for s in res.summary {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            res.sweep.parameter.key(),
            s.value,
            csv_field(&s.value_label),
            s.method,
            layer_name(s.layer),
            s.images,
            s.estimates,
            num(s.median_px),
            num(s.median_rel),
            num(s.p10_rel),
            num(s.p90_rel),
            num(s.max_rel),
            s.usable
        );
    }
    write_text(&out.join("sweep_summary.csv"), &csv)?;
    let mut csv = String::from(
        "parameter,value,value_label,method,images,refusals_changed,median_cee_change_px,\
         max_cee_change_px,median_move_px,max_move_px\n",
    );
    for s in res.shifts {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{}",
            res.sweep.parameter.key(),
            s.value,
            csv_field(&s.value_label),
            s.method,
            s.images,
            s.refusals_changed,
            num(s.median_cee_change_px),
            num(s.max_cee_change_px),
            num(s.median_move_px),
            num(s.max_move_px)
        );
    }
    write_text(&out.join("sweep_shift.csv"), &csv)?;
    let mut csv =
        String::from("parameter,method,layer,usable_rel,last_usable,first_unusable,usable_at\n");
    for u in res.usable {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{}",
            res.sweep.parameter.key(),
            u.method,
            layer_name(u.layer),
            res.sweep.usable_rel,
            csv_field(u.last_usable.as_deref().unwrap_or("")),
            csv_field(u.first_unusable.as_deref().unwrap_or("")),
            csv_field(&u.usable_at.join(" "))
        );
    }
    write_text(&out.join("usable.csv"), &csv)
}
