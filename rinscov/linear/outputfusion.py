"""Output-level fusion of two independent RINS: the baseline of the paper's
refs. 14-17, against which sensor-level joint fusion is compared.

Each INS runs its own scheme (the members of a joint schedule, each with its
lag) on its own IMU and navigates alone; its errors follow the shared linear
model (:mod:`rinscov.linear.errormodel`, :mod:`rinscov.linear.propagate`).  Two ways of
fusing the two *outputs*:

``average``  the mean of the two position solutions: error ``(dr_1 + dr_2)/2``,
             covariance ``(P_1 + P_2) / 4`` (the two IMUs are independent);
``kalman``   a Kalman filter (filterpy) on the augmented state ``[x_1; x_2]``
             (both error models, sensor constants included) whose measurement
             is the difference of the two solutions, ``INS1 - INS2 = H_1 x_1 -
             H_2 x_2`` (position, optionally velocity and attitude), every
             ``interval`` seconds.  The fused position is INS 1 corrected by
             its estimated error (open loop: the INS are not reset).

What the difference can observe
-------------------------------
Only ``H_1 x_1 - H_2 x_2`` is measured.  A direction of the augmented state
that the dynamics map into ``H_1 x_1 = H_2 x_2`` forever is unobservable; for
two identical systems on identical schedules that is every *common-mode*
combination ``x_1 = x_2``, and the filter's fused position is then exactly
the average.  Different lags or schemes give the two IMUs' errors different
signatures in the difference and make some sensor constants separable; what
remains is reported as the posterior-to-prior sigma ratio per state and per
sum/difference pair, and as the dimension of the unobservable subspace of
the one-cycle system (normalised by the prior sigmas).

Sensor constants are treated as random constants with the stated values as
1-sigma (the covariance view of :func:`rinscov.linear.propagate.propagate_scenario`);
the deterministic columns propagate the stated values themselves through the
same filter gains (the filter sees the exact difference of the two errors).
"""
import math
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike

from ..checks import FloatArray
from ..earth import ARCSEC
from ..errors import RinscovError

if TYPE_CHECKING:
    from ..fusion import Policy
    from ..imu import ImuErrors
    from ..schemes import JointSchedule, Scheme
    from .budget import BudgetResult
    from .errormodel import ErrorModel

MEASURES = {"position": (0, 1), "position+velocity": (0, 1, 3, 4),
            "all": (0, 1, 3, 4, 6, 7, 8)}
DEFAULT_SIGMA = {0: 1.0, 1: 1.0, 3: 0.01, 4: 0.01, 6: 10 * ARCSEC, 7: 10 * ARCSEC, 8: 10 * ARCSEC}
"""Default 1-sigma noise of the difference measurement per output row: 1 m,
0.01 m/s (time tagging and lever arms; the solutions themselves are exact)
and 10 arcsec for attitude (the two mounts of a ship's hull flex by that
much and more)."""


KEY_TERMS = ("dr_E", "dr_N", "psi_U", "gyro_bias_x", "gyro_bias_y", "gyro_bias_z", "gyro_asym_z",
             "gyro_scale_z", "gyro_mis_xz", "gyro_mis_yz", "accel_bias_x", "accel_bias_y")
"""States whose observability :meth:`OutputFusionResult.to_text` lists: the
position, the azimuth, and the sensor constants of paper eqs. 13-18."""


class OutputFusionError(RinscovError):
    """An output-fusion request that cannot be honoured."""


