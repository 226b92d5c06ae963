"""PI² when no error is attributable to the exploration: what the landscape does then (docs/study.md).

The learner's own update, (6)-(12) with the configured (7), fed segment errors that have nothing to do
with the exploration noise: each roll-out's errors are drawn at random from the closed loop's own
exploration strides in that mode (``scripts/pi2_anatomy.py record``), so they have the real size and the
real stride-to-stride scatter, but no roll-out's error depends on its ε. Two versions: w clipped to
[0, g_max] after (12) as the learner does (reading note 11), and unclipped. What comes out is what
the cost-weighted averaging alone does to w, to compare with the closed loop:

- ``intervention``: from the flat landscape, as many intervention updates as a T-1 session has (the
  subjects' median); the stiffest landscape reached (largest mean g), per kernel, and for the unclipped
  walk also that of |g|, the stiffness a negative g has under the paper's (1);
- ``compliance``: from each recorded compliance onset's w, as many updates as that compliance period had;
  whether mean g rose over it (as ``scripts/fig6_facts.py`` counts, periods of >= 10 evaluation strides).

    .venv/bin/python scripts/pi2_null_walk.py /tmp/anatomy_seed1.npz --reps 200
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from pi2_anatomy import STANCE, SWING, _g, load  # noqa: E402

from insilico_study.closed_loop import load_closed_loop_config  # noqa: E402
from insilico_study.study import ROOT_CONFIG  # noqa: E402
from pi2aan_controller.learner import EXPLORATION, PI2AANLearner  # noqa: E402
from pi2aan_controller.pi2 import pi2_update  # noqa: E402


def null_walk(learner: PI2AANLearner, w0: np.ndarray, e_pool: np.ndarray, updates: int,
              rng: np.random.Generator, clip: bool = True) -> np.ndarray:
    """w after each of ``updates`` PI² updates in ``learner.mode`` whose K roll-outs' segment errors are
    rows of ``e_pool`` drawn at random (independent of ε); σ restarts at the first and decays per update
    as the learner's ``sigma_decay`` says. Returns (updates + 1, P), w0 first."""
    c = learner.cfg
    w = np.asarray(w0, dtype=float).copy()
    out = [w.copy()]
    for u in range(updates):
        learner.updates_since_mode = learner.strides_since_mode = u
        eps = rng.standard_normal((learner.K, learner.N, learner.P)) * learner.sigma_now
        e = e_pool[rng.integers(e_pool.shape[0], size=learner.K)]
        r = np.array([learner.immediate_cost(e[k], w + eps[k]) for k in range(learner.K)])
        w = w + pi2_update(w, eps, r, learner.psi, learner.R, c.h, c.weighting)
        if clip:
            w = np.clip(w, 0.0, c.g_max)
        out.append(w.copy())
    return np.asarray(out)


def _pool(subjects: list[dict[str, np.ndarray]], mode: str) -> np.ndarray:
    return np.concatenate([s["s_e"][(s["s_kind"] == EXPLORATION) & (s["s_mode"] == mode)] for s in subjects])


def _learner(mode: str) -> PI2AANLearner:
    L = PI2AANLearner(load_closed_loop_config(ROOT_CONFIG, "paper").learner, seed=0)
    L.mode = mode
    return L


def intervention_null(subjects, reps: int, rng) -> dict[str, np.ndarray]:
    """The stiffest landscape of a T-1's worth of intervention updates from flat, clipped and not."""
    n = int(np.median([np.sum((s["u_bout"] == "T-1") & (s["u_mode"] == "intervention")) for s in subjects]))
    L, pool = _learner("intervention"), _pool(subjects, "intervention")
    out = {"updates": np.asarray(n)}
    for clip in (True, False):
        peaks, mags = [], []
        for _ in range(reps):
            g = _g(null_walk(L, np.zeros(L.P), pool, n, rng, clip))
            peaks.append(g[int(np.argmax(g.sum(axis=1)))])
            mags.append(np.abs(g[int(np.argmax(np.abs(g).sum(axis=1)))]))
        out["clipped" if clip else "unclipped"] = np.mean(peaks, axis=0)
        if not clip:  # under the paper's (1) a negative g pulls as a positive one: |g| is the stiffness
            out["unclipped_abs"] = np.mean(mags, axis=0)
    return out


