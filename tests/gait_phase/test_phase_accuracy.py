"""Accuracy of the phase estimator against the true phase of a synthetic walker.

Bounds: converged within 10 strides of a cold start; after convergence RMS phase error
<= 2 % and maximum <= 5 % of the gait cycle; a +-15 % cadence step re-converges within
5 strides; 0.5 deg sensor noise and 5 % missed heel strikes (both in every walk here)
keep those bounds. The simple alternative (time since the last heel strike / running
mean stride time) is measured on the same walks and reported next to it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from gait_phase_synth import phase_error, run_estimator, time_based_phase, walk

from gait_phase import PhaseEstimator, PhaseEstimatorConfig

RMS_LIMIT = 0.02
MAX_LIMIT = 0.05
TWO_PI = 2.0 * math.pi
GAIT = dict(noise_deg=0.5, cv=0.02, jitter_s=0.005, miss_rate=0.05)


def _measure(w, cfg=None, exclude=None):
    """Run the estimator on walk w; errors as fractions of the cycle, from the first converged sample on."""
    est = PhaseEstimator(cfg or PhaseEstimatorConfig(phase_source="oscillator"))  # the paper's estimator
    out = run_estimator(est, w)
    phi = np.array([s.phi for s in out])
    conv = np.array([s.converged for s in out])
    assert conv.any(), "never converged"
    first = int(np.argmax(conv))
    e = np.abs(phase_error(phi, w.true_phi)) / TWO_PI
    mask = np.arange(len(e)) >= first
    if exclude is not None:
        mask &= ~exclude
    base = np.abs(phase_error(time_based_phase(w), w.true_phi)) / TWO_PI
    bmask = mask & ~np.isnan(base)
    return dict(
        est=est, out=out, conv=conv, mask=mask,
        converged_stride=int(w.true_stride[first]),
        rms=float(np.sqrt(np.mean(e[mask] ** 2))), max=float(e[mask].max()),
        base_rms=float(np.sqrt(np.mean(base[bmask] ** 2))), base_max=float(base[bmask].max()),
    )


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_cold_start_converges_within_10_strides_then_meets_the_bounds(seed, record_property):
    w = walk(seed=seed, n_strides=60, **GAIT)
    r = _measure(w)
    record_property("oscillator_rms_max", (r["rms"], r["max"]))
    assert r["converged_stride"] <= 10
    assert r["rms"] <= RMS_LIMIT, r["rms"]
    assert r["max"] <= MAX_LIMIT, r["max"]
    assert r["conv"][r["mask"]].mean() >= 0.98  # stays converged


@pytest.mark.parametrize("factor", [1.15, 1.0 / 1.15, 0.85])
@pytest.mark.parametrize("seed", [0, 1])
def test_cadence_step_reconverges_within_5_strides(seed, factor):
    step = 30
    w = walk(seed=seed, n_strides=55, cadence_step_stride=step, cadence_factor=factor, **GAIT)
    transient = (w.true_stride >= step) & (w.true_stride < step + 5)
    r = _measure(w, exclude=transient)
    assert r["rms"] <= RMS_LIMIT, r["rms"]
    assert r["max"] <= MAX_LIMIT, r["max"]
    assert r["conv"][w.true_stride >= step + 5].all()
    # the frequency followed the new cadence
    new_omega = TWO_PI * factor / 1.1
    assert r["out"][-1].omega == pytest.approx(new_omega, rel=0.05)


@pytest.mark.parametrize("seed", [0, 1])
def test_spurious_heel_strikes_0p2_s_after_the_real_ones_are_ignored(seed):
    w = walk(seed=seed, n_strides=50, spurious_after_s=0.2, spurious_every=3, **GAIT)
    r = _measure(w)
    assert r["rms"] <= RMS_LIMIT and r["max"] <= MAX_LIMIT, (r["rms"], r["max"])
    assert r["est"].counters.refractory >= 10


def test_missed_heel_strikes_hold_the_bounds_where_the_time_based_phase_fails(record_property, capsys):
    """Oscillator vs the simple alternative (time since heel strike / mean stride), on the same walks."""
    rows = []
    for miss in (0.0, 0.05, 0.10):
        for seed in (0, 1, 2):
            w = walk(seed=seed, n_strides=60, **dict(GAIT, miss_rate=miss))
            r = _measure(w)
            rows.append((miss, seed, r["rms"], r["max"], r["base_rms"], r["base_max"]))
            assert r["rms"] <= RMS_LIMIT and r["max"] <= MAX_LIMIT, (miss, seed, r["rms"], r["max"])
    arr = np.array(rows)
    with capsys.disabled():
        print("\nmissed HS | seed | oscillator RMS | oscillator max | time-based RMS | "
              "time-based max (fraction of cycle)")
        for miss, seed, a, b, c, d in rows:
            print(f"{miss:9.2f} | {int(seed):4d} | {a:14.4f} | {b:14.4f} | {c:14.4f} | {d:14.4f}")
    record_property("comparison", rows)
    # With every heel strike seen the two are close; with 5 % missed the time-based phase
    # saturates for a whole stride (error up to 50 %) while the oscillator holds its bounds.
    missed = arr[arr[:, 0] > 0]
    assert (missed[:, 5] > 0.3).all()
    assert (missed[:, 3] < missed[:, 5]).all()


def test_accuracy_holds_at_400_hz():
    cfg = PhaseEstimatorConfig(sample_rate_hz=400.0, phase_source="oscillator")
    w = walk(seed=4, n_strides=40, fs=400.0, **GAIT)
    r = _measure(w, cfg)
    assert r["converged_stride"] <= 10
    assert r["rms"] <= RMS_LIMIT and r["max"] <= MAX_LIMIT, (r["rms"], r["max"])


def test_strides_follow_the_true_heel_strikes_and_are_valid_after_convergence():
    w = walk(seed=5, n_strides=60, **GAIT)
    r = _measure(w)
    out = r["out"]
    first = int(np.argmax(r["conv"]))
    starts = [i for i, s in enumerate(out) if s.new_stride and i > first]
    # one estimated stride start per true stride start, within 5 % of a cycle of it
    true_starts = [int(np.searchsorted(w.t, s)) for s in w.stride_starts if s > w.t[first]]
    assert abs(len(starts) - len(true_starts)) <= 1
    for i in starts[1:-1]:
        d = np.min(np.abs(w.t[i] - w.stride_starts)) / 1.1
        assert d <= 0.05
    valid = [out[i].last_stride_valid for i in starts[1:]]
    assert np.mean(valid) >= 0.9
    # strides that started before convergence are never valid
    early = [s.last_stride_valid for s in out[: first + 1] if s.new_stride]
    assert not any(early)
    ks = np.array([s.stride_index for s in out])
    assert set(np.diff(ks)) <= {0, 1}
    assert all((np.diff(ks) == 1) == np.array([s.new_stride for s in out[1:]]))
