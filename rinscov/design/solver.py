"""What the design problems share: the convex solver (cvxpy, imported when
first needed), the solve with its fallback, the polish of a solution onto its
equality constraints, the accepted residual of the certificates, the
horizontal body components they null and the error they raise.
"""
import warnings
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..checks import FloatArray
from ..schemes import SchemeError

RESIDUAL_TOL = 1e-9          # relative to the cycle time: accepted constraint residual
H = (0, 1)                   # horizontal body components


class DesignError(SchemeError):
    """A design request that cannot be met; the message says what and why."""


def _cvxpy() -> ModuleType:
    import cvxpy as cp
    return cp


def _solve(prob: Any, solver: str | None = None) -> str:
    """Solve with ``solver`` or CLARABEL then SCS; return the solver's name."""
    cp = _cvxpy()
    order = [solver] if solver else ["CLARABEL", "SCS"]
    last = None
    for name in order:
        try:
            with warnings.catch_warnings():
                # an inaccurate solution is polished and certified by the caller
                warnings.filterwarnings("ignore", message="Solution may be inaccurate")
                if name == "CLARABEL":
                    prob.solve(solver=name, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10,
                               max_iter=500)
                else:
                    prob.solve(solver=name)
            if prob.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE, cp.INFEASIBLE, cp.UNBOUNDED,
                               cp.INFEASIBLE_INACCURATE):
                return name
        except cp.error.SolverError as exc:
            last = exc
    raise DesignError(f"no convex solver could solve the design problem ({last})")


def _project(x: FloatArray, A: FloatArray, b: FloatArray, free_mask: NDArray[np.bool_]) -> FloatArray:
    """Minimum-norm correction of ``x`` on the entries ``free_mask`` so that
    ``A x = b`` holds to round-off (solver output is accurate to ~1e-9)."""
    if A.size == 0 or not np.any(free_mask):
        return x
    r = A @ x - b
    Af = A[:, free_mask]
    dx, *_ = np.linalg.lstsq(Af, r, rcond=None)
    y = x.copy()
    y[free_mask] -= dx
    return y
