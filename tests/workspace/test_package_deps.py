"""Every package.xml declares what its sources import from outside the workspace, by rosdep key.

`rosdep install --from-paths src` then installs everything a colcon user needs; the keys that no
distribution packages are pip keys defined in the workspace's rosdep.yaml.
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = sorted(p.name for p in (ROOT / "src").iterdir() if (p / "package.xml").is_file())

#: import name → rosdep key (ROS message and client packages are their own keys)
ROSDEP = {
    "numpy": "python3-numpy", "scipy": "python3-scipy", "matplotlib": "python3-matplotlib",
    "yaml": "python3-yaml", "zstandard": "python3-zstandard", "mcap": "python3-mcap-pip",
    "rosbags": "python3-rosbags-pip", "distributed": "python3-distributed-pip",
    "dask_jobqueue": "python3-dask-jobqueue-pip", "bokeh": "python3-bokeh-pip", "tornado": "python3-tornado",
    "opensourceleg": "python3-opensourceleg-pip",
}
ROS = {"rclpy", "std_msgs", "sensor_msgs", "diagnostic_msgs", "std_srvs", "rosgraph_msgs", "builtin_interfaces",
       "rcl_interfaces", "ament_index_python"}
#: imported only where present, with a message saying what to install (not a dependency)
OPTIONAL = {"lz4", "mypy", "mypyc"}


def third_party_imports(pkg: str) -> dict[str, str]:
    found: dict[str, str] = {}
    for path in sorted((ROOT / "src" / pkg / pkg).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module else [])
            for name in names:
                top = name.split(".")[0]
                if top in sys.stdlib_module_names or top in PACKAGES or top in OPTIONAL:
                    continue
                found.setdefault(top, f"{path.relative_to(ROOT)}:{node.lineno}")
    return found


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_xml_declares_every_third_party_import(pkg):
    xml = (ROOT / "src" / pkg / "package.xml").read_text()
    declared = set(re.findall(r"<(?:exec_|build_)?depend>([\w\-]+)</", xml))
    imports = third_party_imports(pkg)
    unknown = {m: w for m, w in imports.items() if m not in ROSDEP and m not in ROS}
    assert not unknown, f"{pkg}: imports with no rosdep key in this test's table: {unknown}"
    missing = {ROSDEP.get(m, m): w for m, w in imports.items() if ROSDEP.get(m, m) not in declared}
    assert not missing, f"{pkg}/package.xml does not declare {sorted(missing)} (imported at {missing})"


def test_every_pip_key_is_defined_in_rosdep_yaml():
    defined = yaml.safe_load((ROOT / "rosdep.yaml").read_text())
    for pkg in PACKAGES:
        for key in re.findall(r"<exec_depend>([\w\-]+-pip)</", (ROOT / "src" / pkg / "package.xml").read_text()):
            assert key in defined, f"{pkg}: {key} is not defined in rosdep.yaml"
            assert all(v["pip"]["packages"] for v in defined[key].values()), key
