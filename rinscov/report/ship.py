"""The paper report's section "the joint scheme on a ship".

Two questions, answered from the built-in marine scenario files:

* Does the joint scheme's advantage over one RINS survive damping and the
  log's errors?  The ship of ``ship_joint_{undamped,internal,em_log}.toml``
  (15 kn on 045 deg at 30.5 N in a seaway) with the joint scheme, and the
  same ship with IMU 1 alone on the single 6-position scheme
  (``models/schemes/six_position.toml``, the paper's single RINS): 72 h
  horizontal position error of the linear model, deterministic (the stated
  values with their signs) and 1-sigma (the values as sigmas plus the
  noises, the log's noise and sea current included).
* Does the linear model hold at sea?  Every built-in marine scenario
  (:data:`TRUTH_SCENARIOS`) against a nonlinear truth run over
  :data:`TRUTH_HOURS` at :data:`TRUTH_RATE_HZ` with the :data:`TRUTH_ALGORITHM` algorithm
  (deterministic errors, noise off), by the rule of
  the paper scenarios (1 % of the largest error, or 10 m / 0.05 arcsec);
  ``ship_joint_switching.toml`` switches damping modes three times, so the
  switching transients are compared too.
  The submarine's DVL is a Kalman measurement, which the truth simulator
  does not run: it is compared unaided.  ``ship_joint_fixes.toml`` is left
  out: its ship and navigation are those of ``ship_joint_undamped.toml``,
  its fixes act only in the Kalman analysis.

The truth runs (about 13 s of CPU each) run on the local worker processes
of :mod:`rinscov.parallel` when they pay; the results are plain data for
the report's cache.
"""
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from .. import earth, parallel
from ..checks import FloatArray
from ..io import builtin, load

if TYPE_CHECKING:
    from ..scenario import Scenario

HOUR = 3600.0
TRUTH_RATE_HZ = 25.0
TRUTH_ALGORITHM = "three-sample"
"""The ships' truth runs: 25 Hz with the three-sample algorithm.  Over 72 h
of ``ship_joint_em_log.toml`` (and of ``ship_joint_lever_arms.toml``) it
differs from 100 Hz with the two-sample algorithm by 1.1 cm and 2e-4 arcsec,
against 5 m at 10 Hz two-sample; it costs a quarter of it
(``tests/test_damping.py`` checks 6 h)."""
TRUTH_HOURS = 72.0
TRUTH_OUTPUT_S = 60.0        # every output minute compared, as for the paper scenarios
GRID_S = 600.0               # linear curves: one point per rotation cycle (10 min)

# damping mode -> scenario file (the same ship, IMUs and joint scheme)
MODES = {"undamped": "ship_joint_undamped", "internal damping": "ship_joint_internal",
         "EM-log damping": "ship_joint_em_log"}
TRUTH_SCENARIOS = ("ship_joint_undamped", "ship_joint_internal", "ship_joint_em_log", "ship_joint_switching",
                   "ship_joint_lever_arms", "submarine_joint_dvl")
SINGLE = "single 6-position, IMU 1"
JOINT = "joint scheme (paper policy)"


def _path(name: str) -> str:
    return os.path.join(str(builtin.models_dir()), "scenarios", name + ".toml")


def single_of(sc: "Scenario") -> "Scenario":
    """The same vehicle, navigation and log with IMU 1 alone on the single
    6-position scheme (the paper's single RINS); IMU 1's lever arm is kept.

    Parameters
    ----------
    sc : Scenario with a joint schedule

    Returns
    -------
    Scenario
    """
    from ..schemes import Scheme
    six = cast(Scheme, load(os.path.join(str(builtin.models_dir()), "schemes", "six_position.toml")))
    arms = sc.lever_arms
    arms = replace(arms, imus=arms.imus[:1])
    return replace(sc, name=sc.name + "-single", imus=sc.imus[:1], scheme=six, schedule=None, policy="paper",
                   lever_arms=arms)


def _grid(sc: "Scenario") -> FloatArray:
    t = np.arange(0.0, sc.duration + 1e-9, GRID_S)
    return t if sc.duration - t[-1] < 1e-9 else np.append(t, sc.duration)


