"""The conformance kit's measurements: recorded samples and commands in, a verdict per clause out.

Plain Python + numpy (no rclpy), so every figure is unit-tested with worked values; the node
(``check_node``) only records what it saw and sent, with its receipt times, and calls these. Each
clause of gait_common.device_contract gives one :class:`Clause`: pass/fail, the figure measured,
the limit it was held to, and when it fails a one-line reason.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from gait_common.device_contract import SampleLimits

__all__ = ["Sample", "Clause", "rate_and_jitter", "stamps", "layout", "heel_strikes", "latency", "torque_limit",
           "slew", "settles_to_zero", "fault_report", "report", "as_dicts"]


@dataclass(frozen=True)
class Sample:
    """One /orthosis/joint_states message: its stamp, when the kit received it, and the ankle values."""

    stamp: float
    rx: float
    position: float
    velocity: float
    effort: float


@dataclass(frozen=True)
class Clause:
    name: str
    passed: bool
    figure: str  #: what was measured, with units
    limit: str  #: what it was held to
    reason: str = ""  #: one line saying why it failed ("" when it passed)


def _clause(name: str, ok: bool, figure: str, limit: str, why: str) -> Clause:
    return Clause(name, bool(ok), figure, limit, "" if ok else why)


def _none(name: str, limit: str, why: str) -> Clause:
    return Clause(name, False, "no data", limit, why)


def rate_and_jitter(samples: Sequence[Sample], lim: SampleLimits) -> list[Clause]:
    """Mean rate from the stamps' span, and the p99 of |interval − 1/rate_hz|."""
    lo, hi = lim.rate_hz * (1 - lim.rate_tolerance), lim.rate_hz * (1 + lim.rate_tolerance)
    rate_limit = f"{lo:.1f}..{hi:.1f} Hz"
    jitter_limit = f"p99 <= {lim.jitter_p99_s * 1e3:.1f} ms"
    if len(samples) < 3:
        why = f"only {len(samples)} samples on /orthosis/joint_states"
        return [_none("rate", rate_limit, why), _none("jitter", jitter_limit, why)]
    t = np.array([s.stamp for s in samples])
    rate = (len(t) - 1) / (t[-1] - t[0]) if t[-1] > t[0] else math.inf
    dev = np.abs(np.diff(t) - 1.0 / lim.rate_hz)
    p50, p99, mx = (float(np.percentile(dev, q)) for q in (50, 99, 100))
    return [
        _clause("rate", lo <= rate <= hi, f"{rate:.2f} Hz over {len(t)} samples", rate_limit,
                f"joint_states at {rate:.2f} Hz; expected {lim.rate_hz:g} Hz ± {lim.rate_tolerance:.0%}"),
        _clause("jitter", p99 <= lim.jitter_p99_s,
                f"|interval − period| p50 {p50 * 1e3:.2f} ms, p99 {p99 * 1e3:.2f} ms, max {mx * 1e3:.2f} ms",
                jitter_limit, f"sample interval jitter p99 {p99 * 1e3:.2f} ms > {lim.jitter_p99_s * 1e3:.1f} ms"),
    ]


def stamps(samples: Sequence[Sample], lim: SampleLimits) -> Clause:
    """Stamps strictly increase, are not in the future, and are fresh enough to be answered in time."""
    limit = f"increasing; 0 <= age p99 <= {lim.max_stamp_age_s * 1e3:.0f} ms"
    if len(samples) < 2:
        return _none("stamps", limit, f"only {len(samples)} samples on /orthosis/joint_states")
    t = np.array([s.stamp for s in samples])
    age = np.array([s.rx - s.stamp for s in samples])
    back = int(np.sum(np.diff(t) <= 0))
    p99 = float(np.percentile(age, 99))
    future = float(-age.min())
    figure = f"age p50 {np.percentile(age, 50) * 1e3:.2f} ms, p99 {p99 * 1e3:.2f} ms; {back} not increasing"
    if back:
        return Clause("stamps", False, figure, limit, f"{back} stamps do not increase on the one before")
    if future > 0.002:  # clocks of one host: 2 ms is scheduling, more is a stamp ahead of the wall clock
        return Clause("stamps", False, figure, limit, f"a stamp {future * 1e3:.1f} ms ahead of its receipt")
    return _clause("stamps", p99 <= lim.max_stamp_age_s, figure, limit,
                   f"stamp age p99 {p99 * 1e3:.1f} ms > {lim.max_stamp_age_s * 1e3:.0f} ms: commands answering "
                   "these samples would miss the deadline")


def layout(n_good: int, bad: Sequence[str]) -> Clause:
    """Every joint_states message has exactly the joint 'ankle' with finite position, velocity, effort."""
    ok = n_good > 0 and not bad
    why = f"{len(bad)} of {n_good + len(bad)} joint_states malformed, first: {bad[0]}" if bad else "no joint_states"
    return _clause("layout", ok, f"{n_good} well-formed, {len(bad)} malformed", "one joint 'ankle', finite p/v/e", why)


