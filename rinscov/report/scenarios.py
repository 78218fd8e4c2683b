"""Reports of any scenario files: ``rinscov report SCENARIO [SCENARIO ...]``.

For each scenario: the rotation timeline (for a joint schedule the stretches
the fusion uses shaded in the colour of the IMU that gives the data), the
scheme's cancellation claims evaluated at the scenario's latitude, the
deterministic and 1-sigma navigation errors on the scenario's output grid,
the error budget at its budget times, the aided errors when the scenario
has an ``[aiding]`` table (:func:`rinscov.linear.kalman.kalman_scenario`)
and, with ``truth=True``, a deterministic nonlinear truth run against the
linear model by the rule of the paper report (1 % of the largest error, or
10 m / 0.05 arcsec).  Several scenarios share one report; ``compare=True``
adds one figure with all of them.  HTML (self-contained), Markdown and every
table as CSV/JSON, cached like the paper report
(:func:`rinscov.report.paper.build_cached`): the key hashes the package,
every scenario file and every model file it names, and the options.
"""
import hashlib
import math
import os
import platform
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from .. import __version__, earth
from ..checks import FloatArray
from ..errors import RinscovError
from ..io import ModelFileError, load, read_toml
from .document import Figure, Section, Table, write_report

if TYPE_CHECKING:
    from matplotlib.figure import Figure as MplFigure

    from ..linear.budget import BudgetResult
    from ..scenario import Scenario

HOUR = 3600.0
REQUIRED = frozenset(("version", "created", "options", "scenarios", "compute_seconds"))
TRUTH_RATE_HZ = 100.0


def load_scenarios(paths: Sequence[str]) -> list["Scenario"]:
    """The scenarios of ``paths`` (each must be a ``[scenario]`` file).

    Raises
    ------
    ModelFileError naming the file when one is not a scenario.
    """
    from ..scenario import Scenario
    out = []
    for p in paths:
        obj = load(p)
        if not isinstance(obj, Scenario):
            raise ModelFileError(f"{p}: 'report' takes scenario files (or the preset 'paper'); this is a "
                                 f"{type(obj).__name__} file")
        out.append(obj)
    return out


def _input_files(path: str, seen: set[str] | None = None) -> list[str]:
    """``path`` and every model file it names (recursively), absolute."""
    seen = set() if seen is None else seen
    p = os.path.abspath(path)
    if p in seen or not os.path.isfile(p):
        return []
    seen.add(p)
    out = [p]

    def walk(v: object) -> None:
        if isinstance(v, str) and v.endswith(".toml"):
            out.extend(_input_files(os.path.join(os.path.dirname(p), v), seen))
        elif isinstance(v, dict):
            for x in v.values():
                walk(x)
        elif isinstance(v, list):
            for x in v:
                walk(x)
    walk(read_toml(p))
    return out


def cache_key(paths: Sequence[str], options: Mapping[str, object]) -> str:
    """sha256 of the package, the scenario files with every file they name,
    and ``options``."""
    from .paper import cache_key as package_key
    h = hashlib.sha256()
    for p in paths:
        for f in _input_files(p):
            h.update(f.encode())
            with open(f, "rb") as fh:
                h.update(fh.read())
    return package_key(("scenarios", h.hexdigest(), sorted(options.items())))


