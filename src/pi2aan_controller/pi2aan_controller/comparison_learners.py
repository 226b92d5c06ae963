"""Comparison learners behind the same stride-by-stride interface as PI²-AAN.

- :class:`FixedLearner`: a constant landscape g ≡ ``fixed_g`` (a hand-tuned force field);
- :class:`ILCLearner`: error-based assist-as-needed ILC with forgetting factor and a
  per-bin error dead-band (Emken, Benitez & Reinkensmeyer, J NeuroEng Rehabil 4:8, 2007);
- :class:`StrideLevelLearner`: PI²-AAN with P = 1 and one noise draw per stride, so
  one stiffness holds over the whole cycle (the ADHDP-AAN granularity) and a study
  isolates what phase dependence buys;
- :class:`NoAssistLearner`: zero policy (no assistance).

All hand out (N, P) parameter rows for the impedance node's P kernels. The
noiseless ones report every stride as an evaluation stride with its J (13).
"""

from __future__ import annotations

import numpy as np

from .config import PI2AANConfig
from .impedance import kernel_centers, segment_of
from .learner import PI2AANLearner
from .learner_base import EVALUATION, INTERVENTION, PersistMixin, StrideOutcome, check_errors, epoch_cost

__all__ = [
    "FixedLearner",
    "ILCLearner",
    "StrideLevelLearner",
    "NoAssistLearner",
    "make_stride_level_learner",
    "ilc_update",
]


class StrideLevelLearner(PI2AANLearner):
    """PI²-AAN with a single kernel (P = 1): g is one number per stride, explored once per stride.

    It learns one parameter and hands out rows of ``cfg.P`` equal values (the impedance node's P
    kernels): with P = 1, g ≡ W_j, and a flat row of P values gives the same g in (4).
    """

    type_name = "stride_level"

    def __init__(self, cfg: PI2AANConfig, seed: int | None = None) -> None:
        self.out_P = cfg.P  # size of the parameter rows handed out (the impedance node's P)
        super().__init__(cfg, seed)

    @staticmethod
    def _learning_config(cfg: PI2AANConfig) -> PI2AANConfig:
        return cfg.replace(P=1, noise_per_segment=False)

    def g_centers(self) -> np.ndarray:
        """The one g at each of the impedance node's P kernel centres."""
        return np.full(self.out_P, float(super().g_centers()[0]))

    def _row_centers(self, width: int) -> np.ndarray:
        """Its own (N, 1) rows, or the (N, cfg.P) rows it hands out (the impedance node's kernels)."""
        return self.centers if width == self.P else kernel_centers(width)

    def _outcome(self, *, updated: bool, J: float | None, mode_changed: bool, skipped: bool) -> StrideOutcome:
        out = super()._outcome(updated=updated, J=J, mode_changed=mode_changed, skipped=skipped)
        out.policy = np.repeat(out.policy, self.out_P, axis=1)
        out.w = np.full(self.out_P, float(out.w[0]))
        return out


def make_stride_level_learner(cfg: PI2AANConfig, seed: int | None = None) -> StrideLevelLearner:
    """The stride-level comparison learner for ``cfg`` (its P only sizes the rows handed out)."""
    return StrideLevelLearner(cfg, seed)


def ilc_update(G: np.ndarray, e: np.ndarray, forgetting: float, gain: float, deadband_deg: float,
               g_max: float) -> np.ndarray:
    """G_{k+1,j} = clip(f_R·G_{k,j} + k_R·max(Δθ̄_{k,j} − δ, 0), 0, g_max) per phase bin j.

    The robot's assistance in bin j is raised by the stride's error there beyond
    the dead-band δ (errors within normal variability are ignored) and decays by
    f_R every stride; Emken et al. (2007) show assistance fades only if the robot
    forgets faster than the human (f_R below the human's retention factor).
    """
    return np.clip(forgetting * G + gain * np.maximum(e - deadband_deg, 0.0), 0.0, g_max)


