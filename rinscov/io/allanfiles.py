"""Allan data files in, IMU model files out (``rinscov imu from-allan``).

A data file is CSV (``#`` starts a comment line), its first row the column
names with units in brackets:

* an Allan deviation table: ``tau [s]`` first, then the deviation of each
  axis, ``gyro_x [deg/h], gyro_y [deg/h], gyro_z [deg/h]`` and / or
  ``accel_x [ug], ...`` (the deviation has the unit of the signal: a rate
  for a gyro, an acceleration for an accelerometer);
* raw samples of the sensors' output (no ``tau`` column), at a sample rate
  given on the command line.

A triad needs its three axes.  A unit of the wrong kind (``deg/sqrt(h)``
for a gyro column: that is an angle random walk, not a rate) is an error
naming the file and the column, as is anything the fit refuses
(:func:`rinscov.allan.check_curve`).
"""
import csv
import math
import os
import re
from dataclasses import dataclass

import numpy as np

from ..allan import AllanError, AllanFit, allan_deviation, check_curve, fit
from ..checks import FloatArray
from ..errors import RinscovError
from .units import parse

KINDS = {"gyro": "rate", "accel": "accel"}
HEADER = re.compile(r"^\s*([A-Za-z_]+)\s*\[(.+)\]\s*$")
AXES = ("x", "y", "z")


class AllanFileError(RinscovError):
    """An Allan data file that cannot be read; the message names file and column."""


@dataclass(frozen=True)
class AllanData:
    """The curves of one file, SI: per triad ("gyro", "accel") ``tau`` (n,)
    s, ``adev`` (n, 3) rad/s or m/s^2, ``clusters`` (n,) or None; ``source``
    describes the data."""
    path: str
    curves: dict[str, tuple[FloatArray, FloatArray, FloatArray | None]]
    source: str


def _columns(path: str, header: list[str]) -> list[tuple[str, float]]:
    cols = []
    for j, h in enumerate(header):
        m = HEADER.match(h)
        if m is None:
            raise AllanFileError(f"{path}: column {j + 1} {h.strip()!r}: expected a name and a unit in brackets, "
                                 "such as 'tau [s]', 'gyro_x [deg/h]' or 'accel_z [ug]'")
        name, unit = m.group(1), m.group(2).strip()
        if name == "tau":
            factor = parse(f"1 {unit}", "time", f"{path}: column tau")
        else:
            sensor = name.split("_")[0]
            if sensor not in KINDS or name not in (f"{sensor}_{a}" for a in AXES):
                raise AllanFileError(f"{path}: column {name!r}: expected tau, gyro_x/y/z or accel_x/y/z")
            factor = parse(f"1 {unit}", KINDS[sensor], f"{path}: column {name}")
        cols.append((name, factor))
    return cols


def read(path: str | os.PathLike[str], rate: float | None = None) -> AllanData:
    """Read an Allan table or raw samples (``rate`` Hz needed for samples)."""
    p = os.fspath(path)
    try:
        with open(p, newline="", encoding="utf-8") as f:
            rows = [r for r in csv.reader(ln for ln in f if ln.strip() and not ln.lstrip().startswith("#"))]
    except (OSError, UnicodeDecodeError) as exc:
        raise AllanFileError(f"{p}: cannot be read ({exc})") from None
    if len(rows) < 2:
        raise AllanFileError(f"{p}: expected a header row and data rows, found {len(rows)} row(s)")
    cols = _columns(p, rows[0])
    names = [c[0] for c in cols]
    if len(set(names)) != len(names):
        raise AllanFileError(f"{p}: a column appears twice in {names}")
    try:
        data = np.array([[float(v) for v in r] for r in rows[1:]], dtype=float)
    except ValueError as exc:
        raise AllanFileError(f"{p}: a value is not a number ({exc})") from None
    if data.ndim != 2 or data.shape[1] != len(cols):
        raise AllanFileError(f"{p}: every row needs {len(cols)} values")
    bad = np.argwhere(~np.isfinite(data))
    if len(bad):
        i, j = bad[0]
        raise AllanFileError(f"{p}: row {i + 2}, column {names[j]!r}: NaN or infinite value")
    data = data * np.array([c[1] for c in cols])
    table = names[0] == "tau"
    if table and rate is not None:
        raise AllanFileError(f"{p}: an Allan deviation table (tau column) takes no --rate")
    if not table and rate is None:
        raise AllanFileError(f"{p}: raw samples (no tau column) need their sample rate: give --rate HZ")
    if "tau" in names[1:]:
        raise AllanFileError(f"{p}: tau must be the first column")
    curves: dict[str, tuple[FloatArray, FloatArray, FloatArray | None]] = {}
    for sensor in KINDS:
        have = [f"{sensor}_{a}" for a in AXES if f"{sensor}_{a}" in names]
        if not have:
            continue
        if len(have) != 3:
            raise AllanFileError(f"{p}: the {sensor} triad needs its three axes, {sensor}_x, {sensor}_y and "
                                 f"{sensor}_z; found {', '.join(have)}")
        cols3 = data[:, [names.index(f"{sensor}_{a}") for a in AXES]]
        try:
            if table:
                t, d = check_curve(data[:, 0], cols3)
                # from one record the independent clusters go as 1 / tau (the weights are relative)
                curves[sensor] = (t, d, t[-1] / t)
            else:
                out = [allan_deviation(cols3[:, k], _rate(rate)) for k in range(3)]
                curves[sensor] = (out[0][0], np.stack([o[1] for o in out], axis=1), out[0][2])
        except AllanError as exc:
            raise AllanFileError(f"{p}: {sensor}: {exc.message}") from None
    if not curves:
        raise AllanFileError(f"{p}: no gyro_x/y/z or accel_x/y/z column")
    n = len(data)
    src = (f"{n} Allan deviation points, tau {data[0, 0]:g} to {data[-1, 0]:g} s" if table
           else f"{n} samples at {rate:g} Hz ({n / _rate(rate):g} s)")
    return AllanData(p, curves, src)


