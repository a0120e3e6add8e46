//! One method's outcome on one image: the cells every table of outcomes shares
//! ([`EstimateRecord`]), and `analyze`'s record of it (docs/conventions.md §6) with its JSON and
//! CSV forms.

use serde::{Deserialize, Serialize};

use crate::csv::{CsvTable, num, opt_text, text};
use crate::error::{AnalysisError, Refusal};
use crate::methods::{Context, Estimate};

/// A method's outcome on one image as every table of outcomes records it: the estimate scored
/// against the true centre, or the refusal's stable code and message, never both. The one
/// place an `Estimate` or `Refusal` becomes cells; `analyze`'s [`MethodResult`], the study's
/// rows and the knowledge study's rows are each filled from it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EstimateRecord {
    /// Estimated centre, image coordinates (docs/conventions.md §1).
    pub u: Option<f64>,
    /// See `u`.
    pub v: Option<f64>,
    /// Apparent radius the method measured (CLS, EF, CbC with a range search).
    pub radius_px: Option<f64>,
    /// Range from that radius ([`Estimate::range`]).
    pub range: Option<f64>,
    /// `|(u, v) − com_px|`, when the true centre is known.
    pub cee_px: Option<f64>,
    /// The background level subtracted before weighting (CoB, IWC).
    pub background: Option<f64>,
    /// The refusal's stable code ([`Refusal::code`]).
    pub refusal_code: Option<String>,
    /// The refusal's message.
    pub refusal_message: Option<String>,
}

impl EstimateRecord {
    /// The record of `outcome`, scored against `com_px` when it is known.
    pub fn of(
        outcome: &Result<Estimate, Refusal>,
        ctx: &Context,
        com_px: Option<[f64; 2]>,
    ) -> Self {
        match outcome {
            Ok(e) => Self {
                u: Some(e.u),
                v: Some(e.v),
                radius_px: e.radius_px,
                range: e.range(ctx),
                cee_px: com_px.map(|c| e.cee(c)),
                background: e.background,
                ..Self::default()
            },
            Err(refusal) => Self::refused(refusal.code(), refusal.to_string()),
        }
    }

    /// The record of a refusal (or of any reason no estimate exists) with its code and message.
    pub fn refused(code: &str, message: impl Into<String>) -> Self {
        Self {
            refusal_code: Some(code.to_owned()),
            refusal_message: Some(message.into()),
            ..Self::default()
        }
    }

    /// The centre-of-mass error over `bounding_radius_px`, the apparent radius of the model's
    /// bounding sphere (comparable across framings).
    pub fn cee_rel(&self, bounding_radius_px: f64) -> Option<f64> {
        self.cee_px.map(|cee| cee / bounding_radius_px)
    }
}

/// `image`, `method`, the estimate (`u`, `v`, `radius_px`, `range`), `cee_px` against the
/// sidecar's `com_px`, or `error` (the message) with `error_code` (the refusal's stable code,
/// or the input error's: `io`, `decode`, ...) and no numbers; plus the background level CoB and
/// IWC subtracted and the method's run time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodResult {
    pub image: String,
    pub method: String,
    pub u: Option<f64>,
    pub v: Option<f64>,
    pub radius_px: Option<f64>,
    pub range: Option<f64>,
    pub cee_px: Option<f64>,
    pub error: Option<String>,
    /// The stable code of `error` ([`Refusal::code`], [`AnalysisError::code`]; not in §6).
    pub error_code: Option<String>,
    /// The background level subtracted before weighting (CoB, IWC; not in §6).
    pub background: Option<f64>,
    /// Wall time of the method on this image (not in §6; 0 when it did not run).
    pub seconds: f64,
    /// For `auto` and `auto-all`: the method the selector chose, whose estimate this is (not in
    /// §6).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chosen_method: Option<String>,
    /// For `auto` and `auto-all`: the cube cell the selector predicted, `l-r-c` (not in §6).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub predicted_cell: Option<String>,
}

