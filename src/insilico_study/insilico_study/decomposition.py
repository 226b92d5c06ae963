"""J decomposed (issue 26, item 5): what stride variability, the phase estimate and learning put under J.

The learner's epoch cost (13) cannot fall below what a person who already knows the target still
shows it. This module measures that floor in steps, per stride, on the subjects of a population:
each walks T-1 with the field transparent (learner ``fixed``, g = 0, so no torque and nothing but the
person and the phase differs) and frozen at perfect knowledge of the target (no learning), and J is
formed from every stride as the learner forms it (``StrideErrorAccumulator`` / ``NormalisedStrideErrors``,
``epoch_cost``; the configured ``cost_error``):

- (a) ``true, no variability``: the true phase, a person without stride variability, motor noise or
  timing jitter, knowing the target at the true phase: what the plant and the sensor leave;
- (b) ``true``: the same person with the calibrated variability: what variability adds;
- (c) ``hybrid`` / ``oscillator``: the same variability, J at the estimated phase of that estimator,
  the person knowing the target as the orthosis presents it (reading note 17: at the true phase
  shifted by the estimate's mean lag, measured in the pass of (b)): what the phase estimate adds.

Each under both frames of reading note 19: ``real_time`` (θ_d at the phase, sample by sample, the
segments by it) and ``stride`` (the stride's samples time-normalised between its boundaries: the true
heel strikes in (a) and (b), the estimator's stride starts in (c)). J of the learning subjects
themselves comes from a study's summary.json (:func:`learning_j`).

    python -m insilico_study.decomposition --subjects 3 --seed 1 --profile paper
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gait_phase.estimator import PhaseEstimator
from orthosis_sim.simulation import Simulation
from orthosis_sim.subject import Subject
from pi2aan_controller.learner_base import epoch_cost
from pi2aan_controller.stride import NormalisedStrideErrors, StrideErrorAccumulator
from pi2aan_controller.target import Target
from training_session.protocol import make_plan

from .closed_loop import ClosedLoop, ClosedLoopConfig, load_closed_loop_config, subject_seed, to_stamp_s
from .study import ROOT_CONFIG

__all__ = ["FRAMES", "ESTIMATORS", "JStats", "frozen", "stride_costs", "j_stats", "decompose", "learning_j",
           "table", "main"]

TWO_PI = 2.0 * math.pi
FRAMES = ("real_time", "stride")
ESTIMATORS = ("hybrid", "oscillator")
#: what makes a stride vary from the next (zero in (a))
VARIABILITY = {"shape_sd_deg": 0.0, "motor_noise_nm": 0.0, "stride_time_cv": 0.0, "toe_off_sd": 0.0}
#: no learning: the knowledge set at the start of T-1 is kept
NO_LEARNING = {"a_fast": 0.0, "b_fast": 0.0, "a_slow": 1.0, "b_slow": 0.0, "knowledge_rate": 0.0}


def frozen(subject: Subject, variability: bool) -> Subject:
    """``subject`` unable to learn, with or without its stride-to-stride variability."""
    return subject.with_(**NO_LEARNING, **({} if variability else VARIABILITY))


@dataclass(frozen=True)
class JStats:
    """Per-stride J of one condition: its distribution and what the mode decision (14) would see."""

    strides: int
    mean_deg: float
    median_deg: float
    below_pct: float    # share of means of M consecutive strides below β_l, %

    def cell(self) -> str:
        return f"{self.mean_deg:.2f} / {self.median_deg:.2f} ({self.below_pct:.0f} %)"


def j_stats(J: Sequence[Sequence[float]], beta_l: float, M: int) -> JStats:
    """Mean, median, and the share of non-overlapping M-stride means below ``beta_l``, over the per-stride
    J of each subject in ``J`` (a mean never spans two subjects)."""
    groups = [np.asarray(j, dtype=float) for j in J]
    j = np.concatenate(groups) if groups else np.zeros(0)
    if j.size == 0:
        return JStats(0, math.nan, math.nan, math.nan)
    blocks = np.concatenate([g[: g.size // M * M].reshape(-1, M).mean(axis=1) for g in groups])
    below = 100.0 * float(np.mean(blocks < beta_l)) if blocks.size else math.nan
    return JStats(int(j.size), float(np.mean(j)), float(np.median(j)), below)


def stride_costs(phase: np.ndarray, stride: np.ndarray, valid: np.ndarray, theta_m_deg: np.ndarray,
                 target: Target, N: int, deadband_deg: float | None) -> dict[str, np.ndarray]:
    """J of (13) of each complete, valid stride, in both frames of reading note 19.

    ``stride[i]`` is the stride of sample i (non-decreasing); ``valid[i]``, at the first sample of a
    stride, whether the stride before it was a valid roll-out (``PhaseSample.last_stride_valid``). The
    first and last strides of the record are partial and left out, as the learning loop leaves out the
    stride under way at a reset.
    """
    out: dict[str, list[float]] = {f: [] for f in FRAMES}
    starts = np.flatnonzero(np.diff(stride)) + 1  # first sample of each new stride
    for a, b in zip(starts[:-1], starts[1:]):
        if not valid[b] or stride[b] != stride[a] + 1:
            continue
        acc, norm = StrideErrorAccumulator(N, deadband_deg), NormalisedStrideErrors(N, deadband_deg)
        for p, th in zip(phase[a:b], theta_m_deg[a:b]):
            acc.add(float(p), float(th), target.target_at(float(p)))
            norm.add(float(th))
        for frame, e in (("real_time", acc.finish()), ("stride", norm.finish(target))):
            if np.all(np.isfinite(e)):
                out[frame].append(epoch_cost(e))
    return {f: np.asarray(v) for f, v in out.items()}


@dataclass
class _Record:
    """One pass over T-1: per assisted walking sample, the true and the estimated phases and θ_m."""

    true_phase: list[float]
    theta_m_deg: list[float]
    est: dict[str, tuple[list[float], list[int], list[bool]]]
    target: Target | None = None


def _t1_end(cfg: ClosedLoopConfig) -> tuple[str, float]:
    first = next(b for b in make_plan(cfg.profile).bouts if b.assist)
    return first.label, first.end


def _run(cfg: ClosedLoopConfig, subject: Subject, seed: int, lag: dict[str, float] | None,
         estimator: str | None) -> _Record:
    """Walk the first T bout; the person knows the target at the true phase, or (``estimator``) shifted by
    that estimator's mean lag ``lag[estimator]`` (fraction of the cycle), as the orthosis presents it."""
    label, end = _t1_end(cfg)
    loop = ClosedLoop(cfg, seed=seed)
    loop.sim = sim = Simulation(cfg.sim, subject, seed=seed)
    ests = {src: PhaseEstimator(cfg.phase.replace(phase_source=src)) for src in ESTIMATORS}
    rec = _Record([], [], {src: ([], [], []) for src in ESTIMATORS})
    bins = cfg.sim.learning_bins
    u = (np.arange(bins) + 0.5) / bins
    base = np.interp(u, np.arange(400) / 400, sim.baseline_cycle(400), period=1.0)
    shift = 0.0 if estimator is None or lag is None else lag[estimator]

    def on_sample(k, s, ps, cmd, bout) -> None:
        t = loop.stamp_ns(k) * 1e-9
        keep = bout is not None and bout.label == label and s.walking and rec.target is not None
        for src, e in ests.items():  # fed as the closed loop feeds its own estimator
            for h in s.heel_strikes:
                e.heel_strike(to_stamp_s(h))
            q = e.update(t, s.angle_rad)
            if keep:
                phis, strides, valid = rec.est[src]
                phis.append(q.phi)
                strides.append(q.stride_index)
                valid.append(q.last_stride_valid)
        if bout is None or bout.label != label or not s.walking or loop.impedance.target is None:
            return
        if rec.target is None:  # the target is known now: freeze the person's knowledge of it
            rec.target = target = loop.impedance.target
            sim.learner.x_slow[:] = [target.target_at(TWO_PI * ((x + shift) % 1.0)) for x in u] - base
            return
        rec.true_phase.append(s.true_phase)
        rec.theta_m_deg.append(math.degrees(s.angle_rad))

    loop.on_sample = on_sample
    loop.run(until=end)
    if rec.target is None or not rec.true_phase:
        raise ValueError(f"decomposition: no walking sample of {label} with the target made")
    return rec


