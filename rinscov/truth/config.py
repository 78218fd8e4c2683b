"""Configuration of a truth simulation (frozen dataclasses, SI).

A :class:`TruthConfig` holds everything one nonlinear run needs: the IMU
error sets, the rotation (a :class:`~rinscov.schemes.Scheme`, a
:class:`~rinscov.schemes.JointSchedule` with a fusion policy, or nothing for
a strapdown IMU with ``C_bp = I``), the place, the vehicle
:class:`Motion`, the sampling, the vertical channel and the seed.

Vehicle motion (:class:`Motion`)
--------------------------------
The nominal path is a rhumb line on WGS-84: constant course ``heading``
(rad, clockwise from north) and ground ``speed`` (m/s) at constant height, so
the ENU velocity ``v_n = speed [sin(heading), cos(heading), 0]`` is constant
and ``dL/dt = v_N / (R_M + h)``, ``dlambda/dt = v_E / ((R_N + h) cos L)``.
The body attitude oscillates about ``(heading, pitch, roll)``::

    heading(t) = heading + yaw_amplitude   sin(2 pi t / yaw_period   + yaw_phase)
    pitch(t)   = pitch   + pitch_amplitude sin(2 pi t / pitch_period + pitch_phase)
    roll(t)    = roll    + roll_amplitude  sin(2 pi t / roll_period  + roll_phase)

with ``C_nb = dcm_from_euler_enu(heading(t), pitch(t), roll(t))``.  The
navigation reference point (the origin of b, about which the attitude
oscillates) has the specific force of the nominal path, ``f_n = (2
omega_ie_n + omega_en_n) x v_n - g_n``.  These are the same formulas as the
linear model's vehicle motion.

Lever arms (:class:`~rinscov.scenario.LeverArms`)
-------------------------------------------------
IMU ``k`` sits at ``l_k = lever_arms.imu(k) + lever_offsets[k]`` in b and
senses ``f_b + alpha x l_k + omega x (omega x l_k)`` (``omega =
omega_ib_b``); the log at ``lever_arms.log + lever_offsets[-1]`` senses the
velocity of its point, ``v_b + omega_eb_b x l``.  The navigator compensates
``lever_arms.compensation(k)`` (see ``docs/truth.md``).  ``lever_offsets``
are the survey errors of one run: zero unless a Monte Carlo run draws them.
"""
import math
from collections.abc import Iterable
from dataclasses import dataclass, field, fields, is_dataclass
from functools import cached_property
from typing import Any, Self, TypeAlias, cast

import numpy as np

from ..aids import VelocityLog
from ..checks import FloatArray, vector3
from ..damping import Navigation, schuler_frequency
from ..errors import RinscovError
from ..fusion import Policy, Selector, WeightedPolicy
from ..imu import ImuErrors
from ..scenario import LeverArms, Scenario, ScenarioError, Temperature, VehicleMotion
from ..schemes import FusionTable, JointSchedule, Scheme
from ..turntable import Turntable, shapes_of

VERTICAL_MODES = ("fixed", "free", "damped")
VERTICAL_ORDERS = (2, 3)
"""Orders of the damped vertical loop (``vertical_order``)."""
ALGORITHMS = {"two-sample": 2, "three-sample": 3}
"""Strapdown algorithms (see :mod:`rinscov.truth.strapdown`)."""
JsonValue: TypeAlias = dict[str, "JsonValue"] | list["JsonValue"] | str | int | float | bool | None
"""A JSON-ready value, as :func:`to_jsonable` returns."""


class TruthConfigError(RinscovError):
    """A truth-simulation configuration that cannot be run."""


def _finite(obj: object, names: Iterable[str], what: str) -> None:
    for k in names:
        v = getattr(obj, k)
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
            raise TruthConfigError(f"{what} {k} must be a finite number, got {v!r}")
        object.__setattr__(obj, k, float(v))


