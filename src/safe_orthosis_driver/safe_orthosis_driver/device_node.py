"""The ROS face every driver node shares: the device contract's topics, services and diagnostics.

A driver is a core with the :class:`DeviceCore` calls (``DriverCore`` for the SAFE board's UDP
link, ``osl_orthosis_driver.osl_core.OslCore`` for an opensourceleg actuator). :class:`DeviceNode`
runs it the same way for both: a dedicated thread waits on the device, publishes every new sample
(`/orthosis/joint_states`, stamp = ROS time of the sample's receipt) and the gait events, and
runs the watchdog; the torque-command callback hands the command to the core at once (lowest
latency); one lock serialises every call into the core. Topic names, types and QoS come from
gait_common.device_contract, so every backend offers exactly the same boundary.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable
from typing import Any, Protocol

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from std_srvs.srv import SetBool, Trigger

from gait_common import device_contract as dc
from gait_common.config import ConfigError
from gait_common.messages import joint_values, node_topic, stamp_s, topic_qos
from gait_common.node_runtime import SHUTDOWN_ERRORS, diagnostic_status, publish_diagnostics

from .driver_core import Sample

__all__ = ["DeviceCore", "DeviceNode"]

class DeviceCore(Protocol):
    """What a driver core offers its node (every ``now``/``clock`` on the node's ROS clock)."""

    def wait(self, timeout: float) -> None: ...
    def poll(self, clock: Callable[[], float]) -> tuple[list[Sample], bool]: ...
    def tick(self, now: float) -> bool: ...
    def command(self, torque_nm: float, stamp: float, now: float) -> Any: ...
    def reject(self) -> None: ...
    def stop(self, now: float) -> None: ...
    def enable(self, now: float) -> tuple[bool, str]: ...
    def set_transparent(self, transparent: bool, now: float) -> None: ...
    def diagnostics(self) -> tuple[int, str, dict[str, object]]: ...
    def close(self) -> None: ...


class DeviceNode(Node):
    """The contract's topics and services over a :class:`DeviceCore`; subclasses build the core."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        if self.get_parameter("use_sim_time").value:
            raise ConfigError(
                "parameter 'use_sim_time' = True: expected false; the driver stamps samples with the wall "
                "clock of their receipt and times its watchdogs with it (there is no lock-step with hardware)"
            )

    def start_device(self, core: DeviceCore, wait_s: float, diagnostics_hz: float) -> None:
        """Create the contract's endpoints around ``core`` and start the device thread."""
        self.core = core
        self.wait_s = wait_s
        self.lock = threading.Lock()
        self.pub_js = self.create_publisher(JointState, node_topic(dc.JOINT_STATES.name),
                                            topic_qos(dc.JOINT_STATES.name))
        self.pub_hs = self.create_publisher(Header, node_topic(dc.HEEL_STRIKE.name), topic_qos(dc.HEEL_STRIKE.name))
        self.pub_to = self.create_publisher(Header, node_topic(dc.TOE_OFF.name), topic_qos(dc.TOE_OFF.name))
        self.pub_diag = self.create_publisher(DiagnosticArray, dc.DIAGNOSTICS.name, topic_qos(dc.DIAGNOSTICS.name))
        self.diag_lock = threading.Lock()
        self.create_subscription(JointState, node_topic(dc.TORQUE_COMMAND.name), self.on_command,
                                 topic_qos(dc.TORQUE_COMMAND.name))
        self.create_service(Trigger, node_topic(dc.STOP), self.on_stop)
        self.create_service(Trigger, node_topic(dc.ENABLE), self.on_enable)
        self.create_service(SetBool, node_topic(dc.SET_TRANSPARENT), self.on_set_transparent)
        self.create_timer(1.0 / diagnostics_hz, self.publish_diag)
        self.malformed_commands = 0
        self._running = True
        self.rx = threading.Thread(target=self.device_loop, name=f"{self.get_name()}-device", daemon=True)
        self.rx.start()

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # ---- device side -----------------------------------------------------------
    def device_loop(self) -> None:
        """Device -> core -> topics, in this thread (publishing here is the lowest latency)."""
        while self._running:
            self.core.wait(self.wait_s)
            with self.lock:
                samples, fault1 = self.core.poll(self.now)
                fault2 = self.core.tick(self.now())
            try:
                for s in samples:
                    self.publish_sample(s)
            except SHUTDOWN_ERRORS:  # the context was shut down under us
                return
            if fault1 or fault2:
                self.publish_diag()

    def publish_sample(self, s: Sample) -> None:
        if s.publish:
            js = JointState()
            js.header.stamp = Time(nanoseconds=int(round(s.t_rx * 1e9))).to_msg()
            js.name = [dc.ANKLE_JOINT]
            js.position = [s.frame.angle_rad]
            js.velocity = [s.frame.velocity_rad_s]
            js.effort = [s.frame.torque_nm]
            self.pub_js.publish(js)
        for e in s.events:
            h = Header()
            h.stamp = Time(nanoseconds=int(round(e.t * 1e9))).to_msg()
            h.frame_id = dc.ANKLE_JOINT
            (self.pub_hs if e.kind == "heel_strike" else self.pub_to).publish(h)

    # ---- controller side -------------------------------------------------------
    def on_command(self, msg) -> None:
        now = self.now()
        try:
            if list(msg.name) != [dc.ANKLE_JOINT]:
                raise ValueError(f"expected name ['{dc.ANKLE_JOINT}'], got {list(msg.name)}")
            (tau,) = joint_values(msg, dc.ANKLE_JOINT, "effort")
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
            except SHUTDOWN_ERRORS:  # a timer that fires while the node shuts down
                pass

    def destroy_node(self):
        self._running = False
        if hasattr(self, "rx") and self.rx.is_alive():
            self.rx.join(timeout=1.0)
        if hasattr(self, "core"):
            with self.lock:
                try:
                    self.core.stop(self.now())  # leave the device stopped
                except Exception as exc:  # any core's, any device's failure: never silent
                    print(f"{self.get_name()}: could not stop the device on shutdown: {type(exc).__name__}: {exc}",
                          file=sys.stderr, flush=True)
                self.core.close()
        return super().destroy_node()
