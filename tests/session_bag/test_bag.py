"""bag: the split writer reads back byte-identical, recover() salvages a killed bag, bad bags
give one clear error naming the file."""

from __future__ import annotations

import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from rostest_utils import executable

from gait_common.contract import (
    GAIN_TOPIC,
    HEEL_STRIKE_TOPIC,
    JOINT_STATES_TOPIC,
    PLAN_TOPIC,
    STATE_TOPIC,
    TARGET_TOPIC,
)
from session_analysis.session_data import load_session
from session_bag.cdr import decode_joint_position
from session_bag.layout import BagError, typestore
from session_bag.reader import open_bag
from session_bag.recovery import recover
from session_bag.writer import BagWriter


def _float64(x: float) -> bytes:
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Float64 as Float64

    return bytes(typestore().serialize_cdr(Float64(data=x), "std_msgs/msg/Float64"))


def _write(path: Path, n: int = 500, rate: float = 100.0, split: float = 1.0) -> list[tuple[int, bytes]]:
    sent = []
    with BagWriter(path, split_seconds=split, fsync=False) as w:
        w.add_topic(STATE_TOPIC, "std_msgs/msg/String", latched=True)
        from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__String as String

        w.write_msg(STATE_TOPIC, String(data="BSLN"), 0)
        for i in range(n):
            ns = int(i * 1e9 / rate)
            data = _float64(float(i) * 0.5)
            w.write(GAIN_TOPIC, "std_msgs/msg/Float64", ns, data)
            sent.append((ns, data))
    return sent


def test_round_trip_is_byte_identical_over_split_files(tmp_path):
    bag = tmp_path / "b"
    sent = _write(bag, n=500, rate=100.0, split=1.0)
    assert len(list(bag.glob("*.mcap"))) == 5  # 5 s of data, one file per second
    with open_bag(bag) as r:
        got = [(stamp, bytes(data)) for _, _, stamp, data in r.raw([GAIN_TOPIC])]
        assert r.message_counts == {STATE_TOPIC: 1, GAIN_TOPIC: 500}
        assert r.qos(STATE_TOPIC)[0].durability.name == "TRANSIENT_LOCAL"
        assert r.qos(GAIN_TOPIC)[0].durability.name == "VOLATILE"
    assert got == sent
    meta = (bag / "metadata.yaml").read_text()
    assert "version: 9" in meta and "storage_identifier: mcap" in meta


def test_metadata_is_valid_while_recording(tmp_path):
    bag = tmp_path / "live"
    w = BagWriter(bag, split_seconds=1.0, fsync=False)
    for i in range(250):  # 2.5 s at 100 Hz: two closed files and one open
        w.write(GAIN_TOPIC, "std_msgs/msg/Float64", int(i * 1e7), _float64(i))
    with open_bag(bag) as r:  # readable before close: every closed file
        assert r.message_count == 200
    w.close()
    with open_bag(bag) as r:
        assert r.message_count == 250


