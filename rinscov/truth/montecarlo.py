"""Monte Carlo over the sensor errors: N truth runs, in parallel.

Run ``r`` draws every constant error term of every IMU (then of the
velocity log, if any) from the set's value used as a sigma (``draw="normal"``: value * N(0, 1), random sign and
size) or as a magnitude with a random sign (``draw="sign"``), then, when
the lever arms have a survey sigma, their survey errors (normal, per IMU
then the log; :func:`rinscov.truth.inject.draw_lever_offsets`), keeps the
noise terms of the set, and runs :func:`rinscov.truth.simulate`.

Seeds: the root :class:`numpy.random.SeedSequence` spawns one child per
run; each run's child spawns two: the first seeds the draw of the
parameters, the second the run's noise (which spawns one stream per IMU).
A run's output therefore depends only on the root seed and its index, not
on the number of workers, their order, or where they run.

Execution: serially in this process, on local worker processes
(:class:`concurrent.futures.ProcessPoolExecutor`, ``spawn`` start method), or
on a Dask distributed cluster (``scheduler``: an address such as
``"tcp://host:8786"``, or a ``distributed.Client`` / cluster object).
``progress(done, total)`` is called after every finished run.

Worker processes (:func:`choose_workers`): starting one costs about
:data:`START_SECONDS` (spawn, imports, loading the compiled kernels), a run
about its IMU samples at :data:`SAMPLES_PER_SECOND`; processes are used only
when their estimated wall time beats serial by the margin :data:`PAYOFF`, on
the cores found free.  ``workers`` (by default the usable cores) is an upper
bound, reduced (down to 1: serial) when the work does not pay for the start-up.
The workers are started once per process and reused by the next Monte
Carlo with the same number of workers (:func:`shutdown_pool`, called at
exit, ends them); this process only waits for them (so that Ctrl-C ends
it at once; the start-up is therefore not overlapped).  Results
are in run order and bit-for-bit those of a serial run.

Interruption: on any exception while local processes run (Ctrl-C, SIGTERM
raised as an exception by the command line, a failed run), the runs not
started are cancelled and the worker processes are terminated and joined
before the exception goes on; the workers ignore SIGINT, so a Ctrl-C from a
terminal is handled once, by the parent.  The pool is shut down and its
workers joined at exit (or by :func:`shutdown_pool`), so no process, not even
a defunct one, is left behind.
"""
import atexit
import multiprocessing
import os
import signal
import time as _time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import TypeAlias, cast

import numpy as np

from .. import parallel
from ..checks import FloatArray
from .config import TruthConfig, TruthConfigError
from .inject import draw_errors, draw_lever_offsets, draw_log, parameter_vector
from .results import MonteCarloResult, TruthResult, run_metadata
from .simulate import simulate

_RunOutput: TypeAlias = tuple[FloatArray, FloatArray, FloatArray, object]   # errors, parameters, time, extra
Runner: TypeAlias = Callable[[TruthConfig, np.random.Generator, np.random.SeedSequence], tuple[TruthResult, object]]
"""Runs one drawn configuration instead of :func:`simulate`: called as
``runner(config, rng, noise_seed)`` with the parameter generator after the
draws (for anything more the runner draws) and the run's noise seed; returns
the truth result and anything picklable kept per run (``MonteCarloResult.extra``)."""
_Task: TypeAlias = tuple[int, TruthConfig, np.random.SeedSequence, str, Runner | None]


def run_one(config: TruthConfig, run_seed: np.random.SeedSequence, draw: str = "normal",
            runner: Runner | None = None) -> _RunOutput:
    """One Monte Carlo run: ``(errors (n_t, 9), parameters (n_imu, 30), time, extra)``."""
    param_ss, noise_ss = run_seed.spawn(2)
    rng = np.random.Generator(np.random.PCG64(param_ss))
    imus = tuple(draw_errors(i, rng, draw) for i in config.imus)
    log = draw_log(config.log, rng, draw) if config.log is not None else None      # after the IMUs' draws
    offsets = draw_lever_offsets(config.lever_arms, len(imus), rng)                 # after the log's
    drawn = config.replace(imus=imus, log=log, lever_offsets=offsets)
    extra: object = None
    if runner is None:
        res = simulate(drawn, _seed_sequence=noise_ss)
    else:
        res, extra = runner(drawn, rng, noise_ss)
    return res.states, np.stack([parameter_vector(i) for i in imus]), res.time, extra


def _task(args: _Task) -> tuple[int, _RunOutput]:
    index, config, run_seed, draw, runner = args
    return index, run_one(config, run_seed, draw, runner)


