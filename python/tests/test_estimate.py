"""shapecube.estimate and methods: analyze's numbers on the same pixels, and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shapecube
from conftest import SCENES, run_tool


def analyze_methods() -> list[tuple[str, str]]:
    lines = run_tool("analyze", "--list-methods").splitlines()
    return [(line.split()[0], line.split()[1]) for line in lines if line.strip()]


def test_methods_are_analyzes() -> None:
    ours = shapecube.methods()
    assert [(m.name, m.form) for m in ours] == analyze_methods()
    assert {"cob", "iwc", "cls", "cls-bin", "ef"} <= {m.name for m in ours}
    assert all(m.form in ("paper", "variant") and m.description for m in ours)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory: pytest.TempPathFactory) -> tuple[shapecube.Render, Path]:
    out = tmp_path_factory.mktemp("est")
    r = shapecube.render(SCENES / "itokawa-analog-p030-b3.toml", spp=4)
    r.save(out)
    return r, out


def test_estimates_equal_analyze_json(rendered: tuple[shapecube.Render, Path]) -> None:
    r, out = rendered
    names = [m.name for m in shapecube.methods()]
    for image in (out / f"{r.name}.png", out / f"{r.name}.exr"):
        cli = json.loads(run_tool("analyze", image, "--json", "--methods", ",".join(names)))
        pixels = r.dn if image.suffix == ".png" else r.radiance
        for record in cli:
            method = record["method"]
            if record["error"] is not None:
                with pytest.raises(shapecube.Refusal) as info:
                    shapecube.estimate(pixels, method, sidecar=r.sidecar)
                assert info.value.code == record["error_code"]
                assert info.value.message == record["error"]
                continue
            e = shapecube.estimate(pixels, method, sidecar=r.sidecar)
            assert e.method == method
            assert (e.u, e.v, e.radius, e.range, e.cee, e.background) == (
                record["u"], record["v"], record["radius_px"], record["range"],
                record["cee_px"], record["background"],
            ), (image.name, method)


def test_sidecar_file_and_overrides(rendered: tuple[shapecube.Render, Path]) -> None:
    r, out = rendered
    by_file = shapecube.estimate(r.dn, "cls", sidecar=out / f"{r.name}.json")
    by_dict = shapecube.estimate(r.dn, "cls", sidecar=r.sidecar)
    assert by_file == by_dict or (by_file.u, by_file.v) == (by_dict.u, by_dict.v)
    cli = json.loads(run_tool("analyze", out / f"{r.name}.png", "--json", "--methods", "cls",
                              "--phase-deg", "40", "--azimuth-deg", "10", "--f-px", "3000",
                              "--body-radius", "0.5"))[0]
    e = shapecube.estimate(r.dn, "cls", sidecar=r.sidecar, phase_deg=40, azimuth_deg=10,
                           f_px=3000, body_radius=0.5)
    assert (e.u, e.v, e.radius, e.range) == (cli["u"], cli["v"], cli["radius_px"], cli["range"])


def test_dtypes_give_the_same_answer(rendered: tuple[shapecube.Render, Path]) -> None:
    r, _ = rendered
    reference = shapecube.estimate(r.dn, "cob")
    for dtype in (np.uint16, np.float32, np.float64):
        e = shapecube.estimate(r.dn.astype(dtype), "cob")
        assert (e.u, e.v) == (reference.u, reference.v), dtype
    # A view with strides (a crop) is read as its own pixels.
    crop = np.asarray(r.dn)[10:-10, 10:-10]
    e = shapecube.estimate(crop, "cob")
    assert abs(e.u - (reference.u - 10)) < 1e-9 and abs(e.v - (reference.v - 10)) < 1e-9
    assert reference.range is None and reference.radius is None


def test_no_lighting_refusal() -> None:
    image = np.zeros((64, 64), np.float32)
    image[20:40, 20:40] = 1.0
    with pytest.raises(shapecube.Refusal) as info:
        shapecube.estimate(image, "cls")
    assert info.value.code == "no_lighting"


@pytest.mark.parametrize(
    "image, error, match",
    [
        (np.zeros((8, 8), np.int32), TypeError, "dtype"),
        (np.zeros((8, 8), np.complex64), TypeError, "dtype"),
        (np.zeros((8, 8, 3), np.uint8), TypeError, "2-D"),
        (np.zeros(8, np.float32), TypeError, "2-D"),
        ([[1.0, 2.0]], TypeError, "numpy array"),
    ],
)
def test_wrong_dtype_or_shape_is_a_type_error(image, error, match) -> None:
    with pytest.raises(error, match=match):
        shapecube.estimate(image, "cob")


@pytest.mark.parametrize("method", [m.name for m in shapecube.methods()])
def test_nan_empty_and_blank_images_are_refusals(method: str) -> None:
    nan = np.ones((32, 32), np.float32)
    nan[5, 5] = np.nan
    for image, codes in (
        (nan, {"invalid_image"}),
        (np.zeros((0, 0), np.float32), {"invalid_image"}),
        (np.zeros((32, 32), np.float32), {"blank"}),
    ):
        with pytest.raises(shapecube.Refusal) as info:
            shapecube.estimate(image, method, phase_deg=30, azimuth_deg=0)
        assert info.value.code in codes, (method, info.value.code)


def test_unknown_method_and_bad_sidecar() -> None:
    image = np.zeros((8, 8), np.uint8)
    with pytest.raises(ValueError, match="unknown method"):
        shapecube.estimate(image, "nope")
    with pytest.raises(ValueError, match="bad sidecar"):
        shapecube.estimate(image, "cob", sidecar={"resolution": "wide"})
    with pytest.raises(OSError, match="absent.json"):
        shapecube.estimate(image, "cob", sidecar="absent.json")
    with pytest.raises(ValueError, match="together"):
        shapecube.estimate(image, "cob", phase_deg=10)
