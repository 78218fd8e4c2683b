"""Figures of the reports.  Each function takes results, accepts ``ax=`` and
returns the figure; nothing here computes navigation numbers.

Conventions: legends stand outside the data (right of a single axes, or
below the panels); a nonlinear truth run is drawn as sparse open markers
over the linear model's line and as its own difference panel (truth -
linear), never as a dashed line under the solid one; an error that rings
at the Schuler period over days is drawn as its range over one period
(:func:`envelope`) beside a window of its last hours at full resolution
(:func:`oscillation_figure`).  :func:`save_png` checks every figure it
writes with :mod:`rinscov.report.figurecheck` when asked to.
"""
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from matplotlib.ticker import MultipleLocator  # noqa: E402
from numpy.typing import ArrayLike, NDArray  # noqa: E402

from ..earth import GAMMA_E  # noqa: E402
from ..earth import A as EARTH_A  # noqa: E402
from ..frames import AXES  # noqa: E402

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..fusion import Selector
    from ..timeline import Timeline

COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
MARKERS = ("o", "s", "^", "D", "v", "P")
"""Marker of the n-th curve's truth samples (open), beside its colour."""
HOUR = 3600.0
PNG_DPI = 110
"""Resolution of the PNG files, dots per inch."""
SCHULER_PERIOD_S = 2.0 * math.pi * math.sqrt(EARTH_A / GAMMA_E)
"""Schuler period at the equator, s (84.4 min): the window of :func:`envelope`."""

FloatArray = NDArray[np.float64]


@dataclass
class Curve:
    """One quantity of one case: the linear model and, when it was run, the
    nonlinear truth.

    Attributes
    ----------
    label : str, the case's name in the legend or the panel title
    t : (n,) linear model's times, s
    y : (n,) linear model's values, in the figure's unit
    color : matplotlib colour of the case
    marker : marker of the truth samples
    truth : ((m,) times s, (m,) values) of the truth, or None
    fine : ((m,) times s, (m,) values) of the linear model at the truth's
        times (for the difference and the zoomed window), or None
    """
    label: str
    t: ArrayLike
    y: ArrayLike
    color: str
    marker: str = "o"
    truth: tuple[ArrayLike, ArrayLike] | None = None
    fine: tuple[ArrayLike, ArrayLike] | None = None


@dataclass
class Reference:
    """A published value drawn as a mark (a star) with a text beside it.

    Attributes
    ----------
    t : time of the value, s
    y : the value, in the figure's unit
    text : the text right of the mark
    """
    t: float
    y: float
    text: str


def _axes(ax: "Axes | Sequence[Axes] | None", nrows: int = 1,
          figsize: tuple[float, float] = (8, 3)) -> tuple["Figure", NDArray[Any]]:
    if ax is not None:
        axs: NDArray[Any] = np.atleast_1d(cast(Any, ax))     # numpy's hints take no Axes: an object array
        return axs[0].figure, axs
    fig, axs = plt.subplots(nrows, 1, figsize=figsize, sharex=True, squeeze=False)
    return fig, axs[:, 0]


def _legend_right(ax: "Axes", handles: Sequence[Any] | None = None, **kw: Any) -> None:
    """A legend right of ``ax``, outside its data (tight_layout makes room)."""
    if handles is not None:
        kw["handles"] = list(handles)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8,
              frameon=False, **kw)


def _legend_below(fig: "Figure", handles: Sequence[Any], ncol: int, title: str | None = None) -> None:
    """A figure legend under the panels (the figure has the constrained layout)."""
    fig.legend(handles=list(handles), loc="outside lower center", ncol=ncol, fontsize=8, frameon=False,
               title=title, title_fontsize=8)


