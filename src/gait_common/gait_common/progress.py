"""Progress a person sees: permanent lines everywhere, a live status line only on a terminal.

On a terminal the status is one line rewritten in place (``\\r``), at most every
``min_interval_s``; a permanent line first clears it. Off a terminal (a log file, a pipe, CI) the
status is not written at all, so logs hold whole lines only. Plain Python, no ROS.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["ProgressLine"]


class ProgressLine:
    def __init__(self, stream: TextIO | None = None, tty: bool | None = None, min_interval_s: float = 0.5,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.stream = stream if stream is not None else sys.stderr
        if tty is None:
            try:
                tty = self.stream.isatty()
            except (AttributeError, ValueError):
                tty = False
        self.tty = bool(tty)
        self.min_interval_s = min_interval_s
        self.clock = clock
        self._shown = 0  # width of the status on screen (0 = none)
        self._last = -float("inf")

    def status(self, text: str, force: bool = False) -> None:
        """The live status (terminal only; throttled unless ``force``)."""
        if not self.tty:
            return
        now = self.clock()
        if not force and now - self._last < self.min_interval_s:
            return
        self._last = now
        self.stream.write("\r" + text.ljust(self._shown))
        self._shown = len(text)
        self.stream.flush()

    def line(self, text: str) -> None:
        """A permanent line (terminal or not); the status, if shown, is redrawn at the next update."""
        self._clear()
        self.stream.write(text + "\n")
        self.stream.flush()
        self._last = -float("inf")

    def close(self) -> None:
        """Remove the status line (the terminal's cursor back at the start of an empty line)."""
        self._clear()
        self.stream.flush()

    def _clear(self) -> None:
        if self.tty and self._shown:
            self.stream.write("\r" + " " * self._shown + "\r")
            self._shown = 0
