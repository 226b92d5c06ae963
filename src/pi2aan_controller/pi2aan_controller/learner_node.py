"""Node `pi2aan_learner`: per-stride PI²-AAN learning, off the critical path.

Joins `/gait/phase` with `/orthosis/joint_states` by stamp and feeds
:class:`pi2aan_controller.learning_loop.LearningLoop`; publishes the next stride's policy on
`/pi2aan/stride_policy` (data[0] = its stride index), the landscape after each update and reset,
J after each evaluation stride, and the mode on change (latched). `/pi2aan/reset` resets the
learner by hand. With `state_file` set, the learner's complete state is saved after every stride
and restored at start, so a restarted learner continues where it stopped.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64, Float64MultiArray, String
from std_srvs.srv import Trigger

from gait_common.config import Config, param
from gait_common.contract import (
    DIAGNOSTICS_TOPIC,
    EPOCH_COST_TOPIC,
    LANDSCAPE_TOPIC,
    MODE_TOPIC,
    POLICY_TOPIC,
    RESET_SERVICE,
)
from gait_common.lockstep import MatchReporter
from gait_common.messages import multiarray_msg, node_topic, topic_qos
from gait_common.node_runtime import declare_config, diagnostic_status, publish_diagnostics, run_node
from gait_common.params import NodeParams
from gait_common.topic_layouts import encode_landscape, encode_policy

from .config import PI2AANConfig
from .learning_loop import LearningLoop, LoopOutput
from .node_inputs import JoinedSampleInputs
from .registry import load_learner

USAGE = """usage: pi2aan_learner [--ros-args --params-file config/pi2aan.yaml -p seed:=1 ...]

PI2-AAN impedance-landscape learning, one policy per stride on /pi2aan/stride_policy.
Parameters: the pi2aan_learner section of config/pi2aan.yaml, plus state_file."""


@dataclass(frozen=True)
class LearnerNodeConfig(Config):
    state_file: str = param(
        "", doc="save the learner state here after each stride and resume from it at start ('' = off)"
    )


#: what the node declares (checked by ./run_session.sh before any node starts)
PARAMETERS = NodeParams("pi2aan_learner", ((PI2AANConfig, ""), (LearnerNodeConfig, "")))


class LearnerNode(JoinedSampleInputs, Node):
    def __init__(self) -> None:
        super().__init__("pi2aan_learner")
        self.cfg = declare_config(self, PI2AANConfig)
        self.node_cfg = declare_config(self, LearnerNodeConfig)
        self.loop = LearningLoop(self.cfg, self.cfg.seed)
        self.state_path = Path(self.node_cfg.state_file) if self.node_cfg.state_file else None
        if self.state_path is not None and self.state_path.exists():
            self.loop.learner = load_learner(self.state_path, self.cfg)
            self.loop.resume_pending = True
            self.get_logger().info(f"learner state restored from {self.state_path}")
        self.counts = {"samples": 0, "strides_used": 0, "strides_skipped": 0, "updates": 0, "dropped": 0}

        self.pub_policy = self.create_publisher(Float64MultiArray, node_topic(POLICY_TOPIC), topic_qos(POLICY_TOPIC))
        self.pub_landscape = self.create_publisher(Float64MultiArray, node_topic(LANDSCAPE_TOPIC),
                                                   topic_qos(LANDSCAPE_TOPIC))
        self.pub_cost = self.create_publisher(Float64, node_topic(EPOCH_COST_TOPIC), topic_qos(EPOCH_COST_TOPIC))
        self.pub_mode = self.create_publisher(String, node_topic(MODE_TOPIC), topic_qos(MODE_TOPIC))
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC))
        self.match_report = MatchReporter(self)  # lock-step start-up: says whom its writers matched
        self.init_inputs()
        self.create_service(Trigger, node_topic(RESET_SERVICE), self.on_reset)
        self.create_timer(1.0, self.publish_diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def set_target(self, samples: np.ndarray) -> None:
        self.loop.set_target(samples)

    def on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.emit(self.loop.reset_learner(self.loop.stride or 0))
        response.success = True
        response.message = "learner reset: flat landscape, intervention mode"
        return response

    def process(self) -> None:
        while self.join.pending:
            key = self.join.pending[0][0]
            bout = self.bout_at(key)
            assist = bool(bout is not None and bout.assist)
            if assist and self.loop.target is None:
                return  # hold the bout's samples until the target arrives (lock-step determinism)
            pair = self.join.pop_ready()
            if pair is None:
                return
            _, (phi, k, valid, _), theta = pair
            try:
                out = self.loop.on_sample(phi, k, valid, theta, bout.label if bout else None, assist)
            except ValueError as exc:
                self.drop(f"sample: {exc}")
                continue
            if out:
                self.emit(out)

    def emit(self, out: LoopOutput) -> None:
        if out.policy is not None:
            self.pub_policy.publish(multiarray_msg(encode_policy(*out.policy)))
        if out.landscape is not None:
            self.pub_landscape.publish(multiarray_msg(encode_landscape(*out.landscape)))
            self.counts["updates"] += 1
        if out.J is not None:
            self.pub_cost.publish(Float64(data=out.J))
        if out.mode is not None:
            self.pub_mode.publish(String(data=out.mode))
        for e in out.events:
            self.get_logger().info(e)
        self.counts["strides_used"] = self.loop.strides_used
        self.counts["strides_skipped"] = self.loop.strides_skipped
        if self.state_path is not None and out.policy is not None:
            self.loop.learner.save(self.state_path)

    def publish_diagnostics(self) -> None:
        level, message = DiagnosticStatus.OK, "ok"
        if self.problems:
            level, message = DiagnosticStatus.WARN, f"dropped input: {self.problems[-1]}"
        last = self.loop.last
        values = dict(self.counts, mode=last.mode if last else "none", target=self.loop.target is not None,
                      plan=self.plan is not None, bout=self.loop.bout or "")
        publish_diagnostics(self, self.pub_diag, [diagnostic_status(self, level, message, values)])


def main(args: list[str] | None = None) -> int:
    return run_node(LearnerNode, args, executor="events", usage=USAGE)


if __name__ == "__main__":
    sys.exit(main())
