"""Noise parameters of an IMU from its Allan deviation.

The Allan variance of a sensor's output (rate or specific force) with white
noise of density ``N``, a first-order Gauss-Markov bias of stationary sigma
``s`` and correlation time ``T`` (rinscov's ``bias_instability`` and
``correlation_time``, :mod:`rinscov.imu`) and a random walk of the bias of
density ``K`` is the sum of the three (IEEE Std 952-1997, annex C; the
Gauss-Markov term from its autocovariance ``s^2 exp(-|t| / T)``)::

    AVAR(tau) = N^2 / tau
              + (q^2 T^2 / tau) [1 - T / (2 tau) (3 - 4 e^(-tau/T) + e^(-2 tau/T))],  q^2 = 2 s^2 / T
              + K^2 tau / 3

(for ``tau << T`` the Gauss-Markov term is ``q^2 tau / 3``, a random walk;
for ``tau >> T`` it is ``2 s^2 T / tau``, white noise).  :func:`fit` fits
these parameters to an Allan deviation curve by least squares on ``log
ADEV``, each point weighted by the statistical uncertainty of its estimate
(about ``1 / sqrt(number of independent clusters)``), with one correlation
time shared by the three axes of a triad (rinscov's model has one per
triad).  :func:`allan_deviation` estimates the curve from samples with
allantools' overlapping Allan deviation at octave-spaced ``tau``.

The conventional "bias instability" of a data sheet, the flicker floor
``B = min ADEV / 0.664``, is also given (:attr:`AllanFit.flicker_floor`);
it is not a parameter of rinscov's model.
"""
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import least_squares

from .checks import FloatArray
from .errors import RinscovError

FLICKER = 0.664          # min ADEV of flicker bias noise / its coefficient B (IEEE 952)
MIN_POINTS = 4           # tau points a fit needs at least (four parameters per axis, one shared)


class AllanError(RinscovError):
    """Allan data that cannot be fitted; the message says why."""


def avar_model(tau: ArrayLike, white: float, gm_sigma: float, gm_time: float, random_walk: float) -> FloatArray:
    """Allan variance (units^2) at ``tau`` (s) of white noise of density
    ``white`` (units sqrt(s)), a Gauss-Markov bias (``gm_sigma`` units,
    ``gm_time`` s) and a bias random walk of density ``random_walk``
    (units / sqrt(s)); see the module docstring."""
    t = np.asarray(tau, dtype=float)
    out = white ** 2 / t + random_walk ** 2 * t / 3.0
    if gm_sigma > 0 and gm_time > 0:
        u = t / gm_time
        q2 = 2.0 * gm_sigma ** 2 / gm_time
        # 1 - (3 - 4 e^-u + e^-2u) / (2u), by its series below u = 1e-3 (cancellation)
        br = np.where(u < 1e-3, u * u / 3.0 - u ** 3 / 4.0,
                      1.0 - (3.0 - 4.0 * np.exp(-u) + np.exp(-2.0 * u)) / (2.0 * np.maximum(u, 1e-300)))
        out = out + q2 * gm_time ** 2 / t * br
    return out


