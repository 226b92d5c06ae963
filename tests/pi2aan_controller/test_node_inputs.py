"""node_inputs.JoinedSampleInputs declares what it needs of the node it is mixed into."""

from __future__ import annotations

import pytest

from pi2aan_controller.impedance_node import ImpedanceControllerNode
from pi2aan_controller.learner_node import LearnerNode
from pi2aan_controller.node_inputs import JoinedSampleInputs


def test_a_node_without_process_or_set_target_cannot_be_made():
    class NoProcess(JoinedSampleInputs):
        def set_target(self, samples_rad) -> None:
            pass

    class NoTarget(JoinedSampleInputs):
        def process(self) -> None:
            pass

    for cls, missing in ((NoProcess, "process"), (NoTarget, "set_target")):
        with pytest.raises(TypeError, match=missing):
            cls()


def test_both_nodes_provide_the_contract():
    for node in (ImpedanceControllerNode, LearnerNode):
        assert not getattr(node, "__abstractmethods__", frozenset()), node
