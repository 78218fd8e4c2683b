"""Figures of the reports.  Each function takes results, accepts ``ax=`` and
returns the figure; nothing here computes navigation numbers."""
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, cast

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from numpy.typing import ArrayLike, NDArray  # noqa: E402

from ..frames import AXES  # noqa: E402

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..fusion import Selector
    from ..timeline import Timeline

COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def _axes(ax: "Axes | Sequence[Axes] | None", nrows: int = 1,
          figsize: tuple[float, float] = (8, 3)) -> tuple["Figure", NDArray[Any]]:
    if ax is not None:
        axs: NDArray[Any] = np.atleast_1d(cast(Any, ax))     # numpy's hints take no Axes: an object array
        return axs[0].figure, axs
    fig, axs = plt.subplots(nrows, 1, figsize=figsize, sharex=True, squeeze=False)
    return fig, axs[:, 0]


def timeline_figure(timelines: Sequence["Timeline"], n_cycles: float = 1.0, selector: "Selector | None" = None,
                    names: Sequence[str] | None = None, axis: str = "z", ax: "Sequence[Axes] | None" = None,
                    title: str | None = None) -> "Figure":
    """Mount angle and rate against time for one or more IMUs (paper Figs.
    1, 2, 5, 6); with a selector, the stretches the fusion uses are shaded in
    the colour of the IMU that provides the data.

    Parameters
    ----------
    timelines : sequence of Timeline
    n_cycles : float, cycles to show
    selector : Selector or None
    names : sequence of str
    axis : body axis of the single-axis rotation to show
    ax : two Axes (angle, rate) or None
    """
    T = timelines[0].period
    t = np.linspace(0.0, n_cycles * T, int(3000 * n_cycles) + 1)
    names = names or [f"IMU {k + 1}" for k in range(len(timelines))]
    fig, (a1, a2) = _axes(ax, 2, figsize=(9, 4.8))
    u = AXES[axis]
    for k, tl in enumerate(timelines):
        c = COLORS[k % len(COLORS)]
        ang = np.degrees(tl.mount_angle(t, axis))
        rate_b = np.einsum("nij,nj->ni", tl.C_bp(t), tl.omega_bp_p(t)) @ u   # omega_bp_b about the axis
        a1.plot(t, ang, color=c, lw=1.3, label=names[k])
        a2.plot(t, np.degrees(rate_b), color=c, lw=1.3, label=names[k])
    if selector is not None:
        for m in range(int(np.ceil(n_cycles))):
            for a, b, w in selector.pieces:
                lo, hi = a + m * T, min(b + m * T, n_cycles * T)
                if lo >= n_cycles * T:
                    continue
                for j in np.flatnonzero(w > 0):
                    for axx in (a1, a2):
                        axx.axvspan(lo, hi, color=COLORS[j % len(COLORS)], alpha=0.15 * w[j], lw=0)
        a1.text(0.01, 0.04, f"shaded: data used by policy '{selector.policy_name}'",
                transform=a1.transAxes, fontsize=8)
    a1.set_ylabel("mount angle (deg)")
    a2.set_ylabel(f"rate about {axis}_b (deg/s)")
    a2.set_xlabel("time (s)")
    a1.legend(loc="upper right", fontsize=8)
    for axx in (a1, a2):
        axx.grid(alpha=0.3)
    if title:
        a1.set_title(title)
    fig.tight_layout()
    return fig


def series_figure(t: ArrayLike, curves: Mapping[str, ArrayLike | tuple[ArrayLike, ArrayLike]], ylabel: str,
                  title: str | None = None, ax: "Axes | None" = None, t_unit: float = 3600.0,
                  xlabel: str = "time (h)", styles: Mapping[str, Mapping[str, Any]] | None = None) -> "Figure":
    """Line plot of named curves ``{label: y}`` or ``{label: (t_own, y)}``
    against ``t`` (s).

    ``styles`` maps a label to matplotlib keyword arguments (colour, dashes)
    so that a linear prediction and its truth run share a colour.
    """
    fig, (a,) = _axes(ax, 1, figsize=(8.5, 3.3))
    styles = styles or {}
    for i, (label, y) in enumerate(curves.items()):
        kw: dict[str, Any] = dict(lw=1.1, color=COLORS[i % len(COLORS)])
        kw.update(styles.get(label, {}))
        tt, yy = y if isinstance(y, tuple) else (t, y)
        a.plot(np.asarray(tt) / t_unit, yy, label=label, **kw)
    a.set_ylabel(ylabel)
    a.set_xlabel(xlabel)
    a.grid(alpha=0.3)
    a.legend(fontsize=8)
    if title:
        a.set_title(title)
    fig.tight_layout()
    return fig


def save_png(fig: "Figure", path: str) -> str:
    """Write ``fig`` as PNG to ``path`` atomically; closes the figure."""
    import io

    from ..atomic import write_atomic
    buf = io.BytesIO()
    try:
        fig.savefig(buf, dpi=110, format="png")
    finally:
        plt.close(fig)
    write_atomic(path, buf.getvalue())
    return path
