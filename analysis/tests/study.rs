//! `study run` end to end, on the real shape models the project carries, in its `--quick` form:
//! every row present, refusals as data, the true centre at the image centre, the final cube as
//! the argmin of the mean CEE, resuming after a kill without rendering anything twice, and a
//! changed spec redoing exactly what it changes; the selection methods' rows are their chosen
//! methods', judged without the image's base models, and `analyze --selector` chooses alike.

use std::process::Command;

use analysis::study::table::read_results;
use analysis::study::{RunOptions, StudySpec, View, run_study};

mod common;

const ONLY: &str = "1-5-5,5-9-9,9-5-5,9-9-1";

fn only() -> Vec<[u8; 3]> {
    common::coords(ONLY)
}

#[test]
fn quick_study_is_complete_consistent_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let spec_path = common::paper_spec(tmp.path());
    let out = tmp.path().join("out");
    let spec = StudySpec::load(&spec_path).unwrap();
    let opts = RunOptions {
        only: Some(only()),
        ..common::quick(&out)
    };

    // A run killed mid-way: start the binary, kill it once the first renders are complete.
    let args = common::quick_run_args(&spec_path, ONLY, &[], &out);
    let renders = out.join("renders");
    let before = common::kill_after_first_render(&args, &renders);
    // No half-written file is left under its final name: every PNG there decodes whole.
    for e in std::fs::read_dir(&renders).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_some_and(|x| x == "png") {
            analysis::read_image(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        }
    }

    // Restarted: renders only what the killed run did not finish.
    let images = only().len() * 3;
    let outcome = run_study(&spec, &spec_path, &opts, &|_| {}).unwrap();
    assert_eq!(outcome.images, images);
    assert_eq!(outcome.rendered, images - before.len(), "renders redone");
    assert!(outcome.failures.is_empty(), "{:?}", outcome.failures);
    let after = common::sidecar_times(&renders);
    for (name, t) in &before {
        assert_eq!(
            after.get(name),
            Some(t),
            "{} was rendered twice",
            name.display()
        );
    }

    // Every model × view × method row, each a finite CEE or a refusal with its reason.
    let rows = read_results(&out.join("results.json")).unwrap();
    assert_eq!(rows.len(), images * spec.methods.run.len());
    for c in only() {
        for v in View::ALL {
            for m in &spec.methods.run {
                let row = rows
                    .iter()
                    .find(|r| r.coords == c && r.view == v && &r.method == m)
                    .unwrap_or_else(|| panic!("no row for {c:?} {v} {m}"));
                match row.cee_px {
                    Some(e) => {
                        assert!(e.is_finite() && e >= 0.0, "{row:?}");
                        assert!(row.refusal.is_none());
                        let rel = row.cee_rel.unwrap();
                        assert!((rel - e / row.bounding_radius_px).abs() < 1e-12);
                    }
                    None => {
                        assert!(!row.refusal.as_deref().unwrap_or("").is_empty(), "{row:?}");
                        assert!(row.refusal_message.is_some());
                    }
                }
                // Ideal pointing: the centre of mass projects to the image centre.
                let centre = 0.5 * spec.render.quick.resolution as f64;
                assert!(
                    (row.com_u - centre).abs() < 1e-6 && (row.com_v - centre).abs() < 1e-6,
                    "{row:?}"
                );
            }
        }
    }

    // The final cube is the argmin of the mean CEE over views among the paper's methods.
    let fin: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("final_cube.json")).unwrap())
            .unwrap();
    let paper = ["cob", "iwc", "cls-bin", "ef"];
    for cell in fin["paper_methods"].as_array().unwrap() {
        let coords: Vec<u8> = serde_json::from_value(cell["coords"].clone()).unwrap();
        let mut best: Option<(f64, &str)> = None;
        for m in paper {
            let cees: Vec<Option<f64>> = rows
                .iter()
                .filter(|r| r.coords[..] == coords[..] && r.method == m)
                .map(|r| r.cee_px)
                .collect();
            if cees.len() == 3 && cees.iter().all(Option::is_some) {
                let mean = cees.iter().map(|c| c.unwrap()).sum::<f64>() / 3.0;
                if best.is_none_or(|b| mean < b.0) {
                    best = Some((mean, m));
                }
            }
        }
        assert_eq!(cell["best"].as_str(), best.map(|b| b.1), "{cell}");
    }
    for file in [
        "results.csv",
        "error_cubes.csv",
        "error_cubes.json",
        "final_cube.csv",
        "report.md",
        "report.html",
        "plots/final_cube.svg",
        "plots/error_cube_cob.png",
        "plots/cee_by_layer.png",
        "plots/contact_sheet.png",
    ] {
        assert!(out.join(file).is_file(), "{file} missing");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("data:image/png;base64,"));
    selection_is_the_chosen_methods_and_reloads(&out, &rows);

    // Run again: nothing to render, nothing to estimate.
    let again = run_study(&spec, &spec_path, &opts, &|_| {}).unwrap();
    assert_eq!((again.rendered, again.estimated), (0, 0));

    // A changed spec redoes exactly what it changes: a method dropped (and added back) costs
    // nothing, and fewer samples re-render (and re-estimate) exactly the images they concern.
    let mut fewer = spec.clone();
    fewer.methods.run.retain(|m| m != "cls");
    let o = run_study(&fewer, &spec_path, &opts, &|_| {}).unwrap();
    assert_eq!(
        (o.rendered, o.estimated, o.rows),
        (0, 0, images * (spec.methods.run.len() - 1))
    );
    let o = run_study(&spec, &spec_path, &opts, &|_| {}).unwrap();
    assert_eq!((o.rendered, o.estimated), (0, 0), "cached estimates reused");
    let mut one_view = spec.clone();
    one_view.render.quick.spp = 2;
    let o = run_study(
        &one_view,
        &spec_path,
        &RunOptions {
            views: Some(vec![View::Z]),
            ..opts.clone()
        },
        &|_| {},
    )
    .unwrap();
    assert_eq!(o.rendered, only().len());
    assert_eq!(o.estimated, only().len() * spec.methods.run.len());
}

