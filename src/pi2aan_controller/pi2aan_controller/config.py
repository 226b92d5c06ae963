"""Configuration of the PI²-AAN learner and of the impedance force field.

Defaults are Sec. III-D of the paper; where the paper is silent the default is
the reading in ``docs/reading_notes.md`` (note numbers cited per field).
Both classes are read from ``config/pi2aan.yaml``, whose ``/**`` section holds
the values the two must share (P, mu, g_max, kernel_distance), so the impedance
node evaluates exactly the landscape the learner shapes.
"""

from __future__ import annotations

from dataclasses import dataclass

from gait_common.config import Config, ConfigError, param

from . import registry
from .registry import ERROR_BOUNDS, EXPLORATIONS

__all__ = ["PI2AANConfig", "ExplorationSettings", "BoundsSettings", "ComparisonSettings", "ImpedanceConfig",
           "PolicyWaitConfig", "LEARNERS", "ConfigError"]

#: values of ``PI2AANConfig.learner`` (the registry's names; :func:`pi2aan_controller.registry.make_learner`)
LEARNERS = registry.LEARNERS


def _check_lambda(name: str, value: tuple[float, ...]) -> None:
    if len(value) != 2:
        raise ConfigError(
            f"parameter '{name}' = {list(value)!r}: expected 2 values [lambda_theta, lambda_g] (Lambda of (7))"
        )
    if value[0] == 0.0 and value[1] == 0.0:
        raise ConfigError(f"parameter '{name}' = {list(value)!r}: expected at least one weight > 0")


# ---- the settings of each strategy, one group each (their ranges are declared here, once) --------


@dataclass(frozen=True)
class ExplorationSettings:
    """The exploration noise of PI²-AAN (:mod:`pi2aan_controller.exploration`): which one, and its settings."""

    exploration: str = param(
        "decay", choices=EXPLORATIONS,
        doc="the exploration noise: 'decay', sigma decayed by gamma (the paper), or 'cma', its covariance adapted "
        "from the probability-weighted samples of each update (PI2-CMA, Stulp & Sigaud 2012; the paper's Sec. V)",
    )
    sigma: float = param(0.03, lo=0.0, lo_open=True, doc="initial std of the exploration noise", unit="1/deg")
    gamma: float = param(
        0.992, lo=0.0, hi=1.0, lo_open=True, doc="per-stride decay of sigma after a mode change (reading note 5)"
    )
    noise_per_segment: bool = param(
        True, doc="draw eps per stride and segment (reading note 5); false: one draw per stride for all segments"
    )
    sigma_decay: str = param(
        "update", choices=("stride", "update"),
        doc="reading note 5: 'stride' decays sigma by gamma per stride (Sec. III-D); 'update' decays the "
        "variance sigma^2 by gamma per update (Algorithm 1, Sec. II-C); both restart at a mode change",
    )
    cma_sigma_min: float = param(
        0.003, lo=0.0, lo_open=True, doc="'cma': lower bound of the std along any direction", unit="1/deg"
    )
    cma_sigma_max: float = param(0.1, lo=0.0, lo_open=True, doc="'cma': upper bound of that std", unit="1/deg")
    cma_learning_rate: float = param(
        1.0, lo=0.0, hi=1.0, lo_open=True, doc="'cma': low-pass weight of the new covariance (1 = replace)"
    )

    def check_exploration(self) -> None:
        if self.cma_sigma_min > self.cma_sigma_max:
            raise ConfigError(
                f"parameter 'cma_sigma_min' = {self.cma_sigma_min!r}: expected at most cma_sigma_max = "
                f"{self.cma_sigma_max!r}"
            )


