"""Exact closed-form timelines of rotation schemes.

For any array of times a :class:`Timeline` gives the mount angle inside the
current segment, ``C_bp(t)``, ``omega_bp_p(t)``, the segment index and its
label, with periodic repetition, a lag, and exact segment boundaries.  It
also gives closed-form trigonometric moments of the mount angle over any
interval inside a segment, on which the modulation integrals and the exact
IMU-data generation are built.

Segments are split into at most three *pieces* on which the angle is a
quadratic polynomial of time (acceleration, constant rate, deceleration):
``theta(s) = theta_s + w_s * s + 0.5 * alpha * s**2``.
"""
import math
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .checks import FloatArray
from .frames import rodrigues_split, rotation
from .schemes import CLOSURE_TOL, Rotate, Scheme, SchemeError, unit_axis


@dataclass(frozen=True)
class Moments:
    """Time integrals over ``[tau_a, tau_b]`` of one segment, s.

    ``m0 = int dt``, ``c1 = int cos(theta) dt``, ``s1 = int sin(theta) dt``,
    ``c2``, ``s2`` likewise for ``2 theta``; ``theta_a``, ``theta_b`` the
    angles (rad) at the ends.
    """
    m0: float
    c1: float
    s1: float
    c2: float
    s2: float
    theta_a: float
    theta_b: float


def _trig_moments(k: int, theta_s: float, w: float, alpha: float, sa: float, sb: float) -> tuple[float, float]:
    """``(int cos(k theta), int sin(k theta))`` over s in [sa, sb] for
    ``theta = theta_s + w s + alpha s^2 / 2``; exact (Fresnel when alpha != 0)."""
    d = sb - sa
    if d <= 0.0:
        return 0.0, 0.0
    if alpha == 0.0:
        th_m = theta_s + w * 0.5 * (sa + sb)
        sinc = np.sinc(k * w * d / (2.0 * np.pi))   # sin(x)/x, x = k w d / 2: no cancellation
        return d * math.cos(k * th_m) * sinc, d * math.sin(k * th_m) * sinc
    from scipy.special import fresnel  # here: scipy costs 0.25 s to import, most commands never get here
    # complete the square: k theta = k c0 + beta sigma^2, sigma = s + w / alpha
    c0 = theta_s - w * w / (2.0 * alpha)
    beta = 0.5 * k * alpha
    ab = abs(beta)
    scale = math.sqrt(2.0 * ab / math.pi)
    S_a, C_a = fresnel((sa + w / alpha) * scale)
    S_b, C_b = fresnel((sb + w / alpha) * scale)
    f = math.sqrt(math.pi / (2.0 * ab))
    Ic = f * (C_b - C_a)
    Is = math.copysign(f * (S_b - S_a), beta)
    ck, sk = math.cos(k * c0), math.sin(k * c0)
    return ck * Ic - sk * Is, sk * Ic + ck * Is


