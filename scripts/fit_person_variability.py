"""Fit the simulated person's mean ankle curve and stride-to-stride variability to the real recording.

Why: issue 26 — the person's variability must have the real structure (docs/person_model.md,
"Variability"). The fit is low-dimensional and its output goes into the Config (the angles of
``rom_scale`` and the variability fields of orthosis_sim.subject.Subject), never
the data curve itself:

1. the mean curve (``rom_scale``): the authored landmark curve scaled about its mean so that its
   fundamental amplitude and range of motion come closest to the real ones (weighted by the bands).
   A landmark-by-landmark fit moves the swing dorsiflexion peak, on which the paper's target is
   centred (reading note 15), to the end of the cycle, as this subject's Plug-in-Gait curve rises
   through terminal swing; the scale keeps the authored shape;
2. push-off timing vs stride time (``toe_off_stride_coupling``): the regression slope of the stride's
   peak-plantarflexion timing on its relative stride-time deviation, both sides pooled;
3. the rest (``shape_sd_deg``, ``shape_envelope``, ``shape_corner_harmonic``, ``toe_off_sd``,
   ``stride_time_cv``): Nelder–Mead on the squared distance, in units of each band's half-width, of the
   variability statistics of 400 generated strides (the Simulation's own stride generator at 100 Hz
   with the foot switches' timing, no plant) from the two sides' mean. The plant's motor noise is
   left out here; ``--report`` measures the full simulation.

    .venv/bin/python scripts/fit_person_variability.py            # fit, print the values for the Config
    .venv/bin/python scripts/fit_person_variability.py --report   # real vs simulated, the docs' table
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from person_fidelity import (  # noqa: E402
    SIDES,
    acceptance_bands,
    phase_rms_real,
    phase_rms_simulated,
    real_rows,
    real_statistics,
)

from orthosis_sim.calibration import measure_variability  # noqa: E402
from orthosis_sim.gait_statistics import STATISTICS, fundamental, peak_timing_pct, statistics_of_record  # noqa: E402
from orthosis_sim.gait_variability import (  # noqa: E402
    DRAWS_PER_STRIDE,
    ShapeProcess,
    envelope,
    push_off_bump,
    stride_angles,
)
from orthosis_sim.human import Subject  # noqa: E402
from orthosis_sim.normative_gait import BaselineShape  # noqa: E402
from orthosis_sim.population import Population  # noqa: E402

#: the statistics the variability is fitted to (the mean-gait ones are fitted in step 1)
FITTED = ("sd_cycle_deg", "sd_latter_half_deg", "sd_start_deg", "sd_max_deg", "sd_peak_at", "share_h1",
          "share_h5_10", "fundamental_phase_sd_pct", "peak_pf_timing_sd_pct", "stride_time_cv_pct")
U = np.linspace(0.0, 1.0, 101)


def real_mean_curve() -> np.ndarray:
    return np.mean([real_rows(side)[0].mean(axis=0) for side in SIDES], axis=0)


def fit_rom_scale() -> float:
    """rom_scale minimising the distance, in band half-widths, of the curve's fundamental amplitude and
    range of motion from the two sides' mean (both scale linearly with rom_scale)."""
    bands = acceptance_bands()
    base = BaselineShape().angle_deg(U)
    unit = {"fundamental_amplitude_deg": fundamental(base)[0], "rom_deg": float(np.ptp(base))}
    num = den = 0.0
    for k, a in unit.items():
        target = np.mean([real_statistics(s).as_dict()[k] for s in SIDES])
        w = 1.0 / (0.5 * (bands[k][1] - bands[k][0])) ** 2
        num += w * a * target
        den += w * a * a
    return num / den


def fit_coupling() -> float:
    """Slope of peak-PF timing (fraction) on the relative stride-time deviation, sides pooled."""
    xs, ys = [], []
    for side in SIDES:
        rows, dur = real_rows(side)
        xs.append(dur / dur.mean() - 1.0)
        tp = peak_timing_pct(rows) / 100.0
        ys.append(tp - tp.mean())
    x, y = np.concatenate(xs), np.concatenate(ys)
    return float(np.sum(x * y) / np.sum(x * x))


