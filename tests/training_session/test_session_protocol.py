"""training_session.protocol: the plan of Sec. III-C on the session clock."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gait_common.config import ConfigError
from gait_common.contract import PLAN_TOPIC
from training_session.protocol import Plan, ProfileConfig, load_profile, make_plan

CONFIG = Path(__file__).resolve().parents[2] / "config" / "session.yaml"


def test_paper_profile_matches_sec_iii_c():
    plan = make_plan(load_profile(CONFIG, "paper"), 0.0, "paper")
    walking = [b.label for b in plan.bouts if b.walking]
    assert walking == ["BSLN", "T-1", "T-2", "T-3", "T-4", "PT-1", "PT-2", "PT-3"]
    assert plan.bout("BSLN").end == 300.0
    assert [plan.bout(f"T-{i}").end - plan.bout(f"T-{i}").start for i in range(1, 5)] == [600.0] * 4
    # four 1-min breaks: before T-1 and between the T sessions
    assert sum(1 for b in plan.bouts if b.label == "break") == 4
    t4_end = plan.bout("T-4").end
    assert [plan.bout(f"PT-{i}").start - t4_end for i in (1, 2, 3)] == [60.0, 600.0, 1200.0]
    # Sec. III-E windows: last 9 minutes of T, last minute of PT and of BSLN
    assert plan.bout("T-2").end - plan.bout("T-2").analysis_start == pytest.approx(540.0)
    assert plan.bout("PT-3").end - plan.bout("PT-3").analysis_start == 60.0
    assert plan.bout("BSLN").analysis_start == 240.0
    assert all(b.assist == b.label.startswith("T-") for b in plan.bouts)


def test_plan_is_gap_free_and_bout_lookup_matches_linear_scan():
    plan = make_plan(load_profile(CONFIG, "short"), 5.0, "short")
    for a, b in zip(plan.bouts, plan.bouts[1:]):
        assert a.end == b.start
    for t in [4.9, 5.0, 64.99, 65.0, 100.0, plan.end - 1e-9, plan.end, 1e9]:
        expect = next((b for b in plan.bouts if b.start <= t < b.end), None)
        assert plan.bout_at(t) is expect


def test_json_roundtrip_and_malformed_plan():
    plan = make_plan(ProfileConfig(), 0.0, "paper")
    assert Plan.from_json(plan.to_json()) == plan
    with pytest.raises(ValueError, match=PLAN_TOPIC):
        Plan.from_json("{not json")
    with pytest.raises(ValueError, match="overlap"):
        Plan.from_json(json.dumps({"bouts": [
            {"label": "a", "start": 0, "end": 10, "walking": True, "assist": False},
            {"label": "b", "start": 5, "end": 20, "walking": True, "assist": False}]}))


def test_bad_profile_refused():
    with pytest.raises(ConfigError, match="'pt_delays_s'.*overlap"):
        ProfileConfig(pt_delays_s=(60.0, 100.0), pt_s=120.0)
    with pytest.raises(ConfigError, match="'profile'.*short, paper"):
        load_profile(CONFIG, "long")
    with pytest.raises(ConfigError, match="'training_s'"):
        ProfileConfig(training_s=0.0)
