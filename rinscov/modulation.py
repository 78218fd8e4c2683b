"""Modulation integrals of sensor error terms over rotation cycles.

For an error term acting on the p-frame output of a triad, the error seen by
the navigation, projected into the body frame, is ``e_b(t) = C_bp(t) d_p(t)``
(paper eqs. 9-10 with ``C_nb`` pulled out).  This module integrates
``e_b`` over a rotation cycle (or any interval) *per unit error value*, in
closed form, segment by segment, and independently by adaptive quadrature.

Term names: ``{gyro,accel}_{bias,scale,asym}_{x,y,z}`` and
``{gyro,accel}_mis_{ij}`` (sensor i, input j), matching
:data:`rinscov.imu.PARAMETERS`.  Per unit error, with input ``x_p(t)``:

========  ==========================  ======================================
term      ``d_p``                     unit of the integral
========  ==========================  ======================================
bias_i    ``e_i``                     s (rad per rad/s, m/s per m/s^2)
scale_i   ``e_i x_i(t)``              rad (gyro) or m/s (accel) per unit
asym_i    ``e_i |x_i(t)|``            same (``k_minus sign(x) x``)
mis_ij    ``e_i x_j(t)``              same
========  ==========================  ======================================

Modes (which input drives the input-dependent terms; the vehicle is at rest
at latitude ``lat`` with constant attitude ``C_nb``):

``rest``      gyro ``x_p = C_pb C_bn omega_ie_n + omega_bp_p`` (eq. 8),
              accelerometer ``x_p = C_pb C_bn f_n``, ``f_n = [0, 0, g]``;
              bias terms are included;
``earth``     the vehicle's own part only (eq. 14 at rest): Earth rate for
              the gyros, the static specific force for the accelerometers;
``coupling``  the mount-rate part only, ``x_p = omega_bp_p`` (eq. 15);
              accelerometers have none, so their coupling integrals vanish.

Bias terms do not depend on an input and appear in ``rest`` only; for the
terms linear in the input, ``rest = earth + coupling``.

Closed form
-----------
Inside a segment ``C_bp = G R(u, theta) H`` with ``R = P + cos Q + sin S``
(:meth:`rinscov.timeline.Timeline.split`, ``G = L C0``, ``H`` the right
cycle factor of open schemes) and ``omega_bp_p = H^T u theta_dot``.  With
``a = G^T v_b`` (``v_b`` the vehicle input in b) the input is
``x_p = H^T R^T a + H^T u theta_dot`` and the error ``C_bp e_i x_j`` is
``G R X R^T a + G R H e_i (H^T u)_j theta_dot`` with ``X = H e_i e_j^T H^T``.
Both parts integrate exactly with the segment's trigonometric moments
(:meth:`~rinscov.timeline.Timeline.moments`)::

    R X R^T = PXP + (QXQ - SXS)/2 + cos th (PXQ + QXP) + sin th (SXP - PXS)
              + cos 2th (QXQ + SXS)/2 + sin 2th (SXQ - QXS)/2
    int R theta_dot dt = P dth + Q (sin th_b - sin th_a) + S (cos th_a - cos th_b)

``|x_j|`` (asymmetric scale factor, and the input norms used by residuals)
is integrated by splitting at the exact sign changes of ``x_j``: on a
constant-rate piece ``x_j = A + B cos th + C sin th`` is solved with
``arccos``; on an accelerating piece ``x_j`` is sampled every 0.02 rad of
mount angle (at least 64 samples) and each bracketed sign change refined by
``brentq``.  Two sign changes closer than one sampling step can be missed
there; the integral error this makes is of the third order in their
separation.
"""
import math
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeAlias, cast

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import IntegrationWarning, quad
from scipy.optimize import brentq

from .checks import FloatArray
from .earth import DEG, DEG_PER_H, gravity_n, omega_ie_n
from .errors import RinscovError
from .fusion import Selector
from .imu import PARAMETERS, ImuErrors, SensorErrors
from .schemes import Rotate, Scheme, SchemeError, Stop
from .timeline import Moments, Timeline

TERMS = tuple(f"{s}_{p}" for s in ("gyro", "accel") for p in PARAMETERS)
COMPONENTS = {"all": (0, 1, 2), "horizontal": (0, 1), "vertical": (2,)}
MODES = ("rest", "earth", "coupling")
SENSORS = ("gyro", "accel")
CHECK_LAT = 45.0 * DEG
"""Default latitude of :func:`check_claims`, rad (see ``docs/modulation.md``
for which claims depend on it)."""
EXCITATION_FLOOR = 1e-12
"""An input channel whose integrated magnitude is below this fraction of the
largest channel of its triad counts as not excited (round-off of
``cos(pi/2)`` in the axes of multi-axis schemes)."""
ACCEL_STEP_RAD = 0.02      # sampling step of the sign search on accelerating pieces
ACCEL_MIN_SAMPLES = 64
QUAD_EPSABS = 1e-16   # quad's absolute target per unit of input amplitude and of time

InputKey: TypeAlias = tuple[str, int | None]
"""Key of an input magnitude integral: ``(sensor, j)``, or ``("bias", None)``
for the unit bias input."""
_Channels: TypeAlias = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]


class ModulationError(RinscovError):
    """A modulation integral asked of terms, modes or places that do not exist."""


def parse_claim(text: str) -> tuple[str, tuple[int, ...]]:
    """``"gyro_bias_x@horizontal"`` -> ``("gyro_bias_x", (0, 1))``.

    Parameters
    ----------
    text : str
        ``term`` or ``term@components``: a name from :data:`TERMS` and one of
        the selectors of :data:`COMPONENTS` (default ``all``).

    Returns
    -------
    (term, tuple of component indices)
    """
    term, _, comp = text.partition("@")
    comp = comp or "all"
    if term not in TERMS:
        raise ModulationError(f"unknown error term {term!r}; terms are {', '.join(TERMS)}")
    if comp not in COMPONENTS:
        raise ModulationError(f"unknown component selector {comp!r} in {text!r}; use "
                         f"{', '.join('@' + c for c in COMPONENTS)}")
    return term, COMPONENTS[comp]


