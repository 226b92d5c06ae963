"""The opensourceleg driver without ROS: actuator loop + the SAFE driver's safety rules (no rclpy).

Each period: ``actuator.update()`` and ``loadcell.update()``, the readings turned into joint values
through the transmission (angle = joint_sign · (output_position − zero_offset), velocity likewise,
torque = joint_sign · motor_torque · gear_ratio), a ``SensorFrame`` for
``safe_orthosis_driver.safety.SafetySupervisor`` (the same rules as the SAFE board's driver: clamp,
slew, deadline, watchdog, range of motion, stale readings, latched faults), the load cell's contact
through the same foot-switch debouncer (rising edge = heel strike, falling = toe-off), and the
supervisor's output given to the actuator: ASSIST → ``set_output_torque(joint_sign · τ)`` in
CURRENT mode, TRANSPARENT → zero torque, STOPPED → IDLE (motor off). A command is applied the moment
it arrives, as on the SAFE link. Exceptions from the device are faults, not crashes.
"""

from __future__ import annotations

import math
import os
import random
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from opensourceleg.actuators.base import CONTROL_MODES

from safe_orthosis_driver.driver_core import Sample
from safe_orthosis_driver.footswitch import FootSwitches
from safe_orthosis_driver.safety import CommandVerdict, SafetySupervisor
from safe_orthosis_driver.wire_format import FaultFlag, Mode, SensorFrame

from .config import OslDriverConfig

__all__ = ["OslCore", "log_beside_ros"]


def log_beside_ros() -> None:
    """opensourceleg's logger writes a file per process into the working directory, at DEBUG level: put it
    with the ROS logs, warnings and above only (it has no public setting for its folder)."""
    from opensourceleg.logging.logger import LOGGER, LogLevel

    LOGGER._log_path = os.environ.get("ROS_LOG_DIR") or str(Path.home() / ".ros" / "log")  # noqa: SLF001
    LOGGER.set_file_level(LogLevel.WARNING)


