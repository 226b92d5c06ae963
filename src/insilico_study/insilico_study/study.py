"""The experiment on a simulated population: the protocol per subject, in process, recorded as bags.

Each subject runs the whole protocol in :class:`insilico_study.closed_loop.ClosedLoop` — the core
objects the nodes use, no ROS — and is written as a session bag of the recorder's layout (the
topics the analysis reads: plan, target, joint states, heel strikes, landscapes, J, modes,
session state). `pi2aan-analyze`'s code then makes the figures and `summary.json` from those bags,
so a simulated study and a recorded one are analysed the same way. Subjects run as independent
tasks (insilico_study.engine): on local processes (one per core by default) or on the workers of a
Dask cluster (``--scheduler`` / ``--cluster``). Each subject is seeded by its job alone, so
``summary.json`` is the same bits whatever ran it; wall times go to ``timing.json``.

Each task writes its subject's bag under ``out/bags`` (a shared filesystem on a cluster: the
workers write, the client reads nothing but the returned analysis) and its analysis to
``out/subjects/<subject>.json``. The bag (one file per walking bout, named after it, as the
recorder writes it) is written in a temporary folder and moved into place when it is complete, and
the result file is written after it, so a subject is either complete (both exist) or absent;
``--resume`` re-runs only the absent ones, after checking the result's checksum and its bag's.
A subject that fails is named with its error, and the study is then incomplete: no summary is
written and the command exits 1. With ``--record strides`` the subjects run in batches and are kept
as stride records instead (insilico_study.batch_study), with the same summary.json, resume and
failure handling.

    pi2aan-study --learner pi2aan --subjects 10 --seed 1 --profile short --out results/study
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from gait_common.cli import ArgumentParser, writable_folder
from gait_common.config import ConfigError, default_config_dir
from pi2aan_controller.registry import LEARNERS

from .closed_loop import ClosedLoop, load_closed_loop_config, subject_seed
from .engine import Engine, EngineSpec, make_engine
from .progress import StudyProgress
from .subject_bag import SubjectBag
from .subject_result import keep_or_clear, result_path, subject_record

__all__ = ["SubjectJob", "StudyIncomplete", "StudyRun", "record_subject", "run_subject", "prepare_study",
           "run_subjects", "run_todo", "finish_study", "run_study", "RECORDS",
           "main", "add_engine_arguments", "check_out", "engine_spec", "run_command"]

#: --record: a bag per subject (the per-subject loop), or stride records from batches
RECORDS = ("full", "strides")

#: the default --config: the checkout's config/, else the installed share/insilico_study/config
ROOT_CONFIG = default_config_dir("insilico_study", __file__)


class StudyIncomplete(RuntimeError):
    """Some subjects failed: the study has no summary (exit 1), the failures are named."""

    def __init__(self, failures: dict[str, str], out: Path) -> None:
        self.failures = failures
        first = {k: v.splitlines()[0] for k, v in failures.items()}
        super().__init__(f"{out}: {len(failures)} subject(s) failed, no summary written: "
                         + "; ".join(f"{k}: {v}" for k, v in sorted(first.items())))


@dataclass(frozen=True)
class SubjectJob:
    bag: str
    config_dir: str
    profile: str
    seed: int
    subject_index: int
    learner: str
    overrides: dict[str, dict] | None = None

    @property
    def name(self) -> str:
        return Path(self.bag).name

    def fingerprint(self) -> str:
        """What makes this subject's result: the job and the parameter files it reads."""
        h = hashlib.sha256(json.dumps({k: v for k, v in asdict(self).items() if k != "bag"}, sort_keys=True,
                                      default=str).encode())
        for f in sorted(Path(self.config_dir).glob("*.yaml")):
            h.update(f.name.encode() + f.read_bytes())
        return h.hexdigest()


