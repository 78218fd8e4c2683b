"""Running independent tasks in parallel: BLAS threads, local worker
processes and Dask clusters (the engine of the Monte Carlo and the sweeps).

BLAS threads
------------
rinscov's numerics multiply small matrices (9 to 80 states): a
multi-threaded BLAS spends more time waking its threads than computing, and
several worker processes each with a BLAS thread per core oversubscribe the
machine.  :func:`limit_blas_threads` sets one BLAS thread for this process
and the processes it starts, unless the user has set one of
:data:`BLAS_VARIABLES` (then the user's setting stands).  It sets those
variables (the BLAS libraries loaded from now on, scipy's among them, read
them when they load; child processes inherit them) and limits the libraries
already loaded through ``threadpoolctl``.  The command line calls it at
start-up, the worker processes of :class:`ProcessPool` when they start.
Dask's nanny starts its worker processes with these variables at 1 already
(its ``distributed.nanny.pre-spawn-environ`` default).

Worker processes
----------------
:func:`choose_workers` decides how many local processes pay for their
start-up (spawn, imports, loading the compiled kernels: a second or so):
``k`` processes are used when their estimated wall time
(:func:`parallel_seconds`) beats the serial one by the margin ``payoff``.
:class:`ProcessPool` keeps the ``spawn`` workers of one kind of task, started
once per process and reused; :func:`run_local` runs tasks on it (this
process runs tasks too until a worker has answered, i.e. while they start)
and ends the workers on any exception (Ctrl-C, SIGTERM raised as an
exception, a failed task): the tasks not started are cancelled and the
processes terminated and joined before the exception goes on.
:func:`run_dask` maps the tasks on a Dask distributed cluster.  Results are
handed to ``collect(index, value)`` as they finish, whichever the engine.
"""
import atexit
import math
import os
import signal
import sys
import time as _time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:       # imported where used: the command line imports this module at start-up
    from concurrent.futures import Future, ProcessPoolExecutor

T = TypeVar("T")
R = TypeVar("R")

BLAS_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""Environment variables that set the number of BLAS threads; a user who
sets one of them keeps that setting (:func:`limit_blas_threads`)."""


def limit_blas_threads(threads: int = 1) -> bool:
    """Run BLAS with ``threads`` threads in this process and its children,
    unless the user has set one of :data:`BLAS_VARIABLES`.

    Parameters
    ----------
    threads : int
        Number of BLAS threads (1: the small-matrix paths of rinscov).

    Returns
    -------
    bool
        True when the limit was set here, False when the user's setting
        stands (a variable of :data:`BLAS_VARIABLES` is set and non-empty).
    """
    if any(os.environ.get(v) for v in BLAS_VARIABLES):
        return False
    for v in BLAS_VARIABLES:           # the libraries loaded from now on, and child processes
        os.environ[v] = str(threads)
    if "numpy" in sys.modules or "scipy" in sys.modules:     # the libraries loaded already
        from threadpoolctl import threadpool_limits
        threadpool_limits(limits=threads, user_api="blas")
    return True


def blas_threads(task: object = None) -> tuple[int, list[int]]:
    """This process's id and the threads of each BLAS library it has loaded
    (numpy's and scipy's are loaded first): a diagnostic, and a task the
    tests run on worker processes.

    Parameters
    ----------
    task : ignored (the signature of a task function)

    Returns
    -------
    (pid, [threads of each BLAS library])
    """
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_info
    return os.getpid(), [int(d["num_threads"]) for d in threadpool_info() if d.get("user_api") == "blas"]


def cpus() -> int:
    """Number of cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):        # not Linux
        return os.cpu_count() or 1


def free_cores(n_cpus: int, interval: float = 0.1) -> float:
    """Cores not busy with other work over ``interval`` s (this process sleeps
    meanwhile, so its own core counts as free), from ``/proc/stat``.

    Parameters
    ----------
    n_cpus : int
        The usable cores (:func:`cpus`).
    interval : float
        Measuring time, s.

    Returns
    -------
    float, between 1 and ``n_cpus`` (``n_cpus`` where ``/proc/stat`` cannot be read)
    """
    def idle_total() -> tuple[int, int]:
        with open("/proc/stat") as fh:
            f = [int(x) for x in fh.readline().split()[1:]]
        return f[3] + f[4], sum(f[:8])                 # idle + iowait, all but guest time
    try:
        i0, t0 = idle_total()
        _time.sleep(interval)
        i1, t1 = idle_total()
    except (OSError, ValueError, IndexError):
        return float(n_cpus)
    if t1 <= t0:
        return float(n_cpus)
    return min(float(n_cpus), max(1.0, n_cpus * (i1 - i0) / (t1 - t0)))


