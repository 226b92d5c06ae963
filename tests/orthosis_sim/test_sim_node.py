"""Topic-level tests of ``orthosis_sim_node`` in its own process."""

from __future__ import annotations

import subprocess

import pytest
from rostest_utils import DDS_TIMEOUT, executable, wait_until

from gait_common.contract import (
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    HEEL_STRIKE_TOPIC,
    INTENDED_ANGLE_TOPIC,
    JOINT_STATES_TOPIC,
    PLAN_TOPIC,
    TARGET_TOPIC,
    TORQUE_COMMAND_TOPIC,
    TRUE_PHASE_TOPIC,
)

pytestmark = pytest.mark.slow

DT_NS = 10_000_000  # 100 Hz


# the `ros` fixture (a peer node and its spin) is in tests/conftest.py


class Peer:
    """Subscribes to everything the sim publishes; answers samples as told.

    The sim starts (min_subscribers) once its /orthosis/joint_states writer has matched a reader;
    that reader is created last, and a participant's endpoint announcements arrive reliably and in
    order, so by then the sim has matched every other reader here too and none of its first /clock,
    /sim/true_phase or event messages is published into the void. Subscribe anything else before
    creating the Peer. An answer waits until our command writer has matched the sim's reader: what a
    volatile writer publishes before that is never delivered, and the sim would count a miss.
    """

    def __init__(self, node, answer=None) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Header

        from gait_common.messages import EVENT_QOS, SAMPLE_QOS, stamp_ns

        self.node = node
        self.stamp_ns = stamp_ns
        self.samples: list = []
        self.clock: list[int] = []
        self.phase: list = []
        self.events: list[int] = []
        self.diag: dict[str, str] = {}
        self.answer = answer
        self.cmd = node.create_publisher(JointState, TORQUE_COMMAND_TOPIC, SAMPLE_QOS)
        node.create_subscription(JointState, TRUE_PHASE_TOPIC, self.phase.append, SAMPLE_QOS)
        node.create_subscription(Header, HEEL_STRIKE_TOPIC, lambda m: self.events.append(stamp_ns(m.stamp)),
                                 EVENT_QOS)
        node.create_subscription(Clock, CLOCK_TOPIC, lambda m: self.clock.append(stamp_ns(m.clock)), 10)
        node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self.on_diag, 10)
        node.create_subscription(JointState, JOINT_STATES_TOPIC, self.on_sample, SAMPLE_QOS)  # last: see above

    def on_sample(self, msg) -> None:
        self.samples.append(msg)
        if self.answer is not None:
            # no spin needed: matching happens in the middleware's threads
            wait_until(lambda: self.cmd.get_subscription_count() > 0, DDS_TIMEOUT,
                       "our /orthosis/torque_command writer to match the sim's reader")
            for m in self.answer(msg):
                self.cmd.publish(m)

    def on_diag(self, msg) -> None:
        for s in msg.status:
            if s.hardware_id == "orthosis_sim":
                self.diag = {kv.key: kv.value for kv in s.values}

    def stamps(self) -> list[int]:
        return [self.stamp_ns(m.header.stamp) for m in self.samples]


def command(stamp, tau: float, joint: str = "ankle"):
    from sensor_msgs.msg import JointState

    m = JointState()
    m.header.stamp = stamp
    m.name = [joint]
    m.effort = [tau]
    return m


def start_sim(procs, repo_root, *params: str):
    args = ["--ros-args", "--params-file", str(repo_root / "config" / "orthosis_sim.yaml")]
    for p in ("lockstep:=true", "min_subscribers:=1", *params):
        args += ["-p", p]
    return procs.start("orthosis_sim_node", *args)


def test_help_exits_0_without_ros():
    out = subprocess.run([executable("orthosis_sim_node"), "--help"], capture_output=True, text=True, timeout=30)
    assert out.returncode == 0 and "lockstep" in out.stdout and "sample_rate_hz" in out.stdout


