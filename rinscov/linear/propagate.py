"""Deterministic and covariance propagation of the linear error model.

Discretisation
--------------
Time is cut into sub-intervals on which the model is smooth: the step grid
``k * step`` of the scenario, split at every segment boundary of every mount,
every fusion-selector switch, every requested output or update time and every
zero crossing of a sensor input component (where ``|x|`` of the asymmetric
scale factor has a kink).  On a sub-interval ``[t, t + h]`` with the
navigation block ``F`` frozen (exactly constant for a static vehicle; taken
at the midpoint for a moving one, whose ``F`` drifts at the transport rate):

* ``Phi_nav = expm(F h)`` (scipy);
* the sensor-to-navigation block ``int_0^h e^{F (h - s)} B(t + s) Phi_ss(s) ds``
  exactly as ``Gamma(h) B`` when the input matrix is constant (static
  vehicle, every weighted IMU stopped; ``Gamma`` from the exponential of an
  augmented matrix), otherwise by ``quad_nodes``-point Gauss-Legendre
  quadrature (error ``O(h^(2 m))`` relative on smooth inputs);
* white noise driving the navigation block (ARW, VRW) by Van Loan's method
  when its density is constant over the sub-interval, otherwise by the same
  quadrature of ``int e^{F (h-s)} W(t+s) e^{F^T (h-s)} ds``; noise driving
  sensor states (random walks, Gauss-Markov) by nested quadrature.

Covariance steps use the block structure ``Phi = [[A, N], [0, D]]`` (``D``
diagonal) and write both triangles, so ``P`` stays exactly symmetric.

Fast path
---------
For a static vehicle every term is periodic with the scheme / schedule
period ``T``.  The transitions between the requested in-cycle offsets are
built once by stepping through one cycle, the one-cycle transition and noise
(monodromy) are composed from them, and whole cycles are crossed by
repeated squaring (``(Phi, Q) o (Phi, Q) = (Phi^2, Phi Q Phi^T + Q)``).
Outputs inside a cycle (the ripple) come from the in-cycle transitions.

Moving fast path
----------------
A vehicle at constant speed and course, with sea-state oscillation periods
commensurate with the scheme period, has an error model that repeats with
the common period ``T`` (:attr:`ErrorModel.cycle`) but for the slow drift of
its position (latitude: Earth rate, transport rate, gravity), which changes
every term smoothly from one cycle to the next, and for its damping-mode
switches, which cut the run into stretches fitted on their own (a cycle
with a switch inside is stepped).  So the transitions of cycle
``k`` between the in-cycle offsets of the outputs, ``(A, N, D, Q)`` exactly
as the step path builds them, are smooth functions of ``k``: they are
computed step by step on a few cycles near the Chebyshev-Lobatto points of
``[0, K - 1]`` (degree 8, nine cycles), interpolated in ``k`` for every
other cycle (Lagrange), and applied cycle after cycle.  One more cycle, half
way between the last two nodes that are not neighbours (near the end, where
the interpolant is worst), is stepped and compared: the path is used only when every interpolated map there is
within :data:`CYCLIC_TOL` (1e-12) of the stepped one; else degree 12; else
the run is cut into two windows, each fitted the same way, down to windows
of :data:`CYCLIC_MIN_WINDOW` cycles that are stepped (a long run whose
latitude changes by tens of degrees: 30 days at 15 kn on 080 deg takes two
windows).  Where less than 1.5x would be gained, or where the outputs
inside a cycle are so many that its maps would pass
:data:`CYCLIC_MAX_BYTES`, the step path runs instead.  The part after the
last whole cycle is stepped.  A fit is kept per process for the same model
and outputs (a Kalman analysis's unaided run reuses the aided run's).  Cost:
about ten cycles of stepping and one small product per output, instead of
every step.  (On the joint ship over 72 h, 432 cycles, the interpolation
error is ~4e-12 at degree 6 and ~1e-14 at degree 8, round-off of the
stepped maps.)

Measurement updates
-------------------
``updates`` is a sequence of :class:`UpdateEvent`; at each event time the
propagation stops, calls ``event.apply(t, x, P)`` and continues with the
``(x, P)`` it returns (a Kalman update, a reset).  Both paths honour them.
"""
import hashlib
import json
import math
import os
import pickle
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, TypeAlias, cast

import numba
import numpy as np
from numpy.polynomial.legendre import leggauss
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm, matrix_balance

from ..atomic import write_atomic
from ..checks import FloatArray
from ..errors import RinscovError
from ..scenario import Scenario
from .errormodel import OUTPUTS, ErrorModel, NoiseSource

GRID_TOL = 1e-9          # s: grid points closer than this are merged
BATCH = 2048             # sub-intervals per vectorised batch
TINY_INPUT = {1: 1e-14, 2: 1e-10}   # rad/s, m/s^2: inputs this small have no kink worth splitting at
METHODS = ("auto", "fast", "steps")
KINK_TOL = 1e-9          # of a sub-interval: the zero crossings of sensor inputs (a kink dt off costs ~dt^2)
CHUNK = 256              # output times per advance of the step path (bounds the saved block)
Progress: TypeAlias = Callable[[float, float], object]
"""A progress callback, called as ``progress(done, total)``."""
Sink: TypeAlias = Callable[[int, "FloatArray", "list[FloatArray]"], object]
"""Receives ``(i, X, covs)`` at output time ``times[i]``: what it keeps is
all the propagation keeps (:func:`run`)."""
NoiseBlocks: TypeAlias = tuple[FloatArray, FloatArray | None, FloatArray | None]
"""``(Qnn, Qns, Qss)`` of one noise group over a batch of sub-intervals (the
last two None when no source of the group drives sensor states)."""


class PropagationError(RinscovError):
    """A propagation request that cannot be honoured."""


@dataclass(frozen=True)
class UpdateEvent:
    """A measurement update or reset at ``time`` (s): ``apply(t, x, P)``
    returns the new ``(x, P)`` (full state vector and covariance)."""
    time: float
    apply: Callable[[float, FloatArray, FloatArray], tuple[ArrayLike, ArrayLike]]
    name: str = ""


# ====================================================================== kernels
@numba.njit(cache=True)
def _cov_steps(A: FloatArray, N: FloatArray, D: FloatArray, Qnn: FloatArray, Qns: FloatArray, Qss: FloatArray,
               sensor_q: bool, nav_only: bool, P: FloatArray, save: NDArray[np.int64],
               P_out: FloatArray) -> None:   # pragma: no cover
    K = A.shape[0]
    nn = A.shape[1]
    n = P.shape[0]
    m = n - nn
    U = np.empty((nn, nn))
    V = np.empty((nn, m))
    for k in range(K):
        a = A[k]
        b = N[k]
        d = D[k]
        if nav_only:
            for i in range(nn):
                for j in range(nn):
                    s = 0.0
                    for l in range(nn):
                        s += a[i, l] * P[l, j]
                    U[i, j] = s
            for i in range(nn):
                for j in range(i, nn):
                    s = Qnn[k, i, j]
                    for l in range(nn):
                        s += U[i, l] * a[j, l]
                    P[i, j] = s
                    P[j, i] = s
        else:
            for i in range(nn):
                for j in range(nn):
                    s = 0.0
                    for l in range(nn):
                        s += a[i, l] * P[l, j]
                    for l in range(m):
                        s += b[i, l] * P[nn + l, j]
                    U[i, j] = s
            for i in range(nn):
                for j in range(m):
                    s = 0.0
                    for l in range(nn):
                        s += a[i, l] * P[l, nn + j]
                    for l in range(m):
                        s += b[i, l] * P[nn + l, nn + j]
                    V[i, j] = s
            for i in range(nn):
                for j in range(i, nn):
                    s = Qnn[k, i, j]
                    for l in range(nn):
                        s += U[i, l] * a[j, l]
                    for l in range(m):
                        s += V[i, l] * b[j, l]
                    P[i, j] = s
                    P[j, i] = s
            for i in range(nn):
                for j in range(m):
                    s = V[i, j] * d[j]
                    if sensor_q:
                        s += Qns[k, i, j]
                    P[i, nn + j] = s
                    P[nn + j, i] = s
            for i in range(m):
                for j in range(m):
                    P[nn + i, nn + j] *= d[i] * d[j]
                if sensor_q:
                    P[nn + i, nn + i] += Qss[k, i]
        if save[k] >= 0:
            P_out[save[k]] = P


@numba.njit(cache=True)
def _det_steps(A: FloatArray, N: FloatArray, D: FloatArray, X: FloatArray, save: NDArray[np.int64],
               X_out: FloatArray) -> None:   # pragma: no cover
    K = A.shape[0]
    nn = A.shape[1]
    n, C = X.shape
    m = n - nn
    tmp = np.empty(nn)
    for k in range(K):
        a = A[k]
        b = N[k]
        d = D[k]
        for c in range(C):
            for i in range(nn):
                s = 0.0
                for l in range(nn):
                    s += a[i, l] * X[l, c]
                for l in range(m):
                    s += b[i, l] * X[nn + l, c]
                tmp[i] = s
            for i in range(nn):
                X[i, c] = tmp[i]
            for i in range(m):
                X[nn + i, c] *= d[i]
        if save[k] >= 0:
            X_out[save[k]] = X