def lagged_scheme(scheme: "Scheme", lag: float) -> "Scheme":
    """The scheme as seen from a clock that starts ``lag`` seconds before its
    cycle: the same segments, cyclically shifted so that time 0 is phase
    ``-lag``.  The shift must land on a segment boundary where the mount is at
    its start orientation (the scheme then starts there unchanged)."""
    from ..timeline import Timeline
    T = scheme.period
    ph = (-float(lag)) % T
    if ph == 0.0 or abs(ph - T) < 1e-9 * T:
        return scheme
    tl = Timeline(scheme)
    at_ph = np.flatnonzero(np.abs(tl.starts - ph) < 1e-9 * T)
    if len(at_ph) != 1 or np.max(np.abs(tl.C_bp(np.array([ph]))[0] - np.eye(3))) > 1e-12:
        raise OutputFusionError(f"a lag of {lag:g} s puts the start of {scheme.name!r} at phase {ph:g} s, "
                                "not at a segment boundary where the mount is at its start orientation")
    k = int(at_ph[0])
    segs = scheme.segments[k:] + scheme.segments[:k]
    return replace(scheme, name=f"{scheme.name}@lag{lag:g}s", segments=segs)


@dataclass
class _Ins:
    model: "ErrorModel"
    transitions: list[tuple[FloatArray, FloatArray]]   # (Phi, Q) per measurement interval of one cycle
    x0: FloatArray
    P0: FloatArray
    H: FloatArray              # (9, n) output map


def _build_ins(scheme: "Scheme", imu: "ImuErrors", latitude: float, interval: float, duration: float,
               scenario_kw: Mapping[str, Any]) -> _Ins:
    from ..scenario import Scenario
    from .errormodel import ErrorModel
    from .propagate import Propagator
    sc = Scenario(name=f"single {scheme.name}", imus=(imu,), scheme=scheme, latitude=float(latitude),
                  duration=float(duration), **scenario_kw)
    model = ErrorModel(sc)
    if not model.periodic:
        raise OutputFusionError("output fusion needs a static vehicle and closed schemes (periodic models)")
    prop = Propagator(model)
    T = model.period
    n_int = int(round(T / interval))
    if n_int < 1 or abs(n_int * interval - T) > 1e-9 * T:
        raise OutputFusionError(f"the measurement interval {interval:g} s must divide the cycle {T:g} s")
    trs = []
    for j in range(n_int):
        tr = prop.segment(j * interval, (j + 1) * interval)
        trs.append((tr.Phi, tr.Q[0] if tr.Q else np.zeros((model.n, model.n))))
    return _Ins(model, trs, model.initial_state(), np.diag(model.initial_sigma() ** 2), model.output_map(0.0))


def _block(a: FloatArray, b: FloatArray) -> FloatArray:
    n1, n2 = a.shape[0], b.shape[0]
    out = np.zeros((n1 + n2, n1 + n2))
    out[:n1, :n1] = a
    out[n1:, n1:] = b
    return out