def timeline_figure(timelines: Sequence["Timeline"], n_cycles: float = 1.0, selector: "Selector | None" = None,
                    names: Sequence[str] | None = None, axis: str = "z", ax: "Sequence[Axes] | None" = None,
                    title: str | None = None) -> "Figure":
    """Mount angle and rate against time for one or more IMUs (paper Figs.
    1, 2, 5, 6); with a selector, the stretches the fusion uses are shaded in
    the colour of the IMU that provides the data.  The legend (lines and
    shading) stands right of the panels.

    Parameters
    ----------
    timelines : sequence of Timeline
    n_cycles : float, cycles to show
    selector : Selector or None
    names : sequence of str
    axis : body axis of the single-axis rotation to show
    ax : two Axes (angle, rate) or None
    title : figure title or None
    """
    T = timelines[0].period
    t = np.linspace(0.0, n_cycles * T, int(3000 * n_cycles) + 1)
    names = names or [f"IMU {k + 1}" for k in range(len(timelines))]
    fig, (a1, a2) = _axes(ax, 2, figsize=(10, 4.8))
    u = AXES[axis]
    for k, tl in enumerate(timelines):
        c = COLORS[k % len(COLORS)]
        ang = np.degrees(tl.mount_angle(t, axis))
        rate_b = np.einsum("nij,nj->ni", tl.C_bp(t), tl.omega_bp_p(t)) @ u   # omega_bp_b about the axis
        a1.plot(t, ang, color=c, lw=1.3, label=names[k])
        a2.plot(t, np.degrees(rate_b), color=c, lw=1.3, label=names[k])
    handles: list[Any] = list(a1.get_legend_handles_labels()[0])
    if selector is not None:
        used: set[int] = set()
        for m in range(int(np.ceil(n_cycles))):
            for a, b, w in selector.pieces:
                lo, hi = a + m * T, min(b + m * T, n_cycles * T)
                if lo >= n_cycles * T:
                    continue
                for j in np.flatnonzero(w > 0):
                    used.add(int(j))
                    for axx in (a1, a2):
                        axx.axvspan(lo, hi, color=COLORS[j % len(COLORS)], alpha=0.15 * w[j], lw=0)
        handles += [Patch(color=COLORS[j % len(COLORS)], alpha=0.15, lw=0, label=f"{names[j]}'s data in use")
                    for j in sorted(used) if j < len(names)]
    a1.set_ylabel("mount angle (deg)")
    a2.set_ylabel(f"rate about {axis}_b (deg/s)")
    a2.set_xlabel("time (s)")
    _legend_right(a1, handles, title=None if selector is None else f"shading: policy '{selector.policy_name}'",
                  title_fontsize=8)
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
    against ``t`` (s), the legend right of the axes.

    Parameters
    ----------
    t : (n,) times, s, of the curves given without their own
    curves : label -> (n,) values, or label -> ((m,) times s, (m,) values)
    ylabel : the y axis title
    title : axes title or None
    ax : Axes or None
    t_unit : seconds per unit of the x axis
    xlabel : the x axis title
    styles : label -> matplotlib keyword arguments (colour, dashes, markers)
    """
    fig, (a,) = _axes(ax, 1, figsize=(9.5, 3.3))
    styles = styles or {}
    for i, (label, y) in enumerate(curves.items()):
        kw: dict[str, Any] = dict(lw=1.1, color=COLORS[i % len(COLORS)])
        kw.update(styles.get(label, {}))
        tt, yy = y if isinstance(y, tuple) else (t, y)
        a.plot(np.asarray(tt) / t_unit, yy, label=label, **kw)
    a.set_ylabel(ylabel)
    a.set_xlabel(xlabel)
    a.grid(alpha=0.3)
    _legend_right(a)
    if title:
        a.set_title(title)
    fig.tight_layout()
    return fig


def _running(y: FloatArray, size: int, how: str) -> FloatArray:
    """Running ``how`` (min, max, mean) over ``size`` samples (odd) centred
    on each sample; NaN where the window does not fit in the run."""
    out = np.full(len(y), np.nan)
    if len(y) < size:
        return out
    view = np.lib.stride_tricks.sliding_window_view(y, size)
    inner = slice(size // 2, len(y) - size // 2)
    if how == "min":
        out[inner] = view.min(axis=1)
    elif how == "max":
        out[inner] = view.max(axis=1)
    else:
        out[inner] = view.mean(axis=1)
    return out


def envelope(t: ArrayLike, y: ArrayLike, window: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The band an oscillation of period ``window`` fills, and its centre:
    the running minimum and maximum of ``y`` over a centred window, each
    averaged over a second window (a sliding extreme moves in steps, one
    per peak; the average turns the steps into ramps), and the running mean.

    Parameters
    ----------
    t : (n,) times, s, increasing, about evenly spaced
    y : (n,) values
    window : window length, s

    Returns
    -------
    (lo, mean, hi), each (n,), in the unit of ``y``; NaN where the windows
    do not fit in the run (the band's first and last ``window``, the mean's
    first and last half ``window``)
    """
    tt, yy = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    dt = float(np.median(np.diff(tt))) if len(tt) > 1 else window
    size = max(1, int(round(window / dt))) | 1          # odd: centred
    return (_running(_running(yy, size, "min"), size, "mean"), _running(yy, size, "mean"),
            _running(_running(yy, size, "max"), size, "mean"))


