"""Many subjects stepped at once: the per-sample arithmetic vectorised over subjects.

:class:`BatchSimulation` runs N :class:`~orthosis_sim.simulation.Simulation` objects in lock-step
(one sample each per :meth:`step`): the plant update, sensors and foot switches are numpy
operations over the N subjects, and so is the stride-level work where it can be
(orthosis_sim.batch_strides: strides planned ahead for many subjects at once, the learner's update
at each boundary on arrays); each subject's own Simulation keeps its person (learner, target) and
random streams. Subject j of a batch produces
bit-identical samples to ``Simulation(cfg, subjects[j], seeds[j])`` driven with the same commands
(the same random streams, consumed in the same order, and the same floating-point operations in
the same order) — a test checks it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .batch_strides import BatchStrides
from .human import Subject
from .simulation import DEG, K_TABLE, NOISE_BLOCK, SensorSample, SimConfig, Simulation, pop_until

__all__ = ["BatchSample", "BatchSimulation"]

_NEVER = np.iinfo(np.int64).max


@dataclass(frozen=True)
class BatchSample:
    """One sample of every subject (arrays of length N; event times per subject)."""

    t: float
    angle_rad: np.ndarray
    velocity_rad_s: np.ndarray
    torque_nm: np.ndarray
    heel_switch: np.ndarray
    toe_switch: np.ndarray
    heel_strikes: list[tuple[float, ...]]
    toe_offs: list[tuple[float, ...]]
    true_phase: np.ndarray
    intended_angle_rad: np.ndarray
    walking: np.ndarray
    true_angle_rad: np.ndarray

    def subject(self, j: int) -> SensorSample:
        """Subject j's sample as a SensorSample."""
        return SensorSample(
            self.t, float(self.angle_rad[j]), float(self.velocity_rad_s[j]), float(self.torque_nm[j]),
            bool(self.heel_switch[j]), bool(self.toe_switch[j]), self.heel_strikes[j], self.toe_offs[j],
            float(self.true_phase[j]), float(self.intended_angle_rad[j]), bool(self.walking[j]),
            float(self.true_angle_rad[j]),
        )


