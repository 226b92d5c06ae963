"""Per-segment RMS of the tracking error over one stride: the learner's only input.

The learner node and the in-process harness both feed every sample through a
:class:`StrideErrorAccumulator`, so both hand the learner the same numbers. The error is the raw
θ_d − θ_m of (2), or with ``deadband_deg`` the dead-banded Δθ of (3) (reading note 2,
docs/reading_notes.md; ``PI2AANConfig.cost_error``). That is the real-time frame: θ_d at the estimated
phase φ̂, sample by sample. :class:`NormalisedStrideErrors` gives the stride frame of reading note 19:
the completed stride time-normalised between its boundaries, θ_d at the normalised phase.
"""

from __future__ import annotations

import math

import numpy as np

from .impedance import deadband, segment_of
from .target import Target

__all__ = ["StrideErrorAccumulator", "NormalisedStrideErrors"]


class StrideErrorAccumulator:
    """Sums (θ_d − θ_m)² per phase segment j of [2πj/N, 2π(j+1)/N) (reading note 3).

    Plain-Python sums in sample order: deterministic and a microsecond per sample.
    A sample with a non-finite value is dropped and counted in :attr:`dropped`.
    """

    def __init__(self, N: int, deadband_deg: float | None = None) -> None:
        if int(N) != N or N < 1:
            raise ValueError(f"N = {N!r}: expected an integer >= 1")
        if deadband_deg is not None and not deadband_deg >= 0.0:
            raise ValueError(f"deadband_deg = {deadband_deg!r}: expected None (raw error) or a number >= 0")
        self.N = int(N)
        self.deadband_deg = None if deadband_deg is None else float(deadband_deg)
        self.dropped = 0
        self.reset()

    def reset(self) -> None:
        """Forget the samples of the current stride (the dropped count is kept)."""
        self._sumsq = [0.0] * self.N
        self._count = [0] * self.N

    def add(self, phi: float, theta_m_deg: float, theta_d_deg: float) -> bool:
        """Accumulate one sample; returns False (and counts it) if a value is NaN/inf."""
        if not (math.isfinite(phi) and math.isfinite(theta_m_deg) and math.isfinite(theta_d_deg)):
            self.dropped += 1
            return False
        j = segment_of(phi, self.N)
        e = theta_d_deg - theta_m_deg
        if self.deadband_deg is not None:
            e = float(deadband(e, self.deadband_deg))
        self._sumsq[j] += e * e
        self._count[j] += 1
        return True

    @property
    def counts(self) -> np.ndarray:
        """Samples per segment so far in this stride."""
        return np.asarray(self._count, dtype=int)

    def finish(self) -> np.ndarray:
        """(N,) RMS error per segment in deg, then :meth:`reset` for the next stride.

        A segment without samples is NaN: the caller must treat the stride as invalid.
        """
        out = segment_rms(self._sumsq, self._count)
        self.reset()
        return out


class NormalisedStrideErrors:
    """The stride frame (reading note 19): the stride's samples time-normalised between its boundaries.

    Sample i of a stride of n equally spaced samples is at the normalised phase 2π·i/n (the first
    sample is the stride's start, the next stride's first sample its end, as Sec. III-E segments and
    time-normalises strides at heel strikes); its error is θ_d(2π·i/n) − θ_m,i, raw or dead-banded as in
    :class:`StrideErrorAccumulator`, in the segment of 2π·i/n. The estimated phase plays no part but
    in where the stride starts and ends. Only θ_m is kept per sample, the rest is done once a stride.
    """

    def __init__(self, N: int, deadband_deg: float | None = None) -> None:
        self.N = int(N)
        self.deadband_deg = deadband_deg
        self._theta: list[float] = []

    def reset(self) -> None:
        self._theta = []

    def add(self, theta_m_deg: float) -> None:
        self._theta.append(theta_m_deg)

    def finish(self, target: Target) -> np.ndarray:
        """(N,) RMS error per segment in deg (NaN for a segment without samples), then reset."""
        n = len(self._theta)
        sumsq, count = [0.0] * self.N, [0] * self.N
        for i, theta_m in enumerate(self._theta):
            phase = 2.0 * math.pi * i / n
            e = target.target_at(phase) - theta_m
            if self.deadband_deg is not None:
                e = float(deadband(e, self.deadband_deg))
            j = segment_of(phase, self.N)
            sumsq[j] += e * e
            count[j] += 1
        self.reset()
        return segment_rms(sumsq, count)


def segment_rms(sumsq: list[float], count: list[int]) -> np.ndarray:
    """(N,) √(Σe²/n) per segment in deg; NaN where a segment has no samples (the stride is then invalid)."""
    return np.array([math.sqrt(s / c) if c > 0 else math.nan for s, c in zip(sumsq, count)], dtype=float)
