"""The simulated orthosis' sample clock: which sample comes next, when, and with which command (no ROS).

:class:`SimStepper` steps a :class:`~orthosis_sim.simulation.Simulation` on the sample clock and
holds the rules that make a lock-step graph deterministic (DESIGN.md, "Time"):

- **stamps**: sample k is stamped t_0 + round(k·10⁹/rate) ns and an event at time t is stamped
  t_0 + round(t·10⁹) ns (:func:`sample_stamp_ns`, :func:`event_stamp_ns`): integers, so every node,
  the bag and the in-process loop read exactly the same times;
- **walking**: the plan's bout at a sample's stamp sets walking *before* the sample is computed;
- **plan end** (lock-step): sample k exists only while t_k < the plan's end; at the first sample
  past it the stepper holds, once (:class:`PlanEnd`), so that every node finishes what it has;
- **lock-step commands**: after publishing sample k it waits for the command stamped t_k; an older
  one is late (counted), a newer one is refused; a valid one is held while a follower lags more
  than ``max_follower_lag_s`` (gait_common.lockstep); no command within ``command_timeout_s``
  (wall) is a miss and steps with 0 N·m;
- **real time**: a timer calls :meth:`SimStepper.tick`, which steps with the latest valid command
  and counts late and missing ones.

The node (orthosis_sim.sim_node) turns messages and timers into these calls and what they return
into messages; the in-process closed loop (insilico_study.closed_loop) drives the same stepper
with each command as soon as it has computed it, so both step the simulation at the same samples
with the same walking and the same end. Wall time comes in as ``now`` (s, monotonic), so the
stepper itself never reads a clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from gait_common.lockstep import FollowerGate, ProgressReporter
from gait_common.plan import Bout, Plan

from .config import StepperConfig
from .simulation import SensorSample, Simulation

__all__ = ["PlanEnd", "SimStepper", "StepperConfig", "TimedSample", "event_stamp_ns", "sample_stamp_ns"]

#: a held command waits for a lagging follower at most this many command timeouts
FOLLOWER_WAIT_TIMEOUTS = 10.0

COUNTERS = ("samples", "misses", "late", "rejected_nan", "rejected_joint", "rejected_old", "rejected_future",
            "bad_plan", "bad_target", "follower_waits", "follower_timeouts")


def sample_stamp_ns(k: int, rate_hz: float, t0_ns: int = 0) -> int:
    """The stamp of sample k in integer ns: t_0 + round(k·10⁹/rate)."""
    return t0_ns + round(k * 1e9 / rate_hz)


def event_stamp_ns(t: float, t0_ns: int = 0) -> int:
    """The stamp of a foot-switch event at simulation time t, in integer ns."""
    return t0_ns + round(t * 1e9)


@dataclass(slots=True)
class TimedSample:
    """Sample k of the simulation with its stamp and the plan's bout at that stamp."""

    k: int
    stamp_ns: int
    t: float              # stamp_ns · 10⁻⁹ s, as a stamp reads back
    sample: SensorSample
    bout: Bout | None


@dataclass(frozen=True, slots=True)
class PlanEnd:
    """Lock-step: the plan is over; the clock stops at ``stamp_ns`` after ``samples`` samples."""

    stamp_ns: int
    samples: int


