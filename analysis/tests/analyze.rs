//! The `analyze` binary end to end on images and sidecars written here.

use std::path::Path;
use std::process::Command;

use analysis::sphere::lambert_sphere;
use analysis::{Image, Lighting};
use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_analyze");

/// A Lambertian sphere image scaled to `full_scale`, and its sidecar with the true centre.
fn sphere_case(dir: &Path, stem: &str, ext: &str, full_scale: f32) -> (f64, f64) {
    let (cu, cv, r, phase, az) = (140.3, 121.8, 60.0, 40.0, 120.0);
    let img = lambert_sphere(256, 256, cu, cv, r, &Lighting::new(phase, az), 8);
    let img = Image {
        data: img.data.iter().map(|&x| x * full_scale).collect(),
        ..img
    };
    let path = dir.join(format!("{stem}.{ext}"));
    match ext {
        "exr" => img.write_exr(&path).unwrap(),
        _ => img
            .write_png(&path, if full_scale > 255.0 { 16 } else { 8 })
            .unwrap(),
    }
    let f_px = 128.0 / 5f64.to_radians().tan();
    let sidecar = serde_json::json!({
        "name": stem, "resolution": [256, 256], "fov_deg": 10.0, "f_px": f_px,
        "principal_point": [128.0, 128.0],
        "camera": {"position": [0.0, -20.0, 0.0], "look_at": [0.0, 0.0, 0.0], "up": [0.0, 0.0, 1.0]},
        "sun": {"direction": [1.0, 0.0, 0.0], "irradiance": 1.0, "phase_deg": phase, "azimuth_deg": az},
        "com_world": [0.0, 0.0, 0.0], "com_px": [cu, cv], "range": 20.0,
        "bounding_radius_px": r, "brdf": {"model": "lambert", "albedo": 0.2}, "spp": 64, "seed": 1,
        "sensor": {"bits": 8}, "model": {"kind": "sphere"}, "render_seconds": 0.1
    });
    std::fs::write(dir.join(format!("{stem}.json")), sidecar.to_string()).unwrap();
    (cu, cv)
}

fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(BIN).args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn json_results_for_8_and_16_bit_png_and_exr() {
    let dir = tempfile::tempdir().unwrap();
    let mut paths = Vec::new();
    for (stem, ext, scale) in [
        ("s8", "png", 230.0),
        ("s16", "png", 60000.0),
        ("sexr", "exr", 0.07),
    ] {
        sphere_case(dir.path(), stem, ext, scale);
        paths.push(
            dir.path()
                .join(format!("{stem}.{ext}"))
                .display()
                .to_string(),
        );
    }
    let mut args: Vec<&str> = paths.iter().map(String::as_str).collect();
    args.push("--json");
    let (ok, stdout, stderr) = run(&args);
    assert!(ok, "{stderr}");
    let results: Vec<Value> = serde_json::from_str(&stdout).unwrap();
    assert_eq!(results.len(), 3 * 4);
    for r in &results {
        let method = r["method"].as_str().unwrap();
        assert!(r["error"].is_null(), "{r}");
        let cee = r["cee_px"].as_f64().unwrap();
        match method {
            // Photocentre methods are pulled toward the Sun (≈ 0.3 R at 40°).
            "cob" | "iwc" => assert!(cee > 5.0 && cee < 30.0, "{r}"),
            "cls" | "ef" => {
                assert!(cee < 0.5, "{r}");
                // The sphere's radius is recovered from the bounding radius: range ≈ 20.
                let range = r["range"].as_f64().unwrap();
                assert!((range - 20.0).abs() < 0.2, "{r}");
                assert!((r["radius_px"].as_f64().unwrap() - 60.0).abs() < 0.6, "{r}");
            }
            other => panic!("unexpected method {other}"),
        }
        for key in [
            "image",
            "method",
            "u",
            "v",
            "radius_px",
            "range",
            "cee_px",
            "error",
            "error_code",
            "background",
        ] {
            assert!(r.get(key).is_some(), "missing {key} in {r}");
        }
    }
}

