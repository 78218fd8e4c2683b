"""The paper preset: the report that reproduces and explains Zha et al.

``build("paper")`` computes (or takes from the cache) every number of the
report, renders the figures and writes ``reports/paper/index.html``,
``report.md`` and ``tables/*.csv|json``.  The cache key is a hash of the
package source and of every model file, so any change to code or data
recomputes; an unchanged input reuses the results and the figures.

The cache is data only.  :func:`compute` returns some MB of float arrays
(linear and truth error curves, budgets) beside small tables and texts: too
much for JSON text alone, so the results go to two files,
``cache/results-KEY.npz`` (every array and numpy scalar, read with
``allow_pickle=False``) and ``cache/results-KEY.json`` (the structure, with
the sha256 of the ``.npz``).  In the JSON every dict, tuple, non-finite
float, array reference and :class:`~rinscov.linear.budget.BudgetResult` is a
tagged node; loading builds only those types (no class or function is looked
up by a name read from the file), so it never runs code.  A cache that is
missing, truncated, unreadable, of another format version or of another key
is ignored: the results are recomputed and the cache rewritten.

``manifest.json`` records the key and the sha256 of every file the report
writes (index.html, report.md, figures, tables, and the two cache files).  A
run with an unchanged key returns at once when every listed file exists with
its recorded hash; otherwise it renders the whole report again from the
cached results (recomputing them only when the cache is unusable) and
writes a new manifest.  Every file is written with
:func:`rinscov.atomic.write_atomic`.
"""
import dataclasses
import hashlib
import io
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, TextIO, cast

import numpy as np
from numpy.typing import NDArray

from .. import __version__, earth
from ..checks import FloatArray
from ..errors import RinscovError
from ..io import builtin, load
from .document import Figure, Pre, Section, Table, write_atomic, write_report

if TYPE_CHECKING:
    from matplotlib.figure import Figure as MplFigure

    from ..imu import ImuErrors
    from ..linear.budget import BudgetResult
    from ..scenario import Scenario
    from ..schemes import JointSchedule, Scheme
    from .figures import Curve
    from .ship import TruthRuns as ShipRuns
    from .ship import TruthTask

PACKAGE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODELS = str(builtin.models_dir())
HOUR = 3600.0
PAPER_HEADLINE = {"single": 2.3, "joint": 0.7}
TRUTH_RATE_HZ = 100.0    # IMU sample rate of the report's truth runs

# the scenarios of the paper (sections 2.2 and 4.1), as files: one table (rinscov.io.builtin)
SCENARIOS = {k: f for k, (_, _, f) in builtin.PAPER_SCENARIOS.items()}
LABELS = {k: label for k, (_, label, _) in builtin.PAPER_SCENARIOS.items()}


class _Stages:
    """Progress over the report's stages (tqdm on stderr, only when stderr
    is a terminal: a redirected stderr gets no bar redraws)."""

    def __init__(self, names: Sequence[str], enabled: bool) -> None:
        self.bar = None
        if enabled and _is_terminal(sys.stderr):
            from tqdm import tqdm
            self.bar = tqdm(total=len(names), desc="report", unit="stage", file=sys.stderr, leave=False)

    def step(self, name: str) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(name)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _is_terminal(stream: TextIO | None) -> bool:
    """Whether ``stream`` is a terminal (False for files, pipes, closed or replaced streams)."""
    if stream is None:
        return False
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def _scenario_path(key: str) -> str:
    return os.path.join(MODELS, "scenarios", SCENARIOS[key])


def cache_key(extra: object = ()) -> str:
    """sha256 of the package source, every built-in model file and ``extra``."""
    h = hashlib.sha256()
    for dirpath, _, files in sorted(os.walk(PACKAGE)):   # the built-in models are inside the package
        if "__pycache__" in dirpath:
            continue
        for f in sorted(files):
            if f.endswith((".py", ".toml")):
                p = os.path.join(dirpath, f)
                h.update(os.path.relpath(p, PACKAGE).encode())
                with open(p, "rb") as fh:
                    h.update(fh.read())
    h.update(repr(extra).encode())
    return h.hexdigest()[:16]


# ------------------------------------------------------------------- cache
CACHE_FORMAT, CACHE_VERSION = "rinscov-report-cache", 1
MANIFEST_FORMAT, MANIFEST_VERSION = "rinscov-report-manifest", 2
RESULT_KEYS = frozenset(("version", "created", "stage_seconds", "equations", "quadrature", "numeric_checks",
                         "linear", "budgets", "reproduction", "sensitivity", "truth", "linear_at_truth",
                         "monte_carlo", "beyond", "ship", "aided", "tolerances", "settings",
                         "compute_seconds"))


def _cache_types() -> dict[str, type[Any]]:
    """The classes, besides plain data and numpy arrays, that a cache holds."""
    from ..linear.budget import BudgetResult
    return {"BudgetResult": BudgetResult}


def _encode(obj: Any, arrays: dict[str, NDArray[Any]], types: Mapping[str, type[Any]]) -> object:
    """A JSON tree of ``obj``; its arrays and numpy scalars go into ``arrays``."""
    t = type(obj)
    if obj is None or t in (bool, int, str):
        return obj
    if t is float:
        return obj if math.isfinite(obj) else {"t": "float", "v": repr(obj)}
    if t is list:
        return [_encode(v, arrays, types) for v in obj]
    if t is tuple:
        return {"t": "tuple", "items": [_encode(v, arrays, types) for v in obj]}
    if t is dict:
        return {"t": "dict", "items": [[_encode(k, arrays, types), _encode(v, arrays, types)]
                                       for k, v in obj.items()]}
    if t is np.ndarray or isinstance(obj, np.generic):
        if obj.dtype.hasobject:
            raise TypeError(f"cannot cache an array of Python objects (dtype {obj.dtype})")
        ref = f"a{len(arrays)}"
        arrays[ref] = np.asarray(obj)
        return {"t": "array" if t is np.ndarray else "scalar", "ref": ref}
    for name, cls in types.items():
        if t is cls:
            return {"t": "object", "class": name,
                    "fields": [[f.name, _encode(getattr(obj, f.name), arrays, types)]
                               for f in dataclasses.fields(cls)]}
    raise TypeError(f"cannot cache a {t.__module__}.{t.__qualname__}")


def _decode(node: Any, arrays: Mapping[str, NDArray[Any]], types: Mapping[str, type[Any]]) -> object:
    """Inverse of :func:`_encode`; raises on anything it did not write."""
    t = type(node)
    if node is None or t in (bool, int, float, str):
        return node
    if t is list:
        return [_decode(v, arrays, types) for v in node]
    if t is not dict:
        raise ValueError(f"unexpected {t.__name__} in the cache")
    tag = node["t"]
    if tag == "float" and node["v"] in ("nan", "inf", "-inf"):
        return float(node["v"])
    if tag == "tuple":
        return tuple(_decode(v, arrays, types) for v in node["items"])
    if tag == "dict":
        return {_decode(k, arrays, types): _decode(v, arrays, types) for k, v in node["items"]}
    if tag == "array":
        return arrays[node["ref"]]
    if tag == "scalar":
        a = arrays[node["ref"]]
        if a.ndim != 0:
            raise ValueError("a cached scalar that is not 0-d")
        return a[()]
    if tag == "object":
        cls = types[node["class"]]
        values = {name: _decode(v, arrays, types) for name, v in node["fields"]}
        if set(values) != {f.name for f in dataclasses.fields(cls)}:
            raise ValueError(f"cached {node['class']} with other fields")
        return cls(**values)
    raise ValueError(f"unknown node {tag!r} in the cache")


def cache_files(cache_dir: str, key: str) -> tuple[str, str]:
    """``(json, npz)`` paths of the cache of ``key`` in ``cache_dir``."""
    base = os.path.join(cache_dir, f"results-{key}")
    return base + ".json", base + ".npz"


def save_cache(cache_dir: str, key: str, res: dict[str, Any]) -> tuple[str, str]:
    """Write the results ``res`` under ``key`` (arrays first, then the JSON
    that names their hash); removes the cache files of other keys and of
    older formats.  Returns the two paths."""
    arrays: dict[str, NDArray[Any]] = {}
    tree = _encode(res, arrays, _cache_types())
    buf = io.BytesIO()
    np.savez(buf, allow_pickle=False, **arrays)
    raw = buf.getvalue()
    js, npz = cache_files(cache_dir, key)
    os.makedirs(cache_dir, exist_ok=True)
    write_atomic(npz, raw)
    write_atomic(js, json.dumps({"format": CACHE_FORMAT, "version": CACHE_VERSION, "key": key,
                                 "arrays": {"file": os.path.basename(npz), "sha256": _sha256(raw)},
                                 "data": tree}, allow_nan=False, separators=(",", ":")))
    keep = {os.path.basename(js), os.path.basename(npz)}
    for f in os.listdir(cache_dir):
        if f.startswith("results-") and f.endswith((".json", ".npz", ".pkl")) and f not in keep:
            try:
                os.unlink(os.path.join(cache_dir, f))
            except OSError:
                pass
    return js, npz


