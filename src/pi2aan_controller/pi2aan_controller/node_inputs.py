"""What the impedance and learner nodes share on their input side (no maths here).

Both join `/gait/phase` with `/orthosis/joint_states` by stamp, take each sample's stride from the
`/gait/stride` events (:class:`gait_common.topic_layouts.StrideTrack`), follow `/session/plan` and
`/session/target_trajectory`, and drop malformed input with a count and a diagnostic. The
subclass provides ``process()`` (what to do with the joined samples) and ``set_target(samples)``,
declared abstract here, and ``counts`` before it calls :meth:`JoinedSampleInputs.init_inputs`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from gait_common.contract import JOINT_STATES_TOPIC, PHASE_TOPIC, PLAN_TOPIC, STRIDE_TOPIC, TARGET_TOPIC
from gait_common.messages import (
    StampJoin,
    joint_values,
    node_topic,
    stamp_ns,
    stride_pairs,
    topic_qos,
)
from gait_common.plan import Plan
from gait_common.topic_layouts import MultiArray, StrideTrack, decode_phase, decode_stride, decode_target


def named(topic: str, exc: Exception) -> str:
    """An input error that names its topic once (the codecs' errors name it already)."""
    text = str(exc)
    return text if text.startswith(topic) else f"{topic}: {text}"


class JoinedSampleInputs(ABC):
    """Mixin for an rclpy Node: subscriptions, the stamp join, the plan and drop accounting.

    What it needs from the class it is mixed into: an rclpy ``Node`` (``create_subscription``,
    ``get_logger``), ``counts`` (the node's diagnostics counters, set before :meth:`init_inputs`)
    and the two abstract methods below, which a subclass that lacks one cannot be made without."""

    counts: dict[str, int]

    @abstractmethod
    def process(self) -> None:
        """Handle what the join has completed (called after every input that may complete a sample)."""

    @abstractmethod
    def set_target(self, samples_rad: np.ndarray) -> None:
        """Take a new θ_d (validated by the decoder; ValueError if the node refuses it)."""

    def init_inputs(self) -> None:
        self.plan: Plan | None = None
        self.join: StampJoin = StampJoin()
        self.strides = StrideTrack()
        self.problems: list[str] = []
        self.counts.setdefault("samples", 0)
        self.counts.setdefault("dropped", 0)
        self.create_subscription(JointState, node_topic(JOINT_STATES_TOPIC), self.on_joint_states,
                                 topic_qos(JOINT_STATES_TOPIC))
        self.create_subscription(DiagnosticArray, node_topic(STRIDE_TOPIC), self.on_stride, topic_qos(STRIDE_TOPIC))
        self.create_subscription(JointState, node_topic(PHASE_TOPIC), self.on_phase, topic_qos(PHASE_TOPIC))
        self.create_subscription(Float64MultiArray, node_topic(TARGET_TOPIC), self.on_target, topic_qos(TARGET_TOPIC))
        self.create_subscription(String, node_topic(PLAN_TOPIC), self.on_plan, topic_qos(PLAN_TOPIC))

    def drop(self, what: str) -> None:
        self.counts["dropped"] += 1
        self.problems = (self.problems + [what])[-5:]
        self.get_logger().warning(f"dropped: {what}", throttle_duration_sec=1.0)

    def on_joint_states(self, msg: JointState) -> None:
        try:
            (theta,) = joint_values(msg, "ankle", "position")
        except ValueError as exc:
            return self.drop(f"{JOINT_STATES_TOPIC}: {exc}")
        self.join.add_right(stamp_ns(msg.header.stamp), theta)
        self.process()

    def on_stride(self, msg: DiagnosticArray) -> None:
        """A stride's first sample: from its stamp on, samples belong to stride k."""
        try:
            k, valid = decode_stride(stride_pairs(msg))
        except ValueError as exc:
            return self.drop(str(exc))
        self.strides.add(stamp_ns(msg.header.stamp), k, valid)

    def on_phase(self, msg: JointState) -> None:
        """(φ, stride index, validity of the previous stride, stamp) waits for its measured angle;
        the stride is the one of the latest /gait/stride event at or before its stamp."""
        try:
            phi = decode_phase(msg.name, msg.position)
        except ValueError as exc:
            return self.drop(str(exc))
        self.counts["samples"] += 1
        key = stamp_ns(msg.header.stamp)
        k, valid = self.strides.at(key)
        self.join.add_left(key, (phi, k, valid, msg.header.stamp))
        self.process()

    def on_target(self, msg: Float64MultiArray) -> None:
        try:
            self.set_target(decode_target(MultiArray.of(msg)))
        except ValueError as exc:
            return self.drop(named(TARGET_TOPIC, exc))
        self.get_logger().info("target trajectory received")
        self.process()

    def on_plan(self, msg: String) -> None:
        try:
            self.plan = Plan.from_json(msg.data)
        except ValueError as exc:
            return self.drop(str(exc))
        self.get_logger().info(f"session plan received: {len(self.plan.bouts)} bouts, profile {self.plan.profile}")
        self.process()

    def bout_at(self, t_ns: int):
        return self.plan.bout_at(t_ns * 1e-9) if self.plan is not None else None
