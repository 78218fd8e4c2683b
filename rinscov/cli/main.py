"""Command line: argument parsing and printing only; the work is done by the
layers below (analyses, reports).  Bad input ends in one clear message and
exit status 2, never a traceback."""
import argparse
import importlib.util
import math
import os
import re
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from types import FrameType
from typing import TYPE_CHECKING, Any, Literal, NoReturn, cast, overload

from .. import __version__
from ..errors import RinscovError

if TYPE_CHECKING:
    from ..checks import FloatArray
    from ..imu import ImuErrors
    from ..linear.propagate import PropagationResult
    from ..scenario import Aiding, Scenario
    from ..truth.config import TruthConfig
    from ..truth.results import MonteCarloResult, TruthResult
    from ..worksize import WorkSize

EXIT_OK, EXIT_FAIL, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    """argparse with rinscov's one-line error (exit 2, no usage dump)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"rinscov: error: {self.prog}: {message} (see '{self.prog} --help')\n")


@overload
def _number(text: str, lo: float = ..., hi: float = ..., integer: Literal[False] = ...,
            unit: str = ...) -> float: ...
@overload
def _number(text: str, lo: float = ..., hi: float = ..., *, integer: Literal[True],
            unit: str = ...) -> int: ...
def _number(text: str, lo: float = -math.inf, hi: float = math.inf, integer: bool = False,
            unit: str = "") -> float:
    """A finite number within ``[lo, hi]`` from an option's text."""
    try:
        v = int(text) if integer else float(text)
    except ValueError:
        kind = "an integer" if integer else "a number"
        raise argparse.ArgumentTypeError(f"expected {kind}, got {text!r}") from None
    if not math.isfinite(v) or not lo <= v <= hi:
        u = f" {unit}" if unit else ""
        raise argparse.ArgumentTypeError(f"expected a finite value in [{lo:g}, {hi:g}]{u}, got {text}{u}")
    return v


def _latitude(text: str) -> float:
    return _number(text, -90.0, 90.0, unit="deg")


def _positive_int(text: str) -> int:
    return _number(text, 1, math.inf, integer=True)


def _positive(unit: str) -> Callable[[str], float]:
    """An option type: a positive finite number of ``unit``."""
    def parse(text: str) -> float:
        v = _number(text, 0.0, math.inf, unit=unit)
        if not v > 0:
            raise argparse.ArgumentTypeError(f"expected a positive number of {unit}, got {text} {unit}")
        return v
    return parse


def _ratio(text: str) -> float:
    """A positive finite dimensionless number (a damping ratio)."""
    v = _number(text)
    if not v > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text}")
    return v


def _duration(text: str) -> float:
    """A positive time: '100' (s), '100 s', '60 min', '1.5h'."""
    expected = f"expected a positive time such as '100 s' or '60 min', got {text!r}"
    try:
        v = float(text)
    except ValueError:
        if "," in text:
            raise argparse.ArgumentTypeError(expected) from None
        try:
            return _times(text, "time")[0]
        except RinscovError:
            raise argparse.ArgumentTypeError(expected) from None
    if not math.isfinite(v) or not v > 0:
        raise argparse.ArgumentTypeError(expected)
    return v


def _seed(text: str) -> int:
    return _number(text, 0, 2**63 - 1, integer=True)




def _scheduler(text: str) -> str:
    # inproc addresses carry path segments (inproc://192.0.2.2/12008/1)
    if not re.fullmatch(r"(tcp|tls|ucx|ws|wss)://[^\s/]+(:[0-9]+)?/?|inproc://\S+|[A-Za-z0-9.\-]+:[0-9]+", text):
        raise argparse.ArgumentTypeError(f"expected a Dask scheduler address such as tcp://host:8786, got {text!r}")
    return text


def _writable(path: str | None, option: str) -> str | None:
    """Check an output path before any work starts."""
    from ..atomic import check_writable
    if path:
        try:
            check_writable(path)
        except RinscovError as exc:
            raise RinscovError(exc.message, file=path, key=option) from None
    return path


def _scenario(args: argparse.Namespace, work: Callable[..., "WorkSize"] | None = None,
              **work_kw: Any) -> "Scenario":
    """Load ``args.scenario`` and refuse it when the command's work estimate
    (:mod:`rinscov.worksize`) is too large."""
    from .. import worksize
    from ..io.scenariofiles import load_scenario
    sc = load_scenario(args.scenario)
    _unused_notes(sc, args.scenario, args.command)
    estimate = (work or worksize.linear_work)(sc, **work_kw)
    try:
        worksize.check(estimate, allow_large=args.allow_large)
    except RinscovError as exc:
        raise RinscovError(exc.message, file=args.scenario) from None
    return sc


def _unused_notes(sc: "Scenario", path: str, command: str, aided: bool = False) -> None:
    """Say once, on stderr, which sections of the scenario ``command`` does not use
    (nothing in a scenario file is silently ignored); ``aided``: the command
    runs the scenario's aiding (``kalman``, ``simulate`` with the filter)."""
    notes = []
    aided = aided or command == "kalman"
    if sc.aiding is not None and not aided:
        notes.append(f"[aiding] is not used by '{command}' (the navigation runs unaided, with the "
                     "scenario's damping); 'rinscov kalman' analyses the aided case"
                     + (", 'rinscov simulate' runs it" if command == "simulate" else ""))
    if sc.log is not None and "external" not in sc.navigation.uses:
        logs = sc.aiding is not None and any(m.kind == "velocity_log" for m in sc.aiding.measurements)
        if not (logs and aided):
            notes.append("[aids.log] is not used: no [navigation] phase is external"
                         + ("" if aided else " (a velocity_log aiding is used by 'rinscov kalman' and 'rinscov "
                                             "simulate')"))
    for n in notes:
        print(f"note: {path}: {n}", file=sys.stderr)


def _stderr_is_terminal() -> bool:
    """Whether stderr is a terminal (a redirected stderr is a file or a pipe)."""
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):        # replaced by an object without isatty, or closed
        return False