@dataclass(frozen=True)
class BoundsSettings:
    """The error bounds of the mode rule (14) (:mod:`pi2aan_controller.error_bounds`): which, and their settings."""

    beta_u_deg: float = param(1.5, lo=0.0, lo_open=True, doc="compliance -> intervention above this mean J", unit="deg")
    beta_l_deg: float = param(0.5, lo=0.0, doc="intervention -> compliance below this mean J", unit="deg")
    error_bounds: str = param(
        "fixed", choices=ERROR_BOUNDS,
        doc="beta_u, beta_l of (14): 'fixed' (the paper) or 'adaptive', lowered by bounds_factor each time a "
        "compliance period has held for bounds_hold_epochs evaluations, never below bounds_floor_deg "
        "(the paper's Sec. V; docs/pi2aan_extensions.md)",
    )
    bounds_hold_epochs: int = param(
        8, lo=1, hi=10000, doc="'adaptive': evaluation epochs in compliance that earn one tightening"
    )
    bounds_factor: float = param(
        0.9, lo=0.0, hi=1.0, lo_open=True, doc="'adaptive': beta_l and beta_u are multiplied by this per tightening"
    )
    bounds_floor_deg: float = param(
        0.3, lo=0.0, doc="'adaptive': beta_l never below this (set from the subject's baseline variability)",
        unit="deg",
    )

    def check_bounds(self) -> None:
        if self.beta_l_deg >= self.beta_u_deg:
            raise ConfigError(
                f"parameter 'beta_l_deg' = {self.beta_l_deg!r}: expected below beta_u_deg = {self.beta_u_deg!r}"
            )
        if self.error_bounds == "adaptive" and self.bounds_floor_deg > self.beta_l_deg:
            raise ConfigError(
                f"parameter 'bounds_floor_deg' = {self.bounds_floor_deg!r}: expected at most beta_l_deg = "
                f"{self.beta_l_deg!r} (the bounds only tighten)"
            )


@dataclass(frozen=True)
class ComparisonSettings:
    """The noiseless comparison learners (:mod:`pi2aan_controller.comparison_learners`): 'fixed' and 'ilc'."""

    fixed_g: float = param(0.5, lo=0.0, doc="constant g of the 'fixed' learner", unit="1/deg")
    ilc_forgetting: float = param(
        0.8, lo=0.0, hi=1.0, doc="forgetting factor f_R of the ILC learner (must be below the human's)"
    )
    ilc_gain: float = param(0.05, lo=0.0, doc="error gain k_R of the ILC learner", unit="1/deg^2")
    ilc_deadband_deg: float = param(1.0, lo=0.0, doc="per-bin error dead-band of the ILC learner", unit="deg")


@dataclass(frozen=True)
class PI2AANConfig(ComparisonSettings, BoundsSettings, ExplorationSettings, Config):
    """Everything the stride-by-stride learners need (Sec. II-B, II-C, III-D): the fields below, shared by
    the learners, and each strategy's group of settings (above). The parameter-file keys are the
    field names of all of them, one flat section ``pi2aan_learner``."""

    node_name = "pi2aan_learner"

    # -- which learner ---------------------------------------------------------------
    learner: str = param("pi2aan", choices=LEARNERS, doc="learner driving the landscape")
    seed: int = param(0, lo=0, hi=2**63 - 1, doc="seed of the exploration-noise generator")
    # -- landscape (4)-(5) -----------------------------------------------------------
    P: int = param(10, lo=1, hi=200, doc="number of Gaussian kernels of the landscape (4)")
    mu: float = param(5.0, lo=0.0, lo_open=True, doc="kernel width parameter of (5)", unit="1/rad^2")
    kernel_distance: str = param(
        "plain", choices=("plain", "circular"), doc="phi - phi_i in (5): plain (paper) or wrapped (reading note 4)"
    )
    g_max: float = param(2.0, lo=0.0, lo_open=True, doc="upper bound of w and of g (reading note 11)", unit="1/deg")
    w_init: float = param(0.0, lo=0.0, doc="initial (flat) shape parameters w_init", unit="1/deg")
    # -- PI² (6)-(12) ----------------------------------------------------------------
    N: int = param(10, lo=1, hi=200, doc="number of phase segments of a roll-out")
    K: int = param(4, lo=1, hi=1000, doc="exploration strides per update")
    M: int = param(4, lo=1, hi=1000, doc="epochs between mode decisions (14)")
    cost_error: str = param(
        "deadband", choices=("raw", "deadband"),
        doc="reading note 2: the error of (7) and (13): 'raw' theta_d - theta_m (2), or 'deadband', the "
        "dead-banded error of (3)",
    )
    deadband_deg: float = param(1.0, lo=0.0, doc="dead-band theta_db of (3), shared with the impedance node",
                                unit="deg")
    cost_gain: str = param(
        "applied", choices=("signed", "applied"),
        doc="g of (7): 'signed', the landscape of the drawn parameters, or 'applied', max(g, 0) as the "
        "impedance loop applies it (reading note 11)",
    )
    segment_cost_frame: str = param(
        "stride", choices=("real_time", "stride"),
        doc="reading note 19: the segment errors of (7): 'real_time', theta_d at the estimated phase against "
        "theta_m sample by sample, segmented by the estimated phase; 'stride', the completed stride "
        "time-normalised between its boundaries, theta_d at the normalised phase, segmented by it",
    )
    epoch_cost_frame: str = param(
        "stride", choices=("real_time", "stride"),
        doc="reading note 19: the same choice for J of (13), the latter half of the evaluation stride",
    )
    rho: float = param(0.1, lo=0.0, doc="R = rho * I_P, control-cost weight of (6a) (reading note 7)")
    h: float = param(10.0, lo=0.0, lo_open=True, doc="sensitivity h of (9) (reading note 7)")
    weighting: str = param(
        "paper", choices=("paper", "theodorou"), doc="segment weight of (11): N-n (paper) or N-n+1 (reading note 8)"
    )
    # -- hierarchical evaluation (13)-(14) -------------------------------------------
    J_init_deg: float = param(2.5, lo=0.0, doc="initial high-level cost J_init", unit="deg")
    lambda_intervention: tuple[float, ...] = param(
        (80.0, 5.0), lo=0.0, doc="Lambda = [lambda_theta, lambda_g] of (7) in intervention mode"
    )
    lambda_compliance: tuple[float, ...] = param(
        (5.0, 80.0), lo=0.0, doc="Lambda = [lambda_theta, lambda_g] of (7) in compliance mode"
    )

    def check(self) -> None:
        self.check_bounds()
        self.check_exploration()
        _check_lambda("lambda_intervention", self.lambda_intervention)
        _check_lambda("lambda_compliance", self.lambda_compliance)
        for name in ("w_init", "fixed_g"):
            if getattr(self, name) > self.g_max:
                raise ConfigError(
                    f"parameter '{name}' = {getattr(self, name)!r}: expected in [0.0, g_max = {self.g_max!r}]"
                )
        if self.N == 1 and self.weighting == "paper":
            raise ConfigError(
                "parameter 'N' = 1: the (N - n) weight of (11) gives the only segment no weight; "
                "expected N >= 2, or weighting 'theodorou'"
            )


