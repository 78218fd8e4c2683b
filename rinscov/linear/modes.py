"""The static error dynamics as a linear system (python-control).

At rest at latitude ``L`` (height ``h``, vertical channel fixed) the
navigation block of :class:`rinscov.linear.errormodel.ErrorModel` is constant; with
the sensor errors resolved in n as inputs it is the state-space system::

    d x/dt = F x + B u,   x = (psi, dv, dr) (9),
    u = (E_E, E_N, E_U, G_E, G_N, G_U)  = (C_nb C_bp d_omega_p, C_nb C_bp d_f_p)

with ``B = [[-I, 0], [0, I], [0, 0]]`` (paper eqs. 9-10 enter the psi and
velocity equations with these signs, see :mod:`rinscov.linear.errormodel`), the
fixed vertical inputs and states removed from the dynamics, and the nine
states as outputs.

Modes (eigenvalues of F)
------------------------
``psi`` obeys ``d psi/dt = -omega_ie x psi``: a zero (psi along the Earth
axis) and the Earth-rate pair ``+-i Omega`` (period ``2 pi / Omega``, one
sidereal day).  The horizontal ``(dr_E, dr_N)`` obey
``r'' + 2 Omega sin L J r' + diag(g/R_N, g/R_M) r = 0``, whose frequencies
solve ``w^4 - (a + b + c^2) w^2 + a b = 0`` with ``a = g/R_N``, ``b =
g/R_M``, ``c = 2 Omega sin L``: two Schuler frequencies ``w+-``; their mean
is the Schuler frequency (``2 pi sqrt(R/g)``, 84.4 min) and half their
difference the Foucault frequency (``2 pi / (Omega sin L)``, the beat of the
Schuler oscillation).  Two more zeros are the fixed vertical states.

Harmonic response
-----------------
A constant bias ``e_i`` in p reaches the navigation as ``u(t) = C_nb w(t)
C_bp(t) e_i`` (``w`` the fusion weight of that IMU, 1 for a single scheme),
periodic with the cycle ``T``.  Its Fourier coefficients ``c_n`` at the
harmonics ``n 2 pi / T`` drive a steady position oscillation of amplitude
``2 |G_r(i n 2 pi / T) c_n|`` (``G_r`` the 2 x 3 block from the gyro or
accelerometer inputs to ``dr_E, dr_N``); ``c_0``, the cycle mean, is what the
scheme fails to cancel and grows without bound through the zero eigenvalues.
"""
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import earth
from ..checks import FloatArray
from ..schemes import SchemeError
from ..timeline import Timeline

if TYPE_CHECKING:
    import control

    from ..scenario import Scenario
    from .loops import Pole


class ModesError(SchemeError):
    """A modes request that cannot be honoured (a ValueError; the CLI prints
    its message)."""


STATES = ("psi_E", "psi_N", "psi_U", "dv_E", "dv_N", "dv_U", "dr_E", "dr_N", "dr_U")
INPUTS = ("gyro_E", "gyro_N", "gyro_U", "accel_E", "accel_N", "accel_U")
VERTICAL = (5, 8)        # dv_U, dr_U: held at zero (vertical channel fixed)


def static_F(lat: float, h: float = 0.0, formulation: str = "psi") -> FloatArray:
    """Navigation block ``F`` (9, 9) of the shared error model at rest,
    vertical channel fixed (:class:`rinscov.linear.errormodel.ErrorModel`).

    Parameters
    ----------
    lat : float, rad
        Latitude of the vehicle at rest.
    h : float, m
        Height above the ellipsoid.
    formulation : str
        Error-state formulation passed to
        :class:`rinscov.linear.errormodel.ErrorModel` (default ``"psi"``).
    """
    from ..imu import ImuErrors
    from ..scenario import Scenario, VerticalChannel
    from .errormodel import ErrorModel
    sc = Scenario(name="static", imus=(ImuErrors("none"),), latitude=float(lat), height=float(h),
                  duration=86400.0, vertical=VerticalChannel("fixed"))
    return np.array(ErrorModel(sc, formulation=formulation).F_nav(0.0), dtype=float)


def input_matrix() -> FloatArray:
    """``B`` (9, 6): gyro errors in n into psi (sign -1), accelerometer errors
    in n into dv (sign +1); nothing into the fixed vertical velocity."""
    B = np.zeros((9, 6))
    B[0:3, 0:3] = -np.eye(3)
    B[3:6, 3:6] = np.eye(3)
    B[5, :] = 0.0
    return B


