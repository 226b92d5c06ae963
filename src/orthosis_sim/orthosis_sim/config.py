"""The simulated orthosis's parameters (a module of its own, read by the node and the study alike)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from gait_common.config import Config, ConfigError, param
from gait_common.params import load_params_file

from .human import Subject
from .population import as_non_learner, draw_subject

__all__ = ["PERSON_FIELDS", "SimConfig", "SimNodeConfig", "StepperConfig", "parse_person_set"]


#: the Subject fields a person_set may change: every number of the person model
PERSON_FIELDS = tuple(f.name for f in dataclasses.fields(Subject) if f.type in (float, "float"))


def parse_person_set(text: str) -> dict[str, float]:
    """``"torque_perception_nm=0.5, slack_rate=0.01"`` -> ``{"torque_perception_nm": 0.5, ...}``;
    an unknown name or a value that is not a number is a ConfigError naming it."""
    out: dict[str, float] = {}
    for item in filter(None, (x.strip() for x in text.split(","))):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise ConfigError(f"parameter 'person_set' item {item!r}: expected name=value")
        if name not in PERSON_FIELDS:
            import difflib

            close = difflib.get_close_matches(name, PERSON_FIELDS, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else f"; expected one of {', '.join(PERSON_FIELDS)}"
            raise ConfigError(f"parameter 'person_set': unknown person parameter '{name}'{hint}")
        try:
            out[name] = float(value)
        except ValueError:
            raise ConfigError(f"parameter 'person_set' {name} = {value.strip()!r}: expected a number") from None
    if out:
        try:
            Subject().with_(**out)
        except ValueError as exc:
            raise ConfigError(f"parameter 'person_set': {exc}") from None
    return out


@dataclass(frozen=True)
class SimConfig(Config):
    """The simulated orthosis, its sensors and which subject wears it."""

    node_name = "orthosis_sim"
    sample_rate_hz: float = param(
        100.0, lo=10.0, hi=1000.0, doc="sensor sample rate (paper: 100 Hz high-level loop)", unit="Hz"
    )
    physics_rate_hz: float = param(
        1000.0, lo=1000.0, hi=20000.0, doc="fixed physics step rate; an integer multiple of sample_rate_hz", unit="Hz"
    )
    torque_bandwidth_hz: float = param(
        20.0, lo=0.0, hi=200.0, lo_open=True, doc="closed-loop bandwidth of the orthosis torque loop", unit="Hz"
    )
    torque_damping_ratio: float = param(0.7, lo=0.0, hi=2.0, lo_open=True, doc="damping ratio of the torque loop")
    torque_limit_nm: float = param(
        10.0, lo=0.0, hi=50.0, lo_open=True, doc="the orthosis motor's limit: a command beyond it saturates there",
        unit="N·m",
    )
    torque_noise_nm: float = param(0.02, lo=0.0, hi=1.0, doc="load-cell torque noise (s.d.)", unit="N·m")
    angle_noise_deg: float = param(
        0.02, lo=0.0, hi=1.0, doc="angle noise before encoder quantisation (s.d.)", unit="deg"
    )
    encoder_counts_per_rev: int = param(
        8000, lo=0, hi=10_000_000, doc="quadrature counts per revolution (0 = no quantisation)"
    )
    velocity_cutoff_hz: float = param(
        25.0, lo=0.0, lo_open=True, doc="low-pass of the differentiated encoder angle", unit="Hz"
    )
    event_latency_s: float = param(
        0.010, lo=0.0, hi=0.1, doc="mean delay of a foot-switch event after the true event", unit="s"
    )
    event_jitter_s: float = param(0.005, lo=0.0, hi=0.05, doc="s.d. of that delay", unit="s")
    event_miss_rate: float = param(
        0.0, lo=0.0, hi=0.5, doc="probability that a stride's heel strike (or toe off) is missed"
    )
    event_spurious_rate: float = param(
        0.0, lo=0.0, hi=0.5, doc="probability per stride of one spurious heel strike (or toe off)"
    )
    subject_index: int = param(-1, lo=-1, hi=100000, doc="subject of the population (-1 = Subject.default())")
    population_seed: int = param(0, lo=0, hi=2**31 - 1, doc="seed of the subject population")
    population_kind: str = param(
        "default", choices=("default", "non-learner"),
        doc="the population as drawn, or the same subjects with every learning rate zero (a control)",
    )
    learning_bins: int = param(50, lo=4, hi=1000, doc="phase bins of the person's motor memory")
    person_set: str = param(
        "",
        doc="person parameters set for every subject after the draw, 'name=value,name=value' (Subject's fields, "
        "e.g. torque_perception_nm=0.5): how a sweep fixes a parameter the data do not pin down",
    )
    teaching_frame: str = param(
        "presented", choices=("presented", "true_phase"),
        doc="what the person learns toward: the target as the orthosis presents it with each command "
        "(theta_d at the estimated phase, reading note 17), or the simulation's target at the true phase",
    )

    def check(self) -> None:
        parse_person_set(self.person_set)
        n = self.physics_rate_hz / self.sample_rate_hz
        if abs(n - round(n)) > 1e-9:
            raise ConfigError(
                f"parameter 'physics_rate_hz' = {self.physics_rate_hz}: expected an integer multiple of "
                f"sample_rate_hz = {self.sample_rate_hz}"
            )
        if self.velocity_cutoff_hz >= self.sample_rate_hz / 2:
            raise ConfigError(
                f"parameter 'velocity_cutoff_hz' = {self.velocity_cutoff_hz}: expected below the Nyquist "
                f"frequency sample_rate_hz/2 = {self.sample_rate_hz / 2}"
            )

    @classmethod
    def from_params_file(cls, path, node_name=None):
        """Read the ``orthosis_sim`` section, ignoring the node's own keys (:class:`SimNodeConfig`)."""
        node = node_name or cls.node_name
        section = load_params_file(path, node)
        names = {f.name for f in dataclasses.fields(cls)}
        node_only = {f.name for f in dataclasses.fields(SimNodeConfig)} - names
        values = {k: v for k, v in section.items() if k not in node_only}
        return cls.from_mapping(values, source=f"{path} ({node})")

    def make_subject(self) -> Subject:
        """The subject this configuration names."""
        if self.subject_index < 0:
            d = Subject.default()
            subject = d if self.population_kind == "default" else as_non_learner(d)
        else:
            subject = draw_subject(self.population_seed, self.subject_index, self.population_kind)
        changes = parse_person_set(self.person_set)
        return subject.with_(**changes) if changes else subject


