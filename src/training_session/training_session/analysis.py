"""Offline analysis of recorded sessions (Sec. III-E, IV), reading nothing but the bag.

``pi2aan-analyze BAG... --out DIR`` writes ``DIR/summary.json`` (a contract for outside checks),
``DIR/report.md`` and the figures of Fig. 6(a–c) and Fig. 7(a–b). A bag recorded on a real
orthosis is analysed the same way as a simulated one.

What is measured, and from which topic (DESIGN.md, "Topics"):
- strides: consecutive ``/orthosis/heel_strike`` stamps; a stride whose duration is outside
  [0.6, 1.6] × the median stride of its bout is dropped (Sec. III-E segments by HS events);
- RMS error per stride: θ_m of ``/orthosis/joint_states`` (header stamps), time-normalised to the
  S samples of ``/session/target_trajectory`` (θ_d at φ = 2π s/S from heel strike), RMS of
  θ_d − θ_m in degrees over the whole cycle (``rms_error_deg``, the paper's main metric) and over
  the latter half φ ≥ π (``rms_error_latter_half_deg``, what J of (13) measures);
- per walking bout the strides inside its analysis window ``[analysis_start, end)`` of
  ``/session/plan`` (the last 9 of 10 min of T, the last minute of PT and BSLN), else its last 90 %;
- J and g over time: ``/pi2aan/epoch_cost`` (J of each evaluation stride) paired with the
  ``/pi2aan/landscape`` published by the update before it; modes from ``/pi2aan/mode``;
- intervention on-time of each T session: the share of the bout's [start, end) in intervention;
- Fig. 6(b–c): per T session the landscape with the largest max g published in intervention mode;
- Fig. 7(a): per T the mean g(φ_i) of the evaluation strides in intervention, the regression
  slopes B1 (mean of g over the latter-half centres) and B2 (on-time) over T-1…T-4;
- Fig. 7(b): one-sample t-tests with Bonferroni correction of PT against BSLN.
"""

from __future__ import annotations

import argparse
import json
import math
import struct
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .bag import BagError, bag_files, open_bag, typestore
from .bagscan import Records, ScanError, scan
from .protocol import Bout, Plan

__all__ = [
    "write_results",
    "SessionData",
    "StrideErrors",
    "SessionResult",
    "GroupResult",
    "load_session",
    "stride_errors",
    "analyse_session",
    "group_statistics",
    "summary_dict",
    "analyse",
    "main",
]

TOPICS = (
    "/session/plan",
    "/session/target_trajectory",
    "/orthosis/joint_states",
    "/orthosis/heel_strike",
    "/pi2aan/landscape",
    "/pi2aan/epoch_cost",
    "/pi2aan/mode",
)
STRIDE_BOUNDS = (0.6, 1.6)  # × the median stride duration of the bout
T_LABELS = ("T-1", "T-2", "T-3", "T-4")


# ---- reading ------------------------------------------------------------------------------
@dataclass
class SessionData:
    """The time series of one session, as read from its bag (times in seconds, angles in rad)."""

    path: Path
    plan: Plan
    targets: list[tuple[float, np.ndarray]]  # (publish time, θ_d over the cycle)
    t: np.ndarray  # joint-state stamps
    theta: np.ndarray  # ankle position
    heel_strikes: np.ndarray
    landscapes: list[tuple[float, np.ndarray, np.ndarray]]  # (time, w, g(φ_1…φ_P))
    costs: list[tuple[float, float]]  # (time, J in degrees)
    modes: list[tuple[float, str]]
    dropped: dict[str, int] = field(default_factory=dict)  # malformed messages per topic


