"""pi2aan-bag-recover: make a killed recorder's bag, or a bag with damaged chunks, whole again.

It decides what is damaged with the analysis's own check (:func:`session_bag.integrity.check_file`),
so the two agree: a file that check passes is left as it is; any other is rewritten from every
chunk whose CRC and records check (the original is kept next to it as ``<file>.orig``), or, with
nothing intact in it, moved aside as ``<file>.orig``; a rewritten file must then pass the same
check. ``metadata.yaml`` is rebuilt from the files on disk (the old one kept as
``metadata.yaml.orig`` if it changes). A bag with nothing intact in any file is left untouched,
and the command says it cannot repair it (exit 1).
"""

from __future__ import annotations

import os
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .integrity import FileCheck, check_file
from .layout import (
    METADATA,
    ROSBAG2_RECORD,
    YAML_LOADER,
    BagError,
    FileInfo,
    TopicInfo,
    atomic_write,
    being_written,
    metadata_text,
    rosbag2_record,
)
from .reader import UnsupportedStorageError, bag_storage
from .salvage import Salvage, salvage

CHUNK_NS = 1_000_000_000  # chunks of about a second in a rewritten file, as the recorder writes them


@dataclass
class RecoverReport:
    """What :func:`recover` found and did. ``changes`` is every change it made to the bag, one line
    each; they are recorded in metadata.yaml (``custom_data.pi2aan_recovered``) for the analysis."""

    path: Path
    files: list[str] = field(default_factory=list)
    salvaged: dict[str, int] = field(default_factory=dict)  # file -> messages kept of a rewritten file
    dropped: list[str] = field(default_factory=list)  # files with nothing intact (moved aside)
    damaged: list[str] = field(default_factory=list)  # one line per damaged part left out
    backups: list[str] = field(default_factory=list)  # the originals of what was rewritten or moved
    changes: list[str] = field(default_factory=list)
    message_count: int = 0
    duration_s: float = 0.0

    @property
    def intact(self) -> bool:
        return not self.changes

    def text(self) -> str:
        state = "intact, nothing to repair" if self.intact else "repaired"
        lines = [f"{self.path}: {state}: {len(self.files)} file(s), {self.message_count} messages, "
                 f"{self.duration_s:.3f} s"]
        lines += [f"  {line}" for line in self.changes]
        for line in self.damaged:
            lines.append(f"  left out: {line}")
        for name in self.backups:
            lines.append(f"  backup: {name}")
        return "\n".join(lines)


def _file_index(name: str) -> tuple[int, str]:
    m = re.search(r"_(\d+)\.mcap$", name)
    return (int(m.group(1)) if m else 1 << 30, name)


# ---- writing it back --------------------------------------------------------------------------
def _topics_of(s: Salvage, counts: dict[int, int]) -> dict[str, TopicInfo]:
    topics: dict[str, TopicInfo] = {}
    for cid, (topic, _, sid, meta) in s.channels.items():
        if not counts.get(cid):
            continue
        name, _, msgdef = s.schemas.get(sid, ("", "", b""))
        t = topics.get(topic)
        if t is None:
            topics[topic] = TopicInfo(topic, name, msgdef.decode(errors="replace"), meta.get("topic_type_hash", ""),
                                      _qos(meta), counts[cid])
        else:
            t.count += counts[cid]
    return topics


def _qos(meta: dict[str, str]) -> list[dict[str, Any]]:
    try:
        q = yaml.safe_load(meta.get("offered_qos_profiles", "")) or []
    except yaml.YAMLError:
        q = []
    return q if isinstance(q, list) else []


def _rewrite(path: Path, s: Salvage, tmp: Path) -> int:
    """Write the salvaged messages as a complete MCAP file at ``tmp``; return the messages kept."""
    from mcap.writer import CompressionType, Writer

    kept = [m for m in s.messages if m[0] in s.channels]
    counts: dict[int, int] = {}
    for m in kept:
        counts[m[0]] = counts.get(m[0], 0) + 1
    if not kept:
        return 0
    with open(tmp, "wb") as fh:
        w = Writer(fh, chunk_size=4 * 1024 * 1024, compression=CompressionType.ZSTD, enable_data_crcs=True)
        w.start(profile="ros2", library="pi2aan training_session (pi2aan-bag-recover)")
        sid_map: dict[int, int] = {}
        cid_map: dict[int, int] = {}
        for cid in sorted(counts):
            topic, enc, sid, meta = s.channels[cid]
            if sid in s.schemas and sid not in sid_map:
                name, senc, sdata = s.schemas[sid]
                sid_map[sid] = w.register_schema(name, senc, sdata)
            cid_map[cid] = w.register_channel(topic, enc, sid_map.get(sid, 0), meta)
        chunk_start: int | None = None
        for cid, seq, log, pub, payload in kept:
            if chunk_start is not None and log - chunk_start >= CHUNK_NS:
                w.flush()
                chunk_start = None
            chunk_start = log if chunk_start is None else chunk_start
            w.add_message(cid_map[cid], log, payload, pub, seq)
        w.flush()
        info = FileInfo(path.name, min(m[2] for m in kept), max(m[2] for m in kept), len(kept))
        w.add_metadata(ROSBAG2_RECORD, rosbag2_record(metadata_text(list(_topics_of(s, counts).values()), [info], {})))
        w.finish()
        fh.flush()
        os.fsync(fh.fileno())
    return len(kept)


