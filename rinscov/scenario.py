"""Scenarios: what is analysed (IMUs, rotation, place, motion, aiding, time).

A :class:`Scenario` is the complete, SI-valued input of the linear error
analysis (:mod:`rinscov.linear.propagate`, :mod:`rinscov.linear.budget`) and of the
nonlinear truth simulation.  It is a frozen dataclass; scenario files are
read into it by :mod:`rinscov.io.scenariofiles`.

Vehicle motion (:class:`VehicleMotion`)
---------------------------------------
The nominal trajectory is a rhumb line: constant course ``heading`` (rad,
clockwise from north) and constant ground ``speed`` (m/s) at constant height,
so the ENU velocity ``v_n = speed * [sin(heading), cos(heading), 0]`` is
constant and the latitude obeys ``dL/dt = v_N / (R_M + h)``.  The body
attitude oscillates about that course::

    heading(t) = heading + yaw_amplitude   * sin(2 pi t / yaw_period   + yaw_phase)
    pitch(t)   =           pitch_amplitude * sin(2 pi t / pitch_period + pitch_phase)
    roll(t)    =           roll_amplitude  * sin(2 pi t / roll_period  + roll_phase)

with ``C_nb = dcm_from_euler_enu(heading(t), pitch(t), roll(t))`` (see
:func:`rinscov.frames.dcm_from_euler_enu`).  The IMU sits at the centre of
rotation (no lever arm), so the specific force in n is that of the nominal
trajectory, ``f_n = (2 omega_ie_n + omega_en_n) x v_n - g_n``.

Vertical channel (:class:`VerticalChannel`)
-------------------------------------------
``fixed``  height and vertical velocity are aided perfectly (a ship at the
           sea surface): the states ``dv_U`` and ``dr_U`` are held at zero,
           nothing drives them and they drive nothing.  A mechanisation that
           matches it resets computed height and vertical velocity to the
           true ones at every step.
``free``   the unaided inertial vertical channel (unstable, gravity gradient
           ``2 g / R``).
``damped`` a depth/baro loop on a perfect height reference ``h_ref``,
           ``dh = h - h_ref``, ``w0 = 1 / time_constant``, ``zeta`` the
           damping ratio; ``order`` 2 (the default) or 3.

Order 2: ``d(dr_U)/dt = dv_U - k1 dr_U`` and ``d(dv_U)/dt = ... - k2 dr_U``
with ``k1 = 2 zeta w0``, ``k2 = w0**2 + 2 g / R`` (so that the closed loop is
``s**2 + 2 zeta w0 s + w0**2``).  A constant vertical accelerometer bias
``b`` leaves ``dh = b / w0**2``.

Order 3 (the baro-inertial loop with an acceleration-correction state; see
Titterton & Weston 2004, the chapter on the vertical channel, and Widnall &
Sinha 1980, "Optimizing the gains of the baro-inertial vertical channel", J.
Guidance and Control): the mechanisation is ::

    dh/dt   = v_U - k1 dh
    dv_U/dt = f_U - g - k2 dh - a_c
    da_c/dt = k3 dh

``a_c`` (m/s^2) is the loop's estimate of the vertical accelerometer bias
and gravity error.  Linearised about the truth, with the gravity gradient
``d(dg)/dh = +2 g / R`` and an accelerometer error ``u``::

    s dh = dv_U - k1 dh
    s dv_U = (2 g / R - k2) dh - a_c + u
    s a_c = k3 dh

Eliminating ``dv_U = (s + k1) dh`` and ``a_c = k3 dh / s`` gives
``(s**3 + k1 s**2 + (k2 - 2 g / R) s + k3) dh = s u``.  The poles are
placed at ``(s + w0) (s**2 + 2 zeta w0 s + w0**2) = s**3 + (1 + 2 zeta) w0
s**2 + (1 + 2 zeta) w0**2 s + w0**3``, hence ::

    k1 = (1 + 2 zeta) w0,   k2 = (1 + 2 zeta) w0**2 + 2 g / R,   k3 = w0**3

(``zeta = 1``: the triple pole at ``-w0``, ``k1 = 3 w0``, ``k2 = 3 w0**2 +
2 g / R``).  To a constant bias ``u = b`` (``u(s) = b / s``) the errors are
``dh(s) = b / D(s)``, ``a_c(s) = k3 b / (s D(s))``, so ``dh -> 0``,
``dv_U -> 0`` and ``a_c -> b``: the third-order loop removes the standing
height error ``b / w0**2`` of the second-order one.

Aiding (:class:`Aiding`)
------------------------
Optional Kalman-filter aiding for :mod:`rinscov.linear.kalman`: periodic
:class:`Measurement` updates (position fixes, zero velocity at mooring,
depth, the velocity log / DVL) and the :class:`FilterModel` the filter
assumes (by default the true
model; otherwise a consider analysis gives the true covariance of the
mismatched filter).  The free-inertial analyses ignore it.

Physical bounds (:data:`BOUNDS`)
--------------------------------
Every quantity is checked when the dataclass is built, so every command
refuses the same values: the height lies between the deepest ocean and the
stratosphere, ``|latitude| <= 89 deg`` (the ENU frame is singular at the
poles), ``|pitch| + |pitch_amplitude| < 85 deg`` (the Euler angles of the
motion are singular at 90 deg; both models keep a margin),
``|roll| + |roll_amplitude| < 90 deg``, speed below that of sound in air, and
periods, steps and durations positive.  Each error names the field
(``key``), which the file loader turns into the key of the file.
"""
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from .aids import VelocityLog
from .checks import FloatArray, vector3
from .damping import Navigation, schuler_frequency
from .errors import RinscovError
from .frames import dcm_from_euler_enu
from .fusion import Policy, Selector, policy_names
from .imu import ImuErrors
from .schemes import FusionTable, JointSchedule, Scheme
from .turntable import Turntable, TurntableError, TurntableShapes, shapes_of

BOUNDS = {
    "height": (-11_000.0, 30_000.0, "m", "from the deepest ocean to the stratosphere"),
    "longitude": (-2 * math.pi, 2 * math.pi, "rad", "one turn either way"),
    "speed": (0.0, 340.0, "m/s", "a ship, a submarine or a subsonic vehicle"),
}
"""Bounds of scenario quantities: ``key: (low, high, unit, reason)``, SI."""
MAX_PITCH = math.radians(85.0)
"""``|pitch| + |pitch_amplitude|`` must stay below this, rad."""
MAX_ROLL = math.radians(90.0)
"""``|roll| + |roll_amplitude|`` must stay below this, rad (beyond: upside down)."""
MAX_LATITUDE = math.radians(89.0)
"""``|latitude|`` must not exceed this, rad."""

