"""Node-side plumbing shared by every node: parameters from a Config dataclass, diagnostics.

Nodes stay thin (DESIGN.md): they declare the fields of their core's Config as
ROS 2 parameters with descriptors and ranges, read them back, and let the Config
validate. A bad value raises :class:`gait_common.config.ConfigError`, and
:func:`run_node` turns that into one clear line on stderr and exit code 2.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy_impl
from rclpy.node import Node
from rclpy.parameter import Parameter

from .config import Config, ConfigError, misspelt_section
from .params import ParamsFile, did_you_mean, read_params_file, ros_arguments
from .realtime import RT_PRIORITY_ENV, apply_rt_priority

#: what rclpy raises from a call on a node whose context was shut down under it (a signal during
#: shutdown): RCLError ("context is not valid"), InvalidHandle (a destroyed entity) and the
#: executor's ExternalShutdownException. Callers that stop quietly then catch these, nothing else.
SHUTDOWN_ERRORS: tuple[type[BaseException], ...] = (_rclpy_impl.RCLError, InvalidHandle, ExternalShutdownException)

C = TypeVar("C", bound=Config)

__all__ = ["RT_PRIORITY_ENV", "apply_rt_priority", "declare_config", "diagnostic_status", "publish_diagnostics",
           "run_node", "wants_help"]




def _descriptor(name: str, meta: dict[str, Any]) -> ParameterDescriptor:
    desc = ParameterDescriptor(name=name)
    text = meta.get("doc", "")
    if meta.get("unit"):
        text += f" [{meta['unit']}]"
    desc.description = f"{text} ({meta['range_text']})".strip()
    lo, hi = meta.get("lo"), meta.get("hi")
    tname = meta["type"]
    # Descriptor ranges are inclusive and need both ends; the Config check is the
    # authority (open ends, one-sided ranges), the descriptor is documentation for
    # `ros2 param describe`.
    if lo is not None and hi is not None and meta.get("choices") is None:
        if "float" in tname and "tuple" not in tname:
            desc.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
        elif tname.endswith("int") and isinstance(lo, int) and isinstance(hi, int):
            desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    return desc


def _ros_default(meta: dict[str, Any]) -> Any:
    """A field's default as rclpy declares it: a list for a tuple; for an empty one, the array's type
    (rclpy cannot tell the type of ``[]``, and a file's ``[a, b]`` would then be refused)."""
    default = meta["default"]
    if not isinstance(default, tuple):
        return default
    if default:
        return list(default)
    tname = meta["type"]
    return (Parameter.Type.STRING_ARRAY if "str" in tname else Parameter.Type.INTEGER_ARRAY if "int" in tname
            else Parameter.Type.DOUBLE_ARRAY)


def declare_config(node: Node, cls: type[C], prefix: str = "", **fixed: Any) -> C:
    """Declare every field of ``cls`` as a parameter of ``node`` and return the validated Config.

    Values come from the node's parameter overrides (``--params-file``, ``-p``),
    else the dataclass default. ``fixed`` gives values that are not parameters.
    ``prefix`` declares the fields as ``<prefix><field>`` (a nested mapping in the parameter
    file, e.g. ``paper: {bsln_s: 300.0}`` with prefix ``"paper."``).
    Raises ConfigError naming the parameter and its allowed range.
    """
    values: dict[str, Any] = {}
    for name, meta in cls.describe().items():
        if name in fixed:
            continue
        default = _ros_default(meta)
        try:
            param = node.declare_parameter(prefix + name, default, _descriptor(prefix + name, meta))
        except Exception as exc:  # type mismatch between the file and the default
            if not node.context.ok():  # a SIGINT/SIGTERM while the node starts: a stop, not a bad parameter
                raise ExternalShutdownException() from None
            raise ConfigError(
                f"parameter '{prefix}{name}' of node '{node.get_name()}': {exc}; "
                f"expected {meta['type']} {meta['range_text']}"
            ) from None
        value = param.value
        if value is None:  # an empty list, declared by its type only and not set
            value = ()
        if isinstance(value, list) or type(value).__name__ == "array":
            value = list(value)
        values[name] = value
    values.update(fixed)
    try:
        return cls.from_mapping(values)
    except ConfigError as exc:
        where = f" (under '{prefix.rstrip('.')}')" if prefix else ""
        raise ConfigError(f"node '{node.get_name()}'{where}: {exc}") from None


def diagnostic_status(node: Node, level: int | bytes, message: str, values: dict[str, Any]) -> DiagnosticStatus:
    """One DiagnosticStatus named after the node, values as strings.

    ``level`` is DiagnosticStatus.OK/WARN/ERROR/STALE (bytes in rclpy) or the same as an int.
    """
    return DiagnosticStatus(
        level=bytes([level]) if isinstance(level, int) else level,
        name=node.get_fully_qualified_name(),
        message=message,
        hardware_id=node.get_name(),
        values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()],
    )


