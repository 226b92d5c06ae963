"""What "damaged" means for a bag's MCAP file: one check, shared by the analysis's reader and by
``pi2aan-bag-recover``, so the two can never disagree (a file recover calls whole the analysis
reads, and a file the analysis refuses recover rewrites).

Fast when nothing is wrong: one CRC-32 of the data section against its DataEnd record and one of
the summary against the footer (milliseconds for a session's file). Only when one of them fails,
or a file carries no data CRC (other writers), is every chunk decompressed and its own CRC, size
and records checked, to say which chunks are damaged and which time they held.
"""

from __future__ import annotations

import struct
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from .layout import MAGIC

__all__ = ["ChunkRef", "Damage", "FileCheck", "check_file", "chunk_records", "decompress", "time_range"]

_OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 0x02, 0x03, 0x04, 0x05, 0x06
_OP_MESSAGE_INDEX, _OP_CHUNK_INDEX, _OP_DATA_END = 0x07, 0x08, 0x0F
_FOOTER_LEN = 1 + 8 + 8 + 8 + 4


def time_range(start_ns: int | None, end_ns: int | None) -> str:
    """A chunk's log-time range for people: seconds of bag time, or UTC for wall-clock stamps."""
    if start_ns is None or end_ns is None:
        return "time unknown"
    if start_ns > 10**17:  # nanoseconds since the epoch (a real-time session)
        def utc(ns: int) -> str:
            return time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(ns / 1e9)) + f".{ns % 10**9 // 10**6:03d}"
        return f"log time {utc(start_ns)} to {utc(end_ns)} UTC"
    return f"log time {start_ns / 1e9:.3f} s to {end_ns / 1e9:.3f} s"


@dataclass(frozen=True)
class Damage:
    """One damaged part of a file. ``in_chunk``: only that chunk's messages are affected, so a
    reader may skip it (``--skip-damaged``); otherwise nothing of the file can be trusted as read."""

    file: Path
    what: str
    offset: int
    start_ns: int | None = None
    end_ns: int | None = None
    in_chunk: bool = False

    def text(self) -> str:
        if self.in_chunk:
            return f"{self.file}: chunk at byte {self.offset} ({time_range(self.start_ns, self.end_ns)}): {self.what}"
        return f"{self.file}: {self.what}"


@dataclass(frozen=True)
class ChunkRef:
    """A chunk record: where it is and what its header (or the summary's chunk index) says."""

    offset: int
    end: int  # first byte after the record
    start_ns: int
    end_ns: int
    compression: str
    usize: int
    crc: int
    data_at: int
    data_len: int


@dataclass
class FileCheck:
    path: Path
    damages: list[Damage] = field(default_factory=list)
    truncated: bool = False  # no footer: the writer did not close it (killed)

    @property
    def ok(self) -> bool:
        return not self.damages


def decompress(compression: str, data: bytes, size: int) -> bytes:
    """A chunk's records from its compressed bytes ("", zstd or lz4); ValueError for an unknown
    compression or a missing lz4 package (the scanner uses this too)."""
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        try:
            import lz4.frame
        except ImportError:
            raise ValueError("lz4 chunks need the lz4 package") from None
        return lz4.frame.decompress(data)
    raise ValueError(f"unknown chunk compression {compression!r}")


def chunk_records(data: bytes, ref: ChunkRef) -> bytes:
    """The decompressed records of a chunk, checked: size, CRC, and every record inside in bounds.
    Raises ValueError saying what is wrong."""
    raw = decompress(ref.compression, data[ref.data_at : ref.data_at + ref.data_len], ref.usize)
    if len(raw) != ref.usize:
        raise ValueError(f"decompresses to {len(raw)} bytes, its header says {ref.usize}")
    if ref.crc and zlib.crc32(raw) != ref.crc:
        raise ValueError("its CRC does not match (the data changed after it was written)")
    pos = 0
    while pos < len(raw):
        if pos + 9 > len(raw):
            raise ValueError(f"a record at byte {pos} of the chunk is cut short")
        op, length = struct.unpack_from("<BQ", raw, pos)
        if op not in (_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE) or pos + 9 + length > len(raw):
            raise ValueError(f"a record at byte {pos} of the chunk is not a valid schema, channel or message")
        pos += 9 + length
    return raw


