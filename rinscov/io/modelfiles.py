"""Model files (TOML with units) -> the frozen dataclasses the numerics take.

One loader per kind of file, chosen by the file's top table: ``[imu]``,
``[scheme]``, ``[schedule]`` or ``[scenario]``.  Every problem is a
:class:`ModelFileError` that names the file, the key and what was expected;
unknown keys are errors, so a misspelt key never passes silently.
"""
import math
import os
from typing import Any, cast

from .. import modulation
from ..errors import RinscovError
from ..fusion import policy_names
from ..imu import ImuErrors, SensorErrors
from ..schemes import Cancellation, FusionTable, JointSchedule, Rotate, Scheme, SchemeError, Stop, from_psins_rows
from .tables import ModelFileError, at, build, check_keys, read_toml, reference, string
from .units import parse, parse_matrix, parse_vector

# ---------------------------------------------------------------- IMU sets
_GYRO_KEYS = {"bias": "rate", "arw": "arw", "scale": "ratio", "asymmetry": "ratio",
              "misalignment": "angle", "bias_instability": "rate", "correlation_time": "time",
              "rate_random_walk": "rrw", "g_sensitivity": "g_sensitivity", "bias_per_kelvin": "rate",
              "flicker": "rate", "flicker_band": "time"}
_ACCEL_KEYS = {"bias": "accel", "vrw": "vrw", "scale": "ratio", "asymmetry": "ratio",
               "misalignment": "angle", "bias_instability": "accel", "correlation_time": "time",
               "accel_random_walk": "arw_accel", "k2": "k2", "bias_per_kelvin": "accel",
               "flicker": "accel", "flicker_band": "time"}
ASYMMETRY_CONVENTIONS = ("half-difference", "full-difference")


def _sensor(table: dict[str, Any], keys: dict[str, str], white_key: str, rw_key: str, where: str,
            halve_asym: bool) -> SensorErrors:
    check_keys(table, keys, where)
    kw: dict[str, Any] = {}
    for key, kind in keys.items():
        if key not in table:
            continue
        w = f"{where}.{key}"
        if key == "misalignment":
            kw["misalignment"] = at(parse_matrix, table[key], kind, w)
        elif key == "g_sensitivity":
            v = table[key]
            if not (isinstance(v, list) and len(v) == 3 and all(isinstance(r, list) and len(r) == 3 for r in v)):
                raise ModelFileError(f"{w}: expected 3 rows of 3 (gyro x, y, z; specific force x, y, z) such as "
                                     "[[\"0.001 deg/h/g\", \"0 deg/h/g\", \"0 deg/h/g\"], ...]")
            kw["g_sensitivity"] = [[at(parse, x, kind, f"{w}[{i}][{j}]") for j, x in enumerate(r)]
                                   for i, r in enumerate(v)]
        elif key == "flicker_band":
            v = table[key]
            if not isinstance(v, list) or len(v) != 2:
                raise ModelFileError(f"{w}: expected 2 averaging times [from, to] such as [\"10 s\", \"10 h\"]")
            kw["flicker_band"] = tuple(at(parse, x, kind, f"{w}[{i}]") for i, x in enumerate(v))
        elif key == "correlation_time":
            kw["correlation_time"] = at(parse, table[key], kind, w)
            if not kw["correlation_time"] > 0:
                raise ModelFileError(f"{w}: a correlation time must be positive, got {table[key]!r}")
        else:
            name = {"asymmetry": "asym", white_key: "white", rw_key: "random_walk"}.get(key, key)
            kw[name] = at(parse_vector, table[key], kind, w)
            if name in ("white", "random_walk", "bias_instability", "flicker") and (kw[name] < 0).any():
                raise ModelFileError(f"{w}: a noise density or sigma must not be negative, got {table[key]!r}")
    if "asym" in kw and halve_asym:
        kw["asym"] = kw["asym"] / 2.0
    try:
        return SensorErrors(**kw)
    except RinscovError as exc:
        raise ModelFileError(f"{where}: {exc}") from None