@dataclass(frozen=True)
class ImpedanceConfig(Config):
    """What the impedance node needs on its per-sample path: (1)-(5) and the target sampling."""

    node_name = "impedance_controller"

    tau_max_nm: float = param(5.0, lo=0.0, lo_open=True, hi=50.0, doc="torque bound tau_max of (1)", unit="N*m")
    deadband_deg: float = param(1.0, lo=0.0, doc="dead-band theta_db of (3)", unit="deg")
    field: str = param(
        "assist", choices=("assist", "enhance"),
        doc="the force field of (1): 'assist' toward theta_d (the paper), or 'enhance', the error-enhancing field "
        "of the paper's Sec. V, the same law pushing away from theta_d (bounded by tau_max; the driver's limits "
        "are unchanged)",
    )
    g_max: float = param(2.0, lo=0.0, lo_open=True, doc="|g| is clipped to this (reading note 11)", unit="1/deg")
    P: int = param(10, lo=1, hi=200, doc="number of Gaussian kernels of the landscape (4)")
    N: int = param(10, lo=1, hi=200, doc="phase segments of a stride policy (the learner's N, Sec. II-B)")
    mu: float = param(5.0, lo=0.0, lo_open=True, doc="kernel width parameter of (5)", unit="1/rad^2")
    kernel_distance: str = param(
        "plain", choices=("plain", "circular"), doc="phi - phi_i in (5): plain (paper) or wrapped (reading note 4)"
    )
    target_samples: int = param(200, lo=2, hi=100000, doc="samples S of the target trajectory over one cycle")


@dataclass(frozen=True)
class PolicyWaitConfig(Config):
    """The lock-step wait rule of the impedance loop (DESIGN.md, per-sample determinism): hold the
    answer to a sample until its stride's policy has arrived. Off in real time."""

    node_name = "impedance_controller"

    wait_for_policy: bool = param(False, doc="lock-step: hold a sample until its stride's policy has arrived")
    policy_timeout_s: float = param(
        1.0, lo=0.01, hi=60.0, doc="wall time to wait for a policy before using the last landscape", unit="s"
    )