@dataclass(frozen=True)
class Term:
    """A parsed term name: ``sensor`` ("gyro"/"accel"), ``kind``
    ("bias"/"scale"/"asym"/"mis"), sensor ``axis`` i and ``input`` axis j
    (``None`` for a bias)."""
    name: str
    sensor: str
    kind: str
    axis: int
    input: int | None


def term_info(name: str) -> Term:
    """:class:`Term` of a term name; unknown names raise ``ValueError``."""
    if name not in TERMS:
        raise ModulationError(f"unknown error term {name!r}; terms are {', '.join(TERMS)}")
    sensor, kind, ax = name.split("_")
    i = "xyz".index(ax[0])
    if kind == "bias":
        j = None
    elif kind == "mis":
        j = "xyz".index(ax[1])
    else:
        j = i
    return Term(name, sensor, kind, i, j)


# ------------------------------------------------------------------ inputs
def _check_mode(mode: str) -> None:
    if mode not in MODES:
        raise ModulationError(f"unknown mode {mode!r}; modes are {', '.join(MODES)}")


def _check_C_nb(C_nb: ArrayLike | None) -> FloatArray:
    if C_nb is None:
        return np.eye(3)
    C = np.asarray(C_nb, dtype=float)
    if C.shape != (3, 3) or not np.all(np.isfinite(C)):
        raise ModulationError(f"C_nb must be a finite 3x3 matrix, got shape {C.shape}")
    if np.max(np.abs(C.T @ C - np.eye(3))) > 1e-9 or np.linalg.det(C) < 0:
        raise ModulationError("C_nb must be a rotation matrix (orthonormal, det +1)")
    return C


def _check_lat(lat: float) -> float:
    lat = float(lat)
    if not (math.isfinite(lat) and abs(lat) <= 0.5 * math.pi + 1e-12):
        raise ModulationError(f"latitude must be in [-pi/2, pi/2] rad, got {lat!r}")
    return lat


def vehicle_input_b(sensor: str, lat: float, C_nb: ArrayLike | None = None) -> FloatArray:
    """The vehicle's own input to a triad at rest, in b: ``C_bn omega_ie_n``
    (rad/s) for ``"gyro"``, ``C_bn f_n`` with ``f_n = -g_n = [0, 0, g]``
    (m/s^2) for ``"accel"``; shape (3,).

    Parameters
    ----------
    sensor : {"gyro", "accel"}
    lat : float, rad
        Latitude of the vehicle.
    C_nb : (3, 3) array or None
        Vehicle attitude (None: identity, b = n).
    """
    C_nb = _check_C_nb(C_nb)
    v_n = omega_ie_n(lat) if sensor == "gyro" else -gravity_n(lat)
    return C_nb.T @ v_n


def _inputs(lat: float, C_nb: ArrayLike | None, mode: str) -> dict[str, tuple[FloatArray, bool]]:
    """Per sensor: (vehicle input in b, whether the mount rate enters)."""
    out = {}
    for s in SENSORS:
        v = vehicle_input_b(s, lat, C_nb) if mode in ("rest", "earth") else np.zeros(3)
        out[s] = (v, s == "gyro" and mode in ("rest", "coupling"))
    return out


def _as_timeline(obj: Timeline | Scheme) -> Timeline:
    if isinstance(obj, Timeline):
        return obj
    if isinstance(obj, Scheme):
        return Timeline(obj)
    raise TypeError(f"expected a Timeline or a Scheme, got {type(obj).__name__}")


def _interval(tl: Timeline, t_a: float | None, t_b: float | None) -> tuple[float, float]:
    t_a = tl.lag if t_a is None else float(t_a)
    t_b = t_a + tl.period if t_b is None else float(t_b)
    if not (math.isfinite(t_a) and math.isfinite(t_b)) or t_b < t_a:
        raise ModulationError(f"need finite t_a <= t_b, got [{t_a}, {t_b}] s")
    return t_a, t_b


def _parse_terms(terms: Iterable[str]) -> list[Term]:
    terms = tuple(terms)
    return [term_info(t) for t in terms]


# ------------------------------------------------------------ closed form
def _piece_state(tl: Timeline, k: int, tau: float) -> tuple[float, float]:
    """(theta, theta_dot) of segment k at local time tau (scalar)."""
    j = 1 if (tau >= tl.p_start[k, 1] and tl.p_len[k, 1] > 0) else 0
    if tau >= tl.p_start[k, 2] and tl.p_len[k, 2] > 0:
        j = 2
    s = tau - tl.p_start[k, j]
    a, w = tl.p_acc[k, j], tl.p_rate[k, j]
    return tl.p_theta[k, j] + w * s + 0.5 * a * s * s, w + a * s


