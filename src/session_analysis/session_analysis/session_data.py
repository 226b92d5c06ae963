"""A recorded session's bag read into arrays: the plan, targets, angles, heel strikes, landscapes, J, modes."""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.serde import SerdeError

from gait_common.contract import (
    EPOCH_COST_TOPIC,
    HEEL_STRIKE_TOPIC,
    JOINT_STATES_TOPIC,
    LANDSCAPE_TOPIC,
    MODE_TOPIC,
    PLAN_TOPIC,
    STATE_TOPIC,
    TARGET_TOPIC,
)
from gait_common.plan import Plan
from gait_common.topic_layouts import MultiArray, decode_landscape, decode_target
from session_bag.cdr import decode_joint_position, joint_position_offset
from session_bag.layout import BagError, typestore
from session_bag.reader import DamagedBagError, bag_files, custom_data, open_bag
from session_bag.scan import Records, ScanError, scan

TOPICS = (
    PLAN_TOPIC,
    TARGET_TOPIC,
    JOINT_STATES_TOPIC,
    HEEL_STRIKE_TOPIC,
    LANDSCAPE_TOPIC,
    EPOCH_COST_TOPIC,
    MODE_TOPIC,
    STATE_TOPIC,
)

#: what a malformed message raises on its way in: rosbags' CDR decoder (SerdeError), the layout
#: decoders and field checks (ValueError), the fast joint-state path (struct.error), a field array
#: shorter than the name list (IndexError)
MALFORMED: tuple[type[Exception], ...] = (SerdeError, ValueError, struct.error, IndexError)


# ---- reading ------------------------------------------------------------------------------
@dataclass
class SessionData:
    """The time series of one session, as read from its bag (times in seconds, angles in rad)."""

    path: Path
    plan: Plan
    targets: list[tuple[float, np.ndarray]]  # (publish time, θ_d over the cycle)
    t: np.ndarray  # joint-state stamps
    theta: np.ndarray  # ankle position
    heel_strikes: np.ndarray
    landscapes: list[tuple[float, np.ndarray, np.ndarray]]  # (time, w, g(φ_1…φ_P))
    costs: list[tuple[float, float]]  # (time, J in degrees)
    modes: list[tuple[float, str]]
    dropped: dict[str, int] = field(default_factory=dict)  # malformed messages per topic
    skipped: list[str] = field(default_factory=list)  # damaged chunks left out (--skip-damaged), one line each
    repaired: str | None = None  # what pi2aan-bag-recover left out of this bag, if it repaired it
    states: list[tuple[float, str]] = field(default_factory=list)  # /session/state (time, text)


def _stamp(header: Any) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def load_session(path: str | Path, skip_damaged: bool = False) -> SessionData:
    """Read what the analysis needs; a bag that is not a session raises BagError naming it.

    Every file is checked first (session_bag.integrity, the same check as pi2aan-bag-recover's):
    a damaged one raises DamagedBagError naming the file and the chunk, unless ``skip_damaged``
    and only whole chunks are damaged; then those chunks are left out and listed in ``skipped``.
    The joint states are read column-wise from the MCAP chunks (:mod:`session_bag.scan`)
    when the bag is indexed as the recorder writes it; otherwise, and for every other topic's
    decoding, message by message with rosbags. Both give the same arrays (tested)."""
    path = Path(path)
    skip: dict[Path, set[int]] = {}
    skipped: list[str] = []
    try:
        files = bag_files(path)
    except DamagedBagError as exc:
        if not (skip_damaged and exc.skippable):
            raise
        files, skip, skipped = exc.files, exc.skip_map(), [d.text() for d in exc.damages]
    try:
        found = scan(files, TOPICS, skip)
    except ScanError as exc:
        if skip:  # rosbags would read the damaged chunks as if they were whole
            raise BagError(f"{exc}; cannot leave damaged chunks out of a file the chunk reader does not read; "
                           f"expected a bag pi2aan-bag-recover {path} can repair") from None
        found = None
    if found is not None:
        c = _Collector.checked(path, found.topics, found.message_count)
        for topic, rec in found.records.items():
            if topic == JOINT_STATES_TOPIC:
                c.add_joint_states(rec)
                continue
            for k in range(len(rec)):
                c.add(topic, int(rec.log_time_ns[k]), rec.payload(k))
        out = c.session()
        out.skipped = skipped
        out.repaired = custom_data(path).get("pi2aan_recovered")
        return out
    with open_bag(path) as reader:
        c = _Collector.checked(path, reader.topics, reader.message_count)
        for topic, _, stamp_ns, data in reader.raw(TOPICS):
            c.add(topic, stamp_ns, data)
    out = c.session()
    out.repaired = custom_data(path).get("pi2aan_recovered")
    return out


