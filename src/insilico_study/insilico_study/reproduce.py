"""The reproduction matrix: the paper's Sec. IV findings under each combination of the two readings.

Two readings of the paper change what the simulated trial shows (docs/reading_notes.md): the error
in (7) and (13), raw or dead-banded (note 2, ``cost_error``), and the decay of the exploration
noise, of σ per stride or of σ² per update (note 5, ``sigma_decay``). ``pi2aan-reproduce`` runs the
paper's protocol on the same simulated subjects under all four combinations, and once more with
the non-learner population (every learning rate zero) under the configured readings, and writes
one table of the findings, each reproduced or not, with its numbers:

1. compliance reached in T-1 by most subjects (intervention on-time of T-1 below 100 %);
2. compliance and intervention periods alternate: most subjects return from compliance to
   intervention within a T session;
3. compliance holds for most of T-4 (group mean on-time of T-4 below 50 %);
4. B1 < 0: the mean latter-half g in intervention falls over T-1…T-4;
5. B2 < 0: the intervention on-time falls over T-1…T-4;
6. the stiffest T-1 landscape (group mean) peaks in swing (φ_7…φ_9) at the paper's order of
   magnitude (0.05–0.5 /deg) with small stance coefficients (mean of φ_1…φ_5 below a quarter of
   the peak);
7. the RMS error of every PT session is significantly below BSLN (Bonferroni p < 0.05).

Next to them, each one at a time from the configured readings, the frame of the costs (note 19:
``segment_cost_frame``, ``epoch_cost_frame``) and the phase source (notes 18, 19: ``phase_source``),
``VARIATIONS``.

With ``--record strides`` each study's subjects run in batches, kept as stride records
(insilico_study.batch_study): the same findings.

It also measures the phase floor of subject 0 (insilico_study.phase_floor): the lag and jitter of
the estimated phase in the closed loop, and the error they put under J.

    pi2aan-reproduce --subjects 10 --seed 1 --out results/reproduce
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from training_session.protocol import make_plan

from .closed_loop import load_closed_loop_config
from .engine import Engine, EngineSpec, make_engine
from .phase_floor import measure_phase_floor
from .study import ROOT_CONFIG, add_engine_arguments, check_out, engine_spec, run_command, run_study

__all__ = ["READINGS", "VARIATIONS", "FINDINGS", "findings", "runs", "reproduce", "main"]

#: the two principal readings (docs/reading_notes.md, notes 2 and 5): (name, learner overrides)
READINGS: tuple[tuple[str, dict[str, str]], ...] = (
    ("raw error, σ per stride", {"cost_error": "raw", "sigma_decay": "stride"}),
    ("raw error, σ² per update", {"cost_error": "raw", "sigma_decay": "update"}),
    ("dead-banded error, σ per stride", {"cost_error": "deadband", "sigma_decay": "stride"}),
    ("dead-banded error, σ² per update", {"cost_error": "deadband", "sigma_decay": "update"}),
)

#: one reading changed at a time from the configured ones (notes 18, 19): (name, overrides by node)
VARIATIONS: tuple[tuple[str, dict[str, dict[str, str]]], ...] = (
    ("J (13) in real time", {"pi2aan_learner": {"epoch_cost_frame": "real_time"}}),
    ("(7) and (13) in real time",
     {"pi2aan_learner": {"segment_cost_frame": "real_time", "epoch_cost_frame": "real_time"}}),
    ("phase from the oscillator (the paper)", {"phase_estimator": {"phase_source": "oscillator"}}),
    ("phase from heel-strike timing alone", {"phase_estimator": {"phase_source": "heel_strike"}}),
)

FINDINGS: tuple[str, ...] = (
    "compliance reached in T-1",
    "periods alternate",
    "compliance most of T-4",
    "B1 < 0",
    "B2 < 0",
    "T-1 landscape peaks in swing",
    "PT below BSLN",
)

T_LABELS = ("T-1", "T-2", "T-3", "T-4")
SWING = (6, 7, 8)  # φ_7, φ_8, φ_9 of P = 10 kernels: 65, 75, 85 % of the cycle
STANCE = slice(0, 5)  # φ_1…φ_5


def _returns_to_intervention(evaluations: list[dict[str, Any]], window: tuple[float, float]) -> bool:
    """Whether, within one T bout, an evaluation stride in intervention follows one in compliance."""
    modes = [e["mode"] for e in evaluations if window[0] <= e["t"] < window[1]]
    return any(a == "compliance" and b == "intervention" for a, b in zip(modes, modes[1:]))


def findings(summary: dict[str, Any], t_windows: dict[str, tuple[float, float]]) -> dict[str, dict[str, Any]]:
    """Each finding of Sec. IV from a study's summary.json: ``{"reproduced": bool, "value": text}``."""
    subjects = summary.get("subjects", [])
    n = len(subjects)
    on_t1 = [s["intervention_on_time_pct"].get("T-1", 100.0) for s in subjects]
    reached = sum(1 for x in on_t1 if x < 100.0 - 1e-9)
    alternating = sum(
        1 for s in subjects
        if any(_returns_to_intervention(s["evaluation_strides"], t_windows[lab])
               for lab in T_LABELS if lab in t_windows)
    )
    on = summary.get("intervention_on_time_pct", {})
    reg = summary.get("regression", {})
    b1 = reg.get("B1_g_latter_half_per_session", {}) or {}
    b2 = reg.get("B2_on_time_pct_per_session", {}) or {}
    g1 = [np.asarray(s["g_centers_max_intervention"].get("T-1") or [], dtype=float) for s in subjects]
    g1 = [g for g in g1 if g.size]
    g = np.mean(g1, axis=0) if g1 and len({x.size for x in g1}) == 1 else np.zeros(0)
    tt = summary.get("t_tests_pt_vs_bsln", {})
    out: dict[str, dict[str, Any]] = {}
    out[FINDINGS[0]] = {"reproduced": n > 0 and reached > n / 2, "value": f"{reached}/{n} subjects"}
    out[FINDINGS[1]] = {"reproduced": n > 0 and alternating > n / 2, "value": f"{alternating}/{n} subjects"}
    t4 = on.get("T-4")
    out[FINDINGS[2]] = {"reproduced": t4 is not None and t4 < 50.0,
                        "value": "on-time " + ", ".join(f"{on[k]:.0f}" for k in T_LABELS if on.get(k) is not None)
                        + " %"}
    for name, b, unit in ((FINDINGS[3], b1, "/deg"), (FINDINGS[4], b2, "%")):
        slope, p = b.get("slope"), b.get("p")
        ok = slope is not None and math.isfinite(slope) and slope < 0.0
        p_text = "—" if p is None else f"{p:.2g}"
        out[name] = {"reproduced": ok, "value": "—" if slope is None else f"{slope:.3g} {unit}/session (p = {p_text})"}
    if g.size == 10:
        peak = int(np.argmax(g))
        stance = float(np.mean(g[STANCE]))
        ok = peak in SWING and 0.05 <= g[peak] <= 0.5 and stance < 0.25 * g[peak]
        out[FINDINGS[5]] = {"reproduced": bool(ok),
                            "value": f"peak φ_{peak + 1} = {g[peak]:.3f} /deg, stance mean {stance:.3f} /deg"}
    else:
        out[FINDINGS[5]] = {"reproduced": False, "value": "no intervention landscape"}
    pts = [tt.get(k, {}) for k in ("PT-1", "PT-2", "PT-3")]
    ok = all(t.get("p_bonferroni") is not None and t["p_bonferroni"] < 0.05 and t.get("mean_diff_deg", 0.0) < 0
             for t in pts)
    worst = max((t.get("p_bonferroni") or 1.0) for t in pts) if pts else float("nan")
    diffs = ", ".join(f"{t.get('mean_diff_deg', float('nan')):.2f}" for t in pts)
    out[FINDINGS[6]] = {"reproduced": bool(ok), "value": f"PT − BSLN {diffs} deg, p_bonf ≤ {worst:.2g}"}
    return out


