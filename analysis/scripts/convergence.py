#!/usr/bin/env python3
"""How many samples and bounces the study needs: every method's CEE at candidate settings
against a converged reference, on a sample of models (the paper study's setup otherwise).

    python3 analysis/scripts/convergence.py [--out out/convergence] [--only 1-5-5,9-5-5]
        [--views x,y,z] [--settings ref,ref-seed2,b1,b2,...]   # SETTINGS to run, in order
        [--reference ref]                                     # what the others are held against

Writes one study spec per setting (scenes/studies/paper.toml with `spp`, `max_bounces`,
`target` and `seed` replaced), runs `study run` on each (resumable: rerunning reuses every
render; the cube is shared), and prints per method the largest |CEE − CEE_ref| over the
sample's images, in pixels:

- against the reference (`--reference`, by default `ref`: 2048-spp ceiling, target 0.002;
  the README's table uses `plain1024`, 1024 samples in every pixel: an adaptive reference
  shares the adaptive renders' uneven variance and their stopping rule's bias, and flatters
  them) for every setting with its number of bounces;
- the reference with another seed: the noise floor, below which no setting can be judged;
- the bounce series (same sampling, 1…6 bounces) against the most bounces.

Also writes convergence.json (every CEE and the render times) beside the runs.
"""
import argparse
import json
import pathlib
import re
import sys

from study_files import largest_difference, run_setting, write_runnable

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenes" / "studies" / "paper.toml"
BOUNCES = 4

# label: (spp ceiling, max_bounces, target or None, seed[, bounce sampling, default "horizon"])
SETTINGS = {
    "ref": (2048, BOUNCES, 0.002, 1),
    "ref-seed2": (2048, BOUNCES, 0.002, 2),
    "b1": (256, 1, 0.01, 1),
    "b2": (256, 2, 0.01, 1),
    "b3": (256, 3, 0.01, 1),
    "b3-seed2": (256, 3, 0.01, 2),
    "b1-seed2": (256, 1, 0.01, 2),
    "b3-512": (512, 3, 0.005, 3),
    "b4": (256, 4, 0.01, 1),
    "b6": (256, 6, 0.01, 1),
    "s64-t0.02": (64, BOUNCES, 0.02, 1),
    "s128-t0.01": (128, BOUNCES, 0.01, 1),
    "s256-t0.005": (256, BOUNCES, 0.005, 1),
    "s512-t0.0025": (512, BOUNCES, 0.0025, 1),
    "plain16": (16, BOUNCES, None, 1),
    "plain64": (64, BOUNCES, None, 1),
    # Three bounces, the same samples in every pixel (no target).
    "p8": (8, 3, None, 1),
    "p16": (16, 3, None, 1),
    "p32": (32, 3, None, 1),
    "p64": (64, 3, None, 1),
    "p64-seed2": (64, 3, None, 2),
    "p96": (96, 3, None, 1),
    "p64-brdf": (64, 3, None, 1, "brdf"),
    # Three bounces, looser targets than the chosen 0.01.
    "b3-t0.015": (256, 3, 0.015, 1),
    "b3-t0.02": (256, 3, 0.02, 1),
    "b3-t0.02-seed2": (256, 3, 0.02, 2),
    "b3-t0.02-seed3": (256, 3, 0.02, 3),
    # First bounces from the BRDF alone (the renderer's sampling before the horizon strategy).
    "b3-brdf": (256, 3, 0.01, 1, "brdf"),
    "b3-t0.02-brdf": (256, 3, 0.02, 1, "brdf"),
    # A reference with no adaptive sampling: every pixel gets the same samples, so its own
    # noise biases IWC (whose I² weights turn pixel variance into a shift) evenly and little.
    # Adaptive references share the adaptive renders' uneven variance and flatter them.
    "plain1024": (1024, 3, None, 11),
}
BOUNCE_SERIES = ["b1", "b2", "b3", "b4", "b6"]


