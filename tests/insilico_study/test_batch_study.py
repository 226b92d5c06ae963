"""--record strides through the engine: pi2aan-compare, -reproduce and -sweep in batches give the tables
of --record full; --resume keeps complete stride records (checked) and batches only the missing subjects."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from gait_common.config import ConfigError
from insilico_study.batch_study import batch_size_for, make_batches
from insilico_study.engine import EngineSpec, make_engine
from insilico_study.study import run_study

sys.path.insert(0, str(Path(__file__).parent))
from test_batch_loop import ROOT, TINY  # noqa: E402

KW = dict(config_dir=ROOT / "config", progress=False)


def test_compare_in_batches_gives_the_table_of_full_records(tmp_path):
    from insilico_study.compare import LEARNERS, compare_learners

    learners = LEARNERS[1:2] + LEARNERS[-1:]  # fixed-stiff, pi2aan
    rows = {}
    for record in ("full", "strides"):
        with make_engine(EngineSpec(workers=1)) as eng:
            rows[record] = compare_learners(2, 3, tmp_path / record, overrides=TINY, learners=learners, figures=False,
                                            engine=eng, record=record, **KW)
    assert [r["learner"] for r in rows["strides"]] == ["fixed-stiff", "pi2aan"]
    assert rows["strides"][0]["mean_g2_T"] > 0.0
    assert (tmp_path / "strides" / "pi2aan" / "strides" / "subject_01.npz").is_file()
    assert not (tmp_path / "strides" / "pi2aan" / "bags" / "subject_01").exists()
    for name in ("comparison.csv", "comparison.md"):
        assert (tmp_path / "strides" / name).read_text() == (tmp_path / "full" / name).read_text()


def test_reproduce_in_batches_gives_the_findings_of_full_records(tmp_path):
    from insilico_study.reproduce import READINGS, reproduce

    for record in ("full", "strides"):
        reproduce(1, 2, tmp_path / record, "short", workers=1, readings=READINGS[:1], variations=(), base=TINY,
                  record=record, figures=False, **KW)
    full = json.loads((tmp_path / "full" / "reproduction.json").read_text())
    assert [r["folder"] for r in full] == ["reading_1", "non_learner"]
    assert full[0]["overrides"]["session_manager"] == json.loads(json.dumps(TINY["session_manager"]))  # the base
    for name in ("reproduction.json", "reproduction.md"):
        assert (tmp_path / "strides" / name).read_text() == (tmp_path / "full" / name).read_text()
    assert [p.name for p in (tmp_path / "strides" / "non_learner" / "strides").iterdir()] == ["subject_00.npz"]


def test_sweep_in_batches_gives_the_table_of_full_records(tmp_path):
    from insilico_study.sweep import parse_vary, run_sweep

    vary = [parse_vary("pi2aan_learner.sigma=0.02,0.05")]
    for record in ("full", "strides"):
        with make_engine(EngineSpec(workers=1)) as eng:
            run_sweep(vary, 2, 4, tmp_path / record, engine=eng, base=TINY, record=record, **KW)
    assert (tmp_path / "strides" / "sweep.csv").read_text() == (tmp_path / "full" / "sweep.csv").read_text()
    assert (tmp_path / "strides" / "points" / "p001" / "strides" / "subject_01.npz").is_file()


def test_batches_never_span_studies_and_fit_the_memory():
    from insilico_study.study import StudyRun, SubjectJob

    def study(name: str, n: int) -> StudyRun:
        jobs = [SubjectJob(f"/o/{name}/bags/subject_{i:02d}", "c", "short", 1, i, "pi2aan") for i in range(n)]
        return StudyRun(Path("/o") / name, "pi2aan", 1, "short", jobs, {}, 10.0)

    batches = make_batches([study("p000", 3), study("p001", 2)], 2)
    assert {k: [j.name for j in b.jobs] for k, (_, b) in batches.items()} == {
        "0/batch_0000": ["subject_00", "subject_01"], "0/batch_0001": ["subject_02"],
        "1/batch_0000": ["subject_00", "subject_01"]}
    assert batch_size_for(1000, 2) == 250 and batch_size_for(10, 4) == 3 and batch_size_for(10, 4, 7) == 7
    assert batch_size_for(1000, 2, memory_bytes=100 * 2**20) == 25  # half of 100 MiB, 2 MiB a subject


def test_resume_with_stride_records_batches_only_the_missing_subjects(tmp_path):
    kw = dict(overrides=TINY, figures=False, record="strides", **KW)
    with make_engine(EngineSpec(workers=1)) as eng:
        run_study("pi2aan", 3, 5, tmp_path, engine=eng, batch_size=2, **kw)
        first = (tmp_path / "summary.json").read_bytes()
        # an interrupted run: subject 1's result never written, subject 2's record left half-written
        (tmp_path / "subjects" / "subject_01.json").unlink()
        (tmp_path / "strides" / "subject_02.npz").rename(tmp_path / "strides" / ".subject_02.partial-1-ab.npz")
        (tmp_path / "summary.json").unlink()
        with pytest.raises(FileExistsError, match="subject_00.npz exists"):
            run_study("pi2aan", 3, 5, tmp_path, engine=eng, **kw)
        run_study("pi2aan", 3, 5, tmp_path, engine=eng, resume=True, **kw)
        timing = json.loads((tmp_path / "timing.json").read_text())
        assert timing["subjects_run"] == 2 and timing["subjects_resumed"] == 1
        assert [p["subject"] for p in timing["per_subject"]] == [1, 2]
        assert (tmp_path / "summary.json").read_bytes() == first
        assert not list((tmp_path / "strides").glob(".*partial*"))
        # a damaged record, and a resume with the other --record, are refused (not re-run, not deleted)
        with pytest.raises(ConfigError, match="made with --record strides, not --record full"):
            run_study("pi2aan", 3, 5, tmp_path, engine=eng, resume=True, overrides=TINY, figures=False, **KW)
        npz = tmp_path / "strides" / "subject_00.npz"
        data = bytearray(npz.read_bytes())
        data[len(data) // 2] ^= 0xFF  # one byte of the arrays changed
        npz.write_bytes(bytes(data))
        with pytest.raises(ConfigError, match=r"subject_00.npz: damaged \(its SHA-256"):
            run_study("pi2aan", 3, 5, tmp_path, engine=eng, resume=True, **kw)
    assert npz.is_file() and (tmp_path / "subjects" / "subject_00.json").is_file()


def test_a_failing_batch_names_its_subjects_and_resume_finishes_it(tmp_path, monkeypatch, capsys):
    import insilico_study.batch_study as batch_study
    from insilico_study.study import StudyIncomplete, run_command

    real = batch_study.job_config

    def flaky(job):
        if job.subject_index == 1:
            raise FloatingPointError("the plant diverged")
        return real(job)

    kw = dict(overrides=TINY, figures=False, record="strides", batch_size=1, **KW)
    monkeypatch.setattr(batch_study, "job_config", flaky)
    with make_engine(EngineSpec(workers=1)) as eng:
        with pytest.raises(StudyIncomplete, match="subject_01: FloatingPointError: the plant diverged"):
            run_study("none", 2, 1, tmp_path, engine=eng, **kw)
        assert "batch_0001 (subject_01) failed" in capsys.readouterr().err
        assert not (tmp_path / "summary.json").exists()
        assert (tmp_path / "subjects" / "subject_00.json").exists()  # the good batch is kept for --resume
        rc = run_command("pi2aan-study", lambda: run_study("none", 2, 1, tmp_path, engine=eng, resume=True, **kw))
        assert rc == 1 and "pi2aan-study: incomplete:" in capsys.readouterr().err
        monkeypatch.setattr(batch_study, "job_config", real)
        run_study("none", 2, 1, tmp_path, engine=eng, resume=True, **kw)
    timing = json.loads((tmp_path / "timing.json").read_text())
    assert timing["subjects_run"] == 1 and timing["subjects_resumed"] == 1


@pytest.mark.parametrize("prog", ["study", "compare", "reproduce", "sweep"])
def test_batch_size_goes_with_record_strides(tmp_path, capsys, prog):
    import importlib

    mod = importlib.import_module(f"insilico_study.{prog}")
    entry = getattr(mod, "compare_main" if prog == "compare" else "main")
    with pytest.raises(SystemExit) as exc:
        entry(["--batch-size", "4", "--out", str(tmp_path / "s")])
    assert exc.value.code == 2 and "--batch-size 4: expected >= 1, with --record strides" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        entry(["--record", "strides", "--batch-size", "0", "--out", str(tmp_path / "s")])
    assert exc.value.code == 2


def test_a_damaged_result_is_refused_in_one_line_exit_2(tmp_path, capsys):
    from insilico_study.study import main

    (tmp_path / "strides").mkdir()
    (tmp_path / "subjects").mkdir()
    (tmp_path / "strides" / "subject_00.npz").write_bytes(b"PK")
    (tmp_path / "subjects" / "subject_00.json").write_text('{"format": "pi2aan-study-subject-strides/1", "x": 1}')
    rc = main(["--record", "strides", "--resume", "--subjects", "1", "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1
    assert err.startswith("pi2aan-study: ") and "subject_00.json: damaged (its SHA-256 does not match" in err
