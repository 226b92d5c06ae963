"""The driver without ROS: link + safety + foot switches + link statistics (no rclpy).

The node is a thin wrapper around :class:`DriverCore`; fault-injection tests run
this class against the emulator over real loopback UDP without DDS. Every
method takes the time explicitly (``now`` in seconds, or a ``clock`` callable
read once per datagram); the node passes its ROS clock, so sample stamps,
command stamps and deadlines are all on the same clock.
"""

from __future__ import annotations

import math
from collections import OrderedDict, deque
from collections.abc import Callable
from dataclasses import dataclass

from .config import DriverConfig
from .footswitch import FootSwitches, GaitEvent
from .link import UdpEndpoint
from .safety import CommandVerdict, SafetySupervisor, SensorVerdict
from .wire_format import CommandFlag, CommandFrame, CrcError, FaultFlag, Mode, SensorFrame, encode_command, seq_next

__all__ = ["DriverCore", "Sample", "percentile"]

OK, WARN, ERROR = 0, 1, 2


@dataclass(frozen=True)
class Sample:
    """A new sensor frame and the time the driver received it (the joint_states stamp)."""

    t_rx: float
    frame: SensorFrame
    events: tuple[GaitEvent, ...]
    publish: bool = True  #: on /orthosis/joint_states (every ``publish_every``-th new sample); events always


def percentile(values, q: float) -> float:
    """The q-th percentile (0..100) by linear interpolation; nan for no values."""
    v = sorted(values)
    if not v:
        return math.nan
    k = (len(v) - 1) * q / 100.0
    lo = math.floor(k)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


