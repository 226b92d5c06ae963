#!/usr/bin/env python3
"""What the live view costs the control loop: sensor → command latency with and without it, in one run.

The real-time control path of bench/bench_graph.py (orthosis_sim_node on its wall-clock timer →
phase_estimator → impedance_controller, each its own process on loopback DDS, a probe timing
`/orthosis/joint_states` against `/orthosis/torque_command` by stamp) runs throughout. Its
latency is measured in alternating phases: without the view, then with `session_view` running and
a headless Chromium showing its page (when /usr/bin/chromium and Playwright are there), and so on
`--rounds` times. The spread of p99 between the phases without the view is the run's noise; the
view's cost is the difference of the p99 with and without it, printed next to that noise.

    .venv/bin/python bench/bench_view.py [--seconds 20] [--rounds 3] [--rate 100] [--rt-priority N]

With ``--rt-priority N`` the control path and the probe run under SCHED_FIFO N, as
``./run_session.sh --rt-priority N`` runs them; the view and the browser never do.

Prints `figure | value | limit | ratio` lines.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import sys
import tempfile
import time
from pathlib import Path

from gait_common.contract import JOINT_STATES_TOPIC, TORQUE_COMMAND_TOPIC

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_graph import BIN, ROOT, Probe, cpu_seconds, overlay, pct, start, start_control_path, stop  # noqa: E402

from gait_common.realtime import RT_PRIORITY_ENV, apply_rt_priority  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
SETTLE_S = 3.0  # not measured at the start of a phase: the view's (or browser's) start-up


def latencies_between(probe: Probe, t0_ns: int, t1_ns: int) -> list[float]:
    """Latencies (ms) of the samples the probe received between two of its clock readings."""
    return [(probe.tb[k] - t) * 1e-6 for k, t in probe.ta.items() if t0_ns <= t < t1_ns and k in probe.tb]


@contextlib.contextmanager
def ordinary_scheduling():
    """This thread under the default scheduler while it starts the view or the browser, which inherit
    the policy at fork and are no part of the control path (SCHED_FIFO is per thread)."""
    policy, prio = os.sched_getscheduler(0), os.sched_getparam(0).sched_priority
    rt = os.environ.pop(RT_PRIORITY_ENV, None)
    if policy != os.SCHED_OTHER:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    try:
        yield
    finally:
        if policy != os.SCHED_OTHER:
            os.sched_setscheduler(0, policy, os.sched_param(prio))
        if rt is not None:
            os.environ[RT_PRIORITY_ENV] = rt


def start_view(tmp: Path, i: int):
    """session_view on a free port; returns (process, URL)."""
    log = tmp / f"view-{i}.log"
    with ordinary_scheduling():
        proc = start([str(BIN / "session_view"), "--ros-args", "--params-file", str(ROOT / "config" / "view.yaml"),
                      "-p", "port:=0", "-p", f"learner_params:={ROOT / 'config' / 'pi2aan.yaml'}"], log)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        m = re.search(r"live view at (http://\S+)", log.read_text(errors="replace"))
        if m:
            return proc, m.group(1)
        if proc.poll() is not None:
            break
        time.sleep(0.1)
    stop([proc])
    raise RuntimeError(f"session_view did not start: {log.read_text(errors='replace')[-500:]}")


class Browser:
    """A headless Chromium with the page open (Playwright), or nothing where there is none."""

    def __init__(self, url: str) -> None:
        self.pw = self.ctx = None
        if not os.access(CHROMIUM, os.X_OK):
            return
        try:
            from playwright.sync_api import sync_playwright
        except ImportError:
            return
        with ordinary_scheduling():
            self.pw = sync_playwright().start()
            self.ctx = self.pw.chromium.launch_persistent_context(tempfile.mkdtemp(prefix="bench-view-chromium-"),
                                                                 executable_path=CHROMIUM, headless=True,
                                                                 args=CHROMIUM_ARGS)
        self.ctx.new_page().goto(url)

    def close(self) -> None:
        if self.ctx is not None:
            self.ctx.close()
        if self.pw is not None:
            self.pw.stop()


def run(rate: float, seconds: float, rounds: int, tmp: Path) -> tuple[list[list[float]], list[list[float]], float,
                                                                      bool]:
    """Latencies (ms) of each phase without and with the view, the view's CPU (% of a core), browser used."""
    procs = start_control_path(overlay(tmp / "ov.yaml", rate, False), tmp, "view")
    probe = Probe(JOINT_STATES_TOPIC, TORQUE_COMMAND_TOPIC)
    without: list[list[float]] = []
    with_view: list[list[float]] = []
    cpu: list[float] = []
    browser_used = False
    try:
        probe.spin_for(5.0)  # discovery and start-up
        for i in range(rounds):
            t0 = time.perf_counter_ns()
            probe.spin_for(seconds)
            without.append(latencies_between(probe, t0, time.perf_counter_ns()))
            view, url = start_view(tmp, i)
            browser = Browser(url)
            browser_used = browser.ctx is not None
            try:
                probe.spin_for(SETTLE_S)
                c0, w0, t0 = cpu_seconds(view.pid), time.monotonic(), time.perf_counter_ns()
                probe.spin_for(seconds)
                with_view.append(latencies_between(probe, t0, time.perf_counter_ns()))
                cpu.append(100.0 * (cpu_seconds(view.pid) - c0) / (time.monotonic() - w0))
            finally:
                browser.close()
                stop([view])
            probe.spin_for(SETTLE_S)
    finally:
        probe.close()
        stop(procs)
    return without, with_view, sum(cpu) / len(cpu), browser_used


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="length of each phase (s)")
    ap.add_argument("--rounds", type=int, default=3, help="phases without and with the view, alternating")
    ap.add_argument("--rate", type=float, default=100.0, help="sample rate (Hz)")
    ap.add_argument("--rt-priority", type=int, default=0,
                    help="SCHED_FIFO priority of the control path and the probe (0: default scheduler)")
    a = ap.parse_args()
    if a.rt_priority:
        os.environ[RT_PRIORITY_ENV] = str(a.rt_priority)
        apply_rt_priority()  # the probe; the nodes of the control path read the variable themselves
    if a.rounds < 2:
        ap.error("--rounds must be at least 2: the noise is the spread between the phases without the view")
    tmp = Path(tempfile.mkdtemp(prefix="bench-view-"))
    without, with_view, cpu, browser = run(a.rate, a.seconds, a.rounds, tmp)
    p_without = [pct(x, 99) for x in without]
    p_with = [pct(x, 99) for x in with_view]
    noise = max(p_without) - min(p_without)
    off = pct([x for xs in without for x in xs], 99)
    on = pct([x for xs in with_view for x in xs], 99)
    shown = "view + a browser on its page" if browser else "view, no browser (none installed)"
    r = f"@ {a.rate:.0f} Hz ({f'SCHED_FIFO {a.rt_priority}' if a.rt_priority else 'default scheduler'})"
    rows = [
        (f"sensor->command latency p99 {r} without the view [ms]", off, float("nan"),
         "phases " + ", ".join(f"{p:.3f}" for p in p_without)),
        (f"sensor->command latency p99 {r} with the {shown} [ms]", on, off,
         "without; phases " + ", ".join(f"{p:.3f}" for p in p_with)),
        (f"view's cost to latency p99 {r}, with - without [ms]", on - off, noise,
         "the run's noise: spread of p99 between the phases without"),
        (f"CPU of session_view {r} [% of one core]", cpu, 100.0, "one core"),
    ]
    for name, value, limit, what in rows:
        ratio = value / limit if limit and limit == limit else float("nan")
        print(f"{name} | {value:.3f} | {limit:.3f} ({what}) | {ratio:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
