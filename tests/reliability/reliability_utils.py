"""Helpers of the fault-table tests: ./run_session.sh on a tiny protocol, and the table's rows.

Each test reports what it injected, what had to happen and what it measured with :func:`report`:
one ``RELIABILITY | ...`` line on stdout (``pytest -s`` shows it) and, with
``PI2AAN_RELIABILITY_OUT=FILE``, one JSON line appended to FILE. docs/reliability.md's table is
made from those lines.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

import yaml

from gait_common.contract import JOINT_STATES_TOPIC, STATE_TOPIC

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"

#: ~86 s of session time (~25 s of wall time in lock-step): BSLN, T-1, T-2, PT-1, PT-2
TINY_PROFILE = dict(bsln_s=20.0, break_s=3.0, training_s=20.0, n_training=2, pt_delays_s=[3.0, 12.0], pt_s=8.0,
                    ramp_s=3.0, bsln_window_s=15.0, training_window_frac=0.9, pt_window_s=5.0)


def report(row: str, injected: str, required: str, measured: str, **figures) -> None:
    line = f"RELIABILITY | {row} | {injected} | {required} | {measured}"
    print(line, flush=True)
    out = os.environ.get("PI2AAN_RELIABILITY_OUT")
    if out:
        with open(out, "a") as fh:
            fh.write(json.dumps({"row": row, "injected": injected, "required": required, "measured": measured,
                                 **figures}) + "\n")


def tiny_config(tmp: Path, edit=None) -> Path:
    """A copy of config/ whose short profile is TINY_PROFILE; ``edit(dict of file → data)`` may change it."""
    cfg = tmp / "config"
    shutil.copytree(CONFIG, cfg)
    data = {p.name: yaml.safe_load(p.read_text()) for p in cfg.glob("*.yaml")}
    data["session.yaml"]["session_manager"]["ros__parameters"]["short"] = dict(TINY_PROFILE)
    if edit is not None:
        edit(data)
    for name, d in data.items():
        (cfg / name).write_text(yaml.safe_dump(d))
    return cfg


def run_script(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([str(ROOT / "run_session.sh"), *args], capture_output=True, text=True, timeout=timeout,
                          env=dict(os.environ))


class Session:
    """./run_session.sh as a background process whose output is read as it comes."""

    def __init__(self, *args: str) -> None:
        self.proc = subprocess.Popen([str(ROOT / "run_session.sh"), *args], stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, env=dict(os.environ),
                                     start_new_session=True)
        self.lines: list[tuple[float, str]] = []
        self.pids: dict[str, int] = {}
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append((time.monotonic(), line.rstrip("\n")))
            m = re.match(r"run_session: started \S+/(\S+) \(pid (\d+)\)", line)
            if m:
                self.pids[m.group(1)] = int(m.group(2))

    @property
    def text(self) -> str:
        return "\n".join(line for _, line in self.lines)

    def when(self, pattern: str) -> float | None:
        """Monotonic time of the first output line matching ``pattern``."""
        return next((t for t, line in self.lines if re.search(pattern, line)), None)

    def wait_log(self, log: Path, pattern: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if log.exists() and re.search(pattern, log.read_text(errors="replace")):
                return
            if self.proc.poll() is not None:
                raise AssertionError(f"run_session.sh ended ({self.proc.returncode}) before {pattern!r} in {log}:\n"
                                     f"{self.text}")
            time.sleep(0.05)
        raise AssertionError(f"timed out after {timeout} s waiting for {pattern!r} in {log}:\n{self.text}")

    def wait(self, timeout: float = 120) -> int:
        rc = self.proc.wait(timeout)
        self._reader.join(10)
        return rc

    def alive(self) -> list[str]:
        out = []
        for name, pid in self.pids.items():
            try:
                os.kill(pid, 0)
                out.append(name)
            except ProcessLookupError:
                pass
        return out

    def close(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(10)
        for pid in self.pids.values():
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def last_joint_stamp(bag: Path) -> float:
    """The last /orthosis/joint_states header stamp in a bag [s] (any bag, with or without a target)."""
    import struct

    from session_bag.reader import open_bag

    last = float("-inf")
    with open_bag(bag) as reader:
        for _, _, _, data in reader.raw([JOINT_STATES_TOPIC]):
            sec, nsec = struct.unpack_from("<iI", data, 4)
            last = max(last, sec + nsec * 1e-9)
    return last


def session_states(bag: Path) -> list[str]:
    """The /session/state messages of a bag, in order."""
    from session_bag.reader import open_bag

    with open_bag(bag) as reader:
        return [str(msg.data) for _, _, msg in reader.messages([STATE_TOPIC])]