@numba.njit(cache=True)
def _compose_steps(A: FloatArray, N: FloatArray, D: FloatArray, A_acc: FloatArray, N_acc: FloatArray,
                   D_acc: FloatArray) -> None:   # pragma: no cover
    """``[[A_acc, N_acc], [0, D_acc]]`` <- the steps ``[[A_k, N_k], [0, D_k]]``
    applied in turn, in place (the block form of :func:`_det_steps` on the
    identity: a seventh of its work for 69 states)."""
    K = A.shape[0]
    nn = A.shape[1]
    m = D.shape[1]
    tA = np.empty((nn, nn))
    tN = np.empty((nn, m))
    for k in range(K):
        a = A[k]
        b = N[k]
        for i in range(nn):
            for j in range(nn):
                s = 0.0
                for l in range(nn):
                    s += a[i, l] * A_acc[l, j]
                tA[i, j] = s
            for j in range(m):
                s = b[i, j] * D_acc[j]
                for l in range(nn):
                    s += a[i, l] * N_acc[l, j]
                tN[i, j] = s
        A_acc[:, :] = tA
        N_acc[:, :] = tN
        for j in range(m):
            D_acc[j] *= D[k, j]


@numba.njit(cache=True)
def _apply_cov_q(A: FloatArray, N: FloatArray, D: FloatArray, P: FloatArray,
                 Q: FloatArray) -> FloatArray:   # pragma: no cover
    """``Phi P Phi^T + Q`` for ``Phi = [[A, N], [0, diag(D)]]``, P and Q full
    symmetric (N, N); both triangles written, so the result is exactly
    symmetric."""
    nn = A.shape[0]
    n = P.shape[0]
    m = n - nn
    U = np.empty((nn, nn))
    V = np.empty((nn, m))
    out = np.empty((n, n))
    # independent random constants keep the sensor block diagonal (no
    # update has correlated them yet): N P_ss is then a column scaling
    diag = True
    for i in range(m):
        for j in range(m):
            if i != j and P[nn + i, nn + j] != 0.0:
                diag = False
                break
        if not diag:
            break
    for i in range(nn):
        for j in range(nn):
            s = 0.0
            for l in range(nn):
                s += A[i, l] * P[l, j]
            for l in range(m):
                s += N[i, l] * P[nn + l, j]
            U[i, j] = s
        for j in range(m):
            s = 0.0
            for l in range(nn):
                s += A[i, l] * P[l, nn + j]
            if diag:
                s += N[i, j] * P[nn + j, nn + j]
            else:
                for l in range(m):
                    s += N[i, l] * P[nn + l, nn + j]
            V[i, j] = s
    for i in range(nn):
        for j in range(i, nn):
            s = Q[i, j]
            for l in range(nn):
                s += U[i, l] * A[j, l]
            for l in range(m):
                s += V[i, l] * N[j, l]
            out[i, j] = s
            out[j, i] = s
        for j in range(m):
            v = V[i, j] * D[j] + Q[i, nn + j]
            out[i, nn + j] = v
            out[nn + j, i] = v
    for i in range(m):
        for j in range(i, m):
            v = D[i] * P[nn + i, nn + j] * D[j] + Q[nn + i, nn + j]
            out[nn + i, nn + j] = v
            out[nn + j, nn + i] = v
    return out


# ============================================================ block transitions
@dataclass
class Transition:
    """``Phi = [[A, N], [0, diag(D)]]`` and one accumulated noise ``Q`` (full
    N x N) per noise group, over some interval."""
    A: FloatArray
    N: FloatArray
    D: FloatArray
    Q: list[FloatArray]

    @property
    def Phi(self) -> FloatArray:
        nn = len(self.A)
        n = nn + len(self.D)
        P = np.zeros((n, n))
        P[:nn, :nn] = self.A
        P[:nn, nn:] = self.N
        P[nn:, nn:] = np.diag(self.D)
        return P


def _apply_det(A: FloatArray, N: FloatArray, D: FloatArray, X: FloatArray) -> FloatArray:
    out = np.empty_like(X)
    nn = len(A)
    out[:nn] = A @ X[:nn] + N @ X[nn:]
    out[nn:] = D[:, None] * X[nn:]
    return out


def compose(first: Transition, second: Transition) -> Transition:
    """Transition of ``first`` followed by ``second``."""
    A = second.A @ first.A
    N = second.A @ first.N + second.N * first.D[None, :]
    D = second.D * first.D
    Q = [_apply_cov_q(second.A, second.N, second.D, q1, q2) for q1, q2 in zip(first.Q, second.Q)]
    return Transition(A, N, D, Q)


# ================================================================== propagator
def expm_batch(M: ArrayLike) -> FloatArray:
    """``expm`` of a stack of matrices (..., n, n).

    The stack is first balanced by one diagonal similarity with power-of-two
    entries (exact in floating point; LAPACK's ``gebal`` on the elementwise
    largest magnitudes): an inertial error model mixes radians, m/s and m,
    and balancing brings a one-second step from ``||F h|| ~ g`` down to the
    Schuler scale ``~1e-3``, where no squaring is needed.  Then, for
    ``||M||_inf <= 64``: a Taylor series after scaling to norm <= 1/8 where
    needed and squaring back (Moler & Van Loan 2003, method 3), of the
    lowest degree whose remainder bound ``x^(k+1) e^x / (k+1)!`` is below
    ``2^-56 x^3`` (entries of up to third order in the step, such as
    position from attitude through velocity, stay exact to round-off:
    degree 7 for a one-second step, 12 at ``x = 1/8``); larger matrices go
    to :func:`scipy.linalg.expm`."""
    return expm_scaled(M, np.ones(1))[0]


def expm_scaled(M: ArrayLike, thetas: ArrayLike) -> FloatArray:
    """``expm(theta M)`` for each ``theta`` in ``thetas`` (in [0, 1]) and each
    matrix of the stack ``M`` (..., n, n): (len(thetas), ..., n, n).  One
    balancing and one set of powers of ``M`` serve every theta (the method of
    :func:`expm_batch`; its degree bound holds for theta <= 1)."""
    M = np.asarray(M, dtype=float)
    th = np.asarray(thetas, dtype=float).ravel()
    n = M.shape[-1]
    if not M.size:
        return np.zeros((len(th),) + M.shape)
    ref = np.max(np.abs(M.reshape(-1, n, n)), axis=0)
    scale = matrix_balance(ref, permute=False, separate=True)[1][0] if n > 1 else np.ones(1)
    Mb = M * (1.0 / scale)[:, None] * scale[None, :]           # S^-1 M S, exact (powers of two)
    norm = float(np.max(np.sum(np.abs(Mb), axis=-1)))
    if norm > 64.0:
        # long steps: repeated squaring would cost accuracy; scipy's Pade
        # (Al-Mohy & Higham 2009) is the better tool there
        return np.stack([expm(M * t) for t in th])
    sq = max(0, int(math.ceil(math.log2(norm / 0.125)))) if norm > 0.125 else 0
    if sq and len(th) > 1:          # squaring is per theta
        return np.stack([expm_scaled(M * t, np.ones(1))[0] for t in th])
    X = Mb / 2.0**sq
    x = norm / 2.0**sq
    # the remainder relative to x^3: entries of third order in the step
    # (position from attitude through velocity) keep full precision too
    degree, bound = 3, x * math.exp(x) / 24.0
    while bound > 2.0**-56 and degree < 16:
        degree += 1
        bound *= x / (degree + 1)
    eye = np.broadcast_to(np.eye(n), M.shape)
    E = np.empty((len(th),) + M.shape)
    E[:] = eye
    term = eye.copy()
    for k in range(1, degree + 1):
        term = np.matmul(term, X) / k
        for i, t in enumerate(th):
            E[i] += term * t**k
    for _ in range(sq):
        E = np.matmul(E, E)
    return E * scale[:, None] * (1.0 / scale)[None, :]       # S E S^-1


class _ExpCache:
    """``expm(F u)`` for a constant F, cached on the rounded ``u``."""

    def __init__(self, F: FloatArray) -> None:
        self.F = F
        self.cache: dict[float, FloatArray] = {}

    def __call__(self, u: ArrayLike) -> FloatArray:
        u = np.asarray(u, dtype=float)
        flat = np.round(u.ravel(), 12)
        uniq, inv = np.unique(flat, return_inverse=True)
        missing = [x for x in uniq if x not in self.cache]
        if missing:
            E = expm(self.F[None] * np.array(missing)[:, None, None])
            for x, e in zip(missing, E):
                self.cache[x] = e
        out = np.stack([self.cache[x] for x in uniq])[inv]
        return out.reshape(u.shape + self.F.shape)


