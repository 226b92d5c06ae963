"""Issue 19's table, rows 1–5, 7, 8 and 10: every bad input refused in one line (exit 2) before any
work starts, or handled safely, by the real executables and ./run_session.sh."""

from __future__ import annotations

import json
import os
import random
import socket
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from reliability_utils import CONFIG, report, run_script, tiny_config
from rostest_utils import DDS_TIMEOUT, executable, free_udp_ports

pytestmark = pytest.mark.slow

#: every executable that reads a parameter file, and the file it reads
EXECUTABLES = {
    "orthosis_sim_node": "orthosis_sim.yaml",
    "phase_estimator": "gait_phase.yaml",
    "impedance_controller": "pi2aan.yaml",
    "pi2aan_learner": "pi2aan.yaml",
    "session_recorder": "session.yaml",
    "session_manager": "session.yaml",
    "orthosis_driver": "driver.yaml",
    "board_emulator": "driver.yaml",
}
BAD_FILES = {
    "malformed": ("impedance_controller:\n  ros__parameters: {tau_max_nm: [5.0\n", "not valid YAML at line"),
    "list": ("- 1\n- 2\n", "the file holds list; expected a mapping of node names"),
    "missing": (None, "no such parameter file"),
}


def one_line_refusal(r: subprocess.CompletedProcess, *needles: str) -> str:
    err = r.stderr.strip()
    assert r.returncode == 2, (r.returncode, r.stdout[-2000:], r.stderr[-2000:])
    assert "Traceback" not in r.stderr and "terminate called" not in r.stderr, r.stderr
    lines = [line for line in err.splitlines() if "error" in line or any(n in line for n in needles)]
    assert len(lines) == 1, err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def start_exe(exe: str, params: Path, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([executable(exe), "--ros-args", "--params-file", str(params)], capture_output=True,
                          text=True, timeout=timeout, env=dict(os.environ))


@pytest.mark.parametrize("kind", sorted(BAD_FILES))
def test_row1_a_bad_params_file_for_every_node_is_one_line_and_exit_2(tmp_path, kind):
    text, needle = BAD_FILES[kind]
    bad = tmp_path / "bad.yaml"
    if text is not None:
        bad.write_text(text)
    worst = 0.0
    for exe in EXECUTABLES:
        t0 = time.monotonic()
        r = start_exe(exe, bad)
        worst = max(worst, time.monotonic() - t0)
        line = one_line_refusal(r, str(bad), needle)
        assert line.startswith(f"{exe}: error: "), line
    report("1", f"{kind} params file for each of the {len(EXECUTABLES)} executables",
           "one line naming the file, exit 2", f"8/8 one line, exit 2; slowest refusal {worst:.1f} s",
           worst_s=round(worst, 2))


def test_row1_run_session_starts_no_node_on_a_bad_file(tmp_path):
    for kind, (text, needle) in BAD_FILES.items():
        cfg = tiny_config(tmp_path / kind)
        if text is None:
            (cfg / "gait_phase.yaml").unlink()
        else:
            (cfg / "gait_phase.yaml").write_text(text)
        out = tmp_path / kind / "bag"
        r = run_script("--config", str(cfg), "--out", str(out))
        line = one_line_refusal(r, "gait_phase.yaml", needle)
        assert line.startswith("run_session: ") and "started" not in r.stdout, r.stdout
        assert not any((tmp_path / kind).glob("bag*")), "a refused session left files behind"
    report("1", "malformed / list / missing file given to run_session.sh", "refused before any node starts",
           "3/3 refused, exit 2, no node started, nothing written")


def test_row2_a_misspelt_key_is_refused_by_the_node_and_by_the_script(tmp_path):
    cfg = tiny_config(tmp_path)
    text = (cfg / "pi2aan.yaml").read_text().replace("tau_max_nm: 5.0", "tau_maxx_nm: 99.0")
    assert "tau_maxx_nm" in text
    (cfg / "pi2aan.yaml").write_text(text)
    r = start_exe("impedance_controller", cfg / "pi2aan.yaml")
    one_line_refusal(r, "unknown parameter 'tau_maxx_nm'", "did you mean 'tau_max_nm'?", "(impedance_controller)")
    r = run_script("--config", str(cfg), "--out", str(tmp_path / "bag"))
    one_line_refusal(r, "pi2aan.yaml (impedance_controller): unknown parameter 'tau_maxx_nm'; did you mean "
                        "'tau_max_nm'?")
    assert "started" not in r.stdout
    # the emulator (no rclpy) and a -p override too
    emu = tmp_path / "emu.yaml"
    emu.write_text(yaml.safe_dump({"board_emulator": {"ros__parameters": {"torque_limit_mn": 3.0}}}))
    one_line_refusal(start_exe("board_emulator", emu), "torque_limit_mn", "did you mean 'torque_limit_nm'?")
    r = subprocess.run([executable("session_manager"), "--ros-args", "--params-file", str(CONFIG / "session.yaml"),
                        "-p", "profil:=short"], capture_output=True, text=True, timeout=60, env=dict(os.environ))
    one_line_refusal(r, "-p profil", "did you mean 'profile'?")
    report("2", "tau_maxx_nm: 99.0 under impedance_controller (node alone, and run_session.sh); "
           "torque_limit_mn (emulator); -p profil:=short", "one line with a did-you-mean, exit 2",
           "4/4 refused, exit 2")


@pytest.mark.parametrize("args", [
    ("--seed", "99999999999999999999999"), ("--seed", "2147483648"), ("--seed", "-1"),
    ("--plant",), ("--out",), ("--seed",), ("--plant", "--out", "x"), ("--config",),
])
def test_rows3_and_10_bad_options_are_one_line_and_exit_2(tmp_path, args):
    r = run_script(*args, timeout=60)
    line = one_line_refusal(r, "run_session: ")
    assert "unbound variable" not in r.stderr and "started" not in r.stdout
    if args[0] == "--seed" and len(args) > 1:
        assert "up to 2147483647" in line and not list((Path(__file__).parents[2] / "bags").glob(f"*seed{args[1]}*"))
    elif len(args) == 1 or args[1].startswith("--"):
        assert f"{args[0]}: missing value" in line, line


def test_rows3_and_10_report():
    """The table's rows 3 and 10 (the parametrized test above checks each input)."""
    r = run_script("--seed", "99999999999999999999999", timeout=60)
    assert r.returncode == 2
    report("3", "--seed 99999999999999999999999", "refused (the simulator's seed is 31-bit)",
           f"exit {r.returncode}: {r.stderr.strip()}")
    r = run_script("--plant", timeout=60)
    report("10", "--plant / --out / --seed / --config without a value", "one line, exit 2",
           f"exit {r.returncode}: {r.stderr.strip()}")


def test_row4_tau_max_above_the_plant_limit_is_refused(tmp_path):
    def edit(data):
        data["pi2aan.yaml"]["impedance_controller"]["ros__parameters"]["tau_max_nm"] = 40.0

    cfg = tiny_config(tmp_path, edit)
    lines = []
    for plant, limit_of in (("sim", "orthosis_sim"), ("driver", "orthosis_driver")):
        r = run_script("--config", str(cfg), "--plant", plant, "--out", str(tmp_path / f"bag-{plant}"))
        lines.append(one_line_refusal(r, "tau_max_nm = 40.0 is above", f"{limit_of}'s torque_limit_nm = 10.0"))
        assert "started" not in r.stdout
    report("4", "tau_max_nm: 40.0 (sim, and --plant driver)", "refused: above the plant's torque limit",
           "2/2 refused, exit 2; the simulator saturates at torque_limit_nm (10 N·m) in any case")


def test_row5_out_naming_an_earlier_session_overwrites_nothing(tmp_path):
    earlier = tmp_path / "session"
    (earlier).mkdir()
    (earlier / "metadata.yaml").write_text("earlier bag\n")
    (tmp_path / "session.logs").mkdir()
    (tmp_path / "session.logs" / "session_overrides.yaml").write_text("earlier overrides\n")
    (tmp_path / "session.logs" / "session_manager.log").write_text("earlier log\n")
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    cfg = tiny_config(tmp_path / "c")
    for out in (earlier, Path(str(earlier) + "/")):
        r = run_script("--config", str(cfg), "--out", str(out))
        one_line_refusal(r, "exists (an earlier session)", "nothing of an earlier session is overwritten")
        assert "started" not in r.stdout
    # only the logs of an earlier session left (its bag moved away): still refused
    (earlier / "metadata.yaml").unlink()
    earlier.rmdir()
    r = run_script("--config", str(cfg), "--out", str(earlier))
    one_line_refusal(r, "session.logs exists")
    after = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file() and "/c/" not in str(p)}
    assert {p: b for p, b in before.items() if p.exists()} == after
    report("5", "--out naming an earlier session (its bag, or only its .logs/)",
           "refused; nothing of the earlier session changes", "3/3 refused, exit 2; every earlier file byte-identical")


