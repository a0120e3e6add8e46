//! The files a render writes: EXR radiance and layers, PNG DN at 8 and 16 bit, JPEG, the
//! sidecar's ground truth; and the command line itself, which reads scene files (the TOML of
//! [`write_scene`] is the in-code scene of [`spec`], which one test checks).

use std::fs;
use std::path::{Path, PathBuf};

use glam::DVec3;
use renderer::brdf::BrdfSpec;
use renderer::format::image::read_exr;
use renderer::scene::{ImageFormat, OutputSpec, SceneSpec, SensorSpec, ShapeSpec, SunSpec};
use renderer::sidecar::Sidecar;
use renderer::world::World;
use tempfile::TempDir;

mod common;
use common::{SceneText, TETRAHEDRON_OBJ, render_into, render_scene_command, write_file};

/// The test scene: a Lambertian unit sphere off the origin, seen from 20 units at 80×60 px.
fn spec(name: &str) -> SceneSpec {
    SceneSpec::default()
        .with_name(name)
        .with_seed(3)
        .with_camera(renderer::scene::CameraSpec {
            resolution: [80, 60],
            ..Default::default()
        })
        .with_sun(SunSpec::phase_azimuth(40.0, 90.0))
        .with_shape(ShapeSpec::Sphere {
            radius: 1.0,
            center: DVec3::new(0.2, 0.0, -0.1),
        })
        .with_brdf(BrdfSpec::Lambert { albedo: 0.2 })
        .with_sampling(16, 1)
}

/// Renders `specs` as library calls into the folder `out` of a new temporary folder; returns
/// both.
fn render_in_code(specs: impl IntoIterator<Item = SceneSpec>) -> (TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    for spec in specs {
        render_into(&World::new(spec).unwrap(), &out);
    }
    (dir, out)
}

/// The sphere line of [`spec`]'s scene file.
const SPHERE: &str = "sphere = { radius = 1.0, center = [0.2, 0.0, -0.1] }";

/// Writes [`spec`]`(name)` as the scene file `name.toml` in `dir`, with `appended` tables.
fn write_scene(dir: &Path, name: &str, appended: &str) -> PathBuf {
    let text = SceneText::sphere(name, [80, 60])
        .seed(3)
        .sun("phase_deg = 40.0\nazimuth_deg = 90.0")
        .shape(SPHERE)
        .render(16, 1)
        .append(appended)
        .text();
    write_file(dir, &format!("{name}.toml"), text)
}

fn render_scene(args: &[&str]) -> std::process::Output {
    render_scene_command().args(args).output().unwrap()
}

#[test]
fn a_render_writes_exr_png_and_a_truthful_sidecar() {
    let (_dir, out) = render_in_code([spec("a").with_output(OutputSpec {
        depth: true,
        normals: true,
        mask: true,
    })]);

    let sc = Sidecar::read(&out.join("a.json")).unwrap();
    // The camera looks at the centre of mass: it projects to the image centre.
    let com_px = sc.com_px.unwrap();
    assert!((com_px[0] - 40.0).abs() < 1e-9 && (com_px[1] - 30.0).abs() < 1e-9);
    assert_eq!(sc.com_world, Some([0.2, 0.0, -0.1]));
    assert!((sc.range.unwrap() - (0.2f64.powi(2) + 400.0 + 0.01).sqrt()).abs() < 1e-9);
    let sun = sc.sun.as_ref().unwrap();
    assert!(
        (sun.phase_deg.unwrap() - 40.0).abs() < 1e-9
            && (sun.azimuth_deg.unwrap() - 90.0).abs() < 1e-9
    );
    assert!((sc.f_px.unwrap() - 40.0 / 5f64.to_radians().tan()).abs() < 1e-9);
    let (f_px, range) = (sc.f_px.unwrap(), sc.range.unwrap());
    let r = f_px / (range * range - 1.0).sqrt();
    assert!((sc.bounding_radius_px.unwrap() - r).abs() < 1e-9);
    assert_eq!(sc.files, vec!["a.exr".to_string(), "a.png".to_string()]);

    let exr_y = read_exr(&out.join("a.exr")).unwrap();
    let (w, h, y) = (exr_y.width, exr_y.height, exr_y.data);
    assert_eq!((w, h), (80, 60));
    let peak = y.iter().cloned().fold(0.0f32, f32::max);
    let exr = exr::prelude::read_all_flat_layers_from_file(out.join("a.exr")).unwrap();
    let names: Vec<String> = exr.layer_data[0]
        .channel_data
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    for n in ["Y", "depth", "N.X", "N.Y", "N.Z", "mask"] {
        assert!(names.contains(&n.to_string()), "{names:?} lacks {n}");
    }
    let png = image::open(out.join("a.png")).unwrap().into_luma8();
    // Auto exposure: the brightest radiance pixel is at 0.9 of full scale (229.5, rounded
    // either way by the last bit of the float arithmetic).
    let brightest = y.iter().position(|&v| v == peak).unwrap();
    assert!((png.as_raw()[brightest] as f64 - 0.9 * 255.0).abs() <= 0.5);
    assert_eq!(*png.as_raw().iter().max().unwrap(), png.as_raw()[brightest]);
    // No temporary files are left behind.
    assert_eq!(fs::read_dir(&out).unwrap().count(), 3);
}

