"""Scenario files (``[scenario]`` TOML with units) -> :class:`rinscov.scenario.Scenario`.

Layout (every quantity a string with its unit; unknown keys are errors)::

    [scenario]
    name = "paper-joint"
    description = "..."
    imus = ["../imu/paper_imu1.toml", "../imu/paper_imu2.toml"]   # or imu = "..."
    schedule = "../schemes/joint_six_position.toml"   # or scheme = "...", or neither (strapdown)
    policy = "paper"                                  # joint only: paper, hold, latest, a table name
    latitude = "30 deg"
    longitude = "114 deg"
    height = "0 m"
    duration = "72 h"
    step = "1 s"
    output_step = "60 s"
    budget_times = ["1 h", "24 h", "72 h"]
    gauss_markov = true

    [vehicle]              # optional; at rest by default
    speed = "10 kn"
    heading = "45 deg"
    yaw_amplitude = "2 deg"
    yaw_period = "12 s"
    yaw_phase = "0 deg"    # likewise pitch_* and roll_*

    [vehicle.lever_arm]    # optional; every sensor at the reference point by default
    imu1 = ["0.5 m", "-2 m", "1 m"]   # IMU 1's centre of rotation in b (right, forward, up)
    imu2 = ["-0.5 m", "-2 m", "1 m"]
    log = ["0 m", "10 m", "-6 m"]     # the log / DVL transducer (needs [aids.log])
    compensated = true     # the navigation compensates the surveyed arms (false: one-point fusion)
    sigma = "5 mm"         # 1-sigma per axis of the survey error (error states when > 0)

    [vertical]             # optional; fixed (height aided) by default
    mode = "damped"
    time_constant = "100 s"
    damping = 0.7071
    order = 3              # damped only: 2 (default) or 3 (acceleration correction)

    [initial]              # optional initial errors (values and 1-sigma)
    attitude = ["10 arcsec", "10 arcsec", "60 arcsec"]
    velocity = "0.01 m/s"
    position = "10 m"

    [mounting]             # joint schedules only: each IMU's base turned in b (the hand-over error)
    imu2 = ["10 arcsec", "-5 arcsec", "20 arcsec"]

    [turntable.imu2.z]     # joint schedules only: IMU 2's turntable axis z (x, y, z as in its scheme)
    encoder_bias = "5 arcsec"         # the reading minus the true angle
    encoder_scale = "2 ppm"           # per radian of the axis angle (must repeat per cycle)
    encoder_harmonics = [[1, "3 arcsec", "-1 arcsec"]]   # [order, cos, sin] of the axis angle
    tilt = ["5 arcsec", "0 arcsec"]   # the axis turned about the other two axes (xyz order)

    [temperature]          # the IMUs above their calibration temperature (drives bias_per_kelvin)
    warmup_kelvin = 8.0    # K at t = 0, settling as exp(-t / warmup_time)
    warmup_time = "2 h"
    cycle_kelvin = 1.5     # K, a cycle of cycle_period and cycle_phase
    cycle_period = "24 h"
    cycle_phase = "0 deg"

    [aiding.position]      # optional Kalman aiding (rinscov.linear.kalman): position fixes
    sigma = "10 m"         # 1-sigma per axis (east, north)
    interval = "12 h"
    start = "12 h"         # first fix (default: one interval)
    end = "72 h"           # no fix after (default: the duration)
    filter_sigma = "10 m"  # what the filter assumes (default: sigma)
    outages = [["30 h", "40 h"]]   # no fix inside these intervals (GNSS outage)
    reset = false          # true: the position is set to the fix instead of filtered

    [aiding.zero_velocity] # velocity = 0 at mooring (same keys; sigma a speed)
    sigma = "0.01 m/s"
    interval = "10 s"
    end = "2 h"

    [aiding.depth]         # vertical position (free or damped vertical channel)
    sigma = "0.5 m"
    interval = "1 s"

    [aiding.velocity_log]  # the [aids.log] log / DVL, three log axes (needs [aids.log])
    interval = "1 s"
    sigma = "0.01 m/s"     # optional: default the log's noise / sqrt(interval) per axis

    [aiding]
    gate = 0.999           # chi-square innovation gate of the truth filter (default: none)

    [aiding.filter]        # the filter's model (consider analysis); default: the truth
    imus = ["../imu/other.toml"]   # or imu = "..."; default: the scenario's
    sigma_scale = 0.5
    ignores = ["asym", "mis", "gyro_scale"]

    [aiding.filter.initial]   # initial 1-sigma the filter assumes (keys of [initial])
    attitude = "20 arcsec"

    [navigation]           # optional; undamped by default
    horizontal = "external"          # one mode from t = 0: undamped, internal or external
    azimuth = "damped"               # optional: gyrocompass-type azimuth damping (external only)

    [[navigation.phases]]  # or a timeline of modes (instead of horizontal): first start 0,
    start = "0 h"          # strictly increasing, all before the end of the run
    horizontal = "undamped"
    [[navigation.phases]]
    start = "2 h"
    horizontal = "external"
    azimuth = "damped"     # optional per phase (default undamped)

    [navigation.internal]  # lead-network design (rinscov.damping.InternalNetwork)
    damping = 0.5          # damping ratio of the complex pair
    lag_time = "100 s"     # tau2 of (1 + s tau1) / (1 + s tau2)

    [navigation.external]  # reference-velocity damping (rinscov.damping.ExternalDamping)
    damping = 0.5          # damping ratio
    period = "84.4 min"    # natural period (default: the Schuler period of the place)

    [navigation.azimuth_loop]   # azimuth damping (rinscov.damping.AzimuthDamping)
    time_constant = "4 h"       # of the quasi-static heading-error decay

    [aids.log]             # the velocity log / DVL: the reference of external damping
    file = "../aids/em_log.toml"   # and the sensor of [aiding.velocity_log]

A measurement table may also be an array of tables (``[[aiding.position]]``)
when one kind comes with several patterns.

A ``[navigation]`` table names its mode (``horizontal`` or
``[[navigation.phases]]``, not both); external damping and
``[aiding.velocity_log]`` need ``[aids.log]``; a measurement's first update
must come before the end of the run;
a given ``[navigation.internal]`` design must exist at the scenario's
latitude (its lag time has an upper bound, see :mod:`rinscov.damping`).

Referenced files are resolved relative to the scenario file and loaded with
:func:`rinscov.io.modelfiles.load_imu`, ``load_scheme``, ``load_schedule``
and :func:`rinscov.io.aidfiles.load_log`.
"""
import dataclasses
import os
from typing import Any

