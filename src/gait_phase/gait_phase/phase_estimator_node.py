"""ROS 2 node ``phase_estimator``: /orthosis/joint_states + /orthosis/heel_strike -> /gait/phase, /gait/stride.

A thin wrapper around :class:`gait_phase.estimator.PhaseEstimator` (DESIGN.md): one
``/gait/phase`` JointState per valid joint-state sample, stamped with that sample's
stamp, one joint ``gait_phase``: position ``[phi]``, velocity ``[omega]``, effort ``[]``; and at
the first sample of each stride k >= 1, before its phase, one ``/gait/stride`` event
(diagnostic_msgs/DiagnosticArray stamped with that sample: ``stride_index`` k,
``last_stride_valid`` true/false). Malformed inputs
(no ``ankle`` entry, NaN, a stamp not after the previous one; a heel strike with a zero
stamp) are dropped and counted on ``/diagnostics``, never passed on. Acts only on
message stamps, so it runs unchanged under ``use_sim_time``.

Usage: phase_estimator [--help] [--ros-args --params-file config/gait_phase.yaml -p name:=value ...]
"""

from __future__ import annotations

import math
import statistics
import sys
import time
from collections import deque

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from gait_common.contract import DIAGNOSTICS_TOPIC, HEEL_STRIKE_TOPIC, JOINT_STATES_TOPIC, PHASE_TOPIC, STRIDE_TOPIC
from gait_common.lockstep import MatchReporter
from gait_common.messages import joints_msg, node_topic, stride_msg, topic_qos
from gait_common.node_runtime import declare_config, diagnostic_status, publish_diagnostics, run_node
from gait_common.params import NodeParams
from gait_common.topic_layouts import encode_phase, encode_stride

from .config import PhaseEstimatorConfig
from .estimator import PhaseEstimator, stamp_to_seconds

NODE_NAME = PhaseEstimatorConfig.node_name
#: what the node declares (checked by ./run_session.sh before any node starts)
PARAMETERS = NodeParams(NODE_NAME, ((PhaseEstimatorConfig, ""),))
ANKLE = "ankle"
FAULT_PUBLISH_MIN_INTERVAL_S = 0.1  # on-fault diagnostics at most 10 Hz (wall clock), the timer does the rest
RATE_MISMATCH_TOLERANCE = 0.1  # the oscillators integrate with 1/sample_rate_hz: warn if the stamps disagree


def usage() -> str:
    lines = [__doc__.strip(), "", "Parameters (PhaseEstimatorConfig):"]
    for name, meta in PhaseEstimatorConfig.describe().items():
        unit = f" [{meta['unit']}]" if meta["unit"] else ""
        lines.append(f"  {name} = {meta['default']!r}{unit}, {meta['range_text']}: {meta['doc']}")
    return "\n".join(lines)


