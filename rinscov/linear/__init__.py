"""The linearised error-state model and what is built on it: the psi/phi
model (:mod:`.errormodel`), its deterministic and covariance propagation
(:mod:`.propagate`), error budgets (:mod:`.budget`), Kalman and consider
analysis (:mod:`.kalman`), the static error modes (:mod:`.modes`) and the
output-level fusion baseline (:mod:`.outputfusion`).

Independent of the nonlinear truth simulator (:mod:`rinscov.truth`), so
that the cross-check between the two compares two independent computations.
"""
