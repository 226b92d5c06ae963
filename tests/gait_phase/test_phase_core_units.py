"""Unit tests of the gait_phase core pieces: config, oscillator, compensator, segmentation, convergence."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gait_common.config import ConfigError
from gait_phase import PhaseEstimatorConfig
from gait_phase.compensator import HeelStrikeCompensator, wrap_pi
from gait_phase.convergence import ConvergenceMonitor
from gait_phase.oscillator import AdaptiveOscillatorPool
from gait_phase.segmentation import StrideSegmenter

ROOT = Path(__file__).resolve().parents[2]
TWO_PI = 2.0 * math.pi


# ---- configuration ------------------------------------------------------------------------
def test_config_file_holds_the_defaults():
    assert PhaseEstimatorConfig.from_params_file(ROOT / "config" / "gait_phase.yaml") == PhaseEstimatorConfig()


@pytest.mark.parametrize("rate", [-1.0, 0.0, 1000.5])
def test_config_refuses_sample_rate_out_of_range(rate):
    with pytest.raises(ConfigError, match="sample_rate_hz"):
        PhaseEstimatorConfig(sample_rate_hz=rate)


def test_config_accepts_400_and_1000_hz():
    assert PhaseEstimatorConfig(sample_rate_hz=400.0).dt == 1.0 / 400.0
    assert PhaseEstimatorConfig(sample_rate_hz=1000.0).dt == 1.0 / 1000.0


def test_config_cross_field_rules_name_the_parameters():
    with pytest.raises(ConfigError, match="initial_frequency_hz"):
        PhaseEstimatorConfig(initial_frequency_hz=3.0)
    with pytest.raises(ConfigError, match="min_frequency_hz"):
        PhaseEstimatorConfig(min_frequency_hz=2.0, max_frequency_hz=1.0, initial_frequency_hz=1.5)
    with pytest.raises(ConfigError, match="sample_rate_hz"):
        PhaseEstimatorConfig(sample_rate_hz=20.0)  # 4 harmonics x 2.5 Hz needs >= 40 Hz
    with pytest.raises(ConfigError, match="min_median_strides"):
        PhaseEstimatorConfig(min_median_strides=10, median_window=5)


def test_config_refuses_integer_literal_for_a_float():
    with pytest.raises(ConfigError, match="nu_phi.*decimal point"):
        PhaseEstimatorConfig.from_mapping({"nu_phi": 10})


# ---- oscillator -----------------------------------------------------------------------
def _pool(n=2, **kw):
    args = dict(harmonics=n, nu_phi=10.0, nu_omega=8.0, eta=1.0, omega0=6.0, omega_min=1.0, omega_max=20.0,
                amplitude_floor=0.02)
    args.update(kw)
    return AdaptiveOscillatorPool(**args)


def test_oscillator_one_euler_step_worked_value():
    """Ronsse et al. (2011) dynamics, one forward-Euler step computed by hand."""
    p = _pool(2)
    p.phi = np.array([0.5, 1.2])
    p.phase = 0.5
    p.alpha = np.array([0.2, 0.05])
    p.alpha0 = 0.01
    dt = 0.01
    theta = 0.15
    f = theta - (0.01 + 0.2 * math.sin(0.5) + 0.05 * math.sin(1.2))
    s = 0.25
    exp_phi1 = 0.5 + (1 * 6.0 + 10.0 * f / s * math.cos(0.5)) * dt
    exp_phi2 = 1.2 + (2 * 6.0 + 10.0 * f / s * math.cos(1.2)) * dt
    exp_omega = 6.0 + 8.0 * f / s * math.cos(0.5) * dt
    exp_a1 = 0.2 + 1.0 * f * math.sin(0.5) * dt
    exp_a2 = 0.05 + 1.0 * f * math.sin(1.2) * dt
    exp_a0 = 0.01 + 1.0 * f * dt
    p.step(theta, dt)
    assert p.error == pytest.approx(f, rel=1e-12)
    assert p.phase == pytest.approx(exp_phi1, rel=1e-12)
    assert p.phi[1] == pytest.approx(exp_phi2, rel=1e-12)
    assert p.omega == pytest.approx(exp_omega, rel=1e-12)
    assert p.alpha == pytest.approx([exp_a1, exp_a2], rel=1e-12)
    assert p.alpha0 == pytest.approx(exp_a0, rel=1e-12)


def test_oscillator_learns_frequency_amplitude_and_offset_of_a_sinusoid():
    p = _pool(1, omega0=5.0)
    omega_true, dt = 6.0, 0.01
    for n in range(6000):
        t = n * dt
        p.step(0.05 + 0.2 * math.sin(omega_true * t + 1.0), dt)
    assert p.omega == pytest.approx(omega_true, rel=0.01)
    assert p.alpha[0] == pytest.approx(0.2, rel=0.05)
    assert p.alpha0 == pytest.approx(0.05, abs=0.01)


def test_oscillator_keeps_frequency_within_bounds():
    p = _pool(1, omega0=6.0, omega_min=5.0, omega_max=7.0, nu_omega=500.0)
    rng = np.random.default_rng(1)
    for _ in range(2000):
        p.step(float(rng.normal(0.0, 1.0)), 0.01)
        assert 5.0 <= p.omega <= 7.0


# ---- compensator ----------------------------------------------------------------------
def test_wrap_pi_worked_values():
    assert wrap_pi(0.0) == 0.0
    assert wrap_pi(3.0 * math.pi / 2.0) == pytest.approx(-math.pi / 2.0)
    assert wrap_pi(-3.0 * math.pi / 2.0) == pytest.approx(math.pi / 2.0)


def _comp(**kw):
    args = dict(max_step=0.01, time_constant=0.1, dt=0.01, refractory_fraction=0.5, outlier_error=0.8, gain=0.5)
    args.update(kw)
    return HeelStrikeCompensator(**args)


def test_compensator_measures_error_to_zero_at_heel_strike():
    c = _comp()
    out = c.measure(10.0, phi_at_hs=TWO_PI - 0.3, period=1.0, converged=False)
    assert out.accepted and out.error == pytest.approx(0.3)
    assert c.pending == pytest.approx(0.3)  # not converged: the whole error
    out = c.measure(11.0, phi_at_hs=0.2, period=1.0, converged=True)
    assert out.accepted and out.interval == pytest.approx(1.0)
    assert c.pending == pytest.approx(-0.1)  # converged: half of it replaces what was pending


@settings(max_examples=200, deadline=None)
@given(error=st.floats(-3.1, 3.1), max_step=st.floats(1e-3, 0.5), tau=st.floats(0.0, 1.0))
def test_compensator_removes_the_error_completely_and_never_faster_than_the_bound(error, max_step, tau):
    c = _comp(max_step=max_step, time_constant=tau)
    c.measure(0.0, phi_at_hs=-error, period=1.0, converged=False)
    total = 0.0
    for _ in range(100000):
        step = c.step()
        assert abs(step) <= max_step
        total += step
        if c.pending == 0.0:
            break
    assert c.pending == 0.0
    assert total == pytest.approx(wrap_pi(error), abs=1e-9)


def test_compensator_ignores_a_spurious_heel_strike_0p2_s_after_the_real_one():
    c = _comp()
    assert c.measure(10.0, 0.0, period=1.1, converged=True).accepted
    out = c.measure(10.2, 0.2 / 1.1 * TWO_PI, period=1.1, converged=True)
    assert not out.accepted and out.reason == "refractory"
    assert c.last_accepted == 10.0


def test_compensator_outlier_once_ignored_twice_accepted():
    c = _comp()
    c.measure(10.0, 0.0, period=1.0, converged=True)
    first = c.measure(11.0, 1.5, period=1.0, converged=True)
    assert not first.accepted and first.reason == "outlier"
    second = c.measure(12.0, 1.5, period=1.0, converged=True)
    assert second.accepted


# ---- segmentation ---------------------------------------------------------------------
def test_segmentation_counts_a_wrap_once_even_if_the_phase_steps_back():
    s = StrideSegmenter(median_window=5, min_median_strides=1, min_ratio=0.7, max_ratio=1.3)
    phases = [6.0, 6.2, TWO_PI + 0.01, 6.27, TWO_PI + 0.02, TWO_PI + 1.0]
    new = [s.update(0.01 * i, p, True) for i, p in enumerate(phases)]
    assert new == [False, False, True, False, False, False]
    assert s.index == 1


def test_segmentation_validity_follows_convergence_and_the_running_median():
    s = StrideSegmenter(median_window=5, min_median_strides=2, min_ratio=0.7, max_ratio=1.3)
    t = 0.0
    s.update(t, 0.5, False)  # partial first stride
    durations = [1.0, 1.0, 1.0, 1.0, 2.0, 1.0, 0.5]
    conv = [False, True, True, True, True, True, True]
    valid = []
    for k, (d, c) in enumerate(zip(durations, conv)):
        # stride k+1 starts at t: phase crosses 2*pi*(k+1)
        s.update(t, TWO_PI * (k + 1) + 0.01, c)
        valid.append(s.last_valid)
        t += d
    s.update(t, TWO_PI * (len(durations) + 1) + 0.01, True)
    valid.append(s.last_valid)
    # valid[i] judges stride i (the partial stride 0 first): strides 0,1 no median/unconverged,
    # 2 has only one past duration, 3 and 4 ok, 5 lasts 2 s (> 1.3 x median 1 s), 6 ok, 7 lasts 0.5 s.
    assert valid == [False, False, False, True, True, False, True, False]
    assert s.last_record.duration == pytest.approx(0.5)


@settings(max_examples=50, deadline=None)
@given(durations=st.lists(st.floats(0.5, 2.0), min_size=2, max_size=20), window=st.integers(1, 9))
def test_segmentation_median_is_numpys_median_of_the_window(durations, window):
    s = StrideSegmenter(median_window=window, min_median_strides=1, min_ratio=0.7, max_ratio=1.3)
    t = 0.0
    s.update(t, 0.5, True)
    s.update(t, TWO_PI + 0.01, True)  # the first complete stride starts here
    seen: list[float] = []  # the durations as the segmenter measured them (t - start)
    for k, d in enumerate(durations):
        t += d
        s.update(t, TWO_PI * (k + 2) + 0.01, True)
        past = seen[-window:]
        if past:  # compared with the running median of the strides before it
            assert s.last_record.median == float(np.median(past))
        else:
            assert math.isnan(s.last_record.median)
        seen.append(s.last_record.duration)


# ---- convergence ------------------------------------------------------------------------
def test_convergence_needs_consecutive_good_heel_strikes_and_tolerates_a_missed_one():
    m = ConvergenceMonitor(required=3, max_error=0.3, period_tolerance=0.1, timeout_periods=4.0, lose_after=2)
    m.heel_strike(0.0, 0.1, None, 1.0)
    m.heel_strike(1.0, 0.1, 1.0, 1.0)
    assert not m.converged
    m.heel_strike(2.0, 0.1, 1.0, 1.0)
    assert not m.converged  # the first one had no interval
    m.heel_strike(4.0, 0.1, 2.0, 1.0)  # one missed: interval of two periods
    assert m.converged
    m.heel_strike(5.0, 0.5, 1.0, 1.0)
    assert m.converged  # one bad heel strike is not a loss
    m.heel_strike(6.0, 0.5, 1.0, 1.0)
    assert not m.converged


def test_convergence_is_lost_without_heel_strikes_or_without_gait():
    m = ConvergenceMonitor(required=1, max_error=0.3, period_tolerance=0.1, timeout_periods=4.0)
    m.heel_strike(0.0, 0.0, 1.0, 1.0)
    m.sample(3.9, 1.0, True)
    assert m.converged
    m.sample(4.1, 1.0, True)
    assert not m.converged
    m.heel_strike(5.0, 0.0, 1.0, 1.0)
    assert m.converged
    m.sample(5.01, 1.0, False)
    assert not m.converged