def _comparison() -> dict[str, Any]:
    """Linear 72 h horizontal errors of the joint and the single RINS per
    damping mode: curves (n mile) and the table's numbers."""
    from ..linear.propagate import propagate_scenario
    curves: dict[str, dict[str, dict[str, FloatArray]]] = {}
    rows: list[list[object]] = []
    for mode, name in MODES.items():
        joint = cast("Scenario", load(_path(name)))
        out = {}
        for label, sc in ((JOINT, joint), (SINGLE, single_of(joint))):
            r = propagate_scenario(sc, times=_grid(sc), covariance=True)
            h = np.asarray(r.horizontal) / earth.NMI
            s = np.asarray(cast(FloatArray, r.horizontal_sigma)) / earth.NMI
            out[label] = {"t": np.asarray(r.time), "h": h, "sd": s}
        curves[mode] = out
        j, s1 = out[JOINT], out[SINGLE]
        rows.append([mode, float(s1["h"].max()), float(j["h"].max()), float(s1["h"].max() / j["h"].max()),
                     float(s1["sd"][-1]), float(j["sd"][-1]), float(s1["sd"][-1] / j["sd"][-1])])
    em = cast("Scenario", load(_path(MODES["EM-log damping"])))
    k1, k2 = em.navigation.external.gains(em.omega_s)
    return {"curves": curves, "rows": rows, "external_gains": [float(k1), float(k2), float(em.omega_s)]}


TruthTask = tuple[str, float, float, str, float]
"""One deterministic truth run: (scenario file, sample rate Hz, hours (at most
the scenario's), strapdown algorithm, output interval s)."""


def truth_tasks() -> dict[str, TruthTask]:
    """{name: task} of the ships' runs (:data:`TRUTH_SCENARIOS`)."""
    return {n: (_path(n), TRUTH_RATE_HZ, TRUTH_HOURS, TRUTH_ALGORITHM, TRUTH_OUTPUT_S) for n in TRUTH_SCENARIOS}


def _truth_task(task: TruthTask) -> dict[str, Any]:
    """One deterministic truth run, the scenario's aiding left out (a
    worker's task: a :data:`TruthTask` in, plain arrays ``{"t", "y"}`` out)."""
    from ..simulation import truth_of_scenario
    path, rate, hours, algorithm, output = task
    sc = replace(cast("Scenario", load(path)), aiding=None)
    r = truth_of_scenario(sc, sample_rate=rate, noise=False, seed=0, duration=min(sc.duration, hours * HOUR),
                          output_interval=output, algorithm=algorithm)
    return {"t": r["t"], "y": r["y"]}


def _warm() -> None:
    """Load the truth kernels (a worker's start-up, and this process's)."""
    from ..simulation import truth_of_scenario
    sc = replace(cast("Scenario", load(_path(TRUTH_SCENARIOS[0]))), aiding=None, duration=10.0)
    truth_of_scenario(sc, sample_rate=TRUTH_RATE_HZ, noise=False, seed=0, output_interval=10.0,
                      algorithm=TRUTH_ALGORITHM)


_POOL = parallel.ProcessPool(_warm)
TRUTH_SAMPLES_PER_SECOND = 1.0e6
"""Truth throughput of one core on the ships, IMU samples per second (two
IMUs, sea-state motion: about 13 s of CPU for 72 h at 25 Hz, three-sample;
the workers' estimate only)."""


