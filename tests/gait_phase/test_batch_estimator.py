"""BatchPhaseEstimator: subject j of a batch gives its own PhaseEstimator's samples, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gait_phase_synth import walk

from gait_common.row_sum import row_sum
from gait_phase.batch_estimator import BatchPhaseEstimator
from gait_phase.config import PhaseEstimatorConfig
from gait_phase.estimator import PhaseEstimator

FIELDS = ("phi", "omega", "stride_index", "new_stride", "last_stride_valid", "converged")


def walks(n: int):
    """n walkers on one clock: misses, jitter, a spurious strike, a cadence step, and for one of them
    a stop of 8 s (no heel strikes, the foot still) so that the timeouts and the waiting phase act."""
    kinds = [dict(miss_rate=0.1, jitter_s=0.01), dict(spurious_after_s=0.2, spurious_every=5),
             dict(cadence_step_stride=20, cadence_factor=1.4, miss_rate=0.05)]
    ws = [walk(seed=3 + j, n_strides=45, **kinds[j % len(kinds)]) for j in range(n)]
    m = min(len(w.t) for w in ws)
    t = ws[0].t[:m]
    theta = np.stack([w.theta[:m] for w in ws])
    hs = [[h for h in w.heel_strikes if h <= t[-1]] for w in ws]
    stop = (t > t[0] + 20.0) & (t < t[0] + 28.0)
    theta[0, stop] = theta[0, np.flatnonzero(stop)[0]]
    hs[0] = [h for h in hs[0] if not (t[0] + 20.0 < h < t[0] + 28.0)]
    return t, theta, hs


@pytest.mark.parametrize("source, f0", [("hybrid", 0.9), ("heel_strike", 0.9), ("oscillator", 1.8)])
def test_batch_equals_per_subject_estimators(source, f0):
    """Started at 0.9 Hz (the gait's) or at twice it, so that the oscillators restart at a lock."""
    cfg = PhaseEstimatorConfig(phase_source=source, initial_frequency_hz=f0)
    t, theta, hs = walks(3)
    n = theta.shape[0]
    own = [PhaseEstimator(cfg) for _ in range(n)]
    batch = BatchPhaseEstimator(cfg, n)
    nxt = [0] * n
    ref = {f: [] for f in FIELDS}
    got = {f: [] for f in FIELDS}
    for k, tk in enumerate(t.tolist()):
        for j in range(n):
            while nxt[j] < len(hs[j]) and hs[j][nxt[j]] <= tk:
                own[j].heel_strike(hs[j][nxt[j]])
                batch.heel_strike(j, hs[j][nxt[j]])
                nxt[j] += 1
        samples = [e.update(tk, float(theta[j, k])) for j, e in enumerate(own)]
        b = batch.update(tk, theta[:, k])
        for f in FIELDS:
            ref[f].append([getattr(s, f) for s in samples])
            got[f].append(np.array(getattr(b, f)))
    for f in FIELDS:
        a, r = np.array(got[f]), np.array(ref[f])
        assert a.shape == r.shape
        assert np.array_equal(a, r), f"{source}: {f} differs at {np.argwhere(a != r)[:3].tolist()}"
        assert np.array_equal(np.signbit(a.astype(float)), np.signbit(r.astype(float))), f
    assert max(e.seg.index for e in own) > 30  # it walked
    assert any(e.counters.heel_strikes > e.counters.accepted for e in own)  # and some strikes were judged out
    assert any(e.counters.lock_resets for e in own)  # and the oscillators restarted at a harmonic lock


def test_row_sum_adds_rows_in_order():
    """Left to right from 0.0: (1e16 + 1) + 1 stays 1e16 where pairwise grouping would give 1e16 + 2,
    for one column and for many, and a lone -0.0 becomes 0.0 as in the scalar sum."""
    col = np.array([1e16] + [1.0] * 9)[:, None]
    assert row_sum(col)[0] == 1e16 and float(np.add.reduce(col[:, 0])) != 1e16
    many = np.repeat(col, 3, axis=1)
    assert np.array_equal(row_sum(many), [1e16] * 3)
    assert math.copysign(1.0, row_sum(np.array([[-0.0]]))[0]) == 1.0
