"""What the live view keeps of a running session, and the frame the page draws (no rclpy).

The node hands every message to one ``on_*`` method as plain values, from its ROS callbacks;
each only appends to a bounded buffer under a lock (a few microseconds), so the callbacks keep
pace with any sample rate. :meth:`SessionView.frame`, called by the page's own thread a few times
a second, copies the buffers out and shapes them (:mod:`session_view.panels`); a closed or slow
browser so costs the ROS side nothing.

Times: the session clock is the stamp of the newest sample (``/orthosis/joint_states``), as the
nodes act on stamps (DESIGN.md, per-sample determinism). Messages without a stamp (J, the mode,
a landscape) are placed at the newest sample seen when they arrive, and at the newest stride.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gait_common.plan import Plan
from gait_common.topic_layouts import MultiArray, decode_landscape, decode_target
from pi2aan_controller.config import PI2AANConfig
from pi2aan_controller.target import Target

from . import panels
from .config import ViewConfig

__all__ = ["Frame", "SessionView", "Status"]


@dataclass(frozen=True)
class Status:
    """One DiagnosticStatus as plain values."""

    name: str
    level: int
    message: str
    values: Mapping[str, str]


@dataclass
class Frame:
    """Everything the page shows at one redraw: the columns of each plot and the panel texts."""

    columns: dict[str, dict[str, list]] = field(default_factory=dict)
    session: dict[str, Any] = field(default_factory=dict)
    ankle: dict[str, Any] = field(default_factory=dict)
    torque: dict[str, Any] = field(default_factory=dict)
    beta: tuple[float, float] = (math.nan, math.nan)
    dropped: dict[str, int] = field(default_factory=dict)


class _Series:
    """A ring buffer of (stamp ns, value)."""

    def __init__(self, maxlen: int) -> None:
        self.t: deque[int] = deque(maxlen=maxlen)
        self.v: deque[float] = deque(maxlen=maxlen)

    def add(self, t_ns: int, value: float) -> None:
        self.t.append(t_ns)
        self.v.append(value)

    def arrays(self) -> panels.Series:
        return np.fromiter(self.t, dtype=np.int64, count=len(self.t)), np.fromiter(self.v, dtype=float,
                                                                                 count=len(self.v))


class SessionView:
    """The buffers of one session's view; every method is safe to call from any thread."""

    def __init__(self, cfg: ViewConfig, learner: PI2AANConfig) -> None:
        self.cfg = cfg
        self.learner = learner
        self._lock = threading.Lock()
        n = cfg.buffer_samples
        self._samples, self._phases, self._commands = _Series(n), _Series(n), _Series(n)
        self._heel_strikes: deque[int] = deque(maxlen=1000)
        self.now_ns: int | None = None
        self.plan: Plan | None = None
        self.state = ""
        self.mode = ""
        self.modes: list[tuple[float, str]] = []
        self.target: Target | None = None
        self.stride = 0
        self.last_stride_valid: bool | None = None
        self._cost: deque[tuple[int, float, str]] = deque(maxlen=cfg.max_points)
        self._landscapes: deque[tuple[int, np.ndarray]] = deque(maxlen=cfg.max_points)
        self._w: np.ndarray | None = None
        self._g: np.ndarray | None = None
        self.statuses: dict[str, Status] = {}
        self.dropped: dict[str, int] = {}

    # ---- inputs (ROS callbacks) --------------------------------------------------------------
    def drop(self, topic: str) -> int:
        """Count a message that did not decode; returns the count for that topic."""
        with self._lock:
            self.dropped[topic] = self.dropped.get(topic, 0) + 1
            return self.dropped[topic]

    def on_sample(self, t_ns: int, theta_rad: float) -> None:
        with self._lock:
            self._samples.add(t_ns, theta_rad)
            if self.now_ns is None or t_ns > self.now_ns:
                self.now_ns = t_ns

    def on_phase(self, t_ns: int, phi: float) -> None:
        with self._lock:
            self._phases.add(t_ns, phi)

    def on_command(self, t_ns: int, tau_nm: float) -> None:
        with self._lock:
            self._commands.add(t_ns, tau_nm)

    def on_heel_strike(self, t_ns: int) -> None:
        with self._lock:
            self._heel_strikes.append(t_ns)

    def on_stride(self, stride: int, last_stride_valid: bool) -> None:
        with self._lock:
            self.stride = max(self.stride, stride)
            self.last_stride_valid = last_stride_valid

    def on_plan(self, text: str) -> None:
        """/session/plan's JSON; a malformed plan raises ValueError (gait_common.plan) and is dropped."""
        plan = Plan.from_json(text)
        with self._lock:
            self.plan = plan

    def on_state(self, text: str) -> None:
        with self._lock:
            self.state = text

    def on_target(self, a: MultiArray) -> None:
        target = Target.from_samples(np.degrees(decode_target(a)))
        with self._lock:
            self.target = target

    def on_mode(self, mode: str) -> None:
        if mode not in ("intervention", "compliance"):
            raise ValueError(f"/pi2aan/mode: expected 'intervention' or 'compliance', got {mode!r}")
        with self._lock:
            self.mode = mode
            self.modes.append((self._now_s(), mode))

    def on_cost(self, J: float) -> None:
        if not math.isfinite(J):
            raise ValueError(f"/pi2aan/epoch_cost: expected a finite J in degrees, got {J}")
        with self._lock:
            bout = panels.bout_of(self.plan, self._now_s())
            self._cost.append((self.stride, float(J), bout.label if bout is not None else ""))

    def on_landscape(self, a: MultiArray) -> None:
        w, g = decode_landscape(a)
        with self._lock:
            self._w, self._g = w, g
            self._landscapes.append((self.stride, g))

    def on_diagnostics(self, statuses: list[Status]) -> None:
        with self._lock:
            for st in statuses:
                self.statuses[st.name] = st

    def _now_s(self) -> float:
        return math.nan if self.now_ns is None else self.now_ns * 1e-9

    # ---- the page's side ---------------------------------------------------------------------
    def frame(self) -> Frame:
        """The columns and texts of every panel now (copies: the page may keep them)."""
        with self._lock:
            samples, phases, commands = self._samples.arrays(), self._phases.arrays(), self._commands.arrays()
            hs = np.fromiter(self._heel_strikes, dtype=np.int64, count=len(self._heel_strikes))
            cost = list(self._cost)
            lands = list(self._landscapes)
            w, g, target, plan = self._w, self._g, self.target, self.plan
            now_ns, modes, mode, state = self.now_ns, list(self.modes), self.mode, self.state
            statuses, dropped = dict(self.statuses), dict(self.dropped)
            stride, valid = self.stride, self.last_stride_valid
        c = self.learner
        now = 0 if now_ns is None else now_ns
        f = Frame(beta=(c.beta_l_deg, c.beta_u_deg), dropped=dropped)
        f.session = panels.session_text(plan, state, None if now_ns is None else now_ns * 1e-9, modes, mode)
        f.columns["cost"] = panels.cost_columns([s for s, _, _ in cost], [j for _, j, _ in cost],
                                                [b for _, _, b in cost], c.M, c.J_init_deg)
        f.columns["landscape"], f.columns["centers"] = panels.landscape_columns(w, g, c.mu, c.kernel_distance)
        f.columns["kernels"] = panels.kernel_columns([s for s, _ in lands], [r for _, r in lands])
        f.columns["ankle"], f.columns["heel_strikes"] = panels.ankle_columns(samples, phases, hs, target, now,
                                                                             self.cfg.window_s)
        f.columns["torque"] = panels.torque_columns(commands, now, self.cfg.window_s)
        est = _status_ending(statuses, "phase_estimator")
        f.ankle = {"converged": None if est is None else est.values.get("converged") == "True",
                   "stride": stride, "last_stride_valid": valid, "target": target is not None}
        f.torque = {"statuses": sorted(statuses.values(), key=lambda s: s.name),
                    "limit_nm": _torque_limit(statuses)}
        return f


def _status_ending(statuses: Mapping[str, Status], node: str) -> Status | None:
    for name, st in statuses.items():
        if name.rstrip("/").endswith("/" + node) or name == node:
            return st
    return None


def _torque_limit(statuses: Mapping[str, Status]) -> float:
    """The plant's torque limit from its /diagnostics (the driver's ``torque_limit_nm``), NaN if none says."""
    for st in statuses.values():
        text = st.values.get("torque_limit_nm")
        if text is not None:
            try:
                return float(text)
            except ValueError:
                continue
    return math.nan
