"""study.run_command maps only what is the user's to exit 2: a bug's ValueError keeps its traceback."""

from __future__ import annotations

import pytest

from gait_common.config import ConfigError
from insilico_study.study import run_command


def raise_(exc: BaseException):
    def body() -> None:
        raise exc
    return body


def test_configuration_and_an_out_in_the_way_are_exit_2_in_one_line(capsys):
    assert run_command("pi2aan-x", raise_(ConfigError("--seed -1: expected >= 0"))) == 2
    assert capsys.readouterr().err == "pi2aan-x: --seed -1: expected >= 0\n"
    assert run_command("pi2aan-x", raise_(FileExistsError("out/bags/subject_00 exists"))) == 2
    assert capsys.readouterr().err == "pi2aan-x: out/bags/subject_00 exists\n"


def test_any_other_value_error_is_not_called_configuration():
    with pytest.raises(ValueError, match="a bug"):
        run_command("pi2aan-x", raise_(ValueError("a bug, not an option")))


def test_done_is_0():
    assert run_command("pi2aan-x", lambda: None) == 0
