"""Quantities with units in model files, turned into SI floats (pint inside).

Model files write ``"0.001 deg/h"``, ``"0.0005 deg/sqrt(h)"``, ``"10 ug"``,
``"3 arcsec"``, ``"2 ppm"``, ``"0.5 %"``, ``"3 deg/s"``, ``"60 s"``, ``"0.3 kn"``,
``"0.05 m/s/sqrt(Hz)"``.  In these files ``g``
is standard gravity (9.80665 m/s^2), never the gram: ``ug`` is micro-g.
Each key names the *kind* of quantity it expects; a quantity of another kind
(deg/h where deg/sqrt(h) is expected, arcsec where ppm is expected) is an
error that names the file, the key, the expected and the given dimension.
Pint treats angles as dimensionless, so rinscov also checks the power of the
angle unit.
"""
import re

import numpy as np
import pint
from pint.util import to_units_container

from ..checks import FloatArray
from ..errors import RinscovError

_UREG: pint.UnitRegistry = pint.UnitRegistry()
_UREG.define("gee = 9.80665 * meter / second ** 2")
if "ppm" not in _UREG:
    _UREG.define("ppm = 1e-6")
if "kn" not in _UREG:
    _UREG.define("@alias knot = kn")

# kind: (pint dimensionality, angle power, human description, example)
KINDS = {
    "time": ("[time]", 0, "a time", "60 s"),
    "angle": ("", 1, "an angle", "90 deg"),
    "rate": ("1/[time]", 1, "an angular rate", "3 deg/s"),
    "angular_accel": ("1/[time]**2", 1, "an angular acceleration", "1 deg/s**2"),
    "arw": ("1/[time]**0.5", 1, "an angle random walk", "0.0005 deg/sqrt(h)"),
    "rrw": ("1/[time]**1.5", 1, "a rate random walk", "0.0001 deg/h/sqrt(h)"),
    "ratio": ("", 0, "a dimensionless ratio", "2 ppm"),
    "accel": ("[length]/[time]**2", 0, "an acceleration", "10 ug"),
    "vrw": ("[length]/[time]**1.5", 0, "a velocity random walk (white-noise density)", "1 ug/sqrt(Hz)"),
    "arw_accel": ("[length]/[time]**2.5", 0, "an acceleration random walk", "0.1 ug/sqrt(h)"),
    "length": ("[length]", 0, "a length", "100 m"),
    "speed": ("[length]/[time]", 0, "a speed", "10 kn"),
    "speed_noise": ("[length]/[time]**0.5", 0, "a velocity white-noise density", "0.05 m/s/sqrt(Hz)"),
}


class UnitError(RinscovError):
    """A quantity with a missing, unknown or wrong unit."""


def _normalise(text: str) -> str:
    t = text.replace("µ", "u").replace("μ", "u").replace("°", " deg").replace("″", " arcsec")
    t = re.sub(r"sqrt\(([^()]*)\)", r"(\1)**0.5", t)
    t = re.sub(r"√\s*([A-Za-z]+)", r"(\1)**0.5", t)
    t = re.sub(r"(?<![A-Za-z_])ug(?![A-Za-z_0-9])", "microgee", t)
    t = re.sub(r"(?<![A-Za-z_])mg(?![A-Za-z_0-9])", "milligee", t)
    t = re.sub(r"(?<![A-Za-z_])g(?![A-Za-z_0-9])", "gee", t)
    return t


MAX_TEXT = 200
"""Longest quantity string accepted (model files write a few characters)."""
MAX_EXPONENT = 4.0
"""Largest ``|power|`` a unit may carry (``sqrt``, ``**2``, ``**1.5`` are the real ones)."""
_POWER = re.compile(r"\*\*\s*\(?\s*([-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?)")
_CHAIN = re.compile(r"\*\*\s*\(?\s*[-+]?[0-9.eE+-]+\s*\)?\s*\*\*")


def _screen(text: str, where: str, desc: str, example: str) -> None:
    """Refuse, before pint sees it, a string whose evaluation could take
    unbounded time or memory (pint evaluates ``10**10**10`` exactly)."""
    if len(text) > MAX_TEXT:
        raise UnitError(f"{where}: expected {desc} such as '{example}', got a {len(text)}-character string")
    if _CHAIN.search(text):
        raise UnitError(f"{where}: expected {desc} such as '{example}'; a power of a power is not a unit, "
                        f"got {text!r}")
    for m in _POWER.finditer(text):
        if abs(float(m.group(1))) > MAX_EXPONENT:
            raise UnitError(f"{where}: expected {desc} such as '{example}'; the power {m.group(1)} is not one "
                            f"of a unit (|power| <= {MAX_EXPONENT:g}), got {text!r}")


