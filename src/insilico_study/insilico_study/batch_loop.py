"""N subjects through the protocol at once: the in-process closed loop with numpy over subjects.

:class:`BatchClosedLoop` does per sample what N :class:`~insilico_study.closed_loop.ClosedLoop`
objects do, in the same order (closed_loop's module docstring): the plant, the sensors and the foot
switches (:class:`orthosis_sim.batch.BatchSimulation`), the phase estimator
(:class:`gait_phase.batch_estimator.BatchPhaseEstimator`), the learner's stride record
(:class:`pi2aan_controller.batch_learning.BatchLearning`) and the impedance field
(:class:`pi2aan_controller.batch_impedance.BatchImpedance`) as one numpy operation per quantity over
the subjects, and the baseline collection as one array row per sample
(:class:`training_session.batch_target.BatchBaseline`); new strides, heel strikes being judged,
learner updates and mode decisions, the person's learning and the baseline's target by each
subject's own objects, for the subjects whose stride or event it is. Subject j of a batch gives
what ``ClosedLoop(cfgs[j], seeds[j])`` gives, bit for bit where numpy's transcendental functions
agree with libm's (tests/insilico_study/test_batch_loop.py compares every recorded quantity).

The subjects share the plan (one profile and session configuration) and the configurations of the
simulator (but for which subject it draws), the estimator and the impedance field; each has its own
learner seed and simulator seed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from itertools import compress

import numpy as np

from gait_phase.batch_estimator import BatchPhase, BatchPhaseEstimator
from orthosis_sim.batch import BatchSample, BatchSimulation
from orthosis_sim.stepper import sample_stamp_ns
from pi2aan_controller.batch_impedance import BatchImpedance, BatchTorque
from pi2aan_controller.batch_learning import BatchLearning
from training_session.batch_target import BatchBaseline
from training_session.timeline import SessionTimeline

from .closed_loop import ClosedLoopConfig, LearningEvent, to_stamp_s

__all__ = ["BatchClosedLoop", "shared_config_check"]

#: the simulator's fields that name the subject (the rest must be the same for every subject)
SUBJECT_FIELDS = ("subject_index", "population_seed", "population_kind", "person_set")


def shared_config_check(cfgs: Sequence[ClosedLoopConfig]) -> None:
    """ValueError naming the first section in which a subject's configuration differs from subject
    0's in more than what a batch lets differ (the subject drawn, the learner's seed)."""
    if not cfgs:
        raise ValueError("BatchClosedLoop: expected at least one subject")
    c0 = cfgs[0]
    blank = dict.fromkeys(SUBJECT_FIELDS)

    def sim(c: ClosedLoopConfig):
        return {k: v for k, v in dataclasses.asdict(c.sim).items() if k not in blank}

    for j, c in enumerate(cfgs[1:], 1):
        pairs = (("sim", sim(c), sim(c0)), ("phase", c.phase, c0.phase), ("impedance", c.impedance, c0.impedance),
                 ("session", c.session, c0.session), ("profile", c.profile, c0.profile),
                 ("learner", dataclasses.replace(c.learner, seed=0), dataclasses.replace(c0.learner, seed=0)))
        for name, a, b in pairs:
            if a != b:
                raise ValueError(f"BatchClosedLoop: subject {j}'s {name} configuration differs from subject 0's; "
                                 "expected one configuration but for the subject drawn and the seeds")


#: on_sample(k, t, sample, phase, command, bout): the arrays of every subject after sample k
OnSample = Callable[[int, float, BatchSample, BatchPhase, BatchTorque, object], None]


class BatchClosedLoop:
    """N simulated subjects through the whole protocol, stepped together."""

    def __init__(self, cfgs: Sequence[ClosedLoopConfig], seeds: Sequence[int],
                 on_sample: OnSample | None = None) -> None:
        shared_config_check(cfgs)
        if len(seeds) != len(cfgs):
            raise ValueError(f"BatchClosedLoop: {len(seeds)} seeds for {len(cfgs)} subjects")
        c0 = cfgs[0]
        self.cfgs = list(cfgs)
        self.n = n = len(cfgs)
        self.on_sample = on_sample
        self.sim = BatchSimulation(c0.sim, [c.sim.make_subject() for c in cfgs], list(seeds))
        self.est = BatchPhaseEstimator(c0.phase, n)
        self.learning = BatchLearning([c.learner for c in cfgs], [c.learner.seed for c in cfgs])
        self.impedance = BatchImpedance(c0.impedance, n)
        self.timelines = [SessionTimeline(c.profile, c.session, 0.0) for c in cfgs]
        self.plan = self.timelines[0].plan
        self.events: list[list[LearningEvent]] = [[] for _ in range(n)]
        self.samples = 0
        self.baseline = BatchBaseline(self.timelines, c0.sim.sample_rate_hz)

    @property
    def rate(self) -> float:
        return self.cfgs[0].sim.sample_rate_hz

    def run(self, until: float | None = None) -> BatchClosedLoop:
        """The protocol to the end of the plan (or to ``until``), as SimStepper steps ClosedLoop:
        the plan's bout at a sample's stamp sets walking before the sample is computed."""
        end = self.plan.end if until is None else until
        rate = self.rate
        k, t = 0, 0.0
        if t >= end:
            return self
        bout = self.plan.bout_at(t)
        walking = bool(bout is not None and bout.walking)
        self.sim.set_walking(walking)
        s = self.sim.sample()
        while True:
            cmd = self._step(s, k, t, bout)
            k += 1
            t = sample_stamp_ns(k, rate) * 1e-9
            if t >= end:
                return self
            if bout is None or not (bout.start <= t < bout.end):
                nb = self.plan.bout_at(t)
                if nb is not bout:
                    bout = nb
                    w = bool(bout is not None and bout.walking)
                    if w != walking:
                        walking = w
                        self.sim.set_walking(w)
            s = self.sim.step(cmd.tau_nm, cmd.reference)

    def _step(self, s: BatchSample, k: int, t: float, bout) -> BatchTorque:
        """Everything the graph does between sample k arriving and its commands leaving, for all subjects."""
        assist = bool(bout is not None and bout.assist)
        base = self.baseline
        collect = base.collecting
        strikes = s.heel_strikes
        for j in compress(range(self.n), strikes):  # the subjects with heel strikes (a few per sample)
            for h in strikes[j]:
                h = to_stamp_s(h)
                self.est.heel_strike(j, h)
                if collect:
                    base.add_heel_strike(j, h)
        ps = self.est.update(t, s.angle_rad)
        if collect:
            for j, made in base.add_sample(t, s.angle_rad):
                target = np.radians(made.samples_deg)
                self.learning.set_target(j, target)
                self.impedance.set_target(j, target)
                self.sim.sims[j].set_target(target)  # the world knows θ_d; the person learns it only through guidance
        label = bout.label if bout else None
        for j, out in self.learning.on_sample(ps.phi, ps.stride_index, ps.last_stride_valid, s.angle_rad, label,
                                              assist):
            stride = int(ps.stride_index[j])
            ev = self.events[j]
            if out.policy is not None:
                self.impedance.set_policy(j, *out.policy)
            if out.landscape is not None:
                self.impedance.set_landscape(j, out.landscape[0])
                ev.append(LearningEvent(t, "landscape", stride, out.landscape))
            if out.J is not None:
                ev.append(LearningEvent(t, "J", stride, out.J))
            if out.mode is not None:
                ev.append(LearningEvent(t, "mode", stride, out.mode))
        cmd = self.impedance.torque(ps.phi, ps.stride_index, s.angle_rad, assist)
        self.samples += 1
        if self.on_sample is not None:
            self.on_sample(k, t, s, ps, cmd, bout)
        return cmd
