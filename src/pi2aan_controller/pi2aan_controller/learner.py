"""The PI²-AAN learner (Sec. II-B, II-C, Algorithm 1), driven stride by stride.

For every finished stride it receives the per-segment RMS raw tracking error
(reading note 2 in docs/reading_notes.md) and a validity flag, and answers with
the N×P parameters W_j to apply in each segment j of the next stride. An epoch
is K exploration strides with W_j = w + ε_j (reading note 6), one update
(10)-(12), then one noiseless evaluation stride with W_j = w whose latter-half
RMS error is J (13); every M epochs the mean of the last M values of J picks
the mode (14) (reading note 10). σ decays by γ per stride since the last mode
change (reading note 5). All state, including the generator, round-trips
through a plain JSON file, so a restarted session continues bit-identically.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from .config import PI2AANConfig
from .impedance import kernel_centers, kernels, landscape, segment_centers
from .pi2 import bound_covariance, pi2_cma_update, pi2_update

__all__ = [
    "StrideOutcome",
    "StrideLearner",
    "PI2AANLearner",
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

EXPLORATION = "exploration"
EVALUATION = "evaluation"
INTERVENTION = "intervention"
COMPLIANCE = "compliance"
STATE_VERSION = 1


@dataclass
class StrideOutcome:
    """The learner's answer to one finished stride (and to :meth:`StrideLearner.reset`)."""

    policy: np.ndarray  # (N, P) parameters W_j to apply in segment j of the NEXT stride
    kind: str  # "exploration" | "evaluation": what the next stride is
    w: np.ndarray  # (P,) current mean parameters (after any update at this step)
    updated: bool  # an update (10)-(12) happened at this step
    J: float | None  # J (13) in deg if the stride just finished was an evaluation stride
    mode: str  # "intervention" | "compliance" (for the next stride)
    mode_changed: bool
    skipped: bool  # the finished stride was invalid and was not used


@runtime_checkable
class StrideLearner(Protocol):
    """What the learner node and the in-process harness drive; every learner here has it."""

    def reset(self) -> StrideOutcome: ...

    def step(self, seg_rms_err_deg: np.ndarray, valid: bool, j_err_deg: np.ndarray | None = None) -> StrideOutcome:
        ...

    def g_centers(self) -> np.ndarray: ...

    def state_dict(self) -> dict: ...

    def load_state_dict(self, d: dict) -> None: ...

    def save(self, path: str | Path) -> None: ...


# ---- helpers shared with the comparison learners ---------------------------------------------


def check_errors(seg_rms_err_deg: Any, N: int, valid: bool) -> np.ndarray:
    """The (N,) error array, or ValueError naming ``seg_rms_err_deg`` (NaN refused only if ``valid``)."""
    e = np.asarray(seg_rms_err_deg, dtype=float)
    if e.shape != (N,):
        raise ValueError(f"seg_rms_err_deg has shape {e.shape}: expected ({N},), one RMS error per phase segment")
    if valid and not np.all(np.isfinite(e)):
        raise ValueError(
            "seg_rms_err_deg contains NaN or inf in a stride marked valid: expected finite RMS errors in deg "
            "(a segment without samples makes the stride invalid)"
        )
    if valid and np.any(e < 0.0):
        raise ValueError("seg_rms_err_deg has a negative entry: expected RMS errors >= 0 deg")
    return e


def latter_half(N: int) -> slice:
    """Segments whose centres lie in the latter half of the cycle: φ_6…φ_10 for N = 10 (reading note 3)."""
    return slice(N // 2, N)


def epoch_cost(seg_rms_err_deg: np.ndarray) -> float:
    """J (13): RMS raw error over the latter half of the cycle, from per-segment RMS values (deg).

    Segments are of equal phase width, so the RMS over their union is the RMS of
    the segment RMS values.
    """
    e = np.asarray(seg_rms_err_deg, dtype=float)[latter_half(len(seg_rms_err_deg))]
    return float(math.sqrt(float(np.mean(e * e))))


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    raise TypeError(f"cannot store {type(o).__name__} in a learner state file")


class PersistMixin:
    """save/load of a learner's :meth:`state_dict` as one JSON file (floats round-trip exactly)."""

    type_name: ClassVar[str] = ""
    cfg: PI2AANConfig

    def save(self, path: str | Path) -> None:
        """Write the complete state atomically (a crash leaves the old file or the new one)."""
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(self.state_dict(), default=_json_default))  # type: ignore[attr-defined]
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: str | Path, cfg: PI2AANConfig | None = None, seed: int | None = None):
        """A learner restored from :meth:`save`; ``cfg``, if given, must equal the saved one."""
        d = _read_state(path)
        saved = PI2AANConfig.from_mapping(d["config"], source=str(path))
        if cfg is not None and cfg != saved:
            diff = [k for k, v in cfg.to_dict().items() if saved.to_dict()[k] != v]
            raise ValueError(
                f"state file {path} was saved with a different configuration (differs in {', '.join(diff)})"
            )
        obj = cls(saved, d.get("seed", seed))  # type: ignore[call-arg]
        obj.load_state_dict(d)  # type: ignore[attr-defined]
        return obj

    def _check_state(self, d: dict) -> None:
        if d.get("version") != STATE_VERSION:
            raise ValueError(f"learner state version {d.get('version')!r}: expected {STATE_VERSION}")
        if d.get("type") != self.type_name:
            raise ValueError(f"learner state of type {d.get('type')!r}: expected {self.type_name!r}")
        saved = PI2AANConfig.from_mapping(d["config"])
        if saved != self.cfg:
            diff = [k for k, v in self.cfg.to_dict().items() if saved.to_dict()[k] != v]
            raise ValueError(f"learner state has a different configuration (differs in {', '.join(diff)})")


