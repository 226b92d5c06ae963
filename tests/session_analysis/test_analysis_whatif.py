"""What-if re-learning: the learner is driven stride by stride over the recorded strides."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from rostest_utils import executable
from synthetic_session import SyntheticSession, write_session

from session_analysis.session_data import load_session
from session_analysis.strides import stride_segment_errors, target_for

pytest.importorskip("pi2aan_controller.learner")


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("wi") / "s"
    write_session(path, SyntheticSession())
    return path


def test_segment_errors_are_the_known_per_segment_rms(bag):
    """e(φ) = c(1 + 0.5 sin φ): the per-segment RMS of the sampled error, for N = 10 segments."""
    data = load_session(bag)
    b = data.plan.bout("T-2")
    starts, valid, errs = stride_segment_errors(data.t, data.theta, data.heel_strikes, target_for(data, b), b.start,
                                                b.end, 10)
    S = target_for(data, b).size
    phi = 2 * np.pi * np.arange(S) / S
    e = 1.2 * (1 + 0.5 * np.sin(phi))
    expect = np.sqrt((e**2).reshape(10, -1).mean(axis=1))
    assert valid.sum() >= 20 and (~valid).sum() >= 1  # the long strides are handed over as invalid
    assert np.allclose(errs[valid], expect, atol=1e-3)


def test_relearn_matches_driving_the_learner_by_hand(bag):
    from pi2aan_controller.config import PI2AANConfig
    from pi2aan_controller.learner import make_learner
    from session_analysis.whatif import relearn

    cfg = PI2AANConfig(K=2, M=2)
    data = load_session(bag)
    run = relearn(data, cfg, seed=3)
    learner = make_learner(cfg, 3)
    b = data.plan.bout("T-1")
    _, valid, errs = stride_segment_errors(data.t, data.theta, data.heel_strikes, target_for(data, b), b.start, b.end,
                                           cfg.N)
    learner.reset()
    gs = []
    for e, ok in zip(errs, valid):
        out = learner.step(e, bool(ok))
        if out.updated:
            gs.append(list(learner.g_centers()))
    assert np.allclose(np.array(run.g["T-1"]), np.array(gs))
    assert len(gs) > 0 and run.strides["T-1"] == int(valid.sum())


def test_whatif_cli_writes_the_comparison_and_says_what_it_cannot_know(bag, tmp_path):
    out = tmp_path / "wi"
    proc = subprocess.run([executable("pi2aan-whatif"), str(bag), "--out", str(out), "--set", "sigma=0.1",
                           "--set", "K=2,M=2"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    res = json.loads((out / "whatif.json").read_text())
    assert [r["name"] for r in res["runs"]] == ["as recorded", "sigma=0.1", "K=2, M=2"]
    assert "cannot know" in res["limits"] and "cannot know" in (out / "whatif.md").read_text()
    assert (out / "whatif.png").stat().st_size > 5000

def test_whatif_refuses_a_bad_variant_in_one_line(bag, tmp_path, capsys):
    from session_analysis.whatif import main

    assert main([str(bag), "--out", str(tmp_path / "wi"), "--set", "sigma=-1.0"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pi2aan-whatif: --set sigma=-1.0: ") and err.strip().count("\n") == 0, err
    # an unknown name: one line naming it (it was a Python TypeError), before the bag is read
    assert main([str(tmp_path / "no_bag"), "--out", str(tmp_path / "wi"), "--set", "bogus=1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pi2aan-whatif: --set bogus=1: unknown learner parameter 'bogus'; expected one of ")
    assert "sigma" in err and err.strip().count("\n") == 0, err
