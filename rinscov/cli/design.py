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
import math
from dataclasses import fields, replace

import numpy as np

from .. import design
from ..linear.modes import ModesError, harmonic_response, modes_table
from ..schemes import SchemeError, Stop


def _symbolic_scheme(path):
    """The scheme of ``path`` with its derived dwells made free again, and
    the file's ``[derive] null`` list (or None)."""
    from ..io import kind_of, load, read_toml
    if kind_of(path) != "scheme":
        raise SchemeError(f"{path}: 'design dwell' takes a [scheme] file")
    data = read_toml(path)
    scheme = load(path)
    derived = {s.get("symbol") for s in data.get("segment", []) if s.get("stop") == "derive"}
    null = data.get("derive", {}).get("null")
    if not derived:
        return scheme, scheme, None
    segs = tuple(replace(s, duration=math.nan) if isinstance(s, Stop) and s.symbol in derived else s
                 for s in scheme.segments)
    return replace(scheme, segments=segs), scheme, tuple(null) if null else None


def run_dwell(args):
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
            print(f"  the file's derivation: {k} = {v:.9g} s (design - derivation = "
                  f"{res.dwells[k] - v:.3g} s)")
    return 0


def _fusion_inputs(path):
    from ..io import kind_of, load
    kind = kind_of(path)
    if kind == "schedule":
        return load(path), None, None
    if kind == "scenario":
        sc = load(path)
        if getattr(sc, "schedule", None) is None:
            raise SchemeError(f"{path}: 'design fusion' needs a scenario with a joint schedule")
        return sc.schedule, tuple(sc.imus), sc
    raise SchemeError(f"{path}: 'design fusion' takes a [schedule] or [scenario] file, not [{kind}]")


def _scenario_kw(sc):
    """The fields of a scenario that the propagations of a design keep."""
    skip = {"name", "imus", "scheme", "schedule", "policy", "latitude", "duration", "description"}
    return {f.name: getattr(sc, f.name) for f in fields(sc) if f.name not in skip}


POSITION_OBJECTIVES = {"position": "sigma", "position_det": "deterministic"}


def run_fusion(args):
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
        res = design.design_fusion_position(schedule, imus, POSITION_OBJECTIVES[objective], at=at,
                                            latitude=scenario.latitude, scenario_kw=_scenario_kw(scenario))
        print(res.to_text())
        return 0
    res = design.design_fusion(schedule, objective=objective, imus=imus)
    print(res.to_text())
    if imus is None:
        print("  (no IMU error sets: unit white noise and unit biases per IMU; give a scenario "
              "file for the sensors' values)")
        return 0
    at = max(scenario.budget_times)
    kw = _scenario_kw(scenario)
    print(f"  horizontal position error at {at / 3600:g} h (linear model, stated values; 1-sigma):")
    for name, pol in [(res.policy.name, res.policy)] + [(p, p) for p in res.comparison]:
        det, sig = design.position_error(schedule, imus, pol, at, scenario.latitude, kw)
        print(f"    {name:<24s} {det:10.1f} m  {sig:10.1f} m")
    return 0


def run(args):
    """Entry point of ``rinscov design``; returns the exit status."""
    if args.what == "dwell":
        return run_dwell(args)
    if args.what == "fusion":
        return run_fusion(args)
    raise SchemeError(f"unknown design target {args.what!r}; use 'dwell' or 'fusion'")


# ------------------------------------------------------------ modes command
# File loading for `rinscov modes` lives here, so that rinscov.linear.modes stays a
# numeric module.
def _target(path):
    """(label, timelines, weights, period, breaks) of a scheme, schedule or scenario file."""
    from ..fusion import Selector
    from ..io import kind_of, load
    from ..timeline import Timeline
    kind = kind_of(path)
    obj = load(path)
    if kind == "scenario":
        if getattr(obj, "schedule", None) is not None:
            sel = Selector(obj.schedule, obj.policy)
            return (f"schedule {obj.schedule.name!r}, policy {sel.policy_name!r}", sel.timelines, sel.weights,
                    sel.period, sel.boundaries(0.0, sel.period))
        if getattr(obj, "scheme", None) is not None:
            tl = Timeline(obj.scheme)
            return f"scheme {obj.scheme.name!r}", (tl,), None, tl.period, ()
        raise ModesError(f"{path}: a strapdown scenario has no rotation harmonics")
    if kind == "schedule":
        sel = Selector(obj, "paper" if any(t.name == "paper" for t in obj.tables) else "hold")
        return (f"schedule {obj.name!r}, policy {sel.policy_name!r}", sel.timelines, sel.weights, sel.period,
                sel.boundaries(0.0, sel.period))
    if kind == "scheme":
        tl = Timeline(obj)
        return f"scheme {obj.name!r}", (tl,), None, tl.period, ()
    raise ModesError(f"{path}: 'modes' takes a scheme, schedule or scenario file, not [{kind}]")


def _scenario_place(path):
    """(latitude rad, height m, C_nb, heading deg) of a scenario file, or None."""
    from ..io import kind_of, load
    if path is None or kind_of(path) != "scenario":
        return None
    sc = load(path)
    C_nb = sc.vehicle.attitude(0.0)[0][0]
    return float(sc.latitude), float(sc.height), C_nb, math.degrees(sc.vehicle.heading)


def modes_report(target, lat_deg=45.0):
    """Text of ``rinscov modes [FILE] --lat``: the modes table and, for a
    scheme, schedule or scenario file, the harmonic response of its cycle.
    A scenario file gives its own latitude, height and heading (``lat_deg``
    is then not used)."""
    if not abs(lat_deg) < 89.0:
        raise ModesError(f"latitude must be within +-89 deg, got {lat_deg}")
    lat, h, C_nb, heading = math.radians(float(lat_deg)), 0.0, None, 0.0
    place = _scenario_place(target)
    if place is not None:
        lat, h, C_nb, heading = place
    out = [modes_table(lat, h)]
    if target is None:
        out.append("(give a scheme, schedule or scenario file for the response at its cycle harmonics)")
        return "\n".join(out)
    label, tls, weights, T, breaks = _target(target)
    rows, dc = harmonic_response(tls, lat, weights, T, h=h, C_nb=C_nb, breaks=breaks)
    n = len(tls)
    out.append(f"\nresponse to modulated constant biases, {label}, cycle {T:g} s, at rest, "
               f"heading {heading:g} deg")
    head = f"  {'n':>3s} {'period':>10s} {'|G| gyro':>11s} {'|G| accel':>11s}"
    for k in range(n):
        tag = f"IMU{k + 1} " if n > 1 else ""
        head += f" {tag + 'm/(deg/h)':>15s} {tag + 'm/ug':>12s}"
    out.append(head)
    for r in rows:
        line = f"  {r.harmonic:3d} {r.period:9.5g}s {r.gain_gyro:11.4g} {r.gain_accel:11.4g}"
        for k in range(n):
            line += f" {r.amp_gyro[k]:15.4g} {r.amp_accel[k]:12.4g}"
        out.append(line)
    out.append("  |G|: largest gain into (dr_E, dr_N), m per rad/s (gyro) and m per m/s^2 (accel); "
               "amplitudes for the worst unit horizontal bias of each IMU")
    for k in range(n):
        res = dc[k]
        tag = f"IMU {k + 1}: " if n > 1 else ""
        out.append(f"  {tag}unmodulated fraction of a unit bias (cycle mean): horizontal "
                   f"{float(np.max(np.abs(res[:2, :2]))):.3g}, vertical (z bias) {res[2, 2]:.4g}")
    return "\n".join(out)
