//! Renders of analytic spheres against their exact images (docs/conventions.md §3), for Lambert and
//! Lommel–Seeliger at phase 0–150°, several Sun azimuths, off-centre, on non-square images.
//!
//! Acceptance: at 256 spp, mean relative error over fully covered lit pixels < 0.1 %, total
//! flux within 0.05 %, centre of brightness within 0.01 px of the closed form.
//!
//! At phase 150° the lit crescent is about 6 px wide and most of its light comes from pixels
//! the limb crosses, whose coverage 256 jittered samples estimate to about 1 %: over seeds the
//! flux error there reaches 1e-3 and the CoB error 0.013 px at 256 spp — Monte Carlo noise,
//! not bias (it falls as N^-3/4: at 1024 spp 3e-4 and 0.004 px). That phase is therefore
//! rendered at 1024 spp; every other phase at 256. The same acceptance is checked once more
//! with adaptive sampling on (those counts as the ceiling).

use std::path::PathBuf;

use glam::DVec3;
use renderer::brdf::BrdfSpec;
use renderer::closed_form::centre_of_brightness;
use renderer::integrator::{Layers, render};
use renderer::scene::{SceneSpec, ShapeSpec, SunSpec};
use renderer::world::World;

mod common;
use common::{exact_sphere_image, off_centre_camera};

struct Errors {
    mean_rel: f64,
    terminator_rel: f64,
    flux_rel: f64,
    cob_px: f64,
}

fn spp_for(phase: f64) -> u32 {
    if phase >= 150.0 { 1024 } else { 256 }
}

/// The body rendered: the analytic unit sphere, or a smooth-shaded mesh of it.
#[derive(Clone)]
enum Body {
    Sphere,
    SmoothMesh(PathBuf),
}

fn scene(brdf: &BrdfSpec, phase: f64, azimuth: f64, body: &Body, target: Option<f64>) -> SceneSpec {
    let mut spec = SceneSpec {
        name: "t".into(),
        seed: 11,
        camera: off_centre_camera(None),
        sun: SunSpec {
            irradiance: 1.7,
            ..SunSpec::phase_azimuth(phase, azimuth)
        },
        ..SceneSpec::sphere(1.0)
    }
    .with_brdf(brdf.clone())
    .with_sampling(spp_for(phase), 1)
    .with_target(target);
    if let Body::SmoothMesh(path) = body {
        spec.body.shape = ShapeSpec::Mesh(path.clone());
        spec.body.smooth_normals = true;
    }
    spec
}

fn compare(brdf: &BrdfSpec, phase: f64, azimuth: f64, body: &Body, target: Option<f64>) -> Errors {
    let world = World::new(scene(brdf, phase, azimuth, body, target)).unwrap();
    let img = render(&world, spp_for(phase), Layers::default(), &|_| {});
    let exact = exact_sphere_image(&world, brdf, 16);
    let peak = exact.radiance.iter().cloned().fold(0.0, f64::max);
    // Relative errors over fully covered pixels lit by more than 1 % of the peak; pixels the
    // terminator crosses (a kink in the integrand, where values are small) are kept apart.
    let (mut sum_rel, mut n) = (0.0, 0usize);
    let (mut sum_term, mut n_term) = (0.0, 0usize);
    for k in 0..img.radiance.len() {
        let e = exact.radiance[k];
        if exact.fully_covered[k] && e > 0.01 * peak {
            let r = (img.radiance[k] as f64 - e).abs() / e;
            if exact.on_terminator[k] {
                sum_term += r;
                n_term += 1;
            } else {
                sum_rel += r;
                n += 1;
            }
        }
    }
    assert!(n > 100, "too few lit pixels ({n}) at phase {phase}");
    let flux_r: f64 = img.radiance.iter().map(|&x| x as f64).sum();
    let flux_e: f64 = exact.radiance.iter().sum();
    let w = world.camera.width as usize;
    let a = centre_of_brightness(&img.radiance, w);
    let b = centre_of_brightness(&exact.radiance, w);
    Errors {
        mean_rel: sum_rel / n as f64,
        terminator_rel: sum_term / n_term.max(1) as f64,
        flux_rel: (flux_r / flux_e - 1.0).abs(),
        cob_px: (a[0] - b[0]).hypot(a[1] - b[1]),
    }
}

/// Tolerances: mean relative error (lit interior), mean relative error on terminator pixels,
/// flux, centre of brightness (px).
type Tolerances = (f64, f64, f64, f64);

fn check_all(brdf: BrdfSpec, body: &Body, tol: Tolerances) {
    check_all_sampled(brdf, body, tol, None);
}

