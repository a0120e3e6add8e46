#!/usr/bin/env python3
"""Scaling benchmark: how load, setup and render time and peak memory grow with a model's faces.

Generates bumpy tri-axial icospheres of 20·4^n faces (binary PLY, `cargo run --example
bumpy_body`), renders each at 1024², 16 spp, 3 bounces, principled BRDF, with
`bounce_sampling = "horizon"` and `"brdf"`, and prints one Markdown table row per render: the
stages' seconds from the sidecar's `timings`, the process's CPU seconds and its peak resident
memory (`getrusage` of the child, as `/usr/bin/time -v` reports it).

Wall-clock seconds are only comparable on an idle machine; CPU seconds and the ratio of the two
samplings' CPU seconds are the figures to compare on a shared one.

    renderer/scripts/scaling.py [--levels 6,7,9,10] [--work DIR] [--threads N]

Run from the repository root; builds `render-scene` and the generator in release mode first.
A level whose render the renderer refuses (its footprint over the available memory) is
reported as refused.
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

SCENE = """name = "{name}"
seed = 1
units = "km"

[camera]
resolution = [1024, 1024]
fov_deg = 12.0
position = [0.0, -10.0, 0.0]
look_at_com = true
up = [0.0, 0.0, 1.0]

[sun]
phase_deg = 40.0
azimuth_deg = 200.0
irradiance = 1.0

[body]
mesh = "{mesh}"
brdf = {{ model = "principled", base_color = 0.25, roughness = 0.6 }}

[render]
spp = 16
max_bounces = 3
bounce_sampling = "{sampling}"
"""


def run(cmd):
    """Runs `cmd`; returns (exit code, wall s, CPU s, peak RSS bytes, stdout+stderr)."""
    start = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.monotonic() - start
    cpu = usage.ru_utime + usage.ru_stime
    return os.waitstatus_to_exitcode(status), wall, cpu, usage.ru_maxrss * 1024, out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--levels", default="6,7,9,10",
                        help="subdivision levels n (20·4^n faces), comma-separated")
    parser.add_argument("--work", default="target/scaling", help="directory for models and renders")
    parser.add_argument("--threads", type=int, help="render-scene --threads")
    args = parser.parse_args()
    levels = [int(x) for x in args.levels.split(",") if x]
    work = (ROOT / args.work).resolve()
    work.mkdir(parents=True, exist_ok=True)

    subprocess.run(["cargo", "build", "--release", "-p", "renderer", "--bin", "render-scene",
                    "--example", "bumpy_body"], cwd=ROOT, check=True)
    render_scene = ROOT / "target/release/render-scene"
    generator = ROOT / "target/release/examples/bumpy_body"

    print("| faces | sampling | load s | mass props s | BVH s | horizon setup s | horizon probes"
          " (entries) | render s | wall s | CPU s | peak RSS GB |")
    print("| ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for n in levels:
        mesh = work / f"bumpy{n}.ply"
        if not mesh.exists():
            code, _, _, _, out = run([str(generator), str(n), str(mesh)])
            if code != 0:
                print(f"| {20 * 4**n} | — | generation failed: {out.strip()} |", flush=True)
                continue
        cpu_by_sampling = {}
        for sampling in ["horizon", "brdf"]:
            name = f"bumpy{n}-{sampling}"
            scene = work / f"{name}.toml"
            scene.write_text(SCENE.format(name=name, mesh=mesh, sampling=sampling))
            cmd = [str(render_scene), "--quiet", "--out", str(work / "out"), str(scene)]
            if args.threads:
                cmd += ["--threads", str(args.threads)]
            code, wall, cpu, rss, out = run(cmd)
            if code != 0:
                reason = out.strip().splitlines()[-1] if out.strip() else f"exit {code}"
                print(f"| {20 * 4**n} | {sampling} | refused or failed: {reason} |", flush=True)
                continue
            sidecar = json.loads((work / "out" / f"{name}.json").read_text())
            t = sidecar.get("timings", {})
            cpu_by_sampling[sampling] = cpu

            def s(key):
                v = t.get(key)
                return "—" if v is None else f"{v:.2f}"

            probes = "—"
            if t.get("horizon_probe_cpu_s") is not None:
                probes = f"{t['horizon_probe_cpu_s']:.1f} ({t['horizon_entries_probed']})"
            print(f"| {sidecar['model']['triangles']} | {sampling} | {s('load_s')} |"
                  f" {s('mass_properties_s')} | {s('bvh_s')} | {s('horizon_setup_s')} | {probes} |"
                  f" {s('render_s')} | {wall:.1f} | {cpu:.1f} | {rss / 1e9:.2f} |", flush=True)
        if len(cpu_by_sampling) == 2:
            ratio = cpu_by_sampling["horizon"] / cpu_by_sampling["brdf"]
            print(f"|  | horizon / brdf CPU | {ratio:.2f} × |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
