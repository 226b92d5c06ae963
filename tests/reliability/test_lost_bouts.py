"""Issue 27, items 1, 2, 5 and 9: a bout whose file is lost is named missing by every command,
whatever pi2aan-bag-recover did, and recover records each change it makes in the bag; a killed
recorder's unclosed file is found, and every reader says to run pi2aan-bag-recover; a sqlite3 bag
is "unsupported storage" (exit 2), not damage; one bag given twice is refused.

The bag is the recorder's layout: one file per walking bout (file 0 BSLN, file 1 T-1, ...)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import yaml
from reliability_utils import report
from synthetic_session import SyntheticSession, write_session

from gait_common.contract import PLAN_TOPIC, STATE_TOPIC
from session_analysis.summary import main as analyze
from session_analysis.whatif import main as whatif
from session_bag.reader import custom_data
from session_bag.recovery import main as recover

LOST = "T-2"  # the bout whose file is lost: file 2 of the bag


@pytest.fixture(scope="module")
def bout_bag(tmp_path_factory) -> Path:
    bag = tmp_path_factory.mktemp("bouts") / "s1"
    write_session(bag, SyntheticSession(), split_seconds=None, by_bout=True)
    return bag


def _copy(bag: Path, tmp_path: Path) -> Path:
    out = tmp_path / bag.name
    shutil.copytree(bag, out)
    return out


def _file(bag: Path, k: int) -> Path:
    return bag / f"{bag.name}_{k}.mcap"


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert all("Traceback" not in ln for ln in lines), err
    return "\n".join(lines)


def _analysis(bag: Path, out: Path, capsys) -> tuple[int, dict | None, str]:
    capsys.readouterr()
    code = analyze([str(bag), "--out", str(out), "--no-figures"])
    err = _one_line(capsys.readouterr().err)
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").exists() else None
    return code, summary, err


def test_every_bout_has_its_file(bout_bag):
    meta = yaml.safe_load((bout_bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert len(meta["relative_file_paths"]) == 8  # BSLN, T-1..T-4, PT-1..PT-3


@pytest.mark.parametrize("lose", ["cut0", "cut8", "cut100", "deleted"])
def test_a_lost_bout_is_missing_for_every_command_whatever_recover_did(bout_bag, tmp_path, capsys, lose):
    bag = _copy(bout_bag, tmp_path)
    f = _file(bag, 2)
    if lose == "deleted":
        f.unlink()
    else:
        f.write_bytes(f.read_bytes()[: int(lose[3:])])
    code, _, err = _analysis(bag, tmp_path / "before", capsys)
    assert code == 1 and f.name in err and "pi2aan-bag-recover" in err, err
    capsys.readouterr()
    assert recover([str(bag)]) == 0
    said = capsys.readouterr().out
    assert "repaired" in said and f.name in said, said  # never "intact, nothing to repair"
    note = custom_data(bag).get("pi2aan_recovered", "")
    assert f.name in note and "lost" in note, note  # the change is recorded in the bag itself
    code, summary, err = _analysis(bag, tmp_path / "after", capsys)
    sub = summary["subjects"][0]
    assert code == 1 and summary["complete"] is False, err
    assert sub["missing_bouts"] == [LOST] and sub["truncated_bouts"] == [], sub
    assert LOST not in summary["intervention_on_time_pct"]  # no on-time invented for a bout that is gone
    assert f"bouts missing: {LOST}" in err and f.name in err, err  # and the repair is named
    assert f.name in summary["repaired_bags"][str(bag)]
    assert "**Repaired by pi2aan-bag-recover**" in (tmp_path / "after" / "report.md").read_text()
    capsys.readouterr()
    assert whatif([str(bag), "--out", str(tmp_path / "whatif")]) == 1
    err = _one_line(capsys.readouterr().err)
    assert f"bouts missing: {LOST}" in err and f.name in err, err
    w = json.loads((tmp_path / "whatif" / "whatif.json").read_text())
    assert w["recorded"]["missing_bouts"] == [LOST] and LOST not in w["recorded"]["intervention_on_time_pct"]
    capsys.readouterr()
    assert recover([str(bag)]) == 0  # a second recover: nothing more to do, the record is kept
    assert "intact, nothing to repair" in capsys.readouterr().out
    assert custom_data(bag)["pi2aan_recovered"] == note
    how = "deleted" if lose == "deleted" else f"cut at byte {lose[3:]}"
    report(f"lost bout ({lose})", f"bout file {f.name} ({LOST}) {how}, then pi2aan-bag-recover",
           f"recover records the change in metadata.yaml; analyze and whatif name {LOST} missing and the repair, "
           f"exit 1", f"analyze exit 1, missing {sub['missing_bouts']}, no on-time for {LOST}; whatif exit 1; "
           f"recorded: {note.split(': ', 1)[1][:80]}...")


def _as_if_killed(bag: Path, k: int) -> Path:
    """The bag a recorder killed while writing file ``k`` leaves: files 0..k-1 listed, file k without
    its summary and footer (cut inside its data), nothing after it."""
    meta_p = bag / "metadata.yaml"
    meta = yaml.safe_load(meta_p.read_text())
    info = meta["rosbag2_bagfile_information"]
    names = [f"{bag.name}_{i}.mcap" for i in range(k)]
    for i in range(k + 1, 8):
        _file(bag, i).unlink()
    info["relative_file_paths"] = names
    info["files"] = [f for f in info["files"] if f["path"] in names]
    meta_p.write_text(yaml.safe_dump(meta))
    f = _file(bag, k)
    data = f.read_bytes()
    f.write_bytes(data[: len(data) * 2 // 3])
    return f


def test_a_killed_recorders_unclosed_file_is_found_and_named_for_recover(bout_bag, tmp_path, capsys):
    bag = _copy(bout_bag, tmp_path)
    f = _as_if_killed(bag, 1)  # killed during T-1
    code, _, err = _analysis(bag, tmp_path / "a", capsys)
    assert code == 1 and f.name in err and "not listed in metadata.yaml" in err, err
    assert f"run: pi2aan-bag-recover {bag}" in err and "missing" not in err, err
    assert whatif([str(bag), "--out", str(tmp_path / "w")]) == 1
    err = _one_line(capsys.readouterr().err)
    assert f"run: pi2aan-bag-recover {bag}" in err and "missing" not in err, err
    assert recover([str(bag)]) == 0
    said = capsys.readouterr().out
    assert "added" in said and f.name in said, said
    code, summary, err = _analysis(bag, tmp_path / "b", capsys)
    sub = summary["subjects"][0]
    assert "T-1" not in sub["missing_bouts"] and sub["truncated_bouts"] == ["T-1"], sub
    assert "added" in summary["repaired_bags"][str(bag)]
    report("killed recorder's unclosed file", "a bag as a recorder SIGKILLed in T-1 leaves it (file 1 unlisted, no "
           "footer)", "analyze and whatif say to run pi2aan-bag-recover, not 'missing'; after it T-1 is back",
           f"analyze and whatif exit 1 naming {f.name} and pi2aan-bag-recover; after recover T-1 is cut short, "
           f"not missing ({len(sub['missing_bouts'])} later bouts missing)")


def test_a_sqlite3_bag_is_unsupported_storage_not_damage(tmp_path, capsys):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__String as String

    from session_bag.layout import typestore

    bag = tmp_path / "sq"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        c = w.add_connection(PLAN_TOPIC, "std_msgs/msg/String", typestore=typestore())
        w.write(c, 1, typestore().serialize_cdr(String(data="x"), "std_msgs/msg/String"))
    for cmd, argv in (("analyze", [str(bag), "--out", str(tmp_path / "o")]), ("recover", [str(bag)]),
                      ("whatif", [str(bag), "--out", str(tmp_path / "w")])):
        capsys.readouterr()
        code = {"analyze": analyze, "recover": recover, "whatif": whatif}[cmd](argv)
        err = _one_line(capsys.readouterr().err)
        assert code == 2 and "unsupported storage 'sqlite3'" in err and "\n" not in err, (cmd, err)
        assert "run: pi2aan-bag-recover" not in err and "damaged" not in err, err
    report("5: sqlite3 bag", "a valid sqlite3 rosbag2 bag to analyze, recover and whatif",
           "one line 'unsupported storage', exit 2", f"3/3 exit 2: {err[:100]}...")


def test_the_same_bag_twice_is_refused(bout_bag, tmp_path, capsys):
    code = analyze([str(bout_bag), str(bout_bag) + "/", "--out", str(tmp_path / "o"), "--no-figures"])
    err = _one_line(capsys.readouterr().err)
    assert code == 2 and "the same bag as" in err and not (tmp_path / "o").exists(), err
    report("9: pi2aan-analyze B B/", "one bag given twice", "refused in one line, exit 2", f"exit 2: {err}")


def test_recover_leaves_a_bag_that_is_being_recorded_alone(tmp_path, capsys):
    from session_bag.writer import BagWriter

    bag = tmp_path / "live"
    w = BagWriter(bag, split_seconds=1.0, fsync=False)
    try:
        for i in range(150):  # one closed file and one open
            w.write_msg(STATE_TOPIC, _string(f"s{i}"), int(i * 1e7))
        before = sorted((p.name, p.stat().st_size) for p in bag.iterdir())
        assert recover([str(bag)]) == 1
        err = _one_line(capsys.readouterr().err)
        assert "being recorded" in err and sorted((p.name, p.stat().st_size) for p in bag.iterdir()) == before, err
    finally:
        w.close()
    assert recover([str(bag)]) == 0  # closed: whole, nothing to do
    assert "intact, nothing to repair" in capsys.readouterr().out


def _string(text: str):
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__String as String

    return String(data=text)
