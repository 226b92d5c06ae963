"""Node ``orthosis_driver``: the ROS 2 face of the board link (a thin wrapper of DriverCore).

A dedicated receive thread blocks on the UDP socket, publishes every new sample
(`/orthosis/joint_states`, stamp = ROS time of receipt) and debounced foot-switch
events, and runs the watchdog/heartbeat. The torque-command callback sends its
frame at once (lowest latency). One lock serialises every call into the core.
"""

from __future__ import annotations

import sys
import threading

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from std_srvs.srv import SetBool, Trigger

from gait_common.config import ConfigError
from gait_common.messages import EVENT_QOS, SAMPLE_QOS, joint_values, node_topic, stamp_s
from gait_common.node_runtime import declare_config, diagnostic_status, publish_diagnostics, run_node
from gait_common.params import NodeParams

from .config import DriverConfig
from .driver_core import DriverCore

#: what the node declares (checked by ./run_session.sh before any node starts)
PARAMETERS = NodeParams("orthosis_driver", ((DriverConfig, ""),))

#: GIL hand-over interval of the driver process (Python's default is 5 ms)
GIL_SWITCH_INTERVAL_S = 0.0005

USAGE = """usage: orthosis_driver [--ros-args --params-file config/driver.yaml -p name:=value ...]

The SAFE orthosis driver: talks to the real-time board (or board_emulator) over UDP
on the configured loopback addresses and enforces the safety limits.
  publishes  /orthosis/joint_states, /orthosis/heel_strike, /orthosis/toe_off, /diagnostics
  subscribes /orthosis/torque_command
  services   /orthosis/stop, /orthosis/enable (std_srvs/Trigger), /orthosis/set_transparent (std_srvs/SetBool)
Parameters: section 'orthosis_driver' of config/driver.yaml (see PROTOCOL.md).
"""


class OrthosisDriver(Node):
    def __init__(self) -> None:
        super().__init__("orthosis_driver")
        self.cfg = declare_config(self, DriverConfig)
        if self.get_parameter("use_sim_time").value:
            raise ConfigError(
                "parameter 'use_sim_time' = True: expected false; the driver stamps samples with the wall "
                "clock of their receipt and times its watchdogs with it (there is no lock-step with hardware)"
            )
        self.core = DriverCore(self.cfg)
        self.lock = threading.Lock()
        self.pub_js = self.create_publisher(JointState, node_topic("/orthosis/joint_states"), SAMPLE_QOS)
        self.pub_hs = self.create_publisher(Header, node_topic("/orthosis/heel_strike"), EVENT_QOS)
        self.pub_to = self.create_publisher(Header, node_topic("/orthosis/toe_off"), EVENT_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.diag_lock = threading.Lock()
        self.create_subscription(JointState, node_topic("/orthosis/torque_command"), self.on_command, SAMPLE_QOS)
        self.create_service(Trigger, node_topic("/orthosis/stop"), self.on_stop)
        self.create_service(Trigger, node_topic("/orthosis/enable"), self.on_enable)
        self.create_service(SetBool, node_topic("/orthosis/set_transparent"), self.on_set_transparent)
        self.create_timer(1.0 / self.cfg.diagnostics_hz, self.publish_diag)
        self.malformed_commands = 0
        self._running = True
        self.rx = threading.Thread(target=self.receive_loop, name="orthosis_driver-rx", daemon=True)
        self.rx.start()
        self.get_logger().info(
            f"board {self.cfg.board_address}:{self.cfg.board_port}, "
            f"host {self.core.link.local[0]}:{self.core.link.local[1]}, "
            f"torque limit {self.cfg.torque_limit_nm} N·m"
        )

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # ---- board side ------------------------------------------------------------
    def receive_loop(self) -> None:
        """Socket -> core -> topics, in this thread (publishing here is the lowest latency)."""
        tick = 1.0 / self.cfg.heartbeat_hz
        while self._running:
            self.core.link.wait(tick / 2)
            with self.lock:
                samples, fault1 = self.core.poll(self.now)
                fault2 = self.core.tick(self.now())
            try:
                for s in samples:
                    if s.publish:
                        js = JointState()
                        js.header.stamp = Time(nanoseconds=int(round(s.t_rx * 1e9))).to_msg()
                        js.name = ["ankle"]
                        js.position = [s.frame.angle_rad]
                        js.velocity = [s.frame.velocity_rad_s]
                        js.effort = [s.frame.torque_nm]
                        self.pub_js.publish(js)
                    for e in s.events:
                        h = Header()
                        h.stamp = Time(nanoseconds=int(round(e.t * 1e9))).to_msg()
                        h.frame_id = "ankle"
                        (self.pub_hs if e.kind == "heel_strike" else self.pub_to).publish(h)
            except Exception:  # the context was shut down under us
                return
            if fault1 or fault2:
                self.publish_diag()

    # ---- controller side -------------------------------------------------------
    def on_command(self, msg) -> None:
        now = self.now()
        try:
            if list(msg.name) != ["ankle"]:
                raise ValueError(f"expected name ['ankle'], got {list(msg.name)}")
            (tau,) = joint_values(msg, "ankle", "effort")
        except ValueError as exc:
            with self.lock:
                self.malformed_commands += 1
                self.core.reject()
            if self.malformed_commands == 1 or self.malformed_commands % 1000 == 0:
                self.get_logger().warning(f"torque command rejected ({self.malformed_commands} so far): {exc}")
            return
        with self.lock:
            self.core.command(tau, stamp_s(msg.header.stamp), now)

    def on_stop(self, request, response):
        with self.lock:
            self.core.stop(self.now())
        response.success = True
        response.message = "torque off; fault latched until /orthosis/enable"
        self.publish_diag()
        return response

    def on_enable(self, request, response):
        with self.lock:
            ok, msg = self.core.enable(self.now())
        response.success = ok
        response.message = msg
        self.publish_diag()
        return response

    def on_set_transparent(self, request, response):
        with self.lock:
            self.core.set_transparent(request.data, self.now())
        response.success = True
        response.message = "transparent: exactly zero torque" if request.data else "assist: forwarding torque commands"
        self.publish_diag()
        return response

    # ---- diagnostics -----------------------------------------------------------
    def publish_diag(self) -> None:
        with self.lock:
            level, message, values = self.core.diagnostics()
        values["malformed_commands"] = self.malformed_commands
        with self.diag_lock:
            try:
                publish_diagnostics(self, self.pub_diag, [diagnostic_status(self, level, message, values)])
            except Exception:
                pass

    def destroy_node(self):
        self._running = False
        if self.rx.is_alive():
            self.rx.join(timeout=1.0)
        with self.lock:
            try:
                self.core.stop(self.now())  # leave the board stopped
            except Exception:
                pass
            self.core.close()
        return super().destroy_node()


def main(args: list[str] | None = None) -> int:
    # Two Python threads share the GIL (receive thread, executor); the default 5 ms switch
    # interval would let one hold up the other for two 400 Hz periods.
    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    # EventsExecutor (through gait_common's spin_once loop): bench/bench_driver.py measured
    # 16-17 % of a core against 27-29 % with the SingleThreadedExecutor, latencies alike.
    return run_node(OrthosisDriver, args, executor="events", usage=USAGE)


if __name__ == "__main__":
    sys.exit(main())
