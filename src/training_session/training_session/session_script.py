"""What ``./run_session.sh`` does besides starting and watching nodes, in Python (no rclpy).

The shell script keeps one start line per node and the process supervision; everything else is
here, so that it is checked by the same Config classes the nodes use and tested without a shell:

- ``prepare``: the script's options checked (``--seed`` against the simulator's declared range,
  ``--profile`` against the session manager's choices), the session's folders, the overlay
  parameter file written with a YAML library (:func:`overlay_sections`), and the preflight of every
  node's parameter files in process (:func:`gait_common.params.check_session`). It prints the
  session's settings as shell assignments for the script to ``eval``.
- ``analyze``: the analysis of the bag and the script's exit code for it (docs/reliability.md).

tests/graph and tests/reliability build their overlays with :func:`overlay_sections` too, and
``launch/session.launch.py`` starts :func:`session_nodes`.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import shlex
import shutil
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from gait_common.config import Config, ConfigError
from gait_common.params import NodeParams, check_session
from orthosis_sim.config import SimNodeConfig

from .protocol import PROFILES, SessionConfig

__all__ = ["SessionNode", "NODES", "SessionOptions", "session_nodes", "overlay_sections", "write_overlay",
           "preflight", "prepare", "main"]

PROG = "run_session"
PLANTS = ("sim", "driver", "osl")
MODES = ("lockstep", "realtime")
RT_PRIORITY_MAX = 98  # SCHED_FIFO 1..98 (gait_common.realtime)


@dataclass(frozen=True)
class SessionNode:
    """One node of the session: how it is started and which parameters it reads."""

    node: str        #: its node name (the section of its parameter file and of the overlay)
    package: str
    executable: str
    schema: str      #: the module whose PARAMETERS the node declares
    params_file: str  #: its parameter file in the config folder
    plant: str = ""  #: the --plant it belongs to ("" = every session)
    rt: bool = False  #: on the control path: --rt-priority applies
    view: bool = False  #: started with --view only


#: Every node ./run_session.sh may start, in start order (the plant first, the recorder late).
NODES: tuple[SessionNode, ...] = (
    SessionNode("orthosis_sim", "orthosis_sim", "orthosis_sim_node", "orthosis_sim.sim_node", "orthosis_sim.yaml",
                plant="sim", rt=True),
    SessionNode("osl_driver", "osl_orthosis_driver", "osl_driver", "osl_orthosis_driver.osl_node", "osl_driver.yaml",
                plant="osl", rt=True),
    SessionNode("board_emulator", "safe_orthosis_driver", "board_emulator", "safe_orthosis_driver.emulator_main",
                "driver.yaml", plant="driver", rt=True),
    SessionNode("orthosis_driver", "safe_orthosis_driver", "orthosis_driver", "safe_orthosis_driver.driver_node",
                "driver.yaml", plant="driver", rt=True),
    SessionNode("phase_estimator", "gait_phase", "phase_estimator", "gait_phase.phase_estimator_node",
                "gait_phase.yaml", rt=True),
    SessionNode("impedance_controller", "pi2aan_controller", "impedance_controller",
                "pi2aan_controller.impedance_node", "pi2aan.yaml", rt=True),
    SessionNode("pi2aan_learner", "pi2aan_controller", "pi2aan_learner", "pi2aan_controller.learner_node",
                "pi2aan.yaml"),
    SessionNode("session_recorder", "session_bag", "session_recorder", "session_bag.recorder_node", "session.yaml"),
    SessionNode("session_manager", "training_session", "session_manager", "training_session.session_manager_node",
                "session.yaml"),
    SessionNode("session_view", "session_view", "session_view", "session_view.view_node", "view.yaml", view=True),
)

#: the controller's torque limit must not exceed the plant's (checked where both nodes run)
AT_MOST = (("impedance_controller.tau_max_nm", "orthosis_sim.torque_limit_nm"),
           ("impedance_controller.tau_max_nm", "orthosis_driver.torque_limit_nm"),
           ("impedance_controller.tau_max_nm", "osl_driver.torque_limit_nm"))


def session_nodes(plant: str = "sim", view: bool = False) -> list[SessionNode]:
    """The nodes of a session on ``plant``, in start order."""
    return [n for n in NODES if n.plant in ("", plant) and (view or not n.view)]


@dataclass(frozen=True)
class SessionOptions:
    """./run_session.sh's options, checked."""

    profile: str = "short"
    seed: int = 1
    plant: str = "sim"
    mode: str = "lockstep"
    out: Path = Path("bag")  #: the bag directory (its .logs and .results folders sit beside it)
    config: Path = Path("config")
    rt_priority: int = 0
    view: bool = False

    @property
    def lockstep(self) -> bool:
        return self.mode == "lockstep"

    @property
    def logs(self) -> Path:
        return Path(f"{self.out}.logs")

    @property
    def overlay(self) -> Path:
        return self.logs / "session_overrides.yaml"


