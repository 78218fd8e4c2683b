"""Sweeps that exploit linearity: a scenario's errors over a grid of
parameter values, and several scenarios side by side.

Two kinds of parameter
----------------------
* **Sensor-error values** (:data:`IMU_TERMS`: ``imu1.gyro_bias_x``,
  ``imu2.accel_scale_y``, ``imu1.gyro_arw_z``, ``imu1.accel_mis``, ...).
  The linear model's deterministic error is linear in the constant error
  values, and its variance is a sum of independent contributions, each
  proportional to the square of a sigma or of a noise density.  So a sweep
  over such values is **not propagated again**: :func:`responses` propagates
  the scenario once and returns, at the output times, the response ``r_e``
  of the nine outputs to one unit of each swept value ``e`` (the column
  ``H Phi(t, 0) e_j`` of its state ``j``), the variance per unit sigma^2
  ``c_e`` (``(H Phi e_j)^2`` for a constant; ``diag(H Q_e H^T)`` of its noise
  at unit density for white noise, random walks and the Gauss-Markov
  driving noise, plus the initial stationary part of a Gauss-Markov state),
  and the outputs of everything else, ``y_rest`` and ``v_rest``.  A sweep
  point with values ``x_e`` is then

      y = y_rest + sum_e x_e r_e,      var = v_rest + sum_e x_e^2 c_e

  (:meth:`Responses.evaluate`).  Nothing is subtracted: the swept values'
  own contributions are kept out of ``y_rest`` and ``v_rest`` (their states
  start at zero there, their noise sources run in groups of their own, one
  per axis), so a point is as accurate as a propagation of it.  Noise on the
  axes of a split triad that are not swept is added to ``v_rest`` with the
  scenario's values.
* **Dynamics** (:data:`DYNAMICS`: latitude, speed, heading, scheme, fusion
  policy, the damping designs, the vertical loop, a Gauss-Markov
  correlation time): every value changes the error model, so each point is
  one propagation (:func:`rinscov.linear.propagate.propagate_scenario` at
  the output times, without keeping the covariance), or, when sensor-error
  values are swept too, one :func:`responses` per dynamics point.

The points are the Cartesian product of the axes, in C order (the last
axis fastest).  Propagations run in this process, on local worker
processes or on a Dask cluster (:mod:`rinscov.parallel`); their results do
not depend on where they ran.

Units: SI inside (rad, m/s, rad/s, m/s^2, rad/sqrt(s), ...); an
:class:`Axis` carries the unit its values are printed in.  The outputs are
those of :data:`rinscov.linear.errormodel.OUTPUTS` (m, m/s, rad).
"""
import csv
import io
import itertools
import json
import math
import os
import re
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, TypeAlias, cast

import numpy as np
from numpy.typing import ArrayLike

from . import earth, parallel
from .atomic import atomic_write, write_atomic
from .checks import FloatArray
from .errors import RinscovError
from .imu import OFF_DIAGONAL, PARAMETERS, ImuErrors, SensorErrors
from .linear.errormodel import OUTPUTS, ErrorModel, NoiseSource
from .linear.propagate import propagate_scenario, run
from .scenario import Scenario
from .schemes import JointSchedule, Scheme


class SweepError(RinscovError):
    """A sweep that cannot be run: an unknown key, a value of the wrong kind,
    a parameter the scenario does not use."""


DYNAMICS: dict[str, str] = {
    "latitude": "angle",
    "speed": "speed",
    "heading": "angle",
    "scheme": "scheme",
    "policy": "policy",
    "navigation.internal.damping": "ratio",
    "navigation.internal.lag_time": "time",
    "navigation.external.damping": "ratio",
    "navigation.external.period": "time",
    "navigation.azimuth_loop.time_constant": "time",
    "vertical.time_constant": "time",
    "vertical.damping": "ratio",
}
"""Keys that change the error model (each point is one propagation) and the
kind of their values: a unit kind of :data:`rinscov.io.units.KINDS`,
``scheme`` (a scheme or joint-schedule file) or ``policy`` (a fusion
policy name).  Besides these, ``imu<k>.<sensor>_correlation_time``."""

IMU_TERMS: dict[str, dict[str, str]] = {
    "gyro": {"bias": "rate", "scale": "ratio", "asym": "ratio", "mis": "angle", "arw": "arw",
             "random_walk": "rrw", "bias_instability": "rate", "correlation_time": "time"},
    "accel": {"bias": "accel", "scale": "ratio", "asym": "ratio", "mis": "angle", "vrw": "vrw",
              "random_walk": "arw_accel", "bias_instability": "accel", "correlation_time": "time"},
}
"""Sensor-error terms of ``imu<k>.<sensor>_<term>[_<axis>]`` keys and the
unit kind of their values.  ``bias``, ``scale``, ``asym`` take an axis
``_x``, ``_y``, ``_z``, ``mis`` a pair ``_xy`` ... ``_zy`` (sensor, input);
``arw`` (gyro), ``vrw`` (accelerometer), ``random_walk`` and
``bias_instability`` an axis; without one, the value is given to every axis
(every pair).  ``asym`` is rinscov's half-difference.  ``correlation_time``
(of the Gauss-Markov bias) changes the dynamics of the error model: it is
swept by propagating each value."""

_NOISE_TERMS = {"arw": "white", "vrw": "white", "random_walk": "random_walk",
                "bias_instability": "bias_instability"}
_CONST_TERMS = ("bias", "scale", "asym", "mis")
_IMU_KEY = re.compile(r"imu([0-9]+)\.(gyro|accel)_([a-z_]+?)(?:_(x|y|z|xy|xz|yx|yz|zx|zy))?")
START_SECONDS = 1.5
"""Wall time to start a sweep worker process (spawn, the import of the
linear model, loading its compiled kernels), s; ``scripts/bench_sweep.py``
measures it."""


