"""Core of orthosis_sim: baseline gait, plant, sensors, events, determinism, J_init."""

from __future__ import annotations

import csv
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sim_helpers import stride_costs, swing_peak_frac, target_deg  # noqa: E402

from gait_common.config import ConfigError
from orthosis_sim.human import Subject
from orthosis_sim.normative_gait import BaselineShape, stride_perturbation
from orthosis_sim.plant import AnklePlant
from orthosis_sim.population import Population
from orthosis_sim.simulation import SensorSample, SimConfig, Simulation

DEG = math.pi / 180
# The Schwartz et al. 2008 normative band is reference data that the project does not include:
# GAIT_NORMATIVE_CSV names a copy of schwartz2008_ankle_sagittal.csv to check the baseline against.
NORMATIVE = Path(os.environ["GAIT_NORMATIVE_CSV"]) if os.environ.get("GAIT_NORMATIVE_CSV") else None


def run(sim: Simulation, n: int, torque=0.0) -> list[SensorSample]:
    return [sim.step(torque) for _ in range(n)]


# ---- baseline gait ------------------------------------------------------------------------
def test_baseline_landmarks_of_normal_walking():
    """Heel strike ~0 %, loading PF, max stance DF, max PF at 60–67 %, max swing DF at 80–85 %."""
    b = BaselineShape().cycle(1000)
    u = np.arange(1000) / 1000
    assert -5.0 < b[0] < 1.0                                  # heel strike: near neutral, slightly PF
    i_load = np.argmin(b[:150])
    assert 0.02 < u[i_load] < 0.10 and b[i_load] < b[0] - 2.0  # loading-response plantarflexion
    i_st = np.argmax(b[:600])
    assert 0.40 < u[i_st] < 0.52 and 8.0 < b[i_st] < 16.0    # max stance dorsiflexion
    i_pf = np.argmin(b)
    assert 0.60 < u[i_pf] < 0.67 and -20.0 < b[i_pf] < -8.0  # max plantarflexion near toe-off
    assert 0.80 <= swing_peak_frac(b) <= 0.85                 # max swing dorsiflexion
    assert 1.0 < b[int(swing_peak_frac(b) * 1000)] < 7.0


def test_baseline_inside_normative_band_at_least_90_percent():
    """Checked against the Schwartz et al. 2008 band (reference data, not part of the project)."""
    if NORMATIVE is None or not NORMATIVE.is_file():
        pytest.skip("GAIT_NORMATIVE_CSV does not name the normative band (reference data outside the project)")
    rows = [r for r in csv.DictReader(NORMATIVE.open()) if r["speed_class"] == "Slow"]
    pct = np.array([float(r["gait_cycle_pct"]) for r in rows])[:-1]
    lo = np.array([float(r["ankle_angle_lo_deg"]) for r in rows])[:-1]
    hi = np.array([float(r["ankle_angle_hi_deg"]) for r in rows])[:-1]
    sim = Simulation(SimConfig(), Subject.default())
    b = sim.baseline_cycle(1000)[(pct * 10).astype(int)]
    inside = np.mean((b >= lo) & (b <= hi))
    assert inside >= 0.90, f"only {inside:.0%} of the cycle inside the band"


def test_stride_perturbation_joins_strides_and_has_the_stated_rms():
    rng = np.random.default_rng(0)
    u = np.linspace(0, 1, 401)
    p, dp = stride_perturbation(rng.standard_normal((4, 2)), u)
    assert p[0] == pytest.approx(0.0, abs=1e-12) and p[-1] == pytest.approx(0.0, abs=1e-9)
    assert dp[0] == pytest.approx(0.0, abs=1e-9)
    # slope is the derivative
    num = np.gradient(p, u)
    assert np.max(np.abs(num[5:-5] - dp[5:-5])) < 0.05 * np.max(np.abs(dp))


