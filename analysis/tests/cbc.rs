//! CbC on renders of the project's real shape models: the true model at the exact geometry,
//! a shifted image, a wrong a-priori range, and its refusals and errors.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use analysis::image_io::render_image;
use analysis::methods::cbc::{SceneGeometry, ShapeModel, ShapePrior};
use analysis::methods::{Context, Estimate, Method, Options, by_name};
use analysis::sidecar::Sidecar;
use analysis::{Image, Refusal};
use glam::DVec3;
use renderer::camera::distortion::{Brown, Distortion};
use renderer::scene::{CameraSpec, LensSpec, LookAt, SceneSpec, SunSpec};
use renderer::world::World;

fn shape(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenes/shapes")
        .join(format!("{name}.obj"))
}

/// A 512² render of the model `name` (in km) from `distance` bounding radii along `axis`, Sun
/// at `phase_deg`, direct light and one bounce, Lambertian; the camera looks at `look_at`
/// (the centre of mass when `None`). Returns the sensor image and its sidecar.
fn render(name: &str, axis: DVec3, phase_deg: f64, look_at: Option<DVec3>) -> (Image, Sidecar) {
    render_through(name, axis, 12.0, phase_deg, look_at, None)
}

/// [`render`] from `distance` bounding radii, through the lens `lens` (`None`: the pinhole).
fn render_through(
    name: &str,
    axis: DVec3,
    distance: f64,
    phase_deg: f64,
    look_at: Option<DVec3>,
    lens: Option<LensSpec>,
) -> (Image, Sidecar) {
    let model = ShapeModel::load(&shape(name)).unwrap();
    let radius = model.mesh.max_distance_from(model.centroid);
    let mut camera = CameraSpec::at(model.centroid + axis.normalize() * distance * radius);
    camera.resolution = [512, 512];
    camera.look_at = look_at.map_or(LookAt::CenterOfMass, LookAt::Point);
    camera.distortion = lens;
    camera.up = if axis.normalize().z.abs() > 0.9 {
        DVec3::Y
    } else {
        DVec3::Z
    };
    let spec = SceneSpec::mesh(shape(name))
        .with_camera(camera)
        .with_sun(SunSpec::phase_azimuth(phase_deg, 30.0))
        .with_sampling(16, 2)
        .with_seed(7);
    render_image(&World::new(spec).unwrap()).unwrap()
}

fn prior(name: &str) -> ShapePrior {
    ShapePrior::new(Arc::new(ShapeModel::load(&shape(name)).unwrap()))
}

fn context(sidecar: &Sidecar, prior: ShapePrior) -> Context {
    Context {
        shape: Some(Arc::new(prior)),
        ..Context::with_geometry_from_sidecar(sidecar, Path::new("test.json")).unwrap()
    }
}

fn cbc() -> Box<dyn Method> {
    by_name("cbc", &Options::default()).unwrap()
}

fn estimate(image: &Image, ctx: &Context) -> Estimate {
    cbc().estimate(image, ctx).unwrap()
}

#[test]
fn the_true_model_at_the_exact_geometry_gives_the_centre_of_mass() {
    for (name, axis, phase) in [
        ("itokawa", DVec3::new(0.2, -1.0, 0.3), 40.0),
        ("eros", DVec3::new(1.0, 0.3, 0.2), 20.0),
        ("bennu", DVec3::new(0.0, 0.2, 1.0), 60.0),
    ] {
        let (image, sidecar) = render(name, axis, phase, None);
        let ctx = context(&sidecar, prior(name));
        let e = estimate(&image, &ctx);
        let com = sidecar.com_px.unwrap();
        let cee = e.cee(com);
        assert!(cee < 0.1, "{name}: CEE {cee} px ({e:?}, true {com:?})");
        let range = e.range(&ctx).unwrap();
        let true_range = sidecar.range.unwrap();
        assert!(
            (range / true_range - 1.0).abs() < 0.002,
            "{name}: range {range} for {true_range}"
        );
        // The shape-blind centre of brightness is far off at these phases: CbC did the work.
        let cob = by_name("cob", &Options::default())
            .unwrap()
            .estimate(&image, &ctx)
            .unwrap();
        assert!(
            cob.cee(com) > 5.0 * cee.max(0.02),
            "{name}: CoB {}",
            cob.cee(com)
        );
    }
}

