"""PI2-AAN: the phase-dependent impedance force field (1)-(5), the PI2-AAN landscape learner (6)-(14), comparison
learners and the target trajectory.

Cores (numpy only, no rclpy): ``impedance`` (1)-(5), ``pi2`` (6)-(11), ``learner``
(PI²-AAN, Algorithm 1), ``learner_base`` (the StrideLearner protocol, its outcome, costs and state
file), ``exploration`` and ``error_bounds`` (PI²-AAN's strategies), ``comparison_learners`` (fixed,
ILC, stride-level, none), ``registry`` (the names of all of them, ``make_learner``), ``target``
(θ_d), ``stride`` (per-segment RMS error), ``config`` (PI2AANConfig, ImpedanceConfig). See
docs/pi2aan_controller.md.
"""

from gait_common.compiled import use_compiled

__path__ = use_compiled(__name__, __path__)  # the compiled cores, if built and current (gait_common.compiled)
