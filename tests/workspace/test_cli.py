"""Every command follows docs/cli.md: help on every option, one exit-code convention, one-line errors.

The commands are run as the installed console scripts (real processes), the way a user calls them.
"""

from __future__ import annotations

import ast
import re
import signal
import subprocess
from pathlib import Path

import pytest
from rostest_utils import executable, wait_until

ROOT = Path(__file__).resolve().parents[2]
SCRIPTS = sorted(
    name for setup in (ROOT / "src").glob("*/setup.py")
    for name in re.findall(r'^\s*"([A-Za-z0-9_\-]+)\s*=\s*[\w\.]+:\w+"', setup.read_text(), flags=re.M)
)


def test_every_argparse_option_has_help_text():
    missing = []
    for path in sorted((ROOT / "src").glob("*/*/*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "add_argument"
                    and not any(k.arg == "help" for k in node.keywords)):
                missing.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not missing, f"add_argument without help=: {missing}"


def test_docs_cli_names_every_command_and_readme_links_it():
    text = (ROOT / "docs" / "cli.md").read_text()
    for name in [*SCRIPTS, "run_session.sh", "run_tests.sh", "scripts/setup_venv.sh"]:
        assert f"`{name}" in text, f"docs/cli.md does not name {name}"
    assert "docs/cli.md" in (ROOT / "README.md").read_text()


@pytest.mark.parametrize("name", SCRIPTS)
def test_help_exits_0(name):
    out = subprocess.run([executable(name), "--help"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "usage" in out.stdout.lower(), (name, out.stdout, out.stderr)


def one_line(err: str) -> bool:
    return err.strip().count("\n") == 0 and "Traceback" not in err


@pytest.mark.parametrize("args, says", [
    (["pi2aan-study", "--out", "{tmp}/s", "--subjects", "0"], "--subjects must be >= 1, not 0"),
    (["pi2aan-study", "--out", "{tmp}/s", "--bogus"], "unrecognized arguments: --bogus"),
    (["pi2aan-study", "--out", "{tmp}/s", "--config", "{tmp}/nowhere"],
     "{tmp}/nowhere/orthosis_sim.yaml: no such parameter file"),
    (["pi2aan-compare", "--out", "{tmp}/c", "--workers", "0"], "workers = 0: expected >= 1"),
    (["pi2aan-sweep", "--out", "{tmp}/w", "--subjects", "0"], "--subjects must be >= 1, not 0"),
    (["pi2aan-reproduce", "--subjects", "2"], "the following arguments are required: --out"),
    (["pi2aan-analyze", "{tmp}/no_bag", "--out", "{tmp}/a"], "{tmp}/no_bag: no such bag"),
    (["pi2aan-bag-recover", "{tmp}/no_bag"], "{tmp}/no_bag: no such bag directory"),
    (["pi2aan-whatif", "{tmp}/no_bag", "--out", "{tmp}/w", "--set", "bogus=1"],
     "--set bogus=1: unknown learner parameter 'bogus'; expected one of "),
])
def test_usage_and_configuration_errors_exit_2_in_one_line(tmp_path, args, says):
    args = [a.format(tmp=tmp_path) for a in args]
    out = subprocess.run([executable(args[0]), *args[1:]], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, (args, out.returncode, out.stderr)
    assert out.stderr.startswith(f"{args[0]}: ") and says.format(tmp=tmp_path) in out.stderr, out.stderr
    assert one_line(out.stderr), out.stderr


def test_a_study_in_the_way_of_another_exits_2(tmp_path):
    (tmp_path / "s" / "bags" / "subject_00").mkdir(parents=True)
    out = subprocess.run([executable("pi2aan-study"), "--out", str(tmp_path / "s"), "--subjects", "1"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "subject_00 exists" in out.stderr and one_line(out.stderr), out.stderr


#: a process start, the imports of the study and its pool, and the first message of a bag: ~5 s
#: here unloaded, so 120 s holds at many times that load
STARTUP_DEADLINE_S = 120.0


@pytest.mark.slow
@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_stopped_study_exits_130_or_143(tmp_path, sig, code):
    proc = subprocess.Popen([executable("pi2aan-study"), "--out", str(tmp_path / "s"), "--subjects", "2",
                             "--workers", "2", "--profile", "paper"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        # under way: a worker has opened its subject's first bag file (in the bag's temporary folder,
        # .subject_NN.partial-*/subject_NN/). That takes the start of Python, the imports and the
        # pool (a few seconds); the test once waited for a whole paper-profile subject to finish
        # (the glob missed the hidden folder), which a loaded machine did not do within 120 s.
        bags = tmp_path / "s" / "bags"
        wait_until(lambda: any(bags.glob(".subject_*.partial-*/subject_*/*.mcap")) or proc.poll() is not None,
                   STARTUP_DEADLINE_S, "the study to start writing a bag")
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == code, (proc.returncode, err)
    assert f"pi2aan-study: {'interrupted (SIGINT)' if code == 130 else 'stopped (SIGTERM)'}" in err, err
    assert err.strip().splitlines()[-1].startswith("pi2aan-study: "), err
    assert "Traceback" not in err, err