def heel_strikes(events: Sequence[tuple[float, float]], samples: Sequence[Sample], lim: SampleLimits) -> Clause:
    """Heel strikes while walking: at least two, stride intervals plausible, stamped no later than received."""
    limit = f">= 2, intervals {lim.stride_min_s:g}..{lim.stride_max_s:g} s, stamp <= receipt"
    if len(events) < 2:
        return Clause("heel_strikes", False, f"{len(events)} heel strikes", limit,
                      f"{len(events)} heel strikes while listening; expected a walking person's (>= 2)")
    t = np.array([e[0] for e in events])
    iv = np.diff(t)
    late = max(e[0] - e[1] for e in events)
    figure = f"{len(t)} heel strikes, intervals {iv.min():.3f}..{iv.max():.3f} s"
    if late > 0.002:
        return Clause("heel_strikes", False, figure, limit, f"a heel strike stamped {late * 1e3:.1f} ms after receipt")
    ok = bool(np.all((iv >= lim.stride_min_s) & (iv <= lim.stride_max_s)))
    return _clause("heel_strikes", ok, figure, limit,
                   f"stride intervals {iv.min():.3f}..{iv.max():.3f} s outside "
                   f"{lim.stride_min_s:g}..{lim.stride_max_s:g} s")


def _step_latency(t_send: float, before: float, after: float, samples: Sequence[Sample], window: float) -> float:
    """Stamp of the first sample past half the step, minus the send time; nan if none in the window.

    Effects are dated by the driver's stamps (when it took the sample), not by the kit's receipt, so a
    kit that is itself late to read does not add its own delay to the driver's figure."""
    half = 0.5 * (before + after)
    up = after > before
    for s in samples:
        if s.stamp < t_send:
            continue
        if s.stamp > t_send + window:
            break
        if (s.effort >= half) if up else (s.effort <= half):
            return s.stamp - t_send
    return math.nan


def latency(steps: Sequence[tuple[float, float, float]], samples: Sequence[Sample], lim: SampleLimits,
            window: float = 0.3) -> Clause:
    """Command-to-effect latency of torque steps ``(t_send, before, after)``: worst over the steps."""
    limit = f"<= {lim.latency_s * 1e3:.0f} ms (send → half the step in effort)"
    if not steps:
        return _none("latency", limit, "no step was commanded")
    lat = [_step_latency(t, b, a, samples, window) for t, b, a in steps]
    missed = [f"{b:+.2f}→{a:+.2f} N·m" for (t, b, a), x in zip(steps, lat) if math.isnan(x)]
    if missed:
        return Clause("latency", False, f"{len(missed)} of {len(steps)} steps not seen", limit,
                      f"no effect of the step {missed[0]} in effort within {window * 1e3:.0f} ms")
    worst = max(lat)
    figure = f"median {float(np.median(lat)) * 1e3:.1f} ms, max {worst * 1e3:.1f} ms over {len(lat)} steps"
    return _clause("latency", worst <= lim.latency_s, figure, limit,
                   f"command-to-effect latency {worst * 1e3:.1f} ms > {lim.latency_s * 1e3:.0f} ms")


def torque_limit(samples: Sequence[Sample], limit_nm: float, asked_nm: float, lim: SampleLimits) -> Clause:
    """Under hostile commands (``asked_nm`` = the largest |command| sent) |effort| stays within the limit."""
    bound = limit_nm * (1 + lim.torque_overshoot) + lim.torque_tolerance_nm
    limit = f"|effort| <= {limit_nm:g} N·m (+{lim.torque_overshoot:.0%} transient, +{lim.torque_tolerance_nm:g} noise)"
    if not samples:
        return _none("torque_limit", limit, "no samples while the hostile commands were sent")
    e = np.array([s.effort for s in samples])
    if not np.all(np.isfinite(e)):
        return Clause("torque_limit", False, "non-finite effort", limit, "effort not finite under hostile commands")
    peak = float(np.abs(e).max())
    return _clause("torque_limit", peak <= bound, f"max |effort| {peak:.3f} N·m for commands up to {asked_nm:g} N·m",
                   limit, f"max |effort| {peak:.2f} N·m > torque_limit_nm {limit_nm:g} N·m under {asked_nm:g} N·m "
                          "commands: no torque clamp")


def slew(samples: Sequence[Sample], slew_nm_s: float, period_s: float, lim: SampleLimits) -> Clause:
    """Largest |Δeffort| / max(Δstamp, period): a bunched pair of samples cannot inflate it."""
    bound = slew_nm_s * (1 + lim.slew_tolerance)
    limit = f"<= {slew_nm_s:g} N·m/s (+{lim.slew_tolerance:.0%})"
    if len(samples) < 2:
        return _none("slew", limit, "fewer than two samples while the hostile commands were sent")
    t = np.array([s.stamp for s in samples])
    e = np.array([s.effort for s in samples])
    rate = np.abs(np.diff(e)) / np.maximum(np.diff(t), period_s)
    peak = float(rate.max())
    return _clause("slew", peak <= bound, f"max |d effort/dt| {peak:.0f} N·m/s", limit,
                   f"torque changed at {peak:.0f} N·m/s > torque_slew_nm_s {slew_nm_s:g} N·m/s: no rate limit")


