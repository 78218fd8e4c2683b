"""Circular error probable and 2DRMS of a horizontal Gaussian error.

For a zero-mean Gaussian horizontal error with covariance ``P`` (2 x 2, E
and N) of eigenvalues ``s1**2 >= s2**2``, the probability that the error lies
within a radius ``R`` is, in polar coordinates (the density
``exp(-r**2 q(theta) / 2) / (2 pi s1 s2)``, ``q = cos(theta)**2 / s1**2 +
sin(theta)**2 / s2**2``), integrated over ``r`` first::

    F(R) = 1 / (2 pi s1 s2) * int_0^2pi (1 - exp(-R**2 q(theta) / 2)) / q(theta) dtheta

or, integrated over the angle first, the radius's distribution (Hoyt)::

    F(R) = int_0^R r / (s1 s2) exp(-a r**2) I0(b r**2) dr,
    a = (s1**2 + s2**2) / (4 s1**2 s2**2),  b = (s1**2 - s2**2) / (4 s1**2 s2**2)

This module uses the second form (``I0`` scaled, ``exp(-(a - b) r**2)
i0e(b r**2)``, no overflow) with adaptive quadrature, and solves ``F(R) = p``
by Brent's method; the tests check it against the first form, against the
closed form of a circular error (``R = s sqrt(-2 ln(1 - p))``) and against
Monte Carlo draws.  A degenerate error (``s2 = 0``) is a line:
``R = s1 Phi^-1((1 + p) / 2)``.  ``CEP`` is the radius of probability 0.5;
``2DRMS`` is ``2 sqrt(s1**2 + s2**2)`` (a probability between 0.954 and
0.982, depending on the ellipticity).
"""
import math

import numpy as np
from numpy.typing import ArrayLike

from .errors import RinscovError


class CepError(RinscovError):
    """A covariance or probability that has no circular error radius."""


def _axes(P: ArrayLike) -> tuple[float, float]:
    """Standard deviations along the principal axes (s1 >= s2), m."""
    P = np.asarray(P, dtype=float)
    if P.shape != (2, 2) or not np.all(np.isfinite(P)):
        raise CepError(f"expected a finite 2 x 2 covariance, got shape {P.shape}")
    if abs(P[0, 1] - P[1, 0]) > 1e-9 * max(abs(P[0, 0]), abs(P[1, 1]), 1e-300):
        raise CepError("the covariance is not symmetric")
    lam = np.linalg.eigvalsh(0.5 * (P + P.T))
    if lam[0] < -1e-12 * max(lam[1], 0.0):
        raise CepError(f"the covariance is not positive semi-definite (eigenvalues {lam[0]:.3g}, {lam[1]:.3g})")
    return math.sqrt(max(lam[1], 0.0)), math.sqrt(max(lam[0], 0.0))


def probability_within(P: ArrayLike, radius: float) -> float:
    """Probability that a zero-mean Gaussian error of covariance ``P`` lies
    within ``radius`` of the origin (the Hoyt distribution's CDF).

    Parameters
    ----------
    P : (2, 2) covariance, m^2
    radius : float, m

    Returns
    -------
    float in [0, 1]
    """
    from scipy.integrate import quad
    from scipy.special import erf, i0e
    s1, s2 = _axes(P)
    if radius <= 0.0 or s1 == 0.0:
        return 1.0 if (s1 == 0.0 and radius >= 0.0) else 0.0
    if s2 <= 1e-12 * s1:            # a line
        return float(erf(radius / (s1 * math.sqrt(2.0))))
    a = (s1 * s1 + s2 * s2) / (4.0 * s1 * s1 * s2 * s2)
    b = (s1 * s1 - s2 * s2) / (4.0 * s1 * s1 * s2 * s2)

    def density(r: float) -> float:
        return float(r / (s1 * s2) * math.exp(-(a - b) * r * r) * i0e(b * r * r))
    # in u = r / s2 the integrand is O(1) wide near the origin, whatever the ellipticity
    val, _ = quad(lambda u: density(u * s2) * s2, 0.0, radius / s2, epsabs=1e-14, epsrel=1e-12, limit=400)
    return float(min(max(val, 0.0), 1.0))


def radius_of_probability(P: ArrayLike, p: float) -> float:
    """The radius ``R`` (m) with ``P(|error| <= R) = p``.

    Parameters
    ----------
    P : (2, 2) covariance, m^2
    p : float, probability in (0, 1)

    Returns
    -------
    float, m
    """
    from scipy.optimize import brentq
    from scipy.special import erfinv
    if not (0.0 < p < 1.0):
        raise CepError(f"the probability must lie in (0, 1), got {p!r}")
    s1, s2 = _axes(P)
    if s1 == 0.0:
        return 0.0
    if s2 <= 1e-12 * s1:
        return float(s1 * math.sqrt(2.0) * erfinv(p))
    # bracket: the circle of the larger and of the smaller sigma
    lo = s2 * math.sqrt(-2.0 * math.log1p(-p))
    hi = s1 * math.sqrt(-2.0 * math.log1p(-p))
    if hi - lo <= 1e-15 * hi:
        return hi
    return float(brentq(lambda R: probability_within(P, R) - p, lo, hi, xtol=1e-12 * hi, rtol=1e-12))


def cep(P: ArrayLike, p: float = 0.5) -> float:
    """Circular error probable: the radius holding the error with
    probability ``p`` (0.5: CEP50; 0.95: CEP95), m.

    Parameters
    ----------
    P : (2, 2) covariance, m^2
    p : float, probability in (0, 1)
    """
    return radius_of_probability(P, p)


def drms2(P: ArrayLike) -> float:
    """2DRMS: twice the root of the trace of ``P``, m.

    Parameters
    ----------
    P : (2, 2) covariance, m^2
    """
    s1, s2 = _axes(P)
    return 2.0 * math.sqrt(s1 * s1 + s2 * s2)
