"""How the printed tables show numbers: round-off as 0, headers in words
with units (docs/cli.md).

Round-off rule (printed text and Markdown tables only; CSV, JSON, NetCDF
and MAT files keep every value as computed):

* a value is printed as 0 when its magnitude is at most :data:`ROUND_OFF`
  (1e-10) times its scale, the largest magnitude of the same quantity in
  the same table (a column, or one time's block of a budget; for a column
  whose rows differ in unit, the rows of the same unit), or a scale the
  quantity has by definition (the cycle time for a bias integral in s, 1
  for a fraction of a unit bias, the dwell for a difference of dwells);
* navigation errors are also printed as 0 below an absolute floor,
  :data:`FLOORS` (1e-9 m, 1e-12 m/s, 1e-12 rad), so that a column that is
  round-off throughout (no error source reaches it) shows 0 too.

Double-precision round-off is about 1e-16 of the numbers that were added;
1e-10 leaves six orders of magnitude for its growth through a propagation
and is far below what a four-significant-digit table shows next to the
column's largest value.
"""
import re
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from .checks import FloatArray
from .earth import ARCSEC, NMI

ROUND_OFF = 1e-10
"""Relative round-off level: values at most this times their scale print as 0."""

FLOORS = {"m": 1e-9, "m/s": 1e-12, "rad": 1e-12}
"""Absolute round-off floors of navigation errors, SI (position, velocity, attitude)."""

_UNIT_FLOORS = {"m": FLOORS["m"], "n mile": FLOORS["m"] / NMI, "m/s": FLOORS["m/s"], "rad": FLOORS["rad"],
                "arcsec": FLOORS["rad"] / ARCSEC}


def unit_floor(unit: str) -> float:
    """The absolute round-off floor of a navigation error printed in ``unit``
    (``m``, ``n mile``, ``m/s``, ``rad``, ``arcsec``); 0 for any other unit.

    Parameters
    ----------
    unit : str
        The printed unit.
    """
    return _UNIT_FLOORS.get(unit, 0.0)


def round_off(values: ArrayLike, scale: float | None = None, floor: float = 0.0) -> FloatArray:
    """``values`` with round-off set to 0 (and -0.0 made 0.0), for printing.

    Parameters
    ----------
    values : array
        Values of one quantity, in the printed unit.
    scale : float or None
        Their natural scale (None: the largest finite magnitude among
        ``values``); a value with ``|v| <= ROUND_OFF * scale`` becomes 0.
    floor : float
        Absolute floor in the printed unit (:func:`unit_floor`): a value with
        ``|v| <= floor`` becomes 0 as well.
    """
    v = np.array(values, dtype=float)
    if scale is None:
        finite = np.abs(v[np.isfinite(v)])
        scale = float(finite.max()) if finite.size else 0.0
    limit = max(float(floor), ROUND_OFF * abs(float(scale)))
    out = np.where(np.abs(v) <= limit, 0.0, v) + 0.0          # + 0.0: -0.0 -> 0.0
    return np.asarray(out, dtype=float)


def round_value(value: float, scale: float, floor: float = 0.0) -> float:
    """One value with the rule of :func:`round_off`.

    Parameters
    ----------
    value : float
        The value, in the printed unit.
    scale : float
        Its natural scale.
    floor : float
        Absolute floor in the printed unit.
    """
    return float(round_off([value], scale, floor)[0])


def duration_text(seconds: float) -> str:
    """A duration in the unit a reader expects: ``"6 h"``, ``"10 min"``,
    ``"30 s"`` (four significant digits).

    Parameters
    ----------
    seconds : float, s
    """
    a = abs(seconds)
    if a >= 3600.0:
        return f"{seconds / 3600.0:.4g} h"
    if a >= 60.0:
        return f"{seconds / 60.0:.4g} min"
    return f"{seconds:.4g} s"


def _words(text: str) -> list[str]:
    """The words of a header; a unit in brackets (``[n mile]``) is one word."""
    return re.findall(r"\[[^\]]*\]|[^\s\[]+", text)


def _wrap(text: str, width: int) -> list[str]:
    """``text`` in lines of at most ``width`` characters, broken at spaces
    outside brackets (a word longer than ``width`` keeps its own line)."""
    lines: list[str] = []
    for word in _words(text):
        if lines and len(lines[-1]) + 1 + len(word) <= width:
            lines[-1] += " " + word
        else:
            lines.append(word)
    return lines or [""]


def text_table(headers: Sequence[str], rows: Sequence[Sequence[str]], left: int = 1, indent: str = "",
               width: int = 14, gap: int = 2, rule: bool = True) -> list[str]:
    """The lines of a terminal table whose headers are words with units.

    Parameters
    ----------
    headers : sequence of str
        One header per column (e.g. ``"east position error [m]"``), wrapped at
        spaces onto as many lines as needed, aligned at the bottom; a
        newline starts a line (kept as written when it fits the column).
    rows : sequence of sequences of str
        The formatted cells.
    left : int
        How many leading columns are left-aligned (names); the others are
        right-aligned (numbers).
    indent : str
        Put in front of every line.
    width : int
        Width a header is wrapped to when its cells are narrower.
    gap : int
        Spaces between columns.
    rule : bool
        Whether a line of dashes separates the headers from the rows.
    """
    n = len(headers)
    widths = []
    for i, h in enumerate(headers):
        cells = max((len(r[i]) for r in rows), default=0)
        longest_word = max((len(w) for w in _words(h)), default=0)
        longest_line = max(len(part) for part in h.split("\n"))
        widths.append(max(cells, longest_word, min(longest_line, width)))
    wrapped = [[ln for part in h.split("\n") for ln in (_wrap(part, widths[i]) if len(part) > widths[i]
                                                         else [part])] for i, h in enumerate(headers)]
    depth = max(len(w) for w in wrapped)
    wrapped = [[""] * (depth - len(w)) + w for w in wrapped]
    sep = " " * gap

    def line(cells: Sequence[str]) -> str:
        return (indent + sep.join(c.ljust(widths[i]) if i < left else c.rjust(widths[i])
                                  for i, c in enumerate(cells))).rstrip()
    out = [line([wrapped[i][k] for i in range(n)]) for k in range(depth)]
    if rule:
        out.append(indent + sep.join("-" * w for w in widths))
    out += [line(r) for r in rows]
    return out
