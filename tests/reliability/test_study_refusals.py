"""Issue 27, items 6-8: the study commands keep docs/cli.md's one-line contract. --scheduler at
something that is not a Dask scheduler (an HTTP server, a refused port, an unroutable address, no
address at all) is one line and exit 2 within the probe's bounded time; --out at a file or an
unwritable place, --subjects 0 and an out-of-range --seed are one line and exit 2 before any work,
leaving nothing behind; a refused sweep leaves no sweep.json, and a parameter varied twice is refused."""

from __future__ import annotations

import http.server
import socket
import subprocess
import threading
import time
from pathlib import Path

import pytest
from reliability_utils import report
from rostest_utils import executable

from insilico_study.compare import compare_main
from insilico_study.engine import CONNECT_S, HANDSHAKE_S
from insilico_study.reproduce import main as reproduce_main
from insilico_study.study import main as study_main
from insilico_study.sweep import main as sweep_main
from session_analysis.summary import main as analyze_main
from session_analysis.whatif import main as whatif_main

#: what a refused --scheduler may take: the probe's two bounds, plus Python's start-up and imports,
#: which take seconds on a loaded machine (the deadline of the process, not an assertion on time)
SCHEDULER_DEADLINE_S = CONNECT_S + HANDSHAKE_S + 120.0


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def _closed_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now: a refused connection
    return port


@pytest.fixture
def http_server():
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    t = threading.Thread(target=srv.serve_forever, daemon=True)
    t.start()
    yield f"tcp://127.0.0.1:{srv.server_address[1]}"
    srv.shutdown()


@pytest.mark.slow
@pytest.mark.parametrize("what", ["an HTTP server", "a refused port", "an unroutable address", "no address"])
def test_scheduler_that_is_not_a_dask_scheduler_is_one_line_and_exit_2(tmp_path, http_server, what):
    address = {"an HTTP server": http_server, "a refused port": f"tcp://127.0.0.1:{_closed_port()}",
               "an unroutable address": "tcp://10.255.255.1:8786", "no address": "tcp://nowhere"}[what]
    out = tmp_path / "s"
    t0 = time.monotonic()
    r = subprocess.run([executable("pi2aan-study"), "--subjects", "1", "--scheduler", address, "--out", str(out)],
                       capture_output=True, text=True, timeout=SCHEDULER_DEADLINE_S)
    took = time.monotonic() - t0
    line = _one_line(r.stderr)
    assert r.returncode == 2 and line.startswith(f"pi2aan-study: --scheduler {address}: "), r.stderr
    assert "--resume" not in line and not out.exists(), line  # nothing was made, nothing to resume
    report(f"6: --scheduler at {what}", f"pi2aan-study --scheduler {address}", "one line, exit 2, bounded time "
           f"(probe: {CONNECT_S:.0f} s to connect + {HANDSHAKE_S:.0f} s for the handshake)",
           f"exit 2 after {took:.1f} s: {line.split(': ', 2)[-1][:90]}", seconds=round(took, 1))


COMMANDS = {
    "pi2aan-study": (study_main, ["--subjects", "1"]),
    "pi2aan-compare": (compare_main, ["--subjects", "1"]),
    "pi2aan-reproduce": (reproduce_main, ["--subjects", "1"]),
    "pi2aan-sweep": (sweep_main, ["--subjects", "1", "--vary", "pi2aan_learner.sigma=0.01,0.02"]),
    "pi2aan-whatif": (whatif_main, ["BAG"]),
    "pi2aan-analyze": (analyze_main, ["BAG"]),
}


def _bag(tmp_path: Path) -> Path:
    """Any folder: --out is checked before the bag is read."""
    bag = tmp_path / "bag"
    bag.mkdir()
    return bag


@pytest.mark.parametrize("where", ["an existing file", "/proc"])
def test_out_that_cannot_be_written_is_one_line_and_exit_2(tmp_path, capsys, where):
    bag = None
    out = tmp_path / "a_file" if where == "an existing file" else Path("/proc/pi2aan_out")
    if where == "an existing file":
        out.write_text("x")
    seen = []
    for prog, (main, args) in COMMANDS.items():
        if "BAG" in args and bag is None:
            bag = _bag(tmp_path)
        argv = [str(bag) if a == "BAG" else a for a in args] + ["--out", str(out)]
        capsys.readouterr()
        code = _exit_code(main, argv)
        line = _one_line(capsys.readouterr().err)
        assert code == 2 and line.startswith(f"{prog}: --out {out}: "), (prog, code, line)
        seen.append(prog)
    expected = ["a_file", "bag"] if out.parent == tmp_path else ["bag"]
    assert sorted(p.name for p in tmp_path.iterdir()) == expected  # nothing written
    report(f"7: --out at {where}", f"--out {out} for {', '.join(seen)}", "one line, exit 2, nothing written",
           f"{len(seen)}/{len(COMMANDS)} exit 2 in one line: {line.split(': ', 2)[-1]}")


