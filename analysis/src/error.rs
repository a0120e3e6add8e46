//! The crate's one error type: input/output failures and the reasons a method gives no estimate.

use std::path::PathBuf;

/// Every failure of the analysis crate.
///
/// The variants from [`AnalysisError::Blank`] on are the documented reasons a centroiding
/// method declines to estimate; a method returns one of them instead of a number.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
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
    /// An output (table, record, plot, report) could not be encoded.
    #[error("{path}: cannot write output: {message}")]
    Output { path: PathBuf, message: String },
    /// The renderer failed (scene, mesh, or image output): its error names the file.
    #[error(transparent)]
    Render(#[from] renderer::RenderError),

    /// No pixel rises above the background: there is nothing to centroid.
    #[error("blank image: no pixel above the background")]
    Blank,
    /// Every pixel has the same non-zero value (e.g. fully saturated): there is no body to find.
    #[error("saturated image: no contrast between body and background")]
    Saturated,
    /// The body touches the image border, so its outline (and centre) is not fully in view.
    #[error("the body touches the image border")]
    TouchesBorder,
    /// The method needs the lighting (phase angle, Sun azimuth) and none was given.
    #[error(
        "the lighting (phase and Sun azimuth) is unknown: give a sidecar or --phase-deg/--azimuth-deg"
    )]
    MissingLighting,
    /// The limb-based method found too few lit-limb points to fit an outline.
    #[error("no usable limb: {0}")]
    NoLimb(String),
    /// A fit or search did not converge to a valid answer.
    #[error("fit failed: {0}")]
    FitFailed(String),
}

impl AnalysisError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }

    /// A short stable code for the error (`blank`, `saturated`, `border`, ...), for tables.
    pub fn code(&self) -> &'static str {
        match self {
            Self::Io { .. } => "io",
            Self::Decode { .. } => "decode",
            Self::Unsupported { .. } => "unsupported",
            Self::Sidecar { .. } => "sidecar",
            Self::Invalid(_) => "invalid",
            Self::SpecSyntax { .. } | Self::Spec { .. } => "spec",
            Self::Output { .. } => "output",
            Self::Render(_) => "render",
            Self::Blank => "blank",
            Self::Saturated => "saturated",
            Self::TouchesBorder => "border",
            Self::MissingLighting => "no_lighting",
            Self::NoLimb(_) => "no_limb",
            Self::FitFailed(_) => "fit_failed",
        }
    }
}

/// Result type of the analysis crate.
pub type Result<T, E = AnalysisError> = std::result::Result<T, E>;
