"""One study run as the tasks of a dask.distributed cluster, one shard per task, the way a
cluster user runs `study run --shard K/N` as a SLURM array, then merged by `study report`.

    python python/examples/dask_shards.py SPEC OUT [--shards N] [--quick] [--only L-R-C,...]
        [--scheduler ADDRESS]

Without --scheduler it starts a LocalCluster of two single-threaded workers. The shards write
into the one output directory (each its own `shards/K-of-N.json`), so OUT must be on a file
system every worker sees; the merged tables equal one run's byte for byte.
"""

from __future__ import annotations

import argparse
import os
from typing import Any, Optional

import shapecube


def run_shard(spec: str, out: str, index: int, count: int, options: dict[str, Any]) -> str:
    """One task: shard `index` of `count` (`study run --shard index/count`), single-threaded
    unless options say otherwise; returns the shard file's name."""
    shapecube.study.run(spec, out, shard=(index, count), **options)
    return f"{index}-of-{count}.json"


def run_on_cluster(
    client: Any,
    spec: str | os.PathLike[str],
    out: str | os.PathLike[str],
    shards: int,
    quick: bool = False,
    only: Optional[str] = None,
    views: Optional[str] = None,
    threads: int = 1,
) -> shapecube.study.Study:
    """Runs the study `spec` into `out` as `shards` tasks of the dask client `client`, waits for
    all of them (a failed shard raises its error here) and merges them."""
    spec, out = os.fspath(spec), os.fspath(out)
    options = {"quick": quick, "only": only, "views": views, "threads": threads}
    futures = [
        client.submit(run_shard, spec, out, k, shards, options, pure=False, key=f"shard-{k}-of-{shards}")
        for k in range(shards)
    ]
    client.gather(futures)
    return shapecube.study.report(out, spec=spec)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec")
    parser.add_argument("out")
    parser.add_argument("--shards", type=int, default=4)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--only")
    parser.add_argument("--scheduler", help="address of a running dask scheduler")
    args = parser.parse_args()

    from dask.distributed import Client, LocalCluster

    if args.scheduler:
        client = Client(args.scheduler)
    else:
        client = Client(LocalCluster(n_workers=2, threads_per_worker=1, processes=True))
    with client:
        study = run_on_cluster(client, args.spec, args.out, args.shards, quick=args.quick, only=args.only)
    print(f"{len(study.results)} rows in {study.out / 'results.csv'}")


if __name__ == "__main__":
    main()
