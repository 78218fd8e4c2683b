"""Linearised INS error-state models with rotating IMUs: psi and phi forms.

State vector (order fixed, names in :attr:`ErrorModel.states`)
--------------------------------------------------------------
Navigation block, psi form (the default, Benson 1975; Titterton & Weston
2004, sec. 12.3), 9 states, all "computed minus true":

``psi_E, psi_N, psi_U``  (rad) attitude error relative to the *computed*
    local-level frame c (the ENU frame at the computed position):
    ``C_p'c = I - [psi x]`` where p' is the frame the computed attitude
    ``C_hat_nb`` believes to be level, i.e. ``C_hat_nb = (I - [psi x]) C_cb``.
``dv_E, dv_N, dv_U``  (m/s) computed minus true Earth-relative velocity,
    both resolved in c.
``dr_E, dr_N, dr_U``  (m) computed minus true position, resolved in c
    (``dr_E = (R_N + h) cos L dlon``, ``dr_N = (R_M + h) dlat``,
    ``dr_U = dh``).

Phi form (second, independent formulation; PSINS-style, Savage 2000):
``phi_E, phi_N, phi_U`` (rad) attitude error relative to the *true* ENU
frame, ``C_hat_nb = (I - [phi x]) C_nb``; ``dv_E, dv_N, dv_U`` (m/s)
computed minus true velocity components; ``dlat, dlon`` (rad), ``dh`` (m).

The two are tied by ``phi = psi + dtheta`` with the rotation from the true
to the computed local frame ``dtheta = [-dr_N / (R_M + h), dr_E / (R_N + h),
dr_E tan(L) / (R_N + h)]``, and ``dv_phi = dv_psi - dtheta x v_n``
(:meth:`ErrorModel.psi_to_phi`).  A positive ``phi_U`` makes the computed
heading (clockwise from north) larger by ``phi_U``; a positive ``phi_E``
(``phi_N``) is a computed frame tilted by a right-handed rotation about east
(north).

Sensor block, per IMU ``k`` (named ``imu{k}.gyro_<p>`` then
``imu{k}.accel_<p>`` for ``<p>`` in :data:`rinscov.imu.PARAMETERS`): the 15
constants of the gyro triad, then those of the accelerometer triad, then,
when the IMU has a bias instability and ``scenario.gauss_markov``, three
first-order Gauss-Markov states ``imu{k}.gyro_gm_{x,y,z}`` and
``imu{k}.accel_gm_{x,y,z}`` (``d b / dt = -b / tau + w``, ``E[w w] =
2 sigma^2 / tau``).  Rate random walk drives the gyro bias states
(``d eps / dt = w``), acceleration random walk the accelerometer bias
states.  ARW and VRW are white process noise on psi and dv.

Equations (psi form, first order, ENU, ``w_in = w_ie + w_en``)::

    d psi/dt = -w_in x psi                       - C_nb C_bp d_omega_p
    d dv/dt  =  f_n x psi - (2 w_ie + w_en) x dv + dg(dr) + C_nb C_bp d_f_p
    d dr/dt  =  dv - w_en x dr
    dg = [-g dr_E / (R_N + h), -g dr_N / (R_M + h),
          -(dg/dL) dr_N / (R_M + h) - (dg/dh) dr_U]

with the sensor errors of paper eqs. 6-8 in p (see :mod:`rinscov.imu`):
``d_omega_p = [I, diag(x), diag(|x|), M(x)] theta_gyro + n`` for
``x = omega_ip_p = C_pb C_bn w_in + C_pb omega_nb_b + omega_bp_p`` and
likewise for the accelerometers with ``x = f_p = C_pn f_n``; ``M(x)`` is
the 3x6 matrix with ``M[i, m] = x_j`` for the m-th pair ``(i, j)`` of
:data:`rinscov.imu.OFF_DIAGONAL`.  In a joint scheme the block of IMU k is
weighted by ``Selector.weights(t)[:, k]`` (the navigation uses the weighted
sum of the IMUs' increments), its white noise by the weight squared.

Damped horizontal loops (:mod:`rinscov.damping`)
------------------------------------------------
The navigation block is ``n_nav`` states: the 9 above, then, when some
phase uses internal damping, ``loop.lag_E, loop.lag_N`` (m/s): the network
state minus the computed velocity, ``e = z - v_hat``, whose true value is 0
(so ``e(0) = 0`` exactly).  With ``Wv = d omega_en / d v`` (rows E N U,
columns vE vN), ``P_h`` the horizontal projection and ``a = 1 - tau1/tau2``:

* internal phases: ``d psi/dt += a Wv e`` (the transport rate comes from
  ``v_hat + a e``); in every phase ``de/dt = -e / tau2 - P_h d(v_hat)/dt``,
  where ``d(v_hat)/dt`` linearises to the dv rows of the model (all terms,
  sensors and noise included) and, in the psi form, minus
  ``dtheta_dot x v`` (``dv_phi = dv_psi -
  dtheta x v``, ``dtheta_dot = M (dv - w_en x dr) + dM/dt dr``);
* external phases: the horizontal difference to the log reference is
  ``D = P_h (dv - v x psi - L theta_log - C_nb w_log)`` (the same in both
  forms, with phi for psi: ``dtheta x v + v x dtheta = 0``), ``L theta_log =
  scale v_n + [v_n x] C_nb mis + C_nb bias - c_n`` (:mod:`rinscov.aids`),
  and ``d dv/dt += -k1 D``, ``d psi/dt += -k2 Wv D``; where the azimuth is
  damped also ``d psi_U/dt += kappa' D_N`` (:class:`rinscov.damping.AzimuthDamping`).

Damped vertical channel (:class:`rinscov.scenario.VerticalChannel`)
------------------------------------------------------------------
On a perfect height reference, ``dh = dr_U`` (psi) or ``dh`` (phi), with the
gains ``k1, k2, k3`` of :meth:`VerticalChannel.gains` and
:attr:`VerticalChannel.k3`::

    d dh/dt   += -k1 dh
    d dv_U/dt += -k2 dh  (- a_c, order 3)
    d a_c/dt   =  k3 dh  (order 3)

The same rows in both forms: the loop acts on the computed height and the
up component of the computed velocity, and the reference is perfect.  For
order 3 the navigation block has one more state, ``loop.vertical_accel``
(``a_c``, m/s^2, the loop's correction of the vertical acceleration: its
estimate of the vertical accelerometer error), after the 9 core states and
after ``loop.lag_E, loop.lag_N`` when those exist, starting at 0; nothing
else drives it (no sensor input, no noise).  To a constant vertical
accelerometer bias ``b`` it settles at ``a_c = b`` with ``dh = dv_U = 0``.

Log states (sensor block, when some phase uses external damping or the
scenario's aiding has a ``velocity_log`` measurement):
``log.scale``, ``log.mis_{x,y,z}``, ``log.bias_{x,y,z}`` (constants) and,
for a water-relative log with a current, ``log.current_E``,
``log.current_N`` (Gauss-Markov); the log's white noise is a nav noise
source (``log.noise``).  They drive the navigation only in external phases
(zero input elsewhere); a velocity-log update observes them through
:meth:`ErrorModel.log_measurement_map`.

Velocity-log measurement (``docs/kalman.md``): the log reading minus the
INS velocity resolved in the log frame with the computed attitude, ``y =
v_log_l - C_hat_bn v_hat_n``, to first order (phi form, ``v_b = C_bn v_n``)::

    y = -C_bn dv + C_bn [v_n x] phi + scale v_b + [v_b x] mis + bias - C_bn c_n + w

and in the psi form (``phi = psi + M dr``, ``dv_phi = dv_psi + [v_n x] M
dr``) the position terms cancel: ``y = -C_bn dv_psi + C_bn [v_n x] psi +
...``, except, with the vertical channel fixed, for the up component of
``[v_n x] M dr`` (the aided ``dv_phi_U`` is zero, :meth:`ErrorModel.psi_to_phi`).
"""
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypeAlias, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from .. import earth
from ..aids import LOG_CONSTANTS, VelocityLog
from ..checks import FloatArray
from ..damping import MODE_CODES
from ..errors import RinscovError
from ..frames import skew
from ..fusion import Selector
from ..imu import OFF_DIAGONAL, PARAMETERS, ImuErrors
from ..scenario import Scenario
from ..timeline import Timeline
from ..turntable import TurntableShapes

