"""batch_study.job_configs / subject_config: the files read once give each subject's job_config."""

from __future__ import annotations

from pathlib import Path

from insilico_study.batch_study import job_configs, subject_config
from insilico_study.closed_loop import load_closed_loop_config
from insilico_study.study import SubjectJob, job_config

ROOT = Path(__file__).resolve().parents[2]
CONFIG = str(ROOT / "config")


def jobs(learner: str, seed: int, n: int, overrides=None) -> list[SubjectJob]:
    return [SubjectJob(f"/nowhere/bags/subject_{i:02d}", CONFIG, "short", seed, i, learner, overrides)
            for i in range(n)]


def same(a, b) -> bool:
    """Equal, field by field, and of the same types (a 3 is not a 3.0)."""
    return a == b and repr(a) == repr(b)


def test_job_configs_equal_job_config_for_every_subject():
    over = {"phase_estimator": {"phase_source": "oscillator"}, "session_manager": {"short": {"bsln_s": 30.0}}}
    js = jobs("stride_level", 4, 3) + jobs("pi2aan", 7, 3, over) + jobs("pi2aan", 4, 2)
    for got, job in zip(job_configs(js), js, strict=True):
        want = job_config(job)
        assert same(got, want), job
        assert got.sim.subject_index == job.subject_index and got.learner.seed == job.seed + job.subject_index


def test_a_learner_seed_in_the_overrides_is_read_as_job_config_reads_it():
    js = jobs("pi2aan", 2, 3, {"pi2aan_learner": {"seed": 99}})
    cfgs = job_configs(js)
    assert [c.learner.seed for c in cfgs] == [job_config(j).learner.seed for j in js] == [99, 99, 99]


def test_subject_config_equals_loading_the_files_for_that_subject():
    base = load_closed_loop_config(CONFIG, "short", 5, overrides={"orthosis_sim": {"subject_index": 0,
                                                                                 "population_seed": 5}})
    for i in (1, 6):
        want = load_closed_loop_config(CONFIG, "short", 5 + i, overrides={"orthosis_sim": {"subject_index": i,
                                                                                          "population_seed": 5}})
        assert same(subject_config(base, 5, i, 5 + i), want)
