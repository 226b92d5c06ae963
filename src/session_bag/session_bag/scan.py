"""Column reads of a bag's topics straight from its MCAP chunks: the analysis's fast path.

rosbags yields one message at a time, about 4 µs each in Python, and a session bag is mostly
100 Hz joint states (426,000 of them in the paper's protocol). This module makes one pass over
each file's top-level records (statistics, schemas, channels, chunks, and the message index of
each channel that follows its chunk), decompresses each chunk that holds a wanted topic once, and
gathers the message records of the wanted channels with numpy: their log times and the offset and
size of every payload, as arrays. A caller then decodes fixed-layout payloads column-wise
(:meth:`Records.column`) and the rest one by one (:meth:`Records.payload`).

It reads what the MCAP specification describes for chunked, indexed files with a summary
(rosbag2's MCAP plugin by default and :class:`session_bag.writer.BagWriter` write them).
Anything else — no statistics, no message index, channels that only chunks define, a compression
it cannot undo, a record that does not check — raises :class:`ScanError`, and the caller reads the
bag the ordinary way (rosbags), which names what is wrong with it.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .integrity import decompress, time_range
from .layout import BagError

__all__ = ["Records", "Scan", "ScanError", "scan"]

MAGIC = b"\x89MCAP0\r\n"
_OP_MESSAGE, _OP_CHUNK, _OP_MESSAGE_INDEX = 0x05, 0x06, 0x07
_MESSAGE_HEADER = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel id, sequence, log time, publish time


class ScanError(RuntimeError):
    """The file is not what the fast path reads; read it with rosbags instead."""


@dataclass
class Records:
    """The messages of one topic, in log-time order: payload k is ``buf[start[k] : start[k] + size[k]]``."""

    topic: str
    buf: np.ndarray        # uint8: the decompressed chunks that hold a wanted topic, one after another
    log_time_ns: np.ndarray  # int64
    start: np.ndarray      # int64 offsets into buf
    size: np.ndarray       # int64 payload sizes

    def __len__(self) -> int:
        return int(self.start.size)

    def payload(self, k: int) -> bytes:
        s = int(self.start[k])
        return self.buf[s : s + int(self.size[k])].tobytes()

    def column(self, offset: int | np.ndarray, dtype: str, rows: np.ndarray | None = None) -> np.ndarray:
        """The value of ``dtype`` at byte ``offset`` of each payload (of ``rows``, default all).

        The caller checks that every payload is long enough (``size >= offset + itemsize``)."""
        start = self.start if rows is None else self.start[rows]
        return _strided(self.buf, dtype)[start + offset]

    def equal_bytes(self, lo: int, expected: bytes, rows: np.ndarray | None = None) -> np.ndarray:
        """True where bytes ``lo … lo + len(expected)`` of the payload are ``expected`` (sizes are checked)."""
        start = self.start if rows is None else self.start[rows]
        size = self.size if rows is None else self.size[rows]
        ok = size >= lo + len(expected)
        if not expected:
            return ok
        at = np.where(ok, start + lo, 0)
        n = len(expected)
        if n < 8:
            return ok & np.all(self.buf[at[:, None] + np.arange(n)] == np.frombuffer(expected, np.uint8), axis=1)
        # 8-byte words at 0, 8, … and one that ends at the last byte (it may overlap the one before)
        view = _strided(self.buf, "<u8")
        for j in list(range(0, n - 7, 8)) + [n - 8]:
            ok &= view[at + j] == np.frombuffer(expected, "<u8", count=1, offset=j)[0]
        return ok


@dataclass
class Scan:
    """What :func:`scan` read from the files of one bag."""

    records: dict[str, Records]  # the wanted topics that have messages
    topics: dict[str, str]       # every topic of the bag → its message type
    message_count: int           # messages of every topic


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    try:
        return decompress(compression, data, size)
    except ValueError as exc:
        raise ScanError(str(exc)) from None


def _string(data: bytes, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", data, pos)
    return data[pos + 4 : pos + 4 + n].decode(), pos + 4 + n


def _walk(data: bytes, path: Path) -> tuple[dict, dict, list, dict[int, int], int]:
    """One pass over the top-level records: schemas {id: name}, channels {id: (topic, encoding,
    schema id)}, chunks [(offset, compression, uncompressed size, {channel: message index offset})],
    the statistics' messages per channel, and the message count."""
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str, int]] = {}
    chunks: list[tuple[int, str, int, dict[int, int]]] = []
    per_channel: dict[int, int] | None = None
    count = 0
    pos, end = len(MAGIC), len(data) - len(MAGIC)
    unpack = struct.unpack_from
    while pos < end:
        op, length = unpack("<BQ", data, pos)
        body = pos + 9
        if body + length > end:
            raise ScanError(f"{path}: a record at byte {pos} runs past the end of the file")
        if op == 0x03:  # Schema: id, name, encoding, data
            (sid,) = unpack("<H", data, body)
            schemas[sid], _ = _string(data, body + 2)
        elif op == 0x04:  # Channel: id, schema id, topic, message encoding, metadata
            cid, sid = unpack("<HH", data, body)
            topic, q = _string(data, body + 4)
            encoding, _ = _string(data, q)
            channels[cid] = (topic, encoding, sid)
        elif op == _OP_CHUNK:  # start, end, uncompressed size, crc, compression, records
            (usize,) = unpack("<Q", data, body + 16)
            compression, _ = _string(data, body + 28)
            chunks.append((pos, compression, usize, {}))
        elif op == _OP_MESSAGE_INDEX:  # follows its chunk
            if not chunks:
                raise ScanError(f"{path}: a message index at byte {pos} before any chunk")
            (cid,) = unpack("<H", data, body)
            chunks[-1][3][cid] = pos
        elif op == 0x0B:  # Statistics
            (count,) = unpack("<Q", data, body)
            q = body + 8 + 2 + 4 * 4 + 8 + 8
            (n,) = unpack("<I", data, q)
            pairs = unpack(f"<{n // 10 * 'HQ'}", data, q + 4) if n else ()
            per_channel = dict(zip(pairs[0::2], pairs[1::2]))
        elif op == _OP_MESSAGE:
            raise ScanError(f"{path}: a message outside any chunk")
        elif op == 0x02:  # Footer
            break
        pos = body + length
    if per_channel is None:
        raise ScanError(f"{path}: no statistics record")
    return schemas, channels, chunks, per_channel, count