def spec_for(label, out):
    spp, bounces, target, seed, *rest = SETTINGS[label]
    text = PAPER.read_text()
    for key, value in [("spp", spp), ("max_bounces", bounces), ("seed", seed)]:
        text, n = re.subn(rf"^{key} = \d+.*$", f"{key} = {value}", text, count=1, flags=re.M)
        assert n == 1, key
    text = re.sub(r"^target = .*\n", "", text, flags=re.M)
    if target is not None:
        text = re.sub(r"^(max_bounces = .*)$", rf"\1\ntarget = {target}", text, count=1, flags=re.M)
    text = re.sub(r"^bounce_sampling = .*\n", "", text, flags=re.M)
    if rest:
        text = re.sub(r"^(max_bounces = .*)$", rf'\1\nbounce_sampling = "{rest[0]}"', text,
                      count=1, flags=re.M)
    return write_runnable(text, out / f"paper-{label}.toml")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "out" / "convergence"))
    ap.add_argument("--only", default="1-5-5,9-5-5")
    ap.add_argument("--views", default="x,y,z")
    ap.add_argument("--settings", default=",".join(SETTINGS))
    ap.add_argument("--study", default=str(ROOT / "target" / "release" / "study"))
    ap.add_argument("--reference", default="ref",
                    help="the setting every other one (with the same bounces) is held against")
    args = ap.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results, seconds, spent = {}, {}, {}
    for label in args.settings.split(","):
        spec = spec_for(label, out)
        print(f"== {label}: {SETTINGS[label]}", flush=True)
        results[label], sidecars = run_setting(args.study, spec, out / label, args.only,
                                               args.views)
        seconds[label] = sum(s["render_seconds"] for s in sidecars) / max(len(sidecars), 1)
        spent[label] = {
            "mean_spp": sum((s.get("sampling") or {}).get("mean_spp", s["spp"]) for s in sidecars)
            / max(len(sidecars), 1),
            "mean_spp_on_body": sum((s.get("sampling") or {}).get("mean_spp_on_body", s["spp"])
                                    for s in sidecars) / max(len(sidecars), 1),
        }
    (out / "convergence.json").write_text(
        json.dumps({"settings": SETTINGS,
                    "cee": {label: {"/".join(k): v for k, v in res.items()}
                            for label, res in results.items()}, "seconds": seconds, "spent": spent},
                   indent=1)
    )
    methods = sorted({k[2] for r in results.values() for k in r})
    if args.reference in results:
        ref = results[args.reference]
        n = len({k[:2] for k in ref})
        print(f"\nlargest |CEE - CEE(ref)| over {n} images, px ({args.reference}: {SETTINGS[args.reference]})")
        print("| setting | spp | bounces | target | sampling | spp on body | s/image | "
              + " | ".join(methods) + " |")
        print("|---" * (7 + len(methods)) + "|")
        for label, res in results.items():
            if label == args.reference or SETTINGS[label][1] != SETTINGS[args.reference][1]:
                continue
            spp, bounces, target, _, *rest = SETTINGS[label]
            sampling = rest[0] if rest else "horizon"
            cells = [f"{largest_difference(res, ref, m):.4f}" for m in methods]
            print(f"| {label} | {spp} | {bounces} | {target or '—'} | {sampling} "
                  f"| {spent[label]['mean_spp_on_body']:.1f} "
                  f"| {seconds[label]:.1f} | " + " | ".join(cells) + " |")
    series = [b for b in BOUNCE_SERIES if b in results]
    if len(series) > 1:
        last = results[series[-1]]
        print(f"\nlargest |CEE - CEE({series[-1]})|, px: convergence in bounces")
        print("| setting | bounces | " + " | ".join(methods) + " |")
        print("|---" * (2 + len(methods)) + "|")
        for label in series[:-1]:
            cells = [f"{largest_difference(results[label], last, m):.4f}" for m in methods]
            print(f"| {label} | {SETTINGS[label][1]} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
