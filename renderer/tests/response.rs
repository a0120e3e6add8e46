//! `sensor.response` in scene files: the three forms parse and reach the sidecar, bad ones are
//! errors naming the file and key, and a non-linear response changes the sensor image only.

use std::path::Path;

use renderer::scene::{Response, SceneSpec};
use renderer::sidecar::Sidecar;
use renderer::world::World;

mod common;
use common::{SceneText, assert_names_file, render_into, scene_error};

/// The scene with `line` in its `[sensor]` table: 48×40 px, seed 4, 4 spp.
fn scene_text(line: &str) -> String {
    SceneText::sphere("resp", [48, 40])
        .seed(4)
        .render(4, 1)
        .sensor(line)
        .text()
}

fn parse(line: &str) -> renderer::Result<SceneSpec> {
    SceneSpec::parse(&scene_text(line), Path::new("scenes/resp.toml"))
}

#[test]
fn the_three_responses_parse_and_are_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let mut pngs = Vec::new();
    for (line, expected) in [
        ("", Response::Linear),
        ("response = \"linear\"", Response::Linear),
        ("response = \"srgb\"", Response::Srgb),
        ("response = { gamma = 2.2 }", Response::Gamma(2.2)),
    ] {
        let spec = parse(line).unwrap();
        assert_eq!(spec.sensor.response, expected, "{line}");
        let again = SceneSpec::parse(&spec.to_toml().unwrap(), Path::new("x.toml")).unwrap();
        assert_eq!(again.sensor, spec.sensor);
        let out = dir.path().join(pngs.len().to_string());
        render_into(&World::new(spec).unwrap(), &out);
        let sc = Sidecar::read(&out.join("resp.json")).unwrap();
        assert_eq!(sc.sensor.unwrap().response, Some(expected));
        pngs.push((
            std::fs::read(out.join("resp.png")).unwrap(),
            std::fs::read(out.join("resp.exr")).unwrap(),
        ));
    }
    // The radiance is the same whatever the response; the default is linear; the encodings
    // brighten the image's dark half, so the PNGs differ.
    assert!(pngs.iter().all(|p| p.1 == pngs[0].1));
    assert_eq!(pngs[0].0, pngs[1].0);
    assert_ne!(pngs[1].0, pngs[2].0);
    assert_ne!(pngs[2].0, pngs[3].0);
}

#[test]
fn bad_responses_name_the_file_and_key() {
    for (line, expected) in [
        ("response = \"log\"", "sensor.response"),
        ("response = { gamma = 0.0 }", "sensor.response.gamma"),
        ("response = { gamma = nan }", "sensor.response.gamma"),
    ] {
        let msg = scene_error(&scene_text(line), "scenes/resp.toml");
        assert_names_file(&msg, "scenes/resp.toml", &[expected]);
    }
    assert!(parse("response = { gamma = 2.2, offset = 1.0 }").is_err());
}