def load_cache(cache_dir: str, key: str, required: frozenset[str] = RESULT_KEYS) -> dict[str, Any] | None:
    """The results cached under ``key``, or None when there is no usable
    cache (missing, truncated, unreadable, another format version, another
    key, a hash that does not match, a result of ``required`` missing).
    Never raises, never unpickles."""
    js, npz = cache_files(cache_dir, key)
    try:
        with open(js, "rb") as fh:
            doc = json.loads(fh.read())
        if (type(doc) is not dict or doc.get("format") != CACHE_FORMAT or doc.get("version") != CACHE_VERSION
                or doc.get("key") != key or doc["arrays"]["file"] != os.path.basename(npz)):
            return None
        with open(npz, "rb") as fh:
            raw = fh.read()
        if _sha256(raw) != doc["arrays"]["sha256"]:
            return None
        with np.load(io.BytesIO(raw), allow_pickle=False) as z:
            arrays = {name: z[name] for name in z.files}
        res = _decode(doc["data"], arrays, _cache_types())
    except Exception:     # whatever is wrong with it, the results are recomputed
        return None
    return res if type(res) is dict and required <= res.keys() else None


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _sha256_file(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _relative(directory: str, path: str) -> str:
    return os.path.relpath(path, directory).replace(os.sep, "/")


def read_manifest(path: str) -> dict[str, Any] | None:
    """The manifest at ``path`` as a dict, or None when it is missing,
    unreadable or of another format version."""
    try:
        with open(path, "rb") as fh:
            man = json.loads(fh.read())
    except Exception:
        return None
    if (type(man) is not dict or man.get("format") != MANIFEST_FORMAT or man.get("version") != MANIFEST_VERSION
            or type(man.get("outputs")) is not dict or type(man.get("cache")) is not dict):
        return None
    return man


def damaged_files(directory: str, man: Mapping[str, Any]) -> list[str]:
    """Files the manifest ``man`` lists under ``directory`` that are missing
    or whose sha256 is not the recorded one (relative paths, sorted)."""
    bad = []
    for rel, digest in sorted({**man["outputs"], **man["cache"]}.items()):
        path = os.path.normpath(os.path.join(directory, rel))
        if os.path.isabs(rel) or not path.startswith(os.path.join(os.path.normpath(directory), "")):
            bad.append(rel)
            continue
        try:
            ok = _sha256_file(path) == digest
        except OSError:
            ok = False
        if not ok:
            bad.append(rel)
    return bad


# ----------------------------------------------------------------- compute
def _modulation_tables() -> tuple[list[list[str]], list[list[object]]]:
    """Symbolic paper equations and the closed-form vs quadrature summary."""
    from .. import modulation as md
    from .. import symbolic
    from ..timeline import Timeline
    eqs = []
    cont, six, joint = (load(os.path.join(MODELS, "schemes", f + ".toml"))
                        for f in ("continuous", "six_position", "joint_six_position"))
    for number, desc, computed, printed in symbolic.paper_equations(cast("Scheme", cont), cast("Scheme", six),
                                                                    cast("JointSchedule", joint)):
        diff = symbolic.sp.simplify(computed - printed)
        eqs.append([f"({number})", desc, str(list(computed)), str(list(printed)),
                    "equal" if diff == symbolic.sp.zeros(*diff.shape) else f"differs: {diff}"])
    lat = 45.0 * earth.DEG
    agree = []
    for f in ("four_position", "six_position", "continuous", "eight_position", "dual_axis_16"):
        scheme = cast("Scheme", load(os.path.join(MODELS, "schemes", f + ".toml")))
        tl = Timeline(scheme)
        for mode in md.MODES:
            closed = md.term_integrals(tl, lat=lat, mode=mode)
            quad = md.quadrature_integrals(tl, lat=lat, mode=mode)
            mags = md.input_magnitude_integrals(tl, lat=lat, mode=mode)
            worst = 0.0
            for t in md.TERMS:
                info = md.term_info(t)
                scale = tl.period if info.kind == "bias" else max(mags[(info.sensor, j)] for j in range(3))
                if scale > 0:
                    worst = max(worst, float(np.max(np.abs(closed[t] - quad[t]))) / scale)
            agree.append([scheme.name, mode, len(md.TERMS), worst])
    return eqs, agree


def _numeric_checks() -> list[list[object]]:
    """Numbers behind eqs. 16-22 and the 98.197 s dwell, closed form."""
    from .. import modulation as md
    from ..fusion import Selector
    six = cast("Scheme", load(os.path.join(MODELS, "schemes", "six_position.toml")))      # built-in files
    four = cast("Scheme", load(os.path.join(MODELS, "schemes", "four_position.toml")))
    joint = cast("JointSchedule", load(os.path.join(MODELS, "schemes", "joint_six_position.toml")))
    w = 3.0 * earth.DEG
    Ts = 60.0
    rows = []
    I = md.term_integrals(six, terms=("gyro_bias_z", "gyro_bias_x"))
    rows.append(["(16)+(17)", "6-position: int of z-bias over a cycle, s", float(I["gyro_bias_z"][2]),
                 6 * Ts + 4 * math.pi / w])
    rows.append(["(16)+(17)", "6-position: horizontal part of the x-bias integral, s",
                 float(np.linalg.norm(I["gyro_bias_x"][:2])), 0.0])
    C = md.term_integrals(six, mode="coupling", terms=("gyro_asym_z",))
    rows.append(["(18)", "6-position: coupling of k33^- (per unit), rad", float(C["gyro_asym_z"][2]), 4 * math.pi])
    sel = Selector(joint, "paper")
    for k in range(2):
        J = md.weighted_term_integrals(sel, k, terms=("gyro_bias_z", "gyro_bias_x"))
        rows.append([f"({21 + k})", f"joint/paper, IMU {k + 1}: int of z-bias, s", float(J["gyro_bias_z"][2]),
                     5 * Ts])
        Jc = md.weighted_term_integrals(sel, k, mode="coupling", terms=("gyro_asym_z",))
        rows.append([f"({21 + k})", f"joint/paper, IMU {k + 1}: coupling of k33^-, rad",
                     float(Jc["gyro_asym_z"][2]), 0.0])
    ts2 = [s.duration for s in four.segments if getattr(s, "symbol", None) == "Ts2"][0]
    rows.append(["sec. 2.2", "4-position derived dwell Ts2, s", ts2, 60.0 + 2.0 / w])
    return rows


def _linear_runs(scenarios: Mapping[str, "Scenario"], progress: Callable[[str], object]) -> dict[str, dict[str, Any]]:
    """Deterministic and 1-sigma navigation errors over 72 h and over the
    first 30 min (1 s grid) of every paper scenario.

    The 72 h grid is a whole number of rotation cycles per point (about 10
    min), so that the fast path needs no ripple inside the cycle; the 30 min
    curves show the ripple."""
    from ..linear.propagate import propagate_scenario
    out = {}
    for key, sc in scenarios.items():
        T = sc.period or 600.0
        k = max(1, round(600.0 / T))
        t_long = np.arange(0.0, sc.duration + 1e-9, k * T)
        if sc.duration - t_long[-1] > 1e-9:
            t_long = np.append(t_long, sc.duration)
        t_short = np.arange(0.0, 1800.0 + 1e-9, 1.0)
        long = propagate_scenario(sc, times=t_long, covariance=True)
        short = propagate_scenario(sc, times=t_short, covariance=False)
        out[key] = {"t": long.time, "y": long.y, "y_sd": np.sqrt(np.maximum(cast(FloatArray, long.y_var), 0.0)),
                    "ts": short.time, "ys": short.y, "method": long.method}
        progress(key)
    return out


def _budgets(scenarios: Mapping[str, "Scenario"]) -> dict[str, "BudgetResult"]:
    from ..linear.budget import budget_scenario
    return {k: budget_scenario(scenarios[k]) for k in ("4pos_imu1", "6pos_imu1", "joint_paper")}


def _reproduction(scenarios: Mapping[str, "Scenario"]) -> list[dict[str, str | float]]:
    from ..linear.budget import reproduction_table
    return reproduction_table({LABELS[k]: scenarios[k] for k, (sec, _, _) in builtin.PAPER_SCENARIOS.items()
                               if sec == "4.1"})


def _variant(sc: "Scenario", what: str) -> "Scenario":
    """A scenario with one unstated assumption changed."""
    from dataclasses import replace

    from ..linear.budget import with_asymmetry_convention

    def imus(fn: Callable[["ImuErrors"], "ImuErrors"]) -> "Scenario":
        return replace(sc, imus=tuple(fn(i) for i in sc.imus))
    if ", " in what:            # several changes, applied in turn
        for part in what.split(", "):
            sc = _variant(sc, part)
        return sc
    if what == "base":
        return sc
    if what == "full-difference":
        return with_asymmetry_convention(sc, "full-difference")
    if what == "z-gyro bias negative":
        return imus(lambda i: replace(i, gyro=replace(i.gyro, bias=i.gyro.bias * np.array([1.0, 1.0, -1.0]))))
    if what == "misalignments negative":
        return imus(lambda i: replace(i, gyro=replace(i.gyro, misalignment=-i.gyro.misalignment),
                                      accel=replace(i.accel, misalignment=-i.accel.misalignment)))
    if what == "asymmetry negative":
        return imus(lambda i: replace(i, gyro=replace(i.gyro, asym=-i.gyro.asym),
                                      accel=replace(i.accel, asym=-i.accel.asym)))
    if what == "accelerometer noise x10":
        # the paper's "3 ug" has no time unit; the files read ug/sqrt(Hz): ten times that bounds the readings
        return imus(lambda i: replace(i, accel=replace(i.accel, white=i.accel.white * 10.0)))
    if what.startswith("latitude"):
        return replace(sc, latitude=float(what.split()[1]) * earth.DEG)
    raise ValueError(what)


SENSITIVITY = ("base", "full-difference", "z-gyro bias negative", "asymmetry negative", "misalignments negative",
               "accelerometer noise x10", "latitude 10", "latitude 18", "full-difference, latitude 18")


def _sensitivity(scenarios: Mapping[str, "Scenario"]) -> list[list[object]]:
    """72 h horizontal error (deterministic, 1-sigma) of the single 6-position
    IMU 1 and the joint scheme under each changed assumption."""
    from ..linear.propagate import propagate_scenario
    rows = []
    for what in SENSITIVITY:
        row: list[object] = [what]
        for key in ("6pos_imu1", "joint_paper"):
            sc = _variant(scenarios[key], what)
            r = propagate_scenario(sc, times=np.array([0.0, sc.duration]), covariance=True)
            row += [float(r.horizontal[-1] / earth.NMI),
                    float(cast(FloatArray, r.horizontal_sigma)[-1] / earth.NMI)]      # covariance=True
        row.append(cast(float, row[1]) / cast(float, row[3]))       # the two deterministic errors
        rows.append(row)
    return rows


def compute(progress: Callable[[str], object] | None = None) -> dict[str, Any]:
    """Every number of the paper report (a dict of plain data).

    The deterministic truth runs, the paper scenarios' (:func:`_truth_tasks`)
    and the ships' (:func:`rinscov.report.ship.truth_tasks`), about two
    minutes of CPU, start first on worker processes, when they pay, and run
    beside the linear work; they are collected where they are needed."""
    stage = progress or (lambda name: None)
    from . import ship
    runs = ship.TruthRuns({**_truth_tasks(), **ship.truth_tasks()}) if _truth_available() else None
    try:
        return _compute(stage, runs)
    except BaseException:
        if runs is not None:
            runs.cancel()
        raise


def _truth_available() -> bool:
    try:
        from .. import simulation  # noqa: F401
    except ImportError:
        return False
    return True


def _compute(stage: Callable[[str], object], runs: "ShipRuns | None") -> dict[str, Any]:
    from . import ship
    scenarios = {k: cast("Scenario", load(_scenario_path(k))) for k in SCENARIOS}     # scenario files
    res: dict[str, Any] = {"version": __version__, "created": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())}
    t0 = time.perf_counter()
    timing: dict[str, float]
    timing = res["stage_seconds"] = {}      # cumulative seconds at the end of each stage
    res["equations"], res["quadrature"] = _modulation_tables()
    res["numeric_checks"] = _numeric_checks()
    timing["modulation"] = time.perf_counter() - t0
    stage("modulation integrals")
    res["linear"] = _linear_runs(scenarios, lambda k: None)
    timing["linear"] = time.perf_counter() - t0
    stage("linear propagation")
    res["budgets"] = _budgets(scenarios)
    timing["budgets"] = time.perf_counter() - t0
    stage("budgets")
    res["reproduction"] = _reproduction(scenarios)
    res["sensitivity"] = _sensitivity(scenarios)
    timing["reproduction"] = time.perf_counter() - t0
    stage("reproduction table")
    res["truth"] = runs.result(list(_truth_tasks())) if runs is not None else None
    res["linear_at_truth"] = _linear_at_truth(scenarios, res["truth"])
    try:
        # the Monte Carlo's worker processes serve the real filter's too (aided), then end
        res["monte_carlo"] = _monte_carlo(scenarios)
        timing["monte_carlo"] = time.perf_counter() - t0
        res["beyond"] = _beyond(scenarios)
        timing["beyond"] = time.perf_counter() - t0
        timing["truth"] = time.perf_counter() - t0
        res["ship"] = ship.compute(runs)
        timing["ship"] = time.perf_counter() - t0
        res["aided"] = _aided()
        timing["aided"] = time.perf_counter() - t0
    finally:
        _shutdown_monte_carlo_pool()
    from . import tolerances
    res["tolerances"] = tolerances.compute()
    timing["tolerances"] = time.perf_counter() - t0
    stage("truth simulation")
    res["settings"] = {k: _settings_of(sc) for k, sc in scenarios.items()}
    res["compute_seconds"] = time.perf_counter() - t0
    return res