NAV_PSI = ("psi_E", "psi_N", "psi_U", "dv_E", "dv_N", "dv_U", "dr_E", "dr_N", "dr_U")
NAV_PHI = ("phi_E", "phi_N", "phi_U", "dv_E", "dv_N", "dv_U", "dlat", "dlon", "dh")
N_NAV = 9
"""Core navigation states (attitude, velocity, position); damping-loop
states follow them in the navigation block (:attr:`ErrorModel.n_nav`)."""
PSI, DV, DR = slice(0, 3), slice(3, 6), slice(6, 9)
LOOP_STATES = ("loop.lag_E", "loop.lag_N")
VERTICAL_LOOP_STATE = "loop.vertical_accel"
"""The acceleration correction ``a_c`` (m/s^2) of the third-order damped
vertical loop, in the navigation block after the horizontal loop states."""
_INTERNAL, _EXTERNAL = MODE_CODES["internal"], MODE_CODES["external"]
OUTPUTS = ("pos_E", "pos_N", "pos_U", "vel_E", "vel_N", "vel_U", "att_E", "att_N", "att_U")
"""Navigation output errors of :meth:`ErrorModel.output_map`: position (m,
ENU), velocity (m/s, computed minus true components) and attitude phi (rad,
relative to the true ENU frame), all computed minus true."""
FORMULATIONS = ("psi", "phi")
STRAPDOWN_PERIOD = 600.0
Kinematics: TypeAlias = tuple[FloatArray, FloatArray, FloatArray, FloatArray]
"""``(C_np, omega_ip_p, f_p, w)`` of :meth:`ErrorModel.kinematics`."""


class ModelError(RinscovError):
    """A model that cannot be built for the scenario given."""


@dataclass(frozen=True)
class NoiseSource:
    """One independent white-noise source.

    ``kind`` is ``"nav"`` (drives the navigation block: ARW, VRW) or
    ``"sensor"`` (drives sensor states: rate random walk, Gauss-Markov);
    ``imu`` the IMU index (0-based); ``sensor`` ``"gyro"`` or ``"accel"``;
    ``states`` the indices of the driven sensor states and ``intensity``
    their spectral densities (for sensor sources), units state^2/s.
    """
    name: str
    kind: str
    imu: int
    sensor: str
    states: tuple[int, ...] = ()
    intensity: tuple[float, ...] = ()


