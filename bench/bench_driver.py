#!/usr/bin/env python3
"""Benchmark: orthosis_driver against board_emulator at 400 Hz, closed through a ROS 2 controller.

Starts the emulator and the driver as processes (as ./run_session.sh --plant driver does), and an
echo controller in this process that answers every /orthosis/joint_states sample with a
/orthosis/torque_command carrying its stamp. After a warm-up it measures, over a window:
- link round trip (driver -> board -> driver over UDP, minus the board's hold time), p50/p99;
- sample -> command latency (sensor frame received by the driver -> controller's command back in
  the driver, through DDS), p50/p99 — must fit in one 400 Hz period to answer before the next sample;
- samples answered (commands accepted / sensor frames);
- CPU of the driver and of the emulator processes (% of one core, from /proc/<pid>/stat).

Prints ``figure | value | limit | ratio`` lines (ratio = value / limit; for "at least" limits,
limit / value), each limit next to the figure measured in the same run.

    .venv/bin/python bench/bench_driver.py [--seconds 10] [--warmup 3] [--plant auto|standin]
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path

from gait_common.contract import DIAGNOSTICS_TOPIC, JOINT_STATES_TOPIC, TORQUE_COMMAND_TOPIC

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
PERIOD_MS = 1000.0 / 400.0
CPU_BUDGET = 100.0 / 3.0  # % of one core: 2 cores shared by ~6 nodes


def free_ports(n: int) -> list[int]:
    with ExitStack() as stack:
        socks = [stack.enter_context(socket.socket(socket.AF_INET, socket.SOCK_DGRAM)) for _ in range(n)]
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in socks]


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def core_cost_us(n: int = 4000) -> tuple[float, float]:
    """In-process cost of the driver core per sample (receive + decode + safety + command + send), no DDS.

    A board socket sends n sensor frames one at a time; the core polls each and answers it.
    Returns (p50, p99) in microseconds of the core's own work: thread CPU time (user + system,
    including the sendto), so that time the thread spends preempted on a busy machine is excluded.
    """
    from safe_orthosis_driver.config import DriverConfig
    from safe_orthosis_driver.driver_core import DriverCore, percentile
    from safe_orthosis_driver.link import UdpEndpoint
    from safe_orthosis_driver.wire_format import Mode, SensorFrame, encode_sensor

    host, board = free_ports(2)
    core = DriverCore(DriverConfig(host_port=host, board_port=board))
    b = UdpEndpoint(("127.0.0.1", board), ("127.0.0.1", host), expect="command")
    frames = [encode_sensor(SensorFrame(k, 1, k * 2500, 0.01 * (k % 50), 0.0, 0.0, k % 400 < 160, 30 < k % 400 < 250,
                                        Mode.ASSIST))
              for k in range(1, n + 1)]
    costs = []
    try:
        for data in frames:
            b.send(data)
            core.link.wait(0.1)
            t0 = time.thread_time()
            samples, _ = core.poll(time.monotonic)
            for s in samples:
                core.command(1.0, s.t_rx, time.monotonic())
            costs.append(time.thread_time() - t0)
            while b.recv() is not None:
                pass
    finally:
        core.close()
        b.close()
    return percentile(costs, 50) * 1e6, percentile(costs, 99) * 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--warmup", type=float, default=3.0)
    ap.add_argument("--plant", default="auto", choices=("auto", "orthosis_sim", "standin"))
    ap.add_argument("--publish-every", type=int, default=1,
                    help="1 = joint_states at 400 Hz (default), 4 = 100 Hz as in config/driver.yaml")
    args = ap.parse_args()

    core_p50, core_p99 = core_cost_us()
    tmp = Path(tempfile.mkdtemp(prefix="bench-driver-"))
    os.environ.update(
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        ROS_DOMAIN_ID=str(150 + os.getpid() % 80),
        ROS_LOG_DIR=str(tmp / "ros_log"),
        RMW_IMPLEMENTATION=os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp"),
    )
    host, board, ctrl = free_ports(3)
    window = int(400 * args.seconds * 1.2)
    procs: list[subprocess.Popen] = []

    def start(*cmd: str, log: str) -> subprocess.Popen:
        p = subprocess.Popen(cmd, stdout=open(tmp / log, "wb"), stderr=subprocess.STDOUT, start_new_session=True)
        procs.append(p)
        return p

    emu = start(str(BIN / "board_emulator"), "--host-port", str(host), "--board-port", str(board),
                "--control-port", str(ctrl), "--plant", args.plant, log="emulator.log")
    drv = start(str(BIN / "orthosis_driver"), "--ros-args", "--params-file", str(ROOT / "config" / "driver.yaml"),
                "-p", f"host_port:={host}", "-p", f"board_port:={board}", "-p", f"latency_window:={window}",
                "-p", "sensor_timeout_s:=1.0", "-p", f"publish_every:={args.publish_every}", log="driver.log")

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from gait_common.messages import SAMPLE_QOS
    from safe_orthosis_driver.emulator import control

    rclpy.init()
    node = rclpy.create_node("bench_driver_controller")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    pub = node.create_publisher(JointState, TORQUE_COMMAND_TOPIC, SAMPLE_QOS)
    count = {"js": 0}
    diag: list = []

    def on_js(msg: JointState) -> None:
        count["js"] += 1
        cmd = JointState()
        cmd.header.stamp = msg.header.stamp
        cmd.name = ["ankle"]
        cmd.effort = [1.0 if (count["js"] // 200) % 2 else -1.0]
        pub.publish(cmd)

    node.create_subscription(JointState, JOINT_STATES_TOPIC, on_js, SAMPLE_QOS)
    def on_diag(m: DiagnosticArray) -> None:
        for s in m.status:
            if "orthosis_driver" in s.name:
                diag.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, {kv.key: kv.value for kv in s.values}))

    node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, on_diag, 10)
    code = 0
    try:
        deadline = time.monotonic() + 30.0
        while count["js"] < 100:
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline or drv.poll() is not None or emu.poll() is not None:
                print("bench_driver: no samples from the driver within 30 s; logs in", tmp, file=sys.stderr)
                return 1
        t_end = time.monotonic() + args.warmup
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.01)
        plant = control(ctrl, {})["plant"]
        c0 = (cpu_seconds(drv.pid), cpu_seconds(emu.pid), time.monotonic())
        n0 = len(diag)
        t_end = time.monotonic() + args.seconds
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.01)
        c1 = (cpu_seconds(drv.pid), cpu_seconds(emu.pid), time.monotonic())
        # the next diagnostics after the window (1 Hz)
        deadline = time.monotonic() + 3.0
        while len(diag) <= n0 + 1 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        if not diag:
            print("bench_driver: no /diagnostics from the driver", file=sys.stderr)
            return 1
        # counters between the last diagnostics before the window and the last one after it
        t_first, first = diag[max(0, n0 - 1)]
        t_last, v = diag[-1]
        wall = c1[2] - c0[2]
        cpu_drv = 100.0 * (c1[0] - c0[0]) / wall
        cpu_emu = 100.0 * (c1[1] - c0[1]) / wall
        frames = int(v["frames_new"]) - int(first["frames_new"])
        answered = (int(v["commands_accepted"]) - int(first["commands_accepted"])) * args.publish_every
        stale = int(v["commands_stale"]) - int(first["commands_stale"])
        ratio_answered = answered / frames if frames else 0.0
        rate = frames / max(1e-9, t_last - t_first)
        load = os.getloadavg()

        rows = [
            ("driver core CPU per sample p50 [us], in-process", core_p50, 0.1 * PERIOD_MS * 1e3, False),
            ("driver core CPU per sample p99 [us], in-process", core_p99, 0.1 * PERIOD_MS * 1e3, False),
            ("link round trip p50 [ms]", float(v["rtt_p50_ms"]), PERIOD_MS, False),
            ("link round trip p99 [ms]", float(v["rtt_p99_ms"]), PERIOD_MS, False),
            ("sample->command latency p50 [ms]", float(v["command_age_p50_ms"]), PERIOD_MS, False),
            ("sample->command latency p99 [ms]", float(v["command_age_p99_ms"]), PERIOD_MS, False),
            ("samples answered [fraction]", ratio_answered, 0.99, True),
            ("driver CPU at 400 Hz [% of one core]", cpu_drv, CPU_BUDGET, False),
            ("emulator CPU at 400 Hz [% of one core]", cpu_emu, CPU_BUDGET, False),
        ]
        print(f"# orthosis_driver + board_emulator ({plant} plant), {args.seconds:g} s window "
              f"after {args.warmup:g} s warm-up, "
              f"sensor rate {rate:.1f} Hz, joint_states every {args.publish_every} sample(s), stale commands {stale}, "
              f"faults {v['faults']}, "
              f"max |sent torque| {v['max_abs_sent_torque_nm']} N·m, machine load average {load[0]:.2f} "
              f"on {os.cpu_count()} cores; "
              "limits: one 400 Hz period, core CPU 10 % of a period, CPU budget 1/3 core")
        print("figure | value | limit | ratio")
        for name, value, limit, at_least in rows:
            ratio = (limit / value if value else float("inf")) if at_least else value / limit
            print(f"{name} | {value:.3f} | {'>= ' if at_least else '<= '}{limit:.3f} | {ratio:.3f}")
            code |= int(ratio > 1.0)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
        for p in procs:
            try:
                p.wait(5)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
    return code


if __name__ == "__main__":
    sys.exit(main())