from ..aids import VelocityLog
from ..damping import AzimuthDamping, DampingPhase, ExternalDamping, InternalNetwork, Navigation
from ..errors import RinscovError
from ..scenario import (
    AIDING_KINDS,
    VERTICAL_ORDERS,
    Aiding,
    FilterModel,
    InitialErrors,
    LeverArms,
    Measurement,
    Scenario,
    Temperature,
    VehicleMotion,
    VerticalChannel,
)
from ..turntable import AxisErrors, Turntable
from .aidfiles import load_log
from .modelfiles import load_imu, load_schedule, load_scheme
from .tables import ModelFileError, at, build, check_keys, expect_kind, read_toml, reference, string
from .units import parse, parse_vector

_HEAD = ("name", "description", "imu", "imus", "scheme", "schedule", "policy", "latitude",
         "longitude", "height", "duration", "step", "output_step", "budget_times", "gauss_markov")
_VEHICLE = {"speed": "speed", "heading": "angle", "pitch": "angle", "roll": "angle"}
for _ax in ("yaw", "pitch", "roll"):
    _VEHICLE.update({f"{_ax}_amplitude": "angle", f"{_ax}_period": "time", f"{_ax}_phase": "angle"})
_VERTICAL = ("mode", "time_constant", "damping", "order")
_INITIAL = {"attitude": "angle", "velocity": "speed", "position": "length"}
_AIDING = AIDING_KINDS + ("filter", "gate")
_MEASUREMENT = ("sigma", "interval", "start", "end", "filter_sigma", "outages", "reset")
_SIGMA_KIND = {"position": "length", "depth": "length", "zero_velocity": "speed", "velocity_log": "speed"}
_FILTER = ("imu", "imus", "sigma_scale", "ignores", "initial")
_TOP = ("scenario", "vehicle", "vertical", "initial", "aiding", "navigation", "aids", "mounting", "turntable",
        "temperature")
