"""session_recorder as a process: byte-identical record → read back, one file per bout, offered
QoS from the graph, a rosbag2 record per file, clean stop; SIGKILL mid-stream + recover loses
at most ~2 s (measured)."""

from __future__ import annotations

import os
import signal
import subprocess
import time

import numpy as np
import pytest
from rostest_utils import DDS_TIMEOUT, executable, wait_until

from gait_common.contract import CLOCK_TOPIC, DIAGNOSTICS_TOPIC, JOINT_STATES_TOPIC, PLAN_TOPIC, STATE_TOPIC
from session_bag.integrity import check_file
from session_bag.layout import typestore
from session_bag.reader import DamagedBagError, open_bag
from session_bag.recovery import recover

pytestmark = pytest.mark.slow

RATE_HZ = 400.0


@pytest.fixture
def ros_node():
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("recorder_test", context=ctx)
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        yield node, ex
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def _joint_state_bytes(i: int) -> tuple[bytes, int]:
    """A JointState at sample i of a 400 Hz stream, serialised with rosbags (stamp in ns too)."""
    from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
    from rosbags.typesys.stores.ros2_jazzy import sensor_msgs__msg__JointState as JointState
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Header as Header

    ns = 1_000_000_000 + int(i * 1e9 / RATE_HZ)
    msg = JointState(
        header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="ankle"),
        name=["ankle"],
        position=np.array([0.1 * np.sin(i / 40.0)]),
        velocity=np.array([float(i)]),
        effort=np.array([0.5]),
    )
    return bytes(typestore().serialize_cdr(msg, "sensor_msgs/msg/JointState")), ns


def _string_bytes(text: str) -> bytes:
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__String as String

    return bytes(typestore().serialize_cdr(String(data=text), "std_msgs/msg/String"))


#: walking bouts and, between them, a pause the plan marks as not walking ("stand": not one of the
#: names the recorder knows without a plan, so only the plan can tell it is no bout)
PLAN = [("BSLN", True), ("stand", False), ("T-1", True), ("stand2", False), ("T-2", True)]


def _plan_bytes() -> bytes:
    import json

    bouts = [{"label": lab, "start": float(k), "end": k + 1.0, "walking": w, "assist": False}
             for k, (lab, w) in enumerate(PLAN)]
    return _string_bytes(json.dumps({"profile": "t", "bouts": bouts}))


def _recorder_counts(node, ex):
    """Latest per-topic counts the recorder reports on /diagnostics."""
    from diagnostic_msgs.msg import DiagnosticArray

    seen: dict[str, int] = {}

    def cb(msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.hardware_id == "session_recorder":
                for kv in st.values:
                    if kv.key.startswith("count "):
                        seen[kv.key[6:]] = int(kv.value)

    node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, cb, 10)
    return seen


def _start_publishers(node, ex):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    # keep every sample of the longest stream (1600) until acknowledged: with a shorter KEEP_LAST a
    # recorder that lags for a while under load loses the oldest ones on our side, not its own
    js = node.create_publisher(JointState, JOINT_STATES_TOPIC,
                               QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE))
    plan = node.create_publisher(
        String, PLAN_TOPIC,
        QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL),
    )
    return js, plan


def _start_state(node):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    return node.create_publisher(
        String, STATE_TOPIC,
        QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL),
    )


def _publish_stream(js, ex, n: int, start: int = 0) -> list[tuple[bytes, int]]:
    """Publish n samples paced at 400 Hz (pacing, not waiting: the stream's own rate)."""
    sent = []
    t0 = time.monotonic()
    for i in range(start, start + n):
        data, ns = _joint_state_bytes(i)
        js.publish(data)
        sent.append((data, ns))
        ex.spin_once(timeout_sec=0)
        delay = t0 + (i - start + 1) / RATE_HZ - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    return sent


def _start_recorder(procs, tmp_path, name, fsync: bool = False):
    return procs.start(
        "session_recorder", "--ros-args", "-p", f"output_dir:={tmp_path}", "-p", f"session_name:={name}",
        "-p", f"fsync:={'true' if fsync else 'false'}",
    )


