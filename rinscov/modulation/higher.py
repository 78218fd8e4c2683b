"""Modulation integrals of the g-sensitive gyro bias and the accelerometer K2.

* ``gyro_g_ij`` (``d omega_i = G_ij f_j``): ``int C_bp e_i f_p,j dt`` is the
  integrand of the accelerometer's misalignment ``accel_mis_ij`` (``i != j``)
  or scale factor ``accel_scale_i`` (``i = j``), so its closed form (and its
  symbolic form, :mod:`rinscov.symbolic`, in the paper's method) is that
  term's: a g-sensitivity is modulated like an accelerometer misalignment.
* ``accel_k2_i`` (``d f_i = k2_i f_i^2``): ``int C_bp e_i f_p,i^2 dt``.  Inside
  a segment ``C_bp = G R H`` with ``R = P + c Q + s S`` (``c = cos theta``,
  ``s = sin theta``) and ``f_p,i = h^T R^T a`` (``h = H e_i``, ``a = G^T f_b``),
  so ``f_p,i = b0 + b1 c + b2 s`` and the integrand ``G (P h + c Q h + s S
  h) (b0 + b1 c + b2 s)^2`` is a trigonometric polynomial of degree 3 in
  theta, integrated exactly with the segment's moments of ``cos k theta``,
  ``sin k theta``, k = 0..3.

The quadrature of :mod:`rinscov.modulation.quadrature` (pointwise ``C_bp``,
``G e_i f_j``, ``e_i f_i^2``) cross-checks both (``tests/test_higher_order.py``).
"""
import math
from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike

from ..checks import FloatArray
from ..schemes import Scheme
from ..timeline import Timeline
from .closed import term_integrals
from .inputs import _as_timeline, _check_mode, _interval, vehicle_input_b
from .terms import ModulationError

AXES = "xyz"
HIGHER_TERMS = tuple(f"gyro_g_{a}{b}" for a in AXES for b in AXES) + tuple(f"accel_k2_{a}" for a in AXES)
"""The g-sensitive (9) and second-order (3) terms."""


def _accel_twin(term: str) -> str:
    i, j = term[-2], term[-1]
    return f"accel_scale_{i}" if i == j else f"accel_mis_{i}{j}"


def _k2_closed(tl: Timeline, t_a: float, t_b: float, f_b: FloatArray, i: int) -> FloatArray:
    total = np.zeros(3)
    e = np.eye(3)[i]
    for n, k, ta, tb in tl.chunks(t_a, t_b):
        C0, P, Q, S = tl.split(k)
        L, Rr = tl.start_matrix(n, k)
        G = L @ C0
        h = Rr @ e
        a = G.T @ f_b
        b0, b1, b2 = h @ P.T @ a, h @ Q.T @ a, h @ S.T @ a
        v0, v1, v2 = P @ h, Q @ h, S @ h
        M = tl.harmonic_moments(k, ta, tb, 3)
        m0, c1, s1, c2, s2, c3, s3 = M
        # <c^p s^q> in terms of the moments (products of cos and sin up to degree 3)
        cc = 0.5 * (m0 + c2)
        ss = 0.5 * (m0 - c2)
        cs = 0.5 * s2
        ccc = 0.25 * (3.0 * c1 + c3)
        sss = 0.25 * (3.0 * s1 - s3)
        ccs = 0.25 * (s1 + s3)
        css = 0.25 * (c1 - c3)
        # (b0 + b1 c + b2 s)^2 = q0 + q1 c + q2 s + q3 c^2 + q4 cs + q5 s^2
        q0, q1, q2, q3, q4, q5 = b0 * b0, 2 * b0 * b1, 2 * b0 * b2, b1 * b1, 2 * b1 * b2, b2 * b2
        # times 1, c, s (for v0, v1, v2)
        i_1 = q0 * m0 + q1 * c1 + q2 * s1 + q3 * cc + q4 * cs + q5 * ss
        i_c = q0 * c1 + q1 * cc + q2 * cs + q3 * ccc + q4 * ccs + q5 * css
        i_s = q0 * s1 + q1 * cs + q2 * ss + q3 * ccs + q4 * css + q5 * sss
        total += G @ (v0 * i_1 + v1 * i_c + v2 * i_s)
    return total


