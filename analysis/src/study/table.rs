//! The study's results table: one [`Row`] per model × view × method, written as `results.csv`
//! and `results.json`. A method that declined to estimate has its row too, with the refusal's
//! code and message instead of numbers: no row is ever missing.
//!
//! The seconds each method took are not in the results (they differ from run to run, and the
//! results of a study split into shards must equal those of one run byte for byte): they go to
//! `timings.csv` (model, view, method, seconds), and stay in the estimates cache.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::cube::RecordKind;
use super::view::View;
use crate::atomic_write;
use crate::csv::{CsvTable, num, opt_text, plain, text};
use crate::error::{AnalysisError, Result};
use crate::selection::ShapeFeatures;

/// One method's result on one image of the study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// The model's file stem, `l-r-c`.
    pub model: String,
    /// Cube coordinates (layer, row, column).
    pub coords: [u8; 3],
    /// The model's name (a base's body, or `A ⊕ B` with weights).
    pub name: String,
    /// A base model or a morphed intermediate.
    pub kind: RecordKind,
    /// The view.
    pub view: View,
    /// The method's name.
    pub method: String,
    /// Whether the method is the paper's form (else this project's variant).
    pub paper_form: bool,
    /// Estimated centre, image coordinates (docs/conventions.md §1); `None` when refused.
    pub u: Option<f64>,
    /// See `u`.
    pub v: Option<f64>,
    /// The true centre: projection of the centre of mass.
    pub com_u: f64,
    /// See `com_u`.
    pub com_v: f64,
    /// Centre-of-mass error, pixels.
    pub cee_px: Option<f64>,
    /// Centre-of-mass error as a fraction of the apparent radius of the model's bounding
    /// sphere (the same for every model of a study: comparable across framings).
    pub cee_rel: Option<f64>,
    /// Apparent radius the method measured (CLS, EF).
    pub radius_px: Option<f64>,
    /// Range estimated from the measured radius (CLS, EF).
    pub range: Option<f64>,
    /// The true range (camera to centre of mass).
    pub true_range: f64,
    /// Apparent radius of the bounding sphere, pixels.
    pub bounding_radius_px: f64,
    /// Seconds the method took on this image (in `timings.csv` and the estimates cache, not in
    /// `results.csv` / `results.json`).
    #[serde(default)]
    pub seconds: f64,
    /// The refusal's code (`blank`, `border`, `no_limb`, …), when the method declined.
    pub refusal: Option<String>,
    /// The refusal's message.
    pub refusal_message: Option<String>,
    /// For the selection methods (`auto`, `auto-all`): the image's shape features and, once the
    /// study has evaluated it, the method chosen and the cell predicted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub selection: Option<RowSelection>,
}

/// What a selection method's row adds ([`Row::selection`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RowSelection {
    /// The image's shape features (`None`: its body was not found; the row's refusal says why).
    pub features: Option<ShapeFeatures>,
    /// The method chosen for the image, whose estimate the row holds.
    pub chosen_method: Option<String>,
    /// The predicted cube cell, `l-r-c`.
    pub predicted_cell: Option<String>,
    /// The nearest training image, `l-r-c_view`.
    pub nearest: Option<String>,
}

impl Row {
    /// The CSV form of the results: `model,layer,row,column,name,kind,view,method,paper_form,
    /// u,v,com_u,com_v,cee_px,cee_rel,radius_px,range,true_range,bounding_radius_px,refusal,
    /// refusal_message,chosen_method,predicted_cell` (the last two for `auto` and `auto-all`).
    pub fn csv_table() -> CsvTable<'static, Row> {
        CsvTable::new()
            .column("model", |r: &Row| plain(&r.model))
            .column("layer", |r| plain(r.coords[0]))
            .column("row", |r| plain(r.coords[1]))
            .column("column", |r| plain(r.coords[2]))
            .column("name", |r| text(&r.name))
            .column("kind", |r| plain(r.kind.name()))
            .column("view", |r| plain(r.view))
            .column("method", |r| plain(&r.method))
            .column("paper_form", |r| plain(r.paper_form))
            .column("u", |r| num(r.u))
            .column("v", |r| num(r.v))
            .column("com_u", |r| num(Some(r.com_u)))
            .column("com_v", |r| num(Some(r.com_v)))
            .column("cee_px", |r| num(r.cee_px))
            .column("cee_rel", |r| num(r.cee_rel))
            .column("radius_px", |r| num(r.radius_px))
            .column("range", |r| num(r.range))
            .column("true_range", |r| num(Some(r.true_range)))
            .column("bounding_radius_px", |r| num(Some(r.bounding_radius_px)))
            .column("refusal", |r| plain(r.refusal.as_deref().unwrap_or("")))
            .column("refusal_message", |r| {
                opt_text(r.refusal_message.as_deref())
            })
            .column("chosen_method", |r| {
                plain(
                    r.chosen()
                        .map_or("", |s| s.chosen_method.as_deref().unwrap_or("")),
                )
            })
            .column("predicted_cell", |r| {
                plain(
                    r.chosen()
                        .map_or("", |s| s.predicted_cell.as_deref().unwrap_or("")),
                )
            })
    }

    /// The selection record of a selection method's row.
    pub fn chosen(&self) -> Option<&RowSelection> {
        self.selection.as_ref()
    }

    /// The timings' CSV form: `model,view,method,seconds`.
    pub fn timings_table() -> CsvTable<'static, Row> {
        CsvTable::new()
            .column("model", |r: &Row| plain(&r.model))
            .column("view", |r| plain(r.view))
            .column("method", |r| plain(&r.method))
            .column("seconds", |r| format!("{:.6}", r.seconds))
    }
}