def load_imu(path: str | os.PathLike[str], data: dict[str, Any] | None = None) -> ImuErrors:
    """:class:`ImuErrors` from an ``[imu]`` file.

    The file names its asymmetry convention (``asymmetry_convention =
    "half-difference"`` (the paper's, default) or ``"full-difference"``);
    rinscov stores the half-difference.

    Parameters
    ----------
    path : str or path-like
        The TOML file (also used in error messages and to resolve relative
        file names inside it).
    data : dict, optional
        Its already parsed contents (from :func:`read_toml`); read from
        ``path`` when omitted.
    """
    data = read_toml(path) if data is None else data
    check_keys(data, ("imu", "gyro", "accel"), str(path), required=("imu",))
    head = data["imu"]
    w = f"{path}: imu"
    check_keys(head, ("name", "source", "notes", "asymmetry_convention", "misalignment_signs"), w,
                required=("name",))
    conv = string(head, "asymmetry_convention", w, "half-difference")
    if conv not in ASYMMETRY_CONVENTIONS:
        raise ModelFileError(f"{w}.asymmetry_convention: expected one of {ASYMMETRY_CONVENTIONS}, got {conv!r}")
    halve = conv == "full-difference"
    gyro = _sensor(data.get("gyro", {}), _GYRO_KEYS, "arw", "rate_random_walk", f"{path}: gyro", halve)
    accel = _sensor(data.get("accel", {}), _ACCEL_KEYS, "vrw", "accel_random_walk", f"{path}: accel", halve)
    notes = "; ".join(x for x in (string(head, "source", w), string(head, "notes", w),
                                  string(head, "misalignment_signs", w),
                                  f"asymmetry given as {conv}") if x)
    return ImuErrors(name=cast(str, string(head, "name", w)), gyro=gyro, accel=accel,   # name: required
                     notes=notes)


# ----------------------------------------------------------------- schemes

_SEG_ROTATE = ("rotate", "angle", "rate", "accel", "label", "frame")
_SEG_STOP = ("stop", "label", "symbol")


def _segment(seg: object, defaults: dict[str, Any], where: str) -> Rotate | Stop:
    if not isinstance(seg, dict):
        raise ModelFileError(f"{where}: expected a table")
    if ("rotate" in seg) == ("stop" in seg):
        raise ModelFileError(f"{where}: a segment needs exactly one of 'rotate = \"z\"' or 'stop = \"60 s\"'")
    if "rotate" in seg:
        check_keys(seg, _SEG_ROTATE, where, required=("angle",))
        axis = seg["rotate"]
        if axis not in ("x", "y", "z"):
            raise ModelFileError(f"{where}.rotate: expected axis 'x', 'y' or 'z', got {axis!r}")
        rate = seg.get("rate", defaults.get("rate"))
        if rate is None:
            raise ModelFileError(f"{where}.rate: missing (give it here or in [scheme] rate)")
        accel = seg.get("accel", defaults.get("accel"))
        kw = dict(axis=axis, angle=at(parse, seg["angle"], "angle", f"{where}.angle"),
                  rate=at(parse, rate, "rate", f"{where}.rate"),
                  accel=math.inf if accel is None else at(parse, accel, "angular_accel", f"{where}.accel"),
                  label=string(seg, "label", where, ""), frame=string(seg, "frame", where))
        return build(Rotate, kw, where)
    check_keys(seg, _SEG_STOP, where)
    dur = seg["stop"]
    if dur == "derive":
        sym = string(seg, "symbol", where)
        if not sym:
            raise ModelFileError(f"{where}: stop = \"derive\" needs a symbol = \"...\" naming the dwell")
        return Stop(math.nan, label=string(seg, "label", where, ""), symbol=sym)
    d = at(parse, dur, "time", f"{where}.stop")
    if not d > 0:
        raise ModelFileError(f"{where}.stop: a dwell must be positive, got {dur!r}")
    return Stop(d, label=string(seg, "label", where, ""), symbol=string(seg, "symbol", where))


_PHYSICAL_TOLERANCES = {"drift_tolerance": "rate", "accel_tolerance": "accel", "position_tolerance": "length"}