def publish_diagnostics(node: Node, publisher, statuses: list[DiagnosticStatus]) -> None:
    msg = DiagnosticArray()
    msg.header.stamp = node.get_clock().now().to_msg()
    msg.status = statuses
    publisher.publish(msg)


N = TypeVar("N", bound=Node)


def drain(ex: Any, limit_s: float, quiet_s: float = 0.25, poll_s: float = 0.05) -> None:
    """Run callbacks until none has run for ``quiet_s`` (a spin_once that waits its whole timeout
    ran nothing), or ``limit_s`` have passed."""
    end = time.monotonic() + limit_s
    quiet_since = time.monotonic()
    while True:
        now = time.monotonic()
        if now >= end or now - quiet_since >= quiet_s:
            return
        ex.spin_once(timeout_sec=poll_s)
        if time.monotonic() - now < 0.9 * poll_s:
            quiet_since = time.monotonic()


def wants_help(argv: list[str]) -> bool:
    """``-h``/``--help`` among the program's own arguments (those before ``--ros-args``)."""
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    return any(a in ("-h", "--help") for a in own)


def check_declared(node: Node, files: list[ParamsFile], cli_names: list[str]) -> None:
    """Refuse a key of the node's own sections (or a ``-p`` name) that it did not declare.

    rcl ignores such a key: a misspelt ``tau_maxx_nm`` would leave the default running. Keys of
    ``/**`` are shared by several nodes and may be someone else's (the preflight checks them).
    """
    name = node.get_name()
    declared = [p.name for p in node._parameters.values()]  # noqa: SLF001 (rclpy has no public list)
    for pf in files:
        typo = misspelt_section(pf.sections, name)
        if typo is not None:
            raise ConfigError(f"{pf.path}: section '{typo}' names no node; did you mean '{name}'?")
        for key in pf.own(name):
            if not node.has_parameter(key):
                raise ConfigError(f"{pf.path} ({name}): unknown parameter '{key}'; {did_you_mean(key, declared)}")
    for key in cli_names:
        if not node.has_parameter(key):
            raise ConfigError(f"-p {key}: unknown parameter of node '{name}'; {did_you_mean(key, declared)}")


class _Stop(threading.Event):
    """Set by SIGINT/SIGTERM where the node handles its own signals; ``signum`` says which."""

    signum: int = signal.SIGINT

    def on_signal(self, signum: int, _frame: Any) -> None:
        self.signum = signum
        self.set()


def _init_rclpy(argv: list[str], stop: _Stop | None) -> str | None:
    """rclpy.init; with ``stop``, SIGINT/SIGTERM set it instead of rclpy's handlers shutting down.
    Returns None, or the first line of rcl's refusal of an argument (not its traceback)."""
    from rclpy.signals import SignalHandlerOptions

    try:
        if stop is None:
            rclpy.init(args=argv)
            return None
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except (_rclpy_impl.RCLError, _rclpy_impl.UnknownROSArgsError) as exc:
        text = str(exc).strip()
        return text.splitlines()[0] if text else type(exc).__name__
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, stop.on_signal)
    return None


