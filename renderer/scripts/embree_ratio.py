#!/usr/bin/env python3
"""Rays per second of this renderer's BVH against Embree's, on the same rays and triangles.

`cargo run --release -p renderer --example trace_rays` writes a mesh's triangles and three
ray sets seen from the paper study's camera (camera rays, cosine bounce rays from their hits,
shadow rays toward a Sun 30° off), and times its own single-ray and 8-ray-packet traversal of
each on one thread. This script traces the same rays with Embree (the `embreex` bindings: one
`rtcIntersect1` / `rtcOccluded1` per ray in a compiled loop, also one thread), checks that
both find the same hits, and prints a Markdown row per set: rays, both rates and the ratio
ours / Embree (above 1: ours is faster).

    python3 renderer/scripts/embree_ratio.py MESH [MESH ...] [--resolution 1024] [--reps 5]

Embree is a benchmark's reference, not a dependency of the project: the script makes its own
virtual environment (`target/embree-venv`, `pip install embreex numpy`) on first use. Timings
are medians of `--reps` runs; on a shared machine the ratio, taken in the same minutes, is the
figure to quote.
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
VENV = ROOT / "target" / "embree-venv"


def in_venv():
    """Re-runs this script inside the benchmark's virtual environment, creating it first."""
    python = VENV / "bin" / "python"
    if Path(sys.prefix).resolve() == VENV.resolve():
        return
    if not python.exists():
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
        subprocess.run([str(python), "-m", "pip", "install", "-q", "numpy", "embreex"],
                       check=True)
    os.execv(str(python), [str(python), __file__, *sys.argv[1:]])


def median_seconds(reps, run):
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        run()
        times.append(time.perf_counter() - t)
    return sorted(times)[len(times) // 2]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("meshes", nargs="+")
    ap.add_argument("--resolution", type=int, default=1024)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--work", default=str(ROOT / "target" / "embree-rays"))
    args = ap.parse_args()
    in_venv()
    import numpy as np
    from embreex import rtcore_scene, mesh_construction

    subprocess.run(["cargo", "build", "--release", "-q", "-p", "renderer", "--example",
                    "trace_rays"], cwd=ROOT, check=True)
    exe = ROOT / "target" / "release" / "examples" / "trace_rays"
    print("| mesh | faces | rays | hits | ours, single ray (Mrays/s) | ours, packets "
          "(Mrays/s) | Embree (Mrays/s) | ours / Embree (single, packets) | agree |")
    print("|---" * 9 + "|")
    for mesh in args.meshes:
        work = Path(args.work) / Path(mesh).stem
        subprocess.run([str(exe), mesh, str(work), str(args.resolution), str(args.reps)],
                       check=True, stdout=subprocess.DEVNULL)
        ours = json.loads((work / "ours.json").read_text())
        tris = np.fromfile(work / "triangles.f32", dtype="<f4").reshape(-1, 3, 3)
        scene = rtcore_scene.EmbreeScene()
        mesh_construction.TriangleMesh(scene, tris)
        for name, query in [("primary", "INTERSECT"), ("bounce", "INTERSECT"),
                            ("shadow", "OCCLUDED")]:
            rays = np.fromfile(work / f"{name}.rays", dtype="<f4").reshape(-1, 8)
            origins = np.ascontiguousarray(rays[:, 0:3])
            dirs = np.ascontiguousarray(rays[:, 3:6])
            tmin = rays[0, 6]
            # embreex takes one t_near for the whole set: the sets are built with one t_min.
            assert np.all(rays[:, 6] == tmin), "one t_min per set"
            # embreex starts every ray at t = 0; move the origins by t_min instead.
            origins = np.ascontiguousarray(origins + dirs * tmin)
            expected = np.fromfile(work / f"{name}.ours.f32", dtype="<f4")
            if query == "INTERSECT":
                def run():
                    return scene.run(origins, dirs, output=1)
                got = run()
                t = np.where(got["geomID"] >= 0, got["tfar"] + tmin, np.inf)
                hit_agree = np.mean(np.isinf(t) == np.isinf(expected))
                both = np.isfinite(t) & np.isfinite(expected)
                t_agree = np.mean(np.abs(t[both] - expected[both])
                                  <= 1e-4 * np.maximum(1.0, expected[both]))
                agree = f"hit/miss {hit_agree:.5f}, t {t_agree:.5f}"
                hits = int(np.isfinite(t).sum())
            else:
                def run():
                    return scene.run(origins, dirs, query="OCCLUDED")
                got = np.asarray(run())
                blocked = got >= 0  # embreex: the geometry id when occluded, -1 when not
                agree = f"occluded {np.mean(blocked == (expected > 0.5)):.5f}"
                hits = int(blocked.sum())
            embree_s = median_seconds(args.reps, run)
            n = len(rays)
            single = n / ours[name]["single_ray_s"] / 1e6
            packets = n / ours[name]["packet_s"] / 1e6
            embree = n / embree_s / 1e6
            print(f"| {Path(mesh).name} {name} | {ours['faces']} | {n} | {hits} | "
                  f"{single:.2f} | {packets:.2f} | {embree:.2f} | "
                  f"{single / embree:.2f}, {packets / embree:.2f} | {agree} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
