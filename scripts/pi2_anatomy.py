"""What moves the landscape and what J is made of, in the closed loop on the defaults (issue 26, docs/study.md).

The study's summary keeps the evaluation strides only. This records, for subjects of a population walking
the paper protocol exactly as ``pi2aan-study`` runs them (the same configuration and seeds; the J of the
evaluation strides are checked against the study's summary.json when one is given), every PI² update and
every stride:

- per update: w before, the step δw of (10)-(11) with the costs (7) as the learner formed them, the same
  step with only the error term λ_θ·Δθ̄² of (7) and with only the gain term λ_g·g² (the K strides ranked
  by one term alone), and what the clip of w to [0, g_max] after (12) added (reading note 11);
- per stride: its kind and mode, the segment errors of (7), J (13), and the signed error target − θ_m of
  the stride time-normalised between its boundaries (the stride frame of reading note 19) on 100 points.

    .venv/bin/python scripts/pi2_anatomy.py record --seed 1 --subjects 10 --out /tmp/anatomy_seed1.npz \
        [--summary results/study/summary.json]
    .venv/bin/python scripts/pi2_anatomy.py report /tmp/anatomy_seed1.npz
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from insilico_study.closed_loop import ClosedLoop
from insilico_study.study import ROOT_CONFIG, SubjectJob, job_config
from pi2aan_controller.impedance import deadband
from pi2aan_controller.learner import EXPLORATION, PI2AANLearner, latter_half
from pi2aan_controller.pi2 import pi2_update

GRID = 100  # points of a time-normalised stride
T_LABELS = ("T-1", "T-2", "T-3", "T-4")
STANCE, SWING = slice(0, 5), slice(5, 10)  # kernels φ_1…φ_5 and φ_6…φ_10 of P = 10


class RecordingLearner:
    """The study's PI²-AAN learner, unchanged, with what each of its steps did written down."""

    def __init__(self, inner: PI2AANLearner, clock: Any) -> None:
        self.inner, self.clock = inner, clock
        self.updates: list[dict[str, Any]] = []
        self.strides: list[dict[str, Any]] = []
        self._explored: list[np.ndarray] = []

    def __getattr__(self, name: str) -> Any:  # everything else is the learner's own
        return getattr(self.inner, name)

    def reset(self):
        self._explored = []
        return self.inner.reset()

    def step(self, seg_rms_err_deg, valid, j_err_deg=None):
        L = self.inner
        w0, kind, mode, lam = L.w.copy(), L.kind, L.mode, L.lam
        g_seg = np.maximum(L.segment_gains(L.policy_internal), 0.0)
        out = L.step(seg_rms_err_deg, valid, j_err_deg)
        if out.skipped:
            return out
        t, bout = self.clock()
        e = np.asarray(seg_rms_err_deg, dtype=float)
        self.strides.append({"t": t, "bout": bout, "kind": kind, "mode": mode, "e": e, "g_seg": g_seg,
                             "J": math.nan if out.J is None else out.J})
        if kind == EXPLORATION:
            self._explored.append(e)
        if out.updated:
            self.updates.append(self._update_record(t, bout, mode, lam, w0))
            self._explored = []
        return out

    def _update_record(self, t: float, bout: str, mode: str, lam: tuple[float, float], w0: np.ndarray) -> dict:
        L, c = self.inner, self.inner.cfg
        eps, r = L.eps_store.copy(), L.r_store.copy()
        r_err = lam[0] * np.asarray(self._explored[-L.K:]) ** 2
        step = {name: pi2_update(w0, eps, rr, L.psi, L.R, c.h, c.weighting)
                for name, rr in (("dw", r), ("dw_err", r_err), ("dw_gain", r - r_err))}
        if not np.array_equal(np.clip(w0 + step["dw"], 0.0, c.g_max), L.w):
            raise AssertionError("the recomputed PI² step does not give the learner's w")
        return {"t": t, "bout": bout, "mode": mode, "w0": w0, "w": L.w.copy(), "clip": L.w - (w0 + step["dw"]),
                "sigma": L.sigma_now, "S_err_sd": _cost_to_go_sd(r_err), "S_gain_sd": _cost_to_go_sd(r - r_err),
                **step}


