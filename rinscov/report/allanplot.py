"""The figure of ``rinscov imu from-allan``: the Allan deviation data of
each triad (markers) and the fit (lines) with its three terms (dashed),
log-log, one panel per triad."""
from typing import TYPE_CHECKING, Any

import numpy as np

from ..allan import avar_model
from ..earth import DEG_PER_H, G0

if TYPE_CHECKING:
    from matplotlib.figure import Figure as MplFigure

_SHOW = {"gyro": (1.0 / DEG_PER_H, "deg/h"), "accel": (1e6 / G0, "ug")}


def allan_figure(data: Any, fits: Any, title: str = "") -> "MplFigure":
    """The figure of the curves of an :class:`rinscov.io.allanfiles.AllanData`
    and their :class:`rinscov.allan.AllanFit` per triad."""
    import matplotlib.pyplot as plt

    from .figures import COLORS
    sensors = list(data.curves)
    fig, axes = plt.subplots(1, len(sensors), figsize=(5.2 * len(sensors), 4.2), squeeze=False)
    for ax, sensor in zip(axes[0], sensors):
        t, d, _ = data.curves[sensor]
        f = fits[sensor]
        k, unit = _SHOW[sensor]
        tt = np.geomspace(t[0], t[-1], 200)
        for i, a in enumerate("xyz"):
            ax.loglog(t, d[:, i] * k, "o", ms=3.0, mfc="none", color=COLORS[i], label=f"{sensor} {a}: data")
            ax.loglog(tt, f.adev(tt, i) * k, "-", lw=1.2, color=COLORS[i], label=f"{sensor} {a}: fit")
        parts = ((f.white[0], 0.0, 1.0, 0.0, "white noise"), (0.0, f.gm_sigma[0], f.gm_time, 0.0, "Gauss-Markov"),
                 (0.0, 0.0, 1.0, f.random_walk[0], "random walk"))
        for j, (w, s, T, K, lab) in enumerate(parts):
            ax.loglog(tt, np.sqrt(avar_model(tt, w, s, T, K)) * k, ":", lw=0.9, color="0.45" if j != 1 else "0.2",
                      label=f"x, {lab} term")
        lo = float(np.min(d) * k) / 3.0
        ax.set_ylim(lo, float(np.max(d) * k) * 3.0)
        ax.set_xlabel("tau (s)")
        ax.set_ylabel(f"Allan deviation ({unit})")
        ax.set_title(f"{sensor}: correlation time {f.gm_time:.3g} s", fontsize=9)
        ax.grid(alpha=0.3, which="both")
    h, lab = axes[0][0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=5, fontsize=7, frameon=False)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    return fig
