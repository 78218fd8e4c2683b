"""Damping of the horizontal (Schuler) navigation loops: designs and mode timeline.

An undamped INS lets its horizontal errors ring at the Schuler period
(84.4 min) for as long as it runs.  A marine RINS usually runs *damped*; two
classic forms are modelled, both in the linear error model
(:mod:`rinscov.linear.errormodel`) and in the truth navigator
(:mod:`rinscov.truth`), with the same gains.

Internal damping (:class:`InternalNetwork`)
-------------------------------------------
A lead network ``H(s) = (1 + s tau1) / (1 + s tau2)`` (``tau1 > tau2``,
``H(0) = 1``) filters the computed velocity that drives the transport rate
``omega_en`` of the attitude update (the "platform torquing" signal); the
Coriolis correction and the position integration keep the raw velocity.
Mechanised as ``dz/dt = (v - z) / tau2``, ``y = (tau1/tau2) v + (1 -
tau1/tau2) z`` per horizontal component, ``z(0) = v(0)``.  With Earth rate
neglected, one horizontal channel (tilt ``phi``, velocity error ``dv``)
obeys ``s dv = g phi + ...``, ``s phi = -H(s) dv / R + ...``, so its
characteristic polynomial is::

    tau2 s**3 + s**2 + w_s**2 tau1 s + w_s**2        (w_s**2 = g / R)

a third-order loop (the lead compensation of the Schuler loop, e.g. Britting,
*Inertial Navigation Systems Analysis*, 1971; Qin, *Inertial Navigation*,
2006, on horizontal damping networks).  :meth:`InternalNetwork.design` places its roots at
``(s + p) (s**2 + 2 zeta w_n s + w_n**2)`` for the stated damping ratio
``zeta`` and lag time ``tau2``: matching coefficients gives
``w_n**2 - 2 zeta tau2 w_n**3 = w_s**2`` (the root next to ``w_s``),
``p = 1/tau2 - 2 zeta w_n`` and ``tau1 = tau2 (w_n**2 + 2 zeta w_n p) / w_s**2``;
a design exists for ``tau2 <= 1 / (3 sqrt(3) zeta w_s)``.  With ``H(0) = 1``
a constant velocity passes unchanged: on a rhumb line the network costs no
steady error, but every change of velocity (and a mode switch) is a
transient.

External (reference-velocity) damping (:class:`ExternalDamping`)
-----------------------------------------------------------------
A reference velocity ``v_ref`` (the velocity log or DVL, resolved in n with
the *computed* attitude, see :mod:`rinscov.aids`) enters through the
horizontal difference ``D = v - v_ref``: ``dv/dt = ... - k1 D`` and the
transport rate is computed from ``v - k2 D``.  One channel then obeys
``s**2 + k1 s + (1 - k2) w_s**2`` on a perfect reference, so
:meth:`ExternalDamping.gains` sets ``k1 = 2 zeta w_n``, ``k2 = 1 -
(w_n / w_s)**2`` for the stated damping ratio and natural period
``2 pi / w_n`` (the Schuler period by default, ``k2 = 0``).  The log's
errors ``r`` enter the navigation through ``D``: the velocity error follows
them as ``dv = (k1 s - k2 w_s**2) / (s**2 + k1 s + (1 - k2) w_s**2) r``, DC
gain ``-k2 / (1 - k2)`` (zero for ``k2 = 0``: a constant current is then
absorbed as a tilt ``-k1 r / g`` and shows only as a transient; a loop
tightened to the reference, ``k2 < 0``, passes a growing share of it, and a
position error that grows with time).  A gyro drift ``eps`` leaves the
steady velocity error ``-R eps / (1 - k2)``: damping removes the
oscillation, not the drift's mean.

Azimuth (gyrocompass) damping (:class:`AzimuthDamping`)
-------------------------------------------------------
With the external reference, a heading error ``phi_U`` tilts the east axis
at the Earth rate, ``d phi_E/dt = ... - W cos L phi_U`` (``-omega_ie x
phi``), as an east gyro drift ``W cos L phi_U`` would, so the north
difference settles near ``D_N = -R W cos L phi_U / (1 - k2)``.  Azimuth
damping turns the computed frame about up at ``kappa' D_N``, ``kappa' = (1 -
k2) / (tau_a R W cos L)``: with the horizontal loop settled and the Earth-rate
coupling of ``phi_U`` with ``phi_N`` left out, ``d phi_U/dt = -phi_U /
tau_a`` (the gyrocompass loop; see e.g. Titterton & Weston, *Strapdown
Inertial Navigation Technology*, 2004, on gyrocompassing).  In the full
model that coupling remains: the undamped Earth-rate mode (one sidereal
day) becomes a damped pair (for ``tau_a = 4 h`` at 30.5 deg: damping ratio
0.49, period 26.6 h, time constant 7.6 h; ``rinscov modes`` prints it for a
scenario).  Steady state, exactly: every derivative zero forces the velocity
and the north difference to zero, hence ``phi_E = phi_N = 0`` and, for an
east gyro drift ``eps_E``, the heading error ``phi_U = -eps_E / (W cos L)``
(the classic gyrocompass error) instead of a growing north position error.
It needs the reference, so only external phases may damp the azimuth.

Mode timeline (:class:`Navigation`)
-----------------------------------
``phases`` switch the horizontal mode (``undamped``, ``internal``,
``external``) at given times, as a ship does when it manoeuvres; the
network state runs in every mode, so switching causes the transient of the
loop it switches into.  ``w_s`` of the designs is that of the scenario's
initial place (:func:`schuler_frequency`); the gains are constants of the
mechanisation.
"""
import math
from dataclasses import dataclass, field

