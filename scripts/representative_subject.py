"""Which subject of a study is representative, as the paper's Fig. 6 shows "a representative subject".

Why: docs/study.md shows one subject's Fig. 6 next to the paper's, and the choice must not be made by
eye. The representative subject is the one closest to the group's median in what Fig. 6 shows: the
intervention on-time of T-1…T-4 and the mean J of the evaluation strides, each z-scored over the
subjects (Euclidean distance).

    .venv/bin/python scripts/representative_subject.py results/study/summary.json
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


def main(argv: list[str]) -> int:
    if len(argv) != 1 or not Path(argv[0]).is_file():
        print("representative_subject: expected one study's summary.json", file=sys.stderr)
        return 2
    summary = json.loads(Path(argv[0]).read_text())
    X = features(summary)
    for i, d in ranking(summary)[:3]:
        on = ", ".join(f"{x:.0f}" for x in X[i, :4])
        print(f"subject {i}: distance {d:.2f}; on-time {on} %; mean J {X[i, 4]:.2f} deg")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
