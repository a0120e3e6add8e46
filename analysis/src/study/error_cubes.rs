//! Aggregates of the results table: error cubes, the final cube and per-method statistics.
//!
//! - **Error cube** of a method and view: the CEE of every model at its cube coordinates; the
//!   *mean* error cube averages the views. A model whose method declined on any view has no mean
//!   (the refusal is what the cube shows there, not a partial average).
//! - **Final cube**: per model, the method with the smallest mean CEE among the candidates, and
//!   the margin to the second best (the paper's "best method per shape"). Methods with no mean
//!   on a model do not compete there; a model where none has one has no best method.

use std::collections::BTreeMap;

use serde::Serialize;

use super::table::Row;
use super::view::View;
pub use crate::stats::median;

/// One cell of an error cube.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CubeCell {
    /// Cube coordinates.
    pub coords: [u8; 3],
    /// `l-r-c`.
    pub model: String,
    /// The model's name.
    pub name: String,
    /// CEE in pixels (the mean over views for the mean cube); `None` where refused.
    pub cee_px: Option<f64>,
    /// CEE as a fraction of the bounding radius in pixels.
    pub cee_rel: Option<f64>,
    /// The refusal code where there is no number (the first view's refusal for the mean).
    pub refusal: Option<String>,
}

/// The error cube of one method and view (`view = None`: the mean over the study's views).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ErrorCube {
    /// The method.
    pub method: String,
    /// The view, or `None` for the mean over views.
    pub view: Option<View>,
    /// One cell per model, in coordinate order.
    pub cells: Vec<CubeCell>,
}

impl ErrorCube {
    /// `x`, `y`, `z` or `mean`.
    pub fn view_name(&self) -> &'static str {
        self.view.map_or("mean", View::name)
    }

    /// The largest CEE in the cube (pixels), if any.
    pub fn max_cee(&self) -> Option<f64> {
        self.cells.iter().filter_map(|c| c.cee_px).reduce(f64::max)
    }
}

/// Groups rows by (model coordinates) keeping the coordinate order.
fn models(rows: &[Row]) -> Vec<([u8; 3], String, String)> {
    let mut seen: BTreeMap<[u8; 3], (String, String)> = BTreeMap::new();
    for r in rows {
        seen.entry(r.coords)
            .or_insert_with(|| (r.model.clone(), r.name.clone()));
    }
    seen.into_iter().map(|(c, (m, n))| (c, m, n)).collect()
}

/// The mean CEE (pixels, relative) of `method` on the model at `coords` over `views`, or the
/// first refusal.
fn mean_over_views(
    rows: &[Row],
    coords: [u8; 3],
    method: &str,
    views: &[View],
) -> (Option<f64>, Option<f64>, Option<String>) {
    let mut sum = (0.0, 0.0);
    for &view in views {
        let row = rows
            .iter()
            .find(|r| r.coords == coords && r.method == method && r.view == view);
        match row {
            Some(Row {
                cee_px: Some(px),
                cee_rel: Some(rel),
                ..
            }) => {
                sum.0 += px;
                sum.1 += rel;
            }
            Some(r) => return (None, None, r.refusal.clone()),
            None => return (None, None, Some("missing".into())),
        }
    }
    let n = views.len() as f64;
    (Some(sum.0 / n), Some(sum.1 / n), None)
}

/// Every error cube: per method, one per view and the mean over `views`.
pub fn error_cubes(rows: &[Row], methods: &[String], views: &[View]) -> Vec<ErrorCube> {
    let models = models(rows);
    let mut out = Vec::new();
    for method in methods {
        for view in views.iter().map(|&v| Some(v)).chain([None]) {
            let cells = models
                .iter()
                .map(|(coords, model, name)| {
                    let (cee_px, cee_rel, refusal) = match view {
                        Some(v) => mean_over_views(rows, *coords, method, &[v]),
                        None => mean_over_views(rows, *coords, method, views),
                    };
                    CubeCell {
                        coords: *coords,
                        model: model.clone(),
                        name: name.clone(),
                        cee_px,
                        cee_rel,
                        refusal,
                    }
                })
                .collect();
            out.push(ErrorCube {
                method: method.clone(),
                view,
                cells,
            });
        }
    }
    out
}

/// One model of the final cube.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FinalCell {
    /// Cube coordinates.
    pub coords: [u8; 3],
    /// `l-r-c`.
    pub model: String,
    /// The model's name.
    pub name: String,
    /// The method with the smallest mean CEE, if any method has one.
    pub best: Option<String>,
    /// Its mean CEE, pixels.
    pub best_cee_px: Option<f64>,
    /// The runner-up.
    pub second: Option<String>,
    /// Runner-up's mean CEE minus the best's, pixels.
    pub margin_px: Option<f64>,
    /// Every candidate's mean CEE (pixels), `None` where it has none.
    pub means: BTreeMap<String, Option<f64>>,
}

/// The final cube over `candidates`, from the mean error cubes in `cubes`.
pub fn final_cube(cubes: &[ErrorCube], candidates: &[String]) -> Vec<FinalCell> {
    let means: Vec<&ErrorCube> = candidates
        .iter()
        .filter_map(|m| cubes.iter().find(|c| &c.method == m && c.view.is_none()))
        .collect();
    let Some(first) = means.first() else {
        return Vec::new();
    };
    first
        .cells
        .iter()
        .enumerate()
        .map(|(k, cell)| {
            let mut scored: Vec<(f64, &str)> = means
                .iter()
                .filter_map(|c| c.cells[k].cee_px.map(|e| (e, c.method.as_str())))
                .collect();
            // Ties go to the method listed first (stable sort).
            scored.sort_by(|a, b| a.0.total_cmp(&b.0));
            FinalCell {
                coords: cell.coords,
                model: cell.model.clone(),
                name: cell.name.clone(),
                best: scored.first().map(|s| s.1.to_string()),
                best_cee_px: scored.first().map(|s| s.0),
                second: scored.get(1).map(|s| s.1.to_string()),
                margin_px: (scored.len() > 1).then(|| scored[1].0 - scored[0].0),
                means: means
                    .iter()
                    .map(|c| (c.method.clone(), c.cells[k].cee_px))
                    .collect(),
            }
        })
        .collect()
}

