//! What a run did: its images, rows and failures, and the seconds of each stage.

use std::path::PathBuf;

use serde::Serialize;

/// Wall-clock seconds of each stage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct Timings {
    /// Building or checking the cube.
    pub cube: f64,
    /// Rendering.
    pub render: f64,
    /// The methods.
    pub methods: f64,
    /// Tables, plots and the report.
    pub report: f64,
    /// All of it.
    pub total: f64,
}

/// What a run did.
#[derive(Clone, Debug, Serialize)]
pub struct StudyOutcome {
    /// Images in the run.
    pub images: usize,
    /// Images rendered now (the rest were current).
    pub rendered: usize,
    /// Method results computed now (the rest came from the store).
    pub estimated: usize,
    /// Rows of the results table.
    pub rows: usize,
    /// Images that failed, with the error.
    pub failures: Vec<(String, String)>,
    /// Stage times.
    pub timings: Timings,
    /// The output directory.
    pub out_dir: PathBuf,
}
