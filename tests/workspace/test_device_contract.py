"""The device contract is one place: every device-facing name in src/ is gait_common.device_contract's.

The drivers create their endpoints from the contract (safe_orthosis_driver.device_node); the other
nodes still spell the names they subscribe to as literals, so this reads every string literal that
names an /orthosis/ topic or service in src/ and checks it against the contract's names.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

from gait_common import device_contract as dc

ROOT = Path(__file__).resolve().parents[2]
NAMES = {t.name for t in dc.DEVICE_TOPICS} | set(dc.DEVICE_SERVICES)


def test_every_orthosis_name_in_the_sources_is_the_contracts():
    unknown = []
    for path in sorted((ROOT / "src").glob("*/*/**/*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and re.fullmatch(r"/orthosis/\w+",
                                                                                               node.value):
                if node.value not in NAMES:
                    unknown.append(f"{path.relative_to(ROOT)}:{node.lineno}: {node.value!r}")
    assert not unknown, f"device names the contract does not have: {unknown}"


def test_the_contracts_qos_keys_are_the_profiles_of_gait_common_messages():
    from gait_common.messages import EVENT_QOS, QOS, SAMPLE_QOS, topic_qos

    assert {t.qos for t in dc.DEVICE_TOPICS} <= set(QOS)
    assert QOS["sample"] is SAMPLE_QOS and QOS["event"] is EVENT_QOS
    assert topic_qos(dc.JOINT_STATES.name) is SAMPLE_QOS and topic_qos(dc.HEEL_STRIKE.name) is EVENT_QOS
    assert dc.JOINT_STATES.qos == dc.TORQUE_COMMAND.qos == "sample" and dc.HEEL_STRIKE.qos == "event"


def test_both_drivers_declare_the_safety_parameters_the_kit_reads():
    from osl_orthosis_driver.osl_node import PARAMETERS as OSL

    from safe_orthosis_driver.driver_node import PARAMETERS as SAFE

    for schema in (SAFE, OSL):
        assert set(dc.SAFETY_PARAMETERS) <= schema.names(), schema.node
