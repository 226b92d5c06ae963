"""orthosis_sim_node: the simulated orthosis in place of the driver, topic for topic.

Publishes what the driver publishes (`/orthosis/joint_states`, `/orthosis/heel_strike`,
`/orthosis/toe_off`), ground truth on `/sim/true_phase` and `/sim/intended_angle`, and consumes
`/orthosis/torque_command`. Two clocks:

- **lock-step** (``lockstep:=true``): the node IS the clock. Per sample k (t_k = k·dt from 0 once
  started): walking from `/session/plan` at t_k; publish `/clock` = t_k, the sample's events, the
  truth topics and `/orthosis/joint_states` last; then wait for the `/orthosis/torque_command`
  whose stamp is t_k and step with it. No answer within ``command_timeout_s`` (wall) → a miss,
  0 N·m, go on. Driven by the command callback and a one-shot-style wall timer: no busy loop.
- **real time**: a wall-clock timer at the sample rate steps with the latest valid command and
  counts late (not for the last published sample) and missing commands.

The clock's rules (stamps, walking, the plan's end, which command is applied when) are
:class:`orthosis_sim.stepper.SimStepper`'s, which the in-process closed loop drives too; this node
turns messages and timers into its calls and its samples into messages. Commands that are
NaN/inf, lack the ``ankle`` joint or its effort, or are older than the last applied one are
ignored and counted on `/diagnostics` (1 Hz wall timer).
"""

from __future__ import annotations

import sys
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header, String

from gait_common.contract import (
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    HEEL_STRIKE_TOPIC,
    INTENDED_ANGLE_TOPIC,
    JOINT_STATES_TOPIC,
    PLAN_TOPIC,
    PROGRESS_TOPIC,
    TARGET_TOPIC,
    TOE_OFF_TOPIC,
    TORQUE_COMMAND_TOPIC,
    TRUE_PHASE_TOPIC,
)
from gait_common.lockstep import MatchReporter
from gait_common.messages import (
    joint_state,
    joint_values,
    node_topic,
    stamp_ns,
    topic_qos,
)
from gait_common.node_runtime import declare_config, diagnostic_status, publish_diagnostics, run_node
from gait_common.params import NodeParams
from gait_common.plan import Plan
from gait_common.topic_layouts import MultiArray, decode_target

from .config import SimConfig, SimNodeConfig
from .simulation import Simulation
from .stepper import PlanEnd, SimStepper, StepperConfig, TimedSample

#: what the node declares (checked by ./run_session.sh before any node starts)
PARAMETERS = NodeParams("orthosis_sim", ((SimNodeConfig, ""),))

USAGE = """usage: orthosis_sim_node [--ros-args --params-file config/orthosis_sim.yaml -p name:=value ...]

The simulated SAFE orthosis and its wearer (a drop-in replacement for the driver's topics).
Publishes /orthosis/joint_states, /orthosis/heel_strike, /orthosis/toe_off, /sim/true_phase,
/sim/intended_angle, /diagnostics (and /clock in lock-step); subscribes /orthosis/torque_command,
/session/plan, /session/target_trajectory.

Parameters (node name orthosis_sim):
"""

def usage() -> str:
    lines = [USAGE]
    for name, meta in SimNodeConfig.describe().items():
        unit = f" [{meta['unit']}]" if meta.get("unit") else ""
        lines.append(f"  {name} (default {meta['default']!r}, {meta['range_text']}){unit}: {meta['doc']}")
    return "\n".join(lines)


