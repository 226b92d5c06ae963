"""The estimator on the simulated orthosis and wearer (orthosis_sim.simulation.Simulation), zero torque."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gait_phase import PhaseEstimator, PhaseEstimatorConfig
from orthosis_sim.human import Subject

sim_mod = pytest.importorskip("orthosis_sim.simulation")

TWO_PI = 2.0 * math.pi
#: a walker whose strides vary little: a quarter of the calibrated shape variability and light motor noise
CONSISTENT = Subject.default().with_(shape_sd_deg=0.25, motor_noise_nm=0.02, motor_noise_tc_s=0.03)


def _phase_errors(repo_root, seed: int, subject, miss: float, **estimator) -> tuple[np.ndarray, np.ndarray, int]:
    """|φ̂ − φ| in cycles from convergence on, the convergence flags, and the true strides before it."""
    cfg = sim_mod.SimConfig.from_params_file(repo_root / "config" / "orthosis_sim.yaml").replace(
        event_miss_rate=miss, event_spurious_rate=miss
    )
    sim = sim_mod.Simulation(cfg, subject=subject, seed=seed)
    pcfg = PhaseEstimatorConfig.from_params_file(repo_root / "config" / "gait_phase.yaml").replace(
        sample_rate_hz=cfg.sample_rate_hz, **{"phase_source": "oscillator", **estimator}
    )
    est = PhaseEstimator(pcfg)
    phi, true, conv = [], [], []
    for _ in range(int(60 * cfg.sample_rate_hz)):
        s = sim.step(0.0)
        for h in s.heel_strikes:
            est.heel_strike(h)
        p = est.update(s.t, s.angle_rad)
        phi.append(p.phi)
        true.append(s.true_phase)
        conv.append(p.converged)
    phi, true, conv = np.array(phi), np.array(true), np.array(conv)
    first = int(np.argmax(conv))
    assert conv.any()
    before = int(np.sum(np.diff(true[: first + 1]) < -math.pi))
    e = np.abs((phi - true + math.pi) % TWO_PI - math.pi)[first:] / TWO_PI
    return e, conv[first:], before


@pytest.mark.parametrize("seed", [0, 2])
def test_bounds_hold_on_a_consistent_walker_with_missed_and_spurious_heel_strikes(seed, repo_root):
    """The oscillator estimator on a walker whose strides vary little (0.25 deg of shape variability,
    a quarter of the calibrated person's)."""
    walker = CONSISTENT
    e, conv, before = _phase_errors(repo_root, seed, walker, 0.05)
    assert before <= 10
    assert np.sqrt(np.mean(e**2)) <= 0.02
    assert e.max() <= 0.05
    assert conv.mean() >= 0.98


@pytest.mark.parametrize("seed", [0, 2])
def test_on_the_calibrated_person_heel_strike_timing_beats_the_oscillator(seed, repo_root):
    """With the stride-to-stride variability of real walkers (docs/person_model.md, calibration) the
    oscillator's phase error grows to about 2.7 % RMS (measured 2.67–2.76 %, up to 8 %); the phase
    from heel-strike timing stays near 1.3 % while no heel strike is missed (docs/gait_phase.md)."""
    osc, _, _ = _phase_errors(repo_root, seed, Subject.default(), 0.0)
    hs, conv, _ = _phase_errors(repo_root, seed, Subject.default(), 0.0, phase_source="heel_strike")
    rms_osc, rms_hs = np.sqrt(np.mean(osc**2)), np.sqrt(np.mean(hs**2))
    assert rms_hs <= 0.02 and hs.max() <= 0.06 and conv.mean() >= 0.98, (rms_hs, hs.max())
    assert rms_osc <= 0.035, rms_osc
    assert rms_hs < 0.7 * rms_osc, (rms_hs, rms_osc)


def test_a_rest_loses_convergence_and_walking_again_reconverges_within_10_strides(repo_root):
    """On the consistent walker; the calibrated person's strides vary so much that the oscillator's
    fit needs 17 strides to reconverge here (seed 1, docs/gait_phase.md)."""
    cfg = sim_mod.SimConfig.from_params_file(repo_root / "config" / "orthosis_sim.yaml")
    sim = sim_mod.Simulation(cfg, subject=CONSISTENT, seed=1)
    est = PhaseEstimator(
        PhaseEstimatorConfig.from_params_file(repo_root / "config" / "gait_phase.yaml").replace(
            sample_rate_hz=cfg.sample_rate_hz
        )
    )
    fs = cfg.sample_rate_hz
    phi, true, conv, walking = [], [], [], []
    for n in range(int(110 * fs)):
        if n == int(40 * fs):
            sim.set_walking(False)
        if n == int(70 * fs):
            sim.set_walking(True)
        s = sim.step(0.0)
        for h in s.heel_strikes:
            est.heel_strike(h)
        p = est.update(s.t, s.angle_rad)
        phi.append(p.phi)
        true.append(s.true_phase)
        conv.append(p.converged)
        walking.append(s.walking)
    conv, walking, true, phi = map(np.array, (conv, walking, true, phi))
    assert conv[int(35 * fs)]
    assert not conv[int(50 * fs): int(70 * fs)].any()  # resting: not converged
    resume = int(70 * fs) + int(np.argmax(walking[int(70 * fs):]))
    again = resume + int(np.argmax(conv[resume:]))
    assert conv[resume:].any()
    assert int(np.sum(np.diff(true[resume: again + 1]) < -math.pi)) <= 10
    e = np.abs((phi - true + math.pi) % TWO_PI - math.pi)[again:] / TWO_PI
    assert np.sqrt(np.mean(e**2)) <= 0.02 and e.max() <= 0.05
