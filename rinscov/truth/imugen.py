"""Exact ideal IMU data: mount kinematics packed for the compiled generator.

Each IMU's :class:`~rinscov.timeline.Timeline` is laid out as arrays over
(IMU, segment, piece).  A sample interval ``[t_i, t_i+1]`` is split at every
piece boundary inside it (segment boundaries and the ends of the
acceleration / deceleration phases, all exact), and on each smooth piece

* for a vehicle at rest with constant attitude and a mount at constant rate
  (or stopped) the increments are closed forms:
  ``int R(u, theta)^T y dt = P y d + Q y int cos(theta) - S y int sin(theta)``
  with the ``sinc`` form of the trigonometric integrals;
* otherwise (accelerating mount, sailing, attitude oscillation) they are
  Gauss-Legendre sums with ``quadrature_nodes`` nodes on each of
  ``quadrature_subdivisions`` equal parts of the piece.

The integrands are ``omega_ip_p = C_pb (C_bn omega_in_n + omega_nb_b) +
omega_bp_p`` and ``f_p = C_pb (C_bn f_n + alpha x l + omega_ib_b x
(omega_ib_b x l))`` (paper eq. 8, with the IMU's lever arm ``l`` in b; see
:func:`rinscov.truth._kernels.kinematics`).  The integrals of
``|omega_ip_p|`` and ``|f_p|`` per axis, which the asymmetric scale factor
needs, come from the quadratic through the two end values and the integral,
split at its roots (exact for a quadratic integrand; the error otherwise is
of order ``dt^4`` times the third derivative, far below 1e-18 rad here).
"""
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np
from numpy.typing import NDArray

from ..checks import FloatArray
from ..schemes import Scheme, SchemeError
from . import _kernels as K
from .config import TruthConfig, TruthConfigError

if TYPE_CHECKING:
    from ..timeline import Timeline

FIXED_SPAN = 1e300   # the "period" of a strapdown (non-rotating) mount, s


@dataclass
class MountArrays:
    """Mount kinematics of all IMUs of a run (layouts in :mod:`rinscov.truth._kernels`)."""
    mfl: FloatArray              # (m, 2) lag, period
    mint: NDArray[np.int64]      # (m, 3) segments, frame code, first cycle of Fpow
    pc: FloatArray               # (m, K, 3, 5) pieces
    geo: FloatArray              # (m, K, 4, 3) C0 rows and axis
    Fpow: FloatArray             # (m, NC, 3, 3)
    start: list[tuple[int, int, int]]   # initial (n, k, j) per IMU

    def kernel_args(self) -> tuple[FloatArray, NDArray[np.int64], FloatArray, FloatArray, FloatArray]:
        return self.mfl, self.mint, self.pc, self.geo, self.Fpow