def _illinois(value: Callable[[FloatArray, NDArray[np.intp]], FloatArray], a: FloatArray, b: FloatArray,
              fa: FloatArray, fb: FloatArray) -> FloatArray:
    """Roots of smooth functions bracketed by ``[a, b]`` (``fa``, ``fb`` of
    opposite signs), all at once by the Illinois variant of regula falsi
    (superlinear, and the bracket shrinks from both sides).  ``value(t,
    rows)`` evaluates the functions ``rows`` at times ``t``.  Converged when
    the bracket is below :data:`KINK_TOL` of its initial width (or a few
    units of round-off of the times) or a value is below 1e-12 of the values
    at the ends (the root to round-off); (n,) s."""
    a, b, fa, fb = (np.array(v, dtype=float) for v in (a, b, fa, fb))
    # KINK_TOL of the width (a kink misplaced by dt changes an integral by ~dt^2),
    # or the resolution of the times themselves
    tol = np.maximum(np.abs(b - a) * KINK_TOL, 8.0 * np.finfo(float).eps * np.maximum(np.abs(a), np.abs(b)))
    ftol = 1e-12 * np.maximum(np.abs(fa), np.abs(fb))      # a value this small is the root to round-off
    root = 0.5 * (a + b)
    act = np.arange(len(a))
    for _ in range(100):
        if not len(act):
            break
        A, B, FA, FB = a[act], b[act], fa[act], fb[act]
        c = B - FB * (B - A) / (FB - FA)
        lo, hi = np.minimum(A, B), np.maximum(A, B)
        c = np.where((c > lo) & (c < hi), c, 0.5 * (A + B))     # round-off guard: stay inside
        fc = value(c, act)
        opp = np.sign(fc) != np.sign(FB)                          # the root lies between B and c
        a[act] = np.where(opp, B, A)
        fa[act] = np.where(opp, FB, 0.5 * FA)                     # Illinois: halve the kept end's value
        b[act], fb[act] = c, fc
        hit = np.abs(fc) <= ftol[act]
        done = (np.abs(b[act] - a[act]) <= tol[act]) | hit
        root[act] = np.where(hit, c, 0.5 * (a[act] + b[act]))
        act = act[~done]
    else:   # pragma: no cover - regula falsi with the Illinois step converges in ~10 iterations
        raise PropagationError("internal: the zero crossings of a sensor input did not converge")
    return root


