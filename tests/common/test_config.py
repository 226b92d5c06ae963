"""gait_common.config: ranges, types, parameter files and their error messages."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from gait_common.config import Config, ConfigError, param
from gait_common.params import load_params_file


@dataclass(frozen=True)
class Example(Config):
    node_name = "example_node"
    P: int = param(10, lo=1, hi=100, doc="kernels")
    sigma: float = param(0.03, lo=0.0, lo_open=True, doc="noise")
    gamma: float = param(0.992, lo=0.0, hi=1.0, lo_open=True)
    weighting: str = param("paper", choices=("paper", "theodorou"))
    enabled: bool = param(True)
    lam: tuple[float, ...] = param((80.0, 5.0))
    names: tuple[str, ...] = param(("a", "b"))

    def check(self) -> None:
        if len(self.lam) != 2:
            raise ConfigError(f"parameter 'lam' = {self.lam}: expected 2 values")


def test_defaults_valid():
    cfg = Example()
    assert cfg.P == 10 and cfg.lam == (80.0, 5.0)


@pytest.mark.parametrize(
    "change, words",
    [
        ({"P": 0}, ["'P'", "[1, 100]"]),
        ({"P": 2.0}, ["'P'", "integer"]),
        ({"sigma": 0.0}, ["'sigma'", "(0.0, inf]"]),
        ({"sigma": -1.0}, ["'sigma'"]),
        ({"sigma": float("nan")}, ["'sigma'", "finite"]),
        ({"sigma": 2}, ["'sigma'", "decimal point"]),
        ({"gamma": 1.5}, ["'gamma'", "(0.0, 1.0]"]),
        ({"weighting": "other"}, ["'weighting'", "'paper'", "'theodorou'"]),
        ({"enabled": 1}, ["'enabled'", "bool"]),
        ({"lam": (1.0,)}, ["'lam'", "2 values"]),
        ({"lam": "ab"}, ["'lam'", "list"]),
        ({"names": ("a", 1)}, ["'names[1]'", "string"]),
    ],
)
def test_bad_values_refused_with_name_and_range(change, words):
    with pytest.raises(ConfigError) as err:
        Example(**change)
    for w in words:
        assert w in str(err.value)


def test_params_file_roundtrip(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    P: 3\n"
                 "example_node:\n  ros__parameters:\n    sigma: 0.1\n    lam: [1, 2.5]\n")
    cfg = Example.from_params_file(f)
    assert (cfg.P, cfg.sigma, cfg.lam) == (3, 0.1, (1.0, 2.5))


def test_params_file_errors_name_file_and_parameter(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("example_node:\n  ros__parameters:\n    sigmaa: 0.1\n")
    with pytest.raises(ConfigError, match="unknown parameter.*'sigmaa'.*p.yaml"):
        Example.from_params_file(f)
    f.write_text("other:\n  ros__parameters: {}\n")
    with pytest.raises(ConfigError, match="no section for node 'example_node'"):
        load_params_file(f, "example_node")
    with pytest.raises(ConfigError, match="no such parameter file"):
        load_params_file(tmp_path / "missing.yaml", "x")
    f.write_text("a: [\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_params_file(f, "x")


def test_describe_has_ranges():
    d = Example.describe()
    assert d["P"]["range_text"] == "in [1, 100]"
    assert d["weighting"]["range_text"] == "one of 'paper', 'theodorou'"