def chunk_ref_at(data: bytes, pos: int, end: int) -> ChunkRef:
    """Parse the chunk record header at ``pos`` (ValueError if it does not parse within ``end``)."""
    op, length = struct.unpack_from("<BQ", data, pos)
    if op != _OP_CHUNK or pos + 9 + length > end:
        raise ValueError("not a chunk record")
    body = pos + 9
    start, stop, usize, crc = struct.unpack_from("<QQQI", data, body)
    (n,) = struct.unpack_from("<I", data, body + 28)
    compression = data[body + 32 : body + 32 + n].decode()
    (dlen,) = struct.unpack_from("<Q", data, body + 32 + n)
    data_at = body + 32 + n + 8
    if data_at + dlen != pos + 9 + length:
        raise ValueError("its sizes do not add up")
    return ChunkRef(pos, pos + 9 + length, start, stop, compression, usize, crc, data_at, dlen)


def read_footer(data: bytes) -> tuple[int, int, int] | None:
    """(footer position, summary start, summary CRC) of a file that ends in footer + magic."""
    if len(data) < 2 * len(MAGIC) + _FOOTER_LEN or data[-len(MAGIC):] != MAGIC:
        return None
    at = len(data) - len(MAGIC) - _FOOTER_LEN
    op, length, summary_start, _, crc = struct.unpack_from("<BQQQI", data, at)
    if op != _OP_FOOTER or length != _FOOTER_LEN - 9 or summary_start > at:
        return None
    return at, summary_start, crc


def summary_chunks(data: bytes, summary_start: int, footer_at: int) -> list[ChunkRef]:
    """The chunk index records of the summary as ChunkRefs (times from the index)."""
    out: list[ChunkRef] = []
    pos = summary_start
    while pos + 9 <= footer_at:
        op, length = struct.unpack_from("<BQ", data, pos)
        body = pos + 9
        if body + length > footer_at:
            break
        if op == _OP_CHUNK_INDEX:
            start, stop, off, clen = struct.unpack_from("<QQQQ", data, body)
            out.append(ChunkRef(off, off + clen, start, stop, "", 0, 0, 0, 0))
        pos = body + length
    return out


def check_file(path: Path, data: bytes | None = None) -> FileCheck:
    """Check one MCAP file; every problem is a :class:`Damage` naming the file (and the chunk)."""
    path = Path(path)
    if data is None:
        data = path.read_bytes()
    chk = FileCheck(path)
    if data[: len(MAGIC)] != MAGIC:
        what = "empty" if not data else "not an MCAP file (it does not start with the MCAP magic)"
        chk.damages.append(Damage(path, what, 0))
        return chk
    foot = read_footer(data)
    if foot is None:
        chk.truncated = True
        chk.damages.append(Damage(path, "truncated: it has no footer (its writer was killed?)", len(data)))
        return chk
    footer_at, summary_start, summary_crc = foot
    data_end_at = (summary_start or footer_at) - 13
    summary_ok = True
    if summary_start and summary_crc and zlib.crc32(data[summary_start : footer_at + 1 + 8 + 8 + 8]) != summary_crc:
        summary_ok = False
        chk.damages.append(Damage(path, "its summary (indexes, statistics) fails its CRC", summary_start))
    data_crc = 0
    if data_end_at >= len(MAGIC) and data[data_end_at] == _OP_DATA_END:
        (length, data_crc) = struct.unpack_from("<QI", data, data_end_at + 1)
        if length != 4:
            chk.damages.append(Damage(path, "its DataEnd record does not parse", data_end_at))
            return chk
    else:
        chk.damages.append(Damage(path, "its data section has no DataEnd record where the footer says", data_end_at))
        return chk
    if data_crc and zlib.crc32(data[:data_end_at]) == data_crc:
        return chk  # the data section is as written
    # Find out what changed: every chunk (by the summary's index if it checks, else by a walk).
    index = summary_chunks(data, summary_start, footer_at) if summary_start and summary_ok else []
    # message indexes are checked entry by entry only where the data CRC says something changed
    chunk_damage = _check_chunks(path, data, data_end_at, index, chk, indexes=bool(data_crc))
    if data_crc and not chunk_damage:
        chk.damages.append(Damage(path, "its data section fails its CRC outside every chunk (a header, schema, "
                                        "channel, metadata or message index record changed)", len(MAGIC)))
    return chk


