"""pi2aan-sweep: the design, the overrides it makes, and a small grid end to end (table + figure)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from insilico_study.sweep import Vary, design, parse_vary, point_overrides, run_sweep

ROOT = Path(__file__).resolve().parents[2]
TINY = {"session_manager": {"short": dict(bsln_s=30.0, break_s=5.0, training_s=30.0, n_training=2,
                                          pt_delays_s=(5.0, 15.0), pt_s=10.0, ramp_s=5.0, bsln_window_s=20.0,
                                          pt_window_s=8.0)}}


def test_parse_vary_ranges_lists_and_errors():
    assert parse_vary("person.torque_perception_nm=0.05:1.0") == Vary("person.torque_perception_nm", 0.05, 1.0)
    assert parse_vary("pi2aan_learner.sigma=0.01:0.1:log").log
    assert parse_vary("pi2aan_learner.cost_error=raw,deadband").values == ("raw", "deadband")
    assert parse_vary("phase_estimator.phase_source=oscillator,heel_strike").values == ("oscillator", "heel_strike")
    with pytest.raises(ValueError, match="did you mean 'person.torque_perception_nm'"):
        parse_vary("person.torque_perseption_nm=0.1:1")
    with pytest.raises(ValueError, match="expected a name person.X or NODE.X"):
        parse_vary("human.slack_rate=0.1:1")
    with pytest.raises(ValueError, match="expected LO < HI"):
        parse_vary("person.slack_rate=0.1:0.01")
    with pytest.raises(ValueError, match="LO > 0 for :log"):
        parse_vary("person.slack_rate=0:0.1:log")


def test_grid_and_latin_hypercube():
    a, b = Vary("person.slack_rate", 0.0, 1.0), Vary("pi2aan_learner.sigma", 0.01, 0.1, log=True)
    grid = design([a, b], None, 3, 1)
    assert len(grid) == 9 and sorted({p["person.slack_rate"] for p in grid}) == [0.0, 0.5, 1.0]
    assert sorted({round(p["pi2aan_learner.sigma"], 12) for p in grid}) == [0.01, round(math.sqrt(0.001), 12), 0.1]
    lhs = design([a, b], 8, 3, 1)
    assert len(lhs) == 8
    # a Latin hypercube: each of the 8 equal strata of each range holds exactly one point
    strata = sorted(int(p["person.slack_rate"] * 8) for p in lhs)
    assert strata == list(range(8))
    assert design([a, b], 8, 3, 1) == lhs and design([a, b], 8, 3, 2) != lhs  # seeded


def test_point_overrides_reach_the_configuration():
    from insilico_study.closed_loop import load_closed_loop_config

    over = point_overrides({"person.torque_perception_nm": 0.7, "pi2aan_learner.sigma": 0.05,
                            "impedance_controller.tau_max_nm": 3.0, "phase_estimator.phase_source": "heel_strike"},
                           TINY)
    cfg = load_closed_loop_config(ROOT / "config", "short", overrides={**over, "orthosis_sim": {**over["orthosis_sim"],
                                                                                      "subject_index": 2}})
    assert cfg.learner.sigma == 0.05 and cfg.impedance.tau_max_nm == 3.0
    assert cfg.phase.phase_source == "heel_strike"
    s = cfg.sim.make_subject()
    assert s.torque_perception_nm == 0.7 and s.name == "S02"  # the rest of subject 2 as drawn
    assert cfg.profile.training_s == 30.0


@pytest.mark.slow
def test_small_grid_writes_the_table_and_the_figure(tmp_path):
    vary = [parse_vary("person.torque_perception_nm=0.05,1.0")]
    rows = run_sweep(vary, 2, 4, tmp_path, samples=None, levels=2, config_dir=ROOT / "config", progress=False,
                     base=TINY)
    assert [r["point"] for r in rows] == ["p000", "p001"]
    assert [r["person.torque_perception_nm"] for r in rows] == [0.05, 1.0]
    for r in rows:
        assert 0.0 <= r["reached_compliance_T-1"] <= 1.0
        assert np.isfinite(r["on_time_T-1_pct"]) and np.isfinite(r["PT-1_minus_BSLN_deg"])
        assert r["mean_abs_tau_T_nm"] > 0.0
    csv = (tmp_path / "sweep.csv").read_text().splitlines()
    assert csv[0].startswith("point,person.torque_perception_nm,on_time_T-1_pct") and len(csv) == 3
    assert "| p001 | 1 |" in (tmp_path / "sweep.md").read_text()
    assert (tmp_path / "sensitivity.png").stat().st_size > 10_000 and (tmp_path / "sensitivity.svg").exists()
    # the same subjects at both points, only the fixed parameter differs
    import json

    s0 = json.loads((tmp_path / "points" / "p000" / "summary.json").read_text())
    s1 = json.loads((tmp_path / "points" / "p001" / "summary.json").read_text())
    assert s0["sessions"]["BSLN"]["rms_error_deg"] == s1["sessions"]["BSLN"]["rms_error_deg"]  # before any torque
    # an interrupted sweep resumes; another design into the same folder is refused
    rows2 = run_sweep(vary, 2, 4, tmp_path, levels=2, config_dir=ROOT / "config", progress=False, base=TINY,
                      resume=True)
    assert rows2 == rows
    with pytest.raises(ValueError, match="another sweep's design"):
        run_sweep([parse_vary("person.slack_rate=0.01,0.02")], 2, 4, tmp_path, levels=2, config_dir=ROOT / "config",
                  progress=False, base=TINY, resume=True)
