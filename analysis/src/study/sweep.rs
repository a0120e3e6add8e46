//! `study sweep`: sensitivity sweeps. A sweep spec is a study spec with a `[sweep]` part naming
//! one `[render]` setting and the values it takes; every value (and, for the phase, every Sun
//! azimuth) is a sweep point: the study's run with that one setting changed.
//!
//! ```toml
//! [sweep]
//! parameter = "phase_deg"     # or read_noise_e, dark_current_e, gaussian_sigma_px,
//!                             # defocus_radius_px, motion_length_px, brdf, rendering
//! values = [0, 10, 20, 30]    # numbers; for brdf, inline tables as in [render] brdf:
//!                             # [{ model = "lambert", albedo = 0.8 }, …]; for rendering,
//!                             # inline tables of [render]'s sampling keys (spp, max_bounces,
//!                             # target, centroid_target_px, bounce_sampling):
//!                             # [{ spp = 64 }, { spp = 16 }]
//! azimuths_deg = [0, 120, 240]   # phase only: each value at each Sun azimuth
//! models = ["1-5-5", "9-5-5"]    # or layers = [1, 5, 9]; neither: every model
//! usable_rel = 0.01           # a method is usable where 90 % of its CEEs are below this
//!                             # fraction of the apparent radius
//! quick = { values = [0, 30], models = ["1-5-5"], views = ["x"] }   # what --quick changes
//! ```
//!
//! Points are stored by their render plan: `OUT/points/<plan fingerprint>/renders/` and
//! `estimates/`, each the resumable image store and estimates cache of `study run`; points with
//! the same plan (a sweep value equal to another's, or to another sweep's in the same `OUT`)
//! share one store, and images already rendered are not rendered again. `OUT/cube/` holds the
//! models. The outputs:
//!
//! - `results.csv` / `results.json`: `study run`'s rows with the sweep point in front
//!   (`parameter`, `value`, `value_label`, `azimuth_deg`); refusals are rows;
//! - `sweep_summary.csv`: per swept value, method and layer (and `all`), over models, views and
//!   azimuths: images, estimates, refusals, median CEE in px and as a fraction of the apparent
//!   (bounding) radius, its 10th and 90th percentiles and maximum, and whether it is usable;
//! - `sweep_shift.csv`: per value and method, how far the estimates moved from the first
//!   value's, image by image: median and largest change of the CEE and distance between the
//!   two estimates, px, and the images refused at one value only;
//! - `usable.csv`: per method and layer, the last value at which the method is usable and the
//!   first at which it is not (values in the spec's order);
//! - `timings.csv`, `plots/sweep_<parameter>.png/svg` (CEE against the swept value per method,
//!   one panel per layer, the band the 10th to 90th percentile), `report.md` / `report.html`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use renderer::brdf::BrdfSpec;
use renderer::scene::BounceSampling;
use serde::{Deserialize, Serialize};

use super::cube::spec::Coord;
use super::cube::{CubeReport, parse_coords, plan};
use super::estimates::MethodSet;
use super::images::ImageJob;
use super::run::{
    PlanStore, RunOptions, RunProgress, StudyOutcome, Task, Timings, collect_rows, create_dirs,
    cube_for, execute, plan_of, tasks_names, write_shard,
};
use super::spec::{RenderPlan, StudySpec};
use super::table::{CSV_HEADER, Row, csv_field, num, result_value, write_json, write_text};
use super::view::View;
use super::{fingerprint, plots, report};
use crate::error::{AnalysisError, Result};

/// The `[render]` setting a sweep changes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Parameter {
    /// Phase angle, degrees.
    PhaseDeg,
    /// Gaussian read noise, e⁻.
    ReadNoiseE,
    /// Dark current, e⁻.
    DarkCurrentE,
    /// Gaussian blur σ, px.
    GaussianSigmaPx,
    /// Defocus disc radius, px.
    DefocusRadiusPx,
    /// Motion smear length, px.
    MotionLengthPx,
    /// The reflectance model.
    Brdf,
    /// How the images are sampled: samples per pixel, bounces, adaptive target, bounce
    /// sampling ([`RenderingChoice`]).
    Rendering,
}