def test_record_read_back_byte_identical_and_clean_stop(procs, tmp_path, ros_node):
    node, ex = ros_node
    js, plan = _start_publishers(node, ex)
    plan.publish(_plan_bytes())  # latched before the recorder exists: transient-local must deliver it
    proc = _start_recorder(procs, tmp_path, "s1")
    counts = _recorder_counts(node, ex)
    wait_until(lambda: js.get_subscription_count() > 0, DDS_TIMEOUT, "the recorder to subscribe /orthosis/joint_states",
               spin=lambda: ex.spin_once(timeout_sec=0.05))
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    clock = node.create_publisher(Clock, CLOCK_TOPIC, QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    wait_until(lambda: clock.get_subscription_count() > 0, DDS_TIMEOUT,
               "the recorder to discover /clock and subscribe it", spin=lambda: ex.spin_once(timeout_sec=0.05))
    state = _start_state(node)
    wait_until(lambda: state.get_subscription_count() > 0, DDS_TIMEOUT, "the recorder to subscribe /session/state",
               spin=lambda: ex.spin_once(timeout_sec=0.05))
    sent = []
    late_pub = None
    for k, (bout, _) in enumerate(PLAN):
        state.publish(_string_bytes(bout))
        n_state = k + 1
        wait_until(lambda n_state=n_state: counts.get(STATE_TOPIC, 0) >= n_state, DDS_TIMEOUT,
                   f"the recorder to report /session/state {bout}", spin=lambda: ex.spin_once(timeout_sec=0.05))
        sent += _publish_stream(js, ex, 240, start=len(sent))
        if late_pub is None:  # a publisher that appears mid-bag: the recorded QoS must not change
            from rclpy.qos import QoSProfile, ReliabilityPolicy
            from sensor_msgs.msg import JointState

            late_pub = node.create_publisher(JointState, JOINT_STATES_TOPIC,
                                             QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT))
    for i in range(50):
        msg = Clock()
        msg.clock.sec = i
        clock.publish(msg)
    wait_until(lambda: counts.get(JOINT_STATES_TOPIC, 0) >= len(sent) and counts.get(CLOCK_TOPIC, 0) >= 50,
               DDS_TIMEOUT, "the recorder to report every joint state and /clock",
               spin=lambda: ex.spin_once(timeout_sec=0.05))
    os.killpg(proc.pid, signal.SIGTERM)
    assert proc.wait(DDS_TIMEOUT) == 0, procs.output(proc)
    with open_bag(tmp_path / "s1") as reader:
        got = [d for t, _, _, d in reader.raw([JOINT_STATES_TOPIC])]
        plans = [d for t, _, _, d in reader.raw([PLAN_TOPIC])]
        qos = reader.qos(PLAN_TOPIC)
        clock_qos = reader.qos(CLOCK_TOPIC)
        n_clock = reader.message_counts.get(CLOCK_TOPIC, 0)
        files = sorted((tmp_path / "s1").glob("*.mcap"))
    assert [bytes(g) for g in got] == [d for d, _ in sent]  # none lost, none altered, in order
    # The middleware pads a serialised payload to a multiple of 4 bytes (Fast DDS); the recorder
    # keeps exactly what it delivered: the sent bytes followed by at most 3 zero bytes.
    assert len(plans) == 1
    sent_plan = _plan_bytes()
    assert bytes(plans[0][: len(sent_plan)]) == sent_plan
    assert set(bytes(plans[0][len(sent_plan):])) <= {0} and len(plans[0]) - len(sent_plan) < 4
    assert qos and qos[0].durability.name == "TRANSIENT_LOCAL"
    # one file per bout (BSLN, T-1, T-2), each with the break after it
    assert [f.name for f in files] == ["s1_0.mcap", "s1_1.mcap", "s1_2.mcap"]
    assert n_clock == 50 and clock_qos[0].reliability.name == "RELIABLE"  # the publisher's QoS, recorded as offered
    # offered QoS as the graph reports the publishers' (rosbag2 does the same): our joint-state
    # publisher is KEEP_LAST 2000, which the graph reports as history unknown, depth 0
    from rosbags.rosbag2.metadata import dump_qos_v9

    js_qos = dump_qos_v9(reader_qos := qos_of(tmp_path / "s1", JOINT_STATES_TOPIC))
    assert len(reader_qos) == 1 and js_qos[0]["reliability"] == "reliable" and js_qos[0]["depth"] == 0
    assert js_qos[0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}  # infinite, as RMW_DURATION_INFINITE
    # rosbags matches each file's channels to metadata.yaml's topics by QoS: every message is read
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "s1"]) as r:
        per_topic: dict[str, int] = {}
        for con, _, _ in r.messages():
            per_topic[con.topic] = per_topic.get(con.topic, 0) + 1
        assert per_topic == {c.topic: c.msgcount for c in r.connections if c.msgcount}
    meta = (tmp_path / "s1" / "metadata.yaml").read_text()
    assert "2147483647" not in meta and "4294967295" not in meta  # one spelling of "infinite"
    # every file: a rosbag2 Metadata record, chunk CRCs that check, under mcap's own reader
    from mcap.reader import make_reader

    for f in files:
        with open(f, "rb") as fh:
            r = make_reader(fh, validate_crcs=True)
            records = {m.name: m.metadata for m in r.iter_metadata()}
            n = sum(1 for _ in r.iter_messages())
        assert n > 0 and "ros_distro: jazzy" in records["rosbag2"]["serialized_metadata"], f
        assert f.name in records["rosbag2"]["serialized_metadata"]


