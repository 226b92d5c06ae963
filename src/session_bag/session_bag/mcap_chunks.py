"""mcap's Writer with its open chunk in reach: where session_bag touches mcap's internals, the only place.

:class:`session_bag.writer.BagWriter` closes a chunk after ``chunk_seconds`` of data (mcap only
closes one at ``chunk_size`` bytes) and writes the study's 100 Hz joint states as numpy blocks of
records (``write_block``: one Python call per block, not per message). Both need what mcap 1.6's
``Writer`` keeps private — the open chunk's builder, the statistics, "close the chunk if it is
full" — and mcap has no public API for them. :class:`ChunkWriter` names each of them once, here;
tests/session_bag/test_bag.py checks that they exist and mean what this module assumes, so an
mcap release that changes them fails there, by name, instead of writing a wrong file
(constraints.txt pins mcap 1.6.0).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from mcap.records import MessageIndex
from mcap.writer import Writer

__all__ = ["ChunkWriter", "BlockIndex"]


class ChunkWriter(Writer):
    """An mcap ``Writer`` that shows its open chunk and statistics and appends record blocks."""

    @property
    def open_chunk(self) -> Any:
        """The chunk being built (``mcap._chunk_builder.ChunkBuilder``): num_messages, count
        (bytes so far), message_start_time, message_indices, record_writer."""
        return self._Writer__chunk_builder

    @property
    def chunk_count(self) -> int:
        """Chunks written to the stream so far (mcap's statistics)."""
        return self._Writer__statistics.chunk_count

    def append_records(self, cid: int, part: np.ndarray) -> None:
        """Append pre-built message records (a numpy record array with fields ``log``, stamps in
        order) of channel ``cid`` to the open chunk and its message index, with the bookkeeping of
        ``Writer.add_message`` (statistics, chunk times, index entries); then close the chunk if it
        is full, as add_message does."""
        stats = self._Writer__statistics
        builder = self.open_chunk
        lo, hi = int(part["log"][0]), int(part["log"][-1])
        m = part.shape[0]
        stats.message_start_time = lo if stats.message_count == 0 else min(lo, stats.message_start_time)
        stats.message_end_time = max(hi, stats.message_end_time)
        stats.channel_message_counts[cid] += m
        stats.message_count += m
        builder.message_start_time = lo if builder.num_messages == 0 else min(builder.message_start_time, lo)
        builder.message_end_time = max(builder.message_end_time, hi)
        index = builder.message_indices.get(cid)
        if not isinstance(index, BlockIndex):  # none yet, or mcap's own (single writes came first)
            index = builder.message_indices[cid] = BlockIndex(cid, index.records if index is not None else [])
        offsets = builder.count + np.arange(m, dtype=np.uint64) * np.uint64(part.dtype.itemsize)
        index.blocks.append(np.column_stack([part["log"], offsets]).astype("<u8"))
        builder.num_messages += m
        builder.record_writer.write(part.tobytes())
        self._Writer__maybe_finalize_chunk()


class BlockIndex(MessageIndex):
    """A chunk's message index for one channel whose entries come mostly in numpy blocks.

    mcap's MessageIndex writes its (log time, offset) entries with two Python calls each; this one
    writes the blocks' entries as one array, merged with any single writes' entries by offset."""

    def __init__(self, channel_id: int, records: list) -> None:
        super().__init__(channel_id=channel_id, records=records)
        self.blocks: list = []

    def write(self, stream: Any) -> None:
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
