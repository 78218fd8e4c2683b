"""Fusion design (:func:`design_fusion`) by convex optimisation, and the
criteria of any set of fusion weights (:func:`fusion_criteria`).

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
"""
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, TypedDict, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import FloatArray
from ..fusion import Policy, Selector, WeightedPolicy
from ..imu import ImuErrors
from ..schemes import JointSchedule, SchemeError
from ..timeline import Timeline
from .solver import RESIDUAL_TOL, DesignError, H, _cvxpy, _project, _solve

FUSION_OBJECTIVES = ("noise", "ripple", "ripple_rms", "vertical")
WEIGHT_ZERO = 1e-10          # weights below this are set to zero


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
        """The printed design: the weights and the criteria of the design and
        the compared policies (headers with units; a bias residual below
        round-off of the cycle time printed as 0, :mod:`rinscov.display`)."""
        from ..display import round_value, text_table
        unit = {"noise": "rad^2/cycle" if self.sensor == "gyro" else "(m/s)^2/cycle",
                "ripple": "rad" if self.with_imus else "s/unit bias",
                "ripple_rms": "rad" if self.with_imus else "s/unit bias",
                "vertical": "rad/cycle" if self.sensor == "gyro" else "m/s/cycle"}
        if not self.with_imus:
            unit["noise"] = "s (unit sigmas)"
        n_imu = self.weights.shape[1]
        lines = [f"fusion design {self.policy.name!r} (objective: {self.objective}, {self.sensor} data)",
                 "  weights per elementary interval of the cycle:"]
        rows = [[f"[{a:g}, {b:g})"] + [f"{x:.6f}" for x in w] for a, b, w in self.policy.pieces]
        lines += text_table(["interval [s]"] + [f"weight of IMU {k + 1} [-]" for k in range(n_imu)], rows,
                            indent="    ", width=12)
        names = ["design"] + list(self.comparison)
        crit = [self.criteria] + list(self.comparison.values())
        period = float(self.edges[-1] - self.edges[0])
        rows = []
        for c in FUSION_OBJECTIVES + ("residual",):
            vals = [r.get(c) for r in crit]
            if all(v is None for v in vals):
                continue
            u = unit.get(c, "s/unit bias")
            if c == "residual":         # the largest horizontal bias integral, s per unit bias: scale the cycle
                vals = [None if v is None else round_value(cast(float, v), period) for v in vals]
            rows.append([c, u] + [f"{v:.6g}" if v is not None else "-" for v in vals])
        lines.append("  criteria:")
        lines += text_table(["criterion", "unit"] + names, rows, left=2, indent="    ", width=14)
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