def _check_chunks(path: Path, data: bytes, data_end_at: int, index: list[ChunkRef], chk: FileCheck,
                  indexes: bool) -> bool:
    """Check every chunk and each chunk's message indexes; add a Damage per damaged chunk."""
    found = False
    refs: list[tuple[ChunkRef | None, ChunkRef | None]] = []  # (as parsed, as indexed)
    if index:
        for ix in index:
            try:
                refs.append((chunk_ref_at(data, ix.offset, data_end_at), ix))
            except (ValueError, struct.error, UnicodeDecodeError):
                refs.append((None, ix))
    else:
        pos = len(MAGIC)
        while pos + 9 <= data_end_at:
            op, length = struct.unpack_from("<BQ", data, pos)
            if pos + 9 + length > data_end_at or op == 0 or op > 0x0F:
                chk.damages.append(Damage(path, f"the records from byte {pos} on do not parse", pos))
                return True
            if op == _OP_CHUNK:
                try:
                    refs.append((chunk_ref_at(data, pos, data_end_at), None))
                except (ValueError, struct.error, UnicodeDecodeError):
                    refs.append((None, ChunkRef(pos, pos + 9 + length, None, None, "", 0, 0, 0, 0)))  # type: ignore[arg-type]
            pos += 9 + length
    for ref, ix in refs:
        where = ix or ref
        if ref is None:
            chk.damages.append(Damage(path, "its header does not parse", where.offset, where.start_ns, where.end_ns,
                                      True))
            found = True
            continue
        try:
            raw = chunk_records(data, ref)
            if indexes:
                _check_message_indexes(data, ref, raw, data_end_at)
        except (ValueError, struct.error, UnicodeDecodeError, MemoryError) as exc:
            chk.damages.append(Damage(path, str(exc), ref.offset, where.start_ns, where.end_ns, True))
            found = True
        except Exception as exc:  # zstd errors and the like
            chk.damages.append(Damage(path, f"does not decompress ({type(exc).__name__})", ref.offset,
                                      where.start_ns, where.end_ns, True))
            found = True
    return found


def _check_message_indexes(data: bytes, ref: ChunkRef, raw: bytes, end: int) -> None:
    """The message index records after a chunk point at message records of their channel."""
    pos = ref.end
    while pos + 9 <= end:
        op, length = struct.unpack_from("<BQ", data, pos)
        if op != _OP_MESSAGE_INDEX:
            return
        if pos + 9 + length > end:
            raise ValueError("its message index runs past the data section")
        cid, nbytes = struct.unpack_from("<HI", data, pos + 9)
        if nbytes % 16 or 6 + nbytes != length:
            raise ValueError("its message index does not parse")
        for k in range(nbytes // 16):
            log_time, at = struct.unpack_from("<QQ", data, pos + 15 + 16 * k)
            if at + 23 > len(raw) or raw[at] != _OP_MESSAGE:
                raise ValueError("its message index points at no message")
            mcid, _, mlog = struct.unpack_from("<HIQ", raw, at + 9)
            if mcid != cid or mlog != log_time:
                raise ValueError("its message index does not match its messages")
        pos += 9 + length
