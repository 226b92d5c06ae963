#!/usr/bin/env python3
"""Cost of the PI²-AAN core, compared with the time it must fit in, measured in this run.

Prints one line per figure: ``figure | value | limit | ratio`` (ratio = value / limit; below 1
is inside the budget). Per-stride work must fit in a stride (~1 s at 1 m/s treadmill walking;
the learner should also answer within 1 ms, DESIGN.md "Per-sample determinism"); per-sample work
must fit in a sample period at the highest rate of the topic contract (400 Hz → 2500 µs).

    .venv/bin/python bench/bench_pi2.py [--strides 2000]

The wall-clock p99 of a learner step includes preemption by other processes; the CPU-time p99
(thread time) is what the code itself costs.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from pi2aan_controller.config import ImpedanceConfig, PI2AANConfig
from pi2aan_controller.impedance import applied_gain, impedance_torque, kernel_centers, kernels, segment_centers
from pi2aan_controller.pi2 import pi2_update
from pi2aan_controller.registry import make_learner
from pi2aan_controller.stride import StrideErrorAccumulator
from pi2aan_controller.target import make_target

STRIDE_US = 1.0e6  # a stride lasts about 1 s
ANSWER_US = 1.0e3  # the learner answers within 1 ms (DESIGN.md)
SAMPLE_US = 1.0e6 / 400.0  # 400 Hz, the highest sample rate of the contract


def per_call_us(fn, n: int, repeats: int = 5) -> float:
    """Median over ``repeats`` of the mean time of n calls, in µs."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        for _ in range(n):
            fn()
        out.append((time.perf_counter_ns() - t0) / n / 1e3)
    return float(np.median(out))


def line(name: str, value: float, limit: float, what: str) -> None:
    print(f"{name} | {value:.2f} us | {limit:.0f} us ({what}) | {value / limit:.2e}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--strides", type=int, default=2000, help="learner strides to time")
    args = ap.parse_args()

    cfg = PI2AANConfig()
    rng = np.random.default_rng(0)
    P, N, K = cfg.P, cfg.N, cfg.K
    psi = kernels(segment_centers(N), kernel_centers(P), cfg.mu)
    w = rng.uniform(0, 0.5, P)
    eps = rng.normal(0, cfg.sigma, (K, N, P))
    r = rng.uniform(0, 500, (K, N))
    R = cfg.rho * np.eye(P)
    line("pi2_update", per_call_us(lambda: pi2_update(w, eps, r, psi, R, cfg.h, cfg.weighting), 500), STRIDE_US,
         "stride period")

    for name in ("pi2aan", "stride_level", "ilc"):
        L = make_learner(cfg.replace(learner=name))
        o = L.reset()
        base = np.full(N, 0.3)
        base[6:9] = [3.0, 5.0, 3.0]
        wall, cpu = [], []
        for _ in range(args.strides):
            g = np.abs(np.asarray(o.policy).mean(axis=1))
            e = base / (1.0 + 10.0 * g)
            t0, c0 = time.perf_counter_ns(), time.thread_time_ns()
            o = L.step(e, True)
            cpu.append((time.thread_time_ns() - c0) / 1e3)
            wall.append((time.perf_counter_ns() - t0) / 1e3)
        line(f"{name}_step_mean", float(np.mean(wall)), STRIDE_US, "stride period")
        line(f"{name}_step_max", float(np.max(wall)), STRIDE_US, "stride period")
        # wall-clock tails on a shared 2-core machine are the scheduler's; CPU time is the code's
        line(f"{name}_step_cpu_p99", float(np.percentile(cpu, 99)), ANSWER_US, "learner answer budget")
        line(f"{name}_step_wall_p99", float(np.percentile(wall, 99)), ANSWER_US, "learner answer budget")

    icfg = ImpedanceConfig()
    centers = kernel_centers(icfg.P)
    row = rng.uniform(0, 0.5, icfg.P)
    phis = rng.uniform(0, 2 * math.pi, 1000).tolist()
    it = iter(phis * 1000)
    # as the impedance loop calls it: the policy row and the centres as Python lists
    row_l, centers_l = row.tolist(), centers.tolist()
    line("applied_gain", per_call_us(lambda: applied_gain(next(it), row_l, centers_l, icfg.mu, g_max=icfg.g_max), 5000),
         SAMPLE_US, "400 Hz sample")
    line("impedance_torque_scalar",
         per_call_us(lambda: impedance_torque(3.0, 0.4, icfg.tau_max_nm, icfg.deadband_deg), 5000), SAMPLE_US,
         "400 Hz sample")
    b = 10 * np.sin(2 * math.pi * np.arange(icfg.target_samples) / icfg.target_samples)
    tgt = make_target(b)
    it = iter(phis * 1000)
    line("target_at", per_call_us(lambda: tgt.target_at(next(it)), 5000), SAMPLE_US, "400 Hz sample")
    acc = StrideErrorAccumulator(N)
    it = iter(phis * 1000)
    line("StrideErrorAccumulator.add", per_call_us(lambda: acc.add(next(it), 1.0, 2.0), 5000), SAMPLE_US,
         "400 Hz sample")


if __name__ == "__main__":
    main()
