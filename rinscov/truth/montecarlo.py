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

Execution: serially in this process (``workers=1``), on local processes
(:class:`concurrent.futures.ProcessPoolExecutor`, ``spawn`` start method,
``workers`` processes, by default one per CPU), or on a Dask distributed
cluster (``scheduler``: an address such as ``"tcp://host:8786"``, or a
``distributed.Client`` / cluster object).  ``progress(done, total)`` is
called after every finished run.

Interruption: on any exception while local processes run (Ctrl-C, SIGTERM
raised as an exception by the command line, a failed run), the runs not
started are cancelled and the worker processes are terminated and joined
before the exception goes on; the workers ignore SIGINT, so a Ctrl-C from a
terminal is handled once, by the parent.  A finished pool is shut down and
joined, so no process is left behind.
"""
import multiprocessing
import os
import signal
import time as _time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import TypeAlias, cast

import numpy as np

from ..checks import FloatArray
from .config import TruthConfig, TruthConfigError
from .inject import draw_errors, draw_lever_offsets, draw_log, parameter_vector
from .results import MonteCarloResult, run_metadata
from .simulate import simulate

_RunOutput: TypeAlias = tuple[FloatArray, FloatArray, FloatArray]      # errors, parameters, time
_Task: TypeAlias = tuple[int, TruthConfig, np.random.SeedSequence, str]   # index, config, run seed, draw


def run_one(config: TruthConfig, run_seed: np.random.SeedSequence, draw: str = "normal") -> _RunOutput:
    """One Monte Carlo run: ``(errors (n_t, 9), parameters (n_imu, 30), time)``."""
    param_ss, noise_ss = run_seed.spawn(2)
    rng = np.random.Generator(np.random.PCG64(param_ss))
    imus = tuple(draw_errors(i, rng, draw) for i in config.imus)
    log = draw_log(config.log, rng, draw) if config.log is not None else None      # after the IMUs' draws
    offsets = draw_lever_offsets(config.lever_arms, len(imus), rng)                 # after the log's
    res = simulate(config.replace(imus=imus, log=log, lever_offsets=offsets), _seed_sequence=noise_ss)
    return res.states, np.stack([parameter_vector(i) for i in imus]), res.time


def _task(args: _Task) -> tuple[int, _RunOutput]:
    index, config, run_seed, draw = args
    return index, run_one(config, run_seed, draw)


def monte_carlo(config: TruthConfig, n_runs: int, workers: int | None = None, scheduler: object | None = None,
                progress: Callable[[int, int], object] | None = None,
                seed: int | np.random.SeedSequence | None = None, draw: str = "normal") -> MonteCarloResult:
    """N truth runs with randomly drawn sensor errors.

    Parameters
    ----------
    config : TruthConfig
        Its IMU sets give the sigmas; its ``seed`` is not used (see ``seed``).
    n_runs : int
    workers : int or None
        Local processes (None: one per CPU; 1: serially in this process).
    scheduler : str, distributed.Client or cluster, optional
        Run on this Dask cluster instead of local processes.
    progress : callable or None, ``progress(done, total)``
    seed : int, SeedSequence or None (fresh entropy, recorded in the metadata)
    draw : {"normal", "sign"}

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
    tasks = [(r, config, s, draw) for r, s in enumerate(root.spawn(n_runs))]
    t_wall = _time.perf_counter()
    results = cast(list[_RunOutput], [None] * n_runs)      # every run's slot is filled before it is read
    done = 0

    def collect(index: int, value: _RunOutput) -> None:
        nonlocal done
        results[index] = value
        done += 1
        if progress is not None:
            progress(done, n_runs)

    if scheduler is not None:
        where = _run_dask(tasks, scheduler, collect)
    elif workers == 1:
        for t in tasks:
            collect(*_task(t))
        where = "serial"
    else:
        k = workers or os.cpu_count() or 1
        ctx = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(max_workers=min(k, n_runs), mp_context=ctx, initializer=_ignore_sigint)
        try:
            futs = [pool.submit(_task, t) for t in tasks]
            for f in as_completed(futs):
                collect(*f.result())
        except BaseException:
            _end_pool(pool)
            raise
        pool.shutdown(wait=True)
        where = f"processes:{min(k, n_runs)}"
    errors = np.stack([r[0] for r in results])
    params = np.stack([r[1] for r in results])
    meta = run_metadata(config, root, n_runs=n_runs, draw=draw, executed_on=where,
                        wall_time=_time.perf_counter() - t_wall)
    return MonteCarloResult(time=results[0][2], errors=errors, parameters=params, metadata=meta)


def _ignore_sigint() -> None:
    """Worker initializer: Ctrl-C is the parent's to handle (it ends the workers)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _end_pool(pool: ProcessPoolExecutor, timeout: float = 5.0) -> None:
    """Cancel the runs of ``pool`` that have not started and end its worker
    processes now (SIGTERM, then SIGKILL after ``timeout`` s), joining them."""
    procs = list((getattr(pool, "_processes", None) or {}).values())   # shutdown() forgets them
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout)
        if p.is_alive():
            p.kill()
            p.join(timeout)


def _run_dask(tasks: list[_Task], scheduler: object, collect: Callable[[int, _RunOutput], None]) -> str:
    from distributed import Client
    from distributed import as_completed as dask_completed
    if isinstance(scheduler, Client):
        client, own = scheduler, False
    elif isinstance(scheduler, str):
        client, own = Client(scheduler), True
    else:
        client, own = Client(scheduler), True     # a cluster object
    try:
        futs = client.map(_task, tasks, pure=False)
        for f in dask_completed(futs):
            collect(*f.result())
        return f"dask:{client.scheduler.address}"
    finally:
        if own:
            client.close()
