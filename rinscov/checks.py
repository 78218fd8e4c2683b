"""Validation of numeric parameters, shared by the frozen dataclasses.

Each check raises the caller's own :class:`~rinscov.errors.RinscovError`
subclass (``error``), so the message keeps the module's voice and the CLI
its exit status 2.
"""
import math
from typing import TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import RinscovError

FloatArray: TypeAlias = NDArray[np.float64]
"""A float array; its shape and unit are given where it is used."""


def vector3(x: float | ArrayLike, name: str, error: type[RinscovError] = RinscovError) -> FloatArray:
    """A read-only (3,) float array from a scalar (broadcast) or 3 finite values.

    Parameters
    ----------
    x : float or sequence of 3 floats
        The value given.
    name : str
        Its name, for the message.
    error : RinscovError subclass
        Raised when ``x`` is not 1 or 3 finite numbers.
    """
    try:
        a = np.array(x, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name} must be a scalar or 3 finite values, got {x!r:.60}") from None
    if a.shape == ():
        a = np.full(3, float(a))
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise error(f"{name} must be a scalar or 3 finite values, got {x!r:.60}")
    a.setflags(write=False)
    return a


def bounded(x: float, name: str, lo: float, hi: float, unit: str = "", error: type[RinscovError] = RinscovError,
            closed: bool = True) -> float:
    """``float(x)``, checked to be finite and within ``[lo, hi]`` (or ``(lo, hi)``).

    Parameters
    ----------
    x : float
        The value (SI).
    name : str
        Its name, for the message.
    lo, hi : float
        Bounds (SI); ``-inf`` / ``inf`` for none.
    unit : str
        Unit of the bounds as printed (the value is printed in the same).
    error : RinscovError subclass
        Raised when the check fails.
    closed : bool
        Whether the bounds themselves are allowed.
    """
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise error(f"{name} must be a number, got {x!r:.60}") from None
    ok = math.isfinite(v) and ((lo <= v <= hi) if closed else (lo < v < hi))
    if not ok:
        br = "[]" if closed else "()"
        u = f" {unit}" if unit else ""
        raise error(f"{name} must lie in {br[0]}{lo:g}, {hi:g}{br[1]}{u}, got {v:g}{u}")
    return v
