//! Studies spread over machines: `--shard K/N` runs a disjoint, deterministic share of a run's
//! images, and `study report DIR…` merges the shards into the tables, plots and report of one
//! run.
//!
//! The images of a run (`study run` or `study sweep`) are listed in a fixed order (models in
//! cube order × views, and for a sweep point after point; images two sweep points share are
//! listed once); image `i` belongs to shard `i mod N`, `K` counting from 0 (a SLURM array
//! `--array=0-(N−1)` passes `$SLURM_ARRAY_TASK_ID` as it is). Every shard must be given the same
//! spec and options; each checks nothing of the others while it runs, and the merge checks that
//! they agree and that every image is there exactly once.
//!
//! A shard renders and analyses its images into the output directory as a whole run would
//! (`renders/`, `estimates/`, or a sweep's `points/`), resumably, and writes its rows to
//! `OUT/shards/K-of-N.json` (atomically, at its end). Shards may share one output directory
//! (one file system) or have one each; `study report` reads the shard files of every
//! directory it is given and writes the merged outputs into the first (or `--out`). Its tables
//! (`results.*`, `error_cubes.*`, `final_cube.*`, a sweep's `sweep_summary.csv` and
//! `usable.csv`) equal those of the same study run in one piece, byte for byte; the method
//! times (`timings.csv`) and stage times naturally differ.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::cube::spec::Coord;
use super::executor::Executed;
use super::options::RunOptions;
pub use super::options::Shard;
use super::outcome::{StudyOutcome, Timings};
use super::spec::StudySpec;
use super::table::Row;
use super::view::View;
use crate::atomic_write;
use crate::error::{AnalysisError, Result};

/// The result of one task (an image of one sweep point) in a shard file.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ShardEntry {
    /// The task's index in the run's order.
    pub task: usize,
    /// Its rows (with the method seconds), when it succeeded.
    #[serde(default)]
    pub rows: Vec<Row>,
    /// Why it failed, when it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
}

impl ShardEntry {
    /// The entry of task `task`.
    pub fn new(task: usize, result: std::result::Result<Vec<Row>, String>) -> ShardEntry {
        match result {
            Ok(rows) => ShardEntry {
                task,
                rows,
                failure: None,
            },
            Err(e) => ShardEntry {
                task,
                rows: Vec::new(),
                failure: Some(e),
            },
        }
    }
}

/// What a shard writes: the run it belongs to and its rows.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ShardFile {
    /// `run` or `sweep`.
    pub kind: String,
    /// The spec, as read.
    pub spec: StudySpec,
    /// The shapes directory resolved against the spec's path.
    pub shapes_dir: Option<PathBuf>,
    /// `--quick`.
    pub quick: bool,
    /// `--only`.
    pub only: Option<Vec<Coord>>,
    /// `--views`.
    pub views: Option<Vec<View>>,
    /// This shard.
    pub shard: Shard,
    /// Every task of the run, by image name, in order (all shards list the same).
    pub tasks: Vec<String>,
    /// This shard's tasks.
    pub entries: Vec<ShardEntry>,
    /// Stage times of this shard.
    #[serde(default)]
    pub timings: Timings,
}

impl ShardFile {
    /// The file of `shard` of a run of `spec` with `opts`.
    pub(crate) fn new(
        kind: &str,
        spec: &StudySpec,
        shapes_dir: Option<PathBuf>,
        opts: &RunOptions,
        shard: Shard,
        tasks: Vec<String>,
        entries: Vec<ShardEntry>,
    ) -> ShardFile {
        ShardFile {
            kind: kind.into(),
            spec: spec.clone(),
            shapes_dir,
            quick: opts.quick,
            only: opts.only.clone(),
            views: opts.views.clone(),
            shard,
            tasks,
            entries,
            timings: Timings::default(),
        }
    }

    /// Rows held.
    pub fn row_count(&self) -> usize {
        self.entries.iter().map(|e| e.rows.len()).sum()
    }

    /// The failed images, by name.
    pub fn failures(&self, names: &[String]) -> Vec<(String, String)> {
        self.entries
            .iter()
            .filter_map(|e| Some((names[e.task].clone(), e.failure.clone()?)))
            .collect()
    }

    /// The path of `shard`'s file in `out`.
    pub fn path(out: &Path, shard: Shard) -> PathBuf {
        out.join("shards").join(format!("{}.json", shard.stem()))
    }

    /// Writes the file into `out/shards/` atomically, with `timings`.
    pub(crate) fn write(mut self, out: &Path, timings: Timings) -> Result<()> {
        self.timings = timings;
        let dir = out.join("shards");
        std::fs::create_dir_all(&dir).map_err(|e| AnalysisError::io(&dir, e))?;
        atomic_write::json(&Self::path(out, self.shard), &self)
    }

    /// Reads a shard file.
    pub fn read(path: &Path) -> Result<ShardFile> {
        let text = std::fs::read_to_string(path).map_err(|e| AnalysisError::io(path, e))?;
        serde_json::from_str(&text).map_err(|e| {
            AnalysisError::Invalid(format!("{}: not a shard file: {e}", path.display()))
        })
    }
}

