"""Scheme and fusion design by convex optimisation (cvxpy).

Two design problems share one idea: at rest, the cycle integral of a
constant bias, ``int C_bp e_i dt`` (paper eqs. 13, 16, 17, 21, 22), is
*linear* in the unknowns, so "null the horizontal drift" is a set of linear
equalities, and the criteria of both problems are convex.

Modules: :mod:`.dwells` (the dwell design, :func:`design_dwells`),
:mod:`.fusion` (the fusion design, :func:`design_fusion`, and the criteria
of any set of fusion weights), :mod:`.position` (fusion weights that
minimise the propagated horizontal position error,
:func:`design_fusion_position`) and :mod:`.solver` (the convex solver and
the error they share).

Certificates: every result carries the constraint residuals evaluated
independently of the solver (closed-form integrals of the final, polished
solution) and, for fusion designs, the same criteria evaluated for the
comparison policies (``paper``, ``hold``).
"""
from .dwells import DEFAULT_NULL, DWELL_OBJECTIVES, DwellDesign, design_dwells
from .fusion import (
    FUSION_OBJECTIVES,
    WEIGHT_ZERO,
    FusionCriteria,
    FusionDesign,
    Intervals,
    design_fusion,
    fusion_criteria,
    intervals,
    policy_weights,
)
from .position import PositionDesign, design_fusion_position, position_error
from .solver import RESIDUAL_TOL, DesignError, H

__all__ = [
    "DEFAULT_NULL",
    "DWELL_OBJECTIVES",
    "FUSION_OBJECTIVES",
    "H",
    "RESIDUAL_TOL",
    "WEIGHT_ZERO",
    "DesignError",
    "DwellDesign",
    "FusionCriteria",
    "FusionDesign",
    "Intervals",
    "PositionDesign",
    "design_dwells",
    "design_fusion",
    "design_fusion_position",
    "fusion_criteria",
    "intervals",
    "policy_weights",
    "position_error",
]
