"""gait_common.progress and the study's progress: a live line on a terminal, whole lines in a log."""

from __future__ import annotations

import io

from gait_common.progress import ProgressLine


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_off_a_terminal_only_whole_lines_and_no_carriage_return():
    out = io.StringIO()
    p = ProgressLine(out, tty=False)
    p.status("t = 1 s")
    p.line("BSLN done")
    p.status("t = 2 s", force=True)
    p.close()
    assert out.getvalue() == "BSLN done\n"


def test_on_a_terminal_the_status_is_rewritten_in_place_and_cleared_for_a_line():
    out, clock = io.StringIO(), Clock()
    p = ProgressLine(out, tty=True, min_interval_s=0.5, clock=clock)
    p.status("t = 10 s")
    clock.t = 0.1
    p.status("t = 11 s")  # throttled
    clock.t = 0.6
    p.status("t = 9 s")
    p.line("BSLN done")
    p.close()
    assert out.getvalue() == "\rt = 10 s" + "\rt = 9 s " + "\r       \r" + "BSLN done\n"


def test_study_progress_advances_within_a_subject_and_writes_no_cr_to_a_log():
    from insilico_study.study import StudyProgress

    out = io.StringIO()
    bar = StudyProgress(2, 0.0, stream=out)
    shared = [0.0] * 4
    for done in range(0, 701, 35):  # subject 0 halfway through its 700 s, subject 1 not started
        shared[0], shared[1] = done / 2, 700.0
        bar.update(shared, 0)
    shared[:] = [700.0, 700.0, 700.0, 700.0]
    bar.update(shared, 2)
    bar.close()
    text = out.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    # a tenth of the study passes within the first subject: lines before any subject is done
    assert [ln for ln in lines if "0/2 subjects" in ln and "%" in ln], lines
    assert "pi2aan-study: 2/2 subjects done" in text and "100 %" in lines[-1]
