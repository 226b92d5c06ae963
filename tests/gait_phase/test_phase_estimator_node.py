"""Topic-level tests of the ``phase_estimator`` node in its own process."""

from __future__ import annotations

import math
import time

import pytest
from gait_phase_synth import walk
from rostest_utils import DDS_TIMEOUT, handshake, wait_until

from gait_common.contract import (
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    HEEL_STRIKE_TOPIC,
    JOINT_STATES_TOPIC,
    PHASE_TOPIC,
    STRIDE_TOPIC,
)
from gait_phase import PhaseEstimator, PhaseEstimatorConfig, stamp_to_seconds

pytestmark = pytest.mark.slow

NAMES = ["gait_phase"]


# the `ros` fixture (a peer node and its spin) is in tests/conftest.py


def _stamp(t: float):
    from builtin_interfaces.msg import Time

    sec = int(math.floor(t))
    return Time(sec=sec, nanosec=int(round((t - sec) * 1e9)))


@pytest.mark.parametrize("sim_time", [False, True])
def test_every_valid_sample_gets_one_phase_with_its_stamp_and_bad_inputs_are_counted(procs, ros, repo_root, sim_time):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    node, spin = ros
    args = ["--ros-args", "--params-file", str(repo_root / "config" / "gait_phase.yaml")]
    if sim_time:
        args += ["-p", "use_sim_time:=true"]
    proc = procs.start("phase_estimator", *args)
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE)
    js_pub = node.create_publisher(JointState, JOINT_STATES_TOPIC, qos)
    hs_pub = node.create_publisher(Header, HEEL_STRIKE_TOPIC, qos)
    clock_pub = None
    if sim_time:
        from rosgraph_msgs.msg import Clock

        clock_pub = node.create_publisher(Clock, CLOCK_TOPIC, 10)
    else:
        Clock = None
    got: list = []
    diags: list = []
    strides: list = []
    node.create_subscription(DiagnosticArray, STRIDE_TOPIC, strides.append, qos)
    node.create_subscription(JointState, PHASE_TOPIC, got.append, qos)
    node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, diags.append, 10)
    wait_until(
        lambda: js_pub.get_subscription_count() >= 1 and hs_pub.get_subscription_count() >= 1
        and node.count_publishers(PHASE_TOPIC) >= 1,
        DDS_TIMEOUT,
        "phase_estimator to match /orthosis/joint_states, /orthosis/heel_strike and /gait/phase",
        spin=spin,
    )
    assert proc.poll() is None, procs.output(proc)

    def status_values():
        out = []
        for arr in diags:
            for st in arr.status:
                if "phase_estimator" in st.name:
                    out.append({kv.key: kv.value for kv in st.values})
        return out

    ref = PhaseEstimator(PhaseEstimatorConfig.from_params_file(repo_root / "config" / "gait_phase.yaml"))
    expected = []  # (stamp seconds, sample)
    # Warm-up: both input paths are live in the node before the sequence starts (a message sent
    # right after matching can otherwise arrive after a later one on the other topic).
    # Malformed heel strikes (stamp 0, dropped and counted) until one's count comes back on
    # /diagnostics: the node's /diagnostics writer may match our reader only after the first has
    # been counted, and its on-fault status is then lost; with use_sim_time the 1 s status timer
    # does not run either (no /clock yet), so nothing else would ever say it. Once a status has
    # arrived, the node has also matched our /gait/phase reader: that reader was created before
    # the /diagnostics one, and a participant's endpoint announcements arrive reliably and in order.
    def heel_strikes_counted() -> int:
        return max((int(v.get("dropped_heel_strike_malformed", 0)) for v in status_values()), default=0)

    warm_hs = handshake(lambda _: hs_pub.publish(Header()), lambda: heel_strikes_counted() >= 1,
                        "/diagnostics counting a warm-up heel strike", spin)
    warm = JointState(name=["ankle"], position=[0.0], velocity=[0.0], effort=[0.0])
    warm.header.stamp = _stamp(10.0)
    js_pub.publish(warm)
    expected.append((10.0, ref.update(10.0, 0.0)))
    wait_until(lambda: len(got) >= 1, DDS_TIMEOUT, "/gait/phase for the warm-up sample", spin=spin)

    w = walk(seed=3, n_strides=4, fs=100.0, t0=50.0)
    hs = list(w.heel_strikes)
    bad_at = {40: "no_ankle", 80: "nan", 120: "backwards"}
    last_stamp = None
    j = 0
    for n, (t, th) in enumerate(zip(w.t.tolist(), w.theta.tolist())):
        while j < len(hs) and hs[j] <= t:
            stamp = _stamp(hs[j])
            hs_pub.publish(Header(stamp=stamp))
            ref.heel_strike(stamp_to_seconds(stamp.sec, stamp.nanosec))
            j += 1
        if n == 60:
            hs_pub.publish(Header())  # stamp 0: malformed
        kind = bad_at.get(n)
        if kind is not None:
            msg = JointState(name=["ankle"], position=[th], velocity=[0.0], effort=[0.0])
            msg.header.stamp = _stamp(t)
            if kind == "no_ankle":
                msg.name = ["knee"]
            elif kind == "nan":
                msg.position = [math.nan]
            else:
                msg.header.stamp = _stamp(last_stamp - 0.5)
            js_pub.publish(msg)
        stamp = _stamp(t)
        if clock_pub is not None:
            clock_pub.publish(Clock(clock=stamp))
        msg = JointState(name=["ankle"], position=[th], velocity=[0.0], effort=[0.0])
        msg.header.stamp = stamp
        js_pub.publish(msg)
        ts = stamp_to_seconds(stamp.sec, stamp.nanosec)
        expected.append((ts, ref.update(ts, th)))
        last_stamp = t
        if n % 10 == 9:
            wait_until(lambda: len(got) >= len(expected), DDS_TIMEOUT, f"/gait/phase for sample {n}", spin=spin)
    wait_until(lambda: len(got) >= len(expected), DDS_TIMEOUT, "the last /gait/phase", spin=spin)
    deadline = time.monotonic() + 0.5
    while time.monotonic() < deadline:  # nothing extra may arrive
        spin()

    assert len(got) == len(expected)
    for out, (ts, s) in zip(got, expected):
        assert stamp_to_seconds(out.header.stamp.sec, out.header.stamp.nanosec) == ts
        assert list(out.name) == NAMES
        assert len(out.position) == 1 and len(out.velocity) == 1 and len(out.effort) == 0
        # the node and the in-process core agree (DESIGN.md, per-sample determinism)
        assert out.position[0] == pytest.approx(s.phi, abs=1e-9)
        assert out.velocity[0] == pytest.approx(s.omega, abs=1e-9)
        assert 0.0 <= out.position[0] < 2.0 * math.pi
    # one /gait/stride event per new stride, stamped with its first sample, in order
    from gait_common.messages import stride_pairs
    from gait_common.topic_layouts import decode_stride

    want = [(ts, s.stride_index, s.last_stride_valid) for ts, s in expected if s.new_stride]
    wait_until(lambda: len(strides) >= len(want), DDS_TIMEOUT, "every /gait/stride event", spin=spin)
    got_strides = [(stamp_to_seconds(m.header.stamp.sec, m.header.stamp.nanosec), *decode_stride(stride_pairs(m)))
                   for m in strides]
    assert got_strides == want
    assert len(want) >= 2 and want[-1][1] >= 2  # strides were segmented

    def counted():
        for v in status_values():
            if (v.get("dropped_no_ankle") == "1" and v.get("dropped_nan") == "1"
                    and v.get("dropped_stamp_backwards") == "1"
                    and v.get("dropped_heel_strike_malformed") == str(warm_hs + 1)):  # each sent one counted
                return v
        return None

    wait_until(lambda: counted() is not None, DDS_TIMEOUT,
               "/diagnostics counting one dropped message of each kind", spin=spin)
    v = counted()
    for key in ("converged", "frequency_hz", "last_heel_strike_phase_error_rad"):
        assert key in v
    assert float(v["frequency_hz"]) > 0.0
    assert float(v["sample_period_measured_s"]) == pytest.approx(0.01, rel=0.01)
    assert proc.poll() is None


