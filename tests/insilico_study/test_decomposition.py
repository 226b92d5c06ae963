"""J decomposed (insilico_study.decomposition): per-stride J in both cost frames, worked values, and the
floor of a frozen person measured in process."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from insilico_study.decomposition import FRAMES, decompose, frozen, j_stats, stride_costs
from orthosis_sim.subject import Subject
from pi2aan_controller.target import Target

CONFIG = Path(__file__).resolve().parents[2] / "config"
TARGET = Target.from_samples(10.0 * np.sin(np.linspace(0.0, 2 * math.pi, 200, endpoint=False)))


def _strides(n_strides: int = 5, n: int = 100) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Phase, stride index and validity of ``n_strides`` strides of ``n`` evenly spaced samples."""
    phase = np.tile(2 * math.pi * np.arange(n) / n, n_strides)
    stride = np.repeat(np.arange(n_strides), n)
    return phase, stride, np.ones(phase.size, dtype=bool)


def test_a_person_on_the_target_costs_nothing_in_either_frame():
    phase, stride, valid = _strides()
    theta = np.asarray([TARGET.target_at(p) for p in phase])
    J = stride_costs(phase, stride, valid, theta, TARGET, 10, 1.0)
    for f in FRAMES:
        assert J[f].size == 3  # the first and the last stride are partial
        np.testing.assert_allclose(J[f], 0.0, atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(offset=st.floats(-5.0, 5.0), db=st.sampled_from([None, 0.5, 1.0]))
def test_a_constant_offset_costs_its_dead_banded_size(offset, db):
    """Worked value: θ_m = θ_d − c everywhere gives J = |c| raw, max(|c| − θ_db, 0) dead-banded (3), (13)."""
    phase, stride, valid = _strides()
    theta = np.asarray([TARGET.target_at(p) for p in phase]) - offset
    expected = abs(offset) if db is None else max(abs(offset) - db, 0.0)
    J = stride_costs(phase, stride, valid, theta, TARGET, 10, db)
    for f in FRAMES:
        np.testing.assert_allclose(J[f], expected, atol=1e-9)


def test_a_phase_error_costs_in_real_time_only():
    """The estimate running 2 % of the cycle ahead of a person on the target: the real-time J sees θ_d's
    slope times the error, the stride frame (boundaries where the person's strides begin) sees nothing."""
    phase, stride, valid = _strides()
    theta = np.asarray([TARGET.target_at(p) for p in phase])
    ahead = (phase + 0.02 * 2 * math.pi) % (2 * math.pi)
    J = stride_costs(ahead, stride, valid, theta, TARGET, 10, None)
    np.testing.assert_allclose(J["stride"], 0.0, atol=1e-12)
    # 10 sin: θ_d(φ + δ) − θ_d(φ) ≈ 10 δ cos φ, RMS over the latter half ≈ 10 δ / √2
    assert J["real_time"] == pytest.approx(10 * 0.02 * 2 * math.pi / math.sqrt(2), rel=0.05)


def test_an_invalid_stride_is_not_scored():
    phase, stride, valid = _strides()
    valid[200] = False  # at the first sample of stride 2: stride 1 was not a roll-out
    theta = np.asarray([TARGET.target_at(p) for p in phase]) - 3.0
    J = stride_costs(phase, stride, valid, theta, TARGET, 10, None)
    assert J["real_time"].size == J["stride"].size == 2


def test_j_stats_worked_value():
    s = j_stats([[0.4, 0.4, 0.4, 0.4, 1.0, 1.0, 1.0, 1.0, 9.0], [0.2, 0.2, 0.2, 0.2]], beta_l=0.5, M=4)
    assert s.strides == 13
    assert s.mean_deg == pytest.approx((1.6 + 4.0 + 9.0 + 0.8) / 13)
    assert s.median_deg == pytest.approx(0.4)
    assert s.below_pct == pytest.approx(100 * 2 / 3)  # blocks 0.4, 1.0 and 0.2; the 9.0 is left over


def test_frozen_person_neither_learns_nor_varies():
    p = frozen(Subject.default(), variability=False)
    assert (p.b_fast, p.b_slow, p.knowledge_rate, p.a_slow) == (0.0, 0.0, 0.0, 1.0)
    assert (p.shape_sd_deg, p.motor_noise_nm, p.stride_time_cv, p.toe_off_sd) == (0.0, 0.0, 0.0, 0.0)
    assert frozen(Subject.default(), variability=True).shape_sd_deg == Subject.default().shape_sd_deg


@pytest.mark.slow
def test_the_floor_grows_with_variability_and_with_the_phase_estimate():
    """Subject 0 of seed 1, short T-1: a frozen person without variability at the true phase shows the
    learner almost nothing; variability adds to it, the estimated phase adds to that in real time."""
    res = decompose(CONFIG, "short", 1, [0])
    mean = {c: {f: float(np.mean(res[c][f][0])) for f in FRAMES} for c in res if c != "lag"}
    assert mean["true, no variability"]["real_time"] < 0.1, mean
    assert mean["true"]["real_time"] > mean["true, no variability"]["real_time"] + 0.2, mean
    for src in ("hybrid", "oscillator"):
        assert mean[src]["real_time"] > mean["true"]["real_time"], mean
        assert -5.0 < res["lag"][src][0] < 0.0, res["lag"]  # behind: the foot switches' detection delay


def test_a_study_that_is_no_file_is_refused_before_the_run(tmp_path, capsys):
    from insilico_study.decomposition import main

    with pytest.raises(SystemExit) as exc:
        main(["--study", f"stride={tmp_path / 'summary.json'}"])
    assert exc.value.code == 2
    assert "expected a study's summary.json, no such file" in capsys.readouterr().err
