"""The simulator's sample clock (orthosis_sim.stepper): stamps, walking, the plan's end, commands."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from gait_common.plan import Bout, Plan
from orthosis_sim.config import SimConfig, SimNodeConfig
from orthosis_sim.simulation import Simulation
from orthosis_sim.stepper import PlanEnd, SimStepper, StepperConfig, TimedSample, event_stamp_ns, sample_stamp_ns

RATE = 100.0
DT_NS = 10_000_000


def plan(end: float = 0.05) -> Plan:
    """Stand for 0.02 s, walk to ``end``."""
    return Plan("test", (Bout("rest", 0.0, 0.02, False, False, 0.0), Bout("walk", 0.02, end, True, True, 0.02)))


def stepper(cfg: StepperConfig | None = None, p: Plan | None = None, **kw) -> SimStepper:
    return SimStepper(Simulation(SimConfig(sample_rate_hz=RATE), seed=1), cfg, p, **kw)


class Gate:
    def __init__(self, name: str, ns: int) -> None:
        self.frame_id = name
        self.stamp = SimpleNamespace(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def test_stamps_are_integer_nanoseconds():
    assert sample_stamp_ns(0, RATE) == 0
    assert sample_stamp_ns(3, RATE) == 30_000_000
    assert sample_stamp_ns(1, 400.0, t0_ns=7) == 2_500_007
    assert sample_stamp_ns(1, 300.0) == 3_333_333          # round(10⁹/300)
    assert event_stamp_ns(0.1234567891) == 123_456_789
    assert event_stamp_ns(1.5, t0_ns=10) == 1_500_000_010


def test_config_from_the_node_parameters():
    node = SimNodeConfig(lockstep=True, followers=["session_recorder", "other"], max_follower_lag_s=2.0)
    c = node.part(StepperConfig)
    assert c.lockstep and c.followers == ("session_recorder", "other") and c.max_follower_lag_s == 2.0


def test_lockstep_samples_until_the_plan_ends_then_holds_once():
    st = stepper(p=plan(0.05))
    out = st.start(t0_ns=123)  # lock-step ignores the wall clock: t_0 = 0
    stamps = []
    while isinstance(out, TimedSample):
        stamps.append(out.stamp_ns)
        assert out.t == out.stamp_ns * 1e-9 and out.k == len(stamps) - 1
        out = st.advance(0.0)
    assert stamps == [0, DT_NS, 2 * DT_NS, 3 * DT_NS, 4 * DT_NS]  # t_k < 0.05 s
    assert out == PlanEnd(5 * DT_NS, 5) and st.plan_over
    assert st.advance(0.0) is None and st.check_timeout(1e9) is None
    assert st.sim.k == 4                                             # never stepped past the plan
    assert st.counts["samples"] == 5


def test_end_s_overrides_the_plan_end():
    st = stepper(p=plan(10.0), end_s=0.015)
    assert [st.start().k, st.advance(0.0).k] == [0, 1]
    assert isinstance(st.advance(0.0), PlanEnd)


def test_walking_from_the_bout_of_the_next_sample_before_it_is_computed():
    st = stepper(p=plan(0.05))
    out = st.start()
    walking = []
    while isinstance(out, TimedSample):
        walking.append((out.bout.label, st.sim._walking_wanted))
        out = st.advance(0.0)
    assert walking == [("rest", False), ("rest", False), ("walk", True), ("walk", True), ("walk", True)]
    # without a plan it walks, unless it waits for one
    assert stepper().start().sample is not None and stepper().sim._walking_wanted
    no_plan = stepper(StepperConfig(lockstep=True, wait_for_plan=True))
    assert not no_plan.can_start(0)
    no_plan.set_plan(plan())
    assert no_plan.can_start(0)


def test_can_start_needs_subscribers_and_ready_followers():
    st = stepper(StepperConfig(lockstep=True, min_subscribers=2, followers=("rec",)))
    assert not st.can_start(1)
    assert not st.can_start(2)             # the follower has not said ready
    st.on_progress(Gate("rec", 0), 0.0)
    assert st.can_start(2)
    st.start()
    assert not st.can_start(2)             # once


def test_lockstep_applies_only_the_answer_to_the_last_sample():
    st = stepper()
    s0 = st.start(now=0.0)
    assert st.on_command(DT_NS, 1.0, 0.0) is None and st.counts["rejected_future"] == 1
    s1 = st.on_command(0, 0.3, 0.0)
    assert isinstance(s1, TimedSample) and s1.k == 1 and s0.k == 0
    assert st.on_command(0, 0.3, 0.0) is None and st.counts["rejected_old"] == 1
    assert st.counts["late"] == 0
    st.count("rejected_nan")
    assert st.counts["rejected_nan"] == 1


def test_lockstep_miss_steps_with_zero_after_the_timeout():
    st = stepper(StepperConfig(lockstep=True, command_timeout_s=0.5))
    st.start(now=10.0)
    assert st.check_timeout(10.4) is None
    out = st.check_timeout(10.5)
    assert isinstance(out, TimedSample) and out.k == 1 and st.counts["misses"] == 1
    assert st.on_command(0, 0.3, 10.6) is None and st.counts["late"] == 1  # answers a sample stepped past


def test_lockstep_holds_a_command_while_a_follower_lags():
    # the lag bound is declared >= 0.1 s (StepperConfig): 10 samples at 100 Hz, and a little
    st = stepper(StepperConfig(lockstep=True, command_timeout_s=0.1, followers=("rec",), max_follower_lag_s=0.105))
    st.on_progress(Gate("rec", 0), 0.0)
    st.start(now=0.0)
    for k in range(10):                                  # samples 1..10 are at most 100 ms ahead of nothing: allowed
        assert st.on_command(k * DT_NS, 0.2, 0.0).k == k + 1
    assert st.on_command(10 * DT_NS, 0.2, 0.0) is None   # sample 11 would be 110 ms ahead: held
    assert st.held_tau == 0.2 and st.counts["follower_waits"] == 1
    assert st.on_progress(Gate("rec", DT_NS), 0.1).k == 11   # the follower caught up: the held command goes
    assert st.held_tau is None
    assert st.on_command(11 * DT_NS, 0.2, 0.2) is None        # held again …
    out = st.check_timeout(0.2 + 10 * 0.1)                   # … until a follower that hangs is given up
    assert out.k == 12 and st.counts["follower_timeouts"] == 1


def test_real_time_steps_with_the_latest_command_and_counts():
    st = stepper(StepperConfig(lockstep=False))
    s0 = st.start(t0_ns=5_000_000_000)
    assert s0.stamp_ns == 5_000_000_000 and st.stamp_ns(1) == 5_010_000_000
    assert st.tick().k == 1 and st.counts["misses"] == 1                 # no command yet
    st.on_command(5_000_000_000, 0.4, 0.0)                                # answers sample 0, not 1: late
    assert st.tick().k == 2 and st.counts["late"] == 1 and st.latest_tau == 0.4
    st.on_command(5_020_000_000, 0.1, 0.0)
    assert st.tick().k == 3 and st.counts["late"] == 1
    assert st.on_command(5_040_000_000, 0.1, 0.0) is None and st.counts["rejected_future"] == 1
    st2 = stepper(StepperConfig(lockstep=False), p=plan(0.01))
    st2.start()
    assert isinstance(st2.tick(), TimedSample)                             # real time ignores the plan's end


def test_the_closed_loop_steps_as_the_node():
    """The in-process harness drives the same stepper: same samples as stepping by hand."""
    p = plan(0.3)
    st = stepper(p=p)
    ref = Simulation(SimConfig(sample_rate_hz=RATE), seed=1)
    out = st.start()
    k = 0
    ref.set_walking(False)
    want = ref.sample()
    while isinstance(out, TimedSample):
        assert out.sample.angle_rad == want.angle_rad and out.sample.torque_nm == want.torque_nm
        tau = 0.1 * k
        out = st.advance(tau)
        k += 1
        b = p.bout_at(sample_stamp_ns(k, RATE) * 1e-9)
        ref.set_walking(bool(b is not None and b.walking))
        want = ref.step(tau)
    assert k == 30


def test_bad_target_and_plan_are_counted_by_the_node():
    st = stepper()
    with pytest.raises(ValueError):
        st.sim.set_target([0.0, 1.0])
    st.count("bad_target")
    st.count("bad_plan")
    assert st.counts["bad_target"] == 1 and st.counts["bad_plan"] == 1
    assert st.sim.target_samples == 0
    st.sim.set_target([0.0] * 200)
    assert st.sim.target_samples == 200
