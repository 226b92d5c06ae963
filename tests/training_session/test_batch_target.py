"""training_session.batch_target: N subjects' baselines collected as arrays give each its own timeline's target."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from training_session.batch_target import BatchBaseline
from training_session.protocol import ProfileConfig, SessionConfig
from training_session.timeline import SessionTimeline

PROFILE = ProfileConfig(bsln_s=20.0, break_s=5.0, training_s=10.0, n_training=1, pt_delays_s=(2.0,), pt_s=5.0,
                        ramp_s=2.0, bsln_window_s=10.0, pt_window_s=4.0)
RATE = 100.0


def timeline() -> SessionTimeline:
    return SessionTimeline(PROFILE, SessionConfig(profile="short", target_samples=50), 0.0)


def gait(n: int, t_end: float, nan_at: dict[int, int] | None = None):
    """Per sample (t, θ of every subject, heel strikes by subject): sinusoids of different amplitudes,
    periods and noise, and NaN angles at the samples ``nan_at`` names (subject: sample)."""
    rng = np.random.default_rng(7)
    periods = 0.9 + 0.1 * np.arange(n)
    amps = np.radians(8.0 + 2.0 * np.arange(n))
    for k in range(int(t_end * RATE)):
        t = k / RATE
        theta = amps * np.sin(2 * np.pi * t / periods) + 1e-3 * rng.standard_normal(n)
        for j, kk in (nan_at or {}).items():
            if k == kk:
                theta[j] = math.nan
        strikes = [[t] if k % int(round(p * RATE)) == 0 else [] for p in periods]
        yield t, theta, strikes


def test_each_subject_gets_the_bits_of_its_own_timeline():
    n = 4
    nan_at = {2: 1500}  # subject 2 loses one angle inside the window (t = 15 s)
    own = [timeline() for _ in range(n)]
    batch = BatchBaseline([timeline() for _ in range(n)], RATE)
    ref: dict[int, object] = {}
    got: dict[int, object] = {}
    for t, theta, strikes in gait(n, 25.0, nan_at):
        for j, hs in enumerate(strikes):
            for h in hs:
                own[j].add_heel_strike(h)
                batch.add_heel_strike(j, h)
        for j, tl in enumerate(own):
            made = tl.add_sample(t, float(theta[j]))
            if made is not None:
                ref[j] = (t, made)
        for j, made in batch.add_sample(t, theta):
            got[j] = (t, made)
    assert sorted(ref) == sorted(got) == list(range(n))
    assert not batch.collecting
    for j in range(n):
        (t_a, a), (t_b, b) = ref[j], got[j]
        assert t_a == t_b == pytest.approx(21.0)
        assert np.array_equal(a.samples_deg, b.samples_deg) and a.center_phase == b.center_phase
        assert batch.timelines[j].collector.strides_used == own[j].collector.strides_used >= 5
        assert batch.timelines[j].collector.t == own[j].collector.t
        assert batch.timelines[j].collector.theta_deg == own[j].collector.theta_deg
    assert len(own[2].collector.t) == len(own[0].collector.t) - 1  # the NaN sample is dropped, as one by one
    assert batch.add_sample(30.0, np.zeros(n)) == []  # once


def test_a_subject_without_strides_refuses_the_target_as_its_timeline_does():
    batch = BatchBaseline([timeline(), timeline()], RATE)
    with pytest.raises(ValueError, match="usable strides"):
        for k in range(2200):
            batch.add_sample(k / RATE, np.zeros(2))  # standing still: no heel strikes


def test_timelines_of_different_windows_are_refused():
    other = SessionTimeline(dataclasses.replace(PROFILE, bsln_window_s=5.0),
                            SessionConfig(profile="short", target_samples=50), 0.0)
    with pytest.raises(ValueError, match="subject 1's baseline window"):
        BatchBaseline([timeline(), other], RATE)
