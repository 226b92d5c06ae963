"""A session bag with known answers, written with :class:`~session_bag.writer.BagWriter`.

For tests and benchmarks of the analysis: the ankle follows the target minus a known error
e(φ) = c_bout · (1 + 0.5 sin φ) [deg], strides last ``stride_s`` (a few are made 2.5× longer,
which the analysis must drop), the learner's mode switches at known fractions of each T bout and
publishes landscapes whose stiffest one is known. :func:`expected_rms` gives the numbers the
analysis must return.
"""

from __future__ import annotations

import json
import math
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gait_common.contract import (
    EPOCH_COST_TOPIC,
    HEEL_STRIKE_TOPIC,
    JOINT_STATES_TOPIC,
    LANDSCAPE_TOPIC,
    MODE_TOPIC,
    PLAN_TOPIC,
    STATE_TOPIC,
    TARGET_TOPIC,
)
from gait_common.topic_layouts import encode_landscape, encode_target
from session_bag.layout import multiarray_record, typestore
from session_bag.writer import BagWriter
from training_session.protocol import ProfileConfig, make_plan

__all__ = ["SyntheticSession", "write_session", "expected_rms", "error_shape"]


@dataclass(frozen=True)
class SyntheticSession:
    """What the synthetic bag contains (the known answers)."""

    rate_hz: float = 400.0
    stride_s: float = 1.0
    samples: int = 100  # S of the target
    P: int = 10
    profile: ProfileConfig = field(default_factory=lambda: ProfileConfig(
        bsln_s=20.0, break_s=2.0, training_s=30.0, n_training=4, pt_delays_s=(2.0, 14.0, 26.0), pt_s=10.0,
        ramp_s=2.0, bsln_window_s=10.0, training_window_frac=0.9, pt_window_s=6.0))
    # error scale c per bout label (deg); missing labels use 1.0
    error_deg: tuple[tuple[str, float], ...] = (
        ("BSLN", 2.5), ("T-1", 1.5), ("T-2", 1.2), ("T-3", 1.0), ("T-4", 0.8),
        ("PT-1", 1.4), ("PT-2", 1.6), ("PT-3", 1.8),
    )
    # share of each T bout in intervention (from its start), then compliance
    on_fraction: tuple[float, ...] = (0.8, 0.6, 0.4, 0.2)
    g_peak: tuple[float, ...] = (0.30, 0.24, 0.18, 0.12)  # max g of the stiffest landscape of each T
    long_stride_every: int = 17  # every n-th stride of a bout lasts 2.5 × stride_s (dropped by the analysis)
    extra_streams: int = 0  # additional 400 Hz streams (gain, torque...) to make a realistic bag size
    stop_s: float = math.inf  # a partial session: nothing recorded from this session time on
    stopped_state: str = ""  # written on /session/state at stop_s (the session manager's mark)

    def c(self, label: str) -> float:
        return dict(self.error_deg).get(label, 1.0)


def error_shape(phi: np.ndarray) -> np.ndarray:
    return 1.0 + 0.5 * np.sin(phi)


def target_rad(S: int) -> np.ndarray:
    phi = 2 * np.pi * np.arange(S) / S
    base = np.radians(10.0 * np.sin(phi) - 5.0 * np.sin(2 * phi))
    return base + np.radians(5.0 * np.exp(-0.5 * ((np.arange(S) / S - 0.8) / 0.07) ** 2))


def expected_rms(cfg: SyntheticSession, label: str) -> tuple[float, float]:
    """(whole cycle, latter half) RMS error of every stride of bout ``label``, degrees."""
    phi = 2 * np.pi * np.arange(cfg.samples) / cfg.samples
    e = cfg.c(label) * error_shape(phi)
    return math.sqrt(float(np.mean(e**2))), math.sqrt(float(np.mean(e[phi >= np.pi] ** 2)))


def expected_g_max(cfg: SyntheticSession, k: int) -> list[float]:
    return list(_landscape(cfg, cfg.g_peak[k]))


def _landscape(cfg: SyntheticSession, peak: float) -> np.ndarray:
    centres = (np.arange(cfg.P) + 0.5) / cfg.P
    return peak * np.exp(-0.5 * ((centres - 0.75) / 0.1) ** 2)


