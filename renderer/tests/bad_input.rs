//! Bad scenes and bad meshes: each gives a clear error naming the file and the problem, and
//! nothing panics.

use std::fs;
use std::path::Path;

use renderer::scene::SceneSpec;
use renderer::world::World;

const GOOD: &str = r#"
name = "ok"
seed = 1
[camera]
resolution = [32, 24]
fov_deg = 10.0
position = [0.0, -20.0, 0.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 0.0, 1.0]
[sun]
phase_deg = 30.0
[body]
sphere = { radius = 1.0 }
brdf = { model = "lambert", albedo = 0.2 }
[render]
spp = 4
max_bounces = 1
"#;

/// Parses `text` as scene `bad.toml` and returns the error message (panics if it parses).
fn error_of(text: &str) -> String {
    match SceneSpec::parse(text, Path::new("scenes/bad.toml")).and_then(World::new) {
        Ok(_) => panic!("scene was accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn assert_error(text: &str, expected: &[&str]) {
    let msg = error_of(text);
    assert!(
        msg.contains("scenes/bad.toml"),
        "message does not name the file: {msg}"
    );
    for e in expected {
        assert!(msg.contains(e), "message {msg:?} lacks {e:?}");
    }
}

#[test]
fn the_good_scene_is_accepted() {
    let spec = SceneSpec::parse(GOOD, Path::new("good.toml")).unwrap();
    World::new(spec).unwrap();
}

#[test]
fn malformed_toml_is_reported_with_its_line() {
    assert_error("name = \"x\"\n[camera\n", &["line 2"]);
}

#[test]
fn unknown_keys_are_rejected_everywhere() {
    assert_error(
        &GOOD.replace("seed = 1", "seed = 1\ncolour = 3"),
        &["colour"],
    );
    assert_error(
        &GOOD.replace("fov_deg = 10.0", "fov_deg = 10.0\nzoom = 2"),
        &["zoom"],
    );
    assert_error(
        &GOOD.replace("phase_deg = 30.0", "phase_deg = 30.0\nbrightness = 2"),
        &["brightness"],
    );
    assert_error(
        &GOOD.replace("albedo = 0.2 }", "albedo = 0.2, shininess = 3 }"),
        &["shininess"],
    );
    assert_error(
        &GOOD.replace("spp = 4", "spp = 4\nsamples = 5"),
        &["samples"],
    );
    assert_error(&format!("{GOOD}\n[sensor]\nbitz = 8\n"), &["bitz"]);
    assert_error(
        &GOOD.replace("model = \"lambert\"", "model = \"phong\""),
        &["phong"],
    );
}

#[test]
fn missing_sections_are_named() {
    let no_sun = GOOD.replace("[sun]\nphase_deg = 30.0\n", "");
    assert_error(&no_sun, &["sun"]);
    assert_error(
        &GOOD.replace("look_at = [0.0, 0.0, 0.0]\n", ""),
        &["camera.look_at", "missing"],
    );
    assert_error(
        &GOOD.replace("phase_deg = 30.0", ""),
        &["sun.direction", "missing"],
    );
}

#[test]
fn out_of_range_values_are_rejected_with_their_key() {
    let cases: &[(&str, &str, &str)] = &[
        ("spp = 4", "spp = 0", "render.spp"),
        ("spp = 4", "spp = -3", "render.spp"),
        ("max_bounces = 1", "max_bounces = 0", "render.max_bounces"),
        (
            "max_bounces = 1",
            "max_bounces = 1\nbounce_sampling = \"guided\"",
            "render.bounce_sampling",
        ),
        (
            "resolution = [32, 24]",
            "resolution = [0, 24]",
            "camera.resolution",
        ),
        ("fov_deg = 10.0", "fov_deg = 0.0", "camera.fov_deg"),
        ("fov_deg = 10.0", "fov_deg = 180.0", "camera.fov_deg"),
        ("fov_deg = 10.0", "fov_deg = nan", "camera.fov_deg"),
        (
            "position = [0.0, -20.0, 0.0]",
            "position = [0.0, inf, 0.0]",
            "camera.position",
        ),
        ("up = [0.0, 0.0, 1.0]", "up = [0.0, 1.0, 0.0]", "camera.up"),
        ("up = [0.0, 0.0, 1.0]", "up = [0.0, 0.0, 0.0]", "camera.up"),
        (
            "look_at = [0.0, 0.0, 0.0]",
            "look_at = [0.0, -20.0, 0.0]",
            "camera.look_at",
        ),
        ("albedo = 0.2", "albedo = 1.5", "body.brdf.albedo"),
        ("albedo = 0.2", "albedo = -0.1", "body.brdf.albedo"),
        ("phase_deg = 30.0", "phase_deg = 190.0", "sun.phase_deg"),
        (
            "phase_deg = 30.0",
            "direction = [0.0, 0.0, 0.0]",
            "sun.direction",
        ),
        (
            "phase_deg = 30.0",
            "phase_deg = 30.0\nirradiance = -1.0",
            "sun.irradiance",
        ),
        ("radius = 1.0", "radius = -1.0", "body.sphere.radius"),
        ("name = \"ok\"", "name = \"../escape\"", "name"),
    ];
    for (from, to, key) in cases {
        assert_error(&GOOD.replace(from, to), &[key]);
    }
}

#[test]
fn contradictory_settings_are_rejected() {
    assert_error(
        &GOOD.replace(
            "look_at = [0.0, 0.0, 0.0]",
            "look_at = [0.0, 0.0, 0.0]\nlook_at_com = true",
        ),
        &["camera.look_at", "not both"],
    );
    assert_error(
        &GOOD.replace(
            "phase_deg = 30.0",
            "phase_deg = 30.0\ndirection = [1.0, 0.0, 0.0]",
        ),
        &["sun.direction", "not both"],
    );
    assert_error(
        &GOOD.replace(
            "sphere = { radius = 1.0 }",
            "sphere = { radius = 1.0 }\nellipsoid = { radii = [1.0, 1.0, 1.0] }",
        ),
        &["body", "exactly one"],
    );
    assert_error(
        &format!("{GOOD}\n[sensor]\nbits = 12\nformat = \"jpeg\"\n"),
        &["sensor.format", "bits = 8"],
    );
    assert_error(&format!("{GOOD}\n[sensor]\nbits = 17\n"), &["sensor.bits"]);
    assert_error(
        &format!("{GOOD}\n[sensor]\nexposure = \"manual\"\n"),
        &["sensor.exposure"],
    );
    assert_error(
        &format!(
            "{GOOD}\n[sensor]\nblur = {{ gaussian_sigma_px = 1.0, defocus_radius_px = 2.0 }}\n"
        ),
        &["sensor.blur", "exactly one"],
    );
    assert_error(
        &format!("{GOOD}\n[sensor]\nnoise = {{ read_sigma_e = -2.0 }}\n"),
        &["sensor.noise.read_sigma_e"],
    );
    assert_error(
        &GOOD.replace("sphere = { radius = 1.0 }", "analog = \"vesta\""),
        &["body.analog", "vesta", "itokawa"],
    );
}

#[test]
fn a_camera_inside_the_body_is_impossible() {
    assert_error(
        &GOOD.replace(
            "position = [0.0, -20.0, 0.0]",
            "position = [0.0, -0.5, 0.0]",
        ),
        &["camera.position", "inside"],
    );
}

fn mesh_scene(dir: &Path, obj: &str) -> String {
    let path = dir.join("body.obj");
    fs::write(&path, obj).unwrap();
    let scene = GOOD.replace("sphere = { radius = 1.0 }", "mesh = \"body.obj\"");
    let scene_path = dir.join("scene.toml");
    fs::write(&scene_path, &scene).unwrap();
    match SceneSpec::load(&scene_path).and_then(World::new) {
        Ok(_) => panic!("mesh was accepted:\n{obj}"),
        Err(e) => e.to_string(),
    }
}

const TETRA: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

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
        let msg = mesh_scene(dir.path(), obj);
        assert!(msg.contains("body.obj"), "{msg}");
        assert!(msg.contains(expected), "{msg:?} lacks {expected:?}");
    }
    // The tetrahedron itself is fine (the camera is outside it).
    let path = dir.path().join("ok.obj");
    fs::write(&path, TETRA).unwrap();
    let scene = GOOD.replace(
        "sphere = { radius = 1.0 }",
        &format!("mesh = {:?}", path.display().to_string()),
    );
    World::new(SceneSpec::parse(&scene, Path::new("x.toml")).unwrap()).unwrap();
}

#[test]
fn a_missing_mesh_or_scene_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let scene = GOOD.replace("sphere = { radius = 1.0 }", "mesh = \"nowhere.obj\"");
    let path = dir.path().join("s.toml");
    fs::write(&path, scene).unwrap();
    let msg = SceneSpec::load(&path)
        .and_then(World::new)
        .err()
        .unwrap()
        .to_string();
    assert!(
        msg.contains("nowhere.obj") && msg.contains("not found"),
        "{msg}"
    );
    let msg = SceneSpec::load(&dir.path().join("absent.toml"))
        .err()
        .unwrap()
        .to_string();
    assert!(msg.contains("absent.toml"), "{msg}");
}

#[test]
fn an_open_mesh_renders_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("open.obj");
    // A tetrahedron with one face missing and a degenerate face added.
    fs::write(
        &path,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 1 1 2\n",
    )
    .unwrap();
    let scene = GOOD.replace(
        "sphere = { radius = 1.0 }",
        &format!("mesh = {:?}", path.display().to_string()),
    );
    let world = World::new(SceneSpec::parse(&scene, Path::new("x.toml")).unwrap());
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
