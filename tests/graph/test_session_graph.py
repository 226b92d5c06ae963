"""The whole node graph in lock-step, as ./run_session.sh starts it, on a short protocol.

One session is run per module (real processes, real DDS on loopback, a real MCAP bag); the tests
then check the bag: the topic contract, per-sample stamps, both learning modes, exactly zero torque
while transparent, and that the graph's learning trajectory equals the in-process closed loop's.

The learner settings here (σ = 0.3, M = 2, β_l = 1.6 deg, β_u = 2.2 deg) are test settings, chosen
so that a 60-second T session shows both modes; the paper's defaults do not reach compliance that
fast (see docs/study.md).
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from rostest_utils import DDS_TIMEOUT, ProcessGroup, session_overlay

from gait_common import contract
from gait_common.contract import (
    DIAGNOSTICS_TOPIC,
    EPOCH_COST_TOPIC,
    JOINT_STATES_TOPIC,
    LANDSCAPE_TOPIC,
    MODE_TOPIC,
    PHASE_TOPIC,
    PLAN_TOPIC,
    POLICY_TOPIC,
    REFERENCE_TOPIC,
    STRIDE_TOPIC,
    TARGET_TOPIC,
    TORQUE_COMMAND_TOPIC,
)
from gait_common.topic_layouts import MultiArray, decode_landscape
from insilico_study.closed_loop import ClosedLoop, load_closed_loop_config
from session_bag.reader import open_bag

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
pytestmark = pytest.mark.slow

SEED = 3
PROFILE = dict(bsln_s=30.0, break_s=5.0, training_s=60.0, n_training=2, pt_delays_s=[5.0, 20.0], pt_s=10.0,
               ramp_s=5.0, bsln_window_s=20.0, pt_window_s=8.0)
LEARNER = dict(sigma=0.3, M=2, beta_l_deg=1.6, beta_u_deg=2.2)

#: what the recorder records of gait_common.contract: every one must be in the bag, with its type
CONTRACT = {t.name: t.type for t in contract.TOPICS if t.recorded}


def stamp_ns(msg) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


NODES = [("orthosis_sim_node", "orthosis_sim.yaml"), ("phase_estimator", "gait_phase.yaml"),
         ("impedance_controller", "pi2aan.yaml"), ("pi2aan_learner", "pi2aan.yaml"),
         ("session_recorder", "session.yaml"), ("session_manager", "session.yaml")]


# Wall-clock timeouts of the lock-step graph, which a loaded 2-core machine must never reach when
# every node is alive: a sim that waits command_timeout_s (config: 1 s) for the impedance's answer
# steps with 0 N·m (a miss), and an impedance that waits policy_timeout_s for the learner goes on
# with the last landscape. Either makes the graph's learning trajectory differ from the in-process
# closed loop's (test_graph_equals_in_process_closed_loop). Both are generous here; only the
# learner-killed test needs a short policy timeout, to go on once the learner is dead.
COMMAND_TIMEOUT_S = 30.0
POLICY_TIMEOUT_S = 30.0


def start_graph(tmp: Path, profile: dict, group: ProcessGroup, policy_timeout_s: float = POLICY_TIMEOUT_S,
                learner: dict | None = None, impedance: dict | None = None) -> dict:
    """Start the six nodes as ./run_session.sh does (lock-step), with a test profile."""
    overlay = session_overlay(tmp / "overlay.yaml", tmp / "bag", SEED, {
        "orthosis_sim": {"command_timeout_s": COMMAND_TIMEOUT_S},
        "impedance_controller": {"policy_timeout_s": policy_timeout_s, **(impedance or {})},
        "pi2aan_learner": LEARNER if learner is None else learner,
        "session_manager": {"short": profile},
    })
    return {exe: group.start(exe, "--ros-args", "--params-file", str(CONFIG / cfg), "--params-file", str(overlay),
                             log_dir=tmp / "logs") for exe, cfg in NODES}


def read_bag(bag: Path) -> dict:
    assert (bag / "metadata.yaml").exists(), "the recorder wrote no bag"
    by_topic = defaultdict(list)
    with open_bag(bag) as reader:
        types = dict(reader.topics)
        for topic, t, msg in reader.messages():
            by_topic[topic].append((t, msg))
    return {"bag": bag, "types": types, "msgs": by_topic}


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("graph")
    group = ProcessGroup()
    try:
        started = start_graph(tmp, PROFILE, group)
        rc = started["session_manager"].wait(timeout=900)
        assert rc == 0, group.output(started["session_manager"])
        for name, proc in started.items():
            assert proc.poll() is None or name == "session_manager", f"{name} died:\n{group.output(proc)}"
    finally:
        group.stop_all(timeout=15)
    return read_bag(tmp / "bag")


def test_every_contract_topic_recorded_with_its_type(session):
    for topic, msgtype in CONTRACT.items():
        assert session["types"].get(topic) == msgtype, f"{topic}: {session['types'].get(topic)}"
        assert session["msgs"][topic], f"no message on {topic}"


def test_per_sample_topics_carry_the_sample_stamp(session):
    m = session["msgs"]
    samples = [stamp_ns(x) for _, x in m[JOINT_STATES_TOPIC]]
    assert samples == sorted(samples) and len(set(samples)) == len(samples)
    assert len(samples) > 0.9 * 190.0 * 100, f"only {len(samples)} samples recorded"
    for topic in (PHASE_TOPIC, TORQUE_COMMAND_TOPIC, REFERENCE_TOPIC):
        stamps = [stamp_ns(x) for _, x in m[topic]]
        # every sample is answered once, in order; only the last few, in flight when the graph
        # was stopped, may be missing from the bag
        assert stamps == samples[: len(stamps)], f"{topic}: stamps differ from the samples'"
        assert len(samples) - len(stamps) <= 5, f"{topic}: {len(stamps)} messages for {len(samples)} samples"
    phase = m[PHASE_TOPIC][0][1]
    assert list(phase.name) == ["gait_phase"] and len(phase.position) == len(phase.velocity) == 1


def test_layouts_read_right_by_generic_tools(session):
    """Each MultiArrayLayout's dims multiply to the data after data_offset (what Foxglove and
    PlotJuggler assume); each /gait/stride event starts a stride at one of the samples, in order."""
    from gait_common.messages import stride_pairs
    from gait_common.topic_layouts import decode_stride

    m = session["msgs"]
    for topic in (LANDSCAPE_TOPIC, POLICY_TOPIC, TARGET_TOPIC):
        assert m[topic], topic
        for _, msg in m[topic]:
            sizes = [d.size for d in msg.layout.dim]
            assert int(np.prod(sizes)) == len(msg.data) - msg.layout.data_offset, (topic, sizes, len(msg.data))
            assert msg.layout.dim[0].stride == int(np.prod(sizes)), (topic, [d.stride for d in msg.layout.dim])
    samples = {stamp_ns(x) for _, x in m[JOINT_STATES_TOPIC]}
    events = [(stamp_ns(x), *decode_stride(stride_pairs(x))) for _, x in m[STRIDE_TOPIC]]
    assert len(events) > 100 and all(t in samples for t, _, _ in events)
    assert [k for _, k, _ in events] == list(range(1, len(events) + 1))
    assert any(v for _, _, v in events) and not all(v for _, _, v in events)


def test_both_modes_and_zero_torque_when_transparent(session):
    from gait_common.plan import Plan

    m = session["msgs"]
    modes = [x.data for _, x in m[MODE_TOPIC]]
    assert "intervention" in modes and "compliance" in modes, modes
    plan = Plan.from_json(m[PLAN_TOPIC][0][1].data)
    assert [b.label for b in plan.bouts if b.walking] == ["BSLN", "T-1", "T-2", "PT-1", "PT-2"]
    transparent = assist = 0
    for _, cmd in m[TORQUE_COMMAND_TOPIC]:
        bout = plan.bout_at(stamp_ns(cmd) * 1e-9)
        if bout is None or not bout.assist:
            assert cmd.effort[0] == 0.0, f"torque {cmd.effort[0]} at t = {stamp_ns(cmd) * 1e-9} s while transparent"
            transparent += 1
        else:
            assist += abs(cmd.effort[0]) > 0.0
    assert transparent > 5000 and assist > 100


def test_graph_equals_in_process_closed_loop(session):
    assert_graph_equals_in_process(session, LEARNER, {})


def assert_graph_equals_in_process(session: dict, learner: dict, impedance: dict) -> None:
    # the same overrides by node as the graph's overlay (start_graph)
    cfg = load_closed_loop_config(CONFIG, "short", SEED, overrides={
        "session_manager": {"short": PROFILE}, "pi2aan_learner": learner, "impedance_controller": impedance,
    })
    loop = ClosedLoop(cfg, seed=SEED).run()
    expect_w = [e.value[0] for e in loop.events if e.kind == "landscape"]
    expect_J = [e.value for e in loop.events if e.kind == "J"]
    expect_modes = [e.value for e in loop.events if e.kind == "mode"]
    m = session["msgs"]
    got_w = [decode_landscape(MultiArray.of(x))[0] for _, x in m[LANDSCAPE_TOPIC]]
    got_J = [x.data for _, x in m[EPOCH_COST_TOPIC]]
    got_modes = [x.data for _, x in m[MODE_TOPIC]]
    assert len(got_w) == len(expect_w), (len(got_w), len(expect_w))
    for i, (a, b) in enumerate(zip(got_w, expect_w)):
        assert np.max(np.abs(a - b)) <= 1e-9, f"update {i}: graph w {a} != in-process w {b}"
    assert np.allclose(got_J, expect_J, atol=1e-9, rtol=0)
    # the latched mode topic keeps the last value per publisher; the bag has every change
    assert got_modes == expect_modes


#: the paper's future work switched on together (docs/pi2aan_extensions.md): the nodes run them as
#: the in-process loop does, update for update
EXTENSIONS_LEARNER = {**LEARNER, "exploration": "cma", "error_bounds": "adaptive", "bounds_hold_epochs": 2,
                      "bounds_floor_deg": 1.0}
EXTENSIONS_IMPEDANCE = {"field": "enhance"}


def test_extensions_through_the_graph_equal_the_in_process_loop(tmp_path):
    group = ProcessGroup()
    try:
        started = start_graph(tmp_path, PROFILE, group, learner=EXTENSIONS_LEARNER, impedance=EXTENSIONS_IMPEDANCE)
        rc = started["session_manager"].wait(timeout=900)
        assert rc == 0, group.output(started["session_manager"])
    finally:
        group.stop_all(timeout=15)
    session = read_bag(tmp_path / "bag")
    torques = [x.effort[0] for _, x in session["msgs"][TORQUE_COMMAND_TOPIC] if len(x.effort)]
    assert min(torques) < 0.0 or max(torques) > 0.0  # the field acted
    assert_graph_equals_in_process(session, EXTENSIONS_LEARNER, EXTENSIONS_IMPEDANCE)


#: reading note 19: (7) and (13) both in the real-time frame, θ_d at the estimated phase sample by sample
#: (the module's session runs the default, the frame of the completed, time-normalised stride)
REAL_TIME_FRAME_LEARNER = {**LEARNER, "segment_cost_frame": "real_time", "epoch_cost_frame": "real_time"}


def test_the_real_time_cost_frame_through_the_graph_equals_the_in_process_loop(tmp_path):
    group = ProcessGroup()
    try:
        started = start_graph(tmp_path, PROFILE, group, learner=REAL_TIME_FRAME_LEARNER)
        rc = started["session_manager"].wait(timeout=900)
        assert rc == 0, group.output(started["session_manager"])
    finally:
        group.stop_all(timeout=15)
    session = read_bag(tmp_path / "bag")
    assert session["msgs"][EPOCH_COST_TOPIC], "no J: the frame was never exercised"
    assert_graph_equals_in_process(session, REAL_TIME_FRAME_LEARNER, {})


def test_learner_killed_mid_session_impedance_keeps_last_landscape(tmp_path):
    """SIGKILL the learner during T-1: the impedance node goes on with the last landscape, says so
    on /diagnostics, and the session still ends cleanly."""
    import signal

    from gait_common.plan import Plan

    profile = dict(PROFILE, n_training=1, training_s=40.0, pt_delays_s=[5.0], pt_s=10.0)
    group = ProcessGroup()
    try:
        started = start_graph(tmp_path, profile, group, policy_timeout_s=0.5)  # goes on soon after the kill
        learner = started["pi2aan_learner"]
        # Kill the learner in T-1 once it has made two updates with some stiffness.
        from graph_utils import GraphProbe

        probe = GraphProbe("kill_probe")
        try:
            probe.sub(LANDSCAPE_TOPIC)

            def stiff_updates() -> int:
                return sum(1 for m in probe.got[LANDSCAPE_TOPIC] if max(m.data[: len(m.data) // 2]) > 0.0)

            probe.wait(lambda: stiff_updates() >= 2, 600, "two learner updates in T-1")
        finally:
            probe.close()
        learner.send_signal(signal.SIGKILL)
        learner.wait(DDS_TIMEOUT)
        rc = started["session_manager"].wait(timeout=900)
        assert rc == 0, group.output(started["session_manager"])
        for name in ("orthosis_sim_node", "phase_estimator", "impedance_controller", "session_recorder"):
            assert started[name].poll() is None, f"{name} died:\n{group.output(started[name])}"
    finally:
        group.stop_all(timeout=15)
    data = read_bag(tmp_path / "bag")
    plan = Plan.from_json(data["msgs"][PLAN_TOPIC][0][1].data)
    t1 = plan.bout("T-1")
    diag = [(t, st) for t, arr in data["msgs"][DIAGNOSTICS_TOPIC] for st in arr.status
            if st.name.endswith("impedance_controller")]
    silent = [st for t, st in diag if "learner silent" in st.message]
    assert silent, "the impedance node never said on /diagnostics that the learner is silent"
    # After the kill the impedance node still answers every sample, with the last landscape in T-1.
    cmds = data["msgs"][TORQUE_COMMAND_TOPIC]
    samples = data["msgs"][JOINT_STATES_TOPIC]
    assert len(cmds) == len(samples)
    late_t1 = [c for _, c in cmds if t1.end - 5.0 <= stamp_ns(c) * 1e-9 < t1.end]
    assert late_t1 and any(abs(c.effort[0]) > 0.0 for c in late_t1), "no assistance after the learner died"
