"""Velocity-aid files (``[log]`` TOML with units) -> :class:`rinscov.aids.VelocityLog`.

Layout (every quantity a string with its unit; unknown keys are errors)::

    [log]
    name = "em-log"
    description = "..."
    measures = "water"            # or "ground" (bottom-track DVL): required
    scale = "0.5 %"               # scale-factor error: %, ppm or a plain number
    misalignment = ["0 deg", "0 deg", "0.2 deg"]   # body -> log rotation; or one string for all three
    bias = ["0 m/s", "0.05 kn", "0 m/s"]           # constant velocity error in the log frame
    current_sigma = "0.5 kn"      # sea current, 1-sigma per horizontal axis (water only)
    current_time = "3 h"          # its correlation time (water only)
    noise = "0.05 m/s/sqrt(Hz)"   # white-noise density per log axis; or a list of 3

Vectors are (x, y, z) of the log frame, which is the body frame (x right,
y forward, z up) turned by the small ``misalignment``.  Omitted errors are
zero (``current_time`` defaults to 1 h, unused while ``current_sigma`` is
zero).  A ground-relative log sees no current, so it takes no
``current_sigma`` or ``current_time``.  The model itself, and what the
navigation does with the reading, are in :mod:`rinscov.aids`.
"""
import os
from typing import Any, cast

import numpy as np

from ..aids import MEASURES, VelocityLog
from .tables import ModelFileError, at, build, check_keys, expect_kind, read_toml, string
from .units import parse, parse_vector

_VECTORS = {"misalignment": "angle", "bias": "speed", "noise": "speed_noise"}
_SCALARS = {"scale": "ratio", "current_sigma": "speed", "current_time": "time"}
_HEAD = ("name", "description", "measures", *_SCALARS, *_VECTORS)


def load_log(path: str | os.PathLike[str], data: dict[str, Any] | None = None) -> VelocityLog:
    """:class:`~rinscov.aids.VelocityLog` from a ``[log]`` file (EM log or DVL).

    Parameters
    ----------
    path : str or path-like
        The TOML file (also used in error messages).
    data : dict, optional
        Its already parsed contents (from :func:`read_toml`); read from
        ``path`` when omitted.
    """
    data = read_toml(path) if data is None else data
    expect_kind(data, path, "log")
    check_keys(data, ("log",), str(path), required=("log",))
    head = data["log"]
    w = f"{path}: log"
    check_keys(head, _HEAD, w, required=("name", "measures"))
    measures = cast(str, string(head, "measures", w))       # required
    if measures not in MEASURES:
        raise ModelFileError(f"{w}.measures: expected one of {', '.join(repr(m) for m in MEASURES)} (what the "
                             f"velocity is relative to), got {measures!r}")
    if measures == "ground":
        extra = [k for k in ("current_sigma", "current_time") if k in head]
        if extra:
            raise ModelFileError(f"{w}.{extra[0]}: a ground-relative log (measures = \"ground\") sees no sea "
                                 "current; drop the current_* keys or use measures = \"water\"")
    kw: dict[str, Any] = dict(name=string(head, "name", w), measures=measures,
                              description=string(head, "description", w, ""))
    for key, kind in _SCALARS.items():
        if key in head:
            kw[key] = at(parse, head[key], kind, f"{w}.{key}")
    for key, kind in _VECTORS.items():
        if key in head:
            kw[key] = at(parse_vector, head[key], kind, f"{w}.{key}")
    if "current_time" in kw and not kw["current_time"] > 0:
        raise ModelFileError(f"{w}.current_time: a correlation time must be positive, got {head['current_time']!r}")
    for key in ("current_sigma", "noise"):
        if key in kw and np.any(np.asarray(kw[key]) < 0):
            raise ModelFileError(f"{w}.{key}: a noise density or sigma must not be negative, got {head[key]!r}")
    return build(VelocityLog, kw, w)
