"""Configuration of the phase estimator: oscillator gains, heel-strike correction, strides.

One dataclass for the whole estimator, so that the node, the in-process harness and
``config/gait_phase.yaml`` name every value once. The defaults are tuned for a
treadmill gait of about 1 Hz sampled at 100 Hz; the paper gives no values (its
Sec. II-A refers to [41]–[43] for the method).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from gait_common.config import Config, ConfigError, param

__all__ = ["PhaseEstimatorConfig"]


@dataclass(frozen=True)
class PhaseEstimatorConfig(Config):
    """Everything :class:`gait_phase.estimator.PhaseEstimator` needs."""

    node_name: ClassVar[str] = "phase_estimator"

    # ---- sampling ---------------------------------------------------------------------
    sample_rate_hz: float = param(100.0, lo=0.0, hi=1000.0, lo_open=True, unit="Hz",
                                  doc="rate of /orthosis/joint_states; the oscillators integrate with step 1/rate")

    # ---- adaptive oscillator pool (Ronsse et al. 2011, ref. [42] of the paper) --------------
    harmonics: int = param(5, lo=1, hi=10, doc="number of oscillators (harmonics i = 1..n of the gait frequency)")
    nu_phi: float = param(10.0, lo=0.0, hi=1000.0, lo_open=True, unit="1/s",
                          doc="phase coupling gain of each oscillator")
    nu_omega: float = param(8.0, lo=0.0, hi=1000.0, lo_open=True, unit="rad/s^2",
                            doc="frequency learning gain")
    eta: float = param(1.0, lo=0.0, hi=1000.0, lo_open=True, unit="1/s",
                       doc="amplitude and offset learning gain")
    initial_frequency_hz: float = param(0.9, lo=0.05, hi=5.0, unit="Hz", doc="oscillator frequency at (re)start")
    min_frequency_hz: float = param(0.3, lo=0.01, hi=5.0, unit="Hz", doc="lowest frequency the oscillator may learn")
    max_frequency_hz: float = param(2.5, lo=0.05, hi=10.0, unit="Hz", doc="highest frequency the oscillator may learn")
    amplitude_floor_rad: float = param(0.02, lo=0.0, hi=1.0, lo_open=True, unit="rad",
                                       doc="floor of the summed oscillator amplitude; below it the gait counts "
                                           "as absent")

    # ---- heel-strike phase-error compensator (ref. [43] of the paper) ------------------
    max_correction_per_sample_rad: float = param(0.01, lo=0.0, hi=0.5, lo_open=True, unit="rad",
                                                 doc="largest phase correction applied in one sample "
                                                     "(bounds the jump in phi)")
    correction_time_s: float = param(0.1, lo=0.0, hi=10.0, unit="s",
                                     doc="time constant with which a measured heel-strike phase error is removed "
                                         "(0 = rate limit only)")
    phase_source: str = param("hybrid", choices=("oscillator", "heel_strike", "hybrid"),
                              doc="what phi is: 'oscillator', the oscillator's phase with the heel-strike correction "
                                  "(the paper, Sec. II-A); 'heel_strike', the time since the last accepted heel "
                                  "strike over the last normal heel-strike interval, held below 2*pi while a heel "
                                  "strike is late; 'hybrid', the same timing, continued at the oscillator's pace "
                                  "across a missed heel strike (docs/gait_phase.md)")
    harmonic_lock_ratio: float = param(1.5, lo=1.05, hi=10.0, unit="1",
                                       doc="the oscillator counts as locked at a multiple of the gait frequency "
                                           "when its period differs from the median heel-strike interval by more "
                                           "than this factor at two heel strikes in a row; it is then restarted at "
                                           "the median interval")
    correction_gain: float = param(0.3, lo=0.0, hi=1.0, lo_open=True, unit="1",
                                   doc="once converged, the fraction of a heel strike's phase error that is corrected "
                                       "(the oscillator itself removes stride-to-stride jitter; 1 = all of it)")
    refractory_fraction: float = param(0.5, lo=0.0, hi=0.95, unit="1",
                                       doc="a heel strike closer than this fraction of the gait period to the last "
                                           "accepted one is spurious")
    outlier_phase_error_rad: float = param(0.8, lo=0.0, hi=math.pi, lo_open=True, unit="rad",
                                           doc="once converged, a single heel strike whose phase error exceeds this "
                                               "is ignored")

    # ---- convergence -----------------------------------------------------------------
    convergence_heel_strikes: int = param(2, lo=1, hi=50,
                                          doc="consecutive heel strikes within the tolerances below that make the "
                                              "estimator converged")
    divergence_heel_strikes: int = param(2, lo=1, hi=50,
                                         doc="consecutive heel strikes outside the tolerances below that end "
                                             "convergence")
    convergence_phase_error_rad: float = param(0.2, lo=0.0, hi=math.pi, lo_open=True, unit="rad",
                                               doc="largest phase error at a heel strike that counts towards "
                                                   "convergence")
    divergence_phase_error_rad: float = param(0.35, lo=0.0, hi=math.pi, lo_open=True, unit="rad",
                                              doc="smallest phase error at a heel strike that counts towards losing "
                                                  "convergence (at least convergence_phase_error_rad)")
    convergence_fit_tolerance: float = param(0.1, lo=0.0, hi=10.0, lo_open=True, unit="1",
                                             doc="largest RMS oscillator residual over a period, relative to the "
                                                 "summed amplitude, at which the oscillators have learned the "
                                                 "shape; checked until it first holds after a (re)start")
    convergence_period_tolerance: float = param(0.1, lo=0.0, hi=1.0, lo_open=True, unit="1",
                                                doc="largest relative difference between 2*pi/omega and the "
                                                    "heel-strike interval")
    heel_strike_timeout_periods: float = param(4.0, lo=1.0, hi=100.0, unit="1",
                                               doc="convergence is lost after this many gait periods without an "
                                                   "accepted heel strike")

    # ---- stride segmentation ----------------------------------------------------------
    median_window: int = param(9, lo=1, hi=200, doc="number of past stride durations in the running median")
    min_median_strides: int = param(3, lo=1, hi=200, doc="past strides needed before any stride can be valid")
    stride_min_ratio: float = param(0.7, lo=0.0, hi=1.0, lo_open=True, unit="1",
                                    doc="a valid stride lasts at least this fraction of the running median")
    stride_max_ratio: float = param(1.3, lo=1.0, hi=10.0, unit="1",
                                    doc="a valid stride lasts at most this multiple of the running median")

    def check(self) -> None:
        if not self.min_frequency_hz < self.max_frequency_hz:
            raise ConfigError(
                f"parameter 'min_frequency_hz' = {self.min_frequency_hz!r} must be below "
                f"'max_frequency_hz' = {self.max_frequency_hz!r}"
            )
        if not self.min_frequency_hz <= self.initial_frequency_hz <= self.max_frequency_hz:
            raise ConfigError(
                f"parameter 'initial_frequency_hz' = {self.initial_frequency_hz!r}: expected in "
                f"[min_frequency_hz, max_frequency_hz] = [{self.min_frequency_hz}, {self.max_frequency_hz}]"
            )
        if self.divergence_phase_error_rad < self.convergence_phase_error_rad:
            raise ConfigError(
                f"parameter 'divergence_phase_error_rad' = {self.divergence_phase_error_rad!r}: expected at least "
                f"'convergence_phase_error_rad' = {self.convergence_phase_error_rad!r}"
            )
        if self.min_median_strides > self.median_window:
            raise ConfigError(
                f"parameter 'min_median_strides' = {self.min_median_strides!r}: expected at most "
                f"'median_window' = {self.median_window!r}"
            )
        need = 4.0 * self.harmonics * self.max_frequency_hz
        if self.sample_rate_hz < need:
            raise ConfigError(
                f"parameter 'sample_rate_hz' = {self.sample_rate_hz!r}: expected at least 4 samples per period of the "
                f"highest harmonic ('harmonics' x 'max_frequency_hz'), i.e. sample_rate_hz >= {need}"
            )

    @property
    def dt(self) -> float:
        """Fixed integration step (s)."""
        return 1.0 / self.sample_rate_hz
