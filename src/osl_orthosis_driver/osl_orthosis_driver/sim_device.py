"""An opensourceleg actuator and load cell whose hardware is orthosis_sim's ankle and person (no rclpy).

The stand-in behind ``osl_driver`` in the suite and in ``./run_session.sh --plant osl``: the same
``Simulation`` the board emulator drives (``safe_orthosis_driver.emulator.make_plant``), advanced in
real time by the actuator's ``update()`` with the torque of the motor current last set. It speaks
opensourceleg's API on the motor side of the transmission, as a Dephy actuator does (current in mA,
positions in motor radians), so the driver's transmission, sign and zero-offset arithmetic is the
same code for the simulation as for hardware. The load cell reports the person's weight while the
foot is on the ground (the simulation's heel or toe contact), which is where the driver's heel
strikes come from.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from opensourceleg.actuators.base import (
    CONTROL_MODE_CONFIGS,
    CONTROL_MODES,
    MOTOR_CONSTANTS,
    ActuatorBase,
    ControlModeConfig,
)
from opensourceleg.sensors.base import LoadcellBase

from safe_orthosis_driver.emulator import make_plant

from .config import OslDriverConfig
from .osl_core import log_beside_ros

__all__ = ["SimulatedAnkle", "SimulatedActuator", "SimulatedLoadcell", "make_actuator", "make_loadcell",
           "SIM_MOTOR"]

#: a Dephy ActPack-like motor: 2^14 counts, 0.146 N·m/A (the simulation has no thermal model: 25 °C)
SIM_MOTOR = MOTOR_CONSTANTS(MOTOR_COUNT_PER_REV=16384, NM_PER_AMP=0.146, MAX_CASE_TEMPERATURE=80.0,
                            MAX_WINDING_TEMPERATURE=110.0)
_MAX_CATCH_UP = 50  #: physics samples one update() may run to catch up with the wall clock


class SimulatedAnkle:
    """orthosis_sim's plant + person, stepped to the wall clock with the joint torque held."""

    def __init__(self, rate_hz: float, seed: int, sim_params_file: str, walking: bool,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.plant, self.plant_name = make_plant("orthosis_sim", rate_hz, seed, sim_params_file)
        self.dt = 1.0 / rate_hz
        self.clock = clock
        self.walking_at: Callable[[float], bool | None] | None = None
        self.walking = walking
        self.plant.set_walking(walking)
        self.sample = self.plant.sample()
        self.torque_nm = 0.0
        self._t0: float | None = None
        self.steps = 0

    def advance(self) -> None:
        """Step the physics up to now (at most _MAX_CATCH_UP samples: a stalled process is not a fast person)."""
        now = self.clock()
        if self._t0 is None:
            self._t0 = now
        due = int((now - self._t0) / self.dt) - self.steps
        if due > _MAX_CATCH_UP:
            self._t0 += (due - _MAX_CATCH_UP) * self.dt
            due = _MAX_CATCH_UP
        for _ in range(max(0, due)):
            if self.walking_at is not None:
                w = self.walking_at(time.time())
                if w is not None and w != self.walking:
                    self.walking = w
                    self.plant.set_walking(w)
            self.sample = self.plant.step(self.torque_nm)
            self.steps += 1

    @property
    def contact(self) -> bool:
        s = self.sample
        return bool(s.walking and (s.heel_switch or s.toe_switch))


def _no_op(actuator: Any) -> None:
    return None


_MODES = CONTROL_MODE_CONFIGS(
    IDLE=ControlModeConfig(entry_callback=_no_op, exit_callback=_no_op),
    CURRENT=ControlModeConfig(entry_callback=_no_op, exit_callback=_no_op),
)


class SimulatedActuator(ActuatorBase):
    """opensourceleg's ActuatorBase over a :class:`SimulatedAnkle`, mounted as ``joint_sign``/``zero_offset``
    say: motor angle = gear_ratio · (zero_offset + joint_sign · ankle angle)."""

    def __init__(self, ankle: SimulatedAnkle, gear_ratio: float, joint_sign: int, zero_offset_rad: float,
                 frequency: int, tag: str = "sim_ankle") -> None:
        self.ankle = ankle
        self.sign = joint_sign
        self.offset = zero_offset_rad
        self._current_ma = 0.0
        self.gains: dict[str, float] = {}
        log_beside_ros()  # ActuatorBase logs at construction already
        super().__init__(tag=tag, gear_ratio=gear_ratio, motor_constants=SIM_MOTOR, frequency=frequency)

    @property
    def _CONTROL_MODE_CONFIGS(self) -> CONTROL_MODE_CONFIGS:  # noqa: N802 (opensourceleg's name)
        return _MODES

    def start(self) -> None:
        self._is_open = self._is_streaming = True

    def stop(self) -> None:
        self._current_ma = 0.0
        self.ankle.torque_nm = 0.0
        self._is_streaming = False

    def update(self) -> None:
        """Apply the held current as joint torque, then step the physics to now (the device's read)."""
        on = self.mode == CONTROL_MODES.CURRENT
        motor_nm = self._current_ma * self.MOTOR_CONSTANTS.NM_PER_MILLIAMP if on else 0.0
        self.ankle.torque_nm = self.sign * motor_nm * self.gear_ratio
        self.ankle.advance()

    def set_motor_current(self, value: float) -> None:
        self._current_ma = float(value)

    def set_motor_torque(self, value: float) -> None:
        self.set_motor_current(value / self.MOTOR_CONSTANTS.NM_PER_MILLIAMP)

    def set_output_torque(self, value: float) -> None:
        self.set_motor_torque(value / self.gear_ratio)

    def set_current_gains(self, kp: float, ki: float, kd: float, ff: float) -> None:
        self.gains = {"kp": kp, "ki": ki, "kd": kd, "ff": ff}

    def set_motor_voltage(self, value: float) -> None:
        raise NotImplementedError("the simulated actuator is driven by current only")

    def set_motor_position(self, value: float) -> None:
        raise NotImplementedError("the simulated actuator is driven by current only")

    def set_position_gains(self, kp: float, ki: float, kd: float, ff: float) -> None:
        raise NotImplementedError("the simulated actuator is driven by current only")

    def _set_impedance_gains(self, k: float, b: float) -> None:
        raise NotImplementedError("the simulated actuator is driven by current only")

    def home(self, *args: Any, **kwargs: Any) -> None:
        self._is_homed = True

    @property
    def motor_position(self) -> float:
        return self.gear_ratio * (self.offset + self.sign * self.ankle.sample.angle_rad)

    @property
    def motor_velocity(self) -> float:
        return self.gear_ratio * self.sign * self.ankle.sample.velocity_rad_s

    @property
    def motor_voltage(self) -> float:
        return 0.0

    @property
    def motor_current(self) -> float:
        """The current the load shows: the simulation's measured joint torque back through the gearing."""
        return self.sign * self.ankle.sample.torque_nm / self.gear_ratio / self.MOTOR_CONSTANTS.NM_PER_MILLIAMP

    @property
    def motor_torque(self) -> float:
        return self.motor_current * self.MOTOR_CONSTANTS.NM_PER_MILLIAMP

    @property
    def case_temperature(self) -> float:
        return 25.0

    @property
    def winding_temperature(self) -> float:
        return 25.0


class SimulatedLoadcell(LoadcellBase):
    """fz = −body_load while the simulated foot is on the ground, ~0 in swing (with 5 N noise)."""

    def __init__(self, ankle: SimulatedAnkle, body_load_n: float, seed: int, tag: str = "sim_loadcell") -> None:
        self.ankle = ankle
        self.body_load_n = body_load_n
        self.rng = np.random.default_rng(seed + 1)
        self._fz = 0.0
        self._streaming = False
        super().__init__(tag=tag)

    def start(self) -> None:
        self._streaming = True

    def stop(self) -> None:
        self._streaming = False

    def update(self) -> None:
        self._fz = (-self.body_load_n if self.ankle.contact else 0.0) + float(self.rng.normal(0.0, 5.0))

    def calibrate(self) -> None:
        pass

    def reset(self) -> None:
        self._fz = 0.0

    @property
    def data(self) -> Any:
        return (0.0, 0.0, self._fz, 0.0, 0.0, 0.0)

    @property
    def is_streaming(self) -> bool:
        return self._streaming

    @property
    def fx(self) -> float:
        return 0.0

    @property
    def fy(self) -> float:
        return 0.0

    @property
    def fz(self) -> float:
        return self._fz

    @property
    def mx(self) -> float:
        return 0.0

    @property
    def my(self) -> float:
        return 0.0

    @property
    def mz(self) -> float:
        return 0.0

    @property
    def is_calibrated(self) -> bool:
        return True


def make_actuator(cfg: OslDriverConfig) -> SimulatedActuator:
    """The default ``actuator_factory``: the simulated actuator (its ankle steps at the loop's rate)."""
    ankle = SimulatedAnkle(cfg.sample_rate_hz, cfg.seed, cfg.sim_params_file, cfg.walking)
    return SimulatedActuator(ankle, cfg.gear_ratio, cfg.joint_sign, math.radians(cfg.zero_offset_deg),
                             int(round(cfg.sample_rate_hz)))


def make_loadcell(cfg: OslDriverConfig, actuator: ActuatorBase) -> SimulatedLoadcell:
    """The default ``loadcell_factory``: the simulated load cell under the simulated actuator's ankle."""
    if not isinstance(actuator, SimulatedActuator):
        raise TypeError("the simulated load cell needs the simulated actuator (actuator_factory's default)")
    return SimulatedLoadcell(actuator.ankle, cfg.body_load_n, cfg.seed)
