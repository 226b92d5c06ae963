"""Node ``osl_driver``: an opensourceleg actuator as the orthosis (a thin wrapper of OslCore).

The topics, services, device thread and diagnostics are the device contract's, the same as the SAFE
board's driver (``safe_orthosis_driver.device_node.DeviceNode``): here the thread runs the actuator
loop at ``sample_rate_hz``. The actuator and the load cell come from the factories the parameters
name (``module:callable``, called with the configuration), so a lab's Dephy, T-Motor or moteus
actuator is a parameter file away; the default is the simulated actuator over orthosis_sim, which
with ``follow_plan`` walks and stands as /session/plan says (as the board emulator's person does).
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from typing import Any

from gait_common.config import ConfigError
from gait_common.contract import PLAN_TOPIC
from gait_common.node_runtime import declare_config, run_node
from gait_common.params import NodeParams, read_params_file, ros_arguments
from safe_orthosis_driver.device_node import DeviceNode

from .config import OslDriverConfig
from .osl_core import OslCore, log_beside_ros

PARAMETERS = NodeParams("osl_driver", ((OslDriverConfig, ""),), file_keys=("sim_params_file",))

USAGE = """usage: osl_driver [--ros-args --params-file config/osl_driver.yaml -p name:=value ...]

The orthosis driver over opensourceleg's actuator API (an ActuatorBase from actuator_factory, a
LoadcellBase from loadcell_factory; default: the simulated actuator over orthosis_sim). The safety
rules are the SAFE driver's (torque and slew limits, deadline, watchdog, range of motion, latched faults).
  publishes  /orthosis/joint_states, /orthosis/heel_strike, /orthosis/toe_off, /diagnostics
  subscribes /orthosis/torque_command
  services   /orthosis/stop, /orthosis/enable (std_srvs/Trigger), /orthosis/set_transparent (std_srvs/SetBool)
Parameters: section 'osl_driver' of config/osl_driver.yaml (docs/porting.md).
"""


def load_factory(name: str, spec: str) -> Any:
    """'module:callable' → the callable; ConfigError naming the parameter otherwise."""
    module, _, attr = spec.partition(":")
    try:
        fn = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(f"parameter '{name}' = {spec!r}: {exc}; expected 'module:callable' of an importable "
                          "module") from None
    if not callable(fn):
        raise ConfigError(f"parameter '{name}' = {spec!r}: not callable")
    return fn


def resolve_sim_file(cfg: OslDriverConfig, argv: list[str]) -> OslDriverConfig:
    """A relative sim_params_file is next to the parameter file that names it (as the board emulator's)."""
    sim = cfg.sim_params_file
    if not sim or Path(sim).is_absolute():
        return cfg
    files, _ = ros_arguments(argv)
    for f in reversed(files):
        if read_params_file(f).own(OslDriverConfig.node_name).get("sim_params_file") == sim:
            sim = str(Path(f).resolve().parent / sim)
            break
    if not Path(sim).is_file():
        raise ConfigError(f"parameter 'sim_params_file' = {cfg.sim_params_file!r}: no such file ({sim})")
    return cfg.replace(sim_params_file=sim)


class OslDriver(DeviceNode):
    def __init__(self) -> None:
        super().__init__(OslDriverConfig.node_name)
        self.cfg = resolve_sim_file(declare_config(self, OslDriverConfig), sys.argv)
        log_beside_ros()  # before a factory builds an actuator: opensourceleg logs from its constructor on
        try:
            actuator = load_factory("actuator_factory", self.cfg.actuator_factory)(self.cfg)
            loadcell = load_factory("loadcell_factory", self.cfg.loadcell_factory)(self.cfg, actuator)
        except ConfigError:
            raise
        except Exception as exc:
            raise ConfigError(
                f"parameters 'actuator_factory'/'loadcell_factory': {type(exc).__name__}: {exc}") from None
        self.plan = None
        if self.cfg.follow_plan and hasattr(actuator, "ankle"):
            self.follow_plan(actuator.ankle)
        self.start_device(OslCore(self.cfg, actuator, loadcell), 1.0 / self.cfg.sample_rate_hz,
                          self.cfg.diagnostics_hz)
        self.get_logger().info(
            f"actuator {type(actuator).__name__} '{actuator.tag}' (gear ratio {actuator.gear_ratio:g}, "
            f"joint sign {self.cfg.joint_sign:+d}), {self.cfg.sample_rate_hz:g} Hz, "
            f"torque limit {self.cfg.torque_limit_nm} N·m, heel strikes from the load cell"
        )

    def follow_plan(self, ankle: Any) -> None:
        from std_msgs.msg import String

        from gait_common.messages import node_topic, topic_qos
        from gait_common.plan import Plan

        def on_plan(msg) -> None:
            try:
                self.plan = Plan.from_json(msg.data)
            except ValueError as exc:
                self.get_logger().warning(str(exc))

        def walking_at(t_s: float) -> bool | None:
            if self.plan is None:
                return None
            bout = self.plan.bout_at(t_s)
            return bout is not None and bout.walking

        self.create_subscription(String, node_topic(PLAN_TOPIC), on_plan, topic_qos(PLAN_TOPIC))
        ankle.walking_at = walking_at


def main(args: list[str] | None = None) -> int:
    sys.setswitchinterval(0.0005)  # the device thread and the executor share the GIL (as orthosis_driver)
    return run_node(OslDriver, args, executor="events", usage=USAGE)


if __name__ == "__main__":
    sys.exit(main())