class PhaseEstimatorNode(Node):
    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self.cfg = declare_config(self, PhaseEstimatorConfig)
        self.est = PhaseEstimator(self.cfg)
        # Per-sample topics: reliable so that no sample (and no heel strike) is lost, keep-last 100
        # (1 s at 100 Hz, 0.25 s at 400 Hz) so that a consumer busy for a moment catches up
        # instead of dropping; a longer backlog would only make the output stale.
        # (the contract's SAMPLE_QOS / EVENT_QOS: RELIABLE, KEEP_LAST 100, VOLATILE)
        self.pub = self.create_publisher(JointState, node_topic(PHASE_TOPIC), topic_qos(PHASE_TOPIC))
        self.stride_pub = self.create_publisher(DiagnosticArray, node_topic(STRIDE_TOPIC), topic_qos(STRIDE_TOPIC))
        self.diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC))
        self.match_report = MatchReporter(self)  # lock-step start-up: says whom its writers matched
        self.create_subscription(JointState, node_topic(JOINT_STATES_TOPIC), self.on_joint_state,
                                 topic_qos(JOINT_STATES_TOPIC))
        self.create_subscription(Header, node_topic(HEEL_STRIKE_TOPIC), self.on_heel_strike,
                                 topic_qos(HEEL_STRIKE_TOPIC))
        self.counts = {
            "samples": 0,
            "published": 0,
            "dropped_no_ankle": 0,
            "dropped_nan": 0,
            "dropped_stamp_backwards": 0,
            "dropped_heel_strike_malformed": 0,
        }
        self._last_t: float | None = None
        self._last_fault = ""
        self._last_fault_pub = -math.inf
        self._fault_pending = False
        self._dt_recent: deque[float] = deque(maxlen=101)
        # DiagnosticStatus.OK/WARN are bytes constants; diagnostic_status() takes the integer level.
        self._ok, self._warn = DiagnosticStatus.OK[0], DiagnosticStatus.WARN[0]
        self.create_timer(1.0, self.publish_status)
        self.get_logger().info(
            f"phase_estimator: {self.cfg.harmonics} oscillators at {self.cfg.sample_rate_hz} Hz"
        )

    # ---- inputs ------------------------------------------------------------------
    def on_joint_state(self, msg) -> None:
        self.counts["samples"] += 1
        try:
            i = list(msg.name).index(ANKLE)
        except ValueError:
            return self.fault("dropped_no_ankle", f"joint state without an '{ANKLE}' entry")
        if i >= len(msg.position):
            return self.fault("dropped_no_ankle", f"joint state without a position for '{ANKLE}'")
        theta = float(msg.position[i])
        if not math.isfinite(theta):
            return self.fault("dropped_nan", f"joint state with a non-finite '{ANKLE}' position")
        t = stamp_to_seconds(msg.header.stamp.sec, msg.header.stamp.nanosec)
        if self._last_t is not None and t <= self._last_t:
            return self.fault(
                "dropped_stamp_backwards", f"joint state stamp {t:.9f} s is not after the previous {self._last_t:.9f} s"
            )
        if self._last_t is not None:
            # the median of the last 100 gaps is robust to a dropped sample
            self._dt_recent.append(t - self._last_t)
        self._last_t = t
        s = self.est.update(t, theta)
        if s.new_stride:  # before the sample's phase: consumers apply it at this stamp (StrideTrack)
            self.stride_pub.publish(stride_msg(msg.header.stamp, encode_stride(s.stride_index, s.last_stride_valid),
                                               self.get_fully_qualified_name()))
        phase = encode_phase(s.phi, s.omega)
        self.pub.publish(joints_msg(msg.header.stamp, phase, msg.header.frame_id))
        self.counts["published"] += 1
        if self._fault_pending:
            self._publish_fault_status()

    def on_heel_strike(self, msg) -> None:
        sec, nsec = msg.stamp.sec, msg.stamp.nanosec
        if (sec == 0 and nsec == 0) or sec < 0 or not 0 <= nsec < 1_000_000_000:
            return self.fault("dropped_heel_strike_malformed", f"heel strike with an invalid stamp {sec}.{nsec:09d}")
        self.est.heel_strike(stamp_to_seconds(sec, nsec))

    # ---- diagnostics ---------------------------------------------------------------
    def fault(self, counter: str, text: str) -> None:
        self.counts[counter] += 1
        self._last_fault = text
        self._fault_pending = True
        self._publish_fault_status()

    def _publish_fault_status(self) -> None:
        """On-fault diagnostics, at most every FAULT_PUBLISH_MIN_INTERVAL_S; a held one goes out later."""
        now = time.monotonic()
        if now - self._last_fault_pub >= FAULT_PUBLISH_MIN_INTERVAL_S:
            self._last_fault_pub = now
            self._fault_pending = False
            self.publish_status()

    def publish_status(self) -> None:
        est = self.est
        c = est.counters
        s = est.last_sample
        values = {
            "converged": est.converged,
            "frequency_hz": est.osc.omega / (2.0 * math.pi),
            "omega_rad_s": est.osc.omega,
            "last_heel_strike_phase_error_rad": est.last_heel_strike_error,
            "stride_index": s.stride_index if s else 0,
            "last_stride_valid": s.last_stride_valid if s else False,
            **self.counts,
            "heel_strikes": c.heel_strikes,
            "heel_strikes_accepted": c.accepted,
            "heel_strikes_refractory": c.refractory,
            "heel_strikes_outlier": c.outlier,
            "heel_strikes_stale": c.stale,
            "oscillator_lock_resets": c.lock_resets,
            "last_fault": self._last_fault,
        }
        dropped = sum(v for k, v in self.counts.items() if k.startswith("dropped"))
        if not est.converged:
            level, message = self._warn, "not converged"
        else:
            level, message = self._ok, "converged"
        if dropped:
            message += f"; {dropped} malformed input(s) dropped"
        if len(self._dt_recent) >= 10:
            measured = statistics.median(self._dt_recent)
            values["sample_period_measured_s"] = measured
            if abs(measured * self.cfg.sample_rate_hz - 1.0) > RATE_MISMATCH_TOLERANCE:
                level = self._warn
                message += (f"; samples arrive every {measured * 1e3:.2f} ms but sample_rate_hz = "
                            f"{self.cfg.sample_rate_hz} (the oscillators integrate with 1/sample_rate_hz)")
        publish_diagnostics(self, self.diag_pub, [diagnostic_status(self, level, message, values)])


def main(args: list[str] | None = None) -> int:
    return run_node(PhaseEstimatorNode, args, executor="events", usage=usage())


if __name__ == "__main__":
    sys.exit(main())
