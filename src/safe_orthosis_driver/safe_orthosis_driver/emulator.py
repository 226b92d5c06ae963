"""The emulated real-time board: the protocol on loopback, backed by a plant (no rclpy).

It behaves like the myRIO of the paper (Sec. III-B) as far as the host can tell:
streams a sensor frame every sample, applies the latest valid command frame
until its ``valid_ms`` runs out (then zero torque, status COMMAND_TIMEOUT),
clips to its own hardware limit, and accepts commands only from the configured
host. On top, a fault injector (:class:`Faults`) mangles its output stream:
loss, duplication, reordering, corruption, delay, silence, a flood, a stuck
(repeating) stream, a restart, an out-of-range angle, fault flags. Faults are
set from the command line, from the control socket (JSON over UDP on
127.0.0.1, see PROTOCOL.md) or, in-process, on ``emulator.faults``.
"""

from __future__ import annotations

import json
import math
import random
import select
import socket
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from typing import Any, ClassVar

from gait_common.config import ConfigError

from .config import EmulatorConfig, check_address
from .link import UdpEndpoint
from .wire_format import (
    CommandFrame,
    Mode,
    SensorFrame,
    StatusFlag,
    encode_sensor,
    seq_diff,
    seq_next,
)

__all__ = ["Faults", "BoardEmulator", "make_plant", "EmulatorStats"]


@dataclass
class Faults:
    """What the injector does to the sensor stream (changed at run time, read every sample)."""

    loss: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    corrupt: float = 0.0
    delay_s: float = 0.0
    silent: bool = False
    flood: int = 0  #: extra valid frames (new sequence numbers) per sample
    stuck: bool = False  #: resend the last frame's bytes instead of new samples
    angle_offset_deg: float = 0.0  #: added to the reported angle (out-of-range tests)
    fault_flags: int = 0  #: FaultFlag bits reported

    #: allowed values of the numeric faults (a datagram is untrusted: 70000 does not fit the frame's uint16)
    LIMITS: ClassVar[dict[str, tuple[float, float]]] = {
        "loss": (0.0, 1.0), "duplicate": (0.0, 1.0), "reorder": (0.0, 1.0), "corrupt": (0.0, 1.0),
        "delay_s": (0.0, 1.0), "flood": (0, 100), "angle_offset_deg": (-360.0, 360.0), "fault_flags": (0, 0xFFFF),
    }

    def update(self, values: Any) -> None:
        """Apply a control request's ``set``; all or nothing, ValueError naming the first bad entry."""
        if not isinstance(values, dict):
            raise ValueError(f"'set' = {values!r}: expected an object of fault names to values")
        names = {f.name for f in fields(self)}
        new: dict[str, Any] = {}
        for k, v in values.items():
            if k not in names:
                raise ValueError(f"unknown fault '{k}': expected one of {', '.join(sorted(names))}")
            current = getattr(self, k)
            lo, hi = self.LIMITS.get(k, (None, None))
            if isinstance(current, bool):
                if not isinstance(v, bool):
                    raise ValueError(f"fault '{k}' = {v!r}: expected true or false")
            elif isinstance(current, int):
                if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                    raise ValueError(f"fault '{k}' = {v!r}: expected an integer in [{lo}, {hi}]")
            else:
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise ValueError(f"fault '{k}' = {v!r}: expected a finite number in [{lo}, {hi}]")
                v = float(v)
                if not math.isfinite(v) or not lo <= v <= hi:
                    raise ValueError(f"fault '{k}' = {v}: expected a finite number in [{lo}, {hi}]")
            new[k] = v
        for k, v in new.items():
            setattr(self, k, v)


