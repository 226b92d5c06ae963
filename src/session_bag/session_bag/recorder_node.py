"""``session_recorder``: record the session's topics as raw CDR into a crash-safe MCAP bag.

Thin wrapper: subscriptions with ``raw=True`` (bytes are never re-serialised), the receive time
on the node clock (sim time in lock-step) as the bag timestamp, the publishers' offered QoS from
the graph, and :class:`session_bag.writer.BagWriter` for the files: one per walking bout, chunks
of one second written and fsynced as they close. SIGINT/SIGTERM close the bag cleanly; a SIGKILL
loses about the open chunk (``chunk_seconds`` of data) — ``pi2aan-bag-recover`` keeps every
complete chunk of the open file.
"""

from __future__ import annotations

import struct
import sys
import time
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from gait_common.config import ConfigError
from gait_common.contract import (
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    JOINT_STATES_TOPIC,
    MATCH_TOPIC,
    PHASE_TOPIC,
    PLAN_TOPIC,
    TORQUE_COMMAND_TOPIC,
)
from gait_common.lockstep import MatchLedger, ProgressReporter
from gait_common.messages import GLOBAL_TOPICS, message_class, node_topic, topic_qos
from gait_common.node_runtime import SHUTDOWN_ERRORS, declare_config, diagnostic_status, publish_diagnostics, run_node
from gait_common.params import NodeParams

from .layout import BagError, latched_qos, qos_from_graph, volatile_qos
from .recorder import (
    BOUT_TOPIC,
    NOT_BOUTS,
    RecorderConfig,
    TopicSpec,
    bag_path,
    topic_specs,
    walking_bouts,
)
from .writer import BagWriter

#: what the node declares (checked by ./run_session.sh before any node starts)
PARAMETERS = NodeParams("session_recorder", ((RecorderConfig, ""),), extra={"topics": [""]})

USAGE = """usage: session_recorder [--help] [--ros-args --params-file config/session.yaml -p name:=value ...]

Records the topics of docs/DESIGN.md (or the parameter 'topics') as raw CDR into a rosbag2 bag
(metadata.yaml version 9 + MCAP, zstd per chunk) at <output_dir>/<session_name>/: one MCAP file
per walking bout (/session/state), chunks of chunk_seconds written and fsynced as they close, so
that a killed recorder loses about that much (then run: pi2aan-bag-recover BAG).
Stop it with Ctrl-C or SIGTERM.

parameters (section session_recorder:):
  output_dir (str, 'bags'), session_name (str, '' = session_<UTC date_time>),
  topics (string array, empty = the contract's), split_by_bout (bool, true),
  split_seconds (float, 1800, in [1, 86400]), chunk_seconds (float, 1.0, in [0.05, 2]),
  queue_depth (int, 5000), discovery_period_s (float, 0.5), fsync (bool, true), use_sim_time
"""


#: per-sample topics of the control path: the recorder says ready (gait_common.lockstep) once
#: each has a publisher and every publisher of them (and of /clock) has said it matched the
#: recorder, so that a lock-step session does not start without them or lose their first samples
CONTROL_PATH_TOPICS = (JOINT_STATES_TOPIC, PHASE_TOPIC, TORQUE_COMMAND_TOPIC)
READY_TIMEOUT_S = 10.0  # then ready anyway, naming what is missing: a topic without a publisher,
#                         a publisher that never says what it matched (not a node of this project)


def _cdr_string(data: bytes) -> str | None:
    """The text of a std_msgs/String in CDR (4-byte encapsulation header, uint32 length with the NUL)."""
    try:
        (n,) = struct.unpack_from("<I", data, 4)
        return bytes(data[8 : 8 + n]).rstrip(b"\0").decode()
    except (struct.error, UnicodeDecodeError):
        return None


