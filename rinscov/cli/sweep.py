"""``rinscov sweep`` and ``rinscov compare``: reading ``--set KEY=VALUES``,
the printed table and the output files; the numbers come from
:mod:`rinscov.sweep`.

VALUES (docs/cli.md): a comma list of items, each a number with or without
a unit, or a range ``START:STOP:N`` (N evenly spaced values from START to
STOP, both included); an item without a unit takes the unit written after
the last item (``0.001,0.003 deg/h``, ``10:60:6 deg``, ``0,1:3:3 ppm``).
Dimensionless keys (damping ratios, scale factors) accept bare numbers.
``scheme`` takes scheme or joint-schedule files, ``policy`` fusion policy
names.
"""
import argparse
import math
import re
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..errors import RinscovError

if TYPE_CHECKING:
    from ..scenario import Scenario
    from ..sweep import Axis, SweepResult

MAX_POINTS = 1_000_000
"""Most sweep points a command computes without ``--allow-large`` (each
keeps its outputs at every time: 432 bytes at three times)."""
MAX_PROPAGATIONS = 10_000
"""Most propagations (dynamics points) a command starts without ``--allow-large``."""

_NUM = r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
_ITEM = re.compile(rf"\s*({_NUM})(?:\s*:\s*({_NUM})\s*:\s*({_NUM}))?\s*(.*?)\s*")


def _option(key: str) -> str:
    return f"--set {key}"


def parse_values(key: str, text: str, kind: str) -> tuple[list[float], list[str], str, float]:
    """Numbers of a ``--set KEY=VALUES`` (see the module docstring).

    Parameters
    ----------
    key : str, the sweep key (for messages)
    text : str, the VALUES
    kind : str, the unit kind of :data:`rinscov.io.units.KINDS`

    Returns
    -------
    values : list of SI floats
    labels : list of str, as printed (``"0.001 deg/h"``)
    unit : str, the printed unit (that of the last item; ``""`` for a bare ratio)
    scale : float, SI value of one ``unit``
    """
    from ..io.units import KINDS, parse
    opt = _option(key)
    _, _, desc, example = KINDS[kind]
    items = [s for s in text.split(",")]
    if not text.strip() or any(not s.strip() for s in items):
        raise RinscovError(f"expected values such as '{_example(kind)}' (a comma list, or a range START:STOP:N "
                           f"with a unit), got {text!r}", key=opt)
    parsed = []
    for item in items:
        m = _ITEM.fullmatch(item)
        if m is None:
            raise RinscovError(f"expected {desc}: a number with a unit such as '{example}', or a range "
                               f"START:STOP:N such as '{_example(kind)}', got {item.strip()!r}", key=opt)
        parsed.append(m.groups())
    unit = parsed[-1][3]
    if any(p[3] for p in parsed[:-1]) and not unit:
        raise RinscovError(f"the last value has no unit; write the unit after the last value (or after each), "
                           f"such as '{_example(kind)}', got {text!r}", key=opt)
    values: list[float] = []
    labels: list[str] = []
    for start, stop, count, own in parsed:
        u = own or unit
        if not u and kind != "ratio":
            raise RinscovError(f"expected {desc} with its unit, such as '{_example(kind)}', got {text!r}", key=opt)
        one = parse(f"1 {u}", kind, opt) if u else 1.0
        if stop is None:
            values.append(parse(f"{start} {u}".strip(), kind, opt))
            labels.append(f"{float(start):g} {u}".strip())
            continue
        n = float(count)
        if not n.is_integer() or n < 1:
            raise RinscovError(f"a range START:STOP:N needs a whole number N >= 1 of points, got {count!r} "
                               f"in {item_text(start, stop, count, u)!r} (an empty range)", key=opt)
        a, b = float(start), float(stop)
        if n == 1 and a != b:
            raise RinscovError(f"a range of 1 point needs START = STOP, got {item_text(start, stop, count, u)!r}; "
                               "give N >= 2", key=opt)
        for v in np.linspace(a, b, int(n)):
            values.append(float(v) * one)
            labels.append(f"{float(v):g} {u}".strip())
    if not all(math.isfinite(v) for v in values):
        raise RinscovError(f"values must be finite, got {text!r}", key=opt)
    scale = parse(f"1 {unit}", kind, opt) if unit else 1.0
    return values, labels, unit, scale


