"""The reproduction matrix: each Sec. IV finding judged from a summary as the docstring defines it,
and the phase floor measured in the closed loop."""

from __future__ import annotations

import pytest

from insilico_study.reproduce import FINDINGS, findings, runs

WINDOWS = {"T-1": (100.0, 200.0), "T-2": (210.0, 310.0), "T-3": (320.0, 420.0), "T-4": (430.0, 530.0)}


def _subject(on_t1: float, modes: list[tuple[float, str]], g_t1: list[float]) -> dict:
    return {
        "intervention_on_time_pct": {"T-1": on_t1, "T-2": 50.0, "T-3": 40.0, "T-4": 30.0},
        "g_centers_max_intervention": {"T-1": g_t1},
        "evaluation_strides": [{"t": t, "J_deg": 1.0, "mode": m, "g_centers": []} for t, m in modes],
    }


def _summary(subjects: list[dict], on_time: dict, b1: float, b2: float, p_bonf: float) -> dict:
    return {
        "subjects": subjects,
        "intervention_on_time_pct": on_time,
        "regression": {"B1_g_latter_half_per_session": {"slope": b1, "p": 0.04},
                       "B2_on_time_pct_per_session": {"slope": b2, "p": None}},
        "t_tests_pt_vs_bsln": {k: {"p_bonferroni": p_bonf, "mean_diff_deg": -0.5} for k in ("PT-1", "PT-2", "PT-3")},
    }


SWING_PEAK = [0.02, 0.02, 0.02, 0.02, 0.02, 0.05, 0.15, 0.25, 0.12, 0.03]


def test_every_finding_reproduced():
    alternating = [(110.0, "intervention"), (150.0, "compliance"), (180.0, "intervention")]
    s = [_subject(60.0, alternating, SWING_PEAK), _subject(80.0, alternating, SWING_PEAK),
         _subject(100.0, [], SWING_PEAK)]
    f = findings(_summary(s, {"T-1": 80.0, "T-2": 50.0, "T-3": 40.0, "T-4": 30.0}, -0.01, -15.0, 0.001), WINDOWS)
    assert set(f) == set(FINDINGS)
    assert all(v["reproduced"] for v in f.values()), f
    assert f["compliance reached in T-1"]["value"] == "2/3 subjects"
    assert f["periods alternate"]["value"] == "2/3 subjects"
    assert f["T-1 landscape peaks in swing"]["value"] == "peak φ_8 = 0.250 /deg, stance mean 0.020 /deg"
    assert "p = —" in f["B2 < 0"]["value"]


def test_a_controller_that_never_relaxes_reproduces_nothing_but_retention():
    flat_stance = [0.05] * 10
    s = [_subject(100.0, [(150.0, "intervention")], flat_stance) for _ in range(3)]
    f = findings(_summary(s, {k: 100.0 for k in WINDOWS}, 0.001, 0.0, 0.001), WINDOWS)
    assert [k for k, v in f.items() if v["reproduced"]] == ["PT below BSLN"]
    assert f["compliance most of T-4"]["value"] == "on-time 100, 100, 100, 100 %"


def test_a_return_to_intervention_across_bouts_is_not_an_alternation():
    """Each T session starts in intervention (Sec. III-D): compliance at the end of T-1 followed by
    the reset of T-2 is not a period of intervention that compliance gave way to."""
    modes = [(190.0, "compliance"), (220.0, "intervention")]
    f = findings(_summary([_subject(90.0, modes, SWING_PEAK)], {k: 90.0 for k in WINDOWS}, -0.01, -1.0, 0.01), WINDOWS)
    assert not f["periods alternate"]["reproduced"]


@pytest.mark.slow
def test_the_phase_floor_is_measured_in_the_closed_loop():
    from insilico_study.phase_floor import measure_phase_floor

    pf = measure_phase_floor(profile="short", seed=1, until=200.0)
    assert pf.samples > 10_000
    assert -5.0 < pf.lag_pct < 5.0 and 0.0 < pf.jitter_pct < 20.0
    assert pf.floor_deadband_deg <= pf.floor_raw_deg


def test_the_cost_frame_and_the_phase_source_are_readings_of_the_matrix(repo_root):
    """Reading note 19 and the phase source, one at a time next to the four principal readings; each
    run's overrides load as a closed-loop configuration (a misspelt key or value would be refused)."""
    from insilico_study.closed_loop import load_closed_loop_config

    matrix = runs()
    assert [f for _, _, f in matrix][:4] == ["reading_1", "reading_2", "reading_3", "reading_4"]
    by_name = {name: over for name, over, _ in matrix}
    assert by_name["J (13) in real time"] == {"pi2aan_learner": {"epoch_cost_frame": "real_time"}}
    assert by_name["(7) and (13) in real time"]["pi2aan_learner"]["segment_cost_frame"] == "real_time"
    assert by_name["phase from the oscillator (the paper)"] == {"phase_estimator": {"phase_source": "oscillator"}}
    assert len({f for _, _, f in matrix}) == len(matrix)
    for _, over, _ in matrix:
        cfg = load_closed_loop_config(repo_root / "config", "short", 1, overrides=over)
        for node, values in over.items():
            for key, value in values.items():
                assert getattr(cfg.by_node()[node], key) == value
