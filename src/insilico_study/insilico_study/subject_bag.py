"""A subject's closed loop written as the session bag the recorder would have recorded.

:class:`SubjectBag` is the per-sample hook of :class:`insilico_study.closed_loop.ClosedLoop` that
:func:`insilico_study.study.record_subject` installs: it writes the topics the analysis reads
(plan, state, target, joint states, heel strikes, landscapes, J, modes), named and typed by
:mod:`gait_common.contract`, one MCAP file per walking bout, through
:class:`session_bag.writer.BagWriter`, and it totals torque and gain over the assisting bouts.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from gait_common import contract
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
from orthosis_sim.stepper import event_stamp_ns, sample_stamp_ns

from .closed_loop import ClosedLoop

__all__ = ["AssistTotals", "JS_BLOCK", "LATCHED_TOPICS", "PROGRESS_EVERY_S", "SubjectBag"]

JS_BLOCK = 2000  # joint states per block write: 20 s at 100 Hz

PROGRESS_EVERY_S = 30.0  # simulated seconds between a task's progress reports

#: the session topics a study bag holds, latched as the recorder records them
LATCHED_TOPICS = (PLAN_TOPIC, STATE_TOPIC, TARGET_TOPIC, MODE_TOPIC)


@dataclass
class AssistTotals:
    """Samples, Σ|τ| and Σg² of the assisting (T) bouts: the subject's mean torque and gain."""

    n: int = 0
    abs_tau_nm: float = 0.0
    g2: float = 0.0

    def add(self, tau_nm: float, g: float) -> None:
        self.n += 1
        self.abs_tau_nm += abs(tau_nm)
        self.g2 += g * g


class SubjectBag:
    """Writes a :class:`ClosedLoop`'s samples as the session recorder records the graph's topics
    (the ones the analysis reads), one MCAP file per walking bout; :meth:`on_sample` is the loop's
    per-sample hook.

    The 100 Hz joint states are most of the bag: they are buffered and written as blocks of up to
    JS_BLOCK samples (cdr.joint_state_payloads + BagWriter.write_block). The other messages are
    written as they happen, so within an MCAP file the topics interleave out of stamp order;
    readers order by log time (rosbags sorts each chunk and merges the chunks). Before a walking
    bout opens the next file the buffer is written, so that every file holds exactly the messages
    of its time range, as with one write per sample."""

    def __init__(self, w: Any, loop: ClosedLoop, report: Callable[[float], None] | None = None) -> None:
        from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
        from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Float64 as Float64
        from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Header as Header
        from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__String as String

        self.Time, self.Float64, self.Header, self.String = Time, Float64, Header, String
        self.w, self.loop, self.report = w, loop, report
        self.rate = loop.cfg.sim.sample_rate_hz
        self.report_every = int(PROGRESS_EVERY_S * 1e9)
        self.next_report = self.report_every
        self.js: tuple[list[int], list[float], list[float], list[float]] = ([], [], [], [])
        self.written_events = 0
        self.walked = False  # a walking bout has begun (the next one opens a new file)
        self.last_bout: Any = False  # no bout seen yet (None is the rest)
        self.target_written = False
        self.assist = AssistTotals()
        for name in LATCHED_TOPICS:
            w.add_topic(name, contract.topic(name).type, latched=True)
        w.write_msg(PLAN_TOPIC, String(data=loop.plan.to_json()), 0)

    def stamp(self, ns: int) -> Any:
        return self.Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def flush(self) -> None:
        """Write the buffered joint states as one block."""
        from session_bag.cdr import joint_state_payloads

        js = self.js
        if js[0]:
            stamps = np.array(js[0], dtype=np.int64)
            self.w.write_block(JOINT_STATES_TOPIC, contract.topic(JOINT_STATES_TOPIC).type, stamps,
                               joint_state_payloads(stamps, np.array(js[1]), np.array(js[2]), np.array(js[3])))
            for x in js:
                x.clear()

    def on_sample(self, k: int, s: Any, ps: Any, cmd: Any, bout: Any) -> None:
        ns = sample_stamp_ns(k, self.rate)  # = loop.stamp_ns(k)
        if self.report is not None and ns >= self.next_report:
            self.next_report += self.report_every
            self.report(ns * 1e-9)
        if bout is not self.last_bout:
            self.enter(bout, ns)
        if not self.target_written and self.loop.target_done:
            self.target_written = True
            self.write_target(ns)
        for h in s.heel_strikes:
            hns = event_stamp_ns(h)
            self.w.write_msg(HEEL_STRIKE_TOPIC, self.Header(stamp=self.stamp(hns), frame_id="ankle"), hns)
        js = self.js
        js[0].append(ns)
        js[1].append(s.angle_rad)
        js[2].append(s.velocity_rad_s)
        js[3].append(s.torque_nm)
        if len(js[0]) >= JS_BLOCK:
            self.flush()
        if len(self.loop.events) > self.written_events:
            self.write_events(ns)
        if bout is not None and bout.assist:
            self.assist.add(cmd.tau_nm, cmd.g)

    def enter(self, bout: Any, ns: int) -> None:
        """A new bout (or the rest): a new file at each walking bout after the first, as the
        recorder writes one (split_by_bout), and its /session/state."""
        if bout is not None and bout.walking and self.walked:
            self.flush()
            self.w.roll()
        self.walked = self.walked or (bout is not None and bout.walking)
        self.last_bout = bout
        self.w.write_msg(STATE_TOPIC, self.String(data=bout.label if bout is not None else "rest"), ns)

    def write_target(self, ns: int) -> None:
        from gait_common.topic_layouts import encode_target
        from session_bag.layout import multiarray_record

        target = encode_target(np.radians(self.loop.impedance.target.samples_deg))
        self.w.write_msg(TARGET_TOPIC, multiarray_record(target), ns)

    def write_events(self, ns: int) -> None:
        """The learner's events since the last sample: landscapes, epoch costs, modes."""
        from gait_common.topic_layouts import encode_landscape
        from session_bag.layout import multiarray_record

        events = self.loop.events
        for e in events[self.written_events:]:
            if e.kind == "landscape":
                self.w.write_msg(LANDSCAPE_TOPIC, multiarray_record(encode_landscape(*e.value)), ns)
            elif e.kind == "J":
                self.w.write_msg(EPOCH_COST_TOPIC, self.Float64(data=float(e.value)), ns)
            elif e.kind == "mode":
                self.w.write_msg(MODE_TOPIC, self.String(data=str(e.value)), ns)
        self.written_events = len(events)
