"""Scheme and fusion design by convex optimisation (cvxpy).

Two design problems share one idea: at rest, the cycle integral of a
constant bias, ``int C_bp e_i dt`` (paper eqs. 13, 16, 17, 21, 22), is
*linear* in the unknowns, so "null the horizontal drift" is a set of linear
equalities, and the criteria below are convex.

Dwell design (:func:`design_dwells`)
    Unknowns: the stop durations of one scheme.  Inside a stop ``C_bp`` is
    constant and does not depend on any dwell, so a stop contributes
    ``d_k C_bp(stop k)`` to the bias integral; a rotation contributes a fixed
    matrix (:meth:`rinscov.timeline.Timeline.integral_C_bp`).  The same holds
    at rest for every other term of :mod:`rinscov.modulation` (scale factor,
    asymmetry, misalignment: the input inside a segment depends only on the
    segment's own angle), so any claim ``"term@components"`` is a linear
    equality in the dwells.  Criteria:

    ``cycle``   the cycle time, s (an LP);
    ``ripple``  the largest peak-to-peak excursion, over the two horizontal
                body components and the two horizontal bias axes, of the
                running bias integral ``int_0^t C_bp e_i ds`` within one cycle:
                the attitude-error oscillation a unit horizontal gyro bias
                causes, s per unit bias (multiply by the bias in rad/s to get
                rad).  Exact at stops, sampled at ``samples`` points inside
                each rotation; ties are broken by the cycle time.

    The classic 4-position scheme with ``Ts1 = 60 s`` gives ``Ts2 = Ts1 +
    2/omega = 98.197 s`` at 3 deg/s, the value the paper takes from its
    ref. 10.

Fusion design (:func:`design_fusion`)
    Unknowns: the weight of each IMU on each *elementary interval* of one
    cycle (between consecutive segment boundaries of all IMUs), with
    ``w >= 0``, ``sum_k w_k = 1``, ``w_k = 0`` while IMU k rotates.  Each
    IMU's horizontal bias integral ``sum_e w_ek int_e C_bp_k e_i dt`` (i = x,
    y; horizontal body components) must vanish.  The gyro and accelerometer
    bias integrals are the same integral of ``C_bp``, so one set of
    equalities covers both.  Criteria:

    ``noise``       variance accumulated over one cycle by the white noise of
                    the fused data, ``sum_e len_e sum_k w_ek^2 |sigma_k|^2``
                    (ARW summed over the three axes: rad^2; ``sensor =
                    "accel"``: VRW, (m/s)^2); unit sigmas without IMUs;
    ``ripple``      peak over time, IMU and horizontal bias axis of the norm
                    of the horizontal running bias integral of the fused data
                    about its cycle mean (``|bias| x s``: rad for gyros;
                    s per unit bias without IMUs);
    ``ripple_rms``  the same oscillation as an RMS over the cycle, root-sum-
                    square over IMUs and bias axes (exact for the piecewise-
                    linear running integral);
    ``vertical``    ``|int sum_k w_k (C_bp_k bias_k)_z dt|`` over one cycle:
                    the azimuth drift per cycle of the fused gyro data (rad),
                    given the IMUs' biases.

    LP criteria (``ripple``, ``vertical``) break ties by ``noise``.  The
    result is a :class:`rinscov.fusion.WeightedPolicy`, usable wherever a
    policy is.

Certificates: every result carries the constraint residuals evaluated
independently of the solver (closed-form integrals of the final, polished
solution) and, for fusion designs, the same criteria evaluated for the
comparison policies (``paper``, ``hold``).
"""
import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import ModuleType
from typing import Any, TypeAlias, TypedDict, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .checks import FloatArray
from .fusion import Policy, Selector, WeightedPolicy
from .imu import ImuErrors
from .modulation import parse_claim
from .schemes import FusionTable, JointSchedule, Scheme, SchemeError, Stop
from .timeline import Timeline

DEFAULT_NULL = ("gyro_bias_x@horizontal", "gyro_bias_y@horizontal")
DWELL_OBJECTIVES = ("cycle", "ripple")
FUSION_OBJECTIVES = ("noise", "ripple", "ripple_rms", "vertical")
RESIDUAL_TOL = 1e-9          # relative to the cycle time: accepted constraint residual
WEIGHT_ZERO = 1e-10          # weights below this are set to zero
H = (0, 1)                   # horizontal body components
_ClaimRow: TypeAlias = tuple[str, str, tuple[int, ...]]     # (claim, term, components)


class DesignError(SchemeError):
    """A design request that cannot be met; the message says what and why."""


def _cvxpy() -> ModuleType:
    import cvxpy as cp
    return cp


def _solve(prob: Any, solver: str | None = None) -> str:
    """Solve with ``solver`` or CLARABEL then SCS; return the solver's name."""
    cp = _cvxpy()
    order = [solver] if solver else ["CLARABEL", "SCS"]
    last = None
    for name in order:
        try:
            with warnings.catch_warnings():
                # an inaccurate solution is polished and certified by the caller
                warnings.filterwarnings("ignore", message="Solution may be inaccurate")
                if name == "CLARABEL":
                    prob.solve(solver=name, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10,
                               max_iter=500)
                else:
                    prob.solve(solver=name)
            if prob.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE, cp.INFEASIBLE, cp.UNBOUNDED,
                               cp.INFEASIBLE_INACCURATE):
                return name
        except cp.error.SolverError as exc:
            last = exc
    raise DesignError(f"no convex solver could solve the design problem ({last})")


def _project(x: FloatArray, A: FloatArray, b: FloatArray, free_mask: NDArray[np.bool_]) -> FloatArray:
    """Minimum-norm correction of ``x`` on the entries ``free_mask`` so that
    ``A x = b`` holds to round-off (solver output is accurate to ~1e-9)."""
    if A.size == 0 or not np.any(free_mask):
        return x
    r = A @ x - b
    Af = A[:, free_mask]
    dx, *_ = np.linalg.lstsq(Af, r, rcond=None)
    y = x.copy()
    y[free_mask] -= dx
    return y


