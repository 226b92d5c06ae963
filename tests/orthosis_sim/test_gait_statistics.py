"""The gait-lab statistics (orthosis_sim.gait_statistics) on synthetic strides with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orthosis_sim.gait_statistics import (
    across_stride_sd,
    bootstrap_bands,
    fundamental,
    fundamental_phase_sd_pct,
    gait_statistics,
    harmonic_shares,
    normalise_strides,
    peak_timing_pct,
    statistics_of_record,
)

U = np.linspace(0.0, 1.0, 101)


def test_normalise_strides_worked_value():
    """Strides of sin(2πu) plus a per-stride offset c_k: the SD at every point is SD(c_k) = 1.5811."""
    offsets = np.array([0.0, 1.0, -1.0, 2.0, -2.0])
    hs = np.arange(6) * 1.0
    t = np.linspace(0.0, 5.0, 50_001)
    k = np.minimum(t.astype(int), 4)
    angle = np.sin(2 * np.pi * (t - k)) + offsets[k]
    rows, dur = normalise_strides(t, angle, hs)
    assert rows.shape == (5, 101) and np.allclose(dur, 1.0)
    assert across_stride_sd(rows)[1:-1] == pytest.approx(np.full(99, np.std(offsets, ddof=1)), rel=2e-3)
    s = statistics_of_record(t, angle, hs)
    assert s.strides == 5 and s.stride_time_cv_pct == pytest.approx(0.0, abs=1e-9)
    assert s.fundamental_amplitude_deg == pytest.approx(1.0, rel=1e-3)
    assert s.rom_deg == pytest.approx(2.0, rel=1e-3)
    # the deviations are constants: all of their mean square is in harmonic 0
    assert s.share_h1 == pytest.approx(0.0, abs=1e-6) and s.share_h5_10 == pytest.approx(0.0, abs=1e-6)


def test_too_few_heel_strikes_are_refused():
    with pytest.raises(ValueError, match="heel strikes"):
        normalise_strides(np.arange(10.0), np.zeros(10), np.array([1.0, 2.0]))
    with pytest.raises(ValueError, match="expected >= 3 strides"):
        gait_statistics(np.zeros((2, 101)), np.ones(2))


@settings(max_examples=40, deadline=None)
@given(h=st.integers(1, 12), amp=st.floats(0.1, 5.0), seed=st.integers(0, 1000))
def test_a_deviation_of_one_harmonic_puts_all_its_share_there(h, amp, seed):
    """Each stride = mean + a_k cos(2πhu) + b_k sin(2πhu): the shares are 1 at h and 0 elsewhere."""
    rng = np.random.default_rng(seed)
    a, b = amp * rng.standard_normal((2, 8, 1))
    rows = 10 * np.sin(2 * np.pi * U) + a * np.cos(2 * np.pi * h * U) + b * np.sin(2 * np.pi * h * U)
    share = harmonic_shares(rows)
    assert share.sum() == pytest.approx(1.0)
    assert share[h] == pytest.approx(1.0, abs=1e-9)


def test_shares_split_by_mean_square():
    """Deviation 2 cos(2πu) + 1 cos(2π·7u) on alternate strides: mean squares 2 and 0.5 → 0.8 / 0.2."""
    sign = np.array([1.0, -1.0, 1.0, -1.0])[:, None]
    rows = sign * (2 * np.cos(2 * np.pi * U) + np.cos(2 * np.pi * 7 * U))
    share = harmonic_shares(rows)
    assert share[1] == pytest.approx(0.8) and share[7] == pytest.approx(0.2)
    s = gait_statistics(rows, np.ones(4))
    assert s.share_h1 == pytest.approx(0.8) and s.share_h5_10 == pytest.approx(0.2)


@settings(max_examples=40, deadline=None)
@given(amp=st.floats(1.0, 20.0), p=st.floats(0.0, 1.0))
def test_fundamental_of_a_shifted_cosine(amp, p):
    a, q = fundamental(3.0 + amp * np.cos(2 * np.pi * (U - p)))
    assert a == pytest.approx(amp, rel=1e-9)
    assert math.cos(2 * np.pi * (q - p)) == pytest.approx(1.0, abs=1e-9)


def test_fundamental_phase_sd_of_shifted_strides():
    """Strides cos(2π(u − d_k)) with d_k = ±1 %, 0: the phase SD is SD(d_k) in percent."""
    d = np.array([0.01, -0.01, 0.0, 0.01, -0.01])
    rows = 8.0 * np.cos(2 * np.pi * (U[None, :] - d[:, None]))
    assert fundamental_phase_sd_pct(rows) == pytest.approx(100 * np.std(d, ddof=1), rel=1e-9)


@settings(max_examples=30, deadline=None)
@given(centre=st.floats(0.55, 0.75), seed=st.integers(0, 1000))
def test_peak_timing_of_parabolic_minima(centre, seed):
    """A parabola's vertex is found exactly between the grid points."""
    rng = np.random.default_rng(seed)
    c = centre + 0.01 * rng.standard_normal(6)
    rows = 50.0 * (U[None, :] - c[:, None]) ** 2 - 12.0
    assert peak_timing_pct(rows) == pytest.approx(100 * c, abs=1e-6)
    assert gait_statistics(rows, np.ones(6)).peak_pf_timing_sd_pct == pytest.approx(100 * np.std(c, ddof=1), abs=1e-6)


def test_where_the_sd_peaks_and_its_window_means():
    """Deviation c_k · bump(u) with the bump peaking at 0.6: SD peaks there; at 0–10 % it is the floor."""
    c = np.array([1.0, -1.0, 0.5, -0.5, 0.0])[:, None]
    bump = 0.2 + np.exp(-(((U - 0.6) / 0.05) ** 2))
    rows = c * bump
    sd_c = np.std(c, ddof=1)
    s = gait_statistics(rows, np.array([1.0, 1.02, 0.98, 1.0, 1.0]))
    assert s.sd_peak_at == pytest.approx(0.60)
    assert s.sd_max_deg == pytest.approx(1.2 * sd_c, rel=1e-9)
    assert s.sd_start_deg == pytest.approx(sd_c * np.mean(bump[:11]), rel=1e-9)
    assert s.stride_time_cv_pct == pytest.approx(100 * np.std([1.0, 1.02, 0.98, 1.0, 1.0], ddof=1), rel=1e-9)


def test_bootstrap_bands_cover_the_true_value_and_shrink_with_more_strides():
    """Deviations c_k cos(2πu), c_k ~ N(0, 1): the SD at u is |cos 2πu|, its cycle mean 2/π."""
    rng = np.random.default_rng(3)

    def strides(n):
        return 10 * np.sin(2 * np.pi * U) + rng.standard_normal((n, 1)) * np.cos(2 * np.pi * U), np.ones(n)

    small = bootstrap_bands(*strides(10), resamples=300)["sd_cycle_deg"]
    large = bootstrap_bands(*strides(400), resamples=300)["sd_cycle_deg"]
    true = float(np.mean(np.abs(np.cos(2 * np.pi * U))))  # 2/π on the grid
    assert large[0] < true < large[1], (large, true)
    assert large[1] - large[0] < 0.5 * (small[1] - small[0])
