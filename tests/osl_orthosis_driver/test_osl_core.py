"""The opensourceleg driver's core on opensourceleg's actuator API, without ROS, on a fake clock.

Worked values for the transmission (sign, zero offset, gear ratio), the SAFE driver's safety rules
holding on this backend (clamp, NaN, watchdog, a device that stops answering, overtemperature), and
heel strikes from the simulated load cell while the simulated person walks.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from opensourceleg.actuators.base import CONTROL_MODES
from osl_orthosis_driver.osl_core import OslCore
from osl_orthosis_driver.sim_device import SimulatedActuator, SimulatedAnkle, SimulatedLoadcell

from osl_orthosis_driver.config import OslDriverConfig
from safe_orthosis_driver.safety import Fault

CONFIG = Path(__file__).resolve().parents[2] / "config"


class FakeTime:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t

    def sleep(self, s: float) -> None:
        self.t += s


class StubActuator:
    """Fixed motor-side readings; records what it is told (duck-typed ActuatorBase)."""

    tag = "stub"
    gear_ratio = 41.5
    max_winding_temperature = 110.0
    max_case_temperature = 80.0

    def __init__(self) -> None:
        self.mode = CONTROL_MODES.IDLE
        self.motor_position = 41.5 * 0.5  # output 0.5 rad
        self.motor_velocity = 41.5 * 2.0
        self.motor_torque = 0.1
        self.winding_temperature = self.case_temperature = 25.0
        self.sent: list[float] = []
        self.fail = False

    output_position = property(lambda self: self.motor_position / self.gear_ratio)
    output_velocity = property(lambda self: self.motor_velocity / self.gear_ratio)

    def start(self) -> None: ...
    def stop(self) -> None: ...

    def update(self) -> None:
        if self.fail:
            raise OSError("serial port gone")

    def set_control_mode(self, mode) -> None:
        self.mode = mode

    def set_current_gains(self, **gains) -> None: ...

    def set_output_torque(self, value: float) -> None:
        assert self.mode == CONTROL_MODES.CURRENT
        self.sent.append(value)


class StubLoadcell:
    fz = 0.0

    def start(self) -> None: ...
    def stop(self) -> None: ...
    def update(self) -> None: ...


def core(cfg: OslDriverConfig, clock: FakeTime, actuator=None, loadcell=None) -> OslCore:
    return OslCore(cfg, actuator or StubActuator(), loadcell or StubLoadcell(), sleep=clock.sleep, monotonic=clock)


def run(c: OslCore, clock: FakeTime, seconds: float, answer=None) -> list:
    out = []
    end = clock.t + seconds
    while clock.t < end:
        c.wait(0.01)
        samples, _ = c.poll(clock)
        out += samples
        for s in samples:
            if answer is not None:
                c.command(answer, s.t_rx, clock.t)
        c.tick(clock.t)
    return out


def test_transmission_sign_and_offset_worked_values():
    clock = FakeTime()
    cfg = OslDriverConfig(joint_sign=-1, zero_offset_deg=math.degrees(0.2), gear_ratio=41.5)
    a = StubActuator()
    c = core(cfg, clock, a)
    s = run(c, clock, 0.01)[0]
    # angle = sign · (output − offset) = −(0.5 − 0.2); velocity = −2.0; torque = −0.1 · 41.5
    assert s.frame.angle_rad == pytest.approx(-0.3)
    assert s.frame.velocity_rad_s == pytest.approx(-2.0)
    assert s.frame.torque_nm == pytest.approx(-4.15)
    run(c, clock, 0.1, answer=3.0)  # 3 N·m dorsiflexion → the actuator's output −3 N·m (reversed mount)
    assert a.mode == CONTROL_MODES.CURRENT
    assert a.sent[-1] == pytest.approx(-3.0)


def test_hostile_commands_never_exceed_the_limit_and_nan_is_dropped():
    clock = FakeTime()
    cfg = OslDriverConfig()
    a = StubActuator()
    c = core(cfg, clock, a)
    run(c, clock, 0.5, answer=1e9)
    assert max(abs(x) for x in a.sent) == pytest.approx(cfg.torque_limit_nm)
    n = len(a.sent)
    assert c.command(math.nan, clock.t, clock.t).value == "rejected"
    assert len(a.sent) == n  # nothing sent for a NaN
    run(c, clock, cfg.command_watchdog_s + 0.05)  # the controller falls silent: the watchdog zeroes the torque
    assert a.sent[-1] == 0.0 and c.safety.counters.watchdog_trips == 1


def test_a_device_that_stops_answering_latches_a_fault_and_idles_the_motor():
    clock = FakeTime()
    cfg = OslDriverConfig(sensor_timeout_s=0.1)
    a = StubActuator()
    c = core(cfg, clock, a)
    run(c, clock, 0.2, answer=2.0)
    a.fail = True
    run(c, clock, 0.2, answer=2.0)
    assert Fault.SENSOR_STALE in c.safety.latched and a.mode == CONTROL_MODES.IDLE
    level, message, values = c.diagnostics()
    assert level == 2 and "sensor_stale" in message and values["last_read_error"] == "OSError: serial port gone"
    a.fail = False
    run(c, clock, 0.05)
    assert c.enable(clock.t)[0]


def test_overtemperature_is_a_latched_fault():
    clock = FakeTime()
    a = StubActuator()
    c = core(OslDriverConfig(), clock, a)
    a.winding_temperature = 120.0
    run(c, clock, 0.05, answer=2.0)
    assert "OVERTEMPERATURE" in c.safety.latched[Fault.BOARD_FAULT]
    assert a.mode == CONTROL_MODES.IDLE


def test_heel_strikes_from_the_simulated_load_cell_while_walking():
    clock = FakeTime()
    cfg = OslDriverConfig(sim_params_file=str(CONFIG / "orthosis_sim.yaml"))
    ankle = SimulatedAnkle(cfg.sample_rate_hz, 3, cfg.sim_params_file, walking=True, clock=clock)
    act = SimulatedActuator(ankle, cfg.gear_ratio, cfg.joint_sign, 0.0, 100)
    c = core(cfg, clock, act, SimulatedLoadcell(ankle, cfg.body_load_n, 3))
    samples = run(c, clock, 6.0, answer=0.0)
    hs = [e.t for s in samples for e in s.events if e.kind == "heel_strike"]
    assert len(hs) >= 4
    strides = [b - a for a, b in zip(hs, hs[1:])]
    assert all(0.8 < d < 1.6 for d in strides), strides  # orthosis_sim's person: about 1.1 s a stride
    # a commanded torque reaches the simulated joint through current and gearing, and is measured back
    run(c, clock, 0.3, answer=2.0)
    assert act.mode == CONTROL_MODES.CURRENT and ankle.torque_nm == pytest.approx(2.0)
    assert c.diagnostics()[2]["heel_strike_source"] == "load cell |fz| > 100 N"