def _describe(q: pint.Quantity) -> str:
    dim = str(q.dimensionality)
    ang = dict(to_units_container(q.to_base_units().units)).get("radian", 0)
    s = "dimensionless" if dim == "dimensionless" else dim
    if ang:
        s = f"angle^{ang:g} x {s}" if s != "dimensionless" else f"angle^{ang:g}"
    return s


def parse(value: object, kind: str, where: str = "value") -> float:
    """SI float of a quantity string.

    Parameters
    ----------
    value : str or number
        ``"0.001 deg/h"``; a bare number is accepted only for kind ``ratio``.
    kind : str
        One of :data:`KINDS`.
    where : str
        ``"file: key"`` for messages.

    Returns
    -------
    float, SI (rad, s, m, and their combinations).
    """
    _, ang_power, desc, example = KINDS[kind]
    if isinstance(value, bool):
        raise UnitError(f"{where}: expected {desc} such as '{example}', got {value!r}")
    if isinstance(value, (int, float)):
        if kind == "ratio":
            return float(value)
        raise UnitError(f"{where}: expected {desc} with its unit, such as '{example}', got the bare number {value!r}")
    if not isinstance(value, str):
        raise UnitError(f"{where}: expected {desc} such as '{example}', got {value!r}")
    text = _normalise(value)
    _screen(text, where, desc, example)
    try:
        q: pint.Quantity = _UREG.Quantity(text)
    except Exception as exc:   # pint raises several unrelated types (and OverflowError)
        raise UnitError(f"{where}: cannot read {value!r} as {desc} such as '{example}' ({exc})") from None
    if not isinstance(q, pint.Quantity):
        q = _UREG.Quantity(q)
    try:
        base = q.to_base_units()
        got_ang = dict(to_units_container(base.units)).get("radian", 0)
        ref: pint.Quantity = _UREG.Quantity(_normalise(example))
        if q.dimensionality != ref.dimensionality or abs(got_ang - ang_power) > 1e-12:
            raise UnitError(f"{where}: expected {desc} such as '{example}' (dimension {_describe(ref)}), "
                            f"got {value!r} of dimension {_describe(q)}")
        mag = float(base.magnitude)
    except (OverflowError, TypeError, ValueError) as exc:
        if isinstance(exc, UnitError):
            raise
        raise UnitError(f"{where}: {value!r} is not a finite {desc} ({type(exc).__name__})") from None
    if not np.isfinite(mag):
        raise UnitError(f"{where}: {value!r} is not finite")
    return mag


def parse_vector(value: object, kind: str, where: str = "value") -> FloatArray:
    """Scalar (broadcast to 3) or list of 3 quantities -> (3,) SI array.

    Parameters
    ----------
    value : str, number or list of 3 of them
        Quantity string(s) such as ``"0.01 deg/h"``, as in :func:`parse`.
    kind : str
        One of :data:`KINDS`; every element has this kind.
    where : str
        ``"file: key"`` for messages; elements are reported as ``where[i]``.

    Returns
    -------
    ndarray, shape (3,), SI
    """
    if isinstance(value, list):
        if len(value) != 3:
            raise UnitError(f"{where}: expected 3 values (x, y, z), got {len(value)}")
        return np.array([parse(v, kind, f"{where}[{i}]") for i, v in enumerate(value)])
    return np.full(3, parse(value, kind, where))


def parse_matrix(value: object, kind: str, where: str = "value") -> FloatArray:
    """Scalar (all off-diagonal elements) or 3x3 nested list -> (3, 3) SI.

    Parameters
    ----------
    value : str, number or 3x3 nested list of them
        A scalar fills every off-diagonal element (the diagonal stays 0);
        a nested list gives rows; a literal ``0`` element needs no unit.
    kind : str
        One of :data:`KINDS`, as in :func:`parse`.
    where : str
        ``"file: key"`` for messages; elements are reported as ``where[i][j]``.

    Returns
    -------
    ndarray, shape (3, 3), SI
    """
    if isinstance(value, list):
        if len(value) != 3 or any(not isinstance(r, list) or len(r) != 3 for r in value):
            raise UnitError(f"{where}: expected a 3x3 matrix (list of 3 rows of 3)")
        return np.array([[parse(v, kind, f"{where}[{i}][{j}]") if v not in (0, "0") else 0.0
                          for j, v in enumerate(r)] for i, r in enumerate(value)])
    return parse(value, kind, where) * (np.ones((3, 3)) - np.eye(3))
