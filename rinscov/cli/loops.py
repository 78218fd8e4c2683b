"""``rinscov loops [SCENARIO]``: the horizontal (Schuler) loop of one channel
in each damping mode (poles, damping, periods, steady-state responses) and,
with ``--plot``, its Bode plot and step responses.  Option handling and text
live here, so that :mod:`rinscov.linear.loops` stays numeric."""
import argparse
import math
from dataclasses import dataclass

import numpy as np

from .. import earth
from ..damping import HORIZONTAL_MODES, DampingError, ExternalDamping, InternalNetwork, Navigation, schuler_frequency
from ..errors import RinscovError

DEFAULT_LATITUDE = 30.5                 # deg, without a scenario
ACCEL_STEP = 1e-6 * earth.G0            # 1 ug, m/s^2
DRIFT_STEP = 0.01 * earth.DEG_PER_H     # 0.01 deg/h, rad/s
LOG_STEP = 0.1                          # m/s
STEP_LABELS = {"accel_bias": "accel bias 1 ug", "gyro_drift": "gyro drift 0.01 deg/h",
               "reference": "log error 0.1 m/s"}
STEP_SIZES = {"accel_bias": ACCEL_STEP, "gyro_drift": DRIFT_STEP, "reference": LOG_STEP}


class LoopsOptionError(RinscovError):
    """An option of ``rinscov loops`` that cannot be used (names the option)."""


@dataclass(frozen=True)
class LoopSetup:
    """What ``rinscov loops`` analyses: the place, the designs, the modes."""
    label: str
    latitude: float           # rad
    height: float             # m
    omega_s: float            # rad/s
    g: float                  # m/s^2
    navigation: Navigation
    modes: tuple[str, ...]


_OPTION_OF_KEY = {"damping": "--damping", "lag_time": "--lag-time", "period": "--period"}


def setup(args: argparse.Namespace) -> LoopSetup:
    """The analysis from the parsed options (a scenario file gives the place
    and its designs; options override them)."""
    modes = HORIZONTAL_MODES if args.mode == "all" else (args.mode,)
    if args.damping is not None and modes == ("undamped",):
        raise LoopsOptionError("sets the damping ratio of the internal and external designs; "
                               "use it with --mode internal, external or all", key="--damping")
    if args.lag_time is not None and "internal" not in modes:
        raise LoopsOptionError("sets the internal network's lag time; use it with --mode internal or all",
                               key="--lag-time")
    if args.period is not None and "external" not in modes:
        raise LoopsOptionError("sets the external loop's natural period; use it with --mode external or all",
                               key="--period")
    nav = Navigation()
    lat, h, label = math.radians(DEFAULT_LATITUDE), 0.0, "defaults"
    if args.scenario is not None:
        from ..io import kind_name, load
        from ..scenario import Scenario
        sc = load(args.scenario)
        if not isinstance(sc, Scenario):
            raise LoopsOptionError(f"'loops' expects a scenario file (or none), not [{kind_name(sc)}]",
                                   file=args.scenario)
        nav, lat, h, label = sc.navigation, float(sc.latitude), float(sc.height), f"scenario {sc.name!r}"
    if args.latitude is not None:
        if not abs(args.latitude) < 90.0:
            raise LoopsOptionError(f"expected a latitude within +-90 deg (exclusive), got {args.latitude:g} deg",
                                   key="--latitude")
        lat = math.radians(args.latitude)
    omega_s = schuler_frequency(lat, h)
    g = float(earth.gravity(lat, h))
    given = {k for k in ("damping", "lag_time", "period") if getattr(args, k) is not None}
    try:
        internal, external = nav.internal, nav.external
        if "internal" in modes and given & {"damping", "lag_time"}:
            internal = InternalNetwork(damping=args.damping if args.damping is not None else internal.damping,
                                       lag_time=args.lag_time if args.lag_time is not None else internal.lag_time)
        if "external" in modes and given & {"damping", "period"}:
            external = ExternalDamping(damping=args.damping if args.damping is not None else external.damping,
                                       period=args.period if args.period is not None else external.period)
        if "internal" in modes:
            internal.design(omega_s)
        if "external" in modes:
            external.gains(omega_s)
    except DampingError as exc:
        key = exc.key if exc.key in given else (sorted(given)[0] if given else None)
        where = _OPTION_OF_KEY[key] if key is not None else "--latitude"
        raise LoopsOptionError(exc.message, key=where) from None
    nav = Navigation(phases=nav.phases, internal=internal, external=external)
    return LoopSetup(label, lat, h, omega_s, g, nav, modes)


def _minutes(seconds: float) -> str:
    return "inf" if not math.isfinite(seconds) else f"{seconds / 60.0:.2f}"


def _pole_text(value: complex) -> str:
    if value.imag == 0.0:
        return f"{value.real:.4e}"
    return f"{value.real:.4e} +- {abs(value.imag):.4e}i"


def _num(v: float, fmt: str, unit: str) -> str:
    """``v`` (in ``unit``) formatted, round-off below the unit's floor
    printed as 0 (:func:`rinscov.display.unit_floor`)."""
    from ..display import round_value, unit_floor
    return format(round_value(v, 0.0, unit_floor(unit)), fmt)


