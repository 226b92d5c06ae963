"""BatchClosedLoop: subject j of a batch equals its own ClosedLoop on every recorded quantity."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from insilico_study.batch_loop import BatchClosedLoop
from insilico_study.closed_loop import ClosedLoop, load_closed_loop_config

ROOT = Path(__file__).resolve().parents[2]
#: a protocol of the short profile's shape, shortened: BSLN, two T sessions, two PT (about 2 min)
TINY = {"session_manager": {"short": dict(bsln_s=30.0, break_s=5.0, training_s=30.0, n_training=2,
                                          pt_delays_s=(5.0, 15.0), pt_s=10.0, ramp_s=5.0, bsln_window_s=20.0,
                                          pt_window_s=8.0)}}
#: per sample: the sensors, the phase estimate, the command (what a bag records, and what makes it)
FIELDS = ("angle", "velocity", "torque", "phi", "stride", "valid", "tau", "g", "theta_d", "true_angle")


def configs(learner: str, seed: int, n: int, extra: dict | None = None):
    """The study's configuration of subjects 0..n-1 (study.job_config's overrides and seeds)."""
    out = []
    for i in range(n):
        over = {**TINY, **(extra or {})}
        over = {k: dict(v) for k, v in over.items()}
        over.setdefault("pi2aan_learner", {})["learner"] = learner
        over.setdefault("orthosis_sim", {}).update(subject_index=i, population_seed=seed)
        out.append(load_closed_loop_config(ROOT / "config", "short", seed + i, overrides=over))
    return out, [seed * 1000 + i for i in range(n)]


def per_subject(cfg, seed, until=None):
    rec = {f: [] for f in FIELDS}

    def on_sample(k, s, ps, cmd, bout):
        for f, v in zip(FIELDS, (s.angle_rad, s.velocity_rad_s, s.torque_nm, ps.phi, ps.stride_index,
                                 ps.last_stride_valid, cmd.tau_nm, cmd.g, cmd.theta_d_rad, s.true_angle_rad)):
            rec[f].append(v)

    loop = ClosedLoop(cfg, seed=seed, on_sample=on_sample).run(until)
    return {f: np.array(v) for f, v in rec.items()}, loop


def batched(cfgs, seeds, until=None):
    rec = {f: [] for f in FIELDS}

    def on_sample(k, t, s, ps, cmd, bout):
        for f, v in zip(FIELDS, (s.angle_rad, s.velocity_rad_s, s.torque_nm, ps.phi, ps.stride_index,
                                 ps.last_stride_valid, cmd.tau_nm, cmd.g, cmd.theta_d_rad, s.true_angle_rad)):
            rec[f].append(np.array(v))

    loop = BatchClosedLoop(cfgs, seeds, on_sample=on_sample).run(until)
    return {f: np.stack(v, axis=1) for f, v in rec.items()}, loop


def assert_same(cfgs, seeds, until=None, learns=True):
    """Every per-sample quantity and every learning event of every subject, to 1e-9 (the discrete
    ones exactly); returns how many values were not bit-identical."""
    rec, batch = batched(cfgs, seeds, until)
    differ = 0
    for j, (cfg, seed) in enumerate(zip(cfgs, seeds)):
        ref, loop = per_subject(cfg, seed, until)
        assert batch.samples == loop.samples
        for f in FIELDS:
            a, b = rec[f][j], ref[f]
            assert a.shape == b.shape, (j, f)
            if f in ("stride", "valid"):
                assert np.array_equal(a, b), (j, f)
            else:
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-9, err_msg=f"subject {j}: {f}")
                differ += int(np.sum(a != b))
        ev, ref_ev = batch.events[j], loop.events
        assert [(e.t, e.kind, e.stride) for e in ev] == [(e.t, e.kind, e.stride) for e in ref_ev], j
        for e, r in zip(ev, ref_ev):
            if e.kind == "mode":
                assert e.value == r.value
            else:
                values = e.value if isinstance(e.value, tuple) else (e.value,)  # (w, g) of a landscape, or J
                for x, y in zip(values, r.value if isinstance(r.value, tuple) else (r.value,), strict=True):
                    np.testing.assert_allclose(np.asarray(x, float), np.asarray(y, float), rtol=0, atol=1e-9)
        if learns:
            assert any(e.kind == "J" for e in ev), "the protocol is long enough for the learner to update"
        np.testing.assert_allclose(batch.sim.sims[j].learner.learned_deg, loop.sim.learner.learned_deg, rtol=0,
                                   atol=1e-9)  # what the person learned
    return differ


def numpy_is_libm() -> bool:
    """Do numpy's sin, cos, exp and expm1 give libm's bits here? (Not on every CPU: SIMD kernels.)"""
    x = np.random.default_rng(0).uniform(-10.0, 10.0, 20000)
    return all(np.array_equal(getattr(np, f)(x), [getattr(math, f)(v) for v in x.tolist()])
               for f in ("sin", "cos", "exp", "expm1"))


@pytest.mark.parametrize("n, seed", [(1, 3), (3, 11)])
def test_batch_equals_per_subject_loops_pi2aan(n, seed):
    cfgs, seeds = configs("pi2aan", seed, n)
    differ = assert_same(cfgs, seeds)  # ≤ 1e-9 everywhere, asserted inside
    if numpy_is_libm():
        assert differ == 0, "bit-identical where numpy's transcendental functions are libm's"


#: into T-1 far enough for several updates of every learner (BSLN 30 s, break 5 s, T-1 from 35 s)
UNTIL = 52.0


@pytest.mark.parametrize("learner", ["stride_level", "ilc", "fixed", "none"])
def test_batch_equals_per_subject_loops_every_learner(learner):
    cfgs, seeds = configs(learner, 5, 2)
    differ = assert_same(cfgs, seeds, UNTIL, learns=learner in ("stride_level",))
    if numpy_is_libm():
        assert differ == 0


@pytest.mark.parametrize("section, values", [
    ("phase_estimator", {"phase_source": "oscillator"}),
    ("phase_estimator", {"phase_source": "heel_strike"}),
    ("pi2aan_learner", {"segment_cost_frame": "real_time", "epoch_cost_frame": "real_time", "cost_error": "raw"}),
    ("pi2aan_learner", {"epoch_cost_frame": "real_time"}),
    ("orthosis_sim", {"teaching_frame": "true_phase"}),
    ("impedance_controller", {"kernel_distance": "circular", "field": "enhance"}),
])
def test_batch_equals_per_subject_loops_every_reading(section, values):
    extra = {section: values}
    if "kernel_distance" in values:  # the learner and the field must share it
        extra["pi2aan_learner"] = {"kernel_distance": values["kernel_distance"]}
    cfgs, seeds = configs("pi2aan", 9, 2, extra)
    differ = assert_same(cfgs, seeds, UNTIL)
    if numpy_is_libm():
        assert differ == 0


def test_batch_refuses_subjects_of_different_configurations():
    a, _ = configs("pi2aan", 1, 1)
    b, _ = configs("pi2aan", 1, 1, {"phase_estimator": {"phase_source": "oscillator"}})
    with pytest.raises(ValueError, match="subject 1's phase configuration differs"):
        BatchClosedLoop([a[0], b[0]], [1, 2])