/// A value of a `rendering` sweep: the `[render]` sampling keys it sets (the others keep the
/// study's values).
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderingChoice {
    /// `render.spp`.
    pub spp: Option<u32>,
    /// `render.max_bounces`.
    pub max_bounces: Option<u32>,
    /// `render.target`.
    pub target: Option<f64>,
    /// `render.centroid_target_px`.
    pub centroid_target_px: Option<f64>,
    /// `render.bounce_sampling`.
    pub bounce_sampling: Option<BounceSampling>,
}

impl RenderingChoice {
    /// Sets the choice's keys in `plan`; returns a label: the samples per pixel (always), then
    /// the other keys the choice sets (`16 spp, direct light`).
    fn apply(&self, plan: &mut RenderPlan) -> String {
        let mut label = Vec::new();
        if let Some(spp) = self.spp {
            plan.spp = spp;
        }
        label.push(format!("{} spp", plan.spp));
        if let Some(t) = self.target {
            plan.target = Some(t);
            label.push(format!("target {t}"));
        }
        if let Some(t) = self.centroid_target_px {
            plan.centroid_target_px = Some(t);
            label.push(format!("centroids ± {t} px"));
        }
        if let Some(b) = self.max_bounces {
            plan.max_bounces = b;
            label.push(match b {
                1 => "direct light".to_string(),
                _ => format!("{b} lit vertices"),
            });
        }
        if let Some(b) = self.bounce_sampling {
            plan.bounce_sampling = b;
            label.push(format!("{} bounces", b.name()));
        }
        label.join(", ")
    }
}

impl Parameter {
    /// The key, as in `[render]`.
    pub fn key(self) -> &'static str {
        match self {
            Parameter::PhaseDeg => "phase_deg",
            Parameter::ReadNoiseE => "read_noise_e",
            Parameter::DarkCurrentE => "dark_current_e",
            Parameter::GaussianSigmaPx => "gaussian_sigma_px",
            Parameter::DefocusRadiusPx => "defocus_radius_px",
            Parameter::MotionLengthPx => "motion_length_px",
            Parameter::Brdf => "brdf",
            Parameter::Rendering => "rendering",
        }
    }

    /// An axis label.
    pub fn label(self) -> &'static str {
        match self {
            Parameter::PhaseDeg => "phase angle (°)",
            Parameter::ReadNoiseE => "read noise (e⁻; 78 e⁻ = 1 DN)",
            Parameter::DarkCurrentE => "dark current (e⁻; 78 e⁻ = 1 DN)",
            Parameter::GaussianSigmaPx => "Gaussian blur σ (px)",
            Parameter::DefocusRadiusPx => "defocus radius (px)",
            Parameter::MotionLengthPx => "motion smear (px)",
            Parameter::Brdf => "reflectance model",
            Parameter::Rendering => "rendering",
        }
    }

    /// Whether the values are names (BRDFs, renderings) rather than numbers.
    pub fn categorical(self) -> bool {
        matches!(self, Parameter::Brdf | Parameter::Rendering)
    }
}

/// The `[sweep]` part of a spec (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The setting changed.
    pub parameter: Parameter,
    /// Its values, in order.
    pub values: Vec<toml::Value>,
    /// Sun azimuths, degrees (phase sweeps only; default: the plan's).
    #[serde(default)]
    pub azimuths_deg: Vec<f64>,
    /// The models, by cube coordinates (`l-r-c`).
    #[serde(default)]
    pub models: Vec<String>,
    /// Or whole layers.
    #[serde(default)]
    pub layers: Vec<u8>,
    /// Usability threshold: CEE as a fraction of the apparent radius.
    #[serde(default = "default_usable")]
    pub usable_rel: f64,
    /// What `--quick` changes.
    #[serde(default)]
    pub quick: QuickSweep,
}

