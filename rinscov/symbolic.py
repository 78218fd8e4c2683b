"""Symbolic modulation integrals in the paper's symbols (sympy).

For schemes made of constant-rate rotations (about any axis, fixed in p or
in b) and stops, the cycle integrals of the constant biases and of the
rotation coupling (paper eq. 15) are built exactly: every segment's
``C_bp = C0 R(u_p, theta)`` with exact rotation angles (rational multiples
of pi), and sympy integrates ``cos`` and ``sin`` of ``theta = +-omega t``
over the segment.  The numbers of a scheme become the paper's symbols:

* a rotation rate becomes ``omega`` (``omega_1``, ``omega_2``, ... when a
  scheme has several rates), so a rotation of angle ``phi`` lasts
  ``|phi| / omega``;
* a stop becomes its file symbol (``Ts1``) when it has one, else ``T_s``
  (``T_s1``, ``T_s2``, ... for several distinct unnamed dwells);
* error values are symbols named after paper eq. 3: gyro ``eps_x``,
  ``k11_plus``, ``k11_minus`` (half-difference), ``k12`` (sensor x, input
  y); accelerometer ``nabla_x``, ``a11_plus``, ``a11_minus``, ``a12``.

:func:`paper_equations` recomputes eqs. 12, 13, 16, 17, 18, 21 and 22 from
the scheme files in ``models/schemes`` and pairs each with the result the
paper prints.
"""
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import cast

import sympy as sp

from .fusion import Selector
from .modulation import TERMS, segment_chunks, term_info
from .schemes import JointSchedule, Rotate, Scheme, SchemeError, Stop, unit_axis

OMEGA = sp.Symbol("omega", positive=True)
T_S = sp.Symbol("T_s", positive=True)
TIME = sp.Symbol("t", nonnegative=True)
_AXIS = "xyz"


def error_symbol(term: str) -> sp.Symbol:
    """The paper's symbol of a term's error value (``gyro_asym_z`` ->
    ``k33_minus``, ``accel_mis_xy`` -> ``a12``, ``gyro_bias_x`` -> ``eps_x``)."""
    t = term_info(term)
    if t.kind == "bias":
        return sp.Symbol(("eps_" if t.sensor == "gyro" else "nabla_") + _AXIS[t.axis], real=True)
    p = "k" if t.sensor == "gyro" else "a"
    i = t.axis + 1
    if t.kind == "scale":
        return sp.Symbol(f"{p}{i}{i}_plus", real=True)
    if t.kind == "asym":
        return sp.Symbol(f"{p}{i}{i}_minus", real=True)
    return sp.Symbol(f"{p}{i}{cast(int, t.input) + 1}", real=True)   # a misalignment has an input axis


def bias_vector(sensor: str = "gyro") -> sp.Matrix:
    """``[eps_x, eps_y, eps_z]^T`` (or ``nabla``) as a sympy Matrix (3, 1).

    Parameters
    ----------
    sensor : {"gyro", "accel"}
        ``"gyro"`` gives the ``eps`` symbols (rad/s), ``"accel"`` the
        ``nabla`` symbols (m/s^2).
    """
    return sp.Matrix([error_symbol(f"{sensor}_bias_{a}") for a in _AXIS])


def _exact_angle(angle: float) -> sp.Expr:
    """Exact rational multiple of pi for ``angle`` (rad)."""
    fr = Fraction(angle / math.pi).limit_denominator(100000)
    if abs(float(fr) * math.pi - angle) > 1e-9 * max(1.0, abs(angle)):
        raise SchemeError(f"rotation angle {math.degrees(angle)!r} deg is not a simple fraction of 180 deg")
    return sp.Rational(fr.numerator, fr.denominator) * sp.pi