def _roots(tl: Timeline, k: int, ta: float, tb: float, A: float, B: float, C: float, U: float) -> list[float]:
    """Local times in [ta, tb] where ``x = A + B cos th + C sin th + U th_dot``
    may change sign inside segment k.

    Extra points (a double root, a zero at a piece boundary found from both
    sides) only add a harmless split; the sign of every sub-interval is taken
    at its midpoint afterwards.
    """
    rho = math.hypot(B, C)
    if rho == 0.0 and A == 0.0:
        return []                        # x = U th_dot keeps its sign in a segment
    out = []
    for j in range(3):
        ps, pl = tl.p_start[k, j], tl.p_len[k, j]
        lo, hi = max(ta, ps), min(tb, ps + pl)
        if hi <= lo:
            continue
        th0, w, acc = tl.p_theta[k, j], tl.p_rate[k, j], tl.p_acc[k, j]
        if acc == 0.0:
            if w == 0.0:
                continue                                   # constant input
            A1 = A + U * w
            if rho == 0.0 or abs(A1) > rho:
                continue
            phi = math.atan2(C, B)
            base = math.acos(max(-1.0, min(1.0, -A1 / rho)))
            th_lo = th0 + w * (lo - ps)
            th_hi = th0 + w * (hi - ps)
            if th_lo > th_hi:
                th_lo, th_hi = th_hi, th_lo
            for r in (phi + base, phi - base):
                m0 = math.ceil((th_lo - r) / (2.0 * math.pi))
                m1 = math.floor((th_hi - r) / (2.0 * math.pi))
                for m in range(m0, m1 + 1):
                    tau = ps + (r + 2.0 * math.pi * m - th0) / w
                    out.append(min(max(tau, lo), hi))
        else:
            def f(tau: float | FloatArray) -> Any:
                s = tau - ps
                th, thd = th0 + w * s + 0.5 * acc * s * s, w + acc * s
                return A + B * np.cos(th) + C * np.sin(th) + U * thd
            sweep = abs(w) * (hi - lo) + 0.5 * abs(acc) * (hi - lo) ** 2
            n = max(ACCEL_MIN_SAMPLES, int(math.ceil(sweep / ACCEL_STEP_RAD)) + 1)
            ts = np.linspace(lo, hi, n)
            fs = f(ts)
            amp = abs(A) + rho + abs(U) * (abs(w) + abs(acc) * pl)
            out.extend(ts[np.abs(fs) <= 1e-14 * amp].tolist())   # zeros on a sample (piece ends)
            for i in np.flatnonzero(fs[:-1] * fs[1:] < 0.0):
                out.append(brentq(lambda t: float(f(t)), ts[i], ts[i + 1], xtol=1e-15, rtol=8.9e-16))
    return sorted(t for t in out if ta < t < tb)


def segment_chunks(tl: Timeline, t_a: float, t_b: float) -> list[tuple[int, int, float, float]]:
    """``[t_a, t_b]`` (s) cut at the segment boundaries of a timeline
    (:meth:`rinscov.timeline.Timeline.chunks`).

    Parameters
    ----------
    tl : Timeline
        The mount timeline.
    t_a, t_b : float, s
        Interval ends.

    Returns
    -------
    list of (n, k, tau_a, tau_b): cycle, segment, local start and end, s.
    """
    return tl.chunks(t_a, t_b)


class _Coeffs:
    """Coefficients of one chunk: ``C_bp = G R H``, inputs
    ``x = A + B cos + C sin + U theta_dot`` per sensor."""

    def __init__(self, tl: Timeline, n: int, k: int, inputs: Mapping[str, tuple[FloatArray, bool]]) -> None:
        C0, self.P, self.Q, self.S = tl.split(k)
        L, self.H = tl.start_matrix(n, k)
        self.G = L @ C0
        u = tl.u_p[k] if tl.moving[k] else np.zeros(3)
        self.x: dict[str, _Channels] = {}
        for s, (v_b, rate_on) in inputs.items():
            a = self.G.T @ v_b
            self.x[s] = (a,
                         self.H.T @ (self.P @ a), self.H.T @ (self.Q @ a), -self.H.T @ (self.S @ a),
                         self.H.T @ u if rate_on else np.zeros(3))


def _rxr_a(cf: _Coeffs, m: Moments, h: FloatArray, g: FloatArray, a: FloatArray) -> FloatArray:
    """``int R (h g^T) R^T dt @ a`` from the moments ``m``."""
    P, Q, S = cf.P, cf.Q, cf.S
    Ph, Qh, Sh = P @ h, Q @ h, S @ h
    # (g^T M^T a) for M in P, Q, S: the scalar factors of X R^T a
    gPa, gQa, gSa = g @ (P @ a), g @ (Q @ a), g @ (S @ a)
    # R X R^T a = (P + cQ + sS) h (g^T (P + cQ - sS) a), with cos^2, sin^2 and
    # cos sin turned into the double-angle moments
    return ((Ph * gPa + 0.5 * (Qh * gQa - Sh * gSa)) * m.m0
            + (Ph * gQa + Qh * gPa) * m.c1
            + (Sh * gPa - Ph * gSa) * m.s1
            + 0.5 * (Qh * gQa + Sh * gSa) * m.c2
            + 0.5 * (Sh * gQa - Qh * gSa) * m.s2)


def _rthd(cf: _Coeffs, m: Moments) -> FloatArray:
    """``int R theta_dot dt`` (3, 3)."""
    return (cf.P * (m.theta_b - m.theta_a) + cf.Q * (math.sin(m.theta_b) - math.sin(m.theta_a))
            + cf.S * (math.cos(m.theta_a) - math.cos(m.theta_b)))


def _linear(cf: _Coeffs, m: Moments, sensor: str, i: int, j: int) -> FloatArray:
    """``int C_bp e_i x_j dt`` over the moments ``m`` (3,)."""
    a, A, B, C, U = cf.x[sensor]
    h = cf.H[:, i]
    out = cf.G @ _rxr_a(cf, m, h, cf.H[:, j], a)
    if U[j] != 0.0:
        out = out + cf.G @ (_rthd(cf, m) @ h) * U[j]
    return out


def _x_at(tl: Timeline, k: int, tau: float, coeffs: _Channels) -> FloatArray:
    th, thd = _piece_state(tl, k, tau)
    a, A, B, C, U = coeffs
    return A + B * math.cos(th) + C * math.sin(th) + U * thd


def _x_integral(m: Moments, coeffs: _Channels, j: int) -> float:
    a, A, B, C, U = coeffs
    return A[j] * m.m0 + B[j] * m.c1 + C[j] * m.s1 + U[j] * (m.theta_b - m.theta_a)


