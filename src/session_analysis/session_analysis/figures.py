"""Figures laid out like Fig. 6(a–c) and Fig. 7(a–b) of the paper, from analysis results.

Each figure is written as PNG (embedded in report.md) and as SVG next to it (for print and
editing). Every line, bar colour, shading and marker is in a legend, legends sit outside the data,
each axis has its unit, and the panels the paper compares by eye share their scale (Fig. 6 b–c).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = ["fig6", "fig6_figure", "fig7"]


def pyplot():
    """matplotlib.pyplot on the Agg backend (files only, no display), imported when first needed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out: Path, stem: str) -> Path:
    """PNG and SVG of one figure (text kept as text in the SVG, to edit and search); returns the PNG."""
    import matplotlib

    png = Path(out) / f"{stem}.png"
    fig.savefig(png, dpi=110)
    with matplotlib.rc_context({"svg.fonttype": "none"}):
        fig.savefig(png.with_suffix(".svg"))
    return png


def _intervention_spans(modes, t0: float, t1: float) -> list[tuple[float, float]]:
    from .strides import mode_at

    edges = [t0] + [t for t, _ in modes if t0 < t < t1] + [t1]
    spans = []
    for a, b in zip(edges, edges[1:]):
        if mode_at(modes, a) == "intervention":
            spans.append((a, b))
    return spans


def fig6(result, out: Path) -> Path:
    """(a) J (top) and g(φ_i) (bottom) of the evaluation strides over T-1…T-4, intervention
    shaded, bouts delimited; (b), (c) the stiffest landscapes of T-1 and T-4, on one y-scale."""
    plt = pyplot()
    fig = fig6_figure(result)
    path = _save(fig, out, "fig6_training_progress")
    plt.close(fig)
    return path


def fig6_figure(result):
    """The matplotlib figure of :func:`fig6` (not saved)."""
    plt = pyplot()
    fig = plt.figure(figsize=(12, 8.4))
    # the right-hand column is the legends': off the data
    grid = fig.add_gridspec(3, 2, height_ratios=[1.0, 1.2, 1.1], hspace=0.5, wspace=0.25,
                            left=0.07, right=0.8, top=0.93, bottom=0.07)
    _fig6_training(fig, grid, result, plt)
    _fig6_landscapes(fig, grid, result)
    return fig


