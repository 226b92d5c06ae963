"""pi2aan-study: simulated subjects through the protocol, recorded as bags and analysed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from insilico_study.study import SubjectJob, record_subject, run_study
from session_analysis.session_data import load_session

ROOT = Path(__file__).resolve().parents[2]
TINY = {"session_manager": {"short": dict(bsln_s=30.0, break_s=5.0, training_s=30.0, n_training=2,
                                          pt_delays_s=(5.0, 15.0), pt_s=10.0, ramp_s=5.0, bsln_window_s=20.0,
                                          pt_window_s=8.0)}}


def test_study_writes_analysable_bags_and_the_summary_contract(tmp_path):
    summary = run_study("pi2aan", 2, 7, tmp_path / "study", workers=2, config_dir=ROOT / "config",
                        overrides=TINY, figures=False, progress=False)
    on_disk = json.loads((tmp_path / "study" / "summary.json").read_text())
    assert on_disk["study"]["subjects"] == 2 and "timing" not in on_disk  # summary.json: results only
    timing = json.loads((tmp_path / "study" / "timing.json").read_text())
    assert timing["subjects_run"] == 2 and timing["speed_x_real_time"] > 0 and timing["engine"] == "local processes"
    assert [p["bag"] for p in on_disk["study"]["per_subject"]] == ["bags/subject_00", "bags/subject_01"]
    for label in ("BSLN", "T-1", "T-2", "PT-1", "PT-2"):
        assert np.isfinite(summary["sessions"][label]["rms_error_deg"]), label
    assert set(summary["intervention_on_time_pct"]) == {"T-1", "T-2"}
    assert all(len(v) == 10 for v in summary["g_centers_max_intervention"].values())
    # the BSLN error is the paper's J_init scale for the simulated population
    assert 1.0 < summary["sessions"]["BSLN"]["rms_error_deg"] < 4.0


def test_subject_bag_holds_the_closed_loop_learning_trajectory(tmp_path):
    """The study records exactly what the in-process loop learned (same seeds, same config)."""
    from insilico_study.closed_loop import ClosedLoop, load_closed_loop_config, subject_seed

    job = SubjectJob(str(tmp_path / "s0"), str(ROOT / "config"), "short", 3, 1, "pi2aan", TINY)
    record_subject(job)
    data = load_session(tmp_path / "s0")
    over = {**TINY, "pi2aan_learner": {"learner": "pi2aan"}, "orthosis_sim": {"subject_index": 1, "population_seed": 3}}
    loop = ClosedLoop(load_closed_loop_config(ROOT / "config", "short", 3 + 1, overrides=over),
                      seed=subject_seed(3, 1)).run()
    expect = [e.value[0] for e in loop.events if e.kind == "landscape"]
    got = [w for _, w, _ in data.landscapes]
    assert len(got) == len(expect) > 2
    assert max(float(np.max(np.abs(a - b))) for a, b in zip(got, expect)) == 0.0
    # every sample is in the bag once, and the block writes keep each MCAP file to its own time
    # range (the files do not overlap), as one write per sample would
    assert data.t.size == loop.samples and np.all(np.diff(data.t) > 0)
    import yaml

    files = yaml.safe_load((tmp_path / "s0" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["files"]
    spans = [(f["starting_time"]["nanoseconds_since_epoch"], f["starting_time"]["nanoseconds_since_epoch"]
              + f["duration"]["nanoseconds"]) for f in files]
    assert len(spans) >= 2 and all(a_end < b_start for (_, a_end), (b_start, _) in zip(spans, spans[1:])), spans


def test_existing_output_refused(tmp_path):
    (tmp_path / "bags" / "subject_00").mkdir(parents=True)
    with pytest.raises(FileExistsError, match="subject_00 exists"):
        run_study("none", 1, 1, tmp_path, workers=1, overrides=TINY, figures=False, progress=False)


def test_resume_runs_only_the_missing_subjects_and_gives_the_same_summary(tmp_path):
    kw = dict(config_dir=ROOT / "config", overrides=TINY, figures=False, progress=False)
    run_study("pi2aan", 3, 5, tmp_path, workers=1, **kw)
    first = (tmp_path / "summary.json").read_bytes()
    # an interrupted run: subject 1's analysis never written, subject 2's bag left half-written
    (tmp_path / "subjects" / "subject_01.json").unlink()
    import shutil

    shutil.rmtree(tmp_path / "bags" / "subject_02")
    (tmp_path / "bags" / ".subject_02.partial-1-abcd").mkdir()
    (tmp_path / "summary.json").unlink()
    with pytest.raises(FileExistsError, match="--resume"):
        run_study("pi2aan", 3, 5, tmp_path, workers=1, **kw)
    run_study("pi2aan", 3, 5, tmp_path, workers=1, resume=True, **kw)
    timing = json.loads((tmp_path / "timing.json").read_text())
    assert timing["subjects_run"] == 2 and timing["subjects_resumed"] == 1
    assert [p["subject"] for p in timing["per_subject"]] == [1, 2]
    assert (tmp_path / "summary.json").read_bytes() == first
    assert not list((tmp_path / "bags").glob(".*partial*"))
    # other settings into the same folder are refused, not mixed
    with pytest.raises(ValueError, match="other settings"):
        run_study("none", 3, 5, tmp_path, workers=1, resume=True, **kw)


def test_a_failing_subject_is_named_and_the_study_is_incomplete(tmp_path, monkeypatch, capsys):
    import insilico_study.study as study

    real = study.record_subject

    def flaky(job, report=None, bag=None):
        if job.subject_index == 1:
            raise FloatingPointError("the plant diverged")
        return real(job, report, bag)

    monkeypatch.setattr(study, "record_subject", flaky)
    with pytest.raises(study.StudyIncomplete, match="subject_01: FloatingPointError: the plant diverged"):
        run_study("none", 2, 1, tmp_path, workers=1, overrides=TINY, figures=False, progress=False)
    assert not (tmp_path / "summary.json").exists()
    assert (tmp_path / "subjects" / "subject_00.json").exists()  # the good subject is kept for --resume
    rc = study.run_command("pi2aan-study", lambda: run_study("none", 2, 1, tmp_path, workers=1, overrides=TINY,
                                                             figures=False, progress=False, resume=True))
    assert rc == 1
    assert "pi2aan-study: incomplete:" in capsys.readouterr().err


def test_comparison_table_has_every_learner_and_column(tmp_path):
    from insilico_study.compare import LEARNERS, compare_learners

    rows = compare_learners(1, 2, tmp_path, workers=1, config_dir=ROOT / "config", overrides=TINY,
                            learners=LEARNERS[:2] + LEARNERS[-1:], figures=False, progress=False)
    assert [r["learner"] for r in rows] == ["none", "fixed-stiff", "pi2aan"]
    none, stiff = rows[0], rows[1]
    assert none["mean_abs_tau_T_nm"] == 0.0 and none["mean_g2_T"] == 0.0   # no assistance: no torque
    assert stiff["mean_g2_T"] > 0.0
    csv = (tmp_path / "comparison.csv").read_text().splitlines()
    assert csv[0].startswith("learner,rms_BSLN_deg,rms_PT-1_deg") and len(csv) == 4
    assert "| pi2aan |" in (tmp_path / "comparison.md").read_text()
