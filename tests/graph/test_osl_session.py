"""./run_session.sh --plant osl end to end: the opensourceleg driver on its simulated actuator, every node a
process, the bag recorded and analysed like any session's, in a protocol shrunk to about two minutes."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow

#: the short profile's shape (BSLN, four T bouts, three PT bouts) at a fraction of its minutes
TINY = dict(bsln_s=20.0, break_s=3.0, training_s=20.0, n_training=4, pt_delays_s=[3.0, 16.0, 29.0], pt_s=10.0,
            ramp_s=3.0, bsln_window_s=10.0, training_window_frac=0.9, pt_window_s=5.0)


def test_a_session_on_the_opensourceleg_backend(tmp_path):
    cfg = tmp_path / "config"
    shutil.copytree(ROOT / "config", cfg)
    session = yaml.safe_load((cfg / "session.yaml").read_text())
    session["session_manager"]["ros__parameters"]["short"].update(TINY)
    (cfg / "session.yaml").write_text(yaml.safe_dump(session))
    out = tmp_path / "bag"
    r = subprocess.run([str(ROOT / "run_session.sh"), "--plant", "osl", "--config", str(cfg), "--out", str(out)],
                       capture_output=True, text=True, timeout=1200)
    text = r.stdout + r.stderr
    assert r.returncode == 0, text
    assert "started osl_orthosis_driver/osl_driver" in r.stdout and "board_emulator" not in r.stdout
    summary = json.loads((Path(f"{out}.results") / "summary.json").read_text())
    labels = set(summary["sessions"])
    assert {"BSLN", "T-1", "T-4", "PT-3"} <= labels, labels
    assert all(summary["sessions"][b]["strides"] > 0 for b in ("BSLN", "T-1", "PT-1")), summary["sessions"]
    # the driver's person walked the bouts and stood in the breaks, and the controller assisted in T bouts
    assert set(summary["intervention_on_time_pct"]) == {"T-1", "T-2", "T-3", "T-4"}
    log = (Path(f"{out}.logs") / "osl_driver.log").read_text()
    assert "heel strikes from the load cell" in log
