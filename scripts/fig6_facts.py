"""What docs/study.md says of Fig. 6, from a study's summary.json, so that none of it is read by eye.

1. Which subject is representative, as the paper's Fig. 6 shows "a representative subject": the one
   closest to the group's median in what Fig. 6 shows, the intervention on-time of T-1…T-4 and the
   mean J of the evaluation strides, each z-scored over the subjects (Euclidean distance).
2. Whether g falls in compliance, as the paper's Fig. 6(a) shows ("swiftly decreased impedance
   magnitudes immediately following the onset of each compliance period"): over every compliance
   period of at least 10 evaluation strides, the mean of g(φ_1…φ_P) at its first and at its last
   evaluation stride.

    .venv/bin/python scripts/fig6_facts.py results/study/summary.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

T_LABELS = ("T-1", "T-2", "T-3", "T-4")


def features(summary: dict) -> np.ndarray:
    """Per subject: on-time of T-1…T-4 [%] and the mean J of its evaluation strides [deg]."""
    rows = []
    for s in summary["subjects"]:
        J = [e["J_deg"] for e in s["evaluation_strides"] if e.get("J_deg") is not None]
        rows.append([s["intervention_on_time_pct"].get(k, 100.0) for k in T_LABELS] + [float(np.mean(J))])
    return np.asarray(rows)


def ranking(summary: dict) -> list[tuple[int, float]]:
    """(subject, distance to the median) from the most representative on."""
    X = features(summary)
    z = (X - np.median(X, axis=0)) / np.where(X.std(axis=0) > 0, X.std(axis=0), 1.0)
    dist = np.sqrt((z ** 2).sum(axis=1))
    return [(int(i), float(dist[i])) for i in np.argsort(dist, kind="stable")]


def compliance_g_changes(summary: dict, min_strides: int = 10) -> list[float]:
    """Per compliance period of at least ``min_strides`` evaluation strides: mean g at its end minus
    at its start [1/deg]."""
    out = []
    for s in summary["subjects"]:
        periods: list[tuple[str, list[dict]]] = []
        for e in s["evaluation_strides"]:
            if not periods or e["mode"] != periods[-1][0]:
                periods.append((e["mode"], []))
            periods[-1][1].append(e)
        out += [float(np.mean(es[-1]["g_centers"]) - np.mean(es[0]["g_centers"]))
                for mode, es in periods if mode == "compliance" and len(es) >= min_strides]
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 1 or not Path(argv[0]).is_file():
        print("fig6_facts: expected one study's summary.json", file=sys.stderr)
        return 2
    summary = json.loads(Path(argv[0]).read_text())
    X = features(summary)
    for i, d in ranking(summary)[:3]:
        on = ", ".join(f"{x:.0f}" for x in X[i, :4])
        print(f"subject {i}: distance {d:.2f}; on-time {on} %; mean J {X[i, 4]:.2f} deg")
    ch = compliance_g_changes(summary)
    if ch:
        fell = sum(1 for x in ch if x < 0)
        print(f"compliance periods of >= 10 evaluation strides: {len(ch)}; mean g fell in {fell}, rose in "
              f"{len(ch) - fell}; median change {np.median(ch):+.3f} /deg")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
