//! The study harness: the shape cube and the study built on it.
//!
//! Data flows one way: the [`spec`] (with its [`render_plan`] and [`sweep_spec`]) → the
//! [`cube`] (normalised and morphed models) → one scene per model and [`view`], rendered into
//! the image store ([`images`]) → the centroiding methods ([`estimates`]) → the results
//! [`table`], the evaluation of the selection methods ([`selection`]), the error and final
//! cubes ([`error_cubes`]) and their CSV [`export`], [`plots`] and the [`report`] (which sets the
//! paper's findings, data in [`paper_findings`], beside the run's).
//! The value types a run passes along ([`options`], [`outcome`], [`results`],
//! [`sweep_results`]) sit below the stages; the [`executor`] renders and analyses a list of
//! images; [`run`] and [`sweep`] drive it (a sweep runs one study per value of a swept
//! setting); [`shard`] writes a machine's share, and [`mod@merge`] joins the shards. Nothing here
//! is needed to analyse a single image. [`knowledge`] is the shape-knowledge study of CbC,
//! which `study run` runs for a spec with a `[knowledge]` part.

pub mod cube;
pub mod error_cubes;
pub mod estimates;
pub mod executor;
pub mod export;
pub mod fingerprint;
pub mod images;
pub mod knowledge;
pub mod merge;
pub mod options;
pub mod outcome;
pub mod paper_findings;
pub mod plots;
pub mod render_plan;
pub mod report;
pub mod results;
pub mod run;
pub mod scene_files;
pub mod selection;
pub mod shard;
pub mod spec;
pub mod stale;
pub mod sweep;
pub mod sweep_results;
pub mod sweep_spec;
pub mod table;
pub mod view;

pub use merge::merge;
pub use options::{RunOptions, RunProgress, Shard};
pub use outcome::StudyOutcome;
pub use run::run_study;
pub use spec::StudySpec;
pub use sweep::run_sweep;
pub use view::View;