class _NoiselessLearner(PersistMixin):
    """Shared plumbing: every stride is a noiseless evaluation stride with its J."""

    type_name = ""
    config_class = PI2AANConfig
    cfg: PI2AANConfig

    def __init__(self, cfg: PI2AANConfig, seed: int | None = None) -> None:
        self.cfg = cfg
        self.seed = int(cfg.seed if seed is None else seed)
        self.N, self.P = cfg.N, cfg.P
        self.centers = kernel_centers(self.P)
        self._center_bins = np.array([segment_of(float(c), self.N) for c in self.centers])
        self.reset()

    # subclasses: _init_state(), _learn(e) -> bool, _bin_gains() -> (N,)
    def _init_state(self) -> None:
        pass

    def _learn(self, e: np.ndarray) -> bool:
        return False

    def _bin_gains(self) -> np.ndarray:
        return np.zeros(self.N)

    def reset(self) -> StrideOutcome:
        self.n_strides = 0
        self.n_skipped = 0
        self._init_state()
        return self._outcome(False, None, False)

    def step(self, seg_rms_err_deg: np.ndarray, valid: bool, j_err_deg: np.ndarray | None = None) -> StrideOutcome:
        e = check_errors(seg_rms_err_deg, self.N, bool(valid))
        e_J = e if j_err_deg is None else check_errors(j_err_deg, self.N, bool(valid))
        if not valid:
            self.n_skipped += 1
            return self._outcome(False, None, True)
        self.n_strides += 1
        updated = self._learn(e)
        return self._outcome(updated, epoch_cost(e_J), False)

    def g_centers(self) -> np.ndarray:
        """g at the P kernel centres: the gain of the bin holding each centre."""
        return self._bin_gains()[self._center_bins].copy()

    def _outcome(self, updated: bool, J: float | None, skipped: bool) -> StrideOutcome:
        G = self._bin_gains()
        return StrideOutcome(
            policy=np.repeat(G[:, None], self.P, axis=1),  # flat rows: g ≡ G_j in segment j
            kind=EVALUATION,
            w=self.g_centers(),
            updated=updated,
            J=J,
            mode=INTERVENTION,
            mode_changed=False,
            skipped=skipped,
        )

    def current(self) -> StrideOutcome:
        return self._outcome(False, None, False)

    def _extra_state(self) -> dict:
        return {}

    def _load_extra(self, d: dict) -> None:
        pass

    def state_dict(self) -> dict:
        d = self._state_header()
        d.update(n_strides=self.n_strides, n_skipped=self.n_skipped, **self._extra_state())
        return d

    def load_state_dict(self, d: dict) -> None:
        self._check_state(d)
        self.n_strides = int(d["n_strides"])
        self.n_skipped = int(d["n_skipped"])
        self._load_extra(d)


class NoAssistLearner(_NoiselessLearner):
    """No assistance: a zero policy always."""

    type_name = "none"


class FixedLearner(_NoiselessLearner):
    """A constant landscape g ≡ ``cfg.fixed_g`` over the whole cycle."""

    type_name = "fixed"

    def _bin_gains(self) -> np.ndarray:
        return np.full(self.N, self.cfg.fixed_g)


class ILCLearner(_NoiselessLearner):
    """Error-based ILC assist-as-needed per phase bin (:func:`ilc_update`), starting flat at w_init."""

    type_name = "ilc"

    def _init_state(self) -> None:
        self.G = np.full(self.N, self.cfg.w_init)

    def _learn(self, e: np.ndarray) -> bool:
        c = self.cfg
        self.G = ilc_update(self.G, e, c.ilc_forgetting, c.ilc_gain, c.ilc_deadband_deg, c.g_max)
        return True

    def _bin_gains(self) -> np.ndarray:
        return self.G

    def _extra_state(self) -> dict:
        return {"G": self.G.tolist()}

    def _load_extra(self, d: dict) -> None:
        self.G = np.array(d["G"], dtype=float).reshape(self.N)
