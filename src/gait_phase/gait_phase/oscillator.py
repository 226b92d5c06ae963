"""A pool of adaptive frequency oscillators that learns the shape and the pace of a periodic signal.

Ronsse et al. (2011), ref. [42] of the paper: oscillator i (i = 1..n) has phase phi_i,
amplitude alpha_i and runs at i·omega; together with an offset alpha_0 they model the
input as theta_hat = alpha_0 + sum_i alpha_i sin(phi_i). With F = theta - theta_hat and
S = max(sum_i alpha_i, amplitude floor) the dynamics are

    d phi_i / dt   = i·omega + nu_phi · F/S · cos(phi_i)
    d omega / dt   =           nu_omega · F/S · cos(phi_1)
    d alpha_i / dt = eta · F · sin(phi_i)
    d alpha_0 / dt = eta · F

Dividing F by S makes the phase and frequency gains independent of the amplitude of
the signal (radians in, no tuning per person). The paper uses the phase of the
fundamental, phi_1, as gait phase (after the heel-strike correction). Integrated with
forward Euler at the fixed sample step, so the same inputs give bit-identical states.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["AdaptiveOscillatorPool"]

TWO_PI = 2.0 * math.pi


class AdaptiveOscillatorPool:
    """State and one-step integration of the oscillator pool (inputs in rad, time in s).

    The state is kept in plain Python floats: with a handful of harmonics, numpy's per-call
    overhead costs more than the arithmetic (this step runs once per sample, 100–1000 Hz, in the
    node and in every subject of a study). ``phi`` and ``alpha`` read and write as numpy arrays.
    """

    def __init__(self, harmonics: int, nu_phi: float, nu_omega: float, eta: float,
                 omega0: float, omega_min: float, omega_max: float, amplitude_floor: float) -> None:
        if harmonics < 1:
            raise ValueError(f"harmonics = {harmonics}: expected at least 1")
        if not 0.0 < omega_min <= omega0 <= omega_max:
            raise ValueError(f"omega0 = {omega0}: expected 0 < omega_min <= omega0 <= omega_max")
        self.n = harmonics
        self.nu_phi = nu_phi
        self.nu_omega = nu_omega
        self.eta = eta
        self.omega0 = omega0
        self.omega_min = omega_min
        self.omega_max = omega_max
        self.amplitude_floor = amplitude_floor
        self._i = [float(i) for i in range(1, harmonics + 1)]
        self.reset()

    def reset(self, theta0: float = 0.0) -> None:
        """Cold start: all phases 0, frequency omega0, no learned shape, offset theta0."""
        self.phase = 0.0  #: unwrapped phase of the fundamental (rad); grows without bound
        self._phi = [0.0] * self.n  # phases of the harmonics, wrapped to [0, 2*pi)
        self.omega = self.omega0
        self._alpha = [0.0] * self.n
        self._amplitude = 0.0  # sum(self._alpha), kept with it: the estimator reads it every sample
        self.alpha0 = theta0
        self.error = 0.0  #: F of the last step (rad)

    @property
    def phi(self) -> np.ndarray:
        """Phases of the harmonics, wrapped to [0, 2*pi) (index 0 = phi_1, unwrapped in `phase`)."""
        return np.array(self._phi)

    @phi.setter
    def phi(self, value) -> None:
        self._phi = [float(x) for x in np.broadcast_to(np.asarray(value, dtype=float), (self.n,))]

    @property
    def alpha(self) -> np.ndarray:
        """Amplitudes of the harmonics (rad), never negative."""
        return np.array(self._alpha)

    @alpha.setter
    def alpha(self, value) -> None:
        self._alpha = [float(x) for x in np.broadcast_to(np.asarray(value, dtype=float), (self.n,))]
        total = 0.0  # summed in order as step() sums it (sum() compensates from Python 3.12 on)
        for a in self._alpha:
            total += a
        self._amplitude = total

    @property
    def amplitude(self) -> float:
        """Summed amplitude of the oscillators, sum_i alpha_i (rad)."""
        return self._amplitude

    def step(self, theta: float, dt: float) -> float:
        """Advance one forward-Euler step of length dt with input theta (rad); returns the phase advance of phi_1."""
        phis = self._phi
        alphas = self._alpha
        sin, cos = math.sin, math.cos
        sin_phi = [sin(x) for x in phis]
        predicted = 0.0  # sum_i alpha_i sin(phi_i)
        for a, s in zip(alphas, sin_phi):
            predicted += a * s
        amplitude = self._amplitude  # sum_i alpha_i
        f = theta - (self.alpha0 + predicted)
        g = f / (amplitude if amplitude > self.amplitude_floor else self.amplitude_floor)
        omega = self.omega
        kphi = self.nu_phi * g
        ef = self.eta * f * dt
        new_phi: list[float] = []
        new_alpha: list[float] = []
        new_amplitude = 0.0
        dphi1 = cos_phi1 = 0.0
        for i, x, a, s in zip(self._i, phis, alphas, sin_phi):
            c = cos(x)
            d = (i * omega + kphi * c) * dt
            if i == 1.0:
                dphi1, cos_phi1 = d, c
            new_phi.append((x + d) % TWO_PI)
            a = a + ef * s
            # Amplitudes stay non-negative: a negative alpha_i is the same model with phi_i + pi,
            # and would flip the sign of the phase coupling.
            a = 0.0 if a < 0.0 else a
            new_alpha.append(a)
            new_amplitude += a
        self._alpha = new_alpha
        self._amplitude = new_amplitude
        self.alpha0 += ef
        self._phi = new_phi
        self.phase += dphi1
        w = omega + self.nu_omega * g * cos_phi1 * dt
        self.omega = self.omega_min if w < self.omega_min else (self.omega_max if w > self.omega_max else w)
        self.error = f
        return dphi1
