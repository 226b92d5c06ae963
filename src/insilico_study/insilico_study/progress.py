"""The progress line of a study: subjects done of total, simulated time done, and an ETA.

It advances within a subject: each task reports its simulated seconds every
``subject_bag.PROGRESS_EVERY_S`` (engine.py carries the reports from the workers). On a terminal it is
one line rewritten in place (gait_common.progress.ProgressLine, at most a few times a second); in a
log (stderr not a terminal) it is a plain line each time a subject finishes, never a carriage return.
"""

from __future__ import annotations

import threading
import time
from typing import TextIO

from gait_common.progress import ProgressLine

__all__ = ["StudyProgress", "format_eta"]


def format_eta(seconds: float) -> str:
    """A human ETA: ``"42 s"``, ``"3 min"``, ``"1 h 05 min"`` (``"?"`` when unknown)."""
    if not seconds == seconds or seconds < 0 or seconds == float("inf"):
        return "?"
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 3600:
        return f"{seconds / 60:.0f} min"
    h, m = divmod(int(round(seconds / 60)), 60)
    return f"{h} h {m:02d} min"


class StudyProgress:
    """Counts subjects and simulated seconds; prints the line (thread-safe: reports arrive from a
    receiving thread while the study collects results)."""

    def __init__(self, subjects: int, plan_s: float, enabled: bool = True, done: int = 0,
                 stream: TextIO | None = None, min_interval_s: float = 0.25) -> None:
        self.subjects = subjects
        self.plan_s = max(plan_s, 1e-9)
        self.enabled = enabled and subjects > done
        self.out = ProgressLine(stream, min_interval_s=min_interval_s)
        self.tty = self.out.tty
        self.done = done
        self.resumed = done
        self.failed = 0
        self._sim: dict[str, float] = {}
        self._lock = threading.Lock()
        self._t0 = time.perf_counter()

    def fraction(self) -> float:
        """The share of the study's simulated time done (resumed subjects excluded)."""
        todo = self.subjects - self.resumed
        if todo <= 0:
            return 1.0
        running = sum(min(s, self.plan_s) for s in self._sim.values())
        finished = self.done + self.failed - self.resumed  # a failed subject has no time left to run
        return min(1.0, (finished * self.plan_s + running) / (todo * self.plan_s))

    def line(self) -> str:
        f = self.fraction()
        wall = time.perf_counter() - self._t0
        eta = wall * (1 - f) / f if f > 0 else float("nan")
        failed = f", {self.failed} failed" if self.failed else ""
        return (f"{self.done}/{self.subjects} subjects{failed}, {100 * f:.0f} % of the simulated time, "
                f"{wall:.0f} s, ETA {format_eta(eta)}")

    def report(self, key: str, sim_s: float) -> None:
        with self._lock:
            self._sim[key] = max(sim_s, self._sim.get(key, 0.0))
            if self.enabled:
                self.out.status(self.line())

    def finished(self, key: str, ok: bool = True) -> None:
        with self._lock:
            self._sim.pop(key, None)
            self.done += 1 if ok else 0
            self.failed += 0 if ok else 1
            if not self.enabled:
                return
            if self.tty:
                self.out.status(self.line(), force=True)
            else:
                self.out.line(self.line())

    def close(self) -> None:
        if self.enabled:
            self.out.close()