def test_bad_parameter_exits_2_naming_it(procs):
    proc = procs.start("orthosis_sim_node", "--ros-args", "-p", "physics_rate_hz:=1050.0")
    proc.wait(DDS_TIMEOUT)
    assert proc.returncode == 2
    assert "physics_rate_hz" in procs.output(proc) and "error:" in procs.output(proc)


def test_lockstep_advances_one_sample_per_command_and_ignores_malformed_ones(procs, ros, repo_root):
    """Each sample is answered by malformed commands (NaN, another joint, empty, older than the
    last applied) and then one valid 0.3 N·m command with the sample's stamp."""
    from builtin_interfaces.msg import Time

    node, spin = ros
    last = {"stamp": None}

    def answer(m):
        out = [command(m.header.stamp, float("nan")), command(m.header.stamp, 4.0, joint="knee"),
               command(m.header.stamp, 4.0, joint="")]
        empty = command(m.header.stamp, 0.0)
        empty.effort = []
        out.append(empty)
        if last["stamp"] is not None:
            out.append(command(last["stamp"], 4.0))  # older than the last applied one
        out.append(command(m.header.stamp, 0.3))    # the valid answer, last
        last["stamp"] = Time(sec=m.header.stamp.sec, nanosec=m.header.stamp.nanosec)
        return out

    peer = Peer(node, answer=answer)
    # misses must stay 0: a late answer (this process starved for a second on a loaded machine) must
    # not count as one; the timeout itself is test_silent_controller_times_out_and_counts_misses's
    proc = start_sim(procs, repo_root, "command_timeout_s:=30.0")
    n = 200
    wait_until(lambda: len(peer.samples) >= n, DDS_TIMEOUT, f"{n} lock-step samples", spin=spin)
    assert proc.poll() is None, procs.output(proc)
    stamps = peer.stamps()[:n]
    assert stamps == [k * DT_NS for k in range(n)]                 # from t = 0, one per command, none skipped
    # /clock = t_k before the sample. /clock is volatile: what the sim published before its /clock writer
    # had matched this reader (the sim starts on the /orthosis/joint_states match) is lost, a prefix only.
    skipped = stamps.index(peer.clock[0]) if peer.clock and peer.clock[0] in stamps else -1
    assert 0 <= skipped <= 50, f"/clock starts at {peer.clock[:1]}, not at one of the first samples"
    m = n - 1 - skipped
    assert peer.clock[:m] == stamps[skipped: skipped + m]
    m = peer.samples[n - 1]
    assert list(m.name) == ["ankle"] and len(m.position) == len(m.velocity) == len(m.effort) == 1
    assert all(m.effort[0] < 0.45 for m in peer.samples[:n])         # 4 N·m was never applied
    assert 0.2 < m.effort[0] < 0.4                                  # the valid 0.3 N·m, measured
    assert len(peer.events) >= 1 and all(0 < e <= stamps[-1] + DT_NS for e in peer.events)
    # /diagnostics is a 1 Hz snapshot of a sim that keeps running: wait for one taken after sample n
    wait_until(lambda: int(peer.diag.get("samples", "0")) >= n, DDS_TIMEOUT, "diagnostics after sample n", spin=spin)
    d = peer.diag
    k = int(d["samples"]) - 1  # answered samples so far (the last published one may still wait)
    assert int(d["rejected_nan"]) >= k - 1 and int(d["rejected_joint"]) >= 3 * (k - 1)
    assert int(d["rejected_old"]) >= k - 2
    assert d["misses"] == "0" and d["mode"] == "lockstep"