def _closed(tl: Timeline, t_a: float, t_b: float, lat: float, C_nb: ArrayLike | None, mode: str,
            terms: Iterable[str]) -> tuple[dict[str, FloatArray], dict[InputKey, float]]:
    """Closed-form integrals and ``int |x_j| dt`` per (sensor, j)."""
    _check_mode(mode)
    parsed = _parse_terms(terms)
    inputs = _inputs(_check_lat(lat), C_nb, mode)
    out: dict[str, FloatArray] = {t.name: np.zeros(3) for t in parsed}
    absin: dict[InputKey, float] = {(s, j): 0.0 for s in SENSORS for j in range(3)}
    absin[("bias", None)] = 0.0
    for n, k, ta, tb in segment_chunks(tl, t_a, t_b):
        cf = _Coeffs(tl, n, k, inputs)
        m = tl.moments(k, ta, tb)
        if mode == "rest":
            absin[("bias", None)] += m.m0
        # sign-change partition of every input channel
        parts = {}
        for s in SENSORS:
            a, A, B, C, U = cf.x[s]
            for j in range(3):
                cuts = [ta] + _roots(tl, k, ta, tb, A[j], B[j], C[j], U[j]) + [tb]
                sub = []
                for lo, hi in zip(cuts[:-1], cuts[1:]):
                    if hi <= lo:
                        continue
                    sg = math.copysign(1.0, _x_at(tl, k, 0.5 * (lo + hi), cf.x[s])[j])
                    sub.append((sg, tl.moments(k, lo, hi)))
                parts[(s, j)] = sub
                absin[(s, j)] += sum(sg * _x_integral(mm, cf.x[s], j) for sg, mm in sub)
        Rint = cf.P * m.m0 + cf.Q * m.c1 + cf.S * m.s1
        for t in parsed:
            if t.kind == "bias":
                if mode == "rest":
                    out[t.name] += cf.G @ (Rint @ cf.H[:, t.axis])
            elif t.kind == "asym":
                for sg, mm in parts[(t.sensor, t.axis)]:
                    out[t.name] += sg * _linear(cf, mm, t.sensor, t.axis, t.axis)
            else:
                out[t.name] += _linear(cf, m, t.sensor, t.axis, cast(int, t.input))   # biases have no input
    return out, absin


def term_integrals(timeline: Timeline | Scheme, t_a: float | None = None, t_b: float | None = None, lat: float = 0.0,
                   C_nb: ArrayLike | None = None, mode: str = "rest",
                   terms: Iterable[str] = TERMS) -> dict[str, FloatArray]:
    """Closed-form integrals ``int C_bp(t) d_p(t) dt`` per unit error.

    Parameters
    ----------
    timeline : Timeline or Scheme
        A scheme is run with lag 0.
    t_a, t_b : float, s
        Interval; default one cycle ``[lag, lag + period)``.
    lat : float, rad
        Latitude of the vehicle at rest.
    C_nb : (3, 3) array or None
        Vehicle attitude (identity: b = n, ENU).
    mode : {"rest", "earth", "coupling"}
        Which input drives the input-dependent terms (module doc).
    terms : sequence of str
        Term names, a subset of :data:`TERMS`.

    Returns
    -------
    dict term -> (3,) float array in the b frame: s for a bias (rad per
    rad/s, m/s per m/s^2); rad (gyro) or m/s (accel) per unit scale factor,
    asymmetry or misalignment.
    """
    tl = _as_timeline(timeline)
    t_a, t_b = _interval(tl, t_a, t_b)
    return _closed(tl, t_a, t_b, lat, C_nb, mode, terms)[0]


def input_magnitude_integrals(timeline: Timeline | Scheme, t_a: float | None = None, t_b: float | None = None,
                              lat: float = 0.0, C_nb: ArrayLike | None = None,
                              mode: str = "rest") -> dict[InputKey, float]:
    """``int |x_j(t)| dt`` of every input channel, closed form.

    Parameters
    ----------
    timeline, t_a, t_b, lat, C_nb, mode : as in :func:`term_integrals`.
        ``timeline`` a Timeline or Scheme; ``t_a``, ``t_b`` s; ``lat`` rad;
        ``C_nb`` (3, 3) or None; ``mode`` one of ``"rest"``, ``"earth"``,
        ``"coupling"``.

    Returns
    -------
    dict (sensor, j) -> float: rad for the gyros, m/s for the accelerometers;
    key ``("bias", None)`` holds the time integral of the unit bias input
    (the interval length in ``rest`` mode, zero otherwise), s.
    """
    tl = _as_timeline(timeline)
    t_a, t_b = _interval(tl, t_a, t_b)
    return _closed(tl, t_a, t_b, lat, C_nb, mode, ())[1]


def _weighted(selector: Selector, imu: int, lat: float, C_nb: ArrayLike | None, mode: str, terms: Sequence[str],
              n_cycles: int) -> tuple[dict[str, FloatArray], dict[InputKey, float]]:
    if not 0 <= int(imu) < selector.n_imu:
        raise ModulationError(f"IMU index {imu} outside 0..{selector.n_imu - 1} (indices count from 0)")
    if int(n_cycles) != n_cycles or n_cycles < 1:
        raise ModulationError(f"n_cycles must be a positive integer, got {n_cycles!r}")
    _check_mode(mode)
    tl = selector.timelines[int(imu)]
    T = selector.period
    out: dict[str, FloatArray] = {t: np.zeros(3) for t in terms}
    absin: dict[InputKey, float] = {(s, j): 0.0 for s in SENSORS for j in range(3)}
    absin[("bias", None)] = 0.0
    for c in range(int(n_cycles)):
        for a, b, w in selector.pieces:
            wk = float(w[int(imu)])
            if wk <= 0.0:
                continue
            part, ab = _closed(tl, a + c * T, b + c * T, lat, C_nb, mode, terms)
            for t in out:
                out[t] += wk * part[t]
            for key in absin:
                absin[key] += wk * ab[key]
    return out, absin


