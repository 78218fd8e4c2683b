"""One nonlinear truth run: generation, error injection and navigation.

:func:`simulate` lays the configuration out as arrays and drives the
compiled loop :func:`rinscov.truth._kernels.run` chunk by chunk (the chunk
only sets how often ``progress`` is called and how many normals are held in
memory; the output does not depend on it).
"""
import math
import time as _time
from collections.abc import Callable
from typing import cast

import numpy as np

from ..checks import FloatArray
from ..damping import MODE_CODES
from ..fusion import Selector
from . import _kernels as K
from .config import ALGORITHMS, VERTICAL_MODES, TruthConfig, TruthConfigError
from .imugen import (
    gauss_legendre,
    init_mount_state,
    lever_arrays,
    mount_arrays,
    mount_C_bp,
    prior_increments,
    rate_jump_at,
    subdivisions,
    timelines_of,
    vehicle_arrays,
)
from .inject import NoiseStreams, error_arrays, root_seed
from .results import TruthResult, run_metadata
from .strapdown import initial_state

CHUNK = 1 << 16
ALIGN_TOL = 1e-6     # samples: how far a fusion switch may sit from the sample grid


def _selector_arrays(config: TruthConfig, sample_rate: float) -> tuple[FloatArray, FloatArray, float]:
    """Fusion pieces of a joint schedule, checked against the sample grid."""
    sel = cast(Selector, config.selector)       # a joint run
    T = sel.period
    for a, _, _ in sel.pieces + ((T, T, None),):
        x = a * sample_rate
        if abs(x - round(x)) > ALIGN_TOL:
            raise TruthConfigError(
                f"fusion switch at {a:.12g} s (cycle {T:.12g} s) falls inside a sample interval at "
                f"{sample_rate:g} Hz; choose a sample rate whose grid contains every switch time")
    starts = np.array([p[0] for p in sel.pieces])
    W = np.ascontiguousarray(np.stack([p[2] for p in sel.pieces]))
    return starts, W, float(T)


