"""The topic contract is one place: docs/DESIGN.md's tables and the sources agree with the code.

gait_common.contract holds every topic's name, type, QoS key and route; DESIGN.md's "Topics"
table, its services paragraph and its QoS list describe them for readers, and its "Packages"
table gives the layers that tests/workspace/test_package_layers.py enforces. These tests read the
document and compare, so that changing one without the other fails here; and they read every
string literal of src/, tests/ and bench/ so that no topic name is spelled outside the contract.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

from test_package_layers import LAYER

from gait_common import contract

ROOT = Path(__file__).resolve().parents[2]
DESIGN = (ROOT / "docs" / "DESIGN.md").read_text()


def section(title: str) -> str:
    """The text of DESIGN.md's section ``## <title>…`` up to the next ``## ``."""
    m = re.search(rf"^## {re.escape(title)}.*?$(.*?)(?=^## )", DESIGN, re.S | re.M)
    assert m, f"docs/DESIGN.md has no section '## {title}'"
    return m.group(1)


def table_rows(text: str) -> list[list[str]]:
    """The cells of a markdown table's body rows (the first table in ``text``)."""
    lines = [ln for ln in text.splitlines() if ln.startswith("|")]
    return [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in lines[2:]]


def short_type(msgtype: str) -> str:
    """``sensor_msgs/msg/JointState`` → ``sensor_msgs/JointState``, as the document writes it."""
    pkg, _, name = msgtype.split("/")
    return f"{pkg}/{name}"


def design_topics() -> dict[str, tuple[str, str]]:
    """DESIGN.md's topic table: name → (type as written first in the type cell, route)."""
    out: dict[str, tuple[str, str]] = {}
    for cells in table_rows(section("Topics")):
        names = re.findall(r"`(/[\w/]+)`", cells[0])
        m = re.match(r"(\w+/\w+)", cells[1])
        assert names and m, f"docs/DESIGN.md, Topics: cannot read the row {cells}"
        for name in names:
            assert name not in out, f"docs/DESIGN.md, Topics: {name} has two rows"
            out[name] = (m.group(1), cells[2])
    return out


def test_the_design_topic_table_is_the_contract():
    doc = design_topics()
    code = {t.name: (short_type(t.type), t.route) for t in contract.TOPICS}
    assert set(doc) == set(code), (f"only in DESIGN.md: {sorted(set(doc) - set(code))}; "
                                   f"only in gait_common.contract: {sorted(set(code) - set(doc))}")
    wrong = {n: (doc[n], code[n]) for n in code if doc[n] != code[n]}
    assert not wrong, f"(type, route) in DESIGN.md vs gait_common.contract: {wrong}"


def test_the_design_services_are_the_contract():
    text = section("Topics")
    doc = dict(re.findall(r"`(/[\w/]+)` \((std_srvs/\w+)", text))
    assert doc == {n: short_type(t) for n, t in contract.SERVICES.items()}


def test_the_design_qos_lists_are_the_contract():
    text = section("QoS")
    events = re.search(r"^- Events \((.*?)\)", text, re.M)
    latched = re.search(r"^- Session topics and (.*?):", text, re.M)
    assert events and latched, "docs/DESIGN.md, QoS: no 'Events (...)' or 'Session topics and ...' item"
    assert set(re.findall(r"`(/[\w/]+)`", events.group(1))) == {t.name for t in contract.TOPICS if t.qos == "event"}
    session = {t.name for t in contract.TOPICS if t.qos == "latched"}
    assert set(re.findall(r"`(/[\w/]+)`", latched.group(1))) == {n for n in session if not n.startswith("/session/")}
    assert all(n.startswith("/session/") for n in session - {contract.MODE_TOPIC})


def test_the_design_package_table_is_the_layering():
    doc = {}
    for cells in table_rows(section("Packages")):
        m = re.fullmatch(r"`(\w+)`", cells[1])
        assert cells[0].isdigit() and m, f"docs/DESIGN.md, Packages: cannot read the row {cells[:2]}"
        doc[m.group(1)] = int(cells[0])
    packages = {p.name for p in (ROOT / "src").iterdir() if (p / "package.xml").is_file()}
    assert set(doc) == packages, "docs/DESIGN.md's package table and src/ disagree"
    assert doc == LAYER, "docs/DESIGN.md's layers and tests/workspace/test_package_layers.LAYERS disagree"


def test_no_topic_name_is_spelled_outside_the_contract():
    names = {t.name for t in contract.TOPICS} | set(contract.SERVICES)
    found = []
    files = [p for d in ("src", "tests", "bench", "scripts") for p in sorted((ROOT / d).rglob("*.py"))]
    for path in files:
        if path.name == "contract.py" and path.parent.name == "gait_common":
            continue
        tree = ast.parse(path.read_text(), filename=str(path))
        in_fstrings = {id(v) for n in ast.walk(tree) if isinstance(n, ast.JoinedStr) for v in n.values}
        for node in ast.walk(tree):
            if (isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in names
                    and id(node) not in in_fstrings):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {node.value!r}")
    assert not found, f"topic names spelled as literals (use gait_common.contract's constants): {found}"
