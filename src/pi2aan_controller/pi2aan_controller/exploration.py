"""The exploration noise of PI²-AAN's exploration strides, as small objects (dmpbbo's updater style).

Each strategy is named in :data:`pi2aan_controller.registry.EXPLORATION_CLASSES`, built from its
own settings (the ``ExplorationSettings`` group of :class:`~pi2aan_controller.config.PI2AANConfig`,
where their ranges are declared) and owns what it needs between strides:

- :class:`DecayExploration` (``decay``, the paper): ε ~ N(0, s²I) with s = σ decayed by γ since
  the last mode change, per stride or per update (reading note 5);
- :class:`CMAExploration` (``cma``, the paper's Sec. V): ε ~ N(0, Σ) with Σ adapted from the
  probability-weighted samples of each update (PI²-CMA, Stulp & Sigaud 2012; pi2.pi2_cma_update),
  bounded by pi2.bound_covariance.

The learner calls :meth:`restart` at a reset and at a mode change, :meth:`after_stride` after
every valid stride, :meth:`noise` to draw a stride's ε and :meth:`update` for the δw of (10)-(11).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from .pi2 import bound_covariance, pi2_cma_update, pi2_update

__all__ = ["Exploration", "DecayExploration", "CMAExploration"]


class Exploration:
    """Counts strides and updates since the last mode change, which the noise may decay with."""

    name: ClassVar[str] = ""

    def __init__(self, P: int, sigma: float) -> None:
        if not sigma > 0.0:
            raise ValueError(f"sigma = {sigma!r}: expected an exploration std > 0")
        self.P, self.sigma = int(P), float(sigma)  # P: parameters explored
        self.restart()

    def restart(self) -> None:
        """Back to the initial noise: at each reset (bout) and at each mode change (reading note 5)."""
        self.strides_since_mode = 0  # for σ_s = γ^s σ
        self.updates_since_mode = 0  # for σ_u² = γ^u σ²

    def after_stride(self) -> None:
        """A valid stride has been used."""
        self.strides_since_mode += 1

    def noise(self, rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
        """ε of one exploration stride, ``shape`` = (N, P) or (1, P)."""
        raise NotImplementedError

    def update(self, w: np.ndarray, eps: np.ndarray, r: np.ndarray, psi: np.ndarray, R: np.ndarray, h: float,
               weighting: str) -> np.ndarray:
        """δw of (10)-(11) from the K strides' noise ``eps`` and costs ``r`` (see pi2.pi2_update)."""
        raise NotImplementedError

    def state_dict(self) -> dict[str, Any]:
        return {"strides_since_mode": self.strides_since_mode, "updates_since_mode": self.updates_since_mode}

    def load_state_dict(self, d: dict) -> None:
        self.strides_since_mode = int(d["strides_since_mode"])
        # a state saved before the update counter existed: no update since its last mode change is known
        self.updates_since_mode = int(d.get("updates_since_mode", 0))


class DecayExploration(Exploration):
    """ε ~ N(0, s²I), s decayed by γ since the last mode change (reading note 5).

    ``per = "stride"``: s = γ^s·σ after s strides (Sec. III-D's "20 % after 200 strides");
    ``"update"``: the variance γ^u·σ² after u updates (Algorithm 1), so s = γ^(u/2)·σ.
    """

    name = "decay"

    def __init__(self, P: int, sigma: float, gamma: float, per: str = "update") -> None:
        if not 0.0 < gamma <= 1.0:
            raise ValueError(f"gamma = {gamma!r}: expected a decay factor in (0, 1]")
        if per not in ("stride", "update"):
            raise ValueError(f"per = {per!r}: expected 'stride' or 'update'")
        self.gamma, self.per = float(gamma), per
        super().__init__(P, sigma)

    @classmethod
    def from_config(cls, cfg: Any, P: int) -> DecayExploration:
        """From the ``sigma``, ``gamma`` and ``sigma_decay`` settings."""
        return cls(P, cfg.sigma, cfg.gamma, cfg.sigma_decay)

    @property
    def sigma_now(self) -> float:
        """Noise std of the next exploration stride, restarted at each mode change."""
        if self.per == "update":
            return self.sigma * math.sqrt(self.gamma**self.updates_since_mode)
        return self.sigma * self.gamma**self.strides_since_mode

    def noise(self, rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
        return rng.standard_normal(shape) * self.sigma_now

    def update(self, w: np.ndarray, eps: np.ndarray, r: np.ndarray, psi: np.ndarray, R: np.ndarray, h: float,
               weighting: str) -> np.ndarray:
        self.updates_since_mode += 1
        return pi2_update(w, eps, r, psi, R, h, weighting)


class CMAExploration(Exploration):
    """ε ~ N(0, Σ), Σ from σ²I adapted by each update (PI²-CMA), eigenvalues in [σ_min², σ_max²].

    ``learning_rate`` low-pass filters Σ (1 = replace, as in the PI²-CMA paper; dmpbbo's
    ``UpdaterCovarAdaptation`` calls it the same). Σ restarts at σ²I with every mode change, as σ
    does; with Σ = σ²I the draws equal :class:`DecayExploration`'s bit for bit.
    """

    name = "cma"

    def __init__(self, P: int, sigma: float, sigma_min: float, sigma_max: float, learning_rate: float = 1.0) -> None:
        if not 0.0 < sigma_min <= sigma_max:
            raise ValueError(f"sigma bounds ({sigma_min!r}, {sigma_max!r}): expected 0 < sigma_min <= sigma_max")
        if not 0.0 < learning_rate <= 1.0:
            raise ValueError(f"learning_rate = {learning_rate!r}: expected in (0, 1]")
        self.sigma_min, self.sigma_max, self.learning_rate = float(sigma_min), float(sigma_max), float(learning_rate)
        super().__init__(P, sigma)

    @classmethod
    def from_config(cls, cfg: Any, P: int) -> CMAExploration:
        """From the ``sigma`` and ``cma_*`` settings."""
        return cls(P, cfg.sigma, cfg.cma_sigma_min, cfg.cma_sigma_max, cfg.cma_learning_rate)

    def restart(self) -> None:
        super().restart()
        self.covar = (self.sigma * self.sigma) * np.eye(self.P)

    def noise(self, rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
        return rng.standard_normal(shape) @ np.linalg.cholesky(self.covar).T  # z Lᵀ with Σ = L Lᵀ

    def update(self, w: np.ndarray, eps: np.ndarray, r: np.ndarray, psi: np.ndarray, R: np.ndarray, h: float,
               weighting: str) -> np.ndarray:
        dw, covar = pi2_cma_update(w, eps, r, psi, R, h, weighting)
        self.covar = bound_covariance(covar, self.covar, self.sigma_min, self.sigma_max, self.learning_rate)
        self.updates_since_mode += 1
        return dw

    def state_dict(self) -> dict[str, Any]:
        return dict(super().state_dict(), covar=self.covar.tolist())

    def load_state_dict(self, d: dict) -> None:
        super().load_state_dict(d)
        covar = d.get("covar", (self.sigma * self.sigma) * np.eye(self.P))  # a state from before 'cma'
        self.covar = np.array(covar, dtype=float).reshape(self.P, self.P)
