//! The shape-knowledge study (`scenes/studies/shape-knowledge.toml`) in its quick form: it
//! reuses the paper study's images, has a row for every level, measures the true model as no
//! shape error and the sphere as some, resumes from its cache, and names bad `[knowledge]`
//! keys.

mod common;

use std::path::Path;

use analysis::study::knowledge::KnowledgeRow;
use analysis::study::{RunOptions, StudySpec, View, run_study};

/// The knowledge spec with its image store at `images` and one quick model.
fn knowledge_spec(dir: &Path, images: &Path) -> std::path::PathBuf {
    let text = common::spec_text("studies/shape-knowledge.toml");
    let from = "images = \"../../out/paper\"";
    assert!(text.contains(from));
    let text = text
        .replacen(
            from,
            &format!("images = {:?}", images.display().to_string()),
            1,
        )
        .replacen(
            "quick = { models = [\"1-5-5\", \"9-1-1\"] }",
            "quick = { models = [\"1-5-5\"] }",
            1,
        );
    let path = dir.join("shape-knowledge.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn quick_knowledge_study_reuses_the_paper_images_and_has_every_level() {
    let tmp = tempfile::tempdir().unwrap();
    // The paper study first, on the same model and view.
    let paper_path = common::paper_spec(tmp.path());
    let paper = StudySpec::load(&paper_path).unwrap();
    let paper_out = tmp.path().join("paper");
    let opts = |out: &Path| RunOptions {
        views: Some(vec![View::Y]),
        ..common::quick(out)
    };
    let paper_opts = RunOptions {
        only: Some(common::coords("1-5-5")),
        ..opts(&paper_out)
    };
    let p = run_study(&paper, &paper_path, &paper_opts, &|_| {}).unwrap();
    assert_eq!(p.rendered, 1);

    let spec_path = knowledge_spec(tmp.path(), &paper_out);
    let spec = StudySpec::load(&spec_path).unwrap();
    let out = tmp.path().join("knowledge");
    let k = run_study(&spec, &spec_path, &opts(&out), &|_| {}).unwrap();
    assert!(k.failures.is_empty(), "{:?}", k.failures);
    assert_eq!(k.rendered, 0, "the paper study's image is reused");

    let rows: Vec<KnowledgeRow> =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let levels: Vec<&str> = rows.iter().map(|r| r.level.as_str()).collect();
    // Bennu (1-5-5): neighbours along rows and columns in layer 1 and Astraea above it.
    for level in [
        "true",
        "decimated",
        "layer+",
        "row-",
        "row+",
        "column-",
        "column+",
        "corner",
        "ellipsoid",
        "sphere",
        "attitude-1",
        "attitude-5",
        "attitude-15",
        "range-1.05",
        "range-1.2",
    ] {
        assert!(levels.contains(&level), "{level} missing from {levels:?}");
    }
    assert_eq!(rows.len(), 15);
    let at = |l: &str| rows.iter().find(|r| r.level == l).unwrap();
    assert_eq!(at("true").iou, 1.0);
    assert_eq!(at("true").hausdorff, 0.0);
    assert_eq!(at("layer+").assumed, "5-5-5");
    assert_eq!(at("corner").assumed, "1-1-1");
    for l in ["sphere", "ellipsoid", "decimated", "corner"] {
        let r = at(l);
        assert!(r.iou < 1.0 && r.iou > 0.3, "{l}: IoU {}", r.iou);
        assert!(
            r.hausdorff > 0.0 && r.hausdorff < 1.0,
            "{l}: {}",
            r.hausdorff
        );
    }
    // The decimated model is much closer to the truth than another body.
    assert!(at("decimated").hausdorff < at("corner").hausdorff);
    // A real decimation: 10 % of the faces asked, at most 1.25⁴ of that when retried.
    let (d, t) = (at("decimated").assumed_faces, at("true").assumed_faces);
    assert!(d * 4 < t, "{d} of {t} faces");
    // The true model's template finds the centre; every row has the shape-blind comparison.
    let t = at("true");
    assert!(t.cee_px.unwrap() < 0.5, "{t:?}");
    assert!(rows.iter().all(|r| r.blind_cee_px.is_some()));
    for f in [
        "results.csv",
        "error_cubes.csv",
        "error_cubes.json",
        "crossover.json",
        "shape-blind/results.csv",
        "plots/knowledge_cee_vs_shape_error.png",
        "plots/knowledge_cee_vs_shape_error.svg",
        "report.md",
        "report.html",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("Layer 1"), "{report}");

    // Resumed: nothing rendered or estimated again, the same rows.
    let again = run_study(&spec, &spec_path, &opts(&out), &|_| {}).unwrap();
    assert_eq!((again.rendered, again.estimated), (0, 0));
    let rows_again: Vec<KnowledgeRow> =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(rows_again, rows);
}

#[test]
fn bad_knowledge_keys_and_values_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("shape-knowledge.toml");
    let text = common::spec_text("studies/shape-knowledge.toml");
    assert!(StudySpec::parse(&text, &path).is_ok());
    let cases = [
        (
            "[knowledge]",
            "[knowledge]\ndecimate_ratio = 0.1",
            "decimate_ratio",
        ),
        (
            "decimate_fraction = 0.1",
            "decimate_fraction = 1.5",
            "knowledge.decimate_fraction",
        ),
        (
            "range_scales = [1.05, 1.2]",
            "range_scales = [1.05, 1.0]",
            "knowledge.range_scales[1]",
        ),
        (
            "attitude_errors_deg = [1.0, 5.0, 15.0]",
            "attitude_errors_deg = [1.0, -5.0]",
            "knowledge.attitude_errors_deg[1]",
        ),
        ("iou_lines = 384", "iou_lines = 4", "knowledge.iou_lines"),
        (
            "quick = { models = [\"1-5-5\", \"9-1-1\"] }",
            "quick = { models = [\"1-5-6\"] }",
            "knowledge.quick.models",
        ),
        (
            "run = [\"cob\", \"iwc\", \"cls-bin\", \"ef\"]",
            "run = [\"cbc\", \"cob\"]",
            "methods.run[0]",
        ),
    ];
    for (from, to, key) in cases {
        assert!(text.contains(from), "{from}");
        let e = StudySpec::parse(&text.replacen(from, to, 1), &path)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(key) && e.contains("shape-knowledge.toml"),
            "{key}: {e}"
        );
    }
}
