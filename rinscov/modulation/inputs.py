"""Inputs of the triads at rest (Earth rate, specific force, mount rate) and
the checks of the arguments shared by the closed form and the quadrature.
"""
import math
from collections.abc import Iterable
from typing import TypeAlias

import numpy as np
from numpy.typing import ArrayLike

from ..checks import FloatArray
from ..earth import gravity_n, omega_ie_n
from ..schemes import Scheme
from ..timeline import Timeline
from .terms import MODES, SENSORS, ModulationError, Term, term_info

ACCEL_STEP_RAD = 0.02      # sampling step of the sign search on accelerating pieces
ACCEL_MIN_SAMPLES = 64

InputKey: TypeAlias = tuple[str, int | None]
"""Key of an input magnitude integral: ``(sensor, j)``, or ``("bias", None)``
for the unit bias input."""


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
