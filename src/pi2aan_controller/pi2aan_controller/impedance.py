"""The phase-dependent impedance force field: dead-band (2)-(3), torque law (1), landscape (4)-(5).

Angles and errors are in degrees and g in 1/deg (reading note 1 in
docs/reading_notes.md), so that Δθ·g in (1) is dimensionless; the node converts
radians at its edge. The array functions
are vectorised; :func:`segment_of` and :func:`applied_gain` are the scalar
helpers of the per-sample path (each equation is implemented once, here).
"""

from __future__ import annotations

import math
from collections.abc import Sequence  # Any: an array, or a list on the per-sample path
from typing import Any

import numpy as np

__all__ = [
    "TWO_PI",
    "kernel_centers",
    "segment_centers",
    "phase_distance",
    "kernels",
    "landscape",
    "deadband",
    "impedance_torque",
    "segment_of",
    "applied_gain",
]

TWO_PI = 2.0 * math.pi


def kernel_centers(P: int) -> np.ndarray:
    """Midpoints φ_i = 2π(i − ½)/P of P equal phase segments (Sec. II-A, reading note 3)."""
    if int(P) != P or P < 1:
        raise ValueError(f"P = {P!r}: expected an integer >= 1")
    return (np.arange(int(P), dtype=float) + 0.5) * (TWO_PI / int(P))


def segment_centers(N: int) -> np.ndarray:
    """Midpoints φ_j of the N roll-out segments (Sec. II-B); same rule as the kernel centres."""
    if int(N) != N or N < 1:
        raise ValueError(f"N = {N!r}: expected an integer >= 1")
    return kernel_centers(int(N))


def phase_distance(phi: np.ndarray | float, centers: np.ndarray | list[float], distance: str = "plain") -> Any:
    """φ − φ_i for every pair, shape phi.shape + (P,).

    "plain" is the difference on [0, 2π] as (5) writes it (reading note 4, default);
    "circular" wraps it into [−π, π) so that the kernels are periodic. A float ``phi`` with a
    list of centres gives a list (the per-sample path, where numpy's per-call cost dominates).
    """
    if type(phi) is float and type(centers) is list:
        if distance == "plain":
            return [phi - c for c in centers]
        if distance == "circular":
            return [(phi - c + math.pi) % TWO_PI - math.pi for c in centers]
        raise ValueError(f"distance = {distance!r}: expected 'plain' or 'circular'")
    centers = centers if type(centers) is np.ndarray else np.asarray(centers, dtype=float)
    d = (phi if type(phi) is float else np.asarray(phi, dtype=float)[..., None]) - centers
    if distance == "plain":
        return d
    if distance == "circular":
        return (d + math.pi) % TWO_PI - math.pi
    raise ValueError(f"distance = {distance!r}: expected 'plain' or 'circular'")


def kernels(phi: np.ndarray | float, centers: np.ndarray | list[float], mu: float, distance: str = "plain") -> Any:
    """Ψ(φ): ψ_i(φ) = exp(−½ μ (φ − φ_i)²), eq. (5); shape phi.shape + (P,) (a list for a float
    ``phi`` and a list of centres)."""
    d = phase_distance(phi, centers, distance)
    k = -0.5 * float(mu)
    if type(d) is list:
        exp = math.exp
        return [exp(k * (x * x)) for x in d]
    return np.exp(k * (d * d))


def landscape(phi: np.ndarray | float, w: Any, centers: np.ndarray | list[float], mu: float, *,
              distance: str = "plain") -> Any:
    """g(φ) = Σψ_i(φ) w_i / Σψ_i(φ), eq. (4), in 1/deg: the one implementation of the landscape.

    For any array of phases: ``w`` may also carry leading dimensions broadcastable against ``phi``
    (e.g. one parameter row W_j per segment), its last axis being the P kernels; each kernel row
    is normalised, then weighted. A float ``phi`` with lists ``w`` and ``centers`` gives a float,
    summed in order in Python floats (the per-sample path, where each numpy call would cost about
    a microsecond); the two agree to rounding. There, kernels that all vanish at ``phi`` (μ too
    large for P) raise ValueError instead of giving 0/0.
    """
    if type(phi) is float and type(w) is list and type(centers) is list:
        if len(w) != len(centers):
            raise ValueError(f"w has {len(w)} values: expected {len(centers)} (one per kernel centre)")
        psi = kernels(phi, centers, mu, distance)
        total = num = 0.0
        for p, x in zip(psi, w):
            total += p
            num += p * x
        if not total > 0.0:  # every ψ_i underflowed: μ is too large for P at this phase
            raise ValueError(f"landscape: all {len(psi)} kernels vanish at phi = {phi!r} (mu = {mu!r}): "
                             "expected a kernel width mu that covers the cycle with P kernels")
        return num / total
    w = np.asarray(w, dtype=float)
    centers = np.asarray(centers, dtype=float)
    if w.shape[-1:] != centers.shape:
        raise ValueError(f"w has shape {w.shape}: expected a last axis of {centers.shape[0]} (one per kernel centre)")
    psi = kernels(phi, centers, mu, distance)
    weights, w = np.broadcast_arrays(psi / np.sum(psi, axis=-1, keepdims=True), w)
    return np.einsum("...p,...p->...", weights, w)


