//! `study scene`: the scene files it writes render the study's own images byte for byte (PNG
//! and EXR), on the paper spec's quick plan with its real shape models; bad arguments are
//! clear errors.

use std::path::Path;

use analysis::study::{RunOptions, StudySpec, View, run_study};
use renderer::render::{RenderOptions, render_world};
use renderer::scene::{SceneSpec, ShapeSpec};
use renderer::world::World;

mod common;

const ONLY: &str = "1-9-9,5-5-5";

/// `study scene SPEC ARGS… --out OUT`, which must succeed.
fn write_scenes(spec: &Path, args: &[&str], out: &Path) {
    let mut all = vec!["scene", spec.to_str().unwrap()];
    all.extend(args);
    all.extend(["--out", out.to_str().unwrap()]);
    let o = common::study(&all);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn written_scenes_render_the_study_images_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let spec_path = common::paper_spec(tmp.path());
    let spec = StudySpec::load(&spec_path).unwrap();
    let out = tmp.path().join("study");
    let views = vec![View::X, View::Z];
    let opts = RunOptions {
        only: Some(vec![[1, 9, 9], [5, 5, 5]]),
        views: Some(views),
        ..common::quick(&out)
    };
    let outcome = run_study(&spec, &spec_path, &opts, &|_| {}).unwrap();
    assert!(outcome.failures.is_empty(), "{:?}", outcome.failures);
    assert_eq!(outcome.images, 4);

    let scenes = tmp.path().join("scenes");
    write_scenes(
        &spec_path,
        &["--quick", "--only", ONLY, "--view", "x,z"],
        &scenes,
    );

    let rendered = tmp.path().join("rendered");
    for name in ["1-9-9_x", "1-9-9_z", "5-5-5_x", "5-5-5_z"] {
        // What `render-scene FILE --out DIR` does.
        let file = scenes.join(format!("{name}.toml"));
        let scene = SceneSpec::load(&file).unwrap();
        assert_eq!(scene.name, name);
        let stem = &name[..5];
        assert_eq!(
            scene.body.shape,
            ShapeSpec::Mesh(format!("{stem}.obj").into())
        );
        assert!(scenes.join(format!("{stem}.obj")).is_file());
        let world = World::new(scene).unwrap();
        let options = RenderOptions {
            out_dir: rendered.clone(),
            spp: None,
            model_metadata: None,
        };
        render_world(&world, &options, &|_| {}).unwrap();
        for ext in ["png", "exr"] {
            let study_image = std::fs::read(out.join(format!("renders/{name}.{ext}"))).unwrap();
            let from_file = std::fs::read(rendered.join(format!("{name}.{ext}"))).unwrap();
            assert!(
                study_image == from_file,
                "{name}.{ext}: the scene file's render differs from the study's"
            );
        }
    }
    // The full plan's scene is another file: the quick one's resolution and samples differ.
    let full = tmp.path().join("full");
    write_scenes(&spec_path, &["--only", "1-9-9", "--view", "x"], &full);
    let quick = SceneSpec::load(&scenes.join("1-9-9_x.toml")).unwrap();
    let full = SceneSpec::load(&full.join("1-9-9_x.toml")).unwrap();
    assert_eq!(full.camera.resolution, [spec.render.resolution; 2]);
    assert_ne!(quick.camera.resolution, full.camera.resolution);
    assert_eq!(quick.seed, full.seed);
}

#[test]
fn bad_scene_arguments_are_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let spec_path = common::paper_spec(tmp.path());
    let spec = spec_path.to_str().unwrap();
    let out = tmp.path().join("o");
    let out = out.to_str().unwrap();
    for (args, expected) in [
        (vec!["scene", spec, "--only", "1-9", "--out", out], "--only"),
        (
            vec![
                "scene", spec, "--only", "1-9-9", "--view", "w", "--out", out,
            ],
            "--view: \"w\" is not x, y or z",
        ),
        (
            vec![
                "scene",
                "no/such/spec.toml",
                "--only",
                "1-9-9",
                "--out",
                out,
            ],
            "no/such/spec.toml",
        ),
    ] {
        let o = common::study(&args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}
