"""Velocity aids: the velocity log (EM log) and the Doppler velocity log (DVL).

A log measures the vehicle's velocity in its own frame l, mounted on the
vehicle body b, relative to the water (an EM log, a DVL in water-track) or
to the sea floor (a DVL in bottom-track).  Measurement model, all vectors
(3,) and SI::

    v_log_l = (1 + scale) (I - [misalignment x]) C_bn (v_n - c_n) + bias + w

``C_bn`` is the true body attitude, ``v_n`` the true ENU velocity, ``c_n``
the sea current (east, north, 0; zero for ``measures = "ground"``), a
first-order Gauss-Markov process per horizontal axis with stationary sigma
``current_sigma`` and correlation time ``current_time`` (``dc/dt = -c /
tau + q``, ``E[q q] = 2 sigma**2 / tau``); ``misalignment`` is the small
rotation from b to l; ``bias`` a constant velocity in l; ``w`` white noise
of spectral density ``noise**2`` per axis (``noise`` in m/s/sqrt(Hz)).  As
for the IMU error sets (:mod:`rinscov.imu`), the constants are values in
deterministic runs and 1-sigma in covariance runs.

The navigation turns the reading into the reference velocity with its own
*computed* attitude, ``v_ref_n = C_hat_nb v_log_l`` (it assumes a zero
current and a perfect log), so its error, to first order, is::

    dv_ref = v_n x phi + scale v_n + v_n x (C_nb misalignment) + C_nb bias - c_n + C_nb w

(``phi`` the attitude error of the navigation, see
:mod:`rinscov.linear.errormodel`).
"""
import math
from dataclasses import dataclass, field

import numpy as np

from .checks import FloatArray, vector3
from .errors import RinscovError

MEASURES = ("water", "ground")
"""What a log's velocity is relative to: the water (sea current enters) or the ground."""


class AidError(RinscovError):
    """A velocity-aid description that cannot be used."""


@dataclass(frozen=True)
class VelocityLog:
    """A velocity log or DVL (see the module docstring).

    Parameters
    ----------
    name : str
    measures : {"water", "ground"}
    scale : float, scale-factor error (dimensionless; value and 1-sigma)
    misalignment : (3,) rad, rotation from the body to the log frame
    bias : (3,) m/s, constant velocity error in the log frame
    current_sigma : float, m/s, stationary 1-sigma of the sea current per
        horizontal axis (water-relative logs only)
    current_time : float, s, correlation time of the current
    noise : (3,) m/s/sqrt(Hz), white-noise density per log axis
    description : str
    """
    name: str
    measures: str = "water"
    scale: float = 0.0
    misalignment: FloatArray = field(default_factory=lambda: np.zeros(3))
    bias: FloatArray = field(default_factory=lambda: np.zeros(3))
    current_sigma: float = 0.0
    current_time: float = 3600.0
    noise: FloatArray = field(default_factory=lambda: np.zeros(3))
    description: str = ""

    def __post_init__(self) -> None:
        if self.measures not in MEASURES:
            raise AidError(f"log {self.name!r}: measures must be one of {', '.join(MEASURES)}, "
                           f"got {self.measures!r}", key="measures")
        for k in ("scale", "current_sigma", "current_time"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise AidError(f"log {self.name!r}: {k} must be a finite number, got {v!r}", key=k)
            object.__setattr__(self, k, float(v))
        if not abs(self.scale) < 0.5:
            raise AidError(f"log {self.name!r}: |scale| must be below 0.5 (a scale-factor error, "
                           f"not a factor), got {self.scale:g}", key="scale")
        if self.current_sigma < 0 or not self.current_time > 0:
            raise AidError(f"log {self.name!r}: current_sigma must be >= 0 and current_time > 0",
                           key="current_sigma" if self.current_sigma < 0 else "current_time")
        if self.current_sigma > 0 and self.measures == "ground":
            raise AidError(f"log {self.name!r}: a ground-relative log sees no sea current; "
                           "drop current_sigma or set measures = \"water\"", key="current_sigma")
        for k in ("misalignment", "bias", "noise"):
            object.__setattr__(self, k, vector3(getattr(self, k), f"log {k}", AidError))
        if np.any(np.abs(self.misalignment) >= 0.1):
            raise AidError(f"log {self.name!r}: misalignment angles must be small (< 0.1 rad), "
                           f"got {self.misalignment}", key="misalignment")
        if np.any(self.noise < 0):
            raise AidError(f"log {self.name!r}: noise densities must be >= 0", key="noise")

    @property
    def has_current(self) -> bool:
        """True when the current is an error source (water-relative log, sigma > 0)."""
        return self.measures == "water" and self.current_sigma > 0

    @property
    def constants(self) -> FloatArray:
        """The 7 constant errors in state order: scale, misalignment x y z, bias x y z."""
        return np.concatenate([[self.scale], self.misalignment, self.bias])


LOG_CONSTANTS = ("scale", "mis_x", "mis_y", "mis_z", "bias_x", "bias_y", "bias_z")
"""Names of the log's constant error states (``log.<name>``), in :attr:`VelocityLog.constants` order."""