@dataclass(frozen=True)
class Motion(VehicleMotion):
    """Vehicle motion (see the module docstring): the linear model's
    :class:`~rinscov.scenario.VehicleMotion` (same fields: ``speed``,
    ``heading``, ``pitch``, ``roll``, the oscillation amplitudes, periods and
    phases; rad, s, m/s) with the truth kernels' layout (:meth:`vector`) and
    their stricter pitch limit.
    """

    def __post_init__(self) -> None:
        try:
            super().__post_init__()
        except ScenarioError as exc:
            raise TruthConfigError(str(exc).replace("vehicle ", "motion ", 1)) from None
        if abs(self.pitch) + abs(self.pitch_amplitude) >= math.radians(85.0):
            raise TruthConfigError("|pitch| + |pitch_amplitude| must stay below 85 deg (Euler singularity)")

    @classmethod
    def rest(cls, heading: float = 0.0, pitch: float = 0.0, roll: float = 0.0) -> Self:
        """At rest with a constant attitude."""
        return cls(heading=heading, pitch=pitch, roll=roll)

    @classmethod
    def sailing(cls, heading: float, speed: float, **oscillation: float) -> Self:
        """Constant course and speed, optionally with attitude oscillation."""
        return cls(heading=heading, speed=speed, **oscillation)

    def vector(self) -> FloatArray:
        """The 16 numbers the compiled kernels read (internal layout)."""
        w = [2.0 * math.pi / T for T in (self.yaw_period, self.pitch_period, self.roll_period)]
        return np.array([self.heading, self.pitch, self.roll, self.speed,
                         self.yaw_amplitude, self.pitch_amplitude, self.roll_amplitude,
                         w[0], w[1], w[2], self.yaw_phase, self.pitch_phase, self.roll_phase,
                         0.0, 0.0, 0.0])


