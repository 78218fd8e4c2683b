"""Turntable errors: where the mount really is when the encoders say it is at nominal.

A RINS reads each rotation axis with an encoder and navigates with the
nominal ``C_bp`` of the readings.  The true mount differs by a small
rotation ``eps`` (rad, resolved in b)::

    C_bp_true = (I + [eps x]) C_bp_nominal

made of, per axis (``docs/error_model.md``, "turntable errors"):

* the **encoder error** ``e(theta) = bias + scale theta + sum_h (c_h cos h theta
  + s_h sin h theta)`` (reading minus true angle; ``theta`` is the axis'
  nominal angle since the start of the cycle): the servo stops the axis where
  the reading is the commanded angle, so the true angle is ``theta -
  e(theta)``: an orientation error ``f(theta) = -e(theta) u``;
* the **axis tilt** ``t`` (the true axis is ``u + t x u``, ``t`` perpendicular to
  ``u``, two angles about the other two axes in xyz order): a rotation by
  ``theta`` about the tilted axis is ``(I + [(I - R(u, theta)) t x]) R(u,
  theta)``, so ``f(theta) = (I - R(u, theta)) t``.  A once-per-revolution
  wobble of the axis is the same orientation error (plus a constant
  mounting offset), and the non-orthogonality of a dual-axis gimbal is the
  tilt of its inner axis towards the outer one.

An axis is carried either by the base (its direction in b is the same in
every rotation about it: a single-axis turntable, or the outer axis of a
gimbal) or by the IMU (its direction in b changes: the inner axis of a
gimbal, fixed in p).  A base axis' rotation multiplies ``C_bp`` from the
left and turns the error accumulated inside it; an IMU axis' rotation
multiplies from the right.  Segment ``k`` about axis ``a`` from angle
``theta_s`` to ``theta_e`` therefore updates ``eps`` as

    base:  eps <- R(u_b, Delta) (eps - f(theta_s)) + f(theta_e)
    IMU:   eps <- eps + C0_k R(u_p, theta_s)^T (f(theta_e) - f(theta_s))

starting from the encoders' zero offsets ``eps_0 = sum_a f_a(0)``.  Every
term is linear in the error parameters, so each parameter has a *shape*
``S_j(t)`` (3,) and ``eps(t) = sum_j S_j(t) x_j``: the linear error model
carries the parameters as constant states with these shapes, the truth
simulator turns each stopped IMU's data by ``eps``.

Left out, with the reason: a stop-position or rate error the encoder reads
is no navigation error (the navigator resolves with the reading) and
changes the modulation only at second order; one the encoder does not read
is an encoder error, modelled above.
"""
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .checks import FloatArray
from .errors import RinscovError
from .frames import rotation, skew
from .schemes import AXIS_NAMES, Rotate, Scheme, unit_axis

if TYPE_CHECKING:
    from .timeline import Timeline

MAX_ANGLE = math.pi / 180.0
"""Largest turntable angle error, rad (1 deg: the model is first order in it)."""
MAX_SCALE = 1e-3
"""Largest encoder scale error (the model is first order in it)."""
MAX_ORDER = 64
"""Highest encoder harmonic."""


class TurntableError(RinscovError):
    """Bad turntable errors (``key`` names the axis and the parameter)."""


