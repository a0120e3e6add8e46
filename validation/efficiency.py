#!/usr/bin/env python3
"""Equal-error efficiency of render-scene against Mitsuba 3, measured in one run on one machine.

    validation/.venv/bin/python validation/efficiency.py [SCENE.toml...] [--paper-images]
        [--ref-spp 4096] [--spp 64] [--target 0.01] [--ceiling 256] [--threads N] [--out DIR]

For each scene (default: Itokawa direct at phase 0 and 60°, Lambert and principled; Itokawa and
67P with three bounces; with `--paper-images` instead three images of the paper study, Bennu
1-5-5, Itokawa 9-1-1 and 67P 9-1-9 seen along x at the study's setting, their models built by
`study cube`), both renderers render

- a reference at `--ref-spp` with a seed of its own (each renderer against its own reference:
  what is measured is noise, not the small model differences validation/ already bounds), and
- a test image: Mitsuba at `--spp`; ours at `--spp` with every pixel at that count ("plain"),
  and adaptively to `--target` with `--ceiling` as the ceiling ("adaptive").

The error of a test image is its MSE over all pixels against its renderer's reference, less the
reference's own variance (estimated as the plain test's MSE scaled by spp / ref_spp, i.e. the
reference's expected share of the measured MSE). The equal-error efficiency ratio is

    ratio = (t_mitsuba · MSE_mitsuba) / (t_ours · MSE_ours),

with t the render time without scene loading or JIT compilation (Mitsuba's first pass of each
scene compiles its kernels, so every Mitsuba test is rendered twice and the second time kept).
A ratio above 1: ours reaches a given error sooner. Prints a Markdown table.
"""
import argparse
import json
import os
import pathlib
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENES = [
    "validation/scenes/itokawa-lambert-p000-direct.toml",
    "validation/scenes/itokawa-lambert-p060-direct.toml",
    "validation/scenes/itokawa-principled-p000-direct.toml",
    "validation/scenes/itokawa-principled-p060-direct.toml",
    "validation/scenes/itokawa-lambert-p060-b3.toml",
    "validation/scenes/67p-principled-p060-b3.toml",
]


def scene_copy(src: pathlib.Path, dst: pathlib.Path, name: str, seed: int, target: float | None):
    """The scene with another name and seed, mesh paths absolute, and a target if given."""
    text = src.read_text()
    text = re.sub(r'(?m)^name = ".*"$', f'name = "{name}"', text, count=1)
    text, n = re.subn(r"(?m)^seed = \d+$", f"seed = {seed}", text, count=1)
    if n == 0:
        text = f"seed = {seed}\n" + text
    text = re.sub(
        r'mesh = "([^"]+)"', lambda m: f'mesh = "{(src.parent / m.group(1)).resolve()}"', text
    )
    text = re.sub(r"(?m)^target = .*\n", "", text)
    if target is not None:
        text, n = re.subn(r"(?m)^\[render\]$", f"[render]\ntarget = {target}", text, count=1)
        if n == 0:
            text += f"\n[render]\ntarget = {target}\n"
    dst.write_text(text)
    return dst


PAPER_SPEC = ROOT / "scenes" / "studies" / "paper.toml"
PAPER_MODELS = ["1-5-5", "9-1-1", "9-1-9"]


