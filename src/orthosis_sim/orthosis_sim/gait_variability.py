"""How one person's strides differ from each other: the stride-to-stride variability of the ankle angle.

The structure follows what a gait lab measures on real treadmill walking (docs/person_model.md,
"Variability"; issue 26): the across-stride SD does not vanish at heel strike and peaks near
push-off, a good part of the deviation lies in harmonics 5–10, and push-off itself moves from stride
to stride. Three parts, each continuous across the stride boundary:

- **stride time**: AR(1) around the subject's mean, relative deviation dev_k with SD ``stride_time_cv``;
- **push-off timing**: the mean curve is warped near push-off, θ_b(u − s_k w(u)), where
  s_k = ``toe_off_sd``·z_k + ``toe_off_stride_coupling``·dev_k shifts push-off (and toe-off) by a
  fraction of the cycle, and w(u) is a raised-cosine bump of half-width :data:`PUSH_OFF_HALF_WIDTH`
  centred on toe-off (zero at heel strike, so strides join);
- **shape**: δ(u) = e(u)·η(k + u), an envelope e(u) (periodic, positive, RMS ``shape_sd_deg``, its
  log a two-harmonic series ``shape_envelope``) times a smooth unit-variance Gaussian process η in
  cycle time: white noise at :data:`KNOTS` knots per stride through a critically damped second-order
  low-pass with corner ``shape_corner_harmonic`` (cycles⁻¹), linear between knots. η runs on across
  strides, so δ is continuous at heel strike without being forced to zero there.

The fitted values and their source are in orthosis_sim.human.Subject (scripts/fit_person_variability.py).
Plain numpy; the caller owns the random stream and passes the draws in.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["KNOTS", "PUSH_OFF_HALF_WIDTH", "DRAWS_PER_STRIDE", "ShapeProcess", "envelope", "push_off_bump",
           "stride_angles", "stride_angles_rows"]

#: knots of the shape process per stride (its resolution: harmonics well above 10 are resolved)
KNOTS = 50
#: half-width of the push-off warp (fraction of the cycle): heel rise to mid-swing around toe-off
PUSH_OFF_HALF_WIDTH = 0.15
#: normal draws per stride: stride time, push-off timing, and the knots' innovations
DRAWS_PER_STRIDE = 2 + KNOTS


def envelope(u: np.ndarray, sd_deg: float, coeffs: tuple[float, ...]) -> np.ndarray:
    """e(u) = sd · g(u)/RMS(g), log g = Σ_m a_m cos 2πmu + b_m sin 2πmu, coeffs = (a1, b1, a2, b2, …).

    The RMS is over the cycle (a fine grid), so ``sd`` is the RMS of the shape deviation's SD.
    """
    def g(x: np.ndarray) -> np.ndarray:
        s = np.zeros_like(x)
        for m in range(len(coeffs) // 2):
            ang = 2 * math.pi * (m + 1) * x
            s += coeffs[2 * m] * np.cos(ang) + coeffs[2 * m + 1] * np.sin(ang)
        return np.exp(s)

    grid = np.arange(1000) / 1000
    rms = math.sqrt(float(np.mean(g(grid) ** 2)))
    return sd_deg * g(np.asarray(u, dtype=float)) / rms


def push_off_bump(u: np.ndarray, toe_off_frac: float) -> np.ndarray:
    """w(u): 1 at toe-off, falling as a raised cosine to 0 at ± PUSH_OFF_HALF_WIDTH (0 elsewhere)."""
    x = (np.asarray(u, dtype=float) - toe_off_frac) / PUSH_OFF_HALF_WIDTH
    return np.where(np.abs(x) < 1.0, 0.5 * (1.0 + np.cos(math.pi * x)), 0.0)


class ShapeProcess:
    """η: white noise at KNOTS knots a stride, low-passed twice (critically damped), unit variance.

    y_n = 2a y_{n−1} − a² y_{n−2} + (1 − a)² x_n with a = exp(−2π f_c / KNOTS), scaled by the filter's
    stationary SD. Starts at rest (the first strides settle within a few knots for f_c ≥ 1).
    """

    def __init__(self, corner_harmonic: float) -> None:
        if not corner_harmonic > 0:
            raise ValueError(f"shape_corner_harmonic = {corner_harmonic}: expected > 0")
        a = math.exp(-2.0 * math.pi * corner_harmonic / KNOTS)
        self._c1, self._c2, self._g = 2.0 * a, -a * a, (1.0 - a) ** 2
        # stationary variance of this AR(2) (double pole a): g²(1 + a²)/(1 − a²)³
        self._scale = 1.0 / math.sqrt(self._g**2 * (1.0 + a * a) / (1.0 - a * a) ** 3)
        self._y1 = self._y2 = 0.0

    def next_stride(self, innovations: np.ndarray) -> np.ndarray:
        """η at the stride's KNOTS + 1 knots u = 0, 1/KNOTS, …, 1 (the first is the last stride's end)."""
        out = [self._y1 * self._scale]
        c1, c2, g, y1, y2 = self._c1, self._c2, self._g, self._y1, self._y2
        for x in innovations.tolist():
            y = c1 * y1 + c2 * y2 + g * x
            y2, y1 = y1, y
            out.append(y)
        self._y1, self._y2 = y1, y2
        knots = np.asarray(out)
        knots[1:] *= self._scale
        return knots


_KNOT_U = np.linspace(0.0, 1.0, KNOTS + 1)


def stride_angles(u: np.ndarray, base_grid: np.ndarray, env_grid: np.ndarray, bump_grid: np.ndarray,
                  shift: float, knots: np.ndarray) -> np.ndarray:
    """θ_b(u − s·w(u)) + e(u)·η(u) (degrees) at cycle fractions u ∈ [0, 1) of one stride.

    ``base_grid``, ``env_grid``, ``bump_grid`` are θ_b, e and w on the periodic grid i/N; ``shift`` is
    s_k; ``knots`` the stride's η (ShapeProcess.next_stride).
    """
    n = base_grid.shape[-1]
    pos = u * n
    i0 = pos.astype(int) % n
    f = pos - np.floor(pos)
    i1 = (i0 + 1) % n
    env = env_grid[i0] * (1.0 - f) + env_grid[i1] * f
    w = bump_grid[i0] * (1.0 - f) + bump_grid[i1] * f
    warped = ((u - shift * w) % 1.0) * n
    j0 = warped.astype(int) % n
    g = warped - np.floor(warped)
    j1 = (j0 + 1) % n
    base = base_grid[j0] * (1.0 - g) + base_grid[j1] * g
    return base + env * np.interp(u, _KNOT_U, knots)


def stride_angles_rows(u: np.ndarray, base_grids: np.ndarray, env_grids: np.ndarray, bump_grids: np.ndarray,
                       shift: np.ndarray, knots: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
    """:func:`stride_angles` of P strides at once (stride p: u[p], the grids' row rows[p] (default
    p), shift[p], knots[p]).

    The same operations element by element (so the same bits per row); the grids are read through
    flat indices, and the knots interpolated row by row with np.interp itself.
    """
    p, n = u.shape[0], base_grids.shape[-1]
    off = ((np.arange(p) if rows is None else np.asarray(rows)) * n)[:, None]
    env_f, bump_f, base_f = env_grids.ravel(), bump_grids.ravel(), base_grids.ravel()
    pos = u * n
    i0 = pos.astype(int) % n
    f = pos - np.floor(pos)
    i1 = (i0 + 1) % n + off
    i0 += off
    g0 = 1.0 - f
    env = env_f[i0] * g0 + env_f[i1] * f
    w = bump_f[i0] * g0 + bump_f[i1] * f
    warped = ((u - shift[:, None] * w) % 1.0) * n
    j0 = warped.astype(int) % n
    g = warped - np.floor(warped)
    j1 = (j0 + 1) % n + off
    j0 += off
    base = base_f[j0] * (1.0 - g) + base_f[j1] * g
    eta = np.empty_like(u)
    for r in range(p):
        eta[r] = np.interp(u[r], _KNOT_U, knots[r])
    return base + env * eta