def _progress(desc: str, disable: bool = False) -> Callable[[float, float], None] | None:
    """A tqdm-backed ``progress(done, total)`` callback on stderr, or None
    with ``disable`` (``--quiet``) and when stderr is not a terminal: a bar's
    updates are carriage-return redraws, which a redirected stderr (a log
    file, a pipe) would collect by the hundred."""
    if disable or not _stderr_is_terminal():
        return None
    from tqdm import tqdm
    bar: dict[str, Any] = {"bar": None}

    def cb(done: float, total: float) -> None:
        if bar["bar"] is None:
            bar["bar"] = tqdm(total=total, desc=desc, unit="step", leave=False, file=sys.stderr,
                              mininterval=0.3)
        bar["bar"].n = done
        bar["bar"].refresh()
        if done >= total:
            bar["bar"].close()
    return cb


def _times(text: str, option: str = "--times") -> list[float]:
    """"1h,24h,72h" (or "1 h, 24 h") -> seconds, positive."""
    from ..io.units import UnitError, parse
    out = []
    for part in text.split(","):
        part = part.strip()
        m = re.fullmatch(r"([0-9.eE+-]+)\s*([A-Za-z]+)", part)
        if m:
            part = f"{m.group(1)} {m.group(2)}"
        t = parse(part, "time", option)
        if not t > 0:
            raise UnitError(f"{option}: times must be positive, got {part!r}")
        out.append(t)
    return out


def cmd_integrals(args: argparse.Namespace) -> int:
    """``rinscov integrals``: print the per-term cycle integrals of a scheme or
    schedule (:func:`rinscov.gate.integrals_report`); ``args`` are the parsed
    command-line arguments; returns the exit status.
    """
    from .. import gate
    print(gate.integrals_report(args.file, lat_deg=args.lat, symbolic=args.symbolic, as_json=args.json,
                                policy=args.policy, imu_file=args.imu, mode=args.mode, higher=args.higher))
    return EXIT_OK


def cmd_check(args: argparse.Namespace) -> int:
    """``rinscov check``: evaluate the ``[cancels]`` claims of model files
    (:func:`rinscov.gate.check_files`), optionally writing JUnit XML; ``args``
    are the parsed arguments.  Returns 0 when every claim passes, 1 when one
    fails, 2 on a file error.
    """
    from .. import gate
    _writable(args.junit, "--junit")
    imus = [_load_imu_arg(f) for f in args.imu] if args.imu else None
    report = gate.check_files(args.files, lat_deg=args.lat, imus=imus)
    if args.junit:
        from ..atomic import write_atomic
        write_atomic(args.junit, gate.to_junit(report))
    print(gate.to_json(report) if args.json else gate.to_text(report))
    if report.errors:
        return EXIT_BAD_INPUT
    return EXIT_OK if report.passed else EXIT_FAIL


def _load_imu_arg(path: str) -> "ImuErrors":
    """An ``[imu]`` file given to ``--imu``, or an error naming the option."""
    from ..io import kind_of_data, read_toml
    from ..io.modelfiles import load_imu
    data = read_toml(path)
    if kind_of_data(data, path) != "imu":
        raise RinscovError(f"expected an [imu] file, {path} is a [{kind_of_data(data, path)}] file", key="--imu")
    return load_imu(path, data)


def cmd_propagate(args: argparse.Namespace) -> int:
    """``rinscov propagate``: propagate a scenario's linear error model
    (:func:`rinscov.linear.propagate.propagate_scenario`), print a summary and
    optionally write CSV or JSON; ``args`` are the parsed arguments; returns
    the exit status.
    """
    from ..atomic import write_atomic
    from ..linear.propagate import propagate_scenario
    _writable(args.csv, "--csv")
    _writable(args.json, "--json")
    times = _times(args.times) if args.times else None
    sc = _scenario(args, n_outputs=None if times is None else len(times), covariance=not args.no_covariance,
                   keep_covariance=False)
    # the output variances only: the memory does not grow with the state covariance per output time
    res = propagate_scenario(sc, times=times, covariance=not args.no_covariance,
                             progress=_progress("propagate", args.quiet), keep_covariance=False)
    if args.csv:
        write_atomic(args.csv, res.to_csv())
    if args.json:
        write_atomic(args.json, res.to_json())
    print(_propagation_summary(res, requested=times is not None))
    return EXIT_OK


def _column(values: Any, fmt: str, unit: str) -> list[str]:
    """One printed column: ``values`` (in ``unit``) with round-off as 0
    (:func:`rinscov.display.round_off`, scale the column's largest value),
    each formatted with ``fmt``."""
    from ..display import round_off, unit_floor
    return [format(v, fmt) for v in round_off(values, floor=unit_floor(unit))]


def _propagation_summary(res: "PropagationResult", requested: bool = False) -> str:
    """The printed table of ``rinscov propagate``: position, velocity and
    heading errors at every requested time (``requested``), or else at 1 h,
    24 h and the end of the output grid."""
    import numpy as np

    from ..display import text_table
    from ..earth import ARCSEC, NMI
    t = res.time
    if requested:
        picks = list(range(len(t)))
    else:
        picks = sorted({int(np.argmin(np.abs(t - x))) for x in (3600.0, 86400.0, t[-1])})
    sig = res.horizontal_sigma
    cols = [("time [h]", t[picks] / 3600.0, ".2f", "h"),
            ("east position error [m]", res.y[picks, 0], ".1f", "m"),
            ("north position error [m]", res.y[picks, 1], ".1f", "m"),
            ("horizontal position error [n mile]", res.horizontal[picks] / NMI, ".3f", "n mile")]
    if sig is not None:
        cols.append(("horizontal 1-sigma [n mile]", sig[picks] / NMI, ".3f", "n mile"))
    for p, name in ((0.5, "CEP50"), (0.95, "CEP95")):
        radius = res.cep(p, picks)
        if radius is not None:
            cols.append((f"{name} [n mile]", radius / NMI, ".3f", "n mile"))
    cols += [("east velocity error [m/s]", res.y[picks, 3], ".4f", "m/s"),
             ("north velocity error [m/s]", res.y[picks, 4], ".4f", "m/s"),
             ("heading error [arcsec]", res.y[picks, 8] / ARCSEC, ".3f", "arcsec")]
    cells = [_column(v, fmt, unit) for _, v, fmt, unit in cols]
    rows = [[c[k] for c in cells] for k in range(len(picks))]
    shown = f"{len(t)} requested output times" if requested else (
        f"{len(t)} output times, shown at 1 h, 24 h and the end (--times for others, --csv for all)")
    lines = [f"{res.scenario}: {res.method} propagation, {res.formulation} model, {shown}"]
    lines += text_table([c[0] for c in cols], rows, left=0, width=12)
    lines.append("errors: deterministic, with the stated error values; horizontal 1-sigma (DRMS): with the "
                 "stated values as 1-sigma")
    if res.y_cov_EN is not None:
        lines.append("CEP50 / CEP95: the radius holding the horizontal error with probability 0.5 / 0.95, from the "
                     "east-north error ellipse of that covariance (exact, not the circular approximation)")
    return "\n".join(lines)


