#!/usr/bin/env python3
"""The cost of running a study on Dask instead of local processes, on the same study in one run.

One study (default: 10 subjects of the `paper` protocol, PI²-AAN, the configured defaults) runs
twice per repetition, alternating: on local spawned processes (insilico_study.engine.LocalProcesses)
and on a Dask LocalCluster of as many single-threaded worker processes, each engine started inside
the timed span (a study pays for its workers' start). Both write the same bits (the test suite
checks that); here only the wall time differs.

Prints `figure | value | limit | ratio`: the Dask path's overhead against ~10 % over local
processes, and each path's throughput in simulated subject-seconds per wall second against the
study's goal of 2000 x.

    .venv/bin/python bench/bench_dask.py [--subjects 10] [--profile paper] [--repeat 1]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path


def _time(kind: str, subjects: int, profile: str, workers: int) -> tuple[float, float]:
    from insilico_study.engine import DaskEngine, LocalProcesses, make_cluster
    from insilico_study.study import run_study

    with tempfile.TemporaryDirectory(prefix=f"bench-{kind}-") as tmp:
        t0 = time.perf_counter()
        eng = LocalProcesses(workers) if kind == "local" else DaskEngine(cluster=make_cluster("local", {}, workers))
        try:
            s = run_study("pi2aan", subjects, 1, Path(tmp) / "s", profile, engine=eng, figures=False, progress=False)
        finally:
            eng.close()
        wall = time.perf_counter() - t0
    return wall, s["study"]["simulated_seconds"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--subjects", type=int, default=10)
    ap.add_argument("--profile", default="paper", choices=("short", "paper"))
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--repeat", type=int, default=1, help="alternating local/Dask pairs (the best of each is kept)")
    a = ap.parse_args()
    walls: dict[str, list[float]] = {"local": [], "dask": []}
    sim = 0.0
    for i in range(a.repeat):
        order = ("local", "dask") if i % 2 == 0 else ("dask", "local")
        for kind in order:
            wall, sim = _time(kind, a.subjects, a.profile, a.workers)
            walls[kind].append(wall)
            print(f"# {kind}: {wall:.1f} s", file=sys.stderr, flush=True)
    local, dask = min(walls["local"]), min(walls["dask"])
    what = f"{a.subjects} subjects, {a.profile} protocol, {a.workers} workers"
    print("figure | value | limit | ratio")
    print(f"study on Dask (LocalCluster) vs local processes, {what} [wall s] | {dask:.1f} | "
          f"{local * 1.10:.1f} (local {local:.1f} s + 10 %) | {dask / local:.3f}")
    for kind, wall in (("local processes", local), ("Dask LocalCluster", dask)):
        print(f"study throughput on {kind}, {what} [simulated subject-s / wall s] | {sim / wall:.0f} | "
              f"2000 (goal) | {sim / wall / 2000:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
