"""Heel-strike and toe-off as the orthosis' two force-sensitive resistors give them.

An FSR under the calcaneus closes shortly after the true heel strike and opens at heel rise; one
under the hallux closes at forefoot contact and opens at toe-off (Sec. III-B). What the board
reports is the debounced threshold crossing: late by a latency with jitter (FSR threshold and
debounce, ~10 ± 5 ms; cf. Pappas et al. 2001 for FSR gait-event timing), sometimes missing (a
worn or shifted sensor), sometimes doubled (a bounce, or a scuff in swing). Miss and spurious
rates are configurable; the defaults are zero so the baseline experiment is clean.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SwitchTimeline", "FootSwitchModel"]

HEEL_OFF_FRAC = 0.32   # heel rise: end of the heel switch's contact (Perry 2010: ~31 %)
TOE_ON_FRAC = 0.08     # forefoot contact: the hallux switch closes (foot flat ~8–12 %)


@dataclass(frozen=True)
class SwitchTimeline:
    """One stride's switch intervals and reported events (absolute times, s)."""

    heel_closed: tuple[float, float] | None   # [close, open) of the heel switch, None if missed
    toe_closed: tuple[float, float] | None
    heel_strikes: tuple[float, ...]           # reported HS events (sorted)
    toe_offs: tuple[float, ...]


@dataclass(frozen=True)
class FootSwitchModel:
    latency_s: float = 0.010
    jitter_s: float = 0.005
    miss_rate: float = 0.0
    spurious_rate: float = 0.0

    def stride(self, rng: np.random.Generator, t_hs: float, duration: float, toe_off_frac: float) -> SwitchTimeline:
        """Draw the switch behaviour of the stride that starts (true heel strike) at t_hs.

        A fixed number of draws per stride, whatever the outcome, so that the random stream and
        thus every other stride stay the same when a rate changes.
        """
        d, j = self.draw(rng)
        return self.timeline(t_hs, duration, toe_off_frac, d, j)

    @staticmethod
    def draw(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """One stride's draws (6 uniforms, 2 normals): they do not depend on when the stride starts,
        so a batch can draw them ahead (orthosis_sim.stride_plan)."""
        return rng.random(6), rng.standard_normal(2)

    def timeline(self, t_hs: float, duration: float, toe_off_frac: float, d: np.ndarray,
                 j: np.ndarray) -> SwitchTimeline:
        """The switch intervals and reported events of a stride from its draws (:meth:`draw`)."""
        j0, j1 = j.tolist()
        lat_hs = max(0.0, self.latency_s + self.jitter_s * j0)
        lat_to = max(0.0, self.latency_s + self.jitter_s * j1)
        d0, d1, d2, d3, d4, d5 = d.tolist()
        t_to = t_hs + toe_off_frac * duration
        hs = t_hs + lat_hs
        to = t_to + lat_to
        heel_ok = d0 >= self.miss_rate
        toe_ok = d1 >= self.miss_rate
        heel = (hs, t_hs + HEEL_OFF_FRAC * duration) if heel_ok else None
        toe = (t_hs + TOE_ON_FRAC * duration, to) if toe_ok else None
        hss = [hs] if heel_ok else []
        tos = [to] if toe_ok else []
        if d2 < self.spurious_rate:  # a heel bounce somewhere in the stride
            hss.append(t_hs + d4 * duration)
        if d3 < self.spurious_rate:
            tos.append(t_hs + d5 * duration)
        return SwitchTimeline(heel, toe, tuple(sorted(hss)), tuple(sorted(tos)))