def cmd_budget(args: argparse.Namespace) -> int:
    """``rinscov budget``: error budget of a scenario
    (:func:`rinscov.linear.budget.budget_scenario`) as text, Markdown, CSV or JSON;
    ``args`` are the parsed arguments; returns the exit status.
    """
    from ..linear.budget import budget_scenario
    _writable(args.output, "--output")
    kw: dict[str, Any] = {"times": tuple(_times(args.times))} if args.times else {}
    sc = _scenario(args)
    res = budget_scenario(sc, **kw)
    fmt = {"text": res.to_text, "markdown": res.to_markdown, "csv": res.to_csv, "json": res.to_json}[args.format]
    out = fmt()
    if args.output:
        from ..atomic import write_atomic
        write_atomic(args.output, out)
    print(out)
    return EXIT_OK


def cmd_kalman(args: argparse.Namespace) -> int:
    """``rinscov kalman``: covariance analysis of a scenario's aiding
    (:func:`rinscov.linear.kalman.kalman_scenario`), or with ``--fix-table`` the
    fix-interval table (:func:`rinscov.linear.kalman.fix_interval_table`); ``args``
    are the parsed arguments; returns the exit status.
    """
    from .. import worksize
    from ..io.units import parse
    from ..linear import kalman
    _writable(args.csv, "--csv")
    times = tuple(_times(args.times)) if args.times else None
    if not args.fix_table:
        for opt in ("sigma", "intervals"):
            if getattr(args, opt) is not None:
                raise RinscovError("applies to --fix-table only", key=f"--{opt}")
    sc = _scenario(args, worksize.kalman_work)
    if args.fix_table:
        intervals = None
        if args.intervals:
            intervals = tuple(None if x.strip().lower() == "none" else _times(x, "--intervals")[0]
                              for x in args.intervals.split(","))
        kw: dict[str, Any] = {"intervals": intervals} if intervals else {}
        shortest = min((x for x in intervals or () if x is not None), default=None)
        if shortest is not None:
            updates = sc.duration / shortest
            if updates > worksize.LIMITS["updates"] and not args.allow_large:
                raise RinscovError(f"the size estimate is {updates:.3g} position fixes over {sc.duration:g} s "
                                   f"(limit {worksize.LIMITS['updates']:.3g}); give longer intervals, or pass "
                                   "--allow-large to run it anyway", key="--intervals")
        sigma = parse(args.sigma, "length", "--sigma") if args.sigma else 10.0
        if not sigma > 0:
            raise RinscovError(f"the fix sigma must be positive, got {args.sigma!r}", key="--sigma")
        fm = sc.aiding.filter if sc.aiding is not None else None
        table = kalman.fix_interval_table(sc, sigma=sigma, filter_model=fm, **kw)
        print(table.to_markdown() if args.markdown else table.to_text())
        return EXIT_OK
    if sc.aiding is None:
        from ..scenario import ScenarioError
        raise ScenarioError("no [aiding] table; add one or use --fix-table", file=args.scenario)
    levels = [parse(x.strip(), "length", "--reach") for x in args.reach.split(",")] if args.reach else []
    if any(not lv > 0 for lv in levels):
        raise RinscovError(f"the levels must be positive lengths, got {args.reach!r}", key="--reach")
    res = kalman.kalman_scenario(sc, progress=_progress("kalman", args.quiet))
    if args.csv:
        from ..atomic import write_atomic
        write_atomic(args.csv, res.to_csv())
    print(res.to_markdown(times) if args.markdown else res.to_text(times))
    if levels:
        from ..display import duration_text
        t_last = res.updates[-1].time if res.updates else 0.0
        parts = []
        for lv in levels:
            dt = res.time_to_reach(lv)
            parts.append(f"{lv:g} m " + ("not reached" if dt is None else f"after {duration_text(dt)}"))
        print(f"after the last update ({duration_text(t_last)}), the horizontal 1-sigma reaches "
              + "; ".join(parts) + f" (the run ends {duration_text(res.time[-1] - t_last)} after it)")
    return EXIT_OK


