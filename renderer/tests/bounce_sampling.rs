//! Horizon sampling of bounce directions (`render.bounce_sampling = "horizon"`) changes the
//! noise of interreflection, not its expectation: the same scene rendered with it and with
//! BRDF sampling alone has the same flux within the two renders' estimated errors, and less
//! noise with it. So does estimating interreflection from a share of the samples
//! (`render.indirect_fraction`); filtering it (`render.indirect_filter_px`) lowers its noise
//! at a bias far below the interreflection itself.

use glam::DVec3;
use renderer::brdf::BrdfSpec;
use renderer::integrator::{Layers, RadianceImage, render};
use renderer::scene::{BounceSampling, CameraSpec, SceneSpec, ShapeSpec, SunSpec};
use renderer::world::World;

mod common;
use common::{ITOKAWA_CAMERA, itokawa_view};

fn render_with(bounce_sampling: BounceSampling, max_bounces: u32, seed: u64) -> RadianceImage {
    render_split(bounce_sampling, max_bounces, seed, 1.0, 0, 48)
}

/// [`render_with`] with interreflection from a share `fraction` of the samples, filtered over
/// `filter_px` pixels, on a `size`² image.
fn render_split(
    bounce_sampling: BounceSampling,
    max_bounces: u32,
    seed: u64,
    fraction: f64,
    filter_px: u32,
    size: u32,
) -> RadianceImage {
    let mut spec = itokawa_view("bounce-sampling", seed, [size, size])
        .with_sun(SunSpec::phase_azimuth(30.0, 20.0))
        .with_brdf(BrdfSpec::principled_dielectric(0.8, 0.5))
        .with_sampling(512, max_bounces);
    spec.render.bounce_sampling = bounce_sampling;
    spec.render.indirect_fraction = fraction;
    spec.render.indirect_filter_px = filter_px;
    let world = World::new(spec).unwrap();
    assert_eq!(
        world.horizon().is_some(),
        max_bounces > 1 && bounce_sampling == BounceSampling::Horizon
    );
    render(&world, 512, Layers::default(), &|_| {})
}

/// The interreflection of each pixel: a render with bounces less the direct-light render of
/// the same seed, whose camera samples and sunlight terms are the same numbers, so that only
/// the bounces' noise is left.
fn indirect(bounce_sampling: BounceSampling, seed: u64) -> Vec<f64> {
    let direct = render_with(BounceSampling::Brdf, 1, seed);
    less_direct(&render_with(bounce_sampling, 3, seed), &direct)
}

/// Each pixel of `full` less the same pixel of `direct`.
fn less_direct(full: &RadianceImage, direct: &RadianceImage) -> Vec<f64> {
    full.radiance
        .iter()
        .zip(&direct.radiance)
        .map(|(&f, &d)| f as f64 - d as f64)
        .collect()
}

/// `Σ (a − b)` over pixels and `Σ (a − b)²`, the variance of that sum when both are unbiased
/// estimates of the same image (pixels independent).
fn difference(a: &[f64], b: &[f64]) -> (f64, f64) {
    a.iter()
        .zip(b)
        .map(|(x, y)| x - y)
        .fold((0.0, 0.0), |(s, s2), d| (s + d, s2 + d * d))
}

/// Asserts that the interreflections `a` and `b` have the same flux within four σ of the noise
/// of their [`difference`] (`what`, in the line printed), and that the check is sharp: a bias of
/// a tenth of the interreflection's flux `total` would show as over four σ.
fn assert_same_flux(what: &str, total: f64, a: &[f64], b: &[f64]) {
    let (d, var) = difference(a, b);
    let sigma = var.sqrt();
    eprintln!("indirect flux {total:.4}; {what} {d:.4} ± {sigma:.4}");
    assert!(
        0.1 * total > 4.0 * sigma,
        "too little interreflection to test"
    );
    assert!(d.abs() < 4.0 * sigma, "{:.1} σ apart", d.abs() / sigma);
}

#[test]
fn horizon_sampling_keeps_the_interreflection_and_lowers_its_noise() {
    let brdf = [
        indirect(BounceSampling::Brdf, 3),
        indirect(BounceSampling::Brdf, 4),
    ];
    let horizon = [
        indirect(BounceSampling::Horizon, 3),
        indirect(BounceSampling::Horizon, 4),
    ];
    let total: f64 = brdf[0].iter().sum();
    for (h, b) in horizon.iter().zip(&brdf) {
        assert_same_flux("horizon − brdf", total, h, b);
    }
    // Seed-to-seed spread of each strategy's interreflection: twice its variance.
    let (_, brdf_spread) = difference(&brdf[0], &brdf[1]);
    let (_, horizon_spread) = difference(&horizon[0], &horizon[1]);
    eprintln!(
        "variance ratio brdf / horizon {:.2}",
        brdf_spread / horizon_spread
    );
    assert!(horizon_spread < 0.7 * brdf_spread);
}

/// A scene of the analog `analog` seen from `camera`, 3 bounces with horizon sampling.
fn horizon_world(analog: &str, camera: DVec3, phase_deg: f64) -> World {
    let spec = SceneSpec::default()
        .with_name("horizon-reuse")
        .with_seed(5)
        .with_camera(CameraSpec {
            resolution: [40, 40],
            ..CameraSpec::at(camera)
        })
        .with_sun(SunSpec::phase_azimuth(phase_deg, 10.0))
        .with_shape(ShapeSpec::Analog(analog.into()))
        .with_sampling(16, 3);
    World::new(spec).unwrap()
}

