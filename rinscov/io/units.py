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

The quantities model files really write (a number and a product or quotient
of the units of :data:`_UNITS`, ``sqrt(...)`` and integer or half powers of
them, of the expected kind) are read by a small exact parser without pint:
importing pint and building its registry cost ~0.4 s, more than the rest of
``rinscov integrals``.  Anything else (another unit, an expression, a wrong
dimension) goes to pint, which reads it or writes the error;
``tests/test_units.py`` checks that both give the same SI value for every
quantity of the built-in model files and of generated ones.
"""
import math
import re
from typing import TYPE_CHECKING, cast

import numpy as np

from ..checks import FloatArray
from ..errors import RinscovError

if TYPE_CHECKING:
    import pint

_UREG: "pint.UnitRegistry | None" = None


def _registry() -> "pint.UnitRegistry":
    """The pint registry, built on first use."""
    global _UREG
    if _UREG is None:
        import pint
        ureg: pint.UnitRegistry = pint.UnitRegistry()
        ureg.define("gee = 9.80665 * meter / second ** 2")
        if "ppm" not in ureg:
            ureg.define("ppm = 1e-6")
        if "kn" not in ureg:
            ureg.define("@alias knot = kn")
        _UREG = ureg
    return _UREG


_G0 = 9.80665
# unit: (SI factor, (length, time, angle) powers) of the pint-free parser; the
# factors are pint's definitions (deg = pi / 180 rad, knot = 1852 m / h, ...)
_UNITS: dict[str, tuple[float, tuple[float, float, float]]] = {
    "s": (1.0, (0, 1, 0)), "ms": (1e-3, (0, 1, 0)), "min": (60.0, (0, 1, 0)), "h": (3600.0, (0, 1, 0)),
    "hr": (3600.0, (0, 1, 0)), "hour": (3600.0, (0, 1, 0)), "d": (86400.0, (0, 1, 0)), "day": (86400.0, (0, 1, 0)),
    "Hz": (1.0, (0, -1, 0)),
    "rad": (1.0, (0, 0, 1)), "mrad": (1e-3, (0, 0, 1)), "urad": (1e-6, (0, 0, 1)),
    "deg": (math.pi / 180.0, (0, 0, 1)),
    "arcsec": (math.pi / 180.0 / 3600.0, (0, 0, 1)),
    "m": (1.0, (1, 0, 0)), "mm": (1e-3, (1, 0, 0)), "cm": (1e-2, (1, 0, 0)), "km": (1e3, (1, 0, 0)),
    "kn": (1852.0 / 3600.0, (1, -1, 0)), "knot": (1852.0 / 3600.0, (1, -1, 0)),
    "gee": (_G0, (1, -2, 0)), "milligee": (_G0 * 1e-3, (1, -2, 0)), "microgee": (_G0 * 1e-6, (1, -2, 0)),
    "ppm": (1e-6, (0, 0, 0)), "%": (1e-2, (0, 0, 0)), "percent": (1e-2, (0, 0, 0)),
}
_NUMBER = re.compile(r"\s*([-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?)\s*(.*?)\s*$")
_FACTOR = re.compile(r"^\(?\s*([A-Za-z%]+)\s*\)?(?:\s*\*\*\s*(0\.5|1\.5|[123]))?$")
# kind -> (length, time, angle) powers, as KINDS states them in pint's terms
_DIMS: dict[str, tuple[float, float, float]] = {
    "time": (0, 1, 0), "angle": (0, 0, 1), "rate": (0, -1, 1), "angular_accel": (0, -2, 1),
    "arw": (0, -0.5, 1), "rrw": (0, -1.5, 1), "ratio": (0, 0, 0), "accel": (1, -2, 0), "vrw": (1, -1.5, 0),
    "arw_accel": (1, -2.5, 0), "length": (1, 0, 0), "speed": (1, -1, 0), "speed_noise": (1, -0.5, 0),
    "g_sensitivity": (-1, 1, 1), "k2": (-1, 2, 0),
}


def _quick(text: str, kind: str) -> float | None:
    """SI value of a normalised quantity string of the simple form
    ``NUMBER UNIT [/ UNIT | * UNIT]...`` (units of :data:`_UNITS`, each
    optionally ``**0.5``, ``**1.5`` or ``**1..3``) when its dimension is that of
    ``kind``; None otherwise (pint decides)."""
    m = _NUMBER.match(text)
    if m is None:
        return None
    value = float(m.group(1))
    rest = m.group(2)
    if not rest:
        return value if _DIMS[kind] == (0, 0, 0) else None
    dims = [0.0, 0.0, 0.0]
    sign = 1.0
    factor = 1.0
    for k, part in enumerate(re.split(r"(/|(?<!\*)\*(?!\*))", rest)):
        if k % 2:
            sign = -1.0 if part == "/" else 1.0
            continue
        f = _FACTOR.match(part.strip())
        if f is None or f.group(1) not in _UNITS:
            return None
        scale, d = _UNITS[f.group(1)]
        p = float(f.group(2)) if f.group(2) else 1.0
        factor = factor * scale ** (sign * p)
        for i in range(3):
            dims[i] += sign * p * d[i]
    value = value * factor          # one factor, then the number, as pint does
    if tuple(dims) != _DIMS[kind] or not math.isfinite(value):
        return None
    return value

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
    "g_sensitivity": ("[time]/[length]", 1, "a g-sensitivity (angular rate per specific force)", "0.001 deg/h/g"),
    "k2": ("[time]**2/[length]", 0, "a second-order coefficient (acceleration per acceleration squared)",
           "10 ug/g**2"),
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


def _describe(q: "pint.Quantity") -> str:
    from pint.util import to_units_container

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
    quick = _quick(text, kind)
    if quick is not None:
        return quick
    import pint
    from pint.util import to_units_container
    ureg = _registry()
    try:
        q: pint.Quantity = ureg.Quantity(text)
    except Exception as exc:   # pint raises several unrelated types (and OverflowError)
        raise UnitError(f"{where}: cannot read {value!r} as {desc} such as '{example}' ({exc})") from None
    if not isinstance(q, pint.Quantity):
        q = ureg.Quantity(q)
    try:
        base = q.to_base_units()
        got_ang = float(cast(float, dict(to_units_container(base.units)).get("radian", 0)))
        ref: pint.Quantity = ureg.Quantity(_normalise(example))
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