@dataclass(frozen=True)
class OutputFusionResult:
    """Horizontal position errors over time of the output-level baselines.

    Attributes
    ----------
    time : (n,) s
    single : tuple of (det (n,), sigma (n,)) per INS, m
    average, kalman : (det (n,), sigma (n,)), m
    measure : str, what the filter measures
    interval : float, s
    ratios : dict name -> posterior/prior sigma at the last time, for every
        state of both INS (``ins1.<state>``) and every sum / difference pair
        (``sum.<state>``, ``diff.<state>``)
    unobservable : int, dimension of the unobservable subspace of the
        augmented one-cycle system
    n_states : int, augmented state dimension
    joint : dict policy -> (det (n,), sigma (n,)) of sensor-level joint fusion
    kalman_budget : dict source -> variance (m^2) of the filter's fused
        horizontal position at the last time: every sensor constant with a
        non-zero stated value (``imu1.gyro_bias_z``, ``imu2.…``),
        ``measurement`` (the difference measurement's noise) and ``noise``
        (the IMUs' white noise: the remainder)
    """
    time: FloatArray
    single: tuple[tuple[FloatArray, FloatArray], ...]
    average: tuple[FloatArray, FloatArray]
    kalman: tuple[FloatArray, FloatArray]
    measure: str
    interval: float
    ratios: dict[str, float]
    unobservable: int
    n_states: int
    joint: dict[str, tuple[FloatArray, FloatArray]] = field(default_factory=dict)
    kalman_budget: dict[str, float] = field(default_factory=dict)

    def to_text(self, nmi: bool = True) -> str:
        from ..earth import NMI
        u, f = ("nmi", 1.0 / NMI) if nmi else ("m", 1.0)
        rows = [(f"INS {k + 1} alone", s) for k, s in enumerate(self.single)]
        rows += [("output average", self.average), (f"output Kalman ({self.measure})", self.kalman)]
        rows += [(f"sensor-level joint, {p}", v) for p, v in self.joint.items()]
        head = "  " + f"{'horizontal position error':<36s}" + "".join(
            f"{t / 3600:>10.4g} h det {'':>2s}{'1-sigma':>9s}" for t in self.time)
        lines = [f"output-level vs sensor-level fusion ({u})", head]
        for name, (d, s) in rows:
            lines.append("  " + f"{name:<36s}" + "".join(f"{d[i] * f:>16.4f} {s[i] * f:>10.4f}"
                                                          for i in range(len(self.time))))
        lines.append(f"  Kalman filter: {self.n_states} augmented states, measurement INS1 - INS2 every "
                     f"{self.interval:g} s; unobservable subspace of the one-cycle system: "
                     f"{self.unobservable} dimensions")
        lines.append("  posterior/prior sigma at the last time (sum = common mode x1 + x2, diff = x1 - x2):")
        for key in KEY_TERMS:
            a, b = self.ratios.get("sum." + key), self.ratios.get("diff." + key)
            if a is not None and b is not None:
                lines.append(f"    {key:<16s} sum {a:5.3f}   diff {b:5.3f}")
        return "\n".join(lines)


