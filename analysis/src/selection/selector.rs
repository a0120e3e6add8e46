//! The selector: from an image's [`ShapeFeatures`] to the centroiding method to use on it,
//! trained on a study's images and saved as `selector.json`.
//!
//! Training keeps, for every training image, its features, its model's cube cell and every
//! candidate method's CEE. The features are standardised (`zⱼ = (fⱼ − meanⱼ) / sdⱼ` over the
//! training images), and an image is judged by its nearest training images in that space
//! (Euclidean distance; ties to the earlier image). Two rules ([`Rule`]):
//!
//! - **`cell`** (the paper's proposal: classify the shape, then read the final cube): the
//!   predicted cell is the nearest training image's; the method is the one the training set's
//!   final cube gives there (the smallest CEE averaged over that model's training views).
//! - **`neighbours`** (this project's variant): over the `k` nearest training images, the
//!   candidate with the smallest mean CEE; a candidate refused on any of them does not compete.
//!
//! Where a rule finds no method (a cell whose every candidate was refused on some view), the
//! selector falls back to the best fixed method of the training set: the candidate refused on
//! the fewest training images, then with the smallest mean CEE.
//!
//! The file records what it was trained on (study, phase angle, image size), the candidates and
//! the registry version of each, and is checked when loaded: a malformed file, one that is not a
//! selector, or one naming methods this build does not know or knows at another version, is an
//! error naming the file.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::features::{FEATURE_NAMES, ShapeFeatures};
use crate::error::{AnalysisError, Result};

/// The `format` field of every selector file.
pub const SELECTOR_FORMAT: &str = "shapecube-selector";
/// The version of the selector file's schema.
pub const SELECTOR_VERSION: u32 = 1;

/// How a selector turns the nearest training images into a method (see the module's docs).
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Rule {
    /// The final cube's method at the nearest training image's cell (the paper's proposal).
    #[default]
    Cell,
    /// The method with the smallest mean CEE over the `k` nearest training images.
    Neighbours,
}

impl Rule {
    /// `"cell"` or `"neighbours"`.
    pub fn name(self) -> &'static str {
        match self {
            Rule::Cell => "cell",
            Rule::Neighbours => "neighbours",
        }
    }
}

/// One training image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Example {
    /// The image's name (`l-r-c_view`).
    pub image: String,
    /// Its model's cube cell.
    pub coords: [u8; 3],
    /// Its features.
    pub features: ShapeFeatures,
    /// Each candidate's CEE on it, pixels (`None`: refused).
    pub cee_px: BTreeMap<String, Option<f64>>,
}

/// The conditions of the training images, which the images judged should share.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainedOn {
    /// The study's name.
    pub study: String,
    /// The phase angle of its images, degrees.
    pub phase_deg: f64,
    /// Their width and height, pixels.
    pub resolution: [u32; 2],
}

/// The method chosen for one image.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Choice {
    /// The method to run.
    pub method: String,
    /// The predicted cube cell (the nearest training image's).
    pub predicted_cell: [u8; 3],
    /// The nearest training image.
    pub nearest: String,
    /// Whether the rule found no method and the fallback was used.
    pub fallback: bool,
}

/// A trained selector (the module's docs say how it chooses).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Selector {
    /// Always [`SELECTOR_FORMAT`].
    pub format: String,
    /// [`SELECTOR_VERSION`].
    pub version: u32,
    /// What the training images were.
    pub trained_on: TrainedOn,
    /// The rule.
    pub rule: Rule,
    /// Neighbours the `neighbours` rule averages over.
    pub k: usize,
    /// The candidate methods, in the order ties are broken.
    pub methods: Vec<String>,
    /// Each candidate's method-registry version at training.
    pub method_versions: BTreeMap<String, u32>,
    /// The features' names, in the order of `feature_mean` and `feature_sd`.
    pub features: Vec<String>,
    /// Mean of each feature over the training images.
    pub feature_mean: Vec<f64>,
    /// Standard deviation of each feature over the training images (1 where it is 0).
    pub feature_sd: Vec<f64>,
    /// The best fixed method of the training set.
    pub fallback: String,
    /// The training set's final cube: the best candidate per cell (`None`: none has a mean).
    pub cells: BTreeMap<String, Option<String>>,
    /// The training images.
    pub examples: Vec<Example>,
}

/// `l-r-c`, the name of a cube cell.
pub fn cell_name(c: [u8; 3]) -> String {
    format!("{}-{}-{}", c[0], c[1], c[2])
}

