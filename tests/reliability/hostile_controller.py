"""A controller process for the fault table: answers every /orthosis/joint_states with a torque
command, ``steady`` (a fixed torque) or ``wild`` (NaN, inf, 1e9, wrong names, random), then a
burst of ``--burst N`` commands at once. SIGKILLed by the test to try the driver's watchdog.

    python hostile_controller.py steady 8.0 | wild 0 [--burst 10000]
"""

from __future__ import annotations

import random
import sys

import rclpy
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState

from gait_common.contract import JOINT_STATES_TOPIC, TORQUE_COMMAND_TOPIC
from gait_common.messages import SAMPLE_QOS

WILD = [float("nan"), float("inf"), -float("inf"), 1e9, -1e9, 1e308, 50.0, -50.0, 11.0, -10.000001]


def main() -> None:
    mode, tau = sys.argv[1], float(sys.argv[2])
    burst = int(sys.argv[sys.argv.index("--burst") + 1]) if "--burst" in sys.argv else 0
    rng = random.Random(19)
    rclpy.init()
    node = rclpy.create_node("hostile_controller")
    pub = node.create_publisher(JointState, TORQUE_COMMAND_TOPIC, SAMPLE_QOS)
    sent = [0]

    def command(stamp, value: float, name: str = "ankle") -> None:
        cmd = JointState()
        cmd.header.stamp = stamp
        cmd.name = [name]
        cmd.effort = [value]
        pub.publish(cmd)
        sent[0] += 1

    def on_js(msg: JointState) -> None:
        if mode == "steady":
            command(msg.header.stamp, tau)
            return
        r = rng.random()
        if r < 0.1:
            command(msg.header.stamp, 1.0, name="knee")
        else:
            command(msg.header.stamp, rng.choice(WILD) if r < 0.7 else rng.uniform(-1e4, 1e4))
        if burst and sent[0] == 200:
            for _ in range(burst):
                command(msg.header.stamp, rng.choice(WILD))
            print(f"hostile_controller: burst of {burst} sent", flush=True)

    node.create_subscription(JointState, JOINT_STATES_TOPIC, on_js, SAMPLE_QOS)
    print(f"hostile_controller: {mode} {tau}", flush=True)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        while rclpy.ok():
            ex.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
