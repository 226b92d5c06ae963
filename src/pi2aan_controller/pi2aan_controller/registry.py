"""The one list of strategy names: learners, exploration noises and error bounds.

Each table maps the name a parameter file uses (``learner: ilc``, ``exploration: cma``,
``error_bounds: adaptive``) to where its class lives, as ``"module:Class"`` (the entry-point
form gymnasium's registry uses). The names are what :class:`~pi2aan_controller.config.PI2AANConfig`
accepts and what ``pi2aan-study --learner`` and ``pi2aan-sweep --learner`` offer; the class is
imported only when one is built (:func:`make_learner`, :func:`load_learner`). So this module imports
no learner and no configuration (only :mod:`~pi2aan_controller.learner_base`'s state-file reader),
and the config, the learners and the commands can all read it without an import cycle. Adding a
learner is one line here plus its class.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .learner_base import StrideLearner, read_state

__all__ = ["LEARNER_CLASSES", "EXPLORATION_CLASSES", "ERROR_BOUNDS_CLASSES", "LEARNERS", "EXPLORATIONS",
           "ERROR_BOUNDS", "resolve", "learner_class", "make_learner", "load_learner", "make_exploration",
           "make_error_bounds"]

#: ``learner`` → the class that learns the landscape (all have the StrideLearner protocol)
LEARNER_CLASSES: Mapping[str, str] = {
    "pi2aan": "pi2aan_controller.learner:PI2AANLearner",
    "stride_level": "pi2aan_controller.comparison_learners:StrideLevelLearner",
    "ilc": "pi2aan_controller.comparison_learners:ILCLearner",
    "fixed": "pi2aan_controller.comparison_learners:FixedLearner",
    "none": "pi2aan_controller.comparison_learners:NoAssistLearner",
}

#: ``exploration`` → the noise of PI²-AAN's exploration strides (reading note 5; Sec. V)
EXPLORATION_CLASSES: Mapping[str, str] = {
    "decay": "pi2aan_controller.exploration:DecayExploration",
    "cma": "pi2aan_controller.exploration:CMAExploration",
}

#: ``error_bounds`` → the bounds β_l, β_u of the mode rule (14) (Sec. V)
ERROR_BOUNDS_CLASSES: Mapping[str, str] = {
    "fixed": "pi2aan_controller.error_bounds:FixedBounds",
    "adaptive": "pi2aan_controller.error_bounds:AdaptiveBounds",
}

LEARNERS: tuple[str, ...] = tuple(LEARNER_CLASSES)
EXPLORATIONS: tuple[str, ...] = tuple(EXPLORATION_CLASSES)
ERROR_BOUNDS: tuple[str, ...] = tuple(ERROR_BOUNDS_CLASSES)


def resolve(table: Mapping[str, str], name: str, what: str) -> Any:
    """The class registered as ``name`` in ``table``; ValueError naming ``what`` and the names."""
    try:
        module, cls = table[name].split(":")
    except KeyError:
        raise ValueError(f"{what} = {name!r}: expected one of {', '.join(table)}") from None
    return getattr(importlib.import_module(module), cls)


def learner_class(name: str) -> Any:
    """The learner class registered as ``name`` (ValueError naming ``learner`` otherwise)."""
    return resolve(LEARNER_CLASSES, name, "learner")


def make_learner(cfg: Any, seed: int | None = None) -> StrideLearner:
    """The learner named by ``cfg.learner``, seeded with ``seed`` (default ``cfg.seed``)."""
    return learner_class(cfg.learner)(cfg, seed)


def load_learner(path: str | Path, cfg: Any = None) -> StrideLearner:
    """Restore whichever learner a state file holds (see learner_base.PersistMixin.save)."""
    kind = read_state(path)["type"]
    if kind not in LEARNER_CLASSES:
        raise ValueError(f"learner state file {path} holds type {kind!r}: expected one of {', '.join(LEARNERS)}")
    return learner_class(kind).load(path, cfg)


def make_exploration(cfg: Any, P: int) -> Any:
    """The exploration noise named by ``cfg.exploration``, from its settings, for P parameters."""
    return resolve(EXPLORATION_CLASSES, cfg.exploration, "exploration").from_config(cfg, P)


def make_error_bounds(cfg: Any) -> Any:
    """The error bounds named by ``cfg.error_bounds``, from their settings."""
    return resolve(ERROR_BOUNDS_CLASSES, cfg.error_bounds, "error_bounds").from_config(cfg)