def generate(subject: Subject, strides: int, seed: int, rate: float = 100.0,
             latency: float = 0.010, jitter: float = 0.005):
    """Strides as the Simulation generates them (no plant): (t, angle [deg], detected heel strikes)."""
    rng = np.random.default_rng(seed)
    shape = BaselineShape(subject.toe_off_frac, subject.rom_scale, subject.offset_deg)
    grid = np.arange(shape.grid) / shape.grid
    env = envelope(grid, subject.shape_sd_deg, subject.shape_envelope)
    bump = push_off_bump(grid, subject.toe_off_frac)
    proc = ShapeProcess(subject.shape_corner_harmonic)
    t0, dev_prev = 0.0, 0.0
    ts, th, hs = [], [], []
    rho = subject.stride_time_ar
    for _ in range(strides):
        z = rng.standard_normal(DRAWS_PER_STRIDE)
        dev = rho * dev_prev + math.sqrt(1 - rho**2) * subject.stride_time_cv * z[0]
        dev_prev = dev
        dur = subject.stride_time_s * (1.0 + dev)
        shift = subject.toe_off_sd * z[1] + subject.toe_off_stride_coupling * dev
        k = np.arange(math.ceil(t0 * rate - 1e-9), math.ceil((t0 + dur) * rate - 1e-9))
        u = np.clip((k / rate - t0) / dur, 0.0, np.nextafter(1.0, 0.0))
        ts.append(k / rate)
        th.append(stride_angles(u, shape.angle_grid, env, bump, shift, proc.next_stride(z[2:])))
        hs.append(t0 + latency + jitter * rng.standard_normal())
        t0 += dur
    return np.concatenate(ts), np.concatenate(th), np.asarray(hs)


def _subject(p: np.ndarray, base: Subject) -> Subject:
    return base.with_(shape_sd_deg=float(abs(p[0])), shape_envelope=tuple(float(v) for v in p[1:5]),
                      shape_corner_harmonic=float(min(20.0, max(0.3, abs(p[5])))), toe_off_sd=float(abs(p[6])),
                      stride_time_cv=float(abs(p[7])))


def fit_variability(base: Subject, strides: int = 400, seed: int = 7) -> Subject:
    bands = acceptance_bands()
    target = {k: np.mean([real_statistics(s).as_dict()[k] for s in SIDES]) for k in FITTED}
    scale = {k: 0.5 * (bands[k][1] - bands[k][0]) for k in FITTED}

    def cost(p):
        s = statistics_of_record(*generate(_subject(p, base), strides, seed)).as_dict()
        return sum(((s[k] - target[k]) / scale[k]) ** 2 for k in FITTED)

    p0 = np.array([base.shape_sd_deg, *base.shape_envelope, base.shape_corner_harmonic, base.toe_off_sd,
                   base.stride_time_cv])
    steps = np.array([0.2, 0.3, 0.3, 0.3, 0.3, 1.0, 0.002, 0.002])  # a simplex that moves every parameter
    simplex = np.vstack([p0, p0 + np.diag(steps)])
    sol = minimize(cost, p0, method="Nelder-Mead",
                   options={"maxfev": 800, "xatol": 1e-3, "fatol": 1e-3, "initial_simplex": simplex})
    print(f"fit cost {sol.fun:.3f} after {sol.nfev} evaluations", file=sys.stderr)
    return _subject(sol.x, base)


def report(seconds: float = 120.0, seed: int = 1) -> None:
    bands = acceptance_bands()
    sims = [("default", Subject.default())] + [(f"S{i:02d}", Population(3, seed=1)[i]) for i in range(3)]
    measured = {n: measure_variability(s, seconds=seconds, seed=seed).as_dict() for n, s in sims}
    head = "| statistic | real left | real right | band | " + " | ".join(n for n, _ in sims) + " |"
    print(head)
    print("|" + "---|" * (4 + len(sims)))
    left, right = real_statistics("left").as_dict(), real_statistics("right").as_dict()
    for k in STATISTICS:
        lo, hi = bands[k]
        print(f"| {k} | {left[k]:.3f} | {right[k]:.3f} | {lo:.3f}–{hi:.3f} | "
              + " | ".join(f"{measured[n][k]:.3f}" for n, _ in sims) + " |")
    for src in ("oscillator", "heel_strike"):
        real = [phase_rms_real(side, src) for side in SIDES]
        sim = [phase_rms_simulated(Subject.default(), src, seed=s) for s in (1, 2)]
        print(f"| phase RMS, {src} [%] | {real[0]:.2f} | {real[1]:.2f} | {0.75 * np.mean(real):.2f}–"
              f"{1.25 * np.mean(real):.2f} | {sim[0]:.2f} (seed 1), {sim[1]:.2f} (seed 2) |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--report", action="store_true", help="measure real and simulated walking side by side")
    ap.add_argument("--mean-only", action="store_true", help="fit the mean curve only (step 1)")
    args = ap.parse_args()
    if args.report:
        report()
        return
    rom = fit_rom_scale()
    curve = BaselineShape(rom_scale=rom).angle_deg(U)
    print(f"rom_scale = {rom:.3f} (fundamental {fundamental(curve)[0]:.2f} deg, ROM {np.ptp(curve):.2f} deg)")
    if args.mean_only:
        return
    coupling = fit_coupling()
    print(f"toe_off_stride_coupling = {coupling:.3f}")
    s = fit_variability(Subject.default().with_(rom_scale=round(rom, 2), toe_off_stride_coupling=round(coupling, 2)))
    for k in ("shape_sd_deg", "shape_envelope", "shape_corner_harmonic", "toe_off_sd", "stride_time_cv"):
        v = getattr(s, k)
        print(f"{k} = {tuple(round(x, 3) for x in v) if isinstance(v, tuple) else round(v, 4)}")


if __name__ == "__main__":
    main()
