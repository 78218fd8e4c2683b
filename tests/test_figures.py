"""Figures are legible by an objective check (rinscov.report.figurecheck):
no legend or text over data, nothing cut off at the canvas edge, no line
hidden under another.  The checker finds what it must on figures made to
fail, passes figures made right, and passes every figure of the paper
report, rendered here from short results (the report's own code, its data
shortened)."""
import os
import warnings

import numpy as np
import pytest

from rinscov.report import figurecheck, paper
from rinscov.report.figures import Curve, Reference, comparison_figure, oscillation_figure, plt, save_png

# the short results are computed once per process for this module and tests/test_report_cache.py
pytestmark = pytest.mark.xdist_group("short_paper_results")

X = np.linspace(0.0, 10.0, 400)


def kinds(fig):
    try:
        return sorted({p.kind for p in figurecheck.check_figure(fig)})
    finally:
        plt.close(fig)


def test_a_legend_over_a_line_is_found():
    fig, ax = plt.subplots()
    ax.plot(X, np.zeros_like(X), label="flat")
    ax.plot(X, X, label="rising")
    ax.legend(loc="center")
    assert kinds(fig) == ["legend-over-data"]


def test_a_legend_over_markers_or_a_filled_area_is_found():
    fig, ax = plt.subplots()
    ax.plot([0, 1, 5, 9, 10], [0, 1, 5, 9, 10], "o", ls="none", label="points")    # one marker mid-axes
    ax.legend(loc="center")
    assert kinds(fig) == ["legend-over-data"]
    fig, ax = plt.subplots()
    ax.fill_between(X, -1.0, 1.0, alpha=0.3, label="band")
    ax.plot(X[:10], X[:10] * 0 - 0.9, label="short line in a corner")
    ax.legend(loc="upper right")
    msgs = [str(p) for p in figurecheck.check_figure(fig)]
    plt.close(fig)
    assert len(msgs) == 1 and "filled area" in msgs[0], msgs


def test_a_legend_outside_the_data_passes():
    fig, ax = plt.subplots(layout="constrained")
    ax.plot(X, np.sin(X), label="sin")
    ax.plot(X, np.cos(X), label="cos")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    assert kinds(fig) == []
    fig, axs = plt.subplots(1, 2, layout="constrained")
    for a in axs:
        a.plot(X, np.sin(X), label="sin")
    fig.legend(handles=axs[0].get_lines(), loc="outside lower center")
    assert kinds(fig) == []


def test_data_out_of_view_cover_nothing():
    """A figure legend below the axes, where the line would run if it were
    not clipped to the axes."""
    fig, ax = plt.subplots(layout="constrained")
    ax.plot(X, X - 5.0, label="line")
    ax.set_ylim(0.0, 5.0)
    fig.legend(loc="outside lower left")
    assert kinds(fig) == []


def test_a_legend_past_the_canvas_edge_is_found():
    fig, ax = plt.subplots()
    ax.plot(X, np.sin(X), label="a rather long label")
    ax.legend(loc="upper left", bbox_to_anchor=(1.05, 1.0))        # no room made for it
    assert kinds(fig) == ["outside-canvas"]


def test_a_legend_over_tick_labels_is_found():
    fig, ax = plt.subplots()
    ax.plot(X, np.sin(X), label="sin")
    fig.legend(loc="lower center", bbox_to_anchor=(0.5, 0.03), ncol=1)     # over the x tick labels
    assert "legend-over-text" in kinds(fig)


def test_a_text_over_data_is_found_and_one_beside_passes():
    fig, ax = plt.subplots()
    ax.plot(X, np.sin(X))
    ax.annotate("the peak", xy=(np.pi / 2, 1.0), xytext=(np.pi, 0.0), ha="center", arrowprops={"arrowstyle": "->"})
    assert kinds(fig) == ["text-over-data"]
    fig, ax = plt.subplots(layout="constrained")
    ax.plot(X, np.sin(X))
    ax.plot([10.0], [np.sin(10.0)], "*")
    ax.annotate("the end", xy=(10.0, np.sin(10.0)), xytext=(8, 0), textcoords="offset points", va="center",
                annotation_clip=False)
    assert kinds(fig) == []


def test_a_hidden_line_is_found():
    y = np.sin(X)
    fig, ax = plt.subplots()
    ax.plot(X, y, color="tab:blue")
    ax.plot(X, y + 1e-4, color="tab:orange")            # solid, as wide, on top
    assert kinds(fig) == ["hidden-line"]
    fig, ax = plt.subplots()
    ax.plot(X, y, color="tab:blue")
    ax.plot(X, y, color="tab:blue", ls="--", lw=0.8)     # same colour: one line to the eye
    assert kinds(fig) == ["hidden-line"]


def test_lines_that_show_pass():
    y = np.sin(X)
    fig, ax = plt.subplots()
    ax.plot(X, y, color="tab:blue")
    ax.plot(X, y, color="tab:orange", ls="--")           # dashes of another colour over it
    ax.plot(X, y + 0.3, color="tab:green")              # apart
    ax.plot(X[::40], y[::40], "o", mfc="none", color="tab:red")     # markers over the line
    assert kinds(fig) == []


def test_save_png_warns_of_each_problem(tmp_path):
    fig, ax = plt.subplots()
    ax.plot(X, np.zeros_like(X), label="flat")
    ax.legend(loc="center")
    with pytest.warns(figurecheck.FigureCheckWarning, match=r"bad\.png: legend-over-data"):
        save_png(fig, str(tmp_path / "bad.png"), check=True)
    assert (tmp_path / "bad.png").stat().st_size > 1000


def test_the_report_figure_kinds_pass_with_and_without_truth():
    t = np.arange(0.0, 72 * 3600.0 + 1, 600.0)
    tt = np.arange(0.0, 72 * 3600.0 + 1, 60.0)
    osc = [Curve(f"case {i}", t, (i + 1) * np.sin(t / 807.0) * np.sin(t / 3e4), c,
                 truth=(tt, (i + 1) * np.sin(tt / 807.0) * np.sin(tt / 3e4) * 1.001),
                 fine=(tt, (i + 1) * np.sin(tt / 807.0) * np.sin(tt / 3e4)))
           for i, c in enumerate(("tab:blue", "tab:orange"))]
    assert kinds(oscillation_figure(osc, "m/s", "m/s")) == []
    assert kinds(oscillation_figure([Curve(c.label, c.t, c.y, c.color) for c in osc], "m/s")) == []
    grow = [Curve(f"case {i}", t, (i + 1) * t / 3e4, c, truth=(tt, (i + 1) * tt / 3e4 * 1.001))
            for i, c in enumerate(("tab:blue", "tab:orange"))]
    refs = [Reference(t[-1], 3.0, "published: 3"), Reference(t[-1], 10.0, "published: 10")]
    assert kinds(comparison_figure(grow, "n mile", "m", references=refs)) == []


def test_every_figure_of_the_paper_report_passes(short_paper_results, tmp_path, monkeypatch):
    checked = []
    check = figurecheck.check_figure

    def counted(fig, layout=True):
        checked.append(fig)
        return check(fig, layout)
    monkeypatch.setattr(figurecheck, "check_figure", counted)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = paper.render(short_paper_results, str(tmp_path))
    problems = [str(w.message) for w in caught if issubclass(w.category, figurecheck.FigureCheckWarning)]
    pngs = [f for f in out["files"] if f.endswith(".png")]
    assert len(pngs) >= 20 and all(os.path.getsize(p) > 1000 for p in pngs)
    assert len(checked) == len(pngs)            # every figure the report renders went through the check
    assert problems == [], "\n".join(problems)
