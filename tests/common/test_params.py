"""gait_common.params: parameter files refused in one line naming file, node and key, before any
node starts (issue 19, rows 1, 2 and 4); each node's PARAMETERS is what the node really declares."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from gait_common.config import ConfigError, did_you_mean
from gait_common.params import NodeParams, check_session, read_params_file

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"

#: node → (module with PARAMETERS, node class, its config file), as ./run_session.sh starts them
NODES = {
    "orthosis_sim": ("orthosis_sim.sim_node", "SimNode", "orthosis_sim.yaml"),
    "phase_estimator": ("gait_phase.phase_estimator_node", "PhaseEstimatorNode", "gait_phase.yaml"),
    "impedance_controller": ("pi2aan_controller.impedance_node", "ImpedanceControllerNode", "pi2aan.yaml"),
    "pi2aan_learner": ("pi2aan_controller.learner_node", "LearnerNode", "pi2aan.yaml"),
    "orthosis_driver": ("safe_orthosis_driver.driver_node", "OrthosisDriver", "driver.yaml"),
    "osl_driver": ("osl_orthosis_driver.osl_node", "OslDriver", "osl_driver.yaml"),
    "session_recorder": ("session_bag.recorder_node", "SessionRecorder", "session.yaml"),
    "session_manager": ("training_session.session_manager_node", "SessionManagerNode", "session.yaml"),
}


def schema(node: str) -> NodeParams:
    import importlib

    return importlib.import_module(NODES[node][0]).PARAMETERS


def write(path: Path, text: str) -> str:
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize(("text", "expect"), [
    ("a: [1, 2\n", "not valid YAML at line 2"),
    ("- 1\n- 2\n", "the file holds list; expected a mapping of node names"),
    ("", "the file holds nothing"),
    ("n:\n  params: {a: 1}\n", "section 'n' holds params; expected only 'ros__parameters'"),
    ("n:\n  ros__parameters: [1]\n", "'n.ros__parameters' is a list; expected a mapping"),
    ("n:\n  ros__parameters: {seed: 99999999999999999999999}\n", "out of range; expected an integer in"),
    ("n:\n  ros__parameters: {x: [[1]]}\n", "a flat list"),
    ("n:\n  ros__parameters: {x: }\n", "has no value"),
])
def test_a_bad_file_is_one_line_naming_it(tmp_path, text, expect):
    path = write(tmp_path / "p.yaml", text)
    with pytest.raises(ConfigError) as err:
        read_params_file(path)
    msg = str(err.value)
    assert msg.startswith(path) and expect in msg and "\n" not in msg, msg


def test_a_missing_file_and_a_folder(tmp_path):
    with pytest.raises(ConfigError, match=r"nope\.yaml: no such parameter file"):
        read_params_file(tmp_path / "nope.yaml")
    with pytest.raises(ConfigError, match="is a directory"):
        read_params_file(tmp_path)


def test_nested_keys_are_dotted_as_rcl_reads_them():
    pf = read_params_file(CONFIG / "session.yaml")
    assert pf.own("session_manager")["paper.bsln_s"] == 300.0
    assert pf.own("/session_manager") == pf.own("session_manager")


def test_did_you_mean():
    assert did_you_mean("tau_maxx_nm", ["tau_max_nm", "target_samples"]) == "did you mean 'tau_max_nm'?"
    assert did_you_mean("zzz", ["a", "b"]) == "expected one of a, b"


def session_nodes(cfg: Path, overlay: str | None = None, plant: str = "sim") -> list:
    names = ["phase_estimator", "impedance_controller", "pi2aan_learner", "session_recorder", "session_manager"]
    names.insert(0, {"sim": "orthosis_sim", "osl": "osl_driver"}.get(plant, "orthosis_driver"))
    return [(schema(n), [str(cfg / NODES[n][2])] + ([overlay] if overlay else [])) for n in names]


def test_the_shipped_config_passes(tmp_path):
    merged = check_session(session_nodes(CONFIG), [("impedance_controller.tau_max_nm", "orthosis_sim.torque_limit_nm")])
    assert merged["impedance_controller"]["tau_max_nm"] == 5.0
    assert merged["impedance_controller"]["P"] == 10  # from /**
    assert merged["session_manager"]["short.bsln_s"] == 60.0


def test_the_shipped_osl_config_passes():
    """./run_session.sh --plant osl's preflight: the opensourceleg driver's file, its limit over tau_max."""
    merged = check_session(session_nodes(CONFIG, plant="osl"),
                           [("impedance_controller.tau_max_nm", "osl_driver.torque_limit_nm")])
    assert merged["osl_driver"]["torque_limit_nm"] == 10.0 and merged["osl_driver"]["gear_ratio"] == 41.5


def edited(tmp_path: Path, file: str, node: str, **changes) -> Path:
    cfg = tmp_path / "config"
    if not cfg.exists():
        import shutil

        shutil.copytree(CONFIG, cfg)
    data = yaml.safe_load((cfg / file).read_text())
    data[node]["ros__parameters"].update(changes)
    (cfg / file).write_text(yaml.safe_dump(data))
    return cfg


def test_row2_a_misspelt_key_is_refused_with_did_you_mean(tmp_path):
    cfg = tmp_path / "config"
    import shutil

    shutil.copytree(CONFIG, cfg)
    text = (cfg / "pi2aan.yaml").read_text().replace("tau_max_nm: 5.0", "tau_maxx_nm: 99.0")
    (cfg / "pi2aan.yaml").write_text(text)
    with pytest.raises(ConfigError) as err:
        check_session(session_nodes(cfg))
    assert str(err.value) == (f"{cfg / 'pi2aan.yaml'} (impedance_controller): unknown parameter 'tau_maxx_nm'; "
                              "did you mean 'tau_max_nm'?")


def test_a_misspelt_wildcard_key_and_a_misspelt_section(tmp_path):
    cfg = edited(tmp_path, "pi2aan.yaml", "/**", kernel_distanse="plain")
    with pytest.raises(ConfigError, match=r"\(/\*\*\): unknown parameter 'kernel_distanse'.*did you mean "
                                          r"'kernel_distance'"):
        check_session(session_nodes(cfg))
    data = yaml.safe_load((CONFIG / "pi2aan.yaml").read_text())
    data["impedance_controler"] = data.pop("impedance_controller")
    (cfg / "pi2aan.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"section 'impedance_controler' is no node of this session; did you mean "
                                          r"'impedance_controller'"):
        check_session(session_nodes(cfg))


def test_values_are_checked_as_the_node_would(tmp_path):
    cfg = edited(tmp_path, "gait_phase.yaml", "phase_estimator", harmonics=11)
    with pytest.raises(ConfigError, match=r"gait_phase.yaml \(phase_estimator\).*'harmonics' = 11: expected an "
                                          r"integer in \[1, 10\]"):
        check_session(session_nodes(cfg))
    cfg = edited(tmp_path, "gait_phase.yaml", "phase_estimator", harmonics=5, nu_phi=10)  # an int for a double
    with pytest.raises(ConfigError, match="write it with a decimal point"):
        check_session(session_nodes(cfg))


def test_row4_tau_max_above_the_plant_limit(tmp_path):
    cfg = edited(tmp_path, "pi2aan.yaml", "impedance_controller", tau_max_nm=40.0)
    rule = [("impedance_controller.tau_max_nm", "orthosis_sim.torque_limit_nm"),
            ("impedance_controller.tau_max_nm", "orthosis_driver.torque_limit_nm")]
    with pytest.raises(ConfigError, match=r"pi2aan.yaml \(impedance_controller\): tau_max_nm = 40.0 is above "
                                          r"orthosis_sim's torque_limit_nm = 10.0"):
        check_session(session_nodes(cfg), rule)
    with pytest.raises(ConfigError, match="above orthosis_driver's torque_limit_nm = 10.0"):
        check_session(session_nodes(cfg, plant="driver"), rule, other_nodes=["board_emulator"])
    cfg = edited(tmp_path, "pi2aan.yaml", "impedance_controller", tau_max_nm=10.0)
    check_session(session_nodes(cfg), rule)  # equal is allowed


def test_the_simulator_saturates_at_its_limit():
    """A plant fed 40 N·m moves exactly as one fed its 10 N·m limit (the same state and seed)."""
    from orthosis_sim.simulation import SimConfig, Simulation

    # three plants of the same config and seed (the compiled Simulation cannot be deep-copied)
    a, b, c = (Simulation(SimConfig(), seed=3) for _ in range(3))
    for _ in range(200):
        sa, sb, sc = a.step(40.0), b.step(10.0), c.step(9.0)
    assert sa.angle_rad == sb.angle_rad and sa.torque_nm == sb.torque_nm
    assert sc.angle_rad != sb.angle_rad  # below the limit, the command matters


def test_every_node_declares_exactly_its_parameters(tmp_path):
    """PARAMETERS (what the preflight checks) equals what each node declares when it starts."""
    code = (
        "import importlib, json, sys, rclpy\n"
        "out = {}\n"
        "for name, (mod, cls) in json.loads(sys.argv[1]).items():\n"
        "    rclpy.init(args=['x', '--ros-args', '-p', 'output_dir:=" + str(tmp_path) + "']"
        " if name == 'session_recorder' else None)\n"
        "    m = importlib.import_module(mod)\n"
        "    node = getattr(m, cls)()\n"
        "    p = m.PARAMETERS\n"
        "    out[name] = [sorted(node._parameters), sorted(p.names()), p.node == node.get_name()]\n"
        "    node.destroy_node(); rclpy.shutdown()\n"
        "print(json.dumps(out))\n"
    )
    nodes = {n: (m, c) for n, (m, c, _) in NODES.items() if n != "orthosis_driver"}  # the driver binds UDP ports
    r = subprocess.run([sys.executable, "-c", code, json.dumps(nodes)], capture_output=True, text=True, timeout=120,
                       env=dict(os.environ), cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    found = json.loads(r.stdout.strip().splitlines()[-1])
    for name, (declared, listed, same_name) in found.items():
        assert declared == listed and same_name, (name, set(declared) ^ set(listed))
    from safe_orthosis_driver.config import DriverConfig

    assert schema("orthosis_driver").names() == {f for f in DriverConfig.describe()} | {"use_sim_time",
                                                                                        "start_type_description_service"}


def test_namespaced_and_wildcard_sections_are_a_nodes_own(tmp_path):
    """``/ns/name`` and ``/**/name`` are the node's sections as rcl reads them; ``/ns/*`` is shared."""
    cfg = tmp_path / "config"
    import shutil

    shutil.copytree(CONFIG, cfg)
    data = yaml.safe_load((cfg / "pi2aan.yaml").read_text())
    data["/**/impedance_controller"] = data.pop("impedance_controller")
    data["/orthosis/*"] = {"ros__parameters": {"deadband_deg": 1.0}}
    (cfg / "pi2aan.yaml").write_text(yaml.safe_dump(data))
    merged = check_session(session_nodes(cfg))
    assert merged["impedance_controller"]["tau_max_nm"] == 5.0
    data["/ns/impedance_controller"] = {"ros__parameters": {"tau_maxx_nm": 1.0}}
    (cfg / "pi2aan.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"unknown parameter 'tau_maxx_nm'; did you mean 'tau_max_nm'"):
        check_session(session_nodes(cfg))
    data["/ns/impedance_controler"] = data.pop("/ns/impedance_controller")
    (cfg / "pi2aan.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"section '/ns/impedance_controler' is no node of this session; did you "
                                          r"mean 'impedance_controller'"):
        check_session(session_nodes(cfg))