/// Through a lens with distortion the template is imaged through the same lens: off the
/// optical axis, where the lens moves the body by pixels, CbC still finds the (distorted)
/// projection of the centre of mass; a pinhole template misses it.
#[test]
fn a_lensed_image_is_matched_through_its_lens() {
    let model = ShapeModel::load(&shape("itokawa")).unwrap();
    let radius = model.mesh.max_distance_from(model.centroid);
    // From 30 radii, the body half-way to the frame's corner, under strong barrel distortion.
    let aside = model.centroid + DVec3::new(0.0, 0.85 * radius, -0.85 * radius);
    let lens = LensSpec::new(Distortion::Brown(Brown {
        k1: -8.0,
        k2: 0.0,
        k3: 0.0,
        p1: 0.0,
        p2: 0.0,
    }));
    let axis = DVec3::new(1.0, 0.2, 0.1);
    let (image, sidecar) = render_through("itokawa", axis, 30.0, 30.0, Some(aside), Some(lens));
    let com = sidecar.com_px.unwrap();
    let pinhole = sidecar.com_px_pinhole.unwrap();
    let moved = (com[0] - pinhole[0]).hypot(com[1] - pinhole[1]);
    assert!(moved > 1.0, "the lens moves the centre by {moved} px only");
    let ctx = context(&sidecar, prior("itokawa"));
    assert!(ctx.scene.as_ref().unwrap().lens.is_some());
    let cee = estimate(&image, &ctx).cee(com);
    assert!(cee < 0.15, "through the lens: CEE {cee} px");
    let mut flat = (**ctx.scene.as_ref().unwrap()).clone();
    flat.lens = None;
    let pinhole_ctx = Context {
        scene: Some(Arc::new(flat)),
        ..ctx.clone()
    };
    let missed = estimate(&image, &pinhole_ctx).cee(com);
    assert!(
        missed > 4.0 * cee.max(0.05),
        "a pinhole template: CEE {missed} px"
    );
}

#[test]
fn a_shifted_image_gives_the_shift_back() {
    // The image is taken with the camera pointed off the centre of mass by a fraction of a
    // pixel and a few pixels; the template is rendered with the camera pointed at it (the
    // a-priori pointing), so the correlation must find the offset.
    let model = ShapeModel::load(&shape("itokawa")).unwrap();
    let (_, exact) = render("itokawa", DVec3::new(0.2, -1.0, 0.3), 40.0, None);
    let aim = model.centroid + DVec3::new(0.0131, 0.0, -0.0077);
    let (image, shifted) = render("itokawa", DVec3::new(0.2, -1.0, 0.3), 40.0, Some(aim));
    let com = shifted.com_px.unwrap();
    let centre = exact.com_px.unwrap();
    let moved = (com[0] - centre[0]).hypot(com[1] - centre[1]);
    assert!(moved > 3.0, "the shift is {moved} px");
    let ctx = context(&exact, prior("itokawa"));
    let e = estimate(&image, &ctx);
    assert!(
        e.cee(com) < 0.1,
        "CEE {} px ({e:?}, true {com:?})",
        e.cee(com)
    );
}

#[test]
fn a_wrong_a_priori_range_is_searched_and_recovered() {
    let (image, sidecar) = render("eros", DVec3::new(1.0, 0.3, 0.2), 20.0, None);
    let true_range = sidecar.range.unwrap();
    for scale in [1.15, 0.9] {
        let ctx = context(
            &sidecar,
            ShapePrior {
                range_scale: scale,
                ..prior("eros")
            },
        );
        let e = estimate(&image, &ctx);
        let range = e.range(&ctx).unwrap();
        assert!(
            (range / true_range - 1.0).abs() < 0.002,
            "a-priori ×{scale}: range {range} for {true_range}"
        );
        let cee = e.cee(sidecar.com_px.unwrap());
        assert!(cee < 0.15, "a-priori ×{scale}: CEE {cee} px");
    }
}