class TruthRuns:
    """Truth runs started at once on worker processes when they pay
    (:func:`rinscov.parallel.choose_workers`), so that they overlap with
    whatever this process computes meanwhile; :meth:`result` waits for them
    (or, serially, runs them then), :meth:`cancel` ends the workers.

    Parameters
    ----------
    tasks : mapping name -> :data:`TruthTask`, in the order they start
    workers : int or None, upper bound of the worker processes (None: the
        free cores)
    """

    def __init__(self, tasks: Mapping[str, TruthTask], workers: int | None = None) -> None:
        self.tasks = dict(tasks)
        self.done: dict[str, dict[str, Any]] = {}
        run_s = sum(h * HOUR * r * 2 / TRUTH_SAMPLES_PER_SECOND for _, r, h, _, _ in self.tasks.values())
        # every usable core counts, busy or not: the runs are to overlap with this process's own work
        k = parallel.choose_workers(len(self.tasks), run_s / max(len(self.tasks), 1), workers,
                                    n_cpus=parallel.cpus(), ready=_POOL.ready)
        self.futures: dict[str, Any] | None = None
        if k > 1:
            try:
                ex = _POOL.get(k)
                self.futures = {n: ex.submit(_truth_task, t) for n, t in self.tasks.items()}
            except BaseException:
                self.cancel()
                raise

    def result(self, names: Sequence[str]) -> dict[str, dict[str, Any]]:
        """{name: {"t", "y"}} of the runs ``names``, in that order."""
        try:
            for n in names:
                if n not in self.done:
                    self.done[n] = _truth_task(self.tasks[n]) if self.futures is None else self.futures[n].result()
        except BaseException:
            self.cancel()
            raise
        if self.futures is not None and len(self.done) == len(self.tasks):
            _POOL.shutdown()     # the report needs them no more: no idle processes left behind
        return {n: self.done[n] for n in names}

    def cancel(self) -> None:
        """End the worker processes now (the runs are abandoned)."""
        if self.futures is not None:
            _POOL.abandon()
            self.futures = None


def compute(runs: TruthRuns | None = None) -> dict[str, Any]:
    """Every number of the ship section (plain data for the report's cache).

    Parameters
    ----------
    runs : TruthRuns or None
        Truth runs holding :func:`truth_tasks`, started earlier (they
        overlap with the caller's other work); None: no truth comparison.

    Returns
    -------
    dict with ``comparison`` (curves and rows of the single-vs-joint table)
    and, with ``runs``, ``truth`` ({name: {"t", "y"}}, the truth's (n, 9)
    outputs), its sample rate ``truth_rate_hz`` and ``linear_at_truth``
    ({name: (n, 9)}).
    """
    from ..linear.propagate import propagate_scenario
    try:
        res: dict[str, Any] = {"comparison": _comparison()}
    except BaseException:
        if runs is not None:
            runs.cancel()
        raise
    if runs is not None:
        truth = runs.result(TRUTH_SCENARIOS)
        res["truth"] = truth
        first = runs.tasks[TRUTH_SCENARIOS[0]]
        res["truth_rate_hz"], res["truth_algorithm"] = first[1], first[3]
        lin = {}
        for name, T in truth.items():
            sc = replace(cast("Scenario", load(_path(name))), aiding=None)
            lin[name] = np.asarray(propagate_scenario(sc, times=T["t"], covariance=False).y)
        res["linear_at_truth"] = lin
    return res


def agreement_rows(truth: Mapping[str, Mapping[str, Any]], linear: Mapping[str, FloatArray],
                   labels: Callable[[str], str], rtol: float, atol: Mapping[str, float]) -> list[list[object]]:
    """Over the whole run, per scenario and quantity: linear and truth at the
    end, largest |truth|, largest |truth - linear|, the tolerance max(rtol x
    largest |truth|, the absolute floor of the unit) and the verdict.

    Parameters
    ----------
    truth : {key: {"t": (n,), "y": (n, 9)}}, truth outputs (m, m/s, rad)
    linear : {key: (n, 9)}, the linear model at the same times
    labels : key -> label of the row
    rtol : float
    atol : {"m": m, "arcsec": arcsec}

    Returns
    -------
    list of rows
    """
    rows: list[list[object]] = []
    for key, T in truth.items():
        yl = linear[key]
        for name, idx, scale, unit in (("east position", 0, 1.0, "m"), ("north position", 1, 1.0, "m"),
                                       ("east attitude", 6, 1 / earth.ARCSEC, "arcsec"),
                                       ("north attitude", 7, 1 / earth.ARCSEC, "arcsec"),
                                       ("heading", 8, 1 / earth.ARCSEC, "arcsec")):
            tr, li = T["y"][:, idx] * scale, yl[:, idx] * scale
            big = float(np.max(np.abs(tr)))
            diff = float(np.max(np.abs(tr - li)))
            tol = max(rtol * big, atol[unit])
            rows.append([labels(key), f"{name} ({unit})", float(li[-1]), float(tr[-1]), big, diff, tol,
                         "ok" if diff <= tol else "FAIL"])
    return rows


