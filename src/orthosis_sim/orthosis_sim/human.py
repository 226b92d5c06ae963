"""The simulated person: how they learn (MotorLearner); who they are is orthosis_sim.subject.Subject.

The learning model (docs/person_model.md gives the equations, parameter values and sources):

- **Two-state adaptation per phase bin** (Smith, Ghazizadeh & Shadmehr 2006): the learned
  deviation from the baseline is x = x_f + x_s, updated once per stride (a stride is a trial):
  x_f ← A_f x_f + B_f u,  x_s ← A_s x_s + B_s u  (A_f < A_s, B_f > B_s), the retention factors
  A < 1 being the effort/forgetting term of Emken et al. 2007.
- **Teaching signal** u = κ · ē: the stride's mean error to the target θ_d − θ in the bin, weighed
  by κ ∈ [0, 1], the person's knowledge of the target there. The target is never shown: κ grows
  only while the orthosis' torque is perceptible, and decays with T_κ per second otherwise
  (reading note 14 in docs/reading_notes.md: guidance makes the error perceptible; the knowledge
  outlasts it for a while).
- **Authority and slacking**: κ does not grow toward 1 but toward α = K_h/(K_h + k_r), the share
  of the person's own stiffness K_h in the total stiffness about the trajectory, where k_r is the
  stiffness of the orthosis' field as the person feels it (the slope dτ/de, estimated per bin from
  recent strides). This is the greedy error-and-effort gradient of Emken et al. 2007 with the
  robot in the loop: a stiff field makes the person's own contribution barely change the outcome,
  so it teaches little (slacking, Reinkensmeyer et al. 2009; the guidance hypothesis, Salmoni,
  Schmidt & Walter 1984); a weak field, or none inside the dead-band, leaves α ≈ 1.
- **Rest**: x_f, x_s and κ decay per second of break (time constants τ_f,rest, τ_s,rest, T_κ).

No rclpy here; everything is deterministic given the arrays passed in.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .subject import Subject

__all__ = ["Subject", "MotorLearner", "learn_strides"]


@dataclass
class MotorLearner:
    """Per-phase-bin two-state adaptation with target knowledge and felt-field authority.

    All angles in degrees (the paper's units for errors); torques in N·m.
    """

    subject: Subject
    bins: int = 50
    x_fast: np.ndarray = field(init=False)
    x_slow: np.ndarray = field(init=False)
    knowledge: np.ndarray = field(init=False)
    _m: np.ndarray = field(init=False)  # authority moments per bin: ΣΔx², ΣΔxΔy (weighted)

    def __post_init__(self) -> None:
        if self.bins < 4:
            raise ValueError(f"MotorLearner: bins = {self.bins}: expected >= 4")
        self.x_fast = np.zeros(self.bins)
        self.x_slow = np.zeros(self.bins)
        self.knowledge = np.zeros(self.bins)
        self._m = np.zeros((2, self.bins))
        self._onehot = np.eye(self.bins)
        self._prev: np.ndarray | None = None  # previous stride's bin means (θ, θ_int)

    @property
    def learned_deg(self) -> np.ndarray:
        """x = x_f + x_s per bin (degrees); bin j covers u ∈ [j/bins, (j+1)/bins)."""
        return self.x_fast + self.x_slow

    def learned_at(self, u: np.ndarray) -> np.ndarray:
        """x at cycle fractions u, periodic linear interpolation between bin centres."""
        x = self.learned_deg
        i0, i1, w0, w1 = self.interp_weights(u)
        return x[i0] * w0 + x[i1] * w1

    def interp_weights(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The bins and weights of :meth:`learned_at` at u: x(u) = x[i0]·w0 + x[i1]·w1. They do not
        depend on what is learned, so a batch computes them when it plans a stride."""
        pos = (np.asarray(u) % 1.0) * self.bins - 0.5
        i0 = np.floor(pos).astype(int)
        f = pos - i0
        return i0 % self.bins, (i0 + 1) % self.bins, 1 - f, f

    def authority(self) -> np.ndarray:
        """α per bin: how much of the person's own stride-to-stride variation shows in the ankle.

        The regression slope of Δθ on Δθ_int between consecutive strides (exponentially weighted
        over ``field_memory_strides``), clipped to [0, 1]. Without a field (or inside the
        dead-band) the ankle goes where the person intends: α = 1. A stiff field attenuates the
        person's own changes by K_h/(K_h + k_r): α → 0 — the person's effort barely changes the
        outcome (Emken et al. 2007's greedy error-and-effort gradient with the robot in the loop).
        """
        return _authority(self._m)

    def end_stride(
        self,
        bin_idx: np.ndarray,
        error_deg: np.ndarray | None,
        torque_nm: np.ndarray,
        stride_s: float,
        angle_deg: np.ndarray,
        intended_deg: np.ndarray,
    ) -> None:
        """Update after one stride from its samples (bin, error θ_d − θ or None, felt torque,
        ankle angle, intended angle; degrees and N·m). A NaN error marks a sample whose target the
        person did not meet (no guidance presented it): it teaches nothing.

        Order (docs/person_model.md): authority α → knowledge κ → two-state update. With no target
        known to the world (error None) nothing is taught; retention still applies.
        """
        sums = self._bin_sums(bin_idx, error_deg, torque_nm, angle_deg, intended_deg)
        learn_strides([self], sums[None], [error_deg is not None], [stride_s])

    def _bin_sums(self, bin_idx: np.ndarray, error_deg: np.ndarray | None, torque_nm: np.ndarray,
                  angle_deg: np.ndarray, intended_deg: np.ndarray) -> np.ndarray:
        """Per-bin sums of (1, τ, θ, θ_int, e, taught) in one product with the stride's one-hot bin matrix."""
        w = np.empty((6, bin_idx.size))
        w[0] = 1.0
        w[1] = torque_nm
        w[2] = angle_deg
        w[3] = intended_deg
        if error_deg is None:
            w[4] = 0.0
            w[5] = 0.0
        else:
            taught = np.isfinite(error_deg)
            w[4] = np.where(taught, error_deg, 0.0)
            w[5] = taught
        return w @ self._onehot[bin_idx]

    def rest(self, seconds: float) -> None:
        """Decay during a break (treadmill off): per second, not per stride."""
        if seconds <= 0:
            return
        s = self.subject
        self.x_fast *= math.exp(-seconds / s.tau_fast_rest_s)
        self.x_slow *= math.exp(-seconds / s.tau_slow_rest_s)
        self.knowledge *= math.exp(-seconds / s.knowledge_tau_s)


def _authority(m: np.ndarray) -> np.ndarray:
    """α from the moments m[..., 0, :] = ΣΔx², m[..., 1, :] = ΣΔxΔy (MotorLearner.authority)."""
    sxx, sxy = m[..., 0, :], m[..., 1, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        a = np.where(sxx > 1e-6, sxy / sxx, 1.0)
    return np.clip(a, 0.0, 1.0, out=a)


def _rows(arrays: list[np.ndarray]) -> np.ndarray:
    return arrays[0][None] if len(arrays) == 1 else np.stack(arrays)


def learn_strides(learners: Sequence[MotorLearner], sums: np.ndarray, taught: Sequence[bool],
                  stride_s: Sequence[float]) -> None:
    """MotorLearner.end_stride's update of several learners at once, row r for learners[r], from
    the stride's bin sums of (1, τ, θ, θ_int, e, taught) (MotorLearner._bin_sums); ``taught[r]``:
    an error was given. Element by element the operations of one learner, so the same bits.

    Order (docs/person_model.md): authority α → knowledge κ → two-state update.
    """
    subj = [lr.subject for lr in learners]
    c = np.array([(s.torque_perception_nm, s.knowledge_rate, s.slack_rate, s.a_fast, s.b_fast, s.a_slow, s.b_slow,
                   math.exp(-1.0 / s.field_memory_strides), math.exp(-t / s.knowledge_tau_s))
                  for s, t in zip(subj, stride_s)]).T[:, :, None]  # (9, rows, 1)
    cnt = sums[:, 0]
    means = sums[:, 1:4] * (1.0 / np.maximum(cnt, 1.0))[:, None]  # bin means of τ, θ, θ_int
    tau_mean = means[:, 0]
    cur = np.where((cnt > 0)[:, None], means[:, 1:], np.nan)  # θ, θ_int (NaN: bin not seen)
    # authority's moments: the ankle's response (θ) to the person's own change of intent (θ_int)
    # between consecutive strides, with a memory of field_memory_strides
    m = _rows([lr._m for lr in learners]).copy()
    had = [lr._prev is not None for lr in learners]
    if any(had):
        d = cur - _rows([lr._prev if lr._prev is not None else cur[r] for r, lr in enumerate(learners)])  # Δθ, Δθ_int
        fin = np.isfinite(d)
        ok = fin[:, 0] & fin[:, 1] & np.array(had)[:, None]
        m *= np.where(ok, c[7], 1.0)[:, None]
        m += np.where(ok[:, None], d[:, 1:2] * d[:, ::-1], 0.0)  # Δx² and ΔxΔy, x = θ_int, y = θ
    alpha = _authority(m)
    # knowledge of the target: grows toward α while the torque is perceptible, decays with T_κ
    perceptible = 1.0 - np.exp(-((tau_mean / c[0]) ** 2))
    k = _rows([lr.knowledge for lr in learners]).copy()
    k += c[1] * perceptible * (alpha - k)
    k *= c[8]
    np.clip(k, 0.0, 1.0, out=k)
    # two-state adaptation (Smith 2006) on the knowledge-weighted error; the greedy gradient of
    # e² + λx² w.r.t. x: ∂e/∂x = −α (Emken 2007). Without a target nothing is taught (u = 0).
    u = k * alpha * (sums[:, 4] / np.maximum(sums[:, 5], 1.0))
    if not all(taught):
        u = np.where(np.array(taught)[:, None], u, 0.0)
    # slacking: where the orthosis is felt doing the work, the person's own contribution is
    # dropped at slack_rate per stride (Reinkensmeyer et al. 2009; the effort term of Emken 2007)
    keep = 1.0 - c[2] * perceptible
    x_fast = (c[3] * keep) * _rows([lr.x_fast for lr in learners]) + c[4] * u
    x_slow = (c[5] * keep) * _rows([lr.x_slow for lr in learners]) + c[6] * u
    for r, lr in enumerate(learners):
        lr.x_fast, lr.x_slow, lr.knowledge, lr._m, lr._prev = x_fast[r], x_slow[r], k[r], m[r], cur[r]