import numpy as np

from . import earth
from .errors import RinscovError

HORIZONTAL_MODES = ("undamped", "internal", "external")
MODE_CODES = {m: i for i, m in enumerate(HORIZONTAL_MODES)}
"""Integer codes of the horizontal modes (kernels, arrays)."""


class DampingError(RinscovError):
    """A damping design or mode timeline that cannot be used."""


def schuler_frequency(lat: float, h: float = 0.0) -> float:
    """``w_s = sqrt(g / sqrt(R_M R_N))`` at latitude ``lat`` (rad) and height ``h`` (m), rad/s."""
    R_M, R_N = earth.radii(lat, h)
    return math.sqrt(float(earth.gravity(lat, h)) / math.sqrt(float(R_M) * float(R_N)))


def _positive(obj: object, names: tuple[str, ...], what: str) -> None:
    for k in names:
        v = getattr(obj, k)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not v > 0:
            raise DampingError(f"{what}: {k} must be a positive number, got {v!r}", key=k)
        object.__setattr__(obj, k, float(v))


@dataclass(frozen=True)
class InternalNetwork:
    """Lead network of internal horizontal damping (see the module docstring).

    Parameters
    ----------
    damping : float, damping ratio ``zeta`` of the complex pair (0 < zeta < 1.5)
    lag_time : float, s, ``tau2`` of ``(1 + s tau1) / (1 + s tau2)``
    """
    damping: float = 0.5
    lag_time: float = 100.0

    def __post_init__(self) -> None:
        _positive(self, ("damping", "lag_time"), "internal damping")
        if self.damping >= 1.5:
            raise DampingError(f"internal damping ratio must be below 1.5, got {self.damping:g}", key="damping")

    def design(self, omega_s: float) -> dict[str, float]:
        """The network for Schuler frequency ``omega_s`` (rad/s).

        Returns
        -------
        dict with ``lead_time`` (tau1, s), ``lag_time`` (tau2, s),
        ``natural_frequency`` (w_n, rad/s), ``real_pole`` (p, 1/s) and
        ``damping`` (zeta)
        """
        z, t2, ws = self.damping, self.lag_time, omega_s
        t2_max = 1.0 / (3.0 * math.sqrt(3.0) * z * ws)
        if t2 > t2_max:
            raise DampingError(f"internal damping: no network with damping ratio {z:g} for lag_time "
                               f"{t2:g} s; the largest lag time is {t2_max:.4g} s: give a lag_time at most that, "
                               "or a smaller damping ratio", key="lag_time")
        # w**2 - 2 z t2 w**3 = ws**2: the root next to ws (below the cubic's maximum at 1/(3 z t2))
        roots = np.roots([-2.0 * z * t2, 1.0, 0.0, -ws * ws])
        real = np.sort(roots[np.abs(roots.imag) < 1e-9 * ws].real)
        wn = float(real[(real > 0) & (real <= 1.0 / (3.0 * z * t2) * (1 + 1e-12))][0])
        p = 1.0 / t2 - 2.0 * z * wn
        t1 = t2 * (wn * wn + 2.0 * z * wn * p) / (ws * ws)
        return {"lead_time": t1, "lag_time": t2, "natural_frequency": wn, "real_pole": p, "damping": z}

    def polynomial(self, omega_s: float) -> tuple[float, float, float, float]:
        """Coefficients ``(tau2, 1, w_s**2 tau1, w_s**2)`` of the channel's
        characteristic polynomial, highest power first."""
        d = self.design(omega_s)
        return (d["lag_time"], 1.0, omega_s**2 * d["lead_time"], omega_s**2)


