"""Configuration of the opensourceleg driver (config/osl_driver.yaml): the shared safety rules plus
the actuator, its transmission to the ankle, and the load cell that gives heel strikes."""

from __future__ import annotations

from dataclasses import dataclass

from gait_common.config import ConfigError, param
from safe_orthosis_driver.config import SafetyConfig

__all__ = ["OslDriverConfig"]


@dataclass(frozen=True)
class OslDriverConfig(SafetyConfig):
    """An opensourceleg actuator as the orthosis. Joint values: rad, N·m, dorsiflexion positive."""

    node_name = "osl_driver"

    sample_rate_hz: float = param(
        100.0, lo=10.0, hi=1000.0, doc="the actuator loop: update(), read, command, once per period", unit="Hz"
    )
    publish_every: int = param(
        1, lo=1, hi=100, doc="publish every n-th actuator sample on /orthosis/joint_states (1: 100 Hz from 100 Hz)"
    )
    actuator_factory: str = param(
        "osl_orthosis_driver.sim_device:make_actuator",
        doc="'module:callable' called with this config, returning an opensourceleg ActuatorBase (e.g. a "
            "DephyActuator); the default is the simulated actuator over orthosis_sim",
    )
    loadcell_factory: str = param(
        "osl_orthosis_driver.sim_device:make_loadcell",
        doc="'module:callable' called with this config and the actuator, returning an opensourceleg LoadcellBase; "
            "the heel strikes come from its fz",
    )
    actuator_port: str = param("/dev/ttyACM0", doc="the actuator's serial port (passed to a hardware factory)")
    gear_ratio: float = param(
        41.5, lo=1.0, hi=1000.0, doc="motor turns per joint turn: the actuator's gearing times the belt or linkage "
        "to the ankle (the OSL ankle: 9 × 83/18)",
    )
    joint_sign: int = param(1, lo=-1, hi=1, doc="+1: the actuator's positive output is dorsiflexion; -1: reversed")
    zero_offset_deg: float = param(
        0.0, lo=-180.0, hi=180.0, doc="actuator output angle at the ankle's neutral (0 deg)", unit="deg"
    )
    current_kp: int = param(40, lo=0, hi=10000, doc="current-loop gains given to the actuator (Dephy's defaults)")
    current_ki: int = param(400, lo=0, hi=10000)
    current_ff: int = param(128, lo=0, hi=10000)
    contact_threshold_n: float = param(
        100.0, lo=0.0, lo_open=True, doc="|fz| of the load cell above this = foot on the ground; its rising edge "
        "(debounced by debounce_s) is the heel strike", unit="N",
    )
    # the simulated actuator and load cell (the default factories)
    sim_params_file: str = param(
        "",
        doc="orthosis_sim parameter file for the simulated ankle behind the actuator ('' = defaults; relative to "
            "the file that names it)",
    )
    seed: int = param(0, lo=0, hi=2**31 - 1, doc="seed of the simulated person (31-bit, as orthosis_sim's)")
    walking: bool = param(True, doc="the simulated person walks from the start (and until a /session/plan arrives)")
    follow_plan: bool = param(False, doc="the simulated person walks or stands as /session/plan says")
    body_load_n: float = param(700.0, lo=0.0, lo_open=True, doc="simulated load-cell |fz| in stance", unit="N")

    def check(self) -> None:
        super().check()
        if self.joint_sign not in (-1, 1):
            raise ConfigError(f"parameter 'joint_sign' = {self.joint_sign}: expected 1 or -1")
        for name in ("actuator_factory", "loadcell_factory"):
            value = getattr(self, name)
            if value.count(":") != 1 or not all(value.split(":")):
                raise ConfigError(f"parameter '{name}' = {value!r}: expected 'module:callable'")