# ---- the emulator -------------------------------------------------------------------------------
def test_row7_emulator_with_a_missing_sim_params_file_is_one_line_and_a_clean_exit(tmp_path):
    params = tmp_path / "driver.yaml"
    data = yaml.safe_load((CONFIG / "driver.yaml").read_text())
    data["board_emulator"]["ros__parameters"]["sim_params_file"] = "nope.yaml"
    params.write_text(yaml.safe_dump(data))
    r = start_exe("board_emulator", params)
    one_line_refusal(r, "sim_params_file", "nope.yaml", "no such parameter file")
    assert r.returncode == 2  # not 134 (SIGABRT)
    # the preflight of run_session.sh refuses it before anything starts
    cfg = tiny_config(tmp_path / "c")
    (cfg / "driver.yaml").write_text(yaml.safe_dump(data))
    r = run_script("--config", str(cfg), "--plant", "driver", "--out", str(tmp_path / "bag"))
    one_line_refusal(r, "sim_params_file", "nope.yaml")
    assert "started" not in r.stdout
    report("7", "board_emulator with sim_params_file: nope.yaml (alone, and in run_session.sh --plant driver)",
           "one error line, clean exit", "exit 2, one line, no SIGABRT; the script starts nothing")


def control(sock: socket.socket, port: int, payload: bytes, timeout: float = DDS_TIMEOUT) -> dict:
    """Send a datagram to the control port; resend until a reply comes (the emulator may be starved)."""
    deadline = time.monotonic() + timeout
    while True:
        sock.sendto(payload, ("127.0.0.1", port))
        sock.settimeout(1.0)
        try:
            data, _ = sock.recvfrom(1 << 20)
            return json.loads(data)
        except TimeoutError:
            if time.monotonic() > deadline:
                raise AssertionError(f"no reply from the emulator's control port {port}") from None


