"""Rotation schemes as data: labelled ``Rotate`` and ``Stop`` segments.

A :class:`Scheme` is the ordered list of segments of one rotation cycle of one
IMU mount; a :class:`JointSchedule` is several schemes run together with lags
(the two-RINS joint scheme of the paper, section 3).  Everything here is SI
(rad, rad/s, rad/s^2, s); file loading and units live in
:mod:`rinscov.io.modelfiles`.
"""
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, cast

import numpy as np

from .checks import FloatArray
from .errors import RinscovError
from .frames import rotation

CLOSURE_TOL = 1e-12
"""Largest ``max |C_end - I|`` of a cycle declared closed."""


class SchemeError(RinscovError):
    """A scheme or schedule that is not physically meaningful."""


AXIS_NAMES = ("x", "y", "z")


@dataclass(frozen=True)
class Rotate:
    """Rotate the mount by ``angle`` about ``axis``.

    Parameters
    ----------
    axis : {"x", "y", "z"}
        Axis name, in the frame given by ``Scheme.axes_frame``.
    angle : float
        Signed rotation angle, rad (right-handed positive).
    rate : float
        Peak rate magnitude, rad/s (> 0).
    accel : float
        Angular acceleration magnitude, rad/s^2 (> 0); ``inf`` (default)
        means the rate is reached instantly.
    label : str
        Free label shown in tables and plots.
    frame : {"p", "b"} or None
        Frame of the axis for this segment; ``None`` takes the scheme's
        ``axes_frame`` (a dual-axis gimbal mixes both: the outer axis is
        fixed in b, the inner one in p).
    """
    axis: str
    angle: float
    rate: float
    accel: float = math.inf
    label: str = ""
    frame: str | None = None

    def __post_init__(self) -> None:
        if self.frame not in (None, "p", "b"):
            raise SchemeError(f"rotation frame must be 'p', 'b' or unset, got {self.frame!r}", key="frame")
        if self.axis not in AXIS_NAMES:
            raise SchemeError(f"rotation axis must be one of x, y, z, got {self.axis!r}", key="rotate")
        for name in ("angle", "rate", "accel"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or math.isnan(v):
                raise SchemeError(f"rotation {name} must be a number, got {v!r}", key=name)
        if self.angle == 0.0 or not math.isfinite(self.angle):
            raise SchemeError(f"rotation angle must be finite and non-zero, got {self.angle!r}", key="angle")
        if not (self.rate > 0.0 and math.isfinite(self.rate)):
            raise SchemeError(f"rotation rate must be positive and finite, got {self.rate!r}", key="rate")
        if not self.accel > 0.0:
            raise SchemeError(f"angular acceleration must be positive, got {self.accel!r}", key="accel")

    @property
    def profile(self) -> tuple[float, float, float]:
        """``(t_acc, t_cruise, peak_rate)``: acceleration time, s; constant-rate
        time, s; peak rate reached, rad/s (triangular profile when the angle is
        too short to reach ``rate``)."""
        ang = abs(self.angle)
        if math.isinf(self.accel):
            # durations are kept on a 1 ns grid (a mount controller's clock), so that
            # 180 deg at 3 deg/s lasts exactly 60 s despite the radian round-off;
            # the rate is then the angle over that duration
            t = round(ang / self.rate, 9) or ang / self.rate
            return 0.0, t, ang / t
        if self.rate**2 / self.accel <= ang:
            t_acc = self.rate / self.accel
            return t_acc, (ang - self.rate**2 / self.accel) / self.rate, self.rate
        t_acc = math.sqrt(ang / self.accel)
        return t_acc, 0.0, self.accel * t_acc

    @property
    def duration(self) -> float:
        """Segment duration, s."""
        t_acc, t_cru, _ = self.profile
        return 2.0 * t_acc + t_cru


@dataclass(frozen=True)
class Stop:
    """Hold the mount still.

    Parameters
    ----------
    duration : float
        Dwell time, s (> 0); ``nan`` while it is still to be derived.
    label : str
        Free label, typically the position letter.
    symbol : str or None
        Name of a dwell that is derived rather than given (``"Ts2"``); all
        stops that share a symbol share one derived value.
    """
    duration: float
    label: str = ""
    symbol: str | None = None

    def __post_init__(self) -> None:
        d = self.duration
        if not isinstance(d, (int, float)):
            raise SchemeError(f"stop duration must be a number, got {d!r}")
        if math.isnan(d):
            if not self.symbol:
                raise SchemeError("a stop without a duration needs a symbol to derive it")
        elif not (d > 0.0 and math.isfinite(d)):
            raise SchemeError(f"stop duration must be positive and finite, got {d!r}")


@dataclass(frozen=True)
class Cancellation:
    """What a scheme claims to cancel over one cycle.

    Parameters
    ----------
    rest : tuple of str
        Term names (see :mod:`rinscov.modulation`) whose cycle integral, for a
        vehicle at rest, must vanish.  ``"name@horizontal"`` restricts the
        claim to the body x and y components.
    coupling : tuple of str
        Terms whose rotation-coupling part (paper eq. 15) must vanish.
    tolerance : float
        Largest relative residual accepted (dimensionless).
    drift_tolerance : float or None, rad/s
        With an IMU's values (``rinscov check --imu``): the largest constant
        gyro error a claimed gyro term may leave over a cycle.
    accel_tolerance : float or None, m/s^2
        The same for accelerometer terms.
    position_tolerance : float or None, m
        The largest horizontal position error, up to 72 h at rest, that the
        term alone may cause with the IMU's value (linear model).
    """
    rest: tuple[str, ...] = ()
    coupling: tuple[str, ...] = ()
    tolerance: float = 1e-9
    drift_tolerance: float | None = None
    accel_tolerance: float | None = None
    position_tolerance: float | None = None


@dataclass(frozen=True)
class Scheme:
    """One rotation cycle of one IMU mount.

    Parameters
    ----------
    name : str
    segments : tuple of Rotate and Stop
    axes_frame : {"p", "b"}
        Frame in which rotation axes are fixed: ``"p"`` the IMU frame at the
        segment start (inner gimbal axis), ``"b"`` the body frame (outer axis).
    closed : bool
        Whether the cycle is declared to bring the mount back to its start
        (required for periodic repetition).
    cancels : Cancellation
    description : str
    """
    name: str
    segments: tuple[Rotate | Stop, ...]
    axes_frame: str = "p"
    closed: bool = True
    cancels: Cancellation = field(default_factory=Cancellation)
    description: str = ""

    def __post_init__(self) -> None:
        if self.axes_frame not in ("p", "b"):
            raise SchemeError(f"axes_frame must be 'p' or 'b', got {self.axes_frame!r}")
        if len(self.segments) == 0:
            raise SchemeError("a scheme needs at least one segment")
        for s in self.segments:
            if not isinstance(s, (Rotate, Stop)):
                raise SchemeError(f"segments must be Rotate or Stop, got {s!r}")
        if self.closed:
            err = float(np.max(np.abs(self.end_attitude() - np.eye(3))))
            if not err < CLOSURE_TOL:
                raise SchemeError(f"scheme {self.name!r} is declared closed, so its rotations must return the "
                                  f"mount to its start; they leave max |C_end - I| = {err:.3g} (or set closed = false)")

    def end_attitude(self) -> FloatArray:
        """``C_bp`` at the end of one cycle started from ``C_bp = I`` (3, 3):
        the product of the rotations (dwells do not matter)."""
        C = np.eye(3)
        for s in self.segments:
            if isinstance(s, Rotate):
                u = unit_axis(s.axis)
                u_p = u if (s.frame or self.axes_frame) == "p" else C.T @ u
                C = C @ rotation(u_p, s.angle)
        return C

    @property
    def symbols(self) -> tuple[str, ...]:
        """Names of dwells still to be derived, in order of appearance."""
        out: list[str] = []
        for s in self.segments:
            if isinstance(s, Stop) and math.isnan(s.duration) and s.symbol not in out:
                out.append(cast(str, s.symbol))         # a stop without a duration has a symbol
        return tuple(out)

    @property
    def resolved(self) -> bool:
        """True when every duration is known."""
        return not self.symbols

    def with_dwells(self, values: Mapping[str, float]) -> "Scheme":
        """Scheme with the symbolic dwells replaced by ``values`` (dict, s)."""
        segs: list[Rotate | Stop] = []
        for s in self.segments:
            if isinstance(s, Stop) and s.symbol in values and math.isnan(s.duration):
                segs.append(replace(s, duration=float(values[cast(str, s.symbol)])))
            else:
                segs.append(s)
        return replace(self, segments=tuple(segs))

    @property
    def period(self) -> float:
        """Cycle duration, s."""
        if not self.resolved:
            raise SchemeError(f"scheme {self.name!r} has underived dwells {self.symbols}")
        return float(math.fsum(s.duration for s in self.segments))

    @property
    def rotation_axes(self) -> list[str]:
        """Set of axis names the scheme rotates about."""
        return sorted({s.axis for s in self.segments if isinstance(s, Rotate)})


@dataclass(frozen=True)
class FusionTable:
    """An explicit selection table over one cycle of a joint schedule.

    ``rows`` holds ``(imu_index, t_start, t_end)`` in s from the cycle start
    of the schedule (IMU 0's cycle start); the rows must tile the cycle.
    """
    name: str
    rows: tuple[tuple[int, float, float], ...]
    description: str = ""


@dataclass(frozen=True)
class JointSchedule:
    """Several IMU mounts run together (paper section 3).

    Parameters
    ----------
    name : str
    schemes : tuple of Scheme
        One scheme per IMU; all must share one period.
    lags : tuple of float
        Time lag of each IMU's cycle behind the schedule's time origin, s:
        IMU k at time t is at the phase its scheme has at ``t - lags[k]``.
    tables : tuple of FusionTable
        Named explicit selection tables (the paper's split is one).
    description : str
    cancels : Cancellation
        What the fused navigation data is meant to cancel, per IMU.
    cancels_policies : tuple of str
        The fusion policies under which ``cancels`` is claimed.
    """
    name: str
    schemes: tuple[Scheme, ...]
    lags: tuple[float, ...]
    tables: tuple[FusionTable, ...] = ()
    description: str = ""
    cancels: Cancellation = field(default_factory=Cancellation)
    cancels_policies: tuple[str, ...] = ("paper",)

    def __post_init__(self) -> None:
        if len(self.schemes) < 2:
            raise SchemeError("a joint schedule needs at least two IMUs")
        if len(self.lags) != len(self.schemes):
            raise SchemeError("a joint schedule needs one lag per IMU")
        periods = [s.period for s in self.schemes]
        if max(periods) - min(periods) > 1e-9 * max(periods):
            raise SchemeError(f"the IMUs of a joint schedule must share one period, got {periods} s")

    @property
    def period(self) -> float:
        return self.schemes[0].period

    def table(self, name: str) -> FusionTable:
        for t in self.tables:
            if t.name == name:
                return t
        raise SchemeError(f"schedule {self.name!r} has no fusion table {name!r}; "
                          f"it has {[t.name for t in self.tables]}")


def from_psins_rows(rows: Iterable[Sequence[str | float]], name: str = "psins", axes_frame: str = "p",
                    **kw: Any) -> Scheme:
    """Scheme from the row table PSINS users keep.

    Parameters
    ----------
    rows : sequence of (axis, angle_deg, rotation_time_s, dwell_time_s)
        ``axis`` is 1/2/3 or "x"/"y"/"z"; a negative axis number reverses the
        angle.  The rotation runs at the constant rate
        ``|angle| / rotation_time``; a zero dwell adds no stop.
    name : str
        Name of the scheme.
    axes_frame : str
        Frame the rotation axes are given in, as in :class:`Scheme`.
    **kw
        Further :class:`Scheme` fields (``closed``, ``cancels``, ``description``).
    """
    if not isinstance(rows, (list, tuple)) or not rows:
        raise SchemeError(f"psins_rows: expected a list of [axis, angle_deg, rotation_s, dwell_s] rows, "
                          f"got {rows!r:.40}")
    segs: list[Rotate | Stop] = []
    for i, row in enumerate(rows):
        if not isinstance(row, (list, tuple)) or len(row) != 4:
            raise SchemeError(f"PSINS row {i + 1}: expected 4 columns [axis, angle_deg, rotation_s, dwell_s], "
                              f"got {row!r:.60}")
        axis, ang, t_rot, dwell = row
        sign = 1.0
        if isinstance(axis, str):
            axis = axis.strip().lower()
            if axis.startswith("-"):
                sign, axis = -1.0, axis[1:]
        else:
            if isinstance(axis, bool) or axis not in (1, 2, 3, -1, -2, -3):
                raise SchemeError(f"PSINS row {i + 1}: axis must be 1, 2 or 3 (or x, y, z), got {axis!r}")
            sign = math.copysign(1.0, axis)
            axis = AXIS_NAMES[abs(int(axis)) - 1]
        for col, v in (("angle_deg", ang), ("rotation_s", t_rot), ("dwell_s", dwell)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise SchemeError(f"PSINS row {i + 1}: {col} must be a finite plain number (the row format "
                                  f"has fixed units), got {v!r:.40}")
        ang, t_rot, dwell = float(ang), float(t_rot), float(dwell)
        if ang != 0.0:
            if not t_rot > 0.0:
                raise SchemeError(f"PSINS row {i + 1}: rotation time must be positive, got {t_rot}")
            segs.append(Rotate(axis, sign * math.radians(ang), math.radians(abs(ang)) / t_rot,
                               label=f"row {i + 1}"))
        if dwell < 0.0:
            raise SchemeError(f"PSINS row {i + 1}: dwell must not be negative, got {dwell}")
        if dwell > 0.0:
            segs.append(Stop(dwell, label=f"row {i + 1}"))
    return Scheme(name=name, segments=tuple(segs), axes_frame=axes_frame, **kw)


def unit_axis(name: str) -> FloatArray:
    """Unit vector of axis ``name`` (3,)."""
    return np.eye(3)[AXIS_NAMES.index(name)]
