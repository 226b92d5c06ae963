"""What J is made of in T-4, subject by subject (docs/study.md, "Compliance for most of T-4").

Per subject of a ``scripts/pi2_anatomy.py record`` recording: the T-4 on-time, the mean J of its T-4
evaluation strides in each mode, the J of the session's mean time-normalised stride in each mode (what
the person has not learned; the scatter averages out), and the same subject frozen at perfect knowledge
(``insilico_study.decomposition --json``, hybrid phase, stride frame): its mean J per stride and the share
b of its 4-stride means below β_l, the rate at which a perfect learner would enter compliance.

    .venv/bin/python scripts/t4_subjects.py /tmp/anatomy_seed1.npz /tmp/decomp_seed1.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from pi2_anatomy import j_of_curve, load, on_time  # noqa: E402


def _mode_curves(s: dict[str, np.ndarray], bout: str, mode: str) -> np.ndarray:
    """The time-normalised error curves of ``bout`` whose stride ran in ``mode`` (by the nearest stride)."""
    sel = s["s_bout"] == bout
    t, modes = s["s_t"][sel], s["s_mode"][sel]
    cur = (s["c_bout"] == bout)
    idx = np.clip(np.searchsorted(t, s["c_t"][cur]), 0, max(t.size - 1, 0))
    return s["c_err"][cur][modes[idx] == mode] if t.size else np.zeros((0, s["c_err"].shape[1]))


def rows(subjects: list[dict[str, np.ndarray]], frozen: dict, bout: str = "T-4") -> list[str]:
    beta_l = float(subjects[0]["meta"][1])
    out = ["| subject | on-time | mean J, compliance / intervention | J of the mean stride, compliance / intervention "
           "| frozen perfect learner: mean J | its b (4-means < β_l) |", "|---|---|---|---|---|---|"]
    for i, s in enumerate(subjects):
        sel = (s["s_bout"] == bout) & ~np.isnan(s["s_J"])
        cells = []
        for mode in ("compliance", "intervention"):
            j = s["s_J"][sel & (s["s_mode"] == mode)]
            c = _mode_curves(s, bout, mode)
            cells.append((f"{j.mean():.2f}" if j.size else "—",
                          f"{j_of_curve(c.mean(axis=0), float(s['meta'][0])):.2f}" if len(c) else "—"))
        fj = np.asarray(frozen["hybrid"]["stride"][i]) if i < len(frozen["hybrid"]["stride"]) else np.zeros(0)
        blocks = fj[: fj.size // 4 * 4].reshape(-1, 4).mean(axis=1)
        fb = f"{np.mean(blocks < beta_l):.3f}" if blocks.size else "—"
        fm = f"{fj.mean():.2f}" if fj.size else "—"
        out.append(f"| {i} | {on_time(s, bout):.0f} % | {cells[0][0]} / {cells[1][0]} | {cells[0][1]} / {cells[1][1]} "
                   f"| {fm} | {fb} |")
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 2 or not all(Path(p).is_file() for p in argv):
        print("t4_subjects: expected a pi2_anatomy recording (.npz) and a decomposition --json file", file=sys.stderr)
        return 2
    print("\n".join(rows(load(argv[0]), json.loads(Path(argv[1]).read_text())["frozen"])))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
