"""Convergence detection: is the phase estimate good enough to pace the controller?

Judged at each accepted heel strike, the only moment the true phase (0) is known:
the estimator is converged after ``required`` consecutive accepted heel strikes whose
phase error is within ``max_error`` and whose interval agrees with the oscillator
period 2*pi/omega within ``period_tolerance`` (relative), while the oscillators fit the
signal (the caller's ``fit_ok``: residual RMS over about a stride small against the
amplitude; the shape is learned, not only the phase at heel strike). It stops being converged when
``lose_after`` consecutive accepted heel strikes have an error above ``lose_error``
(>= ``max_error``: a hysteresis, so that the flag does not flicker) or a period outside
the tolerance (one bad heel strike, e.g. a stride much longer than its neighbours, is
not yet a loss), when the oscillator amplitude falls below its floor
(the person stopped walking) or when no heel strike was accepted for
``timeout_periods`` gait periods (a few missed heel strikes are tolerated).
"""

from __future__ import annotations

__all__ = ["ConvergenceMonitor"]


class ConvergenceMonitor:
    def __init__(self, required: int, max_error: float, period_tolerance: float, timeout_periods: float,
                 lose_after: int = 1, lose_error: float | None = None) -> None:
        self.required = required
        self.lose_error = max_error if lose_error is None else max(lose_error, max_error)
        self.lose_after = lose_after
        self.max_error = max_error
        self.period_tolerance = period_tolerance
        self.timeout_periods = timeout_periods
        self.reset()

    def reset(self) -> None:
        self.converged = False
        self.good = 0  #: consecutive good heel strikes
        self.bad = 0  #: consecutive bad heel strikes
        self._last_hs: float | None = None

    def heel_strike(self, t: float, error: float, interval: float | None, period: float, fit_ok: bool = True,
                    strides: int | None = None) -> None:
        """An accepted heel strike with its measured phase error and interval (None for the first).

        ``strides``: how many strides the interval spans, as the heel-strike timing judged it (k - 1
        missed heel strikes; 0: not known yet). Without it, k = round(interval / period) — which
        takes an oscillator locked at twice the gait frequency for missed heel strikes, so the
        estimator passes the timing's k."""
        self._last_hs = t
        ok_period = False
        if interval is not None:
            # A missed heel strike makes the interval ~2 periods: judge it per period.
            k = max(1, round(interval / period)) if strides is None else strides
            ok_period = k > 0 and abs(interval / k - period) <= self.period_tolerance * (interval / k)
        ok = abs(error) <= self.max_error and ok_period and fit_ok
        bad = abs(error) > self.lose_error or not ok_period
        self.good = self.good + 1 if ok else 0
        self.bad = self.bad + 1 if bad else 0
        if self.good >= self.required:
            self.converged = True
        elif self.bad >= self.lose_after:
            self.converged = False

    def sample(self, t: float, period: float, amplitude_ok: bool) -> None:
        """Per-sample checks: gait present, heel strikes still arriving."""
        if not amplitude_ok or (self._last_hs is not None and t - self._last_hs > self.timeout_periods * period):
            self.converged = False
            self.good = 0
            self.bad = 0
        elif self._last_hs is None:
            self.converged = False
