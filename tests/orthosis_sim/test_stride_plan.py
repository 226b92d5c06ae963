"""Strides drawn ahead (stride_plan) and planned for many subjects at once (batch_strides) give
exactly what one stride at a time gives."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orthosis_sim.batch import BatchSimulation
from orthosis_sim.events import FootSwitchModel
from orthosis_sim.gait_variability import (
    DRAWS_PER_STRIDE,
    ShapeProcess,
    envelope,
    push_off_bump,
    stride_angles,
    stride_angles_rows,
)
from orthosis_sim.human import MotorLearner, Subject, learn_strides
from orthosis_sim.normative_gait import BaselineShape
from orthosis_sim.population import Population
from orthosis_sim.simulation import SimConfig, Simulation
from orthosis_sim.stride_plan import StrideSource


def test_a_block_of_normals_is_the_stream_of_one_stride_at_a_time():
    a, b = np.random.default_rng(7), np.random.default_rng(7)
    block = a.standard_normal((9, DRAWS_PER_STRIDE))
    one_by_one = np.stack([b.standard_normal(DRAWS_PER_STRIDE) for _ in range(9)])
    assert np.array_equal(block, one_by_one)
    assert a.standard_normal() == b.standard_normal()  # and both streams go on alike


def sequential_strides(subject: Subject, seed: int, count: int) -> list[tuple]:
    """The strides as Simulation drew them before stride_plan: one standard_normal(D) per stride."""
    r_stride, r_events = (np.random.default_rng(seed + i) for i in range(2))
    shape = ShapeProcess(subject.shape_corner_harmonic)
    prev, out = 0.0, []
    s = subject
    for _ in range(count):
        z = r_stride.standard_normal(DRAWS_PER_STRIDE)
        dev = s.stride_time_ar * prev + math.sqrt(1 - s.stride_time_ar**2) * s.stride_time_cv * z[0]
        prev = dev
        shift = s.toe_off_sd * z[1] + s.toe_off_stride_coupling * dev
        toe = min(0.72, max(0.52, s.toe_off_frac + shift))
        knots = shape.next_stride(z[2:])
        d, j = r_events.random(6), r_events.standard_normal(2)
        out.append((s.stride_time_s * (1.0 + dev), shift, toe, knots, d, j))
    return out


@pytest.mark.parametrize("block", [1, 5, 16])
def test_stride_source_gives_the_sequential_strides(block):
    subject = Population(1, seed=3)[0]
    want = sequential_strides(subject, 40, 37)
    src = StrideSource(subject, np.random.default_rng(40), np.random.default_rng(41), block=block)
    for w in want:
        d = src.next()
        got = (d.dur, d.shift, d.toe, d.knots, d.ev_uniform, d.ev_normal)
        assert got[:3] == w[:3]
        for x, y in zip(got[3:], w[3:]):
            assert np.array_equal(x, y)


def test_switch_timeline_from_draws_is_the_drawn_stride():
    m = FootSwitchModel(0.01, 0.005, 0.3, 0.4)
    a, b = np.random.default_rng(2), np.random.default_rng(2)
    for i in range(50):
        assert m.stride(a, 1.0 + i, 1.1, 0.6) == m.timeline(1.0 + i, 1.1, 0.6, *FootSwitchModel.draw(b))


def test_stride_angles_rows_equal_stride_angles_row_by_row():
    rng = np.random.default_rng(5)
    subjects = list(Population(4, seed=8))
    grid_u = np.arange(2000) / 2000
    base = np.stack([BaselineShape(s.toe_off_frac, s.rom_scale, s.offset_deg).angle_grid for s in subjects])
    env = np.stack([envelope(grid_u, s.shape_sd_deg, s.shape_envelope) for s in subjects])
    bump = np.stack([push_off_bump(grid_u, s.toe_off_frac) for s in subjects])
    u = np.sort(rng.uniform(0.0, 1.0, (4, 113)), axis=1)
    u[:, 0] = 0.0
    shift = rng.normal(0.0, 0.02, 4)
    knots = rng.normal(size=(4, 51))
    rows = stride_angles_rows(u, base, env, bump, shift, knots)
    for r in range(4):
        assert np.array_equal(rows[r], stride_angles(u[r], base[r], env[r], bump[r], float(shift[r]), knots[r]))
    picked = stride_angles_rows(u[:2], base, env, bump, shift[:2], knots[:2], np.array([3, 1]))  # grids' rows 3, 1
    for r, g in enumerate((3, 1)):
        assert np.array_equal(picked[r], stride_angles(u[r], base[g], env[g], bump[g], float(shift[r]), knots[r]))


def test_interp_weights_give_learned_at():
    lr = MotorLearner(Subject.default(), bins=50)
    lr.x_fast[:] = np.random.default_rng(1).normal(size=50)
    u = np.random.default_rng(2).uniform(0.0, 1.0, 300)
    i0, i1, w0, w1 = lr.interp_weights(u)
    assert np.array_equal(lr.learned_deg[i0] * w0 + lr.learned_deg[i1] * w1, lr.learned_at(u))


@pytest.mark.parametrize("frame", ["presented", "true_phase"])
@pytest.mark.parametrize("n", [1, 3])
def test_batch_equals_simulations_over_breaks_with_references(frame, n):
    """Many strides, every subject stopping and resuming together (a protocol's break) and one alone,
    the presented θ_d recorded with the commands: samples and what the person learned, bit for bit."""
    cfg = SimConfig(teaching_frame=frame, event_miss_rate=0.05, event_spurious_rate=0.05)
    subjects = [Subject.default(), *(Population(n - 1, seed=6) if n > 1 else ())]
    seeds = [30 + j for j in range(n)]
    batch = BatchSimulation(cfg, subjects, seeds)
    sims = [Simulation(cfg, s, seed) for s, seed in zip(subjects, seeds)]
    target = np.deg2rad(sims[0].baseline_cycle(100) + 4.0)
    batch.set_target(target)
    for s in sims:
        s.set_target(target)
    for k in range(2600):
        walking = [not (900 <= k < 1300) and not (j == n - 1 and 1800 <= k < 1900) for j in range(n)]
        batch.set_walking(walking)
        for s, w in zip(sims, walking):
            s.set_walking(w)
        tau = np.array([1.5 * math.sin(k / 11 + j) for j in range(n)])
        ref = np.where(np.arange(n) == k % 4, np.nan, target[k % 100] + 0.01 * np.arange(n))
        b = batch.step(tau, ref)
        for j, s in enumerate(sims):
            assert b.subject(j) == s.step(float(tau[j]), None if math.isnan(ref[j]) else float(ref[j])), (k, j)
    for j, s in enumerate(sims):
        for name in ("x_fast", "x_slow", "knowledge"):
            assert np.array_equal(getattr(batch.sims[j].learner, name), getattr(s.learner, name)), (j, name)
        assert np.any(s.learner.knowledge > 0) and np.any(s.learner.x_fast != 0)  # it did learn


def test_learn_strides_of_several_learners_equal_one_at_a_time():
    """The grouped update (the batch's, for the subjects whose strides end at the same sample)
    equals MotorLearner.end_stride learner by learner: errors with NaN, none, unseen bins, first strides."""
    rng = np.random.default_rng(4)
    subjects = list(Population(4, seed=1))
    one = [MotorLearner(s, bins=50) for s in subjects]
    group = [MotorLearner(s, bins=50) for s in subjects]
    for stride in range(6):
        rows = [r for r in range(4) if not (stride == 0 and r == 3)]  # learner 3 starts a stride later
        sums, taught, durs = [], [], []
        for r in rows:
            m = int(rng.integers(90, 130))
            bins = np.minimum((np.sort(rng.uniform(0.0, 0.9 if r == 2 else 1.0, m)) * 50).astype(int), 49)
            err = None if (r + stride) % 3 == 0 else rng.normal(0.0, 2.0, m)
            if err is not None:
                err[rng.uniform(size=m) < 0.3] = np.nan
            tau, th, ti = rng.normal(0.0, 3.0, m), rng.normal(0.0, 5.0, m), rng.normal(0.0, 5.0, m)
            dur = float(rng.uniform(1.0, 1.2))
            one[r].end_stride(bins, err, tau, dur, th, ti)
            sums.append(group[r]._bin_sums(bins, err, tau, th, ti))
            taught.append(err is not None)
            durs.append(dur)
        learn_strides([group[r] for r in rows], np.stack(sums), taught, durs)
        for a, b in zip(one, group):
            for name in ("x_fast", "x_slow", "knowledge", "_m"):
                assert np.array_equal(getattr(a, name), getattr(b, name)), (stride, name)
    assert all(np.any(lr.x_fast != 0) and np.any(lr.knowledge > 0) for lr in one)
