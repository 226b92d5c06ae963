#!/usr/bin/env python3
"""Analysis seconds per hour of recorded session, next to rosbags' raw read rate of the same bag.

Writes a synthetic session (synthetic_session) with 7 streams at 400 Hz (a realistic
bag: joint states plus six other per-sample topics), then times
  1. rosbags' Reader iterating every raw message of the bag (the floor any analysis pays),
  2. rosbags' Reader + typestore deserialising the joint states (what a naive analysis does),
  3. load_session + analyse_session (this package's analysis, no figures),
  4. the whole CLI path analyse() with figures.
Prints `figure | value | limit | ratio`; the limit of the analysis is 60 s per hour of session
(a session of the paper's protocol, ~71 min, analysed in about a minute).

usage: .venv/bin/python bench/bench_analysis.py [--minutes 10] [--keep DIR]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

from gait_common.contract import JOINT_STATES_TOPIC


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=10.0, help="length of the synthetic session (default 10)")
    ap.add_argument("--streams", type=int, default=7, help="streams at 400 Hz (default 7)")
    ap.add_argument("--keep", type=Path, default=None, help="write the bag here and keep it")
    args = ap.parse_args()

    from rosbags.rosbag2 import Reader

    from session_analysis.session_data import load_session
    from session_analysis.statistics import analyse_session
    from session_analysis.summary import analyse
    from session_bag.layout import typestore
    from training_session.protocol import ProfileConfig
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from synthetic_session import SyntheticSession, write_session

    total = args.minutes * 60.0
    # the paper's proportions (BSLN 5, breaks 1, T 10, PT 2 min; PT 1/10/20 min after T-4), scaled
    paper_total = 300 + 4 * (60 + 600) + 1200 + 120
    k = total / paper_total
    prof = ProfileConfig(bsln_s=300 * k, break_s=60 * k, training_s=600 * k, n_training=4,
                         pt_delays_s=(60 * k, 600 * k, 1200 * k), pt_s=120 * k, ramp_s=30 * k,
                         bsln_window_s=60 * k, training_window_frac=0.9, pt_window_s=60 * k)
    cfg = SyntheticSession(profile=prof, extra_streams=max(0, args.streams - 1))
    tmp = Path(tempfile.mkdtemp(prefix="bench-analysis-"))
    bag = args.keep if args.keep is not None else tmp / "session"
    if bag.exists():
        shutil.rmtree(bag)
    t = time.perf_counter()
    write_session(bag, cfg, split_seconds=10.0)
    t_write = time.perf_counter() - t

    with Reader(bag) as r:
        n_msgs = r.message_count
        hours = (r.end_time - r.start_time) / 3.6e12
        t = time.perf_counter()
        n = sum(1 for _ in r.messages())
        t_raw = time.perf_counter() - t
        assert n == n_msgs
        store = typestore()
        conns = [c for c in r.connections if c.topic == JOINT_STATES_TOPIC]
        t = time.perf_counter()
        for c, _, data in r.messages(connections=conns):
            store.deserialize_cdr(data, c.msgtype)
        t_deser = time.perf_counter() - t

    t = time.perf_counter()
    analyse_session(load_session(bag))
    t_core = time.perf_counter() - t
    t = time.perf_counter()
    analyse([bag], tmp / "out", figures=True)
    t_cli = time.perf_counter() - t
    size_mb = sum(p.stat().st_size for p in bag.glob("*.mcap")) / 1e6
    if args.keep is None:
        shutil.rmtree(tmp)

    per_h = lambda s: s / hours  # noqa: E731
    limit = 60.0
    print(f"# synthetic session: {hours * 60:.1f} min, {n_msgs} messages ({args.streams} streams at 400 Hz), "
          f"{size_mb:.1f} MB of MCAP (zstd), written in {t_write:.1f} s")
    print("figure | value | limit | ratio")
    print(f"rosbags raw read, every message [s per hour of session] | {per_h(t_raw):.2f} | - | -")
    print(f"rosbags raw read rate [messages/s] | {n_msgs / t_raw:.0f} | - | -")
    print(f"rosbags read + deserialise joint states [s per hour] | {per_h(t_deser):.2f} | - | -")
    print(f"analysis (load_session + analyse_session) [s per hour] | {per_h(t_core):.2f} | {limit:.0f} "
          f"| {per_h(t_core) / limit:.3f}")
    print(f"analysis / rosbags raw read of the same bag | {t_core / t_raw:.2f} | - | -")
    print(f"analyse() with figures, report, summary.json [s per hour] | {per_h(t_cli):.2f} | {limit:.0f} "
          f"| {per_h(t_cli) / limit:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