def _field(cls: type[Config], name: str) -> dict[str, Any]:
    return cls.describe()[name]


def _nonnegative_int(text: str, hi: int) -> int | None:
    """``"007"`` → 7 (as the nodes read it); None for anything but digits up to ``hi``."""
    if not text.isascii() or not text.isdigit() or len(text) > len(str(hi)) or int(text) > hi:
        return None
    return int(text)


def check_options(profile: str, seed: str, plant: str, mode: str, rt: str) -> tuple[str, int, str, str, int]:
    """The options' values as the nodes take them; ConfigError names the option and what is allowed."""
    if profile not in PROFILES or profile not in _field(SessionConfig, "profile")["choices"]:
        raise ConfigError(f"--profile must be {' or '.join(PROFILES)}, not '{profile}'")
    seed_hi = int(_field(SimNodeConfig, "seed")["hi"])  # the simulator's seed is a 31-bit integer
    seed_n = _nonnegative_int(seed, seed_hi)
    if seed_n is None:
        raise ConfigError(f"--seed must be a non-negative integer up to {seed_hi}, not '{seed}'")
    if plant not in PLANTS:
        raise ConfigError(f"--plant must be sim, driver or osl, not '{plant}'")
    if mode not in MODES:
        raise ConfigError(f"--mode must be lockstep or realtime, not '{mode}'")
    rt_n = _nonnegative_int(rt, 999)
    if rt_n is None or rt_n > RT_PRIORITY_MAX:
        raise ConfigError(f"--rt-priority must be 0 (off) or a SCHED_FIFO priority 1..{RT_PRIORITY_MAX}, not '{rt}'")
    return profile, seed_n, plant, mode, rt_n


def overlay_sections(opts: SessionOptions) -> dict[str, dict[str, Any]]:
    """Node name → the session's own parameters, given after each node's file.

    rcl lets a node's section in a later file win, whereas ``-p name:=value`` sits under ``/**`` and
    loses to the node's own section of config/*.yaml. The lock-step graph: the simulator waits for
    its five subscribers and for the plan, and never runs more than ``max_follower_lag_s`` ahead of
    the recorder; the phase estimator and the impedance act on sample stamps (no /clock callback
    per sample: DESIGN.md, Time); the session manager ends the session once the recorder has the
    last sample.
    """
    sim_time = opts.lockstep
    return {
        "orthosis_sim": {"lockstep": opts.lockstep, "seed": opts.seed, "wait_for_plan": True,
                         "min_subscribers": 5, "followers": ["session_recorder"]},
        "phase_estimator": {"use_sim_time": False},
        "impedance_controller": {"use_sim_time": False, "wait_for_policy": opts.lockstep},
        "pi2aan_learner": {"use_sim_time": sim_time, "seed": opts.seed},
        "session_recorder": {"use_sim_time": sim_time, "output_dir": str(opts.out.parent),
                             "session_name": opts.out.name},
        "session_manager": {"use_sim_time": sim_time, "profile": opts.profile, "followers": ["session_recorder"]},
        "orthosis_driver": {"use_sim_time": False},
        "board_emulator": {"seed": opts.seed, "follow_plan": True},
        # the view draws beta_l, beta_u, M and mu as the learner reads them
        "session_view": {"learner_params": f"{opts.config / 'pi2aan.yaml'},{opts.overlay}"},
        # --plant osl: the simulated actuator's person follows the plan
        "osl_driver": {"use_sim_time": False, "seed": opts.seed, "follow_plan": True},
    }


