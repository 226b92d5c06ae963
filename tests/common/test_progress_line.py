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
