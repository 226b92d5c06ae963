"""./run_session.sh as a user runs it: options checked, a bad parameter reported by node name,
and no process left behind."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def run(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {**os.environ}
    return subprocess.run([str(ROOT / "run_session.sh"), *args], capture_output=True, text=True, timeout=timeout,
                          env=env)


def leftovers(marker: str) -> list[str]:
    out = subprocess.run(["pgrep", "-af", marker], capture_output=True, text=True).stdout
    return [line for line in out.splitlines() if "pgrep" not in line]


def test_help_and_bad_options():
    r = run("--help")
    assert r.returncode == 0 and "--profile short|paper" in r.stdout
    r = run("--profile", "long")
    assert r.returncode == 2 and "--profile must be short or paper, not 'long'" in r.stderr
    r = run("--seed", "x")
    assert r.returncode == 2 and "--seed must be a non-negative integer" in r.stderr
    r = run("--rt-priority", "99")
    assert r.returncode == 2 and "--rt-priority must be 0 (off) or a SCHED_FIFO priority 1..98, not '99'" in r.stderr
    assert "--rt-priority N" in run("--help").stdout
    assert "--view" in run("--help").stdout


def test_bad_parameter_stops_the_session_naming_node_and_parameter(tmp_path):
    cfg = tmp_path / "config"
    shutil.copytree(ROOT / "config", cfg)
    pi2 = yaml.safe_load((cfg / "pi2aan.yaml").read_text())
    pi2["impedance_controller"]["ros__parameters"]["tau_max_nm"] = -1.0
    (cfg / "pi2aan.yaml").write_text(yaml.safe_dump(pi2))
    out = tmp_path / "bag"
    r = run("--config", str(cfg), "--out", str(out))
    text = r.stdout + r.stderr
    # refused by the preflight, before any node starts (issue 19): one line naming file, node and key
    assert r.returncode == 2, text
    assert "started" not in r.stdout, text
    line = r.stderr.strip()
    assert line.count("\n") == 0 and line.startswith(f"run_session: {cfg / 'pi2aan.yaml'} (impedance_controller)")
    assert "tau_max_nm" in line and "(0.0, 50.0]" in line
    assert not out.exists() and not Path(f"{out}.logs").exists()
    assert leftovers(str(tmp_path)) == [], "processes left behind"
