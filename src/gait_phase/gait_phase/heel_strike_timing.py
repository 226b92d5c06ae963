"""Heel-strike timing: the gait phase from the heel strikes alone, judged without the oscillator.

The phase since the last accepted heel strike is 2π·(t − t_hs)/T, with T the last normal
heel-strike interval. Every heel strike is judged against the running median of the normal
intervals (never against the oscillator, whose frequency can lock at a multiple of the gait's):

- sooner than ``refractory_fraction`` of the median after the last accepted one: spurious;
- an interval of k ≈ interval/median ≥ 2 medians: k − 1 heel strikes were missed; the heel strike is
  accepted, but the interval is not a stride and does not become T;
- once converged, a single heel strike whose phase error exceeds ``outlier_error`` (a bounce or a
  scuff in mid-stride) is ignored; a second consecutive one is accepted (the gait changed);
- otherwise a normal interval: it becomes T and enters the median.

Before the first normal interval the plausible range is 1/``max_frequency_hz`` …
1/``min_frequency_hz``. The timing is converged after ``required`` consecutive heel strikes whose
predicted phase error 2π·(1 − interval/(k·T)) is within ``max_error`` and whose period agrees with T
within ``period_tolerance``; losing it is as in :class:`~gait_phase.convergence.ConvergenceMonitor`
(the same monitor does it, fed with the timing's own error and period).
"""

from __future__ import annotations

import math
import statistics
from collections import deque
from dataclasses import dataclass

__all__ = ["HeelStrikeTiming", "TimingVerdict"]

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class TimingVerdict:
    """How the timing judged one heel strike."""

    accepted: bool
    reason: str  #: "accepted", "refractory", "outlier" or "stale"
    strides: int  #: strides the interval spans (1 normal, k >= 2 with k - 1 missed; 0 if unknown)
    interval: float | None  #: time since the previous accepted heel strike (s)
    error: float  #: the timing's phase error at this heel strike, 2π(1 − interval/(k·T)) (rad; 0 if unknown)
    expected: float  #: T the interval was judged against (s; nan before the first normal interval)


class HeelStrikeTiming:
    """The phase as the elapsed share of the expected stride, from the heel strikes alone."""

    def __init__(self, median_window: int, refractory_fraction: float, min_period: float, max_period: float,
                 outlier_error: float = math.pi) -> None:
        self.refractory_fraction = refractory_fraction
        self.outlier_error = outlier_error
        self.min_period = min_period
        self.max_period = max_period
        self._intervals: deque[float] = deque(maxlen=median_window)
        self.reset()

    def reset(self) -> None:
        self.last: float = math.nan  #: time of the last accepted heel strike (s)
        self.interval: float = math.nan  #: T, the last normal interval (s)
        self.median: float = math.nan  #: running median of the normal intervals (s)
        self._intervals.clear()
        self._outliers = 0

    @property
    def count(self) -> int:
        """Normal intervals in the running median."""
        return len(self._intervals)

    @property
    def known(self) -> bool:
        """Is there an interval to time the stride with?"""
        return self.interval > 0.0

    def judge(self, t_hs: float, converged: bool = False) -> TimingVerdict:
        """Accept or reject a heel strike at t_hs and update T and the median (``converged``: the outlier
        gate is on)."""
        if math.isnan(self.last):
            self.last = t_hs
            return TimingVerdict(True, "accepted", 0, None, 0.0, math.nan)
        interval = t_hs - self.last
        if interval < 0.0:
            return TimingVerdict(False, "stale", 0, interval, 0.0, self.interval)
        ref = self.median
        if math.isnan(ref):
            if interval < self.refractory_fraction * self.min_period:
                return TimingVerdict(False, "refractory", 0, interval, 0.0, self.interval)
            self.last = t_hs
            if interval > self.max_period:  # a pause or a missed heel strike: no stride yet
                return TimingVerdict(True, "accepted", 0, interval, 0.0, math.nan)
            self._add(interval)
            return TimingVerdict(True, "accepted", 1, interval, 0.0, math.nan)
        if interval < self.refractory_fraction * ref:
            return TimingVerdict(False, "refractory", 0, interval, 0.0, self.interval)
        k = max(1, round(interval / ref))
        expected = self.interval
        error = TWO_PI * (1.0 - interval / (k * expected))
        if converged and abs(error) > self.outlier_error and self._outliers == 0:
            self._outliers = 1
            return TimingVerdict(False, "outlier", k, interval, error, expected)
        self._outliers = 0
        self.last = t_hs
        if k == 1:
            self._add(interval)
        return TimingVerdict(True, "accepted", k, interval, error, expected)

    def _add(self, interval: float) -> None:
        self.interval = interval
        self._intervals.append(interval)
        # statistics.median: the same value as np.median for a handful of floats, far cheaper
        self.median = statistics.median(self._intervals)

    def fraction(self, t: float) -> float:
        """(t − t_hs)/T: the elapsed share of the stride, unbounded (≥ 1 once the heel strike is late)."""
        return (t - self.last) / self.interval
