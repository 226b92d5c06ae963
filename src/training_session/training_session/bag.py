"""rosbag2 bags on MCAP that survive a crash: a split writer, a recover command, a checked reader.

Why not rosbags' ``Writer`` as is: it writes one MCAP file and ``metadata.yaml`` only on
``close()``, so a killed recorder leaves a bag no reader opens. This writer keeps the rosbag2
layout (``metadata.yaml`` version 9 + ``<name>_<i>.mcap``, zstd per chunk, offered QoS in the
channel metadata and in ``metadata.yaml``) but rolls to a new MCAP file every ``split_seconds``
of data and rewrites ``metadata.yaml`` atomically after each file is closed. What is on disk is
then always a readable bag of every closed file; a crash loses only the open file (at most
``split_seconds`` of data plus what had not been received yet), and :func:`recover` salvages the
complete chunks of that truncated file and rebuilds ``metadata.yaml`` from the files on disk.

Message definitions and RIHS01 hashes come from rosbags' typestore, and the bags are read back
with rosbags' reader (:func:`open_bag`), so one code path writes bags for the ROS recorder and
for the in-process study runner (``BagWriter.write`` / ``BagWriter.write_msg``).
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import threading
import re
import sys
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Iterator, Sequence

import yaml
from mcap.records import MessageIndex

if TYPE_CHECKING:  # numpy is imported where blocks are written
    import numpy as np

__all__ = [
    "BagError",
    "BagWriter",
    "BagReader",
    "bag_files",
    "RecoverReport",
    "latched_qos",
    "open_bag",
    "recover",
    "recover_main",
    "typestore",
    "volatile_qos",
]

METADATA = "metadata.yaml"
VERSION = 9
_MAGIC = b"\x89MCAP0\r\n"
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when PyYAML has it: a long bag lists thousands of files


class BagError(RuntimeError):
    """A bag cannot be written, read or recovered; the message names the file and the problem."""


@lru_cache(maxsize=1)
def typestore():
    """rosbags' typestore of ROS 2 Jazzy (the message definitions this project uses)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


# ---- QoS ----------------------------------------------------------------------------------
def _qos(depth: int, transient_local: bool, best_effort: bool = False):
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    inf = QosTime(2147483647, 4294967295)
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


def _dump_qos(profiles: Sequence[Any]) -> list[dict[str, Any]]:
    from rosbags.rosbag2.metadata import dump_qos_v9

    return dump_qos_v9(list(profiles))


# ---- writer -------------------------------------------------------------------------------
@dataclass
class _Topic:
    topic: str
    msgtype: str
    msgdef: str
    rihs01: str
    qos: list[dict[str, Any]]
    count: int = 0


@dataclass
class _FileInfo:
    path: str
    start_ns: int
    end_ns: int
    count: int


def _empty_file_stats() -> dict[str, Any]:
    return {"start": None, "end": None, "count": 0}


