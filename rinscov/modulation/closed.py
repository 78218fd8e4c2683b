"""Closed-form modulation integrals, per chunk of a segment, over an interval
or over the pieces of a fusion selector.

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
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, TypeAlias, cast

import numpy as np
from numpy.typing import ArrayLike

from ..checks import FloatArray
from ..fusion import Selector
from ..schemes import Scheme
from ..timeline import Moments, Timeline
from .inputs import (
    ACCEL_MIN_SAMPLES,
    ACCEL_STEP_RAD,
    InputKey,
    _as_timeline,
    _check_lat,
    _check_mode,
    _inputs,
    _interval,
    _parse_terms,
)
from .terms import SENSORS, TERMS, ModulationError

_Channels: TypeAlias = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]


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
            from scipy.optimize import brentq  # only accelerating rotations need it (0.2 s to import)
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
        Which input drives the input-dependent terms (:mod:`rinscov.modulation`).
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