#[test]
fn bad_arguments_are_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let spec_path = common::paper_spec(tmp.path());
    let run = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_study"))
            .arg("run")
            .args(args)
            .output()
            .unwrap();
        (
            o.status.success(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let spec = spec_path.to_str().unwrap();
    let out = tmp.path().join("o");
    let out = out.to_str().unwrap();
    let (ok, e) = run(&[spec, "--out", out, "--only", "1-5-x"]);
    assert!(!ok && e.contains("--only") && e.contains("1-5-x"), "{e}");
    let (ok, e) = run(&[spec, "--out", out, "--views", "x,w"]);
    assert!(!ok && e.contains("--views") && e.contains("\"w\""), "{e}");
    let (ok, e) = run(&["/nope.toml", "--out", out]);
    assert!(!ok && e.contains("/nope.toml"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
}

/// `auto` and `auto-all`: every row is the chosen method's on that image, bit for bit; the cell
/// predicted is never a model sharing a base with the image's (every model here is a base, so
/// never its own); the saved selectors load, and `analyze --selector` makes the same choice as
/// the selector does and gives the chosen method's estimate, run afresh or taken from the
/// method run before it.
fn selection_is_the_chosen_methods_and_reloads(
    out: &std::path::Path,
    rows: &[analysis::study::table::Row],
) {
    use analysis::methods;
    use analysis::selection::{Selector, ShapeFeatures};
    let version = |m: &str| methods::entry(m).map(|e| e.version);
    let mut judged = 0;
    for row in rows.iter().filter(|r| methods::is_selection(&r.method)) {
        let sel = row.selection.as_ref().expect("selection record");
        let chosen = sel.chosen_method.as_deref().expect("a method was chosen");
        let theirs = rows
            .iter()
            .find(|r| r.coords == row.coords && r.view == row.view && r.method == chosen)
            .unwrap();
        assert_eq!(
            row.cee_px.map(f64::to_bits),
            theirs.cee_px.map(f64::to_bits)
        );
        assert_eq!(
            (row.u, row.v, &row.refusal),
            (theirs.u, theirs.v, &theirs.refusal)
        );
        if row.method == "auto" {
            assert!(
                ["cob", "iwc", "cls-bin", "ef"].contains(&chosen),
                "{chosen}"
            );
        }
        assert_ne!(
            sel.predicted_cell.as_deref(),
            Some(row.model.as_str()),
            "{row:?}"
        );
        judged += 1;
    }
    assert_eq!(judged, 2 * 3 * only().len());
    for file in [
        "selection.json",
        "features.csv",
        "plots/selection.png",
        "selector-all.json",
    ] {
        assert!(out.join(file).is_file(), "{file} missing");
    }
    let selector = Selector::load(&out.join("selector.json"), version).unwrap();
    assert_eq!(selector.examples.len(), 3 * only().len());

    // `analyze --methods auto --selector`: the selector's choice, and that method's estimate.
    let image = out.join("renders/9-5-5_x.png");
    let analyze = env!("CARGO_BIN_EXE_analyze");
    let output = Command::new(analyze)
        .arg(&image)
        .args([
            "--methods",
            "auto,cob,iwc,cls-bin,ef",
            "--json",
            "--selector",
        ])
        .arg(out.join("selector.json"))
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let results: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let by_method = |m: &str| {
        results
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["method"] == m)
            .unwrap()
            .clone()
    };
    let auto = by_method("auto");
    let features = ShapeFeatures::of(&analysis::read_image(&image).unwrap()).unwrap();
    let expected = selector.choose(&features);
    assert_eq!(auto["chosen_method"], expected.method.as_str());
    let cell = expected.predicted_cell;
    assert_eq!(
        auto["predicted_cell"],
        format!("{}-{}-{}", cell[0], cell[1], cell[2])
    );
    let theirs = by_method(&expected.method);
    assert_eq!(
        (&auto["u"], &auto["v"], &auto["cee_px"]),
        (&theirs["u"], &theirs["v"], &theirs["cee_px"])
    );
    // After the chosen method has run, `auto` takes its estimate rather than running it again:
    // the same numbers as the method run afresh above.
    let output = Command::new(analyze)
        .arg(&image)
        .args([
            "--methods",
            "cob,iwc,cls-bin,ef,auto",
            "--json",
            "--selector",
        ])
        .arg(out.join("selector.json"))
        .output()
        .unwrap();
    assert!(output.status.success());
    let after: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let reused = after.as_array().unwrap().last().unwrap();
    assert_eq!(reused["method"], "auto");
    assert_eq!(reused["chosen_method"], expected.method.as_str());
    assert_eq!(
        (
            &reused["u"],
            &reused["v"],
            &reused["radius_px"],
            &reused["cee_px"]
        ),
        (&auto["u"], &auto["v"], &auto["radius_px"], &auto["cee_px"])
    );

    // Without a selector `auto` declines, as CbC does without a shape model.
    let output = Command::new(analyze)
        .arg(&image)
        .args(["--methods", "auto", "--json"])
        .output()
        .unwrap();
    assert!(output.status.success());
    let results: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(results[0]["error_code"], "no_selector");
    assert!(results[0]["u"].is_null());
    // A file that is not a selector: a clear error naming it.
    let bad = |extra: &[&std::ffi::OsStr]| {
        let o = Command::new(analyze)
            .arg(&image)
            .args(["--methods", "auto"])
            .args(extra)
            .output()
            .unwrap();
        assert!(!o.status.success());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let not_one = out.join("final_cube.json");
    let e = bad(&["--selector".as_ref(), not_one.as_os_str()]);
    assert!(
        e.contains("final_cube.json") && e.contains("not a selector file"),
        "{e}"
    );
}
