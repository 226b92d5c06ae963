"""What-if re-learning: drive a learner offline over a recorded session's strides with other
parameters, and compare the landscapes it would have produced.

Honest about what it is: the learner is driven stride by stride with the per-segment RMS raw
errors the person actually produced (segmented here by heel strike from the bag), exactly as the
online learner is driven (``reset()`` at the start of each T bout, ``step(errors, valid)`` per
stride). What it cannot know is the person's response to the changed assistance: the recorded
errors were produced under the recorded landscapes, so a variant that would have assisted more
or less would in reality have met different errors. The comparison shows how the learner's
parameters shape its answer to the same error sequence, not the training outcome they would have
had. The variant ``as recorded`` (the parameter file as given) is the reference; it reproduces
the online run only approximately (the online learner segments strides by the estimated phase of
``/gait/phase``, not by heel strike, and its noise draws depend on the same stride sequence).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from session_bag.layout import BagError
from session_bag.reader import UnsupportedStorageError

from .session_data import load_session
from .statistics import analyse_session
from .strides import stride_segment_errors, target_for
from .summary import json_safe

__all__ = ["WhatIfRun", "relearn", "whatif", "main"]

LIMITS = (
    "The what-if learner sees the errors the person produced under the RECORDED assistance; it "
    "cannot know how the person would have responded to the assistance the variant would have "
    "given (more or less guidance, other slacking or learning). Its landscapes answer 'what would "
    "this learner have made of the same error sequence', not 'what would the training have achieved'."
)


@dataclass
class WhatIfRun:
    """One variant's offline run: per T bout the landscapes after each update and the J trace."""

    name: str
    changes: dict[str, Any]
    g: dict[str, list[list[float]]]  # per T: g(φ_1…φ_P) after each update, in order
    modes: dict[str, list[str]]  # per T: mode after each update
    J: dict[str, list[float]]
    on_time_pct: dict[str, float]  # share of the T bout's valid strides in intervention
    g_max_intervention: dict[str, list[float]]
    strides: dict[str, int]


def relearn(data, cfg, seed: int, name: str = "", changes: dict[str, Any] | None = None) -> WhatIfRun:
    """Drive ``make_learner(cfg, seed)`` over every stride of each T bout of ``data``."""
    from pi2aan_controller.registry import make_learner

    learner = make_learner(cfg, seed)
    run = WhatIfRun(name, dict(changes or {}), {}, {}, {}, {}, {}, {})
    for b in data.plan.bouts:
        if not b.label.startswith("T-"):
            continue
        starts, valid, errs = stride_segment_errors(
            data.t, data.theta, data.heel_strikes, target_for(data, b), b.start, b.end, cfg.N
        )
        out = learner.reset()
        gs, modes, Js = [], [], []
        on = total = 0
        best: list[float] | None = None
        for e, ok in zip(errs, valid):
            mode_before = out.mode
            out = learner.step(e, bool(ok))
            if ok:
                total += 1
                on += mode_before == "intervention"
            if out.updated:
                g = [float(x) for x in learner.g_centers()]
                gs.append(g)
                modes.append(out.mode)
                if mode_before == "intervention" and (best is None or max(g) > max(best)):
                    best = g
            if out.J is not None:
                Js.append(float(out.J))
        run.g[b.label], run.modes[b.label], run.J[b.label] = gs, modes, Js
        run.on_time_pct[b.label] = 100.0 * on / total if total else float("nan")
        run.strides[b.label] = int(total)
        if best is not None:
            run.g_max_intervention[b.label] = best
    return run


def _parse_changes(text: str) -> dict[str, Any]:
    """NAME=VALUE[,NAME=VALUE...] of learner parameters; an unknown name or a bad value raises
    ConfigError naming it (before any bag is read)."""
    from gait_common.config import ConfigError
    from pi2aan_controller.config import PI2AANConfig

    known = PI2AANConfig.describe()
    out: dict[str, Any] = {}
    for item in [x for x in text.split(",") if x.strip()]:
        if "=" not in item:
            raise ConfigError(f"--set {text}: expected NAME=VALUE[,NAME=VALUE...]")
        k, v = item.split("=", 1)
        k = k.strip()
        if k not in known:
            raise ConfigError(f"--set {text}: unknown learner parameter '{k}'; expected one of {', '.join(known)}")
        try:
            out[k] = yaml.safe_load(v)
        except yaml.YAMLError:
            raise ConfigError(f"--set {text}: '{k}' = {v!r} is not a value") from None
    return out