@dataclass(frozen=True)
class ExternalDamping:
    """Reference-velocity damping (see the module docstring).

    Parameters
    ----------
    damping : float, damping ratio ``zeta`` of the loop on a perfect reference
    period : float or None, s, natural period ``2 pi / w_n`` of the damped
        loop (None: the Schuler period of the place, ``k2 = 0``)
    """
    damping: float = 0.5
    period: float | None = None

    def __post_init__(self) -> None:
        _positive(self, ("damping",), "external damping")
        if self.damping >= 5.0:
            raise DampingError(f"external damping ratio must be below 5, got {self.damping:g}", key="damping")
        if self.period is not None:
            _positive(self, ("period",), "external damping")

    def gains(self, omega_s: float) -> tuple[float, float]:
        """``(k1, k2)``: velocity feedback (1/s) and transport-rate mixing
        (dimensionless) for Schuler frequency ``omega_s`` (rad/s)."""
        wn = omega_s if self.period is None else 2.0 * math.pi / self.period
        return 2.0 * self.damping * wn, 1.0 - (wn / omega_s) ** 2

    def polynomial(self, omega_s: float) -> tuple[float, float, float]:
        """``(1, k1, (1 - k2) w_s**2)`` of the channel on a perfect reference."""
        k1, k2 = self.gains(omega_s)
        return (1.0, k1, (1.0 - k2) * omega_s**2)


@dataclass(frozen=True)
class AzimuthDamping:
    """Gyrocompass-type azimuth damping (see the module docstring).

    Parameters
    ----------
    time_constant : float, s, ``tau_a`` of the heading-error decay
    """
    time_constant: float = 4.0 * 3600.0

    def __post_init__(self) -> None:
        _positive(self, ("time_constant",), "azimuth damping")

    def gain(self, omega_s: float, k2: float, lat: float, h: float = 0.0) -> float:
        """``kappa'`` (rad/s per m/s) of the azimuth feedback ``kappa' D_N``
        for the external loop's ``k2`` at latitude ``lat`` (rad)."""
        R_M, R_N = earth.radii(lat, h)
        c = earth.OMEGA_IE * math.cos(lat)
        if c < 1e-3 * earth.OMEGA_IE:
            raise DampingError("azimuth damping needs the horizontal Earth rate; it vanishes at the poles",
                               key="azimuth")
        return (1.0 - k2) / (self.time_constant * math.sqrt(float(R_M) * float(R_N)) * c)


AZIMUTH_MODES = ("undamped", "damped")


@dataclass(frozen=True)
class DampingPhase:
    """From ``start`` (s) on, the horizontal loops run in mode ``horizontal``
    (one of :data:`HORIZONTAL_MODES`) and the azimuth ``azimuth`` (one of
    :data:`AZIMUTH_MODES`; ``damped`` only with ``horizontal = "external"``)."""
    start: float
    horizontal: str = "undamped"
    azimuth: str = "undamped"

    def __post_init__(self) -> None:
        v = self.start
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise DampingError(f"a damping phase start must be a time >= 0 s, got {v!r}", key="start")
        object.__setattr__(self, "start", float(v))
        if self.horizontal not in HORIZONTAL_MODES:
            raise DampingError(f"horizontal damping mode must be one of {', '.join(HORIZONTAL_MODES)}, "
                               f"got {self.horizontal!r}", key="horizontal")
        if self.azimuth not in AZIMUTH_MODES:
            raise DampingError(f"azimuth damping mode must be one of {', '.join(AZIMUTH_MODES)}, "
                               f"got {self.azimuth!r}", key="azimuth")
        if self.azimuth == "damped" and self.horizontal != "external":
            raise DampingError("azimuth damping needs the reference velocity: give it in an external phase "
                               f"(this phase is {self.horizontal})", key="azimuth")


