"""The device contract: what any orthosis driver node owes the controller graph (no rclpy).

One place for the device-facing names, types, QoS, units and required safety behaviour. The
driver nodes (``safe_orthosis_driver``, ``osl_orthosis_driver``) create their topics from it,
the conformance kit (``device_check``, ``pi2aan-device-check``) checks a running driver against
it, and docs/porting.md explains it to a lab bringing its own device. Names, types and QoS keys
are the topic contract's (:mod:`gait_common.contract`, the profiles built in
:mod:`gait_common.messages`); this module adds what only a driver owes: direction, content, safety.

Sign convention and units (REP 103, DESIGN.md "Topics"): SI on every topic, the ankle angle in rad
with dorsiflexion positive, velocity rad/s, torque N·m positive in the dorsiflexion direction.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import contract

__all__ = [
    "ANKLE_JOINT",
    "DeviceTopic",
    "DEVICE_TOPICS",
    "DEVICE_SERVICES",
    "JOINT_STATES",
    "HEEL_STRIKE",
    "TOE_OFF",
    "TORQUE_COMMAND",
    "DIAGNOSTICS",
    "STOP",
    "ENABLE",
    "SET_TRANSPARENT",
    "SAFETY_PARAMETERS",
    "SampleLimits",
    "SAMPLE_LIMITS",
]

#: the one joint a driver reports and is commanded on
ANKLE_JOINT = "ankle"


@dataclass(frozen=True)
class DeviceTopic:
    """One topic of the device boundary, as a driver must offer it (its name, type and QoS are the
    topic contract's)."""

    name: str  #: contract name; a node creates it relative (gait_common.messages.node_topic)
    direction: str  #: "publish" or "subscribe", seen from the driver
    content: str  #: the fields, units and stamp rule

    @property
    def type(self) -> str:
        """ROS interface type (gait_common.contract)."""
        return contract.topic(self.name).type

    @property
    def qos(self) -> str:
        """Key of the QoS profile (gait_common.contract.QOS_KEYS): "sample", "event" or "default"."""
        return contract.topic(self.name).qos


JOINT_STATES = DeviceTopic(
    contract.JOINT_STATES_TOPIC, "publish",
    "one joint 'ankle': position rad (dorsiflexion +), velocity rad/s, effort = measured torque N·m; "
    "stamp = the time the sample was taken or received, on the wall clock; every sample (100 Hz default)",
)
HEEL_STRIKE = DeviceTopic(
    contract.HEEL_STRIKE_TOPIC, "publish",
    "stamp = the time of the heel strike (not of its detection), frame_id 'ankle'; one per stride",
)
TOE_OFF = DeviceTopic(
    contract.TOE_OFF_TOPIC, "publish",
    "stamp = the time of the toe-off, frame_id 'ankle'; optional (no consumer needs it)",
)
TORQUE_COMMAND = DeviceTopic(
    contract.TORQUE_COMMAND_TOPIC, "subscribe",
    "one joint 'ankle': effort = requested torque N·m; position = θ_d the field presents (empty while "
    "transparent; a driver may ignore it); stamp = the stamp of the joint_states sample it answers",
)
DIAGNOSTICS = DeviceTopic(
    contract.DIAGNOSTICS_TOPIC, "publish",
    "a status named with the node's fully qualified name, >= 1 Hz and at once on a fault; "
    "level ERROR while a fault is latched, its message naming the fault",
)

DEVICE_TOPICS: tuple[DeviceTopic, ...] = (JOINT_STATES, HEEL_STRIKE, TOE_OFF, TORQUE_COMMAND, DIAGNOSTICS)

STOP = contract.STOP_SERVICE  #: std_srvs/Trigger: torque off and a latched fault
ENABLE = contract.ENABLE_SERVICE  #: std_srvs/Trigger: clear latched faults whose cause is gone
SET_TRANSPARENT = contract.SET_TRANSPARENT_SERVICE  #: std_srvs/SetBool: exactly zero torque (true) or assist
DEVICE_SERVICES: dict[str, str] = {name: contract.SERVICES[name] for name in (STOP, ENABLE, SET_TRANSPARENT)}

#: the parameters every driver declares (read by the kit from the running node), with what they bound
SAFETY_PARAMETERS: dict[str, str] = {
    "torque_limit_nm": "|torque| the device is ever given, whatever the controller sends [N·m]",
    "torque_slew_nm_s": "largest rate of change of the given torque on the way up [N·m/s]",
    "command_deadline_s": "a command whose stamp is older than this is answered with zero torque [s]",
    "command_watchdog_s": "no valid command for this long: zero torque [s]",
    "angle_min_deg": "range of motion, plantarflexion end: outside it, torque off and a latched fault [deg]",
    "angle_max_deg": "range of motion, dorsiflexion end [deg]",
}


@dataclass(frozen=True)
class SampleLimits:
    """The figures a driver must meet on /orthosis/joint_states (the kit's defaults)."""

    rate_hz: float = 100.0  #: the phase estimator integrates with 1/rate (config/gait_phase.yaml)
    rate_tolerance: float = 0.10  #: measured mean rate within ±10 % of rate_hz
    jitter_p99_s: float = 0.010  #: p99 of |interval − 1/rate| (one period at 100 Hz)
    max_stamp_age_s: float = 0.020  #: p99 of receipt − stamp: the commands answering it must beat the deadline
    stride_min_s: float = 0.4  #: heel strikes of walking: interval bounds
    stride_max_s: float = 3.0
    latency_s: float = 0.060  #: command sent → half the step seen in effort
    torque_tolerance_nm: float = 0.25  #: |effort| this small counts as zero torque (sensor noise)
    #: measured torque (a load cell's) may overshoot the clamped set-point in a transient: 7.8 % measured on
    #: the SAFE board emulator under the kit's ±10×limit square wave; an unclamped driver shows the device's own limit
    torque_overshoot: float = 0.20
    slew_tolerance: float = 0.25  #: measured rate of change over the declared slew limit (fraction)
    watchdog_margin_s: float = 0.100  #: zero torque within command_watchdog_s + this after commands stop


SAMPLE_LIMITS = SampleLimits()