def output_fusion(schedule: "JointSchedule", imus: Sequence["ImuErrors"], latitude: float = math.radians(45.0),
                  times: ArrayLike = (3600.0, 86400.0, 259200.0), interval: float = 60.0,
                  measure: str = "position", sigma: Mapping[int, float] | None = None,
                  joint_policies: Collection["Policy"] = ("paper",),
                  scenario_kw: Mapping[str, Any] | None = None) -> OutputFusionResult:
    """Two independent RINS fused at the output, against sensor-level fusion.

    Parameters
    ----------
    schedule : JointSchedule with two members; member k runs its scheme with
        its lag on ``imus[k]``, independently of the other.
    imus : (ImuErrors, ImuErrors)
    latitude : float, rad (vehicle at rest)
    times : output times, s (multiples of ``interval``)
    interval : float, s, measurement interval of the filter (divides the cycle)
    measure : one of :data:`MEASURES`
    sigma : dict output row -> 1-sigma of the difference measurement, or None
        (:data:`DEFAULT_SIGMA`)
    joint_policies : sensor-level joint fusion policies to propagate for the
        comparison (names or WeightedPolicy); empty to skip
    scenario_kw : further :class:`rinscov.scenario.Scenario` fields

    Returns
    -------
    OutputFusionResult
    """
    from filterpy.kalman import KalmanFilter
    if len(schedule.schemes) != 2 or len(imus) != 2:
        raise OutputFusionError("output fusion compares exactly two INS")
    if measure not in MEASURES:
        raise OutputFusionError(f"measure must be one of {', '.join(MEASURES)}, got {measure!r}")
    times = np.asarray(times, dtype=float)
    steps = np.round(times / interval).astype(int)
    if np.any(np.abs(steps * interval - times) > 1e-9 * np.maximum(times, 1.0)) or np.any(steps < 1):
        raise OutputFusionError(f"output times must be positive multiples of the interval {interval:g} s")
    kw = dict(scenario_kw or {})
    duration = float(times.max())
    ins = [_build_ins(lagged_scheme(s, lag), imu, latitude, interval, duration, kw)
           for s, lag, imu in zip(schedule.schemes, schedule.lags, imus)]
    n1, n2 = ins[0].model.n, ins[1].model.n
    n = n1 + n2
    rows = MEASURES[measure]
    sig = {**DEFAULT_SIGMA, **(sigma or {})}
    H = np.hstack([ins[0].H[list(rows)], -ins[1].H[list(rows)]])
    R = np.diag([sig[r] ** 2 for r in rows])
    Hp1 = np.hstack([ins[0].H[[0, 1]], np.zeros((2, n2))])
    Hp2 = np.hstack([np.zeros((2, n1)), ins[1].H[[0, 1]]])
    n_int = len(ins[0].transitions)
    if len(ins[1].transitions) != n_int:
        raise OutputFusionError("the two schemes must share one cycle")
    Phis = [_block(ins[0].transitions[j][0], ins[1].transitions[j][0]) for j in range(n_int)]
    Qs = [_block(ins[0].transitions[j][1], ins[1].transitions[j][1]) for j in range(n_int)]
    x_true = np.concatenate([ins[0].x0, ins[1].x0])
    P0 = _block(ins[0].P0, ins[1].P0)
    # prior (no update) run, also the scaling of the filter's states
    P_prior = P0.copy()
    prior_at = {}
    for s in range(1, steps.max() + 1):
        j = (s - 1) % n_int
        P_prior = Phis[j] @ P_prior @ Phis[j].T + Qs[j]
        if s in set(steps.tolist()):
            prior_at[s] = P_prior.copy()
    d = np.sqrt(np.maximum(np.diag(P_prior), 0.0))
    d = np.where(d > 0, d, 1.0)
    Di = 1.0 / d
    kf = KalmanFilter(dim_x=n, dim_z=len(rows))
    kf.x = np.zeros((n, 1))
    kf.P = P0 * np.outer(Di, Di)
    kf.R = R
    kf.H = H * d[None, :]
    Phis_s = [P * np.outer(Di, d) for P in Phis]
    Qs_s = [Q * np.outer(Di, Di) for Q in Qs]
    out_single: list[tuple[list[float], list[float]]] = [([], []) for _ in range(2)]
    out_avg: tuple[list[float], list[float]]
    out_kf: tuple[list[float], list[float]]
    out_avg, out_kf = ([], []), ([], [])
    want = {int(s): i for i, s in enumerate(steps)}
    post_P = None
    gains = []
    for s in range(1, steps.max() + 1):
        j = (s - 1) % n_int
        x_true = Phis[j] @ x_true
        kf.predict(F=Phis_s[j], Q=Qs_s[j])
        P_pred = kf.P
        kf.update((H @ x_true)[:, None])
        # posterior P- - K S K' (exact for filterpy's optimal gain), not filterpy's Joseph product,
        # whose rounding (eps |I - K H|^2 |P|, |I - K H| ~ 1e4 in these scaled states) reached
        # 1e-7 of the fused variance and changed with the BLAS
        P_post = P_pred - kf.K @ kf.S @ kf.K.T
        kf.P = 0.5 * (P_post + P_post.T)
        gains.append(kf.K.copy())
        if s in want:
            Pp = prior_at[s]
            e_hat = (kf.x[:, 0] * d)
            Pk = kf.P * np.outer(d, d)
            for k, Hp in enumerate((Hp1, Hp2)):
                out_single[k][0].append(float(np.hypot(*(Hp @ x_true))))
                out_single[k][1].append(float(math.sqrt(np.trace(Hp @ Pp @ Hp.T))))
            Ha = 0.5 * (Hp1 + Hp2)
            out_avg[0].append(float(np.hypot(*(Ha @ x_true))))
            out_avg[1].append(float(math.sqrt(np.trace(Ha @ Pp @ Ha.T))))
            out_kf[0].append(float(np.hypot(*(Hp1 @ (x_true - e_hat)))))
            out_kf[1].append(float(math.sqrt(max(np.trace(Hp1 @ Pk @ Hp1.T), 0.0))))
            post_P = Pk
    ratios = _ratios(ins, cast(FloatArray, post_P), prior_at[int(steps.max())])   # set at the last output time
    # initial-value sources of the filter's fused position error at the last time:
    # eps+ = (I - K H) Phi eps, so its row map back to t = 0 is built backwards
    Hs = kf.H
    r = Hp1 * d[None, :]
    meas = 0.0
    for s in range(steps.max(), 0, -1):
        j = (s - 1) % n_int
        rk = r @ gains[s - 1]
        meas += float(np.trace(rk @ R @ rk.T))
        r = (r - rk @ Hs) @ Phis_s[j]
    s0 = np.sqrt(np.maximum(np.diag(P0), 0.0)) / d
    names = [f"imu1.{x.split('.', 1)[1]}" if x.startswith("imu1.") else f"ins1.{x}" for x in ins[0].model.states]
    names += [f"imu2.{x.split('.', 1)[1]}" if x.startswith("imu1.") else f"ins2.{x}" for x in ins[1].model.states]
    kbud = {nm: float(np.sum((r[:, i] * s0[i]) ** 2)) for i, nm in enumerate(names) if s0[i] > 0}
    kbud["measurement"] = meas
    kbud["noise"] = max(float(out_kf[1][-1] ** 2 - sum(kbud.values())), 0.0)
    unobs = _unobservable(Phis, H, np.sqrt(np.maximum(np.diag(P0), 0.0)), d)
    joint = {}
    if joint_policies:
        from ..scenario import Scenario
        from .propagate import propagate_scenario
        for p in joint_policies:
            sc = Scenario(name=f"joint {schedule.name}", imus=tuple(imus), schedule=schedule, policy=p,
                          latitude=float(latitude), duration=duration, **kw)
            res = propagate_scenario(sc, times=times)
            # with the covariance propagated (the default) the sigma is there
            joint[p if isinstance(p, str) else p.name] = (res.horizontal, cast(FloatArray, res.horizontal_sigma))
    return OutputFusionResult(time=times, single=tuple((np.array(a), np.array(b)) for a, b in out_single),
                              average=(np.array(out_avg[0]), np.array(out_avg[1])),
                              kalman=(np.array(out_kf[0]), np.array(out_kf[1])), measure=measure,
                              interval=float(interval), ratios=ratios, unobservable=unobs, n_states=n,
                              joint=joint, kalman_budget=kbud)