class BatchSimulation:
    """N subjects in the simulated orthosis, one vectorised sample per :meth:`step`."""

    def __init__(self, cfg: SimConfig, subjects: Sequence[Subject], seeds: Sequence[int] | int = 0) -> None:
        n = len(subjects)
        if n < 1:
            raise ValueError("BatchSimulation: expected at least one subject")
        if isinstance(seeds, int):
            seeds = [seeds + j for j in range(n)]
        if len(seeds) != n:
            raise ValueError(f"BatchSimulation: {len(seeds)} seeds for {n} subjects")
        self.cfg = cfg
        self.sims = [Simulation(cfg, s, seed) for s, seed in zip(subjects, seeds)]
        self.n = n
        self.dt = 1.0 / cfg.sample_rate_hz
        self._rate = cfg.sample_rate_hz
        self.k = 0
        self._ar = np.arange(n)
        longest = max(s.stride_time_s for s in subjects) * (1 + 10 * max(s.stride_time_cv for s in subjects) + 0.05)
        self._L = int(math.ceil(longest * cfg.sample_rate_hz)) + 4
        self.strides = BatchStrides(self.sims, self._L)
        self._idx = self.strides.stand_idx
        self._due = 0  # the next sample at which a subject's stride turns over (or one starts walking)
        self._wanted = np.ones(n, dtype=bool)
        self._rows = np.array([s.plant._rows for s in self.sims])  # (n, K+1, 24)
        self._z = np.zeros((n, 4))
        self._entry = np.full(n, K_TABLE, dtype=np.intp)
        self._motor = np.zeros(n)
        # sensor noise, NOISE_BLOCK samples at a time per subject (Simulation._refill_noise, over subjects)
        self._ou_rho = np.array([s._ou_rho for s in self.sims])
        self._ou_in = np.array([s._ou_in for s in self.sims])
        self._motor_last = np.zeros(n)
        self._noise = np.zeros((0, 3, n))
        self._noise_i = 0
        self._q = self.sims[0]._q
        self._vel_a = self.sims[0]._vel_a
        self._q_prev = np.zeros(n)
        self._vel = np.zeros(n)
        self._next_ev = np.full((n, 2), math.inf)
        self._current: BatchSample | None = None

    # ---- public API ----------------------------------------------------------------------
    def set_walking(self, walking: bool | Sequence[bool] | np.ndarray) -> None:
        w = np.broadcast_to(np.asarray(walking, dtype=bool), (self.n,))
        for sim, x in zip(self.sims, w):
            sim.set_walking(bool(x))
        self._wanted = w.copy()
        self._due = 0

    def set_target(self, theta_d_rad) -> None:
        """One target for all subjects, or a sequence of per-subject targets (rad over the cycle)."""
        if theta_d_rad is not None and np.ndim(theta_d_rad) == 2:
            for sim, th in zip(self.sims, theta_d_rad):
                sim.set_target(th)
        else:
            for sim in self.sims:
                sim.set_target(theta_d_rad)

    def sample(self) -> BatchSample:
        if self._current is None:
            self._current = self._measure()
        return self._current

    def step(self, torque_command_nm, reference_rad: np.ndarray | None = None) -> BatchSample:
        """Hold each subject's command for one sample period; returns the next samples.

        ``reference_rad``: the θ_d each command presents (rad, NaN: none), as Simulation.step's."""
        tau = np.asarray(torque_command_nm, dtype=float)
        if tau.shape != (self.n,):
            tau = np.broadcast_to(tau, (self.n,))
        if not np.isfinite(tau).all():
            raise ValueError(f"step: torque commands must be finite, got {tau[~np.isfinite(tau)][:3]}")
        lim = self.cfg.torque_limit_nm
        tau = np.minimum(np.maximum(tau, -lim), lim)  # as Simulation.step: the motor saturates
        self.sample()
        if reference_rad is not None:  # (a standing subject's goes to its row's standing slot, unread)
            ref = np.asarray(reference_rad, dtype=float) / DEG
            self.strides.rec_ref.put(self._idx, np.where(np.isfinite(ref), ref, math.nan))
        r = self._rows[self._ar, self._entry].reshape(self.n, 4, 6)
        x = np.concatenate([self._z, tau[:, None], self._motor[:, None]], axis=1)  # e, de, t, dt, tau, u1
        p = r * x[:, None, :]
        # each new state: r_o·e + r_o+1·de + ... + r_o+5·u1, added left to right as Simulation's plant does
        self._z = p[:, :, 0] + p[:, :, 1] + p[:, :, 2] + p[:, :, 3] + p[:, :, 4] + p[:, :, 5]
        self.k += 1
        self._current = self._measure()
        return self._current

    # ---- internals -------------------------------------------------------------------------
    def _refill_noise(self) -> None:
        """Simulation._refill_noise for every subject: each subject's own stream, the same
        Ornstein–Uhlenbeck recursion m_k = c n_k + ρ m_{k−1} element by element, over subjects."""
        z = np.stack([sim._r_noise.standard_normal((NOISE_BLOCK, 3)) for sim in self.sims], axis=2)  # (B, 3, n)
        c, rho, y = self._ou_in, self._ou_rho, self._motor_last
        m = z[:, 0]
        for b in range(NOISE_BLOCK):
            y = c * m[b] + rho * y
            m[b] = y
        self._motor_last = y
        z[:, 1] *= self.sims[0]._angle_sd
        z[:, 2] *= self.sims[0]._torque_sd
        self._noise = z
        self._noise_i = 0

    def _sync_events(self, j: int) -> None:
        sim = self.sims[j]
        self._next_ev[j, 0] = sim._events_hs[0] if sim._events_hs else math.inf
        self._next_ev[j, 1] = sim._events_to[0] if sim._events_to else math.inf

    def _measure(self) -> BatchSample:
        k = self.k
        t = k / self._rate
        st = self.strides
        if k >= self._due:
            need = np.nonzero(np.where(st.in_stride, k >= st.end, self._wanted))[0]
            for j in st.turn_over(k, need, self._wanted).tolist():
                self._sync_events(j)
            self._due = int(np.where(st.in_stride, st.end, np.where(self._wanted, k + 1, _NEVER)).min())
        ins = st.in_stride
        # flat index of each subject's sample in its stride row (standing: the row's standing slot)
        self._idx = idx = np.where(ins, st.base + k, st.stand_idx)
        th_int = st.th.take(idx)
        self._entry = st.entry.take(idx)
        phase = st.phase.take(idx)
        z = self._z
        theta = th_int + z[:, 0]
        st.rec_th.put(idx, theta)
        st.rec_tau.put(idx, z[:, 2])
        heel = st.heel.take(idx)
        toe = st.toe.take(idx)
        if self._noise_i >= self._noise.shape[0]:
            self._refill_noise()
        noise = self._noise[self._noise_i]
        self._noise_i += 1
        self._motor = noise[0]
        a = theta + noise[1]
        if self._q:
            a = np.rint(a / self._q) * self._q  # np.round's: half to even, as Python's round
        if k == 0:
            self._vel = np.where(ins, st.dth0, 0.0) + z[:, 1]  # (dth_int: Simulation's at the first sample)
        else:
            self._vel = self._vel + self._vel_a * ((a - self._q_prev) / self.dt - self._vel)
        self._q_prev = a
        empty: tuple[float, ...] = ()
        hs = [empty] * self.n
        to = [empty] * self.n
        due = np.nonzero((self._next_ev <= t).any(axis=1))[0]
        for j in due.tolist():
            sim = self.sims[j]
            if sim._events_hs and sim._events_hs[0] <= t:
                hs[j] = pop_until(sim._events_hs, t)
            if sim._events_to and sim._events_to[0] <= t:
                to[j] = pop_until(sim._events_to, t)
            self._sync_events(j)
        return BatchSample(t, a, self._vel, z[:, 2] + noise[2], heel, toe, hs, to, phase, th_int, ins.copy(), theta)