def _samples(t: FloatArray, every: float, offset: float = 0.0) -> NDArray[np.intp]:
    """Indices of ``t`` nearest to ``t[0] + offset + k * every``."""
    if len(t) == 0:
        return np.empty(0, dtype=np.intp)
    want = np.arange(t[0] + offset, t[-1] + 1e-9, every)
    idx = np.clip(np.searchsorted(t, want), 0, len(t) - 1)
    return np.unique(idx)


def _fine(c: Curve) -> tuple[FloatArray, FloatArray]:
    """The linear curve at the finest times that cover its whole span."""
    t, y = np.asarray(c.t, dtype=float), np.asarray(c.y, dtype=float)
    if c.fine is not None:
        tf, yf = np.asarray(c.fine[0], dtype=float), np.asarray(c.fine[1], dtype=float)
        if len(tf) > len(t) and tf[0] <= t[0] + 1e-6 and tf[-1] >= t[-1] - 1e-6:
            return tf, yf
    return t, y


def _truth(c: Curve) -> tuple[FloatArray, FloatArray] | None:
    """The truth within the linear curve's span."""
    if c.truth is None:
        return None
    tt, yt = np.asarray(c.truth[0], dtype=float), np.asarray(c.truth[1], dtype=float)
    m = tt <= float(np.asarray(c.t)[-1]) + 1e-9
    return tt[m], yt[m]


def _difference(c: Curve) -> tuple[FloatArray, FloatArray] | None:
    """Truth - linear at the truth's times (the linear model there, or
    interpolated)."""
    tr = _truth(c)
    if tr is None:
        return None
    tt, yt = tr
    tl, yl = (c.fine if c.fine is not None else (c.t, c.y))
    return tt, yt - np.interp(tt, np.asarray(tl, dtype=float), np.asarray(yl, dtype=float))


def _time_ticks(ax: "Axes", span: float, t_unit: float) -> None:
    if t_unit == HOUR and span >= 24.0 * HOUR:
        ax.xaxis.set_major_locator(MultipleLocator(12))


def comparison_figure(curves: Sequence[Curve], ylabel: str, diff_ylabel: str = "", diff_scale: float = 1.0,
                      t_unit: float = HOUR, xlabel: str = "time (h)", title: str | None = None,
                      marker_every: float = 4 * HOUR, references: Sequence[Reference] = (),
                      reference_label: str = "published value") -> "Figure":
    """Curves of several cases on one axes, each truth as open markers
    (every ``marker_every``, staggered between the cases so that close
    curves keep their marks apart), the differences truth - linear in a
    panel below and the legend under the panels.

    Parameters
    ----------
    curves : sequence of Curve
    ylabel : the y axis title of the curves
    diff_ylabel : the y axis title of the difference panel
    diff_scale : factor from the curves' unit to the difference's unit
    t_unit : seconds per unit of the x axis
    xlabel : the x axis title
    title : figure title or None
    marker_every : time between two truth markers of a case, s
    references : published values drawn as marks
    reference_label : the marks' legend entry
    """
    truths = any(c.truth is not None for c in curves)
    if truths:
        fig, (a, d) = plt.subplots(2, 1, sharex=True, figsize=(9.0, 5.0), layout="constrained",
                                   gridspec_kw={"height_ratios": (2.4, 1.0)})
    else:
        fig, a = plt.subplots(figsize=(9.0, 3.6), layout="constrained")
        d = None
    handles: list[Any] = []
    span = 0.0
    for i, c in enumerate(curves):
        t = np.asarray(c.t, dtype=float)
        span = max(span, float(t[-1] - t[0]))
        a.plot(t / t_unit, c.y, color=c.color, lw=1.2, label=c.label, zorder=2)
        tr = _truth(c)
        if tr is not None and d is not None:
            tt, yt = tr
            k = _samples(tt, marker_every, (i + 0.5) * marker_every / len(curves))
            a.plot(tt[k] / t_unit, yt[k], ls="none", marker=c.marker, ms=5, mfc="white", mec=c.color, mew=1.2,
                   zorder=3, label=f"{c.label} (truth)")
            td, yd = cast(tuple[FloatArray, FloatArray], _difference(c))
            d.plot(td / t_unit, yd * diff_scale, color=c.color, lw=0.9, label=f"{c.label}: truth - linear")
        handles.append(Line2D([], [], color=c.color, lw=1.2, label=c.label,
                              marker=c.marker if tr is not None else None, ms=5, mfc="white", mec=c.color))
    for r in references:
        a.plot([r.t / t_unit], [r.y], ls="none", marker="*", ms=11, color="black", zorder=4, label=reference_label)
        a.annotate(r.text, xy=(r.t / t_unit, r.y), xytext=(8, 0), textcoords="offset points", va="center",
                   fontsize=8, annotation_clip=False)
    if references:
        handles.append(Line2D([], [], ls="none", marker="*", ms=11, color="black", label=reference_label))
    a.set_ylabel(ylabel)
    a.grid(alpha=0.3)
    _time_ticks(a, span, t_unit)
    if d is not None:
        d.set_ylabel(f"truth - linear ({diff_ylabel})" if diff_ylabel else "truth - linear", fontsize=9)
        d.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4))
        d.grid(alpha=0.3)
        d.set_xlabel(xlabel)
    else:
        a.set_xlabel(xlabel)
    if title:
        fig.suptitle(title, fontsize=11)
    _legend_below(fig, handles, min(len(handles), 4),
                  title="lines: linear model; open markers: nonlinear truth" if truths else None)
    return fig


