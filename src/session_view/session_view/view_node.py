"""``session_view``: the live session in a browser. It only subscribes; the page is served off the ROS thread.

Every callback decodes its message with the contract's decoders and appends plain values to the
view's buffers (:class:`session_view.state.SessionView`); a message that does not decode is
counted and shown, never drawn. The web server (:class:`session_view.server.PageServer`) runs
on a thread of its own and redraws each open page from the buffers ``update_hz`` times a second,
so no browser, however slow or gone, holds up a callback, and the view publishes nothing the
graph reads (only its own ``/diagnostics``).
"""

from __future__ import annotations

import os
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, Header, String

from gait_common.config import ConfigError
from gait_common.contract import (
    DIAGNOSTICS_TOPIC,
    EPOCH_COST_TOPIC,
    HEEL_STRIKE_TOPIC,
    JOINT_STATES_TOPIC,
    LANDSCAPE_TOPIC,
    MODE_TOPIC,
    PHASE_TOPIC,
    PLAN_TOPIC,
    STATE_TOPIC,
    STRIDE_TOPIC,
    TARGET_TOPIC,
    TORQUE_COMMAND_TOPIC,
)
from gait_common.messages import (
    joint_values,
    node_topic,
    stamp_ns,
    stride_pairs,
    topic_qos,
)
from gait_common.node_runtime import declare_config, diagnostic_status, publish_diagnostics, run_node
from gait_common.params import NodeParams
from gait_common.progress import ProgressLine
from gait_common.topic_layouts import MultiArray, decode_phase, decode_stride

from .config import ViewConfig, learner_config
from .page import FrameCache, make_document
from .server import PageServer
from .state import SessionView, Status

#: what the node declares (checked by ./run_session.sh before any node starts)
PARAMETERS = NodeParams("session_view", ((ViewConfig, ""),))

USAGE = """usage: session_view [--help] --ros-args --params-file config/view.yaml [-p port:=5006]

Serves the running session as a live page (Bokeh) at http://ADDRESS:PORT/ and prints that URL:
the session and its plan, J with beta_l/beta_u and the mean the mode rule uses, the landscape
g(phi) and its kernel values over the strides, the ankle against the target with the phase and
heel strikes, the torque command and the plant's limits and faults (/diagnostics). It only
subscribes. Replay a bag into it with session_player (docs/session_view.md).

parameters (section session_view:, config/view.yaml):
  address (str, 127.0.0.1), port (int, 5006; 0 = any free port), update_hz (float, 4.0),
  window_s (float, 4.0), buffer_samples (int), max_points (int),
  learner_params (str: the learner's parameter files, comma-separated, for beta_l, beta_u, M, mu)
"""


