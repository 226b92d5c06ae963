"""gait_common.lockstep's plain parts: the follower gate's fresh "ready", the match ledger."""

from __future__ import annotations

import json
from types import SimpleNamespace

from gait_common.lockstep import READY_FRESH_S, FollowerGate, MatchLedger, ProgressReporter


def header(name: str, ns: int = 0) -> SimpleNamespace:
    return SimpleNamespace(frame_id=name, stamp=SimpleNamespace(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000))


def test_a_ready_counts_only_while_it_is_fresh():
    gate = FollowerGate(["session_recorder"], max_lag_s=1.0)
    assert not ProgressReporter.all_ready(gate, now=0.0)
    gate.on_progress(header("session_recorder"), now=10.0)
    assert ProgressReporter.all_ready(gate, now=10.0 + READY_FRESH_S)
    # the follower stopped saying ready (a new publisher joined it): the plant must not start
    assert not ProgressReporter.all_ready(gate, now=10.0 + READY_FRESH_S + 0.01)
    # without a wall clock, any ready once counts (the session manager's end-of-session gate)
    assert ProgressReporter.all_ready(gate)


def test_a_reported_sample_counts_as_ready_and_other_names_are_ignored():
    gate = FollowerGate(["session_recorder"], max_lag_s=1.0)
    gate.on_progress(header("someone_else"), now=0.0)
    assert not ProgressReporter.all_ready(gate, now=0.0)
    gate.on_progress(header("session_recorder", 190_000_000), now=0.0)
    assert ProgressReporter.all_ready(gate, now=1e6)


def report(node: str, **matched: list[str]) -> str:
    return json.dumps({"node": node, "matched": {k.replace("__", "/"): v for k, v in matched.items()}})


def test_the_ledger_names_each_writer_that_has_not_matched_the_reader():
    led = MatchLedger()
    me = "/left/session_recorder"
    pubs = {"/left/gait/phase": ["/left/phase_estimator"], "/left/impedance/gain": ["/left/impedance_controller"],
            "/left/sim/true_phase": ["/left/orthosis_sim"]}
    required = {"/left/gait/phase"}
    # nobody reported yet: only the required topic's publisher is waited for
    assert led.unconfirmed(me, pubs, required) == [("/left/phase_estimator", "/left/gait/phase")]
    # the controller reports, without the recorder on its writer: now it is waited for too
    led.on_report(report("/left/impedance_controller", __left__impedance__gain=["/left/pi2aan_learner"]))
    assert sorted(led.unconfirmed(me, pubs, required)) == [
        ("/left/impedance_controller", "/left/impedance/gain"), ("/left/phase_estimator", "/left/gait/phase")]
    led.on_report(report("/left/impedance_controller", __left__impedance__gain=[me]))
    led.on_report(report("/left/phase_estimator", __left__gait__phase=["/right/session_recorder", me]))
    assert led.unconfirmed(me, pubs, required) == []
    # another graph's recorder is not this one
    assert not led.confirms("/left/phase_estimator", "/left/gait/phase", "/right/x")


def test_the_ledger_ignores_what_is_not_a_report():
    led = MatchLedger()
    for text in ("", "[]", "{\"node\": 1}", "not json", json.dumps({"matched": {}})):
        led.on_report(text)
    assert led.reports == {}