#[test]
fn an_attitude_error_moves_the_answer_and_is_seeded() {
    let (image, sidecar) = render("itokawa", DVec3::new(0.2, -1.0, 0.3), 40.0, None);
    let com = sidecar.com_px.unwrap();
    let tilted = |seed| {
        let ctx = context(
            &sidecar,
            ShapePrior {
                attitude_error_deg: 10.0,
                attitude_seed: seed,
                ..prior("itokawa")
            },
        );
        estimate(&image, &ctx)
    };
    let (a, b, c) = (tilted(1), tilted(1), tilted(2));
    assert_eq!(a, b, "the same seed gives the same answer");
    assert_ne!(a, c, "another seed turns about another axis");
    assert!(a.cee(com) > 0.2 && a.cee(com) < 60.0, "CEE {}", a.cee(com));
}

#[test]
fn refusals() {
    let (image, sidecar) = render("bennu", DVec3::new(0.0, 0.2, 1.0), 60.0, None);
    let method = cbc();
    let with_geometry = Context::with_geometry_from_sidecar(&sidecar, Path::new("x.json")).unwrap();
    assert_eq!(
        method.estimate(&image, &with_geometry),
        Err(Refusal::NoShapeModel)
    );
    let no_geometry = Context {
        shape: Some(Arc::new(prior("bennu"))),
        ..Context::from_sidecar(&sidecar)
    };
    assert_eq!(
        method.estimate(&image, &no_geometry),
        Err(Refusal::NoGeometry)
    );
    let ctx = context(&sidecar, prior("bennu"));
    let smaller = Image::from_fn(256, 256, |i, j| image.get(2 * i, 2 * j));
    assert_eq!(method.estimate(&smaller, &ctx), Err(Refusal::NoGeometry));
    let blank = Image::zeros(512, 512);
    assert_eq!(method.estimate(&blank, &ctx), Err(Refusal::Blank));
    // Far too close: the template overflows the frame (or the camera is inside the model).
    for scale in [0.3, 0.05] {
        let near = context(
            &sidecar,
            ShapePrior {
                range_scale: scale,
                ..prior("bennu")
            },
        );
        assert_eq!(
            method.estimate(&image, &near),
            Err(Refusal::TemplateOffImage),
            "×{scale}"
        );
    }
    // The a-priori pointing puts the body out of the frame.
    let elsewhere = SceneGeometry {
        look_at: [5.0, 5.0, 5.0],
        ..SceneGeometry::from_sidecar(&sidecar, Path::new("x.json")).unwrap()
    };
    let off = Context {
        scene: Some(Arc::new(elsewhere)),
        ..ctx.clone()
    };
    assert_eq!(
        method.estimate(&image, &off),
        Err(Refusal::TemplateOffImage)
    );
}

#[test]
fn errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nothing.obj");
    let e = ShapeModel::load(&missing).unwrap_err().to_string();
    assert!(e.contains("nothing.obj"), "{e}");
    // The error of loading the OBJ `text` written as `name`.
    let load_error = |name: &str, text: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        ShapeModel::load(&path).unwrap_err().to_string()
    };
    // An open mesh (a tetrahedron without one face) encloses no volume.
    let e = load_error(
        "open.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\n",
    );
    assert!(e.contains("open.obj") && e.contains("not closed"), "{e}");
    // Inward-facing faces: a negative volume.
    let e = load_error(
        "inside-out.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 4 2\nf 1 3 4\nf 2 4 3\n",
    );
    assert!(e.contains("inside-out.obj") && e.contains("volume"), "{e}");
    // A sidecar written before the attitude was recorded.
    let mut old = serde_json::to_value(render_sidecar()).unwrap();
    old["model"].as_object_mut().unwrap().remove("attitude");
    let old: Sidecar = serde_json::from_value(old).unwrap();
    let e = Context::with_geometry_from_sidecar(&old, Path::new("dir/old.json"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("dir/old.json") && e.contains("attitude"), "{e}");
    let bad = ShapePrior {
        range_scale: -1.0,
        ..prior("bennu")
    };
    assert!(bad.check().is_err());
}

fn render_sidecar() -> Sidecar {
    render("bennu", DVec3::new(0.0, 0.2, 1.0), 60.0, None).1
}

#[test]
fn a_render_records_the_identity_attitude() {
    let sidecar = render_sidecar();
    let attitude = sidecar.model.as_ref().unwrap().attitude.unwrap();
    assert_eq!(attitude, renderer::sidecar::IDENTITY_ATTITUDE);
}
