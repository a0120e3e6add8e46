//! The error cubes and final cubes as CSV tables (the JSON forms are written by `run`):
//! `error_cubes.csv` (long form: one line per method × view × model) and `final_cube.csv`
//! (one line per model: the best paper method, the best of all methods, every mean).

use std::fmt::Write as _;
use std::path::Path;

use super::cubes::{ErrorCube, FinalCell};
use super::table::{csv_field, num, write_text};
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
