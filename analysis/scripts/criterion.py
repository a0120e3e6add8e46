#!/usr/bin/env python3
"""Whether a sampling of the paper study is good enough for the study's conclusions: every
method's CEE at candidate settings against a plain path-traced reference of the same images.

    python3 analysis/scripts/criterion.py [--out out/criterion] [--only CELLS] [--views x,y,z]
        [--settings default,reference-64,...]   # candidates, in order (SETTINGS below)
        [--reference plain1024] [--spread-seed plain1024-seed2] [--exposure auto|sun_facing]

Writes one study spec per setting (scenes/studies/paper.toml with its `[render]` sampling
keys replaced), runs `study run` on each over the sample (resumable: a rerun reuses every
render; the cube is shared), and prints the criterion's table:

- per method, the largest |CEE − CEE_ref| over the sample's images (px);
- per method, the largest |mean CEE − mean CEE_ref| over the sample, per view and over the
  views (the error cubes' means);
- the seed-to-seed spread of every method at the reference setting (the largest |ΔCEE|
  between the reference and the same setting with another seed, `--spread-seed`), which EF's
  and cls-bin's figures are held against;
- final-cube cells: per model, the best paper method and the best of all methods by mean CEE
  over the views, against the reference's, counted where the reference's winner leads its
  runner-up by more than twice the spread of the two methods.

The bounds (the study's own criterion, README "Samples"): CoB and IWC within 0.05 px on
every image, grey-level CLS within 0.1 px, EF and cls-bin within their own seed-to-seed spread
at the reference setting, error-cube means within 0.05 px, every final-cube cell the same
wherever its winner's margin exceeds twice that spread. The verdict column says which hold.

The default sample is 45 images: 15 cells over all three layers (base models and morphs) ×
3 views. Also writes criterion.json (every CEE, render seconds and samples) beside the runs.
"""
import argparse
import json
import pathlib
import re
import sys

from study_files import largest_difference, run_setting, write_runnable

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenes" / "studies" / "paper.toml"

# Five cells per layer: base models and morphs, spread over each layer's square.
SAMPLE = ",".join([
    "1-5-5", "1-9-1", "1-1-9", "1-3-3", "1-7-9",  # Bennu, Pallas, Flora, two morphs
    "5-5-5", "5-1-1", "5-9-9", "5-3-7", "5-7-3",  # Astraea, Ida, Gaspra, two morphs
    "9-5-5", "9-9-1", "9-1-9", "9-7-7", "9-3-1",  # Eros, Toutatis, 67P, two morphs
])

# label: the `[render]` keys it sets (every other sampling key takes the renderer's default).
SETTINGS = {
    # The reference: plain path tracing, the same samples in every pixel, two seeds.
    "plain1024": {"spp": 1024, "seed": 11},
    "plain1024-seed2": {"spp": 1024, "seed": 12},
    # A lighter reference for exploring (not the criterion's).
    "plain256": {"spp": 256, "seed": 11},
    "plain256-seed2": {"spp": 256, "seed": 12},
    # The paper study's former setting, now the named reference sampling.
    "reference-64": {"spp": 64},
    "reference-64-seed2": {"spp": 64, "seed": 2},
    # Few samples, every path, interreflection filtered or not.
    "s4": {"spp": 4},
    "s4-f4": {"spp": 4, "indirect_filter_px": 4},
    "s6-f4": {"spp": 6, "indirect_filter_px": 4},
    "s8-f4": {"spp": 8, "indirect_filter_px": 4},
    "s3-f4": {"spp": 3, "indirect_filter_px": 4},
    # Direct light from every sample, interreflection from a share of them, filtered or not.
    "s16-q1_16": {"spp": 16, "indirect_fraction": 0.0625},
    "s16-q1_16-f4": {"spp": 16, "indirect_fraction": 0.0625, "indirect_filter_px": 4},
    "s8-q1_8-f4": {"spp": 8, "indirect_fraction": 0.125, "indirect_filter_px": 4},
    "s4-q1_4-f4": {"spp": 4, "indirect_fraction": 0.25, "indirect_filter_px": 4},
    "s4-q1_4-f6": {"spp": 4, "indirect_fraction": 0.25, "indirect_filter_px": 6},
    "s4-q1_8-f6": {"spp": 4, "indirect_fraction": 0.125, "indirect_filter_px": 6},
    "s2-q1_2-f4": {"spp": 2, "indirect_fraction": 0.5, "indirect_filter_px": 4},
    "s2-q1_4-f6": {"spp": 2, "indirect_fraction": 0.25, "indirect_filter_px": 6},
    "s4-f4-seed2": {"spp": 4, "indirect_filter_px": 4, "seed": 2},
}
SAMPLING_KEYS = ["spp", "indirect_fraction", "indirect_filter_px", "target",
                 "centroid_target_px", "seed"]