def _cancellation(table: dict[str, Any], where: str) -> Cancellation:
    check_keys(table, ("rest", "coupling", "tolerance") + tuple(_PHYSICAL_TOLERANCES), where)
    for key in ("rest", "coupling"):
        v = table.get(key, [])
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            raise ModelFileError(f"{where}.{key}: expected a list of term names")
        for term in v:
            try:
                modulation.parse_claim(term)
            except RinscovError as exc:
                raise ModelFileError(f"{where}.{key}: {exc}") from None
    tol = table.get("tolerance", 1e-9)
    if not isinstance(tol, (int, float)) or isinstance(tol, bool) or not tol > 0:
        raise ModelFileError(f"{where}.tolerance: expected a positive number, got {tol!r}")
    phys: dict[str, float] = {}
    for key, kind in _PHYSICAL_TOLERANCES.items():
        if key in table:
            v = at(parse, table[key], kind, f"{where}.{key}")
            if not v > 0:
                raise ModelFileError(f"{where}.{key}: expected a positive quantity, got {table[key]!r}")
            phys[key] = v
    return Cancellation(rest=tuple(table.get("rest", [])), coupling=tuple(table.get("coupling", [])),
                        tolerance=float(tol), **phys)


def load_scheme(path: str | os.PathLike[str], data: dict[str, Any] | None = None) -> Scheme:
    """:class:`Scheme` from a ``[scheme]`` file, with derived dwells solved.

    Segments come from ``[[segment]]`` tables or from a PSINS row table
    ``[scheme] psins_rows = [[axis, angle_deg, rotation_s, dwell_s], ...]``.

    Parameters
    ----------
    path : str or path-like
        The TOML file (also used in error messages and to resolve relative
        file names inside it).
    data : dict, optional
        Its already parsed contents (from :func:`read_toml`); read from
        ``path`` when omitted.
    """
    data = read_toml(path) if data is None else data
    check_keys(data, ("scheme", "segment", "cancels", "derive"), str(path), required=("scheme",))
    head = data["scheme"]
    w = f"{path}: scheme"
    check_keys(head, ("name", "description", "axes_frame", "closed", "rate", "accel", "psins_rows"),
                w, required=("name",))
    closed = head.get("closed", True)
    if not isinstance(closed, bool):
        raise ModelFileError(f"{w}.closed: expected true or false, got {closed!r}")
    cancels = _cancellation(data.get("cancels", {}), f"{path}: cancels")
    common: dict[str, Any] = dict(name=string(head, "name", w), axes_frame=string(head, "axes_frame", w, "p"),
                                  closed=closed, cancels=cancels, description=string(head, "description", w, ""))
    if "psins_rows" in head:
        if "segment" in data:
            raise ModelFileError(f"{w}: give either psins_rows or [[segment]] tables, not both")
        try:
            scheme = from_psins_rows(head["psins_rows"], **common)
        except RinscovError as exc:
            raise ModelFileError(f"{w}.psins_rows: {exc}") from None
    else:
        segs = data.get("segment")
        if not isinstance(segs, list) or not segs:
            raise ModelFileError(f"{path}: expected one or more [[segment]] tables")
        defaults = {k: head[k] for k in ("rate", "accel") if k in head}
        segments = tuple(_segment(s, defaults, f"{path}: segment[{i + 1}]") for i, s in enumerate(segs))
        scheme = build(Scheme, dict(segments=segments, **common), str(path))
    if scheme.symbols:
        der = data.get("derive")
        if der is None:
            raise ModelFileError(f"{path}: dwells {', '.join(scheme.symbols)} are to be derived but "
                                 "there is no [derive] table saying what they null")
        check_keys(der, ("null",), f"{path}: derive", required=("null",))
        null = der["null"]
        if not isinstance(null, list) or not all(isinstance(x, str) for x in null):
            raise ModelFileError(f"{path}: derive.null: expected a list of bias term names")
        try:
            values = modulation.derive_dwells(scheme, null)
        except RinscovError as exc:
            raise ModelFileError(f"{path}: derive: {exc}") from None
        scheme = scheme.with_dwells(values)
    return scheme


