"""Consistency statistics of Monte Carlo samples against a covariance
(NEES with chi-square bounds).  Used by the Monte Carlo results and the
reports; depends on nothing else of the truth simulator."""
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from ..checks import FloatArray
from ..errors import RinscovError


class ConsistencyError(RinscovError):
    """Samples and a reference covariance that cannot be compared."""


@dataclass(frozen=True)
class NeesResult:
    """NEES consistency of samples against a reference covariance.

    Attributes
    ----------
    values : (N,) or (N, T) NEES of each run (and time)
    mean : float or (T,) average NEES over the runs
    dof : int, state dimension d
    n_runs : int
    lower, upper : float, two-sided ``1 - alpha`` bounds of the mean NEES
        (``chi2(N d) / N`` quantiles)
    consistent : bool or (T,) bool, the mean lies within the bounds
    """
    values: FloatArray
    mean: float | FloatArray
    dof: int
    n_runs: int
    lower: float
    upper: float
    consistent: np.bool_ | NDArray[np.bool_]


def nees(samples: ArrayLike, covariance: ArrayLike, alpha: float = 0.05) -> NeesResult:
    """Normalised estimation error squared ``x^T P^-1 x`` of zero-mean
    samples against a reference covariance, with chi-square bounds.

    Parameters
    ----------
    samples : (N, d) or (N, T, d)
    covariance : (d, d) or (T, d, d), symmetric positive definite
    alpha : float, two-sided significance of the bounds

    Returns
    -------
    NeesResult
    """
    x = np.asarray(samples, dtype=float)
    P = np.asarray(covariance, dtype=float)
    if x.ndim not in (2, 3):
        raise ConsistencyError(f"samples must be (N, d) or (N, T, d), got shape {x.shape}")
    d = x.shape[-1]
    if P.shape[-2:] != (d, d) or (x.ndim == 3 and P.ndim == 3 and P.shape[0] != x.shape[1]):
        raise ConsistencyError(f"covariance of shape {P.shape} does not fit samples of shape {x.shape}")
    if not 0 < alpha < 1:
        raise ConsistencyError(f"alpha must lie in (0, 1), got {alpha}")
    try:
        L = np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        raise ConsistencyError("the reference covariance is not positive definite") from None
    if x.ndim == 2:
        z = np.linalg.solve(L, x.T)
        vals = np.sum(z * z, axis=0)
    else:
        Lb = np.broadcast_to(L, (x.shape[1], d, d))
        z = np.linalg.solve(Lb[None], x[..., None])[..., 0]
        vals = np.sum(z * z, axis=-1)
    N = x.shape[0]
    lo = stats.chi2.ppf(alpha / 2, N * d) / N
    hi = stats.chi2.ppf(1 - alpha / 2, N * d) / N
    mean = vals.mean(axis=0)
    return NeesResult(values=vals, mean=mean, dof=d, n_runs=N, lower=float(lo), upper=float(hi),
                      consistent=(mean >= lo) & (mean <= hi))