def qos_of(bag, topic):
    with open_bag(bag) as reader:
        return reader.qos(topic)


def test_sigkilled_recorder_loses_at_most_two_seconds(procs, tmp_path, ros_node):
    """SIGKILL while the stream runs (fsync on, as in a session): the bag on disk is salvaged up to
    its last complete chunk, and what is lost is only the last ~2 s of what was sent before the kill."""
    node, ex = ros_node
    js, plan = _start_publishers(node, ex)
    state = _start_state(node)
    plan.publish(_plan_bytes())
    proc = _start_recorder(procs, tmp_path, "killed", fsync=True)
    counts = _recorder_counts(node, ex)
    wait_until(lambda: js.get_subscription_count() > 0 and state.get_subscription_count() > 0, DDS_TIMEOUT,
               "the recorder to subscribe", spin=lambda: ex.spin_once(timeout_sec=0.05))
    state.publish(_string_bytes("BSLN"))
    sent = _publish_stream(js, ex, 400)
    # the recorder has BSLN's second; T-1 starts a file, is streamed and the recorder killed mid-stream
    wait_until(lambda: counts.get(JOINT_STATES_TOPIC, 0) >= 400, DDS_TIMEOUT,
               "the recorder to report the first second", spin=lambda: ex.spin_once(timeout_sec=0.05))
    state.publish(_string_bytes("T-1"))
    wait_until(lambda: counts.get(STATE_TOPIC, 0) >= 2, DDS_TIMEOUT,
               "the recorder to report T-1", spin=lambda: ex.spin_once(timeout_sec=0.05))
    sent += _publish_stream(js, ex, 1800, start=len(sent))  # 4.5 s more: the kill lands inside a chunk
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(DDS_TIMEOUT)
    bag = tmp_path / "killed"
    files = sorted(bag.glob("*.mcap"))
    assert [f.name for f in files] == ["killed_0.mcap", "killed_1.mcap"]  # BSLN's, closed; T-1's, open
    assert check_file(files[0]).ok and check_file(files[1]).truncated
    # the killed recorder's open file is named, with the command that adds it (issue 27): never read as
    # if the bag ended with BSLN's closed file
    with pytest.raises(DamagedBagError, match=r"killed_1\.mcap: not listed in metadata\.yaml, unclosed .*"
                                              r"run: pi2aan-bag-recover"):
        open_bag(bag)
    report = recover(bag)
    assert list(report.salvaged) == ["killed_1.mcap"]  # only the open file is rewritten
    assert report.salvaged and report.backups  # the truncated file was rewritten, the original kept
    with open_bag(bag) as reader:
        got = [bytes(d) for _, _, _, d in reader.raw([JOINT_STATES_TOPIC])]
    sent_bytes = [d for d, _ in sent]
    assert got == sent_bytes[: len(got)]  # a prefix, byte-identical
    lost = sent[len(got):]
    lost_s = len(lost) / RATE_HZ
    print(f"SIGKILL mid-stream: {len(lost)} of {len(sent)} joint states lost ({lost_s:.2f} s of data); "
          f"{report.text()}")
    assert lost_s <= 2.0, f"lost {lost_s:.2f} s of data: more than 2 s ({report.text()})"
    from mcap.reader import make_reader

    with open(files[1], "rb") as fh:  # the recovered file checks under mcap's reader, with its rosbag2 record
        r = make_reader(fh, validate_crcs=True)
        assert sum(1 for _ in r.iter_messages(topics=[JOINT_STATES_TOPIC])) == len(got) - 400
        assert any(m.name == "rosbag2" for m in r.iter_metadata())


def test_recorder_help_exits_zero_without_ros():
    out = subprocess.run([executable("session_recorder"), "--help"], capture_output=True, text=True, timeout=30)
    assert out.returncode == 0 and "split_seconds" in out.stdout


def test_recorder_refuses_a_bad_parameter(tmp_path):
    out = subprocess.run(
        [executable("session_recorder"), "--ros-args", "-p", f"output_dir:={tmp_path}", "-p", "split_seconds:=0.0"],
        capture_output=True, text=True, timeout=30,
    )
    assert out.returncode == 2 and "split_seconds" in out.stderr
