"""Fusion selectors: whose IMU data the navigation uses, at every instant.

A :class:`Selector` turns a :class:`~rinscov.schemes.JointSchedule` and a
policy into a piecewise-constant weight function over one cycle:
``pieces = ((t_start, t_end, w), ...)`` with ``w`` of shape (n_imu,),
non-negative and summing to one.  Selection policies put all weight on one
IMU; blends spread it.  Every piece is checked: an IMU with weight must be
stopped throughout the piece (the joint scheme navigates only on stopped-IMU
data, paper section 3.2).

Policies
--------
``paper``  the explicit table named ``paper`` in the schedule file (the
           split stated under eqs. 21-22);
``hold``   stay on an IMU until it starts to rotate, then switch to the
           stopped IMU that will stay stopped longest;
``latest`` always use the IMU that stopped most recently;
any other name is looked up among the schedule's tables; a
:class:`WeightedPolicy` gives blends.
"""
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .checks import FloatArray
from .schemes import FusionTable, JointSchedule, SchemeError
from .timeline import Timeline

TILE_TOL = 1e-9
RULES = ("hold", "latest")
"""Fusion rules computed from the schedule itself (no table needed)."""


def policy_names(schedule: JointSchedule) -> tuple[str, ...]:
    """The policy names a schedule accepts: the :data:`RULES` and its tables'
    names (``paper`` where the file gives that table).

    Parameters
    ----------
    schedule : JointSchedule
        The joint schedule.
    """
    return tuple(t.name for t in schedule.tables) + tuple(r for r in RULES if r not in
                                                           {t.name for t in schedule.tables})


@dataclass(frozen=True)
class WeightedPolicy:
    """Explicit blend: ``pieces = ((t_start, t_end, weights), ...)`` tiling
    one cycle, weights (n_imu,) non-negative summing to one."""
    name: str
    pieces: tuple[tuple[float, float, Sequence[float] | FloatArray], ...]


Policy: TypeAlias = str | FusionTable | WeightedPolicy
"""A fusion policy: a rule or table name, an explicit table or a blend."""