@dataclass(frozen=True)
class Element:
    """One elementary sensor-error value of an IMU.

    Parameters
    ----------
    imu : int, 0-based IMU index
    sensor : {"gyro", "accel"}
    term : {"const", "white", "random_walk", "bias_instability"}
    index : int, the parameter index in :data:`rinscov.imu.PARAMETERS` (0..14)
        for ``const``, else the axis (0..2)
    """
    imu: int
    sensor: str
    term: str
    index: int

    @property
    def name(self) -> str:
        """``imu1.gyro_bias_x``, ``imu1.gyro_arw_x``, ``imu2.accel_bias_instability_z``."""
        head = f"imu{self.imu + 1}.{self.sensor}_"
        if self.term == "const":
            return head + PARAMETERS[self.index]
        term = {"white": "arw" if self.sensor == "gyro" else "vrw"}.get(self.term, self.term)
        return f"{head}{term}_{'xyz'[self.index]}"

    def value(self, imu: ImuErrors) -> float:
        """This element's value in the IMU set ``imu``, SI.

        Parameters
        ----------
        imu : ImuErrors
        """
        se: SensorErrors = getattr(imu, self.sensor)
        if self.term == "const":
            return float(se.deterministic[self.index])
        return float(getattr(se, self.term)[self.index])


@dataclass(frozen=True)
class Parameter:
    """What a sweep key changes.

    Parameters
    ----------
    key : str, as given (``latitude``, ``imu1.gyro_bias_x``, ...)
    kind : str, the unit kind of its values (:data:`rinscov.io.units.KINDS`),
        or ``scheme``, ``policy``
    elements : tuple of Element, the sensor-error values set to each value
        (empty for a dynamics key); a linear key's outputs are linear in them
    """
    key: str
    kind: str
    elements: tuple[Element, ...] = ()

    @property
    def linear(self) -> bool:
        """True for sensor-error values (no propagation per value)."""
        return bool(self.elements)

    @property
    def noise(self) -> bool:
        """True when the values are sigmas or densities (never negative)."""
        return any(e.term != "const" for e in self.elements) or self.key.endswith("correlation_time")


def parameter(key: str, scenario: Scenario) -> Parameter:
    """The :class:`Parameter` of sweep key ``key`` for ``scenario``.

    Parameters
    ----------
    key : str
        A key of :data:`DYNAMICS` or ``imu<k>.<sensor>_<term>[_<axis>]``
        (:data:`IMU_TERMS`).
    scenario : Scenario
        The scenario swept: the key must name something it has and uses.

    Returns
    -------
    Parameter

    Raises
    ------
    SweepError
        For an unknown key or one the scenario does not use (its message
        says what was expected).
    """
    if key in DYNAMICS:
        _check_used(key, scenario)
        return Parameter(key, DYNAMICS[key])
    m = _IMU_KEY.fullmatch(key)
    if m is None or m.group(3) not in IMU_TERMS[m.group(2)]:
        raise SweepError(f"unknown sweep key {key!r}; expected one of {', '.join(DYNAMICS)}, or "
                         "imu<k>.<gyro|accel>_<term>[_<axis>] with a term of gyro: "
                         f"{', '.join(IMU_TERMS['gyro'])}; accel: {', '.join(IMU_TERMS['accel'])} "
                         "(e.g. imu1.gyro_bias_x, imu2.accel_scale_y, imu1.gyro_arw_z)", key=key)
    k, sensor, term, axis = int(m.group(1)) - 1, m.group(2), m.group(3), m.group(4)
    if not 0 <= k < scenario.n_imu:
        raise SweepError(f"the scenario {scenario.name!r} has {scenario.n_imu} IMU(s): imu1"
                         + (f" to imu{scenario.n_imu}" if scenario.n_imu > 1 else ""), key=key)
    kind = IMU_TERMS[sensor][term]
    pairs = ["xyz"[i] + "xyz"[j] for i, j in OFF_DIAGONAL]
    if term == "correlation_time":
        if axis is not None:
            raise SweepError("a correlation time has no axis: give imu<k>.<sensor>_correlation_time", key=key)
        _check_gauss_markov(key, scenario, k, sensor)
        return Parameter(key, kind)
    if term == "mis":
        if axis is not None and axis not in pairs:
            raise SweepError(f"a misalignment takes a pair (sensor, input) of {', '.join(pairs)}, got {axis!r}",
                             key=key)
        names = [f"mis_{p}" for p in ([axis] if axis else pairs)]
    elif axis is not None and len(axis) != 1:
        raise SweepError(f"{term} takes an axis x, y or z, got {axis!r}", key=key)
    else:
        names = [f"{term}_{a}" for a in ([axis] if axis else "xyz")]
    if term in _CONST_TERMS:
        return Parameter(key, kind, tuple(Element(k, sensor, "const", PARAMETERS.index(n)) for n in names))
    if term == "bias_instability":
        _check_gauss_markov(key, scenario, k, sensor, need_states=False)
    return Parameter(key, kind, tuple(Element(k, sensor, _NOISE_TERMS[term], "xyz".index(n[-1])) for n in names))


def _check_gauss_markov(key: str, scenario: Scenario, k: int, sensor: str, need_states: bool = True) -> None:
    if not scenario.gauss_markov:
        raise SweepError("the scenario does not model Gauss-Markov bias states (gauss_markov = false): the value "
                         "would change nothing", key=key)
    if need_states and not np.any(getattr(scenario.imus[k], sensor).bias_instability > 0):
        raise SweepError(f"IMU {k + 1} states no {sensor} bias_instability, so its correlation time is unused",
                         key=key)


def _check_used(key: str, sc: Scenario) -> None:
    """Refuse a dynamics key that would change nothing in ``sc``."""
    nav = sc.navigation
    unused = {
        "policy": (sc.schedule is None, "a fusion policy needs a joint schedule"),
        "navigation.internal.damping": ("internal" not in nav.uses, "no navigation phase is internally damped"),
        "navigation.internal.lag_time": ("internal" not in nav.uses, "no navigation phase is internally damped"),
        "navigation.external.damping": ("external" not in nav.uses, "no navigation phase is externally damped"),
        "navigation.external.period": ("external" not in nav.uses, "no navigation phase is externally damped"),
        "navigation.azimuth_loop.time_constant": (not nav.azimuth_used, "no navigation phase damps the azimuth"),
        "vertical.time_constant": (sc.vertical.mode != "damped", f"the vertical channel is {sc.vertical.mode!r}, "
                                   "not damped"),
        "vertical.damping": (sc.vertical.mode != "damped", f"the vertical channel is {sc.vertical.mode!r}, "
                             "not damped"),
    }
    bad, why = unused.get(key, (False, ""))
    if bad:
        raise SweepError(f"the scenario {sc.name!r} does not use it ({why}): sweeping it would change nothing",
                         key=key)