def monte_carlo(config: TruthConfig, n_runs: int, workers: int | None = None, scheduler: object | None = None,
                progress: Callable[[int, int], object] | None = None,
                seed: int | np.random.SeedSequence | None = None, draw: str = "normal",
                runner: Runner | None = None) -> MonteCarloResult:
    """N truth runs with randomly drawn sensor errors.

    Parameters
    ----------
    config : TruthConfig
        Its IMU sets give the sigmas; its ``seed`` is not used (see ``seed``).
    n_runs : int
    workers : int or None
        Upper bound on the local worker processes (None: the usable cores;
        1: serially in this process); fewer, down to serial, when the work
        does not pay for starting them (:func:`choose_workers`).
    scheduler : str, distributed.Client or cluster, optional
        Run on this Dask cluster instead of local processes.
    progress : callable or None, ``progress(done, total)``
    seed : int, SeedSequence or None (fresh entropy, recorded in the metadata)
    draw : {"normal", "sign"}
    runner : Runner or None, runs each drawn configuration (default
        :func:`simulate`); picklable for worker processes

    Returns
    -------
    MonteCarloResult
    """
    if not isinstance(n_runs, (int, np.integer)) or n_runs < 1:
        raise TruthConfigError(f"n_runs must be a positive integer, got {n_runs!r}")
    if workers is not None and (not isinstance(workers, (int, np.integer)) or workers < 1):
        raise TruthConfigError(f"workers must be a positive integer or None, got {workers!r}")
    if draw not in ("normal", "sign"):
        raise TruthConfigError(f"draw must be 'normal' or 'sign', got {draw!r}")
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    tasks = [(r, config, s, draw, runner) for r, s in enumerate(root.spawn(n_runs))]
    t_wall = _time.perf_counter()
    results = cast(list[_RunOutput], [None] * n_runs)      # every run's slot is filled before it is read
    done = 0

    def collect(index: int, value: _RunOutput) -> None:
        nonlocal done
        results[index] = value
        done += 1
        if progress is not None:
            progress(done, n_runs)

    k = 1 if scheduler is not None else choose_workers(n_runs, run_seconds(config), workers)
    if scheduler is not None:
        where = _run_dask(tasks, scheduler, collect)
    elif k == 1:
        for t in tasks:
            collect(*_task(t))
        where = "serial"
    else:
        _run_pool(tasks, k, collect)
        where = f"processes:{k}"
    errors = np.stack([r[0] for r in results])
    params = np.stack([r[1] for r in results])
    meta = run_metadata(config, root, n_runs=n_runs, draw=draw, executed_on=where,
                        wall_time=_time.perf_counter() - t_wall)
    extra = tuple(r[3] for r in results) if runner is not None else ()
    return MonteCarloResult(time=results[0][2], errors=errors, parameters=params, metadata=meta, extra=extra)


SAMPLES_PER_SECOND = 1.2e7
"""Truth-run throughput of one core, IMU samples per second (generation,
errors and navigation).  The fastest measured case (a still vehicle, 100 Hz,
two-sample algorithm, ``scripts/bench_montecarlo.py``): an upper bound, so
that the cost of a run is never overestimated."""

RUN_OVERHEAD_SECONDS = 0.003
"""Fixed cost of one run (drawing, set-up, output) and of handing it to a worker."""

START_SECONDS = 1.0
"""Wall time to start a worker process when the machine is otherwise idle:
spawn, import of :mod:`rinscov.truth`, loading the compiled kernels
(``scripts/bench_montecarlo.py`` measures it)."""

PAYOFF = 0.9
"""Processes are used only when their estimated wall time is below this
fraction of the serial one (the estimate's error and the machine's noise)."""


def run_seconds(config: TruthConfig) -> float:
    """Estimated CPU time of one run of ``config``: its IMU samples (duration x
    sample rate x IMUs) at :data:`SAMPLES_PER_SECOND`, plus
    :data:`RUN_OVERHEAD_SECONDS`."""
    samples = config.duration * config.sample_rate * len(config.imus)
    return samples / SAMPLES_PER_SECOND + RUN_OVERHEAD_SECONDS


def _cpus() -> int:
    return parallel.cpus()


def _free_cores(cpus: int, interval: float = 0.1) -> float:
    """Cores not busy with other work over ``interval`` s
    (:func:`rinscov.parallel.free_cores`)."""
    return parallel.free_cores(cpus, interval)