#[test]
fn sixteen_bit_png_stores_the_dn_and_jpeg_is_written() {
    let (_dir, out) = render_in_code([
        spec("b").with_sensor(SensorSpec {
            bits: 12,
            ..SensorSpec::default()
        }),
        spec("c").with_sensor(SensorSpec {
            format: ImageFormat::Jpeg { quality: 80 },
            ..SensorSpec::default()
        }),
    ]);
    let png = image::open(out.join("b.png")).unwrap().into_luma16();
    let max = *png.as_raw().iter().max().unwrap();
    assert!((max as f64 - 0.9 * 4095.0).abs() <= 0.5, "{max}");
    let jpg = image::open(out.join("c.jpg")).unwrap().into_luma8();
    assert_eq!(jpg.dimensions(), (80, 60));
    assert!(*jpg.as_raw().iter().max().unwrap() > 200);
}

#[test]
fn a_failing_scene_does_not_stop_the_others_and_fails_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let good = write_scene(dir.path(), "good", "");
    let bad = write_file(
        dir.path(),
        "bad.toml",
        "name = \"bad\"\n[camera]\nresolution = [1, 1]\n",
    );
    let out = dir.path().join("out");
    let o = render_scene(&[
        bad.to_str().unwrap(),
        good.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("1 of 2 scene(s) failed"),
        "{err}"
    );
    assert!(out.join("good.json").exists());
    assert!(!out.join("bad.json").exists());
}

#[test]
fn spp_override_is_used_and_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let s = write_scene(dir.path(), "d", "");
    let out = dir.path().join("out");
    let o = render_scene(&[
        s.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--spp",
        "3",
        "--threads",
        "2",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let line = String::from_utf8_lossy(&o.stdout);
    assert!(
        line.contains("d:") && line.contains("Mrays/s") && line.contains("3 spp"),
        "{line}"
    );
    assert_eq!(fs::read_dir(&out).unwrap().count(), 3);
    assert_eq!(Sidecar::read(&out.join("d.json")).unwrap().spp, Some(3));
    let o = render_scene(&[s.to_str().unwrap(), "--spp", "0"]);
    assert!(!o.status.success());
}

#[test]
fn the_scene_file_is_the_scene_built_in_code() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_scene(dir.path(), "e", "");
    let parsed = SceneSpec::load(&path).unwrap();
    let built = SceneSpec {
        path: path.clone(),
        base_dir: dir.path().to_path_buf(),
        ..spec("e")
    };
    assert_eq!(parsed, built);
}

#[test]
fn resolved_prints_the_resolved_scene_and_renders_nothing() {
    let dir = tempfile::tempdir().unwrap();
    write_file(dir.path(), "body.obj", TETRAHEDRON_OBJ);
    let sphere = write_scene(dir.path(), "f", "[output]\nmask = true");
    let text = fs::read_to_string(&sphere)
        .unwrap()
        .replace(SPHERE, "mesh = \"body.obj\"");
    let mesh = write_file(
        dir.path(),
        "g.toml",
        text.replace("name = \"f\"", "name = \"g\""),
    );
    let o = render_scene(&[
        sphere.to_str().unwrap(),
        mesh.to_str().unwrap(),
        "--resolved",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    let r = &lines[0];
    // The Sun as the renderer uses it: phase 40° at the centre of mass, whatever the pointing.
    let world = World::new(spec("f")).unwrap();
    let sun: Vec<f64> = serde_json::from_value(r["sun"]["direction"].clone()).unwrap();
    assert!((DVec3::from_slice(&sun) - world.sun.direction).length() < 1e-12);
    assert_eq!(r["sun"]["phase_deg"], 40.0);
    assert_eq!(r["camera"]["look_at"], serde_json::json!([0.2, 0.0, -0.1]));
    assert_eq!(r["body"]["kind"], "sphere");
    assert_eq!(r["output"]["mask"], true);
    assert_eq!(r["sensor"]["bits"], 8);
    assert_eq!(r["render"]["max_bounces"], 1);
    // The mesh path is absolute, resolved against the scene file's directory.
    let m = lines[1]["body"]["mesh"].as_str().unwrap();
    assert_eq!(
        Path::new(m),
        fs::canonicalize(dir.path().join("body.obj")).unwrap()
    );
    // Nothing was rendered.
    assert!(!Path::new("out/f.json").exists() && !dir.path().join("out").exists());
}