def _cost_to_go_sd(r: np.ndarray) -> np.ndarray:
    """SD over the K strides of the cost-to-go Σ_{j≥n} r_{j,k} of (6a), per n (the R term is left out)."""
    S = np.flip(np.cumsum(np.flip(r, axis=1), axis=1), axis=1)
    return S.std(axis=0)


def record_subject(seed: int, i: int, config_dir: str = str(ROOT_CONFIG)) -> dict[str, Any]:
    """Subject ``i`` of population ``seed`` through the paper protocol, as ``pi2aan-study`` runs it."""
    job = SubjectJob("unused", config_dir, "paper", seed, i, "pi2aan")
    cfg = job_config(job)
    loop = ClosedLoop(cfg, seed=seed * 1000 + i)
    rate = cfg.sim.sample_rate_hz
    rec = RecordingLearner(loop.learning.learner, lambda: (loop.samples / rate, loop.learning.bout))
    loop.learning.learner = rec
    theta: list[float] = []
    curves: list[tuple[float, str, np.ndarray]] = []
    current: list[Any] = [None, None]  # stride index, bout label

    def on_sample(k, s, ps, cmd, bout) -> None:
        label = bout.label if bout is not None and bout.assist else None
        if ps.stride_index != current[0] or label != current[1]:
            if current[1] is not None and len(theta) > 10 and loop.impedance.target is not None:
                curves.append((k / rate, current[1], _normalised(np.asarray(theta), loop.impedance.target)))
            theta.clear()
            current[:] = [ps.stride_index, label]
        if label is not None:
            theta.append(math.degrees(s.angle_rad))

    loop.on_sample = on_sample
    loop.run()
    target = loop.impedance.target
    return {"updates": rec.updates, "strides": rec.strides, "curves": curves,
            "target": np.array([target.target_at(2 * math.pi * u / GRID) for u in range(GRID)]),
            "deadband": cfg.learner.deadband_deg, "beta": (cfg.learner.beta_l_deg, cfg.learner.beta_u_deg)}


def _normalised(theta_deg: np.ndarray, target: Any) -> np.ndarray:
    """target − θ_m of one stride, time-normalised between its boundaries (sample i of n at 2π·i/n)."""
    n = theta_deg.size
    u = np.arange(GRID) / GRID * n
    th = np.interp(u, np.arange(n), theta_deg)
    return np.array([target.target_at(2 * math.pi * x / GRID) for x in range(GRID)]) - th


def j_of_curve(err_deg: np.ndarray, deadband_deg: float, N: int = 10) -> float:
    """J (13) of a time-normalised signed error curve: the dead-banded RMS per segment, then over φ_6…φ_10."""
    e = np.asarray(deadband(np.asarray(err_deg, dtype=float), deadband_deg)).reshape(N, -1)
    seg = np.sqrt(np.mean(e * e, axis=1))[latter_half(N)]
    return float(np.sqrt(np.mean(seg * seg)))


def check_against_summary(subjects: list[dict[str, Any]], summary_path: str) -> str:
    """Whether the recorded evaluation strides' J equal those of the study's summary.json."""
    summary = json.loads(Path(summary_path).read_text())
    worst = 0.0
    for rec, s in zip(subjects, summary["subjects"]):
        mine = [x["J"] for x in rec["strides"] if not math.isnan(x["J"])]
        theirs = [e["J_deg"] for e in s["evaluation_strides"] if e.get("J_deg") is not None]
        if len(mine) != len(theirs):
            return f"differs: {len(mine)} evaluation strides against the summary's {len(theirs)}"
        worst = max(worst, max((abs(a - b) for a, b in zip(mine, theirs)), default=0.0))
    return f"the summary's evaluation-stride J reproduced, largest difference {worst:.1e} deg"


# ---- storage: one .npz of plain arrays (no pickles) ----------------------------------------

