"""The packages obey the dependency direction of docs/DESIGN.md ("Packages") and declare it.

Every import of a workspace package, at module level or inside a function, is read with ``ast``
from the sources; a package may import only packages of a lower layer, and its package.xml must
declare each one it imports (so that colcon and rosdep see the true graph).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: docs/DESIGN.md, "Packages": lower layers never import higher ones, nor siblings in a layer.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("gait_common",),
    ("gait_phase", "pi2aan_controller", "orthosis_sim", "device_check"),
    ("safe_orthosis_driver", "training_session", "session_bag"),
    ("session_analysis", "osl_orthosis_driver"),
    ("insilico_study", "session_view"),
)
LAYER = {pkg: i for i, layer in enumerate(LAYERS) for pkg in layer}


def workspace_imports(pkg: str) -> dict[str, list[str]]:
    """Workspace packages imported by ``pkg`` → where (file:line)."""
    found: dict[str, list[str]] = {}
    for path in sorted((ROOT / "src" / pkg / pkg).rglob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for name in names:
                top = name.split(".")[0]
                if top in LAYER and top != pkg:
                    found.setdefault(top, []).append(f"{path.relative_to(ROOT)}:{node.lineno}")
    return found


def test_every_package_has_a_layer():
    packages = {p.name for p in (ROOT / "src").iterdir() if (p / "package.xml").is_file()}
    assert packages == set(LAYER), "docs/DESIGN.md's layers and src/ disagree"


@pytest.mark.parametrize("pkg", sorted(LAYER))
def test_a_package_imports_only_lower_layers_and_declares_them(pkg):
    imports = workspace_imports(pkg)
    upward = {dep: where for dep, where in imports.items() if LAYER[dep] >= LAYER[pkg]}
    assert not upward, f"{pkg} (layer {LAYER[pkg]}) imports a package of its own or a higher layer: {upward}"
    xml = (ROOT / "src" / pkg / "package.xml").read_text()
    declared = set(re.findall(r"<(?:exec_|build_)?depend>([\w\-]+)</", xml))
    missing = sorted(set(imports) - declared)
    assert not missing, f"{pkg}/package.xml does not declare {missing} (imported at {[imports[m][0] for m in missing]})"


def test_the_checker_sees_a_function_level_import():
    """study.py imports the analysis inside functions only; those imports count too."""
    where = workspace_imports("insilico_study")["session_analysis"]
    assert any(w.startswith("src/insilico_study/insilico_study/study.py:") for w in where)
