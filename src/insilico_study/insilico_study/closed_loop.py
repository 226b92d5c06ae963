"""The in-process closed loop: the node graph's core objects, driven sample by sample, no ROS.

Per sample k, in the order the graph computes it (DESIGN.md, per-sample determinism):

1. the simulated orthosis gives the sample at t_k (and the foot-switch events since t_{k-1});
2. the phase estimator registers the heel strikes and updates (gait_phase);
3. the session manager's baseline collector sees the sample; shortly after BSLN the target is made;
4. the learning loop closes a stride if one ended and returns the next stride's policy;
5. the impedance loop computes τ with the policy of the sample's stride;
6. the simulator holds τ for one sample period.

The sample clock is the simulator node's own (:class:`orthosis_sim.stepper.SimStepper`: the
stamps in integer nanoseconds, walking from the plan before a sample is computed, the end of the
plan) and the bout schedule and the moment the target is made are the session manager's
(:class:`training_session.timeline.SessionTimeline`), so for one seed and configuration this loop
and the graph produce the same learning trajectory. Configuration is read from the same parameter
files the nodes load.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gait_common.config import Config, ConfigError, did_you_mean
from gait_common.params import flatten, load_params_file
from gait_phase.config import PhaseEstimatorConfig
from gait_phase.estimator import PhaseEstimator
from orthosis_sim.simulation import SensorSample, SimConfig, Simulation
from orthosis_sim.stepper import SimStepper, TimedSample, event_stamp_ns, sample_stamp_ns
from pi2aan_controller.config import ImpedanceConfig, PI2AANConfig
from pi2aan_controller.impedance_loop import ImpedanceLoop, TorqueSample
from pi2aan_controller.learning_loop import LearningLoop
from training_session.protocol import PROFILES, ProfileConfig, SessionConfig, load_profile
from training_session.timeline import SessionTimeline

__all__ = ["ClosedLoopConfig", "ClosedLoop", "LearningEvent", "load_closed_loop_config", "subject_seed", "to_stamp_s"]


def subject_seed(population_seed: int, subject_index: int) -> int:
    """The closed loop's seed of subject ``subject_index`` of a population: the one rule of the
    study, the phase floor and the decomposition, so that each measures the study's subjects."""
    return population_seed * 1000 + subject_index

def to_stamp_s(t: float) -> float:
    """An event time as it reads back from its builtin_interfaces/Time stamp (integer ns)."""
    return event_stamp_ns(t) * 1e-9


@dataclass(frozen=True)
class ClosedLoopConfig:
    sim: SimConfig
    phase: PhaseEstimatorConfig
    learner: PI2AANConfig
    impedance: ImpedanceConfig
    session: SessionConfig
    profile: ProfileConfig

    def by_node(self) -> dict[str, Config]:
        """Each core's Config by the node whose parameters it is (NODES)."""
        return {"orthosis_sim": self.sim, "phase_estimator": self.phase, "pi2aan_learner": self.learner,
                "impedance_controller": self.impedance, "session_manager": self.session}


#: the in-process loop's cores by the node whose parameters they are: (node, its parameter file, Config).
#: Overrides name these nodes and their parameter-file keys, as a parameter file does.
NODES: tuple[tuple[str, str, type[Config]], ...] = (
    ("orthosis_sim", "orthosis_sim.yaml", SimConfig),
    ("phase_estimator", "gait_phase.yaml", PhaseEstimatorConfig),
    ("pi2aan_learner", "pi2aan.yaml", PI2AANConfig),
    ("impedance_controller", "pi2aan.yaml", ImpedanceConfig),
    ("session_manager", "session.yaml", SessionConfig),
)


def _known(path: Path, node: str, cls: type[Config]) -> dict:
    """The node's section of a parameter file, keeping only ``cls``'s fields (the file also holds
    node-only parameters such as lock-step settings, which the in-process loop does not use)."""
    fields = set(cls.describe())
    return {k: v for k, v in load_params_file(path, node).items() if k in fields}


def node_overrides(overrides: Mapping[str, Mapping[str, Any]] | None) -> dict[str, dict[str, Any]]:
    """Overrides by node name, their keys as a parameter file's (nested mappings dotted:
    ``{"session_manager": {"short": {"bsln_s": 30.0}}}`` is ``short.bsln_s``); a node the loop
    does not run is refused."""
    known = [n for n, _, _ in NODES]
    out: dict[str, dict[str, Any]] = {}
    for node, values in (overrides or {}).items():
        if node not in known:
            raise ConfigError(f"overrides for '{node}': no node of the closed loop; {did_you_mean(node, known)}")
        out[node] = flatten(dict(values))
    return out


