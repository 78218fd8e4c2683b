"""IMU error sets and how they act on angular rate and specific force.

Paper eqs. 3, 6 and 7 (see the charter in :mod:`rinscov`): in the p frame
``d_omega_p = (dK_g + dA_g) omega_ip_p + eps_p + n_p`` with
``dK = diag(k_plus + k_minus sign(input))`` (``k_minus`` in the paper's
half-difference convention) and ``dA`` zero-diagonal, element ``(i, j)``
coupling input axis ``j`` into sensor ``i``.
"""
import math
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike

from .checks import FloatArray, vector3
from .errors import RinscovError

OFF_DIAGONAL = ((0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1))
"""Index pairs ``(sensor, input)`` of the six misalignment elements."""


class ImuError(RinscovError):
    """An IMU error set that cannot be used; the message says why."""


def _mis(x: float | ArrayLike, name: str) -> FloatArray:
    a = np.array(x, dtype=float)
    if a.shape == ():
        a = float(a) * (np.ones((3, 3)) - np.eye(3))
    if a.shape != (3, 3):
        raise ImuError(f"{name} must be a scalar or a 3x3 matrix, got shape {a.shape}")
    if np.any(np.diag(a) != 0.0):
        raise ImuError(f"{name} must have a zero diagonal (the diagonal is the scale factor), got {np.diag(a)}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class SensorErrors:
    """Errors of one sensor triad (three gyros or three accelerometers).

    All SI: gyro bias rad/s, ARW rad/sqrt(s); accelerometer bias m/s^2, VRW
    m/s/sqrt(s) (a white-noise density); scale factors and misalignment
    dimensionless / rad.

    Parameters
    ----------
    bias : (3,) constant bias (``eps`` or ``nabla``).
    white : (3,) white-noise density (ARW or VRW), per sqrt(s).
    scale : (3,) symmetric scale factor error ``k_plus``.
    asym : (3,) asymmetric scale factor ``k_minus`` (half-difference).
    misalignment : (3, 3) ``dA``, zero diagonal.
    bias_instability : (3,) steady-state sigma of a first-order Gauss-Markov
        bias, same unit as ``bias``.
    correlation_time : float, s, of that Gauss-Markov process.
    random_walk : (3,) rate random walk (gyro, rad/s/sqrt(s)) or
        acceleration random walk (m/s^2/sqrt(s)).
    g_sensitivity : (3, 3) gyros only: the g-sensitive bias, rad/s per
        m/s^2; element ``(i, j)`` couples the specific force along j into
        gyro i (``d omega_p += G f_p``).
    k2 : (3,) accelerometers only: the second-order coefficient, per m/s^2
        (``d f_i += k2_i f_i^2``).
    bias_per_kelvin : (3,) the bias' change per kelvin of the IMU's
        temperature above its calibration temperature (same unit as ``bias``
        per K), driven by the scenario's temperature profile.
    flicker : (3,) the flicker (1/f) bias instability coefficient ``B``
        (same unit as ``bias``; the data-sheet number: the Allan deviation is
        flat at ``0.664 B`` over ``flicker_band``), modelled as a sum of
        first-order Gauss-Markov biases (:meth:`flicker_terms`).
    flicker_band : (2,) s, the averaging times between which the flicker
        floor holds.
    """
    bias: FloatArray = field(default_factory=lambda: np.zeros(3))
    white: FloatArray = field(default_factory=lambda: np.zeros(3))
    scale: FloatArray = field(default_factory=lambda: np.zeros(3))
    asym: FloatArray = field(default_factory=lambda: np.zeros(3))
    misalignment: FloatArray = field(default_factory=lambda: np.zeros((3, 3)))
    bias_instability: FloatArray = field(default_factory=lambda: np.zeros(3))
    correlation_time: float = 3600.0
    random_walk: FloatArray = field(default_factory=lambda: np.zeros(3))
    g_sensitivity: FloatArray = field(default_factory=lambda: np.zeros((3, 3)))
    k2: FloatArray = field(default_factory=lambda: np.zeros(3))
    bias_per_kelvin: FloatArray = field(default_factory=lambda: np.zeros(3))
    flicker: FloatArray = field(default_factory=lambda: np.zeros(3))
    flicker_band: tuple[float, float] = (10.0, 36000.0)

    def __post_init__(self) -> None:
        for name in ("bias", "white", "scale", "asym", "bias_instability", "random_walk", "k2", "bias_per_kelvin"):
            object.__setattr__(self, name, vector3(getattr(self, name), name, ImuError))
        object.__setattr__(self, "misalignment", _mis(self.misalignment, "misalignment"))
        g = np.array(self.g_sensitivity, dtype=float)
        if g.shape != (3, 3) or not np.all(np.isfinite(g)):
            raise ImuError(f"g_sensitivity must be a finite 3x3 matrix, got shape {g.shape}")
        g.setflags(write=False)
        object.__setattr__(self, "g_sensitivity", g)
        object.__setattr__(self, "flicker", vector3(self.flicker, "flicker", ImuError))
        if np.any(self.flicker < 0):
            raise ImuError("the flicker coefficient must not be negative")
        band = tuple(float(x) for x in self.flicker_band)
        if len(band) != 2 or not (0.0 < band[0] < band[1]) or band[1] > MAX_FLICKER_SPAN * band[0]:
            raise ImuError(f"flicker_band must be two averaging times 0 < lo < hi <= {MAX_FLICKER_SPAN:g} lo, "
                           f"got {self.flicker_band!r}")
        object.__setattr__(self, "flicker_band", band)
        if np.any(self.white < 0) or np.any(self.bias_instability < 0) or np.any(self.random_walk < 0):
            raise ImuError("noise densities and sigmas must not be negative")
        if not self.correlation_time > 0:
            raise ImuError("correlation_time must be positive")

    @property
    def deterministic(self) -> FloatArray:
        """Parameter vector of the 15 constant terms, in :data:`PARAMETERS` order."""
        mis = [self.misalignment[i, j] for i, j in OFF_DIAGONAL]
        return np.concatenate([self.bias, self.scale, self.asym, mis])

    def error(self, x_p: ArrayLike) -> FloatArray:
        """Error of the triad's output for true input ``x_p`` (n, 3), without
        noise: ``(dK + dA) x + bias``, shape (n, 3)."""
        x_p = np.asarray(x_p, dtype=float)
        dK = self.scale * x_p + self.asym * np.abs(x_p)   # k+ x + k- sign(x) x
        return dK + x_p @ self.misalignment.T + self.bias

    def scaled(self, factor: float) -> "SensorErrors":
        """Every error term multiplied by ``factor`` (noises included)."""
        return replace(self, bias=self.bias * factor, white=self.white * factor, flicker=self.flicker * factor,
                       scale=self.scale * factor, asym=self.asym * factor,
                       misalignment=self.misalignment * factor,
                       bias_instability=self.bias_instability * factor,
                       random_walk=self.random_walk * factor, g_sensitivity=self.g_sensitivity * factor,
                       k2=self.k2 * factor, bias_per_kelvin=self.bias_per_kelvin * factor)

    def flicker_terms(self) -> list[tuple[float, FloatArray]]:
        """The Gauss-Markov biases ``(tau s, sigma (3,))`` whose sum models the
        flicker bias (empty without one); see :func:`flicker_expansion`."""
        if not np.any(self.flicker > 0):
            return []
        taus, unit = flicker_expansion(*self.flicker_band)
        return [(float(t), float(u) * self.flicker) for t, u in zip(taus, unit) if u > 0.0]

    @property
    def has_higher_order(self) -> bool:
        """Whether a g-sensitive, second-order or temperature term is given."""
        return bool(np.any(self.g_sensitivity) or np.any(self.k2) or np.any(self.bias_per_kelvin))


MAX_FLICKER_SPAN = 1e6
"""Widest flicker band, hi / lo."""


def gm_avar(tau: ArrayLike, sigma: float, time: float) -> FloatArray:
    """Allan variance at ``tau`` (s) of a first-order Gauss-Markov process of
    stationary sigma ``sigma`` and correlation time ``time`` (s) (IEEE 952)."""
    t = np.asarray(tau, dtype=float)
    u = t / time
    # 1 - (3 - 4 e^-u + e^-2u) / (2u), by its series below u = 1e-3 (cancellation)
    br = np.where(u < 1e-3, u * u / 3.0 - u ** 3 / 4.0,
                  1.0 - (3.0 - 4.0 * np.exp(-u) + np.exp(-2.0 * u)) / (2.0 * np.maximum(u, 1e-300)))
    return np.asarray(2.0 * sigma ** 2 * time / t * br)


@lru_cache(maxsize=32)
def flicker_expansion(lo: float, hi: float, per_decade: int = 1) -> tuple[FloatArray, FloatArray]:
    """Correlation times (s) and sigmas per unit flicker coefficient of the
    Gauss-Markov biases whose sum has an Allan deviation flat at ``0.664``
    (IEEE 952's flicker floor per unit ``B``) between ``lo`` and ``hi``
    (within 2 % with one time per decade, the default).

    The times are log-spaced, ``per_decade`` per decade, from ``lo / 1.89``
    to ``hi / 1.89`` (a GM's deviation peaks at ``tau = 1.89 T``); the
    squared sigmas are the non-negative least-squares fit of the summed
    Allan variance to ``0.664^2`` on a log grid over the band, in relative
    terms.  ``tests/test_higher_order.py`` checks the flatness."""
    from scipy.optimize import nnls  # here: only a flicker term needs it
    n = max(2, int(math.ceil(per_decade * math.log10(hi / lo))) + 1)
    taus = np.geomspace(lo / 1.89, hi / 1.89, n)
    grid = np.geomspace(lo, hi, 8 * n)
    A = np.stack([gm_avar(grid, 1.0, T) for T in taus], axis=1) / FLICKER_FLOOR ** 2
    w, _ = nnls(A, np.ones(len(grid)))
    sig = np.sqrt(w)
    taus.setflags(write=False)
    sig.setflags(write=False)
    return taus, sig


FLICKER_FLOOR = 0.664
"""Minimum Allan deviation of flicker bias noise per unit coefficient B (IEEE 952)."""

PARAMETERS = ("bias_x", "bias_y", "bias_z", "scale_x", "scale_y", "scale_z",
              "asym_x", "asym_y", "asym_z") + tuple(
    "mis_" + "xyz"[i] + "xyz"[j] for i, j in OFF_DIAGONAL)
"""Names of the 15 constant parameters of one triad (``mis_xy``: sensor x,
input y)."""


@dataclass(frozen=True)
class ImuErrors:
    """The error set of one IMU.

    Parameters
    ----------
    name : str
    gyro, accel : SensorErrors
    notes : str
        The choices the source left open (signs, noise units, ...).
    """
    name: str
    gyro: SensorErrors = field(default_factory=SensorErrors)
    accel: SensorErrors = field(default_factory=SensorErrors)
    notes: str = ""

    def __post_init__(self) -> None:
        if np.any(self.accel.g_sensitivity):
            raise ImuError(f"IMU {self.name!r}: a g-sensitivity belongs to the gyros, not the accelerometers")
        if np.any(self.gyro.k2):
            raise ImuError(f"IMU {self.name!r}: a second-order (k2) coefficient belongs to the accelerometers")

    def scaled(self, factor: float) -> "ImuErrors":
        return replace(self, gyro=self.gyro.scaled(factor), accel=self.accel.scaled(factor))

    def without_noise(self) -> "ImuErrors":
        z = np.zeros(3)
        return replace(self, gyro=replace(self.gyro, white=z, bias_instability=z, random_walk=z, flicker=z),
                       accel=replace(self.accel, white=z, bias_instability=z, random_walk=z, flicker=z))