def _read_state(path: str | Path) -> dict:
    try:
        d = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ValueError(f"learner state file {path} does not exist") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"learner state file {path} is not valid JSON: {exc}") from None
    if not isinstance(d, dict) or "type" not in d or "config" not in d:
        raise ValueError(f"learner state file {path}: expected a mapping with 'type' and 'config'")
    return d


# ---- PI²-AAN ------------------------------------------------------------------------


class PI2AANLearner(PersistMixin):
    """PI²-AAN (Algorithm 1) as a stride-by-stride state machine; see the module docstring."""

    type_name = "pi2aan"

    def __init__(self, cfg: PI2AANConfig, seed: int | None = None) -> None:
        self.cfg = cfg
        self.seed = int(cfg.seed if seed is None else seed)
        icfg = self._internal_config(cfg)
        self._icfg = icfg
        self.P, self.N, self.K, self.M = icfg.P, icfg.N, icfg.K, icfg.M
        self.out_P = cfg.P  # size of the parameter rows handed out (the impedance node's P)
        self.centers = kernel_centers(self.P)
        self.seg_centers = segment_centers(self.N)
        self.psi = kernels(self.seg_centers, self.centers, icfg.mu, icfg.kernel_distance)  # (N, P)
        self.R = icfg.rho * np.eye(self.P)  # reading note 7
        self._rng = np.random.default_rng(self.seed)
        # (14)'s bounds; with error_bounds = "adaptive" they are the subject's progress, kept across bouts
        self.beta = (float(icfg.beta_l_deg), float(icfg.beta_u_deg))
        self._reset_state()  # no draw yet: construct + reset() gives the seed's first draw

    @staticmethod
    def _internal_config(cfg: PI2AANConfig) -> PI2AANConfig:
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
        self.strides_since_mode = 0  # for σ_s = γ^s σ (reading note 5)
        self.updates_since_mode = 0  # for σ_u² = γ^u σ² (reading note 5)
        self.stride_in_epoch = 0  # 0..K-1 exploration, K evaluation
        self.epochs_since_decision = 0
        self.J_history = [float(c.J_init_deg)] * self.M
        self.covar = (c.sigma * c.sigma) * np.eye(self.P)  # 'cma': restarts with σ²I as σ does
        self.compliance_epochs = 0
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
        self.strides_since_mode += 1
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
        """g(φ_1…φ_P) of the current w, one value per kernel centre of the output landscape."""
        g = landscape(self.centers, self.w, self.centers, self._icfg.mu, distance=self._icfg.kernel_distance)
        return self._expand_vec(g)

    # -- the maths ----------------------------------------------------------------------
    @property
    def lam(self) -> tuple[float, float]:
        """Λ = (λ_θ, λ_g) of the current mode (Sec. II-C)."""
        c = self._icfg
        lam = c.lambda_intervention if self.mode == INTERVENTION else c.lambda_compliance
        return float(lam[0]), float(lam[1])

    @property
    def sigma_now(self) -> float:
        """Noise std of the next exploration stride (reading note 5), restarted at each mode change.

        ``sigma_decay = "stride"``: γ^s·σ after s strides (Sec. III-D's "20 % after 200 strides");
        ``"update"``: the variance γ^u·σ² after u updates (Algorithm 1), so the std is γ^(u/2)·σ.
        """
        c = self._icfg
        if c.sigma_decay == "update":
            return c.sigma * math.sqrt(c.gamma**self.updates_since_mode)
        return c.sigma * c.gamma**self.strides_since_mode

    def segment_gains(self, policy: np.ndarray) -> np.ndarray:
        """g(φ_j) of (4) with the parameters W_j applied in segment j (reading note 9), |g| clipped at g_max.

        ``policy`` is the learner's own (N, P) or the (N, out_P) rows it hands out (whose kernels
        are the impedance node's)."""
        c = self._icfg
        W = np.asarray(policy, dtype=float)
        centers = self.centers if W.shape[-1] == self.P else kernel_centers(W.shape[-1])
        g = landscape(self.seg_centers, W, centers, c.mu, distance=c.kernel_distance)
        return np.clip(g, -c.g_max, c.g_max)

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
        """(10)-(12), then w kept in [0, g_max] (reading note 11); with ``exploration = "cma"`` the
        exploration covariance from the same samples too (PI²-CMA, bounded: pi2.bound_covariance)."""
        c = self._icfg
        if c.exploration == "cma":
            dw, covar = pi2_cma_update(self.w, self.eps_store, self.r_store, self.psi, self.R, c.h, c.weighting)
            self.covar = bound_covariance(covar, self.covar, c.cma_sigma_min, c.cma_sigma_max, c.cma_learning_rate)
        else:
            dw = pi2_update(self.w, self.eps_store, self.r_store, self.psi, self.R, c.h, c.weighting)
        self.w = np.clip(self.w + dw, 0.0, c.g_max)
        self.n_updates += 1
        self.updates_since_mode += 1

    def _decide(self) -> bool:
        """The mode rule (14) on the mean of the last M values of J; σ (and the 'cma' covariance)
        restarts on a change. With ``error_bounds = "adaptive"`` the bounds tighten as compliance holds
        (:meth:`_tighten`)."""
        c = self._icfg
        beta_l, beta_u = self.beta
        Jbar = float(np.mean(self.J_history))
        new = self.mode
        if self.mode == INTERVENTION and Jbar < beta_l:
            new = COMPLIANCE
        elif self.mode == COMPLIANCE and Jbar > beta_u:
            new = INTERVENTION
        changed = new != self.mode
        if changed:
            self.mode = new
            self.strides_since_mode = 0
            self.updates_since_mode = 0
            self.covar = (c.sigma * c.sigma) * np.eye(self.P)
            self.compliance_epochs = 0
        elif self.mode == COMPLIANCE and c.error_bounds == "adaptive":
            self._tighten()
        return changed

    def _tighten(self) -> None:
        """Adaptive error bounds (docs/pi2aan_extensions.md): after every H evaluation epochs held in
        compliance, β_l ← max(β_floor, κ·β_l) and β_u ← max(β_floor + (β_u⁰ − β_l⁰), κ·β_u), so the
        tolerated error shrinks as the subject keeps it low, the gap between the bounds (the
        hysteresis) never below the configured one, and β_l never below the floor."""
        c = self._icfg
        self.compliance_epochs += self.M  # a decision every M epochs
        if self.compliance_epochs < c.bounds_hold_epochs:
            return
        self.compliance_epochs = 0
        beta_l, beta_u = self.beta
        gap = float(c.beta_u_deg - c.beta_l_deg)
        beta_l = max(float(c.bounds_floor_deg), c.bounds_factor * beta_l)
        beta_u = max(beta_l + gap, c.bounds_factor * beta_u)
        self.beta = (beta_l, beta_u)

    def _ensure_issued(self) -> None:
        if self._pending:
            self._issue()

    def _issue(self) -> None:
        """Draw the next stride's policy: w + ε_j (exploration, reading notes 5-6) or w (evaluation)."""
        if self.stride_in_epoch < self.K:
            self.kind = EXPLORATION
            shape = (self.N, self.P) if self._icfg.noise_per_segment else (1, self.P)
            if self._icfg.exploration == "cma":  # ε ~ N(0, Σ): z Lᵀ with Σ = L Lᵀ
                eps = self._rng.standard_normal(shape) @ np.linalg.cholesky(self.covar).T
            else:
                eps = self._rng.standard_normal(shape) * self.sigma_now
            self.eps = np.broadcast_to(eps, (self.N, self.P)).copy()
        else:
            self.kind = EVALUATION
            self.eps = np.zeros((self.N, self.P))
        self.policy_internal = self.w + self.eps
        self._pending = False

    def _expand_vec(self, v: np.ndarray) -> np.ndarray:
        return np.full(self.out_P, float(v[0])) if self.out_P != self.P else v.copy()

    def _expand_policy(self, pol: np.ndarray) -> np.ndarray:
        # With P = 1 (stride level) g ≡ W_j; a flat row of out_P values gives the same g in (4).
        return np.repeat(pol, self.out_P, axis=1) if self.out_P != self.P else pol.copy()

    def _outcome(self, *, updated: bool, J: float | None, mode_changed: bool, skipped: bool) -> StrideOutcome:
        self._ensure_issued()
        return StrideOutcome(
            policy=self._expand_policy(self.policy_internal),
            kind=self.kind,
            w=self._expand_vec(self.w),
            updated=updated,
            J=J,
            mode=self.mode,
            mode_changed=mode_changed,
            skipped=skipped,
        )

    # -- persistence ----------------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything needed to continue bit-identically, as plain JSON-able values."""
        return {
            "version": STATE_VERSION,
            "type": self.type_name,
            "config": {k: list(v) if isinstance(v, tuple) else v for k, v in self.cfg.to_dict().items()},
            "seed": self.seed,
            "rng": self._rng.bit_generator.state,
            "w": self.w.tolist(),
            "mode": self.mode,
            "kind": self.kind,
            "strides_since_mode": self.strides_since_mode,
            "updates_since_mode": self.updates_since_mode,
            "stride_in_epoch": self.stride_in_epoch,
            "epochs_since_decision": self.epochs_since_decision,
            "J_history": list(self.J_history),
            "eps_store": self.eps_store.tolist(),
            "r_store": self.r_store.tolist(),
            "eps": self.eps.tolist(),
            "pending": self._pending,
            "n_updates": self.n_updates,
            "n_strides": self.n_strides,
            "n_skipped": self.n_skipped,
            "covar": self.covar.tolist(),
            "beta": list(self.beta),
            "compliance_epochs": self.compliance_epochs,
        }

    def load_state_dict(self, d: dict) -> None:
        self._check_state(d)
        self.seed = int(d["seed"])
        rng = np.random.default_rng()
        rng.bit_generator.state = d["rng"]
        self._rng = rng
        self.w = np.array(d["w"], dtype=float).reshape(self.P)
        self.mode = str(d["mode"])
        self.kind = str(d["kind"])
        self.strides_since_mode = int(d["strides_since_mode"])
        # a state saved before the update counter existed: no update since its last mode change is known
        self.updates_since_mode = int(d.get("updates_since_mode", 0))
        self.stride_in_epoch = int(d["stride_in_epoch"])
        self.epochs_since_decision = int(d["epochs_since_decision"])
        self.J_history = [float(x) for x in d["J_history"]]
        self.eps_store = np.array(d["eps_store"], dtype=float).reshape(self.K, self.N, self.P)
        self.r_store = np.array(d["r_store"], dtype=float).reshape(self.K, self.N)
        self.eps = np.array(d["eps"], dtype=float).reshape(self.N, self.P)
        self.policy_internal = self.w + self.eps
        self._pending = bool(d["pending"])
        self.n_updates = int(d["n_updates"])
        self.n_strides = int(d["n_strides"])
        self.n_skipped = int(d["n_skipped"])
        # states saved before the extensions existed: σ²I and the configured bounds
        c = self._icfg
        covar = d.get("covar", (c.sigma * c.sigma) * np.eye(self.P))
        self.covar = np.array(covar, dtype=float).reshape(self.P, self.P)
        beta = d.get("beta", (c.beta_l_deg, c.beta_u_deg))
        self.beta = (float(beta[0]), float(beta[1]))
        self.compliance_epochs = int(d.get("compliance_epochs", 0))

    def current(self) -> StrideOutcome:
        """The outcome describing the stride about to run (e.g. after :meth:`load`)."""
        return self._outcome(updated=False, J=None, mode_changed=False, skipped=False)


