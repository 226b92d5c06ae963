"""One session's results per bout, and the group statistics of Fig. 7 (regressions, t-tests)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gait_common.plan import Bout

from .session_data import SessionData
from .strides import StrideErrors, mode_at, on_time_fraction, stride_errors, target_for

T_LABELS = ("T-1", "T-2", "T-3", "T-4")


# ---- one session --------------------------------------------------------------------------
@dataclass
class BoutResult:
    label: str
    window: tuple[float, float]
    errors: StrideErrors

    @property
    def rms_error_deg(self) -> float:
        return float(np.mean(self.errors.rms_full)) if self.errors.n else float("nan")

    @property
    def rms_latter_deg(self) -> float:
        return float(np.mean(self.errors.rms_latter)) if self.errors.n else float("nan")


@dataclass
class SessionResult:
    path: Path
    profile: str
    bouts: dict[str, BoutResult]
    evaluations: list[tuple[float, float, np.ndarray, str]]  # (t, J, g of the stride, mode)
    on_time_pct: dict[str, float]
    g_max_intervention: dict[str, list[float]]
    g_mean_intervention: dict[str, list[float]]  # per T: mean g over evaluation strides in intervention
    t_bouts: dict[str, tuple[float, float]]
    modes: list[tuple[float, str]]
    dropped: dict[str, int]
    #: walking bouts of the plan the recording does not reach / ends inside (a partial session)
    missing_bouts: list[str] = field(default_factory=list)
    truncated_bouts: list[str] = field(default_factory=list)
    #: the session manager's last /session/state when it was stopped before the plan's end, else ""
    stopped: str = ""

    @property
    def complete(self) -> bool:
        """The whole protocol is in the bag (docs/reliability.md, "Partial sessions")."""
        return not (self.missing_bouts or self.truncated_bouts or self.stopped)

    def partial_text(self) -> str:
        """One line saying what is missing; "" for a complete session."""
        parts = []
        if self.missing_bouts:
            parts.append(f"bouts missing: {', '.join(self.missing_bouts)}")
        if self.truncated_bouts:
            parts.append(f"cut short: {', '.join(self.truncated_bouts)}")
        if self.stopped:
            parts.append(f"session manager: {self.stopped}")
        return "; ".join(parts)


#: a bout whose last recorded sample is this much before its end was cut short (the last sample of a
#: whole session is one sample period before the plan's end)
END_TOLERANCE_S = 0.5


def recorded_s(t: np.ndarray, start: float, end: float, gap_s: float = END_TOLERANCE_S) -> float:
    """Seconds of [start, end) the samples ``t`` (sorted) cover: the stretches between consecutive
    samples less than ``gap_s`` apart. Whatever a bag lost (a bout's file cut or deleted, a chunk
    left out), the time its samples would have covered is not counted."""
    inside = t[int(np.searchsorted(t, start, "left")) : int(np.searchsorted(t, end, "left"))]
    d = np.diff(inside)
    return float(d[d < gap_s].sum())


def missing_bouts(data: SessionData) -> list[str]:
    """The walking bouts of the plan of which (next to) nothing was recorded: a session stopped
    before them, or their samples lost from the bag (a bout's file cut or deleted), wherever they are."""
    return [b.label for b in data.plan.bouts if b.walking and recorded_s(data.t, b.start, b.end) < END_TOLERANCE_S]


def analyse_session(data: SessionData) -> SessionResult:
    """Per-bout errors and the learner's course; bouts with no recorded samples (a session stopped
    early, a killed recorder, a bout's file lost) are left out, a bout the recording ends inside
    is cut to it."""
    t_last = float(data.t[-1]) if data.t.size else float("-inf")

    def errors(b: Bout, a0: float) -> StrideErrors:
        return stride_errors(data.t, data.theta, data.heel_strikes, target_for(data, b), a0, b.end)

    return session_result(data, errors, t_last, missing_bouts(data))


def session_result(data: Any, errors: Callable[[Bout, float], StrideErrors], t_last: float,
                   missing: list[str]) -> SessionResult:
    """The SessionResult of a session's plan, landscapes, costs, modes, states and dropped counts
    (``data``: a SessionData or anything with those fields), with ``errors(bout, analysis start)``
    the bout's strides: from the bag's samples, or from a study's stride record."""
    bouts: dict[str, BoutResult] = {}
    for b in data.plan.bouts:
        if not b.walking or b.label in missing:
            continue
        a0 = b.analysis_start if b.start <= b.analysis_start < b.end else b.start + 0.1 * (b.end - b.start)
        bouts[b.label] = BoutResult(b.label, (a0, b.end), errors(b, a0))
    # evaluation strides: each J with the landscape of the update before it
    lt = np.array([land[0] for land in data.landscapes])
    evaluations = []
    for tj, J in data.costs:
        k = int(np.searchsorted(lt, tj, side="right")) - 1 if lt.size else -1
        if k >= 0:
            g = data.landscapes[k][2]
            evaluations.append((tj, J, g, mode_at(data.modes, data.landscapes[k][0])))
    on_time: dict[str, float] = {}
    g_max: dict[str, list[float]] = {}
    g_mean: dict[str, list[float]] = {}
    t_bouts: dict[str, tuple[float, float]] = {}
    for b in data.plan.bouts:
        if not b.label.startswith("T-") or b.label in missing:
            continue
        t_bouts[b.label] = (b.start, min(b.end, t_last))
        on_time[b.label] = 100.0 * on_time_fraction(data.modes, b.start, min(b.end, t_last))
        inside = [land for land in data.landscapes
                  if b.start <= land[0] < b.end and mode_at(data.modes, land[0]) == "intervention"]
        if inside:
            best = max(inside, key=lambda land: float(np.max(land[2])))
            g_max[b.label] = [float(x) for x in best[2]]
        ev = [e[2] for e in evaluations if b.start <= e[0] < b.end and e[3] == "intervention"]
        if ev:
            g_mean[b.label] = [float(x) for x in np.mean(ev, axis=0)]
    walking = [b for b in data.plan.bouts if b.walking and b.label not in missing]
    truncated = [b.label for b in walking if b.start < t_last < b.end - END_TOLERANCE_S]
    stopped = next((text for _, text in reversed(data.states) if text.startswith("stopped")), "")
    return SessionResult(data.path, data.plan.profile, bouts, evaluations, on_time, g_max, g_mean, t_bouts, data.modes,
                         data.dropped, missing, truncated, stopped)


# ---- several sessions ---------------------------------------------------------------------
@dataclass
class GroupResult:
    labels: list[str]  # walking bouts in plan order
    rms_mean: dict[str, float]
    rms_se: dict[str, float]
    on_time_mean: dict[str, float]
    g_mean: dict[str, list[float]]  # per T, mean over subjects of the within-session mean g
    B1: dict[str, float]  # slope (per session), p, r of the mean latter-half g over T-1..T-4
    B2: dict[str, float]  # slope, p, r of the on-time
    t_tests: dict[str, dict[str, float]]  # PT label -> t, p, p_bonferroni, n, test
    n_subjects: int


def _linreg(values: Sequence[float]) -> dict[str, float]:
    from scipy import stats

    x = np.arange(1, len(values) + 1, dtype=float)
    y = np.asarray(values, dtype=float)
    ok = np.isfinite(y)
    if ok.sum() < 2:
        return {"slope": float("nan"), "intercept": float("nan"), "p": float("nan"), "r": float("nan"),
                "n": int(ok.sum())}
    if np.ptp(y[ok]) == 0.0:
        return {"slope": 0.0, "intercept": float(y[ok][0]), "p": float("nan"), "r": float("nan"), "n": int(ok.sum())}
    if ok.sum() == 2:
        slope, intercept = np.polyfit(x[ok], y[ok], 1)
        return {"slope": float(slope), "intercept": float(intercept), "p": float("nan"), "r": float("nan"),
                "n": int(ok.sum())}
    res = stats.linregress(x[ok], y[ok])
    return {"slope": float(res.slope), "intercept": float(res.intercept), "p": float(res.pvalue),
            "r": float(res.rvalue), "n": int(ok.sum())}


def _rms_by_bout(results: Sequence[SessionResult], labels: list[str]) -> tuple[dict[str, float], dict[str, float]]:
    """Mean and SE of each bout's RMS error: across subjects, or with one subject across its strides."""
    rms_mean: dict[str, float] = {}
    rms_se: dict[str, float] = {}
    for lab in labels:
        vals = np.array([r.bouts[lab].rms_error_deg for r in results if lab in r.bouts], dtype=float)
        vals = vals[np.isfinite(vals)]
        if len(results) == 1:  # one subject: the spread across its strides
            e = results[0].bouts[lab].errors.rms_full if lab in results[0].bouts else np.zeros(0)
            rms_mean[lab] = float(np.mean(e)) if e.size else float("nan")
            rms_se[lab] = float(np.std(e, ddof=1) / math.sqrt(e.size)) if e.size > 1 else float("nan")
        else:
            rms_mean[lab] = float(np.mean(vals)) if vals.size else float("nan")
            rms_se[lab] = float(np.std(vals, ddof=1) / math.sqrt(vals.size)) if vals.size > 1 else float("nan")
    return rms_mean, rms_se


def _pt_test(results: Sequence[SessionResult], lab: str, n_tests: int) -> dict[str, float]:
    """The t-test of PT bout ``lab`` against BSLN, Bonferroni-corrected for ``n_tests`` tests."""
    from scipy import stats

    if len(results) > 1:
        d = np.array(
            [r.bouts[lab].rms_error_deg - r.bouts["BSLN"].rms_error_deg
             for r in results if lab in r.bouts and "BSLN" in r.bouts]
        )
        d = d[np.isfinite(d)]
        sample, popmean, test = d, 0.0, "per-subject PT − BSLN against 0"
    else:
        r = results[0]
        sample = r.bouts[lab].errors.rms_full if lab in r.bouts else np.zeros(0)
        popmean = r.bouts["BSLN"].rms_error_deg if "BSLN" in r.bouts else float("nan")
        test = "PT stride RMS errors against the BSLN mean"
    if (sample.size >= 2 and math.isfinite(popmean)
            and np.std(sample) > 1e-9 * max(1.0, abs(float(np.mean(sample))))):
        res = stats.ttest_1samp(sample, popmean)
        p = float(res.pvalue)
        return {"t": float(res.statistic), "p": p, "p_bonferroni": min(1.0, p * n_tests),
                "n": int(sample.size), "mean_diff_deg": float(np.mean(sample) - popmean), "test": test}
    return {"t": float("nan"), "p": float("nan"), "p_bonferroni": float("nan"), "n": int(sample.size),
            "mean_diff_deg": float("nan"), "test": test}


def group_statistics(results: Sequence[SessionResult]) -> GroupResult:
    """Fig. 7: group means ±SE, B1 and B2, t-tests of PT against BSLN with Bonferroni correction.

    With several subjects the t-test is on the per-subject differences PT − BSLN (against 0);
    with one subject it is on that subject's PT stride errors against its BSLN mean.
    """
    labels: list[str] = []
    for r in results:
        for lab in r.bouts:
            if lab not in labels:
                labels.append(lab)
    rms_mean, rms_se = _rms_by_bout(results, labels)
    t_labels = [lab for lab in T_LABELS if any(lab in r.on_time_pct for r in results)]
    on_time_mean = {lab: float(np.mean([r.on_time_pct[lab] for r in results if lab in r.on_time_pct]))
                    for lab in t_labels}
    g_mean: dict[str, list[float]] = {}
    for lab in t_labels:
        gs = [r.g_mean_intervention[lab] for r in results if lab in r.g_mean_intervention]
        if gs and len({len(g) for g in gs}) == 1:
            g_mean[lab] = [float(x) for x in np.mean(gs, axis=0)]
    latter_means = []
    for lab in t_labels:
        g = g_mean.get(lab)
        latter_means.append(float(np.mean(g[len(g) // 2 :])) if g else float("nan"))
    B1 = _linreg(latter_means)
    B2 = _linreg([on_time_mean[lab] for lab in t_labels])
    pt_labels = [lab for lab in labels if lab.startswith("PT-")]
    t_tests = {lab: _pt_test(results, lab, len(pt_labels)) for lab in pt_labels}
    return GroupResult(labels, rms_mean, rms_se, on_time_mean, g_mean, B1, B2, t_tests, len(results))