@dataclass(frozen=True)
class Navigation:
    """How the navigation loops run: the horizontal damping timeline and
    the two damping designs (see the module docstring).

    Parameters
    ----------
    phases : tuple of DampingPhase, strictly increasing starts, the first at 0
    internal : InternalNetwork
    external : ExternalDamping
    azimuth : AzimuthDamping
    """
    phases: tuple[DampingPhase, ...] = (DampingPhase(0.0),)
    internal: InternalNetwork = field(default_factory=InternalNetwork)
    external: ExternalDamping = field(default_factory=ExternalDamping)
    azimuth: AzimuthDamping = field(default_factory=AzimuthDamping)

    def __post_init__(self) -> None:
        ph = (self.phases,) if isinstance(self.phases, DampingPhase) else tuple(self.phases)
        if not ph or not all(isinstance(p, DampingPhase) for p in ph):
            raise DampingError("navigation phases must be one or more DampingPhase", key="phases")
        if ph[0].start != 0.0:
            raise DampingError(f"the first navigation phase must start at 0 s, got {ph[0].start:g} s",
                               key="phases")
        for a, b in zip(ph[:-1], ph[1:]):
            if not b.start > a.start:
                raise DampingError(f"navigation phase starts must increase: {b.start:g} s follows "
                                   f"{a.start:g} s", key="phases")
        object.__setattr__(self, "phases", ph)
        if not isinstance(self.internal, InternalNetwork) or not isinstance(self.external, ExternalDamping) \
                or not isinstance(self.azimuth, AzimuthDamping):
            raise DampingError("navigation internal/external/azimuth must be InternalNetwork/ExternalDamping/"
                               "AzimuthDamping")

    def until(self, end: float) -> "Navigation":
        """The timeline of a run that ends at ``end`` s: the phases that
        start at or after it (never reached) dropped.

        Parameters
        ----------
        end : float, s
        """
        from dataclasses import replace
        kept = tuple(p for p in self.phases if p.start < end) or self.phases[:1]
        return self if len(kept) == len(self.phases) else replace(self, phases=kept)

    @property
    def modes(self) -> tuple[str, ...]:
        """The horizontal mode of each phase."""
        return tuple(p.horizontal for p in self.phases)

    @property
    def uses(self) -> frozenset[str]:
        """The horizontal modes used by some phase."""
        return frozenset(self.modes)

    @property
    def undamped(self) -> bool:
        """True when every phase is undamped (the free-inertial navigation)."""
        return self.uses == {"undamped"}

    @property
    def azimuth_used(self) -> bool:
        """True when some phase damps the azimuth."""
        return any(p.azimuth == "damped" for p in self.phases)

    def azimuth_at(self, t: float | np.ndarray) -> np.ndarray:
        """True where the azimuth is damped at times ``t`` (s), (n,) bool."""
        on = np.array([p.azimuth == "damped" for p in self.phases])
        i = np.searchsorted(self.starts, np.atleast_1d(np.asarray(t, dtype=float)), side="right") - 1
        return on[np.clip(i, 0, len(on) - 1)]

    @property
    def starts(self) -> np.ndarray:
        """Phase start times, s, (n_phases,)."""
        return np.array([p.start for p in self.phases])

    def mode_at(self, t: float | np.ndarray) -> np.ndarray:
        """Integer mode code (:data:`MODE_CODES`) at times ``t`` (s); a switch
        time belongs to the phase it starts."""
        codes = np.array([MODE_CODES[m] for m in self.modes])
        i = np.searchsorted(self.starts, np.atleast_1d(np.asarray(t, dtype=float)), side="right") - 1
        return codes[np.clip(i, 0, len(codes) - 1)]

    def switches(self, t_a: float, t_b: float) -> np.ndarray:
        """Phase starts inside ``(t_a, t_b]``, s."""
        s = self.starts[1:]
        return s[(s > t_a) & (s <= t_b)]