/// [`check_all`] with adaptive sampling to `target` (`None`: every pixel at the full count).
fn check_all_sampled(brdf: BrdfSpec, body: &Body, tol: Tolerances, target: Option<f64>) {
    let mut worst = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for &phase in &[0.0, 30.0, 60.0, 90.0, 120.0, 150.0] {
        for &azimuth in &[0.0, 137.0, 250.0] {
            if phase == 0.0 && azimuth != 0.0 {
                continue;
            }
            let e = compare(&brdf, phase, azimuth, body, target);
            println!(
                "{brdf:?} phase {phase:>5} az {azimuth:>5}: mean rel {:.2e} (terminator {:.2e}), flux {:.2e}, CoB {:.4} px",
                e.mean_rel, e.terminator_rel, e.flux_rel, e.cob_px
            );
            let at = format!("at phase {phase} az {azimuth}");
            for (what, value, limit) in [
                ("mean relative error", e.mean_rel, tol.0),
                ("terminator error", e.terminator_rel, tol.1),
                ("flux error", e.flux_rel, tol.2),
                ("CoB error (px)", e.cob_px, tol.3),
            ] {
                assert!(value < limit, "{what} {value} {at} (limit {limit})");
            }
            worst = (
                worst.0.max(e.mean_rel),
                worst.1.max(e.terminator_rel),
                worst.2.max(e.flux_rel),
                worst.3.max(e.cob_px),
            );
        }
    }
    println!(
        "worst: mean rel {:.2e}, terminator {:.2e}, flux {:.2e}, CoB {:.4} px",
        worst.0, worst.1, worst.2, worst.3
    );
}

const ACCEPTANCE: Tolerances = (1e-3, 1e-2, 5e-4, 0.01);

#[test]
fn lambert_sphere_matches_closed_form() {
    check_all(BrdfSpec::Lambert { albedo: 0.3 }, &Body::Sphere, ACCEPTANCE);
}

#[test]
fn lommel_seeliger_sphere_matches_closed_form() {
    check_all(
        BrdfSpec::LommelSeeliger { albedo: 0.6 },
        &Body::Sphere,
        ACCEPTANCE,
    );
}

#[test]
fn mcewen_sphere_matches_closed_form() {
    check_all(BrdfSpec::Mcewen { albedo: 0.3 }, &Body::Sphere, ACCEPTANCE);
}

/// Adaptive sampling's target in the closed-form checks: the same acceptance must hold with
/// `spp` as the ceiling, most pixels stopping after the first pass.
const ADAPTIVE_TARGET: f64 = 0.002;

#[test]
fn adaptive_sampling_keeps_lambert_and_lommel_seeliger_spheres_exact() {
    check_all_sampled(
        BrdfSpec::Lambert { albedo: 0.3 },
        &Body::Sphere,
        ACCEPTANCE,
        Some(ADAPTIVE_TARGET),
    );
    check_all_sampled(
        BrdfSpec::LommelSeeliger { albedo: 0.6 },
        &Body::Sphere,
        ACCEPTANCE,
        Some(ADAPTIVE_TARGET),
    );
}

/// The intensity-weighted centroid `Σ x²(u, v) / Σ x²` of a `width`-wide image.
fn intensity_weighted_centroid<T: Copy + Into<f64>>(image: &[T], width: usize) -> [f64; 2] {
    let (mut w, mut u, mut v) = (0.0, 0.0, 0.0);
    for (k, &x) in image.iter().enumerate() {
        let x2 = x.into() * x.into();
        w += x2;
        u += x2 * ((k % width) as f64 + 0.5);
        v += x2 * ((k / width) as f64 + 0.5);
    }
    [u / w, v / w]
}

/// Sampling to a centroid target: the render's own estimate of its centroids' error is within
/// the target, their true error (against the closed form) within three times it, and the
/// samples were spent unevenly (the mean over the body well under the ceiling). The estimate
/// `s²/n` is conservative for the stratified limb pixels (at 120° it says 0.003–0.004 px where
/// the error is 0.0004), so the ceiling is set high enough for it to be met.
#[test]
fn centroid_target_bounds_the_centroid_errors_of_lambert_spheres() {
    const TARGET_PX: f64 = 0.004;
    const CEILING: u32 = 4096;
    let brdf = BrdfSpec::Lambert { albedo: 0.3 };
    for (phase, azimuth) in [(0.0, 0.0), (60.0, 137.0), (120.0, 250.0)] {
        let spec = scene(&brdf, phase, azimuth, &Body::Sphere, None)
            .with_sampling(CEILING, 1)
            .with_centroid_target(Some(TARGET_PX));
        let world = World::new(spec).unwrap();
        let img = render(&world, CEILING, Layers::default(), &|_| {});
        let exact = exact_sphere_image(&world, &brdf, 16);
        let w = world.camera.width as usize;
        let distance = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
        let cob = distance(
            centre_of_brightness(&img.radiance, w),
            centre_of_brightness(&exact.radiance, w),
        );
        let iwc = distance(
            intensity_weighted_centroid(&img.radiance, w),
            intensity_weighted_centroid(&exact.radiance, w),
        );
        let s = &img.sampling;
        let estimated = |e: [f64; 2]| e[0].hypot(e[1]);
        println!(
            "phase {phase}: CoB {cob:.4} px (estimated ± {:.4}), IWC {iwc:.4} px (± {:.4}), \
             {:.1} spp on the body",
            estimated(s.cob_error_px),
            estimated(s.iwc_error_px),
            s.mean_spp_on_body
        );
        assert_eq!(s.centroid_target_px, Some(TARGET_PX));
        assert!(estimated(s.cob_error_px) <= TARGET_PX, "phase {phase}");
        assert!(estimated(s.iwc_error_px) <= TARGET_PX, "phase {phase}");
        assert!(cob < 3.0 * TARGET_PX, "CoB error {cob} px at phase {phase}");
        assert!(iwc < 3.0 * TARGET_PX, "IWC error {iwc} px at phase {phase}");
        assert!(s.mean_spp_on_body < CEILING as f64 / 4.0, "phase {phase}");
    }
}

