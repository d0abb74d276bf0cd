#!/usr/bin/env python3
"""Run a sharded Tessera synthesis on a Dask cluster, then merge the parts.

    python3 dask_shards.py PROBLEM --shards N --dir DIR [--scheduler ADDRESS]
                           [--workers W] [--tessera PATH] [--merge-args ...]

Each shard is one task: `tessera synth PROBLEM --shard K/N -o DIR/parts --quiet` on whichever
worker Dask picks (DIR must be shared storage that every worker sees). A part that is in
DIR/parts already is skipped by tessera itself, so a rerun after a failure redoes only what is
missing. When every task has finished, `tessera merge` writes the artifact to DIR.

Without --scheduler, a local cluster of W worker processes (default 2, one thread each) is
started on 127.0.0.1 and shut down at the end. Needs `pip install dask distributed`.
"""

import argparse
import pathlib
import subprocess
import sys


def run_shard(tessera, problem, k, n, parts):
    """One shard, as a Dask task; raises with tessera's message when it fails."""
    r = subprocess.run(
        [tessera, "synth", problem, "--shard", f"{k}/{n}", "-o", parts, "--quiet"],
        capture_output=True,
        text=True,
    )
    if r.returncode != 0:
        raise RuntimeError(f"shard {k}/{n} failed: {r.stderr.strip()}")
    return k


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("problem")
    ap.add_argument("--shards", type=int, required=True)
    ap.add_argument("--dir", required=True)
    ap.add_argument("--scheduler", help="address of a running Dask scheduler")
    ap.add_argument("--workers", type=int, default=2, help="local cluster size")
    ap.add_argument("--tessera", default="tessera", help="the tessera binary")
    ap.add_argument("--merge-args", nargs=argparse.REMAINDER, default=[])
    args = ap.parse_args()
    if args.shards < 1:
        sys.exit("--shards must be at least 1")
    from dask.distributed import Client, LocalCluster

    out = pathlib.Path(args.dir)
    parts = out / "parts"
    parts.mkdir(parents=True, exist_ok=True)
    problem = str(pathlib.Path(args.problem).resolve())
    cluster = None
    if args.scheduler:
        client = Client(args.scheduler)
    else:
        cluster = LocalCluster(
            host="127.0.0.1",
            n_workers=args.workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
        )
        client = Client(cluster)
    try:
        n = args.shards
        futures = client.map(
            run_shard,
            [args.tessera] * n,
            [problem] * n,
            range(n),
            [n] * n,
            [str(parts)] * n,
            pure=False,
        )
        done = client.gather(futures)
        print(f"{len(done)} shards done", flush=True)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    files = sorted(str(p) for p in parts.glob(f"*.shard-*-of-{args.shards}.cbor"))
    r = subprocess.run(
        [args.tessera, "merge", *files, "-o", str(out), *args.merge_args]
    )
    sys.exit(r.returncode)


if __name__ == "__main__":
    main()
