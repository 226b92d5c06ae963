#!/usr/bin/env python3
"""Benchmark of the gait_phase core: cost per sample next to the sample period, and accuracy.

Prints ``figure | value | limit | ratio`` lines, each figure measured in this run:
- core cost per sample (µs) of PhaseEstimator.update (+ heel_strike calls) at 100 Hz and 400 Hz,
  against the 2.5 ms sample period at 400 Hz;
- phase error after convergence (RMS and maximum, % of the gait cycle) of the oscillator estimator
  and of the simple alternative (time since the last heel strike / running mean stride time) on
  the synthetic walker of tests/gait_phase (0.5 deg noise, 2 % stride-time CV, 5 % missed heel strikes),
  against the required bounds (2 % RMS, 5 % maximum); strides to convergence against 10.

Usage: .venv/bin/python bench/bench_phase.py [--strides N] [--repeats R]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "gait_phase"))

from gait_phase_synth import phase_error, run_estimator, time_based_phase, walk  # noqa: E402

from gait_phase import PhaseEstimator, PhaseEstimatorConfig  # noqa: E402

TWO_PI = 2.0 * math.pi
PERIOD_400HZ_US = 2500.0


def line(figure: str, value: float, limit: float, fmt: str = "{:.2f}") -> None:
    print(f"{figure} | {fmt.format(value)} | {fmt.format(limit)} | {value / limit:.4f}")


def cost_us(fs: float, strides: int, repeats: int) -> float:
    cfg = PhaseEstimatorConfig(sample_rate_hz=fs)  # the default source (hybrid); the oscillator runs in every source
    w = walk(seed=0, n_strides=strides, fs=fs, noise_deg=0.5, miss_rate=0.05)
    best = math.inf
    for _ in range(repeats):
        est = PhaseEstimator(cfg)
        t0 = time.perf_counter()
        run_estimator(est, w)
        best = min(best, time.perf_counter() - t0)
    return best / len(w.t) * 1e6


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--strides", type=int, default=60)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seeds", type=int, default=5)
    a = ap.parse_args(argv)
    print("figure | value | limit | ratio")
    for fs in (100.0, 400.0):
        line(f"core cost per sample at {fs:.0f} Hz [us] (best of {a.repeats}) vs 400 Hz period",
             cost_us(fs, a.strides, a.repeats), PERIOD_400HZ_US)
    osc_rms, osc_max, base_rms, base_max, base0_rms, base0_max, conv = [], [], [], [], [], [], []
    for seed in range(a.seeds):
        for miss in (0.05, 0.0):
            w = walk(seed=seed, n_strides=a.strides, noise_deg=0.5, cv=0.02, jitter_s=0.005, miss_rate=miss)
            out = run_estimator(PhaseEstimator(PhaseEstimatorConfig(phase_source="oscillator")), w)
            c = np.array([s.converged for s in out])
            first = int(np.argmax(c))
            m = np.arange(len(w.t)) >= first
            e = np.abs(phase_error([s.phi for s in out], w.true_phi))[m] / TWO_PI
            b = np.abs(phase_error(time_based_phase(w), w.true_phi))[m] / TWO_PI
            b = b[~np.isnan(b)]
            if miss > 0.0:
                osc_rms.append(np.sqrt(np.mean(e**2)))
                osc_max.append(e.max())
                base_rms.append(np.sqrt(np.mean(b**2)))
                base_max.append(b.max())
                conv.append(int(w.true_stride[first]))
            else:
                base0_rms.append(np.sqrt(np.mean(b**2)))
                base0_max.append(b.max())
    n = a.seeds
    line(f"oscillator phase error RMS, worst of {n} walks, 5% missed HS [% cycle]", 100 * max(osc_rms), 2.0)
    line(f"oscillator phase error max, worst of {n} walks, 5% missed HS [% cycle]", 100 * max(osc_max), 5.0)
    line(f"time-based phase error RMS, worst of {n} walks, 5% missed HS [% cycle]", 100 * max(base_rms), 2.0)
    line(f"time-based phase error max, worst of {n} walks, 5% missed HS [% cycle]", 100 * max(base_max), 5.0)
    line(f"time-based phase error RMS, worst of {n} walks, no missed HS [% cycle]", 100 * max(base0_rms), 2.0)
    line(f"time-based phase error max, worst of {n} walks, no missed HS [% cycle]", 100 * max(base0_max), 5.0)
    line(f"strides to convergence from a cold start, worst of {n} walks", max(conv), 10, "{:.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