def training_windows(config_dir: str | Path, profile: str,
                     overrides: dict[str, dict] | None = None) -> dict[str, tuple[float, float]]:
    """(start, end) of each T bout of the profile's plan, in session seconds."""
    plan = make_plan(load_closed_loop_config(config_dir, profile, overrides=overrides).profile)
    return {b.label: (b.start, b.end) for b in plan.bouts if b.label in T_LABELS}


def runs(readings: tuple[tuple[str, dict[str, str]], ...] = READINGS,
         variations: tuple[tuple[str, dict[str, dict[str, str]]], ...] = VARIATIONS) -> list[tuple[str, dict, str]]:
    """The studies of the matrix: (name, overrides by node, output folder)."""
    out: list[tuple[str, dict, str]] = [
        (name, {"pi2aan_learner": dict(changes)}, f"reading_{i}") for i, (name, changes) in enumerate(readings, 1)]
    out += [(name, {k: dict(v) for k, v in over.items()}, f"variation_{i}")
            for i, (name, over) in enumerate(variations, 1)]
    out.append(("non-learner population, configured readings", {"orthosis_sim": {"population_kind": "non-learner"}},
                "non_learner"))
    return out


def reproduce(subjects: int, seed: int, out: str | Path, profile: str = "paper", workers: int | None = None,
              config_dir: str | Path = ROOT_CONFIG, readings: tuple[tuple[str, dict[str, str]], ...] = READINGS,
              progress: bool = True, engine: Engine | None = None, resume: bool = False, record: str = "full",
              batch_size: int | None = None, variations: tuple[tuple[str, dict[str, dict[str, str]]], ...] = VARIATIONS,
              base: dict[str, dict] | None = None, figures: bool = True) -> list[dict[str, Any]]:
    """Run the matrix and the non-learner control; write reproduction.md and reproduction.json.
    ``record``, ``batch_size`` and ``figures`` as run_study's; ``base``: configuration changes
    under every run (a shorter protocol for a test), the run's own on top."""
    out = Path(out)
    if engine is None:
        with make_engine(EngineSpec(workers=workers)) as eng:
            return reproduce(subjects, seed, out, profile, workers, config_dir, readings, progress, eng, resume,
                             record, batch_size, variations, base, figures)
    windows = training_windows(config_dir, profile, base)
    rows = []
    for name, over, folder in runs(readings, variations):
        over = _on_top(base, over)
        summary = run_study("pi2aan", subjects, seed, out / folder, profile, workers, config_dir, over,
                            figures=figures, progress=progress, engine=engine, resume=resume, record=record,
                            batch_size=batch_size)
        rows.append({"reading": name, "folder": folder, "overrides": over, "findings": findings(summary, windows)})
    (out / "reproduction.json").write_text(json.dumps(rows, indent=2))
    head = "| finding | " + " | ".join(r["reading"] for r in rows) + " |"
    md = [f"# The paper's findings under each reading: {subjects} simulated subjects, seed {seed}, profile {profile}",
          "", "Each cell: ✓ reproduced / ✗ not, then the numbers (insilico_study/reproduce.py defines each finding).",
          "", head, "|" + "---|" * (len(rows) + 1)]
    for f in FINDINGS:
        cells = [("✓ " if r["findings"][f]["reproduced"] else "✗ ") + r["findings"][f]["value"] for r in rows]
        md.append(f"| {f} | " + " | ".join(cells) + " |")
    floor = measure_phase_floor(config_dir, profile, seed, 0, overrides=base)
    md += ["", "## The phase floor (subject 0, configured readings)", "", floor.text() + ".",
           "It is what a person who followed the target perfectly in the presented frame (the true phase "
           "shifted by the mean lag) would still show the learner (insilico_study/phase_floor.py)."]
    (out / "reproduction.md").write_text("\n".join(md) + "\n")
    (out / "phase_floor.json").write_text(json.dumps(floor.__dict__, indent=2))
    return rows