def _true_strides(true_phase: np.ndarray) -> np.ndarray:
    """Stride index from the true phase: one more at every wrap (a true heel strike)."""
    return np.concatenate([[0], np.cumsum(np.diff(true_phase) < -math.pi)])


def _costs(rec: _Record, view: str, cfg: ClosedLoopConfig) -> dict[str, np.ndarray]:
    lc = cfg.learner
    db = lc.deadband_deg if lc.cost_error == "deadband" else None
    th = np.asarray(rec.theta_m_deg)
    assert rec.target is not None
    if view == "true":
        p = np.asarray(rec.true_phase)
        return stride_costs(p, _true_strides(p), np.ones(p.size, bool), th, rec.target, lc.N, db)
    phis, strides, valid = rec.est[view]
    return stride_costs(np.asarray(phis), np.asarray(strides), np.asarray(valid), th, rec.target, lc.N, db)


def _mean_lag(rec: _Record) -> dict[str, float]:
    tp = np.asarray(rec.true_phase)
    return {src: float(np.mean((np.asarray(rec.est[src][0]) - tp + math.pi) % TWO_PI - math.pi)) / TWO_PI
            for src in ESTIMATORS}


def decompose(config_dir: str | Path = ROOT_CONFIG, profile: str = "paper", seed: int = 1,
              subjects: Sequence[int] = (0,), overrides: dict[str, dict] | None = None
              ) -> dict[str, dict[str, list]]:
    """Per-stride J of each condition and frame for ``subjects`` of population ``seed``:
    ``{condition: {frame: [[J of subject, ...], ...]}}``, and ``"lag"``: each estimator's mean lag per
    subject (% of the cycle)."""
    over = {k: dict(v) for k, v in (overrides or {}).items()}
    over.setdefault("pi2aan_learner", {}).update(learner="fixed", fixed_g=0.0)
    cfg = load_closed_loop_config(config_dir, profile, seed, overrides=over)
    out: dict[str, dict[str, list]] = {}

    def add(name: str, costs: dict[str, np.ndarray]) -> None:
        for f, v in costs.items():
            out.setdefault(name, {}).setdefault(f, []).append(v.tolist())

    for i in subjects:
        person = cfg.sim.replace(subject_index=i, population_seed=seed).make_subject()
        sim_seed = subject_seed(seed, i)
        add("true, no variability", _costs(_run(cfg, frozen(person, False), sim_seed, None, None), "true", cfg))
        rec = _run(cfg, frozen(person, True), sim_seed, None, None)
        add("true", _costs(rec, "true", cfg))
        lag = _mean_lag(rec)
        for src in ESTIMATORS:
            out.setdefault("lag", {}).setdefault(src, []).append(100.0 * lag[src])
            add(src, _costs(_run(cfg, frozen(person, True), sim_seed, lag, src), src, cfg))
    return out


