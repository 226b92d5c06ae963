"""ROS 2 parameter files read and checked before any node starts, without rclpy.

rcl reads ``--params-file`` inside ``rclpy.init``: a missing file, malformed YAML or a list where a
mapping belongs ends in a 16-line ``RCLError`` traceback, and a misspelt key is silently ignored (the
node runs its default). This module refuses each in one line naming file, node and key, in two places:

- :func:`gait_common.node_runtime.run_node` checks the files of its own command line before
  ``rclpy.init`` and, once the node exists, every key of its own sections against the
  parameters it declared (a node started on its own);
- :func:`check_session` (``./run_session.sh``'s preflight, training_session.session_script; also
  ``python -m gait_common.params`` for files of one's own) checks every node's files and the
  session overlay against each node's :class:`NodeParams` before any process starts, values
  included (types, ranges, integers that fit ROS 2's int64), and cross-node limits such as the
  controller's τ_max against the plant's torque limit (``--at-most``).

Keys of ``/**`` apply to every node reading the file: unknown only if no node reading it declares them.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import math
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .config import Config, ConfigError, did_you_mean, misspelt_section

__all__ = [
    "BUILTIN_PARAMETERS",
    "NodeParams",
    "ParamsFile",
    "check_session",
    "flatten",
    "did_you_mean",
    "load_params_file",
    "read_params_file",
    "ros_arguments",
]

#: parameters every rclpy node declares itself
BUILTIN_PARAMETERS = frozenset({"use_sim_time", "start_type_description_service"})
INT64_MIN, INT64_MAX = -(2**63), 2**63 - 1
WILDCARD = "/**"


def flatten(values: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings become dotted names, as rcl reads them (``paper: {bsln_s: 1.0}`` → ``paper.bsln_s``)."""
    out: dict[str, Any] = {}
    for k, v in values.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, name + "."))
        else:
            out[name] = v
    return out


def _check_value(where: str, name: str, value: Any) -> None:
    """What rcl itself refuses (or, for a huge integer, silently reads as something else)."""
    items = value if isinstance(value, list) else [value]
    if value is None:
        raise ConfigError(f"{where}: parameter '{name}' has no value; expected a bool, number, string or list")
    for v in items:
        if isinstance(v, bool):
            continue
        if isinstance(v, int) and not INT64_MIN <= v <= INT64_MAX:
            raise ConfigError(f"{where}: parameter '{name}' = {v}: out of range; expected an integer in "
                              f"[{INT64_MIN}, {INT64_MAX}] (ROS 2 int64)")
        if isinstance(v, float) and not math.isfinite(v) and not isinstance(value, list):
            continue  # a Config refuses it with its own range text
        if isinstance(v, (list, dict)) or v is None:
            raise ConfigError(f"{where}: parameter '{name}' = {value!r}; expected a bool, number, string "
                              "or a flat list of one of them")


def node_of(section: str) -> str:
    """The node name a section names: its last path component (``/ns/name``, ``/**/name`` → ``name``);
    "" for a section shared by every node (``/**``, ``/*``, ``/ns/*``)."""
    last = section.rstrip("/").rsplit("/", 1)[-1]
    return "" if last in ("*", "**", "") else last