# ===================================================================== dwells
@dataclass(frozen=True)
class DwellDesign:
    """Result of :func:`design_dwells`.

    Attributes
    ----------
    scheme : Scheme, all dwells resolved.
    dwells : dict name -> s, the designed dwells.
    objective : str, the criterion minimised.
    value : float, its value (s for both criteria).
    period : float, cycle time, s.
    ripple : float, the ``ripple`` criterion of the design, s per unit bias.
    residuals : dict claim -> largest absolute cycle integral left (s for a
        bias, rad or m/s per unit error otherwise), from
        :func:`rinscov.modulation.term_integrals` on the designed scheme.
    min_dwell, max_dwell : float, bounds used, s.
    solver : str
    """
    scheme: Scheme
    dwells: dict[str, float]
    objective: str
    value: float
    period: float
    ripple: float
    residuals: dict[str, float]
    min_dwell: float
    max_dwell: float
    solver: str

    def to_text(self) -> str:
        lines = [f"dwell design for scheme {self.scheme.name!r} (objective: {self.objective})"]
        for k, v in self.dwells.items():
            lines.append(f"  {k:<12s} = {v:.9g} s")
        lines.append(f"  cycle time   = {self.period:.9g} s")
        lines.append(f"  ripple       = {self.ripple:.6g} s per unit horizontal bias "
                     "(peak-to-peak of the running bias integral)")
        hi = "inf" if math.isinf(self.max_dwell) else f"{self.max_dwell:g} s"
        lines.append(f"  dwell bounds = [{self.min_dwell:g} s, {hi}]")
        for c, r in self.residuals.items():
            unit = "s" if "_bias_" in c else "per unit error"
            lines.append(f"  residual {c}: {r:.3g} {unit}")
        lines.append(f"  solver: {self.solver}")
        return "\n".join(lines)


def _dwell_groups(scheme: Scheme, free: str | Iterable[str] | None) -> list[tuple[str, list[int]]]:
    """Free dwell groups ``[(name, [segment indices])]`` and the fixed stops."""
    stops = [k for k, s in enumerate(scheme.segments) if isinstance(s, Stop)]
    if not stops:
        raise DesignError(f"scheme {scheme.name!r} has no stops: there are no dwells to design")
    if free is None:
        names = list(scheme.symbols)
        if not names:
            raise DesignError(f"scheme {scheme.name!r} has no dwells left to derive; "
                              "pass free='all' or the symbols to free")
    elif free == "all":
        names = None
    else:
        names = [free] if isinstance(free, str) else list(free)
        known = cast(set[str], {cast(Stop, scheme.segments[k]).symbol for k in stops} - {None})
        bad = [n for n in names if n not in known]
        if bad:
            raise DesignError(f"scheme {scheme.name!r} has no stop symbol(s) {bad}; "
                              f"its symbols are {sorted(known) or 'none'}")
    groups: dict[str, list[int]] = {}
    for k in stops:
        s = cast(Stop, scheme.segments[k])
        if names is None:
            key = s.symbol or f"{s.label or 'stop'}#{k + 1}"
        elif s.symbol in names:
            key = s.symbol
        else:
            if math.isnan(s.duration):
                raise DesignError(f"stop {k + 1} ({s.label!r}) has no duration and is not free")
            continue
        groups.setdefault(key, []).append(k)
    return list(groups.items())


def _claim_rows(null: Iterable[str]) -> list[_ClaimRow]:
    """``[(claim, term, components)]`` of the claims to null."""
    rows = []
    for claim in null:
        try:
            term, comps = parse_claim(claim)
        except ValueError as exc:
            raise DesignError(str(exc)) from None
        rows.append((claim, term, comps))
    return rows


class _DwellModel:
    """Affine maps from the free dwells to the cycle integrals of the claimed
    terms and to the running horizontal bias integrals.

    At rest with a constant attitude every term's integrand inside a segment
    depends only on the segment's own angle, not on when the segment starts:
    a rotation contributes a fixed vector, a stop its dwell times a constant
    rate (:func:`rinscov.modulation.term_integrals` per segment).
    """

    def __init__(self, scheme: Scheme, groups: Sequence[tuple[str, Sequence[int]]], samples: int,
                 terms: Iterable[str] = (), lat: float = 0.0, C_nb: ArrayLike | None = None,
                 mode: str = "rest") -> None:
        from .modulation import term_integrals
        self.scheme = scheme
        self.groups = groups
        G = len(groups)
        member = {k: g for g, (_, ks) in enumerate(groups) for k in ks}
        unit = scheme.with_dwells({s: 1.0 for s in scheme.symbols})
        tl = Timeline(unit)
        segs = scheme.segments
        K = len(segs)
        terms = tuple(dict.fromkeys(terms))
        # per term: fixed part (3,) and per-dwell part (G, 3); their magnitude for tolerances
        self.fixed = {t: np.zeros(3) for t in terms}
        self.coef = {t: np.zeros((G, 3)) for t in terms}
        self.size = {t: 0.0 for t in terms}
        self.period_fixed = 0.0
        self.period_coef = np.zeros(G)
        run_a, run_B = np.zeros((3, 3)), np.zeros((G, 3, 3))
        pts_a, pts_B = [run_a.copy()], [run_B.copy()]
        for k in range(K):
            a = tl.starts[k]
            dur = tl.durations[k]
            seg = term_integrals(tl, a, a + dur, lat, C_nb, mode, terms) if terms else {}
            if k in member:
                g = member[k]
                for t in terms:
                    self.coef[t][g] += seg[t] / dur
                    self.size[t] += float(np.max(np.abs(seg[t]))) / dur
                C = tl.integral_C_bp(a, a + dur) / dur
                self.period_coef[g] += 1.0
                run_B = run_B.copy()
                run_B[g] += C
                pts_a.append(run_a.copy())
                pts_B.append(run_B.copy())
                continue
            for t in terms:
                self.fixed[t] += seg[t]
                self.size[t] += float(np.max(np.abs(seg[t])))
            if isinstance(segs[k], Stop):
                run_a = run_a + tl.integral_C_bp(a, a + dur)
                self.period_fixed += dur
                pts_a.append(run_a.copy())
                pts_B.append(run_B.copy())
                continue
            for tau in np.linspace(0.0, dur, samples + 1)[1:]:
                pts_a.append(run_a + tl.integral_C_bp(a, a + tau))
                pts_B.append(run_B.copy())
            run_a = run_a + tl.integral_C_bp(a, a + dur)
            self.period_fixed += dur
        self.pts_a = np.array(pts_a)           # (P, 3, 3)
        self.pts_B = np.array(pts_B)           # (P, G, 3, 3)

    def equalities(self, rows: Iterable[_ClaimRow]) -> tuple[FloatArray, FloatArray, list[str]]:
        """``A d = b`` for the claimed components, and a label per row."""
        A, b, lab = [], [], []
        for claim, term, comps in rows:
            for c in comps:
                A.append(self.coef[term][:, c])
                b.append(-self.fixed[term][c])
                lab.append(claim)
        return np.array(A).reshape(len(b), len(self.groups)), np.array(b), lab

    def running(self, axis: int, comp: int) -> tuple[FloatArray, FloatArray]:
        """Running integral at the sample points: ``a + B d``, (P,), (P, G)."""
        return self.pts_a[:, comp, axis], self.pts_B[:, :, comp, axis]