class BagWriter:
    """Write a rosbag2 bag as a sequence of complete MCAP files.

    ``write(topic, msgtype, stamp_ns, cdr_bytes)`` records raw CDR bytes (never re-serialised);
    ``write_msg(topic, msg, stamp_ns)`` serialises a rosbags message object first. A topic is
    registered on its first message (or by :meth:`add_topic`, to give its offered QoS). Use as a
    context manager, or call :meth:`close`.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        split_seconds: float = 1.0,
        chunk_bytes: int = 256 * 1024,
        fsync: bool = True,
        custom_data: dict[str, str] | None = None,
        background_close: bool = False,
    ) -> None:
        if not split_seconds > 0.0:
            raise BagError(f"split_seconds = {split_seconds!r}: expected a positive number of seconds")
        self.path = Path(path)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise BagError(f"{self.path} exists already and is not an empty directory; not overwriting")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BagError(f"{self.path}: cannot create the bag directory: {exc}") from None
        self.split_ns = int(split_seconds * 1e9)
        self.chunk_bytes = int(chunk_bytes)
        self.fsync = fsync
        self.custom_data = dict(custom_data or {})
        self._topics: dict[str, _Topic] = {}
        self._ids: dict[str, int] = {}
        self._files: list[_FileInfo] = []
        self._mcap = None
        self._stream = None
        self._file_path: Path | None = None
        self._file_first_ns = 0
        self._file_stats = _empty_file_stats()
        self._file_channels: dict[str, int] = {}
        self._file_schemas: dict[str, int] = {}
        self._file_counts: dict[str, int] = {}
        self._next_index = 0
        self._closed = False
        self.message_count = 0
        # Closing a file (summary, last chunk, fsync, metadata.yaml) can take tens of ms on a busy
        # disk; with background_close a worker thread does it, so a recorder's callbacks never wait.
        self._lock = threading.Lock()
        self._jobs: queue.Queue | None = None
        self._worker: threading.Thread | None = None
        self._worker_error: BaseException | None = None
        if background_close:
            self._jobs = queue.Queue(maxsize=2)  # back-pressure: never more than 2 files awaiting their close
            self._worker = threading.Thread(target=self._work, name="bag-closer", daemon=True)
            self._worker.start()
        self._write_metadata()  # an empty but valid bag from the first moment

    # -- registration
    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Any] | None = None, *, latched: bool = False) -> None:
        """Register a topic with its type and offered QoS (default: reliable, volatile/latched)."""
        if topic in self._topics:
            if self._topics[topic].msgtype != msgtype:
                raise BagError(
                    f"{self.path}: topic {topic} is {self._topics[topic].msgtype}, cannot record it as {msgtype}"
                )
            return
        store = typestore()
        try:
            msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
            rihs01 = store.hash_rihs01(msgtype)
        except Exception:  # a type the typestore does not know: record bytes without a definition
            msgdef, rihs01 = "", ""
        if qos is None:
            qos = [latched_qos() if latched else volatile_qos()]
        with self._lock:
            self._topics[topic] = _Topic(topic, msgtype, msgdef, rihs01, _dump_qos(qos))

    # -- writing
    def write(self, topic: str, msgtype: str, stamp_ns: int, data: bytes | memoryview) -> None:
        """Record one serialised (CDR) message received at ``stamp_ns`` (bag time, ns)."""
        stamp_ns = int(stamp_ns)
        cid = self._channel_at(topic, msgtype, stamp_ns)
        self._mcap.add_message(cid, log_time=stamp_ns, data=bytes(data), publish_time=stamp_ns)
        self._file_counts[topic] = self._file_counts.get(topic, 0) + 1
        st = self._file_stats
        st["start"] = stamp_ns if st["start"] is None else min(st["start"], stamp_ns)
        st["end"] = stamp_ns if st["end"] is None else max(st["end"], stamp_ns)
        st["count"] += 1
        self.message_count += 1

    def write_block(self, topic: str, msgtype: str, stamps_ns: "np.ndarray", payloads: "np.ndarray") -> None:
        """Record n serialised messages of one size at once: ``payloads`` is an (n, L) uint8 array.

        The same records as n :meth:`write` calls (files still roll every ``split_seconds``,
        chunks still close at ``chunk_bytes``), built with numpy instead of one Python call per
        message: the in-process study writes its 100 Hz joint states this way. ``stamps_ns``
        must be non-decreasing.
        """
        import numpy as np

        stamps = np.asarray(stamps_ns, dtype=np.int64)
        data = np.ascontiguousarray(payloads, dtype=np.uint8)
        if data.ndim != 2 or data.shape[0] != stamps.shape[0]:
            raise BagError(f"{self.path}: write_block: expected one payload row per stamp, got {data.shape} for {stamps.shape}")
        if stamps.size and np.any(np.diff(stamps) < 0):
            raise BagError(f"{self.path}: write_block: stamps must be non-decreasing")
        rec = np.dtype([("op", "u1"), ("len", "<u8"), ("ch", "<u2"), ("seq", "<u4"), ("log", "<u8"),
                        ("pub", "<u8"), ("data", "u1", (data.shape[1],))])
        i = 0
        n = stamps.size
        while i < n:
            cid = self._channel_at(topic, msgtype, int(stamps[i]))
            builder = self._mcap._Writer__chunk_builder  # mcap 1.6 (pinned): the open chunk
            room = max(1, (self.chunk_bytes - builder.count) // rec.itemsize + 1)
            j = min(n, i + room, int(np.searchsorted(stamps, self._file_first_ns + self.split_ns, side="left")))
            j = max(j, i + 1)
            part = np.empty(j - i, dtype=rec)
            part["op"] = 0x05
            part["len"] = rec.itemsize - 9
            part["ch"] = cid
            part["seq"] = 0
            part["log"] = stamps[i:j]
            part["pub"] = stamps[i:j]
            part["data"] = data[i:j]
            self._append_records(builder, cid, part)
            self._file_counts[topic] = self._file_counts.get(topic, 0) + (j - i)
            st = self._file_stats
            lo, hi = int(stamps[i]), int(stamps[j - 1])
            st["start"] = lo if st["start"] is None else min(st["start"], lo)
            st["end"] = hi if st["end"] is None else max(st["end"], hi)
            st["count"] += j - i
            self.message_count += j - i
            i = j

    def _channel_at(self, topic: str, msgtype: str, stamp_ns: int) -> int:
        """The channel id of ``topic`` in the file that takes a message stamped ``stamp_ns``
        (rolling to a new file every ``split_seconds``, registering the topic where needed)."""
        if self._closed:
            raise BagError(f"{self.path}: bag is closed")
        if self._worker_error is not None:
            raise BagError(f"{self.path}: closing an MCAP file failed: {self._worker_error}")
        if topic not in self._topics:
            self.add_topic(topic, msgtype)
        if self._mcap is not None and stamp_ns - self._file_first_ns >= self.split_ns:
            self._close_file()
        if self._mcap is None:
            self._open_file(stamp_ns)
        cid = self._file_channels.get(topic)
        return cid if cid is not None else self._register(topic)

    def _append_records(self, builder: Any, cid: int, part: "np.ndarray") -> None:
        """Append pre-built message records to the open chunk and its message index; the same
        bookkeeping as mcap's ``Writer.add_message`` (statistics, chunk times, index entries)."""
        import numpy as np

        w = self._mcap
        stats = w._Writer__statistics
        lo, hi = int(part["log"][0]), int(part["log"][-1])
        m = part.shape[0]
        stats.message_start_time = lo if stats.message_count == 0 else min(lo, stats.message_start_time)
        stats.message_end_time = max(hi, stats.message_end_time)
        stats.channel_message_counts[cid] += m
        stats.message_count += m
        builder.message_start_time = lo if builder.num_messages == 0 else min(builder.message_start_time, lo)
        builder.message_end_time = max(builder.message_end_time, hi)
        index = builder.message_indices.get(cid)
        if not isinstance(index, _BlockIndex):  # none yet, or mcap's own (single writes came first)
            index = builder.message_indices[cid] = _BlockIndex(cid, index.records if index is not None else [])
        offsets = builder.count + np.arange(m, dtype=np.uint64) * np.uint64(part.dtype.itemsize)
        index.blocks.append(np.column_stack([part["log"], offsets]).astype("<u8"))
        builder.num_messages += m
        builder.record_writer.write(part.tobytes())
        w._Writer__maybe_finalize_chunk()

    def write_msg(self, topic: str, msg: Any, stamp_ns: int) -> None:
        """Serialise a rosbags message object with the typestore and record it."""
        msgtype = msg.__msgtype__
        self.write(topic, msgtype, stamp_ns, typestore().serialize_cdr(msg, msgtype))

    def roll(self) -> None:
        """Close the open file now (e.g. from a wall-clock timer when data time stands still)."""
        if self._mcap is not None:
            self._close_file()

    def close(self) -> None:
        if self._closed:
            return
        self._close_file()
        if self._worker is not None:
            self._jobs.put(None)
            self._worker.join()
        self._write_metadata()
        self._closed = True
        if self._worker_error is not None:
            raise BagError(f"{self.path}: closing an MCAP file failed: {self._worker_error}")

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def open_file_first_ns(self) -> int | None:
        return self._file_first_ns if self._mcap is not None else None

    # -- internals
    def _open_file(self, first_ns: int) -> None:
        from mcap.writer import CompressionType, Writer

        self._file_path = self.path / f"{self.path.name}_{self._next_index}.mcap"
        self._next_index += 1
        self._stream = open(self._file_path, "xb")
        self._mcap = Writer(self._stream, chunk_size=self.chunk_bytes, compression=CompressionType.ZSTD)
        self._mcap.start(profile="ros2", library="pi2aan training_session")
        self._file_first_ns = first_ns
        self._file_stats = _empty_file_stats()
        self._file_channels = {}
        self._file_schemas = {}
        self._file_counts = {}

    def _register(self, topic: str) -> int:
        t = self._topics[topic]
        sid = self._file_schemas.get(t.msgtype)
        if sid is None:
            sid = self._mcap.register_schema(t.msgtype, "ros2msg", t.msgdef.encode())
            self._file_schemas[t.msgtype] = sid
        cid = self._mcap.register_channel(
            topic,
            "cdr",
            sid,
            {"offered_qos_profiles": yaml.safe_dump(t.qos, sort_keys=False), "topic_type_hash": t.rihs01},
        )
        self._file_channels[topic] = cid
        return cid

    def _close_file(self) -> None:
        if self._mcap is None:
            return
        job = (self._mcap, self._stream, self._file_path, dict(self._file_stats), dict(self._file_counts))
        self._mcap = None
        self._stream = None
        if self._jobs is not None:
            self._jobs.put(job)
        else:
            self._finish(job)

    def _finish(self, job: tuple) -> None:
        mcap, stream, file_path, st, counts = job
        mcap.finish()
        stream.flush()
        if self.fsync:
            os.fsync(stream.fileno())
        stream.close()
        with self._lock:
            if st["count"]:
                self._files.append(_FileInfo(file_path.name, st["start"], st["end"], st["count"]))
                for topic, n in counts.items():
                    self._topics[topic].count += n
            else:
                file_path.unlink(missing_ok=True)
        self._write_metadata()

    def _work(self) -> None:
        while True:
            job = self._jobs.get()
            if job is None:
                return
            try:
                self._finish(job)
            except BaseException as exc:  # reported by the next write() / close()
                self._worker_error = exc

    def _write_metadata(self) -> None:
        with self._lock:
            text = _metadata_text(list(self._topics.values()), self._files, self.custom_data)
            _atomic_write(self.path / METADATA, text, self.fsync)


