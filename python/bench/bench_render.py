"""Benchmark: shapecube.render (+ Render.save) from Python against render-scene on one scene.

    python python/bench/bench_render.py [SCENE] [--runs N] [--threads T] [--spp S] [--render-scene PATH]

Runs the two interleaved (render-scene, then the package, N times), each writing the same three
files into a temporary directory, and prints the median of each and the ratio package /
render-scene, in wall-clock and in CPU time (the CPU time of the render-scene child process,
the Python process's own CPU time for the package). The machine's load moves both alike, so
the ratio of interleaved medians is the figure to quote, not either time alone.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import shapecube

ROOT = Path(__file__).resolve().parents[2]


def children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", nargs="?", default=str(ROOT / "scenes" / "sphere-lambert-p030.toml"))
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--spp", type=int)
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    parser.add_argument("--render-scene", default=str(target / "release" / "render-scene"))
    args = parser.parse_args()

    extra = ["--spp", str(args.spp)] if args.spp else []
    cli_wall, cli_cpu, py_wall, py_cpu = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        shapecube.render(args.scene, spp=1, threads=args.threads)  # warm the page cache and the module
        for _ in range(args.runs):
            cpu0, t0 = children_cpu(), time.perf_counter()
            subprocess.run(
                [args.render_scene, args.scene, "--out", f"{tmp}/cli", "--quiet", "--threads", str(args.threads), *extra],
                check=True, stdout=subprocess.DEVNULL,
            )
            cli_wall.append(time.perf_counter() - t0)
            cli_cpu.append(children_cpu() - cpu0)

            cpu0, t0 = time.process_time(), time.perf_counter()
            shapecube.render(args.scene, spp=args.spp, threads=args.threads).save(f"{tmp}/py")
            py_wall.append(time.perf_counter() - t0)
            py_cpu.append(time.process_time() - cpu0)

    def line(what: str, cli: list[float], py: list[float]) -> None:
        c, p = statistics.median(cli), statistics.median(py)
        pairs = sorted(b / a for a, b in zip(cli, py))
        print(f"{what:5} render-scene {c:7.3f} s   shapecube.render {p:7.3f} s   ratio of medians {p / c:.3f}"
              f"   per-pair ratios {pairs[0]:.3f} .. {pairs[-1]:.3f}")

    print(f"{Path(args.scene).name}, {args.runs} interleaved runs, {args.threads} thread(s)")
    line("wall", cli_wall, py_wall)
    line("cpu", cli_cpu, py_cpu)


if __name__ == "__main__":
    main()
