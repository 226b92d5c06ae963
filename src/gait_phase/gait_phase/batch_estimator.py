"""The phase estimator of N subjects at once: the per-sample arithmetic as numpy over subjects.

:class:`BatchPhaseEstimator` does what N :class:`~gait_phase.estimator.PhaseEstimator` objects do,
one :meth:`update` per sample for every subject. The per-sample work (the oscillator pool's Euler
step, the compensator's share of the pending correction, the residual's running mean, the timed
phase of ``heel_strike``/``hybrid``, the convergence monitor's per-sample checks, the wrap test of
the segmentation) is one numpy operation per quantity over the subjects, in the same floating-point
operations in the same order as the scalar code (sums over the harmonics column by column), so
subject j gives the same bits as its own estimator wherever numpy's sin/cos agree with libm's.
The rare work (a heel strike being judged, a new stride being judged) is done by subject j's own
PhaseEstimator, whose state is written from the arrays before and read back after: one
implementation of every rule, and no copy of it here.
"""

from __future__ import annotations

import math

import numpy as np

from .config import PhaseEstimatorConfig
from .estimator import _BELOW_ONE, TWO_PI, PhaseEstimator

__all__ = ["BatchPhaseEstimator", "BatchPhase"]


class BatchPhase:
    """One sample's estimate for every subject (arrays of length N), the fields of PhaseSample."""

    __slots__ = ("phi", "omega", "stride_index", "new_stride", "last_stride_valid", "converged")

    def __init__(self, phi, omega, stride_index, new_stride, last_stride_valid, converged) -> None:
        self.phi, self.omega, self.stride_index = phi, omega, stride_index
        self.new_stride, self.last_stride_valid, self.converged = new_stride, last_stride_valid, converged


