"""The page: one Bokeh document per browser, redrawn from the latest :class:`~session_view.state.Frame`.

Presentation only: which plot shows which columns, titles, colours. The columns come shaped from
:mod:`session_view.panels`; the page sends a source to the browser only when its columns changed.
Models the browser test reads are named (``cost``, ``centers``, ``session``, ``status``).
"""

from __future__ import annotations

import html
import math
import time
from collections.abc import Callable
from typing import Any

from .state import Frame

__all__ = ["FrameCache", "make_document"]

LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
EMPTY = {
    "cost": {"stride": [], "J": [], "Jbar": [], "bout": []},
    "beta": {"stride": [], "beta_l": [], "beta_u": []},
    "landscape": {"phase_pct": [], "g": []},
    "centers": {"phase_pct": [], "g": [], "kernel": []},
    "kernels": {"xs": [], "ys": [], "kernel": [], "color": []},
    "ankle": {"t": [], "theta_m": [], "theta_d": [], "phi": []},
    "heel_strikes": {"t": [], "y0": [], "y1": []},
    "torque": {"t": [], "tau": []},
    "limits": {"t": [], "hi": [], "lo": []},
}


class FrameCache:
    """One frame per redraw period, shared by every open page (so N browsers cost one frame)."""

    def __init__(self, make_frame: Callable[[], Frame], period_s: float) -> None:
        self.make_frame = make_frame
        self.period_s = period_s
        self._frame: Frame | None = None
        self._at = -math.inf

    def get(self) -> Frame:
        now = time.monotonic()
        if self._frame is None or now - self._at >= 0.5 * self.period_s:
            self._frame, self._at = self.make_frame(), now
        return self._frame


def _fmt(x: Any, spec: str = ".1f") -> str:
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def session_html(f: Frame) -> str:
    s = f.session
    here = " style='font-weight:bold;background:#eef'"
    rows = "".join(
        f"<tr{here if current else ''}><td>{html.escape(label)}</td>"
        f"<td>{start:.0f}–{end:.0f} s</td><td>{'assist' if assist else ''}</td></tr>"
        for label, start, end, assist, current in s["plan"])
    return (f"<h3 style='margin:0'>PI²-AAN session {html.escape(str(s['profile']))}</h3>"
            f"<p>bout <b id='bout'>{html.escape(str(s['bout']))}</b> ({html.escape(str(s['state']))}), "
            f"time left <b>{_fmt(s['time_left_s'])} s</b>, session clock {_fmt(s['now_s'])} s<br>"
            f"mode <b id='mode'>{html.escape(str(s['mode']))}</b>, intervention on-time so far "
            f"<b>{_fmt(s['on_time_pct'])} %</b></p>"
            f"<table style='font-size:smaller'>{rows}</table>")


def status_html(f: Frame) -> str:
    a = f.ankle
    conv = {None: "unknown", True: "converged", False: "NOT converged"}[a["converged"]]
    lines = [f"phase estimate <b>{conv}</b>, stride {a['stride']} (previous valid: {a['last_stride_valid']})",
             f"torque limit of the plant: {_fmt(f.torque['limit_nm'], '.2f')} N·m"]
    for st in f.torque["statuses"]:
        v = st.values
        extra = ", ".join(f"{k} {html.escape(str(v[k]))}" for k in ("faults", "state", "commands_clamped",
                                                                     "watchdog_trips", "late", "misses") if k in v)
        colour = {0: "green", 1: "orange"}.get(st.level, "red")
        lines.append(f"<span style='color:{colour}'>{html.escape(st.name)}: {LEVELS.get(st.level, st.level)} "
                     f"{html.escape(st.message)}</span>{' (' + extra + ')' if extra else ''}")
    if f.dropped:
        lines.append("dropped (malformed): " + ", ".join(f"{t} {n}" for t, n in sorted(f.dropped.items())))
    return "<br>".join(lines)


