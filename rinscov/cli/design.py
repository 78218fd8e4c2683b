"""``rinscov design dwell FILE`` and ``rinscov design fusion FILE``.

Reads the model file, calls :mod:`rinscov.design` and prints the result.
A request that cannot be met raises :class:`rinscov.schemes.SchemeError`
(the CLI prints its message and exits with status 2).

dwell FILE
    A ``[scheme]`` file.  Stops marked ``stop = "derive"`` are the free
    dwells and ``[derive] null`` the claims to null (the loader's own
    derivation is printed next to the design); a scheme without derived
    dwells has all its stops freed, with the shortest given stop as the lower
    bound.  Objectives: ``cycle`` (default), ``ripple``.
fusion FILE
    A ``[schedule]`` file (criteria with unit noise and bias per IMU) or a
    ``[scenario]`` file with a joint schedule (the scenario's IMUs enter the
    criteria, and the horizontal position error at the scenario's last budget
    time is propagated for the design and the comparison policies).
    Objectives: ``noise`` (default), ``ripple``, ``ripple_rms``, ``vertical``,
    and for scenarios ``position`` / ``position_det`` (the 1-sigma /
    deterministic position error at the last budget time itself).  The
    design is compared with the ``paper`` and ``hold`` policies.
"""
import argparse
import math
from dataclasses import fields, replace
from typing import Any, cast

from .. import design
from ..display import round_value, text_table
from ..imu import ImuErrors
from ..scenario import Scenario
from ..schemes import JointSchedule, Scheme, SchemeError, Stop


def _symbolic_scheme(path: str) -> tuple[Scheme, Scheme, tuple[str, ...] | None]:
    """The scheme of ``path`` with its derived dwells made free again, and
    the file's ``[derive] null`` list (or None)."""
    from ..io import kind_of_data, read_toml
    from ..io.modelfiles import load_scheme
    data = read_toml(path)
    if kind_of_data(data, path) != "scheme":
        raise SchemeError(f"{path}: 'design dwell' takes a [scheme] file")
    scheme = load_scheme(path, data)      # validates the file before its raw tables are read below
    derived = {s.get("symbol") for s in data.get("segment", []) if s.get("stop") == "derive"}
    null = data.get("derive", {}).get("null")
    if not derived:
        return scheme, scheme, None
    segs = tuple(replace(s, duration=math.nan) if isinstance(s, Stop) and s.symbol in derived else s
                 for s in scheme.segments)
    return replace(scheme, segments=segs), scheme, tuple(null) if null else None


def run_dwell(args: argparse.Namespace) -> int:
    """``rinscov design dwell``: design the dwells of a scheme file
    (:func:`rinscov.design.design_dwells`) and compare them with the file's
    own derivation; ``args`` are the parsed arguments; returns 0.
    """
    sym, loaded, null = _symbolic_scheme(args.file)
    objective = args.objective or "cycle"
    free = None if sym.symbols else "all"
    res = design.design_dwells(sym, null=null or design.DEFAULT_NULL, free=free, objective=objective,
                               min_dwell=getattr(args, "min_dwell", None), lat=math.radians(args.lat))
    print(res.to_text())
    if sym.symbols:
        derived = {s.symbol: s.duration for s in loaded.segments
                   if isinstance(s, Stop) and s.symbol in sym.symbols}
        for k, v in derived.items():
            diff = round_value(res.dwells[k] - v, v)        # the dwell's own size is the scale of the difference
            print(f"  the file's derivation: {k} = {v:.9g} s (design - derivation = {diff:.3g} s)")
    return 0


def _fusion_inputs(path: str) -> tuple[JointSchedule, tuple[ImuErrors, ...] | None, Scenario | None]:
    from ..io import kind_name, load
    obj = load(path)
    if isinstance(obj, JointSchedule):
        return obj, None, None
    if isinstance(obj, Scenario):
        if obj.schedule is None:
            raise SchemeError(f"{path}: 'design fusion' needs a scenario with a joint schedule")
        return obj.schedule, tuple(obj.imus), obj
    raise SchemeError(f"{path}: 'design fusion' takes a [schedule] or [scenario] file, not [{kind_name(obj)}]")


def _scenario_kw(sc: Scenario) -> dict[str, Any]:
    """The fields of a scenario that the propagations of a design keep."""
    skip = {"name", "imus", "scheme", "schedule", "policy", "latitude", "duration", "description"}
    return {f.name: getattr(sc, f.name) for f in fields(sc) if f.name not in skip}


POSITION_OBJECTIVES = {"position": "sigma", "position_det": "deterministic"}


def run_fusion(args: argparse.Namespace) -> int:
    """``rinscov design fusion``: design fusion weights for a schedule or
    scenario file (:func:`rinscov.design.design_fusion`, or
    :func:`rinscov.design.design_fusion_position` for the position
    objectives) and, given IMUs, print the horizontal position error of the
    design and of the compared policies; ``args`` are the parsed arguments;
    returns 0.
    """
    schedule, imus, scenario = _fusion_inputs(args.file)
    objective = args.objective or "noise"
    if objective in POSITION_OBJECTIVES:
        if scenario is None:
            raise SchemeError(f"objective {objective!r} needs a [scenario] file (IMUs, latitude)")
        at = max(scenario.budget_times)
        imus = cast(tuple[ImuErrors, ...], imus)        # a scenario file gives its IMUs
        position_design = design.design_fusion_position(schedule, imus, POSITION_OBJECTIVES[objective], at=at,
                                                        latitude=scenario.latitude,
                                                        scenario_kw=_scenario_kw(scenario))
        print(position_design.to_text())
        return 0
    res = design.design_fusion(schedule, objective=objective, imus=imus)
    print(res.to_text())
    if imus is None:
        print("  (no IMU error sets: unit white noise and unit biases per IMU; give a scenario "
              "file for the sensors' values)")
        return 0
    scenario = cast(Scenario, scenario)         # the IMUs come from a scenario file
    at = max(scenario.budget_times)
    kw = _scenario_kw(scenario)
    print(f"  horizontal position error at {at / 3600:g} h (linear model: deterministic with the stated values, "
          "1-sigma with them as 1-sigma):")
    rows = []
    for name, pol in [(res.policy.name, res.policy)] + [(p, p) for p in res.comparison]:
        det, sig = design.position_error(schedule, imus, pol, at, scenario.latitude, kw)
        rows.append([name, f"{det:.1f}", f"{sig:.1f}"])
    print("\n".join(text_table(["policy", "deterministic horizontal position error [m]", "horizontal 1-sigma [m]"],
                               rows, indent="    ", width=16)))
    return 0


def run(args: argparse.Namespace) -> int:
    """Entry point of ``rinscov design``; returns the exit status."""
    if args.what == "dwell":
        return run_dwell(args)
    if args.what == "fusion":
        return run_fusion(args)
    raise SchemeError(f"unknown design target {args.what!r}; use 'dwell' or 'fusion'")