# ---- factory ------------------------------------------------------------------------


def _registry() -> dict[str, type]:
    from . import comparison_learners  # comparison_learners imports this module

    return {
        "pi2aan": PI2AANLearner,
        "stride_level": comparison_learners.StrideLevelLearner,
        "ilc": comparison_learners.ILCLearner,
        "fixed": comparison_learners.FixedLearner,
        "none": comparison_learners.NoAssistLearner,
    }


def make_learner(cfg: PI2AANConfig, seed: int | None = None) -> StrideLearner:
    """The learner named by ``cfg.learner``, seeded with ``seed`` (default ``cfg.seed``)."""
    try:
        cls = _registry()[cfg.learner]
    except KeyError:
        raise ValueError(f"learner = {cfg.learner!r}: expected one of {', '.join(_registry())}") from None
    return cls(cfg, seed)


def load_learner(path: str | Path, cfg: PI2AANConfig | None = None) -> StrideLearner:
    """Restore whichever learner a state file holds (see :meth:`PersistMixin.save`)."""
    d = _read_state(path)
    reg = {c.type_name: c for c in _registry().values()}
    if d["type"] not in reg:
        raise ValueError(f"learner state file {path} holds type {d['type']!r}: expected one of {', '.join(reg)}")
    return reg[d["type"]].load(path, cfg)