def run_subject(job: SubjectJob, report: Callable[[float], None] | None = None) -> dict[str, Any]:
    """The task: record the subject's bag (in a temporary folder, moved into place when complete),
    then write its result next to the other subjects'. Returns what it wrote."""
    final = Path(job.bag)
    tmp_dir = final.with_name(f".{final.name}.partial-{os.getpid()}-{os.urandom(4).hex()}")
    tmp = tmp_dir / final.name  # the bag's files are named after the bag: subject_00_<k>.mcap
    try:
        stats = record_subject(job, report, bag=tmp)
        if not final.exists():  # else a worker that was lost after its rename: the same bits, keep one
            os.replace(tmp, final)
    finally:
        shutil.rmtree(tmp_dir, ignore_errors=True)
    # the bag as the study names it, relative to --out: the summary is the same bits wherever the
    # study ran (another folder, a cluster's shared filesystem)
    stats["bag"] = str(Path("bags") / final.name)
    stats["result"] = dataclasses.replace(stats["result"], path=Path(stats["bag"]))
    res = result_path(job)
    res.parent.mkdir(parents=True, exist_ok=True)
    part = res.with_name(f".{res.name}.partial-{os.getpid()}")
    part.write_text(subject_record(job, stats, final))
    os.replace(part, res)
    return stats


def job_config(job: SubjectJob) -> Any:
    """The subject's closed-loop configuration (ConfigError naming the parameter if it is bad)."""
    over = {k: dict(v) for k, v in (job.overrides or {}).items()}
    over.setdefault("pi2aan_learner", {})["learner"] = job.learner
    over.setdefault("orthosis_sim", {}).update(subject_index=job.subject_index, population_seed=job.seed)
    return load_closed_loop_config(job.config_dir, job.profile, job.seed + job.subject_index, overrides=over)


def record_subject(job: SubjectJob, report: Callable[[float], None] | None = None,
                   bag: str | Path | None = None) -> dict[str, Any]:
    """Run one subject through the protocol and write its session bag (at ``bag``, by default the
    job's); returns the bag's analysis and run statistics."""
    from session_analysis.session_data import load_session
    from session_analysis.statistics import analyse_session
    from session_bag.writer import BagWriter

    cfg = job_config(job)
    bag_path = Path(bag if bag is not None else job.bag)
    t_start = time.perf_counter()
    with BagWriter(bag_path, split_seconds=None, fsync=False) as w:
        loop = ClosedLoop(cfg, seed=subject_seed(job.seed, job.subject_index))
        out = SubjectBag(w, loop, report)
        loop.on_sample = out.on_sample
        loop.run()
        out.flush()
    t_run = time.perf_counter()
    result = analyse_session(load_session(bag_path))  # the bag as written, by pi2aan-analyze's code
    t_end = time.perf_counter()
    sim_s = loop.samples / cfg.sim.sample_rate_hz
    if report is not None:
        report(sim_s)
    n_t = max(out.assist.n, 1)
    return {"result": result, "run_wall_s": t_run - t_start, "analysis_wall_s": t_end - t_run, "bag": str(bag_path),
            "subject": job.subject_index, "sim_seconds": sim_s,
            "mean_abs_tau_T_nm": out.assist.abs_tau_nm / n_t, "mean_g2_T": out.assist.g2 / n_t}


def _subject_task(job: SubjectJob, report: Callable[[float], None]) -> dict[str, Any]:
    return run_subject(job, report)


@dataclass
class StudyRun:
    """One study's subjects: those already complete (``stats``) and those to run (``todo``)."""

    out: Path
    learner: str
    seed: int
    profile: str
    jobs: list[SubjectJob]
    stats: dict[str, dict[str, Any]]
    plan_s: float

    @property
    def todo(self) -> list[SubjectJob]:
        return [j for j in self.jobs if j.name not in self.stats]