def compliance_periods(s: dict[str, np.ndarray], min_evals: int = 10) -> list[tuple[np.ndarray, int, float]]:
    """(w at onset, updates in the period, mean-g change as fig6_facts counts it) per compliance period."""
    out = []
    ev = np.flatnonzero(~np.isnan(s["s_J"]))
    runs: list[list[int]] = []
    for i in ev:
        key = (s["s_mode"][i], s["s_bout"][i])
        if not runs or key != runs[-1][0]:
            runs.append([key])
        runs[-1].append(int(i))
    for run in runs:
        (mode, bout), idx = run[0], run[1:]
        if mode != "compliance" or len(idx) < min_evals:
            continue
        t0, t1 = s["s_t"][idx[0]], s["s_t"][idx[-1]]
        u = np.flatnonzero((s["u_bout"] == bout) & (s["u_t"] >= t0) & (s["u_t"] <= t1))
        if u.size:
            change = float(_g(s["u_w"][u[-1]])[0].mean() - _g(s["u_w0"][u[0]])[0].mean())
            out.append((s["u_w0"][u[0]], int(u.size), change))
    return out


def compliance_null(subjects, reps: int, rng) -> dict[str, float]:
    """Over the recorded compliance periods: the share where mean g rose, recorded and in the null."""
    L, pool = _learner("compliance"), _pool(subjects, "compliance")
    periods = [p for s in subjects for p in compliance_periods(s)]
    out = {"periods": float(len(periods)), "recorded_rose": float(np.mean([c > 0 for _, _, c in periods])),
           "recorded_median": float(np.median([c for _, _, c in periods]))}
    for clip in (True, False):
        ch = [float(_g(null_walk(L, w0, pool, n, rng, clip)[-1])[0].mean() - _g(w0)[0].mean())
              for w0, n, _ in periods for _ in range(max(1, reps // len(periods)))]
        key = "clipped" if clip else "unclipped"
        out[f"{key}_rose"], out[f"{key}_median"] = float(np.mean(np.asarray(ch) > 0)), float(np.median(ch))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="pi2_null_walk.py", description=__doc__.split("\n")[0])
    ap.add_argument("recording", help="scripts/pi2_anatomy.py record's .npz")
    ap.add_argument("--reps", type=int, default=200, help="replicate walks (default: 200)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the walks (default: 0)")
    a = ap.parse_args(argv)
    if not Path(a.recording).is_file():
        print(f"pi2_null_walk: {a.recording}: no such file", file=sys.stderr)
        return 2
    subjects, rng = load(a.recording), np.random.default_rng(a.seed)
    iv = intervention_null(subjects, a.reps, rng)
    from pi2_anatomy import stiffest_budget
    rec = stiffest_budget(subjects)["g"]
    print(f"Stiffest landscape of {int(iv['updates'])} intervention updates from flat, g(φ_i) [1/deg], "
          f"mean of {a.reps} walks:\n")
    print("| | " + " | ".join(f"φ_{i + 1}" for i in range(10)) + " | stance mean | swing mean |\n|---|" + "---|" * 12)
    for name, v in (("closed loop, T-1 (group mean)", rec), ("null, clipped at 0", iv["clipped"]),
                    ("null, unclipped", iv["unclipped"]), ("null, unclipped, magnitude of g", iv["unclipped_abs"])):
        cells = " | ".join(f"{x:.3f}" for x in v)
        print(f"| {name} | {cells} | {v[STANCE].mean():.3f} | {v[SWING].mean():.3f} |")
    c = compliance_null(subjects, a.reps, rng)
    print(f"\nCompliance periods of >= 10 evaluation strides: {int(c['periods'])}; mean g rose in "
          f"{100 * c['recorded_rose']:.0f} % (median {c['recorded_median']:+.3f} /deg) in the closed loop, "
          f"{100 * c['clipped_rose']:.0f} % (median {c['clipped_median']:+.3f}) in the null clipped at 0, "
          f"{100 * c['unclipped_rose']:.0f} % (median {c['unclipped_median']:+.3f}) unclipped.")
    return 0 if all(math.isfinite(x) for x in c.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