def cmd_simulate(args: argparse.Namespace) -> int:
    """``rinscov simulate``: one nonlinear truth run of a scenario, or a Monte
    Carlo set of them, with a short summary and optional NetCDF/MAT output;
    ``args`` are the parsed arguments; returns the exit status.
    """
    import numpy as np

    from .. import worksize
    from ..display import duration_text
    from ..earth import NMI
    from ..io.scenariofiles import load_scenario
    from ..scenario import ScenarioError
    from ..simulation import config_from_scenario
    if args.output and os.path.splitext(args.output)[1].lower() not in (".nc", ".mat"):
        raise ScenarioError(f"the format follows the extension, .nc (NetCDF) or .mat; got {args.output!r}",
                            key="--output")
    _writable(args.output, "--output")
    if args.scheduler is not None and importlib.util.find_spec("distributed") is None:
        raise ScenarioError("a Dask cluster needs dask[distributed], an optional part: "
                            "pip install 'rinscov[cluster]'", key="--scheduler")
    if args.monte_carlo == 0 and (args.workers is not None or args.scheduler is not None):
        opt = "--workers" if args.workers is not None else "--scheduler"
        raise ScenarioError("applies to a Monte Carlo run only; add --monte-carlo N", key=opt)
    duration = _times(args.duration, "--duration")[0] if args.duration else None
    sc = load_scenario(args.scenario)
    aided = sc.aiding is not None and not args.free_inertial
    if aided and duration is not None and duration < sc.duration:
        from dataclasses import replace
        aiding = cast("Aiding", sc.aiding)
        kept = tuple(m for m in aiding.measurements if m.first <= duration * (1.0 + 1e-12))
        if not kept:
            print(f"note: {args.scenario}: no [aiding] update falls inside the {duration:g} s run: it runs "
                  "without the filter", file=sys.stderr)
            sc, aided = replace(sc, aiding=None), False
        elif len(kept) < len(aiding.measurements):
            sc = replace(sc, aiding=replace(aiding, measurements=kept))
    _unused_notes(sc, args.scenario, "simulate", aided=aided)
    out = sc.output_step or 60.0
    if duration is not None and duration < out:
        raise ScenarioError(f"{duration:g} s is shorter than the output interval {out:g} s of "
                            f"{args.scenario}; give at least one output interval", key="--duration")
    cfg = config_from_scenario(sc, sample_rate=args.rate, seed=args.seed, duration=duration)
    try:
        worksize.check(worksize.truth_work(cfg.duration, cfg.sample_rate, cfg.output_interval,
                                           max(args.monte_carlo, 1)), allow_large=args.allow_large)
    except RinscovError as exc:
        raise RinscovError(exc.message, file=args.scenario) from None
    if duration is not None and abs(cfg.duration - duration) > 1e-9:
        print(f"note: duration rounded down to {cfg.duration:g} s, a whole number of output intervals "
              f"({cfg.output_interval:g} s)", file=sys.stderr)
    progress = _progress("simulate", args.quiet)
    res: MonteCarloResult | TruthResult
    if aided:
        res = _simulate_aided(sc, cfg, args, progress)
    elif args.monte_carlo:
        from ..truth.montecarlo import monte_carlo
        res = monte_carlo(cfg, args.monte_carlo, workers=args.workers, scheduler=args.scheduler,
                          progress=progress, seed=args.seed)
        print(f"{sc.name}: {res.n_runs} Monte Carlo runs, {duration_text(cfg.duration)} at {cfg.sample_rate:g} Hz, "
              f"root seed {args.seed} (each error term drawn from its stated value as 1-sigma; noise on)")
        print(_monte_carlo_summary(res, _linear_sigma(sc, cfg.duration, args.scenario)))
    else:
        from ..display import text_table
        from ..truth.simulate import simulate
        res = simulate(cfg, progress=progress)
        p = res.position_error
        hz = res.horizontal_position_error()
        print(f"{sc.name}: {duration_text(cfg.duration)} at {cfg.sample_rate:g} Hz, seed {args.seed}, "
              f"noise {'on' if cfg.noise else 'off'}")
        picks = sorted({int(np.argmin(np.abs(res.time - x))) for x in (3600.0, 86400.0, res.time[-1])})
        cols = [("time [h]", res.time[picks] / 3600.0, ".2f", "h"),
                ("east position error [m]", p[picks, 0], ".1f", "m"),
                ("north position error [m]", p[picks, 1], ".1f", "m"),
                ("horizontal position error [n mile]", hz[picks] / NMI, ".3f", "n mile")]
        cells = [_column(v, fmt, unit) for _, v, fmt, unit in cols]
        print("\n".join(text_table([c[0] for c in cols], [[c[k] for c in cells] for k in range(len(picks))],
                                   left=0, indent="  ", width=12)))
    if args.output:
        res.save(args.output)
        print(f"  written: {args.output}")
    return EXIT_OK


def _simulate_aided(sc: "Scenario", cfg: "TruthConfig", args: argparse.Namespace,
                    progress: Any) -> "MonteCarloResult | TruthResult":
    """``rinscov simulate`` of a scenario with ``[aiding]``: the truth run(s)
    with the closed-loop Kalman filter (:mod:`rinscov.closedloop`), the
    updates printed, and for a Monte Carlo the statistics against the
    filter's covariance and, for a mismatched filter, the analysis."""
    import numpy as np

    from .. import closedloop
    from ..display import duration_text
    from ..scenario import with_duration
    if cfg.duration != sc.duration:
        sc = with_duration(sc, cfg.duration)
    aiding = cast("Aiding", sc.aiding)
    kinds = ", ".join(f"{m.kind} every {duration_text(m.interval)}" for m in aiding.measurements)
    try:
        cl = closedloop.ClosedLoop(sc, cfg)
    except closedloop.ClosedLoopError as exc:
        raise RinscovError(f"{exc.message}; pass --free-inertial to run it without the filter",
                           file=args.scenario) from None
    head = (f"{sc.name}: {duration_text(cfg.duration)} at {cfg.sample_rate:g} Hz, closed-loop Kalman filter "
            f"({cl.model.n} {cl.formulation} states) on {kinds}")
    if not args.monte_carlo:
        fr = cl.run(progress=progress)
        print(f"{head}; seed {args.seed}, noise {'on' if cfg.noise else 'off'}")
        print(fr.to_text())
        return fr.truth
    mc = closedloop.monte_carlo_aided(sc, cfg, args.monte_carlo, workers=args.workers, scheduler=args.scheduler,
                                      progress=progress, seed=args.seed)
    print(f"{head}; {mc.n_runs} Monte Carlo runs, root seed {args.seed} (each error term drawn from its stated "
          "value as 1-sigma; noise on)")
    predicted = None
    if not aiding.filter.is_truth or any(m.filter_sigma is not None for m in aiding.measurements):
        from ..linear.kalman import kalman_scenario
        kr = kalman_scenario(sc, unaided=False)
        predicted = {side: np.array([getattr(kr._update_at(t), f"{side}_var")[:2] for t in mc.time])
                     for side in ("prior", "post")}
    print(closedloop.aided_summary(mc, predicted))
    return cast("MonteCarloResult", mc.runs)


LINEAR_CHEAP_OPERATIONS = 3e7
"""Largest linear-propagation work estimate (:func:`rinscov.worksize.linear_work`,
``states**2`` products, 5e6 to 1e7 a second: a few seconds) that ``simulate --monte-carlo``
spends on the linear model's 1-sigma to compare with: every static scenario
on the fast path, a moving vehicle up to about an hour at a 1 s step."""


