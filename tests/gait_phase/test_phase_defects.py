"""Regression tests of the two estimator defects of issue 26 and of the hybrid phase source.

1. The fit check (residual ≤ 0.1 of the summed amplitude) failed 29 % of the walking time on simulated
   subject 0 (open loop) and blocked re-convergence; it now holds once the shape is learned.
2. ``phase_source: heel_strike`` depended on the oscillator (an oscillator at 2x the gait frequency
   made it never converge); the heel-strike timing is now judged on its own, and a lock at 2x or ½x
   is detected and reset from the median heel-strike interval.
Real walking: data/real_walking (tests/real_walking.py), strides looped end to end, scored from the
21st stride on.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from real_walking import RATE_HZ, load

from gait_phase import PhaseEstimator, PhaseEstimatorConfig
from gait_phase.heel_strike_timing import HeelStrikeTiming

TWO_PI = 2.0 * math.pi
ROOT = Path(__file__).resolve().parents[2]


def walk_real(est: PhaseEstimator, side: str, drop: float = 0.0, at=None):
    """Feed the looped recording; ``at(i, est)`` runs before sample i. Returns φ̂, the true phase, the
    convergence flags and the heel-strike sample indices."""
    ankle, true, hs = load(side).looped(8)
    keep = set(hs[np.random.default_rng(5).random(len(hs)) >= drop].tolist())
    phi, conv = np.empty(len(ankle)), np.empty(len(ankle), dtype=bool)
    for i, a in enumerate(np.radians(ankle).tolist()):
        if at is not None:
            at(i, est)
        if i in keep:
            est.heel_strike(i / RATE_HZ)
        p = est.update(i / RATE_HZ, a)
        phi[i], conv[i] = p.phi, p.converged
    return phi, true, conv, hs


def error_pct(phi, true):
    return np.abs((phi - true + math.pi) % TWO_PI - math.pi) * (100.0 / TWO_PI)


# ---- defect 1: the fit check --------------------------------------------------------------------

def _sim_fit(index: int, seconds: float = 120.0, shape_sd_deg: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    from orthosis_sim.population import Population
    from orthosis_sim.simulation import SimConfig, Simulation

    cfg = SimConfig.from_params_file(ROOT / "config" / "orthosis_sim.yaml")
    subject = Population(10, seed=0)[index]
    if shape_sd_deg is not None:
        subject = subject.with_(shape_sd_deg=shape_sd_deg)
    sim = Simulation(cfg, subject=subject, seed=index)
    est = PhaseEstimator(PhaseEstimatorConfig(sample_rate_hz=cfg.sample_rate_hz, phase_source="oscillator"))
    res, ok = [], []
    for _ in range(int(seconds * cfg.sample_rate_hz)):
        s = sim.step(0.0)
        for h in s.heel_strikes:
            est.heel_strike(h)
        est.update(s.t, s.angle_rad)
        res.append(est.fit_residual)
        ok.append(est.fit_ok)
    n = int(20.0 * cfg.sample_rate_hz)
    return np.asarray(res[n:]), np.asarray(ok[n:])


def test_the_fit_check_holds_on_a_simulated_subject_with_normal_stride_variability():
    """The audit found subject 0's residual over the 0.1 bound 29 % of the walking time, from
    stride-to-stride variability, not from an unlearned shape. The recalibrated person (issue 26,
    docs/person_model.md §7) exceeds it about 1 % of the time, as the real recording 0 %: the
    situation is reproduced with subject 0's shape variability at the top of the population's draw
    (shape_sd_deg 1.7 deg; measured 33 % over the bound). The check holds all the same."""
    res, ok = _sim_fit(0, shape_sd_deg=1.7)
    assert np.mean(res > 0.1) > 0.15  # the situation of the defect is reproduced
    assert ok.mean() >= 0.99


@pytest.mark.parametrize("side", ["left", "right"])
def test_the_fit_check_still_keeps_a_cold_start_from_converging_before_the_shape_is_learned(side):
    """On real walking the residual first falls below 0.1 after about 7 s; convergence comes after."""
    est = PhaseEstimator(PhaseEstimatorConfig(phase_source="oscillator"))
    first_fit: list[int] = []

    def watch(i: int, e: PhaseEstimator) -> None:
        if not first_fit and e._shape_learned:
            first_fit.append(i)

    phi, true, conv, hs = walk_real(est, side, at=watch)
    first_conv = int(np.argmax(conv))
    assert first_fit and first_conv >= first_fit[0]
    assert first_fit[0] >= 3 * RATE_HZ  # the residual is not small from the start: the check still bites


# ---- defect 2: heel-strike timing independent of the oscillator ----------------------------------

@pytest.mark.parametrize("source", ["heel_strike", "hybrid"])
def test_heel_strike_timing_converges_with_the_oscillator_held_at_twice_the_gait_frequency(source):
    """The oscillator's frequency is held at twice the gait's (period 0.56 s for a 1.12-s stride) before
    every sample. Before the fix, 'heel_strike' judged its heel strikes by the oscillator and never
    converged; now the timing alone decides."""
    est = PhaseEstimator(PhaseEstimatorConfig(phase_source=source))

    def pin(i: int, e: PhaseEstimator) -> None:
        e.osc.omega = 2.0 * TWO_PI / 1.12

    phi, true, conv, hs = walk_real(est, "right", at=pin)
    assert est.period < 0.6 and est.counters.lock_resets > 0  # held at the harmonic, detected every time
    assert conv[hs[5]:].all()
    e = error_pct(phi, true)[hs[20]:]
    assert np.sqrt(np.mean(e**2)) <= 1.0 and e.max() <= 3.0


def test_an_oscillator_locked_at_twice_the_gait_frequency_is_restarted_at_the_median_interval():
    """0.3 s after the 21st heel strike the pool is put into the 2x lock (harmonics 2 and 4 moved to
    oscillators 1 and 2, ω doubled). Before the fix its period was 0.57 s three seconds later; now the
    lock is detected at two heel strikes and the oscillators restart at the median interval."""
    ankle, true, hs = load("right").looped(8)
    when = int(hs[20]) + 30

    def force(i: int, e: PhaseEstimator) -> None:
        if i == when:
            o = e.osc
            al, ph = o.alpha, o.phi
            o.omega *= 2.0
            o.alpha = [al[1], al[3], 0.0, 0.0, 0.0]
            o.phi = [ph[1], ph[3], 0.0, 0.0, 0.0]

    est = PhaseEstimator(PhaseEstimatorConfig(phase_source="oscillator"))
    periods: list[float] = []
    walk_real(est, "right", at=lambda i, e: (force(i, e), periods.append(e.period)))
    assert est.counters.lock_resets == 1
    median = float(np.median(np.diff(hs[:20]))) / RATE_HZ
    assert abs(periods[when + 300] / median - 1.0) <= 0.15


def test_a_lock_at_half_the_gait_frequency_is_detected():
    cfg = PhaseEstimatorConfig(phase_source="hybrid", min_frequency_hz=0.3, max_frequency_hz=0.5,
                               initial_frequency_hz=0.45)
    est = PhaseEstimator(cfg)
    phi, true, conv, hs = walk_real(est, "left")
    assert est.counters.lock_resets >= 1
    assert conv[hs[5]:].all()  # the timing does not care


# ---- the hybrid across missed heel strikes ---------------------------------------------------------

@pytest.mark.parametrize("side", ["left", "right"])
def test_the_hybrid_holds_across_missed_heel_strikes_where_plain_timing_fails(side):
    """10 % of the heel strikes removed: the plain timing sits at 2π for a stride (error to 50 %),
    the hybrid goes on at the oscillator's pace."""
    e = {}
    for source in ("heel_strike", "hybrid"):
        phi, true, conv, hs = walk_real(PhaseEstimator(PhaseEstimatorConfig(phase_source=source)), side, drop=0.1)
        e[source] = error_pct(phi, true)[hs[20]:]
    assert e["heel_strike"].max() > 40.0
    assert np.sqrt(np.mean(e["hybrid"] ** 2)) <= 1.2 and e["hybrid"].max() <= 4.0


# ---- the timing's worked values --------------------------------------------------------------------

def test_heel_strike_timing_worked_values():
    tm = HeelStrikeTiming(median_window=9, refractory_fraction=0.5, min_period=0.4, max_period=3.3)
    assert tm.judge(10.0).strides == 0 and not tm.known
    v = tm.judge(11.0)
    assert v.strides == 1 and tm.interval == 1.0
    assert tm.judge(11.3).reason == "refractory"  # 0.3 s < 0.5 x the median 1.0 s
    v = tm.judge(12.1)
    assert v.strides == 1 and v.error == pytest.approx(TWO_PI * (1.0 - 1.1 / 1.0))  # −0.628 rad: late
    assert tm.median == pytest.approx(1.05)
    v = tm.judge(14.2)  # 2.1 s = 2 medians: one heel strike missed; T stays 1.1 s
    assert v.strides == 2 and v.error == pytest.approx(TWO_PI * (1.0 - 2.1 / 2.2)) and tm.interval == pytest.approx(1.1)
    assert tm.fraction(14.75) == pytest.approx(0.5)
    assert tm.judge(13.0).reason == "stale"