def test_a_sample_rate_that_disagrees_with_the_stamps_is_reported(procs, ros):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from sensor_msgs.msg import JointState

    from gait_common.messages import SAMPLE_QOS

    node, spin = ros
    proc = procs.start("phase_estimator", "--ros-args", "-p", "sample_rate_hz:=400.0")
    pub = node.create_publisher(JointState, JOINT_STATES_TOPIC, SAMPLE_QOS)
    got, diags = [], []
    node.create_subscription(JointState, PHASE_TOPIC, got.append, SAMPLE_QOS)
    node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, diags.append, 10)
    wait_until(lambda: pub.get_subscription_count() >= 1 and node.count_publishers(PHASE_TOPIC) >= 1, DDS_TIMEOUT,
               "phase_estimator to match", spin=spin)

    def send(k: int):
        msg = JointState(name=["ankle"], position=[0.1 * math.sin(k / 10.0)])
        msg.header.stamp = _stamp(20.0 + k * 0.01)  # 100 Hz
        pub.publish(msg)
        return msg.header.stamp

    def answered(stamp) -> bool:
        return any(out.header.stamp == stamp for out in got)

    # The two matches above are this side's view only: the node's /gait/phase writer may match our
    # reader later, and what it publishes before that never reaches us. Samples until one is
    # answered (consecutive 100 Hz stamps, so every gap the node measures is 10 ms).
    first = handshake(send, lambda: len(got) > 0, "/gait/phase answering a first sample", spin)
    for k in range(first, first + 30):
        stamp = send(k)
        wait_until(lambda stamp=stamp: answered(stamp), DDS_TIMEOUT, f"/gait/phase for sample {k}", spin=spin)
    assert proc.poll() is None, procs.output(proc)

    def warned():
        return any("sample_rate_hz" in st.message and st.level == DiagnosticStatus.WARN
                   for arr in diags for st in arr.status if "phase_estimator" in st.name)

    wait_until(warned, DDS_TIMEOUT, "/diagnostics warning that the stamps disagree with sample_rate_hz", spin=spin)


def test_bad_parameter_exits_2_naming_it(procs):
    proc = procs.start("phase_estimator", "--ros-args", "-p", "sample_rate_hz:=-1.0")
    wait_until(lambda: proc.poll() is not None, DDS_TIMEOUT, "phase_estimator to exit on a bad parameter")
    out = procs.output(proc)
    assert proc.returncode == 2, out
    assert "error:" in out and "sample_rate_hz" in out


def test_help_prints_usage_without_ros(procs):
    proc = procs.start("phase_estimator", "--help")
    wait_until(lambda: proc.poll() is not None, DDS_TIMEOUT, "phase_estimator --help to exit")
    out = procs.output(proc)
    assert proc.returncode == 0, out
    assert PHASE_TOPIC in out and "sample_rate_hz" in out