_TEMPERATURE = {"warmup_kelvin": None, "warmup_time": "time", "cycle_kelvin": None, "cycle_period": "time",
                "cycle_phase": "angle"}
_TURNTABLE = ("encoder_bias", "encoder_scale", "encoder_harmonics", "tilt")
_NAVIGATION = ("horizontal", "azimuth", "phases", "internal", "external", "azimuth_loop")
_PHASE = ("start", "horizontal", "azimuth")
_DESIGNS = {"internal": (InternalNetwork, {"damping": "ratio", "lag_time": "time"}),
            "external": (ExternalDamping, {"damping": "ratio", "period": "time"}),
            "azimuth_loop": (AzimuthDamping, {"time_constant": "time"})}
_DESIGN_FIELD = {"internal": "internal", "external": "external", "azimuth_loop": "azimuth"}
_DURATION = next(f.default for f in dataclasses.fields(Scenario) if f.name == "duration")


def _lever_arms(tab: object, n_imu: int, has_log: bool, where: str) -> LeverArms:
    """``[vehicle.lever_arm]`` -> :class:`LeverArms` (keys imu1.., log, compensated, sigma)."""
    imu_keys = tuple(f"imu{k + 1}" for k in range(n_imu))
    if isinstance(tab, dict):
        extra = [k for k in tab if k.startswith("imu") and k not in imu_keys and k[3:].isdigit()]
        if extra:
            raise ModelFileError(f"{where}.{extra[0]}: the scenario has {n_imu} IMU{'s' if n_imu > 1 else ''} "
                                 f"({', '.join(imu_keys)})")
    check_keys(tab, imu_keys + ("log", "compensated", "sigma"), where)
    assert isinstance(tab, dict)
    kw: dict[str, Any] = {}

    def arm(key: str) -> Any:
        v = tab[key]
        if not isinstance(v, list):
            raise ModelFileError(f"{where}.{key}: expected 3 lengths [right, forward, up] such as "
                                 "[\"0.5 m\", \"-2 m\", \"1 m\"]")
        return at(parse_vector, v, "length", f"{where}.{key}")
    given = [k for k in imu_keys if k in tab]
    if given:
        kw["imus"] = tuple(arm(k) if k in tab else [0.0, 0.0, 0.0] for k in imu_keys)
    if "log" in tab:
        if not has_log:
            raise ModelFileError(f"{where}.log: a log lever arm needs a log; name one in [aids.log] file = \"...\"")
        kw["log"] = arm("log")
    if "compensated" in tab:
        if not isinstance(tab["compensated"], bool):
            raise ModelFileError(f"{where}.compensated: expected true or false")
        kw["compensated"] = tab["compensated"]
    if "sigma" in tab:
        kw["sigma"] = at(parse, tab["sigma"], "length", f"{where}.sigma")
    keys = {k: f"{where}.{k}" for k in imu_keys + ("log", "compensated", "sigma")}
    return build(LeverArms, kw, where, keys)


def _mounting_keys(path: str | os.PathLike[str], n_imu: int) -> dict[str, str]:
    """Where a scenario's mounting and turntable errors come from in its file (for :func:`build`)."""
    keys = {"mounting": f"{path}: mounting", "turntable": f"{path}: turntable"}
    for k in range(n_imu):
        keys[f"mounting.imu{k + 1}"] = f"{path}: mounting.imu{k + 1}"
        keys[f"turntable.imu{k + 1}"] = f"{path}: turntable.imu{k + 1}"
        keys.update({f"turntable.imu{k + 1}.{a}": f"{path}: turntable.imu{k + 1}.{a}" for a in "xyz"})
    return keys


