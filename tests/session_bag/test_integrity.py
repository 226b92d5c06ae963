"""Integrity end to end (issue 18 item 2, issue 19 rows 9 and 10): a bag damaged anywhere makes
pi2aan-analyze exit 1 naming the file (and the chunk's time range); pi2aan-bag-recover then repairs
it, after which the analysis succeeds on what was intact and mcap's own CRC-validating reader and
rosbags' AnyReader read every file; or recover says it cannot, changing nothing. No loop."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rostest_utils import executable
from synthetic_session import SyntheticSession, write_session

from session_analysis.summary import main as analyze
from session_bag.integrity import check_file, read_footer, summary_chunks
from session_bag.recovery import main as recover_main


@pytest.fixture(scope="module")
def good_bag(tmp_path_factory) -> Path:
    bag = tmp_path_factory.mktemp("integrity") / "good"
    write_session(bag, SyntheticSession(), split_seconds=60.0)
    return bag


def _copy(good: Path, tmp_path: Path, name: str) -> Path:
    bag = tmp_path / name
    shutil.copytree(good, bag)
    return bag


def _chunks(f: Path):
    data = f.read_bytes()
    footer_at, summary_start, _ = read_footer(data)
    return data, summary_chunks(data, summary_start, footer_at)


def _compressed_at(data: bytes, offset: int) -> tuple[int, int]:
    """(start, length) of the compressed records of the chunk record at ``offset``."""
    import struct

    (n,) = struct.unpack_from("<I", data, offset + 9 + 28)
    (dlen,) = struct.unpack_from("<Q", data, offset + 9 + 32 + n)
    return offset + 9 + 32 + n + 8, dlen


def _flip_a_bit_that_still_decompresses(f: Path) -> int:
    """Flip one bit inside a middle chunk's zstd data such that it still decompresses (to wrong
    bytes): the case where only the CRC can tell. Returns the chunk's offset."""
    import zstandard

    data, chunks = _chunks(f)
    ref = chunks[len(chunks) // 2]
    start, n = _compressed_at(data, ref.offset)
    original = zstandard.ZstdDecompressor().decompress(data[start : start + n], max_output_size=1 << 26)
    for pos in range(start + n // 2, start + n):
        b = bytearray(data)
        b[pos] ^= 0x10
        try:
            out = zstandard.ZstdDecompressor().decompress(bytes(b[start : start + n]), max_output_size=len(original))
        except zstandard.ZstdError:
            continue
        if len(out) == len(original) and out != original:
            f.write_bytes(bytes(b))
            return ref.offset
    raise AssertionError("no single-bit flip that still decompresses")


def _overwrite(f: Path, where: str) -> None:
    data, chunks = _chunks(f)
    b = bytearray(data)
    ref = chunks[len(chunks) // 2]
    if where == "chunk64":  # 64 bytes overwritten inside a chunk's compressed records
        start, n = _compressed_at(data, ref.offset)
        b[start + n // 2 : start + n // 2 + 64] = bytes(range(64))
    elif where == "chunk_header":  # the chunk's record length: the walk through the file breaks there
        b[ref.offset + 1 : ref.offset + 9] = (10**12).to_bytes(8, "little")
    elif where == "message_index":  # the message index after a chunk: entries point elsewhere
        at = ref.end + 9 + 2 + 4 + 8  # first entry's offset field
        b[at : at + 8] = (7).to_bytes(8, "little")
    elif where == "header":  # the Header record's library string: outside every chunk
        at = data.index(b"pi2aan training_session")
        b[at : at + 6] = b"XXXXXX"
    elif where == "summary":
        _, summary_start, _ = read_footer(data)
        b[summary_start + 20] ^= 0xFF
    elif where == "cut8":
        b = b[:8]
    else:
        raise ValueError(where)
    f.write_bytes(bytes(b))


def _external_readers_accept(bag: Path) -> None:
    """mcap's reader with CRC validation and rosbags' AnyReader read every message of every file."""
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    for f in sorted(bag.glob("*.mcap")):
        with open(f, "rb") as fh:
            r = make_reader(fh, validate_crcs=True)
            assert sum(1 for _ in r.iter_messages()) > 0
            assert any(m.name == "rosbag2" for m in r.iter_metadata()), f
    with AnyReader([bag]) as r:
        assert sum(1 for _ in r.messages()) == r.message_count > 0


DAMAGES = ["bitflip", "chunk64", "chunk_header", "message_index", "header", "summary", "cut8"]


@pytest.mark.parametrize("damage", DAMAGES)
def test_damage_anywhere_fails_the_analysis_then_recover_repairs_it(good_bag, tmp_path, capsys, damage):
    bag = _copy(good_bag, tmp_path, damage)
    files = sorted(bag.glob("*.mcap"), key=lambda p: int(p.stem.rsplit("_", 1)[1]))
    victim = files[1]
    if damage == "bitflip":
        _flip_a_bit_that_still_decompresses(victim)
        from mcap.reader import make_reader
        from mcap.stream_reader import CRCValidationError

        with open(victim, "rb") as fh, pytest.raises(CRCValidationError):  # the external tool refuses it too
            list(make_reader(fh, validate_crcs=True).iter_messages())
    else:
        _overwrite(victim, damage)
    assert not check_file(victim).ok
    out = tmp_path / "out"
    assert analyze([str(bag), "--out", str(out), "--no-figures"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"pi2aan-analyze: {victim}: ") and "pi2aan-bag-recover" in err and "\n" not in err, err
    if damage in ("bitflip", "chunk64"):
        assert "chunk at byte" in err and "log time" in err, err  # the chunk and its time range
    assert not (out / "summary.json").exists()  # no result from a bag it could not fully read

    assert recover_main([str(bag)]) == 0
    report = capsys.readouterr().out
    assert "repaired" in report and f"{victim.name}.orig" in report, report
    if damage in ("bitflip", "chunk64", "chunk_header"):  # one chunk's messages lost, and said so
        assert f"left out: {victim}: chunk at byte" in report, report
    assert (bag / f"{victim.name}.orig").exists()  # the original, kept
    assert all(check_file(f).ok for f in bag.glob("*.mcap"))  # recover's result passes the analysis's check
    # a file with nothing intact is moved aside: the minute it held is gone, and the analysis says
    # so (issue 27: it used to call the session complete); otherwise the repaired bag is whole
    assert analyze([str(bag), "--out", str(out), "--no-figures"]) == (1 if damage == "cut8" else 0)
    err = capsys.readouterr().err
    assert f"pi2aan-analyze: note: {bag} was repaired by pi2aan-bag-recover" in err, err
    assert ("partial session (bouts missing: T-3)" in err) == (damage == "cut8"), err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sessions"]["T-1"]["rms_error_deg"] is not None
    assert list(summary["repaired_bags"]) == [str(bag)]  # and what it lost, in summary.json too
    _external_readers_accept(bag)
    # and again: recover now finds it whole, changes nothing (no loop either way)
    assert recover_main([str(bag)]) == 0
    assert "intact, nothing to repair" in capsys.readouterr().out


def test_skip_damaged_analyses_without_the_chunk_and_says_so(good_bag, tmp_path, capsys):
    bag = _copy(good_bag, tmp_path, "skip")
    victim = sorted(bag.glob("*.mcap"))[0]
    offset = _flip_a_bit_that_still_decompresses(victim)
    out = tmp_path / "out"
    assert analyze([str(bag), "--out", str(out), "--no-figures", "--skip-damaged"]) == 0
    err = capsys.readouterr().err
    assert f"pi2aan-analyze: skipped damaged {victim}: chunk at byte {offset} (log time" in err, err
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["skipped_damaged_chunks"]) == 1 and str(victim) in summary["skipped_damaged_chunks"][0]


def test_skip_damaged_refuses_damage_it_cannot_locate(good_bag, tmp_path, capsys):
    bag = _copy(good_bag, tmp_path, "summary")
    _overwrite(sorted(bag.glob("*.mcap"))[0], "summary")
    assert analyze([str(bag), "--out", str(tmp_path / "out"), "--no-figures", "--skip-damaged"]) == 1
    assert "summary" in capsys.readouterr().err


def test_recover_says_it_cannot_and_changes_nothing(tmp_path):
    bag = tmp_path / "hopeless"
    write_session(bag, SyntheticSession(), split_seconds=1e6)
    (f,) = bag.glob("*.mcap")
    f.write_bytes(b"\x89MCAP0\r\n" + bytes(5000))  # nothing intact in the only file
    before = {p.name: p.read_bytes() for p in bag.iterdir()}
    out = subprocess.run([executable("pi2aan-bag-recover"), str(bag)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 1 and "cannot repair" in out.stderr and str(bag) in out.stderr, out.stderr
    assert out.stderr.startswith("pi2aan-bag-recover: ") and out.stderr.strip().count("\n") == 0
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before


def test_the_console_scripts_agree_on_a_damaged_bag(good_bag, tmp_path):
    """The row-9 loop, with the installed commands: analyse (1) → recover (0) → analyse (0)."""
    bag = _copy(good_bag, tmp_path, "loop")
    _overwrite(sorted(bag.glob("*.mcap"))[1], "chunk64")

    def run(*args):
        return subprocess.run([*args], capture_output=True, text=True, timeout=120)

    first = run(executable("pi2aan-analyze"), str(bag), "--out", str(tmp_path / "o"), "--no-figures")
    assert first.returncode == 1 and "Traceback" not in first.stderr and str(bag) in first.stderr
    fix = run(executable("pi2aan-bag-recover"), str(bag))
    assert fix.returncode == 0 and "repaired" in fix.stdout, fix.stderr
    again = run(executable("pi2aan-analyze"), str(bag), "--out", str(tmp_path / "o"), "--no-figures")
    assert again.returncode == 0, again.stderr


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(which=st.integers(0, 3), at=st.floats(0.0, 1.0, exclude_max=True), n=st.integers(1, 64),
       seed=st.integers(0, 2**32 - 1))
def test_any_bytes_changed_anywhere_are_found_and_never_loop(good_bag, tmp_path_factory, which, at, n, seed):
    """Up to 64 bytes changed anywhere in any file: the check finds it, the analysis refuses the
    bag, and recover either says it cannot or leaves a bag the same check passes, which the
    analysis never sends back to recover."""
    import random

    from session_analysis.session_data import load_session
    from session_bag.layout import BagError
    from session_bag.reader import DamagedBagError
    from session_bag.recovery import recover

    bag = _copy(good_bag, tmp_path_factory.mktemp("fuzz"), "b")
    f = sorted(bag.glob("*.mcap"))[which]
    b = bytearray(f.read_bytes())
    pos = int(at * len(b))
    rng = random.Random(seed)
    for k in range(pos, min(pos + n, len(b))):
        b[k] ^= rng.randrange(1, 256)  # every byte of the range changes
    f.write_bytes(bytes(b))
    assert not check_file(f).ok
    with pytest.raises(DamagedBagError, match=str(f)):
        load_session(bag)
    try:
        recover(bag)
    except BagError as exc:
        assert "cannot repair" in str(exc)
        return
    assert all(check_file(p).ok for p in bag.glob("*.mcap"))
    try:
        load_session(bag)
    except DamagedBagError as exc:  # never: that would be the loop of issue 19, row 9
        raise AssertionError(f"analysis still finds damage after recover: {exc}") from None
    except BagError:
        pass  # what was lost can leave too little to analyse (e.g. the plan's chunk): said, not looped
