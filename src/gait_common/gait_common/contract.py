"""The topic contract: every topic's and service's name, type and QoS, in one place (no rclpy).

Nodes create their endpoints from these names (relative, :func:`gait_common.messages.node_topic`)
with the QoS profile :func:`gait_common.messages.topic_qos` builds from the key given here; the
recorder records :data:`TOPICS` that are ``recorded``; the study's bag writer, the analysis and the
tests read the same names. docs/DESIGN.md's "Topics" table describes each topic's content; a test
(tests/workspace/test_design_contract.py) checks the table's names, types and routes against this module,
so the two cannot drift. The device-facing part (units, stamp rules, safety behaviour a driver
owes) is :mod:`gait_common.device_contract`, built on these names.

QoS keys (DESIGN.md, "QoS"; the profiles are built in :mod:`gait_common.messages`):
``sample`` per-sample topics, ``event`` events, ``latched`` session topics a late node must
still get, ``default`` the ROS default (``/diagnostics``), ``clock`` the simulator's ``/clock``.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "CLOCK_TOPIC", "DIAGNOSTICS_TOPIC", "EPOCH_COST_TOPIC", "GAIN_TOPIC", "HEEL_STRIKE_TOPIC",
    "INTENDED_ANGLE_TOPIC", "JOINT_STATES_TOPIC", "LANDSCAPE_TOPIC", "MATCH_TOPIC", "MODE_TOPIC", "PHASE_TOPIC",
    "PLAN_TOPIC", "POLICY_TOPIC", "PROGRESS_TOPIC", "QOS_KEYS", "REFERENCE_TOPIC", "STATE_TOPIC",
    "STRIDE_TOPIC", "TARGET_TOPIC", "TOE_OFF_TOPIC", "TORQUE_COMMAND_TOPIC", "TRUE_PHASE_TOPIC",
    "ENABLE_SERVICE", "RESET_SERVICE", "SET_ENABLED_SERVICE", "SET_TRANSPARENT_SERVICE", "STOP_SERVICE",
    "SERVICES", "Topic", "TOPICS", "topic",
]

JOINT_STATES_TOPIC = "/orthosis/joint_states"
HEEL_STRIKE_TOPIC = "/orthosis/heel_strike"
TOE_OFF_TOPIC = "/orthosis/toe_off"
TORQUE_COMMAND_TOPIC = "/orthosis/torque_command"
PHASE_TOPIC = "/gait/phase"
STRIDE_TOPIC = "/gait/stride"
REFERENCE_TOPIC = "/impedance/reference"
GAIN_TOPIC = "/impedance/gain"
POLICY_TOPIC = "/pi2aan/stride_policy"
LANDSCAPE_TOPIC = "/pi2aan/landscape"
EPOCH_COST_TOPIC = "/pi2aan/epoch_cost"
MODE_TOPIC = "/pi2aan/mode"
TARGET_TOPIC = "/session/target_trajectory"
STATE_TOPIC = "/session/state"
PLAN_TOPIC = "/session/plan"
TRUE_PHASE_TOPIC = "/sim/true_phase"
INTENDED_ANGLE_TOPIC = "/sim/intended_angle"
DIAGNOSTICS_TOPIC = "/diagnostics"
PROGRESS_TOPIC = "/lockstep/progress"
MATCH_TOPIC = "/lockstep/matched"
CLOCK_TOPIC = "/clock"

QOS_KEYS = ("sample", "event", "latched", "default", "clock")


@dataclass(frozen=True)
class Topic:
    """One topic of the graph: what every publisher and subscriber of it must agree on."""

    name: str  #: the absolute contract name; nodes create it relative (messages.node_topic)
    type: str  #: ROS interface type, ``pkg/msg/Type``
    qos: str  #: one of QOS_KEYS
    route: str  #: publishers → readers, as DESIGN.md's table says
    recorded: bool = True  #: the session recorder records it by default


#: Every topic of the graph (the session ones first: the recorder subscribes in this order).
TOPICS: tuple[Topic, ...] = (
    Topic(PLAN_TOPIC, "std_msgs/msg/String", "latched", "training_session → all"),
    Topic(STATE_TOPIC, "std_msgs/msg/String", "latched", "training_session → all"),
    Topic(TARGET_TOPIC, "std_msgs/msg/Float64MultiArray", "latched", "training_session → impedance, learner"),
    Topic(MODE_TOPIC, "std_msgs/msg/String", "latched", "learner → record"),
    Topic(JOINT_STATES_TOPIC, "sensor_msgs/msg/JointState", "sample", "driver or sim → all"),
    Topic(HEEL_STRIKE_TOPIC, "std_msgs/msg/Header", "event", "driver or sim → gait_phase"),
    Topic(TOE_OFF_TOPIC, "std_msgs/msg/Header", "event", "driver or sim → gait_phase"),
    Topic(PHASE_TOPIC, "sensor_msgs/msg/JointState", "sample", "gait_phase → impedance, learner"),
    Topic(STRIDE_TOPIC, "diagnostic_msgs/msg/DiagnosticArray", "event", "gait_phase → impedance, learner, record"),
    Topic(TORQUE_COMMAND_TOPIC, "sensor_msgs/msg/JointState", "sample", "impedance → driver or sim"),
    Topic(REFERENCE_TOPIC, "sensor_msgs/msg/JointState", "sample", "impedance → record"),
    Topic(GAIN_TOPIC, "std_msgs/msg/Float64", "sample", "impedance → record"),
    Topic(POLICY_TOPIC, "std_msgs/msg/Float64MultiArray", "sample", "learner → impedance"),
    Topic(LANDSCAPE_TOPIC, "std_msgs/msg/Float64MultiArray", "sample", "learner → record"),
    Topic(EPOCH_COST_TOPIC, "std_msgs/msg/Float64", "sample", "learner → record"),
    Topic(DIAGNOSTICS_TOPIC, "diagnostic_msgs/msg/DiagnosticArray", "default", "every node"),
    Topic(CLOCK_TOPIC, "rosgraph_msgs/msg/Clock", "clock", "sim (lock-step) → all"),
    Topic(TRUE_PHASE_TOPIC, "sensor_msgs/msg/JointState", "sample", "sim → record, tests"),
    Topic(INTENDED_ANGLE_TOPIC, "sensor_msgs/msg/JointState", "sample", "sim → record, tests"),
    Topic(PROGRESS_TOPIC, "std_msgs/msg/Header", "event", "recorder → sim", recorded=False),
    Topic(MATCH_TOPIC, "std_msgs/msg/String", "event", "sim, gait_phase, impedance, learner → recorder",
          recorded=False),
)

_BY_NAME = {t.name: t for t in TOPICS}


def topic(name: str) -> Topic:
    """The contract's entry for an absolute topic name; KeyError naming it if there is none."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"{name!r} is not a topic of the contract (gait_common.contract.TOPICS)") from None


STOP_SERVICE = "/orthosis/stop"
ENABLE_SERVICE = "/orthosis/enable"
SET_TRANSPARENT_SERVICE = "/orthosis/set_transparent"
SET_ENABLED_SERVICE = "/impedance/set_enabled"
RESET_SERVICE = "/pi2aan/reset"

#: every service of the graph → its type
SERVICES: dict[str, str] = {
    SET_ENABLED_SERVICE: "std_srvs/srv/SetBool",
    RESET_SERVICE: "std_srvs/srv/Trigger",
    STOP_SERVICE: "std_srvs/srv/Trigger",
    ENABLE_SERVICE: "std_srvs/srv/Trigger",
    SET_TRANSPARENT_SERVICE: "std_srvs/srv/SetBool",
}
