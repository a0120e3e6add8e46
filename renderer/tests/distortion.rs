//! Cameras with lens distortion (docs/conventions.md §1): the inverse model over whole images,
//! renders of the analytic sphere against its exact distorted image, the sidecar's record, and
//! the errors of bad `camera.distortion` tables.

use std::path::Path;

use renderer::brdf::BrdfSpec;
use renderer::camera::distortion::{Brown, Distortion, OpenCv, Owen};
use renderer::closed_form::centre_of_brightness;
use renderer::integrator::{Layers, render};
use renderer::scene::{LensSpec, SceneSpec, SunSpec};
use renderer::sidecar::Sidecar;
use renderer::world::World;

mod common;
use common::{
    SceneText, assert_names_file, exact_sphere_image, off_centre_camera, render_into, scene_error,
};

/// A strongly distorted narrow-angle lens of each model (2–4 px at the corners of a
/// 10° frame, so that a wrong inverse shows).
fn lenses() -> Vec<LensSpec> {
    vec![
        LensSpec::new(Distortion::Brown(Brown {
            k1: 2.0,
            k2: 20.0,
            k3: -50.0,
            p1: 1e-3,
            p2: -5e-4,
        })),
        LensSpec {
            fx: Some(1010.0),
            fy: Some(1004.5),
            skew: 0.8,
            principal_point: Some([90.3, 61.8]),
            ..LensSpec::new(Distortion::OpenCv(OpenCv {
                k1: -1.5,
                k2: 10.0,
                k3: 30.0,
                k4: 0.3,
                k5: -2.0,
                k6: 5.0,
                p1: -8e-4,
                p2: 6e-4,
                s1: 2e-3,
                s2: -0.05,
                s3: -1e-3,
                s4: 0.04,
            }))
        },
        LensSpec {
            skew: -1.2,
            ..LensSpec::new(Distortion::Owen(Owen {
                e1: 2e-3,
                e2: 1.5,
                e3: 0.5,
                e4: 30.0,
                e5: 4e-3,
                e6: -3e-3,
            }))
        },
    ]
}

fn scene(lens: Option<LensSpec>, spp: u32) -> SceneSpec {
    SceneSpec {
        name: "lens".into(),
        seed: 5,
        camera: off_centre_camera(lens),
        sun: SunSpec {
            irradiance: 1.7,
            ..SunSpec::phase_azimuth(40.0, 120.0)
        },
        ..SceneSpec::sphere(1.0)
    }
    .with_brdf(BrdfSpec::Lambert { albedo: 0.3 })
    .with_sampling(spp, 1)
}

#[test]
fn each_pixel_ray_projects_back_to_its_pixel() {
    // Every pixel corner of the frame: the ray the renderer traces through it, projected by the
    // forward formula, lands within 1e-6 px of where it started.
    for lens in lenses() {
        let world = World::new(scene(Some(lens), 1)).unwrap();
        let cam = &world.camera;
        let mut worst: f64 = 0.0;
        for v in 0..=cam.height {
            for u in 0..=cam.width {
                let (u, v) = (f64::from(u), f64::from(v));
                let d = cam.ray_direction(u, v);
                let [pu, pv] = cam.project(cam.position + 7.0 * d).unwrap();
                worst = worst.max((pu - u).hypot(pv - v));
            }
        }
        eprintln!("{}: worst round trip {worst:.1e} px", lens.model.name());
        assert!(worst < 1e-6, "{:?}: {worst:e} px", lens.model.name());
    }
}

#[test]
fn the_lens_moves_the_image() {
    // The distorted ray differs from the pinhole's by about the distortion (a test of the test
    // above: a lens that were ignored would fail here).
    for lens in lenses() {
        let pinhole = World::new(scene(None, 1)).unwrap();
        let distorted = World::new(scene(Some(lens), 1)).unwrap();
        let (a, b) = (&pinhole.camera, &distorted.camera);
        let angle = a
            .ray_direction(0.0, 0.0)
            .angle_between(b.ray_direction(0.0, 0.0));
        eprintln!(
            "{}: corner ray moved {:.2} px",
            lens.model.name(),
            angle * a.f_px
        );
        assert!(
            angle * a.f_px > 0.3,
            "{}: {} px",
            lens.model.name(),
            angle * a.f_px
        );
    }
}

