"""Validated configuration dataclasses and ROS 2 parameter files, without rclpy.

Every node and every in-process harness of the workspace reads its configuration
through this module, so that both run the same values and refuse the same bad
ones (DESIGN.md, "Conventions"). A configuration is a frozen dataclass whose
fields are declared with :func:`param`: a default, an allowed range or set of
choices and a one-line description. The range is used three times: to validate
values here, to build the ROS 2 ``ParameterDescriptor`` of the node
(:mod:`gait_common.node_runtime`), and to write the error message a user sees.

Example::

    @dataclass(frozen=True)
    class OscillatorConfig(Config):
        harmonics: int = param(3, lo=1, hi=10, doc="number of harmonics")
        nu_phi: float = param(20.0, lo=0.0, lo_open=True, doc="phase gain")

    cfg = OscillatorConfig.from_params_file("config/gait_phase.yaml", "phase_estimator")
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, TypeVar

__all__ = [
    "Config",
    "ConfigError",
    "param",
    "did_you_mean",
    "default_config_dir",
]


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """``"did you mean 'x'?"`` for the closest candidate, else the list of what is accepted."""
    cands = sorted(set(candidates))
    close = difflib.get_close_matches(name, cands, n=1, cutoff=0.6)
    if close:
        return f"did you mean '{close[0]}'?"
    return "expected one of " + ", ".join(cands)


class ConfigError(ValueError):
    """A configuration value is missing, of the wrong type or out of range.

    The message always names the parameter and says what is allowed.
    """


def param(
    default: Any,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    choices: Sequence[Any] | None = None,
    doc: str = "",
    unit: str = "",
) -> Any:
    """Declare a configuration field with its allowed range (inclusive unless ``*_open``)."""
    meta = {
        "lo": lo,
        "hi": hi,
        "lo_open": lo_open,
        "hi_open": hi_open,
        "choices": tuple(choices) if choices is not None else None,
        "doc": doc,
        "unit": unit,
    }
    if isinstance(default, (list, tuple)):
        return field(default_factory=lambda d=tuple(default): d, metadata=meta)
    return field(default=default, metadata=meta)


def _range_text(meta: Mapping[str, Any]) -> str:
    if meta.get("choices") is not None:
        return "one of " + ", ".join(repr(c) for c in meta["choices"])
    lo, hi = meta.get("lo"), meta.get("hi")
    left = "(" if meta.get("lo_open") else "["
    right = ")" if meta.get("hi_open") else "]"
    if lo is None and hi is None:
        return "any value"
    return f"in {left}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{right}"


def _check_number(name: str, value: float, meta: Mapping[str, Any], expected: str) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"parameter '{name}' = {value!r}: expected a finite "
                          f"{expected.removeprefix('a ').removeprefix('an ')} {_range_text(meta)}")
    lo, hi = meta.get("lo"), meta.get("hi")
    bad = (
        (lo is not None and (value <= lo if meta.get("lo_open") else value < lo))
        or (hi is not None and (value >= hi if meta.get("hi_open") else value > hi))
    )
    if bad:
        raise ConfigError(f"parameter '{name}' = {value!r}: expected {expected} {_range_text(meta)}")


def _coerce(name: str, value: Any, ftype: Any, meta: Mapping[str, Any]) -> Any:
    """Check one value against its field type and range; return it in canonical form."""
    if isinstance(ftype, str):
        tname = ftype
    elif isinstance(ftype, type):
        tname = ftype.__name__
    else:  # a generic alias such as tuple[float, ...]
        tname = str(ftype)
    tname = tname.replace("typing.", "").replace(" ", "")
    if tname == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"parameter '{name}' = {value!r}: expected a bool (true or false)")
        return value
    if tname == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"parameter '{name}' = {value!r}: expected an integer {_range_text(meta)}")
        _check_number(name, value, meta, "an integer")
        return value
    if tname == "float":
        # A ROS 2 double parameter refuses an integer literal; so do we, so that a
        # file accepted here is also accepted by a node started with --params-file.
        if isinstance(value, bool) or not isinstance(value, float):
            raise ConfigError(
                f"parameter '{name}' = {value!r}: expected a floating-point number {_range_text(meta)}"
                + (" (write it with a decimal point, e.g. 2.0)" if isinstance(value, int) else "")
            )
        _check_number(name, value, meta, "a number")
        return value
    if tname == "str":
        if not isinstance(value, str):
            raise ConfigError(f"parameter '{name}' = {value!r}: expected a string {_range_text(meta)}")
        if meta.get("choices") is not None and value not in meta["choices"]:
            raise ConfigError(f"parameter '{name}' = {value!r}: expected {_range_text(meta)}")
        return value
    if tname.startswith("tuple"):
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
            raise ConfigError(f"parameter '{name}' = {value!r}: expected a list")
        inner = "str" if "str" in tname else "int" if "int" in tname else "float"
        if inner == "str":
            return tuple(_coerce(f"{name}[{i}]", v, "str", {**meta, "choices": None}) for i, v in enumerate(value))
        out = []
        for i, v in enumerate(value):
            if inner == "float" and isinstance(v, int) and not isinstance(v, bool):
                v = float(v)  # list entries: ROS 2 double arrays refuse mixed lists anyway
            out.append(_coerce(f"{name}[{i}]", v, inner, meta))
        return tuple(out)
    raise ConfigError(f"parameter '{name}': unsupported field type {tname}")


C = TypeVar("C", bound="Config")


@dataclass(frozen=True)
class Config:
    """Base class: validates every field against its :func:`param` range on creation.

    Subclasses add cross-field rules by overriding :meth:`check` (raise
    :class:`ConfigError` naming the parameters).
    """

    #: the node name under which this configuration sits in a parameter file
    node_name: ClassVar[str] = ""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            object.__setattr__(self, f.name, _coerce(f.name, value, f.type, f.metadata))
        self.check()

    def check(self) -> None:
        """Cross-field rules; the default has none."""

    # ---- construction --------------------------------------------------------------
    @classmethod
    def from_mapping(cls: type[C], values: Mapping[str, Any], *, source: str = "") -> C:
        """Build from a mapping; unknown keys are refused (they are usually typos)."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - names)
        where = f" in {source}" if source else ""
        if len(unknown) == 1:
            raise ConfigError(f"unknown parameter '{unknown[0]}'{where}; {did_you_mean(unknown[0], names)}")
        if unknown:
            raise ConfigError(
                f"unknown parameter(s) {', '.join(repr(u) for u in unknown)}{where}; "
                f"{cls.__name__} accepts: {', '.join(sorted(names))}"
            )
        try:
            return cls(**dict(values))
        except ConfigError as exc:
            raise ConfigError(f"{exc}{where}") from None

    @classmethod
    def from_params_file(cls: type[C], path: str | Path, node_name: str | None = None) -> C:
        """Read the ``node_name: ros__parameters:`` section of a ROS 2 parameter file."""
        from .params import load_params_file  # the one reader of parameter files, built on this module

        node = node_name or cls.node_name
        section = load_params_file(path, node)
        return cls.from_mapping(section, source=f"{path} ({node})")

    def replace(self: C, **changes: Any) -> C:
        """A copy with some fields changed, validated again."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def part(self, cls: type[C]) -> C:
        """The ``cls`` this configuration holds: its fields of that class (a node's Config is made of
        the cores' Configs, e.g. SimNodeConfig of SimConfig and StepperConfig)."""
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in self.to_dict().items() if k in names})

    @classmethod
    def describe(cls) -> dict[str, dict[str, Any]]:
        """Field name → metadata (range, doc, unit, default), for descriptors and docs."""
        out: dict[str, dict[str, Any]] = {}
        for f in dataclasses.fields(cls):
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
            out[f.name] = dict(f.metadata, type=str(f.type), default=default, range_text=_range_text(f.metadata))
        return out