def mount_arrays(timelines: Sequence["Timeline | None"], t_end: float, t_start: float = 0.0) -> MountArrays:
    """Pack ``timelines`` (one :class:`Timeline` or ``None`` = fixed mount per
    IMU) for runs over ``[t_start, t_end]`` s, starting at ``t_start``."""
    m = len(timelines)
    kmax = max(1 if tl is None else tl.n_segments for tl in timelines)
    mfl = np.zeros((m, 2))
    mint = np.zeros((m, 3), dtype=np.int64)
    pc = np.zeros((m, kmax, 3, 5))
    geo = np.zeros((m, kmax, 4, 3))
    geo[:, :, :3] = np.eye(3)
    geo[:, :, 3, 2] = 1.0
    fpows, start = [], []
    for i, tl in enumerate(timelines):
        if tl is None:
            mfl[i] = 0.0, FIXED_SPAN
            mint[i, 0] = 1
            pc[i, 0, 0, 1] = FIXED_SPAN
            fpows.append(np.eye(3)[None])
            start.append((0, 0, 0))
            continue
        K_ = tl.n_segments
        mfl[i] = tl.lag, tl.period
        mint[i, 0] = K_
        pc[i, :K_, :, 0] = tl.starts[:, None] + tl.p_start
        pc[i, :K_, :, 1] = tl.p_len
        pc[i, :K_, :, 2] = tl.p_theta
        pc[i, :K_, :, 3] = tl.p_rate
        pc[i, :K_, :, 4] = tl.p_acc
        geo[i, :K_, :3] = tl.C0
        geo[i, :K_, 3] = tl.u_p
        n_first = math.floor((t_start - tl.lag) / tl.period) - 1
        n_last = math.floor((t_end - tl.lag) / tl.period) + 2
        if tl.closes:
            fpows.append(np.eye(3)[None])
        else:
            if tl._frame == "mixed":
                raise TruthConfigError(f"scheme {tl.scheme.name!r} mixes p and b axes and does not close: "
                                       "it cannot be repeated")
            mint[i, 1] = 1 if tl._frame == "p" else 2
            mint[i, 2] = n_first
            fp = []
            for c in range(n_first, n_last + 1):
                base = tl.C_end if c >= 0 else tl.C_end.T
                fp.append(np.linalg.matrix_power(base, abs(c)))
            fpows.append(np.stack(fp))
        n0, ks, tau0 = tl.locate(np.array([t_start]))
        k0 = int(ks[0])
        j0 = 0
        for j in range(3):
            if tl.p_len[k0, j] > 0 and tl.p_start[k0, j] <= tau0[0]:
                j0 = j
        start.append((int(n0[0]), k0, j0))
    nc = max(len(f) for f in fpows)
    Fpow = np.zeros((m, nc, 3, 3))
    for i, f in enumerate(fpows):
        Fpow[i, :len(f)] = f
    return MountArrays(mfl, mint, pc, geo, Fpow, start)


def init_mount_state(mounts: MountArrays, kind: int, vf: FloatArray, arms: FloatArray | None = None,
                     compensation: FloatArray | None = None,
                     compensate_in_p: bool = False) -> tuple[NDArray[np.int64], FloatArray]:
    """Mount state ``(mst, ms)`` with every IMU on its piece at t = 0.

    ``arms`` (m, 3): the lever arms (b, m) at which the IMUs' accelerometers
    sense the specific force (None: all zero); ``compensation`` (m, 3): the
    lever arms the navigator compensates (None: all zero), in the p frame
    inside the generator when ``compensate_in_p`` (one navigated IMU, mode 0;
    see :func:`rinscov.truth._kernels.generate`)."""
    m = len(mounts.mfl)
    mst = np.zeros((m, 3), dtype=np.int64)
    ms = np.zeros((m, K.MS_SIZE))
    if arms is not None:
        ms[:, K.MS_L:K.MS_L + 3] = arms
        ms[:, K.MS_L + 3] = np.any(np.asarray(arms) != 0, axis=1)
    if compensation is not None:
        ms[:, K.MS_LH:K.MS_LH + 3] = compensation
        if compensate_in_p:
            ms[:, K.MS_LH + 3] = np.any(np.asarray(compensation) != 0, axis=1)
    for i, (n, k, j) in enumerate(mounts.start):
        K.set_piece(i, n, k, j, kind, vf, *mounts.kernel_args(), mst, ms)
    return mst, ms


def mount_C_bp(mounts: MountArrays, mst: NDArray[np.int64], ms: FloatArray, imu: int, t: float) -> FloatArray:
    """``C_bp`` of ``imu`` at time ``t`` inside its current piece (3, 3)."""
    C = np.zeros((3, 3))
    th, _ = K.theta(imu, t, mst, ms, mounts.pc)
    K.mount_cbp(imu, th, mst, ms, mounts.mint, mounts.geo, C)
    return C


MAX_PHASE_PER_PART = 0.2   # rad of the fastest rate or oscillation phase per Gauss-Legendre part


