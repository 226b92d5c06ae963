"""``pi2aan-sweep``: the paper's findings over a grid or a Latin hypercube of named parameters.

Each point of the design is a study (its own subjects, seeds and bags, insilico_study.study) with
some parameters fixed:

- ``NODE.KEY`` — a parameter of one of the in-process loop's nodes, named as in its parameter file
  (``pi2aan_learner.sigma``, ``impedance_controller.tau_max_nm``, ``orthosis_sim.event_jitter_s``,
  ``phase_estimator.phase_source``; insilico_study.closed_loop.NODES);
- ``person.NAME`` — a field of the simulated person (orthosis_sim.subject.Subject), set for every
  subject after the population draw (orthosis_sim's ``person_set``), so the other parameters still
  vary between subjects as drawn.

``--vary NAME=LO:HI`` spans a range (``LO:HI:log`` logarithmically), ``--vary NAME=A,B,C`` takes
the listed values. With ``--samples N`` the ranges are sampled by a Latin hypercube of N points
(seeded by ``--seed``; listed values are cycled through the points); otherwise they form a grid
of ``--levels`` values each, crossed with the listed ones. Every subject of every point runs as one
batch of tasks on the engine (local processes or Dask, ``--scheduler``/``--cluster``), so a cluster
stays busy across points; ``--resume`` keeps what an interrupted sweep finished. With ``--record
strides`` the subjects of each point run in batches (a batch never spans points), kept as stride
records (insilico_study.batch_study): the same table.

Per point it writes one row of the findings (sweep.csv, sweep.md): the intervention on-time of
each T session and its slope over the sessions (B2), how many subjects reached compliance in T-1,
PT − BSLN of the RMS error, and the mean |τ| of the T sessions; and sensitivity.png/.svg: where in
the parameter space the hierarchy reaches compliance and where it stays in intervention.

    pi2aan-sweep --vary person.torque_perception_nm=0.05:1.0 --vary pi2aan_learner.sigma=0.01:0.1 \
        --samples 64 --subjects 10 --out results/sweep
"""

from __future__ import annotations

import itertools
import json
import math
import sys
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from gait_common.config import ConfigError
from orthosis_sim.config import PERSON_FIELDS
from pi2aan_controller.registry import LEARNERS

from .closed_loop import NODES
from .engine import Engine, EngineSpec, make_engine
from .reproduce import FINDINGS, T_LABELS, findings, training_windows
from .study import (
    ROOT_CONFIG,
    add_engine_arguments,
    check_out,
    engine_spec,
    finish_study,
    prepare_study,
    run_command,
    run_todo,
)

__all__ = ["Vary", "parse_vary", "design", "point_overrides", "finding_row", "run_sweep", "main"]

#: the nodes a --vary name may start with, and their Configs (the in-process loop's, by node name)
SECTIONS: dict[str, type] = {node: cls for node, _, cls in NODES if node != "session_manager"}


@dataclass(frozen=True)
class Vary:
    """One varied parameter: a range (lo, hi, log) or a list of values."""

    name: str
    lo: float = math.nan
    hi: float = math.nan
    log: bool = False
    values: tuple[Any, ...] = ()

    @property
    def is_range(self) -> bool:
        return not self.values

    def at(self, u: float) -> float:
        """The range's value at u in [0, 1]."""
        if self.log:
            return float(math.exp(math.log(self.lo) + u * (math.log(self.hi) - math.log(self.lo))))
        return float(self.lo + u * (self.hi - self.lo))


def _number(text: str, name: str) -> Any:
    t = text.strip()
    for conv in (int, float):
        try:
            return conv(t)
        except ValueError:
            pass
    if t.lower() in ("true", "false"):
        return t.lower() == "true"
    return t  # a string parameter (e.g. pi2aan_learner.cost_error=raw,deadband); checked by its config


def _check_name(name: str) -> None:
    prefix, _, field = name.partition(".")
    import difflib

    if prefix == "person":
        known: tuple[str, ...] = PERSON_FIELDS
    elif prefix in SECTIONS:
        known = tuple(f.name for f in fields(SECTIONS[prefix]))
    else:
        raise ConfigError(f"--vary {name}: expected a name person.X or NODE.X with NODE one of "
                         f"{', '.join(SECTIONS)}")
    if field not in known:
        close = difflib.get_close_matches(field, known, n=1)
        hint = f" (did you mean '{prefix}.{close[0]}'?)" if close else ""
        raise ConfigError(f"--vary {name}: no parameter '{field}' in {prefix}{hint}")