def static_system(lat: float, h: float = 0.0, F: ArrayLike | None = None) -> "control.StateSpace":
    """The static error model as a ``control.StateSpace`` (9 states, the 6
    inputs :data:`INPUTS`, the 9 states as outputs).

    Parameters
    ----------
    lat : float, rad
    h : float, m
    F : (9, 9) array or None, the dynamics (default :func:`static_F`)
    """
    import control
    F = static_F(lat, h) if F is None else np.asarray(F, dtype=float)
    return control.ss(F, input_matrix(), np.eye(9), np.zeros((9, 6)),
                      inputs=list(INPUTS), outputs=list(STATES), states=list(STATES))


# -------------------------------------------------------------- closed forms
def closed_form(lat: float, h: float = 0.0) -> dict[str, tuple[float, float]]:
    """Closed-form frequencies (rad/s) and periods (s) of the static modes.

    Parameters
    ----------
    lat : float, rad
        Latitude of the vehicle at rest.
    h : float, m
        Height above the ellipsoid.

    Returns
    -------
    dict with ``schuler_plus``, ``schuler_minus`` (roots of the quartic in
    the module docstring), ``schuler`` (their mean), ``foucault`` (half
    their difference), ``earth`` (Omega), and the textbook approximations
    ``schuler_textbook = sqrt(g / sqrt(R_M R_N))``, ``foucault_textbook =
    Omega |sin L|``; each as ``(frequency, period)``.
    """
    R_M, R_N = earth.radii(lat, h)
    g = float(earth.gravity(lat, h))
    a, b = g / R_N, g / R_M
    c = 2.0 * earth.OMEGA_IE * math.sin(lat)
    s = a + b + c * c
    disc = math.sqrt(max(s * s - 4.0 * a * b, 0.0))
    wp = math.sqrt(0.5 * (s + disc))
    wm = math.sqrt(2.0 * a * b / (s + disc))          # = sqrt((s - disc)/2) without cancellation
    out = {"schuler_plus": wp, "schuler_minus": wm, "schuler": 0.5 * (wp + wm),
           "foucault": 0.5 * (wp - wm), "earth": earth.OMEGA_IE,
           "schuler_textbook": math.sqrt(g / math.sqrt(R_M * R_N)),
           "foucault_textbook": earth.OMEGA_IE * abs(math.sin(lat))}
    return {k: (w, 2.0 * math.pi / w if w > 0 else math.inf) for k, w in out.items()}


@dataclass(frozen=True)
class Mode:
    """One mode: ``frequency`` (rad/s) and ``period`` (s) from the eigenvalues
    of F, against the closed form and the textbook value."""
    name: str
    frequency: float
    period: float
    closed_period: float
    textbook_period: float

    @property
    def rel_error(self) -> float:
        """|eigen - closed form| / closed form."""
        return abs(self.period - self.closed_period) / self.closed_period


def modes(lat: float, h: float = 0.0, F: ArrayLike | None = None,
          sys: "control.StateSpace | None" = None) -> list[Mode]:
    """The static modes of the error model (eigenvalues via python-control).

    Parameters
    ----------
    lat : float, rad
        Latitude of the vehicle at rest.
    h : float, m
        Height above the ellipsoid.
    F : (9, 9) array or None
        Dynamics, as in :func:`static_system` (default :func:`static_F`).
    sys : control.StateSpace, optional
        The static error model; built from ``lat``, ``h``, ``F`` when omitted.

    Returns
    -------
    list of Mode: Schuler, Foucault, Earth rate, Schuler+ and Schuler-
    (the two eigenfrequencies of the horizontal channel).
    """
    sys = static_system(lat, h, F) if sys is None else sys
    poles = np.asarray(sys.poles())
    w = np.sort(np.abs(poles.imag[poles.imag > 1e-12]))
    scale = earth.OMEGA_IE
    if np.max(np.abs(poles.real)) > 1e-9 * max(1.0, float(np.max(np.abs(poles)))) or len(w) != 3:
        raise ModesError(f"the static error model should have three undamped oscillatory modes; "
                         f"its poles are {poles}")
    cf = closed_form(lat, h)
    i_earth = int(np.argmin(np.abs(w - scale)))
    rest = np.delete(w, i_earth)
    wm, wp = float(rest[0]), float(rest[1])
    pairs = [("Schuler", 0.5 * (wp + wm), "schuler", "schuler_textbook"),
             ("Foucault", 0.5 * (wp - wm), "foucault", "foucault_textbook"),
             ("Earth rate", float(w[i_earth]), "earth", "earth"),
             ("Schuler+", wp, "schuler_plus", None),
             ("Schuler-", wm, "schuler_minus", None)]
    out = []
    for name, freq, key, tb in pairs:
        per = 2.0 * math.pi / freq if freq > 0 else math.inf
        out.append(Mode(name, freq, per, cf[key][1], cf[tb][1] if tb else math.nan))
    return out