def slug(name: str) -> str:
    """A file-name-safe form of a scenario name."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "scenario"


def _left_over(I: FloatArray, comps: Sequence[int], value: float, period: float, sensor: str) -> str:
    """The constant error a claim's uncancelled cycle integral ``I`` leaves
    with the IMU's ``value`` of that error: ``|I[comps]| value / period``,
    in deg/h (gyros) or ug (accelerometers)."""
    v = float(np.linalg.norm(np.asarray(I, dtype=float)[list(comps)])) * abs(value) / period
    return f"{v / earth.DEG_PER_H:.3g} deg/h" if sensor == "gyro" else f"{v / (1e-6 * earth.G0):.3g} ug"


def _claims(sc: "Scenario") -> list[list[object]]:
    """The scheme's (or the schedule's and its members') cancellation claims
    at the scenario's latitude: subject, mode, claim, residual, tolerance,
    ok, and what is left over in physical units with the scenario's IMU
    values (:func:`_left_over`)."""
    from ..modulation import check_claims, check_joint_claims, imu_value, term_info
    results: list[tuple[Any, int, float]] = []          # (claim, IMU index, cycle)
    if sc.scheme is not None:
        results += [(c, 0, sc.scheme.period) for c in check_claims(sc.scheme, lat=sc.latitude)]
    elif sc.schedule is not None:
        first: dict[str, tuple[int, Any]] = {}      # a member scheme's claims, with the first IMU that runs it
        for k, s in enumerate(sc.schedule.schemes):
            first.setdefault(s.name, (k, s))
        for k, s in first.values():
            results += [(c, k, s.period) for c in check_claims(s, lat=sc.latitude)]
        pol = sc.policy if isinstance(sc.policy, str) else None
        policies = [pol] if pol is not None else list(sc.schedule.cancels_policies)
        results += [(c, cast(int, c.imu), sc.schedule.period)      # a fused-data claim names its IMU
                    for c in check_joint_claims(sc.schedule, sc.latitude, policies=policies)]
    return [[c.scheme, c.mode, c.claim, float(c.residual), float(c.tolerance), "ok" if c.passed else "FAIL",
             _left_over(c.integral, c.components, imu_value(sc.imus[k], c.term), period, term_info(c.term).sensor)]
            for c, k, period in results]


def _settings(sc: "Scenario", path: str) -> dict[str, object]:
    v = sc.vehicle
    return {"file": path, "name": sc.name, "description": sc.description, "kind": sc.kind,
            "latitude_deg": math.degrees(sc.latitude), "longitude_deg": math.degrees(sc.longitude),
            "duration_h": sc.duration / HOUR, "step_s": sc.step, "vertical": sc.vertical.mode,
            "imus": ", ".join(i.name for i in sc.imus),
            "policy": sc.policy if isinstance(sc.policy, str) else getattr(sc.policy, "name", "table"),
            "motion": (f"{v.speed * HOUR / earth.NMI:.3g} kn on {math.degrees(v.heading):g} deg" if v.speed > 0
                       else "at rest" if v.static else "at rest, attitude oscillating"),
            "navigation": " -> ".join(f"{p.horizontal} from {p.start / HOUR:g} h" for p in sc.navigation.phases),
            "log": sc.log.name if sc.log is not None else "none",
            "aiding": ", ".join(m.kind for m in sc.aiding.measurements) if sc.aiding is not None else "none"}


def _one(sc: "Scenario", path: str, truth: bool, rate: float) -> dict[str, Any]:
    """Every number of one scenario's part of the report."""
    from ..linear.budget import budget_scenario
    from ..linear.propagate import propagate_scenario
    r = propagate_scenario(sc, covariance=True, keep_covariance=False)
    out: dict[str, Any] = {
        "settings": _settings(sc, path), "claims": _claims(sc), "method": r.method,
        "t": np.asarray(r.time), "y": np.asarray(r.y),
        "y_sd": np.sqrt(np.maximum(np.asarray(cast(FloatArray, r.y_var)), 0.0)),
        "budget": budget_scenario(sc)}
    if sc.aiding is not None:
        from ..linear.kalman import kalman_scenario
        k = kalman_scenario(sc)
        out["aided"] = {"t": np.asarray(k.time), "sd": np.sqrt(np.maximum(k.var, 0.0)),
                        "sd_unaided": (np.sqrt(np.maximum(k.var_unaided, 0.0)) if k.var_unaided is not None
                                       else None),
                        "measurements": [m.kind for m in k.measurements]}
    if truth:
        from ..simulation import truth_of_scenario
        free = replace(sc, aiding=None)
        T = truth_of_scenario(free, sample_rate=rate, noise=False, seed=0)
        lin = propagate_scenario(free, times=T["t"], covariance=False)
        out["truth"] = {"t": np.asarray(T["t"]), "y": np.asarray(T["y"]), "linear": np.asarray(lin.y),
                        "rate_hz": float(rate)}
    return out


def check_work(scenarios: Sequence["Scenario"], truth: bool, rate: float, allow_large: bool = False) -> None:
    """Refuse runs beyond the work-size limits (:mod:`rinscov.worksize`), as
    ``propagate``, ``kalman`` and ``simulate`` do."""
    from .. import worksize
    for sc in scenarios:
        worksize.check(worksize.linear_work(sc, keep_covariance=False), allow_large=allow_large)
        if sc.aiding is not None:
            worksize.check(worksize.kalman_work(sc), allow_large=allow_large)
        if truth:
            worksize.check(worksize.truth_work(sc.duration, rate, sc.output_step or 60.0), allow_large=allow_large)


