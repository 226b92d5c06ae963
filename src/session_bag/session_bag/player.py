"""Replay schedule of a bag, no rclpy: when each recorded message is due, at a given rate.

The node (:mod:`session_bag.player_node`) publishes each message's raw CDR bytes at its due
time and ``/clock`` with the bag time, so nodes with ``use_sim_time`` see the session's clock.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass

from gait_common.config import Config, ConfigError, param
from gait_common.contract import CLOCK_TOPIC

from .reader import BagReader

__all__ = ["PlayerConfig", "Due", "schedule"]


@dataclass(frozen=True)
class PlayerConfig(Config):
    """Parameters of ``session_player``."""

    node_name = "session_player"
    bag: str = param("", doc="bag directory to replay")
    rate: float = param(
        1.0, lo=0.0, hi=10000.0, lo_open=True, doc="playback speed: 1 = the original timing, 10 = ten times faster"
    )
    publish_clock: bool = param(True, doc="publish /clock with the bag time (the recorded /clock is not replayed)")
    start_offset_s: float = param(0.0, lo=0.0, doc="skip this much of the bag's start", unit="s")
    wait_subscribers_s: float = param(
        2.0,
        lo=0.0,
        hi=60.0,
        doc="deadline (wall) for the subscribers in the graph to match before playback starts",
        unit="s",
    )
    ack_timeout_s: float = param(
        5.0, lo=0.0, hi=60.0, doc="deadline (wall) for subscribers to acknowledge the last messages at exit", unit="s"
    )

    def check(self) -> None:
        if not self.bag:
            raise ConfigError("parameter 'bag' = '': expected the path of a bag directory")


@dataclass(frozen=True)
class Due:
    """One message to publish ``wall_s`` seconds after playback starts."""

    wall_s: float
    stamp_ns: int
    topic: str
    msgtype: str
    data: bytes


def schedule(
    reader: BagReader,
    rate: float = 1.0,
    start_offset_s: float = 0.0,
    skip_topics: Iterable[str] = (CLOCK_TOPIC,),
) -> Iterator[Due]:
    """Messages in bag-time order with their due wall offsets: (stamp − first) / rate.

    Latched topics recorded before the offset are still emitted (at offset 0), so a late start
    keeps /session/plan and the target.
    """
    if not rate > 0.0:
        raise ValueError(f"rate = {rate!r}: expected a positive playback speed")
    skip = set(skip_topics)
    topics = [t for t in reader.topics if t not in skip]
    start_ns = reader.start_ns + int(start_offset_s * 1e9)
    latched = {t for t in topics
               if any(getattr(q, "durability", None) is not None and q.durability.name == "TRANSIENT_LOCAL"
                      for q in reader.qos(t))}
    for topic, msgtype, stamp, data in reader.raw(topics):
        if stamp < start_ns:
            if topic in latched:
                yield Due(0.0, stamp, topic, msgtype, bytes(data))
            continue
        yield Due((stamp - start_ns) / 1e9 / rate, stamp, topic, msgtype, bytes(data))