def item_text(start: str, stop: str, count: str, unit: str) -> str:
    """A range item as written, ``START:STOP:N UNIT``.

    Parameters
    ----------
    start, stop, count, unit : str
    """
    return f"{start}:{stop}:{count} {unit}".strip()


def _example(kind: str) -> str:
    return {"angle": "10:60:6 deg", "speed": "5,10,15 kn", "rate": "0.001,0.003 deg/h", "accel": "10,20 ug",
            "ratio": "0.3:0.9:4", "time": "50,100,200 s", "arw": "0.0005,0.001 deg/sqrt(h)",
            "vrw": "1,3 ug/sqrt(Hz)", "rrw": "0.0001 deg/h/sqrt(h)", "arw_accel": "0.1 ug/sqrt(h)"}.get(kind, "1,2")


def build_axis(text: str, scenario: "Scenario") -> "Axis":
    """The :class:`rinscov.sweep.Axis` of one ``--set KEY=VALUES``.

    Parameters
    ----------
    text : str, ``KEY=VALUES``
    scenario : Scenario, the one swept (the key must be one it uses)
    """
    from ..io import load
    from ..schemes import JointSchedule, Scheme
    from ..sweep import Axis, parameter
    key, eq, values = text.partition("=")
    key = key.strip()
    if not eq or not key:
        raise RinscovError(f"expected KEY=VALUES such as 'latitude=10:60:6 deg' or "
                           f"'imu1.gyro_bias_x=0.001,0.003 deg/h', got {text!r}", key="--set")
    try:
        p = parameter(key, scenario)
    except RinscovError as exc:
        raise RinscovError(exc.message, key=_option(key)) from None
    if p.kind == "scheme":
        files = [f.strip() for f in values.split(",")]
        if not values.strip() or not all(files):
            raise RinscovError(f"expected scheme or schedule files separated by commas, got {values!r}",
                               key=_option(key))
        loaded = []
        for f in files:
            obj = load(f)
            if not isinstance(obj, (Scheme, JointSchedule)):
                raise RinscovError(f"expected a [scheme] or [schedule] file, got {type(obj).__name__}", file=f,
                                   key=_option(key))
            loaded.append(obj)
        return Axis(key, tuple(loaded), tuple(o.name for o in loaded))
    if p.kind == "policy":
        names = [n.strip() for n in values.split(",")]
        if not values.strip() or not all(names):
            raise RinscovError(f"expected fusion policy names separated by commas, such as 'paper,hold', "
                               f"got {values!r}", key=_option(key))
        return Axis(key, tuple(names), tuple(names))
    vals, labels, unit, scale = parse_values(key, values, p.kind)
    if p.noise and any(v < 0 for v in vals):
        raise RinscovError(f"a sigma, a noise density or a time must not be negative, got {values!r}",
                           key=_option(key))
    return Axis(key, tuple(vals), tuple(labels), unit=unit, scale=scale)


def _check_size(points: int, propagations: int, allow_large: bool) -> None:
    if allow_large:
        return
    if points > MAX_POINTS:
        raise RinscovError(f"{points} sweep points (limit {MAX_POINTS}); give fewer values, or pass --allow-large "
                           "to run it anyway", key="--set")
    if propagations > MAX_PROPAGATIONS:
        raise RinscovError(f"{propagations} propagations (points of the dynamics keys; limit {MAX_PROPAGATIONS}); "
                           "give fewer values, or pass --allow-large to run it anyway", key="--set")


def _engine(args: argparse.Namespace) -> None:
    import importlib.util
    if args.scheduler is not None and importlib.util.find_spec("distributed") is None:
        raise RinscovError("a Dask cluster needs dask[distributed], an optional part: pip install 'rinscov[cluster]'",
                           key="--scheduler")