def integrals_and_magnitudes(timeline: Timeline | Scheme, t_a: float | None = None, t_b: float | None = None,
                             lat: float = 0.0, C_nb: ArrayLike | None = None, mode: str = "rest",
                             terms: Iterable[str] = TERMS) -> tuple[dict[str, FloatArray], dict[InputKey, float]]:
    """:func:`term_integrals` and :func:`input_magnitude_integrals` in one
    pass (what :func:`residual` needs).

    Parameters
    ----------
    timeline, t_a, t_b, lat, C_nb, mode, terms : as in :func:`term_integrals`.
        ``timeline`` a Timeline or Scheme; ``t_a``, ``t_b`` s; ``lat`` rad;
        ``C_nb`` (3, 3) or None; ``mode`` one of ``"rest"``, ``"earth"``,
        ``"coupling"``; ``terms`` names from :data:`TERMS`.

    Returns
    -------
    (dict term -> (3,) array, dict (sensor, j) -> float)
    """
    tl = _as_timeline(timeline)
    t_a, t_b = _interval(tl, t_a, t_b)
    return _closed(tl, t_a, t_b, lat, C_nb, mode, tuple(terms))


def weighted_integrals_and_magnitudes(
        selector: Selector, imu: int, lat: float = 0.0, C_nb: ArrayLike | None = None, mode: str = "rest",
        terms: Iterable[str] = TERMS, n_cycles: int = 1) -> tuple[dict[str, FloatArray], dict[InputKey, float]]:
    """:func:`weighted_term_integrals` and the weighted input magnitudes
    ``sum w int |x_j| dt`` over the same pieces (for :func:`residual`).

    Parameters
    ----------
    selector : rinscov.fusion.Selector
    imu : int
        IMU index, counted from 0.
    lat, C_nb, mode, terms : as in :func:`term_integrals`.
        ``lat`` rad, ``C_nb`` (3, 3) or None.
    n_cycles : int
        Number of schedule cycles from ``t = 0``.

    Returns
    -------
    (dict term -> (3,) array, dict (sensor, j) -> float)
    """
    terms = tuple(terms)
    _parse_terms(terms)
    return _weighted(selector, imu, lat, C_nb, mode, terms, n_cycles)


def weighted_term_integrals(selector: Selector, imu: int, lat: float = 0.0, C_nb: ArrayLike | None = None,
                            mode: str = "rest", terms: Iterable[str] = TERMS,
                            n_cycles: int = 1) -> dict[str, FloatArray]:
    """Integrals over the data the fused navigation takes from one IMU.

    Sums ``w_imu * int C_bp d_p dt`` over the pieces of the selector where
    IMU ``imu`` has weight ``w_imu > 0`` (paper eqs. 21-22 for the joint
    scheme).

    Parameters
    ----------
    selector : rinscov.fusion.Selector
    imu : int
        IMU index, counted from 0 (the paper's IMU 1 is 0).
    lat, C_nb, mode, terms : as :func:`term_integrals`.
    n_cycles : int
        Number of schedule cycles from ``t = 0``.

    Returns
    -------
    dict term -> (3,) float array, b frame, units as :func:`term_integrals`.
    """
    terms = tuple(terms)
    _parse_terms(terms)
    return _weighted(selector, imu, lat, C_nb, mode, terms, n_cycles)[0]


# -------------------------------------------------------------- quadrature
def _unit_errors(t: Term) -> SensorErrors:
    """A :class:`SensorErrors` holding one unit error term."""
    e = np.zeros(3)
    e[t.axis] = 1.0
    if t.kind == "bias":
        return SensorErrors(bias=e)
    if t.kind == "scale":
        return SensorErrors(scale=e)
    if t.kind == "asym":
        return SensorErrors(asym=e)
    M = np.zeros((3, 3))
    M[t.axis, t.input] = 1.0
    return SensorErrors(misalignment=M)


