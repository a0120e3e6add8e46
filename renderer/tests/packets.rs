//! Packets and the wide tree change nothing: the same scene rendered one ray at a time through
//! the binary tree (`single`, the reference) and with packets and the wide tree at every SIMD
//! level this CPU supports gives byte-identical radiance (and the same ray counts). One test in
//! this file, as it switches the process-wide trace mode.

use renderer::brdf::BrdfSpec;
use renderer::geometry::SimdLevel;
use renderer::geometry::packet::{TraceMode, set_trace_mode, trace_mode};
use renderer::integrator::{Layers, render};
use renderer::scene::SunSpec;
use renderer::world::World;

mod common;
use common::itokawa_view;

#[test]
fn packet_renders_are_byte_identical_to_single_ray_renders() {
    let spec = itokawa_view("packets", 21, [96, 64])
        .with_sun(SunSpec::phase_azimuth(60.0, 30.0))
        .with_brdf(BrdfSpec::Lambert { albedo: 0.2 })
        .with_sampling(8, 3);
    let world = World::new(spec).unwrap();
    let layers = Layers {
        depth: true,
        normals: true,
        mask: true,
    };
    let bytes = |img: &renderer::integrator::RadianceImage| -> Vec<u8> {
        img.radiance.iter().flat_map(|v| v.to_le_bytes()).collect()
    };

    set_trace_mode(TraceMode::SingleRay);
    assert_eq!(trace_mode(), TraceMode::SingleRay);
    let single = render(&world, 8, layers, &|_| {});
    assert!(single.stats.camera_hits > 0 && single.stats.shadow > 0 && single.stats.bounce > 0);
    for level in SimdLevel::supported() {
        set_trace_mode(TraceMode::Packets(level));
        assert_eq!(trace_mode(), TraceMode::Packets(level));
        let packed = render(&world, 8, layers, &|_| {});
        assert!(
            bytes(&packed) == bytes(&single),
            "{level:?}: radiance differs"
        );
        assert_eq!(packed.mask, single.mask, "{level:?}");
        assert_eq!(packed.stats, single.stats, "{level:?}");
    }
}
