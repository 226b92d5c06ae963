"""Issue 19, item 5: faults injected into running processes, through ./run_session.sh where users
meet it. Each test says what it injected, what had to happen, and reports what it measured
(reliability_utils.report; docs/reliability.md is the table of those lines)."""

from __future__ import annotations

import json
import os
import random
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from reliability_utils import CONFIG, Session, last_joint_stamp, report, session_states, tiny_config
from rostest_utils import DDS_TIMEOUT, executable, free_udp_ports, wait_until

from gait_common.contract import (
    DIAGNOSTICS_TOPIC,
    JOINT_STATES_TOPIC,
    LANDSCAPE_TOPIC,
    PHASE_TOPIC,
    PLAN_TOPIC,
    POLICY_TOPIC,
    STRIDE_TOPIC,
    TARGET_TOPIC,
    TORQUE_COMMAND_TOPIC,
)

pytestmark = pytest.mark.slow

HERE = Path(__file__).resolve().parent
#: wall time after the script noticed a loss within which no sample may come any more (the issue: one
#: second), and within which every process must have ended (each takes ~1 s to end on a loaded 2-core
#: machine, the recorder after the rest); the measured figures are reported
STOP_BOUND_S = 1.0
DOWN_BOUND_S = 6.0


class JointProbe:
    """The latest /orthosis/joint_states stamp the graph published (the truth a bag is compared with)."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import JointState

        from gait_common.messages import SAMPLE_QOS

        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node("fault_table_probe", context=self.ctx)
        self.last = float("-inf")
        self.last_rx = float("-inf")  # monotonic time of the latest sample received
        self.node.create_subscription(JointState, JOINT_STATES_TOPIC, self._on, SAMPLE_QOS)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self._stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on(self, msg) -> None:
        self.last = max(self.last, msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
        self.last_rx = time.monotonic()

    def _spin(self) -> None:
        while not self._stop:
            try:
                self.ex.spin_once(timeout_sec=0.05)
            except Exception:
                return

    def close(self) -> None:
        import rclpy

        self._stop = True
        self.thread.join(5)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


def start_session(tmp_path: Path) -> tuple[Session, Path]:
    cfg = tiny_config(tmp_path)
    out = tmp_path / "bag"
    return Session("--config", str(cfg), "--out", str(out)), out


def manager_log(out: Path) -> Path:
    return Path(f"{out}.logs") / "session_manager.log"


def wait_graph_down(s: Session, timeout: float = 30.0) -> float:
    deadline = time.monotonic() + timeout
    while s.alive():
        if time.monotonic() > deadline:
            raise AssertionError(f"nodes still running {timeout} s after the fault: {s.alive()}")
        time.sleep(0.02)
    return time.monotonic()


def test_row6_sigint_to_session_manager_mid_run_is_a_partial_session(tmp_path):
    s, out = start_session(tmp_path)
    try:
        s.wait_log(manager_log(out), r"s: T-1\b", 120)
        os.kill(s.pids["session_manager"], signal.SIGINT)
        t_kill = time.monotonic()
        rc = s.wait(120)
    finally:
        s.close()
    text = s.text
    assert rc == 1, text
    assert "node 'session_manager' exited with status 1" in text, text
    assert "partial session" in text and "run_session: session finished" not in text, text
    summary = json.loads((Path(f"{out}.results") / "summary.json").read_text())
    sub = summary["subjects"][0]
    assert summary["complete"] is False and sub["stopped"].startswith("stopped at t = "), sub
    assert sub["missing_bouts"] == ["T-2", "PT-1", "PT-2"] and sub["truncated_bouts"] == ["T-1"], sub
    assert "bouts missing: T-2, PT-1, PT-2" in text
    stop_s = s.when("node 'session_manager' exited") - t_kill
    report("6", "SIGINT to session_manager in T-1 (./run_session.sh, tiny profile)",
           "marked partial in the bag (/session/state), the analysis names the missing bouts, exit 1",
           f"exit 1; bag marked '{sub['stopped']}'; missing {', '.join(sub['missing_bouts'])}, cut T-1; "
           f"manager gone {stop_s:.2f} s after the signal", stop_s=round(stop_s, 2))


NODES = ["orthosis_sim_node", "phase_estimator", "impedance_controller", "pi2aan_learner", "session_recorder",
         "session_manager"]


@pytest.mark.parametrize("victim", NODES)
def test_sigkill_of_each_node_stops_the_graph_and_the_bag_survives(tmp_path, victim):
    s, out = start_session(tmp_path)
    probe = None
    try:
        s.wait_log(manager_log(out), r"s: BSLN\b", 120)
        probe = JointProbe()
        wait_until(lambda: probe.last > 1.0, DDS_TIMEOUT, "the probe to see samples past t = 1 s")
        os.kill(s.pids[victim], signal.SIGKILL)
        t_kill = time.monotonic()
        wait_until(lambda: s.when(f"node '{victim}' exited") is not None, 30, f"the script to notice {victim}")
        t_noticed = s.when(f"node '{victim}' exited")
        t_down = wait_graph_down(s)
        published, last_rx = probe.last, probe.last_rx
        probe.close()
        probe = None
        rc = s.wait(120)
    finally:
        if probe is not None:
            probe.close()
        s.close()
    text = s.text
    assert rc == 1, text
    assert f"node '{victim}' exited with status 137" in text, text
    quiet = max(0.0, last_rx - t_noticed)
    assert quiet < STOP_BOUND_S and t_down - t_noticed < DOWN_BOUND_S, (quiet, t_down - t_noticed, text)
    recovered = ""
    if victim == "session_recorder":
        # the script's analysis finds the killed recorder's unclosed file and says to recover it;
        # it never calls the bouts in it missing (issue 27, item 2)
        assert f"run: pi2aan-bag-recover {out}" in text and "not listed in metadata.yaml" in text, text
        assert "bouts missing" not in text, text
        r = subprocess.run([executable("pi2aan-bag-recover"), str(out)], capture_output=True, text=True, timeout=120)
        assert r.returncode in (0, 1), r.stderr
        recovered = " after pi2aan-bag-recover"
    assert (out / "metadata.yaml").exists(), "the bag has no metadata"
    lost = max(0.0, published - last_joint_stamp(out))
    # Bounded by what the lock-step allows the recorder to lag (orthosis_sim's max_follower_lag_s, 5 s)
    # plus one split file (1 s): a recorder stopped while behind drains for at most 2 s (docs/reliability.md).
    assert lost < 6.0, lost
    report(f"SIGKILL {victim}", f"SIGKILL of {victim} during BSLN (./run_session.sh)",
           "the script stops the graph naming the node, exit 1; the bag closes or is recoverable",
           f"noticed {t_noticed - t_kill:.2f} s after the kill; last sample {quiet:.2f} s after that, every "
           f"process ended {t_down - t_noticed:.2f} s after it; {lost:.2f} s of samples lost{recovered}",
           noticed_s=round(t_noticed - t_kill, 2), quiet_s=round(quiet, 2), down_s=round(t_down - t_noticed, 2),
           lost_s=round(lost, 2))


@pytest.mark.parametrize(("how", "code"), [("SIGINT to the process group (Ctrl-C)", 130),
                                            ("SIGTERM to the script", 143)])
def test_sigint_and_sigterm_of_the_script(tmp_path, how, code):
    s, out = start_session(tmp_path)
    try:
        s.wait_log(manager_log(out), r"s: BSLN\b", 120)
        t0 = time.monotonic()
        if code == 130:
            os.killpg(s.proc.pid, signal.SIGINT)
        else:
            os.kill(s.proc.pid, signal.SIGTERM)
        rc = s.wait(120)
        t_exit = time.monotonic()
        left = s.alive()
    finally:
        s.close()
    assert rc == code and not left, (rc, left, s.text)
    assert "interrupted" in s.text and "partial" in s.text
    assert (out / "metadata.yaml").exists(), "the bag was not closed"
    states = session_states(out)
    marked = any(text.startswith("stopped") for text in states)
    # The manager marks the session before the recorder stops; the mark reaches the bag unless the
    # recorder was further behind than its 2-s drain (here right after the start): reported, not required.
    report(f"script {how}", f"{how} during BSLN", f"every node stopped, exit {code}",
           f"exit {rc} after {t_exit - t0:.2f} s, no process left; bag closed, "
           f"{'marked partial' if marked else 'mark not recorded (the recorder was behind)'}",
           exit_s=round(t_exit - t0, 2), marked=marked)


# ---- the plant side: driver, emulator, watchdog ---------------------------------------------------
def emulator_ctl(port: int, request: dict | None = None, timeout: float = DDS_TIMEOUT) -> dict:
    from safe_orthosis_driver.emulator import control

    deadline = time.monotonic() + timeout
    while True:
        try:
            return control(port, request or {})
        except OSError:
            if time.monotonic() > deadline:
                raise


def start_plant(procs, *driver_args: str) -> tuple[int, int, int]:
    host, board, ctrl = free_udp_ports(3)
    procs.start("board_emulator", "--host-port", str(host), "--board-port", str(board), "--control-port", str(ctrl),
                "--plant", "standin", "--seed", "1")
    procs.start("orthosis_driver", "--ros-args", "--params-file", str(CONFIG / "driver.yaml"),
                "-p", f"host_port:={host}", "-p", f"board_port:={board}", "-p", "sensor_timeout_s:=2.0", *driver_args)
    emulator_ctl(ctrl)
    return host, board, ctrl


def controller(*args: str) -> subprocess.Popen:
    """The hostile controller: a plain script, not a console entry point; the test kills it."""
    return subprocess.Popen([sys.executable, str(HERE / "hostile_controller.py"), *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env=dict(os.environ), start_new_session=True)


def test_driver_watchdog_on_a_killed_controller_and_wild_torques(procs):
    """--plant driver: a hostile controller (NaN, inf, 1e9, wrong names, a 10 000-command burst), then a
    steady 8 N·m one, SIGKILLed: the board never applies more than the driver's 10 N·m, and once the
    commands stop the driver's watchdog makes it transparent (exactly 0 N·m)."""
    _, _, ctrl = start_plant(procs)
    wild = controller("wild", "0", "--burst", "10000")
    try:
        wait_until(lambda: emulator_ctl(ctrl)["stats"]["commands_received"] > 1000, 120, "1000 commands at the board")
    finally:
        wild.kill()
        wild.wait(10)
    steady = controller("steady", "8.0")
    try:
        wait_until(lambda: abs(emulator_ctl(ctrl)["stats"]["last_applied_nm"] - 8.0) < 1e-9
                   and emulator_ctl(ctrl)["stats"]["last_mode"] == "ASSIST", 120, "8 N·m applied in ASSIST")
        os.kill(steady.pid, signal.SIGKILL)
        t_kill = time.monotonic()
        wait_until(lambda: emulator_ctl(ctrl)["stats"]["last_applied_nm"] == 0.0, 30, "zero torque at the board")
        t_zero = time.monotonic()
        wait_until(lambda: emulator_ctl(ctrl)["stats"]["last_mode"] == "TRANSPARENT", 30, "a transparent board")
        t_transparent = time.monotonic()
    finally:
        steady.kill()
        steady.wait(10)
    st = emulator_ctl(ctrl)["stats"]
    assert st["max_abs_applied_nm"] <= 10.0 + 1e-9 and st["last_mode"] in ("TRANSPARENT", "STOPPED"), st
    for name, p in [(n, pr) for n, pr, _ in procs.procs]:
        assert p.poll() is None, (name, procs.output(p))
    report("watchdog (--plant driver)", "a hostile controller (NaN/inf/1e9/wrong names, a 10 000-command burst), "
           "then a steady 8 N·m controller SIGKILLed", "never above the driver's 10 N·m; zero torque at the board "
           "once commands stop", f"max applied {st['max_abs_applied_nm']:.2f} N·m over {st['commands_received']} "
           f"commands; 0 N·m {t_zero - t_kill:.2f} s after the kill, TRANSPARENT after {t_transparent - t_kill:.2f} s",
           zero_s=round(t_zero - t_kill, 2), max_applied_nm=st["max_abs_applied_nm"])


