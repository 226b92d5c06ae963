"""The simulated person's normative sagittal ankle angle over the gait cycle (treadmill, ~1 m/s).

An authored model: a shape-preserving (PCHIP) periodic curve through landmarks of the typical adult
ankle pattern at slow walking speed (Perry & Burnfield, *Gait Analysis*, 2010; Winter, *Biomechanics
and Motor Control of Human Movement*, 2009): heel strike slightly plantarflexed (0 %),
loading-response plantarflexion (~5 %), progressive stance dorsiflexion to a maximum near 47 %, rapid
push-off plantarflexion to a minimum just after toe-off (~65 %), and a swing dorsiflexion peak near
83 % that clears the foot. Its range of motion (26 deg, fundamental 6.0 deg) is that of rom_scale = 1;
the person's default rom_scale is fitted to the real treadmill recording (orthosis_sim.subject).
Per-subject differences warp the landmark timing (toe-off), scale the range of motion and shift the
curve; docs/person_model.md lists the landmarks and how they compare with a published normative band.

Angles are in degrees here (the landmarks are authored in degrees); the simulation converts once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LANDMARKS", "TOE_OFF_FRAC", "BaselineShape", "stride_perturbation"]

#: (fraction of the cycle, angle in degrees, dorsiflexion positive); heel strike at 0.
LANDMARKS: tuple[tuple[float, float], ...] = (
    (0.00, -2.0),   # heel strike, slight plantarflexion
    (0.05, -6.0),   # loading response: maximum stance plantarflexion
    (0.12, -2.0),
    (0.20, 3.0),
    (0.30, 7.0),
    (0.40, 10.5),
    (0.47, 12.5),   # maximum stance dorsiflexion (heel rise)
    (0.53, 10.5),
    (0.57, 5.0),
    (0.60, -1.5),   # push-off
    (0.63, -9.0),   # toe-off region
    (0.655, -13.5),  # maximum plantarflexion, just after toe-off
    (0.69, -10.0),
    (0.73, -4.5),
    (0.77, 0.0),
    (0.83, 3.5),    # maximum swing dorsiflexion (foot clearance)
    (0.89, 1.5),
    (0.94, -1.0),
    (0.98, -1.8),
)

#: toe-off of the authored landmarks (fraction of the cycle); a subject's own toe-off warps them.
TOE_OFF_FRAC = 0.62


@dataclass(frozen=True)
class BaselineShape:
    """One subject's mean baseline θ_b(φ) on a fine periodic grid (degrees, and degrees per cycle).

    ``toe_off_frac`` moves the stance landmarks (scaled by toe_off/0.62) and the swing ones (mapped
    onto [toe_off, 1]); ``rom_scale`` scales the excursion about the cycle mean; ``offset_deg``
    shifts the whole curve (orthosis fit, neutral-angle calibration).
    """

    toe_off_frac: float = TOE_OFF_FRAC
    rom_scale: float = 1.0
    offset_deg: float = 0.0
    grid: int = 2000

    def __post_init__(self) -> None:
        from scipy.interpolate import PchipInterpolator

        if not 0.5 < self.toe_off_frac < 0.75:
            raise ValueError(f"toe_off_frac = {self.toe_off_frac}: expected in (0.5, 0.75)")
        x = np.array([p for p, _ in LANDMARKS])
        y = np.array([a for _, a in LANDMARKS])
        r = self.toe_off_frac / TOE_OFF_FRAC
        xs = np.where(x <= TOE_OFF_FRAC, x * r,
                      self.toe_off_frac + (x - TOE_OFF_FRAC) * (1 - self.toe_off_frac) / (1 - TOE_OFF_FRAC))
        # periodic: wrap three landmarks on each side so the PCHIP slopes at 0 and 1 agree
        xw = np.concatenate([xs[-3:] - 1.0, xs, xs[:3] + 1.0])
        yw = np.concatenate([y[-3:], y, y[:3]])
        f = PchipInterpolator(xw, yw)
        u = np.arange(self.grid) / self.grid
        a = f(u)
        mean = a.mean()
        a = mean + self.rom_scale * (a - mean) + self.offset_deg
        da = self.rom_scale * f.derivative()(u)  # degrees per cycle
        object.__setattr__(self, "_angle", a)
        object.__setattr__(self, "_slope", da)

    @property
    def angle_grid(self) -> np.ndarray:
        """θ_b at u = i/grid (degrees)."""
        return self._angle  # type: ignore[attr-defined]

    @property
    def slope_grid(self) -> np.ndarray:
        """dθ_b/du at u = i/grid (degrees per cycle)."""
        return self._slope  # type: ignore[attr-defined]

    def angle_deg(self, u: np.ndarray | float) -> np.ndarray:
        """θ_b at cycle fractions u (periodic linear interpolation of the fine grid)."""
        return interp_periodic(self._angle, u)  # type: ignore[attr-defined]

    def cycle(self, S: int = 100) -> np.ndarray:
        """θ_b at φ = 2π s/S, s = 0…S−1 (degrees)."""
        return self.angle_deg(np.arange(S) / S)


def interp_periodic(grid_values: np.ndarray, u: np.ndarray | float) -> np.ndarray:
    """Linear interpolation of values on a uniform periodic grid over [0, 1) at u (wrapped)."""
    n = grid_values.shape[-1]
    pos = (np.asarray(u, dtype=float) % 1.0) * n
    i0 = np.floor(pos).astype(int) % n
    frac = pos - np.floor(pos)
    i1 = (i0 + 1) % n
    return grid_values[..., i0] * (1.0 - frac) + grid_values[..., i1] * frac


def stride_perturbation(coeffs: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A stride's smooth deviation from the mean shape, and its slope (degrees, degrees per cycle).

    δ(u) = sin²(πu) · Σ_h [a_h cos(2πhu) + b_h sin(2πhu)]: the window is zero with zero slope at
    heel strike, so consecutive strides join continuously (stride-to-stride variability in shape
    without a jump at the stride boundary). ``coeffs`` has shape (H, 2).
    """
    h = np.arange(1, coeffs.shape[0] + 1)[:, None]
    ang = 2 * np.pi * h * u[None, :]
    c, s = np.cos(ang), np.sin(ang)
    series = coeffs[:, 0:1] * c + coeffs[:, 1:2] * s
    dseries = 2 * np.pi * h * (-coeffs[:, 0:1] * s + coeffs[:, 1:2] * c)
    w = np.sin(np.pi * u) ** 2
    dw = np.pi * np.sin(2 * np.pi * u)
    ssum = series.sum(axis=0)
    return w * ssum, dw * ssum + w * dseries.sum(axis=0)
