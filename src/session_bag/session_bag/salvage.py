"""What is left in a damaged MCAP file: the records of its intact chunks (for pi2aan-bag-recover).

A killed recorder leaves a file that ends in an unfinished chunk and has no summary; a damaged disk
block breaks a chunk's CRC or its records. :func:`salvage` reads the file record by record,
resynchronising at the next chunk the summary knows after an unreadable stretch, and keeps every
schema, channel and message of each chunk that reads whole; what it left out is listed as
:class:`session_bag.integrity.Damage`, so that :mod:`session_bag.recovery` can say so.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

from .integrity import ChunkRef, Damage, chunk_records, chunk_ref_at, read_footer, summary_chunks
from .layout import MAGIC

__all__ = ["OP_CHANNEL", "OP_CHUNK", "OP_DATA_END", "OP_MESSAGE", "OP_SCHEMA", "Salvage", "parse_record", "salvage"]

OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_DATA_END = 0x03, 0x04, 0x05, 0x06, 0x0F


@dataclass
class Salvage:
    """What a damaged file still holds: schemas, channels and messages of its intact chunks."""

    schemas: dict[int, tuple[str, str, bytes]] = field(default_factory=dict)  # id -> name, encoding, data
    channels: dict[int, tuple[str, str, int, dict[str, str]]] = field(default_factory=dict)
    messages: list[tuple[int, int, int, int, bytes]] = field(default_factory=list)  # cid, seq, log, pub, data
    damaged: list[Damage] = field(default_factory=list)
    tail_at: int | None = None  # where a truncated file's unreadable tail starts


def _string(data: bytes, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", data, pos)
    return data[pos + 4 : pos + 4 + n].decode(), pos + 4 + n


def parse_record(out: Salvage, op: int, data: bytes, body: int, end: int) -> None:
    """Parse one schema, channel or message record body (ValueError/struct.error if it does not)."""
    if op == OP_SCHEMA:
        (sid,) = struct.unpack_from("<H", data, body)
        name, q = _string(data, body + 2)
        enc, q = _string(data, q)
        (n,) = struct.unpack_from("<I", data, q)
        if q + 4 + n > end:
            raise ValueError("schema runs past its record")
        out.schemas.setdefault(sid, (name, enc, bytes(data[q + 4 : q + 4 + n])))
    elif op == OP_CHANNEL:
        cid, sid = struct.unpack_from("<HH", data, body)
        topic, q = _string(data, body + 4)
        enc, q = _string(data, q)
        (n,) = struct.unpack_from("<I", data, q)
        meta: dict[str, str] = {}
        q += 4
        stop = q + n
        while q < stop:
            k, q = _string(data, q)
            v, q = _string(data, q)
            meta[k] = v
        if q != stop or stop > end:
            raise ValueError("channel metadata does not parse")
        out.channels.setdefault(cid, (topic, enc, sid, meta))
    elif op == OP_MESSAGE:
        cid, seq, log, pub = struct.unpack_from("<HIQQ", data, body)
        out.messages.append((cid, seq, log, pub, bytes(data[body + 22 : end])))


def salvage(path: Path, data: bytes) -> Salvage:
    """Every schema, channel and message of the file's intact chunks (and top-level records)."""
    out = Salvage()
    foot = read_footer(data)
    index: list[ChunkRef] = []
    if foot is not None and foot[1]:
        index = summary_chunks(data, foot[1], foot[0])
        _summary_records(out, data, foot[1], foot[0])
    end = len(data)
    pos = len(MAGIC) if data[: len(MAGIC)] == MAGIC else len(data)
    while pos + 9 <= end:
        op, length = struct.unpack_from("<BQ", data, pos)
        if pos + 9 + length > end or op == 0 or op > 0x0F:
            later = [c.offset for c in index if c.offset > pos]
            if not later:
                out.tail_at = pos
                break
            for c in index:  # the chunks the unreadable stretch held
                if c.end > pos and c.offset < min(later):
                    out.damaged.append(Damage(path, "its record does not parse", c.offset, c.start_ns, c.end_ns, True))
            pos = min(later)  # resynchronise at the next chunk the summary knows
            continue
        body, stop = pos + 9, pos + 9 + length
        if op == OP_CHUNK:
            _chunk_into(out, path, data, pos, next((c for c in index if c.offset == pos), None))
        elif op in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE):
            try:
                parse_record(out, op, data, body, stop)
            except (ValueError, struct.error, UnicodeDecodeError):
                out.damaged.append(Damage(path, f"a record at byte {pos} does not parse", pos))
        elif op == OP_DATA_END:
            break
        pos = stop
    return out


def _summary_records(out: Salvage, data: bytes, start: int, end: int) -> None:
    """The summary's schemas and channels first: copies that do not depend on any chunk."""
    pos = start
    while pos + 9 <= end:
        op, length = struct.unpack_from("<BQ", data, pos)
        if pos + 9 + length > end:
            break
        if op in (OP_SCHEMA, OP_CHANNEL):
            try:
                parse_record(out, op, data, pos + 9, pos + 9 + length)
            except (ValueError, struct.error, UnicodeDecodeError):
                pass  # its copy in a chunk may still read
        pos += 9 + length


def _chunk_into(out: Salvage, path: Path, data: bytes, pos: int, ix: ChunkRef | None) -> None:
    """The records of the chunk at ``pos``, or the whole chunk listed as damaged."""
    try:
        raw = chunk_records(data, chunk_ref_at(data, pos, len(data)))
        q = 0
        while q < len(raw):
            rop, rlen = struct.unpack_from("<BQ", raw, q)
            parse_record(out, rop, raw, q + 9, q + 9 + rlen)
            q += 9 + rlen
    # anything wrong with it (a CRC, zstd, a record that does not parse): the whole chunk is left out
    except Exception as exc:
        start = ix.start_ns if ix else None
        stop_ns = ix.end_ns if ix else None
        if ix is None:
            try:
                start, stop_ns = struct.unpack_from("<QQ", data, pos + 9)
            except struct.error:
                pass  # no time range to name
        what = str(exc) if isinstance(exc, ValueError) else f"does not read ({type(exc).__name__})"
        out.damaged.append(Damage(path, what, pos, start, stop_ns, True))
