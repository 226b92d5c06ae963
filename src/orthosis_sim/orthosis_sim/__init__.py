"""Simulated ankle, orthosis and learning human: a drop-in replacement for the SAFE orthosis driver's topics."""

from gait_common.compiled import use_compiled

__path__ = use_compiled(__name__, __path__)  # the compiled cores, if built and current (gait_common.compiled)
