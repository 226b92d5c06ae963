#!/usr/bin/env python3
"""Speed of the in-process closed loop (insilico_study.closed_loop) and of the study runner.

The closed loop: the graph's core objects (sim, phase estimator, learner, impedance law,
baseline/target) driven sample by sample, no ROS, one subject. The study: `pi2aan-study` (the
closed loop per subject, its bag written, read back and analysed) for 1, 2 and 10 subjects of the
`short` profile on up to two worker processes, as simulated subject-seconds per wall second — how
it scales with subjects on this machine — and the figure of the study's speed goal: 10 subjects of the `paper`
protocol (Sec. III-C's 71 minutes each), in wall seconds against one minute.

Prints `figure | value | limit | ratio`; the limit is the goal for the in-process study
(≥ 2000× real time on this machine), and the alternatives are the plant alone (bench_sim.py's
figure, measured here again in the same run) and, where the compiled cores are in use
(gait_common.compiled), the same warm loop run from the Python sources in a second process.

    .venv/bin/python bench/bench_closed_loop.py [--seconds 200] [--subjects 1 2 10]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=200.0,
                    help="simulated seconds of the short profile (after a 20 s warm-up)")
    ap.add_argument("--subjects", type=int, nargs="*", default=[1, 2, 10], help="study sizes to time (short profile)")
    ap.add_argument("--paper-subjects", type=int, default=10,
                    help="subjects of the paper-protocol study to time (the study's speed goal; 0: skip)")
    ap.add_argument("--loop-only", action="store_true", help=argparse.SUPPRESS)  # the Python-sources run below
    a = ap.parse_args()
    from gait_common.compiled import PURE_ENV, compiled_status
    from insilico_study.closed_loop import ClosedLoop, load_closed_loop_config
    from orthosis_sim.simulation import SimConfig, Simulation

    cfg = load_closed_loop_config(ROOT / "config", "short", 1)
    ClosedLoop(cfg, seed=2).run(until=20.0)  # warm up: lazy imports and first-use costs are not per sample
    loop = ClosedLoop(cfg, seed=1)
    t0 = time.perf_counter()
    loop.run(until=a.seconds)
    wall = time.perf_counter() - t0
    speed = a.seconds / wall
    if a.loop_only:
        print(wall)
        return 0
    compiled, why, _ = compiled_status()
    build = "compiled cores" if compiled else "Python sources"
    print(f"# the cores run as: {why}")

    sim = Simulation(SimConfig.from_params_file(ROOT / "config" / "orthosis_sim.yaml"), None, 1)
    n = int(a.seconds * sim.cfg.sample_rate_hz)
    t0 = time.perf_counter()
    for _ in range(n):
        sim.step(0.0)
    plant = a.seconds / (time.perf_counter() - t0)
    print("figure | value | limit | ratio")
    print(f"in-process closed loop, one subject [sim s / wall s] | {speed:.0f} | 2000 (goal) | {speed / 2000:.2f}")
    print(f"in-process closed loop vs the plant alone [sim s / wall s] | {speed:.0f} | {plant:.0f} (plant alone) "
          f"| {speed / plant:.2f}")
    n_samples = a.seconds * sim.cfg.sample_rate_hz
    per_sample_us = 1e6 * wall / n_samples
    print(f"in-process closed loop per sample [us] ({build}) | {per_sample_us:.1f} | 10000 (100 Hz period) "
          f"| {per_sample_us / 1e4:.4f}")
    if compiled:  # the same loop from the Python sources, in a process of its own
        env = dict(os.environ, **{PURE_ENV: "1"})
        out = subprocess.run([sys.executable, __file__, "--seconds", str(a.seconds), "--loop-only"], env=env,
                             capture_output=True, text=True, check=True)
        pure_us = 1e6 * float(out.stdout.split()[-1]) / n_samples
        print(f"in-process closed loop per sample [us], compiled cores vs Python sources | {per_sample_us:.1f} | "
              f"{pure_us:.1f} (Python sources) | {per_sample_us / pure_us:.2f}")
    import tempfile

    from insilico_study.study import run_study

    for n in a.subjects:
        with tempfile.TemporaryDirectory(prefix="bench-study-") as tmp:
            workers = min(n, os.cpu_count() or 1)
            st = run_study("pi2aan", n, 1, Path(tmp) / "s", "short", workers, figures=False, progress=False)["timing"]
        x = st["speed_x_real_time"]
        print(f"pi2aan-study, {n} subject(s) on {workers} worker(s), bags and analysis included "
              f"[simulated subject-s / wall s] | {x:.0f} | 2000 (goal) | {x / 2000:.2f}")
    if a.paper_subjects > 0:
        n = a.paper_subjects
        with tempfile.TemporaryDirectory(prefix="bench-study-") as tmp:
            workers = min(n, os.cpu_count() or 1)
            st = run_study("pi2aan", n, 1, Path(tmp) / "s", "paper", workers, figures=False, progress=False)["timing"]
        print(f"paper protocol (Sec. III-C, 71 min), {n} subjects, PI2-AAN, on {workers} worker(s), bags and analysis "
              f"included [wall s] | {st['wall_seconds']:.1f} | 60 (one minute) | {st['wall_seconds'] / 60:.2f}")
        print(f"paper protocol, {n} subjects [simulated subject-s / wall s] | {st['speed_x_real_time']:.0f} | "
              f"2000 (goal) | {st['speed_x_real_time'] / 2000:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
