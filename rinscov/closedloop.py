"""A real error-state Kalman filter, closed around the nonlinear truth.

The covariance analysis (:mod:`rinscov.linear.kalman`) predicts what an
error-state filter achieves; this module runs one.  The navigation is the
truth simulator's (:class:`rinscov.truth.simulate.TruthRun`, on the fused
stopped-IMU data as in any truth run); the filter is the linear error model
of the scenario as the filter assumes it
(:func:`rinscov.linear.kalman.filter_scenario`, in the psi or phi form), and
its measurements are made from the truth with their own seeded noise.

The loop (feedback form, ``docs/kalman.md`` section 6)
------------------------------------------------------
Between updates the filter propagates its covariance with its own model,
``P <- Phi P Phi^T + Q`` (:func:`rinscov.linear.propagate.run`, the same
propagation as the analysis).  Its estimate of the error needs no
propagation: every update is fed back in full, so the estimate is zero
again right after it and stays zero until the next.  At an update time
``t_k`` (a sample boundary of the truth run):

1. the truth run is advanced to ``t_k``;
2. each measurement is made: a position fix ``p_fix = p_true + v`` gives the
   residual ``z = p_nav - p_fix`` (east and north, m, along the ellipsoid at
   the true position), a depth ``z = h_nav - (h_true + v)``, zero velocity
   ``z = v_nav - 0 - v``, a velocity log / DVL ``z = v_log - C_hat_bn v_nav
   + v`` (m/s, log axes: the log as the truth makes it, scale, misalignment,
   bias, current and lever arm included, against the navigator's own
   velocity and attitude); ``v`` is normal with the scenario's true sigma
   (a log without a sigma: its white-noise density over the interval, the
   mean of its white noise over the interval), drawn from the run's own
   generator;
3. ``S = H P H^T + R_f`` (``H`` the model's rows for the measurement, ``R_f``
   the noise the filter assumes), ``NIS = z^T S^-1 z``; with a gate, a
   measurement set whose NIS exceeds the chi-square quantile of its
   dimension is rejected (no update, counted);
4. ``x_hat = K z`` with ``K = P H^T S^-1`` and the Joseph-form posterior
   ``P+ = (I - K H) P (I - K H)^T + K R_f K^T``; a measurement with
   ``reset`` takes ``K = H^T (H H^T)^-1`` instead (the navigation takes the
   fix as it is);
5. reset: the navigation state is corrected by the navigation part of
   ``x_hat`` (:meth:`TruthRun.correct`; psi states are mapped to phi states
   first), the estimated sensor errors are subtracted from the sensor
   outputs from now on (:meth:`TruthRun.compensate`), and the estimate is
   set to zero.

Because a linear filter's gains do not depend on its measurements, the
covariances are those of the analysis exactly as long as nothing is
rejected; the point of the run is the *true* error, which comes from the
nonlinear truth: NEES ``e^T P^-1 e`` of the true estimation error ``e``
(the truth's error in the filter's states) against the filter's ``P``, and
NIS, both with chi-square bounds over a Monte Carlo.

What the filter can reset today: the nine navigation states, per IMU the
30 constant sensor terms and the Gauss-Markov bias states, and the velocity
log's constants and sea current (:meth:`TruthRun.compensate_log`).  A
filter model with damping-loop (internal damping), lever-arm or mounting
states is refused with a clear error: their resets are not written yet.
"""
import math
import re
import time as _time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from scipy import stats

from .checks import FloatArray
from .display import duration_text, text_table
from .errors import RinscovError
from .imu import OFF_DIAGONAL
from .linear.errormodel import ErrorModel
from .linear.kalman import (
    MeasurementMatrices,
    filter_scenario,
    joseph,
    measured_rows,
    reset_gain,
    update_schedule,
)
from .linear.propagate import UpdateEvent, run
from .scenario import Aiding, Scenario
from .truth.config import TruthConfig
from .truth.results import TruthResult
from .truth.simulate import TruthRun

SUPPORTED_KINDS = ("position", "depth", "zero_velocity", "velocity_log")
"""Measurements the truth filter makes."""
SAMPLE_TOL = 1e-6        # samples: how far an update time may sit from the sample grid


class ClosedLoopError(RinscovError):
    """An aided truth run that cannot be done as asked; the message says why."""


