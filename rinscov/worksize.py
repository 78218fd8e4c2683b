"""The work and output size of a run, estimated before it starts.

A scenario with ``step = "1e-9 s"`` or ``duration = "1e6 h"``, a position
fix every microsecond or a 1 GHz truth simulation is a typing error, not a
job: it would run for days or exhaust memory before anything is printed.
Every command estimates its work from the scenario alone (no propagation)
and refuses it, with the estimate and the limit, when it exceeds
:data:`LIMITS`; ``allow_large=True`` (the CLI's ``--allow-large``) runs it
anyway.

The estimates
-------------
linear propagation
    ``steps x states**2`` operations: ``steps`` is the number of one-step
    transitions, ``duration / step`` step by step, or one cycle's steps plus
    one transition per output time on the fast path (static, periodic
    scenarios); ``states`` the error-state dimension of the model.
    Output: every output time keeps the state and, with the covariance, the
    ``states x states`` covariance (8-byte floats).
Kalman analysis
    The propagation above, once per filter model (twice for a consider
    analysis), plus one ``states**3`` update per measurement.
truth simulation
    ``samples = duration x sample_rate`` per run, times the number of runs;
    output ``9`` states per output time per run.
"""
import math
from dataclasses import dataclass
from typing import cast

from .errors import RinscovError
from .scenario import Scenario

LIMITS = {
    "operations": 5e10,        # ~ a 30-day moving-vehicle propagation at 1 s with 69 states is 1.2e10
    "samples": 2e10,           # IMU samples over all truth runs (72 h at 100 Hz is 2.6e7 per run)
    "output_bytes": 4 * 2**30,  # results kept in memory
    "updates": 1e7,            # Kalman measurement updates
}
"""Largest work a command starts without ``allow_large``."""


class WorkSizeError(RinscovError):
    """A run whose estimated work or output exceeds :data:`LIMITS`."""


@dataclass(frozen=True)
class WorkSize:
    """Estimated size of one command's work.

    Attributes
    ----------
    what : str
        The kind of run (``"linear propagation"``, ``"truth simulation"``, ...).
    operations : float
        Floating-point work, in units of one ``states**2`` product (linear)
        or one IMU sample (truth).
    samples : float
        IMU samples over all truth runs (0 for the linear model).
    output_bytes : float
        Memory the results take.
    updates : float
        Kalman measurement updates.
    states : int
        Error-state dimension (0 for the truth simulator).
    detail : str
        How the numbers came about, for the message.
    """
    what: str
    operations: float
    samples: float
    output_bytes: float
    updates: float
    states: int
    detail: str

    def excess(self) -> list[str]:
        """The limits this work exceeds, as phrases (empty when within)."""
        out = []
        if self.operations > LIMITS["operations"] and not self.samples:
            out.append(f"{self.operations:.3g} operations (limit {LIMITS['operations']:.3g})")
        if self.samples > LIMITS["samples"]:
            out.append(f"{self.samples:.3g} IMU samples (limit {LIMITS['samples']:.3g})")
        if self.output_bytes > LIMITS["output_bytes"]:
            out.append(f"{_bytes(self.output_bytes)} of results (limit {_bytes(LIMITS['output_bytes'])})")
        if self.updates > LIMITS["updates"]:
            out.append(f"{self.updates:.3g} measurement updates (limit {LIMITS['updates']:.3g})")
        return out


def _bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} EiB"


def _model(sc: Scenario) -> tuple[int, float | None]:
    """States of the scenario's error model, and its cycle (the moving fast path's), s, or None."""
    from .linear.errormodel import ErrorModel
    m = ErrorModel(sc)
    return m.n, m.cycle


MOVING_CYCLES = 10
"""Cycles the moving fast path steps (nine nodes and a check,
:mod:`rinscov.linear.propagate`)."""