def _quadrature(tl: Timeline, t_a: float, t_b: float, lat: float, C_nb: ArrayLike | None, mode: str,
                terms: Iterable[str], epsrel: float = 1e-13) -> tuple[dict[str, FloatArray], dict[InputKey, float]]:
    _check_mode(mode)
    parsed = _parse_terms(terms)
    lat = _check_lat(lat)
    C_nb = _check_C_nb(C_nb)
    v = {s: (vehicle_input_b(s, lat, C_nb) if mode in ("rest", "earth") else np.zeros(3))
         for s in SENSORS}
    rate_on = mode in ("rest", "coupling")
    units = [_unit_errors(t) for t in parsed]
    zero = np.zeros(3)

    def inputs(t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        C = tl.C_bp(t)
        w = tl.omega_bp_p(t)
        xg = C.T @ v["gyro"] + (w if rate_on else zero)
        xa = C.T @ v["accel"]
        return C, xg, xa

    def evaluate(t: float) -> tuple[FloatArray, FloatArray]:
        C, xg, xa = inputs(t)
        rows = []
        for t_, u in zip(parsed, units):
            if t_.kind == "bias" and mode != "rest":
                rows.append(zero)
                continue
            x = xg if t_.sensor == "gyro" else xa
            rows.append(C @ u.error(x[None, :])[0])
        absx = np.concatenate([np.abs(xg), np.abs(xa), [1.0 if mode == "rest" else 0.0]])
        return np.array(rows).reshape(-1, 3), absx

    # cuts: segment boundaries, acceleration/cruise ends, sign changes of inputs
    segs = tl.scheme.segments
    T = tl.period
    starts = np.concatenate([[0.0], np.cumsum([s.duration for s in segs])[:-1]])
    cuts = set([t_a, t_b]) | set(tl.boundaries(t_a, t_b).tolist())
    c0 = math.floor((t_a - tl.lag) / T) - 1
    c1 = math.floor((t_b - tl.lag) / T) + 1
    for c in range(c0, c1 + 1):
        for k, s in enumerate(segs):
            if isinstance(s, Rotate):
                t_acc, t_cru, _ = s.profile
                for d in (t_acc, t_acc + t_cru):
                    if 0.0 < d < s.duration:
                        tc = tl.lag + c * T + starts[k] + d
                        if t_a < tc < t_b:
                            cuts.add(tc)
    edges = sorted(cuts)
    rate_max = max([s.profile[2] for s in segs if isinstance(s, Rotate)] + [0.0])

    def channel(t: float, i: int) -> float:
        _, xg, xa = inputs(t)
        return np.concatenate([xg, xa])[i]

    fine: list[tuple[float, float]] = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        if hi <= lo:
            continue
        n = max(16, int(math.ceil(rate_max * (hi - lo) / ACCEL_STEP_RAD)) + 1)
        # the ends may sit on a jump of the rate: sample just inside them (a
        # sign change missed within 1e-10 of an end costs a second-order amount)
        ts = np.linspace(lo, hi, n)
        ts[0], ts[-1] = lo + 1e-10 * (hi - lo), hi - 1e-10 * (hi - lo)
        C = tl.C_bp(ts)
        W = tl.omega_bp_p(ts)
        X = np.concatenate([np.einsum("nji,j->ni", C, v["gyro"]) + (W if rate_on else 0.0),
                            np.einsum("nji,j->ni", C, v["accel"])], axis=1)
        roots = []
        for i in range(6):
            nz = np.flatnonzero(X[:, i] != 0.0)       # exact zeros say nothing about a sign
            f = X[nz, i]
            for q in np.flatnonzero(f[:-1] * f[1:] < 0.0):
                roots.append(brentq(channel, ts[nz[q]], ts[nz[q + 1]], args=(i,), xtol=1e-15, rtol=8.9e-16))
        pts = [lo] + sorted(r for r in roots if lo < r < hi) + [hi]
        fine.extend((a, b) for a, b in zip(pts[:-1], pts[1:]) if b > a)

    n_t = len(parsed)
    out = np.zeros((n_t, 3))
    absin = np.zeros(7)
    scale_g = np.linalg.norm(v["gyro"]) + (rate_max if rate_on else 0.0)
    scale_a = np.linalg.norm(v["accel"])
    with warnings.catch_warnings():
        # near-zero sub-integrals hit round-off before epsabs; accuracy is
        # what the tests compare, not quad's own estimate
        warnings.simplefilter("ignore", IntegrationWarning)
        _quad_all(fine, evaluate, parsed, out, absin, scale_g, scale_a, epsrel)
    res = {t.name: out[r] for r, t in enumerate(parsed)}
    ab: dict[InputKey, float] = {(s, j): absin[3 * si + j] for si, s in enumerate(SENSORS) for j in range(3)}
    ab[("bias", None)] = absin[6]
    return res, ab


def _quad_all(fine: Iterable[tuple[float, float]], evaluate: Callable[[float], tuple[FloatArray, FloatArray]],
              parsed: Sequence[Term], out: FloatArray, absin: FloatArray, scale_g: float | np.floating,
              scale_a: float | np.floating, epsrel: float) -> None:
    for lo, hi in fine:
        cache: dict[float, tuple[FloatArray, FloatArray]] = {}

        def f(t: float) -> tuple[FloatArray, FloatArray]:
            r = cache.get(t)
            if r is None:
                r = cache[t] = evaluate(t)
            return r

        for r, t_ in enumerate(parsed):
            amp = 1.0 if t_.kind == "bias" else (scale_g if t_.sensor == "gyro" else scale_a)
            for c in range(3):
                val, _ = quad(lambda t, r=r, c=c: f(t)[0][r, c], lo, hi, epsabs=QUAD_EPSABS * amp * (hi - lo),
                              epsrel=epsrel, limit=200)
                out[r, c] += val
        for c in range(7):
            amp = 1.0 if c == 6 else (scale_g if c < 3 else scale_a)
            val, _ = quad(lambda t, c=c: f(t)[1][c], lo, hi, epsabs=QUAD_EPSABS * amp * (hi - lo),
                          epsrel=epsrel, limit=200)
            absin[c] += val


def quadrature_integrals(timeline: Timeline | Scheme, t_a: float | None = None, t_b: float | None = None,
                         lat: float = 0.0, C_nb: ArrayLike | None = None, mode: str = "rest",
                         terms: Iterable[str] = TERMS) -> dict[str, FloatArray]:
    """The integrals of :func:`term_integrals` by adaptive quadrature.

    Independent of the closed form: ``C_bp(t)`` and ``omega_bp_p(t)`` are
    evaluated pointwise from the timeline, the input built from them, and
    ``d_p`` from :meth:`rinscov.imu.SensorErrors.error` with one unit error;
    ``scipy.integrate.quad`` then integrates every component on each
    sub-interval between segment boundaries, the ends of acceleration and
    cruise phases and the sign changes of every input channel (found by
    sampling every 0.02 rad of mount angle and ``brentq``).

    Parameters
    ----------
    timeline, t_a, t_b, lat, C_nb, mode, terms : as in :func:`term_integrals`.
        ``timeline`` a Timeline or Scheme; ``t_a``, ``t_b`` s; ``lat`` rad;
        ``C_nb`` (3, 3) or None; ``mode`` one of ``"rest"``, ``"earth"``,
        ``"coupling"``; ``terms`` names from :data:`TERMS`.

    Returns
    -------
    as :func:`term_integrals`.
    """
    tl = _as_timeline(timeline)
    t_a, t_b = _interval(tl, t_a, t_b)
    return _quadrature(tl, t_a, t_b, lat, C_nb, mode, terms)[0]


def quadrature_input_magnitudes(timeline: Timeline | Scheme, t_a: float | None = None, t_b: float | None = None,
                                lat: float = 0.0, C_nb: ArrayLike | None = None,
                                mode: str = "rest") -> dict[InputKey, float]:
    """:func:`input_magnitude_integrals` by quadrature.

    Parameters
    ----------
    timeline, t_a, t_b, lat, C_nb, mode : as in :func:`term_integrals`.
        ``timeline`` a Timeline or Scheme; ``t_a``, ``t_b`` s; ``lat`` rad;
        ``C_nb`` (3, 3) or None; ``mode`` one of ``"rest"``, ``"earth"``,
        ``"coupling"``.

    Returns
    -------
    as :func:`input_magnitude_integrals`.
    """
    tl = _as_timeline(timeline)
    t_a, t_b = _interval(tl, t_a, t_b)
    return _quadrature(tl, t_a, t_b, lat, C_nb, mode, ())[1]


# ------------------------------------------------------------ drift, claims
def equivalent_drift(integrals: Mapping[str, ArrayLike], period: float) -> dict[str, FloatArray]:
    """Average rate of each integral over ``period`` (s): ``I / period``.

    Per unit error: rad/s per unit scale or misalignment (gyro), m/s^2 per
    unit (accel); for a bias the ratio is dimensionless (the part of the
    bias that survives the modulation).

    Parameters
    ----------
    integrals : dict term -> (3,) array
        Integrals from :func:`term_integrals` (or its relatives), units as
        there.
    period : float, s
        Length of the interval they were taken over; must be positive.

    Returns
    -------
    dict term -> (3,) array
    """
    if not period > 0:
        raise ModulationError(f"period must be positive, got {period!r}")
    return {t: np.asarray(v, dtype=float) / period for t, v in integrals.items()}


def equivalent_drift_deg_h(integrals: Mapping[str, ArrayLike], period: float) -> dict[str, FloatArray]:
    """Gyro terms of :func:`equivalent_drift` in deg/h per unit error.

    For a scale factor or misalignment the unit error is 1 (dimensionless)
    and the drift is in deg/h; for a bias the unit error is 1 deg/h, so the
    number is the surviving fraction.  Accelerometer terms are left out.

    Parameters
    ----------
    integrals : dict term -> (3,) array
        As in :func:`equivalent_drift` (SI units of :func:`term_integrals`).
    period : float, s
        Interval length, as in :func:`equivalent_drift`.
    """
    drift = equivalent_drift(integrals, period)
    return {t: (v if "_bias_" in t else v / DEG_PER_H) for t, v in drift.items() if t.startswith("gyro_")}


@dataclass(frozen=True)
class ClaimResult:
    """The evaluation of one cancellation claim of a scheme.

    Attributes
    ----------
    scheme : str, scheme name
    mode : {"rest", "coupling"}
    claim : str, as written in the scheme (``"gyro_bias_x@horizontal"``)
    term : str
    components : tuple of int, body axes checked
    residual : float, dimensionless (``docs/modulation.md``): the norm of
        the checked components of the cycle integral over the integral of
        ``|input|`` over the cycle; 0 when the input is never excited
    tolerance : float
    passed : bool, ``residual <= tolerance``
    """
    scheme: str
    mode: str
    claim: str
    term: str
    components: tuple[int, ...]
    residual: float
    tolerance: float
    passed: bool


def _input_key(t: Term) -> InputKey:
    return ("bias", None) if t.kind == "bias" else (t.sensor, t.input)


def residual(integral: ArrayLike, components: Iterable[int], absin: Mapping[InputKey, float], term: str) -> float:
    """Residual of one claim from a term's integral (3,) and the input
    magnitude integrals of :func:`input_magnitude_integrals`.

    Parameters
    ----------
    integral : (3,) array
        The term's integral, b frame, units of :func:`term_integrals`.
    components : sequence of int
        Components (0 = x, 1 = y, 2 = z) the claim says vanish.
    absin : dict (sensor, j) -> float
        Input magnitude integrals over the same interval (rad, m/s; s for
        the bias key).
    term : str
        Term name from :data:`TERMS`.

    Returns
    -------
    float, dimensionless: norm of the selected components over the matching
    input magnitude integral; 0 for a channel that is not excited
    (:data:`EXCITATION_FLOOR`).
    """
    t = term_info(term)
    key = _input_key(t)
    denom = absin[key]
    if t.kind != "bias":
        ref = max(absin[(t.sensor, j)] for j in range(3))
        if denom <= EXCITATION_FLOOR * ref:
            return 0.0
    if not denom > 0.0:
        return 0.0
    return float(np.linalg.norm(np.asarray(integral)[list(components)]) / denom)


def check_claims(scheme: Scheme, lat: float = CHECK_LAT, C_nb: ArrayLike | None = None) -> list[ClaimResult]:
    """Evaluate what a scheme declares it cancels (``scheme.cancels``).

    ``rest`` claims are checked with the full rest-mode input at latitude
    ``lat`` (default 45 deg), ``coupling`` claims with the mount rate only
    (paper eq. 15).  Bias and coupling residuals do not depend on the
    latitude; rest-mode scale-factor and misalignment residuals of the gyros
    do (``docs/modulation.md``).

    Parameters
    ----------
    scheme : Scheme
        The scheme whose ``cancels`` claims are checked over one cycle.
    lat : float, rad
        Latitude of the vehicle at rest; default :data:`CHECK_LAT`.
    C_nb : (3, 3) array or None
        Vehicle attitude, as in :func:`term_integrals` (None: identity).

    Returns
    -------
    list of :class:`ClaimResult`, rest claims first, in file order.
    """
    if not isinstance(scheme, Scheme):
        raise TypeError(f"check_claims takes a Scheme, got {type(scheme).__name__}")
    tl = Timeline(scheme)
    tol = scheme.cancels.tolerance
    results = []
    for mode, claims in (("rest", scheme.cancels.rest), ("coupling", scheme.cancels.coupling)):
        if not claims:
            continue
        parsed = [parse_claim(c) for c in claims]
        terms = tuple(dict.fromkeys(t for t, _ in parsed))
        ints, absin = _closed(tl, tl.lag, tl.lag + tl.period, lat, C_nb, mode, terms)
        for claim, (term, comps) in zip(claims, parsed):
            r = residual(ints[term], comps, absin, term)
            results.append(ClaimResult(scheme.name, mode, claim, term, tuple(comps), r, tol, r <= tol))
    return results


# ------------------------------------------------------------------- table
@dataclass(frozen=True)
class IntegralRow:
    """One row of :func:`integral_table`.

    Attributes
    ----------
    term, mode : str
    integral : (3,) array, per unit error, b frame (units of :func:`term_integrals`)
    drift_up : float, up (n-frame) component of the integral over the period:
        rad/s (gyro) or m/s^2 (accel) per unit error, dimensionless for biases
    drift_up_deg_h : float or None, gyro terms per unit error in deg/h
        (see :func:`equivalent_drift_deg_h`); None for accelerometers
    error : (3,) array or None, integral times the IMU's value: rad or m/s
    error_drift_up : float or None, up component of ``error`` over the
        period: rad/s or m/s^2
    error_drift_up_deg_h : float or None, the same in deg/h (gyro only)
    """
    term: str
    mode: str
    integral: FloatArray
    drift_up: float
    drift_up_deg_h: float | None
    error: FloatArray | None = None
    error_drift_up: float | None = None
    error_drift_up_deg_h: float | None = None


def imu_value(imu: ImuErrors, term: str) -> float:
    """The value of one term in an :class:`~rinscov.imu.ImuErrors`, SI."""
    t = term_info(term)
    sens = imu.gyro if t.sensor == "gyro" else imu.accel
    if t.kind == "mis":
        return float(sens.misalignment[t.axis, t.input])
    return float({"bias": sens.bias, "scale": sens.scale, "asym": sens.asym}[t.kind][t.axis])


def integral_table(scheme_or_timeline: Scheme | Timeline, lat: float, imu: ImuErrors | None = None,
                   C_nb: ArrayLike | None = None, modes: Iterable[str] = MODES,
                   terms: Sequence[str] = TERMS) -> list[IntegralRow]:
    """Rows of cycle integrals for a CLI table.

    One row per term and mode in which the term is excited (biases in
    ``rest``; accelerometer terms not in ``coupling``).

    Parameters
    ----------
    scheme_or_timeline : Scheme or Timeline
    lat : float, rad
    imu : ImuErrors or None
        When given, every row also carries the integral times the IMU's
        value of the term.
    C_nb : (3, 3) array or None
    modes, terms : sequences of str

    Returns
    -------
    list of :class:`IntegralRow`
    """
    tl = _as_timeline(scheme_or_timeline)
    C = _check_C_nb(C_nb)
    T = tl.period
    rows = []
    for mode in modes:
        _check_mode(mode)
        ints = term_integrals(tl, lat=lat, C_nb=C, mode=mode, terms=terms)
        for term in terms:
            t = term_info(term)
            if (t.kind == "bias" and mode != "rest") or (t.sensor == "accel" and mode == "coupling"):
                continue
            I = ints[term]
            up = float((C @ I)[2]) / T
            up_dh = None if t.sensor == "accel" else (up if t.kind == "bias" else up / DEG_PER_H)
            kw: dict[str, Any] = {}
            if imu is not None:
                val = imu_value(imu, term)
                err = I * val
                eup = float((C @ err)[2]) / T
                kw = dict(error=err, error_drift_up=eup,
                          error_drift_up_deg_h=None if t.sensor == "accel" else eup / DEG_PER_H)
            rows.append(IntegralRow(term, mode, I, up, up_dh, **kw))
    return rows


# ------------------------------------------------------------------ dwells
def derive_dwells(scheme: Scheme, null: Sequence[str]) -> dict[str, float]:
    """Dwell times that null the cycle integral of constant-bias terms.

    The bias integral ``int C_bp e_i dt`` is linear in the dwell times, so
    the symbolic dwells solve a linear system; it must be consistent (the
    residual of the least-squares solution must vanish) and give positive
    dwells.

    Parameters
    ----------
    scheme : Scheme with symbolic stops.
    null : list of str, bias terms (``"gyro_bias_x@horizontal"``, ...).

    Returns
    -------
    dict symbol -> dwell, s
    """
    syms = scheme.symbols
    if not syms:
        return {}
    rows = []
    for claim in null:
        term, comps = parse_claim(claim)
        if "_bias_" not in term:
            raise ModulationError(f"dwells can only be derived to null bias terms, not {term!r}")
        rows.append(("xyz".index(term[-1]), comps))
    # C_bp at a stop does not depend on any dwell: build with unit dwells
    unit = scheme.with_dwells({s: 1.0 for s in syms})
    tl = Timeline(unit)
    fixed = np.zeros((3, 3))
    coef = {s: np.zeros((3, 3)) for s in syms}
    for k, _seg in enumerate(unit.segments):
        a = tl.starts[k]
        block = tl.integral_C_bp(a, a + tl.durations[k])
        orig = scheme.segments[k]
        if isinstance(orig, Stop) and math.isnan(orig.duration):
            coef[cast(str, orig.symbol)] += block      # a stop without a duration has a symbol
        else:
            fixed += block
    A_rows, b_rows = [], []
    for axis, comps in rows:
        for c in comps:
            A_rows.append([coef[s][c, axis] for s in syms])
            b_rows.append(-fixed[c, axis])
    A, b = np.array(A_rows), np.array(b_rows)
    x, *_ = np.linalg.lstsq(A, b, rcond=None)
    scale = max(1.0, float(np.max(np.abs(fixed))))
    resid = float(np.max(np.abs(A @ x - b))) if len(b) else 0.0
    if resid > 1e-9 * scale or not np.all(x > 0):
        raise SchemeError(f"no positive dwells {', '.join(syms)} null {', '.join(null)}: "
                          f"least-squares dwells {np.round(x, 6).tolist()} s leave a residual of {resid:.3g} s")
    return {s: float(v) for s, v in zip(syms, x)}
