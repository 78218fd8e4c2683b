"""Compiled hot loops of the truth simulator (numba, no Python per sample).

Everything here works on a few packed float64 / int64 arrays (layouts
below) built by :mod:`rinscov.truth.imugen`, :mod:`rinscov.truth.inject`
and :mod:`rinscov.truth.simulate`.  Scalars travel as tuples so the inner
loop never allocates, and the inner functions run without numba's
reference counting (``_nrt=False``): with it, every array argument of every
call costs two atomic operations, which dominated the run time.

Layouts (``m`` IMU, ``k`` segment, ``j`` piece)
----------------------------------------------
``vf`` (VF_SIZE,)        vehicle: motion vector (config.Motion.vector) at
                          VF_MOT, sample context at VF_VEH (t_a, dt, lat_a,
                          lat_b, latdot_a, latdot_b, h, vE, vN, vU), C_nb at
                          t = 0 at VF_CNB, scratch C_nb at VF_CB, static
                          omega_ib_b and f_b at VF_STAT.
``mfl`` (m, 2)            lag, period (s).
``mint`` (m, 3)           number of segments, frame code (0 closed, 1 open
                          with p axes, 2 open with b axes), first cycle index
                          of ``Fpow``.
``pc`` (m, K, 3, 5)       piece start in the cycle, length, angle at start,
                          rate at start, acceleration.
``geo`` (m, K, 4, 3)      rows 0-2 ``C0`` (C_bp at the segment start), row 3
                          the axis ``u_p``.
``Fpow`` (m, NC, 3, 3)    cycle factors ``C_end^n`` of open schemes.
``mst`` (m, 3) int        current piece (cycle n, segment k, piece j).
``ms`` (m, MS_SIZE)       piece start / end times, ``A``, ``Rr`` (row-major
                          3x3), the static inputs seen through ``A``, the
                          end-value cache (t, omega_p, f_p, valid) and, for a
                          still mount on a static vehicle, the constant
                          omega_p, f_p and a flag; for a still mount, C_bp
                          (row-major) and a flag; the last jump of the mount
                          rate omega_bp_p (new minus old, rad/s) and the rate
                          before it; the lever arm (b, m) of the IMU's
                          accelerometers and a flag (1: non-zero) at MS_L, the
                          lever arm the navigator compensates and a flag (1:
                          compensate in p, mode 0) at MS_LH, and the
                          compensation of the current sample (p, m/s) at MS_LC.
``ep`` (m, 2, 9, 3)       per sensor (0 gyro, 1 accel): scale, asym, bias,
                          white, bias instability sigma, random walk, then the
                          misalignment rows.
``ept`` (m, 2, 2)         correlation time, quantum.

Mount pieces
------------
The mount angle is piecewise quadratic in time.  ``ms[m, 0:2]`` are the
absolute start and end of the current piece, where ``end`` is, by
construction, the same floating-point number as the next piece's start, so
consecutive pieces tile the time axis without gaps.  Inside a piece
``C_bp(t) = A R(u, theta(t)) Rr`` with ``A`` and ``Rr`` constant.
"""
import math

import numpy as np
from numba import njit

from ..earth import E2, GAMMA_E, K_SOMIGLIANA, M_RATIO, OMEGA_IE
from ..earth import A as A_WGS
from ..earth import F as F_WGS

_JIT = dict(cache=True, nogil=True, _nrt=False)
_JIT_ALLOC = dict(cache=True, nogil=True)

VF_MOT, VF_VEH, VF_CNB, VF_CB, VF_STAT, VF_SIZE = 0, 16, 26, 35, 44, 50
MS_BASE, MS_END, MS_A, MS_R, MS_Y, MS_C, MS_S, MS_CBP, MS_J = 0, 1, 2, 11, 20, 26, 34, 41, 51
MS_L, MS_LH, MS_LC, MS_SIZE = 57, 61, 65, 68
_TWELFTH = 1.0 / 12.0
_SIXTH = 1.0 / 6.0
_GL4_X = tuple(0.5 * (x + 1.0) for x in np.polynomial.legendre.leggauss(4)[0])
_GL4_W = tuple(0.5 * w for w in np.polynomial.legendre.leggauss(4)[1])
NAV_SIZE = 33
NAV_VACC = 32
"""Slot of ``nav`` holding the acceleration correction ``a_c`` (m/s^2) of the
third-order damped vertical loop (:func:`nav_step`)."""
N_OUT = 12
"""Output columns: t, position error E N U (m), velocity error E N U (m/s),
attitude error phi E N U (rad), latitude and longitude errors (rad)."""


# ------------------------------------------------------------------ earth
@njit(**_JIT)
def earth(lat, h):
    """``(sin L, cos L, R_M + h, R_N + h, g)`` (WGS-84, as rinscov.earth)."""
    sL = math.sin(lat)
    cL = math.cos(lat)
    s2 = sL * sL
    iw = 1.0 / math.sqrt(1.0 - E2 * s2)
    RN = A_WGS * iw
    RM = A_WGS * (1.0 - E2) * (iw * iw * iw)
    g = GAMMA_E * (1.0 + K_SOMIGLIANA * s2) * iw
    g = g * (1.0 - 2.0 / A_WGS * (1.0 + F_WGS + M_RATIO - 2.0 * F_WGS * s2) * h
             + 3.0 / (A_WGS * A_WGS) * h * h)
    return sL, cL, RM + h, RN + h, g


@njit(**_JIT)
def _latlon_rate(lat, h, vE, vN):
    _, cL, RMh, RNh, _ = earth(lat, h)
    return vN / RMh, vE / (RNh * cL)


@njit(**_JIT)
def _kahan(arr, i, x):
    # arr[i] is the running sum, arr[i + 1] the compensation (true = sum - comp)
    y = x - arr[i + 1]
    t = arr[i] + y
    arr[i + 1] = (t - arr[i]) - y
    arr[i] = t


@njit(**_JIT)
def truth_step(truth, h, vE, vN, dt):
    """Advance the true latitude / longitude (``truth``: lat, its
    compensation, lon, its compensation) over ``dt`` (classical RK4,
    compensated sums); returns the latitude rates at both ends."""
    lat = truth[0]
    k1a, k1o = _latlon_rate(lat, h, vE, vN)
    k2a, k2o = _latlon_rate(lat + 0.5 * dt * k1a, h, vE, vN)
    k3a, k3o = _latlon_rate(lat + 0.5 * dt * k2a, h, vE, vN)
    k4a, k4o = _latlon_rate(lat + dt * k3a, h, vE, vN)
    _kahan(truth, 0, dt * (k1a + 2.0 * k2a + 2.0 * k3a + k4a) / 6.0)
    _kahan(truth, 2, dt * (k1o + 2.0 * k2o + 2.0 * k3o + k4o) / 6.0)
    k5a, _ = _latlon_rate(truth[0], h, vE, vN)
    return k1a, k5a


# ------------------------------------------------------------ small algebra
@njit(**_JIT)
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(**_JIT)
def _mv_flat(a, o, x, y, z):
    """``M @ v`` for the row-major 3x3 ``M = a[o:o + 9]``."""
    return (a[o] * x + a[o + 1] * y + a[o + 2] * z,
            a[o + 3] * x + a[o + 4] * y + a[o + 5] * z,
            a[o + 6] * x + a[o + 7] * y + a[o + 8] * z)


@njit(**_JIT)
def _mtv_flat(a, o, x, y, z):
    """``M^T @ v`` for the row-major 3x3 ``M = a[o:o + 9]``."""
    return (a[o] * x + a[o + 3] * y + a[o + 6] * z,
            a[o + 1] * x + a[o + 4] * y + a[o + 7] * z,
            a[o + 2] * x + a[o + 5] * y + a[o + 8] * z)


@njit(**_JIT)
def _rot(ux, uy, uz, c, s, x, y, z):
    """``R(u, theta) @ v`` with ``c, s = cos, sin theta``."""
    d = (ux * x + uy * y + uz * z) * (1.0 - c)
    cx, cy, cz = _cross(ux, uy, uz, x, y, z)
    return x * c + cx * s + ux * d, y * c + cy * s + uy * d, z * c + cz * s + uz * d


@njit(**_JIT)
def _quat_rv(rx, ry, rz):
    """Quaternion of the rotation vector r (series below 1e-3 rad, exact in
    double precision and free of the square root)."""
    x2 = rx * rx + ry * ry + rz * rz
    if x2 < 1e-6:
        h2 = 0.25 * x2
        c = 1.0 - h2 * (0.5 - h2 * (1.0 / 24.0 - h2 / 720.0))
        k = 0.5 * (1.0 - h2 * (1.0 / 6.0 - h2 * (1.0 / 120.0 - h2 / 5040.0)))
    else:
        nrm = math.sqrt(x2)
        c = math.cos(0.5 * nrm)
        k = math.sin(0.5 * nrm) / nrm
    return c, k * rx, k * ry, k * rz


@njit(**_JIT)
def _qmul(a0, a1, a2, a3, b0, b1, b2, b3):
    return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
            a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
            a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0)


@njit(**_JIT)
def _qrot(q0, q1, q2, q3, x, y, z):
    """``C(q) @ v`` for a unit quaternion."""
    tx, ty, tz = _cross(q1, q2, q3, x, y, z)
    tx, ty, tz = 2.0 * tx, 2.0 * ty, 2.0 * tz
    ux, uy, uz = _cross(q1, q2, q3, tx, ty, tz)
    return x + q0 * tx + ux, y + q0 * ty + uy, z + q0 * tz + uz


@njit(**_JIT)
def quat_to_dcm(q0, q1, q2, q3, C):
    C[0, 0] = 1.0 - 2.0 * (q2 * q2 + q3 * q3)
    C[0, 1] = 2.0 * (q1 * q2 - q0 * q3)
    C[0, 2] = 2.0 * (q1 * q3 + q0 * q2)
    C[1, 0] = 2.0 * (q1 * q2 + q0 * q3)
    C[1, 1] = 1.0 - 2.0 * (q1 * q1 + q3 * q3)
    C[1, 2] = 2.0 * (q2 * q3 - q0 * q1)
    C[2, 0] = 2.0 * (q1 * q3 - q0 * q2)
    C[2, 1] = 2.0 * (q2 * q3 + q0 * q1)
    C[2, 2] = 1.0 - 2.0 * (q1 * q1 + q2 * q2)


@njit(**_JIT)
def _log_dcm(E):
    """Rotation vector of DCM ``E`` (exact log map)."""
    vx = 0.5 * (E[2, 1] - E[1, 2])
    vy = 0.5 * (E[0, 2] - E[2, 0])
    vz = 0.5 * (E[1, 0] - E[0, 1])
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    c = 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0)
    k = 1.0 + s * s / 6.0 if s < 1e-8 else math.atan2(s, c) / s
    return k * vx, k * vy, k * vz


# ---------------------------------------------------------------- vehicle
@njit(**_JIT)
def euler(vf, t):
    """Heading, pitch, roll and their rates at ``t`` (see config.Motion)."""
    a1 = vf[7] * t + vf[10]
    a2 = vf[8] * t + vf[11]
    a3 = vf[9] * t + vf[12]
    return (vf[0] + vf[4] * math.sin(a1), vf[1] + vf[5] * math.sin(a2), vf[2] + vf[6] * math.sin(a3),
            vf[4] * vf[7] * math.cos(a1), vf[5] * vf[8] * math.cos(a2), vf[6] * vf[9] * math.cos(a3))


