#!/usr/bin/env python3
"""CPU of every node during a lock-step session of ./run_session.sh (issue 29: "session_manager
takes 44 % of a core during a lock-step session, more than the simulator").

Starts ``./run_session.sh --profile P --mode lockstep`` in a folder of its own and reads, every
``--every`` seconds, the CPU seconds (utime + stime, /proc/<pid>/stat) of each process the script
started, by executable name. A node's figure is its CPU seconds over the span in which the
simulator ran (its first to its last reading), as % of one core; the simulator is the comparison
in the same run. What a process used after the last reading (at most ``--every`` s) is not
counted. ``--checkout DIR`` runs another checkout's ./run_session.sh (with its own .venv), so
that two versions can be measured side by side under the same load. The session gets a ROS
domain of its own (200 + pid % 30: neither the tests' 10-99 nor run_session.sh's 100-199).

Prints `figure | value | limit | ratio`.

    .venv/bin/python bench/bench_session_cpu.py [--profile short] [--every 0.25] [--checkout DIR]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NODES = ("orthosis_sim_node", "phase_estimator", "impedance_controller", "pi2aan_learner", "session_manager",
         "session_recorder")
TICK = os.sysconf("SC_CLK_TCK")


def descendants(pid: int) -> list[int]:
    """Every live process below ``pid`` (from /proc/*/stat's parent field)."""
    parent: dict[int, int] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                parent[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        out += kids
        todo += kids
    return out


def reading(pid: int) -> tuple[str, float] | None:
    """(the node this process runs, its CPU seconds), or None if it runs none of NODES or is gone."""
    try:
        cmd = (Path(f"/proc/{pid}/cmdline").read_bytes()).split(b"\0")
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    names = [Path(c.decode(errors="replace")).name for c in cmd[:3]]
    node = next((n for n in NODES if n in names), None)
    return None if node is None else (node, (int(fields[11]) + int(fields[12])) / TICK)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--profile", default="short", choices=("short", "paper"))
    ap.add_argument("--every", type=float, default=0.25)
    ap.add_argument("--checkout", type=Path, default=ROOT, help="the checkout whose run_session.sh runs")
    a = ap.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=str(200 + os.getpid() % 30))
    with tempfile.TemporaryDirectory(prefix="bench-session-cpu-") as tmp:
        script = subprocess.Popen([str(a.checkout / "run_session.sh"), "--profile", a.profile, "--mode", "lockstep",
                                   "--out", str(Path(tmp) / "s")], cwd=a.checkout, env=env, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.PIPE, text=True)
        first: dict[str, tuple[float, float]] = {}
        last: dict[str, tuple[float, float]] = {}
        while script.poll() is None:
            now = time.monotonic()
            for pid in descendants(script.pid):
                r = reading(pid)
                if r is not None:
                    first.setdefault(r[0], (now, r[1]))
                    last[r[0]] = (now, r[1])
            time.sleep(a.every)
        err = script.stderr.read() if script.stderr else ""
        if script.returncode != 0:
            sys.exit(f"bench_session_cpu: run_session.sh exited {script.returncode}: {err.strip()[-400:]}")
    if "orthosis_sim_node" not in first:
        sys.exit("bench_session_cpu: never saw orthosis_sim_node running")
    t0, t1 = first["orthosis_sim_node"][0], last["orthosis_sim_node"][0]
    span = t1 - t0
    print("figure | value | limit | ratio")
    sim_cpu = last["orthosis_sim_node"][1] - first["orthosis_sim_node"][1]
    for node in NODES:
        if node not in last:
            continue
        cpu = last[node][1] - first[node][1]
        print(f"CPU of {node}, lock-step {a.profile} session [% of one core] | {100 * cpu / span:.1f} | "
              f"{100 * sim_cpu / span:.1f} (orthosis_sim_node, same run) | {cpu / sim_cpu:.2f}")
    print(f"lock-step {a.profile} session of {a.checkout}, span measured [wall s] | {span:.1f} | — | —")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
