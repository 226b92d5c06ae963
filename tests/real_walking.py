"""The one real treadmill recording kept in data/real_walking/ (gaitalytics 0.2.2, MIT), as arrays.

Shared by the person model's acceptance tests and the phase estimator's: strides between heel strikes,
and the strides looped end to end at heel strikes so that an estimator can converge (the data README says
why that is fair: a 12-s trial is too short otherwise).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[1] / "data" / "real_walking"
RATE_HZ = 100.0


@dataclass(frozen=True)
class Side:
    """One side of the trial: samples and heel strikes in the trial's time."""

    t: np.ndarray          # [s]
    ankle_deg: np.ndarray  # dorsiflexion positive
    heel_strikes: np.ndarray  # [s]

    def strides(self) -> list[np.ndarray]:
        """The ankle angle of each complete stride, samples from one heel strike up to the next."""
        out = []
        for a, b in zip(self.heel_strikes[:-1], self.heel_strikes[1:]):
            k = (self.t >= a - 1e-9) & (self.t < b - 1e-9)
            out.append(self.ankle_deg[k])
        return out

    def normalised(self, points: int = 101) -> np.ndarray:
        """Strides × points, each stride time-normalised between its heel strikes (as a gait lab does)."""
        rows = []
        for a, b in zip(self.heel_strikes[:-1], self.heel_strikes[1:]):
            rows.append(np.interp(np.linspace(a, b, points), self.t, self.ankle_deg))
        return np.asarray(rows)

    def looped(self, repeats: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The strides played ``repeats`` times end to end: (ankle [deg], true phase [rad], heel-strike
        sample indices), at RATE_HZ. The true phase is 2π·(t − t_hs,k)/T_k within each stride."""
        pieces, phases, starts = [], [], []
        n = 0
        for _ in range(repeats):
            for s in self.strides():
                starts.append(n)
                pieces.append(s)
                phases.append(2 * np.pi * np.arange(len(s)) / len(s))
                n += len(s)
        return np.concatenate(pieces), np.concatenate(phases), np.asarray(starts)


def load(side: str) -> Side:
    """``side`` is "left" or "right"."""
    with (DATA / "gaitalytics_treadmill_ankle.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    t = np.array([float(r["t_s"]) for r in rows])
    ankle = np.array([float(r[f"{side}_ankle_deg"]) for r in rows])
    with (DATA / "gaitalytics_treadmill_events.csv").open() as fh:
        hs = [float(r["t_s"]) for r in csv.DictReader(fh) if r["side"] == side and r["event"] == "foot_strike"]
    hs_in = np.array([h for h in hs if t[0] <= h <= t[-1]])
    return Side(t=t, ankle_deg=ankle, heel_strikes=hs_in)