def to_time(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class SimNode(Node):
    def __init__(self) -> None:
        super().__init__("orthosis_sim")
        self.cfg = cfg = declare_config(self, SimNodeConfig)
        self.stepper = SimStepper(Simulation(cfg.part(SimConfig), seed=cfg.seed), cfg.part(StepperConfig))
        self.pub_js = self.create_publisher(JointState, node_topic(JOINT_STATES_TOPIC), topic_qos(JOINT_STATES_TOPIC))
        self.pub_hs = self.create_publisher(Header, node_topic(HEEL_STRIKE_TOPIC), topic_qos(HEEL_STRIKE_TOPIC))
        self.pub_to = self.create_publisher(Header, node_topic(TOE_OFF_TOPIC), topic_qos(TOE_OFF_TOPIC))
        self.pub_phase = self.create_publisher(JointState, node_topic(TRUE_PHASE_TOPIC), topic_qos(TRUE_PHASE_TOPIC))
        self.pub_int = self.create_publisher(JointState, node_topic(INTENDED_ANGLE_TOPIC),
                                             topic_qos(INTENDED_ANGLE_TOPIC))
        self.pub_clock = self.create_publisher(Clock, CLOCK_TOPIC, topic_qos(CLOCK_TOPIC)) if cfg.lockstep else None
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC))
        self.create_subscription(JointState, node_topic(TORQUE_COMMAND_TOPIC), self.on_command,
                                 topic_qos(TORQUE_COMMAND_TOPIC))
        self.create_subscription(String, node_topic(PLAN_TOPIC), self.on_plan, topic_qos(PLAN_TOPIC))
        self.create_subscription(Float64MultiArray, node_topic(TARGET_TOPIC), self.on_target, topic_qos(TARGET_TOPIC))
        self.create_subscription(Header, node_topic(PROGRESS_TOPIC), self.on_progress, topic_qos(PROGRESS_TOPIC))
        self.start_timer = self.create_timer(0.02, self.try_start)
        if self.cfg.lockstep:  # says which readers each publisher has matched, until the recorder runs
            self.match_report = MatchReporter(self)
        self.create_timer(1.0, self.publish_diag)

    # ---- start-up ------------------------------------------------------------------------
    def try_start(self) -> None:
        if not self.stepper.can_start(self.pub_js.get_subscription_count(), time.monotonic()):
            return
        self.start_timer.cancel()
        self.emit(self.stepper.start(self.get_clock().now().nanoseconds, time.monotonic()))
        if self.cfg.lockstep:
            self.create_timer(self.cfg.command_timeout_s / 4.0,
                              lambda: self.emit(self.stepper.check_timeout(time.monotonic())))
        else:
            self.create_timer(1.0 / self.cfg.sample_rate_hz, lambda: self.emit(self.stepper.tick()))

    # ---- inputs ----------------------------------------------------------------------------
    def on_plan(self, msg: String) -> None:
        try:
            self.stepper.set_plan(Plan.from_json(msg.data))
        except ValueError as exc:
            self.stepper.count("bad_plan")
            self.get_logger().error(str(exc))

    def on_target(self, msg: Float64MultiArray) -> None:
        try:
            self.stepper.sim.set_target(decode_target(MultiArray.of(msg)))
        except ValueError as exc:
            self.stepper.count("bad_target")
            self.get_logger().error(str(exc) if str(exc).startswith(TARGET_TOPIC) else f"{TARGET_TOPIC}: {exc}")

    def on_command(self, msg: JointState) -> None:
        try:
            (tau,) = joint_values(msg, "ankle", "effort")
            # the set-point the field presents, if any (DESIGN.md: the command's position)
            (ref,) = joint_values(msg, "ankle", "position") if len(msg.position) else (None,)
        except ValueError as exc:
            text = str(exc)
            return self.stepper.count("rejected_nan" if ("nan" in text or "inf" in text) else "rejected_joint")
        self.emit(self.stepper.on_command(stamp_ns(msg.header.stamp), tau, time.monotonic(), ref))

    def on_progress(self, msg: Header) -> None:
        self.emit(self.stepper.on_progress(msg, time.monotonic()))

    # ---- outputs ---------------------------------------------------------------------------
    def emit(self, out: TimedSample | PlanEnd | None) -> None:
        if isinstance(out, TimedSample):
            self.publish_sample(out)
        elif isinstance(out, PlanEnd):
            if self.pub_clock is not None:
                self.pub_clock.publish(Clock(clock=to_time(out.stamp_ns)))
            self.get_logger().info(
                f"end of the plan at t = {out.stamp_ns * 1e-9:.3f} s: holding after {out.samples} samples"
            )

    def publish_sample(self, out: TimedSample) -> None:
        s = out.sample
        stamp = to_time(out.stamp_ns)
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=stamp))
        for t_ev in s.heel_strikes:
            self.pub_hs.publish(Header(stamp=to_time(self.stepper.event_ns(t_ev)), frame_id="ankle"))
        for t_ev in s.toe_offs:
            self.pub_to.publish(Header(stamp=to_time(self.stepper.event_ns(t_ev)), frame_id="ankle"))
        self.pub_js.publish(joint_state(stamp, "ankle", [s.angle_rad], [s.velocity_rad_s], [s.torque_nm]))
        # The ground truth is for the bag and the tests, off the control path: after the sample.
        if self.cfg.publish_truth:
            self.pub_phase.publish(joint_state(stamp, "gait_phase", position=[s.true_phase]))
            self.pub_int.publish(joint_state(stamp, "ankle", position=[s.intended_angle_rad]))

    def publish_diag(self) -> None:
        st = self.stepper
        c = st.counts
        rejected = c["rejected_nan"] + c["rejected_joint"] + c["rejected_old"] + c["rejected_future"]
        level = (DiagnosticStatus.OK if (c["misses"] == 0 and c["late"] == 0 and rejected == 0)
                 else DiagnosticStatus.WARN)
        if isinstance(level, bytes):
            level = level[0]
        values = dict(c)
        values.update(
            rejected=rejected,
            mode="lockstep" if self.cfg.lockstep else "realtime",
            plan_over=st.plan_over,
            started=st.started,
            walking=st.last.sample.walking if st.last is not None else False,
            sim_time=f"{st.sample_ns * 1e-9:.3f}" if st.started else "",
            subject=st.sim.subject.name,
            target_samples=st.sim.target_samples,
        )
        msg = "running" if st.started else "waiting to start"
        publish_diagnostics(self, self.pub_diag, [diagnostic_status(self, level, msg, values)])


def main(args: list[str] | None = None) -> int:
    return run_node(SimNode, args, executor="events", usage=usage())


if __name__ == "__main__":
    sys.exit(main())
