#!/usr/bin/env python3
"""session_recorder: loss at 400 Hz on the contract's per-sample topics, and messages/s at saturation.

Starts the real `session_recorder` process (contract topics, config defaults: 1-s chunks, fsync on) and,
from this process, publishes
  1. the per-sample topics of DESIGN.md at 400 Hz for --seconds (7 streams: joint states, phase,
     torque command, reference, gain, true phase, intended angle = 2800 messages/s), then stops the
     recorder with SIGINT and counts what the bag holds: loss must be 0 (a fresh recorder per rate);
  2. the same at higher rates (--rates), to see where loss starts;
and the recorder's CPU share while recording (from /proc), hence messages per CPU second.
Prints `figure | value | limit | ratio`.

usage: .venv/bin/python bench/bench_recorder.py [--seconds 10] [--rates 400,800,1600]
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

from gait_common.contract import (
    DIAGNOSTICS_TOPIC,
    GAIN_TOPIC,
    INTENDED_ANGLE_TOPIC,
    JOINT_STATES_TOPIC,
    PHASE_TOPIC,
    REFERENCE_TOPIC,
    TORQUE_COMMAND_TOPIC,
    TRUE_PHASE_TOPIC,
)

STREAMS = [
    (JOINT_STATES_TOPIC, "ankle"),
    (PHASE_TOPIC, "gait_phase"),
    (TORQUE_COMMAND_TOPIC, "ankle"),
    (REFERENCE_TOPIC, "ankle"),
    (TRUE_PHASE_TOPIC, "gait_phase"),
    (INTENDED_ANGLE_TOPIC, "ankle"),
]


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _start(out: Path, name: str) -> subprocess.Popen:
    exe = Path(sys.executable).parent / "session_recorder"
    return subprocess.Popen([str(exe), "--ros-args", "-p", f"output_dir:={out}", "-p", f"session_name:={name}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    os.killpg(proc.pid, signal.SIGINT)
    proc.wait(30)


def _wait_matched(pubs, node, timeout=30.0) -> None:
    import rclpy

    deadline = time.monotonic() + timeout
    while any(p.get_subscription_count() == 0 for p in pubs):
        rclpy.spin_once(node, timeout_sec=0.05)
        if time.monotonic() > deadline:
            raise SystemExit("the recorder did not subscribe within 30 s")


def _run_rate(node, pubs, gain, out: Path, name: str, rate_hz: float, seconds: float, counts_seen: dict):
    """Publish every stream at rate_hz for seconds into a fresh recorder; (sent, got, cpu share, files, late s)."""
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    from session_bag.reader import open_bag

    rec = _start(out, name)
    _wait_matched([p for p, _ in pubs] + [gain], node)
    cpu0, w0 = _cpu_s(rec.pid), time.monotonic()
    n = int(seconds * rate_hz)
    msg = JointState()
    t0 = time.monotonic()
    for i in range(n):
        now = node.get_clock().now().to_msg()
        for p, joint in pubs:
            msg.header.stamp = now
            msg.name = [joint]
            msg.position = [float(i)]
            p.publish(msg)
        gain.publish(Float64(data=float(i)))
        delay = t0 + (i + 1) / rate_hz - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    late = time.monotonic() - t0 - seconds
    cpu_used = _cpu_s(rec.pid) - cpu0
    cpu = cpu_used / (time.monotonic() - w0)
    # before stopping, wait (deadline 30 s, or 5 s without progress) until the recorder reports
    # every message on /diagnostics: what is still in flight is not lost
    sent = n * (len(pubs) + 1)
    deadline, last, last_change = time.monotonic() + 30.0, -1, time.monotonic()
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
        c = sum(v for k, v in counts_seen.items()
                if k != DIAGNOSTICS_TOPIC and k.startswith(("/orthosis", "/gait", "/impedance", "/sim")))
        if c >= sent:
            break
        if c != last:
            last, last_change = c, time.monotonic()
        elif time.monotonic() - last_change > 5.0:
            break
    _stop(rec)
    with open_bag(out / name) as r:
        counts = r.message_counts
    got = sum(counts.get(t, 0) for t, _ in STREAMS) + counts.get(GAIN_TOPIC, 0)
    return sent, got, cpu, len(list((out / name).glob("*.mcap"))), late, cpu_used


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0, help="seconds of publishing per rate")
    ap.add_argument("--rates", default="400,800,1600", help="per-stream rates to try (Hz), the first is the contract's")
    args = ap.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(10 + os.getpid() % 90))

    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    out = Path(tempfile.mkdtemp(prefix="bench-recorder-"))
    rclpy.init()
    node = rclpy.create_node("bench_recorder_pub")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pubs = [(node.create_publisher(JointState, t, qos), j) for t, j in STREAMS]
    gain = node.create_publisher(Float64, GAIN_TOPIC, qos)
    from diagnostic_msgs.msg import DiagnosticArray

    counts_seen: dict[str, int] = {}

    def on_diag(m: DiagnosticArray) -> None:
        for st in m.status:
            if st.hardware_id == "session_recorder":
                for kv in st.values:
                    if kv.key.startswith("count "):
                        counts_seen[kv.key[6:]] = int(kv.value)

    node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, on_diag, 10)
    k = len(STREAMS) + 1
    rows = []
    for rate in [float(x) for x in args.rates.split(",") if x]:
        counts_seen.clear()
        rows.append((rate, *_run_rate(node, pubs, gain, out, f"rate{int(rate)}", rate, args.seconds, counts_seen)))
    node.destroy_node()
    rclpy.shutdown()

    print(f"# session_recorder, {k} streams published from one Python process, {args.seconds:.0f} s per rate, "
          "1-s chunks, fsync on")
    print("figure | value | limit | ratio")
    for rate, sent, got, cpu, files, late, cpu_used in rows:
        tag = f"{k} x {rate:.0f} Hz = {k * rate:.0f} msg/s"
        note = "" if late < 0.05 * args.seconds else f" (publisher {late:.1f} s late)"
        print(f"messages lost, {tag}{note} | {sent - got} of {sent} | 0 | {'ok' if sent == got else 'LOSS'}")
        print(f"recorder CPU, {tag} [% of one core] | {100 * cpu:.1f} | 100 | {cpu:.2f}")
        per_cpu_s = sent / max(cpu_used, 1e-9)
        print(f"recorder messages per CPU second, {tag} | {per_cpu_s:.0f} | {k * 400:.0f} "
              f"| {per_cpu_s / (k * 400):.2f}")
        print(f"MCAP files written (one per bout; this stream has none) | {files} | 1 | -")
    return 0


if __name__ == "__main__":
    sys.exit(main())
