"""Reading note 19, the frame of the costs: real time (θ_d at φ̂, sample by sample) or the completed stride
time-normalised between its boundaries, for (7) and, separately, for (13). Worked values.

The worked stride: a triangle target θ_d with samples [0, 4, 0, −4] deg (linear in between), a stride of
8 equally spaced samples, N = 2 segments, raw errors. The person is exactly on the target in stride time,
θ_m = θ_d(2π·i/8) = [0, 2, 4, 2, 0, −2, −4, −2]; the estimate runs unevenly, φ̂/2π = [0, .1, .2, .3, .5, .7,
.8, .9], so θ_d(φ̂) = [0, 1.6, 3.2, 3.2, 0, −3.2, −3.2, −1.6]. Real time: errors [0, −.4, −.8, 1.2 | 0, −1.2,
.8, .4], each segment √(2.24/4) = 0.7483 deg. Stride frame: 0 and 0.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pi2aan_controller.config import ConfigError, PI2AANConfig
from pi2aan_controller.learning_loop import LearningLoop
from pi2aan_controller.stride import NormalisedStrideErrors
from pi2aan_controller.target import Target

TARGET_DEG = [0.0, 4.0, 0.0, -4.0]
THETA_M = [0.0, 2.0, 4.0, 2.0, 0.0, -2.0, -4.0, -2.0]
PHI_HAT = [2 * math.pi * f for f in (0.0, 0.1, 0.2, 0.3, 0.5, 0.7, 0.8, 0.9)]
REAL_TIME = math.sqrt(2.24 / 4)  # 0.7483 deg


def test_normalised_stride_errors_worked_value():
    acc = NormalisedStrideErrors(2)
    for th in THETA_M:
        acc.add(th + 1.0)  # 1 deg above the target everywhere
    np.testing.assert_allclose(acc.finish(Target.from_samples(np.array(TARGET_DEG))), [1.0, 1.0])
    acc = NormalisedStrideErrors(2)
    for _ in THETA_M:
        acc.add(0.0)  # errors θ_d: [0, 2, 4, 2 | 0, −2, −4, −2] → √6 each
    np.testing.assert_allclose(acc.finish(Target.from_samples(np.array(TARGET_DEG))), [math.sqrt(6.0)] * 2)


def test_the_dead_band_applies_in_the_stride_frame_too():
    acc = NormalisedStrideErrors(2, deadband_deg=1.0)
    for _ in THETA_M:
        acc.add(0.0)
    # dead-banded |θ_d| − 1: [0, 1, 3, 1 | 0, 1, 3, 1] → √(11/4) each
    np.testing.assert_allclose(acc.finish(Target.from_samples(np.array(TARGET_DEG))), [math.sqrt(11 / 4)] * 2)


def _J(segment: str, epoch: str) -> float | None:
    """Four strides of the worked stride: 0 (begun at the reset, skipped), 1 exploration, 2 evaluation,
    and the first sample of 3, which closes 2 and gives its J."""
    cfg = PI2AANConfig(N=2, K=1, M=1, cost_error="raw", segment_cost_frame=segment, epoch_cost_frame=epoch)
    loop = LearningLoop(cfg, seed=4)
    loop.set_target(np.radians(TARGET_DEG))
    for k in range(3):
        for phi, th in zip(PHI_HAT, THETA_M):
            assert loop.on_sample(phi, k, True, math.radians(th), "T-1", True).J is None
    return loop.on_sample(0.0, 3, True, 0.0, "T-1", True).J


@pytest.mark.parametrize("segment,epoch,J", [("real_time", "real_time", REAL_TIME), ("stride", "stride", 0.0),
                                             ("real_time", "stride", 0.0), ("stride", "real_time", REAL_TIME)])
def test_J_of_13_in_either_frame(segment, epoch, J):
    assert _J(segment, epoch) == pytest.approx(J, abs=1e-12)


@pytest.mark.parametrize("segment,e", [("real_time", REAL_TIME), ("stride", 0.0)])
def test_the_segment_errors_of_7_in_either_frame(segment, e):
    """The exploration stride's r_j = λ_θ·Δθ̄_j² + λ_g·g²(φ_j) with Δθ̄_j from the chosen frame, whatever
    the frame of J."""
    for epoch in ("real_time", "stride"):
        cfg = PI2AANConfig(N=2, K=1, M=1, cost_error="raw", segment_cost_frame=segment, epoch_cost_frame=epoch)
        loop = LearningLoop(cfg, seed=4)
        loop.set_target(np.radians(TARGET_DEG))
        for k in range(2):
            for phi, th in zip(PHI_HAT, THETA_M):
                loop.on_sample(phi, k, True, math.radians(th), "T-1", True)
        policy = loop.learner.policy_internal.copy()  # the exploration stride 1's parameters
        loop.on_sample(0.0, 2, True, 0.0, "T-1", True)  # closes stride 1: an update with K = 1
        expect = loop.learner.immediate_cost(np.array([e, e]), policy)
        np.testing.assert_allclose(loop.learner.r_store[0], expect, rtol=0, atol=1e-12)


def test_an_unknown_frame_is_refused_by_name():
    with pytest.raises(ConfigError, match="epoch_cost_frame"):
        PI2AANConfig(epoch_cost_frame="heel_strike")
    with pytest.raises(ConfigError, match="segment_cost_frame"):
        PI2AANConfig(segment_cost_frame="normalised")
