"""The modulation integrals by adaptive quadrature (``scipy.integrate.quad``),
independent of the closed form of :mod:`rinscov.modulation.closed`: the
cross-check of every closed form.
"""
import math
import warnings
from collections.abc import Callable, Iterable, Sequence
from typing import TypeAlias

import numpy as np
from numpy.typing import ArrayLike

from ..checks import FloatArray
from ..imu import SensorErrors
from ..schemes import Rotate, Scheme
from ..timeline import Timeline
from .inputs import (
    ACCEL_STEP_RAD,
    InputKey,
    _as_timeline,
    _check_C_nb,
    _check_lat,
    _check_mode,
    _interval,
    _parse_terms,
    vehicle_input_b,
)
from .terms import SENSORS, TERMS, Term

QUAD_EPSABS = 1e-16   # quad's absolute target per unit of input amplitude and of time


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


Motion: TypeAlias = Callable[[float], tuple[FloatArray, FloatArray]]
"""``t -> (C_bp (3, 3), omega_bp_p (3,))``: a mount motion other than the timeline's nominal one."""


def _quadrature(tl: Timeline, t_a: float, t_b: float, lat: float, C_nb: ArrayLike | None, mode: str,
                terms: Iterable[str], epsrel: float = 1e-13,
                motion: Motion | None = None) -> tuple[dict[str, FloatArray], dict[InputKey, float]]:
    # scipy here, not at import: commands that never integrate by quadrature skip its 0.35 s
    from scipy.integrate import IntegrationWarning
    from scipy.optimize import brentq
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
        if motion is not None:
            C, w = motion(t)
        else:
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
        # the nominal motion's input, as sampled below (the cuts are the nominal motion's)
        C = tl.C_bp(t)
        xg = C.T @ v["gyro"] + (tl.omega_bp_p(t) if rate_on else zero)
        return float(np.concatenate([xg, C.T @ v["accel"]])[i])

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
    from scipy.integrate import quad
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
                         terms: Iterable[str] = TERMS, motion: Motion | None = None) -> dict[str, FloatArray]:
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
    motion : callable or None
        The true mount motion ``t -> (C_bp, omega_bp_p)`` (e.g. with
        turntable errors, :meth:`rinscov.turntable.TurntableShapes.motion`);
        None: the timeline's.  The cuts stay the nominal motion's.

    Returns
    -------
    as :func:`term_integrals`.
    """
    tl = _as_timeline(timeline)
    t_a, t_b = _interval(tl, t_a, t_b)
    return _quadrature(tl, t_a, t_b, lat, C_nb, mode, terms, motion=motion)[0]


def quadrature_integrals_and_magnitudes(
        timeline: Timeline | Scheme, t_a: float | None = None, t_b: float | None = None, lat: float = 0.0,
        C_nb: ArrayLike | None = None, mode: str = "rest", terms: Iterable[str] = TERMS,
        motion: Motion | None = None) -> tuple[dict[str, FloatArray], dict[InputKey, float]]:
    """:func:`quadrature_integrals` and :func:`quadrature_input_magnitudes` in one pass.

    Parameters
    ----------
    timeline, t_a, t_b, lat, C_nb, mode, terms, motion : as in :func:`quadrature_integrals`
        (``timeline`` a Timeline or Scheme; ``t_a``, ``t_b`` s; ``lat`` rad;
        ``C_nb`` (3, 3) or None; ``motion`` callable or None).

    Returns
    -------
    (dict term -> (3,) array, dict (sensor, j) -> float)
    """
    tl = _as_timeline(timeline)
    t_a, t_b = _interval(tl, t_a, t_b)
    return _quadrature(tl, t_a, t_b, lat, C_nb, mode, terms, motion=motion)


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
