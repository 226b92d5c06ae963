"""The per-sample torque of the PI²-AAN force field, as the impedance node computes it (no ROS).

For a sample at phase φ of stride k with measured angle θ_m this applies, in segment j of the
stride, the parameters W_j that the learner chose for stride k (reading note 6, docs/reading_notes.md):
g(φ) = Ψ(φ)ᵀW_j / ΣΨ(φ) (4), capped at g_max, then τ from (1)–(3) with the raw error
θ_d(φ) − θ_m. Outside an assisting bout, or before a target exists, τ is exactly zero
(transparent mode, Sec. III-C).

The impedance node and the in-process harness both call :class:`ImpedanceLoop` with the same
samples in the same order, so they produce the same torques. The loop also owns the lock-step wait
rule (:meth:`ImpedanceLoop.must_wait`): in the graph, whether a sample can be answered yet depends
on whether the learner's policy for its stride has arrived; the in-process loop hands the policy
over before it asks, so it never waits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config import ImpedanceConfig, PolicyWaitConfig
from .impedance import applied_gain, impedance_torque, kernel_centers, segment_of
from .target import Target

__all__ = ["ImpedanceLoop", "TorqueSample"]


@dataclass(slots=True)
class TorqueSample:
    tau_nm: float        # torque command
    g: float             # impedance coefficient applied at this phase (1/deg)
    theta_d_rad: float   # reference θ_d(φ); the measured angle when there is no target yet
    source: str          # "transparent" | "policy" | "fallback" (no policy for this stride)

    @property
    def presented_reference(self) -> float | None:
        """The θ_d (rad) the orthosis presents to the wearer with this command: the reference of
        an assisting field, None while it is transparent (reading note 17)."""
        return None if self.source == "transparent" else self.theta_d_rad


class ImpedanceLoop:
    """Holds the target, the policies per stride and the last landscape; computes τ per sample."""

    def __init__(self, cfg: ImpedanceConfig, wait: PolicyWaitConfig | None = None) -> None:
        self.cfg = cfg
        w = wait if wait is not None else PolicyWaitConfig()
        self.wait_for_policy = w.wait_for_policy
        self.policy_timeout_s = w.policy_timeout_s
        self.N = cfg.N
        self.centers = kernel_centers(cfg.P)
        self._centers = self.centers.tolist()  # the per-sample path works in Python floats
        self.target: Target | None = None
        self.policies: dict[int, np.ndarray] = {}
        self._rows: dict[int, list[list[float]]] = {}  # the policies' rows W_j as lists
        self.landscape_w: np.ndarray | None = None  # last noiseless w: what is kept if the learner goes silent
        self.fallbacks = 0
        self.assisting = False  # the last sample was in an assisting bout
        self.waiting_since: float | None = None  # wall time the held sample started to wait
        self.learner_silent = False  # a wait timed out: answer with the last landscape until a policy comes
        self.policy_timeouts = 0

    # ---- inputs ------------------------------------------------------------------------
    def set_target(self, samples_rad: np.ndarray) -> None:
        """θ_d sampled at φ = 2π s/S (radians). Wrong length or non-finite values → ValueError."""
        samples = np.asarray(samples_rad, dtype=float)
        if samples.ndim != 1 or samples.size != self.cfg.target_samples:
            raise ValueError(
                f"target trajectory: expected {self.cfg.target_samples} samples over the cycle, "
                f"got shape {samples.shape}"
            )
        if not np.all(np.isfinite(samples)):
            raise ValueError("target trajectory: expected finite values, got NaN or inf")
        self.target = Target.from_samples(np.degrees(samples))

    def set_policy(self, stride: int, W: np.ndarray) -> None:
        """The N×P parameters the learner chose for stride k. Wrong shape, NaN or g < 0 → ValueError."""
        W = np.asarray(W, dtype=float)
        if W.shape != (self.N, self.cfg.P):
            raise ValueError(f"stride policy: expected shape ({self.N}, {self.cfg.P}), got {W.shape}")
        if not np.all(np.isfinite(W)):
            raise ValueError("stride policy: expected finite parameters, got NaN or inf")
        self.policies[int(stride)] = W
        self._rows[int(stride)] = W.tolist()
        for old in [k for k in self.policies if k < stride - 2]:
            del self.policies[old]
            del self._rows[old]
        self.learner_silent = False  # the learner speaks again: wait for it again

    def set_landscape(self, w: np.ndarray) -> None:
        w = np.asarray(w, dtype=float)
        if w.shape != (self.cfg.P,) or not np.all(np.isfinite(w)):
            raise ValueError(f"landscape: expected {self.cfg.P} finite values, got shape {w.shape}")
        self.landscape_w = w

    def clear_policies(self) -> None:
        """Forget the policies (leaving an assisting bout): the next bout starts from the learner's reset."""
        self.policies.clear()
        self._rows.clear()
        self.landscape_w = None

    def has_policy(self, stride: int) -> bool:
        return int(stride) in self.policies

    # ---- the lock-step wait rule ----------------------------------------------------------
    def must_wait(self, stride: int, assist: bool, now: float) -> bool:
        """Must the answer to a sample of ``stride`` wait? With ``wait_for_policy`` (lock-step), a
        sample in an assisting bout waits until the policy for its stride, and the target, have
        arrived, so that every run applies the same parameters to the same samples (DESIGN.md,
        per-sample determinism) — unless a wait has timed out and the learner counts as silent.
        ``now`` (wall time, s) starts the wait clock at the first hold."""
        if (assist and self.wait_for_policy and not self.learner_silent
                and (self.target is None or not self.has_policy(stride))):
            if self.waiting_since is None:
                self.waiting_since = now
            return True
        return False

    def wait_timed_out(self, now: float) -> bool:
        """Has the held sample waited more than ``policy_timeout_s``? Then the learner counts as
        silent until its next policy, and the samples are answered with the last landscape."""
        if self.waiting_since is not None and now - self.waiting_since > self.policy_timeout_s:
            self.waiting_since = None
            self.learner_silent = True
            self.policy_timeouts += 1
            return True
        return False

    # ---- the per-sample law ---------------------------------------------------------------
    def torque(self, phi: float, stride: int, theta_m_rad: float, assist: bool) -> TorqueSample:
        """τ for one sample. Non-finite inputs → ValueError (the node drops the sample)."""
        self.waiting_since = None  # the sample is answered: any wait is over
        if not (math.isfinite(phi) and math.isfinite(theta_m_rad)):
            raise ValueError(f"sample: expected finite phase and angle, got phi={phi}, theta_m={theta_m_rad}")
        if not assist and self.assisting:
            # Leaving an assisting bout: forget its policies, so the next bout starts from the
            # learner's reset and never from a stale policy of a stride with the same index.
            self.clear_policies()
        self.assisting = assist
        if self.target is None:
            return TorqueSample(0.0, 0.0, theta_m_rad, "transparent")
        theta_d_deg = self.target.target_at(phi)
        if not assist:
            return TorqueSample(0.0, 0.0, math.radians(theta_d_deg), "transparent")
        rows = self._rows.get(int(stride))
        W_j: list[float] | np.ndarray | None
        source = "policy"
        if rows is None:
            source = "fallback"
            self.fallbacks += 1
            W_j = self._fallback_params()
        else:
            W_j = rows[segment_of(phi, self.N)]
        g = 0.0
        if W_j is not None:  # g >= 0 and capped (reading note 11)
            g = applied_gain(phi, W_j, self._centers, self.cfg.mu, distance=self.cfg.kernel_distance,
                             g_max=self.cfg.g_max)
            g = max(g, 0.0)
        error_deg = theta_d_deg - math.degrees(theta_m_rad)
        tau = float(impedance_torque(error_deg, g, self.cfg.tau_max_nm, self.cfg.deadband_deg, self.cfg.field))
        return TorqueSample(tau, g, math.radians(theta_d_deg), source)

    def _fallback_params(self) -> np.ndarray | None:
        """No policy for this stride: the last noiseless landscape, else the latest policy's mean."""
        if self.landscape_w is not None:
            return self.landscape_w
        if self.policies:
            return self.policies[max(self.policies)].mean(axis=0)
        return None
