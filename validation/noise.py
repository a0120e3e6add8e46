#!/usr/bin/env python3
"""Mitsuba's own noise at the validation sample counts: the floor under every tolerance.

Renders each validation scene twice with Mitsuba 3 (the scene's seed, and a second seed) and
compares the two renders with `compare` exactly as `validate.py` compares ours with Mitsuba's.
The differences are pure Monte Carlo noise of two renders of the same image; a comparison of
our renderer against Mitsuba carries both renderers' noise, so a tolerance must sit above
these numbers (with margin) to be meaningful. Prints a table and writes `OUT/noise.json`.

    validation/.venv/bin/python validation/noise.py [--scenes FILE...] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE / "mitsuba"))
from scene import load_scene  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", nargs="*")
    ap.add_argument("--out", type=Path, default=HERE / "out" / "noise")
    ap.add_argument("--compare-bin", type=Path, default=REPO / "target/release/compare")
    ap.add_argument("--seed", type=int, default=1_000_003, help="seed of the second render")
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 2)
    a = ap.parse_args()
    paths = [Path(s) for s in a.scenes] if a.scenes else sorted((HERE / "scenes").glob("*.toml"))
    paths = [p for p in paths if load_scene_ok(p)]
    for tag, extra in (("a", []), ("b", ["--seed", str(a.seed)])):
        subprocess.run([sys.executable, str(HERE / "mitsuba" / "render.py"), *map(str, paths), "--out",
                        str(a.out / tag), "--quiet", "--threads", str(max(2, a.threads)), *extra], check=True)
    rows = []
    print(f"{'scene':34s} {'spp':>5s} {'flux-1':>9s} {'mean%':>7s} {'p99%':>7s} {'rrmse%':>7s} {'cob px':>7s} {'IoU':>8s}")
    for p in paths:
        sc = load_scene(p)
        cp = subprocess.run([str(a.compare_bin), str(a.out / "a" / f"{sc.name}.exr"),
                             str(a.out / "b" / f"{sc.name}.exr"), "--json"], capture_output=True, text=True)
        if cp.returncode != 0:
            sys.exit(f"noise: compare failed for {sc.name}: {cp.stderr}")
        m = json.loads(cp.stdout)["metrics"]
        rows.append({"scene": sc.name, "spp": sc.spp, "resolution": [sc.camera.width, sc.camera.height],
                     "metrics": m})
        print(f"{sc.name:34s} {sc.spp:5d} {m['flux_ratio'] - 1:9.5f} {m['mean_rel_err'] * 100:7.3f} "
              f"{m['p99_rel_err'] * 100:7.2f} {m['rel_rmse'] * 100:7.3f} {m['cob_diff_px']:7.4f} {m['iou']:8.5f}")
    tmp = a.out / ".noise.json.tmp"
    tmp.write_text(json.dumps(rows, indent=2) + "\n")
    os.replace(tmp, a.out / "noise.json")
    return 0


def load_scene_ok(p: Path) -> bool:
    try:
        load_scene(p)
        return True
    except Exception as e:  # a missing shared mesh: say so and go on
        print(f"noise: skipped {p}: {e}")
        return False


if __name__ == "__main__":
    sys.exit(main())