# ---- plant ----------------------------------------------------------------------------------
def _plant(k=20.0, substeps_rate=1000.0, fs=100.0):
    i = 0.013
    b = 2 * 0.6 * math.sqrt(k * i)
    return AnklePlant(np.array([k]), np.array([b]), i, 15.0, 0.7, substeps_rate, fs)


def test_plant_static_deflection_is_torque_over_stiffness():
    """Worked value: 1 N·m held on K = 20 N·m/rad settles at e = 0.05 rad, τ_o = 1 N·m."""
    p = _plant()
    for _ in range(300):
        z = p.step(0, 1.0, 0.0)
    assert z[0] == pytest.approx(0.05, rel=1e-6)
    assert z[2] == pytest.approx(1.0, rel=1e-6)


def test_plant_sample_step_equals_explicit_fixed_physics_steps():
    """One sample = n composed 1 kHz steps: compare with stepping them one by one."""
    p = _plant(fs=100.0)
    ph, ga = p.substep_matrices(0)
    z = np.zeros(4)
    u = np.array([0.7, -0.2])
    for _ in range(3):
        for _ in range(p.substeps):
            z = ph @ z + ga @ u
        zs = p.step(0, 0.7, -0.2)
    assert np.allclose(z, zs, rtol=1e-10, atol=1e-14)


def test_plant_zoh_step_matches_fine_rk4():
    p = _plant()
    ph, ga = p.substep_matrices(0)
    k, i, b, w, zt = 20.0, 0.013, 2 * 0.6 * math.sqrt(20.0 * 0.013), 2 * math.pi * 15, 0.7

    def f(z, u):
        return np.array([z[1], (-k * z[0] - b * z[1] + z[2] + u[1]) / i, z[3],
                         w * w * (u[0] - z[2]) - 2 * zt * w * z[3]])

    z0 = np.array([0.01, -0.2, 0.3, 5.0])
    u = np.array([1.0, 0.1])
    z, h = z0.copy(), 1e-3 / 200
    for _ in range(200):
        k1 = f(z, u)
        k2 = f(z + h / 2 * k1, u)
        k3 = f(z + h / 2 * k2, u)
        k4 = f(z + h * k3, u)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert np.allclose(ph @ z0 + ga @ u, z, rtol=1e-8, atol=1e-10)


def test_torque_loop_bandwidth_is_what_was_configured():
    """At the configured bandwidth the loop's gain is ~ −3 dB (2nd order, ζ = 0.7)."""
    fs = 1000.0
    p = AnklePlant(np.array([1e6]), np.array([1e3]), 0.013, 15.0, 0.7, 1000.0, fs)
    ts = np.arange(int(2.0 * fs)) / fs
    out = [p.step(0, math.sin(2 * math.pi * 15.0 * t), 0.0)[2] for t in ts]
    amp = np.max(np.abs(out[1000:]))
    assert 0.6 < amp < 0.8


# ---- sensors, events, determinism -----------------------------------------------------------
def test_same_seed_bit_identical_and_sample_calls_do_not_matter():
    a = Simulation(SimConfig(), seed=3)
    b = Simulation(SimConfig(), seed=3)
    sa = [a.step(0.5 * math.sin(i / 10)) for i in range(800)]
    sb = []
    for i in range(800):
        b.sample()
        sb.append(b.step(0.5 * math.sin(i / 10)))
        b.sample()
    assert sa == sb
    c = Simulation(SimConfig(), seed=4)
    assert [c.step(0.0) for _ in range(50)] != sa[:50]


def test_first_sample_is_t0_and_times_are_k_over_rate():
    sim = Simulation(SimConfig(sample_rate_hz=200.0))
    s0 = sim.sample()
    assert s0.t == 0.0 and s0.true_phase == 0.0 and s0.walking
    s = run(sim, 5)
    assert [x.t for x in s] == [k / 200.0 for k in range(1, 6)]


