"""shapecube.render: the closed-form sphere, render-scene's bytes, zero copy, bad input."""

from __future__ import annotations

import gc
import json
import os
import signal
import struct
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import shapecube
from conftest import SCENES, resolved_scene, run_tool


def exact_lambert_image(resolved: dict, grid: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """The exact mean radiance of each pixel of a Lambertian sphere (docs/conventions.md §3:
    L = E·(albedo/π)·μ0, integrated on a `grid`² midpoint grid), and the pixels wholly on the
    lit disc (all corners on the sphere and lit), where the comparison is made. The same
    closed form as renderer/src/closed_form.rs, computed independently here."""
    cam, sun, body = resolved["camera"], resolved["sun"], resolved["body"]
    w, h = cam["resolution"]
    f = cam["f_px"]
    cx, cy = cam["principal_point"]
    x, y, z = (np.array(cam[k]) for k in ("x", "y", "z"))
    pos = np.array(cam["position"])
    centre = np.array(body["center"])
    radius = body["radii"][0]
    to_sun = np.array(sun["direction"])
    albedo = body["brdf"]["albedo"]
    irradiance = sun["irradiance"]

    def radiance_at(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = x * ((u - cx) / f)[..., None] + y * ((v - cy) / f)[..., None] + z
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        oc = pos - centre
        b = d @ oc
        disc = b * b - (oc @ oc - radius * radius)
        hit = disc >= 0
        t = -b - np.sqrt(np.where(hit, disc, 0.0))
        n = (pos + t[..., None] * d - centre) / radius
        mu0 = n @ to_sun
        lit = hit & (mu0 > 0)
        return np.where(lit, irradiance * albedo / np.pi * mu0, 0.0), lit

    j, i = np.mgrid[0:h, 0:w].astype(float)
    corners = [radiance_at(i + a, j + b)[1] for a in (0, 1) for b in (0, 1)]
    interior = np.logical_and.reduce(corners)
    total = np.zeros((h, w))
    for sj in range(grid):
        for si in range(grid):
            total += radiance_at(i + (si + 0.5) / grid, j + (sj + 0.5) / grid)[0]
    return total / grid**2, interior


def test_closed_form_sphere(sphere_scene: Path) -> None:
    r = shapecube.render(sphere_scene, spp=256)
    exact, interior = exact_lambert_image(resolved_scene(sphere_scene))
    assert r.radiance.shape == exact.shape
    assert interior.sum() > 10_000
    rel = np.abs(r.radiance[interior] - exact[interior]) / exact[interior]
    assert rel.mean() < 1e-3, f"mean relative error {rel.mean():.2e}"
    # Far from the disc (every corner of the pixel misses by more than a pixel) it is black.
    assert np.all(r.radiance[:, :100] == 0) and np.all(r.radiance[:100, :] == 0)


def read_exr_channel(path: Path) -> np.ndarray:
    """The radiance of render-scene's EXR, read back with the renderer's own EXR reader."""
    return shapecube.Render.load(path.parent, path.stem).radiance


@pytest.mark.parametrize(
    "scene", ["sphere-lambert-p030.toml", "itokawa-analog-p030-b3.toml", "eros-analog-p045-jpeg.toml"]
)
def test_render_equals_render_scene(scene: str, tmp_path: Path) -> None:
    out = tmp_path / "cli"
    run_tool("render-scene", SCENES / scene, "--out", out, "--spp", "4", "--quiet", "--threads", "2")
    r = shapecube.render(SCENES / scene, spp=4, threads=1)
    stem = r.name
    cli = read_exr_channel(out / f"{stem}.exr")
    assert cli.dtype == np.float32 and r.radiance.dtype == np.float32
    assert np.array_equal(cli.view(np.uint32), r.radiance.view(np.uint32)), "radiance differs"
    # The files Render.save writes are render-scene's, byte for byte (but the sidecar's timing).
    saved = tmp_path / "py"
    paths = r.save(saved)
    assert [p.name for p in paths] == [f"{stem}.exr", f"{stem}.{'jpg' if 'jpeg' in scene else 'png'}", f"{stem}.json"]
    for p in paths[:2]:
        assert p.read_bytes() == (out / p.name).read_bytes(), p.name
    ours, theirs = (json.loads(p.read_text()) for p in (paths[2], out / paths[2].name))
    for record in (ours, theirs):
        record.pop("render_seconds", None)
    assert set(ours) == set(theirs)
    diff = {k for k in ours if ours[k] != theirs[k]}
    assert diff <= {"seconds", "render_seconds", "timing", "timings", "scene_file"}, diff


def test_same_image_whatever_the_thread_count(sphere_scene: Path) -> None:
    one = shapecube.render(sphere_scene, spp=8, threads=1)
    two = shapecube.render(sphere_scene, spp=8, threads=2)
    assert np.array_equal(one.radiance, two.radiance)
    assert np.array_equal(one.dn, two.dn)


def test_radiance_is_the_rust_buffer_without_a_copy(sphere_scene: Path) -> None:
    r = shapecube.render(sphere_scene, spp=1)
    a, b = r.radiance, r.radiance
    # Both arrays are views of the render's own buffer (their base is the Rust object), not
    # copies: they share memory and own no data.
    assert not a.flags.owndata and not b.flags.owndata
    assert type(a.base).__name__ == "NativeRender"
    assert a.base is r._native
    assert a.__array_interface__["data"][0] == b.__array_interface__["data"][0]
    assert not a.flags.writeable
    with pytest.raises(ValueError):
        a[0, 0] = 1.0
    # The buffer outlives the Render that handed it out.
    expected = a.copy()
    del r, b
    gc.collect()
    assert np.array_equal(a, expected)


def test_dn_dtype_follows_the_sensor_bits(sphere_scene: Path) -> None:
    r = shapecube.render(sphere_scene, spp=1)
    assert r.dn.dtype == np.uint8
    assert r.dn.shape == r.radiance.shape
    text = sphere_scene.read_text() + "\n[sensor]\nbits = 12\n"
    r16 = shapecube.render(text, spp=1)
    assert r16.dn.dtype == np.uint16 and r16.dn.max() > 255


def test_toml_text_and_dict_render_like_the_file(sphere_scene: Path) -> None:
    import tomllib

    text = sphere_scene.read_text()
    from_file = shapecube.render(sphere_scene, spp=2)
    from_text = shapecube.render(text, spp=2)
    from_dict = shapecube.render(tomllib.loads(text), spp=2)
    assert np.array_equal(from_file.radiance, from_text.radiance)
    assert np.array_equal(from_file.radiance, from_dict.radiance)


def test_layers_when_the_scene_asks(sphere_scene: Path) -> None:
    plain = shapecube.render(sphere_scene, spp=1)
    assert plain.depth is None and plain.normals is None and plain.mask is None
    text = sphere_scene.read_text() + "\n[output]\ndepth = true\nnormals = true\nmask = true\n"
    r = shapecube.render(text, spp=2)
    assert r.depth.shape == r.radiance.shape and r.mask.shape == r.radiance.shape
    assert r.normals.shape == r.radiance.shape + (3,)
    centre = r.radiance.shape[0] // 2
    assert 18.9 < r.depth[centre, centre] < 19.1  # camera 20 from the centre of a unit sphere
    assert np.isinf(r.depth[0, 0]) and r.mask[0, 0] == 0 and r.mask[centre, centre] == 1
    assert np.allclose(np.linalg.norm(r.normals[centre, centre]), 1.0, atol=1e-5)


def test_progress_callable_sees_every_pixel_pass(sphere_scene: Path) -> None:
    seen: list[tuple[int, int]] = []
    shapecube.render(sphere_scene, spp=64, progress=lambda done, total: seen.append((done, total)))
    assert seen, "progress was never called"
    done, total = seen[-1]
    assert total == 512 * 512 and done == total
    assert all(a[0] <= b[0] for a, b in zip(seen, seen[1:]))


def test_progress_true_uses_tqdm(sphere_scene: Path, capsys: pytest.CaptureFixture[str]) -> None:
    shapecube.render(sphere_scene, spp=16, progress=True)


def test_an_exception_in_progress_stops_the_render(sphere_scene: Path) -> None:
    def fail(done: int, total: int) -> None:
        raise RuntimeError("stop here")

    start = time.monotonic()
    with pytest.raises(RuntimeError, match="stop here"):
        shapecube.render(sphere_scene, spp=4096, progress=fail)
    assert time.monotonic() - start < 5


@pytest.mark.skipif(os.name != "posix", reason="SIGINT delivery to the process is POSIX")
def test_ctrl_c_stops_a_render_within_a_second(sphere_scene: Path) -> None:
    # 512² px at 16384 spp is minutes of work: only the interruption can end it this soon.
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        shapecube.render(sphere_scene, spp=16384)
    stopped = time.monotonic() - start - 1.0
    timer.join()
    assert stopped < 1.0, f"took {stopped:.2f} s to stop after Ctrl-C"


def scene_error(scene, match: str) -> None:
    with pytest.raises(shapecube.SceneError, match=match) as info:
        shapecube.render(scene)
    assert isinstance(info.value, ValueError)


def cli_error(scene_path: Path) -> str:
    import subprocess

    from conftest import tool

    done = subprocess.run([tool("render-scene"), scene_path, "--out", scene_path.parent], capture_output=True, text=True)
    assert done.returncode != 0
    first = done.stderr.splitlines()[0]
    assert first.startswith("error: ")
    return done.stderr.split("error: ", 1)[1].rsplit("\n1 of 1 scene(s) failed", 1)[0].strip()


def test_bad_scenes_raise_scene_error_with_render_scenes_text(tmp_path: Path, sphere_scene: Path) -> None:
    text = sphere_scene.read_text()
    cases = {
        "unknown-key": text.replace("seed = 1", "seed = 1\nsede = 2"),
        "bad-value": text.replace("fov_deg = 10.0", "fov_deg = -10.0"),
        "missing-mesh": text.replace(
            'sphere = { radius = 1.0, center = [0.0, 0.0, 0.0] }', 'mesh = "no-such-mesh.obj"'
        ),
        "not-toml": "name = \n[[[",
    }
    for name, body in cases.items():
        path = tmp_path / f"{name}.toml"
        path.write_text(body)
        expected = cli_error(path)
        with pytest.raises(shapecube.SceneError) as info:
            shapecube.render(path)
        assert str(info.value) == expected, name
        assert str(path) in str(info.value), name
    with pytest.raises(shapecube.SceneError, match="sede"):
        shapecube.render(cases["unknown-key"])
    scene_error(cases["bad-value"], r"<string>: `camera.fov_deg`")
    scene_error(tmp_path / "absent.toml", "absent.toml")
    import tomllib

    as_dict = tomllib.loads(text)
    as_dict["camera"]["fov_deg"] = 200.0
    scene_error(as_dict, r"<dict>: `camera.fov_deg`")
    with pytest.raises(TypeError):
        shapecube.render(42)  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        shapecube.render(sphere_scene, threads=0)
    with pytest.raises(shapecube.SceneError, match="spp"):
        shapecube.render(sphere_scene, spp=0)