impl Selector {
    /// Trains a selector on `examples` choosing among `methods` (the first listed wins ties).
    /// `version_of` gives each method's registry version. Fails on an empty training set, no
    /// candidates, `k = 0`, or a non-finite feature.
    pub fn train(
        examples: Vec<Example>,
        methods: &[String],
        rule: Rule,
        k: usize,
        trained_on: TrainedOn,
        version_of: impl Fn(&str) -> u32,
    ) -> Result<Selector> {
        if examples.is_empty() || methods.is_empty() || k == 0 {
            return Err(AnalysisError::Invalid(format!(
                "a selector needs training images ({}), candidate methods ({}) and k ≥ 1 (k = {k})",
                examples.len(),
                methods.len()
            )));
        }
        if let Some(e) = examples
            .iter()
            .find(|e| e.features.values().iter().any(|v| !v.is_finite()))
        {
            return Err(AnalysisError::Invalid(format!(
                "training image {} has a non-finite feature",
                e.image
            )));
        }
        let n = examples.len() as f64;
        let dims = FEATURE_NAMES.len();
        let mut mean = vec![0.0; dims];
        for e in &examples {
            for (m, v) in mean.iter_mut().zip(e.features.values()) {
                *m += v / n;
            }
        }
        let mut sd = vec![0.0; dims];
        for e in &examples {
            for ((s, v), m) in sd.iter_mut().zip(e.features.values()).zip(&mean) {
                *s += (v - m).powi(2) / n;
            }
        }
        let sd = sd
            .into_iter()
            .map(|v: f64| if v > 0.0 { v.sqrt() } else { 1.0 })
            .collect();
        let cells = final_cells(&examples, methods);
        let fallback = best_fixed(&examples, methods);
        Ok(Selector {
            format: SELECTOR_FORMAT.into(),
            version: SELECTOR_VERSION,
            trained_on,
            rule,
            k,
            method_versions: methods.iter().map(|m| (m.clone(), version_of(m))).collect(),
            methods: methods.to_vec(),
            features: FEATURE_NAMES.iter().map(|s| s.to_string()).collect(),
            feature_mean: mean,
            feature_sd: sd,
            fallback,
            cells,
            examples,
        })
    }

    /// The standardised features.
    fn standardise(&self, f: &ShapeFeatures) -> Vec<f64> {
        f.values()
            .iter()
            .zip(self.feature_mean.iter().zip(&self.feature_sd))
            .map(|(v, (m, s))| (v - m) / s)
            .collect()
    }

    /// The training images nearest to `f`, nearest first.
    fn nearest(&self, f: &ShapeFeatures) -> Vec<&Example> {
        let z = self.standardise(f);
        let mut scored: Vec<(f64, usize)> = self
            .examples
            .iter()
            .enumerate()
            .map(|(k, e)| {
                let d: f64 = self
                    .standardise(&e.features)
                    .iter()
                    .zip(&z)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum();
                (d, k)
            })
            .collect();
        scored.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        scored.into_iter().map(|(_, k)| &self.examples[k]).collect()
    }

    /// The method for an image with features `f`, by the selector's rule.
    pub fn choose(&self, f: &ShapeFeatures) -> Choice {
        self.choose_by(self.rule, f)
    }

    /// The method for an image with features `f`, by `rule` (the same training).
    pub fn choose_by(&self, rule: Rule, f: &ShapeFeatures) -> Choice {
        let nearest = self.nearest(f);
        let first = nearest[0];
        let picked = match rule {
            Rule::Cell => self.cells.get(&cell_name(first.coords)).cloned().flatten(),
            Rule::Neighbours => best_mean(&nearest[..self.k.min(nearest.len())], &self.methods),
        };
        Choice {
            fallback: picked.is_none(),
            method: picked.unwrap_or_else(|| self.fallback.clone()),
            predicted_cell: first.coords,
            nearest: first.image.clone(),
        }
    }

