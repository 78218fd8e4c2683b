"""``rinscov plot FILE``: one figure of a scenario or of a result file.

* a scenario file (``[scenario]``): the linear model's deterministic and
  1-sigma errors over the run (position, velocity, attitude; the figure of
  the scenario reports, :func:`rinscov.report.scenarios.errors_figure`);
* a truth result (``rinscov simulate --output run.nc|.mat``): its position,
  velocity and attitude errors;
* a Monte Carlo result (``simulate --monte-carlo N --output ...``): every
  run's horizontal position error in grey, and their RMS.
"""
import os
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from .. import earth
from ..errors import RinscovError

if TYPE_CHECKING:
    from matplotlib.figure import Figure as MplFigure

HOUR = 3600.0


def _result_figure(path: str) -> "MplFigure":
    import matplotlib.pyplot as plt

    from ..truth.results import MonteCarloResult, ResultFileError, TruthResult, _read
    from .figures import COLORS
    from .scenarios import errors_figure
    keys = _read(path).keys()
    if "position_error" in keys:
        r = TruthResult.load(path)
        S = {"t": r.time, "y": r.states}
        fig = errors_figure(S, deterministic_label="truth run")
        fig.axes[0].set_title(os.path.basename(path), fontsize=9)
        return fig
    if "errors" in keys:
        mc = MonteCarloResult.load(path)
        t = mc.time / HOUR
        h = np.hypot(mc.errors[..., 0], mc.errors[..., 1]) / earth.NMI       # (runs, n)
        fig, ax = plt.subplots(figsize=(8.5, 3.8))
        for k in range(h.shape[0]):
            ax.plot(t, h[k], color="0.75", lw=0.6, label="runs" if k == 0 else None)
        ax.plot(t, np.sqrt(np.mean(h ** 2, axis=0)), color=COLORS[0], lw=1.6, label=f"RMS of {h.shape[0]} runs")
        ax.set_xlabel("time (h)")
        ax.set_ylabel("horizontal position error (n mile)")
        ax.set_title(os.path.basename(path), fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, frameon=False)
        fig.tight_layout()
        return fig
    raise ResultFileError(f"{path}: not a rinscov truth or Monte Carlo result (no position_error or errors)")


def figure_of(path: str, allow_large: bool = False) -> "MplFigure":
    """The figure of ``path`` (a scenario, truth result or Monte Carlo result file).

    Parameters
    ----------
    path : str
    allow_large : bool, propagate a scenario beyond the work-size limits
    """
    if not os.path.exists(path):
        raise RinscovError(f"{path}: no such file")
    if path.endswith((".nc", ".mat")):
        return _result_figure(path)
    from .. import worksize
    from ..linear.propagate import propagate_scenario
    from .scenarios import errors_figure, load_scenarios
    sc = load_scenarios([path])[0]
    worksize.check(worksize.linear_work(sc, keep_covariance=False), allow_large=allow_large)
    r = propagate_scenario(sc, covariance=True, keep_covariance=False)
    S = {"t": np.asarray(r.time), "y": np.asarray(r.y),
         "y_sd": np.sqrt(np.maximum(np.asarray(cast(Any, r.y_var)), 0.0))}
    fig = errors_figure(S)
    fig.axes[0].set_title(f"{sc.name}: linear model", fontsize=9)
    return fig
