"""``rinscov modes [FILE]``: the modes table of the static error dynamics and,
for a scheme, schedule or scenario file, the response at its cycle
harmonics.  File loading and text live here, so that
:mod:`rinscov.linear.modes` stays numeric."""
import math
from collections.abc import Callable
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from ..checks import FloatArray
from ..fusion import Selector
from ..io import kind_name, load
from ..linear.modes import ModesError, damped_modes, harmonic_response, modes_table
from ..scenario import Scenario
from ..schemes import JointSchedule, Scheme
from ..timeline import Timeline


def _target(path: str, obj: object) -> tuple[str, tuple[Timeline, ...], Callable[[ArrayLike], FloatArray] | None,
                                             float, FloatArray | tuple[()]]:
    """(label, timelines, weights, period, breaks) of a loaded scheme, schedule or scenario file."""
    kind = kind_name(obj)
    if kind == "scenario":
        obj = cast(Scenario, obj)       # what kind_name found (likewise below)
        if getattr(obj, "schedule", None) is not None:
            sel = cast(Selector, obj.selector)      # a joint scenario has a schedule and its selector
            return (f"schedule {cast(JointSchedule, obj.schedule).name!r}, policy {sel.policy_name!r}", sel.timelines,
                    sel.weights, sel.period, sel.boundaries(0.0, sel.period))
        if getattr(obj, "scheme", None) is not None:
            tl = Timeline(cast(Scheme, obj.scheme))
            return f"scheme {cast(Scheme, obj.scheme).name!r}", (tl,), None, tl.period, ()
        raise ModesError(f"{path}: a strapdown scenario has no rotation harmonics")
    if kind == "schedule":
        obj = cast(JointSchedule, obj)
        sel = Selector(obj, "paper" if any(t.name == "paper" for t in obj.tables) else "hold")
        return (f"schedule {obj.name!r}, policy {sel.policy_name!r}", sel.timelines, sel.weights, sel.period,
                sel.boundaries(0.0, sel.period))
    if kind == "scheme":
        obj = cast(Scheme, obj)
        tl = Timeline(obj)
        return f"scheme {obj.name!r}", (tl,), None, tl.period, ()
    raise ModesError(f"{path}: 'modes' takes a scheme, schedule or scenario file, not [{kind}]")


def _scenario_place(sc: object) -> tuple[float, float, FloatArray, float] | None:
    """(latitude rad, height m, C_nb, heading deg) of a loaded scenario, or None."""
    if not isinstance(sc, Scenario):
        return None
    C_nb = sc.vehicle.attitude(0.0)[0][0]
    return float(sc.latitude), float(sc.height), C_nb, math.degrees(sc.vehicle.heading)


def _damped_table(sc: Scenario) -> str:
    """The navigation block's modes for each horizontal damping mode of the scenario."""
    from ..damping import schuler_frequency
    ws = schuler_frequency(sc.latitude, sc.height)
    lines = [f"\nmodes of the navigation block at t = 0 with the scenario's damping "
             f"(Schuler period {2 * math.pi / ws / 60:.2f} min at the initial place)",
             f"  {'horizontal mode':<16s} {'|lambda| (rad/s)':>16s} {'period (min)':>13s} {'damping ratio':>14s} "
             f"{'time constant (min)':>20s}"]
    for mode, rows in damped_modes(sc):
        for r in rows:
            per = "real pole" if r.real else f"{r.oscillation_period / 60:.2f}"
            tc = "undamped" if abs(r.damping) < 1e-9 else f"{r.time_constant / 60:.2f}"
            lines.append(f"  {mode:<16s} {r.natural_frequency:16.5e} {per:>13s} {r.damping:14.4f} {tc:>20s}")
    lines.append("  (the Foucault coupling splits each damped Schuler pair in two that share the designed "
                 "damping on average; see docs/damping.md)")
    return "\n".join(lines)


def modes_report(target: str | None, lat_deg: float = 45.0) -> str:
    """Text of ``rinscov modes [FILE] --lat``: the modes table and, for a
    scheme, schedule or scenario file, the harmonic response of its cycle.
    A scenario file gives its own latitude, height and heading (``lat_deg``
    is then not used)."""
    if not abs(lat_deg) < 89.0:
        raise ModesError(f"latitude must be within +-89 deg, got {lat_deg}")
    lat, h, C_nb, heading = math.radians(float(lat_deg)), 0.0, None, 0.0
    obj = None if target is None else load(target)
    place = _scenario_place(obj)
    if place is not None:
        lat, h, C_nb, heading = place
    out = [modes_table(lat, h)]
    if isinstance(obj, Scenario) and not obj.navigation.undamped:
        out.append(_damped_table(obj))
    if target is None:
        out.append("(give a scheme, schedule or scenario file for the response at its cycle harmonics)")
        return "\n".join(out)
    label, tls, weights, T, breaks = _target(target, obj)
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
