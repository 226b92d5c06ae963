"""The Foxglove layout for recorded sessions (docs/foxglove/pi2aan_session.json) names only what a bag
holds: contract topics of DESIGN.md, fields their messages have, the landscape row the layout encodes."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from gait_common.contract import DIAGNOSTICS_TOPIC, JOINT_STATES_TOPIC, LANDSCAPE_TOPIC
from gait_common.params import load_params_file
from gait_common.topic_layouts import encode_landscape

ROOT = Path(__file__).resolve().parents[2]
LAYOUT = json.loads((ROOT / "docs/foxglove/pi2aan_session.json").read_text())
PATH = re.compile(r"^(/[\w/]+)\.(\w+)(?:\[(\d+)(?::(\d+))?\])?$")


def leaves(node) -> list[str]:
    return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])


def paths() -> list[str]:
    return [p["value"] for cfg in LAYOUT["configById"].values() for p in cfg.get("paths", [])]


def test_every_panel_is_placed_and_configured():
    assert sorted(leaves(LAYOUT["layout"])) == sorted(LAYOUT["configById"])
    kinds = {panel.split("!")[0] for panel in LAYOUT["configById"]}
    assert {"Plot", "StateTransitions", "DiagnosticSummary"} <= kinds


def contract_types() -> dict[str, type]:
    """Topic → message class, from DESIGN.md's topic table (`| `/topic` | pkg/Type ...`)."""
    import importlib

    out = {}
    for line in (ROOT / "docs/DESIGN.md").read_text().splitlines():
        m = re.match(r"^\| ((?:`/[\w/]+`(?:, )?)+) \| (\w+)/(\w+)", line)
        if m:
            cls = getattr(importlib.import_module(f"{m.group(2)}.msg"), m.group(3))
            out.update({t: cls for t in re.findall(r"`(/[\w/]+)`", m.group(1))})
    return out


def test_every_path_is_a_contract_topic_and_a_field_of_its_message():
    types = contract_types()
    assert {LANDSCAPE_TOPIC, JOINT_STATES_TOPIC, DIAGNOSTICS_TOPIC} <= set(types)
    for value in paths():
        m = PATH.match(value)
        assert m, f"{value}: not a topic.field[index] path"
        topic, field = m.group(1), m.group(2)
        assert topic in types, f"{topic} is no topic of DESIGN.md"
        assert field in types[topic].get_fields_and_field_types(), f"{value}: {types[topic].__name__} has no {field}"
    assert LAYOUT["configById"]["DiagnosticSummary!diagnostics"]["topicToRender"] in types


def test_landscape_slices_are_the_rows_the_learner_publishes():
    """Foxglove slices are inclusive ([a:b] is a..b): row 0 = w is data[0:P-1], row 1 = g data[P:2P-1]."""
    P = int(load_params_file(ROOT / "config/pi2aan.yaml", "pi2aan_learner")["P"])
    w, g = np.arange(P) * 0.1, np.arange(P) * 0.2 + 1.0
    data = encode_landscape(w, g).data
    for value in paths():
        m = PATH.match(value)
        if m.group(1) != LANDSCAPE_TOPIC:
            continue
        a, b = int(m.group(3)), int(m.group(4) or m.group(3))
        assert 0 <= a <= b < 2 * P, value
        picked = data[a:b + 1]
        assert picked in (tuple(w), tuple(g)) or (a == b and a >= P), f"{value} is neither row"
