"""--record strides: the analysis of a batch's stride records is the analysis of the subjects' bags."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from insilico_study.batch_loop import BatchClosedLoop
from insilico_study.stride_record import StrideRecorder
from insilico_study.study import SubjectJob, record_subject
from session_analysis.session_data import load_session
from session_analysis.statistics import analyse_session, group_statistics
from session_analysis.stride_record import StrideRecord, analyse_record
from session_analysis.summary import json_safe, summary_dict

sys.path.insert(0, str(Path(__file__).parent))
from test_batch_loop import ROOT, TINY, configs  # noqa: E402


def summary(results) -> str:
    return json.dumps(json_safe(summary_dict(results, group_statistics(results))), sort_keys=True)


def test_stride_records_give_the_bags_summary(tmp_path):
    seed, n = 4, 2
    cfgs, seeds = configs("pi2aan", seed, n)
    names = [Path("bags") / f"subject_{i:02d}" for i in range(n)]
    from_bags = []
    for i in range(n):
        job = SubjectJob(str(tmp_path / names[i]), str(ROOT / "config"), "short", seed, i, "pi2aan", TINY)
        record_subject(job, bag=tmp_path / names[i])
        from_bags.append(dataclasses.replace(analyse_session(load_session(tmp_path / names[i])), path=names[i]))
    loop = BatchClosedLoop(cfgs, seeds)
    rec = StrideRecorder(loop)
    loop.on_sample = rec.on_sample
    loop.run()
    records = rec.records(names)
    from_records = [analyse_record(r) for r in records]
    assert all(r.bouts["BSLN"].errors.n > 10 and r.bouts["T-2"].errors.n > 10 for r in from_records)
    for a, b in zip(from_records, from_bags):
        for lab in b.bouts:  # every stride, bit for bit
            assert np.array_equal(a.bouts[lab].errors.rms_full, b.bouts[lab].errors.rms_full), lab
    assert summary(from_records) == summary(from_bags)
    saved = [StrideRecord.load(r.save(tmp_path / f"rec_{i}")) for i, r in enumerate(records)]
    assert summary([analyse_record(r) for r in saved]) == summary(from_bags)


def _without_paths(summary: dict) -> dict:
    """summary.json without what names the files (bags/… or strides/…)."""
    s = json.loads(json.dumps(summary))
    s.pop("bags")
    for sub in s["subjects"]:
        sub.pop("bag")
    for sub in s["study"]["per_subject"]:
        sub.pop("bag")
    return s


def test_study_in_batches_with_stride_records_gives_the_study_summary(tmp_path):
    """pi2aan-study --record strides --batch-size 2 (3 subjects: two batches on one worker) writes the
    summary.json of the study with bags, but for the file names."""
    from insilico_study.batch_study import run_study_strides
    from insilico_study.engine import EngineSpec, make_engine
    from insilico_study.study import run_study

    kw = dict(config_dir=ROOT / "config", overrides=TINY, figures=False, progress=False)
    run_study("pi2aan", 3, 6, tmp_path / "full", workers=1, **kw)
    with make_engine(EngineSpec(workers=1)) as eng:
        run_study_strides("pi2aan", 3, 6, tmp_path / "strides", engine=eng, batch_size=2, **kw)
    on_disk = json.loads((tmp_path / "strides" / "summary.json").read_text())
    assert sorted(p.name for p in (tmp_path / "strides" / "strides").iterdir()) == [
        f"subject_0{i}.npz" for i in range(3)]
    full = json.loads((tmp_path / "full" / "summary.json").read_text())
    assert _without_paths(on_disk) == _without_paths(full)

