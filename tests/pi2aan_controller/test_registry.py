"""registry.py: the one list of learner, exploration and error-bounds names, and the modules' imports."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest

from pi2aan_controller import registry
from pi2aan_controller.config import PI2AANConfig
from pi2aan_controller.registry import (
    ERROR_BOUNDS_CLASSES,
    EXPLORATION_CLASSES,
    LEARNER_CLASSES,
    LEARNERS,
    learner_class,
    load_learner,
    make_error_bounds,
    make_exploration,
    make_learner,
)

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "src" / "pi2aan_controller" / "pi2aan_controller"


@pytest.mark.parametrize("name", LEARNERS)
def test_every_learner_name_resolves_to_its_class(name):
    cls = learner_class(name)
    assert cls.type_name == name  # the state file's "type" is the registry's name
    assert type(make_learner(PI2AANConfig(learner=name))) is cls


@pytest.mark.parametrize("table, build", [(EXPLORATION_CLASSES, "exploration"), (ERROR_BOUNDS_CLASSES, "error_bounds")])
def test_every_strategy_name_resolves_to_its_class(table, build):
    for name in table:
        cfg = PI2AANConfig(**{build: name})
        obj = make_exploration(cfg, 10) if build == "exploration" else make_error_bounds(cfg)
        assert obj.name == name and type(obj) is registry.resolve(table, name, build)


def test_the_config_accepts_exactly_the_registry_names():
    d = PI2AANConfig.describe()
    assert d["learner"]["choices"] == tuple(LEARNER_CLASSES)
    assert d["exploration"]["choices"] == tuple(EXPLORATION_CLASSES)
    assert d["error_bounds"]["choices"] == tuple(ERROR_BOUNDS_CLASSES)


def test_an_unknown_name_is_refused_with_the_names():
    with pytest.raises(ValueError, match="learner = 'adhdp': expected one of pi2aan, stride_level, ilc"):
        learner_class("adhdp")


def test_a_state_file_of_an_unknown_type_is_refused(tmp_path):
    path = tmp_path / "s.json"
    path.write_text(json.dumps({"type": "adhdp", "config": {}}))
    with pytest.raises(ValueError, match="holds type 'adhdp': expected one of pi2aan"):
        load_learner(path)


def _string_tuples(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
            yield [e.value for e in node.elts if isinstance(e, ast.Constant) and isinstance(e.value, str)]


def test_the_learner_names_are_listed_only_in_the_registry():
    """No other module of src/ spells out a list of learner names (study.py, sweep.py, config.py read it)."""
    names = set(LEARNERS)
    offenders = []
    for path in sorted((ROOT / "src").rglob("*.py")):
        if path.name == "registry.py" and path.parent == PACKAGE:
            continue
        for strings in _string_tuples(ast.parse(path.read_text())):
            if len(names.intersection(strings)) >= 3:
                offenders.append(f"{path.relative_to(ROOT)}: {strings}")
    assert not offenders, offenders


def _module_imports(path: Path) -> set[str]:
    """The package's modules that ``path`` imports at import time (not under TYPE_CHECKING)."""
    out: set[str] = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module:
                out.add(node.module.split(".")[0])
            else:
                out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("pi2aan_controller."):
            out.add(node.module.split(".")[1])
    return out


def test_the_package_modules_import_each_other_without_a_cycle():
    graph = {p.stem: _module_imports(p) for p in PACKAGE.glob("*.py")}
    assert "comparison_learners" not in graph["learner"]
    assert graph["registry"] <= {"learner_base"}  # it names the classes, it imports none
    state: dict[str, int] = {}

    def visit(m: str, trail: tuple[str, ...]) -> None:
        if state.get(m) == 1:
            raise AssertionError("import cycle: " + " -> ".join(trail + (m,)))
        if state.get(m) == 2:
            return
        state[m] = 1
        for n in graph.get(m, ()):
            visit(n, trail + (m,))
        state[m] = 2

    for m in graph:
        visit(m, ())


def test_no_module_of_the_package_is_over_400_lines():
    long = {p.name: n for p in PACKAGE.glob("*.py") if (n := len(p.read_text().splitlines())) > 400}
    assert not long