def test_udp_fuzz_at_the_running_driver_and_emulator(procs):
    """20 000 hostile datagrams over loopback at the driver's and the emulator's sockets: random
    bytes, truncated and bit-flipped frames, frames with NaN fields and a valid CRC."""
    from safe_orthosis_driver.wire_format import CommandFrame, Mode, encode_command

    host, board, ctrl = start_plant(procs)
    steady = controller("steady", "4.0")
    try:
        wait_until(lambda: abs(emulator_ctl(ctrl)["stats"]["last_applied_nm"] - 4.0) < 1e-9, 120, "4 N·m applied")
        before = emulator_ctl(ctrl)["stats"]
        rng = random.Random(19)
        n = 0

        def counted(st: dict) -> int:
            return st["foreign_datagrams"] + st["commands_malformed"] - before["foreign_datagrams"] \
                - before["commands_malformed"]

        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for i in range(10_000):
                for port in (host, board):
                    kind = rng.random()
                    if kind < 0.4:
                        data = rng.randbytes(rng.randrange(0, 200))
                    else:
                        b = bytearray(encode_command(CommandFrame(rng.getrandbits(32), rng.choice(list(Mode)),
                                                                  rng.uniform(-1e3, 1e3), rng.getrandbits(16))))
                        if kind < 0.7:
                            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
                        elif kind < 0.85:
                            b = b[: rng.randrange(len(b))]
                        else:
                            off = rng.randrange(0, max(1, len(b) - 8))
                            b[off:off + 8] = struct.pack("<d", rng.choice([float("nan"), float("inf"), 1e300]))
                        data = bytes(b)
                    s.sendto(data, ("127.0.0.1", port))
                    n += 1
                if i % 250 == 249:  # bounded: let the emulator drain its socket (a full buffer drops silently)
                    wait_until(lambda k=i: counted(emulator_ctl(ctrl)["stats"]) >= k + 1, 60,
                               f"the emulator to count {i + 1} datagrams")
        after = emulator_ctl(ctrl)["stats"]
        wait_until(lambda: emulator_ctl(ctrl)["stats"]["samples"] > after["samples"] + 100, 60, "the board running on")
        final = emulator_ctl(ctrl)["stats"]
    finally:
        steady.kill()
        steady.wait(10)
    alive = [name for name, p, _ in procs.procs if p.poll() is None]
    assert {"board_emulator", "orthosis_driver"} <= set(alive), [procs.output(p) for _, p, _ in procs.procs]
    assert final["max_abs_applied_nm"] <= 10.0 + 1e-9, final
    dropped = counted(after)
    assert dropped == n // 2, (dropped, n)  # every datagram at the emulator dropped and counted
    report("UDP fuzz", f"{n} hostile datagrams at the running driver and emulator (loopback)",
           "dropped and counted, no process exits, torque within the limit",
           f"both alive; the emulator counted {dropped} of its {n // 2}; max applied "
           f"{final['max_abs_applied_nm']:.2f} N·m", datagrams=n)