def learning_j(summary_path: str | Path, label: str = "T-1", profile: str = "paper",
               config_dir: str | Path = ROOT_CONFIG) -> list[list[float]]:
    """J of the evaluation strides of bout ``label``, per subject of a study's summary.json."""
    cfg = load_closed_loop_config(config_dir, profile)
    bout = next(b for b in make_plan(cfg.profile).bouts if b.label == label)
    summary: dict[str, Any] = json.loads(Path(summary_path).read_text())
    return [[e["J_deg"] for e in s["evaluation_strides"] if bout.start <= e["t"] < bout.end
             and e.get("J_deg") is not None] for s in summary["subjects"]]


def table(result: dict[str, dict[str, list]], beta_l: float, M: int,
          learning: Sequence[tuple[str, str, list[list[float]]]] = ()) -> str:
    """The decomposition as a markdown table: mean / median J [deg] (share of M-means below β_l);
    ``learning``: (bout, frame, J per subject) of learning subjects' evaluation strides."""
    rows = ["| condition | " + " | ".join(f"J, {f} frame" for f in FRAMES) + " |", "|---|---|---|"]
    for name, costs in result.items():
        if name != "lag":
            rows.append(f"| {name} | " + " | ".join(j_stats(costs[f], beta_l, M).cell() for f in FRAMES) + " |")
    for label, f, j in learning:
        cells = [j_stats(j, beta_l, M).cell() if g == f else "" for g in FRAMES]
        rows.append(f"| learning subjects, {label} evaluation strides | " + " | ".join(cells) + " |")
    lags = result.get("lag", {})
    rows += ["", "mean lag of the estimate (% of the cycle, per subject): "
             + "; ".join(f"{s} " + ", ".join(f"{x:+.2f}" for x in v) for s, v in lags.items())]
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    from gait_common.cli import ArgumentParser

    from .study import run_command

    ap = ArgumentParser(prog="python -m insilico_study.decomposition", description=__doc__.split("\n")[0])
    ap.add_argument("--subjects", type=int, default=3, help="subjects 0..N-1 of the population (default: 3)")
    ap.add_argument("--seed", type=int, default=1, help="population seed (default: 1)")
    ap.add_argument("--profile", default="paper", choices=("short", "paper"), help="protocol durations")
    ap.add_argument("--config", default=str(ROOT_CONFIG), help="folder of the ROS 2 parameter files")
    ap.add_argument("--study", action="append", default=[], metavar="FRAME=SUMMARY",
                    help="J of a study's learning subjects: real_time=PATH/summary.json or stride=PATH/...")
    ap.add_argument("--json", help="write the per-stride J values here")
    a = ap.parse_args(argv)
    if a.subjects < 1:
        ap.error(f"--subjects must be >= 1, not {a.subjects}")
    studies = dict(s.split("=", 1) for s in a.study if "=" in s)
    if len(studies) != len(a.study) or not set(studies) <= set(FRAMES):
        ap.error(f"--study: expected FRAME=SUMMARY with FRAME one of {', '.join(FRAMES)}, got {a.study}")
    for f, p in studies.items():
        if not Path(p).is_file():
            ap.error(f"--study {f}={p}: expected a study's summary.json, no such file")

    def body() -> None:
        res = decompose(a.config, a.profile, a.seed, range(a.subjects))
        learning = [(lab, f, learning_j(p, lab, a.profile, a.config)) for lab in ("T-1", "T-4")
                    for f, p in studies.items()]
        cfg = load_closed_loop_config(a.config, a.profile).learner
        if a.json:
            Path(a.json).write_text(json.dumps({"frozen": res, "learning": [list(x) for x in learning]}))
        print(table(res, cfg.beta_l_deg, cfg.M, learning))

    return run_command("decomposition", body)


if __name__ == "__main__":
    sys.exit(main())