def test_silent_controller_times_out_and_counts_misses(procs, ros, repo_root):
    node, spin = ros
    peer = Peer(node)
    proc = start_sim(procs, repo_root, "command_timeout_s:=0.05")
    wait_until(lambda: len(peer.samples) >= 6, DDS_TIMEOUT, "samples advanced by timeouts", spin=spin)
    assert proc.poll() is None, procs.output(proc)
    assert peer.stamps()[:6] == [k * DT_NS for k in range(6)]
    wait_until(lambda: int(peer.diag.get("misses", "0")) >= 5, DDS_TIMEOUT, "misses on /diagnostics", spin=spin)


def test_plan_makes_the_person_stand_outside_walking_bouts(procs, ros, repo_root):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from gait_common.messages import LATCHED_QOS, SAMPLE_QOS, multiarray_msg
    from gait_common.plan import Bout, Plan
    from gait_common.topic_layouts import encode_target

    node, spin = ros
    plan = Plan("test", (Bout("rest", 0.0, 0.3, False, False, 0.0), Bout("BSLN", 0.3, 1.3, True, False, 0.3),
                         Bout("break", 1.3, 3.0, False, False, 1.3)))
    from std_msgs.msg import Float64MultiArray

    pub = node.create_publisher(String, PLAN_TOPIC, LATCHED_QOS)
    pub.publish(String(data=plan.to_json()))
    tgt = node.create_publisher(Float64MultiArray, TARGET_TOPIC, LATCHED_QOS)
    tgt.publish(multiarray_msg(encode_target([0.01 * i for i in range(200)])))
    intended: list = []
    node.create_subscription(JointState, INTENDED_ANGLE_TOPIC, intended.append, SAMPLE_QOS)  # before the Peer's
    peer = Peer(node, answer=lambda m: [command(m.header.stamp, 0.0)])
    proc = start_sim(procs, repo_root, "wait_for_plan:=true")
    n = 300
    wait_until(lambda: len(peer.samples) >= n and len(peer.phase) >= n, DDS_TIMEOUT, f"{n} samples", spin=spin)
    assert proc.poll() is None, procs.output(proc)
    ph = [m.position[0] for m in peer.phase[:n]]
    assert all(p == 0.0 for p in ph[:30])           # standing before the first bout, from t_0
    assert ph[30] == 0.0 and ph[31] > 0.0          # heel strike at the bout's first sample (0.3 s)
    assert any(p > 3.0 for p in ph[30:130])         # walking in BSLN
    assert all(p == 0.0 for p in ph[260:n])         # the stride under way at 1.3 s finished, then standing
    wait_until(lambda: len(intended) >= n, DDS_TIMEOUT, INTENDED_ANGLE_TOPIC, spin=spin)
    assert list(intended[0].name) == ["ankle"] and abs(intended[0].position[0]) < 0.2
    wait_until(lambda: peer.diag.get("target_samples") == "200", DDS_TIMEOUT, "the target taken by the sim", spin=spin)
    wait_until(lambda: peer.diag.get("walking") == "False", DDS_TIMEOUT, "diagnostics saying the person stands",
               spin=spin)


def test_realtime_mode_stamps_every_dt_and_counts_missing_commands(procs, ros, repo_root):
    node, spin = ros
    peer = Peer(node)  # never answers
    proc = procs.start(
        "orthosis_sim_node", "--ros-args", "--params-file", str(repo_root / "config" / "orthosis_sim.yaml"),
        "-p", "lockstep:=false", "-p", "min_subscribers:=1",
    )
    wait_until(lambda: len(peer.samples) >= 50, DDS_TIMEOUT, "50 real-time samples", spin=spin)
    assert proc.poll() is None, procs.output(proc)
    st = peer.stamps()[:50]
    assert all(b - a == DT_NS for a, b in zip(st, st[1:]))          # stamps: start + k·dt
    assert st[0] > 1_000_000_000                                     # ROS wall time, not sim time
    wait_until(lambda: int(peer.diag.get("misses", "0")) >= 5 and peer.diag.get("mode") == "realtime", DDS_TIMEOUT,
               "missing commands counted on /diagnostics", spin=spin)
    assert not peer.clock                                            # no /clock in real time