def _backup_name(path: Path) -> Path:
    b = path.with_name(path.name + ".orig")
    k = 1
    while b.exists():
        b = path.with_name(f"{path.name}.orig.{k}")
        k += 1
    return b


def _scan(path: Path) -> tuple[dict[str, dict[str, Any]], FileInfo]:
    """Topics (type, qos, hash, count) and extent of one complete MCAP file."""
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    if summary is None or summary.statistics is None:
        raise BagError(f"{path}: MCAP file has no summary; expected one pi2aan-bag-recover can read")
    topics: dict[str, dict[str, Any]] = {}
    for cid, ch in summary.channels.items():
        sc = summary.schemas.get(ch.schema_id)
        n = summary.statistics.channel_message_counts.get(cid, 0)
        d = topics.setdefault(ch.topic, {"type": sc.name if sc is not None else "",
                                         "msgdef": sc.data.decode(errors="replace") if sc is not None else "",
                                         "qos": _qos(ch.metadata), "hash": ch.metadata.get("topic_type_hash", ""),
                                         "count": 0})
        d["count"] += n
    st = summary.statistics
    return topics, FileInfo(path.name, st.message_start_time, st.message_end_time, st.message_count)


def _listed(text: str | None) -> tuple[list[str] | None, dict[str, str]]:
    """The files and custom data an old metadata.yaml lists (None: it is missing or unreadable)."""
    if text is None:
        return None, {}
    try:
        info = yaml.load(text, Loader=YAML_LOADER)["rosbag2_bagfile_information"]
        files = [str(f) for f in info.get("relative_file_paths") or []]
        custom = {str(k): str(v) for k, v in (info.get("custom_data") or {}).items()}
    except (yaml.YAMLError, KeyError, TypeError, AttributeError):  # not YAML, or not a rosbag2 metadata mapping
        return None, {}
    return files, custom


def _write_metadata(path: Path, report: RecoverReport, topics: dict[str, TopicInfo], files: list[FileInfo],
                    names: list[str]) -> None:
    """metadata.yaml from the files on disk; every change to the bag's list of files is a change of
    the report, and all of them are added to ``custom_data.pi2aan_recovered`` (earlier repairs kept)."""
    meta = path / METADATA
    old_text = meta.read_text(errors="replace") if meta.exists() else None
    listed, custom = _listed(old_text)
    if listed is None:
        report.changes.append(f"{METADATA}: rebuilt from the files on disk (it was "
                              f"{'missing' if old_text is None else 'unreadable'})")
    else:
        for name in listed:
            if name not in names:
                report.changes.append(f"{name}: listed in {METADATA} but not in the bag: dropped from the list; "
                                      "its messages are lost")
        for f in files:
            if f.path not in listed:
                report.changes.append(f"{f.path}: not listed in {METADATA} (the open file of a killed recorder): "
                                      f"added, {f.count} messages")
    if report.changes:
        stamp = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        note = f"{stamp}: " + "; ".join(report.changes + [f"left out: {d}" for d in report.damaged])
        earlier = custom.get("pi2aan_recovered")
        custom["pi2aan_recovered"] = f"{earlier} | {note}" if earlier else note
    text = metadata_text(list(topics.values()), files, custom)
    if text != old_text:
        if old_text is not None:
            backup = _backup_name(meta)
            os.replace(meta, backup)
            report.backups.append(backup.name)
        atomic_write(meta, text, True)


def _repair(fp: Path, chk: FileCheck, s: Salvage, report: RecoverReport) -> None:
    """Rewrite one damaged file from what ``s`` salvaged of it (or move it aside if nothing was),
    the original kept as a backup; the rewritten file must pass the analysis's check."""
    name = fp.name
    why = chk.damages[0].what if chk.damages else "damaged"
    tmp = fp.with_name(fp.name + ".recovering")
    kept = _rewrite(fp, s, tmp)
    report.damaged += [d.text() for d in s.damaged]
    if s.tail_at is not None:
        report.damaged.append(f"{fp}: the incomplete end from byte {s.tail_at} on (an unfinished chunk)")
    backup = _backup_name(fp)
    if kept == 0:
        tmp.unlink(missing_ok=True)
        os.replace(fp, backup)
        report.dropped.append(name)
        report.changes.append(f"{name}: moved aside as {backup.name}: nothing intact in it ({why}); "
                              "its messages are lost")
    else:
        again = check_file(tmp)
        if not again.ok:  # never expected: say so rather than replace a file with a bad one
            tmp.unlink()
            raise BagError(f"{fp}: cannot repair: the rewritten file does not check ({again.damages[0].what})")
        os.replace(fp, backup)
        os.replace(tmp, fp)
        report.salvaged[name] = kept
        report.changes.append(f"{name}: rewritten from its intact chunks, {kept} messages kept ({why}); "
                              f"the original kept as {backup.name}")
    report.backups.append(backup.name)