class _BlockIndex(MessageIndex):
    """A chunk's message index for one channel whose entries come mostly in numpy blocks.

    mcap's MessageIndex writes its (log time, offset) entries with two Python calls each; this one
    writes the blocks' entries as one array, merged with any single writes' entries by offset."""

    def __init__(self, channel_id: int, records: list) -> None:
        super().__init__(channel_id=channel_id, records=records)
        self.blocks: list = []

    def write(self, stream: Any) -> None:
        import numpy as np
        from mcap.opcode import Opcode

        parts = list(self.blocks)
        if self.records:
            parts.append(np.asarray(self.records, dtype="<u8").reshape(-1, 2))
        entries = np.concatenate(parts) if parts else np.zeros((0, 2), dtype="<u8")
        if len(parts) > 1:
            entries = entries[np.argsort(entries[:, 1], kind="stable")]
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write2(self.channel_id)
        stream.write4(entries.shape[0] * 16)
        stream.write(np.ascontiguousarray(entries, dtype="<u8").tobytes())
        stream.finish_record()


def _atomic_write(path: Path, text: str, fsync: bool) -> None:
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


def _metadata_text(topics: list[_Topic], files: list[_FileInfo], custom: dict[str, str]) -> str:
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
    out += [f"  custom_data: {json.dumps(custom) if custom else 'null'}", "  ros_distro: jazzy", ""]
    return "\n".join(out)


