"""Equivalent drift of the modulation integrals, residuals of cancellation
claims and the check of what a scheme declares it cancels.
"""
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..checks import FloatArray
from ..earth import DEG, DEG_PER_H
from ..schemes import JointSchedule, Scheme
from ..timeline import Timeline
from .closed import _closed
from .inputs import InputKey
from .terms import ModulationError, Term, parse_claim, term_info

CHECK_LAT = 45.0 * DEG
"""Default latitude of :func:`check_claims`, rad (see ``docs/modulation.md``
for which claims depend on it)."""
EXCITATION_FLOOR = 1e-12
"""An input channel whose integrated magnitude is below this fraction of the
largest channel of its triad counts as not excited (round-off of
``cos(pi/2)`` in the axes of multi-axis schemes)."""


def equivalent_drift(integrals: Mapping[str, ArrayLike], period: float) -> dict[str, FloatArray]:
    """Average rate of each integral over ``period`` (s): ``I / period``.

    Per unit error: rad/s per unit scale or misalignment (gyro), m/s^2 per
    unit (accel); for a bias the ratio is dimensionless (the part of the
    bias that survives the modulation).

    Parameters
    ----------
    integrals : dict term -> (3,) array
        Integrals from :func:`term_integrals` (or its relatives), units as
        there.
    period : float, s
        Length of the interval they were taken over; must be positive.

    Returns
    -------
    dict term -> (3,) array
    """
    if not period > 0:
        raise ModulationError(f"period must be positive, got {period!r}")
    return {t: np.asarray(v, dtype=float) / period for t, v in integrals.items()}


def equivalent_drift_deg_h(integrals: Mapping[str, ArrayLike], period: float) -> dict[str, FloatArray]:
    """Gyro terms of :func:`equivalent_drift` in deg/h per unit error.

    For a scale factor or misalignment the unit error is 1 (dimensionless)
    and the drift is in deg/h; for a bias the unit error is 1 deg/h, so the
    number is the surviving fraction.  Accelerometer terms are left out.

    Parameters
    ----------
    integrals : dict term -> (3,) array
        As in :func:`equivalent_drift` (SI units of :func:`term_integrals`).
    period : float, s
        Interval length, as in :func:`equivalent_drift`.
    """
    drift = equivalent_drift(integrals, period)
    return {t: (v if "_bias_" in t else v / DEG_PER_H) for t, v in drift.items() if t.startswith("gyro_")}


@dataclass(frozen=True)
class ClaimResult:
    """The evaluation of one cancellation claim of a scheme.

    Attributes
    ----------
    scheme : str, scheme name
    mode : {"rest", "coupling"}
    claim : str, as written in the scheme (``"gyro_bias_x@horizontal"``)
    term : str
    components : tuple of int, body axes checked
    residual : float, dimensionless (``docs/modulation.md``): the norm of
        the checked components of the cycle integral over the integral of
        ``|input|`` over the cycle; 0 when the input is never excited
    tolerance : float
    passed : bool, ``residual <= tolerance``
    integral : (3,) array, the term's cycle integral in b (units of
        :func:`term_integrals`), from which the residual is made
    imu : int or None, the IMU (from 0) of a joint schedule's fused-data
        claim; None for a scheme's own claim
    """
    scheme: str
    mode: str
    claim: str
    term: str
    components: tuple[int, ...]
    residual: float
    tolerance: float
    passed: bool
    integral: FloatArray = field(default_factory=lambda: np.zeros(3), compare=False)
    imu: int | None = None


def _input_key(t: Term) -> InputKey:
    return ("bias", None) if t.kind == "bias" else (t.sensor, t.input)


def residual(integral: ArrayLike, components: Iterable[int], absin: Mapping[InputKey, float], term: str) -> float:
    """Residual of one claim from a term's integral (3,) and the input
    magnitude integrals of :func:`input_magnitude_integrals`.

    Parameters
    ----------
    integral : (3,) array
        The term's integral, b frame, units of :func:`term_integrals`.
    components : sequence of int
        Components (0 = x, 1 = y, 2 = z) the claim says vanish.
    absin : dict (sensor, j) -> float
        Input magnitude integrals over the same interval (rad, m/s; s for
        the bias key).
    term : str
        Term name from :data:`TERMS`.

    Returns
    -------
    float, dimensionless: norm of the selected components over the matching
    input magnitude integral; 0 for a channel that is not excited
    (:data:`EXCITATION_FLOOR`).
    """
    t = term_info(term)
    key = _input_key(t)
    denom = absin[key]
    if t.kind != "bias":
        ref = max(absin[(t.sensor, j)] for j in range(3))
        if denom <= EXCITATION_FLOOR * ref:
            return 0.0
    if not denom > 0.0:
        return 0.0
    return float(np.linalg.norm(np.asarray(integral)[list(components)]) / denom)