@njit(**_JIT)
def cnb_euler(H, P, R, a, o):
    """``C_nb = Rz(-H) Rx(P) Ry(R)`` (rinscov.frames.dcm_from_euler_enu) into
    the row-major ``a[o:o + 9]``; returns ``(cos P, sin P, cos R, sin R)``
    for the callers that need them too."""
    cH, sH = math.cos(H), math.sin(H)
    cP, sP = math.cos(P), math.sin(P)
    cR, sR = math.cos(R), math.sin(R)
    ab = ((cH, sH * cP, -sH * sP), (-sH, cH * cP, -cH * sP), (0.0, sP, cP))
    for r in range(3):
        x, y, z = ab[r]
        a[o + 3 * r] = x * cR - z * sR
        a[o + 3 * r + 1] = y
        a[o + 3 * r + 2] = x * sR + z * cR
    return cP, sP, cR, sR


@njit(**_JIT)
def _omega_nb_b(cP, sP, cR, sR, dH, dP, dR):
    return cR * dP + sR * cP * dH, dR - sP * dH, sR * dP - cR * cP * dH


@njit(**_JIT)
def vehicle(t, kind, vf):
    """True ``omega_ib_b`` and ``f_b`` at time ``t`` (6-tuple).

    The latitude inside the sample is the cubic Hermite interpolant of the
    sample-end values and rates (its error ~ dt^4 d4L/dt4, below 1e-20 rad
    for a ship).
    """
    o = VF_VEH
    dtv = vf[o + 1]
    s = (t - vf[o]) / dtv
    s2 = s * s
    s3 = s2 * s
    lat = ((2.0 * s3 - 3.0 * s2 + 1.0) * vf[o + 2] + (s3 - 2.0 * s2 + s) * dtv * vf[o + 4]
           + (-2.0 * s3 + 3.0 * s2) * vf[o + 3] + (s3 - s2) * dtv * vf[o + 5])
    h = vf[o + 6]
    vE, vN, vU = vf[o + 7], vf[o + 8], vf[o + 9]
    sL, cL, RMh, RNh, g = earth(lat, h)
    wiey, wiez = OMEGA_IE * cL, OMEGA_IE * sL
    wenx, weny, wenz = -vN / RMh, vE / RNh, vE * sL / (cL * RNh)
    cx, cy, cz = _cross(wenx, 2.0 * wiey + weny, 2.0 * wiez + wenz, vE, vN, vU)
    if kind == 2:
        H, P, R, dH, dP, dR = euler(vf, t)
        cP, sP, cR, sR = cnb_euler(H, P, R, vf, VF_CB)
        wbx, wby, wbz = _omega_nb_b(cP, sP, cR, sR, dH, dP, dR)
        oc = VF_CB
    else:
        wbx, wby, wbz = 0.0, 0.0, 0.0
        oc = VF_CNB
    ox, oy, oz = _mtv_flat(vf, oc, wenx, wiey + weny, wiez + wenz)
    fx, fy, fz = _mtv_flat(vf, oc, cx, cy, cz + g)
    return ox + wbx, oy + wby, oz + wbz, fx, fy, fz


@njit(**_JIT)
def kinematics(t, kind, vf):
    """True ``omega_ib_b``, ``f_b`` (at the reference point), ``alpha`` and
    ``omega_eb_b`` at ``t`` (12-tuple), as :func:`vehicle` computes the first
    six.

    ``alpha = d omega_ib_b / dt = -omega_nb_b x (C_bn omega_in_n) + d
    omega_nb_b / dt``, the latter from the Euler angles' second derivatives
    ``-a w^2 sin(w t + phase)`` (as
    :meth:`rinscov.scenario.VehicleMotion.angular_acceleration`); the term
    ``C_bn d omega_in_n / dt`` is left out: about ``Omega cos L dL/dt`` ~ 6e-11
    rad/s^2 for a ship, below 1e-9 m/s^2 on a 10 m lever arm.  A constant
    attitude (``kind`` 0, 1) has ``omega_nb_b = 0`` and so ``alpha = 0``.
    ``omega_eb_b = C_bn omega_en_n + omega_nb_b`` (``= omega_ib_b - C_bn
    omega_ie_n``).
    """
    o = VF_VEH
    dtv = vf[o + 1]
    s = (t - vf[o]) / dtv
    s2 = s * s
    s3 = s2 * s
    lat = ((2.0 * s3 - 3.0 * s2 + 1.0) * vf[o + 2] + (s3 - 2.0 * s2 + s) * dtv * vf[o + 4]
           + (-2.0 * s3 + 3.0 * s2) * vf[o + 3] + (s3 - s2) * dtv * vf[o + 5])
    h = vf[o + 6]
    vE, vN, vU = vf[o + 7], vf[o + 8], vf[o + 9]
    sL, cL, RMh, RNh, g = earth(lat, h)
    wiey, wiez = OMEGA_IE * cL, OMEGA_IE * sL
    wenx, weny, wenz = -vN / RMh, vE / RNh, vE * sL / (cL * RNh)
    cx, cy, cz = _cross(wenx, 2.0 * wiey + weny, 2.0 * wiez + wenz, vE, vN, vU)
    ax = ay = az = 0.0
    if kind == 2:
        H, P, R, dH, dP, dR = euler(vf, t)
        cP, sP, cR, sR = cnb_euler(H, P, R, vf, VF_CB)
        wbx, wby, wbz = _omega_nb_b(cP, sP, cR, sR, dH, dP, dR)
        oc = VF_CB
        a1 = vf[7] * t + vf[10]
        a2 = vf[8] * t + vf[11]
        a3 = vf[9] * t + vf[12]
        ddH = -vf[4] * vf[7] * vf[7] * math.sin(a1)
        ddP = -vf[5] * vf[8] * vf[8] * math.sin(a2)
        ddR = -vf[6] * vf[9] * vf[9] * math.sin(a3)
        ax = -sR * dR * dP + cR * ddP + cR * dR * cP * dH - sR * sP * dP * dH + sR * cP * ddH
        ay = ddR - cP * dP * dH - sP * ddH
        az = cR * dR * dP + sR * ddP + sR * dR * cP * dH + cR * sP * dP * dH - cR * cP * ddH
    else:
        wbx, wby, wbz = 0.0, 0.0, 0.0
        oc = VF_CNB
    ox, oy, oz = _mtv_flat(vf, oc, wenx, wiey + weny, wiez + wenz)
    fx, fy, fz = _mtv_flat(vf, oc, cx, cy, cz + g)
    ex, ey, ez = _mtv_flat(vf, oc, wenx, weny, wenz)
    if kind == 2:
        qx, qy, qz = _cross(wbx, wby, wbz, ox, oy, oz)
        ax, ay, az = ax - qx, ay - qy, az - qz
    return (ox + wbx, oy + wby, oz + wbz, fx, fy, fz, ax, ay, az, ex + wbx, ey + wby, ez + wbz)


@njit(**_JIT)
def lever_term(wx, wy, wz, ax, ay, az, lx, ly, lz):
    """``alpha x l + omega x (omega x l)``: the specific force of a point at
    ``l`` of a rigid body minus that of its origin (body axes)."""
    px, py, pz = _cross(ax, ay, az, lx, ly, lz)
    qx, qy, qz = _cross(wx, wy, wz, lx, ly, lz)
    rx, ry, rz = _cross(wx, wy, wz, qx, qy, qz)
    return px + rx, py + ry, pz + rz


@njit(**_JIT)
def vehicle_at(t, kind, vf, lx, ly, lz):
    """True ``omega_ib_b`` and the specific force (b axes) at the point
    ``l`` of the body (6-tuple; :func:`vehicle` for ``l = 0``)."""
    k = kinematics(t, kind, vf)
    gx, gy, gz = lever_term(k[0], k[1], k[2], k[6], k[7], k[8], lx, ly, lz)
    return k[0], k[1], k[2], k[3] + gx, k[4] + gy, k[5] + gz


@njit(**_JIT)
def lever_increment(ta, tb, kind, vf, nsub, lx, ly, lz):
    """``int (alpha x l + omega x (omega x l)) dt`` over ``[ta, tb]`` in b,
    m/s: 4-point Gauss-Legendre on ``nsub`` equal parts (the same ``alpha``
    as the generator's; the closed form ``(omega(tb) - omega(ta)) x l`` of its
    first part would also hold the ``C_bn d omega_in_n / dt`` the generator
    leaves out)."""
    h = (tb - ta) / nsub
    sx = sy = sz = 0.0
    for q in range(nsub):
        t0 = ta + q * h
        for n in range(4):
            k = kinematics(t0 + h * _GL4_X[n], kind, vf)
            gx, gy, gz = lever_term(k[0], k[1], k[2], k[6], k[7], k[8], lx, ly, lz)
            w = _GL4_W[n] * h
            sx += w * gx
            sy += w * gy
            sz += w * gz
    return sx, sy, sz


# ------------------------------------------------------------------ mount
@njit(**_JIT)
def _next_piece(m, n, k, j, mint, pc):
    jj = j + 1
    while jj < 3:
        if pc[m, k, jj, 1] > 0.0:
            return n, k, jj
        jj += 1
    k2 = k + 1
    n2 = n
    if k2 >= mint[m, 0]:
        k2 = 0
        n2 = n + 1
    jj = 0
    while jj < 3 and not pc[m, k2, jj, 1] > 0.0:
        jj += 1
    return n2, k2, jj