def paper_scenes(work: pathlib.Path) -> list[pathlib.Path]:
    """Scenes of the paper study's x-view images of PAPER_MODELS: the models built by `study
    cube`, the camera framed as the study frames it (`RenderPlan::distance_in_radii`: the unit
    bounding sphere spans `frame_fraction` of the width), the rest of its `[render]` as given."""
    import tomllib

    render = tomllib.loads(PAPER_SPEC.read_text())["render"]
    cube = work / "paper-cube"
    subprocess.run(
        [str(ROOT / "target" / "release" / "study"), "cube", str(PAPER_SPEC), "--out", str(cube),
         "--only", ",".join(PAPER_MODELS)],
        check=True, stdout=subprocess.DEVNULL,
    )
    t = np.tan(np.radians(0.5 * render["fov_deg"]))
    distance = float(np.sqrt(1.0 + 1.0 / (render["frame_fraction"] * t) ** 2))
    brdf = ", ".join(f"{k} = {json.dumps(v)}" for k, v in render["brdf"].items())
    scenes = []
    for model in PAPER_MODELS:
        path = work / f"paper-{model}-x.toml"
        path.write_text(f"""name = "paper-{model}-x"
seed = {render["seed"]}
units = "normalised"

[camera]
resolution = [{render["resolution"]}, {render["resolution"]}]
fov_deg = {render["fov_deg"]}
position = [{distance!r}, 0.0, 0.0]
look_at_com = true
up = [0.0, 0.0, 1.0]

[sun]
phase_deg = {render["phase_deg"]}
azimuth_deg = {render["azimuth_deg"]}
irradiance = 1.0

[body]
mesh = "{(cube / f"{model}.obj").resolve()}"
brdf = {{ {brdf} }}

[render]
spp = {render["spp"]}
max_bounces = {render["max_bounces"]}
bounce_sampling = "{render["bounce_sampling"]}"
""")
        scenes.append(path)
    return scenes


def read_y(path: pathlib.Path) -> np.ndarray:
    import mitsuba as mi

    arr = np.array(mi.Bitmap(str(path)), dtype=np.float64)
    return arr[:, :, 0] if arr.ndim == 3 else arr


def ours(bin_path, scene, out, spp, threads):
    subprocess.run(
        [str(bin_path), str(scene), "--out", str(out), "--spp", str(spp), "--threads", str(threads), "--quiet"],
        check=True, stdout=subprocess.DEVNULL,
    )
    stem = re.search(r'(?m)^name = "(.*)"$', scene.read_text()).group(1)
    meta = json.loads((out / f"{stem}.json").read_text())
    return read_y(out / f"{stem}.exr"), meta["render_seconds"], meta


