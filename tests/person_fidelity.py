"""Real against simulated walking, measured the same way (issue 26; docs/person_model.md, "Fidelity").

Shared by tests/orthosis_sim/test_person_fidelity.py and scripts/fit_person_variability.py:

- :func:`real_statistics` / :func:`acceptance_bands`: the real recording's gait-lab statistics and the
  band each simulated statistic must fall in, derived from the data alone (see acceptance_bands);
- :func:`phase_rms_real` / :func:`phase_rms_simulated`: the RMS phase error of the project's estimator
  (as configured in config/gait_phase.yaml) on the looped real strides and on the simulated person's
  open-loop walking, scored the same way: started at a heel strike, scored from the 21st stride on
  against the phase that the detected heel strikes define (the lab's events on the real side, the
  foot switches on the simulated side), those heel strikes being the estimator's input.
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import numpy as np
from real_walking import RATE_HZ, load

from gait_phase import PhaseEstimator, PhaseEstimatorConfig
from orthosis_sim.calibration import walk_unassisted
from orthosis_sim.gait_statistics import STATISTICS, GaitStatistics, bootstrap_bands, gait_statistics, normalise_strides
from orthosis_sim.human import Subject

ROOT = Path(__file__).resolve().parents[1]
SIDES = ("left", "right")
TWO_PI = 2.0 * math.pi
#: strides an estimator is given to converge before it is scored
WARMUP_STRIDES = 20
#: statistics that describe the walker's mean gait or cadence, not stride-to-stride variability
MEAN_GAIT = ("stride_time_s", "fundamental_amplitude_deg", "rom_deg")
#: scale-free statistics of the variability's structure (a population subject is judged on these)
STRUCTURE = ("sd_peak_at", "share_h1", "share_h5_10")


@cache
def real_rows(side: str) -> tuple[np.ndarray, np.ndarray]:
    s = load(side)
    return normalise_strides(s.t, s.ankle_deg, s.heel_strikes)


def real_statistics(side: str) -> GaitStatistics:
    return gait_statistics(*real_rows(side))


@cache
def acceptance_bands() -> dict[str, tuple[float, float]]:
    """Per statistic: the union over the two sides of [the 95 % stride bootstrap interval, widened to
    include the side's own estimate]. The bootstrap (2000 resamples of the 10 strides, seed 0) is the
    sampling uncertainty of a 10-stride recording; the union over sides is the left/right difference
    of one walker. Exception: where the SD peaks. The left side's SD is as high at heel strike as at
    push-off, so its bootstrap peak jumps between 3 % and 100 % and bounds nothing; that band is the
    right side's interval widened to include the left's estimate."""
    bands: dict[str, tuple[float, float]] = {}
    per_side = {side: (bootstrap_bands(*real_rows(side), resamples=2000, seed=0), real_statistics(side).as_dict())
                for side in SIDES}
    for k in STATISTICS:
        los, his = [], []
        for side in SIDES:
            if k == "sd_peak_at" and side == "left":
                los.append(per_side[side][1][k])
                his.append(per_side[side][1][k])
                continue
            b, point = per_side[side][0][k], per_side[side][1][k]
            los.append(min(b[0], point))
            his.append(max(b[1], point))
        bands[k] = (min(los), max(his))
    return bands


def _config() -> PhaseEstimatorConfig:
    return PhaseEstimatorConfig.from_params_file(ROOT / "config" / "gait_phase.yaml").replace(sample_rate_hz=RATE_HZ)


def _score(t: np.ndarray, angle_deg: np.ndarray, true_phase: np.ndarray, heel_strikes: np.ndarray,
           **estimator) -> float:
    """RMS of the wrapped phase error, percent of the cycle, from the 21st heel strike on."""
    est = PhaseEstimator(_config().replace(**estimator))
    hs = list(heel_strikes)
    j = 0
    phi = np.empty(t.size)
    rad = np.radians(angle_deg)
    for i in range(t.size):
        while j < len(hs) and hs[j] <= t[i] + 1e-9:
            est.heel_strike(hs[j])
            j += 1
        phi[i] = est.update(float(t[i]), float(rad[i])).phi
    scored = t >= heel_strikes[WARMUP_STRIDES] - 1e-9
    e = (phi - true_phase + math.pi) % TWO_PI - math.pi
    return float(100.0 * np.sqrt(np.mean(e[scored] ** 2)) / TWO_PI)


def phase_rms_real(side: str, phase_source: str, repeats: int = 10) -> float:
    """The estimator on the side's 10 strides looped ``repeats`` times end to end at heel strikes."""
    angle, phase, starts = load(side).looped(repeats)
    t = (np.arange(angle.size) + 1) / RATE_HZ
    return _score(t, angle, phase, t[starts], phase_source=phase_source)


def event_phase(t: np.ndarray, heel_strikes: np.ndarray) -> np.ndarray:
    """2π·(t − t_hs,k)/(t_hs,k+1 − t_hs,k) between consecutive heel strikes (NaN outside them): the
    phase as the real recording's events define it."""
    k = np.searchsorted(heel_strikes, t, side="right") - 1
    ok = (k >= 0) & (k < heel_strikes.size - 1)
    kk = np.clip(k, 0, heel_strikes.size - 2)
    phase = TWO_PI * (t - heel_strikes[kk]) / (heel_strikes[kk + 1] - heel_strikes[kk])
    return np.where(ok, phase, np.nan)


def phase_rms_simulated(subject: Subject | None, phase_source: str, seconds: float = 120.0, seed: int = 1) -> float:
    """The estimator on the person's open-loop walking, treated as the real recording is: the heel
    strikes are the detected ones (the foot switches, as the lab's events on the real side), the
    phase is defined between them, and the estimator starts at one. (Started mid-stride, the
    estimator on this branch can lock at half the gait frequency for tens of strides — an estimator
    defect of issue 26, item 2, not a property of the walker.)"""
    t, angle, _, hs = walk_unassisted(subject, seconds=seconds, seed=seed)
    k, m = int(np.searchsorted(t, hs[0])), int(np.searchsorted(t, hs[-1]))
    return _score(t[k:m], angle[k:m], event_phase(t[k:m], hs), hs, phase_source=phase_source)