def _ratios(ins: Sequence[_Ins], P_post: FloatArray, P_prior: FloatArray) -> dict[str, float]:
    """Posterior / prior sigma per state and per sum / difference pair."""
    names = list(ins[0].model.states)
    n1 = len(names)
    if list(ins[1].model.states) != names:
        raise OutputFusionError("the two INS must have the same state layout")
    out = {}
    for tag, off in (("ins1", 0), ("ins2", n1)):
        for i, nm in enumerate(names):
            pr = P_prior[off + i, off + i]
            if pr > 0:
                out[f"{tag}.{nm.replace('imu1.', '')}"] = math.sqrt(max(P_post[off + i, off + i], 0.0) / pr)
    for i, nm in enumerate(names):
        for tag, sgn in (("sum", 1.0), ("diff", -1.0)):
            v = np.zeros(2 * n1)
            v[i], v[n1 + i] = 1.0, sgn
            pr = cast(float, v @ P_prior @ v)              # quadratic forms: scalars
            if pr > 0:
                out[f"{tag}.{nm.replace('imu1.', '')}"] = math.sqrt(max(cast(float, v @ P_post @ v), 0.0) / pr)
    return out


def _unobservable(Phis: Sequence[FloatArray], H: FloatArray, s0: FloatArray, d: FloatArray) -> int:
    """Dimension of the unobservable subspace of the periodic pair (Phi_j, H)
    over the directions with prior uncertainty, states normalised by their
    prior sigmas (relative rank tolerance 1e-9)."""
    n = H.shape[1]
    keep = np.flatnonzero(s0 > 0)
    Sc = np.diag(d)
    blocks = []
    M = np.eye(n)
    for _c in range(3):
        for P in Phis:
            M = P @ M
            blocks.append(H @ M @ Sc)
    O = np.vstack(blocks)
    O = O / np.maximum(np.linalg.norm(O, axis=0, keepdims=True), 1e-300)
    O = O[:, keep]
    sv = np.linalg.svd(O, compute_uv=False)
    rank = int(np.sum(sv > 1e-9 * sv[0]))
    return int(len(keep) - rank)


