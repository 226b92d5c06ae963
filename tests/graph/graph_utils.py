"""A test-side rclpy node that plays the rest of the graph around the node under test."""

from __future__ import annotations

import json
import math
from collections import defaultdict

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rostest_utils import DDS_TIMEOUT, wait_until
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from gait_common import contract
from gait_common.contract import DIAGNOSTICS_TOPIC
from gait_common.messages import joints_msg, message_class, multiarray_msg, stride_msg, topic_qos
from gait_common.topic_layouts import encode_phase, encode_policy, encode_stride

#: every contract topic's message class (gait_common.contract: name, type and QoS in one place)
TYPES = {t.name: message_class(t.type) for t in contract.TOPICS}


def stamp(t: float):
    from builtin_interfaces.msg import Time

    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def joint(t: float, names, position=(), velocity=(), effort=()) -> JointState:
    m = JointState()
    m.header.stamp = stamp(t)
    m.name = list(names)
    m.position = [float(x) for x in position]
    m.velocity = [float(x) for x in velocity]
    m.effort = [float(x) for x in effort]
    return m


def phase_msg(t: float, phi: float) -> JointState:
    return joints_msg(stamp(t), encode_phase(phi, 2 * math.pi))


def stride_event(t: float, k: int, valid: bool = True) -> DiagnosticArray:
    """/gait/stride: stride k starts at the sample of stamp t."""
    return stride_msg(stamp(t), encode_stride(k, valid))


def policy_msg(k: int, W) -> Float64MultiArray:
    return multiarray_msg(encode_policy(k, W))


def plan_json(bouts) -> str:
    return json.dumps({"profile": "test", "bouts": [
        {"label": label, "start": a, "end": b, "walking": True, "assist": assist, "analysis_start": a}
        for label, a, b, assist in bouts]})


class GraphProbe:
    """Publishes and records any contract topic; spin() processes callbacks."""

    def __init__(self, name: str = "probe") -> None:
        if not rclpy.ok():
            rclpy.init()
        self.node = rclpy.create_node(name)
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)
        self.pubs = {}
        self.got = defaultdict(list)

    def pub(self, topic: str):
        if topic not in self.pubs:
            self.pubs[topic] = self.node.create_publisher(TYPES[topic], topic, topic_qos(topic))
        return self.pubs[topic]

    def sub(self, *topics: str) -> None:
        """Subscribe in the order given. A participant's endpoint announcements reach the others
        reliably and in order, so a message received on the last topic proves that the sending node
        has matched the readers of every earlier one (whose messages it published before it matched
        would be lost: a volatile writer never delivers them)."""
        for topic in topics:
            self.node.create_subscription(TYPES[topic], topic, lambda m, t=topic: self.got[t].append(m),
                                          topic_qos(topic))

    def spin(self, timeout: float = 0.01) -> None:
        self.ex.spin_once(timeout_sec=timeout)

    def wait(self, cond, timeout: float, what: str) -> None:
        wait_until(cond, timeout, what, spin=self.spin)

    def wait_matched(self, topic: str, timeout: float = DDS_TIMEOUT) -> None:
        p = self.pub(topic)
        self.wait(lambda: p.get_subscription_count() > 0, timeout, f"a subscriber on {topic}")

    def wait_publisher(self, topic: str, timeout: float = DDS_TIMEOUT) -> None:
        self.wait(lambda: self.node.count_publishers(topic) > 0, timeout, f"a publisher on {topic}")

    def diag_values(self, node_name: str) -> dict:
        for arr in reversed(self.got[DIAGNOSTICS_TOPIC]):
            for st in arr.status:
                if st.name.endswith(node_name):
                    return {kv.key: kv.value for kv in st.values} | {"_message": st.message, "_level": st.level}
        return {}

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()
        if rclpy.ok():
            rclpy.try_shutdown()