def compute(paths: Sequence[str], scenarios: Sequence["Scenario"], truth: bool = False, rate: float = TRUTH_RATE_HZ,
            compare: bool = False, stage: Callable[[str], object] | None = None) -> dict[str, Any]:
    """Every number of the report (plain data for the cache).

    Parameters
    ----------
    paths : the scenario files
    scenarios : the loaded scenarios, in the same order
    truth : bool, add a deterministic truth run per scenario
    rate : float, Hz, the truth runs' IMU sample rate
    compare : bool, add the side-by-side figure
    stage : callable or None, ``stage(name)`` after each scenario
    """
    t0 = time.perf_counter()
    step = stage or (lambda name: None)
    res: dict[str, Any] = {"version": __version__, "created": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
                           "options": {"truth": truth, "rate_hz": float(rate), "compare": compare},
                           "scenarios": []}
    for p, sc in zip(paths, scenarios):
        res["scenarios"].append(_one(sc, p, truth, rate))
        step(sc.name)
    res["compute_seconds"] = time.perf_counter() - t0
    return res


# ------------------------------------------------------------------ render
def _hz(y: FloatArray) -> FloatArray:
    return np.hypot(y[:, 0], y[:, 1]) / earth.NMI


def errors_figure(S: Mapping[str, Any], deterministic_label: str = "deterministic (stated values)") -> "MplFigure":
    """Small multiples: horizontal position (deterministic, 1-sigma, aided,
    truth), velocity and attitude errors over the run.

    Parameters
    ----------
    S : mapping with ``t`` (n,) s and ``y`` (n, 9) errors (m, m/s, rad);
        optional ``y_sd`` (n, 9) 1-sigma, ``aided`` {"t", "sd"}, ``truth``
        {"t", "y", "rate_hz"}
    deterministic_label : str, the legend of ``y``
    """
    import matplotlib.pyplot as plt

    from .figures import COLORS
    t = S["t"] / HOUR
    fig, (a0, a1, a2) = plt.subplots(3, 1, figsize=(8.5, 7.2), sharex=True)
    a0.plot(t, _hz(S["y"]), color=COLORS[0], lw=1.2, label=deterministic_label)
    if "y_sd" in S:
        a0.plot(t, _hz(S["y_sd"]), color=COLORS[1], lw=1.1, ls="--", label="1-sigma (values as sigmas)")
    if "aided" in S:
        A = S["aided"]
        a0.plot(A["t"] / HOUR, _hz(A["sd"]), color=COLORS[3], lw=1.1, label="1-sigma, aided")
    if "truth" in S:
        T = S["truth"]
        every = max(1, len(T["t"]) // 24)
        a0.plot(T["t"][::every] / HOUR, _hz(T["y"])[::every], "o", ms=3.5, mfc="none", color=COLORS[2],
                label=f"nonlinear truth ({T['rate_hz']:g} Hz)")
    a0.set_ylabel("horizontal position\nerror (n mile)")
    for i, ax_name in enumerate("EN"):
        a1.plot(t, S["y"][:, 3 + i], color=COLORS[i], lw=0.9, label=f"{ax_name} velocity")
    a1.set_ylabel("velocity error (m/s)")
    for i, ax_name in enumerate(("east", "north", "up")):
        a2.plot(t, S["y"][:, 6 + i] / earth.ARCSEC, color=COLORS[i], lw=0.9, label=f"{ax_name} attitude")
    a2.set_ylabel("attitude error (arcsec)")
    a2.set_xlabel("time (h)")
    for a in (a0, a1, a2):
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, frameon=False)
    fig.tight_layout()
    return fig


def _timeline_figure(sc_settings: Mapping[str, Any], sc: "Scenario") -> "MplFigure | None":
    from ..fusion import Selector
    from ..timeline import Timeline
    from .figures import timeline_figure
    if sc.scheme is not None:
        return timeline_figure([Timeline(sc.scheme)], title=f"{sc.scheme.name}: one cycle")
    if sc.schedule is not None:
        sel = Selector(sc.schedule, sc.policy)
        return timeline_figure(sel.timelines, 1.0, sel, title=f"{sc.schedule.name}, fusion policy "
                               f"'{sc_settings['policy']}': shading shows whose stopped data the navigation uses")
    return None


