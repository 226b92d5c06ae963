"""Configuration of the driver and the board emulator (config/driver.yaml)."""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass

from gait_common.config import Config, ConfigError, param

__all__ = ["SafetyConfig", "DriverConfig", "EmulatorConfig", "check_address"]


def check_address(name: str, address: str, allow_non_loopback: bool) -> None:
    """Refuse anything but a loopback IPv4 address unless explicitly allowed.

    The workplace forbids UDP to any other address; a lab with a real board sets
    ``allow_non_loopback: true`` on purpose.
    """
    try:
        ip = ipaddress.ip_address(address)
    except ValueError:
        raise ConfigError(
            f"parameter '{name}' = {address!r}: expected a numeric IPv4 address such as 127.0.0.1"
        ) from None
    if ip.version != 4:
        raise ConfigError(f"parameter '{name}' = {address!r}: expected an IPv4 address")
    if not ip.is_loopback and not allow_non_loopback:
        raise ConfigError(
            f"parameter '{name}' = {address!r}: expected a loopback address (127.0.0.0/8); "
            "set allow_non_loopback: true to talk to a real board on another address"
        )


@dataclass(frozen=True)
class SafetyConfig(Config):
    """What a driver enforces whatever the controller sends: the rules of safety.SafetySupervisor.

    Shared by every driver node (the SAFE board's here, opensourceleg's in osl_orthosis_driver), so
    the limits have one declaration, one range and one meaning (gait_common.device_contract).
    """

    sample_rate_hz: float = param(
        400.0, lo=10.0, hi=2000.0, doc="board sample rate (the torque loop's, paper Sec. III-B)", unit="Hz"
    )
    publish_every: int = param(
        4, lo=1, hi=100,
        doc="publish every n-th new sample on /orthosis/joint_states: 4 = the paper's 100 Hz high-level loop "
            "from a 400 Hz board",
    )
    torque_limit_nm: float = param(
        10.0, lo=0.0, hi=30.0, lo_open=True, doc="|torque| never sent above this", unit="N·m"
    )
    torque_slew_nm_s: float = param(
        1000.0, lo=0.0, lo_open=True, doc="largest rate of change of the sent torque", unit="N·m/s"
    )
    command_deadline_s: float = param(
        0.02, lo=0.0, hi=1.0, lo_open=True, doc="a command whose stamp is older than this is answered with zero torque",
        unit="s",
    )
    command_watchdog_s: float = param(
        0.05, lo=0.0, hi=1.0, lo_open=True, doc="no command for this long: zero torque", unit="s"
    )
    sensor_timeout_s: float = param(
        0.1, lo=0.0, hi=5.0, lo_open=True, doc="no new sensor frame for this long: latched fault", unit="s"
    )
    max_consecutive_duplicates: int = param(
        8, lo=1, hi=10000, doc="this many duplicated sensor frames in a row: latched fault"
    )
    reorder_window: int = param(
        64, lo=1, hi=100000, doc="a sequence number further back than this is a board restart, not reordering"
    )
    crc_burst_count: int = param(8, lo=1, hi=100000, doc="this many CRC errors ...")
    crc_burst_window_s: float = param(0.1, lo=0.0, lo_open=True, doc="... within this window: latched fault", unit="s")
    angle_min_deg: float = param(-35.0, lo=-90.0, hi=90.0, doc="range of motion, plantarflexion end", unit="deg")
    angle_max_deg: float = param(30.0, lo=-90.0, hi=90.0, doc="range of motion, dorsiflexion end", unit="deg")
    debounce_s: float = param(0.01, lo=0.0, hi=0.5, doc="a foot switch must hold a new state this long", unit="s")
    start_enabled: bool = param(True, doc="enabled at start; false = wait for /orthosis/enable")
    transparent: bool = param(
        False,
        doc="start transparent: exactly zero torque whatever the controller sends "
            "(/orthosis/set_transparent changes it)",
    )
    diagnostics_hz: float = param(1.0, lo=0.1, hi=50.0, doc="rate of /diagnostics", unit="Hz")

    def check(self) -> None:
        if self.angle_min_deg >= self.angle_max_deg:
            raise ConfigError(
                f"parameters 'angle_min_deg' = {self.angle_min_deg} and 'angle_max_deg' = {self.angle_max_deg}: "
                "expected angle_min_deg < angle_max_deg"
            )
        if self.command_watchdog_s * 1000.0 > 0xFFFF:
            raise ConfigError("parameter 'command_watchdog_s': expected at most 65.535 s")


