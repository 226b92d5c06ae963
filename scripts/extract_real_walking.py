"""Extract the real treadmill walking kept in data/real_walking/ from gaitalytics 0.2.2's test trial.

Why: the person model and the phase estimator are accepted against real walking (docs/person_model.md),
and tests must not need the network. This script is how the kept table was made; rerun it to check.

    pip download --no-deps --no-binary :all: gaitalytics==0.2.2 && tar xzf gaitalytics-0.2.2.tar.gz
    pip install c3d==0.6.0
    python scripts/extract_real_walking.py gaitalytics-0.2.2/tests/treadmill_events.c3d data/real_walking
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import c3d
import numpy as np


def read_trial(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray], list[tuple[str, str, float]]]:
    """Sample times [s], the sagittal ankle angles [deg, dorsiflexion +] per side, the gait events."""
    with path.open("rb") as fh:
        reader = c3d.Reader(fh)
        labels = [label.strip() for label in reader.point_labels]
        rate = float(reader.point_rate)
        first = int(reader.header.first_frame)
        group = reader.get("EVENT")
        contexts = [s.strip() for s in group.get("CONTEXTS").string_array]
        names = [s.strip() for s in group.get("LABELS").string_array]
        times = group.get("TIMES").float_array[:, 1]
        frames = [points[:, 0].copy() for _, points, _ in reader.read_frames()]
    x = np.asarray(frames)
    t = (first - 1 + np.arange(len(x))) / rate  # c3d event times count from frame 1 at t = 0
    # Plug-in-Gait's ankle angle, component X: dorsiflexion positive, degrees.
    ankle = {side: x[:, labels.index(f"{side[0].upper()}AnkleAngles")] for side in ("left", "right")}
    events = sorted(((c.lower(), n.lower().replace(" ", "_"), float(s)) for c, n, s in zip(contexts, names, times)),
                    key=lambda e: e[2])
    return t, ankle, events


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("c3d", type=Path)
    parser.add_argument("out", type=Path)
    args = parser.parse_args()
    t, ankle, events = read_trial(args.c3d)
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / "gaitalytics_treadmill_ankle.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", "left_ankle_deg", "right_ankle_deg"])
        for row in zip(t, ankle["left"], ankle["right"]):
            w.writerow([f"{row[0]:.2f}", f"{row[1]:.4f}", f"{row[2]:.4f}"])
    with (args.out / "gaitalytics_treadmill_events.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["side", "event", "t_s"])
        for side, name, s in events:
            w.writerow([side, name, f"{s:.3f}"])


if __name__ == "__main__":
    main()
