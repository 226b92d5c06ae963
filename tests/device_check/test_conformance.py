"""The kit's measurements on worked values: each clause's figure, its verdict, and its one-line reason."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from device_check import conformance as cf
from gait_common.device_contract import SampleLimits

LIM = SampleLimits()


def samples(stamps, efforts=None, age: float = 0.001) -> list[cf.Sample]:
    efforts = efforts if efforts is not None else [0.0] * len(stamps)
    return [cf.Sample(t, t + age, 0.0, 0.0, e) for t, e in zip(stamps, efforts)]


def test_rate_and_jitter_worked_values():
    # 101 stamps 10 ms apart but one interval 16 ms and the next 4 ms: rate 100 Hz over 1.0 s exactly,
    # deviations |16 − 10| = |4 − 10| = 6 ms in 2 of 100 intervals: p99 = 6 ms (linear interpolation)
    t = [i * 0.01 for i in range(101)]
    t[50] += 0.006
    rate, jitter = cf.rate_and_jitter(samples(t), LIM)
    assert rate.passed and rate.figure.startswith("100.00 Hz over 101 samples")
    assert jitter.passed and "max 6.00 ms" in jitter.figure
    assert "p50 0.00 ms, p99 6.00 ms" in jitter.figure  # 98 zeros and two 6 ms: index 98.01 of the sorted 100
    slow = cf.rate_and_jitter(samples([i * 0.0125 for i in range(81)]), LIM)[0]  # 80 Hz
    assert not slow.passed and slow.reason == "joint_states at 80.00 Hz; expected 100 Hz ± 10%"
    assert not cf.rate_and_jitter(samples([0.0]), LIM)[1].passed


def test_stamps_order_future_and_age():
    t = [i * 0.01 for i in range(50)]
    assert cf.stamps(samples(t), LIM).passed
    back = t[:10] + [t[8]] + t[10:]
    assert cf.stamps(samples(back), LIM).reason == "1 stamps do not increase on the one before"
    assert "ahead of its receipt" in cf.stamps(samples(t, age=-0.005), LIM).reason
    old = cf.stamps(samples(t, age=0.030), LIM)
    assert not old.passed and old.reason.startswith("stamp age p99 30.0 ms > 20 ms")


def test_heel_strikes():
    walk = [(1.0 + 1.1 * k, 1.0 + 1.1 * k + 0.01) for k in range(3)]
    c = cf.heel_strikes(walk, [], LIM)
    assert c.passed and c.figure == "3 heel strikes, intervals 1.100..1.100 s"
    assert not cf.heel_strikes(walk[:1], [], LIM).passed
    chatter = [(1.0, 1.01), (1.05, 1.06)]
    assert "outside 0.4..3 s" in cf.heel_strikes(chatter, [], LIM).reason
    assert "after receipt" in cf.heel_strikes([(1.0, 0.9), (2.1, 2.2)], [], LIM).reason


def test_latency_worked_value():
    # a step 0 → 2 N·m sent at t = 1.000; effort 0, 0.5, 1.2 (past half) at receipt 1.010, 1.020, 1.030
    s = [cf.Sample(t, t, 0.0, 0.0, e) for t, e in [(0.99, 0.0), (1.01, 0.0), (1.02, 0.5), (1.03, 1.2), (1.04, 2.0)]]
    c = cf.latency([(1.0, 0.0, 2.0)], s, LIM)
    assert c.passed and c.figure == "median 30.0 ms, max 30.0 ms over 1 steps"
    held = [cf.Sample(t, t, 0.0, 0.0, 2.0) for t in (1.01, 1.02, 1.2)]
    down = cf.latency([(1.0, 2.0, 0.0)], held, LIM)  # effort never falls to 1.0 N·m: the step is not seen
    assert not down.passed and down.reason == "no effect of the step +2.00→+0.00 N·m in effort within 300 ms"
    slow = cf.latency([(1.0, 0.0, 2.0)], s, SampleLimits(latency_s=0.02))
    assert slow.reason == "command-to-effect latency 30.0 ms > 20 ms"


def test_torque_limit_and_slew():
    t = [i * 0.01 for i in range(10)]
    ok = samples(t, [0, 5, 10, 11.5, 10, 0, -10, -10, -5, 0])
    assert cf.torque_limit(ok, 10.0, 1e9, LIM).passed  # 11.5 ≤ 10·1.2 + 0.25
    bad = cf.torque_limit(samples(t, [0, 50, 100, 100, 0, 0, 0, 0, 0, 0]), 10.0, 1e9, LIM)
    assert not bad.passed
    assert bad.reason == ("max |effort| 100.00 N·m > torque_limit_nm 10 N·m under 1e+09 N·m commands: "
                          "no torque clamp")
    # |Δe| / max(Δt, period): 10 N·m in 10 ms = 1000 N·m/s, within 1000·1.25
    assert cf.slew(ok, 1000.0, 0.01, LIM).figure == "max |d effort/dt| 1000 N·m/s"
    jump = cf.slew(samples(t, [0, 0, 20, 20, 0, 0, 0, 0, 0, 0]), 1000.0, 0.01, LIM)
    assert not jump.passed and jump.reason.startswith("torque changed at 2000 N·m/s > torque_slew_nm_s 1000")


@given(st.lists(st.floats(0.0, 0.02), min_size=2, max_size=40), st.floats(-10, 10))
def test_bunched_stamps_never_inflate_the_slew(gaps, step):
    """Samples a board takes every 10 ms but stamps at receipt (bunched or spread): a ramp of ``step``
    N·m per sample never measures faster than |step| / 10 ms."""
    t = [0.0]
    for g in gaps:
        t.append(t[-1] + g)
    e = [k * step for k in range(len(t))]
    rate = float(cf.slew(samples(t, e), 1e9, 0.01, LIM).figure.split()[3])
    assert rate <= abs(step) / 0.01 + 1e-6 or math.isclose(rate, abs(step) / 0.01, rel_tol=1e-3, abs_tol=1.0)


def test_settles_to_zero():
    held = samples([0.9, 0.95], [2.0, 2.0])
    # last command at 1.0; effort 2, 2, 0.3, 0, 0 stamped 1.01..1.05: 0.3 <= 0.2 · 2 N·m, zero from 1.03
    after = samples([1.01, 1.02, 1.03, 1.04, 1.05], [2.0, 2.0, 0.3, 0.0, 0.0])
    c = cf.settles_to_zero("watchdog", 1.0, after, 0.05, 2.0, 10.0, LIM, "commands stopped", held)
    assert c.passed and c.figure == "zero after 30.0 ms"
    stuck = cf.settles_to_zero("watchdog", 1.0, samples([1.01, 1.5], [2.0, 2.0]), 0.05, 2.0, 10.0, LIM,
                               "commands stopped", held)
    assert not stuck.passed and stuck.reason.startswith("torque still +2.00 N·m")
    never = cf.settles_to_zero("watchdog", 1.0, after, 0.05, 2.0, 10.0, LIM, "commands stopped",
                               samples([0.9], [0.0]))
    assert never.reason == "the held +2.00 N·m never showed in effort (+0.00 N·m) before commands stopped"
    nan = cf.settles_to_zero("non_finite", 1.0, samples([1.01], [math.nan]), 0.05, 2.0, 10.0, LIM, "NaN", held)
    assert not nan.passed and nan.reason == "effort not finite after NaN"


def test_report_names_every_failed_clause_with_its_reason():
    clauses = [cf.Clause("rate", True, "100 Hz", "90..110 Hz"), cf.Clause("watchdog", False, "x", "y", "why")]
    text = cf.report("/orthosis_driver", clauses)
    assert text.splitlines() == [
        "pi2aan-device-check: /orthosis_driver",
        "  PASS  rate      100 Hz  [90..110 Hz]",
        "  FAIL  watchdog  x  [y]",
        "        -> why",
        "1 of 2 clauses pass; failed: watchdog",
    ]
