#!/usr/bin/env python3
"""How many samples and bounces the study needs: every method's CEE at candidate settings
against a 512-spp reference, on a sample of models (the paper study's setup otherwise).

    python3 analysis/scripts/convergence.py [--out out/convergence] [--only 1-5-5,5-9-9,9-5-5]

Writes one study spec per setting (scenes/studies/paper.toml with `spp` and `max_bounces`
replaced), runs `study run` on each (resumable: rerunning reuses every render), and prints per
method and setting the largest |CEE − CEE_ref| over the sample's images, in pixels.
"""
import argparse
import csv
import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenes" / "studies" / "paper.toml"
REFERENCE = (512, 1)
CANDIDATES = [(4, 1), (8, 1), (16, 1), (32, 1), (16, 3)]


def spec_for(spp, bounces, out):
    text = PAPER.read_text()
    text = re.sub(r"^spp = \d+", f"spp = {spp}", text, count=1, flags=re.M)
    text = re.sub(r"^max_bounces = \d+", f"max_bounces = {bounces}", text, count=1, flags=re.M)
    shapes = (ROOT / "scenes" / "shapes").as_posix()
    text = re.sub(r'^shapes = ".*"', f'shapes = "{shapes}"', text, count=1, flags=re.M)
    path = out / f"paper-spp{spp}-b{bounces}.toml"
    path.write_text(text)
    return path


def cee(path):
    with open(path, newline="") as f:
        return {
            (r["model"], r["view"], r["method"]): (float(r["cee_px"]) if r["cee_px"] else None)
            for r in csv.DictReader(f)
        }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "out" / "convergence"))
    ap.add_argument("--only", default="1-5-5,9-5-5")
    ap.add_argument("--study", default=str(ROOT / "target" / "release" / "study"))
    args = ap.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    for spp, bounces in [REFERENCE] + CANDIDATES:
        spec = spec_for(spp, bounces, out)
        run_dir = out / f"spp{spp}-b{bounces}"
        # The cube is the same for every setting: share it.
        (run_dir).mkdir(exist_ok=True)
        cube = run_dir / "cube"
        if not cube.exists():
            (out / "cube").mkdir(exist_ok=True)
            cube.symlink_to(out / "cube", target_is_directory=True)
        print(f"== spp {spp}, {bounces} bounce(s)", flush=True)
        subprocess.run(
            [args.study, "run", str(spec), "--out", str(run_dir), "--only", args.only],
            check=True,
        )
        results[(spp, bounces)] = cee(run_dir / "results.csv")
        seconds = [
            float(l.split('"render_seconds":')[1].split(",")[0])
            for l in (p.read_text() for p in (run_dir / "renders").glob("*.json"))
            if '"render_seconds":' in l
        ]
        results[(spp, bounces, "s")] = sum(seconds) / max(len(seconds), 1)
    ref = results[REFERENCE]
    methods = sorted({k[2] for k in ref})
    print()
    print(f"largest |CEE - CEE(512 spp, 1 bounce)| over {len({k[:2] for k in ref})} images, px")
    print("| spp | bounces | s/image | " + " | ".join(methods) + " |")
    print("|---" * (3 + len(methods)) + "|")
    for spp, bounces in CANDIDATES + [REFERENCE]:
        res = results[(spp, bounces)]
        cells = []
        for m in methods:
            d = [
                abs(res[k] - ref[k])
                for k in ref
                if k[2] == m and ref[k] is not None and res.get(k) is not None
            ]
            refused = sum(1 for k in ref if k[2] == m and (ref[k] is None) != (res.get(k) is None))
            cells.append(f"{max(d):.4f}" + (f" ({refused} refusal changes)" if refused else ""))
        s = results[(spp, bounces, "s")]
        print(f"| {spp} | {bounces} | {s:.1f} | " + " | ".join(cells) + " |")
    # Interreflection: the same samples with and without the bounces.
    a, b = results[(16, 3)], results[(16, 1)]
    for m in methods:
        d = [abs(a[k] - b[k]) for k in b if k[2] == m and a.get(k) is not None and b[k] is not None]
        print(f"bounces: {m}: largest |CEE(16 spp, 3) - CEE(16 spp, 1)| = {max(d):.4f} px")
    return 0


if __name__ == "__main__":
    sys.exit(main())
