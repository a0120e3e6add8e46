//! The study's evaluation of on-board method selection (`auto`, `auto-all`), once every image's
//! methods have run: each image is judged by a selector trained **without the models derived
//! from that image's base models**, so that no image is judged by what was learnt from itself
//! or from a shape it was made from.
//!
//! The rule, exactly: a base model's bases are itself; a morph's are its two parents (S1 and
//! S2). The selector that judges an image is trained on every image of the study whose model
//! shares no base with the image's model (leave-one-base-out). Judging Bennu's images leaves
//! out Bennu and every morph with Bennu as a parent; judging a morph of Bennu and Ida leaves
//! out both bases and every morph of either.
//!
//! `auto` chooses among the paper's four methods, `auto-all` among every method the study runs
//! (but methods that need the shape model, and the selection methods themselves). The row of a
//! selection method is the chosen method's row on that image, renamed, with the chosen method,
//! the predicted cell and the nearest training image: its CEE is, image by image, the chosen
//! method's. The evaluation compares, per layer and overall, both rules, every fixed method
//! and the oracle (each image's best candidate in hindsight); `selector.json` /
//! `selector-all.json` are the selectors trained on every image, for `analyze --selector`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use serde::Serialize;

use super::cube::CubeReport;
use super::cube::spec::Coord;
use super::estimates::is_paper_form;
use super::spec::{RenderPlan, SelectionPlan, StudySpec};
use super::table::{Row, RowSelection};
use crate::atomic_write;
use crate::csv::{CsvTable, num, plain};
use crate::error::Result;
use crate::methods;
use crate::selection::selector::{best_fixed, cell_name};
use crate::selection::{Choice, Example, FEATURE_NAMES, Rule, Selector, ShapeFeatures, TrainedOn};

/// One selection method's evaluation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SelectionEvaluation {
    /// `auto` or `auto-all`.
    pub method: String,
    /// Its candidates.
    pub candidates: Vec<String>,
    /// The rule its rows use (the spec's).
    pub rule: Rule,
    /// Neighbours of the `neighbours` rule.
    pub k: usize,
    /// The best fixed method over every image (in hindsight).
    pub best_fixed: String,
    /// Images judged (those whose features were measured).
    pub images: usize,
    /// Per group (each layer of the cube, then `all`): each contender's figures.
    pub groups: Vec<GroupScores>,
    /// Predicted layer (columns) against true layer (rows), with the spec's rule: counts.
    pub confusion: Vec<ConfusionRow>,
    /// Images where the rule found no method and used its training set's best fixed method.
    pub fallbacks: usize,
    /// How often each method was chosen, with the spec's rule.
    pub chosen: BTreeMap<String, usize>,
}

/// One group of images and every contender's figures on it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroupScores {
    /// `layer L` for each layer of the cube, or `all`.
    pub group: String,
    /// Images in the group.
    pub images: usize,
    /// `auto (cell)`, `auto (neighbours)`, `oracle`, then every candidate.
    pub scores: Vec<Score>,
}

/// One contender's figures on a group.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Score {
    /// The contender.
    pub name: String,
    /// Mean CEE over the images it estimated, pixels.
    pub mean_px: Option<f64>,
    /// Median CEE, pixels.
    pub median_px: Option<f64>,
    /// Largest CEE, pixels.
    pub max_px: Option<f64>,
    /// Images it declined.
    pub refused: usize,
}

/// One row of the confusion table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ConfusionRow {
    /// The images' true layer.
    pub true_layer: u8,
    /// Counts per predicted layer.
    pub predicted: BTreeMap<u8, usize>,
}

/// The candidates of the selection method `name` among the study's `methods`.
pub fn candidates(name: &str, methods: &[String]) -> Vec<String> {
    methods
        .iter()
        .filter(|m| !methods::is_selection(m) && !methods::uses_shape_model(m))
        .filter(|m| name == "auto-all" || is_paper_form(m))
        .cloned()
        .collect()
}

/// The bases of every model: itself for a base, its two parents for a morph.
fn bases_of(cube: &CubeReport) -> BTreeMap<Coord, BTreeSet<Coord>> {
    cube.models
        .iter()
        .map(|m| {
            let bases = match &m.parents {
                Some(p) => [p.s1_coords, p.s2_coords].into_iter().collect(),
                None => [m.coords].into_iter().collect(),
            };
            (m.coords, bases)
        })
        .collect()
}

/// The image name `l-r-c_view` of a row.
fn image_of(r: &Row) -> String {
    format!("{}_{}", r.model, r.view.name())
}

/// What the rows of one image hold: its selection row's features and every method's CEE.
struct Judged<'a> {
    features: ShapeFeatures,
    coords: Coord,
    example: Example,
    rows: BTreeMap<&'a str, &'a Row>,
}