def _turntable(path: str | os.PathLike[str], tab: object, n_imu: int) -> tuple[Turntable, ...]:
    """``[turntable.imuK.<axis>]`` -> one :class:`~rinscov.turntable.Turntable` per IMU."""
    wt = f"{path}: turntable"
    ikeys = tuple(f"imu{k + 1}" for k in range(n_imu))
    if isinstance(tab, dict):
        extra = [k for k in tab if k.startswith("imu") and k not in ikeys and k[3:].isdigit()]
        if extra:
            raise ModelFileError(f"{wt}.{extra[0]}: the scenario has {n_imu} IMUs ({', '.join(ikeys)})")
    check_keys(tab, ikeys, wt)
    assert isinstance(tab, dict)
    out = []
    for ik in ikeys:
        sub = tab.get(ik, {})
        wi = f"{wt}.{ik}"
        check_keys(sub, ("x", "y", "z"), wi)
        axes = {}
        for a, spec in sub.items():
            wa = f"{wi}.{a}"
            check_keys(spec, _TURNTABLE, wa)
            kw: dict[str, Any] = {}
            for key in ("encoder_bias",):
                if key in spec:
                    kw[key] = at(parse, spec[key], "angle", f"{wa}.{key}")
            if "encoder_scale" in spec:
                kw["encoder_scale"] = at(parse, spec["encoder_scale"], "ratio", f"{wa}.encoder_scale")
            if "tilt" in spec:
                v = spec["tilt"]
                if not isinstance(v, list) or len(v) != 2:
                    raise ModelFileError(f"{wa}.tilt: expected 2 angles about the other two axes in xyz order, "
                                         "such as [\"5 arcsec\", \"-3 arcsec\"]")
                kw["tilt"] = tuple(at(parse, x, "angle", f"{wa}.tilt[{i}]") for i, x in enumerate(v))
            if "encoder_harmonics" in spec:
                hs = spec["encoder_harmonics"]
                form = ("expected a list of [order, cos amplitude, sin amplitude] such as "
                        "[[1, \"3 arcsec\", \"-1 arcsec\"], [2, \"1 arcsec\", \"0 arcsec\"]]")
                if not isinstance(hs, list) or not all(isinstance(h, list) and len(h) == 3 for h in hs):
                    raise ModelFileError(f"{wa}.encoder_harmonics: {form}")
                rows = []
                for i, h in enumerate(hs):
                    if isinstance(h[0], bool) or not isinstance(h[0], int):
                        raise ModelFileError(f"{wa}.encoder_harmonics[{i}]: the order must be an integer; {form}")
                    amp = [at(parse, x, "angle", f"{wa}.encoder_harmonics[{i}][{j + 1}]") for j, x in enumerate(h[1:])]
                    rows.append((h[0], float(amp[0]), float(amp[1])))
                kw["encoder_harmonics"] = tuple(rows)
            axes[a] = build(AxisErrors, kw, wa)
        out.append(Turntable(axes))
    return tuple(out)


