"""Figures of ``rinscov sweep --plot`` and ``rinscov compare --plot``: the
horizontal position error and its 1-sigma against a swept value, or per
compared case.  They draw arrays computed by :mod:`rinscov.sweep`; nothing
here computes navigation numbers."""
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..earth import NMI
from .figures import COLORS, plt

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..checks import FloatArray


def sweep_figure(x: "FloatArray | None", x_labels: Sequence[str], x_title: str,
                 curves: Mapping[str, tuple["FloatArray", "FloatArray"]], time_label: str,
                 title: str = "") -> "Figure":
    """Two panels, the deterministic horizontal position error and the
    horizontal 1-sigma (n mile) against the swept value, one line per curve.

    Parameters
    ----------
    x : (n,) values of the swept key in its unit, or None (not numeric: the
        labels are spaced evenly)
    x_labels : n labels of the values
    x_title : the x axis title (key and unit)
    curves : label -> (deterministic (n,), 1-sigma (n,)), n mile
    time_label : the time the values are taken at (``"72 h"``)
    title : figure title
    """
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11.0, 4.2))
    xs = np.arange(len(x_labels)) if x is None else np.asarray(x)
    for i, (label, (det, sig)) in enumerate(curves.items()):
        kw = dict(color=COLORS[i % len(COLORS)], ls=("-", "--", ":", "-.")[(i // len(COLORS)) % 4], lw=1.4,
                  marker="o", ms=3)
        a1.plot(xs, det, label=label, **kw)
        a2.plot(xs, sig, label=label, **kw)
    for a, what in ((a1, "horizontal position error"), (a2, "horizontal 1-sigma (DRMS)")):
        a.set_title(f"{what} at {time_label}", fontsize=10)
        a.set_ylabel(f"{what} (n mile)")
        a.set_xlabel(x_title)
        a.grid(alpha=0.3)
        if x is None:
            a.set_xticks(xs, list(x_labels), rotation=20, ha="right")
    if len(curves) > 1:
        a2.legend(fontsize=7, loc="best")
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig


def compare_figure(labels: Sequence[str], times: ArrayLike, horizontal: ArrayLike, sigma: ArrayLike,
                   title: str = "") -> "Figure":
    """Two panels of grouped bars, the deterministic horizontal position
    error and the horizontal 1-sigma of each case, one bar per time.

    Parameters
    ----------
    labels : n case labels
    times : (n_t,) s
    horizontal : (n, n_t) deterministic horizontal position error, m
    sigma : (n, n_t) horizontal 1-sigma, m
    title : figure title
    """
    t = np.asarray(times, dtype=float)
    hz = np.asarray(horizontal, dtype=float) / NMI
    sg = np.asarray(sigma, dtype=float) / NMI
    n, nt = hz.shape
    fig, axs = plt.subplots(1, 2, figsize=(max(8.0, 1.2 * n + 4.0), 4.4))
    width = 0.8 / nt
    xs = np.arange(n)
    for a, vals, what in ((axs[0], hz, "horizontal position error"), (axs[1], sg, "horizontal 1-sigma (DRMS)")):
        for j in range(nt):
            a.bar(xs + (j - (nt - 1) / 2) * width, vals[:, j], width, color=COLORS[j % len(COLORS)],
                  label=f"{t[j] / 3600:g} h")
        a.set_xticks(xs, list(labels), rotation=20, ha="right", fontsize=8)
        a.set_ylabel(f"{what} (n mile)")
        a.set_title(what, fontsize=10)
        a.grid(alpha=0.3, axis="y")
    axs[1].legend(fontsize=8, title="time")
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig
