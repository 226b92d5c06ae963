"""A study whose workers run batches of subjects, recorded as stride records (``--record strides``).

The subjects of a study are split into batches (``--batch-size``, by default the subjects shared
evenly over the workers, at most :data:`MAX_BATCH`); each batch is one task of the engine (local
processes or Dask workers alike, insilico_study.engine), which runs it in a
:class:`~insilico_study.batch_loop.BatchClosedLoop` with a
:class:`~insilico_study.stride_record.StrideRecorder` and leaves ``<out>/strides/subject_NN.npz``
per subject (written aside and renamed into place). The analysis of those records is the analysis
of the bags the subjects would have written (session_analysis.stride_record), and summary.json and
timing.json are written by the study's own finish_study. A failing batch names its subjects and
makes the study incomplete, as a failing subject does. Not here: ``--resume`` (refused with
``--record strides``), and bags from batches (``--record full`` runs the per-subject loop).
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
from .closed_loop import ClosedLoopConfig, node_overrides
from .engine import Engine
from .progress import StudyProgress
from .stride_record import StrideRecorder
from .study import StudyIncomplete, StudyRun, SubjectJob, job_config
from .subject_bag import PROGRESS_EVERY_S

__all__ = ["BatchJob", "run_batch", "run_batches", "MAX_BATCH", "batch_size_for", "job_configs", "subject_config"]

#: subjects per batch at most: about 1.5 MiB each (bench/bench_batch.py), and most of the speed-up
MAX_BATCH = 250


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


def record_path(job: SubjectJob) -> Path:
    """``<out>/strides/<subject>.npz``."""
    return Path(job.bag).parent.parent / "strides" / f"{job.name}.npz"


def run_batch(batch: BatchJob, report: Callable[[float], None] | None = None) -> dict[str, dict[str, Any]]:
    """The task: the batch through the protocol, each subject's stride record written, each
    subject's stats as record_subject returns them (the result analysed from the record)."""
    from session_analysis.stride_record import analyse_record

    jobs = batch.jobs
    cfgs = job_configs(jobs)
    loop = BatchClosedLoop(cfgs, [j.seed * 1000 + j.subject_index for j in jobs])
    rec = StrideRecorder(loop)
    n = len(jobs)
    n_T, tau_T, g2_T = np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros(n)
    every = PROGRESS_EVERY_S
    next_report = [every]

    def on_sample(k, t, s, ps, cmd, bout) -> None:
        nonlocal n_T, tau_T, g2_T
        rec.on_sample(k, t, s, ps, cmd, bout)
        if bout is not None and bout.assist:
            n_T += 1
            tau_T += np.abs(cmd.tau_nm)
            g2_T += cmd.g * cmd.g
        if report is not None and t >= next_report[0]:
            next_report[0] += every
            report(t)

    loop.on_sample = on_sample
    t0 = time.perf_counter()
    loop.run()
    t_run = time.perf_counter()
    sim_s = loop.samples / loop.rate
    names = [Path("strides") / f"{j.name}.npz" for j in jobs]
    out: dict[str, dict[str, Any]] = {}
    for j, (job, record) in enumerate(zip(jobs, rec.records(names))):
        final = record_path(job)
        final.parent.mkdir(parents=True, exist_ok=True)
        part = record.save(final.with_name(f".{job.name}.partial-{os.getpid()}"))
        os.replace(part, final)
        result = dataclasses.replace(analyse_record(record), path=names[j])
        m = max(int(n_T[j]), 1)
        out[job.name] = {"result": result, "run_wall_s": (t_run - t0) / n, "analysis_wall_s": 0.0,
                         "bag": str(names[j]), "subject": job.subject_index, "sim_seconds": sim_s,
                         "mean_abs_tau_T_nm": float(tau_T[j]) / m, "mean_g2_T": float(g2_T[j]) / m}
    if report is not None:
        report(sim_s)
    return out


def batch_size_for(subjects: int, workers: int, size: int | None = None) -> int:
    """The batch size: ``size`` if given, else the subjects shared evenly over the workers, at most MAX_BATCH."""
    if size is not None:
        if size < 1:
            raise ValueError(f"--batch-size must be >= 1, not {size}")
        return size
    return max(1, min(MAX_BATCH, math.ceil(subjects / max(workers, 1))))


def run_batches(engine: Engine, st: StudyRun, size: int | None = None, progress: bool = True) -> float:
    """Run the study's subjects as batches on the engine; fills ``st.stats``; returns the wall seconds.
    Raises StudyIncomplete naming the subjects of a failed batch."""
    todo = st.todo
    b = batch_size_for(len(todo), engine.workers, size)
    batches = {f"batch_{i // b:04d}": BatchJob(tuple(todo[i:i + b])) for i in range(0, len(todo), b)}
    bar = StudyProgress(len(st.jobs), st.plan_s, enabled=progress, done=len(st.jobs) - len(todo))

    def on_progress(key: str, sim_s: float) -> None:
        for j in batches[key].jobs:
            bar.report(f"{key}/{j.name}", sim_s)

    failures: dict[str, str] = {}
    t0 = time.perf_counter()
    try:
        for outcome in engine.run(run_batch, list(batches.items()), on_progress):
            members = batches[outcome.key].jobs
            if outcome.ok:
                st.stats.update(outcome.result)
            else:
                for j in members:
                    failures[j.name] = outcome.error or "failed"
                print(f"pi2aan-study: {outcome.key} ({', '.join(j.name for j in members)}) failed: "
                      f"{(outcome.error or '').strip()}", file=sys.stderr, flush=True)
            for j in members:
                bar.finished(f"{outcome.key}/{j.name}", outcome.ok)
    finally:
        bar.close()
    if failures:
        raise StudyIncomplete(failures, st.out)
    return time.perf_counter() - t0


def run_study_strides(learner: str, subjects: int, seed: int, out: str | Path, profile: str = "short",
                      config_dir: str | Path | None = None, overrides: dict[str, dict] | None = None,
                      engine: Engine | None = None, batch_size: int | None = None, figures: bool = True,
                      progress: bool = True) -> dict[str, Any]:
    """run_study with ``--record strides``: the subjects in batches, kept as stride records."""
    from .engine import EngineSpec, make_engine
    from .study import ROOT_CONFIG, finish_study, prepare_study

    st = prepare_study(learner, subjects, seed, out, profile, config_dir or ROOT_CONFIG, overrides)
    ran = [j.name for j in st.todo]
    eng = engine or make_engine(EngineSpec(workers=max(1, min(os.cpu_count() or 1, subjects))))
    try:
        wall = run_batches(eng, st, batch_size, progress)
        return finish_study(st, eng, wall, ran, figures, progress)
    finally:
        if engine is None:
            eng.close()