@njit(**_JIT)
def set_piece(m, n, k, j, kind, vf, mfl, mint, pc, geo, Fpow, mst, ms):
    """Make ``(n, k, j)`` the current piece of IMU ``m``."""
    mst[m, 0], mst[m, 1], mst[m, 2] = n, k, j
    ms[m, MS_BASE] = (mfl[m, 0] + n * mfl[m, 1]) + pc[m, k, j, 0]
    n2, k2, j2 = _next_piece(m, n, k, j, mint, pc)
    ms[m, MS_END] = (mfl[m, 0] + n2 * mfl[m, 1]) + pc[m, k2, j2, 0]
    fr = mint[m, 1]
    for r in range(3):
        for c in range(3):
            ms[m, MS_R + 3 * r + c] = 1.0 if r == c else 0.0
            if fr == 1:
                F = Fpow[m, n - mint[m, 2]]
                ms[m, MS_A + 3 * r + c] = (F[r, 0] * geo[m, k, 0, c] + F[r, 1] * geo[m, k, 1, c]
                                           + F[r, 2] * geo[m, k, 2, c])
            else:
                ms[m, MS_A + 3 * r + c] = geo[m, k, r, c]
    if fr == 2:
        F = Fpow[m, n - mint[m, 2]]
        for r in range(3):
            for c in range(3):
                ms[m, MS_R + 3 * r + c] = F[r, c]
    # a static vehicle's inputs seen through A, once per piece
    o = VF_STAT
    ms[m, MS_Y], ms[m, MS_Y + 1], ms[m, MS_Y + 2] = _mtv_flat(ms[m], MS_A, vf[o], vf[o + 1], vf[o + 2])
    if ms[m, MS_L + 3] == 1.0:
        # the constant omega x (omega x l) of a static vehicle at the IMU's point (alpha = 0)
        gx, gy, gz = lever_term(vf[o], vf[o + 1], vf[o + 2], 0.0, 0.0, 0.0,
                                ms[m, MS_L], ms[m, MS_L + 1], ms[m, MS_L + 2])
        ms[m, MS_Y + 3], ms[m, MS_Y + 4], ms[m, MS_Y + 5] = _mtv_flat(ms[m], MS_A, vf[o + 3] + gx,
                                                                      vf[o + 4] + gy, vf[o + 5] + gz)
    else:
        ms[m, MS_Y + 3], ms[m, MS_Y + 4], ms[m, MS_Y + 5] = _mtv_flat(ms[m], MS_A, vf[o + 3], vf[o + 4],
                                                                      vf[o + 5])
    ms[m, MS_C + 7] = 0.0
    still = pc[m, k, j, 3] == 0.0 and pc[m, k, j, 4] == 0.0
    # still mount: the encoder matrix is constant over the piece
    ms[m, MS_CBP + 9] = 0.0
    if still:
        th = pc[m, k, j, 2]
        for c in range(3):
            x, y, z = mount_cbp_apply(m, th, 1.0 if c == 0 else 0.0, 1.0 if c == 1 else 0.0,
                                      1.0 if c == 2 else 0.0, mst, ms, mint, geo)
            ms[m, MS_CBP + c], ms[m, MS_CBP + 3 + c], ms[m, MS_CBP + 6 + c] = x, y, z
        ms[m, MS_CBP + 9] = 1.0
    # still mount on a static vehicle: constant inputs over the whole piece
    ms[m, MS_S + 6] = 0.0
    if kind == 0 and still:
        e = _endpoint(m, ms[m, MS_BASE], kind, vf, mst, ms, mint, pc, geo)
        for i in range(6):
            ms[m, MS_S + i] = e[i]
        ms[m, MS_S + 6] = 1.0


@njit(**_JIT)
def theta(m, t, mst, ms, pc):
    """Mount angle and rate of IMU ``m`` at ``t`` in its current piece."""
    k, j = mst[m, 1], mst[m, 2]
    s = t - ms[m, MS_BASE]
    a = pc[m, k, j, 4]
    w = pc[m, k, j, 3]
    return pc[m, k, j, 2] + s * (w + 0.5 * a * s), w + a * s


@njit(**_JIT)
def mount_cbp_apply(m, th, x, y, z, mst, ms, mint, geo):
    """``C_bp @ v`` at mount angle ``th`` of the current piece."""
    k = mst[m, 1]
    if mint[m, 1] == 2:
        x, y, z = _mv_flat(ms[m], MS_R, x, y, z)
    x, y, z = _rot(geo[m, k, 3, 0], geo[m, k, 3, 1], geo[m, k, 3, 2], math.cos(th), math.sin(th), x, y, z)
    return _mv_flat(ms[m], MS_A, x, y, z)


@njit(**_JIT)
def still_cbp_apply(m, th, x, y, z, mst, ms, mint, geo):
    """``C_bp @ v`` for IMU ``m``, from the cached matrix when its mount is
    still."""
    if ms[m, MS_CBP + 9] == 1.0:
        return _mv_flat(ms[m], MS_CBP, x, y, z)
    return mount_cbp_apply(m, th, x, y, z, mst, ms, mint, geo)


@njit(**_JIT)
def mount_cbp(m, th, mst, ms, mint, geo, C):
    """``C_bp`` at mount angle ``th`` of the current piece, into ``C`` (3, 3)."""
    for c in range(3):
        C[0, c], C[1, c], C[2, c] = mount_cbp_apply(m, th, 1.0 if c == 0 else 0.0, 1.0 if c == 1 else 0.0,
                                                    1.0 if c == 2 else 0.0, mst, ms, mint, geo)


# ------------------------------------------------------- |x| integration
@njit(**_JIT)
def _prim(a, c1, c2, s):
    return s * (a + s * (0.5 * c1 + s * c2 / 3.0))


@njit(**_JIT)
def abs_integral(ya, yb, I, d):
    """``int |y|`` over an interval of length ``d`` from the end values
    ``ya``, ``yb`` and the integral ``I`` of ``y``: exact for a quadratic
    ``y`` (the quadratic through the three data), split at its roots."""
    m = I / d
    c2 = 3.0 * (ya + yb - 2.0 * m)
    c1 = yb - ya - c2
    if (ya > 0.0 and yb > 0.0) or (ya < 0.0 and yb < 0.0):
        # no sign change at the ends: only a vertex inside can cross zero
        if c2 == 0.0:
            return abs(I)
        sv = -c1 / (2.0 * c2)
        if not (0.0 < sv < 1.0) or (ya + sv * (c1 + c2 * sv)) * ya > 0.0:
            return abs(I)
    r1 = 2.0
    r2 = 2.0
    if c2 == 0.0:
        if c1 != 0.0:
            r1 = -ya / c1
    else:
        disc = c1 * c1 - 4.0 * c2 * ya
        if disc >= 0.0:
            qq = -0.5 * (c1 + math.copysign(math.sqrt(disc), c1))
            if qq != 0.0:
                r1 = qq / c2
                r2 = ya / qq
            else:
                r1 = 0.0
                r2 = 0.0
    if r1 > r2:
        r1, r2 = r2, r1
    has1 = 0.0 < r1 < 1.0
    has2 = 0.0 < r2 < 1.0 and r2 != r1
    if not has1 and not has2:
        return abs(I)
    P0 = 0.0
    tot = 0.0
    if has1:
        P1 = _prim(ya, c1, c2, r1)
        tot += abs(P1 - P0)
        P0 = P1
    if has2:
        P1 = _prim(ya, c1, c2, r2)
        tot += abs(P1 - P0)
        P0 = P1
    tot += abs(_prim(ya, c1, c2, 1.0) - P0)
    return tot * d


# ------------------------------------------------------------ generation
@njit(**_JIT)
def _endpoint(m, t, kind, vf, mst, ms, mint, pc, geo):
    """``omega_ip_p`` and ``f_p`` of IMU ``m`` at ``t`` (current piece);
    ``f_p`` is the specific force at the IMU's lever arm ``ms[m, MS_L:]``."""
    th, thd = theta(m, t, mst, ms, pc)
    k = mst[m, 1]
    ux, uy, uz = geo[m, k, 3, 0], geo[m, k, 3, 1], geo[m, k, 3, 2]
    msm = ms[m]
    if kind == 0:
        yx, yy, yz = msm[MS_Y], msm[MS_Y + 1], msm[MS_Y + 2]
        zx, zy, zz = msm[MS_Y + 3], msm[MS_Y + 4], msm[MS_Y + 5]
    else:
        if msm[MS_L + 3] == 1.0:
            # the accelerometers sense the specific force at their own point
            wx, wy, wz, fx, fy, fz = vehicle_at(t, kind, vf, msm[MS_L], msm[MS_L + 1], msm[MS_L + 2])
        else:
            wx, wy, wz, fx, fy, fz = vehicle(t, kind, vf)
        yx, yy, yz = _mtv_flat(msm, MS_A, wx, wy, wz)
        zx, zy, zz = _mtv_flat(msm, MS_A, fx, fy, fz)
    c, s = math.cos(th), math.sin(th)
    ox, oy, oz = _rot(ux, uy, uz, c, -s, yx, yy, yz)
    ox, oy, oz = ox + ux * thd, oy + uy * thd, oz + uz * thd
    gx, gy, gz = _rot(ux, uy, uz, c, -s, zx, zy, zz)
    if mint[m, 1] == 2:
        ox, oy, oz = _mtv_flat(msm, MS_R, ox, oy, oz)
        gx, gy, gz = _mtv_flat(msm, MS_R, gx, gy, gz)
    return ox, oy, oz, gx, gy, gz


@njit(**_JIT)
def _sub_interval(m, ta, tb, kind, vf, mst, ms, mint, pc, geo, gl, nsub, res):
    """Add the increments of IMU ``m`` over ``[ta, tb]`` (inside one piece)
    to ``res`` (4, 3): int omega_ip_p, int f_p, int |omega_ip_p|, int |f_p|."""
    d = tb - ta
    k, j = mst[m, 1], mst[m, 2]
    msm = ms[m]
    if msm[MS_S + 6] == 1.0:
        for i in range(3):
            x = msm[MS_S + i] * d
            res[0, i] += x
            res[2, i] += abs(x)
            x = msm[MS_S + 3 + i] * d
            res[1, i] += x
            res[3, i] += abs(x)
        return
    # values at both ends (the start is usually the previous end)
    if msm[MS_C + 7] == 1.0 and msm[MS_C] == ta:
        o = MS_C + 1
        ea = (msm[o], msm[o + 1], msm[o + 2], msm[o + 3], msm[o + 4], msm[o + 5])
    else:
        ea = _endpoint(m, ta, kind, vf, mst, ms, mint, pc, geo)
    eb = _endpoint(m, tb, kind, vf, mst, ms, mint, pc, geo)
    msm[MS_C] = tb
    for i in range(6):
        msm[MS_C + 1 + i] = eb[i]
    msm[MS_C + 7] = 1.0
    if kind == 0 and pc[m, k, j, 4] == 0.0:
        # closed form: theta linear, int R(u, theta)^T y = P y d + Q y C1 - S y S1
        w = pc[m, k, j, 3]
        sa = ta - msm[MS_BASE]
        sb = tb - msm[MS_BASE]
        x = 0.5 * w * d
        x2 = x * x
        sinc = 1.0 - x2 * (1.0 / 6.0 - x2 * (1.0 / 120.0 - x2 / 5040.0)) if x2 < 1e-6 else math.sin(x) / x
        thm = pc[m, k, j, 2] + w * 0.5 * (sa + sb)
        C1 = d * math.cos(thm) * sinc
        S1 = d * math.sin(thm) * sinc
        ux, uy, uz = geo[m, k, 3, 0], geo[m, k, 3, 1], geo[m, k, 3, 2]
        yx, yy, yz = msm[MS_Y], msm[MS_Y + 1], msm[MS_Y + 2]
        p = ux * yx + uy * yy + uz * yz
        cx, cy, cz = _cross(ux, uy, uz, yx, yy, yz)
        dth = w * (sb - sa) + p * d
        Iw0 = ux * dth + (yx - ux * p) * C1 - cx * S1
        Iw1 = uy * dth + (yy - uy * p) * C1 - cy * S1
        Iw2 = uz * dth + (yz - uz * p) * C1 - cz * S1
        yx, yy, yz = msm[MS_Y + 3], msm[MS_Y + 4], msm[MS_Y + 5]
        p = ux * yx + uy * yy + uz * yz
        cx, cy, cz = _cross(ux, uy, uz, yx, yy, yz)
        If0 = ux * p * d + (yx - ux * p) * C1 - cx * S1
        If1 = uy * p * d + (yy - uy * p) * C1 - cy * S1
        If2 = uz * p * d + (yz - uz * p) * C1 - cz * S1
        if mint[m, 1] == 2:
            Iw0, Iw1, Iw2 = _mtv_flat(msm, MS_R, Iw0, Iw1, Iw2)
            If0, If1, If2 = _mtv_flat(msm, MS_R, If0, If1, If2)
    else:
        Iw0 = Iw1 = Iw2 = If0 = If1 = If2 = 0.0
        h = d / nsub
        for q in range(nsub):
            t0 = ta + q * h
            for jn in range(gl.shape[1]):
                e = _endpoint(m, t0 + h * gl[0, jn], kind, vf, mst, ms, mint, pc, geo)
                wq = gl[1, jn] * h
                Iw0 += wq * e[0]
                Iw1 += wq * e[1]
                Iw2 += wq * e[2]
                If0 += wq * e[3]
                If1 += wq * e[4]
                If2 += wq * e[5]
    res[0, 0] += Iw0
    res[0, 1] += Iw1
    res[0, 2] += Iw2
    res[1, 0] += If0
    res[1, 1] += If1
    res[1, 2] += If2
    res[2, 0] += abs_integral(ea[0], eb[0], Iw0, d)
    res[2, 1] += abs_integral(ea[1], eb[1], Iw1, d)
    res[2, 2] += abs_integral(ea[2], eb[2], Iw2, d)
    res[3, 0] += abs_integral(ea[3], eb[3], If0, d)
    res[3, 1] += abs_integral(ea[4], eb[4], If1, d)
    res[3, 2] += abs_integral(ea[5], eb[5], If2, d)