def _dwell_ripple(model: _DwellModel, d: FloatArray) -> float:
    out = 0.0
    for axis in H:
        for comp in H:
            a, B = model.running(axis, comp)
            r = a + B @ d
            out = max(out, float(r.max() - r.min()))
    return out


def design_dwells(scheme: Scheme, null: Iterable[str] = DEFAULT_NULL, free: str | Iterable[str] | None = None,
                  objective: str = "cycle", min_dwell: float | None = None, max_dwell: float = math.inf,
                  max_period: float = math.inf, lat: float = math.radians(45.0), C_nb: ArrayLike | None = None,
                  mode: str = "rest", samples: int = 64, solver: str | None = None) -> DwellDesign:
    """Stop durations that null chosen cycle integrals and minimise a criterion.

    Parameters
    ----------
    scheme : Scheme
        Position sequence and rates; the stops to design are chosen by ``free``.
    null : sequence of str
        Claims to null over one cycle (``"gyro_bias_x@horizontal"``,
        ``"gyro_mis_xz@horizontal"``, ...; components are body axes; any term
        of :data:`rinscov.modulation.TERMS`, excited as ``mode`` says).
    free : None, "all", str or sequence of str
        ``None``: the scheme's underived (symbolic) dwells; ``"all"``: every
        stop (stops sharing a symbol share one dwell); names: those symbols,
        even if the file gives them a value.
    objective : {"cycle", "ripple"}
        See the module docstring.
    min_dwell : float or None
        Lower bound of every free dwell, s; ``None``: the shortest stop
        duration the scheme gives (free or fixed), or 1 s if it gives none.
    max_dwell, max_period : float
        Upper bounds, s.
    lat : float, rad
        Latitude of the vehicle at rest (input-dependent terms only).
    C_nb : (3, 3) or None
        Vehicle attitude (identity: level, heading north).
    mode : {"rest", "earth", "coupling"}
        Inputs of the input-dependent terms (:mod:`rinscov.modulation`).
    samples : int
        Sample points per rotation for the ``ripple`` criterion.
    solver : str or None
        cvxpy solver name (default CLARABEL, then SCS).

    Returns
    -------
    DwellDesign

    Raises
    ------
    DesignError (a SchemeError) naming the claims that cannot be nulled.
    """
    cp = _cvxpy()
    if objective not in DWELL_OBJECTIVES:
        raise DesignError(f"unknown dwell objective {objective!r}; choose one of {', '.join(DWELL_OBJECTIVES)}")
    groups = _dwell_groups(scheme, free)
    names = [g for g, _ in groups]
    given = [s.duration for s in scheme.segments if isinstance(s, Stop) and not math.isnan(s.duration)]
    if min_dwell is None:
        min_dwell = min(given) if given else 1.0
    if not (min_dwell > 0.0 and max_dwell >= min_dwell):
        raise DesignError(f"dwell bounds must satisfy 0 < min_dwell <= max_dwell, got "
                          f"[{min_dwell}, {max_dwell}] s")
    rows = _claim_rows(null)
    model = _DwellModel(scheme, groups, samples, [r[1] for r in rows], lat, C_nb, mode)
    A, b, lab = model.equalities(rows)
    G = len(names)
    d = cp.Variable(G)
    period = model.period_fixed + model.period_coef @ d
    cons = [d >= min_dwell]
    if math.isfinite(max_dwell):
        cons.append(d <= max_dwell)
    if math.isfinite(max_period):
        cons.append(period <= max_period)
    if len(b):
        cons.append(A @ d == b)
    if objective == "cycle":
        obj = period
    else:
        hi, lo = cp.Variable((2, 2)), cp.Variable((2, 2))
        peak = cp.Variable()
        for i, axis in enumerate(H):
            for j, comp in enumerate(H):
                a0, B = model.running(axis, comp)
                cons += [a0 + B @ d <= hi[i, j], a0 + B @ d >= lo[i, j], hi[i, j] - lo[i, j] <= peak]
        obj = peak
    prob = cp.Problem(cp.Minimize(obj), cons)
    used = _solve(prob, solver)
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise DesignError(_dwell_diagnosis(scheme, names, rows, model, min_dwell, max_dwell, max_period))
    if objective == "ripple":
        # ripple optima are rarely unique: among them take the shortest cycle
        best = float(prob.value)
        tie = cp.Problem(cp.Minimize(period), cons + [peak <= best * (1 + 1e-7) + 1e-9])
        _solve(tie, solver)
        if tie.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            prob = tie
    x = np.asarray(d.value, dtype=float)
    # polish: dwells on a bound stay there, the others absorb the residual
    span = max(1.0, float(np.max(np.abs(x))))
    on_bound = (np.abs(x - min_dwell) < 1e-7 * span) | (np.abs(x - max_dwell) < 1e-7 * span)
    x = np.where(np.abs(x - min_dwell) < 1e-7 * span, min_dwell, x)
    x = _project(x, A, b, ~on_bound) if len(b) else x
    values = dict(zip(names, (float(v) for v in x)))
    designed = _apply_dwells(scheme, groups, values)
    if np.any(x < min_dwell * (1 - 1e-9)) or np.any(x > max_dwell * (1 + 1e-9)):
        raise DesignError(f"dwell design of {scheme.name!r}: polished dwells {values} leave the bounds")
    from .modulation import term_integrals
    tl = Timeline(designed)
    total = term_integrals(tl, 0.0, tl.period, lat, C_nb, mode, [r[1] for r in rows]) if rows else {}
    residuals = {}
    for claim, term, comps in rows:
        residuals[claim] = float(max(abs(total[term][c]) for c in comps))
        scale = model.size[term] + float(np.max(np.abs(model.coef[term]), initial=0.0)) * float(np.sum(x))
        if residuals[claim] > RESIDUAL_TOL * max(scale, 1e-300):
            raise DesignError(f"dwell design of {scheme.name!r}: the solver's dwells leave a residual of "
                              f"{residuals[claim]:.3g} in {claim} (accepted {RESIDUAL_TOL * scale:.3g})")
    rip = _dwell_ripple(model, x)
    value = tl.period if objective == "cycle" else rip
    return DwellDesign(scheme=designed, dwells=values, objective=objective, value=float(value),
                       period=float(tl.period), ripple=float(rip), residuals=residuals,
                       min_dwell=float(min_dwell), max_dwell=float(max_dwell), solver=used)


