"""Behaviour of PhaseEstimator as a whole: input checks, determinism, bounded corrections, events."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gait_phase_synth import run_estimator, walk
from hypothesis import given, settings
from hypothesis import strategies as st

from gait_phase import PhaseEstimator, PhaseEstimatorConfig, PhaseSample, stamp_to_seconds

TWO_PI = 2.0 * math.pi


def test_bad_inputs_are_refused_with_a_message_naming_them():
    est = PhaseEstimator(PhaseEstimatorConfig())
    with pytest.raises(ValueError, match="theta_rad"):
        est.update(1.0, math.nan)
    est.update(1.0, 0.1)
    with pytest.raises(ValueError, match="not after the previous"):
        est.update(1.0, 0.1)
    with pytest.raises(ValueError, match="not after the previous"):
        est.update(0.5, 0.1)
    with pytest.raises(ValueError, match="t = inf"):
        est.update(math.inf, 0.1)
    with pytest.raises(ValueError, match="heel_strike"):
        est.heel_strike(math.nan)


def test_same_calls_give_bit_identical_samples_and_reset_is_a_cold_start():
    w = walk(seed=7, n_strides=15, miss_rate=0.05, noise_deg=0.5)
    a = PhaseEstimator(PhaseEstimatorConfig())
    b = PhaseEstimator(PhaseEstimatorConfig())
    out_a = run_estimator(a, w)
    out_b = run_estimator(b, w)
    assert out_a == out_b  # dataclass equality: exact floats
    a.reset()
    assert run_estimator(a, w) == out_a


def test_phase_jumps_are_bounded_by_the_configured_correction():
    cfg = PhaseEstimatorConfig(max_correction_per_sample_rad=0.005, phase_source="oscillator")
    w = walk(seed=8, n_strides=20, miss_rate=0.05, noise_deg=0.5)
    est = PhaseEstimator(cfg)
    offsets, osc_steps, phis = [], [], []
    j = 0
    for t, th in zip(w.t.tolist(), w.theta.tolist()):
        while j < len(w.heel_strikes) and w.heel_strikes[j] <= t:
            est.heel_strike(w.heel_strikes[j])
            j += 1
        before = est.osc.phase
        s = est.update(t, th)
        osc_steps.append(est.osc.phase - before)
        offsets.append(est.comp.offset)
        phis.append(s.phi)
    assert np.max(np.abs(np.diff(offsets))) <= cfg.max_correction_per_sample_rad + 1e-12  # rounding of the sum
    # phi moves by the oscillator's own step plus at most the bound
    dphi = (np.diff(phis) + math.pi) % TWO_PI - math.pi
    assert np.max(np.abs(dphi - np.array(osc_steps[1:]))) <= cfg.max_correction_per_sample_rad + 1e-12
    assert min(phis) >= 0.0 and max(phis) < TWO_PI


def test_heel_strike_is_applied_at_the_first_sample_at_or_after_its_stamp():
    est = PhaseEstimator(PhaseEstimatorConfig())
    est.update(0.00, 0.0)
    est.heel_strike(0.025)
    est.update(0.01, 0.0)
    est.update(0.02, 0.0)
    assert est.counters.heel_strikes == 0
    est.update(0.03, 0.0)
    assert est.counters.heel_strikes == 1 and est.last_outcome.accepted


def test_a_stale_heel_strike_is_counted_not_applied():
    est = PhaseEstimator(PhaseEstimatorConfig())
    est.update(1.0, 0.0)
    est.heel_strike(1.0)
    est.update(1.01, 0.0)
    est.heel_strike(0.5)
    est.update(1.02, 0.0)
    assert est.counters.stale == 1 and est.comp.last_accepted == 1.0


def test_not_walking_is_never_converged():
    est = PhaseEstimator(PhaseEstimatorConfig())
    for n in range(1000):
        t = n * 0.01
        if n % 110 == 0:
            est.heel_strike(t)
        s = est.update(t, 0.05)
    assert not s.converged


def test_convergence_is_lost_when_heel_strikes_stop():
    w = walk(seed=9, n_strides=30, noise_deg=0.5)
    cut = w.stride_starts[20]
    w.heel_strikes = [h for h in w.heel_strikes if h < cut]
    out = run_estimator(PhaseEstimator(PhaseEstimatorConfig()), w)
    conv = np.array([s.converged for s in out])
    assert conv[w.true_stride == 15].all()
    assert not conv[w.true_stride == 27].any()  # > 4 periods without a heel strike


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=1, max_size=300), st.integers(0, 299))
def test_any_finite_input_gives_finite_samples_in_range(thetas, hs_at):
    est = PhaseEstimator(PhaseEstimatorConfig())
    for n, th in enumerate(thetas):
        if n == hs_at:
            est.heel_strike(n * 0.01)
        s = est.update(n * 0.01, th)
        assert isinstance(s, PhaseSample)
        assert 0.0 <= s.phi < TWO_PI and math.isfinite(s.omega)
        assert s.stride_index >= 0


def test_stamp_conversion_matches_gait_common():
    from gait_common.messages import stamp_s

    class T:
        sec, nanosec = 1234, 567_891_011

    assert stamp_to_seconds(1234, 567_891_011) == stamp_s(T())