def _day_ticks(ax: Any, hours: float) -> None:
    if hours >= 24.0:
        ax.set_xticks(range(0, int(hours + 1e-9) + 1, 24))


def figures(res: Mapping[str, Any]) -> dict[str, tuple["Any", str]]:
    """The section's figures: {name: (matplotlib figure, caption)}."""
    import matplotlib.pyplot as plt

    from .figures import COLORS
    out = {}
    cmp_ = res["comparison"]["curves"]
    fig, axes = plt.subplots(1, len(cmp_), figsize=(10.5, 3.4), sharey=True)
    for ax, (mode, cv) in zip(np.atleast_1d(axes), cmp_.items()):
        for i, label in enumerate((SINGLE, JOINT)):
            c = cv[label]
            ax.plot(c["t"] / HOUR, c["h"], color=COLORS[i], lw=1.1, label=f"{label}, deterministic")
            ax.plot(c["t"] / HOUR, c["sd"], color=COLORS[i], lw=1.0, ls=":", label=f"{label}, 1-sigma")
        ax.set_title(mode, fontsize=9)
        ax.set_xlabel("time (h)")
        _day_ticks(ax, float(cv[JOINT]["t"][-1]) / HOUR)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("horizontal position error (n mile)")
    h, lab = np.atleast_1d(axes)[0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=4, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    out["ship_single_vs_joint"] = (fig, "The ship at 15 kn in a seaway, 72 h: one RINS (IMU 1, 6-position scheme) "
                                   "against the joint scheme, undamped, internally damped and damped by the EM log "
                                   "(its scale, alignment, bias, sea current and noise included in the 1-sigma).")
    truth = res.get("truth")
    if truth:
        lin = res["linear_at_truth"]
        fig, axes = plt.subplots(2, len(truth), figsize=(12.0, 4.6), sharex=True,
                                 gridspec_kw={"height_ratios": (2.2, 1.0)})
        for j, (name, T) in enumerate(truth.items()):
            t = T["t"] / HOUR
            ht = np.hypot(T["y"][:, 0], T["y"][:, 1]) / earth.NMI
            hl = np.hypot(lin[name][:, 0], lin[name][:, 1]) / earth.NMI
            top, bot = axes[0, j], axes[1, j]
            top.plot(t, hl, color=COLORS[0], lw=1.1, label="linear model")
            every = max(1, int(round(3 * HOUR / TRUTH_OUTPUT_S)))          # a marker every 3 h
            top.plot(t[::every], ht[::every], "o", ms=3.0, mfc="none", color=COLORS[1], label="nonlinear truth")
            top.set_title(name.replace("_", " "), fontsize=8)
            top.grid(alpha=0.3)
            for i, ax_name in enumerate("EN"):
                bot.plot(t, T["y"][:, i] - lin[name][:, i], lw=0.9, color=COLORS[2 + i],
                         label=f"{ax_name} truth - linear")
            bot.grid(alpha=0.3)
            bot.set_xlabel("time (h)")
            _day_ticks(bot, float(t[-1]))
        axes[0, 0].set_ylabel("horizontal (n mile)")
        axes[1, 0].set_ylabel("difference (m)")
        h0, l0 = axes[0, 0].get_legend_handles_labels()
        h1, l1 = axes[1, 0].get_legend_handles_labels()
        fig.legend(h0 + h1, l0 + l1, loc="lower center", ncol=4, fontsize=7, frameon=False)
        fig.tight_layout(rect=(0, 0.07, 1, 1))
        hours = max(float(T["t"][-1]) for T in truth.values()) / HOUR
        rate = res["truth_rate_hz"]
        alg = res.get("truth_algorithm", "two-sample")
        out["ship_linear_vs_truth"] = (fig, f"Every built-in marine scenario over {hours:g} h: horizontal position "
                                       f"error of the linear model (line) and of the nonlinear truth at {rate:g} Hz, "
                                       f"{alg} algorithm (circles every 3 h), and below the difference truth - "
                                       "linear in metres.")
    return out