def _linear_sigma(sc: "Scenario", duration: float, path: str) -> "tuple[Any, str, Any]":
    """The linear model's output variances (9,) at ``duration``, a note and
    the east-north covariance (2, 2), or (None, why not and the command that
    gives them, None) when the propagation is not cheap
    (:data:`LINEAR_CHEAP_OPERATIONS`)."""
    from dataclasses import replace

    from .. import worksize
    from ..display import duration_text
    from ..linear.propagate import propagate_scenario
    from ..scenario import with_duration
    # the propagation ignores the aiding (whose fixes may lie beyond a shorter run)
    lin = with_duration(replace(sc, aiding=None), duration) if duration != sc.duration else sc
    work = worksize.linear_work(lin, n_outputs=1, keep_covariance=False)
    if work.operations > LINEAR_CHEAP_OPERATIONS:
        how = f"rinscov propagate {path} --times {duration:g}s"
        if duration > sc.duration:
            how += f" (after raising the scenario's duration to {duration:g} s)"
        return None, (f"linear model 1-sigma not computed here: its propagation is not cheap ({work.detail}; "
                      f"{work.operations:.2g} operations); '{how}' prints it (horizontal 1-sigma)"), None
    try:
        res = propagate_scenario(lin, times=[duration], covariance=True, keep_covariance=False)
    except RinscovError as exc:         # e.g. a --duration beyond the scenario's trajectory: the runs stand
        return None, f"linear model 1-sigma not computed: {_one_line(exc.message)}", None
    var = cast("FloatArray", res.y_var)             # a covariance propagation gives the output variances
    cov = cast("FloatArray", res.y_cov_EN)
    P_en = [[var[-1, 0], cov[-1]], [cov[-1], var[-1, 1]]]
    return var[-1], (f"linear model 1-sigma: the linear covariance of the same scenario at {duration_text(duration)}, "
                     "the stated values as 1-sigma"), P_en


def _monte_carlo_summary(res: "MonteCarloResult", linear: "tuple[Any, str, Any]") -> str:
    """The final errors of a Monte Carlo set: mean, standard deviation and
    RMS over the runs per quantity, and the linear model's 1-sigma; the
    horizontal CEP50 / CEP95 of the runs and of the linear covariance."""
    import numpy as np

    from ..display import duration_text, round_off, text_table, unit_floor
    from ..earth import ARCSEC, NMI
    var, note, P_en = linear
    x = res.final                                                    # (n_runs, 9)
    hz = np.hypot(x[:, 0], x[:, 1])
    quantities = [("east position error [m]", x[:, 0], 1.0, "m", ".1f", [0]),
                  ("north position error [m]", x[:, 1], 1.0, "m", ".1f", [1]),
                  ("horizontal position error [m]", hz, 1.0, "m", ".1f", [0, 1]),
                  ("horizontal position error [n mile]", hz / NMI, 1.0 / NMI, "n mile", ".3f", [0, 1]),
                  ("east velocity error [m/s]", x[:, 3], 1.0, "m/s", ".4f", [3]),
                  ("north velocity error [m/s]", x[:, 4], 1.0, "m/s", ".4f", [4]),
                  ("heading error [arcsec]", x[:, 8] / ARCSEC, 1.0 / ARCSEC, "arcsec", ".3f", [8])]
    rows = []
    for label, v, scale, unit, fmt, idx in quantities:
        mean, std = float(np.mean(v)), float(np.std(v))              # std about the mean, 1/N
        rms = float(np.sqrt(np.mean(v * v)))                         # = sqrt(mean^2 + std^2)
        vals = [mean, std, rms]
        if var is not None:
            vals.append(float(np.sqrt(max(float(np.sum(var[idx])), 0.0))) * scale)
        rows.append([label] + [format(z, fmt) for z in round_off(vals, floor=unit_floor(unit))])
    headers = ["final error over the runs", "mean", "standard deviation", "RMS"]
    if var is not None:
        headers.append("linear model 1-sigma")
    n = res.n_runs
    lines = [f"  at t = {duration_text(res.time[-1])}, over {n} runs:"]
    lines += text_table(headers, rows, indent="  ", width=12)
    lines += ["  mean: the average over the runs; standard deviation: the spread about that mean (1/N); "
              "RMS: about zero, sqrt(mean^2 + standard deviation^2)",
              "  horizontal: the length of the (east, north) error (its RMS is the DRMS)",
              "  the errors are drawn with zero mean: the RMS, not the standard deviation, estimates the linear "
              f"1-sigma (to about 1/sqrt(2N) = {100.0 / math.sqrt(2.0 * n):.0f} % with N = {n})",
              "  " + note]
    cep_line = (f"  horizontal CEP50 / CEP95 [m]: {np.quantile(hz, 0.5):.1f} / {np.quantile(hz, 0.95):.1f} over "
                "the runs (median and 95th percentile of the horizontal error)")
    if P_en is not None:
        from ..cep import cep
        cep_line += f"; {cep(P_en, 0.5):.1f} / {cep(P_en, 0.95):.1f} from the linear covariance's error ellipse"
    lines.append(cep_line)
    return "\n".join(lines)


def cmd_models(args: argparse.Namespace) -> int:
    """``rinscov models list`` prints the built-in model files;
    ``rinscov models copy DIR`` copies them into ``DIR`` as a starting point
    (:mod:`rinscov.io.builtin`); ``args`` are the parsed arguments; returns
    the exit status.
    """
    from ..io import builtin
    if args.action == "list":
        if args.dir is not None:
            raise RinscovError(f"models list: takes no folder, got {args.dir!r}", key="models")
        rows = builtin.listing()
        w = max(len(r[0]) for r in rows)
        print(f"built-in models in {builtin.models_dir()}")
        for rel, kind, name in rows:
            print(f"  {rel:<{w}s}  [{kind}] {name}")
        return EXIT_OK
    if args.dir is None:
        raise RinscovError("models copy: expected a target folder, e.g. 'rinscov models copy my_models'",
                           key="models")
    written = builtin.copy_to(args.dir, overwrite=args.overwrite)
    print(f"copied {len(written)} model files to {args.dir}")
    return EXIT_OK


def cmd_validate(args: argparse.Namespace) -> int:
    """``rinscov validate FILE ...``: load each model file and run every
    load-time check (:func:`rinscov.io.load`); prints one line per file and
    stops at the first bad one (exit 2); ``args`` are the parsed arguments.
    """
    from .. import worksize
    from ..io import load
    from ..scenario import Scenario
    for path in args.files:
        obj = load(path)
        if isinstance(obj, Scenario):
            try:
                worksize.check(worksize.linear_work(obj), allow_large=args.allow_large)
                if obj.aiding is not None:
                    worksize.check(worksize.kalman_work(obj), allow_large=args.allow_large)
            except RinscovError as exc:
                raise RinscovError(exc.message, file=path) from None
        print(f"{path}: ok ({type(obj).__name__} {getattr(obj, 'name', '')!r})")
    return EXIT_OK