PAPER_METHODS = ["cob", "iwc", "cls-bin", "ef"]
# Methods held to a fixed bound (px); the others to their seed-to-seed spread.
FIXED_BOUNDS = {"cob": 0.05, "iwc": 0.05, "cls": 0.1}
MEAN_BOUND = 0.05


def spec_for(label, out, exposure):
    """The paper spec with `label`'s sampling keys (the others removed) and `exposure`."""
    text = PAPER.read_text()
    # Only the `[render]` table's keys: `[cube]` has a seed of its own.
    start = text.index("\n[render]\n")
    end = text.index("\n[", start + 1)
    render = text[start:end]
    for key in SAMPLING_KEYS + ["exposure"]:
        render = re.sub(rf"^{key} = .*\n", "", render, flags=re.M)
    keys = {"seed": 1, **SETTINGS[label], "exposure": exposure}
    lines = "".join(f"{k} = {json.dumps(v)}\n" for k, v in keys.items())
    render, n = re.subn(r"^(max_bounces = .*\n)", rf"\1{lines}", render, count=1, flags=re.M)
    assert n == 1, "the paper spec's [render] has a max_bounces line"
    return write_runnable(text[:start] + render + text[end:], out / f"paper-{label}-{exposure}.toml")


def means(res, method):
    """Mean CEE of `method` per view and over all images."""
    out = {}
    for view in sorted({k[1] for k in res}) + ["all"]:
        vals = [v for k, v in res.items() if k[2] == method and v is not None
                and (view == "all" or k[1] == view)]
        out[view] = sum(vals) / len(vals) if vals else float("nan")
    return out