def to_arrays(rec: dict[str, Any], prefix: str) -> dict[str, np.ndarray]:
    """A subject's record as named arrays ``<prefix>u_*`` (updates), ``<prefix>s_*`` (strides), ``<prefix>c_*``."""
    out: dict[str, np.ndarray] = {}
    for part, rows in (("u", rec["updates"]), ("s", rec["strides"])):
        for key in rows[0]:
            out[f"{prefix}{part}_{key}"] = np.asarray([r[key] for r in rows])
    out[f"{prefix}c_t"] = np.asarray([c[0] for c in rec["curves"]])
    out[f"{prefix}c_bout"] = np.asarray([c[1] for c in rec["curves"]])
    out[f"{prefix}c_err"] = np.asarray([c[2] for c in rec["curves"]])
    out[f"{prefix}target"] = rec["target"]
    out[f"{prefix}meta"] = np.asarray([rec["deadband"], *rec["beta"]])
    return out


def load(path: str | Path) -> list[dict[str, np.ndarray]]:
    """The subjects of a recording, each as ``{"u_dw": …, "s_J": …, "c_err": …, …}``."""
    z = np.load(path, allow_pickle=False)
    n = int(z["n_subjects"])
    return [{k.split("_", 1)[1]: z[k] for k in z.files if k.startswith(f"s{i:02d}_")} for i in range(n)]


def record(seed: int, subjects: int, out: str, summary: str | None) -> None:
    recs, arrays = [], {"n_subjects": np.asarray(subjects)}
    for i in range(subjects):
        rec = record_subject(seed, i)
        recs.append(rec)
        arrays.update(to_arrays(rec, f"s{i:02d}_"))
        print(f"subject {i}: {len(rec['updates'])} updates, {len(rec['strides'])} strides", file=sys.stderr)
    np.savez_compressed(out, **arrays)
    if summary:
        print(check_against_summary(recs, summary))


# ---- what the recording shows ----------------------------------------------------------------

def _g(w: np.ndarray) -> np.ndarray:
    """g(φ_1…φ_P) of (4) for w (rows), at the kernel centres, as the study logs it (linear in w)."""
    from pi2aan_controller.impedance import kernel_centers, landscape
    c = kernel_centers(np.shape(w)[-1])
    return np.asarray([landscape(c, x, c, 5.0) for x in np.atleast_2d(w)])


def stiffest_budget(subjects: list[dict[str, np.ndarray]], bout: str = "T-1") -> dict[str, np.ndarray]:
    """The stiffest intervention landscape of ``bout`` (largest mean w), per subject, split into the sum of
    the PI² steps (10)-(11) and of the clip to [0, g_max] that led to it, as g at the kernel centres;
    the group means. ``steps_err``/``steps_gain``: the same sum of steps ranked by one term of (7) alone."""
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("g", "steps", "clip", "steps_err", "steps_gain")}
    for s in subjects:
        sel = np.flatnonzero(s["u_bout"] == bout)
        if sel.size == 0:
            continue
        iv = sel[s["u_mode"][sel] == "intervention"]
        peak = iv[np.argmax(s["u_w"][iv].sum(axis=1))] if iv.size else sel[-1]
        upto = sel[sel <= peak]
        parts["g"].append(_g(s["u_w"][peak])[0])
        for key, name in (("steps", "dw"), ("clip", "clip"), ("steps_err", "dw_err"), ("steps_gain", "dw_gain")):
            parts[key].append(_g(s[f"u_{name}"][upto].sum(axis=0))[0])
    return {k: np.mean(v, axis=0) for k, v in parts.items()}