@dataclass(frozen=True)
class DriverConfig(SafetyConfig):
    """The SAFE board's driver: the safety rules plus the UDP link. Angles in degrees (a person's words)."""

    node_name = "orthosis_driver"

    host_address: str = param("127.0.0.1", doc="address the driver binds for sensor frames")
    host_port: int = param(47011, lo=1024, hi=65535, doc="port the driver binds for sensor frames")
    board_address: str = param("127.0.0.1", doc="address of the board; frames from elsewhere are dropped")
    board_port: int = param(
        47012, lo=1024, hi=65535, doc="port of the board (commands go there, sensor frames must come from it)"
    )
    allow_non_loopback: bool = param(False, doc="allow a board address outside 127.0.0.0/8 (real hardware only)")

    heartbeat_hz: float = param(100.0, lo=1.0, hi=1000.0, doc="rate of heartbeat / watchdog checks", unit="Hz")
    latency_window: int = param(2000, lo=10, hi=1000000, doc="samples kept for latency percentiles")

    def check(self) -> None:
        super().check()
        check_address("host_address", self.host_address, self.allow_non_loopback)
        check_address("board_address", self.board_address, self.allow_non_loopback)
        if (self.host_address, self.host_port) == (self.board_address, self.board_port):
            raise ConfigError(
                "parameters 'host_port' and 'board_port': expected different endpoints for host and board"
            )


@dataclass(frozen=True)
class EmulatorConfig(Config):
    """The emulated board: where it listens, where it streams, which plant, which faults to start with."""

    node_name = "board_emulator"

    host_address: str = param("127.0.0.1", doc="where sensor frames go (the driver)")
    host_port: int = param(47011, lo=1024, hi=65535)
    board_address: str = param("127.0.0.1", doc="address the emulator binds")
    board_port: int = param(47012, lo=1024, hi=65535)
    control_port: int = param(0, lo=0, hi=65535, doc="UDP control socket for fault injection on 127.0.0.1 (0 = none)")
    allow_non_loopback: bool = param(False, doc="bind/stream outside 127.0.0.0/8 (never in tests)")
    sample_rate_hz: float = param(400.0, lo=10.0, hi=2000.0, unit="Hz")
    plant: str = param(
        "auto", choices=("auto", "orthosis_sim", "standin"), doc="auto = orthosis_sim if importable, else the stand-in"
    )
    sim_params_file: str = param(
        "",
        doc="orthosis_sim parameter file for the Simulation plant ('' = its defaults; relative to the file that "
            "names it)",
    )
    seed: int = param(0, lo=0, hi=2**31 - 1, doc="plant and fault-injection seed (31-bit, as orthosis_sim's)")
    walking: bool = param(True, doc="the simulated person walks from the start (and until a /session/plan arrives)")
    follow_plan: bool = param(
        False, doc="the simulated person walks or stands as /session/plan says, by wall-clock time (needs rclpy)"
    )
    torque_limit_nm: float = param(30.0, lo=0.0, lo_open=True, doc="the board's own hardware limit", unit="N·m")
    # initial fault injection (the control socket changes these at run time)
    loss: float = param(0.0, lo=0.0, hi=1.0, doc="probability a sensor frame is dropped")
    duplicate: float = param(0.0, lo=0.0, hi=1.0, doc="probability a sensor frame is sent twice")
    reorder: float = param(0.0, lo=0.0, hi=1.0, doc="probability a sensor frame is held back and sent after the next")
    corrupt: float = param(0.0, lo=0.0, hi=1.0, doc="probability one byte of a sensor frame is flipped")
    delay_s: float = param(0.0, lo=0.0, hi=1.0, doc="added one-way delay of sensor frames", unit="s")

    def check(self) -> None:
        check_address("host_address", self.host_address, self.allow_non_loopback)
        check_address("board_address", self.board_address, self.allow_non_loopback)
