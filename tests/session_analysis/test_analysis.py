"""The analysis of a synthetic bag with known errors, modes and landscapes returns those numbers."""

from __future__ import annotations

import json
import math
import subprocess

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rostest_utils import executable
from synthetic_session import SyntheticSession, expected_rms, write_session

from session_analysis import session_data, strides
from session_analysis.session_data import load_session
from session_analysis.statistics import analyse_session, group_statistics
from session_analysis.strides import on_time_fraction, stride_errors
from session_analysis.summary import summary_dict


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    cfg = SyntheticSession()
    bag = tmp_path_factory.mktemp("syn") / "subject1"
    expected = write_session(bag, cfg)
    return cfg, bag, expected


def test_rms_errors_per_bout_are_the_known_ones(synthetic):
    cfg, bag, _ = synthetic
    res = analyse_session(load_session(bag))
    assert list(res.bouts) == ["BSLN", "T-1", "T-2", "T-3", "T-4", "PT-1", "PT-2", "PT-3"]
    for label, b in res.bouts.items():
        full, latter = expected_rms(cfg, label)
        assert b.rms_error_deg == pytest.approx(full, abs=1e-3), label
        assert b.rms_latter_deg == pytest.approx(latter, abs=1e-3), label
        assert b.errors.n > 0
        # every stride fully inside the analysis window, long strides (2.5 × median) dropped
        assert np.all(b.errors.start >= b.window[0]) and np.all(b.errors.duration < 1.6 * cfg.stride_s)


def test_stride_counts_follow_the_analysis_window(synthetic):
    cfg, bag, expected = synthetic
    res = analyse_session(load_session(bag))
    plan = {b["label"]: b for b in expected["plan"]["bouts"]}
    t1 = plan["T-1"]
    # the window is [analysis_start, end): 27 s of 1-s strides, minus the long one(s), minus the cut last one
    assert res.bouts["T-1"].window == (t1["analysis_start"], t1["end"])
    assert 20 <= res.bouts["T-1"].errors.n <= 26


def test_on_time_and_stiffest_intervention_landscape_are_the_known_ones(synthetic):
    cfg, bag, expected = synthetic
    res = analyse_session(load_session(bag))
    for lab in ("T-1", "T-2", "T-3", "T-4"):
        assert res.on_time_pct[lab] == pytest.approx(expected["on_time_pct"][lab], abs=1e-6)
        # the stiffer landscapes published in compliance mode must not count
        assert res.g_max_intervention[lab] == pytest.approx(expected["g_max"][lab], abs=1e-12)
    # J of every evaluation stride is the bout's error scale, paired with a landscape
    assert res.evaluations and all(J == pytest.approx(cfg.c(lab)) for t, J, g, m in res.evaluations
                                   for lab, (a, b) in res.t_bouts.items() if a <= t < b)


def test_summary_contract_figures_and_report(synthetic, tmp_path):
    cfg, bag, expected = synthetic
    out = tmp_path / "out"
    proc = subprocess.run([executable("pi2aan-analyze"), str(bag), "--out", str(out)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    for lab in ("BSLN", "T-1", "T-4", "PT-3"):
        assert summary["sessions"][lab]["rms_error_deg"] == pytest.approx(expected_rms(cfg, lab)[0], abs=1e-3)
        assert summary["sessions"][lab]["strides"] > 0
    assert set(summary["intervention_on_time_pct"]) == {"T-1", "T-2", "T-3", "T-4"}
    assert summary["intervention_on_time_pct"]["T-3"] == pytest.approx(expected["on_time_pct"]["T-3"])
    assert len(summary["g_centers_max_intervention"]["T-4"]) == cfg.P
    evals = summary["subjects"][0]["evaluation_strides"]
    assert evals and all(len(e["g_centers"]) == cfg.P and e["mode"] in ("intervention", "compliance") for e in evals)
    # B2: on-time falls by ~20 %/session in the synthetic bag
    assert summary["regression"]["B2_on_time_pct_per_session"]["slope"] == pytest.approx(-20.0, abs=3.0)
    for name in summary["figures"]:
        png = out / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    report = (out / "report.md").read_text()
    assert "T-4" in report and "Bonferroni" in report


def test_group_statistics_of_several_subjects(tmp_path):
    """Three subjects whose PT errors are below their BSLN by known amounts: the group mean,
    the SE over subjects, and a t-test over the subjects' differences."""
    results = []
    shifts = (0.0, 0.1, 0.25)
    for k, s in enumerate(shifts):
        cfg = SyntheticSession(rate_hz=100.0, error_deg=(("BSLN", 2.5 + s), ("T-1", 1.5), ("T-2", 1.2), ("T-3", 1.0),
                                                         ("T-4", 0.8), ("PT-1", 1.0 + s), ("PT-2", 1.2 + 2 * s),
                                                         ("PT-3", 1.4 + s)))
        write_session(tmp_path / f"s{k}", cfg)
        results.append(analyse_session(load_session(tmp_path / f"s{k}")))
    g = group_statistics(results)
    full = lambda c: c * math.sqrt(1.125)  # noqa: E731  RMS of c(1 + 0.5 sin φ) over a cycle
    assert g.rms_mean["BSLN"] == pytest.approx(np.mean([full(2.5 + s) for s in shifts]), abs=1e-3)
    assert g.rms_se["BSLN"] == pytest.approx(np.std([full(2.5 + s) for s in shifts], ddof=1) / math.sqrt(3), abs=1e-3)
    d = np.array([full(1.2 + 2 * s) - full(2.5 + s) for s in shifts])
    from scipy import stats

    ref = stats.ttest_1samp(d, 0.0)
    assert g.t_tests["PT-2"]["p"] == pytest.approx(ref.pvalue, rel=1e-3)
    assert g.t_tests["PT-2"]["p_bonferroni"] == pytest.approx(min(1.0, 3 * ref.pvalue), rel=1e-3)
    assert g.n_subjects == 3
    summary = summary_dict(results, g)
    assert summary["n_subjects"] == 3 and summary["sessions"]["PT-1"]["strides"] > 0
    assert summary["sessions"]["BSLN"]["rms_error_deg"] == pytest.approx(g.rms_mean["BSLN"])
    json.dumps(summary, allow_nan=False)  # NaN-free JSON


def test_stride_errors_worked_value():
    """A constant 1-deg error over 1-s strides at 100 Hz is an RMS of 1 deg, whole and latter half;
    a stride 2× the median is dropped."""
    S = 50
    target = np.zeros(S)
    hs = np.array([0.0, 1.0, 2.0, 4.0, 5.0])
    t = np.arange(0, 5.0, 0.01)
    theta = np.full(t.size, -math.radians(1.0))
    e = stride_errors(t, theta, hs, target, 0.0, 10.0)
    assert e.n == 3 and np.allclose(e.rms_full, 1.0) and np.allclose(e.rms_latter, 1.0)
    assert list(e.start) == [0.0, 1.0, 4.0]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(0.0, 10.0), st.sampled_from(["intervention", "compliance"])), max_size=8))
