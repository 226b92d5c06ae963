"""Acceptance criteria of the simulated person, fixed from the real recording before the model changed.

Issue 26: the person's stride-to-stride variability had the right size and the wrong structure, and
the phase estimator that is fine on real walking was not on the simulated person. These tests take
their bounds from data/real_walking (gaitalytics 0.2.2, one treadmill subject, 10 strides a side),
never from a controller outcome (docs/person_model.md, "Fidelity").

(a) Statistics: each gait-lab statistic of orthosis_sim.gait_statistics, measured on 120 s of the
    simulated person walking unassisted (orthosis_sim.calibration, foot-switch heel strikes), must lie
    in the real recording's band: per statistic, the union over the two sides of the 95 % percentile
    bootstrap interval over strides (2000 resamples), widened to include the side's own estimate
    (tests/person_fidelity.acceptance_bands says more, including the one exception, where the SD peaks).
    The default person is judged on every statistic but the mean stride time (cadence is a
    between-subject parameter: the population draws it, and the real subject walked at its own speed).
    Population subjects differ from the default by design in size (ROM, SD, CV are drawn); they are
    judged on the scale-free structure: where the SD peaks and the harmonic shares.
(b) Estimator agreement: the project's estimator (config/gait_phase.yaml, oscillator and heel-strike
    timing phase sources) scores an RMS phase error on the simulated person's open-loop walking within
    ±25 % of its mean score on the two sides of the looped real strides. Both are scored from the 21st
    stride on with heel strikes at the true stride starts.
"""

from __future__ import annotations

import pytest
from person_fidelity import (
    SIDES,
    STRUCTURE,
    acceptance_bands,
    phase_rms_real,
    phase_rms_simulated,
    real_statistics,
)

from orthosis_sim.calibration import measure_variability
from orthosis_sim.human import Subject
from orthosis_sim.population import Population

#: statistics the default person is judged on: all but the cadence
DEFAULT_JUDGED = tuple(k for k in acceptance_bands() if k != "stride_time_s")


def _outside(stats: dict[str, float], names) -> list[str]:
    bands = acceptance_bands()
    return [f"{k} = {stats[k]:.3f} not in [{bands[k][0]:.3f}, {bands[k][1]:.3f}]"
            for k in names if not bands[k][0] <= stats[k] <= bands[k][1]]


def test_the_bands_contain_both_real_sides():
    """The criteria are the data's: each side's own estimate lies in every band it contributes to."""
    bands = acceptance_bands()
    for side in SIDES:
        s = real_statistics(side).as_dict()
        assert not [k for k, (lo, hi) in bands.items() if not lo <= s[k] <= hi], side


@pytest.mark.parametrize("seed", [1, 2])
def test_the_default_person_varies_as_the_real_subject(seed):
    stats = measure_variability(Subject.default(), seconds=120.0, seed=seed).as_dict()
    bad = _outside(stats, DEFAULT_JUDGED)
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("index", [0, 1, 2])
def test_population_subjects_have_the_real_structure(index):
    stats = measure_variability(Population(3, seed=1)[index], seconds=120.0, seed=1).as_dict()
    bad = _outside(stats, STRUCTURE)
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("phase_source", ["oscillator", "heel_strike"])
@pytest.mark.parametrize("seed", [1, 2])
def test_the_estimator_scores_the_same_on_simulated_and_real_walking(phase_source, seed):
    real = sum(phase_rms_real(side, phase_source) for side in SIDES) / len(SIDES)
    sim = phase_rms_simulated(Subject.default(), phase_source, seed=seed)
    assert 0.75 * real <= sim <= 1.25 * real, f"{phase_source}: simulated {sim:.2f} % vs real {real:.2f} % RMS"