def _outputs(args: argparse.Namespace) -> None:
    from .main import _writable
    _writable(args.csv, "--csv")
    _writable(args.netcdf, "--netcdf")
    _writable(args.plot, "--plot")
    if args.netcdf and not args.netcdf.lower().endswith(".nc"):
        raise RinscovError(f"expected a file name ending in .nc, got {args.netcdf!r}", key="--netcdf")
    if args.plot and not args.plot.lower().endswith(".png"):
        raise RinscovError(f"expected a file name ending in .png, got {args.plot!r}", key="--plot")


def run_sweep(args: argparse.Namespace) -> int:
    """``rinscov sweep``: the errors of a scenario over the product of the
    ``--set`` values (:func:`rinscov.sweep.sweep`); ``args`` are the parsed
    arguments; returns the exit status."""
    from ..sweep import parameter, sweep
    from .main import EXIT_OK, _progress, _scenario, _times
    _engine(args)
    _outputs(args)
    times = _times(args.times) if args.times else None
    sc = _scenario(args, n_outputs=len(times) if times else 3, keep_covariance=False)
    axes = [build_axis(t, sc) for t in args.set]
    keys = [a.key for a in axes]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise RinscovError("the key is given twice; give all its values in one --set", key=_option(dup))
    points = int(np.prod([len(a.values) for a in axes]))
    propagations = int(np.prod([len(a.values) for a in axes if not parameter(a.key, sc).linear]))
    _check_size(points, propagations, args.allow_large)
    try:
        res = sweep(sc, axes, times=times, workers=args.workers, scheduler=args.scheduler,
                    progress=_progress("sweep", args.quiet))
    except RinscovError as exc:
        if exc.file is None and exc.key in keys:
            raise RinscovError(exc.message, key=_option(exc.key)) from None
        if exc.file is None and exc.key == "times":
            raise RinscovError(exc.message, key="--times") from None
        raise
    _write(args, res)
    print(sweep_table(res))
    return EXIT_OK


def run_compare(args: argparse.Namespace) -> int:
    """``rinscov compare``: several scenarios (and schemes x IMU sets) in one
    table (:func:`rinscov.sweep.compare`); ``args`` are the parsed arguments;
    returns the exit status."""
    from argparse import Namespace

    from ..imu import ImuErrors
    from ..io import load
    from ..schemes import JointSchedule, Scheme
    from ..sweep import compare
    from .main import EXIT_OK, _progress, _scenario, _times
    _engine(args)
    _outputs(args)
    times = _times(args.times) if args.times else None
    scenarios = []
    for path in args.scenarios:
        ns = Namespace(scenario=path, command="compare", allow_large=args.allow_large)
        scenarios.append(_scenario(ns, n_outputs=len(times) if times else 3, keep_covariance=False))
    schemes: list[Scheme | JointSchedule] = []
    for f in args.scheme or ():
        obj = load(f)
        if not isinstance(obj, (Scheme, JointSchedule)):
            raise RinscovError(f"expected a [scheme] or [schedule] file, got {type(obj).__name__}", file=f,
                               key="--scheme")
        schemes.append(obj)
    imus: list[Sequence[ImuErrors]] = []
    for choice in args.imu or ():
        sets = []
        for f in choice.split("+"):
            f = f.strip()
            obj = load(f) if f else choice
            if not isinstance(obj, ImuErrors):
                raise RinscovError(f"expected an [imu] file (several joined by '+', one per IMU), got {choice!r}",
                                   file=f or None, key="--imu")
            sets.append(obj)
        imus.append(sets)
    n = len(scenarios) * max(1, len(schemes)) * max(1, len(imus))
    _check_size(n, n, args.allow_large)
    try:
        res = compare(scenarios, schemes=schemes, imus=imus, times=times, workers=args.workers,
                      scheduler=args.scheduler, progress=_progress("compare", args.quiet))
    except RinscovError as exc:
        if exc.file is None and exc.key == "times":
            raise RinscovError(exc.message, key="--times") from None
        if exc.file is None and exc.key in ("scheme", "imu"):
            raise RinscovError(exc.message, key=f"--{exc.key}") from None
        raise
    _write(args, res)
    print(sweep_table(res))
    return EXIT_OK


