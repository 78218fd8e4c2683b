"""Objective legibility checks of a matplotlib figure.

:func:`check_figure` lays a figure out (its layout engine runs, no pixel is
drawn) and returns the problems a reader of the picture would meet, each a
:class:`Problem` of one of the kinds:

``legend-over-data``
    a legend's box covers data: a drawn segment of a line crosses the box,
    a marker touches it, or a filled area reaches into it;
``text-over-data``
    a text placed on the figure or in an axes (an annotation, a label)
    covers data in the same way;
``legend-over-text``
    a legend covers a title, an axis label, a tick label, a placed text or
    another legend;
``outside-canvas``
    a legend, a title, an axis or tick label or a placed text extends past
    the edge of the figure (the file cuts it off);
``hidden-line``
    a line cannot be told from a line drawn over it: along nearly all its
    length (:data:`HIDDEN_FRACTION` of its points in view) it lies within
    :data:`HIDDEN_TOLERANCE_PX` of the later line, which is solid and at
    least as wide, or of the same colour; and it has no markers of its own
    that would show.

Data are, in every axes, the visible lines (their segments where a line
style is drawn, their markers with the marker size) and the visible
collections (filled areas as polygons, scatter points as markers), each
within its clip box: what lies outside the axes is not drawn and covers
nothing.  Patches (spans, bars, the axes background) count as context, not
data; images and meshes are not looked at.  Line vertices are taken as
drawn between; a step draw style is treated as straight segments.

All geometry is in display pixels of the figure's own dpi; the layout is in
inches, so a file written at another dpi has the same geometry scaled.
"""
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.backend_bases import RendererBase
    from matplotlib.figure import Figure
    from matplotlib.legend import Legend
    from matplotlib.lines import Line2D
    from matplotlib.text import Text
    from matplotlib.transforms import Bbox

HIDDEN_FRACTION = 0.98
"""Share of a line's points in view that must lie under a later line for
the line to count as hidden."""
HIDDEN_TOLERANCE_PX = 1.0
"""Vertical distance (display pixels) within which a point lies under a
later line of the same width (a wider line covers half the extra width
more)."""
EDGE_TOLERANCE_PX = 0.5
"""How far (pixels) a box may pass the canvas edge before it is cut off."""

Box = tuple[float, float, float, float]        # x0, y0, x1, y1 in display pixels


class FigureCheckWarning(UserWarning):
    """A legibility problem of a figure written by
    :func:`rinscov.report.figures.save_png` with ``check=True``."""


@dataclass(frozen=True)
class Problem:
    """One legibility problem of a figure.

    Attributes
    ----------
    kind : str, one of ``legend-over-data``, ``text-over-data``,
        ``legend-over-text``, ``outside-canvas``, ``hidden-line``
    message : str, what covers what, named by labels and axes numbers
    """
    kind: str
    message: str

    def __str__(self) -> str:
        return f"{self.kind}: {self.message}"


@dataclass
class _Data:
    """One data artist in display pixels."""
    name: str
    segments: NDArray[np.float64]      # (m, 2, 2) drawn segments
    points: NDArray[np.float64]        # (k, 2) marker centres
    radius: float                      # marker radius, pixels
    polygons: list[NDArray[np.float64]]   # filled areas, each (v, 2)
    clip: Box | None


def check_figure(fig: "Figure", layout: bool = True) -> list[Problem]:
    """Every legibility problem of ``fig`` (see the module's text).

    Parameters
    ----------
    fig : matplotlib Figure
    layout : bool, lay the figure out first (its layout engine runs, no
        pixel is drawn); False for a figure drawn just before at its own
        dpi (saved), whose layout stands

    Returns
    -------
    list of Problem, empty for a legible figure
    """
    renderer = _renderer(fig, layout)
    canvas: Box = (0.0, 0.0, float(fig.bbox.width), float(fig.bbox.height))
    axes = list(fig.axes)
    data = [(i, d) for i, ax in enumerate(axes, 1) for d in _data_of(ax)]
    legends = _legends(fig)
    texts = _placed_texts(fig)
    problems: list[Problem] = []
    for leg in legends:
        box = _extent(leg, renderer)
        what = f"legend {_legend_name(leg)}"
        problems += _covers("legend-over-data", what, box, data)
        for t in _label_texts(fig) + texts:
            tb = _text_extent(t, renderer)
            if tb is not None and _overlap(box, tb):
                problems.append(Problem("legend-over-text", f"{what} covers the text {t.get_text()!r}"))
        for other in legends:
            if other is not leg and id(other) > id(leg) and _overlap(box, _extent(other, renderer)):
                problems.append(Problem("legend-over-text", f"{what} overlaps legend {_legend_name(other)}"))
        if not _inside(box, canvas):
            problems.append(Problem("outside-canvas", f"{what} extends past the figure's edge"))
    for t in texts:
        tb = _text_extent(t, renderer)
        if tb is not None:
            problems += _covers("text-over-data", f"text {t.get_text()!r}", tb, data)
    for t in _label_texts(fig) + texts:
        tb = _text_extent(t, renderer)
        if tb is not None and not _inside(tb, canvas):
            problems.append(Problem("outside-canvas", f"text {t.get_text()!r} extends past the figure's edge"))
    for i, ax in enumerate(axes, 1):
        problems += _hidden_lines(ax, i)
    return problems