def _fig6_training(fig, grid, result, plt) -> None:
    """(a) J of the evaluation strides and g(φ_i) over the T sessions back to back, intervention shaded."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    ax_j = fig.add_subplot(grid[0, :])
    ax_g = fig.add_subplot(grid[1, :], sharex=ax_j)
    # a concatenated "training time" axis in minutes: T bouts back to back, as in Fig. 6(a)
    offset = 0.0
    xs, js, gs = [], [], []
    shaded = False
    for lab in sorted(result.t_bouts):
        t0, t1 = result.t_bouts[lab]
        for a, b in _intervention_spans(result.modes, t0, t1):
            shaded = True
            for ax in (ax_j, ax_g):
                ax.axvspan((a - t0 + offset) / 60, (b - t0 + offset) / 60, color="0.85", lw=0)
        for t, J, g, _ in result.evaluations:
            if t0 <= t < t1:
                xs.append((t - t0 + offset) / 60)
                js.append(J)
                gs.append(g)
        offset += t1 - t0
        for ax in (ax_j, ax_g):
            ax.axvline(offset / 60, color="k", lw=0.8)
        ax_j.text((offset - (t1 - t0) / 2) / 60, 1.02, lab, transform=ax_j.get_xaxis_transform(), ha="center")
    (j_line,) = ax_j.plot(xs, js, ".-", color="k", ms=3, lw=0.8, label="J of an evaluation stride")
    ax_j.set_ylabel("J [deg]")
    ax_j.set_title("(a) evaluation strides of the T sessions", loc="left", pad=16)
    common = [Patch(color="0.85", label="intervention mode")] if shaded else []
    common.append(Line2D([], [], color="k", lw=0.8, label="end of a T session"))
    ax_j.legend(handles=[j_line, *common], fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    if gs:
        G = np.array(gs)
        P = G.shape[1]
        cmap = plt.get_cmap("viridis")
        handles = []
        for i in range(P):
            swing = i >= P // 2
            (line,) = ax_g.plot(xs, G[:, i], lw=1.2 if swing else 0.7,
                                color=cmap(i / max(1, P - 1)) if swing else "0.6")
            if swing:
                line.set_label(f"g(φ{i + 1}), swing")
                handles.append(line)
            elif i == 0:
                line.set_label(f"g(φ1)…g(φ{P // 2}), stance" if P // 2 > 1 else "g(φ1), stance")
                handles.insert(0, line)
        ax_g.legend(handles=handles + common, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                    borderaxespad=0)
    ax_g.set_ylabel("g(φ_i) [1/deg]")
    ax_g.set_xlabel("training time [min]")


def _fig6_landscapes(fig, grid, result) -> None:
    """(b), (c): the stiffest intervention landscape of T-1 and of T-4, on one y-scale."""
    from matplotlib.patches import Patch

    # (b) and (c) are compared by eye (T-1 against T-4): one y-scale
    shown = [result.g_max_intervention.get(lab) for lab in ("T-1", "T-4")]
    top = max((max(g) for g in shown if g), default=0.0)
    bottom = min((min(g) for g in shown if g), default=0.0)
    axes = []
    for k, lab in enumerate(("T-1", "T-4")):
        ax = fig.add_subplot(grid[2, k], sharey=axes[0] if axes else None)
        axes.append(ax)
        g = shown[k]
        if g:
            P = len(g)
            ax.bar(np.arange(1, P + 1), g, color=["0.6" if i < P // 2 else "tab:blue" for i in range(P)])
            ax.set_xticks(np.arange(1, P + 1))
        else:
            ax.text(0.5, 0.5, f"no intervention landscape in {lab}", ha="center", va="center", transform=ax.transAxes)
        ax.set_title(f"({'bc'[k]}) stiffest landscape of {lab}", loc="left")
        ax.set_xlabel("kernel i (centre φ_i)")
        ax.set_ylabel("g(φ_i) [1/deg]")
    if top > bottom or top > 0.0:
        axes[0].set_ylim(min(0.0, bottom * 1.1), top * 1.1 if top > 0.0 else 1.0)
    axes[1].legend(handles=[Patch(color="0.6", label="stance kernels"), Patch(color="tab:blue", label="swing kernels")],
                   fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)


def fig7(results: Sequence, group, out: Path) -> Path:
    """(a) mean g(φ_6…φ_10) in intervention and on-time per T, with regression slopes B1, B2;
    (b) RMS errors of every walking bout (±1 SE), ⋄ where the Bonferroni-adjusted p < 0.0001."""
    plt = pyplot()
    fig, (ax_a, ax_b) = plt.subplots(1, 2, figsize=(13, 5.4))
    _fig7_training(ax_a, group, plt)
    _fig7_errors(ax_b, group)
    fig.tight_layout()
    path = _save(fig, out, "fig7_group")
    plt.close(fig)
    return path


def _fig7_training(ax_a, group, plt) -> None:
    """(a) the swing kernels' g in intervention and the on-time per T session, with B1 and B2."""
    t_labels = list(group.on_time_mean)
    x = np.arange(1, len(t_labels) + 1)
    ax_on = ax_a.twinx()
    ax_on.bar(x, [group.on_time_mean[lab] for lab in t_labels], color="0.85", width=0.6, zorder=0,
              label="intervention on-time (right axis)")
    ax_on.set_ylabel("intervention on-time [%]")
    ax_on.set_ylim(0, 105)  # a fit at 100 % stays visible
    ax_a.set_zorder(ax_on.get_zorder() + 1)
    ax_a.patch.set_visible(False)
    P = max((len(g) for g in group.g_mean.values()), default=0)
    cmap = plt.get_cmap("viridis")
    for i in range(P // 2, P):
        ys = [group.g_mean[lab][i] if lab in group.g_mean else np.nan for lab in t_labels]
        ax_a.plot(x, ys, "o-", color=cmap(i / max(1, P - 1)), label=f"g(φ{i + 1}) in intervention")
    if np.isfinite(group.B1["slope"]):
        ax_a.plot(x, group.B1["intercept"] + group.B1["slope"] * x, "k--", lw=1,
                  label=f"mean g(φ{P // 2 + 1}…φ{P}), fit (B1)")
    if np.isfinite(group.B2["slope"]):
        ax_on.plot(x, group.B2["intercept"] + group.B2["slope"] * x, ":", color="0.4", lw=1, label="on-time, fit (B2)")
    ax_a.set_xticks(x, t_labels)
    ax_a.set_xlabel("training session")
    ax_a.set_ylabel("g(φ_i) in intervention [1/deg]")
    ax_a.set_title(f"(a) B1 = {group.B1['slope']:.3g} (1/deg)/session, B2 = {group.B2['slope']:.3g} %/session",
                   loc="left")
    handles = ax_a.get_legend_handles_labels()[0] + ax_on.get_legend_handles_labels()[0]
    if handles:  # below the panel, off the data
        ax_a.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2,
                    frameon=False)


def _fig7_errors(ax_b, group) -> None:
    """(b) RMS error of every walking bout (±1 SE), ⋄ where the Bonferroni-adjusted p < 0.0001."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    labels = group.labels
    xb = np.arange(len(labels))
    means = [group.rms_mean[lab] for lab in labels]
    ses = [group.rms_se[lab] if np.isfinite(group.rms_se[lab]) else 0.0 for lab in labels]
    colours = {"BSLN": "0.5", "T": "tab:blue", "PT": "tab:orange"}
    ax_b.bar(xb, means, yerr=ses, capsize=3,
             color=[colours["BSLN"] if lab == "BSLN" else colours["T"] if lab.startswith("T-") else colours["PT"]
                    for lab in labels])
    marked = False
    for i, lab in enumerate(labels):
        tt = group.t_tests.get(lab)
        if tt and np.isfinite(tt["p_bonferroni"]) and tt["p_bonferroni"] < 1e-4:
            marked = True
            ax_b.plot(i, means[i] + ses[i] + 0.05 * max(max(means, default=1.0), 1e-9), marker="D", ms=6,
                      mfc="none", mec="k", ls="none")
    ax_b.set_xticks(xb, labels)
    ax_b.set_xlabel("walking bout")
    ax_b.set_ylabel("RMS error [deg]")
    n = group.n_subjects
    ax_b.set_title(f"(b) RMS error per walking bout ({n} subject{'s' if n != 1 else ''})", loc="left")
    legend_b = [Patch(color=colours["BSLN"], label="baseline (BSLN)"), Patch(color=colours["T"], label="training (T)"),
                Patch(color=colours["PT"], label="post-training (PT)"),
                Line2D([], [], color="k", marker="|", ms=8, ls="none", label="±1 SE")]
    if marked or any(lab.startswith("PT") for lab in labels):
        legend_b.append(Line2D([], [], marker="D", ms=6, mfc="none", mec="k", ls="none",
                               label="PT against BSLN: t-test (report.md), Bonferroni-adjusted p < 0.0001"))
    ax_b.legend(handles=legend_b, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
