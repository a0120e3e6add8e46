//! `analyze --undistort` on a render through a distorting lens: estimates move through the
//! recorded lens's inverse model and are scored against the pinhole projection, and the output
//! names the frame.

use std::process::Command;

use glam::DVec3;
use renderer::brdf::BrdfSpec;
use renderer::camera::distortion::{Brown, Distortion};
use renderer::render::{RenderOptions, render_world};
use renderer::scene::{CameraSpec, LensSpec, LookAt, SceneSpec, SunSpec};
use renderer::sidecar::Sidecar;
use renderer::world::World;
use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_analyze");

fn analyze(args: &[&str]) -> Vec<Value> {
    let out = Command::new(BIN).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice::<Value>(&out.stdout)
        .unwrap()
        .as_array()
        .unwrap()
        .clone()
}

#[test]
fn undistort_moves_estimates_through_the_recorded_lens() {
    let dir = tempfile::tempdir().unwrap();
    // A body well off the boresight through strong barrel distortion: the distorted and the
    // pinhole centres are pixels apart.
    let lens = LensSpec::new(Distortion::Brown(Brown {
        k1: -0.8,
        k2: 0.0,
        k3: 0.0,
        p1: 0.0,
        p2: 0.0,
    }));
    let spec = SceneSpec {
        name: "barrel".into(),
        seed: 2,
        camera: CameraSpec {
            resolution: [128, 128],
            fov_deg: 30.0,
            position: DVec3::new(0.0, -30.0, 0.0),
            look_at: LookAt::Point(DVec3::new(4.2, 0.0, 4.2)),
            up: DVec3::Z,
            distortion: Some(lens),
        },
        sun: SunSpec::phase_azimuth(0.0, 0.0),
        ..SceneSpec::sphere(1.0)
    }
    .with_brdf(BrdfSpec::Lambert { albedo: 0.3 })
    .with_sampling(16, 1);
    let world = World::new(spec).unwrap();
    let options = RenderOptions {
        out_dir: dir.path().to_path_buf(),
        ..RenderOptions::default()
    };
    render_world(&world, &options, &|_| {}).unwrap();
    let sidecar = Sidecar::read(&dir.path().join("barrel.json")).unwrap();
    let (com, pin) = (sidecar.com_px.unwrap(), sidecar.com_px_pinhole.unwrap());
    assert!(
        (com[0] - pin[0]).hypot(com[1] - pin[1]) > 1.0,
        "{com:?} {pin:?}"
    );
    let exr = dir.path().join("barrel.exr");
    let exr = exr.to_str().unwrap();

    let taken = analyze(&[exr, "--methods", "cob", "--json"]);
    let moved = analyze(&[exr, "--methods", "cob", "--json", "--undistort"]);
    let (a, b) = (&taken[0], &moved[0]);
    assert!(a.get("frame").is_none());
    assert_eq!(b["frame"], "undistorted");
    let f = |v: &Value, k: &str| v[k].as_f64().unwrap();
    let lens = sidecar.lens.unwrap();
    let expect = lens.undistorted_pixel([f(a, "u"), f(a, "v")]).unwrap();
    assert!((f(b, "u") - expect[0]).abs() < 1e-9 && (f(b, "v") - expect[1]).abs() < 1e-9);
    // Each error is stated against its own frame's truth.
    let cee_taken = (f(a, "u") - com[0]).hypot(f(a, "v") - com[1]);
    let cee_moved = (f(b, "u") - pin[0]).hypot(f(b, "v") - pin[1]);
    assert!((f(a, "cee_px") - cee_taken).abs() < 1e-9);
    assert!((f(b, "cee_px") - cee_moved).abs() < 1e-9);
    // At phase 0 the centre of brightness of a sphere sits near its centre in either frame.
    assert!(
        cee_taken < 1.0 && cee_moved < 1.0,
        "{cee_taken} {cee_moved}"
    );

    let csv = Command::new(BIN)
        .args([exr, "--methods", "cob", "--csv", "--undistort"])
        .output()
        .unwrap();
    let text = String::from_utf8(csv.stdout).unwrap();
    assert!(text.lines().next().unwrap().ends_with(",frame"), "{text}");
    assert!(
        text.lines().nth(1).unwrap().ends_with(",undistorted"),
        "{text}"
    );
}
