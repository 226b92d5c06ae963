"""rosbag2 bags on MCAP that survive a crash: a writer, a recover command, a checked reader.

Why not rosbags' ``Writer`` as is: it writes one MCAP file and ``metadata.yaml`` only on
``close()``, so a killed recorder leaves a bag no reader opens. This writer keeps the rosbag2
layout (``metadata.yaml`` version 9 + ``<name>_<i>.mcap``, zstd per chunk, offered QoS in the
channel metadata and in ``metadata.yaml``, a ``rosbag2`` Metadata record in every file) and:

- closes a chunk after ``chunk_seconds`` of data (or ``chunk_bytes``), writes it to the file at
  once and fsyncs it (on the closing thread), so a killed writer loses at most the open chunk;
- rolls to a new file on :meth:`roll` (the recorder: at each walking bout) or after
  ``split_seconds`` of data, and rewrites ``metadata.yaml`` atomically after each closed file.

What is on disk is then always a bag whose closed files are complete, and whose open file ends
in complete chunks up to the last second: :func:`session_bag.recovery.recover` rewrites it from
those chunks and rebuilds ``metadata.yaml`` from the files on disk.

Message definitions and RIHS01 hashes come from rosbags' typestore, and the bags are read back
with rosbags' reader (:func:`open_bag`), so one code path writes bags for the ROS recorder and
for the in-process study runner (``BagWriter.write`` / ``BagWriter.write_msg``).
"""


from __future__ import annotations

import os
import queue
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:  # numpy is imported where blocks are written
    import numpy as np

