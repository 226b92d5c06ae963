"""The experiment on a simulated population: the protocol per subject, in process, recorded as bags.

Each subject runs the whole protocol in :class:`insilico_study.closed_loop.ClosedLoop` — the core
objects the nodes use, no ROS — and is written as a session bag of the recorder's layout (the
topics the analysis reads: plan, target, joint states, heel strikes, landscapes, J, modes,
session state). `pi2aan-analyze`'s code then makes the figures and `summary.json` from those bags,
so a simulated study and a recorded one are analysed the same way. Subjects run in parallel
processes (one per core by default); each subject is independent and seeded, so the result does
not depend on the number of workers.

    pi2aan-study --learner pi2aan --subjects 10 --seed 1 --profile short --out results/study
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from multiprocessing import TimeoutError as MpTimeout
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from gait_common.cli import ArgumentParser, Failed, run_main

from .closed_loop import ClosedLoop, load_closed_loop_config

__all__ = ["SubjectJob", "record_subject", "run_study", "compare_learners", "LEARNERS", "main", "compare_main"]

#: the learners compared on the same subjects and seeds: (name, learner, learner parameter changes).
#: The fixed landscapes' g are this project's choices: 0.2 /deg is the stiffest field that keeps the
#: phase estimate about as sound as walking unassisted (docs/study.md, "The comparison": at 0.3 and
#: 0.4 /deg twice as many samples are off by more than 5 % of the cycle), 0.1 /deg a soft one.
LEARNERS: tuple[tuple[str, str, dict], ...] = (
    ("none", "none", {}),
    ("fixed-stiff", "fixed", {"fixed_g": 0.2}),
    ("fixed-soft", "fixed", {"fixed_g": 0.1}),
    ("ilc", "ilc", {}),
    ("stride-level", "stride_level", {}),
    ("pi2aan", "pi2aan", {}),
)

ROOT_CONFIG = Path(__file__).resolve().parents[3] / "config"
JS_BLOCK = 2000  # joint states per block write: 20 s at 100 Hz


@dataclass(frozen=True)
class SubjectJob:
    bag: str
    config_dir: str
    profile: str
    seed: int
    subject_index: int
    learner: str
    overrides: dict[str, dict] | None = None


#: (simulated seconds done, seconds planned) per subject, shared with the parent for its progress
#: (a multiprocessing array in a worker, a list in process; None: no one is watching)
_PROGRESS: Any = None
PROGRESS_EVERY = 500  # samples (5 simulated s at 100 Hz) between two reports of a subject


def _init_worker(progress: Any) -> None:
    """A worker: Ctrl-C is the parent's to handle (it stops the pool); report progress into ``progress``."""
    import signal

    global _PROGRESS
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _PROGRESS = progress


def _report(subject: int, done_s: float, total_s: float) -> None:
    if _PROGRESS is not None:
        _PROGRESS[2 * subject] = done_s
        _PROGRESS[2 * subject + 1] = total_s