def load_scenario(path: str | os.PathLike[str], data: dict[str, Any] | None = None) -> Scenario:
    """:class:`~rinscov.scenario.Scenario` from a ``[scenario]`` file.

    Parameters
    ----------
    path : str, the file (referenced files are relative to it)
    data : dict or None, its parsed TOML when already read
    """
    data = read_toml(path) if data is None else data
    expect_kind(data, path, "scenario")
    check_keys(data, _TOP, str(path), required=("scenario",))
    head = data["scenario"]
    w = f"{path}: scenario"
    check_keys(head, _HEAD, w, required=("name",))
    if ("imu" in head) == ("imus" in head):
        raise ModelFileError(f"{w}: give exactly one of imu = \"file\" or imus = [\"file\", ...]")
    rels = [head["imu"]] if "imu" in head else head["imus"]
    if not isinstance(rels, list) or not rels:
        raise ModelFileError(f"{w}.imus: expected a list of IMU file names")
    key = "imu" if "imu" in head else "imus"
    imus = tuple(load_imu(*reference(path, r, f"{w}.{key}", "imu")) for r in rels)
    if "scheme" in head and "schedule" in head:
        raise ModelFileError(f"{w}: give a scheme or a schedule, not both")
    scheme = schedule = None
    if "scheme" in head:
        scheme = load_scheme(*reference(path, head["scheme"], f"{w}.scheme", "scheme"))
    if "schedule" in head:
        schedule = load_schedule(*reference(path, head["schedule"], f"{w}.schedule", "schedule"))
    if "policy" in head and schedule is None:
        raise ModelFileError(f"{w}.policy: a fusion policy needs a schedule")
    kw: dict[str, Any] = dict(name=string(head, "name", w), description=string(head, "description", w, ""),
                              imus=imus, scheme=scheme, schedule=schedule,
                              policy=string(head, "policy", w, "paper"))
    for k, kind in (("latitude", "angle"), ("longitude", "angle"), ("height", "length"),
                    ("duration", "time"), ("step", "time"), ("output_step", "time")):
        if k in head:
            kw[k] = at(parse, head[k], kind, f"{w}.{k}")
    if "budget_times" in head:
        bt = head["budget_times"]
        if not isinstance(bt, list) or not bt:
            raise ModelFileError(f"{w}.budget_times: expected a list of times such as [\"1 h\", \"24 h\"]")
        kw["budget_times"] = tuple(at(parse, v, "time", f"{w}.budget_times[{i}]") for i, v in enumerate(bt))
    if "gauss_markov" in head:
        if not isinstance(head["gauss_markov"], bool):
            raise ModelFileError(f"{w}.gauss_markov: expected true or false")
        kw["gauss_markov"] = head["gauss_markov"]
    if "vehicle" in data:
        wv = f"{path}: vehicle"
        check_keys(data["vehicle"], tuple(_VEHICLE) + ("lever_arm",), wv)
        vk = {k: at(parse, v, _VEHICLE[k], f"{wv}.{k}") for k, v in data["vehicle"].items() if k != "lever_arm"}
        kw["vehicle"] = build(VehicleMotion, vk, wv)
        if "lever_arm" in data["vehicle"]:
            kw["lever_arms"] = _lever_arms(data["vehicle"]["lever_arm"], len(imus),
                                           isinstance(data.get("aids"), dict) and "log" in data["aids"],
                                           f"{wv}.lever_arm")
    if "mounting" in data:
        wm = f"{path}: mounting"
        tab = data["mounting"]
        mkeys = tuple(f"imu{k + 1}" for k in range(len(imus)))
        if isinstance(tab, dict):
            extra = [k for k in tab if k.startswith("imu") and k not in mkeys and k[3:].isdigit()]
            if extra:
                raise ModelFileError(f"{wm}.{extra[0]}: the scenario has {len(imus)} IMUs ({', '.join(mkeys)})")
        check_keys(tab, mkeys, wm)
        mo = []
        for k in mkeys:
            v = tab.get(k, ["0 arcsec", "0 arcsec", "0 arcsec"])
            if not isinstance(v, list) or len(v) != 3:
                raise ModelFileError(f"{wm}.{k}: expected 3 angles [about x, about y, about z] such as "
                                     "[\"10 arcsec\", \"-5 arcsec\", \"20 arcsec\"]")
            mo.append(tuple(at(parse_vector, v, "angle", f"{wm}.{k}")))
        kw["mounting"] = tuple(mo)
    if "turntable" in data:
        kw["turntable"] = _turntable(path, data["turntable"], len(imus))
    if "temperature" in data:
        wt = f"{path}: temperature"
        check_keys(data["temperature"], tuple(_TEMPERATURE), wt)
        tk: dict[str, Any] = {}
        for k, v in data["temperature"].items():
            tkind = _TEMPERATURE[k]
            if tkind is None:
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise ModelFileError(f"{wt}.{k}: expected a temperature difference in kelvin as a number, "
                                         f"such as 10.0, got {v!r}")
                tk[k] = float(v)
            else:
                tk[k] = at(parse, v, tkind, f"{wt}.{k}")
        kw["temperature"] = build(Temperature, tk, wt)
    if "vertical" in data:
        wz = f"{path}: vertical"
        tab = data["vertical"]
        check_keys(tab, _VERTICAL, wz)
        zk: dict[str, object] = {}
        if "mode" in tab:
            zk["mode"] = string(tab, "mode", wz)
        if "time_constant" in tab:
            zk["time_constant"] = at(parse, tab["time_constant"], "time", f"{wz}.time_constant")
        if "damping" in tab:
            zk["damping"] = at(parse, tab["damping"], "ratio", f"{wz}.damping")
        if "order" in tab:
            zk["order"] = _vertical_order(tab, zk.get("mode", VerticalChannel().mode), wz)
        kw["vertical"] = build(VerticalChannel, zk, wz)
    if "initial" in data:
        wi = f"{path}: initial"
        check_keys(data["initial"], _INITIAL, wi)
        ik = {k: at(parse_vector, v, _INITIAL[k], f"{wi}.{k}") for k, v in data["initial"].items()}
        kw["initial"] = build(InitialErrors, ik, wi)
    log_key = f"{path}: aids.log"
    if "aids" in data:
        kw["log"] = _aids(path, data["aids"])
    if "aiding" in data:
        kw["aiding"] = _aiding(path, data["aiding"], kw.get("vertical", VerticalChannel()),
                               kw.get("vehicle", VehicleMotion()), kw.get("log"), kw.get("duration", _DURATION))
    if "navigation" not in data:
        return build(Scenario, kw, w, _mounting_keys(path, len(imus)))
    nav, phase_keys = _navigation(path, data["navigation"])
    kw["navigation"] = nav
    external = [k for p, k in zip(nav.phases, phase_keys) if p.horizontal == "external"]
    if external and "log" not in kw:
        raise ModelFileError(f"{external[0]}.horizontal: external damping needs a velocity log as its "
                             "reference; give one in [aids.log] file = \"...\"")
    duration = kw.get("duration", _DURATION)
    late = [k for p, k in zip(nav.phases, phase_keys) if p.start >= duration]
    wn = f"{path}: navigation"
    keys = {"navigation": f"{late[0]}.start" if late else f"{wn}.phases", "log": log_key,
            "lag_time": f"{wn}.internal.lag_time", **_mounting_keys(path, len(imus))}
    sc = build(Scenario, kw, w, keys)
    if "internal" in data["navigation"]:
        try:                    # a stated design must exist, used or not (its lag time is bounded)
            sc.navigation.internal.design(sc.omega_s)
        except RinscovError as exc:
            raise ModelFileError(f"{wn}.internal.lag_time: {exc.message}") from None
    return sc


