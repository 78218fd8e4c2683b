"""The position criterion: the horizontal position error of the fused
navigation propagated by the linear model (:func:`position_error`), and the
fusion weights that minimise it (:func:`design_fusion_position`).
"""
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from ..checks import FloatArray
from ..fusion import Policy, Selector, WeightedPolicy
from ..imu import ImuErrors
from ..schemes import FusionTable, JointSchedule, SchemeError
from .fusion import _clean_weights, _fusion_arrays, _merge_pieces, design_fusion, intervals
from .solver import DesignError, _cvxpy, _solve


def _propagate_policy(schedule: JointSchedule, imus: Iterable[ImuErrors], policy: FusionTable | WeightedPolicy,
                      at: float, latitude: float, scenario_kw: Mapping[str, Any]) -> tuple[FloatArray, FloatArray]:
    from ..linear.propagate import propagate_scenario
    from ..scenario import Scenario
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
        """The printed design: the horizontal position error of the design
        and of the compared policies (headers with units)."""
        from ..display import text_table
        lines = [f"fusion weights minimising the {self.measure} horizontal position error at "
                 f"{self.at / 3600:g} h ({self.dimension} free direction(s) of the weights)"]
        lines += text_table(["policy", "deterministic horizontal position error [m]", "horizontal 1-sigma [m]"],
                            [[name, f"{d:.1f}", f"{s:.1f}"] for name, (d, s) in self.errors.items()],
                            indent="  ", width=16)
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