def _finite(x: object, what: str, key: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise TurntableError(f"{what} must be a finite number, got {x!r}", key=key)
    return float(x)


@dataclass(frozen=True)
class AxisErrors:
    """Errors of one turntable axis.

    Parameters
    ----------
    encoder_bias : float, rad, the reading's zero offset
    encoder_scale : float, dimensionless, reading error per radian of angle
    encoder_harmonics : tuple of (order h >= 1, c_h rad, s_h rad), the
        periodic reading error ``c_h cos(h theta) + s_h sin(h theta)``
    tilt : (2,) rad, the axis turned about the two other axes (xyz order:
        ``(y, z)`` for x, ``(x, z)`` for y, ``(x, y)`` for z)
    """
    encoder_bias: float = 0.0
    encoder_scale: float = 0.0
    encoder_harmonics: tuple[tuple[int, float, float], ...] = ()
    tilt: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        b = _finite(self.encoder_bias, "the encoder bias", "encoder_bias")
        s = _finite(self.encoder_scale, "the encoder scale error", "encoder_scale")
        if abs(b) > MAX_ANGLE:
            raise TurntableError("the encoder bias exceeds 1 deg; the error model is linear in it",
                                 key="encoder_bias")
        if abs(s) > MAX_SCALE:
            raise TurntableError(f"the encoder scale error exceeds {MAX_SCALE:g}; the error model is linear in it",
                                 key="encoder_scale")
        hs = []
        for h in self.encoder_harmonics:
            if len(h) != 3 or isinstance(h[0], bool) or not isinstance(h[0], int) or not 1 <= h[0] <= MAX_ORDER:
                raise TurntableError(f"an encoder harmonic is [order 1..{MAX_ORDER}, cos amplitude, sin amplitude], "
                                     f"got {h!r}", key="encoder_harmonics")
            c = _finite(h[1], "a harmonic amplitude", "encoder_harmonics")
            sn = _finite(h[2], "a harmonic amplitude", "encoder_harmonics")
            if max(abs(c), abs(sn)) > MAX_ANGLE:
                raise TurntableError("an encoder harmonic exceeds 1 deg; the error model is linear in it",
                                     key="encoder_harmonics")
            hs.append((int(h[0]), c, sn))
        orders = [h[0] for h in hs]
        if len(set(orders)) != len(orders):
            raise TurntableError(f"encoder harmonic orders repeat: {orders}", key="encoder_harmonics")
        if len(self.tilt) != 2:
            raise TurntableError(f"the tilt is 2 angles about the other two axes, got {self.tilt!r}", key="tilt")
        tl = tuple(_finite(v, "a tilt angle", "tilt") for v in self.tilt)
        if max(abs(v) for v in tl) > MAX_ANGLE:
            raise TurntableError("the axis tilt exceeds 1 deg; the error model is linear in it", key="tilt")
        object.__setattr__(self, "encoder_bias", b)
        object.__setattr__(self, "encoder_scale", s)
        object.__setattr__(self, "encoder_harmonics", tuple(sorted(hs)))
        object.__setattr__(self, "tilt", (tl[0], tl[1]))

    def parameters(self) -> list[tuple[str, float]]:
        """``(name, value)`` of every parameter: ``bias``, ``scale``, ``c{h}``,
        ``s{h}``, ``tilt1``, ``tilt2`` (SI)."""
        out = [("bias", self.encoder_bias), ("scale", self.encoder_scale)]
        for h, c, s in self.encoder_harmonics:
            out += [(f"c{h}", c), (f"s{h}", s)]
        return out + [("tilt1", self.tilt[0]), ("tilt2", self.tilt[1])]

    @property
    def is_zero(self) -> bool:
        return all(v == 0.0 for _, v in self.parameters())


@dataclass(frozen=True)
class Turntable:
    """The errors of one IMU's turntable, per rotation axis.

    Parameters
    ----------
    axes : mapping axis name ("x", "y", "z", as in the scheme) -> AxisErrors
    """
    axes: Mapping[str, AxisErrors] = field(default_factory=dict)

    def __post_init__(self) -> None:
        ax = dict(self.axes)
        for a, e in ax.items():
            if a not in AXIS_NAMES:
                raise TurntableError(f"a turntable axis is one of {AXIS_NAMES}, got {a!r}", key=str(a))
            if not isinstance(e, AxisErrors):
                raise TurntableError(f"the errors of axis {a} must be AxisErrors", key=a)
        object.__setattr__(self, "axes", dict(sorted(ax.items())))

    @property
    def is_zero(self) -> bool:
        return all(e.is_zero for e in self.axes.values())

    def parameters(self) -> list[tuple[str, float]]:
        """``(name, value)`` of the non-zero parameters over the axes:
        ``{axis}_{parameter}``, e.g. ``z_tilt1`` (a zero one is no error source)."""
        return [(f"{a}_{n}", v) for a, e in self.axes.items() for n, v in e.parameters() if v != 0.0]


def _other_axes(axis: str) -> tuple[FloatArray, FloatArray]:
    i = AXIS_NAMES.index(axis)
    j, k = [m for m in range(3) if m != i]
    return np.eye(3)[j], np.eye(3)[k]


def _unit_f(axis: str, name: str, u: FloatArray, basis: tuple[FloatArray, FloatArray], theta: float) -> FloatArray:
    """Orientation error ``f(theta)`` (3,) of the unit value of parameter ``name``
    of an axis with unit vector ``u`` and tilt basis ``basis`` (carrier frame)."""
    if name == "bias":
        return -u
    if name == "scale":
        return -theta * u
    if name in ("tilt1", "tilt2"):
        t = basis[0] if name == "tilt1" else basis[1]
        return t - rotation(u, theta) @ t
    h = int(name[1:])
    return -(math.cos(h * theta) if name[0] == "c" else math.sin(h * theta)) * u


@dataclass(frozen=True)
class _Axis:
    carrier: str                 # "base" or "imu"
    u: FloatArray                # unit vector in the carrier frame (b for base, p for imu)
    basis: tuple[FloatArray, FloatArray]

    @cached_property
    def P(self) -> FloatArray:
        return np.outer(self.u, self.u)

    @cached_property
    def K(self) -> FloatArray:
        return skew(self.u)


def _axes(scheme: Scheme, names: list[str]) -> dict[str, _Axis]:
    """Which frame carries each rotation axis of ``scheme`` (see module doc)."""
    C = np.eye(3)
    seen: dict[str, tuple[str, list[FloatArray], FloatArray]] = {}
    for s in scheme.segments:
        if isinstance(s, Rotate):
            frame = s.frame or scheme.axes_frame
            u = unit_axis(s.axis)
            u_p = u if frame == "p" else C.T @ u
            prev = seen.setdefault(s.axis, (frame, [], C.copy()))
            if prev[0] != frame:
                raise TurntableError(f"scheme {scheme.name!r} turns about {s.axis} in both the p and the b frame; "
                                     "turntable errors need one physical axis per name", key=s.axis)
            prev[1].append(C @ u_p)
            C = C @ rotation(u_p, s.angle)
    for a in names:
        if a not in seen:
            raise TurntableError(f"scheme {scheme.name!r} never turns about {a}; its turntable has no such axis",
                                 key=a)
    out = {}
    for a in seen:             # every axis: one without errors still turns the errors inside it
        frame, dirs, C_first = seen[a]
        fixed_in_b = all(np.max(np.abs(d - dirs[0])) < 1e-9 for d in dirs)
        e1, e2 = _other_axes(a)
        if frame == "b":
            out[a] = _Axis("base", unit_axis(a), (e1, e2))
        elif fixed_in_b:
            # a p-frame axis that keeps its direction in b turns like a base axis
            out[a] = _Axis("base", dirs[0], (C_first @ e1, C_first @ e2))
        else:
            out[a] = _Axis("imu", unit_axis(a), (e1, e2))
    return out


@dataclass(frozen=True)
class TurntableShapes:
    """The orientation error of one IMU's mount along its scheme, per unit parameter.

    Attributes
    ----------
    names : tuple of str, ``{axis}_{parameter}`` (see :meth:`Turntable.parameters`)
    values : (n_par,) the stated values (SI)
    start : (K, 3, n_par) ``eps`` at the start of each segment per unit
        parameter, rad (b); constant through a stop
    """
    scheme: Scheme
    names: tuple[str, ...]
    values: FloatArray
    start: FloatArray
    _axes: dict[str, _Axis]
    _theta0: FloatArray          # (K,) the segment's axis angle at its start (rotations), rad
    C0: FloatArray               # (K, 3, 3) nominal C_bp at each segment's start

    def epsilon_segments(self) -> FloatArray:
        """``eps`` (K, 3) rad at each segment's start for the stated values."""
        return np.asarray(self.start @ self.values)

    def shapes(self, k: ArrayLike, phi: ArrayLike) -> FloatArray:
        """Shapes ``(n, 3, n_par)`` inside segments ``k`` (n,) after turning by
        ``phi`` (n,) rad from their start (0 in a stop)."""
        k = np.atleast_1d(np.asarray(k, dtype=np.intp))
        phi = np.atleast_1d(np.asarray(phi, dtype=float))
        out = self.start[k].copy()
        segs = self.scheme.segments
        for i in np.nonzero(phi != 0.0)[0]:
            s = segs[int(k[i])]
            assert isinstance(s, Rotate)
            out[i] = _advance(self, int(k[i]), s.axis, float(self._theta0[k[i]]), float(phi[i]), out[i])
        return out

    def motion(self, timeline: "Timeline", h: float = 1e-6) -> "Callable[[float], tuple[FloatArray, FloatArray]]":
        """The true mount motion along ``timeline`` (this scheme, any lag):
        ``t -> (C_bp_true (3, 3), omega_bp_p_true (3,))`` with ``C_bp_true = (I
        + [eps x]) C_bp`` and, to first order, ``omega_bp_p_true = omega_bp_p +
        C_pb d(eps)/dt`` (``d eps/dt`` by a central difference of ``h`` rad of
        the segment's angle, exact to ``h^2``).  Inside a rotation ``eps``
        follows the update of the module doc with the axis' total error
        function (all its parameters at their values), which equals the
        per-parameter shapes summed."""
        eps0 = self.epsilon_segments()
        by_axis: dict[str, dict[str, float]] = {}
        for nm, v in zip(self.names, self.values):
            a, _, p = nm.partition("_")
            by_axis.setdefault(a, {})[p] = float(v)
        segs = self.scheme.segments
        I3 = np.eye(3)

        def rot(ax: _Axis, th: float) -> FloatArray:
            c, sn = math.cos(th), math.sin(th)
            return c * I3 + sn * ax.K + (1.0 - c) * ax.P

        def f_total(a: str, ax: _Axis, th: float) -> FloatArray:
            coef = by_axis.get(a, {})
            e = coef.get("bias", 0.0) + coef.get("scale", 0.0) * th
            for p, v in coef.items():
                if p[0] in "cs" and p[1:].isdigit():
                    e += v * (math.cos(int(p[1:]) * th) if p[0] == "c" else math.sin(int(p[1:]) * th))
            t = coef.get("tilt1", 0.0) * ax.basis[0] + coef.get("tilt2", 0.0) * ax.basis[1]
            return -e * ax.u + t - rot(ax, th) @ t

        def eps_at(k: int, phi: float) -> FloatArray:
            s = segs[k]
            if phi == 0.0 or not isinstance(s, Rotate):
                return eps0[k]
            ax = self._axes[s.axis]
            th = float(self._theta0[k])
            fs, fe = f_total(s.axis, ax, th), f_total(s.axis, ax, th + phi)
            if ax.carrier == "base":
                return rot(ax, phi) @ (eps0[k] - fs) + fe
            return eps0[k] + self.C0[k] @ rot(ax, th).T @ (fe - fs)

        def at(t: float) -> tuple[FloatArray, FloatArray]:
            _, ks, tau = timeline.locate(np.array([t]))
            k = int(ks[0])
            C = timeline.C_bp(t)
            w = timeline.omega_bp_p(t)
            phi = float(timeline._angle_rate(ks, tau)[0][0]) if timeline.moving[k] else 0.0
            eps = eps_at(k, phi)
            deps = np.zeros(3)
            if timeline.moving[k]:
                s = segs[k]
                sgn = math.copysign(1.0, s.angle) if isinstance(s, Rotate) else 0.0
                d = (eps_at(k, phi + h) - eps_at(k, phi - h)) / (2.0 * h)
                deps = d * sgn * float(np.linalg.norm(w))      # d phi / dt = sign(angle) |omega_bp|
            return C + skew(eps) @ C, w + C.T @ deps
        return at


def _advance(sh: "TurntableShapes | _Build", k: int, axis: str, th_s: float, d: float, eps: FloatArray) -> FloatArray:
    """``eps`` (3, n_par) after segment ``k`` turns axis ``axis`` from ``th_s`` by ``d`` rad."""
    ax = sh._axes.get(axis)
    if ax is None:
        return eps
    out = eps.copy()
    C0 = sh.C0[k]
    for j, nm in enumerate(sh.names):
        a, _, p = nm.partition("_")
        if a != axis:
            continue
        fs = _unit_f(a, p, ax.u, ax.basis, th_s)
        fe = _unit_f(a, p, ax.u, ax.basis, th_s + d)
        if ax.carrier == "base":
            out[:, j] = rotation(ax.u, d) @ (eps[:, j] - fs) + fe
        else:
            out[:, j] = eps[:, j] + C0 @ rotation(ax.u, th_s).T @ (fe - fs)
    if ax.carrier == "base":
        # the base rotation also turns the errors of the other axes inside it
        R = rotation(ax.u, d)
        for j, nm in enumerate(sh.names):
            if nm.partition("_")[0] != axis:
                out[:, j] = R @ eps[:, j]
    return out


@dataclass
class _Build:
    names: tuple[str, ...]
    _axes: dict[str, _Axis]
    C0: FloatArray


def shapes_of(scheme: Scheme, turntable: Turntable, C0: FloatArray) -> TurntableShapes:
    """:class:`TurntableShapes` of ``turntable`` on ``scheme`` (one cycle).

    Parameters
    ----------
    scheme : Scheme, closed (the errors must repeat from cycle to cycle)
    turntable : Turntable
    C0 : (K, 3, 3) the nominal ``C_bp`` at each segment's start
        (:attr:`rinscov.timeline.Timeline.C0`)

    Raises
    ------
    TurntableError
        an axis the scheme does not turn, an axis in both frames, or errors
        that do not repeat per cycle (an encoder scale error on an axis that
        turns a net angle per cycle).
    """
    pars = turntable.parameters()
    names = tuple(n for n, _ in pars)
    axes = _axes(scheme, list(turntable.axes))
    b = _Build(names, axes, np.asarray(C0, dtype=float))
    eps = np.zeros((3, len(names)))
    for j, nm in enumerate(names):                 # the encoders' zero offsets
        a, _, p = nm.partition("_")
        ax = axes[a]
        f0 = _unit_f(a, p, ax.u, ax.basis, 0.0)
        eps[:, j] = f0 if ax.carrier == "base" else b.C0[0] @ f0
    segs = scheme.segments
    start = np.zeros((len(segs), 3, len(names)))
    theta0 = np.zeros(len(segs))
    acc = dict.fromkeys(AXIS_NAMES, 0.0)
    for k, s in enumerate(segs):
        start[k] = eps
        if isinstance(s, Rotate):
            theta0[k] = acc[s.axis]
            eps = _advance(b, k, s.axis, acc[s.axis], s.angle, eps)
            acc[s.axis] += s.angle
    scale = max(1.0, float(np.max(np.abs(start), initial=0.0)))
    bad = np.max(np.abs(eps - start[0]), axis=0, initial=0.0) > 1e-9 * scale
    if np.any(bad):
        j = int(np.nonzero(bad)[0][0])
        a = names[j].partition("_")[0]
        raise TurntableError(f"scheme {scheme.name!r}: turntable error {names[j]} does not repeat from cycle to "
                             f"cycle (axis {a} turns {math.degrees(acc[a]):.6g} deg per cycle)", key=names[j])
    values = np.array([v for _, v in pars])
    return TurntableShapes(scheme, names, values, start, axes, theta0, b.C0)
