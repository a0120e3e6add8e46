//! What to run of a study or a sweep, and where: the options, the share of the images a
//! machine takes (`--shard K/N`) and the progress reports a run sends.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::cube::spec::Coord;
use super::view::View;

/// What to run of a study, and where.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// The output directory.
    pub out_dir: PathBuf,
    /// Smoke run: the spec's `[render.quick]` resolution and samples.
    pub quick: bool,
    /// Only these models (cube coordinates).
    pub only: Option<Vec<Coord>>,
    /// Only these views (default: the spec's).
    pub views: Option<Vec<View>>,
    /// Only this share of the images (`--shard K/N`): its rows go to `OUT/shards/`, and
    /// `study report` makes the tables of all shards.
    pub shard: Option<Shard>,
}

/// Progress reports of a run or a sweep (`run_study`, `run_sweep`).
#[derive(Clone, Copy, Debug)]
pub enum RunProgress<'a> {
    /// A stage begins.
    Stage(&'a str),
    /// The images are known: `total`, of which `to_render` need rendering.
    Images {
        /// Images in the run.
        total: usize,
        /// Images without a current render.
        to_render: usize,
    },
    /// One image finished a stage (rendered or analysed).
    Image {
        /// Its name.
        name: &'a str,
    },
}

/// Shard `index` of `count` (0-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard, `0..count`.
    pub index: usize,
    /// How many shards the run is split into.
    pub count: usize,
}

impl Shard {
    /// Parses `K/N` with `0 ≤ K < N`.
    pub fn parse(text: &str) -> std::result::Result<Shard, String> {
        let (k, n) = text
            .split_once('/')
            .ok_or_else(|| format!("{text:?} is not K/N (e.g. 0/4)"))?;
        let index: usize = k
            .trim()
            .parse()
            .map_err(|_| format!("{text:?}: shard {k:?} is not a whole number"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("{text:?}: count {n:?} is not a whole number"))?;
        if count == 0 {
            return Err(format!("{text:?}: the count must be at least 1"));
        }
        if index >= count {
            return Err(format!(
                "{text:?}: shards count from 0, so K must be below N (0..={})",
                count - 1
            ));
        }
        Ok(Shard { index, count })
    }

    /// Whether image `i` (in the run's order) is this shard's.
    pub fn owns(&self, i: usize) -> bool {
        i % self.count == self.index
    }

    /// `K-of-N`, the shard file's stem.
    pub fn stem(&self) -> String {
        format!("{}-of-{}", self.index, self.count)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}
