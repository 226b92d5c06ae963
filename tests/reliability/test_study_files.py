"""Issue 27, items 3 and 4: a study's files. Each subject's result is JSON (nothing in it can run
code) with its fingerprint, the SHA-256 of its bag's files and a checksum, refused in one line by
--resume when damaged; each subject's bag is laid out like the recorder's, one visible file per
walking bout named after the bag."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import yaml
from reliability_utils import report

from insilico_study.study import run_command, run_study

ROOT = Path(__file__).resolve().parents[2]
TINY = {"session_manager": {"short": dict(bsln_s=30.0, break_s=5.0, training_s=30.0, n_training=2,
                                          pt_delays_s=(5.0, 15.0), pt_s=10.0, ramp_s=5.0, bsln_window_s=20.0,
                                          pt_window_s=8.0)}}
KW = dict(config_dir=ROOT / "config", overrides=TINY, figures=False, progress=False)


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("files") / "study"
    run_study("pi2aan", 2, 3, out, workers=1, **KW)
    return out


def test_a_subject_bag_has_one_visible_file_per_bout_named_after_it(study):
    bag = study / "bags" / "subject_00"
    names = sorted(p.name for p in bag.iterdir())
    walking = [b for b in json.loads((study / "summary.json").read_text())["sessions"]]
    assert names == ["metadata.yaml"] + sorted(f"subject_00_{k}.mcap" for k in range(len(walking))), names
    listed = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["relative_file_paths"]
    assert listed == [f"subject_00_{k}.mcap" for k in range(len(walking))]
    assert not [p for p in (study / "bags").rglob(".*")]  # nothing hidden, nothing "partial"
    report("4: study bag layout", "pi2aan-study's bag of one subject", "one visible file per walking bout, named "
           "after the bag, as the recorder writes it", f"{len(names) - 1} files {names[1]} … {names[-1]} for "
           f"{len(walking)} walking bouts, none hidden")


def test_the_result_is_checked_json(study):
    res = study / "subjects" / "subject_00.json"
    record = json.loads(res.read_text())
    assert record["format"] == "pi2aan-study-subject/1" and len(record["sha256"]) == 64
    assert set(record["bag_files"]) == {p.name for p in (study / "bags" / "subject_00").iterdir()}
    assert not list((study / "subjects").glob("*.pkl"))


def _damaged_copy(study: Path, tmp_path: Path, how: str) -> Path:
    out = tmp_path / "s"
    shutil.copytree(study, out)
    (out / "summary.json").unlink()
    res = out / "subjects" / "subject_01.json"
    data = bytearray(res.read_bytes())
    if how == "64 bytes":  # overwritten in the middle of the file, as the issue did to a pickle
        mid = len(data) // 2
        data[mid : mid + 64] = b"x" * 64
    elif how == "one digit":  # still valid JSON: only the checksum can tell
        record = json.loads(data)
        record["stats"]["sim_seconds"] += 1.0
        data = bytearray(json.dumps(record).encode())
    elif how == "a pickle":  # a crafted file in the old format: never loaded
        import pickle

        data = bytearray(pickle.dumps({"fingerprint": "x"}))
    elif how == "bag changed":
        f = out / "bags" / "subject_01" / "subject_01_1.mcap"
        b = bytearray(f.read_bytes())
        b[len(b) // 2] ^= 1
        f.write_bytes(bytes(b))
    res.write_bytes(bytes(data))
    return out


@pytest.mark.parametrize("how", ["64 bytes", "one digit", "a pickle", "bag changed"])
def test_resume_refuses_a_damaged_result_in_one_line(study, tmp_path, capsys, how):
    out = _damaged_copy(study, tmp_path, how)
    # the study command's exit codes (run_command) over the tiny profile the command has no option for
    code = run_command("pi2aan-study", lambda: run_study("pi2aan", 2, 3, out, workers=1, resume=True, **KW))
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err and "Traceback" not in err, err
    assert ("subject_01" in err) and ("damaged" in err or "not a study result" in err or "changed" in err), err
    assert not (out / "summary.json").exists()  # nothing made from it
    report(f"3: resume with a damaged result ({how})", f"subjects/subject_01.json: {how}, then --resume",
           "refused in one line, exit 2, nothing computed from it", f"exit 2: {err.split(': ', 2)[-1][:90]}")


def test_resume_of_an_intact_study_gives_the_same_summary(study, tmp_path):
    out = tmp_path / "s"
    shutil.copytree(study, out)
    (out / "summary.json").unlink()
    (out / "subjects" / "subject_01.json").unlink()
    run_study("pi2aan", 2, 3, out, workers=1, resume=True, **KW)
    assert (out / "summary.json").read_bytes() == (study / "summary.json").read_bytes()