class OslCore:
    """The :class:`safe_orthosis_driver.device_node.DeviceCore` of an opensourceleg actuator. Not thread-safe:
    the node serialises calls with a lock."""

    def __init__(self, cfg: OslDriverConfig, actuator: Any, loadcell: Any,
                 sleep: Callable[[float], None] = time.sleep, monotonic: Callable[[], float] = time.monotonic) -> None:
        self.cfg = cfg
        self.actuator = actuator
        self.loadcell = loadcell
        self.safety = SafetySupervisor(cfg)
        self.switches = FootSwitches(cfg.debounce_s)
        self.period = 1.0 / cfg.sample_rate_hz
        self.offset = math.radians(cfg.zero_offset_deg)
        self._sleep, self._mono = sleep, monotonic
        self._next = monotonic()
        self._boot = random.getrandbits(32)
        self._seq = 0
        self._mode: Mode | None = None
        self.read_errors = 0
        self.last_error = ""
        self.max_abs_sent = 0.0
        self.contact = False
        log_beside_ros()
        actuator.start()
        actuator.set_control_mode(CONTROL_MODES.IDLE)
        loadcell.start()

    # ---- the actuator ---------------------------------------------------------------
    def _apply(self, now: float) -> None:
        """Give the actuator what the rules allow now (mode changes only when the mode does)."""
        out = self.safety.output(now)
        a = self.actuator
        if out.mode is Mode.STOPPED:
            if self._mode is not Mode.STOPPED:
                if a.mode == CONTROL_MODES.CURRENT:
                    a.set_output_torque(0.0)
                a.set_control_mode(CONTROL_MODES.IDLE)
        else:
            if a.mode != CONTROL_MODES.CURRENT:
                a.set_control_mode(CONTROL_MODES.CURRENT)
                a.set_current_gains(kp=self.cfg.current_kp, ki=self.cfg.current_ki, kd=0, ff=self.cfg.current_ff)
            a.set_output_torque(self.cfg.joint_sign * out.torque_nm)
            self.max_abs_sent = max(self.max_abs_sent, abs(out.torque_nm))
        self._mode = out.mode

    def _read(self, now: float) -> SensorFrame | None:
        a, sign = self.actuator, self.cfg.joint_sign
        try:
            a.update()
            self.loadcell.update()
            angle = sign * (a.output_position - self.offset)
            velocity = sign * a.output_velocity
            torque = sign * a.motor_torque * a.gear_ratio
            self.contact = abs(float(self.loadcell.fz)) > self.cfg.contact_threshold_n
            hot = a.winding_temperature > a.max_winding_temperature or a.case_temperature > a.max_case_temperature
        except Exception as exc:  # a device that does not answer: no frame (stale after sensor_timeout_s)
            self.read_errors += 1
            self.last_error = f"{type(exc).__name__}: {exc}"
            return None
        faults = int(FaultFlag.OVERTEMPERATURE) if hot else 0
        if not all(math.isfinite(v) for v in (angle, velocity, torque)):
            faults |= int(FaultFlag.ENCODER)
            angle, velocity, torque = (v if math.isfinite(v) else 0.0 for v in (angle, velocity, torque))
        self._seq = (self._seq + 1) & 0xFFFFFFFF
        return SensorFrame(self._seq, self._boot, int(now * 1e6) & 0xFFFFFFFFFFFFFFFF, angle, velocity, torque,
                           self.contact, self.contact, self._mode or Mode.STOPPED, faults)

    # ---- the DeviceCore calls -------------------------------------------------------
    def wait(self, timeout: float) -> None:
        """Sleep until the next period is due (at most ``timeout``)."""
        left = self._next - self._mono()
        if left > 0:
            self._sleep(min(timeout, left))

    def poll(self, clock: Callable[[], float]) -> tuple[list[Sample], bool]:
        """One actuator period if it is due: read, judge, command. Returns the new sample (if any)."""
        mono = self._mono()
        if mono < self._next:
            return [], False
        self._next = self._next + self.period if mono - self._next < self.period else mono + self.period
        now = clock()
        frame = self._read(now)
        samples: list[Sample] = []
        if frame is not None:
            self.safety.on_sensor(frame, now)
            events = tuple(self.switches.update(now, frame.heel_switch, frame.toe_switch))
            n = self.safety.counters.frames_new
            samples.append(Sample(now, frame, events, n % self.cfg.publish_every == 0))
        self._apply(now)
        return samples, self.safety.newly_latched()

    def tick(self, now: float) -> bool:
        self.safety.tick(now)
        fault = self.safety.newly_latched()
        if fault:
            self._apply(now)
        return fault

    def command(self, torque_nm: float, stamp: float, now: float) -> CommandVerdict:
        verdict = self.safety.on_command(torque_nm, stamp, now)
        if verdict is not CommandVerdict.REJECTED:
            self._apply(now)
        return verdict

    def reject(self) -> None:
        self.safety.counters.commands_rejected += 1

    def stop(self, now: float) -> None:
        self.safety.stop(now)
        self.safety.newly_latched()
        self._apply(now)

    def enable(self, now: float) -> tuple[bool, str]:
        ok, msg = self.safety.enable(now)
        self._apply(now)
        return ok, msg

    def set_transparent(self, transparent: bool, now: float) -> None:
        self.safety.transparent = bool(transparent)
        self._apply(now)

    def diagnostics(self) -> tuple[int, str, dict[str, object]]:
        level, message, values = self.safety.report()
        a = self.actuator
        values.update({
            "actuator": f"{type(a).__name__} '{a.tag}'",
            "gear_ratio": a.gear_ratio,
            "joint_sign": self.cfg.joint_sign,
            "actuator_mode": a.mode.name,
            "read_errors": self.read_errors,
            "last_read_error": self.last_error or "none",
            "heel_strike_source": f"load cell |fz| > {self.cfg.contact_threshold_n:g} N",
            "max_abs_sent_torque_nm": f"{self.max_abs_sent:.4f}",
        })
        return level, message, values

    def close(self) -> None:
        for dev in (self.actuator, self.loadcell):
            try:
                dev.stop()
            except Exception as exc:  # a device library's failure, whatever its kind: never silent
                print(f"osl_driver: could not stop {type(dev).__name__}: {type(exc).__name__}: {exc}",
                      file=sys.stderr, flush=True)
