//! Fixtures shared by the analysis crate's integration tests: the shipped specs made runnable
//! from a temporary directory, the options of a quick run, and a study run killed once its
//! first render is complete.
//!
//! Each test file that needs them says `mod common;`; not every file uses every helper.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant, SystemTime};

/// The repository's root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `scenes/<rel>` with its shapes directory made absolute, written into `dir` under its own
/// file name: a spec that runs from anywhere.
pub fn spec_copy(dir: &Path, rel: &str) -> PathBuf {
    let path = dir.join(Path::new(rel).file_name().unwrap());
    std::fs::write(&path, spec_text(rel)).unwrap();
    path
}

/// The text of `scenes/<rel>` with its shapes directory made absolute.
pub fn spec_text(rel: &str) -> String {
    let text = std::fs::read_to_string(root().join("scenes").join(rel)).unwrap();
    let shapes = root().join("scenes/shapes").canonicalize().unwrap();
    text.replacen(
        "shapes = \"../shapes\"",
        &format!("shapes = {:?}", shapes.display().to_string()),
        1,
    )
}

/// The paper study's spec, runnable from `dir`.
pub fn paper_spec(dir: &Path) -> PathBuf {
    spec_copy(dir, "studies/paper.toml")
}

/// The options of a `--quick` run into `out`, of every model and view of the spec and all its
/// images; a test sets what it narrows with `RunOptions { only: …, ..quick(out) }`.
pub fn quick(out: &Path) -> analysis::study::RunOptions {
    analysis::study::RunOptions {
        out_dir: out.to_owned(),
        quick: true,
        ..Default::default()
    }
}

/// Cube coordinates `l-r-c,…`.
pub fn coords(list: &str) -> Vec<[u8; 3]> {
    analysis::study::cube::parse_coords(list).unwrap()
}

/// Every file below `dir`.
pub fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(walk(&p));
            } else {
                out.push(p);
            }
        }
    }
    out
}

/// Modification times of the complete renders (their sidecars, in folders named `renders`)
/// under `dir`.
pub fn sidecar_times(dir: &Path) -> BTreeMap<PathBuf, SystemTime> {
    walk(dir)
        .into_iter()
        .filter(|p| {
            p.extension().is_some_and(|x| x == "json") && p.parent().unwrap().ends_with("renders")
        })
        .map(|p| {
            let t = p.metadata().unwrap().modified().unwrap();
            (p, t)
        })
        .collect()
}

/// `study run SPEC --quick --only ONLY [EXTRA…] --out OUT`.
pub fn quick_run_args<'a>(
    spec: &'a Path,
    only: &'a str,
    extra: &'a [&'a str],
    out: &'a Path,
) -> Vec<&'a OsStr> {
    let mut args: Vec<&OsStr> = vec![
        OsStr::new("run"),
        spec.as_os_str(),
        OsStr::new("--quick"),
        OsStr::new("--only"),
        OsStr::new(only),
    ];
    args.extend(extra.iter().map(OsStr::new));
    args.extend([OsStr::new("--out"), out.as_os_str()]);
    args
}

/// Starts `study` with `args`, kills it as soon as one render under `renders` is complete, and
/// returns the complete renders' modification times (asserting there is at least one).
pub fn kill_after_first_render(args: &[&OsStr], renders: &Path) -> BTreeMap<PathBuf, SystemTime> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_study"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while sidecar_times(renders).is_empty() && t0.elapsed() < Duration::from_secs(600) {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = child.kill();
    let _ = child.wait();
    let before = sidecar_times(renders);
    assert!(!before.is_empty(), "the killed run completed no render");
    before
}

/// Runs `study` with `args` to completion.
pub fn study(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_study"))
        .args(args)
        .output()
        .unwrap()
}
