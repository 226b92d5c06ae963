"""The strides of N simulated persons, planned together: the stride-level work of a BatchSimulation.

What one Simulation does at a stride boundary (simulation.Simulation._prepare) splits in three:

1. **draws** (stride_plan.StrideSource): duration, push-off shift, shape knots, foot-switch draws —
   independent of everything; a subject's next stride is taken as soon as its current one starts.
2. **plan**: once the stride's start is known (the end of the current one, while walking on), its
   sample grid u, baseline angles (gait_variability.stride_angles_rows), stiffness-table entries,
   learning bins, the learner's interpolation weights and the foot-switch timeline. These do not
   depend on what the person has learned, so they are computed for many subjects in one set of
   array operations, ahead (when PLAN_SHARE of the subjects wait for one, or when a stride must start
   and its plan is missing: after a break).
3. **start**: at the boundary, the learner's update of the stride that ended (simulation.teach) and
   the learned deviation added to the planned angles, for all subjects whose stride turns over at
   that sample at once.

Every step does, per subject, the floating-point operations Simulation does, in the same order; the
random streams are consumed in the same order. Subject j of a batch is thus bit-identical to its own
Simulation (tests/orthosis_sim/test_sim_batch.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .gait_variability import stride_angles_rows
from .human import learn_strides
from .normative_gait import interp_periodic
from .simulation import BELOW_ONE, DEG, K_TABLE, TWO_PI, Simulation, teaching_error
from .stride_plan import StrideDraw

__all__ = ["BatchStrides", "PLAN_SHARE"]

#: plan the waiting subjects' next strides once this share of the batch waits (amortises the
#: array operations over many subjects, well before the first of them needs its plan)
PLAN_SHARE = 0.5
_NEVER = np.iinfo(np.int64).max
_OPEN = (math.inf, math.inf)  # a switch that never closes (its contact missed)


class BatchStrides:
    """Per-stride state of N subjects as (N, L + 1) arrays: the current stride (what the per-sample
    loop reads at flat index :attr:`base` + k), its records, and the planned next stride. Column L
    is a standing subject's: what it reads there is the standing posture, what it writes is unread."""

    def __init__(self, sims: Sequence[Simulation], L: int) -> None:
        n = len(sims)
        self.sims = list(sims)
        cfg = sims[0].cfg
        self.n, self.L = n, L
        self._rate = cfg.sample_rate_hz
        self._bins = cfg.learning_bins
        self._frame = cfg.teaching_frame
        # current stride, as the per-sample loop reads it
        w = L + 1
        self.th = np.zeros((n, w))                           # intended angle (rad)
        self.entry = np.full((n, w), K_TABLE, dtype=np.intp)  # stiffness-table entry
        self.phase = np.zeros((n, w))                        # true phase (rad)
        self.heel = np.ones((n, w), dtype=bool)              # foot-switch states
        self.toe = np.ones((n, w), dtype=bool)
        self.stand_idx = np.arange(n) * w + L                # a standing subject's flat index
        self.base = self.stand_idx.copy()                    # flat index of sample k: base + k (in a stride)
        self.dth0 = np.zeros(n)                              # intended slope at a stride's first sample (rad/s)
        self.k0 = np.zeros(n, dtype=np.int64)
        self.end = np.full(n, _NEVER, dtype=np.int64)       # first sample after the current stride
        self.in_stride = np.zeros(n, dtype=bool)
        self.th[:, L] = [s._stand_th for s in sims]
        self.rec_th = np.zeros((n, w))                       # ankle angle of each sample (rad)
        self.rec_tau = np.zeros((n, w))                      # plant torque of each sample
        self.rec_ref = np.full((n, w), math.nan)             # θ_d presented with its command (deg, NaN: none)
        self._u = np.zeros((n, L))
        self._lbin = np.zeros((n, L), dtype=np.intp)
        self._t0 = [0.0] * n                                 # the current stride's start (s) and duration
        self._dur = [0.0] * n
        self._stand_since = [0.0] * n
        # the planned next stride
        self._draw: list[StrideDraw | None] = [None] * n
        self._next_t0 = np.full(n, math.nan)                 # its start (NaN: no draw taken yet)
        self._planned = np.zeros(n, dtype=bool)              # its grid is planned for _next_t0
        self._waiting: list[int] = []                        # drawn, not planned
        self._pf = np.zeros((n, 5, L))                      # planned: baseline angle, u, phase, w0, w1
        self._pint = np.zeros((n, 4, L), dtype=np.intp)     # planned: entry, learning bin, i0, i1
        self._p_switch = np.zeros((n, 2, L), dtype=bool)    # planned: heel, toe switch states
        self._p_k0 = np.zeros(n, dtype=np.int64)
        self._p_n = np.zeros(n, dtype=np.int64)
        self._timeline: list = [None] * n
        grids = [(s._base, s._env, s._bump) for s in sims]
        self._grids = tuple(np.stack([g[i] for g in grids]) for i in range(3))
        self._dbase = [s._dbase for s in sims]
        self._share = max(1, int(PLAN_SHARE * n))

    def turn_over(self, k: int, need: np.ndarray, wanted: np.ndarray) -> np.ndarray:
        """Sample k: end the strides of the subjects in ``need`` that are over (learning), start the
        next where walking is wanted (or a first one for those standing), or let them stand.
        Returns the subjects whose stride started (their event lists changed)."""
        t = k / self._rate
        starts: list[int] = []
        t0s: list[float] = []
        ending = [j for j in need.tolist() if self.in_stride[j]]
        if ending:
            self._learn(k, ending)
        for j in need.tolist():
            sim = self.sims[j]
            if self.in_stride[j]:
                end = self._t0[j] + self._dur[j]
                if wanted[j]:
                    starts.append(j)
                    t0s.append(end)
                    continue
                self.in_stride[j] = False
                self.end[j] = _NEVER
                self._stand_since[j] = end
                self.th[j, self.L] = sim._standing_angle()
                self.base[j] = self.stand_idx[j]
            else:  # standing, and walking is wanted: rest, then a stride from now
                sim.learner.rest(t - self._stand_since[j])
                starts.append(j)
                t0s.append(t)
        if starts:
            self._start(k, np.array(starts), t0s)
        if len(self._waiting) >= self._share:
            self._plan(self._waiting)
        return np.array(starts, dtype=np.intp)

    def _learn(self, k: int, ending: list[int]) -> None:
        """The learners' update for the strides that ended at sample k, all at once (human.learn_strides)."""
        sums, taught, durs = [], [], []
        for j in ending:
            sim = self.sims[j]
            m = k - int(self.k0[j])
            th, err = teaching_error(self._frame, sim._target_deg, self._u[j, :m], self.rec_th[j, :m],
                                     self.rec_ref[j, :m])
            sums.append(sim.learner._bin_sums(self._lbin[j, :m], err, self.rec_tau[j, :m], th,
                                              self.th[j, :m] * (1.0 / DEG)))
            taught.append(err is not None)
            durs.append(self._dur[j])
        learn_strides([self.sims[j].learner for j in ending], np.stack(sums), taught, durs)

    def _start(self, k: int, js: np.ndarray, t0s: list[float]) -> None:
        missing = []
        for j, t0 in zip(js.tolist(), t0s):
            if not (self._planned[j] and self._next_t0[j] == t0):  # not planned, or for another start
                if self._draw[j] is None:  # the first stride
                    self._draw[j] = self.sims[j]._strides.next()
                self._next_t0[j] = t0
                missing.append(j)
        if missing:  # the plans not made ahead (the first stride, after a break), with those waiting
            self._plan(sorted(set(missing).union(self._waiting)))
        for j in js.tolist():  # row by row: a handful of subjects a sample, where basic indexing is cheapest
            self._begin(j, k)
        self._waiting.extend(js.tolist())

    def _begin(self, j: int, k: int) -> None:
        """Subject j's planned stride becomes its current one at sample k."""
        n, k0 = int(self._p_n[j]), int(self._p_k0[j])
        if n < 1 or k0 > k:
            raise RuntimeError(f"subject {j}'s stride does not hold sample {k} (stride time too short)")
        pf, pint = self._pf[j], self._pint[j]
        # the learned deviation, fixed at the stride's start (Simulation._new_stride: th += learner.learned_at(u))
        sim = self.sims[j]
        x = sim.learner.learned_deg
        th = pf[0] + (x[pint[2]] * pf[3] + x[pint[3]] * pf[4])
        L = self.L
        self.th[j, :L] = th * DEG
        self.entry[j, :L] = pint[0]
        self._lbin[j] = pint[1]
        self._u[j] = pf[1]
        self.phase[j, :L] = pf[2]
        self.heel[j, :L] = self._p_switch[j, 0]
        self.toe[j, :L] = self._p_switch[j, 1]
        self.rec_ref[j] = math.nan
        self.k0[j] = k0
        self.base[j] = self.stand_idx[j] - L - k0
        self.end[j] = k0 + n
        self.in_stride[j] = True
        d = self._draw[j]
        t0 = float(self._next_t0[j])
        self._t0[j] = t0
        self._dur[j] = d.dur
        self._next_t0[j] = t0 + d.dur  # the next stride's start, while walking on
        self._planned[j] = False
        if k0 == 0:  # only the very first sample reads the intended slope (Simulation._measure)
            self.dth0[j] = self._first_slope(j, th[:n], pf[1, :n], d.dur)
        tl = self._timeline[j]
        sim._events_hs.extend(tl.heel_strikes)
        sim._events_to.extend(tl.toe_offs)
        sim._events_hs.sort()
        sim._events_to.sort()
        self._draw[j] = sim._strides.next()  # the next stride's draws now; its plan when enough wait

    def _first_slope(self, j: int, th: np.ndarray, u: np.ndarray, dur: float) -> float:
        """Simulation._new_stride's slope of the intended angle at the stride's first sample (rad/s)."""
        slope = np.gradient(th, u) if th.size >= 2 else interp_periodic(self._dbase[j], u)
        return float((slope * (DEG / dur))[0])

    def _plan(self, rows: list[int]) -> None:
        """Plan the next stride of these subjects (their draw taken, their start _next_t0 known):
        Simulation._new_stride's grid, baseline angles and lookups, as (P, L) array operations."""
        if not rows:
            return
        R = np.array(rows, dtype=np.intp)
        draws = [self._draw[j] for j in rows]
        t0 = self._next_t0[R]
        dur = np.array([d.dur for d in draws])
        rate = self._rate
        k0 = np.ceil(t0 * rate - 1e-9).astype(np.int64)
        k1 = np.ceil((t0 + dur) * rate - 1e-9).astype(np.int64)  # first sample of the next stride
        n = np.maximum(0, k1 - k0)
        if (n > self.L).any():
            raise RuntimeError(f"a stride of {int(n.max())} samples exceeds the batch buffer ({self.L})")
        tk = (k0[:, None] + np.arange(self.L)) / rate  # each sample's time, k / rate
        u = (tk - t0[:, None]) / dur[:, None]
        np.clip(u, 0.0, BELOW_ONE, out=u)
        pf = np.empty((R.size, 5, self.L))
        pf[:, 0] = stride_angles_rows(u, *self._grids, np.array([d.shift for d in draws]),
                                      np.stack([d.knots for d in draws]), R)
        pint = np.empty((R.size, 4, self.L), dtype=np.intp)
        pint[:, 2], pint[:, 3], pf[:, 3], pf[:, 4] = self.sims[rows[0]].learner.interp_weights(u)
        pf[:, 1] = u
        pf[:, 2] = TWO_PI * u
        pint[:, 0] = np.minimum((u * K_TABLE).astype(int), K_TABLE - 1)
        pint[:, 1] = np.minimum((u * self._bins).astype(int), self._bins - 1)
        self._pf[R] = pf
        self._pint[R] = pint
        self._p_k0[R] = k0
        self._p_n[R] = n
        sw = np.empty((R.size, 4))
        for r, (j, d, a) in enumerate(zip(rows, draws, t0.tolist())):
            self._timeline[j] = tl = self.sims[j].switches.timeline(a, d.dur, d.toe, d.ev_uniform, d.ev_normal)
            sw[r] = (*(tl.heel_closed or _OPEN), *(tl.toe_closed or _OPEN))
        closed = (sw[:, ::2, None] <= tk[:, None]) & (tk[:, None] < sw[:, 1::2, None])  # heel, toe: close <= t < open
        self._p_switch[R] = closed
        self._planned[R] = True
        waiting = set(rows)
        self._waiting = [j for j in self._waiting if j not in waiting]
