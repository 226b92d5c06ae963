"""The baseline collection of N subjects at once: one array row per sample instead of N calls.

The in-process batch loop steps N subjects on one clock, so in the baseline window every subject
collects a sample at the same stamp. :class:`BatchBaseline` keeps those samples as one row of an
array per sample (θ of every subject, rad) and, at the first sample at or after the target's due
time (:attr:`SessionTimeline.target_due_at`), hands each subject's column to the subject's own
:class:`~training_session.timeline.SessionTimeline` as its
:class:`~training_session.target_builder.BaselineCollector` would have kept it sample by sample (the
same stamps and, in deg, the same floats: ``np.degrees`` and ``math.degrees`` both multiply by
180/π), and lets that timeline make the target. So the target of Sec. III-A is derived by one
implementation, and subject j gets the bits its own timeline gives; heel strikes (a few per
stride) go to each subject's timeline as they arrive.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from pi2aan_controller.target import Target

from .timeline import SessionTimeline

__all__ = ["BatchBaseline"]


class BatchBaseline:
    """The baseline collectors of N subjects' timelines (one plan), fed one row of angles per sample."""

    def __init__(self, timelines: Sequence[SessionTimeline], rate_hz: float) -> None:
        self.timelines = list(timelines)
        if not self.timelines:
            raise ValueError("BatchBaseline: expected at least one timeline")
        c0 = self.timelines[0].collector
        for j, tl in enumerate(self.timelines[1:], 1):
            c = tl.collector
            if (c.start, c.end, tl.target_due_at) != (c0.start, c0.end, self.timelines[0].target_due_at):
                raise ValueError(f"BatchBaseline: subject {j}'s baseline window differs from subject 0's")
        self.start, self.end, self.due = c0.start, c0.end, self.timelines[0].target_due_at
        n = len(self.timelines)
        rows = max(int(math.ceil((self.end - self.start) * rate_hz)) + 2, 16)
        self._theta = np.empty((rows, n))  # θ (rad) of the window's samples, one row per sample
        self._t: list[float] = []          # their stamps, shared by the subjects
        self.collecting = not all(tl.target_done for tl in self.timelines)

    def add_heel_strike(self, j: int, t: float) -> None:
        self.timelines[j].add_heel_strike(t)

    def add_sample(self, t: float, theta_rad: np.ndarray) -> list[tuple[int, Target]]:
        """One sample of every subject (θ in rad); the (subject, target) pairs made at this sample."""
        if not self.collecting:
            return []
        if self.start <= t < self.end:
            k = len(self._t)
            if k == self._theta.shape[0]:
                self._theta = np.concatenate([self._theta, np.empty_like(self._theta)])
            self._theta[k] = theta_rad
            self._t.append(t)
            return []
        if t < self.due:
            return []
        return self._make(t, theta_rad)

    def _make(self, t: float, theta_rad: np.ndarray) -> list[tuple[int, Target]]:
        """Each subject's collected column into its collector, then its timeline's own add_sample at
        the due sample (which makes the target, or raises ValueError saying why it cannot)."""
        m = len(self._t)
        theta = self._theta[:m]
        ok = np.isfinite(theta)
        deg = np.degrees(theta)
        every = ok.all(axis=0)
        made: list[tuple[int, Target]] = []
        for j, tl in enumerate(self.timelines):
            if tl.target_done:
                continue
            col = tl.collector
            if every[j]:
                col.t.extend(self._t)
                col.theta_deg.extend(deg[:, j].tolist())
            else:  # BaselineCollector.add_sample drops a non-finite angle (and its stamp)
                keep = ok[:, j]
                col.t.extend(x for x, k in zip(self._t, keep.tolist()) if k)
                col.theta_deg.extend(deg[keep, j].tolist())
            target = tl.add_sample(t, float(theta_rad[j]))
            if target is not None:
                made.append((j, target))
        self.collecting = not all(tl.target_done for tl in self.timelines)
        if not self.collecting:
            self._theta = self._theta[:0]
            self._t = []
        return made
