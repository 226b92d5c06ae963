"""exploration.py and error_bounds.py: the strategies on their own, with worked values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pi2aan_controller.config import PI2AANConfig
from pi2aan_controller.error_bounds import AdaptiveBounds, FixedBounds
from pi2aan_controller.exploration import CMAExploration, DecayExploration
from pi2aan_controller.impedance import kernel_centers, kernels, segment_centers
from pi2aan_controller.learner_base import COMPLIANCE, INTERVENTION
from pi2aan_controller.registry import make_error_bounds, make_exploration

# -- exploration ---------------------------------------------------------------------------------


def test_decay_worked_values():
    """σ = 0.03, γ = 0.992: 200 strides leave 0.992^200 σ = 0.006018; 50 updates √(0.992^50) σ = 0.024544."""
    d = DecayExploration(10, 0.03, 0.992, per="stride")
    for _ in range(200):
        d.after_stride()
    assert d.sigma_now == pytest.approx(0.006018, rel=1e-3)
    u = DecayExploration(10, 0.03, 0.992, per="update")
    u.updates_since_mode = 50
    assert u.sigma_now == pytest.approx(0.024544, rel=1e-4)
    u.restart()
    assert u.sigma_now == 0.03 and u.strides_since_mode == 0


@settings(max_examples=60, deadline=None)
@given(sigma=st.floats(1e-4, 1.0), gamma=st.floats(0.5, 1.0), n=st.integers(0, 500))
def test_decay_is_gamma_to_the_count(sigma, gamma, n):
    s = DecayExploration(3, sigma, gamma, per="stride")
    s.strides_since_mode = n
    assert s.sigma_now == sigma * gamma**n and 0.0 <= s.sigma_now <= sigma
    u = DecayExploration(3, sigma, gamma, per="update")
    u.updates_since_mode = n
    assert u.sigma_now == sigma * math.sqrt(gamma**n)


def _one_epoch(P=4, N=5, K=4, seed=2):
    rng = np.random.default_rng(seed)
    psi = kernels(segment_centers(N), kernel_centers(P), 5.0, "plain")
    return np.zeros(P), 0.05 * rng.standard_normal((K, N, P)), rng.uniform(0.0, 3.0, (K, N)), psi, 0.1 * np.eye(P)


def test_cma_draws_as_decay_at_sigma2_identity_then_adapts_within_its_bounds():
    a, b = DecayExploration(4, 0.03, 0.992), CMAExploration(4, 0.03, 0.003, 0.1)
    assert np.array_equal(a.noise(np.random.default_rng(7), (5, 4)), b.noise(np.random.default_rng(7), (5, 4)))
    w, eps, r, psi, R = _one_epoch()
    assert np.array_equal(a.update(w, eps, r, psi, R, 10.0, "paper"), b.update(w, eps, r, psi, R, 10.0, "paper"))
    eig = np.linalg.eigvalsh(b.covar)
    assert not np.allclose(b.covar, 0.03**2 * np.eye(4))
    assert eig.min() >= 0.003**2 * (1 - 1e-9) and eig.max() <= 0.1**2 * (1 + 1e-9)
    c = CMAExploration(4, 0.03, 0.003, 0.1)
    c.load_state_dict(b.state_dict())
    assert np.array_equal(c.covar, b.covar) and c.updates_since_mode == 1
    b.restart()
    assert np.array_equal(b.covar, 0.03**2 * np.eye(4)) and b.updates_since_mode == 0


@pytest.mark.parametrize("make, match", [
    (lambda: DecayExploration(4, 0.0, 0.9), "sigma = 0.0"),
    (lambda: DecayExploration(4, 0.03, 1.5), "gamma = 1.5"),
    (lambda: DecayExploration(4, 0.03, 0.9, per="epoch"), "per = 'epoch'"),
    (lambda: CMAExploration(4, 0.03, 0.2, 0.1), r"sigma bounds \(0.2, 0.1\)"),
    (lambda: CMAExploration(4, 0.03, 0.01, 0.1, learning_rate=0.0), "learning_rate = 0.0"),
    (lambda: AdaptiveBounds(0.5, 1.5, floor=0.6), "floor = 0.6"),
    (lambda: FixedBounds(1.5, 0.5), r"bounds \(1.5, 0.5\)"),
])
def test_bad_settings_are_refused_by_name(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_the_strategies_are_built_from_their_settings():
    cfg = PI2AANConfig(exploration="cma", cma_sigma_min=0.01, cma_sigma_max=0.2, cma_learning_rate=0.5,
                       error_bounds="adaptive", bounds_hold_epochs=4, bounds_factor=0.8, bounds_floor_deg=0.2)
    e, b = make_exploration(cfg, 7), make_error_bounds(cfg)
    assert (e.P, e.sigma, e.sigma_min, e.sigma_max, e.learning_rate) == (7, 0.03, 0.01, 0.2, 0.5)
    assert (b.beta, b.hold_epochs, b.factor, b.floor) == ((0.5, 1.5), 4, 0.8, 0.2)
    d = make_exploration(PI2AANConfig(sigma_decay="stride", gamma=0.99), 3)
    assert (type(d), d.per, d.gamma) == (DecayExploration, "stride", 0.99)


# -- error bounds --------------------------------------------------------------------------------


def test_mode_rule_14_worked():
    f = FixedBounds(0.5, 1.5)
    assert f.next_mode(INTERVENTION, 0.49) == COMPLIANCE and f.next_mode(INTERVENTION, 0.5) == INTERVENTION
    assert f.next_mode(COMPLIANCE, 1.51) == INTERVENTION and f.next_mode(COMPLIANCE, 1.5) == COMPLIANCE
    for _ in range(10):
        f.after_decision(COMPLIANCE, False, 4)
    assert f.beta == (0.5, 1.5)


def test_adaptive_bounds_worked_values():
    """Hold 8 epochs, κ = 0.9, floor 0.3: β_l 0.45, 0.405, 0.3645, 0.32805, 0.3; β_u keeps the gap of 1."""
    b = AdaptiveBounds(0.5, 1.5, hold_epochs=8, factor=0.9, floor=0.3)
    seen = []
    for _ in range(5):
        b.after_decision(COMPLIANCE, False, 4)
        b.after_decision(COMPLIANCE, False, 4)
        seen.append(b.beta)
    assert [s[0] for s in seen] == pytest.approx([0.45, 0.405, 0.3645, 0.32805, 0.3])
    assert [s[1] for s in seen][:2] == pytest.approx([1.45, 1.405])
    b.after_decision(COMPLIANCE, False, 4)
    b.after_decision(INTERVENTION, True, 4)  # a return to intervention restarts the count
    assert b.compliance_epochs == 0
    b.restart()
    assert b.beta == seen[-1]  # a new bout keeps the subject's bounds


@settings(max_examples=60, deadline=None)
@given(events=st.lists(st.tuples(st.booleans(), st.booleans()), max_size=60),
       factor=st.floats(0.5, 1.0), floor=st.floats(0.0, 0.5))
def test_adaptive_bounds_never_cross_the_floor_nor_narrow_the_gap(events, factor, floor):
    b = AdaptiveBounds(0.5, 1.5, hold_epochs=4, factor=factor, floor=floor)
    last_l = 0.5
    for in_compliance, changed in events:
        b.after_decision(COMPLIANCE if in_compliance else INTERVENTION, changed, 4)
        lo, hi = b.beta
        assert floor <= lo <= last_l and hi - lo >= 1.0 - 1e-12
        last_l = lo


# -- state files written before the strategies were split out ---------------------------------------


@pytest.mark.parametrize("case", ["decay", "cma_adaptive"])
def test_a_state_file_from_before_the_split_continues_bit_for_bit(case, tmp_path):
    """data/state_before_strategies.json: states and the next six policies, written by the learner
    of main d15f3b5 (one class with the branches), read back by the learner with its strategies."""
    import json
    from pathlib import Path

    from pi2aan_controller.registry import load_learner

    saved = json.loads((Path(__file__).parent / "data" / "state_before_strategies.json").read_text())[case]
    path = tmp_path / "state.json"
    path.write_text(json.dumps(saved["state"]))
    L = load_learner(path)
    policies = [L.step(np.array(e), True).policy.tolist() for e in saved["errors"]]
    assert policies == saved["policies"]
    assert list(L.beta) == saved["beta"]
