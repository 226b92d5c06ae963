"""scripts/pi2_anatomy.py and scripts/pi2_null_walk.py: the recording changes nothing in the learner, the
worked values of its measures, and the property docs/study.md rests on: PI² fed errors that do not
depend on its exploration moves w by a zero-mean walk, which the clip of w at 0 (reading note 11)
turns into a rise."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import pi2_anatomy as anatomy  # noqa: E402
import pi2_null_walk as null  # noqa: E402

from insilico_study.closed_loop import load_closed_loop_config  # noqa: E402
from pi2aan_controller.learner import PI2AANLearner  # noqa: E402
from pi2aan_controller.pi2 import pi2_update  # noqa: E402


def _cfg():
    return load_closed_loop_config(ROOT / "config", "paper").learner


def test_the_recording_learner_gives_the_learners_own_outcomes_and_splits_its_steps():
    cfg = _cfg()
    plain, inner = PI2AANLearner(cfg, seed=3), PI2AANLearner(cfg, seed=3)
    rec = anatomy.RecordingLearner(inner, lambda: (0.0, "T-1"))
    plain.reset(), rec.reset()
    rng = np.random.default_rng(0)
    for _ in range(60):
        e = rng.uniform(0.0, 2.0, 10)
        a, b = plain.step(e, True), rec.step(e, True)
        np.testing.assert_array_equal(a.policy, b.policy)
        assert (a.J, a.mode, a.updated) == (b.J, b.mode, b.updated)
    assert len(rec.updates) == 12 and len(rec.strides) == 60  # 60 strides = 12 epochs of K + 1
    u = rec.updates[-1]
    np.testing.assert_array_equal(u["w"], np.clip(u["w0"] + u["dw"], 0.0, cfg.g_max))
    np.testing.assert_allclose(u["w0"] + u["dw"] + u["clip"], u["w"], atol=1e-15)
    # the gain-only step is (10)-(11) with r = λ_g g² of the applied gains
    lt, lg = cfg.lambda_intervention if u["mode"] == "intervention" else cfg.lambda_compliance
    es = np.array([s["e"] for s in rec.strides[-5:-1]])
    r_gain = inner.r_store - lt * es ** 2
    np.testing.assert_allclose(r_gain, lg * np.array([s["g_seg"] for s in rec.strides[-5:-1]]) ** 2, atol=1e-9)
    np.testing.assert_allclose(u["dw_gain"], pi2_update(u["w0"], inner.eps_store, r_gain, inner.psi, inner.R,
                                                         cfg.h, cfg.weighting))


def test_j_of_a_curve_is_the_dead_banded_rms_of_the_latter_half():
    err = np.zeros(anatomy.GRID)
    err[50:] = 2.5  # latter half 2.5 deg off: 1.5 deg beyond the 1-deg dead-band
    assert anatomy.j_of_curve(err, 1.0) == pytest.approx(1.5)
    err[:50] = 9.0  # the first half does not count
    assert anatomy.j_of_curve(err, 1.0) == pytest.approx(1.5)
    err[50:60] = 0.5  # inside the dead-band in one of five segments: √(4/5 · 1.5²)
    assert anatomy.j_of_curve(err, 1.0) == pytest.approx(1.5 * np.sqrt(0.8))


def test_the_chain_rates_are_the_shares_of_4_means_beyond_the_bounds():
    J = [[1.0] * 4 + [2.0] * 4 + [0.1] * 4 + [0.2] * 3]  # the last, incomplete block is left out
    r = anatomy.chain_rates(J, 0.5, 1.5)
    assert (r["blocks"], r["a"], r["b"], r["predicted_on_time"]) == (3.0, pytest.approx(1 / 3),
                                                                     pytest.approx(1 / 3), pytest.approx(50.0))


def _walks(clip: bool, start: float, reps: int = 100, updates: int = 40) -> np.ndarray:
    L = PI2AANLearner(_cfg(), seed=0)
    L.mode = "intervention"
    rng = np.random.default_rng(1)
    pool = rng.uniform(0.0, 3.0, (400, 10))  # errors that no roll-out's ε has any part in
    return np.array([null.null_walk(L, np.full(10, start), pool, updates, rng, clip)[-1] for _ in range(reps)])


def test_without_attributable_error_pi2_walks_w_with_zero_mean_and_the_clip_at_zero_makes_it_rise():
    start = 0.05  # about where compliance periods begin in the closed loop
    free = _walks(False, start) - start
    se = free.std(axis=0, ddof=1) / np.sqrt(free.shape[0])
    assert np.all(np.abs(free.mean(axis=0)) < 4 * se)  # no drift per kernel: the walk is unbiased
    assert np.all(free.std(axis=0) > 0.03)  # but it walks: after 40 updates its SD exceeds 0.03 /deg
    clipped = _walks(True, start).mean(axis=1)  # mean w of each walk
    assert clipped.mean() - start > 6 * clipped.std(ddof=1) / np.sqrt(clipped.size)  # rectified: w rises


def test_the_scripts_refuse_what_is_not_their_input(tmp_path, capsys):
    import findings_table
    import t4_subjects

    assert findings_table.main([f"seed1={tmp_path / 'none.json'}"]) == 2
    assert "expected NAME=SUMMARY" in capsys.readouterr().err
    assert findings_table.main([]) == 2
    assert anatomy.main(["report", str(tmp_path / "none.npz")]) == 2
    assert null.main([str(tmp_path / "none.npz")]) == 2
    assert t4_subjects.main([str(tmp_path / "none.npz")]) == 2
