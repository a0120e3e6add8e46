//! One CbC estimate on a 1024×1024 render of Itokawa (about 530 px across, phase 40°, 16
//! samples per pixel, two bounces): with a fresh method, the template rendered and correlated
//! (the cost of each new image's geometry), and again with its template cached (the cost of a
//! geometry seen before).

use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;

use analysis::Image;
use analysis::image_io::render_image;
use analysis::methods::cbc::{Cbc, ShapeModel, ShapePrior};
use analysis::methods::{Context, Method};
use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use renderer::scene::{CameraSpec, SceneSpec, SunSpec};
use renderer::world::World;

fn scene() -> (Image, Context) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/shapes/itokawa.obj");
    let model = ShapeModel::load(&path).unwrap();
    let mut camera = CameraSpec::at(model.centroid + DVec3::new(0.3, -3.5, 0.8));
    camera.resolution = [1024, 1024];
    let spec = SceneSpec::mesh(&path)
        .with_camera(camera)
        .with_sun(SunSpec::phase_azimuth(40.0, 30.0))
        .with_sampling(16, 2);
    let (image, sidecar) = render_image(&World::new(spec).unwrap()).unwrap();
    let ctx = Context {
        shape: Some(Arc::new(ShapePrior::new(Arc::new(model)))),
        ..Context::with_geometry_from_sidecar(&sidecar, Path::new("itokawa.json")).unwrap()
    };
    (image, ctx)
}

fn bench(c: &mut Criterion) {
    let (image, ctx) = scene();
    let mut group = c.benchmark_group("itokawa-1024");
    group.sample_size(10);
    group.bench_function("cbc (template rendered)", |b| {
        b.iter(|| black_box(Cbc::new().estimate(black_box(&image), &ctx)))
    });
    let warm = Cbc::new();
    warm.estimate(&image, &ctx).unwrap();
    group.bench_function("cbc (template cached)", |b| {
        b.iter(|| black_box(warm.estimate(black_box(&image), &ctx)))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