@dataclass(frozen=True)
class StepperConfig(Config):
    """How the simulator is clocked and started (orthosis_sim.stepper): the node's own parameters."""

    lockstep: bool = param(False, doc="lock-step: publish /clock and advance on each command (else real time)")
    command_timeout_s: float = param(
        1.0, lo=0.0, hi=60.0, lo_open=True, doc="lock-step: wall time to wait for a command", unit="s"
    )
    min_subscribers: int = param(
        0, lo=0, hi=100, doc="wait for this many /orthosis/joint_states subscriptions before t = 0"
    )
    wait_for_plan: bool = param(False, doc="wait for /session/plan before t = 0 (else walk all the time without one)")
    followers: tuple[str, ...] = param(
        (), doc="lock-step: the nodes that report /lockstep/progress (gait_common.lockstep)"
    )
    max_follower_lag_s: float = param(
        5.0, lo=0.1, hi=40.0, doc="lock-step: stay at most this far (sample time) ahead of the slowest follower",
        unit="s",
    )


@dataclass(frozen=True)
class SimNodeConfig(SimConfig, StepperConfig):
    """The node's parameters: the simulation's (SimConfig), its clocking (StepperConfig) and its seed."""

    seed: int = param(0, lo=0, hi=2**31 - 1, doc="seed of the simulation's random streams")
    publish_truth: bool = param(True, doc="publish /sim/true_phase and /sim/intended_angle")