class ViewNode(Node):
    def __init__(self) -> None:
        super().__init__("session_view")
        self.cfg = declare_config(self, ViewConfig)
        self.view = SessionView(self.cfg, learner_config(self.cfg.learner_params))
        sub = self.create_subscription
        # /orthosis/joint_states only once the first phase sample shows the session running: the
        # lock-step simulator starts when min_subscribers readers of it are matched, which must be
        # the graph's own nodes, never the view (a view counted there could start a session before
        # the estimator or the learner listens)
        self.joint_states_sub: Any = None
        sub(JointState, node_topic(PHASE_TOPIC), self.on_phase, topic_qos(PHASE_TOPIC))
        sub(JointState, node_topic(TORQUE_COMMAND_TOPIC),
            self.ankle(TORQUE_COMMAND_TOPIC, "effort", self.view.on_command), topic_qos(TORQUE_COMMAND_TOPIC))
        sub(Header, node_topic(HEEL_STRIKE_TOPIC), self.on_heel_strike, topic_qos(HEEL_STRIKE_TOPIC))
        sub(DiagnosticArray, node_topic(STRIDE_TOPIC), self.on_stride, topic_qos(STRIDE_TOPIC))
        sub(Float64, node_topic(EPOCH_COST_TOPIC), self.guard(EPOCH_COST_TOPIC, self.view.on_cost), 100)
        sub(Float64MultiArray, node_topic(LANDSCAPE_TOPIC),
            self.guard(LANDSCAPE_TOPIC, self.view.on_landscape, MultiArray.of), 100)
        sub(String, node_topic(MODE_TOPIC), self.guard(MODE_TOPIC, self.view.on_mode), topic_qos(MODE_TOPIC))
        sub(String, node_topic(PLAN_TOPIC), self.guard(PLAN_TOPIC, self.view.on_plan), topic_qos(PLAN_TOPIC))
        sub(String, node_topic(STATE_TOPIC), self.guard(STATE_TOPIC, self.view.on_state), topic_qos(STATE_TOPIC))
        sub(Float64MultiArray, node_topic(TARGET_TOPIC),
            self.guard(TARGET_TOPIC, self.view.on_target, MultiArray.of), topic_qos(TARGET_TOPIC))
        sub(DiagnosticArray, DIAGNOSTICS_TOPIC, self.on_diagnostics, topic_qos(DIAGNOSTICS_TOPIC))
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC))
        period = 1.0 / self.cfg.update_hz
        self.server = PageServer(make_document(FrameCache(self.view.frame, period), int(period * 1000)),
                                 self.cfg.address, self.cfg.port)
        try:
            self.server.start()
        except OSError as exc:
            raise ConfigError(f"parameters 'address'/'port': {exc}; expected a free port "
                              "(-p port:=0 picks one)") from None
        announce(f"session_view: live view at {self.server.url}")
        self.create_timer(1.0, self.publish_diagnostics)

    def guard(self, topic: str, handle: Any, convert: Any = None):
        """A callback that hands the message's value to ``handle`` and counts one that does not decode."""

        def callback(msg: Any) -> None:
            try:
                handle(convert(msg) if convert is not None else msg.data)
            except ValueError as exc:
                self.dropped(topic, exc)

        return callback

    def dropped(self, topic: str, exc: Exception) -> None:
        n = self.view.drop(topic)
        if n == 1 or n % 1000 == 0:
            self.get_logger().warning(f"{topic}: message not shown ({n} so far): {exc}")

    def ankle(self, topic: str, field: str, handle: Any):
        """A JointState callback that hands (stamp, the ankle's ``field``) to ``handle``."""

        def callback(msg: JointState) -> None:
            try:
                (value,) = joint_values(msg, "ankle", field)
            except ValueError as exc:
                return self.dropped(topic, exc)
            handle(stamp_ns(msg.header.stamp), value)

        return callback

    def on_phase(self, msg: JointState) -> None:
        try:
            phi = decode_phase(msg.name, msg.position)
        except ValueError as exc:
            return self.dropped(PHASE_TOPIC, exc)
        self.view.on_phase(stamp_ns(msg.header.stamp), phi)
        if self.joint_states_sub is None:
            self.joint_states_sub = self.create_subscription(
                JointState, node_topic(JOINT_STATES_TOPIC),
                self.ankle(JOINT_STATES_TOPIC, "position", self.view.on_sample), topic_qos(JOINT_STATES_TOPIC))

    def on_heel_strike(self, msg: Header) -> None:
        self.view.on_heel_strike(stamp_ns(msg.stamp))

    def on_stride(self, msg: DiagnosticArray) -> None:
        try:
            k, valid = decode_stride(stride_pairs(msg))
        except ValueError as exc:
            return self.dropped(STRIDE_TOPIC, exc)
        self.view.on_stride(k, valid)

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        own = self.get_fully_qualified_name()
        self.view.on_diagnostics([
            Status(st.name, int.from_bytes(st.level, "little") if isinstance(st.level, bytes) else int(st.level),
                   st.message, {kv.key: kv.value for kv in st.values})
            for st in msg.status if st.name != own])

    def publish_diagnostics(self) -> None:
        values = {"url": self.server.url, **{f"dropped {t}": n for t, n in self.view.dropped.items()}}
        level, message = (1, "dropped malformed input") if self.view.dropped else (0, "serving")
        publish_diagnostics(self, self.pub_diag, [diagnostic_status(self, level, message, values)])

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def announce(line: str) -> None:
    """The URL on stdout, and where the session's progress goes (PI2AAN_PROGRESS, as the session
    manager writes it: ./run_session.sh's terminal)."""
    print(line, flush=True)
    path = os.environ.get("PI2AAN_PROGRESS", "")
    if path:
        try:
            with open(path, "a") as fh:
                ProgressLine(fh, tty=False).line(line)
        except OSError:
            pass


def main(args: list[str] | None = None) -> int:
    # the EventsExecutor (DESIGN.md, Executors): a few hundred callbacks a second, each an append under a lock
    return run_node(ViewNode, args, executor="events", usage=USAGE)


if __name__ == "__main__":
    sys.exit(main())