#[test]
fn a_horizon_map_is_reused_only_for_the_same_geometry_and_gives_the_same_image() {
    // The map of one view serves another view of the same body at another phase ...
    // (entries probed by the first render are taken as they are, the rest probed on use).
    let first = horizon_world("itokawa", ITOKAWA_CAMERA, 30.0);
    render(&first, 16, Layers::default(), &|_| {});
    let map = first
        .shared_horizon()
        .expect("a mesh with bounces has a map");
    let probed_by_first = map.probed();
    assert!(probed_by_first > 0 && probed_by_first < map.len());
    let fresh = horizon_world("itokawa", DVec3::new(3.4, 0.3, -0.5), 60.0);
    let reusing = horizon_world("itokawa", DVec3::new(3.4, 0.3, -0.5), 60.0);
    assert!(reusing.reuse_horizon(map.clone()));
    assert!(std::sync::Arc::ptr_eq(
        &reusing.shared_horizon().unwrap(),
        &map
    ));
    // ... and the image is the one a fresh build gives, bit for bit.
    let a = render(&fresh, 16, Layers::default(), &|_| {});
    let b = render(&reusing, 16, Layers::default(), &|_| {});
    assert!(
        a.radiance
            .iter()
            .zip(&b.radiance)
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
    assert!(
        map.probed() > probed_by_first,
        "the second view probed faces of its own"
    );
    let ((fresh_map, mesh), (reused_map, _)) =
        (fresh.horizon().unwrap(), reusing.horizon().unwrap());
    assert_eq!(fresh_map.fingerprint(), reused_map.fingerprint());
    for face in 0..mesh.faces.len() as u32 {
        assert_eq!(
            fresh_map.region(&fresh.body, mesh, face),
            reused_map.region(&reusing.body, mesh, face),
            "face {face}"
        );
    }
    // Another body's map is refused (it would aim bounces at the wrong horizons), and so is
    // a second map once the world has one.
    let other = horizon_world("eros", DVec3::new(0.0, -120.0, 0.0), 30.0);
    assert!(!other.reuse_horizon(map.clone()));
    assert_ne!(other.horizon().unwrap().0.fingerprint(), map.fingerprint());
    assert!(!fresh.reuse_horizon(map.clone()));
    // A world that draws no bounces toward horizons takes none.
    let spec = SceneSpec::default()
        .with_name("direct")
        .with_shape(ShapeSpec::Analog("itokawa".into()))
        .with_camera(CameraSpec::at(ITOKAWA_CAMERA))
        .with_sampling(16, 1);
    let direct = World::new(spec).unwrap();
    assert!(!direct.reuse_horizon(map));
    assert!(direct.horizon().is_none());
}

/// The interreflection of each pixel rendered with a share `fraction` of the paths going on,
/// filtered over `filter_px` pixels (the direct light subtracted as in [`indirect`]: the
/// direct term of every sample is the same number whatever the fraction).
fn split_indirect(seed: u64, fraction: f64, filter_px: u32) -> Vec<f64> {
    let direct = render_split(BounceSampling::Horizon, 1, seed, 1.0, 0, 72);
    let full = render_split(BounceSampling::Horizon, 3, seed, fraction, filter_px, 72);
    less_direct(&full, &direct)
}

#[test]
fn a_share_of_the_paths_keeps_the_interreflection_and_filtering_lowers_its_noise() {
    let all = [
        split_indirect(3, 1.0, 0),
        split_indirect(4, 1.0, 0),
        split_indirect(5, 1.0, 0),
    ];
    let mean: Vec<f64> = (0..all[0].len())
        .map(|k| all.iter().map(|a| a[k]).sum::<f64>() / 3.0)
        .collect();
    let total: f64 = mean.iter().sum();
    // Half of the paths: the same flux within the renders' noise.
    for seed in [6, 7] {
        assert_same_flux("a half − all", total, &split_indirect(seed, 0.5, 0), &mean);
    }
    // Filtered over 2 px: two seeds differ far less than unfiltered (the noise it removes),
    // and its flux is within a per cent of the unfiltered one (the bias it brings: on this
    // 50-px body a 5×5 window spans a tenth of the body).
    let filtered = [split_indirect(8, 0.25, 2), split_indirect(9, 0.25, 2)];
    let unfiltered = [split_indirect(8, 0.25, 0), split_indirect(9, 0.25, 0)];
    let (_, noise_filtered) = difference(&filtered[0], &filtered[1]);
    let (_, noise_unfiltered) = difference(&unfiltered[0], &unfiltered[1]);
    let (flux_shift, _) = difference(&filtered[0], &unfiltered[0]);
    eprintln!(
        "Σ(seed 8 − seed 9)²: filtered {noise_filtered:.5}, unfiltered {noise_unfiltered:.5}; \
         flux shift {flux_shift:.4} of {total:.4}"
    );
    assert!(noise_filtered < 0.25 * noise_unfiltered);
    assert!(flux_shift.abs() < 0.01 * total);
}
