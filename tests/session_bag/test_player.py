"""session_player: the replay schedule (core) and the node replaying a bag into topics with /clock."""

from __future__ import annotations

import subprocess

import pytest
from rostest_utils import DDS_TIMEOUT, executable, wait_until

from gait_common.config import ConfigError
from gait_common.contract import CLOCK_TOPIC, GAIN_TOPIC, STATE_TOPIC
from session_bag.layout import typestore
from session_bag.player import PlayerConfig, schedule
from session_bag.reader import open_bag
from session_bag.writer import BagWriter


def _float64(x: float) -> bytes:
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Float64 as Float64

    return bytes(typestore().serialize_cdr(Float64(data=x), "std_msgs/msg/Float64"))


def _string(x: str) -> bytes:
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__String as String

    return bytes(typestore().serialize_cdr(String(data=x), "std_msgs/msg/String"))


@pytest.fixture
def bag(tmp_path):
    path = tmp_path / "play"
    with BagWriter(path, fsync=False) as w:
        w.add_topic(STATE_TOPIC, "std_msgs/msg/String", latched=True)
        w.write(STATE_TOPIC, "std_msgs/msg/String", 5_000_000_000, _string("BSLN"))
        for i in range(200):  # 2 s at 100 Hz
            w.write(GAIN_TOPIC, "std_msgs/msg/Float64", 5_000_000_000 + i * 10_000_000, _float64(i))
        w.write(CLOCK_TOPIC, "rosgraph_msgs/msg/Clock", 5_000_000_000, bytes(4))
    return path


def test_schedule_keeps_order_and_divides_time_by_rate(bag):
    with open_bag(bag) as r:
        due = list(schedule(r, rate=4.0))
    assert [d.topic for d in due].count(CLOCK_TOPIC) == 0  # the player makes its own /clock
    gains = [d for d in due if d.topic == GAIN_TOPIC]
    assert len(gains) == 200 and gains[0].wall_s == 0.0
    assert gains[-1].wall_s == pytest.approx(1.99 / 4.0)
    assert all(a.wall_s <= b.wall_s for a, b in zip(due, due[1:]))
    assert [d.data for d in gains] == [_float64(i) for i in range(200)]


def test_schedule_with_offset_keeps_latched_topics(bag):
    with open_bag(bag) as r:
        due = list(schedule(r, rate=1.0, start_offset_s=1.0))
    assert due[0].topic == STATE_TOPIC and due[0].wall_s == 0.0
    gains = [d for d in due if d.topic == GAIN_TOPIC]
    assert len(gains) == 100 and gains[0].wall_s == pytest.approx(0.0)


def test_schedule_refuses_a_bad_rate(bag):
    with open_bag(bag) as r, pytest.raises(ValueError, match="rate"):
        list(schedule(r, rate=0.0))
    with pytest.raises(ConfigError, match="rate"):
        PlayerConfig(bag=str(bag), rate=-1.0)


@pytest.mark.slow
def test_player_node_replays_bytes_and_clock(bag, procs):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64, String

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("player_test", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    got: list[bytes] = []
    clocks: list[int] = []
    states: list[bytes] = []
    try:
        node.create_subscription(Float64, GAIN_TOPIC, got.append,
                                 QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE), raw=True)
        node.create_subscription(String, STATE_TOPIC, states.append,
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                            durability=DurabilityPolicy.TRANSIENT_LOCAL), raw=True)
        # depth 1000 on every reader: the test's executor, on a loaded machine, may fall behind a 400 Hz
        # replay by more than 100 messages; what is tested is that the player sends each one
        node.create_subscription(Clock, CLOCK_TOPIC, lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
                                 QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        # Every message must arrive: the player waits (deadline wait_subscribers_s) for our readers to
        # match before it plays and (deadline ack_timeout_s) for them to acknowledge before it exits.
        # Without the second wait a stress run lost the last message about one run in five.
        proc = procs.start("session_player", "--ros-args", "-p", f"bag:={bag}", "-p", "rate:=4.0",
                           "-p", "wait_subscribers_s:=30.0")
        try:
            # the player exits once every reader acknowledged every message: then all 200 of each are in
            # our readers' queues, and the executor hands them over as fast as the machine lets it
            wait_until(lambda: proc.poll() is not None and len(got) >= 200 and len(clocks) >= 200, DDS_TIMEOUT,
                       "the player to replay the bag and exit",
                       spin=lambda: ex.spin_once(timeout_sec=0.05))
        except AssertionError as exc:
            have = {bytes(g) for g in got}
            missing = [i for i in range(200) if _float64(i) not in have]
            raise AssertionError(f"{exc} (player exit code {proc.poll()}, {len(got)} of 200 /impedance/gain, "
                                 f"missing {missing[:10]}, {len(states)} /session/state, {len(clocks)} /clock)\n"
                                 f"{procs.output(proc)}") from None
        assert proc.returncode == 0, procs.output(proc)
        assert [bytes(g) for g in got] == [_float64(i) for i in range(200)]
        assert len(states) == 1
        # the player starts once our three readers are matched and stay so (SETTLE_S): every /clock
        # tick arrives, from the bag's first stamp (a stress run once lost the first when playback
        # began between the discovery of two of our readers)
        stamps = [5_000_000_000 + i * 10_000_000 for i in range(200)]
        assert clocks == stamps, clocks[:5]
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def test_player_help_and_bad_bag(tmp_path):
    out = subprocess.run([executable("session_player"), "--help"], capture_output=True, text=True, timeout=30)
    assert out.returncode == 0 and "rate" in out.stdout
    out = subprocess.run([executable("session_player"), "--ros-args", "-p", f"bag:={tmp_path / 'nope'}"],
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 2 and "nope" in out.stderr and "Traceback" not in out.stderr
