"""Gait-phase estimation (Sec. II-A of the paper): adaptive oscillators, heel-strike correction, strides.

The core (this package minus ``phase_estimator_node``) has no rclpy import.
"""

from gait_common.compiled import use_compiled

__path__ = use_compiled(__name__, __path__)  # the compiled cores, if built and current (gait_common.compiled)

from .config import PhaseEstimatorConfig
from .estimator import EstimatorCounters, PhaseEstimator, PhaseSample, stamp_to_seconds

__all__ = ["PhaseEstimatorConfig", "PhaseEstimator", "PhaseSample", "EstimatorCounters", "stamp_to_seconds"]
