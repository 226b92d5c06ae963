"""What each panel shows, from plain values: worked values and properties (session_view.panels, .state)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gait_common.config import ConfigError
from gait_common.contract import EPOCH_COST_TOPIC, LANDSCAPE_TOPIC, MODE_TOPIC, PLAN_TOPIC, TARGET_TOPIC
from gait_common.plan import Plan
from gait_common.topic_layouts import Dim, MultiArray, encode_landscape, encode_target
from pi2aan_controller.config import PI2AANConfig
from pi2aan_controller.target import Target
from session_view import panels
from session_view.config import ViewConfig, learner_config
from session_view.page import FrameCache, session_html, status_html
from session_view.state import SessionView, Status

PLAN = Plan.from_json(json.dumps({"profile": "test", "bouts": [
    {"label": "BSLN", "start": 0.0, "end": 10.0, "walking": True, "assist": False},
    {"label": "T-1", "start": 10.0, "end": 30.0, "walking": True, "assist": True},
    {"label": "T-2", "start": 30.0, "end": 50.0, "walking": True, "assist": True}]}))
S = 1_000_000_000  # ns per s


def test_cost_mean_of_last_M_starts_each_bout_at_J_init():
    # M = 4, J_init = 2.5: [2.5 2.5 2.5 2.0] -> 2.375, [2.5 2.5 2.0 1.0] -> 2.0, [2.5 2.0 1.0 0.5] -> 1.5;
    # a new bout starts again from J_init: [2.5 2.5 2.5 3.0] -> 2.625
    c = panels.cost_columns([5, 10, 15, 40], [2.0, 1.0, 0.5, 3.0], ["T-1", "T-1", "T-1", "T-2"], 4, 2.5)
    assert c["Jbar"] == pytest.approx([2.375, 2.0, 1.5, 2.625])
    assert c["stride"] == [5, 10, 15, 40] and c["J"] == [2.0, 1.0, 0.5, 3.0]


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.0, 2.0), min_size=1, max_size=12), st.floats(1.0, 20.0))
def test_landscape_curve_is_a_convex_mix_of_the_weights(w, mu):
    """g(φ) of (4) is Σψ_i w_i / Σψ_i: never outside [min w, max w]; constant w gives that constant."""
    w = np.asarray(w)
    curve, marks = panels.landscape_columns(w, w, mu, "plain")
    g = np.asarray(curve["g"])
    assert g.size == panels.PHASE_GRID.size
    assert np.all(g >= w.min() - 1e-9) and np.all(g <= w.max() + 1e-9)
    assert len(marks["g"]) == w.size and marks["kernel"] == list(range(1, w.size + 1))
    c, _ = panels.landscape_columns(np.full(w.size, 0.7), w, mu, "plain")
    assert np.allclose(c["g"], 0.7)


def test_kernel_values_one_line_per_kernel_over_the_strides():
    k = panels.kernel_columns([3, 8], [np.array([0.1, 0.2]), np.array([0.3, 0.4])])
    assert k["xs"] == [[3, 8], [3, 8]] and k["ys"] == [[0.1, 0.3], [0.2, 0.4]]
    assert k["kernel"] == ["g(φ_1)", "g(φ_2)"]


def test_ankle_pairs_phase_and_angle_by_stamp_and_draws_the_target():
    # target 0, 10, 20, 30 deg at φ = 0, π/2, π, 3π/2: θ_d(π/4) = 5 deg (linear between samples)
    target = Target.from_samples(np.array([0.0, 10.0, 20.0, 30.0]))
    t = np.arange(5, dtype=np.int64) * 10_000_000
    samples = (t, np.radians([1.0, 2.0, 3.0, 4.0, 5.0]))
    phases = (t[:3], np.array([0.0, math.pi / 4, math.pi]))  # the last two samples' φ̂ has not come yet
    hs = np.array([t[1]], dtype=np.int64)
    ankle, strikes = panels.ankle_columns(samples, phases, hs, target, int(t[-1]), 1.0)
    assert ankle["t"] == pytest.approx([-0.04, -0.03, -0.02, -0.01, 0.0])
    assert ankle["theta_m"] == pytest.approx([1.0, 2.0, 3.0, 4.0, 5.0])
    assert ankle["theta_d"][:3] == pytest.approx([0.0, 5.0, 20.0])
    assert all(math.isnan(x) for x in ankle["theta_d"][3:] + ankle["phi"][3:])
    assert strikes["t"] == pytest.approx([-0.03])
    # the window: only the last 0.02 s
    ankle, strikes = panels.ankle_columns(samples, phases, hs, target, int(t[-1]), 0.02)
    assert ankle["theta_m"] == pytest.approx([3.0, 4.0, 5.0]) and strikes["t"] == []


def test_session_text_bout_time_left_and_on_time_as_the_analysis_counts_it():
    # T-1 is [10, 30); compliance from 15 s: at 20 s the bout has been in intervention 5 of 10 s
    s = panels.session_text(PLAN, "T-1", 20.0, [(15.0, "compliance")], "compliance")
    assert (s["bout"], s["time_left_s"], s["mode"]) == ("T-1", 10.0, "compliance")
    assert s["on_time_pct"] == pytest.approx(50.0)
    assert [row[-1] for row in s["plan"]] == [False, True, False]
    s = panels.session_text(PLAN, "BSLN", 5.0, [], "")
    assert s["bout"] == "BSLN" and math.isnan(s["on_time_pct"])
    assert panels.session_text(PLAN, "", 60.0, [], "")["bout"] == "ended"
    assert panels.session_text(None, "", None, [], "")["bout"] == "—"
    # in real time the clock is wall time: shown from the plan's start
    late = Plan(PLAN.profile, tuple(type(b)(b.label, b.start + 1e9, b.end + 1e9, b.walking, b.assist,
                                            b.analysis_start + 1e9) for b in PLAN.bouts))
    s = panels.session_text(late, "T-1", 1e9 + 20.0, [], "")
    assert s["now_s"] == pytest.approx(20.0) and s["plan"][1][1:3] == (10.0, 30.0) and s["bout"] == "T-1"


def view(**cfg) -> SessionView:
    return SessionView(ViewConfig(**cfg), PI2AANConfig(beta_l_deg=1.6, beta_u_deg=2.2, M=2))


def test_session_view_frame_from_messages():
    v = view(window_s=1.0)
    v.on_plan(PLAN.to_json())
    v.on_state("T-1")
    v.on_target(encode_target(np.radians(np.linspace(0.0, 10.0, 200))))
    for i in range(1500):  # 15 s at 100 Hz
        t = i * 10_000_000
        v.on_sample(t, 0.01)
        v.on_phase(t, (i % 110) / 110 * 2 * math.pi)
        v.on_command(t, 0.5)
    v.on_stride(7, True)
    v.on_landscape(encode_landscape([0.1] * 10, [0.1] * 10))
    v.on_cost(1.9)
    v.on_mode("compliance")
    v.on_diagnostics([Status("/phase_estimator", 0, "converged", {"converged": "True"}),
                      Status("/orthosis_driver", 0, "ok", {"torque_limit_nm": "10.0", "faults": "none"})])
    f = v.frame()
    assert f.beta == (1.6, 2.2)
    assert f.session["bout"] == "T-1" and f.session["mode"] == "compliance"
    assert f.columns["cost"]["J"] == [1.9] and f.columns["cost"]["stride"] == [7]
    assert f.columns["cost"]["Jbar"] == pytest.approx([(2.5 + 1.9) / 2])  # M = 2, J_init 2.5
    assert f.columns["centers"]["g"] == [0.1] * 10
    assert len(f.columns["ankle"]["t"]) == 101 and len(f.columns["torque"]["tau"]) == 101  # 1 s at 100 Hz
    assert f.ankle["converged"] is True and f.torque["limit_nm"] == 10.0
    assert "compliance" in session_html(f) and "converged" in status_html(f)


def test_buffers_are_bounded():
    v = view(buffer_samples=100, max_points=10)
    for i in range(1000):
        v.on_sample(i, 0.0)
        v.on_cost(1.0)
    assert len(v.frame().columns["ankle"]["t"]) <= 100 and len(v.frame().columns["cost"]["J"]) == 10


def test_malformed_input_raises_naming_the_topic_and_changes_nothing():
    v = view()
    bad = MultiArray((Dim("w_then_g", 2, 4), Dim("kernel", 2, 2)), (0.1, math.nan, 0.1, 0.1))
    with pytest.raises(ValueError, match=LANDSCAPE_TOPIC):
        v.on_landscape(bad)
    with pytest.raises(ValueError, match=EPOCH_COST_TOPIC):
        v.on_cost(math.nan)
    with pytest.raises(ValueError, match=MODE_TOPIC):
        v.on_mode("assist")
    with pytest.raises(ValueError, match=PLAN_TOPIC):
        v.on_plan("{")
    with pytest.raises(ValueError, match=TARGET_TOPIC):
        v.on_target(encode_target([0.0, 1.0]))
    f = v.frame()
    assert f.columns["centers"]["g"] == [] and f.columns["cost"]["J"] == [] and f.session["mode"] == "—"
    assert v.drop(LANDSCAPE_TOPIC) == 1 and v.frame().dropped == {LANDSCAPE_TOPIC: 1}


def test_learner_config_reads_the_learners_files_in_order(tmp_path):
    a = tmp_path / "a.yaml"
    a.write_text("/**:\n  ros__parameters: {mu: 7.0}\npi2aan_learner:\n  ros__parameters: {beta_l_deg: 0.8, M: 3}\n")
    b = tmp_path / "b.yaml"
    b.write_text("pi2aan_learner:\n  ros__parameters: {beta_l_deg: 0.9, use_sim_time: true}\n")
    c = learner_config(f"{a}, {b}")
    assert (c.mu, c.beta_l_deg, c.M) == (7.0, 0.9, 3)
    assert learner_config("") == PI2AANConfig()
    with pytest.raises(ConfigError, match="learner_params.*no such parameter file"):
        learner_config(str(tmp_path / "missing.yaml"))
    b.write_text("pi2aan_learner:\n  ros__parameters: {beta_l_deg: 9.0}\n")
    with pytest.raises(ConfigError, match="learner_params.*beta_l_deg"):
        learner_config(f"{a},{b}")


def test_frame_cache_shares_one_frame_per_period():
    made = []
    cache = FrameCache(lambda: made.append(1) or len(made), period_s=1e9)
    assert cache.get() == cache.get() == 1
    cache = FrameCache(lambda: made.append(1) or len(made), period_s=0.0)
    assert cache.get() != cache.get()


def test_the_document_holds_the_frame_in_its_named_sources():
    """The Bokeh document a browser gets, built without a server: its named sources carry the frame."""
    from bokeh.document import Document

    from session_view.page import make_document

    v = view()
    v.on_plan(PLAN.to_json())
    v.on_sample(15 * S, 0.0)
    v.on_landscape(encode_landscape([0.2] * 10, [0.2] * 10))
    v.on_cost(1.5)
    doc = Document()
    make_document(FrameCache(v.frame, 0.25), 250)(doc)
    assert doc.get_model_by_name("cost").data["J"] == [1.5]
    assert doc.get_model_by_name("centers").data["g"] == [0.2] * 10
    assert doc.get_model_by_name("beta").data["beta_l"] == [1.6, 1.6]
    assert "T-1" in doc.get_model_by_name("session").text
    assert doc.get_model_by_name("limits").data["hi"] == []  # no plant said its limit
    v.on_command(15 * S, 0.5)
    v.on_diagnostics([Status("/orthosis_driver", 0, "active", {"torque_limit_nm": "10.0"})])
    doc = Document()
    make_document(FrameCache(v.frame, 0.25), 250)(doc)
    assert doc.get_model_by_name("limits").data == {"t": [0.0, 0.0], "hi": [10.0, 10.0], "lo": [-10.0, -10.0]}
