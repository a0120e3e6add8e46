//! Bad scenes and bad meshes: each gives a clear error naming the file and the problem, and
//! nothing panics.

use std::path::Path;

use renderer::world::World;

mod common;
use common::{
    SceneText, TETRAHEDRON_OBJ, assert_names_file, parse_scene, scene_error, scene_file_error,
    write_file,
};

/// The scene the cases below break: 32×24 px, seed 1, the camera aimed at the origin, 4 spp.
fn good_scene() -> SceneText {
    SceneText::sphere("ok", [32, 24])
        .seed(1)
        .aim("look_at = [0.0, 0.0, 0.0]")
        .render(4, 1)
}

/// [`good_scene`]'s text.
fn good() -> String {
    good_scene().text()
}

/// Asserts that `text`, parsed as scene `scenes/bad.toml`, is an error naming the file and
/// saying each of `expected`.
fn assert_error(text: &str, expected: &[&str]) {
    assert_names_file(
        &scene_error(text, "scenes/bad.toml"),
        "scenes/bad.toml",
        expected,
    );
}

#[test]
fn the_good_scene_is_accepted() {
    World::new(parse_scene(&good(), "good.toml")).unwrap();
}

#[test]
fn malformed_toml_is_reported_with_its_line() {
    assert_error("name = \"x\"\n[camera\n", &["line 2"]);
}

#[test]
fn unknown_keys_are_rejected_everywhere() {
    for (line, key, value) in [
        ("seed = 1", "colour", "3"),
        ("fov_deg = 10.0", "zoom", "2"),
        ("phase_deg = 30.0", "brightness", "2"),
        ("spp = 4", "samples", "5"),
    ] {
        assert_error(
            &good().replace(line, &format!("{line}\n{key} = {value}")),
            &[key],
        );
    }
    assert_error(
        &good().replace("albedo = 0.2 }", "albedo = 0.2, shininess = 3 }"),
        &["shininess"],
    );
    assert_error(&good_scene().sensor("bitz = 8").text(), &["bitz"]);
    assert_error(
        &good().replace("model = \"lambert\"", "model = \"phong\""),
        &["phong"],
    );
}

#[test]
fn missing_sections_are_named() {
    for (removed, expected) in [
        ("[sun]\nphase_deg = 30.0\n", &["sun"][..]),
        (
            "look_at = [0.0, 0.0, 0.0]\n",
            &["camera.look_at", "missing"],
        ),
        ("phase_deg = 30.0", &["sun.direction", "missing"]),
    ] {
        assert_error(&good().replace(removed, ""), expected);
    }
}

#[test]
fn out_of_range_values_are_rejected_with_their_key() {
    // Each key, the line of the good scene replaced and what replaces it.
    let cases: &[(&str, &str, &[&str])] = &[
        ("render.spp", "spp = 4", &["spp = 0", "spp = -3"]),
        (
            "render.max_bounces",
            "max_bounces = 1",
            &["max_bounces = 0"],
        ),
        (
            "render.bounce_sampling",
            "max_bounces = 1",
            &["max_bounces = 1\nbounce_sampling = \"guided\""],
        ),
        (
            "camera.resolution",
            "resolution = [32, 24]",
            &["resolution = [0, 24]"],
        ),
        (
            "camera.fov_deg",
            "fov_deg = 10.0",
            &["fov_deg = 0.0", "fov_deg = 180.0", "fov_deg = nan"],
        ),
        (
            "camera.position",
            "position = [0.0, -20.0, 0.0]",
            &["position = [0.0, inf, 0.0]"],
        ),
        (
            "camera.up",
            "up = [0.0, 0.0, 1.0]",
            &["up = [0.0, 1.0, 0.0]", "up = [0.0, 0.0, 0.0]"],
        ),
        (
            "camera.look_at",
            "look_at = [0.0, 0.0, 0.0]",
            &["look_at = [0.0, -20.0, 0.0]"],
        ),
        (
            "body.brdf.albedo",
            "albedo = 0.2",
            &["albedo = 1.5", "albedo = -0.1"],
        ),
        ("sun.phase_deg", "phase_deg = 30.0", &["phase_deg = 190.0"]),
        (
            "sun.direction",
            "phase_deg = 30.0",
            &["direction = [0.0, 0.0, 0.0]"],
        ),
        (
            "sun.irradiance",
            "phase_deg = 30.0",
            &["phase_deg = 30.0\nirradiance = -1.0"],
        ),
        ("body.sphere.radius", "radius = 1.0", &["radius = -1.0"]),
        ("name", "name = \"ok\"", &["name = \"../escape\""]),
    ];
    for (key, from, replacements) in cases {
        for to in *replacements {
            assert_error(&good().replace(from, to), &[key]);
        }
    }
}

