"""The error bounds β_l, β_u of the mode rule (14), as small objects (dmpbbo's updater style).

Each strategy is named in :data:`pi2aan_controller.registry.ERROR_BOUNDS_CLASSES`, built from its
own settings (the ``BoundsSettings`` group of :class:`~pi2aan_controller.config.PI2AANConfig`):

- :class:`FixedBounds` (``fixed``, the paper): β_l = 0.5, β_u = 1.5 deg throughout;
- :class:`AdaptiveBounds` (``adaptive``, the paper's Sec. V; docs/pi2aan_extensions.md):
  tightened each time compliance has held for a number of evaluation epochs.

The learner asks :meth:`next_mode` at each decision (every M epochs) and then tells
:meth:`after_decision` what happened; :meth:`restart` is called at each reset (bout). The bounds
are the subject's progress and survive a reset; only the count of epochs held restarts.
"""

from __future__ import annotations

from typing import Any, ClassVar

from .learner_base import COMPLIANCE, INTERVENTION

__all__ = ["FixedBounds", "AdaptiveBounds"]


class FixedBounds:
    """Mode rule (14): intervention → compliance below β_l, compliance → intervention above β_u."""

    name: ClassVar[str] = "fixed"

    def __init__(self, beta_l: float, beta_u: float) -> None:
        if not 0.0 <= beta_l < beta_u:
            raise ValueError(f"bounds ({beta_l!r}, {beta_u!r}): expected 0 <= beta_l < beta_u (deg)")
        self.beta0 = (float(beta_l), float(beta_u))
        self.beta = self.beta0
        self.compliance_epochs = 0  # evaluation epochs held in compliance since the last tightening

    @classmethod
    def from_config(cls, cfg: Any) -> FixedBounds:
        """From the ``beta_l_deg`` and ``beta_u_deg`` settings."""
        return cls(cfg.beta_l_deg, cfg.beta_u_deg)

    def next_mode(self, mode: str, J_bar: float) -> str:
        """The mode (14) gives for the mean J̄ of the last M values of J."""
        beta_l, beta_u = self.beta
        if mode == INTERVENTION and J_bar < beta_l:
            return COMPLIANCE
        if mode == COMPLIANCE and J_bar > beta_u:
            return INTERVENTION
        return mode

    def restart(self) -> None:
        """A new bout: the count of epochs held restarts, the bounds stay."""
        self.compliance_epochs = 0

    def after_decision(self, mode: str, changed: bool, epochs: int) -> None:
        """A decision ``epochs`` evaluation epochs after the last one left ``mode`` (``changed`` or not)."""
        if changed:
            self.compliance_epochs = 0

    def state_dict(self) -> dict[str, Any]:
        return {"beta": list(self.beta), "compliance_epochs": self.compliance_epochs}

    def load_state_dict(self, d: dict) -> None:
        beta = d.get("beta", self.beta0)  # a state saved before the extensions: the configured bounds
        self.beta = (float(beta[0]), float(beta[1]))
        self.compliance_epochs = int(d.get("compliance_epochs", 0))


class AdaptiveBounds(FixedBounds):
    """After every ``hold_epochs`` evaluation epochs held in compliance, β_l ← max(β_floor, κ·β_l) and
    β_u ← max(β_l + (β_u⁰ − β_l⁰), κ·β_u): the tolerated error shrinks as the subject keeps it low,
    the hysteresis between the bounds never below the configured one, β_l never below the floor."""

    name = "adaptive"

    def __init__(self, beta_l: float, beta_u: float, hold_epochs: int = 8, factor: float = 0.9,
                 floor: float = 0.3) -> None:
        super().__init__(beta_l, beta_u)
        if hold_epochs < 1:
            raise ValueError(f"hold_epochs = {hold_epochs!r}: expected at least 1")
        if not 0.0 < factor <= 1.0:
            raise ValueError(f"factor = {factor!r}: expected in (0, 1]")
        if not 0.0 <= floor <= beta_l:
            raise ValueError(f"floor = {floor!r}: expected in [0, beta_l = {beta_l!r}] (the bounds only tighten)")
        self.hold_epochs, self.factor, self.floor = int(hold_epochs), float(factor), float(floor)

    @classmethod
    def from_config(cls, cfg: Any) -> AdaptiveBounds:
        """From ``beta_l_deg``, ``beta_u_deg`` and the ``bounds_*`` settings."""
        return cls(cfg.beta_l_deg, cfg.beta_u_deg, cfg.bounds_hold_epochs, cfg.bounds_factor, cfg.bounds_floor_deg)

    def after_decision(self, mode: str, changed: bool, epochs: int) -> None:
        super().after_decision(mode, changed, epochs)
        if changed or mode != COMPLIANCE:
            return
        self.compliance_epochs += epochs
        if self.compliance_epochs < self.hold_epochs:
            return
        self.compliance_epochs = 0
        beta_l, beta_u = self.beta
        gap = self.beta0[1] - self.beta0[0]
        beta_l = max(self.floor, self.factor * beta_l)
        self.beta = (beta_l, max(beta_l + gap, self.factor * beta_u))