class SessionRecorder(Node):
    def __init__(self) -> None:
        super().__init__("session_recorder")
        self.cfg = declare_config(self, RecorderConfig)
        try:
            topics = self.declare_parameter("topics", [""]).value or []
        except Exception as exc:
            raise ConfigError(f"parameter 'topics': {exc}; expected a list of topic names") from None
        self.specs = topic_specs(list(topics))
        self.path = bag_path(self.cfg)
        try:
            self.writer = BagWriter(
                self.path, split_seconds=self.cfg.split_seconds, chunk_seconds=self.cfg.chunk_seconds,
                fsync=self.cfg.fsync, background_close=True,
            )
        except BagError as exc:
            raise ConfigError(f"parameters 'output_dir'/'session_name': {exc}") from None
        self.counts: dict[str, int] = {}
        self.write_errors = 0
        self._progress = ProgressReporter(self)  # lock-step flow control (gait_common.lockstep)
        self._matches = MatchLedger()
        self._match_sub = self.create_subscription(String, node_topic(MATCH_TOPIC),
                                                   lambda m: self._matches.on_report(m.data), topic_qos(MATCH_TOPIC))
        self._first_seen: dict[tuple[str, str], float] = {}
        self._waived: set[tuple[str, str]] = set()
        # wall clock: sim time stands still before the start and once the plant holds at the end
        self._started_at = time.monotonic()
        self.create_timer(0.2, lambda: self._progress.flush(self._progress.count == 0 and self._ready()),
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._subs: dict[str, Any] = {}
        self._offered: dict[str, int] = {}  # topic -> publishers whose QoS is recorded
        self._bout = ""  # the walking bout of the open file (split_by_bout)
        self._walking: set[str] | None = None  # the plan's walking bouts, once /session/plan is seen
        self._pending: list[TopicSpec] = []
        for spec in self.specs:
            if spec.msgtype and not spec.match_publisher:
                self._subscribe(spec, None)
            else:
                self._pending.append(spec)
        self._chunks_seen = -1
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC))
        self.create_timer(self.cfg.chunk_seconds, self._wall_flush, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.create_timer(1.0, self._diagnostics)
        # wall clock: with use_sim_time a ROS-time timer would not fire before the first /clock, and
        # /clock itself is among the topics subscribed on discovery (its first 0.5 s were lost so)
        self.create_timer(self.cfg.discovery_period_s, self._discover, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"recording {len(self.specs)} topic(s) to {self.path}")

    # -- subscriptions
    def _subscribe(self, spec: TopicSpec, offered: list[Any] | None) -> None:
        depth = self.cfg.queue_depth
        if offered:
            reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
            latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
            bag_qos = [qos_from_graph(p) for p in offered]
        else:
            reliable, latched = not spec.best_effort, spec.latched
            bag_qos = [latched_qos() if latched else volatile_qos(best_effort=spec.best_effort)]
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=depth,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )
        try:
            cls = message_class(spec.msgtype)
        except (ImportError, AttributeError, ValueError):
            self.get_logger().error(f"topic {spec.topic}: message type {spec.msgtype!r} is not installed; not recorded")
            return
        self.writer.add_topic(spec.topic, spec.msgtype, bag_qos)
        topic, msgtype = spec.topic, spec.msgtype
        self.counts[topic] = 0

        def cb(data: bytes, topic: str = topic, msgtype: str = msgtype) -> None:
            self._on_message(topic, msgtype, data)

        # relative, so a namespaced recorder records its own graph (under the contract's names)
        self._subs[topic] = self.create_subscription(cls, node_topic(topic), cb, qos, raw=True)

    def _ready(self) -> bool:
        """Lock-step start-up (the simulator waits for this): each control-path topic recorded has
        a publisher, no recorded publisher waits for discovery, and every publisher of a per-sample
        or event topic that says what it matched (gait_common.lockstep.MatchReporter) has matched
        this recorder. What is still missing after READY_TIMEOUT_S is named once and waived."""
        now = time.monotonic()
        missing = [(t, "") for t in CONTROL_PATH_TOPICS if t in self._subs and not self._publisher_nodes(t)]
        missing += [(s.topic, "") for s in self._pending if self._publisher_nodes(s.topic)]  # /clock, soon subscribed
        watched = {self.resolve_topic_name(node_topic(t)): self._publisher_nodes(t) for t, sub in self._subs.items()
                   if (t not in GLOBAL_TOPICS or t == CLOCK_TOPIC) and not self._latched(t)}
        required = {self.resolve_topic_name(node_topic(t)) for t in (*CONTROL_PATH_TOPICS, CLOCK_TOPIC)}
        missing += [(t, p) for p, t in self._matches.unconfirmed(self.get_fully_qualified_name(), watched, required)]
        still = []
        for key in missing:
            seen = self._first_seen.setdefault(key, now)
            if key in self._waived:
                continue
            if now - max(seen, self._started_at) > READY_TIMEOUT_S:
                self._waived.add(key)
                topic, pub = key
                what = (f"{pub} has not said it matched this recorder on {topic}" if pub
                        else f"{topic} not subscribed yet" if topic in {p.topic for p in self._pending}
                        else f"no publisher of {topic}")
                self.get_logger().warning(f"{what} after {READY_TIMEOUT_S} s: ready without it")
                continue
            still.append(key)
        return not still

    def _publisher_nodes(self, topic: str) -> list[str]:
        """The publisher nodes (``/ns/name``) of a contract topic, as this node resolves it."""
        infos = self.get_publishers_info_by_topic(self.resolve_topic_name(node_topic(topic)))
        return sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos})

    def _latched(self, topic: str) -> bool:
        """Transient-local: a late match loses nothing."""
        return self._subs[topic].qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL

    def _record_offered_qos(self, topic: str, final: bool) -> None:
        """Record the QoS the topic's publishers offer, as the graph reports them (rosbag2 does the
        same). Fixed from the topic's first message on (``final``): rosbags matches each file's
        channel to metadata.yaml's topic by its QoS, so it must never change within a bag."""
        try:
            pubs = self.get_publishers_info_by_topic(topic)
        except SHUTDOWN_ERRORS:  # the graph is not available (shutting down)
            pubs = []
        if pubs and len(pubs) > self._offered.get(topic, 0):
            self.writer.set_qos(topic, [qos_from_graph(p.qos_profile) for p in pubs])
            self._offered[topic] = len(pubs)
        if final:
            self._offered[topic] = 1 << 30

    def _on_message(self, topic: str, msgtype: str, data: bytes) -> None:
        if self._offered.get(topic, 0) < 1 << 30:
            self._record_offered_qos(topic, final=True)  # before the topic's first message reaches a file
        if topic == BOUT_TOPIC and self.cfg.split_by_bout:
            self._maybe_roll(data)
        elif topic == PLAN_TOPIC and (text := _cdr_string(data)) is not None:
            self._walking = walking_bouts(text) or self._walking
        try:
            self.writer.write(topic, msgtype, self.get_clock().now().nanoseconds, data)
            self.counts[topic] += 1
            if topic == JOINT_STATES_TOPIC and len(data) >= 12:
                # lock-step flow control: the stamp is the first field after the CDR header
                sec, nanosec = struct.unpack_from("<iI", data, 4)
                self._progress.processed(Time(sec=sec, nanosec=nanosec))
        except (BagError, OSError) as exc:
            self.write_errors += 1
            if self.write_errors == 1 or self.write_errors % 1000 == 0:
                self.get_logger().error(f"{self.path}: cannot write a message of {topic}: {exc}")

    def _maybe_roll(self, data: bytes) -> None:
        """A new file when /session/state names a new walking bout."""
        state = _cdr_string(data)
        if state is None or state == self._bout:
            return
        if (state not in self._walking) if self._walking is not None else (state in NOT_BOUTS):
            return
        if self._bout:  # the first bout's file keeps what came before it
            try:
                self.writer.roll()
            except (BagError, OSError) as exc:
                self.write_errors += 1
                self.get_logger().error(f"{self.path}: cannot close an MCAP file: {exc}")
        self._bout = state

    def _discover(self) -> None:
        for topic in self._subs:
            if self._offered.get(topic, 0) < 1 << 30:
                self._record_offered_qos(topic, final=False)
        if not self._pending:
            return
        types = dict(self.get_topic_names_and_types())
        still: list[TopicSpec] = []
        for spec in self._pending:
            resolved = self.resolve_topic_name(node_topic(spec.topic))  # with the namespace and remaps
            names = types.get(resolved)
            pubs = self.get_publishers_info_by_topic(resolved) if names else []
            if not names or not pubs:
                still.append(spec)
                continue
            msgtype = spec.msgtype or names[0]
            if spec.msgtype and spec.msgtype not in names:
                self.get_logger().error(
                    f"topic {spec.topic}: published as {names}, expected {spec.msgtype}; not recorded"
                )
                continue
            self._subscribe(TopicSpec(spec.topic, msgtype), [p.qos_profile for p in pubs])
        self._pending = still

    # -- files
    def _wall_flush(self) -> None:
        """Write the open chunk out if none was written for a whole period (data time standing
        still, or data slower than chunk_seconds per chunk)."""
        try:
            n = self.writer.chunks_written
            if n == self._chunks_seen:
                self.writer.flush()
            self._chunks_seen = self.writer.chunks_written
        except (BagError, OSError) as exc:
            self.write_errors += 1
            self.get_logger().error(f"{self.path}: cannot write a chunk: {exc}")

    def _diagnostics(self) -> None:
        level = 2 if self.write_errors else 0  # DiagnosticStatus ERROR / OK (ints: diagnostic_status packs them)
        values: dict[str, Any] = {"bag": str(self.path), "messages": self.writer.message_count,
                                  "write_errors": self.write_errors,
                                  "waiting_for_topics": ",".join(s.topic for s in self._pending)}
        values.update({f"count {t}": n for t, n in self.counts.items()})
        status = diagnostic_status(self, level, "recording" if not self.write_errors else "write errors", values)
        publish_diagnostics(self, self._diag_pub, [status])

    def destroy_node(self) -> None:
        try:
            self.writer.close()
            self.get_logger().info(f"closed {self.path}: {self.writer.message_count} messages")
        except Exception as exc:  # the bag on disk stays readable up to the last closed file
            print(f"error: closing {self.path}: {exc}", file=sys.stderr)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    # run_node treats a signal that lands while the executor builds its wait set as a clean stop.
    # The recorder is stopped last (run_session.sh): it first writes what is still queued for it,
    # for up to 2 s, then closes the bag.
    return run_node(SessionRecorder, args, executor="events", drain_s=2.0, usage=USAGE)


if __name__ == "__main__":
    sys.exit(main())