# ---- recover ------------------------------------------------------------------------------
@dataclass
class RecoverReport:
    """What :func:`recover` found and did."""

    path: Path
    files: list[str] = field(default_factory=list)
    salvaged: dict[str, int] = field(default_factory=dict)  # file -> messages kept of a truncated file
    dropped: list[str] = field(default_factory=list)  # files with nothing readable (removed)
    message_count: int = 0
    duration_s: float = 0.0

    def text(self) -> str:
        lines = [f"{self.path}: {len(self.files)} file(s), {self.message_count} messages, {self.duration_s:.3f} s"]
        for name, n in self.salvaged.items():
            lines.append(f"  {name}: truncated, {n} messages salvaged from its complete chunks")
        for name in self.dropped:
            lines.append(f"  {name}: nothing readable, removed")
        return "\n".join(lines)


def _file_index(name: str) -> tuple[int, str]:
    m = re.search(r"_(\d+)\.mcap$", name)
    return (int(m.group(1)) if m else 1 << 30, name)


def _is_complete(path: Path) -> bool:
    size = path.stat().st_size
    if size < 2 * len(_MAGIC):
        return False
    with open(path, "rb") as fh:
        head = fh.read(len(_MAGIC))
        fh.seek(-len(_MAGIC), os.SEEK_END)
        tail = fh.read(len(_MAGIC))
    if head != _MAGIC or tail != _MAGIC:
        return False
    try:
        from mcap.reader import make_reader

        with open(path, "rb") as fh:
            return make_reader(fh).get_summary() is not None
    except Exception:
        return False