# --------------------------------------------------------- harmonic response
def fourier_coefficients(timelines: Sequence[Timeline], harmonics: Iterable[int],
                         weights: Callable[[FloatArray], ArrayLike] | None = None, period: float | None = None,
                         breaks: ArrayLike = (), C_nb: ArrayLike | None = None,
                         order: int = 24) -> NDArray[np.complex128]:
    """Fourier coefficients of the modulated unit biases over one cycle.

    ``c_n = (1/T) int_0^T C_nb w_k(t) C_bp_k(t) e^{-i n w0 t} dt`` with
    ``w0 = 2 pi / T``, by Gauss-Legendre quadrature of ``order`` nodes on
    every piece between segment boundaries and ``breaks`` (the weights'
    switch times), where the integrand is smooth.

    Parameters
    ----------
    timelines : sequence of Timeline
    harmonics : sequence of int (0: the cycle mean)
    weights : callable t -> (n, n_imu) or None (a single IMU, weight one)
    period : float, s (default the first timeline's)
    breaks : array of s, extra break points in [0, T]
    C_nb : (3, 3) or None (identity: level, heading north)

    Returns
    -------
    (len(harmonics), n_imu, 3, 3) complex: column i is the coefficient of
    the bias ``e_i`` in p, rows the n components.
    """
    T = timelines[0].period if period is None else float(period)
    C_nb = np.eye(3) if C_nb is None else np.asarray(C_nb, dtype=float)
    hs = np.asarray(list(harmonics))
    edges = np.unique(np.concatenate([[0.0, T]] + [np.asarray(breaks, dtype=float)]
                                     + [tl.boundaries(0.0, T) for tl in timelines]))
    edges = edges[(edges >= 0.0) & (edges <= T)]
    x, wq = np.polynomial.legendre.leggauss(order)
    out = np.zeros((len(hs), len(timelines), 3, 3), dtype=complex)
    w0 = 2.0 * math.pi / T
    for a, b in zip(edges[:-1], edges[1:]):
        if b <= a:
            continue
        t = 0.5 * (b - a) * x + 0.5 * (a + b)
        q = 0.5 * (b - a) * wq / T
        W = np.ones((len(t), len(timelines))) if weights is None else np.asarray(weights(t))
        ph = np.exp(-1j * w0 * np.outer(hs, t)) * q            # (H, n)
        for k, tl in enumerate(timelines):
            if not np.any(W[:, k]):
                continue
            U = W[:, k, None, None] * np.einsum("ij,njk->nik", C_nb, tl.C_bp(t))
            out[:, k] += np.einsum("hn,nij->hij", ph, U)
    return out


@dataclass(frozen=True)
class HarmonicRow:
    """Steady position oscillation at one harmonic of the cycle.

    ``gain_gyro`` (m per rad/s) and ``gain_accel`` (m per m/s^2) are the
    largest singular values of the 2 x 3 blocks of ``G(i w)`` into
    ``(dr_E, dr_N)``; ``amp_gyro[k]`` (m per deg/h) and ``amp_accel[k]`` (m
    per ug) the position amplitude of IMU k's worst horizontal unit bias.
    """
    harmonic: int
    period: float
    gain_gyro: float
    gain_accel: float
    amp_gyro: tuple[float, ...]
    amp_accel: tuple[float, ...]