def _dradii(lat: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Derivatives dR_M/dL and dR_N/dL of the WGS-84 radii, m/rad."""
    s, c = np.sin(lat), np.cos(lat)
    w = np.sqrt(1.0 - earth.E2 * s * s)
    dRN = earth.A * earth.E2 * s * c / w**3
    dRM = 3.0 * earth.A * (1.0 - earth.E2) * earth.E2 * s * c / w**5
    return dRM, dRN


def _dgravity(lat: FloatArray, h: float) -> tuple[FloatArray, FloatArray]:
    """Partial derivatives of normal gravity, (dg/dL in m/s^2/rad, dg/dh in 1/s^2)."""
    dl, dh = 1e-5, 1.0
    gL = (earth.gravity(lat + dl, h) - earth.gravity(lat - dl, h)) / (2 * dl)
    gh = (earth.gravity(lat, h + dh) - earth.gravity(lat, h - dh)) / (2 * dh)
    return gL, gh


def _higher_terms(imu: ImuErrors, temperature: bool) -> list[tuple[str, str, int, int, float]]:
    """The non-zero g-sensitive, second-order and (with a temperature profile)
    temperature terms of ``imu``: (sensor, kind, i, j, value)."""
    out = []
    for i in range(3):
        for j in range(3):
            if imu.gyro.g_sensitivity[i, j] != 0.0:
                out.append(("gyro", "g", i, j, float(imu.gyro.g_sensitivity[i, j])))
    out += [("accel", "k2", i, i, float(imu.accel.k2[i])) for i in range(3) if imu.accel.k2[i] != 0.0]
    if temperature:
        for sen in ("gyro", "accel"):
            bt = getattr(imu, sen).bias_per_kelvin
            out += [(sen, "temp", i, i, float(bt[i])) for i in range(3) if bt[i] != 0.0]
    return out


def _tmul(C: FloatArray, v: FloatArray) -> FloatArray:
    """``C^T v`` for stacks: C (n, 3, 3), v (n, 3) -> (n, 3)."""
    return cast(FloatArray, np.matmul(v[:, None, :], C)[:, 0, :])


def common_period(periods: Sequence[float], max_multiple: int = 1000, rtol: float = 1e-9) -> float | None:
    """Smallest integer multiple ``n * periods[0]`` (``n <= max_multiple``)
    that is an integer multiple of every period to ``rtol`` relative, s;
    None when there is none (incommensurate periods).

    >>> common_period([600.0, 20.0, 8.0, 10.0])
    600.0
    >>> common_period([60.0, 25.0])
    300.0
    """
    base = float(periods[0])
    for n in range(1, max_multiple + 1):
        T = n * base
        if all(abs(T / p - round(T / p)) <= rtol * T / p for p in periods[1:]):
            return T
    return None


class Trajectory:
    """Nominal trajectory: latitude, longitude (rad) and velocity along a rhumb
    line at constant height (see :mod:`rinscov.scenario`)."""

    def __init__(self, scenario: Scenario) -> None:
        self.h = float(scenario.height)
        self.lat0 = float(scenario.latitude)
        self.lon0 = float(scenario.longitude)
        self.v_n = scenario.vehicle.v_n
        self.static = self.v_n[0] == 0.0 and self.v_n[1] == 0.0
        self._sol: Callable[[FloatArray], FloatArray] | None = None
        if not self.static:
            h, vE, vN = self.h, self.v_n[0], self.v_n[1]

            def rhs(t: float, y: FloatArray) -> list[float]:
                R_M, R_N = earth.radii(y[0], h)
                return [vN / R_M, vE / (R_N * math.cos(y[0]))]
            T = scenario.duration * 1.05 + 10.0
            sol = solve_ivp(rhs, (0.0, T), [self.lat0, self.lon0], method="DOP853", rtol=1e-12,
                            atol=1e-14, dense_output=True)
            lat_end = sol.y[0, -1]
            if np.max(np.abs(sol.y[0])) > math.radians(89.0):
                raise ModelError(f"the trajectory reaches |latitude| > 89 deg (ends at "
                                 f"{math.degrees(lat_end):.2f} deg)")
            self._sol = sol.sol
            self._t_end = T

    def latlon(self, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """(lat, lon) at times t, rad, two (n,) arrays."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self._sol is None:
            return np.full(t.shape, self.lat0), np.full(t.shape, self.lon0)
        if t.size and (np.min(t) < -1e-9 or np.max(t) > self._t_end):
            raise ModelError(f"time {np.max(t):g} s is outside the nominal trajectory "
                             f"(0 to {self._t_end:g} s); raise the scenario duration")
        y = self._sol(t)
        return y[0], y[1]

    def rates(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``omega_ie_n``, ``omega_en_n``, ``f_n`` at times t, each (n, 3)."""
        lat, _ = self.latlon(t)
        R_M, R_N = earth.radii(lat, self.h)
        vE, vN = self.v_n[0], self.v_n[1]
        zero = np.zeros_like(lat)
        w_ie = earth.OMEGA_IE * np.stack([zero, np.cos(lat), np.sin(lat)], axis=1)
        w_en = np.stack([-vN / R_M + zero, vE / R_N, vE * np.tan(lat) / R_N], axis=1)
        g = earth.gravity(lat, self.h)
        f = np.cross(2.0 * w_ie + w_en, self.v_n) + np.stack([zero, zero, g], axis=1)
        return w_ie, w_en, f


class ErrorModel:
    """Time-varying linear error model ``dx/dt = F(t) x + G(t) w`` of a
    scenario (see the module docstring for states and signs).

    ``F`` has the block form ``[[F_nav(t), B(t)], [0, -diag(decay)]]``.

    Parameters
    ----------
    scenario : rinscov.scenario.Scenario
    formulation : {"psi", "phi"}
    """

    def __init__(self, scenario: Scenario, formulation: str = "psi") -> None:
        if formulation not in FORMULATIONS:
            raise ModelError(f"formulation must be one of {FORMULATIONS}, got {formulation!r}")
        self.scenario = scenario
        self.formulation = formulation
        self.trajectory = Trajectory(scenario)
        self.vehicle = scenario.vehicle
        self.vertical = scenario.vertical
        sc = scenario
        self.selector: Selector | None
        self.timelines: tuple[Timeline | None, ...]
        if sc.selector is not None:             # joint: the scenario's fusion, resolved once
            self.selector = sc.selector
            self.timelines = self.selector.timelines
        elif sc.scheme is not None:
            self.selector = None
            self.timelines = (Timeline(sc.scheme),)
        else:
            self.selector = None
            self.timelines = (None,)
        self.n_imu = sc.n_imu
        nav = NAV_PSI if formulation == "psi" else NAV_PHI
        names = list(nav)
        self.navigation = sc.navigation
        self.omega_s = sc.omega_s
        uses = self.navigation.uses
        self.has_loop = "internal" in uses
        self.lag: slice | None = None
        """Navigation-block slice of ``loop.lag_E, loop.lag_N`` (None without internal damping)."""
        if self.has_loop:
            self.lag = slice(len(names), len(names) + len(LOOP_STATES))
            names += list(LOOP_STATES)
            d = self.navigation.internal.design(self.omega_s)
            self.lag_time = d["lag_time"]
            self.lead_ratio = 1.0 - d["lead_time"] / d["lag_time"]
        self.vertical_loop: int | None = None
        """Index of ``loop.vertical_accel`` (None unless the vertical channel is a damped third-order loop)."""
        if self.vertical.mode == "damped" and self.vertical.order == 3:
            self.vertical_loop = len(names)
            names.append(VERTICAL_LOOP_STATE)
        self.n_nav = len(names)
        self.k1, self.k2 = self.navigation.external.gains(self.omega_s) if "external" in uses else (0.0, 0.0)
        self.kappa = (self.navigation.azimuth.gain(self.omega_s, self.k2, sc.latitude, sc.height)
                      if self.navigation.azimuth_used else 0.0)
        self.imu_layout: list[dict[str, slice | None]] = []
        decay, noises = [], []
        for k, imu in enumerate(sc.imus):
            tag = f"imu{k + 1}"
            lay: dict[str, slice | None] = {}
            for sensor in ("gyro", "accel"):
                lay[sensor] = slice(len(names), len(names) + 15)
                names += [f"{tag}.{sensor}_{p}" for p in PARAMETERS]
                decay += [0.0] * 15
            for sensor in ("gyro", "accel"):
                se = getattr(imu, sensor)
                if sc.gauss_markov and np.any(se.bias_instability > 0):
                    lay[sensor + "_gm"] = slice(len(names), len(names) + 3)
                    names += [f"{tag}.{sensor}_gm_{a}" for a in "xyz"]
                    decay += [1.0 / se.correlation_time] * 3
                else:
                    lay[sensor + "_gm"] = None
            self.imu_layout.append(lay)
        self.flicker_layout: list[tuple[int, str, slice, list[tuple[float, FloatArray]]]] = []
        """Per IMU and triad with a flicker bias: (IMU index, sensor, slice of
        ``imu{k}.{sensor}_fl{n}_{x,y,z}``, the Gauss-Markov terms (tau, sigma (3,)))."""
        for k, imu in enumerate(sc.imus):
            for sensor in ("gyro", "accel"):
                terms = getattr(imu, sensor).flicker_terms() if sc.gauss_markov else []
                if terms:
                    self.flicker_layout.append((k, sensor, slice(len(names), len(names) + 3 * len(terms)), terms))
                    names += [f"imu{k + 1}.{sensor}_fl{n}_{a}" for n in range(len(terms)) for a in "xyz"]
                    decay += [1.0 / tau for tau, _ in terms for _a in "xyz"]
        measures_log = sc.aiding is not None and any(m.kind == "velocity_log" for m in sc.aiding.measurements)
        self.log = sc.log if "external" in uses or measures_log else None
        self.log_layout: dict[str, slice | None] = {}
        if self.log is not None:
            self.log_layout["constants"] = slice(len(names), len(names) + len(LOG_CONSTANTS))
            names += [f"log.{c}" for c in LOG_CONSTANTS]
            decay += [0.0] * len(LOG_CONSTANTS)
            if self.log.has_current:
                self.log_layout["current"] = slice(len(names), len(names) + 2)
                names += ["log.current_E", "log.current_N"]
                decay += [1.0 / self.log.current_time] * 2
            else:
                self.log_layout["current"] = None
        self.lever_arms = sc.lever_arms
        self.lever_layout: list[slice] = []
        """Per IMU, the slice of ``imu{k}.lever_{x,y,z}`` (empty without lever-arm errors)."""
        self.lever_log: slice | None = None
        """Slice of ``log.lever_{x,y,z}`` (None without lever-arm errors or without a log)."""
        if self.lever_arms.has_error:
            first = len(names)
            for k in range(sc.n_imu):
                self.lever_layout.append(slice(len(names), len(names) + 3))
                names += [f"imu{k + 1}.lever_{a}" for a in "xyz"]
            if self.log is not None:
                self.lever_log = slice(len(names), len(names) + 3)
                names += [f"log.lever_{a}" for a in "xyz"]
            decay += [0.0] * (len(names) - first)
        self.mount_layout: list[slice] = []
        """Per IMU, the slice of ``imu{k}.mount_{x,y,z}`` (empty without mounting errors)."""
        if sc.has_mounting:
            for k in range(sc.n_imu):
                self.mount_layout.append(slice(len(names), len(names) + 3))
                names += [f"imu{k + 1}.mount_{a}" for a in "xyz"]
            decay += [0.0] * (3 * sc.n_imu)
        self.turntable_layout: list[tuple[int, slice, TurntableShapes]] = []
        """Per IMU with turntable errors: (IMU index, slice of ``imu{k}.tt_{axis}_{parameter}``, shapes)."""
        for k in range(sc.n_imu):
            sh = sc.turntable_shapes(k)
            if sh is not None:
                self.turntable_layout.append((k, slice(len(names), len(names) + len(sh.names)), sh))
                names += [f"imu{k + 1}.tt_{n}" for n in sh.names]
                decay += [0.0] * len(sh.names)
        self.higher_layout: list[tuple[int, slice, list[tuple[str, str, int, int, float]]]] = []
        """Per IMU with g-sensitive, second-order or temperature terms: (IMU
        index, slice, [(sensor, kind, i, j, value)]) of the states
        ``imu{k}.gyro_g_{ij}``, ``imu{k}.accel_k2_{i}``, ``imu{k}.{sensor}_temp_{i}``."""
        for k, imu in enumerate(sc.imus):
            terms = _higher_terms(imu, not sc.temperature.is_zero)
            if terms:
                self.higher_layout.append((k, slice(len(names), len(names) + len(terms)), terms))
                names += [f"imu{k + 1}.{sen}_{kind}_" + "xyz"[i] + ("xyz"[j] if kind == "g" else "")
                          for sen, kind, i, j, _ in terms]
                decay += [0.0] * len(terms)
        self.states = tuple(names)
        self.index = {n: i for i, n in enumerate(self.states)}
        self.n = len(self.states)
        self.n_sensor = self.n - self.n_nav
        self.decay = np.array(decay)
        for k, imu in enumerate(sc.imus):
            tag, lay = f"imu{k + 1}", self.imu_layout[k]
            if np.any(imu.gyro.white > 0):
                noises.append(NoiseSource(f"{tag}.arw", "nav", k, "gyro"))
            if np.any(imu.accel.white > 0):
                noises.append(NoiseSource(f"{tag}.vrw", "nav", k, "accel"))
            for sensor, _label in (("gyro", "rrw"), ("accel", "arw_accel")):
                se = getattr(imu, sensor)
                if np.any(se.random_walk > 0):
                    start = cast(slice, lay[sensor]).start
                    st = tuple(range(start, start + 3))
                    noises.append(NoiseSource(f"{tag}.{sensor}_random_walk", "sensor", k, sensor,
                                              st, tuple(se.random_walk**2)))
                gm = lay[sensor + "_gm"]
                if gm is not None:
                    st = tuple(range(gm.start, gm.stop))
                    noises.append(NoiseSource(f"{tag}.{sensor}_bias_instability", "sensor", k, sensor, st,
                                              tuple(2.0 * se.bias_instability**2 / se.correlation_time)))
        for k, sensor, sl, terms in self.flicker_layout:
            dens = tuple(float(2.0 * sg[a] ** 2 / tau) for tau, sg in terms for a in range(3))
            noises.append(NoiseSource(f"imu{k + 1}.{sensor}_flicker", "sensor", k, sensor,
                                      tuple(range(sl.start, sl.stop)), dens))
        if self.log is not None:
            if np.any(self.log.noise > 0):
                noises.append(NoiseSource("log.noise", "nav", -1, "log"))
            cur = self.log_layout["current"]
            if cur is not None:
                q = 2.0 * self.log.current_sigma**2 / self.log.current_time
                noises.append(NoiseSource("log.current", "sensor", -1, "log", tuple(range(cur.start, cur.stop)),
                                          (q, q)))
        self.noise_sources = tuple(noises)
        self.static = self.vehicle.static
        closes = all(tl is None or tl.closes for tl in self.timelines)
        one_mode = len({(p.horizontal, p.azimuth) for p in self.navigation.phases}) == 1
        self.periodic = self.static and closes and one_mode
        self.period = sc.period if sc.period is not None else STRAPDOWN_PERIOD
        self.cycle: float | None = None
        """For a vehicle whose error model repeats but for the slow drift of
        its position and its damping-mode switches (constant speed and
        course, closed schemes, sea-state periods commensurate with the
        scheme period; a vehicle at rest with mode switches too): the common
        period, s, of the scheme and every oscillation (the cycle of
        :func:`rinscov.linear.propagate.run`'s moving fast path); None
        otherwise (and for the periodic models of the static fast path)."""
        if closes and not self.periodic:     # moving, or at rest with damping-mode switches
            v = self.vehicle
            periods = [self.period] + [p for a, p in ((v.yaw_amplitude, v.yaw_period),
                                                      (v.pitch_amplitude, v.pitch_period),
                                                      (v.roll_amplitude, v.roll_period)) if a != 0.0]
            self.cycle = common_period(periods)
        self._F_static = (self._F_nav_at(np.zeros(1))[0] if self.trajectory.static and one_mode else None)

    # ------------------------------------------------------------ geometry
    def _geometry(self, lat: float) -> tuple[float, float]:
        R_M, R_N = earth.radii(lat, self.trajectory.h)
        return float(R_M), float(R_N)

    @property
    def F_constant(self) -> FloatArray | None:
        """``F_nav`` when it is the same at every time (static trajectory, one
        damping mode), else None; (n_nav, n_nav)."""
        return self._F_static

    def F_nav(self, t: float) -> FloatArray:
        """Navigation block ``F_nav(t)`` (n_nav, n_nav) at scalar time t, s."""
        if self._F_static is not None:
            return self._F_static
        return self.F_nav_many(np.array([float(t)]))[0]

    def F_nav_many(self, t: ArrayLike) -> FloatArray:
        """``F_nav`` at times t (n,), shape (n, n_nav, n_nav)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self._F_static is not None:
            return np.broadcast_to(self._F_static, (len(t),) + self._F_static.shape)
        return self._F_nav_at(t)

    def _F_nav_at(self, t: ArrayLike) -> FloatArray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        n = len(t)
        lat = self.trajectory.latlon(t)[0]
        h = self.trajectory.h
        R_M, R_N = earth.radii(lat, h)
        w_ie, w_en, f = self.trajectory.rates(t)
        g = earth.gravity(lat, h) * np.ones(n)
        gL, gh = _dgravity(lat, h)
        v = self.trajectory.v_n
        w_in = w_ie + w_en
        F = np.zeros((n, N_NAV, N_NAV))
        F[:, PSI, PSI] = -skew(w_in)
        F[:, DV, PSI] = skew(f)
        F[:, DV, DV] = -skew(2.0 * w_ie + w_en)
        if self.formulation == "psi":
            F[:, 3, 6] = -g / R_N
            F[:, 4, 7] = -g / R_M
            F[:, 5, 7] = -gL / R_M
            F[:, 5, 8] = -gh
            F[:, DR, DV] = np.eye(3)
            F[:, DR, DR] = -skew(w_en)
        else:
            self._phi_blocks(F, lat, R_M, R_N, v, gL, gh)
        mode = self.vertical.mode
        if mode == "fixed":
            if self.formulation == "psi":
                # aiding holds the phi-type vertical velocity error at zero, so the
                # psi-type one is dv_U = -(v x dtheta)_U = c . dr (zero at rest)
                c = np.stack([-v[0] / R_N, -v[1] / R_M, np.zeros(n)], axis=1)
                F[:, :, DR] += F[:, :, 5, None] * c[:, None, :]
            F[:, 5, :] = 0.0
            F[:, :, 5] = 0.0
            F[:, 8, :] = 0.0
            F[:, :, 8] = 0.0
        elif mode == "damped":
            k1, k2 = self.vertical.gains(g, np.sqrt(R_M * R_N))
            F[:, 8, 8] -= k1
            F[:, 5, 8] -= k2
        if self.n_nav > N_NAV:
            F9, F = F, np.zeros((n, self.n_nav, self.n_nav))
            F[:, :N_NAV, :N_NAV] = F9
        if self.vertical_loop is not None:
            a = self.vertical_loop
            F[:, 5, a] = -1.0                       # d dv_U/dt = ... - a_c
            F[:, a, 8] = self.vertical.k3           # d a_c/dt = k3 dh
        if self.navigation.undamped:
            return F
        return self._damped(t, F, lat, R_M, R_N, w_en)

    # ------------------------------------------------------------- damping
    def _Wv(self, lat: FloatArray, R_M: FloatArray, R_N: FloatArray) -> FloatArray:
        """``d omega_en / d v`` (n, 3, 3) (columns vE, vN, vU)."""
        W = np.zeros((len(lat), 3, 3))
        W[:, 0, 1] = -1.0 / R_M
        W[:, 1, 0] = 1.0 / R_N
        W[:, 2, 0] = np.tan(lat) / R_N
        return W

    def _delta_rows(self, n: int) -> FloatArray:
        """``D`` of external damping in terms of the core states, (n, 3, 9):
        ``P_h (dv - v x psi)``."""
        v = self.trajectory.v_n
        D = np.zeros((n, 3, N_NAV))
        D[:, 0, 3] = D[:, 1, 4] = 1.0
        D[:, 0:2, PSI] = -skew(v)[0:2]
        return D

    def _damped(self, t: FloatArray, F: FloatArray, lat: FloatArray, R_M: FloatArray, R_N: FloatArray,
                w_en: FloatArray) -> FloatArray:
        """The navigation block ``F`` (n, n_nav, n_nav) with the damping terms
        of the phases at t added in place (see the module docstring)."""
        n = len(t)
        mode = self.navigation.mode_at(t)
        Wv = self._Wv(lat, R_M, R_N)
        ext = mode == _EXTERNAL
        if np.any(ext):
            D = self._delta_rows(n)
            F[ext, 3:6, :N_NAV] -= self.k1 * D[ext]
            F[ext, 0:3, :N_NAV] -= self.k2 * np.matmul(Wv[ext], D[ext])
            azi = self.navigation.azimuth_at(t)
            if np.any(azi):
                F[azi, 2, :N_NAV] += self.kappa * D[azi, 1]
        if self.lag is not None:
            e = self.lag
            inn = mode == _INTERNAL
            F[inn, 0:3, e] += self.lead_ratio * Wv[inn][:, :, 0:2]
            F[:, e, :] = -F[:, 3:5, :]
            F[:, e.start, e.start] -= 1.0 / self.lag_time
            F[:, e.start + 1, e.start + 1] -= 1.0 / self.lag_time
            if self.formulation == "psi":
                # d(v_hat)/dt = d(dv_psi)/dt - dtheta_dot x v with dtheta = M dr:
                # dtheta_dot = M (dv - w_en x dr) + (dM/dL) (v_N / R_M) dr
                v = self.trajectory.v_n
                vx = skew(v)
                M = np.zeros((n, 3, 3))
                M[:, 0, 1] = -1.0 / R_M
                M[:, 1, 0] = 1.0 / R_N
                M[:, 2, 0] = np.tan(lat) / R_N
                dRM, dRN = _dradii(lat)
                Mdot = np.zeros((n, 3, 3))
                Mdot[:, 0, 1] = dRM / R_M**2
                Mdot[:, 1, 0] = -dRN / R_N**2
                Mdot[:, 2, 0] = 1.0 / (np.cos(lat) ** 2 * R_N) - np.tan(lat) * dRN / R_N**2
                Mdot *= (v[1] / R_M)[:, None, None]
                VM = np.matmul(vx, M)[:, 0:2]
                F[:, e, DV] -= VM
                F[:, e, DR] += np.matmul(VM, skew(w_en)) - np.matmul(vx, Mdot)[:, 0:2]
        return F

    def _phi_blocks(self, F: FloatArray, lat: FloatArray, R_M: FloatArray, R_N: FloatArray, v: FloatArray,
                    gL: FloatArray, gh: FloatArray) -> FloatArray:
        """Phi form (in place on F (n, 9, 9)): perturbation of the computed
        frame rate ``d w_in`` and of the geodetic position rates, every term
        of first order kept (radius derivatives included)."""
        s, c, tn = np.sin(lat), np.cos(lat), np.tan(lat)
        vE, vN = v[0], v[1]
        dRM, dRN = _dradii(lat)
        O = earth.OMEGA_IE
        n = len(lat)
        z = np.zeros(n)
        dWen_dv = np.zeros((n, 3, 3))
        dWen_dv[:, 0, 1] = -1.0 / R_M
        dWen_dv[:, 1, 0] = 1.0 / R_N
        dWen_dv[:, 2, 0] = tn / R_N
        dWen_dL = np.stack([vN * dRM / R_M**2 + z, -vE * dRN / R_N**2,
                            vE * (1.0 / (c * c * R_N) - tn * dRN / R_N**2)], axis=1)
        dWen_dh = np.stack([vN / R_M**2 + z, -vE / R_N**2, -vE * tn / R_N**2], axis=1)
        dWie_dL = O * np.stack([z, -s, c], axis=1)
        V = skew(v)
        F[:, PSI, DV] = dWen_dv
        F[:, PSI, 6] = dWie_dL + dWen_dL
        F[:, PSI, 8] = dWen_dh
        F[:, DV, DV] += V @ dWen_dv
        F[:, DV, 6] = (2.0 * dWie_dL + dWen_dL) @ V.T + np.stack([z, z, -gL + z], axis=1)
        F[:, DV, 8] = dWen_dh @ V.T + np.stack([z, z, -gh + z], axis=1)
        F[:, 6, 4] = 1.0 / R_M
        F[:, 6, 6] = -vN * dRM / R_M**2
        F[:, 6, 8] = -vN / R_M**2
        F[:, 7, 3] = 1.0 / (R_N * c)
        F[:, 7, 6] = vE * (tn / (R_N * c) - dRN / (R_N**2 * c))
        F[:, 7, 8] = -vE / (R_N**2 * c)
        F[:, 8, 5] = 1.0
        return F

    # ------------------------------------------------------------- inputs
    def kinematics(self, t: ArrayLike) -> Kinematics:
        """Per-IMU kinematics at times ``t`` (n,).

        Returns
        -------
        C_np : (n_imu, n, 3, 3) ``C_nb C_bp`` of each IMU
        omega_ip_p : (n_imu, n, 3) rad/s, gyro input of each IMU
        f_p : (n_imu, n, 3) m/s^2, accelerometer input of each IMU
        w : (n, n_imu) fusion weights
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        n = len(t)
        w_ie, w_en, f_n = self.trajectory.rates(t)
        if self.vehicle.static:
            C_nb = np.broadcast_to(self.vehicle.attitude(np.zeros(1))[0][0], (n, 3, 3))
            w_nb = np.zeros((n, 3))
        else:
            C_nb, w_nb = self.vehicle.attitude(t)
        w_ib_b = _tmul(C_nb, w_ie + w_en) + w_nb
        L_b = self._lever_matrix(t, C_nb, w_ib_b, w_nb) if self.lever_arms.present else None
        C_np: list[FloatArray] = []
        w_ip: list[FloatArray] = []
        f_p: list[FloatArray] = []
        for tl in self.timelines:
            if tl is None:
                C_bp = np.broadcast_to(np.eye(3), (n, 3, 3))
                w_bp = np.zeros((n, 3))
            else:
                C_bp = tl.C_bp(t)
                w_bp = tl.omega_bp_p(t)
            Cnp = np.matmul(C_nb, C_bp)
            C_np.append(Cnp)
            w_ip.append(_tmul(C_bp, w_ib_b) + w_bp)
            fp = _tmul(Cnp, f_n)
            arm = self.lever_arms.imu(len(f_p))
            if L_b is not None and np.any(arm != 0):
                # the accelerometers sense the specific force at their own point
                fp = fp + _tmul(C_bp, L_b @ arm)
            f_p.append(fp)
        if self.selector is None:
            w = np.ones((n, 1))
        else:
            w = self.selector.weights(t)
        return np.stack(C_np), np.stack(w_ip), np.stack(f_p), w

    def _lever_matrix(self, t: FloatArray, C_nb: FloatArray, w_ib_b: FloatArray, w_nb_b: FloatArray) -> FloatArray:
        """``L = [alpha x] + [omega x]^2`` (n, 3, 3), 1/s^2: the specific force
        at a point ``l`` of the vehicle (b frame) exceeds that at the
        reference point by ``L l``; ``omega = omega_ib_b``, ``alpha = d
        omega_ib_b/dt = -omega_nb_b x C_bn omega_in_n + d omega_nb_b/dt``
        (``C_bn d omega_in_n/dt``, ~Omega cos L dL/dt, neglected)."""
        W = skew(w_ib_b)
        if self.vehicle.static:
            return W @ W
        w_in_b = w_ib_b - w_nb_b
        alpha = -np.cross(w_nb_b, w_in_b) + self.vehicle.angular_acceleration(t)
        return skew(alpha) + W @ W

    def _omega_eb_b(self, t: FloatArray, C_nb: FloatArray) -> FloatArray:
        """``omega_eb_b = C_bn omega_en_n + omega_nb_b`` (n, 3), rad/s: the
        log at ``l`` senses ``v_b + omega_eb_b x l``."""
        _, w_en, _ = self.trajectory.rates(t)
        w = _tmul(C_nb, w_en)
        if not self.vehicle.static:
            w = w + self.vehicle.attitude(t)[1]
        return w

    def B(self, t: ArrayLike, kin: Kinematics | None = None, imus: bool = True,
          constants: bool = True) -> FloatArray:
        """Sensor-to-navigation input matrix at times ``t``, (n, n_nav, n_sensor).

        ``imus=False`` leaves the IMU columns zero (and skips the IMU
        kinematics): the log's columns alone, for callers that need no more.
        ``constants=False`` leaves the columns of the log's constant errors
        and of the lever arms zero (callers that need only the states driven
        by noise)."""
        nn = self.n_nav
        if not imus:
            t = np.atleast_1d(np.asarray(t, dtype=float))
            out = np.zeros((len(t), nn, self.n_sensor))
            if self.log is not None:
                self._log_inputs(t, out, constants)
            return self._finish_B(out)
        C_np, w_ip, f_p, w = self.kinematics(t) if kin is None else kin
        n = C_np.shape[1]
        out = np.zeros((n, nn, self.n_sensor))
        for k, lay in enumerate(self.imu_layout):
            wk = w[:, k][:, None, None]
            for sensor, x, rows, sign in (("gyro", w_ip[k], PSI, -1.0), ("accel", f_p[k], DV, 1.0)):
                sl = cast(slice, lay[sensor])
                cols = slice(sl.start - nn, sl.stop - nn)
                out[:, rows, cols] = sign * wk * np.matmul(C_np[k], input_matrix(x))
                gm = lay[sensor + "_gm"]
                if gm is not None:
                    out[:, rows, gm.start - nn:gm.stop - nn] = sign * wk * C_np[k]
        if (self.lever_layout or self.mount_layout or self.turntable_layout) and constants:
            tt = np.atleast_1d(np.asarray(t, dtype=float))
            C_nb = self._vehicle_C_nb(tt)
            w_ie, w_en, f_n = self.trajectory.rates(tt)
            w_nb = np.zeros((len(tt), 3)) if self.vehicle.static else self.vehicle.attitude(tt)[1]
            w_ib_b = _tmul(C_nb, w_ie + w_en) + w_nb
        if self.lever_layout and constants:
            CL = C_nb @ self._lever_matrix(tt, C_nb, w_ib_b, w_nb)     # uncompensated f at l, resolved in n
            for k, sl in enumerate(self.lever_layout):
                out[:, DV, sl.start - nn:sl.stop - nn] = w[:, k][:, None, None] * CL
        if self.mount_layout and constants:
            # IMU k's data resolved with the nominal mounting: d omega_b = [omega_ib_b x] mu_k,
            # d f_b = [f_b x] mu_k while it is used (docs/error_model.md, "mounting errors")
            G = -np.matmul(C_nb, skew(w_ib_b))
            A = np.matmul(C_nb, skew(_tmul(C_nb, f_n)))
            for k, sl in enumerate(self.mount_layout):
                wk = w[:, k][:, None, None]
                out[:, PSI, sl.start - nn:sl.stop - nn] = wk * G
                out[:, DV, sl.start - nn:sl.stop - nn] = wk * A
        for k, sensor, sl, fterms in self.flicker_layout:
            rows, sign = (PSI, -1.0) if sensor == "gyro" else (DV, 1.0)
            wk = w[:, k][:, None, None]
            for n in range(len(fterms)):
                c0 = sl.start - nn + 3 * n
                out[:, rows, c0:c0 + 3] = sign * wk * C_np[k]
        if self.higher_layout and constants:
            # d omega_p += G f_p, d f_i += k2_i f_i^2, d x_p += b_T dT(t): resolved like every sensor error
            dT = self.scenario.temperature.delta(np.atleast_1d(np.asarray(t, dtype=float)))
            for k, sl, terms in self.higher_layout:
                for c, (sen, kind, i, j, _) in enumerate(terms):
                    col = sl.start - nn + c
                    if kind == "g":
                        drive = f_p[k][:, j]
                    elif kind == "k2":
                        drive = f_p[k][:, i] ** 2
                    else:
                        drive = dT
                    rows, sign = (PSI, -1.0) if sen == "gyro" else (DV, 1.0)
                    out[:, rows, col] = sign * w[:, k][:, None] * C_np[k][:, :, i] * drive[:, None]
        if self.turntable_layout and constants:
            # the turntable turns a stopped IMU by eps(t) = S(t) x: a mounting error that changes
            # from stop to stop (docs/error_model.md, "turntable errors")
            if not self.mount_layout:
                G = -np.matmul(C_nb, skew(w_ib_b))
                A = np.matmul(C_nb, skew(_tmul(C_nb, f_n)))
            for k, sl, sh in self.turntable_layout:
                tl = cast(Timeline, self.timelines[k])
                # only a used (stopped) IMU's shape matters: skip the per-sample shapes inside rotations
                used = w[:, k] > 0.0
                S = sh.shapes(tl.segment_index(tt), np.where(used, tl.theta(tt), 0.0))
                wk = w[:, k][:, None, None]
                out[:, PSI, sl.start - nn:sl.stop - nn] = wk * np.matmul(G, S)
                out[:, DV, sl.start - nn:sl.stop - nn] = wk * np.matmul(A, S)
        if self.log is not None:
            self._log_inputs(np.atleast_1d(np.asarray(t, dtype=float)), out, constants)
        return self._finish_B(out)

    def _finish_B(self, out: FloatArray) -> FloatArray:
        """The fixed vertical channel and the loop rows of ``B`` (in place)."""
        if self.vertical.mode == "fixed":
            out[:, 5, :] = 0.0
        if self.lag is not None:
            out[:, self.lag, :] = -out[:, 3:5, :]
        return out

    def _vehicle_C_nb(self, t: FloatArray) -> FloatArray:
        if self.vehicle.static:
            return np.broadcast_to(self.vehicle.attitude(np.zeros(1))[0][0], (len(t), 3, 3))
        return self.vehicle.attitude(t)[0]

    def _log_gain(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(G, ext)``: the map (n, 9, 3) from a reference-velocity error in
        n into the core rows in external phases, ``[k2 Wv P_h; k1 P_h]`` and,
        where the azimuth is damped, ``-kappa'`` from the north error into
        ``psi_U`` (zero outside external phases), and the external-phase
        flags (n,)."""
        ext = self.navigation.mode_at(t) == _EXTERNAL
        lat = self.trajectory.latlon(t)[0]
        R_M, R_N = earth.radii(lat, self.trajectory.h)
        G = np.zeros((len(t), N_NAV, 3))
        Ph = np.diag([1.0, 1.0, 0.0])
        G[:, 0:3, :] = self.k2 * self._Wv(lat, R_M, R_N) @ Ph
        G[:, 3:6, :] = self.k1 * Ph
        if self.kappa:
            G[self.navigation.azimuth_at(t), 2, 1] -= self.kappa
        G[~ext] = 0.0
        return G, ext

    @property
    def log_columns(self) -> FloatArray:
        """Indices (into the sensor block) of the log's states, (m,) int."""
        nn = self.n_nav
        return np.array([i - nn for i, name in enumerate(self.states) if name.startswith("log.")], dtype=int)

    def _log_inputs(self, t: FloatArray, out: FloatArray, constants: bool = True) -> None:
        """Columns of the log states in ``out`` (in place): ``G L`` with ``L``
        of the module docstring (with ``constants=False`` the sea current's
        alone)."""
        nn = self.n_nav
        G, ext = self._log_gain(t)
        if not np.any(ext):
            return
        cur = self.log_layout["current"]
        if not constants:
            if cur is not None:
                out[:, :N_NAV, cur.start - nn:cur.stop - nn] -= G[:, :, 0:2]
            return
        C_nb = self._vehicle_C_nb(t)
        v = self.trajectory.v_n
        L = np.zeros((len(t), 3, len(LOG_CONSTANTS)))
        arm = self.lever_arms.log
        if np.any(arm != 0):
            # the log senses its own point: its scale and misalignment act on v + C_nb (omega_eb_b x l)
            v = v + np.einsum("nij,nj->ni", C_nb, np.cross(self._omega_eb_b(t, C_nb), arm))
        L[:, :, 0] = v
        L[:, :, 1:4] = np.matmul(skew(v), C_nb)
        L[:, :, 4:7] = C_nb
        c = cast(slice, self.log_layout["constants"])
        out[:, :N_NAV, c.start - nn:c.stop - nn] += np.matmul(G, L)
        if cur is not None:
            out[:, :N_NAV, cur.start - nn:cur.stop - nn] -= G[:, :, 0:2]
        if self.lever_log is not None:
            # the uncompensated omega_eb_b x dl of the log's own point, resolved in n
            Ll = np.matmul(C_nb, skew(self._omega_eb_b(t, C_nb)))
            out[:, :N_NAV, self.lever_log.start - nn:self.lever_log.stop - nn] += np.matmul(G, Ll)

    def nav_noise(self, source: NoiseSource, t: ArrayLike, kin: Kinematics | None = None) -> FloatArray:
        """Spectral density ``G Q G^T`` of a nav noise source at times t,
        (n, n_nav, n_nav), state^2/s."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if source.sensor == "log":
            G, _ = self._log_gain(t)
            G = np.matmul(G, self._vehicle_C_nb(t))
            W9 = np.matmul(G * cast(VelocityLog, self.log).noise**2, np.swapaxes(G, -1, -2))
        else:
            C_np, _, _, w = self.kinematics(t) if kin is None else kin
            k = source.imu
            se = getattr(self.scenario.imus[k], source.sensor)
            rows = PSI if source.sensor == "gyro" else DV
            C = C_np[k]
            W9 = np.zeros((C.shape[0], N_NAV, N_NAV))
            W9[:, rows, rows] = (w[:, k] ** 2)[:, None, None] * np.matmul(C * se.white**2, np.swapaxes(C, -1, -2))
        if self.vertical.mode == "fixed":
            W9[:, 5, :] = 0.0
            W9[:, :, 5] = 0.0
        if self.n_nav == N_NAV:
            return W9
        S = np.zeros((self.n_nav, N_NAV))          # the lag states see minus the dv noise, a_c none
        S[:N_NAV] = np.eye(N_NAV)
        if self.lag is not None:
            S[self.lag.start, 3] = S[self.lag.start + 1, 4] = -1.0
        return np.matmul(np.matmul(S, W9), S.T)

    # --------------------------------------------------------- breakpoints
    def breaks(self, t_a: float, t_b: float) -> FloatArray:
        """Times in ``[t_a, t_b]`` at which the input matrix is not smooth:
        segment boundaries of every mount and selector switches, s."""
        out = [np.array([t_a, t_b])]
        for tl in self.timelines:
            if tl is not None:
                out.append(tl.boundaries(t_a, t_b))
        out.append(self.navigation.switches(t_a, t_b))
        if self.selector is not None:
            out.append(self.selector.boundaries(t_a, t_b))
        b = np.unique(np.concatenate(out))
        return b[(b >= t_a) & (b <= t_b)]

    def constant_input(self, t_mid: ArrayLike) -> NDArray[np.bool_]:
        """True where the input matrix and the noise are constant over the
        smooth interval containing ``t_mid`` (static vehicle, every weighted
        IMU stopped), (n,) bool."""
        t_mid = np.atleast_1d(t_mid)
        if not self.static:
            return np.zeros(t_mid.shape, bool)
        ok = np.ones(t_mid.shape, bool)
        w = self.selector.weights(t_mid) if self.selector is not None else np.ones((len(t_mid), 1))
        for k, tl in enumerate(self.timelines):
            if tl is not None:
                ok &= (w[:, k] == 0.0) | tl.is_stopped(t_mid)
        return ok

    # -------------------------------------------------------- initial data
    def initial_state(self) -> FloatArray:
        """Deterministic initial state (N,): the stated initial nav errors and
        sensor and log errors; Gauss-Markov states (current included) and
        the damping-loop states start at zero."""
        x = np.zeros(self.n)
        ini = self.scenario.initial
        x[:N_NAV] = self._initial_nav(ini.vector)
        for k, lay in enumerate(self.imu_layout):
            imu = self.scenario.imus[k]
            x[lay["gyro"]] = imu.gyro.deterministic
            x[lay["accel"]] = imu.accel.deterministic
        if self.log is not None:
            x[self.log_layout["constants"]] = self.log.constants
        for k, sl in enumerate(self.lever_layout):
            x[sl] = self.lever_arms.error(k)
        if self.lever_log is not None:
            x[self.lever_log] = self.lever_arms.error(None)
        for k, sl in enumerate(self.mount_layout):
            x[sl] = self.scenario.mount_error(k)
        for _, sl, sh in self.turntable_layout:
            x[sl] = sh.values
        for _, sl, terms in self.higher_layout:
            x[sl] = [v for *_, v in terms]
        if self.vertical.mode == "fixed":
            x[[5, 8]] = 0.0
        return x

    def _initial_nav(self, v: FloatArray) -> FloatArray:
        if self.formulation == "psi":
            return v.copy()
        return self.psi_to_phi(0.0) @ v

    def initial_sigma(self) -> FloatArray:
        """1-sigma of every state at t = 0 (N,): the stated values as sigmas;
        Gauss-Markov states at their stationary sigma.  In the phi form the
        initial nav sigmas are those of the psi form mapped state by state
        (exact when the initial position error is zero)."""
        s = np.abs(self.initial_state())
        for k, lay in enumerate(self.imu_layout):
            imu = self.scenario.imus[k]
            for sensor in ("gyro", "accel"):
                if lay[sensor + "_gm"] is not None:
                    s[lay[sensor + "_gm"]] = getattr(imu, sensor).bias_instability
        for _, _, sl, terms in self.flicker_layout:
            s[sl] = np.concatenate([sg for _, sg in terms])
        if self.log is not None and self.log_layout["current"] is not None:
            s[self.log_layout["current"]] = self.log.current_sigma
        # lever arms: the RMS of the uncompensated arm and the survey error
        sig = self.lever_arms.sigma
        for sl in self.lever_layout + ([self.lever_log] if self.lever_log is not None else []):
            s[sl] = np.hypot(s[sl], sig)
        return s

    # ------------------------------------------------------- output maps
    def dtheta_matrix(self, t: float = 0.0) -> FloatArray:
        """``M`` with ``dtheta = M dr`` (3, 3), 1/m."""
        return self._dtheta_many(np.atleast_1d(np.asarray(t, dtype=float)))[0]

    def _geom_many(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        lat = self.trajectory.latlon(t)[0]
        R_M, R_N = earth.radii(lat, self.trajectory.h)
        return lat, np.broadcast_to(R_M, lat.shape), np.broadcast_to(R_N, lat.shape)

    def _dtheta_many(self, t: FloatArray) -> FloatArray:
        lat, R_M, R_N = self._geom_many(t)
        M = np.zeros((len(t), 3, 3))
        M[:, 0, 1] = -1.0 / R_M
        M[:, 1, 0] = 1.0 / R_N
        M[:, 2, 0] = np.tan(lat) / R_N
        return M

    def psi_to_phi(self, t: float = 0.0) -> FloatArray:
        """(9, 9) map from psi-form nav states to phi-form nav states at t."""
        return self._psi_to_phi_many(np.atleast_1d(np.asarray(t, dtype=float)))[0]

    def _psi_to_phi_many(self, t: FloatArray) -> FloatArray:
        lat, R_M, R_N = self._geom_many(t)
        M = self._dtheta_many(t)
        T = np.zeros((len(t), 9, 9))
        T[:, PSI, PSI] = np.eye(3)
        T[:, PSI, DR] = M
        T[:, DV, DV] = np.eye(3)
        T[:, DV, DR] = skew(self.trajectory.v_n) @ M
        if self.vertical.mode == "fixed":
            T[:, 5, :] = 0.0            # the aided vertical velocity error is zero
        T[:, 6, 7] = 1.0 / R_M
        T[:, 7, 6] = 1.0 / (R_N * np.cos(lat))
        T[:, 8, 8] = 1.0
        return T

    def output_map(self, t: float = 0.0) -> FloatArray:
        """(9, N) map from the state to :data:`OUTPUTS` at time t."""
        return self.output_maps(np.array([float(t)]))[0]

    def output_maps(self, t: ArrayLike) -> FloatArray:
        """:meth:`output_map` at times t (n,), (n, 9, N)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        H = np.zeros((len(t), 9, self.n))
        if self.formulation == "psi":
            T = self._psi_to_phi_many(t)
            H[:, 0:3, DR] = np.eye(3)
            H[:, 3:6, :N_NAV] = T[:, DV]
            H[:, 6:9, :N_NAV] = T[:, PSI]
        else:
            lat, R_M, R_N = self._geom_many(t)
            H[:, 0, 7] = R_N * np.cos(lat)
            H[:, 1, 6] = R_M
            H[:, 2, 8] = 1.0
            H[:, 3:6, DV] = np.eye(3)
            H[:, 6:9, PSI] = np.eye(3)
        return H

    def log_measurement_map(self, t: float = 0.0) -> FloatArray:
        """(3, N) map from the state to the velocity-log residual ``y =
        v_log_l - C_hat_bn v_hat_n`` at time t (m/s, log axes; without the
        log's white noise), see the module docstring.

        Rows are those of the log frame (x right, y forward, z up, turned by
        the misalignment); ``C_bn`` is the vehicle attitude at t."""
        if self.log is None:
            raise ModelError("the model has no velocity log (the scenario names none, or neither damps "
                             "with it nor measures it)")
        C_bn = self._vehicle_C_nb(np.array([float(t)]))[0].T
        v = self.trajectory.v_n
        v_b = C_bn @ v
        if np.any(self.lever_arms.log != 0):
            # the log senses its own point: scale and misalignment act on v_b + omega_eb_b x l
            v_b = v_b + np.cross(self._omega_eb_b(np.array([float(t)]), C_bn.T[None])[0], self.lever_arms.log)
        A = np.zeros((3, N_NAV))                 # in terms of the phi-form nav errors
        A[:, PSI] = C_bn @ skew(v)
        A[:, DV] = -C_bn
        if self.vertical.mode == "fixed":
            A[:, 5] = 0.0                        # the aided vertical velocity error is zero
        H = np.zeros((3, self.n))
        H[:, :N_NAV] = A @ self.psi_to_phi(t) if self.formulation == "psi" else A
        c = cast(slice, self.log_layout["constants"])
        H[:, c.start] = v_b
        H[:, c.start + 1:c.start + 4] = skew(v_b)
        H[:, c.start + 4:c.stop] = np.eye(3)
        cur = self.log_layout["current"]
        if cur is not None:
            H[:, cur] = -C_bn[:, 0:2]
        if self.lever_log is not None:
            tt = np.array([float(t)])
            H[:, self.lever_log] = skew(self._omega_eb_b(tt, C_bn.T[None])[0])
        return H

    # ------------------------------------------------------------ helpers
    def slices_of(self, imu: int, sensor: str) -> slice:
        """State slice of the 15 constants of ``sensor`` ("gyro"/"accel") of IMU ``imu``."""
        return cast(slice, self.imu_layout[imu][sensor])

    def eigen_periods(self) -> FloatArray:
        """Periods (s) of the oscillatory modes of the nav block at t = 0,
        sorted, from the eigenvalues of ``F_nav`` (positive imaginary parts)."""
        ev = np.linalg.eigvals(self.F_nav(0.0))
        im = np.sort(np.abs(ev.imag[ev.imag > 1e-12]))
        return 2.0 * np.pi / im[::-1]


def input_matrix(x: ArrayLike) -> FloatArray:
    """``[I, diag(x), diag(|x|), M(x)]`` for inputs x (n, 3): (n, 3, 15).

    Columns follow :data:`rinscov.imu.PARAMETERS`; the asymmetric column uses
    ``sign(x) x = |x|`` on each axis (paper eq. 3)."""
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    H = np.zeros((n, 3, 15))
    i3 = np.arange(3)
    H[:, i3, i3] = 1.0
    H[:, i3, 3 + i3] = x
    H[:, i3, 6 + i3] = np.abs(x)
    for m, (i, j) in enumerate(OFF_DIAGONAL):
        H[:, i, 9 + m] = x[:, j]
    return H