def _apply_dwells(scheme: Scheme, groups: Iterable[tuple[str, Sequence[int]]], values: Mapping[str, float]) -> Scheme:
    segs = list(scheme.segments)
    for name, ks in groups:
        for k in ks:
            segs[k] = replace(cast(Stop, segs[k]), duration=float(values[name]))     # groups hold stops
    return replace(scheme, segments=tuple(segs))


def _dwell_diagnosis(scheme: Scheme, names: Sequence[str], rows: Sequence[_ClaimRow],
                     model: _DwellModel, lo: float, hi: float, max_period: float) -> str:
    """A message that says which claims cannot be nulled, and why."""
    cp = _cvxpy()
    bounds = f"dwells {', '.join(names)} in [{lo:g}, {'inf' if math.isinf(hi) else f'{hi:g}'}] s"
    if math.isfinite(max_period):
        bounds += f" and a cycle of at most {max_period:g} s"
    alone = []
    for row in rows:
        A, b, _ = model.equalities([row])
        x, *_ = np.linalg.lstsq(A, b, rcond=None)
        resid = float(np.max(np.abs(A @ x - b))) if len(b) else 0.0
        if resid > 1e-9 * max(1.0, float(np.max(np.abs(b)))):
            alone.append(f"{row[0]} (its cycle integral cannot be nulled by any dwells: "
                         f"{resid:.4g} {'s' if '_bias_' in row[1] else 'per unit error'} remain)")
            continue
        d = cp.Variable(len(names))
        cons = [A @ d == b, d >= lo]
        if math.isfinite(hi):
            cons.append(d <= hi)
        if math.isfinite(max_period):
            cons.append(model.period_fixed + model.period_coef @ d <= max_period)
        p = cp.Problem(cp.Minimize(0), cons)
        _solve(p)
        if p.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            alone.append(f"{row[0]} (nulling it needs dwells {np.round(x, 4).tolist()} s "
                         "by least squares, outside the bounds)")
    if alone:
        return (f"scheme {scheme.name!r}: with {bounds}, these cannot be nulled: " + "; ".join(alone))
    return (f"scheme {scheme.name!r}: with {bounds}, each of {', '.join(r[0] for r in rows)} can be "
            "nulled alone but not all together")


# ===================================================================== fusion
@dataclass(frozen=True)
class Intervals:
    """Elementary intervals of one joint cycle.

    Attributes
    ----------
    edges : (m + 1,) s, all segment boundaries of all IMUs in ``[0, T]``.
    lengths : (m,) s.
    stopped : (m, n_imu) bool.
    C : (m, n_imu, 3, 3) ``C_bp`` of each stopped IMU (zeros while moving).
    """
    edges: FloatArray
    lengths: FloatArray
    stopped: NDArray[np.bool_]
    C: FloatArray


def intervals(schedule: JointSchedule) -> Intervals:
    """:class:`Intervals` of ``schedule`` (exact boundaries)."""
    tls = [Timeline(s, lag) for s, lag in zip(schedule.schemes, schedule.lags)]
    T = schedule.period
    edges = np.unique(np.concatenate([[0.0, T]] + [tl.boundaries(0.0, T) for tl in tls]))
    mids = 0.5 * (edges[:-1] + edges[1:])
    stopped = np.stack([tl.is_stopped(mids) for tl in tls], axis=1)
    C = np.zeros((len(mids), len(tls), 3, 3))
    for k, tl in enumerate(tls):
        C[:, k] = np.where(stopped[:, k, None, None], tl.C_bp(mids), 0.0)
    for e in np.flatnonzero(~stopped.any(axis=1)):
        raise DesignError(f"schedule {schedule.name!r}: no IMU is stopped during "
                          f"[{edges[e]:.6g}, {edges[e + 1]:.6g}) s, so no weights can avoid rotating data")
    return Intervals(edges=edges, lengths=np.diff(edges), stopped=stopped, C=C)


def _sigma2(imus: Sequence[ImuErrors] | None, n: int, sensor: str) -> FloatArray:
    if imus is None:
        return np.ones(n)
    return np.array([float(np.sum(getattr(m, sensor).white ** 2)) for m in imus])


def _bias_scale(imus: Sequence[ImuErrors] | None, n: int, sensor: str) -> FloatArray:
    """|bias| per IMU and horizontal bias axis, (n, 2); ones without IMUs."""
    if imus is None:
        return np.ones((n, 2))
    return np.array([np.abs(getattr(m, sensor).bias[list(H)]) for m in imus])


def _fusion_arrays(iv: Intervals, imus: Sequence[ImuErrors] | None, sensor: str) -> FloatArray:
    """Per (IMU, bias axis, component): the vector a_e with
    ``int_e w C_bp e_i dt = w_e a_e``, shape (n, 2, 2, m)."""
    m, n = iv.stopped.shape
    a = np.zeros((n, 2, 2, m))
    for k in range(n):
        for i, axis in enumerate(H):
            for j, comp in enumerate(H):
                a[k, i, j] = iv.lengths * iv.C[:, k, comp, axis]
    return a