/// The `--quick` form of a sweep: fewer values, azimuths or models (each optional).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuickSweep {
    /// Values instead of the sweep's.
    #[serde(default)]
    pub values: Option<Vec<toml::Value>>,
    /// Azimuths instead of the sweep's.
    #[serde(default)]
    pub azimuths_deg: Option<Vec<f64>>,
    /// Models instead of the sweep's.
    #[serde(default)]
    pub models: Option<Vec<String>>,
    /// Layers instead of the sweep's.
    #[serde(default)]
    pub layers: Option<Vec<u8>>,
    /// Views instead of the study's.
    #[serde(default)]
    pub views: Option<Vec<View>>,
}

fn default_usable() -> f64 {
    0.01
}

/// One point of a sweep: its plan and where it sits on the swept axis.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPoint {
    /// The value's position on the axis: the number, or a BRDF's index.
    pub value: f64,
    /// The value as text (`30`, `lambert`).
    pub label: String,
    /// The Sun azimuth, degrees.
    pub azimuth_deg: f64,
    /// The render plan.
    pub plan: RenderPlan,
}

/// A short name of a BRDF: its model, and any text-valued parameter (`hapke eros`).
fn brdf_label(brdf: &BrdfSpec) -> String {
    let v = serde_json::to_value(brdf).unwrap_or_default();
    let mut label = v["model"].as_str().unwrap_or("brdf").to_string();
    if let Some(o) = v.as_object() {
        for (k, x) in o {
            if let (true, Some(t)) = (k != "model", x.as_str()) {
                label.push(' ');
                label.push_str(t);
            }
        }
    }
    label
}

impl SweepSpec {
    fn values_for(&self, quick: bool) -> &[toml::Value] {
        match (&self.quick.values, quick) {
            (Some(v), true) => v,
            _ => &self.values,
        }
    }

    fn azimuths_for(&self, quick: bool) -> &[f64] {
        match (&self.quick.azimuths_deg, quick) {
            (Some(a), true) => a,
            _ => &self.azimuths_deg,
        }
    }

    /// The sweep's points on `base` (values outer, azimuths inner); on failure the key and the
    /// problem.
    pub fn points(
        &self,
        base: &RenderPlan,
        quick: bool,
    ) -> std::result::Result<Vec<SweepPoint>, (String, String)> {
        let key = if quick && self.quick.values.is_some() {
            "sweep.quick.values"
        } else {
            "sweep.values"
        };
        let values = self.values_for(quick);
        if values.is_empty() {
            return Err((key.into(), "needs at least one value".into()));
        }
        let azimuths = self.azimuths_for(quick);
        if !azimuths.is_empty() && self.parameter != Parameter::PhaseDeg {
            return Err((
                "sweep.azimuths_deg".into(),
                "applies to phase_deg sweeps only".into(),
            ));
        }
        let azimuths: Vec<f64> = if azimuths.is_empty() {
            vec![base.azimuth_deg]
        } else {
            azimuths.to_vec()
        };
        let mut points = Vec::new();
        let mut labels: Vec<String> = Vec::new();
        for (k, v) in values.iter().enumerate() {
            let at = format!("{key}[{k}]");
            let mut plan = base.clone();
            let (value, label) = if self.parameter == Parameter::Rendering {
                let choice: RenderingChoice =
                    v.clone().try_into().map_err(|e: toml::de::Error| {
                        (
                            at.clone(),
                            format!(
                                "not a rendering table (e.g. {{ spp = 16, max_bounces = 1 }}): {}",
                                e.message()
                            ),
                        )
                    })?;
                (k as f64, choice.apply(&mut plan))
            } else if self.parameter.categorical() {
                let brdf: BrdfSpec = v.clone().try_into().map_err(|e: toml::de::Error| {
                    (
                        at.clone(),
                        format!(
                            "not a BRDF table (e.g. {{ model = \"lambert\", albedo = 0.8 }}): {}",
                            e.message()
                        ),
                    )
                })?;
                let label = brdf_label(&brdf);
                plan.brdf = brdf;
                (k as f64, label)
            } else {
                let x = v
                    .as_float()
                    .or_else(|| v.as_integer().map(|i| i as f64))
                    .ok_or_else(|| (at.clone(), format!("must be a number, got {v}")))?;
                let slot = match self.parameter {
                    Parameter::PhaseDeg => &mut plan.phase_deg,
                    Parameter::ReadNoiseE => &mut plan.read_noise_e,
                    Parameter::DarkCurrentE => &mut plan.dark_current_e,
                    Parameter::GaussianSigmaPx => &mut plan.gaussian_sigma_px,
                    Parameter::DefocusRadiusPx => &mut plan.defocus_radius_px,
                    Parameter::MotionLengthPx => &mut plan.motion_length_px,
                    Parameter::Brdf | Parameter::Rendering => unreachable!("categorical"),
                };
                *slot = x;
                (x, format!("{x}"))
            };
            if labels.contains(&label) {
                return Err((at, format!("{label} is listed twice")));
            }
            labels.push(label.clone());
            for &azimuth_deg in &azimuths {
                let mut plan = plan.clone();
                plan.azimuth_deg = azimuth_deg;
                points.push(SweepPoint {
                    value,
                    label: label.clone(),
                    azimuth_deg,
                    plan,
                });
            }
        }
        Ok(points)
    }