@dataclass(frozen=True)
class Axis:
    """One swept key and its values.

    Parameters
    ----------
    key : str, a sweep key (:func:`parameter`), or for :func:`compare` one
        of ``scenario``, ``scheme``, ``imu``
    values : tuple
        SI floats for a unit kind; :class:`~rinscov.schemes.Scheme` or
        :class:`~rinscov.schemes.JointSchedule` for ``scheme``; policy names
        for ``policy``; for :func:`compare`, the scenarios, schemes or IMU
        sets (tuples of :class:`~rinscov.imu.ImuErrors`)
    labels : tuple of str, one per value, as printed (``"0.001 deg/h"``,
        a scheme's name)
    unit : str, the unit numeric values are printed in (``"deg/h"``; ``""``:
        dimensionless or not numeric)
    scale : float, SI value of one ``unit`` (printed value = value / scale)
    """
    key: str
    values: tuple[Any, ...]
    labels: tuple[str, ...]
    unit: str = ""
    scale: float = 1.0

    def __post_init__(self) -> None:
        if not self.values:
            raise SweepError("no values to sweep", key=self.key)
        if len(self.labels) != len(self.values):
            raise SweepError(f"{len(self.values)} values but {len(self.labels)} labels", key=self.key)
        if self.numeric and not all(math.isfinite(v) for v in self.values):
            raise SweepError(f"values must be finite, got {self.values}", key=self.key)
        if not (math.isfinite(self.scale) and self.scale > 0):
            raise SweepError(f"the unit scale must be positive, got {self.scale!r}", key=self.key)

    @property
    def numeric(self) -> bool:
        """True when the values are numbers."""
        return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in self.values)

    @property
    def printed(self) -> FloatArray | None:
        """The values in :attr:`unit` (to 12 significant digits: the numbers
        as written, not their round trip through SI), (n,), or None when not
        numeric."""
        if not self.numeric:
            return None
        return np.array([float(f"{v / self.scale:.12g}") for v in self.values])

    @property
    def column(self) -> str:
        """Machine name of its CSV column: ``<key>_<unit>`` (``latitude_deg``) or ``<key>``."""
        return f"{self.key}_{self.unit}" if self.unit and self.numeric else self.key


# ======================================================== changing a scenario
def variant(scenario: Scenario, changes: Sequence[tuple[str, Any]] = (),
            imus: Sequence[ImuErrors] | None = None) -> Scenario:
    """The scenario with the sweep keys' values of ``changes`` (and the IMU
    sets ``imus``) put in.

    Parameters
    ----------
    scenario : Scenario
    changes : sequence of (key, value)
        Sweep keys (:func:`parameter`) and values: SI floats, a Scheme or
        JointSchedule for ``scheme``, a name for ``policy``.  A single
        scheme on a joint scenario keeps its first IMU set; a joint schedule
        needs one IMU set per member.
    imus : sequence of ImuErrors or None
        IMU sets replacing the scenario's: one per IMU (of the new scheme or
        schedule, when ``changes`` has one), or one given to every IMU.

    Returns
    -------
    Scenario
    """
    sc = scenario
    kw: dict[str, Any] = {}
    rotation = dict(changes).get("scheme")
    count = (len(rotation.schemes) if isinstance(rotation, JointSchedule) else 1 if isinstance(rotation, Scheme)
             else sc.n_imu)
    given = tuple(imus) if imus is not None else None
    if given is not None and len(given) not in (1, count):
        raise SweepError(f"{len(given)} IMU sets for the {count} IMU(s) of {sc.name!r}"
                         + (f" with {rotation.name!r}" if rotation is not None else "")
                         + f": give one set (for every IMU) or {count}", key="imu")
    cur_imus = tuple(sc.imus) if given is None else given * (count if len(given) == 1 else 1)
    vehicle, navigation, vertical = sc.vehicle, sc.navigation, sc.vertical
    for key, value in changes:
        if key == "latitude":
            kw["latitude"] = float(value)
        elif key in ("speed", "heading"):
            vehicle = replace(vehicle, **{key: float(value)})
        elif key == "scheme":
            kw.update(_rotation(sc, value, cur_imus))
            cur_imus = kw.pop("imus")
        elif key == "policy":
            kw["policy"] = str(value)
        elif key.startswith("navigation."):
            part, name = key.split(".")[1:]
            attr = {"azimuth_loop": "azimuth"}.get(part, part)
            navigation = replace(navigation, **{attr: replace(getattr(navigation, attr), **{name: float(value)})})
        elif key.startswith("vertical."):
            vk: dict[str, Any] = {key.split(".")[1]: float(value)}
            vertical = replace(vertical, **vk)
        else:
            p = _IMU_KEY.fullmatch(key)
            if p is None or p.group(3) not in IMU_TERMS[p.group(2)]:
                raise SweepError(f"unknown sweep key {key!r}", key=key)
            cur_imus = _with_imu_value(cur_imus, key, float(value), sc)
    if len(cur_imus) < len(sc.lever_arms.imus):
        kw["lever_arms"] = replace(sc.lever_arms, imus=sc.lever_arms.imus[:len(cur_imus)])
    if any(a is not b for a, b in zip(cur_imus, sc.imus)) or len(cur_imus) != len(sc.imus):
        kw["imus"] = cur_imus
    if vehicle is not sc.vehicle:
        kw["vehicle"] = vehicle
    if navigation is not sc.navigation:
        kw["navigation"] = navigation
    if vertical is not sc.vertical:
        kw["vertical"] = vertical
    return replace(sc, **kw) if kw else sc