def _ripple_terms(a: FloatArray, W: FloatArray, lengths: FloatArray, T: float, scale: FloatArray) -> FloatArray:
    """Running integrals about their cycle mean at the edges, (n, 2, 2, m+1),
    for numeric weights ``W`` (m, n)."""
    n = a.shape[0]
    out = np.zeros(a.shape[:3] + (a.shape[3] + 1,))
    for k in range(n):
        inc = a[k] * W[:, k]                       # (2, 2, m)
        r = np.concatenate([np.zeros((2, 2, 1)), np.cumsum(inc, axis=-1)], axis=-1)
        mean = np.sum(lengths * 0.5 * (r[..., :-1] + r[..., 1:]), axis=-1, keepdims=True) / T
        out[k] = (r - mean) * scale[k][:, None, None]
    return out


class FusionCriteria(TypedDict):
    """The criteria of one set of fusion weights (:func:`fusion_criteria`;
    units in the module docstring); ``vertical`` is None without IMUs and
    ``residual`` is the largest |horizontal bias integral| per unit bias, s."""
    noise: float
    ripple: float
    ripple_rms: float
    vertical: float | None
    residual: float


def fusion_criteria(schedule: JointSchedule, weights: ArrayLike, imus: Sequence[ImuErrors] | None = None,
                    sensor: str = "gyro", iv: Intervals | None = None) -> FusionCriteria:
    """Every fusion criterion and the constraint residual of elementary-interval
    weights ``weights`` (m, n_imu), evaluated in numpy.

    Parameters
    ----------
    schedule : JointSchedule
    weights : (m, n_imu) array
        Weight of each IMU on each of the m elementary intervals.
    imus : sequence of ImuErrors or None
        One per IMU; None evaluates the criteria per unit error and skips
        ``vertical``.
    sensor : {"gyro", "accel"}
        Which triad's errors the criteria use.
    iv : Intervals, optional
        The elementary intervals of ``schedule`` (default :func:`intervals`),
        to reuse across calls.

    Returns
    -------
    dict with ``noise``, ``ripple``, ``ripple_rms``, ``vertical`` (see the
    module docstring; ``vertical`` is None without IMUs) and ``residual``
    (largest |horizontal bias integral| of any IMU per unit bias, s).
    """
    iv = intervals(schedule) if iv is None else iv
    W = np.asarray(weights, dtype=float)
    n = W.shape[1]
    T = float(iv.edges[-1])
    a = _fusion_arrays(iv, imus, sensor)
    s2 = _sigma2(imus, n, sensor)
    noise = float(np.sum(iv.lengths[:, None] * W**2 * s2[None, :]))
    d = _ripple_terms(a, W, iv.lengths, T, _bias_scale(imus, n, sensor))
    peak = float(np.max(np.linalg.norm(d, axis=2)))
    d0, d1 = d[..., :-1], d[..., 1:]
    ms = np.sum(iv.lengths / 3.0 * (d0**2 + d0 * d1 + d1**2)) / T
    vertical = None
    if imus is not None:
        bz = np.array([[(iv.C[e, k] @ getattr(imus[k], sensor).bias)[2] for k in range(n)]
                       for e in range(len(iv.lengths))])
        vertical = float(abs(np.sum(iv.lengths[:, None] * W * bz)))
    residual = float(np.max(np.abs(np.einsum("kijm,mk->kij", a, W))))
    return dict(noise=noise, ripple=peak, ripple_rms=float(math.sqrt(ms)), vertical=vertical,
                residual=residual)


def policy_weights(schedule: JointSchedule, policy: Policy, iv: Intervals | None = None) -> FloatArray:
    """Weights (m, n_imu) of a policy (name, FusionTable or WeightedPolicy) on
    the elementary intervals; the policy must be constant on each of them.

    Parameters
    ----------
    schedule : JointSchedule
    policy : str, FusionTable or WeightedPolicy
        As in :class:`rinscov.fusion.Selector`.
    iv : Intervals, optional
        The elementary intervals of ``schedule`` (default :func:`intervals`).
    """
    iv = intervals(schedule) if iv is None else iv
    sel = Selector(schedule, policy)
    extra = sel.boundaries(0.0, iv.edges[-1])
    inner = extra[(extra > 0) & (extra < iv.edges[-1])]
    if not np.all(np.min(np.abs(inner[:, None] - iv.edges[None, :]), axis=1) < 1e-9 * iv.edges[-1]):
        raise DesignError(f"policy {sel.policy_name!r} switches inside an elementary interval; "
                          "it cannot be compared on the interval grid")
    mids = 0.5 * (iv.edges[:-1] + iv.edges[1:])
    return sel.weights(mids)


@dataclass(frozen=True)
class FusionDesign:
    """Result of :func:`design_fusion`.

    Attributes
    ----------
    policy : WeightedPolicy, the optimal weights (usable by Selector).
    objective : str
    value : float, the criterion's value (units in the module docstring).
    criteria : dict, every criterion of the design.
    comparison : dict policy name -> criteria dict of that policy.
    edges : (m + 1,) s; weights : (m, n_imu).
    residual : float, largest |horizontal bias integral| left, s per unit bias.
    solver : str
    sensor : str
    with_imus : bool, whether IMU error values entered the criteria.
    """
    policy: WeightedPolicy
    objective: str
    value: float
    criteria: FusionCriteria
    comparison: dict[str, FusionCriteria]
    edges: FloatArray
    weights: FloatArray
    residual: float
    solver: str
    sensor: str = "gyro"
    with_imus: bool = False
    extra: dict[str, Any] = field(default_factory=dict)

    def to_text(self) -> str:
        unit = {"noise": "rad^2/cycle" if self.sensor == "gyro" else "(m/s)^2/cycle",
                "ripple": "rad" if self.with_imus else "s/unit bias",
                "ripple_rms": "rad" if self.with_imus else "s/unit bias",
                "vertical": "rad/cycle" if self.sensor == "gyro" else "m/s/cycle"}
        if not self.with_imus:
            unit["noise"] = "s (unit sigmas)"
        lines = [f"fusion design {self.policy.name!r} (objective: {self.objective}, {self.sensor} data)",
                 "  weights per elementary interval [s): " + ", ".join(
                     f"IMU {k + 1}" for k in range(self.weights.shape[1]))]
        for a, b, w in self.policy.pieces:
            lines.append(f"    [{a:7.6g}, {b:7.6g})  " + "  ".join(f"{x:.6f}" for x in w))
        names = ["design"] + list(self.comparison)
        rows = [self.criteria] + list(self.comparison.values())
        lines.append("  criteria:" + "".join(f"{n:>14s}" for n in names))
        for c in FUSION_OBJECTIVES + ("residual",):
            vals = [r.get(c) for r in rows]
            if all(v is None for v in vals):
                continue
            u = unit.get(c, "s/unit bias")
            lines.append(f"    {c:<11s}" + "".join(f"{v:14.6g}" if v is not None else f"{'-':>14s}"
                                                     for v in vals) + f"  {u}")
        lines.append(f"  solver: {self.solver}")
        return "\n".join(lines)


