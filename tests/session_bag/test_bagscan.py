"""The column read of a bag's MCAP chunks (session_bag.scan) gives what rosbags gives."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from synthetic_session import SyntheticSession, write_session

from gait_common.contract import JOINT_STATES_TOPIC
from session_analysis import session_data as analysis
from session_bag.layout import BagError, typestore
from session_bag.reader import DamagedBagError, bag_files, open_bag
from session_bag.scan import ScanError, scan
from session_bag.writer import BagWriter


def _joint_state(t_ns: int, names: list[str], pos: list[float]) -> bytes:
    from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
    from rosbags.typesys.stores.ros2_jazzy import sensor_msgs__msg__JointState as JointState
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Header as Header

    n = len(names)
    msg = JointState(header=Header(stamp=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9), frame_id=""), name=names,
                     position=np.array(pos, dtype=float), velocity=np.zeros(n), effort=np.zeros(n))
    return bytes(typestore().serialize_cdr(msg, "sensor_msgs/msg/JointState"))


@pytest.fixture(scope="module")
def odd_bag(tmp_path_factory) -> Path:
    """A synthetic session plus joint states of every kind the reader must sort out: another
    layout (two joints, the ankle second), a NaN position, a truncated payload, no ankle at all."""
    bag = tmp_path_factory.mktemp("odd") / "s"
    write_session(bag, SyntheticSession(), split_seconds=30.0)
    extra = bag.parent / "extra"
    with BagWriter(extra, split_seconds=30.0, chunk_bytes=4000, fsync=False) as w:
        t0 = 5_000_000_000
        for i in range(600):
            ns = t0 + i * 10_000_000 + 3_000_000  # between the session's own samples
            kind = i % 6
            if kind == 0:
                data = _joint_state(ns, ["knee", "ankle"], [0.5, 0.01 * i])
            elif kind == 1:
                data = _joint_state(ns, ["ankle"], [float("nan")])
            elif kind == 2:
                data = _joint_state(ns, ["ankle"], [0.02 * i])[:30]
            elif kind == 3:
                data = _joint_state(ns, ["hip"], [1.0])
            else:
                data = _joint_state(ns, ["ankle"], [-0.01 * i])
            w.write(JOINT_STATES_TOPIC, "sensor_msgs/msg/JointState", ns, data)
    # one bag of both: the session's files and the extra file, listed in its metadata
    import yaml

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    for f in sorted(extra.glob("*.mcap")):
        target = bag / f"zz_{f.name}"
        f.rename(target)
        info["relative_file_paths"].append(target.name)
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))
    return bag


def _slow(monkeypatch, bag: Path) -> analysis.SessionData:
    def no_scan(*_a, **_k):
        raise ScanError("forced")

    with monkeypatch.context() as m:
        m.setattr(analysis, "scan", no_scan)
        return analysis.load_session(bag)


def test_scan_gives_the_messages_rosbags_gives(odd_bag):
    found = scan(bag_files(odd_bag), analysis.TOPICS)
    with open_bag(odd_bag) as r:
        want: dict[str, list] = {}
        for topic, _, ns, data in r.raw(analysis.TOPICS):
            want.setdefault(topic, []).append((ns, bytes(data)))
        assert found.message_count == sum(1 for _ in r.raw())  # (metadata.yaml's count is not updated here)
        assert found.topics == r.topics
    assert set(found.records) == set(want)
    for topic, rec in found.records.items():
        got = [(int(rec.log_time_ns[k]), rec.payload(k)) for k in range(len(rec))]
        # in log-time order; rosbags reads file after file, and the extra files overlap in time
        assert got == sorted(want[topic], key=lambda m: m[0]), topic


def test_load_session_reads_the_same_either_way(odd_bag, monkeypatch):
    fast = analysis.load_session(odd_bag)
    slow = _slow(monkeypatch, odd_bag)
    for name in ("t", "theta", "heel_strikes"):
        assert np.array_equal(getattr(fast, name), getattr(slow, name)), name
    assert fast.dropped == slow.dropped
    # 600 extra joint states: per 6, one NaN, one truncated, one without an ankle are dropped
    assert fast.dropped[JOINT_STATES_TOPIC] == 300
    assert fast.costs == slow.costs and fast.modes == slow.modes
    assert [(t, w.tolist(), g.tolist()) for t, w, g in fast.landscapes] == \
        [(t, w.tolist(), g.tolist()) for t, w, g in slow.landscapes]
    assert [(t, a.tolist()) for t, a in fast.targets] == [(t, a.tolist()) for t, a in slow.targets]
    # the two-joint layout is read at its own offset: the ankle, not the knee
    k = np.flatnonzero(np.isclose(fast.t, 5.003))
    assert k.size == 1 and fast.theta[k[0]] == 0.0


def test_column_and_equal_bytes_worked_values():
    from session_bag.scan import Records

    buf = np.frombuffer(bytes(range(40)), dtype=np.uint8)
    rec = Records("/x", buf, np.array([0, 1]), np.array([3, 20]), np.array([12, 12]))
    assert rec.column(1, "<u2").tolist() == [4 + 5 * 256, 21 + 22 * 256]
    assert rec.equal_bytes(2, bytes(range(5, 14))).tolist() == [True, False]  # 9 bytes: 8 + an overlapping word
    assert rec.equal_bytes(0, bytes([20, 21])).tolist() == [False, True]
    assert rec.equal_bytes(5, bytes(range(8, 16))).tolist() == [False, False]  # runs past both payloads


def test_a_file_without_statistics_is_left_to_the_ordinary_reader(tmp_path):
    from mcap.writer import Writer

    bag = tmp_path / "s"
    write_session(bag, SyntheticSession(), split_seconds=1e6)
    (f,) = bag_files(bag)
    with open_bag(bag) as r:
        msgs = list(r.raw())
    with open(f, "wb") as out:  # the same messages, no statistics record
        w = Writer(out, use_statistics=False)
        w.start("ros2", "rosbag2")
        ids: dict[str, int] = {}
        for topic, msgtype, ns, data in msgs:
            if topic not in ids:
                sid = w.register_schema(msgtype, "ros2msg", b"")
                ids[topic] = w.register_channel(topic, "cdr", sid, {"offered_qos_profiles": ""})
            w.add_message(ids[topic], ns, bytes(data), ns)
        w.finish()
    with pytest.raises(ScanError, match="statistics"):
        scan([f], analysis.TOPICS)
    # rosbags reads no message of these channels (they lack rosbag2's metadata): an error naming the bag
    with pytest.raises(BagError, match=str(bag)):
        analysis.load_session(bag)


def test_a_corrupt_chunk_is_an_error_naming_the_file_and_the_chunk(tmp_path):
    """The chunk reader checks each chunk's CRC itself: a damaged chunk is never a silent fallback."""
    bag = tmp_path / "s"
    write_session(bag, SyntheticSession(), split_seconds=1e6)
    (f,) = bag_files(bag)
    data = bytearray(f.read_bytes())
    first_chunk = data.index(b"zstd") + 4 + 8  # the compressed records of the first chunk
    data[first_chunk + 100 : first_chunk + 140] = bytes(40)
    f.write_bytes(bytes(data))
    with pytest.raises(BagError, match=rf"{f}: chunk at byte \d+ \(log time [\d.]+ s to [\d.]+ s\)"):
        scan([f], analysis.TOPICS)
    with pytest.raises(DamagedBagError, match=rf"{f}: chunk at byte \d+ \(log time"):
        analysis.load_session(bag)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    sizes=st.lists(st.integers(0, 300), min_size=1, max_size=120),
    chunk_bytes=st.integers(200, 20000),
    split=st.sampled_from([0.05, 0.3, 100.0]),
)
def test_scan_equals_rosbags_for_any_sizes_chunks_and_files(tmp_path_factory, sizes, chunk_bytes, split):
    """Messages of any size on two topics, chunks of any size, one or many files: the same records."""
    bag = tmp_path_factory.mktemp("any") / "b"
    with BagWriter(bag, split_seconds=split, chunk_bytes=chunk_bytes, fsync=False) as w:
        for i, n in enumerate(sizes):
            topic = "/a" if i % 3 else "/b"
            w.write(topic, "std_msgs/msg/String", i * 10_000_000, bytes((i + j) % 256 for j in range(n)))
    found = scan(bag_files(bag), ["/a", "/b", "/absent"])
    with open_bag(bag) as r:
        want: dict[str, list] = {}
        for topic, _, ns, data in r.raw():
            want.setdefault(topic, []).append((ns, bytes(data)))
    assert found.message_count == len(sizes)
    assert set(found.records) == set(want)
    for topic, rec in found.records.items():
        assert [(int(rec.log_time_ns[k]), rec.payload(k)) for k in range(len(rec))] == want[topic]


def test_channels_only_inside_chunks_are_left_to_the_ordinary_reader(tmp_path):
    from mcap.writer import Writer

    f = tmp_path / "x.mcap"
    with open(f, "wb") as out:
        w = Writer(out, repeat_channels=False, repeat_schemas=False)
        w.start("ros2", "rosbag2")
        sid = w.register_schema("std_msgs/msg/String", "ros2msg", b"")
        cid = w.register_channel("/a", "cdr", sid)
        for i in range(10):
            w.add_message(cid, i, b"\x00\x01\x00\x00\x01\x00\x00\x00\x00", i)
        w.finish()
    with pytest.raises(ScanError, match="summary does not list"):
        scan([f], ["/a"])