def cmd_report(args: argparse.Namespace) -> int:
    """``rinscov report``: build a report preset
    (:func:`rinscov.report.paper.build`) and print where it was written;
    ``args`` are the parsed arguments; returns the exit status.
    """
    from ..report import paper
    targets = list(args.target) or ["paper"]
    if targets == ["paper"] and not os.path.isfile("paper"):
        for opt, given in (("--truth", args.truth), ("--compare", args.compare), ("--rate", args.rate is not None)):
            if given:
                raise RinscovError(f"{opt} is for scenario reports; the paper preset always has its truth runs "
                                   "and comparisons", key=opt)
        path = paper.build("paper", out_dir=args.out, use_cache=not args.no_cache, progress=not args.quiet)
    else:
        from ..report import scenarios
        path = scenarios.build(targets, out_dir=args.out, truth=args.truth,
                               rate=scenarios.TRUTH_RATE_HZ if args.rate is None else args.rate,
                               compare=args.compare, use_cache=not args.no_cache, progress=not args.quiet,
                               allow_large=args.allow_large)
    print(f"report written: {path}")
    return EXIT_OK


def cmd_plot(args: argparse.Namespace) -> int:
    """``rinscov plot``: one figure of a scenario or result file
    (:func:`rinscov.report.quickplot.figure_of`), to a PNG or a window;
    ``args`` are the parsed arguments; returns the exit status.
    """
    if args.out is None:
        import matplotlib
        if matplotlib.get_backend().lower() == "agg" or not (os.environ.get("DISPLAY")
                                                              or os.environ.get("WAYLAND_DISPLAY")
                                                              or sys.platform in ("darwin", "win32")):
            raise RinscovError("no display to open a figure window on: give --out FILE.png", key="--out")
    elif not args.out.lower().endswith(".png"):
        raise RinscovError(f"--out takes a .png file, got {args.out!r}", key="--out")
    from ..report.figures import save_png
    from ..report.quickplot import figure_of
    fig = figure_of(args.file, allow_large=args.allow_large)
    if args.out is None:
        import matplotlib.pyplot as plt
        plt.show()
        return EXIT_OK
    save_png(fig, args.out)
    print(f"figure written: {args.out}")
    return EXIT_OK


def cmd_imu(args: argparse.Namespace) -> int:
    """``rinscov imu from-allan FILE``: fit the noise terms of an IMU model
    file to an Allan deviation table or raw samples
    (:mod:`rinscov.io.allanfiles`), write the file and the figure; ``args``
    are the parsed arguments; returns the exit status.
    """
    from ..atomic import write_atomic
    from ..io import allanfiles
    stem = os.path.splitext(os.path.basename(args.file))[0]
    out = args.out or f"{stem}_imu.toml"
    plot = args.plot or f"{stem}_allan.png"
    if not out.endswith(".toml"):
        raise RinscovError(f"--out takes a .toml file, got {out!r}", key="--out")
    if not plot.lower().endswith(".png"):
        raise RinscovError(f"--plot takes a .png file, got {plot!r}", key="--plot")
    _writable(out, "--out")
    _writable(plot, "--plot")
    data = allanfiles.read(args.file, args.rate)
    fits = allanfiles.fit_all(data)
    text = allanfiles.model_text(data, fits, name=f"{stem}-allan")
    import tomllib

    from ..io.modelfiles import load_imu
    load_imu(out, tomllib.loads(text))         # what is written reads back as an IMU file
    from ..report.allanplot import allan_figure
    from ..report.figures import save_png
    save_png(allan_figure(data, fits, title=os.path.basename(args.file)), plot)
    write_atomic(out, text)
    print(text)
    print(f"written: {out} (IMU model file), {plot} (figure)")
    return EXIT_OK


def cmd_design(args: argparse.Namespace) -> int:
    """``rinscov design``: dwell or fusion design
    (:func:`rinscov.cli.design.run`); ``args`` are the parsed arguments;
    returns the exit status.
    """
    from . import design as design_cli
    return design_cli.run(args)


def cmd_modes(args: argparse.Namespace) -> int:
    """``rinscov modes``: the static error modes of a target
    (:func:`rinscov.cli.modes.modes_report`); ``args`` are the parsed
    arguments; returns the exit status.
    """
    from .modes import modes_report
    print(modes_report(args.target, lat_deg=args.lat))
    return EXIT_OK


def cmd_loops(args: argparse.Namespace) -> int:
    """``rinscov loops``: the damped horizontal loops
    (:func:`rinscov.cli.loops.run`); ``args`` are the parsed arguments;
    returns the exit status.
    """
    from .loops import run
    return run(args)


def cmd_sweep(args: argparse.Namespace) -> int:
    """``rinscov sweep``: a scenario's errors over a grid of parameter values
    (:func:`rinscov.cli.sweep.run_sweep`); ``args`` are the parsed arguments;
    returns the exit status.
    """
    from .sweep import run_sweep
    return run_sweep(args)


def cmd_compare(args: argparse.Namespace) -> int:
    """``rinscov compare``: several scenarios, schemes and IMU sets in one
    table (:func:`rinscov.cli.sweep.run_compare`); ``args`` are the parsed
    arguments; returns the exit status.
    """
    from .sweep import run_compare
    return run_compare(args)


def _sweep_options(s: argparse.ArgumentParser) -> None:
    """The options ``sweep`` and ``compare`` share."""
    s.add_argument("--times", help="output times, e.g. 1h,24h,72h (default: the scenario's budget_times)")
    s.add_argument("--csv", metavar="FILE", help="write one row per point and time as CSV")
    s.add_argument("--netcdf", metavar="FILE.nc", help="write the grid as NetCDF (xarray)")
    s.add_argument("--plot", metavar="FILE.png", help="write a figure of the horizontal error and 1-sigma (PNG)")
    g = s.add_mutually_exclusive_group()
    g.add_argument("--workers", type=_positive_int, metavar="K",
                   help="at most K local worker processes for the propagations (1: this process)")
    g.add_argument("--scheduler", type=_scheduler, metavar="ADDRESS",
                   help="run the propagations on a Dask cluster, e.g. tcp://host:8786")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--allow-large", action="store_true", help="run even when the work estimate exceeds the limits")