def design_fusion(schedule: JointSchedule, objective: str = "noise", imus: Sequence[ImuErrors] | None = None,
                  sensor: str = "gyro", compare: Iterable[Policy] = ("paper", "hold"), name: str | None = None,
                  solver: str | None = None) -> FusionDesign:
    """Optimal time-varying fusion weights for a joint schedule.

    Parameters
    ----------
    schedule : JointSchedule
    objective : {"noise", "ripple", "ripple_rms", "vertical"}
        See the module docstring.
    imus : sequence of ImuErrors or None
        One per IMU; their white-noise densities and biases enter the
        criteria (``vertical`` needs them).
    sensor : {"gyro", "accel"}
    compare : sequence of policies evaluated on the same criteria
        (policies the schedule cannot provide are skipped).
    name : str, name of the resulting policy (default ``"optimal-<objective>"``).
    solver : str or None

    Returns
    -------
    FusionDesign
    """
    cp = _cvxpy()
    if objective not in FUSION_OBJECTIVES:
        raise DesignError(f"unknown fusion objective {objective!r}; choose one of {', '.join(FUSION_OBJECTIVES)}")
    if sensor not in ("gyro", "accel"):
        raise DesignError(f"sensor must be 'gyro' or 'accel', got {sensor!r}")
    n = len(schedule.schemes)
    if imus is not None and len(imus) != n:
        raise DesignError(f"schedule {schedule.name!r} has {n} IMUs but {len(imus)} error sets were given")
    if objective == "vertical" and imus is None:
        raise DesignError("the vertical criterion needs the IMUs' biases: give one IMU error set per IMU")
    iv = intervals(schedule)
    m = len(iv.lengths)
    T = float(iv.edges[-1])
    a = _fusion_arrays(iv, imus, sensor)                 # (n, 2, 2, m)
    # the solver sees criteria of order one: rad^2 and rad are scaled away here and
    # restored by evaluating the final weights with fusion_criteria
    s2 = _sigma2(imus, n, sensor)
    s2 = s2 / (T * max(float(s2.max()), 1e-300))
    scale = _bias_scale(imus, n, sensor)
    scale = scale / (T * max(float(scale.max()), 1e-300))
    W = cp.Variable((m, n), nonneg=True)
    moving = (~iv.stopped).astype(float)
    cons = [cp.sum(W, axis=1) == 1, cp.multiply(moving, W) == 0]
    # equality rows on vec(W) (row-major), for the diagnosis and the polish
    A_rows, b_rows, lab = [], [], []
    for k in range(n):
        for i in range(2):
            for j in range(2):
                cons.append((a[k, i, j] / T) @ W[:, k] == 0)
                row = np.zeros((m, n))
                row[:, k] = a[k, i, j]
                A_rows.append(row.ravel())
                b_rows.append(0.0)
                lab.append(k)
    for e in range(m):
        row = np.zeros((m, n))
        row[e] = 1.0
        A_rows.append(row.ravel())
        b_rows.append(1.0)
        lab.append(-1)
    A_eq, b_eq = np.array(A_rows), np.array(b_rows)
    noise = cp.sum(cp.multiply(iv.lengths[:, None] * s2[None, :], cp.square(W)))
    # running integrals about the cycle mean, at the edges
    L = np.tril(np.ones((m + 1, m)), -1)                 # r[j] = sum_{e<j} inc[e]
    trap = np.zeros(m + 1)
    trap[:-1] += 0.5 * iv.lengths
    trap[1:] += 0.5 * iv.lengths
    Mdev = L - np.outer(np.ones(m + 1), trap @ L) / T    # d = r - mean(r)
    devs = {}
    for k in range(n):
        for i in range(2):
            devs[k, i] = [scale[k, i] * (Mdev @ cp.multiply(a[k, i, j], W[:, k])) for j in range(2)]
    if objective == "noise":
        obj = noise
    elif objective == "ripple":
        peak = cp.Variable()
        for (dx, dy) in devs.values():
            cons.append(cp.norm(cp.vstack([dx, dy]), 2, axis=0) <= peak)
        obj = peak
    elif objective == "ripple_rms":
        terms = []
        for ds in devs.values():
            for dj in ds:
                d0, d1 = dj[:-1], dj[1:]
                w6 = np.sqrt(iv.lengths / (6.0 * T))
                terms += [cp.multiply(w6, d0), cp.multiply(w6, d1), cp.multiply(w6, d0 + d1)]
        obj = cp.sum_squares(cp.hstack(terms))
    else:
        imus = cast(Sequence[ImuErrors], imus)          # checked above: vertical needs them
        bz = np.array([[(iv.C[e, k] @ getattr(imus[k], sensor).bias)[2] for k in range(n)] for e in range(m)])
        bz = bz / (T * max(float(np.max(np.abs(bz))), 1e-300))
        obj = cp.abs(cp.sum(cp.multiply(iv.lengths[:, None] * bz, W)))
    prob = cp.Problem(cp.Minimize(obj), cons)
    used = _solve(prob, solver)
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise DesignError(_fusion_diagnosis(schedule, iv, a))
    if objective in ("ripple", "vertical"):
        # an LP optimum is rarely unique: among the optimal weights take the quietest
        best = float(prob.value)
        tie = cp.Problem(cp.Minimize(noise), cons + [obj <= best + 1e-8])
        _solve(tie, solver)
        if tie.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            prob = tie
    Wv = _clean_weights(np.asarray(W.value, dtype=float), iv.stopped, A_eq, b_eq)
    pieces = _merge_pieces(iv.edges, Wv)
    pol = WeightedPolicy(name or f"optimal-{objective}", pieces)
    Selector(schedule, pol)                               # the shared validation
    crit = fusion_criteria(schedule, Wv, imus, sensor, iv)
    if crit["residual"] > RESIDUAL_TOL * T:
        raise DesignError(f"fusion design: the weights leave a horizontal bias integral of "
                          f"{crit['residual']:.3g} s (accepted {RESIDUAL_TOL * T:.3g} s)")
    comparison: dict[str, FusionCriteria] = {}
    for p in compare:
        try:
            Wp = policy_weights(schedule, p, iv)
        except SchemeError:
            continue
        comparison[p if isinstance(p, str) else p.name] = fusion_criteria(schedule, Wp, imus, sensor, iv)
    value = cast(Mapping[str, float], crit)[objective]      # a number: vertical has IMUs (checked above)
    return FusionDesign(policy=pol, objective=objective, value=float(value), criteria=crit,
                        comparison=comparison, edges=iv.edges, weights=Wv, residual=crit["residual"],
                        solver=used, sensor=sensor, with_imus=imus is not None)


