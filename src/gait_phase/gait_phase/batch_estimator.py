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

from gait_common.row_sum import row_sum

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
        self._i = np.arange(1, h + 1, dtype=float)[:, None]
        # the harmonics' phases and amplitudes, one row per harmonic: a row is a contiguous subject vector
        self.phi_h = np.zeros((h, n))
        self.alpha = np.zeros((h, n))
        self._tmp = np.zeros((h, n))
        self._d = np.zeros((h, n))
        self._two_pi_dt = TWO_PI * self.dt  # TWO_PI * dt / interval, as the scalar code groups it
        self._omega_lo, self._omega_hi = TWO_PI * cfg.min_frequency_hz, TWO_PI * cfg.max_frequency_hz
        z = np.zeros
        self.phase, self.omega, self.amplitude, self.alpha0, self.error = z(n), z(n), z(n), z(n), z(n)
        self.offset, self.pending, self.f2, self.big_phi, self.osc_prev = z(n), z(n), z(n), z(n), z(n)
        self.theta_lo, self.theta_hi, self.stride_range, self.hs_turn = z(n), z(n), z(n), z(n)
        self.last, self.interval, self.median, self.last_hs = z(n), z(n), z(n), z(n)
        self.shape_learned = np.zeros(n, dtype=bool)
        self.converged = np.zeros(n, dtype=bool)
        self.good = np.zeros(n, dtype=np.int64)
        self.bad = np.zeros(n, dtype=np.int64)
        #: no sample lost the gait since the subject's heel strikes were last judged; where one did,
        #: ConvergenceMonitor.sample zeroed the counts (applied when they are next read, in _judge)
        self.kept = np.ones(n, dtype=bool)
        self.turns = np.zeros(n)
        self.index = np.zeros(n, dtype=np.int64)
        self.last_valid = np.zeros(n, dtype=bool)
        self.has_events = np.zeros(n, dtype=bool)
        self._all_known = False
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
        if np.count_nonzero(np.isfinite(theta)) != theta.size:  # count_nonzero: cheaper than .all()
            j = int(np.nonzero(~np.isfinite(theta))[0][0])
            raise ValueError(f"update: theta_rad of subject {j} = {theta[j]!r}: expected a finite angle in rad")
        if t <= self._t:
            raise ValueError(f"update: t = {t!r} is not after the previous sample t = {self._t!r}")
        if not self._started:  # the cold start: every subject's own estimator, then its state into the arrays
            self._started = True
            self._t = t
            samples = [e.update(t, float(x)) for e, x in zip(self.est, theta.tolist())]
            for j in range(self.n):
                self._pull_all(j)
            self._all_known = bool((self.interval > 0.0).all())
            return BatchPhase(np.array([s.phi for s in samples]), self.omega.copy(), self.index.copy(),
                              np.array([s.new_stride for s in samples]), self.last_valid.copy(),
                              self.converged.copy())
        if np.count_nonzero(self.has_events):
            for j in self.has_events.nonzero()[0].tolist():
                self._judge(j, t)
            self._all_known = np.count_nonzero(self.interval > 0.0) == self.n
        self._osc_step(theta)
        self._comp_step()
        return self._finish(t, theta)

    # ---- the per-sample arithmetic ------------------------------------------------------
    def _osc_step(self, theta: np.ndarray) -> None:
        """AdaptiveOscillatorPool.step over subjects (its operations in its order; in place)."""
        c = self.cfg
        dt = self.dt
        phis, alphas, tmp, d = self.phi_h, self.alpha, self._tmp, self._d
        sin_phi = np.sin(phis)
        np.multiply(alphas, sin_phi, out=tmp)
        predicted = row_sum(tmp)
        f = theta - (self.alpha0 + predicted)
        # amplitude if amplitude > floor else floor: fmax gives the floor for NaN too, as the comparison does
        g = f / np.fmax(self.amplitude, c.amplitude_floor_rad)
        omega = self.omega
        kphi = c.nu_phi * g
        ef = c.eta * f * dt
        cos_phi = np.cos(phis)
        np.multiply(self._i, omega, out=d)
        np.multiply(kphi, cos_phi, out=tmp)
        d += tmp
        d *= dt
        phis += d
        np.remainder(phis, TWO_PI, out=phis)
        np.multiply(ef, sin_phi, out=tmp)
        alphas += tmp
        np.copyto(alphas, 0.0, where=alphas < 0.0)  # 0.0 if a < 0.0 else a (a -0.0 or NaN stays)
        self.amplitude = row_sum(alphas)
        self.alpha0 += ef
        self.phase += d[0]
        w = omega + c.nu_omega * g * cos_phi[0] * dt
        # omega_min if w < omega_min else (omega_max if w > omega_max else w): the bounds are positive,
        # so maximum/minimum give these bits (a NaN passes through both ways)
        np.maximum(w, self._omega_lo, out=w)
        np.minimum(w, self._omega_hi, out=w)
        self.omega = w
        self.error = f

    def _comp_step(self) -> None:
        """HeelStrikeCompensator.step over subjects. A subject with nothing pending (±0) computes a share
        of that zero and adds it to its offset: the offset keeps its bits (it is never -0.0: it starts
        at +0.0 or a whole turn and only sums), and the pending zero stays zero."""
        p = self.pending
        if not np.count_nonzero(p):
            return
        m = self.est[0].comp.max_step
        share = p * self.est[0].comp.fraction
        np.maximum(share, -m, out=share)  # min(max(share, -m), m): the bounds are not zero, NaN passes
        np.minimum(share, m, out=share)
        snap = np.abs(p - share) < 1e-12
        snap &= np.abs(p) <= m
        np.copyto(share, p, where=snap)
        self.pending = p - share
        self.offset += share

    def _finish(self, t: float, theta: np.ndarray) -> BatchPhase:
        """The rest of PhaseEstimator.update after the oscillator and the compensator."""
        c = self.cfg
        dt = self.dt
        err = self.error
        period = TWO_PI / self.omega
        # min(1.0, x) is x if x < 1.0 else 1.0: fmin gives 1.0 for a NaN too
        self.f2 += (err * err - self.f2) * np.fmin(1.0, dt / period)
        osc_big_phi = self.phase + self.offset
        big_phi = osc_big_phi
        amplitude_ok = self.amplitude >= c.amplitude_floor_rad
        self.shape_learned &= amplitude_ok
        if self._timed and (self._all_known or np.count_nonzero(self.interval > 0.0)):
            big_phi = self._timed_finish(t, theta, osc_big_phi, period, amplitude_ok)
        else:
            self._conv_sample(t, period, amplitude_ok)
        self._t = t
        self.big_phi = big_phi
        self.osc_prev = osc_big_phi
        new = np.floor(big_phi / TWO_PI) > self.turns
        if np.count_nonzero(new):
            for j in new.nonzero()[0].tolist():  # a new stride: judged by the subject's own segmenter
                seg = self.est[j].seg
                seg.update(t, float(big_phi[j]), bool(self.converged[j]))
                self.turns[j] = seg._turns
                self.index[j] = seg.index
                self.last_valid[j] = seg.last_valid
        phi = np.remainder(big_phi, TWO_PI)
        np.copyto(phi, 0.0, where=phi >= TWO_PI)  # x % 2*pi rounds to 2*pi for a tiny negative x
        return BatchPhase(phi, self.omega, self.index.copy(), new, self.last_valid.copy(), self.converged.copy())

    def _timed_finish(self, t: float, theta: np.ndarray, osc_big_phi: np.ndarray, period: np.ndarray,
                      amplitude_ok: np.ndarray) -> np.ndarray:
        """The timed sources' Phi, angle range and convergence check where the timing is known."""
        floor2 = 2.0 * self.cfg.amplitude_floor_rad
        if self._all_known:  # the common case: no subject without the timing, no mask
            big_phi = self._timed_phase(t, osc_big_phi)
            np.copyto(self.theta_lo, theta, where=theta < self.theta_lo)
            np.copyto(self.theta_hi, theta, where=theta > self.theta_hi)
            # max(stride_range, span) >= floor2 (neither is NaN: both are differences of finite or ±inf angles)
            walking = self.stride_range >= floor2
            walking |= (self.theta_hi - self.theta_lo) >= floor2
            self._conv_sample(t, self.median, walking)
            return big_phi
        known = self.interval > 0.0
        big_phi = np.where(known, self._timed_phase(t, osc_big_phi), osc_big_phi)
        np.copyto(self.theta_lo, theta, where=known & (theta < self.theta_lo))
        np.copyto(self.theta_hi, theta, where=known & (theta > self.theta_hi))
        walking = self.stride_range >= floor2
        walking |= (self.theta_hi - self.theta_lo) >= floor2
        self._conv_sample(t, np.where(known, self.median, period), np.where(known, walking, amplitude_ok))
        return big_phi

    def _timed_phase(self, t: float, osc_big_phi: np.ndarray) -> np.ndarray:
        """PhaseEstimator._timed_phase over subjects (meaningful where the timing is known)."""
        # NaN where the timing is not known yet: NaN arithmetic and comparisons are quiet
        frac = (t - self.last) / self.interval
        # TWO_PI * (hs_turn + max(frac, 0.0)): maximum may turn a -0.0 into 0.0, which adds to the whole
        # number hs_turn (never -0.0) with the same bits
        early = np.maximum(frac, 0.0)
        early += self.hs_turn
        early *= TWO_PI
        on_time = frac < _BELOW_ONE
        if np.count_nonzero(on_time) == self.n:  # the next heel strike is not late for anyone: the rest is not needed
            return early
        if not self._hybrid:
            return np.where(on_time, early, TWO_PI * (self.hs_turn + _BELOW_ONE))
        wait = TWO_PI * (np.floor(self.big_phi / TWO_PI) + _BELOW_ONE)
        step = self._two_pi_dt / self.interval
        osc_step = osc_big_phi - self.osc_prev
        step = np.where(np.abs(osc_step / step - 1.0) <= self.cfg.convergence_period_tolerance, osc_step, step)
        turn = TWO_PI * self.hs_turn
        go_on = np.where(turn > self.big_phi, turn, self.big_phi) + step
        return np.where(on_time, early, np.where(frac > self.cfg.heel_strike_timeout_periods, wait, go_on))

    def _conv_sample(self, t: float, period: np.ndarray, ok: np.ndarray) -> None:
        """ConvergenceMonitor.sample over subjects (last_hs NaN: no heel strike yet). A subject is kept
        where the gait is present and the last heel strike within the timeout; converged needs it (and
        a subject without a heel strike is not converged anyway); the counts of a subject not kept are
        zeroed when next read (``kept``). Zeroing them before its first heel strike changes nothing."""
        late = (t - self.last_hs) > self.est[0].conv.timeout_periods * period  # False where last_hs is NaN
        keep = ok & ~late
        self.converged = self.converged & keep
        self.kept &= keep

    # ---- subject j's own estimator <-> the arrays ---------------------------------------------
    def _judge(self, j: int, t: float) -> None:
        """Subject j's registered heel strikes judged by its own PhaseEstimator (_apply_events): what
        that reads is written into it first, what it may change is read back after (all of the
        oscillator's and the compensator's state where it restarted them at a harmonic lock)."""
        e = self.est[j]
        osc, comp, conv = e.osc, e.comp, e.conv
        osc.phase, osc.omega = float(self.phase[j]), float(self.omega[j])
        osc._amplitude, osc.alpha0 = float(self.amplitude[j]), float(self.alpha0[j])
        comp.offset, comp.pending = float(self.offset[j]), float(self.pending[j])
        conv.converged = bool(self.converged[j])
        conv.good, conv.bad = (int(self.good[j]), int(self.bad[j])) if self.kept[j] else (0, 0)
        e._t, e._big_phi, e._f2 = self._t, float(self.big_phi[j]), float(self.f2[j])
        e._shape_learned = bool(self.shape_learned[j])
        e._theta_lo, e._theta_hi = float(self.theta_lo[j]), float(self.theta_hi[j])
        locks = e.counters.lock_resets
        e._apply_events(t)
        if e.counters.lock_resets != locks:
            self._pull_osc(j)
        self.pending[j] = comp.pending
        self.converged[j], self.good[j], self.bad[j] = conv.converged, conv.good, conv.bad
        self.kept[j] = True
        self.last_hs[j] = math.nan if conv._last_hs is None else conv._last_hs
        self.shape_learned[j] = e._shape_learned
        self.theta_lo[j], self.theta_hi[j], self.stride_range[j] = e._theta_lo, e._theta_hi, e._stride_range
        self.hs_turn[j] = e._hs_turn
        tm = e.timing
        self.last[j], self.interval[j], self.median[j] = tm.last, tm.interval, tm.median
        self.has_events[j] = bool(e._events)

    def _pull_osc(self, j: int) -> None:
        """Subject j's oscillator and compensator state from its PhaseEstimator."""
        osc = self.est[j].osc
        self.phase[j] = osc.phase
        self.phi_h[:, j] = osc._phi
        self.alpha[:, j] = osc._alpha
        self.amplitude[j], self.omega[j], self.alpha0[j], self.error[j] = (osc._amplitude, osc.omega, osc.alpha0,
                                                                          osc.error)
        self.offset[j], self.pending[j] = self.est[j].comp.offset, self.est[j].comp.pending

    def _pull_all(self, j: int) -> None:
        """All of subject j's PhaseEstimator state into the arrays (after its cold start)."""
        e = self.est[j]
        conv = e.conv
        self._pull_osc(j)
        self.converged[j], self.good[j], self.bad[j] = conv.converged, conv.good, conv.bad
        self.kept[j] = True
        self.last_hs[j] = math.nan if conv._last_hs is None else conv._last_hs
        self.big_phi[j], self.osc_prev[j], self.f2[j] = e._big_phi, e._osc_big_phi_prev, e._f2
        self.shape_learned[j] = e._shape_learned
        self.theta_lo[j], self.theta_hi[j], self.stride_range[j] = e._theta_lo, e._theta_hi, e._stride_range
        self.hs_turn[j] = e._hs_turn
        tm = e.timing
        self.last[j], self.interval[j], self.median[j] = tm.last, tm.interval, tm.median
        seg = e.seg
        self.turns[j] = math.inf if seg._turns is None else seg._turns
        self.index[j], self.last_valid[j] = seg.index, seg.last_valid
        self.has_events[j] = bool(e._events)

