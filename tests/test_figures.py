"""Figures are legible by an objective check (rinscov.report.figurecheck):
no legend or text over data, nothing cut off at the canvas edge, no line
hidden under another.  The checker finds what it must on figures made to
fail and passes figures made right."""
import numpy as np

from rinscov.report import figurecheck
from rinscov.report.figures import plt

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
