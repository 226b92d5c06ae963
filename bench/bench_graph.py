#!/usr/bin/env python3
"""Sensor → torque-command latency through the node graph, against a bare rclpy echo chain.

Real time: orthosis_sim_node (wall-clock timer) → phase_estimator → impedance_controller, each its
own process on loopback DDS. A probe process receives `/orthosis/joint_states` and
`/orthosis/torque_command`; the latency of a sample is the difference of the two receive times of
the same stamp — two hops plus the work of the estimator and the impedance law. The comparison is
a bare chain measured in the same run: a publisher at the same rate → echo → echo → probe, with
the same message type and QoS, so the ratio is what the project's code adds to rclpy itself.
Missed deadlines are the simulator's own counts of samples whose command did not arrive before the
next sample (late + missing), read from its /diagnostics.

Lock-step: the same three nodes with the simulator in lock-step; simulated seconds per wall second,
against the bare round trip (a publisher that waits for its echo through two echo nodes before
publishing the next message).

    .venv/bin/python bench/bench_graph.py [--seconds 30] [--rates 100 400] [--lockstep-seconds 20]

Prints `figure | value | limit | ratio` lines.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from gait_common.contract import DIAGNOSTICS_TOPIC, JOINT_STATES_TOPIC, TORQUE_COMMAND_TOPIC

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="bench-graph-"))

ECHO = r'''
import sys, rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from sensor_msgs.msg import JointState
from gait_common.messages import SAMPLE_QOS
from gait_common.node_runtime import apply_rt_priority
apply_rt_priority()  # as run_node: PI2AAN_RT_PRIORITY, before rclpy.init
rclpy.init()
n = rclpy.create_node(sys.argv[3])
pub = n.create_publisher(JointState, sys.argv[2], SAMPLE_QOS)
def cb(m):
    out = JointState(); out.header = m.header; out.name = ["ankle"]; out.effort = [0.0]
    pub.publish(out)
n.create_subscription(JointState, sys.argv[1], cb, SAMPLE_QOS)
ex = EventsExecutor(); ex.add_node(n)
try:
    while rclpy.ok():
        ex.spin_once(timeout_sec=0.5)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
'''


def start(args: list[str], log: Path) -> subprocess.Popen:
    return subprocess.Popen(args, stdout=open(log, "wb"), stderr=subprocess.STDOUT, start_new_session=True)


def stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
    for p in procs:
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)


def overlay(path: Path, rate: float, lockstep: bool) -> Path:
    import yaml

    path.write_text(yaml.safe_dump({
        "orthosis_sim": {"ros__parameters": {"lockstep": lockstep, "sample_rate_hz": rate,
                                             "physics_rate_hz": max(1000.0, rate * 5),
                                             "wait_for_plan": False, "min_subscribers": 2}},
        # as run_session.sh: the two act on sample stamps only and run on the wall clock
        "phase_estimator": {"ros__parameters": {"sample_rate_hz": rate, "use_sim_time": False}},
        "impedance_controller": {"ros__parameters": {"use_sim_time": False}},
    }))
    return path


class Probe:
    """Receive times of two topics by stamp (both received in this process, one clock)."""

    def __init__(self, a: str, b: str) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import JointState

        from gait_common.messages import SAMPLE_QOS, stamp_ns

        if not rclpy.ok():
            rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node(f"bench_probe_{os.getpid()}")
        self.ta: dict[int, int] = {}
        self.tb: dict[int, int] = {}
        self.diag: dict[str, str] = {}
        self.node.create_subscription(JointState, a,
                                      lambda m: self.ta.setdefault(stamp_ns(m.header.stamp), time.perf_counter_ns()),
                                      SAMPLE_QOS)
        self.node.create_subscription(JointState, b,
                                      lambda m: self.tb.setdefault(stamp_ns(m.header.stamp), time.perf_counter_ns()),
                                      SAMPLE_QOS)
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self.on_diag, 10)
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)

    def on_diag(self, arr) -> None:
        for st in arr.status:
            if st.name.endswith("orthosis_sim"):
                self.diag = {kv.key: kv.value for kv in st.values}

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.05)

    def latencies_ms(self, skip: int = 200) -> list[float]:
        keys = sorted(set(self.ta) & set(self.tb))[skip:]
        return [(self.tb[k] - self.ta[k]) * 1e-6 for k in keys]

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()


def pct(xs: list[float], q: float) -> float:
    import numpy as np

    return float(np.percentile(xs, q)) if xs else float("nan")


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process and its threads, from /proc (seconds)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def graph_realtime(rate: float, seconds: float, tmp: Path) -> tuple[list[float], dict, dict]:
    ov = overlay(tmp / f"ov{rate:.0f}.yaml", rate, False)
    procs = start_control_path(ov, tmp, "rt")
    probe = Probe(JOINT_STATES_TOPIC, TORQUE_COMMAND_TOPIC)
    names = ["phase_estimator", "impedance_controller", "orthosis_sim_node"]
    try:
        probe.spin_for(min(5.0, seconds / 4))  # discovery and start-up
        c0, t0 = [cpu_seconds(p.pid) for p in procs], time.monotonic()
        probe.spin_for(seconds)
        c1, t1 = [cpu_seconds(p.pid) for p in procs], time.monotonic()
        cpu = {n: 100.0 * (b - a) / (t1 - t0) for n, a, b in zip(names, c0, c1)}
        return probe.latencies_ms(), probe.diag, cpu
    finally:
        probe.close()
        stop(procs)


def warm_up(probe: Probe, pub, topic_out_seen) -> None:
    """Publish until one message has made the whole trip (discovery of every hop is done)."""
    from sensor_msgs.msg import JointState

    deadline = time.monotonic() + 30
    k = 10**6
    while not topic_out_seen():
        m = JointState()
        m.header.stamp.sec = k
        m.name = ["ankle"]
        m.position = [0.0]
        pub.publish(m)
        k += 1
        end = time.monotonic() + 0.1
        while time.monotonic() < end and not topic_out_seen():
            probe.ex.spin_once(timeout_sec=0.01)
        if time.monotonic() > deadline:
            raise RuntimeError("echo chain did not complete a round trip in 30 s")
    probe.ta.clear()
    probe.tb.clear()


def start_control_path(ov: Path, tmp: Path, tag: str) -> list[subprocess.Popen]:
    """phase_estimator, impedance_controller and orthosis_sim_node with their config and an overlay."""
    return [start([str(BIN / exe), "--ros-args", "--params-file", str(ROOT / "config" / cfg), "--params-file", str(ov)],
                  tmp / f"{tag}-{exe}.log")
            for exe, cfg in [("phase_estimator", "gait_phase.yaml"), ("impedance_controller", "pi2aan.yaml"),
                             ("orthosis_sim_node", "orthosis_sim.yaml")]]


def start_echo_chain(prefix: str, tmp: Path):
    """The bare comparison: <prefix>/a → echo → <prefix>/b → echo → <prefix>/c, matched and warmed up.

    Returns (echo processes, probe receiving a and c, publisher on a)."""
    from sensor_msgs.msg import JointState

    from gait_common.messages import SAMPLE_QOS

    a, b, c = f"{prefix}/a", f"{prefix}/b", f"{prefix}/c"
    name = prefix.strip("/").replace("/", "_")
    procs = [start([sys.executable, "-c", ECHO, a, b, f"{name}_echo1"], tmp / f"{name}-echo1.log"),
             start([sys.executable, "-c", ECHO, b, c, f"{name}_echo2"], tmp / f"{name}-echo2.log")]
    probe = Probe(a, c)
    pub = probe.node.create_publisher(JointState, a, SAMPLE_QOS)
    try:
        deadline = time.monotonic() + 30
        while probe.node.count_subscribers(c) < 1 or pub.get_subscription_count() < 2:
            probe.ex.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise RuntimeError("echo chain did not match")
        warm_up(probe, pub, lambda: bool(probe.tb))
    except BaseException:
        probe.close()
        stop(procs)
        raise
    return procs, probe, pub


def bare_realtime(rate: float, seconds: float, tmp: Path) -> list[float]:
    from sensor_msgs.msg import JointState

    procs, probe, pub = start_echo_chain("/bench/rt", tmp)
    try:
        period = 1.0 / rate
        k = 0
        t_next = time.monotonic()
        end = t_next + seconds
        while time.monotonic() < end:
            now = time.monotonic()
            if now >= t_next:
                m = JointState()
                ns = k * int(1e9 / rate)
                m.header.stamp.sec, m.header.stamp.nanosec = ns // 10**9, ns % 10**9
                m.name = ["ankle"]
                m.position = [0.0]
                m.velocity = [0.0]
                m.effort = [0.0]
                pub.publish(m)
                k += 1
                t_next += period
            probe.ex.spin_once(timeout_sec=max(0.0, min(period / 4, t_next - time.monotonic())))
        return probe.latencies_ms()
    finally:
        probe.close()
        stop(procs)


def graph_lockstep(seconds_wall: float, tmp: Path) -> float:
    """Simulated seconds per wall second of sim + estimator + impedance in lock-step."""
    ov = overlay(tmp / "ovls.yaml", 100.0, True)
    procs = start_control_path(ov, tmp, "ls")
    probe = Probe(JOINT_STATES_TOPIC, TORQUE_COMMAND_TOPIC)
    try:
        deadline = time.monotonic() + 60
        while not probe.tb and time.monotonic() < deadline:
            probe.ex.spin_once(timeout_sec=0.05)
        n0, t0 = len(probe.ta), time.monotonic()
        probe.spin_for(seconds_wall)
        return (len(probe.ta) - n0) * 0.01 / (time.monotonic() - t0)
    finally:
        probe.close()
        stop(procs)


def bare_lockstep(seconds_wall: float, tmp: Path) -> float:
    """Round trips per second through two echo nodes, as simulated seconds (0.01 s per trip)."""
    from sensor_msgs.msg import JointState

    procs, probe, pub = start_echo_chain("/bench/ls", tmp)
    try:
        k, t0 = 0, time.monotonic()
        while time.monotonic() - t0 < seconds_wall:
            m = JointState()
            m.header.stamp.sec, m.header.stamp.nanosec = k // 100, (k % 100) * 10_000_000
            m.name = ["ankle"]
            m.position = [0.0]
            pub.publish(m)
            key = (k // 100) * 10**9 + (k % 100) * 10_000_000
            while key not in probe.tb and time.monotonic() - t0 < seconds_wall + 5:
                probe.ex.spin_once(timeout_sec=0.01)
            k += 1
        return k * 0.01 / (time.monotonic() - t0)
    finally:
        probe.close()
        stop(procs)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=30.0, help="real-time run per rate (s)")
    ap.add_argument("--rates", type=float, nargs="+", default=[100.0, 400.0])
    ap.add_argument("--lockstep-seconds", type=float, default=20.0)
    ap.add_argument("--no-bare", action="store_true",
                    help="skip the bare echo chain and lock-step (e.g. a 10-minute missed-deadline run of the graph)")
    ap.add_argument("--rt-priority", type=int, default=0,
                    help="SCHED_FIFO priority for every process of both chains and this probe (0: default scheduler)")
    a = ap.parse_args()
    if a.rt_priority:
        from gait_common.node_runtime import RT_PRIORITY_ENV, apply_rt_priority

        os.environ[RT_PRIORITY_ENV] = str(a.rt_priority)
        apply_rt_priority()  # the probe and the bare publisher too: both chains are measured alike
    tmp = Path(tempfile.mkdtemp(prefix="bench-graph-"))
    rows = []
    for rate in a.rates:
        g, diag, cpu = graph_realtime(rate, a.seconds, tmp)
        b = [] if a.no_bare else bare_realtime(rate, a.seconds, tmp)
        for q, name in ((50, "p50"), (99, "p99"), (100, "max")):
            gv, bv = pct(g, q), pct(b, q)
            rows.append((f"sensor->command latency {name} @ {rate:.0f} Hz [ms]", gv, bv, "bare echo chain (2 hops)"))
        missed = int(diag.get("late", 0)) + int(diag.get("misses", 0))
        rows.append((f"missed deadlines @ {rate:.0f} Hz over {a.seconds:.0f} s [samples]", float(missed),
                     float(diag.get("samples", 0) or 0), "samples published"))
        for name, pct_cpu in cpu.items():
            rows.append((f"CPU of {name} @ {rate:.0f} Hz [% of one core]", pct_cpu, 100.0, "one core"))
    if not a.no_bare:
        ls = graph_lockstep(a.lockstep_seconds, tmp)
        bare = bare_lockstep(a.lockstep_seconds, tmp)
        rows.append(("lock-step speed, sim+estimator+impedance [sim s / wall s]", ls, bare, "bare 2-hop round trip"))
    sched = f"SCHED_FIFO {a.rt_priority}" if a.rt_priority else "default scheduler"
    for name, value, limit, what in rows:
        name = f"{name} ({sched})"
        ratio = value / limit if limit and limit == limit else float("nan")
        print(f"{name} | {value:.3f} | {limit:.3f} ({what}) | {ratio:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