def _kill(bag: Path, keep_bytes: int | None = None) -> None:
    """Simulate SIGKILL: drop metadata.yaml's last update and truncate the open (last) file."""
    last = sorted(bag.glob("*.mcap"), key=lambda p: int(p.stem.rsplit("_", 1)[1]))[-1]
    data = last.read_bytes()
    last.write_bytes(data[: keep_bytes if keep_bytes is not None else len(data) // 2])
    (bag / "metadata.yaml").unlink()


def test_recover_salvages_complete_chunks_of_a_truncated_file(tmp_path):
    bag = tmp_path / "k"
    sent = []
    with BagWriter(bag, split_seconds=10.0, chunk_bytes=2000, fsync=False) as w:
        for i in range(1000):
            ns = int(i * 1e7)
            d = _float64(i)
            w.write(GAIN_TOPIC, "std_msgs/msg/Float64", ns, d)
            sent.append(d)
    _kill(bag)
    with pytest.raises(BagError, match="pi2aan-bag-recover"):
        open_bag(bag)
    report = recover(bag)
    assert report.salvaged  # the truncated file was rewritten from its readable chunks
    with open_bag(bag) as r:
        got = [bytes(d) for _, _, _, d in r.raw()]
    assert 0 < len(got) < 1000 and got == sent[: len(got)]


def test_recover_drops_a_file_with_nothing_readable_and_keeps_the_rest(tmp_path):
    bag = tmp_path / "k2"
    sent = _write(bag, n=300, rate=100.0, split=1.0)
    _kill(bag, keep_bytes=20)  # the open file holds only its header
    report = recover(bag)
    assert report.dropped == ["k2_2.mcap"]
    with open_bag(bag) as r:
        got = [(s, bytes(d)) for _, _, s, d in r.raw([GAIN_TOPIC])]
    assert got == sent[:200]


def test_recover_command_line(tmp_path):
    bag = tmp_path / "k3"
    _write(bag, n=300)
    _kill(bag)
    out = subprocess.run([executable("pi2aan-bag-recover"), str(bag)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "messages" in out.stdout
    out = subprocess.run([executable("pi2aan-bag-recover"), str(tmp_path / "nothing")], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 2 and "nothing" in out.stderr and "Traceback" not in out.stderr  # docs/cli.md: usage


def test_writer_refuses_to_overwrite(tmp_path):
    bag = tmp_path / "x"
    _write(bag, n=10)
    with pytest.raises(BagError, match=str(bag)):
        BagWriter(bag)


# ---- bad bags: one clear error naming the file ---------------------------------------------
def _bad_bags(tmp_path: Path) -> dict[str, Path]:
    good = tmp_path / "good"
    _write(good, n=300)
    bags = {}
    trunc = tmp_path / "truncated"
    shutil.copytree(good, trunc)
    f = trunc / "good_1.mcap"
    f.write_bytes(f.read_bytes()[:100])
    bags["truncated"] = trunc
    cut8 = tmp_path / "cut8"
    shutil.copytree(good, cut8)
    f = cut8 / "good_1.mcap"
    f.write_bytes(f.read_bytes()[:8])
    bags["cut8"] = cut8
    corrupt = tmp_path / "corrupt"
    shutil.copytree(good, corrupt)
    f = corrupt / "good_0.mcap"
    f.write_bytes(b"\x00garbage" * 50)
    bags["corrupt"] = corrupt
    badmeta = tmp_path / "badmeta"
    shutil.copytree(good, badmeta)
    (badmeta / "metadata.yaml").write_text("::: not yaml [")
    bags["badmeta"] = badmeta
    empty = tmp_path / "empty"
    BagWriter(empty).close()
    bags["empty"] = empty
    bags["foreign"] = good  # a valid bag that is not a session
    notabag = tmp_path / "notabag"
    notabag.mkdir()
    bags["notabag"] = notabag
    afile = tmp_path / "afile.mcap"
    afile.write_bytes(b"x")
    bags["file"] = afile
    bags["missing"] = tmp_path / "missing"
    return bags


def test_bad_bags_raise_one_bag_error_naming_the_file(tmp_path):
    for kind, bag in _bad_bags(tmp_path).items():
        with pytest.raises(BagError) as info:
            load_session(bag)
        assert str(bag) in str(info.value), (kind, str(info.value))


#: exit status of pi2aan-analyze per bad bag: 1 = a damaged bag (pi2aan-bag-recover's business), 2 = not a
#: session bag at all (the shared convention: 1 = damaged/incomplete, 2 = bad input)
_BAD_EXIT = {"truncated": 1, "corrupt": 1, "cut8": 1, "badmeta": 2, "empty": 2, "foreign": 2, "notabag": 2,
             "file": 2, "missing": 2}


def test_analyze_cli_bad_bag_is_one_line_not_a_traceback(tmp_path, capsys):
    from session_analysis.summary import main

    bags = _bad_bags(tmp_path)
    for kind, bag in bags.items():  # in-process: the same main() as the console script
        assert main([str(bag), "--out", str(tmp_path / "out")]) == _BAD_EXIT[kind], kind
        err = capsys.readouterr().err
        assert err.startswith("pi2aan-analyze: ") and str(bag) in err and err.strip().count("\n") == 0, (kind, err)
    for kind in ("truncated", "cut8", "foreign"):  # and as the installed console script
        out = subprocess.run([executable("pi2aan-analyze"), str(bags[kind]), "--out", str(tmp_path / "out")],
                             capture_output=True, text=True, timeout=120)
        assert (out.returncode == _BAD_EXIT[kind] and "Traceback" not in out.stderr
                and str(bags[kind]) in out.stderr), (kind, out.stderr)
    # a file cut to its 8-byte magic (issue 19, row 10): a clear line, not "TypeError: ord()"
    out = subprocess.run([executable("pi2aan-analyze"), str(bags["cut8"]), "--out", str(tmp_path / "out")],
                         capture_output=True, text=True, timeout=120)
    assert "truncated" in out.stderr and "pi2aan-bag-recover" in out.stderr and "TypeError" not in out.stderr


# ---- the fast JointState decoder equals rosbags' ------------------------------------------
names_st = st.lists(st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12), min_size=0, max_size=4)


@settings(max_examples=60, deadline=None)
@given(
    frame=st.text(alphabet="abc/_", max_size=9),
    names=names_st,
    sec=st.integers(0, 2**31 - 1),
    nsec=st.integers(0, 999_999_999),
    ankle_at=st.integers(0, 4),
    value=st.floats(allow_nan=False, allow_infinity=False, width=64),
    with_velocity=st.booleans(),
)
def test_fast_joint_state_decoder_matches_rosbags(frame, names, sec, nsec, ankle_at, value, with_velocity):
    from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
    from rosbags.typesys.stores.ros2_jazzy import sensor_msgs__msg__JointState as JointState
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Header as Header

    names = [n for n in names if n != "ankle"]
    names.insert(min(ankle_at, len(names)), "ankle")
    pos = np.arange(len(names), dtype=float)
    pos[names.index("ankle")] = value
    msg = JointState(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=frame), name=names, position=pos,
                     velocity=np.ones(len(names)) if with_velocity else np.zeros(0), effort=np.zeros(0))
    data = bytes(typestore().serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    stamp, got = decode_joint_position(data)
    assert got == value
    assert stamp == sec + nsec * 1e-9


def test_fast_decoder_without_the_joint_returns_none():
    from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
    from rosbags.typesys.stores.ros2_jazzy import sensor_msgs__msg__JointState as JointState
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Header as Header

    msg = JointState(header=Header(stamp=Time(sec=1, nanosec=2), frame_id=""), name=["knee"], position=np.array([1.0]),
                     velocity=np.zeros(0), effort=np.zeros(0))
    assert decode_joint_position(bytes(typestore().serialize_cdr(msg, "sensor_msgs/msg/JointState"))) is None


def test_background_closing_writes_the_same_bag(tmp_path):
    import yaml

    sent = []
    with BagWriter(tmp_path / "bg", split_seconds=0.5, fsync=True, background_close=True) as w:
        w.add_topic(PLAN_TOPIC, "std_msgs/msg/String", latched=True)
        for i in range(300):
            d = _float64(i)
            w.write(GAIN_TOPIC, "std_msgs/msg/Float64", int(i * 1e7), d)
            sent.append(d)
    with open_bag(tmp_path / "bg") as r:
        assert [bytes(d) for _, _, _, d in r.raw()] == sent
        assert r.message_counts[GAIN_TOPIC] == 300
    meta = yaml.safe_load((tmp_path / "bg" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and len(meta["files"]) == 6 == len(meta["relative_file_paths"])
    assert sum(f["message_count"] for f in meta["files"]) == meta["message_count"] == 300
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
           for t in meta["topics_with_message_count"]}
    assert qos[PLAN_TOPIC][0]["durability"] == "transient_local"


def test_load_session_reads_joint_states_of_changing_layouts(tmp_path):
    """The fixed-offset fast path of load_session must not misread a message whose layout differs."""
    from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
    from rosbags.typesys.stores.ros2_jazzy import sensor_msgs__msg__JointState as JointState
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Float64MultiArray as F64MA
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Header as Header
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__MultiArrayLayout as Layout
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__String as String

    from training_session.protocol import ProfileConfig, make_plan

    plan = make_plan(ProfileConfig(bsln_s=5.0, break_s=1.0, training_s=5.0, n_training=1, pt_delays_s=(1.0,), pt_s=2.0,
                                   bsln_window_s=2.0, pt_window_s=1.0, ramp_s=0.0))
    layouts = [(["ankle"], 0), (["knee", "ankle"], 1), (["ankle"], 0), (["hip_x", "ankle"], 1), (["knee"], None)]
    expect = []
    with BagWriter(tmp_path / "mixed", fsync=False) as w:
        w.write_msg(PLAN_TOPIC, String(data=plan.to_json()), 0)
        w.write_msg(TARGET_TOPIC, F64MA(layout=Layout(dim=[], data_offset=0), data=np.zeros(10)), 0)
        w.write_msg(HEEL_STRIKE_TOPIC, Header(stamp=Time(sec=0, nanosec=0), frame_id=""), 0)
        for i in range(50):
            names, k = layouts[(i // 2) % len(layouts)]  # pairs: the second of each takes the fast path
            pos = np.arange(len(names), dtype=float) + 100.0 * i
            msg = JointState(header=Header(stamp=Time(sec=i, nanosec=7), frame_id="f" * ((i // 2) % 3)), name=names,
                             position=pos, velocity=np.zeros(0), effort=np.zeros(0))
            w.write_msg(JOINT_STATES_TOPIC, msg, i * 10**9)
            if k is not None:
                expect.append((i + 7e-9, pos[k]))
    data = load_session(tmp_path / "mixed")
    assert np.allclose(data.t, [e[0] for e in expect]) and list(data.theta) == [e[1] for e in expect]
    assert data.dropped == {JOINT_STATES_TOPIC: 10}  # the messages without an ankle


# ---- block writes (the in-process study's joint states) -----------------------------------------
def test_joint_state_payloads_are_byte_identical_to_rosbags_serialisation():
    from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
    from rosbags.typesys.stores.ros2_jazzy import sensor_msgs__msg__JointState as JointState
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Header as Header

    from session_bag.cdr import joint_state_payloads

    ns = np.array([0, 10_000_000, 1_999_999_999, 4_260_000_000_000], dtype=np.int64)
    pos, vel, eff = np.array([0.1, -0.2, 0.0, 1e-9]), np.array([1.0, 2.0, -3.0, 0.5]), np.array([0.0, -1.5, 2.25, 9.0])
    rows = joint_state_payloads(ns, pos, vel, eff)
    for i in range(ns.size):
        msg = JointState(header=Header(stamp=Time(sec=int(ns[i] // 10**9), nanosec=int(ns[i] % 10**9)), frame_id=""),
                         name=["ankle"], position=pos[i:i + 1], velocity=vel[i:i + 1], effort=eff[i:i + 1])
        assert rows[i].tobytes() == bytes(typestore().serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    with pytest.raises(ValueError, match="equal 1-D arrays"):
        joint_state_payloads(ns, pos[:2], vel, eff)


@settings(max_examples=15, deadline=None)
@given(n=st.integers(1, 900), chunk=st.sampled_from([300, 4096, 256 * 1024]), split=st.sampled_from([0.7, 3.0]))
def test_write_block_reads_back_as_the_same_messages_in_order(tmp_path_factory, n, chunk, split):
    """write_block = n write() calls: same messages and stamps, files rolled at split_seconds,
    interleaved with ordinary writes in stamp order."""
    from session_bag.cdr import joint_state_payloads

    path = tmp_path_factory.mktemp("blk") / "bag"
    ns = (np.arange(n, dtype=np.int64) * 10_000_000) + 5
    rows = joint_state_payloads(ns, np.arange(n) * 1e-3, np.zeros(n), np.ones(n))
    half = n // 2
    with BagWriter(path, split_seconds=split, chunk_bytes=chunk, fsync=False) as w:
        w.write_block(JOINT_STATES_TOPIC, "sensor_msgs/msg/JointState", ns[:half], rows[:half])
        w.write(GAIN_TOPIC, "std_msgs/msg/Float64", int(ns[half]), _float64(1.0))
        if half < n - 1:  # a single write on the same channel between two blocks (the index merges them)
            w.write(JOINT_STATES_TOPIC, "sensor_msgs/msg/JointState", int(ns[half]), rows[half].tobytes())
            half += 1
        w.write_block(JOINT_STATES_TOPIC, "sensor_msgs/msg/JointState", ns[half:], rows[half:])
    with open_bag(path) as r:
        got = list(r.raw())
        assert r.message_counts[JOINT_STATES_TOPIC] == n
    js = [(t, bytes(d)) for topic, _, t, d in got if topic == JOINT_STATES_TOPIC]
    assert js == [(int(ns[i]), rows[i].tobytes()) for i in range(n)]
    stamps = [t for _, _, t, _ in got]
    assert stamps == sorted(stamps)
    files, first = 1, stamps[0]
    for t in stamps:  # the writer's rule: a new file once a stamp is split_seconds past the file's first
        if t - first >= int(split * 1e9):
            files, first = files + 1, t
    assert len(list(path.glob("*.mcap"))) == files


def test_write_block_refuses_mismatched_rows(tmp_path):
    with BagWriter(tmp_path / "bag", fsync=False) as w:
        with pytest.raises(BagError, match="one payload row per stamp"):
            w.write_block("/x", "std_msgs/msg/Float64", np.array([1, 2]), np.zeros((3, 12), dtype=np.uint8))
        with pytest.raises(BagError, match="non-decreasing"):
            w.write_block("/x", "std_msgs/msg/Float64", np.array([2, 1]), np.zeros((2, 12), dtype=np.uint8))


# ---- chunks of about a second, the rosbag2 record, QoS fixed once written ---------------------
def test_chunks_hold_at_most_chunk_seconds_of_data_and_reach_the_file_when_closed(tmp_path):
    """The SIGKILL bound of the writer: each chunk holds < chunk_seconds of data, and a closed
    chunk is in the file (flushed) before the next message is taken, not at the file's close."""
    from mcap.reader import make_reader

    from session_bag.integrity import chunk_ref_at

    bag = tmp_path / "c"
    w = BagWriter(bag, chunk_seconds=1.0, fsync=False)
    for i in range(350):  # 3.5 s at 100 Hz, one file (no time split by default)
        w.write(GAIN_TOPIC, "std_msgs/msg/Float64", int(i * 1e7), _float64(i))
    (f,) = bag.glob("*.mcap")
    data = f.read_bytes()  # while the writer is open: three complete chunks are on disk
    pos, seen = 8, []
    while pos + 9 <= len(data):  # the records on disk, one after another
        op, length = struct.unpack_from("<BQ", data, pos)
        if pos + 9 + length > len(data):
            break
        if op == 0x06:
            ref = chunk_ref_at(data, pos, len(data))
            seen.append((ref.start_ns, ref.end_ns))
        pos += 9 + length
    assert [(a // 10**6, b // 10**6) for a, b in seen] == [(0, 990), (1000, 1990), (2000, 2990)]
    w.close()
    with open(f, "rb") as fh:
        summary = make_reader(fh, validate_crcs=True).get_summary()
    spans = [(c.message_start_time, c.message_end_time) for c in summary.chunk_indexes]
    assert len(spans) == 4 and all(b - a < 1_000_000_000 for a, b in spans)


def test_every_file_has_a_rosbag2_record_that_rosbag2_can_read(tmp_path):
    from mcap.reader import make_reader

    bag = tmp_path / "r"
    _write(bag, n=300, rate=100.0, split=1.0)
    for f in sorted(bag.glob("*.mcap")):
        with open(f, "rb") as fh:
            (rec,) = [m for m in make_reader(fh).iter_metadata() if m.name == "rosbag2"]
        meta = yaml.safe_load(rec.metadata["serialized_metadata"])
        # the fields rosbag2's YAML decoder requires (rosbag2_storage/yaml.hpp, BagMetadata)
        for key in ("version", "storage_identifier", "duration", "starting_time", "message_count",
                    "topics_with_message_count", "compression_format", "compression_mode",
                    "relative_file_paths", "files", "custom_data", "ros_distro"):
            assert key in meta, key
        assert meta["version"] == 9 and meta["ros_distro"] == "jazzy" and rec.metadata["ROS_DISTRO"] == "jazzy"
        assert meta["relative_file_paths"][-1] == f.name  # the bag as of this file


def test_qos_is_fixed_once_a_topic_is_written(tmp_path):
    from session_bag.layout import latched_qos, volatile_qos

    with BagWriter(tmp_path / "q", fsync=False) as w:
        w.add_topic("/a", "std_msgs/msg/Float64")
        assert w.set_qos("/a", [volatile_qos(depth=7)])  # nothing written yet: taken
        w.write("/a", "std_msgs/msg/Float64", 0, _float64(1.0))
        assert not w.set_qos("/a", [latched_qos()])  # written: a later QoS would hide messages from rosbags
    with open_bag(tmp_path / "q") as r:
        (q,) = r.qos("/a")
        assert q.depth == 7 and q.durability.name == "VOLATILE" and r.message_count == 1
