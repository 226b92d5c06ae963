"""Bounded-lag lock-step: nodes off the critical path report progress, the plant waits for them.

In lock-step the simulator advances as soon as the torque command of the last sample arrives, so
the graph runs as fast as the critical path (sim → phase estimator → impedance → sim) allows. A
node that must see every sample but is not on that path — the session recorder — can then fall
arbitrarily far behind, and a reliable KEEP_LAST queue silently overwrites what it has not read
(measured on this machine: a loaded run lost three quarters of the samples in the bag). So such a
*follower* publishes, on ``/lockstep/progress`` (std_msgs/Header, ``frame_id`` = its node name),
the stamp of the newest sample it has handled, and the simulator does not step more than
``max_lag_s`` of sample time ahead of the slowest follower. Before the first sample a follower says
"ready" (stamp 0) once every publisher of the per-sample topics has matched it, and the simulator
starts only when every follower says so (now, not once: a follower can stop being ready when a new
publisher joins); at the end it holds at the end of the plan, and the
session manager waits until the followers have reported the last sample. The lag bound is far below the
per-sample QoS depth (gait_common.messages.SAMPLE_QOS), so nothing is lost, and the followers
never touch the learning trajectory, so determinism is unaffected.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from typing import Any

from .contract import MATCH_TOPIC, PROGRESS_TOPIC

__all__ = ["READY_FRESH_S", "FollowerGate", "MatchLedger", "MatchReporter", "ProgressReporter"]

#: a follower's "ready" counts for this long (wall seconds; it repeats it every 0.2 s)
READY_FRESH_S = 1.0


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
    def all_ready(gate: FollowerGate, now: float | None = None) -> bool:
        """Has every follower of ``gate`` said ready (within READY_FRESH_S of ``now``, if given)
        or reported a sample?"""
        if now is None:
            return all(f in gate.progress for f in gate.followers)
        return all(gate.progress.get(f, -1) > 0 or now - gate.ready_at.get(f, -1e300) <= READY_FRESH_S
                   for f in gate.followers)


class MatchReporter:
    """Publisher side of the start-up handshake. DDS matches a writer and a reader in two
    processes separately: a reader can see the writer (and the recorder say ready) before the
    writer has matched the reader, and whatever the writer sends until then is lost for that reader
    (measured: the first 1.22 s of /gait/phase missing from a bag of a loaded run). Only the
    writer's process knows its matches, so it says them: every 0.2 s (wall clock) until the
    session runs, for each of the node's publishers, the fully qualified names of the
    subscriptions its participant has matched, as JSON on ``/lockstep/matched``."""

    def __init__(self, node: Any, period_s: float = 0.2) -> None:
        from rclpy.clock import Clock, ClockType
        from std_msgs.msg import Header, String

        from .messages import node_topic, topic_qos

        self._node, self._String = node, String
        self.name = node.get_fully_qualified_name()
        self.pub = node.create_publisher(String, node_topic(MATCH_TOPIC), topic_qos(MATCH_TOPIC))
        self._timer = node.create_timer(period_s, self.report, clock=Clock(clock_type=ClockType.STEADY_TIME))
        # a follower's first progress after sample 0 says the session runs: stop reporting
        self._sub = node.create_subscription(Header, node_topic(PROGRESS_TOPIC), self._on_progress,
                                             topic_qos(PROGRESS_TOPIC))

    def matched(self) -> dict[str, list[str]]:
        """Each publisher's topic -> the subscriptions matched to it (``/ns/node``)."""
        out: dict[str, list[str]] = {}
        for pub in self._node.publishers:
            topic = pub.topic_name
            if topic in (self.pub.topic_name, "/rosout", "/parameter_events"):
                continue
            infos = self._node.get_subscriptions_info_by_topic(topic)
            out[topic] = sorted({_fqn(i.node_namespace, i.node_name) for i in infos})
        return out

    def report(self) -> None:
        self.pub.publish(self._String(data=json.dumps({"node": self.name, "matched": self.matched()})))

    def _on_progress(self, msg: Any) -> None:
        if msg.stamp.sec or msg.stamp.nanosec:
            self.stop()

    def stop(self) -> None:
        if self._timer is not None:
            self._node.destroy_timer(self._timer)
            self._node.destroy_subscription(self._sub)
            self._timer = None


class MatchLedger:
    """Subscriber side: the latest :class:`MatchReporter` report of every publisher node."""

    def __init__(self) -> None:
        self.reports: dict[str, Mapping[str, list[str]]] = {}

    def on_report(self, text: str) -> None:
        try:
            data = json.loads(text)
            node, matched = str(data["node"]), dict(data["matched"])
        except (ValueError, KeyError, TypeError):
            return  # not a report of this protocol: nothing to learn from it
        self.reports[node] = matched

    def reported(self, publisher: str) -> bool:
        return publisher in self.reports

    def confirms(self, publisher: str, topic: str, reader: str) -> bool:
        """Has ``publisher`` said that its writer of ``topic`` matched ``reader``?"""
        return reader in self.reports.get(publisher, {}).get(topic, ())

    def unconfirmed(self, reader: str, publishers: Mapping[str, Iterable[str]],
                    required: Iterable[str]) -> list[tuple[str, str]]:
        """The (publisher, topic) pairs of ``publishers`` (topic -> publisher nodes) that have not
        said they matched ``reader``: a reporting publisher must have, and on a ``required``
        topic so must every publisher (one that never reports is the caller's to wait for or waive)."""
        need = set(required)
        return [(p, topic) for topic, pubs in publishers.items() for p in pubs
                if not self.confirms(p, topic, reader) and (topic in need or self.reported(p))]


def _fqn(namespace: str, name: str) -> str:
    return f"{namespace.rstrip('/')}/{name}"


class FollowerGate:
    """Plant side: may the plant publish a sample stamped ``next_ns``?"""

    def __init__(self, followers: Iterable[str], max_lag_s: float) -> None:
        self.followers = [f for f in followers if f]
        self.max_lag_ns = int(max_lag_s * 1e9)
        self.progress: dict[str, int] = {}
        self.ready_at: dict[str, float] = {}  # wall time of each follower's latest "ready"
        self.waits = 0

    def on_progress(self, msg: Any, now: float | None = None) -> None:
        name = str(msg.frame_id)
        if name in self.followers:
            ns = int(msg.stamp.sec) * 1_000_000_000 + int(msg.stamp.nanosec)
            self.progress[name] = max(ns, self.progress.get(name, -1))
            if ns == 0 and now is not None:
                self.ready_at[name] = now

    def lag_ok(self, next_ns: int) -> bool:
        if not self.followers:
            return True
        slowest = min(self.progress.get(f, -1) for f in self.followers)
        # Before a follower's first report it has seen nothing: allow the first max_lag_s.
        return next_ns - max(slowest, 0) <= self.max_lag_ns
