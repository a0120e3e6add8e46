//! The files `render-scene` writes: EXR radiance and layers, PNG DN at 8 and 16 bit, JPEG,
//! the sidecar's ground truth, and the command line itself.

use std::fs;
use std::path::Path;
use std::process::Command;

use renderer::image_out::read_exr_y;
use renderer::sidecar::Sidecar;

fn write_scene(dir: &Path, name: &str, extra: &str, sensor: &str) -> std::path::PathBuf {
    let text = format!(
        r#"
name = "{name}"
seed = 3
[camera]
resolution = [80, 60]
fov_deg = 10.0
position = [0.0, -20.0, 0.0]
look_at_com = true
up = [0.0, 0.0, 1.0]
[sun]
phase_deg = 40.0
azimuth_deg = 90.0
[body]
sphere = {{ radius = 1.0, center = [0.2, 0.0, -0.1] }}
brdf = {{ model = "lambert", albedo = 0.2 }}
[render]
spp = 16
max_bounces = 1
{extra}
{sensor}
"#
    );
    let path = dir.join(format!("{name}.toml"));
    fs::write(&path, text).unwrap();
    path
}

fn render_scene(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_render-scene"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn render_scene_writes_exr_png_and_a_truthful_sidecar() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_scene(
        dir.path(),
        "a",
        "[output]\ndepth = true\nnormals = true\nmask = true",
        "",
    );
    let out = dir.path().join("out");
    let o = render_scene(&[
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--threads",
        "2",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let line = String::from_utf8_lossy(&o.stdout);
    assert!(
        line.contains("a:") && line.contains("Mrays/s") && line.contains("16 spp"),
        "{line}"
    );

    let sc = Sidecar::read(&out.join("a.json")).unwrap();
    // The camera looks at the centre of mass: it projects to the image centre.
    assert!((sc.com_px[0] - 40.0).abs() < 1e-9 && (sc.com_px[1] - 30.0).abs() < 1e-9);
    assert_eq!(sc.com_world, [0.2, 0.0, -0.1]);
    assert!((sc.range - (0.2f64.powi(2) + 400.0 + 0.01).sqrt()).abs() < 1e-9);
    assert!((sc.sun.phase_deg - 40.0).abs() < 1e-9 && (sc.sun.azimuth_deg - 90.0).abs() < 1e-9);
    assert!((sc.f_px - 40.0 / 5f64.to_radians().tan()).abs() < 1e-9);
    let r = sc.f_px / (sc.range * sc.range - 1.0).sqrt();
    assert!((sc.bounding_radius_px - r).abs() < 1e-9);
    assert_eq!(sc.files, vec!["a.exr".to_string(), "a.png".to_string()]);

    let (w, h, y) = read_exr_y(&out.join("a.exr")).unwrap();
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
    let dir = tempfile::tempdir().unwrap();
    let s12 = write_scene(dir.path(), "b", "", "[sensor]\nbits = 12\n");
    let sj = write_scene(
        dir.path(),
        "c",
        "",
        "[sensor]\nformat = \"jpeg\"\njpeg_quality = 80\n",
    );
    let out = dir.path().join("out");
    let o = render_scene(&[
        s12.to_str().unwrap(),
        sj.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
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
    let good = write_scene(dir.path(), "good", "", "");
    let bad = dir.path().join("bad.toml");
    fs::write(&bad, "name = \"bad\"\n[camera]\nresolution = [1, 1]\n").unwrap();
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
    let s = write_scene(dir.path(), "d", "", "");
    let out = dir.path().join("out");
    let o = render_scene(&[
        s.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--spp",
        "3",
    ]);
    assert!(o.status.success());
    assert_eq!(Sidecar::read(&out.join("d.json")).unwrap().spp, 3);
    let o = render_scene(&[s.to_str().unwrap(), "--spp", "0"]);
    assert!(!o.status.success());
}
