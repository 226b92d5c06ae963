"""The simulated person measured as gait labs measure people: stride-to-stride variability.

Calibrating the person to real data needs the same measurement on both sides. This module walks a
subject unassisted (orthosis transparent, no target) and records what a lab's sensors see: the
encoder angle and the foot switches' heel strikes. :mod:`orthosis_sim.gait_statistics` then
measures the record exactly as it measures the real recording (docs/person_model.md,
"Calibration"). No rclpy; deterministic given the seed.
"""

from __future__ import annotations

import math

import numpy as np

from .config import SimConfig
from .gait_statistics import GaitStatistics, statistics_of_record
from .human import Subject
from .simulation import Simulation

__all__ = ["measure_variability", "walk_unassisted"]

DEG = 180.0 / math.pi
#: the walk starts from standing: the first seconds are left out of every measure
SETTLE_S = 5.0


def walk_unassisted(subject: Subject | None = None, seconds: float = 120.0, seed: int = 0,
                    cfg: SimConfig | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t [s], encoder angle [deg], true phase [rad], detected heel strikes [s]) of ``seconds`` of
    walking with the orthosis transparent, from :data:`SETTLE_S` on."""
    sim = Simulation(cfg or SimConfig(), subject=subject, seed=seed)
    n = int(round(seconds * sim.cfg.sample_rate_hz))
    t = np.empty(n)
    th = np.empty(n)
    phase = np.empty(n)
    hs: list[float] = []
    s = sim.sample()
    for k in range(n):
        t[k], th[k], phase[k] = s.t, s.angle_rad * DEG, s.true_phase
        hs.extend(s.heel_strikes)
        s = sim.step(0.0)
    keep = t >= SETTLE_S
    h = np.asarray(hs)
    return t[keep], th[keep], phase[keep], h[h >= SETTLE_S]


def measure_variability(subject: Subject | None = None, seconds: float = 120.0, seed: int = 0,
                        cfg: SimConfig | None = None) -> GaitStatistics:
    """Walk ``subject`` unassisted for ``seconds`` and measure it as the real recording is measured:
    strides between the foot switches' heel strikes (gait_statistics.statistics_of_record)."""
    t, th, _, hs = walk_unassisted(subject, seconds, seed, cfg)
    return statistics_of_record(t, th, hs)