def record_subject(job: SubjectJob) -> dict[str, Any]:
    """Run one subject through the protocol and write its session bag; returns run statistics."""
    from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Float64 as Float64
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Header as Header
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__String as String

    from gait_common.topic_layouts import LANDSCAPE_TOPIC, TARGET_TOPIC, encode_landscape, encode_target
    from orthosis_sim.stepper import event_stamp_ns, sample_stamp_ns
    from session_bag.cdr import joint_state_payloads
    from session_bag.layout import multiarray_record
    from session_bag.writer import BagWriter

    over = {k: dict(v) for k, v in (job.overrides or {}).items()}
    over.setdefault("learner", {})["learner"] = job.learner
    over.setdefault("sim", {}).update(subject_index=job.subject_index, population_seed=job.seed)
    cfg = load_closed_loop_config(job.config_dir, job.profile, job.seed + job.subject_index, overrides=over)
    seed = job.seed * 1000 + job.subject_index

    def stamp(ns: int) -> Any:
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    t_start = time.perf_counter()
    with BagWriter(Path(job.bag), split_seconds=60.0, fsync=False) as w:
        w.add_topic("/session/plan", "std_msgs/msg/String", latched=True)
        w.add_topic("/session/state", "std_msgs/msg/String", latched=True)
        w.add_topic(TARGET_TOPIC, "std_msgs/msg/Float64MultiArray", latched=True)
        w.add_topic("/pi2aan/mode", "std_msgs/msg/String", latched=True)
        loop = ClosedLoop(cfg, seed=seed)
        w.write_msg("/session/plan", String(data=loop.plan.to_json()), 0)
        # The 100 Hz joint states are most of the bag: they are buffered and written as blocks of
        # up to JS_BLOCK samples (cdr.joint_state_payloads + BagWriter.write_block). The other
        # messages are written as they happen, so within an MCAP file the topics interleave out of
        # stamp order; readers order by log time (rosbags sorts each chunk and merges the chunks).
        # Before a message that opens the next file the buffer is written, so that every file
        # holds exactly the messages of its time range, as with one write per sample.
        js: tuple[list[int], list[float], list[float], list[float]] = ([], [], [], [])
        ns_, pos_, vel_, eff_ = (x.append for x in js)

        def flush() -> None:
            if js[0]:
                stamps = np.array(js[0], dtype=np.int64)
                w.write_block("/orthosis/joint_states", "sensor_msgs/msg/JointState", stamps,
                              joint_state_payloads(stamps, np.array(js[1]), np.array(js[2]), np.array(js[3])))
                for x in js:
                    x.clear()

        def write(topic: str, msg: Any, ns: int) -> None:
            first = w.open_file_first_ns
            if first is not None and ns - first >= w.split_ns:
                flush()  # this message opens the next file: the buffered samples belong to this one
            w.write_msg(topic, msg, ns)

        written_events = 0
        last_bout: Any = False  # no bout seen yet (None is the rest)
        target_written = False
        rate = cfg.sim.sample_rate_hz
        plan_s = loop.plan.end
        events = loop.events
        n_T, tau_T, g2_T = 0, 0.0, 0.0  # samples, Σ|τ| and Σg² in the T sessions

        def on_sample(k, s, ps, cmd, bout) -> None:
            nonlocal written_events, last_bout, target_written, n_T, tau_T, g2_T
            ns = sample_stamp_ns(k, rate)  # = loop.stamp_ns(k)
            if k % PROGRESS_EVERY == 0:
                _report(job.subject_index, k / rate, plan_s)
            if bout is not last_bout:
                last_bout = bout
                write("/session/state", String(data=bout.label if bout is not None else "rest"), ns)
            if not target_written and loop.target_done:
                target_written = True
                write(TARGET_TOPIC, multiarray_record(encode_target(np.radians(loop.impedance.target.samples_deg))), ns)
            if s.heel_strikes:
                for h in s.heel_strikes:
                    hns = event_stamp_ns(h)
                    write("/orthosis/heel_strike", Header(stamp=stamp(hns), frame_id="ankle"), hns)
            ns_(ns)
            pos_(s.angle_rad)
            vel_(s.velocity_rad_s)
            eff_(s.torque_nm)
            if len(js[0]) >= JS_BLOCK:
                flush()
            if len(events) > written_events:
                for e in events[written_events:]:
                    if e.kind == "landscape":
                        write(LANDSCAPE_TOPIC, multiarray_record(encode_landscape(*e.value)), ns)
                    elif e.kind == "J":
                        write("/pi2aan/epoch_cost", Float64(data=float(e.value)), ns)
                    elif e.kind == "mode":
                        write("/pi2aan/mode", String(data=str(e.value)), ns)
                written_events = len(events)
            if bout is not None and bout.assist:
                n_T += 1
                tau_T += abs(cmd.tau_nm)
                g2_T += cmd.g * cmd.g

        loop.on_sample = on_sample
        loop.run()
        flush()
        _report(job.subject_index, plan_s, plan_s)
    n_t = max(n_T, 1)
    from session_analysis.session_data import load_session
    from session_analysis.statistics import analyse_session

    t_run = time.perf_counter()
    result = analyse_session(load_session(job.bag))  # the bag as written, by pi2aan-analyze's code
    t_end = time.perf_counter()
    return {"result": result, "run_wall_s": t_run - t_start, "analysis_wall_s": t_end - t_run, "bag": job.bag,
            "subject": job.subject_index, "sim_seconds": loop.samples / cfg.sim.sample_rate_hz,
            "mean_abs_tau_T_nm": tau_T / n_t, "mean_g2_T": g2_T / n_t}


