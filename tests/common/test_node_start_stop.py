"""gait_common.node_runtime start/stop: PI2AAN_RT_PRIORITY puts a node under SCHED_FIFO or refuses
clearly (never a silently best-effort "real-time" path); a draining stop handles what is queued."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from gait_common.config import ConfigError
from gait_common.node_runtime import RT_PRIORITY_ENV, apply_rt_priority


@pytest.mark.parametrize("text", ["", "0", "  ", "00"])
def test_unset_or_zero_keeps_the_default_scheduler(text):
    assert apply_rt_priority({RT_PRIORITY_ENV: text}) is None
    assert apply_rt_priority({}) is None


@pytest.mark.parametrize("text", ["high", "99", "-3", "1.5"])
def test_a_bad_priority_is_refused_naming_the_variable(text):
    with pytest.raises(ConfigError, match=rf"{RT_PRIORITY_ENV} = '{text}'.*1\.\.98"):
        apply_rt_priority({RT_PRIORITY_ENV: text})


def test_a_valid_priority_gives_sched_fifo_or_a_clear_refusal():
    """In a child process (the scheduler is per process): either SCHED_FIFO at that priority, or,
    where real-time scheduling is not allowed, a ConfigError saying how to allow it."""
    code = (
        "import os, sys\n"
        "from gait_common.config import ConfigError\n"
        "from gait_common.node_runtime import apply_rt_priority\n"
        "try:\n"
        "    p = apply_rt_priority({'PI2AAN_RT_PRIORITY': '5'})\n"
        "except ConfigError as e:\n"
        "    print('refused', e); sys.exit(0)\n"
        "print('fifo', p, os.sched_getscheduler(0) == os.SCHED_FIFO, os.sched_getparam(0).sched_priority)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, env=dict(os.environ))
    assert out.returncode == 0, out.stderr
    line = out.stdout.strip()
    assert line == "fifo 5 True 5" or (line.startswith("refused") and "ulimit -r" in line), line


@pytest.mark.slow
def test_a_node_started_with_the_variable_runs_under_sched_fifo(procs):
    """The real executable: phase_estimator with PI2AAN_RT_PRIORITY=7 is a SCHED_FIFO process (its
    DDS threads too), or, where that is not allowed, exits 2 naming the variable."""
    import time

    from rostest_utils import DDS_TIMEOUT

    proc = procs.start("phase_estimator", env={RT_PRIORITY_ENV: "7"})
    deadline = time.monotonic() + DDS_TIMEOUT
    policies: set[int] = set()
    prios: set[int] = set()
    threads: list[int] = []
    # The console script first runs the wheels' bootstrapper, which re-executes Python under the
    # same pid: wait until the node itself is up (its DDS threads exist) rather than look once.
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            threads = [int(t) for t in os.listdir(f"/proc/{proc.pid}/task")]
            policies = {os.sched_getscheduler(t) for t in threads}
            prios = {os.sched_getparam(t).sched_priority for t in threads}
        except (FileNotFoundError, ProcessLookupError):  # a thread ended between listing and asking
            continue
        if policies == {os.SCHED_FIFO} and len(threads) > 3:
            break
        time.sleep(0.1)
    if proc.poll() is not None:
        assert proc.returncode == 2 and RT_PRIORITY_ENV in procs.output(proc), procs.output(proc)
        return
    assert policies == {os.SCHED_FIFO} and len(threads) > 3, (policies, len(threads))
    assert prios == {7}, prios


def test_drain_runs_callbacks_until_quiet_or_the_limit(monkeypatch):
    """run_node's stop with drain_s: queued work is handled, then it returns once nothing has run
    for quiet_s; a stream that never stops is cut at the limit.

    On a clock of its own that only the fake executor advances (1 ms per callback run, the whole
    timeout when nothing is ready): with the wall clock, a test process descheduled for a few
    hundred ms on a loaded machine broke the upper bounds although drain was right."""
    import types

    from gait_common import node_runtime
    from gait_common.node_runtime import drain

    clock = types.SimpleNamespace(t=1000.0)
    monkeypatch.setattr(node_runtime, "time", types.SimpleNamespace(monotonic=lambda: clock.t))

    class Fake:
        def __init__(self, busy: int) -> None:
            self.busy, self.calls = busy, 0

        def spin_once(self, timeout_sec: float) -> None:
            self.calls += 1
            if self.calls > self.busy:
                clock.t += timeout_sec  # nothing ready: waits its whole timeout
            else:
                clock.t += 0.001  # a callback ran

    backlog = Fake(busy=200)
    t0 = clock.t
    drain(backlog, limit_s=5.0, quiet_s=0.1, poll_s=0.02)
    assert backlog.calls >= 200 and clock.t - t0 < 1.0
    assert backlog.calls <= 200 + 0.1 / 0.02 + 1  # and stops once quiet for quiet_s
    endless = Fake(busy=10**9)
    t0 = clock.t
    drain(endless, limit_s=0.3, quiet_s=0.1, poll_s=0.02)
    assert 0.3 <= clock.t - t0 < 0.6