def test_on_time_is_a_fraction_and_complements_compliance(raw):
    modes = sorted(raw)
    f = on_time_fraction(modes, 0.0, 10.0)
    assert 0.0 <= f <= 1.0
    flipped = [(t, "compliance" if m == "intervention" else "intervention") for t, m in modes]
    # before the first message the learner is in intervention (it resets there) in both
    first = modes[0][0] if modes else 10.0
    assert f + on_time_fraction(flipped, 0.0, 10.0) == pytest.approx(1.0 + min(first, 10.0) / 10.0, abs=1e-9)


def test_target_in_effect_is_the_last_before_the_bout_end():
    from training_session.protocol import Bout

    data = session_data.SessionData(path=None, plan=None, targets=[(5.0, np.zeros(3)), (50.0, np.ones(3))],
                                    t=np.zeros(0), theta=np.zeros(0), heel_strikes=np.zeros(0), landscapes=[], costs=[],
                                    modes=[])
    assert strides.target_for(data, Bout("BSLN", 0.0, 4.0, True, False, 3.0))[0] == 0.0  # none before: the first
    assert strides.target_for(data, Bout("T-1", 40.0, 60.0, True, True, 42.0))[0] == 1.0


def test_a_session_cut_short_reports_only_the_bouts_it_reaches(synthetic):
    cfg, bag, expected = synthetic
    data = load_session(bag)
    plan = {b["label"]: b for b in expected["plan"]["bouts"]}
    cut = plan["T-2"]["start"] + 5.0
    keep = data.t < cut
    data.t, data.theta = data.t[keep], data.theta[keep]
    res = analyse_session(data)
    assert list(res.bouts) == ["BSLN", "T-1", "T-2"]
    assert list(res.on_time_pct) == ["T-1", "T-2"]
    assert res.on_time_pct["T-2"] == pytest.approx(100.0)  # its first 5 s, all in intervention
    assert res.t_bouts["T-2"][1] == pytest.approx(cut, abs=0.01)


def test_a_partial_session_names_its_missing_bouts_and_exits_1(tmp_path):
    """A session stopped in T-3 (issue 19, row 6): the analysis says which bouts are missing and
    which was cut short, keeps the manager's mark, and pi2aan-analyze exits 1 (an incomplete result)."""
    cfg = SyntheticSession(rate_hz=100.0)
    plan = {b["label"]: b for b in write_session(tmp_path / "whole", cfg)["plan"]["bouts"]}
    t3 = plan["T-3"]
    stop = 0.5 * (t3["start"] + t3["end"])
    mark = f"stopped at t = {stop:.1f} s during T-3 (signal 2): partial session"
    write_session(tmp_path / "cut", SyntheticSession(rate_hz=100.0, stop_s=stop, stopped_state=mark))
    res = analyse_session(load_session(tmp_path / "cut"))
    assert res.missing_bouts == ["T-4", "PT-1", "PT-2", "PT-3"] and res.truncated_bouts == ["T-3"]
    assert res.stopped == mark and not res.complete
    assert analyse_session(load_session(tmp_path / "whole")).complete
    out = tmp_path / "out"
    proc = subprocess.run([executable("pi2aan-analyze"), str(tmp_path / "cut"), "--out", str(out), "--no-figures"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    line = proc.stderr.strip()
    assert line.count("\n") == 0 and "partial session" in line and "bouts missing: T-4, PT-1, PT-2, PT-3" in line
    assert "cut short: T-3" in line
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and summary["subjects"][0]["missing_bouts"] == ["T-4", "PT-1", "PT-2", "PT-3"]
    assert "**Partial session**" in (out / "report.md").read_text()