class Propagator:
    """Step transitions and propagation of one :class:`ErrorModel`.

    Parameters
    ----------
    model : ErrorModel
    step : float, s (default: the scenario's step)
    quad_nodes : int, Gauss-Legendre nodes per sub-interval where the input
        matrix varies
    groups : list of lists of NoiseSource, or None (one group with every
        source).  Each group's noise is accumulated separately.
    """

    def __init__(self, model: ErrorModel, step: float | None = None, quad_nodes: int = 4,
                 groups: Iterable[Iterable[NoiseSource]] | None = None) -> None:
        self.model = model
        self.step = float(step if step is not None else model.scenario.step)
        if not self.step > 0:
            raise PropagationError(f"step must be positive, got {self.step}")
        if not (isinstance(quad_nodes, int) and 1 <= quad_nodes <= 16):
            raise PropagationError(f"quad_nodes must be an integer in 1..16, got {quad_nodes!r}")
        xi, wi = leggauss(quad_nodes)
        self.u = 0.5 * (1.0 + xi)
        self.wq = 0.5 * wi
        self.groups = [list(model.noise_sources)] if groups is None else [list(g) for g in groups]
        self.n = model.n
        self.nn = model.n_nav
        self.m = model.n_sensor
        self._static_F = model.F_constant
        self._E = _ExpCache(self._static_F) if self._static_F is not None else None
        self._gamma_cache: dict[tuple[float, float], FloatArray] = {}
        self._vanloan_cache: dict[bytes, FloatArray] = {}
        decays = np.unique(model.decay)
        self._decay_groups = [(d, np.flatnonzero(model.decay == d)) for d in decays]

    # ---------------------------------------------------------------- grid
    def grid(self, t_a: float, t_b: float, must: ArrayLike = ()) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Sub-interval edges over ``[t_a, t_b]`` and the constant-input flag
        of each sub-interval: ``(edges (K+1,), const (K,))``."""
        model, h = self.model, self.step
        k0 = math.ceil(t_a / h - 1e-12)
        k1 = math.floor(t_b / h + 1e-12)
        reg = np.arange(k0, k1 + 1, dtype=float) * h
        mp = np.concatenate([[t_a, t_b], model.breaks(t_a, t_b), np.asarray(must, dtype=float).ravel()])
        mp = np.unique(mp[(mp >= t_a) & (mp <= t_b)])
        keep = np.concatenate([[True], np.diff(mp) > GRID_TOL])
        mp = mp[keep]
        if mp[-1] != t_b:
            mp[-1] = t_b
        if len(reg):
            j = np.searchsorted(mp, reg)
            lo = mp[np.clip(j - 1, 0, len(mp) - 1)]
            hi = mp[np.clip(j, 0, len(mp) - 1)]
            reg = reg[np.minimum(np.abs(reg - lo), np.abs(reg - hi)) > GRID_TOL]
        edges = np.unique(np.concatenate([mp, reg]))
        const = model.constant_input(0.5 * (edges[:-1] + edges[1:]))
        if not np.all(const):
            edges = self._split_kinks(edges, const)
            const = model.constant_input(0.5 * (edges[:-1] + edges[1:]))
        return edges, const

    def _split_kinks(self, edges: FloatArray, const: NDArray[np.bool_]) -> FloatArray:
        """Insert the zero crossings of every sensor input component inside
        the varying sub-intervals (the kinks of |x|)."""
        model = self.model
        idx = np.flatnonzero(~const)
        a, b = edges[idx], edges[idx + 1]
        h = b - a
        ta, tb = a + 1e-7 * h, b - 1e-7 * h
        kin_a, kin_b = model.kinematics(ta), model.kinematics(tb)
        w = kin_a[3]
        lo_l, hi_l, sel = [], [], []
        for k in range(model.n_imu):
            for which in (1, 2):
                xa, xb = kin_a[which][k], kin_b[which][k]
                flag = ((np.sign(xa) * np.sign(xb) < 0)
                        & (np.maximum(np.abs(xa), np.abs(xb)) > TINY_INPUT[which])
                        & (w[:, k] > 0)[:, None])
                for i, c in zip(*np.nonzero(flag)):
                    lo_l.append(ta[i])
                    hi_l.append(tb[i])
                    sel.append((k, which, c, np.sign(xa[i, c]), i))
        roots: list[float] = []
        if sel:
            kk = np.array([s[0] for s in sel])
            ww = np.array([s[1] for s in sel])
            cc = np.array([s[2] for s in sel])
            idx_i = np.array([s[4] for s in sel])

            def value(t: FloatArray, rows: NDArray[np.intp]) -> FloatArray:
                kin = model.kinematics(t)
                j = np.arange(len(t))
                return np.where(ww[rows] == 1, kin[1][kk[rows], j, cc[rows]], kin[2][kk[rows], j, cc[rows]])
            roots = list(_illinois(value, np.array(lo_l), np.array(hi_l),
                                   np.where(ww == 1, kin_a[1][kk, idx_i, cc], kin_a[2][kk, idx_i, cc]),
                                   np.where(ww == 1, kin_b[1][kk, idx_i, cc], kin_b[2][kk, idx_i, cc])))
        if not roots:
            return edges
        r = np.sort(np.array(roots))
        j = np.searchsorted(edges, r)
        d = np.minimum(np.abs(r - edges[np.clip(j - 1, 0, len(edges) - 1)]),
                       np.abs(r - edges[np.clip(j, 0, len(edges) - 1)]))
        return np.unique(np.concatenate([edges, r[d > GRID_TOL]]))

    # ----------------------------------------------------------- transitions
    def _expF(self, F: FloatArray, u: FloatArray) -> FloatArray:
        """expm(F u): F (nn, nn) static or (K, nn, nn); u (K, ...)."""
        if self._E is not None:
            return self._E(u)
        shape = u.shape
        nn = F.shape[-1]
        Fk = F.reshape((F.shape[0],) + (1,) * (len(shape) - 1) + (nn, nn))
        M = np.broadcast_to(Fk, shape + (nn, nn)) * u[..., None, None]
        return expm_batch(M)

    def _gamma(self, F: FloatArray, h: FloatArray, d: float) -> FloatArray:
        """``int_0^h e^{F (h - s)} e^{-d s} ds`` for each h (K,) -> (K, nn, nn)."""
        nn = self.nn
        I9 = np.eye(nn)

        def one(Fk: FloatArray, hk: float) -> FloatArray:
            M = np.zeros((2 * nn, 2 * nn))
            M[:nn, :nn] = Fk
            M[:nn, nn:] = I9
            M[nn:, nn:] = -d * I9
            return expm(M * hk)[:nn, nn:]
        if self._static_F is not None:
            out = np.empty((len(h), nn, nn))
            hr = np.round(h, 12)
            for x in np.unique(hr):
                key = (x, d)
                if key not in self._gamma_cache:
                    self._gamma_cache[key] = one(self._static_F, x)
                out[hr == x] = self._gamma_cache[key]
            return out
        return np.stack([one(Fk, hk) for Fk, hk in zip(F, h)])

    def _vanloan(self, F: FloatArray, h: FloatArray, W: FloatArray) -> FloatArray:
        """``int_0^h e^{F s} W e^{F^T s} ds`` for constant W (K, nn, nn)."""
        nn = self.nn

        def one(Fk: FloatArray, hk: float, Wk: FloatArray) -> FloatArray:
            M = np.zeros((2 * nn, 2 * nn))
            M[:nn, :nn] = -Fk
            M[:nn, nn:] = Wk
            M[nn:, nn:] = Fk.T
            E = expm(M * hk)
            Q = E[nn:, nn:].T @ E[:nn, nn:]
            return 0.5 * (Q + Q.T)
        out = np.empty((len(h), nn, nn))
        if self._static_F is not None:
            hr = np.round(h, 12)
            for i in range(len(h)):
                kb = hr[i].tobytes() + W[i].tobytes()
                q = self._vanloan_cache.get(kb)
                if q is None:
                    q = self._vanloan_cache[kb] = one(self._static_F, hr[i], W[i])
                out[i] = q
            return out
        for i in range(len(h)):
            out[i] = one(F[i], h[i], W[i])
        return out

    def transitions(self, a: FloatArray, b: FloatArray, const: NDArray[np.bool_]) -> dict[str, Any]:
        """Block transitions of the sub-intervals ``[a_k, b_k]``.

        Returns
        -------
        dict with A (K, nn, nn), N (K, nn, m), D (K, m) and Q, a list (one
        per group) of ``(Qnn (K,nn,nn), Qns (K,nn,m) or None, Qss (K,m) or
        None)``, ``nn`` the navigation block (:attr:`ErrorModel.n_nav`).
        """
        model = self.model
        K = len(a)
        h = b - a
        mid = 0.5 * (a + b)
        m, u, wq = self.m, self.u, self.wq
        if self._static_F is not None:
            F = self._static_F
            A = cast(_ExpCache, self._E)(h)              # a static F has its cache
        else:
            F = model.F_nav_many(mid)
            # A = e^{F h} and, at the nodes of the varying sub-intervals,
            # e^{F (h - s_j)} = e^{F h (1 - u_j)}: one series for all
            Es = expm_scaled(F * h[:, None, None], np.concatenate([[1.0], 1.0 - self.u]))
            A = Es[0]
        D = np.exp(-model.decay[None, :] * h[:, None])
        N = np.zeros((K, self.nn, m))
        ic, iv = np.flatnonzero(const), np.flatnonzero(~const)
        Fc = F if self._static_F is not None else F[ic]
        Fv = F if self._static_F is not None else F[iv]
        kin_c = model.kinematics(mid[ic]) if len(ic) else None
        Bc = model.B(mid[ic], kin_c) if len(ic) else None
        if len(ic):
            for d, cols in self._decay_groups:
                G = self._gamma(Fc, h[ic], d)
                N[np.ix_(ic, np.arange(self.nn), cols)] = np.einsum("kij,kjc->kic", G, cast(FloatArray, Bc)[:, :, cols])
        if len(iv):
            s = h[iv, None] * u[None, :]                      # (Kv, q)
            tn = a[iv, None] + s
            kin_v = model.kinematics(tn.ravel())
            Bv = model.B(tn.ravel(), kin_v).reshape(len(iv), len(u), self.nn, m)
            Ev = self._expF(Fv, h[iv, None] - s) if self._static_F is not None \
                else np.swapaxes(Es[1:, iv], 0, 1)              # (Kv, q, nn, nn)
            decay_s = np.exp(-model.decay[None, None, :] * s[:, :, None])   # (Kv, q, m)
            wts = h[iv, None] * wq[None, :]
            Bw = Bv * (decay_s * wts[:, :, None])[:, :, None, :]
            N[iv] = np.matmul(Ev, Bw).sum(axis=1)
        Q: list[NoiseBlocks] = []
        nested = None
        for group in self.groups:
            Qnn = np.zeros((K, self.nn, self.nn))
            Qns: FloatArray | None = None
            Qss: FloatArray | None = None
            for src in group:
                if src.kind == "nav":
                    if len(ic):
                        W = model.nav_noise(src, mid[ic], kin_c)
                        Qnn[ic] += self._vanloan(Fc, h[ic], W)
                    if len(iv):
                        W = model.nav_noise(src, tn.ravel(), kin_v).reshape(len(iv), len(u), self.nn, self.nn)
                        EW = np.matmul(Ev, W * wts[:, :, None, None])
                        Qnn[iv] += np.matmul(EW, np.swapaxes(Ev, -1, -2)).sum(axis=1)
                else:
                    if Qns is None:
                        Qns = np.zeros((K, self.nn, m))
                        Qss = np.zeros((K, m))
                    if nested is None:
                        nested = self._nested(a, h, F, Bc, ic, iv)
                    self._sensor_noise(src, h, nested, Qnn, Qns, cast(FloatArray, Qss))   # set with Qns
            Q.append((Qnn, Qns, Qss))
        return dict(A=A, N=N, D=D, Q=Q)

    def _nested(self, a: FloatArray, h: FloatArray, F: FloatArray, Bc: FloatArray | None, ic: NDArray[np.intp],
                iv: NDArray[np.intp]) -> dict[str, FloatArray]:
        """Nodes, weights, input matrix and exponentials of the nested
        quadrature, shared by every sensor-noise source of a batch."""
        model, u, wq = self.model, self.u, self.wq
        cols = np.unique(np.concatenate([np.array(src.states) - self.nn for g in self.groups for src in g
                                         if src.kind == "sensor"]))
        K, nq = len(a), len(u)
        s = h[:, None] * u[None, :]                                   # (K, q)
        r = s[:, :, None] + (h[:, None, None] - s[:, :, None]) * u[None, None, :]   # (K, q, q)
        wr = (h[:, None] - s)[:, :, None] * wq[None, None, :]          # (K, q, q)
        BS = np.zeros((K, nq, nq, self.nn, len(cols)))
        if len(ic):
            BS[ic] = cast(FloatArray, Bc)[:, None, None][..., cols]      # given with ic
        if len(iv):
            tv = (a[iv, None, None] + r[iv]).ravel()     # absolute times of the nested nodes
            log_only = bool(np.all(np.isin(cols, model.log_columns)))     # e.g. the sea current alone
            # only noise-driven states: no log constants, no lever arms
            BS[iv] = model.B(tv, imus=not log_only, constants=False)[..., cols].reshape(
                len(iv), nq, nq, self.nn, len(cols))
        if self._static_F is not None:
            E = self._expF(F, h[:, None, None] - r)                   # (K, q, q, nn, nn)
        else:   # h - r = h (1 - u_j)(1 - u_l): one series for all nodes
            th = ((1.0 - u)[:, None] * (1.0 - u)[None, :]).ravel()
            E = np.moveaxis(expm_scaled(F * h[:, None, None], th), 0, 1).reshape(K, nq, nq, self.nn, self.nn)
        EB = np.matmul(E, BS) * wr[..., None, None]                   # (K, q, q, 9, |cols|)
        return dict(cols=cols, s=s, r=r, EB=EB)

    def _sensor_noise(self, src: NoiseSource, h: FloatArray, nested: Mapping[str, FloatArray], Qnn: FloatArray,
                      Qns: FloatArray, Qss: FloatArray) -> None:
        """Nested Gauss-Legendre quadrature of the noise of a source that
        drives sensor states (see the module docstring)."""
        model, wq = self.model, self.wq
        S = np.array(src.states) - self.nn
        q = np.array(src.intensity)
        dS = model.decay[S]
        s, r = nested["s"], nested["r"]
        EB = nested["EB"][..., np.searchsorted(nested["cols"], S)]    # (K, q, q, 9, |S|)
        dec = np.exp(-dS[None, None, None, :] * (r - s[:, :, None])[..., None])
        Nj = np.einsum("kjlac,kjlc->kjac", EB, dec)                    # (K, q, 9, |S|)
        phis = np.exp(-dS[None, None, :] * (h[:, None] - s)[..., None])   # (K, q, |S|)
        wts = h[:, None] * wq[None, :]
        Qnn += np.einsum("kj,kjac,c,kjbc->kab", wts, Nj, q, Nj)
        Qns[:, :, S] += np.einsum("kj,kjac,c,kjc->kac", wts, Nj, q, phis)
        Qss[:, S] += np.einsum("kj,c,kjc->kc", wts, q, phis**2)

    # ----------------------------------------------------------- stepping
    def advance(self, t_a: float, t_b: float, X: FloatArray, covs: Sequence[FloatArray], save_times: ArrayLike = (),
                progress: Progress | None = None, must: ArrayLike = ()) -> tuple[FloatArray, list[FloatArray]]:
        """Propagate from ``t_a`` to ``t_b`` in place.

        Parameters
        ----------
        X : (N, c) deterministic columns (state vectors or transition columns)
        covs : list (one per group) of (N, N) covariances, updated in place
        save_times : sorted times in ``(t_a, t_b]`` whose ``X`` and ``covs``
            are returned

        Returns
        -------
        X_saved (n_save, N, c), covs_saved list of (n_save, N, N)
        """
        save_times = np.asarray(save_times, dtype=float)
        edges, const = self.grid(t_a, t_b, np.concatenate([save_times, np.asarray(must, float)]))
        K = len(const)
        slot = np.full(K, -1, dtype=np.int64)
        if len(save_times):
            j = np.clip(np.searchsorted(edges, save_times), 1, len(edges) - 1)
            j = np.where(np.abs(edges[j - 1] - save_times) < np.abs(edges[j] - save_times), j - 1, j)
            if np.any(np.abs(edges[j] - save_times) > 2 * GRID_TOL) or np.any(j < 1):
                raise PropagationError("internal: a save time is not on the grid")
            slot[j - 1] = np.arange(len(save_times))
        ns = len(save_times)
        X_out = np.zeros((ns,) + X.shape)
        P_out = [np.zeros((ns,) + P.shape) for P in covs]
        nav_only = [all(s.kind == "nav" for s in g) for g in self.groups]
        for lo in range(0, K, BATCH):
            hi = min(K, lo + BATCH)
            tr = self.transitions(edges[lo:hi], edges[lo + 1:hi + 1], const[lo:hi])
            sv = slot[lo:hi]
            if X.shape[1]:
                _det_steps(tr["A"], tr["N"], tr["D"], X, sv, X_out)
            for g, P in enumerate(covs):
                Qnn, Qns, Qss = tr["Q"][g]
                sq = Qns is not None
                no = nav_only[g] and not np.any(P[self.nn:])
                _cov_steps(tr["A"], tr["N"], tr["D"], Qnn,
                           Qns if sq else np.zeros((1, 1, 1)), Qss if sq else np.zeros((1, 1)),
                           sq, no, P, sv, P_out[g])
            if progress is not None:
                progress(hi, K)
        return X_out, P_out

    def segment(self, t_a: float, t_b: float, must: ArrayLike = ()) -> Transition:
        """:class:`Transition` from ``t_a`` to ``t_b`` (step by step)."""
        return self.segments(np.array([t_a, t_b], dtype=float), must)[0]

    def segments(self, bounds: ArrayLike, must: ArrayLike = ()) -> list[Transition]:
        """:class:`Transition` over each ``[bounds[i], bounds[i + 1]]``
        (increasing), step by step, in one pass over one grid."""
        bounds = np.asarray(bounds, dtype=float)
        edges, const = self.grid(bounds[0], bounds[-1], np.concatenate([bounds[1:-1], np.asarray(must, float)]))
        j = np.clip(np.searchsorted(edges, bounds), 1, len(edges) - 1)
        j = np.where(np.abs(edges[j - 1] - bounds) < np.abs(edges[j] - bounds), j - 1, j)
        if np.any(np.abs(edges[j] - bounds) > 2 * GRID_TOL):
            raise PropagationError("internal: a segment bound is not on the grid")
        K = len(const)
        nav_only = [all(s.kind == "nav" for s in g) for g in self.groups]
        no_save, no_out = np.full(BATCH, -1, dtype=np.int64), np.zeros((1, self.n, self.n))
        out: list[Transition] = []
        piece = 0

        def fresh() -> tuple[FloatArray, FloatArray, FloatArray, list[FloatArray]]:
            return (np.eye(self.nn), np.zeros((self.nn, self.m)), np.ones(self.m),
                    [np.zeros((self.n, self.n)) for _ in self.groups])
        A_acc, N_acc, D_acc, covs = fresh()
        for lo in range(0, K, BATCH):
            hi = min(K, lo + BATCH)
            tr = self.transitions(edges[lo:hi], edges[lo + 1:hi + 1], const[lo:hi])
            a = lo
            while a < hi:
                b = min(hi, int(j[piece + 1]))               # the current piece ends at edge j[piece + 1]
                sl = slice(a - lo, b - lo)
                _compose_steps(tr["A"][sl], tr["N"][sl], tr["D"][sl], A_acc, N_acc, D_acc)
                for g, P in enumerate(covs):
                    Qnn, Qns, Qss = tr["Q"][g]
                    sq = Qns is not None
                    _cov_steps(tr["A"][sl], tr["N"][sl], tr["D"][sl], Qnn[sl],
                               cast(FloatArray, Qns)[sl] if sq else np.zeros((1, 1, 1)),
                               cast(FloatArray, Qss)[sl] if sq else np.zeros((1, 1)),
                               sq, nav_only[g] and not np.any(P[self.nn:]), P, no_save[:b - a], no_out)
                a = b
                if b == int(j[piece + 1]):
                    out.append(Transition(A_acc, N_acc, D_acc, covs))
                    A_acc, N_acc, D_acc, covs = fresh()
                    piece += 1
                    if piece == len(bounds) - 1:
                        break
        return out


# ============================================================ the two drivers
def _checkpoints(times: Iterable[float], updates: Iterable[UpdateEvent]) -> FloatArray:
    pts = sorted(set(float(t) for t in times) | set(float(e.time) for e in updates))
    return np.array(pts)


def run(model: ErrorModel, times: ArrayLike, X0: ArrayLike, covs0: Sequence[ArrayLike], method: str = "auto",
        step: float | None = None, quad_nodes: int = 4, groups: Iterable[Iterable[NoiseSource]] | None = None,
        updates: Iterable[UpdateEvent] = (),
        progress: Progress | None = None, sink: Sink | None = None,
        info: dict[str, Any] | None = None) -> tuple[FloatArray, list[FloatArray], str]:
    """Propagate deterministic columns ``X0`` (N, c) and covariances
    ``covs0`` (one per noise group) to the sorted ``times`` (s, >= 0).

    Parameters
    ----------
    model : ErrorModel
    times : (n_t,) array, s
        Non-negative, strictly increasing output times.
    X0 : (N, c) array
        Deterministic initial state columns, SI units of the states.
    covs0 : list of (N, N) arrays
        Initial covariance of each noise group.
    method : {"auto", "fast", "steps"}
        ``fast`` needs a periodic model; ``auto`` uses it when it can.
    step, quad_nodes, groups : as in :class:`Propagator`.
        ``step`` s (default the scenario's); ``quad_nodes`` Gauss-Legendre
        nodes per sub-interval; ``groups`` lists of NoiseSource or None.
    updates : sequence of UpdateEvent
        Measurement updates or resets, at positive times.
    progress : callable (done, total) or None
        Called as the propagation advances.
    sink : callable (i, X, covs) or None
        Called at each output time ``times[i]`` with the state columns and
        covariances there (arrays the propagation goes on to overwrite: copy
        what is kept).  With a sink nothing is stacked, so memory does not
        grow with the number of output times.
    info : dict or None
        Filled with what the moving fast path did, when it ran (its cycle,
        windows with their degree and checked interpolation error).

    Returns
    -------
    X (n_t, N, c), covs list of (n_t, N, N) (empty (0, ...) arrays with a
    sink), method used.
    """
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or len(times) == 0:
        raise PropagationError("times must be a non-empty 1-D array")
    if np.any(np.diff(times) <= 0) or times[0] < 0:
        raise PropagationError("times must be non-negative and strictly increasing")
    if method not in METHODS:
        raise PropagationError(f"method must be one of {METHODS}, got {method!r}")
    if method == "fast" and not (model.periodic or model.cycle is not None):
        raise PropagationError("the fast path needs a model that repeats: a static vehicle, or a moving one at "
                               "constant speed and course with sea-state periods commensurate with the scheme "
                               "period; closed schemes and one navigation mode")
    updates = sorted(updates, key=lambda e: e.time)
    for e in updates:
        if not e.time > 0:
            raise PropagationError(f"update times must be positive, got {e.time}")
    use_fast = method in ("fast", "auto") and (model.periodic or model.cycle is not None)
    prop = Propagator(model, step=step, quad_nodes=quad_nodes, groups=groups)
    if len(covs0) != len(prop.groups):
        raise PropagationError("one initial covariance per noise group is needed")
    X = np.array(X0, dtype=float, order="C")
    covs = [np.array(P, dtype=float, order="C") for P in covs0]
    n_keep = 0 if sink is not None else len(times)
    Xs = np.zeros((n_keep,) + X.shape)
    Ps = [np.zeros((n_keep,) + P.shape) for P in covs]

    def stack(i: int, X: FloatArray, covs: list[FloatArray]) -> None:
        Xs[i] = X
        for g, P in enumerate(covs):
            Ps[g][i] = P
    out = sink if sink is not None else stack
    if not use_fast:
        _run_steps(prop, times, X, covs, updates, progress, out)
    elif model.periodic:
        _run_fast(prop, times, X, covs, updates, progress, out)
    elif (done := _run_cyclic(prop, times, X, covs, updates, progress, out)) is not None:
        if info is not None:
            info.update(done)
    else:
        if method == "fast":
            raise PropagationError("the moving fast path does not apply: too few cycles of "
                                   f"{model.cycle:g} s in the run, or the cycle maps vary too fast to interpolate")
        _run_steps(prop, times, X, covs, updates, progress, out)
        use_fast = False
    return Xs, Ps, "fast" if use_fast else "steps"


def _run_steps(prop: Propagator, times: FloatArray, X: FloatArray, covs: list[FloatArray],
               updates: Sequence[UpdateEvent], progress: Progress | None, sink: Sink, t_start: float = 0.0) -> None:
    """Step by step from ``t_start`` (``X``, ``covs`` there; outputs and
    updates at or before it are the caller's)."""
    cps = _checkpoints(times, updates)
    ev = {float(e.time): e for e in updates}
    out_index = {float(t): i for i, t in enumerate(times)}
    t_now = t_start
    if t_start == 0.0 and 0.0 in out_index:
        sink(out_index[0.0], X, covs)
    # stretches between update events, advanced CHUNK output times at a time
    # (outputs are grid points, so the grid is the same as in one advance)
    bounds = [t for t in cps if t in ev] + ([cps[-1]] if cps[-1] not in ev else [])
    total = max(cps[-1], 1e-30)
    for t_end in bounds:
        if t_end <= t_now:
            continue
        inside = [float(t) for t in times if t_now < t <= t_end]
        ends = inside[CHUNK - 1::CHUNK]
        if not ends or ends[-1] != t_end:
            ends.append(t_end)
        for t_stop in ends:
            part = [t for t in inside if t_now < t <= t_stop]

            def prog(done: float, tot: float, t0: float = t_now, t1: float = t_stop) -> None:
                if progress is not None:
                    progress(t0 + (t1 - t0) * done / tot, total)
            Xo, Po = prop.advance(t_now, t_stop, X, covs, part, prog)
            for j, t in enumerate(part):
                sink(out_index[t], Xo[j], [P[j] for P in Po])
            t_now = t_stop
        if t_end in ev:
            X, covs = _apply_event(ev[t_end], t_end, X, covs)
            if t_end in out_index:   # outputs at an update time are the posterior
                sink(out_index[t_end], X, covs)


def _apply_event(event: UpdateEvent, t: float, X: FloatArray,
                 covs: Sequence[FloatArray]) -> tuple[FloatArray, list[FloatArray]]:
    if X.shape[1] != 1 or len(covs) != 1:
        raise PropagationError("updates need one state vector and one covariance")
    x, P = event.apply(t, X[:, 0].copy(), covs[0].copy())
    x = np.asarray(x, dtype=float)
    P = np.asarray(P, dtype=float)
    if x.shape != (X.shape[0],) or P.shape != covs[0].shape:
        raise PropagationError(f"update {event.name!r} returned arrays of the wrong shape")
    return np.ascontiguousarray(x[:, None]), [np.ascontiguousarray(0.5 * (P + P.T))]


def _run_fast(prop: Propagator, times: FloatArray, X: FloatArray, covs: list[FloatArray],
              updates: Sequence[UpdateEvent], progress: Progress | None, sink: Sink) -> None:
    model = prop.model
    T = model.period
    cps = _checkpoints(times, updates)
    ev = {float(e.time): e for e in updates}
    tol = GRID_TOL
    n_cyc = np.floor(cps / T + tol / T).astype(np.int64)
    tau = cps - n_cyc * T
    tau = np.where(np.abs(tau) <= tol, 0.0, tau)
    offsets = np.unique(np.concatenate([[0.0, T], tau]))
    offsets = offsets[np.concatenate([[True], np.diff(offsets) > tol])]
    offsets[-1] = T
    segs = []
    total_off = len(offsets) - 1
    for i in range(total_off):
        segs.append(prop.segment(offsets[i], offsets[i + 1]))
        if progress is not None:
            progress(0.5 * (i + 1) / total_off, 1.0)
    j_of = np.searchsorted(offsets, tau - tol)
    cycle = segs[0]
    for s in segs[1:]:
        cycle = compose(cycle, s)
    powers = [cycle]

    def power(k: int) -> Transition:
        while len(powers) <= k:
            powers.append(compose(powers[-1], powers[-1]))
        return powers[k]

    def apply(tr: Transition, X: FloatArray, covs: list[FloatArray]) -> tuple[FloatArray, list[FloatArray]]:
        X = _apply_det(tr.A, tr.N, tr.D, X) if X.shape[1] else X
        covs = [_apply_cov_q(tr.A, tr.N, tr.D, P, q) for P, q in zip(covs, tr.Q)]
        return X, covs

    out_index = {float(t): i for i, t in enumerate(times)}
    cur_n, cur_j = 0, 0
    for c, (t, n, j) in enumerate(zip(cps, n_cyc, j_of)):
        if n > cur_n:
            for s in segs[cur_j:]:
                X, covs = apply(s, X, covs)
            full = n - cur_n - 1
            b = 0
            while full:
                if full & 1:
                    X, covs = apply(power(b), X, covs)
                full >>= 1
                b += 1
            cur_n, cur_j = n, 0
        for s in segs[cur_j:j]:
            X, covs = apply(s, X, covs)
        cur_j = j
        if float(t) in ev:
            X, covs = _apply_event(ev[float(t)], float(t), X, covs)
        if float(t) in out_index:
            sink(out_index[float(t)], X, covs)
        if progress is not None:
            progress(0.5 + 0.5 * (c + 1) / len(cps), 1.0)


CYCLIC_DEGREES = (8, 12)
"""Polynomial degrees (in the cycle index) tried by the moving fast path."""
CYCLIC_TOL = 1e-12
"""Largest relative error of an interpolated cycle map (checked on a cycle
that is not a node) the moving fast path accepts."""


CYCLIC_MIN_WINDOW = 15
"""Fewest cycles in a window the moving fast path interpolates (below, 1.5x
is not gained over stepping them)."""


@dataclass
class Window:
    """Cycles ``[lo, hi)`` of the moving fast path: their maps interpolated
    through the stepped cycles ``nodes`` (``table``: per segment, the nodes'
    maps as rows, and D) at ``degree`` with the checked ``error``, or, with
    ``nodes`` None, stepped one by one."""
    lo: int
    hi: int
    nodes: NDArray[np.int64] | None
    table: list[tuple[FloatArray, FloatArray]]
    degree: int
    error: float


CYCLIC_MAX_BYTES = 512 * 2**20
"""Memory the moving fast path may hold in cycle maps (a dense output grid
inside the cycle multiplies them); beyond, the step path runs."""
CYCLE_MAPS_MAX_BYTES = 64 * 2**20
"""Largest fit kept for reuse (:data:`CYCLE_MAPS_KEPT` of them)."""
CYCLE_MAPS_KEPT = 4
"""Moving fast path fits kept per process (a Kalman analysis propagates the
same model aided and unaided: the second run steps no cycle)."""
_CYCLE_MAPS: "OrderedDict[str, tuple[list[Window], dict[int, list[Transition]]]]" = OrderedDict()


def _cycle_key(prop: Propagator, T: float, K: int, offsets: FloatArray) -> str | None:
    """What the cycle maps depend on: the scenario but its aiding (which
    changes the model only through its states, in the key too), the
    formulation, the discretisation, the noise groups, the cycles and
    offsets, the fitting settings; None where the scenario cannot be
    serialised (no caching)."""
    model = prop.model
    try:
        blob = pickle.dumps((replace(model.scenario, aiding=None), model.formulation, model.states, prop.step,
                             prop.u.tolist(), [[src.name for src in g] for g in prop.groups], T, K,
                             offsets.tolist(), CYCLIC_DEGREES, CYCLIC_TOL, CYCLIC_MIN_WINDOW), protocol=4)
    except Exception:       # whatever stops the fingerprint only stops the reuse
        return None
    return hashlib.sha256(blob).hexdigest()


def _stretches(model: ErrorModel, T: float, K: int) -> list[tuple[int, int, bool]]:
    """Cycles ``[0, K)`` cut at the damping-mode switches: ``(lo, hi,
    stepped_alone)``; a cycle with a switch inside is stepped on its own,
    a switch on a cycle boundary just cuts there."""
    cuts: set[int] = {0, K}
    alone: set[int] = set()
    for s in model.navigation.switches(0.0, K * T):
        k = int(math.floor(s / T + GRID_TOL / T))
        if abs(s - k * T) <= GRID_TOL:
            cuts.add(k)
        elif k < K:
            alone.add(k)
            cuts.update((k, k + 1))
    edges = sorted(c for c in cuts if 0 <= c <= K)
    return [(a, b, a in alone) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def _lobatto_cycles(K: int, degree: int) -> NDArray[np.int64]:
    """``degree + 1`` distinct cycle indices in ``[0, K - 1]`` near the
    Chebyshev-Lobatto points (both ends included)."""
    x = 0.5 * (K - 1) * (1.0 - np.cos(np.pi * np.arange(degree + 1) / degree))
    return np.unique(np.round(x).astype(np.int64))


def _lagrange(nodes: NDArray[np.int64], k: ArrayLike) -> FloatArray:
    """Weights of the Lagrange interpolant through ``nodes`` at ``k`` (scalar
    or (n,)): (len(nodes),) or (n, len(nodes))."""
    x = nodes.astype(float)
    kk = np.asarray(k, dtype=float)
    w = np.ones(kk.shape + (len(x),))
    for i in range(len(x)):
        for j in range(len(x)):
            if j != i:
                w[..., i] *= (kk - x[j]) / (x[i] - x[j])
    return w


def _run_cyclic(prop: Propagator, times: FloatArray, X: FloatArray, covs: list[FloatArray],
                updates: Sequence[UpdateEvent], progress: Progress | None, sink: Sink) -> dict[str, Any] | None:
    """The moving fast path (see the module docstring): what it did (cycle,
    windows with their degree and checked error, cycles stepped), or None,
    with nothing propagated, where it gains less than 1.5x."""
    model = prop.model
    T = cast(float, model.cycle)
    cps = _checkpoints(times, updates)
    ev = {float(e.time): e for e in updates}
    out_index = {float(t): i for i, t in enumerate(times)}
    tol = GRID_TOL
    K = int(math.floor(cps[-1] / T + tol / T))            # whole cycles before the last checkpoint
    n_cyc = np.floor(cps / T + tol / T).astype(np.int64)
    tau = cps - n_cyc * T
    tau = np.where(np.abs(tau) <= tol, 0.0, tau)
    ends = (tau == 0.0) & (n_cyc > 0)                      # n T closes cycle n - 1
    n_cyc = np.where(ends, n_cyc - 1, n_cyc)
    tau = np.where(ends, T, tau)
    head = (n_cyc < K) & (cps > 0.0)                       # the rest is the tail, stepped
    offsets = np.unique(np.concatenate([[0.0, T], tau[head]]))
    offsets = offsets[np.concatenate([[True], np.diff(offsets) > tol])]
    offsets[-1] = T
    J = len(offsets) - 1

    def cycle_maps(k: int) -> list[Transition]:
        return prop.segments(k * T + offsets)

    nn, m, N = prop.nn, prop.m, prop.n
    cuts = np.cumsum([0, nn * nn, nn * m] + [N * N] * len(covs))

    def stacked(maps: Sequence[list[Transition]]) -> list[tuple[FloatArray, FloatArray]]:
        """Per segment: the nodes' maps as rows (A, N, Q of each group flat), and D."""
        return [(np.stack([np.concatenate([mp[j].A.ravel(), mp[j].N.ravel()] + [q.ravel() for q in mp[j].Q])
                           for mp in maps]), maps[0][j].D) for j in range(J)]

    def interp(st: tuple[FloatArray, FloatArray], w: FloatArray) -> Transition:
        v = w @ st[0]
        return Transition(v[:cuts[1]].reshape(nn, nn), v[cuts[1]:cuts[2]].reshape(nn, m), st[1],
                          [v[cuts[2 + g]:cuts[3 + g]].reshape(N, N) for g in range(len(covs))])

    def rel(a: FloatArray, b: FloatArray) -> float:
        scale = float(np.max(np.abs(b)))
        return float(np.max(np.abs(a - b))) / scale if scale > 0 else float(np.max(np.abs(a)))

    cache: dict[int, list[Transition]] = {}

    def exact(ks: Sequence[int]) -> None:
        for k in ks:
            if k not in cache:
                cache[k] = cycle_maps(k)
                if progress is not None:        # the fit is most of the work: ~10 cycles
                    progress(min(0.8, 0.8 * len(cache) / (CYCLIC_DEGREES[0] + 2)), 1.0)

    def fit(lo: int, hi: int) -> list[Window]:
        """Windows covering cycles [lo, hi): interpolated where the check
        passes, halved where it does not, stepped cycle by cycle when small."""
        n = hi - lo
        for degree in CYCLIC_DEGREES:
            if 2 * n < 3 * (degree + 2):         # less than 1.5x gain over stepping every cycle
                break
            nodes = lo + _lobatto_cycles(n, degree)
            gaps = [i for i in range(len(nodes) - 1, 0, -1) if nodes[i] - nodes[i - 1] >= 2]
            if not gaps:
                break
            check = int((nodes[gaps[0] - 1] + nodes[gaps[0]]) // 2)     # not a node, near the end
            exact([int(k) for k in nodes] + [check])
            table = stacked([cache[int(k)] for k in nodes])
            w = _lagrange(nodes, check)
            err = max(max(rel(a.A, e.A), rel(a.N, e.N), *(rel(q, qe) for q, qe in zip(a.Q, e.Q)))
                      for a, e in zip((interp(st, w) for st in table), cache[check]))
            if err <= CYCLIC_TOL:
                return [Window(lo, hi, nodes, table, degree, err)]
        if n >= 2 * CYCLIC_MIN_WINDOW:
            return fit(lo, lo + n // 2) + fit(lo + n // 2, hi)
        return [Window(lo, hi, None, [], 0, 0.0)]

    # the maps of one cycle, and about twenty cycles of them kept (nodes, checks, tables)
    per_cycle = J * (nn * nn + nn * m + len(covs) * N * N) * 8.0
    if K < CYCLIC_MIN_WINDOW or 20 * per_cycle > CYCLIC_MAX_BYTES:
        return None                 # too short, or so many outputs per cycle that stepping is leaner
    key = _cycle_key(prop, T, K, offsets) if 20 * per_cycle <= CYCLE_MAPS_MAX_BYTES else None
    if key is not None and key in _CYCLE_MAPS:
        windows, cache = _CYCLE_MAPS[key]
        _CYCLE_MAPS.move_to_end(key)
    else:
        windows = []
        for lo, hi, stepped_alone in _stretches(model, T, K):
            windows += [Window(lo, hi, None, [], 0, 0.0)] if stepped_alone else fit(lo, hi)
        if key is not None:
            _CYCLE_MAPS[key] = (windows, cache)
            while len(_CYCLE_MAPS) > CYCLE_MAPS_KEPT:
                _CYCLE_MAPS.popitem(last=False)
    stepped = len(cache) + sum(w.hi - w.lo for w in windows if w.nodes is None)
    if 3 * stepped > 2 * K:                  # less than 1.5x gain: the step path instead
        return None
    info = {"cycle_s": T, "cycles": K, "stepped_cycles": stepped,
            "windows": [(w.lo, w.hi, w.degree, w.error) for w in windows]}

    def apply(tr: Transition, X: FloatArray, covs: list[FloatArray]) -> tuple[FloatArray, list[FloatArray]]:
        X = _apply_det(tr.A, tr.N, tr.D, X) if X.shape[1] else X
        covs = [_apply_cov_q(tr.A, tr.N, tr.D, P, q) for P, q in zip(covs, tr.Q)]
        return X, covs

    j_of = np.searchsorted(offsets, tau - tol)             # checkpoint c is the end of segment j_of - 1
    if 0.0 in out_index:
        sink(out_index[0.0], X, covs)
    pending = [(n, j, t) for t, n, j, hd in zip(cps.tolist(), n_cyc.tolist(), j_of.tolist(), head.tolist()) if hd]
    state: dict[str, Any] = {"X": X, "covs": covs, "p": 0}

    def one_cycle(k: int, maps: Sequence[Transition]) -> None:
        X, covs, p_i = state["X"], state["covs"], state["p"]
        for j in range(J):
            X, covs = apply(maps[j], X, covs)
            while p_i < len(pending) and pending[p_i][0] == k and pending[p_i][1] == j + 1:
                t = pending[p_i][2]
                if t in ev:
                    X, covs = _apply_event(ev[t], t, X, covs)
                if t in out_index:
                    sink(out_index[t], X, covs)
                p_i += 1
        state.update(X=X, covs=covs, p=p_i)
        if progress is not None:
            progress(0.8 + 0.2 * (k + 1) / K, 1.0)

    for win in windows:
        if win.nodes is None:
            exact(range(win.lo, win.hi))
        weights = _lagrange(win.nodes, np.arange(win.lo, win.hi)) if win.nodes is not None else None
        for k in range(win.lo, win.hi):
            maps = cache.get(k) if win.nodes is not None else cache.pop(k)     # stepped ones are not kept
            if maps is None:
                maps = [interp(st, cast(FloatArray, weights)[k - win.lo]) for st in win.table]
            one_cycle(k, maps)
    if cps[-1] > K * T + tol:
        _run_steps(prop, times, state["X"], state["covs"], updates, None, sink, t_start=K * T)
    return info


# ============================================================== results
@dataclass
class PropagationResult:
    """Errors of a scenario over time.

    Attributes
    ----------
    scenario : str
    formulation : "psi" or "phi"
    states : tuple of str, names of the N states
    time : (n,) s
    x : (n, N) deterministic error trajectory (stated values), SI; only the
        navigation block (n, n_nav) when the full covariance is not kept
        (its columns are ``x_states``)
    P : (n, N, N) covariance (stated values as 1-sigma), or None (no
        covariance, or not kept: see ``P_times``)
    outputs : tuple of str, :data:`rinscov.linear.errormodel.OUTPUTS`
    y : (n, 9) deterministic navigation output errors (m, m/s, rad)
    y_var : (n, 9) their variances, or None
    method : "fast" or "steps"
    meta : dict, settings of the run
    y_cov_EN : (n,) covariance of the east and north position errors, m^2,
        or None (with ``y_var``, the horizontal error ellipse)
    P_times : (m,) s, the times at which the full covariance ``P_kept`` is
        kept when ``P`` is not (:func:`propagate_scenario`'s ``keep_covariance``)
    P_kept : (m, N, N) or None
    x_states : tuple of str, names of the columns of ``x`` (``states`` or its
        navigation block); empty means ``states``
    """
    scenario: str
    formulation: str
    states: tuple[str, ...]
    time: FloatArray
    x: FloatArray
    P: FloatArray | None
    outputs: tuple[str, ...]
    y: FloatArray
    y_var: FloatArray | None
    method: str
    meta: dict[str, Any] = field(default_factory=dict)
    y_cov_EN: FloatArray | None = None
    P_times: FloatArray = field(default_factory=lambda: np.zeros(0))
    P_kept: FloatArray | None = None
    x_states: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.x_states:
            self.x_states = self.states

    def state(self, name: str) -> FloatArray:
        """Deterministic trajectory of one state, (n,)."""
        if name not in self.x_states:
            raise PropagationError(f"state {name!r} is not kept (only the navigation block is when the full "
                                   "covariance is not: keep_covariance=True keeps every state)")
        return self.x[:, self.x_states.index(name)]

    @property
    def sigma(self) -> FloatArray | None:
        """1-sigma of every state, (n, N) (None without covariance)."""
        return None if self.P is None else np.sqrt(np.maximum(np.einsum("nii->ni", self.P), 0.0))

    @property
    def horizontal(self) -> FloatArray:
        """Deterministic horizontal position error, m, (n,)."""
        return np.hypot(self.y[:, 0], self.y[:, 1])

    @property
    def horizontal_sigma(self) -> FloatArray | None:
        """``sqrt(var_E + var_N)``, m, (n,) or None."""
        return None if self.y_var is None else np.sqrt(self.y_var[:, 0] + self.y_var[:, 1])

    def cep(self, p: float = 0.5, index: ArrayLike | None = None) -> FloatArray | None:
        """Radius holding the horizontal error with probability ``p`` (0.5:
        CEP50, 0.95: CEP95) from the east-north covariance, m; None without
        covariance.

        One quadrature root-finding per output time (about a millisecond
        each): give ``index`` for the times wanted on a long grid.

        Parameters
        ----------
        p : float, probability in (0, 1)
        index : output indices (None: all)

        Returns
        -------
        (n,) array, m, or None
        """
        from ..cep import radius_of_probability
        if self.y_var is None or self.y_cov_EN is None:
            return None
        idx = np.arange(len(self.time)) if index is None else np.asarray(index, dtype=int)
        return np.array([radius_of_probability([[self.y_var[i, 0], self.y_cov_EN[i]],
                                                [self.y_cov_EN[i], self.y_var[i, 1]]], p) for i in idx])

    def _columns(self) -> dict[str, FloatArray]:
        cols = {"time_s": self.time}
        units = {"pos": "m", "vel": "m/s", "att": "rad"}
        for i, name in enumerate(self.outputs):
            cols[f"{name}_{units[name[:3]]}"] = self.y[:, i]
        cols["pos_H_m"] = self.horizontal
        if self.y_var is not None:
            for i, name in enumerate(self.outputs):
                cols[f"{name}_sigma_{units[name[:3]]}"] = np.sqrt(np.maximum(self.y_var[:, i], 0.0))
            cols["pos_H_sigma_m"] = cast(FloatArray, self.horizontal_sigma)     # y_var is given
        for i, name in enumerate(self.x_states):
            if "." not in name or name.startswith("loop."):      # the navigation block
                cols[f"x.{name}"] = self.x[:, i]
        return cols

    def to_csv(self, path: str | os.PathLike[str] | None = None) -> str:
        """CSV text (one row per output time); written to ``path`` if given."""
        cols = self._columns()
        lines = [",".join(cols)]
        arr = np.column_stack(list(cols.values()))
        for row in arr:
            lines.append(",".join(f"{v:.10g}" for v in row))
        text = "\n".join(lines) + "\n"
        if path is not None:
            write_atomic(path, text)
        return text

    def to_json(self, path: str | os.PathLike[str] | None = None) -> str:
        """JSON text: metadata, state names and the columns of :meth:`to_csv`."""
        doc = {"scenario": self.scenario, "formulation": self.formulation, "method": self.method,
               "states": list(self.states), "meta": self.meta,
               "columns": {k: np.asarray(v).tolist() for k, v in self._columns().items()}}
        text = json.dumps(doc, indent=1)
        if path is not None:
            write_atomic(path, text)
        return text


def propagate_scenario(scenario: Scenario, times: ArrayLike | None = None, covariance: bool = True,
                       progress: Progress | None = None, formulation: str = "psi", method: str = "auto",
                       step: float | None = None, quad_nodes: int = 4,
                       updates: Sequence[UpdateEvent] = (),
                       keep_covariance: bool | ArrayLike = True) -> PropagationResult:
    """Deterministic error trajectory and covariance of a scenario.

    Parameters
    ----------
    scenario : rinscov.scenario.Scenario
    times : array of s, or None (``scenario.output_times()``)
    covariance : bool, also propagate the covariance (stated values as 1-sigma)
    progress : callable(done, total) or None
    formulation : "psi" or "phi"
    method : "auto" (fast path when periodic), "fast" or "steps"
    step : s, or None (``scenario.step``)
    quad_nodes : Gauss-Legendre nodes per varying sub-interval
    updates : sequence of :class:`UpdateEvent`
    keep_covariance : bool or array of s
        True: keep the full covariance at every output time (``P``, n x N x N:
        38 KB per time for 69 states); False: keep only the output variances
        ``y_var`` and ``y_cov_EN``; an array of times (each one of ``times``):
        those, and the full covariance at them (``P_times``, ``P_kept``).
        Without ``P``, ``x`` keeps the navigation block only, and the memory
        per output time is ~300 bytes (``x``, ``y``, ``y_var``).

    Returns
    -------
    PropagationResult
    """
    model = ErrorModel(scenario, formulation)
    times = scenario.output_times() if times is None else np.asarray(times, dtype=float)
    x0 = model.initial_state()[:, None]
    covs0 = [np.diag(model.initial_sigma() ** 2)] if covariance else []
    groups: list[list[NoiseSource]] | None = None if covariance else []
    if not covariance and updates:
        raise PropagationError("updates need the covariance")
    keep_all = keep_covariance is True
    kept_t = np.zeros(0) if isinstance(keep_covariance, bool) else np.asarray(keep_covariance, dtype=float).ravel()
    kept_i = np.searchsorted(times, kept_t) if len(kept_t) else np.zeros(0, dtype=int)
    if len(kept_t) and (np.any(kept_i >= len(times)) or np.any(times[np.minimum(kept_i, len(times) - 1)] != kept_t)):
        raise PropagationError("keep_covariance times must be output times")
    n, N = len(times), model.n
    x_states = model.states if keep_all else model.states[:model.n_nav]
    x = np.zeros((n, len(x_states)))
    y = np.zeros((n, 9))
    y_var = np.zeros((n, 9)) if covariance else None
    y_cov = np.zeros(n) if covariance else None
    P = np.zeros((n, N, N)) if covariance and keep_all else None
    P_kept = np.zeros((len(kept_t), N, N)) if covariance and len(kept_t) else None
    slot = {int(i): k for k, i in enumerate(kept_i)}
    H_static = model.output_map(0.0) if model.trajectory.static else None
    block: dict[str, Any] = {"lo": 0, "H": np.zeros((0, 9, N))}

    def width(H: FloatArray) -> int:
        """Columns up to the last one H uses (the navigation block)."""
        nz = np.flatnonzero(np.any(H.reshape(-1, N) != 0.0, axis=0))
        return int(nz[-1]) + 1 if len(nz) else 1

    k_static = width(H_static) if H_static is not None else 0

    def H_at(i: int) -> tuple[FloatArray, int]:
        if H_static is not None:
            return H_static, k_static
        if not 0 <= i - block["lo"] < len(block["H"]):     # the maps of the next outputs, at once
            block["lo"], block["H"] = i, model.output_maps(times[i:i + 512])
            block["k"] = width(block["H"])
        return cast(FloatArray, block["H"][i - block["lo"]]), int(block["k"])

    def outputs(i: int, X: FloatArray, covs: list[FloatArray]) -> None:
        H, k = H_at(i)
        H = H[:, :k]                      # its zero columns cost nothing
        x[i] = X[:len(x_states), 0]
        y[i] = H @ X[:k, 0]
        if covariance:
            HP = H @ covs[0][:k, :k]
            cast(FloatArray, y_var)[i] = np.sum(HP * H, axis=1)
            cast(FloatArray, y_cov)[i] = HP[0] @ H[1]
            if P is not None:
                P[i] = covs[0]
            if i in slot:
                cast(FloatArray, P_kept)[slot[i]] = covs[0]
    info: dict[str, Any] = {}
    _, _, used = run(model, times, x0, covs0, method=method, step=step, quad_nodes=quad_nodes,
                     groups=groups, updates=updates, progress=progress, sink=outputs, info=info)
    return PropagationResult(scenario=scenario.name, formulation=formulation, states=model.states,
                             time=times, x=x, P=P, outputs=OUTPUTS, y=y, y_var=y_var, method=used,
                             meta={"step_s": float(step or scenario.step), "quad_nodes": quad_nodes,
                                   "vertical": scenario.vertical.mode,
                                   "latitude_deg": math.degrees(scenario.latitude),
                                   **({"moving_fast_path": info} if info else {})},
                             y_cov_EN=y_cov, P_times=kept_t, P_kept=P_kept, x_states=x_states)