def _rotation(sc: Scenario, value: Any, imus: tuple[ImuErrors, ...]) -> dict[str, Any]:
    """The scenario fields of a new scheme or schedule ``value`` flown with
    the IMU sets ``imus``."""
    if isinstance(value, JointSchedule):
        m = len(value.schemes)
        if len(imus) != m:
            raise SweepError(f"the joint schedule {value.name!r} has {m} members but {sc.name!r} has "
                             f"{len(imus)} IMU set(s); give one per member (compare: --imu A.toml+B.toml, or "
                             "one file for every member)", key="scheme")
        return {"schedule": value, "scheme": None, "imus": imus}
    if isinstance(value, Scheme):
        return {"scheme": value, "schedule": None, "imus": imus[:1], "policy": "paper"}
    raise SweepError(f"a scheme value must be a Scheme or a JointSchedule, got {type(value).__name__}", key="scheme")


def _with_imu_value(imus: tuple[ImuErrors, ...], key: str, value: float, sc: Scenario) -> tuple[ImuErrors, ...]:
    """``imus`` with the value of IMU key ``key`` set to ``value`` (SI)."""
    p = parameter(key, replace(sc, imus=imus) if len(imus) == sc.n_imu else sc)
    out = list(imus)
    if not p.elements:                  # the correlation time
        m = cast(re.Match[str], _IMU_KEY.fullmatch(key))
        k, sensor = int(m.group(1)) - 1, m.group(2)
        out[k] = replace(out[k], **{sensor: replace(getattr(out[k], sensor), correlation_time=value)})
        return tuple(out)
    for e in p.elements:
        se: SensorErrors = getattr(out[e.imu], e.sensor)
        if e.term == "const":
            name = PARAMETERS[e.index]
            if name.startswith("mis_"):
                M = se.misalignment.copy()
                M[OFF_DIAGONAL[e.index - 9]] = value
                se = replace(se, misalignment=M)
            else:
                attr = name.split("_")[0]
                vec = getattr(se, attr).copy()
                vec["xyz".index(name[-1])] = value
                se = replace(se, **{attr: vec})
        else:
            vec = getattr(se, e.term).copy()
            vec[e.index] = value
            se = replace(se, **{e.term: vec})
        sk: dict[str, Any] = {e.sensor: se}
        out[e.imu] = replace(out[e.imu], **sk)
    return tuple(out)