def _shutdown_monte_carlo_pool() -> None:
    if _truth_available():
        from ..truth.montecarlo import shutdown_pool
        shutdown_pool()


def _aided() -> dict[str, Any] | None:
    """The real filter against the analysis (:mod:`rinscov.report.aided`),
    when the truth simulator is there."""
    if not _truth_available():
        return None
    from . import aided
    return aided.compute()


TRUTH_HOURS = 72.0      # the paper scenarios' truth runs (their whole duration)
TRUTH_KEYS = ("4pos_imu1", "6pos_imu1", "joint_paper")
"""Scenarios with a 72 h and a 30 min (1 s outputs) truth run; the paper's
Figs. 3-4 scenarios ``4pos_2.2`` and ``6pos_2.2`` get the 72 h one."""


def _truth_tasks() -> dict[str, "TruthTask"]:
    """The nonlinear truth runs of the key scenarios, deterministic errors
    only (noise off), so that they compare with the deterministic linear
    curves: {key or key/30min: task}, the long ones first (they start
    first, on the report's worker processes: :class:`rinscov.report.ship.TruthRuns`)."""
    out: dict[str, TruthTask] = {}
    # 60 s: the scenarios' output step
    for key in TRUTH_KEYS + ("4pos_2.2", "6pos_2.2"):
        out[key] = (_scenario_path(key), TRUTH_RATE_HZ, TRUTH_HOURS, "two-sample", 60.0)
    for key in TRUTH_KEYS:
        out[key + "/30min"] = (_scenario_path(key), TRUTH_RATE_HZ, 0.5, "two-sample", 1.0)
    return out


def _linear_at_truth(scenarios: Mapping[str, "Scenario"],
                     truth: Mapping[str, Mapping[str, Any]] | None) -> dict[str, FloatArray] | None:
    """Deterministic linear errors at the truth runs' output times (1 s steps:
    on an output grid that is not a multiple of the cycle, stepping beats the
    fast path)."""
    from ..linear.propagate import propagate_scenario
    if not truth:
        return None
    out = {}
    for key, T in truth.items():
        if key.endswith("/30min"):
            continue
        r = propagate_scenario(scenarios[key], times=T["t"], covariance=False, method="steps")
        out[key] = r.y
    return out


MC_RUNS, MC_HOURS, MC_RATE_HZ, MC_SEED = 60, 24.0, 10.0, 2026


def _monte_carlo(scenarios: Mapping[str, "Scenario"]) -> list[list[object]]:
    """Monte Carlo of the truth simulator (errors drawn with the stated values
    as sigmas, plus the noises) against the linear covariance at 24 h."""
    from ..truth.montecarlo import monte_carlo
    return _monte_carlo_rows(scenarios, monte_carlo)


def _monte_carlo_rows(scenarios: Mapping[str, "Scenario"], monte_carlo: Callable[..., Any]) -> list[list[object]]:
    from ..linear.propagate import propagate_scenario
    from ..simulation import config_from_scenario
    from ..truth.consistency import nees
    rows = []
    for key in ("6pos_imu1", "joint_paper"):
        sc = scenarios[key]
        cfg = config_from_scenario(sc, sample_rate=MC_RATE_HZ, noise=True, seed=MC_SEED,
                                   duration=MC_HOURS * HOUR, output_interval=600.0)
        mc = monte_carlo(cfg, MC_RUNS, workers=2, seed=MC_SEED)
        lin = propagate_scenario(sc, times=np.array([0.0, cfg.duration]), covariance=True)
        P = cast(FloatArray, lin.y_var)[-1]         # covariance=True (likewise P)
        from ..linear.errormodel import ErrorModel
        H = ErrorModel(sc).output_map(0.0)
        Pen = (H @ cast(FloatArray, lin.P)[-1] @ H.T)[:2, :2]
        x = mc.errors[:, -1, :2]
        S = np.cov(x.T, bias=False)
        res = nees(x, Pen)
        rows.append([LABELS[key], math.sqrt(S[0, 0]), math.sqrt(P[0]), math.sqrt(S[1, 1]), math.sqrt(P[1]),
                     float(res.mean), f"[{res.lower:.2f}, {res.upper:.2f}]", "yes" if res.consistent else "no"])
    return rows