/// Evaluates the study's selection methods on `rows` (every method's rows of every image),
/// replacing their placeholder rows; writes `selector.json` / `selector-all.json` and
/// `features.csv` in `out`. Returns the rows and one evaluation per selection method.
pub fn evaluate(
    out: &Path,
    spec: &StudySpec,
    plan: &RenderPlan,
    cube: &CubeReport,
    rows: Vec<Row>,
) -> Result<(Vec<Row>, Vec<SelectionEvaluation>)> {
    let methods = &spec.methods.run;
    let selecting: Vec<&String> = methods
        .iter()
        .filter(|m| methods::is_selection(m))
        .collect();
    if selecting.is_empty() {
        return Ok((rows, Vec::new()));
    }
    let bases = bases_of(cube);
    let trained_on = TrainedOn {
        study: spec.study.name.clone(),
        phase_deg: plan.phase_deg,
        resolution: [plan.resolution, plan.resolution],
    };
    let mut by_image: BTreeMap<String, BTreeMap<&str, &Row>> = BTreeMap::new();
    for r in &rows {
        by_image
            .entry(image_of(r))
            .or_default()
            .insert(r.method.as_str(), r);
    }
    write_features(out, &rows)?;
    let mut replaced: BTreeMap<(String, String), Row> = BTreeMap::new();
    let mut evaluations = Vec::new();
    for &name in &selecting {
        let cands = candidates(name, methods);
        if cands.is_empty() {
            continue;
        }
        let judged: Vec<Judged> = by_image
            .iter()
            .filter_map(|(image, rows)| {
                let own = rows.get(name.as_str())?;
                let features = own.selection.as_ref()?.features?;
                Some(Judged {
                    features,
                    coords: own.coords,
                    example: Example {
                        image: image.clone(),
                        coords: own.coords,
                        features,
                        cee_px: cands
                            .iter()
                            .map(|m| (m.clone(), rows.get(m.as_str()).and_then(|r| r.cee_px)))
                            .collect(),
                    },
                    rows: rows.clone(),
                })
            })
            .collect();
        if judged.is_empty() {
            continue;
        }
        let version = |m: &str| methods::entry(m).map_or(0, |e| e.version);
        let all: Vec<Example> = judged.iter().map(|j| j.example.clone()).collect();
        let file = if name == "auto" {
            "selector.json"
        } else {
            "selector-all.json"
        };
        let full = Selector::train(
            all.clone(),
            &cands,
            spec.methods.selection.rule,
            spec.methods.selection.k,
            trained_on.clone(),
            version,
        )?;
        full.save(&out.join(file))?;
        // Leave-one-base-out choices under both rules.
        let mut choices: BTreeMap<Rule, Vec<Option<Choice>>> = BTreeMap::new();
        for j in &judged {
            let mine = bases.get(&j.coords).cloned().unwrap_or_default();
            let training: Vec<Example> = judged
                .iter()
                .filter(|o| bases.get(&o.coords).is_none_or(|b| b.is_disjoint(&mine)))
                .map(|o| o.example.clone())
                .collect();
            let trained = (!training.is_empty())
                .then(|| {
                    Selector::train(
                        training,
                        &cands,
                        Rule::Cell,
                        spec.methods.selection.k,
                        trained_on.clone(),
                        version,
                    )
                })
                .transpose()?;
            for rule in [Rule::Cell, Rule::Neighbours] {
                let choice = trained.as_ref().map(|s| s.choose_by(rule, &j.features));
                choices.entry(rule).or_default().push(choice);
            }
        }
        let rule = spec.methods.selection.rule;
        for (j, choice) in judged.iter().zip(&choices[&rule]) {
            let own = j.rows[name.as_str()];
            let row = match choice {
                Some(c) => {
                    let chosen = j.rows.get(c.method.as_str()).copied();
                    let mut row = chosen.cloned().unwrap_or_else(|| own.clone());
                    row.method = name.clone();
                    row.paper_form = false;
                    row.seconds = own.seconds + chosen.map_or(0.0, |r| r.seconds);
                    row.selection = Some(RowSelection {
                        features: Some(j.features),
                        chosen_method: Some(c.method.clone()),
                        predicted_cell: Some(cell_name(c.predicted_cell)),
                        nearest: Some(c.nearest.clone()),
                    });
                    row
                }
                None => {
                    let mut row = own.clone();
                    row.refusal = Some("no_training".into());
                    row.refusal_message = Some(
                        "no image of the study is free of this image's base models to train on"
                            .into(),
                    );
                    row
                }
            };
            replaced.insert((image_of(own), name.clone()), row);
        }
        evaluations.push(score(
            name,
            &cands,
            rule,
            spec.methods.selection,
            &judged,
            &choices,
            &all,
        ));
    }
    let rows = rows
        .into_iter()
        .map(|r| {
            replaced
                .remove(&(image_of(&r), r.method.clone()))
                .unwrap_or(r)
        })
        .collect();
    Ok((rows, evaluations))
}

