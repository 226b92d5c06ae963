"""Message plumbing shared by the nodes: QoS of the contract, stamps, JointState fields, joins.

Which topic gets which profile is the topic contract's (:mod:`gait_common.contract`, a key per
topic); the profiles themselves are built here, and :func:`topic_qos` gives a topic's.

The QoS choices (DESIGN.md, "QoS"):
- per-sample topics (`/orthosis/joint_states`, `/gait/phase`, `/orthosis/torque_command`, …):
  RELIABLE, KEEP_LAST 5000, VOLATILE. Lock-step, the learner and the bag need every sample. The
  nodes off the critical path (learner, recorder, session manager) may fall seconds behind the
  plant on a loaded 2-core machine, and a reliable KEEP_LAST writer silently overwrites what a slow
  reader has not acknowledged once its history is full: 5000 samples are 50 s at 100 Hz and
  12.5 s at 400 Hz of slack (measured: with depth 100 a loaded lock-step run lost a quarter of the
  samples in the bag). On loopback a reliable writer costs nothing measurable while readers keep
  up. The impedance node answers each sample once, so queued samples are not "stale commands":
  the driver's deadline check drops any command that arrives too late anyway.
- events (`/orthosis/heel_strike`, `/orthosis/toe_off`): RELIABLE, depth 1000.
- session topics (`/session/*`, `/pi2aan/mode`): RELIABLE, TRANSIENT_LOCAL, depth 1 (latched):
  a node that starts or restarts late still learns the plan, target and mode.

Names (DESIGN.md, "Namespaces"): every node creates its topics and services by relative name
(:func:`node_topic`), so ``--ros-args -r __ns:=/left`` moves them with the node; ``/clock``,
``/rosout``, ``/parameter_events`` and ``/diagnostics`` stay global, as ROS keeps them.
"""

from __future__ import annotations

import importlib
import math
from collections import deque
from collections.abc import Sequence
from typing import Any, Generic, TypeVar

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from . import contract
from .topic_layouts import Joints, MultiArray

__all__ = [
    "SAMPLE_QOS",
    "EVENT_QOS",
    "LATCHED_QOS",
    "DEFAULT_QOS",
    "CLOCK_QOS",
    "QOS",
    "topic_qos",
    "message_class",
    "stamp_ns",
    "stamp_s",
    "joint_state",
    "joint_values",
    "joints_msg",
    "multiarray_msg",
    "StampJoin",
    "GLOBAL_TOPICS",
    "node_topic",
    "stride_msg",
    "stride_pairs",
]

#: names that stay global whatever the node's namespace (ROS keeps them so: one clock per domain,
#: the aggregators listen to /diagnostics, whose statuses carry the fully qualified node name)
GLOBAL_TOPICS = frozenset({contract.CLOCK_TOPIC, "/rosout", "/parameter_events", contract.DIAGNOSTICS_TOPIC})


def node_topic(name: str) -> str:
    """A contract name as a node creates it: relative (``/gait/phase`` → ``gait/phase``), so the
    node's namespace applies; the names of :data:`GLOBAL_TOPICS` stay absolute."""
    if name in GLOBAL_TOPICS:
        return name
    return name.lstrip("/")

SAMPLE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=5000, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
EVENT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
#: the ROS default (what a depth of 10 gives): /diagnostics
DEFAULT_QOS = QoSProfile(depth=10)
#: the simulator's lock-step /clock: reliable, so that a recorder matching it loses no tick, and as
#: deep as a per-sample topic (it ticks once per sample): a reliable KEEP_LAST writer drops what a
#: slow reader has not acknowledged once its history is full, and with depth 10 the recorder lost
#: the first 0.5 s of /clock while it opened its first file
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=SAMPLE_QOS.depth, reliability=ReliabilityPolicy.RELIABLE)

#: the profile of each QoS key of gait_common.contract
QOS: dict[str, QoSProfile] = {
    "sample": SAMPLE_QOS, "event": EVENT_QOS, "latched": LATCHED_QOS, "default": DEFAULT_QOS, "clock": CLOCK_QOS,
}


def topic_qos(name: str) -> QoSProfile:
    """The QoS profile of a contract topic (absolute name), as every publisher and subscriber uses it."""
    return QOS[contract.topic(name).qos]