def _beyond(scenarios: Mapping[str, "Scenario"]) -> dict[str, object]:
    """Design, fusion optimisation, output-level fusion, modes and aiding."""
    from dataclasses import replace

    from .. import design
    from ..linear import kalman, modes, outputfusion
    from ..linear.propagate import propagate_scenario
    from ..simulation import truth_of_scenario
    sc = scenarios["joint_paper"]
    four = cast("Scheme", load(os.path.join(MODELS, "schemes", "four_position.toml")))
    out: dict[str, object] = {"dwell": design.design_dwells(four, free=["Ts2"]).to_text()}
    fd = design.design_fusion(cast("JointSchedule", sc.schedule), objective="noise", imus=sc.imus)   # joint
    out["fusion"] = fd.to_text()
    rows = []
    for label, pol in (("paper", "paper"), ("hold", "hold"), ("latest", "latest"), ("optimal (noise)", fd.policy)):
        s = replace(sc, policy=pol)
        lin = propagate_scenario(s, times=np.array([0.0, s.duration]), covariance=True)
        tr = truth_of_scenario(s, sample_rate=10.0, noise=False, seed=0)
        rows.append([label, float(lin.horizontal[-1] / earth.NMI), float(np.hypot(*tr["y"][-1, :2]) / earth.NMI),
                     float(cast(FloatArray, lin.horizontal_sigma)[-1] / earth.NMI)])     # covariance=True
    out["policies"] = rows
    out["output_fusion"] = outputfusion.output_fusion(cast("JointSchedule", sc.schedule), sc.imus,
                                                      latitude=sc.latitude).to_text()
    out["modes"] = modes.modes_table(sc.latitude)
    out["fixes"] = kalman.fix_interval_table(sc).to_text()
    return out


def _settings_of(sc: "Scenario") -> dict[str, object]:
    return {"name": sc.name, "kind": sc.kind, "latitude_deg": math.degrees(sc.latitude),
            "longitude_deg": math.degrees(sc.longitude), "duration_h": sc.duration / HOUR,
            "step_s": sc.step, "vertical": sc.vertical.mode, "imus": [i.name for i in sc.imus],
            "notes": [i.notes for i in sc.imus],
            "policy": sc.policy if isinstance(sc.policy, str) else getattr(sc.policy, "name", "table")}


# ------------------------------------------------------------------ render
def _figures(res: Mapping[str, Any], directory: str) -> dict[str, Figure]:
    """Render every figure; returns {name: Figure}.  Every figure is checked
    on its way to the file (:mod:`rinscov.report.figurecheck`): a legend or
    text over data, a label cut off or a hidden line is a
    :class:`~rinscov.report.figurecheck.FigureCheckWarning`."""
    from ..fusion import Selector
    from ..timeline import Timeline
    from .figures import save_png, timeline_figure
    figs = {}

    def add(name: str, fig: "MplFigure", caption: str) -> None:
        save_png(fig, os.path.join(directory, name + ".png"), check=True)
        figs[name] = Figure(name + ".png", caption)

    four = cast("Scheme", load(os.path.join(MODELS, "schemes", "four_position.toml")))      # built-in files
    six = cast("Scheme", load(os.path.join(MODELS, "schemes", "six_position.toml")))
    joint = cast("JointSchedule", load(os.path.join(MODELS, "schemes", "joint_six_position.toml")))
    add("fig1_four_position", timeline_figure([Timeline(four)], title="Classic 4-position scheme (paper Fig. 1)"),
        "Paper Fig. 1: the classic 4-position scheme, Ts1 = 60 s, Ts2 = 98.197 s derived by rinscov.")
    add("fig2_six_position", timeline_figure([Timeline(six)], title="Improved 6-position scheme (paper Fig. 2)"),
        "Paper Fig. 2: the improved 6-position scheme, equal stops Ts = 60 s, 3 deg/s.")
    for pol in ("paper", "hold"):
        sel = Selector(joint, pol)
        add(f"fig6_joint_{pol}", timeline_figure(sel.timelines, 1.0, sel,
                                                 title=f"Joint schedule, fusion policy '{pol}' (paper Figs. 5-6)"),
            f"Paper Figs. 5-6: IMU 2 lags IMU 1 by Ts; shading shows whose stopped data the navigation "
            f"uses under policy '{pol}'.")
    for name, fig, caption in _error_figures(res):
        add(name, fig, caption)
    if res.get("ship"):
        from . import ship
        for name, (f, caption) in ship.figures(res["ship"]).items():
            add(name, f, caption)
    if res.get("aided"):
        from . import aided
        for name, (f, caption) in aided.figures(res["aided"]).items():
            add(name, f, caption)
    return figs


_CURVE_KEYS = ("4pos_imu1", "6pos_imu1", "joint_paper")     # the schemes of paper Figs. 7-12
_TRUTH_MARKS = "open markers the nonlinear truth"
def _range_text(window_h: float) -> str:
    from .figures import SCHULER_PERIOD_S
    return (f"left: the band the linear model fills over one Schuler period ({SCHULER_PERIOD_S / 60:.1f} min) with "
            f"its running mean, open markers the band of the nonlinear truth; middle: the last {window_h:g} h at "
            "the truth's output interval, open markers truth samples; right: truth - linear, its band and mean")


def _curve(res: Mapping[str, Any], key: str, i: int, value: Callable[[FloatArray], FloatArray],
           short: bool = False, label: str | None = None) -> "Curve":
    """The linear and truth curves of ``key``: ``value`` maps an (n, 9)
    error array (m, m/s, rad) to the figure's (n,) quantity; ``short``: the
    first 30 min (1 s grid) instead of 72 h."""
    from .figures import COLORS, MARKERS, Curve
    L = res["linear"][key]
    T = (res.get("truth") or {}).get(key + "/30min" if short else key)
    at = None if short else (res.get("linear_at_truth") or {}).get(key)
    t, y = (L["ts"], L["ys"]) if short else (L["t"], L["y"])
    return Curve(label or LABELS[key], t, value(y), COLORS[i % len(COLORS)], MARKERS[i % len(MARKERS)],
                 truth=None if T is None else (T["t"], value(T["y"])),
                 fine=None if T is None or at is None else (T["t"], value(at)))


def _component(idx: int, scale: float) -> Callable[[FloatArray], FloatArray]:
    return lambda y: np.asarray(y)[:, idx] * scale


def _horizontal(y: FloatArray) -> FloatArray:
    return np.hypot(np.asarray(y)[:, 0], np.asarray(y)[:, 1]) / earth.NMI


