"""``--record strides``: a batch's sessions kept as per-stride arrays, not as bags of every sample.

:class:`StrideRecorder` is a :class:`~insilico_study.batch_loop.BatchClosedLoop` ``on_sample``
hook. It keeps the last samples of every subject in a ring (one row per sample, the bag reader's
stamps), and at each heel strike computes the RMS errors of the interval since the previous one
from them (or, before the target exists, once it does), as the analysis computes them from a bag;
the learner's events come from the loop's event lists, the session states from the plan's bouts.
:meth:`StrideRecorder.records` gives one :class:`session_analysis.stride_record.StrideRecord` per
subject, whose analysis is the bag's (tests/insilico_study/test_stride_record.py).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gait_common.plan import Plan
from gait_common.topic_layouts import decode_landscape, decode_target, encode_landscape, encode_target
from orthosis_sim.stepper import event_stamp_ns, sample_stamp_ns
from session_analysis.statistics import recorded_s
from session_analysis.stride_record import StrideRecord
from session_analysis.strides import stride_rms
from training_session.timeline import TARGET_MARGIN_S

from .batch_loop import BatchClosedLoop

__all__ = ["StrideRecorder", "read_stamp"]

#: samples kept per subject at least (s): longer than any stride, with room for missed heel strikes
KEEP_S = 20.0


def read_stamp(ns: int) -> float:
    """A stamp in integer ns as the bag reader turns it into seconds: sec + nanosec · 10⁻⁹."""
    return ns // 1_000_000_000 + (ns % 1_000_000_000) * 1e-9


class StrideRecorder:
    """Collects the stride record of every subject of a batch (pass :meth:`on_sample` to the loop)."""

    def __init__(self, loop: BatchClosedLoop) -> None:
        self.loop = loop
        self.n = n = loop.n
        self.rate = loop.rate
        bsln = loop.plan.bout("BSLN")
        # before the target exists, the baseline window's strides wait for it in the ring
        keep_s = max(KEEP_S, bsln.end - bsln.analysis_start + TARGET_MARGIN_S + 2.0)
        self.L = int(math.ceil(keep_s * self.rate))
        self._theta = np.zeros((self.L, n))
        self._t = np.zeros(self.L)
        self.k = -1
        self._last = [math.nan] * n        # the last heel strike's stamp, and its first sample
        self._lo = [0] * n
        self._rows: list[list[tuple[float, float, float, float, bool]]] = [[] for _ in range(n)]
        self._pending: list[list[tuple[float, float, int, int]]] = [[] for _ in range(n)]
        self.targets: list[list[tuple[float, np.ndarray]]] = [[] for _ in range(n)]
        self.states: list[tuple[float, str]] = []
        self._bout: object = False
        self._no_target = np.ones(n, dtype=bool)

    def sample_time(self, k: int) -> float:
        return read_stamp(sample_stamp_ns(k, self.rate))

    def first_sample_at(self, h: float) -> int:
        """The first sample whose stamp is at or after h (np.searchsorted(t, h, 'left') on the bag's t)."""
        k = max(0, int(h * self.rate) - 1)
        while self.sample_time(k) < h:
            k += 1
        while k > 0 and self.sample_time(k - 1) >= h:
            k -= 1
        return k

    def on_sample(self, k, t, s, ps, cmd, bout) -> None:
        self.k = k
        i = k % self.L
        self._theta[i] = s.angle_rad
        self._t[i] = self.sample_time(k)
        if bout is not self._bout:
            self._bout = bout
            self.states.append((t, bout.label if bout is not None else "rest"))
        for j, hs in enumerate(s.heel_strikes):
            for h in hs:
                self._heel_strike(j, read_stamp(event_stamp_ns(h)))
        if self._no_target.any():
            self._new_targets(t)

    def _new_targets(self, t: float) -> None:
        """The targets made at this sample, as the bag's /session/target_trajectory reads back."""
        imp = self.loop.impedance
        made = self._no_target & imp.has_target
        self._no_target &= ~made
        for j in np.nonzero(made)[0].tolist():
            samples = np.radians(imp.loops[j].target.samples_deg)
            self.targets[j].append((t, decode_target(encode_target(samples))))
            for start, end, lo, hi in self._pending[j]:
                self._interval(j, start, end, lo, hi)
            self._pending[j] = []

    def _heel_strike(self, j: int, h: float) -> None:
        last = self._last[j]
        if h == last:  # the reader keeps one of equal stamps (np.unique)
            return
        hi = self.first_sample_at(h)
        if not math.isnan(last):
            if self.targets[j]:
                self._interval(j, last, h, self._lo[j], hi)
            else:
                self._pending[j].append((last, h, self._lo[j], hi))
        self._last[j], self._lo[j] = h, hi

    def _interval(self, j: int, start: float, end: float, lo: int, hi: int) -> None:
        """One interval's RMS errors from the ring, if it still holds its samples lo..hi."""
        if self.k - lo >= self.L:
            self._rows[j].append((start, end, math.nan, math.nan, False))
            return
        idx = np.arange(lo, hi + 1) % self.L
        full, latter = stride_rms(self._t[idx], self._theta[idx, j], 0, hi - lo, start, end - start,
                                  self.targets[j][0][1])
        self._rows[j].append((start, end, full, latter, True))

    def records(self, paths: list[Path]) -> list[StrideRecord]:
        """Each subject's record (``paths``: what each session is called in the results)."""
        loop = self.loop
        t_all = np.array([self.sample_time(k) for k in range(self.k + 1)])
        recorded = {b.label: recorded_s(t_all, b.start, b.end) for b in loop.plan.bouts if b.walking}
        plan = Plan.from_json(loop.plan.to_json())  # as the bag's /session/plan reads back
        out = []
        for j in range(self.n):
            rows = self._rows[j]
            cols = [np.array([r[c] for r in rows], dtype=bool if c == 4 else float) for c in range(5)]
            land, costs, modes = [], [], []
            for e in loop.events[j]:
                if e.kind == "landscape":
                    w, g = decode_landscape(encode_landscape(*e.value))
                    land.append((e.t, w, g))
                elif e.kind == "J" and math.isfinite(e.value):
                    costs.append((e.t, float(e.value)))
                elif e.kind == "mode" and e.value in ("intervention", "compliance"):
                    modes.append((e.t, str(e.value)))
            out.append(StrideRecord(paths[j], plan, list(self.targets[j]), *cols, float(t_all[-1]), recorded,
                                    land, costs, sorted(modes, key=lambda m: m[0]), list(self.states), {}))
        return out
