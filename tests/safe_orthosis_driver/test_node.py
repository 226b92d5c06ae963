"""Topic level: the real orthosis_driver process against the board_emulator process.

Checks the contract (DESIGN.md): /orthosis/joint_states, heel_strike/toe_off,
torque forwarding with the limit enforced, /orthosis/stop, /orthosis/enable and
/orthosis/set_transparent, rejected commands and /diagnostics, a board fault flag
and a silent board end to end.
"""

from __future__ import annotations

import math
import os
import subprocess
import time

import pytest
from driver_harness import free_udp_ports
from rostest_utils import DDS_TIMEOUT, executable, wait_until

from gait_common.contract import (
    DIAGNOSTICS_TOPIC,
    ENABLE_SERVICE,
    HEEL_STRIKE_TOPIC,
    JOINT_STATES_TOPIC,
    PLAN_TOPIC,
    SET_TRANSPARENT_SERVICE,
    STOP_SERVICE,
    TOE_OFF_TOPIC,
    TORQUE_COMMAND_TOPIC,
)
from safe_orthosis_driver.emulator import control

pytestmark = pytest.mark.slow


def ctl(port: int, request: dict, timeout: float = DDS_TIMEOUT) -> dict:
    """One control request to the emulator, repeated until answered: a reply is one loopback
    datagram, and an emulator starved of CPU for the 2 s of one try is not a failure (every request
    here is idempotent: a read, or setting a value)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return control(port, request)
        except OSError:
            if time.monotonic() > deadline:
                raise


def emulator_stats(port: int) -> dict:
    return ctl(port, {})["stats"]


def wait_emulator(port: int, timeout: float = DDS_TIMEOUT) -> None:
    deadline = time.monotonic() + timeout
    while True:
        try:
            control(port, {}, timeout=0.5)
            return
        except OSError as exc:
            if time.monotonic() > deadline:
                raise AssertionError(f"board_emulator control port {port} did not answer within {timeout} s") from exc


def test_help_and_bad_parameter(repo_root):
    for exe in ("orthosis_driver", "board_emulator"):
        out = subprocess.run([executable(exe), "--help"], capture_output=True, text=True, timeout=60)
        assert out.returncode == 0 and "usage" in out.stdout, out.stderr
    out = subprocess.run(
        [executable("orthosis_driver"), "--ros-args", "--params-file", str(repo_root / "config" / "driver.yaml"),
         "-p", "board_address:=10.1.2.3"],
        capture_output=True, text=True, timeout=60,
    )
    assert out.returncode == 2 and "error:" in out.stderr and "loopback" in out.stderr, out.stderr
    out = subprocess.run(
        [executable("orthosis_driver"), "--ros-args", "-p", "use_sim_time:=true"],
        capture_output=True, text=True, timeout=60,
    )
    assert out.returncode == 2 and "'use_sim_time'" in out.stderr, out.stderr
    out = subprocess.run([executable("board_emulator"), "--loss", "1.5"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "'loss' = 1.5" in out.stderr
    # the board stand-in is on the control path: run_session.sh --rt-priority reaches it too
    out = subprocess.run([executable("board_emulator")], capture_output=True, text=True, timeout=60,
                         env={**os.environ, "PI2AAN_RT_PRIORITY": "high"})
    assert out.returncode == 2 and "PI2AAN_RT_PRIORITY = 'high'" in out.stderr, out.stderr


def test_driver_with_emulated_board(procs, repo_root):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header
    from std_srvs.srv import SetBool, Trigger

    from gait_common.messages import EVENT_QOS, SAMPLE_QOS

    host, board, ctrl = free_udp_ports(3)
    procs.start("board_emulator", "--host-port", str(host), "--board-port", str(board), "--control-port", str(ctrl),
                "--plant", "standin", "--seed", "1")
    drv = procs.start(
        "orthosis_driver", "--ros-args", "--params-file", str(repo_root / "config" / "driver.yaml"),
        "-p", f"host_port:={host}", "-p", f"board_port:={board}", "-p", "sensor_timeout_s:=2.0",
    )
    wait_emulator(ctrl)

    rclpy.init()
    node = rclpy.create_node("driver_test_probe")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        got: dict[str, list] = {"js": [], "hs": [], "to": [], "diag": []}
        cmd_pub = node.create_publisher(JointState, TORQUE_COMMAND_TOPIC, SAMPLE_QOS)
        answer = {"on": True, "tau": 50.0}

        def on_js(msg):
            got["js"].append(msg)
            if answer["on"]:
                cmd = JointState()
                cmd.header.stamp = msg.header.stamp
                cmd.name = ["ankle"]
                cmd.effort = [answer["tau"]]
                cmd_pub.publish(cmd)

        node.create_subscription(JointState, JOINT_STATES_TOPIC, on_js, SAMPLE_QOS)
        node.create_subscription(Header, HEEL_STRIKE_TOPIC, lambda m: got["hs"].append(m), EVENT_QOS)
        node.create_subscription(Header, TOE_OFF_TOPIC, lambda m: got["to"].append(m), EVENT_QOS)
        node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, lambda m: got["diag"].extend(
            s for s in m.status if "orthosis_driver" in s.name), 10)
        stop = node.create_client(Trigger, STOP_SERVICE)
        enable = node.create_client(Trigger, ENABLE_SERVICE)
        transparent = node.create_client(SetBool, SET_TRANSPARENT_SERVICE)
        spin = lambda: ex.spin_once(timeout_sec=0.02)  # noqa: E731

        def call(client) -> Trigger.Response:
            # a request sent before the client matched the service is lost: wait for it first
            assert client.wait_for_service(timeout_sec=DDS_TIMEOUT), f"service {client.srv_name} not available"
            fut = client.call_async(Trigger.Request())
            wait_until(fut.done, DDS_TIMEOUT, f"service {client.srv_name}", spin=spin)
            return fut.result()

        def last_diag():
            d = got["diag"][-1]
            return d, {kv.key: kv.value for kv in d.values}

        def level(d) -> int:
            return d.level[0] if isinstance(d.level, bytes) else int(d.level)

        wait_until(lambda: drv.poll() is None and len(got["js"]) > 200 and got["hs"] and got["to"], DDS_TIMEOUT,
                   "samples and gait events", spin=spin)
        js = got["js"][-1]
        assert list(js.name) == ["ankle"] and len(js.position) == len(js.velocity) == len(js.effort) == 1
        assert all(math.isfinite(v) for v in (*js.position, *js.velocity, *js.effort))
        wait_until(lambda: emulator_stats(ctrl)["last_mode"] == "ASSIST", DDS_TIMEOUT, "assist at the board", spin=spin)
        stats = emulator_stats(ctrl)
        assert stats["max_abs_command_nm"] == pytest.approx(10.0)  # 50 N·m asked, limit 10
        assert stats["max_abs_applied_nm"] <= 10.0

        wait_until(lambda: got["diag"] and last_diag()[1]["state"] == "active", DDS_TIMEOUT, "diagnostics 'active'",
                   spin=spin)
        d, v = last_diag()
        assert level(d) == 0 and int(v["commands_clamped"]) > 0 and float(v["rtt_p99_ms"]) > 0.0

        # malformed and NaN commands are rejected and counted
        for name, effort in ((["knee"], [1.0]), (["ankle"], [math.nan]), (["ankle"], [])):
            bad = JointState()
            bad.header.stamp = node.get_clock().now().to_msg()
            bad.name, bad.effort = name, effort
            cmd_pub.publish(bad)
        wait_until(lambda: int(last_diag()[1]["malformed_commands"]) >= 3, DDS_TIMEOUT, "3 malformed commands counted",
                   spin=spin)
        assert int(last_diag()[1]["commands_rejected"]) >= 3

        # stop: torque off, latched, reported
        assert call(stop).success
        wait_until(lambda: emulator_stats(ctrl)["last_mode"] == "STOPPED", DDS_TIMEOUT, "STOPPED at the board",
                   spin=spin)
        wait_until(lambda: "stop_requested" in last_diag()[1]["faults"], DDS_TIMEOUT, "stop_requested on /diagnostics",
                   spin=spin)
        d, v = last_diag()
        assert level(d) == 2 and "stop_requested" in d.message
        r = call(enable)
        assert r.success, r.message
        wait_until(lambda: emulator_stats(ctrl)["last_mode"] == "ASSIST", DDS_TIMEOUT, "assist after enable", spin=spin)

        # a board fault flag: latched, enable refused while present, accepted once cleared
        ctl(ctrl, {"set": {"fault_flags": 16}})
        wait_until(lambda: "board_fault" in last_diag()[1]["faults"], DDS_TIMEOUT, "board_fault on /diagnostics",
                   spin=spin)
        d, _ = last_diag()
        assert level(d) == 2 and "ESTOP" in d.message
        wait_until(lambda: emulator_stats(ctrl)["last_mode"] == "STOPPED", DDS_TIMEOUT, "STOPPED at the board",
                   spin=spin)
        r = call(enable)
        assert not r.success and "board_fault" in r.message
        ctl(ctrl, {"set": {"fault_flags": 0}})
        wait_until(lambda: call(enable).success, DDS_TIMEOUT, "enable once the flag is cleared", spin=spin)
        wait_until(lambda: emulator_stats(ctrl)["last_mode"] == "ASSIST", DDS_TIMEOUT, "assist again", spin=spin)
        assert emulator_stats(ctrl)["max_abs_command_nm"] <= 10.0

        # transparent on request: exactly zero torque whatever the controller sends
        def set_transparent(on: bool) -> None:
            ok = transparent.wait_for_service(timeout_sec=DDS_TIMEOUT)
            assert ok, "service /orthosis/set_transparent not available"
            fut = transparent.call_async(SetBool.Request(data=on))
            wait_until(fut.done, DDS_TIMEOUT, "service /orthosis/set_transparent", spin=spin)
            assert fut.result().success

        set_transparent(True)
        wait_until(lambda: emulator_stats(ctrl)["last_mode"] == "TRANSPARENT", DDS_TIMEOUT, "TRANSPARENT at the board",
                   spin=spin)
        set_transparent(False)
        wait_until(lambda: emulator_stats(ctrl)["last_mode"] == "ASSIST", DDS_TIMEOUT, "assist after transparent",
                   spin=spin)

        # a silent board: stale stream latched, joint_states stop, enable once it talks again
        ctl(ctrl, {"set": {"silent": True}})
        wait_until(lambda: "sensor_stale" in last_diag()[1]["faults"], DDS_TIMEOUT, "sensor_stale on /diagnostics",
                   spin=spin)
        n = len(got["js"])
        wait_until(lambda: emulator_stats(ctrl)["last_mode"] == "STOPPED", DDS_TIMEOUT, "STOPPED at the board",
                   spin=spin)
        assert len(got["js"]) - n < 10
        ctl(ctrl, {"set": {"silent": False}})
        wait_until(lambda: call(enable).success, DDS_TIMEOUT, "enable once the board talks again", spin=spin)
        assert emulator_stats(ctrl)["max_abs_command_nm"] <= 10.0
        assert drv.poll() is None, procs.output(drv)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def test_emulator_follows_session_plan(procs):
    """With follow_plan the emulated person stands in a non-walking bout of /session/plan."""
    import rclpy
    from std_msgs.msg import String

    from gait_common.messages import LATCHED_QOS
    from gait_common.plan import Bout, Plan

    host, board, ctrl = free_udp_ports(3)
    procs.start("board_emulator", "--host-port", str(host), "--board-port", str(board), "--control-port", str(ctrl),
                "--plant", "standin", "--follow-plan", "true", "--walking", "true")
    wait_emulator(ctrl)
    assert emulator_stats(ctrl)["walking"] is True
    rclpy.init()
    node = rclpy.create_node("plan_probe")
    try:
        now = time.time()
        plan = Plan("test", (Bout("BSLN", now - 10.0, now + 600.0, walking=False, assist=False,
                                  analysis_start=now - 10.0),))
        pub = node.create_publisher(String, PLAN_TOPIC, LATCHED_QOS)
        pub.publish(String(data=plan.to_json()))
        wait_until(lambda: emulator_stats(ctrl)["walking"] is False, DDS_TIMEOUT, "the emulated person to stand",
                   spin=lambda: rclpy.spin_once(node, timeout_sec=0.05))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