def _on_top(base: dict[str, dict] | None, over: dict[str, dict]) -> dict[str, dict]:
    """``over`` on top of ``base``, node by node (no change without a base)."""
    if not base:
        return over
    merged = {k: dict(v) for k, v in base.items()}
    for node, values in over.items():
        merged.setdefault(node, {}).update(values)
    return merged


def main(argv: list[str] | None = None) -> int:
    from gait_common.cli import ArgumentParser

    ap = ArgumentParser(prog="pi2aan-reproduce", description=__doc__.split("\n")[0])
    ap.add_argument("--subjects", type=int, default=10, help="number of simulated subjects (default: 10)")
    ap.add_argument("--seed", type=int, default=1, help="population seed (default: 1)")
    ap.add_argument("--profile", default="paper", choices=("short", "paper"),
                    help="protocol durations: the paper's Sec. III-C or 'short' (default: paper)")
    ap.add_argument("--config", default=str(ROOT_CONFIG), help="folder of the ROS 2 parameter files")
    ap.add_argument("--out", required=True, help="output folder (one study per reading, reproduction.md)")
    add_engine_arguments(ap)
    a = ap.parse_args(argv)
    if a.subjects < 1:
        ap.error(f"--subjects must be >= 1, not {a.subjects}")
    check_out(ap, a.out, a)

    def body() -> None:
        with make_engine(engine_spec(a)) as eng:
            reproduce(a.subjects, a.seed, a.out, a.profile, a.workers, a.config, engine=eng, resume=a.resume,
                      record=a.record, batch_size=a.batch_size)
        print(f"pi2aan-reproduce: {Path(a.out) / 'reproduction.md'}")

    return run_command("pi2aan-reproduce", body)


if __name__ == "__main__":
    sys.exit(main())
