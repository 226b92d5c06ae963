#!/usr/bin/env python3
"""Append the goal and a verdict to the `figure | value | limit | ratio` rows of bench/run_all.sh.

The goals are the project's performance goals (the "goal" column of docs/performance.md). A row
whose figure no goal names gets "—". Reads the rows on stdin, writes
`figure | value | limit | ratio | goal | met` on stdout.

    bench/run_all.sh   (pipes every script's rows through this)
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable

Row = tuple[str, str, str, str]


def _num(text: str) -> float:
    m = re.match(r"\s*(-?[0-9.]+(?:e[-+]?\d+)?)", text)
    return float(m.group(1)) if m else float("nan")


def _of(text: str) -> float:
    """The count before " of " in values like "0 of 28000"."""
    return _num(text.split(" of ")[0])


#: (pattern on the figure, goal text, test on (value, limit, ratio) strings)
GOALS: list[tuple[str, str, Callable[[str, str, str], bool]]] = [
    (r"latency p99 @ 100 Hz", "<= 1.5 x bare and < 2 ms", lambda v, lim, r: _num(r) <= 1.5 and _num(v) < 2.0),
    (r"latency p99 @ 400 Hz", "<= 1.5 x bare", lambda v, lim, r: _num(r) <= 1.5),
    (r"missed deadlines @ 400 Hz", "0 (over 10 min)", lambda v, lim, r: _num(v) == 0.0),
    (r"^lock-step speed", ">= 20 x real time", lambda v, lim, r: _num(v) >= 20.0),
    (r"^in-process closed loop, one subject \[", ">= 2000 x", lambda v, lim, r: _num(v) >= 2000.0),
    (r"^pi2aan-study", ">= 2000 x", lambda v, lim, r: _num(v) >= 2000.0),
    # the study's goal: "in well under a minute", read as at least 15 % under (<= 51 s)
    (r"^paper protocol \(Sec\. III-C.*\[wall s\]", "well under 60 s (<= 51 s)", lambda v, lim, r: _num(v) <= 51.0),
    (r"^paper protocol, \d+ subjects \[simulated", ">= 2000 x", lambda v, lim, r: _num(v) >= 2000.0),
    (r"^analysis / rosbags raw read", ">= 50 % of the raw read rate (time <= 2 x)", lambda v, lim, r: _num(v) <= 2.0),
    (r"^messages lost, 7 x 400 Hz", "0", lambda v, lim, r: _of(v) == 0.0),
    (r"^study on Dask \(LocalCluster\) vs local processes", "<= 1.10 x local", lambda v, lim, r: _num(r) <= 1.10),
    (r"^study throughput on", ">= 2000 x", lambda v, lim, r: _num(v) >= 2000.0),
    (r"^view's cost to latency p99", "within the run's noise", lambda v, lim, r: _num(v) <= _num(lim)),
]


def judge(row: Row) -> tuple[str, str]:
    figure, value, limit, ratio = row
    for pattern, goal, ok in GOALS:
        if re.search(pattern, figure):
            return goal, ("yes" if ok(value, limit, ratio) else "NO")
    return "—", ""


def main() -> int:
    for line in sys.stdin:
        parts = [p.strip() for p in line.rstrip("\n").split(" | ")]
        if len(parts) < 4:
            print(line.rstrip("\n"))
            continue
        if parts[0] == "figure":  # a script's own header row: run_all.sh prints the table's
            continue
        row = (parts[0], parts[1], parts[2], parts[3])
        goal, met = judge(row)
        print(" | ".join([*row, goal, met]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