def _aids(path: str | os.PathLike[str], tab: dict[str, Any]) -> VelocityLog:
    """The velocity log named by ``[aids.log] file = "..."``."""
    wa = f"{path}: aids"
    check_keys(tab, ("log",), wa, required=("log",))
    check_keys(tab["log"], ("file",), f"{wa}.log", required=("file",))
    return load_log(*reference(path, tab["log"]["file"], f"{wa}.log.file", "log"))


def _navigation(path: str | os.PathLike[str], tab: dict[str, Any]) -> tuple[Navigation, list[str]]:
    """The :class:`~rinscov.damping.Navigation` of the ``[navigation]`` table,
    and the ``"FILE: table"`` of each phase (for later messages)."""
    wn = f"{path}: navigation"
    check_keys(tab, _NAVIGATION, wn)
    if ("horizontal" in tab) == ("phases" in tab):
        raise ModelFileError(f"{wn}: give exactly one of horizontal = \"undamped\" | \"internal\" | "
                             "\"external\" (one mode from t = 0) or [[navigation.phases]] tables (a timeline)"
                             + ("" if "horizontal" not in tab else ", not both"))
    if "horizontal" in tab:
        pk0: dict[str, Any] = {"start": 0.0, "horizontal": string(tab, "horizontal", wn)}
        if "azimuth" in tab:
            pk0["azimuth"] = string(tab, "azimuth", wn)
        phases = [build(DampingPhase, pk0, wn)]
        phase_keys = [wn]
    else:
        items = tab["phases"]
        if not isinstance(items, list) or not items:
            raise ModelFileError(f"{wn}.phases: expected one or more [[navigation.phases]] tables, "
                                 f"got {items!r:.40}")
        phases, phase_keys = [], []
        for i, item in enumerate(items):
            wp = f"{wn}.phases[{i + 1}]"
            check_keys(item, _PHASE, wp, required=("start", "horizontal"))
            pk = {"start": at(parse, item["start"], "time", f"{wp}.start"),
                  "horizontal": string(item, "horizontal", wp)}
            if "azimuth" in item:
                pk["azimuth"] = string(item, "azimuth", wp)
            phases.append(build(DampingPhase, pk, wp))
            phase_keys.append(wp)
    kw: dict[str, Any] = {"phases": tuple(phases)}
    for name, (cls, fields) in _DESIGNS.items():
        if name not in tab:
            continue
        if not isinstance(tab[name], dict):
            raise ModelFileError(f"{wn}.{name}: expected a table [navigation.{name}]")
        wd = f"{wn}.{name}"
        check_keys(tab[name], fields, wd)
        dk = {k: at(parse, v, fields[k], f"{wd}.{k}") for k, v in tab[name].items()}
        for k, v in dk.items():
            if not v > 0:
                raise ModelFileError(f"{wd}.{k}: expected a positive {'damping ratio' if k == 'damping' else 'time'}"
                                     f", got {tab[name][k]!r}")
        kw[_DESIGN_FIELD[name]] = build(cls, dk, wd)
    if "azimuth" in tab and "horizontal" not in tab:
        raise ModelFileError(f"{wn}.azimuth: with [[navigation.phases]], give azimuth in each phase")
    return build(Navigation, kw, wn), phase_keys