def run_study(learner: str, subjects: int, seed: int, out: str | Path, profile: str = "short",
              workers: int | None = None, config_dir: str | Path = ROOT_CONFIG,
              overrides: dict[str, dict] | None = None, figures: bool = True, progress: bool = True) -> dict[str, Any]:
    """Run ``subjects`` simulated subjects, write their bags under ``out/bags`` and analyse them."""
    from session_analysis.summary import write_results

    out = Path(out)
    (out / "bags").mkdir(parents=True, exist_ok=True)
    jobs = [SubjectJob(str(out / "bags" / f"subject_{i:02d}"), str(config_dir), profile, seed, i, learner, overrides)
            for i in range(subjects)]
    for j in jobs:
        if Path(j.bag).exists():
            raise FileExistsError(f"{j.bag} exists: choose an empty --out folder")
    workers = max(1, min(workers or os.cpu_count() or 1, subjects))
    t0 = time.perf_counter()
    results = []
    bar = StudyProgress(subjects, t0) if progress else None
    global _PROGRESS
    if workers == 1:
        class Live(list):  # in process: each report of the running subject redraws the progress
            def __setitem__(self, i: Any, v: Any) -> None:
                super().__setitem__(i, v)
                if bar and i % 2 == 1:
                    bar.update(self, len(results))

        _PROGRESS = Live([0.0] * (2 * subjects))
        try:
            for j in jobs:
                results.append(record_subject(j))
                if bar:
                    bar.update(_PROGRESS, len(results))
        finally:
            _PROGRESS = None
    else:
        ctx = get_context("spawn")
        shared = ctx.Array("d", 2 * subjects, lock=False)
        with ctx.Pool(workers, initializer=_init_worker, initargs=(shared,)) as pool:
            pending = pool.imap_unordered(record_subject, jobs)
            while len(results) < subjects:
                try:
                    results.append(pending.next(timeout=0.5))
                except MpTimeout:
                    pass
                if bar:
                    bar.update(shared, len(results))
    if bar:
        bar.close()
    wall = time.perf_counter() - t0
    results.sort(key=lambda r: r["subject"])
    summary = write_results([r.pop("result") for r in results], out, figures=figures)
    sim_s = sum(r["sim_seconds"] for r in results)
    summary["study"] = {"learner": learner, "subjects": subjects, "seed": seed, "profile": profile, "workers": workers,
                        "simulated_seconds": sim_s, "wall_seconds": wall, "speed_x_real_time": sim_s / wall,
                        "per_subject": results}
    from session_analysis.summary import json_safe

    (out / "summary.json").write_text(json.dumps(json_safe(summary), indent=2))
    if progress:
        run = sum(r["run_wall_s"] for r in results)
        ana = sum(r["analysis_wall_s"] for r in results)
        print(f"pi2aan-study: {subjects} subject(s), {sim_s:.0f} simulated s in {wall:.1f} wall s "
              f"= {sim_s / wall:.0f} x real time on {workers} worker(s) (per subject: protocol and bag "
              f"{run / subjects:.1f} s, analysis of the bag {ana / subjects:.1f} s); results in {out}", flush=True)
    return summary


