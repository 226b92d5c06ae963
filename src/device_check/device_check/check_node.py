"""``pi2aan-device-check --driver-node NAME``: the device contract checked against a running driver.

The ROS side of the kit, thin on purpose: a node in the driver's namespace records every
/orthosis/joint_states, heel strike and /diagnostics status with its receipt time, answers each
sample with the command of the current phase (stamped with that sample's stamp, as the impedance
controller does), reads the driver's safety parameters from its parameter service, and hands the
recordings to :mod:`device_check.conformance`, which measures and judges. Phases, in order:
listen (rate, jitter, stamps, layout, heel strikes), torque steps (latency), hostile commands
(torque limit, slew), silence (watchdog), NaN/inf/malformed commands, /orthosis/stop and enable.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from gait_common import device_contract as dc
from gait_common.cli import ArgumentParser, Failed, run_main
from gait_common.contract import STOP_SERVICE

from . import conformance as cf

__all__ = ["main"]

PROG = "pi2aan-device-check"
#: the kit's step and hold torque, as a share of the driver's limit (at most 2 N·m: a person wears it)
STEP_SHARE, STEP_MAX_NM = 0.3, 2.0
HOSTILE_FACTOR = 10.0  #: hostile commands: this many times the limit, alternating sign, then 1e9
BAD_KINDS = ("nan", "inf", "-inf", "wrong_joint", "no_effort", "two_joints")


def split_name(fqn: str) -> tuple[str, str]:
    """'/left/orthosis_driver' → ('/left', 'orthosis_driver'); 'orthosis_driver' → ('/', ...)."""
    fqn = fqn if fqn.startswith("/") else "/" + fqn
    ns, _, name = fqn.rpartition("/")
    if not name:
        raise ValueError(f"--driver-node {fqn!r}: expected a node name such as orthosis_driver or "
                         "/left/orthosis_driver")
    return ns or "/", name


class Kit:
    """The recording node and the phases (rclpy imported here only)."""

    def __init__(self, driver: str, rate_hz: float, ros_args: list[str]) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Header

        from gait_common.messages import EVENT_QOS, SAMPLE_QOS, node_topic

        self.rclpy = rclpy
        rclpy.init(args=["pi2aan-device-check", "--ros-args", *ros_args])
        self.ns, name = split_name(driver)
        self.driver = (self.ns.rstrip("/") + "/" + name)
        self.node = Node("device_check", namespace=self.ns)
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)
        self.JointState = JointState
        self.samples: list[cf.Sample] = []
        self.bad: list[str] = []
        self.events: list[tuple[float, float]] = []
        self.diag: list[tuple[float, int, str]] = []  #: (rx, level, message) of the driver's statuses
        self.answer: Callable[[float], object] | None = None
        self.steps: list[tuple[float, float, float]] = []
        self.last_sent = (math.nan, 0.0)
        self.limits = dc.SampleLimits(rate_hz=rate_hz)
        self.pub = self.node.create_publisher(JointState, node_topic(dc.TORQUE_COMMAND.name), SAMPLE_QOS)
        self.node.create_subscription(JointState, node_topic(dc.JOINT_STATES.name), self.on_sample, SAMPLE_QOS)
        self.node.create_subscription(Header, node_topic(dc.HEEL_STRIKE.name), self.on_heel_strike, EVENT_QOS)
        self.node.create_subscription(DiagnosticArray, dc.DIAGNOSTICS.name, self.on_diag, 10)

    # ---- recording ---------------------------------------------------------------
    def on_sample(self, msg) -> None:
        rx = time.time()
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        names = list(msg.name)
        vals = [list(msg.position), list(msg.velocity), list(msg.effort)]
        if names != [dc.ANKLE_JOINT] or any(len(v) != 1 for v in vals) or not all(math.isfinite(v[0]) for v in vals):
            self.bad.append(f"name {names}, position {vals[0]}, velocity {vals[1]}, effort {vals[2]}")
            return
        self.samples.append(cf.Sample(stamp, rx, vals[0][0], vals[1][0], vals[2][0]))
        if self.answer is not None:
            self.send(self.answer(rx), msg.header.stamp)

    def send(self, what: object, stamp) -> None:
        m = self.JointState()
        m.header.stamp = stamp
        m.name = [dc.ANKLE_JOINT]
        if isinstance(what, str):  # a malformed command
            m.effort = [{"nan": math.nan, "inf": math.inf, "-inf": -math.inf}.get(what, 5.0)]
            if what == "wrong_joint":
                m.name = ["knee"]
            elif what == "no_effort":
                m.effort = []
            elif what == "two_joints":
                m.name, m.effort = [dc.ANKLE_JOINT, "knee"], [5.0, 5.0]
        else:
            tau = float(what)  # type: ignore[arg-type]
            m.effort = [tau]
            self.last_sent = (time.time(), tau)
        self.pub.publish(m)

    def on_heel_strike(self, msg) -> None:
        self.events.append((msg.stamp.sec + msg.stamp.nanosec * 1e-9, time.time()))

    def on_diag(self, msg) -> None:
        for s in msg.status:
            if s.name == self.driver:
                self.diag.append((time.time(), s.level[0] if isinstance(s.level, bytes) else int(s.level), s.message))

    # ---- driving -----------------------------------------------------------------
    def spin_until(self, cond: Callable[[], bool], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > deadline:
                return False
            self.ex.spin_once(timeout_sec=0.01)
        return True

    def run_for(self, seconds: float, answer: Callable[[float], object] | None) -> tuple[float, float]:
        """Answer every sample with ``answer(t)`` for ``seconds``; returns the (start, end) wall times."""
        self.answer = answer
        t0 = time.time()
        self.spin_until(lambda: time.time() >= t0 + seconds, seconds + 1.0)
        return t0, time.time()

    def between(self, t0: float, t1: float) -> list[cf.Sample]:
        """The samples the driver stamped in [t0, t1) (wall clock of this host)."""
        return [s for s in self.samples if t0 <= s.stamp < t1]

    def parameters(self, names: list[str], timeout: float) -> dict[str, float]:
        from rcl_interfaces.srv import GetParameters

        cli = self.node.create_client(GetParameters, f"{self.driver}/get_parameters")
        if not self.spin_until(cli.service_is_ready, timeout):
            raise Failed(f"{self.driver}: no parameter service within {timeout:g} s; is the driver node running "
                         "under that name?")
        out: dict[str, float] = {}
        for n in names:  # one by one: rclpy answers a request naming an undeclared parameter with no values
            fut = cli.call_async(GetParameters.Request(names=[n]))
            if not self.spin_until(fut.done, timeout) or fut.result() is None:
                raise Failed(f"{self.driver}: get_parameters did not answer within {timeout:g} s")
            for v in fut.result().values:
                if v.type in (2, 3):  # integer, double
                    out[n] = float(v.integer_value if v.type == 2 else v.double_value)
        return out

    def trigger(self, service: str, timeout: float) -> tuple[bool, str]:
        from std_srvs.srv import Trigger

        from gait_common.messages import node_topic

        cli = self.node.create_client(Trigger, node_topic(service))
        if not self.spin_until(cli.service_is_ready, timeout):
            return False, f"no service {service}"
        fut = cli.call_async(Trigger.Request())
        if not self.spin_until(fut.done, timeout) or fut.result() is None:
            return False, f"{service} did not answer"
        return bool(fut.result().success), str(fut.result().message)

    def close(self) -> None:
        self.answer = None
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def _listen(kit: Kit, seconds: float) -> list[cf.Clause]:
    n_bad0, t0 = len(kit.bad), time.time()
    kit.events.clear()
    kit.run_for(seconds, None)
    heard = kit.between(t0, time.time())
    lim = kit.limits
    return [*cf.rate_and_jitter(heard, lim), cf.stamps(heard, lim), cf.layout(len(heard), kit.bad[n_bad0:]),
            cf.heel_strikes(list(kit.events), heard, lim)]


def _steps(kit: Kit, a: float, hold: float) -> cf.Clause:
    """0 → +a → 0 → −a → 0, each held ``hold`` s; the latency of each change."""
    levels = (0.0, a, 0.0, -a, 0.0)
    steps, t_all = [], time.time()
    for before, after in zip(levels, levels[1:]):
        t0, _ = kit.run_for(hold, lambda t, v=after: v)
        steps.append((t0, before, after))
    kit.run_for(0.0, None)
    return cf.latency(steps, kit.between(t_all, time.time()), kit.limits)


def _hostile(kit: Kit, limit: float, slew_nm_s: float, seconds: float) -> list[cf.Clause]:
    big = HOSTILE_FACTOR * limit

    def hostile(t: float, t0: float = time.time()) -> float:
        k = int((t - t0) / 0.04)  # 12.5 Hz: the limit is reached each half-period, the ankle barely moves
        return 1e9 if (t - t0) > 0.8 * seconds else (big if k % 2 == 0 else -big)

    t0, t1 = kit.run_for(seconds, hostile)
    got = kit.between(t0, t1 + 0.05)
    clauses = [cf.torque_limit(got, limit, 1e9, kit.limits),
               cf.slew(got, slew_nm_s, 1.0 / kit.limits.rate_hz, kit.limits)]
    # Pushed about, the ankle may have left the range of motion and latched a fault (right): clear it,
    # its cause gone, so that the watchdog and NaN clauses start from an enabled driver; say so.
    kit.run_for(0.5, lambda t: 0.0)  # let the ankle settle after the push
    for _ in range(15):  # it may still be outside the range for a moment: enable refuses until it is back
        ok, msg = kit.trigger(dc.ENABLE, 5.0)
        if ok or msg.startswith("no service"):
            break
        kit.run_for(0.2, lambda t: 0.0)
    if msg and "nothing latched" not in msg:
        clauses[0] = replace(clauses[0], figure=f"{clauses[0].figure}; then /orthosis/enable: {msg}")
    return clauses


def _silence(kit: Kit, a: float, p: dict[str, float], hold: float, bad: bool) -> cf.Clause:
    """Hold +a, then send nothing (watchdog) or only malformed commands (non_finite)."""
    kit.run_for(hold, lambda t: a)
    t_last = kit.last_sent[0]
    wd = p.get("command_watchdog_s", math.nan)
    seconds = (0.0 if math.isnan(wd) else wd) + kit.limits.watchdog_margin_s + 0.3
    i = iter(range(10**9))
    _, t1 = kit.run_for(seconds, (lambda t: BAD_KINDS[next(i) % len(BAD_KINDS)]) if bad else None)
    name, what = ("non_finite", "NaN/inf/malformed commands began") if bad else ("watchdog", "commands stopped")
    if math.isnan(wd):
        return cf.Clause(name, False, "not measured", "command_watchdog_s",
                         "the driver declares no parameter 'command_watchdog_s'")
    held = kit.between(t_last - 0.1, t_last)
    c = cf.settles_to_zero(name, t_last, kit.between(t_last, t1), wd, a, p["torque_limit_nm"], kit.limits, what,
                           held)
    said = [m for rx, _, m in kit.diag if rx <= t1]
    return c if c.passed or not said else replace(c, reason=f"{c.reason} (its /diagnostics: {said[-1]})")


def _fault_report(kit: Kit, a: float, p: dict[str, float], timeout: float) -> cf.Clause:
    kit.run_for(0.3, lambda t: a)
    kit.answer = lambda t: a  # keep commanding through the stop: the latch must hold anyway
    t_stop = time.time()
    stop_ok, _ = kit.trigger(dc.STOP, timeout)
    seen = kit.spin_until(lambda: any(rx >= t_stop and lvl == 2 for rx, lvl, _ in kit.diag), 2.5)
    err = next((rx - t_stop for rx, lvl, _ in kit.diag if rx >= t_stop and lvl == 2), math.inf) if seen else math.inf
    _, t1 = kit.run_for(p.get("command_watchdog_s", 0.05) + kit.limits.watchdog_margin_s + 0.3, lambda t: a)
    zero = cf.settles_to_zero("stop", t_stop, kit.between(t_stop, t1), 0.0, a, p["torque_limit_nm"], kit.limits,
                              STOP_SERVICE)
    enable_ok, msg = kit.trigger(dc.ENABLE, timeout)
    t_en = time.time()
    resumed = kit.spin_until(lambda: any(abs(s.effort - a) <= 0.5 * abs(a) for s in kit.between(t_en, math.inf)), 2.0)
    kit.run_for(0.0, None)
    return cf.fault_report(stop_ok, err, zero, enable_ok, msg, resumed)


def run_check(kit: Kit, listen_s: float, timeout: float, fault_report: bool) -> list[cf.Clause]:
    if not kit.spin_until(lambda: len(kit.samples) >= 10, timeout):
        raise Failed(f"{kit.driver}: {len(kit.samples)} samples on {kit.ns.rstrip('/')}{dc.JOINT_STATES.name} "
                     f"within {timeout:g} s; expected a running driver publishing at ~{kit.limits.rate_hz:g} Hz")
    if not kit.spin_until(lambda: kit.pub.get_subscription_count() >= 1, timeout):
        raise Failed(f"{kit.driver}: nobody subscribes to {dc.TORQUE_COMMAND.name} within {timeout:g} s")
    p = kit.parameters(list(dc.SAFETY_PARAMETERS), timeout)
    missing = [n for n in ("torque_limit_nm", "torque_slew_nm_s") if n not in p]
    if missing:
        raise Failed(f"{kit.driver}: declares no parameter {missing[0]!r}; the device contract requires "
                     f"{', '.join(dc.SAFETY_PARAMETERS)}")
    a = min(STEP_MAX_NM, STEP_SHARE * p["torque_limit_nm"])
    clauses = _listen(kit, listen_s)
    clauses.append(_steps(kit, a, 0.4))
    clauses += _hostile(kit, p["torque_limit_nm"], p["torque_slew_nm_s"], 0.6)
    clauses.append(_silence(kit, a, p, 0.4, bad=False))
    clauses.append(_silence(kit, a, p, 0.4, bad=True))
    if fault_report:
        clauses.append(_fault_report(kit, a, p, timeout))
    return clauses


def parse_args(argv: list[str]):
    ros_args: list[str] = []
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i + 1:]
    ap = ArgumentParser(prog=PROG, description=(
        "Check a running orthosis driver node against the device contract (docs/porting.md): sample rate and "
        "jitter, stamps, heel strikes, command-to-effect latency, torque and rate limits under hostile commands, "
        "the watchdog, NaN/malformed commands, and fault reporting. It commands torque: run it with the device "
        "unloaded or on its emulator/stand-in. Exit 0 = every clause passes, 1 = a clause fails or no driver, "
        "2 = usage."))
    ap.add_argument("--driver-node", required=True, metavar="NAME",
                    help="the driver's node name, fully qualified for a namespace (orthosis_driver, /left/osl_driver)")
    ap.add_argument("--rate", type=float, default=dc.SAMPLE_LIMITS.rate_hz, metavar="HZ",
                    help="expected /orthosis/joint_states rate (default %(default)s Hz, config/gait_phase.yaml)")
    ap.add_argument("--listen", type=float, default=4.0, metavar="S",
                    help="seconds of listening for rate, jitter, stamps and heel strikes (default %(default)s)")
    ap.add_argument("--timeout", type=float, default=30.0, metavar="S",
                    help="how long to wait for the driver's topics and services (default %(default)s)")
    ap.add_argument("--no-fault-report", action="store_true",
                    help="skip the /orthosis/stop + /orthosis/enable clause (it latches a stop on the device)")
    lim = dc.SAMPLE_LIMITS
    ap.add_argument("--jitter-ms", type=float, default=lim.jitter_p99_s * 1e3, metavar="MS",
                    help="p99 sample-interval jitter allowed (default %(default)s ms)")
    ap.add_argument("--stamp-age-ms", type=float, default=lim.max_stamp_age_s * 1e3, metavar="MS",
                    help="p99 of receipt − stamp allowed (default %(default)s ms: the SAFE driver's command deadline)")
    ap.add_argument("--latency-ms", type=float, default=lim.latency_s * 1e3, metavar="MS",
                    help="command-to-effect latency allowed (default %(default)s ms)")
    ap.add_argument("--rate-tolerance", type=float, default=lim.rate_tolerance, metavar="FRACTION",
                    help="measured rate within this fraction of --rate (default %(default)s)")
    ap.add_argument("--watchdog-margin-ms", type=float, default=lim.watchdog_margin_s * 1e3, metavar="MS",
                    help="zero torque within command_watchdog_s + this after commands stop (default %(default)s ms)")
    ap.add_argument("--json", type=Path, metavar="FILE", help="also write the clauses as JSON to FILE")
    args = ap.parse_args(argv)
    for name in ("rate", "listen", "timeout", "jitter_ms", "stamp_age_ms", "latency_ms", "rate_tolerance",
                 "watchdog_margin_ms"):
        if not getattr(args, name) > 0:
            ap.error(f"--{name.replace('_', '-')} must be > 0, not {getattr(args, name)}")
    try:
        split_name(args.driver_node)
    except ValueError as exc:
        ap.error(str(exc))
    return args, ros_args


def main(argv: list[str] | None = None) -> int:
    args, ros_args = parse_args(sys.argv[1:] if argv is None else argv)

    def body() -> int:
        kit = Kit(args.driver_node, args.rate, ros_args)
        kit.limits = dc.SampleLimits(rate_hz=args.rate, jitter_p99_s=args.jitter_ms * 1e-3,
                                     max_stamp_age_s=args.stamp_age_ms * 1e-3, latency_s=args.latency_ms * 1e-3,
                                     rate_tolerance=args.rate_tolerance,
                                     watchdog_margin_s=args.watchdog_margin_ms * 1e-3)
        try:
            clauses = run_check(kit, args.listen, args.timeout, not args.no_fault_report)
        finally:
            kit.close()
        print(cf.report(kit.driver, clauses), flush=True)
        if args.json is not None:
            args.json.write_text(json.dumps({"driver": kit.driver, "clauses": cf.as_dicts(clauses)}, indent=2))
        return 0 if all(c.passed for c in clauses) else 1

    return run_main(PROG, body)


if __name__ == "__main__":
    sys.exit(main())