def prepare_study(learner: str, subjects: int, seed: int, out: str | Path, profile: str = "short",
                  config_dir: str | Path = ROOT_CONFIG, overrides: dict[str, dict] | None = None,
                  resume: bool = False, record: str = "full") -> StudyRun:
    """The study's jobs, with the complete subjects of an earlier run kept where ``resume``; an
    existing subject without ``resume`` is refused (FileExistsError), as are results made with
    other settings or the other ``record`` (ValueError). The configuration is checked here, before
    any task starts."""
    from training_session.protocol import make_plan

    if record not in RECORDS:
        raise ValueError(f"record {record!r}: expected one of {', '.join(RECORDS)}")
    out = Path(out)
    plan_s = make_plan(load_closed_loop_config(config_dir, profile, overrides=overrides).profile).end
    jobs = [SubjectJob(str(out / "bags" / f"subject_{i:02d}"), str(config_dir), profile, seed, i, learner, overrides)
            for i in range(subjects)]
    for j in jobs[:1] + jobs[-1:]:  # the seeds' range: the first and the last subject
        try:
            job_config(j)
        except ConfigError as exc:
            raise ConfigError(f"--seed {seed}, --subjects {subjects}: {exc}") from None
    writable_folder(out, "--out")
    (out / "bags").mkdir(parents=True, exist_ok=True)
    stats: dict[str, dict[str, Any]] = {}
    for j in jobs:
        done = keep_or_clear(j, resume, record)
        if done is not None:
            stats[j.name] = done
    return StudyRun(out, learner, seed, profile, jobs, stats, plan_s)


def run_subjects(engine: Engine, studies: list[StudyRun], progress: bool = True) -> float:
    """Run every study's missing subjects as one batch of tasks (a sweep keeps every worker busy
    across its points); returns the wall seconds. Raises StudyIncomplete naming the failures."""
    todo = {f"{i}/{j.name}": (st, j) for i, st in enumerate(studies) for j in st.todo}
    total = sum(len(st.jobs) for st in studies)
    plan_s = max((st.plan_s for st in studies), default=1.0)
    bar = StudyProgress(total, plan_s, enabled=progress, done=total - len(todo))
    failures: dict[str, str] = {}
    t0 = time.perf_counter()
    try:
        for outcome in engine.run(_subject_task, [(k, j) for k, (_, j) in todo.items()], bar.report):
            st, job = todo[outcome.key]
            if outcome.ok:
                st.stats[job.name] = outcome.result
            else:
                where = job.name if len(studies) == 1 else f"{st.out.name}/{job.name}"
                failures[where] = outcome.error or "failed"
                print(f"pi2aan-study: {where} failed: {(outcome.error or '').strip()}", file=sys.stderr, flush=True)
            bar.finished(outcome.key, outcome.ok)
    finally:
        bar.close()
    for st in studies:
        for stale in (st.out / "bags").glob(".subject_*.partial-*"):
            shutil.rmtree(stale, ignore_errors=True)  # left by a worker that died; its subject ran elsewhere
    if failures:
        raise StudyIncomplete(failures, studies[0].out if len(studies) == 1 else studies[0].out.parent)
    return time.perf_counter() - t0


def run_todo(engine: Engine, studies: list[StudyRun], progress: bool = True, record: str = "full",
             batch_size: int | None = None) -> float:
    """The studies' missing subjects: one task each (run_subjects), or with ``record`` "strides" in
    batches (insilico_study.batch_study.run_batches); returns the wall seconds."""
    if record == "strides":
        from .batch_study import run_batches

        return run_batches(engine, studies, batch_size, progress)
    return run_subjects(engine, studies, progress)


