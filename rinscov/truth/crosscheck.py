"""Checks of the truth simulator against other formulations.

* :func:`cross_check`: a truth run with deterministic errors only (no
  noise) against a linear prediction given as arrays (time, position error
  E/N, attitude error ``phi``), with the acceptance rule of the issue:
  position within ``rtol`` of the error or ``position_atol``, attitude within
  ``rtol`` or ``attitude_atol``, whichever is larger, axis by axis.
* :func:`linearity`: runs at error scales ``s``, ``2 s`` and ``4 s``; the
  residual ``x(2 s) - 2 x(s)`` is the nonlinear part, and for small errors it
  grows as ``s^2`` (ratio 4 from ``s`` to ``2 s``).

The comparison with the independently written ``python-ins`` mechanisation
lives with the tests (``tests/pyins_reference.py``): python-ins is a test
dependency, not a dependency of rinscov.
"""
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import FloatArray
from ..earth import ARCSEC
from .config import TruthConfig, TruthConfigError
from .results import TruthResult
from .simulate import simulate


def _interp(t: FloatArray, t_src: FloatArray, y: ArrayLike) -> FloatArray:
    y = np.asarray(y, dtype=float)
    return np.stack([np.interp(t, t_src, y[:, i]) for i in range(y.shape[1])], axis=1)


@dataclass(frozen=True)
class CrossCheck:
    """Truth against linear prediction at the prediction's times.

    Attributes
    ----------
    time : (n,) s
    truth_position, linear_position : (n, 2) E, N, m
    truth_attitude, linear_attitude : (n, 3) phi E, N, U, rad
    position_difference, attitude_difference : (2,) and (3,) max |truth - linear|
    position_tolerance, attitude_tolerance : (2,) and (3,) the allowed maxima
    position_ok, attitude_ok : bool arrays per axis
    ok : bool
    truth : TruthResult
    """
    time: FloatArray
    truth_position: FloatArray
    linear_position: FloatArray
    truth_attitude: FloatArray
    linear_attitude: FloatArray
    position_difference: FloatArray
    position_tolerance: FloatArray
    attitude_difference: FloatArray
    attitude_tolerance: FloatArray
    position_ok: NDArray[np.bool_]
    attitude_ok: NDArray[np.bool_]
    ok: bool
    truth: TruthResult

    def table(self) -> str:
        """Plain-text table: quantity, max |truth|, max |difference|, tolerance, pass."""
        rows = ["quantity   max|truth|     max|diff|      tolerance      ok"]
        for i, ax in enumerate("EN"):
            rows.append(f"pos {ax} m   {np.max(np.abs(self.truth_position[:, i])):12.4g}  "
                        f"{self.position_difference[i]:12.4g}  {self.position_tolerance[i]:12.4g}  "
                        f"{bool(self.position_ok[i])}")
        for i, ax in enumerate("ENU"):
            rows.append(f"att {ax} \"   {np.max(np.abs(self.truth_attitude[:, i])) / ARCSEC:12.4g}  "
                        f"{self.attitude_difference[i] / ARCSEC:12.4g}  "
                        f"{self.attitude_tolerance[i] / ARCSEC:12.4g}  {bool(self.attitude_ok[i])}")
        return "\n".join(rows)


def cross_check(config: TruthConfig, time: ArrayLike, position_en: ArrayLike, attitude: ArrayLike,
                rtol: float = 0.01, position_atol: float = 10.0, attitude_atol: float = 0.05 * ARCSEC,
                progress: Callable[[int, int], object] | None = None,
                truth: TruthResult | None = None) -> CrossCheck:
    """Compare a deterministic truth run with a linear prediction.

    Parameters
    ----------
    config : TruthConfig
        Run with ``noise=False`` (deterministic errors only).
    time : (n,) s, within the run
    position_en : (n, 2) predicted position error E, N, m
    attitude : (n, 3) predicted attitude error phi (``C_n'b = (I - [phi x])
        C_nb``), rad
    rtol : float, relative tolerance (of max |truth| per axis)
    position_atol : float, m
    attitude_atol : float, rad
    progress : callable or None, passed to :func:`simulate`
    truth : TruthResult or None, a run to reuse instead of simulating

    Returns
    -------
    CrossCheck
    """
    time = np.asarray(time, dtype=float)
    pos_l = np.asarray(position_en, dtype=float)
    att_l = np.asarray(attitude, dtype=float)
    if time.ndim != 1 or pos_l.shape != (len(time), 2) or att_l.shape != (len(time), 3):
        raise TruthConfigError(f"expected time (n,), position_en (n, 2), attitude (n, 3); got {time.shape}, "
                         f"{pos_l.shape}, {att_l.shape}")
    if truth is None:
        truth = simulate(config.replace(noise=False), progress=progress)
    if time.min() < truth.time[0] - 1e-9 or time.max() > truth.time[-1] + 1e-9:
        raise TruthConfigError(f"prediction times [{time.min():g}, {time.max():g}] s leave the run "
                         f"[0, {truth.time[-1]:g}] s")
    pos_t = _interp(time, truth.time, truth.position_error[:, :2])
    att_t = _interp(time, truth.time, truth.attitude_error)
    dp = np.max(np.abs(pos_t - pos_l), axis=0)
    da = np.max(np.abs(att_t - att_l), axis=0)
    tp = np.maximum(rtol * np.max(np.abs(pos_t), axis=0), position_atol)
    ta = np.maximum(rtol * np.max(np.abs(att_t), axis=0), attitude_atol)
    pok, aok = dp <= tp, da <= ta
    return CrossCheck(time, pos_t, pos_l, att_t, att_l, dp, tp, da, ta, pok, aok,
                      bool(np.all(pok) and np.all(aok)), truth)


@dataclass(frozen=True)
class Linearity:
    """Nonlinear residuals of deterministic runs at error scales s, 2s, 4s.

    ``residual[i] = x(2 s_i) - 2 x(s_i)`` for ``s_i = s, 2 s`` ((2, n, 9),
    :data:`~rinscov.truth.results.STATES` order); ``ratio`` = max |residual[1]|
    / max |residual[0]| per state (4 for a quadratic residual);
    ``relative`` = max |residual[0]| / max |x(2 s)| per state.
    """
    scale: float
    time: FloatArray
    states: FloatArray
    residual: FloatArray
    ratio: FloatArray
    relative: FloatArray


def linearity(config: TruthConfig, scale: float = 1.0,
              progress: Callable[[int, int], object] | None = None) -> Linearity:
    """Runs of ``config`` with every error multiplied by ``scale``, ``2 scale``
    and ``4 scale`` (no noise); see :class:`Linearity`."""
    base = config.replace(noise=False)
    runs = [simulate(base.scaled(k * scale), progress=progress) for k in (1.0, 2.0, 4.0)]
    x = np.stack([r.states for r in runs])
    r = np.stack([x[1] - 2.0 * x[0], x[2] - 2.0 * x[1]])
    m0 = np.max(np.abs(r[0]), axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.max(np.abs(r[1]), axis=0) / m0
        rel = m0 / np.max(np.abs(x[1]), axis=0)
    return Linearity(scale, runs[0].time, x, r, ratio, rel)