class _ScalarOps:
    """The few numpy functions (1)-(3) use, for Python floats: the per-sample path calls the
    same formula with plain floats, where each numpy call would cost about a microsecond. The
    results agree with the array path to an ulp (libm's expm1 against numpy's)."""

    @staticmethod
    def sign(x: float) -> float:
        return (x > 0.0) - (x < 0.0)

    @staticmethod
    def maximum(x: float, y: float) -> float:
        return max(x, y)

    @staticmethod
    def abs(x: float) -> float:
        return abs(x)

    @staticmethod
    def expm1(x: float) -> float:
        return math.expm1(x)


def _ops(x: object, y: object = 0.0):
    return _ScalarOps if type(x) is float and type(y) is float else np


def deadband(error_deg: np.ndarray | float, deadband_deg: float) -> np.ndarray | float:
    """Δθ of (3) from the raw error Δθ̃ = θ_d − θ_m of (2): zero inside ±θ_db, shifted outside.

    A Python float in gives a float out (the per-sample path); anything else an array."""
    if not deadband_deg >= 0.0:
        raise ValueError(f"deadband_deg = {deadband_deg!r}: expected a number >= 0")
    xp = _ops(error_deg)
    e = error_deg if xp is _ScalarOps else np.asarray(error_deg, dtype=float)
    return xp.sign(e) * xp.maximum(xp.abs(e) - float(deadband_deg), 0.0)


FIELDS = ("assist", "enhance")


def impedance_torque(error_deg: np.ndarray | float, g: np.ndarray | float, tau_max: float,
                     deadband_deg: float, field: str = "assist") -> np.ndarray | float:
    """τ = sign(Δθ)·τ_max·(1 − exp(−(Δθ·g)²)), eq. (1), with Δθ the dead-banded (3) raw error (2).

    ``error_deg`` is θ_d − θ_m in degrees, ``g`` in 1/deg, τ in N·m (the unit of
    ``tau_max``); positive τ pushes toward dorsiflexion when θ_d > θ_m. Python floats in give a
    float out; arrays broadcast.

    ``field = "enhance"`` is the error-enhancing (destabilising) field the paper's Sec. V names:
    the same law with the sign reversed, τ = −sign(Δθ)·τ_max·(1 − exp(−(Δθ·g)²)), so it pushes
    away from θ_d beyond the dead-band, never harder than τ_max (docs/pi2aan_extensions.md).
    """
    if not tau_max >= 0.0:
        raise ValueError(f"tau_max = {tau_max!r}: expected a torque >= 0 N*m")
    if field not in FIELDS:
        raise ValueError(f"field = {field!r}: expected 'assist' or 'enhance'")
    xp = _ops(error_deg, g)
    dtheta = deadband(error_deg, deadband_deg)
    x = dtheta * (g if xp is _ScalarOps else np.asarray(g, dtype=float))
    tau = xp.sign(dtheta) * float(tau_max) * -xp.expm1(-(x * x))
    return -tau if field == "enhance" else tau


def segment_of(phi: float, N: int) -> int:
    """Index j ∈ {0…N−1} of the segment [2πj/N, 2π(j+1)/N) holding φ (reading note 3); φ is wrapped into [0, 2π)."""
    if not math.isfinite(phi):
        raise ValueError(f"phi = {phi!r}: expected a finite phase in rad")
    x = (phi % TWO_PI) * N / TWO_PI
    j = int(x)
    return j if j < N else N - 1  # phi % 2π can round up to 2π


def applied_gain(
    phi: float, W_j: Sequence[float] | np.ndarray, centers: Sequence[float] | np.ndarray, mu: float, *,
    distance: str = "plain", g_max: float | None = None
) -> float:
    """g(φ) of (4) with the parameters W_j of the current segment (reading note 6), by :func:`landscape`.

    With ``g_max`` the magnitude is clipped to it (reading note 11: the sign of g does not
    matter, its size is capped for safety). Scalar, in Python floats: lists are taken as they
    are (the impedance loop keeps its parameters as lists), arrays are converted.
    """
    c = centers if type(centers) is list else np.asarray(centers, dtype=float).tolist()
    w = W_j if type(W_j) is list else np.asarray(W_j, dtype=float).tolist()
    if len(w) != len(c):
        raise ValueError(f"applied_gain: {len(w)} parameters for {len(c)} kernel centres")
    g: float = landscape(float(phi), w, c, mu, distance=distance)
    if g_max is not None:
        g = min(max(g, -g_max), g_max)
    return g
