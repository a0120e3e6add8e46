//! The crate's error types (each message complete by itself: no variant both shows its cause
//! and returns it as `source()`, so a printed chain says each thing once): [`AnalysisError`] for input/output failures and bad input, and
//! [`Refusal`], the documented reasons a centroiding method gives no estimate.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// A failure of the analysis crate other than a method's refusal: reading, decoding, an
/// unsupported format, a bad sidecar or malformed input. A method's refusal can be carried as
/// [`AnalysisError::Refused`] where both meet (the binaries).
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// Reading or writing a file failed. The message shows the I/O error, which is therefore
    /// not also returned as the [`source`](std::error::Error::source) (printing the chain
    /// would say it twice).
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// The file exists but could not be decoded as an image.
    #[error("{path}: cannot decode image: {message}")]
    Decode { path: PathBuf, message: String },
    /// The image format (extension, channel layout or sample type) is not supported.
    #[error("{path}: unsupported image: {message}")]
    Unsupported { path: PathBuf, message: String },
    /// The ground-truth sidecar is missing a field or is not valid JSON.
    #[error("{path}: bad sidecar: {message}")]
    Sidecar { path: PathBuf, message: String },
    /// An argument or an image is malformed (size mismatch, NaN pixels, bad option).
    #[error("invalid input: {0}")]
    Invalid(String),
    /// A study or cube spec is not valid TOML or does not match the schema.
    #[error("{path}: {message}")]
    SpecSyntax { path: PathBuf, message: String },
    /// A study or cube spec value is out of range or inconsistent.
    #[error("{path}: `{key}`: {message}")]
    Spec {
        path: PathBuf,
        key: String,
        message: String,
    },
    /// A method selector file (`selector.json`) is malformed, not a selector, or names methods
    /// this build does not know at the version it was trained with.
    #[error("{path}: bad selector: {message}")]
    Selector { path: PathBuf, message: String },
    /// An output (table, record, plot, report) could not be encoded.
    #[error("{path}: cannot write output: {message}")]
    Output { path: PathBuf, message: String },
    /// The renderer failed (scene, mesh, or image output): its error names the file. Its I/O
    /// and image errors convert to [`Io`](Self::Io), [`Decode`](Self::Decode),
    /// [`Unsupported`](Self::Unsupported) and [`Invalid`](Self::Invalid) instead, so their codes
    /// do not depend on which crate read the file.
    #[error(transparent)]
    Render(renderer::RenderError),

    /// A method declined to estimate.
    #[error(transparent)]
    Refused(#[from] Refusal),
}

impl From<renderer::RenderError> for AnalysisError {
    fn from(e: renderer::RenderError) -> Self {
        use renderer::RenderError as R;
        match e {
            R::Io { path, error } => Self::Io { path, error },
            R::Decode { path, message } => Self::Decode { path, message },
            R::Unsupported { path, message } => Self::Unsupported { path, message },
            R::InvalidImage(message) => Self::Invalid(message),
            R::Sidecar { path, message } => Self::Sidecar { path, message },
            other => Self::Render(other),
        }
    }
}

impl AnalysisError {
    pub(crate) fn io(path: impl Into<PathBuf>, error: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            error,
        }
    }

    /// A short stable code for the error (`io`, `decode`, ..., or the refusal's code), for tables.
    pub fn code(&self) -> &'static str {
        match self {
            Self::Io { .. } => "io",
            Self::Decode { .. } => "decode",
            Self::Unsupported { .. } => "unsupported",
            Self::Sidecar { .. } => "sidecar",
            Self::Invalid(_) => "invalid",
            Self::SpecSyntax { .. } | Self::Spec { .. } => "spec",
            Self::Selector { .. } => "selector",
            Self::Output { .. } => "output",
            Self::Render(_) => "render",
            Self::Refused(r) => r.code(),
        }
    }
}

