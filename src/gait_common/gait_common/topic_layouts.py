"""One encode/decode pair per message layout of the topic contract (DESIGN.md, "Topics"), no rclpy.

The layouts that carry more than one number — a landscape, a stride policy, the target, a phase
sample, a stride event — are written and read in one place, here, so that the learner, the impedance node, the
study's bag writer, the analysis and the tests cannot disagree about them. The values are plain:
a std_msgs/Float64MultiArray is a :class:`MultiArray` (dims, data, data_offset) and a
sensor_msgs/JointState a :class:`Joints` (names, position, velocity, effort), and a stride event's
key-values (diagnostic_msgs/KeyValue pairs) a tuple of (key, value) strings. Reading one from a
message of either library (rclpy's or rosbags') is duck-typed (:meth:`MultiArray.of`); building a
message takes a thin adapter: :func:`gait_common.messages.multiarray_msg` (rclpy) and
:func:`session_bag.layout.multiarray_record` (rosbags).

Every decoder validates what it reads and raises ValueError naming the topic and what was expected
(wrong length, wrong layout, NaN or inf), so a malformed message is dropped, never applied.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .contract import LANDSCAPE_TOPIC, PHASE_TOPIC, POLICY_TOPIC, STRIDE_TOPIC, TARGET_TOPIC

__all__ = [
    "PHASE_JOINT",
    "STRIDE_KEYS",
    "Dim",
    "Joints",
    "MultiArray",
    "StrideTrack",
    "decode_landscape",
    "decode_phase",
    "decode_policy",
    "decode_stride",
    "decode_target",
    "encode_landscape",
    "encode_phase",
    "encode_policy",
    "encode_stride",
    "encode_target",
]

#: the joint of a /gait/phase sample: position φ, velocity ω
PHASE_JOINT = "gait_phase"
#: the keys of a /gait/stride event (diagnostic_msgs/KeyValue), in this order
STRIDE_KEYS = ("stride_index", "last_stride_valid")
#: the DiagnosticStatus name of a /gait/stride event
STRIDE_STATUS_NAME = "gait_phase: stride"
#: the landscape's dims: a 2×P array, row 0 = w, row 1 = g at the kernel centres
LANDSCAPE_DIMS = ("w_then_g", "kernel")

#: fewest samples of θ_d over the cycle that anyone can interpolate (the protocol sends 200)
MIN_TARGET_SAMPLES = 4


@dataclass(frozen=True)
class Dim:
    """One std_msgs/MultiArrayDimension."""

    label: str
    size: int
    stride: int


@dataclass(frozen=True)
class MultiArray:
    """A std_msgs/Float64MultiArray as plain values: the layout's dims and data_offset, the data."""

    dims: tuple[Dim, ...]
    data: tuple[float, ...]
    data_offset: int = 0

    @classmethod
    def of(cls, msg: Any) -> MultiArray:
        """The values of a Float64MultiArray message of rclpy or of rosbags (the same fields)."""
        layout = msg.layout
        dims = tuple(Dim(str(d.label), int(d.size), int(d.stride)) for d in layout.dim)
        return cls(dims, tuple(float(x) for x in msg.data), int(layout.data_offset))

    def payload(self) -> np.ndarray:
        """The data after data_offset, as floats."""
        return np.asarray(self.data[self.data_offset:], dtype=float)


@dataclass(slots=True)
class Joints:
    """A sensor_msgs/JointState's joint arrays as plain values (the header is the adapter's).
    Not frozen: the phase estimator builds one per sample."""

    names: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...] = ()
    effort: tuple[float, ...] = ()


def _finite(topic: str, values: np.ndarray, what: str) -> np.ndarray:
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{topic}: expected finite {what}, got NaN or inf")
    return values


# ---- /pi2aan/landscape -------------------------------------------------------------------
def encode_landscape(w: Sequence[float] | np.ndarray, g: Sequence[float] | np.ndarray) -> MultiArray:
    """A 2×P array: row 0 = w, row 1 = g(φ_1…φ_P); dims ``w_then_g`` (2, stride 2P), ``kernel`` (P, stride P)."""
    wv = [float(x) for x in w]
    gv = [float(x) for x in g]
    if len(wv) != len(gv):
        raise ValueError(f"{LANDSCAPE_TOPIC}: expected as many g values as weights, got {len(gv)} and {len(wv)}")
    p = len(wv)
    return MultiArray((Dim(LANDSCAPE_DIMS[0], 2, 2 * p), Dim(LANDSCAPE_DIMS[1], p, p)), tuple(wv + gv))


