"""gait_common.topic_layouts: one codec per multi-value layout of the topic contract, worked values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gait_common.topic_layouts import (
    Dim,
    Joints,
    MultiArray,
    StrideTrack,
    decode_landscape,
    decode_phase,
    decode_policy,
    decode_stride,
    decode_target,
    encode_landscape,
    encode_phase,
    encode_policy,
    encode_stride,
    encode_target,
)


# ---- /pi2aan/landscape -------------------------------------------------------------------
def test_landscape_worked_values():
    a = encode_landscape(np.array([0.1, 0.2, 0.3]), [1.0, 2.0, 3.0])
    # a 2×P array: the dims multiply to the data, as generic tools read a MultiArrayLayout
    assert a.dims == (Dim("w_then_g", 2, 6), Dim("kernel", 3, 3)) and a.data_offset == 0
    assert a.data == (0.1, 0.2, 0.3, 1.0, 2.0, 3.0)
    assert np.prod([d.size for d in a.dims]) == len(a.data) == a.dims[0].stride
    w, g = decode_landscape(a)
    assert w.tolist() == [0.1, 0.2, 0.3] and g.tolist() == [1.0, 2.0, 3.0]
    assert decode_landscape(a, P=3)[0].tolist() == [0.1, 0.2, 0.3]


def test_landscape_refused_naming_topic_and_what_was_expected():
    good = encode_landscape([0.1] * 10, [0.2] * 10)
    with pytest.raises(ValueError, match=r"/pi2aan/landscape: expected P = 12 kernels"):
        decode_landscape(good, P=12)
    with pytest.raises(ValueError, match=r"/pi2aan/landscape: expected 2·P = 20 values .* got 19"):
        decode_landscape(MultiArray(good.dims, good.data[:19]))
    with pytest.raises(ValueError, match=r"/pi2aan/landscape: expected finite w and g"):
        decode_landscape(MultiArray(good.dims, good.data[:19] + (math.nan,)))
    # no layout: P is half the data; the layout bags recorded before the 2×P one (w, g_centers) is read
    assert decode_landscape(MultiArray((), (1.0, 2.0)))[1].tolist() == [2.0]
    old = MultiArray((Dim("w", 2, 4), Dim("g_centers", 2, 2)), (0.1, 0.2, 0.3, 0.4))
    assert [x.tolist() for x in decode_landscape(old)] == [[0.1, 0.2], [0.3, 0.4]]
    with pytest.raises(ValueError, match=r"/pi2aan/landscape: expected layout dims \['w_then_g', 'kernel'\]"):
        decode_landscape(MultiArray((Dim("a", 2, 4), Dim("b", 2, 2)), (0.1, 0.2, 0.3, 0.4)))
    with pytest.raises(ValueError, match=r"/pi2aan/landscape: expected dim 'w_then_g' of size 2, got 3"):
        decode_landscape(MultiArray((Dim("w_then_g", 3, 6), Dim("kernel", 2, 2)), (0.1,) * 6))
    with pytest.raises(ValueError, match=r"/pi2aan/landscape: expected as many g values as weights"):
        encode_landscape([0.1, 0.2], [0.3])
    with pytest.raises(ValueError, match="landscape"):
        decode_landscape(MultiArray((), ()))


# ---- /pi2aan/stride_policy ---------------------------------------------------------------
def test_policy_worked_values():
    W = np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    a = encode_policy(7, W)
    assert a.dims == (Dim("segment", 2, 6), Dim("kernel", 3, 3)) and a.data_offset == 1
    assert a.data == (7.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
    k, got = decode_policy(a)
    assert k == 7 and got.shape == (2, 3) and np.array_equal(got, W)


@pytest.mark.parametrize("bad, what", [
    (MultiArray((Dim("segment", 2, 2),), (0.0, 1.0, 2.0), 1), "2 layout dims"),
    (MultiArray((Dim("kernel", 1, 1), Dim("segment", 2, 2)), (0.0, 1.0, 2.0), 1), "2 layout dims"),
    (MultiArray((Dim("segment", 1, 2), Dim("kernel", 2, 2)), (0.0, 1.0, 2.0), 0), "data_offset 1 and 3 values"),
    (MultiArray((Dim("segment", 1, 2), Dim("kernel", 2, 2)), (0.0, 1.0), 1), "data_offset 1 and 3 values"),
    (MultiArray((Dim("segment", 1, 2), Dim("kernel", 2, 2)), (0.0, 1.0, math.inf), 1), "finite"),
    (MultiArray((Dim("segment", 1, 2), Dim("kernel", 2, 2)), (2.5, 1.0, 2.0), 1), "stride index"),
    (MultiArray((Dim("segment", 1, 2), Dim("kernel", 2, 2)), (-1.0, 1.0, 2.0), 1), "stride index"),
])
def test_policy_refused(bad, what):
    with pytest.raises(ValueError, match=rf"/pi2aan/stride_policy: .*{what}"):
        decode_policy(bad)


# ---- /session/target_trajectory ----------------------------------------------------------
def test_target_worked_values():
    a = encode_target(np.radians([0.0, 10.0, 0.0, -10.0]))
    assert a.dims == (Dim("cycle", 4, 4),) and a.data_offset == 0
    assert decode_target(a).tolist() == pytest.approx([0.0, math.radians(10.0), 0.0, -math.radians(10.0)])
    assert decode_target(a, samples=4).size == 4
    # a producer's data_offset is honoured
    assert decode_target(MultiArray((), (99.0, 1.0, 2.0, 3.0, 4.0), 1)).tolist() == [1.0, 2.0, 3.0, 4.0]


def test_target_refused():
    with pytest.raises(ValueError, match=r"/session/target_trajectory: expected 200 samples .* got 4"):
        decode_target(encode_target([0.0] * 4), samples=200)
    with pytest.raises(ValueError, match=r"/session/target_trajectory: expected >= 4 samples"):
        decode_target(encode_target([0.0] * 3))
    with pytest.raises(ValueError, match=r"/session/target_trajectory: expected finite angles"):
        decode_target(encode_target([0.0, 0.0, math.nan, 0.0]))


# ---- /gait/phase ---------------------------------------------------------------------------
def test_phase_worked_values():
    j = encode_phase(1.25, 5.5)
    assert j == Joints(("gait_phase",), (1.25,), (5.5,), ())
    assert decode_phase(j.names, j.position) == 1.25
    # found by name, among other joints
    assert decode_phase(["knee", "gait_phase"], [3.0, 2.0]) == 2.0


def test_phase_refused():
    with pytest.raises(ValueError, match=r"/gait/phase: expected a 'gait_phase' entry"):
        decode_phase(["ankle"], [1.0])
    with pytest.raises(ValueError, match=r"/gait/phase: 'gait_phase' has no position"):
        decode_phase(["gait_phase"], [])
    with pytest.raises(ValueError, match=r"/gait/phase: 'gait_phase' position is nan"):
        decode_phase(["gait_phase"], [math.nan])


# ---- /gait/stride ---------------------------------------------------------------------------
def test_stride_worked_values():
    pairs = encode_stride(7, True)
    assert pairs == (("stride_index", "7"), ("last_stride_valid", "true"))
    assert decode_stride(pairs) == (7, True)
    assert decode_stride(encode_stride(0, False)) == (0, False)
    # found by key, in any order, other keys ignored
    assert decode_stride([("note", "x"), ("last_stride_valid", "false"), ("stride_index", "3")]) == (3, False)


@pytest.mark.parametrize("pairs, what", [
    ([("stride_index", "3")], "missing"),
    ([("stride_index", "-1"), ("last_stride_valid", "true")], "whole number"),
    ([("stride_index", "2.5"), ("last_stride_valid", "true")], "whole number"),
    ([("stride_index", "2"), ("last_stride_valid", "1")], "true or false"),
])
def test_stride_refused(pairs, what):
    with pytest.raises(ValueError, match=rf"/gait/stride: .*{what}"):
        decode_stride(pairs)


def test_stride_track_gives_each_sample_its_stride():
    track = StrideTrack()
    assert track.at(5) == (0, False)  # before the first event: stride 0
    track.add(20, 1, False)
    track.add(40, 2, True)
    assert [track.at(t) for t in (10, 19, 20, 39, 40, 90)] == [(0, False), (0, False), (1, False), (1, False),
                                                               (2, True), (2, True)]


# ---- the adapters ---------------------------------------------------------------------------
def test_rclpy_adapter_round_trip():
    from std_msgs.msg import Float64MultiArray

    from gait_common.messages import joints_msg, multiarray_msg

    a = encode_policy(3, np.full((2, 2), 0.5))
    msg = multiarray_msg(a)
    assert isinstance(msg, Float64MultiArray)
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [("segment", 2, 4), ("kernel", 2, 2)]
    assert msg.layout.data_offset == 1 and list(msg.data) == [3.0, 0.5, 0.5, 0.5, 0.5]
    assert MultiArray.of(msg) == a
    from builtin_interfaces.msg import Time

    js = joints_msg(Time(sec=1, nanosec=5), encode_phase(2.0, 6.0), "ankle")
    assert list(js.name) == ["gait_phase"] and js.header.frame_id == "ankle"
    assert list(js.position) == [2.0] and list(js.velocity) == [6.0] and list(js.effort) == []
    assert decode_phase(js.name, js.position) == 2.0
    from diagnostic_msgs.msg import DiagnosticArray

    from gait_common.messages import stride_msg, stride_pairs

    ev = stride_msg(Time(sec=2, nanosec=7), encode_stride(4, True), "/left/phase_estimator")
    assert isinstance(ev, DiagnosticArray) and ev.header.stamp == Time(sec=2, nanosec=7) and len(ev.status) == 1
    assert ev.status[0].name == "gait_phase: stride" and ev.status[0].hardware_id == "/left/phase_estimator"
    assert decode_stride(stride_pairs(ev)) == (4, True)
    with pytest.raises(ValueError, match=r"/gait/stride: expected one status"):
        stride_pairs(DiagnosticArray())


def test_rosbags_adapter_round_trip():
    from session_bag.layout import multiarray_record, typestore

    a = encode_landscape([0.1, 0.2], [0.3, 0.4])
    msg = multiarray_record(a)
    data = typestore().serialize_cdr(msg, "std_msgs/msg/Float64MultiArray")
    back = typestore().deserialize_cdr(data, "std_msgs/msg/Float64MultiArray")
    assert MultiArray.of(back) == a
    assert [x.tolist() for x in decode_landscape(MultiArray.of(back))] == [[0.1, 0.2], [0.3, 0.4]]