@njit(**_JIT)
def _advance(m, kind, vf, mfl, mint, pc, geo, Fpow, mst, ms):
    """Move IMU ``m`` to its next piece; True if the mount rate jumps there
    (a rotation starting or stopping at infinite acceleration), the jump
    being added to ``ms[m, MS_J:MS_J + 3]`` (p axes; exact for closed
    schemes and axes fixed in p)."""
    n, k, j = mst[m, 0], mst[m, 1], mst[m, 2]
    w0 = pc[m, k, j, 3] + pc[m, k, j, 4] * pc[m, k, j, 1]
    u0x, u0y, u0z = geo[m, k, 3, 0], geo[m, k, 3, 1], geo[m, k, 3, 2]
    n2, k2, j2 = _next_piece(m, n, k, j, mint, pc)
    set_piece(m, n2, k2, j2, kind, vf, mfl, mint, pc, geo, Fpow, mst, ms)
    w1 = pc[m, k2, j2, 3]
    dx = u0x * w0 - geo[m, k2, 3, 0] * w1
    dy = u0y * w0 - geo[m, k2, 3, 1] * w1
    dz = u0z * w0 - geo[m, k2, 3, 2] * w1
    jump = dx * dx + dy * dy + dz * dz > 1e-24
    if jump:
        ms[m, MS_J] -= dx
        ms[m, MS_J + 1] -= dy
        ms[m, MS_J + 2] -= dz
        ms[m, MS_J + 3] = u0x * w0
        ms[m, MS_J + 4] = u0y * w0
        ms[m, MS_J + 5] = u0z * w0
    return jump


@njit(**_JIT)
def _lever_comp_p(m, ta, tb, kind, vf, mst, ms, mint, pc, geo, nsub):
    """Add ``int C_pb (alpha x l + omega x (omega x l)) dt`` over ``[ta, tb]``
    (inside one piece), ``l`` the compensated lever arm ``ms[m, MS_LH:]``, to
    ``ms[m, MS_LC:]``: the navigator's compensation in the p frame, with
    ``C_pb`` from the encoder (4-point Gauss-Legendre on ``nsub`` parts)."""
    lx, ly, lz = ms[m, MS_LH], ms[m, MS_LH + 1], ms[m, MS_LH + 2]
    h = (tb - ta) / nsub
    for q in range(nsub):
        t0 = ta + q * h
        for n in range(4):
            t = t0 + h * _GL4_X[n]
            k = kinematics(t, kind, vf)
            gx, gy, gz = lever_term(k[0], k[1], k[2], k[6], k[7], k[8], lx, ly, lz)
            th, _ = theta(m, t, mst, ms, pc)
            w = _GL4_W[n] * h
            # (C_pb g)_i = (C_bp e_i) . g
            for i in range(3):
                cx, cy, cz = mount_cbp_apply(m, th, 1.0 if i == 0 else 0.0, 1.0 if i == 1 else 0.0,
                                             1.0 if i == 2 else 0.0, mst, ms, mint, geo)
                ms[m, MS_LC + i] += w * (cx * gx + cy * gy + cz * gz)


@njit(**_JIT)
def generate(m, a, b, kind, vf, mfl, mint, pc, geo, Fpow, mst, ms, gl, nsub, res):
    """Exact ideal increments of IMU ``m`` over the sample ``[a, b]`` into
    ``res`` (zeroed here), split at every piece boundary inside.  Returns 0,
    1 when the mount rate jumps at ``a`` (the jump in ``ms[m, MS_J:]``), 2
    when it jumps inside the sample.  With ``ms[m, MS_LH + 3]`` set, the
    navigator's lever-arm compensation of the sample (p frame, split at the
    same piece boundaries) goes to ``ms[m, MS_LC:]``."""
    jump = 0
    ms[m, MS_J] = ms[m, MS_J + 1] = ms[m, MS_J + 2] = 0.0
    ms[m, MS_J + 3] = ms[m, MS_J + 4] = ms[m, MS_J + 5] = 0.0
    while ms[m, MS_END] <= a:
        if _advance(m, kind, vf, mfl, mint, pc, geo, Fpow, mst, ms):
            jump = 1
    comp = ms[m, MS_LH + 3] == 1.0
    if comp:
        ms[m, MS_LC] = ms[m, MS_LC + 1] = ms[m, MS_LC + 2] = 0.0
    if ms[m, MS_S + 6] == 1.0 and ms[m, MS_END] >= b:
        # the common case: a still mount on a static vehicle all through the sample
        d = b - a
        for i in range(3):
            x = ms[m, MS_S + i] * d
            res[0, i] = x
            res[2, i] = abs(x)
            x = ms[m, MS_S + 3 + i] * d
            res[1, i] = x
            res[3, i] = abs(x)
        if comp:
            _lever_comp_p(m, a, b, kind, vf, mst, ms, mint, pc, geo, nsub)
        return jump
    for r in range(4):
        for c in range(3):
            res[r, c] = 0.0
    ta = a
    while True:
        e = ms[m, MS_END]
        if e >= b:
            _sub_interval(m, ta, b, kind, vf, mst, ms, mint, pc, geo, gl, nsub, res)
            if comp:
                _lever_comp_p(m, ta, b, kind, vf, mst, ms, mint, pc, geo, nsub)
            break
        if e > ta:
            _sub_interval(m, ta, e, kind, vf, mst, ms, mint, pc, geo, gl, nsub, res)
            if comp:
                _lever_comp_p(m, ta, e, kind, vf, mst, ms, mint, pc, geo, nsub)
            ta = e
        if _advance(m, kind, vf, mfl, mint, pc, geo, Fpow, mst, ms):
            jump = 2
    return jump


# --------------------------------------------------------------- errors
@njit(**_JIT)
def advance_sensor_states(m, dt, ep, ept, sst, need, nbuf, contrib):
    """Step the Gauss-Markov and random-walk bias states of IMU ``m`` over
    one sample with the normals in ``nbuf[m, 6:12]`` and ``nbuf[m, 12:18]``;
    ``contrib[s, i]`` gets their integral over the sample (trapezoid of the
    end values)."""
    use_gm = need[m, 1] != 0
    use_rw = need[m, 2] != 0
    for s in range(2):
        if use_gm:
            phi = math.exp(-dt / ept[m, s, 0])
            kk = math.sqrt(1.0 - phi * phi)
        for i in range(3):
            c = 0.0
            if use_gm:
                b0 = sst[m, s, 0, i]
                b1 = phi * b0 + ep[m, s, 4, i] * kk * nbuf[m, 6 + 3 * s + i]
                sst[m, s, 0, i] = b1
                c += 0.5 * (b0 + b1) * dt
            if use_rw:
                r0 = sst[m, s, 1, i]
                r1 = r0 + ep[m, s, 5, i] * math.sqrt(dt) * nbuf[m, 12 + 3 * s + i]
                sst[m, s, 1, i] = r1
                c += 0.5 * (r0 + r1) * dt
            contrib[s, i] = c


@njit(**_JIT)
def inject(m, dt, res, ep, ept, sst, need, nbuf, contrib, out):
    """Measured increments of IMU ``m`` (``out`` (2, 3): angle, velocity)
    from the ideal ones in ``res`` (see :func:`generate`)::

        out = x + scale x + asym int|x| + mis x + bias dt
              + white sqrt(dt) n + int(GM + RW) dt, then quantised,

    ``n`` being the white normals ``nbuf[m, 0:6]``.
    """
    sq = math.sqrt(dt)
    use_wn = need[m, 0] != 0
    for s in range(2):
        x0, x1, x2 = res[s, 0], res[s, 1], res[s, 2]
        e = ep[m, s]
        for i in range(3):
            # rows 6-8: misalignment with the symmetric scale factor on the diagonal
            y = (e[6 + i, 0] * x0 + e[6 + i, 1] * x1 + e[6 + i, 2] * x2 + e[1, i] * res[2 + s, i]
                 + e[2, i] * dt + contrib[s, i])
            if use_wn:
                y += e[3, i] * sq * nbuf[m, 3 * s + i]
            y += res[s, i]
            q = ept[m, s, 1]
            if q > 0.0:
                tot = y + sst[m, s, 2, i]
                y = q * math.floor(tot / q + 0.5)
                sst[m, s, 2, i] = tot - y
            out[s, i] = y


@njit(**_JIT_ALLOC)
def flicker_advance(m, dt, fpar, fst, fg, contrib, reset):
    """Step IMU ``m``'s flicker Gauss-Markov biases (``fpar[m, s, n]`` = tau,
    sigma x, y, z; states ``fst[m, s, n]``) over one sample with normals of
    its own Generator ``fg`` and add their integral (trapezoid of the end
    values) to ``contrib`` (2, 3), zeroed first when ``reset`` (no other
    bias state wrote it this sample)."""
    if reset:
        for s in range(2):
            for i in range(3):
                contrib[s, i] = 0.0
    for s in range(2):
        for n in range(fpar.shape[2]):
            if fpar[m, s, n, 1] == 0.0 and fpar[m, s, n, 2] == 0.0 and fpar[m, s, n, 3] == 0.0:
                continue
            phi = math.exp(-dt / fpar[m, s, n, 0])
            kk = math.sqrt(1.0 - phi * phi)
            for i in range(3):
                b0 = fst[m, s, n, i]
                b1 = phi * b0 + fpar[m, s, n, 1 + i] * kk * fg.standard_normal()
                fst[m, s, n, i] = b1
                contrib[s, i] += 0.5 * (b0 + b1) * dt


