"""Console script ``board_emulator``: the emulated board as a plain process (no rclpy).

Accepts the same command line as a node started by ./run_session.sh
(``--ros-args --params-file config/driver.yaml -p seed:=3``) and, for tests and
people, ``--<parameter> VALUE`` for every EmulatorConfig field
(``--loss 0.2 --control-port 47013``).
"""

from __future__ import annotations

import signal
import sys
from pathlib import Path
from typing import Any

import yaml

from gait_common.config import ConfigError
from gait_common.params import NodeParams, load_params_file, read_params_file, ros_arguments
from gait_common.realtime import apply_rt_priority

from .config import EmulatorConfig

#: what the emulator reads (checked by ./run_session.sh before any process starts)
PARAMETERS = NodeParams("board_emulator", ((EmulatorConfig, ""),), file_keys=("sim_params_file",))

USAGE = """usage: board_emulator [--params-file FILE] [--<parameter> VALUE ...] \
[--ros-args --params-file FILE -p name:=value ...]

The emulated SAFE orthosis board: speaks the driver's UDP protocol on 127.0.0.1,
backed by the orthosis_sim plant (or the built-in stand-in), with fault injection
(PROTOCOL.md, "Emulator control socket").

parameters (section 'board_emulator' of the parameter file):
"""


def _usage() -> str:
    lines = [USAGE]
    for name, meta in EmulatorConfig.describe().items():
        lines.append(
            f"  --{name.replace('_', '-'):<22} {meta['doc']} (default {meta['default']!r}, {meta['range_text']})"
        )
    return "\n".join(lines) + "\n"


def _value(text: str) -> Any:
    """A command-line value read as YAML, like ``-p name:=value`` in ROS 2."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def parse_args(argv: list[str]) -> EmulatorConfig:
    """Build the EmulatorConfig from files and overrides; raises ConfigError naming the problem.

    The ROS arguments (``--ros-args --params-file F -p name:=value``) are read as a node's are
    (gait_common.params.ros_arguments); before them, the emulator's own ``--name value`` options."""
    own = argv[:argv.index("--ros-args")] if "--ros-args" in argv else list(argv)
    ros_files, ros_values = ros_arguments(argv)
    files, overrides = _own_options(own)
    files += ros_files      # in command-line order: the ROS arguments come last, and win
    overrides.update(ros_values)
    values = _file_values(files)
    # ROS-wide parameters a launcher may pass to every process are not the emulator's business
    overrides.pop("use_sim_time", None)
    values.update(overrides)
    for k in ("loss", "duplicate", "reorder", "corrupt", "delay_s", "torque_limit_nm", "sample_rate_hz"):
        if isinstance(values.get(k), int) and not isinstance(values.get(k), bool) and k in overrides:
            values[k] = float(values[k])  # a command-line 0 means 0.0
    return EmulatorConfig.from_mapping(values, source="board_emulator arguments")


def _own_options(own: list[str]) -> tuple[list[str], dict[str, Any]]:
    """The emulator's own ``--name value`` / ``--name=value`` options and ``--params-file F``."""
    files: list[str] = []
    overrides: dict[str, Any] = {}
    names = set(EmulatorConfig.describe())
    i = 0
    while i < len(own):
        a = own[i]
        if a == "--":
            i += 1
            continue
        if not a.startswith("--"):
            raise ConfigError(f"unexpected argument '{a}' (see --help)")
        if a == "--params-file":  # a plain process: its files also without --ros-args
            if i + 1 >= len(own):
                raise ConfigError("--params-file: expected a file name")
            files.append(own[i + 1])
            i += 2
            continue
        key = a[2:].replace("-", "_")
        if "=" in key:
            key, v = key.split("=", 1)
            i += 1
        else:
            if i + 1 >= len(own):
                raise ConfigError(f"{a}: expected a value")
            v = own[i + 1]
            i += 2
        if key not in names:
            raise ConfigError(f"unknown option '--{key}'; board_emulator accepts: {', '.join(sorted(names))}")
        overrides[key] = _value(v)
    return files, overrides


def _file_values(files: list[str]) -> dict[str, Any]:
    """The emulator's section of each file in order. Like a ROS 2 node: a parameter file without
    this node's section contributes nothing (./run_session.sh adds a session overlay after
    config/driver.yaml); but at least one of the files given must have it, so a misspelt section
    is not silently ignored."""
    values: dict[str, Any] = {}
    missing: list[str] = []
    for f in files:
        read_params_file(f)  # missing, malformed, wrong shape: one line naming the file
        try:
            section = load_params_file(f, EmulatorConfig.node_name)
            sim = section.get("sim_params_file")
            if isinstance(sim, str) and sim and not Path(sim).is_absolute():
                section["sim_params_file"] = str(Path(f).resolve().parent / sim)  # next to the file naming it
            values.update(section)
        except ConfigError as exc:
            if "has no section for node" not in str(exc):
                raise
            missing.append(str(exc))
    if files and len(missing) == len(files):
        raise ConfigError(missing[0])
    return values


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if "-h" in argv or "--help" in argv:
        print(_usage())
        return 0
    follower = None
    try:
        apply_rt_priority()  # run_session.sh --rt-priority: the board stand-in is on the control path
        cfg = parse_args(argv)
        if cfg.sim_params_file and cfg.plant != "standin":
            try:  # before any thread starts: a bad file is one line, exit 2
                read_params_file(cfg.sim_params_file)
            except ConfigError as exc:
                raise ConfigError(f"parameter 'sim_params_file': {exc}") from None
        from .emulator import BoardEmulator

        if cfg.follow_plan:
            from .emulator_plan import PlanFollower

            follower = PlanFollower(["board_emulator"])  # its own options are not ROS arguments
        emu = BoardEmulator(cfg, walking_at=follower.walking_at if follower else None)
    except (ConfigError, RuntimeError) as exc:
        # The plan follower's rclpy thread must end before the interpreter does (else
        # "terminate called without an active exception" and SIGABRT).
        if follower is not None:
            follower.close()
        print(f"board_emulator: error: {exc}", file=sys.stderr, flush=True)
        return 2

    def _stop(*_: Any) -> None:
        emu.stop()

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    print(
        f"board_emulator: board {cfg.board_address}:{emu.link.local[1]} -> host {cfg.host_address}:{cfg.host_port}, "
        f"control port {cfg.control_port or 'none'}, plant {emu.plant_name}, {cfg.sample_rate_hz:g} Hz",
        flush=True,
    )
    try:
        emu.run()
    finally:
        emu.close()
        if follower is not None:
            follower.close()
    s = emu.stats
    print(f"board_emulator: stopped after {s.samples} samples, {s.frames_sent} frames sent, "
          f"{s.commands_received} commands received", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