from .layout import (
    METADATA,
    ROSBAG2_RECORD,
    BagError,
    FileInfo,
    TopicInfo,
    atomic_write,
    dump_qos,
    hold_bag,
    latched_qos,
    metadata_text,
    rosbag2_record,
    typestore,
    volatile_qos,
)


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
        split_seconds: float | None = None,
        chunk_seconds: float = 1.0,
        chunk_bytes: int = 4 * 1024 * 1024,
        fsync: bool = True,
        custom_data: dict[str, str] | None = None,
        background_close: bool = False,
    ) -> None:
        if split_seconds is not None and not split_seconds > 0.0:
            raise BagError(f"split_seconds = {split_seconds!r}: expected a positive number of seconds (or None)")
        if not chunk_seconds > 0.0:
            raise BagError(f"chunk_seconds = {chunk_seconds!r}: expected a positive number of seconds")
        self.path = Path(path)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise BagError(f"{self.path} exists already and is not an empty directory; not overwriting")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BagError(f"{self.path}: cannot create the bag directory: {exc}") from None
        self._hold: int | None = hold_bag(self.path)  # readers tell our open file from a killed writer's
        self.split_ns = int(split_seconds * 1e9) if split_seconds is not None else None
        self.chunk_ns = int(chunk_seconds * 1e9)
        self.chunk_bytes = int(chunk_bytes)
        self._chunks_written = 0  # chunks of the open file that reached the file (flushed)
        self.chunks_written = 0  # of the whole bag
        self.fsync = fsync
        self.custom_data = dict(custom_data or {})
        self._topics: dict[str, TopicInfo] = {}
        self._written: set[str] = set()  # topics with a channel in some file
        self._ids: dict[str, int] = {}
        self._files: list[FileInfo] = []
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
        from rosbags.typesys import TypesysError

        store = typestore()
        try:
            msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
            rihs01 = store.hash_rihs01(msgtype)
        except (TypesysError, KeyError):  # a type the typestore does not know: record bytes without a definition
            msgdef, rihs01 = "", ""
        if qos is None:
            qos = [latched_qos() if latched else volatile_qos()]
        with self._lock:
            self._topics[topic] = TopicInfo(topic, msgtype, msgdef, rihs01, dump_qos(qos))

    def set_qos(self, topic: str, qos: Sequence[Any]) -> bool:
        """The offered QoS of a registered topic, learnt later (from the graph), as long as none of
        its messages is written: rosbags matches each file's channel to metadata.yaml's topic by
        its QoS, so it never changes within a bag. Returns whether it was set."""
        with self._lock:
            t = self._topics.get(topic)
            if t is None or t.count or topic in self._written:
                return False
            t.qos = dump_qos(qos)
            return True

    # -- writing
    def write(self, topic: str, msgtype: str, stamp_ns: int, data: bytes | memoryview) -> None:
        """Record one serialised (CDR) message received at ``stamp_ns`` (bag time, ns)."""
        stamp_ns = int(stamp_ns)
        cid = self._channel_at(topic, msgtype, stamp_ns)
        builder = self._mcap.open_chunk
        if builder.num_messages and stamp_ns - builder.message_start_time >= self.chunk_ns:
            self._mcap.flush()  # the chunk holds chunk_seconds of data: to the file now
        self._mcap.add_message(cid, log_time=stamp_ns, data=bytes(data), publish_time=stamp_ns)
        self._after_chunk()
        self._file_counts[topic] = self._file_counts.get(topic, 0) + 1
        st = self._file_stats
        st["start"] = stamp_ns if st["start"] is None else min(st["start"], stamp_ns)
        st["end"] = stamp_ns if st["end"] is None else max(st["end"], stamp_ns)
        st["count"] += 1
        self.message_count += 1

    def _after_chunk(self) -> None:
        """If mcap closed a chunk (chunk_bytes reached), flush it to the file and have it fsynced."""
        n = self._mcap.chunk_count
        if n != self._chunks_written:
            self.chunks_written += n - self._chunks_written
            self._chunks_written = n
            self._stream.flush()
            self._request_sync()

    def flush(self) -> None:
        """Close the open chunk now and write it to the file (and fsync it): the recorder calls
        this from a wall-clock timer, so data time standing still never keeps a chunk in memory."""
        if self._mcap is None:
            return
        if self._mcap.open_chunk.num_messages:
            self._mcap.flush()
            self._after_chunk()

    def _request_sync(self) -> None:
        if not self.fsync:
            return
        if self._jobs is None:
            os.fsync(self._stream.fileno())
            return
        try:  # the closing thread fsyncs; a sync already queued covers this one too
            self._jobs.put_nowait(("sync", self._stream))
        except queue.Full:
            pass

    def write_block(self, topic: str, msgtype: str, stamps_ns: np.ndarray, payloads: np.ndarray) -> None:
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
            raise BagError(
                f"{self.path}: write_block: expected one payload row per stamp, got {data.shape} for {stamps.shape}"
            )
        if stamps.size and np.any(np.diff(stamps) < 0):
            raise BagError(f"{self.path}: write_block: stamps must be non-decreasing")
        rec = np.dtype([("op", "u1"), ("len", "<u8"), ("ch", "<u2"), ("seq", "<u4"), ("log", "<u8"),
                        ("pub", "<u8"), ("data", "u1", (data.shape[1],))])
        i = 0
        n = stamps.size
        while i < n:
            cid = self._channel_at(topic, msgtype, int(stamps[i]))
            builder = self._mcap.open_chunk
            if builder.num_messages and int(stamps[i]) - builder.message_start_time >= self.chunk_ns:
                self._mcap.flush()
                self._after_chunk()
            chunk_start = builder.message_start_time if builder.num_messages else int(stamps[i])
            room = max(1, (self.chunk_bytes - builder.count) // rec.itemsize + 1)
            j = min(n, i + room, int(np.searchsorted(stamps, chunk_start + self.chunk_ns, side="left")))
            if self.split_ns is not None:
                j = min(j, int(np.searchsorted(stamps, self._file_first_ns + self.split_ns, side="left")))
            j = max(j, i + 1)
            part = np.empty(j - i, dtype=rec)
            part["op"] = 0x05
            part["len"] = rec.itemsize - 9
            part["ch"] = cid
            part["seq"] = 0
            part["log"] = stamps[i:j]
            part["pub"] = stamps[i:j]
            part["data"] = data[i:j]
            self._mcap.append_records(cid, part)
            self._after_chunk()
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
        if self._mcap is not None and self.split_ns is not None and stamp_ns - self._file_first_ns >= self.split_ns:
            self._close_file()
        if self._mcap is None:
            self._open_file(stamp_ns)
        cid = self._file_channels.get(topic)
        return cid if cid is not None else self._register(topic)

    def write_msg(self, topic: str, msg: Any, stamp_ns: int) -> None:
        """Serialise a rosbags message object with the typestore and record it."""
        msgtype = msg.__msgtype__
        self.write(topic, msgtype, stamp_ns, typestore().serialize_cdr(msg, msgtype))

    def roll(self) -> None:
        """Close the open file now; the next message starts a new one (the recorder: a new bout)."""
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
        if self._hold is not None:
            os.close(self._hold)
            self._hold = None
        if self._worker_error is not None:
            raise BagError(f"{self.path}: closing an MCAP file failed: {self._worker_error}")

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def open_file_first_ns(self) -> int | None:
        return self._file_first_ns if self._mcap is not None else None

    # -- internals
    def _open_file(self, first_ns: int) -> None:
        from mcap.writer import CompressionType

        from .mcap_chunks import ChunkWriter

        self._file_path = self.path / f"{self.path.name}_{self._next_index}.mcap"
        self._next_index += 1
        self._stream = open(self._file_path, "xb")
        # data CRCs on: the DataEnd record's CRC of the whole data section is the reader's
        # one-pass check that nothing in the file changed (session_bag.integrity)
        self._mcap = ChunkWriter(self._stream, chunk_size=self.chunk_bytes, compression=CompressionType.ZSTD,
                            enable_data_crcs=True)
        self._chunks_written = 0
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
        self._written.add(topic)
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
        with self._lock:
            if st["count"]:
                self._files.append(FileInfo(file_path.name, st["start"], st["end"], st["count"]))
                for topic, n in counts.items():
                    self._topics[topic].count += n
            text = metadata_text(list(self._topics.values()), self._files, self.custom_data)
        if st["count"]:
            mcap.flush()  # the last chunk before the record, as rosbag2 writes it at the end
            mcap.add_metadata(ROSBAG2_RECORD, rosbag2_record(text))  # the bag as of this file
        mcap.finish()
        stream.flush()
        if self.fsync:
            os.fsync(stream.fileno())
        stream.close()
        if not st["count"]:
            file_path.unlink(missing_ok=True)
        self._write_metadata()

    def _work(self) -> None:
        while True:
            job = self._jobs.get()
            if job is None:
                return
            try:
                if job[0] == "sync":
                    if not job[1].closed:
                        os.fsync(job[1].fileno())
                    continue
                self._finish(job)
            except BaseException as exc:  # reported by the next write() / close()
                self._worker_error = exc

    def _write_metadata(self) -> None:
        with self._lock:
            text = metadata_text(list(self._topics.values()), self._files, self.custom_data)
            atomic_write(self.path / METADATA, text, self.fsync)