def parallel_seconds(n_runs: int, run_s: float, k: int, cores: float, start_s: float,
                     overlap: bool = True) -> float:
    """Estimated wall time of ``n_runs`` tasks of ``run_s`` s each on ``k``
    worker processes sharing ``cores`` free cores.

    The tasks go to the ``k`` workers in rounds of ``k`` tasks, each round
    slowed by ``k / cores`` when the workers outnumber the cores.  While the
    workers start (``start_s`` s; 0 for a started pool) this process either
    runs tasks itself (``overlap``: the ``k + 1`` processes share the cores)
    or only waits (the start-up is then added in full, slowed as a round).

    Parameters
    ----------
    n_runs : int
        Number of tasks.
    run_s : float
        CPU time of one task, s.
    k : int
        Worker processes.
    cores : float
        Free cores.
    start_s : float
        Start-up of the workers, s.
    overlap : bool
        Whether this process runs tasks while its workers start.

    Returns
    -------
    float, s
    """
    slow = max(1.0, k / cores)
    if start_s <= 0 or not overlap:
        return (max(start_s, 0.0) + math.ceil(n_runs / k) * run_s) * slow
    share = min(1.0, cores / (k + 1))               # of a core, while the k workers start
    own = min(n_runs, math.floor(start_s / run_s))  # tasks done here meanwhile
    return max(start_s, own * run_s) / share + math.ceil((n_runs - own) / k) * run_s * slow


def choose_workers(n_runs: int, run_s: float, workers: int | None = None, n_cpus: float | None = None,
                   start_s: float | None = None, ready: Callable[[int], bool] = lambda k: False,
                   start_default: float = 1.0, payoff: float = 0.9,
                   free: Callable[[int], float] = free_cores, overlap: bool = True) -> int:
    """Number of worker processes for ``n_runs`` tasks of ``run_s`` s each
    (1: serially in this process).

    ``k`` processes (2 <= k <= the upper bound) are used when the estimated
    wall time :func:`parallel_seconds` of the best ``k`` is below ``payoff``
    times the serial time ``n_runs x run_s``; otherwise the tasks run
    serially.

    Parameters
    ----------
    n_runs : int
        Number of tasks.
    run_s : float
        Estimated CPU time of one task, s.
    workers : int or None
        Upper bound (an explicit number is a bound, reduced when the work does
        not pay for starting the processes); None: the usable cores.  Never
        more than ``n_runs``.
    n_cpus : float or None
        Free cores; None: the usable cores and, when processes would pay on
        all of them, the cores found idle (``free``, other work on the machine).
    start_s : float or None
        Start-up of the workers, s; None: 0 for a started pool of ``k``
        (``ready(k)``), else ``start_default``.
    ready : callable
        ``ready(k)``: whether this process has ``k`` started workers.
    start_default : float
        Start-up of new workers, s.
    payoff : float
        Fraction of the serial wall time the processes must beat.
    free : callable
        ``free(n_cpus)``: the cores found idle (:func:`free_cores`).
    overlap : bool
        Whether this process runs tasks while its workers start
        (:func:`parallel_seconds`).

    Returns
    -------
    int
    """
    c = float(n_cpus) if n_cpus is not None else float(cpus())
    bound = min(workers if workers is not None else max(1, int(c)), n_runs)

    def best(cores: float) -> int:
        serial = n_runs * run_s
        k_best, t_best = 1, serial
        for k in range(2, bound + 1):
            s = start_s if start_s is not None else (0.0 if ready(k) else start_default)
            t = parallel_seconds(n_runs, run_s, k, cores, s, overlap)
            if t < t_best:
                k_best, t_best = k, t
        return k_best if t_best < payoff * serial else 1

    k = best(c)
    if k > 1 and n_cpus is None:
        k = best(free(int(c)))
    return k


def start_worker(warm: Callable[..., object] | None = None, *args: Any) -> None:
    """Initializer of a worker process: one BLAS thread
    (:func:`limit_blas_threads`, unless the user set theirs), Ctrl-C left to
    the parent (it ends the workers), then ``warm(*args)`` (a short task that
    loads the compiled kernels) when given.

    Parameters
    ----------
    warm : callable or None
        The warm-up.
    args : its arguments
    """
    limit_blas_threads()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if warm is not None:
        warm(*args)


def end_executor(pool: "ProcessPoolExecutor", timeout: float = 1.0) -> None:
    """Cancel the tasks of ``pool`` that have not started and end its worker
    processes now (SIGTERM, then SIGKILL after ``timeout`` s), joining them.

    Parameters
    ----------
    pool : ProcessPoolExecutor
    timeout : float, s: the workers compute and hold nothing that needs a
        clean end, so an interrupted run is not kept waiting on them
    """
    procs = list((getattr(pool, "_processes", None) or {}).values())   # shutdown() forgets them
    manager = getattr(pool, "_executor_manager_thread", None)
    calls = getattr(pool, "_call_queue", None)
    if calls is not None:
        # tasks still in the pipe to workers that are about to die: the queue's
        # feeder thread would wait for room for ever, and with it the pool's
        # manager thread and the interpreter's exit (multiprocessing's remedy)
        calls.cancel_join_thread()
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout)
        if p.is_alive():
            p.kill()
    for p in procs:
        p.join(5.0)
    # the pool's manager thread closes its wake-up pipe as it ends: joined here,
    # it cannot race the interpreter's exit hook writing to that pipe (EBADF)
    if manager is not None:
        manager.join(timeout)
        if manager.is_alive():
            # still stuck: the interpreter's exit would join it without a
            # timeout; its workers are dead, so let the exit go on without it
            from concurrent.futures import process as _process
            getattr(_process, "_threads_wakeups", {}).pop(manager, None)