@dataclass(frozen=True)
class FilterRun:
    """One truth run with the closed-loop filter.

    Attributes
    ----------
    truth : TruthResult, the navigation errors (after feedback; a row at an
        update time holds the error just after it)
    time : (K,) s, update times
    kinds : tuple of str, the measurements of each update ("position+depth")
    accepted : (K,) bool, the update passed the gate (always True without one)
    nis : (K,) normalised innovation squared ``z^T S^-1 z``
    dof : (K,) int, measurement dimension
    error_prior, error_post : (K, n_f) true estimation error of the
        filter's states just before and just after each update (SI units of
        the states; the estimate before an update is zero, so the prior
        error is the true error state)
    P_prior, P_post : (K, 9, 9) the filter's own covariance of the nine
        navigation states there
    var_prior, var_post : (K, n_f) the filter's own variance of every state
    states : tuple of str, the filter's state names
    """
    truth: TruthResult
    time: FloatArray
    kinds: tuple[str, ...]
    accepted: np.ndarray
    nis: FloatArray
    dof: np.ndarray
    error_prior: FloatArray
    error_post: FloatArray
    P_prior: FloatArray
    P_post: FloatArray
    var_prior: FloatArray
    var_post: FloatArray
    states: tuple[str, ...]
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def rejected(self) -> int:
        """Number of measurement sets the gate rejected."""
        return int(np.sum(~self.accepted))

    def to_text(self, max_rows: int = 12) -> str:
        """The updates as a table (every one, or ``max_rows`` spread over the run)."""
        pick = _picks(len(self.time), max_rows)
        hz = [np.hypot(e[:, 6], e[:, 7]) for e in (self.error_prior, self.error_post)]
        sg = [np.sqrt(v[:, 6] + v[:, 7]) for v in (self.var_prior, self.var_post)]
        rows = [[duration_text(self.time[k]), self.kinds[k], f"{hz[0][k]:.1f}", f"{hz[1][k]:.1f}",
                 f"{sg[0][k]:.1f}", f"{sg[1][k]:.1f}", f"{self.nis[k]:.2f} ({self.dof[k]})",
                 "yes" if self.accepted[k] else "rejected"] for k in pick]
        heads = ["time", "measurement", "horizontal error before [m]", "horizontal error after [m]",
                 "filter 1-sigma before [m]", "filter 1-sigma after [m]", "NIS (dof)", "used"]
        lines = text_table(heads, rows, left=2, indent="  ", width=11)
        if len(pick) < len(self.time):
            lines.append(f"  ({len(pick)} of {len(self.time)} updates shown)")
        gate = self.metadata.get("gate")
        lines.append(f"  horizontal: the length of the (east, north) error; 1-sigma: sqrt of the filter's east + north "
                     f"variance (DRMS); gate: {'none' if gate is None else f'{gate:g}'}, "
                     f"{self.rejected} of {len(self.time)} rejected")
        return "\n".join(lines)


@dataclass(frozen=True)
class _Step:
    """One update of the filter's recursion: measurement matrix ``H`` (m, n),
    assumed noise ``R`` (m, m), prior ``P_prior``, ``S^-1`` (m, m), gain
    ``K`` (n, m) and Joseph posterior ``P_post``."""
    time: float
    H: FloatArray
    R: FloatArray
    P_prior: FloatArray
    S_inv: FloatArray
    K: FloatArray
    P_post: FloatArray

    @classmethod
    def make(cls, t: float, H: FloatArray, R: FloatArray, P: FloatArray,
             reset: ErrorModel | None = None) -> "_Step":
        """The step at ``t`` from the prior ``P``: the optimal gain, or with
        ``reset`` (the filter's model) the reset gain
        :func:`rinscov.linear.kalman.reset_gain`."""
        S = H @ P @ H.T + R
        S_inv: FloatArray = np.asarray(np.linalg.inv(0.5 * (S + S.T)), dtype=float)
        K = reset_gain(reset, H, t) if reset is not None else P @ H.T @ S_inv
        return cls(float(t), H, R, P.copy(), S_inv, K, joseph(P, K, H, R))


def _check_model(model: ErrorModel, aiding: Aiding) -> None:
    """Refuse what the truth filter cannot yet make or reset, with the reason."""
    bad = [m.kind for m in aiding.measurements if m.kind not in SUPPORTED_KINDS]
    if bad:
        raise ClosedLoopError(f"the truth filter cannot make a {bad[0]} measurement yet (it makes "
                              f"{', '.join(SUPPORTED_KINDS)}); 'rinscov kalman' analyses it")
    if model.n_nav != 9:
        raise ClosedLoopError("the truth filter cannot reset damping-loop states yet (the scenario's "
                              "navigation damps a loop); 'rinscov kalman' analyses it")
    odd = [s for s in model.states[9:] if any(m in s for m in (".lever_", ".mount_", ".tt_", "_g_", "_k2_", "_temp_"))
           or re.search(r"\.(gyro|accel)_fl\d+_", s)]
    if odd:
        raise ClosedLoopError(f"the truth filter cannot reset the state {odd[0]!r} yet; "
                              "'rinscov kalman' analyses it")


