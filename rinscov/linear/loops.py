"""The damped horizontal (Schuler) loop of one channel, with python-control.

One horizontal channel with Earth rate neglected, in the phi form (tilt
``phi`` in rad, velocity error ``dv`` in m/s, position error ``dr`` in m),
the designs of :mod:`rinscov.damping`, ``w_s**2 = g / R``::

    s dv  = g phi + b - k1 (dv - r)          (k1 only in external damping)
    s phi = -v_t / R - eps
    s dr  = dv

with the inputs accelerometer bias ``b`` (m/s^2), gyro drift ``eps``
(rad/s) and reference (log) velocity error ``r`` (m/s), and ``v_t`` the
velocity fed to the transport rate:

* ``undamped``: ``v_t = dv``;
* ``internal``: ``v_t = H(s) dv``, ``H = (1 + s tau1) / (1 + s tau2)``
  (:meth:`rinscov.damping.InternalNetwork.design`);
* ``external``: ``v_t = dv - k2 (dv - r)``
  (:meth:`rinscov.damping.ExternalDamping.gains`).

The log enters only the external loop; in the other two modes the
transfer functions from ``r`` are zero.

Derivation (by hand)
--------------------
Solve the tilt equation for ``phi`` and put it into the velocity equation.

*Undamped.*  ``phi = -(dv / R + eps) / s``, so ``s dv = -w_s**2 dv / s - g
eps / s + b`` and ``(s**2 + w_s**2) dv = s b - g eps``.  With
``D_0 = s**2 + w_s**2``::

    dv  = [s b - g eps] / D_0
    phi = [-b / R - s eps] / D_0

(``phi = -(dv/R + eps)/s = -(s b - g eps)/(R s D_0) - eps/s = -(b/R)/D_0 +
eps (w_s**2 - D_0)/(s D_0) = -(b/R)/D_0 - s eps/D_0``.)

*Internal.*  ``phi = -(H dv / R + eps) / s`` gives ``(s**2 + w_s**2 H) dv
= s b - g eps``; multiplied by ``(1 + s tau2)``::

    D_i = tau2 s**3 + s**2 + w_s**2 tau1 s + w_s**2
    dv  = (1 + s tau2) [s b - g eps] / D_i
    phi = [-(1 + s tau1) b / R - s (1 + s tau2) eps] / D_i

(``phi`` from ``b``: ``-H dv/(R s) = -(1 + s tau1)/(R D_i)``; from ``eps``:
``(w_s**2 (1 + s tau1) - D_i) / (s D_i) = -(tau2 s**2 + s)/D_i``.)
``D_i`` is :meth:`rinscov.damping.InternalNetwork.polynomial`.

*External.*  ``phi = -(((1 - k2) dv + k2 r) / R + eps) / s`` gives, times
``s``, ``(s**2 + k1 s + (1 - k2) w_s**2) dv = s b - g eps + (k1 s - k2
w_s**2) r``::

    D_e = s**2 + k1 s + (1 - k2) w_s**2
    dv  = [s b - g eps + (k1 s - k2 w_s**2) r] / D_e
    phi = [-(1 - k2) b / R - (s + k1) eps - (k2 s + k1) r / R] / D_e

(``phi`` from ``eps``: ``((1 - k2) w_s**2 - D_e)/(s D_e) = -(s + k1)/D_e``;
from ``r``: ``-[(1 - k2)(k1 s - k2 w_s**2) + k2 D_e] / (R s D_e)``, whose
numerator is ``k2 s**2 + k1 s``.)  ``D_e`` is
:meth:`rinscov.damping.ExternalDamping.polynomial`.  The undamped loop is the
external one with ``k1 = k2 = 0`` and the internal one with ``tau1 = tau2``.

In every mode ``dr = dv / s`` (the position integrates the raw velocity).

Steady state (final-value theorem, ``s -> 0``)
----------------------------------------------
* accelerometer bias ``b``: ``phi -> -b / g``, ``dv -> 0``, ``dr -> b /
  ((1 - k2) w_s**2)`` (``R b / g`` undamped and internal);
* gyro drift ``eps``: ``dv -> -R eps / (1 - k2)`` (``-R eps`` undamped and
  internal), so ``dr`` grows at that rate; ``phi -> -k1 eps / ((1 - k2)
  w_s**2)`` (external), 0 otherwise;
* reference error ``r`` (external): ``dv -> -k2 / (1 - k2) r``, ``phi -> -k1
  r / ((1 - k2) g)``; ``dr`` grows at ``-k2 / (1 - k2) r``, or, for ``k2 =
  0``, settles at ``k1 r / w_s**2``.

For the undamped loop these are the means of the undamped Schuler
oscillation (its poles lie on the imaginary axis).

Block interconnection (python-control)
--------------------------------------
:func:`interconnection` builds the same loop from blocks, independently of
the formulas above: integrators for ``dv``, ``phi`` (and ``dr``), the static
sums of the specific-force error ``g phi + b - k1 D`` and of the tilt rate
``-v_t / R - eps``, the log difference ``D = dv - r``, and the transport-rate
velocity ``v_t`` (for internal damping the network as mechanised,
``dz/dt = (dv - z) / tau2``, ``v_t = (tau1/tau2) dv + (1 - tau1/tau2) z``),
joined by signal name with ``control.interconnect``.  The tests compare the
two at several frequencies.  The states are scaled to one size (all m/s):
``dv``, ``sqrt(g R) phi`` and ``w_s dr``, so that the undamped loop matrix is
``[[0, w_s], [-w_s, 0]]`` rather than ``[[0, g], [-1/R, 0]]``, whose entries
differ by ``g R ~ 6e7`` and whose matrix exponential (time responses) would
lose that factor in relative accuracy.
"""
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..checks import FloatArray
from ..damping import HORIZONTAL_MODES, DampingError, Navigation