class _Collector:
    """The per-topic lists of :func:`load_session`; malformed messages are counted in ``dropped``."""

    def __init__(self, path: Path, topics: dict[str, str]) -> None:
        self.path = path
        self.msgtypes = topics
        self.store = typestore()
        self.plan_text: str | None = None
        self.targets: list[tuple[float, np.ndarray]] = []
        self.ts: list[float] = []
        self.th: list[float] = []
        self.blocks: list[tuple[np.ndarray, np.ndarray]] = []  # (stamps, positions) read column-wise
        self.hs: list[float] = []
        self.landscapes: list[tuple[float, np.ndarray, np.ndarray]] = []
        self.costs: list[tuple[float, float]] = []
        self.modes: list[tuple[float, str]] = []
        self.states: list[tuple[float, str]] = []
        self.dropped: dict[str, int] = {}
        self.layout: tuple[bytes, int] | None = None  # (bytes 12..offset, offset) of the last joint state
        self._stamp = struct.Struct("<iI").unpack_from
        self._pos = struct.Struct("<d").unpack_from

    @classmethod
    def checked(cls, path: Path, topics: dict[str, str], message_count: int) -> _Collector:
        """A collector for a bag that has messages and the topics every session has."""
        if message_count == 0:
            raise BagError(f"{path}: the bag is empty (no messages)")
        missing = [t for t in (PLAN_TOPIC, JOINT_STATES_TOPIC, HEEL_STRIKE_TOPIC) if t not in topics]
        if missing:
            raise BagError(
                f"{path}: not a PI²-AAN session bag: it has no {', '.join(missing)} "
                f"(topics: {', '.join(sorted(topics)) or 'none'})"
            )
        return cls(path, topics)

    def drop(self, topic: str, n: int = 1) -> None:
        self.dropped[topic] = self.dropped.get(topic, 0) + n

    def add_joint_states(self, rec: Records) -> None:
        """All joint states at once: the rows with the first one's layout column-wise, the rest one by one."""
        topic = JOINT_STATES_TOPIC
        n = len(rec)
        if n == 0:
            return
        try:
            first = rec.payload(0)
            off = joint_position_offset(first) if decode_joint_position(first) is not None else None
        except (ValueError, struct.error):
            off = None
        same = rec.equal_bytes(12, first[12:off]) & (rec.size >= off + 8) if off is not None else np.zeros(n, bool)
        rows = np.flatnonzero(same)
        t = np.full(n, np.nan)
        pos = np.full(n, np.nan)
        if rows.size:
            sec = rec.column(4, "<i4", rows).astype(float)
            nsec = rec.column(8, "<u4", rows).astype(float)
            t[rows] = sec + nsec * 1e-9  # as the scalar path: sec + nsec * 1e-9
            pos[rows] = rec.column(off, "<f8", rows)
        for k in np.flatnonzero(~same):
            try:
                got = self._joint_state(rec.payload(int(k)))
            except (BagError, KeyError) as exc:
                raise BagError(f"{self.path}: {exc}") from None
            if got is not None:
                t[k], pos[k] = got
        keep = np.isfinite(pos)  # a NaN position or a malformed message is dropped
        if int(n - keep.sum()):
            self.drop(topic, int(n - keep.sum()))
        self.blocks.append((t[keep], pos[keep]))

    def _joint_state(self, data: bytes | memoryview) -> tuple[float, float] | None:
        """(stamp, position) of one joint state, or None if it is malformed, has no ankle or is NaN."""
        layout = self.layout
        if layout is not None and len(data) >= layout[1] + 8 and data[12 : layout[1]] == layout[0]:
            sec, nsec = self._stamp(data, 4)  # the same layout as the last one: fixed offsets
            (pos,) = self._pos(data, layout[1])
            return (sec + nsec * 1e-9, pos) if math.isfinite(pos) else None
        try:
            try:
                got = decode_joint_position(data)
                off = joint_position_offset(data) if got is not None else None
                self.layout = (bytes(data[12:off]), off) if off is not None else None
            except (ValueError, struct.error):
                msg = self.store.deserialize_cdr(data, self.msgtypes[JOINT_STATES_TOPIC])
                got = ((_stamp(msg.header), float(msg.position[list(msg.name).index("ankle")]))
                       if "ankle" in msg.name else None)
        except (BagError, KeyError):
            raise
        except MALFORMED:  # a malformed message: counted by the caller, never propagated
            return None
        if got is None or not math.isfinite(got[1]):
            return None
        return got

    def add(self, topic: str, stamp_ns: int, data: bytes | memoryview) -> None:
        """One message of any topic, in bag order."""
        t_bag = stamp_ns * 1e-9
        try:
            if topic == JOINT_STATES_TOPIC:
                got = self._joint_state(data)
                if got is None:
                    self.drop(topic)
                else:
                    self.ts.append(got[0])
                    self.th.append(got[1])
                return
            msg = self.store.deserialize_cdr(data, self.msgtypes[topic])
            if topic == HEEL_STRIKE_TOPIC:
                self.hs.append(_stamp(msg))
            elif topic == PLAN_TOPIC:
                self.plan_text = msg.data
            elif topic == TARGET_TOPIC:
                self.targets.append((t_bag, decode_target(MultiArray.of(msg))))  # ValueError: dropped
            elif topic == LANDSCAPE_TOPIC:
                w, g = decode_landscape(MultiArray.of(msg))
                self.landscapes.append((t_bag, w, g))
            elif topic == EPOCH_COST_TOPIC:
                if math.isfinite(msg.data):
                    self.costs.append((t_bag, float(msg.data)))
                else:
                    self.drop(topic)
            elif topic == STATE_TOPIC:
                self.states.append((t_bag, str(msg.data)))
            elif topic == MODE_TOPIC:
                if msg.data in ("intervention", "compliance"):
                    self.modes.append((t_bag, msg.data))
                else:
                    self.drop(topic)
        except (BagError, KeyError) as exc:
            raise BagError(f"{self.path}: {exc}") from None
        except MALFORMED:  # a malformed message: counted, never propagated
            self.drop(topic)

    def session(self) -> SessionData:
        path = self.path
        if self.plan_text is None:
            raise BagError(f"{path}: /session/plan has no readable message")
        try:
            plan = Plan.from_json(self.plan_text)
        except ValueError as exc:
            raise BagError(f"{path}: {exc}") from None
        if not self.targets:
            raise BagError(
                f"{path}: no /session/target_trajectory message: the RMS error to the target cannot be computed"
            )
        ts = np.concatenate([np.asarray(self.ts, dtype=float)] + [b[0] for b in self.blocks])
        th = np.concatenate([np.asarray(self.th, dtype=float)] + [b[1] for b in self.blocks])
        order = np.argsort(ts, kind="stable")
        return SessionData(
            path=path,
            plan=plan,
            targets=self.targets,
            t=ts[order],
            theta=th[order],
            heel_strikes=np.unique(np.asarray(self.hs, dtype=float)),
            landscapes=self.landscapes,
            costs=self.costs,
            modes=sorted(self.modes, key=lambda m: m[0]),
            dropped=self.dropped,
            states=sorted(self.states, key=lambda m: m[0]),
        )