def misspelt_section(sections: Iterable[str], node_name: str) -> str | None:
    """A section named almost like ``node_name`` but not it (``/left/phase_estimatr``): a typo
    that rcl and this reader would silently ignore, leaving the defaults running. None if none."""
    name = node_name.strip("/").rsplit("/", 1)[-1]
    for section in sections:
        last = str(section).rstrip("/").rsplit("/", 1)[-1]
        if last not in ("*", "**", "", name) and difflib.get_close_matches(last, [name], n=1, cutoff=0.8):
            return str(section)
    return None


def default_config_dir(package: str, module_file: str | Path) -> Path:
    """Where a command finds the workspace's parameter files when not given ``--config``.

    A module run from a checkout (``<ws>/src/<package>/<package>/x.py``, an editable or symlinked
    install) reads the checkout's ``config/``, the files a user edits; an installed package (colcon,
    ament) reads its share folder, ``share/<package>/config``. Neither found: the share folder's
    path, which the command then names as missing (pass ``--config``).
    """
    here = Path(module_file).resolve()
    if len(here.parents) > 3 and here.parents[2].name == "src":
        checkout = here.parents[3] / "config"
        if checkout.is_dir():
            return checkout
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(package)) / "config"
    except (ImportError, LookupError, OSError, ValueError):  # not installed with ament, or no AMENT_PREFIX_PATH
        return Path(sys.prefix) / "share" / package / "config"