def warn_problems(fig: "Figure", name: str, layout: bool = True) -> list[Problem]:
    """Check ``fig`` and issue one :class:`FigureCheckWarning` per problem.

    Parameters
    ----------
    fig : matplotlib Figure
    name : str, what the warnings call the figure (its file name)
    layout : bool, as for :func:`check_figure`

    Returns
    -------
    list of Problem
    """
    problems = check_figure(fig, layout)
    for p in problems:
        warnings.warn(f"{name}: {p}", FigureCheckWarning, stacklevel=3)
    return problems


# ------------------------------------------------------------------ layout
def _renderer(fig: "Figure", layout: bool) -> "RendererBase":
    get = getattr(fig.canvas, "get_renderer", None)
    if get is None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        get = FigureCanvasAgg(fig).get_renderer
    if layout:
        fig.draw_without_rendering()         # the layout engine (tight, constrained) places everything here
    return get()


def _box(b: "Bbox") -> Box:
    return (float(b.x0), float(b.y0), float(b.x1), float(b.y1))


def _extent(artist: Any, renderer: "RendererBase") -> Box:
    return _box(artist.get_window_extent(renderer))


def _text_extent(t: "Text", renderer: "RendererBase") -> Box | None:
    from matplotlib.text import Text
    if not t.get_visible() or not t.get_text().strip():
        return None
    update = getattr(t, "update_positions", None)       # an annotation: its text follows its point
    if update is not None:
        update(renderer)
    b = _box(Text.get_window_extent(t, renderer))        # an annotation's text, without its arrow
    return b if b[2] > b[0] and b[3] > b[1] else None


def _overlap(a: Box, b: Box) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _inside(a: Box, outer: Box) -> bool:
    e = EDGE_TOLERANCE_PX
    return a[0] >= outer[0] - e and a[1] >= outer[1] - e and a[2] <= outer[2] + e and a[3] <= outer[3] + e


def _intersection(a: Box, b: Box | None) -> Box | None:
    if b is None:
        return a
    r = (max(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), min(a[3], b[3]))
    return r if r[2] > r[0] and r[3] > r[1] else None


def _legends(fig: "Figure") -> list["Legend"]:
    from matplotlib.legend import Legend
    seen: dict[int, Legend] = {}
    for leg in fig.findobj(Legend):
        if isinstance(leg, Legend) and leg.get_visible():
            seen.setdefault(id(leg), leg)
    return list(seen.values())


def _legend_name(leg: "Legend") -> str:
    labels = [t.get_text() for t in leg.get_texts()]
    head = ", ".join(repr(s) for s in labels[:2]) + (", ..." if len(labels) > 2 else "")
    return f"[{head}]"


def _placed_texts(fig: "Figure") -> list["Text"]:
    """Texts placed by the figure's author: ``ax.text``, ``ax.annotate``,
    ``fig.text`` (a suptitle among them)."""
    out = list(fig.texts)
    for ax in fig.axes:
        out += list(ax.texts)
    return out


def _label_texts(fig: "Figure") -> list["Text"]:
    """Titles, axis labels, offset texts and tick labels of every axes."""
    from matplotlib.text import Text
    out: list[Text] = []
    for ax in fig.axes:
        out += [c for c in ax.get_children() if isinstance(c, Text) and c not in ax.texts]   # the titles
        for axis in (ax.xaxis, ax.yaxis):
            out += [axis.label, axis.get_offset_text()]
            lo, hi = sorted(float(v) for v in axis.get_view_interval())
            eps = 1e-9 * max(abs(lo), abs(hi), hi - lo)
            for tick in axis.get_major_ticks():      # the ticks in view (the others keep stale labels)
                if lo - eps <= float(tick.get_loc()) <= hi + eps:
                    out += [t for t in (tick.label1, tick.label2) if t.get_visible()]
    return out