@njit(**_JIT)
def higher_order(m, a, b, res, hp, tp):
    """Add IMU ``m``'s g-sensitive, second-order and temperature errors to its
    ideal increments ``res`` over ``[a, b]`` (in place, before
    :func:`inject`)::

        d int omega_i = sum_j G_ij int f_j + bT_g,i int dT dt
        d int f_i     = k2_i (int f_i)^2 / dt + bT_a,i int dT dt

    (``(int f)^2 / dt = int f^2 dt`` for a constant specific force over the
    sample, as on a stopped mount; the error otherwise is of second order in
    the sample's variation of ``f``), with ``int dT dt`` of ``dT(t) = A
    exp(-t / tau) + C sin(2 pi t / P + phase)`` in closed form."""
    dt = b - a
    A, tau, C, P, ph = tp[0], tp[1], tp[2], tp[3], tp[4]
    idT = 0.0
    if A != 0.0:
        idT += A * tau * (math.exp(-a / tau) - math.exp(-b / tau))
    if C != 0.0:
        w = 2.0 * math.pi / P
        idT += C / w * (math.cos(w * a + ph) - math.cos(w * b + ph))
    f0, f1, f2 = res[1, 0], res[1, 1], res[1, 2]
    for i in range(3):
        res[0, i] += hp[m, 3 * i] * f0 + hp[m, 3 * i + 1] * f1 + hp[m, 3 * i + 2] * f2 + hp[m, 12 + i] * idT
    res[1, 0] += hp[m, 9] * f0 * f0 / dt + hp[m, 15] * idT
    res[1, 1] += hp[m, 10] * f1 * f1 / dt + hp[m, 16] * idT
    res[1, 2] += hp[m, 11] * f2 * f2 / dt + hp[m, 17] * idT


# ------------------------------------------------------------ navigation
@njit(**_JIT)
def _two_sample(tx, ty, tz, vx, vy, vz, px, py, pz, pvx, pvy, pvz):
    """Rotation vector and velocity increment in the start frame: two-sample
    coning and sculling, rotation compensation to second order."""
    c1x, c1y, c1z = _cross(px, py, pz, tx, ty, tz)
    rx, ry, rz = _cross(tx, ty, tz, vx, vy, vz)
    rrx, rry, rrz = _cross(tx, ty, tz, rx, ry, rz)
    s1x, s1y, s1z = _cross(px, py, pz, vx, vy, vz)
    s2x, s2y, s2z = _cross(pvx, pvy, pvz, tx, ty, tz)
    return (tx + c1x * _TWELFTH, ty + c1y * _TWELFTH, tz + c1z * _TWELFTH,
            vx + 0.5 * rx + (s1x + s2x) * _TWELFTH + rrx * _SIXTH,
            vy + 0.5 * ry + (s1y + s2y) * _TWELFTH + rry * _SIXTH,
            vz + 0.5 * rz + (s1z + s2z) * _TWELFTH + rrz * _SIXTH)


@njit(**_JIT)
def _fit3(i1, i2, i3, h):
    """``omega = a + b t + c t^2`` on ``[0, h]`` whose integrals over the
    last three samples are ``i1``, ``i2``, ``i3`` (one axis)."""
    return (-i1 + 5.0 * i2 + 2.0 * i3) / (6.0 * h), (i3 - i2) / (h * h), (i1 - 2.0 * i2 + i3) / (2.0 * h * h * h)


@njit(**_JIT)
def _three_sample(nav, tx, ty, tz, vx, vy, vz, h):
    """Rotation vector and velocity increment in the start frame from
    quadratic fits of rate and specific force through the last three
    samples: ``phi = int w + 1/2 int (alpha + beta) x w + 1/12 int alpha x
    (alpha x w)`` and ``dv = int f + int (alpha + beta) x f + 1/2 int alpha x
    (alpha x f)``, with ``alpha = int_0^t w``, ``beta = 1/2 int_0^t alpha x
    w`` (Bortz equation to third order), integrated exactly by 4-point
    Gauss-Legendre (the integrands are polynomials)."""
    ax, bx, cx = _fit3(nav[24], nav[12], tx, h)
    ay, by, cy = _fit3(nav[25], nav[13], ty, h)
    az, bz, cz = _fit3(nav[26], nav[14], tz, h)
    dx, ex, gx = _fit3(nav[27], nav[15], vx, h)
    dy, ey, gy = _fit3(nav[28], nav[16], vy, h)
    dz, ez, gz = _fit3(nav[29], nav[17], vz, h)
    abx, aby, abz = _cross(ax, ay, az, bx, by, bz)
    acx, acy, acz = _cross(ax, ay, az, cx, cy, cz)
    bcx, bcy, bcz = _cross(bx, by, bz, cx, cy, cz)
    px, py, pz = tx, ty, tz
    qx, qy, qz = vx, vy, vz
    for n in range(4):
        t = _GL4_X[n] * h
        w = _GL4_W[n] * h
        t2 = t * t
        t3 = t2 * t
        ox, oy, oz = ax + t * (bx + t * cx), ay + t * (by + t * cy), az + t * (bz + t * cz)
        lx = t * ax + 0.5 * t2 * bx + t3 * cx / 3.0
        ly = t * ay + 0.5 * t2 * by + t3 * cy / 3.0
        lz = t * az + 0.5 * t2 * bz + t3 * cz / 3.0
        k1 = t3 / 12.0
        k2 = t3 * t / 12.0
        k3 = t3 * t2 / 60.0
        ex_ = k1 * abx + k2 * acx + k3 * bcx
        ey_ = k1 * aby + k2 * acy + k3 * bcy
        ez_ = k1 * abz + k2 * acz + k3 * bcz
        fx, fy, fz = dx + t * (ex + t * gx), dy + t * (ey + t * gy), dz + t * (ez + t * gz)
        u1x, u1y, u1z = _cross(lx + ex_, ly + ey_, lz + ez_, ox, oy, oz)
        u2x, u2y, u2z = _cross(lx, ly, lz, ox, oy, oz)
        u3x, u3y, u3z = _cross(lx, ly, lz, u2x, u2y, u2z)
        px += w * (0.5 * u1x + u3x * _TWELFTH)
        py += w * (0.5 * u1y + u3y * _TWELFTH)
        pz += w * (0.5 * u1z + u3z * _TWELFTH)
        v1x, v1y, v1z = _cross(lx + ex_, ly + ey_, lz + ez_, fx, fy, fz)
        v2x, v2y, v2z = _cross(lx, ly, lz, fx, fy, fz)
        v3x, v3y, v3z = _cross(lx, ly, lz, v2x, v2y, v2z)
        qx += w * (v1x + 0.5 * v3x)
        qy += w * (v1y + 0.5 * v3y)
        qz += w * (v1z + 0.5 * v3z)
    return px, py, pz, qx, qy, qz