def mitsuba(py, scene, out, spp, seed, threads, repeat=1):
    stem = re.search(r'(?m)^name = "(.*)"$', scene.read_text()).group(1)
    # One process for all repeats would keep the JIT cache; render.py renders its scenes in
    # one process, so the scene is passed `repeat` times under distinct copies.
    copies = []
    for k in range(repeat):
        c = scene.with_name(f"{stem}-r{k}.toml")
        c.write_text(re.sub(r'(?m)^name = ".*"$', f'name = "{stem}-r{k}"', scene.read_text(), count=1))
        copies.append(c)
    subprocess.run(
        [str(py), str(ROOT / "validation" / "mitsuba" / "render.py"), *map(str, copies), "--out", str(out),
         "--spp", str(spp), "--seed", str(seed), "--threads", str(threads), "--quiet"],
        check=True, stdout=subprocess.DEVNULL,
    )
    last = f"{stem}-r{repeat - 1}"
    meta = json.loads((out / f"{last}.json").read_text())
    return read_y(out / f"{last}.exr"), meta["render_seconds"], meta


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenes", nargs="*", default=SCENES)
    ap.add_argument("--paper-images", action="store_true",
                    help="the paper study's images of 1-5-5, 9-1-1 and 9-1-9 along x instead")
    ap.add_argument("--ref-spp", type=int, default=4096)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--target", type=float, default=0.01)
    ap.add_argument("--ceiling", type=int, default=256)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--out", type=pathlib.Path)
    a = ap.parse_args()
    import mitsuba as mi

    mi.set_variant("scalar_rgb")
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "renderer", "--bin", "render-scene",
                    "-p", "analysis", "--bin", "study"], cwd=ROOT, check=True)
    bin_path = ROOT / "target" / "release" / "render-scene"
    py = pathlib.Path(sys.executable)
    work = a.out or pathlib.Path(tempfile.mkdtemp(prefix="efficiency-"))
    work.mkdir(parents=True, exist_ok=True)
    scenes = paper_scenes(work) if a.paper_images else a.scenes
    load = os.getloadavg()
    rows = []
    for s in scenes:
        src = (ROOT / s) if not pathlib.Path(s).is_absolute() else pathlib.Path(s)
        base = src.stem
        d = work / base
        d.mkdir(exist_ok=True)
        ref_o, _, _ = ours(bin_path, scene_copy(src, d / "ref-ours.toml", f"{base}-ref", 9001, None), d / "o", a.ref_spp, a.threads)
        plain, t_plain, _ = ours(bin_path, scene_copy(src, d / "plain.toml", f"{base}-plain", 7, None), d / "o", a.spp, a.threads)
        adapt, t_adapt, meta = ours(bin_path, scene_copy(src, d / "adaptive.toml", f"{base}-adaptive", 7, a.target), d / "o", a.ceiling, a.threads)
        ref_m, _, _ = mitsuba(py, scene_copy(src, d / "ref-mi.toml", f"{base}-ref", 1, None), d / "m", a.ref_spp, 9001, a.threads)
        test_m, t_mi, mmeta = mitsuba(py, scene_copy(src, d / "test-mi.toml", f"{base}-test", 1, None), d / "m", a.spp, 7, a.threads, repeat=2)

        def mse(img, ref):
            return float(np.mean((img - ref) ** 2))

        # The reference's own variance: its expected share of a plain test's MSE.
        share = a.spp / a.ref_spp
        raw_o, raw_m = mse(plain, ref_o), mse(test_m, ref_m)
        var_ref_o, var_ref_m = raw_o * share / (1 + share), raw_m * share / (1 + share)
        mse_plain = raw_o - var_ref_o
        mse_adapt = max(mse(adapt, ref_o) - var_ref_o, 1e-30)
        mse_mi = raw_m - var_ref_m
        peak = float(np.percentile(ref_o[ref_o > 0], 99)) if np.any(ref_o > 0) else 1.0
        rows.append({
            "scene": base,
            "resolution": list(plain.shape[::-1]),
            "mitsuba_s": t_mi, "mitsuba_rmse": mse_mi ** 0.5 / peak,
            "plain_s": t_plain, "plain_rmse": mse_plain ** 0.5 / peak,
            "adaptive_s": t_adapt, "adaptive_rmse": mse_adapt ** 0.5 / peak,
            "adaptive_mean_spp": (meta.get("sampling") or {}).get("mean_spp"),
            "ratio_plain": (t_mi * mse_mi) / (t_plain * mse_plain),
            "ratio_adaptive": (t_mi * mse_mi) / (t_adapt * mse_adapt),
            "mitsuba_variant": mmeta.get("variant"),
        })
        r = rows[-1]
        print(f"{base}: mitsuba {t_mi:.2f} s, plain {t_plain:.2f} s, adaptive {t_adapt:.2f} s; "
              f"ratios plain {r['ratio_plain']:.2f}, adaptive {r['ratio_adaptive']:.2f}", flush=True)
    (work / "efficiency.json").write_text(json.dumps({"load_average": load, "rows": rows}, indent=1))
    print()
    print(f"{time.strftime('%Y-%m-%d')}, load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f}, "
          f"{a.threads} threads; test {a.spp} spp (Mitsuba, ours plain), ours adaptive target {a.target} "
          f"≤ {a.ceiling} spp; references {a.ref_spp} spp; RMSE relative to the reference's 99th-percentile pixel")
    print("| scene | px | Mitsuba s | RMSE | ours plain s | RMSE | ratio | ours adaptive s | mean spp | RMSE | ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['scene']} | {r['resolution'][0]}×{r['resolution'][1]} | {r['mitsuba_s']:.2f} | {r['mitsuba_rmse']:.2e} "
              f"| {r['plain_s']:.2f} | {r['plain_rmse']:.2e} | {r['ratio_plain']:.2f} "
              f"| {r['adaptive_s']:.2f} | {r['adaptive_mean_spp']:.1f} | {r['adaptive_rmse']:.2e} | {r['ratio_adaptive']:.2f} |")
    print(f"(work files in {work})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
