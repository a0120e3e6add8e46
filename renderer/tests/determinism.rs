//! Same seed, same image, whatever the thread count: 1 and 2 threads give byte-identical EXR
//! and PNG files, for a multi-bounce render of a concave mesh with sensor noise and blur, with
//! every pixel at the full count, with adaptive sampling, and with interreflection from a
//! share of the samples, filtered. Every scene draws first bounces toward the facets' horizons,
//! whose entries are probed as paths first meet them, by whichever thread does.

use std::fs;
use std::path::Path;

use glam::DVec3;
use renderer::brdf::BrdfSpec;
use renderer::scene::{BlurSpec, CameraSpec, NoiseSpec, SceneSpec, SensorSpec, ShapeSpec, SunSpec};
use renderer::world::World;

mod common;
use common::render_into;

/// How the determinism scenes sample: every pixel alike, or adaptively to a per-pixel or a
/// centroid target.
#[derive(Clone, Copy, Debug)]
enum Sampling {
    Plain,
    Relative(f64),
    Centroid(f64),
    /// Interreflection from a share of the samples, filtered.
    SplitFiltered,
}

fn scene(seed: u64, sampling: Sampling) -> SceneSpec {
    let (target, centroid) = match sampling {
        Sampling::Plain | Sampling::SplitFiltered => (None, None),
        Sampling::Relative(t) => (Some(t), None),
        Sampling::Centroid(t) => (None, Some(t)),
    };
    let mut spec = SceneSpec::default()
        .with_name("det")
        .with_seed(seed)
        .with_camera(CameraSpec {
            resolution: [96, 80],
            position: DVec3::new(0.0, -6.0, 0.5),
            ..CameraSpec::default()
        })
        .with_sun(SunSpec {
            angular_radius_deg: 0.27,
            ..SunSpec::phase_azimuth(50.0, 70.0)
        })
        .with_shape(ShapeSpec::Analog("itokawa".into()))
        .with_brdf(BrdfSpec::principled_dielectric(0.3, 0.4))
        .with_sampling(
            match sampling {
                Sampling::Plain => 8,
                Sampling::SplitFiltered => 12,
                _ => 32,
            },
            4,
        )
        .with_target(target)
        .with_centroid_target(centroid)
        .with_sensor(SensorSpec {
            bits: 12,
            noise: NoiseSpec {
                shot: true,
                read_sigma_e: 3.0,
                dark_current_e: 1.0,
            },
            blur: Some(BlurSpec::Gaussian { sigma_px: 0.8 }),
            ..SensorSpec::default()
        });
    if let Sampling::SplitFiltered = sampling {
        spec.render.indirect_fraction = 0.3;
        spec.render.indirect_filter_px = 3;
    }
    spec
}

fn render_with_threads(
    threads: usize,
    seed: u64,
    sampling: Sampling,
    out: &Path,
) -> (Vec<u8>, Vec<u8>) {
    let world = World::new(scene(seed, sampling)).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| render_into(&world, out));
    (
        fs::read(out.join("det.exr")).unwrap(),
        fs::read(out.join("det.png")).unwrap(),
    )
}

fn check_thread_independence(sampling: Sampling) {
    let dir = tempfile::tempdir().unwrap();
    let (exr1, png1) = render_with_threads(1, 5, sampling, &dir.path().join("t1"));
    // Several 2-thread runs: scheduling differs from run to run, the bytes must not.
    for run in 0..4 {
        let (exr2, png2) =
            render_with_threads(2, 5, sampling, &dir.path().join(format!("t2-{run}")));
        for (file, one, two) in [("EXR", &exr1, &exr2), ("PNG", &png1, &png2)] {
            assert!(
                one == two,
                "{file} differs between 1 and 2 threads (run {run}, {sampling:?})"
            );
        }
    }
    let (exr3, _) = render_with_threads(2, 6, sampling, &dir.path().join("t3"));
    assert!(exr1 != exr3, "a different seed must give a different image");
}

/// One test `$name` for each `$name: $sampling;`, checking the thread independence of that
/// sampling.
macro_rules! thread_independence_tests {
    ($($(#[$doc:meta])* $name:ident: $sampling:expr;)*) => {
        $(
            $(#[$doc])*
            #[test]
            fn $name() {
                check_thread_independence($sampling);
            }
        )*
    };
}

thread_independence_tests! {
    one_and_two_threads_give_identical_files: Sampling::Plain;
    /// Adaptive sampling decides between passes from per-pixel data only: still
    /// thread-independent.
    adaptive_sampling_gives_identical_files_on_any_thread_count: Sampling::Relative(0.02);
    /// The share of samples whose paths go on is fixed per pixel, and the filter reads whole
    /// rows of finished estimates: still thread-independent.
    split_and_filtered_interreflection_gives_identical_files_on_any_thread_count:
        Sampling::SplitFiltered;
    /// So does the centroid target, whose per-pixel counts come from sums over the whole image.
    centroid_targeted_sampling_gives_identical_files_on_any_thread_count: Sampling::Centroid(0.01);
}