@dataclass
class EmulatorStats:
    frames_sent: int = 0
    samples: int = 0
    commands_received: int = 0
    commands_applied: int = 0
    commands_malformed: int = 0
    foreign_datagrams: int = 0
    control_rejected: int = 0  #: control datagrams refused (not JSON, not an object, bad fault values)
    max_abs_command_nm: float = 0.0  #: largest |torque| in any command frame received from the host
    max_abs_applied_nm: float = 0.0
    last_applied_nm: float = 0.0  #: the torque of the latest sample (0 when transparent or stopped)
    last_mode: str = "STOPPED"
    restarts: int = 0
    boot_id: int = 0
    overruns: int = 0
    walking: bool = False


def make_plant(kind: str, sample_rate_hz: float, seed: int, sim_params_file: str = ""):
    """The plant the board drives: orthosis_sim's Simulation, or the local stand-in.

    ``kind`` = "auto" takes orthosis_sim when it imports and constructs, else the stand-in.
    The Simulation runs at the board's sample rate with the smallest physics rate >= 1 kHz that
    is a multiple of it; the rest of its configuration comes from ``sim_params_file`` (section
    ``orthosis_sim``) when given, else its defaults. Returns (plant, name).
    """
    if kind in ("auto", "orthosis_sim"):
        try:
            from orthosis_sim.simulation import SimConfig, Simulation  # type: ignore[import-not-found]

            base = SimConfig.from_params_file(sim_params_file) if sim_params_file else SimConfig()
            physics = sample_rate_hz * math.ceil(1000.0 / sample_rate_hz - 1e-9)
            cfg = base.replace(sample_rate_hz=float(sample_rate_hz), physics_rate_hz=float(physics))
            return Simulation(cfg, subject=None, seed=seed), "orthosis_sim"
        except ConfigError:
            raise
        except Exception as exc:  # not importable, or broken: say so
            if kind == "orthosis_sim":
                raise RuntimeError(f"plant 'orthosis_sim' is not usable: {type(exc).__name__}: {exc}") from exc
    from .emulator_plant import StandinConfig, StandinPlant

    return StandinPlant(StandinConfig(sample_rate_hz=sample_rate_hz), seed=seed), "standin"