def loops_report(s: LoopSetup) -> str:
    """Text of ``rinscov loops``: the place, the designs, the poles table and
    the steady-state table of the modes of ``s``."""
    from ..linear.loops import loop_parameters, poles, steady_state
    R = s.g / s.omega_s**2
    out = [f"horizontal (Schuler) loop, one channel, Earth rate neglected ({s.label}): latitude "
           f"{math.degrees(s.latitude):.4g} deg, height {s.height:g} m",
           f"  g = {s.g:.5f} m/s^2, R = g / w_s^2 = {R / 1000.0:.1f} km, Schuler frequency w_s = "
           f"{s.omega_s:.5e} rad/s, Schuler period {2 * math.pi / s.omega_s / 60.0:.2f} min"]
    params = {m: loop_parameters(m, s.navigation, s.omega_s, s.g) for m in s.modes}
    if "internal" in params:
        p = params["internal"]
        out.append(f"  internal: lead network (1 + s tau1)/(1 + s tau2), damping ratio {p['damping']:g}, "
                   f"tau2 = {p['tau2']:g} s -> tau1 = {p['tau1']:.1f} s, w_n = {p['natural_frequency']:.5e} rad/s, "
                   f"real pole {p['real_pole']:.4e} 1/s")
    if "external" in params:
        p = params["external"]
        out.append(f"  external: log damping, damping ratio {p['damping']:g}, natural period "
                   f"{2 * math.pi / p['natural_frequency'] / 60.0:.2f} min -> k1 = {p['k1']:.5e} 1/s, "
                   f"k2 = {p['k2']:.5g}")
    out.append("")
    out.append(f"  {'mode':<9s} {'pole [rad/s]':>26s} {'damping ratio [-]':>18s} {'natural period [min]':>21s} "
               f"{'oscillation period [min]':>25s} {'time constant [min]':>20s}")
    for m in s.modes:
        first = True
        for q in poles(m, s.navigation, s.omega_s, s.g):
            if q.value.imag < 0:
                continue
            nat = "-" if q.real else _minutes(q.period)
            out.append(f"  {m if first else '':<9s} {_pole_text(q.value):>26s} {q.damping:18.4f} {nat:>21s} "
                       f"{_minutes(q.oscillation_period):>25s} {_minutes(q.time_constant):>20s}")
            first = False
    out.append("  pole p = -zeta w_n +- i w_n sqrt(1 - zeta^2); natural period 2 pi / w_n, oscillation period "
               "2 pi / |Im p|, time constant 1 / |Re p|")
    out.append("")
    out.append("steady state after a step of each error (undamped: the mean of the Schuler oscillation)")
    out.append(f"  {'mode':<9s} {'step':<22s} {'tilt [arcsec]':>14s} {'velocity [m/s]':>15s} "
               f"{'position [m]':>13s} {'position rate [m/h]':>20s}")
    for m in s.modes:
        st = steady_state(m, s.navigation, s.omega_s, s.g)
        for k, i in enumerate(("accel_bias", "gyro_drift", "reference")):
            name = m if k == 0 else ""
            if i == "reference" and m != "external":
                out.append(f"  {name:<9s} {STEP_LABELS[i]:<22s} {'(the log is not used in this mode)':>42s}")
                continue
            u = STEP_SIZES[i]
            tilt = st[i]["tilt"].value * u / earth.ARCSEC
            vel = st[i]["velocity"].value * u
            pos = st[i]["position"]
            pos_txt = _num(pos.value * u, "13.4g", "m") if pos.kind == "constant" else f"{'grows':>13s}"
            rate = pos.value * u * 3600.0 if pos.kind == "ramp" else 0.0
            out.append(f"  {name:<9s} {STEP_LABELS[i]:<22s} {_num(tilt, '14.4g', 'arcsec')} "
                       f"{_num(vel, '15.4g', 'm/s')} {pos_txt} {_num(rate, '20.4g', 'm/h')}")
    out.append(f"  tilt: level error phi (rad -> arcsec); velocity, position: computed minus true; "
               f"1 ug = {ACCEL_STEP:.4e} m/s^2, 0.01 deg/h = {DRIFT_STEP:.4e} rad/s; "
               "a growing position error is given by its rate")
    return "\n".join(out)


def plot(s: LoopSetup, path: str) -> str:
    """Write the loop figure of ``s`` to ``path`` (PNG, atomically)."""
    from ..linear.loops import bode, step_response
    from ..report.figures import save_png
    from ..report.loopfigures import loop_figure
    w = np.logspace(math.log10(s.omega_s) - 2.0, math.log10(s.omega_s) + 2.0, 801)
    t = np.linspace(0.0, 4.0 * 2.0 * math.pi / s.omega_s, 1601)
    bd, vs, ps = {}, {}, {}
    for m in s.modes:
        if m == "external":
            bd[m] = bode(m, s.navigation, s.omega_s, s.g, "reference", "velocity", w)
        tv, yv = step_response(m, s.navigation, s.omega_s, s.g, "accel_bias", "velocity", t)
        vs[m] = (tv, yv * ACCEL_STEP)
        tp, yp = step_response(m, s.navigation, s.omega_s, s.g, "gyro_drift", "position", t)
        ps[m] = (tp, yp * DRIFT_STEP)
    fig = loop_figure(bd, vs, ps, s.omega_s, s.modes,
                      title=f"horizontal loop, one channel ({s.label}, latitude {math.degrees(s.latitude):.4g} deg)")
    return save_png(fig, path)


def run(args: argparse.Namespace) -> int:
    """``rinscov loops``: print the table and, with ``--plot``, write the
    figure; ``args`` are the parsed arguments; returns the exit status."""
    if args.plot is not None and not args.plot.lower().endswith(".png"):
        raise LoopsOptionError(f"expected a .png file, got {args.plot!r}", key="--plot")
    if args.plot:
        from ..atomic import check_writable
        try:
            check_writable(args.plot)
        except RinscovError as exc:
            raise RinscovError(exc.message, file=args.plot, key="--plot") from None
    s = setup(args)
    print(loops_report(s))
    if args.plot:
        plot(s, args.plot)
        print(f"  written: {args.plot}")
    return 0
