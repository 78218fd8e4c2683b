"""Dwell design (:func:`design_dwells`) by convex optimisation.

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
"""
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TypeAlias, cast

import numpy as np
from numpy.typing import ArrayLike

from ..checks import FloatArray
from ..modulation import parse_claim
from ..schemes import Scheme, Stop
from ..timeline import Timeline
from .solver import RESIDUAL_TOL, DesignError, H, _cvxpy, _project, _solve

DEFAULT_NULL = ("gyro_bias_x@horizontal", "gyro_bias_y@horizontal")
DWELL_OBJECTIVES = ("cycle", "ripple")
_ClaimRow: TypeAlias = tuple[str, str, tuple[int, ...]]     # (claim, term, components)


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
        """The printed design (a bias residual below round-off of the cycle
        time printed as 0, :mod:`rinscov.display`)."""
        from ..display import round_value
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
            r = round_value(r, self.period) if "_bias_" in c else r      # a bias integral's scale: the cycle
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
        from ..modulation import term_integrals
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
    from ..modulation import term_integrals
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