def linear_work(sc: Scenario, n_outputs: int | None = None, covariance: bool = True, runs: int = 1,
                what: str = "linear propagation", keep_covariance: bool = True) -> WorkSize:
    """Work of propagating a scenario's linear error model.

    Parameters
    ----------
    sc : Scenario
        The scenario (its duration, step, output step and model).
    n_outputs : int or None
        Number of output times; None: the scenario's output grid.
    covariance : bool
        Whether the covariance is propagated.
    keep_covariance : bool
        Whether the full covariance is kept at every output time (else only
        the output variances, see :func:`rinscov.linear.propagate.propagate_scenario`).
    runs : int
        Number of propagations of this size (a consider analysis runs two).
    what : str
        Name of the run, for the message.
    """
    n, cycle = _model(sc)
    dt = sc.output_step or 60.0
    outs = float(n_outputs) if n_outputs is not None else math.floor(sc.duration / dt + 1e-9) + 2.0
    all_steps = sc.duration / sc.step
    periodic = sc.period is not None and sc.vehicle.static
    if periodic:
        steps = min(all_steps, cast(float, sc.period) / sc.step) + outs      # periodic: a period is given
        how = f"fast path: one {sc.period:g} s cycle at {sc.step:g} s and {outs:.3g} output times"
    elif cycle is not None and sc.duration >= 1.5 * MOVING_CYCLES * cycle:
        steps = MOVING_CYCLES * cycle / sc.step + outs
        how = (f"moving fast path: {MOVING_CYCLES} cycles of {cycle:g} s at {sc.step:g} s and "
               f"{outs:.3g} output times")
    else:
        steps = all_steps + outs
        how = f"step by step: {sc.duration:g} s at {sc.step:g} s = {all_steps:.3g} steps"
    per_output = (n + 9 + ((10 + (n * n if keep_covariance else 0)) if covariance else 0)) * 8.0
    return WorkSize(what=what, operations=runs * steps * n * n, samples=0.0, output_bytes=runs * outs * per_output,
                    updates=0.0, states=n, detail=f"{n} states; {how}")


def kalman_work(sc: Scenario, n_outputs: int | None = None) -> WorkSize:
    """Work of :func:`rinscov.linear.kalman.kalman_scenario` for a scenario.

    Parameters
    ----------
    sc : Scenario
        A scenario with an ``aiding`` table.
    n_outputs : int or None
        Number of output times; None: the scenario's output grid.
    """
    updates = 0.0
    if sc.aiding is not None:
        for m in sc.aiding.measurements:
            last = sc.duration if m.end is None else min(m.end, sc.duration)
            updates += max(0.0, math.floor((last - m.first) / m.interval) + 1.0)
    runs = 3 if sc.aiding is not None and not sc.aiding.filter.is_truth else 2   # filter, truth, unaided
    w = linear_work(sc, n_outputs, True, runs=runs, what="Kalman analysis")
    n = w.states
    return WorkSize(what=w.what, operations=w.operations + updates * n ** 3, samples=0.0,
                    output_bytes=w.output_bytes, updates=updates, states=n,
                    detail=f"{w.detail}; {updates:.3g} measurement updates")


def truth_work(duration: float, sample_rate: float, output_interval: float, runs: int = 1) -> WorkSize:
    """Work of nonlinear truth runs.

    Parameters
    ----------
    duration : float
        Simulated time per run, s.
    sample_rate : float
        IMU sample rate, Hz.
    output_interval : float
        Spacing of the recorded errors, s.
    runs : int
        Number of runs (Monte Carlo).
    """
    samples = duration * sample_rate * runs
    outs = (math.floor(duration / output_interval + 1e-9) + 1.0) * runs
    return WorkSize(what="truth simulation", operations=samples, samples=samples, output_bytes=outs * 9 * 8.0,
                    updates=0.0, states=0, detail=f"{runs} run(s) of {duration:g} s at {sample_rate:g} Hz")


def check(work: WorkSize, allow_large: bool = False) -> WorkSize:
    """Refuse ``work`` when it exceeds :data:`LIMITS` (unless ``allow_large``).

    Parameters
    ----------
    work : WorkSize
        The estimate.
    allow_large : bool
        Run it anyway.

    Returns
    -------
    WorkSize, ``work`` itself.
    """
    over = work.excess()
    if over and not allow_large:
        raise WorkSizeError(f"{work.what}: the size estimate is {'; '.join(over)} ({work.detail}); "
                            "check the step, duration, rates and intervals, or pass --allow-large to run it anyway")
    return work
