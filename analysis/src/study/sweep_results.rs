//! What a sweep found: its rows (the point, then `study run`'s row), the summary per value,
//! method and layer, the shifts between values, and where each method stops being usable.

use serde::{Deserialize, Serialize};

use super::outcome::Timings;
use super::spec::StudySpec;
use super::sweep_spec::{SweepPoint, SweepSpec};
use super::table::Row;
use super::view::View;
use crate::stats::quantile;

/// A results row of a sweep: the point, then `study run`'s row.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    /// The swept setting.
    pub parameter: String,
    /// The value's position on the axis.
    pub value: f64,
    /// The value as text.
    pub value_label: String,
    /// The Sun azimuth, degrees.
    pub azimuth_deg: f64,
    /// The row.
    #[serde(flatten)]
    pub row: Row,
}

/// What the sweep's tables, plots and report are made from.
pub struct SweepResults<'a> {
    /// The spec.
    pub spec: &'a StudySpec,
    /// The sweep.
    pub sweep: &'a SweepSpec,
    /// Its points.
    pub points: &'a [SweepPoint],
    /// Every row.
    pub rows: &'a [SweepRow],
    /// The summary.
    pub summary: &'a [SummaryRow],
    /// Usability per method and layer.
    pub usable: &'a [Usability],
    /// How far each value moves the estimates from the first value's.
    pub shifts: &'a [ShiftRow],
    /// The methods, in order.
    pub methods: &'a [String],
    /// The models' layers, ascending.
    pub layers: &'a [u8],
    /// The views.
    pub views: &'a [View],
    /// Models in the sweep.
    pub models: usize,
    /// Failed images.
    pub failures: &'a [(String, String)],
    /// Stage times.
    pub timings: Timings,
    /// `--quick`.
    pub quick: bool,
}

/// One line of `sweep_summary.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SummaryRow {
    /// The value's position on the axis.
    pub value: f64,
    /// The value as text.
    pub value_label: String,
    /// The method.
    pub method: String,
    /// The layer, or `None` for all layers.
    pub layer: Option<u8>,
    /// Images (models × views × azimuths).
    pub images: usize,
    /// Of which estimated.
    pub estimates: usize,
    /// Median CEE, px.
    pub median_px: Option<f64>,
    /// Median CEE as a fraction of the apparent radius.
    pub median_rel: Option<f64>,
    /// 10th percentile of the relative CEE.
    pub p10_rel: Option<f64>,
    /// 90th percentile of the relative CEE (refusals count as infinite).
    pub p90_rel: Option<f64>,
    /// Largest relative CEE.
    pub max_rel: Option<f64>,
    /// Whether 90 % of the images give a CEE within `usable_rel` of the radius.
    pub usable: bool,
}

/// One line of `sweep_shift.csv`: how far one value moves one method's estimates from those
/// at the sweep's first value, image by image (the same model, view and azimuth).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ShiftRow {
    /// The value's position on the axis.
    pub value: f64,
    /// The value as text.
    pub value_label: String,
    /// The method.
    pub method: String,
    /// Images estimated at both values.
    pub images: usize,
    /// Images estimated at one value and refused at the other.
    pub refusals_changed: usize,
    /// Median `|CEE − CEE(first value)|`, px.
    pub median_cee_change_px: Option<f64>,
    /// Largest `|CEE − CEE(first value)|`, px.
    pub max_cee_change_px: Option<f64>,
    /// Median distance between the two estimates, px.
    pub median_move_px: Option<f64>,
    /// Largest distance between the two estimates, px.
    pub max_move_px: Option<f64>,
}

/// The sweep's values, each once (a value has one point per Sun azimuth), in order: label and
/// position on the axis.
pub(crate) fn distinct_values(points: &[SweepPoint]) -> Vec<(&str, f64)> {
    let mut values: Vec<(&str, f64)> = Vec::new();
    for p in points {
        if !values.iter().any(|(l, _)| *l == p.label) {
            values.push((&p.label, p.value));
        }
    }
    values
}

/// Per value (in order) and method, how far the estimates moved from the first value's
/// ([`ShiftRow`]): what a setting changes image by image, which medians over images hide
/// (a sampling sweep's question: is the study's sampling converged?).
pub fn shifts(rows: &[SweepRow], points: &[SweepPoint], methods: &[String]) -> Vec<ShiftRow> {
    let Some(first) = points.first().map(|p| p.label.as_str()) else {
        return Vec::new();
    };
    let labels = distinct_values(points);
    let key = |r: &SweepRow| (r.row.coords, r.row.view, r.azimuth_deg.to_bits());
    let base: std::collections::HashMap<_, &SweepRow> = rows
        .iter()
        .filter(|r| r.value_label == first)
        .map(|r| ((key(r), r.row.method.as_str()), r))
        .collect();
    let mut out = Vec::new();
    for &(label, value) in &labels {
        for m in methods {
            let (mut cee, mut moves, mut images, mut refusals_changed) =
                (Vec::new(), Vec::new(), 0, 0);
            for r in rows
                .iter()
                .filter(|r| r.value_label == label && &r.row.method == m)
            {
                let Some(base) = base.get(&(key(r), m.as_str())) else {
                    continue;
                };
                match (r.row.cee_px, base.row.cee_px) {
                    (Some(a), Some(b)) => {
                        images += 1;
                        cee.push((a - b).abs());
                        if let (Some(u), Some(v), Some(u0), Some(v0)) =
                            (r.row.u, r.row.v, base.row.u, base.row.v)
                        {
                            moves.push((u - u0).hypot(v - v0));
                        }
                    }
                    (None, None) => {}
                    _ => refusals_changed += 1,
                }
            }
            cee.sort_by(f64::total_cmp);
            moves.sort_by(f64::total_cmp);
            out.push(ShiftRow {
                value,
                value_label: label.to_string(),
                method: m.clone(),
                images,
                refusals_changed,
                median_cee_change_px: quantile(&cee, 0.5),
                max_cee_change_px: cee.last().copied(),
                median_move_px: quantile(&moves, 0.5),
                max_move_px: moves.last().copied(),
            });
        }
    }
    out
}

