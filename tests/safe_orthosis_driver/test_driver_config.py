"""config: driver.yaml loads, loopback only, cross-field rules, emulator command line."""

from __future__ import annotations

from pathlib import Path

import pytest

from gait_common.config import ConfigError
from safe_orthosis_driver.config import DriverConfig, EmulatorConfig
from safe_orthosis_driver.emulator_main import parse_args
from safe_orthosis_driver.link import UdpEndpoint


def test_driver_yaml_is_valid_and_equals_defaults(repo_root):
    cfg = DriverConfig.from_params_file(repo_root / "config" / "driver.yaml")
    # the file is the defaults, except a stale-stream timeout tolerant of the emulator on a busy machine
    assert cfg == DriverConfig(sensor_timeout_s=0.5)
    emu = EmulatorConfig.from_params_file(repo_root / "config" / "driver.yaml")
    assert (emu.host_port, emu.board_port) == (cfg.host_port, cfg.board_port)
    assert emu.sim_params_file == "orthosis_sim.yaml"


@pytest.mark.parametrize("field", ["board_address", "host_address"])
def test_non_loopback_refused_unless_explicit(field):
    with pytest.raises(ConfigError, match=f"'{field}' = '192.168.1.10': expected a loopback address"):
        DriverConfig(**{field: "192.168.1.10"})
    with pytest.raises(ConfigError, match="numeric IPv4"):
        DriverConfig(**{field: "myrio.local"})
    # constructing the config object is allowed when explicit; nothing is bound here
    assert DriverConfig(**{field: "192.168.1.10"}, allow_non_loopback=True).allow_non_loopback


def test_link_refuses_non_loopback():
    with pytest.raises(ConfigError, match="loopback"):
        UdpEndpoint(("127.0.0.1", 0), ("10.0.0.2", 5000), expect="sensor")


def test_cross_field_rules():
    with pytest.raises(ConfigError, match="angle_min_deg < angle_max_deg"):
        DriverConfig(angle_min_deg=10.0, angle_max_deg=5.0)
    with pytest.raises(ConfigError, match="different endpoints"):
        DriverConfig(host_port=47000, board_port=47000)
    with pytest.raises(ConfigError, match="'torque_limit_nm' = 0.0"):
        DriverConfig(torque_limit_nm=0.0)


def test_emulator_command_line_like_run_session(repo_root, tmp_path):
    cfg = parse_args(["--ros-args", "--params-file", str(repo_root / "config" / "driver.yaml"), "-p", "seed:=3",
                      "-p", "use_sim_time:=false"])
    assert cfg.seed == 3 and cfg.board_port == 47012
    assert Path(cfg.sim_params_file) == repo_root / "config" / "orthosis_sim.yaml"  # resolved next to driver.yaml
    overlay = repo_root / "config" / "driver.yaml"  # any file: an overlay without our section is skipped
    other = Path(tmp_path) / "overlay.yaml"
    other.write_text("orthosis_driver:\n  ros__parameters: {use_sim_time: false}\n")
    cfg = parse_args(["--ros-args", "--params-file", str(overlay), "--params-file", str(other)])
    assert cfg.to_dict() == {**EmulatorConfig.from_params_file(overlay).to_dict(),
                             "sim_params_file": str(repo_root / "config" / "orthosis_sim.yaml")}
    with pytest.raises(ConfigError, match="no section for node 'board_emulator'"):
        parse_args(["--ros-args", "--params-file", str(other)])
    cfg = parse_args(["--loss", "0.2", "--control-port", "0", "--plant=standin", "--delay-s", "0"])
    assert cfg.loss == 0.2 and cfg.plant == "standin" and cfg.delay_s == 0.0
    with pytest.raises(ConfigError, match="unknown option '--bogus'"):
        parse_args(["--bogus", "1"])
    with pytest.raises(ConfigError, match="'loss' = 2.0"):
        parse_args(["--loss", "2.0"])


def test_emulator_takes_its_files_as_a_plain_process_and_as_a_node(repo_root):
    """``--params-file F --seed 4`` (a plain process) and ``--ros-args --params-file F -p seed:=5`` (as
    run_session.sh starts it) read the same file; the ROS arguments come last and win."""
    driver = str(repo_root / "config" / "driver.yaml")
    plain = parse_args(["--params-file", driver, "--seed", "4"])
    assert plain.seed == 4 and plain.board_port == 47012
    both = parse_args(["--params-file", driver, "--seed", "4", "--ros-args", "-p", "seed:=5"])
    assert both.seed == 5 and both.to_dict() == {**plain.to_dict(), "seed": 5}
    with pytest.raises(ConfigError, match="-p: expected name:=value"):
        parse_args(["--ros-args", "-p", "seed=5"])