def compare_learners(subjects: int, seed: int, out: str | Path, profile: str = "short", workers: int | None = None,
                     config_dir: str | Path = ROOT_CONFIG, overrides: dict[str, dict] | None = None,
                     learners: tuple[tuple[str, str, dict], ...] = LEARNERS, figures: bool = True,
                     progress: bool = True) -> list[dict[str, Any]]:
    """Run every learner on the same subjects and seeds; write comparison.md and comparison.csv."""
    out = Path(out)
    rows = []
    for name, learner, changes in learners:
        over = {k: dict(v) for k, v in (overrides or {}).items()}
        over.setdefault("learner", {}).update(changes)
        summary = run_study(learner, subjects, seed, out / name, profile, workers, config_dir, over, figures, progress)
        rows.append(_comparison_row(name, summary))
    cols = list(rows[0])
    (out / "comparison.csv").write_text(
        "\n".join([",".join(cols)] + [",".join(_fmt(r[c]) for c in cols) for r in rows]) + "\n"
    )
    md = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    md += ["| " + " | ".join(_fmt(r[c]) for c in cols) + " |" for r in rows]
    (out / "comparison.md").write_text(
        f"# Learners compared: {subjects} simulated subjects, seed {seed}, profile {profile}\n\n"
        "RMS errors [deg] are group means of the per-stride RMS over the whole cycle in each bout's analysis window; "
        "|τ| [N·m] and g² [1/deg²] are means over the samples of the T sessions; on-time is the intervention mode's; "
        "the phase of the largest g is the centre of the kernel with the largest mean g during intervention.\n\n"
        + "\n".join(md) + "\n")
    return rows


def _comparison_row(name: str, summary: dict[str, Any]) -> dict[str, Any]:
    sessions = summary.get("sessions", {})
    per = summary["study"]["per_subject"]
    row: dict[str, Any] = {"learner": name}
    for label in ("BSLN", "PT-1", "PT-2", "PT-3"):
        row[f"rms_{label}_deg"] = sessions.get(label, {}).get("rms_error_deg", float("nan"))
    row["mean_abs_tau_T_nm"] = float(np.mean([r["mean_abs_tau_T_nm"] for r in per]))
    row["mean_g2_T"] = float(np.mean([r["mean_g2_T"] for r in per]))
    for label, pct in sorted(summary.get("intervention_on_time_pct", {}).items()):
        row[f"on_time_{label}_pct"] = pct
    g = [np.asarray(v, dtype=float) for v in summary.get("g_centers_mean_intervention", {}).values() if v]
    g = [x for x in g if x.size and np.all(np.isfinite(x))]
    mean_g = np.mean(g, axis=0) if g else np.zeros(0)
    if mean_g.size and float(np.ptp(mean_g)) > 1e-12:  # a flat landscape has no phase of largest g
        row["phase_of_largest_g_pct"] = 100.0 * (int(np.argmax(mean_g)) + 0.5) / mean_g.size
    else:
        row["phase_of_largest_g_pct"] = float("nan")
    return row


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        return "nan" if not math.isfinite(x) else f"{x:.3g}"
    return str(x)


class StudyProgress:
    """The study's progress: simulated seconds of all subjects together, advancing within each
    subject. On a terminal one bar rewritten in place; otherwise a line per finished subject and
    per tenth of the study (gait_common.progress: no ``\r`` in a log)."""

    def __init__(self, subjects: int, t0: float, stream: Any = None) -> None:
        from gait_common.progress import ProgressLine

        self.out = ProgressLine(stream if stream is not None else sys.stderr)
        self.subjects, self.t0 = subjects, t0
        self.finished = 0
        self.tenths = 0

    def update(self, shared: Any, finished: int) -> None:
        done = sum(shared[0::2])
        planned = [x for x in shared[1::2] if x > 0.0]
        # subjects not started yet are assumed as long as those that have (one protocol for all)
        total = (sum(planned) / len(planned)) * self.subjects if planned else 0.0
        frac = min(1.0, done / total) if total > 0.0 else 0.0
        wall = time.perf_counter() - self.t0
        text = (f"pi2aan-study: [{'#' * int(30 * frac):<30}] {100 * frac:3.0f} %, {finished}/{self.subjects} "
                f"subjects, {done:.0f}/{total:.0f} simulated s, {wall:.0f} s")
        if finished > self.finished:
            self.finished = finished
            self.out.line(f"pi2aan-study: {finished}/{self.subjects} subjects done, {wall:.0f} s")
        if not self.out.tty and int(10 * frac) > self.tenths:
            self.tenths = int(10 * frac)
            self.out.line(text)
        self.out.status(text)

    def close(self) -> None:
        self.out.close()


