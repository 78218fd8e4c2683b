"""Modulation integrals of sensor error terms over rotation cycles.

For an error term acting on the p-frame output of a triad, the error seen by
the navigation, projected into the body frame, is ``e_b(t) = C_bp(t) d_p(t)``
(paper eqs. 9-10 with ``C_nb`` pulled out).  This package integrates
``e_b`` over a rotation cycle (or any interval) *per unit error value*, in
closed form, segment by segment, and independently by adaptive quadrature.

Term names: ``{gyro,accel}_{bias,scale,asym}_{x,y,z}`` and
``{gyro,accel}_mis_{ij}`` (sensor i, input j), matching
:data:`rinscov.imu.PARAMETERS`.  Per unit error, with input ``x_p(t)``:

========  ==========================  ======================================
term      ``d_p``                     unit of the integral
========  ==========================  ======================================
bias_i    ``e_i``                     s (rad per rad/s, m/s per m/s^2)
scale_i   ``e_i x_i(t)``              rad (gyro) or m/s (accel) per unit
asym_i    ``e_i |x_i(t)|``            same (``k_minus sign(x) x``)
mis_ij    ``e_i x_j(t)``              same
========  ==========================  ======================================

Modes (which input drives the input-dependent terms; the vehicle is at rest
at latitude ``lat`` with constant attitude ``C_nb``):

``rest``      gyro ``x_p = C_pb C_bn omega_ie_n + omega_bp_p`` (eq. 8),
              accelerometer ``x_p = C_pb C_bn f_n``, ``f_n = [0, 0, g]``;
              bias terms are included;
``earth``     the vehicle's own part only (eq. 14 at rest): Earth rate for
              the gyros, the static specific force for the accelerometers;
``coupling``  the mount-rate part only, ``x_p = omega_bp_p`` (eq. 15);
              accelerometers have none, so their coupling integrals vanish.

Bias terms do not depend on an input and appear in ``rest`` only; for the
terms linear in the input, ``rest = earth + coupling``.

Modules: :mod:`.terms` (term names, components, modes), :mod:`.inputs` (the
inputs to the triads and the argument checks), :mod:`.closed` (the closed
form, also over the pieces of a fusion selector), :mod:`.quadrature` (the
independent adaptive quadrature), :mod:`.claims` (equivalent drift, residuals
of cancellation claims), :mod:`.table` (the rows of the CLI table) and
:mod:`.dwells` (dwell times that null bias integrals).
"""
from .claims import (
    CHECK_LAT,
    EXCITATION_FLOOR,
    ClaimResult,
    check_claims,
    check_joint_claims,
    equivalent_drift,
    equivalent_drift_deg_h,
    residual,
)
from .closed import (
    input_magnitude_integrals,
    integrals_and_magnitudes,
    segment_chunks,
    term_integrals,
    weighted_integrals_and_magnitudes,
    weighted_term_integrals,
)
from .dwells import derive_dwells
from .inputs import ACCEL_MIN_SAMPLES, ACCEL_STEP_RAD, InputKey, vehicle_input_b
from .quadrature import QUAD_EPSABS, quadrature_input_magnitudes, quadrature_integrals
from .table import IntegralRow, imu_value, integral_table
from .terms import COMPONENTS, MODES, SENSORS, TERMS, ModulationError, Term, parse_claim, term_info

__all__ = [
    "ACCEL_MIN_SAMPLES",
    "ACCEL_STEP_RAD",
    "CHECK_LAT",
    "COMPONENTS",
    "EXCITATION_FLOOR",
    "MODES",
    "QUAD_EPSABS",
    "SENSORS",
    "TERMS",
    "ClaimResult",
    "InputKey",
    "IntegralRow",
    "ModulationError",
    "Term",
    "check_claims",
    "check_joint_claims",
    "derive_dwells",
    "equivalent_drift",
    "equivalent_drift_deg_h",
    "imu_value",
    "input_magnitude_integrals",
    "integral_table",
    "integrals_and_magnitudes",
    "parse_claim",
    "quadrature_input_magnitudes",
    "quadrature_integrals",
    "residual",
    "segment_chunks",
    "term_info",
    "term_integrals",
    "vehicle_input_b",
    "weighted_integrals_and_magnitudes",
    "weighted_term_integrals",
]