@njit(**_JIT)
def nav_step(nav, tx, ty, tz, vx, vy, vz, dt, vch, h_true, vU_true, order, hd):
    """One strapdown update of ``nav`` from sensor-frame increments.

    ``hd`` is the horizontal damping, ``(mode, k1, k2, a, tau2, vref_E,
    vref_N, kappa)`` (:mod:`rinscov.damping`): mode 0 undamped, 1 internal (the
    transport rate of the attitude update from ``v + a (z - v)``, ``a = 1 -
    tau1/tau2``, with the network state ``dz/dt = (v - z) / tau2`` in
    ``nav[30:32]``, run in every mode), 2 external (``dv/dt -= k1 D`` and the
    transport rate from ``v - k2 D``, ``D = v - v_ref`` horizontal; with
    ``kappa`` non-zero the frame also turns about up at ``kappa D_N``, the
    azimuth damping).  The Coriolis term and the position keep the raw
    velocity.

    ``vch`` is the vertical channel, ``(mode, w0, zeta, loop order, k3)``:
    mode 0 ``fixed`` (height and vertical velocity reset to the true ones), 1
    ``free``, 2 ``damped``: a loop on a perfect height reference, ``dh = h -
    h_true``.  Loop order 2: ``dh/dt = v_U - k1 dh`` and ``dv_U/dt = ... - k2
    dh`` with ``k1 = 2 zeta w0`` and ``k2 = w0**2 + 2 g / R`` (``R = sqrt(R_M
    R_N)``, heights included, at the computed position), so that the closed
    loop is ``s**2 + 2 zeta w0 s + w0**2``.  Loop order 3: ``dh/dt = v_U - k1
    dh``, ``dv_U/dt = ... - k2 dh - a_c``, ``da_c/dt = k3 dh`` (``a_c`` in
    ``nav[NAV_VACC]``) with ``k1 = (1 + 2 zeta) w0``, ``k2 = (1 + 2 zeta)
    w0**2 + 2 g / R`` and ``k3`` (``w0**3``), so that the closed loop is
    ``(s + w0) (s**2 + 2 zeta w0 s + w0**2)``.  The feedback uses ``dh`` and
    ``a_c`` at the start of the sample (the linear model's ``damped``
    channel, :class:`rinscov.scenario.VerticalChannel`).

    ``order`` 2: two-sample coning and sculling; 3: the three-sample
    polynomial algorithm (:func:`_three_sample`), once two previous samples
    exist.  Layout of ``nav`` (NAV_SIZE): 0-3 quaternion q_nx (scalar first),
    4-6 v_n (ENU), 7-8 latitude and its compensation, 9-10 longitude and its
    compensation, 11 height, 12-14 / 15-17 previous angle / velocity
    increments, 18-20 previous change of v_n, 21 previous latitude change, 22
    previous height change, 23 number of previous samples (up to 2), 24-26 /
    27-29 the angle / velocity increments before the previous ones, 30-31
    the damping network state (east, north, m/s), 32 the vertical loop's
    ``a_c``.
    """
    q0, q1, q2, q3 = nav[0], nav[1], nav[2], nav[3]
    vE, vN, vU = nav[4], nav[5], nav[6]
    h = nav[11]
    # mid-interval extrapolation for the frame rates and gravity
    lat_m = nav[7] + 0.5 * nav[21]
    h_m = h + 0.5 * nav[22]
    vmE, vmN, vmU = vE + 0.5 * nav[18], vN + 0.5 * nav[19], vU + 0.5 * nav[20]
    sL, cL, RMh, RNh, g = earth(lat_m, h_m)
    iM = 1.0 / RMh
    iN = 1.0 / RNh
    iNc = iN / cL
    wiey, wiez = OMEGA_IE * cL, OMEGA_IE * sL
    wenx, weny, wenz = -vmN * iM, vmE * iN, vmE * sL * iNc
    # horizontal damping: the velocity that drives the transport rate of the attitude
    hmode = hd[0]
    izt = 1.0 / hd[4]
    zmE = nav[30] + 0.5 * dt * izt * (vE - nav[30])
    zmN = nav[31] + 0.5 * dt * izt * (vN - nav[31])
    nav[30] += dt * izt * (vmE - zmE)
    nav[31] += dt * izt * (vmN - zmN)
    uE, uN = vmE, vmN
    dE = dN = 0.0
    if hmode == 1.0:
        uE = vmE + hd[3] * (zmE - vmE)
        uN = vmN + hd[3] * (zmN - vmN)
    elif hmode == 2.0:
        dE, dN = vmE - hd[5], vmN - hd[6]
        uE, uN = vmE - hd[2] * dE, vmN - hd[2] * dN
    zx, zy, zz = -uN * iM * dt, (wiey + uE * iN) * dt, (wiez + uE * sL * iNc + hd[7] * dN) * dt
    nprev = nav[23]
    if order == 3 and nprev >= 2.0:
        rx, ry, rz, ax, ay, az = _three_sample(nav, tx, ty, tz, vx, vy, vz, dt)
    elif nprev >= 1.0:
        rx, ry, rz, ax, ay, az = _two_sample(tx, ty, tz, vx, vy, vz, nav[12], nav[13], nav[14],
                                             nav[15], nav[16], nav[17])
    else:
        rx, ry, rz, ax, ay, az = _two_sample(tx, ty, tz, vx, vy, vz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    # velocity: body part, then the navigation-frame rotation over the sample
    nx, ny, nz = _qrot(q0, q1, q2, q3, ax, ay, az)
    cx, cy, cz = _cross(zx, zy, zz, nx, ny, nz)
    nx, ny, nz = nx - 0.5 * cx, ny - 0.5 * cy, nz - 0.5 * cz
    kx, ky, kz = _cross(wenx, 2.0 * wiey + weny, 2.0 * wiez + wenz, vmE, vmN, vmU)
    vE1 = vE + nx - kx * dt - hd[1] * dE * dt
    vN1 = vN + ny - ky * dt - hd[1] * dN * dt
    vU1 = vU + nz - kz * dt - g * dt
    vmode = vch[0]
    dh_ref = h - h_true
    if vmode == 0.0:
        vU1 = vU_true
    elif vmode == 2.0:
        if vch[3] == 3.0:
            c3 = 1.0 + 2.0 * vch[2]
            vU1 -= (c3 * vch[1] * vch[1] + 2.0 * g / math.sqrt(RMh * RNh)) * dh_ref * dt + nav[NAV_VACC] * dt
            nav[NAV_VACC] += vch[4] * dh_ref * dt
        else:
            vU1 -= (vch[1] * vch[1] + 2.0 * g / math.sqrt(RMh * RNh)) * dh_ref * dt
    # position (trapezoid)
    dlat = 0.5 * (vN + vN1) * iM * dt
    _kahan(nav, 7, dlat)
    _kahan(nav, 9, 0.5 * (vE + vE1) * iNc * dt)
    if vmode == 0.0:
        dh = 0.0
        nav[11] = h_true
    else:
        dh = 0.5 * (vU + vU1) * dt
        if vmode == 2.0:
            if vch[3] == 3.0:
                dh -= (1.0 + 2.0 * vch[2]) * vch[1] * dh_ref * dt
            else:
                dh -= 2.0 * vch[2] * vch[1] * dh_ref * dt
        nav[11] = h + dh
    # attitude
    b0, b1, b2, b3 = _quat_rv(rx, ry, rz)
    e0, e1, e2, e3 = _quat_rv(-zx, -zy, -zz)
    q0, q1, q2, q3 = _qmul(q0, q1, q2, q3, b0, b1, b2, b3)
    q0, q1, q2, q3 = _qmul(e0, e1, e2, e3, q0, q1, q2, q3)
    nq = 1.0 / math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    nav[0], nav[1], nav[2], nav[3] = q0 * nq, q1 * nq, q2 * nq, q3 * nq
    nav[18], nav[19], nav[20] = vE1 - vE, vN1 - vN, vU1 - vU
    nav[4], nav[5], nav[6] = vE1, vN1, vU1
    if order == 3:
        for i in range(6):
            nav[24 + i] = nav[12 + i]
    nav[12], nav[13], nav[14] = tx, ty, tz
    nav[15], nav[16], nav[17] = vx, vy, vz
    nav[21] = dlat
    nav[22] = dh
    nav[23] = min(nprev + 1.0, 2.0)


@njit(**_JIT)
def remap_history(nav, dx, dy, dz, w0x, w0y, w0z, h):
    """Express the stored previous increments as if the mount rate had
    already been the new one when they were taken.

    ``d`` is the jump of ``omega_bp_p`` (new minus old, rad/s), ``w0`` the
    rate before it.  With the mount turning about one axis (or starting or
    stopping), a body-fixed vector seen in the new regime at time ``tau < 0``
    is the old one turned by ``R(d/|d|, -|d| tau)``; with the body-frame
    inputs taken constant over each stored sample, that sample's increment
    maps through ``M = P h + Q int cos + S int sin`` over its interval:
    ``dth' = M (dth - w0 h) / h + (w0 + d) h``, ``dv' = M dv / h``.  Exact to
    second order in the body motion, to all orders in ``|d| h``.
    """
    x = math.sqrt(dx * dx + dy * dy + dz * dz)
    if x == 0.0:
        return
    ux, uy, uz = dx / x, dy / x, dz / x
    xh = x * h
    s1, c1 = math.sin(xh), math.cos(xh)
    s2, c2 = math.sin(2.0 * xh), math.cos(2.0 * xh)
    for o, cq, cs in ((12, s1 / xh, (1.0 - c1) / xh), (24, (s2 - s1) / xh, (c1 - c2) / xh)):
        for v in range(2):
            if v == 0:
                ax, ay, az = nav[o] - w0x * h, nav[o + 1] - w0y * h, nav[o + 2] - w0z * h
            else:
                ax, ay, az = nav[o + 3], nav[o + 4], nav[o + 5]
            p = ux * ax + uy * ay + uz * az
            cx, cy, cz = _cross(ux, uy, uz, ax, ay, az)
            rx = ux * p + (ax - ux * p) * cq + cx * cs
            ry = uy * p + (ay - uy * p) * cq + cy * cs
            rz = uz * p + (az - uz * p) * cq + cz * cs
            if v == 0:
                nav[o] = rx + (w0x + dx) * h
                nav[o + 1] = ry + (w0y + dy) * h
                nav[o + 2] = rz + (w0z + dz) * h
            else:
                nav[o + 3], nav[o + 4], nav[o + 5] = rx, ry, rz


# ------------------------------------------------------------ recording
@njit(**_JIT)
def true_cnb(t, kind, vf, Ct):
    """The true body attitude ``C_nb`` at ``t`` into ``Ct`` (3, 3): the
    oscillating motion's (``kind`` 2) or the constant one."""
    if kind == 2:
        H, P, R, _, _, _ = euler(vf, t)
        cnb_euler(H, P, R, vf, VF_CB)
        o = VF_CB
    else:
        o = VF_CNB
    for i in range(3):
        for j in range(3):
            Ct[i, j] = vf[o + 3 * i + j]


@njit(**_JIT)
def record(out, r, t, mode, kind, vf, nav, truth, mst, ms, mint, pc, geo, scratch):
    """Errors of the navigation state ``nav`` against the truth at ``t``
    into row ``r`` of ``out``; ``scratch`` (4, 3, 3)."""
    Ct, Cc, Cm, E = scratch[0], scratch[1], scratch[2], scratch[3]
    true_cnb(t, kind, vf, Ct)
    quat_to_dcm(nav[0], nav[1], nav[2], nav[3], Cm)
    if mode == 0:
        # C_nb = C_np C_pb, C_pb from the encoder of IMU 0
        th, _ = theta(0, t, mst, ms, pc)
        mount_cbp(0, th, mst, ms, mint, geo, E)
        for i in range(3):
            for j in range(3):
                Cc[i, j] = Cm[i, 0] * E[j, 0] + Cm[i, 1] * E[j, 1] + Cm[i, 2] * E[j, 2]
    else:
        for i in range(3):
            for j in range(3):
                Cc[i, j] = Cm[i, j]
    # E = C_comp C_true^T = I - [phi x] to first order
    for i in range(3):
        for j in range(3):
            E[i, j] = Cc[i, 0] * Ct[j, 0] + Cc[i, 1] * Ct[j, 1] + Cc[i, 2] * Ct[j, 2]
    px, py, pz = _log_dcm(E)
    h0 = vf[VF_VEH + 6]
    _, cL, RMh, RNh, _ = earth(truth[0], h0)
    dlat = (nav[7] - truth[0]) - (nav[8] - truth[1])
    dlon = (nav[9] - truth[2]) - (nav[10] - truth[3])
    out[r, 0] = t
    out[r, 1] = dlon * RNh * cL
    out[r, 2] = dlat * RMh
    out[r, 3] = nav[11] - h0
    out[r, 4] = nav[4] - vf[VF_VEH + 7]
    out[r, 5] = nav[5] - vf[VF_VEH + 8]
    out[r, 6] = nav[6] - vf[VF_VEH + 9]
    out[r, 7] = -px
    out[r, 8] = -py
    out[r, 9] = -pz
    out[r, 10] = dlat
    out[r, 11] = dlon


# ------------------------------------------------------------ velocity log
LG_WATER, LG_SCALE, LG_MIS, LG_BIAS, LG_CSIG, LG_CTAU, LG_NOISE, LG_NOISE_ON = 0, 1, 2, 5, 8, 9, 10, 13
LG_ARM, LG_ARM_HAT, LG_ARM_ON, LG_SIZE = 14, 17, 20, 21
"""Layout of the log parameters ``lgp`` (see :mod:`rinscov.aids`): water
(1) or ground (0), scale, misalignment (3), bias (3), current sigma and
correlation time, noise densities (3), noise on (1) / off (0), the true
lever arm of the log (3, b, m), the one the navigator compensates (3), and
a flag (1: some lever arm is non-zero)."""


@njit(**_JIT_ALLOC)
def log_advance(g, lgp, lgs, dt):
    """Advance the sea current ``lgs[0:2]`` (Gauss-Markov, exact) over ``dt``
    and draw the log's white noise of the sample into ``lgs[2:5]`` (m/s,
    the sample mean of white noise of density ``noise``)."""
    if lgp[LG_NOISE_ON] == 0.0:
        return
    if lgp[LG_WATER] != 0.0 and lgp[LG_CSIG] > 0.0:
        phi = math.exp(-dt / lgp[LG_CTAU])
        q = lgp[LG_CSIG] * math.sqrt(1.0 - phi * phi)
        for i in range(2):
            lgs[i] = phi * lgs[i] + q * g.standard_normal()
    r = 1.0 / math.sqrt(dt)
    for i in range(3):
        if lgp[LG_NOISE + i] > 0.0:
            lgs[2 + i] = lgp[LG_NOISE + i] * r * g.standard_normal()


@njit(**_JIT)
def _log_reading(t, kind, vf, lgp, lgs, scratch, noise):
    """The log reading at ``t`` in the log axes, less the velocity of the
    surveyed lever arm: ``(1 + scale) (I - [mis x]) (C_bn (v_n - c_n) +
    omega_eb_b x l) + bias (+ w) - omega_eb_b x l_hat``, the log's white
    noise ``w`` only when ``noise``; ``scratch[0]`` gets the true ``C_nb``."""
    Ct = scratch[0]
    true_cnb(t, kind, vf, Ct)
    wE, wN, wU = vf[VF_VEH + 7], vf[VF_VEH + 8], vf[VF_VEH + 9]
    if lgp[LG_WATER] != 0.0:
        wE -= lgs[0]
        wN -= lgs[1]
    bx = Ct[0, 0] * wE + Ct[1, 0] * wN + Ct[2, 0] * wU
    by = Ct[0, 1] * wE + Ct[1, 1] * wN + Ct[2, 1] * wU
    bz = Ct[0, 2] * wE + Ct[1, 2] * wN + Ct[2, 2] * wU
    arm = lgp[LG_ARM_ON] == 1.0
    ex = ey = ez = 0.0
    if arm:
        kn = kinematics(t, kind, vf)
        ex, ey, ez = kn[9], kn[10], kn[11]
        qx, qy, qz = _cross(ex, ey, ez, lgp[LG_ARM], lgp[LG_ARM + 1], lgp[LG_ARM + 2])
        bx, by, bz = bx + qx, by + qy, bz + qz
    cx, cy, cz = _cross(lgp[LG_MIS], lgp[LG_MIS + 1], lgp[LG_MIS + 2], bx, by, bz)
    k = 1.0 + lgp[LG_SCALE]
    lx = k * (bx - cx) + lgp[LG_BIAS]
    ly = k * (by - cy) + lgp[LG_BIAS + 1]
    lz = k * (bz - cz) + lgp[LG_BIAS + 2]
    if noise:
        lx, ly, lz = lx + lgs[2], ly + lgs[3], lz + lgs[4]
    if arm:
        qx, qy, qz = _cross(ex, ey, ez, lgp[LG_ARM_HAT], lgp[LG_ARM_HAT + 1], lgp[LG_ARM_HAT + 2])
        lx, ly, lz = lx - qx, ly - qy, lz - qz
    return lx, ly, lz


@njit(**_JIT)
def _nav_cnb(t, mode, nav, mst, ms, mint, pc, geo, Cm, E):
    """The navigator's ``C_hat_nb`` into ``Cm`` (``E`` scratch): its
    quaternion, times ``C_pb`` from the encoder of IMU 0 in mode 0."""
    quat_to_dcm(nav[0], nav[1], nav[2], nav[3], Cm)
    if mode == 0:
        th, _ = theta(0, t, mst, ms, pc)
        mount_cbp(0, th, mst, ms, mint, geo, E)
        for i in range(3):
            a0, a1, a2 = Cm[i, 0], Cm[i, 1], Cm[i, 2]
            for j in range(3):
                Cm[i, j] = a0 * E[j, 0] + a1 * E[j, 1] + a2 * E[j, 2]


@njit(**_JIT)
def log_reference(t, mode, kind, vf, nav, lgp, lgs, mst, ms, mint, pc, geo, scratch):
    """The reference velocity ``(v_ref_E, v_ref_N)`` the navigation makes of
    the log reading at ``t``: ``C_hat_nb [(1 + scale) (I - [mis x]) (C_bn (v_n
    - c_n) + omega_eb_b x l) + bias + w - omega_eb_b x l_hat]`` with the
    navigator's own attitude: the log senses the velocity of its own point
    (lever arm ``l``), the navigator removes that of its surveyed one
    (``l_hat``, with the true ``omega_eb_b``)."""
    lx, ly, lz = _log_reading(t, kind, vf, lgp, lgs, scratch, True)
    Cm = scratch[1]
    _nav_cnb(t, mode, nav, mst, ms, mint, pc, geo, Cm, scratch[2])
    return (Cm[0, 0] * lx + Cm[0, 1] * ly + Cm[0, 2] * lz,
            Cm[1, 0] * lx + Cm[1, 1] * ly + Cm[1, 2] * lz)


@njit(**_JIT)
def log_residual(t, mode, kind, vf, nav, lgp, lgs, mst, ms, mint, pc, geo, scratch, out):
    """The velocity-log measurement residual ``y = v_log_l - C_hat_bn v_hat_n``
    (3,) into ``out``, m/s in the log axes, without the log's white noise
    (the filter adds the noise of its averaging interval)."""
    lx, ly, lz = _log_reading(t, kind, vf, lgp, lgs, scratch, False)
    Cm = scratch[1]
    _nav_cnb(t, mode, nav, mst, ms, mint, pc, geo, Cm, scratch[2])
    out[0] = lx - (Cm[0, 0] * nav[4] + Cm[1, 0] * nav[5] + Cm[2, 0] * nav[6])
    out[1] = ly - (Cm[0, 1] * nav[4] + Cm[1, 1] * nav[5] + Cm[2, 1] * nav[6])
    out[2] = lz - (Cm[0, 2] * nav[4] + Cm[1, 2] * nav[5] + Cm[2, 2] * nav[6])


# ------------------------------------------------------------ the run loops
@njit(**_JIT)
def _begin_sample(vf, truth, a, dt, moving):
    """Sample context: truth position over ``[a, a + dt]``."""
    o = VF_VEH
    vf[o], vf[o + 1] = a, dt
    vf[o + 2] = truth[0]
    if moving:
        la, lb = truth_step(truth, vf[o + 6], vf[o + 7], vf[o + 8], dt)
        vf[o + 4], vf[o + 5] = la, lb
    vf[o + 3] = truth[0]


@njit(**_JIT_ALLOC)
def draw_bias_normals(g, m, need, nbuf):
    """Normals of IMU ``m`` for its bias states over one sample from its
    Generator ``g``: Gauss-Markov (6), then random walk (6), each when the IMU
    has the term (columns gyro x y z, accel x y z).  Drawn every sample."""
    if need[m, 1] != 0:
        for c in range(6):
            nbuf[m, 6 + c] = g.standard_normal()
    if need[m, 2] != 0:
        for c in range(6):
            nbuf[m, 12 + c] = g.standard_normal()


@njit(**_JIT_ALLOC)
def draw_white(g, m, nbuf):
    """White normals of IMU ``m`` for one sample that uses it (6, after
    the bias normals of that sample)."""
    for c in range(6):
        nbuf[m, c] = g.standard_normal()


def run(i0, n, fs, mode, vch, kind, vf, mfl, mint, pc, geo, Fpow, mst, ms,
        ep, ept, sst, gens, need, sstart, sw, sper, selst, nav, truth, gl, nsub, order, oevery, out, orow,
        dmp, dst, lgen, lgp, lgs, mmu, hp, tp, fpar, fst, fgens):
    """Generate, corrupt and navigate samples ``i0 .. i0 + n - 1``.

    Horizontal damping: ``dmp`` is ``[k1, k2, a, tau2, kappa, P, starts (P),
    modes (P), azimuth damped (P)]`` (see :func:`nav_step`), ``dst[0]`` the current phase; the
    phase of a sample is the one in force at its start.  The log (``lgp``,
    state ``lgs`` (5,), generator ``lgen``; see :func:`log_advance`) is
    advanced every sample when ``lgp`` is given (size LG_SIZE) and read in
    external phases.

    ``mode`` 0: one IMU, navigated in its p frame (rotating or not);
    ``mode`` 1: the fused stopped-IMU data of several IMUs, resolved in b
    through the encoder matrices and navigated in b.  A row of ``out`` (see
    :data:`N_OUT`) is recorded every ``oevery`` samples; ``orow[0]`` is the
    next row.  ``gens`` holds one numpy Generator per IMU; see
    :func:`draw_bias_normals` and :func:`draw_white` for the order in which
    they are used.

    Mounting and turntable errors (mode 1): ``mmu[m, k]`` (3,) rad is the
    rotation of IMU ``m`` in b that the navigator does not know while it is
    in segment ``k`` of its scheme (its base's mounting error plus its
    turntable's ``eps``, constant through a stop).  Its ideal increments
    are those of the true mounting, ``x_p_true = C_pb (I - [mu x]) C_bp x_p =
    x_p - (C_pb mu) x x_p`` (``C_bp`` at the sample's middle: exact for a
    stopped IMU, the only kind the fusion policies use; the ``|x|``
    integrals of the asymmetric scale factor keep the nominal input, a
    second-order difference), and they are resolved into b with the nominal
    ``C_bp`` as always.

    ``hp``, ``tp``: the g-sensitive, second-order and temperature errors
    (:func:`higher_order`), added in the sensor frame before :func:`inject`;
    ``fpar``, ``fst``, ``fgens``: the flicker biases (:func:`flicker_advance`).

    One compiled loop per mode (:func:`run_single`, :func:`run_fused`): in
    one function the fused mode's code made the single mode's loop run about
    twice as slow (a strapdown at rest: 2.1 times, ``scripts/bench_truth.py``).
    """
    if mode == 0:
        run_single(i0, n, fs, vch, kind, vf, mfl, mint, pc, geo, Fpow, mst, ms, ep, ept, sst, gens, need,
                   nav, truth, gl, nsub, order, oevery, out, orow, dmp, dst, lgen, lgp, lgs, hp, tp, fpar, fst,
                   fgens)
    else:
        run_fused(i0, n, fs, vch, kind, vf, mfl, mint, pc, geo, Fpow, mst, ms, ep, ept, sst, gens, need,
                  sstart, sw, sper, selst, nav, truth, gl, nsub, order, oevery, out, orow, dmp, dst, lgen, lgp,
                  lgs, mmu, hp, tp, fpar, fst, fgens)


@njit(**_JIT_ALLOC)
def _term_flags(need, hp, fpar, mmu):
    """Per IMU: has bias states, g / K2 / temperature terms, flicker terms,
    a mounting or turntable error (four bool arrays)."""
    n_imu = need.shape[0]
    bias_states = np.zeros(n_imu, dtype=np.bool_)
    has_hp = np.zeros(n_imu, dtype=np.bool_)
    has_fl = np.zeros(n_imu, dtype=np.bool_)
    has_mu = np.zeros(n_imu, dtype=np.bool_)
    for m in range(n_imu):
        bias_states[m] = need[m, 1] != 0 or need[m, 2] != 0
        for s_ in range(2):
            for c in range(fpar.shape[2]):
                if fpar[m, s_, c, 1] != 0.0 or fpar[m, s_, c, 2] != 0.0 or fpar[m, s_, c, 3] != 0.0:
                    has_fl[m] = True
        for c in range(18):
            if hp[m, c] != 0.0:
                has_hp[m] = True
        for k in range(mmu.shape[1]):
            if mmu[m, k, 0] != 0.0 or mmu[m, k, 1] != 0.0 or mmu[m, k, 2] != 0.0:
                has_mu[m] = True
    return bias_states, has_hp, has_fl, has_mu


@njit(**_JIT_ALLOC)
def run_single(i0, n, fs, vch, kind, vf, mfl, mint, pc, geo, Fpow, mst, ms, ep, ept, sst, gens, need,
               nav, truth, gl, nsub, order, oevery, out, orow, dmp, dst, lgen, lgp, lgs, hp, tp, fpar, fst,
               fgens):
    """:func:`run` of ``mode`` 0: one IMU, navigated in its p frame."""
    n_imu = mfl.shape[0]
    nbuf = np.zeros((n_imu, 18))
    res = np.zeros((4, 3))
    meas = np.zeros((2, 3))
    contrib = np.zeros((n_imu, 2, 3))
    scratch = np.zeros((4, 3, 3))
    bias_states, has_hp, has_fl, _ = _term_flags(need, hp, fpar, np.zeros((1, 1, 3)))
    dt_nom = 1.0 / fs
    moving = vf[VF_VEH + 7] != 0.0 or vf[VF_VEH + 8] != 0.0
    h0, vU = vf[VF_VEH + 6], vf[VF_VEH + 9]
    nph = int(dmp[5])
    has_log = lgp.shape[0] == LG_SIZE
    # lever arms: compensated in p inside generate (ms[0, MS_LC:])
    comp_p = ms[0, MS_LH + 3] == 1.0
    for ii in range(n):
        i = i0 + ii
        a = i / fs
        b = (i + 1) / fs
        dt = b - a
        ph = dst[0]
        while ph + 1 < nph and dmp[6 + ph + 1] <= a:
            ph += 1
        dst[0] = ph
        hmode = dmp[6 + nph + ph]
        kap = dmp[4] * dmp[6 + 2 * nph + ph]
        vrE = vrN = 0.0
        if has_log:
            log_advance(lgen, lgp, lgs, dt_nom)
            if hmode == 2.0:
                vrE, vrN = log_reference(a, 0, kind, vf, nav, lgp, lgs, mst, ms, mint, pc, geo, scratch)
        hd = (hmode, dmp[0], dmp[1], dmp[2], dmp[3], vrE, vrN, kap)
        _begin_sample(vf, truth, a, dt, moving)
        if bias_states[0]:
            draw_bias_normals(gens[0], 0, need, nbuf)
            advance_sensor_states(0, dt_nom, ep, ept, sst, need, nbuf, contrib[0])
        if has_fl[0]:
            flicker_advance(0, dt_nom, fpar, fst, fgens[0], contrib[0], not bias_states[0])
        if need[0, 0] != 0:
            draw_white(gens[0], 0, nbuf)
        jump = generate(0, a, b, kind, vf, mfl, mint, pc, geo, Fpow, mst, ms, gl, nsub, res)
        if jump == 1:
            # the p-frame rate jumps at the sample start by a known amount
            remap_history(nav, ms[0, MS_J], ms[0, MS_J + 1], ms[0, MS_J + 2],
                          ms[0, MS_J + 3], ms[0, MS_J + 4], ms[0, MS_J + 5], dt)
        elif jump == 2:
            # ... or inside the sample: no multi-sample terms across it
            nav[23] = 0.0
        if has_hp[0]:
            higher_order(0, a, b, res, hp, tp)
        inject(0, dt, res, ep, ept, sst, need, nbuf, contrib[0], meas)
        tx, ty, tz = meas[0, 0], meas[0, 1], meas[0, 2]
        fx, fy, fz = meas[1, 0], meas[1, 1], meas[1, 2]
        if comp_p:
            # lever-arm compensation with the true body rate: the error gyro errors
            # would leave, 2 |omega| |d omega| |l| ~ 5e-8 m/s^2, is far below the
            # accelerometer biases (the linear model neglects it as well)
            fx -= ms[0, MS_LC]
            fy -= ms[0, MS_LC + 1]
            fz -= ms[0, MS_LC + 2]
        nav_step(nav, tx, ty, tz, fx, fy, fz, dt, vch, h0, vU, order, hd)
        if (i + 1) % oevery == 0:
            r = orow[0]
            if r >= out.shape[0]:
                raise ValueError("output rows exhausted: run longer than configured")
            orow[0] = r + 1
            record(out, r, b, 0, kind, vf, nav, truth, mst, ms, mint, pc, geo, scratch)


@njit(**_JIT_ALLOC)
def run_fused(i0, n, fs, vch, kind, vf, mfl, mint, pc, geo, Fpow, mst, ms, ep, ept, sst, gens, need,
              sstart, sw, sper, selst, nav, truth, gl, nsub, order, oevery, out, orow, dmp, dst, lgen, lgp,
              lgs, mmu, hp, tp, fpar, fst, fgens):
    """:func:`run` of ``mode`` 1: the fused stopped-IMU data, navigated in b."""
    n_imu = mfl.shape[0]
    nbuf = np.zeros((n_imu, 18))
    res = np.zeros((4, 3))
    meas = np.zeros((2, 3))
    contrib = np.zeros((n_imu, 2, 3))
    scratch = np.zeros((4, 3, 3))
    Cmu = np.zeros((3, 3))
    # the flags computed here: taken from _term_flags, this loop ran a quarter slower (measured)
    bias_states = np.zeros(n_imu, dtype=np.bool_)
    has_hp = np.zeros(n_imu, dtype=np.bool_)
    has_fl = np.zeros(n_imu, dtype=np.bool_)
    has_mu = np.zeros(n_imu, dtype=np.bool_)
    for m in range(n_imu):
        bias_states[m] = need[m, 1] != 0 or need[m, 2] != 0
        for s_ in range(2):
            for c in range(fpar.shape[2]):
                if fpar[m, s_, c, 1] != 0.0 or fpar[m, s_, c, 2] != 0.0 or fpar[m, s_, c, 3] != 0.0:
                    has_fl[m] = True
        for c in range(18):
            if hp[m, c] != 0.0:
                has_hp[m] = True
        for k in range(mmu.shape[1]):
            if mmu[m, k, 0] != 0.0 or mmu[m, k, 1] != 0.0 or mmu[m, k, 2] != 0.0:
                has_mu[m] = True
    dt_nom = 1.0 / fs
    moving = vf[VF_VEH + 7] != 0.0 or vf[VF_VEH + 8] != 0.0
    h0, vU = vf[VF_VEH + 6], vf[VF_VEH + 9]
    P = sstart.shape[0]
    nph = int(dmp[5])
    has_log = lgp.shape[0] == LG_SIZE
    # lever arms: compensated here in b
    comp_b = False
    for m in range(n_imu):
        if ms[m, MS_LH] != 0.0 or ms[m, MS_LH + 1] != 0.0 or ms[m, MS_LH + 2] != 0.0:
            comp_b = True
    for ii in range(n):
        i = i0 + ii
        # the sample's start as in run_single, inline in both (flat loops: see run)
        a = i / fs
        b = (i + 1) / fs
        dt = b - a
        ph = dst[0]
        while ph + 1 < nph and dmp[6 + ph + 1] <= a:
            ph += 1
        dst[0] = ph
        hmode = dmp[6 + nph + ph]
        kap = dmp[4] * dmp[6 + 2 * nph + ph]
        vrE = vrN = 0.0
        if has_log:
            log_advance(lgen, lgp, lgs, dt_nom)
            if hmode == 2.0:
                vrE, vrN = log_reference(a, 1, kind, vf, nav, lgp, lgs, mst, ms, mint, pc, geo, scratch)
        hd = (hmode, dmp[0], dmp[1], dmp[2], dmp[3], vrE, vrN, kap)
        _begin_sample(vf, truth, a, dt, moving)
        tx = ty = tz = fx = fy = fz = 0.0
        tm = a + 0.5 * dt
        tc = tm - math.floor(tm / sper) * sper
        p = selst[0]
        if tc < sstart[p]:
            p = 0
        while p + 1 < P and sstart[p + 1] <= tc:
            p += 1
        selst[0] = p
        lbx = lby = lbz = 0.0
        for m in range(n_imu):
            # the stochastic states of every IMU evolve, used or not
            w = sw[p, m]
            if bias_states[m]:
                draw_bias_normals(gens[m], m, need, nbuf)
                advance_sensor_states(m, dt_nom, ep, ept, sst, need, nbuf, contrib[m])
            if has_fl[m]:
                flicker_advance(m, dt_nom, fpar, fst, fgens[m], contrib[m], not bias_states[m])
            if w > 0.0:
                if need[m, 0] != 0:
                    draw_white(gens[m], m, nbuf)
                generate(m, a, b, kind, vf, mfl, mint, pc, geo, Fpow, mst, ms, gl, nsub, res)
                th, _ = theta(m, tm, mst, ms, pc)
                if has_mu[m]:
                    mount_cbp(m, th, mst, ms, mint, geo, Cmu)
                    mu = mmu[m, mst[m, 1]]
                    ux = Cmu[0, 0] * mu[0] + Cmu[1, 0] * mu[1] + Cmu[2, 0] * mu[2]
                    uy = Cmu[0, 1] * mu[0] + Cmu[1, 1] * mu[1] + Cmu[2, 1] * mu[2]
                    uz = Cmu[0, 2] * mu[0] + Cmu[1, 2] * mu[1] + Cmu[2, 2] * mu[2]
                    for r in range(2):
                        cx, cy, cz = _cross(ux, uy, uz, res[r, 0], res[r, 1], res[r, 2])
                        res[r, 0] -= cx
                        res[r, 1] -= cy
                        res[r, 2] -= cz
                if has_hp[m]:
                    higher_order(m, a, b, res, hp, tp)
                inject(m, dt, res, ep, ept, sst, need, nbuf, contrib[m], meas)
                ax, ay, az = still_cbp_apply(m, th, meas[0, 0], meas[0, 1], meas[0, 2], mst, ms, mint, geo)
                bx, by, bz = still_cbp_apply(m, th, meas[1, 0], meas[1, 1], meas[1, 2], mst, ms, mint, geo)
                tx += w * ax
                ty += w * ay
                tz += w * az
                fx += w * bx
                fy += w * by
                fz += w * bz
                if comp_b:
                    lbx += w * ms[m, MS_LH]
                    lby += w * ms[m, MS_LH + 1]
                    lbz += w * ms[m, MS_LH + 2]
        if comp_b:
            # the fused increments are in b: subtract int L(t) (sum w_m l_hat_m) dt,
            # L = [alpha x] + [omega x]^2 with the true body rate (see mode 0)
            gx, gy, gz = lever_increment(a, b, kind, vf, nsub, lbx, lby, lbz)
            fx -= gx
            fy -= gy
            fz -= gz
        nav_step(nav, tx, ty, tz, fx, fy, fz, dt, vch, h0, vU, order, hd)
        if (i + 1) % oevery == 0:
            r = orow[0]
            if r >= out.shape[0]:
                raise ValueError("output rows exhausted: run longer than configured")
            orow[0] = r + 1
            record(out, r, b, 1, kind, vf, nav, truth, mst, ms, mint, pc, geo, scratch)


@njit(**_JIT_ALLOC)
def gen_run(m, i0, n, fs, kind, vf, mfl, mint, pc, geo, Fpow, mst, ms,
            ep, ept, sst, gens, need, truth, gl, nsub, ideal, measured, cbp, hp, tp, fpar, fst, fgens):
    """Ideal (``ideal[ii]`` (4, 3): int omega, int f, int |omega|, int |f|)
    and measured (``measured[ii]`` (2, 3)) increments of IMU ``m`` for samples
    ``i0 .. i0 + n - 1``, and ``C_bp`` at each sample end."""
    res = np.zeros((4, 3))
    meas = np.zeros((2, 3))
    contrib = np.zeros((2, 3))
    nbuf = np.zeros((mfl.shape[0], 18))
    C = np.zeros((3, 3))
    dt_nom = 1.0 / fs
    moving = vf[VF_VEH + 7] != 0.0 or vf[VF_VEH + 8] != 0.0
    for ii in range(n):
        i = i0 + ii
        a = i / fs
        b = (i + 1) / fs
        dt = b - a
        _begin_sample(vf, truth, a, dt, moving)
        if need[m, 1] != 0 or need[m, 2] != 0:
            draw_bias_normals(gens[m], m, need, nbuf)
            advance_sensor_states(m, dt_nom, ep, ept, sst, need, nbuf, contrib)
        flicker_advance(m, dt_nom, fpar, fst, fgens[m], contrib, not (need[m, 1] != 0 or need[m, 2] != 0))
        if need[m, 0] != 0:
            draw_white(gens[m], m, nbuf)
        generate(m, a, b, kind, vf, mfl, mint, pc, geo, Fpow, mst, ms, gl, nsub, res)
        for r in range(4):
            for c in range(3):
                ideal[ii, r, c] = res[r, c]
        higher_order(m, a, b, res, hp, tp)
        inject(m, dt, res, ep, ept, sst, need, nbuf, contrib, meas)
        for r in range(2):
            for c in range(3):
                measured[ii, r, c] = meas[r, c]
        th, _ = theta(m, b, mst, ms, pc)
        mount_cbp(m, th, mst, ms, mint, geo, C)
        for r in range(3):
            for c in range(3):
                cbp[ii, r, c] = C[r, c]