def _write(args: argparse.Namespace, res: "SweepResult") -> None:
    if args.csv:
        res.to_csv(args.csv)
    if args.netcdf:
        res.save_netcdf(args.netcdf)
    if args.plot:
        from ..report.figures import save_png
        from ..report.sweepfigures import compare_figure, sweep_figure
        if res.meta.get("command") == "compare":
            fig = compare_figure(case_labels(res), res.times, res.horizontal, res.horizontal_sigma,
                                 title="compare: horizontal position error")
        else:
            x_axis, labels, x, curves = res.curves()
            ax = res.axes[x_axis]
            fig = sweep_figure(x, labels, f"{ax.key} [{ax.unit or '-'}]" if ax.numeric else ax.key, curves,
                               time_label=f"{res.times[-1] / 3600:g} h", title=f"sweep of {res.scenario}")
        save_png(fig, args.plot)


def case_labels(res: "SweepResult") -> list[str]:
    """One label per point: its axis labels joined by `` / ``.

    Parameters
    ----------
    res : SweepResult
    """
    return [" / ".join(a.labels[i] for a, i in zip(res.axes, idx)) for idx in res.indices()]


def sweep_table(res: "SweepResult") -> str:
    """The printed table of a sweep or a comparison: one row per point, its
    axis values, then per time the horizontal position error and the
    horizontal 1-sigma in n mile (round-off printed as 0).

    Parameters
    ----------
    res : SweepResult
    """
    from ..display import text_table
    from ..earth import NMI
    from .main import _column
    headers = []
    cells: list[list[str]] = []
    idx = res.indices()
    for k, a in enumerate(res.axes):
        headers.append(f"{a.key} [{a.unit or '-'}]" if a.numeric else a.key)
        if a.numeric:
            cells.append([f"{v:g}" for v in (a.printed[i[k]] for i in idx)])     # type: ignore[index]
        else:
            cells.append([a.labels[i[k]] for i in idx])
    left = sum(1 for a in res.axes if not a.numeric)
    order = [k for k, a in enumerate(res.axes) if not a.numeric] + [k for k, a in enumerate(res.axes) if a.numeric]
    headers = [headers[k] for k in order]
    cells = [cells[k] for k in order]
    for it, t in enumerate(res.times):
        th = f"{t / 3600:g} h"
        headers += [f"horizontal position error\nat {th} [n mile]", f"horizontal 1-sigma\nat {th} [n mile]"]
        cells.append(_column(res.horizontal[:, it] / NMI, ".4g", "n mile"))
        cells.append(_column(res.horizontal_sigma[:, it] / NMI, ".4g", "n mile"))
    rows = [[c[p] for c in cells] for p in range(res.n_points)]
    m = res.meta
    if m.get("command") == "compare":
        head = f"compare: {res.n_points} cases, {m['propagations']} propagations ({m['executed_on']})"
    else:
        lin = m.get("linear_keys") or []
        how = (f"; {', '.join(lin)} from the unit responses of one propagation per dynamics point" if lin else "")
        head = (f"{res.scenario}: sweep of {res.n_points} points, {m['propagations']} propagation"
                f"{'s' if m['propagations'] != 1 else ''} ({m['executed_on']}){how}")
    lines = [head]
    steps = m.get("methods", {}).get("steps", 0)
    if steps and m["propagations"] > 1:
        lines.append(f"note: {steps} of the {m['propagations']} propagations took the step-by-step path (the fast "
                     "path does not apply there), the others the fast path")
    lines += text_table(headers, rows, left=left, width=12)
    lines.append("errors: deterministic, with the stated error values (the swept ones where swept); horizontal "
                 "1-sigma (DRMS): with the values as 1-sigma")
    return "\n".join(lines)
