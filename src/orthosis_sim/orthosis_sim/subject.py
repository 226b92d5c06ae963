"""Who the simulated person is: every parameter with its valid range and how the population draws it.

One declaration (gait_common.config's pattern): each field of :class:`Subject` is a :func:`person`
parameter with its default (the population mean, docs/person_model.md gives the source of each),
the range a value must lie in, and the population's draw: its spread about the default and the range
the draw is clipped to. orthosis_sim.population draws from these declarations, in declaration order
(``shape_deg`` first), one normal variate per scalar; the parameter-file keys (``person_set``) are the
field names.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np

from gait_common.config import Config, ConfigError, param

__all__ = ["Draw", "Subject", "person"]


class Draw(NamedTuple):
    """How the population spreads one parameter about its default d (z ~ N(0, 1)), then clips it.

    kind ``normal``: d + spread·z; ``lognormal``: d·exp(spread·z); ``lognormal_complement``:
    1 − (1 − d)·exp(spread·z) (a retention factor near 1); ``harmonics``: the values of a shape
    series, (a_h, b_h) ~ N(0, (spread/h)²), h = 1, 1, 2, 2, 3, 3 (not clipped).
    """

    kind: str
    spread: float
    lo: float = -np.inf
    hi: float = np.inf

    def value(self, default: Any, z: np.ndarray) -> Any:
        if self.kind == "harmonics":
            h = np.repeat(np.arange(1, z.size // 2 + 1), 2)
            return tuple(float(v) for v in self.spread * z / h)
        x = float(z[0])
        if self.kind == "normal":
            v = default + self.spread * x
        elif self.kind == "lognormal":
            v = default * np.exp(self.spread * x)
        elif self.kind == "lognormal_complement":
            v = 1.0 - (1.0 - default) * np.exp(self.spread * x)
        else:
            raise ValueError(f"draw kind {self.kind!r}: expected normal, lognormal, lognormal_complement or harmonics")
        return float(min(self.hi, max(self.lo, v)))

    @property
    def draws(self) -> int:
        """Normal variates this draw consumes."""
        return 6 if self.kind == "harmonics" else 1


def person(default: Any, *, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
           hi_open: bool = False, doc: str = "", unit: str = "", draw: Draw | None = None) -> Any:
    """A :func:`gait_common.config.param` with the population's draw (None: the same for everyone)."""
    f = param(default, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open, doc=doc, unit=unit)
    f.metadata = MappingProxyType({**f.metadata, "draw": draw})
    return f