/// The figures of one selection method.
fn score(
    name: &str,
    cands: &[String],
    rule: Rule,
    plan: SelectionPlan,
    judged: &[Judged],
    choices: &BTreeMap<Rule, Vec<Option<Choice>>>,
    all: &[Example],
) -> SelectionEvaluation {
    let cee_of = |j: &Judged, m: &str| j.example.cee_px.get(m).copied().flatten();
    let layers: BTreeSet<u8> = judged.iter().map(|j| j.coords[0]).collect();
    let groups = layers
        .iter()
        .map(|&l| (format!("layer {l}"), Some(l)))
        .chain([("all".to_string(), None)])
        .map(|(label, layer)| {
            let members: Vec<usize> = (0..judged.len())
                .filter(|&k| layer.is_none_or(|l| judged[k].coords[0] == l))
                .collect();
            let mut scores = Vec::new();
            for r in [Rule::Cell, Rule::Neighbours] {
                let cees = members.iter().map(|&k| {
                    choices[&r][k]
                        .as_ref()
                        .and_then(|c| cee_of(&judged[k], &c.method))
                });
                scores.push(summarise(&format!("{name} ({})", r.name()), cees));
            }
            let oracle = members.iter().map(|&k| {
                cands
                    .iter()
                    .filter_map(|m| cee_of(&judged[k], m))
                    .reduce(f64::min)
            });
            scores.push(summarise("oracle", oracle));
            for m in cands {
                scores.push(summarise(m, members.iter().map(|&k| cee_of(&judged[k], m))));
            }
            GroupScores {
                group: label,
                images: members.len(),
                scores,
            }
        })
        .filter(|g| g.images > 0)
        .collect();
    let mut confusion: BTreeMap<u8, BTreeMap<u8, usize>> = BTreeMap::new();
    let mut chosen: BTreeMap<String, usize> = BTreeMap::new();
    let mut fallbacks = 0;
    for (j, c) in judged.iter().zip(&choices[&rule]) {
        if let Some(c) = c {
            *confusion
                .entry(j.coords[0])
                .or_default()
                .entry(c.predicted_cell[0])
                .or_default() += 1;
            *chosen.entry(c.method.clone()).or_default() += 1;
            fallbacks += usize::from(c.fallback);
        }
    }
    SelectionEvaluation {
        method: name.into(),
        candidates: cands.to_vec(),
        rule,
        k: plan.k,
        best_fixed: best_fixed(all, cands),
        images: judged.len(),
        groups,
        confusion: confusion
            .into_iter()
            .map(|(true_layer, predicted)| ConfusionRow {
                true_layer,
                predicted,
            })
            .collect(),
        fallbacks,
        chosen,
    }
}

/// Mean, median, largest and refusals of a contender's CEEs (`None`: declined).
fn summarise(name: &str, cees: impl Iterator<Item = Option<f64>>) -> Score {
    let mut refused = 0;
    let mut values = Vec::new();
    for c in cees {
        match c {
            Some(v) => values.push(v),
            None => refused += 1,
        }
    }
    let mean = (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64);
    let max = values.iter().copied().reduce(f64::max);
    Score {
        name: name.into(),
        mean_px: mean,
        median_px: crate::stats::median(&mut values),
        max_px: max,
        refused,
    }
}

/// `features.csv`: one row per image with measured features (`model, view, layer, row, column`
/// and each feature of [`FEATURE_NAMES`]).
fn write_features(out: &Path, rows: &[Row]) -> Result<()> {
    let mut seen = BTreeSet::new();
    let images: Vec<(&Row, ShapeFeatures)> = rows
        .iter()
        .filter_map(|r| Some((r, r.selection.as_ref()?.features?)))
        .filter(|(r, _)| seen.insert(image_of(r)))
        .collect();
    let mut table: CsvTable<(&Row, ShapeFeatures)> = CsvTable::new()
        .column("model", |(r, _): &(&Row, ShapeFeatures)| plain(&r.model))
        .column("view", |(r, _)| plain(r.view))
        .column("layer", |(r, _)| plain(r.coords[0]))
        .column("row", |(r, _)| plain(r.coords[1]))
        .column("column", |(r, _)| plain(r.coords[2]));
    for (k, name) in FEATURE_NAMES.iter().enumerate() {
        table = table.column(*name, move |(_, f)| num(Some(f.values()[k])));
    }
    atomic_write::text(&out.join("features.csv"), &table.render(&images))
}