class Selector:
    """Weights of each IMU over time for a joint schedule and a policy.

    Parameters
    ----------
    schedule : JointSchedule
    policy : str, FusionTable or WeightedPolicy
    """

    def __init__(self, schedule: JointSchedule, policy: Policy = "paper") -> None:
        self.schedule = schedule
        self.timelines = tuple(Timeline(s, lag) for s, lag in zip(schedule.schemes, schedule.lags))
        self.n_imu = len(self.timelines)
        self.period = schedule.period
        if isinstance(policy, WeightedPolicy):
            self.policy_name = policy.name
            pieces = [(float(a), float(b), np.asarray(w, dtype=float)) for a, b, w in policy.pieces]
        else:
            rows: Sequence[tuple[int, float, float]]
            if isinstance(policy, str) and policy == "hold":
                rows = self._rule(latest=False)
            elif isinstance(policy, str) and policy == "latest":
                rows = self._rule(latest=True)
            else:
                table = policy if isinstance(policy, FusionTable) else schedule.table(policy)
                rows = table.rows
            self.policy_name = policy if isinstance(policy, str) else policy.name
            pieces = [(float(a), float(b), np.eye(self.n_imu)[k]) for k, a, b in rows]
        self.pieces = tuple(self._validate(pieces))
        self._starts = np.array([p[0] for p in self.pieces])
        self._W = np.stack([p[2] for p in self.pieces])

    # -------------------------------------------------------------- rules
    def _rule(self, latest: bool, warmup: int = 2) -> list[tuple[int, float, float]]:
        """Rows ``(imu, t_start, t_end)`` of the ``hold`` or ``latest`` rule.

        The rule runs over ``warmup`` cycles before ``[0, T)`` and one after,
        on the elementary intervals between all segment boundaries, so that a
        stop that began in the previous cycle keeps its true start time and
        ``hold`` carries the IMU it holds across the cycle boundary.  The
        cycle it returns must repeat in the next one.
        """
        T = self.period
        lo, hi = -warmup * T, 2.0 * T
        edges = np.unique(np.concatenate([[lo, 0.0, T, hi]] + [tl.boundaries(lo, hi) for tl in self.timelines]))
        mids = 0.5 * (edges[:-1] + edges[1:])
        stopped = np.stack([tl.is_stopped(mids) for tl in self.timelines], axis=1)
        n_el = len(mids)
        since = np.full((n_el, self.n_imu), -np.inf)     # start of the current stop
        until = np.full((n_el, self.n_imu), np.inf)      # end of the current stop
        for k in range(self.n_imu):
            for e in range(n_el):
                if stopped[e, k]:
                    since[e, k] = since[e - 1, k] if e > 0 and stopped[e - 1, k] else edges[e]
            for e in range(n_el - 1, -1, -1):
                if stopped[e, k]:
                    until[e, k] = until[e + 1, k] if e + 1 < n_el and stopped[e + 1, k] else edges[e + 1]
        choice, cur = np.zeros(n_el, dtype=int), None
        for e in range(n_el):
            cand = np.flatnonzero(stopped[e])
            if len(cand) == 0:
                raise SchemeError(f"schedule {self.schedule.name!r}: no IMU is stopped during "
                                  f"[{edges[e]:.6g}, {edges[e + 1]:.6g}) s")
            if latest:
                cur = int(cand[np.argmax(since[e, cand])])
            elif cur is None or not stopped[e, cur]:
                cur = int(cand[np.argmax(until[e, cand])])
            choice[e] = cur
        # the cycle [0, T) must repeat in [T, 2T)
        a = (mids > 0.0) & (mids < T)
        b = (mids > T) & (mids < 2.0 * T)
        pa = [(int(c), round(m, 6)) for c, m in zip(choice[a], mids[a])]
        pb = [(int(c), round(m - T, 6)) for c, m in zip(choice[b], mids[b])]
        if pa != pb:
            raise SchemeError(f"policy {'latest' if latest else 'hold'!r} does not settle into a selection "
                              f"that repeats every cycle for schedule {self.schedule.name!r}")
        rows: list[tuple[int, float, float]] = []
        for el in np.flatnonzero(a):
            k, t0, t1 = int(choice[el]), float(edges[el]), float(edges[el + 1])
            if rows and rows[-1][0] == k:
                rows[-1] = (k, rows[-1][1], t1)
            else:
                rows.append((k, t0, t1))
        return rows

    # ---------------------------------------------------------- validation
    def _validate(self, pieces: list[tuple[float, float, FloatArray]]) -> list[tuple[float, float, FloatArray]]:
        T = self.period
        name = self.policy_name
        if not pieces:
            raise SchemeError(f"policy {name!r}: no pieces")
        pieces = sorted(pieces, key=lambda p: p[0])
        t = 0.0
        for a, b, w in pieces:
            if abs(a - t) > TILE_TOL * T:
                raise SchemeError(f"policy {name!r}: pieces must tile the cycle [0, {T:g}) s; "
                                  f"gap or overlap at {t:g} s (next piece starts at {a:g} s)")
            if not b > a:
                raise SchemeError(f"policy {name!r}: piece [{a:g}, {b:g}) s is empty or reversed")
            if w.shape != (self.n_imu,) or np.any(w < 0) or abs(w.sum() - 1.0) > 1e-12:
                raise SchemeError(f"policy {name!r}: weights {w} must be {self.n_imu} non-negative "
                                  "numbers summing to one")
            t = b
        if abs(t - T) > TILE_TOL * T:
            raise SchemeError(f"policy {name!r}: pieces end at {t:g} s, the cycle at {T:g} s")
        out = []
        for a, b, w in pieces:
            a = 0.0 if abs(a) <= TILE_TOL * T else a
            b = T if abs(b - T) <= TILE_TOL * T else b
            out.append((a, b, w))
            # the mount of every weighted IMU must be still over the whole piece
            edges = np.unique(np.concatenate([[a, b]] + [tl.boundaries(a, b) for tl in self.timelines]))
            mids = 0.5 * (edges[:-1] + edges[1:])
            for k in np.flatnonzero(w > 0):
                moving = ~self.timelines[k].is_stopped(mids)
                if np.any(moving):
                    bad = mids[moving][0]
                    raise SchemeError(f"policy {name!r}: IMU {k + 1} is selected during [{a:g}, {b:g}) s "
                                      f"but rotates at {bad:g} s")
        return out

    # -------------------------------------------------------------- queries
    def weights(self, t: ArrayLike) -> FloatArray:
        """Weight of each IMU at times ``t`` (s), shape (n, n_imu)."""
        tc = np.mod(np.asarray(t, dtype=float), self.period)
        j = np.clip(np.searchsorted(self._starts, tc, side="right") - 1, 0, len(self.pieces) - 1)
        return self._W[j]

    def select(self, t: ArrayLike) -> NDArray[np.intp]:
        """Index of the IMU with the largest weight at times ``t``, (n,) int."""
        return np.argmax(self.weights(t), axis=1)

    @property
    def is_selection(self) -> bool:
        """True when every piece uses a single IMU."""
        return bool(np.all(np.max(self._W, axis=1) == 1.0))

    def boundaries(self, t_a: float, t_b: float) -> FloatArray:
        """Switch times of the selector in ``[t_a, t_b]``, s."""
        T = self.period
        out = [m * T + self._starts for m in range(int(np.floor(t_a / T)) - 1, int(np.floor(t_b / T)) + 2)]
        b = np.concatenate(out)
        return b[(b >= t_a) & (b <= t_b)]

    def position_totals(self) -> list[dict[str, float]]:
        """Weighted time each IMU is used at each stop label over one cycle.

        Returns
        -------
        list (one dict per IMU) of {label: seconds}
        """
        out: list[dict[str, float]] = [dict() for _ in range(self.n_imu)]
        for a, b, w in self.pieces:
            edges = np.unique(np.concatenate([[a, b]] + [tl.boundaries(a, b) for tl in self.timelines]))
            for lo, hi in zip(edges[:-1], edges[1:]):
                mid = 0.5 * (lo + hi)
                for k in np.flatnonzero(w > 0):
                    lab = self.timelines[k].label(np.array([mid]))[0]
                    out[k][lab] = out[k].get(lab, 0.0) + w[k] * (hi - lo)
        return out