def allan_deviation(samples: ArrayLike, rate: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Overlapping Allan deviation of rate samples (allantools ``oadev``,
    ``data_type="freq"``) at octave-spaced ``tau``.

    Parameters
    ----------
    samples : (n,) sensor output, any unit (rate or specific force)
    rate : sample rate, Hz

    Returns
    -------
    tau (s), adev (units), n_clusters (the number of independent tau-long
    stretches behind each point, n / (tau rate))
    """
    import allantools
    x = np.asarray(samples, dtype=float)
    if x.ndim != 1:
        raise AllanError(f"samples must be one column, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise AllanError(f"the samples hold {int(np.sum(~np.isfinite(x)))} NaN or infinite values")
    if not (rate > 0 and math.isfinite(rate)):
        raise AllanError(f"the sample rate must be positive, got {rate!r} Hz")
    n = len(x)
    if n < 2 ** (MIN_POINTS + 1):
        raise AllanError(f"{n} samples are too few for an Allan deviation curve of {MIN_POINTS} points "
                         f"(at least {2 ** (MIN_POINTS + 1)})")
    m = np.unique(np.round(2.0 ** (np.arange(0, 2 * math.floor(math.log2(n / 3)) + 1) / 2)))  # 2 per octave, to n/3
    tau, adev, _, _ = allantools.oadev(x, rate=rate, data_type="freq", taus=m / rate)
    return np.asarray(tau, float), np.asarray(adev, float), n / (np.asarray(tau, float) * rate)


@dataclass(frozen=True)
class AllanFit:
    """Fitted noise parameters of one triad (or of one axis).

    Attributes
    ----------
    white : (a,) white-noise density, units sqrt(s) (ARW or VRW)
    gm_sigma : (a,) Gauss-Markov bias stationary sigma, units
    gm_time : float, its correlation time, s (shared by the axes)
    random_walk : (a,) bias random-walk density, units / sqrt(s)
    flicker_floor : (a,) the data sheet's bias instability, min ADEV / 0.664
    rms_log_error : float, RMS of the fit's residuals in log ADEV
    """
    white: FloatArray
    gm_sigma: FloatArray
    gm_time: float
    random_walk: FloatArray
    flicker_floor: FloatArray
    rms_log_error: float

    def adev(self, tau: ArrayLike, axis: int = 0) -> FloatArray:
        """The fitted Allan deviation of ``axis`` at ``tau`` (s)."""
        return np.sqrt(avar_model(tau, self.white[axis], self.gm_sigma[axis], self.gm_time,
                                  self.random_walk[axis]))


def check_curve(tau: ArrayLike, adev: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """``tau`` (n,) and ``adev`` (n,) or (n, a) as floats, or an
    :class:`AllanError` saying what is wrong (too few points, NaN, a tau that
    does not increase, a deviation that is not positive)."""
    t = np.asarray(tau, dtype=float)
    d = np.asarray(adev, dtype=float)
    d = d[:, None] if d.ndim == 1 else d
    if t.ndim != 1 or d.ndim != 2 or d.shape[0] != len(t):
        raise AllanError(f"tau ({t.shape}) and the deviations ({d.shape}) must have one row per tau")
    if len(t) < MIN_POINTS:
        raise AllanError(f"{len(t)} tau points are too few to fit (at least {MIN_POINTS})")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(d))):
        raise AllanError("the curve holds NaN or infinite values")
    if not np.all(t > 0) or np.any(np.diff(t) <= 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1 if np.any(np.diff(t) <= 0) else int(np.argmin(t))
        raise AllanError(f"tau must be positive and increase strictly; it does not at row {k + 1} "
                         f"({t[k]:g} s after {t[k - 1] if k else float('nan'):g} s)")
    if not np.all(d > 0):
        raise AllanError("every Allan deviation must be positive")
    return t, d


def fit(tau: ArrayLike, adev: ArrayLike, clusters: ArrayLike | None = None) -> AllanFit:
    """Fit white noise, a Gauss-Markov bias and a bias random walk per axis,
    with one correlation time, to Allan deviations.

    Parameters
    ----------
    tau : (n,) s, increasing
    adev : (n,) or (n, a) Allan deviation of each axis (units)
    clusters : (n,) or None, independent clusters behind each point (the
        weights ``sqrt(clusters)``; None: equal weights)

    Returns
    -------
    AllanFit
    """
    t, d = check_curve(tau, adev)
    a = d.shape[1]
    w = np.ones(len(t)) if clusters is None else np.sqrt(np.maximum(np.asarray(clusters, float), 1.0))
    logd = np.log(d)
    # starting values: the white line at the first tau, the random-walk line at the last, the bump between
    N0 = d[0] * np.sqrt(t[0])
    K0 = d[-1] * np.sqrt(3.0 / t[-1])
    T0 = float(np.sqrt(t[0] * t[-1]))
    s0 = np.min(d, axis=0)
    scale = np.concatenate([N0, s0, K0])

    def unpack(p: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, float]:
        v = np.exp(p[:-1]) * scale
        return v[:a], v[a:2 * a], v[2 * a:], float(np.exp(p[-1]) * T0)

    def resid(p: FloatArray) -> FloatArray:
        N, s, K, T = unpack(p)
        r = [w * (0.5 * np.log(avar_model(t, N[i], s[i], T, K[i])) - logd[:, i]) for i in range(a)]
        return np.concatenate(r)
    best = None
    for lt in np.linspace(np.log(t[0]), np.log(t[-1]), 7) - np.log(T0):   # several starting correlation times
        p0 = np.concatenate([np.zeros(3 * a), [lt]])
        r = least_squares(resid, p0, method="trf", x_scale=1.0, max_nfev=2000)
        if best is None or r.cost < best.cost:
            best = r
    assert best is not None
    N, s, K, T = unpack(best.x)
    res = resid(best.x) / np.tile(w, a)
    return AllanFit(white=N, gm_sigma=s, gm_time=T, random_walk=K, flicker_floor=np.min(d, axis=0) / FLICKER,
                    rms_log_error=float(np.sqrt(np.mean(res ** 2))))


__all__ = ["AllanError", "AllanFit", "allan_deviation", "avar_model", "check_curve", "fit"]