/// Every shard file in `dirs` (`DIR/shards/*.json`), checked to be the shards of one run:
/// the same kind, spec, options and count, each shard once, and between them every task once.
pub fn read_shards(dirs: &[PathBuf]) -> Result<Vec<ShardFile>> {
    let mut files: Vec<(PathBuf, ShardFile)> = Vec::new();
    for dir in dirs {
        let sd = dir.join("shards");
        let entries = std::fs::read_dir(&sd).map_err(|e| {
            AnalysisError::Invalid(format!(
                "{}: no shard files ({e}); run `study run|sweep … --shard K/N --out {}` first",
                sd.display(),
                dir.display()
            ))
        })?;
        let mut paths: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        paths.sort();
        for p in paths {
            let f = ShardFile::read(&p)?;
            files.push((p, f));
        }
    }
    let Some((first_path, first)) = files.first() else {
        return Err(AnalysisError::Invalid(format!(
            "no shard files in {}",
            dirs.iter()
                .map(|d| d.join("shards").display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    };
    let count = first.shard.count;
    let mut seen = vec![None::<&PathBuf>; count];
    for (p, f) in &files {
        let differs = |what: &str| {
            Err(AnalysisError::Invalid(format!(
                "{} and {} are shards of different runs: their {what} differ",
                first_path.display(),
                p.display()
            )))
        };
        if f.kind != first.kind {
            return differs("kinds (run or sweep)");
        }
        if f.spec != first.spec {
            return differs("specs");
        }
        if (f.quick, &f.only, &f.views) != (first.quick, &first.only, &first.views) {
            return differs("options (--quick, --only, --views)");
        }
        if f.shard.count != count {
            return differs("shard counts");
        }
        if f.tasks != first.tasks {
            return differs("image lists");
        }
        if let Some(other) = seen[f.shard.index] {
            return Err(AnalysisError::Invalid(format!(
                "shard {} is there twice: {} and {}",
                f.shard,
                other.display(),
                p.display()
            )));
        }
        seen[f.shard.index] = Some(p);
    }
    let missing: Vec<String> = (0..count)
        .filter(|&k| seen[k].is_none())
        .map(|k| format!("{k}/{count}"))
        .collect();
    if !missing.is_empty() {
        return Err(AnalysisError::Invalid(format!(
            "shards missing: {} (found {} of {count})",
            missing.join(", "),
            count - missing.len()
        )));
    }
    let mut covered = vec![false; first.tasks.len()];
    for (p, f) in &files {
        for e in &f.entries {
            if e.task >= covered.len() || covered[e.task] {
                return Err(AnalysisError::Invalid(format!(
                    "{}: task {} is out of range or in two shards",
                    p.display(),
                    e.task
                )));
            }
            covered[e.task] = true;
        }
    }
    if let Some(t) = covered.iter().position(|c| !c) {
        return Err(AnalysisError::Invalid(format!(
            "no shard holds image {} (task {t}): was a shard stopped before its end?",
            first.tasks[t]
        )));
    }
    Ok(files.into_iter().map(|(_, f)| f).collect())
}

/// The rows of every task of the merged shards, in the run's order, and the failures.
pub(crate) fn merged_rows(files: &[ShardFile]) -> (Vec<Vec<Row>>, Vec<(String, String)>) {
    let n = files[0].tasks.len();
    let mut results: Vec<Option<std::result::Result<Vec<Row>, String>>> = vec![None; n];
    for f in files {
        for e in &f.entries {
            results[e.task] = Some(match &e.failure {
                Some(msg) => Err(msg.clone()),
                None => Ok(e.rows.clone()),
            });
        }
    }
    let names = &files[0].tasks;
    let mut failures = Vec::new();
    let rows = results
        .into_iter()
        .enumerate()
        .map(|(t, r)| match r {
            Some(Ok(rows)) => rows,
            Some(Err(e)) => {
                failures.push((names[t].clone(), e));
                Vec::new()
            }
            None => Vec::new(),
        })
        .collect();
    (rows, failures)
}

/// Summed stage times of the shards.
pub(crate) fn summed(files: &[ShardFile]) -> Timings {
    let mut t = Timings::default();
    for f in files {
        t.cube += f.timings.cube;
        t.render += f.timings.render;
        t.methods += f.timings.methods;
    }
    t
}

/// What a shard of a run or a sweep (`kind`) writes instead of tables: its rows, by task, in
/// `DIR/shards/K-of-N.json` (`opts.out_dir`); returns the shard's outcome.
#[allow(clippy::too_many_arguments)]
pub(crate) fn write_shard(
    kind: &str,
    spec: &StudySpec,
    shapes_dir: Option<PathBuf>,
    opts: &RunOptions,
    shard: Shard,
    names: Vec<String>,
    ex: Executed,
    mut timings: Timings,
    t_start: Instant,
) -> Result<StudyOutcome> {
    let entries = ex
        .rows
        .into_iter()
        .enumerate()
        .filter_map(|(task, r)| r.map(|r| ShardEntry::new(task, r)))
        .collect();
    let failures_of = names.clone();
    let file = ShardFile::new(kind, spec, shapes_dir, opts, shard, names, entries);
    timings.total = t_start.elapsed().as_secs_f64();
    let outcome = StudyOutcome {
        images: ex.images,
        rendered: ex.rendered,
        estimated: ex.estimated,
        rows: file.row_count(),
        failures: file.failures(&failures_of),
        timings,
        out_dir: opts.out_dir.clone(),
    };
    file.write(&opts.out_dir, timings)?;
    Ok(outcome)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_split_disjointly() {
        assert_eq!(Shard::parse("0/4"), Ok(Shard { index: 0, count: 4 }));
        assert_eq!(Shard::parse(" 3 / 4 "), Ok(Shard { index: 3, count: 4 }));
        for bad in ["4/4", "1", "a/2", "0/0", "-1/3"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        assert!(Shard::parse("4/4").unwrap_err().contains("count from 0"));
        let shards: Vec<Shard> = (0..3).map(|k| Shard { index: k, count: 3 }).collect();
        for i in 0..30 {
            assert_eq!(shards.iter().filter(|s| s.owns(i)).count(), 1);
        }
    }
}