/// A row as the results table holds it: every field but the seconds.
pub fn result_value<T: Serialize>(row: &T) -> serde_json::Value {
    let mut v = serde_json::to_value(row).expect("rows serialise");
    if let Some(o) = v.as_object_mut() {
        o.remove("seconds");
    }
    v
}

/// Writes `results.csv` and `results.json` in `dir`.
pub fn write_results(dir: &Path, rows: &[Row]) -> Result<()> {
    atomic_write::text(&dir.join("results.csv"), &Row::csv_table().render(rows))?;
    let values: Vec<serde_json::Value> = rows.iter().map(result_value).collect();
    atomic_write::json(&dir.join("results.json"), &values)
}

/// Writes `timings.csv` in `dir`: the seconds of every method on every image.
pub fn write_timings(dir: &Path, rows: &[Row]) -> Result<()> {
    atomic_write::text(&dir.join("timings.csv"), &Row::timings_table().render(rows))
}

/// Reads the rows of a `results.json`.
pub fn read_results(path: &Path) -> Result<Vec<Row>> {
    let text = std::fs::read_to_string(path).map_err(|e| AnalysisError::io(path, e))?;
    serde_json::from_str(&text)
        .map_err(|e| AnalysisError::Invalid(format!("{}: {e}", path.display())))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn row(coords: [u8; 3], view: View, method: &str, cee: Option<f64>) -> Row {
        Row {
            model: format!("{}-{}-{}", coords[0], coords[1], coords[2]),
            coords,
            name: "Eros".into(),
            kind: RecordKind::Base,
            view,
            method: method.into(),
            paper_form: true,
            u: cee.map(|c| 512.0 + c),
            v: cee.map(|_| 512.0),
            com_u: 512.0,
            com_v: 512.0,
            cee_px: cee,
            cee_rel: cee.map(|c| c / 409.6),
            radius_px: None,
            range: None,
            true_range: 14.3,
            bounding_radius_px: 409.6,
            seconds: 0.01,
            refusal: cee.is_none().then(|| "no_limb".into()),
            refusal_message: cee
                .is_none()
                .then(|| "no usable limb: 3 points, need 6".into()),
            selection: None,
        }
    }

    #[test]
    fn csv_lines_have_every_column_and_quote_text() {
        let table = Row::csv_table();
        let columns = table.header().split(',').count();
        assert_eq!(columns, 23);
        let ok = row([9, 5, 5], View::Z, "cob", Some(1.5));
        assert_eq!(table.line(&ok).split(',').count(), columns);
        let refused = row([9, 5, 5], View::Z, "ef", None);
        let line = table.line(&refused);
        assert!(
            line.ends_with(",no_limb,\"no usable limb: 3 points, need 6\",,"),
            "{line}"
        );
    }

    #[test]
    fn results_round_trip_through_json() {
        let dir = tempfile::tempdir().unwrap();
        let rows = vec![
            row([1, 5, 5], View::X, "cob", Some(0.25)),
            row([1, 5, 5], View::X, "ef", None),
        ];
        write_results(dir.path(), &rows).unwrap();
        let untimed: Vec<Row> = rows
            .iter()
            .map(|r| Row {
                seconds: 0.0,
                ..r.clone()
            })
            .collect();
        assert_eq!(
            read_results(&dir.path().join("results.json")).unwrap(),
            untimed
        );
        let csv = std::fs::read_to_string(dir.path().join("results.csv")).unwrap();
        assert_eq!(csv.lines().count(), 3);
    }
}
