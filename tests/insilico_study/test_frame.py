"""Reading note 17: a person who knows the target as the orthosis presents it shows the learner only
the phase-estimate floor; knowing it at the simulation's true phase costs more.

The person is frozen (no learning, no stride variability, no motor noise) at perfect knowledge of
the target, in one frame or the other, and walks the short profile's T-1 with the field
transparent to them (g = 0: no torque, so nothing but the frame and the phase estimate differs).
J is formed as the learner forms it: per stride, the RMS over the latter half of the estimated
cycle of θ_d(φ̂) − θ_m.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from insilico_study.closed_loop import ClosedLoop, load_closed_loop_config
from insilico_study.decomposition import frozen
from orthosis_sim.human import Subject
from orthosis_sim.simulation import Simulation

pytestmark = pytest.mark.slow
CONFIG = Path(__file__).resolve().parents[2] / "config"

FROZEN = frozen(Subject.default(), variability=False)


def _run(frame: str) -> tuple[float, float]:
    """(median J, median reference floor) over the T-1 strides of a person frozen in ``frame``; the floor
    is θ_d(φ̂) − θ_d(φ + lag), what the jitter of the phase estimate alone puts under J."""
    # the paper's oscillator: with no stride variability at all it is the smoother estimate (the heel-strike
    # timing carries the detection latency's jitter), and this test is about the person's frame
    cfg = load_closed_loop_config(CONFIG, "short", 1, overrides={
        "pi2aan_learner": {"learner": "fixed", "fixed_g": 0.0}, "phase_estimator": {"phase_source": "oscillator"}})
    loop = ClosedLoop(cfg, seed=5)
    loop.sim = sim = Simulation(cfg.sim, FROZEN, seed=5)
    bins = sim.cfg.learning_bins
    u = (np.arange(bins) + 0.5) / bins
    base = np.interp(u, np.arange(400) / 400, sim.baseline_cycle(400), period=1.0)
    delay = cfg.sim.event_latency_s / FROZEN.stride_time_s  # heel strikes are detected this late
    rows: list[tuple[float, float, float, float, int]] = []

    def on_sample(k, s, ps, cmd, bout) -> None:
        if bout is None or not bout.assist or loop.impedance.target is None or not s.walking:
            return
        target = loop.impedance.target
        if not sim.learner.x_slow.any():  # the target is known now: freeze the person's knowledge
            v = u - delay if frame == "presented" else u
            sim.learner.x_slow[:] = [target.target_at(2 * math.pi * (x % 1.0)) for x in v] - base
        rows.append((ps.phi, math.degrees(cmd.theta_d_rad), math.degrees(s.angle_rad), s.true_phase,
                     ps.stride_index))

    loop.on_sample = on_sample
    loop.run(until=190.0)  # the short profile's T-1 ends at 190 s
    a = np.asarray(rows)
    lag = float(np.mean((a[:, 0] - a[:, 3] + math.pi) % (2 * math.pi) - math.pi))
    target = loop.impedance.target
    a[:, 3] = [target.target_at((p + lag) % (2 * math.pi)) for p in a[:, 3]]  # θ_d in the presented frame
    J, floor = [], []
    for k in np.unique(a[:, 4])[5:-1]:  # whole strides, after the first few of the bout
        r = a[(a[:, 4] == k) & (a[:, 0] >= math.pi)]
        J.append(math.sqrt(np.mean((r[:, 1] - r[:, 2]) ** 2)))
        floor.append(math.sqrt(np.mean((r[:, 1] - r[:, 3]) ** 2)))
    return float(np.median(J)), float(np.median(floor))


def test_knowing_the_presented_target_leaves_only_the_phase_floor():
    J_presented, floor = _run("presented")
    J_true, _ = _run("true_phase")
    assert J_presented <= 1.25 * floor + 0.2, (J_presented, floor)
    assert J_true > 2.0 * J_presented, (J_true, J_presented)  # the frame mismatch costs more than the floor