def parse_vary(text: str) -> Vary:
    """``person.x=0.1:1`` / ``person.x=0.1:1:log`` / ``pi2aan_learner.y=a,b``."""
    name, sep, spec = text.partition("=")
    name = name.strip()
    if not sep or not spec.strip():
        raise ConfigError(f"--vary {text!r}: expected NAME=LO:HI, NAME=LO:HI:log or NAME=A,B,C")
    _check_name(name)
    if ":" in spec:
        parts = spec.split(":")
        log = len(parts) == 3 and parts[2].strip() == "log"
        if len(parts) not in (2, 3) or (len(parts) == 3 and not log):
            raise ConfigError(f"--vary {text!r}: expected LO:HI or LO:HI:log")
        try:
            lo, hi = float(parts[0]), float(parts[1])
        except ValueError:
            raise ConfigError(f"--vary {text!r}: LO and HI must be numbers") from None
        if not lo < hi or (log and lo <= 0):
            raise ConfigError(f"--vary {text!r}: expected LO < HI" + (" and LO > 0 for :log" if log else ""))
        return Vary(name, lo, hi, log)
    return Vary(name, values=tuple(_number(v, name) for v in spec.split(",")))


def design(vary: list[Vary], samples: int | None, levels: int, seed: int) -> list[dict[str, Any]]:
    """The points: a Latin hypercube of ``samples`` points over the ranges, or a grid."""
    if not vary:
        raise ConfigError("expected at least one --vary")
    ranges = [v for v in vary if v.is_range]
    lists = [v for v in vary if not v.is_range]
    if samples:
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=len(ranges), seed=np.random.default_rng(seed)).random(samples) if ranges else \
            np.zeros((samples, 0))
        points = []
        for i in range(samples):
            p = {v.name: v.at(float(u[i, k])) for k, v in enumerate(ranges)}
            p.update({v.name: v.values[i % len(v.values)] for v in lists})
            points.append(p)
        return points
    if levels < 1:
        raise ConfigError(f"--levels {levels}: expected >= 1")
    axes = [[v.at(k / (levels - 1)) if levels > 1 else v.at(0.5) for k in range(levels)] if v.is_range
            else list(v.values) for v in vary]
    return [dict(zip([v.name for v in vary], combo)) for combo in itertools.product(*axes)]


def point_overrides(point: dict[str, Any], base: dict[str, dict] | None = None) -> dict[str, dict]:
    """A point's values as the study's configuration overrides (load_closed_loop_config)."""
    over = {k: dict(v) for k, v in (base or {}).items()}
    person = []
    for name, value in point.items():
        prefix, _, field = name.partition(".")
        if prefix == "person":
            person.append(f"{field}={value!r}")
            continue
        over.setdefault(prefix, {})[field] = value
    if person:
        over.setdefault("orthosis_sim", {})["person_set"] = ",".join(person)
    return over


def _slope(b: dict[str, Any]) -> float:
    s = b.get("slope") if b else None
    return float(s) if s is not None else math.nan


def finding_row(point: dict[str, Any], summary: dict[str, Any], windows: dict[str, tuple[float, float]]) -> dict:
    """The sweep table's row of one point."""
    subjects = summary.get("subjects", [])
    n = len(subjects)
    reached = sum(1 for s in subjects if s["intervention_on_time_pct"].get("T-1", 100.0) < 100.0 - 1e-9)
    on = summary.get("intervention_on_time_pct", {})
    reg = summary.get("regression", {})
    tt = summary.get("t_tests_pt_vs_bsln", {})
    per = summary["study"]["per_subject"]
    row: dict[str, Any] = dict(point)
    for lab in T_LABELS:
        row[f"on_time_{lab}_pct"] = on.get(lab, math.nan)
    row["on_time_slope_pct_per_session"] = _slope(reg.get("B2_on_time_pct_per_session", {}))
    row["reached_compliance_T-1"] = reached / n if n else math.nan
    for lab in ("PT-1", "PT-2", "PT-3"):
        row[f"{lab}_minus_BSLN_deg"] = tt.get(lab, {}).get("mean_diff_deg", math.nan)
    row["mean_abs_tau_T_nm"] = float(np.mean([r["mean_abs_tau_T_nm"] for r in per])) if per else math.nan
    row["findings_reproduced"] = sum(1 for f in findings(summary, windows).values() if f["reproduced"])
    return row


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        return "nan" if not math.isfinite(x) else f"{x:.4g}"
    return str(x)


