"""The per-sample torque of N subjects at once: ImpedanceLoop.torque as numpy over subjects.

:class:`BatchImpedance` holds each subject's :class:`~pi2aan_controller.impedance_loop.ImpedanceLoop`
(targets, policies per stride, landscapes, fallbacks: the stride-level state and its rules) and
computes, per sample, θ_d(φ), the segment's row W_j, g(φ) of (4) capped at g_max and at 0, and τ of
(1)–(3) for every subject whose policy for the sample's stride is the latest one it was given, in
the scalar path's operations and order (the kernel sums column by column). A subject without that
policy (the fallback of the impedance loop) is answered by its own ImpedanceLoop.
"""

from __future__ import annotations

import math

import numpy as np

from .config import ImpedanceConfig
from .impedance import TWO_PI
from .impedance_loop import ImpedanceLoop

__all__ = ["BatchImpedance", "BatchTorque", "target_at"]


class BatchTorque:
    """One sample's commands (arrays of length N): the fields of TorqueSample.

    ``source``: 0 transparent, 1 policy, 2 fallback; ``reference`` is θ_d where the field assists,
    NaN where it is transparent (TorqueSample.presented_reference)."""

    __slots__ = ("tau_nm", "g", "theta_d_rad", "source", "reference")

    def __init__(self, tau_nm, g, theta_d_rad, source, reference) -> None:
        self.tau_nm, self.g, self.theta_d_rad, self.source, self.reference = tau_nm, g, theta_d_rad, source, reference


SOURCES = {"transparent": 0, "policy": 1, "fallback": 2}


def target_at(samples: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Target.target_at for each subject's row of θ_d samples (deg) at its φ, in its operations."""
    S = samples.shape[1]
    x = np.remainder(phi, TWO_PI) * S / TWO_PI
    i = x.astype(np.int64)
    f = x - i
    i %= S
    rows = np.arange(samples.shape[0])
    v = samples[rows, i]
    return v + f * (samples[rows, (i + 1) % S] - v)


class BatchImpedance:
    """N impedance loops with one configuration; :meth:`torque` for all of them per sample."""

    def __init__(self, cfg: ImpedanceConfig, n: int) -> None:
        self.cfg = cfg
        self.n = n
        self.loops = [ImpedanceLoop(cfg) for _ in range(n)]
        self.centers = self.loops[0]._centers
        self.targets = np.zeros((n, cfg.target_samples))
        self.has_target = np.zeros(n, dtype=bool)
        self.W = np.zeros((n, cfg.N, cfg.P))
        self.W_stride = np.full(n, -1, dtype=np.int64)  # stride of the latest policy in W; -1: none
        self.assisting = False

    def set_target(self, j: int, samples_rad: np.ndarray) -> None:
        self.loops[j].set_target(samples_rad)
        self.targets[j] = self.loops[j].target.samples_deg
        self.has_target[j] = True

    def set_policy(self, j: int, stride: int, W: np.ndarray) -> None:
        self.loops[j].set_policy(stride, W)
        self.W[j] = self.loops[j].policies[int(stride)]
        self.W_stride[j] = int(stride)

    def set_landscape(self, j: int, w: np.ndarray) -> None:
        self.loops[j].set_landscape(w)

    def torque(self, phi: np.ndarray, stride: np.ndarray, theta_m: np.ndarray, assist: bool) -> BatchTorque:
        """ImpedanceLoop.torque of every subject for one sample (one bout, so one ``assist``)."""
        if not assist and self.assisting:
            for lp in self.loops:  # leaving an assisting bout: as each loop forgets its policies
                lp.clear_policies()
            self.W_stride[:] = -1
        self.assisting = assist
        n = self.n
        has = self.has_target
        theta_d_deg = target_at(self.targets, phi)
        theta_d = np.where(has, np.radians(theta_d_deg), theta_m)
        tau, g = np.zeros(n), np.zeros(n)
        source = np.zeros(n, dtype=np.int8)
        ref = np.full(n, math.nan)
        if not assist or not has.any():
            return BatchTorque(tau, g, theta_d, source, ref)
        mine = has & (self.W_stride == stride)
        rows = self._rows(phi)
        g = self._gain(phi, rows)
        error = theta_d_deg - np.degrees(theta_m)
        tau = self._law(error, g)
        tau = np.where(mine, tau, 0.0)
        g = np.where(mine, g, 0.0)
        source = np.where(mine, 1, 0).astype(np.int8)
        ref = np.where(has, theta_d, math.nan)
        for j in np.nonzero(has & ~mine)[0].tolist():  # no policy for this stride: the loop's own fallback
            lp = self.loops[j]
            lp.assisting = assist
            c = lp.torque(float(phi[j]), int(stride[j]), float(theta_m[j]), assist)
            tau[j], g[j], theta_d[j], source[j] = c.tau_nm, c.g, c.theta_d_rad, SOURCES[c.source]
        return BatchTorque(tau, g, theta_d, source, ref)

    def _rows(self, phi: np.ndarray) -> np.ndarray:
        """W_j of each subject's segment of φ (segment_of's operations)."""
        N = self.cfg.N
        x = np.remainder(phi, TWO_PI) * N / TWO_PI
        j = x.astype(np.int64)
        j = np.where(j < N, j, N - 1)
        return self.W[np.arange(self.n), j]

    def _gain(self, phi: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """applied_gain: (4) with the kernels (5), summed in order, capped at ±g_max, then at 0."""
        cfg = self.cfg
        k = -0.5 * float(cfg.mu)
        total = num = 0.0
        for i, c in enumerate(self.centers):
            d = phi - c
            if cfg.kernel_distance == "circular":
                d = np.remainder(d + math.pi, TWO_PI) - math.pi
            p = np.exp(k * (d * d))
            total = total + p
            num = num + p * rows[:, i]
        if not (total > 0.0).all():
            j = int(np.nonzero(~(total > 0.0))[0][0])
            raise ValueError(f"landscape: all {len(self.centers)} kernels vanish at phi = {phi[j]!r} "
                             f"(mu = {cfg.mu!r}): expected a kernel width mu that covers the cycle with P kernels")
        g = num / total
        gm = cfg.g_max
        g = np.where(-gm > g, -gm, g)
        g = np.where(gm < g, gm, g)
        return np.where(0.0 > g, 0.0, g)

    def _law(self, error: np.ndarray, g: np.ndarray) -> np.ndarray:
        """impedance_torque: the dead-band (3), then τ of (1), in the scalar path's operations."""
        cfg = self.cfg
        e = np.abs(error) - float(cfg.deadband_deg)
        dtheta = np.sign(error) * np.where(0.0 > e, 0.0, e)
        x = dtheta * g
        tau = np.sign(dtheta) * float(cfg.tau_max_nm) * -np.expm1(-(x * x))
        return -tau if cfg.field == "enhance" else tau
