"""A study subject's result file: what its task wrote, checked before --resume keeps it.

A task writes ``<out>/subjects/<subject>.json`` after the subject's bag is complete: the run
statistics, the job's fingerprint, each bag file's SHA-256 and a SHA-256 of all that. The analysis
is not stored but made again from the bag these digests check, so a resumed study's summary is
the same bits as an uninterrupted one's.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gait_common.config import ConfigError

if TYPE_CHECKING:
    from .study import SubjectJob

__all__ = ["RESULT_FORMAT", "bag_digests", "digest", "load_done", "result_path", "subject_record"]


def result_path(job: SubjectJob) -> Path:
    """Where the task leaves the subject's result: ``<out>/subjects/<subject>.json``."""
    return Path(job.bag).parent.parent / "subjects" / f"{job.name}.json"


#: the subject result's format: JSON (it cannot run code, unlike a pickle), checked on --resume
RESULT_FORMAT = "pi2aan-study-subject/1"


def digest(record: dict[str, Any]) -> str:
    """SHA-256 of a record's JSON (keys sorted)."""
    return hashlib.sha256(json.dumps(record, sort_keys=True, allow_nan=True).encode()).hexdigest()


def bag_digests(bag: Path) -> dict[str, str]:
    """SHA-256 of each file of a bag folder, by name."""
    return {f.name: hashlib.sha256(f.read_bytes()).hexdigest() for f in sorted(bag.iterdir()) if f.is_file()}


def subject_record(job: SubjectJob, stats: dict[str, Any], bag: Path) -> str:
    """The subject's result file: its run statistics, the job's fingerprint, the SHA-256 of each
    file of its bag, and a SHA-256 of all that. The analysis itself is not stored: on --resume it
    is made again from the bag these digests check, by the same code, so it is the same bits."""
    record = {"format": RESULT_FORMAT, "fingerprint": job.fingerprint(), "bag_files": bag_digests(bag),
              "stats": {k: v for k, v in stats.items() if k != "result"}}
    return json.dumps({**record, "sha256": digest(record)}, indent=1)  # the stats in their order


def load_done(job: SubjectJob) -> dict[str, Any] | None:
    """A complete subject's stats (bag and result both there, both as written), else None; a
    damaged or foreign result raises ValueError naming it, in one line."""
    from session_analysis.session_data import load_session
    from session_analysis.statistics import analyse_session

    res = result_path(job)
    bag = Path(job.bag)
    if not (res.is_file() and bag.is_dir()):
        return None
    again = f"expected the file {job.name}'s task wrote; delete it to run {job.name} again"
    try:
        record = json.loads(res.read_text())
        ok = isinstance(record, dict) and record.get("format") == RESULT_FORMAT
        checksum = record.pop("sha256", None) if ok else None
    except (ValueError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{res}: not a study result (not JSON: {type(exc).__name__}); {again}") from None
    if not ok:
        raise ConfigError(f"{res}: not a study result (format is not {RESULT_FORMAT!r}); {again}")
    if checksum != digest(record):
        raise ConfigError(f"{res}: damaged (its SHA-256 does not match its content); {again}")
    if record["fingerprint"] != job.fingerprint():
        raise ConfigError(f"{res}: made with other settings or parameter files than this study's; "
                         "expected the same command and config (use a new --out)")
    if record["bag_files"] != bag_digests(bag):
        raise ConfigError(f"{bag}: its files changed after its result was written; {again}")
    stats = dict(record["stats"])
    stats["result"] = dataclasses.replace(analyse_session(load_session(bag)), path=Path(stats["bag"]))
    return stats