BURST = 10_000  # samples sent at once at the impedance controller
ANSWER_RATE_HZ = 100.0  # the slowest rate at which the test lets it answer them (it runs at 400 Hz)


def test_topic_fuzz_at_the_running_impedance_controller(procs):
    """300 hostile samples (NaN/inf angles and phases, backward stamps, wrong names, huge values) and
    a 10 000-sample burst: every command finite and within tau_max, the node alive."""
    import math

    sys.path.insert(0, str(HERE.parent / "graph"))
    from graph_utils import GraphProbe, joint, phase_msg, plan_json, policy_msg, stride_event
    from rclpy.duration import Duration
    from std_msgs.msg import String

    from gait_common.messages import multiarray_msg
    from gait_common.topic_layouts import encode_target

    proc = procs.start("impedance_controller", "--ros-args", "--params-file", str(CONFIG / "pi2aan.yaml"))
    probe = GraphProbe("topic_fuzz_probe")
    try:
        probe.sub(TORQUE_COMMAND_TOPIC, DIAGNOSTICS_TOPIC)
        for t in (JOINT_STATES_TOPIC, PHASE_TOPIC, STRIDE_TOPIC, PLAN_TOPIC,
                  TARGET_TOPIC, POLICY_TOPIC):
            probe.wait_matched(t)
        # One assisting bout over every stamp sent (the fuzz's jumps reach 4.9e7 s, the burst follows).
        # The bout used to end at 1e6 s and the burst to start at 2e6 s, behind the fuzz's last stamp:
        # the burst was "backward" and most of the fuzz outside every bout, where zero torque is
        # right (transparent); "pushed to its bound" rested on the few early fuzz samples that a
        # loaded machine's sample QoS could drop (issue 27).
        probe.pub(PLAN_TOPIC).publish(String(data=plan_json([("T-1", 0.0, 1e12, True)])))
        probe.pub(TARGET_TOPIC).publish(multiarray_msg(encode_target([math.radians(10.0)] * 200)))
        probe.pub(POLICY_TOPIC).publish(policy_msg(0, [[2.0] * 10] * 10))  # g_max: the stiffest field
        for topic in (PLAN_TOPIC, TARGET_TOPIC, POLICY_TOPIC):
            assert probe.pub(topic).wait_for_all_acked(Duration(seconds=DDS_TIMEOUT)), topic
        rng = random.Random(19)
        wild = [float("nan"), float("inf"), -float("inf"), 1e300, -1e300, 3.0, -3.0, 0.0]
        t = 10.0
        n = 0
        for i in range(300):
            t += rng.choice([0.01, 0.01, -5.0, 0.0, 1e6])
            name = rng.choice([["ankle"], ["ankle"], ["knee"], [], ["ankle", "ankle"]])
            probe.pub(JOINT_STATES_TOPIC).publish(joint(max(t, 0.0), name, [rng.choice(wild)], [0.0], [0.0]))
            if i % 3 == 0:  # stride events (stride index on /gait/stride, not in the phase sample)
                probe.pub(STRIDE_TOPIC).publish(stride_event(max(t, 0.0), i // 3))
            probe.pub(PHASE_TOPIC).publish(phase_msg(max(t, 0.0), rng.choice(wild + [1.0, 6.0])))
            n += 1
            probe.spin(0.0)
        t = burst_start = math.floor(max(t, 0.0)) + 1000.0  # after every fuzz stamp: the burst is never "backward"
        for i in range(BURST):  # the burst
            t += 0.0025
            theta = rng.choice([-3.0, 3.0, 0.5])
            probe.pub(JOINT_STATES_TOPIC).publish(joint(t, ["ankle"], [theta], [0.0], [0.0]))
            probe.pub(PHASE_TOPIC).publish(phase_msg(t, rng.uniform(0, 2 * math.pi)))
            n += 1
            if i % 50 == 0:
                probe.spin(0.0)
        probe.wait(lambda: int(probe.diag_values("impedance_controller").get("dropped", 0)) > 0, DDS_TIMEOUT,
                   "dropped inputs counted on /diagnostics")
        got = probe.got[TORQUE_COMMAND_TOPIC]
        probe.wait(lambda: any(c.header.stamp.sec >= burst_start for c in got), DDS_TIMEOUT, "commands for the burst")
        quiet = [time.monotonic(), len(got)]

        def settled() -> bool:  # no new command for 1 s: what was in flight has arrived
            if len(got) != quiet[1]:
                quiet[:] = [time.monotonic(), len(got)]
            return time.monotonic() - quiet[0] > 1.0

        # the controller answers each burst sample it pairs (up to BURST): the deadline grows with them,
        # at a quarter of the 400 Hz it must sustain (a loaded machine took over 60 s for all of them)
        probe.wait(settled, DDS_TIMEOUT + BURST / ANSWER_RATE_HZ, "the commands to stop coming")
        cmds = [c.effort[0] for c in probe.got[TORQUE_COMMAND_TOPIC]]
        dropped = int(probe.diag_values("impedance_controller").get("dropped", 0))
    finally:
        probe.close()
    assert proc.poll() is None, procs.output(proc)
    assert all(math.isfinite(c) and abs(c) <= 5.0 + 1e-9 for c in cmds), max(cmds, key=abs)
    assert max(abs(c) for c in cmds) > 4.0  # the field was pushed to its bound, not silenced
    report("topic fuzz", f"{n} hostile samples at the running impedance_controller (300 wild: NaN/inf, backward "
           "stamps, wrong names; a 10 000-sample burst)", "every command finite and within tau_max = 5 N·m, the node "
           "alive", f"{len(cmds)} commands, max |tau| {max(abs(c) for c in cmds):.3f} N·m, none NaN; {dropped} inputs "
           "dropped and counted", commands=len(cmds), dropped=dropped)


def test_sigint_and_sigterm_of_each_node_alone(procs, tmp_path):
    """Each node, started on its own, stops cleanly on SIGINT and on SIGTERM: exit 0, or 1 for a
    session manager stopped before its plan's end (a partial session); never a traceback."""
    host, board, ctrl = free_udp_ports(3)
    ports = ["-p", f"host_port:={host}", "-p", f"board_port:={board}"]
    started = {
        "orthosis_sim_node": ("orthosis_sim.yaml", []),
        "phase_estimator": ("gait_phase.yaml", []),
        "impedance_controller": ("pi2aan.yaml", []),
        "pi2aan_learner": ("pi2aan.yaml", []),
        "session_recorder": ("session.yaml", ["-p", f"output_dir:={tmp_path}"]),
        "session_manager": ("session.yaml", []),
        "orthosis_driver": ("driver.yaml", ports),
        "board_emulator": ("driver.yaml", ports + ["-p", f"control_port:={ctrl}", "-p", "plant:=standin"]),
    }
    names = {"orthosis_sim_node": "orthosis_sim"}
    results = []
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    probe = rclpy.create_node("signal_probe", context=ctx)
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):  # the eight at once, each in its own process
            running = {exe: procs.start(exe, "--ros-args", "--params-file", str(CONFIG / cfg), *extra)
                       for exe, (cfg, extra) in started.items()}
            emulator_ctl(ctrl)
            for exe, proc in running.items():  # each node in the graph: past its imports and its constructor
                if exe != "board_emulator":
                    wait_until(lambda e=exe, p=proc: names.get(e, e) in probe.get_node_names() or p.poll() is not None,
                               DDS_TIMEOUT, f"{exe} in the graph")
            for proc in running.values():
                assert proc.poll() is None, procs.output(proc)
                proc.send_signal(sig)
            t0 = time.monotonic()
            for exe, proc in running.items():
                results.append(stopped(procs, proc, exe, sig, t0))
    finally:
        probe.destroy_node()
        rclpy.try_shutdown(context=ctx)
    report("SIGINT / SIGTERM of each node", "SIGINT, then SIGTERM, to each of the 8 executables started alone",
           "a clean stop: exit 0 (session_manager: 1, a partial session), no traceback",
           f"16/16 clean; slowest stop {max(results):.2f} s (the eight stopped together)",
           slowest_s=round(max(results), 2))


def stopped(procs, proc, exe: str, sig: int, t0: float) -> float:
    """Seconds from the signal to the end of ``proc``, whose exit must be the clean one."""
    rc = proc.wait(DDS_TIMEOUT)
    took = time.monotonic() - t0
    out = procs.output(proc)
    expected = 1 if exe == "session_manager" else 0
    assert rc == expected and "Traceback" not in out, (exe, sig, rc, out[-2000:])
    return took


def test_topic_fuzz_at_the_running_learner(procs):
    """40 strides of samples with hostile ones mixed in (NaN/inf angles and phases, backward stamps,
    wrong names, ±3 rad angles): the learner keeps learning, every policy and landscape it publishes
    is finite and within g_max, and it stays alive."""
    import math

    import numpy as np

    sys.path.insert(0, str(HERE.parent / "graph"))
    from graph_utils import GraphProbe, joint, phase_msg, plan_json, stride_event
    from rclpy.duration import Duration
    from std_msgs.msg import String

    from gait_common.messages import multiarray_msg
    from gait_common.topic_layouts import MultiArray, decode_landscape, decode_policy, encode_target

    proc = procs.start("pi2aan_learner", "--ros-args", "--params-file", str(CONFIG / "pi2aan.yaml"))
    probe = GraphProbe("learner_fuzz_probe")
    try:
        probe.sub(POLICY_TOPIC, LANDSCAPE_TOPIC, DIAGNOSTICS_TOPIC)
        for t in (JOINT_STATES_TOPIC, PHASE_TOPIC, STRIDE_TOPIC, PLAN_TOPIC,
                  TARGET_TOPIC):
            probe.wait_matched(t)
        # One assisting bout over every stamp sent (the fuzz's jumps reach 4.9e7 s, the burst follows).
        # The bout used to end at 1e6 s and the burst to start at 2e6 s, behind the fuzz's last stamp:
        # the burst was "backward" and most of the fuzz outside every bout, where zero torque is
        # right (transparent); "pushed to its bound" rested on the few early fuzz samples that a
        # loaded machine's sample QoS could drop (issue 27).
        probe.pub(PLAN_TOPIC).publish(String(data=plan_json([("T-1", 0.0, 1e12, True)])))
        probe.pub(TARGET_TOPIC).publish(multiarray_msg(encode_target([math.radians(10.0)] * 200)))
        for topic in (PLAN_TOPIC, TARGET_TOPIC):
            assert probe.pub(topic).wait_for_all_acked(Duration(seconds=DDS_TIMEOUT)), topic
        rng = random.Random(19)
        wild = [float("nan"), float("inf"), -float("inf"), 1e300, 3.0, -3.0]
        hostile = 0
        t = 1.0
        for k in range(40):
            for i in range(100):
                t += 0.01
                phi = 2 * math.pi * i / 100
                theta = math.radians(10.0 * math.sin(phi)) - math.radians(3.0)
                if i == 0:  # stride k starts here: its event before its first sample
                    probe.pub(STRIDE_TOPIC).publish(stride_event(t, k))
                if rng.random() < 0.1:  # a hostile sample instead of the true one
                    hostile += 1
                    kind = rng.randrange(4)
                    ts = t - 5.0 if kind == 0 else t
                    names = ["knee"] if kind == 1 else ["ankle"]
                    probe.pub(JOINT_STATES_TOPIC).publish(joint(ts, names, [rng.choice(wild)], [0.0], [0.0]))
                    probe.pub(PHASE_TOPIC).publish(phase_msg(ts, rng.choice(wild) if kind == 2 else phi))
                    continue
                probe.pub(JOINT_STATES_TOPIC).publish(joint(t, ["ankle"], [theta], [0.0], [0.0]))
                probe.pub(PHASE_TOPIC).publish(phase_msg(t, phi))
            probe.spin(0.0)
            if k % 10 == 9:  # bounded: let the learner take what was sent (the sample QoS keeps 5000)
                probe.wait(lambda n=(k + 1) * 100: int(probe.diag_values("pi2aan_learner").get("samples", 0))
                           >= 0.8 * n, DDS_TIMEOUT, f"the learner to take {(k + 1) * 100} samples")
        probe.wait(lambda: len(probe.got[LANDSCAPE_TOPIC]) >= 2, DDS_TIMEOUT, "two landscape updates")
        policies = [decode_policy(MultiArray.of(m))[1] for m in probe.got[POLICY_TOPIC]]
        lands = [decode_landscape(MultiArray.of(m)) for m in probe.got[LANDSCAPE_TOPIC]]
        d = probe.diag_values("pi2aan_learner")
    finally:
        probe.close()
    assert proc.poll() is None, procs.output(proc)
    g_max = 2.0  # config/pi2aan.yaml
    assert all(np.all(np.isfinite(W)) and np.max(np.abs(W)) <= g_max + 1e-12 for W in policies)
    assert all(np.all(np.isfinite(w)) and np.all(np.isfinite(g)) and np.max(np.abs(g)) <= g_max + 1e-12
               for w, g in lands)
    report("topic fuzz (learner)", f"40 strides at the running pi2aan_learner, {hostile} of the 4000 samples "
           "hostile (NaN/inf, backward stamps, wrong names, ±3 rad)", "every policy and landscape finite and within "
           "g_max, the learner learning and alive", f"{len(policies)} policies, {len(lands)} landscape updates, all "
           f"finite and within g_max = 2.0; {d.get('dropped', '?')} inputs dropped and counted",
           policies=len(policies), updates=len(lands))
