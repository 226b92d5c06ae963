"""``session_player``: replay a bag into its topics with the original timing (or faster) and /clock.

The raw CDR bytes of the bag are published as they are (never re-serialised), with the QoS the
bag recorded as offered (latched topics transient-local). A playback thread sleeps until each
message is due; the node exits when the bag ends.

Nothing is lost at either end of a playback. Before the first message the player waits (with a
deadline) until every subscriber the graph knows of on its topics is matched by its writer: a
reliable writer owes a matched reader everything published after the match, even if the reader
learns of the writer later. Before exiting it waits (with a deadline) for every reliable writer's
messages to be acknowledged: a reader that learns of a writer's end before it has handled the last
DATA drops it, which a loaded machine showed as the last message missing about one run in five.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from gait_common.config import ConfigError
from gait_common.contract import CLOCK_TOPIC
from gait_common.messages import message_class, node_topic
from gait_common.node_runtime import declare_config, run_node
from gait_common.params import NodeParams

from .layout import BagError
from .player import PlayerConfig, schedule
from .reader import open_bag

#: what the node declares
PARAMETERS = NodeParams("session_player", ((PlayerConfig, ""),))
STREAM_DEPTH = 1000  # messages a reliable writer keeps for a reader that is behind
SETTLE_S = 0.3  # matched subscriptions unchanged this long before playback starts

USAGE = """usage: session_player [--help] --ros-args -p bag:=BAG [-p rate:=10.0] [-p publish_clock:=true]

Replays the bag directory BAG into its topics with the original timing divided by 'rate'
(1.0 = real time), publishing /clock with the bag time (for nodes with use_sim_time), and exits
when the bag ends.

parameters (section session_player:):
  bag (str), rate (float, 1.0, in (0, 10000]), publish_clock (bool, true),
  start_offset_s (float, 0.0), wait_subscribers_s (float, 2.0), ack_timeout_s (float, 5.0)
"""


class SessionPlayer(Node):
    def __init__(self) -> None:
        super().__init__("session_player")
        self.cfg = declare_config(self, PlayerConfig)
        try:
            self.reader = open_bag(self.cfg.bag)
        except BagError as exc:
            raise ConfigError(f"parameter 'bag': {exc}") from None
        self.pubs: dict[str, Any] = {}
        for topic, msgtype in self.reader.topics.items():
            if topic == CLOCK_TOPIC and self.cfg.publish_clock:
                continue
            try:
                cls = message_class(msgtype)
            except (ImportError, AttributeError, ValueError):
                self.get_logger().warning(f"{topic}: type {msgtype} not installed; not replayed")
                continue
            # relative: a namespaced player replays into its namespace
            self.pubs[topic] = self.create_publisher(cls, node_topic(topic), self._qos(topic))
        # /clock keeps as many ticks as the streams keep messages (reliable, depth STREAM_DEPTH): with a
        # depth of 10 a reader that fell 10 ticks behind on a loaded machine lost ticks (issue 27)
        self.clock_pub = (self.create_publisher(Clock, CLOCK_TOPIC, STREAM_DEPTH) if self.cfg.publish_clock
                          else None)
        self.published = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._play, name="playback", daemon=True)
        self._thread.start()

    def _qos(self, topic: str) -> QoSProfile:
        offered = self.reader.qos(topic)
        latched = bool(offered) and all(q.durability.name == "TRANSIENT_LOCAL" for q in offered)
        best_effort = bool(offered) and all(q.reliability.name == "BEST_EFFORT" for q in offered)
        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=max(1, offered[0].depth) if latched else STREAM_DEPTH,
            reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )

    def _all_publishers(self) -> dict[str, Any]:
        pubs = dict(self.pubs)
        if self.clock_pub is not None:
            pubs[CLOCK_TOPIC] = self.clock_pub
        return pubs

    def _subscribers_matched(self) -> bool:
        """Some subscriber is matched, and every one the graph knows of on our topics is."""
        matched = 0
        for pub in self._all_publishers().values():
            have = pub.get_subscription_count()
            if have < self.count_subscribers(pub.topic_name):
                return False
            matched += have
        return matched > 0

    def _match_counts(self) -> tuple[int, ...]:
        return tuple(pub.get_subscription_count() for pub in self._all_publishers().values())

    def _wait_for_subscribers(self) -> bool:
        """Wait until subscribers match or the deadline passes; False when asked to stop.

        A participant's readers are discovered one by one, so "every known reader is matched" can
        hold while some of its readers are still unknown: playback starts once it has held, with
        the matched counts unchanged, for SETTLE_S."""
        deadline = time.monotonic() + self.cfg.wait_subscribers_s
        stable_since, counts = None, None
        while True:
            now = time.monotonic()
            if self._subscribers_matched():
                current = self._match_counts()
                if current != counts:
                    stable_since, counts = now, current
                elif now - stable_since >= SETTLE_S:
                    return True
            else:
                stable_since, counts = None, None
            if now >= deadline:
                if counts is None:
                    self.get_logger().info(
                        f"no subscriber matched within {self.cfg.wait_subscribers_s} s; playing anyway")
                return True
            if self._stop.wait(0.02):
                return False

    def _wait_for_acks(self) -> None:
        """Wait (deadline ack_timeout_s in all) until every reliable writer's messages are acknowledged."""
        deadline = time.monotonic() + self.cfg.ack_timeout_s
        for topic, pub in self._all_publishers().items():
            left = max(0.0, deadline - time.monotonic())
            if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                self.get_logger().warning(f"{topic}: messages not acknowledged within {self.cfg.ack_timeout_s} s")

    def _play(self) -> None:
        skip = (CLOCK_TOPIC,) if self.cfg.publish_clock else ()
        if not self._wait_for_subscribers():
            return
        t0 = time.monotonic()
        last_clock = -1
        try:
            for due in schedule(self.reader, self.cfg.rate, self.cfg.start_offset_s, skip):
                delay = t0 + due.wall_s - time.monotonic()
                if delay > 0 and self._stop.wait(delay):
                    return
                pub = self.pubs.get(due.topic)
                if pub is None:
                    continue
                if self.clock_pub is not None and due.stamp_ns > last_clock:
                    clock = Clock()
                    clock.clock.sec, clock.clock.nanosec = divmod(due.stamp_ns, 1_000_000_000)
                    self.clock_pub.publish(clock)
                    last_clock = due.stamp_ns
                pub.publish(due.data)
                self.published += 1
        except BagError as exc:
            print(f"error: {exc}", file=sys.stderr, flush=True)
        except Exception as exc:  # context shut down under us: stop quietly
            if rclpy.ok():
                print(f"error: playback of {self.cfg.bag}: {exc}", file=sys.stderr, flush=True)
        finally:
            if not self._stop.is_set():
                if rclpy.ok():
                    self._wait_for_acks()
                self.get_logger().info(f"played {self.published} messages from {self.cfg.bag}")
                rclpy.try_shutdown()

    def destroy_node(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.reader.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    # run_node treats a signal that lands while the executor builds its wait set as a clean stop.
    return run_node(SessionPlayer, args, executor="single", usage=USAGE)


if __name__ == "__main__":
    sys.exit(main())
