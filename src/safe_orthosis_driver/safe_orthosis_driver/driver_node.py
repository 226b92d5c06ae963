"""Node ``orthosis_driver``: the ROS 2 face of the board link (a thin wrapper of DriverCore).

The topics, services, receive thread and diagnostics are the device contract's, shared with every
driver (:class:`.device_node.DeviceNode`): the receive thread blocks on the UDP socket, publishes
every new sample (stamp = ROS time of receipt) and debounced foot-switch events, and runs the
watchdog/heartbeat; a torque command's frame is sent at once (lowest latency).
"""

from __future__ import annotations

import sys

from gait_common.node_runtime import declare_config, run_node
from gait_common.params import NodeParams

from .config import DriverConfig
from .device_node import DeviceNode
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


class OrthosisDriver(DeviceNode):
    def __init__(self) -> None:
        super().__init__("orthosis_driver")
        self.cfg = declare_config(self, DriverConfig)
        # the receive thread waits half a heartbeat on the socket between watchdog checks
        self.start_device(DriverCore(self.cfg), 0.5 / self.cfg.heartbeat_hz, self.cfg.diagnostics_hz)
        self.get_logger().info(
            f"board {self.cfg.board_address}:{self.cfg.board_port}, "
            f"host {self.core.link.local[0]}:{self.core.link.local[1]}, "
            f"torque limit {self.cfg.torque_limit_nm} N·m"
        )


def main(args: list[str] | None = None) -> int:
    # Two Python threads share the GIL (receive thread, executor); the default 5 ms switch
    # interval would let one hold up the other for two 400 Hz periods.
    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    # EventsExecutor (through gait_common's spin_once loop): bench/bench_driver.py measured
    # 16-17 % of a core against 27-29 % with the SingleThreadedExecutor, latencies alike.
    return run_node(OrthosisDriver, args, executor="events", usage=USAGE)


if __name__ == "__main__":
    sys.exit(main())