class Timeline:
    """Kinematics of one IMU mount running a scheme periodically.

    Parameters
    ----------
    scheme : Scheme
        A scheme with all dwells resolved.
    lag : float
        The cycle starts at ``t = lag`` (s); earlier times belong to earlier
        cycles.
    """

    def __init__(self, scheme: Scheme, lag: float = 0.0) -> None:
        if not scheme.resolved:
            raise SchemeError(f"scheme {scheme.name!r}: dwells {scheme.symbols} are not derived yet")
        self.scheme = scheme
        self.lag = float(lag)
        segs = scheme.segments
        K = len(segs)
        self.n_segments = K
        durs = np.array([s.duration for s in segs])
        self.durations = durs
        self.starts = np.concatenate([[0.0], np.cumsum(durs)[:-1]])
        self.period = scheme.period
        self.labels = tuple(s.label for s in segs)
        self.moving = np.array([isinstance(s, Rotate) for s in segs])
        self.C0 = np.zeros((K, 3, 3))
        self.u_p = np.zeros((K, 3))
        # pieces: start (local tau), length, theta at start, rate at start, accel
        self.p_start = np.zeros((K, 3))
        self.p_len = np.zeros((K, 3))
        self.p_theta = np.zeros((K, 3))
        self.p_rate = np.zeros((K, 3))
        self.p_acc = np.zeros((K, 3))
        C = np.eye(3)
        for k, s in enumerate(segs):
            self.C0[k] = C
            if isinstance(s, Rotate):
                u = unit_axis(s.axis)
                u_p = u if (s.frame or scheme.axes_frame) == "p" else C.T @ u
                self.u_p[k] = u_p
                sg = math.copysign(1.0, s.angle)
                t_acc, t_cru, peak = s.profile
                if t_acc == 0.0:
                    self._set_piece(k, 0, 0.0, t_cru, 0.0, sg * peak, 0.0)
                    self._set_piece(k, 1, t_cru, 0.0, s.angle, sg * peak, 0.0)
                    self._set_piece(k, 2, t_cru, 0.0, s.angle, sg * peak, 0.0)
                else:
                    a = s.accel if t_cru > 0.0 or abs(peak - s.rate) < 1e-15 else peak / t_acc
                    th1 = sg * 0.5 * a * t_acc**2
                    self._set_piece(k, 0, 0.0, t_acc, 0.0, 0.0, sg * a)
                    self._set_piece(k, 1, t_acc, t_cru, th1, sg * peak, 0.0)
                    self._set_piece(k, 2, t_acc + t_cru, t_acc, sg * (abs(s.angle) - 0.5 * a * t_acc**2),
                                    sg * peak, -sg * a)
                C = C @ rotation(u_p, s.angle)
            else:
                self.u_p[k] = (0.0, 0.0, 1.0)
                self._set_piece(k, 0, 0.0, s.duration, 0.0, 0.0, 0.0)
                self._set_piece(k, 1, s.duration, 0.0, 0.0, 0.0, 0.0)
                self._set_piece(k, 2, s.duration, 0.0, 0.0, 0.0, 0.0)
        self.C_end = C
        self.closure_error = float(np.max(np.abs(C - np.eye(3))))
        self.closes = self.closure_error < CLOSURE_TOL
        frames = {s.frame or scheme.axes_frame for s in segs if isinstance(s, Rotate)}
        self._frame = frames.pop() if len(frames) == 1 else ("p" if not frames else "mixed")

    def _set_piece(self, k: int, j: int, start: float, length: float, theta: float, rate: float,
                   acc: float) -> None:
        self.p_start[k, j], self.p_len[k, j] = start, length
        self.p_theta[k, j], self.p_rate[k, j], self.p_acc[k, j] = theta, rate, acc

    # ------------------------------------------------------------------ lookup
    def locate(self, t: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.intp], FloatArray]:
        """Cycle index, segment index and local time inside the segment.

        Parameters
        ----------
        t : array_like, s

        Returns
        -------
        n : int array, cycle number (``floor((t - lag) / period)``)
        k : int array, segment index
        tau : float array, s since the segment start (``0 <= tau < duration``)
        """
        t = np.asarray(t, dtype=float)
        x = t - self.lag
        n = np.floor(x / self.period)
        tc = x - n * self.period
        # guard the floating mod against tc == period
        wrap = tc >= self.period
        n = np.where(wrap, n + 1, n)
        tc = np.where(wrap, tc - self.period, tc)
        k = np.searchsorted(self.starts, tc, side="right") - 1
        k = np.clip(k, 0, self.n_segments - 1)
        tau = tc - self.starts[k]
        return n.astype(np.int64), k, tau

    def _angle_rate(self, k: NDArray[np.intp], tau: FloatArray) -> tuple[FloatArray, FloatArray]:
        j = ((tau >= self.p_start[k, 1]) & (self.p_len[k, 1] > 0)).astype(int)
        j = np.where((tau >= self.p_start[k, 2]) & (self.p_len[k, 2] > 0), 2, j)
        s = tau - self.p_start[k, j]
        a = self.p_acc[k, j]
        w = self.p_rate[k, j]
        return self.p_theta[k, j] + w * s + 0.5 * a * s * s, w + a * s

    def theta(self, t: ArrayLike) -> FloatArray:
        """Angle turned since the start of the current segment, rad, (n,)."""
        _, k, tau = self.locate(t)
        return self._angle_rate(k, tau)[0]

    def _cycle_factor(self, n: NDArray[np.integer]) -> dict[int, FloatArray] | None:
        # An open cycle repeats as C(t + nT) = C_end^n C(t) for axes fixed in
        # p and C(t) C_end^n for axes fixed in b; mixed frames have no such law.
        if self.closes:
            return None
        if self._frame == "mixed" and np.any(n != 0):
            raise SchemeError(f"scheme {self.scheme.name!r} mixes p and b axes and does not close: "
                              "it cannot be repeated")
        uniq = np.unique(n)
        return {int(m): np.linalg.matrix_power(self.C_end if m >= 0 else self.C_end.T, abs(int(m)))
                for m in uniq}

    def C_bp(self, t: ArrayLike) -> FloatArray:
        """Mount DCM ``C_bp(t)``, shape (n, 3, 3) (or (3, 3) for scalar t)."""
        t_arr = np.asarray(t, dtype=float)
        n, k, tau = self.locate(np.atleast_1d(t_arr))
        th, _ = self._angle_rate(k, tau)
        C = np.matmul(self.C0[k], _rot_many(self.u_p[k], th))
        fac = self._cycle_factor(n)
        if fac is not None:
            F = np.stack([fac[int(m)] for m in n])
            C = F @ C if self._frame == "p" else C @ F
        return C[0] if t_arr.ndim == 0 else C

    def omega_bp_p(self, t: ArrayLike) -> FloatArray:
        """Mount rate relative to the body, resolved in p, rad/s, (n, 3)."""
        t_arr = np.asarray(t, dtype=float)
        n, k, tau = self.locate(np.atleast_1d(t_arr))
        _, rate = self._angle_rate(k, tau)
        w = self.u_p[k] * rate[:, None]
        fac = self._cycle_factor(n)
        if fac is not None and self._frame == "b":
            F = np.stack([fac[int(m)] for m in n])
            w = np.einsum("nji,nj->ni", F, w)
        return w[0] if t_arr.ndim == 0 else w

    def is_stopped(self, t: ArrayLike) -> NDArray[np.bool_]:
        """True where the mount is at rest relative to the body, (n,) bool."""
        _, k, _ = self.locate(np.atleast_1d(np.asarray(t, dtype=float)))
        return ~self.moving[k]

    def segment_index(self, t: ArrayLike) -> NDArray[np.intp]:
        """Segment index at each time, (n,) int."""
        return self.locate(np.atleast_1d(np.asarray(t, dtype=float)))[1]

    def label(self, t: ArrayLike) -> list[str]:
        """Segment label at each time, list of str."""
        return [self.labels[k] for k in self.segment_index(t)]

    def mount_angle(self, t: ArrayLike, axis: str = "z") -> FloatArray:
        """Cumulative signed angle of the rotations about one body axis since
        the cycle start, rad, (n,); only meaningful for single-axis schemes."""
        u = unit_axis(axis)
        n, k, tau = self.locate(np.atleast_1d(np.asarray(t, dtype=float)))
        th, _ = self._angle_rate(k, tau)
        before = np.concatenate([[0.0], np.cumsum([
            s.angle * (unit_axis(s.axis) @ u) if isinstance(s, Rotate) else 0.0
            for s in self.scheme.segments])])
        own = np.where(self.moving[k], th * np.array([
            (unit_axis(s.axis) @ u) if isinstance(s, Rotate) else 0.0
            for s in self.scheme.segments])[k], 0.0)
        return before[k] + own

    def boundaries(self, t_a: float, t_b: float) -> FloatArray:
        """Sorted segment boundary times in ``[t_a, t_b]``, s (exact)."""
        n0 = math.floor((t_a - self.lag) / self.period) - 1
        n1 = math.floor((t_b - self.lag) / self.period) + 1
        out = []
        for m in range(n0, n1 + 1):
            b = self.lag + m * self.period + self.starts
            out.append(b)
        b = np.concatenate(out)
        return b[(b >= t_a) & (b <= t_b)]

    # ------------------------------------------------------------ integrals
    def chunks(self, t_a: float, t_b: float) -> list[tuple[int, int, float, float]]:
        """Split ``[t_a, t_b]`` at segment boundaries.

        Worked out in cycle-local time, so that a lag that is not a binary
        fraction cannot shift a boundary into the neighbouring segment.

        Returns
        -------
        list of (n, k, tau_a, tau_b): cycle, segment, local start and end, s.
        """
        if t_b < t_a:
            raise ValueError("t_b must not precede t_a")
        T = self.period
        ends = np.append(self.starts[1:], T)
        x_a, x_b = t_a - self.lag, t_b - self.lag
        out = []
        for n in range(math.floor(x_a / T), math.floor(x_b / T) + 1):
            lo, hi = x_a - n * T, x_b - n * T
            for k in range(self.n_segments):
                a, b = max(lo, self.starts[k]), min(hi, ends[k])
                if b > a:
                    out.append((n, k, float(a - self.starts[k]),
                                float(min(b - self.starts[k], self.durations[k]))))
        return out

    def harmonic_moments(self, k: int, tau_a: float, tau_b: float, order: int = 2) -> FloatArray:
        """``[int dt, int cos theta dt, int sin theta dt, ..., int cos(order theta) dt,
        int sin(order theta) dt]`` (2 order + 1,) over ``[tau_a, tau_b]`` of segment
        ``k``, s, in closed form (Fresnel integrals on accelerating pieces)."""
        m = np.zeros(2 * order + 1)
        for j in range(3):
            ps, pl = self.p_start[k, j], self.p_len[k, j]
            sa, sb = max(tau_a, ps) - ps, min(tau_b, ps + pl) - ps
            if sb <= sa:
                continue
            th, w, a = self.p_theta[k, j], self.p_rate[k, j], self.p_acc[k, j]
            m[0] += sb - sa
            for h in range(1, order + 1):
                c, sn = _trig_moments(h, th, w, a, sa, sb)
                m[2 * h - 1] += c
                m[2 * h] += sn
        return m

    def moments(self, k: int, tau_a: float, tau_b: float) -> Moments:
        """Closed-form :class:`Moments` of segment ``k`` over ``[tau_a, tau_b]``."""
        m = self.harmonic_moments(k, tau_a, tau_b, 2)
        th_a, _ = self._angle_rate(np.array([k]), np.array([tau_a]))
        th_b, _ = self._angle_rate(np.array([k]), np.array([tau_b]))
        if tau_b >= self.durations[k]:
            s = self.scheme.segments[k]
            th_b = np.array([s.angle if isinstance(s, Rotate) else 0.0])
        return Moments(m[0], m[1], m[2], m[3], m[4], float(th_a[0]), float(th_b[0]))

    def integral_C_bp(self, t_a: float, t_b: float) -> FloatArray:
        """Closed-form ``int C_bp dt`` over ``[t_a, t_b]``, s, shape (3, 3)."""
        out = np.zeros((3, 3))
        for n, k, ta, tb in self.chunks(t_a, t_b):
            C0, P, Q, S = self.split(k)
            m = self.moments(k, ta, tb)
            L, R = self.start_matrix(n, k)
            out += L @ C0 @ (P * m.m0 + Q * m.c1 + S * m.s1) @ R
        return out

    def split(self, k: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``(C0, P, Q, S)`` of segment ``k``: ``C_bp = C0 (P + cos Q + sin S)``."""
        P, Q, S = rodrigues_split(self.u_p[k])
        return self.C0[k], P, Q, S

    def start_matrix(self, n: int, k: int) -> tuple[FloatArray, FloatArray]:
        """``(L, R)`` with ``C_bp = L C0[k] R(u_p, theta) R`` in cycle ``n``
        (identity for closed schemes)."""
        if self.closes or n == 0:
            return np.eye(3), np.eye(3)
        # an open cycle (closed ones returned above) has its factors
        F = cast(dict[int, FloatArray], self._cycle_factor(np.array([n])))[n]
        return (F, np.eye(3)) if self._frame == "p" else (np.eye(3), F)


def _rot_many(u: FloatArray, theta: FloatArray) -> FloatArray:
    """R(u_i, theta_i) for rows of ``u`` (n, 3) and ``theta`` (n,)."""
    c = np.cos(theta)[:, None, None]
    s = np.sin(theta)[:, None, None]
    P = u[:, :, None] * u[:, None, :]
    Sk = np.zeros_like(P)
    Sk[:, 0, 1], Sk[:, 0, 2], Sk[:, 1, 2] = -u[:, 2], u[:, 1], -u[:, 0]
    Sk[:, 1, 0], Sk[:, 2, 0], Sk[:, 2, 1] = u[:, 2], -u[:, 1], u[:, 0]
    return P + c * (np.eye(3) - P) + s * Sk