def _error_figures(res: Mapping[str, Any]) -> list[tuple[str, "MplFigure", str]]:
    """Paper Figs. 3-4 and 7-12 and the 1-sigma figure: (name, figure,
    caption) each."""
    from .figures import Reference, comparison_figure, oscillation_figure
    out: list[tuple[str, MplFigure, str]] = []
    arc = 1.0 / earth.ARCSEC
    has_truth = bool(res.get("truth"))
    marks = f"; lines the linear model, {_TRUTH_MARKS} (staggered), below truth - linear" if has_truth else ""

    def curves(value: Callable[[FloatArray], FloatArray], short: bool = False) -> list["Curve"]:
        return [_curve(res, k, i, value, short) for i, k in enumerate(_CURVE_KEYS)]

    for i, ax_name in enumerate(("east", "north", "up")):
        title = f"{ax_name.capitalize()} attitude error over 72 h (paper Fig. 7)"
        if ax_name == "up":
            fig = comparison_figure(curves(_component(6 + i, arc)), f"attitude error {ax_name} (arcsec)",
                                    "arcsec", title=title)
            text = f"Paper Fig. 7: {ax_name} (heading) attitude error over 72 h (deterministic, stated error values)"
            out.append((f"fig7_attitude_{ax_name}", fig, text + marks + "."))
        else:
            fig = oscillation_figure(curves(_component(6 + i, arc)), "arcsec", "arcsec", title=title,
                                     window=2 * HOUR, window_marker_every=420.0)
            out.append((f"fig7_attitude_{ax_name}", fig,
                        f"Paper Fig. 7: {ax_name} attitude error over 72 h (deterministic, stated error values), "
                        f"one row per scheme ({_range_text(2)}; the fast ripple is the rotation cycle, 8 to 10 "
                        "min, which Fig. 8 resolves)."))
        fig = comparison_figure(curves(_component(6 + i, arc), short=True), f"attitude error {ax_name} (arcsec)",
                                "arcsec", t_unit=60.0, xlabel="time (min)", marker_every=120.0,
                                title=f"{ax_name.capitalize()} attitude error, first 30 min (paper Fig. 8)")
        out.append((f"fig8_attitude_{ax_name}_30min", fig,
                    f"Paper Fig. 8: {ax_name} attitude error over the first 30 min" + marks + "."))
    for i, ax_name in enumerate(("east", "north")):
        fig = oscillation_figure(curves(_component(3 + i, 1.0)), "m/s", "mm/s", diff_scale=1e3,
                                 title=f"{ax_name.capitalize()} velocity error over 72 h (paper Fig. 9)",
                                 window=2 * HOUR, window_marker_every=420.0)
        out.append((f"fig9_velocity_{ax_name}", fig,
                    f"Paper Fig. 9: {ax_name} velocity error over 72 h, one row per scheme ({_range_text(2)}; the "
                    "joint scheme's ripple is the rotation cycle, 10 min)."))
        fig = comparison_figure(curves(_component(3 + i, 1.0), short=True), f"velocity error {ax_name} (m/s)",
                                "mm/s", diff_scale=1e3, t_unit=60.0, xlabel="time (min)", marker_every=120.0,
                                title=f"{ax_name.capitalize()} velocity error, first 30 min (paper Fig. 10)")
        out.append((f"fig10_velocity_{ax_name}_30min", fig,
                    f"Paper Fig. 10: {ax_name} velocity error over the first 30 min" + marks + "."))
    for name, idx, what in (("fig11_latitude", 1, "latitude error (n mile north)"),
                            ("fig11_longitude", 0, "longitude error (n mile east)")):
        fig = comparison_figure(curves(_component(idx, 1.0 / earth.NMI)), what, "m", diff_scale=earth.NMI,
                                title=f"{what.split(' (')[0].capitalize()} over 72 h (paper Fig. 11)")
        out.append((name, fig, f"Paper Fig. 11: {what.split(' (')[0]} ({'north' if idx else 'east'} position "
                    "error) over 72 h" + marks + "."))
    t_end = float(res["linear"]["joint_paper"]["t"][-1])
    refs = [Reference(t_end, PAPER_HEADLINE["single"], f"paper: {PAPER_HEADLINE['single']:g} n mile, one RINS"),
            Reference(t_end, PAPER_HEADLINE["joint"], f"paper: {PAPER_HEADLINE['joint']:g} n mile, joint")]
    fig = comparison_figure(curves(_horizontal), "horizontal position error (n mile)", "m", diff_scale=earth.NMI,
                            title="Horizontal position error over 72 h (paper Fig. 12)", references=refs,
                            reference_label="the paper's 72 h values (Zha et al.)")
    out.append(("fig12_position", fig, "Paper Fig. 12: horizontal position error over 72 h" + marks + "; the "
                f"stars are the paper's headline at {t_end / HOUR:g} h, {PAPER_HEADLINE['single']:g} n mile "
                f"(single RINS) and {PAPER_HEADLINE['joint']:g} n mile (joint)."))
    # paper Figs. 3-4: section 2.2, 4- vs 6-position
    sec22 = ("4pos_2.2", "6pos_2.2")
    fig = comparison_figure([_curve(res, k, i, _horizontal) for i, k in enumerate(sec22)],
                            "horizontal position error (n mile)", "m", diff_scale=earth.NMI,
                            title="Section 2.2: 4- vs 6-position (paper Fig. 4)")
    out.append(("fig4_position_4v6", fig, "Paper Fig. 4: position error of the 4- and 6-position schemes with the "
                "section 2.2 IMU" + marks + "; the two schemes modulate alike."))
    rows = [_curve(res, k, i, _component(3 + j, 1.0), label=f"{LABELS[k]}: {ax_name} velocity")
            for j, ax_name in enumerate(("east", "north")) for i, k in enumerate(sec22)]
    fig = oscillation_figure(rows, "m/s", "mm/s", diff_scale=1e3, sharey=True,
                             title="Section 2.2: velocity errors of the 4- and 6-position schemes (paper Fig. 3)")
    out.append(("fig3_velocity_4v6", fig, "Paper Fig. 3: velocity errors of the 4- and 6-position schemes, section "
                f"2.2 IMU, one row per scheme and axis on one scale ({_range_text(6)})."))
    out.append(("sigma_position", _sigma_figure(res["linear"]),
                "1-sigma horizontal position error with the paper's values taken as sigmas (random constants plus "
                "the white noises); like cases nearly coincide (dashed lines with markers over solid ones), so the "
                "lower panel gives their ratios, from where the lower curve passes a tenth of its largest value."))
    return out


