//! The study harness: the shape cube and the study built on it.
//!
//! Data flows one way: the [`spec`] → the [`cube`] (normalised and morphed models) → one scene
//! per model and [`view`], rendered into the image store ([`images`]) → the centroiding methods
//! ([`estimates`]) → the results [`table`], error and final [`cubes`] and their CSV [`export`],
//! [`plots`] and the [`report`]. [`run`] joins the stages; [`sweep`] runs one study per value
//! of a swept setting; [`shard`] splits either over machines and merges the shards. Nothing
//! here is needed to analyse a single image.

pub mod cube;
pub mod cubes;
pub mod estimates;
pub mod export;
pub mod fingerprint;
pub mod images;
pub mod plots;
pub mod report;
pub mod run;
pub mod scene_files;
pub mod shard;
pub mod spec;
pub mod stale;
pub mod sweep;
pub mod table;
pub mod view;

pub use run::{RunOptions, RunProgress, StudyOutcome, run_study};
pub use shard::{Shard, merge};
pub use spec::StudySpec;
pub use sweep::run_sweep;
pub use view::View;