# ------------------------------------------------------------------ data
def _clip(artist: Any) -> Box | None:
    if not artist.get_clip_on():
        return None
    cb = artist.get_clip_box()
    return None if cb is None else _box(cb)


def _pixels(points: float, dpi: float) -> float:
    return float(points) * dpi / 72.0


def _drawn(artist: Any) -> bool:
    a = artist.get_alpha()
    return bool(artist.get_visible()) and (a is None or a > 0)


def _segments(xy: NDArray[np.float64]) -> NDArray[np.float64]:
    if len(xy) < 2:
        return np.empty((0, 2, 2))
    seg = np.stack([xy[:-1], xy[1:]], axis=1)
    return seg[np.all(np.isfinite(seg), axis=(1, 2))]


def _line_style_drawn(line: "Line2D") -> bool:
    return line.get_linestyle() not in ("None", "none", " ", "") and line.get_linewidth() > 0


def _marker_drawn(line: "Line2D") -> bool:
    return line.get_marker() not in (None, "None", "none", " ", "") and line.get_markersize() > 0


def _marker_points(line: "Line2D", xy: NDArray[np.float64]) -> NDArray[np.float64]:
    every = line.get_markevery()
    if isinstance(every, int) and every > 0:
        xy = xy[::every]
    elif isinstance(every, tuple) and len(every) == 2 and all(isinstance(v, int) for v in every):
        xy = xy[every[0]::max(1, every[1])]
    elif isinstance(every, slice):
        xy = xy[every]
    elif every is not None and not isinstance(every, (float, tuple)):
        try:
            xy = xy[np.asarray(every)]
        except (IndexError, TypeError, ValueError):
            pass
    return xy[np.all(np.isfinite(xy), axis=1)]


def _name(artist: Any, kind: str, k: int) -> str:
    label = str(artist.get_label() or "")
    return repr(label) if label and not label.startswith("_") else f"{kind} {k}"


def _data_of(ax: "Axes") -> Iterator[_Data]:
    from matplotlib.collections import LineCollection, PathCollection
    dpi = float(ax.figure.dpi)
    for k, line in enumerate(ax.lines, 1):
        if not _drawn(line):
            continue
        xy = np.asarray(line.get_transform().transform(np.asarray(line.get_xydata(), dtype=float)), dtype=float)
        segs = _segments(xy) if _line_style_drawn(line) else np.empty((0, 2, 2))
        pts = _marker_points(line, xy) if _marker_drawn(line) else np.empty((0, 2))
        radius = _pixels(line.get_markersize(), dpi) / 2.0 if len(pts) else 0.0
        yield _Data(f"line {_name(line, 'line', k)}", segs, pts, radius, [], _clip(line))
    for k, coll in enumerate(ax.collections, 1):
        if not _drawn(coll):
            continue
        name = f"collection {_name(coll, 'collection', k)}"
        offsets = np.asarray(coll.get_offsets(), dtype=np.float64).reshape(-1, 2)
        if isinstance(coll, PathCollection) or len(offsets) > 1:
            pts = np.asarray(coll.get_offset_transform().transform(offsets), dtype=float)
            sizes = np.asarray(getattr(coll, "get_sizes", lambda: [36.0])(), dtype=np.float64)
            radius = _pixels(float(np.sqrt(sizes.max())), dpi) / 2.0 if sizes.size else 3.0
            yield _Data(name, np.empty((0, 2, 2)), pts[np.all(np.isfinite(pts), axis=1)], radius, [], _clip(coll))
            continue
        trf = coll.get_transform()
        paths = [trf.transform_path(p) for p in coll.get_paths()]
        vertices = [np.asarray(p.vertices, dtype=np.float64) for p in paths]
        if isinstance(coll, LineCollection):
            pieces = [_segments(v) for v in vertices]
            yield _Data(name, np.concatenate(pieces) if pieces else np.empty((0, 2, 2)), np.empty((0, 2)), 0.0, [],
                        _clip(coll))
        else:
            polys = [v for v in vertices if len(v) >= 3]
            yield _Data(name, np.empty((0, 2, 2)), np.empty((0, 2)), 0.0, polys, _clip(coll))


