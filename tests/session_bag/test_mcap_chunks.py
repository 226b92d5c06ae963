"""session_bag.mcap_chunks: the one place that reaches into mcap's Writer means what it assumes.

If an mcap release renames or changes the open chunk, the statistics or the chunk closing, these
fail by name (and constraints.txt's pin is what to look at), instead of the bags being wrong.
"""

from __future__ import annotations

import io

import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType

from session_bag.mcap_chunks import ChunkWriter


def start(chunk_size: int = 1 << 20) -> tuple[io.BytesIO, ChunkWriter, int]:
    buf = io.BytesIO()
    w = ChunkWriter(buf, chunk_size=chunk_size, compression=CompressionType.ZSTD, enable_data_crcs=True)
    w.start(profile="ros2", library="test")
    sid = w.register_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data")
    return buf, w, w.register_channel("/x", "cdr", sid)


def records(stamps: np.ndarray, payloads: np.ndarray, cid: int) -> np.ndarray:
    rec = np.dtype([("op", "u1"), ("len", "<u8"), ("ch", "<u2"), ("seq", "<u4"), ("log", "<u8"),
                    ("pub", "<u8"), ("data", "u1", (payloads.shape[1],))])
    part = np.empty(stamps.size, dtype=rec)
    part["op"], part["len"], part["ch"], part["seq"] = 0x05, rec.itemsize - 9, cid, 0
    part["log"] = part["pub"] = stamps
    part["data"] = payloads
    return part


def test_the_open_chunk_and_the_chunk_count_follow_the_writes():
    _, w, cid = start()
    assert w.open_chunk.num_messages == 0 and w.chunk_count == 0
    w.add_message(cid, log_time=5, data=b"12345678", publish_time=5)
    assert w.open_chunk.num_messages == 1 and w.open_chunk.message_start_time == 5
    w.flush()
    assert w.chunk_count == 1 and w.open_chunk.num_messages == 0


def test_appended_blocks_read_back_as_the_messages_with_single_writes_between():
    buf, w, cid = start()
    w.add_message(cid, log_time=1, data=b"\x00" * 8, publish_time=1)
    stamps = np.arange(2, 12, dtype=np.int64)
    payloads = np.arange(80, dtype=np.uint8).reshape(10, 8)
    w.append_records(cid, records(stamps, payloads, cid))
    w.add_message(cid, log_time=12, data=b"\xff" * 8, publish_time=12)
    w.finish()
    got = [(m.log_time, bytes(m.data)) for _, _, m in make_reader(io.BytesIO(buf.getvalue())).iter_messages()]
    want = [(1, b"\x00" * 8)] + [(int(t), bytes(p)) for t, p in zip(stamps, payloads)] + [(12, b"\xff" * 8)]
    assert got == want


def test_a_full_chunk_is_closed_by_append_records_as_by_add_message():
    _, w, cid = start(chunk_size=256)
    stamps = np.arange(100, dtype=np.int64)
    w.append_records(cid, records(stamps, np.zeros((100, 8), dtype=np.uint8), cid))
    assert w.chunk_count == 1 and w.open_chunk.num_messages == 0
