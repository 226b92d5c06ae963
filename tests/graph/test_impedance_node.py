"""impedance_controller as a real process: one command per phase sample, transparent means zero,
malformed input never produces a torque."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from graph_utils import GraphProbe, joint, phase_msg, plan_json, policy_msg, stride_event
from rclpy.duration import Duration
from rostest_utils import DDS_TIMEOUT, params_overlay
from std_msgs.msg import String

from gait_common.contract import (
    DIAGNOSTICS_TOPIC,
    GAIN_TOPIC,
    JOINT_STATES_TOPIC,
    PHASE_TOPIC,
    PLAN_TOPIC,
    POLICY_TOPIC,
    REFERENCE_TOPIC,
    STRIDE_TOPIC,
    TARGET_TOPIC,
    TORQUE_COMMAND_TOPIC,
)
from gait_common.messages import multiarray_msg
from gait_common.topic_layouts import encode_target

CONFIG = Path(__file__).resolve().parents[2] / "config"
pytestmark = pytest.mark.slow


@pytest.fixture
def probe():
    p = GraphProbe("impedance_probe")
    yield p
    p.close()


def start(procs, *extra):
    return procs.start("impedance_controller", "--ros-args", "--params-file", str(CONFIG / "pi2aan.yaml"), *extra)


def test_commands_stamped_zero_when_transparent_and_policy_applied(procs, probe):
    proc = start(procs)
    # /diagnostics last: once the node's diagnostics reach us, it has matched the other readers too
    probe.sub(TORQUE_COMMAND_TOPIC, GAIN_TOPIC, REFERENCE_TOPIC, DIAGNOSTICS_TOPIC)
    for t in (JOINT_STATES_TOPIC, PHASE_TOPIC, STRIDE_TOPIC, PLAN_TOPIC, TARGET_TOPIC,
              POLICY_TOPIC):
        probe.wait_matched(t)
    probe.pub(PLAN_TOPIC).publish(String(data=plan_json([("BSLN", 0.0, 1.0, False), ("T-1", 1.0, 100.0, True)])))
    probe.pub(TARGET_TOPIC).publish(multiarray_msg(encode_target([math.radians(10.0)] * 200)))
    probe.pub(POLICY_TOPIC).publish(policy_msg(2, [[0.2] * 10] * 10))
    probe.wait(lambda: probe.diag_values("impedance_controller").get("target") == "True", DDS_TIMEOUT,
               "target acknowledged")
    # The target's acknowledgement says nothing about the plan and the policy (other topics, other
    # writers; a first send that reached the node's reader before it matched ours is repaired only
    # at our next heartbeat, seconds later): if they came after the samples, the T-1 samples would
    # be answered without them. Wait until the node's readers have acknowledged them; their
    # callbacks are then queued in the node before any sample is sent.
    for topic in (PLAN_TOPIC, TARGET_TOPIC, POLICY_TOPIC):
        assert probe.pub(topic).wait_for_all_acked(Duration(seconds=DDS_TIMEOUT)), f"{topic} not acknowledged"

    # stride 2 starts at 1.5 s: its /gait/stride event, acknowledged before the samples go out
    probe.pub(STRIDE_TOPIC).publish(stride_event(1.5, 2))
    assert probe.pub(STRIDE_TOPIC).wait_for_all_acked(Duration(seconds=DDS_TIMEOUT)), "/gait/stride not acknowledged"
    samples = [0.5, 0.51, 1.5, 1.51]  # two transparent (BSLN, stride 0), two assisting (T-1, stride 2)
    for t in samples:
        probe.pub(JOINT_STATES_TOPIC).publish(joint(t, ["ankle"], [math.radians(4.0)], [0.0], [0.0]))
        probe.pub(PHASE_TOPIC).publish(phase_msg(t, 1.0))
    probe.wait(lambda: len(probe.got[TORQUE_COMMAND_TOPIC]) >= 4, DDS_TIMEOUT, "4 torque commands")
    cmds = probe.got[TORQUE_COMMAND_TOPIC]
    assert [c.header.stamp.sec + c.header.stamp.nanosec * 1e-9 for c in cmds] == pytest.approx(samples)
    assert [c.name for c in cmds] == [["ankle"]] * 4
    assert cmds[0].effort[0] == 0.0 and cmds[1].effort[0] == 0.0          # exactly zero when transparent
    assert cmds[2].effort[0] == pytest.approx(5.0 * (1 - math.exp(-1.0)))  # (1)-(3) with g = 0.2, 5 deg beyond the band
    assert proc.poll() is None


def test_malformed_input_dropped_with_diagnostic(procs, probe):
    start(procs)
    probe.sub(TORQUE_COMMAND_TOPIC, DIAGNOSTICS_TOPIC)
    for t in (JOINT_STATES_TOPIC, PHASE_TOPIC, PLAN_TOPIC, TARGET_TOPIC,
              POLICY_TOPIC):
        probe.wait_matched(t)
    probe.pub(PLAN_TOPIC).publish(String(data=plan_json([("T-1", 0.0, 100.0, True)])))
    probe.pub(TARGET_TOPIC).publish(multiarray_msg(encode_target([0.1] * 7)))  # wrong length
    probe.pub(POLICY_TOPIC).publish(policy_msg(0, [[0.2] * 9] * 10))                # wrong shape
    bad = [
        (joint(1.0, ["knee"], [0.1], [0.0], [0.0]), phase_msg(1.0, 1.0)),                  # wrong joint name
        (joint(1.01, ["ankle"], [float("nan")], [0.0], [0.0]), phase_msg(1.01, 1.0)),     # NaN angle
        (joint(1.02, ["ankle"], [], [], []), phase_msg(1.02, 1.0)),                        # empty arrays
        (joint(1.03, ["ankle"], [0.0], [0.0], [0.0]), joint(1.03, ["gait_phase"], [float("nan")], [0.0])),  # NaN phase
    ]
    for js, ph in bad:
        probe.pub(JOINT_STATES_TOPIC).publish(js)
        probe.pub(PHASE_TOPIC).publish(ph)
    probe.wait(lambda: int(probe.diag_values("impedance_controller").get("dropped", 0)) >= 6, DDS_TIMEOUT,
               "6 dropped inputs on /diagnostics")
    # No target was accepted, so even a good sample now is transparent: no spike, exactly zero.
    probe.pub(JOINT_STATES_TOPIC).publish(joint(2.0, ["ankle"], [-0.5], [0.0], [0.0]))
    probe.pub(PHASE_TOPIC).publish(phase_msg(2.0, 1.0))
    probe.wait(lambda: len(probe.got[TORQUE_COMMAND_TOPIC]) >= 1, DDS_TIMEOUT, "a command for the good sample")
    assert all(c.effort[0] == 0.0 for c in probe.got[TORQUE_COMMAND_TOPIC])
    d = probe.diag_values("impedance_controller")
    assert d["_level"] in (b"\x01", 1) and "dropped input" in d["_message"]


def test_bad_parameter_refused_at_start(procs, tmp_path):
    bad = params_overlay(tmp_path / "bad.yaml", {"impedance_controller": {"tau_max_nm": -1.0}})
    proc = start(procs, "--params-file", str(bad))
    assert proc.wait(DDS_TIMEOUT) == 2
    out = procs.output(proc)
    assert "tau_max_nm" in out and "(0.0, 50.0]" in out
