"""Dwell times of symbolic stops that null the cycle integral of constant-bias
terms (a linear system in the dwells).
"""
import math
from collections.abc import Sequence
from typing import cast

import numpy as np

from ..schemes import Scheme, SchemeError, Stop
from ..timeline import Timeline
from .terms import ModulationError, parse_claim


def derive_dwells(scheme: Scheme, null: Sequence[str]) -> dict[str, float]:
    """Dwell times that null the cycle integral of constant-bias terms.

    The bias integral ``int C_bp e_i dt`` is linear in the dwell times, so
    the symbolic dwells solve a linear system; it must be consistent (the
    residual of the least-squares solution must vanish) and give positive
    dwells.

    Parameters
    ----------
    scheme : Scheme with symbolic stops.
    null : list of str, bias terms (``"gyro_bias_x@horizontal"``, ...).

    Returns
    -------
    dict symbol -> dwell, s
    """
    syms = scheme.symbols
    if not syms:
        return {}
    rows = []
    for claim in null:
        term, comps = parse_claim(claim)
        if "_bias_" not in term:
            raise ModulationError(f"dwells can only be derived to null bias terms, not {term!r}")
        rows.append(("xyz".index(term[-1]), comps))
    # C_bp at a stop does not depend on any dwell: build with unit dwells
    unit = scheme.with_dwells({s: 1.0 for s in syms})
    tl = Timeline(unit)
    fixed = np.zeros((3, 3))
    coef = {s: np.zeros((3, 3)) for s in syms}
    for k, _seg in enumerate(unit.segments):
        a = tl.starts[k]
        block = tl.integral_C_bp(a, a + tl.durations[k])
        orig = scheme.segments[k]
        if isinstance(orig, Stop) and math.isnan(orig.duration):
            coef[cast(str, orig.symbol)] += block      # a stop without a duration has a symbol
        else:
            fixed += block
    A_rows, b_rows = [], []
    for axis, comps in rows:
        for c in comps:
            A_rows.append([coef[s][c, axis] for s in syms])
            b_rows.append(-fixed[c, axis])
    A, b = np.array(A_rows), np.array(b_rows)
    x, *_ = np.linalg.lstsq(A, b, rcond=None)
    scale = max(1.0, float(np.max(np.abs(fixed))))
    resid = float(np.max(np.abs(A @ x - b))) if len(b) else 0.0
    if resid > 1e-9 * scale or not np.all(x > 0):
        raise SchemeError(f"no positive dwells {', '.join(syms)} null {', '.join(null)}: "
                          f"least-squares dwells {np.round(x, 6).tolist()} s leave a residual of {resid:.3g} s")
    return {s: float(v) for s, v in zip(syms, x)}