@dataclass(frozen=True)
class TruthConfig:
    """One nonlinear truth run, SI throughout.

    Parameters
    ----------
    imus : tuple of ImuErrors
        One per IMU: one for a single scheme or strapdown, one per member of a
        joint schedule.
    scheme : Scheme, JointSchedule or None
        ``None``: strapdown, ``C_bp = I``.
    policy : str, FusionTable or WeightedPolicy
        Fusion policy of a joint schedule (see :class:`rinscov.fusion.Selector`).
    lag : float, s
        Lag of a single scheme's cycle (joint schedules carry their own lags).
    latitude, longitude : float, rad, at t = 0
    height : float, m
    duration : float, s, a whole number of samples and of output intervals
    sample_rate : float, Hz, IMU sampling (default 100 Hz)
    output_interval : float, s, spacing of the recorded errors (a whole
        number of samples)
    motion : Motion
    vertical : {"fixed", "free", "damped"}
        ``fixed``: computed height and vertical velocity are reset to the
        truth every step (aided; the linear model's ``fixed`` mode);
        ``free``: unaided inertial vertical channel; ``damped``: the
        second-order depth/baro loop on a perfect reference (the linear
        model's ``damped`` mode, :class:`rinscov.scenario.VerticalChannel`).
    vertical_time_constant : float, s
        ``1 / w0`` of the damped loop.
    vertical_damping : float
        Damping ratio ``zeta`` of the damped loop.
    vertical_order : {2, 3}
        Order of the damped loop: 2, or 3 with the acceleration correction
        ``a_c`` (``da_c/dt = w0**3 dh``, the closed loop ``(s + w0) (s**2 +
        2 zeta w0 s + w0**2)``; see :func:`rinscov.truth._kernels.nav_step`).
        Only with ``vertical = "damped"``.
    seed : int, numpy.random.SeedSequence or None
        Root of the noise streams (one spawned child per IMU); ``None`` draws
        fresh entropy, which the result records.
    noise : bool
        ``False`` drops every stochastic term (white noise, bias instability,
        random walk): deterministic errors only.
    quantum_gyro, quantum_accel : float
        Output quantum of the angle (rad) and velocity (m/s) increments;
        0 disables quantisation.
    initial_attitude_error : (3,) rad, ``phi`` (ENU) at t = 0, with
        ``C_n'b = (I - [phi x]) C_nb`` (see :mod:`rinscov.truth`)
    initial_velocity_error : (3,) m/s, ENU
    initial_position_error : (3,) m, ENU
    quadrature_nodes : int, Gauss-Legendre nodes per sub-interval (1..16)
    quadrature_subdivisions : int, least number of equal parts per smooth
        piece (raised automatically so that no part spans more than 0.2 rad
        of the fastest oscillation phase or mount angle)
    algorithm : {"two-sample", "three-sample"}
        Strapdown coning / sculling algorithm: the classical two-sample one,
        or the three-sample polynomial one (for vehicles whose attitude
        oscillates; see :mod:`rinscov.truth.strapdown`).
    navigation : rinscov.damping.Navigation, horizontal and azimuth damping
    log : rinscov.aids.VelocityLog or None, the velocity log
    lever_arms : rinscov.scenario.LeverArms, where the IMUs and the log sit
        in b and what the navigator compensates (default: all at the
        reference point)
    mounting : tuple of (3,) rad, per IMU of a joint run: the rotation of its
        turntable base that the navigator does not know (``C_b base_true =
        (I + [mu x]) C_b base_nominal``): the IMU's data are generated for the
        true mounting and resolved into b with the nominal one; empty: none
    turntable : tuple of rinscov.turntable.Turntable, per IMU of a joint run:
        its turntable's errors; each stopped IMU's data are generated for the
        true mount ``(I + [eps x]) C_bp`` and resolved with the nominal one,
        with ``eps`` constant through each stop (:mod:`rinscov.turntable`)
    temperature : rinscov.scenario.Temperature, the IMUs' temperature
        profile, the drive of the sensors' ``bias_per_kelvin``
    lever_offsets : tuple of (3,) m, survey errors of the lever arms of this
        run, one per IMU then one for the log, added to the true lever arms
        (the compensation keeps the surveyed values); empty: all zero
    """
    imus: tuple[ImuErrors, ...]
    scheme: Scheme | JointSchedule | None = None
    policy: Policy = "paper"
    lag: float = 0.0
    latitude: float = 0.0
    longitude: float = 0.0
    height: float = 0.0
    duration: float = 3600.0
    sample_rate: float = 100.0
    output_interval: float = 1.0
    motion: Motion = field(default_factory=Motion)
    vertical: str = "fixed"
    vertical_time_constant: float = 100.0
    vertical_damping: float = 1.0 / math.sqrt(2.0)
    vertical_order: int = 2
    seed: int | np.random.SeedSequence | None = None
    noise: bool = True
    quantum_gyro: float = 0.0
    quantum_accel: float = 0.0
    initial_attitude_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    initial_velocity_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    initial_position_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quadrature_nodes: int = 4
    quadrature_subdivisions: int = 1
    algorithm: str = "two-sample"
    navigation: Navigation = field(default_factory=Navigation)
    log: VelocityLog | None = None
    lever_arms: LeverArms = field(default_factory=LeverArms)
    lever_offsets: tuple[tuple[float, float, float], ...] = ()
    mounting: tuple[tuple[float, float, float], ...] = ()
    turntable: tuple[Turntable, ...] = ()
    temperature: Temperature = field(default_factory=Temperature)

    def __post_init__(self) -> None:
        imus = (self.imus,) if isinstance(self.imus, ImuErrors) else tuple(self.imus)
        object.__setattr__(self, "imus", imus)
        if not imus or not all(isinstance(i, ImuErrors) for i in imus):
            raise TruthConfigError("imus must be one or more ImuErrors")
        s = self.scheme
        if s is not None and not isinstance(s, (Scheme, JointSchedule)):
            raise TruthConfigError(f"scheme must be a Scheme, a JointSchedule or None, got {type(s).__name__}")
        if isinstance(s, JointSchedule):
            if len(imus) != len(s.schemes):
                raise TruthConfigError(f"the joint schedule {s.name!r} has {len(s.schemes)} members "
                                       f"but {len(imus)} IMU sets are given")
            if not isinstance(self.policy, (str, FusionTable, WeightedPolicy)):
                raise TruthConfigError("policy must be a name, a FusionTable or a WeightedPolicy")
        elif len(imus) != 1:
            raise TruthConfigError(f"a single scheme (or strapdown) takes one IMU, got {len(imus)}")
        _finite(self, ("lag", "latitude", "longitude", "height", "duration", "sample_rate",
                       "output_interval", "quantum_gyro", "quantum_accel"), "truth config")
        if abs(self.latitude) > math.radians(89.0):
            raise TruthConfigError("|latitude| must stay below 89 deg (the ENU frame is singular at the poles)")
        if not (self.duration > 0 and self.sample_rate > 0 and self.output_interval > 0):
            raise TruthConfigError("duration, sample_rate and output_interval must be positive")
        if self.quantum_gyro < 0 or self.quantum_accel < 0:
            raise TruthConfigError("quanta must not be negative")
        if not isinstance(self.motion, Motion):
            raise TruthConfigError(f"motion must be a Motion, got {type(self.motion).__name__}")
        if self.algorithm not in ALGORITHMS:
            raise TruthConfigError(f"algorithm must be one of {tuple(ALGORITHMS)}, got {self.algorithm!r}")
        if self.vertical not in VERTICAL_MODES:
            raise TruthConfigError(f"vertical must be one of {VERTICAL_MODES}, got {self.vertical!r}")
        for k in ("vertical_time_constant", "vertical_damping"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not v > 0:
                raise TruthConfigError(f"{k} must be a positive number, got {v!r}")
        o = self.vertical_order
        if isinstance(o, bool) or not isinstance(o, (int, np.integer)) or o not in VERTICAL_ORDERS:
            raise TruthConfigError(f"vertical_order must be one of {VERTICAL_ORDERS}, got {o!r}")
        if o != 2 and self.vertical != "damped":
            raise TruthConfigError(f"vertical_order {o} needs vertical = 'damped', got {self.vertical!r}")
        if not isinstance(self.noise, bool):
            raise TruthConfigError(f"noise must be True or False, got {self.noise!r}")
        if not (self.seed is None or isinstance(self.seed, np.random.SeedSequence)
                or (isinstance(self.seed, (int, np.integer)) and not isinstance(self.seed, bool) and self.seed >= 0)):
            raise TruthConfigError(f"seed must be a non-negative int, a SeedSequence or None, got {self.seed!r}")
        for k in ("initial_attitude_error", "initial_velocity_error", "initial_position_error"):
            object.__setattr__(self, k, tuple(float(v) for v in vector3(getattr(self, k), k, TruthConfigError)))
        for k, hi in (("quadrature_nodes", 16), ("quadrature_subdivisions", 1024)):
            v = getattr(self, k)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or not 1 <= v <= hi:
                raise TruthConfigError(f"{k} must be an integer in [1, {hi}], got {v!r}")
        n = self.duration * self.sample_rate
        if abs(n - round(n)) > 1e-6 * max(1.0, n) or round(n) < 1:
            raise TruthConfigError(f"duration {self.duration} s is not a whole number of samples "
                                   f"at {self.sample_rate} Hz")
        m = self.output_interval * self.sample_rate
        if abs(m - round(m)) > 1e-6 * max(1.0, m) or round(m) < 1:
            raise TruthConfigError(f"output_interval {self.output_interval} s is not a whole number "
                                   f"of samples at {self.sample_rate} Hz")
        if round(n) % round(m):
            raise TruthConfigError(f"duration {self.duration} s is not a whole number of output "
                                   f"intervals ({self.output_interval} s)")
        if not isinstance(self.navigation, Navigation):
            raise TruthConfigError("navigation must be a rinscov.damping.Navigation")
        if self.log is not None and not isinstance(self.log, VelocityLog):
            raise TruthConfigError("log must be a rinscov.aids.VelocityLog or None")
        if "external" in self.navigation.uses and self.log is None:
            raise TruthConfigError("external damping needs a velocity log (log=VelocityLog(...))")
        if any(p.start >= self.duration for p in self.navigation.phases):
            raise TruthConfigError(f"a navigation phase starts at or after the end of the run ({self.duration:g} s)")
        try:
            _ = self.damping_gains
        except RinscovError as exc:
            raise TruthConfigError(str(exc)) from None
        if not isinstance(self.lever_arms, LeverArms):
            raise TruthConfigError("lever_arms must be a rinscov.scenario.LeverArms")
        if len(self.lever_arms.imus) > len(imus):
            raise TruthConfigError(f"lever arms are given for {len(self.lever_arms.imus)} IMUs, "
                                   f"the run has {len(imus)}")
        off = tuple(self.lever_offsets)
        if not off:
            off = ((0.0, 0.0, 0.0),) * (len(imus) + 1)
        if len(off) != len(imus) + 1:
            raise TruthConfigError(f"lever_offsets must hold one (3,) offset per IMU and one for the log "
                                   f"({len(imus) + 1}), got {len(off)}")
        object.__setattr__(self, "lever_offsets",
                           tuple(tuple(float(v) for v in vector3(o, "lever offset", TruthConfigError)) for o in off))
        mo = tuple(tuple(float(v) for v in vector3(m, "mounting error", TruthConfigError)) for m in self.mounting)
        if len(mo) > len(imus):
            raise TruthConfigError(f"mounting errors are given for {len(mo)} IMUs, the run has {len(imus)}")
        if any(any(v != 0.0 for v in m) for m in mo) and not isinstance(self.scheme, JointSchedule):
            raise TruthConfigError("a mounting error needs a joint schedule (one IMU navigates in its own frame)")
        object.__setattr__(self, "mounting", mo)
        tt = tuple(self.turntable)
        if not all(isinstance(t, Turntable) for t in tt) or len(tt) > len(imus):
            raise TruthConfigError(f"turntable errors must be one Turntable per IMU ({len(imus)}), got {len(tt)}")
        if any(not t.is_zero for t in tt) and not isinstance(self.scheme, JointSchedule):
            raise TruthConfigError("turntable errors need a joint schedule (one IMU navigates in its own frame)")
        object.__setattr__(self, "turntable", tt)

    # ------------------------------------------------------------ derived
    def mount_error(self, k: int) -> FloatArray:
        """The mounting error of IMU ``k`` (from 0), (3,) rad."""
        return np.array(self.mounting[k] if k < len(self.mounting) else (0.0, 0.0, 0.0))

    def hand_over(self, k: int, n_segments: int) -> FloatArray:
        """The rotation (``n_segments``, 3) rad in b that the navigator does not
        know at each segment of IMU ``k``'s scheme: its mounting error plus its
        turntable's ``eps`` (constant through a stop)."""
        out = np.tile(self.mount_error(k), (n_segments, 1))
        if k < len(self.turntable) and not self.turntable[k].is_zero:
            from ..timeline import Timeline
            scheme = cast(JointSchedule, self.scheme).schemes[k]
            sh = shapes_of(scheme, self.turntable[k], Timeline(scheme).C0)
            eps = sh.epsilon_segments()
            out[:len(eps)] += eps
        return out

    @property
    def kind(self) -> str:
        """``"joint"``, ``"single"`` or ``"strapdown"``."""
        if isinstance(self.scheme, JointSchedule):
            return "joint"
        return "single" if self.scheme is not None else "strapdown"

    @cached_property
    def selector(self) -> Selector | None:
        """The fusion selector of a joint run (schedule and policy resolved
        once per configuration); None otherwise."""
        if not isinstance(self.scheme, JointSchedule):
            return None
        try:
            return Selector(self.scheme, self.policy)
        except RinscovError as exc:
            raise TruthConfigError(str(exc)) from None

    @property
    def n_imu(self) -> int:
        return len(self.imus)

    @cached_property
    def damping_gains(self) -> tuple[float, float, float, float, float]:
        """``(k1, k2, a, tau2, kappa)`` of the horizontal and azimuth damping
        (see :func:`rinscov.truth._kernels.nav_step`), designed for the
        Schuler frequency of the initial place as the linear model does;
        unused designs give ``(0, 0, 0, 1, 0)``."""
        ws = schuler_frequency(self.latitude, self.height)
        uses = self.navigation.uses
        k1, k2 = self.navigation.external.gains(ws) if "external" in uses else (0.0, 0.0)
        a, t2 = 0.0, 1.0
        if "internal" in uses:
            d = self.navigation.internal.design(ws)
            a, t2 = 1.0 - d["lead_time"] / d["lag_time"], d["lag_time"]
        kappa = (self.navigation.azimuth.gain(ws, k2, self.latitude, self.height)
                 if self.navigation.azimuth_used else 0.0)
        return k1, k2, a, t2, kappa

    def lever_arm(self, k: int | None) -> FloatArray:
        """True lever arm of IMU ``k`` (0-based; None: the log), m, (3,): the
        surveyed value plus this run's offset."""
        i = len(self.imus) if k is None else k
        base = self.lever_arms.log if k is None else self.lever_arms.imu(k)
        return base + np.array(self.lever_offsets[i])

    def lever_compensation(self, k: int | None) -> FloatArray:
        """The lever arm the navigator compensates for IMU ``k`` (None: the
        log), m, (3,)."""
        return self.lever_arms.compensation(k)

    @property
    def has_lever_arms(self) -> bool:
        """True when some true or compensated lever arm is non-zero."""
        ks: list[int | None] = [*range(len(self.imus)), None]
        return any(np.any(self.lever_arm(k) != 0) or np.any(self.lever_compensation(k) != 0) for k in ks)

    @property
    def n_samples(self) -> int:
        return int(round(self.duration * self.sample_rate))

    @property
    def output_every(self) -> int:
        """Samples per output interval."""
        return int(round(self.output_interval * self.sample_rate))

    def replace(self, **changes: Any) -> Self:
        """Copy with some fields changed (``dataclasses.replace``)."""
        from dataclasses import replace
        return replace(self, **changes)

    def scaled(self, factor: float) -> Self:
        """Copy with every IMU error term multiplied by ``factor``."""
        return self.replace(imus=tuple(i.scaled(factor) for i in self.imus))

    @classmethod
    def from_scenario(cls, scenario: Scenario, **overrides: Any) -> Self:
        """Truth configuration of a linear-analysis scenario.

        ``scenario`` is read by attribute (``imus``, ``scheme``, ``schedule``,
        ``policy``, ``latitude``, ``longitude``, ``height``, ``duration``,
        ``vehicle``, ``vertical.mode``, ``initial``, ``navigation``, ``log``,
        ``lever_arms``); keyword ``overrides``
        replace any field (``sample_rate``, ``seed``, ...).
        """
        veh = scenario.vehicle
        # every field of VehicleMotion has a (float) default
        given = cast(dict[str, float], {f.name: getattr(veh, f.name, f.default) for f in fields(VehicleMotion)})
        motion = Motion(**given)
        vch = scenario.vertical
        mode = getattr(vch, "mode", vch)
        if mode not in VERTICAL_MODES:
            raise TruthConfigError(f"the truth simulator has no {mode!r} vertical channel; "
                                   f"use one of {VERTICAL_MODES}")
        rot = scenario.schedule if getattr(scenario, "schedule", None) is not None else scenario.scheme
        init = scenario.initial
        kw: dict[str, Any]
        kw = dict(imus=tuple(scenario.imus), scheme=rot, policy=scenario.policy,
                  latitude=scenario.latitude, longitude=scenario.longitude, height=scenario.height,
                  duration=scenario.duration, motion=motion, vertical=mode,
                  vertical_time_constant=getattr(vch, "time_constant", 100.0),
                  vertical_damping=getattr(vch, "damping", 1.0 / math.sqrt(2.0)),
                  vertical_order=getattr(vch, "order", 2),
                  initial_attitude_error=tuple(init.attitude), initial_velocity_error=tuple(init.velocity),
                  initial_position_error=tuple(init.position),
                  navigation=getattr(scenario, "navigation", Navigation()), log=getattr(scenario, "log", None),
                  lever_arms=getattr(scenario, "lever_arms", LeverArms()),
                  mounting=tuple(getattr(scenario, "mounting", ())),
                  turntable=tuple(getattr(scenario, "turntable", ())),
                  temperature=getattr(scenario, "temperature", Temperature()))
        kw.update(overrides)
        return cls(**kw)


def to_jsonable(obj: object) -> JsonValue:
    """Plain JSON-ready structure (dicts, lists, numbers, strings) of a
    configuration or any nested dataclass / array; dataclasses carry their
    type name under ``"type"``; non-finite floats become strings."""
    if is_dataclass(obj) and not isinstance(obj, type):
        out: dict[str, JsonValue] = {"type": type(obj).__name__}
        for f in fields(obj):
            out[f.name] = to_jsonable(getattr(obj, f.name))
        return out
    if isinstance(obj, np.random.SeedSequence):
        return {"type": "SeedSequence", "entropy": str(obj.entropy), "spawn_key": list(obj.spawn_key)}
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else str(v)
    if obj is None or isinstance(obj, str):
        return obj
    return repr(obj)