def harmonic_response(timelines: Sequence[Timeline], lat: float,
                      weights: Callable[[FloatArray], ArrayLike] | None = None, period: float | None = None,
                      harmonics: Iterable[int] = range(1, 9), h: float = 0.0, C_nb: ArrayLike | None = None,
                      sys: "control.StateSpace | None" = None,
                      breaks: ArrayLike = ()) -> tuple[list[HarmonicRow], FloatArray]:
    """Position-error response to modulated constant biases at the cycle's
    harmonics (see the module docstring).

    Parameters
    ----------
    timelines, weights, period, breaks, C_nb : as in :func:`fourier_coefficients`.
        ``timelines`` one Timeline per IMU; ``weights`` callable
        t -> (n, n_imu) or None; ``period`` s (default the first
        timeline's); ``breaks`` extra break points, s; ``C_nb`` (3, 3) or None.
    lat : float, rad
        Latitude of the vehicle at rest.
    harmonics : iterable of int
        Harmonic numbers of the cycle frequency ``2 pi / period`` to evaluate.
    h : float, m
        Height above the ellipsoid.
    sys : control.StateSpace, optional
        The static error model; default :func:`static_system` ``(lat, h)``.

    Returns
    -------
    rows : list of HarmonicRow
    dc : (n_imu, 3, 3) cycle means of ``C_nb w C_bp`` (s/s: the fraction of a
        unit bias that is not modulated away, per IMU, n component x bias axis)
    """
    sys = static_system(lat, h) if sys is None else sys
    T = timelines[0].period if period is None else float(period)
    hs = list(harmonics)
    c = fourier_coefficients(timelines, [0] + hs, weights, T, breaks, C_nb)
    dc = c[0].real
    rows = []
    ug = 1e-6 * earth.G0
    for j, nh in enumerate(hs):
        wk = 2.0 * math.pi * nh / T
        G = np.asarray(sys(1j * wk))                # (9, 6)
        Gg, Ga = G[6:8, 0:3], G[6:8, 3:6]
        amp_g, amp_a = [], []
        for k in range(len(timelines)):
            ck = c[j + 1, k][:, :2]                 # horizontal bias axes x, y (columns)
            amp_g.append(2.0 * max(np.linalg.norm(Gg @ ck[:, i]) for i in range(2)) * earth.DEG_PER_H)
            amp_a.append(2.0 * max(np.linalg.norm(Ga @ ck[:, i]) for i in range(2)) * ug)
        # the amplitudes are numpy float64 scalars (floats)
        rows.append(HarmonicRow(nh, T / nh, float(np.linalg.norm(Gg, 2)), float(np.linalg.norm(Ga, 2)),
                                cast(tuple[float, ...], tuple(amp_g)), cast(tuple[float, ...], tuple(amp_a))))
    return rows, dc


def modes_table(lat: float, h: float = 0.0) -> str:
    """The modes table as text.

    Parameters
    ----------
    lat : float, rad
        Latitude of the vehicle at rest.
    h : float, m
        Height above the ellipsoid.
    """
    from ..display import text_table
    ms = modes(lat, h)
    lines = [f"static error modes at latitude {math.degrees(lat):.4g} deg, h = {h:g} m "
             "(psi model, vertical channel fixed)"]
    headers = ["mode", "period from the eigenvalues of F", "period, closed form", "relative difference [-]",
               "textbook period"]
    rows = [[m.name, _fmt_period(m.period), _fmt_period(m.closed_period), f"{m.rel_error:.2e}",
             _fmt_period(m.textbook_period)] for m in ms]
    lines += text_table(headers, rows, indent="  ", width=16)
    lines.append("  periods in min or h, as marked; relative difference: eigenvalues against the closed form, "
                 "printed as computed")
    lines.append("  textbook: Schuler 2 pi sqrt(R/g) with R = sqrt(R_M R_N), Foucault 2 pi/(Omega sin L), "
                 "Earth 2 pi/Omega (sidereal day)")
    return "\n".join(lines) + "\n"


def _fmt_period(p: float) -> str:
    if math.isnan(p):
        return "-"
    if not math.isfinite(p):
        return "inf"
    if p >= 7200.0:
        return f"{p / 3600.0:.6f} h"
    return f"{p / 60.0:.6f} min"


# ------------------------------------------------------------ damped modes
def loop_modes(F: ArrayLike, tiny: float = 1e-9) -> list["Pole"]:
    """The modes of a navigation block ``F`` (n, n) as
    :class:`rinscov.linear.loops.Pole`: one per real eigenvalue and per
    complex pair (positive imaginary part), slowest first; eigenvalues with
    ``|lambda| < tiny`` (rad/s) are left out (the integrators of position
    and azimuth)."""
    from .loops import Pole
    ev = np.linalg.eigvals(np.asarray(F, dtype=float))
    keep = [lam for lam in ev if abs(lam) >= tiny and lam.imag >= -tiny * 1e-3]
    return sorted((Pole.of(complex(lam), tiny * 1e-3 / max(abs(lam), 1e-300)) for lam in keep),
                  key=lambda p: p.natural_frequency)


def damped_modes(scenario: "Scenario") -> list[tuple[str, list["Pole"]]]:
    """The modes of the scenario's navigation block at t = 0 for each
    horizontal damping mode its timeline uses (in order of first use):
    ``[(mode, [Pole, ...]), ...]`` (:func:`loop_modes`)."""
    from dataclasses import replace

    from ..damping import DampingPhase
    from .errormodel import ErrorModel
    seen: list[str] = []
    for m in scenario.navigation.modes:
        if m not in seen:
            seen.append(m)
    out = []
    for m in seen:
        sc = replace(scenario, navigation=replace(scenario.navigation, phases=(DampingPhase(0.0, m),)),
                     aiding=None)
        out.append((m, loop_modes(ErrorModel(sc).F_nav(0.0))))
    return out