def _segments_hit(seg: NDArray[np.float64], box: Box) -> NDArray[np.bool_]:
    """Which segments (m, 2, 2) touch the rectangle ``box``."""
    x0, y0, x1, y1 = box
    p, q = seg[:, 0], seg[:, 1]
    lo, hi = np.minimum(p, q), np.maximum(p, q)
    near = (hi[:, 0] >= x0) & (lo[:, 0] <= x1) & (hi[:, 1] >= y0) & (lo[:, 1] <= y1)
    d = q - p
    side = np.stack([d[:, 0] * (cy - p[:, 1]) - d[:, 1] * (cx - p[:, 0])
                     for cx, cy in ((x0, y0), (x1, y0), (x0, y1), (x1, y1))])
    return near & ~(np.all(side > 0, axis=0) | np.all(side < 0, axis=0))


def _points_in(pts: NDArray[np.float64], box: Box, r: float) -> NDArray[np.bool_]:
    x0, y0, x1, y1 = box
    return (pts[:, 0] >= x0 - r) & (pts[:, 0] <= x1 + r) & (pts[:, 1] >= y0 - r) & (pts[:, 1] <= y1 + r)


def _polygon_hits(poly: NDArray[np.float64], box: Box) -> bool:
    from matplotlib.path import Path
    from matplotlib.transforms import Bbox
    ok = np.all(np.isfinite(poly), axis=1)
    if ok.sum() < 3:
        return False
    return bool(Path(poly[ok]).intersects_bbox(Bbox.from_extents(*box), filled=True))


def _covers(kind: str, what: str, box: Box, data: Sequence[tuple[int, _Data]]) -> list[Problem]:
    out = []
    for i, d in data:
        b = _intersection(box, d.clip)
        if b is None:
            continue
        clip = d.clip
        parts = []
        if len(d.segments):
            hit = _segments_hit(d.segments, b)
            if hit.any():
                parts.append(f"{int(hit.sum())} of its {len(hit)} segments")
        if len(d.points):
            seen = d.points if clip is None else d.points[_points_in(d.points, clip, 0.0)]
            if len(seen):
                inside = _points_in(seen, b, d.radius)
                if inside.any():
                    parts.append(f"{100.0 * inside.mean():.3g} % of its {len(seen)} markers")
        if any(_polygon_hits(p, b) for p in d.polygons):
            parts.append("its filled area")
        if parts:
            out.append(Problem(kind, f"{what} covers {d.name} of axes {i} ({'; '.join(parts)})"))
    return out


# ------------------------------------------------------------------ hidden lines
def _hidden_lines(ax: "Axes", i: int) -> list[Problem]:
    from matplotlib.colors import to_rgba
    dpi = float(ax.figure.dpi)
    order = sorted(enumerate(ax.lines), key=lambda kl: (kl[1].get_zorder(), kl[0]))
    lines = [(k + 1, ln) for k, ln in order if _drawn(ln) and _line_style_drawn(ln)]
    view = _box(ax.bbox)
    xy = {}
    for k, ln in lines:
        p = np.asarray(ln.get_transform().transform(np.asarray(ln.get_xydata(), dtype=float)), dtype=float)
        xy[k] = p[np.all(np.isfinite(p), axis=1)]
    out = []
    for a, (ka, low) in enumerate(lines):
        pa = xy[ka]
        pa = pa[_points_in(pa, view, 0.0)]
        if len(pa) < 2:
            continue
        for kb, up in lines[a + 1:]:
            same_colour = to_rgba(low.get_color()) == to_rgba(up.get_color())
            solid_over = up.get_linestyle() in ("-", "solid") and up.get_linewidth() >= low.get_linewidth()
            if not (same_colour or solid_over):
                continue
            if _marker_drawn(low) and not (same_colour and up.get_marker() == low.get_marker()
                                           and up.get_markersize() >= low.get_markersize()):
                continue
            pb = xy[kb]
            if len(pb) < 2 or np.any(np.diff(pb[:, 0]) < 0):
                continue        # the upper line is not a function of x: not compared
            tol = HIDDEN_TOLERANCE_PX + max(0.0, _pixels(up.get_linewidth() - low.get_linewidth(), dpi)) / 2.0
            within = (pa[:, 0] >= pb[0, 0]) & (pa[:, 0] <= pb[-1, 0])
            under = within & (np.abs(pa[:, 1] - np.interp(pa[:, 0], pb[:, 0], pb[:, 1])) <= tol)
            if under.mean() >= HIDDEN_FRACTION:
                out.append(Problem("hidden-line", f"line {_name(low, 'line', ka)} of axes {i} lies under line "
                                   f"{_name(up, 'line', kb)} ({100.0 * under.mean():.3g} % of its points "
                                   f"within {tol:.2g} px)"))
                break
    return out
