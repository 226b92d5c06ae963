"""Bounded-lag lock-step: nodes off the critical path report progress, the plant waits for them.

In lock-step the simulator advances as soon as the torque command of the last sample arrives, so
the graph runs as fast as the critical path (sim → phase estimator → impedance → sim) allows. A
node that must see every sample but is not on that path — the session recorder — can then fall
arbitrarily far behind, and a reliable KEEP_LAST queue silently overwrites what it has not read
(measured on this machine: a loaded run lost three quarters of the samples in the bag). So such a
*follower* publishes, on ``/lockstep/progress`` (std_msgs/Header, ``frame_id`` = its node name),
the stamp of the newest sample it has handled, and the simulator does not step more than
``max_lag_s`` of sample time ahead of the slowest follower. Before the first sample a follower says
"ready" (stamp 0) once it is matched with the publishers of the per-sample topics, and the
simulator starts only when every follower has; at the end it holds at the end of the plan, and the
session manager waits until the followers have reported the last sample. The lag bound is far below the
per-sample QoS depth (gait_common.messages.SAMPLE_QOS), so nothing is lost, and the followers
never touch the learning trajectory, so determinism is unaffected.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from .contract import PROGRESS_TOPIC

__all__ = ["ProgressReporter", "FollowerGate"]


class ProgressReporter:
    """Follower side: call :meth:`processed` with each sample stamp handled; publishes every ``every``."""

    def __init__(self, node: Any, every: int = 20) -> None:
        from std_msgs.msg import Header

        from .messages import node_topic, topic_qos

        self._Header = Header
        self.name = node.get_name()
        self.pub = node.create_publisher(Header, node_topic(PROGRESS_TOPIC), topic_qos(PROGRESS_TOPIC))
        self.every = max(1, int(every))
        self.count = 0
        self.last: Any = None  # newest stamp handled and not yet reported

    def processed(self, stamp: Any) -> None:
        self.count += 1
        self.last = stamp
        if self.count % self.every == 0:
            self.pub.publish(self._Header(stamp=stamp, frame_id=self.name))
            self.last = None

    def flush(self, ready: bool = True) -> None:
        """Call from a wall-clock timer. Before the first sample: say "ready" (stamp 0) while
        ``ready`` holds, so that the plant starts only once this follower can see every per-sample
        topic. After it: report the newest stamp if it has not been (when the plant holds at the
        end of a session, the last few samples are reported too)."""
        if self.count == 0:
            if ready:
                self.pub.publish(self._Header(frame_id=self.name))
        elif self.last is not None:
            self.pub.publish(self._Header(stamp=self.last, frame_id=self.name))
            self.last = None

    @staticmethod
    def all_ready(gate: FollowerGate) -> bool:
        """Has every follower of ``gate`` said ready (or reported a sample)?"""
        return all(f in gate.progress for f in gate.followers)


class FollowerGate:
    """Plant side: may the plant publish a sample stamped ``next_ns``?"""

    def __init__(self, followers: Iterable[str], max_lag_s: float) -> None:
        self.followers = [f for f in followers if f]
        self.max_lag_ns = int(max_lag_s * 1e9)
        self.progress: dict[str, int] = {}
        self.waits = 0

    def on_progress(self, msg: Any) -> None:
        name = str(msg.frame_id)
        if name in self.followers:
            ns = int(msg.stamp.sec) * 1_000_000_000 + int(msg.stamp.nanosec)
            self.progress[name] = max(ns, self.progress.get(name, -1))

    def lag_ok(self, next_ns: int) -> bool:
        if not self.followers:
            return True
        slowest = min(self.progress.get(f, -1) for f in self.followers)
        # Before a follower's first report it has seen nothing: allow the first max_lag_s.
        return next_ns - max(slowest, 0) <= self.max_lag_ns
