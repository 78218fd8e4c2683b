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
from ..display import round_off, round_value, text_table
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
             f"(Schuler period {2 * math.pi / ws / 60:.2f} min at the initial place)"]
    headers = ["horizontal mode", "natural frequency |lambda| [rad/s]", "oscillation period [min]",
               "damping ratio [-]", "time constant [min]"]
    rows = []
    for mode, poles in damped_modes(sc):
        for r in poles:
            per = "real pole" if r.real else f"{r.oscillation_period / 60:.2f}"
            tc = "undamped" if abs(r.damping) < 1e-9 else f"{r.time_constant / 60:.2f}"
            rows.append([mode, f"{r.natural_frequency:.5e}", per, f"{r.damping:.4f}", tc])
    lines += text_table(headers, rows, indent="  ", width=16)
    lines.append("  (the Foucault coupling splits each damped Schuler pair in two that share the designed "
                 "damping on average; see docs/damping.md)")
    return "\n".join(lines)


def foucault_sentence(lat: float, h: float = 0.0) -> str:
    """The lines under the modes table that say why the eigen Schuler period
    is not the textbook one: the Earth rate's vertical component ``Omega sin
    L`` couples the east and north channels (Foucault) and splits the Schuler
    pair into ``w+- = w_F +- Omega sin L``, ``w_F = sqrt(w_s^2 + (Omega sin
    L)^2)`` (to first order ``w_s +- Omega sin L``); the eigen Schuler
    frequency is their mean ``w_F`` (``docs/design.md``).  The split is
    exact for ``R_M = R_N``; the ellipsoid widens it by a relative 1e-3 or
    less of ``Omega sin L`` (the quartic of :mod:`rinscov.linear.modes`).
    The periods printed are the table's (:func:`rinscov.linear.modes.modes`).

    Parameters
    ----------
    lat : float, rad
    h : float, m
    """
    from .. import earth
    from ..linear.modes import closed_form, modes
    by_name = {m.name: m for m in modes(lat, h)}
    ws = closed_form(lat, h)["schuler_textbook"][0]
    wz = earth.OMEGA_IE * abs(math.sin(lat))
    eig = by_name["Schuler"].period / 60.0
    book = 2 * math.pi / ws / 60.0
    plus, minus = by_name["Schuler+"].period / 60.0, by_name["Schuler-"].period / 60.0
    return (f"  Foucault coupling: Omega sin L = {wz:.4e} rad/s (the Earth rate's vertical component at "
            f"{math.degrees(lat):.4g} deg) splits the Schuler pair into\n"
            f"  w+- = w_F +- Omega sin L ({plus:.3f} and {minus:.3f} min; first order: w_s +- Omega sin L, "
            f"{2 * math.pi / (ws + wz) / 60.0:.3f} and {2 * math.pi / (ws - wz) / 60.0:.3f} min), so that the\n"
            f"  eigen Schuler period 2 pi / w_F = {eig:.3f} min, w_F = sqrt(w_s^2 + (Omega sin L)^2), is "
            f"{book - eig:.3f} min shorter than the\n"
            f"  textbook 2 pi / w_s = {book:.3f} min (w_s = {ws:.5e} rad/s)")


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
    out = [modes_table(lat, h) + foucault_sentence(lat, h)]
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
    headers = ["harmonic n", "period [s]", "largest gain, gyro [m per rad/s]", "largest gain, accel [m per m/s^2]"]
    cols = [[f"{r.harmonic:d}" for r in rows], [f"{r.period:.5g}" for r in rows],
            [f"{v:.4g}" for v in round_off([r.gain_gyro for r in rows])],
            [f"{v:.4g}" for v in round_off([r.gain_accel for r in rows])]]
    for k in range(n):
        tag = f"IMU{k + 1} " if n > 1 else ""
        headers += [f"{tag}position amplitude [m per deg/h]", f"{tag}position amplitude [m per ug]"]
        cols.append([f"{v:.4g}" for v in round_off([r.amp_gyro[k] for r in rows])])
        cols.append([f"{v:.4g}" for v in round_off([r.amp_accel[k] for r in rows])])
    out += text_table(headers, [[c[i] for c in cols] for i in range(len(rows))], left=0, indent="  ", width=14)
    out.append("  largest gain: of (dr_E, dr_N) per unit input at the harmonic; position amplitude: for the worst "
               "unit horizontal bias of each IMU")
    for k in range(n):
        res = dc[k]
        tag = f"IMU {k + 1}: " if n > 1 else ""
        horizontal = round_value(float(np.max(np.abs(res[:2, :2]))), 1.0)        # a fraction of a unit bias
        out.append(f"  {tag}unmodulated fraction of a unit bias (cycle mean): horizontal "
                   f"{horizontal:.3g}, vertical (z bias) {round_value(float(res[2, 2]), 1.0):.4g}")
    return "\n".join(out)