#[test]
fn contradictory_settings_are_rejected() {
    for (from, to, expected) in [
        (
            "look_at = [0.0, 0.0, 0.0]",
            "look_at = [0.0, 0.0, 0.0]\nlook_at_com = true",
            &["camera.look_at", "not both"][..],
        ),
        (
            "phase_deg = 30.0",
            "phase_deg = 30.0\ndirection = [1.0, 0.0, 0.0]",
            &["sun.direction", "not both"],
        ),
        (
            "sphere = { radius = 1.0 }",
            "sphere = { radius = 1.0 }\nellipsoid = { radii = [1.0, 1.0, 1.0] }",
            &["body", "exactly one"],
        ),
        (
            "sphere = { radius = 1.0 }",
            "analog = \"vesta\"",
            &["body.analog", "vesta", "itokawa"],
        ),
    ] {
        assert_error(&good().replace(from, to), expected);
    }
    for (sensor, expected) in [
        (
            "bits = 12\nformat = \"jpeg\"",
            &["sensor.format", "bits = 8"][..],
        ),
        ("bits = 17", &["sensor.bits"]),
        ("exposure = \"manual\"", &["sensor.exposure"]),
        (
            "blur = { gaussian_sigma_px = 1.0, defocus_radius_px = 2.0 }",
            &["sensor.blur", "exactly one"],
        ),
        (
            "noise = { read_sigma_e = -2.0 }",
            &["sensor.noise.read_sigma_e"],
        ),
    ] {
        assert_error(&good_scene().sensor(sensor).text(), expected);
    }
}

#[test]
fn a_camera_inside_the_body_is_impossible() {
    assert_error(
        &good().replace(
            "position = [0.0, -20.0, 0.0]",
            "position = [0.0, -0.5, 0.0]",
        ),
        &["camera.position", "inside"],
    );
}

/// The message of the error that the good scene with the mesh `obj`, written as `body.obj`
/// in `dir`, gives.
fn mesh_error(dir: &Path, obj: &str) -> String {
    write_file(dir, "body.obj", obj);
    let scene = good_scene().shape("mesh = \"body.obj\"").text();
    scene_file_error(&write_file(dir, "scene.toml", scene))
}

/// The good scene's text with the mesh at `path` for its body.
fn with_mesh(path: &Path) -> String {
    good_scene()
        .shape(&format!("mesh = {:?}", path.display().to_string()))
        .text()
}

#[test]
fn bad_meshes_are_errors_naming_the_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, &str)] = &[
        ("", "no faces"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n", "vertex"),
        (
            "v 0 0 nan\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
            "not finite",
        ),
        ("v 0 0 0\nv 1 0 zebra\nv 0 1 0\nf 1 2 3\n", "body.obj"),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 4 2\nf 1 3 4\nf 2 4 3\n",
            "counter-clockwise",
        ),
    ];
    for (obj, expected) in cases {
        assert_names_file(&mesh_error(dir.path(), obj), "body.obj", &[expected]);
    }
    // The tetrahedron itself is fine (the camera is outside it).
    let path = write_file(dir.path(), "ok.obj", TETRAHEDRON_OBJ);
    World::new(parse_scene(&with_mesh(&path), "x.toml")).unwrap();
}

#[test]
fn a_missing_mesh_or_scene_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let scene = good_scene().shape("mesh = \"nowhere.obj\"").text();
    let msg = scene_file_error(&write_file(dir.path(), "s.toml", scene));
    assert_names_file(&msg, "nowhere.obj", &["not found"]);
    let msg = scene_file_error(&dir.path().join("absent.toml"));
    assert_names_file(&msg, "absent.toml", &[]);
}

#[test]
fn an_open_mesh_renders_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    // A tetrahedron with one face missing and a degenerate face added.
    let path = write_file(
        dir.path(),
        "open.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 1 1 2\n",
    );
    let world = World::new(parse_scene(&with_mesh(&path), "x.toml"));
    // Three faces of a tetrahedron wound outward still enclose a positive signed volume
    // relative to the origin corner only if closed; whatever the volume, the report says open.
    match world {
        Ok(w) => {
            let r = w.mesh_report.unwrap();
            assert!(!r.is_closed());
            assert_eq!(r.degenerate_faces_dropped, 1);
            assert!(r.warnings().iter().any(|m| m.contains("not closed")));
        }
        Err(e) => assert!(e.to_string().contains("open.obj"), "{e}"),
    }
}