if TYPE_CHECKING:
    import control

INPUTS = ("accel_bias", "gyro_drift", "reference")
"""Inputs of the channel: accelerometer bias (m/s^2), gyro drift (rad/s),
reference (log) velocity error (m/s)."""
OUTPUTS = ("velocity", "tilt", "position")
"""Outputs of the channel: velocity error (m/s), tilt (rad), position error (m)."""
INPUT_UNITS = {"accel_bias": "m/s^2", "gyro_drift": "rad/s", "reference": "m/s"}
OUTPUT_UNITS = {"velocity": "m/s", "tilt": "rad", "position": "m"}
_SIGNAL = {"velocity": "dv", "tilt": "phi", "position": "dr"}

Poly = tuple[float, ...]


class LoopError(DampingError):
    """A loop request that cannot be honoured (an unknown mode, input or output)."""


def _mode(mode: str) -> str:
    if mode not in HORIZONTAL_MODES:
        raise LoopError(f"horizontal mode must be one of {', '.join(HORIZONTAL_MODES)}, got {mode!r}",
                        key="mode")
    return mode


def _check_place(omega_s: float, g: float) -> None:
    for k, v in (("omega_s", omega_s), ("g", g)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not v > 0:
            raise LoopError(f"{k} must be a positive number, got {v!r}", key=k)


def loop_parameters(mode: str, navigation: Navigation, omega_s: float, g: float) -> dict[str, float]:
    """The constants of one loop.

    Parameters
    ----------
    mode : str, one of :data:`rinscov.damping.HORIZONTAL_MODES`
    navigation : Navigation, whose ``internal`` / ``external`` design is used
    omega_s : float, Schuler frequency ``sqrt(g / R)``, rad/s
    g : float, gravity, m/s^2

    Returns
    -------
    dict with ``g`` (m/s^2), ``R`` (m), ``omega_s`` (rad/s) and, internal,
    ``tau1``, ``tau2`` (s) and the design's ``natural_frequency`` (rad/s),
    ``real_pole`` (1/s) and ``damping``; external ``k1`` (1/s), ``k2`` and
    ``damping``, ``natural_frequency`` (rad/s).
    """
    _mode(mode)
    _check_place(omega_s, g)
    out = {"g": float(g), "R": float(g) / omega_s**2, "omega_s": float(omega_s)}
    if mode == "internal":
        d = navigation.internal.design(omega_s)
        out.update(tau1=d["lead_time"], tau2=d["lag_time"], natural_frequency=d["natural_frequency"],
                   real_pole=d["real_pole"], damping=d["damping"])
    elif mode == "external":
        k1, k2 = navigation.external.gains(omega_s)
        out.update(k1=k1, k2=k2, damping=navigation.external.damping,
                   natural_frequency=omega_s * math.sqrt(1.0 - k2))
    return out


def _cancel_s(num: Poly, den: Poly) -> tuple[Poly, Poly]:
    """Cancel the factors ``s`` common to ``num`` and ``den`` (exact zero
    trailing coefficients, as the formulas produce them)."""
    n, d = list(num), list(den)
    while len(n) > 1 and len(d) > 1 and n[-1] == 0.0 and d[-1] == 0.0:
        n.pop()
        d.pop()
    return tuple(n), tuple(d)


def polynomials(mode: str, navigation: Navigation, omega_s: float,
                g: float) -> dict[tuple[str, str], tuple[Poly, Poly]]:
    """Numerator and denominator (highest power first) of every transfer
    function of the channel, from the hand derivation of the module
    docstring.

    Parameters
    ----------
    mode : str, one of :data:`rinscov.damping.HORIZONTAL_MODES`
    navigation : Navigation, the damping designs
    omega_s : float, Schuler frequency, rad/s
    g : float, gravity, m/s^2

    Returns
    -------
    dict ``(input, output) -> (num, den)`` over :data:`INPUTS` x
    :data:`OUTPUTS`; common factors ``s`` of the position functions are
    cancelled; a zero function is ``((0.0,), (1.0,))``.
    """
    p = loop_parameters(mode, navigation, omega_s, g)
    R, w2 = p["R"], omega_s**2
    zero: tuple[Poly, Poly] = ((0.0,), (1.0,))
    vel: dict[str, Poly]
    tilt: dict[str, Poly]
    if mode == "undamped":
        den: Poly = (1.0, 0.0, w2)
        vel = {"accel_bias": (1.0, 0.0), "gyro_drift": (-g,)}
        tilt = {"accel_bias": (-1.0 / R,), "gyro_drift": (-1.0, 0.0)}
    elif mode == "internal":
        t1, t2 = p["tau1"], p["tau2"]
        den = (t2, 1.0, w2 * t1, w2)
        vel = {"accel_bias": (t2, 1.0, 0.0), "gyro_drift": (-g * t2, -g)}
        tilt = {"accel_bias": (-t1 / R, -1.0 / R), "gyro_drift": (-t2, -1.0, 0.0)}
    else:
        k1, k2 = p["k1"], p["k2"]
        den = (1.0, k1, (1.0 - k2) * w2)
        vel = {"accel_bias": (1.0, 0.0), "gyro_drift": (-g,), "reference": (k1, -k2 * w2)}
        tilt = {"accel_bias": (-(1.0 - k2) / R,), "gyro_drift": (-1.0, -k1),
                "reference": (-k2 / R, -k1 / R)}
    out: dict[tuple[str, str], tuple[Poly, Poly]] = {}
    for i in INPUTS:
        if i not in vel:
            for o in OUTPUTS:
                out[i, o] = zero
            continue
        out[i, "velocity"] = (vel[i], den)
        out[i, "tilt"] = (tilt[i], den)
        out[i, "position"] = _cancel_s(vel[i], den + (0.0,))
    return out


def channel_tf(mode: str, navigation: Navigation, omega_s: float,
               g: float) -> dict[str, dict[str, "control.TransferFunction"]]:
    """The channel's transfer functions (hand derivation, module docstring).

    Parameters
    ----------
    mode : str, one of :data:`rinscov.damping.HORIZONTAL_MODES`
    navigation : Navigation, the damping designs
    omega_s : float, Schuler frequency, rad/s
    g : float, gravity, m/s^2

    Returns
    -------
    ``{input: {output: control.TransferFunction}}`` over :data:`INPUTS` and
    :data:`OUTPUTS` (units :data:`OUTPUT_UNITS` per :data:`INPUT_UNITS`).
    """
    import control
    polys = polynomials(mode, navigation, omega_s, g)
    return {i: {o: control.tf(list(polys[i, o][0]), list(polys[i, o][1])) for o in OUTPUTS} for i in INPUTS}


def _static(name: str, inputs: list[str], output: str, gains: list[float]) -> Any:
    import control
    return control.ss(np.zeros((0, 0)), np.zeros((0, len(inputs))), np.zeros((1, 0)), [gains],
                      inputs=inputs, outputs=[output], name=name)


def _integrator(name: str, inp: str, out: str, scale: float = 1.0) -> Any:
    """``out = inp / s`` with the state ``scale * out`` (see :func:`interconnection`)."""
    import control
    return control.ss([[0.0]], [[scale]], [[1.0 / scale]], [[0.0]], inputs=[inp], outputs=[out], name=name)


def interconnection(mode: str, navigation: Navigation, omega_s: float, g: float,
                    position: bool = True) -> "control.StateSpace":
    """The channel as a block interconnection (``control.interconnect``),
    built from the equations of the module docstring, not from its
    transfer functions.

    Parameters
    ----------
    mode : str, one of :data:`rinscov.damping.HORIZONTAL_MODES`
    navigation : Navigation, the damping designs
    omega_s : float, Schuler frequency, rad/s
    g : float, gravity, m/s^2
    position : bool, include the position integrator (False: the loop alone,
        whose poles are those of the characteristic polynomial)

    Returns
    -------
    A linear interconnected system with inputs ``accel_bias``,
    ``gyro_drift`` (and ``reference``, external only) and outputs
    ``velocity``, ``tilt`` (and ``position``).
    """
    import control
    p = loop_parameters(mode, navigation, omega_s, g)
    R = p["R"]
    blocks = [_integrator("velocity", "dv_rate", "dv"), _integrator("tilt", "phi_rate", "phi", g / omega_s),
              _static("torque", ["v_t", "gyro_drift"], "phi_rate", [-1.0 / R, -1.0])]
    inputs = ["accel_bias", "gyro_drift"]
    if mode == "external":
        k1, k2 = p["k1"], p["k2"]
        inputs.append("reference")
        blocks += [_static("log_difference", ["dv", "reference"], "D", [1.0, -1.0]),
                   _static("force", ["phi", "accel_bias", "D"], "dv_rate", [g, 1.0, -k1]),
                   _static("transport_velocity", ["dv", "D"], "v_t", [1.0, -k2])]
    else:
        blocks.append(_static("force", ["phi", "accel_bias"], "dv_rate", [g, 1.0]))
        if mode == "internal":
            t1, t2 = p["tau1"], p["tau2"]
            blocks.append(control.ss([[-1.0 / t2]], [[1.0 / t2]], [[1.0 - t1 / t2]], [[t1 / t2]],
                                     inputs=["dv"], outputs=["v_t"], states=["z"], name="network"))
        else:
            blocks.append(_static("transport_velocity", ["dv"], "v_t", [1.0]))
    outs = ["velocity", "tilt"]
    if position:
        blocks.append(_integrator("position", "dv", "dr", omega_s))
        outs.append("position")
    return control.interconnect(blocks, inplist=inputs, outlist=[_SIGNAL[o] for o in outs],
                                inputs=inputs, outputs=outs)


@dataclass(frozen=True)
class Pole:
    """One pole of the loop.

    ``value`` (rad/s, complex), ``damping`` (ratio ``-Re / |p|``),
    ``natural_frequency`` (``|p|``, rad/s), ``period`` (natural period
    ``2 pi / |p|``, s), ``oscillation_period`` (``2 pi / |Im p|``, s; inf for
    a real pole) and ``time_constant`` (``1 / |Re p|``, s; inf on the
    imaginary axis).
    """
    value: complex
    damping: float
    natural_frequency: float
    period: float
    oscillation_period: float
    time_constant: float

    @property
    def real(self) -> bool:
        """True for a real pole."""
        return self.value.imag == 0.0

    @classmethod
    def of(cls, p: complex, tiny: float = 1e-12) -> "Pole":
        """The pole ``p`` (rad/s) with its derived quantities; an imaginary
        part below ``tiny`` of ``|p|`` counts as zero (a real pole)."""
        w = abs(p)
        im = float(p.imag) if abs(p.imag) > tiny * max(w, 1e-300) else 0.0
        re = float(p.real)
        return cls(complex(re, im), -re / w + 0.0 if w > 0 else 0.0, float(w),
                   2.0 * math.pi / w if w > 0 else math.inf, 2.0 * math.pi / abs(im) if im else math.inf,
                   1.0 / abs(re) if re else math.inf)


def poles(mode: str, navigation: Navigation, omega_s: float, g: float) -> list[Pole]:
    """Poles of the loop (without the position integrator) with damping
    ratios and periods from ``control.damp`` of :func:`interconnection`.

    Parameters
    ----------
    mode : str, one of :data:`rinscov.damping.HORIZONTAL_MODES`
    navigation : Navigation, the damping designs
    omega_s : float, Schuler frequency, rad/s
    g : float, gravity, m/s^2

    Returns
    -------
    list of Pole, complex pairs first (positive imaginary part first), then
    real poles, each group by increasing natural frequency.
    """
    import control
    sys = interconnection(mode, navigation, omega_s, g, position=False)
    _, _, ps = control.damp(sys, doprint=False)
    out = [Pole.of(complex(pv)) for pv in np.asarray(ps, complex)]
    out.sort(key=lambda q: (q.real, q.natural_frequency, -q.value.imag))
    return out


@dataclass(frozen=True)
class Steady:
    """Steady-state response of one output to a unit step of one input.

    ``kind`` is ``"constant"`` (the output settles at ``value``, output unit
    per input unit) or ``"ramp"`` (it grows at ``value``, output unit per
    second per input unit).
    """
    kind: str
    value: float


def steady_state(mode: str, navigation: Navigation, omega_s: float,
                 g: float) -> dict[str, dict[str, Steady]]:
    """Steady-state responses to unit steps of every input (DC gains via
    ``control.dcgain``; for an output that grows, its ramp rate ``lim_{s->0}
    s G(s)``).  For the undamped loop these are the means of the Schuler
    oscillation.

    Parameters
    ----------
    mode : str, one of :data:`rinscov.damping.HORIZONTAL_MODES`
    navigation : Navigation, the damping designs
    omega_s : float, Schuler frequency, rad/s
    g : float, gravity, m/s^2

    Returns
    -------
    ``{input: {output: Steady}}`` over :data:`INPUTS` and :data:`OUTPUTS`.
    """
    import control
    polys = polynomials(mode, navigation, omega_s, g)
    out: dict[str, dict[str, Steady]] = {}
    for i in INPUTS:
        out[i] = {}
        for o in OUTPUTS:
            num, den = polys[i, o]
            if den[-1] == 0.0:          # an integrator left: the output grows
                if len(den) > 1 and den[-2] == 0.0:
                    raise LoopError(f"{o} grows faster than linearly after a step of {i}")
                rate = float(np.real(control.dcgain(control.tf(list(num), list(den[:-1])))))
                out[i][o] = Steady("ramp", rate + 0.0)
            else:
                out[i][o] = Steady("constant", float(np.real(control.dcgain(control.tf(list(num), list(den))))) + 0.0)
    return out


def _index(name: str, names: tuple[str, ...], what: str) -> None:
    if name not in names:
        raise LoopError(f"{what} must be one of {', '.join(names)}, got {name!r}", key=what)


def step_response(mode: str, navigation: Navigation, omega_s: float, g: float, input: str, output: str,
                  times: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Response of ``output`` to a unit step of ``input`` at ``t = 0`` from
    rest, by ``control.step_response`` of :func:`interconnection`.

    Parameters
    ----------
    mode : str, one of :data:`rinscov.damping.HORIZONTAL_MODES`
    navigation : Navigation, the damping designs
    omega_s : float, Schuler frequency, rad/s
    g : float, gravity, m/s^2
    input : str, one of :data:`INPUTS`
    output : str, one of :data:`OUTPUTS`
    times : array of s, increasing, evenly spaced, starting at 0

    Returns
    -------
    (time s, value) arrays; the value in the output unit per input unit
    (zero for the reference input outside external damping).
    """
    import control
    _index(input, INPUTS, "input")
    _index(output, OUTPUTS, "output")
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or len(t) < 2 or t[0] != 0.0 or not np.all(np.diff(t) > 0):
        raise LoopError("step response times must be an increasing array starting at 0 s", key="times")
    if input == "reference" and mode != "external":
        _mode(mode)
        return t, np.zeros_like(t)
    sys = interconnection(mode, navigation, omega_s, g)
    resp = control.step_response(sys, T=t, input=list(sys.input_labels).index(input),
                                 output=list(sys.output_labels).index(output))
    return np.asarray(resp.time, dtype=float), np.asarray(resp.outputs, dtype=float).reshape(-1)


def bode(mode: str, navigation: Navigation, omega_s: float, g: float, input: str, output: str,
         omega: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Frequency response of ``output`` to ``input`` (hand transfer function
    evaluated at ``s = i omega``).

    Parameters
    ----------
    mode : str, one of :data:`rinscov.damping.HORIZONTAL_MODES`
    navigation : Navigation, the damping designs
    omega_s : float, Schuler frequency, rad/s
    g : float, gravity, m/s^2
    input : str, one of :data:`INPUTS`
    output : str, one of :data:`OUTPUTS`
    omega : array of rad/s, positive

    Returns
    -------
    (frequency rad/s, magnitude in output unit per input unit, phase deg
    unwrapped along ``omega``)
    """
    _index(input, INPUTS, "input")
    _index(output, OUTPUTS, "output")
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    if not np.all(w > 0) or not np.all(np.isfinite(w)):
        raise LoopError("Bode frequencies must be positive and finite", key="omega")
    h = channel_tf(mode, navigation, omega_s, g)[input][output]
    G = np.asarray(h(1j * w), dtype=complex).reshape(-1)
    return w, np.abs(G), np.degrees(np.unwrap(np.angle(G)))