#[test]
fn a_distorted_sphere_matches_its_exact_image() {
    // The exact image integrates each pixel through the inverse model (each sub-sample's ray is
    // the pinhole ray of its undistorted point); the render must agree to the acceptance of the
    // pinhole closed-form tests: mean relative error over lit interior pixels < 0.1 %, flux
    // within 0.05 %, centre of brightness within 0.01 px.
    for lens in lenses() {
        let spp = 256;
        let world = World::new(scene(Some(lens), spp)).unwrap();
        let img = render(&world, spp, Layers::default(), &|_| {});
        let brdf = BrdfSpec::Lambert { albedo: 0.3 };
        let exact = exact_sphere_image(&world, &brdf, 16);
        let peak = exact.radiance.iter().cloned().fold(0.0, f64::max);
        let (mut sum, mut n) = (0.0, 0usize);
        for k in 0..img.radiance.len() {
            let e = exact.radiance[k];
            if exact.fully_covered[k] && !exact.on_terminator[k] && e > 0.01 * peak {
                sum += (img.radiance[k] as f64 - e).abs() / e;
                n += 1;
            }
        }
        let name = lens.model.name();
        assert!(n > 100, "{name}: {n} lit pixels");
        let mean_rel = sum / n as f64;
        let flux_r: f64 = img.radiance.iter().map(|&x| x as f64).sum();
        let flux_e: f64 = exact.radiance.iter().sum();
        let w = world.camera.width as usize;
        let a = centre_of_brightness(&img.radiance, w);
        let b = centre_of_brightness(&exact.radiance, w);
        let cob = (a[0] - b[0]).hypot(a[1] - b[1]);
        eprintln!(
            "{name}: mean rel {mean_rel:.2e}, flux {:.2e}, CoB {cob:.4} px",
            (flux_r / flux_e - 1.0).abs()
        );
        assert!(mean_rel < 1e-3, "{name}: mean relative error {mean_rel}");
        assert!(
            (flux_r / flux_e - 1.0).abs() < 5e-4,
            "{name}: flux {flux_r} vs {flux_e}"
        );
        assert!(cob < 0.01, "{name}: CoB {a:?} vs exact {b:?}");
        // The pinhole's exact image is elsewhere: the comparison above sees the distortion.
        let pinhole = World::new(scene(None, 1)).unwrap();
        let flat = exact_sphere_image(&pinhole, &brdf, 4);
        let c = centre_of_brightness(&flat.radiance, w);
        assert!(
            (b[0] - c[0]).hypot(b[1] - c[1]) > 0.05,
            "{name}: {b:?} vs pinhole {c:?}"
        );
    }
}

#[test]
fn the_sidecar_records_the_lens_and_both_projections() {
    let dir = tempfile::tempdir().unwrap();
    let lens = lenses()[1];
    let world = World::new(scene(Some(lens), 4).with_name("lens")).unwrap();
    render_into(&world, dir.path());
    let sc = Sidecar::read(&dir.path().join("lens.json")).unwrap();
    let recorded = sc.lens.expect("the lens is recorded");
    assert_eq!(recorded.distortion, lens.model);
    assert_eq!(recorded.fx, 1010.0);
    assert_eq!(recorded.principal_point, [90.3, 61.8]);
    assert_eq!(sc.f_px, Some(1010.0));
    // com_px is the distorted projection, com_px_pinhole the pinhole one; the recorded lens
    // takes the second to the first.
    let (com, pin) = (sc.com_px.unwrap(), sc.com_px_pinhole.unwrap());
    let c = world.camera.to_camera(world.body.center_of_mass);
    let expect = recorded.project_normalised([c.x / c.z, c.y / c.z]);
    assert!((com[0] - expect[0]).hypot(com[1] - expect[1]) < 1e-9);
    let back = recorded.undistorted_pixel(com).unwrap();
    assert!(
        (back[0] - pin[0]).hypot(back[1] - pin[1]) < 1e-6,
        "{back:?} vs {pin:?}"
    );
    assert!((com[0] - pin[0]).hypot(com[1] - pin[1]) > 0.01);
}

