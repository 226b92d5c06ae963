"""What each panel of the live view plots, from plain values (no rclpy, no Bokeh).

Each function turns what the view has kept (:mod:`session_view.state`) into the columns of one
plot: plain lists that the page's data sources take as they are. The science is not redone
here: g(φ) is (4) of :func:`pi2aan_controller.impedance.landscape`, θ_d(φ̂) the target's own
interpolation (:meth:`pi2aan_controller.target.Target.sample`), the on-time the analysis's
:func:`session_analysis.strides.on_time_fraction`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gait_common.plan import Bout, Plan
from pi2aan_controller.impedance import kernel_centers, landscape
from pi2aan_controller.target import Target
from session_analysis.strides import mode_at, on_time_fraction

__all__ = ["PHASE_GRID", "ankle_columns", "cost_columns", "kernel_columns", "landscape_columns", "session_text",
           "torque_columns"]

#: phases g(φ) is drawn at (rad): 200 points over the cycle
PHASE_GRID = np.linspace(0.0, 2.0 * math.pi, 201)


def _pct(phi: np.ndarray | float) -> np.ndarray:
    """Phase in % of the gait cycle (the axis the paper's Fig. 6a uses)."""
    return np.asarray(phi, dtype=float) * (100.0 / (2.0 * math.pi))


def session_text(plan: Plan | None, state: str, now_s: float | None, modes: Sequence[tuple[float, str]],
                 mode: str) -> dict[str, object]:
    """The session panel: bout, time left, mode and its on-time so far in this bout, the plan.

    ``now_s`` is the stamp of the newest sample (the session clock: sim time in lock-step, wall
    time in real time); times are shown from the plan's start. The on-time is the analysis's share
    of the bout's [start, now) in intervention, on the same mode timeline (a mode stamped with the
    newest sample when it arrived)."""
    out: dict[str, object] = {"state": state or "waiting for /session/state", "bout": "—", "time_left_s": math.nan,
                              "mode": mode or "—", "on_time_pct": math.nan, "plan": [], "profile": "",
                              "now_s": math.nan if now_s is None else now_s}
    if plan is None:
        return out
    bout = plan.bout_at(now_s) if now_s is not None else None
    out["profile"] = plan.profile
    t0 = plan.start
    out["plan"] = [(b.label, b.start - t0, b.end - t0, b.assist, b is bout) for b in plan.bouts]
    if now_s is not None:
        out["now_s"] = now_s - t0
    if bout is not None and now_s is not None:
        out["bout"] = bout.label
        out["time_left_s"] = bout.end - now_s
        if bout.assist:
            out["on_time_pct"] = 100.0 * on_time_fraction(modes, bout.start, now_s)
            out["mode"] = mode_at(modes, now_s, mode or "intervention")
    elif now_s is not None and now_s >= plan.end:
        out["bout"] = "ended"
        out["time_left_s"] = 0.0
    return out


def cost_columns(strides: Sequence[int], J: Sequence[float], bouts: Sequence[str], M: int,
                 J_init: float) -> dict[str, list]:
    """J per evaluation stride and J̄, the mean of the last M values of J that (14) compares
    with β_l and β_u. As the learner does at its reset, each bout's history starts as M values
    of J_init (PI2AANLearner._reset_state), so J̄ of a bout's first evaluations leans on J_init."""
    mean: list[float] = []
    hist: list[float] = []
    last_bout = None
    for j, b in zip(J, bouts):
        if b != last_bout:
            hist, last_bout = [float(J_init)] * M, b
        hist = (hist + [float(j)])[-M:]
        mean.append(float(np.mean(hist)))
    return {"stride": [int(s) for s in strides], "J": [float(j) for j in J], "Jbar": mean, "bout": list(bouts)}


def landscape_columns(w: np.ndarray | None, g_centers: np.ndarray | None, mu: float,
                      distance: str) -> tuple[dict[str, list], dict[str, list]]:
    """g(φ) now, eq. (4) from the weights over the cycle, and its P values at the kernel centres
    as the learner published them (the curve through the markers: the same landscape)."""
    if w is None or g_centers is None:
        return {"phase_pct": [], "g": []}, {"phase_pct": [], "g": [], "kernel": []}
    P = w.size
    centers = kernel_centers(P)
    g = landscape(PHASE_GRID, w, centers, mu, distance=distance)
    curve = {"phase_pct": _pct(PHASE_GRID).tolist(), "g": np.asarray(g, dtype=float).tolist()}
    marks = {"phase_pct": _pct(centers).tolist(), "g": [float(x) for x in g_centers], "kernel": list(range(1, P + 1))}
    return curve, marks


def kernel_columns(strides: Sequence[int], g_rows: Sequence[np.ndarray]) -> dict[str, list]:
    """g(φ_i) of every published landscape over the strides, one line per kernel i (Fig. 6a)."""
    if not g_rows:
        return {"xs": [], "ys": [], "kernel": []}
    G = np.vstack([np.asarray(r, dtype=float) for r in g_rows if np.size(r) == np.size(g_rows[-1])])
    x = [int(s) for s, r in zip(strides, g_rows) if np.size(r) == np.size(g_rows[-1])]
    return {"xs": [x] * G.shape[1], "ys": [G[:, i].tolist() for i in range(G.shape[1])],
            "kernel": [f"g(φ_{i + 1})" for i in range(G.shape[1])]}


Series = tuple[np.ndarray, np.ndarray]  # (stamps ns as int64, values)


def _last(series: Series, now_ns: int, window_s: float) -> Series:
    t, v = series
    keep = t >= now_ns - int(window_s * 1e9)
    return t[keep], v[keep]


def ankle_columns(samples: Series, phases: Series, heel_strikes: np.ndarray, target: Target | None,
                  now_ns: int, window_s: float) -> tuple[dict[str, list], dict[str, list]]:
    """θ_m against θ_d(φ̂) (deg) and φ̂ over the last ``window_s`` before the newest sample, by time
    relative to it (s); and the heel strikes (stamps ns) in that window.

    ``samples`` are (stamps, θ_m rad), ``phases`` (stamps, φ̂ rad); θ_d is drawn at the samples
    whose φ̂ has come (the two are paired by stamp), NaN (a gap) at the others."""
    ts, theta = _last(samples, now_ns, window_s)
    tp, phi_p = _last(phases, now_ns, window_s)
    _, i_s, i_p = np.intersect1d(ts, tp, return_indices=True)
    theta_d = np.full(ts.size, math.nan)
    phi = np.full(ts.size, math.nan)
    phi[i_s] = phi_p[i_p]
    if target is not None and i_s.size:
        theta_d[i_s] = target.sample(phi_p[i_p])
    ankle = {"t": ((ts - now_ns) * 1e-9).tolist(), "theta_m": np.degrees(theta).tolist(),
             "theta_d": theta_d.tolist(), "phi": phi.tolist()}
    hs = heel_strikes[heel_strikes >= now_ns - int(window_s * 1e9)]
    return ankle, {"t": ((hs - now_ns) * 1e-9).tolist()}


def torque_columns(commands: Series, now_ns: int, window_s: float) -> dict[str, list]:
    """τ of the torque commands (N·m) over the last ``window_s`` before the newest sample."""
    t, tau = _last(commands, now_ns, window_s)
    return {"t": ((t - now_ns) * 1e-9).tolist(), "tau": tau.tolist()}


def bout_of(plan: Plan | None, t: float | None) -> Bout | None:
    """The plan's bout at t (None before the plan or the first sample)."""
    if plan is None or t is None:
        return None
    return plan.bout_at(t)