def _compare_figure(res: Mapping[str, Any]) -> "MplFigure":
    import matplotlib.pyplot as plt

    from .figures import COLORS
    fig, ax = plt.subplots(figsize=(8.5, 3.8))
    for i, S in enumerate(res["scenarios"]):
        c = COLORS[i % len(COLORS)]
        name = S["settings"]["name"]
        ax.plot(S["t"] / HOUR, _hz(S["y"]), color=c, lw=1.2, label=f"{name}, deterministic")
        ax.plot(S["t"] / HOUR, _hz(S["y_sd"]), color=c, lw=1.0, ls="--", label=f"{name}, 1-sigma")
    ax.set_xlabel("time (h)")
    ax.set_ylabel("horizontal position error (n mile)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, frameon=False)
    fig.tight_layout()
    return fig


def _budget_table(key: str, name: str, b: "BudgetResult") -> Table:
    i = len(b.times) - 1
    rows: list[list[object]] = []
    names, dets, vars_ = b.grouped("kind")
    for src, det, var in zip(names, dets, vars_):
        rows.append([src, float(det[i, 0]), float(det[i, 1]), float(math.sqrt(var[i, 0])),
                     float(math.sqrt(var[i, 1])), float(det[i, 8] / earth.ARCSEC)])
    rows.append(["total", float(b.total_det[i, 0]), float(b.total_det[i, 1]), float(math.sqrt(b.total_var[i, 0])),
                 float(math.sqrt(b.total_var[i, 1])), float(b.total_det[i, 8] / earth.ARCSEC)])
    return Table(key, f"Error budget at {b.times[i] / HOUR:g} h: {name}",
                 ["source", "east (m, det.)", "north (m, det.)", "east 1-sigma (m)", "north 1-sigma (m)",
                  "heading (arcsec, det.)"], rows,
                 note="Deterministic: each source alone with its stated value (they add up); 1-sigma: the values "
                      "as sigmas (variances add up).")


def _summary(res: Mapping[str, Any]) -> Table:
    rows = []
    for S in res["scenarios"]:
        h, sd = _hz(S["y"]), _hz(S["y_sd"])
        aided = float(_hz(S["aided"]["sd"])[-1]) if "aided" in S else "-"
        rows.append([S["settings"]["name"], float(S["t"][-1] / HOUR), float(h[-1]), float(h.max()), float(sd[-1]),
                     aided, float(S["y"][-1, 8] / earth.ARCSEC)])
    return Table("summary", "Horizontal position error at the end of each run",
                 ["scenario", "duration (h)", "deterministic (n mile)", "largest deterministic (n mile)",
                  "1-sigma (n mile)", "aided 1-sigma (n mile)", "heading error (arcsec, det.)"], rows,
                 note="Deterministic: the stated error values with their signs; 1-sigma: the values as independent "
                      "sigmas plus the noises (horizontal DRMS); aided: the Kalman analysis of the scenario's "
                      "[aiding] table.")


def render(res: Mapping[str, Any], directory: str, scenarios: Sequence["Scenario"]) -> dict[str, Any]:
    """Write the report from ``res`` into ``directory``; returns
    :func:`rinscov.report.document.write_report`'s dict, figures in ``files``."""
    from .figures import save_png
    from .paper import AGREEMENT_ATOL, AGREEMENT_RTOL
    from .ship import agreement_rows
    figs: list[str] = []

    def add(name: str, fig: "MplFigure", caption: str) -> Figure:
        save_png(fig, os.path.join(directory, name + ".png"), check=True)
        figs.append(os.path.join(directory, name + ".png"))
        return Figure(name + ".png", caption)

    runs = res["scenarios"]
    intro: list[Any] = [" ".join(f"{S['settings']['name']}: {S['settings']['description'] or 'no description'}."
                                 for S in runs), _summary(res)]
    if res["options"]["compare"] and len(runs) > 1:
        intro.append(add("compare_horizontal", _compare_figure(res),
                         "Every scenario's horizontal position error: deterministic (solid) and 1-sigma (dashed)."))
    sections = [Section("Summary", intro)]
    used: set[str] = set()
    for j, (S, sc) in enumerate(zip(runs, scenarios)):
        name = S["settings"]["name"]
        base = slug(name)
        while base in used:
            base += f"_{j + 1}"
        used.add(base)
        blocks: list[Any] = [f"File {S['settings']['file']}; {S['settings']['kind']}, {S['settings']['motion']}, "
                             f"navigation {S['settings']['navigation']}; linear model: {S['method']} propagation."]
        tl = _timeline_figure(S["settings"], sc)
        if tl is not None:
            blocks.append(add(f"{base}_timeline", tl, f"{name}: the rotation timeline (mount angle and rate about "
                              "the rotation axis); with two IMUs, the colours name the IMUs."))
        if S["claims"]:
            blocks.append(Table(f"{base}_claims", f"Cancellation claims of the scheme at the scenario's latitude "
                                f"({S['settings']['latitude_deg']:g} deg): {name}",
                                ["subject", "mode", "claim", "residual", "tolerance", "result",
                                 "left over with the IMU's value"], S["claims"],
                                note="Residual: the uncancelled cycle integral over the integral of |input| "
                                     "(dimensionless, docs/modulation.md). Left over: that uncancelled integral "
                                     "times the scenario's IMU value of the error, over the cycle: the constant "
                                     "error it leaves, in deg/h for gyros and ug for accelerometers."))
        else:
            blocks.append("The scheme declares nothing to cancel (no [cancels] table), or the IMU is strapdown.")
        blocks.append(add(f"{base}_errors", errors_figure(S), f"{name}: navigation errors over the run."))
        blocks.append(_budget_table(f"{base}_budget", name, S["budget"]))
        if "aided" in S:
            A = S["aided"]
            n = len(A["t"])
            picks = sorted(set(range(0, n, max(1, n // 12))) | {n - 1})     # about 12 rows and the end
            free = A["sd_unaided"]
            rows = [[f"{A['t'][i] / HOUR:g}", float(_hz(A["sd"][i:i + 1])[0]),
                     float(_hz(free[i:i + 1])[0]) if free is not None else "-"] for i in picks]
            blocks.append(Table(f"{base}_aided", f"Aided 1-sigma horizontal error ({', '.join(A['measurements'])}):"
                                f" {name}", ["time (h)", "aided 1-sigma (n mile)", "free-inertial 1-sigma (n mile)"],
                                rows))
        if "truth" in S:
            T = S["truth"]
            blocks.append(Table(f"{base}_agreement", f"Linear model against the nonlinear truth (deterministic, "
                                f"truth at {T['rate_hz']:g} Hz): {name}",
                                ["scenario", "quantity", "linear at end", "truth at end", "max |truth|",
                                 "max |truth - linear|", "tolerance", "result"],
                                agreement_rows({name: T}, {name: T["linear"]}, str, AGREEMENT_RTOL, AGREEMENT_ATOL),
                                note="Tolerance: 1 % of the largest error over the run, or 10 m / 0.05 arcsec, "
                                     "whichever is larger; every output time compared. The aiding, if any, is "
                                     "left out: the truth simulator runs free inertial."))
        sections.append(Section(f"Scenario {name}", blocks))
    keys = ["file", "kind", "latitude_deg", "longitude_deg", "duration_h", "step_s", "vertical", "imus", "policy",
            "motion", "navigation", "log", "aiding"]
    sections.append(Section("Settings and versions", [
        Table("settings", "Scenario settings", ["scenario"] + keys,
              [[S["settings"]["name"]] + [S["settings"][k] for k in keys] for S in runs]),
        f"rinscov {res['version']}, Python {platform.python_version()}, numpy {np.__version__}; computed "
        f"{res['created']} in {res['compute_seconds']:.1f} s."]))
    title = "rinscov: " + ", ".join(S["settings"]["name"] for S in runs)
    out = write_report(directory, title, sections, meta=f"rinscov {res['version']} - {res['created']}")
    out["files"] = figs + out["files"]
    return out


def build(paths: Sequence[str], out_dir: str | None = None, truth: bool = False, rate: float = TRUTH_RATE_HZ,
          compare: bool = False, use_cache: bool = True, progress: bool = True, allow_large: bool = False) -> str:
    """Build the report of the scenario files ``paths``; returns the path of
    its index.html.

    Parameters
    ----------
    paths : scenario files
    out_dir : str or None, the report's folder (None: ``reports/<name>`` of
        the first scenario, ``+N`` when there are more)
    truth : bool, add a truth run per scenario
    rate : float, Hz, its IMU sample rate
    compare : bool, add the side-by-side figure
    use_cache, progress : as in :func:`rinscov.report.paper.build`
    allow_large : bool, run beyond the work-size limits
    """
    from .paper import build_cached
    if not paths:
        raise RinscovError("give one or more scenario files")
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        raise RinscovError(f"the truth sample rate must be a positive number of Hz, got {rate!r}", key="--rate")
    scenarios = load_scenarios(paths)
    check_work(scenarios, truth, rate, allow_large)
    name = slug(scenarios[0].name) + (f"+{len(scenarios) - 1}" if len(scenarios) > 1 else "")
    directory = out_dir or os.path.join(os.getcwd(), "reports", name)
    key = cache_key(paths, {"truth": truth, "rate_hz": float(rate), "compare": compare})
    return build_cached(directory, key,
                        lambda stage: compute(paths, scenarios, truth, rate, compare, stage),
                        lambda res, d: render(res, d, scenarios),
                        [sc.name for sc in scenarios], REQUIRED, use_cache=use_cache, progress=progress)