def _salvage(path: Path) -> int:
    """Rewrite a truncated MCAP file from its readable records; return the messages kept."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    from mcap.writer import CompressionType, Writer

    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    with open(path, "rb") as fh:
        reader = StreamReader(fh, emit_chunks=False, record_size_limit=1 << 30)
        try:
            for rec in reader.records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    messages.append(rec)
        except Exception:  # the truncated (or garbled) end: keep what came before it
            pass
    messages = [m for m in messages if m.channel_id in channels]
    if not messages:
        return 0
    tmp = path.with_name(path.name + ".recovering")
    with open(tmp, "wb") as out:
        w = Writer(out, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="pi2aan training_session (recovered)")
        sid_map: dict[int, int] = {}
        cid_map: dict[int, int] = {}
        for cid, ch in channels.items():
            sc = schemas.get(ch.schema_id)
            if sc is not None and ch.schema_id not in sid_map:
                sid_map[ch.schema_id] = w.register_schema(sc.name, sc.encoding, sc.data)
            cid_map[cid] = w.register_channel(ch.topic, ch.message_encoding, sid_map.get(ch.schema_id, 0), ch.metadata)
        for m in messages:
            w.add_message(cid_map[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence)
        w.finish()
        out.flush()
        os.fsync(out.fileno())
    os.replace(tmp, path)
    return len(messages)


def _scan(path: Path) -> tuple[dict[str, dict[str, Any]], _FileInfo]:
    """Topics (type, qos, hash, count) and extent of one complete MCAP file."""
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    if summary is None or summary.statistics is None:
        raise BagError(f"{path}: MCAP file has no summary")
    topics: dict[str, dict[str, Any]] = {}
    for cid, ch in summary.channels.items():
        sc = summary.schemas.get(ch.schema_id)
        qos_text = ch.metadata.get("offered_qos_profiles", "")
        try:
            qos = yaml.safe_load(qos_text) if qos_text else []
        except yaml.YAMLError:
            qos = []
        topics[ch.topic] = {
            "type": sc.name if sc is not None else "",
            "msgdef": sc.data.decode() if sc is not None else "",
            "qos": qos if isinstance(qos, list) else [],
            "hash": ch.metadata.get("topic_type_hash", ""),
            "count": summary.statistics.channel_message_counts.get(cid, 0),
        }
    st = summary.statistics
    return topics, _FileInfo(path.name, st.message_start_time, st.message_end_time, st.message_count)


def recover(path: str | Path) -> RecoverReport:
    """Make a killed bag whole: salvage truncated MCAP files, rebuild metadata.yaml from disk."""
    path = Path(path)
    if not path.is_dir():
        raise BagError(f"{path}: not a bag directory")
    names = sorted((p.name for p in path.glob("*.mcap")), key=_file_index)
    if not names:
        raise BagError(f"{path}: no .mcap files to recover")
    for stale in path.glob("*.recovering"):
        stale.unlink()
    report = RecoverReport(path)
    topics: dict[str, _Topic] = {}
    files: list[_FileInfo] = []
    for name in names:
        fp = path / name
        if not _is_complete(fp):
            kept = _salvage(fp)
            if kept == 0:
                fp.unlink()
                report.dropped.append(name)
                continue
            report.salvaged[name] = kept
        ftopics, info = _scan(fp)
        files.append(info)
        for topic, d in ftopics.items():
            t = topics.get(topic)
            if t is None:
                topics[topic] = _Topic(topic, d["type"], d["msgdef"], d["hash"], d["qos"], d["count"])
            else:
                t.count += d["count"]
    old_custom: dict[str, str] = {}
    try:
        old = yaml.safe_load((path / METADATA).read_text())
        old_custom = old["rosbag2_bagfile_information"].get("custom_data") or {}
    except Exception:
        pass
    _atomic_write(path / METADATA, _metadata_text(list(topics.values()), files, old_custom), True)
    report.files = [f.path for f in files]
    report.message_count = sum(f.count for f in files)
    if files:
        report.duration_s = (max(f.end_ns for f in files) - min(f.start_ns for f in files)) / 1e9
    return report


def recover_main(argv: list[str] | None = None) -> int:
    """Console script ``pi2aan-bag-recover BAG...``."""
    ap = argparse.ArgumentParser(
        prog="pi2aan-bag-recover",
        description="Make a bag whose recorder was killed whole again: keep the complete chunks of a "
        "truncated MCAP file and rebuild metadata.yaml from the files on disk.",
    )
    ap.add_argument("bags", nargs="+", metavar="BAG", help="bag directory")
    args = ap.parse_args(argv)
    code = 0
    for b in args.bags:
        try:
            print(recover(b).text())
        except BagError as exc:
            print(f"error: {exc}", file=sys.stderr)
            code = 1
    return code


# ---- reader -------------------------------------------------------------------------------
class BagReader:
    """A checked rosbags reader: every failure is a :class:`BagError` naming the file."""

    def __init__(self, path: Path, reader: Any) -> None:
        self.path = path
        self._reader = reader

    @property
    def topics(self) -> dict[str, str]:
        """Topic → message type."""
        return {c.topic: c.msgtype for c in self._reader.connections}

    @property
    def message_counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for c in self._reader.connections:
            out[c.topic] = out.get(c.topic, 0) + c.msgcount
        return out

    @property
    def message_count(self) -> int:
        return self._reader.message_count

    @property
    def start_ns(self) -> int:
        return self._reader.start_time

    @property
    def end_ns(self) -> int:
        return self._reader.end_time

    def connections(self) -> list[Any]:
        return list(self._reader.connections)

    def qos(self, topic: str) -> list[Any]:
        for c in self._reader.connections:
            if c.topic == topic:
                return list(getattr(c.ext, "offered_qos_profiles", []) or [])
        return []

    def raw(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, str, int, bytes]]:
        """(topic, msgtype, bag stamp ns, CDR bytes) in bag-time order."""
        conns = self._reader.connections
        if topics is not None:
            wanted = set(topics)
            conns = [c for c in conns if c.topic in wanted]
            if not conns:
                return
        try:
            for conn, stamp, data in self._reader.messages(connections=conns):
                yield conn.topic, conn.msgtype, stamp, data
        except BagError:
            raise
        except Exception as exc:
            raise BagError(f"{self.path}: cannot read messages ({type(exc).__name__}: {exc}); "
                           f"if the recorder was killed, run: pi2aan-bag-recover {self.path}") from None

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, Any]]:
        """(topic, bag stamp ns, deserialised rosbags message)."""
        store = typestore()
        for topic, msgtype, stamp, data in self.raw(topics):
            try:
                msg = store.deserialize_cdr(data, msgtype)
            except Exception as exc:
                raise BagError(f"{self.path}: a {msgtype} message on {topic} cannot be decoded: {exc}") from None
            yield topic, stamp, msg

    def close(self) -> None:
        try:
            self._reader.close()
        except Exception:
            pass

    def __enter__(self) -> "BagReader":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def bag_files(path: str | Path) -> list[Path]:
    """The MCAP files of a bag directory as its metadata.yaml lists them, each checked to exist and to
    start and end with the MCAP magic; a bad bag raises one BagError naming the file."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag")
    if not path.is_dir():
        raise BagError(f"{path}: expected a rosbag2 bag directory (metadata.yaml + .mcap files), got a file")
    meta = path / METADATA
    if not meta.exists():
        hint = f"; it has .mcap files: run pi2aan-bag-recover {path}" if any(path.glob("*.mcap")) else ""
        raise BagError(f"{meta}: missing, {path} is not a rosbag2 bag{hint}")
    try:
        data = yaml.load(meta.read_text(), Loader=_YAML_LOADER)
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise BagError(f"{meta}: not valid YAML ({exc.__class__.__name__})") from None
    if not isinstance(data, dict) or "rosbag2_bagfile_information" not in data:
        raise BagError(f"{meta}: not rosbag2 metadata (no 'rosbag2_bagfile_information')")
    files = data["rosbag2_bagfile_information"].get("relative_file_paths") or []
    paths = [path / str(rel) for rel in (files if isinstance(files, list) else [])]
    for fp in paths:
        if not fp.is_file():
            raise BagError(f"{fp}: listed in metadata.yaml but missing")
        with open(fp, "rb") as fh:
            head = fh.read(len(_MAGIC))
            fh.seek(max(0, fp.stat().st_size - len(_MAGIC)))
            tail = fh.read(len(_MAGIC))
        if head != _MAGIC:
            raise BagError(f"{fp}: not an MCAP file (bad magic)")
        if tail != _MAGIC:
            raise BagError(f"{fp}: truncated MCAP file; if the recorder was killed, run: pi2aan-bag-recover {path}")
    return paths


def open_bag(path: str | Path) -> BagReader:
    """Open a bag directory with rosbags' reader; a bad bag raises one BagError naming the file."""
    path = Path(path)
    bag_files(path)
    from rosbags.rosbag2 import Reader

    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:
        raise BagError(f"{path}: cannot open bag ({type(exc).__name__}: {exc}); "
                       f"if the recorder was killed, run: pi2aan-bag-recover {path}") from None
    return BagReader(path, reader)
