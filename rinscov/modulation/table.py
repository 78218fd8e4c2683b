"""Rows of cycle integrals, drifts and IMU-scaled errors for the CLI table."""
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from numpy.typing import ArrayLike

from ..checks import FloatArray
from ..earth import DEG_PER_H
from ..imu import ImuErrors
from ..schemes import Scheme
from ..timeline import Timeline
from .closed import term_integrals
from .inputs import _as_timeline, _check_C_nb, _check_mode
from .terms import MODES, TERMS, term_info


@dataclass(frozen=True)
class IntegralRow:
    """One row of :func:`integral_table`.

    Attributes
    ----------
    term, mode : str
    integral : (3,) array, per unit error, b frame (units of :func:`term_integrals`)
    drift_up : float, up (n-frame) component of the integral over the period:
        rad/s (gyro) or m/s^2 (accel) per unit error, dimensionless for biases
    drift_up_deg_h : float or None, gyro terms per unit error in deg/h
        (see :func:`equivalent_drift_deg_h`); None for accelerometers
    error : (3,) array or None, integral times the IMU's value: rad or m/s
    error_drift_up : float or None, up component of ``error`` over the
        period: rad/s or m/s^2
    error_drift_up_deg_h : float or None, the same in deg/h (gyro only)
    """
    term: str
    mode: str
    integral: FloatArray
    drift_up: float
    drift_up_deg_h: float | None
    error: FloatArray | None = None
    error_drift_up: float | None = None
    error_drift_up_deg_h: float | None = None


def imu_value(imu: ImuErrors, term: str) -> float:
    """The value of one term in an :class:`~rinscov.imu.ImuErrors`, SI."""
    t = term_info(term)
    sens = imu.gyro if t.sensor == "gyro" else imu.accel
    if t.kind == "mis":
        return float(sens.misalignment[t.axis, t.input])
    return float({"bias": sens.bias, "scale": sens.scale, "asym": sens.asym}[t.kind][t.axis])


def integral_table(scheme_or_timeline: Scheme | Timeline, lat: float, imu: ImuErrors | None = None,
                   C_nb: ArrayLike | None = None, modes: Iterable[str] = MODES,
                   terms: Sequence[str] = TERMS) -> list[IntegralRow]:
    """Rows of cycle integrals for a CLI table.

    One row per term and mode in which the term is excited (biases in
    ``rest``; accelerometer terms not in ``coupling``).

    Parameters
    ----------
    scheme_or_timeline : Scheme or Timeline
    lat : float, rad
    imu : ImuErrors or None
        When given, every row also carries the integral times the IMU's
        value of the term.
    C_nb : (3, 3) array or None
    modes, terms : sequences of str

    Returns
    -------
    list of :class:`IntegralRow`
    """
    tl = _as_timeline(scheme_or_timeline)
    C = _check_C_nb(C_nb)
    T = tl.period
    rows = []
    for mode in modes:
        _check_mode(mode)
        ints = term_integrals(tl, lat=lat, C_nb=C, mode=mode, terms=terms)
        for term in terms:
            t = term_info(term)
            if (t.kind == "bias" and mode != "rest") or (t.sensor == "accel" and mode == "coupling"):
                continue
            I = ints[term]
            up = float((C @ I)[2]) / T
            up_dh = None if t.sensor == "accel" else (up if t.kind == "bias" else up / DEG_PER_H)
            kw: dict[str, Any] = {}
            if imu is not None:
                val = imu_value(imu, term)
                err = I * val
                eup = float((C @ err)[2]) / T
                kw = dict(error=err, error_drift_up=eup,
                          error_drift_up_deg_h=None if t.sensor == "accel" else eup / DEG_PER_H)
            rows.append(IntegralRow(term, mode, I, up, up_dh, **kw))
    return rows
