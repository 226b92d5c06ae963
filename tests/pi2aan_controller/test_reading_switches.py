"""The switches of the ambiguous readings (docs/reading_notes.md, notes 2, 5 and 11), with worked values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pi2aan_controller.config import ConfigError, PI2AANConfig
from pi2aan_controller.learner import PI2AANLearner
from pi2aan_controller.learning_loop import LearningLoop
from pi2aan_controller.stride import StrideErrorAccumulator


def test_sigma_decays_per_stride_on_sigma():
    """Sec. III-D: γ = 0.992 leaves σ at 0.992^200 = 20.06 % of σ after 200 strides."""
    lr = PI2AANLearner(PI2AANConfig(sigma=0.03, gamma=0.992, sigma_decay="stride"), seed=1)
    lr.reset()
    lr.exploration.strides_since_mode, lr.exploration.updates_since_mode = 200, 40
    assert lr.sigma_now == pytest.approx(0.03 * 0.2006, rel=1e-3)  # 0.006018


def test_sigma_decays_per_update_on_the_variance():
    """Algorithm 1: N(0, γ^u σ²) after u updates; 50 updates leave σ at 0.992^25 = 81.8 %."""
    lr = PI2AANLearner(PI2AANConfig(sigma=0.03, gamma=0.992, sigma_decay="update"), seed=1)
    lr.reset()
    lr.exploration.strides_since_mode, lr.exploration.updates_since_mode = 250, 50
    assert lr.sigma_now == pytest.approx(0.024544, rel=1e-4)


def test_both_decays_restart_at_a_mode_change():
    cfg = PI2AANConfig(K=1, M=1, sigma_decay="update", beta_l_deg=0.5, beta_u_deg=1.5, J_init_deg=2.5)
    lr = PI2AANLearner(cfg, seed=2)
    lr.reset()
    small = np.full(cfg.N, 0.1)
    lr.step(small, True)  # exploration stride: one update
    assert lr.exploration.updates_since_mode == 1
    out = lr.step(small, True)  # evaluation stride: J = 0.1 < β_l → compliance
    assert out.mode_changed and lr.exploration.updates_since_mode == 0 and lr.exploration.strides_since_mode == 0
    assert lr.sigma_now == cfg.sigma


def test_cost_on_the_applied_gain_charges_nothing_for_a_negative_draw():
    """With a landscape of −0.2 /deg everywhere, (7) charges λ_g·0.04 signed and 0 applied."""
    e = np.full(10, 2.0)
    policy = np.full((10, 10), -0.2)
    signed = PI2AANLearner(PI2AANConfig(cost_gain="signed"), seed=0)
    applied = PI2AANLearner(PI2AANConfig(cost_gain="applied"), seed=0)
    lt, lg = signed.lam  # intervention: (80, 5)
    np.testing.assert_allclose(signed.immediate_cost(e, policy), lt * 4.0 + lg * 0.04)
    np.testing.assert_allclose(applied.immediate_cost(e, policy), lt * 4.0)
    pos = np.full((10, 10), 0.2)
    np.testing.assert_allclose(applied.immediate_cost(e, pos), signed.immediate_cost(e, pos))


def test_dead_banded_segment_error():
    """Errors 2.5 and −0.5 deg in one segment: raw RMS √((6.25 + 0.25)/2) = 1.803, dead-banded
    (θ_db = 1 deg) errors 1.5 and 0 give √(2.25/2) = 1.061."""
    raw, db = StrideErrorAccumulator(2), StrideErrorAccumulator(2, deadband_deg=1.0)
    for acc in (raw, db):
        acc.add(0.1, 0.0, 2.5)
        acc.add(0.2, 0.0, -0.5)
        acc.add(4.0, 0.0, 0.0)
    assert raw.finish()[0] == pytest.approx(math.sqrt(3.25))
    assert db.finish()[0] == pytest.approx(math.sqrt(1.125))


def test_the_learning_loop_uses_the_configured_error():
    assert LearningLoop(PI2AANConfig(cost_error="raw")).acc.deadband_deg is None
    assert LearningLoop(PI2AANConfig(cost_error="deadband", deadband_deg=1.5)).acc.deadband_deg == 1.5


@pytest.mark.parametrize("key,value", [("sigma_decay", "epoch"), ("cost_error", "abs"), ("cost_gain", "clipped")])
def test_an_unknown_reading_is_refused_by_name(key, value):
    with pytest.raises(ConfigError, match=key):
        PI2AANConfig(**{key: value})


def test_a_negative_deadband_is_refused():
    with pytest.raises(ValueError, match="deadband_deg"):
        StrideErrorAccumulator(10, deadband_deg=-1.0)
