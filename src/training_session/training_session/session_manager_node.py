"""Node `session_manager`: runs the protocol of Sec. III-C on the session clock.

At start it lays out the plan (training_session.timeline, from training_session.protocol) and
latches it on `/session/plan`; every node then acts on the stamp of each sample. It announces the
bout on `/session/state`, derives the subject's target from the last minute of BSLN
(training_session.target_builder) when the timeline says it is due, latches it on
`/session/target_trajectory` during the break before T-1, and exits 0 when the plan is over
(./run_session.sh then stops the graph). In lock-step (`use_sim_time:=true`) the plan starts at
t = 0 of the simulator's clock; in real time `start_delay_s` after the manager starts.

Progress (training_session.progress, docs/cli.md): one line per walking bout and, on a terminal, a
live status line, written to the file named by the environment variable PI2AAN_PROGRESS
(./run_session.sh: its own stdout) or else to stdout.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, Header, String

from gait_common.contract import (
    DIAGNOSTICS_TOPIC,
    EPOCH_COST_TOPIC,
    HEEL_STRIKE_TOPIC,
    JOINT_STATES_TOPIC,
    MODE_TOPIC,
    PLAN_TOPIC,
    PROGRESS_TOPIC,
    STATE_TOPIC,
    TARGET_TOPIC,
)
from gait_common.lockstep import FollowerGate
from gait_common.messages import (
    joint_values,
    multiarray_msg,
    node_topic,
    stamp_ns,
    stamp_s,
    topic_qos,
)
from gait_common.node_runtime import declare_config, diagnostic_status, publish_diagnostics, run_node
from gait_common.params import NodeParams
from gait_common.progress import ProgressLine
from gait_common.topic_layouts import encode_target

from .progress import SessionProgress
from .protocol import PROFILES, ProfileConfig, SessionConfig
from .timeline import SessionTimeline

#: what the node declares (checked by ./run_session.sh before any node starts)
PARAMETERS = NodeParams(
    "session_manager", ((SessionConfig, ""), *((ProfileConfig, f"{name}.") for name in PROFILES))
)

USAGE = """usage: session_manager [--ros-args --params-file config/session.yaml -p profile:=short ...]