class BoardEmulator:
    """One emulated board. ``run()`` loops in real time until ``stop()``; usable from a thread."""

    def __init__(self, cfg: EmulatorConfig, plant=None, plant_name: str = "custom",
                 walking_at: Callable[[float], bool | None] | None = None) -> None:
        """``walking_at(wall_time_s)`` -> walking, or None for "no say" (keep the current state)."""
        self.cfg = cfg
        self.walking_at = walking_at
        if plant is None:
            plant, plant_name = make_plant(cfg.plant, cfg.sample_rate_hz, cfg.seed, cfg.sim_params_file)
        self.plant = plant
        self.plant_name = plant_name
        self.period = 1.0 / cfg.sample_rate_hz
        self.faults = Faults(cfg.loss, cfg.duplicate, cfg.reorder, cfg.corrupt, cfg.delay_s)
        self.stats = EmulatorStats()
        self.rng = random.Random(cfg.seed)
        self.link = UdpEndpoint(
            (cfg.board_address, cfg.board_port),
            (cfg.host_address, cfg.host_port),
            expect="command",
            allow_non_loopback=cfg.allow_non_loopback,
        )
        self.ctrl: socket.socket | None = None
        if cfg.control_port:
            self.ctrl = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.ctrl.bind(("127.0.0.1", cfg.control_port))
            self.ctrl.setblocking(False)
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._boot()
        self.walking = bool(cfg.walking)
        if hasattr(self.plant, "set_walking"):
            self.plant.set_walking(self.walking)
        self._sample = self.plant.sample()

    # ---- board state ---------------------------------------------------------------
    def _boot(self) -> None:
        old = self.stats.boot_id
        boot = self.rng.getrandbits(32)
        while boot == old:
            boot = self.rng.getrandbits(32)
        self.stats.boot_id = boot
        self.seq = 0
        self.t0 = time.monotonic()
        self.cmd: CommandFrame | None = None
        self.cmd_rx = 0.0
        self._held: bytes | None = None
        self._last_bytes: bytes | None = None
        self._delayed: deque[tuple[float, bytes]] = deque()

    def restart(self) -> None:
        """A board reboot: new boot id, sequence numbers from 0, command forgotten."""
        with self._lock:
            self.stats.restarts += 1
            self._boot()

    def _applied(self, now: float) -> tuple[float, Mode, int]:
        """Torque the board applies now, its mode and status bits."""
        c = self.cmd
        if c is None:
            return 0.0, Mode.STOPPED, int(StatusFlag.COMMAND_TIMEOUT)
        if now - self.cmd_rx > c.valid_ms * 1e-3:
            return 0.0, c.mode, int(StatusFlag.COMMAND_TIMEOUT)
        if c.mode != Mode.ASSIST:
            return 0.0, c.mode, 0
        lim = self.cfg.torque_limit_nm
        return min(lim, max(-lim, c.torque_nm)), c.mode, 0

    # ---- input ---------------------------------------------------------------------
    def _handle_commands(self) -> None:
        while (r := self.link.recv()) is not None:
            if r.frame is None:
                self.stats.commands_malformed += 1
                continue
            f = r.frame
            assert isinstance(f, CommandFrame)
            self.stats.commands_received += 1
            self.stats.max_abs_command_nm = max(self.stats.max_abs_command_nm, abs(f.torque_nm))
            if self.cmd is None or seq_diff(f.seq, self.cmd.seq) > 0 or abs(seq_diff(f.seq, self.cmd.seq)) > 1024:
                self.cmd, self.cmd_rx = f, time.monotonic()
                self.stats.commands_applied += 1
        self.stats.foreign_datagrams = self.link.foreign

    def _handle_control(self) -> None:
        assert self.ctrl is not None
        while True:
            try:
                data, addr = self.ctrl.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return
            reply: dict[str, Any]
            # Any datagram is untrusted: a bad one is refused in the reply and counted, never raised.
            try:
                req = json.loads(data.decode())
                if not isinstance(req, dict):
                    raise ValueError(f"expected a JSON object such as {{\"set\": {{\"loss\": 0.1}}}}, "
                                     f"not {type(req).__name__}")
                unknown = sorted(set(req) - {"set", "restart"})
                if unknown:
                    raise ValueError(f"unknown request key(s) {unknown}: expected 'set' and/or 'restart'")
                if "restart" in req and not isinstance(req["restart"], bool):
                    raise ValueError(f"'restart' = {req['restart']!r}: expected true or false")
                with self._lock:
                    if "set" in req:
                        self.faults.update(req["set"])
                if req.get("restart"):
                    self.restart()
                reply = {"ok": True}
            except (ValueError, TypeError, UnicodeDecodeError, RecursionError) as exc:
                self.stats.control_rejected += 1
                reply = {"ok": False, "error": str(exc)[:500]}
            reply["stats"] = asdict(self.stats)
            reply["faults"] = asdict(self.faults)
            reply["plant"] = self.plant_name
            try:
                self.ctrl.sendto(json.dumps(reply).encode(), addr)
            except (OSError, ValueError):
                pass

    # ---- output --------------------------------------------------------------------
    def _frame(self, now: float, mode: Mode, status: int) -> SensorFrame:
        s = self._sample
        f = self.faults
        if getattr(s, "walking", False):
            status |= int(StatusFlag.WALKING)
        self.seq = seq_next(self.seq)
        return SensorFrame(
            seq=self.seq,
            boot_id=self.stats.boot_id,
            t_board_us=max(0, int((now - self.t0) * 1e6)),
            angle_rad=float(s.angle_rad) + math.radians(f.angle_offset_deg),
            velocity_rad_s=float(s.velocity_rad_s),
            torque_nm=float(s.torque_nm),
            heel_switch=bool(s.heel_switch),
            toe_switch=bool(s.toe_switch),
            mode=mode,
            faults=int(f.fault_flags),
            status=status,
            cmd_seq=self.cmd.seq if self.cmd is not None else 0,
            cmd_age_us=max(0, int((now - self.cmd_rx) * 1e6)) if self.cmd is not None else 0,
        )

    def _emit(self, data: bytes, now: float) -> None:
        f = self.faults
        if f.corrupt and self.rng.random() < f.corrupt:
            b = bytearray(data)
            i = self.rng.randrange(8, len(b) - 4)  # a body byte: a CRC error, not a bad header
            b[i] ^= 1 << self.rng.randrange(8)
            data = bytes(b)
        if f.delay_s > 0.0:
            self._delayed.append((now + f.delay_s, data))
        else:
            self._send(data)

    def _send(self, data: bytes) -> None:
        self.link.send(data)
        self.stats.frames_sent += 1

    def _flush_delayed(self, now: float) -> None:
        while self._delayed and self._delayed[0][0] <= now:
            self._send(self._delayed.popleft()[1])

    def step_once(self, now: float) -> None:
        """One board sample: apply the command to the plant, stream the sample through the injector."""
        with self._lock:
            f = self.faults
            tau, mode, status = self._applied(now)
            if self.walking_at is not None:
                w = self.walking_at(time.time())
                if w is not None and bool(w) != self.walking and hasattr(self.plant, "set_walking"):
                    self.walking = bool(w)
                    self.plant.set_walking(self.walking)
            self.stats.walking = self.walking
            self.stats.max_abs_applied_nm = max(self.stats.max_abs_applied_nm, abs(tau))
            self.stats.last_applied_nm = float(tau)
            self.stats.last_mode = mode.name
            self._sample = self.plant.step(tau)
            self.stats.samples += 1
            if f.silent:
                return
            if f.stuck and self._last_bytes is not None:
                self._emit(self._last_bytes, now)
                return
            for _ in range(1 + max(0, f.flood)):
                data = encode_sensor(self._frame(now, mode, status))
                self._last_bytes = data
                if f.loss and self.rng.random() < f.loss:
                    continue
                copies = 2 if f.duplicate and self.rng.random() < f.duplicate else 1
                if f.reorder and self._held is None and self.rng.random() < f.reorder:
                    self._held = data  # goes out after the next frame
                    continue
                for _ in range(copies):
                    self._emit(data, now)
                if self._held is not None:
                    held, self._held = self._held, None
                    self._emit(held, now)

    def run(self, duration: float | None = None) -> None:
        """Real-time loop: a sample every period; commands and control handled as they arrive."""
        start = time.monotonic()
        next_t = start
        socks: list[Any] = [self.link.sock] + ([self.ctrl] if self.ctrl is not None else [])
        while not self._stop.is_set():
            now = time.monotonic()
            if duration is not None and now - start >= duration:
                break
            wake = next_t
            if self._delayed:
                wake = min(wake, self._delayed[0][0])
            if wake > now:
                r, _, _ = select.select(socks, [], [], min(wake - now, 0.05))
                if self.link.sock in r:
                    self._handle_commands()
                if self.ctrl is not None and self.ctrl in r:
                    self._handle_control()
                continue
            self._flush_delayed(now)
            if now >= next_t:
                self._handle_commands()
                self.step_once(now)
                next_t += self.period
                if now - next_t > 10 * self.period:  # fell far behind (machine busy): do not burst
                    self.stats.overruns += 1
                    next_t = now + self.period

    def stop(self) -> None:
        self._stop.set()

    def close(self) -> None:
        self.link.close()
        if self.ctrl is not None:
            self.ctrl.close()


def control(port: int, request: dict[str, Any], timeout: float = 2.0) -> dict[str, Any]:
    """Send one JSON request to an emulator's control socket on 127.0.0.1 and return its reply."""
    check_address("control address", "127.0.0.1", False)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(timeout)
        s.bind(("127.0.0.1", 0))
        s.sendto(json.dumps(request).encode(), ("127.0.0.1", port))
        data, _ = s.recvfrom(65536)
    return json.loads(data.decode())
