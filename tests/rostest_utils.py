"""Helpers for topic-level tests: node processes and deadline-based waiting.

Never a fixed sleep: every wait polls a condition until a deadline and fails with
a message saying what did not happen.
"""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

VENV_BIN = Path(sys.executable).parent


def executable(name: str) -> str:
    """Path of a console script of the workspace (as ./run_session.sh starts it)."""
    path = VENV_BIN / name
    if not path.exists():
        raise FileNotFoundError(f"executable '{name}' is not installed in {VENV_BIN}")
    return str(path)


_LOG_SEQ = itertools.count()


class ProcessGroup:
    """Node processes started by one test; stop_all() ends them all."""

    def __init__(self) -> None:
        self.procs: list[tuple[str, subprocess.Popen, Path]] = []

    def start(self, name: str, *args: str, env: dict[str, str] | None = None,
              log_dir: Path | None = None) -> subprocess.Popen:
        log_dir = log_dir or Path(os.environ.get("ROS_LOG_DIR", "/tmp"))
        log_dir.mkdir(parents=True, exist_ok=True)
        # numbered per test process, not per group: the next test's group must not overwrite the log of
        # a node that failed the one before (ROS_LOG_DIR is shared by every test of the session)
        log = log_dir / f"{name}-{next(_LOG_SEQ)}.log"
        fh = open(log, "wb")
        proc = subprocess.Popen(
            [executable(name), *args],
            stdout=fh,
            stderr=subprocess.STDOUT,
            env={**os.environ, **(env or {})},
            start_new_session=True,
        )
        fh.close()
        self.procs.append((name, proc, log))
        return proc

    def output(self, proc: subprocess.Popen) -> str:
        for _, p, log in self.procs:
            if p is proc:
                return log.read_text(errors="replace")
        raise KeyError("not a process of this group")

    def stop_all(self, timeout: float = 5.0) -> None:
        """SIGINT each process in start order (the plant first, as ./run_session.sh), SIGKILL stragglers."""
        for _, proc, _ in self.procs:
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
                try:
                    proc.wait(timeout)
                except subprocess.TimeoutExpired:
                    pass
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait(5)


#: Deadline for anything that waits on DDS (discovery, matching, a reply) or on a process (start,
#: exit). Generous on purpose: on a loaded 2-core machine a node's start and its discovery take
#: seconds, and a lost discovery packet is repaired only at the next heartbeat. A passing test never
#: waits this long; it only bounds how long a failing one takes to say what did not happen.
DDS_TIMEOUT = 60.0


def handshake(send: Callable[[int], None], answered: Callable[[], bool], what: str,
              spin: Callable[[], None], timeout: float = DDS_TIMEOUT, every: float = 0.5) -> int:
    """Call ``send(i)`` (i = 0, 1, ...) every ``every`` s until ``answered()``; return how many were sent.

    Matching is per side: that the test's writer matched the node's reader says nothing about the
    node's writer having matched the test's reader, and a volatile writer never delivers what it
    published before it matched a reader (Fast DDS sends that reader a GAP over its whole history).
    A single request sent right after matching may so be answered into the void. A request that is
    answered proves the whole round trip matched; resending until one is answered is the wait.
    """
    deadline = time.monotonic() + timeout
    sent = 0
    while True:
        send(sent)
        sent += 1
        next_send = time.monotonic() + every
        while time.monotonic() < next_send:
            spin()
            if answered():
                return sent
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:.1f} s ({sent} sent) waiting for {what}")


def try_lock(path: Path):
    """The file at ``path`` opened and exclusively flocked, or None if another process holds it (or it
    cannot be opened). The kernel drops the lock when the holder ends, even on SIGKILL."""
    import fcntl

    try:
        fh = open(path, "a+")
    except OSError:
        return None
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        return None
    return fh


def free_udp_ports(n: int) -> list[int]:
    """n distinct UDP ports on 127.0.0.1 that are free now and that nothing else will take before the
    caller's process binds them.

    A port from bind(("127.0.0.1", 0)) comes from the ephemeral range, where any socket of any
    process (every DDS participant opens several) may be given it again between our release and the
    node process's bind, a second or more later on a loaded machine. Ports above the ephemeral range
    (``net.ipv4.ip_local_port_range``) are only ever taken by an explicit bind; each one handed out
    here is also reserved by an flock held until this process ends, so that parallel test sessions
    never pick the same one. Falls back to bind(0) when no port lies above the range.
    """
    import random
    import socket

    try:
        hi = int(Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[1])
    except (OSError, ValueError, IndexError):
        hi = 65535
    ports: list[int] = []
    candidates = list(range(hi + 1, 65536))
    random.shuffle(candidates)
    lock_dir = Path(os.environ.get("TMPDIR", "/tmp")) / "pi2aan-test-locks"
    lock_dir.mkdir(exist_ok=True)
    for port in candidates:
        if len(ports) == n:
            break
        fh = try_lock(lock_dir / f"udp-{port}.lock")
        if fh is None:
            continue
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                fh.close()
                continue
        _PORT_LOCKS.append(fh)
        ports.append(port)
    if len(ports) < n:  # no room above the ephemeral range: free now, as good as it gets
        from contextlib import ExitStack

        with ExitStack() as stack:
            socks = [
                stack.enter_context(socket.socket(socket.AF_INET, socket.SOCK_DGRAM)) for _ in range(n - len(ports))
            ]
            for s in socks:
                s.bind(("127.0.0.1", 0))
            ports += [s.getsockname()[1] for s in socks]
    return ports


_PORT_LOCKS: list = []  # reservations of free_udp_ports, released when this process ends


def wait_until(cond: Callable[[], bool], timeout: float, what: str, spin: Callable[[], None] | None = None) -> None:
    """Poll ``cond`` (spinning ``spin`` in between) until true or raise AssertionError naming ``what``."""
    deadline = time.monotonic() + timeout
    while True:
        if spin is not None:
            spin()
        if cond():
            return
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:.1f} s waiting for {what}")
        if spin is None:
            time.sleep(0.01)


def params_overlay(path: Path, sections: dict[str, dict]) -> Path:
    """Write a ROS 2 parameter file with node-specific overrides.

    Pass it as a second ``--params-file``: rcl lets a node's own section in a later file win,
    whereas a ``-p name:=value`` override sits under ``/**`` and loses to the node's section of
    the first file.
    """
    import yaml

    path.write_text(yaml.safe_dump({node: {"ros__parameters": params} for node, params in sections.items()}))
    return path


def session_overlay(path: Path, out: Path, seed: int, changes: dict[str, dict] | None = None, ns: str = "",
                    config: Path | None = None) -> Path:
    """The overlay ./run_session.sh gives its lock-step nodes (training_session.session_script), with a
    test's ``changes`` per node on top; ``ns``: sections keyed ``/<ns>/<node>`` for a namespaced graph."""
    from training_session.session_script import SessionOptions, overlay_sections

    opts = SessionOptions(profile="short", seed=seed, out=out, config=config or Path(__file__).parents[1] / "config")
    sections = overlay_sections(opts)
    for node, values in (changes or {}).items():
        sections.setdefault(node, {}).update(values)
    return params_overlay(path, {(f"/{ns}/{node}" if ns else node): p for node, p in sections.items()})