def _rate(rate: float | None) -> float:
    """The sample rate as a positive float, Hz, or an error."""
    if rate is None or not (rate > 0 and math.isfinite(rate)):
        raise AllanFileError(f"the sample rate must be a positive number of Hz, got {rate!r}")
    return float(rate)


def fit_all(data: AllanData) -> dict[str, AllanFit]:
    """The fit of every triad of ``data`` (:func:`rinscov.allan.fit`)."""
    out = {}
    for sensor, (t, d, nc) in data.curves.items():
        try:
            out[sensor] = fit(t, d, nc)
        except AllanError as exc:
            raise AllanFileError(f"{data.path}: {sensor}: {exc.message}") from None
    return out


# unit strings of the written file and their SI factors
_OUT = {"gyro": {"white": ("arw", "deg/sqrt(h)", "arw"), "gm": ("bias_instability", "deg/h", "rate"),
                 "rw": ("rate_random_walk", "deg/h/sqrt(h)", "rrw")},
        "accel": {"white": ("vrw", "ug/sqrt(Hz)", "vrw"), "gm": ("bias_instability", "ug", "accel"),
                  "rw": ("accel_random_walk", "ug/sqrt(h)", "arw_accel")}}


def _vec(values: FloatArray, unit: str, kind: str) -> str:
    f = parse(f"1 {unit}", kind)
    return "[" + ", ".join(f'"{v / f:.4g} {unit}"' for v in values) + "]"


def model_text(data: AllanData, fits: dict[str, AllanFit], name: str) -> str:
    """The IMU model file (TOML) of the fits: the noise terms with units,
    the constant terms left at zero (an Allan curve does not give them)."""
    lines = [f"# Noise parameters fitted by 'rinscov imu from-allan' to {os.path.basename(data.path)}",
             f"# ({data.source}): white noise + first-order Gauss-Markov bias + bias random walk per axis,",
             "# one correlation time per triad (rinscov.allan).  The constant errors (bias, scale factor,",
             "# misalignment) are not in an Allan curve: add them.",
             "[imu]", f'name = "{name}"', f'source = "Allan fit of {os.path.basename(data.path)}"', ""]
    for sensor, f in fits.items():
        o = _OUT[sensor]
        floor_unit, floor_kind = ("deg/h", "rate") if sensor == "gyro" else ("ug", "accel")
        lines += [f"[{sensor}]",
                  f"# data sheet bias instability (min ADEV / 0.664): {_vec(f.flicker_floor, floor_unit, floor_kind)}"
                  f"; fit RMS error {100 * (math.exp(f.rms_log_error) - 1):.1f} % in ADEV",
                  f"{o['white'][0]} = {_vec(f.white, o['white'][1], o['white'][2])}",
                  f"{o['gm'][0]} = {_vec(f.gm_sigma, o['gm'][1], o['gm'][2])}",
                  f'correlation_time = "{f.gm_time:.4g} s"',
                  f"{o['rw'][0]} = {_vec(f.random_walk, o['rw'][1], o['rw'][2])}", ""]
    return "\n".join(lines)


__all__ = ["AllanData", "AllanFileError", "fit_all", "model_text", "read"]