def _vertical_order(tab: dict[str, Any], mode: object, where: str) -> int:
    """``[vertical] order``: the integer 2 or 3, and only for the damped channel."""
    v = tab["order"]
    if isinstance(v, bool) or not isinstance(v, int) or v not in VERTICAL_ORDERS:
        raise ModelFileError(f"{where}.order: expected the integer 2 or 3 (the order of the damped loop), "
                             f"got {v!r:.40}")
    if mode in ("fixed", "free"):           # (an unknown mode is reported at vertical.mode)
        raise ModelFileError(f"{where}.order: a loop order applies to mode = \"damped\" only; the mode is "
                             f"{mode!r}; remove the order or give mode = \"damped\"")
    return v


def _aiding(path: str | os.PathLike[str], tab: dict[str, Any], vertical: VerticalChannel,
            vehicle: VehicleMotion, log: VelocityLog | None, duration: float) -> Aiding:
    """:class:`~rinscov.scenario.Aiding` from the ``[aiding]`` table (``log``
    the scenario's velocity log or None, ``duration`` its run length, s)."""
    wa = f"{path}: aiding"
    check_keys(tab, _AIDING, wa)
    meas = []
    for kind in AIDING_KINDS:
        if kind not in tab:
            continue
        items = tab[kind] if isinstance(tab[kind], list) else [tab[kind]]
        if kind == "depth" and vertical.mode == "fixed":
            raise ModelFileError(f"{wa}.depth: depth aiding needs [vertical] mode = \"free\" or \"damped\" "
                                 "(the fixed channel has no vertical error to observe)")
        if kind == "zero_velocity" and vehicle.speed != 0.0:
            raise ModelFileError(f"{wa}.zero_velocity: zero-velocity aiding needs a vehicle at rest "
                                 f"([vehicle] speed is {vehicle.speed:g} m/s)")
        if kind == "velocity_log" and log is None:
            raise ModelFileError(f"{wa}.velocity_log: velocity-log aiding needs the log's model; give one in "
                                 "[aids.log] file = \"...\"")
        for j, item in enumerate(items):
            wm = f"{wa}.{kind}" + (f"[{j}]" if isinstance(tab[kind], list) else "")
            required = ("interval",) if kind == "velocity_log" else ("sigma", "interval")
            check_keys(item, _MEASUREMENT, wm, required=required)
            mk: dict[str, object] = {"kind": kind, "sigma": None}
            for k in _MEASUREMENT:
                if k in item and k not in ("outages", "reset"):
                    unit = _SIGMA_KIND[kind] if k in ("sigma", "filter_sigma") else "time"
                    mk[k] = at(parse, item[k], unit, f"{wm}.{k}")
            if "outages" in item:
                mk["outages"] = _outages(item["outages"], f"{wm}.outages", duration)
            if "reset" in item:
                if not isinstance(item["reset"], bool):
                    raise ModelFileError(f"{wm}.reset: expected true or false, got {item['reset']!r:.40}")
                mk["reset"] = item["reset"]
            m = build(Measurement, mk, wm)
            if m.first > duration * (1.0 + 1e-12):
                k = "start" if m.start is not None else "interval"
                raise ModelFileError(f"{wm}.{k}: the first update at {m.first:g} s comes after the end of the "
                                     f"run ({duration:g} s); give a shorter {k} or a longer scenario.duration")
            if kind == "velocity_log" and m.sigma is None and log is not None and not all(log.noise > 0):
                raise ModelFileError(f"{wm}.sigma: without sigma the noise comes from the log's noise density, "
                                     f"which is zero on some axis ({log.noise} m/s/sqrt(Hz) in "
                                     f"{log.name!r}); give sigma, e.g. \"0.01 m/s\"")
            meas.append(m)
    if not meas:
        raise ModelFileError(f"{wa}: no measurement table; give at least one of "
                             f"{', '.join('[aiding.' + k + ']' for k in AIDING_KINDS)}")
    fk: dict[str, object] = {}
    if "filter" in tab:
        wf = f"{wa}.filter"
        ft = tab["filter"]
        check_keys(ft, _FILTER, wf)
        if "imu" in ft and "imus" in ft:
            raise ModelFileError(f"{wf}: give imu = \"file\" or imus = [\"file\", ...], not both")
        if "imu" in ft or "imus" in ft:
            key = "imu" if "imu" in ft else "imus"
            rels = [ft["imu"]] if key == "imu" else ft["imus"]
            if not isinstance(rels, list) or not rels:
                raise ModelFileError(f"{wf}.imus: expected a list of IMU file names")
            fk["imus"] = tuple(load_imu(*reference(path, r, f"{wf}.{key}", "imu")) for r in rels)
        if "sigma_scale" in ft:
            fk["sigma_scale"] = at(parse, ft["sigma_scale"], "ratio", f"{wf}.sigma_scale")
        if "ignores" in ft:
            ig = ft["ignores"]
            if not isinstance(ig, list) or not all(isinstance(v, str) for v in ig):
                raise ModelFileError(f"{wf}.ignores: expected a list of names such as [\"asym\", \"mis\"]")
            fk["ignores"] = tuple(ig)
        if "initial" in ft:
            wi = f"{wf}.initial"
            check_keys(ft["initial"], _INITIAL, wi)
            ik = {k: at(parse_vector, v, _INITIAL[k], f"{wi}.{k}") for k, v in ft["initial"].items()}
            fk["initial"] = build(InitialErrors, ik, wi)
        fm = build(FilterModel, fk, wf)
    else:
        fm = FilterModel()
    ak: dict[str, object] = {"measurements": tuple(meas), "filter": fm}
    if "gate" in tab:
        g = at(parse, tab["gate"], "ratio", f"{wa}.gate")
        if not 0.0 < g < 1.0:
            raise ModelFileError(f"{wa}.gate: expected a probability strictly between 0 and 1, such as 0.999 "
                                 f"or \"99.9 %\" (the chi-square quantile of the innovation gate), got {tab['gate']!r}")
        ak["gate"] = g
    return build(Aiding, ak, wa)


def _outages(value: object, where: str, duration: float) -> tuple[tuple[float, float], ...]:
    """``outages = [["30 h", "40 h"], ...]``: pairs of times inside the run."""
    if not isinstance(value, list) or not all(isinstance(o, list) and len(o) == 2 for o in value):
        raise ModelFileError(f"{where}: expected a list of [start, end] pairs such as [[\"30 h\", \"40 h\"]], "
                             f"got {value!r:.60}")
    out = []
    for j, (a, b) in enumerate(value):
        ta = at(parse, a, "time", f"{where}[{j}][0]")
        tb = at(parse, b, "time", f"{where}[{j}][1]")
        if not 0.0 <= ta < tb:
            raise ModelFileError(f"{where}[{j}]: an outage must end after it starts, got {a!r} to {b!r}")
        if tb > duration * (1.0 + 1e-12):
            raise ModelFileError(f"{where}[{j}]: the outage {a!r} to {b!r} reaches past the end of the run "
                                 f"({duration:g} s); give one inside the run")
        out.append((ta, tb))
    return tuple(out)