def build_parser() -> argparse.ArgumentParser:
    """The ``argparse`` parser of the ``rinscov`` command, one sub-command per
    ``cmd_*`` function (each sub-parser sets ``func``).
    """
    p = _Parser(prog="rinscov", description="Error analysis of rotation-modulated INS.")
    p.add_argument("--version", action="version", version=f"rinscov {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("integrals", help="per-term modulation integrals of a scheme or joint schedule")
    s.add_argument("file", help="scheme or schedule TOML file")
    s.add_argument("--symbolic", action="store_true", help="print the integrals in the paper's symbols")
    s.add_argument("--json", action="store_true", help="JSON instead of a table")
    s.add_argument("--lat", type=_latitude, default=45.0, help="latitude, deg (default 45)")
    s.add_argument("--policy", default=None, help="fusion policy for a joint schedule (default paper)")
    s.add_argument("--imu", help="IMU file: also print the integrals times its error values")
    s.add_argument("--mode", default="all", choices=["all", "rest", "coupling", "earth"],
                   help="which inputs excite the terms (default all three)")
    s.add_argument("--higher", action="store_true",
                   help="also the g-sensitive gyro bias and the accelerometer second-order (K2) terms")
    s.set_defaults(func=cmd_integrals)

    s = sub.add_parser("check", help="CI gate: declared cancellations must hold (exit 0 pass, 1 fail, 2 bad file)")
    s.add_argument("files", nargs="+", help="scheme / schedule files")
    s.add_argument("--json", action="store_true", help="JSON instead of a table")
    s.add_argument("--junit", metavar="FILE", help="also write JUnit XML")
    s.add_argument("--lat", type=_latitude, default=45.0, help="latitude, deg (default 45)")
    s.add_argument("--imu", action="append", metavar="FILE",
                   help="an [imu] file: each claim also as the error it leaves (deg/h, ug) and its 72 h position "
                        "error, against the file's physical tolerances; once for every IMU or once per IMU")
    s.set_defaults(func=cmd_check)

    s = sub.add_parser("propagate", help="linear error propagation of a scenario")
    s.add_argument("scenario")
    s.add_argument("--times", help="output times, e.g. 1h,24h,72h")
    s.add_argument("--no-covariance", action="store_true")
    s.add_argument("--csv", metavar="FILE")
    s.add_argument("--json", metavar="FILE")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--allow-large", action="store_true", help="run even when the work estimate exceeds the limits")
    s.set_defaults(func=cmd_propagate)

    s = sub.add_parser("budget", help="error budget of a scenario")
    s.add_argument("scenario")
    s.add_argument("--times", help="times, e.g. 1h,24h,72h (default)")
    s.add_argument("--format", default="text", choices=["text", "markdown", "csv", "json"])
    s.add_argument("--output", metavar="FILE")
    s.add_argument("--allow-large", action="store_true", help="run even when the work estimate exceeds the limits")
    s.set_defaults(func=cmd_budget)

    s = sub.add_parser("sweep", help="errors of a scenario over a grid of parameter values (sensor-error values "
                       "without re-propagation)")
    s.add_argument("scenario")
    s.add_argument("--set", action="append", required=True, metavar="KEY=VALUES",
                   help="a key and its values, e.g. 'latitude=10:60:6 deg' (START:STOP:N) or "
                        "'imu1.gyro_bias_x=0.001,0.003 deg/h'; several --set: their Cartesian product "
                        "(keys: docs/cli.md)")
    _sweep_options(s)
    s.set_defaults(func=cmd_sweep)

    s = sub.add_parser("compare", help="several scenarios (or schemes x IMU sets) in one table and one figure")
    s.add_argument("scenarios", nargs="+", metavar="SCENARIO")
    s.add_argument("--imu", nargs="+", metavar="FILE",
                   help="IMU files, each given to every IMU of a scenario, or joined by '+' one per IMU "
                        "(a.toml+b.toml); one row per file")
    s.add_argument("--scheme", nargs="+", metavar="FILE", help="scheme or joint-schedule files; one row per file")
    _sweep_options(s)
    s.set_defaults(func=cmd_compare)

    s = sub.add_parser("kalman", help="covariance analysis with aiding (position fixes, zero velocity, depth, "
                       "velocity log)")
    s.add_argument("scenario", help="scenario file with an [aiding] table")
    s.add_argument("--times", help="table times, e.g. 1h,24h,72h")
    s.add_argument("--fix-table", action="store_true", help="72 h error against the position-fix interval")
    s.add_argument("--sigma", help="fix sigma for --fix-table, e.g. '10 m' (default 10 m)")
    s.add_argument("--intervals", help="fix intervals for --fix-table, e.g. none,24h,12h,4h")
    s.add_argument("--markdown", action="store_true", help="Markdown instead of text")
    s.add_argument("--csv", metavar="FILE", help="also write the time series as CSV")
    s.add_argument("--reach", metavar="LEVELS",
                   help="also say when the horizontal 1-sigma reaches these levels after the last update, "
                        "e.g. '100 m,1 km'")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--allow-large", action="store_true", help="run even when the work estimate exceeds the limits")
    s.set_defaults(func=cmd_kalman)

    s = sub.add_parser("simulate", help="nonlinear truth simulation of a scenario")
    s.add_argument("scenario")
    s.add_argument("--monte-carlo", type=_positive_int, default=0, metavar="N", help="N Monte Carlo runs (N >= 1)")
    g = s.add_mutually_exclusive_group()
    g.add_argument("--workers", type=_positive_int, metavar="K", help="local worker processes (with --monte-carlo)")
    g.add_argument("--scheduler", type=_scheduler, metavar="ADDRESS",
                   help="Dask scheduler address, e.g. tcp://host:8786 (with --monte-carlo)")
    s.add_argument("--rate", type=_positive("Hz"), help="IMU sample rate, Hz (default 100)")
    s.add_argument("--duration", help="override the duration, e.g. 24h")
    s.add_argument("--seed", type=_seed, default=0, help="root seed of the noise and the draws (integer >= 0)")
    s.add_argument("--free-inertial", action="store_true",
                   help="ignore the scenario's [aiding]: no Kalman filter (by default it runs closed-loop)")
    s.add_argument("--output", metavar="FILE", help="result file (.nc or .mat)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--allow-large", action="store_true", help="run even when the work estimate exceeds the limits")
    s.set_defaults(func=cmd_simulate)

    s = sub.add_parser("report", help="write an HTML + Markdown report: the preset 'paper' (default) or of "
                                      "scenario files")
    s.add_argument("target", nargs="*", metavar="SCENARIO",
                   help="scenario files (one report for all of them), or the preset 'paper' (the default)")
    s.add_argument("--truth", action="store_true", help="scenario reports: add a nonlinear truth run per scenario "
                   "against the linear model")
    s.add_argument("--rate", type=float, default=None, metavar="HZ",
                   help="IMU sample rate of those truth runs (default 100)")
    s.add_argument("--compare", action="store_true", help="scenario reports: one figure with every scenario")
    s.add_argument("--allow-large", action="store_true", help="run even when the work estimate exceeds the limits")
    s.add_argument("--out", help="output directory (default reports/<name>)")
    s.add_argument("--no-cache", action="store_true", help="recompute everything")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=cmd_report)

    s = sub.add_parser("plot", help="one figure of a scenario (linear model) or of a truth / Monte Carlo result file")
    s.add_argument("file", help="a scenario file, or a result file of 'simulate --output' (.nc or .mat)")
    s.add_argument("--out", metavar="FILE.png", help="write the figure here (default: a window)")
    s.add_argument("--allow-large", action="store_true", help="run even when the work estimate exceeds the limits")
    s.set_defaults(func=cmd_plot)

    s = sub.add_parser("imu", help="IMU model files from data: 'from-allan' fits the noise terms to an Allan "
                                   "deviation table or raw samples")
    s.add_argument("action", choices=["from-allan"])
    s.add_argument("file", help="CSV: 'tau [s]' and deviation columns, or raw samples (with --rate)")
    s.add_argument("--rate", type=_positive("Hz"), help="sample rate of raw samples, Hz")
    s.add_argument("--out", metavar="FILE.toml", help="the IMU model file to write (default: FILE_imu.toml here)")
    s.add_argument("--plot", metavar="FILE.png", help="the figure of data and fit (default: FILE_allan.png here)")
    s.set_defaults(func=cmd_imu)

    s = sub.add_parser("models", help="list the built-in model files, or copy them into a folder")
    s.add_argument("action", choices=["list", "copy"])
    s.add_argument("dir", nargs="?", default=None, help="target folder of 'copy'")
    s.add_argument("--overwrite", action="store_true", help="'copy': replace files that exist")
    s.set_defaults(func=cmd_models)

    s = sub.add_parser("validate", help="load model files and run every load-time check (exit 0 ok, 2 bad)")
    s.add_argument("files", nargs="+", help="IMU, scheme, schedule or scenario files")
    s.add_argument("--allow-large", action="store_true", help="accept scenarios whose work estimate exceeds the limits")
    s.set_defaults(func=cmd_validate)

    s = sub.add_parser("design", help="dwell-time and fusion-weight design (cvxpy)")
    s.add_argument("what", choices=["dwell", "fusion"])
    s.add_argument("file", help="scheme (dwell), schedule or scenario (fusion) file")
    s.add_argument("--objective", default=None, help="design objective (see docs/design.md)")
    s.add_argument("--min-dwell", type=_positive("s"), default=None, metavar="S",
                   help="shortest allowed dwell, s (default: the shortest stop of the file)")
    s.add_argument("--lat", type=_latitude, default=45.0, help="latitude, deg (default 45)")
    s.set_defaults(func=cmd_design)

    s = sub.add_parser("modes", help="modes of the static error dynamics (Schuler, Earth rate, Foucault)")
    s.add_argument("target", nargs="?", default=None, help="scenario file (optional)")
    s.add_argument("--lat", type=_latitude, default=45.0, help="latitude, deg (default 45)")
    s.set_defaults(func=cmd_modes)

    s = sub.add_parser("loops", help="damped horizontal (Schuler) loops: poles, damping, steady errors, Bode")
    s.add_argument("scenario", nargs="?", default=None,
                   help="scenario file: its latitude, height and damping designs (default: latitude 30.5 deg, "
                        "the default designs)")
    s.add_argument("--mode", default="all", choices=["undamped", "internal", "external", "all"],
                   help="horizontal mode(s) to analyse (default all)")
    s.add_argument("--damping", type=_ratio, metavar="Z",
                   help="damping ratio of the internal and external designs (default 0.5)")
    s.add_argument("--lag-time", type=_duration, metavar="T",
                   help="lag time tau2 of the internal network, e.g. '100 s' (bare number: s; default 100 s)")
    s.add_argument("--period", type=_duration, metavar="P",
                   help="natural period of the external loop, e.g. '60 min' (bare number: s; "
                        "default the Schuler period)")
    s.add_argument("--latitude", type=_latitude, metavar="L",
                   help="latitude, deg (default 30.5, or the scenario's)")
    s.add_argument("--plot", metavar="FILE.png", help="also write the Bode plot and step responses (PNG)")
    s.set_defaults(func=cmd_loops)
    return p


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that temporary files are removed
    and worker processes ended on the way out (like Ctrl-C)."""


def _on_sigterm(signum: int, frame: FrameType | None) -> NoReturn:
    raise Terminated()


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``rinscov`` command line on ``argv`` (None: ``sys.argv[1:]``).

    Returns the exit status: 0 success, 1 a failed check, 2 bad input (a
    :class:`rinscov.errors.RinscovError`, reported as one line on stderr),
    130 / 143 interrupted by Ctrl-C / SIGTERM.  Any other exception is a bug
    and shows as a traceback.

    BLAS runs one thread (this process and the worker processes it starts)
    unless the user has set ``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS`` or
    ``MKL_NUM_THREADS`` (:func:`rinscov.parallel.limit_blas_threads`): the
    numerics multiply small matrices, where more threads only cost.
    """
    from ..parallel import limit_blas_threads
    limit_blas_threads()
    args = build_parser().parse_args(argv)
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return args.func(args)
    except RinscovError as exc:
        print(f"rinscov: error: {_one_line(str(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("rinscov: interrupted", file=sys.stderr)
        return 130
    except Terminated:
        print("rinscov: terminated", file=sys.stderr)
        return 143
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _one_line(text: str) -> str:
    """Messages are one line on stderr (a TOML decoder's may hold newlines)."""
    return " ".join(text.split())