def ranking_terms(subjects: list[dict[str, np.ndarray]], mode: str) -> dict[str, float]:
    """What ranks the K roll-outs in ``mode``: the median over updates of SD_k of the cost-to-go's error
    term over SD_k of its gain term at n = 1 (the whole stride), and how much of the step each term alone
    reproduces (1 − Σ(δw − δw_term)²/Σδw², over all updates and kernels)."""
    sel = [(s, s["u_mode"] == mode) for s in subjects]
    ratio = np.concatenate([s["u_S_err_sd"][m, 0] / np.maximum(s["u_S_gain_sd"][m, 0], 1e-300) for s, m in sel])
    dw = np.concatenate([s["u_dw"][m] for s, m in sel])
    out = {"updates": float(dw.shape[0]), "err_over_gain_sd": float(np.median(ratio))}
    for term in ("err", "gain"):
        d = np.concatenate([s[f"u_dw_{term}"][m] for s, m in sel])
        out[f"r2_{term}"] = float(1.0 - np.sum((dw - d) ** 2) / np.sum(dw ** 2))
    return out


def attributable(subjects: list[dict[str, np.ndarray]], mode: str) -> dict[str, np.ndarray]:
    """How much of a segment's error (7) the exploration moves: within each update's K roll-outs, the
    pooled slope of the segment RMS error on the applied gain of that segment (deg per 1/deg), the SD of
    the applied gain across the K strides, and the SD of the error across them, per segment."""
    dg, de = [], []
    for s in subjects:
        group: list[int] = []
        for i, (kind, m) in enumerate(zip(s["s_kind"], s["s_mode"])):
            if kind != EXPLORATION or m != mode or (group and s["s_bout"][i] != s["s_bout"][group[0]]):
                group = [] if kind != EXPLORATION or m != mode else [i]
                continue
            group.append(i)
            if len(group) == 4:
                g, e = s["s_g_seg"][group], s["s_e"][group]
                dg.append(g - g.mean(axis=0))
                de.append(e - e.mean(axis=0))
                group = []
    G, E = np.concatenate(dg), np.concatenate(de)
    slope = (G * E).sum(axis=0) / np.maximum((G * G).sum(axis=0), 1e-300)
    return {"slope": slope, "g_sd": np.sqrt((G * G).mean(axis=0) * 4 / 3),
            "e_sd": np.sqrt((E * E).mean(axis=0) * 4 / 3), "groups": np.asarray(len(dg))}


def decisions(s: dict[str, np.ndarray], bout: str, M: int = 4) -> list[dict[str, Any]]:
    """The mode decisions (14) of one bout: every M-th evaluation stride since the reset, with the mean J
    it compared, the mode before and after, and the J of the mean time-normalised stride of its window."""
    ev = np.flatnonzero((s["s_bout"] == bout) & ~np.isnan(s["s_J"]))
    out, t_prev = [], -math.inf
    db = float(s["meta"][0])
    for c in range(M - 1, ev.size, M):
        i = ev[c]
        nxt = s["s_mode"][i + 1] if i + 1 < s["s_mode"].size and s["s_bout"][i + 1] == bout else s["s_mode"][i]
        t = float(s["s_t"][i])
        win = (s["c_bout"] == bout) & (s["c_t"] > t_prev) & (s["c_t"] <= t)
        out.append({"t": t, "mode": str(s["s_mode"][i]), "next": str(nxt),
                    "Jbar": float(np.mean(s["s_J"][ev[c - M + 1:c + 1]])),
                    "J_mean_stride": j_of_curve(s["c_err"][win].mean(axis=0), db) if win.any() else math.nan,
                    "g_latter": float(np.mean(s["s_g_seg"][i][latter_half(10)]))})
        t_prev = t
    return out


def on_time(s: dict[str, np.ndarray], bout: str) -> float:
    """Share of the bout's used strides in intervention, %."""
    m = s["s_mode"][s["s_bout"] == bout]
    return 100.0 * float(np.mean(m == "intervention")) if m.size else math.nan


