"""Strapdown navigator (the compiled step is :func:`rinscov.truth._kernels.nav_step`).

Algorithm (Savage 1998, parts 1-2; Titterton & Weston ch. 11), per sample of
length ``dt`` with sensor-frame increments ``dth`` (rad) and ``dv`` (m/s)
and those of the previous sample ``dth0``, ``dv0``:

* frame rates and gravity at the mid-interval, extrapolated from the last
  change: ``omega_in_n = omega_ie_n(L) + omega_en_n(L, v_n, h)``,
  ``zeta = omega_in_n dt``, ``g`` = WGS-84 normal gravity
  (:func:`rinscov.earth.gravity`);
* velocity: ``dv_x = dv + dth x dv / 2 + (dth0 x dv + dv0 x dth) / 12
  + dth x (dth x dv) / 6`` (rotation compensation to second order, which is
  exact for a constant rate and constant specific force, and two-sample
  sculling), ``dv_n = (I - [zeta x] / 2) C_nx dv_x``,
  ``v+ = v + dv_n + (g_n - (2 omega_ie_n + omega_en_n) x v) dt``;
* position: trapezoid ``dL = v_N / (R_M + h) dt``, ``dlambda = v_E / ((R_N
  + h) cos L) dt`` with compensated (Kahan) summation, so that the
  per-step rounding of a ~1e-8 rad increment to a ~1 rad latitude does not
  accumulate over 72 h;
* attitude: rotation vector ``phi = dth + dth0 x dth / 12`` (two-sample
  coning), ``q_nx+ = q(-zeta) * q_nx * q(phi)``, exact quaternions of the
  rotation vectors, renormalised;
* vertical channel ``fixed``: height and vertical velocity are reset to the
  truth after every step (as the linear model's ``fixed`` mode, which holds
  the vertical errors at zero); ``free``: integrated; ``damped``: the
  second-order loop on a perfect height reference (see
  :func:`rinscov.truth._kernels.nav_step`).

Frames
------
A single IMU is navigated in its own p frame, ``x = p``: ``q_np``.  The
encoder angle (the Timeline's ``C_bp(t)``, exact) gives the body attitude
``C_nb = C_np C_pb``.

A joint run navigates the fused stopped-IMU data (paper eq. 20) in the body
frame, ``x = b``: the increments of each weighted IMU are resolved in b
through its encoder matrix, ``dth_b = sum_k w_k C_bp_k dth_p_k`` (``C_bp_k``
is constant while IMU k is used, since it is stopped).  This is the same as
carrying the attitude across each switch as ``C_np_m = C_nb C_bp_m``, with
the previous increments of the coning and sculling terms expressed in the
frame of the new IMU.

Attitude error
--------------
``phi`` (ENU, rad) is defined by ``C_n'b = (I - [phi x]) C_nb`` (computed =
rotated by ``-phi`` from the truth; Titterton & Weston's convention):
``phi = -log(C_comp C_true^T)``.
"""
import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from ..checks import FloatArray
from ..frames import rotvec_to_dcm
from . import _kernels as K
from .config import TruthConfig


def dcm_to_quat(C: ArrayLike) -> FloatArray:
    """Scalar-first unit quaternion of DCM ``C`` (3, 3)."""
    x, y, z, w = Rotation.from_matrix(C).as_quat()
    q = np.array([w, x, y, z])
    return q if w >= 0 else -q


def initial_state(config: TruthConfig, vf: FloatArray, C_bp0: FloatArray | None = None) -> FloatArray:
    """Navigation state vector (see :func:`~rinscov.truth._kernels.nav_step`)
    at t = 0: truth plus the configured initial errors.

    ``C_bp0`` is the mount matrix of the navigated IMU (single-IMU runs);
    ``None`` navigates in b.
    """
    H, P, R, _, _, _ = K.euler(vf, 0.0)
    flat = np.zeros(9)
    K.cnb_euler(H, P, R, flat, 0)
    Ct = flat.reshape(3, 3)
    C = rotvec_to_dcm(-np.asarray(config.initial_attitude_error)) @ Ct
    if C_bp0 is not None:
        C = C @ C_bp0
    _, cL, RMh, RNh, _ = K.earth(config.latitude, config.height)
    dE, dN, dU = config.initial_position_error
    nav = np.zeros(K.NAV_SIZE)
    nav[0:4] = dcm_to_quat(C)
    nav[4:7] = config.motion.v_n + np.asarray(config.initial_velocity_error)
    nav[7] = config.latitude + dN / RMh
    nav[9] = config.longitude + dE / (RNh * cL)
    nav[11] = config.height + dU
    nav[30:32] = nav[4:6]          # the damping network starts settled on the computed velocity
    return nav
