"""What the phase estimate costs the learner: φ̂'s lag and jitter in the closed loop, and the floor of J.

The controller reads the target at its estimated phase φ̂ (reading note 18): a phase error δφ shifts
the reference by θ_d'·δφ, and in swing the target moves by degrees per percent of the cycle. This
module runs one subject through the protocol in process and measures, over the samples of the
assisting (T) bouts, against the simulation's true phase:

- the lag, mean of δφ = φ̂ − φ (wrapped), and the jitter, its SD, in % of the cycle;
- the reference floor: the RMS over the latter half of the cycle of θ_d(φ̂) − θ_d(φ + lag), the
  error that a person who follows the target perfectly in the frame the orthosis presents (the
  true phase shifted by the mean lag, reading note 17) would still show to the learner; raw and
  dead-banded, as the two readings of J (reading note 2) see it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pi2aan_controller.impedance import deadband

from .closed_loop import ClosedLoop, load_closed_loop_config, subject_seed
from .study import ROOT_CONFIG

__all__ = ["PhaseFloor", "measure_phase_floor"]

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class PhaseFloor:
    samples: int
    lag_pct: float              # mean of φ̂ − φ, % of the cycle (positive: φ̂ ahead)
    jitter_pct: float           # SD of φ̂ − φ, % of the cycle
    floor_raw_deg: float        # RMS over φ ≥ π of θ_d(φ̂) − θ_d(φ + lag)
    floor_deadband_deg: float   # the same, dead-banded by θ_db

    def text(self) -> str:
        return (f"phase estimate over {self.samples} T samples: lag {self.lag_pct:+.2f} %, "
                f"jitter {self.jitter_pct:.2f} % "
                f"of the cycle; reference floor over the latter half {self.floor_raw_deg:.2f} deg raw, "
                f"{self.floor_deadband_deg:.2f} deg dead-banded")


def measure_phase_floor(config_dir: str | Path = ROOT_CONFIG, profile: str = "short", seed: int = 1,
                        subject_index: int = 0, overrides: dict[str, dict] | None = None,
                        until: float | None = None) -> PhaseFloor:
    """Run subject ``subject_index`` of the population of ``seed`` and measure the phase floor."""
    over = {k: dict(v) for k, v in (overrides or {}).items()}
    over.setdefault("orthosis_sim", {}).update(subject_index=subject_index, population_seed=seed)
    cfg = load_closed_loop_config(config_dir, profile, seed + subject_index, overrides=over)
    dphi: list[float] = []
    ref_hat: list[float] = []
    true_phase: list[float] = []
    loop: ClosedLoop | None = None

    def on_sample(k, s, ps, cmd, bout) -> None:
        if bout is None or not bout.assist or not s.walking or loop is None or loop.impedance.target is None:
            return
        d = (ps.phi - s.true_phase + math.pi) % TWO_PI - math.pi
        dphi.append(d)
        ref_hat.append(math.degrees(cmd.theta_d_rad))
        true_phase.append(s.true_phase)

    loop = ClosedLoop(cfg, seed=subject_seed(seed, subject_index), on_sample=on_sample)
    loop.run(until=until)
    if not dphi:
        raise ValueError("measure_phase_floor: no assisted walking sample in the protocol")
    d = np.asarray(dphi) * (100.0 / TWO_PI)
    lag = float(np.mean(dphi))
    target = loop.impedance.target
    assert target is not None
    shifted = [(p + lag) % TWO_PI for p in true_phase]
    ref = np.asarray([target.target_at(p) for p in shifted])
    latter = np.asarray(shifted) >= math.pi
    e = (np.asarray(ref_hat) - ref)[latter]
    db = np.asarray(deadband(e, cfg.impedance.deadband_deg))
    return PhaseFloor(len(dphi), float(np.mean(d)), float(np.std(d)),
                      float(np.sqrt(np.mean(e * e))), float(np.sqrt(np.mean(db * db))))