def test_motor_noise_is_the_ornstein_uhlenbeck_recursion_of_lfilter():
    """m_k = ρ m_{k−1} + c n_k across noise blocks, bit for bit what scipy.signal.lfilter gives."""
    import copy

    from scipy.signal import lfilter

    sim = Simulation(SimConfig(), None, 7)
    rng = copy.deepcopy(sim._r_noise)
    last = sim._motor_last = 0.25
    for _ in range(3):
        sim._refill_noise()
        z = rng.standard_normal((len(sim._noise), 3))
        want = lfilter([sim._ou_in], [1.0, -sim._ou_rho], z[:, 0], zi=[sim._ou_rho * last])[0]
        assert sim._noise == want.tolist()
        assert sim._noise_angle == (sim._angle_sd * z[:, 1]).tolist()
        last = float(want[-1])
    # worked value: one step from m = 0.25 with n = 0 is ρ·0.25
    assert sim._ou_rho * 0.25 + sim._ou_in * 0.0 == pytest.approx(
        0.25 * math.exp(-sim.dt / sim.subject.motor_noise_tc_s)
    )


def test_encoder_quantisation_and_sensor_noise():
    cfg = SimConfig(encoder_counts_per_rev=4000, angle_noise_deg=0.0)
    sim = Simulation(cfg, seed=1)
    q = 2 * math.pi / 4000
    for s in run(sim, 300):
        assert abs(s.angle_rad / q - round(s.angle_rad / q)) < 1e-6
        assert abs(s.angle_rad - s.true_angle_rad) <= q / 2 + 1e-12


def test_events_one_heel_strike_and_toe_off_per_stride_with_latency():
    sim = Simulation(SimConfig(), seed=2)
    S = run(sim, 3000)
    ph = np.array([s.true_phase for s in S])
    hs = [e for s in S for e in s.heel_strikes]
    to = [e for s in S for e in s.toe_offs]
    true_hs = [S[i].t for i in np.nonzero(np.diff(ph) < -np.pi)[0] + 1]
    assert abs(len(hs) - len(true_hs)) <= 1 and abs(len(to) - len(true_hs)) <= 1
    lat = [min(h - t for h in hs if h >= t - 0.02) for t in true_hs[:-1]]
    assert -sim.dt < np.min(lat) and np.mean(lat) < 0.03  # the first sample of a stride is at most dt after the true HS
    for s in S:  # every event lies in (t - dt, t]
        for e in s.heel_strikes + s.toe_offs:
            assert s.t - sim.dt < e <= s.t
    # toe off near 62 % of the stride
    for t_h, t_o in zip(hs, [x for x in to if x > hs[0]]):
        assert 0.55 < (t_o - t_h) / 1.1 < 0.70


def test_missed_and_spurious_events_at_configured_rates():
    cfg = SimConfig(event_miss_rate=0.2, event_spurious_rate=0.1)
    S = run(Simulation(cfg, seed=5), 30000)
    strides = int(np.sum(np.diff([s.true_phase for s in S]) < -np.pi))
    n_hs = sum(len(s.heel_strikes) for s in S)
    assert 0.80 * strides < n_hs < 1.0 * strides  # ≈ 0.8 + 0.1 = 0.9 per stride
    assert n_hs != strides


def test_walking_off_finishes_the_stride_then_stands_and_resumes_with_heel_strike():
    sim = Simulation(SimConfig(), seed=1)
    run(sim, 50)
    sim.set_walking(False)
    S = run(sim, 200)
    idx = next(i for i, s in enumerate(S) if not s.walking)
    assert all(s.walking for s in S[:idx]) and not any(s.walking for s in S[idx:])
    assert S[idx - 1].true_phase > 5.5  # the stride was completed
    assert all(s.heel_switch and s.toe_switch and s.true_phase == 0.0 for s in S[idx:])
    assert not any(s.heel_strikes or s.toe_offs for s in S[idx + 10:])
    sim.set_walking(True)
    s = sim.step(0.0)
    assert s.walking and s.true_phase == 0.0


