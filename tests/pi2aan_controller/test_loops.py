"""The per-sample cores the impedance and learner nodes wrap: ImpedanceLoop (with its lock-step wait
rule) and LearningLoop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pi2aan_controller.config import ImpedanceConfig, PI2AANConfig, PolicyWaitConfig
from pi2aan_controller.impedance import impedance_torque
from pi2aan_controller.impedance_loop import ImpedanceLoop
from pi2aan_controller.learning_loop import LearningLoop

TWO_PI = 2 * math.pi


def flat_target(cfg: ImpedanceConfig, deg: float = 10.0) -> np.ndarray:
    return np.full(cfg.target_samples, math.radians(deg))


def test_transparent_is_exactly_zero_and_policy_applies():
    cfg = ImpedanceConfig()
    loop = ImpedanceLoop(cfg)
    loop.set_target(flat_target(cfg))
    # measured 4 deg below a 10 deg target: 6 deg raw error, 5 deg beyond the dead-band
    theta = math.radians(4.0)
    assert loop.torque(1.0, 3, theta, assist=False).tau_nm == 0.0
    W = np.full((10, cfg.P), 0.2)
    loop.set_policy(3, W)
    out = loop.torque(1.0, 3, theta, assist=True)
    assert out.source == "policy"
    assert out.g == pytest.approx(0.2)
    # (1)-(3): 5 N·m · (1 - exp(-(5 · 0.2)^2)) = 3.1606 N·m
    assert out.tau_nm == pytest.approx(5.0 * (1 - math.exp(-1.0)), rel=1e-12)
    assert out.tau_nm == pytest.approx(float(impedance_torque(6.0, 0.2, 5.0, 1.0)))


def test_bad_policy_and_target_refused():
    cfg = ImpedanceConfig()
    loop = ImpedanceLoop(cfg)
    with pytest.raises(ValueError, match="expected shape"):
        loop.set_policy(0, np.zeros((9, cfg.P)))
    with pytest.raises(ValueError, match="finite"):
        loop.set_policy(0, np.full((10, cfg.P), np.nan))
    with pytest.raises(ValueError, match=f"expected {cfg.target_samples} samples"):
        loop.set_target(np.zeros(cfg.target_samples - 1))
    with pytest.raises(ValueError, match="finite"):
        loop.torque(float("nan"), 0, 0.0, True)


def test_fallback_keeps_last_landscape():
    cfg = ImpedanceConfig()
    loop = ImpedanceLoop(cfg)
    loop.set_target(flat_target(cfg))
    loop.set_landscape(np.full(cfg.P, 0.3))
    out = loop.torque(2.0, 7, math.radians(4.0), assist=True)
    assert out.source == "fallback" and out.g == pytest.approx(0.3)


def test_learning_loop_resets_at_bout_start_and_closes_strides():
    cfg = PI2AANConfig()
    loop = LearningLoop(cfg, seed=3)
    loop.set_target(np.full(200, math.radians(5.0)))
    dt = 0.01
    outs = []
    for i in range(int(6 * 1.0 / dt)):  # six 1-s strides
        t = i * dt
        phi = (TWO_PI * t) % TWO_PI
        k = int(t)
        outs.append(loop.on_sample(phi, k, True, 0.0, "T-1", True))
    assert outs[0].mode == "intervention" and outs[0].policy[0] == 0
    policies = [o.policy[0] for o in outs if o.policy is not None]
    assert policies == [0, 1, 2, 3, 4, 5]
    # the partial first stride is not a roll-out; the next four are
    assert loop.strides_skipped == 1 and loop.strides_used == 4
    # leaving the bout and coming back resets again
    loop.on_sample(0.1, 6, True, 0.0, "break", False)
    o = loop.on_sample(0.2, 6, True, 0.0, "T-2", True)
    assert o.mode == "intervention" and o.landscape is not None


def test_each_sample_gets_an_output_of_its_own():
    """A caller that keeps or changes one sample's output changes no other sample's (no shared instance)."""
    loop = LearningLoop(PI2AANConfig(), seed=3)
    first = loop.on_sample(0.1, 0, True, 0.0, None, False)
    first.events += ("a caller's note",)
    second = loop.on_sample(0.2, 0, True, 0.0, None, False)
    assert second is not first and second.events == () and not second


# ---- the lock-step wait rule (DESIGN.md, per-sample determinism) ---------------------------
def waiting_loop(timeout_s: float = 1.0) -> ImpedanceLoop:
    return ImpedanceLoop(ImpedanceConfig(), PolicyWaitConfig(wait_for_policy=True, policy_timeout_s=timeout_s))


def test_lockstep_waits_in_an_assisting_bout_for_the_target_and_the_stride_policy():
    cfg = ImpedanceConfig()
    loop = waiting_loop()
    assert not loop.must_wait(3, assist=False, now=0.0)          # transparent: answered at once
    assert loop.must_wait(3, assist=True, now=1.0)               # no target, no policy
    assert loop.waiting_since == 1.0
    loop.set_target(flat_target(cfg))
    assert loop.must_wait(3, assist=True, now=2.0) and loop.waiting_since == 1.0  # the clock runs from the first hold
    loop.set_policy(2, np.full((cfg.N, cfg.P), 0.2))
    assert loop.must_wait(3, assist=True, now=2.0)               # a policy, but for another stride
    loop.set_policy(3, np.full((cfg.N, cfg.P), 0.2))
    assert not loop.must_wait(3, assist=True, now=2.0)
    loop.torque(1.0, 3, 0.0, assist=True)
    assert loop.waiting_since is None                            # answered: the wait is over


def test_real_time_never_waits():
    loop = ImpedanceLoop(ImpedanceConfig())
    assert not loop.must_wait(0, assist=True, now=0.0) and loop.waiting_since is None


def test_a_wait_that_times_out_makes_the_learner_silent_until_its_next_policy():
    cfg = ImpedanceConfig()
    loop = waiting_loop(timeout_s=0.5)
    loop.set_target(flat_target(cfg))
    assert loop.must_wait(4, True, now=10.0)
    assert not loop.wait_timed_out(10.5)                          # not more than the timeout yet
    assert loop.wait_timed_out(10.51)
    assert loop.learner_silent and loop.policy_timeouts == 1 and loop.waiting_since is None
    assert not loop.wait_timed_out(20.0)                          # once per wait
    assert not loop.must_wait(5, True, now=11.0)                  # silent: answered with the last landscape
    assert loop.torque(1.0, 5, 0.0, assist=True).source == "fallback"
    loop.set_policy(6, np.full((cfg.N, cfg.P), 0.2))              # the learner speaks again
    assert not loop.learner_silent
    assert loop.must_wait(7, True, now=12.0)