@dataclass(frozen=True)
class Subject(Config):
    """One simulated participant. Defaults are the population means (docs/person_model.md)."""

    name: str = param("default", doc="the subject's label in results")
    # --- gait -----------------------------------------------------------------------------------
    stride_time_s: float = person(1.10, lo=0.5, hi=2.5, unit="s", doc="mean stride time (treadmill 1 m/s, adult)",
                                  draw=Draw("normal", 0.06, 0.9, 1.35))
    stride_time_cv: float = person(0.0070, lo=0.0, hi=0.1, doc="stride-to-stride CV of the stride time, before "
                                   "the foot switches' jitter (fitted: scripts/fit_person_variability.py)",
                                   draw=Draw("lognormal", 0.25, 0.004, 0.03))
    stride_time_ar: float = person(0.5, lo=0.0, hi=1.0, hi_open=True,
                                   doc="AR(1) correlation of successive stride times")
    toe_off_frac: float = person(0.62, lo=0.52, hi=0.72, doc="stance share of the cycle (Perry 2010)",
                                 draw=Draw("normal", 0.012, 0.58, 0.66))
    toe_off_sd: float = person(0.0061, lo=0.0, hi=0.03, doc="stride-to-stride SD of push-off and toe-off timing, "
                               "fraction of the cycle (fitted)")
    toe_off_stride_coupling: float = person(0.1, lo=-2.0, hi=2.0, doc="push-off timing shift per relative "
                                            "stride-time deviation (fitted regression)")
    rom_scale: float = person(1.30, lo=0.5, hi=2.0, doc="range of motion relative to the authored landmark curve "
                              "(fitted: scripts/fit_person_variability.py)", draw=Draw("normal", 0.10, 1.04, 1.56))
    offset_deg: float = person(0.0, lo=-20.0, hi=20.0, unit="deg", doc="constant shift of the curve (orthosis fit)",
                               draw=Draw("normal", 1.5, -4.0, 4.0))
    shape_deg: tuple[float, ...] = person((), lo=-20.0, hi=20.0, unit="deg", doc="the subject's own fixed smooth "
                                          "shape deviation (a1, b1, a2, b2, …)", draw=Draw("harmonics", 0.6))
    shape_sd_deg: float = person(0.80, lo=0.0, hi=5.0, unit="deg", doc="RMS over the cycle of the SD of the "
                                 "stride-to-stride shape deviation (fitted)", draw=Draw("lognormal", 0.3, 0.35, 1.7))
    shape_envelope: tuple[float, ...] = person((0.224, -0.179, -0.18, -0.057), lo=-5.0, hi=5.0,
                                               doc="log-envelope of that SD over the cycle, (a1, b1, a2, b2) (fitted)")
    shape_corner_harmonic: float = person(2.29, lo=0.0, hi=25.0, lo_open=True, doc="corner of the shape process's "
                                          "spectrum, harmonics of the stride (fitted)")
    motor_noise_nm: float = person(0.05, lo=0.0, hi=2.0, unit="N·m", doc="within-stride motor noise torque (SD)",
                                   draw=Draw("lognormal", 0.5, 0.01, 0.1))
    motor_noise_tc_s: float = person(0.08, lo=0.0, hi=1.0, lo_open=True, unit="s", doc="its correlation time",
                                     draw=Draw("lognormal", 0.5, 0.03, 0.3))
    # --- limb and own impedance (Lee & Hogan 2015; Rouse et al. 2014) ------------------------------
    inertia_kgm2: float = person(0.025, lo=0.001, hi=0.1, unit="kg·m²", doc="foot + shoe + worn orthosis",
                                 draw=Draw("normal", 0.003, 0.015, 0.04))
    k_swing_nm_rad: float = person(20.0, lo=1.0, hi=500.0, unit="N·m/rad", doc="own ankle stiffness in swing",
                                   draw=Draw("lognormal", 0.25, 8.0, 60.0))
    k_stance_nm_rad: float = person(250.0, lo=1.0, hi=2000.0, unit="N·m/rad", doc="in mid/late stance",
                                    draw=Draw("lognormal", 0.25, 100.0, 600.0))
    damping_ratio: float = person(0.6, lo=0.05, hi=3.0, doc="B = 2 ζ sqrt(K I)")
    # --- motor learning (per stride; Smith et al. 2006; Roemmich, Long & Bastian 2016) ------------
    a_fast: float = person(0.9335, lo=0.0, hi=1.0, hi_open=True, doc="fast retention per stride",
                           draw=Draw("lognormal_complement", 0.3, 0.88, 0.95))
    b_fast: float = person(0.0918, lo=0.0, hi=1.0, doc="fast learning rate per stride",
                           draw=Draw("lognormal", 0.4, 0.03, 0.12))
    a_slow: float = person(0.9978, lo=0.0, hi=1.0, doc="slow retention per stride",
                           draw=Draw("lognormal_complement", 0.5, 0.995, 0.9995))
    b_slow: float = person(0.0143, lo=0.0, hi=1.0, doc="slow learning rate per stride",
                           draw=Draw("lognormal", 0.5, 0.004, 0.03))
    tau_fast_rest_s: float = person(22.5, lo=0.0, lo_open=True, unit="s", doc="fast state's decay at rest",
                                    draw=Draw("lognormal", 0.3, 10.0, 60.0))
    tau_slow_rest_s: float = person(1800.0, lo=0.0, lo_open=True, unit="s", doc="slow state's decay at rest",
                                    draw=Draw("lognormal", 0.3, 600.0, 6000.0))
    # --- knowledge of the target (reading notes 14, 16) ---------------------------------------------
    knowledge_rate: float = person(0.3, lo=0.0, hi=1.0, doc="per stride, at fully perceptible torque",
                                   draw=Draw("lognormal", 0.3, 0.05, 1.0))
    torque_perception_nm: float = person(0.2, lo=0.0, lo_open=True, unit="N·m", doc="torque scale of perceptible "
                                         "guidance (no walking data)", draw=Draw("lognormal", 0.6, 0.05, 1.0))
    knowledge_tau_s: float = person(2400.0, lo=0.0, lo_open=True, unit="s", doc="how long knowledge of the target "
                                    "persists without guidance", draw=Draw("lognormal", 0.3, 600.0, 7200.0))
    slack_rate: float = person(0.014, lo=0.0, hi=0.5, doc="per stride, at fully perceptible assistance",
                               draw=Draw("lognormal", 0.8, 0.002, 0.1))
    field_memory_strides: float = person(10.0, lo=1.0, doc="window of the authority estimate (strides)")

    def check(self) -> None:
        for name in ("shape_deg", "shape_envelope"):
            if len(getattr(self, name)) % 2:
                raise ConfigError(f"parameter '{name}' of subject '{self.name}': expected (a_h, b_h) pairs, "
                                  f"got {len(getattr(self, name))} values")

    @classmethod
    def default(cls) -> Subject:
        """The population-mean subject (the one the acceptance tests use)."""
        return cls()

    def with_(self, **changes: Any) -> Subject:
        return replace(self, **changes)

    @classmethod
    def drawn(cls) -> tuple[dataclasses.Field, ...]:
        """The fields the population draws, in draw order: ``shape_deg`` first, then as declared."""
        fs = [f for f in dataclasses.fields(cls) if f.metadata.get("draw") is not None]
        return tuple(sorted(fs, key=lambda f: f.name != "shape_deg"))

    def stiffness(self, u: np.ndarray) -> np.ndarray:
        """Own ankle stiffness K_h(u) (N·m/rad) over the cycle fraction u.

        High while the foot is loaded (8 %…toe-off − 8 %), low in swing (toe-off + 3 %…96 %), with
        raised-cosine transitions (Lee & Hogan 2015; Lee, Rouse & Krebs 2016).
        """
        u = np.asarray(u, dtype=float) % 1.0
        to = self.toe_off_frac
        w = np.zeros_like(u)
        w[(u >= 0.08) & (u <= to - 0.08)] = 1.0
        r1 = (u > to - 0.08) & (u < to + 0.03)  # unloading ramp
        w[r1] = 0.5 * (1 + np.cos(np.pi * (u[r1] - (to - 0.08)) / 0.11))
        r2 = u >= 0.96
        w[r2] = 0.5 * (1 - np.cos(np.pi * (u[r2] - 0.96) / 0.12))
        r3 = u < 0.08
        w[r3] = 0.5 * (1 - np.cos(np.pi * (u[r3] + 0.04) / 0.12))
        return self.k_swing_nm_rad + (self.k_stance_nm_rad - self.k_swing_nm_rad) * w