def _rotation(u: sp.Matrix, phi: sp.Expr) -> sp.Matrix:
    """Exact ``R(u, phi) = u u^T + cos phi (I - u u^T) + sin phi [u x]``."""
    P = u * u.T
    S = sp.Matrix([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return P + sp.cos(phi) * (sp.eye(3) - P) + sp.sin(phi) * S


def _split(u: sp.Matrix) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    P = u * u.T
    return P, sp.eye(3) - P, sp.Matrix([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])


@dataclass(frozen=True)
class SymbolicSegment:
    """One segment with exact kinematics.

    Attributes
    ----------
    index : int, position in the scheme
    kind : {"rotate", "stop"}
    label : str
    C0 : sympy Matrix (3, 3), ``C_bp`` at the segment start
    u_p : sympy Matrix (3, 1), rotation axis in p (zero for a stop)
    angle : sympy expr, signed angle, rad (0 for a stop)
    rate : sympy expr, rate magnitude (None for a stop)
    duration : sympy expr, s
    """
    index: int
    kind: str
    label: str
    C0: sp.Matrix
    u_p: sp.Matrix
    angle: sp.Expr
    rate: sp.Expr | None
    duration: sp.Expr


def _match(value: float, table: Mapping[float, sp.Expr]) -> sp.Expr | None:
    for key, expr in table.items():
        if abs(key - value) <= 1e-9 * max(1.0, abs(value)):
            return expr
    return None


def symbolize(scheme: Scheme, rates: Mapping[float, sp.Expr] | None = None,
              stops: Mapping[float, sp.Expr] | None = None) -> list[SymbolicSegment]:
    """Exact symbolic segments of a scheme.

    Parameters
    ----------
    scheme : Scheme
        Constant-rate rotations (``accel = inf``) and stops only.
    rates : dict float -> sympy expr, optional
        Rotation rate (rad/s) -> symbol; default as the module doc says.
    stops : dict float -> sympy expr, optional
        Stop duration (s) -> symbol or expression; used before the file
        symbols and the default ``T_s``.

    Returns
    -------
    list of :class:`SymbolicSegment`
    """
    if not isinstance(scheme, Scheme):
        raise TypeError(f"expected a Scheme, got {type(scheme).__name__}")
    rot = [s for s in scheme.segments if isinstance(s, Rotate)]
    s: Rotate | Stop
    for s in rot:
        if math.isfinite(s.accel):
            raise SchemeError(f"scheme {scheme.name!r}: symbolic integrals need constant-rate rotations; "
                              f"segment {s.label!r} accelerates at {s.accel} rad/s^2")
    rates = dict(rates or {})
    distinct: list[float] = []
    for s in rot:
        if _match(s.rate, rates) is None and all(abs(s.rate - r) > 1e-9 * r for r in distinct):
            distinct.append(s.rate)
    for i, r in enumerate(distinct):
        rates[r] = OMEGA if len(distinct) == 1 else sp.Symbol(f"omega_{i + 1}", positive=True)
    given = dict(stops or {})
    unnamed: list[float] = []
    for s in scheme.segments:
        if isinstance(s, Stop) and _match(s.duration, given) is None and not s.symbol:
            if all(abs(s.duration - d) > 1e-9 * d for d in unnamed):
                unnamed.append(s.duration)
    default = {d: (T_S if len(unnamed) == 1 else sp.Symbol(f"T_s{i + 1}", positive=True))
               for i, d in enumerate(unnamed)}
    out = []
    C = sp.eye(3)
    for k, s in enumerate(scheme.segments):
        if isinstance(s, Rotate):
            u = sp.Matrix(unit_axis(s.axis).astype(int).tolist())
            u_p = u if (s.frame or scheme.axes_frame) == "p" else C.T * u
            phi = _exact_angle(s.angle)
            w = _match(s.rate, rates)
            out.append(SymbolicSegment(k, "rotate", s.label, C, u_p, phi, w, sp.Abs(phi) / w))
            C = sp.simplify(C * _rotation(u_p, phi))
        else:
            d = _match(s.duration, given)
            if d is None:
                d = sp.Symbol(s.symbol, positive=True) if s.symbol else _match(s.duration, default)
            out.append(SymbolicSegment(k, "stop", s.label, C, sp.zeros(3, 1), sp.Integer(0), None, d))
    return out


def _rotation_integral(seg: SymbolicSegment) -> sp.Matrix:
    """``int_0^D R(u_p, sign * omega t) dt`` over a rotation segment, (3, 3)."""
    sg = sp.sign(seg.angle)
    D = seg.duration
    Ic = sp.integrate(sp.cos(sg * seg.rate * TIME), (TIME, 0, D))
    Is = sp.integrate(sp.sin(sg * seg.rate * TIME), (TIME, 0, D))
    P, Q, S = _split(seg.u_p)
    return P * D + Q * Ic + S * Is


def bias_matrix(segments: Iterable[SymbolicSegment], which: str = "all") -> sp.Matrix:
    """``int C_bp dt`` over the selected segments, (3, 3), s.

    Column ``i`` times the bias ``eps_i`` is the attitude error that bias
    leaves (paper eqs. 12-13, 16-17).

    Parameters
    ----------
    segments : list of SymbolicSegment (from :func:`symbolize`)
    which : {"all", "stops", "rotations"}
    """
    if which not in ("all", "stops", "rotations"):
        raise ValueError(f"which must be 'all', 'stops' or 'rotations', got {which!r}")
    M = sp.zeros(3, 3)
    for seg in segments:
        if seg.kind == "stop" and which != "rotations":
            M += seg.C0 * seg.duration
        elif seg.kind == "rotate" and which != "stops":
            M += seg.C0 * _rotation_integral(seg)
    return sp.simplify(M)


def _error_matrix(sensor: str, terms: Iterable[str], omega_p: sp.Matrix) -> sp.Matrix:
    """``dK + dA`` restricted to ``terms`` for a constant input ``omega_p``."""
    M = sp.zeros(3, 3)
    for term in terms:
        t = term_info(term)
        if t.sensor != sensor or t.kind == "bias":
            continue
        sym = error_symbol(term)
        if t.kind == "scale":
            M[t.axis, t.axis] += sym
        elif t.kind == "asym":
            M[t.axis, t.axis] += sym * sp.sign(omega_p[t.axis])
        else:
            M[t.axis, t.input] += sym
    return M


def coupling_vector(segments: Iterable[SymbolicSegment], terms: Iterable[str] | None = None) -> sp.Matrix:
    """``int C_bp (dK_g + dA_g) omega_bp_p dt`` over one cycle, (3, 1), rad
    (paper eq. 15 integrated, eq. 18 for the 6-position scheme).

    Parameters
    ----------
    segments : list of SymbolicSegment
        One cycle, from :func:`symbolize`; only rotations contribute.
    terms : sequence of str, optional
        Restricts ``dK + dA`` to these gyro terms (names from
        :data:`rinscov.modulation.TERMS`; default: all).
    """
    terms = TERMS if terms is None else tuple(terms)
    v = sp.zeros(3, 1)
    for seg in segments:
        if seg.kind != "rotate":
            continue
        omega_p = seg.u_p * sp.sign(seg.angle) * seg.rate
        v += seg.C0 * _rotation_integral(seg) * _error_matrix("gyro", terms, omega_p) * omega_p
    return sp.simplify(v)


def period(segments: Iterable[SymbolicSegment]) -> sp.Expr:
    """Cycle duration as a sympy expression, s.

    Parameters
    ----------
    segments : list of SymbolicSegment
        One cycle, from :func:`symbolize`.
    """
    return sp.simplify(sum((seg.duration for seg in segments), sp.Integer(0)))


def weighted_bias_matrix(selector: Selector, imu: int,
                         segments: Sequence[SymbolicSegment] | None = None) -> sp.Matrix:
    """``int C_bp dt`` over the data the fusion takes from IMU ``imu``
    (0-based) in one cycle, weight included, (3, 3), s (paper eqs. 21-22).

    Every weighted piece must lie in stops of that IMU (the selector checks
    it); a piece's duration is written as an exact fraction of its stop's
    symbol (30 s of a 60 s stop ``T_s`` -> ``T_s/2``).

    Parameters
    ----------
    selector : rinscov.fusion.Selector
        The joint schedule with its fusion policy.
    imu : int
        0-based IMU index into ``selector.timelines``.
    segments : list of SymbolicSegment, optional
        Symbolic segments of that IMU's scheme; default
        ``symbolize(selector.timelines[imu].scheme)``.
    """
    tl = selector.timelines[int(imu)]
    segs = symbolize(tl.scheme) if segments is None else segments
    M = sp.zeros(3, 3)
    for a, b, w in selector.pieces:
        wk = float(w[int(imu)])
        if wk <= 0.0:
            continue
        for n, k, ta, tb in segment_chunks(tl, a, b):
            seg, num = segs[k], tl.scheme.segments[k]
            if seg.kind != "stop":
                raise SchemeError(f"IMU {imu} is weighted while rotating (segment {num.label!r})")
            if n != 0 and not tl.closes:
                raise SchemeError("symbolic weighted integrals need a scheme that closes")
            frac = Fraction((tb - ta) / num.duration).limit_denominator(100000)
            wq = Fraction(wk).limit_denominator(100000)
            M += seg.C0 * seg.duration * sp.Rational(frac.numerator, frac.denominator) * \
                sp.Rational(wq.numerator, wq.denominator)
    return sp.simplify(M)


def symbolic_table(scheme: Scheme) -> dict[str, sp.Matrix]:
    """Cycle integrals of a scheme in the paper's symbols.

    Returns
    -------
    dict term -> sympy Matrix (3, 1), in :data:`~rinscov.modulation.TERMS`
    order: bias terms (gyro and accelerometer) give ``int C_bp dt e_i``
    times the bias symbol; the gyro scale-factor, asymmetry and
    misalignment terms give their rotation-coupling integral (eq. 15) times
    their symbol.  Accelerometer terms other than biases have no coupling
    part and are left out.
    """
    segs = symbolize(scheme)
    B = bias_matrix(segs)
    out = {}
    for term in TERMS:
        t = term_info(term)
        if t.kind == "bias":
            out[term] = sp.simplify(B[:, t.axis] * error_symbol(term))
        elif t.sensor == "gyro":
            out[term] = coupling_vector(segs, (term,))
    return out


def paper_equations(cont: Scheme, six: Scheme, joint: JointSchedule) -> list[tuple[int, str, sp.Matrix, sp.Matrix]]:
    """The paper's closed-form results recomputed from its schemes.

    Parameters
    ----------
    cont : Scheme
        Continuous rotation about z (``models/schemes/continuous.toml``).
    six : Scheme
        The 6-position scheme (``six_position.toml``).
    joint : JointSchedule
        The joint two-IMU schedule (``joint_six_position.toml``) with its
        ``paper`` fusion table.

    Returns
    -------
    list of (eq_number, description, computed, printed): ``computed`` the
    sympy Matrix (3, 1) rinscov derives, ``printed`` the paper's result.
    """
    eps = bias_vector("gyro")
    ex, ey, ez = eps
    w = OMEGA
    k33m = error_symbol("gyro_asym_z")

    cont_segs = symbolize(cont)
    # strapdown: the IMU held still for one turn of the continuous scheme
    strap = Scheme("strapdown", (Stop(cont.period, label="fixed"),))
    strap_segs = symbolize(strap, stops={cont.period: period(cont_segs)})
    six_segs = symbolize(six)
    sel = Selector(joint, "paper")
    out = [
        (12, "strapdown, one rotation period 2*pi/omega: bias attitude error",
         bias_matrix(strap_segs) * eps, sp.Matrix([ex, ey, ez]) * 2 * sp.pi / w),
        (13, "continuous rotation about z, one turn: bias attitude error",
         bias_matrix(cont_segs) * eps, sp.Matrix([0, 0, 2 * sp.pi * ez / w])),
        (16, "6-position scheme, the six stops: bias attitude error",
         bias_matrix(six_segs, "stops") * eps, sp.Matrix([0, 0, 6 * T_S * ez])),
        (17, "6-position scheme, the six rotations: bias attitude error",
         bias_matrix(six_segs, "rotations") * eps, sp.Matrix([0, 0, 4 * sp.pi * ez / w])),
        (18, "6-position scheme, rotation coupling of dK + dA (eq. 15) over a cycle",
         coupling_vector(six_segs), sp.Matrix([0, 0, 4 * sp.pi * k33m])),
    ]
    for eq, imu in ((21, 0), (22, 1)):
        segs = symbolize(joint.schemes[imu])
        out.append((eq, f"joint scheme, paper split: bias attitude error of IMU {imu + 1}",
                    sp.simplify(weighted_bias_matrix(sel, imu, segs) * eps),
                    sp.Matrix([0, 0, 5 * T_S * ez])))
    return [(eq, desc, sp.simplify(c), p) for eq, desc, c, p in out]