def write_table(rows: list[dict[str, Any]], out: Path, title: str) -> None:
    cols = ["point"] + [c for c in rows[0] if c != "point"]
    (out / "sweep.csv").write_text("\n".join([",".join(cols)] + [",".join(_fmt(r[c]) for c in cols)
                                                                 for r in rows]) + "\n")
    md = [f"# {title}", "",
          "Per point: the group-mean intervention on-time of each T session [%] and its slope over T-1…T-4 (B2), "
          "the share of subjects that reached compliance in T-1, PT − BSLN of the RMS error [deg], the mean |τ| "
          f"over the T sessions [N·m], and how many of the {len(FINDINGS)} findings of Sec. IV held "
          "(insilico_study/reproduce.py).", "",
          "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    md += ["| " + " | ".join(_fmt(r[c]) for c in cols) + " |" for r in rows]
    (out / "sweep.md").write_text("\n".join(md) + "\n")


def sensitivity_figure(rows: list[dict[str, Any]], names: list[str], out: Path) -> list[Path]:
    """Where the hierarchy reaches compliance (share of subjects in T-1) over the varied parameters:
    one panel per parameter against it, and the plane of the first two, coloured by it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    numeric = [n for n in names if all(isinstance(r[n], (int, float)) and not isinstance(r[n], bool) for r in rows)]
    reached = np.array([r["reached_compliance_T-1"] for r in rows], dtype=float)
    last_t = [lab for lab in T_LABELS if any(np.isfinite(r[f"on_time_{lab}_pct"]) for r in rows)]
    last = last_t[-1] if last_t else "T-4"
    on_last = np.array([r[f"on_time_{last}_pct"] for r in rows], dtype=float)
    panels = len(numeric) + (1 if len(numeric) >= 2 else 0)
    fig, axes = plt.subplots(1, max(panels, 1), figsize=(4.2 * max(panels, 1), 3.8), squeeze=False)
    axes = axes[0]
    for ax, name in zip(axes, numeric):
        x = np.array([r[name] for r in rows], dtype=float)
        ax.scatter(x, 100 * reached, c="tab:blue", label="reached compliance in T-1 [% of subjects]")
        ax.scatter(x, on_last, c="tab:red", marker="x", label=f"intervention on-time of {last} [%]")
        ax.set_xlabel(name)
        ax.set_ylabel("[%]")
        ax.set_ylim(-5, 105)
        ax.grid(alpha=0.3)
    if numeric:
        axes[0].legend(loc="upper center", bbox_to_anchor=(0.5, -0.22), fontsize=8, frameon=False)
    if len(numeric) >= 2:
        ax = axes[len(numeric)]
        x = np.array([r[numeric[0]] for r in rows], dtype=float)
        y = np.array([r[numeric[1]] for r in rows], dtype=float)
        sc = ax.scatter(x, y, c=100 * reached, cmap="viridis", vmin=0, vmax=100, s=60, edgecolors="k")
        fig.colorbar(sc, ax=ax, label="reached compliance in T-1 [% of subjects]")
        stuck = reached == 0
        ax.scatter(x[stuck], y[stuck], marker="x", c="tab:red", s=30, label="every subject stayed in intervention")
        ax.set_xlabel(numeric[0])
        ax.set_ylabel(numeric[1])
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.22), fontsize=8, frameon=False)
    fig.suptitle("Where the hierarchy reaches compliance")
    fig.tight_layout()
    paths = [out / "sensitivity.png", out / "sensitivity.svg"]
    for p in paths:
        fig.savefig(p, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return paths


def run_sweep(vary: list[Vary], subjects: int, seed: int, out: str | Path, profile: str = "short",
              samples: int | None = None, levels: int = 3, learner: str = "pi2aan",
              config_dir: str | Path = ROOT_CONFIG, engine: Engine | None = None, resume: bool = False,
              progress: bool = True, base: dict[str, dict] | None = None, record: str = "full",
              batch_size: int | None = None) -> list[dict[str, Any]]:
    """Run every point's study (one batch of tasks), then write the table and the figure; ``record``
    and ``batch_size`` as run_study's. Raises StudyIncomplete when a subject of any point failed."""
    out = Path(out)
    points = design(vary, samples, levels, seed)
    manifest = {"vary": [v.__dict__ for v in vary], "samples": samples, "levels": levels, "seed": seed,
                "subjects": subjects, "profile": profile, "learner": learner, "points": points}
    mf = out / "sweep.json"
    if mf.exists():
        if json.loads(mf.read_text()) != json.loads(json.dumps(manifest)):
            raise ConfigError(f"{mf}: another sweep's design is in {out}; expected the same command (use a new --out)")
        if not resume:
            raise FileExistsError(f"{mf} exists: choose an empty --out folder, or --resume")
    # every point checked (prepare_study refuses a bad one before it writes) before the design is
    # written: a refused command leaves no sweep.json to block the corrected one
    studies = [prepare_study(learner, subjects, seed, out / "points" / f"p{i:03d}", profile, config_dir,
                             point_overrides(p, base), resume, record) for i, p in enumerate(points)]
    mf.write_text(json.dumps(manifest, indent=2))
    ran = [[j.name for j in st.todo] for st in studies]
    own = engine is None
    eng = engine or make_engine(EngineSpec())
    try:
        wall = run_todo(eng, studies, progress, record, batch_size)
        summaries = [finish_study(st, eng, wall, r, figures=False, progress=False) for st, r in zip(studies, ran)]
    finally:
        if own:
            eng.close()
    windows = training_windows(config_dir, profile, base)
    rows = [{"point": f"p{i:03d}", **finding_row(p, s, windows)} for i, (p, s) in enumerate(zip(points, summaries))]
    title = (f"Sweep: {len(points)} points × {subjects} simulated subjects, seed {seed}, profile {profile}, "
             f"learner {learner}")
    write_table(rows, out, title)
    sensitivity_figure(rows, [v.name for v in vary], out)
    if progress:
        sim = sum(s["study"]["simulated_seconds"] for s in summaries)
        print(f"pi2aan-sweep: {len(points)} points, {sum(len(r) for r in ran)} subject(s) run in {wall:.0f} s "
              f"({sim / wall if wall > 0 else math.nan:.0f} x real time on {eng.workers} worker(s)); "
              f"{out / 'sweep.md'}", file=sys.stderr, flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    from gait_common.cli import ArgumentParser

    ap = ArgumentParser(prog="pi2aan-sweep", description=__doc__.split("\n")[0])
    ap.add_argument("--vary", action="append", default=[], metavar="NAME=SPEC",
                    help="a varied parameter: person.X or NODE.X (a key of the node's parameter file, e.g. "
                    "pi2aan_learner.sigma) = LO:HI, LO:HI:log or A,B,C "
                    "(repeat for several)")
    ap.add_argument("--samples", type=int, default=None,
                    help="points of a Latin hypercube over the ranges (default: a grid of --levels per range)")
    ap.add_argument("--levels", type=int, default=3, help="values per range in a grid (default 3)")
    ap.add_argument("--subjects", type=int, default=10, help="simulated subjects per point")
    ap.add_argument("--seed", type=int, default=1, help="population seed (the same subjects at every point)")
    ap.add_argument("--profile", default="short", choices=("short", "paper"), help="protocol durations")
    ap.add_argument("--learner", default="pi2aan", choices=LEARNERS,
                    help="the learner of every point")
    ap.add_argument("--config", default=str(ROOT_CONFIG), help="folder of the ROS 2 parameter files")
    ap.add_argument("--out", required=True, help="output folder (points/pNNN/ per point, sweep.csv/.md, figure)")
    add_engine_arguments(ap)
    a = ap.parse_args(argv)
    if a.subjects < 1:
        ap.error(f"--subjects must be >= 1, not {a.subjects}")
    if a.samples is not None and a.samples < 1:
        ap.error(f"--samples must be >= 1, not {a.samples}")
    check_out(ap, a.out, a)

    def body() -> None:
        vary = [parse_vary(v) for v in a.vary]
        names = [v.name for v in vary]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ConfigError(f"--vary {twice[0]}: given {names.count(twice[0])} times; expected each parameter once")
        design(vary, a.samples, a.levels, a.seed)  # a bad design is refused before any engine starts
        with make_engine(engine_spec(a)) as eng:
            run_sweep(vary, a.subjects, a.seed, a.out, a.profile, a.samples, a.levels, a.learner, a.config, eng,
                      a.resume, record=a.record, batch_size=a.batch_size)

    return run_command("pi2aan-sweep", body)


if __name__ == "__main__":
    sys.exit(main())