def _exit_code(main, argv) -> int:
    """A command whose argparse errors exit through SystemExit (ArgumentParser.error)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code)


def test_compare_with_no_subjects_is_one_line_and_makes_nothing(tmp_path, capsys):
    code = _exit_code(compare_main, ["--subjects", "0", "--out", str(tmp_path / "c")])
    line = _one_line(capsys.readouterr().err)
    assert code == 2 and "--subjects must be >= 1" in line and not (tmp_path / "c").exists(), line


@pytest.mark.parametrize("prog", ["pi2aan-study", "pi2aan-compare", "pi2aan-sweep"])
def test_an_out_of_range_seed_is_one_line_before_any_subject(tmp_path, capsys, prog):
    main, args = COMMANDS[prog]
    out = tmp_path / "o"
    code = _exit_code(main, args + ["--seed", "3000000000", "--workers", "1", "--out", str(out)])
    line = _one_line(capsys.readouterr().err)
    assert code == 2 and "--seed 3000000000" in line and "population_seed" in line, line
    assert not list(out.rglob("subject_*")) and not (out / "sweep.json").exists(), list(out.rglob("*"))
    report(f"7: {prog} --seed 3000000000", "an out-of-range --seed", "one line, exit 2, before any subject runs",
           f"exit 2: {line.split(': ', 1)[-1][:100]}")


def test_a_refused_sweep_leaves_nothing_that_blocks_the_corrected_one(tmp_path, capsys):
    out = tmp_path / "sw"
    vary = ["--vary", "pi2aan_learner.sigma=0.01,0.02"]
    assert _exit_code(sweep_main, ["--subjects", "1", "--seed", "-5", *vary, "--workers", "1", "--out", str(out)]) == 2
    _one_line(capsys.readouterr().err)
    assert not (out / "sweep.json").exists()
    twice = ["--vary", "pi2aan_learner.sigma=0.01,0.02", "--vary", "pi2aan_learner.sigma=0.03"]
    assert _exit_code(sweep_main, ["--subjects", "1", *twice, "--out", str(out)]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "pi2aan_learner.sigma: given 2 times" in line and not (out / "sweep.json").exists(), line
    report("8: sweep refused, then corrected", "a sweep refused (bad --seed), the same --vary twice",
           "no sweep.json left behind; a parameter varied twice refused in one line", f"exit 2: {line}")


def test_smaller_one_line_cases(tmp_path, capsys):
    """Item 10: a study's bad parameter names its file; a misspelt namespaced section is refused,
    not ignored; run_session.sh --out where nothing can be made is one line and exit 2."""
    import shutil

    from reliability_utils import CONFIG, run_script

    cfg = tmp_path / "cfg"
    shutil.copytree(CONFIG, cfg)
    learner = cfg / "pi2aan.yaml"
    learner.write_text(learner.read_text().replace("    sigma: 0.03 ", "    sigma: .nan "))
    assert _exit_code(study_main, ["--subjects", "1", "--config", str(cfg), "--out", str(tmp_path / "a")]) == 2
    line = _one_line(capsys.readouterr().err)
    assert f"{learner} (pi2aan_learner): parameter 'sigma' = nan: expected a finite number" in line, line
    learner.write_text(learner.read_text().replace("    sigma: .nan ", "    sigma: 0.03 "))
    phase = cfg / "gait_phase.yaml"
    phase.write_text(phase.read_text() + "\n/left/phase_estimatr:\n  ros__parameters:\n    min_stride_s: 0.4\n")
    assert _exit_code(study_main, ["--subjects", "1", "--config", str(cfg), "--out", str(tmp_path / "b")]) == 2
    typo = _one_line(capsys.readouterr().err)
    assert "section '/left/phase_estimatr' names no node; did you mean 'phase_estimator'?" in typo, typo
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    r = run_script("--out", "/proc/pi2aan_session", timeout=120)
    out_line = _one_line(r.stderr)
    assert r.returncode == 2 and out_line.startswith("run_session: --out /proc/pi2aan_session: "), r.stderr
    report("10: smaller one-line cases", "sigma: .nan in a study's pi2aan.yaml; a section /left/phase_estimatr; "
           "run_session.sh --out /proc/x", "one line naming the file or thing, exit 2",
           f"3/3 exit 2: {line.split(': ', 1)[1][:60]}…; {typo.split(': ', 2)[-1][:60]}…; {out_line}")