def finish_study(st: StudyRun, engine: Engine, wall: float, ran: list[str], figures: bool = True,
                 progress: bool = True) -> dict[str, Any]:
    """Group statistics of a complete study: summary.json (results only) and timing.json."""
    from session_analysis.summary import json_safe, write_results

    out, subjects = st.out, len(st.jobs)
    results = [st.stats[j.name] for j in st.jobs]
    summary = write_results([r["result"] for r in results], out, figures=figures)
    per_subject = [{k: v for k, v in r.items() if k not in ("result", "run_wall_s", "analysis_wall_s")}
                   for r in results]
    sim_s = sum(r["sim_seconds"] for r in results)
    summary["study"] = {"learner": st.learner, "subjects": subjects, "seed": st.seed, "profile": st.profile,
                        "simulated_seconds": sim_s, "per_subject": per_subject}
    (out / "summary.json").write_text(json.dumps(json_safe(summary), indent=2))
    done = [st.stats[name] for name in ran]
    sim_ran = sum(r["sim_seconds"] for r in done)
    timing = {"engine": engine.name, "workers": engine.workers, "subjects_run": len(done),
              "subjects_resumed": subjects - len(done), "simulated_seconds_run": sim_ran, "wall_seconds": wall,
              "speed_x_real_time": sim_ran / wall if wall > 0 else float("nan"),
              "per_subject": [{"subject": r["subject"], "run_wall_s": r["run_wall_s"],
                               "analysis_wall_s": r["analysis_wall_s"]} for r in done]}
    (out / "timing.json").write_text(json.dumps(json_safe(timing), indent=2))
    if progress and done:
        run = sum(r["run_wall_s"] for r in done)
        ana = sum(r["analysis_wall_s"] for r in done)
        resumed = f", {subjects - len(done)} resumed" if len(done) < subjects else ""
        print(f"pi2aan-study: {len(done)} subject(s){resumed}, {sim_ran:.0f} simulated s in {wall:.1f} wall s "
              f"= {sim_ran / wall:.0f} x real time on {engine.workers} worker(s) ({engine.name}; per subject: "
              f"protocol and bag {run / len(done):.1f} s, analysis of the bag {ana / len(done):.1f} s); "
              f"results in {out}", file=sys.stderr, flush=True)
    summary["timing"] = timing
    return summary


def run_study(learner: str, subjects: int, seed: int, out: str | Path, profile: str = "short",
              workers: int | None = None, config_dir: str | Path = ROOT_CONFIG,
              overrides: dict[str, dict] | None = None, figures: bool = True, progress: bool = True,
              engine: Engine | None = None, resume: bool = False, record: str = "full",
              batch_size: int | None = None) -> dict[str, Any]:
    """Run ``subjects`` simulated subjects, write their bags under ``out/bags`` and analyse them
    (``record`` "strides": in batches of ``batch_size``, as stride records under ``out/strides``).

    ``engine`` runs the subjects (default: local processes, ``workers`` of them, for this call).
    With ``resume`` the complete subjects of an earlier run into ``out`` are kept, the rest run;
    without it, an existing subject is refused. Returns the summary as written to summary.json,
    plus the wall times of timing.json under ``"timing"``. Raises :class:`StudyIncomplete` when a
    subject failed."""
    st = prepare_study(learner, subjects, seed, out, profile, config_dir, overrides, resume, record)
    ran = [j.name for j in st.todo]
    own = engine is None
    eng = engine or make_engine(EngineSpec(workers=max(1, min(workers or os.cpu_count() or 1, max(len(ran), 1)))))
    try:
        wall = run_todo(eng, [st], progress, record, batch_size)
        return finish_study(st, eng, wall, ran, figures, progress)
    finally:
        if own:
            eng.close()


def add_engine_arguments(ap: argparse.ArgumentParser) -> None:
    """--workers, --scheduler, --cluster, --cluster-config, --resume, --record and --batch-size,
    shared by the study commands."""
    g = ap.add_argument_group("where the subjects run (docs/study.md, 'On a cluster')")
    g.add_argument("--workers", type=int, default=None,
                   help="local worker processes, or the workers of --cluster local (default: one per core)")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on the workers of a running Dask scheduler, e.g. tcp://10.0.0.5:8786")
    g.add_argument("--cluster", default=None, choices=("local", "slurm", "pbs"),
                   help="start a Dask cluster: local processes, or SLURM/PBS jobs through dask-jobqueue")
    g.add_argument("--cluster-config", default=None, metavar="FILE",
                   help="YAML mapping of the cluster's options (SLURMCluster/PBSCluster keywords, plus 'jobs')")
    ap.add_argument("--resume", action="store_true",
                    help="keep the complete subjects of an interrupted run into --out and run the rest")
    ap.add_argument("--record", default="full", choices=RECORDS,
                    help="full: a bag per subject (default); strides: per-stride arrays, subjects run in batches")
    ap.add_argument("--batch-size", type=int, default=None,
                    help="subjects per batch with --record strides (default: shared over the workers, at most 250)")