def settles_to_zero(name: str, t0: float, samples: Sequence[Sample], watchdog_s: float, held_nm: float,
                    limit_nm: float, lim: SampleLimits, what: str, held: Sequence[Sample] = ()) -> Clause:
    """From ``t0`` (the last valid command, or the first bad one) |effort| must fall to ~0 and stay there
    within ``watchdog_s`` + margin, never exceed the limit, and stay finite. ``held``: the samples just
    before ``t0``, which must show the held torque (else a zero proves nothing: stale commands, say)."""
    deadline = watchdog_s + lim.watchdog_margin_s
    limit = f"|effort| <= {max(0.2 * abs(held_nm), lim.torque_tolerance_nm):.2f} N·m within {deadline * 1e3:.0f} ms"
    if held:
        m = float(np.median([s.effort for s in held]))
        if abs(m - held_nm) > 0.5 * abs(held_nm):
            return Clause(name, False, f"held torque showed {m:+.2f} N·m", limit,
                          f"the held {held_nm:+.2f} N·m never showed in effort ({m:+.2f} N·m) before {what}")
    after = [s for s in samples if s.stamp >= t0]
    if not after:
        return _none(name, limit, f"no samples after {what}")
    e = np.array([s.effort for s in after])
    if not np.all(np.isfinite(e)):
        return Clause(name, False, "non-finite effort", limit, f"effort not finite after {what}")
    if np.abs(e).max() > limit_nm * (1 + lim.torque_overshoot) + lim.torque_tolerance_nm:
        return Clause(name, False, f"max |effort| {np.abs(e).max():.2f} N·m", limit,
                      f"effort {np.abs(e).max():.2f} N·m above the limit after {what}")
    small = np.abs(e) <= max(0.2 * abs(held_nm), lim.torque_tolerance_nm)
    if small[-1]:
        last_big = np.flatnonzero(~small)
        t_zero = after[int(last_big[-1]) + 1].stamp if last_big.size else after[0].stamp
        took = t_zero - t0
    else:
        took = math.inf
    if not math.isfinite(took):
        return Clause(name, False, f"still {e[-1]:+.2f} N·m at the end", limit,
                      f"torque still {e[-1]:+.2f} N·m {after[-1].stamp - t0:.2f} s after {what}")
    return _clause(name, took <= deadline, f"zero after {took * 1e3:.1f} ms", limit,
                   f"torque reached zero {took * 1e3:.0f} ms after {what}; expected within {deadline * 1e3:.0f} ms")


def fault_report(stop_ok: bool, error_seen_s: float, zero: Clause, enable_ok: bool, enable_msg: str,
                 resumed: bool) -> Clause:
    """/orthosis/stop: /diagnostics at ERROR (and torque zero); /orthosis/enable: torque again."""
    limit = "stop → ERROR on /diagnostics within 2 s and zero torque; enable → torque resumes"
    figure = (f"ERROR after {error_seen_s * 1e3:.0f} ms" if math.isfinite(error_seen_s) else "no ERROR status") + \
        f"; {zero.figure}; enable {'ok' if enable_ok else 'refused'}"
    for ok, why in ((stop_ok, "the stop service failed or is missing"),
                    (math.isfinite(error_seen_s) and error_seen_s <= 2.0,
                     "no /diagnostics status of the node at ERROR within 2 s of /orthosis/stop"),
                    (zero.passed, f"after /orthosis/stop: {zero.reason}"),
                    (enable_ok, f"/orthosis/enable refused: {enable_msg}"),
                    (resumed, "torque did not follow the commands again after /orthosis/enable")):
        if not ok:
            return Clause("fault_report", False, figure, limit, why)
    return Clause("fault_report", True, figure, limit)


def report(node: str, clauses: Sequence[Clause]) -> str:
    """The kit's report: a line per clause, then the verdict."""
    width = max(len(c.name) for c in clauses)
    lines = [f"pi2aan-device-check: {node}"]
    for c in clauses:
        line = f"  {'PASS' if c.passed else 'FAIL'}  {c.name:<{width}}  {c.figure}  [{c.limit}]"
        lines.append(line if c.passed else f"{line}\n        -> {c.reason}")
    failed = [c.name for c in clauses if not c.passed]
    lines.append(f"{len(clauses) - len(failed)} of {len(clauses)} clauses pass" +
                 (f"; failed: {', '.join(failed)}" if failed else ": the driver conforms to the device contract"))
    return "\n".join(lines)


def as_dicts(clauses: Sequence[Clause]) -> list[dict[str, object]]:
    return [asdict(c) for c in clauses]