class BatchPhaseEstimator:
    """N phase estimators with one configuration, stepped together (see the module docstring)."""

    def __init__(self, cfg: PhaseEstimatorConfig, n: int) -> None:
        self.cfg = cfg
        self.n = n
        self.est = [PhaseEstimator(cfg) for _ in range(n)]
        self.dt = cfg.dt
        self._timed = cfg.phase_source != "oscillator"
        self._hybrid = cfg.phase_source == "hybrid"
        h = cfg.harmonics
        self._i = np.arange(1, h + 1, dtype=float)
        self.phi_h = np.zeros((n, h))
        self.alpha = np.zeros((n, h))
        z = np.zeros
        self.phase, self.omega, self.amplitude, self.alpha0, self.error = z(n), z(n), z(n), z(n), z(n)
        self.offset, self.pending, self.f2, self.big_phi, self.osc_prev = z(n), z(n), z(n), z(n), z(n)
        self.theta_lo, self.theta_hi, self.stride_range, self.hs_turn = z(n), z(n), z(n), z(n)
        self.last, self.interval, self.median, self.last_hs = z(n), z(n), z(n), z(n)
        self.shape_learned = np.zeros(n, dtype=bool)
        self.converged = np.zeros(n, dtype=bool)
        self.good = np.zeros(n, dtype=np.int64)
        self.bad = np.zeros(n, dtype=np.int64)
        self.turns = np.zeros(n)
        self.index = np.zeros(n, dtype=np.int64)
        self.last_valid = np.zeros(n, dtype=bool)
        self.has_events = np.zeros(n, dtype=bool)
        self._started = False
        self._t = -math.inf

    # ---- inputs ----------------------------------------------------------------------
    def heel_strike(self, j: int, t: float) -> None:
        """Register a heel strike of subject j at time t (s), as PhaseEstimator.heel_strike."""
        self.est[j].heel_strike(t)
        self.has_events[j] = True

    def update(self, t: float, theta: np.ndarray) -> BatchPhase:
        """One sample of every subject's ankle angle (rad) at time t (s)."""
        if not math.isfinite(t):
            raise ValueError(f"update: t = {t!r}: expected a finite time in s")
        if not np.isfinite(theta).all():
            j = int(np.nonzero(~np.isfinite(theta))[0][0])
            raise ValueError(f"update: theta_rad of subject {j} = {theta[j]!r}: expected a finite angle in rad")
        if t <= self._t:
            raise ValueError(f"update: t = {t!r} is not after the previous sample t = {self._t!r}")
        if not self._started:  # the cold start: every subject's own estimator, then its state into the arrays
            self._started = True
            self._t = t
            samples = [e.update(t, float(x)) for e, x in zip(self.est, theta.tolist())]
            for j in range(self.n):
                self._pull(j)
            return BatchPhase(np.array([s.phi for s in samples]), self.omega.copy(), self.index.copy(),
                              np.array([s.new_stride for s in samples]), self.last_valid.copy(),
                              self.converged.copy())
        for j in np.nonzero(self.has_events)[0].tolist():
            self._push(j)
            self.est[j]._apply_events(t)
            self._pull(j)
        self._osc_step(theta)
        self._comp_step()
        return self._finish(t, theta)

    # ---- the per-sample arithmetic ------------------------------------------------------
    def _osc_step(self, theta: np.ndarray) -> None:
        """AdaptiveOscillatorPool.step over subjects (its operations in its order)."""
        c = self.cfg
        dt = self.dt
        phis, alphas = self.phi_h, self.alpha
        sin_phi = np.sin(phis)
        predicted = 0.0 + alphas[:, 0] * sin_phi[:, 0]  # 0.0 + x: a -0.0 becomes 0.0, as in the scalar sum
        for i in range(1, phis.shape[1]):
            predicted = predicted + alphas[:, i] * sin_phi[:, i]
        floor = c.amplitude_floor_rad
        f = theta - (self.alpha0 + predicted)
        g = f / np.where(self.amplitude > floor, self.amplitude, floor)
        omega = self.omega
        kphi = c.nu_phi * g
        ef = c.eta * f * dt
        cos_phi = np.cos(phis)
        d = (self._i * omega[:, None] + kphi[:, None] * cos_phi) * dt
        self.phi_h = np.remainder(phis + d, TWO_PI)
        a = alphas + ef[:, None] * sin_phi
        a = np.where(a < 0.0, 0.0, a)
        amp = 0.0 + a[:, 0]
        for i in range(1, a.shape[1]):
            amp = amp + a[:, i]
        self.alpha = a
        self.amplitude = amp
        self.alpha0 = self.alpha0 + ef
        self.phase = self.phase + d[:, 0]
        w = omega + c.nu_omega * g * cos_phi[:, 0] * dt
        lo, hi = TWO_PI * c.min_frequency_hz, TWO_PI * c.max_frequency_hz
        self.omega = np.where(w < lo, lo, np.where(w > hi, hi, w))
        self.error = f

    def _comp_step(self) -> None:
        """HeelStrikeCompensator.step for the subjects with a pending correction."""
        p = self.pending
        on = p != 0.0
        if not on.any():
            return
        comp = self.est[0].comp
        m = comp.max_step
        share = p * comp.fraction
        share = np.where(share > -m, share, -m)
        share = np.where(share < m, share, m)
        share = np.where((np.abs(p - share) < 1e-12) & (np.abs(p) <= m), p, share)
        share = np.where(on, share, 0.0)
        self.pending = np.where(on, p - share, p)
        self.offset = np.where(on, self.offset + share, self.offset)

    def _finish(self, t: float, theta: np.ndarray) -> BatchPhase:
        """The rest of PhaseEstimator.update after the oscillator and the compensator."""
        c = self.cfg
        dt = self.dt
        err = self.error
        f2 = err * err
        period = TWO_PI / self.omega
        self.f2 = self.f2 + (f2 - self.f2) * np.minimum(1.0, dt / period)
        osc_big_phi = self.phase + self.offset
        big_phi = osc_big_phi
        amplitude_ok = self.amplitude >= c.amplitude_floor_rad
        self.shape_learned &= amplitude_ok
        if self._timed:
            known = self.interval > 0.0
            if known.any():
                big_phi = np.where(known, self._timed_phase(t, osc_big_phi), osc_big_phi)
                self.theta_lo = np.where(known & (theta < self.theta_lo), theta, self.theta_lo)
                self.theta_hi = np.where(known & (theta > self.theta_hi), theta, self.theta_hi)
                span = self.theta_hi - self.theta_lo
                walking = np.where(self.stride_range >= span, self.stride_range, span) >= 2.0 * c.amplitude_floor_rad
                self._conv_sample(t, np.where(known, self.median, period), np.where(known, walking, amplitude_ok))
            else:
                self._conv_sample(t, period, amplitude_ok)
        else:
            self._conv_sample(t, period, amplitude_ok)
        self._t = t
        self.big_phi = big_phi
        self.osc_prev = osc_big_phi
        turns = np.floor(big_phi / TWO_PI)
        new = turns > self.turns
        for j in np.nonzero(new)[0].tolist():  # a new stride: judged by the subject's own segmenter
            seg = self.est[j].seg
            seg.update(t, float(big_phi[j]), bool(self.converged[j]))
            self.turns[j] = seg._turns
            self.index[j] = seg.index
            self.last_valid[j] = seg.last_valid
        phi = np.remainder(big_phi, TWO_PI)
        phi = np.where(phi >= TWO_PI, 0.0, phi)
        return BatchPhase(phi, self.omega, self.index.copy(), new, self.last_valid.copy(), self.converged.copy())

    def _timed_phase(self, t: float, osc_big_phi: np.ndarray) -> np.ndarray:
        """PhaseEstimator._timed_phase over subjects (meaningful where the timing is known)."""
        # NaN where the timing is not known yet: NaN arithmetic and comparisons are quiet
        frac = (t - self.last) / self.interval
        turn = TWO_PI * self.hs_turn
        early = TWO_PI * (self.hs_turn + np.where(0.0 > frac, 0.0, frac))
        if not self._hybrid:
            return np.where(frac < _BELOW_ONE, early, TWO_PI * (self.hs_turn + _BELOW_ONE))
        wait = TWO_PI * (np.floor(self.big_phi / TWO_PI) + _BELOW_ONE)
        step = TWO_PI * self.dt / self.interval
        osc_step = osc_big_phi - self.osc_prev
        step = np.where(np.abs(osc_step / step - 1.0) <= self.cfg.convergence_period_tolerance, osc_step, step)
        go_on = np.where(turn > self.big_phi, turn, self.big_phi) + step
        return np.where(frac < _BELOW_ONE, early, np.where(frac > self.cfg.heel_strike_timeout_periods, wait, go_on))

    def _conv_sample(self, t: float, period: np.ndarray, ok: np.ndarray) -> None:
        """ConvergenceMonitor.sample over subjects (last_hs NaN: no heel strike yet)."""
        timeout = self.est[0].conv.timeout_periods
        none = np.isnan(self.last_hs)
        lost = ~ok | (~none & (t - self.last_hs > timeout * period))
        self.converged &= ~(lost | none)
        self.good = np.where(lost, 0, self.good)
        self.bad = np.where(lost, 0, self.bad)

    # ---- subject j's own estimator <-> the arrays ---------------------------------------------
    def _push(self, j: int) -> None:
        """Write subject j's array state into its PhaseEstimator (before it judges heel strikes)."""
        e = self.est[j]
        osc, comp, conv = e.osc, e.comp, e.conv
        osc.phase = float(self.phase[j])
        osc._phi = self.phi_h[j].tolist()
        osc._alpha = self.alpha[j].tolist()
        osc._amplitude = float(self.amplitude[j])
        osc.omega, osc.alpha0, osc.error = float(self.omega[j]), float(self.alpha0[j]), float(self.error[j])
        comp.offset, comp.pending = float(self.offset[j]), float(self.pending[j])
        conv.converged, conv.good, conv.bad = bool(self.converged[j]), int(self.good[j]), int(self.bad[j])
        conv._last_hs = None if math.isnan(self.last_hs[j]) else float(self.last_hs[j])
        e._t, e._big_phi, e._osc_big_phi_prev = self._t, float(self.big_phi[j]), float(self.osc_prev[j])
        e._f2, e._shape_learned = float(self.f2[j]), bool(self.shape_learned[j])
        e._theta_lo, e._theta_hi = float(self.theta_lo[j]), float(self.theta_hi[j])
        e._stride_range, e._hs_turn = float(self.stride_range[j]), int(self.hs_turn[j])

    def _pull(self, j: int) -> None:
        """Read subject j's PhaseEstimator state back into the arrays."""
        e = self.est[j]
        osc, comp, conv, tm = e.osc, e.comp, e.conv, e.timing
        self.phase[j] = osc.phase
        self.phi_h[j] = osc._phi
        self.alpha[j] = osc._alpha
        self.amplitude[j], self.omega[j], self.alpha0[j], self.error[j] = (osc._amplitude, osc.omega, osc.alpha0,
                                                                          osc.error)
        self.offset[j], self.pending[j] = comp.offset, comp.pending
        self.converged[j], self.good[j], self.bad[j] = conv.converged, conv.good, conv.bad
        self.last_hs[j] = math.nan if conv._last_hs is None else conv._last_hs
        self.big_phi[j], self.osc_prev[j], self.f2[j] = e._big_phi, e._osc_big_phi_prev, e._f2
        self.shape_learned[j] = e._shape_learned
        self.theta_lo[j], self.theta_hi[j], self.stride_range[j] = e._theta_lo, e._theta_hi, e._stride_range
        self.hs_turn[j] = e._hs_turn
        self.last[j], self.interval[j], self.median[j] = tm.last, tm.interval, tm.median
        seg = e.seg
        self.turns[j] = math.inf if seg._turns is None else seg._turns
        self.index[j], self.last_valid[j] = seg.index, seg.last_valid
        self.has_events[j] = bool(e._events)
