"""The rosbag2 bag directory on MCAP: metadata.yaml version 9, the files it lists, offered QoS.

Shared by the writer, the reader and the recovery, so all three agree on what a bag is."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:  # numpy is imported where blocks are written
    pass

METADATA = "metadata.yaml"
ROS_DISTRO = "jazzy"
ROSBAG2_RECORD = "rosbag2"  # the name of the MCAP Metadata record rosbag2 reads
VERSION = 9
MAGIC = b"\x89MCAP0\r\n"
# libyaml when PyYAML has it: a long bag lists thousands of files
YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class BagError(RuntimeError):
    """A bag cannot be written, read or recovered; the message names the file and the problem."""


@lru_cache(maxsize=1)
def typestore():
    """rosbags' typestore of ROS 2 Jazzy (the message definitions this project uses)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


# ---- QoS ----------------------------------------------------------------------------------
#: RMW_DURATION_INFINITE as (sec, nsec): how the graph reports an infinite duration
#: (rclpy: 2**63 - 1 ns) and so how rosbag2 Jazzy writes one; the one spelling in our bags.
INFINITE = (9223372036, 854775807)


def qos_from_graph(profile: Any):
    """An rclpy QoSProfile (as ``get_publishers_info_by_topic`` reports it) as rosbags' Qos.

    Kept as the graph says, as rosbag2 records offered QoS: history ``unknown`` and depth 0 are
    what the graph knows of a publisher's history; durations of 2**63 - 1 ns are infinite."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    def t(d: Any) -> Any:
        ns = int(d.nanoseconds)
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)

    def enum(cls: Any, value: Any) -> Any:
        try:
            return cls(int(value))
        except ValueError:
            return cls.UNKNOWN

    return Qos(
        enum(QosHistory, profile.history),
        int(profile.depth),
        enum(QosReliability, profile.reliability),
        enum(QosDurability, profile.durability),
        t(profile.deadline),
        t(profile.lifespan),
        enum(QosLiveliness, profile.liveliness),
        t(profile.liveliness_lease_duration),
        bool(profile.avoid_ros_namespace_conventions),
    )

def _qos(depth: int, transient_local: bool, best_effort: bool = False):
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    inf = QosTime(*INFINITE)
    return Qos(
        QosHistory.KEEP_LAST,
        depth,
        QosReliability.BEST_EFFORT if best_effort else QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
        inf,
        inf,
        QosLiveliness.AUTOMATIC,
        inf,
        False,
    )


def latched_qos(depth: int = 1):
    """Offered QoS of a latched topic: reliable, transient-local."""
    return _qos(depth, True)


def volatile_qos(depth: int = 1000, best_effort: bool = False):
    """Offered QoS of a stream topic: reliable (or best effort), volatile."""
    return _qos(depth, False, best_effort)


def multiarray_record(a: Any) -> Any:
    """rosbags' std_msgs/Float64MultiArray of a :class:`gait_common.topic_layouts.MultiArray` value
    (the layout's one codec, for the bags the study and the tests write)."""
    import numpy as np
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Float64MultiArray as F64MA
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__MultiArrayDimension as Dim
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__MultiArrayLayout as Layout

    dims = [Dim(label=d.label, size=d.size, stride=d.stride) for d in a.dims]
    return F64MA(layout=Layout(dim=dims, data_offset=a.data_offset), data=np.asarray(a.data, dtype=float))


def dump_qos(profiles: Sequence[Any]) -> list[dict[str, Any]]:
    from rosbags.rosbag2.metadata import dump_qos_v9

    return dump_qos_v9(list(profiles))



@dataclass
class TopicInfo:
    topic: str
    msgtype: str
    msgdef: str
    rihs01: str
    qos: list[dict[str, Any]]
    count: int = 0


@dataclass
class FileInfo:
    path: str
    start_ns: int
    end_ns: int
    count: int



def hold_bag(path: Path) -> int:
    """Mark the bag as being written for as long as this process lives: an exclusive flock on the
    bag directory (the kernel drops it when the writer closes or is killed). Returns the fd."""
    import fcntl

    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise BagError(f"{path}: another writer is recording into this bag; expected a bag of its own") from None
    return fd


def being_written(path: Path) -> bool:
    """A live writer holds the bag (:func:`hold_bag`): its last file is open, not a killed one's."""
    import fcntl

    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)
    return False


def atomic_write(path: Path, text: str, fsync: bool) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf8") as fh:
        fh.write(text)
        fh.flush()
        if fsync:
            os.fsync(fh.fileno())
    os.replace(tmp, path)


def _q(text: str) -> str:
    """A YAML scalar for any string (a JSON string is a valid YAML double-quoted scalar)."""
    return json.dumps(text, ensure_ascii=False)


def metadata_text(topics: list[TopicInfo], files: list[FileInfo], custom: dict[str, str]) -> str:
    """metadata.yaml version 9, as rosbag2 and rosbags write it.

    Rendered by hand (nested values in JSON flow style, which is YAML) because it is rewritten
    after every file: PyYAML would cost O(files) Python work per rewrite, and a long session has
    thousands of files.
    """
    start = min((f.start_ns for f in files), default=0)
    end = max((f.end_ns for f in files), default=0)
    out = [
        "rosbag2_bagfile_information:",
        f"  version: {VERSION}",
        "  storage_identifier: mcap",
        "  relative_file_paths:" + ("" if files else " []"),
    ]
    out += [f"  - {_q(f.path)}" for f in files]
    out += [
        "  duration:",
        f"    nanoseconds: {max(0, end - start)}",
        "  starting_time:",
        f"    nanoseconds_since_epoch: {start}",
        f"  message_count: {sum(f.count for f in files)}",
        "  topics_with_message_count:" + ("" if topics else " []"),
    ]
    for t in topics:
        out += [
            "  - topic_metadata:",
            f"      name: {_q(t.topic)}",
            f"      type: {_q(t.msgtype)}",
            "      serialization_format: cdr",
            f"      offered_qos_profiles: {json.dumps(t.qos)}",
            f"      type_description_hash: {_q(t.rihs01)}",
            f"    message_count: {t.count}",
        ]
    out += ["  compression_format: ''", "  compression_mode: ''", "  files:" + ("" if files else " []")]
    for f in files:
        out += [
            f"  - path: {_q(f.path)}",
            "    starting_time:",
            f"      nanoseconds_since_epoch: {f.start_ns}",
            "    duration:",
            f"      nanoseconds: {max(0, f.end_ns - f.start_ns)}",
            f"    message_count: {f.count}",
        ]
    out += [f"  custom_data: {json.dumps(custom) if custom else 'null'}", f"  ros_distro: {ROS_DISTRO}", ""]
    return "\n".join(out)


def rosbag2_record(metadata_yaml: str) -> dict[str, str]:
    """The ``rosbag2`` Metadata record of an MCAP file, as Jazzy's MCAP storage plugin writes it
    (``serialized_metadata``: the bag's metadata without its top-level key), plus ``ROS_DISTRO``,
    the key older readers look for."""
    lines = metadata_yaml.splitlines()[1:]  # drop "rosbag2_bagfile_information:", dedent the rest
    return {"serialized_metadata": "\n".join(ln[2:] for ln in lines) + "\n", "ROS_DISTRO": ROS_DISTRO}


