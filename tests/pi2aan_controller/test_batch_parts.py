"""The batch parts of pi2aan_controller give the scalar path's bits."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pi2aan_controller.batch_learning import ArrayStrideErrors
from pi2aan_controller.stride import NormalisedStrideErrors
from pi2aan_controller.target import Target

finite = st.floats(-40.0, 40.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(finite, min_size=1, max_size=300), st.sampled_from([None, 0.0, 1.0]),
       st.lists(finite, min_size=4, max_size=50), st.integers(1, 12))
def test_array_stride_errors_equal_the_scalar_ones(theta, db, target, N):
    """Same RMS per segment (NaN where a segment is empty), bit for bit."""
    tg = Target.from_samples(np.array(target))
    a, b = ArrayStrideErrors(N, db), NormalisedStrideErrors(N, db)
    a.add(theta[0])
    a.extend(np.array(theta[1:]))
    for x in theta:
        b.add(x)
    np.testing.assert_array_equal(a.finish(tg), b.finish(tg))


def test_array_stride_errors_worked_value():
    """Two samples, N = 2, flat target 1 deg, no dead-band: segment 0 has θ_m = 0 (error 1), segment 1
    has θ_m = 4 (error −3): RMS 1 and 3."""
    a = ArrayStrideErrors(2, None)
    a.extend(np.array([0.0, 4.0]))
    np.testing.assert_array_equal(a.finish(Target.from_samples(np.ones(8))), [1.0, 3.0])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(finite, min_size=4, max_size=4), min_size=1, max_size=6),
       st.lists(st.floats(-20.0, 20.0, allow_nan=False), min_size=6, max_size=6))
def test_batch_target_at_equals_target_at(rows, phis):
    """θ_d of every subject's row at its φ, bit for bit, also where φ % 2π rounds up to 2π."""
    from pi2aan_controller.batch_impedance import target_at

    samples = np.array(rows)
    phi = np.array((phis + [-1e-18])[-len(rows):] if len(rows) > 1 else [-1e-18])
    want = [Target.from_samples(r).target_at(float(p)) for r, p in zip(samples, phi)]
    np.testing.assert_array_equal(target_at(samples, phi), want)