def _scan_file(path: Path, topics: set[str], seen: dict[str, str],
               skip: set[int] = frozenset()) -> tuple[dict[str, list], int]:  # type: ignore[assignment]
    """Per topic, per chunk: (decompressed chunk, log times, payload starts, sizes) of one file,
    and the file's message count; ``seen`` collects every topic's message type. The chunks at
    the byte offsets ``skip`` (damaged ones, --skip-damaged) are left out."""
    data = path.read_bytes()
    if data[: len(MAGIC)] != MAGIC or data[-len(MAGIC):] != MAGIC:
        raise ScanError(f"{path}: not a complete MCAP file")
    schemas, channels, chunks, per_channel, count = _walk(data, path)
    if any(n and cid not in channels for cid, n in per_channel.items()):
        # channels that only chunks define (a writer that does not repeat them in the summary)
        raise ScanError(f"{path}: messages on a channel the summary does not list")
    for topic, _, sid in channels.values():
        if sid not in schemas:
            raise ScanError(f"{path}: channel {topic} has no schema")
        seen[topic] = schemas[sid]
    wanted = {cid: ch[0] for cid, ch in channels.items() if ch[0] in topics}
    out: dict[str, list] = {}
    if not wanted:
        return out, count
    if any(channels[cid][1] != "cdr" for cid in wanted):
        raise ScanError(f"{path}: a wanted channel is not CDR")
    total = sum(n for cid, n in per_channel.items() if cid in wanted)
    found = 0
    for chunk_at, compression, usize, index_at in chunks:
        cids = [cid for cid in index_at if cid in wanted]
        if not cids or chunk_at in skip:
            continue
        chunk = _chunk_records(data, chunk_at, compression, usize, path)
        u8 = np.frombuffer(chunk, dtype=np.uint8)
        for cid in cids:
            off = index_at[cid]
            channel, nbytes = struct.unpack_from("<HI", data, off + 9)
            if channel != cid or nbytes % 16:
                raise ScanError(f"{path}: bad message index at byte {off}")
            pairs = np.frombuffer(data, dtype="<u8", count=nbytes // 8, offset=off + 15).reshape(-1, 2)
            at = pairs[:, 1].astype(np.int64)
            if at.size and (at.min() < 0 or at.max() + _MESSAGE_HEADER > u8.size):
                raise ScanError(f"{path}: message index points outside its chunk")
            length = _strided(u8, "<u8")[at + 1].astype(np.int64)
            chan = _strided(u8, "<u2")[at + 9]
            log_time = _strided(u8, "<u8")[at + 15].astype(np.int64)
            size = length - (_MESSAGE_HEADER - 9)
            if (np.any(u8[at] != _OP_MESSAGE) or np.any(chan != cid) or np.any(size < 0)
                    or np.any(at + 9 + length > u8.size) or np.any(log_time != pairs[:, 0].astype(np.int64))):
                raise ScanError(f"{path}: a message index entry does not match its record")
            found += at.size
            out.setdefault(wanted[cid], []).append((chunk, log_time, at + _MESSAGE_HEADER, size))
    if found != total and not skip:
        raise ScanError(f"{path}: the message indexes list {found} of {total} messages")
    return out, count


def _strided(u8: np.ndarray, dtype: str) -> np.ndarray:
    """``dtype`` values starting at every byte of ``u8`` (element i reads bytes i … i + itemsize − 1)."""
    dt = np.dtype(dtype)
    n = u8.size - dt.itemsize + 1
    return np.ndarray((max(n, 0),), dtype=dt, buffer=u8, offset=0, strides=(1,))


def _chunk_records(data: bytes, off: int, compression: str, size: int, path: Path) -> bytes:
    """The decompressed records of the chunk record at byte ``off``, their CRC checked (a
    damaged chunk is a BagError, never a silent fallback: session_bag.integrity says why)."""
    start, end, _, crc = struct.unpack_from("<QQQI", data, off + 9)
    pos = off + 1 + 8 + 8 + 8 + 8 + 4  # opcode, length, start, end, uncompressed size, crc
    (n,) = struct.unpack_from("<I", data, pos)
    pos += 4 + n
    (n,) = struct.unpack_from("<Q", data, pos)
    try:
        raw = _decompress(compression, data[pos + 8 : pos + 8 + n], size)
    except ScanError:
        raise
    except Exception as exc:
        raise BagError(f"{path}: chunk at byte {off} ({time_range(start, end)}) does not decompress "
                       f"({type(exc).__name__}); expected an intact chunk") from None
    if len(raw) != size:
        raise ScanError(f"{path}: chunk at byte {off} decompresses to {len(raw)} bytes, not {size}")
    if crc and zlib.crc32(raw) != crc:
        raise BagError(f"{path}: chunk at byte {off} ({time_range(start, end)}) fails its CRC; "
                       "expected an intact chunk")
    return raw


def scan(files: Sequence[Path], topics: Iterable[str], skip: dict[Path, set[int]] | None = None) -> Scan:
    """The messages of ``topics`` in the MCAP ``files`` of one bag (topics without any are left out);
    ``skip``: per file, the byte offsets of chunks to leave out (damaged ones)."""
    want = set(topics)
    parts: dict[str, list] = {}
    seen: dict[str, str] = {}
    count = 0
    for f in files:
        try:
            found, n = _scan_file(Path(f), want, seen, (skip or {}).get(Path(f), set()))
        except (ScanError, BagError):
            raise
        except Exception as exc:  # a record that does not parse: rosbags will say what is wrong
            raise ScanError(f"{f}: {type(exc).__name__}: {exc}") from None
        count += n
        for topic, chunks in found.items():
            parts.setdefault(topic, []).extend(chunks)
    # One buffer of every chunk that holds a wanted topic, each chunk once.
    base: dict[int, int] = {}
    distinct: list[bytes] = []
    total = 0
    for chunks in parts.values():
        for chunk, *_ in chunks:
            if id(chunk) not in base:
                base[id(chunk)] = total
                distinct.append(chunk)
                total += len(chunk)
    buf = np.frombuffer(b"".join(distinct), dtype=np.uint8)
    out: dict[str, Records] = {}
    for topic, chunks in parts.items():
        log_time = np.concatenate([c[1] for c in chunks])
        start = np.concatenate([c[2] + base[id(c[0])] for c in chunks])
        size = np.concatenate([c[3] for c in chunks])
        order = np.argsort(log_time, kind="stable")  # rosbags' order: by log time, then file and chunk order
        out[topic] = Records(topic, buf, log_time[order], start[order], size[order])
    return Scan(out, seen, count)