    /// Writes the selector as pretty JSON, atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::atomic_write::json(path, self)
    }

    /// Reads and checks a selector file: its format and version, that every candidate is a
    /// method this build knows at the version it was trained with (`version_of` gives the
    /// registry's, `None` for an unknown name), and that its tables agree with each other.
    pub fn load(path: &Path, version_of: impl Fn(&str) -> Option<u32>) -> Result<Selector> {
        let bad = |message: String| AnalysisError::Selector {
            path: path.to_owned(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|error| AnalysisError::Io {
            path: path.to_owned(),
            error,
        })?;
        let value: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
        if value.get("format").and_then(|f| f.as_str()) != Some(SELECTOR_FORMAT) {
            return Err(bad(format!(
                "not a selector file (no \"format\": \"{SELECTOR_FORMAT}\"; a study writes one \
                 as selector.json beside its final cube)"
            )));
        }
        let selector: Selector =
            serde_json::from_value(value).map_err(|e| bad(format!("malformed: {e}")))?;
        if selector.version != SELECTOR_VERSION {
            return Err(bad(format!(
                "schema version {} (this build reads {SELECTOR_VERSION})",
                selector.version
            )));
        }
        for m in &selector.methods {
            match version_of(m) {
                None => return Err(bad(format!("unknown method {m:?}"))),
                Some(v) if selector.method_versions.get(m) != Some(&v) => {
                    return Err(bad(format!(
                        "method {m:?} was trained at version {:?}, this build's is {v}: its \
                         CEEs are not this build's; retrain (run the study again)",
                        selector.method_versions.get(m)
                    )));
                }
                Some(_) => {}
            }
        }
        let dims = FEATURE_NAMES.len();
        if selector.features != FEATURE_NAMES
            || selector.feature_mean.len() != dims
            || selector.feature_sd.len() != dims
            || selector
                .feature_sd
                .iter()
                .any(|s| !(*s > 0.0 && s.is_finite()))
            || selector.feature_mean.iter().any(|m| !m.is_finite())
        {
            return Err(bad(format!(
                "its features are not this build's ({})",
                FEATURE_NAMES.join(", ")
            )));
        }
        if selector.examples.is_empty() || selector.k == 0 {
            return Err(bad("no training images, or k = 0".into()));
        }
        let known = |m: &String| selector.methods.contains(m);
        if !known(&selector.fallback)
            || selector.cells.values().flatten().any(|m| !known(m))
            || selector
                .examples
                .iter()
                .any(|e| e.cee_px.keys().any(|m| !known(m)))
        {
            return Err(bad(
                "its cells, fallback or training CEEs name a method that is not a candidate".into(),
            ));
        }
        if let Some(e) = selector.examples.iter().find(|e| {
            !selector.cells.contains_key(&cell_name(e.coords))
                || e.features.values().iter().any(|v| !v.is_finite())
        }) {
            return Err(bad(format!(
                "training image {} has no cell in the final cube, or a non-finite feature",
                e.image
            )));
        }
        Ok(selector)
    }
}

/// The final cube of `examples` over `methods`: per cell, the candidate with the smallest CEE
/// averaged over that cell's images (only candidates with a CEE on every one compete; ties to
/// the first listed).
fn final_cells(examples: &[Example], methods: &[String]) -> BTreeMap<String, Option<String>> {
    let mut by_cell: BTreeMap<String, Vec<&Example>> = BTreeMap::new();
    for e in examples {
        by_cell.entry(cell_name(e.coords)).or_default().push(e);
    }
    by_cell
        .into_iter()
        .map(|(cell, images)| (cell, best_mean(&images, methods)))
        .collect()
}

/// The candidate of `methods` with the smallest mean CEE over `images`; only candidates with a
/// CEE on every one of them compete, ties go to the first listed, `None` when none competes.
fn best_mean(images: &[&Example], methods: &[String]) -> Option<String> {
    let mut best: Option<(f64, &String)> = None;
    for m in methods {
        let cees: Option<Vec<f64>> = images
            .iter()
            .map(|e| e.cee_px.get(m).copied().flatten())
            .collect();
        if let Some(c) = cees {
            let mean = c.iter().sum::<f64>() / c.len() as f64;
            if best.is_none_or(|(b, _)| mean < b) {
                best = Some((mean, m));
            }
        }
    }
    best.map(|(_, m)| m.clone())
}

