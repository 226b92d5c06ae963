"""The PI²-AAN learner (Sec. II-B, II-C, Algorithm 1), driven stride by stride.

For every finished stride it receives the per-segment RMS raw tracking error
(reading note 2 in docs/reading_notes.md) and a validity flag, and answers with
the N×P parameters W_j to apply in each segment j of the next stride. An epoch
is K exploration strides with W_j = w + ε_j (reading note 6), one update
(10)-(12), then one noiseless evaluation stride with W_j = w whose latter-half
RMS error is J (13); every M epochs the mean of the last M values of J picks
the mode (14) (reading note 10). The exploration noise and the bounds of (14) are
strategies of their own (:mod:`.exploration`, :mod:`.error_bounds`), picked by name from
:mod:`.registry`. All state, including the generator, round-trips through a plain JSON
file, so a restarted session continues bit-identically.

The names this module exported before the learners were split (the outcome, the cost helpers,
``make_learner``, ``load_learner``) are re-exported here for its importers.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .config import PI2AANConfig
from .impedance import kernel_centers, kernels, landscape, segment_centers
from .learner_base import (
    COMPLIANCE,
    EVALUATION,
    EXPLORATION,
    INTERVENTION,
    PersistMixin,
    StrideLearner,
    StrideOutcome,
    check_errors,
    epoch_cost,
    latter_half,
)
from .registry import load_learner, make_error_bounds, make_exploration, make_learner

__all__ = [
    "PI2AANLearner",
    # re-exported from learner_base and registry
    "StrideOutcome",
    "StrideLearner",
    "EXPLORATION",
    "EVALUATION",
    "INTERVENTION",
    "COMPLIANCE",
    "check_errors",
    "latter_half",
    "epoch_cost",
    "make_learner",
    "load_learner",
]


class PI2AANLearner(PersistMixin):
    """PI²-AAN (Algorithm 1) as a stride-by-stride state machine; see the module docstring."""

    type_name = "pi2aan"
    config_class = PI2AANConfig
    cfg: PI2AANConfig

    def __init__(self, cfg: PI2AANConfig, seed: int | None = None) -> None:
        self.cfg = cfg
        self.seed = int(cfg.seed if seed is None else seed)
        c = self._learning_config(cfg)
        self._icfg = c
        self.P, self.N, self.K, self.M = c.P, c.N, c.K, c.M
        self.centers = kernel_centers(self.P)
        self.seg_centers = segment_centers(self.N)
        self.psi = kernels(self.seg_centers, self.centers, c.mu, c.kernel_distance)  # (N, P)
        self.R = c.rho * np.eye(self.P)  # reading note 7
        self._rng = np.random.default_rng(self.seed)
        self.exploration = make_exploration(c, self.P)
        self.bounds = make_error_bounds(c)  # the subject's progress with 'adaptive', kept across bouts
        self._reset_state()  # no draw yet: construct + reset() gives the seed's first draw

    @staticmethod
    def _learning_config(cfg: PI2AANConfig) -> PI2AANConfig:
        """The configuration the learner learns with (a subclass may fix some of its values)."""
        return cfg

    # -- protocol ---------------------------------------------------------------------
    def reset(self) -> StrideOutcome:
        """Flat landscape w_init, intervention mode, σ reset, J history = J_init (Sec. III-D).

        The generator is not reseeded: successive bouts draw fresh noise, the same in every run.
        """
        self._reset_state()
        return self._outcome(updated=False, J=None, mode_changed=False, skipped=False)

    def _reset_state(self) -> None:
        c = self._icfg
        self.w = np.full(self.P, min(max(c.w_init, 0.0), c.g_max))
        self.mode = INTERVENTION
        self.exploration.restart()
        self.bounds.restart()
        self.stride_in_epoch = 0  # 0..K-1 exploration, K evaluation
        self.epochs_since_decision = 0
        self.J_history = [float(c.J_init_deg)] * self.M
        self.eps_store = np.zeros((self.K, self.N, self.P))
        self.r_store = np.zeros((self.K, self.N))
        self.n_updates = 0
        self.n_strides = 0
        self.n_skipped = 0
        self.kind = EXPLORATION
        self.eps = np.zeros((self.N, self.P))
        self.policy_internal = self.w.copy()[None, :].repeat(self.N, axis=0)
        self._pending = True  # the next stride's policy is drawn when first asked for

    def step(self, seg_rms_err_deg: np.ndarray, valid: bool, j_err_deg: np.ndarray | None = None) -> StrideOutcome:
        """Use the stride just finished (roll-out or evaluation) and return the next stride's policy.

        An invalid stride (``valid=False``, reading note 12) is skipped: nothing changes
        and the same policy is handed out again for the stride that replaces it. ``j_err_deg``: the
        segment errors J (13) is taken from when they are in another frame than those of (7)
        (reading note 19); by default the same.
        """
        e = check_errors(seg_rms_err_deg, self.N, bool(valid))
        e_J = e if j_err_deg is None else check_errors(j_err_deg, self.N, bool(valid))
        self._ensure_issued()
        if not valid:
            self.n_skipped += 1
            return self._outcome(updated=False, J=None, mode_changed=False, skipped=True)
        self.n_strides += 1
        self.exploration.after_stride()
        updated = False
        J: float | None = None
        mode_changed = False
        if self.kind == EXPLORATION:
            k = self.stride_in_epoch
            self.r_store[k] = self.immediate_cost(e, self.policy_internal)
            self.eps_store[k] = self.eps
            self.stride_in_epoch += 1
            if self.stride_in_epoch == self.K:
                self._update()
                updated = True
        else:
            J = epoch_cost(e_J)
            self.J_history = (self.J_history + [J])[-self.M :]
            self.epochs_since_decision += 1
            self.stride_in_epoch = 0
            if self.epochs_since_decision == self.M:
                self.epochs_since_decision = 0
                mode_changed = self._decide()
        self._issue()
        return self._outcome(updated=updated, J=J, mode_changed=mode_changed, skipped=False)

    def g_centers(self) -> np.ndarray:
        """g(φ_1…φ_P) of the current w, one value per kernel centre."""
        return landscape(self.centers, self.w, self.centers, self._icfg.mu, distance=self._icfg.kernel_distance)

    def current(self) -> StrideOutcome:
        """The outcome describing the stride about to run (e.g. after :meth:`load`)."""
        return self._outcome(updated=False, J=None, mode_changed=False, skipped=False)

    # -- the strategies' state, read by the tests and the docs ---------------------------
    @property
    def sigma_now(self) -> float:
        """Noise std of the next exploration stride with ``exploration = "decay"`` (reading note 5)."""
        return self.exploration.sigma_now

    @property
    def beta(self) -> tuple[float, float]:
        """(β_l, β_u) of (14) now."""
        return self.bounds.beta

    # -- the maths ----------------------------------------------------------------------
    @property
    def lam(self) -> tuple[float, float]:
        """Λ = (λ_θ, λ_g) of the current mode (Sec. II-C)."""
        c = self._icfg
        lam = c.lambda_intervention if self.mode == INTERVENTION else c.lambda_compliance
        return float(lam[0]), float(lam[1])

    def segment_gains(self, policy: np.ndarray) -> np.ndarray:
        """g(φ_j) of (4) with the parameters W_j applied in segment j (reading note 9), |g| clipped at g_max."""
        c = self._icfg
        W = np.asarray(policy, dtype=float)
        g = landscape(self.seg_centers, W, self._row_centers(W.shape[-1]), c.mu, distance=c.kernel_distance)
        return np.clip(g, -c.g_max, c.g_max)

    def _row_centers(self, width: int) -> np.ndarray:
        """The kernel centres of a parameter row of ``width`` values: the learner's own P."""
        return self.centers

    def immediate_cost(self, e: np.ndarray, policy: np.ndarray) -> np.ndarray:
        """r_j = λ_θ·Δθ̄_j² + λ_g·g²(φ_j), eq. (7).

        ``e`` is the segment RMS error as ``cost_error`` says (reading note 2); g is the signed
        landscape of the drawn parameters, or with ``cost_gain = "applied"`` max(g, 0), the gain
        the impedance loop applies (a negative draw then costs nothing, as it gives no torque).
        """
        lt, lg = self.lam
        g = self.segment_gains(policy)
        if self._icfg.cost_gain == "applied":
            g = np.maximum(g, 0.0)
        return lt * e * e + lg * g * g

    def _update(self) -> None:
        """(10)-(12) by the exploration strategy, then w kept in [0, g_max] (reading note 11)."""
        c = self._icfg
        dw = self.exploration.update(self.w, self.eps_store, self.r_store, self.psi, self.R, c.h, c.weighting)
        self.w = np.clip(self.w + dw, 0.0, c.g_max)
        self.n_updates += 1

    def _decide(self) -> bool:
        """The mode rule (14) on the mean of the last M values of J, with the bounds strategy's β;
        the exploration restarts on a change."""
        new = self.bounds.next_mode(self.mode, float(np.mean(self.J_history)))
        changed = new != self.mode
        if changed:
            self.mode = new
            self.exploration.restart()
        self.bounds.after_decision(self.mode, changed, self.M)
        return changed

    def _ensure_issued(self) -> None:
        if self._pending:
            self._issue()

    def _issue(self) -> None:
        """Draw the next stride's policy: w + ε_j (exploration, reading notes 5-6) or w (evaluation)."""
        if self.stride_in_epoch < self.K:
            self.kind = EXPLORATION
            shape = (self.N, self.P) if self._icfg.noise_per_segment else (1, self.P)
            eps = self.exploration.noise(self._rng, shape)
            self.eps = np.broadcast_to(eps, (self.N, self.P)).copy()
        else:
            self.kind = EVALUATION
            self.eps = np.zeros((self.N, self.P))
        self.policy_internal = self.w + self.eps
        self._pending = False

    def _outcome(self, *, updated: bool, J: float | None, mode_changed: bool, skipped: bool) -> StrideOutcome:
        self._ensure_issued()
        return StrideOutcome(
            policy=self.policy_internal.copy(),
            kind=self.kind,
            w=self.w.copy(),
            updated=updated,
            J=J,
            mode=self.mode,
            mode_changed=mode_changed,
            skipped=skipped,
        )

    # -- persistence ----------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue bit-identically, as plain JSON-able values."""
        d = self._state_header()
        d.update(
            rng=self._rng.bit_generator.state,
            w=self.w.tolist(),
            mode=self.mode,
            kind=self.kind,
            stride_in_epoch=self.stride_in_epoch,
            epochs_since_decision=self.epochs_since_decision,
            J_history=list(self.J_history),
            eps_store=self.eps_store.tolist(),
            r_store=self.r_store.tolist(),
            eps=self.eps.tolist(),
            pending=self._pending,
            n_updates=self.n_updates,
            n_strides=self.n_strides,
            n_skipped=self.n_skipped,
        )
        d.update(self.exploration.state_dict())
        d.update(self.bounds.state_dict())
        return d

    def load_state_dict(self, d: dict) -> None:
        self._check_state(d)
        self.seed = int(d["seed"])
        rng = np.random.default_rng()
        rng.bit_generator.state = d["rng"]
        self._rng = rng
        self.w = np.array(d["w"], dtype=float).reshape(self.P)
        self.mode, self.kind = str(d["mode"]), str(d["kind"])
        self.stride_in_epoch = int(d["stride_in_epoch"])
        self.epochs_since_decision = int(d["epochs_since_decision"])
        self.J_history = [float(x) for x in d["J_history"]]
        self.eps_store = np.array(d["eps_store"], dtype=float).reshape(self.K, self.N, self.P)
        self.r_store = np.array(d["r_store"], dtype=float).reshape(self.K, self.N)
        self.eps = np.array(d["eps"], dtype=float).reshape(self.N, self.P)
        self.policy_internal = self.w + self.eps
        self._pending = bool(d["pending"])
        self.n_updates, self.n_strides, self.n_skipped = int(d["n_updates"]), int(d["n_strides"]), int(d["n_skipped"])
        self.exploration.load_state_dict(d)
        self.bounds.load_state_dict(d)