def _stamp(header: Any) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def _align(off: int, a: int) -> int:
    """CDR alignment, relative to the payload after the 4-byte encapsulation header."""
    return 4 + (-(-(off - 4) // a)) * a


def decode_joint_position(data: bytes | memoryview, joint: str = "ankle") -> tuple[float, float] | None:
    """(header stamp s, position of ``joint``) of a little-endian CDR JointState, without a full
    deserialisation (the 400 Hz stream is most of a bag); None if it has no such joint."""
    off = joint_position_offset(data, joint)
    if off is None:
        return None
    sec, nsec = struct.unpack_from("<iI", data, 4)
    return sec + nsec * 1e-9, struct.unpack_from("<d", data, off)[0]


def joint_position_offset(data: bytes | memoryview, joint: str = "ankle") -> int | None:
    """Byte offset of position[joint] in a little-endian CDR JointState (None: no such joint).

    Every byte before it (frame id, names, position count) fixes it, so a reader can reuse it for
    the next message whose bytes up to there are the same."""
    if len(data) < 4 or data[1] != 1:  # not CDR little endian: let the caller decode it fully
        raise ValueError("not little-endian CDR")
    off = 12
    (n,) = struct.unpack_from("<I", data, off)
    off = _align(off + 4 + n, 4)
    (count,) = struct.unpack_from("<I", data, off)
    off += 4
    index = -1
    for i in range(count):
        off = _align(off, 4)
        (n,) = struct.unpack_from("<I", data, off)
        if index < 0 and bytes(data[off + 4 : off + 4 + n]).rstrip(b"\x00") == joint.encode():
            index = i
        off += 4 + n
    if index < 0:
        return None
    off = _align(off, 4)
    (npos,) = struct.unpack_from("<I", data, off)
    if index >= npos:
        return None
    off = _align(off + 4, 8) + 8 * index
    if off + 8 > len(data):
        raise ValueError("truncated JointState")
    return off


def load_session(path: str | Path) -> SessionData:
    """Read what the analysis needs; a bag that is not a session raises BagError naming it.

    The joint states are read column-wise from the MCAP chunks (:mod:`training_session.bagscan`)
    when the bag is indexed as the recorder writes it; otherwise, and for every other topic's
    decoding, message by message with rosbags. Both give the same arrays (tested)."""
    path = Path(path)
    files = bag_files(path)
    try:
        found = scan(files, TOPICS)
    except ScanError:
        found = None
    if found is not None:
        c = _Collector.checked(path, found.topics, found.message_count)
        for topic, rec in found.records.items():
            if topic == "/orthosis/joint_states":
                c.add_joint_states(rec)
                continue
            for k in range(len(rec)):
                c.add(topic, int(rec.log_time_ns[k]), rec.payload(k))
        return c.session()
    with open_bag(path) as reader:
        c = _Collector.checked(path, reader.topics, reader.message_count)
        for topic, msgtype, stamp_ns, data in reader.raw(TOPICS):
            c.add(topic, stamp_ns, data)
    return c.session()


class _Collector:
    """The per-topic lists of :func:`load_session`; malformed messages are counted in ``dropped``."""

    def __init__(self, path: Path, topics: dict[str, str]) -> None:
        self.path = path
        self.msgtypes = topics
        self.store = typestore()
        self.plan_text: str | None = None
        self.targets: list[tuple[float, np.ndarray]] = []
        self.ts: list[float] = []
        self.th: list[float] = []
        self.blocks: list[tuple[np.ndarray, np.ndarray]] = []  # (stamps, positions) read column-wise
        self.hs: list[float] = []
        self.landscapes: list[tuple[float, np.ndarray, np.ndarray]] = []
        self.costs: list[tuple[float, float]] = []
        self.modes: list[tuple[float, str]] = []
        self.dropped: dict[str, int] = {}
        self.layout: tuple[bytes, int] | None = None  # (bytes 12..offset, offset) of the last joint state
        self._stamp = struct.Struct("<iI").unpack_from
        self._pos = struct.Struct("<d").unpack_from

    @classmethod
    def checked(cls, path: Path, topics: dict[str, str], message_count: int) -> "_Collector":
        """A collector for a bag that has messages and the topics every session has."""
        if message_count == 0:
            raise BagError(f"{path}: the bag is empty (no messages)")
        missing = [t for t in ("/session/plan", "/orthosis/joint_states", "/orthosis/heel_strike") if t not in topics]
        if missing:
            raise BagError(
                f"{path}: not a PI²-AAN session bag: it has no {', '.join(missing)} "
                f"(topics: {', '.join(sorted(topics)) or 'none'})"
            )
        return cls(path, topics)

    def drop(self, topic: str, n: int = 1) -> None:
        self.dropped[topic] = self.dropped.get(topic, 0) + n

    def add_joint_states(self, rec: Records) -> None:
        """All joint states at once: the rows with the first one's layout column-wise, the rest one by one."""
        topic = "/orthosis/joint_states"
        n = len(rec)
        if n == 0:
            return
        try:
            first = rec.payload(0)
            off = joint_position_offset(first) if decode_joint_position(first) is not None else None
        except (ValueError, struct.error):
            off = None
        same = rec.equal_bytes(12, first[12:off]) & (rec.size >= off + 8) if off is not None else np.zeros(n, bool)
        rows = np.flatnonzero(same)
        t = np.full(n, np.nan)
        pos = np.full(n, np.nan)
        if rows.size:
            sec = rec.column(4, "<i4", rows).astype(float)
            nsec = rec.column(8, "<u4", rows).astype(float)
            t[rows] = sec + nsec * 1e-9  # as the scalar path: sec + nsec * 1e-9
            pos[rows] = rec.column(off, "<f8", rows)
        for k in np.flatnonzero(~same):
            try:
                got = self._joint_state(rec.payload(int(k)))
            except (BagError, KeyError) as exc:
                raise BagError(f"{self.path}: {exc}") from None
            if got is not None:
                t[k], pos[k] = got
        keep = np.isfinite(pos)  # a NaN position or a malformed message is dropped
        if int(n - keep.sum()):
            self.drop(topic, int(n - keep.sum()))
        self.blocks.append((t[keep], pos[keep]))

    def _joint_state(self, data: bytes | memoryview) -> tuple[float, float] | None:
        """(stamp, position) of one joint state, or None if it is malformed, has no ankle or is NaN."""
        layout = self.layout
        if layout is not None and len(data) >= layout[1] + 8 and data[12 : layout[1]] == layout[0]:
            sec, nsec = self._stamp(data, 4)  # the same layout as the last one: fixed offsets
            (pos,) = self._pos(data, layout[1])
            return (sec + nsec * 1e-9, pos) if math.isfinite(pos) else None
        try:
            try:
                got = decode_joint_position(data)
                off = joint_position_offset(data) if got is not None else None
                self.layout = (bytes(data[12:off]), off) if off is not None else None
            except (ValueError, struct.error):
                msg = self.store.deserialize_cdr(data, self.msgtypes["/orthosis/joint_states"])
                got = (_stamp(msg.header), float(msg.position[list(msg.name).index("ankle")])) if "ankle" in msg.name else None
        except (BagError, KeyError):
            raise
        except Exception:  # a malformed message: counted by the caller, never propagated
            return None
        if got is None or not math.isfinite(got[1]):
            return None
        return got

    def add(self, topic: str, stamp_ns: int, data: bytes | memoryview) -> None:
        """One message of any topic, in bag order."""
        t_bag = stamp_ns * 1e-9
        try:
            if topic == "/orthosis/joint_states":
                got = self._joint_state(data)
                if got is None:
                    self.drop(topic)
                else:
                    self.ts.append(got[0])
                    self.th.append(got[1])
                return
            msg = self.store.deserialize_cdr(data, self.msgtypes[topic])
            if topic == "/orthosis/heel_strike":
                self.hs.append(_stamp(msg))
            elif topic == "/session/plan":
                self.plan_text = msg.data
            elif topic == "/session/target_trajectory":
                arr = np.asarray(msg.data[msg.layout.data_offset :], dtype=float)
                if arr.size < 4 or not np.all(np.isfinite(arr)):
                    self.drop(topic)
                    return
                self.targets.append((t_bag, arr))
            elif topic == "/pi2aan/landscape":
                arr = np.asarray(msg.data[msg.layout.data_offset :], dtype=float)
                dims = {d.label: d.size for d in msg.layout.dim}
                p = int(dims.get("w", arr.size // 2))
                if arr.size < 2 * p or p == 0 or not np.all(np.isfinite(arr)):
                    self.drop(topic)
                    return
                self.landscapes.append((t_bag, arr[:p].copy(), arr[p : 2 * p].copy()))
            elif topic == "/pi2aan/epoch_cost":
                if math.isfinite(msg.data):
                    self.costs.append((t_bag, float(msg.data)))
                else:
                    self.drop(topic)
            elif topic == "/pi2aan/mode":
                if msg.data in ("intervention", "compliance"):
                    self.modes.append((t_bag, msg.data))
                else:
                    self.drop(topic)
        except (BagError, KeyError) as exc:
            raise BagError(f"{self.path}: {exc}") from None
        except Exception:  # a malformed message: counted, never propagated
            self.drop(topic)

    def session(self) -> SessionData:
        path = self.path
        if self.plan_text is None:
            raise BagError(f"{path}: /session/plan has no readable message")
        try:
            plan = Plan.from_json(self.plan_text)
        except ValueError as exc:
            raise BagError(f"{path}: {exc}") from None
        if not self.targets:
            raise BagError(f"{path}: no /session/target_trajectory message: the RMS error to the target cannot be computed")
        ts = np.concatenate([np.asarray(self.ts, dtype=float)] + [b[0] for b in self.blocks])
        th = np.concatenate([np.asarray(self.th, dtype=float)] + [b[1] for b in self.blocks])
        order = np.argsort(ts, kind="stable")
        return SessionData(
            path=path,
            plan=plan,
            targets=self.targets,
            t=ts[order],
            theta=th[order],
            heel_strikes=np.unique(np.asarray(self.hs, dtype=float)),
            landscapes=self.landscapes,
            costs=self.costs,
            modes=sorted(self.modes, key=lambda m: m[0]),
            dropped=self.dropped,
        )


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
    empty = StrideErrors(*(np.zeros(0) for _ in range(4)))
    if hs.size < 2:
        return empty
    starts, ends = hs[:-1], hs[1:]
    dur = ends - starts
    med = float(np.median(dur))
    keep = (dur >= bounds[0] * med) & (dur <= bounds[1] * med)
    S = target.size
    latter = np.arange(S) / S >= 0.5  # φ = 2π s/S ≥ π
    lo = np.searchsorted(t, starts, side="left")
    hi = np.searchsorted(t, ends, side="left")
    out_s, out_d, out_f, out_l = [], [], [], []
    for i in np.flatnonzero(keep):
        e_deg = _stride_error_deg(t, theta, lo[i], hi[i], starts[i], dur[i], target)
        if e_deg is None:
            continue
        out_s.append(starts[i])
        out_d.append(dur[i])
        out_f.append(math.sqrt(float(np.mean(e_deg**2))))
        out_l.append(math.sqrt(float(np.mean(e_deg[latter] ** 2))))
    if not out_s:
        return empty
    return StrideErrors(np.array(out_s), np.array(out_d), np.array(out_f), np.array(out_l))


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
    return on / (t1 - t0)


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


def analyse_session(data: SessionData) -> SessionResult:
    """Per-bout errors and the learner's course; bouts the recording does not reach (a session
    stopped early, a killed recorder) are left out, a bout it reaches in part is cut to it."""
    t_last = float(data.t[-1]) if data.t.size else float("-inf")
    bouts: dict[str, BoutResult] = {}
    for b in data.plan.bouts:
        if not b.walking or b.start >= t_last:
            continue
        a0 = b.analysis_start if b.start <= b.analysis_start < b.end else b.start + 0.1 * (b.end - b.start)
        err = stride_errors(data.t, data.theta, data.heel_strikes, target_for(data, b), a0, b.end)
        bouts[b.label] = BoutResult(b.label, (a0, b.end), err)
    # evaluation strides: each J with the landscape of the update before it
    lt = np.array([l[0] for l in data.landscapes])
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
        if not b.label.startswith("T-") or b.start >= t_last:
            continue
        t_bouts[b.label] = (b.start, min(b.end, t_last))
        on_time[b.label] = 100.0 * on_time_fraction(data.modes, b.start, min(b.end, t_last))
        inside = [l for l in data.landscapes if b.start <= l[0] < b.end and mode_at(data.modes, l[0]) == "intervention"]
        if inside:
            best = max(inside, key=lambda l: float(np.max(l[2])))
            g_max[b.label] = [float(x) for x in best[2]]
        ev = [e[2] for e in evaluations if b.start <= e[0] < b.end and e[3] == "intervention"]
        if ev:
            g_mean[b.label] = [float(x) for x in np.mean(ev, axis=0)]
    return SessionResult(data.path, data.plan.profile, bouts, evaluations, on_time, g_max, g_mean, t_bouts, data.modes, data.dropped)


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
        return {"slope": float("nan"), "intercept": float("nan"), "p": float("nan"), "r": float("nan"), "n": int(ok.sum())}
    if np.ptp(y[ok]) == 0.0:
        return {"slope": 0.0, "intercept": float(y[ok][0]), "p": float("nan"), "r": float("nan"), "n": int(ok.sum())}
    if ok.sum() == 2:
        slope, intercept = np.polyfit(x[ok], y[ok], 1)
        return {"slope": float(slope), "intercept": float(intercept), "p": float("nan"), "r": float("nan"), "n": int(ok.sum())}
    res = stats.linregress(x[ok], y[ok])
    return {"slope": float(res.slope), "intercept": float(res.intercept), "p": float(res.pvalue), "r": float(res.rvalue), "n": int(ok.sum())}


def group_statistics(results: Sequence[SessionResult]) -> GroupResult:
    """Fig. 7: group means ±SE, B1 and B2, t-tests of PT against BSLN with Bonferroni correction.

    With several subjects the t-test is on the per-subject differences PT − BSLN (against 0);
    with one subject it is on that subject's PT stride errors against its BSLN mean.
    """
    from scipy import stats

    labels: list[str] = []
    for r in results:
        for lab in r.bouts:
            if lab not in labels:
                labels.append(lab)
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
    t_labels = [lab for lab in T_LABELS if any(lab in r.on_time_pct for r in results)]
    on_time_mean = {lab: float(np.mean([r.on_time_pct[lab] for r in results if lab in r.on_time_pct])) for lab in t_labels}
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
    t_tests: dict[str, dict[str, float]] = {}
    for lab in pt_labels:
        if len(results) > 1:
            d = np.array(
                [r.bouts[lab].rms_error_deg - r.bouts["BSLN"].rms_error_deg for r in results if lab in r.bouts and "BSLN" in r.bouts]
            )
            d = d[np.isfinite(d)]
            sample, popmean, test = d, 0.0, "per-subject PT − BSLN against 0"
        else:
            r = results[0]
            sample = r.bouts[lab].errors.rms_full if lab in r.bouts else np.zeros(0)
            popmean = r.bouts["BSLN"].rms_error_deg if "BSLN" in r.bouts else float("nan")
            test = "PT stride RMS errors against the BSLN mean"
        if sample.size >= 2 and math.isfinite(popmean) and np.std(sample) > 1e-9 * max(1.0, abs(float(np.mean(sample)))):
            res = stats.ttest_1samp(sample, popmean)
            p = float(res.pvalue)
            t_tests[lab] = {"t": float(res.statistic), "p": p, "p_bonferroni": min(1.0, p * len(pt_labels)),
                            "n": int(sample.size), "mean_diff_deg": float(np.mean(sample) - popmean), "test": test}
        else:
            t_tests[lab] = {"t": float("nan"), "p": float("nan"), "p_bonferroni": float("nan"), "n": int(sample.size),
                            "mean_diff_deg": float("nan"), "test": test}
    return GroupResult(labels, rms_mean, rms_se, on_time_mean, g_mean, B1, B2, t_tests, len(results))


# ---- output -------------------------------------------------------------------------------
def _clean(x: Any) -> Any:
    """JSON without NaN (null instead)."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.generic):
        return _clean(x.item())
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
                "rms_error_latter_half_deg": float(np.nanmean([r.bouts[lab].rms_latter_deg for r in results if lab in r.bouts])),
                "strides": int(sum(r.bouts[lab].errors.n for r in results if lab in r.bouts)),
            }
            for lab in group.labels
        }
    return _clean({
        "bags": [str(r.path) for r in results],
        "n_subjects": len(results),
        "metrics": {
            "rms_error_deg": "mean over the strides of a bout's analysis window of the per-stride RMS of "
            "theta_d - theta_m over the whole gait cycle (Sec. III-E), degrees",
            "rms_error_latter_half_deg": "the same over the latter half of the cycle (phi >= pi), what J of (13) measures",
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
            }
            for r in results
        ],
    })


def analyse(bags: Sequence[str | Path], out: str | Path, figures: bool = True) -> dict[str, Any]:
    """Analyse bags into ``out`` (summary.json, report.md, figures); returns the summary."""
    return write_results([analyse_session(load_session(b)) for b in bags], out, figures)


def write_results(results: Sequence[SessionResult], out: str | Path, figures: bool = True) -> dict[str, Any]:
    """Group statistics, summary.json, report.md and the figures of sessions analysed already
    (the study analyses each subject's bag in the worker that wrote it)."""
    out = Path(out)
    results = list(results)
    group = group_statistics(results)
    summary = summary_dict(results, group)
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
    ap = argparse.ArgumentParser(
        prog="pi2aan-analyze",
        description="Analyse recorded PI²-AAN sessions (one bag per subject): RMS errors per walking bout, "
        "J, g and modes over the T sessions, intervention on-time, regression slopes B1/B2, t-tests of PT "
        "against BSLN; writes DIR/summary.json, DIR/report.md and the figures of Fig. 6 and Fig. 7.",
    )
    ap.add_argument("bags", nargs="+", metavar="BAG", help="rosbag2 bag directory of one session")
    ap.add_argument("--out", required=True, metavar="DIR", help="output directory")
    ap.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    args = ap.parse_args(argv)
    try:
        summary = analyse(args.bags, args.out, figures=not args.no_figures)
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: {exc.filename or args.out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    print(f"{len(args.bags)} bag(s) analysed; wrote {Path(args.out) / 'summary.json'}, report.md, {', '.join(summary['figures'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
