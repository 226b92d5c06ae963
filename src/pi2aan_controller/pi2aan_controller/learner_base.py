"""What every stride-by-stride learner shares: its answer, its protocol, the costs it reads, its state file.

A learner receives, for every finished stride, the per-segment RMS raw tracking error (reading
note 2 in docs/reading_notes.md) and a validity flag, and answers with a :class:`StrideOutcome`:
the N×P parameters W_j to apply in each segment j of the next stride. Which learner runs is a
name in :mod:`pi2aan_controller.registry`; this module holds what they have in common, so that no
learner imports another to get it.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from gait_common.config import Config

__all__ = [
    "StrideOutcome",
    "StrideLearner",
    "PersistMixin",
    "EXPLORATION",
    "EVALUATION",
    "INTERVENTION",
    "COMPLIANCE",
    "STATE_VERSION",
    "check_errors",
    "latter_half",
    "epoch_cost",
    "config_state",
    "read_state",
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

    def current(self) -> StrideOutcome: ...

    def g_centers(self) -> np.ndarray: ...

    def state_dict(self) -> dict: ...

    def load_state_dict(self, d: dict) -> None: ...

    def save(self, path: str | Path) -> None: ...


# ---- the costs every learner reads ------------------------------------------------------------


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


# ---- the state file ------------------------------------------------------------------------


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    raise TypeError(f"cannot store {type(o).__name__} in a learner state file")


def config_state(cfg: Config) -> dict[str, Any]:
    """The configuration as a state file stores it (tuples as lists)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in cfg.to_dict().items()}


def _differences(a: Config, b: Config) -> str:
    mine, theirs = a.to_dict(), b.to_dict()
    return ", ".join(k for k, v in mine.items() if theirs[k] != v)


def read_state(path: str | Path) -> dict:
    """A learner state file as a mapping with 'type' and 'config'; ValueError naming the file otherwise."""
    try:
        d = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ValueError(f"learner state file {path} does not exist") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"learner state file {path} is not valid JSON: {exc}") from None
    if not isinstance(d, dict) or "type" not in d or "config" not in d:
        raise ValueError(f"learner state file {path}: expected a mapping with 'type' and 'config'")
    return d


class PersistMixin:
    """save/load of a learner's :meth:`state_dict` as one JSON file (floats round-trip exactly).

    A learner sets ``type_name`` (its name in the registry) and ``config_class`` (what its
    ``cfg`` is), and writes ``state_dict``/``load_state_dict``; loading calls :meth:`_check_state`.
    """

    type_name: ClassVar[str] = ""
    config_class: ClassVar[type[Config]] = Config
    cfg: Config

    def save(self, path: str | Path) -> None:
        """Write the complete state atomically (a crash leaves the old file or the new one)."""
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(self.state_dict(), default=_json_default))  # type: ignore[attr-defined]
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: str | Path, cfg: Config | None = None, seed: int | None = None):
        """A learner restored from :meth:`save`; ``cfg``, if given, must equal the saved one."""
        d = read_state(path)
        saved = cls.config_class.from_mapping(d["config"], source=str(path))
        if cfg is not None and cfg != saved:
            raise ValueError(
                f"state file {path} was saved with a different configuration (differs in {_differences(cfg, saved)})"
            )
        obj = cls(saved, d.get("seed", seed))  # type: ignore[call-arg]
        obj.load_state_dict(d)  # type: ignore[attr-defined]
        return obj

    def _state_header(self) -> dict[str, Any]:
        """The keys every state file starts with; ``self.seed`` is the learner's seed."""
        return {"version": STATE_VERSION, "type": self.type_name, "config": config_state(self.cfg),
                "seed": self.seed}  # type: ignore[attr-defined]

    def _check_state(self, d: dict) -> None:
        if d.get("version") != STATE_VERSION:
            raise ValueError(f"learner state version {d.get('version')!r}: expected {STATE_VERSION}")
        if d.get("type") != self.type_name:
            raise ValueError(f"learner state of type {d.get('type')!r}: expected {self.type_name!r}")
        saved = type(self.cfg).from_mapping(d["config"])
        if saved != self.cfg:
            diff = _differences(self.cfg, saved)
            raise ValueError(f"learner state has a different configuration (differs in {diff})")
