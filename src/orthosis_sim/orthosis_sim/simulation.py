"""The simulated SAFE orthosis with its wearer: what the driver's board would read, sample by sample.

One :class:`Simulation` is one subject on the treadmill in the orthosis. Each :meth:`step` holds a
torque command for one sensor period (the torque loop and ≥ 1 kHz physics inside), and returns the
next :class:`SensorSample`: the encoder angle and velocity, the load-cell torque, the foot
switches and the debounced events, plus ground truth (true phase, intended angle) for evaluation.
Walking is organised in strides that start at true heel strikes; the person's intended trajectory
for a stride is their baseline (with this stride's variability) plus what they have learned
(:mod:`orthosis_sim.human`), fixed at the stride's start; learning is updated at its end.

Determinism: the same config, subject, seed and call sequence give bit-identical samples. Random
draws come from separate streams (stride variability, noise, foot switches) drawn in fixed-size
blocks, so that no call the caller makes or omits (``sample()``) shifts them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config import SimConfig, SimNodeConfig
from .events import FootSwitchModel, SwitchTimeline
from .gait_variability import envelope, push_off_bump, stride_angles
from .human import MotorLearner, Subject
from .normative_gait import BaselineShape, interp_periodic, stride_perturbation
from .plant import AnklePlant
from .stride_plan import StrideSource

__all__ = ["SimConfig", "SimNodeConfig", "SensorSample", "Simulation", "teach", "teaching_error"]

DEG = math.pi / 180.0
K_TABLE = 200        # phase entries of the stiffness/transition table (+1 for standing)
NOISE_BLOCK = 4096   # sensor-noise samples drawn at once (any size gives the same samples)
BELOW_ONE = float(np.nextafter(1.0, 0.0))  # the largest cycle fraction u of a stride
TWO_PI = 2.0 * math.pi


@dataclass(slots=True)  # not frozen: built every sample, and a frozen dataclass costs 6x to build
class SensorSample:
    t: float                         # time of this sample (s), t = k / sample_rate_hz
    angle_rad: float                 # encoder angle (noise, quantisation); dorsiflexion positive
    velocity_rad_s: float            # differentiated, low-passed encoder angle
    torque_nm: float                 # load-cell torque
    heel_switch: bool                # raw foot-switch states at t
    toe_switch: bool
    heel_strikes: tuple[float, ...]  # debounced event times in (t_prev, t]
    toe_offs: tuple[float, ...]
    true_phase: float                # ground-truth φ in [0, 2π), 0 at the true heel strike
    intended_angle_rad: float        # what the person intends now (baseline + learned)
    walking: bool
    true_angle_rad: float = 0.0      # the ankle angle itself (before the sensor), ground truth


class _Stride:
    """Per-stride precomputation: everything the per-sample loop reads, as Python lists."""

    __slots__ = ("t0", "dur", "k0", "n", "u", "phase", "th", "dth", "entry", "lbin", "timeline", "heel", "toe",
                 "rec_th", "rec_tau", "rec_ref")
    u: np.ndarray              # cycle fraction of each sample
    phase: list[float]         # true phase 2πu (rad)
    th: list[float]            # intended angle (rad)
    dth: list[float]           # its slope (rad/s)
    entry: list[int]           # stiffness-table entry of each sample
    lbin: np.ndarray           # learning bin of each sample
    timeline: SwitchTimeline
    heel: tuple[float, float]  # foot-switch closed intervals (inf if none)
    toe: tuple[float, float]

    def __init__(self, t0: float, dur: float, k0: int, n: int) -> None:
        self.t0, self.dur, self.k0, self.n = t0, dur, k0, n
        self.rec_th: list[float] = []
        self.rec_tau: list[float] = []
        self.rec_ref: list[float] = []  # θ_d the orthosis presented with the command for each sample (deg, NaN: none)


class Simulation:
    """One subject walking in the simulated orthosis (see the module docstring)."""

    def __init__(self, cfg: SimConfig, subject: Subject | None = None, seed: int = 0) -> None:
        self.cfg = cfg
        self.subject = subject if subject is not None else cfg.make_subject()
        self.seed = int(seed)
        self.dt = 1.0 / cfg.sample_rate_hz
        self._rate = cfg.sample_rate_hz
        s = self.subject
        ss = np.random.SeedSequence([self.seed, 0x5A5A])
        r_stride, r_noise, r_events = (np.random.default_rng(c) for c in ss.spawn(3))
        self._r_stride, self._r_noise, self._r_events = r_stride, r_noise, r_events
        # the subject's mean baseline on a fine grid (deg, deg/cycle)
        shape = BaselineShape(s.toe_off_frac, s.rom_scale, s.offset_deg)
        grid_u = np.arange(shape.grid) / shape.grid
        base, dbase = shape.angle_grid.copy(), shape.slope_grid.copy()
        if s.shape_deg:
            p, dp = stride_perturbation(np.asarray(s.shape_deg).reshape(-1, 2), grid_u)
            base += p
            dbase += dp
        self._grid_u = grid_u
        self._base = base
        self._dbase = dbase
        # stride-to-stride variability (gait_variability): the shape's envelope, the push-off warp
        self._env = envelope(grid_u, s.shape_sd_deg, s.shape_envelope)
        self._bump = push_off_bump(grid_u, s.toe_off_frac)
        self._strides = StrideSource(s, r_stride, r_events)  # each stride's draws (stride_plan)
        # plant: one transition per phase entry, plus standing (foot flat, stance stiffness)
        ku = (np.arange(K_TABLE) + 0.5) / K_TABLE
        k = np.append(s.stiffness(ku), s.k_stance_nm_rad)
        b = 2.0 * s.damping_ratio * np.sqrt(k * s.inertia_kgm2)
        self.plant = AnklePlant(k, b, s.inertia_kgm2, cfg.torque_bandwidth_hz, cfg.torque_damping_ratio,
                                cfg.physics_rate_hz, cfg.sample_rate_hz)
        self.learner = MotorLearner(s, bins=cfg.learning_bins)
        self.switches = FootSwitchModel(cfg.event_latency_s, cfg.event_jitter_s, cfg.event_miss_rate,
                                        cfg.event_spurious_rate)
        # sensor constants
        self._q = 2 * math.pi / cfg.encoder_counts_per_rev if cfg.encoder_counts_per_rev > 0 else 0.0
        self._angle_sd = cfg.angle_noise_deg * DEG
        self._torque_sd = cfg.torque_noise_nm
        self._vel_a = 1.0 - math.exp(-2 * math.pi * cfg.velocity_cutoff_hz * self.dt)
        self._ou_rho = math.exp(-self.dt / s.motor_noise_tc_s)
        self._ou_in = s.motor_noise_nm * math.sqrt(1 - self._ou_rho**2)
        # state
        self.k = 0
        self._walking_wanted = True
        self._stride: _Stride | None = None
        self._stand_since = 0.0
        self._stride_count = 0
        self._events_hs: list[float] = []
        self._events_to: list[float] = []
        self._motor = 0.0        # motor noise torque held over the current sample
        self._motor_last = 0.0   # last value of the previous noise block (OU state)
        self._noise: list = []
        self._noise_i = 0
        self._q_prev: float | None = None
        self._vel = 0.0
        self._current: SensorSample | None = None
        self._entry = K_TABLE
        self._target_deg: np.ndarray | None = None
        self._tau_cmd_last = 0.0
        self._stand_th = self._standing_angle()

    # ---- public API ----------------------------------------------------------------------
    def set_walking(self, walking: bool) -> None:
        """Treadmill on/off. Stopping lets the current stride finish; starting begins a stride
        (a heel strike) at the next sample. While standing the person rests and forgets per second."""
        self._walking_wanted = bool(walking)

    def set_target(self, theta_d_rad: np.ndarray | None) -> None:
        """The trajectory the orthosis guides toward, θ_d at φ = 2π s/S (rad), or None.

        The world knows it; the person does not: it teaches only through the knowledge κ that
        perceptible guidance builds (human.MotorLearner). Without a target nothing is learned.
        """
        if theta_d_rad is None:
            self._target_deg = None
            return
        a = np.asarray(theta_d_rad, dtype=float).ravel()
        if a.size < 4 or not np.all(np.isfinite(a)):
            raise ValueError(f"set_target: expected >= 4 finite angles over the cycle (rad), got {a.size} values")
        self._target_deg = a / DEG

    @property
    def target_samples(self) -> int:
        """How many samples of θ_d the simulated world knows (0: no target yet)."""
        return 0 if self._target_deg is None else int(self._target_deg.size)

    def sample(self) -> SensorSample:
        """The current sample (before any step: t = 0)."""
        if self._current is None:
            self._current = self._measure()
        return self._current

    def step(self, torque_command_nm: float, reference_rad: float | None = None) -> SensorSample:
        """Hold the command for one sample period and return the next sample.

        ``reference_rad`` is the θ_d the controller computed for the current sample (at its
        estimated phase, in the detected heel-strike frame), or None when it presents none
        (transparent). With ``teaching_frame = "presented"`` the person learns from it: the
        target as the orthosis presents it (reading note 17).
        """
        tau = float(torque_command_nm)
        if not math.isfinite(tau):
            raise ValueError(f"step: torque command {torque_command_nm!r} is not finite")
        lim = self.cfg.torque_limit_nm
        tau = lim if tau > lim else -lim if tau < -lim else tau  # the motor saturates (τ_max is checked against it)
        if self._current is None:
            self._current = self._measure()
        st = self._stride
        if st is not None and len(st.rec_ref) < len(st.rec_th):
            ref = math.nan if reference_rad is None else float(reference_rad) / DEG
            st.rec_ref.append(ref if math.isfinite(ref) else math.nan)
        self.plant.step(self._entry, tau, self._motor)
        self.k += 1
        self._current = s = self._measure()
        return s

    def baseline_cycle(self, S: int = 100) -> np.ndarray:
        """The subject's true mean baseline over the cycle, degrees, at φ = 2π s/S (ground truth)."""
        return interp_periodic(self._base, np.arange(S) / S)

    @property
    def t(self) -> float:
        return self.k / self.cfg.sample_rate_hz

    # ---- internals ---------------------------------------------------------------------------
    def _refill_noise(self) -> None:
        z = self._r_noise.standard_normal((NOISE_BLOCK, 3))
        # motor noise: Ornstein–Uhlenbeck at the sample rate, m_k = ρ m_{k−1} + c n_k. A plain
        # loop (0.1 µs a sample) gives bit for bit what scipy.signal.lfilter gives, without
        # importing scipy.signal (about half a second at every start of the node and of a study worker).
        c, rho, y = self._ou_in, self._ou_rho, self._motor_last
        m: list[float] = []
        add = m.append
        for x in z[:, 0].tolist():
            y = c * x + rho * y
            add(y)
        self._motor_last = y
        # per sample: motor noise torque, angle noise, torque noise (flat lists: cheapest to index)
        self._noise = m
        self._noise_angle = (self._angle_sd * z[:, 1]).tolist()
        self._noise_torque = (self._torque_sd * z[:, 2]).tolist()
        self._noise_i = 0

    def _new_stride(self, t0: float) -> _Stride:
        d = self._strides.next()  # duration, push-off shift, shape knots, switch draws (stride_plan)
        dur, shift = d.dur, d.shift
        rate = self.cfg.sample_rate_hz
        k0 = math.ceil(t0 * rate - 1e-9)
        k1 = math.ceil((t0 + dur) * rate - 1e-9)  # first sample of the next stride
        n = max(0, k1 - k0)
        st = _Stride(t0, dur, k0, n)
        u = (np.arange(k0, k1) / rate - t0) / dur
        np.clip(u, 0.0, BELOW_ONE, out=u)
        # the mean curve warped at push-off plus the shape process (gait_variability.stride_angles)
        th = stride_angles(u, self._base, self._env, self._bump, shift, d.knots)
        th += self.learner.learned_at(u)
        # deg per cycle; only the first sample's velocity reads it
        slope = np.gradient(th, u) if n >= 2 else interp_periodic(self._dbase, u)
        st.u = u
        st.phase = (TWO_PI * u).tolist()
        st.th = (th * DEG).tolist()
        st.dth = (slope * (DEG / dur)).tolist()
        st.entry = np.minimum((u * K_TABLE).astype(int), K_TABLE - 1).tolist()
        st.lbin = np.minimum((u * self.cfg.learning_bins).astype(int), self.cfg.learning_bins - 1)
        st.timeline = tl = self.switches.timeline(t0, dur, d.toe, d.ev_uniform, d.ev_normal)
        st.heel = tl.heel_closed if tl.heel_closed is not None else (math.inf, math.inf)
        st.toe = tl.toe_closed if tl.toe_closed is not None else (math.inf, math.inf)
        self._events_hs.extend(st.timeline.heel_strikes)
        self._events_to.extend(st.timeline.toe_offs)
        self._events_hs.sort()
        self._events_to.sort()
        self._stride_count += 1
        return st

    def _end_stride(self, st: _Stride) -> None:
        m = len(st.rec_th)
        ref = np.full(m, np.nan)
        n_ref = min(m, len(st.rec_ref))
        ref[:n_ref] = st.rec_ref[:n_ref]
        teach(self.learner, self.cfg.teaching_frame, self._target_deg, st.lbin[:m], st.u[:m], np.asarray(st.rec_th),
              np.asarray(st.rec_tau), ref, st.dur, np.asarray(st.th[:m]))

    def _prepare(self, k: int) -> None:
        """Make sure the stride (or standing) that holds sample k is set up."""
        t = k / self.cfg.sample_rate_hz
        st = self._stride
        if st is not None and k < st.k0 + st.n:
            return
        if st is not None:  # the stride is over
            self._end_stride(st)
            end = st.t0 + st.dur
            self._stride = None
            if self._walking_wanted:
                self._stride = self._new_stride(end)
                if k < self._stride.k0 + self._stride.n:
                    return
                return self._prepare(k)
            self._stand_since = end
            self._stand_th = self._standing_angle()
            return
        # standing
        if self._walking_wanted:
            self.learner.rest(t - self._stand_since)
            self._stride = self._new_stride(t)

    def _standing_angle(self) -> float:
        """Standing: the heel-strike posture plus what is learned there (rad)."""
        return float(self._base[0] + self.learner.learned_at(np.array([0.0]))[0]) * DEG

    def _measure(self) -> SensorSample:
        k = self.k
        t = k / self._rate
        st = self._stride
        if st is None or k >= st.k0 + st.n:
            self._prepare(k)
            st = self._stride
        z = self.plant.z
        if st is not None:
            i = k - st.k0
            th_int = st.th[i]
            dth_int = st.dth[i]
            self._entry = st.entry[i]
            phase = st.phase[i]
            heel = st.heel[0] <= t < st.heel[1]
            toe = st.toe[0] <= t < st.toe[1]
            walking = True
            theta = th_int + z[0]
            st.rec_th.append(theta)
            st.rec_tau.append(z[2])
        else:
            th_int = self._stand_th
            dth_int = 0.0
            self._entry = K_TABLE
            phase = 0.0
            heel = toe = walking = True
            walking = False
            theta = th_int + z[0]
        # noise block: (motor noise torque, angle noise, torque noise)
        if self._noise_i >= len(self._noise):
            self._refill_noise()
        i = self._noise_i
        self._noise_i = i + 1
        self._motor = self._noise[i]
        a = theta + self._noise_angle[i]
        if self._q:
            a = round(a / self._q) * self._q
        if self._q_prev is None:
            self._vel = dth_int + z[1]
        else:
            self._vel += self._vel_a * ((a - self._q_prev) / self.dt - self._vel)
        self._q_prev = a
        ev = self._events_hs
        hs = pop_until(ev, t) if ev and ev[0] <= t else ()
        ev = self._events_to
        to = pop_until(ev, t) if ev and ev[0] <= t else ()
        return SensorSample(t, a, self._vel, z[2] + self._noise_torque[i], heel, toe, hs, to, phase, th_int, walking,
                            theta)