VERTICAL_MODES = ("fixed", "free", "damped")
VERTICAL_ORDERS = (2, 3)
"""Orders of the damped vertical loop (:class:`VerticalChannel`)."""


class ScenarioError(RinscovError):
    """A scenario that cannot be analysed; the message says why."""


MAX_LEVER_ARM = 500.0
"""Largest lever-arm component accepted, m (a ship's length)."""


@dataclass(frozen=True)
class LeverArms:
    """Where the sensors sit in the vehicle frame b (right, forward, up), m.

    The navigation solution refers to the origin of b, the vehicle's
    navigation reference point; the vehicle's attitude oscillation turns about
    it.  ``imus[k]`` is the centre of rotation of IMU ``k``'s mount (its
    accelerometers sense the specific force there, ``f_b + alpha x l + omega
    x (omega x l)``, ``omega = omega_ib_b``, ``alpha`` its rate), ``log`` the
    log / DVL transducer (it senses the velocity of its own point, ``v_b +
    omega_eb_b x l``).  See ``docs/lever_arms.md``.

    Parameters
    ----------
    imus : tuple of (3,) arrays, m, one per IMU of the scenario (or empty:
        every IMU at the reference point)
    log : (3,) array, m
    compensated : bool
        True (default): the navigation compensates every lever arm with its
        surveyed value (the numbers above), so only the survey error is
        left; False: it assumes every sensor at the reference point (the
        paper's one-point fusion), so the whole lever arm is an error.
    sigma : float, m, 1-sigma per axis of the survey error of every lever
        arm (independent random constants; 0: the survey is exact)
    """
    imus: tuple[FloatArray, ...] = ()
    log: FloatArray = field(default_factory=lambda: np.zeros(3))
    compensated: bool = True
    sigma: float = 0.0

    def __post_init__(self) -> None:
        arms = tuple(vector3(a, f"lever arm of IMU {k + 1}", ScenarioError) for k, a in enumerate(self.imus))
        object.__setattr__(self, "imus", arms)
        object.__setattr__(self, "log", vector3(self.log, "lever arm of the log", ScenarioError))
        for k, a in [(f"imu{k + 1}", a) for k, a in enumerate(arms)] + [("log", self.log)]:
            if np.max(np.abs(a)) > MAX_LEVER_ARM:
                raise ScenarioError(f"lever arm {k} must stay within {MAX_LEVER_ARM:g} m of the reference point "
                                    f"on every axis, got {np.max(np.abs(a)):g} m", key=k)
        if not isinstance(self.compensated, bool):
            raise ScenarioError(f"lever-arm compensated must be true or false, got {self.compensated!r}",
                                key="compensated")
        v = self.sigma
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise ScenarioError(f"lever-arm sigma must be a non-negative length, got {v!r}", key="sigma")
        object.__setattr__(self, "sigma", float(v))

    def imu(self, k: int) -> FloatArray:
        """True lever arm of IMU ``k`` (0-based), m, (3,)."""
        return self.imus[k] if k < len(self.imus) else np.zeros(3)

    def compensation(self, k: int | None) -> FloatArray:
        """The lever arm the navigation compensates for IMU ``k`` (None: the
        log), m, (3,): the surveyed value, or zero when not compensated."""
        arm = self.log if k is None else self.imu(k)
        return arm if self.compensated else np.zeros(3)

    def error(self, k: int | None) -> FloatArray:
        """Deterministic lever-arm error ``l - l_hat`` of IMU ``k`` (None:
        the log), m, (3,): zero when compensated, the lever arm otherwise."""
        arm = self.log if k is None else self.imu(k)
        return np.zeros(3) if self.compensated else arm

    @property
    def present(self) -> bool:
        """True when some lever arm is non-zero."""
        return any(np.any(a != 0) for a in self.imus) or bool(np.any(self.log != 0))

    @property
    def has_error(self) -> bool:
        """True when the navigation is left with a lever-arm error (the
        error states of the linear model exist)."""
        return self.sigma > 0 or (not self.compensated and self.present)


