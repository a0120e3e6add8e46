//! Writing files atomically: each goes to a temporary beside its final name and is renamed over
//! it once complete ([`renderer::output::write_atomically`]), so an interrupted run never leaves
//! a half-written table, report or plot under a final name.

use std::path::Path;

use serde::Serialize;

use crate::error::{AnalysisError, Result};

/// Writes `bytes` to `path` atomically.
pub fn bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(renderer::output::write_atomically(path, |w| {
        std::io::Write::write_all(w, bytes)
    })?)
}

/// Encodes `img` as PNG and writes it to `path` atomically.
pub fn png<P: image::PixelWithColorType>(
    path: &Path,
    img: &image::ImageBuffer<P, Vec<P::Subpixel>>,
) -> Result<()>
where
    [P::Subpixel]: image::EncodableLayout,
{
    let mut encoded = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut encoded),
        image::ImageFormat::Png,
    )
    .map_err(|e| AnalysisError::Output {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    bytes(path, &encoded)
}

/// Writes `text` to `path` atomically.
pub fn text(path: &Path, text: &str) -> Result<()> {
    bytes(path, text.as_bytes())
}

/// Writes `value` as pretty JSON, then a line break, to `path` atomically.
pub fn json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = pretty_json(path, value)?;
    self::text(path, &(text + "\n"))
}

/// `value` as pretty JSON; an error naming `path` when it cannot be written as JSON.
pub fn pretty_json<T: Serialize>(path: &Path, value: &T) -> Result<String> {
    serde_json::to_string_pretty(value).map_err(|e| AnalysisError::Output {
        path: path.to_owned(),
        message: e.to_string(),
    })
}