def _clean_weights(W: FloatArray, stopped: NDArray[np.bool_], A_eq: FloatArray, b_eq: FloatArray) -> FloatArray:
    """Exact zeros for moving IMUs and negligible weights, then a minimum-norm
    projection onto the equalities on the remaining support."""
    W = np.where(stopped & (W > WEIGHT_ZERO), W, 0.0)
    x = _project(W.ravel(), A_eq, b_eq, W.ravel() > 0.0)
    W = np.clip(x.reshape(W.shape), 0.0, None)
    # exact unit sums (Selector checks them to 1e-12)
    W = W / W.sum(axis=1, keepdims=True)
    return W


def _merge_pieces(edges: FloatArray, W: FloatArray) -> tuple[tuple[float, float, tuple[float, ...]], ...]:
    pieces: list[tuple[float, float, FloatArray]] = []
    for e in range(len(edges) - 1):
        w = W[e]
        if pieces and np.all(np.abs(pieces[-1][2] - w) <= 1e-12):
            pieces[-1] = (pieces[-1][0], float(edges[e + 1]), pieces[-1][2])
        else:
            pieces.append((float(edges[e]), float(edges[e + 1]), w.copy()))
    return tuple((a, b, tuple(float(x) for x in w)) for a, b, w in pieces)


def _fusion_diagnosis(schedule: JointSchedule, iv: Intervals, a: FloatArray) -> str:
    """Which IMU's horizontal bias integral cannot be modulated to zero."""
    cp = _cvxpy()
    m, n = iv.stopped.shape
    bad = []
    for k in range(n):
        W = cp.Variable((m, n), nonneg=True)
        cons = [cp.sum(W, axis=1) == 1, cp.multiply((~iv.stopped).astype(float), W) == 0]
        cons += [a[k, i, j] @ W[:, k] == 0 for i in range(2) for j in range(2)]
        p = cp.Problem(cp.Minimize(0), cons)
        _solve(p)
        if p.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            bad.append(k)
    if bad:
        return (f"schedule {schedule.name!r}: no non-negative weights (summing to one, zero while "
                f"rotating) modulate the horizontal bias integral of IMU(s) "
                f"{', '.join(str(k + 1) for k in bad)} to zero over one cycle")
    return (f"schedule {schedule.name!r}: each IMU's horizontal bias integral can be nulled alone, "
            "but not all of them with one set of weights")


# ======================================================= position criterion
def _propagate_policy(schedule: JointSchedule, imus: Iterable[ImuErrors], policy: FusionTable | WeightedPolicy,
                      at: float, latitude: float, scenario_kw: Mapping[str, Any]) -> tuple[FloatArray, FloatArray]:
    from .linear.propagate import propagate_scenario
    from .scenario import Scenario
    sc = Scenario(name=f"{schedule.name}:{policy.name}", imus=tuple(imus), schedule=schedule, policy=policy,
                  latitude=float(latitude), duration=float(at), **scenario_kw)
    r = propagate_scenario(sc, times=np.array([float(at)]))
    y_var = cast(FloatArray, r.y_var)          # the covariance is propagated (the default)
    return r.y[-1, :2].copy(), y_var[-1, :2].copy()


def position_error(schedule: JointSchedule, imus: Iterable[ImuErrors], policy: Policy, at: float = 259200.0,
                   latitude: float = math.radians(45.0),
                   scenario_kw: Mapping[str, Any] | None = None) -> tuple[float, float]:
    """Horizontal position error of the fused navigation at time ``at`` (s)
    for a policy, from :func:`rinscov.linear.propagate.propagate_scenario` (static
    vehicle): ``(deterministic |dr_h|, sqrt(var_E + var_N))``, m.

    Parameters
    ----------
    schedule : JointSchedule
    imus : sequence of ImuErrors
        One per IMU of the schedule.
    policy : str, FusionTable or WeightedPolicy
        As in :class:`rinscov.fusion.Selector`.
    at : float, s
        Time at which the error is taken.
    latitude : float, rad
        Latitude of the vehicle at rest.
    scenario_kw : dict or None
        Further :class:`rinscov.scenario.Scenario` fields.
    """
    if isinstance(policy, str):
        sel = Selector(schedule, policy)
        policy = WeightedPolicy(policy, tuple((a, b, tuple(w)) for a, b, w in sel.pieces))
    y, v = _propagate_policy(schedule, imus, policy, at, latitude, scenario_kw or {})
    return float(np.hypot(*y)), float(math.sqrt(max(v.sum(), 0.0)))


@dataclass(frozen=True)
class PositionDesign:
    """Result of :func:`design_fusion_position`.

    Attributes
    ----------
    policy : WeightedPolicy
    measure : "deterministic" or "sigma"
    at : float, s
    value : float, m, the minimised error of the design (propagated, not predicted)
    predicted : float, m, the optimiser's prediction (must agree with ``value``)
    errors : dict policy name -> (deterministic, sigma) in m, the design included
    dimension : int, number of free directions of the weights
    """
    policy: WeightedPolicy
    measure: str
    at: float
    value: float
    predicted: float
    errors: dict[str, tuple[float, float]]
    dimension: int

    def to_text(self) -> str:
        lines = [f"fusion weights minimising the {self.measure} horizontal position error at "
                 f"{self.at / 3600:g} h ({self.dimension} free direction(s) of the weights)",
                 f"  {'policy':<32s} {'deterministic':>14s} {'1-sigma':>12s}"]
        for name, (d, s) in self.errors.items():
            lines.append(f"  {name:<32s} {d:11.1f} m  {s:9.1f} m")
        lines.append(f"  optimiser prediction {self.predicted:.3f} m, propagated {self.value:.3f} m")
        return "\n".join(lines)


