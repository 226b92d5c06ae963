"""gait_common.messages: the stamp join both controller nodes use."""

from __future__ import annotations

from gait_common.messages import StampJoin


def test_stamp_join_pairs_in_order_and_drops_orphans():
    j: StampJoin = StampJoin()
    j.add_left(1, "a")
    assert j.pop_ready() is None
    j.add_right(2, 20.0)
    j.add_right(1, 10.0)
    j.add_left(2, "b")
    assert j.ready() == [(1, "a", 10.0), (2, "b", 20.0)]
    j.add_left(3, "c")       # its right item never comes
    j.add_right(4, 40.0)
    j.add_left(4, "d")
    assert j.ready() == [(4, "d", 40.0)] and j.dropped == 1


def test_cdr_header_stamp_ns_reads_the_stamp_without_deserialising():
    """Worked values: rclpy's own serialisation of a JointState stamped 12 s + 5 ns, a big-endian
    Header stamped 3 s + 7 ns, and bytes too short to hold a stamp."""
    import struct

    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from gait_common.messages import cdr_header_stamp_ns

    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = 12, 5
    m.name, m.position = ["ankle"], [0.1]
    assert cdr_header_stamp_ns(serialize_message(m)) == 12_000_000_005
    assert cdr_header_stamp_ns(b"\x00\x00\x00\x00" + struct.pack(">iI", 3, 7) + b"\x00" * 4) == 3_000_000_007
    assert cdr_header_stamp_ns(b"\x00\x01\x00\x00\x01") is None