def test_transparent_orthosis_J_init_is_the_papers_2_5_deg():
    """Sec. III-A / reading note 15: baseline + 5 deg Gaussian (σ = 7 %) at the swing peak → J ≈ 2.5 deg."""
    for subject in [Subject.default(), *Population(3, seed=0)]:
        sim = Simulation(SimConfig(), subject, seed=7)
        S = run(sim, 4000)
        tgt = target_deg(sim.baseline_cycle(1000))
        J = stride_costs(np.array([s.true_phase for s in S]), np.array([s.angle_rad for s in S]) / DEG, tgt)
        assert len(J) > 25
        assert 2.2 <= J.mean() <= 2.8, f"{subject.name}: J_init = {J.mean():.2f}"


def test_nan_command_is_refused():
    with pytest.raises(ValueError, match="not finite"):
        Simulation(SimConfig()).step(float("nan"))


@pytest.mark.parametrize(
    "changes, name",
    [
        ({"physics_rate_hz": 1050.0}, "physics_rate_hz"),
        ({"physics_rate_hz": 500.0}, "physics_rate_hz"),
        ({"sample_rate_hz": 2000.0}, "sample_rate_hz"),
        ({"velocity_cutoff_hz": 60.0}, "velocity_cutoff_hz"),
        ({"event_miss_rate": 0.9}, "event_miss_rate"),
    ],
)
def test_bad_config_names_the_parameter(changes, name):
    with pytest.raises(ConfigError, match=name):
        SimConfig(**changes)


def test_params_file_is_valid(repo_root):
    cfg = SimConfig.from_params_file(repo_root / "config" / "orthosis_sim.yaml")
    assert cfg.sample_rate_hz == 100.0


@settings(max_examples=25, deadline=None)
@given(st.floats(-5.0, 5.0), st.floats(0.0, 1.0))
def test_deflection_has_the_sign_of_the_torque(tau, _):
    """Dorsiflexion positive: a positive torque never lowers the ankle below the intended angle."""
    p = _plant()
    for _ in range(100):
        z = p.step(0, tau, 0.0)
    assert z[0] * tau >= 0.0


@pytest.mark.parametrize("rate, physics", [(400.0, 1200.0), (1000.0, 1000.0), (200.0, 2000.0)])
def test_other_sample_and_physics_rates_give_the_same_gait(rate, physics):
    """The strides are drawn per stride, so other rates walk the same strides: J of the unassisted
    person against a 5-deg bump (2.99 deg at 100 Hz, seed 2: the bump plus the person's variability)
    moves only by the sampling and the motor noise's discretisation."""

    def mean_j(rate, physics):
        sim = Simulation(SimConfig(sample_rate_hz=rate, physics_rate_hz=physics), seed=2)
        S = run(sim, int(8 * rate))
        tgt = target_deg(sim.baseline_cycle(1000))
        J = stride_costs(np.array([s.true_phase for s in S]), np.array([s.angle_rad for s in S]) / DEG, tgt)
        assert sim.plant.substeps == int(physics / rate)
        return J.mean()

    j = mean_j(rate, physics)
    assert 2.5 <= j <= 3.4
    assert abs(j - mean_j(100.0, 1000.0)) <= 0.1


def test_plant_zoh_of_the_whole_table_equals_one_expm_per_entry():
    """The stacked exponential of the plant's set-up gives, entry by entry, the same bits as one
    scipy expm per matrix (what the table was built from before)."""
    from scipy.linalg import expm

    from orthosis_sim.plant import _continuous, _zoh

    h = 1e-3
    mats = [_continuous(k, 0.05 + 0.01 * k, 0.013, 2 * math.pi * 15, 0.7) for k in np.linspace(5.0, 80.0, 9)]
    for (a, bm), (ph, ga) in zip(mats, _zoh(mats, h)):
        m = np.zeros((6, 6))
        m[:4, :4] = a
        m[:4, 4:] = bm
        e = expm(m * h)
        assert np.array_equal(ph, e[:4, :4]) and np.array_equal(ga, e[:4, 4:])
