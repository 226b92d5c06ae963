"""gait_common.contract and the QoS profiles messages builds from it."""

from __future__ import annotations

import pytest
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from gait_common import contract, device_contract
from gait_common.messages import QOS, message_class, node_topic, topic_qos
from session_bag.recorder import CONTRACT


def test_every_topic_is_named_once_with_a_known_qos_key():
    names = [t.name for t in contract.TOPICS]
    assert len(names) == len(set(names))
    assert {t.qos for t in contract.TOPICS} == set(contract.QOS_KEYS) == set(QOS)
    for t in contract.TOPICS:
        assert t.name.startswith("/") and node_topic(t.name) in (t.name, t.name[1:])
        assert message_class(t.type).__name__ == t.type.rsplit("/", 1)[1]


def test_the_profiles_keep_their_meaning():
    assert topic_qos(contract.JOINT_STATES_TOPIC).depth == 5000
    assert topic_qos(contract.HEEL_STRIKE_TOPIC).depth == 1000
    latched = topic_qos(contract.PLAN_TOPIC)
    assert latched.durability == DurabilityPolicy.TRANSIENT_LOCAL and latched.depth == 1
    # /clock ticks once per sample in lock-step: as deep as a per-sample topic (a 10-deep writer
    # lost the recorder's first 0.5 s of ticks, docs/reliability.md)
    for name, depth in ((contract.DIAGNOSTICS_TOPIC, 10), (contract.CLOCK_TOPIC, 5000)):
        q = topic_qos(name)
        assert q.depth == depth and q.reliability == ReliabilityPolicy.RELIABLE
        assert q.durability == DurabilityPolicy.VOLATILE


def test_an_unknown_topic_is_named():
    with pytest.raises(KeyError, match="/no/such"):
        topic_qos("/no/such")
    with pytest.raises(ValueError, match="pkg/msg/Type"):
        message_class("std_srvs/srv/Trigger")


def test_the_recorder_records_the_contract():
    assert [s.topic for s in CONTRACT] == [t.name for t in contract.TOPICS if t.recorded]
    assert {s.topic for s in CONTRACT if s.latched} == {t.name for t in contract.TOPICS if t.qos == "latched"}
    assert contract.PROGRESS_TOPIC not in {s.topic for s in CONTRACT}
    assert [s.topic for s in CONTRACT if s.match_publisher] == [contract.CLOCK_TOPIC]


def test_the_device_contract_is_built_on_it():
    for t in device_contract.DEVICE_TOPICS:
        assert (t.type, t.qos) == (contract.topic(t.name).type, contract.topic(t.name).qos)
    for name, srv in device_contract.DEVICE_SERVICES.items():
        assert contract.SERVICES[name] == srv
