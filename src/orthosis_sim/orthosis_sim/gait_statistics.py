"""Stride-to-stride statistics of a sagittal ankle angle, measured as a gait lab measures them.

One measure for both sides of every comparison: the real treadmill recording (data/real_walking)
and the simulated person (orthosis_sim.calibration) are cut, normalised and summarised by the same
functions, so a difference between them is a difference of the walkers, not of the measure
(docs/person_model.md, "Fidelity"; issue 26 lists the statistics).

The measure: strides between consecutive heel strikes, each time-normalised to 101 points
(u = 0, 0.01, …, 1), the across-stride SD at each point (ddof = 1). The harmonic analysis uses the
100 periodic points u < 1 of each stride's deviation from the mean curve. Plain numpy; no rclpy.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

__all__ = [
    "GaitStatistics",
    "across_stride_sd",
    "bootstrap_bands",
    "fundamental",
    "fundamental_phase_sd_pct",
    "gait_statistics",
    "harmonic_shares",
    "normalise_strides",
    "peak_timing_pct",
    "statistics_of_record",
]

POINTS = 101
#: where peak plantarflexion is looked for (fraction of the cycle): push-off to early swing
PEAK_WINDOW = (0.45, 0.85)


@dataclass(frozen=True)
class GaitStatistics:
    """What the lab reports of one walker's strides (degrees, fractions, percent of the cycle)."""

    strides: int
    sd_cycle_deg: float              # mean over the cycle of the across-stride SD
    sd_latter_half_deg: float        # its mean over u >= 0.5 (where J of (13) looks)
    sd_start_deg: float              # its mean over u <= 0.10 (after heel strike)
    sd_max_deg: float                # its largest value
    sd_peak_at: float                # where it peaks (fraction of the cycle)
    share_h1: float                  # share of the deviations' mean square in harmonic 1
    share_h5_10: float               # ... in harmonics 5–10
    fundamental_phase_sd_pct: float  # SD of each stride's fundamental phase (percent of the cycle)
    peak_pf_timing_sd_pct: float     # SD of the timing of peak plantarflexion (percent of the cycle)
    stride_time_s: float
    stride_time_cv_pct: float
    fundamental_amplitude_deg: float  # amplitude of harmonic 1 of the mean curve
    rom_deg: float                   # range of motion of the mean curve

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


#: the statistics compared between real and simulated walking (every field but the stride count)
STATISTICS = tuple(f.name for f in fields(GaitStatistics) if f.name != "strides")


def normalise_strides(t: np.ndarray, angle_deg: np.ndarray, heel_strikes: np.ndarray,
                      points: int = POINTS) -> tuple[np.ndarray, np.ndarray]:
    """(strides × points angles, stride durations): each stride between consecutive heel strikes
    inside the record, resampled linearly at ``points`` equally spaced times."""
    t = np.asarray(t, dtype=float)
    angle_deg = np.asarray(angle_deg, dtype=float)
    hs = np.asarray(heel_strikes, dtype=float)
    hs = np.sort(hs[(hs >= t[0]) & (hs <= t[-1])])
    if hs.size < 4:
        raise ValueError(f"stride statistics: {hs.size} heel strikes inside the record; expected >= 4")
    u = np.linspace(0.0, 1.0, points)
    rows = np.asarray([np.interp(a + u * (b - a), t, angle_deg) for a, b in zip(hs[:-1], hs[1:])])
    return rows, np.diff(hs)


def across_stride_sd(rows: np.ndarray) -> np.ndarray:
    """SD across strides at each normalised point (ddof = 1)."""
    return np.std(rows, axis=0, ddof=1)


def _periodic(rows: np.ndarray) -> np.ndarray:
    """The points u < 1 of 101-point rows (u = 1 repeats the next stride's heel strike)."""
    return rows[..., :-1]


def harmonic_shares(rows: np.ndarray) -> np.ndarray:
    """Share of the deviations' mean square in each harmonic h = 0…50 (sums to 1).

    Deviation = stride − mean curve over the 100 periodic points; by Parseval its mean square is
    Σ_h P_h with P_0 = |c_0|², P_h = 2|c_h|² (c_h the DFT coefficients / 100), summed over strides.
    """
    d = _periodic(rows) - _periodic(rows).mean(axis=0)
    c = np.fft.rfft(d, axis=-1) / d.shape[-1]
    p = np.abs(c) ** 2
    p[:, 1:] *= 2.0
    if d.shape[-1] % 2 == 0:
        p[:, -1] /= 2.0  # the Nyquist term appears once
    total = p.sum()
    return p.sum(axis=0) / total if total > 0 else np.zeros(p.shape[1])


