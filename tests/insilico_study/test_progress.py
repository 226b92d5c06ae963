"""The study's progress line: within a subject, plain lines in a log, one rewritten line on a terminal."""

from __future__ import annotations

import io

from insilico_study.progress import StudyProgress, format_eta


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_format_eta():
    assert format_eta(42.4) == "42 s"
    assert format_eta(180) == "3 min"
    assert format_eta(3900) == "1 h 05 min"
    assert format_eta(float("nan")) == "?" and format_eta(float("inf")) == "?"


def test_progress_advances_within_a_subject_and_logs_plain_lines():
    log = io.StringIO()
    p = StudyProgress(4, plan_s=100.0, stream=log)
    p.report("s0", 50.0)
    p.report("s1", 30.0)
    assert abs(p.fraction() - 80.0 / 400.0) < 1e-12  # 0.8 of a subject's time, of 4
    assert log.getvalue() == ""                      # off a terminal: nothing until a subject ends
    p.finished("s0")
    p.finished("s1", ok=False)
    out = log.getvalue()
    assert "\r" not in out and out.count("\n") == 2
    assert out.splitlines()[-1].startswith("1/4 subjects, 1 failed, 50 % of the simulated time")


def test_resumed_subjects_count_as_done_but_not_in_the_eta():
    p = StudyProgress(4, plan_s=10.0, done=2, stream=io.StringIO())
    assert p.fraction() == 0.0 and p.done == 2
    p.report("s2", 5.0)
    assert p.fraction() == 0.25


def test_on_a_terminal_one_line_is_rewritten():
    tty = Tty()
    p = StudyProgress(2, plan_s=10.0, stream=tty, min_interval_s=0.0)
    p.report("s0", 5.0)
    p.finished("s0")
    p.close()
    out = tty.getvalue()
    assert out.count("\r") >= 3 and "\n" not in out  # two redraws and the final clear, no new line
    assert "1/2 subjects" in out and out.endswith("\r")
