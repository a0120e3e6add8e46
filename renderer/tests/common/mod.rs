//! Fixtures shared by the renderer's integration tests: the text of the small sphere scene
//! they write and break ([`SceneText`]), the checks that a bad scene's error message names its
//! file and key, and the set-ups that write files into a temporary folder and render into it.
//!
//! Each test file includes this module with `mod common;` and uses a part of it, hence the
//! `dead_code` allowance: what one test crate leaves unused another uses.
#![allow(dead_code)]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use glam::DVec3;
use renderer::brdf::BrdfSpec;
use renderer::closed_form::{SphereImage, sphere_image};
use renderer::render::{RenderOptions, render_world};
use renderer::scene::{CameraSpec, LensSpec, LookAt, SceneSpec, ShapeSpec};
use renderer::world::World;

/// The text of a scene file of the small test scene: a Lambertian (albedo 0.2) unit sphere at
/// the origin seen from 20 km down −y through a 10° field of view, at phase 30°; the parts the
/// tests vary are set by the builder methods, and [`SceneText::text`] writes it out.
#[derive(Clone, Debug)]
pub struct SceneText {
    name: String,
    seed: Option<u64>,
    resolution: [u32; 2],
    aim: String,
    camera_lines: Vec<String>,
    sun: String,
    shape: String,
    render: Option<(u32, u32)>,
    appended: Vec<String>,
}

impl SceneText {
    /// The scene `name` at `resolution` (width, height), without a seed or a `[render]` table,
    /// the camera looking at the centre of mass.
    pub fn sphere(name: &str, resolution: [u32; 2]) -> Self {
        SceneText {
            name: name.to_string(),
            seed: None,
            resolution,
            aim: "look_at_com = true".to_string(),
            camera_lines: Vec::new(),
            sun: "phase_deg = 30.0".to_string(),
            shape: "sphere = { radius = 1.0 }".to_string(),
            render: None,
            appended: Vec::new(),
        }
    }

    /// Sets `seed`.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = Some(seed);
        self
    }

    /// Replaces the camera's `look_at_com = true` by `line`.
    pub fn aim(mut self, line: &str) -> Self {
        self.aim = line.to_string();
        self
    }

    /// Adds `line` to the `[camera]` table.
    pub fn camera_line(mut self, line: &str) -> Self {
        self.camera_lines.push(line.to_string());
        self
    }

    /// Replaces the `[sun]` table's `phase_deg = 30.0` by `lines`.
    pub fn sun(mut self, lines: &str) -> Self {
        self.sun = lines.to_string();
        self
    }

    /// Replaces the body's `sphere = { radius = 1.0 }` by `line` (another sphere, a mesh ...).
    pub fn shape(mut self, line: &str) -> Self {
        self.shape = line.to_string();
        self
    }

    /// Adds a `[render]` table of `spp` samples per pixel and `max_bounces` bounces.
    pub fn render(mut self, spp: u32, max_bounces: u32) -> Self {
        self.render = Some((spp, max_bounces));
        self
    }

    /// Adds a `[sensor]` table of `lines` at the end.
    pub fn sensor(self, lines: &str) -> Self {
        self.append(&format!("[sensor]\n{lines}"))
    }

    /// Adds `text` (whole tables) at the end.
    pub fn append(mut self, text: &str) -> Self {
        self.appended.push(text.to_string());
        self
    }

    /// The scene file's text.
    pub fn text(&self) -> String {
        let mut t = format!("name = \"{}\"\n", self.name);
        if let Some(seed) = self.seed {
            writeln!(t, "seed = {seed}").unwrap();
        }
        let [width, height] = self.resolution;
        writeln!(
            t,
            "[camera]\nresolution = [{width}, {height}]\nfov_deg = 10.0\n\
             position = [0.0, -20.0, 0.0]\n{}\nup = [0.0, 0.0, 1.0]",
            self.aim
        )
        .unwrap();
        for line in &self.camera_lines {
            writeln!(t, "{line}").unwrap();
        }
        writeln!(
            t,
            "[sun]\n{}\n[body]\n{}\nbrdf = {{ model = \"lambert\", albedo = 0.2 }}",
            self.sun, self.shape
        )
        .unwrap();
        if let Some((spp, max_bounces)) = self.render {
            writeln!(t, "[render]\nspp = {spp}\nmax_bounces = {max_bounces}").unwrap();
        }
        for text in &self.appended {
            writeln!(t, "{text}").unwrap();
        }
        t
    }
}