def load_closed_loop_config(config_dir: str | Path, profile: str | None = None, seed: int | None = None,
                            overrides: Mapping[str, Mapping[str, Any]] | None = None) -> ClosedLoopConfig:
    """The configuration the graph would run with ``./run_session.sh --profile P --seed S``.

    ``seed`` is the learner's (the simulator's seed is ClosedLoop's ``seed``); ``overrides``: node
    name → parameters, on top of the node's parameter file (:func:`node_overrides`)."""
    d = Path(config_dir)
    over = node_overrides(overrides)

    def made(node: str, file: str, cls: type[Config], values: dict) -> Any:
        """The node's Config; a bad value names the file and the node (and the command's values)."""
        mine = {k: v for k, v in over.get(node, {}).items() if k.partition(".")[0] not in PROFILES}
        try:
            return cls.from_mapping({**values, **mine})
        except ConfigError as exc:
            also = " (or the command's values for it)" if mine else ""
            raise ConfigError(f"{d / file} ({node}){also}: {exc}") from None

    cfgs: dict[str, Any] = {}
    for node, file, cls in NODES:
        values = _known(d / file, node, cls)
        if node == "pi2aan_learner" and seed is not None:
            values["seed"] = seed
        if node == "session_manager" and profile is not None:
            values["profile"] = profile
        cfgs[node] = made(node, file, cls, values)
    name = cfgs["session_manager"].profile
    prof = load_profile(d / "session.yaml", name)
    changes = {k.removeprefix(f"{name}."): v for k, v in over.get("session_manager", {}).items()
               if k.startswith(f"{name}.")}
    if changes:
        try:
            prof = ProfileConfig.from_mapping({**prof.to_dict(), **changes})
        except ConfigError as exc:
            raise ConfigError(f"{d / 'session.yaml'} (session_manager.{name}) (or the command's values for it): "
                              f"{exc}") from None
    return ClosedLoopConfig(sim=cfgs["orthosis_sim"], phase=cfgs["phase_estimator"], learner=cfgs["pi2aan_learner"],
                            impedance=cfgs["impedance_controller"], session=cfgs["session_manager"], profile=prof)


@dataclass(frozen=True)
class LearningEvent:
    t: float
    kind: str          # "landscape" | "J" | "mode" | "policy"
    stride: int
    value: Any         # w (P,) and g (P,) | J | mode | N×P


@dataclass
class ClosedLoop:
    """One simulated subject through the whole protocol."""

    cfg: ClosedLoopConfig
    seed: int = 0
    # on_sample(k, sample, phase, command, bout)
    on_sample: Callable[[int, SensorSample, object, object, object], None] | None = None
    events: list[LearningEvent] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.sim = Simulation(self.cfg.sim, None, self.seed)
        self.est = PhaseEstimator(self.cfg.phase)
        self.learning = LearningLoop(self.cfg.learner, self.cfg.learner.seed)
        self.impedance = ImpedanceLoop(self.cfg.impedance)
        self.timeline = SessionTimeline(self.cfg.profile, self.cfg.session, 0.0)
        self.plan = self.timeline.plan
        self.samples = 0

    @property
    def target_done(self) -> bool:
        return self.timeline.target_done

    def stamp_ns(self, k: int) -> int:
        """The stamp of sample k exactly as orthosis_sim_node writes it (lock-step, t_0 = 0)."""
        return sample_stamp_ns(k, self.cfg.sim.sample_rate_hz)

    def run(self, until: float | None = None) -> ClosedLoop:
        """The protocol to the end of the plan (or to ``until``), stepped as the lock-step sim node
        steps it: each sample's command is applied as soon as it is computed."""
        stepper = SimStepper(self.sim, plan=self.plan, end_s=until)
        step = self._step
        out = stepper.start()
        while isinstance(out, TimedSample):
            cmd = step(out.sample, out.k, out.t, out.bout)
            out = stepper.advance(cmd.tau_nm, reference=cmd.presented_reference)
        return self

    def _step(self, s: SensorSample, k: int, t: float, bout) -> TorqueSample:
        """Everything the graph does between sample k arriving and its torque command leaving."""
        assist = bool(bout is not None and bout.assist)
        timeline = self.timeline
        collect = not timeline.target_done  # the baseline window lies before the target is made
        for h in s.heel_strikes:
            h = to_stamp_s(h)
            self.est.heel_strike(h)
            if collect:
                timeline.add_heel_strike(h)
        ps = self.est.update(t, s.angle_rad)
        made = timeline.add_sample(t, s.angle_rad) if collect else None
        if made is not None:
            target = np.radians(made.samples_deg)
            self.learning.set_target(target)
            self.impedance.set_target(target)
            self.sim.set_target(target)  # the world knows θ_d; the person learns it only through guidance
        out = self.learning.on_sample(ps.phi, ps.stride_index, ps.last_stride_valid, s.angle_rad,
                                      bout.label if bout else None, assist)
        if out.policy is not None:
            self.impedance.set_policy(*out.policy)
        if out.landscape is not None:
            self.impedance.set_landscape(out.landscape[0])
            self.events.append(LearningEvent(t, "landscape", ps.stride_index, out.landscape))
        if out.J is not None:
            self.events.append(LearningEvent(t, "J", ps.stride_index, out.J))
        if out.mode is not None:
            self.events.append(LearningEvent(t, "mode", ps.stride_index, out.mode))
        cmd = self.impedance.torque(ps.phi, ps.stride_index, s.angle_rad, assist)
        self.samples += 1
        if self.on_sample is not None:
            self.on_sample(k, s, ps, cmd, bout)
        return cmd
