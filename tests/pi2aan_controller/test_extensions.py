"""The paper's future work (Sec. V) as switches: PI²-CMA exploration, adaptive error bounds, and
the error-enhancing field. Each default is the published algorithm; each extension has worked values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gait_common.config import ConfigError
from pi2aan_controller.config import ImpedanceConfig, PI2AANConfig
from pi2aan_controller.impedance import impedance_torque
from pi2aan_controller.learner import COMPLIANCE, INTERVENTION, PI2AANLearner
from pi2aan_controller.pi2 import bound_covariance, pi2_cma_update, pi2_update

# -- PI²-CMA ----------------------------------------------------------------------------------


def test_cma_covariance_worked_value_one_kernel():
    """K = 2 strides, N = 1 segment, P = 1: ℙ = (1, e^-h)/(1 + e^-h) for costs (0, 1), and the
    covariance is the ℙ-weighted second moment of the noise: ℙ_0·0.1² + ℙ_1·0.2²."""
    eps = np.array([[[0.1]], [[-0.2]]])
    r = np.array([[0.0], [1.0]])
    psi, R = np.array([[1.0]]), np.zeros((1, 1))
    dw, covar = pi2_cma_update(np.zeros(1), eps, r, psi, R, h=10.0, weighting="theodorou")
    p1 = math.exp(-10.0) / (1.0 + math.exp(-10.0))  # 4.5397868702434395e-05
    p0 = 1.0 - p1
    assert covar.shape == (1, 1)
    assert covar[0, 0] == pytest.approx(p0 * 0.01 + p1 * 0.04, rel=1e-12)  # 0.0100013619...
    assert covar[0, 0] == pytest.approx(0.010001361936, rel=1e-9)
    assert dw[0] == pytest.approx(p0 * 0.1 - p1 * 0.2, rel=1e-12)
    # the mean step is exactly pi2_update's
    assert np.array_equal(dw, pi2_update(np.zeros(1), eps, r, psi, R, h=10.0, weighting="theodorou"))


def test_cma_covariance_worked_value_two_segments_segment_weights():
    """N = 2 segments weighted N − n + 1 = (2, 1); each segment's projection M_n keeps only its
    kernel (ψ one-hot), so Σ = diag(2·ε₀², 1·ε₁²)/3 with equal ℙ (equal costs: 1/K each)."""
    eps = np.zeros((2, 2, 2))
    eps[:, 0, :] = [[0.3, 9.0], [0.3, 9.0]]   # segment 1: only kernel 1 survives M_1
    eps[:, 1, :] = [[9.0, 0.6], [9.0, 0.6]]   # segment 2: only kernel 2 survives M_2
    r = np.zeros((2, 2))
    psi = np.eye(2)
    _, covar = pi2_cma_update(np.zeros(2), eps, r, psi, np.zeros((2, 2)), h=10.0, weighting="theodorou")
    assert covar == pytest.approx(np.diag([2 * 0.09 / 3, 1 * 0.36 / 3]), abs=1e-15)


def test_bound_covariance_clips_eigenvalues_and_low_passes():
    big = np.array([[0.04, 0.0], [0.0, 1e-8]])
    out = bound_covariance(big, np.eye(2) * 1e-4, sigma_min=0.003, sigma_max=0.1, learning_rate=1.0)
    assert np.allclose(np.linalg.eigvalsh(out), [0.003**2, 0.01])  # 1e-8 raised to σ_min², 0.04 cut to σ_max²
    half = bound_covariance(np.eye(2) * 4e-4, np.eye(2) * 2e-4, sigma_min=0.003, sigma_max=0.1, learning_rate=0.5)
    assert np.allclose(half, np.eye(2) * 3e-4)
    with pytest.raises(ValueError, match="expected 0 < sigma_min <= sigma_max"):
        bound_covariance(big, big, 0.2, 0.1)


def _drive(learner, errors, strides):
    for _ in range(strides):
        out = learner.step(errors, True)
    return out


def test_cma_draws_as_decay_until_the_first_update_then_adapts_and_restarts_at_a_mode_change():
    base = dict(seed=11, K=4, M=4)
    a = PI2AANLearner(PI2AANConfig(**base))
    b = PI2AANLearner(PI2AANConfig(**base, exploration="cma"))
    # Σ = σ²I draws z·σ exactly: the same first policy bit for bit
    assert np.array_equal(a.reset().policy, b.reset().policy)
    err = np.linspace(3.0, 0.5, 10)
    _drive(b, err, 4)  # one update
    assert b.n_updates == 1
    assert not np.allclose(b.exploration.covar, (0.03**2) * np.eye(10))
    eig = np.linalg.eigvalsh(b.exploration.covar)
    assert eig.min() >= 0.003**2 * (1 - 1e-9) and eig.max() <= 0.1**2 * (1 + 1e-9)
    # the state round-trips with the covariance
    c = PI2AANLearner(PI2AANConfig(**base, exploration="cma"))
    c.load_state_dict(b.state_dict())
    assert np.array_equal(c.exploration.covar, b.exploration.covar)
    assert np.array_equal(c.step(err, True).policy, b.step(err, True).policy)
    # zero error: compliance at the first decision, and Σ back to σ²I
    d = PI2AANLearner(PI2AANConfig(**base, exploration="cma"))
    d.reset()
    _drive(d, np.full(10, 2.0), 4)
    assert not np.allclose(d.exploration.covar, (0.03**2) * np.eye(10))
    out = _drive(d, np.zeros(10), 16)
    assert out.mode == COMPLIANCE and out.mode_changed
    assert np.array_equal(d.exploration.covar, (0.03**2) * np.eye(10))


# -- adaptive error bounds ---------------------------------------------------------------------


def test_adaptive_bounds_tighten_while_compliance_holds_never_below_the_floor():
    cfg = PI2AANConfig(seed=3, K=4, M=4, error_bounds="adaptive", bounds_hold_epochs=8, bounds_factor=0.9,
                       bounds_floor_deg=0.3)
    L = PI2AANLearner(cfg)
    L.reset()
    zero = np.zeros(10)
    assert _drive(L, zero, 20).mode == COMPLIANCE  # decision 1 (20 strides = M epochs of K + 1)
    assert L.beta == (0.5, 1.5)
    expect_l = [0.45, 0.405, 0.3645, 0.32805, 0.3, 0.3]
    seen = []
    for _ in expect_l:
        _drive(L, zero, 40)  # two decisions = 8 epochs in compliance: one tightening
        seen.append(L.beta)
    assert [b[0] for b in seen] == pytest.approx(expect_l)
    # β_u = max(β_l + (β_u⁰ − β_l⁰), κ·β_u): 1.45, 1.405 (the gap of 1.0 holds), ...
    assert [b[1] for b in seen][:2] == pytest.approx([1.45, 1.405])
    assert all(u - lo >= 1.0 - 1e-12 for lo, u in seen)
    # a new bout (reset) keeps the subject's bounds; a return to intervention restarts the count
    L.reset()
    assert L.beta == seen[-1] and L.mode == INTERVENTION
    fixed = PI2AANLearner(PI2AANConfig(seed=3, K=4, M=4))
    fixed.reset()
    _drive(fixed, zero, 200)
    assert fixed.beta == (0.5, 1.5)  # the paper's fixed bounds by default


def test_adaptive_bounds_state_round_trips():
    cfg = PI2AANConfig(seed=3, K=4, M=4, error_bounds="adaptive", bounds_hold_epochs=4)
    L = PI2AANLearner(cfg)
    L.reset()
    _drive(L, np.zeros(10), 60)
    M = PI2AANLearner(cfg)
    M.load_state_dict(L.state_dict())
    assert M.beta == L.beta and M.bounds.compliance_epochs == L.bounds.compliance_epochs and L.beta[0] < 0.5


def test_extension_parameters_are_checked():
    with pytest.raises(ConfigError, match="cma_sigma_min"):
        PI2AANConfig(exploration="cma", cma_sigma_min=0.2, cma_sigma_max=0.1)
    with pytest.raises(ConfigError, match="bounds_floor_deg"):
        PI2AANConfig(error_bounds="adaptive", bounds_floor_deg=0.8)
    with pytest.raises(ConfigError):
        PI2AANConfig(exploration="cmaes")


# -- error-enhancing field ---------------------------------------------------------------------


def test_error_enhancing_field_worked_value():
    # Δθ = 2 − 1 (dead-band) = 1 deg, g = 0.5 /deg: |τ| = 5·(1 − e^-0.25) = 1.1059960...
    assert impedance_torque(2.0, 0.5, 5.0, 1.0) == pytest.approx(1.10599608464, rel=1e-10)
    assert impedance_torque(2.0, 0.5, 5.0, 1.0, "enhance") == pytest.approx(-1.10599608464, rel=1e-10)
    assert impedance_torque(0.5, 0.5, 5.0, 1.0, "enhance") == 0.0  # nothing inside the dead-band
    with pytest.raises(ValueError, match="expected 'assist' or 'enhance'"):
        impedance_torque(2.0, 0.5, 5.0, 1.0, "repel")
    assert ImpedanceConfig().field == "assist"
    with pytest.raises(ConfigError):
        ImpedanceConfig(field="repel")


@given(st.floats(-60, 60), st.floats(0, 2), st.floats(0.1, 50))
def test_error_enhancing_field_is_bounded_and_opposes_the_assisting_one(e, g, tau_max):
    a = impedance_torque(e, g, tau_max, 1.0)
    x = impedance_torque(e, g, tau_max, 1.0, "enhance")
    assert x == -a and abs(x) <= tau_max
