//! The paper's findings, as data: what the study's report sets beside its own results. The
//! claims and what is checked of each (methods, models, layers, thresholds) live in
//! `paper_findings.toml` beside this file, embedded in the binary; the report
//! (`super::report`) evaluates each kind of claim against a run.

use std::sync::OnceLock;

use serde::Deserialize;

use super::cube::spec::Coord;
use super::view::View;

/// Every finding the report checks, one field per kind of claim.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperFindings {
    /// A method is the most versatile: lowest worst case, most models won.
    pub versatile: Versatile,
    /// Where methods' largest errors are.
    pub maximum_on: Vec<MaximumOn>,
    /// One method's errors are close to another's.
    pub close: Close,
    /// A method is the best of the paper's on these models.
    pub best_on: BestOn,
    /// A method is better on one layer than on another, its maximum on one model.
    pub layer_trend: LayerTrend,
    /// A method is the best on some (not all) models up to a layer.
    pub best_on_some: BestOnSome,
    /// A method errs by much on one model in one view.
    pub large_error: LargeError,
}

/// See [`PaperFindings::versatile`].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Versatile {
    /// The claim, as the report words it.
    pub claim: String,
    /// The method.
    pub method: String,
}

/// See [`PaperFindings::maximum_on`].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaximumOn {
    /// The claim, as the report words it.
    pub claim: String,
    /// The method.
    pub method: String,
    /// The model of its largest error.
    pub model: Coord,
    /// That model's body.
    pub body: String,
}

/// See [`PaperFindings::close`].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Close {
    /// The claim, as the report words it.
    pub claim: String,
    /// The method.
    pub method: String,
    /// The method it is close to.
    pub to: String,
}

/// See [`PaperFindings::best_on`].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BestOn {
    /// The claim, as the report words it.
    pub claim: String,
    /// The method.
    pub method: String,
    /// The models it is best on.
    pub models: Vec<Coord>,
    /// The methods whose mean CEE the report shows beside each model's best, as (label,
    /// method).
    pub beside: Vec<(String, String)>,
}

/// See [`PaperFindings::layer_trend`].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerTrend {
    /// The claim, as the report words it.
    pub claim: String,
    /// The method.
    pub method: String,
    /// The layer it does well on.
    pub good_layer: u8,
    /// The layer it does poorly on.
    pub poor_layer: u8,
    /// The model of its largest error.
    pub max_model: Coord,
    /// That model's body.
    pub max_body: String,
}

/// See [`PaperFindings::best_on_some`].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BestOnSome {
    /// The claim, as the report words it.
    pub claim: String,
    /// The method.
    pub method: String,
    /// The last layer of the models counted.
    pub up_to_layer: u8,
}

/// See [`PaperFindings::large_error`].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LargeError {
    /// The claim, as the report words it.
    pub claim: String,
    /// The method.
    pub method: String,
    /// The model.
    pub model: Coord,
    /// The view.
    pub view: View,
    /// The CEE, pixels, above which the report counts the error as large.
    pub large_px: f64,
}

/// The paper's findings (parsed once from the embedded `paper_findings.toml`).
pub fn paper_findings() -> &'static PaperFindings {
    static FINDINGS: OnceLock<PaperFindings> = OnceLock::new();
    FINDINGS.get_or_init(|| {
        // The file is a fixed asset of this crate, parsed in its tests: failing here is a
        // build defect, not an input error.
        toml::from_str(include_str!("paper_findings.toml"))
            .expect("the embedded paper_findings.toml parses")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_findings_parse_and_name_registered_methods() {
        let f = paper_findings();
        let methods = [
            &f.versatile.method,
            &f.close.method,
            &f.close.to,
            &f.best_on.method,
            &f.layer_trend.method,
            &f.best_on_some.method,
            &f.large_error.method,
        ];
        for m in methods
            .into_iter()
            .chain(f.maximum_on.iter().map(|m| &m.method))
            .chain(f.best_on.beside.iter().map(|(_, m)| m))
        {
            assert!(crate::methods::entry(m).is_some(), "{m} is not a method");
        }
        assert_eq!(f.maximum_on.len(), 2);
    }

    #[test]
    fn an_unknown_key_is_refused() {
        let text =
            include_str!("paper_findings.toml").replace("body = \"Juno\"", "bodie = \"Juno\"");
        let err = toml::from_str::<PaperFindings>(&text)
            .unwrap_err()
            .to_string();
        assert!(err.contains("bodie"), "{err}");
    }
}
