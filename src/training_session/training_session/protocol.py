"""The experimental protocol of Sec. III-C as a plan of bouts on the session clock.

BSLN (orthosis transparent) → break → T-1 → break → … → T-4 → rest → PT-1, PT-2, PT-3
(transparent), the PT bouts starting 1, 10 and 20 minutes after the end of T-4. "Four 1-min breaks
were given before and after each T session": one between BSLN and T-1 and one between consecutive
T sessions; the rest before PT-1 is the paper's 1-minute delay.

The plan is computed once, published on ``/session/plan`` and read by every node, which then acts
on the stamp of each sample (DESIGN.md, per-sample determinism). Each walking bout carries the start
of the steady-state window that Sec. III-E analyses — the last 9 of 10 minutes of a T session, the
last minute of BSLN (the baseline, Sec. III-C) and of each PT — scaled to the profile's durations.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from gait_common.config import Config, ConfigError, param
from gait_common.params import load_params_file
from gait_common.plan import Bout, Plan

__all__ = ["Bout", "Plan", "ProfileConfig", "SessionConfig", "make_plan", "load_profile"]

PROFILES = ("short", "paper")


@dataclass(frozen=True)
class ProfileConfig(Config):
    """Durations of one protocol profile, in seconds of the session clock."""

    bsln_s: float = param(300.0, lo=1.0, doc="baseline walking bout (Sec. III-C: 5 min)", unit="s")
    break_s: float = param(60.0, lo=0.0, doc="each break before and between T sessions (1 min)", unit="s")
    training_s: float = param(600.0, lo=1.0, doc="each training session T-1..T-4 (10 min)", unit="s")
    n_training: int = param(4, lo=1, hi=20, doc="number of training sessions")
    pt_delays_s: tuple[float, ...] = param(
        (60.0, 600.0, 1200.0), lo=0.0, doc="start of each PT after the end of the last T (1, 10, 20 min)", unit="s"
    )
    pt_s: float = param(120.0, lo=1.0, doc="each post-training bout (not stated in the paper: 2 min)", unit="s")
    ramp_s: float = param(30.0, lo=0.0, doc="ramp-up at the start of each walking bout (Sec. III-C: 30 s)", unit="s")
    bsln_window_s: float = param(60.0, lo=1.0, doc="baseline = mean trajectory of the last minute of BSLN", unit="s")
    training_window_frac: float = param(
        0.9, lo=0.0, hi=1.0, lo_open=True, doc="analysed part of each T (last 9 of 10 min)"
    )
    pt_window_s: float = param(60.0, lo=1.0, doc="analysed part of each PT (its last minute)", unit="s")

    def check(self) -> None:
        if not self.pt_delays_s:
            raise ConfigError("parameter 'pt_delays_s': expected at least one post-training delay")
        if list(self.pt_delays_s) != sorted(self.pt_delays_s):
            raise ConfigError(f"parameter 'pt_delays_s' = {list(self.pt_delays_s)}: expected increasing delays")
        for a, b in zip(self.pt_delays_s, self.pt_delays_s[1:]):
            if b - a < self.pt_s:
                raise ConfigError(
                    f"parameter 'pt_delays_s' = {list(self.pt_delays_s)}: PT bouts of pt_s = {self.pt_s} s overlap"
                )
        if self.bsln_window_s > self.bsln_s:
            raise ConfigError(f"parameter 'bsln_window_s' = {self.bsln_window_s}: expected <= bsln_s = {self.bsln_s}")
        if self.pt_window_s > self.pt_s:
            raise ConfigError(f"parameter 'pt_window_s' = {self.pt_window_s}: expected <= pt_s = {self.pt_s}")


@dataclass(frozen=True)
class SessionConfig(Config):
    """The session manager's own parameters (the profiles' durations are ``<profile>.<field>``)."""

    node_name = "session_manager"
    profile: str = param("short", choices=PROFILES, doc="protocol profile")
    start_delay_s: float = param(
        2.0, lo=0.0, doc="real time: the plan starts this long after the manager (lock-step: at t = 0)", unit="s"
    )
    target_amplitude_deg: float = param(
        5.0, lo=0.0, hi=20.0, doc="Gaussian added to the baseline (Sec. III-A)", unit="deg"
    )
    target_width_frac: float = param(
        0.07, lo=0.0, hi=0.5, lo_open=True, doc="Gaussian s.d. as a fraction of the cycle (reading note 15)"
    )
    target_samples: int = param(200, lo=10, hi=2000, doc="samples of θ_d over the cycle on /session/target_trajectory")
    followers: tuple[str, ...] = param(
        (),
        doc="the nodes (/lockstep/progress) that must have handled the last sample before the manager "
            "ends the session",
    )
    follower_timeout_s: float = param(
        10.0, lo=0.0, hi=600.0, doc="wall time to wait for the followers at the end", unit="s"
    )


def make_plan(profile: ProfileConfig, t0: float = 0.0, name: str = "") -> Plan:
    """Lay the protocol of Sec. III-C out on the session clock from t0."""
    bouts: list[Bout] = []
    t = t0

    def add(label: str, duration: float, walking: bool, assist: bool, window: float) -> None:
        nonlocal t
        if duration <= 0.0:
            return
        bouts.append(Bout(label, t, t + duration, walking, assist, t + duration - min(window, duration)))
        t += duration

    add("BSLN", profile.bsln_s, True, False, profile.bsln_window_s)
    for i in range(1, profile.n_training + 1):
        add("break", profile.break_s, False, False, profile.break_s)
        add(f"T-{i}", profile.training_s, True, True, profile.training_window_frac * profile.training_s)
    t_end_training = t
    for i, delay in enumerate(profile.pt_delays_s, start=1):
        add("rest", t_end_training + delay - t, False, False, 0.0)
        add(f"PT-{i}", profile.pt_s, True, False, profile.pt_window_s)
    return Plan(profile=name, bouts=tuple(bouts))


def load_profile(path: str | Path, profile: str) -> ProfileConfig:
    """The durations of ``profile`` from the session manager's section of a parameter file."""
    if profile not in PROFILES:
        raise ConfigError(f"parameter 'profile' = {profile!r}: expected one of {', '.join(PROFILES)}")
    section = load_params_file(path, SessionConfig.node_name)
    values = {k.removeprefix(f"{profile}."): v for k, v in section.items() if k.startswith(f"{profile}.")}
    if not values:
        raise ConfigError(f"parameter file {path}: session_manager has no '{profile}' profile mapping")
    return ProfileConfig.from_mapping(values, source=f"{path} (session_manager.{profile})")


def labels(plan: Plan, walking_only: bool = True) -> Sequence[str]:
    return [b.label for b in plan.bouts if b.walking or not walking_only]