class ClosedLoop:
    """The filter of a scenario and its truth configuration, ready to run.

    Parameters
    ----------
    scenario : rinscov.scenario.Scenario, with ``[aiding]``
    config : TruthConfig, the truth run (its IMU errors are the true ones:
        a Monte Carlo replaces them run by run)
    formulation : {"psi", "phi"}, the filter's error states
    gate : float or None, probability of the chi-square gate (e.g. 0.999:
        a measurement set whose NIS exceeds the 99.9 % quantile is rejected);
        None: the scenario's ``aiding.gate`` (None there: every measurement
        is used)
    """

    def __init__(self, scenario: Scenario, config: TruthConfig, formulation: str = "psi",
                 gate: float | None = None) -> None:
        aiding = scenario.aiding
        if aiding is None or not aiding.measurements:
            raise ClosedLoopError(f"scenario {scenario.name!r} has no aiding measurements ([aiding])")
        gate = aiding.gate if gate is None else gate
        if gate is not None and not 0.0 < gate < 1.0:
            raise ClosedLoopError(f"the gate is a probability in (0, 1), got {gate!r}")
        if abs(config.duration - scenario.duration) > 1e-9 * max(1.0, scenario.duration):
            raise ClosedLoopError(f"the truth run lasts {config.duration:g} s, the scenario {scenario.duration:g} s")
        self.scenario, self.config, self.aiding, self.gate = scenario, config, aiding, gate
        fm = aiding.filter
        fsc = scenario if fm.is_truth else filter_scenario(scenario, fm)
        self.model = ErrorModel(fsc, formulation)
        _check_model(self.model, aiding)
        self.formulation = formulation
        self.meas = MeasurementMatrices(self.model, aiding)
        self.schedule = update_schedule(aiding, scenario.duration)
        fs = config.sample_rate
        for t, _ in self.schedule:
            if abs(t * fs - round(t * fs)) > SAMPLE_TOL:
                raise ClosedLoopError(f"an update at {t:.12g} s falls inside a sample interval at {fs:g} Hz")
        self.P0 = np.diag(self.model.initial_sigma() ** 2)
        self.imu_layout = self.model.imu_layout
        self._plan: list[_Step] | None = None

    # ------------------------------------------------------ the recursion
    def plan(self) -> list["_Step"]:
        """The filter's covariance recursion when every measurement is used
        (computed once, then shared by every run: a linear filter's gains do
        not depend on its measurements): one :class:`_Step` per update."""
        if self._plan is None:
            steps: list[_Step] = []
            events = []
            for t, which in self.schedule:
                def apply(tu: float, x: FloatArray, P: FloatArray,
                          which: tuple[int, ...] = which) -> tuple[FloatArray, FloatArray]:
                    H, R = self.meas.stacked(tu, which, assumed=True)
                    st = _Step.make(tu, H, R, P, self._reset(which))
                    steps.append(st)
                    return x, st.P_post
                events.append(UpdateEvent(t, apply))
            self._propagate(events)
            self._plan = steps
        return self._plan

    def _reset(self, which: tuple[int, ...]) -> ErrorModel | None:
        """The model, when the measurements ``which`` reset (None: they are filtered)."""
        return self.model if self.aiding.measurements[which[0]].reset else None

    def _propagate(self, events: list[UpdateEvent]) -> None:
        times = np.array(sorted({0.0, self.scenario.duration} | {t for t, _ in self.schedule}))
        run(self.model, times, np.zeros((self.model.n, 1)), [self.P0], updates=events, sink=lambda *a: None)

    # ------------------------------------------------------------ one run
    def run(self, config: TruthConfig | None = None, seed_sequence: np.random.SeedSequence | None = None,
            progress: Callable[[int, int], object] | None = None) -> FilterRun:
        """One aided truth run.

        Parameters
        ----------
        config : TruthConfig or None, the truth (default the one given at
            construction; a Monte Carlo passes its drawn errors)
        seed_sequence : SeedSequence or None, the run's noise (the
            measurement noise takes the child after the IMUs' and the log's)
        progress : callable ``progress(done, total)`` (samples) or None
        """
        t_wall = _time.perf_counter()
        cfg = self.config if config is None else config
        uses_log = any(m.kind == "velocity_log" for m in self.aiding.measurements)
        truth = TruthRun(cfg, seed_sequence, log_measured=uses_log)
        rng = np.random.Generator(np.random.PCG64(truth.seed_sequence.spawn(1)[0]))
        n_f = self.model.n
        K_upd = len(self.schedule)
        rec: dict[str, Any] = dict(accepted=np.ones(K_upd, bool), nis=np.zeros(K_upd), dof=np.zeros(K_upd, int),
                                   e_prior=np.zeros((K_upd, n_f)), e_post=np.zeros((K_upd, n_f)),
                                   P_prior=np.zeros((K_upd, 9, 9)), P_post=np.zeros((K_upd, 9, 9)),
                                   var_prior=np.zeros((K_upd, n_f)), var_post=np.zeros((K_upd, n_f)))
        comp = [{s: np.zeros(15) for s in ("gyro", "accel")} for _ in cfg.imus] + [{"log": np.zeros(7)}]
        true_params = [{"gyro": imu.gyro.deterministic, "accel": imu.accel.deterministic} for imu in cfg.imus]
        true_params.append({"log": cfg.log.constants if cfg.log is not None else np.zeros(7)})
        sigmas_true = [self._true_sigmas(i, cfg) for i in range(len(self.aiding.measurements))]
        plan = self.plan()

        def update(k: int, st: "_Step") -> bool:
            """Update ``k`` with the covariance of ``st``; False when the gate rejects it."""
            tu, which = self.schedule[k]
            truth.advance(int(round(tu * truth.fs)), progress)
            e = truth.errors()
            rec["e_prior"][k] = self._true_state(e, tu, truth, comp, true_params)
            z = np.concatenate([self._residual(e, i, truth) + sigmas_true[i] * rng.standard_normal(
                                len(sigmas_true[i])) for i in which])
            nis = float(z @ st.S_inv @ z)
            rec["nis"][k], rec["dof"][k] = nis, len(z)
            rec["P_prior"][k], rec["var_prior"][k] = st.P_prior[:9, :9], np.diag(st.P_prior)
            ok = self.gate is None or nis <= stats.chi2.ppf(self.gate, len(z))
            if ok:
                self._feedback(st.K @ z, tu, truth, comp)
                truth.rerecord()
            P_post = st.P_post if ok else st.P_prior
            rec["accepted"][k] = ok
            rec["P_post"][k], rec["var_post"][k] = P_post[:9, :9], np.diag(P_post)
            rec["e_post"][k] = self._true_state(truth.errors(), tu, truth, comp, true_params)
            return ok

        if self.gate is None:
            for k, st in enumerate(plan):
                update(k, st)
        else:
            # a rejection changes the covariance from then on: the run propagates its own
            events = []
            for k, (t, _) in enumerate(self.schedule):
                def apply(tu: float, x: FloatArray, P: FloatArray, k: int = k) -> tuple[FloatArray, FloatArray]:
                    st = _Step.make(tu, plan[k].H, plan[k].R, P, self._reset(self.schedule[k][1]))
                    return x, (st.P_post if update(k, st) else P)
                events.append(UpdateEvent(t, apply))
            self._propagate(events)
        truth.advance(cfg.n_samples, progress)
        wall = _time.perf_counter() - t_wall
        kinds = tuple("+".join(self.aiding.measurements[i].kind for i in w) for _, w in self.schedule)
        return FilterRun(truth=truth.result(wall), time=np.array([t for t, _ in self.schedule]), kinds=kinds,
                         accepted=rec["accepted"], nis=rec["nis"], dof=rec["dof"], error_prior=rec["e_prior"],
                         error_post=rec["e_post"], P_prior=rec["P_prior"], P_post=rec["P_post"],
                         var_prior=rec["var_prior"], var_post=rec["var_post"], states=self.model.states,
                         metadata={"formulation": self.formulation, "gate": self.gate, "wall_time": wall})

    # ------------------------------------------------------- the pieces
    def _true_sigmas(self, i: int, config: TruthConfig) -> FloatArray:
        """The true noise sigma of measurement ``i``, per axis."""
        m = self.aiding.measurements[i]
        if m.kind == "velocity_log":
            if m.sigma is not None:
                return np.full(3, float(m.sigma))
            log = config.log
            if log is None:
                raise ClosedLoopError("a velocity-log measurement needs the truth's velocity log")
            return np.asarray(log.noise, dtype=float) / np.sqrt(m.interval)
        return np.full(len(measured_rows(self.model, m.kind)), float(m.sigma or 0.0))

    def _residual(self, e: FloatArray, i: int, truth: TruthRun) -> FloatArray:
        """Noise-free residual of measurement ``i`` (the model's sign: position,
        depth and zero velocity computed minus measured, the log measured minus
        computed), from a truth error row or the truth's log."""
        kind = self.aiding.measurements[i].kind
        if kind == "velocity_log":
            return truth.log_residual()
        # OUTPUTS order: position E N U (row columns 1-3), velocity E N U (4-6)
        return np.array([e[1 + r] for r in measured_rows(self.model, kind)])

    def _true_state(self, e: FloatArray, t: float, truth: TruthRun, comp: Sequence[dict[str, FloatArray]],
                    true_params: Sequence[dict[str, FloatArray]]) -> FloatArray:
        """The truth's error in the filter's states (n_f,): navigation from
        the error row, sensor terms as the true values less the compensation."""
        x = np.zeros(self.model.n)
        phi, dv, dr = e[7:10], e[4:7], e[1:4]
        if self.formulation == "psi":
            M = self.model.dtheta_matrix(t)
            dth = M @ dr
            x[0:3] = phi - dth
            x[3:6] = dv - np.cross(self.model.trajectory.v_n, dth)
            x[6:9] = dr
        else:
            x[0:3], x[3:6], x[6], x[7], x[8] = phi, dv, e[10], e[11], e[3]
        for k, lay in enumerate(self.imu_layout):
            for s in ("gyro", "accel"):
                x[lay[s]] = true_params[k][s] - comp[k][s]
                if lay[s + "_gm"] is not None:
                    x[lay[s + "_gm"]] = truth.markov_state(k, s)
        if self.model.log is not None:
            x[self.model.log_layout["constants"]] = true_params[-1]["log"] - comp[-1]["log"]
            if self.model.log_layout["current"] is not None:
                x[self.model.log_layout["current"]] = truth.log_current()
        return x

    def _feedback(self, dx: FloatArray, t: float, truth: TruthRun, comp: Sequence[dict[str, FloatArray]]) -> None:
        """Reset the navigation and compensate the sensors by the estimate ``dx``."""
        nav = self.model.psi_to_phi(t) @ dx[:9] if self.formulation == "psi" else dx[:9]
        truth.correct(nav[0:3], nav[3:6], float(nav[6]), float(nav[7]), float(nav[8]))
        for k, lay in enumerate(self.imu_layout):
            for s in ("gyro", "accel"):
                th = dx[lay[s]]
                mis = np.zeros((3, 3))
                for c, (i, j) in enumerate(OFF_DIAGONAL):
                    mis[i, j] = th[9 + c]
                truth.compensate(k, s, bias=th[0:3], scale=th[3:6], asym=th[6:9], misalignment=mis)
                comp[k][s] += th
                if lay[s + "_gm"] is not None:
                    truth.compensate_markov(k, s, dx[lay[s + "_gm"]])
        if self.model.log is not None and truth.lgp.shape[0] > 1:
            lc = dx[cast(slice, self.model.log_layout["constants"])]
            cur = self.model.log_layout["current"]
            truth.compensate_log(float(lc[0]), lc[1:4], lc[4:7], dx[cur] if cur is not None else None)
            comp[-1]["log"] += lc


