"""training_session.progress: one line per walking bout, a live status on a terminal only."""

from __future__ import annotations

import io
import json

from gait_common.plan import Plan
from gait_common.progress import ProgressLine
from training_session.progress import SessionProgress


def plan() -> Plan:
    bouts = [("BSLN", 0.0, 10.0, True, False), ("break", 10.0, 12.0, False, False), ("T-1", 12.0, 32.0, True, True),
             ("PT-1", 40.0, 50.0, True, False)]
    return Plan.from_json(json.dumps({"profile": "test", "bouts": [
        {"label": a, "start": s, "end": e, "walking": w, "assist": x, "analysis_start": s}
        for a, s, e, w, x in bouts]}))


def run(tty: bool) -> str:
    out = io.StringIO()
    p = SessionProgress(plan(), ProgressLine(out, tty=tty, min_interval_s=0.0))
    for k in range(0, 50):
        p.on_heel_strike(k + 0.5)
    p.on_mode(12.0, "intervention")
    p.on_mode(22.0, "compliance")
    for t in (20.0, 25.0, 32.2):
        p.on_cost(t, t / 10.0)
    for k in range(0, 450):
        p.tick(k * 0.1)
    p.close(45.0)
    return out.getvalue()


def test_a_line_per_walking_bout_in_a_log_and_no_status():
    text = run(tty=False)
    assert "\r" not in text
    lines = text.splitlines()
    assert [ln.split()[1] for ln in lines] == ["BSLN", "T-1", "PT-1"]  # PT-1 reported at close()
    assert "0.0–   10.0 s done: 10 strides" in lines[0]
    # T-1: the J published just after its end counts; half of it in intervention
    assert "20 strides, last J 3.22 deg (3 evaluations), intervention 50 % of the bout, ends in compliance" in lines[1]


def test_on_a_terminal_the_status_shows_time_bout_J_and_mode():
    text = run(tty=True)
    assert "\rsession: t =    25.0 / 50.0 s | T-1 | J 2.50 deg | compliance" in text
    assert "| break |" in text
    assert text.count("\n") == 3 and text.endswith("done: 10 strides\n")  # the status removed before the last line
