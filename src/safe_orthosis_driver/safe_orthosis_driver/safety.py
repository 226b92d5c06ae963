"""The driver's safety state machine: what torque may go to the board, right now (no rclpy).

Pure: every method takes the current time ``now`` (seconds, any monotonic-enough
clock, the same one for every call) so it is tested without sleeping. The
driver node feeds it sensor frames, CRC errors, controller commands and ticks,
and sends exactly what :meth:`SafetySupervisor.output` returns.

Rules, whatever the controller sends:
- torque clamped to ``torque_limit_nm`` and slew-limited to ``torque_slew_nm_s``;
- a command whose stamp is older than ``command_deadline_s`` -> zero torque;
  none for ``command_watchdog_s`` -> zero torque (transparent);
- angle outside [angle_min_deg, angle_max_deg], a stale or duplicated sensor
  stream, a burst of CRC errors, a board fault flag, a board restart or a stop
  request -> torque off (mode STOPPED) and a *latched* fault that only
  :meth:`enable` clears, and only when its cause is gone;
- NaN/inf commands are rejected; transparent mode is exactly 0.0 N·m.
Zeroing for safety is immediate; only the way up (and ordinary changes) is slew-limited.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from enum import Enum

from .config import SafetyConfig
from .wire_format import FaultFlag, Mode, SensorFrame, seq_diff

__all__ = ["Fault", "SensorVerdict", "CommandVerdict", "SafetyCounters", "Output", "SafetySupervisor"]


#: a forward sequence jump larger than this is not packet loss (minutes at 400 Hz): a new stream
_MAX_SEQ_JUMP = 1 << 16


class Fault(str, Enum):
    """Causes of a latched fault (the value is what diagnostics print)."""

    NOT_ENABLED = "not_enabled"
    STOP_REQUESTED = "stop_requested"
    RANGE_OF_MOTION = "range_of_motion"
    SENSOR_STALE = "sensor_stale"
    SENSOR_DUPLICATED = "sensor_duplicated"
    CRC_BURST = "crc_burst"
    BOARD_FAULT = "board_fault"
    BOARD_RESTART = "board_restart"


class SensorVerdict(str, Enum):
    NEW = "new"  #: a newer sample: publish it
    DUPLICATE = "duplicate"  #: a sequence number seen already: drop
    LATE = "late"  #: older than the newest (reordered): drop


class CommandVerdict(str, Enum):
    ACCEPTED = "accepted"
    STALE = "stale"  #: stamp older than the deadline: answered with zero torque
    REJECTED = "rejected"  #: non-finite: dropped


@dataclass
class SafetyCounters:
    frames_new: int = 0
    frames_duplicate: int = 0
    frames_late: int = 0
    frames_lost: int = 0  #: gaps in the sequence numbers
    board_restarts: int = 0
    crc_errors: int = 0
    commands_accepted: int = 0
    commands_stale: int = 0
    commands_rejected: int = 0
    commands_clamped: int = 0
    watchdog_trips: int = 0
    faults_latched: int = 0


@dataclass(frozen=True)
class Output:
    """What to send to the board now."""

    mode: Mode
    torque_nm: float
    valid_ms: int  #: how long the board may hold it


@dataclass
class _Stream:
    boot_id: int | None = None
    last_seq: int = 0
    last_t_board_us: int = 0
    last_rx: float = -math.inf
    recent: deque = field(default_factory=deque)
    recent_set: set = field(default_factory=set)
    consecutive_dups: int = 0
    angle_rad: float = 0.0
    faults: int = 0


class SafetySupervisor:
    """Latched-fault state machine between controller, driver and board."""

    def __init__(self, cfg: SafetyConfig) -> None:
        self.cfg = cfg
        self.angle_min = math.radians(cfg.angle_min_deg)
        self.angle_max = math.radians(cfg.angle_max_deg)
        self.counters = SafetyCounters()
        self.latched: dict[Fault, str] = {}
        if not cfg.start_enabled:
            self.latched[Fault.NOT_ENABLED] = "waiting for an explicit enable"
        self.transparent = cfg.transparent  #: operator's choice: exactly zero torque, board TRANSPARENT
        self._s = _Stream()
        self._crc_times: deque[float] = deque()
        self._requested = 0.0
        self._last_cmd_rx: float | None = None
        self._watchdog_tripped = False
        self._last_sent = 0.0
        self._last_sent_t: float | None = None
        self._last_sent_mode = Mode.STOPPED
        self._faults_seen = 0

    # ---- state ---------------------------------------------------------------------
    @property
    def faulted(self) -> bool:
        return bool(self.latched)

    @property
    def stream_started(self) -> bool:
        return self._s.boot_id is not None

    def state(self) -> str:
        """'fault', 'waiting' (no board yet), 'idle' (no fresh command) or 'active'."""
        if self.latched:
            return "fault"
        if not self.stream_started:
            return "waiting"
        if self._last_cmd_rx is None or self._watchdog_tripped:
            return "idle"
        return "active"

    def newly_latched(self) -> bool:
        """Whether a fault was latched since the last call (a driver then tells the device and /diagnostics at once)."""
        n = self.counters.faults_latched
        changed = n != self._faults_seen
        self._faults_seen = n
        return changed

    def _latch(self, fault: Fault, why: str) -> None:
        if fault not in self.latched:
            self.latched[fault] = why
            self.counters.faults_latched += 1

    # ---- board side ----------------------------------------------------------------
    def _remember(self, seq: int) -> None:
        s = self._s
        s.recent.append(seq)
        s.recent_set.add(seq)
        while len(s.recent) > self.cfg.reorder_window:
            s.recent_set.discard(s.recent.popleft())

    def _adopt(self, f: SensorFrame) -> None:
        s = self._s
        s.boot_id = f.boot_id
        s.recent.clear()
        s.recent_set.clear()

    def on_sensor(self, f: SensorFrame, now: float) -> SensorVerdict:
        """Classify a decoded sensor frame and apply the range / fault-flag / restart rules."""
        s = self._s
        c = self.counters
        if s.boot_id is None:
            self._adopt(f)
        elif f.boot_id != s.boot_id:
            c.board_restarts += 1
            self._latch(Fault.BOARD_RESTART, f"boot id changed {s.boot_id:#x} -> {f.boot_id:#x}")
            self._adopt(f)
        else:
            if f.seq in s.recent_set:
                c.frames_duplicate += 1
                s.consecutive_dups += 1
                if s.consecutive_dups >= self.cfg.max_consecutive_duplicates:
                    self._latch(Fault.SENSOR_DUPLICATED,
                                f"{s.consecutive_dups} duplicated sensor frames in a row (seq {f.seq})")
                return SensorVerdict.DUPLICATE
            d = seq_diff(f.seq, s.last_seq)
            if d < 0:
                if -d <= self.cfg.reorder_window and f.t_board_us <= s.last_t_board_us:
                    c.frames_late += 1
                    self._remember(f.seq)
                    return SensorVerdict.LATE
                c.board_restarts += 1
                self._latch(Fault.BOARD_RESTART, f"sequence reset {s.last_seq} -> {f.seq}")
                self._adopt(f)
            elif d > _MAX_SEQ_JUMP:
                c.board_restarts += 1
                self._latch(Fault.BOARD_RESTART, f"sequence jump {s.last_seq} -> {f.seq}")
                self._adopt(f)
            else:
                c.frames_lost += d - 1
        self._remember(f.seq)
        s.last_seq = f.seq
        s.last_t_board_us = f.t_board_us
        s.last_rx = now
        s.consecutive_dups = 0
        s.angle_rad = f.angle_rad
        s.faults = f.faults
        c.frames_new += 1
        if not self.angle_min <= f.angle_rad <= self.angle_max:
            self._latch(
                Fault.RANGE_OF_MOTION,
                f"angle {math.degrees(f.angle_rad):.1f} deg outside "
                f"[{self.cfg.angle_min_deg}, {self.cfg.angle_max_deg}] deg",
            )
        if f.faults:
            self._latch(Fault.BOARD_FAULT, f"board fault flags {FaultFlag(f.faults)!r}")
        return SensorVerdict.NEW

    def on_crc_error(self, now: float) -> None:
        """Count a CRC error; a burst latches a fault (single errors are line noise)."""
        self.counters.crc_errors += 1
        self._crc_times.append(now)
        self._purge_crc(now)
        if len(self._crc_times) >= self.cfg.crc_burst_count:
            self._latch(Fault.CRC_BURST, f"{len(self._crc_times)} CRC errors within {self.cfg.crc_burst_window_s} s")

    def _purge_crc(self, now: float) -> None:
        while self._crc_times and now - self._crc_times[0] > self.cfg.crc_burst_window_s:
            self._crc_times.popleft()

    # ---- controller side -----------------------------------------------------------
    def on_command(self, torque_nm: float, stamp: float, now: float) -> CommandVerdict:
        """Take a controller command answering the sample stamped ``stamp``."""
        c = self.counters
        if not (math.isfinite(torque_nm) and math.isfinite(stamp)):
            c.commands_rejected += 1
            return CommandVerdict.REJECTED
        self._last_cmd_rx = now
        self._watchdog_tripped = False
        if abs(now - stamp) > self.cfg.command_deadline_s:
            c.commands_stale += 1
            self._requested = 0.0
            return CommandVerdict.STALE
        if abs(torque_nm) > self.cfg.torque_limit_nm:
            c.commands_clamped += 1
        self._requested = torque_nm
        c.commands_accepted += 1
        return CommandVerdict.ACCEPTED

    def tick(self, now: float) -> None:
        """Time-driven rules: stale sensor stream, command watchdog."""
        s = self._s
        if s.boot_id is not None and now - s.last_rx > self.cfg.sensor_timeout_s:
            self._latch(Fault.SENSOR_STALE,
                        f"no new sensor frame for {now - s.last_rx:.3f} s (limit {self.cfg.sensor_timeout_s} s)")
        if self._command_expired(now) and self._last_cmd_rx is not None and not self._watchdog_tripped:
            self._watchdog_tripped = True
            self.counters.watchdog_trips += 1

    def _command_expired(self, now: float) -> bool:
        return self._last_cmd_rx is None or now - self._last_cmd_rx > self.cfg.command_watchdog_s

    def output(self, now: float) -> Output:
        """The mode and torque to send now; records it as sent (the slew limit's reference)."""
        wd = self.cfg.command_watchdog_s
        if self.latched or not self.stream_started:
            out = Output(Mode.STOPPED, 0.0, int(wd * 1000))
        elif self.transparent or self._command_expired(now):
            out = Output(Mode.TRANSPARENT, 0.0, int(wd * 1000))
        else:
            lim = self.cfg.torque_limit_nm
            target = min(lim, max(-lim, self._requested))
            prev = self._last_sent if self._last_sent_mode == Mode.ASSIST else 0.0
            dt = wd if self._last_sent_t is None else min(wd, max(0.0, now - self._last_sent_t))
            step = self.cfg.torque_slew_nm_s * dt
            tau = prev + min(step, max(-step, target - prev))
            tau = min(lim, max(-lim, tau))
            remaining = wd - (now - self._last_cmd_rx)  # type: ignore[operator]
            out = Output(Mode.ASSIST, float(tau), max(1, int(remaining * 1000)))
        self._last_sent = out.torque_nm
        self._last_sent_t = now
        self._last_sent_mode = out.mode
        return out

    # ---- diagnostics -----------------------------------------------------------------
    def report(self) -> tuple[int, str, dict[str, object]]:
        """(level, message, key/values) of the rules, for a driver's /diagnostics (0 OK, 1 WARN, 2 ERROR)."""
        c = self.counters
        state = self.state()
        if self.latched:
            level, message = 2, "fault latched: " + "; ".join(f"{f.value} ({why})" for f, why in self.latched.items())
        elif state == "waiting":
            level, message = 1, "no sensor frame from the device yet"
        else:
            level, message = 0, state
        values: dict[str, object] = {
            "state": state,
            "faults": ",".join(f.value for f in self.latched) or "none",
            "transparent": self.transparent,
            "frames_new": c.frames_new,
            "commands_accepted": c.commands_accepted,
            "commands_stale": c.commands_stale,
            "commands_rejected": c.commands_rejected,
            "commands_clamped": c.commands_clamped,
            "watchdog_trips": c.watchdog_trips,
            "torque_limit_nm": self.cfg.torque_limit_nm,
        }
        return level, message, values

    # ---- operator ------------------------------------------------------------------
    def stop(self, now: float) -> None:
        """/orthosis/stop: torque off and latched."""
        self._latch(Fault.STOP_REQUESTED, "stop requested")

    def _cause_present(self, fault: Fault, now: float) -> str | None:
        s = self._s
        fresh = s.boot_id is not None and now - s.last_rx <= self.cfg.sensor_timeout_s
        if fault in (Fault.NOT_ENABLED, Fault.STOP_REQUESTED):
            return None
        if not fresh:
            return "no fresh sensor frame"
        if fault == Fault.RANGE_OF_MOTION and not self.angle_min <= s.angle_rad <= self.angle_max:
            return f"angle {math.degrees(s.angle_rad):.1f} deg still outside the range of motion"
        if fault == Fault.BOARD_FAULT and s.faults:
            return f"board still reports fault flags {s.faults:#x}"
        if fault == Fault.SENSOR_DUPLICATED and s.consecutive_dups:
            return "the sensor stream is still duplicated"
        if fault == Fault.CRC_BURST:
            self._purge_crc(now)
            if len(self._crc_times) >= self.cfg.crc_burst_count:
                return "CRC errors continue"
        return None

    def enable(self, now: float) -> tuple[bool, str]:
        """/orthosis/enable: clear every latched fault whose cause is gone; all or nothing."""
        present = {f: why for f in self.latched if (why := self._cause_present(f, now))}
        if present:
            return False, "cannot enable: " + "; ".join(f"{f.value}: {why}" for f, why in present.items())
        cleared = ", ".join(f.value for f in self.latched) or "nothing latched"
        self.latched.clear()
        self._requested = 0.0
        self._last_cmd_rx = None  # never resume an old setpoint: wait for a new command
        self._watchdog_tripped = False
        return True, f"enabled (cleared: {cleared})"
