"""Sensor errors on increments, in the p frame (paper eqs. 6-7).

The errors act on the rate, so over one sample of length ``dt`` the angle
increment error is ``int (dK + dA) omega_ip_p + eps dt + noise``::

    d_theta = scale * int(omega) + asym * int|omega| + mis @ int(omega)
              + bias dt + white sqrt(dt) n + int(b_GM + b_RW) dt

and the same for velocity increments with ``f_p``.  ``int|omega|`` is
integrated per axis across any sign change inside the sample (see
:mod:`rinscov.truth.imugen`), so the asymmetric scale factor sees the sign of
the *true* input rate at every instant.

Stochastic terms
----------------
* white noise of density ``N`` (rad/sqrt(s), m/s/sqrt(s)): an independent
  normal increment of sigma ``N sqrt(dt)`` per sample, the exact integral of
  continuous white noise over the sample;
* bias instability: first-order Gauss-Markov, stationary sigma ``sigma``,
  correlation time ``tau``: ``b+ = e^(-dt/tau) b + sigma sqrt(1 - e^(-2dt/tau)) n``
  (exact discretisation), started from its stationary distribution;
* random walk ``q``: ``b+ = b + q sqrt(dt) n``, started at zero;
  both enter the increment as the trapezoid ``(b + b+) dt / 2`` (error of
  order ``dt^2 / tau``, far below the white noise of the same sample);
* quantisation with quantum ``q``: the output is rounded to a multiple of
  ``q`` and the remainder carried to the next output (no accumulation).  In a
  joint run an IMU's remainder is carried across the samples it is not used.

Random numbers come from one :class:`numpy.random.Generator` (PCG64) per
IMU, spawned from the run's :class:`numpy.random.SeedSequence` and drawn
inside the compiled loop, sample by sample (numba reproduces numpy's
ziggurat exactly), so the output does not depend on how the run is chunked.
A joint run draws an IMU's white noise only for the samples that use it.
"""
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..aids import VelocityLog
from ..checks import FloatArray
from ..imu import ImuErrors, SensorErrors
from ..scenario import LeverArms
from .config import TruthConfig, TruthConfigError


@dataclass
class ErrorArrays:
    """Error coefficients of all IMUs (layouts in :mod:`rinscov.truth._kernels`).

    ``ep[m, s]`` (s: 0 gyro, 1 accel) rows: scale, asym, bias, white,
    bias_instability, random_walk, then the three rows of ``dK+ + dA``
    (misalignment with the symmetric scale factor on the diagonal);
    ``ept[m, s]``: correlation time (s), quantum (rad or m/s).  ``hp[m]``:
    the g-sensitivity ``G`` (row-major, rad/s per m/s^2), ``k2`` (per m/s^2),
    the gyro and the accelerometer bias per kelvin; ``tp`` the temperature
    profile (see :func:`rinscov.truth._kernels.higher_order`).
    """
    ep: FloatArray       # (m, 2, 9, 3)
    ept: FloatArray      # (m, 2, 2)
    hp: FloatArray       # (m, 18) g-sensitivity (row-major), k2, gyro and accel bias per kelvin
    tp: FloatArray       # (5,) the temperature profile (rinscov.scenario.Temperature.params)

    def kernel_args(self) -> tuple[FloatArray, FloatArray]:
        return self.ep, self.ept

    def higher_args(self) -> tuple[FloatArray, FloatArray]:
        return self.hp, self.tp


def active_imus(config: TruthConfig) -> tuple[ImuErrors, ...]:
    """The IMU sets a run uses (noise terms dropped when ``config.noise`` is False)."""
    return tuple(i if config.noise else i.without_noise() for i in config.imus)


def error_arrays(config: TruthConfig) -> ErrorArrays:
    """:class:`ErrorArrays` of the active IMUs of a truth ``config``: their
    error coefficients in the kernels' layout, with the configuration's
    gyro and accelerometer quanta.
    """
    imus = active_imus(config)
    m = len(imus)
    ep = np.zeros((m, 2, 9, 3))
    ept = np.ones((m, 2, 2))
    for i, imu in enumerate(imus):
        for s, se in enumerate((imu.gyro, imu.accel)):
            ep[i, s, :6] = (se.scale, se.asym, se.bias, se.white, se.bias_instability, se.random_walk)
            ep[i, s, 6:] = se.misalignment + np.diag(se.scale)
            ept[i, s, 0] = se.correlation_time
        ept[i, :, 1] = (config.quantum_gyro, config.quantum_accel)
    hp = np.zeros((m, 18))
    for i, imu in enumerate(imus):
        hp[i, :9] = imu.gyro.g_sensitivity.ravel()
        hp[i, 9:12] = imu.accel.k2
        hp[i, 12:15] = imu.gyro.bias_per_kelvin
        hp[i, 15:18] = imu.accel.bias_per_kelvin
    return ErrorArrays(ep, ept, hp, config.temperature.params())


def root_seed(config: TruthConfig) -> np.random.SeedSequence:
    """The run's SeedSequence (fresh entropy when ``config.seed`` is None)."""
    s = config.seed
    return s if isinstance(s, np.random.SeedSequence) else np.random.SeedSequence(s)