def final_cells(res, methods):
    """Per model: (best method, {method: mean CEE over the views})."""
    cells = {}
    for model in sorted({k[0] for k in res}):
        per = {}
        for m in methods:
            vals = [v for k, v in res.items() if k[0] == model and k[2] == m and v is not None]
            if vals:
                per[m] = sum(vals) / len(vals)
        if per:
            cells[model] = (min(per, key=per.get), per)
    return cells


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "out" / "criterion"))
    ap.add_argument("--only", default=SAMPLE)
    ap.add_argument("--views", default="x,y,z")
    ap.add_argument("--settings", default="reference-64,s4-q1_4-f4")
    ap.add_argument("--reference", default="plain1024")
    ap.add_argument("--spread-seed", default="plain1024-seed2",
                    help="the reference's setting with another seed (its seed-to-seed spread); "
                         "'none': not measured, EF and cls-bin then held to 0")
    ap.add_argument("--exposure", default="auto", choices=["auto", "sun_facing"],
                    help="every run's exposure (the same for the reference and the candidates)")
    ap.add_argument("--study", default=str(ROOT / "target" / "release" / "study"))
    args = ap.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    spread_label = None if args.spread_seed == "none" else args.spread_seed
    labels = [args.reference] + ([spread_label] if spread_label else []) + [
        s for s in args.settings.split(",") if s not in (args.reference, spread_label)]
    unknown = [s for s in labels if s not in SETTINGS]
    if unknown:
        ap.error(f"unknown settings {unknown}: choose from {sorted(SETTINGS)}")
    results, seconds, spent = {}, {}, {}
    for label in labels:
        spec = spec_for(label, out, args.exposure)
        run_dir = out / (label if args.exposure == "auto" else f"{label}-{args.exposure}")
        print(f"== {label}: {SETTINGS[label]}", flush=True)
        results[label], sidecars = run_setting(args.study, spec, run_dir, args.only, args.views,
                                               quiet=True)
        n = max(len(sidecars), 1)
        seconds[label] = sum(s["render_seconds"] for s in sidecars) / n
        spent[label] = sum((s.get("sampling") or {}).get("mean_spp_on_body", s["spp"])
                           for s in sidecars) / n
    (out / "criterion.json").write_text(json.dumps({
        "settings": {k: SETTINGS[k] for k in labels},
        "cee": {label: {"/".join(k): v for k, v in res.items()} for label, res in results.items()},
        "seconds_per_image": seconds, "spp_on_body": spent,
    }, indent=1))

    ref = results[args.reference]
    methods = sorted({k[2] for k in ref})
    spread = {m: largest_difference(results[spread_label], ref, m) if spread_label else 0.0
              for m in methods}
    bound = {m: FIXED_BOUNDS.get(m, spread[m]) for m in methods}
    images = len({k[:2] for k in ref})
    print(f"\n{images} images; reference {args.reference} {SETTINGS[args.reference]}; "
          f"seed-to-seed spread at the reference ({args.spread_seed}), px: "
          + ", ".join(f"{m} {spread[m]:.4f}" for m in methods))
    print("bounds, px: " + ", ".join(f"{m} {bound[m]:.4f}" for m in methods)
          + f"; error-cube means {MEAN_BOUND}")
    print("\nlargest |CEE − CEE_ref| over the images, px; largest |mean − mean_ref| over views "
          "and methods; final-cube cells that differ where the margin exceeds twice the spread")
    print("| setting | spp on body | s/image | " + " | ".join(methods)
          + " | cube means | final cube (paper) | final cube (all) | verdict |")
    print("|---" * (6 + len(methods)) + "|")
    ref_means = {m: means(ref, m) for m in methods}
    for label in labels[1:]:
        res = results[label]
        diffs = {m: largest_difference(res, ref, m) for m in methods}
        mean_diff = max(abs(means(res, m)[v] - ref_means[m][v])
                        for m in methods for v in ref_means[m])
        finals = []
        for pool in (PAPER_METHODS, methods):
            pool = [m for m in pool if m in methods]
            ref_cells, cells = final_cells(ref, pool), final_cells(res, pool)
            decided, changed = 0, 0
            for model, (best, per) in ref_cells.items():
                others = sorted(v for m, v in per.items() if m != best)
                if not others:
                    continue
                runner = min((m for m in per if m != best), key=per.get)
                if others[0] - per[best] > 2 * max(spread[best], spread[runner]):
                    decided += 1
                    changed += cells.get(model, (None,))[0] != best
            finals.append((decided, changed))
        ok = (all(diffs[m] <= bound[m] for m in methods) and mean_diff <= MEAN_BOUND
              and all(c == 0 for _, c in finals))
        verdict = "holds" if ok else "fails: " + ", ".join(
            [m for m in methods if diffs[m] > bound[m]]
            + (["means"] if mean_diff > MEAN_BOUND else [])
            + [f"final cube ({p})" for p, (_, c) in zip(("paper", "all"), finals) if c])
        if label == spread_label:
            verdict = "(the reference, another seed)"
        print(f"| {label} | {spent[label]:.1f} | {seconds[label]:.2f} | "
              + " | ".join(f"{diffs[m]:.4f}" for m in methods)
              + f" | {mean_diff:.4f} | "
              + " | ".join(f"{c} of {d} differ" for d, c in finals)
              + f" | {verdict} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
