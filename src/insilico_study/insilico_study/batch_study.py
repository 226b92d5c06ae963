"""Studies whose workers run batches of subjects, recorded as stride records (``--record strides``).

The subjects of a study are split into batches (``--batch-size``, by default the subjects to run
shared evenly over the workers, at most what a worker's memory holds and :data:`MAX_BATCH`); a
batch holds subjects of one study only (one learner, configuration and protocol; each subject its
own seeds), and each batch is one task of the engine (local processes or Dask workers alike,
insilico_study.engine), which runs it in a :class:`~insilico_study.batch_loop.BatchClosedLoop`
with a :class:`~insilico_study.stride_record.StrideRecorder`. pi2aan-study, pi2aan-compare,
pi2aan-reproduce and pi2aan-sweep all go through :func:`run_batches` (several studies at once for
a sweep, so the workers stay busy across its points).

Per subject a task leaves ``<out>/strides/<subject>.npz`` and then its result file
``<out>/subjects/<subject>.json`` (each written aside and renamed into place, so a subject is
complete or absent; the result checks the record's SHA-256, insilico_study.subject_result), and
``--resume`` keeps the complete subjects and batches only the missing ones. The analysis of a
record is the analysis of the bag the subject would have written (session_analysis.stride_record),
made from the record as written, as a resumed study makes it; summary.json and timing.json are
the study's own (finish_study). A failing batch names its subjects and makes the study incomplete,
as a failing subject does. Not here: bags from batches (``--record full`` runs the per-subject loop).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .batch_loop import BatchClosedLoop
from .closed_loop import ClosedLoopConfig, node_overrides, subject_seed
from .engine import Engine
from .progress import StudyProgress
from .stride_record import StrideRecorder
from .study import StudyIncomplete, StudyRun, SubjectJob, job_config
from .subject_bag import PROGRESS_EVERY_S
from .subject_result import record_path, result_path, strides_record

__all__ = ["BatchJob", "run_batch", "run_batches", "run_study_strides", "MAX_BATCH", "SUBJECT_BYTES",
           "batch_size_for", "record_path", "job_configs", "subject_config"]

#: subjects per batch at most: most of the speed-up is reached well below it (bench/bench_batch.py)
MAX_BATCH = 250
#: what a subject of a batch holds at most (bench/bench_batch.py: about 1.5 MiB), and the share of
#: a worker's memory that its batch may take
SUBJECT_BYTES = 2 * 1024 * 1024
MEMORY_SHARE = 0.5


@dataclass(frozen=True)
class BatchJob:
    """Subjects of one study run together (same learner, profile, configuration; their own seeds)."""

    jobs: tuple[SubjectJob, ...]


def subject_config(base: ClosedLoopConfig, population_seed: int, subject_index: int,
                   learner_seed: int) -> ClosedLoopConfig:
    """``base`` for subject ``subject_index`` of the population of ``population_seed``, with the
    learner's seed ``learner_seed``: what load_closed_loop_config gives for that subject with the
    same files and overrides (the only values it takes from the subject), without reading the files
    again (a few YAML files per subject were most of a large batch's set-up)."""
    sim = base.sim.replace(subject_index=subject_index, population_seed=population_seed)
    return dataclasses.replace(base, sim=sim, learner=base.learner.replace(seed=learner_seed))


def job_configs(jobs: Sequence[SubjectJob]) -> list[ClosedLoopConfig]:
    """job_config of each job; the parameter files are read once for the jobs that differ only in
    the subject and the seed (a batch's), the others' configurations derived by subject_config."""
    read: dict[str, ClosedLoopConfig] = {}
    out = []
    for job in jobs:
        key = json.dumps([job.config_dir, job.profile, job.learner, job.overrides], sort_keys=True, default=str)
        base = read.get(key)
        if base is None or "seed" in node_overrides(job.overrides).get("pi2aan_learner", {}):
            cfg = job_config(job)  # the first of its kind (or a learner seed the overrides set: as read)
            read.setdefault(key, cfg)
        else:
            cfg = subject_config(base, job.seed, job.subject_index, job.seed + job.subject_index)
        out.append(cfg)
    return out


def run_batch(batch: BatchJob, report: Callable[[float], None] | None = None) -> dict[str, dict[str, Any]]:
    """The task: the batch through the protocol, each subject's stride record and result written,
    each subject's stats as record_subject returns them (the result analysed from the record)."""
    jobs = batch.jobs
    loop = BatchClosedLoop(job_configs(jobs), [subject_seed(j.seed, j.subject_index) for j in jobs])
    rec = StrideRecorder(loop)
    n = len(jobs)
    n_T, tau_T, g2_T = np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros(n)
    next_report = [PROGRESS_EVERY_S]

    def on_sample(k, t, s, ps, cmd, bout) -> None:
        nonlocal n_T, tau_T, g2_T
        rec.on_sample(k, t, s, ps, cmd, bout)
        if bout is not None and bout.assist:
            n_T += 1
            tau_T += np.abs(cmd.tau_nm)
            g2_T += cmd.g * cmd.g
        if report is not None and t >= next_report[0]:
            next_report[0] += PROGRESS_EVERY_S
            report(t)

    loop.on_sample = on_sample
    t0 = time.perf_counter()
    loop.run()
    t_run = time.perf_counter()
    sim_s = loop.samples / loop.rate
    names = [Path("strides") / f"{j.name}.npz" for j in jobs]
    out: dict[str, dict[str, Any]] = {}
    for j, (job, record) in enumerate(zip(jobs, rec.records(names))):
        m = max(int(n_T[j]), 1)
        stats = {"run_wall_s": (t_run - t0) / n, "analysis_wall_s": 0.0, "bag": str(names[j]),
                 "subject": job.subject_index, "sim_seconds": sim_s,
                 "mean_abs_tau_T_nm": float(tau_T[j]) / m, "mean_g2_T": float(g2_T[j]) / m}
        out[job.name] = write_record(job, record, stats)
    if report is not None:
        report(sim_s)
    return out


def write_record(job: SubjectJob, record: Any, stats: dict[str, Any]) -> dict[str, Any]:
    """The subject's stride record, then its result file, each written aside and renamed into place
    (a subject is complete, both there, or absent). The result is analysed from the record as
    written, as ``--resume`` analyses it: the same bits either way. Returns the stats with it."""
    from session_analysis.stride_record import StrideRecord, analyse_record

    final, res = record_path(job), result_path(job)
    tag = f"{os.getpid()}-{os.urandom(4).hex()}"
    final.parent.mkdir(parents=True, exist_ok=True)
    os.replace(record.save(final.with_name(f".{job.name}.partial-{tag}.npz")), final)
    t0 = time.perf_counter()
    result = dataclasses.replace(analyse_record(StrideRecord.load(final)), path=Path(stats["bag"]))
    stats = {**stats, "analysis_wall_s": time.perf_counter() - t0}
    res.parent.mkdir(parents=True, exist_ok=True)
    part = res.with_name(f".{res.name}.partial-{tag}")
    part.write_text(strides_record(job, stats, final))
    os.replace(part, res)
    return {"result": result, **stats}


def batch_size_for(subjects: int, workers: int, size: int | None = None,
                   memory_bytes: float | None = None) -> int:
    """The batch size: ``size`` if given, else the subjects shared evenly over the workers, at most
    MAX_BATCH and what MEMORY_SHARE of a worker's memory (``memory_bytes``, if known) holds."""
    if size is not None:
        if size < 1:
            raise ValueError(f"--batch-size must be >= 1, not {size}")
        return size
    cap = MAX_BATCH
    if memory_bytes:
        cap = max(1, min(cap, int(memory_bytes * MEMORY_SHARE // SUBJECT_BYTES)))
    return max(1, min(cap, math.ceil(subjects / max(workers, 1))))


def make_batches(studies: list[StudyRun], b: int) -> dict[str, tuple[StudyRun, BatchJob]]:
    """Each study's subjects to run, in batches of at most ``b`` (never across studies), by task key."""
    batches = {}
    for i, st in enumerate(studies):
        todo = st.todo
        for k in range(0, len(todo), b):
            key = f"batch_{k // b:04d}" if len(studies) == 1 else f"{i}/batch_{k // b:04d}"
            batches[key] = (st, BatchJob(tuple(todo[k:k + b])))
    return batches


def run_batches(engine: Engine, studies: StudyRun | list[StudyRun], size: int | None = None,
                progress: bool = True) -> float:
    """Run the studies' missing subjects as batches on the engine; fills each ``st.stats``; returns
    the wall seconds. Raises StudyIncomplete naming the subjects of every failed batch."""
    studies = [studies] if isinstance(studies, StudyRun) else list(studies)
    n_todo = sum(len(st.todo) for st in studies)
    b = batch_size_for(n_todo, engine.workers, size, getattr(engine, "memory_per_worker", None))
    batches = make_batches(studies, b)
    total = sum(len(st.jobs) for st in studies)
    bar = StudyProgress(total, max((st.plan_s for st in studies), default=1.0), enabled=progress,
                        done=total - n_todo)

    def on_progress(key: str, sim_s: float) -> None:
        for j in batches[key][1].jobs:
            bar.report(f"{key}/{j.name}", sim_s)

    failures: dict[str, str] = {}
    t0 = time.perf_counter()
    try:
        for outcome in engine.run(run_batch, [(k, bj) for k, (_, bj) in batches.items()], on_progress):
            st, members = batches[outcome.key][0], batches[outcome.key][1].jobs
            names = [j.name if len(studies) == 1 else f"{st.out.name}/{j.name}" for j in members]
            if outcome.ok:
                st.stats.update(outcome.result)
            else:
                failures.update(dict.fromkeys(names, outcome.error or "failed"))
                print(f"pi2aan-study: {outcome.key} ({', '.join(names)}) failed: "
                      f"{(outcome.error or '').strip()}", file=sys.stderr, flush=True)
            for j in members:
                bar.finished(f"{outcome.key}/{j.name}", outcome.ok)
    finally:
        bar.close()
    for st in studies:
        for stale in (st.out / "strides").glob(".subject_*.partial-*"):
            stale.unlink(missing_ok=True)  # left by a worker that died; its subjects ran elsewhere
    if failures:
        raise StudyIncomplete(failures, studies[0].out if len(studies) == 1 else studies[0].out.parent)
    return time.perf_counter() - t0


def run_study_strides(learner: str, subjects: int, seed: int, out: str | Path, profile: str = "short",
                      config_dir: str | Path | None = None, overrides: dict[str, dict] | None = None,
                      engine: Engine | None = None, batch_size: int | None = None, figures: bool = True,
                      progress: bool = True, resume: bool = False) -> dict[str, Any]:
    """run_study with ``--record strides``: the subjects in batches, kept as stride records."""
    from .study import ROOT_CONFIG, run_study

    return run_study(learner, subjects, seed, out, profile, config_dir=config_dir or ROOT_CONFIG,
                     overrides=overrides, figures=figures, progress=progress, engine=engine, resume=resume,
                     record="strides", batch_size=batch_size)
