//! The renderer's one error type.
//!
//! Every message is complete by itself: a variant shows its cause in its text and exposes no
//! [`source`](std::error::Error::source), so printing the error chain (`anyhow`'s `{:#}`, which
//! the binaries use) says each thing once.

use std::path::PathBuf;

/// Everything that can go wrong while reading a scene, loading geometry or writing outputs.
///
/// Every variant that concerns a file names it, so that a user reading the message knows which
/// input to fix.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// A file could not be read or written.
    ///
    /// The message shows the I/O error, so the variant does not also expose it as
    /// [`source`](std::error::Error::source): a chain printer (`anyhow`'s `{:#}`) would print
    /// the cause twice.
    #[error("{path}: {error}")]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The underlying I/O error (shown in the message, not returned as the source).
        error: std::io::Error,
    },
    /// The scene file is not valid TOML or does not match the scene schema.
    #[error("{path}: {message}")]
    SceneSyntax {
        /// The scene file.
        path: PathBuf,
        /// What the parser reported (includes the key and the line).
        message: String,
    },
    /// A scene value is out of range or inconsistent.
    #[error("{path}: `{key}`: {message}")]
    SceneValue {
        /// The scene file.
        path: PathBuf,
        /// The dotted key at fault, e.g. `camera.fov_deg`.
        key: String,
        /// What is wrong with it.
        message: String,
    },
    /// A mesh file is malformed or cannot serve as a closed body.
    #[error("{path}: {message}")]
    Mesh {
        /// The mesh file (or a description of an in-memory mesh).
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A file exists but could not be decoded as an image.
    #[error("{path}: cannot decode image: {message}")]
    Decode {
        /// The image file.
        path: PathBuf,
        /// What the decoder reported.
        message: String,
    },
    /// The image format (extension, channel layout or sample type) is not supported.
    #[error("{path}: unsupported image: {message}")]
    Unsupported {
        /// The image file.
        path: PathBuf,
        /// What is not supported.
        message: String,
    },
    /// An image in memory is malformed (size mismatch, empty, NaN pixels, bad bit depth).
    #[error("invalid image: {0}")]
    InvalidImage(String),
    /// A sidecar is not valid JSON (or a field has the wrong type).
    #[error("{path}: bad sidecar: {message}")]
    Sidecar {
        /// The sidecar file.
        path: PathBuf,
        /// What the parser reported.
        message: String,
    },
    /// An image or sidecar could not be encoded.
    #[error("{path}: cannot write output: {message}")]
    Output {
        /// The output file.
        path: PathBuf,
        /// The encoder's message.
        message: String,
    },
    /// The render was stopped through its cancellation flag before it finished
    /// ([`crate::integrator::render_cancellable`]); nothing was written.
    #[error("the render was cancelled")]
    Cancelled,
}

impl RenderError {
    /// Shorthand for an I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, error: std::io::Error) -> Self {
        RenderError::Io {
            path: path.into(),
            error,
        }
    }

    /// Shorthand for a mesh error on `path`.
    pub fn mesh(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        RenderError::Mesh {
            path: path.into(),
            message: message.into(),
        }
    }
}

/// Result alias for the renderer.
pub type Result<T, E = RenderError> = std::result::Result<T, E>;

/// A binary's top-level error about `path`: "`doing` PATH: " put before the error unless its
/// message already names PATH, so that each thing is said once.
pub fn about_file(
    path: &std::path::Path,
    doing: &str,
    e: impl Into<anyhow::Error>,
) -> anyhow::Error {
    let e = e.into();
    let p = path.display().to_string();
    if format!("{e:#}").contains(&p) {
        e
    } else {
        e.context(format!("{doing} {p}"))
    }
}
