"""training_session.session_script: ./run_session.sh's options checked against the Config classes,
its overlay written with a YAML library, the preflight in process, and the one list of the session's
nodes that the script's start lines, the launch file and the preflight share."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from gait_common.config import ConfigError, default_config_dir
from gait_common.params import read_params_file
from orthosis_sim.config import SimNodeConfig
from training_session import session_script as ss
from training_session.protocol import SessionConfig

ROOT = Path(__file__).resolve().parents[2]


def test_options_are_checked_against_the_declared_ranges():
    seed_hi = SimNodeConfig.describe()["seed"]["hi"]
    assert ss.check_options("paper", str(seed_hi), "osl", "realtime", "98") == ("paper", seed_hi, "osl", "realtime", 98)
    assert ss.check_options("short", "007", "sim", "lockstep", "007")[1::3] == (7, 7)  # as the nodes read them
    assert set(SessionConfig.describe()["profile"]["choices"]) == {"short", "paper"}
    for args, says in [(("long", "1", "sim", "lockstep", "0"), "--profile must be short or paper, not 'long'"),
                       (("short", str(seed_hi + 1), "sim", "lockstep", "0"), f"up to {seed_hi}, not '{seed_hi + 1}'"),
                       (("short", "-1", "sim", "lockstep", "0"), "a non-negative integer"),
                       (("short", "1", "arm", "lockstep", "0"), "--plant must be sim, driver or osl"),
                       (("short", "1", "sim", "fast", "0"), "--mode must be lockstep or realtime"),
                       (("short", "1", "sim", "lockstep", "99"), "1..98, not '99'")]:
        with pytest.raises(ConfigError, match=re.escape(says)):
            ss.check_options(*args)


@pytest.mark.parametrize("argv, says", [
    (["--seed"], "--seed: missing value; expected an integer"),
    (["--out", "--view"], "--out: missing value"),
    (["--bogus"], "unknown option '--bogus'"),
    (["--config", "/nowhere/at/all"], "--config: no folder '/nowhere/at/all'"),
])
def test_bad_options_are_one_line(argv, says, tmp_path):
    with pytest.raises(ConfigError, match=re.escape(says)):
        ss.parse_options(["--root", str(ROOT), "--out", str(tmp_path / "bag"), *argv])


def test_a_hardware_plant_runs_in_real_time(tmp_path):
    opts, notes = ss.parse_options(["--root", str(ROOT), "--plant", "driver", "--out", str(tmp_path / "b")])
    assert opts.mode == "realtime" and notes == ["--plant driver runs in real time; using --mode realtime"]


@pytest.mark.parametrize("plant", ["sim", "driver", "osl"])
def test_prepare_writes_an_overlay_every_node_accepts(tmp_path, plant):
    opts, _ = ss.prepare(["--root", str(ROOT), "--plant", plant, "--seed", "12", "--out", str(tmp_path / "s" / "bag")])
    assert opts.out == (tmp_path / "s" / "bag").resolve() and opts.logs.is_dir() and not opts.out.exists()
    pf = read_params_file(opts.overlay)
    assert pf.own("orthosis_sim")["followers"] == ["session_recorder"]  # a string list, not a packed string
    assert pf.own("pi2aan_learner")["seed"] == 12 and pf.own("session_recorder")["session_name"] == "bag"
    assert pf.own("session_manager")["use_sim_time"] is (plant == "sim")
    assert pf.nodes() == {n.node for n in ss.NODES}
    shell = ss.shell_assignments(opts)
    assert f"out={opts.out}\n" in shell and "seed=12\n" in shell


def test_an_earlier_session_is_never_overwritten_and_a_refused_one_leaves_nothing(tmp_path):
    (tmp_path / "old.logs").mkdir()
    with pytest.raises(ConfigError, match="old.logs exists .an earlier session."):
        ss.prepare(["--root", str(ROOT), "--out", str(tmp_path / "old")])
    cfg = tmp_path / "config"
    cfg.mkdir()
    for f in (ROOT / "config").glob("*.yaml"):
        (cfg / f.name).write_text(f.read_text())
    (cfg / "pi2aan.yaml").write_text((cfg / "pi2aan.yaml").read_text().replace("tau_max_nm: 5.0", "tau_max_nm: 40.0"))
    with pytest.raises(ConfigError, match="tau_max_nm = 40.0 is above orthosis_sim's torque_limit_nm"):
        ss.prepare(["--root", str(ROOT), "--config", str(cfg), "--out", str(tmp_path / "new")])
    assert not (tmp_path / "new.logs").exists()


def _start_lines(script: str) -> dict[str, list[tuple[str, str, str, bool]]]:
    """The script's ``start_node PKG EXE "$cfg/FILE" [rt]`` lines by the plant branch they are in."""
    lines: dict[str, list[tuple[str, str, str, bool]]] = {}
    branch = ""
    for line in script.splitlines():
        m = re.search(r'\[ "\$plant" = (\w+) \]', line)
        if m:
            branch = m.group(1)
        elif line.strip() == "else":
            branch = "driver"
        elif line.strip() == "fi":
            branch = ""
        m = re.search(r'start_node (\w+) (\w+) "\$cfg/([\w.]+)"( rt)?', line)
        if m and not line.lstrip().startswith("#"):
            lines.setdefault(branch, []).append((m.group(1), m.group(2), m.group(3), bool(m.group(4))))
    return lines


def test_the_script_starts_the_nodes_of_the_one_list():
    lines = _start_lines((ROOT / "run_session.sh").read_text())
    for plant in ss.PLANTS:
        started = lines[plant] + lines[""]
        expect = [(n.package, n.executable, n.params_file, n.rt) for n in ss.session_nodes(plant, view=True)]
        assert sorted(started) == sorted(expect), plant


def test_the_launch_file_starts_the_same_nodes():
    path = ROOT / "launch" / "session.launch.py"
    tree = ast.parse(path.read_text())
    names = {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}
    assert {"prepare", "session_nodes", "Node"} <= names
    pytest.importorskip("launch_ros")  # a full ROS 2 install only: the PyPI wheel set has no launch
    import importlib.util

    spec = importlib.util.spec_from_file_location("session_launch", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.generate_launch_description().entities


def test_the_default_config_folder_is_the_checkouts_else_the_installed_share(tmp_path):
    assert default_config_dir("insilico_study", ROOT / "src/insilico_study/insilico_study/study.py") == ROOT / "config"
    installed = tmp_path / "install/insilico_study/lib/python3.11/site-packages/insilico_study/study.py"
    got = default_config_dir("insilico_study", installed)
    assert got.parts[-3:] == ("share", "insilico_study", "config")
    from insilico_study.study import ROOT_CONFIG

    assert ROOT_CONFIG == ROOT / "config"