@dataclass(frozen=True)
class ParamsFile:
    """One parameter file, its shape checked: section (as written) → flat parameters.

    A section is a node's (``name``, ``/name``, ``/ns/name``, ``/**/name``) or shared (``/**``).
    Namespaces are not told apart: a node's sections are those ending in its name.
    """

    path: str
    sections: dict[str, dict[str, Any]]

    def wildcard(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for section, params in self.sections.items():
            if not node_of(section):
                out.update(params)
        return out

    def own(self, node: str) -> dict[str, Any]:
        name = node_of(node)
        out: dict[str, Any] = {}
        for section, params in self.sections.items():
            if node_of(section) == name:
                out.update(params)
        return out

    def nodes(self) -> set[str]:
        """The node names the file has a section for."""
        return {node_of(s) for s in self.sections} - {""}

    def for_node(self, node: str) -> dict[str, Any]:
        """What the node reads from this file: the shared sections overridden by its own."""
        return {**self.wildcard(), **self.own(node)}


def read_params_file(path: str | Path) -> ParamsFile:
    """Read a ROS 2 parameter file; raise ConfigError naming the file and what is wrong with it."""
    p = str(path)
    try:
        text = Path(path).read_text()
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such parameter file; expected a YAML file of node sections") from None
    except IsADirectoryError:
        raise ConfigError(f"{p}: is a directory; expected a YAML parameter file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: cannot be read ({exc}); expected a readable UTF-8 YAML file") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise ConfigError(f"{p}: not valid YAML{at} ({problem}); expected a mapping of node names to "
                          "'ros__parameters'") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: the file holds {type(data).__name__ if data is not None else 'nothing'}; "
                          "expected a mapping of node names to 'ros__parameters'")
    sections: dict[str, dict[str, Any]] = {}
    for key, section in data.items():
        node = str(key)
        if not isinstance(section, dict) or set(section) != {"ros__parameters"}:
            got = ", ".join(map(str, section)) if isinstance(section, dict) else type(section).__name__
            raise ConfigError(f"{p}: section '{key}' holds {got or 'nothing'}; expected only 'ros__parameters'")
        params = section["ros__parameters"]
        if params is None:
            params = {}
        if not isinstance(params, dict):
            raise ConfigError(f"{p}: '{key}.ros__parameters' is a {type(params).__name__}; expected a mapping "
                              "of parameter names to values")
        flat = flatten(params)
        for name, value in flat.items():
            _check_value(f"{p} ({node})", name, value)
        sections.setdefault(node, {}).update(flat)
    return ParamsFile(p, sections)


def load_params_file(path: str | Path, node_name: str) -> dict[str, Any]:
    """The parameters one node reads from a parameter file, as ``--params-file`` gives them: the
    ``/**`` sections overridden by the node's own (nested names dotted: ``short.bsln_s``).

    Raises ConfigError for a bad file, for a file without a section for the node, and for a section
    named almost like it (``phase_estimatr``: rcl would silently ignore it)."""
    pf = read_params_file(path)
    typo = misspelt_section(pf.sections, node_name)
    if typo is not None:
        raise ConfigError(f"parameter file {path}: section '{typo}' names no node; did you mean "
                          f"'{node_name.lstrip('/')}'?")
    if node_of(node_name) not in pf.nodes():
        raise ConfigError(f"parameter file {path} has no section for node '{node_name}' "
                          f"(found: {', '.join(pf.sections)})")
    return pf.for_node(node_name)


def ros_arguments(argv: Sequence[str]) -> tuple[list[str], dict[str, Any]]:
    """The ``--params-file`` files and the ``-p``/``--param name:=value`` values (read as YAML, as rcl
    reads them) of the ROS arguments in ``argv`` (after ``--ros-args``, up to ``--``).

    The one reader of a node's ROS command line: the node runtime checks these before rclpy.init,
    and the board emulator, a plain process, configures itself from them. ConfigError for a ``-p``
    without ``:=``."""
    files: list[str] = []
    values: dict[str, Any] = {}
    in_ros = False
    i = 0
    while i < len(argv):
        a = argv[i]
        if a == "--ros-args":
            in_ros = True
        elif a == "--":
            in_ros = False
        elif in_ros and a == "--params-file" and i + 1 < len(argv):
            files.append(argv[i + 1])
            i += 1
        elif in_ros and a in ("-p", "--param"):
            name, sep, text = argv[i + 1].partition(":=") if i + 1 < len(argv) else ("", "", "")
            if not sep:
                raise ConfigError(f"{a}: expected name:=value")
            try:
                values[name] = yaml.safe_load(text)
            except yaml.YAMLError:
                values[name] = text
            i += 1
        i += 1
    return files, values