/// `text` parsed as the scene file `path` (which need not exist); panics if it does not parse.
pub fn parse_scene(text: &str, path: &str) -> SceneSpec {
    SceneSpec::parse(text, Path::new(path)).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// The message of the error that `text`, parsed as the scene file `path` and made a world,
/// gives; panics if the scene is accepted.
pub fn scene_error(text: &str, path: &str) -> String {
    match SceneSpec::parse(text, Path::new(path)).and_then(World::new) {
        Ok(_) => panic!("scene was accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// The message of the error that the scene file at `path`, loaded and made a world, gives;
/// panics if the scene is accepted.
pub fn scene_file_error(path: &Path) -> String {
    match SceneSpec::load(path).and_then(World::new) {
        Ok(_) => panic!("scene {} was accepted", path.display()),
        Err(e) => e.to_string(),
    }
}

/// Asserts that the error message `message` names `file` and says each of `expected`.
pub fn assert_names_file(message: &str, file: &str, expected: &[&str]) {
    assert!(
        message.contains(file),
        "message does not name {file}: {message}"
    );
    for e in expected {
        assert!(message.contains(e), "message {message:?} lacks {e:?}");
    }
}

/// Writes `contents` to the file `name` in `dir`; returns its path.
pub fn write_file(dir: &Path, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, contents).unwrap();
    path
}

/// Renders `world` into the folder `out_dir` (EXR, image and sidecar), as the library does with
/// default options.
pub fn render_into(world: &World, out_dir: &Path) {
    let options = RenderOptions {
        out_dir: out_dir.to_path_buf(),
        ..RenderOptions::default()
    };
    render_world(world, &options, &|_| {}).unwrap();
}

/// The `render-scene` command line program, to be given its arguments.
pub fn render_scene_command() -> Command {
    Command::new(env!("CARGO_BIN_EXE_render-scene"))
}

/// The camera of the closed-form comparisons: 176×128 px, 10°, 20 km off, aimed off the
/// sphere's centre and rolled, so that the sphere is off-centre on a non-square image.
pub fn off_centre_camera(distortion: Option<LensSpec>) -> CameraSpec {
    CameraSpec {
        resolution: [176, 128],
        fov_deg: 10.0,
        position: DVec3::new(0.5, -20.0, 0.3),
        look_at: LookAt::Point(DVec3::new(-0.6, 0.0, 0.45)),
        up: DVec3::new(0.1, 0.0, 1.0),
        distortion,
    }
}

/// The closed-form image of the unit sphere at the origin that `world` renders with `brdf`,
/// each pixel's footprint sampled `samples`² times.
pub fn exact_sphere_image(world: &World, brdf: &BrdfSpec, samples: usize) -> SphereImage {
    sphere_image(
        &world.camera,
        DVec3::ZERO,
        1.0,
        world.sun.direction,
        world.sun.irradiance,
        brdf,
        samples,
    )
}

/// A closed tetrahedron with outward (counter-clockwise) faces, as OBJ text.
pub const TETRAHEDRON_OBJ: &str =
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

/// Where the cameras of the Itokawa views stand: 3.5 km off, a little to the side and above.
pub const ITOKAWA_CAMERA: DVec3 = DVec3::new(0.2, -3.4, 0.6);

/// The scene `name` of `seed`: the analog Itokawa seen from [`ITOKAWA_CAMERA`] at
/// `resolution`, with the default Sun, BRDF and sampling.
pub fn itokawa_view(name: &str, seed: u64, resolution: [u32; 2]) -> SceneSpec {
    SceneSpec::default()
        .with_name(name)
        .with_seed(seed)
        .with_camera(CameraSpec {
            resolution,
            ..CameraSpec::at(ITOKAWA_CAMERA)
        })
        .with_shape(ShapeSpec::Analog("itokawa".into()))
}
