"""summary.json, report and figures of analysed sessions; the pi2aan-analyze command."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from session_bag.layout import BagError
from session_bag.reader import DamagedBagError, UnsupportedStorageError

from .session_data import load_session
from .statistics import GroupResult, SessionResult, analyse_session, group_statistics


# ---- output -------------------------------------------------------------------------------
def json_safe(x: Any) -> Any:
    """Plain JSON values: NaN and infinities as null, numpy scalars as Python numbers, keys as text."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {str(k): json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if isinstance(x, np.generic):
        return json_safe(x.item())
    return x


def _session_block(r: SessionResult) -> dict[str, Any]:
    return {
        lab: {
            "rms_error_deg": b.rms_error_deg,
            "rms_error_latter_half_deg": b.rms_latter_deg,
            "strides": b.errors.n,
            "window_s": list(b.window),
        }
        for lab, b in r.bouts.items()
    }


def summary_dict(results: Sequence[SessionResult], group: GroupResult) -> dict[str, Any]:
    """The content of summary.json; ``sessions``, ``intervention_on_time_pct`` and
    ``g_centers_max_intervention`` are a contract for outside checks."""
    rep = results[0]
    if len(results) == 1:
        sessions = _session_block(rep)
    else:
        sessions = {
            lab: {
                "rms_error_deg": group.rms_mean[lab],
                "rms_error_se_deg": group.rms_se[lab],
                "rms_error_latter_half_deg": float(
                    np.nanmean([r.bouts[lab].rms_latter_deg for r in results if lab in r.bouts])
                ),
                "strides": int(sum(r.bouts[lab].errors.n for r in results if lab in r.bouts)),
            }
            for lab in group.labels
        }
    return json_safe({
        "bags": [str(r.path) for r in results],
        "n_subjects": len(results),
        "metrics": {
            "rms_error_deg": "mean over the strides of a bout's analysis window of the per-stride RMS of "
            "theta_d - theta_m over the whole gait cycle (Sec. III-E), degrees",
            "rms_error_latter_half_deg": (
                "the same over the latter half of the cycle (phi >= pi), what J of (13) measures"
            ),
            "sessions": "one bag: that subject; several bags: the group mean (and SE) over subjects",
            "intervention_on_time_pct": "share of each T bout in intervention mode; several bags: group mean",
            "g_centers_max_intervention": "g(phi_1..phi_P) of the stiffest landscape (largest max g) published in "
            "intervention mode in each T session, of the first (representative) bag",
        },
        "sessions": sessions,
        "intervention_on_time_pct": group.on_time_mean,
        "g_centers_max_intervention": rep.g_max_intervention,
        "g_centers_mean_intervention": group.g_mean,
        "regression": {"B1_g_latter_half_per_session": group.B1, "B2_on_time_pct_per_session": group.B2},
        "t_tests_pt_vs_bsln": group.t_tests,
        "subjects": [
            {
                "bag": str(r.path),
                "profile": r.profile,
                "sessions": _session_block(r),
                "intervention_on_time_pct": r.on_time_pct,
                "g_centers_max_intervention": r.g_max_intervention,
                "evaluation_strides": [
                    {"t": t, "J_deg": J, "mode": m, "g_centers": [float(x) for x in g]} for t, J, g, m in r.evaluations
                ],
                "dropped_messages": r.dropped,
                "complete": r.complete,
                "missing_bouts": r.missing_bouts,
                "truncated_bouts": r.truncated_bouts,
                "stopped": r.stopped,
            }
            for r in results
        ],
        "complete": all(r.complete for r in results),
    })


def analyse(bags: Sequence[str | Path], out: str | Path, figures: bool = True,
            skip_damaged: bool = False) -> dict[str, Any]:
    """Analyse bags into ``out`` (summary.json, report.md, figures); returns the summary.

    A damaged bag raises DamagedBagError before anything is written; with ``skip_damaged`` its
    damaged chunks are left out, and summary.json's ``skipped_damaged_chunks`` lists them. A bag
    pi2aan-bag-recover repaired is analysed as it is, and ``repaired_bags`` says what it lost."""
    sessions = [load_session(b, skip_damaged=skip_damaged) for b in bags]
    extra: dict[str, Any] = {}
    if skip_damaged:
        extra["skipped_damaged_chunks"] = [line for s in sessions for line in s.skipped]
    repaired = {str(s.path): s.repaired for s in sessions if s.repaired}
    if repaired:  # analysed whole, but what recover left out is not in the bag: say so
        extra["repaired_bags"] = repaired
    return write_results([analyse_session(s) for s in sessions], out, figures, extra=extra)