def write_overlay(path: Path, sections: dict[str, dict[str, Any]]) -> Path:
    """A ROS 2 parameter file of node sections (``node: {ros__parameters: {...}}``)."""
    path.write_text(yaml.safe_dump({node: {"ros__parameters": p} for node, p in sections.items()}, sort_keys=False))
    return path


def _schema(node: SessionNode) -> NodeParams:
    schema = importlib.import_module(node.schema).PARAMETERS
    return schema if schema.node == node.node else dataclasses.replace(schema, node=node.node)


def preflight(opts: SessionOptions) -> None:
    """Every parameter file of every node of the session (and the overlay) read and checked before
    any process starts: missing, malformed, unknown or misspelt keys, values out of range, and the
    controller's tau_max against the plant's torque limit. Raises ConfigError."""
    started = session_nodes(opts.plant, opts.view)
    nodes = [(_schema(n), [str(opts.config / n.params_file), str(opts.overlay)]) for n in started]
    others = {n.node for n in NODES} - {n.node for n in started}  # their sections of the overlay
    check_session(nodes, AT_MOST, sorted(others))


def _new_out(root: Path, out: str, profile: str, seed: int) -> Path:
    """The session's bag directory: ``--out`` if nothing of an earlier session is there, else a new
    name under bags/ (``-2``, ``-3`` for two sessions in one second)."""
    taken = [p for p in (Path(out), Path(f"{out}.logs"), Path(f"{out}.results")) if out and p.exists()]
    if out:
        if taken:
            raise ConfigError(f"--out {out}: {taken[0]} exists (an earlier session); expected a new name, nothing "
                              "of an earlier session is overwritten")
        return Path(out)
    name = f"session-{time.strftime('%Y%m%d-%H%M%S')}-{profile}-seed{seed}"
    path, n = root / "bags" / name, 2
    while any(Path(f"{path}{s}").exists() for s in ("", ".logs", ".results")):
        path, n = root / "bags" / f"{name}-{n}", n + 1
    return path


def _make_logs(out: Path) -> Path:
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        Path(f"{out}.logs").mkdir()
    except OSError:
        raise ConfigError(f"--out {out}: cannot create it here; expected a writable folder for the session") from None
    return out.parent.resolve() / out.name