def whatif(bag: str | Path, variants: Sequence[dict[str, Any]], params_file: str | Path | None, seed: int | None,
           out: str | Path) -> dict[str, Any]:
    """Run the recorded configuration and each variant over the bag; write whatif.json/.md/.png."""
    from gait_common.config import ConfigError
    from pi2aan_controller.config import PI2AANConfig

    base = PI2AANConfig.from_params_file(params_file, "pi2aan_learner") if params_file else PI2AANConfig()
    seed = base.seed if seed is None else seed
    configs = []  # every variant checked before the bag is read
    for ch in variants:
        try:
            configs.append((ch, base.replace(**ch)))
        except (ConfigError, TypeError) as exc:
            text = ",".join(f"{k}={v}" for k, v in ch.items())
            raise ConfigError(f"--set {text}: {exc}") from None
    data = load_session(bag)
    recorded = analyse_session(data)
    runs = [relearn(data, base, seed, "as recorded", {})]
    for ch, cfg in configs:
        runs.append(relearn(data, cfg, seed, ", ".join(f"{k}={v}" for k, v in ch.items()), ch))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    result = json_safe({
        "bag": str(bag),
        "seed": seed,
        "limits": LIMITS,
        "recorded": {"intervention_on_time_pct": recorded.on_time_pct,
                     "g_centers_max_intervention": recorded.g_max_intervention,
                     "complete": recorded.complete, "missing_bouts": recorded.missing_bouts,
                     "truncated_bouts": recorded.truncated_bouts, "stopped": recorded.stopped,
                     "partial": recorded.partial_text(),
                     **({"repaired": data.repaired} if data.repaired else {})},
        "runs": [
            {"name": r.name, "changes": r.changes, "intervention_on_time_pct": r.on_time_pct,
             "g_centers_max_intervention": r.g_max_intervention, "strides": r.strides,
             "updates": {k: len(v) for k, v in r.g.items()}, "J": r.J}
            for r in runs
        ],
    })
    (out / "whatif.json").write_text(json.dumps(result, indent=2, allow_nan=False))
    _figure(runs, recorded, out / "whatif.png")
    lines = ["# What-if re-learning", "", f"Bag `{bag}`, learner seed {seed}.", "",
             f"**What it cannot know.** {LIMITS}", "",
             "| variant | " + " | ".join(f"{lab} on-time [%] / max g" for lab in sorted(recorded.on_time_pct)) + " |",
             "|---|" + "---|" * len(recorded.on_time_pct)]
    rec_cells = [f"{recorded.on_time_pct[lab]:.0f} / {max(recorded.g_max_intervention.get(lab, [float('nan')])):.3f}"
                 for lab in sorted(recorded.on_time_pct)]
    lines.append("| recorded (online) | " + " | ".join(rec_cells) + " |")
    for r in runs:
        cells = [f"{r.on_time_pct.get(lab, float('nan')):.0f} / "
                 f"{max(r.g_max_intervention.get(lab, [float('nan')])):.3f}"
                 for lab in sorted(recorded.on_time_pct)]
        lines.append(f"| {r.name} | " + " | ".join(cells) + " |")
    lines += ["", "![whatif.png](whatif.png)", ""]
    (out / "whatif.md").write_text("\n".join(lines))
    return result


def _figure(runs: Sequence[WhatIfRun], recorded, path: Path) -> None:
    from .figures import pyplot

    plt = pyplot()
    labels = sorted(recorded.t_bouts)
    fig, axes = plt.subplots(1, max(1, len(labels)), figsize=(3.2 * max(1, len(labels)), 3.4), sharey=True,
                             squeeze=False)
    for ax, lab in zip(axes[0], labels):
        g = recorded.g_max_intervention.get(lab)
        if g:
            ax.plot(np.arange(1, len(g) + 1), g, "k-", lw=2, label="recorded")
        for r in runs:
            g = r.g_max_intervention.get(lab)
            if g:
                ax.plot(np.arange(1, len(g) + 1), g, ".-", label=r.name)
        ax.set_title(f"stiffest intervention landscape, {lab}", fontsize=8)
        ax.set_xlabel("kernel i")
    axes[0][0].set_ylabel("g(φ_i) [1/deg]")
    axes[0][-1].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    from gait_common.cli import ArgumentParser, Failed, run_main

    ap = ArgumentParser(
        prog="pi2aan-whatif",
        description="Re-run the learner offline over a recorded session's strides with other parameters and "
        "compare the landscapes it would have produced. " + LIMITS,
    )
    ap.add_argument("bag", metavar="BAG", help="rosbag2 bag directory of one recorded session")
    ap.add_argument("--out", required=True, metavar="DIR", help="output directory (whatif.json, .md, .png)")
    ap.add_argument("--params-file", default=None, help="the learner's parameter file of the session (pi2aan_learner:)")
    ap.add_argument("--seed", type=int, default=None, help="learner seed (default: the file's)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE[,NAME=VALUE]",
                    help="one variant (repeat for several), e.g. --set sigma=0.06 --set K=8,M=2")
    args = ap.parse_args(argv)

    def body() -> None:
        from gait_common.cli import writable_folder

        variants = [_parse_changes(s) for s in args.set]
        writable_folder(args.out, "--out")
        if not Path(args.bag).is_dir():
            from gait_common.config import ConfigError

            raise ConfigError(f"{args.bag}: no such bag directory; expected a rosbag2 bag (metadata.yaml + .mcap)")
        try:
            result = whatif(args.bag, variants, args.params_file, args.seed, args.out)
        except UnsupportedStorageError as exc:
            from gait_common.config import ConfigError

            raise ConfigError(str(exc)) from None
        except BagError as exc:
            raise Failed(str(exc)) from None
        print(f"{len(result['runs'])} run(s) over {args.bag}; "
              f"wrote {Path(args.out) / 'whatif.json'}, whatif.md, whatif.png")
        rec = result["recorded"]
        if not rec["complete"]:  # the re-learning covers what was recorded: say what was not (docs/cli.md)
            repaired = f"; repaired by pi2aan-bag-recover: {rec['repaired']}" if rec.get("repaired") else ""
            what = rec["partial"] + repaired
            raise Failed(f"{args.bag}: partial session ({what}); expected the whole protocol (the re-learning "
                         "covers only what was recorded)")
        if rec.get("repaired"):
            print(f"pi2aan-whatif: note: {args.bag} was repaired by pi2aan-bag-recover ({rec['repaired']})",
                  file=sys.stderr)

    return run_main("pi2aan-whatif", body)


if __name__ == "__main__":
    sys.exit(main())
