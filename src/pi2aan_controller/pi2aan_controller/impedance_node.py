"""Node `impedance_controller`: the per-sample torque law on the critical path.

Event-driven on `/gait/phase` (no timer on the path): each phase sample is joined by stamp with the
measured angle of `/orthosis/joint_states` and answered by one `/orthosis/torque_command` with the
same stamp, plus `/impedance/reference` and `/impedance/gain`. The maths, and the lock-step rule
of when a sample may be answered, are :class:`pi2aan_controller.impedance_loop.ImpedanceLoop`'s;
this file only moves messages and wall time.

Lock-step (`wait_for_policy:=true`): in an assisting bout, a sample of stride k is held until the
learner's policy for k (and the target) has arrived (:meth:`ImpedanceLoop.must_wait`). If the
learner stays silent for `policy_timeout_s` (wall time) the node goes on with the last landscape,
says so on /diagnostics, and stops waiting until the learner speaks again. In real time it never
waits: it applies the latest policy it has.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import SetBool

from gait_common.contract import (
    DIAGNOSTICS_TOPIC,
    GAIN_TOPIC,
    LANDSCAPE_TOPIC,
    POLICY_TOPIC,
    REFERENCE_TOPIC,
    SET_ENABLED_SERVICE,
    TORQUE_COMMAND_TOPIC,
)
from gait_common.lockstep import MatchReporter
from gait_common.messages import joint_state, node_topic, topic_qos
from gait_common.node_runtime import declare_config, diagnostic_status, publish_diagnostics, run_node
from gait_common.params import NodeParams
from gait_common.topic_layouts import MultiArray, decode_landscape, decode_policy

from .config import ImpedanceConfig, PolicyWaitConfig
from .impedance_loop import ImpedanceLoop
from .node_inputs import JoinedSampleInputs, named

#: what the node declares (checked by ./run_session.sh before any node starts)
PARAMETERS = NodeParams("impedance_controller", ((ImpedanceConfig, ""), (PolicyWaitConfig, "")))

USAGE = """usage: impedance_controller [--ros-args --params-file config/pi2aan.yaml -p wait_for_policy:=true ...]

The PI2-AAN impedance force field, one torque command per /gait/phase sample.
Parameters: the impedance_controller section of config/pi2aan.yaml, plus wait_for_policy
(lock-step) and policy_timeout_s."""


class ImpedanceControllerNode(JoinedSampleInputs, Node):
    def __init__(self) -> None:
        super().__init__("impedance_controller")
        self.cfg = declare_config(self, ImpedanceConfig)
        self.wait_cfg = declare_config(self, PolicyWaitConfig)
        self.loop = ImpedanceLoop(self.cfg, self.wait_cfg)
        self.enabled = True  # /impedance/set_enabled; the plan decides per bout on top of this
        self.counts = {"samples": 0, "commands": 0, "dropped": 0, "policy_timeouts": 0, "fallback_samples": 0}

        self.pub_cmd = self.create_publisher(JointState, node_topic(TORQUE_COMMAND_TOPIC),
                                             topic_qos(TORQUE_COMMAND_TOPIC))
        self.pub_ref = self.create_publisher(JointState, node_topic(REFERENCE_TOPIC), topic_qos(REFERENCE_TOPIC))
        self.pub_gain = self.create_publisher(Float64, node_topic(GAIN_TOPIC), topic_qos(GAIN_TOPIC))
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC))
        self.match_report = MatchReporter(self)  # lock-step start-up: says whom its writers matched
        self.init_inputs()
        self.create_subscription(Float64MultiArray, node_topic(POLICY_TOPIC), self.on_policy, topic_qos(POLICY_TOPIC))
        self.create_subscription(Float64MultiArray, node_topic(LANDSCAPE_TOPIC), self.on_landscape,
                                 topic_qos(LANDSCAPE_TOPIC))
        self.create_service(SetBool, node_topic(SET_ENABLED_SERVICE), self.on_set_enabled)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self.publish_diagnostics, clock=steady)
        if self.wait_cfg.wait_for_policy:
            self.create_timer(0.02, self.check_timeout, clock=steady)

    # ---- inputs (joint states, phase, target, plan: node_inputs) --------------------------
    def set_target(self, samples: np.ndarray) -> None:
        self.loop.set_target(samples)

    def on_policy(self, msg: Float64MultiArray) -> None:
        try:
            self.loop.set_policy(*decode_policy(MultiArray.of(msg)))
        except ValueError as exc:
            return self.drop(named(POLICY_TOPIC, exc))
        self.process()

    def on_landscape(self, msg: Float64MultiArray) -> None:
        try:
            w, _ = decode_landscape(MultiArray.of(msg), self.cfg.P)
            self.loop.set_landscape(w)
        except ValueError as exc:
            return self.drop(named(LANDSCAPE_TOPIC, exc))

    def on_set_enabled(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self.enabled = bool(request.data)
        response.success = True
        response.message = "impedance enabled" if self.enabled else "transparent: zero torque"
        self.get_logger().info(response.message)
        return response

    # ---- the per-sample path ------------------------------------------------------------------
    def assist_at(self, t_ns: int) -> bool:
        bout = self.bout_at(t_ns)
        return bool(bout is not None and bout.assist and self.enabled)

    def process(self) -> None:
        """Answer every sample that can be answered now, in stamp order."""
        while self.join.pending:
            key, (_, k, _, _) = self.join.pending[0]
            assist = self.assist_at(key)
            if self.loop.must_wait(k, assist, time.monotonic()):
                return  # lock-step: the policy of this sample's stride (or the target) is not here yet
            pair = self.join.pop_ready()
            if pair is None:
                return  # the measured angle of this sample has not arrived yet
            _, (phi, k, _, stamp), theta = pair
            self.answer(stamp, phi, k, theta, assist)

    def answer(self, stamp, phi: float, k: int, theta: float, assist: bool) -> None:
        try:
            out = self.loop.torque(phi, k, theta, assist)
        except ValueError as exc:
            return self.drop(f"sample: {exc}")
        if out.source == "fallback":
            self.counts["fallback_samples"] += 1
        # position: the θ_d the field presents (none while transparent), as a joint command carries its
        # set-point; a driver applies the effort only, the simulated wearer learns from the set-point
        ref = out.presented_reference
        self.pub_cmd.publish(joint_state(stamp, "ankle", position=() if ref is None else [ref], effort=[out.tau_nm]))
        self.pub_ref.publish(joint_state(stamp, "ankle", position=[out.theta_d_rad]))
        self.pub_gain.publish(Float64(data=out.g))
        self.counts["commands"] += 1

    def check_timeout(self) -> None:
        if self.loop.wait_timed_out(time.monotonic()):
            self.counts["policy_timeouts"] += 1
            self.get_logger().warning("no policy from the learner in time: keeping the last landscape")
            self.process()

    def publish_diagnostics(self) -> None:
        level = DiagnosticStatus.OK
        message = "ok"
        if self.loop.learner_silent:
            level, message = DiagnosticStatus.WARN, "learner silent: keeping the last landscape"
        elif self.problems:
            level, message = DiagnosticStatus.WARN, f"dropped input: {self.problems[-1]}"
        values = dict(self.counts, target=self.loop.target is not None, plan=self.plan is not None,
                      enabled=self.enabled, pending=len(self.join.pending))
        publish_diagnostics(self, self.pub_diag, [diagnostic_status(self, level, message, values)])


def main(args: list[str] | None = None) -> int:
    return run_node(ImpedanceControllerNode, args, executor="events", usage=USAGE)


if __name__ == "__main__":
    sys.exit(main())
