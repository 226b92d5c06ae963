"""A session kept as per-stride arrays instead of a bag: what the analysis needs, nothing per sample.

A :class:`StrideRecord` holds a session's plan, target, landscapes, epoch costs, modes and states
(the learner's and the session manager's messages, as the bag reader returns them), and, for every
interval between consecutive heel strikes, its start, end and RMS errors against the target
(:func:`~session_analysis.strides.stride_rms`, computed from the samples the bag would hold), plus
the seconds each walking bout's samples cover and the last sample's stamp. :func:`analyse_record`
gives the same :class:`~session_analysis.statistics.SessionResult` as ``analyse_session`` of the
session's bag (the same selection of strides per bout window, :func:`select_strides`, and the same
rest, :func:`session_result`), hence the same summary.json (tests/insilico_study/test_stride_record.py).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gait_common.plan import Bout, Plan

from .statistics import END_TOLERANCE_S, SessionResult, session_result
from .strides import StrideErrors, select_strides

__all__ = ["StrideRecord", "analyse_record", "RECORD_FORMAT"]

RECORD_FORMAT = "pi2aan-stride-record/1"


@dataclass
class StrideRecord:
    """One session as the analysis needs it (times in s as the bag reader reads stamps, angles in rad)."""

    path: Path
    plan: Plan
    targets: list[tuple[float, np.ndarray]]
    hs_start: np.ndarray        # each interval between consecutive heel strikes: its first and second
    hs_end: np.ndarray
    rms_full: np.ndarray        # deg; NaN: fewer than 4 samples
    rms_latter: np.ndarray
    complete: np.ndarray        # False: its samples were not kept (an interval across a rest)
    t_last: float
    recorded: dict[str, float]  # walking bout -> seconds its samples cover (statistics.recorded_s)
    landscapes: list[tuple[float, np.ndarray, np.ndarray]] = field(default_factory=list)
    costs: list[tuple[float, float]] = field(default_factory=list)
    modes: list[tuple[float, str]] = field(default_factory=list)
    states: list[tuple[float, str]] = field(default_factory=list)
    dropped: dict[str, int] = field(default_factory=dict)

    def save(self, path: str | Path) -> Path:
        """``<path>.npz``: the arrays, and the rest as JSON (no pickle: it cannot run code)."""
        meta = {"format": RECORD_FORMAT, "path": str(self.path), "plan": self.plan.to_json(),
                "t_last": self.t_last, "recorded": self.recorded, "modes": self.modes, "states": self.states,
                "costs": self.costs, "dropped": self.dropped, "target_t": [t for t, _ in self.targets],
                "landscape_t": [t for t, _, _ in self.landscapes]}
        out = Path(path).with_suffix(".npz")
        np.savez(out, meta=np.array(json.dumps(meta)), hs_start=self.hs_start, hs_end=self.hs_end,
                 rms_full=self.rms_full, rms_latter=self.rms_latter, complete=self.complete,
                 targets=np.array([a for _, a in self.targets]),
                 landscape_w=np.array([w for _, w, _ in self.landscapes]),
                 landscape_g=np.array([g for _, _, g in self.landscapes]))
        return out

    @classmethod
    def load(cls, path: str | Path) -> StrideRecord:
        """A saved record; anything else is a ValueError naming the file."""
        try:
            with np.load(Path(path), allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                if meta.get("format") != RECORD_FORMAT:
                    raise ValueError(f"format is not {RECORD_FORMAT!r}")
                a = {k: z[k] for k in z.files if k != "meta"}
        except (OSError, KeyError, ValueError) as exc:
            raise ValueError(f"{path}: not a stride record ({exc})") from None
        return cls(Path(meta["path"]), Plan.from_json(meta["plan"]), list(zip(meta["target_t"], a["targets"])),
                   a["hs_start"], a["hs_end"], a["rms_full"], a["rms_latter"], a["complete"], meta["t_last"],
                   meta["recorded"], list(zip(meta["landscape_t"], a["landscape_w"], a["landscape_g"])),
                   [tuple(c) for c in meta["costs"]], [tuple(m) for m in meta["modes"]],
                   [tuple(s) for s in meta["states"]], meta["dropped"])


def analyse_record(rec: StrideRecord) -> SessionResult:
    """analyse_session's result for the session the record was made from."""
    missing = [b.label for b in rec.plan.bouts if b.walking and rec.recorded.get(b.label, 0.0) < END_TOLERANCE_S]

    def errors(b: Bout, a0: float) -> StrideErrors:
        inside = (rec.hs_start >= a0) & (rec.hs_end < b.end)
        if not rec.complete[inside].all():
            raise ValueError(f"{rec.path}: a stride of {b.label}'s window was not kept; expected every one")
        return select_strides(rec.hs_start, rec.hs_end, rec.rms_full, rec.rms_latter, a0, b.end)

    return session_result(rec, errors, rec.t_last, missing)