Runs BSLN, T-1..T-4 and PT-1..PT-3 (Sec. III-C) and publishes /session/plan, /session/state and
/session/target_trajectory. Exits 0 when the session is over."""


def progress_stream():
    """Where the progress goes: PI2AAN_PROGRESS (a path: a terminal, a file or /proc/<pid>/fd/1,
    opened for appending, line-buffered), else stdout; stdout if the path cannot be opened."""
    path = os.environ.get("PI2AAN_PROGRESS", "")
    if path:
        try:
            return open(path, "a", buffering=1, encoding="utf-8")
        except OSError as exc:
            print(f"session_manager: PI2AAN_PROGRESS={path}: {exc.strerror}; progress goes to stdout", file=sys.stderr)
    return sys.stdout


class SessionManagerNode(Node):
    def __init__(self) -> None:
        super().__init__("session_manager")
        self.cfg = declare_config(self, SessionConfig)
        profiles = {name: declare_config(self, ProfileConfig, prefix=f"{name}.") for name in PROFILES}
        self.profile = profiles[self.cfg.profile]
        sim_time = self.get_parameter("use_sim_time").value
        t0 = 0.0 if sim_time else self.now_s() + self.cfg.start_delay_s
        self.timeline = SessionTimeline(self.profile, self.cfg, t0)
        self.plan = self.timeline.plan
        self.state = ""
        self.finished = False
        self.error = ""

        self.pub_plan = self.create_publisher(String, node_topic(PLAN_TOPIC), topic_qos(PLAN_TOPIC))
        self.pub_state = self.create_publisher(String, node_topic(STATE_TOPIC), topic_qos(STATE_TOPIC))
        self.pub_target = self.create_publisher(Float64MultiArray, node_topic(TARGET_TOPIC), topic_qos(TARGET_TOPIC))
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC))
        self.create_subscription(JointState, node_topic(JOINT_STATES_TOPIC), self.on_joint_states,
                                 topic_qos(JOINT_STATES_TOPIC))
        self.create_subscription(Header, node_topic(HEEL_STRIKE_TOPIC), self.on_heel_strike,
                                 topic_qos(HEEL_STRIKE_TOPIC))
        # The end of the session waits for the followers (the recorder) to have handled the last
        # sample: the nodes are stopped right after the manager exits, and what a stopped
        # publisher had not yet delivered would be missing from the bag.
        self.followers = FollowerGate(self.cfg.followers, 0.0)
        self.create_subscription(Header, node_topic(PROGRESS_TOPIC), self.followers.on_progress,
                                 topic_qos(PROGRESS_TOPIC))
        self.last_sample_ns = -1
        self.done_since: float | None = None
        self.progress = SessionProgress(self.plan, ProgressLine(progress_stream()))
        self.create_subscription(Float64, node_topic(EPOCH_COST_TOPIC),
                                 lambda m: self.progress.on_cost(self.now_s(), float(m.data)),
                                     topic_qos(EPOCH_COST_TOPIC))
        self.create_subscription(String, node_topic(MODE_TOPIC),
                                 lambda m: self.progress.on_mode(self.now_s(), str(m.data)), topic_qos(MODE_TOPIC))
        self.pub_plan.publish(String(data=self.plan.to_json()))
        self.get_logger().info(
            f"profile {self.cfg.profile}: {len(self.plan.bouts)} bouts "
            f"from t = {self.plan.start:.1f} s to {self.plan.end:.1f} s"
        )
        self.create_timer(0.05, self.tick)  # on the ROS clock: sim time in lock-step
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self.publish_diagnostics, clock=steady)

    def now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_heel_strike(self, msg: Header) -> None:
        self.timeline.add_heel_strike(stamp_s(msg.stamp))
        self.progress.on_heel_strike(stamp_s(msg.stamp))

    def on_joint_states(self, msg: JointState) -> None:
        try:
            (theta,) = joint_values(msg, "ankle", "position")
        except ValueError:
            return  # the nodes on the control path count these; the baseline just skips them
        t = stamp_s(msg.header.stamp)
        self.last_sample_ns = max(self.last_sample_ns, stamp_ns(msg.header.stamp))
        try:
            target = self.timeline.add_sample(t, theta)
        except ValueError as exc:
            self.error = str(exc)
            self.get_logger().error(f"cannot derive the target: {exc}")
            raise SystemExit(1) from exc
        if target is not None:
            self.pub_target.publish(multiarray_msg(encode_target(np.radians(target.samples_deg))))
            self.get_logger().info(
                f"target from {self.timeline.collector.strides_used} baseline strides; bump centred at "
                f"{100 * target.center_phase / (2 * np.pi):.1f} % of the cycle"
            )

    def tick(self) -> None:
        t = self.now_s()
        state = self.timeline.state_at(t)
        if state != self.state:
            self.state = state
            self.pub_state.publish(String(data=state))
            self.get_logger().info(f"t = {t:.1f} s: {state}")
        if not self.finished:
            self.progress.tick(t)
        if state == "done" and not self.finished:
            self.progress.close(t)
            self.finished = True
            self.done_since = time.monotonic()
            # Let the latched "done" reach the recorder, and the followers catch up, before the end.
            self.create_timer(0.1, self.exit_when_followers_done, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def exit_when_followers_done(self) -> None:
        waited = time.monotonic() - (self.done_since or time.monotonic())
        if waited < 0.5:
            return
        behind = [f for f in self.followers.followers if self.followers.progress.get(f, -1) < self.last_sample_ns]
        if behind and waited < self.cfg.follower_timeout_s:
            return
        if behind:
            self.get_logger().warning(f"ending the session although {', '.join(behind)} has not reported the last "
                                      f"sample within {self.cfg.follower_timeout_s} s")
        raise SystemExit(0)

    def publish_diagnostics(self) -> None:
        level = DiagnosticStatus.ERROR if self.error else DiagnosticStatus.OK
        collector = self.timeline.collector
        values = {"state": self.state, "profile": self.cfg.profile, "target": self.timeline.target_done,
                  "baseline_samples": len(collector.t), "baseline_heel_strikes": len(collector.heel_strikes)}
        publish_diagnostics(self, self.pub_diag, [diagnostic_status(self, level, self.error or "ok", values)])


#: the prefix of the last /session/state of a session stopped before its plan's end (docs/reliability.md)
STOPPED_STATE = "stopped"


def on_stop(node: SessionManagerNode, signum: int) -> int:
    """SIGINT/SIGTERM: a session stopped before the plan's end is partial: say so on the latched
    /session/state (the recorder keeps it in the bag, where the analysis reads it) and exit 1."""
    if node.finished:
        return 0
    t = node.now_s()
    text = f"{STOPPED_STATE} at t = {t:.1f} s during {node.state or 'the start'} (signal {signum}): partial session"
    node.pub_state.publish(String(data=text))
    node.get_logger().error(f"{text}; the plan ends at t = {node.plan.end:.1f} s")
    return 1


def main(args: list[str] | None = None) -> int:
    return run_node(SessionManagerNode, args, executor="single", usage=USAGE, on_stop=on_stop)


if __name__ == "__main__":
    sys.exit(main())
