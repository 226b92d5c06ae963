"""DESIGN.md "Conventions": modules of src/ up to 400 lines, functions up to 60, but for the
exceptions DESIGN.md names (and says why)."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src"
#: (module path under src/, function name): why, as DESIGN.md says
EXCEPTIONS: dict[tuple[str, str], str] = {}


def test_every_module_is_at_most_400_lines():
    long = {str(p.relative_to(SRC)): n for p in SRC.rglob("*.py") if (n := p.read_text().count("\n")) > 400}
    assert not long, f"modules over 400 lines: {long}"


def test_every_function_is_at_most_60_lines_but_the_named_exceptions():
    long = {}
    for p in SRC.rglob("*.py"):
        rel = str(p.relative_to(SRC))
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > 60 and (rel, node.name) not in EXCEPTIONS:
                    long[f"{rel}:{node.name}"] = n
    assert not long, f"functions over 60 lines (split them, or name them in DESIGN.md and here): {long}"


def test_the_exceptions_are_still_needed_and_named_in_design():
    design = (SRC.parent / "docs" / "DESIGN.md").read_text()
    for rel, name in EXCEPTIONS:
        tree = ast.parse((SRC / rel).read_text())
        sizes = [n.end_lineno - n.lineno + 1 for n in ast.walk(tree)
                 if isinstance(n, ast.FunctionDef) and n.name == name]
        assert sizes and max(sizes) > 60, f"{rel}:{name} is no longer over 60 lines: drop the exception"
        named = f"{Path(rel).stem}.{Path(rel).stem.capitalize()}.{name}"
        assert named in design, f"DESIGN.md does not name {named}"