def _common_options(ap: argparse.ArgumentParser, profile: str) -> None:
    ap.add_argument("--subjects", type=int, default=10, help="number of simulated subjects (default: 10)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the population and of each subject (default: 1)")
    ap.add_argument("--profile", default=profile, choices=("short", "paper"),
                    help=f"protocol: 'short' (11.7 simulated min) or 'paper' (Sec. III-C) (default: {profile})")
    ap.add_argument("--workers", type=int, default=None, help="parallel processes (default: one per core)")
    ap.add_argument("--config", default=str(ROOT_CONFIG), help="folder of the ROS 2 parameter files (default: config/)")
    ap.add_argument("--out", required=True, metavar="DIR", help="output folder (must not hold a study already)")


def _checked(ap: argparse.ArgumentParser, argv: list[str] | None) -> argparse.Namespace:
    """Parse, and refuse what can be known wrong before any subject runs (exit 2)."""
    a = ap.parse_args(argv)
    if a.subjects < 1:
        ap.error(f"--subjects must be >= 1, not {a.subjects}")
    if a.workers is not None and a.workers < 1:
        ap.error(f"--workers must be >= 1, not {a.workers}")
    if not Path(a.config).is_dir():
        ap.error(f"--config {a.config}: no such folder; expected the folder of the ROS 2 parameter files")
    return a


def _run(prog: str, body: Any) -> int:
    """The exit-code convention (docs/cli.md): a folder in the way or a bad configuration is a usage
    error (2); a subject whose run fails fails the study (1)."""
    from gait_common.config import ConfigError

    def guarded() -> int | None:
        try:
            return body()
        except FileExistsError as exc:
            raise ConfigError(f"--out: {exc}") from None
        except ConfigError:
            raise
        except (ValueError, RuntimeError, OSError) as exc:
            raise Failed(f"the study failed: {type(exc).__name__}: {exc}") from exc

    return run_main(prog, guarded)


def main(argv: list[str] | None = None) -> int:
    ap = ArgumentParser(prog="pi2aan-study", description=__doc__.split("\n")[0])
    ap.add_argument("--learner", default="pi2aan", choices=("pi2aan", "stride_level", "ilc", "fixed", "none"),
                    help="learner driving the landscape (default: pi2aan; docs/study.md)")
    _common_options(ap, "short")
    ap.add_argument("--population", default="default", choices=("default", "non-learner"),
                    help="the drawn subjects, or the same subjects with every learning rate zero (a control)")
    a = _checked(ap, argv)
    over = {"sim": {"population_kind": a.population}}

    def body() -> None:
        run_study(a.learner, a.subjects, a.seed, a.out, a.profile, a.workers, a.config, over)

    return _run("pi2aan-study", body)


def compare_main(argv: list[str] | None = None) -> int:
    ap = ArgumentParser(prog="pi2aan-compare",
                        description="PI²-AAN against the alternatives on the same simulated subjects")
    _common_options(ap, "short")
    a = _checked(ap, argv)

    def body() -> None:
        compare_learners(a.subjects, a.seed, a.out, a.profile, a.workers, a.config)
        print(f"pi2aan-compare: {Path(a.out) / 'comparison.md'}")

    return _run("pi2aan-compare", body)


if __name__ == "__main__":
    sys.exit(main())