def _sigma_figure(lin: Mapping[str, Mapping[str, Any]]) -> "MplFigure":
    """The 1-sigma horizontal errors of the 4.1 scenarios and, below, the
    ratios of the pairs that nearly coincide (IMU 2 to IMU 1 on the
    6-position scheme, policy hold to policy paper)."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MultipleLocator

    from .figures import COLORS
    style: dict[str, dict[str, Any]] = {
        "4pos_imu1": {"color": COLORS[0]}, "6pos_imu1": {"color": COLORS[1]},
        "6pos_imu2": {"color": COLORS[2], "ls": (0, (5, 3)), "marker": "^"},
        "joint_paper": {"color": COLORS[3]}, "joint_hold": {"color": COLORS[4], "ls": (0, (5, 3)), "marker": "s"}}
    fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(9.0, 5.2), layout="constrained",
                               gridspec_kw={"height_ratios": (2.4, 1.0)})
    sd = {k: np.hypot(lin[k]["y_sd"][:, 0], lin[k]["y_sd"][:, 1]) / earth.NMI for k in style}
    for k, st in style.items():
        t = np.asarray(lin[k]["t"]) / HOUR
        every = max(1, len(t) // 12)
        a.plot(t, sd[k], lw=1.2, label=LABELS[k], ms=5, mfc="white", markevery=(every // 2, every), **st)
    for (num, den), c, label in ((("6pos_imu2", "6pos_imu1"), COLORS[2], "6-position: IMU 2 / IMU 1"),
                                 (("joint_hold", "joint_paper"), COLORS[4], "joint: policy hold / paper")):
        t = np.asarray(lin[num]["t"]) / HOUR
        r = np.full(len(t), np.nan)
        np.divide(sd[num], sd[den], out=r, where=sd[den] >= 0.1 * float(np.max(sd[den])))   # not the first hours
        b.plot(t, 100.0 * (r - 1.0), color=c, lw=1.1, label=label)
    a.set_ylabel("horizontal 1-sigma (n mile)")
    b.set_ylabel("ratio - 1 (%)")
    b.set_xlabel("time (h)")
    b.xaxis.set_major_locator(MultipleLocator(12))
    for ax in (a, b):
        ax.grid(alpha=0.3)
    fig.suptitle("1-sigma horizontal position error (errors as sigmas)", fontsize=11)
    h = a.get_legend_handles_labels()[0] + b.get_legend_handles_labels()[0]
    fig.legend(handles=h, loc="outside lower center", ncol=3, fontsize=8, frameon=False)
    return fig


def _tables(res: Mapping[str, Any]) -> dict[str, Table]:
    T = {}
    T["equations"] = Table("equations", "Paper eqs. 12-22 recomputed symbolically from the scheme files",
                           ["eq.", "case", "rinscov (sympy)", "paper (printed)", "check"], res["equations"])
    T["numeric"] = Table("numeric", "Closed-form numbers behind eqs. 16-22 and the derived dwell",
                         ["eq.", "quantity", "rinscov closed form", "from the paper's formula"],
                         [[a, b, c, d] for a, b, c, d in res["numeric_checks"]],
                         note="Paper formulas with Ts = 60 s, omega = 3 deg/s.")
    T["quadrature"] = Table("quadrature", "Closed form against adaptive quadrature (all 30 terms, latitude 45 deg)",
                            ["scheme", "mode", "terms", "max |closed - quad| / scale"], res["quadrature"],
                            note="scale: the cycle time for biases, the largest integral of |input| otherwise.")
    rows = res["reproduction"]
    T["reproduction"] = Table(
        "reproduction", "72 h horizontal position error (n mile): deterministic / largest up to 72 h / 1-sigma",
        ["scenario", "asymmetry"] + [f"L = {l:g} deg" for l in dict.fromkeys(r["latitude_deg"] for r in rows)],
        _repro_rows(rows), note=f"Paper: {PAPER_HEADLINE['single']} n mile (single RINS) and "
        f"{PAPER_HEADLINE['joint']} n mile (joint).")
    T["sensitivity"] = Table(
        "sensitivity", "Sensitivity of the 72 h horizontal error (n mile) to what the paper leaves unstated "
        "(scenario files at 30.5 deg N unless the row says otherwise)",
        ["assumption changed", "6-position IMU 1: det.", "6-position IMU 1: 1-sigma", "joint: det.", "joint: 1-sigma",
         "ratio single / joint (det.)"], res["sensitivity"],
        note="The paper's ratio is 2.3 / 0.7 = 3.3.")
    for key, b in res["budgets"].items():
        T["budget_" + key] = _budget_table(key, b)
    if res.get("truth"):
        T["agreement"] = Table("agreement", "Linear model against the nonlinear truth (deterministic errors, 72 h, "
                               f"truth at {TRUTH_RATE_HZ:g} Hz)",
                               ["scenario", "quantity", "linear at 72 h", "truth at 72 h", "max |truth|",
                                "max |truth - linear|", "tolerance", "result"], _agreement_rows(res),
                               note="Tolerance: 1 % of the largest error over the run, or 10 m / 0.05 arcsec, "
                                    "whichever is larger; every output minute compared.")
    if res.get("monte_carlo"):
        T["monte_carlo"] = Table(
            "monte_carlo", f"Monte Carlo of the truth simulator ({MC_RUNS} runs, {MC_HOURS:g} h, {MC_RATE_HZ:g} Hz, "
            f"seed {MC_SEED}) against the linear covariance",
            ["scenario", "east 1-sigma MC (m)", "east 1-sigma linear (m)", "north 1-sigma MC (m)",
             "north 1-sigma linear (m)", "mean NEES (E, N)", "95 % bounds", "consistent"], res["monte_carlo"],
            note="Sensor constants drawn from normal distributions with the stated values as sigmas (signs "
                 "random), white noises at the sample rate; NEES of the E/N error against the linear 2x2 "
                 "covariance, chi-square bounds of its mean.")
    if res.get("ship"):
        T.update(_ship_tables(res["ship"]))
    if res.get("aided"):
        from . import aided
        A = res["aided"]
        T["aided"] = Table(
            "aided", f"The real closed-loop filter on the nonlinear truth against the covariance analysis: the joint "
            f"scheme with 10 m position fixes, 72 h, {A['runs']} Monte Carlo runs per row",
            aided.COLUMNS, aided.table_rows(A),
            note=f"{A['file']} with the interval of each row. Analysis: 'rinscov kalman' (horizontal DRMS). Real "
                 f"filter: 'rinscov simulate --monte-carlo', every error term drawn from its stated value as "
                 f"1-sigma, noises on, truth at {A['rate_hz']:g} Hz, root seed {A['seed']} + the row's index "
                 "(independent runs per row); RMS of the horizontal error over the runs just before and just after "
                 "the fix, its band that of the analysis' 1-sigma. NEES of the navigation states against the "
                 "filter's own covariance (the analysis' for the optimal filters; the last row's filter leaves "
                 "out the asymmetric scale factors, so the analysis there is the consider analysis of its true "
                 "error); the next-to-last column counts every RMS, NEES and NIS value at every fix outside its "
                 "95 % band: about 5 % by chance, and more in one set of runs, whose drawn constants act at every "
                 "fix; the last column tests each row as a whole, every band at 0.05 / (5 x fixes) (Bonferroni), "
                 "which a consistent filter fails with probability at most 5 %.")
        if A.get("marine"):
            T["aided_marine"] = Table(
                "aided_marine", f"The real filter at sea: {A['runs']} Monte Carlo runs per row against the filter's "
                "own covariance (the analysis' for these optimal filters)", aided.MARINE_COLUMNS,
                aided.marine_rows(A),
                note=f"Truth at {A['marine_rate_hz']:g} Hz, root seed {A['seed']}. The ship's filter also estimates "
                     "the EM log's scale, alignment, bias and the sea current, the submarine's its DVL's; both are "
                     "reset in the truth's log after each update. The NEES band is that of one update; over "
                     "many correlated updates some 5 % fall outside by chance, more in one set of runs; the last "
                     "column tests the row as a whole (Bonferroni, as above).")
    rows = []
    for key, s in res["settings"].items():
        rows.append([LABELS[key], s["kind"], f"{s['latitude_deg']:.4g}", f"{s['longitude_deg']:.4g}",
                     f"{s['duration_h']:g}", f"{s['step_s']:g}", s["vertical"], ", ".join(s["imus"]), s["policy"]])
    T["settings"] = Table("settings", "Scenario settings", ["scenario", "kind", "lat (deg)", "lon (deg)",
                                                            "duration (h)", "step (s)", "vertical", "IMUs", "policy"],
                          rows)
    return T


def _repro_rows(rows: Sequence[Mapping[str, Any]]) -> list[list[str]]:
    out = []
    for lab in dict.fromkeys(r["scenario"] for r in rows):
        for conv in dict.fromkeys(r["convention"] for r in rows):
            cells = [f"{r['det_nmi']:.2f} / {r['max_det_nmi']:.2f} / {r['sigma_nmi']:.2f}"
                     for r in rows if r["scenario"] == lab and r["convention"] == conv]
            out.append([lab, conv] + cells)
    return out


def _budget_table(key: str, b: "BudgetResult") -> Table:
    i72 = int(np.argmin(np.abs(b.times - 72 * HOUR)))
    rows = []
    names, dets, vars_ = b.grouped("kind")
    for name, det, var in zip(names, dets, vars_):
        e, n = det[i72, 0], det[i72, 1]
        rows.append([name, float(e), float(n), float(math.sqrt(var[i72, 0])), float(math.sqrt(var[i72, 1])),
                     float(math.sqrt(var[i72, 0] + var[i72, 1]) / earth.NMI),
                     float(det[i72, 8] / earth.ARCSEC)])
    e, n = b.total_det[i72, 0], b.total_det[i72, 1]
    v = b.total_var[i72]
    rows.append(["total", float(e), float(n), float(math.sqrt(v[0])), float(math.sqrt(v[1])),
                 float(math.sqrt(v[0] + v[1]) / earth.NMI), float(b.total_det[i72, 8] / earth.ARCSEC)])
    return Table("budget_" + key, f"Error budget at 72 h: {LABELS[key]}",
                 ["source", "east (m, det.)", "north (m, det.)", "east 1-sigma (m)", "north 1-sigma (m)",
                  "horizontal 1-sigma (n mile)", "heading (arcsec, det.)"], rows,
                 note="Deterministic: each source alone with its stated value (they add up); 1-sigma: the values "
                      "as sigmas (variances add up).")


def _ship_tables(S: Mapping[str, Any]) -> dict[str, Table]:
    from . import ship
    T = {"ship_comparison": Table(
        "ship_comparison", "The ship at 15 kn in a seaway: 72 h horizontal position error (n mile), one RINS "
        "against the joint scheme, per damping mode",
        ["damping", f"{ship.SINGLE}: largest det. up to 72 h", f"{ship.JOINT}: largest det. up to 72 h",
         "ratio (det.)", f"{ship.SINGLE}: 1-sigma at 72 h", f"{ship.JOINT}: 1-sigma at 72 h", "ratio (1-sigma)"],
        S["comparison"]["rows"],
        note="Linear model, the built-in files ship_joint_undamped / _internal / _em_log.toml; the single RINS is "
             "the same ship with IMU 1 alone on models/schemes/six_position.toml. Deterministic: the stated values "
             "with their signs; 1-sigma: the values as sigmas plus the noises (with the log's noise and sea "
             "current under EM-log damping).")}
    if S.get("truth"):
        hours = max(float(v["t"][-1]) for v in S["truth"].values()) / HOUR
        T["ship_agreement"] = Table(
            "ship_agreement", f"Linear model against the nonlinear truth at sea (deterministic errors, {hours:g} h, "
            f"truth at {S['truth_rate_hz']:g} Hz, {S.get('truth_algorithm', 'two-sample')} algorithm)",
            ["scenario", "quantity", f"linear at {hours:g} h", f"truth at {hours:g} h", "max |truth|",
             "max |truth - linear|", "tolerance", "result"],
            ship.agreement_rows(S["truth"], S["linear_at_truth"], lambda k: k, AGREEMENT_RTOL, AGREEMENT_ATOL),
            note="Every built-in marine scenario (ship_joint_fixes.toml is the undamped ship with fixes, which "
                 "only the Kalman analysis uses; the submarine's DVL updates likewise: compared unaided). "
                 "Tolerance as for the paper scenarios; every output minute compared.")
    return T


AGREEMENT_RTOL = 0.01            # issue: 1 % of the error ...
AGREEMENT_ATOL = {"m": 10.0, "arcsec": 0.05}    # ... or 10 m / 0.05 arcsec, whichever is larger


def _agreement_rows(res: Mapping[str, Any]) -> list[list[object]]:
    """The paper scenarios' 72 h runs by the rule of
    :func:`rinscov.report.ship.agreement_rows`."""
    from .ship import agreement_rows
    truth = {k: v for k, v in res["truth"].items() if not k.endswith("/30min")}
    return agreement_rows(truth, res["linear_at_truth"], lambda k: LABELS[k], AGREEMENT_RTOL, AGREEMENT_ATOL)


def _sens(res: Mapping[str, Any]) -> dict[str, list[Any]]:
    """The sensitivity rows by the assumption changed: [name, single det.,
    single 1-sigma, joint det., joint 1-sigma, ratio]."""
    return {str(r[0]): list(r) for r in res["sensitivity"]}


def _headline_text(res: Mapping[str, Any]) -> str:
    """The headline's plain statement, from the computed numbers."""
    S = _sens(res)
    base, lat = S["base"], res["settings"]["joint_paper"]["latitude_deg"]
    s10, s18 = S["latitude 10"], S["full-difference, latitude 18"]
    ratio = PAPER_HEADLINE["single"] / PAPER_HEADLINE["joint"]
    # within one sigma: |deterministic - paper| below the 1-sigma of the same row, single and joint
    within = all(abs(r[1] - PAPER_HEADLINE["single"]) < r[2] and abs(r[3] - PAPER_HEADLINE["joint"]) < r[4]
                 for r in (s10, s18))
    near = "both within one sigma of the paper's pair" if within else "closer to the paper's pair"
    return (f"Not reproduced at the paper's settings. The paper reports 2.3 n mile in 72 h for one RINS and 0.7 n "
            f"mile for the joint scheme. At the scenario files' {lat:g} deg N (Wuhan, the authors' city: the paper "
            "states no latitude), with the paper's sensor values and its own "
            f"(half-difference) definition of the asymmetric scale factor, rinscov gives {base[1]:.1f} n mile for "
            f"one RINS (6-position, IMU 1) and {base[3]:.1f} n mile for the joint scheme. Why: both are driven by a "
            "vertical gyro drift (for one RINS the z gyro's asymmetric scale factor, which every move excites; for "
            "the joint scheme the z-gyro biases left over), whose east error grows as R sin L cos L; the "
            f"paper's pair fits a lower latitude or another asymmetry reading: at 10 deg rinscov gives {s10[1]:.1f} / "
            f"{s10[3]:.2f} n mile, at 18 deg with the asymmetry read as a full difference {s18[1]:.1f} / "
            f"{s18[3]:.2f} n mile, {near}. The improvement itself stands: "
            f"the joint scheme removes {100 * (1 - base[3] / base[1]):.0f} % of one RINS's 72 h error here (the "
            f"paper: {100 * (1 - 1 / ratio):.0f} %).")