    /// The models of the sweep (`None`: every model of the cube).
    pub fn models(
        &self,
        spec: &StudySpec,
        quick: bool,
    ) -> std::result::Result<Option<Vec<Coord>>, (String, String)> {
        let (models, layers, key) = match (quick, &self.quick.models, &self.quick.layers) {
            (true, Some(m), _) => (m.as_slice(), &[][..], "sweep.quick.models"),
            (true, None, Some(l)) => (&[][..], l.as_slice(), "sweep.quick.layers"),
            _ => (
                self.models.as_slice(),
                self.layers.as_slice(),
                "sweep.models",
            ),
        };
        if !models.is_empty() && !layers.is_empty() {
            return Err((key.into(), "give models or layers, not both".into()));
        }
        if !models.is_empty() {
            return parse_coords(&models.join(","))
                .map(Some)
                .map_err(|m| (key.into(), m));
        }
        if !layers.is_empty() {
            let all = plan(&spec.cube).map_err(|m| ("cube".to_string(), m))?;
            let picked: Vec<Coord> = all
                .iter()
                .map(|m| m.coords)
                .filter(|c| layers.contains(&c[0]))
                .collect();
            if picked.is_empty() {
                return Err((
                    key.replace("models", "layers"),
                    format!("no model of the cube is in layers {layers:?}"),
                ));
            }
            return Ok(Some(picked));
        }
        Ok(None)
    }

    /// Checks the sweep against its study: values, azimuths, models, threshold, and every
    /// point's plan (quick and full).
    pub fn validate(&self, spec: &StudySpec) -> std::result::Result<(), (String, String)> {
        if !(self.usable_rel.is_finite() && self.usable_rel > 0.0 && self.usable_rel < 1.0) {
            return Err((
                "sweep.usable_rel".into(),
                format!("must be in (0, 1), got {}", self.usable_rel),
            ));
        }
        for quick in [false, true] {
            self.models(spec, quick)?;
            let base = plan_of(spec, quick);
            for (k, p) in self.points(&base, quick)?.into_iter().enumerate() {
                let mut one = spec.clone();
                one.sweep = None;
                one.render = RenderPlan {
                    quick: spec.render.quick,
                    ..p.plan
                };
                one.validate().map_err(|(key, m)| {
                    (
                        key,
                        format!(
                            "at sweep point {k} ({} = {}): {m}",
                            self.parameter.key(),
                            p.label
                        ),
                    )
                })?;
            }
        }
        Ok(())
    }
}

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

/// The `q` quantile (linear between order statistics) of ascending `sorted`.
fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let x = q * (sorted.len() - 1) as f64;
    let (i, f) = (x.floor() as usize, x - x.floor());
    let hi = sorted[(i + 1).min(sorted.len() - 1)];
    Some(if f == 0.0 {
        sorted[i]
    } else {
        sorted[i] + f * (hi - sorted[i])
    })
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

fn layer_name(layer: Option<u8>) -> String {
    layer.map_or("all".into(), |l| l.to_string())
}