impl MethodResult {
    /// The record of `outcome`; `com_px` is the true centre when a sidecar gives one.
    pub fn new(
        image: &str,
        method: &str,
        outcome: &Result<Estimate, Refusal>,
        ctx: &Context,
        com_px: Option<[f64; 2]>,
        seconds: f64,
    ) -> Self {
        Self::of_record(
            image,
            method,
            EstimateRecord::of(outcome, ctx, com_px),
            seconds,
        )
    }

    /// The record of a method that could not run on the image (unreadable image or sidecar).
    pub fn failed(image: &str, method: &str, error: &AnalysisError) -> Self {
        let record = EstimateRecord::refused(error.code(), error.to_string());
        Self::of_record(image, method, record, 0.0)
    }

    /// The record of `method` on `image` from its cells ([`EstimateRecord`]).
    pub fn of_record(image: &str, method: &str, record: EstimateRecord, seconds: f64) -> Self {
        Self {
            image: image.to_owned(),
            method: method.to_owned(),
            u: record.u,
            v: record.v,
            radius_px: record.radius_px,
            range: record.range,
            cee_px: record.cee_px,
            error: record.refusal_message,
            error_code: record.refusal_code,
            background: record.background,
            seconds,
            chosen_method: None,
            predicted_cell: None,
        }
    }

    /// The CSV form of results: `image,method,u,v,radius_px,range,cee_px,error_code,error,
    /// background,seconds` (empty cells for nulls, text quoted when needed).
    pub fn csv_table() -> CsvTable<'static, MethodResult> {
        CsvTable::new()
            .column("image", |r: &MethodResult| text(&r.image))
            .column("method", |r| text(&r.method))
            .column("u", |r| num(r.u))
            .column("v", |r| num(r.v))
            .column("radius_px", |r| num(r.radius_px))
            .column("range", |r| num(r.range))
            .column("cee_px", |r| num(r.cee_px))
            .column("error_code", |r| opt_text(r.error_code.as_deref()))
            .column("error", |r| opt_text(r.error.as_deref()))
            .column("background", |r| num(r.background))
            .column("seconds", |r| format!("{:.6}", r.seconds))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_and_csv() {
        let ctx = Context::default();
        let ok = Ok(Estimate {
            u: 3.0,
            v: 4.0,
            radius_px: None,
            background: Some(2.5),
            range: None,
        });
        let r = MethodResult::new("a.png", "cob", &ok, &ctx, Some([0.0, 0.0]), 0.5);
        assert_eq!(r.cee_px, Some(5.0));
        let table = MethodResult::csv_table();
        assert_eq!(table.line(&r), "a.png,cob,3,4,,,5,,,2.5,0.500000");
        assert_eq!(
            table.header(),
            "image,method,u,v,radius_px,range,cee_px,error_code,error,background,seconds"
        );
        let err = Err(Refusal::Blank);
        let r = MethodResult::new("b,c.png", "ef", &err, &ctx, Some([0.0, 0.0]), 0.0);
        assert!(r.u.is_none() && r.cee_px.is_none());
        assert_eq!(r.error_code.as_deref(), Some("blank"));
        assert_eq!(
            r.error.as_deref(),
            Some(Refusal::Blank.to_string().as_str())
        );
        assert!(
            table
                .line(&r)
                .starts_with("\"b,c.png\",ef,,,,,,blank,blank image")
        );
        let json = serde_json::to_value(&r).unwrap();
        assert!(json["u"].is_null() && json["radius_px"].is_null());
        assert_eq!(json["error_code"], "blank");
        let back: MethodResult = serde_json::from_value(json).unwrap();
        assert_eq!(back, r);
        let io = AnalysisError::Invalid("bad".into());
        let r = MethodResult::failed("d.png", "cls", &io);
        assert_eq!(r.error_code.as_deref(), Some("invalid"));
        assert_eq!(r.error.as_deref(), Some("invalid input: bad"));
    }
}
