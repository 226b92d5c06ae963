"""The learner's per-sample bookkeeping, as the learner node does it (no ROS).

Each sample (stamp, φ, stride index k, validity of stride k−1, θ_m) in an assisting bout adds the
error θ_d(φ) − θ_m, raw or dead-banded (``cost_error``, reading note 2 in docs/reading_notes.md),
to the segment of φ; the first
sample of stride k+1 closes stride k and hands its per-segment RMS errors to the stride learner, which answers with the
parameters of stride k+1. At the first sample of each assisting bout the learner is reset to a
flat landscape and intervention mode (Sec. III-D: "All T sessions started with a flat impedance
landscape and with the intervention mode"); the stride then under way is not a roll-out (it
started before the reset).

The frame of the errors (reading note 19): by default (``segment_cost_frame`` / ``epoch_cost_frame`` =
``stride``) the errors of (7) / the J of (13) come from the completed stride time-normalised between its
boundaries (:class:`~pi2aan_controller.stride.NormalisedStrideErrors`); with ``real_time``, θ_d at the
estimated phase, sample by sample.

The learner node and the in-process harness feed :class:`LearningLoop` the same samples in the
same order, so the learning trajectory (w after every update, J, modes) is the same.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config import PI2AANConfig
from .learner_base import StrideLearner, StrideOutcome
from .registry import make_learner
from .stride import NormalisedStrideErrors, StrideErrorAccumulator
from .target import Target

__all__ = ["LearningLoop", "LoopOutput"]


@dataclass
class LoopOutput:
    """What the learner publishes after one sample (all optional)."""

    policy: tuple[int, np.ndarray] | None = None     # (stride index, N×P)
    landscape: tuple[np.ndarray, np.ndarray] | None = None  # (w, g at the kernel centres)
    J: float | None = None                           # epoch cost (13), deg
    mode: str | None = None                          # on change and at each reset
    events: tuple[str, ...] = ()                     # human-readable, for diagnostics/logs

    def __bool__(self) -> bool:
        return any(x is not None for x in (self.policy, self.landscape, self.J, self.mode))


class LearningLoop:
    """Turns the sample stream into stride roll-outs for a :class:`StrideLearner`."""

    def __init__(self, cfg: PI2AANConfig, seed: int | None = None, learner: StrideLearner | None = None) -> None:
        self.cfg = cfg
        self.learner = learner if learner is not None else make_learner(cfg, seed)
        db = cfg.deadband_deg if cfg.cost_error == "deadband" else None
        self.acc = StrideErrorAccumulator(cfg.N, db)
        self.stride_frame = ("stride" in (cfg.segment_cost_frame, cfg.epoch_cost_frame))
        self.normalised = NormalisedStrideErrors(cfg.N, db)
        self.target: Target | None = None
        self.bout: str | None = None   # label of the assisting bout under way
        self.stride: int | None = None
        self.partial = True            # the stride under way began before the reset
        self.strides_used = 0
        self.strides_skipped = 0
        self.last: StrideOutcome | None = None
        self.resume_pending = False    # a restored learner continues its bout instead of resetting

    def set_target(self, samples_rad: np.ndarray) -> None:
        samples = np.asarray(samples_rad, dtype=float)
        if samples.ndim != 1 or samples.size < 2 or not np.all(np.isfinite(samples)):
            raise ValueError(f"target trajectory: expected a finite 1-D array of samples, got shape {samples.shape}")
        self.target = Target.from_samples(np.degrees(samples))

    def on_sample(
        self, phi: float, stride: int, last_stride_valid: bool, theta_m_rad: float, bout: str | None, assist: bool
    ) -> LoopOutput:
        if not (math.isfinite(phi) and math.isfinite(theta_m_rad)):
            raise ValueError(f"sample: expected finite phase and angle, got phi={phi}, theta_m={theta_m_rad}")
        if not assist or self.target is None:
            out = LoopOutput()
            if self.bout is None:
                return out
            out.events += (f"left {self.bout}",)
            self.bout = None
            return out
        out = LoopOutput()  # a new one per sample: a caller may keep or change what it gets
        if bout != self.bout and self.resume_pending:
            # Restarted with a saved learner state: carry on in this bout; the stride under way
            # is partial and will be skipped.
            self.resume_pending = False
            self.bout, self.stride, self.partial = bout, stride, True
            self.acc.reset()
            self.normalised.reset()
            out.events += (f"resumed in {bout}",)
        elif bout != self.bout:
            self.bout = bout
            self.stride = stride
            self.partial = True
            self.acc.reset()
            self.normalised.reset()
            self.reset_learner(stride, out)
            out.events += (f"reset at the start of {bout}",)
        elif stride != self.stride:
            errors, j_errors = self._stride_errors()
            finite = bool(np.all(np.isfinite(errors))) and (j_errors is None or bool(np.all(np.isfinite(j_errors))))
            valid = bool(last_stride_valid) and not self.partial and stride == (self.stride or 0) + 1 and finite
            if not finite:  # an invalid stride: the learner skips it anyway
                errors = np.nan_to_num(errors, nan=0.0)
                j_errors = None if j_errors is None else np.nan_to_num(j_errors, nan=0.0)
            outcome = self.learner.step(errors, valid, j_errors)
            if outcome.skipped:
                self.strides_skipped += 1
            else:
                self.strides_used += 1
            self._publish(outcome, stride, out, reset=False)
            self.acc.reset()
            self.normalised.reset()
            self.stride = stride
            self.partial = False
        theta_d_deg = self.target.target_at(phi)
        theta_m_deg = math.degrees(theta_m_rad)
        self.acc.add(phi, theta_m_deg, theta_d_deg)
        if self.stride_frame:
            self.normalised.add(theta_m_deg)
        return out

    def _stride_errors(self) -> tuple[np.ndarray, np.ndarray | None]:
        """The finished stride's segment errors for (7), and for (13) if they are in another frame."""
        real_time = self.acc.finish()
        if not self.stride_frame:
            return real_time, None
        assert self.target is not None
        normalised = self.normalised.finish(self.target)
        seg = normalised if self.cfg.segment_cost_frame == "stride" else real_time
        j = normalised if self.cfg.epoch_cost_frame == "stride" else real_time
        return seg, (None if j is seg else j)

    def reset_learner(self, stride: int, out: LoopOutput | None = None) -> LoopOutput:
        """Flat landscape, intervention mode; the reset policy applies to ``stride``."""
        out = out if out is not None else LoopOutput()
        self._publish(self.learner.reset(), stride, out, reset=True)
        return out

    def _publish(self, outcome: StrideOutcome, stride: int, out: LoopOutput, reset: bool) -> None:
        self.last = outcome
        out.policy = (stride, outcome.policy)
        if outcome.updated or reset:
            out.landscape = (np.array(outcome.w, dtype=float), np.asarray(self.learner.g_centers(), dtype=float))
        if outcome.J is not None:
            out.J = float(outcome.J)
        if outcome.mode_changed or reset:
            out.mode = outcome.mode
