//! End to end: the renderer writes a Lambertian sphere's image and sidecar, the analysis reads
//! them back, and CoB's and IWC's offsets toward the Sun match the closed forms of DESIGN.md
//! (distant observer: the camera is 1,000 radii away), for the radiance EXR and the 8-bit PNG.

use std::f64::consts::PI;
use std::path::Path;

use analysis::image_io::read_image;
use analysis::methods::{Context, Method, cob::Cob, iwc::Iwc};
use analysis::sidecar::Sidecar;
use renderer::render::{RenderOptions, render_world};
use renderer::scene::SceneSpec;
use renderer::world::World;

fn lambert_cob(a: f64) -> f64 {
    3.0 * PI / 16.0 * a.sin() * (1.0 + a.cos()) / (a.sin() + (PI - a) * a.cos())
}

fn lambert_iwc(a: f64) -> f64 {
    16.0 * ((PI - a) * (2.0 * a).sin() + 1.0 - (2.0 * a).cos())
        / (15.0 * PI * (1.0 + a.cos()).powi(2))
}

fn render(dir: &Path, phase: f64, azimuth: f64) -> std::path::PathBuf {
    let text = format!(
        r#"
name = "p{phase}"
seed = 2
[camera]
resolution = [400, 400]
fov_deg = 0.2
position = [0.0, -1000.0, 0.0]
look_at_com = true
up = [0.0, 0.0, 1.0]
[sun]
phase_deg = {phase}
azimuth_deg = {azimuth}
[body]
sphere = {{ radius = 1.0 }}
brdf = {{ model = "lambert", albedo = 0.3 }}
[render]
spp = 64
max_bounces = 1
"#
    );
    let world = World::new(SceneSpec::parse(&text, Path::new("e2e.toml")).unwrap()).unwrap();
    let options = RenderOptions {
        out_dir: dir.to_path_buf(),
        ..RenderOptions::default()
    };
    render_world(&world, &options, &|_| {}).unwrap();
    dir.join(format!("p{phase}"))
}

#[test]
fn cob_and_iwc_offsets_match_the_closed_forms() {
    let dir = tempfile::tempdir().unwrap();
    let azimuth: f64 = 35.0;
    for phase in [0.0, 30.0, 60.0, 90.0, 120.0] {
        let stem = render(dir.path(), phase, azimuth);
        let sidecar = Sidecar::read(&stem.with_extension("json")).unwrap();
        let com = sidecar.com_px.unwrap();
        let radius_px = sidecar.bounding_radius_px.unwrap();
        // The projected light direction in (u, v): (cos az, −sin az).
        let toward_sun = [azimuth.to_radians().cos(), -azimuth.to_radians().sin()];
        for (ext, tol) in [("exr", 1.5e-3), ("png", 4e-3)] {
            let image = read_image(&stem.with_extension(ext)).unwrap();
            for (method, expected) in [
                (
                    &Cob::new(None) as &dyn Method,
                    lambert_cob(phase.to_radians()),
                ),
                (
                    &Iwc::new(None) as &dyn Method,
                    lambert_iwc(phase.to_radians()),
                ),
            ] {
                let e = method.estimate(&image, &Context::default()).unwrap();
                let (du, dv) = (e.u - com[0], e.v - com[1]);
                let along = (du * toward_sun[0] + dv * toward_sun[1]) / radius_px;
                let across = (-du * toward_sun[1] + dv * toward_sun[0]) / radius_px;
                println!(
                    "{} {ext} phase {phase:>5}: offset {along:.5} R (closed form {expected:.5}), across {across:.1e}",
                    method.name()
                );
                assert!(
                    (along - expected).abs() < tol,
                    "{} {ext} at phase {phase}: {along} vs {expected}",
                    method.name()
                );
                assert!(
                    across.abs() < tol,
                    "{} {ext} at phase {phase}: across {across}",
                    method.name()
                );
            }
        }
    }
}
