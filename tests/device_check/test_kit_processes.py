"""pi2aan-device-check as a lab runs it: real driver processes, DDS on loopback, the kit's exit code and report.

Both backends pass (the SAFE driver with its board emulator, the opensourceleg driver with its
simulated actuator); a driver missing one safety rule is caught with a one-line reason. The suite
shares two cores with other runs, so the drivers get a looser command deadline and the kit looser
timing limits (--jitter-ms, --stamp-age-ms, --latency-ms): the figures are still measured and
reported, and the safety clauses (torque limit, slew, watchdog, NaN, stop/enable) are held as they are.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from rostest_utils import DDS_TIMEOUT, executable, free_udp_ports, params_overlay

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
pytestmark = pytest.mark.slow
LOADED = ["--jitter-ms", "100", "--stamp-age-ms", "1000", "--latency-ms", "300", "--rate-tolerance", "0.3",
          "--watchdog-margin-ms", "400", "--timeout", str(DDS_TIMEOUT)]
#: a loaded machine's command may be that old on arrival; the deadline rule has its own tests (safe_orthosis_driver)
LOOSE_DEADLINE = {"command_deadline_s": 0.3}


def kit(node: str, tmp_path: Path, *extra: str) -> tuple[subprocess.CompletedProcess, dict]:
    out = tmp_path / f"{node.strip('/').replace('/', '_')}.json"
    r = subprocess.run([executable("pi2aan-device-check"), "--driver-node", node, "--json", str(out), *LOADED,
                        *extra], capture_output=True, text=True, timeout=4 * DDS_TIMEOUT)
    return r, (json.loads(out.read_text()) if out.exists() else {})


def verdicts(report: dict) -> dict[str, bool]:
    return {c["name"]: c["passed"] for c in report["clauses"]}


def test_help_and_usage_errors():
    r = subprocess.run([executable("pi2aan-device-check"), "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "--driver-node NAME" in r.stdout
    r = subprocess.run([executable("pi2aan-device-check")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--driver-node" in r.stderr and r.stderr.count("\n") == 1
    r = subprocess.run([executable("pi2aan-device-check"), "--driver-node", "x", "--listen", "0"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--listen must be > 0, not 0.0" in r.stderr


def test_no_driver_is_a_failed_run_in_one_line():
    r = subprocess.run([executable("pi2aan-device-check"), "--driver-node", "nobody", "--timeout", "2"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1, r.stderr
    assert r.stderr.strip().startswith("pi2aan-device-check: /nobody: 0 samples on /orthosis/joint_states")
    assert r.stderr.strip().count("\n") == 0


def test_safe_driver_with_its_board_emulator_conforms(procs, tmp_path):
    host, board = free_udp_ports(2)
    ports = ["-p", f"host_port:={host}", "-p", f"board_port:={board}"]
    procs.start("board_emulator", "--params-file", str(CONFIG / "driver.yaml"), "--host-port", str(host),
                "--board-port", str(board), "--control-port", "0", "--follow-plan", "false")
    overlay = params_overlay(tmp_path / "ov.yaml", {"orthosis_driver": LOOSE_DEADLINE})
    procs.start("orthosis_driver", "--ros-args", "--params-file", str(CONFIG / "driver.yaml"), *ports,
                "--params-file", str(overlay))
    r, report = kit("orthosis_driver", tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert all(verdicts(report).values()) and len(report["clauses"]) == 11
    assert "11 of 11 clauses pass: the driver conforms" in r.stdout


def test_opensourceleg_driver_on_its_simulated_actuator_conforms(procs, tmp_path):
    # under a namespace, as a second orthosis would run: the kit follows the node's namespace. A namespaced
    # node reads only sections keyed by its full name (DESIGN.md, Namespaces): config/osl_driver.yaml's, re-keyed
    own = yaml.safe_load((CONFIG / "osl_driver.yaml").read_text())["osl_driver"]["ros__parameters"]
    own |= {"sim_params_file": str(CONFIG / "orthosis_sim.yaml"), **LOOSE_DEADLINE}
    overlay = params_overlay(tmp_path / "left.yaml", {"/left/osl_driver": own})
    procs.start("osl_driver", "--ros-args", "--params-file", str(overlay), "-r", "__ns:=/left")
    r, report = kit("/left/osl_driver", tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert all(verdicts(report).values()), r.stdout
    assert "pi2aan-device-check: /left/osl_driver" in r.stdout


@pytest.mark.parametrize("flaw, clause, reason", [
    ("no_clamp", "torque_limit", "> torque_limit_nm 10 N·m under 1e+09 N·m commands: no torque clamp"),
    ("no_watchdog", "watchdog", "after commands stopped"),
])
def test_a_broken_driver_is_caught_with_a_one_line_reason(tmp_path, flaw, clause, reason):
    proc = subprocess.Popen([sys.executable, str(Path(__file__).with_name("broken_driver.py")), "--flaw", flaw],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        r, report = kit("broken_driver", tmp_path, "--no-fault-report")
    finally:
        proc.terminate()
        proc.wait(30)
    assert r.returncode == 1, r.stdout + r.stderr
    failed = {c["name"]: c["reason"] for c in report["clauses"] if not c["passed"]}
    assert clause in failed, r.stdout
    assert reason in failed[clause] and "\n" not in failed[clause]
    assert f"FAIL  {clause}" in r.stdout and clause in r.stdout.splitlines()[-1].split("failed: ")[1].split(", ")
