//! `--shard K/N` and `study report`: shards are disjoint and together cover every image, two
//! shards merged equal one run byte for byte on every table (a study run and a sweep), and a
//! shard killed and rerun redoes only its unfinished images.

use std::path::{Path, PathBuf};
use std::process::Command;

use analysis::study::{RunOptions, Shard, StudySpec, merge, run_study, run_sweep};

mod common;

const ONLY: &str = "1-5-5,9-5-5";

/// `scenes/<rel>` with absolute shapes and only the cheap methods, written into `dir`.
fn spec_file(dir: &Path, rel: &str) -> PathBuf {
    let mut text = common::spec_text(rel);
    let start = text.find("run = [").unwrap();
    let end = start + text[start..].find(']').unwrap() + 1;
    text.replace_range(start..end, "run = [\"cob\", \"iwc\", \"ef\", \"cob-pc\"]");
    let path = dir.join(Path::new(rel).file_name().unwrap());
    std::fs::write(&path, text).unwrap();
    path
}

fn only() -> Vec<[u8; 3]> {
    common::coords(ONLY)
}

fn pngs(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = common::walk(dir)
        .into_iter()
        .filter(|p| p.extension().is_some_and(|x| x == "png") && !p.starts_with(dir.join("plots")))
        .filter(|p| !p.starts_with(dir.join("cube")))
        .map(|p| p.strip_prefix(dir).unwrap().display().to_string())
        .collect();
    v.sort();
    v
}

fn assert_same_tables(one: &Path, merged: &Path, tables: &[&str]) {
    for t in tables {
        let a = std::fs::read(one.join(t)).unwrap_or_else(|e| panic!("{t}: {e}"));
        let b = std::fs::read(merged.join(t)).unwrap_or_else(|e| panic!("merged {t}: {e}"));
        if a != b {
            let (ta, tb) = (String::from_utf8_lossy(&a), String::from_utf8_lossy(&b));
            for (la, lb) in ta.lines().zip(tb.lines()) {
                if la != lb {
                    println!("one:    {la}\nmerged: {lb}");
                }
            }
        }
        assert!(a == b, "{t} differs between one run and the merged shards");
        println!("{t}: {} bytes, identical", a.len());
    }
}

#[test]
fn two_shards_of_a_run_merge_to_the_run_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let spec_path = spec_file(tmp.path(), "studies/paper.toml");
    let spec = StudySpec::load(&spec_path).unwrap();
    let opts = |out: PathBuf, shard: Option<Shard>| RunOptions {
        only: Some(only()),
        shard,
        ..common::quick(&out)
    };
    let one = tmp.path().join("one");
    let whole = run_study(&spec, &spec_path, &opts(one.clone(), None), &|_| {}).unwrap();
    let dirs: Vec<PathBuf> = (0..2)
        .map(|k| tmp.path().join(format!("shard{k}")))
        .collect();
    let mut counts = Vec::new();
    for (k, d) in dirs.iter().enumerate() {
        let s = Shard { index: k, count: 2 };
        let o = run_study(&spec, &spec_path, &opts(d.clone(), Some(s)), &|_| {}).unwrap();
        counts.push(o.rendered);
        assert!(
            !d.join("results.csv").exists(),
            "a shard writes no tables of its own"
        );
    }
    // Disjoint, and together every image.
    let (a, b) = (
        pngs(&dirs[0].join("renders")),
        pngs(&dirs[1].join("renders")),
    );
    assert!(a.iter().all(|p| !b.contains(p)), "shards overlap");
    assert_eq!(a.len() + b.len(), whole.images);
    assert_eq!(counts, [a.len(), b.len()]);
    // A missing shard is named.
    let e = merge(&dirs[..1], &dirs[0], &|_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing: 1/2"), "{e}");
    let merged = merge(&dirs, &dirs[0], &|_| {}).unwrap();
    assert_eq!(merged.rows, whole.rows);
    assert_same_tables(
        &one,
        &dirs[0],
        &[
            "results.csv",
            "results.json",
            "error_cubes.csv",
            "error_cubes.json",
            "final_cube.csv",
            "final_cube.json",
        ],
    );
    for f in [
        "report.md",
        "report.html",
        "timings.csv",
        "plots/cee_by_layer.png",
    ] {
        assert!(dirs[0].join(f).is_file(), "{f}");
    }
}

#[test]
fn two_shards_of_a_sweep_merge_to_the_sweep_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let spec_path = spec_file(tmp.path(), "sweeps/phase.toml");
    let spec = StudySpec::load(&spec_path).unwrap();
    let opts = |out: PathBuf, shard: Option<Shard>| RunOptions {
        shard,
        ..common::quick(&out)
    };
    let one = tmp.path().join("one");
    let whole = run_sweep(&spec, &spec_path, &opts(one.clone(), None), &|_| {}).unwrap();
    // Both shards in one directory (a shared file system).
    let shared = tmp.path().join("shared");
    let mut rendered = 0;
    for k in 0..2 {
        let s = Shard { index: k, count: 2 };
        rendered += run_sweep(&spec, &spec_path, &opts(shared.clone(), Some(s)), &|_| {})
            .unwrap()
            .rendered;
    }
    assert_eq!(rendered, whole.images, "each image rendered by one shard");
    merge(std::slice::from_ref(&shared), &shared, &|_| {}).unwrap();
    assert_same_tables(
        &one,
        &shared,
        &[
            "results.csv",
            "results.json",
            "sweep_summary.csv",
            "usable.csv",
        ],
    );
}

#[test]
fn a_killed_shard_rerun_redoes_only_its_unfinished_images() {
    let tmp = tempfile::tempdir().unwrap();
    let spec_path = spec_file(tmp.path(), "studies/paper.toml");
    let out = tmp.path().join("out");
    let args = common::quick_run_args(&spec_path, ONLY, &["--shard", "1/2"], &out);
    let renders = out.join("renders");
    let before = common::kill_after_first_render(&args, &renders);

    let o = Command::new(env!("CARGO_BIN_EXE_study"))
        .args(&args)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // Shard 1 of 2 of 2 models × 3 views holds 3 images.
    let rendered: usize = stdout
        .split(" rendered now")
        .next()
        .and_then(|s| s.rsplit('(').next())
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or_else(|| panic!("no render count in {stdout}"));
    let after = common::sidecar_times(&renders);
    assert_eq!(after.len(), 3, "the shard's own images only");
    assert_eq!(rendered, 3 - before.len(), "{stdout}");
    for (p, t) in &before {
        assert_eq!(after.get(p), Some(t), "{} rendered twice", p.display());
    }
    assert!(out.join("shards/1-of-2.json").is_file());
}