@dataclass(frozen=True)
class VehicleMotion:
    """Nominal vehicle motion (see the module docstring).

    Parameters
    ----------
    speed : float, m/s (>= 0)
    heading : float, rad, course and mean heading, clockwise from north
    pitch, roll : float, rad, mean pitch (nose up) and roll (right wing down)
    yaw_amplitude, pitch_amplitude, roll_amplitude : float, rad
    yaw_period, pitch_period, roll_period : float, s (> 0)
    yaw_phase, pitch_phase, roll_phase : float, rad
    """
    speed: float = 0.0
    heading: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0
    yaw_amplitude: float = 0.0
    pitch_amplitude: float = 0.0
    roll_amplitude: float = 0.0
    yaw_period: float = 10.0
    pitch_period: float = 10.0
    roll_period: float = 10.0
    yaw_phase: float = 0.0
    pitch_phase: float = 0.0
    roll_phase: float = 0.0

    def __post_init__(self) -> None:
        for k in ("speed", "heading", "pitch", "roll", "yaw_amplitude", "pitch_amplitude", "roll_amplitude",
                  "yaw_period", "pitch_period", "roll_period", "yaw_phase", "pitch_phase", "roll_phase"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ScenarioError(f"vehicle {k} must be a finite number, got {v!r}", key=k)
        lo, hi, unit, why = BOUNDS["speed"]
        if not lo <= self.speed <= hi:
            raise ScenarioError(f"vehicle speed must lie in [{lo:g}, {hi:g}] {unit} ({why}), "
                                f"got {self.speed:g} {unit}", key="speed")
        for k in ("yaw_period", "pitch_period", "roll_period"):
            if not getattr(self, k) > 0:
                raise ScenarioError(f"vehicle {k} must be positive, got {getattr(self, k):g} s", key=k)
        if abs(self.pitch) + abs(self.pitch_amplitude) >= MAX_PITCH:
            raise ScenarioError(f"|pitch| + |pitch_amplitude| must stay below {math.degrees(MAX_PITCH):g} deg "
                                f"(Euler singularity at 90 deg), got {math.degrees(abs(self.pitch)):g} + "
                                f"{math.degrees(abs(self.pitch_amplitude)):g} deg",
                                key="pitch" if abs(self.pitch) >= abs(self.pitch_amplitude) else "pitch_amplitude")
        if abs(self.roll) + abs(self.roll_amplitude) >= MAX_ROLL:
            raise ScenarioError(f"|roll| + |roll_amplitude| must stay below {math.degrees(MAX_ROLL):g} deg "
                                f"(beyond, the vehicle is upside down), got {math.degrees(abs(self.roll)):g} + "
                                f"{math.degrees(abs(self.roll_amplitude)):g} deg",
                                key="roll" if abs(self.roll) >= abs(self.roll_amplitude) else "roll_amplitude")

    @property
    def static(self) -> bool:
        """True for a vehicle at rest with constant attitude."""
        return (self.speed == 0.0 and self.yaw_amplitude == 0.0 and self.pitch_amplitude == 0.0
                and self.roll_amplitude == 0.0)

    @property
    def oscillates(self) -> bool:
        return self.yaw_amplitude != 0.0 or self.pitch_amplitude != 0.0 or self.roll_amplitude != 0.0

    @property
    def v_n(self) -> FloatArray:
        """Nominal ENU velocity, m/s, (3,)."""
        return self.speed * np.array([math.sin(self.heading), math.cos(self.heading), 0.0])

    def euler(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Heading, pitch, roll and their rates at times ``t`` (n,), rad and rad/s:
        six (n,) arrays ``(H, P, R, dH, dP, dR)``."""
        t = np.asarray(t, dtype=float)
        out: list[FloatArray] = []
        rates: list[FloatArray] = []
        for base, a, T, ph in ((self.heading, self.yaw_amplitude, self.yaw_period, self.yaw_phase),
                               (self.pitch, self.pitch_amplitude, self.pitch_period, self.pitch_phase),
                               (self.roll, self.roll_amplitude, self.roll_period, self.roll_phase)):
            w = 2.0 * math.pi / T
            out.append(base + a * np.sin(w * t + ph))
            rates.append(a * w * np.cos(w * t + ph))
        return cast(tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray],
                    (*out, *rates))      # three angles, then their three rates

    def attitude(self, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``C_nb(t)`` (n, 3, 3) and ``omega_nb_b(t)`` (n, 3), rad/s.

        ``C_nb = Rz(-H) Rx(P) Ry(R)`` so ``omega_nb_b = Ry(R)^T Rx(P)^T
        [0, 0, -dH] + Ry(R)^T [dP, 0, 0] + [0, dR, 0]``.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        H, P, R, dH, dP, dR = self.euler(t)
        C = dcm_from_euler_enu(H, P, R)
        if C.ndim == 2:
            C = np.broadcast_to(C, (len(t), 3, 3)).copy()
        cP, sP, cR, sR = np.cos(P), np.sin(P), np.cos(R), np.sin(R)
        # Rx(P)^T [0,0,-dH] = [0, -sP*(-dH)... ] computed explicitly
        a = np.stack([np.zeros_like(t), sP * (-dH), cP * (-dH)], axis=1)   # Rx(P)^T @ [0,0,-dH]
        a[:, 0] += dP
        # Ry(R)^T @ a
        w = np.stack([cR * a[:, 0] - sR * a[:, 2], a[:, 1], sR * a[:, 0] + cR * a[:, 2]], axis=1)
        w[:, 1] += dR
        return C, w

    def angular_acceleration(self, t: ArrayLike) -> FloatArray:
        """``d omega_nb_b / dt`` (n, 3), rad/s^2: the time derivative of
        :meth:`attitude`'s ``omega_nb_b = [cR dP + sR cP dH, dR - sP dH,
        sR dP - cR cP dH]``, with the Euler angles' second derivatives
        ``-a w^2 sin(w t + phase)``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        H, P, R, dH, dP, dR = self.euler(t)
        dd = []
        for a, T, ph in ((self.yaw_amplitude, self.yaw_period, self.yaw_phase),
                         (self.pitch_amplitude, self.pitch_period, self.pitch_phase),
                         (self.roll_amplitude, self.roll_period, self.roll_phase)):
            w = 2.0 * math.pi / T
            dd.append(-a * w * w * np.sin(w * t + ph))
        ddH, ddP, ddR = dd
        cP, sP, cR, sR = np.cos(P), np.sin(P), np.cos(R), np.sin(R)
        return np.stack([-sR * dR * dP + cR * ddP + cR * dR * cP * dH - sR * sP * dP * dH + sR * cP * ddH,
                         ddR - cP * dP * dH - sP * ddH,
                         cR * dR * dP + sR * ddP + sR * dR * cP * dH + cR * sP * dP * dH - cR * cP * ddH], axis=1)


@dataclass(frozen=True)
class VerticalChannel:
    """Vertical channel treatment (see the module docstring).

    Parameters
    ----------
    mode : {"fixed", "free", "damped"}
    time_constant : float, s, of the damped loop (``w0 = 1 / time_constant``)
    damping : float, damping ratio ``zeta`` of the damped loop
    order : {2, 3}, order of the damped loop (3 adds the acceleration
        correction ``a_c``; only with ``mode = "damped"``)
    """
    mode: str = "fixed"
    time_constant: float = 100.0
    damping: float = 1.0 / math.sqrt(2.0)
    order: int = 2

    def __post_init__(self) -> None:
        if self.mode not in VERTICAL_MODES:
            raise ScenarioError(f"vertical channel mode must be one of {', '.join(VERTICAL_MODES)}, "
                                f"got {self.mode!r}", key="mode")
        for k in ("time_constant", "damping"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not v > 0:
                raise ScenarioError(f"vertical loop {k} must be a positive number, got {v!r}", key=k)
        o = self.order
        if isinstance(o, bool) or not isinstance(o, int) or o not in VERTICAL_ORDERS:
            raise ScenarioError(f"vertical loop order must be one of {', '.join(map(str, VERTICAL_ORDERS))} "
                                f"(an integer), got {o!r}", key="order")
        if o != 2 and self.mode != "damped":
            raise ScenarioError(f"a vertical loop order applies to the damped channel only; mode is "
                                f"{self.mode!r}, give mode = \"damped\" or leave the order out", key="order")

    def gains(self, g: float | FloatArray, R: float | FloatArray) -> tuple[float, float | FloatArray]:
        """``(k1, k2)`` of the damped loop, 1/s and 1/s^2 (order 2 or 3; see
        the module docstring)."""
        w0 = 1.0 / self.time_constant
        if self.order == 3:
            c = 1.0 + 2.0 * self.damping
            return c * w0, c * w0 * w0 + 2.0 * g / R
        return 2.0 * self.damping * w0, w0 * w0 + 2.0 * g / R

    @property
    def k3(self) -> float:
        """Gain of the acceleration correction ``da_c/dt = k3 dh``, 1/s^3
        (``w0**3`` for order 3, 0 for order 2)."""
        return (1.0 / self.time_constant) ** 3 if self.order == 3 else 0.0


@dataclass(frozen=True)
class InitialErrors:
    """Initial navigation errors; used as values in deterministic runs and as
    1-sigma values in covariance runs (sign ignored).

    Parameters
    ----------
    attitude : (3,) rad, psi (= phi at t = 0 when the position error is zero)
    velocity : (3,) m/s, ENU
    position : (3,) m, ENU
    """
    attitude: FloatArray = field(default_factory=lambda: np.zeros(3))
    velocity: FloatArray = field(default_factory=lambda: np.zeros(3))
    position: FloatArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        for k in ("attitude", "velocity", "position"):
            object.__setattr__(self, k, vector3(getattr(self, k), f"initial {k}", ScenarioError))

    @property
    def vector(self) -> FloatArray:
        """The 9 nav-state values in state order (psi, dv, dr)."""
        return np.concatenate([self.attitude, self.velocity, self.position])


AIDING_KINDS = ("position", "zero_velocity", "depth", "velocity_log")
"""Measurement kinds of :class:`Measurement`: ``position`` (east and north
position, m), ``zero_velocity`` (the velocity of a vehicle at rest, m/s, east
and north, and up when the vertical channel is not fixed), ``depth`` (the
vertical position, m; needs a free or damped vertical channel),
``velocity_log`` (the reading of the scenario's velocity log / DVL,
:attr:`Scenario.log`, against the INS velocity resolved in the log frame,
m/s, three axes; needs a log)."""
FILTER_IGNORABLE = ("bias", "scale", "asym", "mis", "gm", "random_walk", "white")
"""Sensor-error kinds a filter model may leave out (:class:`FilterModel`),
each for both triads or prefixed ``gyro_`` / ``accel_`` for one: the 3
biases, symmetric and asymmetric scale factors, the 6 misalignments, the
Gauss-Markov bias states, the rate / acceleration random walks and the white
noise (ARW, VRW)."""
LOG_IGNORABLE = ("log",)
"""Velocity-log error kinds a filter model may leave out (never prefixed):
``log``, all the log's error states (scale, misalignment, bias, sea
current); the log's white noise stays, it is the measurement noise."""


@dataclass(frozen=True)
class Measurement:
    """A periodic aiding measurement (a Kalman update of the error analysis).

    Parameters
    ----------
    kind : one of :data:`AIDING_KINDS`
    sigma : float or None, 1-sigma of the true measurement noise per axis, m
        (position, depth) or m/s (zero velocity, velocity log); independent
        between axes and between updates.  None only for ``velocity_log``:
        the log's white-noise density over the interval, ``noise /
        sqrt(interval)`` per log axis (the mean of white noise over the
        interval, :func:`rinscov.linear.kalman.measurement_sigmas`)
    interval : float, s, time between updates
    start : float or None, s, time of the first update (None: one interval)
    end : float or None, s, no update after this time (None: none after the
        scenario's duration)
    filter_sigma : float or None, the noise sigma the filter assumes (None:
        ``sigma``, or for a velocity log without ``sigma`` the derived values)
    outages : tuple of (start, end), s: no update at a time inside any of
        these closed intervals (a GNSS outage, a stretch out of sight of
        charted marks)
    reset : bool, the navigation takes the measured quantity as it is (the
        computed position is set to the fix, the velocity to zero, the
        height to the depth gauge's) instead of filtering it: the gain is
        the one that removes the measured error, ``K = H^T (H H^T)^-1``, in
        the analysis and in the real filter alike (not for a velocity log)
    """
    kind: str
    sigma: float | None
    interval: float
    start: float | None = None
    end: float | None = None
    filter_sigma: float | None = None
    outages: tuple[tuple[float, float], ...] = ()
    reset: bool = False

    def __post_init__(self) -> None:
        if self.kind not in AIDING_KINDS:
            raise ScenarioError(f"aiding measurement kind must be one of {AIDING_KINDS}, got {self.kind!r}")
        optional = ("start", "end", "filter_sigma") + (("sigma",) if self.kind == "velocity_log" else ())
        for k in ("sigma", "interval", "start", "end", "filter_sigma"):
            v = getattr(self, k)
            if v is None and k in optional:
                continue
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise ScenarioError(f"aiding {self.kind} {k} must be a finite number, got {v!r}", key=k)
        bad_sigma = self.sigma is not None and not self.sigma > 0
        if bad_sigma or (self.filter_sigma is not None and not self.filter_sigma > 0):
            raise ScenarioError(f"aiding {self.kind}: sigma and filter_sigma must be positive",
                                key="sigma" if bad_sigma else "filter_sigma")
        if not self.interval > 0:
            raise ScenarioError(f"aiding {self.kind}: interval must be positive, got {self.interval:g} s",
                                key="interval")
        if self.start is not None and not self.start > 0:
            raise ScenarioError(f"aiding {self.kind}: start must be positive (an update at t = 0 "
                                f"is the initial covariance), got {self.start:g} s", key="start")
        if self.end is not None and self.end < self.first:
            raise ScenarioError(f"aiding {self.kind}: end {self.end:g} s comes before the first update "
                                f"at {self.first:g} s", key="end")
        outs = []
        for o in self.outages:
            if (len(o) != 2 or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                       and math.isfinite(v) for v in o)):
                raise ScenarioError(f"aiding {self.kind}: an outage is a pair (start, end) of finite times, "
                                    f"got {o!r}", key="outages")
            a, b = float(o[0]), float(o[1])
            if not 0.0 <= a < b:
                raise ScenarioError(f"aiding {self.kind}: an outage must start at or after 0 and end after it "
                                    f"starts, got {a:g} s to {b:g} s", key="outages")
            outs.append((a, b))
        object.__setattr__(self, "outages", tuple(outs))
        if not isinstance(self.reset, bool):
            raise ScenarioError(f"aiding {self.kind}: reset must be true or false, got {self.reset!r}", key="reset")
        if self.reset and self.kind == "velocity_log":
            raise ScenarioError("aiding velocity_log: a log reading cannot reset the navigation (it observes "
                                "velocity and attitude together); filter it (reset = false)", key="reset")

    @property
    def first(self) -> float:
        """Time of the first update, s."""
        return self.interval if self.start is None else float(self.start)

    @property
    def assumed_sigma(self) -> float | None:
        """The noise sigma the filter uses, same unit as ``sigma`` (None:
        derived from the log, as ``sigma``)."""
        return self.sigma if self.filter_sigma is None else self.filter_sigma

    def times(self, duration: float) -> FloatArray:
        """Update times in ``[first, min(end, duration)]`` outside the outages, s, (n,)."""
        last = duration if self.end is None else min(self.end, duration)
        if self.first > last * (1.0 + 1e-12):
            return np.zeros(0)
        n = int(math.floor((last - self.first) / self.interval * (1.0 + 1e-12) + 1e-9))
        t = np.round(self.first + self.interval * np.arange(n + 1, dtype=float), 9).astype(float)
        for a, b in self.outages:
            t = t[(t < a - 1e-9) | (t > b + 1e-9)]
        return t


@dataclass(frozen=True)
class FilterModel:
    """The model the Kalman filter assumes (consider analysis).  The default
    is the true model of the scenario (an optimal filter).

    The filter's dynamics are those of the scenario (same rotation scheme,
    fusion, place, motion and vertical channel); it may differ in what it
    believes about the sensors.

    Parameters
    ----------
    imus : tuple of ImuErrors or None, the error sets the filter assumes (one
        per scenario IMU; None: the scenario's)
    sigma_scale : float, every stated sigma of those sets multiplied by it
    ignores : tuple of str, sensor-error kinds the filter does not model
        (:data:`FILTER_IGNORABLE`, optionally prefixed ``gyro_`` or
        ``accel_``, and :data:`LOG_IGNORABLE`); they are zero in the
        filter's model
    initial : InitialErrors or None, the initial 1-sigma the filter assumes
        (None: the scenario's)
    """
    imus: tuple[ImuErrors, ...] | None = None
    sigma_scale: float = 1.0
    ignores: tuple[str, ...] = ()
    initial: InitialErrors | None = None

    def __post_init__(self) -> None:
        if self.imus is not None:
            imus = (self.imus,) if isinstance(self.imus, ImuErrors) else tuple(self.imus)
            if not imus or not all(isinstance(i, ImuErrors) for i in imus):
                raise ScenarioError("filter imus must be one or more ImuErrors")
            object.__setattr__(self, "imus", imus)
        v = self.sigma_scale
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or not v >= 0:
            raise ScenarioError(f"filter sigma_scale must be a finite number >= 0, got {v!r}", key="sigma_scale")
        ign = (self.ignores,) if isinstance(self.ignores, str) else tuple(self.ignores)
        for name in ign:
            if name in LOG_IGNORABLE:
                continue
            base = name.split("_", 1)[1] if name.startswith(("gyro_", "accel_")) else name
            if base not in FILTER_IGNORABLE:
                raise ScenarioError(f"filter ignores {name!r}: expected one of {', '.join(FILTER_IGNORABLE)}, "
                                    f"optionally prefixed gyro_ or accel_, or {', '.join(LOG_IGNORABLE)}",
                                    key="ignores")
        object.__setattr__(self, "ignores", ign)
        if self.initial is not None and not isinstance(self.initial, InitialErrors):
            raise ScenarioError("filter initial must be an InitialErrors")

    @property
    def is_truth(self) -> bool:
        """True when the filter's model is the scenario's own (optimal filter)."""
        return self.imus is None and self.sigma_scale == 1.0 and not self.ignores and self.initial is None

    def ignored(self, sensor: str, kind: str) -> bool:
        """True when the filter leaves out ``kind`` of ``sensor`` ("gyro"/"accel")."""
        return kind in self.ignores or f"{sensor}_{kind}" in self.ignores

    @property
    def ignores_log(self) -> bool:
        """True when the filter leaves out the velocity log's error states."""
        return "log" in self.ignores


@dataclass(frozen=True)
class Aiding:
    """Aiding of the navigation by a Kalman filter (see :mod:`rinscov.linear.kalman`).

    Parameters
    ----------
    measurements : tuple of Measurement
    filter : FilterModel, what the filter assumes (default: the truth)
    gate : float or None, probability of the chi-square innovation gate of
        the truth filter (:mod:`rinscov.closedloop`): a measurement set whose
        NIS exceeds that quantile of its dimension is rejected.  None: every
        measurement is used.  The covariance analysis assumes none is
        rejected (a rejection depends on the data).
    """
    measurements: tuple[Measurement, ...] = ()
    filter: FilterModel = field(default_factory=FilterModel)
    gate: float | None = None

    def __post_init__(self) -> None:
        ms = (self.measurements,) if isinstance(self.measurements, Measurement) else tuple(self.measurements)
        if not all(isinstance(m, Measurement) for m in ms):
            raise ScenarioError("aiding measurements must be Measurement objects")
        object.__setattr__(self, "measurements", ms)
        if not isinstance(self.filter, FilterModel):
            raise ScenarioError("aiding filter must be a FilterModel")
        g = self.gate
        if g is not None and (not isinstance(g, (int, float)) or isinstance(g, bool) or not 0.0 < g < 1.0):
            raise ScenarioError(f"aiding gate must be a probability strictly between 0 and 1 (e.g. 0.999), "
                                f"got {g!r}", key="gate")


@dataclass(frozen=True)
class Temperature:
    """The IMUs' temperature above their calibration temperature, K:

        dT(t) = warmup_kelvin exp(-t / warmup_time) + cycle_kelvin sin(2 pi t / cycle_period + cycle_phase)

    (a warm-up that settles, and a daily cycle), the drive of each sensor's
    ``bias_per_kelvin``.

    Parameters
    ----------
    warmup_kelvin : float, K, at t = 0
    warmup_time : float, s, the warm-up's time constant (> 0)
    cycle_kelvin : float, K, amplitude of the cycle
    cycle_period : float, s (> 0)
    cycle_phase : float, rad
    """
    warmup_kelvin: float = 0.0
    warmup_time: float = 3600.0
    cycle_kelvin: float = 0.0
    cycle_period: float = 86400.0
    cycle_phase: float = 0.0

    def __post_init__(self) -> None:
        for name in ("warmup_kelvin", "warmup_time", "cycle_kelvin", "cycle_period", "cycle_phase"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ScenarioError(f"temperature {name} must be a finite number, got {v!r}", key=name)
            object.__setattr__(self, name, float(v))
        for name in ("warmup_time", "cycle_period"):
            if not getattr(self, name) > 0.0:
                raise ScenarioError(f"temperature {name} must be positive", key=name)
        if max(abs(self.warmup_kelvin), abs(self.cycle_kelvin)) > MAX_KELVIN:
            raise ScenarioError(f"a temperature excursion above {MAX_KELVIN:g} K is outside any IMU's "
                                "calibrated range", key="warmup_kelvin")

    @property
    def is_zero(self) -> bool:
        return self.warmup_kelvin == 0.0 and self.cycle_kelvin == 0.0

    def delta(self, t: ArrayLike) -> FloatArray:
        """``dT(t)``, K, at times ``t`` (s)."""
        t = np.asarray(t, dtype=float)
        return np.asarray(self.warmup_kelvin * np.exp(-t / self.warmup_time)
                          + self.cycle_kelvin * np.sin(2.0 * math.pi * t / self.cycle_period + self.cycle_phase))

    def params(self) -> FloatArray:
        """``[warmup_kelvin, warmup_time, cycle_kelvin, cycle_period, cycle_phase]`` (for the truth kernel)."""
        return np.array([self.warmup_kelvin, self.warmup_time, self.cycle_kelvin, self.cycle_period,
                         self.cycle_phase])


MAX_KELVIN = 100.0
"""Largest temperature excursion a scenario may state, K."""

DEFAULT_BUDGET_TIMES = (3600.0, 86400.0, 259200.0)
MAX_MOUNTING = math.pi / 180.0
"""Largest mounting error per axis, rad (1 deg: the model is first order in it)."""


@dataclass(frozen=True)
class Scenario:
    """Everything the linear analysis needs, in SI.

    Exactly one of ``scheme`` (one IMU on a rotating mount), ``schedule``
    (several IMUs, joint scheme, fused by ``policy``) or neither (a strapdown
    INS: ``C_bp = I``, one IMU) is given.

    Parameters
    ----------
    name : str
    imus : tuple of ImuErrors (one per scheme member; one for scheme/strapdown)
    scheme : Scheme or None
    schedule : JointSchedule or None
    policy : str, FusionTable or WeightedPolicy (joint only)
    latitude, longitude : float, rad, at t = 0
    height : float, m
    duration : float, s
    step : float, s, integration step of the step-by-step path and of the
        cycle build of the fast path
    vehicle : VehicleMotion
    vertical : VerticalChannel
    initial : InitialErrors
    output_step : float or None, s, spacing of the output times of
        :func:`rinscov.linear.propagate.propagate_scenario` (None: 60 s)
    budget_times : tuple of float, s
    gauss_markov : bool, add first-order Gauss-Markov bias states where an
        IMU gives a non-zero ``bias_instability``
    description : str
    aiding : Aiding or None, Kalman-filter aiding (:mod:`rinscov.linear.kalman`);
        the propagations of :mod:`rinscov.linear.propagate` and
        :mod:`rinscov.linear.budget` ignore it (free inertial)
    navigation : Navigation, the horizontal damping timeline and designs
        (:mod:`rinscov.damping`); undamped by default
    log : VelocityLog or None, the velocity log / DVL (:mod:`rinscov.aids`),
        the reference of external damping and the sensor of ``velocity_log``
        aiding
    lever_arms : LeverArms, where the IMUs and the log sit (all at the
        reference point by default)
    mounting : tuple of (3,) rad, per IMU of a joint schedule: the rotation
        of its turntable base in b that the navigation does not know, ``C_b
        base_true = (I + [mu x]) C_b base_nominal`` (the calibration error of
        the mounting between the IMUs; empty: none).  The navigation resolves
        each IMU's data into b with the nominal mounting, so while it uses IMU
        ``k`` it sees an attitude error ``mu_k`` more (the hand-over error of
        a fusion switch; ``docs/error_model.md``).
    """
    name: str
    imus: tuple[ImuErrors, ...]
    scheme: Scheme | None = None
    schedule: JointSchedule | None = None
    policy: Policy = "paper"
    latitude: float = 0.0
    longitude: float = 0.0
    height: float = 0.0
    duration: float = 259200.0
    step: float = 1.0
    vehicle: VehicleMotion = field(default_factory=VehicleMotion)
    vertical: VerticalChannel = field(default_factory=VerticalChannel)
    initial: InitialErrors = field(default_factory=InitialErrors)
    output_step: float | None = None
    budget_times: tuple[float, ...] = DEFAULT_BUDGET_TIMES
    gauss_markov: bool = True
    description: str = ""
    aiding: Aiding | None = None
    navigation: Navigation = field(default_factory=Navigation)
    log: VelocityLog | None = None
    lever_arms: LeverArms = field(default_factory=LeverArms)
    mounting: tuple[tuple[float, float, float], ...] = ()
    turntable: tuple[Turntable, ...] = ()
    temperature: Temperature = field(default_factory=Temperature)

    def __post_init__(self) -> None:
        imus = tuple(self.imus) if not isinstance(self.imus, ImuErrors) else (self.imus,)
        object.__setattr__(self, "imus", imus)
        if not imus or not all(isinstance(i, ImuErrors) for i in imus):
            raise ScenarioError(f"scenario {self.name!r}: imus must be one or more ImuErrors")
        if self.scheme is not None and self.schedule is not None:
            raise ScenarioError(f"scenario {self.name!r}: give a scheme or a schedule, not both")
        if self.schedule is not None:
            if not isinstance(self.schedule, JointSchedule):
                raise ScenarioError(f"scenario {self.name!r}: schedule must be a JointSchedule")
            if len(imus) != len(self.schedule.schemes):
                raise ScenarioError(f"scenario {self.name!r}: the schedule has {len(self.schedule.schemes)} "
                                    f"members but {len(imus)} IMU sets are given; expected one per member", key="imus")
        elif len(imus) != 1:
            raise ScenarioError(f"scenario {self.name!r}: a single scheme (or strapdown) takes one IMU, "
                                f"got {len(imus)}", key="imus")
        if self.scheme is not None and not isinstance(self.scheme, Scheme):
            raise ScenarioError(f"scenario {self.name!r}: scheme must be a Scheme")
        if not isinstance(self.policy, (str, FusionTable)) and not hasattr(self.policy, "pieces"):
            raise ScenarioError(f"scenario {self.name!r}: policy must be a name, a FusionTable or a WeightedPolicy",
                                key="policy")
        if self.schedule is not None and isinstance(self.policy, str):
            names = policy_names(self.schedule)
            if self.policy not in names:
                raise ScenarioError(f"unknown fusion policy {self.policy!r}; the schedule "
                                    f"{self.schedule.name!r} accepts {', '.join(names)}", key="policy")
        if self.schedule is not None:
            try:
                _ = self.selector     # resolved once, here: a table that breaks the rules fails at load
            except RinscovError as exc:
                raise ScenarioError(f"fusion policy {getattr(self.policy, 'name', self.policy)!r}: {exc}",
                                    key="policy") from None
        for k in ("latitude", "longitude", "height", "duration", "step"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ScenarioError(f"scenario {self.name!r}: {k} must be a finite number, got {v!r}", key=k)
        if abs(self.latitude) > MAX_LATITUDE:
            raise ScenarioError(f"scenario {self.name!r}: |latitude| must not exceed "
                                f"{math.degrees(MAX_LATITUDE):g} deg (the ENU frame is singular at the poles), "
                                f"got {math.degrees(self.latitude):g} deg", key="latitude")
        for k in ("height", "longitude"):
            lo, hi, unit, why = BOUNDS[k]
            v = getattr(self, k)
            if not lo <= v <= hi:
                shown = (lambda x: f"{math.degrees(x):g} deg") if unit == "rad" else (lambda x: f"{x:g} {unit}")
                raise ScenarioError(f"scenario {self.name!r}: {k} must lie in [{shown(lo)}, {shown(hi)}] ({why}), "
                                    f"got {shown(v)}", key=k)
        for k in ("duration", "step"):
            if not getattr(self, k) > 0:
                raise ScenarioError(f"scenario {self.name!r}: {k} must be positive, got {getattr(self, k):g} s",
                                    key=k)
        if self.step > self.duration:
            raise ScenarioError(f"scenario {self.name!r}: step {self.step:g} s exceeds the duration "
                                f"{self.duration:g} s", key="step")
        if self.output_step is not None:
            v = self.output_step
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not v > 0:
                raise ScenarioError(f"scenario {self.name!r}: output_step must be a positive number of "
                                    f"seconds, got {v!r}", key="output_step")
        bt = tuple(float(t) for t in self.budget_times)
        if not bt or any(not (0 < t < math.inf) for t in bt):
            raise ScenarioError(f"scenario {self.name!r}: budget times must be positive and finite",
                                key="budget_times")
        object.__setattr__(self, "budget_times", bt)
        for k in ("vehicle", "vertical", "initial", "temperature"):
            typ = {"vehicle": VehicleMotion, "vertical": VerticalChannel, "initial": InitialErrors,
                   "temperature": Temperature}[k]
            if not isinstance(getattr(self, k), typ):
                raise ScenarioError(f"scenario {self.name!r}: {k} must be a {typ.__name__}")
        if self.aiding is not None:
            self._check_aiding()
        self._check_navigation()
        self._check_lever_arms()
        self._check_mounting()

    def _check_mounting(self) -> None:
        mo = []
        for k, m in enumerate(self.mounting):
            v = np.asarray(m, dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ScenarioError(f"scenario {self.name!r}: the mounting error of IMU {k + 1} must be 3 finite "
                                    f"angles, got {m!r}", key=f"mounting.imu{k + 1}")
            if np.max(np.abs(v)) > MAX_MOUNTING:
                raise ScenarioError(f"scenario {self.name!r}: the mounting error of IMU {k + 1} exceeds 1 deg per "
                                    "axis; the error model is linear in it (small angles)", key=f"mounting.imu{k + 1}")
            mo.append((float(v[0]), float(v[1]), float(v[2])))
        if len(mo) > len(self.imus):
            raise ScenarioError(f"scenario {self.name!r}: mounting errors are given for {len(mo)} IMUs but the "
                                f"scenario has {len(self.imus)}", key=f"mounting.imu{len(mo)}")
        if any(any(x != 0.0 for x in m) for m in mo) and self.schedule is None:
            raise ScenarioError(f"scenario {self.name!r}: a mounting error needs a joint schedule: with one IMU "
                                "the navigation runs in its own frame and a base misalignment only turns the "
                                "reported attitude (a boresight offset), not the navigation", key="mounting")
        object.__setattr__(self, "mounting", tuple(mo))
        self._check_turntable()

    def _check_turntable(self) -> None:
        tt = tuple(self.turntable)
        if not all(isinstance(t, Turntable) for t in tt):
            raise ScenarioError(f"scenario {self.name!r}: turntable errors must be Turntable objects", key="turntable")
        if len(tt) > len(self.imus):
            raise ScenarioError(f"scenario {self.name!r}: turntable errors are given for {len(tt)} IMUs but the "
                                f"scenario has {len(self.imus)}", key=f"turntable.imu{len(tt)}")
        if any(not t.is_zero for t in tt) and self.schedule is None:
            raise ScenarioError(f"scenario {self.name!r}: turntable errors need a joint schedule: one IMU "
                                "navigates in its own frame, where they only turn the reported attitude and "
                                "change the modulation at second order (`rinscov check` reports that)",
                                key="turntable")
        object.__setattr__(self, "turntable", tt)
        for k, t in enumerate(tt):
            if not t.is_zero:
                try:
                    self.turntable_shapes(k)
                except TurntableError as exc:
                    axis = (exc.key or "").partition("_")[0]
                    raise ScenarioError(f"scenario {self.name!r}: {exc.message}",
                                        key=f"turntable.imu{k + 1}" + (f".{axis}" if axis else "")) from None

    def turntable_shapes(self, k: int) -> "TurntableShapes | None":
        """The turntable error shapes of IMU ``k`` (from 0) on its scheme, or
        None without turntable errors."""
        if k >= len(self.turntable) or self.turntable[k].is_zero or self.schedule is None:
            return None
        from .timeline import Timeline
        scheme = self.schedule.schemes[k]
        return shapes_of(scheme, self.turntable[k], Timeline(scheme).C0)

    @property
    def has_mounting(self) -> bool:
        """Whether some IMU has a mounting error."""
        return any(any(x != 0.0 for x in m) for m in self.mounting)

    @property
    def has_turntable(self) -> bool:
        """Whether some IMU has turntable errors."""
        return any(not t.is_zero for t in self.turntable)

    def mount_error(self, k: int) -> FloatArray:
        """The mounting error of IMU ``k`` (from 0), (3,) rad."""
        return np.array(self.mounting[k] if k < len(self.mounting) else (0.0, 0.0, 0.0))

    def _check_lever_arms(self) -> None:
        la = self.lever_arms
        if not isinstance(la, LeverArms):
            raise ScenarioError(f"scenario {self.name!r}: lever_arms must be a LeverArms", key="lever_arm")
        if len(la.imus) > len(self.imus):
            raise ScenarioError(f"scenario {self.name!r}: lever arms are given for {len(la.imus)} IMUs but the "
                                f"scenario has {len(self.imus)}", key=f"imu{len(la.imus)}")

    def _check_navigation(self) -> None:
        nav = self.navigation
        if not isinstance(nav, Navigation):
            raise ScenarioError(f"scenario {self.name!r}: navigation must be a Navigation", key="navigation")
        if self.log is not None and not isinstance(self.log, VelocityLog):
            raise ScenarioError(f"scenario {self.name!r}: log must be a VelocityLog or None", key="log")
        late = [p.start for p in nav.phases if p.start >= self.duration]
        if late:
            raise ScenarioError(f"scenario {self.name!r}: a navigation phase starts at {late[0]:g} s, "
                                f"not before the end of the run ({self.duration:g} s)", key="navigation")
        if "external" in nav.uses and self.log is None:
            raise ScenarioError(f"scenario {self.name!r}: external damping needs a velocity log "
                                "(the reference velocity); name one", key="log")
        if "external" in nav.uses:
            _ = nav.external.gains(self.omega_s)
        if "internal" in nav.uses:
            _ = nav.internal.design(self.omega_s)          # a lag time without a design fails at load
        if nav.azimuth_used:
            _ = nav.azimuth.gain(self.omega_s, nav.external.gains(self.omega_s)[1], self.latitude, self.height)

    @property
    def omega_s(self) -> float:
        """Schuler frequency at the initial place, rad/s: the damping designs use it."""
        return schuler_frequency(self.latitude, self.height)

    def _check_aiding(self) -> None:
        a = self.aiding
        if not isinstance(a, Aiding):
            raise ScenarioError(f"scenario {self.name!r}: aiding must be an Aiding or None")
        fm = a.filter
        if fm.imus is not None and len(fm.imus) != len(self.imus):
            raise ScenarioError(f"scenario {self.name!r}: the filter model has {len(fm.imus)} IMU sets, "
                                f"the scenario {len(self.imus)}")
        for m in a.measurements:
            if m.kind == "depth" and self.vertical.mode == "fixed":
                raise ScenarioError(f"scenario {self.name!r}: depth aiding needs a free or damped vertical "
                                    "channel (the fixed channel has no vertical error to observe)")
            if m.kind == "zero_velocity" and self.vehicle.speed != 0.0:
                raise ScenarioError(f"scenario {self.name!r}: zero-velocity aiding needs a vehicle at rest "
                                    f"(speed is {self.vehicle.speed} m/s)")
            if m.kind == "velocity_log":
                if self.log is None:
                    raise ScenarioError(f"scenario {self.name!r}: velocity-log aiding needs a velocity log "
                                        "(the scenario's log); name one", key="log")
                if m.sigma is None and not np.all(self.log.noise > 0):
                    raise ScenarioError(f"scenario {self.name!r}: velocity-log aiding without sigma takes its "
                                        f"noise from the log, whose noise density {self.log.noise} is zero on "
                                        "some axis; give sigma", key="sigma")
            if m.first > self.duration * (1.0 + 1e-12):
                raise ScenarioError(f"scenario {self.name!r}: aiding {m.kind}: the first update at "
                                    f"{m.first:g} s comes after the end of the run ({self.duration:g} s); "
                                    f"give a shorter {'start' if m.start is not None else 'interval'}",
                                    key="start" if m.start is not None else "interval")

    @cached_property
    def selector(self) -> Selector | None:
        """The fusion :class:`~rinscov.fusion.Selector` of a joint scenario
        (its schedule and policy resolved once, when the scenario is built);
        None for a single scheme or a strapdown INS."""
        return None if self.schedule is None else Selector(self.schedule, self.policy)

    @property
    def kind(self) -> str:
        """``"joint"``, ``"single"`` or ``"strapdown"``."""
        if self.schedule is not None:
            return "joint"
        return "single" if self.scheme is not None else "strapdown"

    @property
    def n_imu(self) -> int:
        return len(self.imus)

    @property
    def period(self) -> float | None:
        """Period of the rotation / fusion pattern, s (None for strapdown)."""
        if self.schedule is not None:
            return self.schedule.period
        if self.scheme is not None:
            return self.scheme.period
        return None

    def output_times(self) -> FloatArray:
        """Default output times: 0 to ``duration`` every ``output_step``
        (60 s by default), the end included, s."""
        dt = self.output_step or 60.0
        n = int(math.floor(self.duration / dt + 1e-9))
        t = np.arange(n + 1) * dt
        if self.duration - t[-1] > 1e-9 * self.duration:
            t = np.append(t, self.duration)
        return cast(FloatArray, t)      # float64 (numpy's hints say floating)


def with_duration(sc: Scenario, duration: float) -> Scenario:
    """``sc`` run for ``duration`` s instead (a ``--duration`` override).

    A shorter run drops the navigation phases that would start at or after
    its end (:meth:`rinscov.damping.Navigation.until`): they are never
    reached.  (A scenario whose own phases start after its own end is
    refused when it is made: that file contradicts itself.)  The other
    checks stand, those of the aiding among them.

    Parameters
    ----------
    sc : Scenario
    duration : float, s

    Returns
    -------
    Scenario
    """
    from dataclasses import replace
    return replace(sc, duration=float(duration), navigation=sc.navigation.until(duration))
