"""Two complete lock-step sessions side by side in one ROS domain, under /left and /right.

Each graph (simulator, phase estimator, impedance controller, learner, recorder, session manager)
runs with `-r __ns:=/<side> -r /clock:=/<side>/clock` (each lock-step simulator is its own clock,
DESIGN.md "Namespaces") and its own seed. No cross-talk means: each bag holds exactly its own
graph's learning trajectory, equal to the in-process closed loop of its own seed, and the two
differ; a single landscape, J or sample from the other graph would break the equality.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from rostest_utils import ProcessGroup, session_overlay
from test_session_graph import COMMAND_TIMEOUT_S, CONFIG, LEARNER, NODES, POLICY_TIMEOUT_S, read_bag, stamp_ns

from gait_common.contract import (
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    EPOCH_COST_TOPIC,
    JOINT_STATES_TOPIC,
    LANDSCAPE_TOPIC,
    PHASE_TOPIC,
    PLAN_TOPIC,
    TARGET_TOPIC,
    TORQUE_COMMAND_TOPIC,
)
from gait_common.plan import Plan
from gait_common.topic_layouts import MultiArray, decode_landscape
from insilico_study.closed_loop import ClosedLoop, load_closed_loop_config

pytestmark = pytest.mark.slow

PROFILE = dict(bsln_s=20.0, break_s=5.0, training_s=40.0, n_training=1, pt_delays_s=[5.0], pt_s=10.0,
               ramp_s=5.0, bsln_window_s=15.0, pt_window_s=8.0)
SIDES = {"left": 3, "right": 4}  # namespace: seed


def namespaced(path: Path, ns: str, out: Path) -> Path:
    """A copy of a parameter file whose node sections are keyed by the node's fully qualified name:
    rcl matches a plain `orthosis_sim:` section only to the node /orthosis_sim."""
    data = yaml.safe_load(path.read_text())
    out.write_text(yaml.safe_dump({k if k.startswith("/") else f"/{ns}/{k}": v for k, v in data.items()}))
    return out


def start_side(tmp: Path, ns: str, seed: int, group: ProcessGroup) -> dict:
    d = tmp / ns
    d.mkdir()
    overlay = session_overlay(d / "overlay.yaml", d / "bag", seed, {
        "orthosis_sim": {"command_timeout_s": COMMAND_TIMEOUT_S},
        "impedance_controller": {"policy_timeout_s": POLICY_TIMEOUT_S},
        "pi2aan_learner": LEARNER,
        "session_manager": {"short": PROFILE},
    }, ns=ns)
    started = {}
    for exe, cfg in NODES:
        params = namespaced(CONFIG / cfg, ns, d / cfg)
        started[exe] = group.start(exe, "--ros-args", "-r", f"__ns:=/{ns}", "-r", f"/clock:=/{ns}/clock",
                                   "--params-file", str(params), "--params-file", str(overlay), log_dir=d / "logs")
    return started


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("namespaces")
    group = ProcessGroup()
    try:
        started = {ns: start_side(tmp, ns, seed, group) for ns, seed in SIDES.items()}
        for ns, procs in started.items():
            rc = procs["session_manager"].wait(timeout=1200)
            assert rc == 0, f"/{ns}: " + group.output(procs["session_manager"])
            for name, proc in procs.items():
                assert proc.poll() is None or name == "session_manager", f"/{ns}/{name} died:\n{group.output(proc)}"
    finally:
        group.stop_all(timeout=15)
    return {ns: read_bag(tmp / ns / "bag") for ns in SIDES}


def test_each_graph_records_its_own_session_under_the_contract_names(sessions):
    for ns, s in sessions.items():
        m = s["msgs"]
        assert not [t for t in s["types"] if t.startswith(("/left", "/right"))], f"/{ns}: {sorted(s['types'])}"
        samples = [stamp_ns(x) for _, x in m[JOINT_STATES_TOPIC]]
        # one sample per 10 ms, once each: two simulators on one topic would interleave or repeat stamps
        assert samples == sorted(set(samples)), f"/{ns}: repeated or unordered sample stamps"
        assert np.allclose(np.diff(samples), 1e7, atol=1e3), f"/{ns}: samples not 10 ms apart"
        plan = Plan.from_json(m[PLAN_TOPIC][0][1].data)
        assert len(samples) > 0.95 * plan.bouts[-1].end * 100, f"/{ns}: only {len(samples)} samples"
        # nothing of the start is missing (the writers said they matched the recorder before t = 0)
        assert samples[0] == 0, f"/{ns}: the bag's samples start at {samples[0]} ns"
        for topic in (PHASE_TOPIC, TORQUE_COMMAND_TOPIC):
            got = [stamp_ns(x) for _, x in m[topic]]
            assert got == samples[: len(got)], f"/{ns}: {topic} starts at {got[:1]} ns, the samples at 0"
        assert len(m[PLAN_TOPIC]) == 1 and len(m[TARGET_TOPIC]) == 1, f"/{ns}"
        clocks = [x.clock.sec * 1_000_000_000 + x.clock.nanosec for _, x in m[CLOCK_TOPIC]]
        assert clocks and clocks == sorted(clocks), f"/{ns}: /clock went back (another simulator's clock?)"
        assert clocks[0] == 0, f"/{ns}: the bag's /clock starts at {clocks[0]} ns, not at the first sample"
        # /diagnostics is global: both graphs' statuses, told apart by the fully qualified node name
        names = {st.name for _, arr in m[DIAGNOSTICS_TOPIC] for st in arr.status}
        assert f"/{ns}/pi2aan_learner" in names, f"/{ns}: {sorted(names)}"


def test_each_graph_equals_its_own_seeds_in_process_closed_loop(sessions):
    got_first = {}
    for ns, seed in SIDES.items():
        cfg = load_closed_loop_config(CONFIG, "short", seed, overrides={
            "session_manager": {"short": PROFILE}, "pi2aan_learner": LEARNER,
        })
        loop = ClosedLoop(cfg, seed=seed).run()
        expect_w = [e.value[0] for e in loop.events if e.kind == "landscape"]
        expect_J = [e.value for e in loop.events if e.kind == "J"]
        m = sessions[ns]["msgs"]
        got_w = [decode_landscape(MultiArray.of(x))[0] for _, x in m[LANDSCAPE_TOPIC]]
        got_J = [x.data for _, x in m[EPOCH_COST_TOPIC]]
        assert len(got_w) == len(expect_w) and len(expect_J) > 3, (ns, len(got_w), len(expect_w), len(expect_J))
        for i, (a, b) in enumerate(zip(got_w, expect_w)):
            assert np.max(np.abs(a - b)) <= 1e-9, f"/{ns} update {i}: graph w {a} != in-process w {b}"
        assert np.allclose(got_J, expect_J, atol=1e-9, rtol=0), f"/{ns}"
        got_first[ns] = got_J
    assert got_first["left"] != got_first["right"], "both seeds gave the same J: the test could not see cross-talk"