# ============================================================ Monte Carlo


@dataclass(frozen=True)
class _Runner:
    """The Monte Carlo's runner (:data:`rinscov.truth.montecarlo.Runner`):
    draws the initial navigation errors (each stated value used as a sigma,
    attitude then velocity then position, after the sensor draws) and runs
    the closed loop; keeps what the statistics need."""
    scenario: Scenario
    config: TruthConfig
    formulation: str
    gate: float | None
    token: str

    def __call__(self, config: TruthConfig, rng: np.random.Generator,
                 noise_ss: np.random.SeedSequence) -> tuple[TruthResult, dict[str, Any]]:
        z = rng.standard_normal(9)
        ini = [np.asarray(getattr(config, f"initial_{k}_error"), float) for k in ("attitude", "velocity", "position")]
        drawn = config.replace(initial_attitude_error=tuple(ini[0] * z[0:3]),
                               initial_velocity_error=tuple(ini[1] * z[3:6]),
                               initial_position_error=tuple(ini[2] * z[6:9]))
        cl = _LOOPS.get(self.token)
        if cl is None:          # once per process: the filter's recursion is shared by the runs
            _LOOPS.clear()
            cl = _LOOPS[self.token] = ClosedLoop(self.scenario, self.config, self.formulation, self.gate)
        fr = cl.run(drawn, noise_ss)
        keep = dict(time=fr.time, kinds=fr.kinds, accepted=fr.accepted, nis=fr.nis, dof=fr.dof,
                    error_prior=fr.error_prior, error_post=fr.error_post, P_prior=fr.P_prior, P_post=fr.P_post,
                    var_prior=fr.var_prior, var_post=fr.var_post, states=fr.states, wall=fr.metadata["wall_time"])
        return fr.truth, keep


