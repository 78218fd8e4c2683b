"""Nonlinear truth simulator: exact IMU data, error injection, strapdown
navigation (single rotating IMUs and the joint fused scheme), Monte Carlo.

The linear error model is checked against this package, which is written
independently of it: it integrates the full nonlinear kinematics on WGS-84.

Pipeline (one compiled loop per chunk of samples, no Python per sample)
----------------------------------------------------------------------
1. :mod:`~rinscov.truth.imugen`: the vehicle motion (:class:`Motion`: rest,
   rhumb-line sailing, attitude oscillation) and each mount's
   :class:`~rinscov.timeline.Timeline` give exact ideal increments
   ``int omega_ip_p dt`` and ``int f_p dt`` per sample (closed forms or
   Gauss-Legendre on every smooth piece, split at the exact segment
   boundaries).
2. :mod:`~rinscov.truth.inject`: every term of the
   :class:`~rinscov.imu.ImuErrors` set, in p (paper eqs. 6-8), with seeded
   per-IMU numpy Generators.
3. :mod:`~rinscov.truth.strapdown`: quaternion strapdown navigator, two-sample
   (or three-sample) coning and sculling, WGS-84 gravity, Earth and transport
   rate, vertical channel ``fixed`` or ``free``; one IMU in its p frame with
   the encoder giving ``C_nb = C_np C_pb``, or the fused stopped-IMU data of a
   joint schedule (any :class:`~rinscov.fusion.Selector` policy).
4. :mod:`~rinscov.truth.results`: errors (computed minus true) at the output
   times, with metadata, to NetCDF or ``.mat``, atomically.

Sign conventions
----------------
Errors are computed minus true.  Position error E, N along the ellipsoid at
the true position (m), U height (m); velocity error in ENU (m/s); attitude
error ``phi`` (ENU, rad) with ``C_n'b = (I - [phi x]) C_nb``.

API
---
``simulate(config, progress=None) -> TruthResult``
``monte_carlo(config, n_runs, workers=None, scheduler=None, progress=None, seed=None)``
``cross_check(config, time, position_en, attitude) -> CrossCheck``
"""
from typing import Any

from .config import ALGORITHMS, VERTICAL_MODES, Motion, TruthConfig, TruthConfigError
from .results import STATES, MonteCarloResult, ResultFileError, TruthResult
from .simulate import simulate

__all__ = ["ALGORITHMS", "VERTICAL_MODES", "Motion", "TruthConfig", "TruthConfigError", "STATES",
           "MonteCarloResult", "ResultFileError", "TruthResult", "simulate", "monte_carlo", "nees",
           "cross_check", "CrossCheck", "sensor_data"]


def __getattr__(name: str) -> Any:
    # the Monte Carlo, cross-check and data helpers load on first use
    if name == "monte_carlo":
        from .montecarlo import monte_carlo
        return monte_carlo
    if name in ("nees", "NeesResult"):
        from . import consistency
        return getattr(consistency, name)
    if name in ("cross_check", "CrossCheck", "linearity"):
        from . import crosscheck
        return getattr(crosscheck, name)
    if name == "sensor_data":
        from .imugen import sensor_data
        return sensor_data
    raise AttributeError(f"module 'rinscov.truth' has no attribute {name!r}")