def message_class(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Type``; ImportError, AttributeError or ValueError if
    it is not installed or not of that form."""
    pkg, kind, name = msgtype.split("/")
    if kind != "msg":
        raise ValueError(f"message type {msgtype!r}: expected pkg/msg/Type")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def stamp_ns(stamp: Any) -> int:
    """builtin_interfaces/Time → integer nanoseconds (exact: used as a join key)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def stamp_s(stamp: Any) -> float:
    return stamp_ns(stamp) * 1e-9


def joint_state(stamp: Any, name: str, position: Sequence[float] = (), velocity: Sequence[float] = (),
                effort: Sequence[float] = ()) -> Any:
    """A one-joint sensor_msgs/JointState with the given stamp (the contract's per-sample shape)."""
    from sensor_msgs.msg import JointState

    m = JointState()
    m.header.stamp = stamp
    m.name = [name]
    m.position = [float(x) for x in position]
    m.velocity = [float(x) for x in velocity]
    m.effort = [float(x) for x in effort]
    return m


def joints_msg(stamp: Any, joints: Joints, frame_id: str = "") -> Any:
    """The sensor_msgs/JointState of a :class:`gait_common.topic_layouts.Joints` value (rclpy)."""
    from sensor_msgs.msg import JointState

    m = JointState()
    m.header.stamp = stamp
    m.header.frame_id = frame_id
    m.name = list(joints.names)
    m.position = list(joints.position)
    m.velocity = list(joints.velocity)
    m.effort = list(joints.effort)
    return m


def multiarray_msg(a: MultiArray) -> Any:
    """The std_msgs/Float64MultiArray of a :class:`gait_common.topic_layouts.MultiArray` value (rclpy)."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=d.label, size=d.size, stride=d.stride) for d in a.dims]
    msg.layout.data_offset = a.data_offset
    msg.data = list(a.data)
    return msg


def stride_msg(stamp: Any, pairs: Sequence[tuple[str, str]], hardware_id: str = "") -> Any:
    """The diagnostic_msgs/DiagnosticArray of a /gait/stride event (one status, level OK, the
    key-values of :func:`gait_common.topic_layouts.encode_stride`), stamped with the stride's
    first sample."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    from .topic_layouts import STRIDE_STATUS_NAME

    values = dict(pairs)
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = [DiagnosticStatus(
        level=DiagnosticStatus.OK, name=STRIDE_STATUS_NAME, hardware_id=hardware_id,
        message=f"stride {values.get('stride_index', '?')} starts "
                f"(previous valid: {values.get('last_stride_valid', '?')})",
        values=[KeyValue(key=k, value=v) for k, v in pairs])]
    return msg


def stride_pairs(msg: Any) -> list[tuple[str, str]]:
    """The key-values of a /gait/stride DiagnosticArray (rclpy's or rosbags'); ValueError if it has
    no status."""
    if not msg.status:
        raise ValueError(f"{contract.STRIDE_TOPIC}: expected one status, got none")
    return [(str(kv.key), str(kv.value)) for kv in msg.status[0].values]


def joint_values(msg: Any, joint: str, *fields: str) -> tuple[float, ...]:
    """The named fields of one joint of a sensor_msgs/JointState, validated.

    Raises ValueError saying what is wrong: the joint is missing, a field array is shorter than
    the name list, or a value is NaN/inf.
    """
    names = list(msg.name)
    try:
        i = names.index(joint)
    except ValueError:
        raise ValueError(f"JointState has no '{joint}' entry (names: {names})") from None
    out = []
    for f in fields:
        arr = getattr(msg, f)
        if len(arr) <= i:
            raise ValueError(f"JointState '{joint}': '{f}' has {len(arr)} values for {len(names)} names")
        v = float(arr[i])
        if not math.isfinite(v):
            raise ValueError(f"JointState '{joint}': {f} is {v}")
        out.append(v)
    return tuple(out)


T = TypeVar("T")
U = TypeVar("U")


class StampJoin(Generic[T, U]):
    """Pairs two per-sample streams by stamp, in stamp order.

    ``left`` items (e.g. phase samples) wait for the ``right`` item (e.g. the measured angle)
    with the same stamp; right items older than the last pair are forgotten. Each stream is
    assumed to arrive in stamp order (one reliable publisher per topic).
    """

    def __init__(self, max_pending: int = 2000) -> None:
        self.right: dict[int, U] = {}
        self.pending: deque[tuple[int, T]] = deque()
        self.max_pending = max_pending
        self.dropped = 0
        self.last_paired = -1

    def add_right(self, key: int, item: U) -> None:
        if key <= self.last_paired:
            return
        self.right[key] = item
        if len(self.right) > self.max_pending:
            oldest = min(self.right)
            del self.right[oldest]
            self.dropped += 1

    def add_left(self, key: int, item: T) -> None:
        self.pending.append((key, item))
        if len(self.pending) > self.max_pending:
            self.pending.popleft()
            self.dropped += 1

    def pop_ready(self) -> tuple[int, T, U] | None:
        """The oldest complete pair, or None while the oldest left item still waits for its match."""
        while self.pending:
            key, left = self.pending[0]
            if key not in self.right:
                # Its right item can no longer come if a newer one has arrived already.
                if self.right and min(self.right) > key:
                    self.pending.popleft()
                    self.dropped += 1
                    continue
                return None
            self.pending.popleft()
            right = self.right.pop(key)
            for old in [k for k in self.right if k < key]:
                del self.right[old]
            self.last_paired = key
            return key, left, right
        return None

    def ready(self) -> list[tuple[int, T, U]]:
        """All pairs now complete, oldest first."""
        out = []
        while (pair := self.pop_ready()) is not None:
            out.append(pair)
        return out
