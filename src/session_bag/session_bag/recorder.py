"""What the session recorder records, and where: the topics of gait_common.contract, no rclpy.

The node (:mod:`session_bag.recorder_node`) subscribes each of these topics as raw CDR
(reliable; transient-local for the latched ones), records the QoS its publishers offer as the
graph reports it, and hands the bytes to :class:`session_bag.writer.BagWriter`.
"""

from __future__ import annotations

import re
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gait_common import contract
from gait_common.config import Config, ConfigError, param
from gait_common.contract import STATE_TOPIC
from gait_common.params import load_params_file

#: the topic whose value starts a new MCAP file (split_by_bout); which of its values are walking
#: bouts the plan on PLAN_TOPIC says, and before a plan is seen, every value but NOT_BOUTS
BOUT_TOPIC = STATE_TOPIC
NOT_BOUTS = ("", "waiting", "done", "break", "rest")


def walking_bouts(plan_json: str) -> set[str] | None:
    """The labels of the plan's walking bouts (None if the text is not a plan)."""
    from gait_common.plan import Plan

    try:
        return {b.label for b in Plan.from_json(plan_json).bouts if b.walking}
    except (ValueError, TypeError, KeyError):
        return None

__all__ = ["BOUT_TOPIC", "CONTRACT", "NOT_BOUTS", "RecorderConfig", "TopicSpec", "bag_path",
           "load_recorder_params", "topic_specs", "walking_bouts"]


@dataclass(frozen=True)
class TopicSpec:
    """One recorded topic: name, ROS type (``pkg/msg/Type``), latched (transient-local) or not."""

    topic: str
    msgtype: str
    latched: bool = False
    best_effort: bool = False
    match_publisher: bool = False  # subscribe once a publisher is discovered, with its QoS


#: /clock writers differ (a simulator's reliable one, rclpy's best-effort readers): subscribe
#: with the QoS its publisher offers, so that a reliable /clock is recorded without loss.
_MATCH_PUBLISHER = frozenset({contract.CLOCK_TOPIC})

#: The recorded topics of the contract (gait_common.contract.TOPICS), as the recorder subscribes them.
CONTRACT: tuple[TopicSpec, ...] = tuple(
    TopicSpec(t.name, t.type, latched=t.qos == "latched", best_effort=t.name in _MATCH_PUBLISHER,
              match_publisher=t.name in _MATCH_PUBLISHER)
    for t in contract.TOPICS if t.recorded
)

_TOPIC_RE = re.compile(r"^/[A-Za-z_][A-Za-z0-9_/]*$")


@dataclass(frozen=True)
class RecorderConfig(Config):
    """Parameters of ``session_recorder`` (the topic list is a separate string-array parameter,
    ``topics``: gait_common's Config holds lists of numbers only)."""

    node_name = "session_recorder"
    output_dir: str = param("bags", doc="directory under which each session's bag is written")
    session_name: str = param("", doc="bag directory name under output_dir; empty = session_<UTC date_time>")
    split_by_bout: bool = param(True, doc="a new MCAP file at each walking bout of the plan that /session/state names")
    split_seconds: float = param(
        1800.0, lo=1.0, hi=86400.0, doc="a new MCAP file also after this much data in one file (a bound)", unit="s"
    )
    chunk_seconds: float = param(
        1.0, lo=0.05, hi=2.0,
        doc="close, write and fsync a chunk after this much data (and wall time): a SIGKILL loses about this",
        unit="s",
    )
    queue_depth: int = param(
        5000, lo=10, hi=100000, doc="subscription depth (reliable): 12.5 s at 400 Hz, as the publishers keep"
    )
    discovery_period_s: float = param(
        0.5, lo=0.05, hi=10.0, doc="how often to look for configured topics not in the contract", unit="s"
    )
    fsync: bool = param(True, doc="fsync each chunk, each closed MCAP file and metadata.yaml (power-loss safety)")

    def check(self) -> None:
        if not self.output_dir.strip():
            raise ConfigError("parameter 'output_dir' = '': expected a directory path")
        if self.session_name and ("/" in self.session_name or self.session_name in (".", "..")):
            raise ConfigError(
                f"parameter 'session_name' = {self.session_name!r}: expected a plain directory name (no '/')"
            )


def topic_specs(topics: Sequence[str]) -> list[TopicSpec]:
    """The specs to record: the contract's if ``topics`` is empty, else those named.

    A named topic outside the contract gets ``msgtype = ""``: the node learns its type (and its
    publishers' QoS) by discovery.
    """
    names = [t for t in topics if t != ""]
    if not names:
        return list(CONTRACT)
    known = {s.topic: s for s in CONTRACT}
    out: list[TopicSpec] = []
    for t in names:
        if not isinstance(t, str) or not _TOPIC_RE.match(t) or t.endswith("/") or "//" in t:
            raise ConfigError(f"parameter 'topics': {t!r} is not an absolute ROS topic name (e.g. /gait/phase)")
        if any(s.topic == t for s in out):
            continue
        out.append(known.get(t, TopicSpec(t, "")))
    return out


def bag_path(cfg: RecorderConfig, now: float | None = None) -> Path:
    """``output_dir/session_name`` (default name from the UTC time the recorder starts)."""
    name = cfg.session_name or time.strftime("session_%Y%m%d_%H%M%S",
                                             time.gmtime(now if now is not None else time.time()))
    return Path(cfg.output_dir) / name


def load_recorder_params(path: str | Path) -> tuple[RecorderConfig, list[TopicSpec]]:
    """Read ``session_recorder:`` of a parameter file (for in-process use): config and topics."""
    section: dict[str, Any] = dict(load_params_file(path, RecorderConfig.node_name))
    topics = section.pop("topics", []) or []
    section.pop("use_sim_time", None)
    if not isinstance(topics, list):
        raise ConfigError(f"parameter 'topics' = {topics!r} in {path}: expected a list of topic names")
    return RecorderConfig.from_mapping(section, source=f"{path} (session_recorder)"), topic_specs(topics)