// Interpolated normals near the terminator differ from the true sphere's (a pixel can be lit
// through its shading normal while its facet faces away), hence the looser terminator bound.
// At phase 150° the 6 px crescent's limb is polyhedral: for Lommel–Seeliger at azimuth 250°
// the CoB error measured 0.020, 0.012 and 0.024 px over seeds 11–13 (0.004–0.010 px at 137°),
// hence 0.03 px.
const TESSELLATED: Tolerances = (3e-3, 6e-2, 1e-3, 0.03);

#[test]
fn tessellated_sphere_matches_within_tessellation_error() {
    // An icosphere of 81,920 faces written to a temporary OBJ: vertices on the unit sphere,
    // faces up to 3.7e-5 inside it. Smooth shading removes the facet pattern; what remains is
    // the polyhedral silhouette and the interpolated normals.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("icosphere.obj");
    renderer::geometry::TriMesh::icosphere(1.0, DVec3::ZERO, 6)
        .write_obj(&path)
        .unwrap();
    let body = Body::SmoothMesh(path);
    check_all(BrdfSpec::Lambert { albedo: 0.3 }, &body, TESSELLATED);
    check_all(BrdfSpec::LommelSeeliger { albedo: 0.6 }, &body, TESSELLATED);
}

#[test]
fn sun_facing_radiance_is_the_closed_form_of_a_facet_facing_the_sun() {
    // Lambert: f = A/π whatever the directions; Lommel–Seeliger: f = (w/4π)/(μ₀ + μ) with
    // μ₀ = 1 and μ = cos α at phase α.
    for (brdf, phase, expected) in [
        (
            BrdfSpec::Lambert { albedo: 0.3 },
            0.0,
            0.3 / std::f64::consts::PI,
        ),
        (
            BrdfSpec::Lambert { albedo: 0.3 },
            70.0,
            0.3 / std::f64::consts::PI,
        ),
        (
            BrdfSpec::LommelSeeliger { albedo: 0.5 },
            60.0,
            0.5 / (4.0 * std::f64::consts::PI) / 1.5,
        ),
    ] {
        let world = World::new(scene(&brdf, phase, 0.0, &Body::Sphere, None)).unwrap();
        let got = world.sun_facing_radiance() / world.sun.irradiance;
        assert!(
            (got / expected - 1.0).abs() < 1e-6,
            "{brdf:?} at {phase}°: {got} vs {expected}"
        );
    }
}

#[test]
fn sun_facing_exposure_puts_the_sub_solar_point_of_a_lambert_sphere_at_its_level() {
    use renderer::scene::Exposure;
    // At phase 0 the disc's centre is a facet facing the Sun: its DN is 0.9 of 255 (229.5),
    // whatever the sphere's albedo, and no pixel is brighter.
    for albedo in [0.05, 0.6] {
        let mut spec = scene(&BrdfSpec::Lambert { albedo }, 0.0, 0.0, &Body::Sphere, None)
            .with_sampling(16, 1);
        spec.sensor.exposure = Exposure::SunFacing;
        let world = World::new(spec).unwrap();
        let image = render(&world, 16, Layers::default(), &|_| {});
        let sensor = renderer::sensor::expose(
            &image.radiance,
            image.width as usize,
            image.height as usize,
            &world.spec.sensor,
            world.sun_facing_radiance(),
            world.spec.seed,
        );
        let [u, v] = world.camera.project(DVec3::ZERO).unwrap();
        let centre = sensor.dn[v as usize * image.width as usize + u as usize];
        assert!(
            (229..=230).contains(&centre),
            "albedo {albedo}: {centre} DN"
        );
        assert!(sensor.dn.iter().all(|&d| d <= 230), "albedo {albedo}");
    }
}
