"""Learners compared on the same simulated subjects: ``pi2aan-compare``.

Each learner (or extension) runs as a study (insilico_study.study) with the same population, seeds
and protocol; one row per learner of the RMS error per bout, retention (PT − BSLN) and its
Bonferroni p, assistance (mean |τ| and g² in the T sessions), intervention on-time and the phase of
the largest g, as comparison.csv and comparison.md. With ``--record strides`` each learner's
subjects run in batches, kept as stride records (insilico_study.batch_study): the same table.

    pi2aan-compare --subjects 10 --seed 1 --out results/compare
    pi2aan-compare --learners extensions --subjects 10 --seed 1 --out results/extensions
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from gait_common.cli import ArgumentParser

from .engine import Engine, EngineSpec, make_engine
from .study import ROOT_CONFIG, add_engine_arguments, check_out, engine_spec, run_command, run_study

__all__ = ["LEARNERS", "EXTENSIONS", "LEARNER_SETS", "compare_learners", "compare_main"]

#: the learners compared on the same subjects and seeds: (name, learner, configuration changes by
#: node, as in a parameter file: "pi2aan_learner", ...). The fixed landscapes' g are this project's choices: 0.2 /deg
#: is the stiffest field that keeps the phase estimate about as sound as walking unassisted
#: (docs/study.md, "The comparison": at 0.3 and 0.4 /deg twice as many samples are off by more than
#: 5 % of the cycle), 0.1 /deg a soft one.
LEARNERS: tuple[tuple[str, str, dict[str, dict]], ...] = (
    ("none", "none", {}),
    ("fixed-stiff", "fixed", {"pi2aan_learner": {"fixed_g": 0.2}}),
    ("fixed-soft", "fixed", {"pi2aan_learner": {"fixed_g": 0.1}}),
    ("ilc", "ilc", {}),
    ("stride-level", "stride_level", {}),
    ("pi2aan", "pi2aan", {}),
)

#: PI²-AAN as published against the paper's own future work (Sec. V; docs/pi2aan_extensions.md),
#: each switched on alone, then the two learner extensions together
EXTENSIONS: tuple[tuple[str, str, dict[str, dict]], ...] = (
    ("pi2aan", "pi2aan", {}),
    ("pi2aan-cma", "pi2aan", {"pi2aan_learner": {"exploration": "cma"}}),
    ("pi2aan-adaptive-bounds", "pi2aan", {"pi2aan_learner": {"error_bounds": "adaptive"}}),
    ("pi2aan-cma-adaptive", "pi2aan", {"pi2aan_learner": {"exploration": "cma", "error_bounds": "adaptive"}}),
    ("pi2aan-enhance", "pi2aan", {"impedance_controller": {"field": "enhance"}}),
)

LEARNER_SETS = {"paper": LEARNERS, "extensions": EXTENSIONS}


def compare_learners(subjects: int, seed: int, out: str | Path, profile: str = "short", workers: int | None = None,
                     config_dir: str | Path = ROOT_CONFIG, overrides: dict[str, dict] | None = None,
                     learners: tuple[tuple[str, str, dict[str, dict]], ...] = LEARNERS, figures: bool = True,
                     progress: bool = True, engine: Engine | None = None,
                     resume: bool = False, record: str = "full", batch_size: int | None = None) -> list[dict[str, Any]]:
    """Run every learner on the same subjects and seeds; write comparison.md and comparison.csv.
    One engine serves every learner's study (its workers start once); ``record`` and
    ``batch_size`` as run_study's."""
    out = Path(out)
    rows = []
    own = engine is None
    eng = engine or make_engine(EngineSpec(workers=max(1, min(workers or os.cpu_count() or 1, subjects))))
    try:
        for name, learner, changes in learners:
            over = {k: dict(v) for k, v in (overrides or {}).items()}
            for section, values in changes.items():
                over.setdefault(section, {}).update(values)
            summary = run_study(learner, subjects, seed, out / name, profile, workers, config_dir, over, figures,
                                progress, engine=eng, resume=resume, record=record, batch_size=batch_size)
            rows.append(_comparison_row(name, summary))
    finally:
        if own:
            eng.close()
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
    tt = summary.get("t_tests_pt_vs_bsln", {})
    for label in ("PT-1", "PT-2", "PT-3"):  # retention and its significance (Bonferroni, Fig. 7c)
        t = tt.get(label, {})
        row[f"{label}_minus_BSLN_deg"] = t.get("mean_diff_deg", float("nan"))
        p = t.get("p_bonferroni")
        row[f"{label}_p_bonf"] = float("nan") if p is None else float(p)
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


def compare_main(argv: list[str] | None = None) -> int:
    ap = ArgumentParser(prog="pi2aan-compare",
                        description="PI²-AAN against the alternatives on the same simulated subjects")
    ap.add_argument("--subjects", type=int, default=10, help="number of simulated subjects (default: 10)")
    ap.add_argument("--seed", type=int, default=1, help="population seed (default: 1)")
    ap.add_argument("--profile", default="short", choices=("short", "paper"),
                    help="protocol durations: 'short' or the paper's Sec. III-C (default: short)")
    ap.add_argument("--config", default=str(ROOT_CONFIG), help="folder of the ROS 2 parameter files")
    ap.add_argument("--learners", default="paper", choices=tuple(LEARNER_SETS),
                    help="'paper': PI2-AAN and the alternatives; 'extensions': PI2-AAN against the paper's "
                    "future work (docs/pi2aan_extensions.md)")
    ap.add_argument("--out", required=True, metavar="DIR", help="output folder (one study per learner, comparison.md)")
    add_engine_arguments(ap)
    a = ap.parse_args(argv)
    if a.subjects < 1:
        ap.error(f"--subjects must be >= 1, not {a.subjects}")
    check_out(ap, a.out, a)

    def body() -> None:
        with make_engine(engine_spec(a)) as eng:
            compare_learners(a.subjects, a.seed, a.out, a.profile, a.workers, a.config,
                             learners=LEARNER_SETS[a.learners], engine=eng, resume=a.resume, record=a.record,
                             batch_size=a.batch_size)
        print(f"pi2aan-compare: {Path(a.out) / 'comparison.md'}")

    return run_command("pi2aan-compare", body)


if __name__ == "__main__":
    sys.exit(compare_main())
