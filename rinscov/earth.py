"""WGS-84 Earth model: radii, normal gravity, Earth rate, transport rate (SI).

Constants from NIMA TR8350.2 (WGS-84, 3rd ed., 2000), tables 3.1 and 3.4.
The navigation frame is East-North-Up; latitude ``lat`` and longitude in rad,
height ``h`` in m.
"""
from collections.abc import Sequence
from typing import overload

import numpy as np

from .checks import FloatArray

A = 6378137.0                      # semi-major axis, m
F = 1.0 / 298.257223563            # flattening
E2 = F * (2.0 - F)                 # first eccentricity squared
B = A * (1.0 - F)                  # semi-minor axis, m
OMEGA_IE = 7.292115e-5             # Earth rotation rate, rad/s
GM = 3.986004418e14                # m^3/s^2
GAMMA_E = 9.7803253359             # normal gravity at the equator, m/s^2
GAMMA_P = 9.8321849378             # normal gravity at the poles, m/s^2
K_SOMIGLIANA = (B * GAMMA_P - A * GAMMA_E) / (A * GAMMA_E)
M_RATIO = OMEGA_IE**2 * A**2 * B / GM

G0 = 9.80665                       # standard gravity (unit "g"), m/s^2
NMI = 1852.0                       # international nautical mile, m
DEG = np.pi / 180.0                # rad in one degree
ARCSEC = DEG / 3600.0              # rad in one arcsecond
DEG_PER_H = DEG / 3600.0           # rad/s in one deg/h
DEG_PER_SQRT_H = DEG / 60.0        # rad/sqrt(s) in one deg/sqrt(h)


@overload
def radii(lat: float, h: float = 0.0) -> tuple[float, float]: ...
@overload
def radii(lat: FloatArray, h: float | FloatArray = 0.0) -> tuple[FloatArray, FloatArray]: ...
@overload
def radii(lat: float, h: FloatArray) -> tuple[FloatArray, FloatArray]: ...
def radii(lat: float | FloatArray, h: float | FloatArray = 0.0) -> tuple[float | FloatArray, float | FloatArray]:
    """Meridian and prime-vertical radii of curvature plus height.

    Parameters
    ----------
    lat : float or array, rad
    h : float or array, m

    Returns
    -------
    R_M, R_N : meridian (north-south) and transverse radius, m (height added)
    """
    s2 = np.sin(lat) ** 2
    w = np.sqrt(1.0 - E2 * s2)
    R_N = A / w
    R_M = A * (1.0 - E2) / w**3
    return R_M + h, R_N + h


@overload
def gravity(lat: float, h: float = 0.0) -> float: ...
@overload
def gravity(lat: FloatArray, h: float | FloatArray = 0.0) -> FloatArray: ...
@overload
def gravity(lat: float, h: FloatArray) -> FloatArray: ...
def gravity(lat: float | FloatArray, h: float | FloatArray = 0.0) -> float | FloatArray:
    """Normal gravity magnitude, m/s^2 (Somigliana, with the second-order
    free-air correction of TR8350.2 eq. 4-3).

    Parameters
    ----------
    lat : float or array, rad
        Geodetic latitude.
    h : float or array, m
        Height above the ellipsoid.

    Returns
    -------
    g : float or array, m/s^2, shape of ``lat`` and ``h`` broadcast
    """
    s2 = np.sin(lat) ** 2
    g = GAMMA_E * (1.0 + K_SOMIGLIANA * s2) / np.sqrt(1.0 - E2 * s2)
    return g * (1.0 - 2.0 / A * (1.0 + F + M_RATIO - 2.0 * F * s2) * h
                + 3.0 / A**2 * h**2)


def gravity_n(lat: float, h: float = 0.0) -> FloatArray:
    """Normal gravity vector in ENU, shape (3,) (plumb-line, so the small
    north component of the ellipsoidal normal is neglected), m/s^2.

    Parameters
    ----------
    lat : float, rad
        Geodetic latitude.
    h : float, m
        Height above the ellipsoid.
    """
    return np.array([0.0, 0.0, -gravity(lat, h)])


def omega_ie_n(lat: float) -> FloatArray:
    """Earth rate in the ENU frame, rad/s, shape (3,).

    Parameters
    ----------
    lat : float, rad
        Geodetic latitude.
    """
    return OMEGA_IE * np.array([0.0, np.cos(lat), np.sin(lat)])


def omega_en_n(lat: float, v_n: FloatArray | Sequence[float], h: float = 0.0) -> FloatArray:
    """Transport rate of the ENU frame for velocity ``v_n`` (m/s), rad/s.

    Parameters
    ----------
    lat : float, rad
        Geodetic latitude.
    v_n : array, m/s, shape (3,)
        Velocity in ENU (east, north, up).
    h : float, m
        Height above the ellipsoid.

    Returns
    -------
    omega_en_n : ndarray, rad/s, shape (3,)
    """
    R_M, R_N = radii(lat, h)
    v_e, v_nn = v_n[0], v_n[1]
    return np.array([-v_nn / R_M, v_e / R_N, v_e * np.tan(lat) / R_N])


def C_en(lat: float, lon: float) -> FloatArray:
    """DCM that maps ENU vectors into ECEF, shape (3, 3).

    Parameters
    ----------
    lat : float, rad
        Geodetic latitude.
    lon : float, rad
        Longitude.
    """
    sl, cl = np.sin(lat), np.cos(lat)
    so, co = np.sin(lon), np.cos(lon)
    return np.array([[-so, -sl * co, cl * co],
                     [co, -sl * so, cl * so],
                     [0.0, cl, sl]])
