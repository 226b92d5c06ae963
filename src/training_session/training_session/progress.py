"""What a person running a session sees: one line per walking bout, and a live status line.

Plain Python, fed by the session manager with the session clock (sim time in lock-step): heel
strikes, each J of ``/pi2aan/epoch_cost``, each mode of ``/pi2aan/mode``, and ``tick(t)``. When
``t`` passes the end of a walking bout it writes that bout's line (its span, strides, the last J,
the share of the bout in intervention mode); between them the status (simulated time, bout, J,
mode), which :class:`gait_common.progress.ProgressLine` shows on a terminal only.
"""

from __future__ import annotations

from gait_common.plan import Plan
from gait_common.progress import ProgressLine

__all__ = ["SessionProgress"]

PREFIX = "session:"
#: a bout's line waits this long (session clock) after its end, for the J of its last evaluation
REPORT_DELAY_S = 1.0


class SessionProgress:
    def __init__(self, plan: Plan, out: ProgressLine) -> None:
        self.plan = plan
        self.out = out
        self.walking = [b for b in plan.bouts if b.walking]
        self._next = 0  # index in self.walking of the next bout to report
        self.heel_strikes: list[float] = []
        self.costs: list[tuple[float, float]] = []  # (t, J in degrees)
        self.modes: list[tuple[float, str]] = []  # (t, mode) at each change

    def on_heel_strike(self, t: float) -> None:
        self.heel_strikes.append(t)

    def on_cost(self, t: float, J: float) -> None:
        self.costs.append((t, J))

    def on_mode(self, t: float, mode: str) -> None:
        if not self.modes or self.modes[-1][1] != mode:
            self.modes.append((t, mode))

    def mode_at(self, t: float) -> str:
        mode = ""
        for tm, m in self.modes:
            if tm > t:
                break
            mode = m
        return mode

    def intervention_share(self, a: float, b: float) -> float | None:
        """Fraction of [a, b) in intervention mode (None before any mode was heard)."""
        if not self.modes or b <= a:
            return None
        times = [a] + [t for t, _ in self.modes if a < t < b] + [b]
        inside = sum(t1 - t0 for t0, t1 in zip(times, times[1:]) if self.mode_at(t0) == "intervention")
        return inside / (b - a)

    def bout_line(self, i: int) -> str:
        b = self.walking[i]
        strides = sum(1 for t in self.heel_strikes if b.start <= t < b.end)
        text = f"{PREFIX} {b.label:<5} {b.start:7.1f}–{b.end:7.1f} s done: {strides} strides"
        if b.assist:
            costs = [J for t, J in self.costs if b.start <= t < b.end + REPORT_DELAY_S]  # the last comes at the end
            text += f", last J {costs[-1]:.2f} deg ({len(costs)} evaluations)" if costs else ", no J yet"
            share = self.intervention_share(b.start, b.end)
            if share is not None:
                text += f", intervention {100 * share:.0f} % of the bout, ends in {self.mode_at(b.end) or '?'}"
        return text

    def status(self, t: float) -> str:
        bout = self.plan.bout_at(t)
        where = bout.label if bout is not None else "break"
        last = [J for tj, J in self.costs if tj <= t]
        J = f"J {last[-1]:.2f} deg" if last else "J -"
        return f"{PREFIX} t = {t:7.1f} / {self.plan.end:.1f} s | {where} | {J} | {self.mode_at(t) or 'mode -'}"

    def tick(self, t: float) -> None:
        while self._next < len(self.walking) and t >= self.walking[self._next].end + REPORT_DELAY_S:
            self.out.line(self.bout_line(self._next))
            self._next += 1
        self.out.status(self.status(t))

    def close(self, t: float) -> None:
        """The session is over: report every bout not yet reported, remove the status."""
        while self._next < len(self.walking):
            self.out.line(self.bout_line(self._next))
            self._next += 1
        self.out.close()
