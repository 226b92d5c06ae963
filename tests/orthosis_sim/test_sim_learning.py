"""The simulated person learns under guidance, forgets, and slacks under stiff assistance.

Closed loop with a local torque law (1)–(3) (τ_max = 5 N·m, 1 deg dead-band; not the project's
controller) over the protocol of Sec. III-C: BSLN 5 min, 4 × (1-min break, 10-min T), PT-1..3 of
2 min starting 1, 10 and 20 min after T-4. J is the per-stride RMS error to the target over the
latter half of the cycle (13), averaged over each bout's analysis window.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sim_helpers import ConstantGain, CrudeAAN, paper_protocol, run_protocol, swing_peak_frac, torque_law  # noqa: E402

from orthosis_sim.human import MotorLearner, Subject
from orthosis_sim.population import Population
from orthosis_sim.simulation import SimConfig, Simulation

STIFF_G = 0.45  # 1/deg: the stiffest constant field that the 100 Hz loop still holds stably


def window(costs: dict[str, list[float]], label: str) -> float:
    """Sec. III-E: the last minute of BSLN and PT (~55 strides), the last 9 of 10 minutes of T."""
    j = costs[label]
    return float(np.mean(j[-55:] if not label.startswith("T-") else j[len(j) // 10 :]))


def study(subject: Subject, schedule: str):
    sim = Simulation(SimConfig(), subject, seed=11)
    base = sim.baseline_cycle(1000)
    sched = CrudeAAN(swing_peak_frac(base)) if schedule == "aan" else ConstantGain(STIFF_G)
    costs, first = run_protocol(sim, sched, paper_protocol())
    return {label: window(costs, label) for label in costs}, first


@pytest.fixture(scope="module")
def default_aan():
    return study(Subject.default(), "aan")


@pytest.fixture(scope="module")
def default_stiff():
    return study(Subject.default(), "stiff")


def test_torque_law_worked_values():
    assert torque_law(0.9, 1.0) == 0.0                        # inside the dead-band
    assert torque_law(3.0, 0.5) == pytest.approx(5 * (1 - math.exp(-1.0)))
    assert torque_law(-3.0, 0.5) == pytest.approx(-5 * (1 - math.exp(-1.0)))


def test_learning_under_assist_as_needed(default_aan):
    j, _ = default_aan
    assert 2.2 < j["BSLN"] < 2.8                 # J_init (2.70 deg, seed 11)
    # learned: post-training error below baseline. With the person of issue 26 (real variability
    # structure) PT-1 is 0.86 BSLN (2.32 / 2.70 deg); the former person reached < 0.75. Larger swing
    # variability engages the dead-banded field more often, which lowers the authority the person
    # learns with: without stride variability PT-1 is 0.52 BSLN (1.30 / 2.48 deg).
    assert j["PT-1"] < 0.9 * j["BSLN"]
    # Whether the controller then reaches compliance is not the person model's property: with the
    # calibrated stride-to-stride variability it depends on the reading of the cost (reading
    # note 2), which pi2aan-reproduce measures on the project's own controller.


def test_forgetting_across_post_training(default_aan):
    """PT-1 < PT-2, PT-3 < BSLN. PT-2 and PT-3 (2.53, 2.51 deg) are the same within the sampling
    error of a 55-stride window (SE about 0.05 deg) once most of the fast state has decayed."""
    j, _ = default_aan
    assert j["PT-1"] < min(j["PT-2"], j["PT-3"]) and max(j["PT-2"], j["PT-3"]) < j["BSLN"], j
    assert j["PT-1"] < j["PT-3"] - 0.1, j


def test_slacking_stiff_assistance_leaves_less_retention(default_aan, default_stiff):
    aan, _ = default_aan
    stiff, _ = default_stiff
    # measured (stiff − AAN): PT-1 +0.33, PT-2 +0.21, PT-3 +0.13 deg (the former person: > 0.2 each)
    for pt, margin in (("PT-1", 0.2), ("PT-2", 0.1), ("PT-3", 0.05)):
        assert stiff[pt] > aan[pt] + margin, (pt, stiff[pt], aan[pt])
    assert stiff["PT-1"] < stiff["BSLN"]        # some learning still: the field does not remove all error


def test_no_guidance_no_learning():
    """Reading note 16 (a): the person never sees the target; walking without assistance teaches nothing."""
    sim = Simulation(SimConfig(), Subject.default(), seed=3)
    costs, _ = run_protocol(sim, ConstantGain(0.0),
                            [("BSLN", 60.0, True, False), ("T-1", 300.0, True, True), ("PT-1", 60.0, True, False)])
    assert np.all(sim.learner.knowledge == 0.0)
    assert np.all(sim.learner.learned_deg == 0.0)  # nothing learned: the same person before and after
    # so J differs only by the strides' own spread: within 3 standard errors of the difference
    a, b = np.asarray(costs["PT-1"][-40:]), np.asarray(costs["BSLN"][-40:])
    se = math.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size)
    assert abs(a.mean() - b.mean()) < 3 * se, (a.mean(), b.mean(), se)


def test_population_subject_learns_and_forgets():
    """A drawn subject (other rates, stiffness, cadence) learns, and forgets over PT.
    (Slacking across the whole default population: bench/bench_sim.py --population.)"""
    aan, _ = study(Population(10, seed=0)[0], "aan")
    assert aan["PT-1"] < 0.9 * aan["BSLN"]  # this subject's rates are drawn lower than the default's
    assert aan["PT-1"] < aan["PT-3"] < aan["BSLN"]


# ---- the learner's equations, worked values ---------------------------------------------------
def _learner(**kw) -> MotorLearner:
    return MotorLearner(Subject.default().with_(**kw), bins=4)


def test_two_state_update_worked_value():
    """x_f ← A_f x_f + B_f κ α ē, x_s ← A_s x_s + B_s κ α ē (no felt torque: no slacking)."""
    m = _learner(b_fast=0.06, b_slow=0.02)
    m.knowledge[:] = 0.5
    bins = np.array([0, 1, 2, 3])
    z = np.zeros(4)
    m.end_stride(bins, np.full(4, 2.0), z, 1.0, z, z)
    k = 0.5 * math.exp(-1.0 / 2400.0)
    assert m.x_fast == pytest.approx(np.full(4, 0.06 * k * 2.0))
    assert m.x_slow == pytest.approx(np.full(4, 0.02 * k * 2.0))


def test_knowledge_needs_perceptible_torque_and_decays_at_rest():
    m = _learner()
    bins = np.array([0, 1, 2, 3])
    z = np.zeros(4)
    m.end_stride(bins, np.full(4, 3.0), z, 1.0, z, z)
    assert np.all(m.knowledge == 0.0) and np.all(m.learned_deg == 0.0)
    m.end_stride(bins, np.full(4, 3.0), np.full(4, 1.0), 1.0, z, z)  # 1 N·m: fully perceptible
    assert m.knowledge == pytest.approx(np.full(4, 0.3 * math.exp(-1.0 / 2400.0)), rel=1e-3)
    k, xs = m.knowledge.copy(), m.x_slow.copy()
    m.rest(600.0)
    assert m.knowledge == pytest.approx(k * math.exp(-600.0 / 2400.0))
    assert m.x_slow == pytest.approx(xs * math.exp(-600.0 / 1800.0))


def test_authority_is_the_response_to_own_variation():
    """α = slope of Δθ on Δθ_int: 1 when the ankle goes where intended, ½ when a field halves it."""
    rng = np.random.default_rng(0)
    bins = np.array([0, 1, 2, 3])
    z = np.zeros(4)
    free, held = _learner(), _learner()
    for _ in range(30):
        x = rng.standard_normal(4)
        free.end_stride(bins, None, z, 1.0, x, x)
        held.end_stride(bins, None, z, 1.0, 0.5 * x, x)
    assert free.authority() == pytest.approx(np.ones(4))
    assert held.authority() == pytest.approx(np.full(4, 0.5))
