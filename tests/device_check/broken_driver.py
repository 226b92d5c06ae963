"""A deliberately broken driver for the kit's tests: the contract's topics with one safety rule missing.

``--flaw no_clamp``: the measured torque is whatever was asked (it declares torque_limit_nm = 10 but
does not hold it); ``--flaw no_watchdog``: clamped, but the last command is held forever. Otherwise
it behaves: 100 Hz joint states, fresh stamps, a heel strike every 1.1 s, stop/enable services.
"""

from __future__ import annotations

import argparse
import math
import sys

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from gait_common import device_contract as dc
from gait_common.messages import EVENT_QOS, SAMPLE_QOS, node_topic


class Broken(Node):
    def __init__(self, flaw: str) -> None:
        super().__init__("broken_driver")
        self.flaw = flaw
        self.limit = self.declare_parameter("torque_limit_nm", 10.0).value
        self.declare_parameter("torque_slew_nm_s", 1e6)
        self.declare_parameter("command_watchdog_s", 0.05)
        self.tau = 0.0
        self.last_cmd = -math.inf
        self.stopped = False
        self.k = 0
        self.pub = self.create_publisher(JointState, node_topic(dc.JOINT_STATES.name), SAMPLE_QOS)
        self.hs = self.create_publisher(Header, node_topic(dc.HEEL_STRIKE.name), EVENT_QOS)
        self.diag = self.create_publisher(DiagnosticArray, dc.DIAGNOSTICS.name, 10)
        self.create_subscription(JointState, node_topic(dc.TORQUE_COMMAND.name), self.on_cmd, SAMPLE_QOS)
        self.create_service(Trigger, node_topic(dc.STOP), self.on_stop)
        self.create_service(Trigger, node_topic(dc.ENABLE), self.on_enable)
        self.create_timer(0.01, self.on_timer)

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_cmd(self, msg) -> None:
        if list(msg.name) != [dc.ANKLE_JOINT] or len(msg.effort) != 1 or not math.isfinite(msg.effort[0]):
            return
        tau = float(msg.effort[0])
        self.tau = tau if self.flaw == "no_clamp" else max(-self.limit, min(self.limit, tau))
        self.last_cmd = self.now()

    def on_timer(self) -> None:
        now = self.now()
        if self.flaw != "no_watchdog" and now - self.last_cmd > 0.05:
            self.tau = 0.0
        m = JointState()
        m.header.stamp = self.get_clock().now().to_msg()
        m.name, m.position, m.velocity = [dc.ANKLE_JOINT], [0.1 * math.sin(now)], [0.0]
        m.effort = [0.0 if self.stopped else self.tau]
        self.pub.publish(m)
        self.k += 1
        if self.k % 110 == 0:
            self.hs.publish(Header(stamp=m.header.stamp, frame_id=dc.ANKLE_JOINT))
        if self.k % 100 == 0 or self.stopped:
            self.publish_diag()

    def publish_diag(self) -> None:
        level = DiagnosticStatus.ERROR if self.stopped else DiagnosticStatus.OK
        self.diag.publish(DiagnosticArray(status=[DiagnosticStatus(
            level=level, name=self.get_fully_qualified_name(), message="stopped" if self.stopped else "ok")]))

    def on_stop(self, request, response):
        self.stopped = True
        response.success = True
        return response

    def on_enable(self, request, response):
        self.stopped = False
        response.success = True
        return response


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--flaw", choices=("no_clamp", "no_watchdog"), required=True)
    args, rest = ap.parse_known_args()
    rclpy.init(args=rest)
    node = Broken(args.flaw)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
