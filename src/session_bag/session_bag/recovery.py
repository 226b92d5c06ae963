"""pi2aan-bag-recover: make a killed recorder's bag whole again."""

from __future__ import annotations

import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:  # numpy is imported where blocks are written
    pass

from .layout import MAGIC, METADATA, BagError, FileInfo, TopicInfo, atomic_write, metadata_text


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
    if size < 2 * len(MAGIC):
        return False
    with open(path, "rb") as fh:
        head = fh.read(len(MAGIC))
        fh.seek(-len(MAGIC), os.SEEK_END)
        tail = fh.read(len(MAGIC))
    if head != MAGIC or tail != MAGIC:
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


def _scan(path: Path) -> tuple[dict[str, dict[str, Any]], FileInfo]:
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
    return topics, FileInfo(path.name, st.message_start_time, st.message_end_time, st.message_count)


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
    topics: dict[str, TopicInfo] = {}
    files: list[FileInfo] = []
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
                topics[topic] = TopicInfo(topic, d["type"], d["msgdef"], d["hash"], d["qos"], d["count"])
            else:
                t.count += d["count"]
    old_custom: dict[str, str] = {}
    try:
        old = yaml.safe_load((path / METADATA).read_text())
        old_custom = old["rosbag2_bagfile_information"].get("custom_data") or {}
    except Exception:
        pass
    atomic_write(path / METADATA, metadata_text(list(topics.values()), files, old_custom), True)
    report.files = [f.path for f in files]
    report.message_count = sum(f.count for f in files)
    if files:
        report.duration_s = (max(f.end_ns for f in files) - min(f.start_ns for f in files)) / 1e9
    return report


def main(argv: list[str] | None = None) -> int:
    """Console script ``pi2aan-bag-recover BAG...``."""
    from gait_common.cli import ArgumentParser, run_main

    ap = ArgumentParser(
        prog="pi2aan-bag-recover",
        description="Make a bag whose recorder was killed whole again: keep the complete chunks of a "
        "truncated MCAP file and rebuild metadata.yaml from the files on disk.",
    )
    ap.add_argument("bags", nargs="+", metavar="BAG", help="bag directory")
    args = ap.parse_args(argv)

    def body() -> int:  # docs/cli.md: 2 for a path that is no directory, 1 when a bag could not be made whole
        from gait_common.config import ConfigError

        for b in args.bags:
            if not Path(b).is_dir():
                raise ConfigError(f"{b}: no such bag directory; expected a rosbag2 bag (metadata.yaml + .mcap)")
        code = 0
        for b in args.bags:
            try:
                print(recover(b).text())
            except BagError as exc:
                print(f"pi2aan-bag-recover: {exc}", file=sys.stderr)
                code = 1
        return code

    return run_main("pi2aan-bag-recover", body)