_LOOPS: dict[str, ClosedLoop] = {}
"""The closed loop of the Monte Carlo running in this process (by its token)."""


@dataclass(frozen=True)
class Band:
    """A Monte Carlo statistic per update time with its two-sided 95 % band
    under the hypothesis that the filter's covariance is the true one."""
    value: FloatArray
    lower: FloatArray
    upper: FloatArray

    @property
    def inside(self) -> np.ndarray:
        return (self.value >= self.lower) & (self.value <= self.upper)


@dataclass(frozen=True)
class AidedMonteCarlo:
    """N closed-loop truth runs of one aided scenario.

    Attributes
    ----------
    runs : MonteCarloResult, the navigation errors of every run (after feedback)
    time : (K,) s, update times; kinds : the measurements of each
    accepted : (N, K) bool; nis : (N, K); dof : (K,) int
    error_prior, error_post : (N, K, n_f) true estimation errors
    P_prior, P_post : (N, K, 9, 9) the filter's navigation covariance
    var_prior, var_post : (N, K, n_f) the filter's variance of every state
    states : the filter's state names
    run_seconds : (N,) wall time of each run, s
    """
    runs: Any
    time: FloatArray
    kinds: tuple[str, ...]
    accepted: np.ndarray
    nis: FloatArray
    dof: np.ndarray
    error_prior: FloatArray
    error_post: FloatArray
    P_prior: FloatArray
    P_post: FloatArray
    var_prior: FloatArray
    var_post: FloatArray
    states: tuple[str, ...]
    run_seconds: FloatArray
    gate: float | None = None

    @property
    def n_runs(self) -> int:
        return int(self.nis.shape[0])

    def largest_horizontal(self) -> FloatArray:
        """Each run's largest horizontal position error over the mission, m,
        (N,): at the output times and just before each update."""
        E = self.runs.errors                                     # (N, n_t, 9) at the output times
        out = np.max(np.hypot(E[:, :, 0], E[:, :, 1]), axis=1)
        before = np.max(np.hypot(self.error_prior[:, :, 6], self.error_prior[:, :, 7]), axis=1)
        return np.maximum(out, before)

    def nav_index(self) -> np.ndarray:
        """The navigation states with a variance (a fixed vertical channel
        holds dv_U and dr_U at zero, so they are left out), indices in 0..8."""
        d = np.min(np.diagonal(np.concatenate([self.P_prior, self.P_post], axis=1), axis1=2, axis2=3),
                   axis=(0, 1))
        return np.flatnonzero(d > 0.0)

    def nees(self, side: str = "prior", index: Sequence[int] | None = None, alpha: float = 0.05) -> Band:
        """Mean NEES over the runs of the navigation states (``index`` into
        0..8, default :meth:`nav_index`) at each update, just before
        (``side="prior"``) or after it, each run against its filter's
        covariance; band ``chi2(N d) / N`` (Bar-Shalom et al. 2001, sec. 5.4)."""
        ix = self.nav_index() if index is None else np.asarray(index)
        e = (self.error_prior if side == "prior" else self.error_post)[:, :, ix]
        P = (self.P_prior if side == "prior" else self.P_post)[:, :, ix[:, None], ix[None, :]]
        vals = np.einsum("nki,nki->nk", e, np.linalg.solve(P, e[..., None])[..., 0])
        N, d = self.n_runs, len(ix)
        lo, hi = stats.chi2.ppf(alpha / 2, N * d) / N, stats.chi2.ppf(1 - alpha / 2, N * d) / N
        K = vals.shape[1]
        return Band(vals.mean(axis=0), np.full(K, lo), np.full(K, hi))

    def nis_band(self, alpha: float = 0.05) -> Band:
        """Mean NIS over the runs at each update, band ``chi2(N m) / N``."""
        N = self.n_runs
        m = self.dof.astype(float)
        return Band(self.nis.mean(axis=0), stats.chi2.ppf(alpha / 2, N * m) / N,
                    stats.chi2.ppf(1 - alpha / 2, N * m) / N)

    def horizontal_rms(self, side: str = "prior", predicted: FloatArray | None = None,
                       alpha: float = 0.05) -> Band:
        """Monte Carlo RMS of the horizontal position error (DRMS, m) at each
        update, with the band in which it falls with probability ``1 -
        alpha`` when the errors are Gaussian with the 2x2 east-north
        covariance ``predicted`` (K, 2, 2) (default the filter's own, run 0):
        the sum of squares is then a weighted chi-square, taken as a scaled
        chi-square with the same mean and variance (Satterthwaite), exact for
        a circular covariance."""
        e = (self.error_prior if side == "prior" else self.error_post)[:, :, 6:8]
        rms = np.sqrt(np.mean(np.sum(e * e, axis=2), axis=0))
        if predicted is None:
            predicted = (self.P_prior if side == "prior" else self.P_post)[0][:, 6:8, 6:8]
        tr = np.trace(predicted, axis1=1, axis2=2)
        tr2 = np.einsum("kij,kji->k", predicted, predicted)
        nu = self.n_runs * tr * tr / tr2          # dof of N runs' sum of squares
        lo = np.sqrt(tr * stats.chi2.ppf(alpha / 2, nu) / nu)
        hi = np.sqrt(tr * stats.chi2.ppf(1 - alpha / 2, nu) / nu)
        return Band(rms, lo, hi)


