"""The exit-code convention of every command (docs/cli.md), for the console scripts' ``main``.

0 = success; 1 = the run failed or its result is incomplete or damaged; 2 = usage or
configuration error, found before any work starts; 130 = stopped by SIGINT (Ctrl-C); 143 = stopped
by SIGTERM. Errors are one line on stderr: ``<command>: <file or thing>: <what is wrong>; <what was
expected>``. The ROS nodes follow it through ``gait_common.node_runtime.run_node`` (for a node a
SIGINT/SIGTERM is its normal, clean stop: 0).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from .config import ConfigError

__all__ = ["OK", "FAILED", "USAGE", "SIGINT_EXIT", "SIGTERM_EXIT", "ArgumentParser", "Failed", "run_main",
           "writable_folder"]

OK, FAILED, USAGE, SIGINT_EXIT, SIGTERM_EXIT = 0, 1, 2, 130, 143


class Failed(Exception):
    """The run failed or its result is incomplete (exit 1); the message names what."""


def writable_folder(path: str | os.PathLike[str], option: str = "--out") -> None:
    """Refuse an output folder that cannot be made or written (an existing file, a read-only or
    virtual filesystem) with a ConfigError, before any work starts; it creates nothing."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ConfigError(f"{option} {path}: exists and is not a folder; expected a folder to write into")
    probe = p
    while not probe.exists():  # the nearest existing ancestor must be a folder we may write in
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError(f"{option} {path}: {probe} is not a folder; expected a folder to write into")
    if not os.access(probe, os.W_OK | os.X_OK) or _virtual(probe):
        raise ConfigError(f"{option} {path}: {probe} is not writable; expected a folder to write into")


def _virtual(path: Path) -> bool:
    """/proc and /sys: writable to root, but no place for files."""
    parts = path.resolve().parts
    return len(parts) > 1 and parts[1] in ("proc", "sys")


class _Terminated(BaseException):
    """Raised in the main thread by SIGTERM, so ``finally`` blocks (worker pools) still run."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse with the convention's one-line error (``<prog>: <what>; see --help``, exit 2)."""

    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: {message}; see {self.prog} --help", file=sys.stderr)
        sys.exit(USAGE)


def run_main(prog: str, body: Callable[[], int | None]) -> int:
    """Run a command's body under the convention: ConfigError → 2, :class:`Failed` → 1,
    Ctrl-C → 130, SIGTERM → 143, each with one line on stderr; the body's own code otherwise."""

    def on_term(signum: int, frame: object) -> None:
        raise _Terminated()

    try:
        previous = signal.signal(signal.SIGTERM, on_term)
    except ValueError:  # not the main thread (a test calling main): leave SIGTERM alone
        previous = None
    try:
        code = body()
        return OK if code is None else int(code)
    except ConfigError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return USAGE
    except Failed as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return FAILED
    except KeyboardInterrupt:
        print(f"{prog}: interrupted (SIGINT); the output may be incomplete", file=sys.stderr)
        return SIGINT_EXIT
    except _Terminated:
        print(f"{prog}: stopped (SIGTERM); the output may be incomplete", file=sys.stderr)
        return SIGTERM_EXIT
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