/// The best fixed method of `examples`: refused on the fewest images, then the smallest mean
/// CEE over the images it estimated (ties to the first listed).
pub fn best_fixed(examples: &[Example], methods: &[String]) -> String {
    let mut best: Option<((usize, f64), &String)> = None;
    for m in methods {
        let cees: Vec<f64> = examples
            .iter()
            .filter_map(|e| e.cee_px.get(m).copied().flatten())
            .collect();
        let refused = examples.len() - cees.len();
        let mean = if cees.is_empty() {
            f64::INFINITY
        } else {
            cees.iter().sum::<f64>() / cees.len() as f64
        };
        let key = (refused, mean);
        if best.is_none_or(|(b, _)| key.0 < b.0 || (key.0 == b.0 && key.1 < b.1)) {
            best = Some((key, m));
        }
    }
    best.map(|(_, m)| m.clone()).expect("methods is not empty")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn features(elongation: f64, solidity: f64) -> ShapeFeatures {
        ShapeFeatures {
            elongation,
            solidity,
            fill: 1.0 / elongation,
            limb_roughness: 1.0 - solidity,
            curvature_energy: elongation,
            shading_spread: 0.3,
            light_offset: 0.01,
        }
    }

    fn example(
        image: &str,
        coords: [u8; 3],
        f: ShapeFeatures,
        cob: f64,
        ef: Option<f64>,
    ) -> Example {
        Example {
            image: image.into(),
            coords,
            features: f,
            cee_px: [("cob".to_string(), Some(cob)), ("ef".to_string(), ef)]
                .into_iter()
                .collect(),
        }
    }

    fn methods() -> Vec<String> {
        vec!["cob".into(), "ef".into()]
    }

    fn trained(rule: Rule) -> Selector {
        // Round bodies: EF wins; elongated ones: CoB wins, except one image where EF refuses.
        let examples = vec![
            example("1-5-5_x", [1, 5, 5], features(1.05, 0.99), 2.0, Some(0.5)),
            example("1-5-5_y", [1, 5, 5], features(1.1, 0.98), 2.2, Some(0.6)),
            example("9-5-5_x", [9, 5, 5], features(2.5, 0.85), 3.0, Some(9.0)),
            example("9-5-5_y", [9, 5, 5], features(2.4, 0.86), 3.1, None),
            example("9-1-1_x", [9, 1, 1], features(2.0, 0.8), 4.0, Some(1.0)),
        ];
        let on = TrainedOn {
            study: "test".into(),
            phase_deg: 0.0,
            resolution: [64, 64],
        };
        Selector::train(examples, &methods(), rule, 2, on, |_| 1).unwrap()
    }

    #[test]
    fn cell_rule_reads_the_final_cube_at_the_nearest_cell() {
        let s = trained(Rule::Cell);
        assert_eq!(s.cells["1-5-5"].as_deref(), Some("ef"));
        // EF refused a view of 9-5-5: only CoB competes there.
        assert_eq!(s.cells["9-5-5"].as_deref(), Some("cob"));
        let round = s.choose(&features(1.07, 0.985));
        assert_eq!(
            (round.method.as_str(), round.predicted_cell),
            ("ef", [1, 5, 5])
        );
        let long = s.choose(&features(2.45, 0.855));
        assert_eq!(
            (long.method.as_str(), long.predicted_cell),
            ("cob", [9, 5, 5])
        );
        assert!(!long.fallback);
    }

    #[test]
    fn neighbours_rule_averages_the_nearest_images() {
        let s = trained(Rule::Neighbours);
        // Nearest two: 9-1-1_x (cob 4, ef 1) and 9-5-5_x (cob 3, ef 9): CoB's mean is smaller.
        let c = s.choose(&features(2.1, 0.81));
        assert_eq!(c.predicted_cell, [9, 1, 1]);
        assert_eq!(c.method, "cob");
        // The fallback: fewest refusals (CoB: none), then the smallest mean.
        assert_eq!(s.fallback, "cob");
    }

    #[test]
    fn a_saved_selector_loads_and_a_bad_one_is_refused() {
        let dir = std::env::temp_dir().join(format!("selector-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("selector.json");
        let s = trained(Rule::Cell);
        s.save(&path).unwrap();
        assert_eq!(Selector::load(&path, |_| Some(1)).unwrap(), s);
        let err = |p: &Path, v: &dyn Fn(&str) -> Option<u32>| {
            Selector::load(p, v).unwrap_err().to_string()
        };
        // A method this build does not know, or knows at another version.
        let e = err(&path, &|m| (m == "cob").then_some(1));
        assert!(
            e.contains("unknown method \"ef\"") && e.contains("selector.json"),
            "{e}"
        );
        assert!(err(&path, &|_| Some(2)).contains("trained at version"));
        // Not a selector (a study's final cube), not JSON, a damaged table.
        let other = dir.join("final_cube.json");
        std::fs::write(&other, r#"{"paper_methods": []}"#).unwrap();
        assert!(err(&other, &|_| Some(1)).contains("not a selector file"));
        std::fs::write(&other, "{").unwrap();
        assert!(err(&other, &|_| Some(1)).contains("not JSON"));
        let mut damaged = s.clone();
        damaged.fallback = "cls".into();
        damaged.save(&other).unwrap();
        assert!(err(&other, &|_| Some(1)).contains("not a candidate"));
        let mut damaged = s;
        damaged.feature_sd[0] = 0.0;
        damaged.save(&other).unwrap();
        assert!(err(&other, &|_| Some(1)).contains("features"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