# ====================================================== the unit responses
@dataclass(frozen=True)
class Responses:
    """A scenario's outputs as a function of chosen sensor-error values.

    Parameters
    ----------
    times : (n_t,) s
    elements : tuple of Element, the chosen values (n_e)
    base : (n_e,) their values in the scenario, SI
    rest_det : (n_t, 9) deterministic outputs with every chosen value 0 (m, m/s, rad)
    rest_var : (n_t, 9) output variances with every chosen sigma 0 (SI^2)
    det : (n_e, n_t, 9) deterministic outputs per unit of each value
    var : (n_e, n_t, 9) output variance per unit sigma^2 (or density^2)
    method : str, the propagation path used (``fast`` or ``steps``)
    """
    times: FloatArray
    elements: tuple[Element, ...]
    base: FloatArray
    rest_det: FloatArray
    rest_var: FloatArray
    det: FloatArray
    var: FloatArray
    method: str = ""

    def evaluate(self, values: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Outputs at the value sets ``values``.

        Parameters
        ----------
        values : (n_p, n_e) SI, one row per point, columns in :attr:`elements` order

        Returns
        -------
        det : (n_p, n_t, 9) deterministic outputs, ``rest_det + sum_e x_e det_e``
        var : (n_p, n_t, 9) variances, ``rest_var + sum_e x_e^2 var_e``
        """
        x = np.atleast_2d(np.asarray(values, dtype=float))
        if x.shape[1] != len(self.elements):
            raise SweepError(f"expected {len(self.elements)} values per point, got {x.shape[1]}")
        det = self.rest_det[None] + np.einsum("pe,eti->pti", x, self.det)
        var = self.rest_var[None] + np.einsum("pe,eti->pti", x * x, self.var)
        return det, var


def _structural(sc: Scenario, elements: Sequence[Element]) -> Scenario:
    """``sc`` with the Gauss-Markov states that ``elements`` need present
    (a placeholder sigma where the scenario states none; its contribution is
    computed apart)."""
    imus = list(sc.imus)
    for e in elements:
        se: SensorErrors = getattr(imus[e.imu], e.sensor)
        if e.term == "bias_instability" and not np.any(se.bias_instability > 0):
            gk: dict[str, Any] = {e.sensor: replace(se, bias_instability=np.ones(3))}
            imus[e.imu] = replace(imus[e.imu], **gk)
    return replace(sc, imus=tuple(imus)) if any(a is not b for a, b in zip(imus, sc.imus)) else sc


def responses(scenario: Scenario, times: ArrayLike, elements: Sequence[Element], formulation: str = "psi",
              step: float | None = None) -> Responses:
    """Propagate ``scenario`` once and return its outputs as a function of
    the sensor-error values ``elements`` (see the module docstring).

    One run carries the deterministic columns (the rest and a unit column
    per constant or Gauss-Markov state), the covariance of everything not
    chosen and one noise group per random-walk or Gauss-Markov axis; white
    noise (ARW, VRW) is split per axis by one more covariance run per axis
    needed, with a unit density on that axis.

    Parameters
    ----------
    scenario : Scenario
    times : (n_t,) s, increasing, positive
    elements : sequence of Element (distinct)
    formulation : {"psi", "phi"}, of :class:`rinscov.linear.errormodel.ErrorModel`
    step : s or None (the scenario's), as in :func:`rinscov.linear.propagate.run`

    Returns
    -------
    Responses
    """
    times = np.asarray(times, dtype=float)
    elements = tuple(elements)
    if len(set(elements)) != len(elements):
        raise SweepError("an elementary value is swept twice (two keys set the same term)")
    sc = _structural(scenario, elements)
    model = ErrorModel(sc, formulation)
    n = model.n
    x0 = model.initial_state()
    s0 = model.initial_sigma()
    chosen = set(elements)
    touched = {(e.imu, e.sensor, e.term) for e in elements if e.term != "const"}
    # the constant states swept, and every axis of a touched Gauss-Markov triad
    const_state = {e: model.index[f"imu{e.imu + 1}.{e.sensor}_{PARAMETERS[e.index]}"]
                   for e in elements if e.term == "const"}
    axes = [Element(k, s, t, i) for (k, s, t) in sorted(touched) for i in range(3)]
    gm_state = {a: model.index[f"imu{a.imu + 1}.{a.sensor}_gm_{'xyz'[a.index]}"]
                for a in axes if a.term == "bias_instability"}
    unit_cols = list(const_state.values()) + list(gm_state.values())
    x_rest = x0.copy()
    s_rest = s0.copy()
    x_rest[unit_cols] = 0.0
    s_rest[unit_cols] = 0.0
    X0 = np.zeros((n, 1 + len(unit_cols)))
    X0[:, 0] = x_rest
    for c, j in enumerate(unit_cols):
        X0[j, 1 + c] = 1.0
    # noise: the sources of touched triads leave the rest; random walks and
    # Gauss-Markov noise run per axis, at unit intensity per unit sigma^2
    drop = set()
    for src in model.noise_sources:
        for (k, s, t) in touched:
            if src.imu == k and src.sensor == s and (
                    (t == "white" and src.kind == "nav") or (t == "random_walk" and src.name.endswith("random_walk"))
                    or (t == "bias_instability" and src.name.endswith("bias_instability"))):
                drop.add(src.name)
    rest_sources = [s for s in model.noise_sources if s.name not in drop]
    split: list[tuple[Element, NoiseSource]] = []
    for a in axes:
        se: SensorErrors = getattr(sc.imus[a.imu], a.sensor)
        if a.term == "random_walk":
            j = model.index[f"imu{a.imu + 1}.{a.sensor}_bias_{'xyz'[a.index]}"]
            split.append((a, NoiseSource(a.name, "sensor", a.imu, a.sensor, (j,), (1.0,))))
        elif a.term == "bias_instability":
            split.append((a, NoiseSource(a.name, "sensor", a.imu, a.sensor, (gm_state[a],),
                                         (2.0 / se.correlation_time,))))
    groups = [rest_sources] + [[src] for _, src in split]
    covs0 = [np.diag(s_rest ** 2)] + [np.zeros((n, n)) for _ in split]
    X, covs, used = run(model, times, X0, covs0, groups=groups, step=step)
    H = np.stack([model.output_map(float(t)) for t in times])          # (n_t, 9, N)
    Y = np.einsum("tij,tjc->cti", H, X)                                  # (c, n_t, 9)

    def quad(Q: FloatArray) -> FloatArray:
        return cast(FloatArray, np.einsum("tij,tjk,tik->ti", H, Q, H))
    unit_var: dict[Element, FloatArray] = {}
    unit_det: dict[Element, FloatArray] = {}
    for c, e in enumerate(const_state):
        unit_det[e] = Y[1 + c]
        unit_var[e] = Y[1 + c] ** 2
    for c, a in enumerate(gm_state, start=len(const_state)):
        unit_var[a] = Y[1 + c] ** 2
    for g, (a, _) in enumerate(split, start=1):
        unit_var[a] = unit_var.get(a, 0.0) + quad(covs[g])
    # white noise, per axis: a unit density on that axis of every touched triad
    white = [(k, s) for (k, s, t) in sorted(touched) if t == "white"]
    for i in range(3):
        if not white:
            break
        probe_imus = list(sc.imus)
        for (k, s) in white:
            probe_imus[k] = replace(probe_imus[k], **{s: replace(getattr(probe_imus[k], s), white=np.eye(3)[i])})
        pm = ErrorModel(replace(sc, imus=tuple(probe_imus)), formulation)
        names = [f"imu{k + 1}.{'arw' if s == 'gyro' else 'vrw'}" for (k, s) in white]
        srcs = [next(x for x in pm.noise_sources if x.name == nm) for nm in names]
        _, pc, _ = run(pm, times, np.zeros((pm.n, 1)), [np.zeros((pm.n, pm.n)) for _ in srcs],
                       groups=[[x] for x in srcs], step=step)
        Hp = np.stack([pm.output_map(float(t)) for t in times])
        for (k, s), Q in zip(white, pc):
            unit_var[Element(k, s, "white", i)] = np.einsum("tij,tjk,tik->ti", Hp, Q, Hp)
    rest_var = quad(covs[0])
    for a in axes:                      # the axes of a touched triad that are not swept: their own values
        if a not in chosen:
            v = a.value(scenario.imus[a.imu])
            if v != 0.0:
                rest_var = rest_var + v * v * unit_var[a]
    zero = np.zeros((len(times), 9))
    return Responses(times=times, elements=elements,
                     base=np.array([e.value(scenario.imus[e.imu]) for e in elements]),
                     rest_det=Y[0], rest_var=rest_var,
                     det=np.array([unit_det.get(e, zero) for e in elements]).reshape(len(elements), len(times), 9),
                     var=np.array([unit_var[e] for e in elements]).reshape(len(elements), len(times), 9),
                     method=used)


# =========================================================== the results
QUANTITIES: tuple[tuple[str, str, float], ...] = (
    ("pos_H_nmi", "horizontal position error [n mile]", 1.0 / earth.NMI),
    ("pos_H_sigma_nmi", "horizontal 1-sigma [n mile]", 1.0 / earth.NMI),
)
"""The quantities of the printed table and the figure: machine name, header, scale from m."""


@dataclass
class SweepResult:
    """Outputs over the points of a sweep (or of a comparison).

    Attributes
    ----------
    scenario : str, the scenario's name ("compare" for a comparison)
    axes : tuple of Axis, the grid (points in C order, the last axis fastest)
    times : (n_t,) s
    det : (n_p, n_t, 9) deterministic outputs (m, m/s, rad; the stated values)
    var : (n_p, n_t, 9) their variances (the stated values as 1-sigma)
    meta : dict, how it was computed (``propagations``, ``executed_on``,
        ``wall_time_s``, ...)
    """
    scenario: str
    axes: tuple[Axis, ...]
    times: FloatArray
    det: FloatArray
    var: FloatArray
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, ...]:
        """Number of values of each axis."""
        return tuple(len(a.values) for a in self.axes)

    @property
    def n_points(self) -> int:
        """Number of points, the product of :attr:`shape`."""
        return int(np.prod(self.shape)) if self.axes else 1

    def indices(self) -> list[tuple[int, ...]]:
        """The points as value indices, one per axis, in C order."""
        return list(itertools.product(*(range(n) for n in self.shape)))

    @property
    def horizontal(self) -> FloatArray:
        """Deterministic horizontal position error, m, (n_p, n_t)."""
        return np.hypot(self.det[..., 0], self.det[..., 1])

    @property
    def horizontal_sigma(self) -> FloatArray:
        """Horizontal 1-sigma (DRMS) ``sqrt(var_E + var_N)``, m, (n_p, n_t)."""
        return np.sqrt(np.maximum(self.var[..., 0] + self.var[..., 1], 0.0))

    def _columns(self) -> tuple[list[str], list[list[Any]]]:
        units = {"pos": "m", "vel": "m/s", "att": "rad"}
        names = [a.column for a in self.axes] + ["time_s"]
        names += [f"{o}_{units[o[:3]]}" for o in OUTPUTS] + ["pos_H_m", "pos_H_nmi"]
        names += [f"{o}_sigma_{units[o[:3]]}" for o in OUTPUTS] + ["pos_H_sigma_m", "pos_H_sigma_nmi"]
        sig = np.sqrt(np.maximum(self.var, 0.0))
        hz, hs = self.horizontal, self.horizontal_sigma
        rows = []
        for p, idx in enumerate(self.indices()):
            head: list[Any] = [float(cast(FloatArray, a.printed)[i]) if a.numeric else a.labels[i]
                               for a, i in zip(self.axes, idx)]
            for it, t in enumerate(self.times):
                rows.append(head + [float(t)] + list(self.det[p, it]) + [hz[p, it], hz[p, it] / earth.NMI]
                            + list(sig[p, it]) + [hs[p, it], hs[p, it] / earth.NMI])
        return names, rows

    def to_csv(self, path: str | os.PathLike[str] | None = None) -> str:
        """CSV: one row per (point, time), the axis values (in their units),
        ``time_s``, the nine outputs, ``pos_H_m``, ``pos_H_nmi`` and their
        1-sigma (``<output>_sigma_<unit>``); written to ``path`` if given.

        Parameters
        ----------
        path : str or path-like or None
        """
        names, rows = self._columns()
        buf = io.StringIO()
        wr = csv.writer(buf, lineterminator="\n")
        wr.writerow(names)
        for r in rows:
            wr.writerow([f"{v:.10g}" if isinstance(v, float) else v for v in r])
        text = buf.getvalue()
        if path is not None:
            write_atomic(path, text)
        return text

    def to_xarray(self) -> Any:
        """An ``xarray.Dataset``: ``det`` and ``sigma`` on the axes, ``time``
        and ``output``; ``pos_H_nmi``, ``pos_H_sigma_nmi`` on the axes and
        ``time``; numeric axes in their units (attribute ``units``), the
        others by label."""
        import xarray as xr
        dims = tuple(a.key for a in self.axes)
        shape = self.shape
        coords: dict[str, Any] = {"time": ("time", self.times, {"units": "s"}), "output": ("output", list(OUTPUTS))}
        for a in self.axes:
            vals = a.printed if a.numeric else np.array(a.labels, dtype=object)
            coords[a.key] = (a.key, vals, {"units": a.unit} if a.unit else {})
        full = shape + (len(self.times),)
        ds = xr.Dataset(
            {"det": (dims + ("time", "output"), self.det.reshape(full + (9,)), {"units": "m, m/s, rad"}),
             "sigma": (dims + ("time", "output"), np.sqrt(np.maximum(self.var, 0.0)).reshape(full + (9,)),
                       {"units": "m, m/s, rad"}),
             "pos_H_nmi": (dims + ("time",), (self.horizontal / earth.NMI).reshape(full), {"units": "n mile"}),
             "pos_H_sigma_nmi": (dims + ("time",), (self.horizontal_sigma / earth.NMI).reshape(full),
                                 {"units": "n mile"})},
            coords=coords)
        ds.attrs.update({"title": f"rinscov sweep of {self.scenario}", "metadata_json": json.dumps(self.meta)})
        return ds

    def save_netcdf(self, path: str | os.PathLike[str]) -> None:
        """Write :meth:`to_xarray` to ``path`` atomically (NetCDF-4 with
        h5netcdf and h5py installed, else NetCDF-3).

        Parameters
        ----------
        path : str or path-like
        """
        import importlib.util
        engine = "h5netcdf" if all(importlib.util.find_spec(m) for m in ("h5netcdf", "h5py")) else "scipy"
        ds = self.to_xarray()
        atomic_write(path, lambda tmp: ds.to_netcdf(tmp, engine=engine))

    def curves(self, time_index: int = -1, limit: int = 12) -> tuple[int, list[str], FloatArray | None,
                                                                        dict[str, tuple[FloatArray, FloatArray]]]:
        """What the figure of a sweep draws: the horizontal error and 1-sigma
        (n mile) at ``times[time_index]`` against the first axis of more than
        one value (or the first axis), one curve per combination of the
        others (at most ``limit``).

        Parameters
        ----------
        time_index : int
        limit : int

        Returns
        -------
        x_axis : int, index of the axis on the x axis
        x_labels : list of str, its labels
        x : (n,) its values in its unit, or None when not numeric
        curves : dict label -> (det n mile (n,), sigma n mile (n,))
        """
        shape = self.shape
        x_axis = next((i for i, n in enumerate(shape) if n > 1), 0)
        det = (self.horizontal[:, time_index] / earth.NMI).reshape(shape)
        sig = (self.horizontal_sigma[:, time_index] / earth.NMI).reshape(shape)
        det = np.moveaxis(det, x_axis, -1).reshape(-1, shape[x_axis])
        sig = np.moveaxis(sig, x_axis, -1).reshape(-1, shape[x_axis])
        others = [i for i in range(len(shape)) if i != x_axis]
        out: dict[str, tuple[FloatArray, FloatArray]] = {}
        for r, idx in enumerate(itertools.product(*(range(shape[i]) for i in others))):
            if r >= limit:
                break
            label = ", ".join(f"{self.axes[i].key} = {self.axes[i].labels[j]}" for i, j in zip(others, idx))
            out[label or self.scenario] = (det[r], sig[r])
        ax = self.axes[x_axis]
        return x_axis, list(ax.labels), ax.printed, out


# ============================================================ the engine
_Task: TypeAlias = tuple[Scenario, FloatArray, tuple[Element, ...]]
_POOL = parallel.ProcessPool()


def shutdown_pool() -> None:
    """End this process's sweep worker processes (also called at exit)."""
    _POOL.shutdown()


def _task(task: _Task) -> tuple[FloatArray, FloatArray, str] | Responses:
    """One propagation: the outputs, their variances at the times and the
    path used, or, with elements, the :class:`Responses` to them."""
    sc, times, elements = task
    if elements:
        return responses(sc, times, elements)
    res = propagate_scenario(sc, times=times, covariance=True, keep_covariance=False)
    return res.y, cast(FloatArray, res.y_var), res.method


def run_points(scenarios: Sequence[Scenario], times: ArrayLike, elements: Sequence[Element] = (),
               workers: int | None = None, scheduler: object | None = None,
               progress: Callable[[int, int], object] | None = None) -> tuple[list[Any], str]:
    """Propagate every scenario (one task each), in this process, on local
    worker processes or on a Dask cluster.

    Parameters
    ----------
    scenarios : sequence of Scenario
    times : (n_t,) s
    elements : sequence of Element
        Empty: each task returns ``(det (n_t, 9), var (n_t, 9), method)``;
        else the :class:`Responses` of its scenario to these values.
    workers : int or None
        Upper bound on local worker processes (None: the usable cores; 1:
        this process).  The first task runs here and its time decides whether
        processes pay for their start-up (:func:`rinscov.parallel.choose_workers`,
        :data:`START_SECONDS`).
    scheduler : str, distributed.Client or cluster, optional
        Run every task on this Dask cluster instead.
    progress : callable or None, ``progress(done, total)``

    Returns
    -------
    results : list, one per scenario, in order
    executed_on : str, ``serial``, ``processes:<k>`` or ``dask:<address>``
    """
    times = np.asarray(times, dtype=float)
    tasks: list[_Task] = [(sc, times, tuple(elements)) for sc in scenarios]
    out: list[Any] = [None] * len(tasks)
    done = 0

    def collect(i: int, value: Any) -> None:
        nonlocal done
        out[i] = value
        done += 1
        if progress is not None:
            progress(done, len(tasks))
    if scheduler is not None:
        return out, parallel.run_dask(_task, tasks, scheduler, collect)
    t0 = _time.process_time()
    collect(0, _task(tasks[0]))
    first = _time.process_time() - t0
    rest = tasks[1:]
    k = parallel.choose_workers(len(rest), first, workers, ready=_POOL.ready, start_default=START_SECONDS) \
        if rest and workers != 1 else 1
    if k == 1:
        for i, t in enumerate(rest, start=1):
            collect(i, _task(t))
        return out, "serial"
    parallel.run_local(_task, rest, k, lambda i, v: collect(i + 1, v), _POOL)
    return out, f"processes:{k}"


def _times(scenarios: Sequence[Scenario], times: ArrayLike | None) -> FloatArray:
    t = np.array(sorted(float(x) for x in (scenarios[0].budget_times if times is None else np.ravel(times))))
    if len(t) == 0 or not np.all(np.isfinite(t)) or t[0] <= 0 or np.any(np.diff(t) <= 0):
        raise SweepError(f"output times must be positive and distinct, got {t.tolist()}", key="times")
    for sc in scenarios:
        if t[-1] > sc.duration * (1 + 1e-12):
            raise SweepError(f"{t[-1]:g} s is after the end of {sc.name!r} ({sc.duration:g} s); give earlier "
                             "times or a longer scenario.duration", key="times")
    return t


def _methods(methods: Any) -> dict[str, int]:
    """How many propagations took each path (``fast``, ``steps``)."""
    out: dict[str, int] = {}
    for m in methods:
        out[m] = out.get(m, 0) + 1
    return out


def sweep(scenario: Scenario, axes: Sequence[Axis], times: ArrayLike | None = None, workers: int | None = None,
          scheduler: object | None = None, progress: Callable[[int, int], object] | None = None) -> SweepResult:
    """The errors of ``scenario`` over the Cartesian product of ``axes``.

    Sensor-error axes are evaluated from one :func:`responses` per dynamics
    point (no propagation per value); dynamics axes propagate each of their
    points (:func:`run_points`).

    Parameters
    ----------
    scenario : Scenario
    axes : sequence of Axis, distinct keys (:func:`parameter`), no two
        setting the same sensor-error value
    times : (n_t,) s or None (the scenario's ``budget_times``); at most its duration
    workers, scheduler, progress : as in :func:`run_points` (progress counts
        the propagations)

    Returns
    -------
    SweepResult
    """
    t_wall = _time.perf_counter()
    axes = tuple(axes)
    keys = [a.key for a in axes]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise SweepError("the key is given twice; give all its values in one --set", key=dup)
    params = [parameter(a.key, scenario) for a in axes]
    seen: dict[Element, str] = {}
    for p, a in zip(params, axes):
        for e in p.elements:
            if e in seen:
                raise SweepError(f"sets {e.name}, which {seen[e]} sets too", key=p.key)
            seen[e] = p.key
        if p.kind not in ("scheme", "policy") and not a.numeric:
            raise SweepError(f"expected numbers, got {a.values}", key=a.key)
        if p.key.endswith("correlation_time") and any(v <= 0 for v in a.values):
            raise SweepError(f"a correlation time must be positive, got {a.labels}", key=a.key)
        if p.noise and any(v < 0 for v in a.values):
            raise SweepError(f"a sigma, a noise density or a time must not be negative, got {a.labels}", key=a.key)
    times = _times([scenario], times)
    dyn = [i for i, p in enumerate(params) if not p.linear]
    lin = [i for i, p in enumerate(params) if p.linear]
    elements = tuple(e for i in lin for e in params[i].elements)
    dyn_points = list(itertools.product(*(range(len(axes[i].values)) for i in dyn)))
    scenarios = []
    for idx in dyn_points:
        try:
            scenarios.append(variant(scenario, [(axes[i].key, axes[i].values[j]) for i, j in zip(dyn, idx)]))
        except RinscovError as exc:          # a value the scenario refuses: name the key and the point
            where = ", ".join(f"{axes[i].key} = {axes[i].labels[j]}" for i, j in zip(dyn, idx))
            key = exc.key if exc.key in [axes[i].key for i in dyn] else axes[dyn[0]].key
            raise SweepError(f"at {where}: {exc.message}", key=key) from None
    for sc, idx in zip(scenarios, dyn_points):
        lost = [e for e in elements if e.imu >= sc.n_imu]
        if lost:
            where = ", ".join(f"{axes[i].key} = {axes[i].labels[j]}" for i, j in zip(dyn, idx))
            raise SweepError(f"at {where} the scenario has {sc.n_imu} IMU(s), so {lost[0].name} does not exist "
                             "there", key=seen[lost[0]])
    results, where = run_points(scenarios, times, elements, workers=workers, scheduler=scheduler,
                                progress=progress)
    shape = tuple(len(a.values) for a in axes)
    n_p = int(np.prod(shape)) if axes else 1
    det = np.zeros((n_p, len(times), 9))
    var = np.zeros((n_p, len(times), 9))
    lin_points = list(itertools.product(*(range(len(axes[i].values)) for i in lin)))
    values = np.array([[axes[i].values[j] for i, j in zip(lin, idx) for _ in params[i].elements]
                       for idx in lin_points], dtype=float).reshape(len(lin_points), len(elements))
    strides = np.array([int(np.prod(shape[i + 1:])) for i in range(len(shape))], dtype=int)
    for d, didx in enumerate(dyn_points):
        res = results[d]
        if elements:
            dd, vv = cast(Responses, res).evaluate(values)
        else:
            dd, vv = res[0][None], res[1][None]
        for l, lidx in enumerate(lin_points):
            flat = int(sum(strides[i] * j for i, j in zip(dyn, didx)) + sum(strides[i] * j for i, j in zip(lin, lidx)))
            det[flat] = dd[l]
            var[flat] = vv[l]
    meta = {"command": "sweep", "propagations": len(scenarios), "executed_on": where,
            "methods": _methods(r.method if isinstance(r, Responses) else r[2] for r in results),
            "linear_keys": [axes[i].key for i in lin], "dynamics_keys": [axes[i].key for i in dyn],
            "wall_time_s": _time.perf_counter() - t_wall}
    return SweepResult(scenario=scenario.name, axes=axes, times=times, det=det, var=var, meta=meta)


def compare(scenarios: Sequence[Scenario], schemes: Sequence[Scheme | JointSchedule] = (),
            imus: Sequence[Sequence[ImuErrors]] = (), times: ArrayLike | None = None,
            workers: int | None = None, scheduler: object | None = None,
            progress: Callable[[int, int], object] | None = None,
            scheme_labels: Sequence[str] | None = None, imu_labels: Sequence[str] | None = None) -> SweepResult:
    """Several scenarios, each optionally with other schemes and IMU sets
    (their Cartesian product), propagated at the same times.

    Parameters
    ----------
    scenarios : sequence of Scenario
    schemes : sequence of Scheme or JointSchedule (empty: each scenario's own)
    imus : sequence of IMU-set choices, each a sequence of ImuErrors (one for
        every IMU, or one per IMU); empty: each scenario's own
    times : (n_t,) s or None (the first scenario's ``budget_times``); at most
        every scenario's duration
    workers, scheduler, progress : as in :func:`run_points`
    scheme_labels, imu_labels : sequence of str or None (the names)

    Returns
    -------
    SweepResult with the axes ``scenario`` and, when given, ``scheme`` and ``imu``
    """
    t_wall = _time.perf_counter()
    if not scenarios:
        raise SweepError("no scenario to compare", key="scenario")
    axes = [Axis("scenario", tuple(scenarios), tuple(sc.name for sc in scenarios))]
    if schemes:
        axes.append(Axis("scheme", tuple(schemes), tuple(scheme_labels or [s.name for s in schemes])))
    if imus:
        labels = imu_labels or ["+".join(i.name for i in choice) for choice in imus]
        axes.append(Axis("imu", tuple(tuple(c) for c in imus), tuple(labels)))
    cases = []
    for combo in itertools.product(*(a.values for a in axes)):
        sc = combo[0]
        scheme = combo[1] if schemes else None
        choice = combo[-1] if imus else None
        try:
            cases.append(variant(sc, [("scheme", scheme)] if scheme is not None else [], imus=choice))
        except RinscovError as exc:
            raise SweepError(f"{sc.name!r}: {exc.message}", key=exc.key) from None
    t = _times(cases, times)
    results, where = run_points(cases, t, workers=workers, scheduler=scheduler, progress=progress)
    det = np.stack([r[0] for r in results])
    var = np.stack([r[1] for r in results])
    meta = {"command": "compare", "propagations": len(cases), "executed_on": where,
            "methods": _methods(r[2] for r in results),
            "wall_time_s": _time.perf_counter() - t_wall}
    return SweepResult(scenario="compare", axes=tuple(axes), times=t, det=det, var=var, meta=meta)