# ================================================================ budgets
def source_type(name: str) -> str:
    """``imu2.gyro_scale_z`` -> ``gyro_scale``; ``imu1.arw`` -> ``arw``;
    ``imu1.gyro_mis_xz`` -> ``gyro_mis``; ``initial.psi_E`` -> ``initial``.

    Parameters
    ----------
    name : str
        A noise or error source name of a budget.
    """
    head, _, tail = name.partition(".")
    if head in ("initial", "ins1", "ins2"):
        return "initial"
    if not tail:
        return name
    parts = tail.split("_")
    if len(parts) >= 3 and set(parts[-1]) <= set("xyz"):
        return "_".join(parts[:-1])
    return tail


@dataclass(frozen=True)
class BudgetComparison:
    """1-sigma horizontal position contributions (variances, m^2) per source
    type at one time, for each way of using two IMUs.

    Attributes
    ----------
    at : float, s
    columns : tuple of str (``INS 1 alone``, ``INS 2 alone``, ``output
        average``, ``output Kalman``, ``joint <policy>``, ...)
    types : tuple of str
    var : (n_types, n_columns) m^2
    total : (n_columns,) m^2 (the full propagations' variances)
    det : (n_columns,) m, deterministic horizontal error with the stated values
    """
    at: float
    columns: tuple[str, ...]
    types: tuple[str, ...]
    var: FloatArray
    total: FloatArray
    det: FloatArray

    def to_text(self) -> str:
        from ..earth import NMI
        w = max(len(t) for t in self.types + ("total 1-sigma",)) + 2
        cw = [max(12, len(c) + 2) for c in self.columns]

        def row(label: str, vals: Iterable[float], fmt: str) -> str:
            return "  " + label.ljust(w) + "".join(format(v, f"{c}{fmt}") for v, c in zip(vals, cw))
        lines = [f"horizontal position error budget at {self.at / 3600:g} h, 1-sigma per source type "
                 "(m; the stated values as sigmas)",
                 "  " + "source".ljust(w) + "".join(c.rjust(n) for c, n in zip(self.columns, cw))]
        for i in np.argsort(-np.max(self.var, axis=1)):
            if np.max(self.var[i]) > 0:
                lines.append(row(self.types[i], np.sqrt(self.var[i]), ".1f"))
        lines.append(row("total 1-sigma", np.sqrt(self.total), ".1f"))
        lines.append(row("  (n mile)", np.sqrt(self.total) / NMI, ".3f"))
        lines.append(row("deterministic", self.det, ".1f"))
        return "\n".join(lines)


