"""The gait-phase estimator of Sec. II-A: oscillator pool + heel-strike compensation + strides.

With ``phase_source: oscillator`` (the paper) phi = (phi_1 + offset) mod 2*pi, where phi_1 is the
phase of the fundamental oscillator fed with the measured ankle angle and the offset is the
compensator's smoothly applied heel-strike correction; with ``heel_strike`` or ``hybrid`` phi is the
heel-strike timing (:mod:`gait_phase.heel_strike_timing`), judged and converged without the
oscillator, which ``hybrid`` uses only across a missed heel strike.
One :meth:`PhaseEstimator.update` per sample, in stamp order;
heel strikes are registered with :meth:`PhaseEstimator.heel_strike` and applied at the
first update whose stamp is at or after them. No clock, no randomness: the same calls
give bit-identical samples.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

from .compensator import HeelStrikeCompensator, HeelStrikeOutcome
from .config import PhaseEstimatorConfig
from .convergence import ConvergenceMonitor
from .heel_strike_timing import HeelStrikeTiming
from .oscillator import AdaptiveOscillatorPool
from .segmentation import StrideSegmenter

__all__ = ["PhaseEstimator", "PhaseSample", "EstimatorCounters", "stamp_to_seconds"]

TWO_PI = 2.0 * math.pi
_BELOW_ONE = 1.0 - 1e-9


@dataclass(slots=True)
class PhaseSample:
    """The estimate at one sample (the payload of /gait/phase)."""

    phi: float  #: gait phase in [0, 2*pi), 0 at heel strike (rad)
    omega: float  #: gait frequency (rad/s)
    stride_index: int  #: k, the stride this sample belongs to
    new_stride: bool  #: this is the first sample of stride k (k >= 1)
    last_stride_valid: bool  #: stride k-1 was a valid roll-out
    converged: bool


@dataclass
class EstimatorCounters:
    """Event counts for diagnostics."""

    heel_strikes: int = 0
    accepted: int = 0
    refractory: int = 0
    outlier: int = 0
    stale: int = 0
    lock_resets: int = 0  #: oscillator restarts after a lock at a multiple of the gait frequency


class PhaseEstimator:
    """Adaptive-oscillator gait-phase estimator with heel-strike correction and stride segmentation."""

    def __init__(self, cfg: PhaseEstimatorConfig) -> None:
        self.cfg = cfg
        self.dt = cfg.dt
        self.osc = AdaptiveOscillatorPool(
            harmonics=cfg.harmonics,
            nu_phi=cfg.nu_phi,
            nu_omega=cfg.nu_omega,
            eta=cfg.eta,
            omega0=TWO_PI * cfg.initial_frequency_hz,
            omega_min=TWO_PI * cfg.min_frequency_hz,
            omega_max=TWO_PI * cfg.max_frequency_hz,
            amplitude_floor=cfg.amplitude_floor_rad,
        )
        self.comp = HeelStrikeCompensator(
            max_step=cfg.max_correction_per_sample_rad,
            time_constant=cfg.correction_time_s,
            dt=self.dt,
            refractory_fraction=cfg.refractory_fraction,
            outlier_error=cfg.outlier_phase_error_rad,
            gain=cfg.correction_gain,
        )
        self.conv = ConvergenceMonitor(
            required=cfg.convergence_heel_strikes,
            max_error=cfg.convergence_phase_error_rad,
            period_tolerance=cfg.convergence_period_tolerance,
            timeout_periods=cfg.heel_strike_timeout_periods,
            lose_after=cfg.divergence_heel_strikes,
            lose_error=cfg.divergence_phase_error_rad,
        )
        self.seg = StrideSegmenter(cfg.median_window, cfg.min_median_strides, cfg.stride_min_ratio,
                                   cfg.stride_max_ratio)
        self.timing = HeelStrikeTiming(cfg.median_window, cfg.refractory_fraction, 1.0 / cfg.max_frequency_hz,
                                       1.0 / cfg.min_frequency_hz, cfg.outlier_phase_error_rad)
        self._timed = cfg.phase_source != "oscillator"
        self._hybrid = cfg.phase_source == "hybrid"
        self.reset()

    def reset(self) -> None:
        """Back to a cold start (no samples, no events)."""
        self.osc.reset()
        self.comp.reset()
        self.conv.reset()
        self.seg.reset()
        self._events: list[float] = []
        self._t: float | None = None
        self._big_phi = 0.0
        self._osc_big_phi_prev = 0.0
        self._f2 = math.inf  #: running mean of the squared oscillator residual over about a period (rad^2)
        self.last_outcome: HeelStrikeOutcome | None = None
        self.timing.reset()
        self._hs_turn = 0             #: whole turns of Phi at the last accepted heel strike (timed sources)
        self._shape_learned = False   #: the fit check held once since the last (re)start of the oscillators
        self._lock_count = 0          #: consecutive heel strikes with the oscillator at a multiple of the gait
        self._theta_lo = math.inf     #: lowest and highest angle since the last accepted heel strike (rad)
        self._theta_hi = -math.inf
        self._stride_range = 0.0      #: range of the angle over the last stride: walking for the timed sources
        self.counters = EstimatorCounters()
        self.last_sample: PhaseSample | None = None

    # ---- inputs ----------------------------------------------------------------------
    def heel_strike(self, t: float) -> None:
        """Register a heel strike at time t (s); it is applied at the first update with stamp >= t."""
        if not math.isfinite(t):
            raise ValueError(f"heel_strike: t = {t!r}: expected a finite time in s")
        bisect.insort(self._events, t)

    def update(self, t: float, theta_rad: float) -> PhaseSample:
        """One sample of the ankle angle theta_rad (rad) at time t (s), strictly after the previous one."""
        if not math.isfinite(t):
            raise ValueError(f"update: t = {t!r}: expected a finite time in s")
        if not math.isfinite(theta_rad):
            raise ValueError(f"update: theta_rad = {theta_rad!r}: expected a finite angle in rad")
        if self._t is not None and t <= self._t:
            raise ValueError(f"update: t = {t!r} is not after the previous sample t = {self._t!r}")
        first = self._t is None
        osc = self.osc
        if first:
            osc.reset(theta0=theta_rad)
        elif self._events:
            self._apply_events(t)
        osc.step(theta_rad, self.dt)
        if first:
            self._apply_events(t)
        comp = self.comp
        if comp.pending != 0.0:
            comp.step()
        err = osc.error
        f2 = err * err
        period = TWO_PI / osc.omega
        self._f2 = f2 if first else self._f2 + (f2 - self._f2) * min(1.0, self.dt / period)
        osc_big_phi = osc.phase + comp.offset
        big_phi = osc_big_phi
        timing = self.timing
        amplitude_ok = osc.amplitude >= self.cfg.amplitude_floor_rad
        if not amplitude_ok:
            self._shape_learned = False
        if self._timed and timing.known:
            big_phi = self._timed_phase(t, osc_big_phi)
            if theta_rad < self._theta_lo:
                self._theta_lo = theta_rad
            if theta_rad > self._theta_hi:
                self._theta_hi = theta_rad
            # walking, not a tapping foot: the ankle moved over the last stride (as much as the oscillators'
            # amplitude floor asks, but measured on the angle, so that a bad oscillator cannot stop it)
            walking = max(self._stride_range, self._theta_hi - self._theta_lo) >= 2.0 * self.cfg.amplitude_floor_rad
            self.conv.sample(t, timing.median, walking)
        else:
            self.conv.sample(t, period, amplitude_ok)
        self._t = t
        self._big_phi = big_phi
        self._osc_big_phi_prev = osc_big_phi
        seg = self.seg
        new = seg.update(t, big_phi, self.conv.converged)
        phi = big_phi % TWO_PI
        if phi >= TWO_PI:  # x % 2*pi rounds to 2*pi for a tiny negative x
            phi = 0.0
        sample = PhaseSample(phi, osc.omega, seg.index, new, seg.last_valid, self.conv.converged)
        self.last_sample = sample
        return sample

    def _timed_phase(self, t: float, osc_big_phi: float) -> float:
        """Phi from the heel-strike timing: whole turns at the last heel strike plus the elapsed share
        of the stride. While the next heel strike is late, 'heel_strike' holds Phi just below the next
        turn (a missed one then makes a long stride that the segmentation marks invalid); 'hybrid'
        goes on at the oscillator's pace, or at the timing's own if the oscillator disagrees with it, and
        after ``heel_strike_timeout_periods`` without a heel strike waits below the next turn."""
        frac = self.timing.fraction(t)
        if frac < _BELOW_ONE:
            return TWO_PI * (self._hs_turn + max(frac, 0.0))
        if not self._hybrid:
            return TWO_PI * (self._hs_turn + _BELOW_ONE)
        if frac > self.cfg.heel_strike_timeout_periods:
            # no heel strike for the timeout: the person stopped; wait just below the next turn, where
            # walking will start again (as 'heel_strike' waits)
            return TWO_PI * (math.floor(self._big_phi / TWO_PI) + _BELOW_ONE)
        step = TWO_PI * self.dt / self.timing.interval
        osc_step = osc_big_phi - self._osc_big_phi_prev
        if abs(osc_step / step - 1.0) <= self.cfg.convergence_period_tolerance:
            step = osc_step
        return max(self._big_phi, TWO_PI * self._hs_turn) + step

    def _apply_events(self, t: float) -> None:
        """Judge and apply every registered heel strike with stamp <= t."""
        while self._events and self._events[0] <= t:
            t_hs = self._events.pop(0)
            self.counters.heel_strikes += 1
            verdict = self.timing.judge(t_hs, self._timed and self.conv.converged)
            if not verdict.accepted:
                setattr(self.counters, verdict.reason, getattr(self.counters, verdict.reason) + 1)
                self.last_outcome = HeelStrikeOutcome(False, math.nan, verdict.reason, verdict.interval)
                continue
            # Phase at the event, extrapolated from the last sample at the current frequency.
            last = t_hs if self._t is None else self._t
            phi_hs = self.osc.phase + self.comp.offset + self.osc.omega * (t_hs - last)
            ref = self.timing.median if self.timing.known else self.period
            outcome = self.comp.measure(t_hs, phi_hs, ref, self.conv.converged and not self._timed)
            setattr(self.counters, outcome.reason, getattr(self.counters, outcome.reason) + 1)
            self.last_outcome = outcome
            if self.fit_residual <= self.cfg.convergence_fit_tolerance:
                self._shape_learned = True
            if self._timed:
                self._stride_range = self._theta_hi - self._theta_lo
                self._theta_lo, self._theta_hi = math.inf, -math.inf
                self.conv.heel_strike(t_hs, verdict.error, verdict.interval, verdict.expected, True, verdict.strides)
                self._hs_turn = round(self._big_phi / TWO_PI) if self._t is not None else 0
            elif outcome.accepted:
                self.conv.heel_strike(t_hs, outcome.error, outcome.interval, self.period, self.fit_ok,
                                      verdict.strides)
            if verdict.strides == 1:
                self._check_lock(t_hs)

    def _check_lock(self, t_hs: float) -> None:
        """Restart the oscillators at the median heel-strike interval if they run at a multiple of the
        gait frequency (after a break: twice it) at two heel strikes in a row; Phi keeps its whole turn."""
        if self.timing.count < self.cfg.min_median_strides:
            return
        ratio = self.period / self.timing.median
        lim = self.cfg.harmonic_lock_ratio
        self._lock_count = self._lock_count + 1 if (ratio > lim or ratio * lim < 1.0) else 0
        if self._lock_count < 2:
            return
        self._lock_count = 0
        self.counters.lock_resets += 1
        turn = round((self.osc.phase + self.comp.offset) / TWO_PI)
        self.osc.reset(theta0=self.osc.alpha0)
        self.osc.omega = min(max(TWO_PI / self.timing.median, self.osc.omega_min), self.osc.omega_max)
        self.comp.reset()
        self.comp.offset = TWO_PI * turn  # phi = 0 at this heel strike, on the same stride count
        self.comp.last_accepted = t_hs
        self._shape_learned = False
        if not self._timed:
            self.conv.reset()

    # ---- read-outs -----------------------------------------------------------------------
    @property
    def period(self) -> float:
        """Current gait period estimate 2*pi/omega (s)."""
        return TWO_PI / self.osc.omega

    @property
    def fit_residual(self) -> float:
        """RMS oscillator residual over about the last period, relative to the summed amplitude."""
        return math.sqrt(self._f2) / max(self.osc.amplitude, self.cfg.amplitude_floor_rad)

    @property
    def fit_ok(self) -> bool:
        """Have the oscillators learned the shape? The residual bound is checked until it first holds
        after a (re)start: afterwards a larger residual is stride-to-stride variability, not an unknown
        shape (docs/gait_phase.md, "The fit check")."""
        return self._shape_learned or self.fit_residual <= self.cfg.convergence_fit_tolerance

    @property
    def converged(self) -> bool:
        return self.conv.converged

    @property
    def last_heel_strike_error(self) -> float:
        """Phase error measured at the last accepted heel strike (rad; nan before the first)."""
        return self.comp.last_error


def stamp_to_seconds(sec: int, nanosec: int) -> float:
    """A ROS time stamp as float seconds, the one conversion the node and the in-process harness share.

    Same arithmetic as ``gait_common.messages.stamp_s`` (integer nanoseconds times 1e-9).
    """
    return (int(sec) * 1_000_000_000 + int(nanosec)) * 1e-9
