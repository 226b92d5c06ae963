"""The person's stride-to-stride variability model (orthosis_sim.gait_variability) and its Config."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gait_common.config import ConfigError
from orthosis_sim.gait_variability import (
    KNOTS,
    PUSH_OFF_HALF_WIDTH,
    ShapeProcess,
    envelope,
    push_off_bump,
    stride_angles,
)
from orthosis_sim.population import draw_subject
from orthosis_sim.simulation import SimConfig, Simulation
from orthosis_sim.subject import Draw, Subject

GRID = np.arange(2000) / 2000


@settings(max_examples=30, deadline=None)
@given(sd=st.floats(0.1, 3.0), coeffs=st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4))
def test_envelope_has_the_stated_rms(sd, coeffs):
    e = envelope(GRID, sd, tuple(coeffs))
    assert math.sqrt(np.mean(e**2)) == pytest.approx(sd, rel=1e-3)
    assert np.all(e > 0) and e[0] == pytest.approx(envelope(np.array([1.0]), sd, tuple(coeffs))[0])


def test_flat_envelope_worked_value():
    assert envelope(GRID, 0.8, (0.0, 0.0, 0.0, 0.0)) == pytest.approx(np.full(GRID.size, 0.8))


def test_push_off_bump_worked_values():
    w = push_off_bump(np.array([0.0, 0.62, 0.62 + PUSH_OFF_HALF_WIDTH / 2, 0.62 + PUSH_OFF_HALF_WIDTH, 1.0]), 0.62)
    assert w == pytest.approx([0.0, 1.0, 0.5, 0.0, 0.0], abs=1e-12)


@pytest.mark.parametrize("corner", [0.5, 2.29, 8.0])
def test_shape_process_has_unit_variance_and_joins_strides(corner):
    """The stationary SD is 1 (closed form of the AR(2) variance), and each stride's first knot is the
    previous stride's last."""
    rng = np.random.default_rng(1)
    proc = ShapeProcess(corner)
    strides = [proc.next_stride(rng.standard_normal(KNOTS)) for _ in range(3000)]
    for a, b in zip(strides[:-1], strides[1:]):
        assert b[0] == a[-1]
    values = np.concatenate([s[1:] for s in strides[100:]])
    assert values.std() == pytest.approx(1.0, rel=0.05)


def test_a_lower_corner_correlates_neighbouring_knots_more():
    rng = np.random.default_rng(2)

    def lag1(corner):
        proc = ShapeProcess(corner)
        v = np.concatenate([proc.next_stride(rng.standard_normal(KNOTS))[1:] for _ in range(400)])
        return np.corrcoef(v[1:], v[:-1])[0, 1]

    assert lag1(1.0) > lag1(5.0) > 0.5
    with pytest.raises(ValueError, match="shape_corner_harmonic"):
        ShapeProcess(0.0)


def test_stride_angles_without_variability_are_the_mean_curve_and_the_warp_moves_push_off():
    base = np.sin(2 * np.pi * GRID) * 10
    env = np.ones_like(GRID)
    bump = push_off_bump(GRID, 0.62)
    u = np.linspace(0.0, 0.999, 500)
    flat = stride_angles(u, base, env, bump, 0.0, np.zeros(KNOTS + 1))
    assert flat == pytest.approx(np.interp(u, GRID, base), abs=1e-9)
    late = stride_angles(u, base, env, bump, 0.01, np.zeros(KNOTS + 1))
    i = np.argmin(np.abs(u - 0.62))
    # at toe-off (w = 1) the stride shows the mean curve 1 % of the cycle earlier
    assert late[i] == pytest.approx(np.interp(u[i] - 0.01, GRID, base), abs=1e-3)
    assert late[:50] == pytest.approx(flat[:50])  # heel strike untouched
    shifted = stride_angles(u, base, env, bump, 0.0, np.full(KNOTS + 1, 0.5))
    assert shifted - flat == pytest.approx(np.full(u.size, 0.5))


def test_simulated_strides_join_continuously_at_heel_strike():
    """The intended angle at the first sample of a stride continues the previous stride: the jump
    there is no larger than a sample-to-sample step anywhere else in the cycle."""
    sim = Simulation(SimConfig(encoder_counts_per_rev=0, angle_noise_deg=0.0), Subject.default(), seed=4)
    s = [sim.step(0.0) for _ in range(3000)]
    th = np.array([x.intended_angle_rad for x in s])
    ph = np.array([x.true_phase for x in s])
    step = np.abs(np.diff(th))
    at_hs = np.diff(ph) < -np.pi
    assert at_hs.sum() > 20
    assert step[at_hs].max() < np.percentile(step[~at_hs], 90)


def test_the_population_draws_from_the_declarations():
    """Each drawn field follows its Draw: one normal variate each, in declaration order, clipped."""
    d = Subject.default()
    s = draw_subject(5, 3)
    rng = np.random.default_rng(np.random.SeedSequence([5, 3]))
    for f in Subject.drawn():
        draw = f.metadata["draw"]
        z = rng.standard_normal(draw.draws)
        assert getattr(s, f.name) == draw.value(getattr(d, f.name), z), f.name
    assert Subject.drawn()[0].name == "shape_deg"
    assert Draw("lognormal", 0.5, 1.0, 2.0).value(1.5, np.array([10.0])) == 2.0
    assert Draw("lognormal_complement", 0.3).value(0.9, np.array([0.0])) == pytest.approx(0.9)


def test_a_subject_out_of_its_declared_range_is_refused_naming_it():
    with pytest.raises(ConfigError, match="parameter 'shape_corner_harmonic' = 0.0"):
        Subject(shape_corner_harmonic=0.0)
    with pytest.raises(ConfigError, match="shape_envelope.*pairs"):
        Subject(shape_envelope=(0.1, 0.2, 0.3))
