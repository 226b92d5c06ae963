"""session_view as a process: its declared parameters, a taken port, and malformed messages shown as
counts on its /diagnostics, never drawn."""

from __future__ import annotations

import json
import math
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from rostest_utils import DDS_TIMEOUT, ProcessGroup, wait_until

from gait_common.contract import DIAGNOSTICS_TOPIC, EPOCH_COST_TOPIC, LANDSCAPE_TOPIC, PHASE_TOPIC

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "graph"))
from graph_utils import GraphProbe, joint  # noqa: E402  (tests/graph: the probe that plays the graph)

from gait_common.messages import multiarray_msg  # noqa: E402
from gait_common.topic_layouts import Dim, MultiArray  # noqa: E402

pytestmark = pytest.mark.slow
CONFIG = ROOT / "config"


def test_parameters_are_what_the_node_declares(tmp_path):
    code = ("import json, rclpy\n"
            "from session_view.view_node import PARAMETERS, ViewNode\n"
            "rclpy.init(args=['x', '--ros-args', '-p', 'port:=0'])\n"
            "n = ViewNode()\n"
            "print(json.dumps([sorted(n._parameters), sorted(PARAMETERS.names()), n.get_name() == PARAMETERS.node]))\n"
            "n.destroy_node(); rclpy.shutdown()\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    declared, listed, same = json.loads(r.stdout.strip().splitlines()[-1])
    assert declared == listed and same


def test_a_taken_port_is_one_line_and_exit_2(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = subprocess.run([str(Path(sys.executable).parent / "session_view"), "--ros-args", "--params-file",
                            str(CONFIG / "view.yaml"), "-p", f"port:={port}"], capture_output=True, text=True,
                           timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    line = r.stderr.strip()
    assert line.count("\n") == 0 and line.startswith("session_view: error: parameters 'address'/'port'"), line
    assert f"127.0.0.1:{port}" in line and "port:=0" in line


def test_malformed_messages_are_counted_not_drawn(tmp_path):
    group = ProcessGroup()
    probe = GraphProbe("view_probe")
    try:
        view = group.start("session_view", "--ros-args", "--params-file", str(CONFIG / "view.yaml"),
                           "-p", "port:=0", log_dir=tmp_path)
        probe.sub(DIAGNOSTICS_TOPIC)
        for topic in (PHASE_TOPIC, LANDSCAPE_TOPIC, EPOCH_COST_TOPIC):
            probe.wait_matched(topic)
        bad = MultiArray((Dim("w_then_g", 2, 4), Dim("kernel", 2, 2)), (0.1, math.nan, 0.1, 0.1))
        from std_msgs.msg import Float64

        def counts() -> dict:
            v = probe.diag_values("session_view")
            return {k: v[k] for k in v if k.startswith("dropped")}

        def send(_i: int) -> None:
            probe.pub(PHASE_TOPIC).publish(joint(1.0, ["gait_phase"], [math.nan], [6.0]))
            probe.pub(LANDSCAPE_TOPIC).publish(multiarray_msg(bad))
            probe.pub(EPOCH_COST_TOPIC).publish(Float64(data=math.inf))

        deadline_what = "the view's /diagnostics to count each malformed topic"
        wait_until(lambda: (send(0), len(counts()) == 3)[1], DDS_TIMEOUT, deadline_what, spin=lambda: probe.spin(0.2))
        v = probe.diag_values("session_view")
        assert v["_message"] == "dropped malformed input" and view.poll() is None
        assert set(counts()) == {"dropped /gait/phase", "dropped /pi2aan/landscape", "dropped /pi2aan/epoch_cost"}
    finally:
        probe.close()
        group.stop_all()