/// Where a method stops being usable, for one layer (or all).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Usability {
    /// The method.
    pub method: String,
    /// The layer, or `None` for all layers.
    pub layer: Option<u8>,
    /// The last value (in the sweep's order) up to which it is usable at every value.
    pub last_usable: Option<String>,
    /// The first value at which it is not.
    pub first_unusable: Option<String>,
    /// Values at which it is usable.
    pub usable_at: Vec<String>,
}

impl Usability {
    /// One sentence: `usable throughout`, `never usable`, `usable up to 40, not from 50`.
    pub fn verdict(&self, unit: &str) -> String {
        match (&self.last_usable, &self.first_unusable) {
            (_, None) => "usable throughout".into(),
            (None, Some(f)) => {
                if self.usable_at.is_empty() {
                    "usable at no value".into()
                } else {
                    format!(
                        "not usable at {f}{unit}; usable at {}",
                        self.usable_at.join(", ")
                    )
                }
            }
            (Some(l), Some(f)) => format!("usable up to {l}{unit}, not from {f}{unit}"),
        }
    }
}

/// The summary: per value (in order), method and layer (then all layers).
pub fn summarise(
    rows: &[SweepRow],
    points: &[SweepPoint],
    methods: &[String],
    layers: &[u8],
    usable_rel: f64,
) -> Vec<SummaryRow> {
    let labels = distinct_values(points);
    let groups: Vec<Option<u8>> = layers.iter().map(|&l| Some(l)).chain([None]).collect();
    let mut out = Vec::new();
    for &(label, value) in &labels {
        for m in methods {
            for &layer in &groups {
                let sel: Vec<&SweepRow> = rows
                    .iter()
                    .filter(|r| {
                        r.value_label == label
                            && &r.row.method == m
                            && layer.is_none_or(|l| r.row.coords[0] == l)
                    })
                    .collect();
                let mut px: Vec<f64> = sel.iter().filter_map(|r| r.row.cee_px).collect();
                let mut rel: Vec<f64> = sel.iter().filter_map(|r| r.row.cee_rel).collect();
                px.sort_by(f64::total_cmp);
                rel.sort_by(f64::total_cmp);
                // Refusals as infinite errors: they count against usability.
                let mut with_refusals = rel.clone();
                with_refusals.resize(sel.len(), f64::INFINITY);
                let p90 = quantile(&with_refusals, 0.9);
                out.push(SummaryRow {
                    value,
                    value_label: label.to_string(),
                    method: m.clone(),
                    layer,
                    images: sel.len(),
                    estimates: rel.len(),
                    median_px: quantile(&px, 0.5),
                    median_rel: quantile(&rel, 0.5),
                    p10_rel: quantile(&rel, 0.1),
                    p90_rel: p90.filter(|x| x.is_finite()),
                    max_rel: rel.last().copied(),
                    usable: !sel.is_empty() && p90.is_some_and(|x| x <= usable_rel),
                });
            }
        }
    }
    out
}

/// Where each method stops being usable, per layer and over all layers.
pub fn usability(summary: &[SummaryRow], methods: &[String], layers: &[u8]) -> Vec<Usability> {
    let groups: Vec<Option<u8>> = layers.iter().map(|&l| Some(l)).chain([None]).collect();
    let mut out = Vec::new();
    for m in methods {
        for &layer in &groups {
            let line: Vec<&SummaryRow> = summary
                .iter()
                .filter(|s| &s.method == m && s.layer == layer)
                .collect();
            let first_bad = line.iter().position(|s| !s.usable);
            out.push(Usability {
                method: m.clone(),
                layer,
                last_usable: match first_bad {
                    Some(0) => None,
                    Some(k) => Some(line[k - 1].value_label.clone()),
                    None => line.last().map(|s| s.value_label.clone()),
                },
                first_unusable: first_bad.map(|k| line[k].value_label.clone()),
                usable_at: line
                    .iter()
                    .filter(|s| s.usable)
                    .map(|s| s.value_label.clone())
                    .collect(),
            });
        }
    }
    out
}

pub(crate) fn layer_name(layer: Option<u8>) -> String {
    layer.map_or("all".into(), |l| l.to_string())
}
