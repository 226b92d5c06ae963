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
