#!/usr/bin/env python3
"""Throughput of the batch closed loop (insilico_study.batch_loop) against the per-subject loop.

Subject-samples per wall second of :class:`BatchClosedLoop` for N subjects (default 1, 10, 100,
1000) and of :class:`ClosedLoop` (one subject), on the same span of the short profile (from t = 0:
BSLN, the break, the start of T-1), each in a process of its own, the per-subject loop measured again
next to every batch so that both see the same load. Rates are per CPU second of the process
(``time.process_time``: on a machine shared with other work, wall time mostly measures the wait for
a core); the wall-time ratio is printed beside it. The ratio is set against issue 29's goal
(≥ 20× at N ≥ 100). Memory per subject: the growth of the peak resident set from N = 1 to N,
divided by N − 1. The largest N runs a shorter span (``--seconds-large``) and says so.

Prints `figure | value | limit | ratio`.

    .venv/bin/python bench/bench_batch.py [--subjects 1 10 100 1000] [--seconds 100] [--seconds-large 70]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOAL = 20.0  # issue 29: the batch loop at least 20x the per-subject loop's throughput at N >= 100


def configs(n: int, seed: int = 1):
    """The study's subjects 0..n-1 of the short profile (study.job_config's seeds): the files read
    once, the other subjects derived from subject 0 (batch_study.subject_config)."""
    from insilico_study.batch_study import subject_config
    from insilico_study.closed_loop import load_closed_loop_config

    c0 = load_closed_loop_config(ROOT / "config", "short", seed,
                                 overrides={"orthosis_sim": {"subject_index": 0, "population_seed": seed}})
    cfgs = [c0] + [subject_config(c0, seed, i, seed + i) for i in range(1, n)]
    return cfgs, [seed * 1000 + i for i in range(n)]


def one(kind: str, n: int, seconds: float) -> dict:
    """Time one run in this process: the per-subject loop ('loop', n = 1) or a batch of n."""
    from insilico_study.batch_loop import BatchClosedLoop
    from insilico_study.closed_loop import ClosedLoop

    cfgs, seeds = configs(n)
    if kind == "loop":
        ClosedLoop(cfgs[0], seed=seeds[0] + 1).run(until=5.0)  # warm-up: first-use costs are not per sample
        loop = ClosedLoop(cfgs[0], seed=seeds[0])
        t0, c0 = time.perf_counter(), time.process_time()
        loop.run(until=seconds)
        samples = loop.samples
    else:
        BatchClosedLoop(cfgs[:1], seeds[:1]).run(until=5.0)
        batch = BatchClosedLoop(cfgs, seeds)
        t0, c0 = time.perf_counter(), time.process_time()
        batch.run(until=seconds)
        samples = batch.samples * n
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"wall": wall, "cpu": cpu, "rate": samples / cpu, "wall_rate": samples / wall,
            "maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}


def spawn(kind: str, n: int, seconds: float) -> dict:
    out = subprocess.run([sys.executable, __file__, "--one", kind, str(n), str(seconds)], capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--subjects", type=int, nargs="*", default=[1, 10, 100, 1000])
    ap.add_argument("--seconds", type=float, default=100.0, help="simulated seconds of the short profile")
    ap.add_argument("--seconds-large", type=float, default=70.0, help="the same for N >= 1000")
    ap.add_argument("--one", nargs=3, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.one:
        print(json.dumps(one(a.one[0], int(a.one[1]), float(a.one[2]))))
        return 0
    from gait_common.compiled import compiled_status

    print(f"# the cores run as: {compiled_status()[1]}")
    print("figure | value | limit | ratio")
    base: dict | None = None
    for n in a.subjects:
        seconds = a.seconds_large if n >= 1000 else a.seconds
        loop = spawn("loop", 1, seconds)
        batch = spawn("batch", n, seconds)
        if n == 1:
            base = batch
        ratio = batch["rate"] / loop["rate"]
        span = f"{seconds:.0f} s of the short profile" + (" (shortened)" if n >= 1000 else "")
        print(f"batch closed loop, N = {n}, {span} [subject-samples per CPU s] | {batch['rate']:.0f} | "
              f"{loop['rate']:.0f} (per-subject loop, same span) | {ratio:.2f}")
        goal = f"{GOAL:.0f} (goal at N >= 100)" if n >= 100 else "—"
        print(f"batch vs per-subject loop throughput, N = {n} [x, per CPU s] | {ratio:.1f} | {goal} | "
              f"{ratio / GOAL:.2f}")
        wr = batch["wall_rate"] / loop["wall_rate"]
        print(f"batch vs per-subject loop throughput, N = {n} [x, per wall s] | {wr:.1f} | {goal} | {wr / GOAL:.2f}")
        if base is not None and n > 1:
            per = (batch["maxrss_kb"] - base["maxrss_kb"]) / (n - 1) / 1024
            print(f"batch closed loop memory per subject, N = {n} [MiB] | {per:.2f} | "
                  f"{base['maxrss_kb'] / 1024:.0f} (process at N = 1) | {per * n * 1024 / base['maxrss_kb']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
