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
   ``z = v_nav - 0 - v``; ``v`` is normal with the scenario's true sigma,
   drawn from the run's own generator;
3. ``S = H P H^T + R_f`` (``H`` the model's rows for the measurement, ``R_f``
   the noise the filter assumes), ``NIS = z^T S^-1 z``; with a gate, a
   measurement set whose NIS exceeds the chi-square quantile of its
   dimension is rejected (no update, counted);
4. ``x_hat = K z`` with ``K = P H^T S^-1`` and the Joseph-form posterior
   ``P+ = (I - K H) P (I - K H)^T + K R_f K^T``;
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

What the filter can reset today: the nine navigation states and, per IMU,
the 30 constant sensor terms and the Gauss-Markov bias states.  A filter
model with damping-loop, velocity-log or lever-arm states is refused with a
clear error (their resets are not written yet), as are velocity-log
measurements.
"""
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from scipy import stats

from .checks import FloatArray
from .errors import RinscovError
from .imu import OFF_DIAGONAL
from .linear.errormodel import ErrorModel
from .linear.kalman import _Measurements, filter_scenario, joseph, measured_rows, update_schedule
from .linear.propagate import UpdateEvent, run
from .scenario import Aiding, Scenario
from .truth.config import TruthConfig
from .truth.results import TruthResult
from .truth.simulate import TruthRun

SUPPORTED_KINDS = ("position", "depth", "zero_velocity")
"""Measurements the truth filter can make (a velocity log is not yet made from the truth)."""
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
    P_prior, P_post : (K, n_f, n_f) the filter's own covariance there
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
    states: tuple[str, ...]
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def rejected(self) -> int:
        """Number of measurement sets the gate rejected."""
        return int(np.sum(~self.accepted))


def _check_model(model: ErrorModel, aiding: Aiding) -> None:
    """Refuse what the truth filter cannot yet make or reset, with the reason."""
    bad = [m.kind for m in aiding.measurements if m.kind not in SUPPORTED_KINDS]
    if bad:
        raise ClosedLoopError(f"the truth filter cannot make a {bad[0]} measurement yet (it makes "
                              f"{', '.join(SUPPORTED_KINDS)}); 'rinscov kalman' analyses it")
    if model.n_nav != 9:
        raise ClosedLoopError("the truth filter cannot reset damping-loop states yet (the scenario's "
                              "navigation damps a loop); 'rinscov kalman' analyses it")
    odd = [s for s in model.states[9:] if s.startswith("log.") or ".lever_" in s]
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
        None: every measurement is used
    """

    def __init__(self, scenario: Scenario, config: TruthConfig, formulation: str = "psi",
                 gate: float | None = None) -> None:
        aiding = scenario.aiding
        if aiding is None or not aiding.measurements:
            raise ClosedLoopError(f"scenario {scenario.name!r} has no aiding measurements ([aiding])")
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
        self.meas = _Measurements(self.model, aiding)
        self.schedule = update_schedule(aiding, scenario.duration)
        fs = config.sample_rate
        for t, _ in self.schedule:
            if abs(t * fs - round(t * fs)) > SAMPLE_TOL:
                raise ClosedLoopError(f"an update at {t:.12g} s falls inside a sample interval at {fs:g} Hz")
        self.P0 = np.diag(self.model.initial_sigma() ** 2)
        self.imu_layout = self.model.imu_layout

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
        truth = TruthRun(cfg, seed_sequence)
        rng = np.random.Generator(np.random.PCG64(truth.seed_sequence.spawn(1)[0]))
        n_f = self.model.n
        K_upd = len(self.schedule)
        rec: dict[str, Any] = dict(accepted=np.ones(K_upd, bool), nis=np.zeros(K_upd), dof=np.zeros(K_upd, int),
                                   e_prior=np.zeros((K_upd, n_f)), e_post=np.zeros((K_upd, n_f)),
                                   P_prior=np.zeros((K_upd, n_f, n_f)), P_post=np.zeros((K_upd, n_f, n_f)))
        comp = [{s: np.zeros(15) for s in ("gyro", "accel")} for _ in cfg.imus]
        true_params = [{"gyro": imu.gyro.deterministic, "accel": imu.accel.deterministic} for imu in cfg.imus]
        sigmas_true = [self._true_sigmas(i) for i in range(len(self.aiding.measurements))]
        events = []
        for k, (t, which) in enumerate(self.schedule):
            def apply(tu: float, x: FloatArray, P: FloatArray, k: int = k,
                      which: tuple[int, ...] = which) -> tuple[FloatArray, FloatArray]:
                truth.advance(int(round(tu * truth.fs)), progress)
                e = truth.errors()
                rec["e_prior"][k] = self._true_state(e, tu, truth, comp, true_params)
                z = np.concatenate([self._residual(e, i) - sigmas_true[i] * rng.standard_normal(len(sigmas_true[i]))
                                    for i in which])
                H, R = self.meas.stacked(tu, which, assumed=True)
                S = H @ P @ H.T + R
                nis = float(z @ np.linalg.solve(S, z))
                rec["nis"][k], rec["dof"][k], rec["P_prior"][k] = nis, len(z), P
                if self.gate is not None and nis > stats.chi2.ppf(self.gate, len(z)):
                    rec["accepted"][k] = False
                    P_post = P
                else:
                    Kg = cast(FloatArray, np.linalg.solve(S, H @ P).T)
                    P_post = joseph(P, Kg, H, R)
                    self._feedback(Kg @ z, tu, truth, comp)
                    truth.rerecord()
                rec["P_post"][k] = P_post
                rec["e_post"][k] = self._true_state(truth.errors(), tu, truth, comp, true_params)
                return np.zeros_like(x), P_post
            events.append(UpdateEvent(t, apply, "+".join(self.aiding.measurements[i].kind for i in which)))
        times = np.array(sorted({0.0, cfg.duration} | {t for t, _ in self.schedule}))
        run(self.model, times, np.zeros((n_f, 1)), [self.P0], updates=events, sink=lambda *a: None)
        truth.advance(cfg.n_samples, progress)
        wall = _time.perf_counter() - t_wall
        kinds = tuple("+".join(self.aiding.measurements[i].kind for i in w) for _, w in self.schedule)
        return FilterRun(truth=truth.result(wall), time=np.array([t for t, _ in self.schedule]), kinds=kinds,
                         accepted=rec["accepted"], nis=rec["nis"], dof=rec["dof"], error_prior=rec["e_prior"],
                         error_post=rec["e_post"], P_prior=rec["P_prior"], P_post=rec["P_post"],
                         states=self.model.states,
                         metadata={"formulation": self.formulation, "gate": self.gate, "wall_time": wall})

    # ------------------------------------------------------- the pieces
    def _true_sigmas(self, i: int) -> FloatArray:
        m = self.aiding.measurements[i]
        return np.full(len(measured_rows(self.model, m.kind)), float(m.sigma or 0.0))

    def _residual(self, e: FloatArray, i: int) -> FloatArray:
        """Noise-free residual ``computed - true`` of measurement ``i`` from a truth error row."""
        rows = measured_rows(self.model, self.aiding.measurements[i].kind)
        # OUTPUTS order: position E N U (row columns 1-3), velocity E N U (4-6)
        return np.array([e[1 + r] for r in rows])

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


