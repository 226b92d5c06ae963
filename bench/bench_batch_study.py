#!/usr/bin/env python3
"""A whole study through the engine: per-subject bags (``--record full``) against batches of
subjects kept as stride records (``--record strides``), side by side in one run (issue 29, item 5).

Runs ``pi2aan-study`` twice on the same subjects, seed and profile (by default the paper protocol's
10 subjects, 4 260 simulated s each), each as a process of its own with the same ``--workers``, and
prints per command its wall seconds, its CPU seconds (the process and every worker it waited for:
``RUSAGE_CHILDREN``) and simulated subject-seconds per CPU second and per wall second, then the
ratio of the two. It checks that both wrote the same ``summary.json`` numbers (the stride record's
analysis is the bag's, session_analysis.stride_record) and says so. ``--population M`` adds a third
run: M subjects with ``--record strides`` only, and the time a 1000-subject population would take at
that rate. CPU seconds are the figure on a shared machine; wall seconds are printed beside them.

Prints `figure | value | limit | ratio`.

    .venv/bin/python bench/bench_batch_study.py [--subjects 10] [--profile paper] [--workers 2] [--population 0]
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOAL_FULL = 3.0  # issue 29: the 10-subject paper-protocol study at least 3x faster than today's
SIM_S = {"paper": 4260.0}  # simulated seconds per subject of the paper protocol (docs/study.md)


def run_study(out: Path, subjects: int, profile: str, workers: int, record: str, seed: int) -> dict:
    """One pi2aan-study as a child process: wall and CPU seconds (its own and its workers')."""
    cmd = [str(ROOT / ".venv" / "bin" / "pi2aan-study"), "--subjects", str(subjects), "--seed", str(seed),
           "--profile", profile, "--workers", str(workers), "--record", record, "--out", str(out)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"bench_batch_study: {' '.join(cmd)} exited {done.returncode}: {done.stderr.strip()[-400:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    timing = json.loads((out / "timing.json").read_text()) if (out / "timing.json").exists() else {}
    sim = float(timing.get("simulated_seconds_run", 0.0)) or subjects * SIM_S.get(profile, math.nan)
    return {"wall": wall, "cpu": cpu, "sim": sim, "summary": json.loads((out / "summary.json").read_text())}


def numbers(x, path: str = "") -> dict[str, float]:
    """Every number of a summary.json by its path (paths of bags and timings left out: they differ by design)."""
    flat: dict[str, float] = {}
    if isinstance(x, dict):
        for k, v in x.items():
            if k in ("bag", "path", "bags", "timing", "run_wall_s", "analysis_wall_s"):
                continue
            flat.update(numbers(v, f"{path}/{k}"))
    elif isinstance(x, list):
        for i, v in enumerate(x):
            flat.update(numbers(v, f"{path}[{i}]"))
    elif isinstance(x, (int, float)) and not isinstance(x, bool):
        flat[path] = float(x)
    return flat


def differing(a: dict, b: dict) -> list[str]:
    fa, fb = numbers(a), numbers(b)
    keys = sorted(set(fa) | set(fb))
    same = [k in fa and k in fb and (fa[k] == fb[k] or (math.isnan(fa[k]) and math.isnan(fb[k]))) for k in keys]
    return [k for k, s in zip(keys, same) if not s]


def row(label: str, r: dict) -> None:
    print(f"{label} [wall s] | {r['wall']:.1f} | — | —")
    print(f"{label} [CPU s] | {r['cpu']:.1f} | — | —")
    print(f"{label} [simulated subject-s per CPU s] | {r['sim'] / r['cpu']:.0f} | — | —")
    print(f"{label} [simulated subject-s per wall s] | {r['sim'] / r['wall']:.0f} | — | —")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--subjects", type=int, default=10)
    ap.add_argument("--profile", default="paper", choices=("short", "paper"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--population", type=int, default=0, help="also run this many subjects with --record strides")
    a = ap.parse_args()
    print("figure | value | limit | ratio")
    with tempfile.TemporaryDirectory(prefix="bench-batch-study-") as tmp:
        full = run_study(Path(tmp) / "full", a.subjects, a.profile, a.workers, "full", a.seed)
        strides = run_study(Path(tmp) / "strides", a.subjects, a.profile, a.workers, "strides", a.seed)
        name = f"pi2aan-study, {a.subjects} subjects, {a.profile} profile"
        row(f"{name}, --record full", full)
        row(f"{name}, --record strides", strides)
        ratio = full["cpu"] / strides["cpu"]
        print(f"{name}, strides vs full [x, per CPU s] | {ratio:.2f} | {GOAL_FULL:.0f} (goal for full bags) | "
              f"{ratio / GOAL_FULL:.2f}")
        print(f"{name}, strides vs full [x, per wall s] | {full['wall'] / strides['wall']:.2f} | — | —")
        diff = differing(full["summary"], strides["summary"])
        print(f"{name}, summary.json numbers that differ (strides vs full) | {len(diff)} | 0 | "
              f"{', '.join(diff[:5]) or '—'}")
        if a.population:
            pop = run_study(Path(tmp) / "population", a.population, a.profile, a.workers, "strides", a.seed)
            row(f"pi2aan-study, {a.population} subjects, {a.profile} profile, --record strides", pop)
            per_subject = pop["cpu"] / a.population
            print(f"1000-subject {a.profile} population at that rate [CPU min] | {1000 * per_subject / 60:.1f} | "
                  f"3-4 min (issue 29, wall, on {a.workers} workers) | —")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