def _picks(n: int, max_rows: int) -> list[int]:
    return list(range(n)) if n <= max_rows else sorted(set(np.linspace(0, n - 1, max_rows).round().astype(int)))


def aided_summary(mc: AidedMonteCarlo, predicted: dict[str, FloatArray] | None = None, max_rows: int = 12) -> str:
    """The Monte Carlo of the real filter against its own covariance and,
    for a mismatched filter, against the covariance analysis.

    Parameters
    ----------
    mc : AidedMonteCarlo
    predicted : {"prior": (K, 2), "post": (K, 2)} east and north variances
        the analysis predicts for the true errors (m^2), or None (an optimal
        filter: the analysis is the filter's own recursion)
    max_rows : int, updates shown
    """
    pick = _picks(len(mc.time), max_rows)
    own = {s: (mc.P_prior if s == "prior" else mc.P_post)[0][:, 6:8, 6:8] for s in ("prior", "post")}
    pred = {s: (own[s] if predicted is None else np.array([np.diag(v) for v in predicted[s]]))
            for s in ("prior", "post")}
    rms = {s: mc.horizontal_rms(s, predicted=pred[s]) for s in ("prior", "post")}
    nees = {s: mc.nees(s) for s in ("prior", "post")}
    nis = mc.nis_band()

    def sig(P: FloatArray) -> FloatArray:
        return np.sqrt(P[:, 0, 0] + P[:, 1, 1])

    def flag(b: Band, k: int) -> str:
        return "" if b.inside[k] else " *"
    rows = []
    for k in pick:
        r = [duration_text(mc.time[k])]
        for s in ("prior", "post"):
            r += [f"{rms[s].value[k]:.1f}{flag(rms[s], k)}", f"{sig(own[s])[k]:.1f}"]
            if predicted is not None:
                r.append(f"{sig(pred[s])[k]:.1f}")
        r += [f"{nees['prior'].value[k]:.2f}{flag(nees['prior'], k)}", f"{nees['post'].value[k]:.2f}"
              f"{flag(nees['post'], k)}", f"{nis.value[k]:.2f}{flag(nis, k)}"]
        rows.append(r)
    heads = ["time"]
    for side in ("before", "after"):
        heads += [f"RMS {side} [m]", f"filter 1-sigma {side} [m]"] + (
            [f"analysis 1-sigma {side} [m]"] if predicted is not None else [])
    heads += ["NEES before", "NEES after", "NIS"]
    d = len(mc.nav_index())
    lines = text_table(heads, rows, left=1, indent="  ", width=10)
    if len(pick) < len(mc.time):
        lines.append(f"  ({len(pick)} of {len(mc.time)} updates shown)")
    n = mc.n_runs
    out = {s: int(np.sum(~nees[s].inside)) for s in ("prior", "post")}
    lines += [f"  RMS: of the horizontal position error over the {n} runs (DRMS), just before and just after "
              "each update; 1-sigma: sqrt(east + north variance)",
              f"  NEES: mean over the runs of e^T P^-1 e of the {d} navigation states with a variance, against "
              f"the filter's own P; 95 % band {nees['prior'].lower[0]:.2f} .. {nees['prior'].upper[0]:.2f} "
              f"(chi2({n} x {d}) / {n}); NIS: of the innovations, band {nis.lower[0]:.2f} .. {nis.upper[0]:.2f}",
              f"  * outside its 95 % band (RMS: the band of the {'analysis' if predicted is not None else 'filter'}'s "
              f"1-sigma); outside: NEES {out['prior']} before and {out['post']} after of {len(mc.time)} updates, "
              f"NIS {int(np.sum(~nis.inside))}, RMS {int(np.sum(~rms['prior'].inside))} and "
              f"{int(np.sum(~rms['post'].inside))} (about 5 % of a long run by chance)"]
    from .cep import cep
    e = mc.error_prior[:, -1, 6:8]
    hz = np.hypot(e[:, 0], e[:, 1])
    P_last = pred["prior"][-1]
    lines.append(f"  just before the last update ({duration_text(mc.time[-1])}): horizontal CEP50 / CEP95 "
                 f"{np.quantile(hz, 0.5):.1f} / {np.quantile(hz, 0.95):.1f} m over the runs, "
                 f"{cep(P_last, 0.5):.1f} / {cep(P_last, 0.95):.1f} m from the "
                 f"{'analysis' if predicted is not None else 'filter'}'s covariance ellipse "
                 f"(2DRMS {2 * math.sqrt(np.trace(P_last)):.1f} m)")
    peak = mc.largest_horizontal()
    lines.append(f"  largest horizontal error over the run (output times and just before each update): median "
                 f"{np.median(peak):.1f} m, 95th percentile {np.quantile(peak, 0.95):.1f} m over the runs")
    rej = int(np.sum(~mc.accepted))
    lines.append(f"  gate: {rej} of {mc.accepted.size} updates rejected" if rej or mc.gate is not None
                 else "  gate: none (every measurement used)")
    if predicted is None:
        lines.append("  the filter models the true errors: its covariance is the one 'rinscov kalman' predicts "
                     "(the same recursion)")
    return "\n".join(lines)