HOSTILE = [b'{"set": null}', b'"abc"', b"[1,2]", b'{"set": {"fault_flags": 70000}}', b'{"set": {"fault_flags": -1}}',
           b'{"set": "abc"}', b'{"set": [1, 2]}', b'{"set": {"flood": 1e9}}', b'{"set": {"loss": "x"}}',
           b'{"set": {"silent": 1}}', b'{"restart": "yes"}', b'{"bogus": 1}', b"\xff\xfe", b"", b"{" * 5000,
           b'{"set": {"delay_s": 1e308}}', b'{"set": {"angle_offset_deg": NaN}}', b"null", b"1e999"]


def test_row8_any_control_datagram_is_refused_and_counted_never_fatal(procs):
    host, board, ctrl = free_udp_ports(3)
    proc = procs.start("board_emulator", "--host-port", str(host), "--board-port", str(board),
                       "--control-port", str(ctrl), "--plant", "standin")
    rng = random.Random(19)
    fuzz = [bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 300))) for _ in range(300)]
    fuzz += [json.dumps({"set": {rng.choice(["loss", "flood", "fault_flags", "silent", "stuck", "delay_s"]):
                                 rng.choice([None, -1, 2**40, "x", [1], {"a": 1}, 1e300])}}).encode()
             for _ in range(300)]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        first = control(s, ctrl, b"{}")
        assert first["ok"]
        refused = 0
        for payload in HOSTILE + fuzz:
            r = control(s, ctrl, payload)
            if not r["ok"]:
                refused += 1
                assert r["error"], payload
            assert proc.poll() is None, (payload, procs.output(proc))
        last = control(s, ctrl, b"{}")
    assert last["ok"] and proc.poll() is None
    hostile_refused = last["stats"]["control_rejected"]
    assert hostile_refused == refused == len(HOSTILE) + len(fuzz), (hostile_refused, refused)
    assert last["faults"]["fault_flags"] == 0 and last["faults"]["flood"] == 0  # nothing hostile applied
    frames = last["stats"]["frames_sent"]
    assert frames > first["stats"]["frames_sent"], "the emulator stopped streaming"
    report("8", f"{len(HOSTILE)} hostile + {len(fuzz)} random control datagrams at the running emulator",
           "each dropped with a reply and counted, the emulator never exits",
           f"{refused} refused and counted (control_rejected = {hostile_refused}), 0 applied, still streaming "
           f"({frames} frames)", refused=refused)