/// Summary statistics of one method over every image (each view of each model).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MethodStats {
    /// The method.
    pub method: String,
    /// The paper's form or this project's variant.
    pub paper_form: bool,
    /// Images with an estimate.
    pub estimated: usize,
    /// Images the method declined, by refusal code.
    pub refused: BTreeMap<String, usize>,
    /// Largest CEE, pixels.
    pub max_px: Option<f64>,
    /// Where the largest CEE is: model, name and view.
    pub max_at: Option<(String, String, View)>,
    /// Mean CEE, pixels.
    pub mean_px: Option<f64>,
    /// Median CEE, pixels.
    pub median_px: Option<f64>,
    /// Largest, mean and median CEE as fractions of the bounding radius.
    pub max_rel: Option<f64>,
    /// See `max_rel`.
    pub mean_rel: Option<f64>,
    /// See `max_rel`.
    pub median_rel: Option<f64>,
}

/// Statistics of `method` over `rows` (optionally only those `keep` accepts).
pub fn method_stats(rows: &[Row], method: &str, keep: impl Fn(&Row) -> bool) -> MethodStats {
    let mine: Vec<&Row> = rows
        .iter()
        .filter(|r| r.method == method && keep(r))
        .collect();
    let mut refused = BTreeMap::new();
    for r in &mine {
        if let Some(code) = &r.refusal {
            *refused.entry(code.clone()).or_insert(0) += 1;
        }
    }
    let ok: Vec<&&Row> = mine.iter().filter(|r| r.cee_px.is_some()).collect();
    let mut px: Vec<f64> = ok.iter().filter_map(|r| r.cee_px).collect();
    let mut rel: Vec<f64> = ok.iter().filter_map(|r| r.cee_rel).collect();
    let worst = ok
        .iter()
        .max_by(|a, b| a.cee_px.unwrap().total_cmp(&b.cee_px.unwrap()));
    let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    MethodStats {
        method: method.to_string(),
        paper_form: mine.first().is_some_and(|r| r.paper_form),
        estimated: ok.len(),
        refused,
        max_px: worst.and_then(|r| r.cee_px),
        max_at: worst.map(|r| (r.model.clone(), r.name.clone(), r.view)),
        mean_px: mean(&px),
        median_px: median(&mut px),
        max_rel: rel.iter().copied().reduce(f64::max),
        mean_rel: mean(&rel),
        median_rel: median(&mut rel),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::table::tests::row;

    fn rows() -> Vec<Row> {
        let mut rows = Vec::new();
        for (coords, cob, ef) in [
            ([1, 5, 5], [1.0, 2.0, 3.0], [0.5, 0.5, 0.5]),
            ([9, 5, 5], [4.0, 4.0, 4.0], [9.0, f64::NAN, 1.0]),
        ] {
            for (k, view) in View::ALL.into_iter().enumerate() {
                rows.push(row(coords, view, "cob", Some(cob[k])));
                let e = (!ef[k].is_nan()).then_some(ef[k]);
                rows.push(row(coords, view, "ef", e));
            }
        }
        rows
    }

    #[test]
    fn mean_cube_averages_views_and_keeps_refusals() {
        let methods = vec!["cob".to_string(), "ef".to_string()];
        let cubes = error_cubes(&rows(), &methods, &View::ALL);
        assert_eq!(cubes.len(), 8);
        let cob_mean = cubes
            .iter()
            .find(|c| c.method == "cob" && c.view.is_none())
            .unwrap();
        assert_eq!(cob_mean.cells[0].cee_px, Some(2.0));
        let ef_mean = cubes
            .iter()
            .find(|c| c.method == "ef" && c.view.is_none())
            .unwrap();
        assert_eq!(ef_mean.cells[1].cee_px, None);
        assert_eq!(ef_mean.cells[1].refusal.as_deref(), Some("no_limb"));
        let ef_y = cubes
            .iter()
            .find(|c| c.method == "ef" && c.view == Some(View::Y))
            .unwrap();
        assert_eq!(ef_y.max_cee(), Some(0.5));
    }

    #[test]
    fn final_cube_is_the_argmin_of_the_means() {
        let methods = vec!["cob".to_string(), "ef".to_string()];
        let cubes = error_cubes(&rows(), &methods, &View::ALL);
        let fin = final_cube(&cubes, &methods);
        assert_eq!(fin[0].best.as_deref(), Some("ef"));
        assert_eq!(fin[0].second.as_deref(), Some("cob"));
        assert_eq!(fin[0].margin_px, Some(1.5));
        // EF refused a view of 9-5-5: only CoB competes there.
        assert_eq!(fin[1].best.as_deref(), Some("cob"));
        assert_eq!(fin[1].second, None);
        assert_eq!(fin[1].margin_px, None);
    }

    #[test]
    fn stats_find_the_worst_image() {
        let s = method_stats(&rows(), "ef", |_| true);
        assert_eq!(s.estimated, 5);
        assert_eq!(s.refused.get("no_limb"), Some(&1));
        assert_eq!(s.max_px, Some(9.0));
        assert_eq!(s.max_at.as_ref().unwrap().0, "9-5-5");
        assert_eq!(s.median_px, Some(0.5));
        assert_eq!(median(&mut [3.0, 1.0, 2.0, 10.0]), Some(2.5));
    }
}