def _drivers_text(res: Mapping[str, Any]) -> str:
    """What drives the numbers, with the sensitivity table's values."""
    S = _sens(res)
    base, full = S["base"], S["full-difference"]
    s10, s18 = S["latitude 10"], S["full-difference, latitude 18"]
    return ("What drives the numbers: a single RINS is dominated by the asymmetric scale factor of the z gyro, "
            "which every move excites whatever its direction (eq. 18: 4 pi k33^- per cycle, an equivalent up "
            "drift of 0.0022 deg/h for 0.5 ppm); an up drift makes the east error grow as R eps_U sin L cos L. The "
            "joint scheme removes that coupling and leaves the z-gyro biases of the IMUs in use, about "
            "(0.0006 + 0.0005) / 2 deg/h. Both scale with sin L cos L, so the latitude moves the two numbers "
            f"together; the ratio is set by the asymmetry reading ({base[5]:.1f} with the paper's half difference, "
            f"{full[5]:.1f} with a full difference, at the files' latitude). With the paper's definition one RINS "
            f"gives {s10[1]:.2f} n mile at 10 deg latitude, where the joint scheme gives {s10[3]:.2f}; with a full "
            f"difference one RINS gives {s18[1]:.2f} at 18 deg, with {s18[3]:.2f} for the joint scheme (the rows of "
            "the sensitivity table). 0.7 is within the joint scheme's 1-sigma of either. See docs/reproduction.md.")


def _headline(res: Mapping[str, Any]) -> Table:
    """72 h errors of the paper scenarios as their files state them."""
    out = []
    for key, paper in (("4pos_imu1", 2.3), ("6pos_imu1", 2.3), ("6pos_imu2", 2.3), ("joint_paper", 0.7),
                       ("joint_hold", 0.7)):
        L = res["linear"][key]
        hz = np.hypot(L["y"][:, 0], L["y"][:, 1]) / earth.NMI
        sd = np.hypot(L["y_sd"][:, 0], L["y_sd"][:, 1]) / earth.NMI
        out.append([LABELS[key], paper, float(hz[-1]), float(hz.max()), float(sd[-1])])
    lat = res["settings"]["joint_paper"]["latitude_deg"]
    return Table("headline", f"Headline: 72 h horizontal position error (n mile), the scenario files as they "
                 f"stand (latitude {lat:g} deg, the paper's asymmetry convention)",
                 ["scenario", "paper", "rinscov deterministic", "rinscov largest up to 72 h", "rinscov 1-sigma"], out,
                 note="Deterministic: the stated values with the default signs; 1-sigma: the values as sigmas "
                      "plus the white noises.")