#[test]
fn a_scene_without_distortion_writes_no_lens() {
    let dir = tempfile::tempdir().unwrap();
    render_into(
        &World::new(scene(None, 2).with_name("pin")).unwrap(),
        dir.path(),
    );
    let text = std::fs::read_to_string(dir.path().join("pin.json")).unwrap();
    assert!(!text.contains("lens") && !text.contains("com_px_pinhole"));
}

/// The scene of the `camera.distortion` checks (64×48 px, no `[render]` table) with `line`
/// in its `[camera]` table.
fn with_distortion(line: &str) -> String {
    SceneText::sphere("ok", [64, 48]).camera_line(line).text()
}

fn error_of(line: &str) -> String {
    scene_error(&with_distortion(line), "scenes/lens.toml")
}

#[test]
fn the_three_models_parse_and_round_trip() {
    for line in [
        r#"distortion = { model = "brown", k1 = -0.3, k2 = 0.1, k3 = 0.0, p1 = 1e-4, p2 = -2e-4 }"#,
        r#"distortion = { model = "opencv", k1 = -0.3, k2 = 0.1, k3 = 0.0, k4 = 0.01, k5 = 0.0, k6 = 0.0, p1 = 1e-4, p2 = 0.0, s1 = 1e-4, s2 = 0.0, s3 = 0.0, s4 = 0.0, fx = 400.0, fy = 401.0 }"#,
        r#"distortion = { model = "owen", e1 = 1e-4, e2 = -0.3, e3 = 0.0, e4 = 0.1, e5 = 1e-4, e6 = 0.0, skew = 0.5, principal_point = [31.5, 24.25] }"#,
    ] {
        let spec = SceneSpec::parse(&with_distortion(line), Path::new("lens.toml")).unwrap();
        assert!(spec.camera.distortion.is_some());
        let again = SceneSpec::parse(&spec.to_toml().unwrap(), Path::new("lens.toml")).unwrap();
        assert_eq!(again.camera, spec.camera, "{line}");
        World::new(spec).unwrap();
    }
}

#[test]
fn bad_distortion_tables_name_the_file_and_key() {
    let cases: [(&str, &[&str]); 7] = [
        (
            r#"distortion = { model = "fisheye", k1 = 0.1 }"#,
            &[
                "camera.distortion.model",
                "unknown distortion model",
                "brown, opencv, owen",
            ],
        ),
        (
            r#"distortion = { model = "brown", k1 = 0.1, k2 = 0.0, k3 = 0.0, p1 = 0.0 }"#,
            &["camera.distortion.p2", "missing"],
        ),
        (
            r#"distortion = { model = "brown", k1 = nan, k2 = 0.0, k3 = 0.0, p1 = 0.0, p2 = 0.0 }"#,
            &["camera.distortion.k1", "finite"],
        ),
        (
            r#"distortion = { model = "owen", e1 = 0.0, e2 = 0.0, e3 = 0.0, e4 = 0.0, e5 = 0.0, e6 = inf }"#,
            &["camera.distortion.e6", "finite"],
        ),
        (
            r#"distortion = { model = "brown", k1 = 0.1, k2 = 0.0, k3 = 0.0, p1 = 0.0, p2 = 0.0, k4 = 0.0 }"#,
            &[
                "camera.distortion.k4",
                "not a coefficient of the brown model",
            ],
        ),
        (
            r#"distortion = { model = "brown", k1 = 0.1, k2 = 0.0, k3 = 0.0, p1 = 0.0, p2 = 0.0, k9 = 0.0 }"#,
            &[
                "camera.distortion.k9",
                "not a coefficient of the brown model",
                "fx, fy, skew and principal_point",
            ],
        ),
        (
            // Barrel distortion this strong turns back inside a 60° frame.
            r#"distortion = { model = "brown", k1 = -4.0, k2 = 0.0, k3 = 0.0, p1 = 0.0, p2 = 0.0, fx = 30.0 }"#,
            &["camera.distortion", "not invertible over the 64×48 image"],
        ),
    ];
    for (line, expected) in cases {
        assert_names_file(&error_of(line), "scenes/lens.toml", expected);
    }
    let msg = error_of(
        r#"distortion = { model = "brown", k1 = 0.0, k2 = 0.0, k3 = 0.0, p1 = 0.0, p2 = 0.0, fx = -3.0 }"#,
    );
    assert!(
        msg.contains("camera.distortion.fx") && msg.contains("positive"),
        "{msg}"
    );
}