def _on_disk(path: Path, names: list[str]) -> tuple[dict[str, TopicInfo], list[FileInfo]]:
    """The topics and files of the bag's (complete) MCAP files, in file order."""
    topics: dict[str, TopicInfo] = {}
    files: list[FileInfo] = []
    for name in names:
        ftopics, info = _scan(path / name)
        files.append(info)
        for topic, d in ftopics.items():
            t = topics.get(topic)
            if t is None:
                topics[topic] = TopicInfo(topic, d["type"], d["msgdef"], d["hash"], d["qos"], d["count"])
            else:
                t.count += d["count"]
                t.qos = d["qos"] or t.qos  # the latest file knows the most publishers
    return topics, files


def recover(path: str | Path) -> RecoverReport:
    """Make a bag whole: rewrite damaged or truncated MCAP files from their intact chunks, rebuild
    metadata.yaml from the files on disk. Raises BagError, changing nothing, if it cannot."""
    path = Path(path)
    if not path.is_dir():
        raise BagError(f"{path}: not a bag directory; expected a rosbag2 bag (metadata.yaml + .mcap files)")
    if (path / METADATA).is_file():  # a bag in another storage is not damage: nothing to recover
        bag_storage(path)
    if being_written(path):  # its open file is not a killed recorder's: never rewrite it under the writer
        raise BagError(f"{path}: being recorded (a live writer holds it); expected a bag whose recorder has "
                       "stopped or was killed")
    names = sorted((p.name for p in path.glob("*.mcap")), key=_file_index)
    if not names:
        raise BagError(f"{path}: no .mcap files to recover; expected a rosbag2 bag on MCAP")
    for stale in path.glob("*.recovering"):
        stale.unlink()
    report = RecoverReport(path)
    plan: list[tuple[str, FileCheck, Salvage | None]] = []
    for name in names:
        fp = path / name
        chk = check_file(fp)
        plan.append((name, chk, None if chk.ok else salvage(fp, fp.read_bytes())))
    if all(s is not None and not any(m[0] in s.channels for m in s.messages) for _, _, s in plan):
        lines = "; ".join(d.text() for _, c, _ in plan for d in c.damages[:1])
        raise BagError(f"{path}: cannot repair: no file has an intact chunk ({lines}); expected at least one "
                       "readable chunk")
    for name, chk, s in plan:
        if s is not None:
            _repair(path / name, chk, s, report)
    topics, files = _on_disk(path, [n for n in names if n not in report.dropped])
    _write_metadata(path, report, topics, files, names)
    report.files = [f.path for f in files]
    report.message_count = sum(f.count for f in files)
    if files:
        report.duration_s = (max(f.end_ns for f in files) - min(f.start_ns for f in files)) / 1e9
    return report


def main(argv: list[str] | None = None) -> int:
    """Console script ``pi2aan-bag-recover BAG...``: 0 = every bag whole (intact or repaired),
    1 = a bag it cannot repair, 2 = usage (docs/cli.md)."""
    from gait_common.cli import ArgumentParser, run_main

    ap = ArgumentParser(
        prog="pi2aan-bag-recover",
        description="Make a bag whole again: a file whose recorder was killed or whose chunks are damaged is "
        "rewritten from every intact chunk (the original kept as <file>.orig), with the same check "
        "pi2aan-analyze makes; metadata.yaml is rebuilt from the files on disk. Says so, and changes nothing, "
        "when no file has an intact chunk.",
    )
    ap.add_argument("bags", nargs="+", metavar="BAG", help="rosbag2 bag directory (metadata.yaml + .mcap files)")
    args = ap.parse_args(argv)

    def body() -> int:
        from gait_common.config import ConfigError

        for b in args.bags:  # a path that is no directory: a usage error, before any work
            if not Path(b).is_dir():
                raise ConfigError(f"{b}: no such bag directory; expected a rosbag2 bag (metadata.yaml + .mcap)")
        code = 0
        for b in args.bags:
            try:
                print(recover(b).text())
            except UnsupportedStorageError as exc:
                raise ConfigError(str(exc)) from None
            except BagError as exc:
                print(f"pi2aan-bag-recover: {exc}", file=sys.stderr)
                code = 1
            except OSError as exc:
                print(f"pi2aan-bag-recover: {exc.filename or b}: {exc.strerror or exc}; expected a writable bag",
                      file=sys.stderr)
                code = 1
        return code

    return run_main("pi2aan-bag-recover", body)
