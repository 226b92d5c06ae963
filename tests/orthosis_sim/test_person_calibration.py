"""The simulated person's stride-to-stride variability, measured as the reference data were.

docs/person_model.md, "Calibration". The measure itself is tested in test_gait_statistics.py; the
acceptance criteria from the real recording are in test_person_fidelity.py. Here: the walk that the
calibration measures, and the population's spread around the real subject.
"""

from __future__ import annotations

import numpy as np
import pytest

from orthosis_sim.calibration import SETTLE_S, measure_variability, walk_unassisted
from orthosis_sim.human import Subject
from orthosis_sim.population import Population


def test_the_unassisted_walk_is_what_the_lab_records():
    t, th, phase, hs = walk_unassisted(Subject.default(), seconds=20.0, seed=1)
    assert t[0] >= SETTLE_S and np.all(np.diff(t) > 0) and th.shape == t.shape == phase.shape
    assert np.all(hs >= SETTLE_S) and 12 <= hs.size <= 15  # 15 s of 1.1-s strides
    # a detected heel strike lies just after a true one (foot-switch latency 10 ± 5 ms)
    wraps = t[1:][np.diff(phase) < -np.pi]
    assert np.all(np.min(np.abs(hs[:, None] - wraps[None, :]), axis=1) < 0.04)


def test_the_default_subject_varies_as_people_do():
    v = measure_variability(Subject.default(), seconds=120.0, seed=1)
    assert v.strides > 90
    assert 0.7 <= v.sd_cycle_deg <= 2.0, v       # real subject 0.90–1.02 deg; literature 1–2 deg
    assert 0.7 <= v.sd_latter_half_deg <= 2.0, v
    assert 0.5 <= v.stride_time_cv_pct <= 3.0, v  # treadmill stride-time CV 1–3 %; the real subject 0.93 %


@pytest.mark.slow
def test_a_population_spans_the_published_range():
    sds = [measure_variability(s, seconds=60.0, seed=1).sd_cycle_deg for s in Population(10, seed=1)]
    assert all(0.4 <= x <= 2.5 for x in sds), sds
    assert min(sds) < 0.9 < max(sds)  # the population straddles the real subject, not one value


def test_a_non_learner_is_the_same_subject_with_every_learning_rate_zero():
    a, b = Population(3, seed=4)[2], Population(3, seed=4, kind="non-learner")[2]
    assert (b.b_fast, b.b_slow, b.knowledge_rate) == (0.0, 0.0, 0.0)
    assert a.with_(name=b.name, b_fast=0.0, b_slow=0.0, knowledge_rate=0.0) == b
    with pytest.raises(ValueError, match="kind = 'slow'"):
        Population(3, kind="slow")