def subdivisions(config: TruthConfig, timelines: Iterable["Timeline | None"]) -> int:
    """Gauss-Legendre parts per smooth piece: ``quadrature_subdivisions``,
    raised so that no part spans more than ``MAX_PHASE_PER_PART`` of the
    fastest attitude oscillation or mount rotation (the 4-node rule then errs
    by ~5.6e-10 (0.2)^8 ~ 1e-15 of the increment)."""
    mo = config.motion
    w = 0.0
    for a, T in ((mo.yaw_amplitude, mo.yaw_period), (mo.pitch_amplitude, mo.pitch_period),
                 (mo.roll_amplitude, mo.roll_period)):
        if a != 0.0:
            w = max(w, 2.0 * math.pi / T)
    for tl in timelines:
        if tl is not None:
            w = max(w, float(np.max(np.abs(tl.p_rate) + np.abs(tl.p_acc) * tl.p_len)))
    need = math.ceil(w / config.sample_rate / MAX_PHASE_PER_PART - 1e-12)
    return int(max(config.quadrature_subdivisions, need, 1))


def gauss_legendre(n: int) -> FloatArray:
    """Nodes (row 0) on [0, 1] and weights (row 1) summing to one, (2, n)."""
    x, w = np.polynomial.legendre.leggauss(n)
    return np.ascontiguousarray(np.stack([0.5 * (x + 1.0), 0.5 * w]))


def vehicle_arrays(config: TruthConfig) -> tuple[int, FloatArray]:
    """``(kind, vf)``: motion kind (0 static: closed forms; 1 moving with a
    constant attitude; 2 oscillating) and the packed vehicle vector."""
    mo = config.motion
    kind = 0 if mo.static else (2 if mo.oscillates else 1)
    vf = np.zeros(K.VF_SIZE)
    vf[K.VF_MOT:K.VF_MOT + 16] = mo.vector()
    H, P, R, _, _, _ = K.euler(vf, 0.0)
    K.cnb_euler(H, P, R, vf, K.VF_CNB)
    o = K.VF_VEH
    vf[o:o + 10] = (0.0, 1.0, config.latitude, config.latitude, 0.0, 0.0, config.height, *mo.v_n)
    vf[K.VF_STAT:K.VF_STAT + 6] = K.vehicle(0.0, 1, vf)
    return kind, vf


def timelines_of(config: TruthConfig) -> list["Timeline | None"]:
    """One Timeline (or None for strapdown) per IMU, lags applied."""
    from ..fusion import Selector
    from ..timeline import Timeline
    try:
        if config.kind == "joint":
            return list(cast(Selector, config.selector).timelines)
        if config.kind == "single":
            return [Timeline(cast(Scheme, config.scheme), config.lag)]
    except SchemeError as exc:
        raise TruthConfigError(str(exc)) from None
    return [None]


def rate_jump_at(timeline: "Timeline | None", t: float, eps: float = 1e-9, threshold: float = 1e-6) -> FloatArray:
    """Jump of the mount rate ``omega_bp_p`` at time ``t``, rad/s (3,):
    the difference of the rates ``eps`` after and before ``t`` where it
    exceeds ``threshold`` (rad/s); zero for a fixed mount and where the rate
    is continuous (a finite acceleration ``a`` changes it by only ``2 a eps``)."""
    if timeline is None:
        return np.zeros(3)
    w = timeline.omega_bp_p(np.array([t - eps, t + eps]))
    d = w[1] - w[0]
    return d if np.linalg.norm(d) > threshold else np.zeros(3)


def lever_arrays(config: TruthConfig) -> tuple[FloatArray, FloatArray]:
    """True and compensated lever arms of the IMUs of ``config``, (m, 3) m
    each (see :meth:`rinscov.truth.config.TruthConfig.lever_arm`)."""
    m = config.n_imu
    return (np.array([config.lever_arm(k) for k in range(m)]).reshape(m, 3),
            np.array([config.lever_compensation(k) for k in range(m)]).reshape(m, 3))


def residual_arms(config: TruthConfig) -> FloatArray:
    """``l - l_hat`` per IMU, (m, 3) m: the lever arms the compensated
    increments see."""
    arms, hat = lever_arrays(config)
    return arms - hat