/// Writes `results.csv/json`, `timings.csv`, `sweep_summary.csv`, `sweep_shift.csv` and
/// `usable.csv` into `out`.
fn write_tables(out: &Path, res: &SweepResults) -> Result<()> {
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

/// The tasks of a sweep: point after point, models × views within each.
fn tasks_of(
    points: &[SweepPoint],
    stores: &[PlanStore],
    cube: &CubeReport,
    cube_dir: &Path,
    views: &[View],
) -> Vec<Task> {
    points
        .iter()
        .flat_map(|p| {
            let store = stores
                .iter()
                .position(|s| s.plan == p.plan)
                .expect("every point has its store");
            cube.models.iter().flat_map(move |m| {
                views.iter().map(move |&v| Task {
                    store,
                    job: ImageJob::new(m, cube_dir, v, &p.plan),
                })
            })
        })
        .collect()
}

/// The stores of `points` in `out/points/`, one per distinct plan.
fn stores_of(points: &[SweepPoint], out: &Path) -> Vec<PlanStore> {
    let mut stores: Vec<PlanStore> = Vec::new();
    for p in points {
        if stores.iter().any(|s| s.plan == p.plan) {
            continue;
        }
        let key = fingerprint::of_json(&serde_json::to_value(&p.plan).expect("plans serialise"));
        let dir = out.join("points").join(key);
        stores.push(PlanStore {
            plan: p.plan.clone(),
            renders: dir.join("renders"),
            estimates: dir.join("estimates"),
        });
    }
    stores
}

fn spec_error(spec_path: &Path, (key, message): (String, String)) -> AnalysisError {
    AnalysisError::Spec {
        path: spec_path.to_owned(),
        key,
        message,
    }
}

/// Runs the sweep of `spec` (its `[sweep]`) as `opts` says.
pub fn run_sweep(
    spec: &StudySpec,
    spec_path: &Path,
    opts: &RunOptions,
    progress: &(dyn Fn(RunProgress) + Sync),
) -> Result<StudyOutcome> {
    let t_start = Instant::now();
    let sweep = spec.sweep.as_ref().ok_or_else(|| AnalysisError::Spec {
        path: spec_path.to_owned(),
        key: "sweep".into(),
        message: "the spec has no [sweep] part (a plain study runs with `study run`)".into(),
    })?;
    let out = &opts.out_dir;
    let cube_dir = out.join("cube");
    create_dirs(&[&cube_dir])?;
    super::stale::remove_stale_temporaries(out)?;
    let base = plan_of(spec, opts.quick);
    let points = sweep
        .points(&base, opts.quick)
        .map_err(|e| spec_error(spec_path, e))?;
    let only = match &opts.only {
        Some(o) => Some(o.clone()),
        None => sweep
            .models(spec, opts.quick)
            .map_err(|e| spec_error(spec_path, e))?,
    };
    let views: Vec<View> = match (&opts.views, &sweep.quick.views, opts.quick) {
        (Some(v), _, _) => v.clone(),
        (None, Some(v), true) => v.clone(),
        _ => spec.study.views.clone(),
    };
    let set = MethodSet::new(&spec.methods.run)?;
    let t0 = Instant::now();
    let shapes_dir = spec.shapes_dir(spec_path);
    let cube = cube_for(spec, shapes_dir.clone(), &cube_dir, only.clone(), progress)?;
    let cube_seconds = t0.elapsed().as_secs_f64();
    let stores = stores_of(&points, out);
    for s in &stores {
        create_dirs(&[&s.renders, &s.estimates])?;
    }
    let tasks = tasks_of(&points, &stores, &cube, &cube_dir, &views);
    let radius = spec.cube.normalisation.radius;
    let ex = execute(
        &tasks, &stores, opts.shard, &set, radius, spec_path, progress,
    );
    let timings = Timings {
        cube: cube_seconds,
        render: ex.render_seconds,
        methods: ex.methods_seconds,
        report: 0.0,
        total: 0.0,
    };
    if let Some(shard) = opts.shard {
        let names = tasks_names(&tasks);
        // The shard file records the models the sweep resolved, so the merge builds the same.
        let resolved = RunOptions {
            only: only.clone(),
            views: Some(views.clone()),
            ..opts.clone()
        };
        return write_shard(
            "sweep", spec, shapes_dir, &resolved, shard, names, ex, timings, t_start,
        );
    }
    let (rows, failures) = collect_rows(&tasks, ex.rows);
    let outcome = StudyOutcome {
        images: ex.images,
        rendered: ex.rendered,
        estimated: ex.estimated,
        rows: 0,
        failures,
        timings,
        out_dir: out.clone(),
    };
    finish_sweep(
        spec, opts.quick, &cube, &views, rows, outcome, t_start, progress,
    )
}

/// The sweep's tables, plot and report in `outcome.out_dir`, from the rows of every task (of
/// one run, or merged from its shards), in the order of [`run_sweep`]'s tasks.
#[allow(clippy::too_many_arguments)]
pub(crate) fn finish_sweep(
    spec: &StudySpec,
    quick: bool,
    cube: &CubeReport,
    views: &[View],
    task_rows: Vec<Vec<Row>>,
    mut outcome: StudyOutcome,
    t_start: Instant,
    progress: &(dyn Fn(RunProgress) + Sync),
) -> Result<StudyOutcome> {
    progress(RunProgress::Stage("tables, plots and report"));
    let t3 = Instant::now();
    let out = outcome.out_dir.clone();
    let sweep = spec
        .sweep
        .as_ref()
        .ok_or_else(|| AnalysisError::Invalid("not a sweep spec".into()))?;
    let points = sweep
        .points(&plan_of(spec, quick), quick)
        .map_err(|(k, m)| AnalysisError::Invalid(format!("{k}: {m}")))?;
    let per_point = cube.models.len() * views.len();
    if task_rows.len() != points.len() * per_point {
        return Err(AnalysisError::Invalid(format!(
            "{} images for {} points × {per_point} images: the rows are not of this sweep",
            task_rows.len(),
            points.len()
        )));
    }
    let rows: Vec<SweepRow> = task_rows
        .into_iter()
        .enumerate()
        .flat_map(|(t, rows)| {
            let p = &points[t / per_point.max(1)];
            rows.into_iter().map(move |row| SweepRow {
                parameter: sweep.parameter.key().into(),
                value: p.value,
                value_label: p.label.clone(),
                azimuth_deg: p.azimuth_deg,
                row,
            })
        })
        .collect();
    let methods = spec.methods.run.clone();
    let mut layers: Vec<u8> = cube.models.iter().map(|m| m.coords[0]).collect();
    layers.sort_unstable();
    layers.dedup();
    let summary = summarise(&rows, &points, &methods, &layers, sweep.usable_rel);
    let usable = usability(&summary, &methods, &layers);
    let shifts = shifts(&rows, &points, &methods);
    let mut res = SweepResults {
        spec,
        sweep,
        points: &points,
        rows: &rows,
        summary: &summary,
        usable: &usable,
        shifts: &shifts,
        methods: &methods,
        layers: &layers,
        views,
        models: cube.models.len(),
        failures: &outcome.failures,
        timings: outcome.timings,
        quick,
    };
    write_tables(&out, &res)?;
    let figures = plots::write_sweep(&out, &res)?;
    res.timings.report = t3.elapsed().as_secs_f64();
    res.timings.total = t_start.elapsed().as_secs_f64();
    report::write_sweep(&out, &res, &figures)?;
    outcome.timings = res.timings;
    outcome.rows = rows.len();
    write_json(&out.join("run.json"), &outcome)?;
    Ok(outcome)
}

/// The directory of a sweep point's store in `out` (for tests and tools).
pub fn point_dir(out: &Path, plan: &RenderPlan) -> PathBuf {
    out.join("points").join(fingerprint::of_json(
        &serde_json::to_value(plan).expect("plans serialise"),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec_with(sweep: &str) -> std::result::Result<StudySpec, String> {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/studies/paper.toml");
        let text = std::fs::read_to_string(&path).unwrap() + "\n[sweep]\n" + sweep;
        StudySpec::parse(&text, &path).map_err(|e| e.to_string())
    }

    #[test]
    fn points_change_one_setting() {
        let s = spec_with(
            "parameter = \"phase_deg\"\nvalues = [0, 30.5]\nazimuths_deg = [0, 90]\n\
             models = [\"1-5-5\"]\nquick = { values = [60] }\n",
        )
        .unwrap();
        let sw = s.sweep.as_ref().unwrap();
        let pts = sw.points(&s.render, false).unwrap();
        assert_eq!(pts.len(), 4);
        assert_eq!(
            (pts[1].plan.phase_deg, pts[1].plan.azimuth_deg),
            (0.0, 90.0)
        );
        assert_eq!(pts[3].label, "30.5");
        assert_eq!(
            RenderPlan {
                phase_deg: 0.0,
                azimuth_deg: 0.0,
                ..pts[3].plan.clone()
            },
            s.render
        );
        assert_eq!(sw.points(&s.render.quick(), true).unwrap().len(), 2);
        assert_eq!(sw.models(&s, false).unwrap(), Some(vec![[1, 5, 5]]));

        let b = spec_with(
            "parameter = \"brdf\"\nvalues = [{ model = \"lambert\", albedo = 0.8 }, \
             { model = \"mcewen\", albedo = 0.8 }]\nlayers = [1]\n",
        )
        .unwrap();
        let sw = b.sweep.as_ref().unwrap();
        let pts = sw.points(&b.render, false).unwrap();
        assert_eq!(pts[1].label, "mcewen");
        assert_eq!(pts[1].plan.brdf, BrdfSpec::Mcewen { albedo: 0.8 });
        let layer1 = sw.models(&b, false).unwrap().unwrap();
        assert!(!layer1.is_empty() && layer1.iter().all(|c| c[0] == 1));

        let r = spec_with(
            "parameter = \"rendering\"\nvalues = [{}, { spp = 16, max_bounces = 1 }, \
             { target = 0.02, bounce_sampling = \"brdf\" }, \
             { spp = 256, centroid_target_px = 0.005 }]\n",
        )
        .unwrap();
        let sw = r.sweep.as_ref().unwrap();
        let pts = sw.points(&r.render, false).unwrap();
        let labels: Vec<&str> = pts.iter().map(|p| p.label.as_str()).collect();
        assert_eq!(
            labels,
            [
                "64 spp",
                "16 spp, direct light",
                "64 spp, target 0.02, brdf bounces",
                "256 spp, centroids ± 0.005 px"
            ]
        );
        assert_eq!(pts[0].plan, r.render);
        assert_eq!((pts[1].plan.spp, pts[1].plan.max_bounces), (16, 1));
        assert_eq!(
            RenderPlan {
                spp: r.render.spp,
                max_bounces: r.render.max_bounces,
                ..pts[1].plan.clone()
            },
            r.render
        );
        assert_eq!(
            (pts[2].plan.target, pts[2].plan.bounce_sampling),
            (Some(0.02), BounceSampling::Brdf)
        );
        assert_eq!(pts[3].plan.centroid_target_px, Some(0.005));
    }

    #[test]
    fn bad_sweeps_name_their_key() {
        let cases = [
            ("parameter = \"colour\"\nvalues = [1]\n", "parameter"),
            ("parameter = \"phase_deg\"\nvalues = []\n", "sweep.values"),
            (
                "parameter = \"phase_deg\"\nvalues = [\"a\"]\n",
                "sweep.values[0]",
            ),
            (
                "parameter = \"phase_deg\"\nvalues = [10, 190]\n",
                "render.phase_deg",
            ),
            (
                "parameter = \"read_noise_e\"\nvalues = [1, 1]\n",
                "listed twice",
            ),
            (
                "parameter = \"read_noise_e\"\nvalues = [1]\nazimuths_deg = [0]\n",
                "sweep.azimuths_deg",
            ),
            (
                "parameter = \"brdf\"\nvalues = [{ model = \"glass\" }]\n",
                "sweep.values[0]",
            ),
            (
                "parameter = \"gaussian_sigma_px\"\nvalues = [-1]\n",
                "render.gaussian_sigma_px",
            ),
            (
                "parameter = \"rendering\"\nvalues = [{ bounce_sampling = \"guided\" }]\n",
                "sweep.values[0]",
            ),
            (
                "parameter = \"rendering\"\nvalues = [{ sp = 16 }]\n",
                "sweep.values[0]",
            ),
            (
                "parameter = \"rendering\"\nvalues = [{ spp = 0 }]\n",
                "render.spp",
            ),
            (
                "parameter = \"rendering\"\nvalues = [{ max_bounces = 0 }]\n",
                "render.max_bounces",
            ),
            (
                "parameter = \"rendering\"\nvalues = [{ centroid_target_px = -0.01 }]\n",
                "render.centroid_target_px",
            ),
            (
                "parameter = \"rendering\"\nvalues = [{}, { spp = 64 }]\n",
                "listed twice",
            ),
            (
                "parameter = \"phase_deg\"\nvalues = [0]\nlayers = [12]\n",
                "sweep.layers",
            ),
            (
                "parameter = \"phase_deg\"\nvalues = [0]\nusable_rel = 2\n",
                "sweep.usable_rel",
            ),
        ];
        for (text, key) in cases {
            let e = spec_with(text).unwrap_err();
            assert!(e.contains(key) && e.contains("paper.toml"), "{text}: {e}");
        }
    }

    #[test]
    fn usability_is_where_the_90th_percentile_crosses_the_threshold() {
        let mk = |label: &str, value: f64, cee: Option<f64>| SweepRow {
            parameter: "phase_deg".into(),
            value,
            value_label: label.into(),
            azimuth_deg: 0.0,
            row: super::super::table::tests::row([1, 5, 5], View::X, "cob", cee),
        };
        let points: Vec<SweepPoint> = [("0", 0.0), ("10", 10.0), ("20", 20.0)]
            .iter()
            .map(|&(l, v)| SweepPoint {
                value: v,
                label: l.into(),
                azimuth_deg: 0.0,
                plan: StudySpec::load(
                    &Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/studies/paper.toml"),
                )
                .unwrap()
                .render,
            })
            .collect();
        // 409.6 px radius: 1 % is 4.096 px.
        let rows = vec![
            mk("0", 0.0, Some(1.0)),
            mk("10", 10.0, Some(5.0)),
            mk("20", 20.0, None),
        ];
        let methods = vec!["cob".to_string()];
        let s = summarise(&rows, &points, &methods, &[1], 0.01);
        assert_eq!(s.len(), 6);
        assert!(s[0].usable && !s[2].usable && !s[4].usable);
        assert_eq!(s[4].estimates, 0);
        let u = usability(&s, &methods, &[1]);
        assert_eq!(u[0].last_usable.as_deref(), Some("0"));
        assert_eq!(u[0].first_unusable.as_deref(), Some("10"));
        assert_eq!(u[0].verdict("°"), "usable up to 0°, not from 10°");
        assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0], 0.5), Some(2.5));

        // Shifts from the first value, image by image: a second image (view y) at 0 and 10 only.
        let mut rows = rows;
        let mut y = |label: &str, value: f64, cee: Option<f64>| {
            let mut r = mk(label, value, cee);
            r.row.view = View::Y;
            rows.push(r);
        };
        y("0", 0.0, Some(2.0));
        y("10", 10.0, Some(2.5));
        let shift = shifts(&rows, &points, &methods);
        assert_eq!(shift.len(), 3);
        assert_eq!(
            (
                shift[0].images,
                shift[0].max_cee_change_px,
                shift[0].max_move_px
            ),
            (2, Some(0.0), Some(0.0))
        );
        // At 10: |5 − 1| on x and |2.5 − 2| on y (the fixture's estimate moves along u by the
        // CEE's change).
        assert_eq!(shift[1].images, 2);
        assert_eq!(shift[1].median_cee_change_px, Some(2.25));
        assert_eq!(shift[1].max_cee_change_px, Some(4.0));
        assert_eq!(shift[1].max_move_px, Some(4.0));
        // At 20 the x image is refused and there is no y image.
        assert_eq!((shift[2].images, shift[2].refusals_changed), (0, 1));
        assert_eq!(shift[2].median_cee_change_px, None);
    }
}
