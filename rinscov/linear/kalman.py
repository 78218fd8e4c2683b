"""Kalman analysis: aiding measurements inside the linear covariance analysis.

The error state ``x`` of :mod:`rinscov.linear.errormodel` (computed minus true) is
what an error-state Kalman filter estimates.  Between measurements the
filter's estimate follows the same linear dynamics as the error, and after
each update it is fed back (the navigation is corrected and the estimate
reset), so the estimation error ``e = x - x_hat`` is driven by the same
``Phi``, ``Q`` as the free-inertial error; the aiding adds updates at the
measurement times (``docs/kalman.md`` holds the equations)::

    K   = P H^T (H P H^T + R)^-1                        (optimal gain)
    P+  = (I - K H) P (I - K H)^T + K R K^T             (Joseph form)

Measurements (:class:`rinscov.scenario.Measurement`) observe rows of
:meth:`rinscov.linear.errormodel.ErrorModel.output_map`: ``position`` the east and
north position error (m), ``zero_velocity`` the velocity error of a vehicle
at rest (m/s; east, north and, with a free or damped vertical channel, up),
``depth`` the vertical position error (m; free or damped channel only).
``velocity_log`` observes the residual of the scenario's velocity log / DVL
against the INS velocity resolved in the log frame with the computed
attitude (m/s, three log axes; rows of
:meth:`rinscov.linear.errormodel.ErrorModel.log_measurement_map`, rebuilt at
every update because they follow the vehicle attitude), which sees the
velocity and attitude errors and the log's own error states.

Consider analysis
-----------------
When the filter's assumed model (:class:`rinscov.scenario.FilterModel`)
differs from the truth (smaller sigmas, states it leaves out, another IMU
file, another measurement sigma), its gain ``K_f`` comes from its own
covariance ``P_f`` (propagated with its own ``Phi_f``, ``Q_f``, updated with
its own ``R_f``) and is applied to the true system.  The filter's states are
a subset of the true ones (``x_f = M^T x``, ``M`` the embedding by state
name) with the same dynamics on them (``Phi M = M Phi_f``, ``H_f = H M``),
so the true estimation error obeys ``e' = Phi e + w`` between updates and
``e+ = (I - M K_f H) e - M K_f v`` at an update: the true covariance is the
truth's propagation with Joseph updates of the suboptimal gain ``M K_f``
and the true ``R``.  :func:`consider_joint` propagates instead the joint
system (true state, filter estimate) on given matrices, which needs no such
assumption; the tests check that the two agree.

Filterpy: the ``update`` of a :class:`filterpy.kalman.KalmanFilter` computes
the optimal gain and the Joseph-form posterior of every optimal update (its
``x`` is the filter's estimate of the error, its ``z`` the noise-free
measured error ``H x``); a KalmanFilter also runs the filter's own recursion
in :func:`consider_joint`.  The suboptimal Joseph update (a gain given from
outside) is :func:`joseph`, as filterpy computes its own gain.
"""
import csv
import io
import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, TypedDict, cast

import numpy as np
from filterpy.kalman import KalmanFilter
from numpy.typing import ArrayLike, NDArray

from .. import earth
from ..atomic import write_atomic
from ..checks import FloatArray
from ..errors import RinscovError
from ..frames import skew
from ..imu import ImuErrors, SensorErrors
from ..scenario import Aiding, FilterModel, Measurement, Scenario
from .errormodel import OUTPUTS, ErrorModel
from .propagate import Progress, UpdateEvent, propagate_scenario

MEASURED_ROWS = {"position": (0, 1), "zero_velocity": (3, 4, 5), "depth": (2,)}
"""Rows of :data:`rinscov.linear.errormodel.OUTPUTS` each measurement kind observes
(``zero_velocity`` drops ``vel_U`` when the vertical channel is fixed)."""
TIME_TOL = 1e-6          # s: update times closer than this are one update


class KalmanError(RinscovError):
    """A Kalman analysis that cannot be done as asked; the message says why."""


# ====================================================================== algebra
def kalman_gain(P: FloatArray, H: FloatArray, R: FloatArray) -> FloatArray:
    """Optimal gain ``P H^T (H P H^T + R)^-1``, (N, m).

    Parameters
    ----------
    P : (N, N) prior covariance
    H : (m, N) measurement matrix
    R : (m, m) measurement noise covariance
    """
    PHt = P @ H.T
    S = H @ PHt + R
    return cast(FloatArray, np.linalg.solve(S, PHt.T).T)       # S symmetric: K = (S^-1 H P)^T


def joseph(P: FloatArray, K: FloatArray, H: FloatArray, R: FloatArray) -> FloatArray:
    """Joseph-form posterior ``(I - K H) P (I - K H)^T + K R K^T`` for any
    gain ``K`` (N, m); exact covariance of ``e+ = (I - K H) e - K v``,
    symmetric and PSD for any K (Bucy & Joseph 1968; Gelb 1974, ch. 4)."""
    A = np.eye(P.shape[0]) - K @ H
    out = A @ P @ A.T + K @ R @ K.T
    return 0.5 * (out + out.T)