def parallel_seconds(n_runs: int, run_s: float, k: int, cores: float, start_s: float) -> float:
    """Estimated wall time of ``n_runs`` runs on ``k`` workers
    (:func:`rinscov.parallel.parallel_seconds`; this process only waits
    while they start)."""
    return parallel.parallel_seconds(n_runs, run_s, k, cores, start_s, overlap=False)


def choose_workers(n_runs: int, run_s: float, workers: int | None = None, cpus: float | None = None,
                   start_s: float | None = None) -> int:
    """Number of worker processes for ``n_runs`` runs of ``run_s`` s each (1:
    serially in this process).

    The rule (:func:`rinscov.parallel.choose_workers`): ``k`` processes
    (2 <= k <= the upper bound) are used when the estimated wall time
    :func:`parallel_seconds` of the best ``k`` is below :data:`PAYOFF` times
    the serial time ``n_runs x run_s``; otherwise the runs are serial.  The
    upper bound is ``workers`` when given (an explicit number is a bound,
    reduced when the work does not pay for starting the processes), else the
    number of usable cores; never more than ``n_runs``.  ``cpus`` is the
    number of free cores; None: the usable cores, and, when processes would
    pay on all of them, the cores found idle over 0.1 s (other work on the
    machine).  ``start_s`` (default :data:`START_SECONDS`, 0 when this
    process already has ``k`` started workers) is the start-up cost.
    """
    return parallel.choose_workers(n_runs, run_s, workers, n_cpus=cpus, start_s=start_s, ready=_pool_ready,
                                   start_default=START_SECONDS, payoff=PAYOFF,
                                   free=lambda n: _free_cores(n), overlap=False)


# the worker processes, started at the first parallel Monte Carlo and reused by the next ones
_pool: ProcessPoolExecutor | None = None
_pool_size = 0
_pool_pid = 0
_pool_warm = False          # its workers have run a run


def _pool_ready(k: int) -> bool:
    """Whether this process has a pool of ``k`` started workers."""
    return _pool is not None and _pool_size == k and _pool_pid == os.getpid() and _pool_warm


def _get_pool(k: int, config: TruthConfig) -> ProcessPoolExecutor:
    """The pool of ``k`` workers, started (and the previous one of another
    size shut down) when needed."""
    global _pool, _pool_size, _pool_pid
    if _pool is not None and _pool_size == k and _pool_pid == os.getpid():
        return _pool
    shutdown_pool()
    ctx = multiprocessing.get_context("spawn")
    warm = config.replace(duration=config.output_interval)
    _pool = ProcessPoolExecutor(max_workers=k, mp_context=ctx, initializer=_start_worker, initargs=(warm,))
    _pool_size, _pool_pid = k, os.getpid()
    return _pool


def shutdown_pool() -> None:
    """End the worker processes of this process's pool (joined; called at exit)."""
    global _pool, _pool_size, _pool_warm
    pool, _pool, _pool_size, _pool_warm = _pool, None, 0, False
    if pool is not None and _pool_pid == os.getpid():
        pool.shutdown(wait=True, cancel_futures=True)


atexit.register(shutdown_pool)


def _run_pool(tasks: list[_Task], k: int, collect: Callable[[int, _RunOutput], None]) -> None:
    """Run ``tasks`` on the ``k`` workers.  This process only waits for them
    (interruptible at once: a run here could not be cut short by Ctrl-C, and
    an interrupt in its compiled code did not always end cleanly)."""
    global _pool, _pool_size, _pool_warm
    pool = _get_pool(k, tasks[0][1])
    pending: set[Future[tuple[int, _RunOutput]]] = set()
    nxt = 0
    try:
        while nxt < len(tasks) or pending:
            while nxt < len(tasks) and len(pending) < 2 * k:
                pending.add(pool.submit(_task, tasks[nxt]))
                nxt += 1
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                collect(*f.result())
                _pool_warm = True
    except BaseException:
        _pool, _pool_size, _pool_warm = None, 0, False
        _end_pool(pool)
        raise


def _start_worker(config: TruthConfig) -> None:
    """Worker initializer: Ctrl-C is the parent's to handle (it ends the
    workers) and BLAS runs one thread unless the user set theirs
    (:func:`rinscov.parallel.limit_blas_threads`); then one short run loads
    the compiled kernels."""
    parallel.limit_blas_threads()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    simulate(config)


_end_pool = parallel.end_executor


def _run_dask(tasks: list[_Task], scheduler: object, collect: Callable[[int, _RunOutput], None]) -> str:
    return parallel.run_dask(_task, tasks, scheduler, lambda i, out: collect(*out))
