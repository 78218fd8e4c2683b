"""Names of the modulated error terms, their body components and the input
modes (:mod:`rinscov.modulation`), and the parsing of claims such as
``"gyro_bias_x@horizontal"``.
"""
from dataclasses import dataclass

from ..errors import RinscovError
from ..imu import PARAMETERS

TERMS = tuple(f"{s}_{p}" for s in ("gyro", "accel") for p in PARAMETERS)
COMPONENTS = {"all": (0, 1, 2), "horizontal": (0, 1), "vertical": (2,)}
MODES = ("rest", "earth", "coupling")
SENSORS = ("gyro", "accel")


class ModulationError(RinscovError):
    """A modulation integral asked of terms, modes or places that do not exist."""


def parse_claim(text: str) -> tuple[str, tuple[int, ...]]:
    """``"gyro_bias_x@horizontal"`` -> ``("gyro_bias_x", (0, 1))``.

    Parameters
    ----------
    text : str
        ``term`` or ``term@components``: a name from :data:`TERMS` and one of
        the selectors of :data:`COMPONENTS` (default ``all``).

    Returns
    -------
    (term, tuple of component indices)
    """
    term, _, comp = text.partition("@")
    comp = comp or "all"
    if term not in TERMS:
        raise ModulationError(f"unknown error term {term!r}; terms are {', '.join(TERMS)}")
    if comp not in COMPONENTS:
        raise ModulationError(f"unknown component selector {comp!r} in {text!r}; use "
                         f"{', '.join('@' + c for c in COMPONENTS)}")
    return term, COMPONENTS[comp]


@dataclass(frozen=True)
class Term:
    """A parsed term name: ``sensor`` ("gyro"/"accel"), ``kind``
    ("bias"/"scale"/"asym"/"mis"), sensor ``axis`` i and ``input`` axis j
    (``None`` for a bias)."""
    name: str
    sensor: str
    kind: str
    axis: int
    input: int | None


def term_info(name: str) -> Term:
    """:class:`Term` of a term name; unknown names raise ``ValueError``."""
    if name not in TERMS:
        raise ModulationError(f"unknown error term {name!r}; terms are {', '.join(TERMS)}")
    sensor, kind, ax = name.split("_")
    i = "xyz".index(ax[0])
    if kind == "bias":
        j = None
    elif kind == "mis":
        j = "xyz".index(ax[1])
    else:
        j = i
    return Term(name, sensor, kind, i, j)