# ============================================================ Monte Carlo
NAV = slice(0, 9)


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

    def __call__(self, config: TruthConfig, rng: np.random.Generator,
                 noise_ss: np.random.SeedSequence) -> tuple[TruthResult, dict[str, Any]]:
        z = rng.standard_normal(9)
        ini = [np.asarray(getattr(config, f"initial_{k}_error"), float) for k in ("attitude", "velocity", "position")]
        drawn = config.replace(initial_attitude_error=tuple(ini[0] * z[0:3]),
                               initial_velocity_error=tuple(ini[1] * z[3:6]),
                               initial_position_error=tuple(ini[2] * z[6:9]))
        fr = ClosedLoop(self.scenario, self.config, self.formulation, self.gate).run(drawn, noise_ss)
        keep = dict(time=fr.time, kinds=fr.kinds, accepted=fr.accepted, nis=fr.nis, dof=fr.dof,
                    error_prior=fr.error_prior, error_post=fr.error_post,
                    P_prior=fr.P_prior[:, NAV, NAV].copy(), P_post=fr.P_post[:, NAV, NAV].copy(),
                    P_prior_full=fr.P_prior, P_post_full=fr.P_post, states=fr.states, wall=fr.metadata["wall_time"])
        return fr.truth, keep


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
    P_prior_full, P_post_full : (K, n_f, n_f) run 0's full covariance
    states : the filter's state names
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
    P_prior_full: FloatArray
    P_post_full: FloatArray
    states: tuple[str, ...]
    run_seconds: FloatArray

    @property
    def n_runs(self) -> int:
        return int(self.nis.shape[0])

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
    ClosedLoop(scenario, config, formulation, gate)          # refuses what it cannot run, before any run
    mc = monte_carlo(config, n_runs, workers=workers, scheduler=scheduler, progress=progress, seed=seed,
                     runner=_Runner(scenario, config, formulation, gate))
    ex = mc.extra

    def st(key: str) -> FloatArray:
        return np.stack([r[key] for r in ex])
    return AidedMonteCarlo(runs=mc, time=ex[0]["time"], kinds=ex[0]["kinds"], accepted=st("accepted"),
                           nis=st("nis"), dof=ex[0]["dof"], error_prior=st("error_prior"),
                           error_post=st("error_post"), P_prior=st("P_prior"), P_post=st("P_post"),
                           P_prior_full=ex[0]["P_prior_full"], P_post_full=ex[0]["P_post_full"],
                           states=ex[0]["states"], run_seconds=np.array([r["wall"] for r in ex]))


__all__ = ["AidedMonteCarlo", "Band", "ClosedLoop", "ClosedLoopError", "FilterRun", "SUPPORTED_KINDS",
           "monte_carlo_aided"]