class SimStepper:
    """Steps one Simulation on the sample clock (see the module docstring)."""

    def __init__(self, sim: Simulation, cfg: StepperConfig | None = None, plan: Plan | None = None,
                 end_s: float | None = None) -> None:
        self.sim = sim
        self.cfg = c = cfg if cfg is not None else StepperConfig(lockstep=True)  # in process: lock-step
        self.rate = sim.cfg.sample_rate_hz
        self.lockstep = c.lockstep
        self.gate = FollowerGate(c.followers, c.max_follower_lag_s)
        self.counts: dict[str, int] = {name: 0 for name in COUNTERS}
        self.plan: Plan | None = None
        self.end_s = end_s               # lock-step: where the session ends (else the plan's end)
        self._end = math.inf if end_s is None else end_s
        self.bout: Bout | None = None    # the bout of the last sample (a cache: this runs per sample)
        self._walking: bool | None = None
        self.started = False
        self.plan_over = False           # lock-step: the plan has ended, the stepper holds
        self.t0_ns = 0                   # session-clock time of sample 0
        self.k = 0                       # index of the last published sample
        self.sample_ns = -1              # its stamp
        self.last: TimedSample | None = None
        self.last_applied_ns = -1        # stamp of the last applied command
        self.waiting = False             # lock-step: waiting for the answer to sample k
        self.published_at = 0.0          # wall time sample k was published
        self.held_tau: float | None = None  # lock-step: a command waiting for a slow follower
        self.held_ref: float | None = None  # the θ_d it presents (rad), None: none
        self.held_since = 0.0
        self.latest_tau = 0.0            # real time: the latest valid command
        self.latest_ref: float | None = None  # and the θ_d it presents
        self.latest_ns = -1
        self.fresh = False
        if plan is not None:
            self.set_plan(plan)

    # ---- inputs ------------------------------------------------------------------------------
    def set_plan(self, plan: Plan) -> None:
        self.plan = plan
        self._end = self.end_s if self.end_s is not None else plan.end
        self.bout = None
        self._walking = None  # walking from this plan at the next sample

    def count(self, counter: str) -> None:
        """Count an input the node could not use: ``rejected_nan``/``rejected_joint`` (a command it
        could not read), ``bad_plan``, ``bad_target``."""
        self.counts[counter] += 1

    # ---- the clock ---------------------------------------------------------------------------
    def stamp_ns(self, k: int) -> int:
        return sample_stamp_ns(k, self.rate, self.t0_ns)

    def event_ns(self, t: float) -> int:
        return event_stamp_ns(t, self.t0_ns)

    def bout_at(self, t: float) -> Bout | None:
        bout = self.bout
        if bout is not None and bout.start <= t < bout.end:
            return bout
        return self.plan.bout_at(t) if self.plan is not None else None

    def _walk(self, bout: Bout | None) -> None:
        """Walking from the plan's bout at the next sample, set before it is computed (no plan:
        walk, unless the stepper waits for one)."""
        walking = (bout is not None and bout.walking) if self.plan is not None else not self.cfg.wait_for_plan
        if walking != self._walking:
            self._walking = walking
            self.sim.set_walking(walking)

    # ---- start-up ----------------------------------------------------------------------------
    def can_start(self, subscribers: int, now: float | None = None) -> bool:
        """Enough subscribers of the samples, the plan if it is waited for, and in lock-step every
        follower ready (at wall time ``now``, if given: gait_common.lockstep)."""
        if self.started or subscribers < self.cfg.min_subscribers:
            return False
        if self.cfg.wait_for_plan and self.plan is None:
            return False
        return not self.lockstep or ProgressReporter.all_ready(self.gate, now)

    def start(self, t0_ns: int = 0, now: float = 0.0) -> TimedSample | PlanEnd | None:
        """Sample 0 at ``t0_ns`` (lock-step: 0; real time: the clock at start)."""
        self.started = True
        self.t0_ns = 0 if self.lockstep else t0_ns
        return self._publish(0, None, now)

    # ---- stepping ----------------------------------------------------------------------------
    def advance(self, tau: float, now: float = 0.0, reference: float | None = None) -> TimedSample | PlanEnd | None:
        """Hold ``tau`` for one sample and return the next sample, or, in lock-step at the end of
        the plan, :class:`PlanEnd` once and None after it. ``reference`` is the θ_d (rad) the
        controller presented with the command, None if it presented none (Simulation.step)."""
        self.waiting = False
        return self._publish(self.k + 1, tau, now, reference)

    def _publish(self, k: int, tau: float | None, now: float,
                 reference: float | None = None) -> TimedSample | PlanEnd | None:
        ns = sample_stamp_ns(k, self.rate, self.t0_ns)
        t = ns * 1e-9
        if self.lockstep and t >= self._end:
            # The session is over: hold, so that every node (the recorder last) finishes the
            # samples it has, and tell the sim-time nodes that the plan's end has come.
            if self.plan_over:
                return None
            self.plan_over = True
            return PlanEnd(ns, k)
        bout = self.bout
        if bout is None or not (bout.start <= t < bout.end):  # this runs per sample: the bout is cached
            bout = self.plan.bout_at(t) if self.plan is not None else None
        if bout is not self.bout or self._walking is None:
            self.bout = bout
            self._walk(bout)
        s = self.sim.sample() if tau is None else self.sim.step(tau, reference)
        self.k, self.sample_ns = k, ns
        self.counts["samples"] += 1
        if self.lockstep:
            self.waiting = True
            self.published_at = now
        out = TimedSample(k, ns, t, s, bout)
        self.last = out
        return out

    def on_command(self, stamp_ns: int, tau: float, now: float,
                   reference: float | None = None) -> TimedSample | PlanEnd | None:
        """A readable torque command (finite, for the ankle) stamped ``stamp_ns``, with the θ_d it
        presents (rad) or None."""
        if stamp_ns <= self.last_applied_ns:
            self.counts["rejected_old"] += 1
            return None
        if not self.lockstep:
            if stamp_ns > self.sample_ns:
                self.counts["rejected_future"] += 1
                return None
            self.latest_tau, self.latest_ns, self.fresh = tau, stamp_ns, True
            self.latest_ref = reference
            return None
        if not self.waiting or stamp_ns < self.sample_ns:
            self.counts["late"] += 1  # answers a sample already stepped past (a miss)
            return None
        if stamp_ns > self.sample_ns:
            self.counts["rejected_future"] += 1
            return None
        self.last_applied_ns = stamp_ns
        self.waiting = False
        self.held_tau = tau
        self.held_ref = reference
        self.held_since = now
        return self._advance_when_followers_allow(now)

    def on_progress(self, msg: Any, now: float) -> TimedSample | PlanEnd | None:
        """A follower's `/lockstep/progress`; a held command may now be applied."""
        self.gate.on_progress(msg, now)
        if self.held_tau is not None:
            return self._advance_when_followers_allow(now)
        return None

    def _advance_when_followers_allow(self, now: float) -> TimedSample | PlanEnd | None:
        """Lock-step: step with the held command unless a follower lags too far (gait_common.lockstep)."""
        if not self.gate.lag_ok(self.stamp_ns(self.k + 1)):
            if now - self.held_since < FOLLOWER_WAIT_TIMEOUTS * self.cfg.command_timeout_s:
                self.counts["follower_waits"] += 1
                return None
            self.counts["follower_timeouts"] += 1  # a follower died or hangs: do not stall the session
        tau, ref = self.held_tau, self.held_ref
        self.held_tau = self.held_ref = None
        return self.advance(0.0 if tau is None else tau, now, ref)

    def check_timeout(self, now: float) -> TimedSample | PlanEnd | None:
        """Lock-step, from a wall-clock timer: retry a held command, or step with 0 N·m after a miss."""
        if self.held_tau is not None:
            return self._advance_when_followers_allow(now)
        if self.waiting and now - self.published_at >= self.cfg.command_timeout_s:
            self.counts["misses"] += 1
            return self.advance(0.0, now)
        return None

    def tick(self) -> TimedSample | PlanEnd | None:
        """Real time, from the sample-rate timer: step with the latest valid command."""
        if self.fresh:
            if self.latest_ns != self.sample_ns:
                self.counts["late"] += 1
            self.last_applied_ns = max(self.last_applied_ns, self.latest_ns)
        else:
            self.counts["misses"] += 1
        self.fresh = False
        return self.advance(self.latest_tau, reference=self.latest_ref)