def optimal_update(P: FloatArray, H: FloatArray, R: FloatArray, x: ArrayLike | None = None,
                   kf: KalmanFilter | None = None) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Optimal Kalman update (Joseph form) by the ``update`` of a
    :class:`filterpy.kalman.KalmanFilter`.

    The filter's estimate starts at zero and sees the noise-free measurement
    ``z = H x``; the returned ``x+ = x - x_hat`` is the estimation error that
    remains.

    Parameters
    ----------
    P : (N, N) array
        Error covariance before the update, SI units of the state.
    H : (m, N) array
        Measurement matrix.
    R : (m, m) array
        Measurement noise covariance, SI units of the measurement squared.
    x : (N,) array or None
        The error state before the update (None: zero).
    kf : KalmanFilter or None
        A filter of dimension N to reuse (None: a new one).

    Returns
    -------
    x_post (N,), P_post (N, N), K (N, m)
    """
    n = P.shape[0]
    x = np.zeros(n) if x is None else np.asarray(x, dtype=float)
    if kf is None or kf.dim_x != n:
        kf = KalmanFilter(dim_x=n, dim_z=H.shape[0])
    kf.dim_z = H.shape[0]          # filterpy < 2 checks z against dim_z even when H is given
    kf.x = np.zeros((n, 1))
    kf.P = np.array(P, dtype=float)
    kf.update((H @ x)[:, None], R=R, H=H)
    P_post = kf.P
    return x - kf.x[:, 0], 0.5 * (P_post + P_post.T), np.array(kf.K)


@dataclass(frozen=True)
class JointStep:
    """One step of :func:`consider_joint`: a propagation (``kind =
    "propagate"``: ``a = Phi_true``, ``b = Q_true``, ``c = Phi_filter``,
    ``d = Q_filter``) or an update (``kind = "update"``: ``a = H_true``,
    ``b = R_true``, ``c = H_filter``, ``d = R_filter``)."""
    kind: str
    a: ArrayLike
    b: ArrayLike
    c: ArrayLike
    d: ArrayLike


def consider_joint(steps: Iterable[JointStep], P0_true: ArrayLike, P0_filter: ArrayLike,
                   M: ArrayLike | None = None) -> list[tuple[FloatArray, FloatArray]]:
    """True covariance of a mismatched linear Kalman filter, by propagating
    the joint system ``z = [x (true state, n_t); x_hat (filter estimate, n_f)]``.

    The filter runs its own recursion (a :class:`filterpy.kalman.KalmanFilter`
    with its ``Phi_f``, ``Q_f``, ``H_f``, ``R_f``, ``P0_filter``) and applies its
    gain to the true measurement ``z = H x + v``, ``v ~ N(0, R_true)``::

        propagate:  z <- [[Phi, 0], [0, Phi_f]] z + [w; 0],  w ~ N(0, Q)
        update:     z <- [[I, 0], [K H, I - K H_f]] z + [0; K v]

    The estimate starts at zero, so ``cov z(0) = diag(P0_true, 0)``; the
    estimation error is ``e = x - M x_hat``, ``cov e = [I, -M] cov z [I, -M]^T``.

    Parameters
    ----------
    steps : sequence of :class:`JointStep`
    P0_true : (n_t, n_t) true initial covariance of x
    P0_filter : (n_f, n_f) the filter's initial covariance
    M : (n_t, n_f) embedding of filter states into true states (None: identity)

    Returns
    -------
    list, one ``(P_error (n_t, n_t), P_filter (n_f, n_f))`` after each step
    """
    P0_true = np.asarray(P0_true, dtype=float)
    P0_filter = np.asarray(P0_filter, dtype=float)
    nt, nf = P0_true.shape[0], P0_filter.shape[0]
    M = np.eye(nt, nf) if M is None else np.asarray(M, dtype=float)
    if M.shape != (nt, nf):
        raise KalmanError(f"the embedding M must be {(nt, nf)}, got {M.shape}")
    kf = KalmanFilter(dim_x=nf, dim_z=1)
    kf.x = np.zeros((nf, 1))
    kf.P = P0_filter.copy()
    Z = np.zeros((nt + nf, nt + nf))
    Z[:nt, :nt] = P0_true
    E = np.hstack([np.eye(nt), -M])
    out = []
    for s in steps:
        if s.kind == "propagate":
            T = np.zeros_like(Z)
            T[:nt, :nt] = s.a
            T[nt:, nt:] = s.c
            Z = T @ Z @ T.T
            Z[:nt, :nt] += s.b
            kf.predict(F=s.c, Q=s.d)
        elif s.kind == "update":
            H, R, Hf, Rf = (np.atleast_2d(v) for v in (s.a, s.b, s.c, s.d))
            kf.dim_z = Hf.shape[0]     # filterpy < 2 checks z against dim_z even when H is given
            kf.update(np.zeros((Hf.shape[0], 1)), R=Rf, H=Hf)
            K = kf.K
            T = np.eye(nt + nf)
            T[nt:, :nt] = K @ H
            T[nt:, nt:] -= K @ Hf
            Z = T @ Z @ T.T
            Z[nt:, nt:] += K @ R @ K.T
        else:
            raise KalmanError(f"joint step kind must be 'propagate' or 'update', got {s.kind!r}")
        Z = 0.5 * (Z + Z.T)
        out.append((E @ Z @ E.T, np.array(kf.P, dtype=float)))
    return out


# ============================================================ the filter model
def _assumed_imu(imu: ImuErrors, fm: FilterModel) -> ImuErrors:
    """The IMU error set ``imu`` as the filter model ``fm`` believes it."""
    imu = imu.scaled(fm.sigma_scale) if fm.sigma_scale != 1.0 else imu
    fields_of = {"bias": "bias", "scale": "scale", "asym": "asym", "mis": "misalignment",
                 "gm": "bias_instability", "random_walk": "random_walk", "white": "white"}
    out: dict[str, SensorErrors] = {}
    for sensor in ("gyro", "accel"):
        se = getattr(imu, sensor)
        zero = {f: np.zeros_like(getattr(se, f)) for k, f in fields_of.items() if fm.ignored(sensor, k)}
        out[sensor] = replace(se, **zero) if zero else se
    return replace(imu, gyro=out["gyro"], accel=out["accel"])


def filter_scenario(scenario: Scenario, filter_model: FilterModel | None = None) -> Scenario:
    """The scenario as the filter models it: the same dynamics (scheme,
    fusion, place, motion, vertical channel) with the filter's IMU sets,
    sigma scale, ignored error kinds and initial errors.

    Parameters
    ----------
    scenario : rinscov.scenario.Scenario
    filter_model : rinscov.scenario.FilterModel or None
        Default the scenario's ``aiding.filter``, else an optimal
        :class:`FilterModel` (the true errors).
    """
    fm = filter_model if filter_model is not None else (
        scenario.aiding.filter if scenario.aiding is not None else FilterModel())
    imus = fm.imus if fm.imus is not None else scenario.imus
    if len(imus) != scenario.n_imu:
        raise KalmanError(f"the filter model has {len(imus)} IMU sets, the scenario {scenario.n_imu}")
    log = scenario.log
    if log is not None and fm.ignores_log:      # no log error states in the filter's belief
        log = replace(log, scale=0.0, misalignment=np.zeros(3), bias=np.zeros(3), current_sigma=0.0)
    # the measurements stay (they decide which states the model carries), the filter is its own truth
    aiding = None if scenario.aiding is None else Aiding(scenario.aiding.measurements)
    return replace(scenario, name=f"{scenario.name} (filter model)",
                   imus=tuple(_assumed_imu(i, fm) for i in imus),
                   initial=fm.initial if fm.initial is not None else scenario.initial,
                   aiding=aiding, log=log)


def embedding(true_model: ErrorModel, filter_model: ErrorModel) -> NDArray[np.int_]:
    """Indices of the filter's states in the true state vector, (n_f,).

    Checks the assumptions of the consider recursion: every filter state is a
    true state and the dynamics agree on them (decay rates, input matrix).

    Parameters
    ----------
    true_model : ErrorModel
        The model of the true errors.
    filter_model : ErrorModel
        The model the filter assumes; its states must be a subset of the true
        model's.
    """
    missing = [s for s in filter_model.states if s not in true_model.index]
    if missing:
        raise KalmanError(f"the filter models states the true model lacks: {', '.join(missing[:6])}"
                          f"{' ...' if len(missing) > 6 else ''} (a filter IMU set with a bias "
                          "instability the true one does not have?)")
    idx = np.array([true_model.index[s] for s in filter_model.states])
    nn = true_model.n_nav
    if filter_model.n_nav != nn or filter_model.states[:nn] != true_model.states[:nn]:
        raise KalmanError("the filter and the true model use different navigation states")
    sens = idx[nn:] - nn
    bad = [filter_model.states[nn + i] for i in np.flatnonzero(
        np.abs(true_model.decay[sens] - filter_model.decay) > 1e-12 * np.maximum(true_model.decay[sens], 1e-300))]
    if bad:
        raise KalmanError(f"the filter assumes other correlation times for {', '.join(bad[:6])}; the "
                          "consider recursion needs the same dynamics (use consider_joint on matrices)")
    t = np.array([0.0, 0.37, 0.71]) * true_model.period
    Bt, Bf = true_model.B(t)[:, :, sens], filter_model.B(t)
    if not np.allclose(Bt, Bf, rtol=1e-12, atol=1e-14 * max(1.0, float(np.max(np.abs(Bt))))):
        raise KalmanError("the filter's input matrix differs from the true one on its states")
    return idx


def embedding_matrix(true_model: ErrorModel, filter_model: ErrorModel) -> FloatArray:
    """``M`` (n_t, n_f) with ``M[idx[j], j] = 1``: filter states into true states.

    Parameters
    ----------
    true_model : ErrorModel
        The model of the true errors.
    filter_model : ErrorModel
        The model the filter assumes; its states must be a subset of the true
        model's.
    """
    idx = embedding(true_model, filter_model)
    M = np.zeros((true_model.n, filter_model.n))
    M[idx, np.arange(filter_model.n)] = 1.0
    return M


# =================================================================== updates
def measured_rows(model: ErrorModel, kind: str) -> tuple[int, ...]:
    """Output rows observed by a measurement ``kind`` in ``model``'s scenario
    (``velocity_log`` observes no output row: its rows are
    :meth:`~rinscov.linear.errormodel.ErrorModel.log_measurement_map`)."""
    if kind not in MEASURED_ROWS:
        raise KalmanError(f"a {kind} measurement observes no output rows; its rows come from the error model")
    rows = MEASURED_ROWS[kind]
    if kind == "zero_velocity" and model.vertical.mode == "fixed":
        rows = rows[:2]
    if kind == "depth" and model.vertical.mode == "fixed":
        raise KalmanError("depth aiding needs a free or damped vertical channel")
    return rows


def measurement_sigmas(m: Measurement, model: ErrorModel, assumed: bool = False) -> FloatArray:
    """1-sigma of the noise of each row of measurement ``m`` in ``model``
    (SI), the true one or (``assumed``) the one the filter uses.

    A velocity-log measurement without ``sigma`` takes the mean of the log's
    white noise over the update interval: density ``noise`` per log axis
    (m/s/sqrt(Hz)) averaged over ``interval`` s has the standard deviation
    ``noise / sqrt(interval)``."""
    sig = m.assumed_sigma if assumed else m.sigma
    if m.kind == "velocity_log":
        if sig is not None:
            return np.full(3, float(sig))
        if model.log is None:
            raise KalmanError("a velocity-log measurement needs the model's velocity log")
        return np.asarray(model.log.noise, dtype=float) / math.sqrt(m.interval)
    if sig is None:
        raise KalmanError(f"a {m.kind} measurement needs a sigma")
    return np.full(len(measured_rows(model, m.kind)), float(sig))


def update_schedule(aiding: Aiding, duration: float) -> list[tuple[float, tuple[int, ...]]]:
    """``[(t, (i, ...)), ...]``: the update times in ``(0, duration]`` (s,
    sorted) and the indices of the measurements of ``aiding`` due at each;
    times closer than :data:`TIME_TOL` are merged into one update.  A reset
    (``Measurement.reset``) and a filtered measurement at the same time are
    refused: which acts first would change the result."""
    items = sorted((float(t), i) for i, m in enumerate(aiding.measurements) for t in m.times(duration))
    out: list[tuple[float, list[int]]] = []
    for t, i in items:
        if out and t - out[-1][0] <= TIME_TOL:
            out[-1][1].append(i)
        else:
            out.append((t, [i]))
    sched = [(t, tuple(sorted(set(ix)))) for t, ix in out]
    for t, ix in sched:
        if len({aiding.measurements[i].reset for i in ix}) > 1:
            kinds = ", ".join(aiding.measurements[i].kind for i in ix)
            raise KalmanError(f"a reset and a filtered measurement fall at the same time, {t:g} s ({kinds}); "
                              "give them different start times or intervals")
    return sched


def reset_gain(model: ErrorModel, H: FloatArray, t: float) -> FloatArray:
    """The gain of a reset (N, m): the navigation takes the measured quantity
    as it is and touches nothing else of its state.

    In the phi form that is ``K = H^T (H H^T)^-1``: it removes the measured
    combination ``H x`` and leaves the measurement noise in its place (``H
    x+ = -v``), whatever the covariance.  In the psi form a position reset
    also moves the computed local frame, so that psi, the attitude error
    against that frame, changes by ``-M dr_hat`` and dv by ``-[v x] M dr_hat``
    (``phi = psi + M dr`` and the stored attitude and velocity stay as they
    are; :meth:`ErrorModel.psi_to_phi`).

    Parameters
    ----------
    model : ErrorModel, whose formulation and geometry the gain is for
    H : (m, N) measurement matrix
    t : float, s, the update time (the psi-form terms depend on the latitude)
    """
    K = cast(FloatArray, np.linalg.solve(H @ H.T, H).T)
    if model.formulation == "psi":
        M = model.dtheta_matrix(t)
        K[0:3] -= M @ K[6:9]
        K[3:6] -= skew(model.trajectory.v_n) @ M @ K[6:9]
        if model.vertical.mode == "fixed":
            K[[5, 8]] = 0.0
    return K


@dataclass
class UpdateRecord:
    """One update: its time (s), the measurement kinds, and the variances of
    the nine :data:`~rinscov.linear.errormodel.OUTPUTS` just before and just after."""
    time: float
    kinds: tuple[str, ...]
    prior_var: FloatArray
    post_var: FloatArray

    @property
    def prior_horizontal(self) -> float:
        """Horizontal 1-sigma (DRMS) before the update, m."""
        return float(math.sqrt(self.prior_var[0] + self.prior_var[1]))

    @property
    def post_horizontal(self) -> float:
        """Horizontal 1-sigma (DRMS) after the update, m."""
        return float(math.sqrt(self.post_var[0] + self.post_var[1]))


class MeasurementMatrices:
    """Stacked measurement matrices of a model at an update time: ``H`` rows
    of the aiding's measurements and their noise ``R`` (the truth's or, with
    ``assumed``, the filter's), shared by the analysis and the real filter
    (:mod:`rinscov.closedloop`)."""

    def __init__(self, model: ErrorModel, aiding: Aiding) -> None:
        self.model = model
        self.aiding = aiding
        self._static = model.trajectory.static
        self._H0 = model.output_map(0.0) if self._static else None

    def out_map(self, t: float) -> FloatArray:
        return cast(FloatArray, self._H0) if self._static else self.model.output_map(t)     # static: kept

    def stacked(self, t: float, which: Iterable[int], assumed: bool) -> tuple[FloatArray, FloatArray]:
        Hout = self.out_map(t)
        Hs, var = [], []
        for i in which:
            m = self.aiding.measurements[i]
            if m.kind == "velocity_log":            # time-varying rows: built at the update time
                Hs.append(self.model.log_measurement_map(t))
            else:
                Hs.append(Hout[list(measured_rows(self.model, m.kind))])
            var += list(measurement_sigmas(m, self.model, assumed) ** 2)
        return np.vstack(Hs), np.diag(var)

    def record(self, t: float, which: Iterable[int], P_prior: FloatArray, P_post: FloatArray) -> UpdateRecord:
        Hout = self.out_map(t)
        pv = np.sum((Hout @ P_prior) * Hout, axis=1)
        qv = np.sum((Hout @ P_post) * Hout, axis=1)
        kinds = tuple(self.aiding.measurements[i].kind for i in which)
        return UpdateRecord(float(t), kinds, pv, qv)


def _optimal_events(model: ErrorModel, schedule: Iterable[tuple[float, tuple[int, ...]]], aiding: Aiding,
                    assumed: bool) -> tuple[list[UpdateEvent], dict[float, FloatArray], list[UpdateRecord]]:
    """Update events of an optimal filter on ``model`` (its own P); gains
    and records are collected in the returned dict and list."""
    meas = MeasurementMatrices(model, aiding)
    gains: dict[float, FloatArray] = {}
    log: list[UpdateRecord] = []
    events = []
    kf = KalmanFilter(dim_x=model.n, dim_z=2)
    for t, which in schedule:
        def apply(tu: float, x: FloatArray, P: FloatArray,
                  which: tuple[int, ...] = which) -> tuple[FloatArray, FloatArray]:
            H, R = meas.stacked(tu, which, assumed)
            if aiding.measurements[which[0]].reset:
                K = reset_gain(model, H, tu)
                x_post, P_post = x - K @ (H @ x), joseph(P, K, H, R)
            else:
                x_post, P_post, K = optimal_update(P, H, R, x, kf)
            gains[float(tu)] = K
            log.append(meas.record(tu, which, P, P_post))
            return x_post, P_post
        events.append(UpdateEvent(t, apply, "+".join(aiding.measurements[i].kind for i in which)))
    return events, gains, log


def _consider_events(model: ErrorModel, schedule: Iterable[tuple[float, tuple[int, ...]]], aiding: Aiding,
                     gains: Mapping[float, FloatArray],
                     idx: NDArray[np.int_]) -> tuple[list[UpdateEvent], list[UpdateRecord]]:
    """Update events of the true errors under the filter's gains (Joseph form
    with the true measurement noise)."""
    meas = MeasurementMatrices(model, aiding)
    log: list[UpdateRecord] = []
    events = []
    for t, which in schedule:
        def apply(tu: float, x: FloatArray, P: FloatArray,
                  which: tuple[int, ...] = which) -> tuple[FloatArray, FloatArray]:
            H, R = meas.stacked(tu, which, assumed=False)
            Kf = gains.get(float(tu))
            if Kf is None:
                raise KalmanError(f"internal: no filter gain at t = {tu} s")
            K = np.zeros((model.n, Kf.shape[1]))
            K[idx] = Kf
            P_post = joseph(P, K, H, R)
            log.append(meas.record(tu, which, P, P_post))
            return x - K @ (H @ x), P_post
        events.append(UpdateEvent(t, apply, "+".join(aiding.measurements[i].kind for i in which)))
    return events, log


# =================================================================== results
class SummaryRow(TypedDict):
    """One row of :meth:`KalmanResult.summary`: time (s), horizontal 1-sigma
    (m) unaided (None without the free-inertial run), aided, as the filter
    believes (None unless a consider run) and its peak so far, heading
    1-sigma (arcsec) and horizontal velocity 1-sigma (m/s)."""
    time_s: float
    unaided_m: float | None
    aided_m: float
    filter_m: float | None
    peak_m: float
    att_U_arcsec: float
    vel_H_mps: float


@dataclass
class KalmanResult:
    """Navigation errors of an aided scenario over time.

    Attributes
    ----------
    scenario : str
    time : (n,) s
    var : (n, 9) true variances of the aided errors (:data:`OUTPUTS`, SI^2);
        at an update time the value after the update
    y : (n, 9) deterministic aided errors (stated values, noise-free
        measurements: the estimation error left by the filter), SI
    updates : tuple of UpdateRecord (true errors, before and after each update)
    var_filter : (n, 9) or None, the filter's own variances (consider runs)
    filter_updates : tuple of UpdateRecord or None
    var_unaided : (n, 9) or None, free-inertial variances
    y_unaided : (n, 9) or None, free-inertial deterministic errors
    measurements : tuple of Measurement
    consider : bool, True when the filter's model differs from the truth
    method : "fast" or "steps"
    """
    scenario: str
    time: FloatArray
    var: FloatArray
    y: FloatArray
    updates: tuple[UpdateRecord, ...]
    var_filter: FloatArray | None = None
    filter_updates: tuple[UpdateRecord, ...] | None = None
    var_unaided: FloatArray | None = None
    y_unaided: FloatArray | None = None
    measurements: tuple[Measurement, ...] = ()
    consider: bool = False
    method: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    outputs = OUTPUTS

    @staticmethod
    def _hz(var: FloatArray | None) -> FloatArray | None:
        return None if var is None else np.sqrt(np.maximum(var[:, 0] + var[:, 1], 0.0))

    @property
    def sigma(self) -> FloatArray:
        """True 1-sigma of every output, (n, 9)."""
        return np.sqrt(np.maximum(self.var, 0.0))

    @property
    def horizontal_sigma(self) -> FloatArray:
        """True horizontal 1-sigma (DRMS) of the aided navigation, m, (n,)."""
        return cast(FloatArray, self._hz(self.var))

    @property
    def horizontal_sigma_filter(self) -> FloatArray | None:
        """Horizontal 1-sigma the filter believes, m, (n,) or None."""
        return self._hz(self.var_filter)

    @property
    def horizontal_sigma_unaided(self) -> FloatArray | None:
        """Free-inertial horizontal 1-sigma, m, (n,) or None."""
        return self._hz(self.var_unaided)

    def _update_at(self, t: float, which: str = "true") -> UpdateRecord | None:
        recs = self.updates if which == "true" else self.filter_updates
        for r in recs or ():
            if abs(r.time - t) <= TIME_TOL:
                return r
        return None

    def variance_at(self, t: float, which: str = "true", side: str = "prior") -> FloatArray:
        """Variances (9,) at time t (an output time), SI^2.

        ``which``: ``"true"``, ``"filter"`` or ``"unaided"``; ``side``:
        ``"prior"`` (just before an update due at t, the left limit) or
        ``"post"`` (after it)."""
        j = np.flatnonzero(np.abs(self.time - t) <= TIME_TOL)
        if not len(j):
            raise KalmanError(f"t = {t} s is not an output time of this result")
        src = {"true": self.var, "filter": self.var_filter, "unaided": self.var_unaided}[which]
        if src is None:
            raise KalmanError(f"this result has no {which!r} variances")
        if which != "unaided" and side == "prior":
            r = self._update_at(t, which)
            if r is not None:
                return r.prior_var
        return src[j[0]]

    def horizontal_at(self, t: float, which: str = "true", side: str = "prior") -> float:
        """Horizontal 1-sigma (DRMS) at time t, m."""
        v = self.variance_at(t, which, side)
        return float(math.sqrt(max(v[0] + v[1], 0.0)))

    def time_to_reach(self, level: float, after: float | None = None, which: str = "true") -> float | None:
        """Time after an update (default the last one) at which the horizontal
        1-sigma (DRMS) first reaches ``level`` (m), s after that update,
        interpolated linearly between output times; None when it stays below
        until the next update or the end of the run (or is above it already)."""
        if not level > 0:
            raise KalmanError(f"the level must be a positive length, got {level!r} m")
        ups = [u.time for u in (self.updates if which == "true" else self.filter_updates or ())]
        t0 = (ups[-1] if ups else 0.0) if after is None else float(after)
        nxt = min((u for u in ups if u > t0 + TIME_TOL), default=math.inf)
        src = {"true": self.var, "filter": self.var_filter}[which]
        if src is None:
            raise KalmanError(f"this result has no {which!r} variances")
        h = cast(FloatArray, self._hz(src))
        sel = np.flatnonzero((self.time >= t0 - TIME_TOL) & (self.time < nxt - TIME_TOL))
        if len(sel) == 0 or h[sel[0]] >= level:
            return None
        above = np.flatnonzero(h[sel] >= level)
        if not len(above):
            return None
        j = sel[above[0]]
        ta, tb, ha, hb = self.time[j - 1], self.time[j], h[j - 1], h[j]
        return float(ta + (tb - ta) * (level - ha) / (hb - ha) - t0)

    def peak_horizontal(self, t: float, which: str = "true") -> float:
        """Largest horizontal 1-sigma over ``[0, t]`` (output times and the
        values just before each update), m."""
        hz = {"true": self.horizontal_sigma, "filter": self.horizontal_sigma_filter,
              "unaided": self.horizontal_sigma_unaided}[which]
        if hz is None:
            raise KalmanError(f"this result has no {which!r} variances")
        vals = list(hz[self.time <= t + TIME_TOL])
        if which != "unaided":
            recs = self.updates if which == "true" else self.filter_updates
            vals += [r.prior_horizontal for r in recs or () if r.time <= t + TIME_TOL]
        return float(max(vals))

    def summary(self, times: Iterable[float] | None = None) -> list[SummaryRow]:
        """Rows (dicts) at ``times`` (default: the budget times kept in
        ``meta``): horizontal 1-sigma in m unaided, aided (true, before an
        update due then), the filter's belief, the peak up to then, and the
        aided 1-sigma of heading (arcsec) and horizontal velocity (m/s)."""
        times = self.meta.get("summary_times", ()) if times is None else times
        rows = []
        for t in times:
            v = self.variance_at(t)
            row: SummaryRow = {"time_s": float(t),
                   "unaided_m": self.horizontal_at(t, "unaided") if self.var_unaided is not None else None,
                   "aided_m": self.horizontal_at(t),
                   "filter_m": self.horizontal_at(t, "filter") if self.var_filter is not None else None,
                   "peak_m": self.peak_horizontal(t),
                   "att_U_arcsec": float(math.sqrt(max(v[8], 0.0)) / earth.ARCSEC),
                   "vel_H_mps": float(math.sqrt(max(v[3] + v[4], 0.0)))}
            rows.append(row)
        return rows

    def _describe(self) -> str:
        parts = []
        for m in self.measurements:
            unit = "m/s" if m.kind in ("zero_velocity", "velocity_log") else "m"
            sig = "from the log's noise density" if m.sigma is None else f"{m.sigma:g} {unit}"
            s = f"{m.kind} every {_fmt_time(m.interval)} (sigma {sig}"
            if m.filter_sigma is not None:
                s += f", filter assumes {m.filter_sigma:g} {unit}"
            s += f"; from {_fmt_time(m.first)}" + (f" to {_fmt_time(m.end)}" if m.end is not None else "") + ")"
            parts.append(s)
        return "; ".join(parts)

    def _summary_columns(self, times: Iterable[float] | None) -> tuple[list[str], list[list[str]]]:
        """Headers (words with units) and formatted cells of :meth:`summary`,
        round-off printed as 0 (:mod:`rinscov.display`)."""
        from ..display import round_off, unit_floor
        rows = self.summary(times)
        cols: list[tuple[str, list[float | None], str]] = [
            ("unaided [m]", [r["unaided_m"] for r in rows], "m"),
            ("aided [m]", [r["aided_m"] for r in rows], "m"),
            ("aided [n mile]", [r["aided_m"] / earth.NMI for r in rows], "n mile")]
        if self.consider:
            cols.append(("filter believes [m]", [r["filter_m"] for r in rows], "m"))
        cols += [("peak aided up to then [m]", [r["peak_m"] for r in rows], "m"),
                 ("heading 1-sigma [arcsec]", [r["att_U_arcsec"] for r in rows], "arcsec"),
                 ("horizontal velocity 1-sigma [m/s]", [r["vel_H_mps"] for r in rows], "m/s")]
        cells = [[f"{r['time_s'] / 3600:g}" for r in rows]]
        for _, vals, unit in cols:
            shown = round_off([math.nan if v is None else v for v in vals], floor=unit_floor(unit))
            cells.append(["-" if v is None else f"{x:.4g}" for v, x in zip(vals, shown)])
        headers = ["time [h]"] + [c[0] for c in cols]
        return headers, [[c[k] for c in cells] for k in range(len(rows))]

    def to_text(self, times: Iterable[float] | None = None) -> str:
        """Terminal table of :meth:`summary` (horizontal 1-sigma in m and n
        mile; headers in words with units, round-off printed as 0)."""
        from ..display import text_table
        headers, rows = self._summary_columns(times)
        lines = [f"Kalman analysis of {self.scenario!r}: {self._describe()}",
                 "filter model: " + (self.meta.get("filter", "the true model (optimal filter)")),
                 "position columns: horizontal 1-sigma (DRMS); 'aided' is the true error just before an update "
                 "due then", ""]
        lines += text_table(headers, rows, left=0, width=13)
        lines.append("")
        lines.append(f"{len(self.updates)} updates; method {self.method}")
        return "\n".join(lines) + "\n"

    def to_markdown(self, times: Iterable[float] | None = None) -> str:
        """Markdown table of :meth:`summary` (round-off printed as 0)."""
        headers, rows = self._summary_columns(times)
        lines = [f"Kalman analysis of `{self.scenario}`: {self._describe()}. Filter model: "
                 f"{self.meta.get('filter', 'the true model (optimal filter)')}. Horizontal 1-sigma (DRMS), "
                 "the aided value just before an update due at that time.", "",
                 "| " + " | ".join(headers) + " |", "|" + "---:|" * len(headers)]
        for r in rows:
            lines.append("| " + " | ".join(r) + " |")
        return "\n".join(lines) + "\n"

    def to_csv(self, path: str | os.PathLike[str] | None = None) -> str:
        """CSV over time: 1-sigma of the nine outputs (aided, true), the
        horizontal 1-sigma aided / filter / unaided (m)."""
        units = {"pos": "m", "vel": "m/s", "att": "rad"}
        cols = {"time_s": self.time}
        for i, name in enumerate(OUTPUTS):
            cols[f"{name}_sigma_{units[name[:3]]}"] = self.sigma[:, i]
        cols["pos_H_sigma_m"] = self.horizontal_sigma
        if self.var_filter is not None:
            cols["pos_H_sigma_filter_m"] = cast(FloatArray, self.horizontal_sigma_filter)
        if self.var_unaided is not None:
            cols["pos_H_sigma_unaided_m"] = cast(FloatArray, self.horizontal_sigma_unaided)
        buf = io.StringIO()
        wr = csv.writer(buf, lineterminator="\n")
        wr.writerow(list(cols))
        for row in np.column_stack(list(cols.values())):
            wr.writerow([f"{v:.10g}" for v in row])
        text = buf.getvalue()
        if path is not None:
            write_atomic(path, text)
        return text


def _fmt_time(t: float) -> str:
    if t >= 3600.0 and abs(t / 3600.0 - round(t / 3600.0)) < 1e-9:
        return f"{t / 3600.0:g} h"
    if t >= 60.0 and abs(t / 60.0 - round(t / 60.0)) < 1e-9:
        return f"{t / 60.0:g} min"
    return f"{t:g} s"


def _describe_filter(fm: FilterModel) -> str:
    if fm.is_truth:
        return "the true model (optimal filter)"
    parts = []
    if fm.imus is not None:
        parts.append("IMU sets " + ", ".join(i.name for i in fm.imus))
    if fm.sigma_scale != 1.0:
        parts.append(f"sigmas x {fm.sigma_scale:g}")
    if fm.ignores:
        parts.append("ignores " + ", ".join(fm.ignores))
    if fm.initial is not None:
        parts.append("its own initial errors")
    return "; ".join(parts) or "the true model"


# =================================================================== drivers
def _times_for(scenario: Scenario, times: ArrayLike | None) -> FloatArray:
    base = scenario.output_times() if times is None else np.asarray(times, dtype=float)
    extra = [t for t in scenario.budget_times if t <= scenario.duration * (1 + 1e-12)] if times is None else []
    t = np.unique(np.concatenate([base, extra]))
    return t


def kalman_scenario(scenario: Scenario, aiding: Aiding | None = None, times: ArrayLike | None = None,
                    unaided: bool = True, formulation: str = "psi", method: str = "auto", step: float | None = None,
                    quad_nodes: int = 4, progress: Progress | None = None) -> KalmanResult:
    """Covariance analysis of a scenario aided by a Kalman filter.

    Parameters
    ----------
    scenario : rinscov.scenario.Scenario
    aiding : rinscov.scenario.Aiding or None (``scenario.aiding``)
    times : output times, s, or None (``scenario.output_times()`` and the
        budget times)
    unaided : bool, also propagate the free-inertial errors for comparison
    formulation, method, step, quad_nodes, progress : as in
        :func:`rinscov.linear.propagate.propagate_scenario` (the updates are
        honoured on the fast path and step by step)

    Returns
    -------
    KalmanResult
    """
    aiding = scenario.aiding if aiding is None else aiding
    if aiding is None or not isinstance(aiding, Aiding) or not aiding.measurements:
        raise KalmanError(f"scenario {scenario.name!r}: no aiding measurements (give an [aiding] table "
                          "or an Aiding)")
    sc = replace(scenario, aiding=aiding)        # validates the aiding against the scenario
    t = _times_for(sc, times)
    schedule = update_schedule(aiding, float(min(sc.duration, t[-1])))
    kw: dict[str, Any] = dict(formulation=formulation, method=method, step=step, quad_nodes=quad_nodes,
                              progress=progress, keep_covariance=False)     # the output variances are used
    truth = ErrorModel(sc, formulation)
    fm = aiding.filter
    var_f = flog = None
    if fm.is_truth and all(m.filter_sigma is None for m in aiding.measurements):
        events, _, log = _optimal_events(truth, schedule, aiding, assumed=False)
        res = propagate_scenario(sc, times=t, updates=events, **kw)
        consider = False
    else:
        fsc = filter_scenario(sc, fm)
        fmodel = ErrorModel(fsc, formulation)
        idx = embedding(truth, fmodel)
        events_f, gains, flog = _optimal_events(fmodel, schedule, aiding, assumed=True)
        rf = propagate_scenario(fsc, times=t, updates=events_f, **kw)
        var_f = rf.y_var
        del rf
        events, log = _consider_events(truth, schedule, aiding, gains, idx)
        res = propagate_scenario(sc, times=t, updates=events, **kw)
        consider = True
    var, y, used = cast(FloatArray, res.y_var), res.y, res.method      # the covariance is propagated
    del res
    var_u = y_u = None
    if unaided:
        ru = propagate_scenario(replace(sc, aiding=None), times=t, **kw)
        var_u, y_u = ru.y_var, ru.y
        del ru
    summary = tuple(x for x in sc.budget_times if np.any(np.abs(t - x) <= TIME_TOL))
    return KalmanResult(scenario=sc.name, time=t, var=var, y=y, updates=tuple(log), var_filter=var_f,
                        filter_updates=None if flog is None else tuple(flog), var_unaided=var_u,
                        y_unaided=y_u, measurements=aiding.measurements, consider=consider, method=used,
                        meta={"filter": _describe_filter(fm), "summary_times": summary,
                              "formulation": formulation, "vertical": sc.vertical.mode,
                              "latitude_deg": math.degrees(sc.latitude)})


@dataclass
class FixIntervalTable:
    """Horizontal 1-sigma with position fixes every N hours (rows) at chosen
    times (columns), from :func:`fix_interval_table`.

    Attributes
    ----------
    scenario : str
    sigma : float, m, fix noise 1-sigma per axis
    times : tuple of s
    rows : list of dicts: ``interval_s`` (None: no fixes), ``sigma_m``
        (tuple, true horizontal 1-sigma just before a fix due at each time),
        ``peak_m`` (largest up to the last time), ``filter_m`` (the filter's
        belief, consider runs) and ``n_fixes``
    filter : str, the filter model
    """
    scenario: str
    sigma: float
    times: tuple[float, ...]
    rows: list[dict[str, Any]]
    filter: str = "the true model (optimal filter)"

    def _label(self, r: Mapping[str, Any]) -> str:
        return "none (free inertial)" if r["interval_s"] is None else f"every {_fmt_time(r['interval_s'])}"

    def _cells(self) -> tuple[bool, list[list[float]], list[float], list[float | None]]:
        """(consider, sigma rows, peaks, filter beliefs at the last time), m,
        round-off printed as 0 (:mod:`rinscov.display`, scale the table's largest value)."""
        from ..display import round_off, unit_floor
        consider = any(r.get("filter_m") is not None for r in self.rows)
        sig = np.array([r["sigma_m"] for r in self.rows], dtype=float)
        peak = np.array([r["peak_m"] for r in self.rows], dtype=float)
        filt = [None if r.get("filter_m") is None else float(r["filter_m"][-1]) for r in self.rows]
        scale = float(max(np.max(np.abs(sig), initial=0.0), np.max(np.abs(peak), initial=0.0)))
        floor = unit_floor("m")
        shown_f = round_off([math.nan if f is None else f for f in filt], scale, floor)
        return (consider, [list(map(float, x)) for x in round_off(sig, scale, floor)],
                [float(x) for x in round_off(peak, scale, floor)],
                [None if f is None else float(x) for f, x in zip(filt, shown_f)])

    def to_text(self) -> str:
        """Terminal table (headers in words with units, round-off printed as 0)."""
        from ..display import text_table
        consider, sig, peak, filt = self._cells()
        lines = [f"{self.scenario!r}: horizontal 1-sigma (DRMS) with position fixes "
                 f"(sigma {self.sigma:g} m per axis); the value just before a fix due at that time",
                 f"filter model: {self.filter}", ""]
        headers = ["position fixes"] + [f"at {_fmt_time(t)} [m]" for t in self.times] + ["peak [m]"]
        if consider:
            headers.append(f"filter believes at {_fmt_time(self.times[-1])} [m]")
        rows = []
        for r, s, p, f in zip(self.rows, sig, peak, filt):
            row = [self._label(r)] + [f"{v:.4g}" for v in s] + [f"{p:.4g}"]
            if consider:
                row.append("-" if f is None else f"{f:.4g}")
            rows.append(row)
        lines += text_table(headers, rows, width=12)
        return "\n".join(lines) + "\n"

    def to_markdown(self) -> str:
        """Markdown table (m, and n mile for the last time; round-off printed as 0)."""
        consider, sig, peak, filt = self._cells()
        cols = ["position fixes"] + [f"{_fmt_time(t)} [m]" for t in self.times] + [
            f"{_fmt_time(self.times[-1])} [n mile]", "peak [m]"] + (["filter believes [m]"] if consider else [])
        lines = [f"`{self.scenario}`: horizontal 1-sigma (DRMS) with position fixes of {self.sigma:g} m "
                 f"(1-sigma per axis), just before a fix due at that time. Filter model: {self.filter}.", "",
                 "| " + " | ".join(cols) + " |", "|---|" + "---:|" * (len(cols) - 1)]
        for r, s, p, f in zip(self.rows, sig, peak, filt):
            cells = [self._label(r)] + [f"{v:.4g}" for v in s] + [f"{s[-1] / earth.NMI:.3g}", f"{p:.4g}"]
            if consider:
                cells.append("-" if f is None else f"{f:.4g}")
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"


def fix_interval_table(scenario: Scenario,
                       intervals: Sequence[float | None] = (None, 86400.0, 43200.0, 28800.0, 14400.0, 7200.0, 3600.0),
                       sigma: float = 10.0, times: Iterable[float] | None = None, grid: float = 600.0,
                       filter_model: FilterModel | None = None, method: str = "auto",
                       progress: Callable[[int, int], object] | None = None) -> FixIntervalTable:
    """Horizontal 1-sigma of a scenario with periodic position fixes.

    Parameters
    ----------
    scenario : rinscov.scenario.Scenario (its own aiding is not used)
    intervals : fix intervals, s (None: no fixes); fixes at N, 2 N, ...
    sigma : m, 1-sigma per axis of a fix
    times : s (default ``scenario.budget_times``: 1 h, 24 h, 72 h)
    grid : s, spacing of the grid on which the peak is sought
    filter_model : rinscov.scenario.FilterModel or None (optimal filter)
    method : propagation method
    progress : callable (done, total) or None
        Called after each interval's run.

    Returns
    -------
    FixIntervalTable
    """
    times = tuple(sorted(float(t) for t in (scenario.budget_times if times is None else times)))
    end = max(times)
    sc = replace(scenario, duration=max(scenario.duration, end),
                 aiding=None)
    tg = np.unique(np.concatenate([np.arange(0.0, end + 1e-9, grid), times]))
    fm = filter_model if filter_model is not None else FilterModel()
    rows: list[dict[str, Any]] = []
    for k, N in enumerate(intervals):
        if N is None:
            r = propagate_scenario(sc, times=tg, method=method)
            hz = cast(FloatArray, r.horizontal_sigma)        # the covariance is propagated
            del r
            sig = tuple(float(hz[np.argmin(np.abs(tg - t))]) for t in times)
            rows.append({"interval_s": None, "sigma_m": sig, "peak_m": float(np.max(hz)), "filter_m": None,
                         "n_fixes": 0})
        else:
            aid = Aiding((Measurement("position", float(sigma), float(N)),), filter=fm)
            res = kalman_scenario(sc, aid, times=tg, unaided=False, method=method)
            sig = tuple(res.horizontal_at(t) for t in times)
            fb = tuple(res.horizontal_at(t, "filter") for t in times) if res.consider else None
            rows.append({"interval_s": float(N), "sigma_m": sig, "peak_m": res.peak_horizontal(end),
                         "filter_m": fb, "n_fixes": len(res.updates)})
        if progress is not None:
            progress(k + 1, len(intervals))
    return FixIntervalTable(scenario=scenario.name, sigma=float(sigma), times=times, rows=rows,
                            filter=_describe_filter(fm))
