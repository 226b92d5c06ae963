"""A subject's strides drawn ahead: the part of a stride that does not depend on what the person has learned.

A stride's random draws and what follows from them alone (gait_variability: the stride-time AR(1)
process, the push-off shift, the shape process's knots; events: the foot-switch draws) do not depend
on the learner's state, on the orthosis or on when the stride starts. :class:`StrideSource` draws
them for a block of strides at once, in the order one stride at a time would (the stride stream
``standard_normal((m, D))`` is the stream of m calls of ``standard_normal(D)``; the events stream is
drawn stride by stride, as its uniforms and normals interleave). Simulation takes its strides from
here one by one; BatchSimulation (orthosis_sim.batch_strides) takes the next one of a subject as soon
as its current stride starts, to plan its grid ahead together with other subjects'.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from .events import FootSwitchModel
from .gait_variability import DRAWS_PER_STRIDE, ShapeProcess
from .subject import Subject

__all__ = ["StrideDraw", "StrideSource"]

#: strides drawn at once (a few seconds of walking; any size gives the same strides)
BLOCK = 16


@dataclass(frozen=True, slots=True)
class StrideDraw:
    """One stride's state-independent part: its duration, push-off shift and toe-off, the shape
    process's knots (gait_variability.ShapeProcess.next_stride) and the foot-switch draws."""

    dur: float            # stride time (s)
    shift: float          # push-off shift s_k (fraction of the cycle)
    toe: float            # toe-off (fraction of the cycle), for the foot switches
    knots: np.ndarray     # η at the KNOTS + 1 knots of the stride
    ev_uniform: np.ndarray  # FootSwitchModel.draw: 6 uniforms
    ev_normal: np.ndarray   # and 2 normals


class StrideSource:
    """One subject's strides in order, drawn BLOCK at a time from the stride and event streams."""

    def __init__(self, subject: Subject, r_stride: np.random.Generator, r_events: np.random.Generator,
                 block: int = BLOCK) -> None:
        if block < 1:
            raise ValueError(f"StrideSource: block = {block}: expected >= 1")
        self.subject = subject
        self._r_stride, self._r_events = r_stride, r_events
        self._block = int(block)
        self._shape = ShapeProcess(subject.shape_corner_harmonic)
        self._prev_dev = 0.0  # the stride-time AR(1) state (relative deviation of the last stride)
        self._queue: deque[StrideDraw] = deque()

    def next(self) -> StrideDraw:
        """The next stride (drawing a block when none is left)."""
        if not self._queue:
            self._refill()
        return self._queue.popleft()

    def _refill(self) -> None:
        s = self.subject
        z = self._r_stride.standard_normal((self._block, DRAWS_PER_STRIDE))  # fixed draws per stride
        head = z[:, :2].tolist()
        ar = s.stride_time_ar
        c = math.sqrt(1 - ar**2) * s.stride_time_cv
        for i in range(self._block):
            z0, z1 = head[i]
            dev = ar * self._prev_dev + c * z0  # stride time: AR(1) around the mean
            self._prev_dev = dev
            shift = s.toe_off_sd * z1 + s.toe_off_stride_coupling * dev  # push-off timing (fraction of the cycle)
            toe = min(0.72, max(0.52, s.toe_off_frac + shift))
            knots = self._shape.next_stride(z[i, 2:])
            d, j = FootSwitchModel.draw(self._r_events)
            self._queue.append(StrideDraw(s.stride_time_s * (1.0 + dev), shift, toe, knots, d, j))