#[test]
fn csv_overlay_errors_and_lighting_override() {
    let dir = tempfile::tempdir().unwrap();
    sphere_case(dir.path(), "ball", "png", 230.0);
    let ball = dir.path().join("ball.png");
    // A blank image with no sidecar: every method says why, no numbers.
    let blank = dir.path().join("blank.png");
    Image::zeros(64, 64).write_png(&blank, 8).unwrap();
    let overlays = dir.path().join("overlays");
    let (ok, stdout, stderr) = run(&[
        ball.to_str().unwrap(),
        blank.to_str().unwrap(),
        "--csv",
        "--methods",
        "cob,cls,ef",
        "--overlay",
        overlays.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(
        lines[0],
        "image,method,u,v,radius_px,range,cee_px,error_code,error,background,seconds"
    );
    assert_eq!(lines.len(), 1 + 2 * 3);
    for line in &lines[4..] {
        assert!(line.contains(",,,,,,blank,blank image"), "{line}");
    }
    let overlay = image::open(overlays.join("ball.png")).unwrap().to_rgb8();
    assert_eq!(overlay.dimensions(), (256, 256));
    let green = overlay.pixels().filter(|p| p.0 == [40, 255, 40]).count();
    let red = overlay.pixels().filter(|p| p.0 == [255, 40, 40]).count();
    assert!(green > 5 && red > 5, "green {green} red {red}");

    // Without a sidecar CLS needs the lighting; given on the command line it runs.
    let bare = dir.path().join("bare.png");
    std::fs::copy(&ball, &bare).unwrap();
    let (_, stdout, _) = run(&[bare.to_str().unwrap(), "--json", "--methods", "cls"]);
    let r: Vec<Value> = serde_json::from_str(&stdout).unwrap();
    assert!(r[0]["u"].is_null() && r[0]["error"].as_str().unwrap().contains("lighting"));
    assert_eq!(r[0]["error_code"], "no_lighting");
    let (ok, stdout, _) = run(&[
        bare.to_str().unwrap(),
        "--json",
        "--methods",
        "cls",
        "--phase-deg",
        "40",
        "--azimuth-deg",
        "120",
    ]);
    assert!(ok);
    let r: Vec<Value> = serde_json::from_str(&stdout).unwrap();
    assert!(
        (r[0]["u"].as_f64().unwrap() - 140.3).abs() < 0.5,
        "{}",
        r[0]
    );
    assert!(r[0]["cee_px"].is_null());
}

#[test]
fn unreadable_inputs_fail_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.png");
    let (ok, stdout, stderr) = run(&[missing.to_str().unwrap(), "--json"]);
    assert!(!ok);
    assert!(stderr.contains("missing.png"), "{stderr}");
    let r: Vec<Value> = serde_json::from_str(&stdout).unwrap();
    assert!(r.iter().all(|r| r["u"].is_null() && r["error"].is_string()));
    assert!(r.iter().all(|r| r["error_code"] == "io"), "{r:?}");
    // A malformed sidecar is an input error too.
    sphere_case(dir.path(), "bad", "png", 230.0);
    std::fs::write(dir.path().join("bad.json"), "{ not json").unwrap();
    let (ok, _, stderr) = run(&[dir.path().join("bad.png").to_str().unwrap()]);
    assert!(!ok && stderr.contains("bad.json"), "{stderr}");
    let (ok, _, stderr) = run(&["x.png", "--methods", "nope"]);
    assert!(!ok && stderr.contains("unknown method"), "{stderr}");
}

#[test]
fn lists_the_methods_with_their_form() {
    let (ok, stdout, stderr) = run(&["--list-methods"]);
    assert!(ok, "{stderr}");
    let forms: Vec<(&str, &str)> = stdout
        .lines()
        .map(|l| {
            let mut w = l.split_whitespace();
            (w.next().unwrap(), w.next().unwrap())
        })
        .collect();
    for (name, form) in [
        ("cob", "paper"),
        ("cob-raw", "variant"),
        ("cls", "variant"),
        ("cls-bin", "paper"),
        ("ef", "paper"),
        ("ef-trim", "variant"),
        ("ef-algebraic", "variant"),
    ] {
        assert!(forms.contains(&(name, form)), "{name} {form}: {stdout}");
    }
}

#[test]
fn cbc_needs_a_readable_model_and_the_recorded_attitude() {
    let dir = tempfile::tempdir().unwrap();
    sphere_case(dir.path(), "old", "png", 230.0);
    let image = dir.path().join("old.png");
    let image = image.to_str().unwrap();
    let missing = dir.path().join("nothing.obj");
    let (ok, _, err) = run(&[
        image,
        "--methods",
        "cbc",
        "--shape-model",
        missing.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("nothing.obj"), "{err}");
    // A sidecar written before the attitude was recorded: CbC's result is the error naming
    // it, the other methods still answer, and the run fails.
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/shapes/bennu.obj");
    let (ok, out, err) = run(&[
        image,
        "--methods",
        "cob,cbc",
        "--shape-model",
        model.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        !ok && err.contains("old.json") && err.contains("attitude"),
        "{err}"
    );
    let rows: Vec<Value> = serde_json::from_str(&out).unwrap();
    assert_eq!(rows.len(), 2);
    assert!(rows[0]["u"].is_number(), "{out}");
    assert_eq!(rows[1]["error_code"], "sidecar", "{out}");
}
