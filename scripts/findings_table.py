"""The findings of Sec. IV (insilico_study.reproduce.findings) for one or more studies, one column each.

For the same configuration run on several population seeds (docs/study.md, the findings per seed):

    .venv/bin/python scripts/findings_table.py seed1=results/s1/summary.json seed2=results/s2/summary.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from insilico_study.reproduce import FINDINGS, findings, training_windows
from insilico_study.study import ROOT_CONFIG


def table(columns: list[tuple[str, dict]], profile: str = "paper") -> str:
    """Markdown: a row per finding, a column per (name, summary)."""
    windows = training_windows(ROOT_CONFIG, profile)
    found = [findings(summary, windows) for _, summary in columns]
    rows = ["| finding (Sec. IV) | " + " | ".join(name for name, _ in columns) + " |",
            "|---|" + "---|" * len(columns)]
    for f in FINDINGS:
        cells = [("✓ " if x[f]["reproduced"] else "✗ ") + x[f]["value"] for x in found]
        rows.append(f"| {f} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def main(argv: list[str]) -> int:
    columns = []
    for arg in argv:
        name, _, path = arg.rpartition("=")
        if not path or not Path(path).is_file():
            print(f"findings_table: {arg}: expected NAME=SUMMARY with SUMMARY a study's summary.json", file=sys.stderr)
            return 2
        columns.append((name or path, json.loads(Path(path).read_text())))
    if not columns:
        print("findings_table: expected at least one NAME=SUMMARY", file=sys.stderr)
        return 2
    print(table(columns))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
