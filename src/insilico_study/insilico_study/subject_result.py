"""A study subject's result file: what its task wrote, checked before --resume keeps it.

A task writes ``<out>/subjects/<subject>.json`` after the subject's bag is complete: the run
statistics, the job's fingerprint, each bag file's SHA-256 and a SHA-256 of all that. The analysis
is not stored but made again from the bag these digests check, so a resumed study's summary is
the same bits as an uninterrupted one's. With ``--record strides`` the same file (its own format,
:data:`STRIDES_FORMAT`) checks the subject's stride record ``<out>/strides/<subject>.npz`` instead
(an npz read without pickle, so it cannot run code either), and the analysis is made again from it.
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

__all__ = ["RESULT_FORMAT", "STRIDES_FORMAT", "bag_digests", "digest", "load_done", "load_done_strides",
           "keep_or_clear", "record_path", "result_path", "subject_record", "strides_record"]


def result_path(job: SubjectJob) -> Path:
    """Where the task leaves the subject's result: ``<out>/subjects/<subject>.json``."""
    return Path(job.bag).parent.parent / "subjects" / f"{job.name}.json"


def record_path(job: SubjectJob) -> Path:
    """Where a ``--record strides`` task leaves the subject's stride record: ``<out>/strides/<subject>.npz``."""
    return Path(job.bag).parent.parent / "strides" / f"{job.name}.npz"


#: the subject result's format: JSON (it cannot run code, unlike a pickle), checked on --resume
RESULT_FORMAT = "pi2aan-study-subject/1"
#: the same with ``--record strides``: it checks the stride record, not a bag
STRIDES_FORMAT = "pi2aan-study-subject-strides/1"
#: --record by result format: a result of the other kind is refused, never deleted
RECORD_OF = {RESULT_FORMAT: "full", STRIDES_FORMAT: "strides"}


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


def _peek_other(res: Path, fmt: str) -> None:
    """A result made with the other --record is refused in one line (resuming must not delete it)."""
    try:
        other = RECORD_OF.get(json.loads(res.read_text()).get("format"))
    except (ValueError, UnicodeDecodeError, AttributeError):
        return  # not a result at all: _checked says so
    if other is not None and other != RECORD_OF[fmt]:
        raise ConfigError(f"{res}: made with --record {other}, not --record {RECORD_OF[fmt]}; "
                         "expected the same command (use a new --out)")


def _checked(job: SubjectJob, res: Path, fmt: str) -> dict[str, Any]:
    """The result file's record, its format, checksum and fingerprint checked (ConfigError in one line)."""
    again = f"expected the file {job.name}'s task wrote; delete it to run {job.name} again"
    try:
        record = json.loads(res.read_text())
        ok = isinstance(record, dict) and record.get("format") == fmt
        checksum = record.pop("sha256", None) if ok else None
    except (ValueError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{res}: not a study result (not JSON: {type(exc).__name__}); {again}") from None
    if not ok:
        raise ConfigError(f"{res}: not a study result (format is not {fmt!r}); {again}")
    if checksum != digest(record):
        raise ConfigError(f"{res}: damaged (its SHA-256 does not match its content); {again}")
    if record["fingerprint"] != job.fingerprint():
        raise ConfigError(f"{res}: made with other settings or parameter files than this study's; "
                         "expected the same command and config (use a new --out)")
    return record


def load_done(job: SubjectJob) -> dict[str, Any] | None:
    """A complete subject's stats (bag and result both there, both as written), else None; a
    damaged or foreign result raises ValueError naming it, in one line."""
    from session_analysis.session_data import load_session
    from session_analysis.statistics import analyse_session

    res = result_path(job)
    bag = Path(job.bag)
    if res.is_file():
        _peek_other(res, RESULT_FORMAT)
    if not (res.is_file() and bag.is_dir()):
        return None
    record = _checked(job, res, RESULT_FORMAT)
    if record["bag_files"] != bag_digests(bag):
        raise ConfigError(f"{bag}: its files changed after its result was written; expected the file "
                         f"{job.name}'s task wrote; delete it to run {job.name} again")
    stats = dict(record["stats"])
    stats["result"] = dataclasses.replace(analyse_session(load_session(bag)), path=Path(stats["bag"]))
    return stats


def file_digest(path: Path) -> str:
    """SHA-256 of one file."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def strides_record(job: SubjectJob, stats: dict[str, Any], npz: Path) -> str:
    """The result file of a ``--record strides`` subject: as :func:`subject_record`, with the SHA-256
    of its stride record in place of its bag's files."""
    record = {"format": STRIDES_FORMAT, "fingerprint": job.fingerprint(), "record_sha256": file_digest(npz),
              "stats": {k: v for k, v in stats.items() if k != "result"}}
    return json.dumps({**record, "sha256": digest(record)}, indent=1)


def load_done_strides(job: SubjectJob) -> dict[str, Any] | None:
    """load_done for ``--record strides``: the stats of a subject whose stride record and result are
    both there as written (the analysis made again from the record), else None; a damaged or
    foreign result or record is a ConfigError naming it, in one line."""
    from session_analysis.stride_record import StrideRecord, analyse_record

    res, npz = result_path(job), record_path(job)
    if res.is_file():
        _peek_other(res, STRIDES_FORMAT)
    if not (res.is_file() and npz.is_file()):
        return None
    record = _checked(job, res, STRIDES_FORMAT)
    if record["record_sha256"] != file_digest(npz):
        raise ConfigError(f"{npz}: damaged (its SHA-256 is not the one its result holds); "
                         f"expected the record {job.name}'s task wrote; delete it to run {job.name} again")
    stats = dict(record["stats"])
    stats["result"] = dataclasses.replace(analyse_record(StrideRecord.load(npz)), path=Path(stats["bag"]))
    return stats


def keep_or_clear(job: SubjectJob, resume: bool, record: str = "full") -> dict[str, Any] | None:
    """Before a study runs: a subject's stats if ``resume`` and it is complete (checked), else None,
    what an unfinished run of it left having been removed (a bag or record without its result); an
    existing subject without ``resume`` is a FileExistsError. ``record``: "full" or "strides"."""
    import shutil

    bag, res, npz = Path(job.bag), result_path(job), record_path(job)
    for stale in bag.parent.glob(f".{job.name}.partial-*"):
        shutil.rmtree(stale, ignore_errors=True)  # a task that did not finish: never a result
    for stale in npz.parent.glob(f".{job.name}.partial-*"):
        stale.unlink(missing_ok=True)
    done = (load_done_strides(job) if record == "strides" else load_done(job)) if resume else None
    if done is None and (bag.exists() or res.exists() or npz.exists()):
        if not resume:
            there = bag if record == "full" or bag.exists() else npz if npz.exists() else res
            raise FileExistsError(f"{there} exists: choose an empty --out folder, or --resume")
        shutil.rmtree(bag, ignore_errors=True)  # a bag or record without its analysis: run it again
        res.unlink(missing_ok=True)
        npz.unlink(missing_ok=True)
    return done