def _js_template(names: list[str]) -> tuple[bytes, int]:
    """CDR bytes of a JointState with these joints and the offset of position[0]."""
    from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
    from rosbags.typesys.stores.ros2_jazzy import sensor_msgs__msg__JointState as JointState
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Header as Header

    n = len(names)
    marker = 1234.5678
    msg = JointState(header=Header(stamp=Time(sec=0, nanosec=0), frame_id=""), name=names,
                     position=np.full(n, marker), velocity=np.zeros(n), effort=np.zeros(n))
    data = bytes(typestore().serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    return data, data.index(struct.pack("<d", marker))


def write_session(path: str | Path, cfg: SyntheticSession | None = None, split_seconds: float | None = 60.0,
                  by_bout: bool = False) -> dict:
    """Write the bag; return what the analysis must find (plan, on-time % and stiffest
    intervention landscape per T). Bag time = the session clock, from t = 1 s. ``by_bout``: a new
    file at each walking bout after the first, as the recorder writes them (file k = k-th bout)."""
    from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Float64 as Float64
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__Header as Header
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__String as String

    cfg = cfg or SyntheticSession()
    t0 = 1.0
    plan = make_plan(cfg.profile, t0=t0, name="synthetic")
    ns = lambda t: int(round(t * 1e9))  # noqa: E731
    S = cfg.samples
    theta_d = target_rad(S)
    js, js_off = _js_template(["ankle"])
    ex, ex_off = _js_template(["gait_phase", "stride_index", "last_stride_valid"])
    expected: dict = {"plan": json.loads(plan.to_json()), "on_time_pct": {}, "g_max": {}}
    with BagWriter(path, split_seconds=split_seconds, fsync=False) as w:
        w.add_topic(PLAN_TOPIC, "std_msgs/msg/String", latched=True)
        w.add_topic(TARGET_TOPIC, "std_msgs/msg/Float64MultiArray", latched=True)
        w.add_topic(MODE_TOPIC, "std_msgs/msg/String", latched=True)
        w.write_msg(PLAN_TOPIC, String(data=plan.to_json()), ns(t0))
        w.write_msg(TARGET_TOPIC, multiarray_record(encode_target(theta_d)), ns(t0))
        w.write_msg(STATE_TOPIC, String(data=plan.bouts[0].label), ns(t0))
        dt = 1.0 / cfg.rate_hz
        for b in plan.bouts:
            if b.start >= cfg.stop_s:
                break
            if by_bout and b.walking and b.label != plan.bouts[0].label:
                w.roll()
            if b.label != plan.bouts[0].label:
                w.write_msg(STATE_TOPIC, String(data=b.label), ns(b.start))
            if not b.walking:
                continue
            c = cfg.c(b.label)
            is_t = b.label.startswith("T-")
            k_t = int(b.label[2:]) - 1 if is_t else -1
            t_switch = b.start + cfg.on_fraction[k_t] * (b.end - b.start) if is_t else None
            if is_t:
                w.write_msg(MODE_TOPIC, String(data="intervention"), ns(b.start))
            switched = False
            g_best: list[float] | None = None
            hs = b.start
            i_stride = 0
            while hs < min(b.end, cfg.stop_s) - 1e-9:
                i_stride += 1
                d = cfg.stride_s * (2.5 if i_stride % cfg.long_stride_every == 0 else 1.0)
                end = min(hs + d, b.end, cfg.stop_s)
                w.write_msg(HEEL_STRIKE_TOPIC,
                            Header(stamp=Time(sec=int(ns(hs) // 10**9), nanosec=int(ns(hs) % 10**9)), frame_id=""),
                            ns(hs))
                if is_t and not switched and hs >= t_switch:
                    w.write_msg(MODE_TOPIC, String(data="compliance"), ns(hs))
                    switched = True
                    expected["on_time_pct"][b.label] = 100.0 * (hs - b.start) / (b.end - b.start)
                # the learner: an update (landscape) before every 5th stride, its evaluation J after it
                evaluate = is_t and i_stride % 5 == 0 and end < b.end
                if evaluate:
                    frac = (hs - b.start) / (b.end - b.start)
                    near_middle = abs(frac - cfg.on_fraction[k_t] / 2) < 0.1
                    peak = cfg.g_peak[k_t] * (1.5 if switched else 1.0 if near_middle else 0.5)
                    g = _landscape(cfg, peak)
                    if not switched and (g_best is None or max(g) > max(g_best)):
                        g_best = [float(x) for x in g]
                    w.write_msg(LANDSCAPE_TOPIC, multiarray_record(encode_landscape(g, g)), ns(hs))
                n0 = math.ceil((hs - t0) / dt - 1e-9)
                n1 = math.ceil((end - t0) / dt - 1e-9)
                for n in range(n0, n1):
                    t = t0 + n * dt
                    phi = 2 * np.pi * (t - hs) / d
                    s = (t - hs) / d * S
                    td = float(np.interp(s, np.arange(S + 1), np.append(theta_d, theta_d[0])))
                    theta = td - math.radians(c * (1.0 + 0.5 * math.sin(phi)))
                    stamp = ns(t)
                    buf = bytearray(js)
                    struct.pack_into("<iI", buf, 4, stamp // 10**9, stamp % 10**9)
                    struct.pack_into("<d", buf, js_off, theta)
                    w.write(JOINT_STATES_TOPIC, "sensor_msgs/msg/JointState", stamp, bytes(buf))
                    for j in range(cfg.extra_streams):
                        buf = bytearray(ex)
                        struct.pack_into("<iI", buf, 4, stamp // 10**9, stamp % 10**9)
                        struct.pack_into("<d", buf, ex_off, phi)
                        w.write(f"/extra/stream_{j}", "sensor_msgs/msg/JointState", stamp, bytes(buf))
                if evaluate:
                    w.write_msg(EPOCH_COST_TOPIC, Float64(data=float(c)), ns(end - 1e-4))
                hs = end
            if is_t:
                if not switched:
                    expected["on_time_pct"][b.label] = 100.0
                if g_best is not None:
                    expected["g_max"][b.label] = g_best
        if cfg.stopped_state:
            w.write_msg(STATE_TOPIC, String(data=cfg.stopped_state), ns(cfg.stop_s))
    return expected