def _plots(src: dict[str, Any]) -> list[Any]:
    """The five plots on their sources."""
    from bokeh.models import LinearAxis, Range1d
    from bokeh.palettes import Category10_10
    from bokeh.plotting import figure

    opts = dict(height=260, sizing_mode="stretch_width", tools="pan,wheel_zoom,box_zoom,reset,save")
    pj = figure(title="J per evaluation stride (13), mean of the last M (14)", x_axis_label="stride",
                y_axis_label="J [deg]", **opts)
    pj.scatter("stride", "J", source=src["cost"], size=6, legend_label="J")
    pj.line("stride", "Jbar", source=src["cost"], color="black", legend_label="mean of last M")
    pj.line("stride", "beta_l", source=src["beta"], line_dash="dashed", color="green", legend_label="β_l")
    pj.line("stride", "beta_u", source=src["beta"], line_dash="dashed", color="red", legend_label="β_u")
    pg = figure(title="landscape g(φ) now (4), • = g at the kernel centres", x_axis_label="gait cycle [%]",
                y_axis_label="g [1/deg]", **opts)
    pg.line("phase_pct", "g", source=src["landscape"], line_width=2)
    pg.scatter("phase_pct", "g", source=src["centers"], size=8, color="orange")
    pk = figure(title="kernel values g(φ_i) over the strides (Fig. 6a)", x_axis_label="stride",
                y_axis_label="g [1/deg]", **opts)
    pk.multi_line("xs", "ys", source=src["kernels"], line_color="color")
    pa = figure(title="ankle: θ_m and θ_d(φ̂), | heel strikes", x_axis_label="time before now [s]",
                y_axis_label="angle [deg]", **opts)
    pa.line("t", "theta_m", source=src["ankle"], legend_label="θ_m", color=Category10_10[0])
    pa.line("t", "theta_d", source=src["ankle"], legend_label="θ_d(φ̂)", color=Category10_10[1])
    pa.segment("t", "y0", "t", "y1", source=src["heel_strikes"], color="black")
    pa.extra_y_ranges = {"phase": Range1d(0.0, 2.0 * math.pi)}
    pa.add_layout(LinearAxis(y_range_name="phase", axis_label="φ̂ [rad]"), "right")
    pa.line("t", "phi", source=src["ankle"], y_range_name="phase", color="gray", alpha=0.5, legend_label="φ̂")
    pt = figure(title="torque command τ", x_axis_label="time before now [s]", y_axis_label="τ [N·m]", **opts)
    pt.line("t", "tau", source=src["torque"])
    pt.line("t", "hi", source=src["limits"], line_dash="dashed", color="red", legend_label="plant's limit")
    pt.line("t", "lo", source=src["limits"], line_dash="dashed", color="red")
    for p in (pj, pa, pt):
        p.legend.location = "top_left"
        p.legend.click_policy = "hide"
    return [pj, pg, pk, pa, pt]


def _columns(f: Frame) -> dict[str, dict]:
    """The frame's columns plus what only the drawing needs: heel-strike line ends, β over the J axis, the
    plant's ±limit over the torque axis, colours."""
    from bokeh.palettes import Viridis256

    cols = dict(f.columns)
    th = [x for x in cols.get("ankle", {}).get("theta_m", []) if math.isfinite(x)]
    lo, hi = (min(th) - 2.0, max(th) + 2.0) if th else (-1.0, 1.0)
    hs = cols.get("heel_strikes", {"t": []})["t"]
    cols["heel_strikes"] = {"t": hs, "y0": [lo] * len(hs), "y1": [hi] * len(hs)}
    strides = cols["cost"]["stride"]
    span = [strides[0], strides[-1]] if strides else []
    cols["beta"] = {"stride": span, "beta_l": [f.beta[0]] * len(span), "beta_u": [f.beta[1]] * len(span)}
    lim, t = f.torque["limit_nm"], cols["torque"]["t"]
    ends = [t[0], t[-1]] if t and math.isfinite(lim) else []
    cols["limits"] = {"t": ends, "hi": [lim] * len(ends), "lo": [-lim] * len(ends)}
    n = len(cols["kernels"]["ys"])
    cols["kernels"] = {**cols["kernels"], "color": [Viridis256[int(i * 255 / max(1, n - 1))] for i in range(n)]}
    return cols


def make_document(cache: FrameCache, period_ms: int) -> Callable[[Any], None]:
    """The Bokeh application function: build one browser's document and its redraw callback."""

    def build(doc: Any) -> None:
        from bokeh.layouts import column, gridplot, row
        from bokeh.models import ColumnDataSource, Div

        src = {k: ColumnDataSource(data={c: list(v) for c, v in cols.items()}, name=k) for k, cols in EMPTY.items()}
        pj, pg, pk, pa, pt = _plots(src)
        session = Div(name="session", sizing_mode="stretch_width")
        status = Div(name="status", sizing_mode="stretch_width")
        doc.add_root(column(row(session, status, sizing_mode="stretch_width"),
                            gridplot([[pj, pg], [pk, pa], [pt, None]], sizing_mode="stretch_width"),
                            sizing_mode="stretch_width"))
        doc.title = "PI²-AAN live session"
        sent: dict[str, dict] = {}

        def redraw() -> None:
            f = cache.get()
            for name, data in _columns(f).items():
                if sent.get(name) != data:
                    src[name].data = data
                    sent[name] = data
            session.text, status.text = session_html(f), status_html(f)

        redraw()
        doc.add_periodic_callback(redraw, period_ms)

    return build
