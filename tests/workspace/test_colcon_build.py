"""The packages build the ROS way: colcon build in a copy of src/, executables under lib/<pkg>/.

colcon-core and colcon-ros come from PyPI (requirements.txt). On a machine with a
full ROS 2 Jazzy install `ros2 run <pkg> <exe>` finds exactly these files.
"""

from __future__ import annotations

import configparser
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = sorted(p.name for p in (ROOT / "src").iterdir() if (p / "package.xml").exists())


def console_scripts(pkg: str) -> list[str]:
    text = (ROOT / "src" / pkg / "setup.py").read_text()
    return re.findall(r'^\s*"([A-Za-z0-9_\-]+)\s*=\s*[\w\.]+:\w+"', text, flags=re.M)


def config_files(pkg: str) -> list[str]:
    """The parameter files a package installs to share/<pkg>/config (its setup.py's data_files)."""
    return sorted(re.findall(r'"config/([\w.]+\.yaml)"', (ROOT / "src" / pkg / "setup.py").read_text()))


def test_every_params_file_is_installed_by_a_package_that_reads_it():
    installed = {f for pkg in PACKAGES for f in config_files(pkg)}
    assert installed == {p.name for p in (ROOT / "config").glob("*.yaml")}
    for pkg in PACKAGES:
        for f in config_files(pkg):
            link = ROOT / "src" / pkg / "config" / f
            # a symlink to the workspace's file, so there is one copy to edit
            assert link.is_symlink() and link.resolve() == (ROOT / "config" / f).resolve(), link


def test_every_package_is_ament_python_with_license():
    assert {"gait_phase", "pi2aan_controller", "safe_orthosis_driver", "orthosis_sim", "training_session",
            "session_bag", "session_analysis", "insilico_study"} <= set(PACKAGES)
    for pkg in PACKAGES:
        d = ROOT / "src" / pkg
        xml = (d / "package.xml").read_text()
        assert '<package format="3">' in xml, pkg
        assert "<license>Apache-2.0</license>" in xml, pkg
        assert "<build_type>ament_python</build_type>" in xml, pkg
        assert (d / "resource" / pkg).exists(), pkg
        cfg = configparser.ConfigParser()
        cfg.read(d / "setup.cfg")
        assert cfg["develop"]["script_dir"] == f"$base/lib/{pkg}"
        assert cfg["install"]["install_scripts"] == f"$base/lib/{pkg}"


@pytest.mark.slow
def test_colcon_build_installs_every_executable(tmp_path):
    colcon = Path(sys.executable).parent / "colcon"
    assert colcon.exists(), "colcon is not installed in .venv (requirements.txt)"
    shutil.copytree(ROOT / "src", tmp_path / "src", ignore=shutil.ignore_patterns("*.egg-info", "__pycache__"))
    env = {**os.environ, "COLCON_HOME": str(tmp_path / ".colcon"), "PYTHONWARNINGS": "ignore"}
    res = subprocess.run(
        [str(colcon), "build", "--event-handlers", "console_direct-"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600,
    )
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-4000:]
    for pkg in PACKAGES:
        assert (tmp_path / "install" / pkg / "share" / pkg / "package.xml").exists(), pkg
        for f in config_files(pkg):
            installed = tmp_path / "install" / pkg / "share" / pkg / "config" / f
            assert installed.is_file(), f"{pkg}: config/{f} not installed to share/{pkg}/config"
            assert installed.read_bytes() == (ROOT / "config" / f).read_bytes(), installed
        for exe in console_scripts(pkg):
            path = tmp_path / "install" / pkg / "lib" / pkg / exe
            assert path.exists(), f"{pkg}: {exe} not installed under install/{pkg}/lib/{pkg}/"
            # Start it with the workspace's packages on the path, as `ros2 run` would after sourcing.
            site = sorted((tmp_path / "install").glob("*/lib/python3*/site-packages"))
            run_env = {**os.environ, "PYTHONPATH": os.pathsep.join(map(str, site))}
            out = subprocess.run([sys.executable, str(path), "--help"], env=run_env, capture_output=True, text=True,
                                 timeout=60)
            assert out.returncode == 0, f"{pkg} {exe} --help failed:\n{out.stdout}\n{out.stderr}"
