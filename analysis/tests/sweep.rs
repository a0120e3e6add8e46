//! `study sweep` on the ready specs of `scenes/sweeps/`, each in its `--quick` form: every row
//! present, the summary and usability tables, the figure and the report; points that share a
//! render plan share their images; a rerun renders nothing; the phase-corrected centroids do
//! what they are for on a real shape.

use std::path::{Path, PathBuf};

use analysis::study::sweep::{SweepSpec, point_dir};
use analysis::study::{StudySpec, run_sweep};

mod common;

/// The sweep spec `name`, runnable from `dir`.
fn sweep_spec(dir: &Path, name: &str) -> PathBuf {
    common::spec_copy(dir, &format!("sweeps/{name}.toml"))
}

fn shipped() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(common::root().join("scenes/sweeps"))
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "toml").then(|| p.file_stem().unwrap().to_string_lossy().into())
        })
        .collect();
    names.sort();
    names
}

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(String::from).collect())
        .collect()
}

#[test]
fn every_shipped_sweep_runs_in_its_quick_form() {
    let names = shipped();
    for need in [
        "phase",
        "read-noise",
        "dark-current",
        "blur",
        "brdf",
        "rendering",
        "response",
        "distortion",
        "detail",
    ] {
        assert!(
            names.iter().any(|n| n == need),
            "scenes/sweeps/{need}.toml missing"
        );
    }
    let paper = StudySpec::load(&common::root().join("scenes/studies/paper.toml")).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    // One output directory for all, as `--out out/sweeps` for every spec: points with the same
    // plan (σ = 0 of the blur sweep, radius 0 of the defocus sweep, phase 0 of the phase sweep)
    // share their images. Each sweep's tables are checked before the next overwrites them.
    let out = tmp.path().join("sweeps");
    let mut rendered_total = 0;
    let mut images_total = 0;
    for name in &names {
        let spec_path = sweep_spec(tmp.path(), name);
        let spec = StudySpec::load(&spec_path).unwrap();
        // The paper study's cube (a detail sweep scales its `[cube.detail]`).
        assert_eq!(spec.cube, paper.cube, "{name}: not the paper study's cube");
        let sweep: &SweepSpec = spec.sweep.as_ref().unwrap();
        let opts = common::quick(&out);
        let o = run_sweep(&spec, &spec_path, &opts, &|_| {}).unwrap();
        assert!(o.failures.is_empty(), "{name}: {:?}", o.failures);
        let points = sweep
            .points(&spec.render.quick(), &spec.cube.detail, true)
            .unwrap();
        let views = sweep.quick.views.as_ref().map_or(3, Vec::len);
        let models = sweep.models(&spec, true).unwrap().map_or(135, |m| m.len());
        let images = points.len() * models * views;
        assert_eq!(o.rows, images * spec.methods.run.len(), "{name}");
        rendered_total += o.rendered;
        images_total += images;
        let rows = csv_rows(&out.join("results.csv"));
        assert_eq!(rows.len(), o.rows, "{name}");
        for p in &points {
            assert!(
                point_dir(&out, p).join("renders").is_dir(),
                "{name}: no store for {}",
                p.label
            );
        }
        // Summary: per value × method × (layers + all); usability per method × (layers + all).
        let labels: std::collections::BTreeSet<&str> =
            points.iter().map(|p| p.label.as_str()).collect();
        let summary = csv_rows(&out.join("sweep_summary.csv"));
        assert_eq!(
            summary.len(),
            labels.len() * spec.methods.run.len() * 2,
            "{name}"
        );
        let usable = csv_rows(&out.join("usable.csv"));
        assert_eq!(usable.len(), spec.methods.run.len() * 2, "{name}");
        for f in [
            "report.md",
            "report.html",
            "timings.csv",
            "results.json",
            "sweep_shift.csv",
        ] {
            assert!(out.join(f).is_file(), "{name}: {f}");
        }
        let key = serde_json::to_value(sweep.parameter).unwrap();
        let fig = out.join(format!("plots/sweep_{}.png", key.as_str().unwrap()));
        assert!(fig.is_file(), "{name}: {}", fig.display());
        let report = std::fs::read_to_string(out.join("report.md")).unwrap();
        assert!(
            report.contains("Where each method stops being usable"),
            "{name}"
        );

        // Again: nothing to render or estimate.
        let again = run_sweep(&spec, &spec_path, &opts, &|_| {}).unwrap();
        assert_eq!((again.rendered, again.estimated), (0, 0), "{name}");

        if name == "phase" {
            // On Bennu at 60°, the uncorrected CoB and IWC are pulled toward the Sun by a
            // third of the radius; corrected, most of that is gone.
            let json: Vec<serde_json::Value> =
                serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap())
                    .unwrap();
            let cee = |method: &str, phase: &str| -> f64 {
                let r: Vec<f64> = json
                    .iter()
                    .filter(|r| r["value_label"] == phase && r["method"] == method)
                    .map(|r| r["cee_rel"].as_f64().unwrap())
                    .collect();
                r.iter().sum::<f64>() / r.len() as f64
            };
            for (plain, corrected) in [("cob", "cob-pc"), ("iwc", "iwc-pc")] {
                let (p, c) = (cee(plain, "60"), cee(corrected, "60"));
                assert!(p > 0.2 && c < 0.35 * p, "{plain} {p} vs {corrected} {c}");
                let (p0, c0) = (cee(plain, "0"), cee(corrected, "0"));
                assert!(
                    (p0 - c0).abs() < 1e-3,
                    "no correction at phase 0: {p0} vs {c0}"
                );
            }
        }
    }
    // Shared plans were rendered once.
    assert!(
        rendered_total < images_total,
        "{rendered_total} of {images_total} images rendered: no point shared a store"
    );
}