def pop_until(events: list[float], t: float) -> tuple[float, ...]:
    """Remove and return the (sorted) event times ≤ t. Every event is ≥ the start of its stride,
    which is after the previous sample, so what is popped lies in (t_prev, t]."""
    n = 0
    while n < len(events) and events[n] <= t:
        n += 1
    out = tuple(events[:n])
    del events[:n]
    return out


def teaching_error(frame: str, target_deg: np.ndarray | None, u: np.ndarray, angle_rad: np.ndarray,
                   ref_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """A stride's ankle angle (deg) and the error the person learns from (None: nothing taught): to
    the world's target at the true phase, or to what the orthosis presented with each command
    (``teaching_frame``; ``ref_deg`` NaN where it presented none)."""
    th = angle_rad / DEG
    err = None
    if frame == "true_phase":
        # the simulation's own target at the true phase: not what the controller presents
        if target_deg is not None and th.size:
            err = interp_periodic(target_deg, u) - th
    elif th.size and np.isfinite(ref_deg).any():
        err = ref_deg - th
    return th, err


def teach(learner: MotorLearner, frame: str, target_deg: np.ndarray | None, bins: np.ndarray, u: np.ndarray,
          angle_rad: np.ndarray, torque: np.ndarray, ref_deg: np.ndarray, dur: float, intended_rad: np.ndarray) -> None:
    """The person's update at the end of a stride from its m samples (bins, cycle fractions, ankle
    angle, felt torque, θ_d presented with each command (deg, NaN: none), intended angle)."""
    th, err = teaching_error(frame, target_deg, u, angle_rad, ref_deg)
    learner.end_stride(bins, err, torque, dur, th, intended_rad * (1.0 / DEG))