def _landscape_p(a: MultiArray, n: int) -> int:
    """P from the layout: (w_then_g = 2, kernel = P); bags recorded before the 2×P layout said
    (w = P, g_centers = P), which is read too; no layout at all: half the data."""
    labels = tuple(d.label for d in a.dims)
    if labels == LANDSCAPE_DIMS:
        if a.dims[0].size != 2:
            raise ValueError(f"{LANDSCAPE_TOPIC}: expected dim '{LANDSCAPE_DIMS[0]}' of size 2, got {a.dims[0].size}")
        return int(a.dims[1].size)
    if labels == ("w", "g_centers"):
        return int(a.dims[0].size)
    if not labels:
        return n // 2
    raise ValueError(f"{LANDSCAPE_TOPIC}: expected layout dims {list(LANDSCAPE_DIMS)}, got {list(labels)}")


def decode_landscape(a: MultiArray, P: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(w, g) of a landscape. P comes from the layout; with ``P`` given it must match. Wrong length
    or layout, NaN or inf → ValueError."""
    data = a.payload()
    p = _landscape_p(a, data.size)
    if P is not None and p != P:
        raise ValueError(f"{LANDSCAPE_TOPIC}: expected P = {P} kernels (dim '{LANDSCAPE_DIMS[1]}'), got {p}")
    if p < 1 or data.size != 2 * p:
        raise ValueError(f"{LANDSCAPE_TOPIC}: expected 2·P = {2 * p} values (w then g at the centres), got {data.size}")
    _finite(LANDSCAPE_TOPIC, data, "w and g")
    return data[:p].copy(), data[p:].copy()


# ---- /pi2aan/stride_policy ---------------------------------------------------------------
def encode_policy(stride: int, W: np.ndarray) -> MultiArray:
    """N×P parameters for stride k: dims ``segment`` (N), ``kernel`` (P), data_offset 1, data[0] = k."""
    W = np.asarray(W, dtype=float)
    if W.ndim != 2:
        raise ValueError(f"{POLICY_TOPIC}: expected an N×P array of parameters, got shape {W.shape}")
    n, p = W.shape
    return MultiArray((Dim("segment", n, n * p), Dim("kernel", p, p)),
                      tuple([float(stride)] + [float(x) for x in W.ravel()]), 1)


def decode_policy(a: MultiArray) -> tuple[int, np.ndarray]:
    """(stride index k, N×P parameters). Wrong dims, offset or length, a k that is not a whole
    number ≥ 0, NaN or inf → ValueError."""
    if len(a.dims) != 2 or (a.dims[0].label, a.dims[1].label) != ("segment", "kernel"):
        raise ValueError(f"{POLICY_TOPIC}: expected 2 layout dims (segment, kernel), got {[d.label for d in a.dims]}")
    n, p = a.dims[0].size, a.dims[1].size
    data = np.asarray(a.data, dtype=float)
    if a.data_offset != 1 or data.size != 1 + n * p:
        raise ValueError(f"{POLICY_TOPIC}: expected data_offset 1 and {1 + n * p} values, "
                         f"got offset {a.data_offset} and {data.size}")
    _finite(POLICY_TOPIC, data, "values")
    k = float(data[0])
    if k < 0.0 or k != int(k):
        raise ValueError(f"{POLICY_TOPIC}: expected data[0] = a stride index (a whole number >= 0), got {k}")
    return int(k), data[1:].reshape(n, p)


# ---- /session/target_trajectory ------------------------------------------------------------
def encode_target(samples_rad: Sequence[float] | np.ndarray) -> MultiArray:
    """θ_d in rad at φ = 2π s/S, s = 0…S−1; one dim ``cycle`` (S)."""
    d = [float(x) for x in samples_rad]
    return MultiArray((Dim("cycle", len(d), len(d)),), tuple(d))


def decode_target(a: MultiArray, samples: int | None = None) -> np.ndarray:
    """θ_d samples (rad): at least MIN_TARGET_SAMPLES, exactly ``samples`` if given, all finite."""
    data = a.payload()
    if data.size < MIN_TARGET_SAMPLES or (samples is not None and data.size != samples):
        want = f"{samples}" if samples is not None else f">= {MIN_TARGET_SAMPLES}"
        raise ValueError(f"{TARGET_TOPIC}: expected {want} samples of θ_d over the cycle, got {data.size}")
    return _finite(TARGET_TOPIC, data, "angles")


# ---- /gait/phase ----------------------------------------------------------------------------
def encode_phase(phi: float, omega: float) -> Joints:
    """One joint ``gait_phase``: position φ (rad), velocity ω (rad/s)."""
    return Joints((PHASE_JOINT,), (float(phi),), (float(omega),), ())


def decode_phase(names: Sequence[str], position: Sequence[float]) -> float:
    """φ of a phase sample, its joint found by name. A missing joint or position, or a NaN or inf
    → ValueError."""
    names = list(names)
    try:
        i = names.index(PHASE_JOINT)
    except ValueError:
        raise ValueError(f"{PHASE_TOPIC}: expected a '{PHASE_JOINT}' entry (names: {names})") from None
    if i >= len(position):
        raise ValueError(
            f"{PHASE_TOPIC}: '{PHASE_JOINT}' has no position ({len(position)} values for {len(names)} names)"
        )
    v = float(position[i])
    if not math.isfinite(v):
        raise ValueError(f"{PHASE_TOPIC}: '{PHASE_JOINT}' position is {v}")
    return v


# ---- /gait/stride ---------------------------------------------------------------------------
def encode_stride(stride: int, last_stride_valid: bool) -> tuple[tuple[str, str], ...]:
    """The key-values of the event "stride k starts at this stamp": ``stride_index`` = k,
    ``last_stride_valid`` = ``true``/``false`` (whether stride k−1 was a valid roll-out)."""
    if stride < 0:
        raise ValueError(f"{STRIDE_TOPIC}: expected a stride index >= 0, got {stride}")
    return ((STRIDE_KEYS[0], str(int(stride))), (STRIDE_KEYS[1], "true" if last_stride_valid else "false"))


def decode_stride(pairs: Sequence[tuple[str, str]]) -> tuple[int, bool]:
    """(k, stride k−1 valid) of a stride event's key-values; a missing key, a k that is not a whole
    number ≥ 0 or a validity other than true/false → ValueError."""
    values = dict(pairs)
    missing = [k for k in STRIDE_KEYS if k not in values]
    if missing:
        raise ValueError(f"{STRIDE_TOPIC}: expected keys {list(STRIDE_KEYS)}, missing {missing}")
    text = values[STRIDE_KEYS[0]]
    if not text.isdigit():
        raise ValueError(f"{STRIDE_TOPIC}: expected stride_index = a whole number >= 0, got {text!r}")
    valid = values[STRIDE_KEYS[1]]
    if valid not in ("true", "false"):
        raise ValueError(f"{STRIDE_TOPIC}: expected last_stride_valid = true or false, got {valid!r}")
    return int(text), valid == "true"


class StrideTrack:
    """The stride a phase sample belongs to, from the /gait/stride events (plain Python).

    The estimator publishes the event of stride k (stamped with its first sample) before that
    sample's /gait/phase, as the plant publishes a heel strike before its sample; a consumer adds
    each event as it comes and asks :meth:`at` for each sample in stamp order. Before the first
    event a sample is in stride 0, whose predecessor was no roll-out (the estimator's start)."""

    def __init__(self) -> None:
        self._events: list[tuple[int, int, bool]] = []  # (stamp ns, k, k−1 valid), not yet reached
        self.current: tuple[int, bool] = (0, False)

    def add(self, stamp_ns: int, stride: int, last_stride_valid: bool) -> None:
        self._events.append((int(stamp_ns), int(stride), bool(last_stride_valid)))
        self._events.sort()

    def at(self, stamp_ns: int) -> tuple[int, bool]:
        """(k, stride k−1 valid) at a sample's stamp; stamps must not go back."""
        while self._events and self._events[0][0] <= stamp_ns:
            _, k, valid = self._events.pop(0)
            self.current = (k, valid)
        return self.current
