"""A short Markdown report of the analysis (what summary.json holds, for people)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["write_report"]


def _f(x: Any, digits: int = 2) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    if isinstance(x, float):
        return f"{x:.{digits}f}" if abs(x) >= 10 ** -digits or x == 0 else f"{x:.2e}"
    return str(x)


def write_report(results: Sequence, group, summary: dict, path: Path) -> Path:
    lines = [
        "# PI²-AAN session analysis",
        "",
        f"Bags: {', '.join(f'`{b}`' for b in summary['bags'])} "
        f"({len(results)} subject{'s' if len(results) != 1 else ''}).",
        "",
        *[f"**Partial session** `{r.path}`: {r.partial_text()}. The tables cover only what was recorded."
          for r in results if not r.complete],
        *([""] if any(not r.complete for r in results) else []),
        *[f"**Repaired by pi2aan-bag-recover** `{bag}`: {note}"
          for bag, note in summary.get("repaired_bags", {}).items()],
        *([""] if summary.get("repaired_bags") else []),
        "RMS error = mean over the strides of a bout's analysis window (the plan's `analysis_start`…`end`: "
        "last 9 of 10 min of T, last minute of BSLN/PT, scaled to the profile) of each stride's RMS of "
        "θ_d − θ_m, strides segmented by heel strike and time-normalised to the target's samples. "
        "*whole* = over the whole cycle (the paper's Fig. 7b metric); *latter* = over φ ≥ π (what J of (13) measures).",
        "",
        "| bout | RMS whole [deg] | SE | RMS latter [deg] | strides |",
        "|---|---|---|---|---|",
    ]
    for lab in group.labels:
        s = summary["sessions"].get(lab, {})
        lines.append(
            f"| {lab} | {_f(s.get('rms_error_deg'))} | {_f(group.rms_se.get(lab))} | "
            f"{_f(s.get('rms_error_latter_half_deg'))} | {s.get('strides', 0)} |"
        )
    lines += ["", "## Assistance over the training sessions", "",
              "| session | intervention on-time [%] | max g of the stiffest intervention landscape (first bag) |",
              "|---|---|---|"]
    for lab, pct in summary["intervention_on_time_pct"].items():
        g = summary["g_centers_max_intervention"].get(lab)
        lines.append(f"| {lab} | {_f(pct, 1)} | {_f(max(g), 3) if g else '–'} |")
    b1, b2 = group.B1, group.B2
    lines += [
        "",
        f"Regression over T-1…T-4 (Fig. 7a): B1 = {_f(b1['slope'], 4)} (1/deg per session, mean of the "
        f"latter-half g(φ_i) in intervention; p = {_f(b1['p'], 4)}), B2 = {_f(b2['slope'], 2)} "
        f"(% on-time per session; p = {_f(b2['p'], 4)}).",
        "",
        "## Retention: PT against BSLN (one-sample t-tests, Bonferroni-corrected)",
        "",
        "| bout | mean difference [deg] | t | p | p (Bonferroni) | n | test |",
        "|---|---|---|---|---|---|---|",
    ]
    for lab, tt in group.t_tests.items():
        lines.append(
            f"| {lab} | {_f(tt['mean_diff_deg'])} | {_f(tt['t'])} | {_f(tt['p'], 4)} | {_f(tt['p_bonferroni'], 4)} "
            f"| {tt['n']} | {tt['test']} |"
        )
    dropped = {k: v for r in results for k, v in r.dropped.items()}
    if dropped:
        lines += ["", f"Malformed messages dropped: {dropped}."]
    if summary.get("figures"):
        lines += ["", "## Figures", ""] + [f"![{name}]({name})" for name in summary["figures"]]
    lines.append("")
    Path(path).write_text("\n".join(lines))
    return Path(path)