class DriverCore:
    """Host side of the link. Not thread-safe: the node serialises calls with a lock."""

    def __init__(self, cfg: DriverConfig, link: UdpEndpoint | None = None) -> None:
        self.cfg = cfg
        self.link = link or UdpEndpoint(
            (cfg.host_address, cfg.host_port),
            (cfg.board_address, cfg.board_port),
            expect="sensor",
            allow_non_loopback=cfg.allow_non_loopback,
        )
        self.safety = SafetySupervisor(cfg)
        self.switches = FootSwitches(cfg.debounce_s)
        self._seq = 0
        self._sent_at: OrderedDict[int, float] = OrderedDict()
        self._last_echo: int | None = None
        self._last_send_t = -math.inf
        self.rtt_s: deque[float] = deque(maxlen=cfg.latency_window)
        self.command_age_s: deque[float] = deque(maxlen=cfg.latency_window)
        self.max_abs_sent = 0.0
        self.commands_sent = 0
        self.heartbeats_sent = 0
        self.board_mode: Mode | None = None
        self.board_faults = 0
        self.board_status = 0
        self._restarts_seen = 0
        self._q_new = 0
        self._q_lost = 0
        self._n_new = 0
        self.link_quality = math.nan

    # ---- sending -------------------------------------------------------------------
    def _send(self, now: float, heartbeat: bool) -> None:
        out = self.safety.output(now)
        self._seq = seq_next(self._seq) or 1  # 0 means "no command" in the echo
        frame = CommandFrame(
            seq=self._seq,
            mode=out.mode,
            torque_nm=out.torque_nm,
            valid_ms=min(out.valid_ms, 0xFFFF),
            host_time_us=int(now * 1e6) & 0xFFFFFFFFFFFFFFFF,
            flags=int(CommandFlag.HEARTBEAT) if heartbeat else 0,
        )
        self.link.send(encode_command(frame))
        self._sent_at[self._seq] = now
        while len(self._sent_at) > 512:
            self._sent_at.popitem(last=False)
        self._last_send_t = now
        self.max_abs_sent = max(self.max_abs_sent, abs(out.torque_nm))
        self.commands_sent += 1
        self.heartbeats_sent += int(heartbeat)

    # ---- board side ----------------------------------------------------------------
    def wait(self, timeout: float) -> None:
        """Block until a datagram is waiting or ``timeout`` s have passed."""
        self.link.wait(timeout)

    def poll(self, clock: Callable[[], float]) -> tuple[list[Sample], bool]:
        """Drain the socket. Returns the new samples and whether a fault was newly latched.

        A newly latched fault sends a STOPPED frame at once, not at the next heartbeat.
        """
        samples: list[Sample] = []
        while (r := self.link.recv()) is not None:
            now = clock()
            if r.error is not None:
                if isinstance(r.error, CrcError):
                    self.safety.on_crc_error(now)
                continue
            f = r.frame
            assert isinstance(f, SensorFrame)
            verdict = self.safety.on_sensor(f, now)
            if verdict is not SensorVerdict.NEW:
                continue
            if self.safety.counters.board_restarts != self._restarts_seen:
                self._restarts_seen = self.safety.counters.board_restarts
                self.switches.reset()
                self._last_echo = None
            self._q_new += 1
            self.board_mode, self.board_faults, self.board_status = f.mode, f.faults, f.status
            if f.cmd_seq and f.cmd_seq != self._last_echo:
                self._last_echo = f.cmd_seq
                sent = self._sent_at.get(f.cmd_seq)
                if sent is not None:
                    self.rtt_s.append(max(0.0, now - sent - f.cmd_age_us * 1e-6))
            events = tuple(self.switches.update(now, f.heel_switch, f.toe_switch))
            self._n_new += 1
            samples.append(Sample(now, f, events, self._n_new % self.cfg.publish_every == 0))
        fault = self.safety.newly_latched()
        if fault:
            self._send(clock(), heartbeat=True)
        return samples, fault

    # ---- controller side -----------------------------------------------------------
    def command(self, torque_nm: float, stamp: float, now: float) -> CommandVerdict:
        """A controller command for the sample stamped ``stamp``: check it and send at once."""
        verdict = self.safety.on_command(torque_nm, stamp, now)
        if verdict is CommandVerdict.REJECTED:
            return verdict
        self.command_age_s.append(now - stamp)
        self._send(now, heartbeat=False)
        return verdict

    def reject(self) -> None:
        """A command message that was malformed before it got a torque (wrong joint, NaN stamp...)."""
        self.safety.counters.commands_rejected += 1

    def tick(self, now: float) -> bool:
        """Watchdog and heartbeat; returns whether a fault was newly latched."""
        self.safety.tick(now)
        fault = self.safety.newly_latched()
        if fault or now - self._last_send_t >= 1.0 / self.cfg.heartbeat_hz:
            self._send(now, heartbeat=True)
        return fault

    def stop(self, now: float) -> None:
        self.safety.stop(now)
        self.safety.newly_latched()
        self._send(now, heartbeat=True)

    def set_transparent(self, transparent: bool, now: float) -> None:
        """Operator: exactly zero torque (TRANSPARENT) whatever the controller sends, or back to assist."""
        self.safety.transparent = bool(transparent)
        self._send(now, heartbeat=True)

    def enable(self, now: float) -> tuple[bool, str]:
        ok, msg = self.safety.enable(now)
        self._send(now, heartbeat=True)
        return ok, msg

    # ---- diagnostics ---------------------------------------------------------------
    def diagnostics(self) -> tuple[int, str, dict[str, object]]:
        """(level, message, key/values) for /diagnostics; link quality over the last call's interval."""
        s = self.safety
        c = s.counters
        lost = c.frames_lost - self._q_lost
        new = self._q_new
        self.link_quality = new / (new + lost) if new + lost else math.nan
        self._q_new, self._q_lost = 0, c.frames_lost
        level, message, common = s.report()
        if level == OK and not math.isnan(self.link_quality) and self.link_quality < 0.95:
            level, message = WARN, f"link quality {self.link_quality:.1%}"
        elif level == WARN and common["state"] == "waiting":
            message = "no sensor frame from the board yet"
        malformed = self.link.malformed
        values: dict[str, object] = {
            **common,
            "link_quality": f"{self.link_quality:.4f}",
            "frames_lost": c.frames_lost,
            "frames_duplicate": c.frames_duplicate,
            "frames_late": c.frames_late,
            "crc_errors": c.crc_errors,
            "malformed": sum(malformed.values()),
            "malformed_by_kind": ",".join(f"{k}={v}" for k, v in sorted(malformed.items())) or "none",
            "foreign_datagrams": self.link.foreign,
            "board_restarts": c.board_restarts,
            "board_mode": self.board_mode.name if self.board_mode is not None else "unknown",
            "board_faults": repr(FaultFlag(self.board_faults)) if self.board_faults else "none",
            "commands_sent": self.commands_sent,
            "heartbeats_sent": self.heartbeats_sent,
            "max_abs_sent_torque_nm": f"{self.max_abs_sent:.4f}",
            "rtt_p50_ms": f"{percentile(self.rtt_s, 50) * 1e3:.3f}",
            "rtt_p99_ms": f"{percentile(self.rtt_s, 99) * 1e3:.3f}",
            "command_age_p50_ms": f"{percentile(self.command_age_s, 50) * 1e3:.3f}",
            "command_age_p99_ms": f"{percentile(self.command_age_s, 99) * 1e3:.3f}",
        }
        return level, message, values

    def close(self) -> None:
        self.link.close()