def check_out(ap: ArgumentParser, out: str, a: argparse.Namespace | None = None) -> None:
    """--out must be a folder that can be written (or made), and a --batch-size >= 1 goes with
    --record strides: else one line and exit 2, before work."""
    if a is not None and a.batch_size is not None and (a.record != "strides" or a.batch_size < 1):
        ap.error(f"--batch-size {a.batch_size}: expected >= 1, with --record strides")
    try:
        writable_folder(out, "--out")
    except ConfigError as exc:
        ap.error(str(exc))


def engine_spec(a: argparse.Namespace) -> EngineSpec:
    return EngineSpec(workers=a.workers, scheduler=a.scheduler, cluster=a.cluster, cluster_config=a.cluster_config)


def run_command(prog: str, body: Callable[[], Any]) -> int:
    """The exit-code convention (docs/cli.md, gait_common.cli): 0 done, 1 incomplete, 2 bad options or
    configuration (a ConfigError, or an --out in the way), 130 Ctrl-C (finish with --resume), 143
    SIGTERM. Any other exception is a bug and keeps its traceback (a ValueError is not an option)."""
    from gait_common.cli import Failed, run_main
    from gait_common.config import ConfigError

    def guarded() -> int | None:
        try:
            body()
        except StudyIncomplete as exc:
            raise Failed(f"incomplete: {exc}") from None
        except FileExistsError as exc:  # an --out in the way; ConfigError goes to run_main as it is
            raise ConfigError(str(exc)) from None
        except KeyboardInterrupt:
            print(f"{prog}: interrupted (SIGINT); run the same command with --resume to finish", file=sys.stderr)
            return 130
        return 0

    return run_main(prog, guarded)


def main(argv: list[str] | None = None) -> int:
    ap = ArgumentParser(prog="pi2aan-study", description=__doc__.split("\n")[0])
    ap.add_argument("--learner", default="pi2aan", choices=LEARNERS,
                    help="learner driving the landscape (default: pi2aan; docs/study.md)")
    ap.add_argument("--subjects", type=int, default=10, help="number of simulated subjects (default: 10)")
    ap.add_argument("--seed", type=int, default=1, help="population seed (default: 1)")
    ap.add_argument("--profile", default="short", choices=("short", "paper"),
                    help="protocol durations: 'short' or the paper's Sec. III-C (default: short)")
    ap.add_argument("--config", default=str(ROOT_CONFIG), help="folder of the ROS 2 parameter files")
    ap.add_argument("--population", default="default", choices=("default", "non-learner"),
                    help="the drawn subjects, or the same subjects with every learning rate zero (a control)")
    ap.add_argument("--out", required=True, metavar="DIR", help="output folder (bags/, summary.json, report.md)")
    add_engine_arguments(ap)
    a = ap.parse_args(argv)
    if a.subjects < 1:
        ap.error(f"--subjects must be >= 1, not {a.subjects}")
    check_out(ap, a.out, a)
    over = {"orthosis_sim": {"population_kind": a.population}}

    def body() -> None:
        with make_engine(engine_spec(a)) as eng:
            run_study(a.learner, a.subjects, a.seed, a.out, a.profile, a.workers, a.config, over, engine=eng,
                      resume=a.resume, record=a.record, batch_size=a.batch_size)

    return run_command("pi2aan-study", body)


if __name__ == "__main__":
    sys.exit(main())