class _Parser(argparse.ArgumentParser):
    """Errors as one line ``run_session: ...`` and exit 2 (docs/cli.md)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise ConfigError(message)


def _parser() -> argparse.ArgumentParser:
    ap = _Parser(prog=PROG, add_help=False)
    for opt, default, expected in (("--profile", "short", "short or paper"),
                                   ("--seed", "1", f"an integer in 0..{SimNodeConfig.describe()['seed']['hi']}"),
                                   ("--plant", "sim", "sim, driver or osl"),
                                   ("--mode", "lockstep", "lockstep or realtime"),
                                   ("--rt-priority", "0", "0 (off) or a SCHED_FIFO priority 1..98"),
                                   ("--out", "", "the bag directory of a new session"),
                                   ("--config", "", "a folder of parameter files")):
        ap.add_argument(opt, default=default, help=expected)
    ap.add_argument("--view", action="store_true", help="serve the live session view")
    ap.add_argument("--root", required=True, help="the workspace (bags/ and config/ are under it)")
    return ap


def parse_options(argv: Sequence[str]) -> tuple[SessionOptions, list[str]]:
    """The options checked; also the notes to print (a plant on the wall clock)."""
    expected = {a.option_strings[0]: a.help for a in _parser()._actions if a.option_strings}
    args = list(argv)
    for i, a in enumerate(args):  # an option's value, else one line (not argparse's usage text)
        value = args[i + 1] if i + 1 < len(args) else ""
        if a in expected and a != "--view" and (value == "" or value.startswith("--")):
            raise ConfigError(f"{a}: missing value; expected {expected[a]}")
        if a.startswith("--") and a.partition("=")[0] not in expected:
            raise ConfigError(f"unknown option '{a}'")
    ns = _parser().parse_args(args)
    profile, seed, plant, mode, rt = check_options(ns.profile, ns.seed, ns.plant, ns.mode, ns.rt_priority)
    notes = []
    if plant != "sim" and mode == "lockstep":
        # a board, an actuator (or their stand-ins) run on the wall clock: there is no lock-step with hardware
        notes.append(f"--plant {plant} runs in real time; using --mode realtime")
        mode = "realtime"
    root = Path(ns.root)
    config = Path(ns.config) if ns.config else root / "config"
    if not config.is_dir():
        raise ConfigError(f"--config: no folder '{ns.config}'")
    out = _new_out(root, ns.out.rstrip("/") or ns.out, profile, seed)
    return SessionOptions(profile, seed, plant, mode, out, config.resolve(), rt, ns.view), notes


def prepare(argv: Sequence[str]) -> tuple[SessionOptions, list[str]]:
    """Options checked, the session's folders made, the overlay written, the preflight passed."""
    opts, notes = parse_options(argv)
    opts = dataclasses.replace(opts, out=_make_logs(opts.out))
    write_overlay(opts.overlay, overlay_sections(opts))
    try:
        preflight(opts)
    except ConfigError:
        shutil.rmtree(opts.logs, ignore_errors=True)  # made above, for this session only: nothing was started
        raise
    return opts, notes


def shell_assignments(opts: SessionOptions, notes: Sequence[str] = ()) -> str:
    """The settings the script reads, as ``name=value`` lines for its ``eval`` (and ``echo`` lines
    for the notes: the script's stdout is where a user reads them)."""
    values = {"profile": opts.profile, "seed": opts.seed, "plant": opts.plant, "mode": opts.mode,
              "out": opts.out, "logs": opts.logs, "cfg": opts.config, "rt": opts.rt_priority,
              "view": int(opts.view), "overlay": opts.overlay}
    lines = [f"echo {shlex.quote(f'{PROG}: {note}')}" for note in notes]
    lines += [f"{k}={shlex.quote(str(v))}" for k, v in values.items()]
    return "".join(line + "\n" for line in lines)


def analyze(out: Path, status: int) -> int:
    """The analysis of the session's bag; the script's exit code (a partial session is 1)."""
    exe = shutil.which("pi2aan-analyze")
    if exe is None:
        print(f"{PROG}: bag: {out}; no analysis (pi2aan-analyze is not installed)", flush=True)
        return status
    if status != 0 and not out.is_dir():
        print(f"{PROG}: partial session: no bag was written ({out})", file=sys.stderr, flush=True)
        return status
    arc = subprocess.run([exe, str(out), "--out", f"{out}.results"], check=False).returncode
    print(f"{PROG}: bag: {out}", flush=True)
    if arc <= 1:
        print(f"{PROG}: results: {out}.results (report.md, summary.json, figures)", flush=True)
    if status != 0 or arc == 1:
        print(f"{PROG}: partial session: the bag does not hold the whole protocol (see above); exit 1",
              file=sys.stderr, flush=True)
        return 1
    if arc != 0:
        print(f"{PROG}: {out}: the analysis failed (see above); exit 1", file=sys.stderr, flush=True)
        return 1
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m training_session.session_script prepare --root DIR [options]`` or ``analyze BAG STATUS``."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args[:1] == ["analyze"] and len(args) == 3:
        return analyze(Path(args[1]), int(args[2]))
    if args[:1] != ["prepare"]:
        print(f"{PROG}: expected 'prepare --root DIR [options]' or 'analyze BAG STATUS'", file=sys.stderr)
        return 2
    try:
        opts, notes = prepare(args[1:])
    except ConfigError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr, flush=True)
        return 2
    sys.stdout.write(shell_assignments(opts, notes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
