//! The exact text `render-scene` prints for a few bad inputs: each cause said once, naming the
//! file to fix (a missing scene, malformed TOML, a broken OBJ, a PLY header claiming 10⁹
//! vertices, a camera inside the body).

use std::path::Path;

mod common;
use common::{render_scene_command, write_file};

/// Writes `files` (name, contents) in `dir`, renders the scene file `scene` there and asserts
/// that `render-scene` fails printing exactly `expected`.
fn assert_fails_with(dir: &Path, files: &[(&str, &str)], scene: &str, expected: &str) {
    for (name, contents) in files {
        write_file(dir, name, contents);
    }
    let out = render_scene_command()
        .current_dir(dir)
        .args([scene, "--quiet", "--out", "out"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert_eq!(String::from_utf8(out.stderr).unwrap(), expected);
}

const SCENE: &str = include_str!("../../scenes/sphere-lambert-p030.toml");
const SPHERE: &str = "sphere = { radius = 1.0, center = [0.0, 0.0, 0.0] }";

/// [`SCENE`] with the mesh file `mesh` for its body.
fn with_mesh(mesh: &str) -> String {
    SCENE.replace(SPHERE, &format!("mesh = \"{mesh}\""))
}

#[test]
fn messages_say_each_thing_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert_fails_with(
        d,
        &[],
        "missing.toml",
        "error: missing.toml: No such file or directory (os error 2)\n1 of 1 scene(s) failed\n",
    );
    assert_fails_with(
        d,
        &[("bad.toml", "name = \"x\"\n[camera\n")],
        "bad.toml",
        "error: bad.toml: TOML parse error at line 2, column 8\n  |\n2 | [camera\n  |        ^\n\
         unclosed table, expected `]`\n1 of 1 scene(s) failed\n",
    );
    assert_fails_with(
        d,
        &[
            ("broken.obj", "v 0 0 0\nv 1 0 zebra\nv 0 1 0\nf 1 2 3\n"),
            ("obj.toml", &with_mesh("broken.obj")),
        ],
        "obj.toml",
        "error: preparing obj.toml: broken.obj: cannot parse OBJ: position parse error at line \
         2: `v 1 0 zebra`\n1 of 1 scene(s) failed\n",
    );
    let huge_ply = "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\n\
                    property float x\nproperty float y\nproperty float z\nelement face 0\n\
                    property list uchar int vertex_indices\nend_header\n";
    assert_fails_with(
        d,
        &[("huge.ply", huge_ply), ("ply.toml", &with_mesh("huge.ply"))],
        "ply.toml",
        "error: preparing ply.toml: huge.ply: PLY: the header declares 1000000000 `vertex` rows \
         but the file has room for at most 0\n1 of 1 scene(s) failed\n",
    );
    let inside = SCENE.replace(
        "position = [0.0, -20.0, 0.0]",
        "position = [0.0, -0.5, 0.0]",
    );
    assert_fails_with(
        d,
        &[("inside.toml", &inside)],
        "inside.toml",
        "error: inside.toml: `camera.position`: is inside the body's bounding sphere (distance \
         0.500000 ≤ radius 1.000000 km)\n1 of 1 scene(s) failed\n",
    );
    assert_fails_with(
        d,
        &[
            ("x.toml", &with_mesh("body.stl")),
            ("body.stl", "solid x\n"),
        ],
        "x.toml",
        "error: preparing x.toml: body.stl: unknown mesh format: expected .obj, .ply, .icq, or a \
         vertex/facet table .tab/.txt/.dat/.plt/.ver\n1 of 1 scene(s) failed\n",
    );
}
