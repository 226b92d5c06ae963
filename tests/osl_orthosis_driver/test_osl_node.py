"""osl_driver as a process: help, and a bad parameter refused in one line with exit 2 before the device starts."""

from __future__ import annotations

import subprocess

import pytest
from rostest_utils import executable

pytestmark = pytest.mark.slow


def test_help_and_bad_parameters():
    out = subprocess.run([executable("osl_driver"), "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.startswith("usage: osl_driver")
    for arg, says in [("actuator_factory:=nope:make", "parameter 'actuator_factory' = 'nope:make': No module named"),
                      ("joint_sign:=0", "parameter 'joint_sign' = 0: expected 1 or -1"),
                      ("sim_params_file:=missing.yaml", "parameter 'sim_params_file' = 'missing.yaml': no such file"),
                      ("use_sim_time:=true", "parameter 'use_sim_time' = True: expected false")]:
        out = subprocess.run([executable("osl_driver"), "--ros-args", "-p", arg], capture_output=True, text=True,
                             timeout=60)
        assert out.returncode == 2 and says in out.stderr, (arg, out.stderr)
        assert out.stderr.strip().count("\n") == 0, out.stderr