def switch_rates(subjects: list[dict[str, np.ndarray]], bout: str) -> dict[str, float]:
    """Per decision: a = P(compliance → intervention), b = P(intervention → compliance); the on-time the
    two-state chain they make predicts, a/(a + b), next to the observed one."""
    ds = [d for s in subjects for d in decisions(s, bout)]
    c = [d for d in ds if d["mode"] == "compliance"]
    i = [d for d in ds if d["mode"] == "intervention"]
    a = float(np.mean([d["next"] == "intervention" for d in c])) if c else math.nan
    b = float(np.mean([d["next"] == "compliance" for d in i])) if i else math.nan
    return {"a": a, "b": b, "n_compliance": float(len(c)), "n_intervention": float(len(i)),
            "predicted_on_time": 100.0 * a / (a + b) if (a + b) > 0 else math.nan,
            "observed_on_time": float(np.mean([on_time(s, bout) for s in subjects]))}


def chain_rates(J: list[list[float]], beta_l: float, beta_u: float, M: int = 4) -> dict[str, float]:
    """The same a and b for a person whose J per stride is ``J`` (per subject): the share of means of M
    consecutive values above β_u and below β_l, and a/(a + b)."""
    blocks = np.concatenate([np.asarray(j[: len(j) // M * M]).reshape(-1, M).mean(axis=1) for j in J])
    a, b = float(np.mean(blocks > beta_u)), float(np.mean(blocks < beta_l))
    return {"a": a, "b": b, "blocks": float(blocks.size),
            "predicted_on_time": 100.0 * a / (a + b) if (a + b) > 0 else math.nan}


def _budget_table(subjects: list[dict[str, np.ndarray]]) -> list[str]:
    b = stiffest_budget(subjects)
    lines = ["The stiffest T-1 intervention landscape, g(φ_i) [1/deg], group mean, as the sum of what led to it:",
             "", "| | " + " | ".join(f"φ_{i + 1}" for i in range(10)) + " | stance mean | swing mean |",
             "|---|" + "---|" * 12]
    names = (("g", "g"), ("steps", "Σ PI² steps (10)-(11)"), ("clip", "Σ clip of w at 0"),
             ("steps_err", "Σ steps ranked by λ_θΔθ̄² alone"), ("steps_gain", "Σ steps ranked by λ_g g² alone"))
    for key, name in names:
        v = b[key]
        cells = " | ".join(f"{x:+.3f}" for x in v)
        lines.append(f"| {name} | {cells} | {v[STANCE].mean():+.3f} | {v[SWING].mean():+.3f} |")
    return lines


def _ranking_table(subjects: list[dict[str, np.ndarray]]) -> list[str]:
    lines = ["", "What ranks the K roll-outs (per update):", "",
             "| mode | updates | median SD_k(error term of S) / SD_k(gain term of S), n = 1 "
             "| step reproduced by the error term alone (R²) | by the gain term alone |", "|---|---|---|---|---|"]
    for mode in ("intervention", "compliance"):
        r = ranking_terms(subjects, mode)
        lines.append(f"| {mode} | {r['updates']:.0f} | {r['err_over_gain_sd']:.3g} | {r['r2_err']:.3f} "
                     f"| {r['r2_gain']:.3f} |")
    lines += ["", "What the exploration moves (within an update's K roll-outs, pooled; per segment j):", "",
              "| mode | quantity | " + " | ".join(f"j={j + 1}" for j in range(10)) + " |", "|---|---|" + "---|" * 10]
    for mode in ("intervention", "compliance"):
        a = attributable(subjects, mode)
        rows = (("slope dΔθ̄_j/dg_j [deg·deg]", a["slope"]), ("SD of g_j [1/deg]", a["g_sd"]),
                ("error moved, slope·SD(g) [deg]", a["slope"] * a["g_sd"]), ("SD of Δθ̄_j [deg]", a["e_sd"]))
        for name, v in rows:
            cells = " | ".join(f"{x:.3g}" for x in v)
            lines.append(f"| {mode} ({int(a['groups'])} updates) | {name} | {cells} |")
    return lines


def _mean_of(xs: list[dict[str, Any]], key: str) -> float:
    return float(np.nanmean([x[key] for x in xs])) if xs else math.nan


def _decision_table(subjects: list[dict[str, np.ndarray]]) -> list[str]:
    lines = ["", "Mode decisions (14) per T session: a = P(compliance → intervention), b = P(intervention → "
             "compliance) per decision; the on-time a two-state chain with these rates spends in intervention, "
             "a/(a + b), against the observed; mean J̄ and J of the window's mean stride at the compliance decisions:",
             "", "| session | decisions in compliance / intervention | a | b | a/(a+b) | observed on-time "
             "| J̄ in compliance | J of the mean stride, in compliance | J̄ at a return to intervention "
             "| J of the mean stride there | g latter half there [1/deg] | J̄ in intervention "
             "| J of the mean stride, in intervention |", "|---|" + "---|" * 12]
    for bout in T_LABELS:
        r = switch_rates(subjects, bout)
        every = [d for s in subjects for d in decisions(s, bout)]
        ds = [d for d in every if d["mode"] == "compliance"]
        iv = [d for d in every if d["mode"] == "intervention"]
        back = [d for d in ds if d["next"] == "intervention"]
        lines.append(f"| {bout} | {r['n_compliance']:.0f} / {r['n_intervention']:.0f} | {r['a']:.3f} | {r['b']:.3f} "
                     f"| {r['predicted_on_time']:.0f} % | {r['observed_on_time']:.0f} % | {_mean_of(ds, 'Jbar'):.2f} "
                     f"| {_mean_of(ds, 'J_mean_stride'):.2f} | {_mean_of(back, 'Jbar'):.2f} "
                     f"| {_mean_of(back, 'J_mean_stride'):.2f} | {_mean_of(back, 'g_latter'):.3f} "
                     f"| {_mean_of(iv, 'Jbar'):.2f} | {_mean_of(iv, 'J_mean_stride'):.2f} |")
    return lines


def _frozen_table(subjects: list[dict[str, np.ndarray]], frozen_json: str) -> list[str]:
    fr = json.loads(Path(frozen_json).read_text())["frozen"]
    beta_l, beta_u = float(subjects[0]["meta"][1]), float(subjects[0]["meta"][2])
    lines = ["", "The same chain for the person frozen at perfect knowledge (insilico_study.decomposition, "
             "field transparent, T-1), J per stride in the stride frame:", "",
             "| phase | means of 4 | a: share > β_u | b: share < β_l | a/(a+b) |", "|---|---|---|---|---|"]
    for cond in ("true", "hybrid", "oscillator"):
        r = chain_rates(fr[cond]["stride"], beta_l, beta_u)
        lines.append(f"| {cond} | {r['blocks']:.0f} | {r['a']:.3f} | {r['b']:.3f} | {r['predicted_on_time']:.0f} % |")
    return lines


def report(subjects: list[dict[str, np.ndarray]], frozen_json: str | None = None) -> str:
    """The tables of docs/study.md's 'Why' section, as markdown."""
    lines = _budget_table(subjects) + _ranking_table(subjects) + _decision_table(subjects)
    if frozen_json:
        lines += _frozen_table(subjects, frozen_json)
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="pi2_anatomy.py", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record", help="run the subjects and write the recording (.npz)")
    r.add_argument("--seed", type=int, default=1, help="population seed (default: 1)")
    r.add_argument("--subjects", type=int, default=10, help="subjects 0..N-1 (default: 10)")
    r.add_argument("--out", required=True, help="the recording to write (.npz)")
    r.add_argument("--summary", help="the study's summary.json to check the recording against")
    p = sub.add_parser("report", help="the tables from a recording")
    p.add_argument("recording", help="a recording written by 'record'")
    p.add_argument("--frozen", help="insilico_study.decomposition --json output, for the frozen person's chain")
    a = ap.parse_args(argv)
    if a.cmd == "record":
        if a.subjects < 1:
            ap.error(f"--subjects must be >= 1, not {a.subjects}")
        record(a.seed, a.subjects, a.out, a.summary)
        return 0
    for path in (a.recording, a.frozen):
        if path and not Path(path).is_file():
            print(f"pi2_anatomy: {path}: no such file", file=sys.stderr)
            return 2
    print(report(load(a.recording), a.frozen))
    return 0


if __name__ == "__main__":
    sys.exit(main())