def higher_integrals(timeline: Timeline | Scheme, t_a: float | None = None, t_b: float | None = None,
                     lat: float = 0.0, C_nb: ArrayLike | None = None, mode: str = "rest",
                     terms: Iterable[str] = HIGHER_TERMS) -> dict[str, FloatArray]:
    """Cycle (or interval) integrals of the g-sensitive and K2 terms, closed form.

    Parameters
    ----------
    timeline, t_a, t_b, lat, C_nb, mode : as in :func:`rinscov.modulation.term_integrals`
        (``lat`` rad; in ``coupling`` mode the specific force is zero, so
        every integral is).
    terms : names from :data:`HIGHER_TERMS`

    Returns
    -------
    dict term -> (3,) b frame; ``gyro_g_ij``: s (m/s^2 of ``f`` per unit of
    ``G`` integrates to rad); ``accel_k2_i``: (m/s^2)^2 s per unit ``k2``.
    """
    terms = tuple(terms)
    bad = [t for t in terms if t not in HIGHER_TERMS]
    if bad:
        raise ModulationError(f"unknown higher-order term {bad[0]!r}; terms are {', '.join(HIGHER_TERMS)}")
    _check_mode(mode)
    tl = _as_timeline(timeline)
    t_a, t_b = _interval(tl, t_a, t_b)
    out: dict[str, FloatArray] = {}
    g_terms = [t for t in terms if t.startswith("gyro_g_")]
    if g_terms:
        twins = term_integrals(tl, t_a, t_b, lat=lat, C_nb=C_nb, mode=mode, terms=[_accel_twin(t) for t in g_terms])
        out.update({t: np.asarray(twins[_accel_twin(t)], dtype=float) for t in g_terms})
    f_b = vehicle_input_b("accel", lat, C_nb) if mode in ("rest", "earth") else np.zeros(3)
    for t in terms:
        if t.startswith("accel_k2_"):
            out[t] = _k2_closed(tl, t_a, t_b, f_b, AXES.index(t[-1]))
    return {t: out[t] for t in terms}


def higher_quadrature(timeline: Timeline | Scheme, t_a: float | None = None, t_b: float | None = None,
                      lat: float = 0.0, C_nb: ArrayLike | None = None, mode: str = "rest",
                      terms: Iterable[str] = HIGHER_TERMS, nodes: int = 24) -> dict[str, FloatArray]:
    """The integrals of :func:`higher_integrals` by Gauss-Legendre quadrature of
    the pointwise integrand (``C_bp(t)`` from the timeline, ``f_p = C_pb f_b``),
    on pieces of at most 0.05 rad of mount angle: the independent cross-check."""
    terms = tuple(terms)
    _check_mode(mode)
    tl = _as_timeline(timeline)
    t_a, t_b = _interval(tl, t_a, t_b)
    f_b = vehicle_input_b("accel", lat, C_nb) if mode in ("rest", "earth") else np.zeros(3)
    x, wq = np.polynomial.legendre.leggauss(nodes)
    edges = np.unique(np.concatenate([[t_a, t_b], tl.boundaries(t_a, t_b)]))
    rate = max([abs(float(r)) for r in tl.p_rate.ravel()] + [1e-300])
    out = {t: np.zeros(3) for t in terms}
    for lo, hi in zip(edges[:-1], edges[1:]):
        n = max(1, math.ceil(rate * (hi - lo) / 0.05))
        for q in range(n):
            a = lo + (hi - lo) * q / n
            b = lo + (hi - lo) * (q + 1) / n
            ts = 0.5 * (b - a) * x + 0.5 * (a + b)
            C = tl.C_bp(ts)
            f_p = np.einsum("nji,j->ni", C, f_b)
            for t in terms:
                i = AXES.index(t[-2] if t.startswith("gyro_g_") else t[-1])
                drive = f_p[:, AXES.index(t[-1])] if t.startswith("gyro_g_") else f_p[:, i] ** 2
                out[t] += 0.5 * (b - a) * np.einsum("n,ni->i", wq * drive, C[:, :, i])
    return out
