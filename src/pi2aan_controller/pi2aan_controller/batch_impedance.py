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

from gait_common.row_sum import row_sum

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
    return _TargetTable(samples).at(np.remainder(phi, TWO_PI))


class _TargetTable:
    """Each subject's θ_d samples (deg) as a row of S + 1 (the first sample repeated at the end, so
    that the interpolation's right neighbour is one index on, where Target.target_at wraps it)."""

    def __init__(self, samples: np.ndarray) -> None:
        n, S = samples.shape
        self.S = S
        self.table = np.concatenate([samples, samples[:, :1]], axis=1)
        self.flat = self.table.reshape(-1)
        self.base = np.arange(n, dtype=np.int64) * (S + 1)

    def set(self, j: int, samples: np.ndarray) -> None:
        self.table[j, :-1] = samples
        self.table[j, -1] = samples[0]

    def at(self, phi_wrapped: np.ndarray) -> np.ndarray:
        """θ_d (deg) at φ % 2π: x = (φ % 2π)·S/2π, i = int(x), v_i + (x − i)(v_(i+1) − v_i)."""
        S = self.S
        x = phi_wrapped * S
        x /= TWO_PI
        i = x.astype(np.int64)
        f = x - i
        i %= S
        i += self.base
        v = self.flat.take(i)
        i += 1
        d = self.flat.take(i)
        d -= v
        d *= f
        d += v
        return d


class BatchImpedance:
    """N impedance loops with one configuration; :meth:`torque` for all of them per sample."""

    def __init__(self, cfg: ImpedanceConfig, n: int) -> None:
        self.cfg = cfg
        self.n = n
        self.loops = [ImpedanceLoop(cfg) for _ in range(n)]
        self.centers = self.loops[0]._centers
        self._centers_col = np.asarray(self.centers, dtype=float)[:, None]
        self.targets = _TargetTable(np.zeros((n, cfg.target_samples)))
        self.has_target = np.zeros(n, dtype=bool)
        self._targets_all = self._targets_any = False
        self.W = np.zeros((n, cfg.N, cfg.P))
        self._W_rows = self.W.reshape(n * cfg.N, cfg.P)
        self._W_base = np.arange(n, dtype=np.int64) * cfg.N
        self.W_stride = np.full(n, -1, dtype=np.int64)  # stride of the latest policy in W; -1: none
        self.assisting = False

    def set_target(self, j: int, samples_rad: np.ndarray) -> None:
        self.loops[j].set_target(samples_rad)
        self.targets.set(j, self.loops[j].target.samples_deg)
        self.has_target[j] = True
        self._targets_all, self._targets_any = bool(self.has_target.all()), True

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
        if not self._targets_any:
            return BatchTorque(np.zeros(n), np.zeros(n), theta_m.copy(), np.zeros(n, dtype=np.int8),
                               np.full(n, math.nan))
        has = self.has_target
        wrapped = np.remainder(phi, TWO_PI)
        theta_d_deg = self.targets.at(wrapped)
        theta_d = np.radians(theta_d_deg)
        if not self._targets_all:
            np.copyto(theta_d, theta_m, where=~has)
        if not assist:
            return BatchTorque(np.zeros(n), np.zeros(n), theta_d, np.zeros(n, dtype=np.int8), np.full(n, math.nan))
        mine = self.W_stride == stride
        if not self._targets_all:
            mine &= has
        g = self._gain(phi, self._rows(wrapped))
        error = theta_d_deg - np.degrees(theta_m)
        tau = self._law(error, g)
        if self._targets_all:
            ref = theta_d.copy()
        else:
            ref = np.where(has, theta_d, math.nan)
        source = mine.astype(np.int8)
        if np.count_nonzero(mine) == n:  # count_nonzero: cheaper than .all()
            return BatchTorque(tau, g, theta_d, source, ref)
        other = ~mine
        np.copyto(tau, 0.0, where=other)
        np.copyto(g, 0.0, where=other)
        other &= has
        for j in other.nonzero()[0].tolist():  # no policy for this stride: the loop's own fallback
            lp = self.loops[j]
            lp.assisting = assist
            c = lp.torque(float(phi[j]), int(stride[j]), float(theta_m[j]), assist)
            tau[j], g[j], theta_d[j], source[j] = c.tau_nm, c.g, c.theta_d_rad, SOURCES[c.source]
        return BatchTorque(tau, g, theta_d, source, ref)

    def _rows(self, wrapped: np.ndarray) -> np.ndarray:
        """W_j of each subject's segment of φ (segment_of's operations on φ % 2π), one row per subject."""
        N = self.cfg.N
        x = wrapped * N
        x /= TWO_PI
        j = x.astype(np.int64)
        np.minimum(j, N - 1, out=j)  # j if j < N else N - 1: φ % 2π can round up to 2π
        j += self._W_base
        return self._W_rows.take(j, axis=0)

    def _gain(self, phi: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """applied_gain: (4) with the kernels (5) as a (P, N) array, summed over the kernels in order,
        capped at g_max, then at 0."""
        cfg = self.cfg
        d = phi - self._centers_col  # φ − φ_i, one row per kernel
        if cfg.kernel_distance == "circular":
            d += math.pi
            np.remainder(d, TWO_PI, out=d)
            d -= math.pi
        np.multiply(d, d, out=d)
        d *= -0.5 * float(cfg.mu)
        psi = np.exp(d, out=d)
        total = row_sum(psi)
        if np.count_nonzero(total > 0.0) != self.n:
            j = int(np.nonzero(~(total > 0.0))[0][0])
            raise ValueError(f"landscape: all {len(self.centers)} kernels vanish at phi = {phi[j]!r} "
                             f"(mu = {cfg.mu!r}): expected a kernel width mu that covers the cycle with P kernels")
        psi *= rows.T
        g = row_sum(psi)
        g /= total
        # max(min(max(g, -g_max), g_max), 0.0) with g_max > 0 (its configured range): the lower cap at
        # -g_max is then covered by the cap at 0, and minimum with a non-zero bound gives min's bits
        np.minimum(g, cfg.g_max, out=g)
        np.copyto(g, 0.0, where=g < 0.0)
        return g

    def _law(self, error: np.ndarray, g: np.ndarray) -> np.ndarray:
        """impedance_torque: the dead-band (3), then τ of (1), in the scalar path's operations."""
        cfg = self.cfg
        e = np.abs(error)
        e -= float(cfg.deadband_deg)
        np.copyto(e, 0.0, where=e < 0.0)  # max(e, 0.0)
        dtheta = np.sign(error)
        dtheta *= e
        x = dtheta * g
        np.multiply(x, x, out=x)
        np.negative(x, out=x)
        np.expm1(x, out=x)
        np.negative(x, out=x)
        tau = np.sign(dtheta)
        tau *= float(cfg.tau_max_nm)
        tau *= x
        return np.negative(tau, out=tau) if cfg.field == "enhance" else tau
