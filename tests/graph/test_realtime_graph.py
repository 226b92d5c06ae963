"""The control path in real time: sim (wall-clock timer) → phase estimator → impedance → sim."""

from __future__ import annotations

from pathlib import Path

import pytest
from graph_utils import GraphProbe
from rostest_utils import DDS_TIMEOUT, params_overlay

from gait_common.contract import JOINT_STATES_TOPIC, TORQUE_COMMAND_TOPIC

CONFIG = Path(__file__).resolve().parents[2] / "config"
pytestmark = pytest.mark.slow


@pytest.mark.parametrize("rate", [100.0, 400.0])
def test_every_sample_answered_in_real_time(procs, tmp_path, rate):
    overlay = params_overlay(tmp_path / "ov.yaml", {
        "orthosis_sim": {"lockstep": False, "sample_rate_hz": rate, "physics_rate_hz": 2000.0 if rate > 200 else 1000.0,
                         "wait_for_plan": False, "min_subscribers": 3},
        "phase_estimator": {"sample_rate_hz": rate},
    })
    probe = GraphProbe("rt_probe")
    try:
        probe.sub(JOINT_STATES_TOPIC, TORQUE_COMMAND_TOPIC)
        for exe, cfg in [("phase_estimator", "gait_phase.yaml"), ("impedance_controller", "pi2aan.yaml"),
                         ("orthosis_sim_node", "orthosis_sim.yaml")]:
            procs.start(exe, "--ros-args", "--params-file", str(CONFIG / cfg), "--params-file", str(overlay))
        n = int(3 * rate)
        probe.wait(lambda: len(probe.got[TORQUE_COMMAND_TOPIC]) >= n, DDS_TIMEOUT, f"{n} torque commands")
        cmds = list(probe.got[TORQUE_COMMAND_TOPIC])

        def unanswered() -> list:
            samples = {(m.header.stamp.sec, m.header.stamp.nanosec) for m in probe.got[JOINT_STATES_TOPIC]}
            return [c for c in cmds if (c.header.stamp.sec, c.header.stamp.nanosec) not in samples]

        # A command and its sample reach us by different paths (sim → phase → impedance → us, and
        # sim → us), and the command can be taken first: wait for the samples of the commands we
        # have, then every one of them must have answered a sample the sim sent.
        try:
            probe.wait(lambda: not unanswered(), DDS_TIMEOUT, "the sample of every command")
        except AssertionError:
            pass
        assert not unanswered(), f"a command answered no sample: {unanswered()[:3]}"
        # no plan: the session is transparent, so every command is exactly zero
        assert all(c.effort[0] == 0.0 for c in cmds)
    finally:
        probe.close()
