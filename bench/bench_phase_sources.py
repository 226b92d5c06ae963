"""Phase error of the three phase sources (oscillator, heel-strike timing, hybrid) on real and simulated walking.

    .venv/bin/python bench/bench_phase_sources.py [--closed-loop] [--drop 0.1]

Real walking: the gaitalytics treadmill trial (data/real_walking, tests/real_walking.py), its strides looped
12 times end to end, both sides. Simulated: subjects 0-2 of the default population (seed 0) open loop
(orthosis transparent, 120 s), and with --closed-loop the same subjects through the in-process
"short" protocol (insilico_study.closed_loop), scored over the walking samples of the T bouts, with in
parentheses the max over those at which the estimator was converged. Each case is run with
every heel strike and with a share --drop of them removed (seeded). Errors are |φ̂ − φ| in % of the cycle,
scored from the 21st true stride on (open loop) and over every converged-or-not sample in scope.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.append(str(ROOT / "tests"))  # tests/real_walking.py, the recording's loader

from gait_phase import PhaseEstimator, PhaseEstimatorConfig  # noqa: E402

TWO_PI = 2.0 * math.pi
SOURCES = ("oscillator", "heel_strike", "hybrid")


def phase_error_pct(phi: np.ndarray, true: np.ndarray) -> np.ndarray:
    """|φ̂ − φ| wrapped, in % of the cycle."""
    return np.abs((phi - true + math.pi) % TWO_PI - math.pi) * (100.0 / TWO_PI)


def rms_max(e: np.ndarray) -> tuple[float, float]:
    return float(np.sqrt(np.mean(e * e))), float(np.max(e))


def drop_events(times: np.ndarray, share: float, seed: int) -> np.ndarray:
    """The heel strikes with a share of them removed at random (seeded)."""
    keep = np.random.default_rng(seed).random(len(times)) >= share
    return times[keep]


def run_recording(cfg: PhaseEstimatorConfig, theta_rad: np.ndarray, heel_strikes: np.ndarray,
                  rate_hz: float) -> np.ndarray:
    """φ̂ for every sample of a recording, heel strikes registered before the sample at their stamp."""
    est = PhaseEstimator(cfg)
    events = sorted(heel_strikes.tolist())
    out = np.empty(len(theta_rad))
    j = 0
    for i, th in enumerate(theta_rad.tolist()):
        t = i / rate_hz
        while j < len(events) and events[j] <= t + 1e-9:
            est.heel_strike(events[j])
            j += 1
        out[i] = est.update(t, th).phi
    return out


def real_case(side: str, source: str, drop: float) -> tuple[float, float]:
    from real_walking import RATE_HZ, load

    ankle, true, hs = load(side).looped(12)
    times = drop_events(hs / RATE_HZ, drop, seed=1 if side == "left" else 2)
    phi = run_recording(PhaseEstimatorConfig(phase_source=source), np.radians(ankle), times, RATE_HZ)
    return rms_max(phase_error_pct(phi, true)[hs[20]:])


def sim_open_loop_case(index: int, source: str, drop: float, seconds: float = 120.0) -> tuple[float, float]:
    from orthosis_sim.population import Population
    from orthosis_sim.simulation import SimConfig, Simulation

    cfg = SimConfig.from_params_file(ROOT / "config" / "orthosis_sim.yaml").replace(event_miss_rate=drop)
    sim = Simulation(cfg, subject=Population(10, seed=0)[index], seed=index)
    pcfg = PhaseEstimatorConfig.from_params_file(ROOT / "config" / "gait_phase.yaml").replace(
        sample_rate_hz=cfg.sample_rate_hz, phase_source=source)
    est = PhaseEstimator(pcfg)
    phi, true = [], []
    for _ in range(int(seconds * cfg.sample_rate_hz)):
        s = sim.step(0.0)
        for h in s.heel_strikes:
            est.heel_strike(h)
        phi.append(est.update(s.t, s.angle_rad).phi)
        true.append(s.true_phase)
    tp = np.asarray(true)
    start = int(np.flatnonzero(np.diff(tp) < -math.pi)[19]) + 1  # the 21st true stride
    return rms_max(phase_error_pct(np.asarray(phi), tp)[start:])


def sim_closed_loop_case(index: int, source: str, drop: float) -> tuple[float, ...]:
    from insilico_study.closed_loop import ClosedLoop, load_closed_loop_config

    over = {"orthosis_sim": {"subject_index": index, "population_seed": 0, "event_miss_rate": drop},
            "phase_estimator": {"phase_source": source}}
    cfg = load_closed_loop_config(ROOT / "config", "short", index, overrides=over)
    errs: list[float] = []
    conv: list[bool] = []

    def on_sample(k, s, ps, cmd, bout) -> None:
        if bout is not None and bout.assist and s.walking:
            errs.append(abs((ps.phi - s.true_phase + math.pi) % TWO_PI - math.pi) * (100.0 / TWO_PI))
            conv.append(ps.converged)

    ClosedLoop(cfg, seed=index, on_sample=on_sample).run()
    e = np.asarray(errs)
    return (*rms_max(e), float(np.max(e[np.asarray(conv)])))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--drop", type=float, default=0.1, help="share of heel strikes removed (default 0.1)")
    ap.add_argument("--closed-loop", action="store_true", help="also the in-process closed loop (slower)")
    a = ap.parse_args(argv)
    cases = [(f"real {side}", lambda src, d, s=side: real_case(s, src, d)) for side in ("left", "right")]
    cases += [(f"sim {i} open loop", lambda src, d, i=i: sim_open_loop_case(i, src, d)) for i in range(3)]
    if a.closed_loop:
        cases += [(f"sim {i} closed loop (T)", lambda src, d, i=i: sim_closed_loop_case(i, src, d))
                  for i in range(3)]
    print(f"phase error, % of the cycle, RMS / max; 'missed' drops {a.drop:.0%} of the heel strikes")
    print("| walking | heel strikes | " + " | ".join(SOURCES) + " |")
    print("|---|---|" + "---|" * len(SOURCES))
    for name, case in cases:
        for label, d in (("all", 0.0), ("missed", a.drop)):
            cells = [case(src, d) for src in SOURCES]
            text = [f"{c[0]:.2f} / {c[1]:.1f}" + (f" ({c[2]:.1f})" if len(c) > 2 else "") for c in cells]
            print(f"| {name} | {label} | " + " | ".join(text) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