@dataclass(frozen=True)
class NodeParams:
    """The parameters a node declares: Config dataclasses (each with a name prefix) and extra names.

    Each node module defines one as ``PARAMETERS``; tests/common/test_params.py checks that it
    equals what the node really declares.
    """

    node: str
    configs: tuple[tuple[type[Config], str], ...]
    extra: Mapping[str, Any] = dataclasses.field(default_factory=dict)  #: name → default (type check only)
    #: parameters naming another parameter file (relative: to the file that names it), read too
    file_keys: tuple[str, ...] = ()

    def names(self) -> set[str]:
        out = set(BUILTIN_PARAMETERS) | set(self.extra)
        for cls, prefix in self.configs:
            out |= {prefix + f.name for f in dataclasses.fields(cls)}
        return out

    def check(self, values: Mapping[str, Any], where: str) -> dict[str, Config]:
        """Refuse unknown names (with a "did you mean") and bad values; the validated configs by prefix."""
        names = self.names()
        for key in values:
            if key not in names:
                raise ConfigError(f"{where}: unknown parameter '{key}' of node '{self.node}'; "
                                  f"{did_you_mean(key, names)}")
        for key, default in self.extra.items():
            if key in values and type(values[key]) is not type(default):
                raise ConfigError(f"{where}: parameter '{key}' = {values[key]!r}; expected a "
                                  f"{type(default).__name__} like {default!r}")
        out: dict[str, Config] = {}
        for cls, prefix in self.configs:
            fields = {f.name for f in dataclasses.fields(cls)}
            mine = {k[len(prefix):]: v for k, v in values.items() if k.startswith(prefix) and k[len(prefix):] in fields}
            try:
                out[prefix] = cls.from_mapping(mine)
            except ConfigError as exc:
                under = f" (under '{prefix.rstrip('.')}')" if prefix else ""
                raise ConfigError(f"{where}: node '{self.node}'{under}: {exc}") from None
        return out


def _load_schema(spec: str) -> NodeParams:
    """``package.module`` (its ``PARAMETERS``) or ``package.module:ATTR``."""
    mod, _, attr = spec.partition(":")
    try:
        schema = getattr(importlib.import_module(mod), attr or "PARAMETERS")
    except (ImportError, AttributeError) as exc:
        raise ConfigError(f"{spec}: no parameter schema ({exc}); expected a module with PARAMETERS") from None
    from gait_common.params import NodeParams as Schema  # under ``python -m`` this module is __main__

    if not isinstance(schema, Schema):
        raise ConfigError(f"{spec}: PARAMETERS is a {type(schema).__name__}; expected a NodeParams")
    return schema


def check_session(nodes: Sequence[tuple[NodeParams, Sequence[str]]],
                  at_most: Sequence[tuple[str, str]] = (),
                  other_nodes: Iterable[str] = ()) -> dict[str, dict[str, Any]]:
    """Check every node's parameter files as rcl would merge them; return node → merged values.

    ``nodes``: (schema, files in command-line order: later files win). ``at_most``: pairs
    ("node.key", "node.key") whose first value must not exceed the second, for nodes of the session
    (a pair naming a node that is not in it is skipped). ``other_nodes``: nodes not started whose
    sections a file may hold (the session overlay has one for every node). Raises ConfigError.
    """
    files: dict[str, ParamsFile] = {}
    readers: dict[str, list[NodeParams]] = {}
    for schema, paths in nodes:
        for path in paths:
            if path not in files:
                files[path] = read_params_file(path)
            readers.setdefault(path, []).append(schema)
    for path, pf in files.items():
        _check_sections(path, pf, readers[path], other_nodes)
    merged: dict[str, dict[str, Any]] = {}
    origin: dict[tuple[str, str], str] = {}  # (node, key) → the file that set it
    for schema, paths in nodes:
        merged[schema.node] = _merge_node(schema, paths, files, origin)
    _check_at_most(nodes, merged, origin, at_most)
    return merged


def _check_sections(path: str, pf: ParamsFile, readers: list[NodeParams], other_nodes: Iterable[str]) -> None:
    """A section of a file that no node reading it is named after is ignored by every node: a typo;
    so is a ``/**`` key that no reader declares."""
    known = {s.node for s in readers} | set(other_nodes)
    for section in pf.sections:
        if node_of(section) and node_of(section) not in known:
            raise ConfigError(f"{path}: section '{section}' is no node of this session; "
                              f"{did_you_mean(node_of(section), known)}")
    accepted = set().union(*(s.names() for s in readers))
    for key in pf.wildcard():
        if key not in accepted:
            raise ConfigError(f"{path} ({WILDCARD}): unknown parameter '{key}' (no node reading this file "
                              f"declares it); {did_you_mean(key, accepted)}")