class NoiseStreams:
    """Per-IMU generators and the stochastic sensor states of a run.

    Parameters
    ----------
    config : TruthConfig
    seed_sequence : numpy.random.SeedSequence
        Spawns one child per IMU (in IMU order); each child seeds a PCG64
        :class:`numpy.random.Generator`, which first draws the initial
        Gauss-Markov states (6 normals, if the IMU has bias instability) and
        is then used by the compiled loop (see
        :func:`rinscov.truth._kernels.draw_normals`).
    """

    def __init__(self, config: TruthConfig, seed_sequence: np.random.SeedSequence) -> None:
        imus = active_imus(config)
        self.imus = imus
        self.generators = tuple(np.random.Generator(np.random.PCG64(c))
                                for c in seed_sequence.spawn(len(imus)))
        tri = [(i.gyro, i.accel) for i in imus]
        # need[m] = (white, Gauss-Markov, random walk)
        self.need = np.array([[int(np.any(getattr(g, a) > 0) or np.any(getattr(f, a) > 0))
                               for a in ("white", "bias_instability", "random_walk")] for g, f in tri],
                             dtype=np.int64)
        # sst[m, s, 0] Gauss-Markov state, [m, s, 1] random walk, [m, s, 2] quantisation remainder
        self.sst = np.zeros((len(imus), 2, 3, 3))
        for m, (g, f) in enumerate(tri):
            if self.need[m, 1]:
                z = self.generators[m].standard_normal(6)
                self.sst[m, 0, 0] = g.bias_instability * z[:3]
                self.sst[m, 1, 0] = f.bias_instability * z[3:]

        # flicker: a sum of Gauss-Markov biases per triad (rinscov.imu.SensorErrors.flicker_terms), from
        # streams of their own, so that a flicker term leaves every other draw of the run as it was
        nf = max([len(getattr(i, s).flicker_terms()) for i in imus for s in ("gyro", "accel")] + [0])
        self.fpar = np.zeros((len(imus), 2, max(nf, 1), 4))       # tau, sigma x, y, z
        self.fpar[:, :, :, 0] = 1.0
        self.fst = np.zeros((len(imus), 2, max(nf, 1), 3))
        root = seed_sequence
        fl_seq = np.random.SeedSequence(root.entropy, spawn_key=tuple(root.spawn_key) + (0xF11C,))
        self.flicker_generators = tuple(np.random.Generator(np.random.PCG64(c)) for c in fl_seq.spawn(len(imus)))
        for m, imu in enumerate(imus):
            for si, sen in enumerate(("gyro", "accel")):
                for n, (tau, sg) in enumerate(getattr(imu, sen).flicker_terms()):
                    self.fpar[m, si, n] = (tau, *sg)
                    self.fst[m, si, n] = sg * self.flicker_generators[m].standard_normal(3)

    def kernel_args(self) -> tuple[FloatArray, tuple[np.random.Generator, ...], NDArray[np.int64]]:
        return self.sst, self.generators, self.need

    def flicker_args(self) -> tuple[FloatArray, FloatArray, tuple[np.random.Generator, ...]]:
        return self.fpar, self.fst, self.flicker_generators


def draw_sensor(se: SensorErrors, rng: np.random.Generator, draw: str = "normal") -> SensorErrors:
    """A random realisation of the constant terms of ``se``: each value is
    used as a sigma (``draw="normal"``: value * N(0, 1)) or as a magnitude with
    a random sign (``draw="sign"``); the noise terms are kept."""
    def d(x: ArrayLike) -> FloatArray:
        x = np.asarray(x, dtype=float)
        z = rng.standard_normal(x.shape) if draw == "normal" else rng.choice((-1.0, 1.0), size=x.shape)
        return x * z
    if draw not in ("normal", "sign"):
        raise TruthConfigError(f"draw must be 'normal' or 'sign', got {draw!r}")
    mis = d(se.misalignment)
    np.fill_diagonal(mis, 0.0)
    return replace(se, bias=d(se.bias), scale=d(se.scale), asym=d(se.asym), misalignment=mis)


def draw_log(log: VelocityLog, rng: np.random.Generator, draw: str = "normal") -> VelocityLog:
    """A random realisation of a log's constants (scale, misalignment, bias),
    as :func:`draw_sensor` does for an IMU; the current and the noise are kept
    (they are random processes of the run)."""
    if draw not in ("normal", "sign"):
        raise TruthConfigError(f"draw must be 'normal' or 'sign', got {draw!r}")
    z = rng.standard_normal(7) if draw == "normal" else rng.choice((-1.0, 1.0), size=7)
    c = log.constants * z
    return replace(log, scale=float(c[0]), misalignment=c[1:4], bias=c[4:7])


def draw_lever_offsets(lever_arms: LeverArms, n_imu: int,
                       rng: np.random.Generator) -> tuple[tuple[float, float, float], ...]:
    """Survey errors of the lever arms of one run, m: one (3,) per IMU then
    one for the log, each axis ``sigma N(0, 1)`` (``lever_arms.sigma``), in
    that order; nothing is drawn (all zero) when ``sigma`` is 0."""
    if lever_arms.sigma == 0.0:
        return ((0.0, 0.0, 0.0),) * (n_imu + 1)
    z = lever_arms.sigma * rng.standard_normal((n_imu + 1, 3))
    return tuple((float(r[0]), float(r[1]), float(r[2])) for r in z)


def draw_errors(imu: ImuErrors, rng: np.random.Generator, draw: str = "normal") -> ImuErrors:
    """Random realisation of an IMU set (see :func:`draw_sensor`)."""
    return replace(imu, gyro=draw_sensor(imu.gyro, rng, draw), accel=draw_sensor(imu.accel, rng, draw))


def parameter_vector(imu: ImuErrors) -> FloatArray:
    """The 30 constant parameters (gyro then accel, rinscov.imu.PARAMETERS order)."""
    return np.concatenate([imu.gyro.deterministic, imu.accel.deterministic])


__all__ = ["ErrorArrays", "NoiseStreams", "active_imus", "draw_errors", "draw_lever_offsets", "draw_log",
           "draw_sensor", "error_arrays",
           "parameter_vector", "root_seed", "SensorErrors"]