def render(res: Mapping[str, Any], directory: str,
           title: str = "rinscov: joint rotation modulation of two RINS (Zha et al.)") -> dict[str, Any]:
    """Write the paper report from the computed results ``res`` into
    ``directory`` (figures, tables and the section texts) under ``title``;
    returns what :func:`rinscov.report.document.write_report` returns, its
    ``files`` with the figures in front.
    """
    figs = _figures(res, directory)
    T = _tables(res)
    sections = [
        Section("Headline", [_headline_text(res), _headline(res), figs["fig12_position"]]),
        Section("Rotation schemes and the fusion timeline", [figs["fig1_four_position"], figs["fig2_six_position"],
                                                              figs["fig6_joint_paper"], figs["fig6_joint_hold"]]),
        Section("Modulation integrals (paper eqs. 12-22)", [T["equations"], T["numeric"], T["quadrature"]]),
        Section("Section 2.2: 4- vs 6-position", [figs["fig3_velocity_4v6"], figs["fig4_position_4v6"]]),
        Section("Error curves (paper Figs. 7-12)", [figs[k] for k in figs if k.startswith(("fig7", "fig8", "fig9",
                                                                                          "fig10", "fig11"))]
                + [figs["sigma_position"]]),
        Section("Error budgets", [T[k] for k in T if k.startswith("budget_")]),
        Section("Reproduction and sensitivity", [
            "Every cell: deterministic 72 h error with the stated values and default signs / the largest "
            "deterministic error up to 72 h / the 1-sigma error with the values as sigmas. The paper states "
            "neither latitude, nor misalignment signs, nor the accelerometer noise unit, nor whether its "
            "asymmetric scale factor is a half or a full difference.", T["reproduction"], T["sensitivity"],
            _drivers_text(res)]),
    ]
    if "agreement" in T:
        sections.append(Section("Linear model against the nonlinear truth",
                                [T["agreement"]] + ([T["monte_carlo"]] if "monte_carlo" in T else [])))
    if "ship_comparison" in T:
        from .ship import TRUTH_SCENARIOS
        S = res["ship"]
        rows = cast(list[list[Any]], S["comparison"]["rows"])
        lo, hi = min(float(r[3]) for r in rows), max(float(r[3]) for r in rows)
        sec: list[Any] = [
            "The paper analyses a still IMU at a fixed point. At sea a ship runs its RINS under way, damped, and "
            "with its log feeding the loops. Here the ship of the built-in files (15 kn on 045 deg at 30.5 N, "
            "yaw, pitch and roll of a seaway) runs the joint scheme and, for comparison, one RINS (IMU 1 on the "
            "6-position scheme): free inertial, with the internal damping network, and damped by its EM log "
            "with the log's scale, alignment and bias errors and the sea current.",
            T["ship_comparison"], figs["ship_single_vs_joint"],
            f"The joint scheme's advantage survives damping and the log: one RINS errs {lo:.1f} to {hi:.1f} times "
            "more than the joint scheme in every mode (largest deterministic error up to 72 h). Damping removes "
            "the Schuler and Foucault ringing, not the position drift that the gyro drift left by the modulation "
            "drives (the joint scheme's residual z-gyro biases, the single scheme's asymmetric scale factor): a "
            "drift eps makes the position grow at R eps in every mode (docs/damping.md)."]
        k1, k2, w_s = S["comparison"]["external_gains"]
        if k2 == 0.0:
            by_mode = {r[0]: r for r in rows}
            und, ext = by_mode.get("undamped"), by_mode.get("EM-log damping")
            if und is not None and ext is not None:
                moved = max(abs(float(ext[i]) / float(und[i]) - 1.0) for i in (1, 2, 4, 5))
                sec.append(f"The EM log's errors (scale, alignment, bias, sea current, noise) move these 72 h "
                           f"numbers by at most {100 * moved:.1f} %: with the damped loop's natural period at "
                           f"the Schuler period (k2 = 0, k1 = {k1:.2e} /s) a reference velocity error r leaves "
                           f"a bounded position error k1 r / w_s^2 = {k1 / w_s ** 2:.0f} s x r, not a growing "
                           "one (docs/damping.md).")
        if "ship_agreement" in T:
            sec += [f"The linear model at sea against the nonlinear truth, every built-in marine scenario "
                    f"({', '.join(TRUTH_SCENARIOS)}).", T["ship_agreement"], figs["ship_linear_vs_truth"]]
        sections.append(Section("The joint scheme on a ship", sec))
    if res.get("beyond"):
        B = res["beyond"]
        sections.append(Section("Beyond the paper", [
            "Dwell design by convex optimisation (cvxpy): the classic 4-position Ts2 comes out of the design, "
            "not out of the file.", Pre(B["dwell"]),
            "Fusion design: non-negative weights over the stopped IMUs, summing to one, that keep each IMU's "
            "horizontal biases modulated to zero and minimise the white-noise variance of the fused data.",
            Pre(B["fusion"]),
            Table("policies",
                  "Fusion policies in the linear model and the truth simulator (joint scenario, 72 h, n mile)",
                  ["policy", "linear deterministic", "truth deterministic (10 Hz)", "linear 1-sigma"],
                  B["policies"]),
            "Output-level fusion of two independently navigating RINS (the paper's refs. 14-17) against "
            "sensor-level joint fusion.", Pre(B["output_fusion"]),
            "Modes of the static error dynamics at the scenario's latitude.", Pre(B["modes"]),
            "Aiding: 72 h error of the joint scheme with periodic position fixes (Kalman covariance analysis).",
            Pre(B["fixes"])]))
    if "aided" in T:
        A = res["aided"]
        rc = A.get("rate_check")
        rows12 = [r for r in A["rows"] if r["interval_h"] == 12.0 and not r.get("ignores")]
        sec2: list[Any] = [
            "The Kalman analysis above predicts what an error-state filter achieves. Here a real one runs: the "
            "filter's own covariance recursion, position fixes made from the nonlinear truth with their own "
            "noise, the estimate fed back into the navigator and the sensor compensation after every fix "
            "(docs/kalman.md, section 6). The Monte Carlo of its true errors is compared with the analysis.",
            T["aided"], figs["aided_real_filter"]]
        if "aided_marine" in T:
            sec2 += ["At sea the filter also carries the log's error states and the navigation moves; the same "
                     "comparison on the EM-log damped ship with position fixes and on the submarine on its DVL "
                     "every 5 s:", T["aided_marine"]]
        if rows12:
            r = rows12[0]
            sec2.append(f"With fixes every 12 h the analysis gives {r['sigma_prior'][-1]:.0f} m just before the "
                        f"72 h fix and the real filter's {A['runs']} runs {r['rms_prior'][-1]:.0f} m; after it "
                        f"{r['sigma_post'][-1]:.1f} m and {r['rms_post'][-1]:.1f} m. "
                        + ("Every statistic of the row is inside its family-wise band: the filter is consistent, so "
                           "the analysis' numbers are what the real filter delivers."
                           if r.get("familywise") else
                           "Some statistic of the row is outside even its family-wise band: the filter or the "
                           "analysis is not consistent here."))
        if rc:
            sec2.append(f"Sample rate: the same deterministic closed-loop run at {A['rate_hz']:g} Hz and at "
                        f"{rc['rate_hz']:g} Hz differ by at most {1000 * rc['position_m']:.1f} mm in position and "
                        f"{rc['heading_arcsec']:.1e} arcsec in heading over 72 h: at rest on the joint scheme the "
                        "navigation uses stopped-IMU data only.")
        sections.append(Section("The real filter against the analysis", sec2))
    if res.get("tolerances"):
        from . import tolerances
        TT = res["tolerances"]
        cols, rows = tolerances.table(TT)
        sections.append(Section("Tolerances of the joint scheme: the IMU-to-IMU mounting and the turntables", [
            "At every fusion switch the navigation carries its attitude from one IMU into the other through "
            "the calibrated mounting between the two turntables: an error mu of IMU 2's mounting is an attitude "
            "error mu taken on and off at every switch (docs/error_model.md, mounting errors).",
            Table("tolerances", f"72 h horizontal 1-sigma (n mile) of the joint scheme against IMU 2's mounting "
                  f"error e per axis (1-sigma), per fusion policy; one 6-position RINS: "
                  f"{TT['single_sigma_nmi']:.2f} n mile", cols, rows,
                  note="paper_joint.toml with its IMU errors as 1-sigma and [mounting] imu2 = [e, e, e] as "
                       "1-sigma (IMU 1 defines b); the single RINS is paper_6pos_imu1.toml. The last two "
                       "columns exactly: the 1-sigma's square is quadratic in e (docs/error_model.md)."),
            tolerances.text(TT),
            "Each IMU's turntable is read by an encoder and turns about an axis that is not quite the nominal "
            "one: a stopped IMU sits turned by eps(theta) the navigation does not know, a mounting error that "
            "changes from stop to stop (docs/error_model.md, turntable errors).",
            Table("tolerances_turntable", "72 h horizontal 1-sigma (n mile) of the joint scheme against the "
                  "turntable errors of both IMUs, per fusion policy", *tolerances.turntable_table(TT),
                  note="Encoder: [turntable.imuK.z] encoder_harmonics = [[1, e, e], [2, e, e]] on both IMUs, as "
                       "1-sigma; tilt: tilt = [e, e]. Limits in closed form (the 1-sigma's square is quadratic "
                       "in e); none beyond 1 deg, where the first-order model ends."),
            tolerances.turntable_text(TT)]))
    sections.append(Section("Settings, versions and seeds", [
        T["settings"],
        f"rinscov {res['version']}, Python {platform.python_version()}, numpy {np.__version__}; computed "
        f"{res['created']} in {res['compute_seconds']:.1f} s. Truth runs are noise-free (seed 0) so that "
        "they compare with the deterministic linear curves; their IMU sample rate is "
        f"{TRUTH_RATE_HZ:g} Hz."]))
    out = write_report(directory, title, sections, meta=f"rinscov {res['version']} - {res['created']}")
    out["files"] = [os.path.join(directory, f.file) for f in figs.values()] + out["files"]
    return out


def build(target: str = "paper", out_dir: str | None = None, use_cache: bool = True, progress: bool = True) -> str:
    """Build a report; returns the path of its index.html.

    With ``use_cache``, an unchanged key and every file of the manifest
    intact, nothing is done; with damaged outputs the report is rendered
    again from the cache; with no usable cache (or ``use_cache=False``) the
    results are computed and cached.
    """
    if target != "paper":
        from ..io import ModelFileError
        raise ModelFileError(f"unknown report preset {target!r}; the presets are: paper")
    directory = out_dir or os.path.join(os.getcwd(), "reports", "paper")
    stages = ["modulation integrals", "linear propagation", "budgets", "reproduction table", "truth simulation"]
    return build_cached(directory, cache_key(("paper", 1)), compute, render, stages, RESULT_KEYS,
                        use_cache=use_cache, progress=progress)


def build_cached(directory: str, key: str, compute_fn: Callable[[Callable[[str], object]], dict[str, Any]],
                 render_fn: Callable[[Mapping[str, Any], str], dict[str, Any]], stages: Sequence[str],
                 required: frozenset[str], use_cache: bool = True, progress: bool = True) -> str:
    """Compute (or take from the cache), render and record a report in
    ``directory``; returns the path of its index.html.

    Parameters
    ----------
    directory : str, the report's folder (made when missing)
    key : str, the cache key of the inputs
    compute_fn : ``compute_fn(stage)`` -> results (plain data); it calls
        ``stage(name)`` at the end of each of ``stages``
    render_fn : ``render_fn(results, directory)`` -> the dict of
        :func:`rinscov.report.document.write_report`, figures among ``files``
    stages : names of the compute stages (the progress display)
    required : the keys every usable cached result has
    use_cache, progress : as in :func:`build`
    """
    os.makedirs(directory, exist_ok=True)
    cache_dir = os.path.join(directory, "cache")
    manifest = os.path.join(directory, "manifest.json")
    index = os.path.join(directory, "index.html")
    if use_cache:
        man = read_manifest(manifest)
        if man is not None and man.get("key") == key and "index.html" in man["outputs"] \
                and not damaged_files(directory, man):
            return index
    res = load_cache(cache_dir, key, required) if use_cache else None
    bar = _Stages(list(stages) + ["figures"], progress and res is None)
    try:
        out = None
        if res is not None:
            try:
                out = render_fn(res, directory)
            except RinscovError:    # an output that cannot be written: say so now
                raise
            except Exception:       # cached results this code cannot render: compute them again
                res = None
        if res is None:
            res = compute_fn(bar.step)
            save_cache(cache_dir, key, res)
            out = render_fn(res, directory)
        bar.step("figures")
    finally:
        bar.close()
    out = cast(dict[str, Any], out)     # rendered, from the cache or from new results
    cached = cache_files(cache_dir, key)
    write_atomic(manifest, json.dumps({
        "format": MANIFEST_FORMAT, "version": MANIFEST_VERSION, "key": key, "created": res["created"],
        "html": _relative(directory, out["html"]),
        "outputs": {_relative(directory, p): _sha256_file(p) for p in out["files"]},
        "cache": {_relative(directory, p): _sha256_file(p) for p in cached}}, indent=1))
    return str(out["html"])
