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
from dataclasses import dataclass, field

import numpy as np

from .subject import Subject

__all__ = ["Subject", "MotorLearner"]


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
        sxx, sxy = self._m
        a = np.ones(self.bins)
        np.divide(sxy, sxx, out=a, where=sxx > 1e-6)
        return np.clip(a, 0.0, 1.0, out=a)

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
        s = self.subject
        sums = self._bin_sums(bin_idx, error_deg, torque_nm, angle_deg, intended_deg)
        cnt = sums[0]
        means = sums[1:4] * (1.0 / np.maximum(cnt, 1.0))  # bin means of τ, θ, θ_int
        tau_mean = means[0]
        self._track_response(np.where(cnt > 0, means[1:], np.nan))  # θ, θ_int (NaN: bin not seen)
        alpha = self.authority()
        # knowledge of the target: grows toward α while the torque is perceptible, decays with T_κ
        perceptible = 1.0 - np.exp(-((tau_mean / s.torque_perception_nm) ** 2))
        k = self.knowledge
        k += s.knowledge_rate * perceptible * (alpha - k)
        k *= math.exp(-stride_s / s.knowledge_tau_s)
        np.clip(k, 0.0, 1.0, out=k)
        # two-state adaptation (Smith 2006) on the knowledge-weighted error
        if error_deg is not None:
            e_bar = sums[4] / np.maximum(sums[5], 1.0)
            u = k * alpha * e_bar  # greedy gradient of e² + λx² w.r.t. x: ∂e/∂x = −α (Emken 2007)
        else:
            u = 0.0
        # slacking: where the orthosis is felt doing the work, the person's own contribution is
        # dropped at slack_rate per stride (Reinkensmeyer et al. 2009; the effort term of Emken 2007)
        keep = 1.0 - s.slack_rate * perceptible
        self.x_fast = (s.a_fast * keep) * self.x_fast + s.b_fast * u
        self.x_slow = (s.a_slow * keep) * self.x_slow + s.b_slow * u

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

    def _track_response(self, means: np.ndarray) -> None:
        """Authority's moments: the closed-loop response of the ankle (bin means θ, ``means[0]``) to
        the person's own stride-to-stride change of intent (θ_int, ``means[1]``), with a memory of
        field_memory_strides."""
        lam = math.exp(-1.0 / self.subject.field_memory_strides)
        if self._prev is not None:
            d = means - self._prev  # Δθ, Δθ_int
            fin = np.isfinite(d)
            ok = fin[0] & fin[1]
            self._m *= np.where(ok, lam, 1.0)
            self._m += np.where(ok, d[1] * d[::-1], 0.0)  # Δx² and ΔxΔy, x = θ_int, y = θ
        self._prev = means

    def rest(self, seconds: float) -> None:
        """Decay during a break (treadmill off): per second, not per stride."""
        if seconds <= 0:
            return
        s = self.subject
        self.x_fast *= math.exp(-seconds / s.tau_fast_rest_s)
        self.x_slow *= math.exp(-seconds / s.tau_slow_rest_s)
        self.knowledge *= math.exp(-seconds / s.knowledge_tau_s)