def _destroy(node: Node | None) -> None:
    if node is not None:
        try:
            node.destroy_node()
        except SHUTDOWN_ERRORS:  # its context went first: nothing left to destroy
            pass
    if rclpy.ok():
        rclpy.try_shutdown()


def _spin(node: Node, executor: str, stop: _Stop, drain_s: float, own_signals: bool) -> Any:
    """Spin ``node`` until shutdown or ``stop``; then drain for up to ``drain_s``. Returns the executor."""
    if executor == "events":
        from rclpy.experimental import EventsExecutor

        ex: Any = EventsExecutor()
        ex.add_node(node)
        # EventsExecutor.spin() of the Jazzy wheels busy-loops without running callbacks
        # (seen on this machine, rclpy 7.1.6); spin_once in a loop works and keeps its CPU saving.
        while rclpy.ok() and not stop.is_set():
            ex.spin_once(timeout_sec=0.2 if drain_s > 0.0 else 0.5)
        if stop.is_set():
            drain(ex, drain_s)
        return ex
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    if own_signals:
        while rclpy.ok() and not stop.is_set():
            ex.spin_once(timeout_sec=0.2)
    else:
        ex.spin()
    return ex


def run_node(factory: Callable[[], N], args: list[str] | None = None, *, executor: str = "single", usage: str = "",
             drain_s: float = 0.0, on_stop: Callable[[N, int], int] | None = None) -> int:
    """Initialise rclpy, build the node, spin until Ctrl-C/SIGTERM; exit 2 on a bad parameter.

    ``executor`` is "single" (SingleThreadedExecutor) or "events" (the
    EventsExecutor, which halves CPU on this machine). With ``usage``, ``-h``/``--help`` prints it
    and returns 0 without starting ROS (colcon's test and users call every executable so).

    With ``drain_s`` > 0 (events executor), SIGINT/SIGTERM do not stop at once: the node first
    handles what has already arrived (until nothing has come for 0.25 s, at most ``drain_s``), so a
    recorder stopped right after the rest of the graph keeps the messages still queued for it.

    With ``on_stop``, SIGINT/SIGTERM call ``on_stop(node, signal number)`` while the node can
    still publish (a session manager marks its session partial), and its result is the exit code;
    what it published is given 0.5 s to leave.
    """
    argv = list(args if args is not None else sys.argv)
    prog = Path(argv[0]).name if argv else "node"
    if usage and wants_help(argv):
        print(usage)
        return 0
    try:
        file_paths, cli_values = ros_arguments(argv)
        cli_names = list(cli_values)
        apply_rt_priority()
        files = [read_params_file(f) for f in file_paths]  # before rcl reads them (and tracebacks)
    except ConfigError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr, flush=True)
        return 2
    stop = _Stop()
    own_signals = drain_s > 0.0 or on_stop is not None
    refused = _init_rclpy(args if args is not None else sys.argv, stop if own_signals else None)
    if refused is not None:
        print(f"{prog}: error: ROS arguments: {refused}; expected valid --ros-args", file=sys.stderr, flush=True)
        return 2
    node = None
    code = 0
    try:
        node = factory()
        check_declared(node, files, cli_names)
        ex = _spin(node, executor, stop, drain_s, own_signals)
        if stop.is_set() and on_stop is not None:
            code = on_stop(node, stop.signum)
            drain(ex, 0.5, quiet_s=0.5)
    except ConfigError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr, flush=True)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SHUTDOWN_ERRORS:
        # A signal that lands while an executor builds its wait set surfaces as an RCLError
        # ("context is not valid"): a clean stop, since the context is shut down already.
        if rclpy.ok():
            raise
    finally:
        _destroy(node)
    return code