def monte_carlo_aided(scenario: Scenario, config: TruthConfig, n_runs: int, formulation: str = "psi",
                      gate: float | None = None, workers: int | None = None, scheduler: object | None = None,
                      progress: Callable[[int, int], object] | None = None,
                      seed: int | np.random.SeedSequence | None = None) -> AidedMonteCarlo:
    """N closed-loop truth runs (:class:`ClosedLoop`) with drawn sensor and
    initial errors, on the Monte Carlo machinery of
    :func:`rinscov.truth.montecarlo.monte_carlo` (same seeds, workers,
    clusters).

    Parameters
    ----------
    scenario : Scenario with ``[aiding]``; config : its TruthConfig
    n_runs : int; formulation : {"psi", "phi"}; gate : float or None
    workers, scheduler, progress, seed : as in ``monte_carlo``

    Returns
    -------
    AidedMonteCarlo
    """
    from .truth.montecarlo import monte_carlo
    cl = ClosedLoop(scenario, config, formulation, gate)     # refuses what it cannot run, before any run
    token = uuid.uuid4().hex
    _LOOPS.clear()
    _LOOPS[token] = cl
    mc = monte_carlo(config, n_runs, workers=workers, scheduler=scheduler, progress=progress, seed=seed,
                     runner=_Runner(scenario, config, formulation, gate, token))
    ex = mc.extra

    def st(key: str) -> FloatArray:
        return np.stack([r[key] for r in ex])
    return AidedMonteCarlo(runs=mc, time=ex[0]["time"], kinds=ex[0]["kinds"], accepted=st("accepted"),
                           nis=st("nis"), dof=ex[0]["dof"], error_prior=st("error_prior"),
                           error_post=st("error_post"), P_prior=st("P_prior"), P_post=st("P_post"),
                           var_prior=st("var_prior"), var_post=st("var_post"), states=ex[0]["states"],
                           run_seconds=np.array([r["wall"] for r in ex]), gate=cl.gate)


__all__ = ["AidedMonteCarlo", "Band", "ClosedLoop", "aided_summary", "ClosedLoopError", "FilterRun", "SUPPORTED_KINDS",
           "monte_carlo_aided"]