class TruthRun:
    """One truth run, advanced sample by sample on demand.

    Besides stepping (:meth:`advance`), a run exposes what a navigation
    filter acting on the navigator needs: the current errors
    (:meth:`errors`), resets of the navigation state (:meth:`correct`) and
    compensation of the sensor outputs (:meth:`compensate`).  The
    configuration's errors stay those of the IMUs; the compensation is held
    beside them.
    """

    def __init__(self, config: TruthConfig, seed_sequence: np.random.SeedSequence | None = None,
                 log_measured: bool = False) -> None:
        self.config = config
        self.log_measured = log_measured
        self.fs = float(config.sample_rate)
        self.kind, self.vf = vehicle_arrays(config)
        tls = timelines_of(config)
        self.mounts = mount_arrays(tls, config.duration)
        self.nsub = subdivisions(config, tls)
        arms, hat = lever_arrays(config)
        self.mst, self.ms = init_mount_state(self.mounts, self.kind, self.vf, arms=arms, compensation=hat,
                                             compensate_in_p=config.kind != "joint")
        self.errs = error_arrays(config)
        self.seed_sequence = seed_sequence if seed_sequence is not None else root_seed(config)
        self.streams = NoiseStreams(config, self.seed_sequence)
        self.gl = gauss_legendre(config.quadrature_nodes)
        if config.kind == "joint":
            self.mode = 1
            self.sstart, self.sw, self.sper = _selector_arrays(config, self.fs)
            C_bp0 = None
        else:
            self.mode = 0
            self.sstart, self.sw, self.sper = np.zeros(1), np.ones((1, 1)), 1e300
            C_bp0 = mount_C_bp(self.mounts, self.mst, self.ms, 0, 0.0)
        self.selst = np.zeros(2, dtype=np.int64)
        kmax = self.mounts.pc.shape[1]
        self.mmu = np.ascontiguousarray(np.stack([config.hand_over(k, kmax) for k in range(config.n_imu)]))
        # vertical channel (mode, w0, zeta, loop order, k3), see _kernels.nav_step
        w0 = 1.0 / config.vertical_time_constant
        self.vch = np.array([float(VERTICAL_MODES.index(config.vertical)), w0, config.vertical_damping,
                             float(config.vertical_order), w0**3 if config.vertical_order == 3 else 0.0])
        self.nav = initial_state(config, self.vf, C_bp0)
        self._damping(config)
        self._prime()
        self.truth = np.array([config.latitude, 0.0, config.longitude, 0.0])
        n_out = config.n_samples // config.output_every + 1
        self.out = np.zeros((n_out, K.N_OUT))
        self.orow = np.ones(1, dtype=np.int64)
        mo = self.mounts
        K.record(self.out, 0, 0.0, self.mode, self.kind, self.vf, self.nav, self.truth, self.mst, self.ms,
                 mo.mint, mo.pc, mo.geo, np.zeros((4, 3, 3)))
        self.i = 0                      # next sample to run
        self._row = np.zeros((1, K.N_OUT))

    def _damping(self, config: TruthConfig) -> None:
        """Arrays of the horizontal damping and the log (see
        :func:`rinscov.truth._kernels.run`); the log's generator is the
        seed sequence's child after the IMUs' (their streams are unchanged).
        The log runs when a phase damps with it or a filter measures it."""
        nav = config.navigation
        codes = [float(MODE_CODES[m]) for m in nav.modes]
        azi = [1.0 if p.azimuth == "damped" else 0.0 for p in nav.phases]
        self.dmp = np.array([*config.damping_gains, float(len(codes)), *nav.starts, *codes, *azi])
        self.dst = np.zeros(1, dtype=np.int64)
        log = config.log if "external" in nav.uses or self.log_measured else None
        self.lgen = np.random.Generator(np.random.PCG64(self.seed_sequence.spawn(1)[0]))
        self.lgs = np.zeros(5)
        if log is None:
            self.lgp = np.zeros(1)
            return
        arm, hat = config.lever_arm(None), config.lever_compensation(None)
        on = 1.0 if np.any(arm != 0) or np.any(hat != 0) else 0.0
        self.lgp = np.array([1.0 if log.measures == "water" else 0.0, log.scale, *log.misalignment, *log.bias,
                             log.current_sigma, log.current_time, *log.noise, 1.0 if config.noise else 0.0,
                             *arm, *hat, on])
        if config.noise and log.has_current:
            self.lgs[0:2] = log.current_sigma * self.lgen.standard_normal(2)     # stationary start

    def _prime(self) -> None:
        """Give the navigator the ideal increments of the two samples before
        t = 0, so that its multi-sample coning and sculling terms start
        without a transient; a mount-rate jump at t = 0 is remapped as at any
        other jump (see :func:`rinscov.truth._kernels.remap_history`)."""
        c = self.config
        tls = timelines_of(c)
        jump = np.zeros(3)
        if self.mode == 0:
            th, dv, _ = prior_increments(c, 0)
            jump = rate_jump_at(tls[0], 0.0)
            w_before = tls[0].omega_bp_p(np.array([-1e-9]))[0] if tls[0] is not None else np.zeros(3)
        else:
            w = cast(Selector, c.selector).weights((np.arange(-2, 0) + 0.5) / self.fs)
            th, dv = np.zeros((2, 3)), np.zeros((2, 3))
            for m in range(c.n_imu):
                if np.any(w[:, m] > 0):
                    t_m, v_m, cbp = prior_increments(c, m)
                    th += w[:, m:m + 1] * np.einsum("nij,nj->ni", cbp, t_m)
                    dv += w[:, m:m + 1] * np.einsum("nij,nj->ni", cbp, v_m)
        self.nav[24:27], self.nav[27:30] = th[0], dv[0]
        self.nav[12:15], self.nav[15:18] = th[1], dv[1]
        self.nav[23] = 2.0
        if np.any(jump != 0.0):
            K.remap_history(self.nav, *jump, *w_before, 1.0 / self.fs)

    def step(self, i0: int, n: int) -> None:
        c = self.config
        if i0 < 0 or n < 0 or i0 + n > c.n_samples:
            raise ValueError(f"samples {i0}..{i0 + n} lie outside the run (0..{c.n_samples})")
        K.run(i0, n, self.fs, self.mode, self.vch, self.kind, self.vf, *self.mounts.kernel_args(),
              self.mst, self.ms, *self.errs.kernel_args(), *self.streams.kernel_args(),
              self.sstart, self.sw, self.sper, self.selst, self.nav, self.truth, self.gl,
              self.nsub, ALGORITHMS[c.algorithm], c.output_every, self.out, self.orow,
              self.dmp, self.dst, self.lgen, self.lgp, self.lgs, self.mmu, *self.errs.higher_args(),
              *self.streams.flicker_args())
        self.i = i0 + n

    def advance(self, i_end: int, progress: Callable[[int, int], object] | None = None,
                chunk: int = CHUNK) -> None:
        """Run the samples up to (not including) ``i_end``, ``chunk`` at a time."""
        n = self.config.n_samples
        if not self.i <= i_end <= n:
            raise ValueError(f"cannot advance from sample {self.i} to {i_end} (run of {n} samples)")
        while self.i < i_end:
            self.step(self.i, min(chunk, i_end - self.i))
            if progress is not None:
                progress(self.i, n)

    @property
    def time(self) -> float:
        """Time reached, s (the end of the last sample run)."""
        return self.i / self.fs

    def errors(self) -> FloatArray:
        """Errors of the navigation now (:data:`rinscov.truth._kernels.N_OUT`,):
        time, position E N U (m), velocity E N U (m/s), ``phi`` E N U (rad),
        latitude and longitude (rad), the layout of a recorded row."""
        mo = self.mounts
        K.record(self._row, 0, self.time, self.mode, self.kind, self.vf, self.nav, self.truth, self.mst,
                 self.ms, mo.mint, mo.pc, mo.geo, np.zeros((4, 3, 3)))
        return self._row[0].copy()

    def correct(self, phi: FloatArray, dv: FloatArray, dlat: float, dlon: float, dh: float) -> None:
        """Reset the navigation state by estimated errors (computed minus
        true): the attitude is rotated by ``phi`` (rad, ENU; ``C_nb <- exp([phi
        x]) C_hat_nb``, which removes an error ``C_hat_nb = (I - [phi x]) C_nb``
        to first order), ``dv`` (m/s, ENU) is subtracted from the velocity,
        ``dlat``, ``dlon`` (rad) and ``dh`` (m) from the position.  A fixed
        vertical channel keeps its true height and vertical velocity.  The
        damping network's state follows the velocity (its lag ``z - v`` is
        kept), and the coning and sculling history is left as it is: it
        holds body increments, which a reset does not change."""
        nav = self.nav
        c = K._quat_rv(float(phi[0]), float(phi[1]), float(phi[2]))
        q = K._qmul(*c, nav[0], nav[1], nav[2], nav[3])
        nrm = 1.0 / math.sqrt(sum(x * x for x in q))
        nav[0:4] = [x * nrm for x in q]
        fixed = self.config.vertical == "fixed"
        nav[4:6] -= dv[:2]
        nav[30:32] -= dv[:2]
        if not fixed:
            nav[6] -= dv[2]
            nav[11] -= dh
        K._kahan(nav, 7, -float(dlat))
        K._kahan(nav, 9, -float(dlon))

    def compensate(self, imu: int, sensor: str, bias: FloatArray, scale: FloatArray, asym: FloatArray,
                   misalignment: FloatArray) -> None:
        """Subtract estimated constant errors of one triad (``sensor`` "gyro"
        or "accel" of IMU ``imu``, 0-based; SI, the terms of paper eqs. 6-8,
        ``misalignment`` (3, 3) with a zero diagonal) from its output.  The
        correction is applied to the error terms, i.e. computed with the true
        input instead of the measured one: the two differ by the estimate
        times the sensor error, second order (1e-10 relative for 10 ppm
        terms)."""
        s = SENSORS.index(sensor)
        e = self.errs.ep[imu, s]
        e[0] -= scale
        e[1] -= asym
        e[2] -= bias
        e[6:9] -= misalignment + np.diag(scale)

    def compensate_markov(self, imu: int, sensor: str, b: FloatArray) -> None:
        """Subtract an estimate of the Gauss-Markov bias states of one triad
        (3,): the residual decays and is driven as the state itself."""
        self.streams.sst[imu, SENSORS.index(sensor), 0] -= b

    def markov_state(self, imu: int, sensor: str) -> FloatArray:
        """The Gauss-Markov bias state of one triad now, less what was
        compensated (3,)."""
        return self.streams.sst[imu, SENSORS.index(sensor), 0].copy()

    def log_residual(self) -> FloatArray:
        """The velocity-log residual now, ``v_log - C_hat_bn v_hat_n`` (3,), m/s
        in the log axes, without the log's white noise (see
        :func:`rinscov.truth._kernels.log_residual`); needs ``log_measured``."""
        if self.lgp.shape[0] != K.LG_SIZE:
            raise TruthConfigError("this run has no velocity log to read (no log, or log_measured not set)")
        out = np.zeros(3)
        mo = self.mounts
        K.log_residual(self.time, self.mode, self.kind, self.vf, self.nav, self.lgp, self.lgs, self.mst, self.ms,
                       mo.mint, mo.pc, mo.geo, np.zeros((4, 3, 3)), out)
        return out

    def compensate_log(self, scale: float, misalignment: FloatArray, bias: FloatArray,
                       current: FloatArray | None = None) -> None:
        """Subtract estimated log errors (scale, misalignment (3,) rad, bias
        (3,) m/s, and the sea current (2,) m/s, E N) from the log from now on."""
        if self.lgp.shape[0] != K.LG_SIZE:
            raise TruthConfigError("this run has no velocity log to compensate")
        self.lgp[K.LG_SCALE] -= scale
        self.lgp[K.LG_MIS:K.LG_MIS + 3] -= misalignment
        self.lgp[K.LG_BIAS:K.LG_BIAS + 3] -= bias
        if current is not None:
            self.lgs[0:2] -= current

    def log_current(self) -> FloatArray:
        """The sea current the log sees now, less what was compensated (2,), m/s."""
        return self.lgs[0:2].copy()

    def rerecord(self) -> None:
        """Record the errors now again into the last output row, if that row
        is at the current time (after a reset at an output time)."""
        r = int(self.orow[0]) - 1
        if abs(self.out[r, 0] - self.time) <= 0.5 / self.fs:
            self.out[r] = self.errors()

    def result(self, wall_time: float) -> TruthResult:
        """The recorded errors (after the samples run so far, which must be all)."""
        out = self.out
        meta = run_metadata(self.config, self.seed_sequence, wall_time=wall_time, n_samples=self.config.n_samples)
        return TruthResult(time=out[:, 0].copy(), position_error=out[:, 1:4].copy(),
                           velocity_error=out[:, 4:7].copy(), attitude_error=out[:, 7:10].copy(),
                           lat_error=out[:, 10].copy(), lon_error=out[:, 11].copy(), metadata=meta)


_Run = TruthRun
SENSORS = ("gyro", "accel")


def simulate(config: TruthConfig, progress: Callable[[int, int], object] | None = None, chunk: int = CHUNK,
             _seed_sequence: np.random.SeedSequence | None = None) -> TruthResult:
    """Run the nonlinear truth simulation of ``config``.

    Parameters
    ----------
    config : TruthConfig
    progress : callable or None
        Called as ``progress(done, total)`` (samples) after every chunk.
    chunk : int
        Samples per compiled call.

    Returns
    -------
    TruthResult
    """
    t_wall = _time.perf_counter()
    run = TruthRun(config, _seed_sequence)
    run.advance(config.n_samples, progress, chunk)
    return run.result(_time.perf_counter() - t_wall)
