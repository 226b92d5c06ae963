"""Strides from heel strikes and their tracking errors against the session's target; mode timelines."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gait_common.plan import Bout

from .session_data import SessionData

STRIDE_BOUNDS = (0.6, 1.6)  # × the median stride duration of the bout


# ---- strides and errors -------------------------------------------------------------------
@dataclass
class StrideErrors:
    """Per-stride RMS errors (degrees) of the strides kept in one window."""

    start: np.ndarray
    duration: np.ndarray
    rms_full: np.ndarray  # over the whole cycle
    rms_latter: np.ndarray  # over φ ≥ π

    @property
    def n(self) -> int:
        return int(self.start.size)


def stride_errors(
    t: np.ndarray,
    theta: np.ndarray,
    heel_strikes: np.ndarray,
    target: np.ndarray,
    t0: float,
    t1: float,
    bounds: tuple[float, float] = STRIDE_BOUNDS,
) -> StrideErrors:
    """RMS of θ_d − θ_m per stride that lies in [t0, t1) (Sec. III-E), in degrees.

    A stride is [hs_i, hs_{i+1}); its samples are time-normalised to s/S (s = 0..S−1, the
    sampling of the target) by linear interpolation; strides outside ``bounds`` × the median
    duration of the window, or with fewer than 4 samples, are dropped.
    """
    hs = np.asarray(heel_strikes, dtype=float)
    hs = hs[(hs >= t0) & (hs < t1)]
    if hs.size < 2:
        return StrideErrors(*(np.zeros(0) for _ in range(4)))
    starts, ends = hs[:-1], hs[1:]
    dur = ends - starts
    lo = np.searchsorted(t, starts, side="left")
    hi = np.searchsorted(t, ends, side="left")
    full, latter = np.full(starts.size, np.nan), np.full(starts.size, np.nan)
    for i in range(starts.size):
        full[i], latter[i] = stride_rms(t, theta, lo[i], hi[i], starts[i], dur[i], target)
    return select_strides(starts, ends, full, latter, t0, t1, bounds)


def stride_rms(t: np.ndarray, theta: np.ndarray, a: int, b: int, start: float, dur: float,
               target: np.ndarray) -> tuple[float, float]:
    """(RMS over the cycle, RMS over φ ≥ π) of θ_d − θ_m of the stride [start, start + dur) whose
    samples are a..b−1 (and b, the first at its end); NaN, NaN if it has fewer than 4 samples."""
    e_deg = _stride_error_deg(t, theta, a, b, start, dur, target)
    if e_deg is None:
        return math.nan, math.nan
    latter = np.arange(target.size) / target.size >= 0.5  # φ = 2π s/S ≥ π
    return math.sqrt(float(np.mean(e_deg**2))), math.sqrt(float(np.mean(e_deg[latter] ** 2)))


def select_strides(start: np.ndarray, end: np.ndarray, full: np.ndarray, latter: np.ndarray, t0: float, t1: float,
                   bounds: tuple[float, float] = STRIDE_BOUNDS) -> StrideErrors:
    """The strides of [t0, t1) from heel-strike intervals [start, end) of a session (consecutive heel
    strikes, in order, with their RMS errors by :func:`stride_rms`): those with both heel strikes in
    the window, a duration within ``bounds`` × their median, and at least 4 samples (finite errors)."""
    inside = (start >= t0) & (start < t1) & (end < t1)
    start, full, latter = start[inside], full[inside], latter[inside]
    dur = end[inside] - start
    if start.size < 1:
        return StrideErrors(*(np.zeros(0) for _ in range(4)))
    med = float(np.median(dur))
    keep = (dur >= bounds[0] * med) & (dur <= bounds[1] * med) & np.isfinite(full)
    if not keep.any():
        return StrideErrors(*(np.zeros(0) for _ in range(4)))
    return StrideErrors(start[keep], dur[keep], full[keep], latter[keep])


def _stride_error_deg(t, theta, a: int, b: int, start: float, dur: float, target: np.ndarray) -> np.ndarray | None:
    """θ_d − θ_m in degrees at the target's S phase samples of one stride (samples a..b−1)."""
    if b - a < 4:
        return None
    # include the sample at the next heel strike, if any, so that interpolation spans the cycle
    seg_t = t[a : min(b + 1, t.size)]
    seg_th = theta[a : min(b + 1, t.size)]
    theta_m = np.interp(np.arange(target.size) / target.size, (seg_t - start) / dur, seg_th)
    return np.degrees(target - theta_m)


def stride_segment_errors(
    t: np.ndarray, theta: np.ndarray, heel_strikes: np.ndarray, target: np.ndarray, t0: float, t1: float, N: int,
    bounds: tuple[float, float] = STRIDE_BOUNDS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every stride in [t0, t1): start, valid (duration within bounds × median), and the RMS raw
    error of each of the N phase segments [2π(j−1)/N, 2πj/N) in degrees (the learner's input)."""
    hs = np.asarray(heel_strikes, dtype=float)
    hs = hs[(hs >= t0) & (hs < t1)]
    if hs.size < 2:
        return np.zeros(0), np.zeros(0, dtype=bool), np.zeros((0, N))
    starts, dur = hs[:-1], np.diff(hs)
    med = float(np.median(dur))
    ok = (dur >= bounds[0] * med) & (dur <= bounds[1] * med)
    lo = np.searchsorted(t, starts, side="left")
    hi = np.searchsorted(t, hs[1:], side="left")
    seg = np.minimum((np.arange(target.size) * N) // target.size, N - 1)
    errs = np.zeros((starts.size, N))
    for i in range(starts.size):
        e = _stride_error_deg(t, theta, lo[i], hi[i], starts[i], dur[i], target)
        if e is None:
            ok[i] = False
            continue
        errs[i] = np.sqrt(np.bincount(seg, weights=e**2, minlength=N) / np.maximum(np.bincount(seg, minlength=N), 1))
    return starts, ok, errs


def target_for(data: SessionData, bout: Bout) -> np.ndarray:
    """The target in effect for a bout: the last published before its end, else the first."""
    before = [arr for t, arr in data.targets if t < bout.end]
    return before[-1] if before else data.targets[0][1]


def mode_at(modes: Sequence[tuple[float, str]], t: float, default: str = "intervention") -> str:
    current = default
    for tm, m in modes:
        if tm <= t:
            current = m
        else:
            break
    return current


def on_time_fraction(modes: Sequence[tuple[float, str]], t0: float, t1: float) -> float:
    """Share of [t0, t1) in intervention mode; the learner is in intervention at each T start
    (it resets there), which is also the default before the first message."""
    if t1 <= t0:
        return 0.0
    edges = [t0] + [tm for tm, _ in modes if t0 < tm < t1] + [t1]
    on = 0.0
    for a, b in zip(edges, edges[1:]):
        if mode_at(modes, a) == "intervention":
            on += b - a
    return min(1.0, on / (t1 - t0))  # the summed pieces may round a whole bout to 1 + 1 ulp


