"""./run_session.sh shows its progress: a line per walking bout, and a live status on a terminal only.

A whole session on a shortened profile (a copy of config/ with a short `short` profile), once with
stdout a log file (bout lines among the script's own, no carriage return) and once with stdout a
terminal (a pseudo-terminal: the status line rewritten in place with simulated time, bout, J, mode).
"""

from __future__ import annotations

import os
import pty
import select
import shutil
import subprocess
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow

PROFILE = dict(bsln_s=20.0, break_s=5.0, training_s=40.0, n_training=1, pt_delays_s=[5.0], pt_s=10.0,
               ramp_s=5.0, bsln_window_s=15.0, training_window_frac=0.9, pt_window_s=8.0)
WALKING = ["BSLN", "T-1", "PT-1"]


def short_config(tmp: Path) -> Path:
    cfg = tmp / "config"
    shutil.copytree(ROOT / "config", cfg)
    data = yaml.safe_load((cfg / "session.yaml").read_text())
    data["session_manager"]["ros__parameters"]["short"] = PROFILE
    (cfg / "session.yaml").write_text(yaml.safe_dump(data))
    return cfg


def bout_lines(text: str) -> list[str]:
    return [ln for ln in text.replace("\r", "\n").splitlines() if ln.startswith("session: ") and " done: " in ln]


def test_output_to_a_log_file_has_a_line_per_bout_and_no_carriage_return(tmp_path):
    """stdout a regular file opened as `> log` does (no O_APPEND), shared by the script and the
    session manager: every line of both, in order, none overwritten."""
    log = tmp_path / "log"
    with open(log, "w") as fh:
        r = subprocess.run([str(ROOT / "run_session.sh"), "--config", str(short_config(tmp_path)),
                            "--out", str(tmp_path / "bag")], stdout=fh, stderr=subprocess.PIPE, text=True, timeout=900)
    out = log.read_text()
    assert r.returncode == 0, out + r.stderr
    assert "\r" not in out
    lines = bout_lines(out)
    assert [ln.split()[1] for ln in lines] == WALKING, out
    assert "strides" in lines[0] and "last J" in lines[1] and "intervention" in lines[1], lines
    assert out.index("started training_session/session_manager") < out.index(lines[0]) < out.index(
        "run_session: session finished") < out.index("bag(s) analysed"), out


def test_on_a_terminal_a_live_status_line(tmp_path):
    master, slave = pty.openpty()
    proc = subprocess.Popen([str(ROOT / "run_session.sh"), "--config", str(short_config(tmp_path)),
                             "--out", str(tmp_path / "bag")], stdin=subprocess.DEVNULL, stdout=slave,
                            stderr=subprocess.PIPE, start_new_session=True)
    os.close(slave)
    chunks: list[bytes] = []
    deadline = time.monotonic() + 900
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 1.0)
            if ready:
                try:
                    data = os.read(master, 65536)
                except OSError:  # the terminal closed: every writer has exited
                    break
                if not data:
                    break
                chunks.append(data)
            elif proc.poll() is not None:
                break
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(master)
    text = b"".join(chunks).decode(errors="replace")
    assert proc.returncode == 0, text + proc.stderr.read().decode(errors="replace")
    statuses = [s for s in text.split("\r") if s.startswith("session: t = ")]
    assert len(statuses) > 10, text[-2000:]
    in_t1 = [s for s in statuses if "| T-1 | J " in s and ("intervention" in s or "compliance" in s)]
    assert in_t1, statuses
    assert [ln.split()[1] for ln in bout_lines(text)] == WALKING