def write_results(results: Sequence[SessionResult], out: str | Path, figures: bool = True,
                  extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """Group statistics, summary.json, report.md and the figures of sessions analysed already
    (the study analyses each subject's bag in the worker that wrote it); ``extra``: more keys of
    summary.json."""
    out = Path(out)
    results = list(results)
    group = group_statistics(results)
    summary = summary_dict(results, group)
    summary.update(extra or {})
    out.mkdir(parents=True, exist_ok=True)
    names: list[str] = []
    if figures:
        from .figures import fig6, fig7

        names = [p.name for p in (fig6(results[0], out), fig7(results, group, out))]
    summary["figures"] = names
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False))
    from .report import write_report

    write_report(results, group, summary, out / "report.md")
    return summary


def main(argv: list[str] | None = None) -> int:
    from gait_common.cli import ArgumentParser, Failed, run_main, writable_folder
    from gait_common.config import ConfigError

    ap = ArgumentParser(
        prog="pi2aan-analyze",
        description="Analyse recorded PI²-AAN sessions (one bag per subject): RMS errors per walking bout, "
        "J, g and modes over the T sessions, intervention on-time, regression slopes B1/B2, t-tests of PT "
        "against BSLN; writes DIR/summary.json, DIR/report.md and the figures of Fig. 6 and Fig. 7.",
    )
    ap.add_argument("bags", nargs="+", metavar="BAG", help="rosbag2 bag directory of one session")
    ap.add_argument("--out", required=True, metavar="DIR", help="output directory")
    ap.add_argument("--no-figures", action="store_true", help="skip the figures (PNG and SVG)")
    ap.add_argument("--skip-damaged", action="store_true",
                    help="analyse a bag with damaged chunks without them (each skipped chunk is named on stderr "
                    "and in summary.json); without it a damaged bag is an error (exit 1)")
    args = ap.parse_args(argv)

    def body() -> int:  # docs/cli.md: a damaged bag or a partial session fails (1); a path that is no bag is 2
        seen: dict[Path, str] = {}
        for b in args.bags:  # one bag is one subject: the same bag twice would count it twice
            key = Path(b).resolve()
            if key in seen:
                raise ConfigError(f"{b}: the same bag as {seen[key]}; expected each subject's bag once")
            seen[key] = b
        writable_folder(args.out, "--out")
        try:
            summary = analyse(args.bags, args.out, figures=not args.no_figures, skip_damaged=args.skip_damaged)
        except UnsupportedStorageError as exc:
            raise ConfigError(str(exc)) from None
        except DamagedBagError as exc:
            raise Failed(str(exc) + (" (or analyse with --skip-damaged)" if exc.skippable else "")) from None
        except BagError as exc:
            raise ConfigError(str(exc)) from None
        except OSError as exc:
            raise ConfigError(f"{exc.filename or args.out}: {exc.strerror or exc}") from None
        for line in summary.get("skipped_damaged_chunks", []):
            print(f"pi2aan-analyze: skipped damaged {line}", file=sys.stderr)
        for bag, note in summary.get("repaired_bags", {}).items():
            print(f"pi2aan-analyze: note: {bag} was repaired by pi2aan-bag-recover ({note})", file=sys.stderr)
        print(f"{len(args.bags)} bag(s) analysed; wrote {Path(args.out) / 'summary.json'}, "
              f"{', '.join(['report.md', *summary['figures']])}")
        partial = [s for s in summary["subjects"] if not s["complete"]]
        for s in partial:
            what = "; ".join(x for x in (
                f"bouts missing: {', '.join(s['missing_bouts'])}" if s["missing_bouts"] else "",
                f"cut short: {', '.join(s['truncated_bouts'])}" if s["truncated_bouts"] else "",
                f"session manager: {s['stopped']}" if s["stopped"] else "") if x)
            print(f"pi2aan-analyze: {s['bag']}: partial session ({what}); expected the whole protocol "
                  "(the results cover only what was recorded)", file=sys.stderr)
        return 1 if partial else 0

    return run_main("pi2aan-analyze", body)


if __name__ == "__main__":
    sys.exit(main())