def budget_comparison(schedule: "JointSchedule", imus: Sequence["ImuErrors"], latitude: float = math.radians(45.0),
                      at: float = 259200.0, joint_policies: Collection["Policy"] = ("paper",), interval: float = 60.0,
                      measure: str = "position", sigma: Mapping[int, float] | None = None,
                      scenario_kw: Mapping[str, Any] | None = None) -> BudgetComparison:
    """Per-source-type budgets of the horizontal position error at ``at``:
    each INS alone, the output average, the output Kalman filter and
    sensor-level joint fusion (:func:`rinscov.linear.budget.budget_scenario` for the
    single and joint scenarios; the average's variances are the singles'
    over four; the filter's from its gain sequence, white noise lumped).

    Parameters
    ----------
    schedule, imus, latitude, interval, measure, sigma, joint_policies, scenario_kw : as in :func:`output_fusion`.
        ``schedule`` a two-member JointSchedule; ``imus`` one ImuErrors per
        member; ``latitude`` rad; ``interval`` s, the filter's measurement
        interval; ``measure`` one of :data:`MEASURES`; ``sigma`` dict output
        row -> 1-sigma of the difference measurement or None;
        ``joint_policies`` sensor-level fusion policies; ``scenario_kw``
        further Scenario fields.
    at : float, s
        Time at which the budgets are taken.

    Returns
    -------
    BudgetComparison
    """
    from ..scenario import Scenario
    from .budget import budget_scenario
    kw = dict(scenario_kw or {})
    res = output_fusion(schedule, imus, latitude, times=(at,), interval=interval, measure=measure,
                        sigma=sigma, joint_policies=(), scenario_kw=kw)
    cols: list[str] = []
    per: list[tuple[dict[str, float], float, float]] = []

    def horizontal(b: "BudgetResult",
                   rename: Callable[[str], str] | None = None) -> tuple[dict[str, float], float, float]:
        out: dict[str, float] = {}
        for k, src in enumerate(b.sources):
            name = rename(src) if rename else src
            t = source_type(name)
            out[t] = out.get(t, 0.0) + float(b.var[k, -1, 0] + b.var[k, -1, 1])
        return out, float(b.total_var[-1, 0] + b.total_var[-1, 1]), float(np.hypot(*b.total_det[-1, :2]))

    singles: list[tuple[dict[str, float], float, float]] = []
    for k, (s, lag, imu) in enumerate(zip(schedule.schemes, schedule.lags, imus)):
        sc = Scenario(name=f"INS {k + 1}", imus=(imu,), scheme=lagged_scheme(s, lag), latitude=float(latitude),
                      duration=float(at), **kw)
        b = budget_scenario(sc, times=(at,))
        # mypy cannot type a lambda whose default argument is more than its context asks for
        singles.append(horizontal(b, lambda x, k=k: x.replace("imu1.", f"imu{k + 1}.", 1)))  # type: ignore[misc]
        cols.append(f"INS {k + 1} alone")
        per.append(singles[-1])
    avg: dict[str, float] = {}
    for t in set(singles[0][0]) | set(singles[1][0]):
        avg[t] = 0.25 * (singles[0][0].get(t, 0.0) + singles[1][0].get(t, 0.0))
    cols.append("output average")
    per.append((avg, 0.25 * (singles[0][1] + singles[1][1]), float(res.average[0][-1])))
    kal: dict[str, float] = {}
    for name, v in res.kalman_budget.items():
        t = {"noise": "white noise (all)", "measurement": "measurement noise"}.get(name) or source_type(name)
        kal[t] = kal.get(t, 0.0) + v
    cols.append("output Kalman")
    per.append((kal, float(res.kalman[1][-1] ** 2), float(res.kalman[0][-1])))
    for p in joint_policies:
        sc = Scenario(name=f"joint {p if isinstance(p, str) else p.name}", imus=tuple(imus), schedule=schedule,
                      policy=p, latitude=float(latitude), duration=float(at), **kw)
        per.append(horizontal(budget_scenario(sc, times=(at,))))
        cols.append(f"joint {p if isinstance(p, str) else p.name}")
    types = sorted(set().union(*[set(p[0]) for p in per]))
    var = np.array([[p[0].get(t, 0.0) for p in per] for t in types])
    return BudgetComparison(at=float(at), columns=tuple(cols), types=tuple(types), var=var,
                            total=np.array([p[1] for p in per]), det=np.array([p[2] for p in per]))