def check_claims(scheme: Scheme, lat: float = CHECK_LAT, C_nb: ArrayLike | None = None) -> list[ClaimResult]:
    """Evaluate what a scheme declares it cancels (``scheme.cancels``).

    ``rest`` claims are checked with the full rest-mode input at latitude
    ``lat`` (default 45 deg), ``coupling`` claims with the mount rate only
    (paper eq. 15).  Bias and coupling residuals do not depend on the
    latitude; rest-mode scale-factor and misalignment residuals of the gyros
    do (``docs/modulation.md``).

    Parameters
    ----------
    scheme : Scheme
        The scheme whose ``cancels`` claims are checked over one cycle.
    lat : float, rad
        Latitude of the vehicle at rest; default :data:`CHECK_LAT`.
    C_nb : (3, 3) array or None
        Vehicle attitude, as in :func:`term_integrals` (None: identity).

    Returns
    -------
    list of :class:`ClaimResult`, rest claims first, in file order.
    """
    if not isinstance(scheme, Scheme):
        raise TypeError(f"check_claims takes a Scheme, got {type(scheme).__name__}")
    tl = Timeline(scheme)
    tol = scheme.cancels.tolerance
    results = []
    for mode, claims in (("rest", scheme.cancels.rest), ("coupling", scheme.cancels.coupling)):
        if not claims:
            continue
        parsed = [parse_claim(c) for c in claims]
        terms = tuple(dict.fromkeys(t for t, _ in parsed))
        ints, absin = _closed(tl, tl.lag, tl.lag + tl.period, lat, C_nb, mode, terms)
        for claim, (term, comps) in zip(claims, parsed):
            r = residual(ints[term], comps, absin, term)
            results.append(ClaimResult(scheme.name, mode, claim, term, tuple(comps), r, tol, r <= tol,
                                       np.asarray(ints[term], dtype=float)))
    return results


def check_joint_claims(schedule: JointSchedule, lat: float = CHECK_LAT, C_nb: ArrayLike | None = None,
                       policies: Iterable[str] | None = None) -> list[ClaimResult]:
    """Evaluate a joint schedule's fused-data claims (``schedule.cancels``)
    per IMU and fusion policy, over the data the fused navigation takes from
    that IMU (:func:`weighted_integrals_and_magnitudes`).

    Parameters
    ----------
    schedule : JointSchedule
    lat : float, rad
        Latitude of the vehicle at rest; default :data:`CHECK_LAT`.
    C_nb : (3, 3) array or None
        Vehicle attitude, as in :func:`term_integrals` (None: identity).
    policies : iterable of str or None
        Fusion policies (None: the ones the schedule's claims name).

    Returns
    -------
    list of :class:`ClaimResult`; ``scheme`` reads
    ``"<schedule> / IMU <k> / <policy>"``.
    """
    from ..fusion import Selector
    from .closed import weighted_integrals_and_magnitudes
    canc = schedule.cancels
    out = []
    for policy in (schedule.cancels_policies if policies is None else policies):
        sel = Selector(schedule, policy)
        for k in range(sel.n_imu):
            for mode, claims in (("rest", canc.rest), ("coupling", canc.coupling)):
                if not claims:
                    continue
                parsed = [parse_claim(c) for c in claims]
                terms = tuple(dict.fromkeys(t for t, _ in parsed))
                ints, absin = weighted_integrals_and_magnitudes(sel, k, lat, C_nb, mode, terms)
                for claim, (term, comps) in zip(claims, parsed):
                    r = residual(ints[term], comps, absin, term)
                    out.append(ClaimResult(f"{schedule.name} / IMU {k + 1} / {policy}", mode, claim, term,
                                           tuple(comps), r, canc.tolerance, r <= canc.tolerance,
                                           np.asarray(ints[term], dtype=float), k))
    return out