def prior_increments(config: TruthConfig, imu: int, n_prior: int = 2) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Ideal increments of ``imu`` over the ``n_prior`` samples before t = 0
    and ``C_bp`` at their ends: ``(dtheta, dv, C_bp)``, (n_prior, 3) twice
    and (n_prior, 3, 3).  They prime the navigator's multi-sample terms; the
    velocity increments are those at the lever arm left after the
    navigator's compensation, ``l - l_hat``."""
    from .inject import ErrorArrays
    kind, vf = vehicle_arrays(config)
    fs = float(config.sample_rate)
    mounts = mount_arrays(timelines_of(config), 0.0, t_start=-n_prior / fs)
    mst, ms = init_mount_state(mounts, kind, vf, arms=residual_arms(config))
    m = len(mounts.mfl)
    errs = ErrorArrays(np.zeros((m, 2, 9, 3)), np.ones((m, 2, 2)), np.zeros((m, 18)), np.zeros(5))
    gens = tuple(np.random.Generator(np.random.PCG64(0)) for _ in range(m))
    need = np.zeros((m, 3), dtype=np.int64)
    truth = np.array([config.latitude, 0.0, config.longitude, 0.0])
    ideal = np.zeros((n_prior, 4, 3))
    meas = np.zeros((n_prior, 2, 3))
    cbp = np.zeros((n_prior, 3, 3))
    K.gen_run(imu, -n_prior, n_prior, fs, kind, vf, *mounts.kernel_args(), mst, ms, *errs.kernel_args(),
              np.zeros((m, 2, 3, 3)), gens, need, truth, gauss_legendre(config.quadrature_nodes),
              subdivisions(config, timelines_of(config)), ideal, meas, cbp, *errs.higher_args(),
              np.zeros((m, 2, 1, 4)), np.zeros((m, 2, 1, 3)), gens)
    return ideal[:, 0], ideal[:, 1], cbp


def sensor_data(config: TruthConfig, imu: int = 0, n_samples: int | None = None,
                chunk: int = 1 << 16) -> dict[str, FloatArray]:
    """Ideal and measured increments of one IMU of ``config``.

    Parameters
    ----------
    config : TruthConfig
    imu : int, IMU index
    n_samples : int or None (all samples of the run)
    chunk : int, samples per compiled call (the output does not depend on it)

    Returns
    -------
    dict with ``time`` (n + 1,) sample edges, s; ``dtheta``, ``dv`` (n, 3)
    ideal increments int omega_ip_p dt (rad), int f_p dt (m/s), ``f_p`` at
    the IMU's true lever arm (as sensed, before any compensation);
    ``abs_dtheta``, ``abs_dv`` (n, 3) integrals of the absolute values;
    ``measured_dtheta``, ``measured_dv`` (n, 3) with the errors of the IMU set
    injected; ``C_bp`` (n, 3, 3) at each sample end.
    """
    from . import inject
    n = config.n_samples if n_samples is None else int(n_samples)
    kind, vf = vehicle_arrays(config)
    tls = timelines_of(config)
    mounts = mount_arrays(tls, n / config.sample_rate)
    mst, ms = init_mount_state(mounts, kind, vf, arms=lever_arrays(config)[0])
    errs = inject.error_arrays(config)
    streams = inject.NoiseStreams(config, inject.root_seed(config))
    gl = gauss_legendre(config.quadrature_nodes)
    truth = np.array([config.latitude, 0.0, config.longitude, 0.0])
    ideal = np.zeros((n, 4, 3))
    meas = np.zeros((n, 2, 3))
    cbp = np.zeros((n, 3, 3))
    for i0 in range(0, n, chunk):
        c = min(chunk, n - i0)
        K.gen_run(imu, i0, c, float(config.sample_rate), kind, vf, *mounts.kernel_args(), mst, ms,
                  *errs.kernel_args(), *streams.kernel_args(), truth, gl, subdivisions(config, tls),
                  ideal[i0:i0 + c], meas[i0:i0 + c], cbp[i0:i0 + c], *errs.higher_args(),
                  *streams.flicker_args())
    return dict(time=np.arange(n + 1) / config.sample_rate, dtheta=ideal[:, 0], dv=ideal[:, 1],
                abs_dtheta=ideal[:, 2], abs_dv=ideal[:, 3], measured_dtheta=meas[:, 0],
                measured_dv=meas[:, 1], C_bp=cbp)