class ProcessPool:
    """The ``spawn`` worker processes of one kind of task, started once per
    process and reused by the next call with the same number of workers;
    shut down at exit.

    Parameters
    ----------
    warm : callable or None
        Run once by this process before it starts workers, and once by each
        worker when it starts (see :func:`start_worker`), with the arguments
        given to :meth:`get`.
    """

    def __init__(self, warm: Callable[..., object] | None = None) -> None:
        self.warm = warm
        self.executor: ProcessPoolExecutor | None = None
        self.size = 0
        self.pid = 0
        self.started = False          # its workers have answered a task
        atexit.register(self.shutdown)

    def ready(self, k: int) -> bool:
        """Whether this process has ``k`` started workers (of this pool).

        Parameters
        ----------
        k : int
        """
        return self.executor is not None and self.size == k and self.pid == os.getpid() and self.started

    def get(self, k: int, *warm_args: Any) -> "ProcessPoolExecutor":
        """The executor of ``k`` workers, started (and the previous one of
        another size shut down) when needed.

        Parameters
        ----------
        k : int
        warm_args : the arguments of the warm-up of new workers
        """
        if self.executor is not None and self.size == k and self.pid == os.getpid():
            return self.executor
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor
        self.shutdown()
        if self.warm is not None:
            # this process first, before any worker exists: a Ctrl-C then never
            # lands in its loading of compiled code while it runs tasks beside
            # the starting workers
            self.warm(*warm_args)
        ctx = multiprocessing.get_context("spawn")
        self.executor = ProcessPoolExecutor(max_workers=k, mp_context=ctx, initializer=start_worker,
                                            initargs=(self.warm, *warm_args))
        self.size, self.pid = k, os.getpid()
        return self.executor

    def shutdown(self) -> None:
        """End the worker processes (joined)."""
        ex, self.executor, self.size, self.started = self.executor, None, 0, False
        if ex is not None and self.pid == os.getpid():
            ex.shutdown(wait=True, cancel_futures=True)

    def abandon(self) -> None:
        """End the worker processes now (:func:`end_executor`), after an error."""
        ex, self.executor, self.size, self.started = self.executor, None, 0, False
        if ex is not None and self.pid == os.getpid():
            end_executor(ex)


def run_local(fn: Callable[[T], R], tasks: Sequence[T], k: int, collect: Callable[[int, R], None],
              pool: ProcessPool, *warm_args: Any) -> None:
    """Run ``fn`` on every task on ``k`` worker processes of ``pool``; this
    process runs tasks too until a worker has answered one (the workers are
    then started).

    Parameters
    ----------
    fn : callable, a module-level function (it is pickled by reference)
    tasks : sequence of picklable tasks
    k : int, worker processes
    collect : callable, ``collect(index, fn(tasks[index]))`` as results come in
    pool : ProcessPool
    warm_args : arguments of the pool's warm-up (new workers only)
    """
    from concurrent.futures import FIRST_COMPLETED, wait
    ex = pool.get(k, *warm_args)
    started = pool.started
    pending: dict[Future[R], int] = {}
    nxt = 0
    try:
        while nxt < len(tasks) or pending:
            while nxt < len(tasks) and len(pending) < 2 * k:
                pending[ex.submit(fn, tasks[nxt])] = nxt
                nxt += 1
            if not started and nxt < len(tasks):
                collect(nxt, fn(tasks[nxt]))          # one task here while the workers start
                nxt += 1
                finished, _ = wait(pending, timeout=0, return_when=FIRST_COMPLETED)
            else:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                collect(pending.pop(f), f.result())
                started = pool.started = True
    except BaseException:
        pool.abandon()
        raise


def run_dask(fn: Callable[[T], R], tasks: Sequence[T], scheduler: object,
             collect: Callable[[int, R], None]) -> str:
    """Run ``fn`` on every task on a Dask distributed cluster.

    Parameters
    ----------
    fn : callable, importable on the workers (rinscov installed there)
    tasks : sequence of picklable tasks
    scheduler : str (an address such as ``"tcp://host:8786"``),
        ``distributed.Client`` or a cluster object (a client is opened on it
        and closed at the end)
    collect : callable, ``collect(index, fn(tasks[index]))`` as results come in

    Returns
    -------
    str, ``"dask:<scheduler address>"``
    """
    from distributed import Client
    from distributed import as_completed as dask_completed
    if isinstance(scheduler, Client):
        client, own = scheduler, False
    else:
        client, own = Client(scheduler), True     # an address or a cluster object
    try:
        futs = client.map(fn, list(tasks), pure=False)
        index = {f.key: i for i, f in enumerate(futs)}
        for f in dask_completed(futs):
            collect(index[f.key], f.result())
        return f"dask:{client.scheduler.address}"
    finally:
        if own:
            client.close()
