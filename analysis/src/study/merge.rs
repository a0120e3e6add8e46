//! `study report`: merges the shards of a run or a sweep (`OUT/shards/*.json`, from one or
//! more directories) and makes the tables, plots and report from all their rows.

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::executor::cube_for;
use super::options::RunProgress;
use super::outcome::StudyOutcome;
use super::shard::{merged_rows, read_shards, summed};
use super::spec::plan_of;
use super::view::View;
use crate::error::AnalysisError;
use crate::error::Result;

/// `study report DIR…`: merges the shard files of `dirs` into the tables, plots and report of
/// one run, written into `out`.
pub fn merge(
    dirs: &[PathBuf],
    out: &Path,
    progress: &(dyn Fn(RunProgress) + Sync),
) -> Result<StudyOutcome> {
    let t_start = Instant::now();
    let files = read_shards(dirs)?;
    let first = &files[0];
    let spec = &first.spec;
    let (rows, failures) = merged_rows(&files);
    let timings = summed(&files);
    let outcome = StudyOutcome {
        images: first.tasks.len(),
        rendered: 0,
        estimated: 0,
        rows: 0,
        failures,
        timings,
        out_dir: out.to_owned(),
    };
    let cube_dir = dirs[0].join("cube");
    let cube = cube_for(
        spec,
        first.shapes_dir.clone(),
        &cube_dir,
        first.only.clone(),
        progress,
    )?;
    let views: Vec<View> = first
        .views
        .clone()
        .unwrap_or_else(|| spec.study.views.clone());
    std::fs::create_dir_all(out).map_err(|e| AnalysisError::io(out, e))?;
    match first.kind.as_str() {
        "run" => {
            let plan = plan_of(spec, first.quick);
            super::run::finish_run(
                spec,
                &plan,
                &cube,
                &views,
                rows.into_iter().flatten().collect(),
                outcome,
                first.quick,
                t_start,
                progress,
            )
        }
        "sweep" => super::sweep::finish_sweep(
            spec,
            first.quick,
            &cube,
            &views,
            rows,
            outcome,
            t_start,
            progress,
        ),
        other => Err(AnalysisError::Invalid(format!(
            "unknown shard kind {other:?}"
        ))),
    }
}
