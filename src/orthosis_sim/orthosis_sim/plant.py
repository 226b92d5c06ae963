"""Ankle + orthosis dynamics, one degree of freedom, with the orthosis' inner torque loop.

    I ë = −K_h(φ) e − B_h(φ) ė + τ_o + d,       e = θ − θ_int            (limb)
    τ̈_o = ω_t² (τ_cmd − τ_o) − 2 ζ_t ω_t τ̇_o                              (torque loop)

θ is the ankle angle, θ_int the person's intended trajectory. The person drives their ankle
along θ_int with a feed-forward torque I θ̈_int (they walk with the orthosis on, so their internal
model includes its inertia) plus their own joint impedance K_h, B_h about it (Hogan 1984;
phase-dependent values: Lee & Hogan 2015, Rouse et al. 2014), so only the tracking error e is
dynamic: the orthosis torque τ_o and the motor noise d push the ankle off the intended path. The
torque loop — load cells and the myRIO's 400 Hz loop in the paper — is a closed loop of bandwidth
ω_t/2π and damping ζ_t (a Bowden-cable drive: ~10–20 Hz).

Integration: the exact zero-order-hold discretisation at the fixed physics step h = 1/physics_rate
(≥ 1 kHz), composed over the n = physics_rate/sample_rate steps of one sensor period with K_h, B_h,
τ_cmd and d held over the period. K_h(φ) is tabulated on a phase grid, so one sample costs one
4×4 update; :meth:`substep_matrices` gives the single physics step for a reference check.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["AnklePlant"]


def _continuous(k: float, b: float, inertia: float, w_t: float, z_t: float) -> tuple[np.ndarray, np.ndarray]:
    a = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-k / inertia, -b / inertia, 1.0 / inertia, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, -w_t * w_t, -2.0 * z_t * w_t],
        ]
    )
    bm = np.array([[0.0, 0.0], [0.0, 1.0 / inertia], [0.0, 0.0], [w_t * w_t, 0.0]])  # inputs: τ_cmd, d
    return a, bm


def _zoh(mats: list[tuple[np.ndarray, np.ndarray]], h: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Zero-order-hold (Φ_h, Γ_h) of each (A, B): the exponential of [[A, B], [0, 0]]·h, all in one
    stacked expm (the same bits as one call per matrix, checked in tests/orthosis_sim/test_sim_core.py;
    one call per table entry was most of the set-up of a batch of subjects)."""
    from scipy.linalg import expm  # imported here: keeps `--help` and start-up light

    m = np.zeros((len(mats), 6, 6))
    for i, (a, bm) in enumerate(mats):
        m[i, :4, :4] = a
        m[i, :4, 4:] = bm
    e = expm(m * h)
    return [(e[i, :4, :4], e[i, :4, 4:]) for i in range(len(mats))]


class AnklePlant:
    """Tracking-error dynamics of the ankle in the orthosis; state z = [e (rad), ė, τ_o (N·m), τ̇_o]."""

    def __init__(
        self,
        stiffness_nm_rad: np.ndarray,
        damping_nms_rad: np.ndarray,
        inertia_kgm2: float,
        torque_bandwidth_hz: float,
        torque_damping_ratio: float,
        physics_rate_hz: float,
        sample_rate_hz: float,
    ) -> None:
        """``stiffness``/``damping`` are tabulated on a phase grid u = i/len (the last entry may be
        appended by the caller for standing); one transition is precomputed per entry."""
        n = physics_rate_hz / sample_rate_hz
        if abs(n - round(n)) > 1e-9 or round(n) < 1:
            raise ValueError(
                f"physics_rate_hz = {physics_rate_hz} must be an integer multiple of sample_rate_hz = {sample_rate_hz}"
            )
        self.substeps = int(round(n))
        self.h = 1.0 / physics_rate_hz
        self.inertia = inertia_kgm2
        self.w_t = 2.0 * math.pi * torque_bandwidth_hz
        self.z_t = torque_damping_ratio
        self.k = np.asarray(stiffness_nm_rad, dtype=float)
        self.b = np.asarray(damping_nms_rad, dtype=float)
        self.phi_sub: list[np.ndarray] = []
        self.gam_sub: list[np.ndarray] = []
        rows = []
        mats = [_continuous(k, b, inertia_kgm2, self.w_t, self.z_t) for k, b in zip(self.k, self.b)]
        for ph, ga in _zoh(mats, self.h):
            self.phi_sub.append(ph)
            self.gam_sub.append(ga)
            # compose the n fixed steps of one sample: z ← Φ^n z + (Σ Φ^i) Γ u
            phn = np.eye(4)
            gan = np.zeros((4, 2))
            for _ in range(self.substeps):
                gan = ph @ gan + ga
                phn = ph @ phn
            rows.append(np.concatenate([phn, gan], axis=1).ravel().tolist())
        # Python floats: a 4×6 update in plain arithmetic beats numpy call overhead per sample
        self._rows = rows
        self.z = [0.0, 0.0, 0.0, 0.0]

    def substep_matrices(self, entry: int) -> tuple[np.ndarray, np.ndarray]:
        """(Φ_h, Γ_h) of one physics step h for table entry ``entry`` (reference integration)."""
        return self.phi_sub[entry], self.gam_sub[entry]

    def step(self, entry: int, torque_cmd_nm: float, noise_nm: float) -> list[float]:
        """Advance one sensor period with K_h, B_h of table entry ``entry``; returns the new state."""
        r = self._rows[entry]
        e, de, t, dt = self.z
        u0, u1 = torque_cmd_nm, noise_nm
        self.z = [
            r[0] * e + r[1] * de + r[2] * t + r[3] * dt + r[4] * u0 + r[5] * u1,
            r[6] * e + r[7] * de + r[8] * t + r[9] * dt + r[10] * u0 + r[11] * u1,
            r[12] * e + r[13] * de + r[14] * t + r[15] * dt + r[16] * u0 + r[17] * u1,
            r[18] * e + r[19] * de + r[20] * t + r[21] * dt + r[22] * u0 + r[23] * u1,
        ]
        return self.z