def _merge_node(schema: NodeParams, paths: Sequence[str], files: dict[str, ParamsFile],
                origin: dict[tuple[str, str], str]) -> dict[str, Any]:
    """One node's values from its files in order (later files win), each key and named file checked."""
    values: dict[str, Any] = {}
    names = schema.names()
    for path in paths:
        pf = files[path]
        for key in pf.own(schema.node):
            if key not in names:
                raise ConfigError(f"{path} ({schema.node}): unknown parameter '{key}'; "
                                  f"{did_you_mean(key, names)}")
        values.update({k: v for k, v in pf.wildcard().items() if k in names})
        values.update(pf.own(schema.node))
        origin.update({(schema.node, k): path for k in pf.for_node(schema.node) if k in names})
        for key in schema.file_keys:
            named = pf.for_node(schema.node).get(key)
            if isinstance(named, str) and named:
                target = Path(named) if Path(named).is_absolute() else Path(path).resolve().parent / named
                try:
                    read_params_file(target)
                except ConfigError as exc:
                    raise ConfigError(f"{path} ({schema.node}): parameter '{key}': {exc}") from None
    if not any(schema.node in files[p].nodes() for p in paths):
        raise ConfigError(f"{', '.join(paths)}: no section for node '{schema.node}'; expected "
                          f"'{schema.node}: {{ros__parameters: ...}}'")
    schema.check(values, f"{paths[0]} ({schema.node})")
    return values


def _check_at_most(nodes: Sequence[tuple[NodeParams, Sequence[str]]], merged: dict[str, dict[str, Any]],
                   origin: dict[tuple[str, str], str], at_most: Sequence[tuple[str, str]]) -> None:
    """Each ("node.key", "node.key") pair of nodes in the session: the first not above the second."""
    for lhs, rhs in at_most:
        a_node, _, a_key = lhs.partition(".")
        b_node, _, b_key = rhs.partition(".")
        if a_node not in merged or b_node not in merged:
            continue
        a = _value_or_default(nodes, merged, a_node, a_key)
        b = _value_or_default(nodes, merged, b_node, b_key)
        if a > b:
            a_at = origin.get((a_node, a_key), "default")
            b_at = origin.get((b_node, b_key), "default")
            raise ConfigError(f"{a_at} ({a_node}): {a_key} = {a} is above {b_node}'s {b_key} = {b} ({b_at}); "
                              f"expected {a_key} <= {b} (the plant cannot apply more)")


def _value_or_default(nodes: Sequence[tuple[NodeParams, Sequence[str]]], merged: Mapping[str, Mapping[str, Any]],
                      node: str, key: str) -> Any:
    if key in merged[node]:
        return merged[node][key]
    schema = next(s for s, _ in nodes if s.node == node)
    for cls, prefix in schema.configs:
        if key.startswith(prefix):
            for f in dataclasses.fields(cls):
                if prefix + f.name == key:
                    return f.default
    raise ConfigError(f"{node}: no parameter '{key}'; expected one of {', '.join(sorted(schema.names()))}")


def main(argv: list[str] | None = None) -> int:
    """``python -m gait_common.params --node NAME MODULE FILE[,FILE...] ... [--at-most A.key B.key]``."""
    ap = argparse.ArgumentParser(prog="params-check", description="check a session's parameter files")
    ap.add_argument("--node", nargs=3, action="append", default=[], metavar=("NAME", "MODULE", "FILES"),
                    help="a node, the module whose PARAMETERS it declares, its files (comma-separated, in order)")
    ap.add_argument("--at-most", nargs=2, action="append", default=[], metavar=("NODE.KEY", "NODE.KEY"),
                    help="the first value must not exceed the second (both nodes started)")
    ap.add_argument("--other-node", action="append", default=[], metavar="NAME",
                    help="a node not started whose section a file may hold")
    ap.add_argument("--prog", default="params-check", help="name in the error line")
    args = ap.parse_args(argv)
    try:
        nodes = []
        for name, module, paths in args.node:
            schema = _load_schema(module)
            if schema.node != name:
                schema = dataclasses.replace(schema, node=name)
            nodes.append((schema, [p for p in paths.split(",") if p]))
        check_session(nodes, [tuple(x) for x in args.at_most], args.other_node)
    except ConfigError as exc:
        print(f"{args.prog}: {exc}", file=sys.stderr, flush=True)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
