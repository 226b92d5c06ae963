"""The learner's per-sample bookkeeping for N subjects: only the strides that ended reach a learner.

:class:`BatchLearning` holds each subject's :class:`~pi2aan_controller.learning_loop.LearningLoop`
(any learner of the registry, with its own seed) and hands it exactly the calls that change
something: the first sample of an assisting bout (the reset), the first sample of a new stride (the
roll-out closes and the learner answers), the first sample after the bout. In between, a sample of
a stride under way only adds θ_m to the stride's record (the stride frame of reading note 19, which
both cost frames use by default): that is kept here as one column per sample over the subjects and
given to the subject's NormalisedStrideErrors, in order, when its stride ends. So subject j's learner
sees the same numbers, in the same order, as with one LearningLoop per subject.

With a ``real_time`` cost frame every sample also feeds the real-time accumulator at the estimated
phase; then every sample of every subject goes through its own LearningLoop (the same science,
at the per-subject speed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .config import PI2AANConfig
from .impedance import TWO_PI, deadband
from .learning_loop import LearningLoop, LoopOutput
from .stride import NormalisedStrideErrors, segment_rms
from .target import Target

__all__ = ["BatchLearning", "ArrayStrideErrors"]


class ArrayStrideErrors(NormalisedStrideErrors):
    """NormalisedStrideErrors whose stride is handed over as an array and finished in numpy: the
    same numbers (its operations elementwise, each segment's squares summed in sample order by
    bincount), at a few microseconds a stride instead of one per sample."""

    def extend(self, theta_m_deg: np.ndarray) -> None:
        self._theta.extend(theta_m_deg.tolist())

    def finish(self, target: Target) -> np.ndarray:
        n = len(self._theta)
        N = self.N
        phase = 2.0 * math.pi * np.arange(n, dtype=float) / n
        e = target.sample(phase) - np.array(self._theta, dtype=float)
        if self.deadband_deg is not None:
            e = deadband(e, self.deadband_deg)
        j = (np.remainder(phase, TWO_PI) * N / TWO_PI).astype(np.int64)
        j = np.where(j < N, j, N - 1)
        sumsq = np.bincount(j, weights=e * e, minlength=N)
        count = np.bincount(j, minlength=N)
        self.reset()
        return segment_rms(sumsq.tolist(), count.tolist())


class BatchLearning:
    """N learning loops; :meth:`on_sample` returns the subjects whose loop had something to say."""

    def __init__(self, cfgs: Sequence[PI2AANConfig], seeds: Sequence[int]) -> None:
        self.loops = [LearningLoop(c, s) for c, s in zip(cfgs, seeds)]
        self.n = n = len(self.loops)
        c0 = cfgs[0]
        self.fast = c0.segment_cost_frame == "stride" and c0.epoch_cost_frame == "stride"
        self.has_target = np.zeros(n, dtype=bool)
        self.in_bout = np.zeros(n, dtype=bool)     # the loop's bout is not None
        self.bout_seen = np.zeros(n, dtype=bool)   # the loop's bout is the current one
        self.stride = np.full(n, -1, dtype=np.int64)
        self._label: str | None = None
        self._buf = np.zeros((n, 256))             # θ_m (deg) of each subject's samples since its loop's last call
        self._len = np.zeros(n, dtype=np.int64)
        self._rows = np.arange(n)
        self._flat = self._buf.reshape(-1)
        self._base = self._rows * self._buf.shape[1]
        self._hi = 0                               # at least the largest of _len
        if self.fast:
            for lp in self.loops:
                lp.normalised = ArrayStrideErrors(lp.normalised.N, lp.normalised.deadband_deg)

    def set_target(self, j: int, samples_rad: np.ndarray) -> None:
        self.loops[j].set_target(samples_rad)
        self.has_target[j] = True

    def on_sample(self, phi: np.ndarray, stride: np.ndarray, valid: np.ndarray, theta_m: np.ndarray,
                  bout: str | None, assist: bool) -> list[tuple[int, LoopOutput]]:
        """LearningLoop.on_sample for every subject; returns (j, output) where the output says something."""
        if np.count_nonzero(np.isfinite(phi)) + np.count_nonzero(np.isfinite(theta_m)) != 2 * self.n:
            j = int(np.nonzero(~(np.isfinite(phi) & np.isfinite(theta_m)))[0][0])
            raise ValueError(f"sample of subject {j}: expected finite phase and angle, got phi={phi[j]}, "
                             f"theta_m={theta_m[j]}")
        if bout != self._label:
            self._label = bout
            self.bout_seen[:] = False
        active = self.has_target
        if not assist:  # no subject is active: only the loops still in a bout hear of it (and leave it)
            call = self.in_bout
        elif self.fast:
            call = np.where(active, ~self.bout_seen | (stride != self.stride), self.in_bout)
        else:
            call = active | self.in_bout
        todo = call.nonzero()[0].tolist()
        out: list[tuple[int, LoopOutput]] = []
        if self.fast and todo:
            for j in todo:  # the stride's samples since the loop's last call, in order
                m = int(self._len[j])
                if m:
                    self.loops[j].normalised.extend(self._buf[j, :m])
        for j in todo:
            lp = self.loops[j]
            o = lp.on_sample(float(phi[j]), int(stride[j]), bool(valid[j]), float(theta_m[j]), bout, assist)
            self.in_bout[j] = lp.bout is not None
            self.bout_seen[j] = lp.bout == bout and lp.bout is not None
            self.stride[j] = -1 if lp.stride is None else lp.stride
            if o:
                out.append((j, o))
        if self.fast:
            if assist:
                self._keep(np.degrees(theta_m), active & ~call)
            elif self._hi:  # no subject is active outside an assisting bout: nothing is kept
                self._len[:] = 0
                self._hi = 0
        return out

    def _keep(self, theta_deg: np.ndarray, kept: np.ndarray) -> None:
        """Record this sample's θ_m for the subjects whose stride goes on; the others (their loop took
        this sample itself, or they are not in a stride) need none of the samples so far: their
        length is 0, and what is written at their index 0 is never read before it is written again."""
        ln = self._len * kept
        if self._hi >= self._buf.shape[1]:  # _hi: a bound on ln, tightened only when it reaches the end
            self._hi = int(ln.max())
            if self._hi >= self._buf.shape[1]:
                self._buf = np.concatenate([self._buf, np.zeros_like(self._buf)], axis=1)
                self._flat = self._buf.reshape(-1)
                self._base = self._rows * self._buf.shape[1]
        self._flat[self._base + ln] = theta_deg
        ln += kept
        self._hi += 1
        self._len = ln