def design_fusion_position(schedule: JointSchedule, imus: Sequence[ImuErrors], measure: str = "sigma",
                           at: float = 259200.0, latitude: float = math.radians(45.0),
                           compare: Iterable[Policy] = ("paper", "hold"), scenario_kw: Mapping[str, Any] | None = None,
                           solver: str | None = None) -> PositionDesign:
    """Fusion weights that minimise the horizontal position error at ``at``.

    The admissible weights (non-negative, summing to one, zero while
    rotating, each IMU's horizontal bias integral nulled) form a polytope
    ``W0 + N z``; the deterministic position error is affine in ``z`` and its
    variance quadratic (the sensor constants enter linearly, the white noise
    with the weight squared), both identified exactly from a few
    propagations of the shared linear model, then minimised by cvxpy (an
    SOCP or a QP).  The design is propagated once more as a certificate.

    Parameters
    ----------
    schedule : JointSchedule
    imus : sequence of ImuErrors (one per IMU)
    measure : {"sigma", "deterministic"}
        ``sigma``: ``sqrt(var_E + var_N)`` with the stated values as 1-sigma;
        ``deterministic``: ``|dr_h|`` for the stated values.
    at : float, s
    latitude : float, rad
    compare : policies also propagated for the table
    scenario_kw : dict of further :class:`rinscov.scenario.Scenario` fields
    solver : str or None
        cvxpy solver name; default CLARABEL, then SCS if it fails.

    Returns
    -------
    PositionDesign
    """
    from scipy.linalg import null_space
    cp = _cvxpy()
    if measure not in ("sigma", "deterministic"):
        raise DesignError(f"measure must be 'sigma' or 'deterministic', got {measure!r}")
    kw = scenario_kw or {}
    base = design_fusion(schedule, "noise", imus=imus, compare=())
    iv = intervals(schedule)
    m, n = iv.stopped.shape
    free = iv.stopped.ravel()
    a = _fusion_arrays(iv, imus, "gyro") / iv.edges[-1]
    rows = []
    for k in range(n):
        for i in range(2):
            for j in range(2):
                r = np.zeros((m, n))
                r[:, k] = a[k, i, j]
                rows.append(r.ravel()[free])
    for e in range(m):
        r = np.zeros((m, n))
        r[e] = 1.0
        rows.append(r.ravel()[free])
    Nsp = null_space(np.array(rows), rcond=1e-10)
    d = Nsp.shape[1]
    W0 = base.weights.ravel()[free]

    def policy_of(z: FloatArray, name: str = "trial") -> WeightedPolicy:
        w = np.zeros(m * n)
        w[free] = W0 + Nsp @ z
        W = _clean_weights(w.reshape(m, n), iv.stopped, np.zeros((0, m * n)), np.zeros(0))
        return WeightedPolicy(name, _merge_pieces(iv.edges, W))

    def evaluate(z: FloatArray) -> tuple[FloatArray, FloatArray]:
        return _propagate_policy(schedule, imus, policy_of(z), at, latitude, kw)

    y0, v0 = evaluate(np.zeros(d))
    if d:
        # largest step along each direction that keeps the weights non-negative
        steps = []
        for j in range(d):
            col = Nsp[:, j]
            lim = [W0[i] / abs(col[i]) for i in range(len(col)) if abs(col[i]) > 1e-12]
            steps.append(0.5 * min(lim + [1.0]))
        E = np.diag(steps)
        J = np.zeros((2, d))
        lin = np.zeros(d)
        Q = np.zeros((d, d))
        vp = {}
        for j in range(d):
            yp, vpp = evaluate(E[j])
            ym, vm = evaluate(-E[j])
            J[:, j] = (yp - ym) / (2 * steps[j])
            sp, sm = vpp.sum(), vm.sum()
            lin[j] = (sp - sm) / (2 * steps[j])
            Q[j, j] = (sp + sm - 2 * v0.sum()) / (2 * steps[j] ** 2)
            vp[j] = sp
        for i in range(d):
            for j in range(i + 1, d):
                _, vij = evaluate(E[i] + E[j])
                # var(z) = c + lin.z + z.Q.z (exact quadratic)
                Q[i, j] = Q[j, i] = (vij.sum() - v0.sum() - lin[i] * steps[i] - lin[j] * steps[j]
                                     - Q[i, i] * steps[i] ** 2 - Q[j, j] * steps[j] ** 2) / (2 * steps[i] * steps[j])
        ev, U = np.linalg.eigh(0.5 * (Q + Q.T))
        Qp = (U * np.clip(ev, 0.0, None)) @ U.T
        z = cp.Variable(d)
        cons = [W0 + Nsp @ z >= 0]
        if measure == "deterministic":
            obj = cp.norm(y0 + J @ z, 2)
        else:
            obj = v0.sum() + lin @ z + cp.quad_form(z, cp.psd_wrap(Qp))
        prob = cp.Problem(cp.Minimize(obj), cons)
        _solve(prob, solver)
        if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            raise DesignError(f"position design for {schedule.name!r} failed ({prob.status})")
        zs = np.asarray(z.value, dtype=float)
        pred = float(prob.value) if measure == "deterministic" else float(math.sqrt(max(prob.value, 0.0)))
    else:
        zs = np.zeros(0)
        pred = float(np.hypot(*y0)) if measure == "deterministic" else float(math.sqrt(v0.sum()))
    pol = policy_of(zs, f"optimal-position-{measure}")
    Selector(schedule, pol)
    det, sig = position_error(schedule, imus, pol, at, latitude, kw)
    errors = {pol.name: (det, sig)}
    for p in compare:
        try:
            errors[p if isinstance(p, str) else p.name] = position_error(schedule, imus, p, at, latitude, kw)
        except SchemeError:
            continue
    value = det if measure == "deterministic" else sig
    return PositionDesign(policy=pol, measure=measure, at=float(at), value=value, predicted=pred,
                          errors=errors, dimension=d)
