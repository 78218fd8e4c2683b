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

    [vertical]             # optional; fixed (height aided) by default
    mode = "damped"
    time_constant = "100 s"
    damping = 0.7071

    [initial]              # optional initial errors (values and 1-sigma)
    attitude = ["10 arcsec", "10 arcsec", "60 arcsec"]
    velocity = "0.01 m/s"
    position = "10 m"

    [aiding.position]      # optional Kalman aiding (rinscov.linear.kalman): position fixes
    sigma = "10 m"         # 1-sigma per axis (east, north)
    interval = "12 h"
    start = "12 h"         # first fix (default: one interval)
    end = "72 h"           # no fix after (default: the duration)
    filter_sigma = "10 m"  # what the filter assumes (default: sigma)

    [aiding.zero_velocity] # velocity = 0 at mooring (same keys; sigma a speed)
    sigma = "0.01 m/s"
    interval = "10 s"
    end = "2 h"

    [aiding.depth]         # vertical position (free or damped vertical channel)
    sigma = "0.5 m"
    interval = "1 s"

    [aiding.filter]        # the filter's model (consider analysis); default: the truth
    imus = ["../imu/other.toml"]   # or imu = "..."; default: the scenario's
    sigma_scale = 0.5
    ignores = ["asym", "mis", "gyro_scale"]

    [aiding.filter.initial]   # initial 1-sigma the filter assumes (keys of [initial])
    attitude = "20 arcsec"

A measurement table may also be an array of tables (``[[aiding.position]]``)
when one kind comes with several patterns.

Referenced files are resolved relative to the scenario file and loaded with
:func:`rinscov.io.modelfiles.load_imu`, ``load_scheme`` and ``load_schedule``.
"""
import os
from typing import Any

from ..scenario import (
    AIDING_KINDS,
    Aiding,
    FilterModel,
    InitialErrors,
    Measurement,
    Scenario,
    VehicleMotion,
    VerticalChannel,
)
from .modelfiles import load_imu, load_schedule, load_scheme
from .tables import ModelFileError, at, build, check_keys, read_toml, reference, string
from .units import parse, parse_vector

_HEAD = ("name", "description", "imu", "imus", "scheme", "schedule", "policy", "latitude",
         "longitude", "height", "duration", "step", "output_step", "budget_times", "gauss_markov")
_VEHICLE = {"speed": "speed", "heading": "angle", "pitch": "angle", "roll": "angle"}
for _ax in ("yaw", "pitch", "roll"):
    _VEHICLE.update({f"{_ax}_amplitude": "angle", f"{_ax}_period": "time", f"{_ax}_phase": "angle"})
_VERTICAL = ("mode", "time_constant", "damping")
_INITIAL = {"attitude": "angle", "velocity": "speed", "position": "length"}
_AIDING = AIDING_KINDS + ("filter",)
_MEASUREMENT = ("sigma", "interval", "start", "end", "filter_sigma")
_SIGMA_KIND = {"position": "length", "depth": "length", "zero_velocity": "speed"}
_FILTER = ("imu", "imus", "sigma_scale", "ignores", "initial")


def load_scenario(path: str | os.PathLike[str], data: dict[str, Any] | None = None) -> Scenario:
    """:class:`~rinscov.scenario.Scenario` from a ``[scenario]`` file.

    Parameters
    ----------
    path : str, the file (referenced files are relative to it)
    data : dict or None, its parsed TOML when already read
    """
    data = read_toml(path) if data is None else data
    check_keys(data, ("scenario", "vehicle", "vertical", "initial", "aiding"), str(path), required=("scenario",))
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
        check_keys(data["vehicle"], _VEHICLE, wv)
        vk = {k: at(parse, v, _VEHICLE[k], f"{wv}.{k}") for k, v in data["vehicle"].items()}
        kw["vehicle"] = build(VehicleMotion, vk, wv)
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
        kw["vertical"] = build(VerticalChannel, zk, wz)
    if "initial" in data:
        wi = f"{path}: initial"
        check_keys(data["initial"], _INITIAL, wi)
        ik = {k: at(parse_vector, v, _INITIAL[k], f"{wi}.{k}") for k, v in data["initial"].items()}
        kw["initial"] = build(InitialErrors, ik, wi)
    if "aiding" in data:
        kw["aiding"] = _aiding(path, data["aiding"], kw.get("vertical", VerticalChannel()),
                               kw.get("vehicle", VehicleMotion()))
    return build(Scenario, kw, w)


def _aiding(path: str | os.PathLike[str], tab: dict[str, Any], vertical: VerticalChannel,
            vehicle: VehicleMotion) -> Aiding:
    """:class:`~rinscov.scenario.Aiding` from the ``[aiding]`` table."""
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
        for j, item in enumerate(items):
            wm = f"{wa}.{kind}" + (f"[{j}]" if isinstance(tab[kind], list) else "")
            check_keys(item, _MEASUREMENT, wm, required=("sigma", "interval"))
            mk: dict[str, object] = {"kind": kind}
            for k in _MEASUREMENT:
                if k in item:
                    unit = _SIGMA_KIND[kind] if k in ("sigma", "filter_sigma") else "time"
                    mk[k] = at(parse, item[k], unit, f"{wm}.{k}")
            meas.append(build(Measurement, mk, wm))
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
    return build(Aiding, {"measurements": tuple(meas), "filter": fm}, wa)