def load_schedule(path: str | os.PathLike[str], data: dict[str, Any] | None = None) -> JointSchedule:
    """:class:`JointSchedule` from a ``[schedule]`` file.

    Member schemes are loaded from the files each ``[[member]]`` names,
    relative to ``path``.

    Parameters
    ----------
    path : str or path-like
        The TOML file (also used in error messages and to resolve relative
        file names inside it).
    data : dict, optional
        Its already parsed contents (from :func:`read_toml`); read from
        ``path`` when omitted.
    """
    data = read_toml(path) if data is None else data
    check_keys(data, ("schedule", "member", "table", "cancels"), str(path), required=("schedule", "member"))
    head = data["schedule"]
    w = f"{path}: schedule"
    check_keys(head, ("name", "description"), w, required=("name",))
    imus = data["member"]
    if not isinstance(imus, list) or len(imus) < 2:
        raise ModelFileError(f"{path}: expected two or more [[member]] tables (one per IMU)")
    schemes, lags = [], []
    for i, entry in enumerate(imus):
        wi = f"{path}: member[{i + 1}]"
        check_keys(entry, ("scheme", "lag"), wi, required=("scheme",))
        schemes.append(load_scheme(*reference(path, entry["scheme"], f"{wi}.scheme", "scheme")))
        lags.append(at(parse, entry.get("lag", "0 s"), "time", f"{wi}.lag"))
    canc = data.get("cancels", {})
    if not isinstance(canc, dict):
        raise ModelFileError(f"{path}: cancels: expected a table [cancels], got {canc!r:.40}")
    canc = dict(canc)
    policies = canc.pop("policies", ["paper"])
    if not isinstance(policies, list) or not all(isinstance(x, str) for x in policies):
        raise ModelFileError(f"{path}: cancels.policies: expected a list of policy names")
    cancels = _cancellation(canc, f"{path}: cancels")
    tables = []
    table_list = data.get("table", [])
    if not isinstance(table_list, list):
        raise ModelFileError(f"{path}: table: expected [[table]] tables, got {table_list!r:.40}")
    for i, t in enumerate(table_list):
        wt = f"{path}: table[{i + 1}]"
        check_keys(t, ("name", "description", "rows"), wt, required=("name", "rows"))
        if not isinstance(t["rows"], list) or not t["rows"]:
            raise ModelFileError(f"{wt}.rows: expected a list of [imu_number, \"start\", \"end\"] rows, "
                                 f"got {t['rows']!r:.40}")
        rows = []
        for j, r in enumerate(t["rows"]):
            wr = f"{wt}.rows[{j + 1}]"
            if not isinstance(r, list) or len(r) != 3 or not isinstance(r[0], int) or isinstance(r[0], bool):
                raise ModelFileError(f"{wr}: expected [imu_number, \"start\", \"end\"], got {r!r:.60}")
            if not 1 <= r[0] <= len(schemes):
                raise ModelFileError(f"{wr}: IMU number {r[0]} outside 1..{len(schemes)}")
            t0, t1 = at(parse, r[1], "time", f"{wr}[2]"), at(parse, r[2], "time", f"{wr}[3]")
            if not t1 > t0:
                raise ModelFileError(f"{wr}: the end {r[2]!r} must come after the start {r[1]!r}")
            rows.append((r[0] - 1, t0, t1))
        tables.append(FusionTable(name=cast(str, string(t, "name", wt)), rows=tuple(rows),     # name: required
                                  description=string(t, "description", wt, "")))
    try:
        schedule = JointSchedule(name=cast(str, string(head, "name", w)), schemes=tuple(schemes),  # name: required
                                 lags=tuple(lags), tables=tuple(tables),
                                 description=string(head, "description", w, ""),
                                 cancels=cancels, cancels_policies=tuple(policies))
    except SchemeError as exc:
        raise ModelFileError(f"{path}: {exc}") from None
    known = policy_names(schedule)
    for name in policies:
        if name not in known:
            raise ModelFileError(f"{path}: cancels.policies: unknown fusion policy {name!r}; "
                                 f"this schedule accepts {', '.join(known)}")
    return schedule