def fundamental(curve: np.ndarray) -> tuple[float, float]:
    """(amplitude in degrees, phase in cycles) of harmonic 1 of a 101-point curve:
    curve ≈ c0 + A cos(2π(u − p))."""
    c1 = np.fft.rfft(_periodic(np.asarray(curve, dtype=float)))[1] * 2.0 / (curve.shape[-1] - 1)
    return float(abs(c1)), float(-np.angle(c1) / (2 * math.pi))


def fundamental_phase_sd_pct(rows: np.ndarray) -> float:
    """SD over strides of the phase of each stride's fundamental, percent of the cycle: how far the
    stride-to-stride variation shifts what an oscillator locks onto."""
    c1 = np.fft.rfft(_periodic(rows), axis=-1)[:, 1]
    ref = np.angle(np.mean(c1 / np.maximum(np.abs(c1), 1e-300)))
    d = np.angle(c1 * np.exp(-1j * ref)) / (2 * math.pi)
    return float(100.0 * np.std(d, ddof=1))


def peak_timing_pct(rows: np.ndarray, window: tuple[float, float] = PEAK_WINDOW) -> np.ndarray:
    """Timing of each stride's peak plantarflexion (its minimum inside ``window``), percent of the
    cycle, refined by the vertex of the parabola through the minimum and its two neighbours."""
    n = rows.shape[1]
    u = np.linspace(0.0, 1.0, n)
    inside = (u >= window[0]) & (u <= window[1])
    i = np.argmin(np.where(inside, rows, np.inf), axis=1)
    i = np.clip(i, 1, n - 2)
    r = np.arange(rows.shape[0])
    y0, y1, y2 = rows[r, i - 1], rows[r, i], rows[r, i + 1]
    den = y0 - 2.0 * y1 + y2
    off = np.where(den > 0, 0.5 * (y0 - y2) / np.where(den > 0, den, 1.0), 0.0)
    return 100.0 * (i + np.clip(off, -0.5, 0.5)) / (n - 1)


def gait_statistics(rows: np.ndarray, durations: np.ndarray) -> GaitStatistics:
    """Every statistic of :class:`GaitStatistics` from normalised strides and their durations."""
    rows = np.asarray(rows, dtype=float)
    durations = np.asarray(durations, dtype=float)
    if rows.ndim != 2 or rows.shape[0] < 3 or rows.shape[1] < 21:
        raise ValueError(f"stride statistics: rows of shape {rows.shape}: expected >= 3 strides of >= 21 points")
    u = np.linspace(0.0, 1.0, rows.shape[1])
    sd = across_stride_sd(rows)
    share = harmonic_shares(rows)
    mean = rows.mean(axis=0)
    return GaitStatistics(
        strides=int(rows.shape[0]),
        sd_cycle_deg=float(sd.mean()),
        sd_latter_half_deg=float(sd[u >= 0.5].mean()),
        sd_start_deg=float(sd[u <= 0.10 + 1e-9].mean()),
        sd_max_deg=float(sd.max()),
        sd_peak_at=float(u[np.argmax(sd)]),
        share_h1=float(share[1]),
        share_h5_10=float(share[5:11].sum()),
        fundamental_phase_sd_pct=fundamental_phase_sd_pct(rows),
        peak_pf_timing_sd_pct=float(np.std(peak_timing_pct(rows), ddof=1)),
        stride_time_s=float(durations.mean()),
        stride_time_cv_pct=float(100.0 * np.std(durations, ddof=1) / durations.mean()),
        fundamental_amplitude_deg=fundamental(mean)[0],
        rom_deg=float(mean.max() - mean.min()),
    )


def statistics_of_record(t: np.ndarray, angle_deg: np.ndarray, heel_strikes: np.ndarray) -> GaitStatistics:
    """:func:`gait_statistics` of a recorded angle and its heel strikes."""
    return gait_statistics(*normalise_strides(t, angle_deg, heel_strikes))


def bootstrap_bands(rows: np.ndarray, durations: np.ndarray, resamples: int = 2000, seed: int = 0,
                    level: float = 0.95) -> dict[str, tuple[float, float]]:
    """Percentile bootstrap interval of every statistic, resampling whole strides with replacement
    (a stride keeps its duration): the sampling uncertainty of a short recording."""
    rng = np.random.default_rng(seed)
    n = rows.shape[0]
    draws: dict[str, list[float]] = {k: [] for k in STATISTICS}
    for _ in range(resamples):
        pick = rng.integers(0, n, n)
        if np.unique(pick).size < 3:
            continue
        s = gait_statistics(rows[pick], durations[pick]).as_dict()
        for k in STATISTICS:
            draws[k].append(s[k])
    a = 50.0 * (1.0 - level)
    return {k: (float(np.percentile(v, a)), float(np.percentile(v, 100.0 - a))) for k, v in draws.items()}