def oscillation_figure(curves: Sequence[Curve], ylabel: str, diff_ylabel: str = "", diff_scale: float = 1.0,
                       period: float = SCHULER_PERIOD_S, window: float = 6 * HOUR, title: str | None = None,
                       sharey: bool = False, marker_every: float = 3 * HOUR,
                       window_marker_every: float = 900.0) -> "Figure":
    """Errors that ring at the Schuler period over days, one row of panels
    per case: left, the linear model's range (running minimum to maximum)
    over one ``period`` with its running mean and the truth's range as open
    markers; middle, the last ``window`` at full resolution with truth
    samples; right, truth - linear.  The legend stands under the panels.

    Parameters
    ----------
    curves : sequence of Curve, one row each
    ylabel : the y axis title of the left and middle panels (the unit)
    diff_ylabel : the y axis title of the difference panels
    diff_scale : factor from the curves' unit to the difference's unit
    period : window of the running range, s
    window : length of the zoomed window at the end of the run, s
    title : figure title or None
    sharey : one y scale for every row (cases of like size)
    marker_every : time between two truth range markers, s
    window_marker_every : time between two truth samples in the window, s
    """
    truths = any(c.truth is not None for c in curves)
    rows, cols = len(curves), 3 if truths else 2
    fig = plt.figure(figsize=(11.5, 1.6 * rows + 1.4), layout="constrained")
    gs = fig.add_gridspec(rows, cols, width_ratios=(3.0, 1.3, 1.3)[:cols])
    axs = np.empty((rows, cols), dtype=object)
    for r in range(rows):
        for k in range(cols):
            shy = axs[r, 0] if k == 1 else (axs[0, k] if sharey and r and k != 1 else None)
            axs[r, k] = fig.add_subplot(gs[r, k], sharex=axs[0, k] if r else None, sharey=shy)
    span_h = 0.0
    for r, c in enumerate(curves):
        env, zoom = axs[r, 0], axs[r, 1]
        tf, yf = _fine(c)
        lo, mid, hi = envelope(tf, yf, period)
        env.fill_between(tf / HOUR, lo, hi, color=c.color, alpha=0.35, lw=0, label=f"{c.label}: range")
        env.plot(tf / HOUR, mid, color=c.color, lw=1.0, label=f"{c.label}: running mean")
        tr = _truth(c)
        t_end = float(tf[-1]) if tr is None or len(tr[0]) == 0 else min(float(tf[-1]), float(tr[0][-1]))
        z0 = max(float(tf[0]), t_end - window)
        env.axvspan(z0 / HOUR, t_end / HOUR, color="0.85", lw=0, zorder=0)
        m = (tf >= z0 - 1e-9) & (tf <= t_end + 1e-9)
        zoom.plot(tf[m] / HOUR, yf[m], color=c.color, lw=1.0, label=c.label)
        if tr is not None and len(tr[0]):
            tt, yt = tr
            tlo, _, thi = envelope(tt, yt, period)
            ks = _samples(tt, marker_every, marker_every / 2)
            for edge in (tlo, thi):
                env.plot(tt[ks] / HOUR, edge[ks], ls="none", marker=c.marker, ms=4, mfc="white", mec="black",
                         mew=0.9, zorder=3, label=f"{c.label}: truth range")
            mz = (tt >= z0 - 1e-9) & (tt <= t_end + 1e-9)
            kz = _samples(tt[mz], window_marker_every)
            zoom.plot(tt[mz][kz] / HOUR, yt[mz][kz], ls="none", marker=c.marker, ms=4, mfc="white", mec="black",
                      mew=0.9, zorder=3, label=f"{c.label}: truth")
            td, yd = cast(tuple[FloatArray, FloatArray], _difference(c))
            dlo, dmid, dhi = envelope(td, yd * diff_scale, period)
            axs[r, 2].fill_between(td / HOUR, dlo, dhi, color=c.color, alpha=0.35, lw=0,
                                   label=f"{c.label}: truth - linear, range")
            axs[r, 2].plot(td / HOUR, dmid, color=c.color, lw=1.0, label=f"{c.label}: truth - linear, mean")
            axs[r, 2].set_ylabel(diff_ylabel, fontsize=9)
            axs[r, 2].ticklabel_format(axis="y", style="sci", scilimits=(-3, 4))
        zoom.set_xlim(z0 / HOUR, t_end / HOUR)
        zoom.xaxis.set_major_locator(MultipleLocator(2 if window >= 4 * HOUR else 0.5))
        zoom.tick_params(labelleft=False)
        env.set_ylabel(ylabel, fontsize=9)
        env.set_title(c.label, loc="left", fontsize=9)
        span_h = max(span_h, float(tf[-1] - tf[0]) / HOUR)
        for k in range(cols):
            axs[r, k].grid(alpha=0.3)
            if r < rows - 1:
                axs[r, k].tick_params(labelbottom=False)
    if span_h >= 24.0:
        axs[0, 0].xaxis.set_major_locator(MultipleLocator(12))
        if truths:
            axs[0, 2].xaxis.set_major_locator(MultipleLocator(24))
    axs[0, 0].set_title(f"whole run: range over {period / 60:.1f} min", loc="right", fontsize=8)
    axs[0, 1].set_title(f"the last {window / HOUR:g} h", fontsize=8)
    if truths:
        axs[0, 2].set_title("truth - linear: range, mean", fontsize=8)
    for k in range(cols):
        axs[-1, k].set_xlabel("time (h)")
    if title:
        fig.suptitle(title, fontsize=11)
    grey = "0.35"
    handles: list[Any] = [Patch(color=grey, alpha=0.35, lw=0,
                                label=f"linear model: range over one Schuler period ({period / 60:.1f} min)"),
                          Line2D([], [], color=grey, lw=1.0, label="linear model: running mean (left), "
                                 "the error itself (middle)")]
    if truths:
        handles.append(Line2D([], [], ls="none", marker="o", ms=4, mfc="white", mec="black",
                              label="nonlinear truth: its range (left), samples (middle)"))
    _legend_below(fig, handles, len(handles))
    return fig


def save_png(fig: "Figure", path: str, check: bool = False) -> str:
    """Write ``fig`` as PNG to ``path`` atomically; closes the figure.

    Parameters
    ----------
    fig : matplotlib Figure
    path : str, the file
    check : bool, check the figure as written, at the file's dpi
        (:func:`rinscov.report.figurecheck.warn_problems`: one
        :class:`~rinscov.report.figurecheck.FigureCheckWarning` per problem)

    Returns
    -------
    str, ``path``
    """
    import io
    import os

    from ..atomic import write_atomic
    buf = io.BytesIO()
    try:
        fig.set_dpi(PNG_DPI)
        fig.savefig(buf, dpi=PNG_DPI, format="png")
        if check:           # the layout of the drawing just made, in the file's pixels
            from .figurecheck import warn_problems
            warn_problems(fig, os.path.basename(path), layout=False)
    finally:
        plt.close(fig)
    write_atomic(path, buf.getvalue())
    return path