/// Why a centroiding method gives no estimate for an image: the error type of
/// [`crate::Method::estimate`].
///
/// `Copy`, so a study can count and tabulate refusals cheaply; each variant has a stable
/// snake_case [`code`](Refusal::code) (also its serde form) and a fixed message (`Display`).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    thiserror::Error,
)]
#[serde(rename_all = "snake_case")]
pub enum Refusal {
    /// No pixel rises above the background: there is nothing to centroid.
    #[error("blank image: no pixel above the background")]
    Blank,
    /// Every pixel has the same non-zero value, or the background sits at the brightest level
    /// (a saturated frame): there is no body to find.
    #[error("saturated image: no contrast between body and background")]
    Saturated,
    /// The body touches the image border, so its outline (and centre) is not fully in view.
    #[serde(rename = "border")]
    #[error("the body touches the image border")]
    TouchesBorder,
    /// The image is empty or holds a NaN or infinite pixel.
    #[error("invalid image: empty, or a pixel is NaN or infinite")]
    InvalidImage,
    /// The method needs the lighting (phase angle, Sun azimuth) and none was given.
    #[serde(rename = "no_lighting")]
    #[error(
        "the lighting (phase and Sun azimuth) is unknown: give a sidecar or --phase-deg/--azimuth-deg"
    )]
    MissingLighting,
    /// The phase is so high that almost none of a sphere's disc is lit (lit fraction below 0.1 %).
    #[error("almost none of the disc is lit at this phase (lit fraction below 0.1 %)")]
    Unlit,
    /// The body is too small for the method (CLS: a sphere radius below 2 px).
    #[error("the body is too small for the method (radius below 2 px)")]
    TooSmall,
    /// The limb-based method found too few usable limb points to fit an outline.
    #[error("no usable limb: fewer than 12 limb points")]
    NoLimb,
    /// The limb points do not determine an ellipse (too few, coincident, collinear, or their
    /// best conic is not an ellipse).
    #[error("fit failed: the limb points do not determine an ellipse")]
    NotAnEllipse,
    /// The fitted outline is implausible (larger than 4 image sizes, or not finite).
    #[error("fit failed: the fitted ellipse is implausibly large or not finite")]
    ImplausibleFit,
    /// No template correlates positively with the image (CLS).
    #[error("fit failed: no template correlates with the image")]
    NoCorrelation,
    /// A search or fit ended on a non-finite answer.
    #[error("fit failed: the search ended on a non-finite answer")]
    FitFailed,
    /// The method correlates with a shape model and none was given (CbC).
    #[serde(rename = "no_shape_model")]
    #[error("no shape model given: CbC needs one (--shape-model)")]
    NoShapeModel,
    /// The method renders the body at the image's geometry and it is unknown, or not this
    /// image's (CbC: no sidecar geometry, a size other than the image's, no reflectance model).
    #[serde(rename = "no_geometry")]
    #[error(
        "the image's geometry is unknown: CbC needs its sidecar (camera, Sun, attitude, BRDF) at the image's size"
    )]
    NoGeometry,
    /// The shape model's template at the a-priori geometry is not wholly inside the frame (or
    /// the camera is inside the model).
    #[serde(rename = "template_off_image")]
    #[error("the shape model's template at the a-priori geometry is not inside the frame")]
    TemplateOffImage,
    /// The method chooses another from the image's shape features and no selector was given
    /// (`auto`).
    #[serde(rename = "no_selector")]
    #[error("no selector given: auto chooses its method with one (--selector FILE)")]
    NoSelector,
}

impl Refusal {
    /// Every refusal, in declaration order (for tables and tests).
    pub const ALL: [Refusal; 16] = [
        Self::Blank,
        Self::Saturated,
        Self::TouchesBorder,
        Self::InvalidImage,
        Self::MissingLighting,
        Self::Unlit,
        Self::TooSmall,
        Self::NoLimb,
        Self::NotAnEllipse,
        Self::ImplausibleFit,
        Self::NoCorrelation,
        Self::FitFailed,
        Self::NoShapeModel,
        Self::NoGeometry,
        Self::TemplateOffImage,
        Self::NoSelector,
    ];

    /// A short stable snake_case code (`blank`, `saturated`, `border`, ...), for tables; the
    /// same string as the serde form.
    pub fn code(self) -> &'static str {
        match self {
            Self::Blank => "blank",
            Self::Saturated => "saturated",
            Self::TouchesBorder => "border",
            Self::InvalidImage => "invalid_image",
            Self::MissingLighting => "no_lighting",
            Self::Unlit => "unlit",
            Self::TooSmall => "too_small",
            Self::NoLimb => "no_limb",
            Self::NotAnEllipse => "not_an_ellipse",
            Self::ImplausibleFit => "implausible_fit",
            Self::NoCorrelation => "no_correlation",
            Self::FitFailed => "fit_failed",
            Self::NoShapeModel => "no_shape_model",
            Self::NoGeometry => "no_geometry",
            Self::TemplateOffImage => "template_off_image",
            Self::NoSelector => "no_selector",
        }
    }

    /// The refusal with code `code`, if any.
    pub fn from_code(code: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|r| r.code() == code)
    }
}

/// Result type of the analysis crate.
pub type Result<T, E = AnalysisError> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_unique_snake_case_and_match_serde() {
        let mut seen = std::collections::HashSet::new();
        for r in Refusal::ALL {
            let code = r.code();
            assert!(seen.insert(code), "duplicate code {code}");
            assert!(
                code.chars().all(|c| c.is_ascii_lowercase() || c == '_'),
                "{code}"
            );
            assert_eq!(serde_json::to_string(&r).unwrap(), format!("\"{code}\""));
            assert_eq!(
                serde_json::from_str::<Refusal>(&format!("\"{code}\"")).unwrap(),
                r
            );
            assert_eq!(Refusal::from_code(code), Some(r));
            assert!(!r.to_string().is_empty());
            let e = AnalysisError::from(r);
            assert_eq!((e.code(), e.to_string()), (code, r.to_string()));
        }
        assert_eq!(Refusal::from_code("nope"), None);
    }
}
