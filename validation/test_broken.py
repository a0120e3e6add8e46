#!/usr/bin/env python3
"""The comparison must catch a broken renderer: deliberately wrong renders have to fail it.

Takes a direct-light validation scene (default `sphere-lambert-p045`), whose unbroken render
passes, and renders it with our renderer after breaking the scene in two ways:

- `albedo x1.02`: the albedo raised by 2 % (a radiometric bug), which must miss the flux limit;
- `pointing +0.25 px`: the camera's look_at moved by a quarter of a pixel sideways (a geometric
  bug), which must miss the centre-of-brightness limit.

Each broken image is compared with the Mitsuba reference of the *unbroken* scene, using the
tolerances of the scene's kind; the test passes when `compare` exits 1 and names the expected
metric among the misses, and when the unbroken image itself passes. Run by `validation/run`
after `validate.py` (it reuses `validation/out/mitsuba` and `validation/out/ours`).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE / "mitsuba"))
from scene import load_scene  # noqa: E402


def compare(bin_: Path, test: Path, ref: Path, tol: Path, kind: str) -> tuple[int, dict | None, str]:
    p = subprocess.run(
        [str(bin_), str(test), str(ref), "--tolerances", str(tol), "--kind", kind, "--json"],
        capture_output=True,
        text=True,
    )
    out = json.loads(p.stdout) if p.returncode in (0, 1) else None
    return p.returncode, out, p.stderr


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", type=Path, default=HERE / "scenes" / "sphere-lambert-p045.toml")
    ap.add_argument("--out", type=Path, default=HERE / "out")
    ap.add_argument("--ours-bin", type=Path, default=REPO / "target/release/render-scene")
    ap.add_argument("--compare-bin", type=Path, default=REPO / "target/release/compare")
    ap.add_argument("--tolerances", type=Path, default=HERE / "tolerances.toml")
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 2)
    a = ap.parse_args()

    sc = load_scene(a.scene, a.ours_bin)
    if sc.max_bounces != 1 or sc.body.kind == "mesh":
        sys.exit("test_broken: the scene must be a direct-light analytic body")
    tol = tomllib.loads(a.tolerances.read_text())
    kind = tol.get("scenes", {}).get(sc.name, "direct")
    ref = a.out / "mitsuba" / f"{sc.name}.exr"
    ours = a.out / "ours" / f"{sc.name}.exr"
    if not ref.is_file():
        subprocess.run([sys.executable, str(HERE / "mitsuba" / "render.py"), str(a.scene), "--out",
                        str(ref.parent), "--quiet", "--threads", str(max(2, a.threads)),
                        "--ours-bin", str(a.ours_bin)], check=True)
    if not ours.is_file():
        subprocess.run([str(a.ours_bin), str(a.scene), "--out", str(ours.parent), "--quiet",
                        "--threads", str(a.threads)], check=True)

    text = a.scene.read_text()
    albedo = sc.body.brdf["albedo"]
    broken_albedo, n = re.subn(r"albedo = [0-9.eE+-]+", f"albedo = {albedo * 1.02!r}", text)
    if n != 1:
        sys.exit(f"test_broken: cannot find the albedo in {a.scene}")
    shift_km = 0.25 * float(((sc.camera.look_at - sc.camera.position) ** 2).sum() ** 0.5) / sc.camera.f_px
    new_look = sc.camera.look_at + shift_km * sc.camera.x
    look = "[" + ", ".join(f"{c!r}" for c in new_look.tolist()) + "]"
    broken_pointing, n = re.subn(r"(?m)^look_at = \[.*\]$", f"look_at = {look}", text)
    if n != 1:
        sys.exit(f"test_broken: cannot find look_at in {a.scene}")

    work = a.out / "broken"
    work.mkdir(parents=True, exist_ok=True)
    cases = [
        ("unbroken", None, None, True),
        ("albedo x1.02", broken_albedo, "flux", False),
        ("pointing +0.25 px", broken_pointing, "cob_px", False),
    ]
    passed = failed = 0
    results = []
    for label, toml_text, metric, should_pass in cases:
        if toml_text is None:
            image = ours
        else:
            slug = re.sub(r"[^a-z0-9]+", "-", label)
            scene_file = work / f"{sc.name}-{slug}.toml"
            # The broken scene keeps the scene's name, so write it to its own folder.
            scene_file.write_text(toml_text)
            dest = work / slug
            subprocess.run([str(a.ours_bin), str(scene_file), "--out", str(dest), "--quiet",
                            "--threads", str(a.threads)], check=True)
            image = dest / f"{sc.name}.exr"
        rc, out, err = compare(a.compare_bin, image, ref, a.tolerances, kind)
        if out is None:
            ok, why = False, f"compare error (exit {rc}): {err.strip()}"
        elif should_pass:
            ok, why = rc == 0, "passes" if rc == 0 else "unbroken render misses: " + ", ".join(
                c["metric"] for c in out["checks"] if not c["pass"])
        else:
            missed = [c["metric"] for c in out["checks"] if not c["pass"]]
            ok = rc == 1 and metric in missed
            why = f"compare exit {rc}, missed: {', '.join(missed) or 'nothing'} (expected {metric})"
        m = out["metrics"] if out else {}
        print(f"broken-render test: {label:20s} flux {m.get('flux_ratio', float('nan')):.5f} "
              f"CoB {m.get('cob_diff_px') or float('nan'):.4f} px -> {'ok' if ok else 'FAILED'}: {why}")
        results.append({"case": label, "ok": ok, "why": why, "metrics": m})
        passed += ok
        failed += not ok
    tmp = work / ".result.json.tmp"
    tmp.write_text(json.dumps({"passed": passed, "failed": failed, "cases": results}, indent=2) + "\n")
    os.replace(tmp, work / "result.json")
    print(f"broken-render test: {passed} passed, {failed} failed")
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
